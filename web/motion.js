// The motion panel: a motor's curves and gear-ratio table, keyframes, motions planned
// through them, a timeline playing them on the server (so every page and viser follow),
// plots of each joint's position and speed with the limiting axis, CSV/JSON export.
// Everything changes through the server's API; state messages come from app.js as the
// "builder:state" event. See docs/builder.md ("Motors", "Keyframes and motions").

import { call, parseNumber, status, withBusy } from "./app.js";
import { PALETTE as COLORS } from "./draw.js";

const $ = (id) => document.getElementById(id);
const RPM = 60 / (2 * Math.PI);
const MOTOR_FIELDS = ["voltage", "stall_torque", "no_load_rpm", "resistance", "rotor_inertia"];
const DRIVE_FIELDS = ["ratio", "radius", "lead", "efficiency", "load", "standing", "speed_fraction"];

const ms = {
  drives: {}, kinds: {}, keyframes: {}, joints: [], analysis: null, plan: null,
  status: { playing: false, t: 0, duration: 0, speed: 1, plan: 0, version: -1 }, formEdited: false,
  refreshed: -1,
};
window.motion = ms; // for tests and scripts

function say(text, error = false) {
  const s = $("motion-status");
  s.textContent = text;
  s.className = error ? "error" : "ok";
}

/** Run fn, then say ``what`` (or the sentence fn returned: what it did instead). */
async function act(what, fn) {
  try {
    const said = await withBusy(fn);
    if (typeof said === "string") say(said);
    else if (what) say(what);
  } catch (e) {
    say(e.message, true);
  }
}

// ---- plotting ------------------------------------------------------------------------
/** Ticks from lo to hi at a round step (1, 2 or 5 times a power of ten), about n of them. */
export function niceTicks(lo, hi, n = 5) {
  const raw = (hi - lo) / n;
  if (!(raw > 0) || !Number.isFinite(raw)) return [lo];
  const power = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 5, 10].map((m) => m * power)  // the round step nearest raw
    .reduce((a, b) => (Math.abs(Math.log(b / raw)) < Math.abs(Math.log(a / raw)) ? b : a));
  const ticks = [];
  const first = Math.ceil(lo / step - 1e-9);
  for (let i = first; i * step <= hi + 1e-9 * step && ticks.length < 4 * n + 2; i++) {
    ticks.push(i === 0 ? 0 : +(i * step).toPrecision(12));
  }
  return ticks;
}

/** Line plot on a canvas: series [{x, y, color, label}], points [{x, y, color, label}],
 *  bands [{x0, x1, color, label}] along the bottom, an optional vertical cursor, marks
 *  [{x, color, label}]: dashed vertical lines (the first collision of a motion). */
