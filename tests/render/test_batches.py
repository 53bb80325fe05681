"""Batches of samples in one launch (compare.render.batches): lane order,
batch means, identical steps, passes, the cache."""

import dataclasses

import numpy as np
import pytest

from compare.analysis.quality import QUALITIES, scaled_scene
from compare.render import batches as bt
from compare.render.cache import Cache
from compare.render.compile import compile_scene
from compare.render.integrators import mitsuba_integrator
from compare.render.ladder import render_ladder
from compare.render.passes import moment_integrator, pass_plan, run_moment
from compare.scene import load_scene


@pytest.fixture(scope="module")
def tiny_cornell():
    return scaled_scene(load_scene("scenes/cornell_box.toml"), QUALITIES["tiny"])


def test01_batch_count_and_spp():
    assert [bt.batch_count(s) for s in (1, 2, 7, 8, 9, 256)] == [1, 2, 7, 8, 8, 8]
    assert [bt.batch_spp(s) for s in (1, 2, 7, 8, 9, 14, 16, 17)] == [1, 2, 7, 8, 16, 16, 16, 24]
    with pytest.raises(ValueError, match="spp must be >= 1"):
        bt.batch_count(0)
    # the comparison's scenes always have a whole number of samples per batch
    for spp in (2, 5, 14, 63, 100):
        scene = load_scene("scenes/lambert_plane.toml")
        scene = dataclasses.replace(scene, render=dataclasses.replace(scene.render, spp=spp))
        got = scaled_scene(scene, QUALITIES["preview"]).render.spp
        assert got % bt.batch_count(got) == 0 and got >= spp


def test02_pass_plan_keeps_batches_whole():
    for spp, limit in ((64, 10 * 10 * 12), (64, 10 * 10 * 3), (24, 10 * 10 * 20)):
        plan = list(pass_plan(10, 10, spp, max_samples=limit, multiple=8))
        assert sum(plan) == spp and all(n % 8 == 0 for n in plan), plan


@pytest.mark.parametrize("max_samples", [None, 28 * 28 * 8])
def test03_lane_order_gives_every_batch_spp_over_b_samples(tiny_cornell, max_samples):
    """The module's assumption about Mitsuba's lanes (pixel i // spp, sample
    i % spp): each pixel gets exactly spp / B samples in every batch, in one
    pass or several; the batch means average to the render's first moment."""
    scene = tiny_cornell
    compiled = compile_scene(scene, materials="phong", area_lights="area")
    moment = moment_integrator(mitsuba_integrator("path", scene)).nested
    wrapped = bt.batch_integrator(moment, batches=8, counting=True)
    kw = {} if max_samples is None else {"max_samples_per_pass": max_samples}
    out = run_moment(compiled.mi_scene, wrapped, spp=scene.render.spp, seed=5, batches=8, **kw)
    assert (out.passes > 1) == (max_samples is not None)
    counts = bt.batch_counts(wrapped, scene.render.spp)
    np.testing.assert_array_equal(counts, 1.0)
    render = out.render({})
    assert render.batch_xyz.shape == (8, scene.camera.height, scene.camera.width, 3)
    np.testing.assert_allclose(render.batch_xyz.mean(axis=0), render.m1_xyz, rtol=1e-5, atol=1e-6)
    # the batches differ from one another (they are not copies of the mean)
    assert np.std(render.batch_xyz, axis=0).max() > 0


def test04_identical_rungs_have_identical_batches(tiny_cornell):
    """R2T repeats R2 and R4 repeats R3 in the Cornell box: their batches are
    the same arrays, so their steps are 0 in every batch; R1 and R2 (different
    integrators, same seed) share their batches' camera samples."""
    ladder = render_ladder(tiny_cornell, cache=Cache(enabled=False))
    r = ladder.renders
    assert r["R2T"].batch_xyz is r["R2"].batch_xyz
    assert r["R4"].batch_xyz is r["R3"].batch_xyz
    assert all(r[n].batches == 8 for n in r)


def test05_spp_must_be_a_multiple_of_the_batches(tiny_cornell):
    compiled = compile_scene(tiny_cornell, materials="phong", area_lights="area")
    with pytest.raises(ValueError, match="multiple of the batch count"):
        run_moment(compiled.mi_scene, {"type": "direct"}, spp=12, seed=0, batches=8)
    # the default: batches when they divide spp, none otherwise
    out = run_moment(compiled.mi_scene, {"type": "direct"}, spp=10, seed=0)  # B = 8
    assert out.batch_xyz == {} and out.render({}).batch_xyz is None
    out = run_moment(compiled.mi_scene, {"type": "direct"}, spp=6, seed=0, batches=6)
    assert out.render({}).batches == 6


def test06_batches_survive_the_cache(tiny_cornell, tmp_path):
    cache = Cache(tmp_path)
    first = render_ladder(tiny_cornell, cache=cache, rungs=("R0",)).renders["R0"]
    again = render_ladder(tiny_cornell, cache=cache, rungs=("R0",))
    assert again.cached["R0"]
    np.testing.assert_array_equal(again.renders["R0"].batch_xyz, first.batch_xyz)


def test07_unknown_source_is_refused(tiny_cornell):
    moment = moment_integrator({"type": "direct"})
    with pytest.raises(ValueError, match="no XYZ AOVs nested.classic"):
        moment.configure(batches=8, sources=("nested.classic",))
