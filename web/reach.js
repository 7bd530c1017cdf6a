// Reach panel: compute a reachability map of the robot as it is (voxel size, position only
// or N orientations, the tool), with a progress bar and Cancel; load a saved map or upload
// one (.npz of `robot-builder reach`); the map is drawn in the 3D view (a box per voxel
// reached, coloured by its index: the legend here) and in the projection pane, sliced by a
// plane to look inside; a click on a voxel (3D view or projection pane) shows its index
// and manipulability; compare with a second robot file: the voxels only A reaches and only
// B reaches in two colours, with the volumes and mean index. Everything goes through
// /api/reach (app/server/routers/reach.py). See docs/scale.md, "In the builder".

import { call, el, fixed } from "./app.js";
import { canvasPoint, pick, screenOf } from "./draw.js";

const $ = (id) => document.getElementById(id);
const POLL_MS = 250;      // progress while a job runs
const PICK_POLL_MS = 700; // a voxel clicked in the 3D view, while a map is shown

const reach = {
  job: null, view: null, points: null, polling: false, slicing: false, pendingSlice: null,
  serial: 0, picked: null, computes: 0,
};
window.builderReach = reach;

function say(text, error = false) {
  const s = $("reach-message");
  s.textContent = text;
  s.className = error ? "error" : "";
}

const fmt = (x, d = 3) => fixed(x, d); // never "-0.000"
const count = (n) => Number(n).toLocaleString("en");

// ---- panel -------------------------------------------------------------------------------
function buildPanel() {
  const box = $("reach-panel");
  if (!box) return false;
  const id = (name, extra = {}) => ({ id: name, dataset: { testid: name }, ...extra });
  box.replaceChildren(el("details", id("reach-details", { open: true }),
    el("summary", {}, "Reach map"),
    el("div", { className: "row" },
      el("label", { title: "edge of a voxel (m)" }, "Voxel ",
        el("input", id("reach-voxel", { type: "number", min: 0.005, max: 10, step: "any", value: 0.1 }))),
      el("select", id("reach-mode"),
        el("option", { value: "position", textContent: "Position only" }),
        el("option", { value: "orientations", textContent: "Orientations" })),
      el("input", id("reach-orientations", { type: "number", min: 1, max: 500, step: 1, value: 20,
                                             disabled: true, title: "orientations per voxel" }))),
    el("div", { className: "row" },
      el("label", {}, "Tool ", el("select", id("reach-tool-limb"))),
      el("input", id("reach-tool-point", { type: "number", min: 0, step: 1, placeholder: "last",
                                           title: "point of the limb's shape (blank: its last)" }))),
    el("div", { className: "row" },
      el("button", id("reach-compute"), "Compute"),
      el("button", id("reach-cancel", { disabled: true }), "Cancel"),
      el("progress", id("reach-progress", { max: 1, value: 0 })),
      el("output", id("reach-progress-text"))),
    el("div", { className: "row" },
      el("select", id("reach-saved", { title: "maps saved in your workspace (reach/)" })),
      el("button", id("reach-load"), "Load"),
      el("button", id("reach-upload", { title: "a map file (.npz) written by robot-builder reach" }), "Upload…"),
      el("input", id("reach-upload-file", { type: "file", accept: ".npz", hidden: true }))),
    el("div", id("reach-summary", { className: "figures" })),
    el("div", id("reach-legend", { className: "reach-legend" })),
    el("div", { className: "row" },
      el("label", {}, "Slice ",
        el("select", id("reach-slice-axis"),
          ...[["", "none"], ["x", "x"], ["y", "y"], ["z", "z"]].map(([v, t]) =>
            el("option", { value: v, textContent: t })))),
      el("select", id("reach-slice-mode"),
        el("option", { value: "below", textContent: "below" }),
        el("option", { value: "above", textContent: "above" }),
        el("option", { value: "slab", textContent: "slab" })),
      el("input", id("reach-slice-at", { type: "range", min: 0, max: 1, step: 0.01, value: 0, disabled: true })),
      el("output", id("reach-slice-out"))),
    el("div", { className: "row" },
      el("label", {}, el("input", id("reach-show", { type: "checkbox", checked: true })), " in 3D"),
      el("label", {}, el("input", id("reach-project", { type: "checkbox", checked: true })), " in projection")),
    el("div", id("reach-picked", { className: "ik-readout" }),
      "Click a voxel in the 3D view or the projection pane to read it."),
    el("div", { className: "row" },
      el("label", {}, "Compare with ", el("select", id("reach-compare-file"))),
      el("button", id("reach-compare"), "Compare")),
    el("table", id("reach-compare-table", { className: "ratio-table", hidden: true })),
    el("div", id("reach-message", { role: "status" })),
  ));
  $("reach-mode").onchange = () => { $("reach-orientations").disabled = $("reach-mode").value !== "orientations"; };
  $("reach-compute").onclick = () => compute();
  $("reach-cancel").onclick = () => cancel();
  $("reach-load").onclick = () => loadSaved();
  $("reach-upload").onclick = () => $("reach-upload-file").click();
  $("reach-upload-file").onchange = () => upload();
  $("reach-compare").onclick = () => compare();
  for (const k of ["reach-slice-axis", "reach-slice-mode", "reach-show"]) $(k).onchange = () => slice();
  $("reach-slice-at").oninput = () => slice();
  $("reach-project").onchange = () => redraw();
  return true;
}

