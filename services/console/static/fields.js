// The selection fields of vision (vision/fields), as in the paper's Fig. 5: one small plot per
// brick colour, activation over visual angle (left of the view at the left), the input below it,
// the threshold line at 0 and the peak marked (dashed while the field holds a hidden brick).
"use strict";

const NadFields = (() => {
  const COLORS = { red: "#e5534b", green: "#57ab5a", blue: "#539bf5" };
  const U_MIN = -4, U_MAX = 4;  // activation range shown

  function figure(box, color) {
    let fig = box.querySelector(`figure[data-color="${color}"]`);
    if (!fig) {
      fig = document.createElement("figure");
      fig.dataset.color = color;
      fig.innerHTML = `<canvas></canvas><figcaption></figcaption>`;
      box.appendChild(fig);
    }
    return fig;
  }

  function plot(fig, f, data) {
    const canvas = fig.querySelector("canvas");
    const { ctx, w, h } = NadDraw.fit(canvas);
    ctx.clearRect(0, 0, w, h);
    const n = f.activation.length;
    if (!n) return;
    const X = (k) => ((k + 0.5) / n) * w;
    const Y = (u) => h - ((Math.max(U_MIN, Math.min(U_MAX, u)) - U_MIN) / (U_MAX - U_MIN)) * h;
    ctx.fillStyle = "#2d3440";  // the input, as bars from the bottom
    for (let k = 0; k < n; k++) {
      const s = f.input[k] || 0;
      if (s > 0) ctx.fillRect(X(k) - w / n / 2, Y(U_MIN + s), Math.max(1, w / n), h - Y(U_MIN + s));
    }
    ctx.strokeStyle = "#8b96a5"; ctx.setLineDash([3, 3]); ctx.lineWidth = 1;  // threshold
    ctx.beginPath(); ctx.moveTo(0, Y(data.threshold)); ctx.lineTo(w, Y(data.threshold)); ctx.stroke();
    ctx.setLineDash([]);
    ctx.strokeStyle = COLORS[f.color] || "#d6dde6"; ctx.lineWidth = 1.5;
    ctx.beginPath();
    f.activation.forEach((u, k) => (k ? ctx.lineTo(X(k), Y(u)) : ctx.moveTo(X(k), Y(u))));
    ctx.stroke();
    if (f.peak >= 0) {
      ctx.setLineDash(f.held ? [2, 2] : []);
      ctx.beginPath(); ctx.moveTo(X(f.peak), 0); ctx.lineTo(X(f.peak), h); ctx.stroke();
      ctx.setLineDash([]);
    }
    const deg = (k) => ((data.first_angle + k * data.step) * 180 / Math.PI).toFixed(0);
    const peak = f.peak >= 0 ? `peak ${deg(f.peak)}\u00b0${f.held ? " (held: hidden)" : ""}` : "no peak";
    fig.querySelector("figcaption").textContent = `${f.color}: ${peak} \u00b7 ${deg(0)}\u00b0 .. ${deg(n - 1)}\u00b0`;
  }

  function draw(box, data) {
    if (!data || !data.fields) return;
    const empty = box.querySelector(".empty");
    if (empty && data.fields.length) empty.remove();
    for (const f of data.fields) plot(figure(box, f.color), f, data);
  }

  return { draw };
})();
