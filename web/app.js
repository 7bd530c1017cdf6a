// The builder page: library, part designer, assembly editor, joint sliders, projection pane.
// The server holds the one assembly being edited; this page sends edits (HTTP, and slider
// moves over the websocket /api/live) and redraws from the state messages the server sends
// to every open page. Nothing here changes the robot on its own. See docs/builder.md.

import { project } from "./projection.js";
import { canvasPoint, drawWire, extentOf, orbit, pick, screenOf } from "./draw.js";

const $ = (id) => document.getElementById(id);
const DEG = Math.PI / 180;
const PICK_COLORS = ["#1b9e3e", "#e07b39"]; // primary, secondary

// ---- state ------------------------------------------------------------------------------
const st = {
  assembly: null, geometry: null, values: {}, points: new Float64Array(0), revision: -1,
  structure: -1, file: null, dirty: false, can_undo: false, can_redo: false,
  owner: [], lineColors: [], pointColors: [],
};
const defaultView = () => ({ kind: "perspective", distance: 5, azimuth: 30 * DEG, elevation: 20 * DEG });
let view = defaultView();
let fit = null; // kept while only joints move, so the picture does not jump
let selected = null;
let parts = []; // ids in parts/
const builder = {
  state: () => st, view: () => view, project, drawn: { revision: -1, time: 0 },
  latencies: [], messages: 0, setView: (v) => setView(v),
  // canvas positions of the drawn points, for clicking them (tests, scripts)
  screens: () => ({
    part: partDrawn ? Array.from(partDrawn.screen) : [],
    addParent: Array.from(parentScreen || []), addPart: Array.from(partScreen || []),
  }),
};
window.builder = builder;

// ---- server ------------------------------------------------------------------------------
/** fetch JSON; throws an Error carrying the server's sentence (for the page's modules too). */
export async function call(method, url, body) {
  const init = { method, headers: {} };
  if (body !== undefined) {
    init.headers["Content-Type"] = "application/json";
    init.body = JSON.stringify(body);
  }
  const r = await fetch(url, init);
  const text = await r.text();
  const data = text ? JSON.parse(text) : null;
  if (!r.ok) throw new Error((data && data.detail) || `${r.status} ${r.statusText}`);
  return data;
}

function status(text, error = false) {
  const s = $("status");
  s.textContent = text;
  s.className = error ? "error" : "ok";
}

async function act(what, fn) {
  try {
    await fn();
    if (what) status(what);
  } catch (e) {
    status(e.message, true);
  }
}

let socket = null;
let sent = null; // {time, revision} of the last slider move, for the latency figures
function connect() {
  const url = `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/api/live`;
  socket = new WebSocket(url);
  socket.onmessage = (event) => {
    const msg = JSON.parse(event.data);
    builder.messages++;
    if (msg.type === "error") status(msg.message, true);
    else if (msg.type === "state") receive(msg);
  };
  socket.onclose = () => setTimeout(connect, 1000);
}

function sendValues(values, gesture) {
  if (!socket || socket.readyState !== WebSocket.OPEN) return;
  sent = { time: performance.now(), revision: st.revision };
  socket.send(JSON.stringify({ type: "values", values, gesture }));
}

/** Fetch url and save what it answers under the server's file name (a sentence on refusal). */
async function download(url) {
  const r = await fetch(url);
  if (!r.ok) {
    const text = await r.text();
    let detail = `${r.status} ${r.statusText}`;
    try { detail = JSON.parse(text).detail || detail; } catch { /* not JSON */ }
    throw new Error(detail);
  }
  const name = /filename="([^"]+)"/.exec(r.headers.get("content-disposition") || "")?.[1] || "robot";
  const link = document.createElement("a");
  link.href = URL.createObjectURL(await r.blob());
  link.download = name;
  document.body.append(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(link.href), 10_000);
}

