"""Solids in the page, in a real headless Chromium: the 3D view's Lines/Solids/Both
control drives viser's solids, Export downloads MJCF and STL files that MuJoCo and
trimesh open as the robot, and the part designer takes a mesh file and picks one of
its vertices as a point."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
import trimesh

from app.engine.pose import limb_transforms
from app.formats.meshes import robot_solid
from tests.server.browser import (
    TESTS,
    canvas_pixels,
    running_builder,
    wait_until,
)

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def builder(tmp_path_factory):
    yield from running_builder(tmp_path_factory, [TESTS / "data" / "arm.json"])


def test_the_draw_control_shows_solids_in_viser(page, builder):
    handles = builder.viewer.server.scene._handle_from_node_name
    assert page.locator("#draw-mode").input_value() == builder.viewer.draw == "lines"
    page.select_option("#draw-mode", "solids")
    wait_until(lambda: builder.viewer.draw == "solids", "the viewer to draw solids")
    wait_until(lambda: all(name in handles and handles[name].visible
                           for name in ("/solids/tubes", "/solids/spheres")),
               "viser to show the tubes and spheres")
    assert not handles[builder.viewer.node_name("shoulder") + "/lines"].visible
    assert builder.viewer._draw_menu.value == "solids"  # viser's own dropdown follows
    page.select_option("#draw-mode", "both")
    wait_until(lambda: builder.viewer.draw == "both", "the viewer to draw both")
    assert handles[builder.viewer.node_name("shoulder") + "/lines"].visible
    page.select_option("#draw-mode", "lines")
    wait_until(lambda: not handles["/solids/tubes"].visible, "the solids to hide")
    builder.viewer.set_draw("lines")


def test_export_downloads_mjcf_and_stl(page, builder, tmp_path: Path):
    a = builder.session.assembly
    page.select_option("#export-format", "xml")
    with page.expect_download() as info:
        page.click("#export")
    path = tmp_path / info.value.suggested_filename
    info.value.save_as(path)
    assert path.name == "arm.xml"  # named after the file it was opened from
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    for name in a.joint_names:
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        data.qpos[model.jnt_qposadr[j]] = a.limb(name).value
    mujoco.mj_kinematics(model, data)
    T = limb_transforms(a)
    for i, limb in enumerate(a.limbs):
        b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, limb.name)
        assert np.abs(data.xpos[b] - T[i, :3, 3]).max() < 1e-9
    page.select_option("#export-format", "stl")
    with page.expect_download() as info:
        page.click("#export")
    path = tmp_path / info.value.suggested_filename
    info.value.save_as(path)
    assert path.name == "arm.stl"
    back = trimesh.load(path, force="mesh")
    assert np.abs(back.bounds - robot_solid(a).bounds).max() < 1e-5


def test_the_part_designer_takes_a_mesh_and_picks_a_vertex(page, builder, tmp_path: Path):
    stl = tmp_path / "plate.stl"
    box = trimesh.creation.box(extents=[0.4, 0.2, 0.1])
    stl.write_bytes(box.export(file_type="stl"))
    page.click("#tab-part")
    before = canvas_pixels(page, "part-preview")
    page.set_input_files("#part-mesh-file", str(stl))
    page.wait_for_function("document.getElementById('part-mesh-name').textContent.includes('12')")
    assert page.locator("#part-mesh-name").text_content() == "meshes/plate.stl (12 triangles)"
    assert (builder.workspace / "parts" / "meshes" / "plate.stl").read_bytes() == stl.read_bytes()
    assert canvas_pixels(page, "part-preview") != before  # the outline is drawn
    page.check("#part-pick-vertex")
    n = page.locator("#part-points tbody tr").count()
    xy = page.evaluate("Array.from(window.builder.partDrawn.vertices)")
    box_px = page.locator("#part-preview").bounding_box()
    size = page.evaluate("[document.getElementById('part-preview').width,"
                         " document.getElementById('part-preview').height]")
    k = 3
    page.mouse.click(box_px["x"] + xy[2 * k] * box_px["width"] / size[0],
                     box_px["y"] + xy[2 * k + 1] * box_px["height"] / size[1])
    page.wait_for_function(f"document.querySelectorAll('#part-points tbody tr').length > {n}")
    added = [float(page.locator(f"[data-testid=pt-{n}-{c}]").input_value()) for c in "xyz"]
    assert np.allclose(np.abs(added), [0.2, 0.1, 0.05])  # a corner of the plate
    # Use in robot: the shape carries the mesh, and the robot's solid has the plate
    page.fill("#part-name", "plate")
    page.click("#part-use")
    wait_until(lambda: "plate" in builder.session.assembly.shapes, "the shape to arrive")
    shape = builder.session.assembly.shapes["plate"]
    assert shape.mesh and shape.mesh[0].file == "meshes/plate.stl"