function plot(canvas, { series, points = [], bands = [], cursor = null, marks = [], xlabel, ylabel }) {
  const ctx = canvas.getContext("2d");
  const W = canvas.width, H = canvas.height;
  // canvas pixels a CSS pixel: the text is 11 CSS pixels however the canvas is scaled
  const k = canvas.clientWidth ? W / canvas.clientWidth : 1;
  const font = Math.round(11 * k);
  const L = Math.round(52 * k), R = Math.round(10 * k), T = Math.round(22 * k);
  const B = Math.round((bands.length ? 46 : 32) * k);
  ctx.clearRect(0, 0, W, H);
  const xs = series.flatMap((s) => s.x).concat(points.map((p) => p.x));
  const ys = series.flatMap((s) => s.y).concat(points.map((p) => p.y));
  if (!xs.length) return;
  let [x0, x1] = [Math.min(...xs), Math.max(...xs)];
  let [y0, y1] = [Math.min(0, ...ys), Math.max(...ys)];
  if (x1 === x0) x1 = x0 + 1;
  if (y1 === y0) y1 = y0 + 1;
  const pad = 0.05 * (y1 - y0);
  y0 -= y0 < 0 ? pad : 0;
  y1 += pad + (points.some((p) => p.above) ? 3 * pad : 0); // room for a peak's label
  const px = (x) => L + ((x - x0) / (x1 - x0)) * (W - L - R);
  const py = (y) => T + (1 - (y - y0) / (y1 - y0)) * (H - T - B);
  ctx.font = `${font}px system-ui, sans-serif`;
  // round ticks on both axes, with faint grid lines (zero a little darker)
  const yTicks = niceTicks(y0, y1, Math.max(2, Math.round((H - T - B) / (4 * font))));
  const xTicks = niceTicks(x0, x1, Math.max(2, Math.round((W - L - R) / (7 * font))));
  ctx.lineWidth = 1;
  ctx.fillStyle = "#555";
  for (const v of yTicks) {
    ctx.strokeStyle = v === 0 ? "#cfcfcf" : "#eee";
    ctx.beginPath(); ctx.moveTo(L, py(v)); ctx.lineTo(W - R, py(v)); ctx.stroke();
    ctx.textAlign = "right";
    ctx.fillText(fmt(v), L - 4, py(v) + font / 3);
  }
  for (const v of xTicks) {
    ctx.strokeStyle = "#eee";
    ctx.beginPath(); ctx.moveTo(px(v), T); ctx.lineTo(px(v), H - B); ctx.stroke();
    ctx.textAlign = "center";
    ctx.fillText(fmt(v), px(v), H - B + font + 2);
  }
  ctx.strokeStyle = "#bbb";
  ctx.beginPath();
  ctx.moveTo(L, T); ctx.lineTo(L, H - B); ctx.lineTo(W - R, H - B);
  ctx.stroke();
  ctx.textAlign = "center";
  ctx.fillText(xlabel, (L + W - R) / 2, H - B + 2 * font + 4);
  ctx.save();
  ctx.translate(font, (T + H - B) / 2); ctx.rotate(-Math.PI / 2); ctx.fillText(ylabel, 0, 0);
  ctx.restore();
  for (const s of series) {
    ctx.strokeStyle = s.color;
    ctx.lineWidth = s.width || 1.5;
    ctx.setLineDash(s.dash || []);
    ctx.beginPath();
    s.x.forEach((x, i) => (i ? ctx.lineTo(px(x), py(s.y[i])) : ctx.moveTo(px(x), py(s.y[i]))));
    ctx.stroke();
  }
  ctx.setLineDash([]);
  ctx.lineWidth = 1;
  for (const p of points) {
    ctx.fillStyle = p.color;
    ctx.beginPath(); ctx.arc(px(p.x), py(p.y), 4, 0, 2 * Math.PI); ctx.fill();
    if (p.label && p.above) { // a peak: the label centred above it, clear of the curve
      ctx.textAlign = "center";
      const w = ctx.measureText(p.label).width;
      const x = Math.min(Math.max(px(p.x), L + w / 2), W - R - w / 2);
      ctx.fillStyle = "#fff";
      ctx.fillRect(x - w / 2 - 2, py(p.y) - 19, w + 4, 12);
      ctx.fillStyle = p.color;
      ctx.fillText(p.label, x, py(p.y) - 9);
    } else if (p.label) {
      ctx.textAlign = px(p.x) > W / 2 ? "right" : "left";
      ctx.fillText(p.label, px(p.x) + (px(p.x) > W / 2 ? -6 : 6), py(p.y) - 5);
    }
  }
  for (const b of bands) {
    const a = px(b.x0), w = Math.max(px(b.x1) - a, 1);
    ctx.fillStyle = b.color;
    ctx.fillRect(a, H - 18, w, 12);
    if (b.label && w > ctx.measureText(b.label).width + 4) {
      ctx.fillStyle = "#fff";
      ctx.textAlign = "center";
      ctx.fillText(b.label, a + w / 2, H - 9);
    }
  }
  for (const m of marks) {
    ctx.strokeStyle = ctx.fillStyle = m.color;
    ctx.lineWidth = 2;
    ctx.setLineDash([4, 3]);
    ctx.beginPath(); ctx.moveTo(px(m.x), T); ctx.lineTo(px(m.x), H - B); ctx.stroke();
    ctx.setLineDash([]);
    ctx.lineWidth = 1;
    ctx.textAlign = px(m.x) > W / 2 ? "right" : "left";
    if (m.label) ctx.fillText(m.label, px(m.x) + (px(m.x) > W / 2 ? -4 : 4), T + 10);
  }
  const frame = { px, T, H };
  drawCursor(ctx, frame, cursor);
  // legend
  let lx = 4;
  ctx.textAlign = "left";
  for (const s of series.filter((s) => s.label)) {
    ctx.fillStyle = s.color;
    ctx.fillRect(lx, 6, 10, 3);
    ctx.fillStyle = "#333";
    ctx.fillText(s.label, lx + 13, 11);
    lx += ctx.measureText(s.label).width + 22;
  }
  return frame;
}