// ---- receiving state -------------------------------------------------------------------
function receive(msg) {
  window.dispatchEvent(new CustomEvent("builder:state", { detail: msg })); // for web/motion.js
  const full = "assembly" in msg;
  Object.assign(st, {
    revision: msg.revision, file: msg.file, dirty: msg.dirty, can_undo: msg.can_undo,
    can_redo: msg.can_redo, values: msg.values, points: decodePoints(msg.points),
    outlines: msg.outlines ? decodePoints(msg.outlines) : null,
  });
  if (full) {
    st.assembly = msg.assembly;
    st.geometry = msg.geometry;
    st.structure = msg.structure;
    indexGeometry();
    fit = null;
    rebuild();
  }
  updateToolbar();
  updateSliders();
  if (sent && msg.revision > sent.revision && msg.origin === "page") {
    const start = sent.time;
    sent = null;
    requestAnimationFrame(() => builder.latencies.push(performance.now() - start));
  }
  scheduleDraw();
}

/** The server's points: base64 of little-endian float32 x0 y0 z0 x1 ... */
function decodePoints(b64) {
  const text = atob(b64);
  const bytes = new Uint8Array(text.length);
  for (let i = 0; i < text.length; i++) bytes[i] = text.charCodeAt(i);
  return new Float32Array(bytes.buffer);
}

function indexGeometry() {
  const g = st.geometry;
  const owner = new Int32Array(g.offsets[g.offsets.length - 1]);
  for (let i = 0; i < g.limbs.length; i++) owner.fill(i, g.offsets[i], g.offsets[i + 1]);
  st.owner = owner;
  st.pointColors = Array.from(owner, (i) => g.colors[i]);
  st.lineColors = g.lines.map(([a]) => g.colors[owner[a]]);
  st.flatLines = g.lines.flat();
  st.outlineColors = (g.outline_owner || []).map((i) => g.colors[i]);
}

function limbOf(name) {
  return st.assembly.limbs.find((l) => l.name === name);
}

// ---- toolbar, library ------------------------------------------------------------------
function updateToolbar() {
  $("dirty").hidden = !st.dirty;
  $("file").textContent = st.file ? `robots/${st.file}.json` : "(not saved)";
  $("undo").disabled = !st.can_undo;
  $("redo").disabled = !st.can_redo;
  if (document.activeElement !== $("robot-name")) $("robot-name").value = st.assembly.name;
  document.title = `${st.dirty ? "● " : ""}${st.assembly.name} — Robot Builder`;
}

async function refreshLibrary() {
  const robots = (await call("GET", "/api/robots")).names;
  parts = (await call("GET", "/api/parts")).names;
  fillSelect($("robot-select"), robots.map((n) => [n, n]), st.file);
  fillPartSources();
}

function fillSelect(select, options, keep) {
  const value = keep ?? select.value;
  select.replaceChildren(...options.map(([v, label]) => new Option(label, v)));
  if (options.some(([v]) => v === value)) select.value = value;
}

function wireToolbar() {
  $("open").onclick = () => act("opened", async () => {
    const name = $("robot-select").value;
    if (!name) throw new Error("there are no robots in robots/ yet");
    if (st.dirty && !confirm("Discard the unsaved changes?")) return;
    await call("POST", `/api/robots/${encodeURIComponent(name)}/open`);
  });
  $("new").onclick = () => act("new robot", () => call("POST", "/api/new", { name: "untitled" }));
  $("save").onclick = () => act("saved", async () => {
    const name = st.file || $("save-as-name").value.trim() || st.assembly.name;
    await call("PUT", `/api/robots/${encodeURIComponent(name)}`);
    await refreshLibrary();
  });
  $("save-as").onclick = () => act("saved", async () => {
    const name = $("save-as-name").value.trim() || st.assembly.name;
    await call("PUT", `/api/robots/${encodeURIComponent(name)}`);
    await refreshLibrary();
  });
  $("robot-name").onchange = () => act("renamed", () =>
    call("PATCH", "/api/assembly", { name: $("robot-name").value }));
  $("import").onclick = () => $("import-file").click();
  $("import-file").onchange = () => act("imported", async () => {
    const file = $("import-file").files[0];
    $("import-file").value = "";
    if (!file) return;
    let data;
    try { data = JSON.parse(await file.text()); } catch {
      throw new Error(`${file.name} is not valid JSON`);
    }
    await call("POST", "/api/import", data);
  });
  $("export-format").onchange = () => { $("export").href = `/api/export?format=${$("export-format").value}`; };
  $("export").onclick = (e) => { e.preventDefault(); act("exported", () => download($("export").href)); };
  // The keys do not wait for the buttons to be enabled: the server decides (and says
  // "there is nothing to undo" when so), so quick presses are never lost.
  const undo = () => act("", () => call("POST", "/api/undo"));
  const redo = () => act("", () => call("POST", "/api/redo"));
  $("undo").onclick = undo;
  $("redo").onclick = redo;
  document.addEventListener("keydown", (e) => {
    if (!(e.ctrlKey || e.metaKey)) return;
    const t = e.target;
    const typing = t instanceof HTMLInputElement && t.type !== "range" && t.type !== "checkbox";
    if (typing) return; // let text fields keep their own undo
    const key = e.key.toLowerCase();
    if (key === "z" && !e.shiftKey) { e.preventDefault(); undo(); }
    else if ((key === "z" && e.shiftKey) || key === "y") { e.preventDefault(); redo(); }
  });
  for (const tab of document.querySelectorAll(".tabs button")) {
    tab.onclick = () => {
      for (const b of document.querySelectorAll(".tabs button")) b.classList.toggle("active", b === tab);
      $("panel-assembly").hidden = tab.dataset.tab !== "assembly";
      $("panel-part").hidden = tab.dataset.tab !== "part";
      drawPart();
    };
  }
}

