"""Memory budgets (compare.analysis.budget): the arithmetic, the limit, the
message, and one estimate against a measured peak."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest

from compare.cli import suite_paths

from compare.analysis import budget
from compare.analysis.budget import (
    GIB,
    MIB,
    BudgetError,
    Estimate,
    check_budget,
    estimate_comparison_bytes,
    estimate_render_bytes,
    estimate_report_bytes,
    estimate_scene_render,
    estimate_sweep_bytes,
    estimate_validate_bytes,
    moment_channels,
    pass_layout,
    phong_pass_channels,
)
from compare.scene import load_scene

from tests.conftest import ROOT, SCENES

SUITE = suite_paths(SCENES)


@pytest.fixture(autouse=True)
def _no_env_limit(monkeypatch):
    monkeypatch.delenv(budget.MEMORY_LIMIT_ENV, raising=False)


def _sized(scene, width, height, spp=None):
    return replace(
        scene,
        camera=replace(scene.camera, width=width, height=height),
        render=replace(scene.render, spp=spp or scene.render.spp),
    )


# ----------------------------------------------------------------------------
# Channels and passes
# ----------------------------------------------------------------------------


def test01_channels():
    assert moment_channels(0) == 9  # RGB, then m1 and m2 of XYZ
    assert phong_pass_channels(1) == 9
    assert phong_pass_channels(1, ("emitter",)) == 11
    # the comparison's pass: 6 variants, emitter (1), ka (3), visibility (2)
    assert phong_pass_channels(6, ("emitter", "ka", "visibility")) == 3 + 2 * (5 * 6 + 6 + 3)


def test02_channels_match_what_moment_returns():
    """The channel count is what Mitsuba's film really holds (a tiny Phong pass)."""
    pytest.importorskip("mitsuba")
    from compare import backend

    if not backend.current().vectorized:
        pytest.skip("the Phong renderer needs a vectorized variant")
    from compare.render.compile import compile_scene
    from compare.render.passes import run_moment
    from compare.render.phong import PhongOptions
    from compare.render.phong_integrator import PhongIntegrator

    scene = _sized(load_scene(SCENES / "soft_shadows.toml"), 8, 8, 1)
    compiled = compile_scene(scene, materials="phong", area_lights="area")
    variants = {"a": PhongOptions(), "b": PhongOptions(model="blinn")}
    integrator = PhongIntegrator.for_scene(compiled, variants, masks=("emitter", "visibility"))
    out = run_moment(compiled.mi_scene, integrator, spp=1, seed=0)
    assert out.data.shape[-1] == len(out.names) == phong_pass_channels(2, ("emitter", "visibility"))


@pytest.mark.parametrize(
    "w, h, spp",
    [
        (8, 8, 1),
        (128, 96, 128),
        (1024, 1024, 4),
        (1024, 1024, 5),
        (2048, 2048, 3),
        (4096, 4096, 2),
        (3, 7, 100000),
    ],
)
def test03_pass_layout_is_pass_plan(w, h, spp):
    from compare.render.passes import MAX_SAMPLES_PER_PASS, pass_plan

    assert budget.MAX_SAMPLES_PER_PASS == MAX_SAMPLES_PER_PASS
    plan = pass_plan(w, h, spp)
    assert pass_layout(w, h, spp) == (max(plan) * w * h, len(plan))


def test03_pass_layout_asks_pass_plan(monkeypatch):
    """The budget plans no passes of its own: it reads passes.pass_plan, whatever
    that plans (here a stand-in of 3 passes of 2 spp)."""
    from compare.render import passes

    # (imported by pass_layout when it runs: parsing --memory-limit must not load the render stage)
    monkeypatch.setattr(passes, "pass_plan", lambda w, h, spp: passes.PassPlan(2, 3, 0))
    assert pass_layout(10, 10, 6) == (200, 3)


def test04_pass_layout_of_a_huge_render_is_arithmetic():
    """No plan list: 16384^2 at 2^32 - 1 spp is 2^32 - 1 passes of one spp."""
    assert pass_layout(16384, 16384, 2**32 - 1) == (16384 * 16384, 2**32 - 1)


# ----------------------------------------------------------------------------
# Estimates
# ----------------------------------------------------------------------------


def test05_render_parts():
    one = estimate_render_bytes(100, 100, spp=1, channels=9, write=False)
    assert one.parts["render film"] == 100 * 100 * 9 * budget.FILM_BYTES
    assert one.parts["render wavefront"] == 100 * 100 * budget.SAMPLE_BYTES
    many = estimate_render_bytes(2048, 2048, spp=4, channels=9)  # four passes of 1 spp
    assert many.parts["render film"] == 2048 * 2048 * 9 * (
        budget.FILM_BYTES + budget.ACCUMULATOR_BYTES
    )
    assert many.parts["render wavefront"] == (1 << 22) * budget.SAMPLE_BYTES  # bounded per pass
    assert many.parts["writing the EXR and PNG"] == 2048 * 2048 * budget.WRITE_BYTES_PER_PIXEL
    assert many.total == sum(many.parts.values()) and many.gib == many.total / GIB
    assert many.subject == "2048 x 2048 with 9 channels"


