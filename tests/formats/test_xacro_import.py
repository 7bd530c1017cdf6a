"""xacro import: a hand-written package (tests/data/xacro/demo_description: macros with
a block parameter, properties, math, conditionals, an include and a YAML file found
with $(find), args, a package:// mesh) expanded by us equals the xacro package's own
expansion (``xacro.process`` with $(find) answered from a table), frame for frame at
random joint values; the upload's closed expander refuses the ways out of xacro's
sandbox; bad args and missing packages are refused with a sentence, nothing written.
"""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np
import pytest
import xacro
from xacro import substitution_args

from app.cli.main import main as cli
from app.engine.errors import ModelError
from app.engine.pose import limb_transforms
from app.formats.bundle import import_bundle
from app.formats.urdf import link_frames, parse_urdf
from app.formats.xacro_import import (
    expand_xacro,
    find_package,
    parse_args,
    read_xacro,
    xacro_form_args,
)
from tests.helpers import assert_close

DATA = Path(__file__).parents[1] / "data" / "xacro"
PACKAGE = DATA / "demo_description"
DEMO = PACKAGE / "urdf" / "demo.urdf.xacro"
ARGS = [{}, {"use_gripper": "false", "prefix": "r_", "arm_length": "0.6", "tilt_deg": "-40"},
        {"arm_length": "1.25", "tilt_deg": "90"}]


def reference_urdf(path: Path, args: dict, monkeypatch) -> str:
    """The xacro package's own expansion, $(find PKG) answered from {PKG: folder}."""
    monkeypatch.setattr(substitution_args, "_eval_find", {"demo_description": str(PACKAGE)}
                        .__getitem__)
    return xacro.process(str(path), mappings=dict(args))


@pytest.mark.parametrize("args", ARGS)
@pytest.mark.parametrize("upload", [False, True], ids=["local", "upload"])
def test_frames_equal_the_xacro_packages_expansion(args, upload, monkeypatch):
    imported = read_xacro(DEMO, args=args, root=DATA if upload else None)
    reference = parse_urdf(reference_urdf(DEMO, args, monkeypatch))
    a = imported.assembly
    assert sorted(lb.name for lb in a.limbs) == sorted(lk.name for lk in reference.links)
    rng = np.random.default_rng(5)
    by_joint = {lb.joint_name: lb.name for lb in a.limbs if lb.joint_name}
    for _ in range(20):
        values = {}
        for j in reference.joints:
            if j.type == "fixed" or j.mimic is not None:
                continue
            lo, hi = j.limits if j.limits else (-np.pi, np.pi)
            values[j.name] = rng.uniform(lo, hi)
        expected = link_frames(reference, values)
        q = [values.get(a.limb(n).joint_name or n, 0.0) for n in a.joint_names]
        T = limb_transforms(a, q)
        for name, frame in expected.items():
            assert_close(T[a.index[name]], frame, what=name)
    assert imported.warnings == []
    if "use_gripper" not in args:  # the gripper's macro, its conditional mimic
        p = args.get("prefix", "")
        assert a.limb(f"{p}right_finger").mimic.limb == f"{p}left_finger"
        assert by_joint[f"{p}right_finger_joint"] == f"{p}right_finger"
    # the YAML's limits, the package:// mesh found, the properties' math
    upper = a.limb(f"{args.get('prefix', '')}upper")
    assert upper.limits == (-1.5, 2.0)
    base = a.shapes[f"{args.get('prefix', '')}base"]
    assert [m.kind for m in base.mesh] == ["file"] and base.mesh[0].scale == (2, 2, 1)


def test_find_is_resolved_as_package_urls_are(tmp_path):
    assert find_package("demo_description", PACKAGE / "urdf") == PACKAGE
    assert find_package("demo_description", DATA) == PACKAGE  # a folder holding it
    with pytest.raises(ModelError, match=r"package 'nowhere' \(\$\(find nowhere\)\) was not "
                                         "found beside"):
        find_package("nowhere", PACKAGE / "urdf")
    lone = tmp_path / "lone.urdf.xacro"
    lone.write_text('<robot name="r" xmlns:xacro="http://www.ros.org/wiki/xacro">'
                    '<xacro:include filename="$(find missing_pkg)/m.xacro"/>'
                    '<link name="a"/></robot>')
    with pytest.raises(ModelError, match="package 'missing_pkg'"):
        read_xacro(lone)
    # inside an upload: only the upload's folders count
    with pytest.raises(ModelError, match="was not found in the files imported with it"):
        find_package("demo_description", PACKAGE / "urdf", root=PACKAGE / "urdf")


def _xacro(tmp_path: Path, body: str, name: str = "r.urdf.xacro") -> Path:
    path = tmp_path / name
    path.write_text('<robot name="r" xmlns:xacro="http://www.ros.org/wiki/xacro">'
                    f'{body}<link name="a"/></robot>')
    return path


