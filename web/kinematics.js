// Inverse kinematics panel: the tool, its position, manipulability and a singularity
// warning, the list of solutions (click to move there: elbow up, elbow down...), the
// workspace cloud (drawn in the projection pane, coloured by manipulability), and dragging
// the target in the projection pane (Shift + drag, or the "Drag target" box) in the view's
// plane; "Avoid collisions" keeps the pose when an answer would put a limb into another
// (docs/collision.md). Everything goes through /api/kinematics; the robot moves by the live state the
// server sends every page. See docs/builder.md, "Drag the gripper".

import { call, el, fixed } from "./app.js";
import { rotation, project } from "./projection.js";
import { fromNow, solutionList } from "./solutions.js";

const $ = (id) => document.getElementById(id);

const ik = {
  reading: null, solutions: [], cloud: null, shown: -1, inFlight: false, drags: 0,
  sent: 0, answered: 0, askedAt: -Infinity,
};
const STATUS_MS = 100; // fewest milliseconds between two status requests

function say(text, error = false) {
  const s = $("ik-message");
  s.textContent = text;
  s.className = error ? "error" : "";
}

// ---- panel -------------------------------------------------------------------------------
function buildPanel() {
  const box = $("kinematics");
  if (!box) return false;
  const check = (id, text, title) => el("label", { title },
    el("input", { type: "checkbox", id, dataset: { testid: id } }), ` ${text}`);
  box.replaceChildren(
    el("h3", {}, "Inverse kinematics"),
    el("div", { className: "row" },
      el("label", {}, "Tool ", el("select", { id: "ik-tool-limb", dataset: { testid: "ik-tool-limb" } })),
      el("input", { id: "ik-tool-point", type: "number", min: 0, step: 1, placeholder: "last",
                    title: "point of the limb's shape (blank: its last)", dataset: { testid: "ik-tool-point" } }),
      el("button", { id: "ik-tool-set", dataset: { testid: "ik-tool-set" } }, "Set")),
    el("p", { id: "ik-tool-why", className: "hint", dataset: { testid: "ik-tool-why" } }),
    el("div", { id: "ik-target", className: "ik-readout", dataset: { testid: "ik-target" } }),
    el("div", { className: "ik-manip" },
      el("span", {}, "Manipulability "),
      el("meter", { id: "ik-manip-bar", min: 0, max: 1, low: 0.05, optimum: 1, value: 0,
                    dataset: { testid: "ik-manip-bar" } }),
      el("output", { id: "ik-manip", dataset: { testid: "ik-manip" } })),
    el("div", { id: "ik-warning", className: "ik-warning", hidden: true, dataset: { testid: "ik-warning" } }),
    el("div", { className: "row" },
      check("ik-position-only", "Position only", "dragging moves the tool point; its orientation is free"),
      check("ik-drag-mode", "Drag target", "drag in the projection pane moves the target (or hold Shift)"),
      check("ik-avoid", "Avoid collisions", "an answer that puts a limb into another is not applied (on for a robot with collision geometry)")),
    el("div", { className: "row" },
      el("button", { id: "ik-solutions-refresh", dataset: { testid: "ik-solutions-refresh" },
                     title: "every joint configuration that puts the tool where it is" }, "Solutions"),
      el("button", { id: "ik-workspace", dataset: { testid: "ik-workspace" } }, "Workspace"),
      el("input", { id: "ik-samples", type: "number", min: 1, max: 20000, step: 1000, value: 5000,
                    title: "samples", dataset: { testid: "ik-samples" } }),
      check("ik-cloud-show", "show", "draw the cloud in the 3D view and the projection pane"),
      check("ik-cloud-free", "collision-free", "leave out the samples where the robot hits itself")),
    el("ul", { id: "ik-solutions", className: "ik-solutions", dataset: { testid: "ik-solutions" } }),
    el("div", { id: "ik-message", dataset: { testid: "ik-message" } }),
  );
  $("ik-tool-set").onclick = () => setTool();
  $("ik-solutions-refresh").onclick = () => listSolutions();
  $("ik-workspace").onclick = () => workspace();
  // one toggle for both views: the server hides or shows viser's cloud and tells every page
  $("ik-cloud-show").onchange = async () => {
    repaint();
    try { await call("PUT", "/api/kinematics/cloud", { shown: $("ik-cloud-show").checked }); }
    catch (e) { say(e.message, true); }
  };
  return true;
}

