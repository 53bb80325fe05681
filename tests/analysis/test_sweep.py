"""Sweeps (compare.analysis.sweep): parsing ``--set`` (finite numbers, a bounded
COUNT, the specific ``--log`` message: issue 10, classes 8 and 9), the step
keys from the attribution registry, the sweep's memory estimate, and sweeps
of two fields (a grid: rows, CSV, heatmaps, the executor's tasks).
(The one-field sweep's rows and plot are tested in tests/analysis/test_comparison.py.)"""

from __future__ import annotations

import re
import time

import pytest

from compare import cli
from compare.analysis import sweep
from compare.analysis.attribution import STEPS, Attribution
from compare.analysis.sweep import MAX_POINTS, parse_sweep, sweep_estimate, sweep_values
from compare.pipeline import run_sweep, tasks as pipeline_tasks
from compare.scene import SceneError

from tests.conftest import SCENES

PLANE = SCENES / "lambert_plane.toml"


def test01_step_keys_are_the_registrys():
    assert sweep.STEP_KEYS == tuple(s.key for s in STEPS)
    assert sweep.STEP_KEYS == (
        "model",
        "environment",
        "area",
        "indirect",
        "transparency",
        "material",
        "spectra",
        "ambient",
    )


@pytest.mark.parametrize(
    "text, values",
    [
        ("camera.fov=30:40:3", (30.0, 35.0, 40.0)),
        ("materials.m.shininess=5,50,500", (5.0, 50.0, 500.0)),
        ("lights[0].shape.size = 0.2 : 2.0 : 2", (0.2, 2.0)),
        ("x=1e-3,-2", (1e-3, -2.0)),
        (f"x=0:1:{MAX_POINTS}", None),
    ],
)
def test02_valid(text, values):
    spec = parse_sweep(text)
    if values is not None:
        assert spec.values == pytest.approx(values)
    else:
        assert len(spec.values) == MAX_POINTS


def test03_log_spacing():
    assert parse_sweep("x=1:100:3", log=True).values == pytest.approx((1.0, 10.0, 100.0))
    assert parse_sweep("x=1,10", log=True).values == (1.0, 10.0)


@pytest.mark.parametrize(
    "text, message",
    [
        # class 8: every number finite
        ("x=nan:1:2", "--set: START: found 'nan', expected a finite number"),
        ("x=0:inf:2", "--set: STOP: found 'inf', expected a finite number"),
        ("x=-inf:1:2", "--set: START: found '-inf', expected a finite number"),
        ("x=1,nan,3", "--set: value 2: found 'nan', expected a finite number"),
        ("x=inf", "--set: value 1: found 'inf', expected a finite number"),
        ("x=a:1:2", "--set: START: found 'a', expected a number"),
        ("x=1,b", "--set: value 2: found 'b', expected a number"),
        # COUNT bounded
        (
            "x=0:0.5:1000000000",
            f"--set: COUNT: found 1000000000, expected an integer from 2 to {MAX_POINTS}",
        ),
        (
            f"x=0:1:{MAX_POINTS + 1}",
            f"--set: COUNT: found {MAX_POINTS + 1}, expected an integer from 2",
        ),
        ("x=0:1:1", "--set: COUNT: found 1, expected an integer from 2"),
        ("x=0:1:-5", "--set: COUNT: found -5, expected an integer from 2"),
        ("x=0:1:2.5", "--set: COUNT: found '2.5', expected an integer from 2"),
        ("x=0:1:1e9", "--set: COUNT: found '1e9', expected an integer from 2"),
        (
            "x=" + ",".join(["1"] * (MAX_POINTS + 1)),
            f"--set: found {MAX_POINTS + 1} values, expected at most",
        ),
        # the forms
        ("x", "--set: found 'x', expected FIELD=START:STOP:COUNT or FIELD=V1,V2,..."),
        ("x=1:2", "expected START:STOP:COUNT (numbers, COUNT >= 2)"),
        ("x=1:2:3:4", "expected START:STOP:COUNT"),
        ("x=", "expected START:STOP:COUNT"),
        ("x=1,,2", "expected START:STOP:COUNT"),
        ("1x=1:2:3", "is not a field path"),
    ],
)
def test04_refused_with_one_line_naming_set(text, message):
    with pytest.raises(ValueError) as err:
        parse_sweep(text)
    assert message in str(err.value) and str(err.value).startswith("--set: ")
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(
    "text, message",
    [
        (
            "x=0:1:3",
            "--set: --log needs START and STOP > 0 (geometric spacing), found START 0 and STOP 1",
        ),
        (
            "x=1:-1:3",
            "--set: --log needs START and STOP > 0 (geometric spacing), found START 1 and STOP -1",
        ),
        ("x=0,1", "--set: --log needs every value > 0 (a logarithmic axis), found 0"),
    ],
)
def test05_log_message_is_the_specific_one(text, message):
    """Class 9: ``--log`` with START <= 0 says so, not the generic range message."""
    with pytest.raises(ValueError) as err:
        parse_sweep(text, log=True)
    assert str(err.value) == message
    assert "START:STOP:COUNT" not in str(err.value)