/** The playhead: a vertical line at time ``cursor`` (none for null) in a plot's ``frame``. */
function drawCursor(ctx, frame, cursor) {
  if (cursor === null || !frame) return;
  const { px, T, H } = frame;
  ctx.strokeStyle = "#222";
  ctx.lineWidth = 1;
  ctx.beginPath(); ctx.moveTo(px(cursor), T); ctx.lineTo(px(cursor), H - 4); ctx.stroke();
}

const cssSize = (r) => `${Math.round(r.width)}x${Math.round(r.height)}`;

/** :func:`plot` with a moving playhead: the plot without it is drawn once per ``key``
 *  (the plan, the canvas's size, the units; anew when its CSS size changes) and kept in an offscreen copy, so that a new
 *  playhead (every playback frame, 40 a second) only copies it back and draws one line. */
function plotAt(canvas, key, options, cursor) {
  const W = canvas.width, H = canvas.height;
  let kept = canvas.kept;
  if (!kept || kept.W !== W || kept.H !== H || kept.key.some((k, i) => k !== key[i])) {
    // (its CSS size is watched, not read: reading it each frame forced a layout each frame;
    // the observer's first call, and any of the size plotted, is no change)
    if (!canvas.watched) {
      canvas.watched = new ResizeObserver(([e]) => {
        if (cssSize(e.contentRect) === canvas.kept?.css) return;
        canvas.kept = null;
        drawPlan();
      });
      canvas.watched.observe(canvas);
    }
    const frame = plot(canvas, { ...options(), cursor: null });
    const css = cssSize({ width: canvas.clientWidth, height: canvas.clientHeight }); // laid out once a plot
    const copy = document.createElement("canvas");
    copy.width = W; copy.height = H;
    copy.getContext("2d").drawImage(canvas, 0, 0);
    kept = canvas.kept = { key, W, H, copy, frame, css };
  }
  const ctx = canvas.getContext("2d");
  ctx.clearRect(0, 0, W, H);
  ctx.drawImage(kept.copy, 0, 0);
  drawCursor(ctx, kept.frame, cursor);
}

function fmt(v) {
  if (v === null || v === undefined) return "—";
  const a = Math.abs(v);
  if (a !== 0 && (a >= 1e4 || a < 1e-2)) return v.toExponential(2);
  return (+v.toPrecision(4)).toString();
}

// ---- drives and the motor panel ----------------------------------------------------
async function refreshDrives() {
  const d = await call("GET", "/api/drives");
  ms.drives = d.drives;
  ms.kinds = d.kinds;
  renderLimits();
  const sel = $("motor-source");
  const keep = sel.value;
  sel.replaceChildren(new Option("datasheet (no joint)", ""),
    ...Object.keys(d.drives).map((n) => new Option(`${n}${d.drives[n] ? "" : " (no drive)"}`, n)));
  if ([...sel.options].some((o) => o.value === keep)) sel.value = keep;
  // an unedited form shows the chosen joint's drive as it now is (removed, undone, set
  // in another tab); what the user typed stays until Apply or another joint
  if (sel.value && !ms.formEdited) fillForm(ms.drives[sel.value] || null);
}

function fillForm(drive) {
  const m = drive ? drive.motor : {};
  const shown = (v) => (v === undefined || v === null ? "" : +(+v).toPrecision(10)); // 6000, not 6000.000000000001
  for (const f of MOTOR_FIELDS) $(`motor-${f}`).value = shown(m[f]);
  $("motor-mechanism").value = drive ? drive.mechanism : "gear";
  for (const f of DRIVE_FIELDS) $(`motor-${f}`).value = shown(drive ? drive[f] : undefined);
  showMechanism();
  ms.formEdited = false;
}

function showMechanism() {
  const kind = $("motor-mechanism").value;
  $("motor-radius-row").hidden = !(kind === "pulley" || kind === "rack");
  $("motor-lead-row").hidden = kind !== "screw";
}

function formDrive() {
  const num = (id) => {
    const text = $(id).value.trim();
    return text === "" ? undefined : Number(text);
  };
  const motor = {};
  for (const f of MOTOR_FIELDS) if (num(`motor-${f}`) !== undefined) motor[f] = num(`motor-${f}`);
  const drive = { motor, mechanism: $("motor-mechanism").value };
  const kind = drive.mechanism;
  for (const f of DRIVE_FIELDS) {
    if ((f === "radius" && !(kind === "pulley" || kind === "rack")) || (f === "lead" && kind !== "screw")) continue;
    if (num(`motor-${f}`) !== undefined) drive[f] = num(`motor-${f}`);
  }
  return drive;
}

