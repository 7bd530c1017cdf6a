// The builder page: library, part designer, assembly editor, joint sliders, projection pane.
// The server holds the one assembly being edited; this page sends edits (HTTP, and slider
// moves over the websocket /api/live) and redraws from the state messages the server sends
// to every open page. Nothing here changes the robot on its own. See docs/builder.md.

import { project } from "./projection.js";
import { PART_COLOR, canvasPoint, drawWire, extentOf, orbit, pick, screenOf } from "./draw.js";
import { coordinate, drawZoomed, pickIn3D, zoomable } from "./picker.js";

const $ = (id) => document.getElementById(id);
const DEG = Math.PI / 180;
const PICK_COLORS = ["#1b9e3e", "#e07b39"]; // primary, secondary

// ---- state ------------------------------------------------------------------------------
const st = {
  assembly: null, geometry: null, values: {}, points: new Float64Array(0), revision: -1,
  structure: -1, file: null, dirty: false, can_undo: false, can_redo: false,
  owner: [], lineColors: [], pointColors: [], colliding: new Set(),
};
const defaultView = () => ({ kind: "perspective", distance: 5, azimuth: 30 * DEG, elevation: 20 * DEG });
let view = defaultView();
let fit = null; // kept while only joints move, so the picture does not jump
let selected = null;
let parts = []; // part names, the workspace's and the library's
let robotsListing = { workspace: [], library: [], edit_library: false };
let partsListing = { workspace: [], library: [], edit_library: false };
let busyCount = 0;
let shownFile; // the file the Open list was last set to
const builder = {
  state: () => st, view: () => view, project, drawn: { revision: -1, time: 0 },
  latencies: [], messages: 0, setView: (v) => setView(v), busy: () => busyCount,
  redraw: () => scheduleDraw(), // the projection again, its overlays too (web/kinematics.js)
  // the last self-collision report: the server pushes only a change of verdict, and a
  // page starts with nothing colliding (routers/live.py)
  collisions: { colliding: false, limbs: [], pairs: [], closest: null, error: null },
  // canvas positions of the drawn points, for clicking them (tests, scripts)
  screens: () => ({
    part: partDrawn ? Array.from(partDrawn.screen) : [],
    addParent: Array.from(parentScreen || []), addPart: Array.from(partScreen || []),
  }),
};
window.builder = builder;
builder.redraw = () => scheduleDraw(); // for the panels that overlay the projection (web/reach.js)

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
  let data = null;
  try { data = text ? JSON.parse(text) : null; } catch { data = null; }
  if (!r.ok) {
    const e = new Error((data && data.detail) || `the server answered ${r.status} ${r.statusText}`);
    e.status = r.status;
    throw e;
  }
  return data;
}

/** The status line: one line, fixed height (a click shows the whole text above it).
 *  kind: false or "ok", true or "error", "working". */
export function status(text, kind = false) {
  const s = $("status");
  s.textContent = text;
  s.title = text ? `${text}\n(click to read it all)` : "";
  s.className = kind === true || kind === "error" ? "error" : kind === "working" ? "working" : "ok";
}

/** Wait this long before the whole page takes the progress cursor (ms): restyling every
 *  element for it costs ~5 ms each way, on every click, and a quick answer needs none. */
const BUSY_CURSOR_AFTER = 300;
let busyCursor = null;

/** Run fn with the busy mark on (shown at once, so every click has an answer within a
 *  frame), and the progress cursor over the page once it has taken BUSY_CURSOR_AFTER. */
export async function withBusy(fn) {
  if (busyCount++ === 0) {
    busyCursor = setTimeout(() => document.body.classList.add("busy"), BUSY_CURSOR_AFTER);
  }
  $("busy").hidden = false;
  try {
    return await fn();
  } finally {
    if (--busyCount === 0) {
      clearTimeout(busyCursor);
      document.body.classList.remove("busy");
      $("busy").hidden = true;
    }
  }
}

async function act(what, fn, doing = "") {
  if (doing) status(`${doing}…`, "working");
  try {
    await withBusy(fn);
    if (what) status(what);
  } catch (e) {
    status(e.message, true);
  }
}

// ---- checking input at the field ---------------------------------------------------------
const SAFE_NAME = /^[A-Za-z0-9][A-Za-z0-9_. -]{0,99}$/;

/** The sentence beside a field (testid-error), or none; marks the field itself too. */
function fieldError(testid, sentence, inputs = [testid]) {
  for (const id of inputs) {
    const input = document.querySelector(`[data-testid="${id}"]`);
    if (input) input.classList.toggle("invalid", !!sentence);
  }
  const err = document.querySelector(`[data-testid="${testid}-error"]`);
  if (err) { err.textContent = sentence || ""; err.hidden = !sentence; }
  return sentence;
}

/** Why a file name cannot be used (the server's rule), or null. */
function nameProblem(name, what = "file") {
  const stem = name.endsWith(".json") ? name.slice(0, -5) : name;
  if (!stem) return `give the ${what} a name`;
  if (!SAFE_NAME.test(stem) || stem.includes("..")) {
    return `file name '${name}' is not allowed: use letters, digits, spaces, '_', '-' and '.', ` +
      "at most 100 characters, no folders";
  }
  return null;
}

/** A checked file name from a field: throws the sentence (and shows it beside the field). */
function checkedName(testid, name, what) {
  const problem = nameProblem(name, what);
  fieldError(testid, problem);
  if (problem) throw new Error(problem);
  return name.endsWith(".json") ? name.slice(0, -5) : name;
}

/** {value} for a finite number, {blank: true} for an empty field, {error: sentence} else. */
export function parseNumber(text, what) {
  const t = String(text).trim();
  if (t === "") return { blank: true };
  const v = Number(t);
  if (Number.isNaN(v)) return { error: `${what}: '${t}' is not a number` };
  if (!Number.isFinite(v)) return { error: `${what}: ${t} is too large to be a number here` };
  return { value: v };
}

/** A joint's typed value in its shown unit (degrees; metres), with an optional unit:
 *  `30`, `30deg`, `30°`, `0.5rad` for a revolute joint, `0.1`, `0.1m`, `100mm` for a
 *  prismatic one. {value} in the shown unit, {blank: true}, or {error: sentence}. */
export function parseJointValue(text, what, degrees) {
  const t = String(text).trim().toLowerCase().replace(/\s+/g, "");
  const units = degrees ? { "°": 1, deg: 1, degrees: 1, rad: 180 / Math.PI } : { m: 1, mm: 1e-3, cm: 1e-2 };
  const m = /^(.*?)(°|degrees|deg|rad|mm|cm|m)?$/.exec(t);
  if (m[2] && !(m[2] in units)) {
    return { error: `${what}: '${text.trim()}' has a unit this joint does not take (use ${Object.keys(units).join(", ")})` };
  }
  const n = parseNumber(m[1], what);
  if (n.error && m[2]) return { error: `${what}: '${text.trim()}' is not a number` };
  if (n.error || n.blank) return n;
  return { value: n.value * (m[2] ? units[m[2]] : 1) };
}