// ---- assembly editor -------------------------------------------------------------------
function rebuild() {
  const a = st.assembly;
  if (selected && !limbOf(selected)) selected = null;
  // the tree
  const children = new Map();
  for (const l of a.limbs) {
    const key = l.parent ?? "";
    if (!children.has(key)) children.set(key, []);
    children.get(key).push(l);
  }
  const branch = (parent) => (children.get(parent) || []).map((l) => {
    const li = document.createElement("li");
    const b = document.createElement("button");
    b.textContent = l.name;
    b.dataset.testid = `limb-${l.name}`;
    b.className = l.name === selected ? "selected" : "";
    const kind = document.createElement("span");
    kind.className = "muted";
    kind.textContent = l.parent ? ` ${l.joint ?? "revolute"}` : " root";
    b.append(kind);
    b.onclick = () => { selected = l.name; rebuild(); };
    li.append(b);
    const sub = branch(l.name);
    if (sub.length) { const ul = document.createElement("ul"); ul.append(...sub); li.append(ul); }
    return li;
  });
  $("limb-tree").replaceChildren(...branch(""));
  const names = a.limbs.map((l) => [l.name, l.name]);
  fillSelect($("add-parent"), names);
  fillSelect($("limb-shape"), Object.keys(a.shapes).map((s) => [s, s]));
  fillSelect($("limb-parent"), [["", "(root)"], ...names.filter(([n]) => n !== selected)]);
  fillPartSources();
  fillEditor();
  rebuildSliders();
  drawPickers();
}

function unitOf(limb) {
  return (limb.joint ?? "revolute") === "prismatic" ? "m" : "°";
}
const toShown = (limb, x) => (unitOf(limb) === "°" ? x / DEG : x);
const fromShown = (limb, x) => (unitOf(limb) === "°" ? x * DEG : x);

function pointOptions(shapeName) {
  const shape = st.assembly.shapes[shapeName] || addShape.shape;
  if (!shape) return [];
  return shape.points.map((p, i) => [String(i), `${i}: (${p.map((c) => +c.toFixed(3)).join(", ")})`]);
}

function fillEditor() {
  const fs = $("limb-editor");
  const limb = selected && limbOf(selected);
  fs.disabled = !limb;
  $("limb-selected").textContent = limb ? limb.name : "(click a limb)";
  if (!limb) return;
  $("limb-name").value = limb.name;
  $("limb-shape").value = limb.shape;
  $("limb-parent").value = limb.parent ?? "";
  $("limb-joint").value = limb.joint ?? "revolute";
  fillHingeSelects();
  for (const u of document.querySelectorAll('[data-unit="limb"]')) u.textContent = unitOf(limb);
  $("limb-datum").value = +toShown(limb, limb.datum ?? 0).toFixed(6);
  $("limb-has-limits").checked = !!limb.limits;
  const lim = limb.limits || [-Math.PI, Math.PI];
  $("limb-min").value = +toShown(limb, lim[0]).toFixed(6);
  $("limb-max").value = +toShown(limb, lim[1]).toFixed(6);
}

