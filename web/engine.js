// The kinematics engine's warm-up, in the status bar: "kinematics warming up" while numba
// compiles the IK kernels after the server started (IK runs on the numpy engine until
// then), "kinematics ready" for a few seconds once the compiled engine is in use.
// Asks GET /api/engine once a second until it is ready (or failed). See docs/builder.md.

import { call } from "./app.js";

const POLL_MS = 1000;
const READY_SHOWN_MS = 6000;

function badge() {
  let b = document.getElementById("engine-status");
  if (!b) {
    b = Object.assign(document.createElement("span"), { id: "engine-status", hidden: true });
    b.dataset.testid = "engine-status";
    b.setAttribute("role", "status");
    document.getElementById("statusbar")?.prepend(b);
  }
  return b;
}

function show(engine) {
  const b = badge();
  b.dataset.state = engine.state;
  b.title = engine.message;
  b.textContent = engine.state === "warming" ? "kinematics warming up…"
    : engine.state === "ready" ? "kinematics ready"
    : engine.state === "failed" ? "kinematics on numpy (compiling failed)" : "";
  b.hidden = engine.state === "cold";
}

async function poll(seen) {
  let engine;
  try {
    engine = await call("GET", "/api/engine");
  } catch {
    setTimeout(() => poll(seen), POLL_MS);  // the server is restarting: ask again
    return;
  }
  show(engine);
  if (engine.state === "warming" || engine.state === "cold") {
    setTimeout(() => poll(true), POLL_MS);
  } else if (engine.state === "ready") {
    // said only to a page that saw it warming; hidden after a while
    if (seen) setTimeout(() => { badge().hidden = true; }, READY_SHOWN_MS);
    else badge().hidden = true;
  }
}

poll(false);
