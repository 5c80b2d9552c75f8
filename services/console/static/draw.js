// Canvas drawings: the motor sequence (Gantt) and the top-down arena.
"use strict";

const NadDraw = (() => {
  function fit(canvas) {
    const r = canvas.getBoundingClientRect(), dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(r.width * dpr)), h = Math.max(1, Math.round(r.height * dpr));
    if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
    const ctx = canvas.getContext("2d");
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    return { ctx, w: r.width, h: r.height };
  }

  const WINDOW = 1200;  // steps shown at most (54 s at 45 ms)

  function gantt(canvas, b, dt) {
    const { ctx, w, h } = fit(canvas);
    ctx.clearRect(0, 0, w, h);
    const bars = (b && b.intervals) || [];
    const now = b && b.step !== null ? b.step : 0;
    ctx.font = "11px system-ui, sans-serif";
    if (!bars.length) {
      ctx.fillStyle = "#8b96a5"; ctx.fillText("no motor neuron has been on yet", 10, 20); return;
    }
    const first = Math.min(...bars.map((x) => x.start));
    const t0 = Math.max(first, now - WINDOW), t1 = Math.max(now, t0 + 40);
    const rows = [];
    for (const x of bars) if ((x.end === null || x.end >= t0) && !rows.includes(x.label)) rows.push(x.label);
    const labelW = Math.min(w * 0.4, 12 + Math.max(...rows.map((r) => ctx.measureText(r).width))), top = 6, axisH = 18;
    const rowH = Math.max(6, Math.min(20, (h - top - axisH) / Math.max(rows.length, 1)));
    const X = (s) => labelW + ((s - t0) / (t1 - t0)) * (w - labelW - 10);
    // grid and axis, seconds when the tick length is known
    ctx.strokeStyle = "#222a35"; ctx.fillStyle = "#8b96a5"; ctx.lineWidth = 1;
    const span = t1 - t0, stepGrid = [10, 20, 50, 100, 200, 500].find((g) => span / g < 12) || 1000;
    for (let s = Math.ceil(t0 / stepGrid) * stepGrid; s <= t1; s += stepGrid) {
      ctx.beginPath(); ctx.moveTo(X(s), top); ctx.lineTo(X(s), h - axisH); ctx.stroke();
      const text = dt ? `${(s * dt).toFixed(1)} s` : `${s}`;
      ctx.fillText(text, Math.min(X(s) - 10, w - ctx.measureText(text).width - 2), h - 5);
    }
    rows.forEach((label, k) => {
      const y = top + k * rowH;
      if (k % 2) { ctx.fillStyle = "#141a22"; ctx.fillRect(labelW, y, w - labelW, rowH); }
      ctx.fillStyle = "#c9d1d9"; ctx.textBaseline = "middle";
      if (rowH >= 9) ctx.fillText(label, 6, y + rowH / 2);
    });
    for (const x of bars) {
      const k = rows.indexOf(x.label);
      if (k < 0) continue;
      const a = X(Math.max(x.start, t0)), e = X(x.end === null ? now : x.end);
      ctx.fillStyle = x.end === null ? "#ff3b30" : "#c2453d";
      ctx.fillRect(a, top + k * rowH + 1.5, Math.max(2, e - a), rowH - 3);
    }
    for (const mk of (b.marks || [])) {
      if (mk.step < t0) continue;
      const x = X(mk.step);
      ctx.strokeStyle = mk.state === "reached" ? "#3fb950" : mk.state === "active" ? "#58a6ff" : "#8b96a5";
      ctx.setLineDash([4, 3]); ctx.beginPath(); ctx.moveTo(x, top); ctx.lineTo(x, h - axisH); ctx.stroke();
      ctx.setLineDash([]); ctx.fillStyle = ctx.strokeStyle; ctx.textBaseline = "top";
      ctx.fillText(`${mk.goal} ${mk.state}`, x + 3, top);
    }
    ctx.strokeStyle = "#58a6ff55"; ctx.beginPath(); ctx.moveTo(X(now), top); ctx.lineTo(X(now), h - axisH); ctx.stroke();
    ctx.textBaseline = "alphabetic";
  }

  function bounds(arena, world) {
    if (arena) return { x0: 0, y0: 0, x1: arena.width, y1: arena.depth };
    const pts = [...(world.trail || [])];
    if (world.robot) pts.push([world.robot.x, world.robot.y]);
    for (const b of world.bricks || []) pts.push([b.x, b.y]);
    if (!pts.length) return { x0: -0.5, y0: -0.5, x1: 0.5, y1: 0.5 };
    const xs = pts.map((p) => p[0]), ys = pts.map((p) => p[1]);
    const pad = 0.15;
    return { x0: Math.min(...xs) - pad, y0: Math.min(...ys) - pad, x1: Math.max(...xs) + pad, y1: Math.max(...ys) + pad };
  }

  function arena(canvas, scene, world, palette) {
    const { ctx, w, h } = fit(canvas);
    ctx.clearRect(0, 0, w, h);
    world = world || {};
    const bb = bounds(scene, world);
    const s = Math.min((w - 12) / (bb.x1 - bb.x0), (h - 12) / (bb.y1 - bb.y0));
    const ox = (w - s * (bb.x1 - bb.x0)) / 2, oy = (h - s * (bb.y1 - bb.y0)) / 2;
    const X = (x) => ox + (x - bb.x0) * s, Y = (y) => h - oy - (y - bb.y0) * s;  // y up
    const col = (name, fallback) => (palette && palette[name]) || fallback;
    ctx.fillStyle = scene ? col("floor", "#a8a5a0") : "#1b222c";
    ctx.fillRect(X(bb.x0), Y(bb.y1), s * (bb.x1 - bb.x0), s * (bb.y1 - bb.y0));
    if (scene) {
      ctx.strokeStyle = col("wall", "#e8e5e2"); ctx.lineWidth = 3;
      ctx.strokeRect(X(0), Y(scene.depth), s * scene.width, s * scene.depth);
      for (const p of scene.patches) {
        ctx.fillStyle = col(p.color, "#ccc"); ctx.beginPath();
        p.polygon.forEach(([x, y], k) => (k ? ctx.lineTo(X(x), Y(y)) : ctx.moveTo(X(x), Y(y))));
        ctx.closePath(); ctx.fill();
        ctx.fillStyle = "#0008"; ctx.font = "10px system-ui";
        ctx.fillText(p.name, X(p.polygon[0][0]) + 3, Y(p.polygon[0][1]) - 4);
      }
      const body = (o, x, y) => {  // an obstacle, or a mover where sim/truth puts it
        ctx.save(); ctx.translate(X(x), Y(y)); ctx.rotate(-o.theta); ctx.beginPath();
        if (o.shape === "cylinder") ctx.arc(0, 0, o.radius * s, 0, 2 * Math.PI);
        else ctx.rect(-o.length * s / 2, -o.width * s / 2, o.length * s, o.width * s);
        ctx.fill(); ctx.restore();
      };
      ctx.fillStyle = col("obstacle", "#766e68");
      for (const o of scene.obstacles) body(o, o.x, o.y);
      const at = new Map((world.movers || []).map((m) => [m.name, m]));
      ctx.fillStyle = "#8b6f47";  // scripted movers: a shade apart from the fixed obstacles
      for (const m of scene.movers || []) if (at.has(m.name)) body(m, at.get(m.name).x, at.get(m.name).y);
    } else {
      ctx.strokeStyle = "#2a313c"; ctx.lineWidth = 1;  // 10 cm grid in the odometry frame
      for (let x = Math.ceil(bb.x0 * 10) / 10; x <= bb.x1; x += 0.1) { ctx.beginPath(); ctx.moveTo(X(x), Y(bb.y0)); ctx.lineTo(X(x), Y(bb.y1)); ctx.stroke(); }
      for (let y = Math.ceil(bb.y0 * 10) / 10; y <= bb.y1; y += 0.1) { ctx.beginPath(); ctx.moveTo(X(bb.x0), Y(y)); ctx.lineTo(X(bb.x1), Y(y)); ctx.stroke(); }
    }
    const trail = world.trail || [];
    if (trail.length > 1) {
      ctx.strokeStyle = "#1f6febcc"; ctx.lineWidth = 2; ctx.beginPath();
      trail.forEach(([x, y], k) => (k ? ctx.lineTo(X(x), Y(y)) : ctx.moveTo(X(x), Y(y))));
      ctx.stroke();
    }
    for (const b of world.bricks || []) {
      const half = 0.0125 * s;
      ctx.save(); ctx.translate(X(b.x), Y(b.y)); ctx.rotate(-b.theta);
      ctx.fillStyle = col(b.color, "#888"); ctx.fillRect(-half, -half, 2 * half, 2 * half);
      ctx.strokeStyle = b.grasped ? "#fff" : "#000a"; ctx.lineWidth = b.grasped ? 2 : 1;
      ctx.strokeRect(-half, -half, 2 * half, 2 * half); ctx.restore();
    }
    if (world.robot) {
      const r = world.robot, rad = 0.035 * s;
      ctx.save(); ctx.translate(X(r.x), Y(r.y)); ctx.rotate(-r.theta);
      ctx.fillStyle = "#e6edf3"; ctx.strokeStyle = "#0d1117"; ctx.lineWidth = 1.5;
      ctx.beginPath(); ctx.arc(0, 0, rad, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
      ctx.strokeStyle = "#ff3b30"; ctx.lineWidth = 2.5;
      ctx.beginPath(); ctx.moveTo(0, 0); ctx.lineTo(rad * 1.25, 0); ctx.stroke();
      ctx.strokeStyle = "#30363d"; ctx.lineWidth = 2;  // gripper fingers, spread by the opening
      const open = world.opening === undefined ? 0.5 : world.opening, fy = rad * (0.25 + 0.45 * open);
      ctx.beginPath(); ctx.moveTo(rad * 0.8, -fy); ctx.lineTo(rad * 1.5, -fy);
      ctx.moveTo(rad * 0.8, fy); ctx.lineTo(rad * 1.5, fy); ctx.stroke();
      ctx.restore();
    }
  }

  return { gantt, arena, fit };
})();