function fillHingeSelects() {
  const limb = limbOf(selected);
  const parent = $("limb-parent").value;
  const root = !parent;
  for (const id of ["limb-p0", "limb-p1", "limb-q0", "limb-q1", "limb-joint", "limb-datum"]) $(id).disabled = root;
  const pShape = parent ? limbOf(parent).shape : null;
  fillSelect($("limb-p0"), pShape ? pointOptions(pShape) : [], String(limb.parent_points?.[0] ?? 0));
  fillSelect($("limb-p1"), pShape ? pointOptions(pShape) : [], String(limb.parent_points?.[1] ?? 1));
  const own = pointOptions($("limb-shape").value);
  fillSelect($("limb-q0"), own, String(limb.points?.[0] ?? 0));
  fillSelect($("limb-q1"), own, String(limb.points?.[1] ?? 1));
}

function wireEditor() {
  $("limb-parent").onchange = fillHingeSelects;
  $("limb-shape").onchange = fillHingeSelects;
  $("limb-apply").onclick = () => act("limb changed", async () => {
    const limb = limbOf(selected);
    const joint = $("limb-joint").value;
    const shown = { ...limb, joint };
    const parent = $("limb-parent").value || null;
    const patch = { name: $("limb-name").value.trim(), shape: $("limb-shape").value, parent };
    if (parent) {
      Object.assign(patch, {
        parent_points: [+$("limb-p0").value, +$("limb-p1").value],
        points: [+$("limb-q0").value, +$("limb-q1").value],
        joint,
        datum: fromShown(shown, +$("limb-datum").value),
      });
    }
    patch.limits = $("limb-has-limits").checked
      ? [fromShown(shown, +$("limb-min").value), fromShown(shown, +$("limb-max").value)]
      : null;
    await call("PATCH", `/api/limbs/${encodeURIComponent(limb.name)}`, patch);
    selected = patch.name;
  });
  $("limb-delete").onclick = () => act("limb removed", () =>
    call("DELETE", `/api/limbs/${encodeURIComponent(selected)}`));
}

// ---- adding a limb, with points picked on previews ------------------------------------
const addShape = { source: "", shape: null, name: "" };
const picks = { parent: [0, 1], part: [0, 1], nextParent: 0, nextPart: 0 };
let parentScreen = null, partScreen = null;

function fillPartSources() {
  if (!st.assembly) return;
  const robot = Object.keys(st.assembly.shapes).map((s) => [`robot:${s}`, `${s} (robot)`]);
  const lib = parts.map((p) => [`parts:${p}`, `${p} (parts/)`]);
  fillSelect($("add-shape"), [...robot, ...lib]);
  fillSelect($("part-load"), [...lib, ...robot]);
  if ($("add-shape").value !== addShape.source) loadAddShape().catch((e) => status(e.message, true));
}

async function loadShape(source) {
  const [where, name] = [source.slice(0, source.indexOf(":")), source.slice(source.indexOf(":") + 1)];
  if (where === "robot") return { name, shape: st.assembly.shapes[name], library: false };
  return { name, shape: await call("GET", `/api/parts/${encodeURIComponent(name)}`), library: true };
}

async function loadAddShape() {
  const source = $("add-shape").value;
  addShape.source = source;
  if (!source) { addShape.shape = null; drawPickers(); return; }
  const { name, shape, library } = await loadShape(source);
  Object.assign(addShape, { shape, name, library });
  picks.part = [0, Math.min(1, shape.points.length - 1)];
  drawPickers();
}

function parentShape() {
  const parent = $("add-parent").value;
  return parent && limbOf(parent) ? st.assembly.shapes[limbOf(parent).shape] : null;
}

const pickerView = (shape) => ({
  kind: "perspective", distance: Math.max(2, 4 * extentOf(shape.points.flat())),
  azimuth: 30 * DEG, elevation: 20 * DEG,
});

