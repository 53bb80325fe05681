"""compare.pipeline: one road for compare, sweep and report.

The loop (:func:`run_tasks`) is tested with a stand-in comparison that
stores one render per task in the cache it is given, so that what travels
to a task and what the client's cache sees can be checked without
rendering; the end-to-end runs (a report, ``compare --shared-cache``) use
the real comparison at quality tiny.
"""

from __future__ import annotations

import pickle
import subprocess
import sys

import numpy as np
import pytest

from compare import pipeline
from compare.analysis.quality import QUALITIES, resolve_quality
from compare.pipeline import (
    SerialExecutor,
    TaskFailed,
    plan_scenes,
    run_tasks,
    tasks as pipeline_tasks,
)
from compare.render.cache import Cache, cache_key
from compare.render.passes import Render

from tests.conftest import ROOT, SCENES

PLANE, SOFT = SCENES / "lambert_plane.toml", SCENES / "soft_shadows.toml"


def _render(value: float) -> Render:
    img = np.full((4, 4, 3), value, np.float32)
    return Render(img, 4, 0, 0.0, {"renderer": "stand-in"}, img, img * img)


def _key(name: str, quality: str) -> str:
    return cache_key({"scene": name, "quality": quality})


@pytest.fixture
def stand_in(monkeypatch):
    """The comparison replaced by: look up the task's one key in the cache
    given, render (a constant image) and store it on a miss; return
    (label, hit, cache type)."""
    seen = []

    def compare_scaled_scene(scene, quality, *, cache, **kw):
        key = _key(scene.name, quality.name)
        render, hit = cache.get_or_render(key, lambda: _render(0.5))
        seen.append({"scene": scene, "cache": cache, "hit": hit})
        return {"scene": scene.name, "hit": hit, "cache": type(cache).__name__}

    monkeypatch.setattr(pipeline_tasks, "compare_scaled_scene", compare_scaled_scene)
    monkeypatch.setattr(
        pipeline_tasks.SceneTask,
        "cache_keys",
        lambda self: [_key(self.scene.name, self.quality.name)],
    )
    return seen


class Recording(SerialExecutor):
    """The serial executor, recording each item as the task receives it."""

    def __init__(self):
        self.received = []

    def map(self, fn, items, labels, **kw):
        prepare = kw.pop("prepare")

        def recorded(i, item):
            item = prepare(i, item)
            self.received.append(item)
            return item

        return super().map(fn, items, labels, prepare=recorded, **kw)


def test01_a_task_is_a_value_that_pickles():
    [task] = plan_scenes([SOFT], "tiny").tasks
    again = pickle.loads(pickle.dumps(task))
    assert again.label == "soft_shadows" and again.quality is not QUALITIES["tiny"]
    assert again.quality == QUALITIES["tiny"] and again.seed == task.scene.render.seed
    assert again.scene.camera.width == task.scene.camera.width == 32  # scaled once, on the client
    assert again.cache_keys() == task.cache_keys()


def test02_the_client_looks_up_and_stores_no_cache_travels(tmp_path, stand_in):
    cache = Cache(tmp_path / "cache")
    tasks = plan_scenes([PLANE, SOFT], "tiny").tasks
    executor = Recording()
    first = run_tasks(tasks, executor=executor, cache=cache)
    assert [o.error for o in first] == [None, None]
    assert [o.value["hit"] for o in first] == [False, False]
    assert {o.value["cache"] for o in first} == {"MemoryCache"}  # never the client's
    for item in executor.received:
        assert not any(isinstance(v, Cache) for v in item.values())
        pickle.dumps({k: v for k, v in item.items() if k != "log"})  # plain values
    assert len(cache.entries()) == 2  # stored by the client
    again = run_tasks(tasks, executor=Recording(), cache=cache)
    assert [o.value["hit"] for o in again] == [True, True]  # sent along


def test03_the_serial_road_looks_up_one_task_at_a_time(tmp_path, stand_in, monkeypatch):
    """The lookup happens as each task is handed out, so a serial run holds
    one scene's cached renders at a time."""
    cache = Cache(tmp_path / "cache")
    events = []
    real_load = cache.load
    monkeypatch.setattr(cache, "load", lambda key: events.append(("load", key)) or real_load(key))
    real = pipeline_tasks.compare_scaled_scene

    def compare(scene, quality, **kw):
        events.append(("run", scene.name))
        return real(scene, quality, **kw)

    monkeypatch.setattr(pipeline_tasks, "compare_scaled_scene", compare)
    run_tasks(plan_scenes([PLANE, SOFT], "tiny").tasks, cache=cache)
    assert [e[0] for e in events] == ["load", "run", "load", "run"]


def test04_a_shared_cache_is_read_by_the_task_itself(tmp_path, stand_in):
    cache = Cache(tmp_path / "shared")
    executor = Recording()
    out = run_tasks(
        plan_scenes([PLANE], "tiny").tasks, executor=executor, cache=cache, shared_cache=True
    )
    assert out[0].value["cache"] == "Cache" and "cached" not in executor.received[0]
    assert executor.received[0]["shared_cache"] == str(cache.folder)
    assert len(cache.entries()) == 1


