// The scene memory (motion/memory) as a small map in the odometry frame: grey where the camera
// has looked (darker: longer ago, as the field decays), a dot per remembered sighting in its
// colour, the robot as a triangle and the memory's attraction as an arrow.
"use strict";

const MEMORY_COLORS = {
  red: "#d23c3c", green: "#2f9e44", blue: "#3b5bdb",
  lightgreen: "#9be09b", lightblue: "#9cc8f0", lightyellow: "#f2e08c",
};

function drawMemory(m) {
  const canvas = document.getElementById("memory");
  if (!canvas || !m) return;
  const ctx = canvas.getContext("2d"), w = canvas.width, h = canvas.height;
  ctx.fillStyle = "#1b222c";
  ctx.fillRect(0, 0, w, h);
  const r = m.robot, span = 2.4;  // m shown, centred on the robot
  const s = Math.min(w, h) / span;
  const X = (x) => w / 2 + (x - r.x) * s, Y = (y) => h / 2 - (y - r.y) * s;  // y up
  for (let row = 0; row < m.rows; row++) {
    for (let col = 0; col < m.cols; col++) {
      const v = m.looked[row * m.cols + col];
      if (!v) continue;
      const g = Math.round(60 + 1.4 * v);
      ctx.fillStyle = `rgb(${g},${g},${g})`;
      const x0 = m.origin_x + col * m.cell, y0 = m.origin_y + row * m.cell;
      ctx.fillRect(X(x0), Y(y0 + m.cell), m.cell * s + 0.5, m.cell * s + 0.5);
    }
  }
  for (const p of m.sightings) {
    ctx.globalAlpha = Math.max(0.25, p.level);
    ctx.fillStyle = MEMORY_COLORS[p.color] || "#ffffff";
    ctx.beginPath(); ctx.arc(X(p.x), Y(p.y), p.color === m.searching ? 4 : 3, 0, 2 * Math.PI); ctx.fill();
  }
  ctx.globalAlpha = 1;
  const c = Math.cos(r.theta), sn = Math.sin(r.theta), R = 0.05 * s;
  ctx.fillStyle = "#ffb000";
  ctx.beginPath();
  ctx.moveTo(X(r.x) + 1.6 * R * c, Y(r.y) - 1.6 * R * sn);
  ctx.lineTo(X(r.x) - R * c - R * sn, Y(r.y) + R * sn - R * c);
  ctx.lineTo(X(r.x) - R * c + R * sn, Y(r.y) + R * sn + R * c);
  ctx.closePath(); ctx.fill();
  if (m.attracting) {
    const L = (0.2 + 0.6 * m.pull) * s;
    ctx.strokeStyle = "#ffd43b"; ctx.lineWidth = 2;
    ctx.beginPath(); ctx.moveTo(X(r.x), Y(r.y));
    ctx.lineTo(X(r.x) + L * Math.cos(m.attraction), Y(r.y) - L * Math.sin(m.attraction)); ctx.stroke();
  }
  const info = document.getElementById("memory-info");
  if (info) info.textContent = m.searching ? `searching ${m.searching}` + (m.attracting ? `, pull ${m.pull.toFixed(2)}` : "") : "no search";
}