function shapeScene(shape, marks) {
  const pts = shape.points.flat();
  const color = shape.color || "#4a90d9";
  return {
    points: pts, lines: shape.lines.flat(), lineColors: shape.lines.map(() => color),
    pointColors: shape.points.map(() => color), labels: true, marks,
  };
}

function drawPickers() {
  const ps = parentShape();
  const pSel = [$("add-p0"), $("add-p1")], qSel = [$("add-q0"), $("add-q1")];
  if (ps) {
    const opts = ps.points.map((p, i) => [String(i), String(i)]);
    pSel.forEach((s, k) => { fillSelect(s, opts, String(picks.parent[k])); picks.parent[k] = +s.value; });
    const marks = { [picks.parent[0]]: PICK_COLORS[0], [picks.parent[1]]: PICK_COLORS[1] };
    parentScreen = drawWire($("add-parent-preview"), shapeScene(ps, marks), pickerView(ps)).screen;
  }
  if (addShape.shape) {
    const opts = addShape.shape.points.map((p, i) => [String(i), String(i)]);
    qSel.forEach((s, k) => { fillSelect(s, opts, String(picks.part[k])); picks.part[k] = +s.value; });
    const marks = { [picks.part[0]]: PICK_COLORS[0], [picks.part[1]]: PICK_COLORS[1] };
    partScreen = drawWire($("add-part-preview"), shapeScene(addShape.shape, marks),
      pickerView(addShape.shape)).screen;
  }
}

function wireAddLimb() {
  $("add-shape").onchange = () => act("", loadAddShape);
  $("add-parent").onchange = () => { picks.parent = [0, 1]; picks.nextParent = 0; drawPickers(); };
  for (const [k, id] of [[0, "add-p0"], [1, "add-p1"]]) $(id).onchange = () => { picks.parent[k] = +$(id).value; drawPickers(); };
  for (const [k, id] of [[0, "add-q0"], [1, "add-q1"]]) $(id).onchange = () => { picks.part[k] = +$(id).value; drawPickers(); };
  $("add-parent-preview").onclick = (e) => {
    const i = pick(parentScreen || [], ...canvasPoint($("add-parent-preview"), e));
    if (i < 0) return;
    picks.parent[picks.nextParent] = i;
    picks.nextParent = 1 - picks.nextParent;
    drawPickers();
  };
  $("add-part-preview").onclick = (e) => {
    const i = pick(partScreen || [], ...canvasPoint($("add-part-preview"), e));
    if (i < 0) return;
    picks.part[picks.nextPart] = i;
    picks.nextPart = 1 - picks.nextPart;
    drawPickers();
  };
  $("add-submit").onclick = () => act("limb added", async () => {
    if (!addShape.shape) throw new Error("choose a shape for the new limb first");
    const name = $("add-name").value.trim() || `limb ${st.assembly.limbs.length}`;
    const body = {
      name, shape: addShape.name, parent: $("add-parent").value,
      parent_points: picks.parent, points: picks.part, joint: $("add-joint").value,
    };
    if (addShape.library) body.new_shape = addShape.shape;
    await call("POST", "/api/limbs", body);
    selected = name;
    $("add-name").value = "";
  });
}

// ---- joint sliders ---------------------------------------------------------------------
let sliderKey = "";
let dragging = null; // the slider this page is moving: its value is not overwritten
let gesture = 0;
const tab = Math.random().toString(36).slice(2, 8);

function rebuildSliders() {
  const joints = st.geometry.joints;
  const key = JSON.stringify(joints.map((j) => [j.name, j.kind, j.min, j.max]));
  if (key === sliderKey) return;
  sliderKey = key;
  $("joints").replaceChildren(...joints.map((j) => {
    const deg = j.kind === "revolute";
    const row = document.createElement("div");
    row.className = "joint";
    const label = document.createElement("label");
    label.textContent = j.joint_name && j.joint_name !== j.name ? `${j.name} [${j.joint_name}]` : j.name;
    const input = document.createElement("input");
    Object.assign(input, {
      type: "range", min: deg ? j.min / DEG : j.min, max: deg ? j.max / DEG : j.max,
      step: deg ? 0.1 : 0.001,
    });
    input.dataset.testid = `slider-${j.name}`;
    input.dataset.joint = j.name;
    const out = document.createElement("output");
    out.dataset.testid = `joint-value-${j.name}`;
    const newGesture = () => { gesture++; dragging = input; };
    input.addEventListener("pointerdown", newGesture);
    input.addEventListener("keydown", (e) => { if (!e.repeat) newGesture(); });
    input.addEventListener("pointerup", () => { dragging = null; });
    input.addEventListener("blur", () => { dragging = null; });
    input.addEventListener("input", () => {
      dragging = input;
      const v = deg ? +input.value * DEG : +input.value;
      out.textContent = deg ? `${(+input.value).toFixed(1)}°` : `${(+input.value).toFixed(3)} m`;
      sendValues({ [j.name]: v }, `${tab}-${gesture}`);
    });
    label.append(input, out);
    row.append(label);
    return row;
  }));
}