def test06_area_light_points():
    scene = load_scene(SCENES / "soft_shadows.toml")  # one area light
    e = estimate_scene_render(scene, renderer="phong", area_lights="samples:65536")
    assert e.parts["area-light points"] == 65536 * budget.AREA_POINT_BYTES
    base = estimate_scene_render(scene, renderer="phong", area_lights="center")
    assert e.total - base.total == e.parts["area-light points"] - base.parts.get(
        "area-light points", 0
    )
    assert "area-light points" not in estimate_scene_render(scene, renderer="mitsuba").parts


def test07_largest_resolution_is_dominated_by_the_film_and_writing():
    scene = _sized(load_scene(SCENES / "lambert_plane.toml"), 16384, 16384)
    e = estimate_scene_render(scene, renderer="phong")
    pixels = 16384**2
    assert e.parts["writing the EXR and PNG"] == pixels * budget.WRITE_BYTES_PER_PIXEL  # ~46 GiB
    assert e.total > 64 * GIB
    c = estimate_comparison_bytes(scene, "preview")
    assert c.total > 5 * e.total  # 81 channels, not 9


def test08_comparison_at_final_quality_is_larger():
    scene = load_scene(SCENES / "cornell_box.toml")
    tiny, preview, final = (
        estimate_comparison_bytes(scene, q) for q in ("tiny", "preview", "final")
    )
    assert tiny.total < preview.total < final.total
    assert "quality final" in final.subject and "Phong pass of 81 channels" in final.subject
    with pytest.raises(ValueError, match="quality: found .huge., expected one of"):
        estimate_comparison_bytes(scene, "huge")


def test09_sweep_is_the_largest_point_not_the_sum():
    scene = load_scene(SCENES / "lambert_plane.toml")
    small, big = (estimate_comparison_bytes(_sized(scene, n, n), "preview") for n in (64, 1024))
    e = estimate_sweep_bytes({64: small, 1024: big}, points=1000, field="camera.width")
    assert e.total == big.total
    assert e.subject.startswith("1000 values of camera.width, at most at camera.width = 1024: ")


def test10_report_keeps_every_scene():
    """A report keeps each comparison until its index: the peak grows with the
    scenes before the largest one, but not with scenes after it."""
    scene = load_scene(SCENES / "lambert_plane.toml")
    big = _sized(scene, 1024, 1024)
    one = estimate_report_bytes([big])
    before = estimate_report_bytes([scene, scene, big])
    after = estimate_report_bytes([big, scene, scene])
    kept = estimate_comparison_bytes(scene, "preview").kept
    assert before.total == one.total + 2 * kept
    assert after.total == one.total
    assert before.parts["earlier scenes' comparisons"] == 2 * kept
    assert before.subject.startswith("3 scenes, at most at lambert_plane: 1024 x 1024")


def test11_validate_estimate():
    scenes = [
        load_scene(p) for p in (SCENES / "lambert_plane.toml", SCENES / "lambert_sphere.toml")
    ]
    e = estimate_validate_bytes(scenes)
    assert 200 * MIB < e.total < GIB and e.subject.startswith("2 scenes, at most at ")
    assert estimate_validate_bytes(scenes, spp=2).total <= e.total


@pytest.mark.parametrize("path", SUITE, ids=lambda p: p.stem)
def test12_suite_scenes_are_accepted(path):
    """Every scene of the suite fits, at every quality, in 1 GiB (and in what
    this machine has): nothing ordinary is refused."""
    scene = load_scene(path)
    for quality in ("tiny", "preview", "final"):
        e = estimate_comparison_bytes(scene, quality)
        check_budget(e, what="compare", limit=GIB)
        check_budget(e, what="compare")
    check_budget(
        estimate_scene_render(scene, renderer="phong", area_lights="samples:1024"),
        what="render",
        limit=GIB,
    )
    check_budget(
        estimate_report_bytes([load_scene(p) for p in SUITE], "final"), what="report", limit=GIB
    )


# ----------------------------------------------------------------------------
# The limit and the message
# ----------------------------------------------------------------------------


def test13_available_bytes(monkeypatch):
    avail = budget.available_bytes()
    assert isinstance(avail, int) and avail > 64 * MIB
    if Path("/proc/meminfo").exists():
        line = next(
            l
            for l in Path("/proc/meminfo").read_text().splitlines()
            if l.startswith("MemAvailable:")
        )
        assert abs(avail - int(line.split()[1]) * 1024) < GIB  # it moves a little between reads

    def no_proc(*a, **k):
        raise OSError("no /proc here")

    monkeypatch.setattr(budget, "open", no_proc, raising=False)
    fallback = budget.available_bytes()  # os.sysconf's free pages
    assert fallback is None or fallback > 0