/** x with ``digits`` decimals, never "-0.0" (a value a hair below zero shows as 0). */
/** A new element: ``tag`` with ``props`` (``dataset`` merged into its data-*) and
 *  ``children`` appended (the panels' tables and lists, web/kinematics.js, web/reach.js). */
export const el = (tag, { dataset = {}, ...props } = {}, ...children) => {
  const e = Object.assign(document.createElement(tag), props);
  Object.assign(e.dataset, dataset);
  e.append(...children);
  return e;
};

export function fixed(x, digits) {
  const text = (+x).toFixed(digits);
  return /^-0\.?0*$/.test(text) ? text.slice(1) : text;
}

let socket = null;
let sent = null; // {time, revision} of the last slider move, for the latency figures
// The socket's life: a page whose server went away (a restart, a crash) says so, connects
// again, then shows the server's state: its status, panels and 3D view (viser's page,
// reloaded: the new server's viser is another), and any unsaved changes it kept.
const link = { open: false, lost: false };
function connect() {
  const url = `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/api/live`;
  socket = new WebSocket(url);
  socket.onopen = () => { link.open = true; };
  socket.onmessage = (event) => {
    const msg = JSON.parse(event.data);
    builder.messages++;
    if (msg.type === "error") { status(msg.message, true); updateSliders(true); }
    else if (msg.type === "state") receive(msg);
    else if (msg.type === "playback") playback(msg.playback, false);
    else if (msg.type === "collisions") collided(msg);
    else if (msg.type === "workspace") { // a cloud sampled in any tab: for web/kinematics.js
      window.dispatchEvent(new CustomEvent("builder:workspace", { detail: msg }));
    }
    else if (msg.type === "cloud") window.dispatchEvent(new CustomEvent("builder:cloud", { detail: msg }));
    else if (msg.type === "pick") window.dispatchEvent(new CustomEvent("builder:pick", { detail: msg }));
    else if (msg.type === "draw") drawModeFrom(msg.draw);
  };
  socket.onclose = () => {
    if (link.open) { // it was connected: say so once, where the user looks
      link.lost = true;
      status("the server is not answering (stopped or restarting?): connecting again…", "working");
    }
    link.open = false;
    setTimeout(connect, 1000);
  };
}

/** The first state after (re)connecting: after a lost connection, say what the server
 *  holds now and reload the 3D view; every time, offer back unsaved changes it kept. */
function connected(msg) {
  if (link.lost) {
    link.lost = false;
    toldRevision = -1;
    status(`connected again: the server holds ${msg.file ? `${msg.file}.json` : `${msg.assembly.name} (not saved)`}` +
      `${msg.dirty ? " with unsaved changes" : ""}`);
    loadViewer(); // viser's page anew, on the new server
  }
  offerRestore().catch((e) => status(e.message, true));
}

/** Unsaved changes a former server kept (app/server/journal.py): ask to restore them. */
async function offerRestore() {
  const { offer } = await call("GET", "/api/journal");
  const dialog = $("restore");
  if (!offer || dialog.open) return;
  const what = offer.file ? offer.file.slice(offer.file.indexOf("/") + 1) : offer.name;
  const when = offer.time ? ` (kept ${new Date(offer.time).toLocaleString()})` : "";
  const choice = await ask("restore", `Restore unsaved changes to ${what}?${when}`);
  if (choice === "restore") {
    await act("", () => call("POST", "/api/journal/restore"), "restoring the unsaved changes");
  } else if (choice === "discard") {
    await act("the unsaved changes of the last run were discarded", () => call("POST", "/api/journal/discard"));
  } else {
    status("not restored yet: reload the page to be asked again");
  }
}

/** Show the page's dialog ``id`` with ``text``; resolves to the value of the button
 *  pressed ("" for Cancel or Escape). The dialog opens at once (before any await). */
function ask(id, text) {
  const dialog = $(id);
  $(`${id}-text`).textContent = text;
  dialog.returnValue = "";
  dialog.showModal();
  return new Promise((resolve) => {
    dialog.addEventListener("close", () => resolve(dialog.returnValue), { once: true });
  });
}

/** Before ``doing`` drops the robot being edited: when it has unsaved changes, ask
 *  (Save, Discard, Cancel). True to go on (saved, or discarded), false when cancelled
 *  (the status says so). Throws when the save failed (nothing is dropped). */
