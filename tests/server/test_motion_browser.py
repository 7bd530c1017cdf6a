"""The motion panel in a real browser (Playwright + Debian's Chromium, as test_browser.py):
size the SCARA's lift from a datasheet and see the trade-off table, give the Puma's
waist a drive, save two keyframes, plan a straight-line move between them, play it
(the page's sliders move, the limiting axis is shown), scrub the timeline, export CSV.

``--update-snapshots`` also rewrites docs/motion.png from this run.
"""

from __future__ import annotations

import csv
import io
import math
import re
from pathlib import Path

import numpy as np
import pytest
from playwright.sync_api import expect, sync_playwright

from app.formats import load_assembly
from app.server.playback import values_at
from app.server.routers.motion import player_of
from tests.helpers import assert_close
from tests.server.browser import CHROMIUM_ARGS, REPO, TIMEOUT, running_builder, wait_until

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def builder(tmp_path_factory):
    # parts are read from the repository's parts/ (never written)
    sources = [REPO / "robots" / f"{name}.json" for name in ("scara", "puma")]
    yield from running_builder(tmp_path_factory, sources, parts=REPO / "parts")


@pytest.fixture(scope="module")
def tab(builder):
    with sync_playwright() as p:
        chromium = p.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS)
        context = chromium.new_context(viewport={"width": 1500, "height": 1000},
                                       accept_downloads=True)
        page = context.new_page()
        page.set_default_timeout(TIMEOUT)
        errors: list[str] = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(builder.url, wait_until="domcontentloaded")
        page.wait_for_function("window.builder && window.builder.drawn.revision >= 0")
        yield page
        context.close()
        chromium.close()
        assert not errors, errors


def open_robot(tab, builder, name: str) -> None:
    """Open robots/NAME from the page and wait for the state, not for time: the session
    has a newer revision holding the file, the page has drawn it and the motion panel
    has refreshed its drives and keyframes from it (the robot may already be open:
    opening it again is still a new revision)."""
    before = builder.session.current().revision
    tab.select_option("[data-testid=robot-select]", f"library/{name}")
    tab.click("[data-testid=open]")
    wait_until(lambda: builder.session.current().revision > before
               and builder.session.file == f"library/{name}", f"{name} opened")
    revision = builder.session.current().revision
    tab.wait_for_function("r => window.builder.drawn.revision >= r && window.motion.refreshed >= r",
                          arg=revision)
    expect(tab.get_by_test_id("file")).to_contain_text(f"{name}.json")


def inked(tab, testid: str) -> int:
    """How many pixels of a canvas are drawn (not transparent)."""
    return tab.evaluate(
        """id => { const c = document.querySelector(`[data-testid=${id}]`);
        const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        let n = 0; for (let i = 3; i < d.length; i += 4) if (d[i] > 0) n++; return n; }""",
        testid,
    )


def slider_degrees(tab, joint: str) -> float:
    return float(tab.get_by_test_id(f"slider-{joint}").input_value())


