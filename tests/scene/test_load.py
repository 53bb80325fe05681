"""Loading scene files: cross-field checks, mesh files through Mitsuba's own
loaders, conductor names Mitsuba has data for, what kd + ks > 1 means; the
suite's files are valid and ``check`` exits 0 / 2."""

import struct
import subprocess
import sys

import pytest

from compare.scene import SceneError, load_scene, parse_scene
from compare.scene.assets import conductor_names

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


@pytest.mark.parametrize(
    "mutate, field, expected",
    [
        (
            lambda d: d["shapes"].append({"type": "sphere", "material": "gold"}),
            "shapes[1].material",
            "expected one of the materials: grey",
        ),
        (
            lambda d: d["camera"].update(target=d["camera"]["origin"]),
            "camera.target",
            "equal to camera.origin",
        ),
        (
            lambda d: d["camera"].update(up=[0.0, -1.0, -1.0]),
            "camera.up",
            "parallel to the view direction",
        ),
        (
            lambda d: d["shapes"].append(
                {"type": "mesh", "file": "missing.obj", "material": "grey"}
            ),
            "shapes[1].file",
            "not found",
        ),
        (
            lambda d: d["shapes"].append(
                {"type": "mesh", "file": "../pyproject.toml", "material": "grey"}
            ),
            "shapes[1].file",
            "inside the scene's folder",
        ),
        (
            lambda d: d["shapes"].append(
                {"type": "mesh", "file": "/etc/passwd", "material": "grey"}
            ),
            "shapes[1].file",
            "inside the scene's folder",
        ),
        (
            lambda d: d["shapes"].append(
                {"type": "sphere", "material": "grey", "transform": [{"scale": [1, 2, 1]}]}
            ),
            "shapes[1].transform",
            "uniform scale",
        ),
        (
            lambda d: d["lights"].append(
                {"type": "directional", "direction": [0, 0, 0], "irradiance": 1}
            ),
            "lights[1].direction",
            "non-zero",
        ),
        (
            lambda d: d.update(description="  \n "),
            "description",
            "is blank, expected a non-empty description",
        ),
        (
            lambda d: d["materials"]["grey"].update(
                physical={"type": "roughconductor", "material": "gold"}
            ),
            "materials.grey.physical.material",
            "found 'gold', expected one of the conductors Mitsuba has data for: a-C, Ag, Al, ",
        ),
        (
            lambda d: d["materials"]["grey"].update(
                physical={"type": "roughconductor", "material": "au"}
            ),
            "materials.grey.physical.material",
            "found 'au' (did you mean 'Au'?)",
        ),
    ],
)
def test02_cross_field_problems(lambert_plane_data, mutate, field, expected):
    mutate(lambert_plane_data)
    problems, text = _problems(lambert_plane_data)
    assert str(SCENES / "lambert_plane.toml") in text
    assert any(field in p and expected in p for p in problems), problems


def test03_energy_warning_says_what_each_model_uses(lambert_plane_data):
    lambert_plane_data["materials"]["grey"].update(kd=[0.7, 0.6, 0.5], ks=0.5)
    scene = parse_scene(lambert_plane_data, path=SCENES / "lambert_plane.toml")
    mat = scene.materials["grey"]
    assert not mat.energy_conserving
    assert scene.warnings == (
        "materials.grey: kd + ks = [1.2, 1.1, 1.0] > 1: the classic and Blinn models use it as "
        "given; the energy-conserving BRDF (normalized variant, rungs R0-R2) uses "
        "ks = min(ks, 1 - kd) = [0.3, 0.4, 0.5]",
    )


def test04_not_toml_and_missing_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("camera = [1, 2\n")
    with pytest.raises(SceneError, match="not valid TOML"):
        load_scene(bad)
    with pytest.raises(SceneError, match="no such scene file"):
        load_scene(tmp_path / "absent.toml")