async function loadTools() {
  const t = await call("GET", "/api/kinematics/tool");
  $("ik-avoid").checked = t.avoid_collisions; // each robot its own default
  const [limb, point] = t.tool.split(":");
  $("ik-tool-limb").replaceChildren(...t.limbs.map((l) =>
    el("option", { value: l.name, textContent: `${l.name} (${l.points} points)` })));
  $("ik-tool-limb").value = limb;
  $("ik-tool-point").value = point;
  // why this tool, and how to change it (the default: app/kinematics/tool_choice.py)
  $("ik-tool-why").textContent = t.default
    ? `The tool is ${t.tool}: ${t.why}. To move another point, choose its limb and point number, then Set.`
    : `The tool is ${t.tool}, chosen here: choose another limb and point number (blank: its last point), then Set.`;
}

async function setTool() {
  const point = $("ik-tool-point").value.trim();
  const tool = point === "" ? $("ik-tool-limb").value : `${$("ik-tool-limb").value}:${point}`;
  try {
    show(await call("PUT", "/api/kinematics/tool", { tool }));
    ik.noTool = null;
    say(`Tool ${tool}`);
    await loadTools();
    ik.solutions = [];
    renderSolutions();
  } catch (e) { say(e.message, true); }
}

// ---- readings ----------------------------------------------------------------------------
function show(r) {
  ik.reading = r;
  const p = r.position;
  $("ik-target").textContent = `${r.tool}: x ${fixed(p[0], 3)}  y ${fixed(p[1], 3)}  z ${fixed(p[2], 3)} m`;
  $("ik-manip-bar").value = r.reference > 0 ? Math.min(1, r.manipulability / r.reference) : 0;
  const cond = r.condition === null ? "∞" : r.condition.toPrecision(3);
  $("ik-manip").textContent = r.near_singular ? "near 0" : r.manipulability.toPrecision(3);
  $("ik-manip").title = `manipulability ${r.manipulability.toPrecision(3)}, condition number ${cond}`;
  const w = $("ik-warning");
  w.hidden = !r.near_singular;
  w.textContent = `⚠ ${r.singular ? "At" : "Near"} a singularity: ${r.singularity || "the tool cannot move in some direction here"}.`;
  markCurrent();
  redraw();
}

// Follow the page's state: one status request in flight, for the newest revision.
async function follow() {
  const b = window.builder;
  const revision = b ? b.state().revision : -1;
  if (ik.reading && ik.reading.revision >= revision && b.state().structure === ik.structure) {
    ik.shown = revision; // the IK's own answer read this revision already
  }
  // at most one status request in STATUS_MS (a playback or a slider drag makes 40 revisions
  // a second, each another request to a server busy moving the robot)
  if (b && !ik.inFlight && revision !== ik.shown && revision >= 0
      && (performance.now() - ik.askedAt >= STATUS_MS || b.state().structure !== ik.structure)) {
    ik.askedAt = performance.now();
    ik.inFlight = true;
    try {
      if (b.state().structure !== ik.structure) {
        // another robot (or other limbs): nothing said or drawn for the old one stays,
        // not its tool, its reading nor its crosshair in the projection
        ik.structure = b.state().structure;
        ik.solutions = [];
        ik.cloud = null;
        ik.reading = null;
        ik.noTool = null;
        $("ik-cloud-show").checked = false;
        $("ik-tool-limb").replaceChildren();
        $("ik-tool-point").value = "";
        $("ik-target").textContent = "";
        $("ik-warning").hidden = true;
        say("");
        renderSolutions();
        redrawPane();
        await loadTools();
        if (!(b.state().geometry?.joints || []).length) { // nothing to ask the server about
          ik.noTool = ik.structure;
          say("the robot has no movable joint", true); // the server's words (ik_service.py)
        }
      }
      // a robot without a tool (no joints, say) is told once, not asked again each move
      if (ik.noTool !== ik.structure) show(await call("GET", "/api/kinematics/status"));
      ik.shown = revision;
    } catch (e) {
      say(e.message, true);
      if (e.status >= 400 && e.status < 500) ik.noTool = ik.structure;
      ik.shown = revision;
    } finally { ik.inFlight = false; }
  }
  requestAnimationFrame(follow);
}

// ---- solutions ---------------------------------------------------------------------------
async function listSolutions() {
  say("Finding every solution…");
  try {
    const r = await call("GET", "/api/kinematics/solutions");
    ik.solutions = r.solutions;
    ik.showAll = false;
    renderSolutions();
    const hit = r.solutions.filter((s) => (s.colliding || []).length).length;
    say(`${r.solutions.length} solution${r.solutions.length === 1 ? "" : "s"} for this tool pose` +
        (hit ? ` (${hit} collide${hit === 1 ? "s" : ""} with the robot itself)` : ""));
  } catch (e) { say(e.message, true); }
}