async function keepUnsaved(doing) {
  if (!st.dirty || st.revision === pristine) return true; // a New robot not yet touched

  const choice = await ask("unsaved", `${st.assembly.name} has unsaved changes. Save them before ${doing}?`);
  if (choice === "discard") return true;
  if (choice === "save") { status(await saveCurrent()); return true; }
  status(`${doing} cancelled: the unsaved changes are kept`);
  return false;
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
// What every page says when the session changed this way (from this page or another):
// the status line follows the session, like every other view.
// A page that made the change itself may say more (the import's folder and warnings):
// the session's words for that revision, arriving after, do not replace its own.
let toldRevision = -1;
let pristine = -1; // the revision of a New robot, nothing to keep until it changes
const SAID = {
  open: (m) => (m.file ? `opened ${m.file}.json` : "opened a chain file (Save as keeps it as an assembly)"),
  new: () => "new robot (not saved yet)",
  import: () => "imported (not saved yet)",
  undo: () => "undone", redo: () => "redone",
  delete: () => "its file was deleted: the robot is not saved anywhere now",
  rename: (m) => `its file is now ${m.file}.json`,
  restore: (m) => `restored the unsaved changes${m.file ? ` to ${m.file}.json` : ""} (Undo shows the saved file)`,
};

/** The server's playhead of the planned motion, pushed to every page (for web/motion.js);
 *  fresh: the first after (re)connecting, which starts the order of versions anew. */
function playback(status, fresh) {
  window.dispatchEvent(new CustomEvent("builder:playback", { detail: { status, fresh } }));
}

function receive(msg) {
  window.dispatchEvent(new CustomEvent("builder:state", { detail: msg })); // for web/motion.js
  if (msg.playback) playback(msg.playback, msg.origin === "current");
  const full = "assembly" in msg;
  Object.assign(st, {
    revision: msg.revision, file: msg.file, dirty: msg.dirty, can_undo: msg.can_undo,
    can_redo: msg.can_redo, values: msg.values, points: decodePoints(msg.points),
  });
  if (full) {
    st.assembly = msg.assembly;
    st.geometry = msg.geometry;
    st.structure = msg.structure;
    st.outlineLocal = msg.geometry.outline_local ? decodePoints(msg.geometry.outline_local) : null;
    indexGeometry();
    fit = null;
    rebuild();
  }
  st.outlines = msg.transforms && st.outlineLocal
    ? placeOutlines(st.outlineLocal, st.geometry.outline_owner, decodePoints(msg.transforms)) : null;
  if (msg.origin === "current") toldRevision = -1; // (re)connected: maybe a new server
  if (SAID[msg.origin] && msg.revision > toldRevision) status(SAID[msg.origin](msg));
  if (msg.origin === "current") connected(msg);
  if (msg.origin === "new") pristine = msg.revision;
  if (msg.origin === "restore" && $("restore").open) $("restore").close(); // another tab did
  if (st.file !== shownFile) { // the Open list shows the file being edited
    shownFile = st.file;
    const sel = $("robot-select");
    if (st.file && [...sel.options].some((o) => o.value === st.file)) sel.value = st.file;
  }
  updateToolbar();
  updateSliders();
  updatePicture();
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

/** The outline segments' world end points (2E x 3, Float32Array): each local end point
 *  (2E x 3) through its segment's limb's pose (``poses``: 12 numbers a limb, the top
 *  three rows of its 4x4; app/server/scene.py). The server sends the outline once. */
function placeOutlines(local, owner, poses) {
  const out = new Float32Array(local.length);
  for (let e = 0; e < owner.length; e++) {
    const T = 12 * owner[e];
    for (let k = 6 * e; k < 6 * e + 6; k += 3) {
      const x = local[k], y = local[k + 1], z = local[k + 2];
      out[k] = poses[T] * x + poses[T + 1] * y + poses[T + 2] * z + poses[T + 3];
      out[k + 1] = poses[T + 4] * x + poses[T + 5] * y + poses[T + 6] * z + poses[T + 7];
      out[k + 2] = poses[T + 8] * x + poses[T + 9] * y + poses[T + 10] * z + poses[T + 11];
    }
  }
  return out;
}

function indexGeometry() {
  const g = st.geometry;
  const owner = new Int32Array(g.offsets[g.offsets.length - 1]);
  for (let i = 0; i < g.limbs.length; i++) owner.fill(i, g.offsets[i], g.offsets[i + 1]);
  st.owner = owner;
  st.flatLines = g.lines.flat();
  colourLimbs();
}

/** Each limb's colour in the projection: its own, or COLLIDING_COLOR while it collides. */
function colourLimbs() {
  const g = st.geometry;
  if (!g) return;
  const colors = g.limbs.map((name, i) => (st.colliding.has(name) ? COLLIDING_COLOR : g.colors[i]));
  st.limbColors = colors;
  st.pointColors = Array.from(st.owner, (i) => colors[i]);
  st.lineColors = g.lines.map(([a]) => colors[st.owner[a]]);
  st.outlineColors = (g.outline_owner || []).map((i) => colors[i]);
}

// ---- self-collision (app/server/collisions.py, pushed over the live socket) ---------------
const COLLIDING_COLOR = "#d0021b"; // not the x axis's red: a test counts its pixels
let collisionSaid = ""; // the status line's sentence of the collision shown, "" for none

/** The sentence naming the colliding pairs, the first three: "forearm hits pedestal" (a
 *  pair is [earlier, later] in the file's limb order; the later one, nearer the tip, hits). */
function collisionSentence(pairs) {
  const named = pairs.slice(0, 3).map(([a, b]) => `${b} hits ${a}`).join("; ");
  return pairs.length > 3 ? `${named} (and ${pairs.length - 3} more pairs)` : named;
}

/** A self-collision report of the server: the colliding limbs red, the pair named in the
 *  status line, which is cleared (if it still says so) once nothing collides. */
function collided(report) {
  builder.collisions = report;
  const limbs = new Set(report.limbs);
  const same = limbs.size === st.colliding.size && [...limbs].every((l) => st.colliding.has(l));
  st.colliding = limbs;
  const said = report.colliding ? collisionSentence(report.pairs) : "";
  if (said && said !== collisionSaid) status(said, true);
  else if (!said && collisionSaid && $("status").textContent === collisionSaid) status("");
  collisionSaid = said;
  if (!same) { colourLimbs(); scheduleDraw(); } // only when the colliding limbs changed
}

function limbOf(name) {
  return st.assembly.limbs.find((l) => l.name === name);
}

// ---- toolbar, library ------------------------------------------------------------------
function readOnly(file) {
  return !!file && file.startsWith("library/") && !robotsListing.edit_library;
}

function updateToolbar() {
  $("dirty").hidden = !st.dirty;
  $("file").textContent = st.file ? `${st.file}.json${readOnly(st.file) ? " (read-only)" : ""}` : "(not saved)";
  $("file").title = `${$("file").textContent}: ${readOnly(st.file)
    ? "a shipped robot: Save puts your copy in your workspace" : "the file this robot was opened from or saved as"}`;
  $("undo").disabled = !st.can_undo;
  $("redo").disabled = !st.can_redo;
  if (document.activeElement !== $("robot-name")) $("robot-name").value = st.assembly.name;
  document.title = `${st.dirty ? "● " : ""}${st.assembly.name} — Robot Builder`;
}

async function refreshLibrary() {
  [robotsListing, partsListing] = await Promise.all([call("GET", "/api/robots"), call("GET", "/api/parts")]);
  parts = partsListing.names;
  const sel = $("robot-select");
  const keep = sel.value || st.file;
  const group = (label, where, names) => {
    const g = document.createElement("optgroup");
    g.label = label;
    g.append(...names.map((n) => new Option(n, `${where}/${n}`)));
    return g;
  };
  sel.replaceChildren(
    group("Your workspace", "workspace", robotsListing.workspace),
    group(robotsListing.edit_library ? "Library" : "Library (read-only)", "library", robotsListing.library));
  if ([...sel.options].some((o) => o.value === keep)) sel.value = keep;
  else if (st.file && [...sel.options].some((o) => o.value === st.file)) sel.value = st.file;
  fillPartSources();
  if (st.assembly) updateToolbar();
}

const splitFile = (value) => [value.slice(0, value.indexOf("/")), value.slice(value.indexOf("/") + 1)];

/** PUT a file; when one of that name exists, ask first and only then overwrite. */
async function putAsking(url, body, what) {
  try {
    return await call("PUT", url, body);
  } catch (e) {
    if (e.status !== 409) throw e;
    if (!confirm(`${e.message}.\n\nReplace the ${what}?`)) throw new Error(`not saved: ${e.message}`);
    return call("PUT", `${url}&overwrite=true`, body);
  }
}

/** Save the robot as name: into the workspace, or back into the library when it came from
 *  there and the server edits the library. Its own file is replaced without asking. */
async function saveRobot(name) {
  const fromLibrary = st.file && st.file.startsWith("library/");
  const where = fromLibrary && robotsListing.edit_library && st.file === `library/${name}` ? "library" : "workspace";
  const url = `/api/robots/${encodeURIComponent(name)}?where=${where}`;
  if (st.file === `${where}/${name}`) await call("PUT", `${url}&overwrite=true`);
  else await putAsking(url, undefined, "robot");
  await refreshLibrary();
  return `saved as ${where}/${name}.json`;
}

/** Save: into its own file, or as the name typed (else the robot's name) when new. */
async function saveCurrent() {
  if (st.file) return saveRobot(splitFile(st.file)[1]);
  const typed = $("save-as-name").value.trim();
  return saveRobot(checkedName("save-as-name", typed || st.assembly.name, "robot"));
}

/** Set a select's options (kept as they are when unchanged: rebuilding every select on
 *  every edit cost most of an Undo's time) and its value (``keep``, else its own). */
function fillSelect(select, options, keep) {
  const value = keep ?? select.value;
  const key = JSON.stringify(options);
  if (select.dataset.options !== key) {
    select.replaceChildren(...options.map(([v, label]) => new Option(label, v)));
    select.dataset.options = key;
  }
  if (options.some(([v]) => v === value)) { if (select.value !== value) select.value = value; }
}

/** Ask which of ``choices`` (robot files of one upload) to import, in the page's dialog:
 *  a button each, Cancel or Escape for none. Resolves to the name chosen, or null. */
function chooseRobot(sentence, choices) {
  const dialog = $("choose-robot");
  dialog.querySelector("#choose-robot-text").textContent = `${sentence}.`;
  dialog.querySelector(".choices").replaceChildren(...choices.map((name) => {
    const button = document.createElement("button");
    button.value = name;
    button.textContent = name;
    button.dataset.testid = "choose-robot-option";
    return button;
  }));
  dialog.returnValue = "";
  return new Promise((resolve) => {
    dialog.addEventListener("close", () => resolve(dialog.returnValue || null), { once: true });
    dialog.showModal();
  });
}

/** POST files (one zip, or a .urdf and its meshes) to /api/import/files; when they hold
 *  several robot files the server lists them (409, ``choices``) and the page asks which. */
async function importFiles(files, robot) {
  const form = new FormData();
  for (const f of files) form.append("files", f, f.name);
  if (robot) form.append("robot", robot);
  const r = await fetch("/api/import/files", { method: "POST", body: form });
  const text = await r.text();
  let data = null;
  try { data = text ? JSON.parse(text) : null; } catch { data = null; }
  if (r.status === 409 && !robot && data && Array.isArray(data.choices)) {
    const chosen = await chooseRobot(data.detail, data.choices);
    if (!chosen) { status("nothing imported"); return null; }
    return importFiles(files, chosen);
  }
  if (!r.ok) throw new Error((data && data.detail) || `the server answered ${r.status} ${r.statusText}`);
  return data;
}

/** The import's warnings (a mesh not found, ...) in their box, or the box hidden. */
function showImportWarnings(warnings) {
  const box = $("import-warnings");
  box.hidden = !warnings.length;
  box.querySelector("strong").textContent = warnings.length
    ? `The robot opened, but ${warnings.length === 1 ? "one thing was" : `${warnings.length} things were`} not read:` : "";
  box.querySelector("ul").replaceChildren(...warnings.map((w) => {
    const li = document.createElement("li");
    li.textContent = w;
    return li;
  }));
}

function wireToolbar() {
  $("import-warnings-close").onclick = () => showImportWarnings([]);
  $("open").onclick = () => act("", async () => {
    const value = $("robot-select").value;
    if (!value) throw new Error("there are no robots to open yet");
    const [where, name] = splitFile(value);
    if (!await keepUnsaved(`opening ${name}`)) return;
    await call("POST", `/api/robots/${encodeURIComponent(name)}/open?where=${where}`);
  }, "opening");
  $("new").onclick = () => act("", async () => {
    if (await keepUnsaved("starting a new robot")) await call("POST", "/api/new", { name: "untitled" });
  }, "starting a new robot");
  $("save").onclick = () => {
    if (!st.file) { $("save-as").click(); return; }
    act("", async () => status(await saveCurrent()), "saving");
  };
  $("save-as").onclick = () => act("", async () => {
    const typed = $("save-as-name").value.trim();
    const name = checkedName("save-as-name", typed || st.assembly.name, "robot");
    status(await saveRobot(name));
  }, "saving");
  $("save-as-name").oninput = () => fieldError("save-as-name", $("save-as-name").value.trim()
    ? nameProblem($("save-as-name").value.trim(), "robot") : null);
  const chosen = () => {
    const value = $("robot-select").value;
    if (!value) throw new Error("choose a file first");
    const [where, name] = splitFile(value);
    if (where === "library" && !robotsListing.edit_library) {
      throw new Error(`${name} is a shipped robot (read-only): open it and Save to keep your own copy`);
    }
    return [where, name];
  };
  $("file-delete").onclick = () => act("", async () => {
    const [where, name] = chosen();
    if (!confirm(`Delete ${where}/${name}.json? This cannot be undone.`)) return;
    await call("DELETE", `/api/robots/${encodeURIComponent(name)}?where=${where}`);
    await refreshLibrary();
    status(`deleted ${where}/${name}.json`);
  }, "deleting");
  $("file-rename").onclick = () => act("", async () => {
    const [where, name] = chosen();
    const to = prompt(`Rename ${where}/${name}.json to`, name);
    if (!to || to === name) { status(`not renamed: ${where}/${name}.json is as it was`); return; }
    const target = checkedName("save-as-name", to.trim(), "robot");
    const url = `/api/robots/${encodeURIComponent(name)}/rename?where=${where}`;
    try {
      await call("POST", url, { name: target });
    } catch (e) {
      if (e.status !== 409 || !confirm(`${e.message}.\n\nReplace it?`)) throw e;
      await call("POST", `${url}&overwrite=true`, { name: target });
    }
    $("robot-select").value = "";
    await refreshLibrary();
    $("robot-select").value = `${where}/${target}`;
    status(`renamed to ${where}/${target}.json`);
  }, "renaming");
  $("robot-name").onchange = () => act("renamed", () =>
    call("PATCH", "/api/assembly", { name: $("robot-name").value }));
  $("import").onclick = () => $("import-file").click();
  $("import-file").onchange = () => act("", async () => {
    const files = [...$("import-file").files];
    $("import-file").value = "";
    if (!files.length) return;
    if (!await keepUnsaved(`importing ${files.length === 1 ? files[0].name : `${files.length} files`}`)) return;
    showImportWarnings([]);
    if (files.length === 1 && /\.json$/i.test(files[0].name)) { // an assembly or chain file alone
      let data;
      try { data = JSON.parse(await files[0].text()); } catch {
        throw new Error(`${files[0].name} is not valid JSON`);
      }
      await call("POST", "/api/import", data);
      return;
    }
    const answer = await importFiles(files);
    if (!answer) return;
    showImportWarnings(answer.warnings);
    const warned = answer.warnings.length
      ? `, ${answer.warnings.length} warning${answer.warnings.length > 1 ? "s" : ""} (below)` : "";
    status(`imported ${answer.assembly.name} (not saved yet; its files are in ${answer.folder})${warned}`);
    toldRevision = Math.max(toldRevision, answer.revision);
  }, "importing");
  $("export-format").onchange = () => { $("export").href = `/api/export?format=${$("export-format").value}`; };
  $("export").onclick = (e) => { e.preventDefault(); act("exported", () => download($("export").href)); };
  // The keys do not wait for the buttons to be enabled: the server decides (and says
  // "there is nothing to undo" when so), so quick presses are never lost.
  const undo = () => act("", () => call("POST", "/api/undo"), "undoing");
  const redo = () => act("", () => call("POST", "/api/redo"), "redoing");
  $("status").onclick = () => $("status").classList.toggle("expanded");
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
  renderTree(a);
  const names = a.limbs.map((l) => [l.name, l.name]);
  fillSelect($("add-parent"), names);
  fillSelect($("limb-shape"), Object.keys(a.shapes).map((s) => [s, s]));
  fillSelect($("limb-parent"), [["", "(root)"], ...names.filter(([n]) => n !== selected)]);
  fillPartSources();
  fillEditor();
  rebuildSliders();
  drawPickers();
}

// The tree's items by limb name, kept while the limb is: an edit, an undo or a selection
// changes the items it concerns (their text, class, place) and rebuilds none of the rest.
const treeItems = new Map();
let treeKey = "";
function renderTree(a) {
  const key = JSON.stringify([a.limbs.map((l) => [l.name, l.parent ?? null, l.joint ?? "revolute"]), selected]);
  if (key === treeKey) return;
  treeKey = key;
  const children = new Map();
  for (const l of a.limbs) {
    const parent = l.parent ?? "";
    if (!children.has(parent)) children.set(parent, []);
    children.get(parent).push(l);
  }
  const item = (l) => {
    let li = treeItems.get(l.name);
    if (!li) {
      li = document.createElement("li");
      const b = document.createElement("button");
      b.dataset.testid = `limb-${l.name}`;
      const kind = document.createElement("span");
      kind.className = "muted";
      b.append(l.name, kind);
      b.onclick = () => { selected = l.name; rebuild(); };
      li.append(b);
      treeItems.set(l.name, li);
    }
    const b = li.firstChild;
    const cls = l.name === selected ? "selected" : "";
    if (b.className !== cls) b.className = cls;
    const kind = l.parent ? ` ${l.joint ?? "revolute"}` : " root";
    if (b.lastChild.textContent !== kind) b.lastChild.textContent = kind;
    const sub = (children.get(l.name) || []).map(item);
    let ul = li.querySelector(":scope > ul");
    if (sub.length) {
      if (!ul) { ul = document.createElement("ul"); li.append(ul); }
      setChildren(ul, sub);
    } else if (ul) ul.remove();
    return li;
  };
  setChildren($("limb-tree"), (children.get("") || []).map(item));
  const names = new Set(a.limbs.map((l) => l.name));
  for (const name of [...treeItems.keys()]) if (!names.has(name)) treeItems.delete(name);
}

/** Make ``nodes`` the children of ``parent``, moving none that is already in its place. */
function setChildren(parent, nodes) {
  const now = parent.children;
  if (now.length === nodes.length && nodes.every((n, i) => now[i] === n)) return;
  parent.replaceChildren(...nodes);
}

function unitOf(limb) {
  return (limb.joint ?? "revolute") === "prismatic" ? "m" : "°";
}
const toShown = (limb, x) => (unitOf(limb) === "°" ? x / DEG : x);
/** A shown number: at most 4 decimals, never "-0". */
export const fmtShown = (x) => { const v = +x.toFixed(4); return String(Object.is(v, -0) ? 0 : v); };
const fromShown = (limb, x) => (unitOf(limb) === "°" ? x * DEG : x);
/** Put ``x`` (the file's radians or metres) in the limb form's field ``id`` as the page
 *  shows it (degrees to 4 decimals: -30 for the file's -0.523599, not -30.000005); the
 *  exact value is kept, and given back by {@link fieldValue} while the text is as shown. */
function showField(id, limb, x) {
  const text = x === null ? "" : unitOf(limb) === "°" ? fmtShown(toShown(limb, x)) : String(+x.toFixed(6));
  $(id).value = text;
  Object.assign($(id).dataset, { shown: text, exact: x === null ? "" : String(x), unit: unitOf(limb) });
}
/** The field's value: its exact value in the file's unit ({value, exact}) while its text
 *  and the joint's unit are as shown, else the text read as ``parseJointValue`` reads it
 *  ({value} in the unit shown, {blank} or {error}). */
function fieldValue(id, what, limb) {
  const el = $(id);
  if (el.value === el.dataset.shown && el.dataset.exact !== "" && el.dataset.unit === unitOf(limb)) {
    return { value: +el.dataset.exact, exact: true };
  }
  return parseJointValue(el.value, what, unitOf(limb) === "°");
}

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
  showField("limb-datum", limb, limb.datum ?? 0);
  showField("limb-min", limb, limb.limits ? limb.limits[0] : null);
  showField("limb-max", limb, limb.limits ? limb.limits[1] : null);
  fieldError("limb-datum", null);
  fieldError("limb-limits", null, ["limb-min", "limb-max"]);
}

/** The limb form's numbers, checked: {datum, limits} or throws (the sentence shown beside
 *  the field). Both limits blank: no limits. Each takes a unit as a joint box does
 *  (`30deg`, `0.5rad`; `100mm`), else it is in the unit shown (° or m). */
function formNumbers(limb) {
  const file = (n) => (n.exact ? n.value : fromShown(limb, n.value)); // in radians or metres
  const datum = fieldValue("limb-datum", "datum", limb);
  if (fieldError("limb-datum", datum.error)) throw new Error(datum.error);
  const lo = fieldValue("limb-min", "lower limit", limb);
  const hi = fieldValue("limb-max", "upper limit", limb);
  let problem = lo.error || hi.error || null;
  if (!problem && !!lo.blank !== !!hi.blank) problem = "give both limits, or leave both blank for a joint without limits";
  if (!problem && !lo.blank && file(lo) > file(hi)) {
    const shown = (n) => fmtShown(toShown(limb, file(n)));
    problem = `the lower limit ${shown(lo)}${unitOf(limb)} is above the upper ${shown(hi)}${unitOf(limb)}`;
  }
  if (fieldError("limb-limits", problem, ["limb-min", "limb-max"])) throw new Error(problem);
  return {
    datum: datum.blank ? 0 : file(datum),
    limits: lo.blank ? null : [file(lo), file(hi)],
  };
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
  for (const id of ["limb-datum", "limb-min", "limb-max"]) {
    $(id).oninput = () => { try { formNumbers({ ...limbOf(selected), joint: $("limb-joint").value }); } catch { /* shown */ } };
  }
  $("limb-apply").onclick = () => act("", async () => {
    const limb = limbOf(selected);
    const joint = $("limb-joint").value;
    const shown = { ...limb, joint };
    const parent = $("limb-parent").value || null;
    const { datum, limits } = formNumbers(shown);
    const patch = { name: $("limb-name").value.trim(), shape: $("limb-shape").value, parent };
    if (parent) {
      Object.assign(patch, {
        parent_points: [+$("limb-p0").value, +$("limb-p1").value],
        points: [+$("limb-q0").value, +$("limb-q1").value],
        joint,
        datum,
      });
    }
    patch.limits = limits;
    // New limits that leave the joint's value out bring the value in (and say so).
    const now = st.values[limb.name] ?? limb.value;
    let clamped = "";
    if (limits && parent && joint !== "fixed" && now !== undefined && (now < limits[0] || now > limits[1])) {
      patch.value = Math.min(limits[1], Math.max(limits[0], now));
      const inUnits = (x) => `${fmtShown(toShown(shown, x))}${unitOf(shown)}`;
      clamped = `; its value ${inUnits(now)} was outside the new limits [${inUnits(limits[0])}, ` +
        `${inUnits(limits[1])}]: now ${inUnits(patch.value)}`;
    }
    try {
      await call("PATCH", `/api/limbs/${encodeURIComponent(limb.name)}`, patch);
    } catch (e) {
      // refused: the form shows the limb as it still is, but for the limits just typed
      const typed = [$("limb-min").value, $("limb-max").value];
      fillEditor();
      [$("limb-min").value, $("limb-max").value] = typed;
      throw e;
    }
    selected = patch.name;
    if (limbOf(patch.name) && $("limb-selected").textContent !== patch.name) rebuild();
    status(`limb changed${clamped}`);
  }, "changing the limb");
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
  const mine = new Set(partsListing.workspace);
  const lib = parts.map((p) => [`parts:${p}`, `${p} (${mine.has(p) ? "yours" : "parts/"})`]);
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
  const color = shape.color || PART_COLOR;
  return {
    points: pts, lines: shape.lines.flat(), lineColors: shape.lines.map(() => color),
    pointColors: shape.points.map(() => color), labels: true, marks,
  };
}

let pickersKey = "";
let syncPick3d = () => {}; // the 3D view's picking follows the parent and the picks (web/picker.js)
/** The two previews for picking hinge points: drawn again only when what they show
 *  changed (the parent's shape, the part, the picks), not on every edit of the robot. */
function drawPickers() {
  const ps = parentShape();
  const key = JSON.stringify([ps && [ps.points, ps.lines, ps.color], addShape.source,
    addShape.shape && [addShape.shape.points, addShape.shape.lines, addShape.shape.color], picks.parent, picks.part]);
  if (key === pickersKey) return;
  pickersKey = key;
  syncPick3d();
  const pSel = [$("add-p0"), $("add-p1")], qSel = [$("add-q0"), $("add-q1")];
  if (ps) {
    const opts = ps.points.map((p, i) => [String(i), `${i}: (${p.map(coordinate).join(", ")})`]);
    pSel.forEach((s, k) => { fillSelect(s, opts, String(picks.parent[k])); picks.parent[k] = +s.value; });
    const marks = { [picks.parent[0]]: PICK_COLORS[0], [picks.parent[1]]: PICK_COLORS[1] };
    parentScreen = drawZoomed($("add-parent-preview"), shapeScene(ps, marks), pickerView(ps)).screen;
  }
  if (addShape.shape) {
    const opts = addShape.shape.points.map((p, i) => [String(i), `${i}: (${p.map(coordinate).join(", ")})`]);
    qSel.forEach((s, k) => { fillSelect(s, opts, String(picks.part[k])); picks.part[k] = +s.value; });
    const marks = { [picks.part[0]]: PICK_COLORS[0], [picks.part[1]]: PICK_COLORS[1] };
    partScreen = drawZoomed($("add-part-preview"), shapeScene(addShape.shape, marks),
      pickerView(addShape.shape)).screen;
  }
}

function wireAddLimb() {
  $("add-shape").onchange = () => act("", loadAddShape);
  for (const id of ["add-parent-preview", "add-part-preview"]) {
    zoomable($(id), $(id).closest("figure"), () => { pickersKey = ""; drawPickers(); });
  }
  syncPick3d = pickIn3D($("add-pick-3d"), {
    limb: () => $("add-parent").value, picked: () => picks.parent,
    choose: (i) => { picks.parent[picks.nextParent] = i; picks.nextParent = 1 - picks.nextParent; drawPickers(); },
  }, call, status);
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
    // the state may have come before the answer: then show the new limb (once)
    if (limbOf(name) && $("limb-selected").textContent !== name) rebuild();
    $("add-name").value = "";
  }, "adding the limb");
}

