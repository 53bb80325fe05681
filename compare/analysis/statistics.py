"""Statistics for comparisons against noisy (Monte Carlo) references.

A path-traced pixel is the mean of ``spp`` per-sample values, so it carries
noise: its variance is known from the per-sample moments, and every metric
against it has an uncertainty. This module turns moments into variances,
variances into a debiased MSE and confidence intervals, and pairs of images
into per-pixel or per-block hypothesis tests "these two renderers converge to
the same image".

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
- Hypothesis tests are two-sided, one test per pixel (or block) and channel.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from scipy import stats as _st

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
    "welch_test",
    "z_test",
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
        raise ValueError(f"{name} has non-finite values in {int(bad.sum())} pixel(s)")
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


@dataclass(frozen=True)
class HypothesisTest:
    """Outcome of a per-pixel or per-block test of "same converged image".

    Arrays have shape (H, W, C) for ``unit="pixel"`` and (ceil(H/b), ceil(W/b), C)
    for blocks of b x b pixels; NaN / False where a unit was not tested
    (outside the mask, or zero variance with ``zero_variance="skip"``).
    Zero-variance units compared exactly get p = 1 (equal) or 0 (different)
    and a NaN statistic.

    Attributes
    ----------
    name : ``"welch"`` (t statistic) or ``"z"`` (z statistic).
    unit : ``"pixel"`` or ``"block"``.
    statistic, p_values : float arrays (two-sided p-values).
    df : float array of Welch-Satterthwaite degrees of freedom, or None.
    rejected : bool array, units the test rejects (exact-mode mismatches included).
    n_tests : statistical tests made (units x channels with variance > 0).
    n_pixels : pixels that entered the test (inside the mask).
    n_exact, n_exact_mismatch : zero-variance units compared for near
        equality, and how many of them differ.
    n_skipped : zero-variance units left out (``zero_variance="skip"``).
    n_rejected : rejected statistical tests.
    max_abs_statistic : largest |t| or |z| (0 when no test).
    alpha : family-wise error rate (Sidak) or false-discovery rate (BH).
    threshold : per-test p-value cut-off used.
    correction : ``"sidak"`` or ``"bh"``.
    fraction_rejected : (n_rejected + n_exact_mismatch) / (n_tests + n_exact).
    passed : bool, no evidence the images differ.
    verdict : one line for logs and reports.
    params : dict of the settings.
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
    rtol,
    atol,
    variance_floor=0.0,
):
    if zero_variance not in ("exact", "skip"):
        raise ValueError(f"zero_variance must be 'exact' or 'skip', got {zero_variance!r}")
    if correction not in ("sidak", "bh"):
        raise ValueError(f"correction must be 'sidak' or 'bh', got {correction!r}")
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must be in (0, 1), got {alpha!r}")
    if not 0.0 <= max_rejected_fraction < 1.0:
        raise ValueError(f"max_rejected_fraction must be in [0, 1), got {max_rejected_fraction!r}")
    if block is not None and (int(block) != block or block < 1):
        raise ValueError(f"block must be a positive integer or None, got {block!r}")
    block = None if block is None else int(block)

    mr, vr, dr, cnt = _aggregate(ref, var_r, spp_r, mask, block)
    mt, vt, dt, _ = _aggregate(tst, var_t, spp_t, mask, block)
    inside = cnt > 0
    vsum = np.maximum(vr + vt, variance_floor)
    stat = np.full(mr.shape, np.nan)
    pval = np.full(mr.shape, np.nan)
    df = np.full(mr.shape, np.nan) if name == "welch" else None
    tested = inside & (vsum > 0)
    zero = inside & ~tested
    diff = mt - mr
    se = np.sqrt(np.where(tested, vsum, 1.0))
    stat[tested] = (diff / se)[tested]
    if name == "welch":
        with np.errstate(divide="ignore", invalid="ignore"):
            dfv = (vsum * vsum) / (dr + dt)
        df[tested] = dfv[tested]
        pval[tested] = 2.0 * _st.t.sf(np.abs(stat[tested]), df[tested])
    else:
        pval[tested] = 2.0 * _st.norm.sf(np.abs(stat[tested]))

    rejected = np.zeros(mr.shape, bool)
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

    n_exact = n_mismatch = n_skipped = 0
    if zero_variance == "exact":
        tol = atol + rtol * np.maximum(np.abs(mr), np.abs(mt))
        mismatch = zero & (np.abs(diff) > tol)
        rejected |= mismatch
        pval[zero] = np.where(mismatch[zero], 0.0, 1.0)
        n_exact, n_mismatch = int(zero.sum()), int(mismatch.sum())
    else:
        n_skipped = int(zero.sum())

    denom = n_tests + n_exact
    frac = (n_rejected + n_mismatch) / denom if denom else 0.0
    passed = n_mismatch == 0 and n_rejected <= max_rejected_fraction * n_tests
    max_abs = float(np.nanmax(np.abs(stat))) if n_tests else 0.0
    n_pixels = _n_in(mask, ref.shape)

    letter = "t" if name == "welch" else "z"
    unit = "pixel" if block is None else f"{block}x{block}-block"
    corr = (
        f"Sidak, per-test {threshold:.3g}"
        if correction == "sidak"
        else f"Benjamini-Hochberg FDR, cut-off {threshold:.3g}"
    )
    text = (
        f"{n_rejected} of {n_tests} {unit} x channel tests reject "
        f"({'Welch t' if name == 'welch' else 'z'}, alpha={alpha:g}, {corr}); "
        f"max |{letter}| = {max_abs:.3g}"
    )
    if n_tests and n_rejected:
        worst = np.unravel_index(np.nanargmax(np.where(tested, np.abs(stat), -1.0)), stat.shape)
        text += f" at (y, x, c) = {tuple(int(i) for i in worst)}"
    if zero_variance == "exact" and n_exact:
        text += f"; {n_exact} zero-variance units compared exactly, {n_mismatch} differ"
    if n_skipped:
        text += f"; {n_skipped} zero-variance units skipped"
    if max_rejected_fraction:
        text += f"; allowed rejected fraction {max_rejected_fraction:g}"
    verdict = (
        "PASS: no evidence the images differ: " if passed else "FAIL: the images differ: "
    ) + text
    params = {
        "alpha": float(alpha),
        "correction": correction,
        "block": block,
        "zero_variance": zero_variance,
        "rtol": float(rtol),
        "atol": float(atol),
        "max_rejected_fraction": float(max_rejected_fraction),
        "variance_floor": float(variance_floor),
        "distribution": (
            "Student t, Welch-Satterthwaite df" if name == "welch" else "standard normal"
        ),
    }
    return HypothesisTest(
        name,
        "pixel" if block is None else "block",
        stat,
        pval,
        df,
        rejected,
        n_tests,
        n_pixels,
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
    rtol: float = 1e-5,
    atol: float = 1e-7,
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
    t-tested: ``zero_variance="exact"`` requires ``|t - r| <= atol + rtol
    max(|t|, |r|)`` there (a mismatch fails the test), ``"skip"`` leaves them
    out and counts them. ``passed``: no mismatch and at most
    ``max_rejected_fraction`` of the tests rejected (0: any rejection fails).
    ``atol`` is in the images' unit (radiance), ``rtol`` dimensionless; t
    and the p-values are dimensionless.

    Parameters
    ----------
    reference, test : array (H, W, C), pixel means (e.g. XYZ ``m1``).
    var_reference, var_test : array (H, W, C), variances of those means.
    spp_reference, spp_test : samples per pixel, >= 2, scalar or (H, W).
    mask : bool (H, W) or None.
    block : int or None, test b x b tiles of pixel means instead of pixels.
    alpha, correction, max_rejected_fraction, zero_variance, rtol, atol :
        as described above.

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
        rtol=rtol,
        atol=atol,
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
    rtol: float = 1e-5,
    atol: float = 1e-7,
    variance_floor: float = 0.0,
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
    floor > 0 no unit is zero-variance). ``atol`` in radiance, z dimensionless.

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
    alpha, correction, max_rejected_fraction, zero_variance, rtol, atol,
    variance_floor : as described above.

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

    Zero variance: the units are compared exactly instead.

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
        rtol=rtol,
        atol=atol,
        variance_floor=variance_floor,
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
