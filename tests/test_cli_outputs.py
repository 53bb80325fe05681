"""Where the command line writes, and what it prints where (issue 10 classes
6 and 7): names that cannot escape their folder, destinations checked before
the work, an EXR and its PNG replaced together, one report writer per
folder, and stdout that holds only the command's own output.

Renders are stand-ins (numpy arrays in a ``Render``) wherever the renderer
itself is not what is tested."""

import importlib
import json
import os
import subprocess
import sys
import textwrap
import types

import numpy as np
import pytest

from compare.cli import main
from compare.io import png as png_module
from compare.io.images import read_exr
from compare.render import compile as compile_module
from compare.render import passes
from compare.render.passes import Render

from tests.conftest import ROOT, SCENES

PLANE = SCENES / "lambert_plane.toml"


def _image(value, shape=(4, 5)):
    return np.full((*shape, 3), value, np.float32)


@pytest.fixture
def fake_render(monkeypatch):
    """`render --renderer mitsuba` with a stand-in renderer; ``calls`` counts renders,
    ``value`` sets the next image."""
    state = types.SimpleNamespace(calls=0, value=0.25)

    def render_mitsuba(compiled, **kw):
        state.calls += 1
        return Render(
            _image(state.value), kw.get("spp", 4), kw.get("seed", 0), 0.01, {"renderer": "mitsuba"}
        )

    # Import every module that binds compile_scene by name first: one imported
    # while it is patched would keep the stand-in after the test.
    importlib.import_module("compare.render.ladder")
    importlib.import_module("compare.pipeline")
    monkeypatch.setattr(compile_module, "compile_scene", lambda scene, **kw: object())
    monkeypatch.setattr(passes, "render_mitsuba", render_mitsuba)
    return state


def _scene_named(folder, name):
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "evil.toml"
    path.write_text(f"name = {json.dumps(name)}\n" + PLANE.read_text())
    return path


def _files(root):
    return sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.is_file())


# ---------------------------------------------------------------- class 6: names


@pytest.mark.parametrize("name", ["../../../x", "/tmp/x", "..", "a/../../x"])
def test01_a_scene_name_cannot_make_render_write_outside_its_folder(
    tmp_path, monkeypatch, fake_render, name
):
    scene = _scene_named(tmp_path / "scenes", name)
    work = tmp_path / "a" / "b" / "work"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    assert main(["render", str(scene), "--spp", "2", "--quiet"]) == 0
    written = _files(tmp_path)
    assert all(
        f.startswith(os.path.join("a", "b", "work", "reports", "renders") + os.sep)
        or f.startswith("scenes")
        for f in written
    ), written
    renders = sorted(p.name for p in (work / "reports" / "renders").iterdir())
    assert (
        len(renders) == 2
        and renders[0].endswith("_mitsuba.exr")
        and renders[1].endswith("_mitsuba.png")
    )
    assert all(".." not in r and "/" not in r for r in renders)


# ---------------------------------------------------------------- class 6: destinations