// What a motor's datasheet must give before it can be analysed (app/engine/drive.py).
const MOTOR_NEEDS = { voltage: "voltage (V)", stall_torque: "stall torque (N·m)",
  no_load_rpm: "no-load speed (rpm)", resistance: "resistance (Ω)" };

/** Throws the sentence naming every datasheet figure the form's drive lacks ("… then
 *  ``next``"), in the page's words rather than the server's ("motor has no voltage"). */
function needFigures(drive, next) {
  const missing = Object.keys(MOTOR_NEEDS).filter((f) => drive.motor[f] === undefined);
  if (!missing.length) return;
  const named = missing.map((f) => MOTOR_NEEDS[f]);
  const list = named.length > 1 ? `${named.slice(0, -1).join(", ")} and ${named[named.length - 1]}` : named[0];
  throw new Error(`fill in the motor's ${list} from its datasheet, then ${next}`);
}

async function analyse() {
  const joint = $("motor-source").value;
  const body = joint && !ms.formEdited && ms.drives[joint] ? { joint } : { drive: formDrive() };
  if (body.drive) needFigures(body.drive, "Analyse");
  ms.analysis = await call("POST", "/api/motor", body);
  drawMotor();
}

function drawMotor() {
  const a = ms.analysis;
  if (!a) return;
  const c = a.curves;
  const rpm = c.speed.map((w) => w * RPM);
  const shown = a.operating_points;
  const pointColor = (p) => (p.label.startsWith("design") ? "#555" : p.within ? "#2e7d32" : "#c62828");
  plot($("motor-torque-plot"), {
    series: [{ x: rpm, y: c.torque, color: "#1f77b4", label: "torque (N·m)" }],
    points: shown.map((p) => ({ x: p.speed * RPM, y: p.torque, color: pointColor(p), label: p.label })),
    xlabel: "motor speed (rpm)", ylabel: "torque (N·m)",
  });
  plot($("motor-power-plot"), {
    series: [
      { x: rpm, y: c.power, color: "#2ca02c", label: "output power (W)" },
      { x: rpm, y: c.heat, color: "#d62728", label: "heat i²R (W)", dash: [4, 3] },
    ],
    points: [{ x: a.motor.speed_at_max_power * RPM, y: a.motor.max_power, color: "#2ca02c",
      label: `max ${fmt(a.motor.max_power)} W`, above: true },
    ...shown.map((p) => ({ x: p.speed * RPM, y: p.power, color: pointColor(p), label: "" }))],
    xlabel: "motor speed (rpm)", ylabel: "power (W)",
  });
  const m = a.motor;
  const unit = a.drive.mechanism === "gear" ? ["rad/s", "rad/s²"] : ["m/s", "m/s²"];
  $("motor-figures").innerHTML = [
    `k<sub>V</sub> ${fmt(m.k_v)} V·s/rad, k<sub>T</sub> ${fmt(m.k_t)} N·m/A`,
    `stall current ${fmt(m.stall_current)} A, no-load ${fmt(m.no_load_speed * RPM)} rpm`,
    `max power ${fmt(m.max_power)} W at ${fmt(m.speed_at_max_power * RPM)} rpm (heat there ${fmt(m.heat_at_max_power)} W)`,
    `time constant ${fmt(m.time_constant * 1000)} ms; matched ratio ${fmt(a.matched_ratio)} (now ${fmt(a.drive.ratio)})`,
    `peak acceleration ${fmt(a.figures.max_acceleration)} ${unit[1]}, top speed ${fmt(a.figures.top_speed)} ${unit[0]}`,
    `planned limits: speed ${fmt(a.limits.speed)} ${unit[0]}, acceleration ${fmt(a.limits.acceleration)} ${unit[1]}`,
    ...shown.map((p) => `${p.label}${p.time !== null ? ` (t = ${fmt(p.time)} s)` : ""}: ${fmt(p.torque)} N·m at ${fmt(p.speed * RPM)} rpm, ${p.within ? "within" : "beyond"} the line (${fmt(p.available_torque)} N·m)`),
    ...a.warnings.map((w) => `<span class="warn">${w}</span>`),
  ].map((s) => `<div>${s}</div>`).join("");
  const now = a.drive.ratio;
  const radius = a.drive.mechanism !== "gear"; // a gear has no pulley radius nor lead
  const rows = a.ratio_table.map((r) => {
    const near = r.ratio !== null && Math.abs(r.ratio / now - 1) < 0.05;
    return `<tr class="${near ? "current" : ""}"><td>${fmt(r.factor)}×</td><td>${fmt(r.ratio)}</td>` +
      (radius ? `<td>${fmt(r.pulley * 1000)}</td>` : "") + `<td>${fmt(r.max_acceleration)}</td>` +
      `<td>${fmt(r.relative_acceleration * 100)}%</td><td>${fmt(r.top_speed)}</td>` +
      `<td>${fmt(r.standing_torque)}</td><td>${fmt(r.holding_heat)}</td></tr>`;
  });
  $("motor-table").querySelector("tbody").innerHTML = rows.join("") ||
    `<tr><td colspan="${radius ? 8 : 7}">(give a load and a rotor inertia for the table)</td></tr>`;
  $("motor-table").querySelector("thead").innerHTML =
    `<tr><th title="ratio as a multiple of the matched ratio">× match</th><th>ratio</th>` +
    (radius ? `<th title="pulley radius, mm (or lead per radian, mrad)">r<br>mm</th>` : "") +
    `<th title="peak acceleration">peak acc.<br>${unit[1]}</th><th>of match</th>` +
    `<th>top speed<br>${unit[0]}</th><th title="holding torque">hold τ<br>N·m</th>` +
    `<th>hold heat<br>W</th></tr>`;
}