def test05_a_failing_task_fails_alone_and_is_named(tmp_path, stand_in, monkeypatch):
    def compare(scene, quality, **kw):
        if scene.name == "lambert_plane":
            raise ValueError("boom")
        return {"scene": scene.name}

    monkeypatch.setattr(pipeline_tasks, "compare_scaled_scene", compare)
    out = run_tasks(plan_scenes([PLANE, SOFT], "tiny").tasks, cache=Cache(enabled=False))
    assert not out[0].ok and out[1].value == {"scene": "soft_shadows"}
    assert str(out[0].error) == f"scene 'lambert_plane' ({PLANE}) failed while comparing: boom"
    with pytest.raises(TaskFailed, match="boom"):
        pipeline.compare_scenes([PLANE, SOFT], quality="tiny", cache=Cache(enabled=False))


def test06_the_executor_gets_the_biggest_task_first(stand_in):
    orders = []

    class Order(SerialExecutor):
        def map(self, fn, items, labels, *, order=None, **kw):
            orders.append(list(order))
            return super().map(fn, items, labels, order=order, **kw)

    tasks = plan_scenes([PLANE, SOFT], "tiny").tasks
    run_tasks(tasks, executor=Order(), cache=Cache(enabled=False))
    work = [t.work for t in tasks]
    assert orders == [sorted(range(2), key=lambda i: -work[i])]


def test07_quality_is_resolved_at_the_door(tmp_path):
    assert resolve_quality("tiny") is QUALITIES["tiny"]
    assert resolve_quality(QUALITIES["final"]) is QUALITIES["final"]
    with pytest.raises(
        ValueError, match=r"quality: found 'ultra', expected one of preview, final, tiny"
    ):
        plan_scenes([tmp_path / "never-read.toml"], "ultra")
    with pytest.raises(TypeError, match="quality: found None"):
        pipeline.build_report([tmp_path / "never-read.toml"], out_dir=tmp_path / "r", quality=None)
    import compare.api as lc

    with pytest.raises(ValueError, match="quality: found 'ultra'"):
        lc.compare_scene(PLANE, quality="ultra")
    with pytest.raises(ValueError, match="quality: found 'ultra'"):
        lc.sweep(PLANE, "camera.fov=30,40", quality="ultra")


def test08_a_report_reads_and_scales_each_scene_once(tmp_path, stand_in, monkeypatch):
    """The command line's report: each scene file parsed once (warnings,
    memory estimate and tasks from the same read) and scaled once."""
    from compare import cli
    from compare.pipeline import run as pipeline_run
    from compare.pipeline import report as pipeline_report

    loads, scales = [], []
    real_load, real_scale = pipeline_run.load_scene, pipeline_tasks.scaled_scene
    monkeypatch.setattr(
        pipeline_run, "load_scene", lambda *a, **k: loads.append(a[0]) or real_load(*a, **k)
    )
    monkeypatch.setattr(
        pipeline_tasks, "scaled_scene", lambda *a: scales.append(a[0].name) or real_scale(*a)
    )
    monkeypatch.setattr(
        pipeline_report,
        "write_scene_folder",
        lambda c, folder, **kw: (folder / "index.html").write_text("page"),
    )
    monkeypatch.setattr(
        pipeline_report, "render_index", lambda comparisons, out, **kw: out / "index.html"
    )
    assert (
        cli.main(
            [
                "report",
                str(PLANE),
                str(SOFT),
                "--out",
                str(tmp_path / "r"),
                "--quiet",
                "--no-cache",
                "--quality",
                "tiny",
            ]
        )
        == 0
    )
    assert [str(p) for p in loads] == [str(PLANE), str(SOFT)]
    assert scales == ["lambert_plane", "soft_shadows"]


def test09_a_bad_scene_fails_alone_in_a_serial_report(tmp_path, stand_in, monkeypatch, capsys):
    from compare import cli
    from compare.pipeline import report as pipeline_report

    bad = tmp_path / "bad.toml"
    bad.write_text(PLANE.read_text().replace("fov = ", "fov = -"))
    written = []
    monkeypatch.setattr(
        pipeline_report, "write_scene_folder", lambda c, folder, **kw: written.append(c["scene"])
    )
    monkeypatch.setattr(
        pipeline_report, "render_index", lambda comparisons, out, **kw: out / "index.html"
    )
    assert (
        cli.main(
            [
                "report",
                str(PLANE),
                str(bad),
                "--out",
                str(tmp_path / "r"),
                "--quiet",
                "--no-cache",
                "--quality",
                "tiny",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "bad.toml" in err and "camera.fov" in err and "Traceback" not in err
    assert written == ["lambert_plane"]


@pytest.mark.slow
def test10_compare_and_sweep_honour_shared_cache(tmp_path):
    """--shared-cache means the same for compare, sweep and report: the
    task reads and fills the cache folder itself (here in this process)."""
    env = {"LIGHTING_COMPARE_CACHE": str(tmp_path / "cache")}
    for argv in (["compare", str(PLANE)], ["sweep", str(PLANE), "--set", "camera.fov=30,40"]):
        res = subprocess.run(
            [
                sys.executable,
                "-m",
                "compare",
                *argv,
                "--quality",
                "tiny",
                "--quiet",
                "--shared-cache",
            ],
            capture_output=True,
            text=True,
            cwd=ROOT,
            env={**__import__("os").environ, **env},
            timeout=600,
        )
        assert res.returncode == 0, res.stderr
    assert len(list((tmp_path / "cache").glob("*.exr"))) >= 2