function renderSolutions() {
  const button = (s) => {
    const name = `${s.label ? `${s.label}, ` : ""}${fromNow(s)}`;
    const hits = s.colliding || [];
    const said = hits.map(([a, c]) => `${c} hits ${a}`).join("; ");
    const b = el("button", { dataset: { testid: `ik-solution-${s.index}`, index: s.index },
                             title: `solution ${s.index + 1}: ${s.q.map((v) => fixed(v, 3)).join(", ")}` +
                                    (said ? `: collides (${said})` : ""),
                             className: hits.length ? "colliding" : "" },
      `${s.index + 1}: ${name}` + (hits.length ? " ⚠ collides" : ""));
    b.onclick = async () => {
      try {
        show(await call("POST", "/api/kinematics/solutions/apply", { index: s.index }));
        say(`Moved to solution ${s.index + 1} (${name})`);
      } catch (e) { say(e.message, true); }
    };
    return b;
  };
  $("ik-solutions").replaceChildren(...solutionList(ik.solutions, ik.showAll, button, () => {
    ik.showAll = true;
    renderSolutions();
  }));
  markCurrent();
}

function markCurrent() {
  const values = window.builder ? window.builder.state().values : {};
  for (const b of $("ik-solutions").querySelectorAll("button")) {
    if (b.dataset.index === undefined) continue; // "show all"
    const s = ik.solutions[+b.dataset.index];
    const same = Object.entries(s.values).every(([k, v]) => Math.abs((values[k] ?? NaN) - v) < 1e-6);
    b.classList.toggle("current", same);
  }
}

// ---- workspace ---------------------------------------------------------------------------
async function workspace() {
  say("Sampling the workspace…");
  try {
    const samples = Math.round(+$("ik-samples").value || 5000);
    const free = $("ik-cloud-free").checked;
    const r = await call("POST", "/api/kinematics/workspace", { samples, collision_free: free });
    showCloud(Float64Array.from(r.points.flat()), r.colors);
    if (free) say(`${r.colors.length} reachable tool points without self-collision (${r.left_out} of ${samples} samples left out)`);
  } catch (e) { say(e.message, true); }
}

function showCloud(points, colors) {
  ik.cloud = { points, colors: colors.map(([red, g, b]) => `rgb(${red},${g},${b})`) };
  $("ik-cloud-show").checked = true;
  say(`${colors.length} reachable tool points, dark blue (least manipulable) to yellow (most)`);
  redraw();
}

function bytesOf(b64) {
  return Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
}

/** A cloud the server pushed to every page (sampled from this tab, another, or viser's
 *  box): shown unless it was sampled on another robot than the one shown now. */
function pushedCloud(msg) {
  const b = window.builder;
  if (!b || msg.structure !== b.state().structure) return;
  const points = Float64Array.from(new Float32Array(bytesOf(msg.points).buffer));
  const rgb = bytesOf(msg.colors);
  const colors = Array.from({ length: msg.samples }, (_, i) => [rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2]]);
  showCloud(points, colors);
}

// ---- projection pane: cloud, target mark, dragging ----------------------------------------
/** The projection drawn again (a hidden cloud's dots go), then the overlay on it. */
function repaint() {
  const b = window.builder;
  if (b && b.drawn && b.drawn.fit && !$("ik-cloud-show").checked) b.setView(b.view());
  else redraw();
}

/** Draw the projection again without this panel's marks (they are drawn over it). */
function redrawPane() {
  if (window.builder) window.builder.redraw();
}

function redraw() {
  const b = window.builder;
  if (b && b.drawn && b.drawn.fit) overlay(b.drawn);
}

function screenOf(drawn, xy) {
  const c = $("projection");
  return [c.width / 2 + (xy[0] - drawn.fit.cx) * drawn.fit.scale,
          c.height / 2 - (xy[1] - drawn.fit.cy) * drawn.fit.scale];
}

