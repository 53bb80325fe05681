"""Your own scenes through the command line (issue 11): every scene-taking
command reads .xml and .obj, `import` writes a project scene file with its
mapping table, -D sets a Mitsuba parameter, --allow-outside lifts the
folder rule; bad input is one line naming the file and element, exit 2,
nothing written."""

import shutil
import subprocess
import sys

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from compare.cli import main, suite_paths
from compare.scene import load_scene

from tests.conftest import ROOT, SCENES

XML = SCENES / "metal_lamp" / "metal_lamp.xml"
OBJ = SCENES / "obj_table" / "obj_table.obj"


def _run(*args, cwd=ROOT):
    return subprocess.run(
        [sys.executable, "-m", "compare", *args], capture_output=True, text=True, cwd=cwd
    )


def test01_the_suite_holds_the_imported_scenes():
    paths = suite_paths(SCENES)
    assert XML in paths and OBJ in paths
    assert not any(p.name.endswith(".overlay.toml") for p in paths)
    assert SCENES / "glass_sphere.toml" in paths
    assert all(p.parent == SCENES or p.parent.name == p.stem for p in paths)


def test02_check_reads_xml_and_obj_and_prints_the_import_warnings(capsys):
    assert main(["check", str(XML), str(OBJ)]) == 0
    out = capsys.readouterr().out
    assert "ok  " in out and "metal_lamp" in out and "obj_table" in out
    assert "warning: <bsdf type='roughconductor' id='gold'>" in out
    assert "approximated: illum 4" in out


