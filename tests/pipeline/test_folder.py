"""compare.pipeline.folder: a report never deletes or replaces a file its manifest does not list.

The comparison and the page are stand-ins (a page writes index.html,
comparison.json and images/a.png), so that only the folder's rules are
under test; tests/test_hostile.py runs the real report into a user's folder.
"""

from __future__ import annotations

import hashlib
import json
import os

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from compare import cli, pipeline
from compare.pipeline import folder as folder_mod
from compare.pipeline import report as pipeline_report
from compare.pipeline import tasks as pipeline_tasks
from compare.pipeline.folder import MANIFEST_NAME, ForeignFileError

from tests.conftest import SCENES

PLANE = SCENES / "lambert_plane.toml"


def _digest(root):
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


@pytest.fixture
def stand_in(monkeypatch):
    """Pages written by a stand-in; returns the list of pages written."""
    pages = []

    def compare_scaled_scene(scene, quality, **kw):
        return type("C", (), {"scene": scene})()

    def write_scene_folder(c, folder, **kw):
        (folder / "images").mkdir()
        (folder / "images" / "a.png").write_bytes(b"png of " + c.scene.name.encode())
        (folder / "comparison.json").write_text("{}")
        (folder / "index.html").write_text(f"page of {c.scene.name}")
        pages.append(c.scene.name)

    def render_index(comparisons, out, **kw):
        for name in folder_mod.TOP_FILES:
            (out / name).write_text("index")
        return out / "index.html"

    monkeypatch.setattr(pipeline_tasks, "compare_scaled_scene", compare_scaled_scene)
    monkeypatch.setattr(pipeline_report, "write_scene_folder", write_scene_folder)
    monkeypatch.setattr(pipeline_report, "render_index", render_index)
    return pages


def _report(out, *, force=False, scenes=(PLANE,)):
    return pipeline.build_report(
        list(scenes),
        out_dir=out,
        quality="tiny",
        log=None,
        cache=pipeline_tasks.Cache(enabled=False),
        force=force,
    )


def _user_folder(root):
    """A user's folder: meshes, textures, notes, look-alikes of a report's leftovers."""
    files = {
        "meshes/m.obj": b"v 0 0 0\n",
        "meshes/README.txt": b"mine",
        "textures/wood.png": b"\x89PNG wood",
        ".thesis.tmp-final": b"draft",
        ".photos.trash-2024/keep.txt": b"keep",
        "lambert_plane.toml": b"a scene",
    }
    for rel, data in files.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_bytes(data)
    return files


def test01_a_users_folder_survives_byte_for_byte(tmp_path, stand_in):
    out = tmp_path / "mine"
    _user_folder(out)
    before = _digest(out)
    _report(out)
    after = _digest(out)
    assert {k: v for k, v in after.items() if k in before} == before
    manifest = json.loads((out / MANIFEST_NAME).read_text())
    assert set(manifest["files"]) == {
        "index.html",
        "summary.csv",
        "summary.json",
        "summary.md",
        "lambert_plane/index.html",
        "lambert_plane/comparison.json",
        "lambert_plane/images/a.png",
    }
    assert set(after) - set(before) == set(manifest["files"]) | {MANIFEST_NAME}
    _report(out)  # again: its own files replaced
    assert {k: v for k, v in _digest(out).items() if k in before} == before


def test02_a_file_the_report_must_write_is_refused_before_any_work(tmp_path, stand_in):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "index.html").write_text("my homepage")
    with pytest.raises(
        ForeignFileError, match="index.html: exists and was not written by a report"
    ):
        _report(out)
    assert stand_in == [] and (out / "index.html").read_text() == "my homepage"
    assert sorted(p.name for p in out.iterdir()) == ["index.html"]


def test03_force_overwrites_only_the_named_files(tmp_path, stand_in):
    out = tmp_path / "mine"
    (out / "lambert_plane").mkdir(parents=True)
    (out / "lambert_plane" / "index.html").write_text("my page")
    (out / "lambert_plane" / "notes.txt").write_text("my notes")
    with pytest.raises(ForeignFileError, match=r"lambert_plane/index.html"):
        _report(out)
    _report(out, force=True)
    assert (out / "lambert_plane" / "index.html").read_text() == "page of lambert_plane"
    assert (out / "lambert_plane" / "notes.txt").read_text() == "my notes"  # carried over