@pytest.mark.parametrize("text, gib", [("4", 4.0), ("0.5", 0.5), (" 16 ", 16.0), ("1e3", 1000.0)])
def test14_parse_gib(text, gib):
    assert budget.parse_gib(text) == int(gib * GIB)


@pytest.mark.parametrize("text", ["0", "-1", "nan", "inf", "-inf", "x", "", "1e30"])
def test15_parse_gib_refuses(text):
    with pytest.raises(
        BudgetError, match=r"^--memory-limit: found .*, expected a number of GiB > 0"
    ):
        budget.parse_gib(text)
    with pytest.raises(BudgetError, match=r"^found "):
        budget.parse_gib(text, what=None)


def _big() -> Estimate:
    return Estimate(
        "16384 x 16384 with 9 channels", {"process": 256 * MIB, "render film": 54 * GIB}
    )


def test16_message_names_what_estimate_limit_and_override(monkeypatch):
    monkeypatch.setattr(budget, "available_bytes", lambda: int(20.1 * GIB))
    with pytest.raises(BudgetError) as err:
        check_budget(_big(), what="render")
    assert str(err.value) == (
        "render: estimated 54.2 GiB for 16384 x 16384 with 9 channels, "
        "render film 54.0 GiB of it, more than the 20.1 GiB available "
        "(--memory-limit GIB to override)"
    )
    with pytest.raises(BudgetError) as err:
        check_budget(_big(), what="render", limit=8 * GIB)
    assert str(err.value).endswith("more than the --memory-limit of 8.0 GiB (raise it to override)")
    assert "\n" not in str(err.value)
    assert err.value.bad_input and isinstance(err.value, ValueError)


def test17_limits_override_what_is_available(monkeypatch):
    monkeypatch.setattr(budget, "available_bytes", lambda: 1 * GIB)
    e = _big()
    assert check_budget(e, what="render", limit=100 * GIB) is e  # --memory-limit
    monkeypatch.setenv(budget.MEMORY_LIMIT_ENV, "100")
    assert check_budget(e, what="render") is e  # the environment
    monkeypatch.setenv(budget.MEMORY_LIMIT_ENV, "2")
    with pytest.raises(BudgetError, match="more than the LIGHTING_COMPARE_MEMORY_LIMIT of 2.0 GiB"):
        check_budget(e, what="render")
    monkeypatch.setenv(budget.MEMORY_LIMIT_ENV, "lots")
    with pytest.raises(BudgetError, match="^LIGHTING_COMPARE_MEMORY_LIMIT: found 'lots', expected"):
        check_budget(e, what="render")
    monkeypatch.delenv(budget.MEMORY_LIMIT_ENV)
    monkeypatch.setattr(budget, "available_bytes", lambda: None)  # unknown: nothing refused
    assert check_budget(e, what="render") is e


# ----------------------------------------------------------------------------
# The estimate against a measured peak
# ----------------------------------------------------------------------------

_MEASURE = """
import json, resource, sys
from compare import cli
rc = cli.main(sys.argv[1:])
print(json.dumps({"rc": rc, "peak": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024}))
"""


@pytest.mark.parametrize(
    "renderer, width, spp", [("phong", 256, 16), ("mitsuba", 256, 16), ("phong", 1024, 8)]
)
def test18_estimate_is_within_a_factor_2_of_the_measured_peak(tmp_path, renderer, width, spp):
    """``lighting-compare render`` in a fresh process (ru_maxrss: the peak
    resident set, Linux reports KiB) against :func:`estimate_scene_render`:
    256 x 256 at 16 spp (one pass), 1024 x 1024 at 8 spp (two passes: the
    float64 accumulator)."""
    pytest.importorskip("mitsuba")
    if sys.platform != "linux":
        pytest.skip("ru_maxrss is in KiB on Linux only")
    data = (SCENES / "soft_shadows.toml").read_text()
    data = data.replace("width = 128", f"width = {width}").replace(
        "height = 96", f"height = {width}"
    )
    path = tmp_path / "scene.toml"
    path.write_text(data)
    scene = load_scene(path)
    assert scene.camera.width == scene.camera.height == width
    res = subprocess.run(
        [
            sys.executable,
            "-c",
            _MEASURE,
            "render",
            str(path),
            "--renderer",
            renderer,
            "--spp",
            str(spp),
            "--quiet",
            "--out",
            str(tmp_path / "out.exr"),
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
    )
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert out["rc"] == 0, res.stderr
    estimate = estimate_scene_render(scene, renderer=renderer, spp=spp).total
    ratio = estimate / out["peak"]
    assert 0.5 <= ratio <= 2.0, (estimate / MIB, out["peak"] / MIB)