async function loadChoices() {
  const [tools, maps, robots] = await Promise.all([
    call("GET", "/api/kinematics/tool"), call("GET", "/api/reach/maps"), call("GET", "/api/robots")]);
  $("reach-tool-limb").replaceChildren(el("option", { value: "", textContent: `IK tool (${tools.tool})` }),
    ...tools.limbs.map((l) => el("option", { value: l.name, textContent: `${l.name} (${l.points} points)` })));
  showSaved(maps.maps);
  $("reach-compare-file").replaceChildren(
    ...robots.workspace.map((n) => el("option", { value: `workspace/${n}`, textContent: `${n} (workspace)` })),
    ...robots.library.map((n) => el("option", { value: `library/${n}`, textContent: `${n} (library)` })));
}

function showSaved(names, chosen) {
  $("reach-saved").replaceChildren(...names.map((n) => el("option", { value: n, textContent: n })));
  if (chosen && names.includes(chosen)) $("reach-saved").value = chosen;
}

// ---- jobs --------------------------------------------------------------------------------
function tool() {
  const limb = $("reach-tool-limb").value;
  if (!limb) return null;
  const point = $("reach-tool-point").value.trim();
  return point === "" ? limb : `${limb}:${point}`;
}

async function compute() {
  const voxel = Number($("reach-voxel").value);
  if (!(voxel > 0)) { say(`voxel '${$("reach-voxel").value}' must be a number above 0 (m)`, true); return; }
  const orientations = $("reach-mode").value === "orientations" ? Number($("reach-orientations").value) : 0;
  if (orientations && !(Number.isInteger(orientations) && orientations >= 1 && orientations <= 500)) {
    say("orientations must be a whole number from 1 to 500", true); return;
  }
  reach.computes++;
  await run(() => call("POST", "/api/reach", { voxel, orientations, tool: tool() }));
}

async function compare() {
  const [where, ...rest] = $("reach-compare-file").value.split("/");
  if (!rest.length) { say("choose a robot file to compare with", true); return; }
  await run(() => call("POST", "/api/reach/compare", { name: rest.join("/"), where }));
}

/** Start a job (start() answers its first status) and follow it to its end. */
async function run(start) {
  let s;
  try { s = await start(); } catch (e) { say(e.message, true); return; }
  progress(s);
  follow();
}

