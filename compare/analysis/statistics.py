"""Statistics for comparisons against noisy (Monte Carlo) references.

A path-traced pixel is the mean of ``spp`` per-sample values, so it carries
noise: its variance is known from the per-sample moments, and every metric
against it has an uncertainty. This module turns moments into variances,
variances into a debiased MSE and confidence intervals, and pairs of images
into per-pixel, per-block or per-region hypothesis tests "these two renderers
converge to the same image" (:func:`welch_test`, :func:`z_test`,
:func:`region_test`, and :func:`paired_region_test` over paired batch means).

Mitsuba's ``moment`` integrator (measured with Mitsuba 3.9.1, llvm_ad_rgb)
--------------------------------------------------------------------------
``{"type": "moment", "nested": {"type": "direct"}}`` makes ``mi.render``
return an (H, W, 9) tensor whose channels are, in order
(:data:`MOMENT_CHANNELS`)::

    R, G, B,                              the nested integrator's image
    nested.X, nested.Y, nested.Z,         first moment  m1 = mean of samples
    m2_nested.X, m2_nested.Y, m2_nested.Z second moment m2 = mean of squares

The moments are in CIE XYZ even in an ``*_rgb`` variant: ``m1`` equals
``RGB @ RGB_TO_XYZ.T`` with Mitsuba's matrix :data:`RGB_TO_XYZ` (to 5e-8).
The AOV names follow the dictionary *key* of the nested integrator: with
``{"type": "moment", "inner": {...}}`` they are ``inner.X`` and
``m2_inner.X``. ``[f.name for f in film.bitmap().struct_()]`` gives the
tensor's channel order (pass it as ``channel_names`` to
:func:`split_moments`); ``bitmap.split()`` returns the layers in another
order, ``'<root>', 'm2_nested', 'nested'``, so never index its result. With a box
reconstruction filter every sample lands in exactly one pixel, so ``m1`` and
``m2`` are plain per-pixel sample means; wider filters spread samples over
neighbours and make the variance formula approximate (and pixels correlated).
RGB variances are not available from these moments (that needs the RGB
covariance): use :func:`mean_and_variance_of_passes` over independent
renders (distinct seeds), or test in XYZ (:func:`rgb_to_xyz` for the test
image).

Conventions
-----------
- Images: arrays (H, W, C) of pixel means, float; variances ``var_*`` are
  variances *of the pixel mean* (not of one sample), same shape, >= 0.
- ``spp``: samples per pixel, a scalar or an (H, W) array.
- Sample variance with ``ddof = 1`` by default: the variance of a pixel's
  mean is ``(m2 - m1^2) / (spp - 1)``, the unbiased estimate Welch's test
  assumes. ``ddof = 0`` gives ``(m2 - m1^2) / spp`` (the plain plug-in
  value, biased low by the factor ``(spp - 1) / spp``, i.e. 25 % at 4 spp).
- Hypothesis tests are two-sided, one test per pixel (or block, or region)
  and channel. A test that tested nothing (every pixel masked, or only black
  zero-variance units) fails: ``FAIL (nothing tested)``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from scipy import stats as _st

from compare.arrays import NonFiniteImage
from compare.colorimetry import MITSUBA_RGB_TO_XYZ
from compare.render.moments import spp_array, variance_of_mean
from compare.analysis.metrics import (
    LUMINANCE_WEIGHTS,
    RELATIVE_MSE_EPS,
    UndefinedMetricError,
    check_images,
    luminance,
    to_jsonable,
)

__all__ = [
    "MOMENT_CHANNELS",
    "RGB_TO_XYZ",
    "RELATIVE_MSE_EPS",
    "Moments",
    "split_moments",
    "rgb_to_xyz",
    "variance_of_mean",
    "mean_and_variance_of_passes",
    "Interval",
    "confidence_intervals",
    "debiased_mse",
    "sidak_alpha",
    "benjamini_hochberg",
    "HypothesisTest",
    "EPS32",
    "ZERO_TOLERANCE",
    "welch_test",
    "z_test",
    "region_test",
    "paired_region_test",
    "luminance_noise",
    "spp_for_noise",
]

#: Channel order of ``mi.render`` with ``{"type": "moment", "nested": ...}``.
MOMENT_CHANNELS = (
    "R",
    "G",
    "B",
    "nested.X",
    "nested.Y",
    "nested.Z",
    "m2_nested.X",
    "m2_nested.Y",
    "m2_nested.Z",
)

#: Linear Rec.709 RGB -> CIE XYZ as Mitsuba uses it (``srgb_to_xyz``), rows X, Y, Z:
#: :data:`compare.colorimetry.MITSUBA_RGB_TO_XYZ` (read-only).
RGB_TO_XYZ = MITSUBA_RGB_TO_XYZ

# RELATIVE_MSE_EPS, the epsilon of the relative MSE ``mean(d^2 / (r^2 + eps))``,
# is the metric's own (imported from compare.analysis.metrics), so an interval's
# value is the metric's value. It is added to a squared radiance: its unit is
# **radiance squared**, (W m^-2 sr^-1)^2, and scaling the images by k leaves the
# relative MSE unchanged only with ``eps = k^2 RELATIVE_MSE_EPS``. Not to be
# confused with an epsilon added to a radiance (``|d| / (r + eps)``, the relative
# error map), which has the unit radiance.


# ----------------------------------------------------------------------------
# Moments and variances


@dataclass(frozen=True)
class Moments:
    """A moment-integrator render split into its parts.

    Attributes
    ----------
    rgb : array (H, W, 3), the nested integrator's linear RGB image.
    m1 : array (H, W, 3), per-pixel mean of per-sample CIE XYZ values.
    m2 : array (H, W, 3), per-pixel mean of squared per-sample XYZ values.
    spp : int or array (H, W), samples per pixel.
    """

    rgb: np.ndarray
    m1: np.ndarray
    m2: np.ndarray
    spp: object

    def variance_of_mean(self, *, ddof: int = 1) -> np.ndarray:
        """XYZ variance of each pixel's mean, :func:`variance_of_mean` of m1, m2.

        Parameters
        ----------
        ddof : int, 1 (default, the unbiased ``(m2 - m1^2) / (spp - 1)``) or 0
            (the plug-in ``(m2 - m1^2) / spp``).

        Returns
        -------
        array (H, W, 3) float64, the variance of each pixel's mean per XYZ
        channel, in radiance^2, >= 0.

        Examples
        --------
        Four samples 0, 1, 0, 1: m1 = 1/2, m2 = 1/2, so the variance of their
        mean is (1/2 - 1/4) / (4 - 1) = 1/12 (1/16 with ``ddof=0``):

        >>> import numpy as np
        >>> half = np.full((1, 1, 3), 0.5)
        >>> m = Moments(rgb=np.zeros((1, 1, 3)), m1=half, m2=half, spp=4)
        >>> v = m.variance_of_mean()
        >>> v.shape, round(float(v[0, 0, 0]), 6), 1 / 12
        ((1, 1, 3), 0.083333, 0.08333333333333333)
        >>> float(m.variance_of_mean(ddof=0)[0, 0, 0])
        0.0625
        """
        return variance_of_mean(self.m1, self.m2, self.spp, ddof=ddof)


def split_moments(image, *, spp, channel_names: Sequence[str] | None = None) -> Moments:
    """Split an (H, W, 9) moment-integrator render into :class:`Moments`.

    Parameters
    ----------
    image : array (H, W, C), e.g. ``np.array(mi.render(scene))``.
    spp : int or array (H, W), the samples per pixel it was rendered with.
    channel_names : the C channel names (e.g.
        ``[f.name for f in film.bitmap().struct_()]``, or a saved EXR's); default :data:`MOMENT_CHANNELS`. Names are matched
        as ``R, G, B``, ``<key>.X/Y/Z`` and ``m2_<key>.X/Y/Z`` for any key.

    Returns
    -------
    Moments
        ``rgb``, ``m1``, ``m2`` as float64 (H, W, 3) (RGB radiance, XYZ
        radiance, XYZ radiance^2) and ``spp`` as given. ``ValueError`` when
        the shape or the channel names do not fit.

    Examples
    --------
    Channels in any order, named after the nested integrator's key ``inner``:

    >>> import numpy as np
    >>> names = ["m2_inner.X", "m2_inner.Y", "m2_inner.Z",
    ...          "inner.X", "inner.Y", "inner.Z", "R", "G", "B"]
    >>> image = np.array([[[0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.25, 0.5, 0.75]]])
    >>> m = split_moments(image, spp=4, channel_names=names)
    >>> m.rgb.tolist(), m.m1.tolist(), m.spp
    ([[[0.25, 0.5, 0.75]]], [[[0.5, 0.5, 0.5]]], 4)
    >>> round(float(m.variance_of_mean()[0, 0, 1]), 6)    # (0.5 - 0.25) / 3
    0.083333
    """
    arr = np.asarray(image, dtype=np.float64)
    names = list(MOMENT_CHANNELS if channel_names is None else channel_names)
    if arr.ndim != 3 or arr.shape[-1] != len(names):
        raise ValueError(
            f"moment image must be H x W x {len(names)} (channels {names}), got shape {arr.shape}"
        )
    m2_idx = [
        i for i, n in enumerate(names) if n.startswith("m2_") and n[-2:] in (".X", ".Y", ".Z")
    ]
    if len(m2_idx) != 3:
        raise ValueError(f"no m2_<key>.X/Y/Z channels among {names}")
    key = names[m2_idx[0]][3:-2]
    try:
        idx = [names.index(c) for c in ("R", "G", "B")]
        m1_idx = [names.index(f"{key}.{c}") for c in "XYZ"]
        m2_idx = [names.index(f"m2_{key}.{c}") for c in "XYZ"]
    except ValueError as exc:
        raise ValueError(f"moment channels incomplete: {exc}; got {names}") from None
    return Moments(arr[..., idx], arr[..., m1_idx], arr[..., m2_idx], spp)


def rgb_to_xyz(rgb) -> np.ndarray:
    """Linear Rec.709 RGB (..., 3) -> CIE XYZ (..., 3) with Mitsuba's :data:`RGB_TO_XYZ`.

    Parameters
    ----------
    rgb : array-like (..., 3), linear Rec.709 RGB (radiance or reflectance).

    Returns
    -------
    array (..., 3) float64, CIE XYZ in the same unit (``rgb @ RGB_TO_XYZ.T``).

    Examples
    --------
    White (1, 1, 1) maps to the sums of the matrix's rows; its Y is 1:

    >>> rgb_to_xyz([1.0, 1.0, 1.0]).round(6).tolist()
    [0.950456, 1.0, 1.088754]
    >>> rgb_to_xyz([[0.0, 1.0, 0.0]]).tolist() == [RGB_TO_XYZ[:, 1].tolist()]
    True
    """
    return np.asarray(rgb, dtype=np.float64) @ RGB_TO_XYZ.T


def mean_and_variance_of_passes(passes) -> tuple[np.ndarray, np.ndarray]:
    """Mean image and variance of that mean from K independent renders.

    ``passes``: array (K, H, W, C), K >= 2 renders with distinct seeds and
    equal spp. Returns ``(mean, var)``, both (H, W, C) float64, with
    ``var = sample_variance(ddof=1) / K``; the route to RGB variances.
    Units: mean in radiance (the passes' unit), var in radiance^2.

    Parameters
    ----------
    passes : array (K, H, W, C), K >= 2, finite, in radiance.

    Returns
    -------
    mean : array (H, W, C) float64, the mean of the K passes (radiance).
    var : array (H, W, C) float64, the variance of that mean (radiance^2).

    Examples
    --------
    Two passes of one pixel, 1 and 3: the mean is 2, the sample variance
    ((1 - 2)^2 + (3 - 2)^2) / (2 - 1) = 2, and the variance of the mean 2 / 2 = 1:

    >>> import numpy as np
    >>> mean, var = mean_and_variance_of_passes(np.array([1.0, 3.0]).reshape(2, 1, 1, 1))
    >>> mean.shape, float(mean[0, 0, 0]), float(var[0, 0, 0])
    ((1, 1, 1), 2.0, 1.0)
    """
    p = np.asarray(passes, dtype=np.float64)
    if p.ndim != 4 or p.shape[0] < 2:
        raise ValueError(f"passes must be K x H x W x C with K >= 2, got shape {p.shape}")
    if not np.isfinite(p).all():
        raise ValueError(f"passes have {int((~np.isfinite(p)).sum())} non-finite values")
    return p.mean(axis=0), p.var(axis=0, ddof=1) / p.shape[0]


def _check_variance(var, shape, name) -> np.ndarray:
    v = np.asarray(var, dtype=np.float64)
    if v.shape != tuple(shape):
        raise ValueError(f"{name} must have the images' shape {tuple(shape)}, got {v.shape}")
    if not np.isfinite(v).all():
        bad = ~np.isfinite(v).all(axis=-1)
        raise NonFiniteImage(name, int(bad.sum()))
    if (v < 0).any():
        raise ValueError(
            f"{name} is negative in {int((v < 0).any(axis=-1).sum())} pixel(s); "
            "variances must be >= 0"
        )
    return v


# ----------------------------------------------------------------------------
# Confidence intervals


@dataclass(frozen=True)
class Interval:
    """A metric estimate with a confidence interval.

    Attributes
    ----------
    name : str, metric key (``"mse"``, ``"debiased_mse"``, ...).
    value : float, the estimate from all pixels.
    low, high : float, the interval's ends.
    level : float, confidence level (0.95).
    method : ``"analytic"`` or ``"bootstrap"``.
    params : dict, what the interval depends on (pixels, blocks, seed, ...).
    """

    name: str
    value: float
    low: float
    high: float
    level: float
    method: str
    params: dict = field(default_factory=dict)

    def contains(self, x: float) -> bool:
        """Whether ``low <= x <= high``."""
        return bool(self.low <= x <= self.high)

    def to_dict(self) -> dict:
        """Plain dict; non-finite floats as strings (see :func:`compare.analysis.metrics.to_jsonable`)."""
        return to_jsonable(
            {
                "name": self.name,
                "value": self.value,
                "low": self.low,
                "high": self.high,
                "level": self.level,
                "method": self.method,
                "params": self.params,
            }
        )


def _block_sums(a: np.ndarray, weight: np.ndarray, block: int):
    """Sums of a (H, W) and of weight (H, W) over block x block tiles, flattened."""
    h, w = a.shape
    hb, wb = -(-h // block), -(-w // block)
    pad = ((0, hb * block - h), (0, wb * block - w))
    sa = np.pad(a, pad).reshape(hb, block, wb, block).sum(axis=(1, 3)).ravel()
    sw = np.pad(weight, pad).reshape(hb, block, wb, block).sum(axis=(1, 3)).ravel()
    return sa, sw


def _ratio_interval(
    name, num, den, mask, *, level, method, block, n_boot, seed, transform=None, params=None
) -> Interval:
    """Interval for R = sum(num) / sum(den) over masked pixels (num, den: (H, W)).

    analytic: normal approximation with the ratio-estimator standard error
    ``SE^2 = N / (N - 1) * sum((num_i - R den_i)^2) / sum(den_i)^2`` (for den = 1
    the usual ``s / sqrt(N)``), treating pixels as independent.
    bootstrap: percentile interval of R over ``n_boot`` resamplings (with
    replacement) of ``block`` x ``block`` pixel tiles, ``default_rng(seed)``
    (:func:`_block_bootstrap_ratio`, scipy's bootstrap on the tile sums).
    Units: R's (numerator unit / denominator unit).
    ``transform`` (monotone increasing) maps value and ends afterwards.
    """
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1), got {level!r}")
    m = np.ones(num.shape, bool) if mask is None else mask
    wgt = m.astype(np.float64)
    a, b = np.where(m, num, 0.0), np.where(m, den, 0.0)
    n = int(m.sum())
    if n < 2:
        raise ValueError(f"{name}: a confidence interval needs at least 2 pixels, got {n}")
    total_b = float(b.sum())
    if total_b == 0.0:
        raise UndefinedMetricError(f"{name}: the denominator sums to 0 over the compared pixels")
    value = float(a.sum()) / total_b
    p = dict(params or {}, pixels=n)
    if method == "analytic":
        resid = (a - value * b)[m]
        se = math.sqrt(n / (n - 1) * float(np.sum(resid * resid))) / abs(total_b)
        z = float(_st.norm.ppf(0.5 + level / 2.0))
        low, high = value - z * se, value + z * se
        p.update(standard_error=se, z=z, assumption="pixels independent, normal approximation")
    elif method == "bootstrap":
        if int(block) < 1 or int(n_boot) < 10:
            raise ValueError(f"bootstrap needs block >= 1 and n_boot >= 10, got {block}, {n_boot}")
        sa, sw = _block_sums(a, wgt, int(block))
        sb, _ = _block_sums(b, wgt, int(block))
        keep = sw > 0
        sa, sb = sa[keep], sb[keep]
        nb = sa.size
        if nb < 2:
            raise ValueError(
                f"{name}: the bootstrap needs at least 2 blocks of {block} x {block} "
                f"pixels with masked pixels in them, got {nb}"
            )
        low, high = _block_bootstrap_ratio(sa, sb, level=level, n_boot=int(n_boot), seed=seed)
        p.update(
            block=int(block), blocks=int(nb), n_boot=int(n_boot), seed=seed, interval="percentile"
        )
    else:
        raise ValueError(f"method must be 'analytic' or 'bootstrap', got {method!r}")
    if transform is not None:
        value, low, high = transform(value), transform(low), transform(high)
    return Interval(name, float(value), float(low), float(high), float(level), method, p)


def _block_bootstrap_ratio(block_num, block_den, *, level, n_boot, seed) -> tuple[float, float]:
    """Percentile interval of ``sum(num) / sum(den)`` by a block bootstrap.

    ``block_num``, ``block_den``: 1-D arrays, the sums of the numerator and the
    denominator over each ``block`` x ``block`` tile (units: the metric's
    numerator and denominator summed over pixels, e.g. radiance^2 for the MSE).
    Resampling tiles with replacement and recomputing the ratio of the summed
    tile sums *is* the iid bootstrap of the (numerator, denominator) pairs of
    the tiles, so :func:`scipy.stats.bootstrap` with ``paired=True`` expresses
    the block bootstrap exactly: the block structure lives in the tile sums,
    the pairing keeps each tile's numerator with its own denominator.
    ``rng=numpy.random.default_rng(seed)`` and batches of
    ``2_000_000 // blocks`` resamples (bounded memory) draw the same indices
    as the project's earlier hand-written loop, so the intervals are unchanged.
    Replicates whose denominator sums to 0 (every drawn tile black, possible for
    the energy ratio) are left out of the percentiles, as before.
    Returns (low, high) in the ratio's units.
    """
    nb = int(block_num.size)

    def ratio(num, den, axis=-1):
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.sum(num, axis=axis) / np.sum(den, axis=axis)

    with warnings.catch_warnings():
        # scipy warns when a percentile is NaN (a zero-denominator replicate);
        # those replicates are dropped below instead.
        warnings.simplefilter("ignore", _st.DegenerateDataWarning)
        res = _st.bootstrap(
            (block_num, block_den),
            ratio,
            paired=True,
            vectorized=True,
            n_resamples=int(n_boot),
            batch=max(1, 2_000_000 // nb),
            confidence_level=level,
            method="percentile",
            rng=np.random.default_rng(seed),
        )
    low, high = float(res.confidence_interval.low), float(res.confidence_interval.high)
    reps = np.asarray(res.bootstrap_distribution, dtype=np.float64)
    if not np.isfinite(reps).all():
        reps = reps[np.isfinite(reps)]
        if reps.size == 0:
            raise ValueError("bootstrap: every resample's denominator sums to 0")
        low, high = (float(q) for q in np.quantile(reps, [0.5 - level / 2.0, 0.5 + level / 2.0]))
    return low, high


def _sqrt0(x: float) -> float:
    return math.sqrt(max(x, 0.0))


def debiased_mse(
    reference,
    test,
    *,
    var_reference,
    var_test=None,
    mask=None,
    level: float = 0.95,
    method: str = "analytic",
    block: int = 8,
    n_boot: int = 2000,
    seed: int = 0,
) -> Interval:
    """MSE with the Monte Carlo noise removed, and its confidence interval.

    ``mean((test - reference)^2 - var_reference - var_test)`` over masked
    pixels and channels: ``E[(t - r)^2] = (true difference)^2 + var_r +
    var_t`` for independent noisy images, so this estimates the MSE between
    the converged images (it can come out negative). Images (H, W, C),
    ``var_*`` variances of the pixel means (same shape), ``var_test`` None
    for an exact (deterministic) test image. ``params`` records ``raw_mse``
    and ``noise_term`` = mean(var_reference + var_test). The interval is
    :func:`confidence_intervals`' (analytic or block bootstrap). Units: images
    in radiance, variances and the result in radiance^2.

    Parameters
    ----------
    reference, test : array (H, W, C), pixel means in radiance.
    var_reference : array (H, W, C), variances of the reference's pixel means
        (radiance^2, >= 0).
    var_test : array (H, W, C) or None (an exact test image).
    mask : bool (H, W) or None, the pixels compared.
    level : float in (0, 1), the interval's confidence level.
    method : ``"analytic"`` or ``"bootstrap"``; ``block``, ``n_boot``,
        ``seed``: the bootstrap's tile size (pixels), resamples and seed.

    Returns
    -------
    Interval
        ``value``, ``low``, ``high`` in radiance^2; ``params`` with
        ``raw_mse`` and ``noise_term``.

    Examples
    --------
    Every pixel off by 0.5 (raw MSE 0.25), the reference's variance of the
    mean 0.0625 everywhere: the converged images differ by 0.25 - 0.0625:

    >>> import numpy as np
    >>> r, t = np.zeros((2, 2, 3)), np.full((2, 2, 3), 0.5)
    >>> iv = debiased_mse(r, t, var_reference=np.full((2, 2, 3), 0.0625))
    >>> iv.value, iv.params["raw_mse"], iv.params["noise_term"]
    (0.1875, 0.25, 0.0625)
    >>> iv.low, iv.high          # the same error at every pixel: no spread
    (0.1875, 0.1875)
    """
    r, t, m = check_images(reference, test, mask=mask, channels=None)
    vr = _check_variance(var_reference, r.shape, "var_reference")
    vt = np.zeros_like(vr) if var_test is None else _check_variance(var_test, r.shape, "var_test")
    d = t - r
    raw = np.mean(d * d, axis=-1)
    noise = np.mean(vr + vt, axis=-1)
    sel = (lambda x: x.ravel()) if m is None else (lambda x: x[m])
    params = {
        "raw_mse": float(np.mean(sel(raw))),
        "noise_term": float(np.mean(sel(noise))),
        "var_test_given": var_test is not None,
        "channels": int(r.shape[-1]),
    }
    return _ratio_interval(
        "debiased_mse",
        raw - noise,
        np.ones(raw.shape),
        m,
        level=level,
        method=method,
        block=block,
        n_boot=n_boot,
        seed=seed,
        params=params,
    )


def confidence_intervals(
    reference,
    test,
    *,
    mask=None,
    var_reference=None,
    var_test=None,
    level: float = 0.95,
    method: str = "analytic",
    eps: float = RELATIVE_MSE_EPS,
    block: int = 8,
    n_boot: int = 2000,
    seed: int = 0,
) -> dict[str, Interval]:
    """Confidence intervals of the linear metrics of :mod:`compare.analysis.metrics`.

    Every linear metric is a ratio of per-pixel sums ``sum(a_i) / sum(b_i)``:
    mse (a = mean_c d^2), mae (mean_c |d|), bias (mean_c d), relative_mse
    (mean_c d^2 / (r^2 + eps), ``eps`` in radiance squared,
    :data:`RELATIVE_MSE_EPS`), each with b = 1, and energy_ratio
    (a = Y(test), b = Y(reference)); d = test - reference. rmse takes the
    square root of the mse interval's ends. With ``var_reference`` the
    ``debiased_mse`` (:func:`debiased_mse`) is added.

    ``method="analytic"``: normal (CLT) interval, pixels treated as
    independent (true for an independent sampler and a box filter). It
    covers the noise *and* the spread of the true error over the image, so it
    is conservative as a noise-only interval. ``method="bootstrap"``:
    percentile interval over resampled ``block`` x ``block`` pixel tiles
    (``numpy.random.default_rng(seed)``, reproducible), which also covers
    correlated neighbours (wide filters, denoisers).

    Images: (H, W, 3) linear RGB radiance; returns ``{name: Interval}``.

    Parameters
    ----------
    reference, test : array (H, W, 3), linear RGB radiance.
    mask : bool (H, W) or None, the pixels compared.
    var_reference, var_test : array (H, W, 3) or None, variances of the
        pixel means (radiance^2), for the ``debiased_mse`` entry.
    level : float in (0, 1), confidence level (0.95).
    method : ``"analytic"`` or ``"bootstrap"``.
    eps : float > 0, the relative MSE's epsilon in radiance^2.
    block, n_boot, seed : the bootstrap's tile size (pixels), resamples, seed.

    Returns
    -------
    dict
        ``{name: Interval}`` for ``mse``, ``rmse`` (radiance), ``mae``,
        ``bias`` (radiance), ``relative_mse`` (dimensionless) and
        ``energy_ratio`` (dimensionless; left out for a black reference),
        ``mse`` in radiance^2; plus ``debiased_mse`` with ``var_reference``.

    Examples
    --------
    Half the pixels 0.5 too bright, half 0.5 too dark: MSE 0.25, bias 0. The
    bias's analytic interval is 0 +- 1.96 SE with SE^2 = N / (N - 1)
    sum(d_i^2) / N^2 = 1/12 for N = 4 pixels:

    >>> import numpy as np
    >>> r = np.ones((2, 2, 3))
    >>> t = np.array([[1.5, 0.5], [0.5, 1.5]])[..., None] * np.ones(3)
    >>> ci = confidence_intervals(r, t)
    >>> list(ci)
    ['mse', 'rmse', 'mae', 'relative_mse', 'bias', 'energy_ratio']
    >>> ci["mse"].value, ci["rmse"].value, ci["bias"].value
    (0.25, 0.5, 0.0)
    >>> round(ci["bias"].low, 4), round(ci["bias"].high, 4), round(1.959964 / 12 ** 0.5, 4)
    (-0.5658, 0.5658, 0.5658)
    """
    r, t, m = check_images(reference, test, mask=mask)
    if not eps > 0:
        raise ValueError(f"eps must be > 0, got {eps!r}")
    d = t - r
    ones = np.ones(r.shape[:2])
    kw = dict(level=level, method=method, block=block, n_boot=n_boot, seed=seed)
    out = {}
    out["mse"] = _ratio_interval("mse", np.mean(d * d, axis=-1), ones, m, **kw)
    out["rmse"] = _ratio_interval("rmse", np.mean(d * d, axis=-1), ones, m, transform=_sqrt0, **kw)
    out["mae"] = _ratio_interval("mae", np.mean(np.abs(d), axis=-1), ones, m, **kw)
    out["relative_mse"] = _ratio_interval(
        "relative_mse",
        np.mean(d * d / (r * r + eps), axis=-1),
        ones,
        m,
        params={"eps": float(eps), "eps_unit": "radiance^2"},
        **kw,
    )
    out["bias"] = _ratio_interval("bias", np.mean(d, axis=-1), ones, m, **kw)
    try:  # undefined for a black reference: no interval then (the metric says why)
        out["energy_ratio"] = _ratio_interval(
            "energy_ratio",
            luminance(t),
            luminance(r),
            m,
            params={"luminance_weights": list(LUMINANCE_WEIGHTS)},
            **kw,
        )
    except UndefinedMetricError:
        pass
    if var_reference is not None:
        out["debiased_mse"] = debiased_mse(
            r, t, var_reference=var_reference, var_test=var_test, mask=m, **kw
        )
    return out


# ----------------------------------------------------------------------------
# Hypothesis tests


def sidak_alpha(alpha: float, n_tests: int) -> float:
    """Per-test significance ``1 - (1 - alpha)^(1 / n_tests)`` (Sidak), computed stably
    as ``-expm1(log1p(-alpha) / n_tests)``; probabilities, dimensionless.

    Parameters
    ----------
    alpha : float in (0, 1), the family-wise error rate.
    n_tests : int >= 1, the number of tests.

    Returns
    -------
    float, the per-test level: N independent tests at it reject none with
    probability 1 - alpha under the null hypothesis.

    Examples
    --------
    >>> sidak_alpha(0.01, 1)
    0.01
    >>> round(sidak_alpha(0.05, 2), 6), round(1 - 0.95 ** 0.5, 6)
    (0.025321, 0.025321)
    """
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must be in (0, 1), got {alpha!r}")
    if n_tests < 1:
        raise ValueError(f"n_tests must be >= 1, got {n_tests!r}")
    return float(-math.expm1(math.log1p(-alpha) / n_tests))


def benjamini_hochberg(p_values, alpha: float) -> tuple[np.ndarray, float]:
    """Benjamini-Hochberg step-up procedure at false-discovery rate ``alpha``.

    ``p_values``: 1-D array of m p-values in [0, 1] (dimensionless). Returns
    ``(rejected, threshold)``: a bool array and the cut-off ``k alpha / m`` for
    the largest k with ``p_(k) <= k alpha / m`` (``alpha / m`` when nothing is
    rejected). The rejections are :func:`scipy.stats.false_discovery_control`'s
    BH-adjusted p-values ``<= alpha``, which is the same set: the k smallest
    p-values (up to rounding when a p-value equals ``j alpha / m`` to the last
    bit, where ``p m / j <= alpha`` and ``p <= j alpha / m`` can round apart).

    Parameters
    ----------
    p_values : array-like of m p-values in [0, 1] (raveled).
    alpha : float in (0, 1), the false-discovery rate.

    Returns
    -------
    rejected : bool array (m,), in the order of ``p_values``.
    threshold : float, the p-value cut-off (NaN for m = 0).

    Examples
    --------
    m = 4, cut-offs k 0.05 / 4 = 0.0125, 0.025, 0.0375, 0.05: the three
    smallest p-values lie under theirs, 0.5 does not:

    >>> rejected, threshold = benjamini_hochberg([0.001, 0.02, 0.03, 0.5], 0.05)
    >>> rejected.tolist(), round(threshold, 6)
    ([True, True, True, False], 0.0375)
    """
    p = np.asarray(p_values, dtype=np.float64).ravel()
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must be in (0, 1), got {alpha!r}")
    mtests = p.size
    if mtests == 0:
        return np.zeros(0, bool), float("nan")
    if not np.all((p >= 0.0) & (p <= 1.0)):
        bad = int(np.sum(~((p >= 0.0) & (p <= 1.0))))
        raise ValueError(f"p-values must be in [0, 1]; {bad} of {mtests} are not (NaN included)")
    rejected = np.asarray(_st.false_discovery_control(p, method="bh") <= alpha)
    k = int(rejected.sum())
    threshold = alpha * max(k, 1) / mtests
    return rejected, float(threshold)


#: Float32's machine epsilon (dimensionless): the renderers compute in float32.
EPS32 = float(np.finfo(np.float32).eps)

#: Zero-variance units (a pixel whose samples all agree, black background, a
#: deterministic image) cannot be tested statistically; they must agree to
#: ``ZERO_TOLERANCE`` float32 epsilons of the compared images' *peak* (the
#: largest |value| over the tested units of either image). Why the peak and
#: not the unit's own value: a pixel is a sum of terms (lights, the colour
#: conversion's three products, the samples' mean) each computed in float32
#: from quantities of the image's scale, so its rounding error is a few
#: eps32 of those terms' magnitudes, not of the result; a pixel that comes
#: out 0 in one renderer and 2.2e-7 in the other (Mitsuba's
#: emitter_spot_no_texture.xml at 14 spp, peak ~1) is 1.9 eps32 of the peak
#: but 1.5e7 ulps of its own value. 16 eps32 leaves room for about a dozen
#: rounded operations of the peak's size; a real error (a light or a term
#: wrong by 1e-5 of the peak or more) is still caught.
ZERO_TOLERANCE = 16.0


@dataclass(frozen=True)
class HypothesisTest:
    """Outcome of a per-pixel, per-block or per-region test of "same converged image".

    Arrays have shape (H, W, C) for ``unit="pixel"``, (ceil(H/b), ceil(W/b), C)
    for blocks of b x b pixels and (R, C) for R regions (``params["regions"]``
    names them); NaN / False where a unit was not tested (outside the mask,
    an empty region, or zero variance with ``zero_variance="skip"``).
    Zero-variance units compared to float precision (:data:`ZERO_TOLERANCE`)
    get p = 1 (equal) or 0 (different) and a NaN statistic.

    Attributes
    ----------
    name : ``"welch"`` (t statistic), ``"z"`` (z statistic) or ``"paired-t"``
        (Student t over paired batch means, :func:`paired_region_test`).
    unit : ``"pixel"``, ``"block"`` or ``"region"``.
    statistic, p_values : float arrays (two-sided p-values).
    df : float array of degrees of freedom (Welch-Satterthwaite, or B - 1 for
        batches), or None (normal).
    rejected : bool array, units the test rejects (exact-mode mismatches included).
    n_tests : statistical tests made (units x channels with variance > 0).
    n_pixels : pixels that entered the test (inside the mask).
    n_exact, n_exact_mismatch : zero-variance units compared to float
        precision, and how many of them differ.
    n_skipped : zero-variance units left out (``zero_variance="skip"``).
    n_rejected : rejected statistical tests.
    max_abs_statistic : largest |t| or |z| (0 when no test).
    alpha : family-wise error rate (Sidak) or false-discovery rate (BH).
    threshold : per-test p-value cut-off used.
    correction : ``"sidak"`` or ``"bh"``.
    fraction_rejected : (n_rejected + n_exact_mismatch) / (n_tests + n_exact).
    passed : bool, no evidence the images differ, and something was tested.
    verdict : one line for logs and reports, ``PASS: ...``, ``FAIL: ...`` or
        ``FAIL (nothing tested): ...``.
    params : dict of the settings.
    nothing_tested : no statistical test ran and every zero-variance unit
        compared was black in both images (every pixel masked, or a black
        reference against a black test image): no evidence either way, so
        ``passed`` is False.
    """

    name: str
    unit: str
    statistic: np.ndarray
    p_values: np.ndarray
    df: np.ndarray | None
    rejected: np.ndarray
    n_tests: int
    n_pixels: int
    n_exact: int
    n_exact_mismatch: int
    n_skipped: int
    n_rejected: int
    max_abs_statistic: float
    alpha: float
    threshold: float
    correction: str
    fraction_rejected: float
    passed: bool
    verdict: str
    params: dict = field(default_factory=dict)
    nothing_tested: bool = False

    def to_dict(self) -> dict:
        """The scalar fields (no arrays), JSON-able."""
        keys = (
            "name",
            "unit",
            "n_tests",
            "n_pixels",
            "n_exact",
            "n_exact_mismatch",
            "n_skipped",
            "n_rejected",
            "max_abs_statistic",
            "alpha",
            "threshold",
            "correction",
            "fraction_rejected",
            "passed",
            "nothing_tested",
            "verdict",
            "params",
        )
        return to_jsonable({k: getattr(self, k) for k in keys})


def _aggregate(mean, var, spp, mask, block):
    """Pixel or block means, variances of the mean and Satterthwaite terms.

    Returns (mean_u, var_u, dfterm_u, count_u) per unit and channel, where
    dfterm = sum over pixels of (var_i / n^2)^2 / (spp_i - 1) (NaN-free;
    spp_i - 1 >= 1 is checked by the caller when needed).
    """
    c = mean.shape[-1]
    w = np.ones(mean.shape[:2]) if mask is None else mask.astype(np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        dft = np.where(var > 0, var * var / np.maximum(spp - 1.0, 1.0), 0.0)
    if block is None:
        cnt = np.broadcast_to(w[..., None], mean.shape)
        return mean, var, dft, cnt
    h, wd = mean.shape[:2]
    hb, wb = -(-h // block), -(-wd // block)
    pad = ((0, hb * block - h), (0, wb * block - wd), (0, 0))

    def bsum(x):
        return np.pad(x, pad).reshape(hb, block, wb, block, -1).sum(axis=(1, 3))

    wm = w[..., None]
    n = bsum(wm)  # (hb, wb, 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        m_u = bsum(mean * wm) / n
        v_u = bsum(var * wm) / (n * n)
        d_u = bsum(dft * wm) / (n * n) ** 2
    return m_u, v_u, d_u, np.broadcast_to(n, (hb, wb, c))


def _region_aggregate(mean, var, spp, regions):
    """As :func:`_aggregate` over the pixels of each region (``regions``: R bool
    (H, W) masks): (mean_u, var_u, dfterm_u, count_u), each (R, C). The pixels
    are taken as independent (box filter, independent sampler): the variance
    of a region's mean is sum(var_i) / n^2."""
    c = mean.shape[-1]
    m_u, v_u, d_u, cnt = (np.zeros((len(regions), c)) for _ in range(4))
    with np.errstate(divide="ignore", invalid="ignore"):
        dft = np.where(var > 0, var * var / np.maximum(spp - 1.0, 1.0), 0.0)
    for i, region in enumerate(regions):
        n = int(region.sum())
        cnt[i] = n
        if n:
            m_u[i] = mean[region].mean(axis=0)
            v_u[i] = var[region].sum(axis=0) / (n * n)
            d_u[i] = dft[region].sum(axis=0) / float(n * n) ** 2
    return m_u, v_u, d_u, cnt


def _check_options(alpha, correction, max_rejected_fraction, zero_variance, zero_tolerance):
    if zero_variance not in ("exact", "skip"):
        raise ValueError(f"zero_variance must be 'exact' or 'skip', got {zero_variance!r}")
    if correction not in ("sidak", "bh"):
        raise ValueError(f"correction must be 'sidak' or 'bh', got {correction!r}")
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must be in (0, 1), got {alpha!r}")
    if not 0.0 <= max_rejected_fraction < 1.0:
        raise ValueError(f"max_rejected_fraction must be in [0, 1), got {max_rejected_fraction!r}")
    if not (math.isfinite(zero_tolerance) and zero_tolerance >= 0.0):
        raise ValueError(f"zero_tolerance must be finite and >= 0, got {zero_tolerance!r}")


def _channel_name(channel_names, c: int) -> str:
    return str(channel_names[c]) if channel_names is not None else str(c)


def _pixel_where(index) -> str:
    y, x = (int(i) for i in index)
    return f"pixel (x, y) = ({x}, {y})"


def _block_where(block):
    def where(index) -> str:
        by, bx = (int(i) for i in index)
        return (
            f"block (x, y) = ({bx}, {by}) (pixels x {bx * block}..{bx * block + block - 1}, "
            f"y {by * block}..{by * block + block - 1})"
        )

    return where


def _region_where(names):
    def where(index) -> str:
        return f"region {names[int(index[0])]!r}"

    return where


def _decide(
    name,
    unit,
    diff,
    vsum,
    df,
    inside,
    mr,
    mt,
    *,
    alpha,
    correction,
    max_rejected_fraction,
    zero_variance,
    zero_tolerance,
    n_pixels,
    where,
    channel_names,
    params,
) -> HypothesisTest:
    """The test's verdict from per-unit differences ``diff`` = test - reference,
    the variances of those differences ``vsum`` and degrees of freedom ``df``
    (an array; None: normal), for the units ``inside`` (with pixels); ``mr``,
    ``mt`` the units' reference and test means (the messages, the peak of
    :data:`ZERO_TOLERANCE`). ``where(index)`` names a unit (its index without
    the channel)."""
    stat = np.full(diff.shape, np.nan)
    pval = np.full(diff.shape, np.nan)
    dfa = None if df is None else np.full(diff.shape, np.nan)
    tested = inside & (vsum > 0)
    zero = inside & ~tested
    se = np.sqrt(np.where(tested, vsum, 1.0))
    stat[tested] = (diff / se)[tested]
    if df is not None:
        dfa[tested] = np.broadcast_to(df, diff.shape)[tested]
        pval[tested] = 2.0 * _st.t.sf(np.abs(stat[tested]), dfa[tested])
    else:
        pval[tested] = 2.0 * _st.norm.sf(np.abs(stat[tested]))

    rejected = np.zeros(diff.shape, bool)
    n_tests = int(tested.sum())
    if n_tests:
        if correction == "sidak":
            threshold = sidak_alpha(alpha, n_tests)
            rejected[tested] = pval[tested] <= threshold
        else:
            rej, threshold = benjamini_hochberg(pval[tested], alpha)
            rejected[tested] = rej
    else:
        threshold = float("nan")
    n_rejected = int(rejected.sum())

    magnitude = np.maximum(np.abs(np.where(inside, mr, 0.0)), np.abs(np.where(inside, mt, 0.0)))
    peak = float(magnitude.max()) if inside.any() else 0.0
    tolerance = float(zero_tolerance) * EPS32 * peak
    n_exact = n_mismatch = n_skipped = 0
    mismatch = np.zeros(diff.shape, bool)
    if zero_variance == "exact":
        mismatch = zero & (np.abs(diff) > tolerance)
        rejected |= mismatch
        pval[zero] = np.where(mismatch[zero], 0.0, 1.0)
        n_exact, n_mismatch = int(zero.sum()), int(mismatch.sum())
        informative_exact = int((zero & (magnitude > 0.0)).sum())
    else:
        n_skipped = int(zero.sum())
        informative_exact = 0
    nothing = n_tests == 0 and informative_exact == 0

    denom = n_tests + n_exact
    frac = (n_rejected + n_mismatch) / denom if denom else 0.0
    passed = not nothing and n_mismatch == 0 and n_rejected <= max_rejected_fraction * n_tests
    max_abs = float(np.nanmax(np.abs(stat))) if n_tests else 0.0

    letter = "z" if name == "z" else "t"
    label = {"welch": "Welch t", "z": "z", "paired-t": "paired t over batch means"}[name]
    corr = (
        f"Sidak, per-test {threshold:.3g}"
        if correction == "sidak"
        else f"Benjamini-Hochberg FDR, cut-off {threshold:.3g}"
    )
    text = f"{n_rejected} of {n_tests} {unit} x channel tests reject ({label}, alpha={alpha:g}, {corr})"
    text += f"; max |{letter}| = {max_abs:.3g}"
    if n_tests and n_rejected:
        worst = np.unravel_index(np.nanargmax(np.where(tested, np.abs(stat), -1.0)), stat.shape)
        text += f" at {where(worst[:-1])}, channel {_channel_name(channel_names, int(worst[-1]))}"
    if zero_variance == "exact" and n_exact:
        text += (
            f"; {n_exact} zero-variance units compared to float precision "
            f"({zero_tolerance:g} eps32 x peak {peak:.3g} = {tolerance:.3g}), {n_mismatch} differ"
        )
        if n_mismatch:
            order = np.argsort(-np.where(mismatch, np.abs(diff), -1.0), axis=None)[
                : min(3, n_mismatch)
            ]
            shown = []
            for flat in order:
                idx = np.unravel_index(int(flat), diff.shape)
                shown.append(
                    f"{where(idx[:-1])}, channel {_channel_name(channel_names, int(idx[-1]))}: "
                    f"reference {mr[idx]:.6g}, test {mt[idx]:.6g}"
                )
            text += ": " + "; ".join(shown) + ("; ..." if n_mismatch > len(shown) else "")
    if n_skipped:
        text += f"; {n_skipped} zero-variance units skipped"
    if max_rejected_fraction:
        text += f"; allowed rejected fraction {max_rejected_fraction:g}"
    if nothing:
        why = (
            "no unit to test (every pixel masked or empty)"
            if not inside.any()
            else "every unit has zero variance and is black in both images"
        )
        verdict = f"FAIL (nothing tested): {why}: " + text
    elif passed:
        verdict = "PASS: no evidence the images differ: " + text
    else:
        verdict = "FAIL: the images differ: " + text
    params = {
        **params,
        "alpha": float(alpha),
        "correction": correction,
        "zero_variance": zero_variance,
        "zero_tolerance": float(zero_tolerance),
        "zero_tolerance_abs": float(tolerance),
        "peak": float(peak),
        "max_rejected_fraction": float(max_rejected_fraction),
    }
    return HypothesisTest(
        name,
        unit,
        stat,
        pval,
        dfa,
        rejected,
        n_tests,
        int(n_pixels),
        n_exact,
        n_mismatch,
        n_skipped,
        n_rejected,
        max_abs,
        float(alpha),
        float(threshold),
        correction,
        float(frac),
        bool(passed),
        verdict,
        params,
        bool(nothing),
    )


def _run_test(
    name,
    ref,
    var_r,
    spp_r,
    tst,
    var_t,
    spp_t,
    mask,
    *,
    block,
    alpha,
    correction,
    max_rejected_fraction,
    zero_variance,
    zero_tolerance,
    variance_floor=0.0,
    channel_names=None,
):
    _check_options(alpha, correction, max_rejected_fraction, zero_variance, zero_tolerance)
    if block is not None and (int(block) != block or block < 1):
        raise ValueError(f"block must be a positive integer or None, got {block!r}")
    block = None if block is None else int(block)

    mr, vr, dr, cnt = _aggregate(ref, var_r, spp_r, mask, block)
    mt, vt, dt, _ = _aggregate(tst, var_t, spp_t, mask, block)
    vsum = np.maximum(vr + vt, variance_floor)
    df = None
    if name == "welch":
        with np.errstate(divide="ignore", invalid="ignore"):
            df = np.where(vsum > 0, (vsum * vsum) / (dr + dt), np.nan)
    return _decide(
        name,
        "pixel" if block is None else "block",
        mt - mr,
        vsum,
        df,
        cnt > 0,
        mr,
        mt,
        alpha=alpha,
        correction=correction,
        max_rejected_fraction=max_rejected_fraction,
        zero_variance=zero_variance,
        zero_tolerance=zero_tolerance,
        n_pixels=_n_in(mask, ref.shape),
        where=_pixel_where if block is None else _block_where(block),
        channel_names=channel_names,
        params={
            "block": block,
            "variance_floor": float(variance_floor),
            "distribution": (
                "Student t, Welch-Satterthwaite df" if name == "welch" else "standard normal"
            ),
        },
    )


def _n_in(mask, shape) -> int:
    return int(shape[0] * shape[1]) if mask is None else int(mask.sum())


def welch_test(
    reference,
    var_reference,
    test,
    var_test,
    *,
    spp_reference,
    spp_test,
    mask=None,
    block: int | None = None,
    alpha: float = 0.01,
    correction: str = "sidak",
    max_rejected_fraction: float = 0.0,
    zero_variance: str = "exact",
    zero_tolerance: float = ZERO_TOLERANCE,
    channel_names: Sequence[str] | None = None,
) -> HypothesisTest:
    """Welch's t-test, per pixel or per block, of two noisy renders.

    Jung, Hanika and Dachsbacher (JCGT 2020): for each pixel (or each
    ``block`` x ``block`` tile of pixel means) and channel,
    ``t = (test - reference) / sqrt(var_reference + var_test)`` with the
    variances of the means, and the Welch-Satterthwaite degrees of freedom
    ``df = (v_r + v_t)^2 / (v_r^2 / (n_r - 1) + v_t^2 / (n_t - 1))`` with
    n = spp per pixel (for blocks the sums run over the tile's pixels). The
    two-sided p-values are compared with the Sidak per-test level
    ``1 - (1 - alpha)^(1 / N)`` over the N tests (family-wise error alpha),
    or with Benjamini-Hochberg at FDR ``alpha`` (``correction="bh"``).

    Units with zero total variance (black background, say) cannot be
    t-tested: ``zero_variance="exact"`` requires them to agree to float
    precision, ``|t - r| <= zero_tolerance eps32 peak`` with ``peak`` the
    largest |value| of either image over the tested units (:data:`ZERO_TOLERANCE`
    says why the peak); a mismatch fails the test and the verdict names the
    unit (pixel (x, y) or block, channel, both values). ``"skip"`` leaves them
    out and counts them. ``passed``: something was tested (else
    ``FAIL (nothing tested)``, :attr:`HypothesisTest.nothing_tested`), no
    mismatch, and at most ``max_rejected_fraction`` of the tests rejected (0:
    any rejection fails). ``zero_tolerance`` is in float32 epsilons
    (dimensionless, times the peak in radiance); t and the p-values are
    dimensionless. ``channel_names`` name the channels in the verdict
    (``("X", "Y", "Z")``; default their indices).

    Parameters
    ----------
    reference, test : array (H, W, C), pixel means (e.g. XYZ ``m1``).
    var_reference, var_test : array (H, W, C), variances of those means.
    spp_reference, spp_test : samples per pixel, >= 2, scalar or (H, W).
    mask : bool (H, W) or None.
    block : int or None, test b x b tiles of pixel means instead of pixels.
    alpha, correction, max_rejected_fraction, zero_variance, zero_tolerance,
    channel_names : as described above.

    Returns
    -------
    HypothesisTest
        ``statistic`` (t), ``p_values``, ``df``, ``rejected``: arrays
        (H, W, C), or (ceil(H/b), ceil(W/b), C) for blocks; ``passed`` and
        a one-line ``verdict``.

    Examples
    --------
    Both renders with a variance of the mean 0.25 at 16 spp, the test 0.5
    brighter: t = 0.5 / sqrt(0.25 + 0.25) = 0.7071 and
    df = 0.5^2 / (2 * 0.25^2 / 15) = 30; p = 0.485 passes. 5 brighter fails:

    >>> import numpy as np
    >>> r, v = np.ones((2, 2, 3)), np.full((2, 2, 3), 0.25)
    >>> res = welch_test(r, v, r + 0.5, v, spp_reference=16, spp_test=16)
    >>> res.passed, res.n_tests, res.n_rejected
    (True, 12, 0)
    >>> (round(float(res.statistic[0, 0, 0]), 4), round(float(res.df[0, 0, 0]), 6),
    ...  round(float(res.p_values[0, 0, 0]), 3))
    (0.7071, 30.0, 0.485)
    >>> welch_test(r, v, r + 5.0, v, spp_reference=16, spp_test=16).passed
    False

    References
    ----------
    J. Jung, J. Hanika, C. Dachsbacher, "A Simple, Robust Statistical Test for
    Renderers", Journal of Computer Graphics Techniques 9(3), 2020.
    """
    r, t, m = check_images(reference, test, mask=mask, channels=None)
    vr = _check_variance(var_reference, r.shape, "var_reference")
    vt = _check_variance(var_test, r.shape, "var_test")
    nr = spp_array(spp_reference, r.shape[:2], "spp_reference", minimum=2)
    nt = spp_array(spp_test, r.shape[:2], "spp_test", minimum=2)
    return _run_test(
        "welch",
        r,
        vr,
        nr,
        t,
        vt,
        nt,
        m,
        block=block,
        alpha=alpha,
        correction=correction,
        max_rejected_fraction=max_rejected_fraction,
        zero_variance=zero_variance,
        zero_tolerance=zero_tolerance,
        channel_names=channel_names,
    )


def z_test(
    reference,
    var_reference,
    test,
    *,
    mask=None,
    block: int | None = None,
    alpha: float = 0.01,
    correction: str = "sidak",
    max_rejected_fraction: float = 0.0,
    zero_variance: str = "exact",
    zero_tolerance: float = ZERO_TOLERANCE,
    variance_floor: float = 0.0,
    channel_names: Sequence[str] | None = None,
) -> HypothesisTest:
    """Per-pixel (or per-block) z-test of an exact test image against a noisy reference.

    As in Mitsuba's render tests: the test image (e.g. a deterministic Phong
    render) is taken as exact, ``z = (test - reference) / sqrt(var_reference)``
    with the reference's variance of the mean, two-sided normal p-values,
    Sidak-corrected significance ``alpha`` (0.01) over all tested pixels and
    channels (or Benjamini-Hochberg). Zero-variance units as in
    :func:`welch_test`. Mitsuba's own tests pass when >= 99.75 % of pixels
    survive: ``max_rejected_fraction=0.0025`` reproduces that rule; they also
    floor the per-sample variance at 1e-4, i.e. ``variance_floor=1e-4 / spp``
    here (a floor on the variance of the unit's mean, radiance^2; with a
    floor > 0 no unit is zero-variance). z is dimensionless.

    A noisy reference at low spp can show zero or tiny sample variance where
    the true variance is not small (a penumbra pixel whose few samples all
    missed the light): per-pixel z-tests then reject although the images
    agree (measured: 16 spp reference, 64 x 64, area light: ~0.2 % of pixels).
    Block tests (``block=8`` or more), a higher reference spp or a
    ``variance_floor`` avoid it.
    Arrays (H, W, C); ``var_reference`` same shape.

    Parameters
    ----------
    reference : array (H, W, C), the noisy reference's pixel means (radiance).
    var_reference : array (H, W, C), the variances of those means (radiance^2).
    test : array (H, W, C), the exact test image (radiance).
    mask : bool (H, W) or None; block : int or None (b x b tiles).
    alpha, correction, max_rejected_fraction, zero_variance, zero_tolerance,
    variance_floor, channel_names : as described above.

    Returns
    -------
    HypothesisTest
        ``name`` ``"z"``, ``df`` None, arrays (H, W, C) (or per block).

    Examples
    --------
    A variance of the mean 0.25 (standard error 0.5) and a test 0.5 off:
    z = 1 everywhere, two-sided p = 0.3173, far above Sidak's per-test level
    for 12 tests. At 3 off, z = 6 rejects:

    >>> import numpy as np
    >>> r, v = np.ones((2, 2, 3)), np.full((2, 2, 3), 0.25)
    >>> res = z_test(r, v, r + 0.5)
    >>> res.passed, res.n_tests, res.max_abs_statistic, round(float(res.p_values[0, 0, 0]), 4)
    (True, 12, 1.0, 0.3173)
    >>> z_test(r, v, r + 3.0).max_abs_statistic, z_test(r, v, r + 3.0).passed
    (6.0, False)

    Zero variance: the units are compared to float precision instead.

    >>> exact = z_test(r, np.zeros_like(v), r)
    >>> exact.passed, exact.n_tests, exact.n_exact
    (True, 0, 12)
    >>> z_test(r, np.zeros_like(v), r + 0.5).n_exact_mismatch
    12
    """
    if not (math.isfinite(variance_floor) and variance_floor >= 0):
        raise ValueError(f"variance_floor must be finite and >= 0, got {variance_floor!r}")
    r, t, m = check_images(reference, test, mask=mask, channels=None)
    vr = _check_variance(var_reference, r.shape, "var_reference")
    ones = np.full(r.shape[:2] + (1,), 2.0)
    return _run_test(
        "z",
        r,
        vr,
        ones,
        t,
        np.zeros_like(vr),
        ones,
        m,
        block=block,
        alpha=alpha,
        correction=correction,
        max_rejected_fraction=max_rejected_fraction,
        zero_variance=zero_variance,
        zero_tolerance=zero_tolerance,
        variance_floor=variance_floor,
        channel_names=channel_names,
    )


def _check_regions(regions, shape, mask) -> tuple[list, list]:
    """(names, masks) of ``regions`` ({name: bool (H, W)}), each intersected with ``mask``."""
    if not isinstance(regions, dict) or not regions:
        raise ValueError("regions must be a non-empty dict {name: bool array (H, W)}")
    names, masks = [], []
    for name, region in regions.items():
        r = np.asarray(region)
        if r.shape != tuple(shape[:2]) or r.dtype != bool:
            raise ValueError(
                f"region {name!r} must be a bool array of the images' size {tuple(shape[:2])}, "
                f"got {r.dtype} {r.shape}"
            )
        names.append(str(name))
        masks.append(r if mask is None else r & mask)
    return names, masks


def region_test(
    reference,
    var_reference,
    test,
    var_test=None,
    *,
    regions,
    spp_reference=None,
    spp_test=None,
    mask=None,
    alpha: float = 0.01,
    correction: str = "sidak",
    zero_variance: str = "exact",
    zero_tolerance: float = ZERO_TOLERANCE,
    channel_names: Sequence[str] | None = None,
) -> HypothesisTest:
    """Welch's t-test (or a z-test) on the mean over each region, per channel.

    The regions' means pool many pixels, so a difference confined to a few
    hundred pixels (a highlight) shows although each pixel alone is lost in
    its noise. Region r's mean over its n_r pixels has the variance
    ``sum(var_i) / n_r^2`` (pixels independent: box filter, independent
    sampler); with ``var_test`` it is Welch's test of the two means
    (Welch-Satterthwaite df summed over the region's pixels as for blocks,
    :func:`welch_test`), without it a z-test of an exact test image
    (:func:`z_test`). Sidak (or Benjamini-Hochberg) over the regions x
    channels; zero-variance regions as in :func:`welch_test`.

    Parameters
    ----------
    reference, test : array (H, W, C), pixel means (radiance).
    var_reference, var_test : array (H, W, C), variances of those means
        (radiance^2); ``var_test`` None for an exact test image.
    regions : {name: bool (H, W)}, the regions (may overlap; empty ones are
        not tested), each intersected with ``mask``.
    spp_reference, spp_test : samples per pixel (>= 2) for the Welch df
        (needed with ``var_test``).
    mask, alpha, correction, zero_variance, zero_tolerance, channel_names :
        as :func:`welch_test`.

    Returns
    -------
    HypothesisTest
        ``unit`` ``"region"``, arrays (R, C), ``params["regions"]`` the names
        and ``params["region_pixels"]`` their pixel counts.

    Examples
    --------
    100 pixels of variance 0.01 each: one pixel's standard error is 0.1, the
    region mean's sqrt(100 * 0.01) / 100 = 0.01. A test 0.05 brighter is half
    a standard error per pixel, 5 for the region mean (z = 5, p = 5.7e-7):

    >>> import numpy as np
    >>> r, v = np.ones((10, 10, 1)), np.full((10, 10, 1), 0.01)
    >>> every = {"all": np.ones((10, 10), bool)}
    >>> z = region_test(r, v, r + 0.05, regions=every)
    >>> z.unit, z.statistic.shape, round(float(z.statistic[0, 0]), 6), z.passed
    ('region', (1, 1), 5.0, False)
    >>> z_test(r, v, r + 0.05).passed      # each pixel alone: z = 0.5
    True
    """
    r, t, m = check_images(reference, test, mask=mask, channels=None)
    vr = _check_variance(var_reference, r.shape, "var_reference")
    names, masks = _check_regions(regions, r.shape, m)
    _check_options(alpha, correction, 0.0, zero_variance, zero_tolerance)
    one = np.full(r.shape[:2] + (1,), 2.0)
    if var_test is None:
        name, vt, nr, nt = "z", np.zeros_like(vr), one, one
    else:
        name = "welch"
        vt = _check_variance(var_test, r.shape, "var_test")
        if spp_reference is None or spp_test is None:
            raise ValueError("region_test with var_test needs spp_reference and spp_test")
        nr = spp_array(spp_reference, r.shape[:2], "spp_reference", minimum=2)
        nt = spp_array(spp_test, r.shape[:2], "spp_test", minimum=2)
    mr, vr_u, dr_u, cnt = _region_aggregate(r, vr, nr, masks)
    mt, vt_u, dt_u, _ = _region_aggregate(t, vt, nt, masks)
    vsum = vr_u + vt_u
    df = None
    if name == "welch":
        with np.errstate(divide="ignore", invalid="ignore"):
            df = np.where(vsum > 0, vsum * vsum / (dr_u + dt_u), np.nan)
    return _decide(
        name,
        "region",
        mt - mr,
        vsum,
        df,
        cnt > 0,
        mr,
        mt,
        alpha=alpha,
        correction=correction,
        max_rejected_fraction=0.0,
        zero_variance=zero_variance,
        zero_tolerance=zero_tolerance,
        n_pixels=int(np.any(masks, axis=0).sum()) if masks else 0,
        where=_region_where(names),
        channel_names=channel_names,
        params={
            "regions": names,
            "region_pixels": [int(x.sum()) for x in masks],
            "distribution": (
                "Student t, Welch-Satterthwaite df" if name == "welch" else "standard normal"
            ),
            "assumption": "pixels independent (box filter)",
        },
    )


def paired_region_test(
    reference_batches,
    test_batches,
    *,
    regions,
    mask=None,
    resolution: float = 0.0,
    alpha: float = 0.01,
    correction: str = "sidak",
    zero_tolerance: float = ZERO_TOLERANCE,
    channel_names: Sequence[str] | None = None,
) -> HypothesisTest:
    """Paired t-test of two renders on the same samples, over batch means of regions.

    ``reference_batches`` and ``test_batches`` (B, H, W, C): each pixel's mean
    over each of B batches of samples, batch b of both renders tracing the
    same camera samples (the same seed; their noise is then largely shared).
    For region r and channel c, ``D_b`` = the mean over the region's pixels of
    test - reference in batch b; the B values are independent (distinct
    samples) and, as means over many samples, close to normal, so
    ``t = mean(D) / se`` with ``se^2 = var(D, ddof=1) / B + (resolution
    scale)^2`` has Student's t distribution with B - 1 degrees of freedom
    under "same converged image" (the batch-means method). The pairing is
    the point: two renders that compute alike on the same samples differ by
    much less than either one's noise, so a difference of a few tenths of a
    percent in a highlight is many standard errors.

    ``resolution`` (dimensionless): the relative float precision at which the
    two renders can agree at all, times ``scale`` = the region's mean of
    (|reference| + |test|) / 2. Two float32 renderers that compute the same
    value by different routes differ systematically by a few float32
    epsilons (a few more where the value is a power such as cos^n); that
    offset is the same in every batch, so without this floor a correct
    renderer whose batches agree to 1e-9 would be rejected. Regions whose
    ``se`` is 0 are compared as zero-variance units (:data:`ZERO_TOLERANCE`).

    Parameters
    ----------
    reference_batches, test_batches : array (B, H, W, C), B >= 2, finite.
    regions : {name: bool (H, W)}, intersected with ``mask`` (bool (H, W) or None).
    resolution : float >= 0, the relative floor of the standard error.
    alpha, correction, zero_tolerance, channel_names : as :func:`welch_test`.

    Returns
    -------
    HypothesisTest
        ``name`` ``"paired-t"``, ``unit`` ``"region"``, arrays (R, C), ``df``
        B - 1; ``params`` with the region names, pixel counts, B and the resolution.

    Examples
    --------
    Four batches whose region differences are 0.10, 0.12, 0.08, 0.10 (mean
    0.1, sd 0.0163, se 0.00816): t = 12.2 with 3 df, p = 0.0012: rejected at
    alpha = 0.01. The two renders' own noise (their batches vary by 0.5) does
    not enter:

    >>> import numpy as np
    >>> ref = np.array([1.0, 1.5, 0.5, 1.0]).reshape(4, 1, 1, 1) * np.ones((4, 2, 2, 1))
    >>> test = ref + np.array([0.10, 0.12, 0.08, 0.10]).reshape(4, 1, 1, 1)
    >>> res = paired_region_test(ref, test, regions={"all": np.ones((2, 2), bool)})
    >>> round(float(res.statistic[0, 0]), 2), float(res.df[0, 0]), round(float(res.p_values[0, 0]), 4)
    (12.25, 3.0, 0.0012)
    >>> res.passed
    False
    """
    rb = np.asarray(reference_batches, dtype=np.float64)
    tb = np.asarray(test_batches, dtype=np.float64)
    if rb.ndim != 4 or rb.shape != tb.shape or rb.shape[0] < 2:
        raise ValueError(
            "reference_batches and test_batches must be B x H x W x C arrays of one shape "
            f"with B >= 2, got {rb.shape} and {tb.shape}"
        )
    for what, a in (("reference_batches", rb), ("test_batches", tb)):
        if not np.isfinite(a).all():
            raise ValueError(f"{what} has {int((~np.isfinite(a)).sum())} non-finite values")
    if not (math.isfinite(resolution) and resolution >= 0.0):
        raise ValueError(f"resolution must be finite and >= 0, got {resolution!r}")
    _check_options(alpha, correction, 0.0, "exact", zero_tolerance)
    m = None if mask is None else np.asarray(mask, bool)
    if m is not None and m.shape != rb.shape[1:3]:
        raise ValueError(f"mask must have the images' size {rb.shape[1:3]}, got {m.shape}")
    names, masks = _check_regions(regions, rb.shape[1:], m)
    nb, c = rb.shape[0], rb.shape[-1]
    shape = (len(masks), c)
    mr, mt, diff, vsum = (np.zeros(shape) for _ in range(4))
    cnt = np.zeros(shape)
    for i, region in enumerate(masks):
        n = int(region.sum())
        cnt[i] = n
        if not n:
            continue
        d = (tb[:, region] - rb[:, region]).mean(axis=1)  # (B, C): D_b per channel
        mr[i] = rb[:, region].mean(axis=(0, 1))
        mt[i] = tb[:, region].mean(axis=(0, 1))
        scale = 0.5 * (
            np.abs(rb[:, region]).mean(axis=(0, 1)) + np.abs(tb[:, region]).mean(axis=(0, 1))
        )
        diff[i] = d.mean(axis=0)
        vsum[i] = d.var(axis=0, ddof=1) / nb + (resolution * scale) ** 2
    return _decide(
        "paired-t",
        "region",
        diff,
        vsum,
        np.full(shape, float(nb - 1)),
        cnt > 0,
        mr,
        mt,
        alpha=alpha,
        correction=correction,
        max_rejected_fraction=0.0,
        zero_variance="exact",
        zero_tolerance=zero_tolerance,
        n_pixels=int(np.any(masks, axis=0).sum()) if masks else 0,
        where=_region_where(names),
        channel_names=channel_names,
        params={
            "regions": names,
            "region_pixels": [int(x.sum()) for x in masks],
            "batches": int(nb),
            "resolution": float(resolution),
            "distribution": f"Student t, {nb - 1} df (batch means)",
        },
    )


def luminance_noise(reference, test, var_reference, *, var_test=None, mask=None) -> dict:
    """How much of the luminance MSE of ``test`` against ``reference`` is noise.

    ``reference``, ``test``: (H, W, 3) linear RGB; ``var_reference`` /
    ``var_test``: (H, W) variances of each pixel's mean luminance (the Y of
    the XYZ moments). The expected squared difference of two noisy images
    is the squared error of their means plus both variances, so
    ``debiased_mse_luminance = mse_luminance - noise_luminance``, with
    ``noise_luminance`` the mean of the given variances; ``noise_share``
    their ratio (None for a zero MSE). Means over ``mask`` (bool (H, W)).
    Units: luminance variances and the MSEs in radiance^2, the share dimensionless.

    Parameters
    ----------
    reference, test : array (H, W, 3), linear RGB radiance.
    var_reference : array (H, W), variance of each reference pixel's mean
        luminance (radiance^2).
    var_test : array (H, W) or None (an exact test image).
    mask : bool (H, W) or None.

    Returns
    -------
    dict
        ``mse_luminance``, ``noise_luminance``, ``debiased_mse_luminance``
        (floats, radiance^2) and ``noise_share`` (float or None).

    Examples
    --------
    A grey test 0.5 against black (luminance MSE 0.25) and a reference
    luminance variance of 0.05: a fifth of the MSE is noise.

    >>> import numpy as np
    >>> out = luminance_noise(np.zeros((2, 2, 3)), np.full((2, 2, 3), 0.5), np.full((2, 2), 0.05))
    >>> {k: round(v, 6) for k, v in out.items()}
    {'mse_luminance': 0.25, 'noise_luminance': 0.05, 'debiased_mse_luminance': 0.2, 'noise_share': 0.2}
    """
    dy = luminance(np.asarray(test, np.float64)) - luminance(np.asarray(reference, np.float64))
    m = np.ones(dy.shape, bool) if mask is None else np.asarray(mask, bool)
    mse_y = float(np.mean(dy[m] ** 2))
    noise_y = float(np.mean(np.asarray(var_reference, np.float64)[m]))
    if var_test is not None:
        noise_y += float(np.mean(np.asarray(var_test, np.float64)[m]))
    return {
        "mse_luminance": mse_y,
        "noise_luminance": noise_y,
        "debiased_mse_luminance": mse_y - noise_y,
        "noise_share": noise_y / mse_y if mse_y > 0 else None,
    }


# ----------------------------------------------------------------------------
# Planning


def spp_for_noise(
    fraction: float,
    metric_value: float,
    current_spp: float,
    noise_at_current_spp: float,
    *,
    kind: str = "std",
) -> int:
    """Reference spp until its noise is below ``fraction`` of a metric value.

    ``kind="std"``: ``noise_at_current_spp`` is a standard-deviation-like
    quantity in the metric's units (RMS noise of the pixel means,
    ``sqrt(mean(var))``, the standard error of a bias), which scales as
    ``1 / sqrt(spp)``: ``spp = current_spp (noise / (fraction metric))^2``.
    ``kind="variance"``: the noise is an additive term of an MSE-like metric
    (``mean(var_of_mean)``, the amount :func:`debiased_mse` removes), which
    scales as ``1 / spp``: ``spp = current_spp noise / (fraction metric)``.
    ``fraction`` is a fraction (0.05 for 5 %). Returns the spp rounded up
    (at least 1; can be below ``current_spp`` when the noise is small already).

    Parameters
    ----------
    fraction : float > 0, the noise allowed as a fraction of the metric.
    metric_value : float > 0, the metric (its own unit).
    current_spp : float >= 1, the reference's spp now.
    noise_at_current_spp : float >= 0, the noise at ``current_spp``: the
        metric's unit for ``kind="std"``, the metric's (squared) unit as an
        additive MSE term for ``kind="variance"``.
    kind : ``"std"`` or ``"variance"``.

    Returns
    -------
    int, the samples per pixel needed (>= 1).

    Examples
    --------
    A noise of 0.01 at 64 spp against a metric of 0.1, allowed 5 % (0.005):
    a standard deviation must halve, so 4 x 64 spp; a variance term halves
    at 2 x 64:

    >>> spp_for_noise(0.05, 0.1, 64, 0.01)
    256
    >>> spp_for_noise(0.05, 0.1, 64, 0.01, kind="variance")
    128
    """
    if not fraction > 0:
        raise ValueError(f"fraction must be > 0 (e.g. 0.05 for 5 %), got {fraction!r}")
    if not (math.isfinite(metric_value) and metric_value > 0):
        raise ValueError(f"metric_value must be finite and > 0, got {metric_value!r}")
    if not current_spp >= 1:
        raise ValueError(f"current_spp must be >= 1, got {current_spp!r}")
    if not (math.isfinite(noise_at_current_spp) and noise_at_current_spp >= 0):
        raise ValueError(
            f"noise_at_current_spp must be finite and >= 0, got {noise_at_current_spp!r}"
        )
    ratio = noise_at_current_spp / (fraction * metric_value)
    if kind == "std":
        need = current_spp * ratio * ratio
    elif kind == "variance":
        need = current_spp * ratio
    else:
        raise ValueError(f"kind must be 'std' or 'variance', got {kind!r}")
    # the relative 1e-12 (dimensionless) keeps round-off from adding a sample
    return max(1, int(math.ceil(need * (1 - 1e-12))))