CLOSED = [
    ('<link name="$(env HOME)"/>', r"\$\(env ...\) is not allowed in an uploaded xacro"),
    ('<link name="$(optenv HOME x)"/>', r"\$\(optenv ...\) is not allowed"),
    ('<link name="$(eval 1 + 1)"/>', r"\$\(eval ...\) is not allowed"),
    ('<link name="${python.vars(python)}"/>', "uses 'vars'"),
    ('<link name="${python[\'type\'](1)}"/>', "uses 'type'"),
    ('<link name="${\'x\'.format(python)}"/>', "uses 'format'"),
    ('<link name="${python[\'ty\' + \'pe\'](1)}"/>', "cannot expand it: 'type' when"),
    ('<link name="${python[\'va\' + \'rs\'](python)}"/>', "cannot expand it: 'vars' when"),
    ('<link name="${10**10**9}"/>', "raises to a power that is not a number up to 100"),
    ('<link name="${[x for x in range(3)]}"/>', "uses ListComp"),
    ('<link name="${(lambda: 1)()}"/>', "uses Lambda"),
    ('<link name="${(x for x in [1]).gi_frame}"/>', "uses GeneratorExp"),
    ('<xacro:include filename="/etc/hostname"/>', "is outside the files imported with it"),
    ('<link name="${xacro.load_yaml(\'/etc/hostname\')}"/>',
     "is outside the files imported with it"),
]


@pytest.mark.parametrize(("body", "words"), CLOSED)
def test_an_uploaded_xacro_cannot_leave_its_sandbox(tmp_path, body, words):
    path = _xacro(tmp_path, body)
    with pytest.raises(ModelError, match=words):
        expand_xacro(path, root=tmp_path)


def test_the_expander_is_restored_after_an_upload(tmp_path, monkeypatch):
    path = _xacro(tmp_path, '<link name="b_$(env ROBOT_BUILDER_TEST)"/>')
    with pytest.raises(ModelError):
        expand_xacro(path, root=tmp_path)
    monkeypatch.setenv("ROBOT_BUILDER_TEST", "x")
    text, _ = expand_xacro(path)  # a local file (the CLI) may read the environment
    assert 'name="b_x"' in text
    assert "open" not in vars(xacro) and xacro.safe_eval.__module__ == "xacro"
    assert "type" in xacro._global_symbols["python"]


def test_args_are_checked(tmp_path):
    assert parse_args(["a=1", "b=x=y", "c="]) == {"a": "1", "b": "x=y", "c": ""}
    for bad, words in [(["a"], "must be written NAME=VALUE"), (["1a=2"], "is not a name"),
                       (["a=1", "a=2"], "is given twice")]:
        with pytest.raises(ModelError, match=words):
            parse_args(bad)
    assert xacro_form_args('{"len": 0.5, "g": "true"}') == {"len": "0.5", "g": "true"}
    assert xacro_form_args("") == {} and xacro_form_args(None) == {}
    for bad in ("[1]", "{", '{"a": [1]}', '{"a b": 1}', '{"a": true}'):
        with pytest.raises(ModelError):
            xacro_form_args(bad)
    with pytest.raises(ModelError, match="'nope' is not one the file declares"):
        read_xacro(DEMO, args={"nope": "1"})
    needs = _xacro(tmp_path, '<xacro:arg name="n"/><link name="$(arg n)"/>')
    with pytest.raises(ModelError, match="xacro cannot expand it"):
        read_xacro(needs)


def test_xacro_errors_are_one_sentence(tmp_path):
    for body, words in [('<link name="${undefined_thing}"/>', "xacro cannot expand it"),
                        ('<xacro:call macro="nope"/>', "xacro cannot expand it"),
                        ("<link", "is not XML")]:
        path = tmp_path / "e.urdf.xacro"
        path.write_text(f'<robot name="r" xmlns:xacro="http://www.ros.org/wiki/xacro">{body}'
                        "</robot>")
        with pytest.raises(ModelError, match=words) as e:
            read_xacro(path)
        assert "\n" not in str(e.value)


def test_the_cli_imports_with_args_and_refuses_bad_ones(tmp_path, capsys):
    out = tmp_path / "demo.json"
    assert cli(["import", str(DEMO), "--out", str(out), "--arg", "prefix=r_",
                "--arg", "use_gripper=false"]) == 0
    assert "'demo', 4 limbs" in capsys.readouterr().out
    for extra, words in [(["--arg", "nope=1"], "'nope' is not one the file declares"),
                         (["--arg", "x"], "must be written NAME=VALUE")]:
        bad = tmp_path / "bad.json"
        assert cli(["import", str(DEMO), "--out", str(bad), *extra]) == 1
        err = capsys.readouterr().err
        assert words in err and "Traceback" not in err and not bad.exists()
    urdf = tmp_path / "r.urdf"
    urdf.write_text('<robot name="r"><link name="a"/></robot>')
    assert cli(["import", str(urdf), "--out", str(tmp_path / "r.json"), "--arg", "a=1"]) == 1
    assert "--arg is for a .xacro file" in capsys.readouterr().err


def _package_zip() -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for p in PACKAGE.rglob("*"):
            if p.is_file():
                z.write(p, p.relative_to(DATA).as_posix())
    return buf.getvalue()


def test_an_uploaded_package_is_found_and_imported_with_args(tmp_path, monkeypatch):
    imported, folder = import_bundle([("demo.zip", _package_zip())], tmp_path / "imports",
                                     args={"prefix": "u_"})
    assert folder.is_dir() and imported.warnings == []
    names = {lb.name for lb in imported.assembly.limbs}
    assert {"u_base", "u_upper", "u_fore", "u_left_finger"} <= names
    local = read_xacro(DEMO, args={"prefix": "u_"}).assembly
    assert_close(limb_transforms(imported.assembly), limb_transforms(local))
    with pytest.raises(ModelError, match="'nope' is not one the file declares"):
        import_bundle([("demo.zip", _package_zip())], tmp_path / "again", args={"nope": "1"})
    assert list((tmp_path / "again").iterdir()) == []