def test05_mesh_inside_folder(tmp_path, lambert_plane_data):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    lambert_plane_data["shapes"].append(
        {"type": "mesh", "file": "meshes/tri.obj", "material": "grey"}
    )
    scene_file = tmp_path / "s.toml"
    scene = parse_scene(lambert_plane_data, path=scene_file)
    assert scene.shapes[1].params["file"] == str((tmp_path / "meshes" / "tri.obj").resolve())


_TRIANGLE = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]


def _ply(verts, faces, binary=False) -> bytes:
    head = (
        "ply\nformat {} 1.0\nelement vertex {}\nproperty float x\nproperty float y\n"
        "property float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n"
    )
    head = head.format("binary_little_endian" if binary else "ascii", len(verts), len(faces))
    if binary:
        return (
            head.encode()
            + b"".join(struct.pack("<3f", *v) for v in verts)
            + b"".join(struct.pack("<B3i", 3, *f) for f in faces)
        )
    rows = [" ".join(map(str, v)) for v in verts] + ["3 " + " ".join(map(str, f)) for f in faces]
    return (head + "\n".join(rows) + "\n").encode()


@pytest.mark.parametrize(
    "name, content, expected",
    [
        ("empty.obj", b"", "an empty file (0 bytes), expected an OBJ or PLY mesh"),
        ("empty.ply", b"", "an empty file (0 bytes), expected an OBJ or PLY mesh"),
        ("noise.obj", bytes(range(256)) * 8, "with no triangles Mitsuba can read"),
        ("noise.ply", bytes(range(256)) * 8, "not a PLY file"),
        ("verts.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no triangles"),
        ("nan.obj", b"v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "non-finite vertex positions"),
        (
            "nan.ply",
            _ply([(float("nan"), 0, 0)] + _TRIANGLE[1:], [(0, 1, 2)]),
            "non-finite vertex positions",
        ),
        (
            "nanb.ply",
            _ply([(float("nan"), 0, 0)] + _TRIANGLE[1:], [(0, 1, 2)], binary=True),
            "non-finite vertex positions",
        ),
        (
            "nann.obj",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvn nan 0 1\nf 1//1 2//1 3//1\n",
            "non-finite vertex normals",
        ),
        (
            "index.obj",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n",
            "refers to vertex 9, which the file does not define",
        ),
        (
            "index.ply",
            _ply(_TRIANGLE, [(0, 1, 7)]),
            "face index 7 (1 out of range), expected indices from 0 to 2",
        ),
        # Mitsuba's PLY loader crashes the process on this one: it must never see it
        ("indexb.ply", _ply(_TRIANGLE, [(0, 1, 1000000)], binary=True), "face index 1000000"),
        ("negative.ply", _ply(_TRIANGLE, [(0, 1, -1)]), "face index -1"),
        ("cut.ply", _ply(_TRIANGLE, [(0, 1, 2)], binary=True)[:-5], "it ends before the data"),
        ("nofaces.ply", _ply(_TRIANGLE, []), "no triangles"),
    ],
)
def test06_bad_mesh_files(tmp_path, lambert_plane_data, name, content, expected):
    (tmp_path / name).write_bytes(content)
    lambert_plane_data["shapes"].append({"type": "mesh", "file": name, "material": "grey"})
    problems, _ = _problems(lambert_plane_data, path=tmp_path / "s.toml")
    assert len(problems) == 1 and problems[0].startswith(f"shapes[1].file: found '{name}'"), (
        problems
    )
    assert expected in problems[0] and "\n" not in problems[0], problems
    assert "Could not map" not in problems[0]


@pytest.mark.parametrize(
    "name, content",
    [
        ("tri.ply", _ply(_TRIANGLE, [(0, 1, 2)])),
        ("trib.ply", _ply(_TRIANGLE, [(0, 1, 2)], binary=True)),
        ("quad.obj", b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n"),
    ],
)
def test07_good_mesh_files(tmp_path, lambert_plane_data, name, content):
    (tmp_path / name).write_bytes(content)
    lambert_plane_data["shapes"].append({"type": "mesh", "file": name, "material": "grey"})
    parse_scene(lambert_plane_data, path=tmp_path / "s.toml")


def test08_conductor_names_are_mitsubas():
    """The list check refuses against is exactly what Mitsuba's roughconductor loads."""
    from compare import backend

    mi = backend.mitsuba()
    names = conductor_names()
    assert "Au" in names and "none" in names and len(names) > 20
    for name in names:
        mi.load_dict({"type": "roughconductor", "material": name})
    for name in ("gold", "au", ""):
        with pytest.raises(RuntimeError):
            mi.load_dict({"type": "roughconductor", "material": name})


def test09_suite_files_all_valid():
    files = sorted(SCENES.glob("*.toml")) + sorted(SCENES.glob("validation/*.toml"))
    assert files
    for f in files:
        load_scene(f)


def test10_cli_check_exit_codes(tmp_path):
    cmd = [sys.executable, "-m", "compare", "check"]
    ok = subprocess.run(
        cmd + sorted(map(str, SCENES.glob("*.toml"))), capture_output=True, text=True, cwd=ROOT
    )
    assert ok.returncode == 0, ok.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text((SCENES / "lambert_plane.toml").read_text().replace("fov = 45", "fov = -45"))
    res = subprocess.run(cmd + [str(bad)], capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 2
    assert "camera.fov" in res.stderr and str(bad) in res.stderr and "Traceback" not in res.stderr


def test11_check_loads_mitsuba_only_for_meshes():
    """``check`` of a scene without meshes stays fast: Mitsuba is not imported."""
    code = (
        "import sys; from compare.scene import load_scene; "
        "load_scene('scenes/lambert_plane.toml'); print('mitsuba' in sys.modules); "
        "load_scene('scenes/mesh_torus.toml'); print('mitsuba' in sys.modules)"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert res.stdout.split() == ["False", "True"], res.stderr


def test12_mesh_checked_as_the_shape_loads_it(tmp_path, lambert_plane_data):
    """With face_normals, Mitsuba loads a faceless OBJ without complaint: still refused."""
    (tmp_path / "verts.obj").write_bytes(b"v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    lambert_plane_data["shapes"].append(
        {"type": "mesh", "file": "verts.obj", "material": "grey", "face_normals": True}
    )
    problems, _ = _problems(lambert_plane_data, path=tmp_path / "s.toml")
    assert problems == [
        "shapes[1].file: found 'verts.obj' with no triangles, expected a mesh "
        "with at least one triangle"
    ]


_SPOT = {"type": "spot", "position": [0, 2, 0], "direction": [0, -1, 0], "intensity": 5.0}


@pytest.mark.parametrize(
    "spot, field, expected",
    [
        (
            {"cutoff_angle": 20, "beam_width": 25},
            "lights[1].beam_width",
            "found 25, expected a number <= cutoff_angle (20)",
        ),
        (
            {"beam_width": 21},
            "lights[1].beam_width",
            "<= cutoff_angle (20)",
        ),  # Mitsuba's default cutoff
        (
            {"target": [0, 0, 0]},
            "lights[1]",
            "found both of direction and target, expected exactly one",
        ),
        ({"direction": [0, 0, 0]}, "lights[1].direction", "expected a non-zero spot axis"),
        ({"direction": None, "target": [0, 2, 0]}, "lights[1].target", "equal to the position"),
        ({"direction": None}, "lights[1]", "found neither of direction and target"),
        ({"spot_exponent": 4}, "lights[1].spot_exponent", "only with falloff = 'opengl'"),
        ({"attenuation": [0, 0, 0]}, "lights[1].attenuation", "at least one > 0"),
        ({"cutoff_angle": 95}, "lights[1].cutoff_angle", "found 95, expected number > 0 and <= 90"),
        ({"cutoff_angle": 0}, "lights[1].cutoff_angle", "expected number > 0"),
        ({"falloff": "pbrt"}, "lights[1].falloff", "expected one of 'mitsuba', 'opengl'"),
        (
            {"falloff": "opengl", "spot_exponent": -1},
            "lights[1].spot_exponent",
            "expected number >= 0",
        ),
        (
            {"attenuation": [1, -0.5, 0]},
            "lights[1].attenuation[1]",
            "found -0.5, expected number >= 0",
        ),
    ],
)
def test13_bad_spot_lights(lambert_plane_data, spot, field, expected):
    raw = {**_SPOT, **spot}
    raw = {k: v for k, v in raw.items() if v is not None}
    lambert_plane_data["lights"].append(raw)
    problems, text = _problems(lambert_plane_data)
    assert any(p.startswith(field + ":") and expected in p for p in problems), problems


def test14_spot_light_defaults_and_target(lambert_plane_data):
    lambert_plane_data["lights"] = [
        {**_SPOT, "direction": None, "target": [0, 0, 2]},
        {
            **_SPOT,
            "falloff": "opengl",
            "spot_exponent": 3,
            "attenuation": [1, 0, 0.5],
            "cutoff_angle": 40,
        },
    ]
    for raw in lambert_plane_data["lights"]:
        raw.pop("direction") if raw["direction"] is None else None
    a, b = parse_scene(lambert_plane_data).lights
    assert a.type == "spot" and (a.cutoff_angle, a.beam_width) == (20.0, 15.0)  # Mitsuba's defaults
    assert a.falloff == "mitsuba" and a.attenuation is None
    assert a.direction == pytest.approx((0, -2 / 8**0.5, 2 / 8**0.5))
    assert (b.beam_width, b.falloff, b.spot_exponent, b.attenuation) == (
        30.0,
        "opengl",
        3.0,
        (1.0, 0.0, 0.5),
    )


def test15_cli_check_refuses_a_bad_spot(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        (SCENES / "lambert_plane.toml").read_text()
        + """
[[lights]]
type = "spot"
position = [0, 2, 0]
direction = [0, -1, 0]
target = [0, 0, 0]
intensity = 5.0
cutoff_angle = 20
beam_width = 30
"""
    )
    res = subprocess.run(
        [sys.executable, "-m", "compare", "check", str(bad)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert f"{bad}: lights[1]: found both of direction and target" in res.stderr


def test16_what_a_light_delivers():
    """peak_emission: hand-computed. I / kc with attenuation (kc > 0), the
    emission itself without (and with kc = 0: the bound needs a distance)."""
    from compare.scene.model import AmbientLight, PointLight, likely_culprit, peak_emission

    assert peak_emission(
        PointLight((0, 0, 0), (1e17, 2e17, 0.0), (1e-30, 0.0, 0.0))
    ) == pytest.approx(2e47, rel=1e-15)
    assert peak_emission(PointLight((0, 0, 0), (5.0, 5.0, 5.0), (0.5, 1.0, 0.0))) == 10.0
    assert peak_emission(PointLight((0, 0, 0), (5.0, 5.0, 5.0), (0.0, 1.0, 0.0))) == 5.0
    assert peak_emission(PointLight((0, 0, 0), (5.0, 5.0, 5.0), (0.5, 0, 0)), attenuated=False) == 5
    assert peak_emission(AmbientLight((0.1, 0.3, 0.2))) == 0.3
    scene = load_scene(SCENES / "lambert_plane.toml")
    assert likely_culprit(scene) == "lights[0].intensity (up to 5, the brightest light)"


def test17_fit_name_cuts_long_names_to_the_limit():
    from compare.scene.export import fit_name

    assert fit_name("short.ply", 241) == "short.ply"
    long_a, long_b = "é" * 200 + "a.ply", "é" * 200 + "b.ply"
    a, b = fit_name(long_a, 241), fit_name(long_b, 241)
    assert a != b and a.endswith(".ply") and len(a.encode()) <= 241 and len(b.encode()) <= 241
    assert a.startswith("é" * 10) and a.encode().decode() == a  # cut on a character boundary
