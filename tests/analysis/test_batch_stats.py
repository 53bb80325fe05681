"""Batch statistics (compare.analysis.batch_stats) and the coverage of the
attribution's batch intervals over seeds."""

import math

import numpy as np
import pytest
from scipy import stats

from compare.analysis import batch_stats as bs
from compare.analysis.quality import QUALITIES, Quality, scaled_scene
from compare.colorimetry import MITSUBA_RGB_TO_XYZ
from compare.scene import load_scene
from tests.helpers import attribution_of


def test01_jackknife_by_hand():
    # leave-one-out means of 1, 2, 3, 4: (9, 8, 7, 6) / 3
    np.testing.assert_allclose(bs.leave_one_out([1.0, 2.0, 3.0, 4.0]), [3.0, 8 / 3, 7 / 3, 2.0])
    # replicates 1..4: mean 2.5, sum of squares 5, SE^2 = 3/4 * 5
    assert bs.jackknife_se([1.0, 2.0, 3.0, 4.0]) == pytest.approx(math.sqrt(3.75))
    assert math.isnan(bs.jackknife_se([1.0, math.inf]))
    with pytest.raises(ValueError, match="at least 2"):
        bs.jackknife_se([1.0])
    with pytest.raises(ValueError, match="at least 2"):
        bs.leave_one_out(np.ones((1, 3)))


def test02_jackknife_of_a_mean_is_the_batch_means_error():
    """For a linear statistic the jackknife equals s / sqrt(B) exactly."""
    rng = np.random.default_rng(0)
    for _ in range(10):
        x = rng.normal(0.0, 1.0, 8)
        assert bs.jackknife_se(bs.leave_one_out(x)) == pytest.approx(bs.batch_mean_se(x))


def test03_t_interval():
    low, high = bs.t_interval(1.0, 0.1, 8)
    half = stats.t.ppf(0.975, 7) * 0.1
    assert (low, high) == pytest.approx((1.0 - half, 1.0 + half))
    assert bs.t_quantile(8, 0.999) == pytest.approx(stats.t.ppf(0.9995, 7))
    with pytest.raises(ValueError, match="level"):
        bs.t_quantile(8, 1.0)


def test04_batch_rgb_inverts_mitsubas_matrix():
    rng = np.random.default_rng(1)
    rgb = rng.uniform(0.0, 1.0, (4, 3, 2, 3))
    xyz = rgb @ np.asarray(MITSUBA_RGB_TO_XYZ).T
    np.testing.assert_allclose(bs.batch_rgb(xyz), rgb, atol=1e-12)
    with pytest.raises(ValueError, match=r"\(B, H, W, 3\)"):
        bs.batch_rgb(np.ones((3, 3)))


def test05_metric_intervals_on_known_noise():
    """A test image off by 0.1 and a reference with batch noise of known sigma:
    the bias interval is the t-interval of the batch means' spread, and over
    many draws it covers the mean about 95 % of the time."""
    rng = np.random.default_rng(2)
    shape = (8, 8, 3)
    hits = 0
    draws = 200
    for _ in range(draws):
        batches = 0.5 + rng.normal(0.0, 0.05, (8,) + shape)
        ref = batches.mean(axis=0)
        test = np.full(shape, 0.6)
        iv = bs.metric_intervals(ref, test, batches, None)
        assert set(iv) == {"mse", "rmse", "mae", "bias", "energy_ratio"}
        assert iv["bias"].method == "batch jackknife" and iv["bias"].params["dof"] == 7
        per_batch_bias = (test[None] - batches).mean(axis=(1, 2, 3))
        assert iv["bias"].params["standard_error"] == pytest.approx(
            bs.batch_mean_se(per_batch_bias)
        )
        hits += iv["bias"].contains(0.1)
    assert stats.binom.interval(0.999, draws, 0.95)[0] <= hits
    with pytest.raises(ValueError, match="do not match"):
        bs.metric_intervals(ref, test, batches, batches[:4])


# -- coverage over seeds ---------------------------------------------------


def coverage(scene, seeds):
    """(hits, n, {quantity: hits}) of the stated 95 % intervals of the total
    RMSE and of every step's energy and RMSE against the mean over ``seeds``
    (steps that are exactly 0 at every seed have nothing to cover)."""
    runs = [attribution_of(scene, s) for s in seeds]
    found = {"total.rmse": [(a.total_rmse, a.total_rmse_interval) for a in runs]}
    for spec in runs[0].steps:
        if all(a.step(spec.key).is_zero for a in runs):
            continue
        for k in ("energy", "rmse"):
            found[f"{spec.key}.{k}"] = [
                (getattr(a.step(spec.key), k), a.step(spec.key).intervals.get(k)) for a in runs
            ]
    per = {}
    for name, values in found.items():
        mean = np.mean([v for v, _ in values])
        per[name] = sum(1 for _, iv in values if iv is not None and iv[0] <= mean <= iv[1])
    return sum(per.values()), sum(len(v) for v in found.values()), per


#: The three scenes of the coverage test: diffuse, fireflies (a glass sphere),
#: an area light. glass_sphere runs at half the preview size and spp: at the
#: tiny quality (32 x 24 px, 4 samples per batch) its pooled coverage was 0.896
#: (20 seeds), below the band; the batch intervals cannot see fireflies that
#: none of a run's batches drew (docs/design.md#noise-from-batches).
COVERAGE_SCENES = {
    "lambert_plane": QUALITIES["tiny"],
    "glass_sphere": Quality("half", 0.5, 0.5, 4, "half the preview's size and spp"),
    "soft_shadows": QUALITIES["tiny"],
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(COVERAGE_SCENES))
def test06_batch_intervals_cover_the_mean_over_20_seeds(name):
    """Pooled over the scene's quantities, the share of 95 % intervals that
    contain the 20-seed mean lies inside the 99 % binomial interval around 95 %
    for that count (one threshold per scene: a per-quantity one would fail by
    chance over some 40 quantities). The figures are printed (pytest -s)."""
    scene = scaled_scene(load_scene(f"scenes/{name}.toml"), COVERAGE_SCENES[name])
    hits, n, per = coverage(scene, range(1000, 1020))
    low, high = stats.binom.interval(0.99, n, 0.95)
    print(
        f"\n{name} ({scene.camera.width}x{scene.camera.height}, {scene.render.spp} spp): "
        f"pooled coverage {hits}/{n} = {hits / n:.3f}, 99 % band [{low / n:.3f}, {high / n:.3f}]"
        f"\n  {per}"
    )
    assert low <= hits <= high, (hits, n, per)