// ---- joint sliders ---------------------------------------------------------------------
let sliderKey = "";
let sliderRows = new Map(); // a joint's row by its key (rebuildSliders)
let dragging = null; // the slider this page is moving: its value is not overwritten
let gesture = 0;
const tab = Math.random().toString(36).slice(2, 8);

/** A slider's range on its step grid counted from zero (so 0 and 30° are on it): the
 *  joint's range widened to whole steps; what is sent is clamped back to the joint's. */
export function sliderRange(lo, hi, step) {
  const digits = Math.max(0, -Math.floor(Math.log10(step) + 1e-9));
  const round = (x) => +x.toFixed(digits);
  return { min: round(Math.floor(lo / step + 1e-9) * step), max: round(Math.ceil(hi / step - 1e-9) * step), digits };
}

function rebuildSliders() {
  const joints = st.geometry.joints;
  const key = JSON.stringify(joints.map((j) => [j.name, j.kind, j.min, j.max]));
  if (key === sliderKey) return;
  sliderKey = key;
  // a joint's row is kept while its name, kind, range and URDF name are (an edit or an
  // undo elsewhere in the robot makes none anew, nor a drag in progress lose its slider)
  const rowKey = (j) => JSON.stringify([j.name, j.kind, j.min, j.max, j.joint_name ?? null]);
  const kept = sliderRows;
  sliderRows = new Map(joints.map((j) => [rowKey(j), kept.get(rowKey(j)) || sliderRow(j)]));
  setChildren($("joints"), [...sliderRows.values()]);
}