function wireMotor() {
  $("motor-source").onchange = () => {
    const j = $("motor-source").value;
    fillForm(j ? ms.drives[j] : null);
    if (j && ms.drives[j]) act("", analyse);
  };
  $("motor-mechanism").onchange = () => { showMechanism(); ms.formEdited = true; };
  for (const f of [...MOTOR_FIELDS, ...DRIVE_FIELDS]) {
    $(`motor-${f}`).addEventListener("input", () => { ms.formEdited = true; });
  }
  // the status says what was analysed: the joint's drive as set, or the form's figures
  $("motor-analyse").onclick = () => act("", async () => {
    const j = $("motor-source").value;
    const own = j && !ms.formEdited && ms.drives[j];
    await analyse();
    say(own ? `${j}'s drive analysed` : j ? `the form's drive analysed (not yet ${j}'s: Apply sets it)`
      : "the datasheet's motor analysed");
  });
  $("motor-apply").onclick = () => act("", async () => {
    const j = $("motor-source").value;
    if (!j) throw new Error("choose a joint to give this drive to");
    const drive = formDrive();
    needFigures(drive, "Apply");
    await call("PUT", `/api/drives/${encodeURIComponent(j)}`, drive);
    await refreshDrives();
    ms.formEdited = false;
    await analyse();
    say(`drive set on ${j} and analysed`);
  });
  $("motor-remove").onclick = () => act("drive removed", async () => {
    const j = $("motor-source").value;
    if (!j) throw new Error("choose a joint whose drive to remove");
    await call("DELETE", `/api/drives/${encodeURIComponent(j)}`);
    await refreshDrives();
  });
}

// ---- keyframes -------------------------------------------------------------------------
async function refreshKeyframes() {
  const d = await call("GET", "/api/keyframes");
  ms.keyframes = d.keyframes;
  ms.joints = d.joints;
  const names = Object.keys(d.keyframes);
  $("keyframe-list").replaceChildren(...names.map((name) => {
    const li = document.createElement("li");
    li.dataset.testid = `keyframe-${name}`;
    const label = document.createElement("span");
    label.textContent = name;
    label.className = "kf-name";
    const button = (text, title, fn) => {
      const b = document.createElement("button");
      b.textContent = text;
      b.title = title;
      b.dataset.testid = `keyframe-${text.toLowerCase()}-${name}`;
      b.onclick = () => act(`${text.toLowerCase()}: ${name}`, fn);
      return b;
    };
    li.append(label,
      button("Go", "Pose the robot here", () => call("POST", `/api/keyframes/${encodeURIComponent(name)}/go`)),
      button("Update", "Set to the present pose", () => call("PUT", `/api/keyframes/${encodeURIComponent(name)}`)),
      button("Rename", "Rename this keyframe", async () => {
        const to = prompt(`Rename keyframe '${name}' to`, name);
        if (!to || to.trim() === name) return `not renamed: keyframe '${name}' is as it was`;
        await call("PATCH", `/api/keyframes/${encodeURIComponent(name)}`, { name: to.trim() });
        return `keyframe '${name}' renamed to '${to.trim()}'`;
      }),
      button("Delete", "Delete this keyframe", () => call("DELETE", `/api/keyframes/${encodeURIComponent(name)}`)));
    return li;
  }));
  for (const id of ["motion-from", "motion-to"]) {
    const sel = $(id);
    const keep = sel.value;
    sel.replaceChildren(...names.map((n) => new Option(n, n)));
    if (names.includes(keep)) sel.value = keep;
    else if (id === "motion-to" && names.length > 1) sel.value = names[names.length - 1];
  }
}