async function follow() {
  if (reach.polling) return;
  reach.polling = true;
  try {
    for (;;) {
      const s = await call("GET", "/api/reach");
      progress(s);
      if (s.state !== "running") { await ended(s); break; }
      await new Promise((r) => setTimeout(r, POLL_MS));
    }
  } catch (e) { say(e.message, true); }
  finally { reach.polling = false; }
}

function progress(s) {
  reach.job = s;
  const running = s.state === "running";
  $("reach-cancel").disabled = !running;
  $("reach-compute").disabled = running;
  $("reach-compare").disabled = running;
  const p = $("reach-progress");
  p.max = Math.max(s.total, 1);
  p.value = s.done;
  const left = s.seconds_left !== undefined ? `, ${Math.ceil(s.seconds_left)} s left` : "";
  const what = s.kind === "compare" ? `comparing with ${s.other}: ` : "";
  $("reach-progress-text").textContent = s.state === "idle" ? ""
    : `${what}${count(s.done)} / ${count(s.total)} voxels${running ? left : ` (${s.state})`}`;
  if (running) say(s.kind === "compare" ? `mapping ${s.other}…` : "computing the map…");
}

async function ended(s) {
  if (s.state === "done") {
    say(s.kind === "compare" ? `compared with ${s.other}` : `map ${s.name} computed`);
    showSaved((await call("GET", "/api/reach/maps")).maps, s.kind === "map" ? s.name : undefined);
    await refresh();
  } else if (s.state === "cancelled") {
    say("cancelled: the voxels done are kept, Compute again resumes");
  } else if (s.state === "failed") {
    say(s.error || "the map failed", true);
  }
}

function cancel() {
  call("DELETE", "/api/reach").then(progress).catch((e) => say(e.message, true));
}

async function loadSaved() {
  const name = $("reach-saved").value;
  if (!name) { say("there is no saved map to load", true); return; }
  try {
    progress(await call("POST", "/api/reach/load", { name }));
    say(`map ${name} loaded`);
    await refresh();
  } catch (e) { say(e.message, true); }
}

async function upload() {
  const file = $("reach-upload-file").files[0];
  $("reach-upload-file").value = "";
  if (!file) return;
  const r = await fetch(`/api/reach/upload?name=${encodeURIComponent(file.name)}`, {
    method: "POST", body: file, headers: { "Content-Type": "application/octet-stream" } });
  const data = await r.json().catch(() => null);
  if (!r.ok) { say((data && data.detail) || `the server answered ${r.status}`, true); return; }
  progress(data);
  say(`map ${file.name} loaded`);
  showSaved((await call("GET", "/api/reach/maps")).maps, data.name);
  await refresh();
}

// ---- what is shown -----------------------------------------------------------------------
/** The shown map's state from the server, then the panel and the projection's points. */
async function refresh() {
  showView(await call("GET", "/api/reach/view"), true);
  await fetchPoints();
}

function showView(v, fresh = false) {
  reach.view = v;
  reach.serial = v.serial;
  reach.picked = v.picked;
  const s = v.summary, c = v.comparison;
  const summary = $("reach-summary");
  if (!v.kind) summary.textContent = "";
  else if (v.kind === "compare" && c) {
    summary.textContent = `${count(v.voxels)} voxels only one design reaches · ${count(v.kept)} in the slice · ${count(v.drawn)} drawn`;
  } else if (s) {
    summary.textContent = `${count(s.reached)} voxels reached of ${count(s.voxels)} · volume ` +
      `${fmt(s.volume)} m³ · mean index ${fmt(s.mean_index, 2)} · best manipulability ` +
      `${fmt(s.best_manipulability, 4)} · ${count(v.drawn)} drawn`;
  }
  showLegend(v);
  showComparison(c, v);
  showPicked(v.picked);
  if (fresh && v.extent) {
    $("reach-slice-axis").value = v.slice.axis || "";
    $("reach-slice-mode").value = v.slice.mode;
    sliderRange(v);
  }
  $("reach-slice-at").disabled = !v.kind || !$("reach-slice-axis").value;
}

