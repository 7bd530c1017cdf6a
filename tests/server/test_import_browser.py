"""Import with files in a real browser (Playwright + Debian's Chromium): the page's Import
takes a zipped URDF package, or a .urdf and its mesh files chosen together; the robot
opens in every view with its meshes, the warnings of a mesh not found are shown, a bad
file is one sentence and changes nothing, two URDFs ask which; and the round trip a
user makes: Export URDF (a zip with the meshes) that yourdfpy loads with our frames,
Export JSON (a zip) imported back."""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np
import pytest
import trimesh
import yourdfpy
from playwright.sync_api import expect

from app.engine.pose import limb_transforms
from app.formats.meshes import robot_solid
from tests.formats.packages import URDF, VALUES, mesh_files, package_files, package_zip, zipped
from tests.formats.references import yourdfpy_frames
from tests.helpers import assert_close
from tests.server.browser import (
    answer_unsaved,
    running_builder,
    upload,
    wait_until,
)

pytestmark = pytest.mark.browser
ARM = Path(__file__).parents[1] / "data" / "arm.json"


@pytest.fixture(scope="module")
def builder(tmp_path_factory):
    yield from running_builder(tmp_path_factory, [ARM])




def drawn(page, builder) -> None:
    """Every view of the page shows the session's revision."""
    page.wait_for_function("r => window.builder.drawn.revision >= r",
                           arg=builder.session.current().revision)


def test_a_zipped_package_opens_with_its_meshes_and_undo_brings_back_the_arm(page, builder):
    page.set_input_files("#import-file", [upload("pkg.zip", package_zip())])
    answer_unsaved(page)
    wait_until(lambda: builder.session.assembly.name == "packaged", "the imported robot")
    expect(page.locator("#robot-name")).to_have_value("packaged")
    expect(page.get_by_test_id("limb-sensor")).to_be_visible()
    expect(page.get_by_test_id("slider-slider")).to_be_visible()  # the prismatic joint
    assert page.get_by_test_id("slider-right").count() == 0  # the mimic has no slider
    expect(page.get_by_test_id("status")).to_contain_text("imported packaged")
    expect(page.get_by_test_id("status")).to_contain_text("imports/pkg")
    expect(page.get_by_test_id("import-warnings")).to_be_hidden()
    drawn(page, builder)
    # the projection pane draws the meshes' outlines (the cube's 12 edges at least)
    assert page.evaluate("window.builder.state().outlines.length") >= 12 * 2 * 3
    assert (builder.workspace / "imports" / "pkg" / "pkg" / "meshes" / "arm.obj").is_file()
    # the 3D view draws the part meshes too: one batch per mesh body (cube, tube, box, ball)
    handles = builder.viewer.server.scene._handle_from_node_name
    wait_until(lambda: builder.viewer.draw != "lines"
               and sum(n.startswith("/solids/mesh") and h.visible for n, h in handles.items()) >= 4,
               "viser to draw the imported meshes")
    page.click("#undo")
    wait_until(lambda: builder.session.assembly.name == "two-link arm", "the undo")
    expect(page.locator("#robot-name")).to_have_value("two-link arm")


def test_several_files_chosen_at_once_and_a_missing_mesh_is_shown(page, builder):
    meshes = mesh_files()
    page.set_input_files("#import-file", [upload("packaged.urdf", URDF.encode()),
                                          upload("base.stl", meshes["base.stl"])])
    answer_unsaved(page)
    wait_until(lambda: builder.session.assembly.name == "packaged", "the imported robot")
    box = page.get_by_test_id("import-warnings")
    expect(box).to_be_visible()
    expect(box).to_contain_text("mesh '../meshes/arm.obj' was not found")
    expect(page.get_by_test_id("status")).to_contain_text("1 warning")
    assert len(builder.session.assembly.shapes["base"].mesh) == 1  # the STL it was given
    page.get_by_test_id("import-warnings-close").click()
    expect(box).to_be_hidden()
    # both files this time: no warning
    page.set_input_files("#import-file", [upload("packaged.urdf", URDF.encode()),
                                          upload("base.stl", meshes["base.stl"]),
                                          upload("arm.obj", meshes["arm.obj"])])
    answer_unsaved(page)
    expect(page.get_by_test_id("status")).to_contain_text("imports/packaged-2")
    expect(box).to_be_hidden()
    assert len(builder.session.assembly.shapes["arm"].mesh) == 1


