"""compare.analysis.flip against flip-evaluator, the library it stands in for.

The module follows flip-evaluator 1.7's C++ step by step in float32; what
differs is the order of float32 sums and rounding, which FLIP's (.)^0.7 of
the colour difference magnifies where two images almost agree. Measured on
the suite's preview images (every variant against its reference, LDR at the
scene's exposure and HDR): maps within 1.2e-4 of the library's (at pixels
whose FLIP is itself a few 1e-4, or 0 on one side), means within 6e-6
relative, or 7.5e-7 absolute on lambert_plane, whose FLIP of about 1e-5 is
that rounding alone; exposure ranges equal.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from compare.analysis import flip as F

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
flip_evaluator = pytest.importorskip("flip_evaluator")

#: How far a map may be from flip-evaluator's (module docstring).
MAP_ATOL = 2e-4


def _pair(h, w, seed, scale=1.0):
    rng = np.random.default_rng(seed)
    ref = rng.random((h, w, 3)).astype(np.float32)
    ref[h // 3:h // 2] *= 0.05                        # a dark band and smooth structure
    test = np.clip(ref + rng.normal(0.0, 0.05, ref.shape), 0.0, None).astype(np.float32)
    return (scale * ref).astype(np.float32), (scale * test).astype(np.float32)


def _library(ref, test, mode, **parameters):
    fmap, mean, used = flip_evaluator.evaluate(ref, test, mode, applyMagma=False,
                                               parameters=parameters)
    return fmap[..., 0], mean, used


@pytest.mark.parametrize("shape", [(32, 40), (7, 5), (1, 1), (50, 23)])
def test_ldr_map_matches_flip_evaluator(shape):
    ref, test = _pair(*shape, seed=1)
    want, mean, _ = _library(ref, test, "LDR")
    got = F.ldr_flip_map(ref, test)
    assert got.shape == shape and got.dtype == np.float32
    np.testing.assert_allclose(got, want, rtol=0, atol=MAP_ATOL)
    assert float(got.mean(dtype=np.float64)) == pytest.approx(mean, rel=1e-4, abs=1e-6)


@pytest.mark.parametrize("tonemapper", ["aces", "reinhard", "hable", "ACES", "Reinhard"])
def test_hdr_map_and_exposures_match_flip_evaluator(tonemapper):
    ref, test = _pair(24, 36, seed=2, scale=8.0)
    want, mean, used = _library(ref, test, "HDR", tonemapper=tonemapper)
    got, params = F.hdr_flip_map(ref, test, tonemapper=tonemapper)
    np.testing.assert_allclose(got, want, rtol=0, atol=MAP_ATOL)
    assert float(got.mean(dtype=np.float64)) == pytest.approx(mean, rel=1e-4)
    for key in ("startExposure", "stopExposure", "numExposures", "ppd"):
        assert params[key] == pytest.approx(float(used[key]), rel=1e-6), key
    assert params["tonemapper"] == used["tonemapper"] == tonemapper


def test_hdr_explicit_range_and_ppd():
    ref, test = _pair(20, 30, seed=3, scale=3.0)
    want, _, used = _library(ref, test, "HDR", startExposure=-3.0, stopExposure=2.5,
                             numExposures=4, ppd=30.0)
    got, params = F.hdr_flip_map(ref, test, 30.0, start=-3.0, stop=2.5, num=4)
    np.testing.assert_allclose(got, want, rtol=0, atol=MAP_ATOL)
    assert params["numExposures"] == 4 and params["ppd"] == 30.0


def test_exposure_range_is_flip_evaluators_to_the_bit():
    for seed, dark in ((4, 0.0), (5, 1e-9), (6, 0.3)):
        ref, _ = _pair(16, 16, seed=seed, scale=5.0)
        ref[4:] = dark                                  # most pixels dark: the median
        _, _, used = _library(ref, ref, "HDR")
        start, stop = F.exposure_range(ref)
        assert (start, stop) == (used["startExposure"], used["stopExposure"])


def test_identical_images_give_zero_and_black_stays_defined():
    ref, _ = _pair(16, 24, seed=7, scale=4.0)
    assert not F.hdr_flip_map(ref, ref.copy())[0].any()
    assert not F.ldr_flip_map(np.clip(ref, 0, 1), np.clip(ref, 0, 1)).any()
    faint = np.full((8, 8, 3), 1e-9, np.float32)        # brightest below float32's epsilon
    with pytest.raises(F.EmptyExposureRange):
        F.hdr_flip_map(faint, faint)


def test_reference_half_is_kept_by_content():
    ref, test = _pair(18, 22, seed=8, scale=2.0)
    first = F.hdr_flip_map(ref, test)[0]
    again = F.hdr_flip_map(ref.copy(), test)[0]          # another array, same content
    np.testing.assert_array_equal(first, again)
    other = ref.copy()
    other[0, 0] += 1.0                                  # same shape, other content
    want = _library(other, test, "HDR")[0]
    np.testing.assert_allclose(F.hdr_flip_map(other, test)[0], want, rtol=0, atol=MAP_ATOL)


def test_blocks_of_exposures_give_the_same_map(monkeypatch):
    ref, test = _pair(12, 14, seed=9, scale=6.0)
    whole = F.hdr_flip_map(ref, test)[0]
    monkeypatch.setattr(F, "BLOCK_ELEMENTS", 12 * 14 * 2)     # two exposures a block
    monkeypatch.setattr(F, "_CACHE", {})
    np.testing.assert_allclose(F.hdr_flip_map(ref, test)[0], whole, rtol=0, atol=1e-7)


def test_one_blas_thread_restores_the_count():
    lib = F._openblas()
    if lib is None:
        pytest.skip("numpy's OpenBLAS not found")
    before = lib[0]()
    with F.one_blas_thread():
        assert lib[0]() == 1
    assert lib[0]() == before


def test_regions_leave_out_only_zeros_and_repeats():
    """The test's half is computed where FLIP can change its maximum: a test that
    differs from the reference in one corner only, and images that saturate at
    the high exposures, give the whole images' map (compare.analysis.flip's own
    whole computation, flip_of_halves of the two full halves)."""
    ref, _ = _pair(64, 80, seed=10, scale=3.0)
    test = ref.copy()
    test[50:60, 60:75] *= 1.5                           # a local difference
    start, stop = F.exposure_range(ref)
    levels = F.exposures(start, stop)
    whole = None
    for r, t in zip(F.hdr_half(ref, levels), F.hdr_half(test, levels)):
        block = F.flip_of_halves(r, t)
        whole = block if whole is None else np.maximum(whole, block)
    got = F.hdr_flip_map(ref, test)[0]
    np.testing.assert_allclose(got, whole, rtol=0, atol=MAP_ATOL)
    assert not got[:20, :30].any()                      # far from the difference: exactly 0
    assert not whole[:20, :30].any()
    np.testing.assert_allclose(got, _library(ref, test, "HDR")[0], rtol=0, atol=MAP_ATOL)
