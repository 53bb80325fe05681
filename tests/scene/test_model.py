"""Scene files: every kind of bad input names the file, the field, what was
found and what was expected; the suite's files are valid."""

import subprocess
import sys

import numpy as np
import pytest

from compare.scene import SceneError, load_scene, parse_scene, transform_matrix

from tests.conftest import ROOT, SCENES


def _problems(data, path=SCENES / "lambert_plane.toml"):
    with pytest.raises(SceneError) as info:
        parse_scene(data, path=path)
    return info.value.problems, str(info.value)


def test01_valid_scene_loads():
    scene = load_scene(SCENES / "lambert_plane.toml")
    assert scene.name == "lambert_plane" and scene.description
    mat = scene.materials["grey"]
    assert mat.kd == (0.7, 0.6, 0.5) and mat.ka == mat.kd and mat.ks == (0.0, 0.0, 0.0)
    assert scene.camera.width == 96 and scene.render.spp >= 1
    assert len(scene.source_hash) == 64


@pytest.mark.parametrize("mutate, field, expected", [
    (lambda d: d["shapes"][0].update(radiuss=1), "shapes[0].radiuss", "unknown key 'radiuss'"),
    (lambda d: d.update(camra={}), "camra", "unknown key 'camra'"),
    (lambda d: d["camera"].update(width="96"), "camera.width", "expected integer"),
    (lambda d: d["camera"].update(fov=[45]), "camera.fov", "expected number"),
    (lambda d: d["materials"]["grey"].update(kd=1.5), "materials.grey.kd", "<= 1.0"),
    (lambda d: d["materials"]["grey"].update(ks=[0.1, -0.2, 0.0]), "materials.grey.ks", ">= 0.0"),
    (lambda d: d["materials"]["grey"].update(kd=[0.1, 0.2]), "materials.grey.kd", "a list of 3"),
    (lambda d: d["shapes"].append({"type": "sphere", "radius": -1.0, "material": "grey"}),
     "shapes[1].radius", "expected number > 0"),
    (lambda d: d["lights"][0].update(intensity=-5.0), "lights[0].intensity", ">= 0.0"),
    (lambda d: d["lights"].append({"type": "area", "radiance": 1.0,
                                   "shape": {"type": "disk", "radius": 0.0}}),
     "lights[1].shape.radius", "expected number > 0"),
    (lambda d: d["shapes"].append({"type": "cone", "material": "grey"}), "shapes[1].type", "one of"),
    (lambda d: d["shapes"].append({"type": "sphere", "material": "gold"}),
     "shapes[1].material", "expected one of the materials: grey"),
    (lambda d: d["camera"].update(target=d["camera"]["origin"]), "camera.target", "equal to camera.origin"),
    (lambda d: d["camera"].update(up=[0.0, -1.0, -1.0]), "camera.up", "parallel to the view direction"),
    (lambda d: d["shapes"].append({"type": "mesh", "file": "missing.obj", "material": "grey"}),
     "shapes[1].file", "not found"),
    (lambda d: d["shapes"].append({"type": "mesh", "file": "../pyproject.toml", "material": "grey"}),
     "shapes[1].file", "inside the scene's folder"),
    (lambda d: d["shapes"].append({"type": "mesh", "file": "/etc/passwd", "material": "grey"}),
     "shapes[1].file", "inside the scene's folder"),
    (lambda d: d["shapes"][0].update(transform=[{"rotate": {"axis": [1, 0, 0]}}]),
     "shapes[0].transform[0].rotate", "missing required field 'angle'"),
    (lambda d: d["shapes"][0].update(transform=[{"scale": 1.0, "translate": [0, 0, 0]}]),
     "shapes[0].transform[0]", "exactly one of translate, rotate, scale"),
    (lambda d: d["shapes"].append({"type": "sphere", "material": "grey",
                                   "transform": [{"scale": [1, 2, 1]}]}),
     "shapes[1].transform", "uniform scale"),
    (lambda d: d["lights"].append({"type": "area", "radiance": 1.0, "shape": {"type": "cube"}}),
     "lights[1].shape.type", "for an area light"),
    (lambda d: d["lights"].append({"type": "directional", "direction": [0, 0, 0], "irradiance": 1}),
     "lights[1].direction", "non-zero"),
    (lambda d: d.pop("description"), "(top level)", "missing required field 'description'"),
    (lambda d: d["lights"].append({"type": "spot"}), "lights[1].type", "one of"),
])
def test02_bad_input_messages(lambert_plane_data, mutate, field, expected):
    mutate(lambert_plane_data)
    problems, text = _problems(lambert_plane_data)
    assert str(SCENES / "lambert_plane.toml") in text
    assert any(field in p and expected in p for p in problems), problems


def test03_every_problem_reported_at_once(lambert_plane_data):
    lambert_plane_data["camera"]["width"] = -3
    lambert_plane_data["materials"]["grey"]["kd"] = 2.0
    problems, _ = _problems(lambert_plane_data)
    assert len(problems) == 2


def test04_energy_warning_not_error(lambert_plane_data):
    lambert_plane_data["materials"]["grey"].update(kd=0.7, ks=0.5)
    scene = parse_scene(lambert_plane_data, path=SCENES / "lambert_plane.toml")
    assert not scene.materials["grey"].energy_conserving
    assert any("kd + ks > 1" in w for w in scene.warnings)


def test05_not_toml_and_missing_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("camera = [1, 2\n")
    with pytest.raises(SceneError, match="not valid TOML"):
        load_scene(bad)
    with pytest.raises(SceneError, match="no such scene file"):
        load_scene(tmp_path / "absent.toml")


def test06_transform_order():
    m = transform_matrix([("scale", 2.0), ("rotate", {"axis": [0, 0, 1], "angle": 90}),
                          ("translate", [1, 0, 0])])
    # (1,0,0) -> scale (2,0,0) -> rotate 90 about z (0,2,0) -> translate (1,2,0)
    np.testing.assert_allclose(m @ [1, 0, 0, 1], [1, 2, 0, 1], atol=1e-12)


def test07_mesh_inside_folder(tmp_path, lambert_plane_data):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    lambert_plane_data["shapes"].append({"type": "mesh", "file": "meshes/tri.obj", "material": "grey"})
    scene_file = tmp_path / "s.toml"
    scene = parse_scene(lambert_plane_data, path=scene_file)
    assert scene.shapes[1].params["file"] == str((tmp_path / "meshes" / "tri.obj").resolve())


def test08_suite_files_all_valid():
    files = sorted(SCENES.glob("*.toml"))
    assert files
    for f in files:
        load_scene(f)


def test09_cli_check_exit_codes(tmp_path, lambert_plane_data):
    cmd = [sys.executable, "-m", "compare", "check"]
    ok = subprocess.run(cmd + sorted(map(str, SCENES.glob("*.toml"))), capture_output=True,
                        text=True, cwd=ROOT)
    assert ok.returncode == 0, ok.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text((SCENES / "lambert_plane.toml").read_text().replace("fov = 45", "fov = -45"))
    res = subprocess.run(cmd + [str(bad)], capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 2
    assert "camera.fov" in res.stderr and str(bad) in res.stderr and "Traceback" not in res.stderr
