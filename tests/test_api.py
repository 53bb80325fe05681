"""compare.api: the public names are the project's own objects, the sweep wrapper
builds the specs it should, and ``import compare.api`` stays light."""

import json
import math
import subprocess
import sys

import pytest

import compare.api as lc
from compare.analysis.sweep import MAX_POINTS, SweepSpec

from tests.conftest import ROOT, SCENES

PUBLIC = ("load_scene", "compare_scene", "sweep", "sweep_specs", "build_report", "QUALITIES")


def test01_names_are_the_real_objects():
    import compare.analysis.comparison
    import compare.analysis.quality
    import compare.analysis.sweep
    import compare.pipeline
    import compare.report.build
    import compare.scene

    assert set(lc.__all__) == set(PUBLIC)
    assert lc.load_scene is compare.scene.load_scene
    assert lc.compare_scene is compare.analysis.comparison.compare_scene
    assert lc.build_report is compare.pipeline.build_report
    assert lc.QUALITIES is compare.analysis.quality.QUALITIES
    assert lc.QUALITIES is compare.analysis.comparison.QUALITIES
    assert {"preview", "final", "tiny"} <= set(lc.QUALITIES)
    from compare.api import build_report, compare_scene, load_scene, QUALITIES, sweep  # noqa: F401

    assert compare_scene is compare.analysis.comparison.compare_scene
    assert set(PUBLIC) <= set(dir(lc))
    for name in PUBLIC:
        obj = getattr(lc, name)
        if callable(obj):
            assert obj.__doc__ and obj.__doc__.strip(), name


def test02_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        lc.nope  # noqa: B018
    assert not hasattr(lc, "run_sweep")


def test03_module_doc_is_a_guide_with_an_example_each():
    doc = lc.__doc__
    for example in (
        "lc.load_scene(",
        "lc.compare_scene(",
        "lc.sweep(",
        "lc.build_report(",
        "lc.QUALITIES[",
        "import compare.api as lc",
    ):
        assert example in doc, example


