// The network as in the paper's Fig. 5: one row per neuron category, each neuron coloured by its
// state (inactive, motivated, excited), the couplings A, H, gamma and M drawn from the network file.
"use strict";

const NadNetwork = (() => {
  const SVGNS = "http://www.w3.org/2000/svg";
  const STATE = { i: "inactive", m: "motivated", e: "excited" };
  const R = 9, DX = 26, ROW_H = 78, LEFT = 92, TOP = 26;
  let net = null, nodes = [], edges = [], pos = [], states = "", u = [], m = [];
  let selected = null, svg = null, edgeSvg = null, tip = null;

  function el(name, attrs, parent) {
    const e = document.createElementNS(SVGNS, name);
    for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
    if (parent) parent.appendChild(e);
    return e;
  }

  function layout(description) {
    const rows = description.rows.map(() => []);
    for (const n of description.neurons) (rows[n.row] || rows[rows.length - 1]).push(n);
    const widest = Math.max(...rows.map((r) => r.length), 1);
    const width = LEFT + widest * DX + 20;
    const p = [];
    rows.forEach((row, k) => {
      const span = row.length * DX;
      const x0 = LEFT + (widest * DX - span) / 2 + DX / 2;
      row.forEach((n, j) => { p[n.index] = { x: x0 + j * DX, y: TOP + k * ROW_H }; });
    });
    return { rows, width, height: TOP + (rows.length - 1) * ROW_H + 26, pos: p };
  }

  function edgePath(a, b) {
    if (Math.abs(a.y - b.y) < 1) {  // same row: an arc above it
      const lift = Math.min(30, 8 + Math.abs(a.x - b.x) * 0.18);
      return `M${a.x},${a.y - R} Q${(a.x + b.x) / 2},${a.y - R - lift} ${b.x},${b.y - R}`;
    }
    const dir = b.y > a.y ? 1 : -1;
    const y1 = a.y + dir * R, y2 = b.y - dir * R, my = (y1 + y2) / 2;
    return `M${a.x},${y1} C${a.x},${my} ${b.x},${my} ${b.x},${y2}`;
  }

  function build(svgEl, edgeEl, tipEl, description) {
    svg = svgEl; edgeSvg = edgeEl; tip = tipEl; net = description;
    svg.textContent = ""; edgeSvg.textContent = "";
    const lay = layout(description);
    pos = lay.pos;
    for (const s of [svg, edgeSvg]) {
      s.setAttribute("viewBox", `0 0 ${lay.width} ${lay.height}`);
      s.setAttribute("preserveAspectRatio", "xMidYMid meet");
    }
    const defs = el("defs", {}, edgeSvg);
    const arrow = el("marker", { id: "arrow-exc", viewBox: "0 0 6 6", refX: 5, refY: 3,
      markerWidth: 5, markerHeight: 5, orient: "auto" }, defs);
    el("path", { d: "M0,0 L6,3 L0,6 z", fill: "#4cc38a" }, arrow);
    const ball = el("marker", { id: "ball-inh", viewBox: "0 0 6 6", refX: 3, refY: 3,
      markerWidth: 4, markerHeight: 4 }, defs);
    el("circle", { cx: 3, cy: 3, r: 2.6, fill: "#ff6b6b" }, ball);
    lay.rows.forEach((row, k) => {
      const y = TOP + k * ROW_H;
      el("line", { class: "rowline", x1: LEFT - 4, x2: lay.width - 8, y1: y, y2: y }, edgeSvg);
      const t = el("text", { class: "rowlabel", x: LEFT - 12, y: y + 4 }, edgeSvg);
      t.textContent = description.rows[k];
    });
    const edgeLayer = el("g", { id: "edges" }, edgeSvg);
    edges = [];
    for (const c of description.couplings) {
      if (c.kind === "M") continue;  // drawn as a ring on the source neuron
      const a = pos[c.from], b = pos[c.to];
      if (!a || !b) continue;
      const path = el("path", { class: `edge ${c.kind}`, d: edgePath(a, b),
        "marker-end": c.kind === "gamma" ? "url(#ball-inh)" : "url(#arrow-exc)" }, edgeLayer);
      path.dataset.kind = c.kind;
      edges.push({ c, path });
    }
    const nodeLayer = el("g", { id: "neurons" }, svg);
    nodes = description.neurons.map((n) => {
      const p = pos[n.index];
      const g = el("g", { class: "neuron inactive", transform: `translate(${p.x},${p.y})`,
        "data-index": n.index, "data-label": n.label, "data-category": n.category,
        "data-state": "inactive" }, nodeLayer);
      if (n.source > 0) { g.classList.add("source"); el("circle", { class: "ring", r: R + 3.5 }, g); }
      el("circle", { r: R }, g);
      el("text", {}, g).textContent = n.index;
      g.addEventListener("mouseenter", () => { highlight(n.index); showTip(n.index); });
      g.addEventListener("mouseleave", () => { highlight(selected); hideTip(); });
      g.addEventListener("click", (ev) => {
        ev.stopPropagation();
        selected = selected === n.index ? null : n.index;
        nodes.forEach((x, i) => x.classList.toggle("selected", i === selected));
        highlight(selected);
        if (selected !== null) showTip(n.index);
      });
      return g;
    });
    svg.addEventListener("click", () => { selected = null; nodes.forEach((x) => x.classList.remove("selected")); highlight(null); hideTip(); });
    states = ""; u = []; m = [];
  }

  function highlight(index) {
    edgeSvg.classList.toggle("dim", index !== null && index !== undefined);
    for (const { c, path } of edges) path.classList.toggle("hl", c.from === index || c.to === index);
  }

  function fmt(x) { return x === undefined ? "?" : (x >= 0 ? "+" : "") + x.toFixed(3); }

  function tipHtml(i) {
    const n = net.neurons[i];
    const st = STATE[states[i]] || "no state yet";
    const label = (j) => (net.neurons[j] ? net.neurons[j].label : j);
    const ins = net.couplings.filter((c) => c.to === i && c.kind !== "M");
    const list = (kind, name) => {
      const xs = ins.filter((c) => c.kind === kind).map((c) => `${label(c.from)} ${c.w}`);
      return xs.length ? `<div><b>${name}</b> ${xs.join(", ")}</div>` : "";
    };
    return `<div class="t-title">${n.index} ${n.label}</div>
      <div>${n.category} &middot; <span class="t-state" style="color:var(--${st})">${st}</span></div>
      <div>u = ${fmt(u[i])} &nbsp; m = ${fmt(m[i])}</div>
      ${n.self ? `<div>self ${n.self}</div>` : ""}${n.source ? `<div>goal source M = ${n.source}</div>` : ""}
      ${list("A", "and")}${list("H", "or")}${list("gamma", "inhibited by")}
      ${n.description ? `<div class="sub">${n.description}</div>` : ""}`;
  }

  function showTip(i) {
    tip.innerHTML = tipHtml(i);
    tip.hidden = false;
    tip.dataset.index = i;
    const box = svg.getBoundingClientRect(), wrap = svg.parentElement.getBoundingClientRect();
    const scale = Math.min(box.width / svg.viewBox.baseVal.width, box.height / svg.viewBox.baseVal.height);
    const offX = (box.width - svg.viewBox.baseVal.width * scale) / 2;
    const offY = (box.height - svg.viewBox.baseVal.height * scale) / 2;
    let x = box.left - wrap.left + offX + pos[i].x * scale + 14;
    let y = box.top - wrap.top + offY + pos[i].y * scale + 10;
    const w = tip.offsetWidth, h = tip.offsetHeight;
    if (x + w > wrap.width) x -= w + 28;
    if (y + h > wrap.height) y = Math.max(0, wrap.height - h);
    tip.style.left = `${x}px`; tip.style.top = `${y}px`;
  }

  function hideTip() {
    if (selected !== null) { showTip(selected); return; }
    tip.hidden = true;
  }

  function update(newStates, newU, newM) {
    for (let i = 0; i < nodes.length; i++) {
      const s = newStates[i];
      if (s !== states[i]) {
        const name = STATE[s] || "inactive";
        const g = nodes[i];
        g.classList.remove("inactive", "motivated", "excited");
        g.classList.add(name);
        g.dataset.state = name;
      }
    }
    states = newStates; u = newU; m = newM;
    if (!tip.hidden && tip.dataset.index !== undefined) tip.innerHTML = tipHtml(+tip.dataset.index);
  }

  function setKindVisible(kind, visible) {
    if (kind === "M") { svg.classList.toggle("no-sources", !visible);
      nodes.forEach((g) => { const r = g.querySelector(".ring"); if (r) r.style.display = visible ? "" : "none"; });
      return; }
    for (const { c, path } of edges) if (c.kind === kind) path.classList.toggle("hidden-kind", !visible);
  }

  return { build, update, setKindVisible };
})();
