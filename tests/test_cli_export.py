"""`lighting-compare export` (issue 22, item 1): a scene as glTF 2.0 or one
plain JSON document. Bad input is one line naming the file and field, exit 2,
nothing written; an existing export is replaced only with --force; a textured
scene's texture is copied beside the files."""

from __future__ import annotations

import hashlib
import json
import shutil

import pytest

from compare.cli import main

from tests.conftest import SCENES

OBJ = SCENES / "obj_table" / "obj_table.obj"


def _digest(folder) -> str:
    """Every file under ``folder``: its relative path, bytes and modification time."""
    h = hashlib.sha256()
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        h.update(str(path.relative_to(folder)).encode())
        h.update(path.read_bytes())
        h.update(str(path.stat().st_mtime_ns).encode())
    return h.hexdigest()


def test01_a_bad_scene_exits_2_naming_the_file_and_field(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    text = (SCENES / "lambert_plane.toml").read_text().replace("fov = 45", "fov = 500")
    bad.write_text(text)
    out = tmp_path / "out"
    assert main(["export", str(bad), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "camera.fov" in err and "500" in err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists()


def test02_gltf_files_and_an_existing_export_without_force(tmp_path, capsys):
    out = tmp_path / "out"
    scene = SCENES / "lambert_sphere.toml"
    assert main(["export", str(scene), "-o", str(out), "--tessellation", "8"]) == 0
    printed = capsys.readouterr().out
    names = sorted(p.name for p in out.iterdir())
    assert names == ["lambert_sphere.bin", "lambert_sphere.conventions.json", "lambert_sphere.gltf"]
    assert str(out / "lambert_sphere.gltf") in printed
    doc = json.loads((out / "lambert_sphere.gltf").read_text())
    assert doc["asset"]["version"] == "2.0" and doc["buffers"][0]["uri"] == "lambert_sphere.bin"
    assert doc["nodes"][1]["extras"]["tessellation"] == 8
    before = _digest(out)
    assert main(["export", str(scene), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "exists; pass --force" in err and str(out) in err
    assert _digest(out) == before  # nothing changed
    assert main(["export", str(scene), "-o", str(out), "--force", "--tessellation", "16"]) == 0
    doc = json.loads((out / "lambert_sphere.gltf").read_text())
    assert doc["nodes"][1]["extras"]["tessellation"] == 16


def test03_json_is_one_document(tmp_path):
    out = tmp_path / "out"
    scene = SCENES / "spot_light.toml"
    assert (
        main(["export", str(scene), "-o", str(out), "--format", "json", "--tessellation", "8"]) == 0
    )
    assert sorted(p.name for p in out.iterdir()) == ["spot_light.json"]
    doc = json.loads((out / "spot_light.json").read_text())
    assert doc["format"] == "lighting-compare scene export"
    assert doc["lights"][0]["type"] == "spot" and doc["camera"]["extras"]["width"] == 128


def test04_a_textured_scene_copies_its_texture(tmp_path):
    texture = SCENES / "obj_table" / "textures" / "checker.png"
    for fmt in ("gltf", "json"):  # both into one folder: the copy is made once
        assert main(["export", str(OBJ), "-o", str(tmp_path), "--format", fmt]) == 0
    copied = tmp_path / "textures" / "checker.png"
    assert copied.read_bytes() == texture.read_bytes()
    doc = json.loads((tmp_path / "obj_table.gltf").read_text())
    assert [i["uri"] for i in doc["images"]] == ["textures/checker.png"]
    plain = json.loads((tmp_path / "obj_table.json").read_text())
    assert "textures/checker.png" in [
        m["extras"]["phong"]["kd_texture"] for m in plain["materials"] if "phong" in m["extras"]
    ]


def test05_an_export_into_the_scenes_own_folder_leaves_its_files_alone(tmp_path):
    folder = tmp_path / "obj_table"
    shutil.copytree(OBJ.parent, folder)
    before = {p: p.stat().st_mtime_ns for p in folder.rglob("*") if p.is_file()}
    assert main(["export", str(folder / "obj_table.obj"), "-o", str(folder)]) == 0
    for path, stamp in before.items():
        assert path.stat().st_mtime_ns == stamp, path  # the texture is not copied onto itself
    assert (folder / "obj_table.gltf").is_file()


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--tessellation", "2"], "expected an integer from 4 to 2048"),
        (["--format", "usd"], "invalid choice"),
    ],
)
def test06_bad_options_exit_2(argv, words, tmp_path, capsys):
    scene = SCENES / "lambert_plane.toml"
    with pytest.raises(SystemExit) as exc:
        main(["export", str(scene), "-o", str(tmp_path / "out"), *argv])
    assert exc.value.code == 2
    assert words in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test07_an_output_that_is_a_file_exits_2_before_reading(tmp_path, capsys):
    scene = SCENES / "lambert_plane.toml"
    blocker = tmp_path / "taken"
    blocker.write_text("x")
    assert main(["export", str(scene), "-o", str(blocker)]) == 2
    assert f"-o {blocker}: is a file" in capsys.readouterr().err
    (tmp_path / "dir").mkdir()
    (tmp_path / "dir" / "textures").write_text("x")
    assert main(["export", str(OBJ), "-o", str(tmp_path / "dir")]) == 2
    assert "textures" in capsys.readouterr().err
    assert sorted(p.name for p in (tmp_path / "dir").iterdir()) == ["textures"]