function updateSliders() {
  for (const input of $("joints").querySelectorAll("input[type=range]")) {
    const name = input.dataset.joint;
    const limb = limbOf(name);
    if (!limb || !(name in st.values)) continue;
    const shown = toShown(limb, st.values[name]);
    if (input !== dragging) input.value = shown;
    input.nextSibling.textContent = unitOf(limb) === "°" ? `${shown.toFixed(1)}°` : `${shown.toFixed(3)} m`;
  }
}

// ---- projection pane ---------------------------------------------------------------------
let drawPending = false;
function scheduleDraw() {
  if (drawPending) return;
  drawPending = true;
  requestAnimationFrame(() => { drawPending = false; drawScene(); });
}

function drawScene() {
  if (!st.geometry) return;
  const scene = {
    points: st.points, lines: st.flatLines, lineColors: st.lineColors,
    pointColors: st.pointColors, labels: false,
    segments: st.outlines ? { points: st.outlines, colors: st.outlineColors } : null,
  };
  const drawn = drawWire($("projection"), scene, view, fit);
  fit = drawn.fit;
  builder.drawn = {
    revision: st.revision, time: performance.now(), view, xy: drawn.xy, visible: drawn.visible,
    fit,
  };
  $("projection").dispatchEvent(new CustomEvent("drawn", { detail: builder.drawn })); // overlays
}

function setView(v) {
  view = v;
  fit = null;
  $("view-kind").value = v.kind;
  $("view-distance").value = v.distance;
  $("view-azimuth").value = v.azimuth / DEG;
  $("view-elevation").value = v.elevation / DEG;
  $("view-distance-out").textContent = `${v.distance.toFixed(1)} m`;
  $("view-azimuth-out").textContent = `${(v.azimuth / DEG).toFixed(0)}°`;
  $("view-elevation-out").textContent = `${(v.elevation / DEG).toFixed(0)}°`;
  scheduleDraw();
}

function wireView() {
  const read = () => setView({
    kind: $("view-kind").value, distance: +$("view-distance").value,
    azimuth: +$("view-azimuth").value * DEG, elevation: +$("view-elevation").value * DEG,
  });
  for (const id of ["view-kind", "view-distance", "view-azimuth", "view-elevation"]) $(id).oninput = read;
  $("view-reset").onclick = () => setView(defaultView());
  // What viser draws (lines, solids, both): the server's viewer keeps it.
  call("GET", "/api/view").then((v) => { $("draw-mode").value = v.draw; })
    .catch(() => { $("draw-mode").parentElement.hidden = true; });
  $("draw-mode").onchange = () => act("", () => call("PUT", "/api/view", { draw: $("draw-mode").value }));
  orbit($("projection"), () => view, setView);
  setView(view);
}

// ---- part designer -----------------------------------------------------------------------
const part = { points: [[0, 0, 0], [0, 0, 0.3]], lines: [[0, 1]], color: "#4a90d9" };
// The part's body: item (its mesh field, as in the file) and info (from /api/meshes:
// vertices to pick, outline edges to draw), or null. Drawn under the points.
let partMesh = null;
let partView = { kind: "perspective", distance: 3, azimuth: 30 * DEG, elevation: 20 * DEG };
let lineStart = null;
let partDrawn = null;