def test_size_lift_then_move_the_puma(tab, builder, request):
    # --- SCARA: the lift's motor, then a datasheet of another ratio ---------------------
    open_robot(tab, builder, "scara")
    tab.select_option("[data-testid=motor-source]", "lift")
    rows = tab.locator("[data-testid=motor-table] tbody tr")
    expect(rows).to_have_count(9)
    expect(tab.locator("[data-testid=motor-table] tbody tr.current")).to_have_count(1)
    assert inked(tab, "motor-torque-plot") > 500 and inked(tab, "motor-power-plot") > 500
    expect(tab.get_by_test_id("motor-figures")).to_contain_text("max power 78.54 W")
    # The datasheet: 24 V, 0.5 N m stall, 6000 rpm, 2 ohm; a 2 mm lead lifts 2 kg.
    tab.fill("[data-testid=motor-lead]", "0.002")
    tab.click("[data-testid=motor-analyse]")
    analysis = lambda: tab.evaluate("window.motion.analysis")  # noqa: E731
    wait_until(lambda: analysis()["drive"].get("lead") == 0.002, "the datasheet analysed")
    a = analysis()
    r = 0.002 / (2 * math.pi)  # screw: lead / (2 pi ratio)
    assert_close(a["pulley"], r, rtol=1e-12)
    # top speed r w0 (1 - tau_L / tau_s), tau_L = F r / eta
    tau = 19.62 * r / 0.5
    assert_close(a["figures"]["top_speed"], r * 6000 * 2 * math.pi / 60 * (1 - tau / 0.5),
                 rtol=1e-9)
    expect(rows).to_have_count(9)
    assert builder.session.assembly.limb("lift").drive.lead == 0.01  # analysis changes nothing

    # --- Puma: give the waist a drive ----------------------------------------------------
    open_robot(tab, builder, "puma")
    tab.select_option("[data-testid=motor-source]", "waist")
    expect(tab.get_by_test_id("motor-voltage")).to_have_value("24")
    tab.click("[data-testid=motor-remove]")
    wait_until(lambda: builder.session.assembly.limb("waist").drive is None, "drive removed")
    tab.select_option("[data-testid=motor-source]", "waist")
    for field, value in (("voltage", "24"), ("stall_torque", "0.5"), ("no_load_rpm", "6000"),
                         ("resistance", "2"), ("rotor_inertia", "1e-5"), ("ratio", "120"),
                         ("load", "2")):
        tab.fill(f"[data-testid=motor-{field}]", value)
    tab.click("[data-testid=motor-apply]")
    wait_until(lambda: builder.session.assembly.limb("waist").drive is not None, "drive set")
    assert builder.session.assembly.limb("waist").drive.ratio == 120

    # --- two keyframes, a straight line between them ---------------------------------------
    for source, name in (("home", "start"), ("work", "end")):
        tab.click(f"[data-testid=keyframe-go-{source}]")
        target = builder.session.assembly.keyframe(source)
        wait_until(lambda t=target: np.allclose(builder.session.assembly.joint_values(), t),
                   f"posed at {source}")
        tab.fill("[data-testid=keyframe-name]", name)
        tab.click("[data-testid=keyframe-save]")
        expect(tab.get_by_test_id(f"keyframe-{name}")).to_be_visible()
    kf = builder.session.assembly.keyframes
    assert_close(list(kf["end"].values()), list(kf["work"].values()))
    tab.select_option("[data-testid=motion-from]", "start")
    tab.select_option("[data-testid=motion-to]", "end")
    tab.check("[data-testid=motion-linear]")
    tab.click("[data-testid=motion-plan]")
    expect(tab.get_by_test_id("motion-summary")).to_contain_text("start → end (linear)")
    plan = player_of(builder.app).plan
    assert plan.tool is not None
    assert inked(tab, "plot-position") > 500 and inked(tab, "plot-speed") > 500

    # --- play: the page's sliders move and the limiting axis is shown -----------------------
    tab.select_option("[data-testid=motion-speed]", "0.1")
    wait_until(lambda: player_of(builder.app).status()["speed"] == 0.1, "slow playback")
    # What the page showed while playing is recorded in the page itself (every slider
    # value its state messages set, every limiting line it wrote), and checked after the
    # end: state, not a race between polling here and the frames there.
    tab.evaluate("""() => {
        window.__waist = []; window.__limiting = [];
        window.addEventListener('builder:state', () => window.__waist.push(
            +document.querySelector('[data-testid=slider-waist]').value));
        new MutationObserver(() => window.__limiting.push(
            document.querySelector('[data-testid=limiting-now]').textContent))
          .observe(document.querySelector('[data-testid=limiting-now]'),
                   {childList: true, characterData: true, subtree: true}); }""")
    tab.click("[data-testid=play]")
    # the end comes after the plan's duration at 0.1x, counted from now (plus slack)
    wait_until(lambda: player_of(builder.app).status()["playing"]
               or player_of(builder.app).status()["t"] > 0, "the playback started")
    wait_until(lambda: not player_of(builder.app).status()["playing"], "the end",
               timeout=plan.duration / 0.1 + 20)
    expect(tab.get_by_test_id("play")).to_have_text("Play")
    assert_close(builder.session.assembly.joint_values(), plan.positions[-1], atol=1e-9)
    wait_until(lambda: abs(slider_degrees(tab, "waist") - math.degrees(plan.positions[-1][0]))
               < 0.1, "the waist slider at the end of the motion")
    shown = tab.evaluate("window.__waist")
    assert len({round(v, 1) for v in shown}) >= 4, shown  # the slider moved along the way
    movers = "|".join(j for j in plan.limiting_names() if j)
    said = tab.evaluate("window.__limiting")
    pattern = re.compile(rf"limiting: ({movers}) \((speed|acceleration)\)")
    assert any(pattern.fullmatch(text) for text in said), said

    # --- scrub: the robot lands on the plan at t ---------------------------------------------
    t = round(plan.duration * 0.4, 3)
    tab.evaluate("""t => { const s = document.querySelector('[data-testid=timeline]');
        s.value = t; s.dispatchEvent(new Event('input')); }""", t)
    wait_until(lambda: abs(player_of(builder.app).status()["t"] - t) < 1e-9, "seeked")
    assert_close(builder.session.assembly.joint_values(), values_at(plan, t), atol=1e-12)
    expect(tab.get_by_test_id("timeline-t")).to_contain_text(f"{t:.3f} /")
    if request.config.getoption("--update-snapshots"):
        tab.select_option("[data-testid=motor-source]", "upper_arm")  # a drive and the plan
        expect(tab.locator("[data-testid=motor-table] tbody tr")).to_have_count(10)  # + its own
        expect(tab.locator("[data-testid=motor-table] tbody tr.current")).to_have_count(1)
        tab.set_viewport_size({"width": 1500, "height": 2300})
        tab.locator("#motion-panel").screenshot(path=str(REPO / "docs" / "motion.png"))
        tab.set_viewport_size({"width": 1500, "height": 1000})

    # --- export CSV --------------------------------------------------------------------------
    with tab.expect_download() as info:
        tab.click("[data-testid=export-csv]")
    text = Path(info.value.path()).read_text()
    header = next(csv.reader(io.StringIO(text)))
    joints = builder.session.assembly.joint_names
    assert header == (["time [s]"] + [f"{j}_position [rad]" for j in joints]  # all revolute
                      + [f"{j}_velocity [rad/s]" for j in joints] + ["limiting", "limit"])
    assert len(text.splitlines()) == len(plan.times) + 1