function wireKeyframes() {
  $("keyframe-save").onclick = () => act("pose saved", async () => {
    const name = $("keyframe-name").value.trim();
    if (!name) throw new Error("give the keyframe a name");
    await call("POST", "/api/keyframes", { name });
    $("keyframe-name").value = "";
    await refreshKeyframes();
  });
}

// ---- motions, timeline, plots ------------------------------------------------------------
function jointColor(name) {
  return COLORS[Math.max(0, (ms.plan ? ms.plan.joints : ms.joints).indexOf(name)) % COLORS.length];
}

// ---- joint limits for planning ------------------------------------------------------------
// A joint without a drive is planned within the limits of this table (shown in degrees or
// metres, sent in radians or metres): the joint's `velocity` where the robot gives one,
// else a modest default; full speed in ACCEL_TIME s. Typed values are kept per joint.
const DEG = Math.PI / 180;
const ACCEL_TIME = 0.25; // s to full speed, for the default acceleration
const DEFAULT_SPEED = { revolute: 90 * DEG, prismatic: 0.25 }; // rad/s, m/s
const typedLimits = {}; // joint -> {speed, acceleration} as typed (shown units)
let limitsKey = "";

const degrees = (joint) => ms.kinds[joint] !== "prismatic";
function defaultLimits(joint) {
  const limb = window.builder?.state().assembly?.limbs.find((l) => l.name === joint);
  const v = limb && limb.velocity > 0 ? limb.velocity : DEFAULT_SPEED[ms.kinds[joint]] ?? DEFAULT_SPEED.revolute;
  const k = degrees(joint) ? 1 / DEG : 1;
  return { speed: +(v * k).toPrecision(4), acceleration: +((v / ACCEL_TIME) * k).toPrecision(4) };
}

function renderLimits() {
  const names = Object.keys(ms.drives);
  const key = JSON.stringify(names.map((n) => [n, ms.kinds[n], !!ms.drives[n]]));
  if (key === limitsKey) return;
  limitsKey = key;
  $("motion-limits-table").tBodies[0].replaceChildren(...names.map((n) => {
    const tr = document.createElement("tr");
    const name = document.createElement("td");
    name.textContent = n;
    tr.append(name);
    if (ms.drives[n]) {
      const td = document.createElement("td");
      td.colSpan = 2;
      td.className = "muted";
      td.textContent = "its drive's limits";
      tr.append(td);
      return tr;
    }
    const unit = degrees(n) ? "°" : "m";
    const shown = typedLimits[n] || defaultLimits(n);
    for (const [field, suffix] of [["speed", "/s"], ["acceleration", "/s²"]]) {
      const td = document.createElement("td");
      const input = document.createElement("input");
      Object.assign(input, { inputMode: "decimal", value: shown[field], title: `${n}: ${field} limit, ${unit}${suffix}` });
      input.dataset.testid = `limit-${n}-${field}`;
      input.oninput = () => {
        typedLimits[n] = { ...(typedLimits[n] || defaultLimits(n)), [field]: input.value };
        input.classList.remove("invalid");
      };
      const u = document.createElement("span");
      u.className = "unit";
      u.textContent = `${unit}${suffix}`;
      td.append(input, u);
      tr.append(td);
    }
    return tr;
  }));
}

/** The table's limits of the joints without a drive, in SI units; throws the sentence
 *  (and marks the field) for one that is not a number above zero. */
function readLimits() {
  const out = {};
  for (const n of Object.keys(ms.drives)) {
    if (ms.drives[n]) continue;
    const k = degrees(n) ? DEG : 1;
    const limit = {};
    for (const field of ["speed", "acceleration"]) {
      const input = document.querySelector(`[data-testid="limit-${n}-${field}"]`);
      if (!input) continue;
      const parsed = parseNumber(input.value, `${n}'s ${field} limit`);
      const problem = parsed.error || (parsed.blank ? `give ${n}'s ${field} limit`
        : parsed.value <= 0 ? `${n}'s ${field} limit must be above zero, not ${parsed.value}` : null);
      input.classList.toggle("invalid", !!problem);
      if (problem) { $("motion-limits").open = true; input.focus(); throw new Error(problem); }
      limit[field] = parsed.value * k;
    }
    if ("speed" in limit) out[n] = limit;
  }
  return out;
}

