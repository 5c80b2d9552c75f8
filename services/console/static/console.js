// The console page: one WebSocket to the console service; every frame carries the newest value of
// the channels that changed. The page acknowledges a frame once it is drawn, so the server never
// queues stale states for it.
"use strict";

const $ = (id) => document.getElementById(id);
const esc = (s) => String(s).replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" }[c]));

const app = {
  ws: null, hello: null, data: {}, pending: {}, drawScheduled: false, goalId: 0,
  connected: false, retryMs: 250, frames: 0, fpsCount: 0, fpsT: performance.now(),
  shown: { step: null, recv: null, stamp: null }, dt: null, lastStates: "",
  goalEnabled: false,
};
window.nadConsole = app;  // for tests and benchmarks

// ---- connection --------------------------------------------------------------------------
function connect() {
  // location.search carries the token (?token=...) when the console needs one
  const ws = new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws${location.search}`);
  app.ws = ws;
  ws.onopen = () => { app.connected = true; app.retryMs = 250; setLink(true); };
  ws.onmessage = (ev) => {
    let msg;
    try { msg = JSON.parse(ev.data); } catch (e) { console.warn("bad frame", e); return; }
    if (msg.type === "hello") onHello(msg);
    else if (msg.type === "frame") onFrame(msg);
    else if (msg.type === "goal_reply") onGoalReply(msg);
  };
  ws.onclose = () => {
    app.connected = false; setLink(false);
    renderBanners();
    setTimeout(connect, app.retryMs);
    app.retryMs = Math.min(2000, app.retryMs * 2);
  };
}

function send(obj) { if (app.ws && app.ws.readyState === WebSocket.OPEN) app.ws.send(JSON.stringify(obj)); }

function setLink(ok) { $("link-dot").className = `dot ${ok ? "ok" : "err"}`; }

function onHello(h) {
  const same = app.hello && app.hello.network.sha256 === h.network.sha256;
  app.hello = h;
  $("robot").textContent = `robot ${h.robot}`;
  $("network-name").textContent = `network ${h.network.name} (${h.network.n} neurons)`;
  $("network-name").title = `${h.network.path}\nsha256 ${h.network.sha256}`;
  if (!same) {
    NadNetwork.build($("network"), $("network-edges"), $("tooltip"), h.network);
    document.querySelectorAll("#coupling-toggles input").forEach((box) => NadNetwork.setKindVisible(box.dataset.kind, box.checked));
    buildGoalForm(h.network.goals);
  }
  app.data = {}; app.world = null;
  renderBanners();
}

function onFrame(msg) {
  app.frames++;
  const ch = msg.ch;
  if (ch.world) {  // the trail comes in pieces: append, or start over on a new epoch
    const w = ch.world, old = app.world;
    const base = old && old.trail_epoch === w.trail_epoch && w.trail_start > 0 ? old.trail.slice(0, w.trail_start) : [];
    app.world = { ...w, trail: base.concat(w.trail) };
  }
  Object.assign(app.pending, ch);
  if (!app.drawScheduled) { app.drawScheduled = true; requestAnimationFrame(draw); }
}

// ---- drawing -------------------------------------------------------------------------------
// The network follows every frame; the heavier panels (sequence, camera, arena) are redrawn at
// most every PANEL_MS with their newest data, so at 100 states/s the page spends its time on
// the newest state rather than on pictures nobody can tell apart.
const PANEL_MS = 40;
let panels = {}, panelsT = 0, panelTimer = null;

function drawPanels() {
  panelTimer = null;
  const q = panels;
  panels = {}; panelsT = performance.now();
  if (q.behaviors) drawBehaviors(q.behaviors);
  if (q.goal) drawGoalStatus(q.goal);
  if (q.camera) drawCamera(q.camera);
  if (q.world || q.health) drawArena();
  if (q.memory) drawMemory(q.memory);
  if (q.health) drawHealth(q.health);
  if (q.fields) NadFields.draw($("fields"), q.fields);
}

function draw() {
  app.drawScheduled = false;
  const p = app.pending;
  app.pending = {};
  Object.assign(app.data, p);
  try {
    if (p.state) drawState(p.state);
    for (const k of ["behaviors", "goal", "camera", "world", "memory", "health", "fields"]) if (p[k]) panels[k] = p[k];
    const due = PANEL_MS - (performance.now() - panelsT);
    if (Object.keys(panels).length) {
      if (due <= 0) drawPanels();
      else if (!panelTimer) panelTimer = setTimeout(drawPanels, due);
    }
  } finally {
    send({ type: "ack" });  // ready for the next (newest) frame
  }
  app.fpsCount++;
  const now = performance.now();
  if (now - app.fpsT > 1000) { $("fps").textContent = (app.fpsCount * 1000 / (now - app.fpsT)).toFixed(0); app.fpsCount = 0; app.fpsT = now; }
  updateLag();
}

function updateLag() {
  if (app.shown.recv === null) return;
  const age = Date.now() / 1000 - app.shown.recv;
  $("lag").textContent = `${Math.max(0, age * 1000).toFixed(0)} ms`;
}
setInterval(updateLag, 250);

function drawState(s) {
  if (app.shown.stamp !== null && s.step > app.shown.step && s.stamp > app.shown.stamp) {
    app.dt = (s.stamp - app.shown.stamp) / 1e9 / (s.step - app.shown.step);  // tick length, s
  }
  NadNetwork.update(s.states, s.u, s.m);
  if (s.states !== app.lastStates) { app.lastStates = s.states; drawExcitedList(s.states); }
  app.shown = { step: s.step, recv: s.recv, stamp: s.stamp };
  $("shown-step").textContent = app.dt ? `${s.step} · ${(s.step * app.dt).toFixed(1)} s` : s.step;
  $("network").dataset.step = s.step;
}

// The excited neurons by row, in words: what the network is doing now, without hovering.
function drawExcitedList(states) {
  const net = app.hello.network, rows = net.rows.map(() => []);
  for (const n of net.neurons) if (states[n.index] === "e" && rows[n.row]) rows[n.row].push(n.label);
  $("excited-list").innerHTML = rows.map((labels, k) => (labels.length
    ? `<b>${esc(net.rows[k])}</b>${labels.map((l) => `<span class="n">${esc(l)}</span>`).join(" ")}` : "")).join(" ")
    || "no neuron is excited";
}

function colorChip(name) {
  if (!name) return "";
  const c = (app.hello.palette || {})[name] || "#888";
  return `<span class="colorchip" style="background:${c}">${esc(name)}</span>`;
}

function drawBehaviors(b) {
  const list = b.active || [];
  $("active").innerHTML = list.length ? list.map((a) => {
    const w = Math.max(0, Math.min(1, a.activation / 0.6)) * 100;
    return `<li data-index="${a.index}"><span class="num">${a.index}</span>
      <span class="lbl"><i style="width:${w}%"></i><span>${esc(a.label)}</span></span>
      <span class="val">${a.activation.toFixed(2)}</span></li>`;
  }).join("") : `<li class="empty">no motor neuron is on</li>`;
  const parts = [];
  if (b.target_color) parts.push(`target ${colorChip(b.target_color)}`);
  if (b.ground_color) parts.push(`ground ${colorChip(b.ground_color)}`);
  $("colors").innerHTML = parts.join(" ");
  NadDraw.gantt($("gantt"), b, app.dt);
  const events = [];
  for (const x of b.intervals || []) {
    events.push({ step: x.start, on: true, x });
    if (x.end !== null) events.push({ step: x.end, on: false, x });
  }
  events.sort((p, q) => q.step - p.step || q.on - p.on);
  const when = (step) => (app.dt ? `${(step * app.dt).toFixed(2)} s` : `${step}`);
  $("transitions").innerHTML = events.slice(0, 14).map((e) => `<li class="${e.on ? "on" : "off"}">
    <span>${when(e.step)}</span><span class="what">${e.on ? "on" : "off"}</span><span>${e.x.index}</span>
    <span class="lbl">${esc(e.x.label)}</span></li>`).join("");
}

function drawGoalStatus(g) {
  const h = (g.history || []).slice().reverse();
  const current = h.find((e) => e.state === "active");
  if (current && !app.formTouched) showGoalInForm(current);
  $("goal-status").innerHTML = h.length ? h.map((e) => `<li data-goal="${esc(e.goal)}" data-state="${e.state}">
    <span class="badge ${e.state}">${e.state}</span><span>${esc(e.goal)}(${esc(Object.entries(e.params).map(([k, v]) => `${k}=${v}`).join(", "))})</span>
    <span class="sub">step ${e.step}</span></li>`).join("") : `<li class="empty">no goal events yet</li>`;
}

function drawCamera(c) {
  const img = $("camera");
  if (c.jpeg) { img.src = `data:image/jpeg;base64,${c.jpeg}`; img.dataset.seq = c.seq; }
  const ov = $("camera-overlay");
  if (c.width && c.height) ov.setAttribute("viewBox", `0 0 ${c.width} ${c.height}`);
  ov.setAttribute("preserveAspectRatio", "none");
  const pal = app.hello.palette || {};
  ov.innerHTML = (c.detections || []).filter((d) => d.x !== undefined).map((d) => {
    const size = Math.max(4, d.size), x = d.x - size / 2, y = d.bottom - size;
    const stroke = d.role === "target" ? "#ff3b30" : d.role === "ground" ? "#58a6ff" : (pal[d.color] || "#fff");
    const width = d.role === "none" ? 1 : 2;
    return `<g><rect x="${x}" y="${y}" width="${size}" height="${size}" fill="none" stroke="${stroke}" stroke-width="${width}" ${d.role === "none" ? 'stroke-dasharray="3 2"' : ""}/>
      <line x1="${d.x}" x2="${d.x}" y1="${y}" y2="${d.bottom}" stroke="${stroke}" stroke-width="0.7"/>
      <text x="${x + 1}" y="${Math.max(9, y - 2)}" fill="${stroke}">${esc(d.color)}${d.role !== "none" ? " · " + d.role : ""} ${d.distance.toFixed(2)} m</text></g>`;
  }).join("");
  const vis = (c.detections || []);
  $("camera-info").textContent = c.seq !== null ? `frame ${c.seq}` : "";
  $("detections").innerHTML = vis.length ? vis.map((d) => `${colorChip(d.color)} ${d.role !== "none" ? `<b>${d.role}</b> ` : ""}${(d.angle * 180 / Math.PI).toFixed(0)}° ${d.distance.toFixed(2)} m`).join(" &nbsp; ")
    : "nothing detected";
}

function drawArena() {
  const w = app.world;
  NadDraw.arena($("arena"), app.hello.arena, w, app.hello.palette);
  $("arena-source").textContent = !w ? "no pose yet" : w.source === "truth" ? "sim/truth (ground truth)" : "sensors/odometry (dead reckoning)";
  if (w && w.robot) {
    const r = w.robot;
    let t = `robot <b>x ${r.x.toFixed(3)} y ${r.y.toFixed(3)} m θ ${(r.theta * 180 / Math.PI).toFixed(0)}°</b>`;
    if (w.arm !== undefined) t += ` &nbsp; arm <b>${w.arm.toFixed(2)}</b> opening <b>${w.opening.toFixed(2)}</b>`;
    const held = (w.bricks || []).filter((b) => b.grasped).map((b) => b.name);
    if (held.length) t += ` &nbsp; holding <b>${esc(held.join(", "))}</b>`;
    $("arena-info").innerHTML = t;
  }
}

function ago(since, now) { return since ? `${Math.max(0, now - since).toFixed(0)} s` : ""; }

function drawHealth(h) {
  app.health = h;
  const bus = h.bus;
  $("bus-line").innerHTML = `router <b>${esc(bus.endpoints.join(", "))}</b> ${bus.connected === false ? '<b style="color:var(--err)">unreachable</b>' : bus.connected ? '<b style="color:var(--ok)">connected</b>' : "?"}`
    + (h.dropped ? ` · dropped ${h.dropped}` : "") + (h.skipped_states ? ` · states skipped ${h.skipped_states}` : "");
  $("services").innerHTML = h.services.length ? h.services.map((s) => `<li class="${s.alive ? "" : "gone"}" title="${s.alive ? "alive" : "gone"} for ${ago(s.since, h.now)}">${esc(s.name)}</li>`).join("")
    : `<li class="gone">no service alive</li>`;
  const rate = (t) => (t.age === null ? "—" : t.event ? `${t.count} msg` : `${t.hz.toFixed(1)} Hz`);
  const age = (t) => (t.age === null ? "" : t.age < 1 ? "live" : `${t.age.toFixed(0)} s ago`);
  $("topics").innerHTML = h.topics.map((t) => `<tr class="${t.age === null ? "none" : t.age > 2 && !t.event ? "stale" : ""}">
    <td>${esc(t.topic)}</td><td>${rate(t)}</td><td>${age(t)}</td></tr>`).join("");
  $("bridge-line").innerHTML = h.bridge ? `bridge <b>${esc(h.bridge.state)}</b> ${esc(h.bridge.port)} · timeouts ${h.bridge.timeouts} · errors ${h.bridge.errors} · reconnects ${h.bridge.reconnects}${h.bridge.message ? " · " + esc(h.bridge.message) : ""}` : "";
  setGoalEnabled(h.goal_enabled, h.goal_reason);
  const mode = $("mode");
  const replay = h.goal_reason.startsWith("replay");
  mode.textContent = replay ? "REPLAY" : h.goal_enabled ? "LIVE" : "NO ORGANIZATION";
  mode.className = `chip mode ${replay ? "replay" : h.goal_enabled ? "live" : ""}`;
  $("network-name").classList.toggle("bad", !!h.network_problem);
  renderBanners();
}

function renderBanners() {
  const out = [];
  if (!app.connected) out.push({ level: "error", text: "console server unreachable: reconnecting…" });
  else if (app.health) out.push(...app.health.banners);
  $("banners").innerHTML = out.map((b) => `<div class="banner ${b.level}">${esc(b.text)}</div>`).join("");
}

// ---- goals -------------------------------------------------------------------------------------
function buildGoalForm(goals) {
  const sel = $("goal-select");
  sel.innerHTML = goals.map((g) => `<option value="${esc(g.name)}">${esc(g.name)}</option>`).join("");
  const pick = goals.find((g) => g.name === "deliver") || goals[0];
  if (pick) sel.value = pick.name;
  sel.onchange = () => buildParams(goals.find((g) => g.name === sel.value));
  $("goal-form").addEventListener("change", () => { app.formTouched = true; });
  buildParams(pick);
}

function showGoalInForm(e) {
  const goal = app.hello.network.goals.find((x) => x.name === e.goal);
  if (!goal) return;
  $("goal-select").value = goal.name;
  buildParams(goal);
  for (const [k, v] of Object.entries(e.params)) { const s = $(`param-${k}`); if (s) s.value = v; }
}

function buildParams(goal) {
  const box = $("goal-params");
  box.innerHTML = "";
  if (!goal) return;
  for (const p of goal.params) {
    const label = document.createElement("label");
    label.className = "row";
    label.innerHTML = `${esc(p.name)} <select id="param-${esc(p.name)}" data-param="${esc(p.name)}">${p.values.map((v) => `<option>${esc(v)}</option>`).join("")}</select>`;
    box.appendChild(label);
  }
  $("goal-description").textContent = goal.description || (goal.intention ? `intention ${goal.intention}` : "");
}

function setGoalEnabled(enabled, reason) {
  app.goalEnabled = enabled;
  $("goal-form").disabled = !enabled;
  $("goal-note").hidden = enabled;
  $("goal-note").textContent = reason;
}

function requestGoal(req) {
  app.goalId++;
  const reply = $("goal-reply");
  reply.hidden = false; reply.className = "reply"; reply.textContent = "sent…";
  send({ type: "goal", id: app.goalId, ...req });
}

function onGoalReply(r) {
  if (r.id !== app.goalId) return;  // an older request's answer
  const box = $("goal-reply");
  box.hidden = false;
  box.className = `reply ${r.accepted ? "accepted" : "rejected"}`;
  box.dataset.accepted = r.accepted;
  box.textContent = `${r.accepted ? "accepted" : "rejected"}: ${r.message}`;
}

$("set-goal").onclick = () => {
  const params = {};
  document.querySelectorAll("#goal-params select").forEach((s) => { params[s.dataset.param] = s.value; });
  requestGoal({ action: "set", goal: $("goal-select").value, params });
};
$("cancel-goal").onclick = () => requestGoal({ action: "cancel" });
document.querySelectorAll("#coupling-toggles input").forEach((box) => {
  box.onchange = () => NadNetwork.setKindVisible(box.dataset.kind, box.checked);
});
window.addEventListener("resize", () => {
  if (app.data.behaviors) NadDraw.gantt($("gantt"), app.data.behaviors, app.dt);
  if (app.hello) drawArena();
});

connect();
