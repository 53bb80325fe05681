"""Tests of compare.analysis.metrics, numbered from simple to hard.

Reference values are written into the tests: identical images, constant
offsets with their closed-form MSE / bias / PSNR, the Sharma, Wu and Dalal
(2005) CIEDE2000 table, and direct calls of scikit-image and flip-evaluator
for SSIM, PSNR and FLIP.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from compare.analysis import metrics as M
from compare.io.display import to_display

LINEAR = [M.mse, M.rmse, M.mae, M.relative_mse, M.bias, M.energy_ratio]
DISPLAY = [M.psnr, M.ssim, M.flip]
ALL_FUNCS = LINEAR + DISPLAY + [M.delta_e, M.hdr_flip]


def _images(h=24, w=20, seed=0):
    rng = np.random.default_rng(seed)
    ref = rng.uniform(0.05, 0.9, (h, w, 3))
    test = np.clip(ref * rng.uniform(0.9, 1.1, ref.shape) + 0.01, 0.0, None)
    return ref, test


def _srgb(x):
    """IEC 61966-2-1 sRGB encoding, typed out (independent of colour-science)."""
    x = np.asarray(x, dtype=np.float64)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)


# ----------------------------------------------------------------------------
# 01: input validation


@pytest.mark.parametrize("func", ALL_FUNCS)
def test01_mismatched_shapes(func):
    ref, test = _images()
    with pytest.raises(
        ValueError, match=r"reference and test differ in shape: \(24, 20, 3\) vs \(24, 19, 3\)"
    ):
        func(ref, test[:, :19])


@pytest.mark.parametrize("func", ALL_FUNCS)
def test01_not_rgb(func):
    ref, _ = _images()
    with pytest.raises(
        ValueError, match=r"reference must be an H x W x 3 image, got shape \(24, 20\)"
    ):
        func(ref[..., 0], ref[..., 0])
    with pytest.raises(
        ValueError, match=r"test must be an H x W x 3 image, got shape \(24, 20, 4\)"
    ):
        func(ref, np.concatenate([ref, ref[..., :1]], axis=-1))


@pytest.mark.parametrize("func", ALL_FUNCS)
@pytest.mark.parametrize("which", ["reference", "test"])
def test01_non_finite(func, which):
    ref, test = _images()
    bad = (ref if which == "reference" else test).copy()
    bad[2, 3, 0] = np.nan
    bad[2, 3, 1] = np.inf
    bad[5, 7, 2] = -np.inf
    args = (bad, test) if which == "reference" else (ref, bad)
    with pytest.raises(
        ValueError,
        match=rf"{which} has non-finite values in 2 pixel\(s\) "
        r"\(1 NaN, 2 \+/-Inf channel values\), first at \(y, x\) = \(2, 3\)",
    ):
        func(*args)


@pytest.mark.parametrize("func", ALL_FUNCS)
def test01_negative(func):
    ref, test = _images()
    test = test.copy()
    test[4, 1, 1] = -0.25
    test[9, 9, 0] = -0.5
    with pytest.raises(
        ValueError,
        match=r"test has negative radiance in 2 pixel\(s\) \(min -0.5\), "
        r"first at \(y, x\) = \(4, 1\); radiance must be >= 0",
    ):
        func(ref, test)


@pytest.mark.parametrize("func", ALL_FUNCS)
def test01_bad_masks(func):
    ref, test = _images()
    with pytest.raises(
        ValueError,
        match=r"mask must have shape \(H, W\) = \(24, 20\) to match the images, got \(24, 20, 3\)",
    ):
        func(ref, test, mask=np.ones(ref.shape, bool))
    with pytest.raises(ValueError, match=r"mask must be boolean, got dtype float64"):
        func(ref, test, mask=np.ones(ref.shape[:2]))
    with pytest.raises(
        ValueError, match=r"mask selects no pixels \(all False\): nothing to compare"
    ):
        func(ref, test, mask=np.zeros(ref.shape[:2], bool))


def test01_degenerate_references():
    black = np.zeros((16, 16, 3))
    with pytest.raises(ValueError, match="reference's mean luminance is 0"):
        M.energy_ratio(black, black + 0.1)
    # flip-evaluator exits the whole process on a black HDR reference; we refuse first.
    with pytest.raises(ValueError, match="reference is black everywhere"):
        M.hdr_flip(black, black + 0.1)
    with pytest.raises(ValueError, match="at least 7 x 7 pixels"):
        M.ssim(np.ones((5, 9, 3)), np.ones((5, 9, 3)))
    with pytest.raises(ValueError, match="eps must be > 0"):
        M.relative_mse(black, black, eps=0.0)


# ----------------------------------------------------------------------------
# 02: identical images


def test02_identical_images_give_zero_error():
    ref, _ = _images()
    res = M.compute_all(ref, ref.copy())
    for name in (
        "mse",
        "rmse",
        "mae",
        "relative_mse",
        "bias",
        "delta_e_mean",
        "delta_e_median",
        "delta_e_p95",
        "flip",
        "hdr_flip",
    ):
        assert res[name].value == 0.0, name
    assert res["psnr"].value == math.inf
    assert res["ssim"].value == pytest.approx(1.0, abs=1e-12)
    assert res["energy_ratio"].value == pytest.approx(1.0, abs=1e-15)
    for name, emap in M.error_maps(ref, ref.copy()).items():
        assert emap.shape == ref.shape[:2] and np.all(emap == 0.0), name


# ----------------------------------------------------------------------------
# 03: closed-form reference values


def _offset_pair(c=0.05, r0=0.2):
    ref = np.full((16, 12, 3), r0)
    return ref, ref + c


def _check_constant_offset(mse_fn):
    """The MSE of a constant offset c is c^2, whatever the image size."""
    for c, shape in ((0.05, (16, 12, 3)), (0.3, (7, 9, 3))):
        ref = np.full(shape, 0.2)
        assert mse_fn(ref, ref + c).value == pytest.approx(c * c, rel=1e-12)


def test03_constant_offset_exact_values():
    c, r0 = 0.05, 0.2
    ref, test = _offset_pair(c, r0)
    _check_constant_offset(M.mse)
    assert M.rmse(ref, test).value == pytest.approx(c, rel=1e-12)
    assert M.mae(ref, test).value == pytest.approx(c, rel=1e-12)
    assert M.bias(ref, test).value == pytest.approx(c, rel=1e-12)
    assert M.bias(test, ref).value == pytest.approx(-c, rel=1e-12)
    assert M.relative_mse(ref, test).value == pytest.approx(c * c / (r0 * r0 + 1e-2), rel=1e-12)
    assert M.relative_mse(ref, test, eps=0.5).params["eps"] == 0.5
    assert M.energy_ratio(ref, test).value == pytest.approx((r0 + c) / r0, rel=1e-12)
    # PSNR: display values by the typed-out sRGB formula, data range 1.
    d = float(_srgb(r0 + c) - _srgb(r0))
    assert M.psnr(ref, test).value == pytest.approx(-20.0 * math.log10(d), rel=1e-10)
    # exposure in stops: +1 stop doubles the radiance before display.
    d1 = float(_srgb(2 * (r0 + c)) - _srgb(2 * r0))
    assert M.psnr(ref, test, exposure=1.0).value == pytest.approx(-20.0 * math.log10(d1), rel=1e-10)


def test03_wrong_mse_is_rejected():
    """The constant-offset check must be able to fail: sum instead of mean, no square."""

    def mse_sum(r, t):
        return M.MetricResult("mse", float(np.sum((t - r) ** 2)))

    def mse_abs(r, t):
        return M.MetricResult("mse", float(np.mean(np.abs(t - r))))

    for wrong in (mse_sum, mse_abs):
        with pytest.raises(AssertionError):
            _check_constant_offset(wrong)


def test03_energy_ratio_uses_rec709_weights():
    ref = np.ones((4, 4, 3))
    test = np.zeros((4, 4, 3))
    for c, w in enumerate((0.212671, 0.715160, 0.072169)):  # Mitsuba's mi.luminance
        t = test.copy()
        t[..., c] = 1.0
        assert M.energy_ratio(ref, t).value == pytest.approx(w, rel=1e-12)


# ----------------------------------------------------------------------------
# 04: masks


def test04_mask_equals_cropping_for_pointwise_metrics():
    ref, test = _images()
    mask = np.zeros(ref.shape[:2], bool)
    mask[3:11, 4:15] = True
    sub_r, sub_t = ref[3:11, 4:15], test[3:11, 4:15]
    for f in LINEAR + [M.psnr]:
        assert f(ref, test, mask=mask).value == pytest.approx(f(sub_r, sub_t).value, rel=1e-12), (
            f.__name__
        )
        assert f(ref, test, mask=mask).params["pixels"] == mask.sum()
    full, sub = M.delta_e(ref, test, mask=mask), M.delta_e(sub_r, sub_t)
    for k in full:
        assert full[k].value == pytest.approx(sub[k].value, rel=1e-12)


def test04_changes_outside_the_mask_do_not_matter():
    ref, test = _images()
    mask = np.ones(ref.shape[:2], bool)
    mask[:, :5] = False
    other = test.copy()
    other[:, :5] = 7.0
    for f in LINEAR + [M.psnr]:
        assert f(ref, test, mask=mask).value == pytest.approx(
            f(ref, other, mask=mask).value, rel=1e-12
        )


def test04_all_true_mask_equals_no_mask():
    ref, test = _images()
    everything = np.ones(ref.shape[:2], bool)
    for f in LINEAR + DISPLAY + [M.hdr_flip]:
        assert f(ref, test, mask=everything).value == pytest.approx(
            f(ref, test).value, rel=1e-12, abs=1e-12
        ), f.__name__


def test04_masked_ssim_and_flip_average_their_maps():
    from skimage.metrics import structural_similarity

    ref, test = _images()
    mask = np.zeros(ref.shape[:2], bool)
    mask[2:20, 6:18] = True
    dr, dt = to_display(ref), to_display(test)
    _, smap = structural_similarity(dr, dt, channel_axis=-1, data_range=1.0, full=True)
    inner = mask.copy()
    inner[:3], inner[-3:], inner[:, :3], inner[:, -3:] = False, False, False, False
    assert M.ssim(ref, test, mask=mask).value == pytest.approx(smap[inner].mean(), rel=1e-12)
    fmap = M.flip_map(ref, test)
    assert M.flip(ref, test, mask=mask).value == pytest.approx(fmap[mask].mean(), rel=1e-12)
    corner = np.zeros_like(mask)
    corner[:2, :2] = True
    with pytest.raises(ValueError, match="farther than 3 pixels from the image border"):
        M.ssim(ref, test, mask=corner)


# ----------------------------------------------------------------------------
# 05: scale, precision and units


def test05_scale_behaviour():
    ref, test = _images()
    k = 3.0
    assert M.mse(k * ref, k * test).value == pytest.approx(
        k * k * M.mse(ref, test).value, rel=1e-12
    )
    for f in (M.rmse, M.mae, M.bias):
        assert f(k * ref, k * test).value == pytest.approx(k * f(ref, test).value, rel=1e-12)
    assert M.energy_ratio(k * ref, k * test).value == pytest.approx(
        M.energy_ratio(ref, test).value, rel=1e-12
    )
    # relative MSE is scale-free once eps carries radiance-squared units.
    assert M.relative_mse(k * ref, k * test, eps=k * k * 1e-2).value == pytest.approx(
        M.relative_mse(ref, test).value, rel=1e-12
    )
    # exposure E stops on the display metrics == radiance times 2**E.
    for f in (M.psnr, M.ssim, M.flip):
        assert f(ref, test, exposure=-1.0).value == pytest.approx(
            f(0.5 * ref, 0.5 * test).value, rel=1e-9
        )
    dk = M.delta_e(ref, test, exposure=-1.0)["delta_e_mean"].value
    assert dk == pytest.approx(M.delta_e(0.5 * ref, 0.5 * test)["delta_e_mean"].value, rel=1e-12)


def test05_the_two_epsilons_carry_two_units():
    """relative_mse adds eps to r^2 (radiance squared), the relative error map to
    r (radiance): scaling the images by k keeps each only with its own scaling of
    eps, k^2 for the MSE and k for the map, and not with the other one."""
    ref, test = _images()
    k = 5.0
    base_mse = M.relative_mse(ref, test, eps=0.02).value
    assert M.relative_mse(k * ref, k * test, eps=k * k * 0.02).value == pytest.approx(
        base_mse, rel=1e-12
    )
    assert M.relative_mse(k * ref, k * test, eps=k * 0.02).value != pytest.approx(
        base_mse, rel=1e-3
    )
    base_map = M.relative_error_map(ref, test, eps=0.02)
    np.testing.assert_allclose(
        M.relative_error_map(k * ref, k * test, eps=k * 0.02), base_map, rtol=1e-12
    )
    assert not np.allclose(
        M.relative_error_map(k * ref, k * test, eps=k * k * 0.02), base_map, rtol=1e-3
    )


def test05_float32_input_accumulates_in_float64():
    ref, test = _images(64, 64)
    r32, t32 = ref.astype(np.float32), test.astype(np.float32)
    expect = np.mean((t32.astype(np.float64) - r32.astype(np.float64)) ** 2)
    assert M.mse(r32, t32).value == expect
    assert isinstance(M.mse(r32, t32).value, float)


# ----------------------------------------------------------------------------
# 06-07: PSNR and SSIM against scikit-image


def test06_psnr_matches_scikit_image():
    from skimage.metrics import peak_signal_noise_ratio

    ref, test = _images()
    for e in (0.0, 1.5):
        want = peak_signal_noise_ratio(
            to_display(ref, exposure=e), to_display(test, exposure=e), data_range=1.0
        )
        assert M.psnr(ref, test, exposure=e).value == pytest.approx(want, rel=1e-12)


def test07_ssim_matches_scikit_image():
    from skimage.metrics import structural_similarity

    ref, test = _images(32, 40, seed=3)
    for kw in ({}, {"win_size": 5}, {"gaussian_weights": True}):
        want = structural_similarity(
            to_display(ref), to_display(test), channel_axis=-1, data_range=1.0, **kw
        )
        got = M.ssim(ref, test, **kw)
        assert got.value == pytest.approx(want, rel=1e-12)
        assert got.params["data_range"] == 1.0


# ----------------------------------------------------------------------------
# 08-09: CIEDE2000


# Sharma, Wu and Dalal (2005), Table 1: L1 a1 b1, L2 a2 b2, dE00 (4 decimals).
SHARMA_2005 = [
    (50.0000, 2.6772, -79.7751, 50.0000, 0.0000, -82.7485, 2.0425),
    (50.0000, 3.1571, -77.2803, 50.0000, 0.0000, -82.7485, 2.8615),
    (50.0000, 2.8361, -74.0200, 50.0000, 0.0000, -82.7485, 3.4412),
    (50.0000, -1.3802, -84.2814, 50.0000, 0.0000, -82.7485, 1.0000),
    (50.0000, -1.1848, -84.8006, 50.0000, 0.0000, -82.7485, 1.0000),
    (50.0000, -0.9009, -85.5211, 50.0000, 0.0000, -82.7485, 1.0000),
    (50.0000, 0.0000, 0.0000, 50.0000, -1.0000, 2.0000, 2.3669),
    (50.0000, -1.0000, 2.0000, 50.0000, 0.0000, 0.0000, 2.3669),
    (50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0009, 7.1792),
    (50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0010, 7.1792),
    (50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0011, 7.2195),
    (50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0012, 7.2195),
    (50.0000, -0.0010, 2.4900, 50.0000, 0.0009, -2.4900, 4.8045),
    (50.0000, -0.0010, 2.4900, 50.0000, 0.0010, -2.4900, 4.8045),
    (50.0000, -0.0010, 2.4900, 50.0000, 0.0011, -2.4900, 4.7461),
    (50.0000, 2.5000, 0.0000, 50.0000, 0.0000, -2.5000, 4.3065),
    (50.0000, 2.5000, 0.0000, 73.0000, 25.0000, -18.0000, 27.1492),
    (50.0000, 2.5000, 0.0000, 61.0000, -5.0000, 29.0000, 22.8977),
    (50.0000, 2.5000, 0.0000, 56.0000, -27.0000, -3.0000, 31.9030),
    (50.0000, 2.5000, 0.0000, 58.0000, 24.0000, 15.0000, 19.4535),
    (50.0000, 2.5000, 0.0000, 50.0000, 3.1736, 0.5854, 1.0000),
    (50.0000, 2.5000, 0.0000, 50.0000, 3.2972, 0.0000, 1.0000),
    (50.0000, 2.5000, 0.0000, 50.0000, 1.8634, 0.5757, 1.0000),
    (50.0000, 2.5000, 0.0000, 50.0000, 3.2592, 0.3350, 1.0000),
    (60.2574, -34.0099, 36.2677, 60.4626, -34.1751, 39.4387, 1.2644),
    (63.0109, -31.0961, -5.8663, 62.8187, -29.7946, -4.0864, 1.2630),
    (61.2901, 3.7196, -5.3901, 61.4292, 2.2480, -4.9620, 1.8731),
    (35.0831, -44.1164, 3.7933, 35.0232, -40.0716, 1.5901, 1.8645),
    (22.7233, 20.0904, -46.6940, 23.0331, 14.9730, -42.5619, 2.0373),
    (36.4612, 47.8580, 18.3852, 36.2715, 50.5065, 21.2231, 1.4146),
    (90.8027, -2.0831, 1.4410, 91.1528, -1.6435, 0.0447, 1.4441),
    (90.9257, -0.5406, -0.9208, 88.6381, -0.8985, -0.7239, 1.5381),
    (6.7747, -0.2908, -2.4247, 5.8714, -0.0985, -2.2286, 0.6377),
    (2.0776, 0.0795, -1.1350, 0.9033, -0.0636, -0.5514, 0.9082),
]


def _sharma():
    t = np.array(SHARMA_2005)
    return t[:, 0:3], t[:, 3:6], t[:, 6]


def _check_sharma(delta_fn):
    lab1, lab2, want = _sharma()
    assert len(want) == 34
    np.testing.assert_allclose(delta_fn(lab1, lab2), want, rtol=0, atol=5e-5)
    np.testing.assert_allclose(delta_fn(lab2, lab1), want, rtol=0, atol=5e-5)  # symmetric


def test08_ciede2000_reproduces_sharma_2005():
    _check_sharma(M.delta_e_lab)


def test08_sharma_table_rejects_a_wrong_formula():
    import colour

    with pytest.raises(AssertionError):
        _check_sharma(lambda a, b: colour.delta_E(a, b, method="CIE 1976"))
    with pytest.raises(AssertionError):
        _check_sharma(lambda a, b: colour.delta_E(a, b, method="CIE 1994"))


def test08_delta_e_lab_n_dimensional_and_non_finite():
    lab1, lab2, want = _sharma()
    got = M.delta_e_lab(lab1.reshape(2, 17, 3), lab2.reshape(2, 17, 3))
    assert got.shape == (2, 17)
    np.testing.assert_allclose(got.ravel(), M.delta_e_lab(lab1, lab2), rtol=0, atol=1e-12)
    # broadcasting one colour against many
    np.testing.assert_allclose(
        M.delta_e_lab(lab1[0], lab2[:1].repeat(3, 0)), [want[0]] * 3, atol=5e-5
    )
    with np.errstate(invalid="ignore"):
        out = M.delta_e_lab([[np.nan, 0, 0], [np.inf, 0, 0]], [[50, 0, 0], [50, 0, 0]])
    assert out.shape == (2,) and not np.isfinite(out).any()  # no crash, no fake number
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 3\)"):
        M.delta_e_lab(np.zeros((4, 2)), np.zeros((4, 2)))


def test09_delta_e_image_path():
    # display white is L* = 100 under the stated D65 white
    lab_white = M.display_to_lab(np.ones(3))
    assert lab_white[0] == pytest.approx(100.0, abs=1e-9)
    assert abs(lab_white[1]) < 0.01 and abs(lab_white[2]) < 0.01
    # a uniform image pair goes through to_display -> Lab -> delta_e_lab
    ref, test = np.full((8, 8, 3), [0.2, 0.3, 0.4]), np.full((8, 8, 3), [0.25, 0.3, 0.35])
    want = M.delta_e_lab(
        M.display_to_lab(to_display(ref[0, 0])), M.display_to_lab(to_display(test[0, 0]))
    )
    emap = M.delta_e_map(ref, test)
    np.testing.assert_allclose(emap, want, rtol=1e-12)
    ref, test = _images()
    emap = M.delta_e_map(ref, test)
    stats = M.delta_e(ref, test)
    assert stats["delta_e_mean"].value == pytest.approx(emap.mean(), rel=1e-12)
    assert stats["delta_e_median"].value == pytest.approx(np.median(emap), rel=1e-12)
    assert stats["delta_e_p95"].value == pytest.approx(np.percentile(emap, 95), rel=1e-12)
    assert stats["delta_e_p95"].params["illuminant"] == "D65 (CIE 1931 2 degree)"


# ----------------------------------------------------------------------------
# 10: FLIP against flip-evaluator


def test10_ldr_flip_matches_flip_evaluator():
    import flip_evaluator

    ref, test = _images(32, 40, seed=5)
    fmap, mean, params = flip_evaluator.evaluate(
        to_display(ref).astype(np.float32),
        to_display(test).astype(np.float32),
        "LDR",
        applyMagma=False,
    )
    got = M.flip(ref, test)
    # FLIP averages in float32, we in float64 over its float32 map.
    assert got.value == pytest.approx(mean, rel=1e-5)
    np.testing.assert_array_equal(M.flip_map(ref, test), fmap[..., 0].astype(np.float64))
    assert got.params["flip"]["ppd"] == pytest.approx(params["ppd"])
    assert got.params["flip"]["tonemapper"] == params["tonemapper"]
    assert M.flip(ref, test, ppd=30.0).params["flip"]["ppd"] == pytest.approx(30.0)


def test10_hdr_flip_matches_flip_evaluator_and_records_exposures():
    import flip_evaluator

    ref, test = _images(32, 40, seed=6)
    ref, test = 4.0 * ref, 4.0 * test  # HDR: values above 1
    fmap, mean, params = flip_evaluator.evaluate(
        ref.astype(np.float32), test.astype(np.float32), "HDR", applyMagma=False
    )
    got, gmap = M.hdr_flip(ref, test, return_map=True)
    assert got.value == pytest.approx(mean, rel=1e-5)
    np.testing.assert_array_equal(gmap, fmap[..., 0].astype(np.float64))
    for key in ("startExposure", "stopExposure", "numExposures"):
        assert got.params["flip"][key] == pytest.approx(params[key])
    fixed = M.hdr_flip(ref, test, start_exposure=-2.0, stop_exposure=1.0)
    assert (
        fixed.params["flip"]["startExposure"] == -2.0
        and fixed.params["flip"]["stopExposure"] == 1.0
    )
    with pytest.raises(ValueError, match="give both"):
        M.hdr_flip(ref, test, start_exposure=-2.0)
    with pytest.raises(ValueError, match="must be <="):
        M.hdr_flip(ref, test, start_exposure=2.0, stop_exposure=1.0)


@pytest.mark.parametrize("shape", [(32, 40), (33, 41), (7, 5), (1, 2)])
def test10_compared_exposure_range_is_flips_own_rule(shape):
    """On a whole image, the range from the probe equals flip-evaluator's own
    choice exactly (even and odd pixel counts: FLIP's median is element n // 2)."""
    import flip_evaluator

    ref, _ = _images(*shape, seed=7)
    ref = (8.0 * ref**3).astype(np.float32)
    ref[0, 0] = 300.0
    _, _, params = flip_evaluator.evaluate(ref, ref, "HDR", applyMagma=False)
    got = M.compared_exposure_range(ref, np.ones(shape, bool))
    assert got == {
        "startExposure": params["startExposure"],
        "stopExposure": params["stopExposure"],
        "numExposures": int(params["numExposures"]),
    }


def test10_hdr_flip_range_comes_from_the_compared_pixels():
    """A left-out emitter does not stretch the exposure range: the same range and
    mean whether the masked pixels hold 10 or 1e5; FLIP's default (many more
    exposures) without the mask; the default again when the mask keeps all."""
    ref, test = _images(32, 40, seed=8)
    mask = np.ones((32, 40), bool)
    mask[:4, :4] = False
    results = []
    for peak in (10.0, 1e5):
        r, t = ref.copy(), test.copy()
        r[:4, :4] = t[:4, :4] = peak
        results.append(M.hdr_flip(r, t, mask=mask))
        whole = M.hdr_flip(r, t)
        assert whole.params["exposure_range"].startswith("FLIP's default")
        assert M.hdr_flip(r, t, mask=np.ones_like(mask)).params["flip"] == whole.params["flip"]
    a, b = results
    assert a.params["flip"] == b.params["flip"] and a.value == pytest.approx(b.value, rel=1e-6)
    assert a.params["exposure_range"] == "FLIP's rule on the compared pixels"
    assert whole.params["flip"]["numExposures"] >= a.params["flip"]["numExposures"] + 10
    black = np.zeros_like(ref)
    black[:4, :4] = 5.0
    with pytest.raises(M.UndefinedMetricError, match="black on every compared pixel"):
        M.hdr_flip(black, black, mask=mask)


# ----------------------------------------------------------------------------
# 11-12: maps, compute_all and JSON


def test11_error_maps():
    ref, test = _images()
    maps = M.error_maps(ref, test, exposure=0.5)
    assert set(maps) == {"absolute", "relative", "delta_e", "flip"}
    np.testing.assert_allclose(maps["absolute"], np.abs(test - ref).mean(-1), rtol=1e-15)
    np.testing.assert_allclose(
        maps["relative"], (np.abs(test - ref) / (ref + 1e-2)).mean(-1), rtol=1e-15
    )
    np.testing.assert_array_equal(maps["delta_e"], M.delta_e_map(ref, test, exposure=0.5))
    np.testing.assert_array_equal(maps["flip"], M.flip_map(ref, test, exposure=0.5))
    for emap in maps.values():
        assert emap.shape == ref.shape[:2] and emap.dtype == np.float64
    # the absolute map's mean is the MAE
    assert maps["absolute"].mean() == pytest.approx(M.mae(ref, test).value, rel=1e-12)


def test12_compute_all_and_json():
    ref, test = _images()
    res = M.compute_all(ref, test, exposure=0.5)
    assert list(res) == [
        "mse",
        "rmse",
        "mae",
        "relative_mse",
        "bias",
        "energy_ratio",
        "psnr",
        "ssim",
        "delta_e_mean",
        "delta_e_median",
        "delta_e_p95",
        "flip",
        "hdr_flip",
    ]
    assert all(r.name == k for k, r in res.items())
    assert res["psnr"].params["exposure"] == 0.5 and res["flip"].params["exposure"] == 0.5
    text = json.dumps(M.results_to_json(res), allow_nan=False)
    back = json.loads(text)
    assert back["mse"]["value"] == res["mse"].value
    assert back["flip"]["params"]["flip"]["startExposure"] == "inf"  # LDR reports inf exposures
    same = M.results_to_json(M.compute_all(ref, ref))
    assert same["psnr"]["value"] == "inf" and float(same["psnr"]["value"]) == math.inf
    assert "hdr_flip" not in M.compute_all(ref, test, include_hdr_flip=False)
    with pytest.raises(dataclasses_frozen()):
        res["mse"].value = 1.0


def dataclasses_frozen():
    import dataclasses

    return dataclasses.FrozenInstanceError