/** A plan's outcome where the user looks: beside the Plan button and in the status line. */
function planSaid(text, error) {
  const e = $("motion-plan-error");
  e.textContent = error ? text : "";
  e.hidden = !error;
  status(text, error);
  say(text, error);
}

async function planMotion() {
  const via = $("motion-via").value.split(",").map((s) => s.trim()).filter(Boolean);
  const keyframes = [$("motion-from").value, ...via, $("motion-to").value];
  if (!$("motion-from").value || !$("motion-to").value) {
    throw new Error("save at least two poses as keyframes first (Keyframes, above), then choose From and To");
  }
  const plan = await call("POST", "/api/motion/plan", {
    keyframes, linear: $("motion-linear").checked, profile: $("motion-profile").value,
    limits: readLimits(),
  });
  showPlan(plan);
  showStatus(plan.playback);
  return plan;
}

function showPlan(plan) {
  ms.plan = plan;
  ms.planId = plan.playback.plan;
  $("timeline").max = plan.duration;
  $("timeline").step = Math.max(plan.duration / 1000, 0.0005);
  $("timeline").disabled = $("play").disabled = false;
  const runs = plan.runs.filter((r) => r.joint);
  const route = plan.segments.map((s) => `${s.start} → ${s.goal} (${s.kind})`).join(", ");
  $("motion-summary").textContent = runs.length
    ? `${route}: ${fmt(plan.duration)} s, ${plan.times.length} samples. Limiting: ` +
      runs.map((r) => `${r.joint} ${r.kind} ${fmt(r.t0) === fmt(r.t1) ? `at ${fmt(r.t0)}` : `${fmt(r.t0)}–${fmt(r.t1)}`} s`).join("; ")
    : `${route}: nothing moves (the robot is already at the goal), ${fmt(plan.duration)} s.`;
  showCollision(plan);
  drawPlan();
}

const COLLIDING_COLOR = "#d0021b"; // web/app.js's: a colliding limb's colour
/** The plan's first self-collision (app/server/plan_collisions.py): a line under the
 *  timeline, a red mark on the timeline at its time, and a dashed line on the plots. */
function showCollision(plan) {
  const c = plan && plan.collision;
  const e = $("motion-collision");
  e.hidden = !c;
  e.textContent = c ? `⚠ The motion collides: first at ${c.time.toFixed(3)} s (sample ${c.index}): ${c.words}` : "";
  const tl = $("timeline");
  if (c && plan.duration > 0) {
    const at = (100 * c.time) / plan.duration;
    tl.style.background = `linear-gradient(to right, transparent ${at - 0.6}%, ${COLLIDING_COLOR} ${at - 0.6}%, ` +
      `${COLLIDING_COLOR} ${at + 0.6}%, transparent ${at + 0.6}%)`;
    tl.title = `first collision at ${c.time.toFixed(3)} s: ${c.words}`;
  } else {
    tl.style.background = "";
    tl.title = "";
  }
}

function drawPlan() {
  const p = ms.plan;
  if (!p) return;
  const t = ms.status.t;
  const bands = p.runs.filter((r) => r.joint).map((r) => ({
    x0: r.t0, x1: r.t1, color: jointColor(r.joint), label: `${r.joint} ${r.kind}`,
  }));
  // revolute joints in degrees (as the sliders), prismatic ones in metres
  const kinds = Object.fromEntries((window.builder?.state().geometry?.joints || []).map((j) => [j.name, j.kind]));
  const scale = p.joints.map((n) => (kinds[n] === "prismatic" ? 1 : 180 / Math.PI));
  const column = (rows, j) => rows.map((row) => row[j] * scale[j]);
  for (const [id, rows, ylabel] of [["plot-position", p.positions, "position (° or m)"],
    ["plot-speed", p.velocities, "speed (°/s or m/s)"]]) {
    plotAt($(id), [p, scale.join()], () => ({
      series: p.joints.map((n, j) => ({ x: p.times, y: column(rows, j), color: jointColor(n), label: n })),
      bands, xlabel: "time (s) · band: limiting axis", ylabel,
      marks: p.collision ? [{ x: p.collision.time, color: COLLIDING_COLOR, label: "collision" }] : [],
    }), t);
  }
}

function clearPlan() {
  ms.plan = null;
  ms.planId = 0;
  $("timeline").disabled = $("play").disabled = true;
  $("timeline").value = 0;
  $("motion-summary").textContent = "";
  showCollision(null);
  for (const id of ["plot-position", "plot-speed"]) {
    const c = $(id);
    c.getContext("2d").clearRect(0, 0, c.width, c.height);
    c.kept = null;
  }
}