def test02_an_unwritable_out_fails_before_the_render_naming_the_users_path(
    tmp_path, monkeypatch, fake_render, capsys
):
    monkeypatch.chdir(tmp_path)
    blocker = tmp_path / "blocker"
    blocker.write_text("a file where a folder should be")
    out = blocker / "sub" / "x.exr"
    assert main(["render", str(PLANE), "--spp", "2", "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == f"error: --out {out}: cannot be written: {blocker} is a file, not a folder\n"
    assert fake_render.calls == 0
    (tmp_path / "dir.exr").mkdir()
    assert main(["render", str(PLANE), "--quiet", "--out", str(tmp_path / "dir.exr")]) == 2
    assert "is a folder" in capsys.readouterr().err and fake_render.calls == 0
    # the default destination too: reports/ is a file here
    (tmp_path / "reports").write_text("x")
    assert main(["render", str(PLANE), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(
        "error: output reports/renders/lambert_plane_mitsuba.exr: cannot be written: "
        "reports is a file"
    )
    assert fake_render.calls == 0 and ".tmp-" not in err


def test03_a_failed_png_step_keeps_the_old_exr_and_png_together(
    tmp_path, monkeypatch, fake_render, capsys
):
    out = tmp_path / "r.exr"
    args = ["render", str(PLANE), "--spp", "2", "--quiet", "--out", str(out)]
    assert main(args) == 0
    old = {p.name: p.read_bytes() for p in (out, out.with_suffix(".png"))}

    def disk_full(pixels, exposure, path):
        path.write_bytes(b"half a png")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(png_module, "_save_png", disk_full)
    fake_render.value = 0.75
    assert main(args) == 1
    err = capsys.readouterr().err
    assert str(out.with_suffix(".png")) in err and "No space left" in err and ".tmp-" not in err
    assert {p.name: p.read_bytes() for p in (out, out.with_suffix(".png"))} == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.exr", "r.png"]
    monkeypatch.undo()
    fake_render.value = 0.75
    monkeypatch.setattr(compile_module, "compile_scene", lambda s, **k: 0)
    monkeypatch.setattr(
        passes, "render_mitsuba", lambda c, **kw: Render(_image(0.75), 2, 0, 0.0, {})
    )
    assert main(args) == 0  # both replaced, together
    assert (
        float(read_exr(out).image[0, 0, 0]) == 0.75
        and out.with_suffix(".png").read_bytes() != old["r.png"]
    )


def test04_a_second_report_into_one_folder_refuses_and_deletes_nothing(
    tmp_path, monkeypatch, capsys
):
    from compare import pipeline
    from compare.io.lock import FolderLock
    from compare.pipeline import tasks
    from compare.pipeline.folder import MANIFEST_NAME

    out = tmp_path / "reports"
    out.mkdir()
    first = FolderLock(out, purpose="report").acquire()  # the first run, still writing
    staging = out / ".lambert_plane.tmp-deadbeef"
    staging.mkdir()
    (staging / "index.html").write_text("the first run's page")
    (out / MANIFEST_NAME).write_text(json.dumps({"files": [], "pending": [staging.name]}))

    def must_not_run(*a, **k):
        raise AssertionError("the second run started work")

    monkeypatch.setattr(tasks, "compare_scaled_scene", must_not_run)
    try:
        assert main(["report", str(PLANE), "--out", str(out), "--quiet", "--no-cache"]) == 1
        err = capsys.readouterr().err
        assert err == (
            f"error: {out} is being written by another lighting-compare report "
            f"(pid {os.getpid()}, since {json.loads((out / '.lighting-compare.lock').read_text())['since']}); "
            "wait for it to finish, or give this report another output folder\n"
        )
        assert (staging / "index.html").read_text() == "the first run's page"
    finally:
        first.release()
    # once the first run is done, a later run cleans its leftovers as before
    with pytest.raises(pipeline.TaskFailed, match="second run started work"):
        pipeline.build_report([PLANE], out_dir=out, log=None)
    assert not staging.exists() and not (out / ".lighting-compare.lock").exists()


def test05_an_unwritable_report_folder_fails_before_any_rendering(tmp_path, monkeypatch, capsys):
    from compare.pipeline import tasks

    monkeypatch.setattr(tasks, "compare_scaled_scene", lambda *a, **k: pytest.fail("rendered"))
    (tmp_path / "f").write_text("x")
    assert (
        main(["report", str(PLANE), "--out", str(tmp_path / "f" / "r"), "--quiet", "--no-cache"])
        == 2
    )
    assert capsys.readouterr().err == (
        f"error: report folder {tmp_path / 'f' / 'r'}: cannot be created: "
        f"{tmp_path / 'f'} is a file, not a folder\n"
    )


# ---------------------------------------------------------------- class 7: stdout


_JSON_AFTER_CORRUPT_ENTRY = textwrap.dedent("""
    import os, sys, types
    import numpy as np
    from compare.render.cache import Cache, cache_key
    from compare.render.passes import Render

    def render():
        img = np.full((64, 48, 3), 0.5, np.float32)
        return Render(img, 4, 0, 0.1, {"renderer": "mitsuba"}, img, img * img)

    key = cache_key({"class": 7})
    cache = Cache()
    path = cache.store(key, render())
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])   # cut short inside the pixel data

    def compare_scaled_scene(scene, quality, *, cache, **kw):   # the comparison, reduced to one rung
        os.write(1, b"C-level chatter on file descriptor 1\\n")
        rung, cached = cache.get_or_render(key, render)
        return {"scene": str(getattr(scene, "path", scene)), "cached": cached,
                "value": float(rung.image[0, 0, 0])}

    import compare.pipeline.tasks as tasks
    import compare.report.build as build
    import compare.report.tables as tables
    tasks.compare_scaled_scene = compare_scaled_scene
    tasks.SceneTask.cache_keys = lambda self: [key]    # the client looks the entry up
    tables.comparison_text = str
    build.comparison_json = lambda c: c
    from compare.cli import main
    sys.exit(main(["compare", sys.argv[1], "--json", "--quiet"]))
""")


def test06_json_stays_json_after_a_corrupt_cache_entry(tmp_path):
    """OpenEXR prints "Warning: Exception raised reading pixel data ..." for a
    truncated entry, and C code may write to fd 1: both go to stderr."""
    env = {**os.environ, "LIGHTING_COMPARE_CACHE": str(tmp_path / "cache")}
    res = subprocess.run(
        [sys.executable, "-c", _JSON_AFTER_CORRUPT_ENTRY, str(PLANE)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout) == {"scene": str(PLANE), "cached": False, "value": 0.5}
    assert "Warning: Exception raised reading pixel data" in res.stderr  # the library did speak
    assert "C-level chatter" in res.stderr
    assert "cache: entry" in res.stderr and "re-rendering" in res.stderr


@pytest.mark.slow
def test07_compare_json_with_corrupt_cache_entries_end_to_end(tmp_path):
    """The real comparison at tiny quality: fill the cache, cut every entry
    short, run again with --json; stdout must parse."""
    env = {**os.environ, "LIGHTING_COMPARE_CACHE": str(tmp_path / "cache")}
    cmd = [
        sys.executable,
        "-m",
        "compare",
        "compare",
        str(PLANE),
        "--quality",
        "tiny",
        "--json",
        "--quiet",
    ]
    first = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, env=env, timeout=600)
    assert first.returncode == 0, first.stderr
    entries = sorted((tmp_path / "cache").glob("*.exr"))
    assert entries
    for entry in entries:
        data = entry.read_bytes()
        entry.write_bytes(data[: len(data) * 3 // 4])
    second = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, env=env, timeout=600)
    assert second.returncode == 0, second.stderr
    assert json.loads(second.stdout).keys() == json.loads(first.stdout).keys()
    assert "Warning: Exception raised" in second.stderr and "cache: entry" in second.stderr