function renderPartTables() {
  const rows = part.points.map((p, i) => {
    const tr = document.createElement("tr");
    const idx = document.createElement("td");
    idx.textContent = i;
    tr.append(idx);
    p.forEach((c, k) => {
      const td = document.createElement("td");
      const input = document.createElement("input");
      Object.assign(input, { type: "number", step: "0.01", value: c });
      input.dataset.testid = `pt-${i}-${"xyz"[k]}`;
      input.oninput = () => {
        const v = parseFloat(input.value);
        if (Number.isFinite(v)) { part.points[i][k] = v; drawPart(); }
      };
      td.append(input);
      tr.append(td);
    });
    const del = document.createElement("button");
    del.textContent = "✕";
    del.title = "Delete this point (and its lines)";
    del.dataset.testid = `pt-${i}-delete`;
    del.onclick = () => deletePoint(i);
    const td = document.createElement("td");
    td.append(del);
    tr.append(td);
    return tr;
  });
  $("part-points").tBodies[0].replaceChildren(...rows);
  $("part-lines").tBodies[0].replaceChildren(...part.lines.map(([a, b], k) => {
    const tr = document.createElement("tr");
    tr.dataset.testid = `line-${k}`;
    for (const text of [k, a, b]) {
      const td = document.createElement("td");
      td.textContent = text;
      tr.append(td);
    }
    const del = document.createElement("button");
    del.textContent = "✕";
    del.dataset.testid = `line-${k}-delete`;
    del.onclick = () => { part.lines.splice(k, 1); renderPartTables(); };
    const td = document.createElement("td");
    td.append(del);
    tr.append(td);
    return tr;
  }));
  drawPart();
}

function deletePoint(i) {
  part.points.splice(i, 1);
  part.lines = part.lines.filter(([a, b]) => a !== i && b !== i)
    .map(([a, b]) => [a - (a > i), b - (b > i)]);
  lineStart = null;
  renderPartTables();
}

function join(a, b) {
  const n = part.points.length;
  if (!(Number.isInteger(a) && Number.isInteger(b) && a >= 0 && b >= 0 && a < n && b < n)) {
    throw new Error(`a line must join two of the points 0 to ${n - 1}`);
  }
  if (a === b) throw new Error(`a line cannot join point ${a} to itself`);
  if (part.lines.some(([p, q]) => (p === a && q === b) || (p === b && q === a))) {
    throw new Error(`points ${a} and ${b} are already joined`);
  }
  part.lines.push([a, b]);
  renderPartTables();
}

function drawPart() {
  if ($("panel-part").hidden) return;
  part.color = $("part-color").value;
  const marks = lineStart === null ? {} : { [lineStart]: PICK_COLORS[0] };
  partView = { ...partView, distance: Math.max(partView.distance, 2 * extentOf(part.points.flat()) + 0.5) };
  const scene = shapeScene(part, marks);
  if (partMesh?.info) {
    const outline = partMesh.info.outline.flat(2);
    scene.segments = { points: outline, colors: partMesh.info.outline.map(() => "#9aa3ad") };
    scene.extent = Math.max(extentOf(part.points.flat()), extentOf(partMesh.info.vertices.flat()));
    partView = { ...partView, distance: Math.max(partView.distance, 2 * scene.extent + 0.5) };
  }
  partDrawn = drawWire($("part-preview"), scene, partView);
  partDrawn.vertices = partMesh?.info
    ? screenOf($("part-preview"), partMesh.info.vertices.flat(), partView, partDrawn.fit) : null;
  builder.partDrawn = partDrawn;
}

function partBody() {
  const body = { points: part.points, lines: part.lines, color: $("part-color").value };
  if (partMesh) body.mesh = partMesh.item;
  return body;
}

function showPartMesh() {
  $("part-mesh-name").textContent = partMesh
    ? `${partMesh.info ? partMesh.info.file : "mesh"}${partMesh.info ? ` (${partMesh.info.triangles} triangles)` : ""}`
    : "";
  $("part-mesh-remove").hidden = !partMesh;
  $("part-pick-row").hidden = !partMesh?.info;
  drawPart();
}

/** A mesh item's placing of a file point in the shape: its transform after its scale. */
function placer(item) {
  const T = item.transform || [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]];
  const k = item.scale || [1, 1, 1];
  return (p) => [0, 1, 2].map((r) => T[r][0] * k[0] * p[0] + T[r][1] * k[1] * p[1] + T[r][2] * k[2] * p[2] + T[r][3]);
}