def test_a_bad_file_is_one_sentence_and_changes_nothing(page, builder):
    before = builder.session.current().revision
    page.set_input_files("#import-file", [upload("broken.urdf", b"<robot name='x'><link")])
    answer_unsaved(page)
    expect(page.get_by_test_id("status")).to_contain_text("broken.urdf: is not XML")
    page.set_input_files("#import-file", [upload("x.zip", b"not a zip")])
    answer_unsaved(page)
    expect(page.get_by_test_id("status")).to_contain_text("'x.zip' is not a zip file")
    slip = zipped({"robot.urdf": URDF.encode(), "../evil.stl": b"x"})
    page.set_input_files("#import-file", [upload("slip.zip", slip)])
    answer_unsaved(page)
    expect(page.get_by_test_id("status")).to_contain_text("leads out of its folder")
    assert builder.session.current().revision == before
    assert builder.session.assembly.name == "two-link arm"
    expect(page.locator("#robot-name")).to_have_value("two-link arm")


def test_two_urdfs_ask_which_in_a_dialog(page, builder):
    files = package_files() | {"pkg/urdf/other.urdf": URDF.replace("packaged", "other").encode()}
    before = builder.session.current().revision
    dialog = page.get_by_test_id("choose-robot")
    page.set_input_files("#import-file", [upload("two.zip", zipped(files))])
    answer_unsaved(page)
    expect(dialog).to_be_visible()
    expect(page.get_by_test_id("choose-robot-text")).to_contain_text("holds 2 URDF files")
    expect(page.get_by_test_id("choose-robot-option")).to_have_text(
        ["pkg/urdf/other.urdf", "pkg/urdf/packaged.urdf"])
    page.get_by_test_id("choose-robot-cancel").click()  # nothing imported
    expect(dialog).to_be_hidden()
    expect(page.get_by_test_id("status")).to_contain_text("nothing imported")
    assert builder.session.current().revision == before
    page.set_input_files("#import-file", [])
    answer_unsaved(page)
    page.set_input_files("#import-file", [upload("two.zip", zipped(files))])
    answer_unsaved(page)
    page.get_by_test_id("choose-robot-option").filter(has_text="other.urdf").click()
    expect(dialog).to_be_hidden()
    expect(page.locator("#robot-name")).to_have_value("other")
    assert builder.session.assembly.name == "other"


def test_round_trips_urdf_zip_for_yourdfpy_and_json_zip_back(page, builder, tmp_path,
                                                           monkeypatch):
    page.set_input_files("#import-file", [upload("pkg.zip", package_zip())])
    answer_unsaved(page)
    wait_until(lambda: builder.session.assembly.name == "packaged", "the imported robot")
    builder.session.commit(lambda a: a.with_values(VALUES), origin="test")
    drawn(page, builder)
    a = builder.session.assembly
    page.select_option("#export-format", "urdf")
    with page.expect_download() as download:
        page.click("#export")
    assert download.value.suggested_filename == "packaged-urdf.zip"
    out = tmp_path / "urdf"
    with zipfile.ZipFile(io.BytesIO(Path(download.value.path()).read_bytes())) as z:
        assert sorted(z.namelist()) == ["packaged.urdf", "packaged_meshes/arm_0.stl",
                                        "packaged_meshes/base_0.stl"]
        z.extractall(out)
    monkeypatch.chdir(tmp_path)
    robot = yourdfpy.URDF.load(str(out / "packaged.urdf"))
    assert sorted(len(g.faces) for g in robot.scene.geometry.values()
                  if type(g) is trimesh.Trimesh) == [12, 48]
    links = [lb.name for lb in a.limbs]
    assert np.abs(yourdfpy_frames(out / "packaged.urdf", VALUES, links)
                  - limb_transforms(a)).max() < 1e-9
    # JSON: a zip with the meshes, imported back: the same robot and the same solid
    page.select_option("#export-format", "json")
    with page.expect_download() as download:
        page.click("#export")
    assert download.value.suggested_filename == "packaged-json.zip"
    page.click("#new")
    answer_unsaved(page)
    wait_until(lambda: builder.session.assembly.name != "packaged", "the new robot")
    page.set_input_files("#import-file", [upload("packaged-json.zip",
                                                 Path(download.value.path()).read_bytes())])
    answer_unsaved(page)
    wait_until(lambda: builder.session.assembly.name == "packaged", "the JSON zip imported")
    expect(page.get_by_test_id("import-warnings")).to_be_hidden()
    b = builder.session.assembly
    assert_close(limb_transforms(b), limb_transforms(a), atol=1e-12)
    assert len(robot_solid(b).faces) == len(robot_solid(a).faces)