function overlay(drawn) {
  const ctx = $("projection").getContext("2d");
  if (ik.cloud && $("ik-cloud-show").checked) {
    const { xy, visible } = project(ik.cloud.points, drawn.view);
    ctx.globalAlpha = 0.7;
    for (let i = 0; i < visible.length; i++) {
      if (!visible[i]) continue;
      const [x, y] = screenOf(drawn, [xy[2 * i], xy[2 * i + 1]]);
      ctx.fillStyle = ik.cloud.colors[i];
      ctx.fillRect(x - 1.5, y - 1.5, 3, 3);
    }
    ctx.globalAlpha = 1;
  }
  // the tool's crosshair: only the robot's own (not the last robot's, before it is read)
  if (ik.reading && window.builder && ik.structure === window.builder.state().structure) {
    const { xy, visible } = project(ik.reading.position, drawn.view);
    if (visible[0]) {
      const [x, y] = screenOf(drawn, xy);
      ctx.strokeStyle = ik.reading.near_singular ? "#d32f2f" : "#7b1fa2";
      ctx.lineWidth = 2;
      ctx.beginPath(); ctx.arc(x, y, 7, 0, 2 * Math.PI);
      ctx.moveTo(x - 11, y); ctx.lineTo(x + 11, y); ctx.moveTo(x, y - 11); ctx.lineTo(x, y + 11);
      ctx.stroke();
    }
  }
}

/** World move of a canvas-pixel move (du, dv, screen y up) at world point p, in the view's plane. */
export function viewPlaneMove(view, fit, p, du, dv) {
  const R = rotation(view);
  const y = R[3] * p[0] + R[4] * p[1] + R[5] * p[2];
  const depth = view.kind === "perspective" ? y + view.distance : 1;
  const a = (du / fit.scale) * depth, b = (dv / fit.scale) * depth;
  const d = view.kind === "front" || view.kind === "perspective" ? [a, 0, b]
    : view.kind === "side" ? [0, a, b] : [a, b, 0];
  // world = R^T · view
  return [0, 1, 2].map((k) => R[k] * d[0] + R[3 + k] * d[1] + R[6 + k] * d[2]);
}

function wireDrag() {
  const canvas = $("projection");
  let start = null, pending = null;
  const send = async () => {
    if (ik.busy || !pending) return;
    const body = pending;
    pending = null;
    ik.busy = true;
    ik.sent++;
    try {
      const r = await call("POST", "/api/kinematics/ik", body);
      ik.answered++;
      show(r.reading);
      if (!r.applied) say(r.kept.message[0].toUpperCase() + r.kept.message.slice(1), true);
      else say(r.success ? "Reached" : `Out of reach: the closest pose is ${r.position_error.toFixed(3)} m off`, !r.success);
    } catch (e) { say(e.message, true); }
    finally { ik.busy = false; send(); }
  };
  // Capture on the parent, before the pane's own orbit handler sees the event.
  const host = canvas.parentElement;
  host.addEventListener("pointerdown", (e) => {
    if (e.target !== canvas || !(e.shiftKey || $("ik-drag-mode").checked) || !ik.reading) return;
    e.stopPropagation();
    ik.drags++;
    start = { x: e.clientX, y: e.clientY, pose: ik.reading.pose.map((r) => r.slice()),
              gesture: `page-ik-${Date.now()}-${ik.drags}` };
    canvas.setPointerCapture(e.pointerId);
  }, true);
  host.addEventListener("pointermove", (e) => {
    if (!start) return;
    e.stopPropagation();
    const b = window.builder;
    const rect = canvas.getBoundingClientRect();
    const sx = canvas.width / rect.width, sy = canvas.height / rect.height;
    const p0 = start.pose.map((r) => r[3]).slice(0, 3);
    const d = viewPlaneMove(b.view(), b.drawn.fit, p0, (e.clientX - start.x) * sx, -(e.clientY - start.y) * sy);
    const position = p0.map((v, k) => v + d[k]);
    const avoid_collisions = $("ik-avoid").checked;
    pending = $("ik-position-only").checked
      ? { position, drag: true, gesture: start.gesture, avoid_collisions }
      : { pose: start.pose.map((r, i) => (i < 3 ? [r[0], r[1], r[2], position[i]] : r)),
          drag: true, gesture: start.gesture, avoid_collisions };
    send();
  }, true);
  const end = (e) => { if (start) { e.stopPropagation(); start = null; } };
  host.addEventListener("pointerup", end, true);
  host.addEventListener("pointercancel", end, true);
}

function init() {
  if (!buildPanel()) return;
  $("projection").addEventListener("drawn", (e) => overlay(e.detail));
  window.addEventListener("builder:workspace", (e) => pushedCloud(e.detail));
  window.addEventListener("builder:cloud", (e) => {
    if ($("ik-cloud-show").checked !== e.detail.shown) { $("ik-cloud-show").checked = e.detail.shown; repaint(); }
  });
  wireDrag();
  window.builderIK = ik;
  requestAnimationFrame(follow);
}

init();