/** The part's mesh field from a loaded shape: shown when it is one uploaded file. */
async function loadPartMesh(shape) {
  partMesh = null;
  if (shape.mesh) {
    partMesh = { item: shape.mesh, info: null };
    const items = Array.isArray(shape.mesh) ? shape.mesh : [shape.mesh];
    const file = items.length === 1 ? items[0].file : null;
    if (file && file.startsWith("meshes/")) {
      const info = await call("GET", `/api/meshes/${encodeURIComponent(file.slice(7))}`);
      const place = placer(items[0]);
      partMesh.info = { ...info, vertices: info.vertices.map(place), outline: info.outline.map((e) => e.map(place)) };
    }
  }
  showPartMesh();
}

function wirePart() {
  $("part-add-point").onclick = () => {
    const last = part.points[part.points.length - 1] || [0, 0, 0];
    part.points.push([last[0] + 0.1, last[1], last[2]]);
    renderPartTables();
  };
  $("part-add-line").onclick = () => act("", async () => join(parseInt($("line-a").value, 10), parseInt($("line-b").value, 10)));
  $("part-color").oninput = drawPart;
  const o = orbit($("part-preview"), () => partView, (v) => { partView = v; drawPart(); });
  $("part-mesh").onclick = () => $("part-mesh-file").click();
  $("part-mesh-file").onchange = () => act("mesh uploaded", async () => {
    const file = $("part-mesh-file").files[0];
    $("part-mesh-file").value = "";
    if (!file) return;
    const form = new FormData();
    form.append("file", file);
    const r = await fetch("/api/meshes", { method: "POST", body: form });
    const data = await r.json();
    if (!r.ok) throw new Error(data.detail || `${r.status} ${r.statusText}`);
    partMesh = { item: { file: data.file }, info: data };
    showPartMesh();
  });
  $("part-mesh-remove").onclick = () => { partMesh = null; $("part-pick-vertex").checked = false; showPartMesh(); };
  $("part-preview").addEventListener("click", (e) => {
    if (o.wasDrag() || !partDrawn) return;
    if ($("part-pick-vertex").checked && partDrawn.vertices) {
      const v = pick(partDrawn.vertices, ...canvasPoint($("part-preview"), e));
      if (v >= 0) {
        part.points.push([...partMesh.info.vertices[v]]);
        renderPartTables();
        status(`vertex ${v} added as point ${part.points.length - 1}`);
      }
      return;
    }
    const i = pick(partDrawn.screen, ...canvasPoint($("part-preview"), e));
    if (i < 0) return;
    if (lineStart === null || lineStart === i) { lineStart = lineStart === i ? null : i; drawPart(); return; }
    const a = lineStart;
    lineStart = null;
    act("", async () => join(a, i)).then(drawPart);
  });
  $("part-clear").onclick = () => {
    Object.assign(part, { points: [[0, 0, 0]], lines: [] });
    partMesh = null;
    showPartMesh();
    renderPartTables();
  };
  $("part-open").onclick = () => act("part loaded", async () => {
    const source = $("part-load").value;
    if (!source) throw new Error("there is no part to load");
    const { name, shape } = await loadShape(source);
    part.points = shape.points.map((p) => [...p]);
    part.lines = shape.lines.map((l) => [...l]);
    $("part-color").value = shape.color || "#4a90d9";
    $("part-name").value = name;
    await loadPartMesh(shape);
    renderPartTables();
  });
  $("part-save").onclick = () => act("part saved in parts/", async () => {
    await call("PUT", `/api/parts/${encodeURIComponent($("part-name").value.trim())}`, partBody());
    await refreshLibrary();
  });
  $("part-use").onclick = () => act("part added to the robot", () =>
    call("PUT", `/api/shapes/${encodeURIComponent($("part-name").value.trim())}`, partBody()));
}

// ---- start -------------------------------------------------------------------------------
wireToolbar();
wireEditor();
wireAddLimb();
wireView();
wirePart();
renderPartTables();
connect();
refreshLibrary().catch((e) => status(e.message, true));
