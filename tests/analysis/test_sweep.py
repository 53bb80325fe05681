"""Sweeps (compare.analysis.sweep): parsing ``--set`` (finite numbers, a bounded
COUNT, the specific ``--log`` message: issue 10, classes 8 and 9), the step
keys from the attribution registry, and the sweep's memory estimate.
(The sweep's rows and plot are tested in tests/analysis/test_comparison.py.)"""

from __future__ import annotations

import time

import pytest

from compare import cli
from compare.analysis import sweep
from compare.analysis.attribution import STEPS
from compare.analysis.sweep import MAX_POINTS, parse_sweep, sweep_estimate, sweep_values
from compare.scene import SceneError

from tests.conftest import SCENES

PLANE = SCENES / "lambert_plane.toml"


def test01_step_keys_are_the_registrys():
    assert sweep.STEP_KEYS == tuple(s.key for s in STEPS)
    assert sweep.STEP_KEYS == ("model", "area", "indirect", "transparency", "material", "spectra",
                               "ambient")


@pytest.mark.parametrize("text, values", [
    ("camera.fov=30:40:3", (30.0, 35.0, 40.0)),
    ("materials.m.shininess=5,50,500", (5.0, 50.0, 500.0)),
    ("lights[0].shape.size = 0.2 : 2.0 : 2", (0.2, 2.0)),
    ("x=1e-3,-2", (1e-3, -2.0)),
    (f"x=0:1:{MAX_POINTS}", None),
])
def test02_valid(text, values):
    spec = parse_sweep(text)
    if values is not None:
        assert spec.values == pytest.approx(values)
    else:
        assert len(spec.values) == MAX_POINTS


def test03_log_spacing():
    assert parse_sweep("x=1:100:3", log=True).values == pytest.approx((1.0, 10.0, 100.0))
    assert parse_sweep("x=1,10", log=True).values == (1.0, 10.0)


@pytest.mark.parametrize("text, message", [
    # class 8: every number finite
    ("x=nan:1:2", "--set: START: found 'nan', expected a finite number"),
    ("x=0:inf:2", "--set: STOP: found 'inf', expected a finite number"),
    ("x=-inf:1:2", "--set: START: found '-inf', expected a finite number"),
    ("x=1,nan,3", "--set: value 2: found 'nan', expected a finite number"),
    ("x=inf", "--set: value 1: found 'inf', expected a finite number"),
    ("x=a:1:2", "--set: START: found 'a', expected a number"),
    ("x=1,b", "--set: value 2: found 'b', expected a number"),
    # COUNT bounded
    ("x=0:0.5:1000000000", f"--set: COUNT: found 1000000000, expected an integer from 2 to {MAX_POINTS}"),
    (f"x=0:1:{MAX_POINTS + 1}", f"--set: COUNT: found {MAX_POINTS + 1}, expected an integer from 2"),
    ("x=0:1:1", "--set: COUNT: found 1, expected an integer from 2"),
    ("x=0:1:-5", "--set: COUNT: found -5, expected an integer from 2"),
    ("x=0:1:2.5", "--set: COUNT: found '2.5', expected an integer from 2"),
    ("x=0:1:1e9", "--set: COUNT: found '1e9', expected an integer from 2"),
    ("x=" + ",".join(["1"] * (MAX_POINTS + 1)), f"--set: found {MAX_POINTS + 1} values, expected at most"),
    # the forms
    ("x", "--set: found 'x', expected FIELD=START:STOP:COUNT or FIELD=V1,V2,..."),
    ("x=1:2", "expected START:STOP:COUNT (numbers, COUNT >= 2)"),
    ("x=1:2:3:4", "expected START:STOP:COUNT"),
    ("x=", "expected START:STOP:COUNT"),
    ("x=1,,2", "expected START:STOP:COUNT"),
    ("1x=1:2:3", "is not a field path"),
])
def test04_refused_with_one_line_naming_set(text, message):
    with pytest.raises(ValueError) as err:
        parse_sweep(text)
    assert message in str(err.value) and str(err.value).startswith("--set: ")
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("text, message", [
    ("x=0:1:3", "--set: --log needs START and STOP > 0 (geometric spacing), found START 0 and STOP 1"),
    ("x=1:-1:3", "--set: --log needs START and STOP > 0 (geometric spacing), found START 1 and STOP -1"),
    ("x=0,1", "--set: --log needs every value > 0 (a logarithmic axis), found 0"),
])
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


@pytest.mark.parametrize("argv, message", [
    (["sweep", PLANE, "--set", "x=nan:1:2"], "error: --set: START: found 'nan', expected a finite number\n"),
    (["sweep", PLANE, "--set", "camera.fov=0:40:3", "--log"],
     "error: --set: --log needs START and STOP > 0 (geometric spacing), found START 0 and STOP 40\n"),
    (["sweep", PLANE, "--set", "camera.fov=30:40:1000000000"],
     f"error: --set: COUNT: found 1000000000, expected an integer from 2 to {MAX_POINTS} "
     "(each value is a full comparison)\n"),
])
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
    assert e.subject.startswith("1000 values of camera.width, at most at camera.width = 4096: "
                                "4096 x 96 at 64 spp")
    assert e.total == real(sweep.point_scene(sweep._raw_scene(PLANE), PLANE, "camera.width", 4096),
                           "preview").total


def test10_estimate_names_a_value_the_scene_refuses():
    with pytest.raises(SceneError, match=r"with camera\.width = 20000: camera\.width: "):
        sweep_estimate(PLANE, parse_sweep("camera.width=8:20000:2"))
    with pytest.raises(SceneError, match="no such field"):
        sweep_estimate(PLANE, parse_sweep("camera.nothing=1:2:2"))


def test11_estimate_of_a_missing_file_is_a_scene_error(tmp_path):
    with pytest.raises(SceneError):
        sweep_estimate(tmp_path / "missing.toml", parse_sweep("camera.fov=30:40:2"))