def test06_huge_count_is_refused_before_any_value_is_made(monkeypatch):
    def must_not_run(*a, **k):
        raise AssertionError("values were made for a COUNT out of range")

    monkeypatch.setattr(sweep, "sweep_values", must_not_run)
    monkeypatch.setattr(sweep.np, "linspace", must_not_run)
    start = time.perf_counter()
    for text in ("x=0:0.5:1000000000", "x=0:0.5:" + "9" * 400):
        with pytest.raises(ValueError, match="COUNT"):
            parse_sweep(text)
    assert time.perf_counter() - start < 0.1


def test07_sweep_values_direct():
    assert sweep_values(1, 2, 2) == (1.0, 2.0)
    with pytest.raises(ValueError, match="COUNT must be from 2 to"):
        sweep_values(0, 1, 10**9)
    with pytest.raises(ValueError, match="finite"):
        sweep_values(float("nan"), 1, 2)
    with pytest.raises(ValueError, match="--log needs START and STOP > 0"):
        sweep_values(0, 1, 2, log=True)


@pytest.mark.parametrize(
    "argv, message",
    [
        (
            ["sweep", PLANE, "--set", "x=nan:1:2"],
            "error: --set: START: found 'nan', expected a finite number\n",
        ),
        (
            ["sweep", PLANE, "--set", "camera.fov=0:40:3", "--log"],
            "error: --set: --log needs START and STOP > 0 (geometric spacing), found START 0 and STOP 40\n",
        ),
        (
            ["sweep", PLANE, "--set", "camera.fov=30:40:1000000000"],
            f"error: --set: COUNT: found 1000000000, expected an integer from 2 to {MAX_POINTS} "
            "(each value is a full comparison)\n",
        ),
    ],
)
def test08_cli_exit_2_one_line(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main([str(a) for a in argv]) == 2
    captured = capsys.readouterr()
    assert captured.err == message and not captured.out
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------
# The memory estimate of a sweep
# ----------------------------------------------------------------------------


def test09_estimate_reads_the_smallest_and_largest_values_only(monkeypatch):
    from compare.analysis import budget

    seen = []
    real = budget.estimate_comparison_bytes

    def spy(scene, quality):
        seen.append(scene.camera.width)
        return real(scene, quality)

    monkeypatch.setattr(budget, "estimate_comparison_bytes", spy)
    spec = parse_sweep("camera.width=8:4096:1000")
    e = sweep_estimate(PLANE, spec)
    assert sorted(seen) == [8, 4096]
    assert e.subject.startswith(
        "1000 values of camera.width, at most at camera.width = 4096: 4096 x 96 at 64 spp"
    )
    assert (
        e.total
        == real(
            sweep.point_scene(sweep.read_sweep_document(PLANE), PLANE, "camera.width", 4096),
            "preview",
        ).total
    )


def test10_estimate_names_a_value_the_scene_refuses():
    with pytest.raises(SceneError, match=r"with camera\.width = 20000: camera\.width: "):
        sweep_estimate(PLANE, parse_sweep("camera.width=8:20000:2"))
    with pytest.raises(SceneError, match="no such field"):
        sweep_estimate(PLANE, parse_sweep("camera.nothing=1:2:2"))


def test11_estimate_of_a_missing_file_is_a_scene_error(tmp_path):
    with pytest.raises(SceneError):
        sweep_estimate(tmp_path / "missing.toml", parse_sweep("camera.fov=30:40:2"))


# ----------------------------------------------------------------------------
# Sweeps of two fields: the grid, its points as plain tasks, CSV, heatmaps
# ----------------------------------------------------------------------------

SOFT = SCENES / "soft_shadows.toml"
SIZE, SHINE = "lights[0].shape.size", "materials.ball.shininess"
#: 40 is the scene file's own shininess: the rows at 40 are the one-field sweep's.
GRID_SPECS = (parse_sweep(f"{SIZE}=0.4,1.6"), parse_sweep(f"{SHINE}=40,500", log=True))
GRID = [
    ((SIZE, 0.4), (SHINE, 40.0)),
    ((SIZE, 0.4), (SHINE, 500.0)),
    ((SIZE, 1.6), (SHINE, 40.0)),
    ((SIZE, 1.6), (SHINE, 500.0)),
]


@pytest.fixture(scope="module")
def grid(tmp_path_factory):
    """(result of the 2 x 2 sweep, its cache) at quality tiny."""
    from compare.render.cache import Cache

    cache = Cache(tmp_path_factory.mktemp("sweep-cache"))
    return run_sweep(SOFT, GRID_SPECS, quality="tiny", cache=cache), cache


def _numbers(row, drop):
    return {k: v for k, v in row.items() if k not in drop}


def test12_grid_order_first_field_slowest():
    assert sweep.sweep_grid(GRID_SPECS) == GRID
    assert sweep.sweep_grid(GRID_SPECS[0]) == [((SIZE, 0.4),), ((SIZE, 1.6),)]


def test13_grid_rows_in_order_with_their_assignments(grid):
    result, _ = grid
    assert result.fields == (SIZE, SHINE) and result.field == SIZE
    assert result.values == ((0.4, 1.6), (40.0, 500.0)) and result.shape == (2, 2)
    assert len(result.rows) == 4
    assert [tuple((f, r[f]) for f in result.fields) for r in result.rows] == GRID
    keys = set(result.rows[0])
    assert {f"{k}_{m}" for k in sweep.STEP_KEYS for m in ("rmse", "energy")} <= keys
    assert {"total_rmse", "total_energy", "rmse", "energy_ratio", "largest_step"} <= keys
    # the largest effect's signed share of the error and what its modelling would
    # remove of the total MSE; no column that reads as the old share of step MSE
    assert {"largest_step_share_of_error", "largest_step_reduction", "criterion"} <= keys
    assert "largest_step_share" not in keys
    for r in result.rows:
        assert r["criterion"] == Attribution.criterion
        if r["largest_step_reduction"] is not None:
            assert 0.0 < r["largest_step_reduction"] <= 1.0
            assert isinstance(r["largest_step_share_of_error"], float)
    assert "value" not in keys
    # a larger light: more soft-shadow error at either shininess
    assert result.rows[2]["area_rmse"] > result.rows[0]["area_rmse"]
    assert result.rows[3]["area_rmse"] > result.rows[1]["area_rmse"]


def test14_rows_are_run_task_of_the_points_pickled_task(grid):
    """Each row is exactly :func:`compare.pipeline.run_task` of the point's
    task (a fresh process's worth of inputs: pickled and unpickled); the row
    is plain and picklable."""
    import pickle

    from compare.pipeline import run_task, scene_task

    result, _ = grid
    document = sweep.read_sweep_document(SOFT)
    for assignments, row in zip(GRID[:2], result.rows[:2]):
        scene = sweep.point_scene_at(document, SOFT, assignments)
        task = pickle.loads(
            pickle.dumps(scene_task(scene, "tiny", assignments=assignments, keep="row"))
        )
        direct = run_task(task=task).value
        assert direct == row
        assert pickle.loads(pickle.dumps(direct)) == direct
        assert all(type(v) in (str, int, float, type(None)) for v in direct.values())
    assert document.data == sweep.read_sweep_document(SOFT).data  # not changed


def test15_grid_matches_the_one_field_sweep_at_the_files_value(grid):
    result, cache = grid
    line = run_sweep(SOFT, GRID_SPECS[0], quality="tiny", cache=cache)
    assert line.fields == (SIZE,) and line.values == ((0.4, 1.6),)
    assert [r["value"] for r in line.rows] == [0.4, 1.6]
    assert [r[SIZE] for r in line.rows] == [0.4, 1.6]
    at_40 = [r for r in result.rows if r[SHINE] == 40.0]
    assert [_numbers(r, {SHINE}) for r in at_40] == [_numbers(r, {"value"}) for r in line.rows]


def test16_csv_has_every_point(grid, tmp_path):
    import csv

    result, _ = grid
    out = result.to_csv(tmp_path / "grid.csv")
    rows = list(csv.reader(out.open(newline="")))
    head, data = rows[0], rows[1:]
    assert head[:2] == [SIZE, SHINE] and len(data) == 4
    assert "largest_step" not in head and "validation" not in head and "value" not in head
    assert {"total_rmse", "area_rmse", "ambient_energy", "rmse"} <= set(head)
    assert {"largest_step_share_of_error", "largest_step_reduction"} <= set(head)
    assert "criterion" not in head  # words, not a number
    for line, row in zip(data, result.rows):
        assert [float(x) for x in line[:2]] == [row[SIZE], row[SHINE]]
        i = head.index("total_rmse")
        assert float(line[i]) == row["total_rmse"]  # written exactly
    assert [p.name for p in tmp_path.iterdir()] == ["grid.csv"]  # no temporary left


def test17_one_field_csv(tmp_path):
    from compare.analysis.sweep import SweepResult

    rows = (
        {"value": 1.0, "camera.fov": 1.0, "total_rmse": 0.5, "flip": None, "largest_step": "x"},
        {"value": 2.0, "camera.fov": 2.0, "total_rmse": 0.25, "flip": 0.1, "largest_step": "y"},
    )
    out = SweepResult("s", "camera.fov", rows).to_csv(tmp_path / "line.csv")
    assert out.read_text() == "camera.fov,total_rmse,flip\n1.0,0.5,\n2.0,0.25,0.1\n"


def test18_heatmaps_one_panel_per_step_and_the_total(grid, tmp_path):
    from PIL import Image

    from compare.report.plots import plot_sweep_heatmaps

    result, _ = grid
    out = plot_sweep_heatmaps(result, tmp_path / "grid.png")
    assert out == tmp_path / "grid.png" and out.stat().st_size > 5000
    with Image.open(out) as im:
        meta = dict(im.text)
    assert meta["lc.plot"] == "sweep_heatmaps"
    assert meta["lc.panels"] == str(len(STEPS) + 1)
    assert meta["lc.fields"] == f"{SIZE}, {SHINE}" and meta["lc.shape"] == "2 x 2"
    line = sweep.SweepResult("s", SIZE, ({"value": 1.0, SIZE: 1.0},))
    with pytest.raises(ValueError, match="two fields"):
        plot_sweep_heatmaps(line, tmp_path / "line.png")


def test19_text_table_of_a_grid(grid):
    from compare.report.tables import format_sweep, format_sweep_grid

    result, _ = grid
    text = format_sweep_grid(result)
    lines = text.splitlines()
    assert SIZE in lines[1] and SHINE in lines[1] and "total" in lines[1]
    body = [l for l in lines[3:] if l.strip()]
    assert len(body) == 4 and body[1].split()[:2] == ["0.4", "500"]
    one = sweep.SweepResult(
        "s",
        SIZE,
        tuple(
            {"value": v, SIZE: v, "total_rmse": 0.1, **{f"{k}_rmse": 0.0 for k in sweep.STEP_KEYS}}
            for v in (1.0, 2.0)
        ),
    )
    assert format_sweep_grid(one) == format_sweep(one)


def test20_executor_gets_the_grids_tasks_in_order(grid):
    """The sweep's points reach the executor as the pipeline's tasks, one per
    point in grid order, each the point's scene scaled once and its fields;
    the rows come back in input order whatever order the tasks ran in."""
    from compare.pipeline import Outcome, SerialExecutor, TaskResult, run_task

    result, cache = grid
    calls = []

    class Reversed(SerialExecutor):
        """Runs the tasks last to first, returns the outcomes in input order."""

        def map(self, fn, items, labels, *, log=None, on_result=None, order=None, prepare=None):
            calls.append((fn, [it["task"] for it in items], list(labels)))
            out = [None] * len(items)
            for i in reversed(range(len(items))):
                out[i] = Outcome(labels[i], TaskResult({"echo": items[i]["task"].assignments}))
                on_result(i, out[i])
            return out

    out = run_sweep(SOFT, GRID_SPECS, quality="tiny", cache=cache, executor=Reversed())
    assert len(calls) == 1
    fn, tasks, labels = calls[0]
    assert fn is run_task
    assert [t.assignments for t in tasks] == GRID and {t.keep for t in tasks} == {"row"}
    assert {t.quality.name for t in tasks} == {"tiny"}
    assert [t.scene.camera.width for t in tasks] == [32] * 4  # scaled on the client
    assert labels == [f"soft_shadows: {SIZE} = {a[0][1]:g}, {SHINE} = {a[1][1]:g}" for a in GRID]
    assert [r["echo"] for r in out.rows] == GRID  # the input order kept


def test20b_failures_are_raised_once_every_point_finished(grid):
    """The serial executor gives the grid's rows; a failed point raises
    TaskFailed naming it."""
    from compare.pipeline import Outcome, SerialExecutor, TaskFailed

    result, cache = grid
    lines = []
    served = run_sweep(
        SOFT, GRID_SPECS, quality="tiny", cache=cache, executor=SerialExecutor(), log=lines.append
    )
    assert served.rows == result.rows and lines

    class OneFails(SerialExecutor):
        def map(self, fn, items, labels, *, log=None, on_result=None, order=None, prepare=None):
            return [
                Outcome(label, error=ValueError("boom")) if i == 2 else Outcome(label, {})
                for i, label in enumerate(labels)
            ]

    label = f"soft_shadows: {SIZE} = 1.6, {SHINE} = 40"
    with pytest.raises(TaskFailed, match=re.escape(f"{label}: ValueError: boom")):
        run_sweep(SOFT, GRID_SPECS, quality="tiny", cache=cache, executor=OneFails())


@pytest.mark.parametrize(
    "specs, message",
    [
        (
            GRID_SPECS + (parse_sweep("camera.fov=30,40"),),
            f"--set: found 3 fields ({SIZE}, {SHINE}, camera.fov), expected 1 or 2",
        ),
        ((), "--set: found 0 fields, expected 1 or 2"),
        ((GRID_SPECS[0], GRID_SPECS[0]), f"--set: found {SIZE} twice"),
        (
            (parse_sweep("camera.fov=1:2:100"), parse_sweep("camera.width=8:64:11")),
            "--set: found a grid of 100 x 11 = 1100 points, expected at most 1000",
        ),
    ],
)
def test21_specs_refused(specs, message, monkeypatch):
    def must_not_run(*a, **k):
        raise AssertionError("a point was compared")

    monkeypatch.setattr(pipeline_tasks, "compare_scaled_scene", must_not_run)
    for call in (
        lambda: run_sweep(SOFT, specs, quality="tiny"),
        lambda: sweep_estimate(SOFT, specs),
        lambda: sweep.sweep_grid(specs),
    ):
        with pytest.raises(ValueError) as err:
            call()
        assert str(err.value).startswith(message) and "\n" not in str(err.value)


def test22_a_refused_point_names_fields_and_values_before_any_rendering(monkeypatch):
    def must_not_run(*a, **k):
        raise AssertionError("a point was compared before the grid was validated")

    monkeypatch.setattr(pipeline_tasks, "compare_scaled_scene", must_not_run)
    specs = (GRID_SPECS[0], parse_sweep(f"{SHINE}=40,-1"))
    with pytest.raises(
        SceneError,
        match=r"with lights\[0\]\.shape\.size = 0\.4, "
        r"materials\.ball\.shininess = -1: ",
    ):
        run_sweep(SOFT, specs, quality="tiny")
    with pytest.raises(SceneError, match=r"materials\.ball\.nothing: no such field"):
        run_sweep(SOFT, (GRID_SPECS[0], parse_sweep("materials.ball.nothing=1,2")))
    with pytest.raises(SceneError, match=r"with camera\.width = 20000: camera\.width: "):
        run_sweep(PLANE, parse_sweep("camera.width=8,20000"))


def test23_estimate_of_a_grid_reads_its_corners(monkeypatch):
    from compare.analysis import budget

    seen = []
    real = budget.estimate_comparison_bytes

    def spy(scene, quality):
        seen.append((scene.camera.width, scene.render.spp))
        return real(scene, quality)

    monkeypatch.setattr(budget, "estimate_comparison_bytes", spy)
    specs = (parse_sweep("camera.width=8,2048,4096"), parse_sweep("render.spp=2:256:3"))
    e = sweep_estimate(PLANE, specs)
    assert sorted(seen) == [(8, 2), (8, 256), (4096, 2), (4096, 256)]
    assert e.subject.startswith(
        "9 points (3 x 3) of camera.width and render.spp, at most at "
        "camera.width = 4096, render.spp = 256: 4096 x 96 at 256 spp"
    )
    worst = sweep.point_scene_at(
        sweep.read_sweep_document(PLANE), PLANE, (("camera.width", 4096), ("render.spp", 256))
    )
    assert e.total == real(worst, "preview").total