function showStatus(s) {
  if (s.version < ms.status.version) return; // an older playhead than the one shown
  ms.status = s;
  if (s.plan === 0 && ms.plan) clearPlan(); // dropped by the server (another robot)
  if (s.plan > 0 && ms.planId !== s.plan) { // planned in another page
    ms.planId = s.plan;
    call("GET", "/api/motion/plan").then(showPlan).catch(() => {});
  }
  $("play").textContent = s.playing ? "Pause" : "Play";
  const speed = [...$("motion-speed").options].find((o) => +o.value === s.speed);
  if (speed) $("motion-speed").value = speed.value; // set in another tab, or in viser
  if (!scrubbing) $("timeline").value = s.t;
  $("timeline-t").textContent = `${s.t.toFixed(3)} / ${s.duration.toFixed(3)} s`;
  $("limiting-now").textContent = s.limiting ? `limiting: ${s.limiting} (${s.limit})` : "limiting: — (at rest)";
  $("limiting-now").style.color = s.limiting ? jointColor(s.limiting) : "";
  drawPlan();
}

let scrubbing = false;
let scrubGesture = 0;
let seekBusy = false, seekNext = null;
async function seek(t) {
  seekNext = t;
  if (seekBusy) return;
  seekBusy = true;
  try {
    while (seekNext !== null) {
      const body = { t: seekNext, gesture: `${tabId}-${scrubGesture}` };
      seekNext = null;
      showStatus(await call("POST", "/api/playback/seek", body));
    }
  } catch (e) { say(e.message, true); } finally { seekBusy = false; }
}
const tabId = Math.random().toString(36).slice(2, 8);

function wireMotion() {
  $("motion-plan").onclick = async () => {
    status("planning the motion…", "working");
    try {
      const plan = await withBusy(planMotion);
      const c = plan.collision;
      planSaid(`motion planned: ${fmt(plan.duration)} s` +
        (c ? `; it collides at ${c.time.toFixed(3)} s: ${c.words}` : ""), false);
    } catch (e) {
      planSaid(e.message, true);
    }
  };
  $("play").onclick = () => act("", async () => {
    showStatus(await call("POST", ms.status.playing ? "/api/playback/pause" : "/api/playback/play"));
  });
  $("motion-speed").onchange = () => act("", async () =>
    showStatus(await call("POST", "/api/playback/speed", { speed: +$("motion-speed").value })));
  const tl = $("timeline");
  tl.addEventListener("pointerdown", () => { scrubbing = true; scrubGesture++; });
  tl.addEventListener("pointerup", () => { scrubbing = false; });
  tl.addEventListener("keydown", () => { scrubGesture++; });
  tl.addEventListener("input", () => {
    $("timeline-t").textContent = `${(+tl.value).toFixed(3)} / ${ms.status.duration.toFixed(3)} s`;
    seek(+tl.value);
  });
  tl.addEventListener("change", () => { scrubbing = false; });
}

// ---- following the server ----------------------------------------------------------------
// The playhead (a new plan, play, pause, seek, each frame, a dropped plan) is pushed by the
// server to every page, so a plan made or played in another tab shows here at once.
window.addEventListener("builder:playback", (e) => {
  if (e.detail.fresh) ms.status = { ...ms.status, version: -1 }; // (re)connected
  showStatus(e.detail.status);
});

let refreshTimer = null;
window.addEventListener("builder:state", (e) => {
  const msg = e.detail;
  if (msg.origin === "playback") return; // a frame: the playhead comes pushed

  if (msg.geometry && ms.plan) { // another robot, or other joints: the plan no longer fits
    const names = msg.geometry.joints.map((j) => j.name);
    const fits = names.length === ms.plan.joints.length && names.every((n, i) => n === ms.plan.joints[i]);
    $("play").disabled = $("timeline").disabled = !fits;
    if (!fits) $("motion-summary").textContent = "The robot's joints changed: plan the motion again.";
  }
  clearTimeout(refreshTimer); // keyframes and drives may have changed (edit, undo, open)
  const revision = msg.revision;
  refreshTimer = setTimeout(async () => {
    await Promise.all([refreshKeyframes(), refreshDrives()].map((p) => p.catch(() => {})));
    ms.refreshed = Math.max(ms.refreshed, revision); // the panel shows this revision (tests wait on it)
  }, 80);
});

wireMotor();
wireKeyframes();
wireMotion();
fillForm(null);