/** One joint's row: its label, slider, number box, unit and error line. */
function sliderRow(j) {
  const deg = j.kind === "revolute";
  const scale = deg ? 1 / DEG : 1;
  const step = deg ? 0.1 : 0.001;
  const range = sliderRange(j.min * scale, j.max * scale, step);
  const clamp = (v) => Math.min(j.max, Math.max(j.min, v)); // radians or metres
  const row = document.createElement("div");
  row.className = "joint";
  const label = document.createElement("label");
  const title = document.createElement("span"); // its own box: cut with an ellipsis, never over the slider
  title.className = "joint-name";
  title.textContent = j.joint_name && j.joint_name !== j.name ? `${j.name} [${j.joint_name}]` : j.name;
  title.title = title.textContent;
  const input = document.createElement("input");
  Object.assign(input, { type: "range", min: range.min, max: range.max, step });
  input.dataset.testid = `slider-${j.name}`;
  input.dataset.joint = j.name;
  const box = document.createElement("input");
  Object.assign(box, { inputMode: "decimal", title: `${j.name} (${deg ? "degrees" : "metres"}): type a value, Enter` });
  box.dataset.testid = `joint-value-${j.name}`;
  box.dataset.digits = deg ? 1 : 3;
  const unit = document.createElement("span");
  unit.className = "unit";
  unit.textContent = deg ? "°" : "m";
  const err = document.createElement("span");
  err.className = "field-error";
  err.dataset.testid = `joint-value-${j.name}-error`;
  err.hidden = true;
  const newGesture = () => { gesture++; dragging = input; };
  input.addEventListener("pointerdown", newGesture);
  input.addEventListener("keydown", (e) => { if (!e.repeat) newGesture(); });
  input.addEventListener("pointerup", () => { dragging = null; });
  input.addEventListener("blur", () => { dragging = null; });
  input.addEventListener("input", () => {
    dragging = input;
    box.value = fixed(+input.value, range.digits);
    fieldError(box.dataset.testid, null);
    sendValues({ [j.name]: clamp(+input.value / scale) }, `${tab}-${gesture}`);
  });
  box.addEventListener("change", () => {
    const n = parseJointValue(box.value, j.name, deg);
    let problem = n.error || (n.blank ? `${j.name}: type a value` : null);
    const v = n.value / scale;
    if (!problem && (v < j.min - 1e-12 || v > j.max + 1e-12)) {
      const f = (x) => +(x * scale).toFixed(6);
      problem = `${j.name}: ${n.value}${unit.textContent} is outside its range [${f(j.min)}, ${f(j.max)}]`;
    }
    if (fieldError(box.dataset.testid, problem)) return;
    gesture++;
    sendValues({ [j.name]: clamp(v) }, `${tab}-${gesture}`);
  });
  box.addEventListener("keydown", (e) => { if (e.key === "Escape") { fieldError(box.dataset.testid, null); updateSliders(true); box.blur(); } });
  label.append(title, input, box, unit);
  row.append(label, err);
  return row;
}