def test04_import_is_light():
    """A fresh interpreter: ``import compare.api`` loads neither Mitsuba nor
    Dr.Jit nor the numerical stack (numpy, pandas, the comparison); the
    first access of a re-exported name still imports no Mitsuba."""
    code = (
        "import json, sys, time\n"
        "t = time.perf_counter()\n"
        "import compare.api as lc\n"
        "seconds = time.perf_counter() - t\n"
        "heavy = ('mitsuba', 'drjit', 'numpy', 'pandas', 'scipy', 'colour', 'PIL', 'jinja2',\n"
        "         'compare.scene', 'compare.analysis.comparison', 'compare.report.build')\n"
        "at_import = [m for m in heavy if m in sys.modules]\n"
        "lc.compare_scene, lc.QUALITIES\n"
        "after = [m for m in ('mitsuba', 'drjit') if m in sys.modules]\n"
        "print(json.dumps({'seconds': seconds, 'at_import': at_import, 'after': after}))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    info = json.loads(out.stdout.strip().splitlines()[-1])
    assert info["at_import"] == [], info
    assert info["after"] == [], info
    assert info["seconds"] < 1.0, info


# ----------------------------------------------------------------------------
# sweep_specs: what the wrapper builds


def test05_specs_from_a_mapping():
    assert lc.sweep_specs({"materials.ball.shininess": [5, 50, 500]}) == [
        SweepSpec("materials.ball.shininess", (5.0, 50.0, 500.0))
    ]
    specs = lc.sweep_specs(
        {"materials.ball.shininess": "5,50", "lights[0].shape.size": "0.5:1.5:3"}
    )
    assert specs == [
        SweepSpec("materials.ball.shininess", (5.0, 50.0)),
        SweepSpec("lights[0].shape.size", (0.5, 1.0, 1.5)),
    ]
    import numpy as np

    (spec,) = lc.sweep_specs({"camera.fov": np.linspace(30, 50, 3)})
    assert spec.values == (30.0, 40.0, 50.0) and all(type(v) is float for v in spec.values)


def test06_specs_from_strings_and_specs():
    assert lc.sweep_specs("lights[0].shape.size=0.2:2.0:3") == [
        SweepSpec("lights[0].shape.size", (0.2, 1.1, 2.0))
    ]
    ready = SweepSpec("camera.fov", (30.0, 40.0))
    assert lc.sweep_specs(ready, "materials.ball.ks=0.1,0.2") == [
        ready,
        SweepSpec("materials.ball.ks", (0.1, 0.2)),
    ]
    (geo,) = lc.sweep_specs({"materials.ball.shininess": "1:100:3"}, geometric=True)
    assert geo.values == pytest.approx((1.0, 10.0, 100.0))


@pytest.mark.parametrize(
    "specs, error, match",
    [
        ((), ValueError, "one or two fields"),
        (
            ({"a.b": [1, 2], "c.d": [1, 2], "e.f": [1, 2]},),
            ValueError,
            "one or two fields to sweep, found 3",
        ),
        (({"camera.fov": [30, 40]}, "camera.fov=1,2"), ValueError, "camera.fov is given twice"),
        (({"camera.fov": [30, math.inf]},), ValueError, "finite"),
        (({"camera.fov": [30, True]},), TypeError, "must be a number, found True"),
        (({"camera.fov": ["30"]},), TypeError, "must be a number"),
        (({"camera.fov": 30},), TypeError, "expected a list of numbers"),
        (({"camera.fov": []},), ValueError, "no values"),
        (({"camera..fov": [1, 2]},), ValueError, "not a field path"),
        (({"camera.fov": "1:2:1"},), ValueError, "COUNT"),
        (({"camera.fov": [1.0] * (MAX_POINTS + 1)},), ValueError, "at most"),
        (({"camera.fov": "0:2:3"},), ValueError, "START and STOP > 0"),
        (([("camera.fov", [1, 2])],), TypeError, "found list"),
    ],
)
def test07_bad_specs_name_the_problem(specs, error, match):
    geometric = specs == ({"camera.fov": "0:2:3"},)
    with pytest.raises(error, match=match) as info:
        lc.sweep_specs(*specs, geometric=geometric)
    assert str(info.value).startswith("sweep: ")
    assert "--set" not in str(info.value)


def test08_sweep_passes_the_specs_and_options_to_run_sweep(monkeypatch):
    import compare.pipeline as sweep_module

    calls = []

    def fake_run_sweep(path, specs, **kw):
        calls.append((path, specs, kw))
        return "result"

    monkeypatch.setattr(sweep_module, "run_sweep", fake_run_sweep)
    log, cache = (lambda msg: None), object()
    assert (
        lc.sweep(
            "scenes/x.toml",
            {"materials.ball.shininess": [5, 50, 500]},
            quality="preview",
            cache=cache,
            log=log,
        )
        == "result"
    )
    path, specs, kw = calls[-1]
    assert path == "scenes/x.toml"
    assert specs == SweepSpec("materials.ball.shininess", (5.0, 50.0, 500.0))  # one spec, as is
    assert kw == {
        "quality": "preview",
        "cache": cache,
        "log": log,
        "options": None,
        "executor": None,
        "shared_cache": False,
    }

    lc.sweep(
        SCENES / "soft_shadows.toml",
        {"materials.ball.shininess": [5, 50]},
        "lights[0].shape.size=0.5:1.5:2",
        quality="tiny",
    )
    path, specs, kw = calls[-1]
    assert path == SCENES / "soft_shadows.toml" and kw["quality"] == "tiny"
    assert list(specs) == [
        SweepSpec("materials.ball.shininess", (5.0, 50.0)),
        SweepSpec("lights[0].shape.size", (0.5, 1.5)),
    ]


def test09_sweep_wants_a_path():
    scene = lc.load_scene(SCENES / "lambert_plane.toml")
    with pytest.raises(TypeError, match="scene.path"):
        lc.sweep(scene, {"camera.fov": [30, 40]})


def test10_a_real_tiny_sweep(tmp_path):
    from compare.render.cache import Cache

    result = lc.sweep(
        SCENES / "lambert_sphere.toml",
        {"materials.orange.kd": [0.2, 0.5]},
        quality="tiny",
        cache=Cache(tmp_path),
    )
    assert result.field == "materials.orange.kd"
    assert [row["value"] for row in result.rows] == [0.2, 0.5]
    assert all(math.isfinite(row["total_rmse"]) for row in result.rows)


# ----------------------------------------------------------------------------
# Arguments checked at the door (issue "Hostile input, round 2", class 8)

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import example as hypothesis_example  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_BAD_QUALITY = st.one_of(
    st.none(),
    st.integers(),
    st.floats(),
    st.text(max_size=8).filter(lambda t: t not in ("preview", "final", "tiny")),
    st.lists(st.integers(), max_size=2),
)
_BAD_CACHE = st.one_of(
    st.text(max_size=8),
    st.integers(),
    st.floats(),
    st.just(object()),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)
_BAD_LOG = st.one_of(st.text(min_size=1, max_size=8), st.integers(), st.just(3.5))


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    which=st.sampled_from(["compare_scene", "build_report", "sweep"]),
    quality=st.one_of(st.just("tiny"), _BAD_QUALITY),
    cache=st.one_of(st.none(), _BAD_CACHE),
    log=st.one_of(st.none(), _BAD_LOG),
)
@hypothesis_example(which="compare_scene", quality="tiny", cache=None, log="x")
@hypothesis_example(which="build_report", quality="tiny", cache=None, log=3)
@hypothesis_example(which="sweep", quality="tiny", cache="cache/", log=None)
@hypothesis_example(which="compare_scene", quality="ultra", cache=None, log=None)
def test09_property_bad_arguments_are_value_or_type_errors(
    which, quality, cache, log, monkeypatch, tmp_path
):
    """Any wrong quality, cache or log: ValueError or TypeError naming the
    argument, before any work (the comparison is a stand-in that fails)."""
    from compare.pipeline import tasks as pipeline_tasks

    if quality == "tiny" and cache is None and log is None:
        return  # all valid: nothing to test here
    monkeypatch.setattr(
        pipeline_tasks, "compare_scaled_scene", lambda *a, **k: pytest.fail("work started")
    )
    monkeypatch.setattr(
        "compare.analysis.comparison.compare_scaled_scene",
        lambda *a, **k: pytest.fail("work started"),
    )
    path = SCENES / "lambert_plane.toml"
    call = {
        "compare_scene": lambda: lc.compare_scene(path, quality=quality, cache=cache, log=log),
        "build_report": lambda: lc.build_report(
            [path], out_dir=tmp_path / "r", quality=quality, cache=cache, log=log
        ),
        "sweep": lambda: lc.sweep(path, "camera.fov=30,40", quality=quality, cache=cache, log=log),
    }[which]
    with pytest.raises((ValueError, TypeError)) as info:
        call()
    assert any(word in str(info.value) for word in ("quality", "cache", "log")), info.value
    assert not (tmp_path / "r").exists()