def test04_the_suites_own_layout(tmp_path, stand_in, monkeypatch, capsys):
    """A copy of scenes/metal_lamp in a folder 'scenes', reported into that
    folder: the copy's files are the page's names, so the run is refused and
    they stay; the scene's own files never look like a page's."""
    import shutil

    root = tmp_path / "scenes"
    shutil.copytree(SCENES / "metal_lamp", root / "metal_lamp")
    before = _digest(root)
    monkeypatch.chdir(tmp_path)
    code = cli.main(
        [
            "report",
            "scenes/metal_lamp/metal_lamp.xml",
            "--out",
            "scenes",
            "--quiet",
            "--no-cache",
            "--quality",
            "tiny",
        ]
    )
    assert code == 0, capsys.readouterr().err
    assert {k: v for k, v in _digest(root).items() if k in before} == before


def test05_a_killed_runs_leftovers_are_the_manifests_only(tmp_path, stand_in):
    out = tmp_path / "r"
    _report(out)
    manifest = json.loads((out / MANIFEST_NAME).read_text())
    (out / ".lambert_plane.tmp-0123abcd").mkdir()
    (out / ".lambert_plane.tmp-89abcdef").mkdir()  # looks alike: not listed
    manifest["pending"] = [".lambert_plane.tmp-0123abcd"]
    (out / MANIFEST_NAME).write_text(json.dumps(manifest))
    _report(out)
    assert not (out / ".lambert_plane.tmp-0123abcd").exists()
    assert (out / ".lambert_plane.tmp-89abcdef").is_dir()


def test06_a_corrupt_manifest_is_refused(tmp_path, stand_in):
    out = tmp_path / "r"
    out.mkdir()
    (out / MANIFEST_NAME).write_text("{not json")
    with pytest.raises(folder_mod.OutputPathError, match="is not a report manifest"):
        _report(out)
    assert (out / MANIFEST_NAME).read_text() == "{not json"


def test07_an_interrupted_first_run_leaves_nothing(tmp_path, stand_in, monkeypatch):
    def stop(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(pipeline_tasks, "compare_scaled_scene", stop)
    out = tmp_path / "r"
    with pytest.raises(KeyboardInterrupt):
        _report(out)
    assert list(out.iterdir()) == []


_NAMES = st.sampled_from(
    [
        "index.html",
        "summary.csv",
        "a.txt",
        "lambert_plane",
        "images",
        ".x.tmp-00000000",
        ".lambert_plane.tmp-deadbeef",
        "meshes",
        "notes.md",
        "comparison.json",
        "scene.toml",
        "source.xml",
        MANIFEST_NAME + ".bak",
    ]
)


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    paths=st.lists(st.lists(_NAMES, min_size=1, max_size=3), min_size=1, max_size=8),
    force=st.booleans(),
)
# found by the property: a folder in the way refused the run after the same
# scene folder's summary.csv had been carried into the staged folder, then lost
@example(
    paths=[["lambert_plane", "index.html", "index.html"], ["lambert_plane", "summary.csv"]],
    force=False,
)
def test08_property_no_users_file_changes(tmp_path_factory, stand_in, paths, force):
    """Random user files (names a report uses among them): the report either
    refuses (ForeignFileError, naming a file) or runs; every user file not
    named by a forced overwrite survives byte for byte."""
    out = tmp_path_factory.mktemp("user")
    for i, parts in enumerate(paths):
        p = out.joinpath(*parts)
        if any(q.is_file() for q in [p, *p.parents] if q != out and q.is_relative_to(out)):
            continue
        if p.is_dir():
            continue
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(f"user file {i}".encode())
    before = _digest(out)
    try:
        _report(out, force=force)
    except ForeignFileError as exc:
        assert str(out) in str(exc)
        assert not force or "is in the way" in str(exc)
        assert _digest(out) == before
        return
    after = _digest(out)
    written = set(json.loads((out / MANIFEST_NAME).read_text())["files"])
    for rel, digest in before.items():
        if force and rel in written:
            continue  # a file the report writes, replaced by --force
        assert after.get(rel) == digest, rel
    assert os.path.isfile(out / "index.html")


def test09_the_command_line_refuses_with_exit_2_and_force_replaces(tmp_path, stand_in, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "summary.csv").write_text("my table")
    argv = ["report", str(PLANE), "--out", str(out), "--quiet", "--no-cache", "--quality", "tiny"]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {out / 'summary.csv'}: exists and was not written by a report")
    assert err.count("\n") == 1 and (out / "summary.csv").read_text() == "my table"
    assert cli.main(argv + ["--force"]) == 0
    assert (out / "summary.csv").read_text() == "index"