function showLegend(v) {
  const box = $("reach-legend");
  if (!v.kind) { box.replaceChildren(); return; }
  if (v.kind === "compare") {
    const swatch = (colour, text, testid) => el("span", { className: "swatch-row", dataset: { testid } },
      el("span", { className: "swatch", style: `background:${colour}` }), ` ${text}`);
    box.replaceChildren(swatch(v.colours.only_a, "only A reaches", "reach-legend-a"),
      swatch(v.colours.only_b, "only B reaches", "reach-legend-b"));
    return;
  }
  const stops = v.legend.map((s) => `${s.color} ${100 * s.value}%`).join(", ");
  box.replaceChildren(el("span", {}, "index 0 "),
    el("span", { className: "gradient", style: `background:linear-gradient(to right, ${stops})`,
                 dataset: { testid: "reach-legend-bar" } }),
    el("span", {}, " 1"));
}

function showComparison(c, v) {
  const t = $("reach-compare-table");
  t.hidden = !(c && v.kind === "compare");
  if (t.hidden) { t.replaceChildren(); return; }
  const row = (...cells) => el("tr", {}, ...cells.map((x) => el("td", { textContent: x })));
  t.replaceChildren(
    el("thead", {}, el("tr", {}, ...["", "A (this robot)", `B (${c.b_name})`].map((x) => el("th", { textContent: x })))),
    el("tbody", {},
      row("voxels reached", count(c.a.reached), count(c.b.reached)),
      row("volume (m³)", fmt(c.a.volume), fmt(c.b.volume)),
      row("mean index", fmt(c.a.mean_index, 2), fmt(c.b.mean_index, 2)),
      row("only this one reaches", `${count(c.only_a.voxels)} (${fmt(c.only_a.volume)} m³)`,
          `${count(c.only_b.voxels)} (${fmt(c.only_b.volume)} m³)`),
      row("both reach", count(c.both), count(c.both))));
  t.dataset.onlyA = c.only_a.voxels;
  t.dataset.onlyB = c.only_b.voxels;
}

function showPicked(p) {
  const box = $("reach-picked");
  if (!p) { box.textContent = "Click a voxel in the 3D view or the projection pane to read it."; return; }
  const where = p.center.map((x) => fmt(x, 3)).join(", ");
  const group = p.group === "reached" ? "" : ` · ${p.group} reaches it`;
  box.textContent = `voxel (${where}) m: index ${fmt(p.index, 2)} · manipulability ${fmt(p.manipulability, 4)}${group}`;
}

function sliderRange(v) {
  const axis = $("reach-slice-axis").value;
  const input = $("reach-slice-at");
  if (!axis || !v.extent) return;
  const [lo, hi] = v.extent[axis];
  input.min = lo; input.max = hi; input.step = v.voxel;
  const at = v.slice.axis === axis ? v.slice.at : (lo + hi) / 2;
  input.value = Math.round((at - lo) / v.voxel) * v.voxel + lo;
  $("reach-slice-out").textContent = `${fmt(input.value, 3)} m`;
}

/** Send the slice (one request in flight; the newest waits), then redraw. */
async function slice() {
  if (!reach.view || !reach.view.kind) return;
  const axis = $("reach-slice-axis").value || null;
  if (axis && reach.view.slice.axis !== axis && !reach.pendingSlice) sliderRange({ ...reach.view, slice: { axis: null } });
  $("reach-slice-at").disabled = !axis;
  $("reach-slice-out").textContent = axis ? `${fmt($("reach-slice-at").value, 3)} m` : "";
  reach.pendingSlice = { axis, mode: $("reach-slice-mode").value, at: Number($("reach-slice-at").value),
                         shown: $("reach-show").checked };
  if (reach.slicing) return;
  reach.slicing = true;
  try {
    while (reach.pendingSlice) {
      const body = reach.pendingSlice;
      reach.pendingSlice = null;
      const v = await call("POST", "/api/reach/view", body);
      showView(v);
      await fetchPoints();
    }
  } catch (e) { say(e.message, true); }
  finally { reach.slicing = false; }
}