def test_a_playback_frame_moves_the_playhead_and_draws_nothing_else(tab, builder):
    """The position and speed plots are drawn once a plan; each new playhead (40 a
    second while playing) copies them back and draws its line: no text, no curve drawn
    anew (the page re-plotted both on every frame, the most of a playback's time), and
    the plots outside the playhead stay as they were."""
    # the Puma as in its file (the test before edited it), opened by the server
    builder.session.commit(lambda _: load_assembly(builder.robots / "puma.json"),
                           file="library/puma", history=False)
    tab.wait_for_function("r => window.builder.drawn.revision >= r",
                          arg=builder.session.current().revision)
    answer = tab.evaluate("""async () => (await fetch('/api/motion/plan', {method: 'POST',
        headers: {'Content-Type': 'application/json'},
        body: JSON.stringify({keyframes: ['home', 'work']})})).json()""")
    duration = answer["duration"]
    tab.wait_for_function("d => window.motion.status.duration === d && "
                          "document.querySelector('[data-testid=plot-position]').kept",
                          arg=duration)
    # every text and curve drawn on the two plots from now on is counted
    tab.evaluate("""() => {
        window.__drawn = 0;
        const plots = new Set(['plot-position', 'plot-speed']
          .map((id) => document.querySelector(`[data-testid=${id}]`)));
        for (const name of ['fillText', 'strokeText', 'arc', 'fillRect']) {
          const own = CanvasRenderingContext2D.prototype[name];
          CanvasRenderingContext2D.prototype[name] = function (...a) {
            if (plots.has(this.canvas)) window.__drawn++;
            return own.apply(this, a); };
        } }""")
    before = tab.evaluate("""() => Array.from(document.querySelector('[data-testid=plot-position]')
        .getContext('2d').getImageData(0, 0, 40, 40).data)""")
    for k in range(1, 6):
        t = duration * k / 6
        tab.evaluate("t => fetch('/api/playback/seek', {method: 'POST', headers: "
                     "{'Content-Type': 'application/json'}, body: JSON.stringify({t})})", t)
        tab.wait_for_function("t => Math.abs(window.motion.status.t - t) < 1e-9", arg=t)
    assert tab.evaluate("window.__drawn") == 0
    after = tab.evaluate("""() => Array.from(document.querySelector('[data-testid=plot-position]')
        .getContext('2d').getImageData(0, 0, 40, 40).data)""")
    assert after == before  # the corner (the legend, away from the playhead): untouched
    assert inked(tab, "plot-position") > 500 and inked(tab, "plot-speed") > 500
    # another size of the plots (a narrower window) plots them anew; the same size never
    # (the size watcher's first call had re-plotted them once, at a random moment)
    width = tab.evaluate("document.querySelector('[data-testid=plot-position]').clientWidth")
    tab.set_viewport_size({"width": 1100, "height": 1000})
    tab.wait_for_function("w => document.querySelector('[data-testid=plot-position]')"
                          ".clientWidth !== w", arg=width)
    tab.wait_for_function("() => window.__drawn > 0")
