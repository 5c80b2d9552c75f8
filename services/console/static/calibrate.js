// Colour calibration in the camera panel: grab the live frame, drag rectangles (or click) on it
// naming their colour (or show the floor, then each brick and patch in turn, and let vision find
// them), fit with vision's fitter, look at each colour's mask, save the TOML.
// Everything lives on the console server (/calibration/...): this page only draws and asks.
"use strict";

(function () {
  const $ = (id) => document.getElementById(id);
  const esc = (s) => String(s).replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" }[c]));
  // location.search carries the token (?token=...) when the console needs one
  const url = (path) => path + location.search;
  const calib = { state: null, frame: null, color: null, image: null, drag: null, liveTimer: null,
    step: 0, found: [] };
  window.nadCalibration = calib;  // for tests

  const sheet = document.createElement("div");
  sheet.id = "calib";
  sheet.className = "calib";
  sheet.hidden = true;
  sheet.innerHTML = `
    <div class="calib-head">
      <h2>Colour calibration <span class="sub" id="calib-folder"></span></h2>
      <button id="calib-close" title="back to the console (the frames and marks stay)">close</button>
    </div>
    <div class="calib-body">
      <div class="calib-side">
        <div class="camera-wrap"><img id="calib-live" alt=""></div>
        <button id="calib-grab" class="primary" title="keep the newest camera frame to mark it">Grab frame</button>
        <div class="hint" id="calib-counts"></div>
        <h3>colour to mark</h3>
        <div id="calib-colors" class="calib-colors"></div>
        <p class="hint">Drag a rectangle inside a brick or patch (or click: a small square), after
          choosing its colour; mark plain floor too. Several frames, under the robot's light.</p>
        <h3>marks on this frame</h3>
        <ol id="calib-marks" class="calib-marks"></ol>
        <button id="calib-drop" title="remove this frame and its marks (from the folder too)">Remove this frame</button>
        <h3>or show each in turn</h3>
        <div id="calib-show" class="calib-show">
          <p class="hint" id="calib-show-step"></p>
          <div class="buttons">
            <button id="calib-show-take" class="primary" title="keep the newest camera frame as this step and find the colour in it">Capture</button>
            <button id="calib-show-skip" title="go on to the next colour without capturing this one">skip</button>
          </div>
          <ol id="calib-show-done" class="calib-marks"></ol>
        </div>
      </div>
      <div class="calib-main"><div class="calib-work">
        <div id="calib-frames" class="calib-frames"></div>
        <div class="calib-canvas-wrap"><canvas id="calib-canvas"></canvas>
          <div id="calib-empty" class="empty">no frame grabbed yet</div></div>
        <div id="calib-error" class="reply rejected" hidden></div>
        <div class="buttons calib-actions">
          <button id="calib-fit" class="primary" title="run vision's fitter (nad vision calibrate) on every frame and mark">Fit</button>
          <input id="calib-save-name" value="vision.toml" spellcheck="false" title="file name, written into the calibration folder">
          <button id="calib-save" title="write the fitted vision TOML into the calibration folder">Save</button>
        </div></div>
        <div class="calib-results">
        <div id="calib-saved" class="reply accepted" hidden></div>
        <div id="calib-refusal" class="reply rejected" hidden></div>
        <pre id="calib-result" hidden></pre>
        <div id="calib-masks" class="calib-masks"></div>
        <p class="hint" id="calib-terminal"></p>
      </div></div>
    </div>`;
  document.body.appendChild(sheet);

  async function api(path, body) {
    const opts = body === undefined ? {} : {
      method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body),
    };
    const r = await fetch(url(path), opts);
    let data;
    try { data = await r.json(); } catch (e) { data = { error: `${r.status} ${r.statusText}` }; }
    if (!r.ok) throw new Error(data.error || `${r.status} ${r.statusText}`);
    return data;
  }

  function showError(err) {
    const box = $("calib-error");
    box.hidden = !err;
    box.textContent = err ? String(err.message || err) : "";
  }

  async function act(path, body) {
    try {
      const s = await api(path, body);
      showError(null);
      render(s);
      return s;
    } catch (err) { showError(err); return null; }
  }

  const palette = () => ((window.nadConsole && window.nadConsole.hello) || {}).palette || {};
  const ink = (name, s) => (name === s.floor ? "#9aa4b2" : palette()[name] || "#fff");

  function render(s) {
    calib.state = s;
    $("calib-folder").textContent = s.folder ? `in ${s.folder}` : "(a temporary folder, made at the first grab)";
    $("calib-counts").textContent = `${s.frames.length}/${s.limits.frames} frames · ${s.marks.length}/${s.limits.marks} marks`;
    if (calib.color === null) calib.color = s.colors.length ? s.colors[0].name : s.floor;
    const names = [...s.colors.map((c) => c.name), s.floor];
    $("calib-colors").innerHTML = names.map((n) => `<button class="calib-color${n === calib.color ? " on" : ""}" data-color="${esc(n)}">
      <span class="sw" style="background:${ink(n, s)}"></span>${esc(n)}</button>`).join("");
    document.querySelectorAll(".calib-color").forEach((b) => { b.onclick = () => { calib.color = b.dataset.color; render(calib.state); }; });
    if (calib.frame === null || calib.frame >= s.frames.length) calib.frame = s.frames.length ? s.frames.length - 1 : null;
    if (s.grabbed !== undefined) { calib.frame = s.grabbed; delete s.grabbed; }
    const count = (i) => s.marks.filter((m) => m.frame === i).length;
    const frames = s.frames.map((f) => f.name).join("|");
    if (frames !== calib.framesKey) {  // new pictures only when the frames changed
      calib.framesKey = frames;
      $("calib-frames").innerHTML = s.frames.map((f) => `<img class="thumb" data-index="${f.index}" src="${url(`/calibration/frames/${f.index}.png`)}">`).join("");
      document.querySelectorAll("#calib-frames .thumb").forEach((t) => { t.onclick = () => { calib.frame = Number(t.dataset.index); render(calib.state); }; });
    }
    document.querySelectorAll("#calib-frames .thumb").forEach((t) => {
      const i = Number(t.dataset.index);
      t.classList.toggle("on", i === calib.frame);
      t.title = `${s.frames[i].name}: ${count(i)} marks`;
    });
    const mine = s.marks.filter((m) => m.frame === calib.frame);
    $("calib-marks").innerHTML = mine.length ? mine.map((m) => `<li data-index="${m.index}"><span class="sw" style="background:${ink(m.color, s)}"></span>
      ${esc(m.color)} <span class="sub">[${m.rect.join(", ")}]</span><button class="x" title="remove this mark" data-index="${m.index}">×</button></li>`).join("")
      : `<li class="empty">none</li>`;
    document.querySelectorAll("#calib-marks button.x").forEach((b) => { b.onclick = () => act("/calibration/marks/delete", { index: Number(b.dataset.index) }); });
    $("calib-drop").disabled = calib.frame === null;
    loadFrame();
    renderShow(s);
    renderFit(s);
    $("calib-terminal").textContent = s.terminal ? `The same files in the terminal: ${s.terminal}` : "";
  }

  // ---- show in turn: plain floor, then each colour; vision finds each in its frame ----------------
  const steps = (s) => [s.floor, ...s.colors.map((c) => c.name)];
  function howTo(name, s) {
    if (name === s.floor) return "Point the camera at plain floor, nothing else in view";
    const c = s.colors.find((x) => x.name === name);
    return c && c.kind === "ground" ? `Put the camera over the ${name} patch, filling most of the view`
      : `Put the ${name} brick on the floor in front of the camera (or hold it by an edge), filling a good part of the view`;
  }
  function renderShow(s) {
    const all = steps(s), name = all[calib.step];
    $("calib-show-step").textContent = name === undefined
      ? "Every colour shown: press Fit." : `${calib.step + 1}/${all.length}: ${howTo(name, s)}, then Capture.`;
    $("calib-show-take").disabled = name === undefined;
    $("calib-show-skip").disabled = name === undefined || name === s.floor;
    $("calib-show-take").dataset.color = name || "";
    $("calib-show-done").innerHTML = calib.found.map((f) => `<li><span class="sw" style="background:${ink(f.color, s)}"></span>
      ${esc(f.color)} <span class="sub">${f.pixels} px, ${f.marks} marks</span></li>`).join("");
  }
  $("calib-show-take").onclick = async () => {
    const color = steps(calib.state)[calib.step];
    const s = await act("/calibration/show", { color });
    if (s && s.shown) { calib.found.push(s.shown); calib.step += 1; renderShow(s); }
  };
  $("calib-show-skip").onclick = () => { calib.step += 1; renderShow(calib.state); };

  function renderFit(s) {
    const f = s.fit, refusal = $("calib-refusal"), result = $("calib-result"), masks = $("calib-masks");
    $("calib-saved").hidden = !(f && f.ok && f.current && f.number === calib.savedFit);
    refusal.hidden = !(f && !f.ok);
    result.hidden = !(f && f.ok);
    if (!f) { masks.innerHTML = ""; calib.masksKey = null; return; }
    const stale = f.current ? "" : " (the frames or marks changed since: fit again)";
    if (!f.ok) {
      refusal.textContent = `refused${stale}: ${f.refused}`;
      refusal.dataset.colors = f.colors.join(",");
      masks.innerHTML = ""; calib.masksKey = null;
      return;
    }
    result.textContent = f.lines.join("\n") + stale;
    if (calib.masksKey === f.number) return;  // this fit's pictures are up already
    calib.masksKey = f.number;
    masks.dataset.fit = f.number;
    masks.innerHTML = f.colors.map((c) => `<div class="calib-mask-row" data-color="${esc(c.name)}">
      <span class="colorchip" style="background:${ink(c.name, s)}">${esc(c.name)}</span>
      ${c.pixels === undefined || c.pixels === null ? '<span class="sub">kept</span>' : ""}
      ${Array.from({ length: c.frames }, (_, i) => `<img src="${url(`/calibration/masks/${f.number}/${encodeURIComponent(c.name)}/${i}.png`)}" title="frame ${i}">`).join("")}</div>`).join("");
  }

  // ---- the frame being marked --------------------------------------------------------------------
  function loadFrame() {
    const s = calib.state, canvas = $("calib-canvas");
    $("calib-empty").hidden = calib.frame !== null;
    canvas.hidden = calib.frame === null;
    if (calib.frame === null) return;
    const f = s.frames[calib.frame], key = `${f.index}:${f.name}`;
    if (calib.image && calib.image.key === key) { drawFrame(); return; }
    const img = new Image();
    img.onload = () => { calib.image = { key, img, w: f.width, h: f.height }; drawFrame(); };
    img.src = url(`/calibration/frames/${f.index}.png`);
  }

  function drawFrame() {
    const canvas = $("calib-canvas"), im = calib.image, s = calib.state;
    if (!im || calib.frame === null) return;
    const k = Math.max(1, Math.floor(640 / im.w));
    if (canvas.width !== im.w * k) { canvas.width = im.w * k; canvas.height = im.h * k; }
    const ctx = canvas.getContext("2d");
    ctx.imageSmoothingEnabled = false;
    ctx.drawImage(im.img, 0, 0, canvas.width, canvas.height);
    ctx.font = "bold 12px system-ui";
    // the colours a refused fit names are outlined in red: the marks to look at again
    const refused = s.fit && !s.fit.ok ? s.fit.colors : [];
    for (const m of s.marks.filter((x) => x.frame === calib.frame)) {
      const [x, y, w, h] = m.rect, bad = refused.includes(m.color);
      ctx.lineWidth = 4; ctx.strokeStyle = "#000a";  // a dark halo: visible on its own colour
      ctx.strokeRect(x * k, y * k, w * k, h * k);
      ctx.lineWidth = 2; ctx.strokeStyle = bad ? "#f85149" : ink(m.color, s);
      ctx.strokeRect(x * k, y * k, w * k, h * k);
      ctx.fillStyle = "#000"; ctx.fillText(m.color, x * k + 3, Math.max(13, y * k - 2));
      ctx.fillStyle = bad ? "#f85149" : ink(m.color, s);
      ctx.fillText(m.color, x * k + 2, Math.max(12, y * k - 3));
    }
    const d = calib.drag;
    if (d) {
      ctx.setLineDash([4, 3]);
      ctx.strokeStyle = ink(calib.color, s);
      const r = dragRect(d);
      ctx.strokeRect(r[0] * k, r[1] * k, r[2] * k, r[3] * k);
      ctx.setLineDash([]);
    }
  }

  // frame pixel under the pointer (fractional), clamped to the frame
  function at(ev) {
    const canvas = $("calib-canvas"), box = canvas.getBoundingClientRect(), im = calib.image;
    const x = (ev.clientX - box.left) * im.w / box.width, y = (ev.clientY - box.top) * im.h / box.height;
    return [Math.min(Math.max(x, 0), im.w), Math.min(Math.max(y, 0), im.h)];
  }

  function dragRect(d) {
    const x0 = Math.floor(Math.min(d.a[0], d.b[0])), y0 = Math.floor(Math.min(d.a[1], d.b[1]));
    const x1 = Math.ceil(Math.max(d.a[0], d.b[0])), y1 = Math.ceil(Math.max(d.a[1], d.b[1]));
    return [x0, y0, Math.max(1, x1 - x0), Math.max(1, y1 - y0)];
  }

  const canvas = $("calib-canvas");
  canvas.addEventListener("mousedown", (ev) => {
    if (!calib.image) return;
    const p = at(ev);
    calib.drag = { a: p, b: p };
    ev.preventDefault();
  });
  window.addEventListener("mousemove", (ev) => {
    if (!calib.drag) return;
    calib.drag.b = at(ev);
    drawFrame();
  });
  window.addEventListener("mouseup", (ev) => {
    const d = calib.drag;
    if (!d) return;
    calib.drag = null;
    d.b = at(ev);
    const box = canvas.getBoundingClientRect(), px = box.width / calib.image.w;
    const moved = Math.hypot(d.b[0] - d.a[0], d.b[1] - d.a[1]) * px;  // screen pixels
    const body = { frame: calib.frame, color: calib.color };
    if (moved < 4) body.point = [Math.min(calib.image.w - 1, Math.floor(d.a[0])), Math.min(calib.image.h - 1, Math.floor(d.a[1]))];
    else {
      const r = dragRect(d);
      body.rect = [r[0], r[1], Math.min(r[2], calib.image.w - r[0]), Math.min(r[3], calib.image.h - r[1])];
    }
    act("/calibration/marks", body);
  });

  // ---- actions -----------------------------------------------------------------------------------
  function open() {
    sheet.hidden = false;
    act("/calibration");
    const live = () => { const src = $("camera").getAttribute("src"); if (src && $("calib-live").getAttribute("src") !== src) $("calib-live").src = src; };
    live();
    calib.liveTimer = setInterval(live, 200);
  }
  function close() {
    sheet.hidden = true;
    clearInterval(calib.liveTimer);
  }
  $("calib-open").onclick = open;
  $("calib-close").onclick = close;
  $("calib-grab").onclick = () => act("/calibration/grab", {});
  $("calib-drop").onclick = () => { if (calib.frame !== null) act("/calibration/frames/delete", { frame: calib.frame }); };
  $("calib-fit").onclick = async () => {
    const b = $("calib-fit");
    b.disabled = true; b.textContent = "fitting…";
    try { await act("/calibration/fit", {}); } finally { b.disabled = false; b.textContent = "Fit"; }
  };
  $("calib-save").onclick = async () => {
    const s = await act("/calibration/save", { name: $("calib-save-name").value.trim() });
    const box = $("calib-saved");
    box.hidden = !s;
    if (s) {
      calib.savedFit = s.fit.number;
      box.hidden = false;
      box.dataset.path = s.saved;
      box.textContent = `wrote ${s.saved}\nrun vision with it: ${s.command}`;
    }
  };
}());