/** Sliders and number boxes from the session's values (a box being typed in is left,
 *  unless force: the server refused the typed value). */
function updateSliders(force = false) {
  for (const input of $("joints").querySelectorAll("input[type=range]")) {
    const name = input.dataset.joint;
    const limb = limbOf(name);
    if (!limb || !(name in st.values)) continue;
    const shown = toShown(limb, st.values[name]);
    if (input !== dragging) input.value = shown;
    const box = input.nextSibling;
    if (force || (document.activeElement !== box && !box.classList.contains("invalid"))) {
      box.value = fixed(shown, +box.dataset.digits);
    }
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
  let drawn = drawWire($("projection"), scene, view, fit);
  if (fit && !fits(drawn.screen, $("projection"))) drawn = drawWire($("projection"), scene, view, null);
  fit = drawn.fit;
  builder.drawn = {
    revision: st.revision, time: performance.now(), view, xy: drawn.xy, visible: drawn.visible,
    fit, limbColors: Object.fromEntries(st.geometry.limbs.map((name, i) => [name, st.limbColors[i]])),
  };
  $("projection").dispatchEvent(new CustomEvent("drawn", { detail: builder.drawn })); // overlays
}

/** Whether the drawn points are all in the canvas and fill a fair part of it (the fit is
 *  kept while only joints move, so the picture stays still, until the robot leaves it). */
function fits(screen, canvas) {
  let lo = [Infinity, Infinity], hi = [-Infinity, -Infinity];
  for (let i = 0; i < screen.length; i += 2) {
    if (Number.isNaN(screen[i])) continue;
    lo = [Math.min(lo[0], screen[i]), Math.min(lo[1], screen[i + 1])];
    hi = [Math.max(hi[0], screen[i]), Math.max(hi[1], screen[i + 1])];
  }
  if (!Number.isFinite(lo[0])) return true;
  const inside = lo[0] >= 0 && lo[1] >= 0 && hi[0] <= canvas.width && hi[1] <= canvas.height;
  const big = Math.max((hi[0] - lo[0]) / canvas.width, (hi[1] - lo[1]) / canvas.height) > 0.3;
  return inside && big;
}

/** The Picture link: the server's render in the projection pane's view. */
function updatePicture() {
  const format = $("picture-format").value;
  const deg = (a) => +(a / DEG).toFixed(3);
  const q = new URLSearchParams({
    view: view.kind, distance: view.distance, azimuth: deg(view.azimuth), elevation: deg(view.elevation),
    size: "1200x900",
  });
  const stem = st.file ? st.file.slice(st.file.indexOf("/") + 1) : (st.assembly ? st.assembly.name : "robot");
  $("picture").href = `/api/render.${format}?${q}`;
  $("picture").download = `${stem.replace(/[\\/:*?"<>|]/g, "-")}.${format}`;
}

function setView(v) {
  view = v;
  fit = null;
  updatePicture();
  $("view-kind").value = v.kind;
  $("view-distance").value = v.distance;
  $("view-azimuth").value = v.azimuth / DEG;
  $("view-elevation").value = v.elevation / DEG;
  $("view-distance-out").textContent = `${v.distance.toFixed(1)} m`;
  $("view-azimuth-out").textContent = `${(v.azimuth / DEG).toFixed(0)}°`;
  $("view-elevation-out").textContent = `${(v.elevation / DEG).toFixed(0)}°`;
  scheduleDraw();
}

/** Load viser's page into the 3D view's frame from where the server says: the other
 *  loopback name than this page's (127.0.0.1 <-> localhost), another site, so that the
 *  browser gives its WebGL a process of its own and this page's clicks never wait on it
 *  (docs/builder.md); this page's own origin when the server says so or cannot. */
function loadViewer() {
  const viewer = $("viewer");
  if (!viewer) return;
  call("GET", "/api/view/address").then(({ address }) => { viewer.src = address; })
    .catch(() => { viewer.src = "/viser/"; });
}

/** The draw-mode select from the server's viewer: read at the start (hidden when the
 *  server has no 3D view); after that every change comes pushed ({type: "draw"}: a
 *  page's choice, viser's own dropdown, a meshed robot opened drawn as solids). */
let drawModeAsked = 0;
function refreshDrawMode() {
  const asked = ++drawModeAsked;
  call("GET", "/api/view").then((v) => { if (asked === drawModeAsked) $("draw-mode").value = v.draw; })
    .catch(() => { $("draw-mode").parentElement.hidden = true; });
}

/** The draw mode the server pushed (chosen in viser's own dropdown or another tab, or a
 *  meshed robot opened): the latest word, so an answer to an earlier ask is dropped. */
function drawModeFrom(mode) {
  drawModeAsked++;
  $("draw-mode").value = mode;
}

function wireView() {
  const read = () => setView({
    kind: $("view-kind").value, distance: +$("view-distance").value,
    azimuth: +$("view-azimuth").value * DEG, elevation: +$("view-elevation").value * DEG,
  });
  for (const id of ["view-kind", "view-distance", "view-azimuth", "view-elevation"]) $(id).oninput = read;
  $("view-reset").onclick = () => setView(defaultView());
  // What viser draws (lines, solids, both): the server's viewer keeps it.
  refreshDrawMode();
  $("draw-mode").onchange = () => act("", () => call("PUT", "/api/view", { draw: $("draw-mode").value }));
  $("picture-format").onchange = updatePicture;
  $("fit").onclick = () => act("", async () => {
    fit = null;
    scheduleDraw();
    await call("POST", "/api/view/fit");
  });
  orbit($("projection"), () => view, setView);
  setView(view);
}

// ---- part designer -----------------------------------------------------------------------
const part = { points: [[0, 0, 0], [0, 0, 0.3]], lines: [[0, 1]], color: PART_COLOR };
// The part's body: item (its mesh field, as in the file) and info (from /api/meshes:
// vertices to pick, outline edges to draw), or null. Drawn under the points.
let partMesh = null;
let partView = { kind: "perspective", distance: 3, azimuth: 30 * DEG, elevation: 20 * DEG };
let lineStart = null;
let partDrawn = null;
let loadedPart = null; // the workspace part the designer holds (loaded or saved), or null

function renderPartTables() {
  const rows = part.points.map((p, i) => {
    const tr = document.createElement("tr");
    const idx = document.createElement("td");
    idx.textContent = i;
    tr.append(idx);
    p.forEach((c, k) => {
      const td = document.createElement("td");
      const input = document.createElement("input");
      Object.assign(input, { inputMode: "decimal", size: 6, value: coordinate(c), title: String(c) });
      input.dataset.testid = `pt-${i}-${"xyz"[k]}`;
      input.oninput = () => {
        const n = parseNumber(input.value, `point ${i} ${"xyz"[k]}`);
        const problem = n.error || (n.blank ? `point ${i} ${"xyz"[k]}: give a number` : null);
        input.classList.toggle("invalid", !!problem);
        if (problem) partProblems.set(input.dataset.testid, problem);
        else { partProblems.delete(input.dataset.testid); part.points[i][k] = n.value; drawPart(); }
        showPartProblems();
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
  partProblems.clear();
  showPartProblems();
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

const partProblems = new Map(); // field testid -> sentence, for the fields that do not hold a number

function showPartProblems() {
  const first = partProblems.values().next();
  const err = document.querySelector('[data-testid="part-points-error"]');
  err.textContent = first.done ? "" : first.value;
  err.hidden = first.done;
}

/** Refuse to use the part while a field is wrong or it has no points (the sentence). */
function checkPart() {
  if (partProblems.size) throw new Error(partProblems.values().next().value);
  if (!part.points.length) throw new Error("a part needs at least one point: add one first");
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
  if (part.collision !== undefined) body.collision = part.collision; // kept as loaded (docs/collision.md)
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
        part.points.push(partMesh.info.vertices[v].map((c) => +c.toFixed(6))); // to the micrometre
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
    loadedPart = null;
    Object.assign(part, { points: [[0, 0, 0]], lines: [] });
    delete part.collision;
    partMesh = null;
    showPartMesh();
    renderPartTables();
  };
  $("part-open").onclick = () => act("part loaded", async () => {
    const source = $("part-load").value;
    if (!source) throw new Error("there is no part to load");
    const { name, shape, library } = await loadShape(source);
    // a part of your workspace saved back under its name is replaced without asking
    loadedPart = library && partsListing.workspace.includes(name) ? name : null;
    part.points = shape.points.map((p) => [...p]);
    part.lines = shape.lines.map((l) => [...l]);
    part.collision = shape.collision;
    $("part-color").value = shape.color || PART_COLOR;
    $("part-name").value = name;
    await loadPartMesh(shape);
    renderPartTables();
  });
  $("part-save").onclick = () => act("", async () => {
    const name = checkedName("part-name", $("part-name").value.trim(), "part");
    checkPart();
    const url = `/api/parts/${encodeURIComponent(name)}?where=workspace`;
    if (name === loadedPart) await call("PUT", `${url}&overwrite=true`, partBody());
    else await putAsking(url, partBody(), "part");
    loadedPart = name;
    await refreshLibrary();
    status(`part saved as workspace/parts/${name}.json`);
  }, "saving the part");
  $("part-name").oninput = () => fieldError("part-name", nameProblem($("part-name").value.trim(), "part"));
  $("part-use").onclick = () => act("part added to the robot", async () => {
    const name = $("part-name").value.trim();
    if (!name) throw new Error(fieldError("part-name", "give the part a name"));
    checkPart();
    await call("PUT", `/api/shapes/${encodeURIComponent(name)}`, partBody());
  }, "adding the part");
}

// ---- start -------------------------------------------------------------------------------
loadViewer();
wireToolbar();
wireEditor();
wireAddLimb();
wireView();
wirePart();
renderPartTables();
connect();
refreshLibrary().catch((e) => status(e.message, true));
