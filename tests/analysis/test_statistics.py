"""Tests of compare.analysis.statistics, numbered from simple to hard.

Synthetic Gaussian data check the formulas where the answer is exact; tiny
Mitsuba renders (64 x 64, direct light from a small area light over a
diffuse sphere on a plane, box filter, ``moment`` integrator) check the
statistics against real Monte Carlo noise. Every statistical assertion states
its tolerance and why; each test is also run against a deliberately wrong
variant that it must reject.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from compare.analysis import statistics as S
# ----------------------------------------------------------------------------
# Mitsuba fixtures


@pytest.fixture(scope="module")
def mi():
    from compare.backend import mitsuba

    return mitsuba()


def _scene_dict(mi, res=64, key="nested"):
    T = mi.ScalarTransform4f
    return {
        "type": "scene",
        "integrator": {"type": "moment", key: {"type": "direct"}},
        "sensor": {
            "type": "perspective",
            "fov": 45,
            "to_world": T().look_at(origin=[0, 3, 2.5], target=[0, 0.2, 0], up=[0, 1, 0]),
            "film": {"type": "hdrfilm", "width": res, "height": res, "rfilter": {"type": "box"}},
            "sampler": {"type": "independent", "sample_count": 4},
        },
        "sphere": {
            "type": "sphere",
            "center": [0, 0.5, 0],
            "radius": 0.5,
            "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.8, 0.5, 0.3]}},
        },
        "plane": {
            "type": "rectangle",
            "to_world": T().rotate([1, 0, 0], -90).scale(10),
            "bsdf": {"type": "diffuse"},
        },
        "light": {
            "type": "rectangle",
            "to_world": T().translate([1, 2.5, 0.5]).rotate([1, 0, 0], 90).scale(0.5),
            "emitter": {"type": "area", "radiance": {"type": "rgb", "value": [10, 10, 10]}},
        },
    }


@pytest.fixture(scope="module")
def scene(mi):
    return mi.load_dict(_scene_dict(mi))


def _render(mi, scene, seed, spp) -> S.Moments:
    return S.split_moments(np.array(mi.render(scene, seed=seed, spp=spp)), spp=spp)


# ----------------------------------------------------------------------------
# 01: moments and variances


def test01_variance_of_mean_from_samples():
    rng = np.random.default_rng(1)
    samples = rng.gamma(2.0, 0.3, size=(6, 5, 3, 16))  # (H, W, C, spp)
    m1, m2 = samples.mean(-1), (samples**2).mean(-1)
    np.testing.assert_allclose(
        S.variance_of_mean(m1, m2, 16), samples.var(-1, ddof=1) / 16, rtol=1e-10
    )
    np.testing.assert_allclose(
        S.variance_of_mean(m1, m2, 16, ddof=0), (m2 - m1**2) / 16, rtol=1e-10
    )
    spp = np.full((6, 5), 16.0)
    np.testing.assert_allclose(S.variance_of_mean(m1, m2, spp), S.variance_of_mean(m1, m2, 16))
    # float32 round-off can make m2 - m1^2 slightly negative: clamped to 0
    assert (
        S.variance_of_mean(np.full((1, 1, 1), 0.3), np.full((1, 1, 1), 0.09 - 1e-9), 4)[0, 0, 0]
        == 0.0
    )


def test01_variance_of_mean_bad_input():
    m = np.ones((4, 4, 3))
    with pytest.raises(ValueError, match="spp must be finite and >= 2"):
        S.variance_of_mean(m, m, 1)
    with pytest.raises(ValueError, match=r"spp must be a scalar or an \(H, W\) = \(4, 4\) array"):
        S.variance_of_mean(m, m, np.ones((4, 3)) * 8)
    with pytest.raises(ValueError, match="one shape"):
        S.variance_of_mean(m, m[:, :2], 8)
    bad = m.copy()
    bad[0, 0, 0] = np.nan
    with pytest.raises(ValueError, match=r"m2 has non-finite values in 1 pixel\(s\)"):
        S.variance_of_mean(m, bad, 8)
    neg = m.copy()
    neg[0, 0, 0] = -0.1
    with pytest.raises(ValueError, match=r"m2 \(mean of squares\) is negative in 1 pixel\(s\)"):
        S.variance_of_mean(m, neg, 8)


def test01_mean_and_variance_of_passes():
    rng = np.random.default_rng(2)
    passes = rng.normal(1.0, 0.2, size=(5, 3, 4, 3))
    mean, var = S.mean_and_variance_of_passes(passes)
    np.testing.assert_allclose(mean, passes.mean(0))
    np.testing.assert_allclose(var, passes.var(0, ddof=1) / 5)
    with pytest.raises(ValueError, match="K >= 2"):
        S.mean_and_variance_of_passes(passes[:1])


def test02_split_moments_and_names():
    img = np.arange(2 * 3 * 9, dtype=float).reshape(2, 3, 9)
    mo = S.split_moments(img, spp=8)
    np.testing.assert_array_equal(mo.rgb, img[..., 0:3])
    np.testing.assert_array_equal(mo.m1, img[..., 3:6])
    np.testing.assert_array_equal(mo.m2, img[..., 6:9])
    names = [
        "inner.X",
        "inner.Y",
        "inner.Z",
        "R",
        "G",
        "B",
        "m2_inner.X",
        "m2_inner.Y",
        "m2_inner.Z",
    ]
    mo = S.split_moments(img, spp=8, channel_names=names)
    np.testing.assert_array_equal(mo.rgb, img[..., 3:6])
    np.testing.assert_array_equal(mo.m1, img[..., 0:3])
    with pytest.raises(ValueError, match=r"moment image must be H x W x 9"):
        S.split_moments(img[..., :8], spp=8)


def test03_mitsuba_moment_integrator_layout(mi):
    """The channel order and XYZ convention this module documents, measured."""
    scene = mi.load_dict(_scene_dict(mi, res=16))
    img = np.array(mi.render(scene, seed=0, spp=8))
    assert img.shape == (16, 16, 9)
    bmp = scene.sensors()[0].film().bitmap()
    names = [f.name for f in bmp.struct_()]  # the tensor's channel order
    assert tuple(names) == S.MOMENT_CHANNELS
    # bitmap.split() lists the layers in another order (m2 first): never index it blindly
    assert sorted(name for name, _ in bmp.split()) == ["<root>", "m2_nested", "nested"]
    mo = S.split_moments(img, spp=8, channel_names=names)
    # m1 is the RGB image in XYZ, with Mitsuba's matrix
    np.testing.assert_allclose(mo.m1, S.rgb_to_xyz(mo.rgb), rtol=1e-5, atol=1e-6)
    # the AOV names follow the nested integrator's dictionary key
    other = mi.load_dict(_scene_dict(mi, res=16, key="inner"))
    mi.render(other, seed=0, spp=4)
    names = [f.name for f in other.sensors()[0].film().bitmap().struct_()]
    assert names[3:] == ["inner.X", "inner.Y", "inner.Z", "m2_inner.X", "m2_inner.Y", "m2_inner.Z"]
    np.testing.assert_array_equal(S.split_moments(img, spp=8, channel_names=names).m2, mo.m2)


def _variance_ratio(mi, scene, ddof, spp=4, k=24):
    """Observed variance of pixel means over k renders / predicted variance of the mean."""
    renders = [_render(mi, scene, seed, spp) for seed in range(k)]
    means = np.stack([r.m1[..., 1] for r in renders])  # Y channel, (k, H, W)
    predicted = np.mean([r.variance_of_mean(ddof=ddof)[..., 1] for r in renders], axis=0)
    return float(means.var(axis=0, ddof=1).sum() / predicted.sum())


def test04_variance_of_mean_matches_repeated_renders(mi, scene):
    """24 independent 4-spp renders: their spread equals the predicted variance.

    Summed over ~4000 pixels, the ratio of the observed to the predicted
    variance is 1 to within a few percent (each pixel's observed variance has
    relative sd sqrt(2 / 23) = 0.29, averaged over thousands of pixels
    weighted by brightness: measured spread of the ratio ~0.01-0.02), so
    [0.9, 1.1] is a wide bound, and the ddof=0 formula (m2 - m1^2) / spp,
    which predicts 3/4 of the variance at 4 spp, lands near 4/3 and fails it.
    """
    assert 0.9 < _variance_ratio(mi, scene, ddof=1) < 1.1
    assert not 0.9 < _variance_ratio(mi, scene, ddof=0) < 1.1  # the wrong convention is caught


# ----------------------------------------------------------------------------
# 05: confidence intervals


def _gaussian_pair(rng, shape=(32, 32, 3), sigma=0.05, offset=0.0):
    truth = rng.uniform(0.2, 1.0, shape)
    ref = truth + rng.normal(0.0, sigma, shape)
    return truth, np.abs(ref), np.abs(truth + offset)


def test05_analytic_bias_interval_covers_at_its_level():
    """95 % intervals of the mean bias cover the true bias in ~95 % of 400 draws.

    Binomial bound: sd of the coverage = sqrt(0.95 * 0.05 / 400) = 0.011, so
    [0.92, 0.98] is about +-2.7 sd; a 68 % interval (z = 1) would give ~0.68.
    """
    rng = np.random.default_rng(3)
    hits = 0
    for _ in range(400):
        truth = np.full((16, 16, 3), 0.5)
        ref = truth + rng.normal(0.0, 0.05, truth.shape)
        ci = S.confidence_intervals(ref, truth + 0.01)["bias"]
        hits += ci.contains(0.01)
    assert 0.92 <= hits / 400 <= 0.98


def test05_intervals_structure_and_bootstrap_reproducible():
    rng = np.random.default_rng(4)
    _, ref, test = _gaussian_pair(rng, offset=0.02)
    from compare.analysis import metrics as M

    ana = S.confidence_intervals(ref, test)
    assert set(ana) == {"mse", "rmse", "mae", "relative_mse", "bias", "energy_ratio"}
    for name in ana:
        iv = ana[name]
        assert iv.low <= iv.value <= iv.high and iv.method == "analytic" and iv.level == 0.95
        assert iv.value == pytest.approx(getattr(M, name)(ref, test).value, rel=1e-12), name
    assert ana["rmse"].low == pytest.approx(math.sqrt(ana["mse"].low))
    assert ana["rmse"].high == pytest.approx(math.sqrt(ana["mse"].high))
    boot = dict(method="bootstrap", block=4, n_boot=1000)
    b1 = S.confidence_intervals(ref, test, seed=7, **boot)
    b2 = S.confidence_intervals(ref, test, seed=7, **boot)
    b3 = S.confidence_intervals(ref, test, seed=8, **boot)
    assert b1["mse"] == b2["mse"]  # same seed, same interval
    assert b1["mse"].low != b3["mse"].low
    for name in b1:
        assert b1[name].low <= b1[name].value <= b1[name].high, name
        # bootstrap and analytic agree on independent pixels: 64 blocks give the
        # bootstrap width a relative sd of roughly 1 / sqrt(2 * 64) ~ 9 %
        w_b, w_a = b1[name].high - b1[name].low, ana[name].high - ana[name].low
        assert 0.7 < w_b / w_a < 1.4, name
    assert b1["mse"].params["blocks"] == 64 and b1["mse"].params["seed"] == 7
    json.dumps(S.Interval.to_dict(ana["mse"]), allow_nan=False)
    # identical images: a zero-width interval at 0
    zero = S.confidence_intervals(ref, ref)["mse"]
    assert zero.low == zero.value == zero.high == 0.0
    mask = np.zeros(ref.shape[:2], bool)
    mask[:10] = True
    assert S.confidence_intervals(ref, test, mask=mask)["mse"].params["pixels"] == 320


def _former_block_bootstrap(num, den, block, n_boot, seed, level=0.95):
    """The project's former hand-written block bootstrap of sum(num) / sum(den)
    (num, den: (H, W), no mask), kept as the oracle of the scipy version."""
    h, w = num.shape
    hb, wb = -(-h // block), -(-w // block)
    pad = ((0, hb * block - h), (0, wb * block - w))

    def tiles(x):
        return np.pad(x, pad).reshape(hb, block, wb, block).sum(axis=(1, 3)).ravel()

    sa, sb = tiles(num), tiles(den)
    nb = sa.size
    rng = np.random.default_rng(seed)
    reps = np.empty(n_boot)
    chunk = max(1, 2_000_000 // nb)
    for s in range(0, n_boot, chunk):
        idx = rng.integers(0, nb, size=(min(chunk, n_boot - s), nb))
        reps[s : s + idx.shape[0]] = sa[idx].sum(axis=1) / sb[idx].sum(axis=1)
    return tuple(np.quantile(reps, [0.5 - level / 2.0, 0.5 + level / 2.0]))


def test05_scipy_block_bootstrap_equals_the_former_loop():
    """scipy.stats.bootstrap (paired, on tile sums) replaces the hand-written
    loop: same intervals to 1e-12 for a mean (den = 1) and a ratio (energy
    ratio), 4 x 4 blocks, a ragged image (tiles padded), and 90 % level."""
    rng = np.random.default_rng(50)
    ref = rng.uniform(0.1, 1.0, (30, 27, 3))
    test = ref * rng.uniform(0.8, 1.3, ref.shape)
    for level in (0.95, 0.9):
        got = S.confidence_intervals(
            ref, test, method="bootstrap", block=4, n_boot=600, seed=3, level=level
        )
        d = test - ref
        from compare.analysis.metrics import luminance

        for name, num, den in (
            ("mse", np.mean(d * d, -1), np.ones(ref.shape[:2])),
            ("bias", np.mean(d, -1), np.ones(ref.shape[:2])),
            ("energy_ratio", luminance(test), luminance(ref)),
        ):
            low, high = _former_block_bootstrap(num, den, 4, 600, 3, level)
            assert got[name].low == pytest.approx(low, rel=1e-12), name
            assert got[name].high == pytest.approx(high, rel=1e-12), name
        assert got["mse"].params["blocks"] == 8 * 7


def test05_iid_bootstrap_equals_scipy_on_the_pixels():
    """block = 1 is the plain iid bootstrap of the per-pixel values: the
    interval equals scipy.stats.bootstrap's percentile interval of their mean
    (same generator), and a different seed gives a different one."""
    from scipy.stats import bootstrap

    rng = np.random.default_rng(51)
    ref = rng.uniform(0.1, 1.0, (16, 12, 3))
    test = ref + rng.normal(0.02, 0.05, ref.shape).clip(-0.09, None)
    got = S.confidence_intervals(ref, test, method="bootstrap", block=1, n_boot=800, seed=11)["mae"]
    x = np.mean(np.abs(test - ref), axis=-1).ravel()
    want = bootstrap(
        (x,), np.mean, n_resamples=800, method="percentile", rng=np.random.default_rng(11)
    ).confidence_interval
    assert (got.low, got.high) == pytest.approx((want.low, want.high), rel=1e-12)
    other = S.confidence_intervals(ref, test, method="bootstrap", block=1, n_boot=800, seed=12)[
        "mae"
    ]
    assert other.low != got.low


def test05_bootstrap_drops_zero_denominator_replicates():
    """Energy ratio over a reference that is black but for one 2 x 2 tile: some
    resamples draw no lit tile (ratio 0 / 0); they are left out, not NaN."""
    ref = np.zeros((8, 8, 3))
    ref[:2, :2] = 0.5
    test = ref * 1.1
    iv = S.confidence_intervals(ref, test, method="bootstrap", block=2, n_boot=200, seed=0)
    er = iv["energy_ratio"]
    assert math.isfinite(er.low) and math.isfinite(er.high)
    assert er.low == pytest.approx(1.1) and er.high == pytest.approx(1.1)


def test05_relative_mse_eps_is_radiance_squared():
    """The relative MSE's epsilon is its own constant, in radiance^2 (it is added
    to r^2), equal to metrics.relative_mse's default; statistics no longer uses
    the metrics' DEFAULT_EPS, which its docstring calls radiance units. Scaling
    the images by k keeps the interval when eps scales by k^2, not by k."""
    import inspect

    from compare.analysis import metrics as M

    assert S.RELATIVE_MSE_EPS == inspect.signature(M.relative_mse).parameters["eps"].default
    assert inspect.signature(S.confidence_intervals).parameters["eps"].default == S.RELATIVE_MSE_EPS
    assert not hasattr(S, "DEFAULT_EPS")
    rng = np.random.default_rng(52)
    _, ref, test = _gaussian_pair(rng, offset=0.03)
    base = S.confidence_intervals(ref, test)["relative_mse"]
    assert base.params["eps"] == S.RELATIVE_MSE_EPS and base.params["eps_unit"] == "radiance^2"
    k = 4.0
    sq = S.confidence_intervals(k * ref, k * test, eps=k * k * S.RELATIVE_MSE_EPS)["relative_mse"]
    lin = S.confidence_intervals(k * ref, k * test, eps=k * S.RELATIVE_MSE_EPS)["relative_mse"]
    assert (sq.value, sq.low, sq.high) == pytest.approx(
        (base.value, base.low, base.high), rel=1e-12
    )
    assert lin.value != pytest.approx(base.value, rel=1e-3)


def test05_debiased_mse_synthetic():
    """Reference = truth + N(0, sigma^2); test = truth + c: debiased MSE ~ c^2."""
    rng = np.random.default_rng(5)
    sigma, c = 0.05, 0.03
    truth = rng.uniform(0.3, 1.0, (48, 48, 3))
    ref = truth + rng.normal(0.0, sigma, truth.shape)
    var = np.full(truth.shape, sigma * sigma)
    d = S.debiased_mse(ref, truth + c, var_reference=var)
    assert d.contains(c * c)
    assert d.params["raw_mse"] == pytest.approx(c * c + sigma * sigma, rel=0.1)
    assert d.params["noise_term"] == pytest.approx(sigma * sigma)


def test05_debiased_mse_of_independent_renders_is_consistent_with_zero(mi, scene):
    """Two renders (16 spp, seeds 11 and 12) of one scene: converged MSE is 0.

    The 95 % interval contains 0; the raw MSE's interval does not (it carries
    the noise of both renders), which shows the check can fail.
    """
    a, b = _render(mi, scene, 11, 16), _render(mi, scene, 12, 16)
    d = S.debiased_mse(
        a.m1, b.m1, var_reference=a.variance_of_mean(), var_test=b.variance_of_mean()
    )
    assert d.contains(0.0), d
    assert d.params["noise_term"] > 0
    raw = S.confidence_intervals(S.rgb_to_xyz(a.rgb), S.rgb_to_xyz(b.rgb))["mse"]
    assert not raw.contains(0.0)
    boot = S.debiased_mse(
        a.m1,
        b.m1,
        var_reference=a.variance_of_mean(),
        var_test=b.variance_of_mean(),
        method="bootstrap",
        n_boot=500,
    )
    assert boot.contains(0.0)


# ----------------------------------------------------------------------------
# 06-08: hypothesis tests


def test06_sidak_and_benjamini_hochberg():
    assert S.sidak_alpha(0.01, 1) == pytest.approx(0.01)
    assert S.sidak_alpha(0.01, 1000) == pytest.approx(1 - 0.99 ** (1 / 1000), rel=1e-12)
    assert S.sidak_alpha(0.01, 10**6) == pytest.approx(1.00503e-8, rel=1e-4)
    p = np.array([0.01, 0.04, 0.03, 0.20, 0.002])
    rej, thr = S.benjamini_hochberg(p, 0.05)
    # sorted 0.002 0.01 0.03 0.04 0.2 vs k*0.01: largest k with p_(k) <= k alpha / m is 4
    assert thr == pytest.approx(0.04)
    np.testing.assert_array_equal(rej, [True, True, True, False, True])
    # nothing rejected: the cut-off is alpha / m
    rej, thr = S.benjamini_hochberg([0.5, 0.9, 0.3], 0.05)
    assert not rej.any() and thr == pytest.approx(0.05 / 3)
    with pytest.raises(ValueError, match=r"p-values must be in \[0, 1\]; 1 of 3"):
        S.benjamini_hochberg([0.1, np.nan, 0.2], 0.05)


def _bh_step_up(p, alpha):
    """The project's former hand-written BH step-up procedure (the oracle for scipy's)."""
    p = np.asarray(p, dtype=np.float64).ravel()
    m = p.size
    ok = np.nonzero(np.sort(p) <= alpha * np.arange(1, m + 1) / m)[0]
    k = int(ok[-1]) + 1 if ok.size else 0
    threshold = alpha * max(k, 1) / m
    return ((p <= threshold) if k else np.zeros(m, bool)), threshold


def test06_benjamini_hochberg_equals_the_former_step_up_code():
    """scipy's false_discovery_control replaces the hand-written procedure: same
    rejections and cut-off on 200 random sets of p-values (null and signal mixed,
    repeated values among them), and both differ from the uncorrected rule."""
    rng = np.random.default_rng(6)
    differs_from_uncorrected = 0
    for trial in range(200):
        m = int(rng.integers(1, 400))
        p = rng.uniform(size=m)
        p[: int(rng.integers(0, m + 1)) // 4] *= 10.0 ** -rng.uniform(1, 6)
        if trial % 3 == 0:
            p = np.round(p, 3)  # ties
        alpha = float(rng.choice([0.01, 0.05, 0.2]))
        rej, thr = S.benjamini_hochberg(p, alpha)
        want_rej, want_thr = _bh_step_up(p, alpha)
        np.testing.assert_array_equal(rej, want_rej, err_msg=f"trial {trial}")
        assert thr == pytest.approx(want_thr, rel=1e-12), trial
        differs_from_uncorrected += bool(np.any(rej != (p <= alpha)))
    assert differs_from_uncorrected > 100  # the comparison has teeth


def test06_sidak_hand_values_in_the_z_test():
    """Sidak by hand: 1 - (1 - 0.05)^(1/2) = 1 - sqrt(0.95) = 0.0253205655191037;
    1 - 0.99^(1/3) = 0.00334450658740364. Two pixels with sd 0.1 and offsets
    0.224 and 0.22: z = 2.24 and 2.2, two-sided p = erfc(z / sqrt 2) =
    0.0250909228718931 and 0.0278068950269972 (normal table). Sidak over the
    2 tests rejects the first only; Bonferroni (0.025) would reject neither and
    no correction (0.05) both, so the verdict pins the correction down."""
    assert S.sidak_alpha(0.05, 2) == pytest.approx(0.0253205655191037, rel=1e-12)
    assert S.sidak_alpha(0.01, 3) == pytest.approx(0.00334450658740364, rel=1e-12)
    ref = np.ones((1, 2, 1))
    var = np.full(ref.shape, 0.01)
    test = ref + np.array([0.224, 0.22]).reshape(1, 2, 1)
    z = S.z_test(ref, var, test, alpha=0.05)
    np.testing.assert_allclose(z.statistic.ravel(), [2.24, 2.2], rtol=1e-12)
    np.testing.assert_allclose(
        z.p_values.ravel(), [0.0250909228718931, 0.0278068950269972], rtol=1e-9
    )
    assert z.threshold == pytest.approx(0.0253205655191037, rel=1e-12)
    assert z.rejected.ravel().tolist() == [True, False] and z.n_rejected == 1 and not z.passed
    assert z.max_abs_statistic == pytest.approx(2.24, rel=1e-12)
    # more z hand values: |z| = 1 -> p = 0.317310507862914, |z| = 3 -> 0.00269979606326019
    ref3 = np.ones((1, 3, 1))
    z3 = S.z_test(
        ref3, np.full(ref3.shape, 0.04), ref3 + np.array([0.2, -0.6, 0.0]).reshape(1, 3, 1)
    )
    np.testing.assert_allclose(z3.statistic.ravel(), [1.0, -3.0, 0.0], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(
        z3.p_values.ravel(), [0.317310507862914, 0.00269979606326019, 1.0], rtol=1e-9
    )
    # Sidak at alpha 0.01 over 3 tests: 0.0027 <= 0.00334 rejects |z| = 3
    assert z3.rejected.ravel().tolist() == [False, True, False]


def _rate_bound(n, alpha):
    """4-sigma binomial half-width for a rejection fraction under H0, plus 0.005.

    The 0.005 allows for the t-test's approximate calibration with 16
    non-normal samples per pixel: over 20 seed pairs of this scene the Y
    channel's nominal-5 % rate averaged 0.048 (sd 0.003, the binomial sd).
    """
    return 4.0 * math.sqrt(alpha * (1 - alpha) / n) + 0.005


def _false_positive_rate(pairs, scale_var=1.0, alpha=0.05):
    """Pooled fraction of Y-channel pixel Welch tests with p < alpha (no correction)."""
    hits = n = 0
    for a, b in pairs:
        t = S.welch_test(
            a.m1[..., 1:2],
            a.variance_of_mean()[..., 1:2] * scale_var,
            b.m1[..., 1:2],
            b.variance_of_mean()[..., 1:2] * scale_var,
            spp_reference=16,
            spp_test=16,
        )
        tested = np.isfinite(t.statistic)
        hits += int((t.p_values[tested] < alpha).sum())
        n += int(tested.sum())
    return hits / n, n


def test07_welch_false_positive_rate_is_alpha(mi, scene):
    """Two independent renders per pair, 3 pairs, 64 x 64, 16 spp.

    Only the Y channel is used, because X, Y, Z of one pixel are strongly
    correlated and would not be independent trials. Under H0 the number of
    pixels with p < 0.05 is Binomial(n, 0.05) with n ~ 12000 tested pixels:
    sd 0.002, bound |rate - 0.05| <= 4 sd + 0.005 (see _rate_bound). A
    variance of the mean that forgot one factor 1 / spp (or used the per-sample
    variance) is rejected by the same bound.
    """
    pairs = [
        (_render(mi, scene, 100 + 2 * i, 16), _render(mi, scene, 101 + 2 * i, 16)) for i in range(3)
    ]
    rate, n = _false_positive_rate(pairs)
    assert n > 10000
    assert abs(rate - 0.05) <= _rate_bound(n, 0.05), rate
    # deliberately wrong variances: / spp twice (too small) and per-sample (too large)
    assert abs(_false_positive_rate(pairs, scale_var=1 / 16)[0] - 0.05) > _rate_bound(n, 0.05)
    assert abs(_false_positive_rate(pairs, scale_var=16)[0] - 0.05) > _rate_bound(n, 0.05)
    # with the Sidak correction the family-wise verdict passes (all channels)
    a, b = pairs[0]
    verdict = S.welch_test(
        a.m1, a.variance_of_mean(), b.m1, b.variance_of_mean(), spp_reference=16, spp_test=16
    )
    assert verdict.passed, verdict.verdict
    assert verdict.verdict.startswith("PASS") and verdict.n_exact_mismatch == 0
    assert verdict.threshold == pytest.approx(S.sidak_alpha(0.01, verdict.n_tests))
    json.dumps(verdict.to_dict(), allow_nan=False)


def test07_welch_detects_a_two_percent_bias(mi, scene):
    """A 2 % brighter test render fails the 16 x 16-block Welch test at 64 x 64, 16 spp.

    Each block mean has ~0.3 % relative noise here, so 2 % is ~5 sigma and
    more; the unbiased pair passes the same test.
    """
    a, b = _render(mi, scene, 21, 16), _render(mi, scene, 22, 16)
    same = S.welch_test(
        a.m1,
        a.variance_of_mean(),
        b.m1,
        b.variance_of_mean(),
        spp_reference=16,
        spp_test=16,
        block=16,
    )
    assert same.passed, same.verdict
    assert same.unit == "block" and same.statistic.shape == (4, 4, 3) and same.n_tests == 48
    k = 1.02
    biased = S.welch_test(
        a.m1,
        a.variance_of_mean(),
        b.m1 * k,
        b.variance_of_mean() * k * k,
        spp_reference=16,
        spp_test=16,
        block=16,
    )
    assert not biased.passed and biased.verdict.startswith("FAIL")
    assert biased.n_rejected > 0 and biased.max_abs_statistic > 4
    bh = S.welch_test(
        a.m1,
        a.variance_of_mean(),
        b.m1 * k,
        b.variance_of_mean() * k * k,
        spp_reference=16,
        spp_test=16,
        block=16,
        correction="bh",
    )
    assert not bh.passed and bh.correction == "bh"


def test07_welch_per_pixel_matches_scipy_ttest_ind_from_stats():
    """Oracle: scipy.stats.ttest_ind_from_stats(equal_var=False) pixel by pixel.

    Generated means, variances of the means v and per-pixel sample counts n
    (the reference's vary per pixel): scipy takes the sample sd, sqrt(v n).
    t, the two-sided p and the Welch-Satterthwaite df must agree to 1e-10; the
    pooled-variance t-test (equal_var=True) does not, so the oracle can fail.
    """
    from scipy.stats import ttest_ind_from_stats

    rng = np.random.default_rng(70)
    shape = (9, 7, 3)
    ref, test = rng.uniform(0.1, 1.0, shape), rng.uniform(0.1, 1.0, shape)
    vr, vt = rng.uniform(1e-4, 2e-2, shape), rng.uniform(1e-4, 2e-2, shape)
    nr = rng.integers(2, 65, shape[:2]).astype(float)
    nt = 12.0
    w = S.welch_test(ref, vr, test, vt, spp_reference=nr, spp_test=nt, alpha=0.05)
    nr3 = np.broadcast_to(nr[..., None], shape)
    want = ttest_ind_from_stats(
        test, np.sqrt(vt * nt), nt, ref, np.sqrt(vr * nr3), nr3, equal_var=False
    )
    np.testing.assert_allclose(w.statistic, want.statistic, rtol=1e-10)
    np.testing.assert_allclose(w.p_values, want.pvalue, rtol=1e-10, atol=1e-300)
    df = (vr + vt) ** 2 / (vr**2 / (nr3 - 1) + vt**2 / (nt - 1))
    np.testing.assert_allclose(w.df, df, rtol=1e-10)
    assert w.n_tests == ref.size
    pooled = ttest_ind_from_stats(
        test, np.sqrt(vt * nt), nt, ref, np.sqrt(vr * nr3), nr3, equal_var=True
    )
    assert not np.allclose(w.p_values, pooled.pvalue, rtol=1e-3)


def test08_z_test_on_gaussian_data():
    """Exact test image, reference = truth + N(0, v): calibrated z-test.

    n = 3 * 64 * 64 = 12288 independent tests, rate at nominal 5 % within
    4 binomial sd (0.008); a 10 % bias at sigma/truth = 1 % is found.
    """
    rng = np.random.default_rng(9)
    truth = rng.uniform(0.2, 1.0, (64, 64, 3))
    var = (0.01 * truth) ** 2
    ref = truth + rng.normal(0.0, 1.0, truth.shape) * np.sqrt(var)
    z = S.z_test(ref, var, truth, alpha=0.01)
    assert z.passed and z.name == "z" and z.df is None
    rate = float((z.p_values < 0.05).mean())
    assert abs(rate - 0.05) <= 4 * math.sqrt(0.05 * 0.95 / z.n_tests)
    assert not S.z_test(ref, var, truth * 1.1).passed
    # Mitsuba's rule: pass while at most 0.25 % of tests reject
    half = truth.copy()
    half[:2, :2] *= 1.5  # 12 of 12288 tests (0.1 %)
    assert not S.z_test(ref, var, half).passed
    assert S.z_test(ref, var, half, max_rejected_fraction=0.0025).passed


def test08_zero_variance_pixels():
    ref = np.full((8, 8, 1), 0.5)
    var = np.full(ref.shape, 1e-4)
    var[:2] = 0.0  # 16 deterministic pixels (e.g. background)
    z = S.z_test(ref, var, ref.copy())
    assert z.passed and z.n_exact == 16 and z.n_tests == 48
    wrong = ref.copy()
    wrong[0, 0] = 0.6  # differs where the reference has no noise
    z = S.z_test(ref, var, wrong)
    assert not z.passed and z.n_exact_mismatch == 1 and "1 differ" in z.verdict
    skip = S.z_test(ref, var, wrong, zero_variance="skip")
    assert skip.passed and skip.n_skipped == 16 and "16 zero-variance units skipped" in skip.verdict
    floored = S.z_test(ref, var, wrong, variance_floor=1e-2)
    assert floored.n_exact == 0 and floored.n_tests == 64 and floored.passed


def test08_z_test_against_a_converged_render(mi, scene):
    """Phong-like use: a 1024-spp render stands in for an exact test image.

    At 16 spp the per-pixel test is not reliable in the penumbra (a pixel
    whose 16 samples all missed the light has zero sample variance), so the
    per-block test is what can pass; a 2 % bias fails it.
    """
    ref, hi = _render(mi, scene, 31, 16), _render(mi, scene, 32, 1024)
    ok = S.z_test(ref.m1, ref.variance_of_mean(), hi.m1, block=16)
    assert ok.passed, ok.verdict
    assert not S.z_test(ref.m1, ref.variance_of_mean(), hi.m1 * 1.02, block=16).passed


# ----------------------------------------------------------------------------
# 09: planning


def test09_spp_for_noise():
    # noise sd 0.1 at 16 spp, metric 1.0, want 5 %: (0.1 / 0.05)^2 * 16 = 64
    assert S.spp_for_noise(0.05, 1.0, 16, 0.1) == 64
    # as an additive MSE term (scales 1 / spp): 16 * 0.1 / 0.05 = 32
    assert S.spp_for_noise(0.05, 1.0, 16, 0.1, kind="variance") == 32
    assert S.spp_for_noise(0.5, 1.0, 16, 0.01) == 1
    with pytest.raises(ValueError, match="fraction must be > 0"):
        S.spp_for_noise(0.0, 1.0, 16, 0.1)
    with pytest.raises(ValueError, match="metric_value must be finite and > 0"):
        S.spp_for_noise(0.05, 0.0, 16, 0.1)
    with pytest.raises(ValueError, match="kind must be"):
        S.spp_for_noise(0.05, 1.0, 16, 0.1, kind="sd")


# ----------------------------------------------------------------------------
# 10: bad input


def _callers():
    v = np.full((8, 8, 3), 1e-4)
    return {
        "welch": lambda r, t, **k: S.welch_test(r, v, t, v, spp_reference=8, spp_test=8, **k),
        "z": lambda r, t, **k: S.z_test(r, v, t, **k),
        "debiased_mse": lambda r, t, **k: S.debiased_mse(r, t, var_reference=v, **k),
        "intervals": lambda r, t, **k: S.confidence_intervals(r, t, **k),
    }


@pytest.mark.parametrize("name", ["welch", "z", "debiased_mse", "intervals"])
def test10_bad_input_messages(name):
    f = _callers()[name]
    good = np.full((8, 8, 3), 0.5)
    with pytest.raises(ValueError, match=r"reference and test differ in shape"):
        f(good, good[:, :4])
    for bad_value, what in ((np.nan, r"1 NaN"), (np.inf, r"1 \+/-Inf")):
        bad = good.copy()
        bad[1, 2, 0] = bad_value
        with pytest.raises(
            ValueError, match=rf"test has non-finite values in 1 pixel\(s\) \(.*{what}"
        ):
            f(good, bad)
    neg = good.copy()
    neg[3, 3, 1] = -1.0
    with pytest.raises(ValueError, match=r"reference has negative radiance in 1 pixel\(s\)"):
        f(neg, good)
    with pytest.raises(ValueError, match=r"mask selects no pixels"):
        f(good, good, mask=np.zeros((8, 8), bool))
    with pytest.raises(ValueError, match=r"mask must have shape \(H, W\) = \(8, 8\)"):
        f(good, good, mask=np.ones((8, 7), bool))


def test10_bad_variances_and_options():
    good = np.full((8, 8, 3), 0.5)
    v = np.full(good.shape, 1e-4)
    with pytest.raises(ValueError, match=r"var_reference must have the images' shape \(8, 8, 3\)"):
        S.z_test(good, v[:4], good)
    neg = v.copy()
    neg[0, 0, 0] = -1e-6
    with pytest.raises(ValueError, match=r"var_test is negative in 1 pixel\(s\)"):
        S.welch_test(good, v, good, neg, spp_reference=8, spp_test=8)
    nan = v.copy()
    nan[0, 0, 0] = np.nan
    with pytest.raises(ValueError, match=r"var_reference has non-finite values in 1 pixel\(s\)"):
        S.debiased_mse(good, good, var_reference=nan)
    with pytest.raises(ValueError, match="spp_test must be finite and >= 2"):
        S.welch_test(good, v, good, v, spp_reference=8, spp_test=1)
    with pytest.raises(ValueError, match="correction must be 'sidak' or 'bh'"):
        S.z_test(good, v, good, correction="bonferroni")
    with pytest.raises(ValueError, match="alpha must be in"):
        S.z_test(good, v, good, alpha=1.5)
    with pytest.raises(ValueError, match="method must be 'analytic' or 'bootstrap'"):
        S.confidence_intervals(good, good, method="jackknife")
    with pytest.raises(ValueError, match="at least 2 pixels"):
        S.confidence_intervals(good[:1, :1], good[:1, :1])


def test_luminance_noise_splits_the_mse():
    from compare.analysis.statistics import luminance_noise

    ref = np.full((4, 4, 3), 0.5)
    test = ref + 0.1
    out = luminance_noise(ref, test, np.full((4, 4), 0.002), var_test=np.full((4, 4), 0.001))
    assert out["mse_luminance"] == pytest.approx(0.01)
    assert out["noise_luminance"] == pytest.approx(0.003)
    assert out["debiased_mse_luminance"] == pytest.approx(0.007)
    assert out["noise_share"] == pytest.approx(0.3)
    mask = np.zeros((4, 4), bool)
    mask[0, 0] = True
    assert luminance_noise(ref, ref, np.zeros((4, 4)), mask=mask)["noise_share"] is None


# ----------------------------------------------------------------------------
# 11: zero-variance units, nothing tested, region and paired tests

XYZ = ("X", "Y", "Z")


def _zero_variance_case(peak, difference):
    """A noisy (H, W, 3) image whose peak is ``peak``, one zero-variance unit at
    pixel (x, y) = (3, 2), channel Y, where the reference is 0 and the test
    ``difference``."""
    rng = np.random.default_rng(11)
    ref = rng.uniform(0.1, 1.0, (6, 8, 3)) * peak
    ref[0, 0] = peak  # the peak itself
    var = np.full(ref.shape, (0.01 * peak) ** 2)
    ref[2, 3, 1], var[2, 3, 1] = 0.0, 0.0
    test = ref.copy()
    test[2, 3, 1] = difference
    return ref, var, test


def test11_zero_variance_tolerance_is_relative_to_the_peak():
    """2.2e-7 against 0 (what emitter_spot_no_texture.xml showed at 14 spp, an
    image of peak ~1) is float noise: it passes. It is 1.9 eps32 of the peak but
    1.5e7 ulps of its own value; the same 2.2e-7 in an image whose peak is
    1e-3 is 1900 eps32 of that peak, a real difference: it fails (so the
    tolerance is not absolute)."""
    ref, var, test = _zero_variance_case(1.0, 2.2e-7)
    for res in (
        S.z_test(ref, var, test, channel_names=XYZ),
        S.welch_test(ref, var, test, var, spp_reference=8, spp_test=8, channel_names=XYZ),
    ):
        assert res.passed, res.verdict
        assert res.n_exact == 1 and res.n_exact_mismatch == 0
        assert res.params["zero_tolerance_abs"] == pytest.approx(16 * S.EPS32 * 1.0)
    small = S.z_test(*_zero_variance_case(1e-3, 2.2e-7)[:3], channel_names=XYZ)
    assert not small.passed and small.n_exact_mismatch == 1, small.verdict


def test11_a_wrong_zero_variance_unit_is_named():
    """A zero-variance unit off by 1e-3 of the peak fails, and the verdict says
    which: pixel (x, y), channel, both values."""
    ref, var, test = _zero_variance_case(1.0, 1e-3)
    res = S.z_test(ref, var, test, channel_names=XYZ)
    assert not res.passed and res.n_exact_mismatch == 1 and res.n_rejected == 0
    assert "pixel (x, y) = (3, 2), channel Y: reference 0, test 0.001" in res.verdict, res.verdict
    # blocks are named by their block and pixel ranges
    blocks = S.z_test(ref, var, test, block=2, channel_names=XYZ)
    assert blocks.n_tests > 0
    # channels by index without names
    assert "channel 1: reference 0" in S.z_test(ref, var, test).verdict


def test11_nothing_tested_is_a_failure():
    """Black against black, every unit zero-variance: no test, no evidence:
    FAIL (nothing tested). Equal non-black deterministic images are a real
    comparison and pass; an empty region set is nothing tested too."""
    black = np.zeros((4, 4, 3))
    res = S.z_test(black, black, black)
    assert not res.passed and res.nothing_tested and res.n_exact == 48
    assert res.verdict.startswith("FAIL (nothing tested)"), res.verdict
    assert res.to_dict()["nothing_tested"] is True
    grey = np.full((4, 4, 3), 0.5)
    equal = S.z_test(grey, black, grey)
    assert equal.passed and not equal.nothing_tested and equal.verdict.startswith("PASS")
    empty = S.region_test(grey, black + 0.1, grey, regions={"none": np.zeros((4, 4), bool)})
    assert not empty.passed and empty.nothing_tested and "no unit to test" in empty.verdict


def test11_region_welch_hand_values():
    """Two pixels, variances of the mean (0.01, 0.03) and (0.02, 0.02) at 5 spp:
    the region means' variances are 0.04 / 4 = 0.01 each, the Satterthwaite
    terms sum((v_i / n^2)^2 / (spp - 1)): (1e-4 + 9e-4) / 16 / 4 and
    (4e-4 + 4e-4) / 16 / 4, so df = 0.02^2 / 2.8125e-5 = 14.22; a difference
    of 0.3 gives t = 0.3 / sqrt(0.02) = 2.1213."""
    ref = np.array([[[1.0], [1.0]]])
    var_r = np.array([[[0.01], [0.03]]])
    var_t = np.array([[[0.02], [0.02]]])
    res = S.region_test(
        ref,
        var_r,
        ref + 0.3,
        var_t,
        regions={"both": np.ones((1, 2), bool)},
        spp_reference=5,
        spp_test=5,
    )
    assert res.unit == "region" and res.statistic.shape == (1, 1)
    assert res.statistic[0, 0] == pytest.approx(0.3 / math.sqrt(0.02), rel=1e-12)
    assert res.df[0, 0] == pytest.approx(0.02**2 / 2.8125e-5, rel=1e-12)
    assert res.p_values[0, 0] == pytest.approx(
        2 * S._st.t.sf(0.3 / math.sqrt(0.02), 0.02**2 / 2.8125e-5)
    )
    with pytest.raises(ValueError, match="needs spp_reference and spp_test"):
        S.region_test(ref, var_r, ref, var_t, regions={"both": np.ones((1, 2), bool)})
    with pytest.raises(ValueError, match="region 'x' must be a bool array"):
        S.region_test(ref, var_r, ref, regions={"x": np.ones((2, 2), bool)})


def _paired_batches(rng, bias=0.0, shared_sd=0.05, own_sd=0.002, offset=0.0, n=8, hw=(16, 16)):
    """B batches of two renders on the same samples: a large shared noise (the
    camera samples both trace), a small noise of their own, and the test's
    ``bias`` (relative) and constant ``offset`` (absolute, float-like)."""
    base = 0.5 + shared_sd * rng.standard_normal((n,) + hw + (1,))
    ref = base + own_sd * rng.standard_normal(base.shape)
    test = base * (1.0 + bias) + own_sd * rng.standard_normal(base.shape) + offset
    return ref, test


def test11_paired_region_test_is_calibrated_and_sees_what_welch_cannot():
    """Under "same image" the paired test's p-values are uniform (200 regions
    of independent data: the fraction below 0.1 within 4 binomial standard
    deviations of 0.1); a 0.2 % bias, 50 times below the shared noise of a
    pixel, is rejected by the paired test and not by Welch's test of the same
    region means (which cannot use the pairing)."""
    rng = np.random.default_rng(3)
    regions = {f"r{i}": np.zeros((16, 16), bool) for i in range(8)}
    for i, r in enumerate(regions.values()):
        r[2 * i : 2 * i + 2] = True
    p = []
    for _ in range(25):
        ref, test = _paired_batches(rng)
        res = S.paired_region_test(ref, test, regions=regions)
        p.extend(res.p_values[:, 0].tolist())
    p = np.array(p)
    assert p.size == 200
    assert abs((p < 0.1).mean() - 0.1) <= 4 * math.sqrt(0.09 / p.size), (p < 0.1).mean()
    every = {"all": np.ones((16, 16), bool)}
    ref, test = _paired_batches(rng, bias=0.002)
    paired = S.paired_region_test(ref, test, regions=every)
    assert not paired.passed and paired.df[0, 0] == 7.0, paired.verdict
    mean_r, var_r = S.mean_and_variance_of_passes(ref)
    mean_t, var_t = S.mean_and_variance_of_passes(test)
    welch = S.region_test(mean_r, var_r, mean_t, var_t, regions=every, spp_reference=8, spp_test=8)
    assert welch.passed, welch.verdict


def test11_paired_resolution_floor():
    """Two renders that agree to 1e-9 in every batch but carry a constant float
    offset of 2e-7 (a few eps32 of 0.5): without a resolution the paired test
    rejects them (t in the hundreds); with a relative resolution of 1e-5 (the
    validation's is (n + 64) eps32) they pass, and a 1 % difference still fails."""
    rng = np.random.default_rng(5)
    every = {"all": np.ones((16, 16), bool)}
    ref, test = _paired_batches(rng, own_sd=1e-9, offset=2e-7)
    assert not S.paired_region_test(ref, test, regions=every).passed
    assert S.paired_region_test(ref, test, regions=every, resolution=1e-5).passed
    ref, test = _paired_batches(rng, own_sd=1e-9, bias=0.01)
    assert not S.paired_region_test(ref, test, regions=every, resolution=1e-5).passed
    with pytest.raises(ValueError, match="B >= 2"):
        S.paired_region_test(ref[:1], test[:1], regions=every)
    with pytest.raises(ValueError, match="resolution must be finite"):
        S.paired_region_test(ref, test, regions=every, resolution=-1.0)