@pytest.mark.parametrize("source", [XML, OBJ], ids=["xml", "obj"])
def test03_import_writes_a_scene_file_that_loads_as_the_source(source, tmp_path, capsys):
    out = tmp_path / "mine" / "scene.toml"
    assert main(["import", str(source), "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "source element" in printed and "became" in printed and "exact" in printed
    assert out.is_file() and (out.parent / "meshes").is_dir()
    direct, written = load_scene(source), load_scene(out)
    assert written.origin is None and direct.origin is not None
    assert set(written.materials) == set(direct.materials)
    for name, m in direct.materials.items():
        w = written.materials[name]
        assert (w.kd, w.ks, w.shininess, w.transmission) == (
            m.kd,
            m.ks,
            m.shininess,
            m.transmission,
        )
        assert w.physical is None or set(w.physical) == set(m.physical)
    assert [l.type for l in written.lights] == [l.type for l in direct.lights]
    assert written.camera == direct.camera
    # replacing needs --force; the file is left alone without it
    before = out.read_bytes()
    assert main(["import", str(source), "-o", str(out)]) == 2
    assert "--force" in capsys.readouterr().err and out.read_bytes() == before
    assert main(["import", str(source), "-o", str(out), "--force"]) == 0


def test04_define_overrides_a_default(tmp_path, capsys):
    assert main(["check", str(XML), "-D", "res_x=48", "-D", "res_y=32"]) == 0
    assert "48x32" in capsys.readouterr().out
    assert main(["check", str(XML), "-D", "novalue"]) == 2
    assert "expected NAME=VALUE" in capsys.readouterr().err


def _scene_xml(body: str) -> str:
    return f"""<scene version="3.0.0">
  <sensor type="perspective"><float name="fov" value="40"/>
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/>
      <rfilter type="box"/></film></sensor>
  {body}
</scene>"""


LIGHT = '<emitter type="point"><point name="position" x="0" y="2" z="2"/><rgb name="intensity" value="3"/></emitter>'


@pytest.mark.parametrize(
    "files, expected",
    [
        ({"s.xml": "<scene version='3.0.0'><shape type='sphere'>"}, "s.xml:1"),
        (
            {"s.xml": _scene_xml('<emitter type="projector"/>')},
            "unsupported emitter plugin 'projector'",
        ),
        (
            {
                "s.xml": _scene_xml(
                    '<shape type="obj"><string name="filename" value="missing.obj"/></shape>'
                    + LIGHT
                )
            },
            "missing.obj",
        ),
        ({"s.xml": _scene_xml('<include filename="other.xml"/>' + LIGHT)}, "other.xml"),
        (
            {
                "s.xml": _scene_xml('<include filename="b.xml"/>'),
                "b.xml": '<scene version="3.0.0"><include filename="s.xml"/></scene>',
            },
            "cycle",
        ),
        (
            {
                "s.xml": _scene_xml(
                    '<shape type="sphere"><float name="radius" value="$r"/></shape>' + LIGHT
                )
            },
            "$r",
        ),
        (
            {
                "m.obj": "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n",
                "m.mtl": "newmtl a\nKd 0.5 0.5 0.5\nmap_Kd nothere.png\n",
            },
            "nothere.png",
        ),
        ({"m.obj": "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n"}, "line 2"),
        (
            {
                "s.xml": _scene_xml(
                    '<shape type="obj"><string name="filename" value="../outside.obj"/></shape>'
                    + LIGHT
                )
            },
            "outside",
        ),
    ],
)
@pytest.mark.parametrize("command", ["check", "import"])
def test05_bad_input_is_one_line_exit_2_nothing_written(tmp_path, files, expected, command):
    folder = tmp_path / "scene"
    folder.mkdir()
    for name, text in files.items():
        (folder / name).write_text(text)
    (tmp_path / "outside.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    source = next(
        folder / n for n in files if n.startswith(("s.", "m.")) and n.endswith((".xml", ".obj"))
    )
    before = sorted(p.name for p in folder.iterdir())
    args = [command, str(source)] + (
        ["-o", str(folder / "out.toml")] if command == "import" else []
    )
    res = _run(*args)
    assert res.returncode == 2, (res.stdout, res.stderr)
    lines = [l for l in res.stderr.splitlines() if l.strip()]
    # one line naming the file (the scene, or the include / MTL at fault) and the element
    assert any(expected in l and any(n in l for n in files) for l in lines), res.stderr
    assert "Traceback" not in res.stderr
    assert sorted(p.name for p in folder.iterdir()) == before  # nothing written


def test06_allow_outside_lifts_the_folder_rule(tmp_path):
    folder = tmp_path / "scene"
    folder.mkdir()
    (tmp_path / "outside.obj").write_text("v -1 0 -1\nv 1 0 -1\nv 0 0 1\nf 1 3 2\n")
    (folder / "s.xml").write_text(
        _scene_xml(
            '<shape type="obj"><string name="filename" value="../outside.obj"/></shape>' + LIGHT
        )
    )
    assert _run("check", str(folder / "s.xml")).returncode == 2
    res = _run("check", str(folder / "s.xml"), "--allow-outside")
    assert res.returncode == 0, res.stderr


def test07_an_unknown_suffix_is_refused(tmp_path):
    (tmp_path / "scene.blend").write_text("x")
    res = _run("check", str(tmp_path / "scene.blend"))
    assert res.returncode == 2 and "expected a scene file: .toml" in res.stderr


@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(st.text(alphabet="<>/='\" abcdefghijklmnopqrstuvwxyz0123456789$.\n", max_size=160))
def test08_generated_xml_never_tracebacks(tmp_path, text):
    """Whatever the XML says, check answers ok or a SceneError (never a traceback)."""
    from compare.scene import SceneError

    path = tmp_path / "gen.xml"
    path.write_text(text)
    try:
        load_scene(path)
    except SceneError as exc:
        assert str(path) in str(exc) or "gen.xml" in str(exc)


@pytest.mark.slow
@pytest.mark.parametrize("source", [XML, OBJ], ids=["xml", "obj"])
def test09_report_of_an_imported_scene(source, tmp_path):
    """A page for an imported scene: where it came from and the mapping table."""
    res = _run(
        "report",
        str(source),
        "--out",
        str(tmp_path / "rep"),
        "--quiet",
        "-D",
        "res_x=48",
        "-D",
        "res_y=32",
        "-D",
        "spp=8",
    )
    assert res.returncode == 0, res.stderr
    page = (tmp_path / "rep" / source.stem / "index.html").read_text()
    assert "Imported from" in page and "what each element became" in page
    assert (tmp_path / "rep" / source.stem / f"source{source.suffix}").is_file()


def test10_import_never_clobbers(tmp_path, capsys):
    """Two scenes imported into one folder keep their own meshes; an import
    next to its source whose mesh would land on a file it read is refused;
    an existing mesh needs --force (found by importing two foreign scenes)."""
    out = tmp_path / "lib"
    assert main(["import", str(XML), "-o", str(out / "a.toml")]) == 0
    assert main(["import", str(OBJ), "-o", str(out / "b.toml")]) == 0
    a, b = load_scene(out / "a.toml"), load_scene(out / "b.toml")

    def mesh_files(scene):
        shapes = list(scene.shapes) + [l.shape for l in scene.lights if l.type == "area"]
        return {s.params["file"] for s in shapes if s.type == "mesh"}

    files_a, files_b = mesh_files(a), mesh_files(b)
    assert files_a and files_b and not files_a & files_b
    assert all("/meshes/a/" in f for f in files_a)
    # a scene whose own mesh is meshes/<scene>/<name>.ply, imported beside itself
    src = tmp_path / "own"
    (src / "meshes" / "s").mkdir(parents=True)
    shutil.copy(
        ROOT / "tests" / "scene" / "data" / "xml" / "meshes" / "quad.ply",
        src / "meshes" / "s" / "floor.ply",
    )
    (src / "s.xml").write_text(
        _scene_xml(
            '<shape type="ply" id="floor"><string name="filename" value="meshes/s/floor.ply"/>'
            '<transform name="to_world"><translate y="0.5"/></transform></shape>' + LIGHT
        )
    )
    before = (src / "meshes" / "s" / "floor.ply").read_bytes()
    capsys.readouterr()
    assert main(["import", str(src / "s.xml"), "--force"]) == 2
    assert "its own input" in capsys.readouterr().err
    assert (src / "meshes" / "s" / "floor.ply").read_bytes() == before and not (
        src / "s.toml"
    ).exists()
    (tmp_path / "lib2" / "meshes" / "a").mkdir(parents=True)
    (tmp_path / "lib2" / "meshes" / "a" / "lamp.ply").write_text("mine")
    assert main(["import", str(XML), "-o", str(tmp_path / "lib2" / "a.toml")]) == 2
    assert "exists; pass --force" in capsys.readouterr().err
    assert (tmp_path / "lib2" / "meshes" / "a" / "lamp.ply").read_text() == "mine"