async function fetchPoints() {
  const p = await call("GET", "/api/reach/points");
  reach.points = { flat: Float64Array.from(p.centers.flat()), colors: p.colors, n: p.centers.length };
  redraw();
}

/** A voxel picked in the 3D view (by any page): asked for while a map is shown. */
async function watchPicks() {
  try {
    if (reach.view && reach.view.kind && !document.hidden && !reach.slicing) {
      const v = await call("GET", "/api/reach/view");
      if (v.serial !== reach.serial) { showView(v); redraw(); }
    }
  } catch { /* the server is restarting: ask again */ }
  setTimeout(watchPicks, PICK_POLL_MS);
}

// ---- projection pane ---------------------------------------------------------------------
function redraw() {
  const b = window.builder;
  if (b && b.redraw) b.redraw(); // the robot drawn anew, then overlay() on its "drawn" event
}

function overlay(drawn) {
  const p = reach.points;
  if (!p || !p.n || !$("reach-project").checked || !drawn.fit) return;
  const canvas = $("projection");
  const ctx = canvas.getContext("2d");
  const screen = screenOf(canvas, p.flat, drawn.view, drawn.fit);
  reach.screen = screen;
  ctx.globalAlpha = 0.6;
  for (let i = 0; i < p.n; i++) {
    const x = screen[2 * i], y = screen[2 * i + 1];
    if (Number.isNaN(x)) continue;
    ctx.fillStyle = p.colors[i];
    ctx.fillRect(x - 2, y - 2, 4, 4);
  }
  ctx.globalAlpha = 1;
  const picked = reach.picked;
  if (picked) {
    const [sx, sy] = screenOf(canvas, picked.center, drawn.view, drawn.fit);
    if (!Number.isNaN(sx)) {
      ctx.strokeStyle = "#dc143c"; ctx.lineWidth = 2;
      ctx.strokeRect(sx - 5, sy - 5, 10, 10);
    }
  }
}

/** A click (not a drag) on the projection pane picks the voxel drawn nearest it. */
function wireClicks() {
  const canvas = $("projection");
  let down = null;
  canvas.addEventListener("pointerdown", (e) => { down = [e.clientX, e.clientY]; });
  canvas.addEventListener("click", async (e) => {
    if (!down || Math.hypot(e.clientX - down[0], e.clientY - down[1]) > 4 || e.shiftKey) return;
    if (!reach.points || !reach.points.n || !$("reach-project").checked || !reach.screen) return;
    if ($("ik-drag-mode") && $("ik-drag-mode").checked) return;
    const [x, y] = canvasPoint(canvas, e);
    const i = pick(reach.screen, x, y, 8);
    if (i < 0) return;
    const p = reach.points.flat;
    try {
      reach.picked = await call("POST", "/api/reach/pick", { point: [p[3 * i], p[3 * i + 1], p[3 * i + 2]] });
      showView(await call("GET", "/api/reach/view"));
      redraw();
    } catch (err) { say(err.message, true); }
  });
}

async function init() {
  if (!buildPanel()) return;
  $("projection").addEventListener("drawn", (e) => overlay(e.detail));
  wireClicks();
  try {
    await loadChoices();
    const s = await call("GET", "/api/reach");
    progress(s);
    if (s.state === "running") follow();
    const v = await call("GET", "/api/reach/view");
    if (v.kind) await refresh();
    else showView(v);
  } catch (e) { say(e.message, true); }
  reach.ready = true;
  watchPicks();
  // another robot opened: its limbs for the tool, the files to compare with
  window.addEventListener("builder:state", (e) => {
    if ("assembly" in e.detail) loadChoices().catch((err) => say(err.message, true));
  });
}

init();
