"""Image-comparison metrics: a reference image against a test image.

Every metric is a pure function ``f(reference, test, *, mask=None, ...)`` of
two images of shape (H, W, 3) holding linear RGB radiance with Rec.709/sRGB
primaries (float, never clipped), and returns a :class:`MetricResult` that
carries the parameters used next to the value. Sums and means are taken in
float64 whatever the input precision.

The registry
------------
Every metric is registered once in :data:`METRICS`, one :class:`Metric`
record per result key: its function, domain, unit, which value is better,
label and short column title. :func:`compute_all` iterates the registry, and
everything that lists metrics (the command line, the terminal tables, the
report's tables and ``summary.csv``) reads it (:func:`metric`,
:func:`metric_keys`) instead of restating names and labels, the way
colour-science keeps its ``DELTA_E_METHODS``.

Two domains
-----------
radiance
    The radiance itself: :func:`mse`, :func:`rmse`, :func:`mae`,
    :func:`relative_mse`, :func:`bias`, :func:`energy_ratio`,
    :func:`hdr_flip`. Units: radiance (W m^-2 sr^-1, per channel) or its
    square.
display
    What the picture shows: both images first go through
    :func:`compare.io.display.to_display` (exposure in stops, clip to [0, 1],
    sRGB encoding), then :func:`psnr`, :func:`ssim`, :func:`delta_e` and
    :func:`flip` (LDR-FLIP) compare the encoded values, data range 1.
    :func:`delta_e` goes on from the display values to CIE L*a*b* with the
    D65 white of the CIE 1931 2 degree observer (:data:`LAB_ILLUMINANT`)
    and uses CIEDE2000 (:func:`delta_e_lab`).

Luminance
---------
One luminance for the whole project, Mitsuba's: ``mi.luminance`` weights
linear Rec.709 RGB by :data:`LUMINANCE_WEIGHTS` = (0.212671, 0.715160,
0.072169), the Y row of its sRGB -> XYZ matrix. (The rounded Rec.709 / BT.709
weights 0.2126, 0.7152, 0.0722 differ in the fifth decimal.) The constants
live here so no Mitsuba import is needed at call time; a test checks them
against ``mi.luminance``.

Undefined values
----------------
Some metrics have no value for some inputs: the energy ratio of a reference
whose mean luminance is 0 (no light reaches the camera), HDR-FLIP of a
black reference, SSIM of an image smaller than its window. Their functions
raise :class:`UndefinedMetricError` (a ``ValueError``) saying why;
:func:`compute_all` turns that into a :class:`MetricResult` whose ``value``
is None and whose ``reason`` holds the message, so one undefined number
never loses the others. JSON carries ``"value": null`` and the reason;
tables print a dash with the reason.

Masks
-----
``mask`` is a boolean (H, W) array, ``True`` for the pixels that count; it
applies to all three channels. Metrics that filter the image (SSIM, FLIP)
are computed on the whole image and their per-pixel map is then averaged
over the mask, so masking never moves an image border.

Input checks
------------
:func:`check_images` is the one validation helper: mismatched shapes,
non-finite values, negative radiance, a mask of the wrong shape or dtype and
an empty mask each raise a :class:`ValueError` that names the image, the
problem and how many pixels have it.

JSON
----
:func:`compare.io.jsonable.to_jsonable` turns results into plain dicts. Non-finite floats become
the strings ``"inf"``, ``"-inf"`` and ``"nan"`` (so a PSNR of identical
images is stored as ``"inf"``; ``float("inf")`` reads it back), because
strict JSON has no infinity.

Facts about flip-evaluator 1.7 (measured)
-----------------------------------------
``flip_evaluator.evaluate(ref, test, "LDR" | "HDR", applyMagma=False)``
returns ``(error_map, mean_error, parameters)``: the map is float32 of shape
(H, W, 1) (with the default ``applyMagma=True`` it is an (H, W, 3) colour
image instead, useless for statistics), the mean is a Python float, and the
parameters are ``{"ppd", "startExposure", "stopExposure", "numExposures",
"tonemapper"}``; for LDR the exposures are reported as ``inf`` / ``-1``. LDR
inputs are taken as sRGB-encoded, HDR inputs as linear sRGB. An HDR
reference that is black everywhere (or whose brightest luminance is below
float32's epsilon) makes the library print "Start exposure must be smaller
than stop exposure!" and *exit the Python process*; :func:`hdr_flip` refuses
such a reference with an :class:`UndefinedMetricError` first.
flip-evaluator parallelises with OpenMP; where it still runs, this module sets
``OMP_WAIT_POLICY=PASSIVE`` (unless set) before it loads, because spinning
OpenMP threads made it several times slower on a busy 2-core machine.

FLIP is computed by :mod:`compare.analysis.flip`, not by the library: the
library's numbers to float32 rounding (maps within 2e-4, means within 6e-6
relative or 7.5e-7 absolute, the same exposure ranges), 4 to 16 times faster
per comparison with the other changes below
(HDR-FLIP's up to 23 exposures as one array, the filters as small BLAS
products, the reference's half once for all variants). flip-evaluator is the
reference of its tests and runs only an HDR ``num_exposures`` below 2.

Work done once
--------------
:func:`compute_all` checks the two images once (the metric functions it calls
skip their own checks for those very arrays), computes the test image's
display values and CIELAB once for PSNR, SSIM, Delta E and FLIP, and keeps
the reference's (and its FLIP half, :func:`compare.analysis.flip.cached_half`)
by content for the next variant compared with the same reference; a test
image equal to one of the latest measured against the same reference, with
the same settings, gets copies of those results (a comparison's variants
often coincide: classic, fixed_function and blinn in a scene without shadows
or highlights). All of it is kept by content, so it is never stale;
:func:`clear_caches` forgets it. It runs numpy's OpenBLAS on one thread
(:func:`compare.analysis.flip.one_blas_thread`).
"""

from __future__ import annotations

import contextvars
import copy
import hashlib
import math
import os
import threading
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Callable, Mapping

import colour
import numpy as np

from compare.io.display import to_display
from compare.io.jsonable import to_jsonable

__all__ = [
    "LUMINANCE_WEIGHTS",
    "LAB_ILLUMINANT",
    "RELATIVE_MSE_EPS",
    "RELATIVE_ERROR_EPS",
    "MetricResult",
    "UndefinedMetricError",
    "Metric",
    "METRICS",
    "metric",
    "metric_keys",
    "check_images",
    "check_mask",
    "luminance",
    "mse",
    "rmse",
    "mae",
    "relative_mse",
    "bias",
    "energy_ratio",
    "psnr",
    "ssim",
    "display_to_lab",
    "delta_e_lab",
    "delta_e_map",
    "delta_e",
    "flip_map",
    "flip",
    "hdr_flip",
    "absolute_error_map",
    "relative_error_map",
    "error_maps",
    "ERROR_MAP_KINDS",
    "compute_all",
    "clear_caches",
    "results_to_json",
]

#: Luminance Y of linear Rec.709 RGB as Mitsuba computes it (``mi.luminance``:
#: the Y row of Mitsuba's sRGB -> XYZ matrix, D65 white). The project's one
#: luminance: energy ratio, attribution energies, noise, histograms. Written
#: once, in :mod:`compare.colorimetry` (the Y row of its MITSUBA_RGB_TO_XYZ).
from compare.colorimetry import LUMINANCE_WEIGHTS  # noqa: E402  (a re-export)

#: White for CIELAB: CIE 1931 2 degree observer, illuminant D65, as xy.
LAB_ILLUMINANT = tuple(
    float(v) for v in colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"])

#: Epsilon of :func:`relative_mse`, ``mean(d^2 / (r^2 + eps))``: added to a
#: squared radiance, so its unit is radiance squared, (W m^-2 sr^-1)^2 (as in
#: the rendering literature, e.g. Rousselle et al. 2011's relative MSE).
RELATIVE_MSE_EPS = 1e-2

#: Epsilon of :func:`relative_error_map`, ``|d| / (r + eps)``: added to a
#: radiance, so its unit is radiance, W m^-2 sr^-1. Numerically equal to
#: :data:`RELATIVE_MSE_EPS`, but a different quantity: scaling the images by k
#: keeps a relative MSE with eps k^2 RELATIVE_MSE_EPS and a map with
#: k RELATIVE_ERROR_EPS.
RELATIVE_ERROR_EPS = 1e-2


# ----------------------------------------------------------------------------
# Results and JSON


class UndefinedMetricError(ValueError):
    """A metric has no value for these images (the message says why).

    Raised by the metric functions for inputs that are valid images but where
    the quantity does not exist (a ratio over a zero mean luminance);
    :func:`compute_all` records it as an undefined :class:`MetricResult`.
    Bad input (shapes, NaN, negative radiance) stays a plain ``ValueError``.
    """


@dataclass(frozen=True)
class MetricResult:
    """One metric value with the parameters it was computed with.

    Attributes
    ----------
    name : str, the metric's key (``"mse"``, ``"psnr"``, ``"delta_e_p95"``, ...).
    value : float, in the units the metric's docstring states; None when the
        metric is undefined for these images (then ``reason`` says why).
    params : dict, everything the value depends on (domain, exposure, mask
        pixel count, epsilons, library settings), JSON-able via
        :func:`to_jsonable`.
    reason : str or None, why the value is undefined; None when it is defined.
    """

    name: str
    value: float | None
    params: dict = field(default_factory=dict)
    reason: str | None = None

    def __post_init__(self):
        if (self.value is None) != (self.reason is not None):
            raise ValueError(f"MetricResult {self.name!r}: an undefined value (None) needs a "
                             f"reason and a defined one must have none, got value="
                             f"{self.value!r}, reason={self.reason!r}")

    @property
    def defined(self) -> bool:
        """True when the metric has a value (``value`` is a float)."""
        return self.value is not None

    def to_dict(self) -> dict:
        """``{"name", "value", "params", "reason"}``: non-finite floats as strings,
        an undefined value as None (JSON null) with its reason."""
        return {"name": self.name, "value": to_jsonable(self.value),
                "params": to_jsonable(self.params), "reason": self.reason}


def results_to_json(results) -> dict:
    """``{name: result.to_dict()}`` for a dict (or an iterable) of :class:`MetricResult`.

    Parameters
    ----------
    results : dict of MetricResult or iterable of MetricResult
        E.g. :func:`compute_all`'s result.

    Returns
    -------
    dict
        ``{name: {"name", "value", "params", "reason"}}``, JSON-able
        (non-finite floats as strings, an undefined value as None).

    Examples
    --------
    >>> import numpy as np
    >>> out = results_to_json([psnr(np.ones((1, 1, 3)), np.ones((1, 1, 3)))])
    >>> out["psnr"]["value"], out["psnr"]["reason"]
    ('inf', None)
    """
    items = results.values() if isinstance(results, Mapping) else results
    return {r.name: r.to_dict() for r in items}


# ----------------------------------------------------------------------------
# Validation


def _where(bad: np.ndarray) -> str:
    y, x = np.argwhere(bad)[0][:2]
    return f"first at (y, x) = ({int(y)}, {int(x)})"


def _check_one(img, name: str, channels: int | None, allow_negative: bool) -> np.ndarray:
    arr = np.asarray(img)
    if arr.dtype == object or not (np.issubdtype(arr.dtype, np.floating)
                                   or np.issubdtype(arr.dtype, np.integer)):
        raise ValueError(f"{name} must be a numeric array, got dtype {arr.dtype}")
    want = f"H x W x {channels}" if channels else "H x W x C"
    if arr.ndim != 3 or (channels is not None and arr.shape[-1] != channels):
        raise ValueError(f"{name} must be an {want} image, got shape {arr.shape}")
    if arr.shape[0] == 0 or arr.shape[1] == 0 or arr.shape[2] == 0:
        raise ValueError(f"{name} is empty (shape {arr.shape})")
    arr = arr.astype(np.float64, copy=False)
    finite = np.isfinite(arr)
    if not finite.all():
        n_nan = int(np.isnan(arr).sum())
        n_inf = int(np.isinf(arr).sum())
        bad_px = ~finite.all(axis=-1)
        raise ValueError(
            f"{name} has non-finite values in {int(bad_px.sum())} pixel(s) "
            f"({n_nan} NaN, {n_inf} +/-Inf channel values), {_where(bad_px)}")
    if not allow_negative:
        neg_px = (arr < 0).any(axis=-1)
        if neg_px.any():
            raise ValueError(
                f"{name} has negative radiance in {int(neg_px.sum())} pixel(s) "
                f"(min {arr.min():.6g}), {_where(neg_px)}; radiance must be >= 0")
    return arr


def check_images(reference, test, *, mask=None, channels: int | None = 3,
                 names=("reference", "test"), allow_negative: bool = False):
    """Validate a reference / test pair and an optional mask.

    Parameters
    ----------
    reference, test : array (H, W, C), linear radiance; C must equal
        ``channels`` (3) unless ``channels`` is None.
    mask : None or bool array (H, W), True for the pixels that count.
    channels : int or None, the required channel count.
    names : the two images' names used in messages.
    allow_negative : bool, accept negative values (for signed data such as
        differences); radiance is refused when negative.

    Returns
    -------
    (reference, test, mask) : the images as float64 arrays and the mask as a
        bool (H, W) array, or None when no mask was given.

    Raises
    ------
    ValueError
        With a message naming the image and the problem: wrong dimensions,
        mismatched shapes, non-finite values (how many pixels, NaN / Inf
        counts), negative radiance (how many pixels, the minimum), a mask of
        the wrong shape or dtype, a mask that selects no pixel.
    """
    call = _CALL.get()
    if (call is not None and reference is call.r and test is call.t
            and (mask is call.m or mask is None) and channels == 3 and not allow_negative):
        return call.r, call.t, mask                    # checked by compute_all already
    ref = _check_one(reference, names[0], channels, allow_negative)
    tst = _check_one(test, names[1], channels, allow_negative)
    if ref.shape != tst.shape:
        raise ValueError(f"{names[0]} and {names[1]} differ in shape: {ref.shape} vs {tst.shape}")
    m = check_mask(mask, ref.shape[:2])
    return ref, tst, m


def check_mask(mask, hw) -> np.ndarray | None:
    """Validate a boolean (H, W) mask against image size ``hw``; None passes through.

    Parameters
    ----------
    mask : None or array (H, W) of bool
        True for the pixels that count.
    hw : tuple (H, W)
        The images' size.

    Returns
    -------
    numpy.ndarray or None
        The mask as a bool array, None when ``mask`` is None.

    Raises
    ------
    ValueError
        A mask of another shape or dtype, or one that selects no pixel.

    Examples
    --------
    >>> import numpy as np
    >>> check_mask(None, (2, 2)) is None
    True
    >>> int(check_mask(np.array([[True, False], [False, False]]), (2, 2)).sum())
    1
    >>> check_mask(np.zeros((2, 2), bool), (2, 2))
    Traceback (most recent call last):
    ...
    ValueError: mask selects no pixels (all False): nothing to compare
    """
    if mask is None:
        return None
    m = np.asarray(mask)
    if m.shape != tuple(hw):
        raise ValueError(f"mask must have shape (H, W) = {tuple(hw)} to match the images, "
                         f"got {m.shape}")
    if m.dtype != np.bool_:
        raise ValueError(f"mask must be boolean, got dtype {m.dtype}; "
                         "pass mask.astype(bool) if 0/1 values are meant")
    if not m.any():
        raise ValueError("mask selects no pixels (all False): nothing to compare")
    return m


# ----------------------------------------------------------------------------
# Work done once: per compute_all call, and per reference across calls


class _Call:
    """One :func:`compute_all` call: its checked images (metric functions that
    receive these very arrays skip the checks) and the reference's digest."""

    def __init__(self, r, t, m):
        self.r, self.t, self.m = r, t, m
        self.digest = _digest(r)
        self.local: dict = {}


#: The :class:`_Call` in progress in this thread (or task), None outside compute_all.
_CALL: contextvars.ContextVar = contextvars.ContextVar("compare_metrics_call", default=None)

#: What the metrics derive from a reference alone (its display image and
#: CIELAB at an exposure), kept by content for the next test image against the
#: same reference (a comparison measures every variant against one); the
#: latest :data:`REFERENCE_MEMO_SIZE` entries, read-only arrays.
_REFERENCE_MEMO: dict = {}
REFERENCE_MEMO_SIZE = 4
_MEMO_LOCK = threading.Lock()


def _digest(arr: np.ndarray) -> str:
    a = np.ascontiguousarray(arr)
    return f"{hashlib.blake2b(a.data, digest_size=16).hexdigest()}{a.shape}{a.dtype.str}"


def _derived(kind: str, img: np.ndarray, exposure: float, compute):
    """``compute()`` of ``img`` (a metric's own transform of it, e.g. its
    display image): once per :func:`compute_all` call for the test image, once
    per reference content across calls (:data:`_REFERENCE_MEMO`); computed
    anew outside compute_all."""
    call = _CALL.get()
    if call is None or (img is not call.r and img is not call.t):
        return compute()
    if img is call.t:
        key = (kind, float(exposure))
        if key not in call.local:
            call.local[key] = compute()
        return call.local[key]
    key = (kind, call.digest, float(exposure))
    with _MEMO_LOCK:
        hit = _REFERENCE_MEMO.pop(key, None)
    if hit is None:
        hit = compute()
        hit.setflags(write=False)
    with _MEMO_LOCK:
        _REFERENCE_MEMO[key] = hit                     # the most recent last
        for old in list(_REFERENCE_MEMO)[:-REFERENCE_MEMO_SIZE]:
            _REFERENCE_MEMO.pop(old, None)
    return hit


def _display(img: np.ndarray, exposure: float) -> np.ndarray:
    """:func:`~compare.io.display.to_display` of a checked image, computed once (:func:`_derived`)."""
    return _derived("display", img, exposure, lambda: to_display(img, exposure=exposure))


def _select(arr: np.ndarray, mask) -> np.ndarray:
    """Pixels of ``arr`` (H, W, ...) inside ``mask`` as (N, ...); all pixels if None."""
    if mask is None:
        return arr.reshape((-1,) + arr.shape[2:])
    return arr[mask]


def _error(r: np.ndarray, t: np.ndarray, m) -> np.ndarray:
    """``_select(t - r, m)`` of checked images (N, 3), once per :func:`compute_all`
    call for its images (mse, rmse, mae, relative_mse and bias share it)."""
    call = _CALL.get()
    if call is None or r is not call.r or t is not call.t or m is not call.m:
        return _select(t - r, m)
    if "error" not in call.local:
        call.local["error"] = _select(t - r, m)
    return call.local["error"]


def _n_pixels(shape, mask) -> int:
    return int(shape[0] * shape[1]) if mask is None else int(mask.sum())


def _base_params(domain: str, shape, mask, **extra) -> dict:
    p = {"domain": domain, "pixels": _n_pixels(shape, mask), "masked": mask is not None}
    p.update(extra)
    return p


# ----------------------------------------------------------------------------
# Linear metrics


def luminance(rgb) -> np.ndarray:
    """Luminance Y of linear Rec.709 RGB, array (..., 3) -> (...), float64.

    ``Y = 0.212671 R + 0.715160 G + 0.072169 B`` (:data:`LUMINANCE_WEIGHTS`),
    what Mitsuba's ``mi.luminance`` computes; radiance in, radiance out
    (W m^-2 sr^-1).

    Parameters
    ----------
    rgb : array-like (..., 3)
        Linear Rec.709 RGB (radiance, or a reflectance).

    Returns
    -------
    numpy.ndarray (...) float64
        The luminance, in the unit of ``rgb``.

    Examples
    --------
    The weights sum to 1, so white has luminance 1; one channel gives its weight
    times the value (2 x 0.212671 for red 2):

    >>> float(luminance([1.0, 1.0, 1.0]))
    1.0
    >>> luminance([[0.0, 1.0, 0.0], [2.0, 0.0, 0.0]]).tolist()
    [0.71516, 0.425342]
    """
    return np.asarray(rgb, dtype=np.float64) @ np.asarray(LUMINANCE_WEIGHTS)


def mse(reference, test, *, mask=None) -> MetricResult:
    """Mean squared error of linear radiance.

    ``mean((test - reference)^2)`` over the masked pixels and the 3 channels;
    units: radiance squared.

    Parameters
    ----------
    reference, test : array (H, W, 3)
        Linear RGB radiance, >= 0 and finite (:func:`check_images`).
    mask : None or bool array (H, W)
        The pixels that count (all when None).

    Returns
    -------
    MetricResult
        ``value`` in (W m^-2 sr^-1)^2; ``params`` with the domain and the
        pixel count.

    Examples
    --------
    Every channel 0.5 too bright: the MSE is 0.5^2. One pixel off by 1.5
    instead: (3 x 1.5^2 + 9 x 0.5^2) / 12 = 0.75; masked to the other three
    pixels it is 0.25 again:

    >>> import numpy as np
    >>> ref, test = np.zeros((2, 2, 3)), np.full((2, 2, 3), 0.5)
    >>> mse(ref, test).value
    0.25
    >>> test[0, 0] = 1.5
    >>> mse(ref, test).value
    0.75
    >>> res = mse(ref, test, mask=np.array([[False, True], [True, True]]))
    >>> res.value, res.params["pixels"], res.params["masked"]
    (0.25, 3, True)
    """
    r, t, m = check_images(reference, test, mask=mask)
    d = _error(r, t, m)
    return MetricResult("mse", float(np.mean(d * d)), _base_params("radiance", r.shape, m))


def rmse(reference, test, *, mask=None) -> MetricResult:
    """Root mean squared error, ``sqrt(mse)``; units: radiance.

    Parameters
    ----------
    reference, test : array (H, W, 3)
        Linear RGB radiance.
    mask : None or bool array (H, W)
        The pixels that count.

    Returns
    -------
    MetricResult
        ``value`` in W m^-2 sr^-1, the square root of :func:`mse`'s.

    Examples
    --------
    Half the channels off by 1, half by 0: MSE 1/2, RMSE sqrt(1/2):

    >>> import numpy as np
    >>> ref = np.zeros((1, 2, 3))
    >>> test = np.array([[[1.0, 1.0, 1.0], [0.0, 0.0, 0.0]]])
    >>> rmse(ref, test).value == 0.5 ** 0.5
    True
    >>> rmse(ref, ref).value
    0.0
    """
    res = mse(reference, test, mask=mask)
    return MetricResult("rmse", math.sqrt(res.value), dict(res.params))


def mae(reference, test, *, mask=None) -> MetricResult:
    """Mean absolute error, ``mean(|test - reference|)`` over pixels and channels; radiance.

    Parameters
    ----------
    reference, test : array (H, W, 3)
        Linear RGB radiance.
    mask : None or bool array (H, W)
        The pixels that count.

    Returns
    -------
    MetricResult
        ``value`` in W m^-2 sr^-1.

    Examples
    --------
    One pixel 1 too dark, one 3 too bright: (3 x 1 + 3 x 3) / 6 = 2, while the
    bias cancels to 1:

    >>> import numpy as np
    >>> ref = np.full((1, 2, 3), 2.0)
    >>> test = np.array([[[1.0, 1.0, 1.0], [5.0, 5.0, 5.0]]])
    >>> mae(ref, test).value, bias(ref, test).value
    (2.0, 1.0)
    """
    r, t, m = check_images(reference, test, mask=mask)
    return MetricResult("mae", float(np.mean(np.abs(_error(r, t, m)))),
                        _base_params("radiance", r.shape, m))


def relative_mse(reference, test, *, mask=None, eps: float = RELATIVE_MSE_EPS) -> MetricResult:
    """Relative MSE, ``mean((test - reference)^2 / (reference^2 + eps))``, dimensionless.

    Per channel, then averaged over pixels and channels. ``eps`` (radiance
    squared, default 1e-2) keeps dark pixels from dominating.

    Parameters
    ----------
    reference, test : array (H, W, 3)
        Linear RGB radiance.
    mask : None or bool array (H, W)
        The pixels that count.
    eps : float > 0
        Added to the squared reference, in radiance^2 (:data:`RELATIVE_MSE_EPS`).

    Returns
    -------
    MetricResult
        ``value`` dimensionless; ``params`` with ``eps`` and its unit.

    Examples
    --------
    A reference of 1 against a test of 2: 1 / (1 + 0.01); with eps = 1, 1 / 2:

    >>> import numpy as np
    >>> ref, test = np.ones((2, 2, 3)), np.full((2, 2, 3), 2.0)
    >>> round(relative_mse(ref, test).value, 12) == round(1 / 1.01, 12)
    True
    >>> relative_mse(ref, test, eps=1.0).value
    0.5
    """
    if not eps > 0:
        raise ValueError(f"eps must be > 0, got {eps!r}")
    r, t, m = check_images(reference, test, mask=mask)
    rs, d = _select(r, m), _error(r, t, m)
    return MetricResult("relative_mse", float(np.mean(d * d / (rs * rs + eps))),
                        _base_params("radiance", r.shape, m, eps=float(eps),
                                     eps_unit="radiance^2"))


def bias(reference, test, *, mask=None) -> MetricResult:
    """Mean signed error, ``mean(test - reference)``; radiance; > 0: test brighter.

    Parameters
    ----------
    reference, test : array (H, W, 3)
        Linear RGB radiance.
    mask : None or bool array (H, W)
        The pixels that count.

    Returns
    -------
    MetricResult
        ``value`` in W m^-2 sr^-1.

    Examples
    --------
    >>> import numpy as np
    >>> bias(np.ones((2, 2, 3)), np.full((2, 2, 3), 0.5)).value
    -0.5
    """
    r, t, m = check_images(reference, test, mask=mask)
    return MetricResult("bias", float(np.mean(_error(r, t, m))),
                        _base_params("radiance", r.shape, m))


def energy_ratio(reference, test, *, mask=None) -> MetricResult:
    """Ratio of mean luminances, ``mean(Y(test)) / mean(Y(reference))``, dimensionless.

    Y with Mitsuba's weights (:func:`luminance`); 1 means equal energy.
    Raises :class:`UndefinedMetricError` when the reference's mean luminance
    is 0 (no light reaches the camera in the compared pixels).

    Parameters
    ----------
    reference, test : array (H, W, 3)
        Linear RGB radiance.
    mask : None or bool array (H, W)
        The pixels that count.

    Returns
    -------
    MetricResult
        ``value`` dimensionless; ``params`` with both mean luminances.

    Raises
    ------
    UndefinedMetricError
        The reference's mean luminance is 0 over the mask.

    Examples
    --------
    A grey test twice as bright as its grey reference; a black reference:

    >>> import numpy as np
    >>> energy_ratio(np.ones((2, 2, 3)), np.full((2, 2, 3), 2.0)).value
    2.0
    >>> energy_ratio(np.zeros((2, 2, 3)), np.ones((2, 2, 3)))
    Traceback (most recent call last):
    ...
    compare.analysis.metrics.UndefinedMetricError: energy_ratio: the reference's mean luminance is 0 over the compared pixels (no light reaches the camera), so the ratio is undefined
    """
    r, t, m = check_images(reference, test, mask=mask)
    yr = float(np.mean(_select(luminance(r), m)))
    yt = float(np.mean(_select(luminance(t), m)))
    if yr <= 0.0:
        raise UndefinedMetricError(
            "energy_ratio: the reference's mean luminance is 0 over the compared pixels "
            "(no light reaches the camera), so the ratio is undefined")
    return MetricResult("energy_ratio", yt / yr, _base_params(
        "radiance", r.shape, m, luminance_weights=list(LUMINANCE_WEIGHTS),
        mean_luminance_reference=yr, mean_luminance_test=yt))


# ----------------------------------------------------------------------------
# Display-referred metrics


def _display_pair(reference, test, mask, exposure):
    r, t, m = check_images(reference, test, mask=mask)
    return _display(r, exposure), _display(t, exposure), m


def psnr(reference, test, *, mask=None, exposure: float = 0.0) -> MetricResult:
    """Peak signal-to-noise ratio of the display images, in dB.

    ``10 log10(1 / mse(to_display(ref), to_display(test)))`` with data range
    1 (display values in [0, 1]); ``inf`` for identical display images.
    ``exposure`` in stops as in :func:`compare.io.display.to_display`.

    Parameters
    ----------
    reference, test : array (H, W, 3)
        Linear RGB radiance.
    mask : None or bool array (H, W)
        The pixels that count.
    exposure : float
        Stops: the radiance is scaled by ``2 ** exposure`` before display.

    Returns
    -------
    MetricResult
        ``value`` in dB; ``params`` with the display MSE.

    Examples
    --------
    Radiance 1 displays as 1 and 0 as 0 (the sRGB encoding keeps both ends):
    half the pixels of a white image black give a display MSE of 1/2, so
    PSNR = 10 log10(2). Radiance 4 clips to the same white as 1, so those two
    images display alike:

    >>> import numpy as np
    >>> ref, test = np.ones((2, 2, 3)), np.ones((2, 2, 3))
    >>> test[0] = 0.0
    >>> res = psnr(ref, test)
    >>> round(res.value, 4), round(10 * np.log10(2.0), 4), round(res.params["display_mse"], 12)
    (3.0103, 3.0103, 0.5)
    >>> psnr(4.0 * ref, ref).value
    inf
    """
    dr, dt, m = _display_pair(reference, test, mask, exposure)
    d = _select(dt - dr, m)
    err = float(np.mean(d * d))
    value = math.inf if err == 0.0 else 10.0 * math.log10(1.0 / err)
    return MetricResult("psnr", value, _base_params(
        "display", dr.shape, m, exposure=float(exposure), data_range=1.0,
        display_mse=err, unit="dB"))


def ssim(reference, test, *, mask=None, exposure: float = 0.0, win_size: int | None = None,
         gaussian_weights: bool = False) -> MetricResult:
    """Structural similarity of the display images (scikit-image), in [-1, 1].

    ``skimage.metrics.structural_similarity(ref, test, channel_axis=-1,
    data_range=1.0, win_size=win_size, gaussian_weights=gaussian_weights)``
    on the display images; ``win_size=None`` means scikit-image's default
    (7, or 11 with ``gaussian_weights``, sigma 1.5), K1 = 0.01, K2 = 0.03 and
    sample covariances (scikit-image's defaults throughout). Without a mask the
    value is scikit-image's own mean (which leaves out a border of
    ``(win_size - 1) // 2`` pixels); with a mask the full SSIM map (mean over
    channels) is averaged over the masked pixels inside that same border, so an
    all-True mask gives the unmasked value. Images need at least ``win_size``
    pixels in each direction.

    Parameters
    ----------
    reference, test : array (H, W, 3)
        Linear RGB radiance.
    mask : None or bool array (H, W)
        The pixels that count.
    exposure : float
        Stops, as in :func:`psnr`.
    win_size : None or odd int >= 3
        The window's side in pixels.
    gaussian_weights : bool
        Gaussian-weighted windows (scikit-image's option).

    Returns
    -------
    MetricResult
        ``value`` dimensionless, 1 for identical display images.

    Raises
    ------
    UndefinedMetricError
        Images smaller than the window, or a mask with no pixel inside the border.

    Examples
    --------
    Two flat images have no variance, so SSIM is its luminance term alone,
    (2 a b + C1) / (a^2 + b^2 + C1) with C1 = (0.01 x 1)^2: for display white
    (a = 1) against black (b = 0), C1 / (1 + C1):

    >>> import numpy as np
    >>> white, black = np.ones((8, 8, 3)), np.zeros((8, 8, 3))
    >>> ssim(white, white).value
    1.0
    >>> round(ssim(white, black).value, 12) == round(1e-4 / (1 + 1e-4), 12)
    True
    """
    from skimage.metrics import structural_similarity

    dr, dt, m = _display_pair(reference, test, mask, exposure)
    if win_size is None:
        win_size = 11 if gaussian_weights else 7
    if int(win_size) != win_size or win_size < 3 or win_size % 2 == 0:
        raise ValueError(f"ssim: win_size must be an odd integer >= 3, got {win_size!r}")
    win_size = int(win_size)
    if min(dr.shape[:2]) < win_size:
        raise UndefinedMetricError(f"ssim needs images of at least {win_size} x {win_size} pixels "
                         f"(win_size), got {dr.shape[0]} x {dr.shape[1]}")
    if gaussian_weights:
        mean, smap = structural_similarity(dr, dt, channel_axis=-1, data_range=1.0,
                                           win_size=win_size, gaussian_weights=True, full=True)
    else:
        mean, smap = _ssim_uniform(dr, dt, win_size, _ssim_reference_stats(dr, win_size,
                                                                         reference, exposure))
    pad = (win_size - 1) // 2
    if m is None:
        value = float(mean)
    else:
        inner = np.zeros_like(m)
        inner[pad:m.shape[0] - pad, pad:m.shape[1] - pad] = True
        sel = m & inner
        if not sel.any():
            raise UndefinedMetricError(f"ssim: the mask selects no pixel farther than {pad} pixels "
                             "from the image border, where SSIM is not defined")
        value = float(np.mean(smap[sel], dtype=np.float64))
    return MetricResult("ssim", value, _base_params(
        "display", dr.shape, m, exposure=float(exposure), data_range=1.0,
        win_size=int(win_size), gaussian_weights=bool(gaussian_weights),
        border_excluded=pad, K1=0.01, K2=0.03, use_sample_covariance=True,
        implementation="skimage.metrics.structural_similarity"))


def _ssim_reference_stats(dr: np.ndarray, win_size: int, reference, exposure) -> np.ndarray:
    """(2, H, W, 3): the window means of the reference's display values and of
    their squares (scikit-image's ``ux`` and ``uxx`` of each channel), kept with
    the reference (:func:`_derived`) for the next test image."""
    from scipy.ndimage import uniform_filter

    def compute():
        out = np.empty((2,) + dr.shape)
        for ch in range(dr.shape[-1]):
            x = dr[..., ch]
            out[0, ..., ch] = uniform_filter(x, size=win_size)
            out[1, ..., ch] = uniform_filter(x * x, size=win_size)
        return out

    return _derived(f"ssim{win_size}", reference, exposure, compute)


def _ssim_uniform(dr: np.ndarray, dt: np.ndarray, win_size: int, ref_stats: np.ndarray):
    """``skimage.metrics.structural_similarity(dr, dt, channel_axis=-1,
    data_range=1.0, win_size=win_size, full=True)`` (uniform windows, K1 =
    0.01, K2 = 0.03, sample covariance), its steps taken in scikit-image 0.26's
    order so the numbers are its own (``tests/analysis/test_metrics.py``
    compares them), with the reference's window statistics given (computed
    once per reference). Returns (mean SSIM, map (H, W, 3))."""
    from scipy.ndimage import uniform_filter

    cov_norm = win_size ** 2 / (win_size ** 2 - 1)
    c1, c2 = (0.01 * 1.0) ** 2, (0.03 * 1.0) ** 2
    pad = (win_size - 1) // 2
    smap = np.empty(dr.shape)
    means = np.empty(dr.shape[-1])
    for ch in range(dr.shape[-1]):
        x, y = dr[..., ch], dt[..., ch]
        ux, uxx = ref_stats[0, ..., ch], ref_stats[1, ..., ch]
        uy = uniform_filter(y, size=win_size)
        uyy = uniform_filter(y * y, size=win_size)
        uxy = uniform_filter(x * y, size=win_size)
        vx = cov_norm * (uxx - ux * ux)
        vy = cov_norm * (uyy - uy * uy)
        vxy = cov_norm * (uxy - ux * uy)
        a1, a2, b1, b2 = (2 * ux * uy + c1, 2 * vxy + c2, ux ** 2 + uy ** 2 + c1, vx + vy + c2)
        smap[..., ch] = (a1 * a2) / (b1 * b2)
        means[ch] = smap[pad:smap.shape[0] - pad, pad:smap.shape[1] - pad, ch].mean(
            dtype=np.float64)
    return means.mean(), smap


def display_to_lab(display) -> np.ndarray:
    """CIE L*a*b* of display-referred sRGB values, array (..., 3) -> (..., 3) float64.

    ``colour.sRGB_to_XYZ`` (sRGB decoding, sRGB primaries, D65; XYZ with
    Y = 1 for display white) then ``colour.XYZ_to_Lab`` with the white
    :data:`LAB_ILLUMINANT` (D65, CIE 1931 2 degree). L* in [0, 100]. (Display
    white maps to L* = 100 with |a*|, |b*| < 0.01: the sRGB matrix's rounding.)

    Parameters
    ----------
    display : array-like (..., 3)
        sRGB-encoded display values in [0, 1] (:func:`~compare.io.display.to_display`).

    Returns
    -------
    numpy.ndarray (..., 3) float64
        L* (0 to 100), a*, b*.

    Examples
    --------
    >>> import numpy as np
    >>> (np.round(display_to_lab([1.0, 1.0, 1.0]), 2) + 0.0).tolist()
    [100.0, 0.01, 0.0]
    >>> display_to_lab([[0.0, 0.0, 0.0]]).tolist()
    [[0.0, 0.0, 0.0]]
    """
    xyz = colour.sRGB_to_XYZ(np.asarray(display, dtype=np.float64),
                             illuminant=np.asarray(LAB_ILLUMINANT))
    return np.asarray(colour.XYZ_to_Lab(xyz, illuminant=np.asarray(LAB_ILLUMINANT)),
                      dtype=np.float64)


def delta_e_lab(lab_reference, lab_test) -> np.ndarray:
    """CIEDE2000 colour difference of L*a*b* values, arrays (..., 3) -> (...) float64.

    ``colour.delta_E(a, b, method="CIE 2000")`` with kL = kC = kH = 1. This is
    the function every Delta E of the project goes through (and the one the
    Sharma, Wu and Dalal 2005 test data check). Inputs broadcast.

    Parameters
    ----------
    lab_reference, lab_test : array-like (..., 3)
        CIE L*a*b* values; they broadcast against each other.

    Returns
    -------
    numpy.ndarray (...) float64
        Delta E 2000 (about 1: just noticeable).

    Raises
    ------
    ValueError
        An input whose last axis is not 3.

    Examples
    --------
    The first pair of Sharma, Wu and Dalal's test data (2.0425), and two
    greys 10 apart in L* around L* = 50, where CIEDE2000's lightness weight is 1:

    >>> round(float(delta_e_lab([50.0, 2.6772, -79.7751], [50.0, 0.0, -82.7485])), 4)
    2.0425
    >>> float(delta_e_lab([45.0, 0.0, 0.0], [55.0, 0.0, 0.0]))
    10.0

    References
    ----------
    G. Sharma, W. Wu, E. N. Dalal, "The CIEDE2000 color-difference formula:
    implementation notes, supplementary test data, and mathematical
    observations", Color Res. Appl. 30(1), 21-30, 2005.
    """
    a = np.asarray(lab_reference, dtype=np.float64)
    b = np.asarray(lab_test, dtype=np.float64)
    if a.shape[-1:] != (3,) or b.shape[-1:] != (3,):
        raise ValueError(f"delta_e_lab needs L*a*b* arrays of shape (..., 3), "
                         f"got {a.shape} and {b.shape}")
    a, b = np.broadcast_arrays(a, b)
    return np.asarray(colour.delta_E(a, b, method="CIE 2000"), dtype=np.float64)


def _delta_e_map_checked(r, t, exposure) -> np.ndarray:
    return delta_e_lab(
        _derived("lab", r, exposure, lambda: display_to_lab(_display(r, exposure))),
        _derived("lab", t, exposure, lambda: display_to_lab(_display(t, exposure))))


def delta_e_map(reference, test, *, exposure: float = 0.0) -> np.ndarray:
    """Per-pixel CIEDE2000 of the display images, array (H, W) float64.

    radiance -> :func:`~compare.io.display.to_display` -> :func:`display_to_lab`
    -> :func:`delta_e_lab`.

    Parameters
    ----------
    reference, test : array (H, W, 3)
        Linear RGB radiance.
    exposure : float
        Stops, as in :func:`psnr`.

    Returns
    -------
    numpy.ndarray (H, W) float64
        Delta E 2000 per pixel.

    Examples
    --------
    White against black is L* 100 against 0, at mean lightness 50 (weight 1):

    >>> import numpy as np
    >>> np.round(delta_e_map(np.ones((1, 2, 3)), np.zeros((1, 2, 3))), 4).tolist()
    [[100.0, 100.0]]
    """
    r, t, _ = check_images(reference, test)
    return _delta_e_map_checked(r, t, exposure)


def delta_e(reference, test, *, mask=None, exposure: float = 0.0) -> dict[str, MetricResult]:
    """Mean, median and 95th percentile of the CIEDE2000 map over the mask.

    Returns ``{"delta_e_mean", "delta_e_median", "delta_e_p95"}`` results;
    the percentile uses numpy's default linear interpolation. Units: Delta
    E 2000 (about 1 = just noticeable).

    Parameters
    ----------
    reference, test : array (H, W, 3)
        Linear RGB radiance.
    mask : None or bool array (H, W)
        The pixels that count.
    exposure : float
        Stops, as in :func:`psnr`.

    Returns
    -------
    dict of MetricResult
        The three statistics of :func:`delta_e_map` over the mask.

    Examples
    --------
    One pixel of four black instead of white: Delta E 100 there, 0 elsewhere;
    mean 25, median 0, and the 95th percentile 0 + 0.85 (100 - 0) by linear
    interpolation between the two largest values:

    >>> import numpy as np
    >>> ref, test = np.ones((2, 2, 3)), np.ones((2, 2, 3))
    >>> test[0, 0] = 0.0
    >>> res = delta_e(ref, test)
    >>> [round(res[k].value, 3) for k in ("delta_e_mean", "delta_e_median", "delta_e_p95")]
    [25.0, 0.0, 85.0]
    """
    r, t, m = check_images(reference, test, mask=mask)
    return _delta_e_summary(_delta_e_map_checked(r, t, exposure), r.shape, m, exposure)


def _delta_e_summary(dmap, shape, m, exposure) -> dict[str, MetricResult]:
    """The three :func:`delta_e` results from its (H, W) map."""
    vals = _select(dmap, m)
    p = _base_params("display", shape, m, exposure=float(exposure),
                     difference_space="CIELAB", method="CIE 2000", illuminant="D65 (CIE 1931 2 degree)",
                     illuminant_xy=list(LAB_ILLUMINANT), colourspace="sRGB")
    return {
        "delta_e_mean": MetricResult("delta_e_mean", float(np.mean(vals)), dict(p)),
        "delta_e_median": MetricResult("delta_e_median", float(np.median(vals)), dict(p)),
        "delta_e_p95": MetricResult("delta_e_p95", float(np.percentile(vals, 95.0)),
                                    dict(p, percentile=95.0, interpolation="linear")),
    }


# ----------------------------------------------------------------------------
# FLIP


def _flip_params(ppd, extra=None) -> dict:
    p = {} if ppd is None else {"ppd": float(ppd)}
    if extra:
        p.update(extra)
    return p


def _flip_run(ref, test, mode: str, parameters: dict):
    """FLIP of float32 copies: (map (H, W) float64, the parameters used).

    :mod:`compare.analysis.flip` computes it (flip-evaluator's numbers to
    float32 rounding, several times faster, the reference's half once per
    reference); flip-evaluator itself only for an HDR ``numExposures`` below 2,
    which that module does not take.
    """
    from compare.analysis import flip as _flip

    p = dict(parameters or {})
    ppd = float(p.get("ppd", _flip.DEFAULT_PPD))
    if mode == "LDR":
        fmap = _flip.ldr_flip_map(ref, test, ppd)
        used = {"ppd": float(np.float32(ppd)), "startExposure": math.inf,
                "stopExposure": math.inf, "numExposures": -1.0, "tonemapper": "aces"}
        return np.asarray(fmap, dtype=np.float64).reshape(ref.shape[:2]), used
    if p.get("numExposures") is None or p["numExposures"] >= 2:
        tonemapper = str(p.get("tonemapper", "aces"))
        if tonemapper.lower() not in _flip.TONEMAPPERS:
            raise ValueError(f"hdr_flip: tonemapper must be one of {', '.join(_flip.TONEMAPPERS)}, "
                             f"got {tonemapper!r}")
        fmap, used = _flip.hdr_flip_map(ref, test, ppd, start=p.get("startExposure"),
                                        stop=p.get("stopExposure"), num=p.get("numExposures"),
                                        tonemapper=tonemapper)
        return np.asarray(fmap, dtype=np.float64).reshape(ref.shape[:2]), used
    return _flip_evaluator_run(ref, test, mode, p)


def _flip_evaluator_run(ref, test, mode: str, parameters: dict):
    """flip_evaluator.evaluate on float32 copies; returns (map (H, W) float64, params)."""
    # FLIP runs on OpenMP (its own libgomp). GOMP's default is to spin-wait
    # between parallel regions; where the cores are shared (2 cores and other
    # work) that made each call 4x slower and 5x the CPU (measured: 176 ms
    # against 42 ms for 128 x 96). PASSIVE waits sleep instead. The variable is
    # read once, when libgomp loads (the import below); a user's own setting wins.
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    import flip_evaluator

    r32 = np.ascontiguousarray(ref, dtype=np.float32)
    t32 = np.ascontiguousarray(test, dtype=np.float32)
    kwargs = {"applyMagma": False}
    if parameters:
        kwargs["parameters"] = dict(parameters)
    fmap, _mean, used = flip_evaluator.evaluate(r32, t32, mode, **kwargs)
    fmap = np.asarray(fmap, dtype=np.float64).reshape(ref.shape[:2])
    return fmap, {str(k): (v if isinstance(v, str) else float(v)) for k, v in used.items()}


def flip_map(reference, test, *, exposure: float = 0.0, ppd: float | None = None) -> np.ndarray:
    """LDR-FLIP error map of the display images, array (H, W) float64 in [0, 1].

    Parameters
    ----------
    reference, test : array (H, W, 3)
        Linear RGB radiance.
    exposure : float
        Stops, as in :func:`psnr`.
    ppd : None or float
        Pixels per degree (FLIP's default 67.02 when None).

    Returns
    -------
    numpy.ndarray (H, W) float64
        The map that :func:`flip` averages.

    Examples
    --------
    >>> import numpy as np
    >>> grey = np.full((4, 4, 3), 0.5)
    >>> flip_map(grey, grey).max()
    0.0
    """
    r, t, _ = check_images(reference, test)
    fmap, _ = _flip_run(_display(r, exposure), _display(t, exposure), "LDR", _flip_params(ppd))
    return fmap


def flip(reference, test, *, mask=None, exposure: float = 0.0,
         ppd: float | None = None) -> MetricResult:
    """Mean LDR-FLIP error of the display images, in [0, 1] (0: identical).

    ``flip_evaluator.evaluate(to_display(ref), to_display(test), "LDR")``'s
    numbers (to float32 rounding, :mod:`compare.analysis.flip`) on float32
    copies; the map is averaged over the mask in float64 (without a
    mask it equals FLIP's own mean to float32 precision). ``ppd``: pixels per
    degree, FLIP's default (67.02) when None. FLIP's parameters are recorded
    under ``params["flip"]``.

    Parameters
    ----------
    reference, test : array (H, W, 3)
        Linear RGB radiance.
    mask : None or bool array (H, W)
        The pixels that count.
    exposure : float
        Stops, as in :func:`psnr`.
    ppd : None or float
        Pixels per degree.

    Returns
    -------
    MetricResult
        ``value`` in [0, 1]; ``params["flip"]`` with FLIP's settings.

    Examples
    --------
    Two flat greys, linear 0.5 and 0.25: no edges, so FLIP is its colour term,
    the HyAB distance of the two L* (116 x 0.5^(1/3) - 16 = 76.07 and
    57.08) to the power 0.7, mapped linearly from [0, 0.4 cmax) to [0, 0.95)
    with FLIP's cmax = 41.276:

    >>> import numpy as np
    >>> res = flip(np.full((8, 8, 3), 0.5), np.full((8, 8, 3), 0.25))
    >>> round(res.value, 3), round((76.069 - 57.075) ** 0.7 * 0.95 / (0.4 * 41.276), 3)
    (0.452, 0.452)
    >>> round(res.params["flip"]["ppd"], 2)
    67.02
    """
    r, t, m = check_images(reference, test, mask=mask)
    return _flip_with_map(r, t, mask=m, exposure=exposure, ppd=ppd)[0]


def _flip_with_map(r, t, *, mask, exposure, ppd):
    """(:func:`flip` result, its (H, W) map) of checked images."""
    fmap, used = _flip_run(_display(r, exposure), _display(t, exposure), "LDR",
                           _flip_params(ppd))
    return MetricResult("flip", float(np.mean(_select(fmap, mask))), _base_params(
        "display", r.shape, mask, exposure=float(exposure), mode="LDR", flip=used)), fmap


def hdr_flip(reference, test, *, mask=None, ppd: float | None = None,
             start_exposure: float | None = None, stop_exposure: float | None = None,
             num_exposures: int | None = None, tonemapper: str | None = None,
             return_map: bool = False):
    """Mean HDR-FLIP error of the linear images, in [0, 1] (0: identical).

    ``flip_evaluator.evaluate(ref, test, "HDR")``'s numbers (to float32
    rounding, :mod:`compare.analysis.flip`) on float32 copies of the linear
    radiance. FLIP chooses the exposure range (in stops) from the reference
    unless ``start_exposure`` / ``stop_exposure`` are given; the range
    actually used is recorded in ``params["flip"]`` (``startExposure``,
    ``stopExposure``, ``numExposures``, ``tonemapper``, ``ppd``). With
    ``return_map`` the (H, W) float64 map is returned too, as
    ``(result, map)``.

    Parameters
    ----------
    reference, test : array (H, W, 3)
        Linear RGB radiance.
    mask : None or bool array (H, W)
        The pixels that count.
    ppd : None or float
        Pixels per degree.
    start_exposure, stop_exposure : None or float
        The exposure range in stops (both or neither).
    num_exposures : None or int
        How many exposures (FLIP's ``max(2, ceil(stop - start))`` when None).
    tonemapper : None or str
        ``"aces"`` (FLIP's default), ``"reinhard"`` or ``"hable"``.
    return_map : bool
        Return ``(result, map)``.

    Returns
    -------
    MetricResult, or (MetricResult, numpy.ndarray (H, W) float64)
        ``value`` in [0, 1].

    Raises
    ------
    UndefinedMetricError
        A reference that is black everywhere, or whose brightest luminance is
        below float32's epsilon (FLIP's floor for the median luminance), without
        an explicit exposure range: FLIP's range would be empty (flip-evaluator
        would exit the process).

    Examples
    --------
    FLIP maps the brightest luminance Y_max to 0.85 at the start exposure:
    ACES reaches 0.85 at x = 2.1188, so for a reference of luminance 1 the
    range starts at log2(2.1188) = 1.0833 stops:

    >>> import numpy as np
    >>> ref = np.ones((8, 8, 3))
    >>> res = hdr_flip(ref, ref)
    >>> res.value, round(res.params["flip"]["startExposure"], 4)
    (0.0, 1.0833)
    >>> hdr_flip(np.zeros((8, 8, 3)), ref).value
    Traceback (most recent call last):
    ...
    compare.analysis.metrics.UndefinedMetricError: hdr_flip: the reference is black everywhere, so FLIP has no exposure range to choose (give start_exposure and stop_exposure to compute it anyway)
    """
    r, t, m = check_images(reference, test, mask=mask)
    extra = {}
    if start_exposure is not None:
        extra["startExposure"] = float(start_exposure)
    if stop_exposure is not None:
        extra["stopExposure"] = float(stop_exposure)
    if (start_exposure is None) != (stop_exposure is None):
        raise ValueError("hdr_flip: give both start_exposure and stop_exposure, or neither")
    if start_exposure is not None and start_exposure > stop_exposure:
        raise ValueError(f"hdr_flip: start_exposure ({start_exposure}) must be <= "
                         f"stop_exposure ({stop_exposure})")
    if num_exposures is not None:
        extra["numExposures"] = int(num_exposures)
    if tonemapper is not None:
        extra["tonemapper"] = str(tonemapper)
    if start_exposure is None and not (luminance(r) > 0).any():
        raise UndefinedMetricError(
            "hdr_flip: the reference is black everywhere, so FLIP has no exposure range to "
            "choose (give start_exposure and stop_exposure to compute it anyway)")
    from compare.analysis.flip import EmptyExposureRange

    try:
        fmap, used = _flip_run(r, t, "HDR", _flip_params(ppd, extra))
    except EmptyExposureRange as exc:
        raise UndefinedMetricError(
            f"hdr_flip: the reference's brightest luminance is below float32's epsilon, so "
            f"FLIP's exposure range is empty ({exc}; give start_exposure and stop_exposure "
            f"to compute it anyway)") from None
    res = MetricResult("hdr_flip", float(np.mean(_select(fmap, m))), _base_params(
        "radiance", r.shape, m, mode="HDR", flip=used))
    return (res, fmap) if return_map else res


# ----------------------------------------------------------------------------
# Error maps


def absolute_error_map(reference, test) -> np.ndarray:
    """``mean_c |test - reference|``, array (H, W) float64, radiance units.

    Parameters
    ----------
    reference, test : array (H, W, 3)
        Linear RGB radiance.

    Returns
    -------
    numpy.ndarray (H, W) float64
        The mean over the channels of the absolute difference.

    Examples
    --------
    >>> import numpy as np
    >>> absolute_error_map(np.zeros((1, 1, 3)), np.array([[[1.0, 2.0, 3.0]]])).tolist()
    [[2.0]]
    """
    r, t, _ = check_images(reference, test)
    return np.mean(np.abs(t - r), axis=-1)


def relative_error_map(reference, test, *, eps: float = RELATIVE_ERROR_EPS) -> np.ndarray:
    """``mean_c |test - reference| / (reference + eps)``, array (H, W), dimensionless.

    ``eps`` in radiance units (default 1e-2).

    Parameters
    ----------
    reference, test : array (H, W, 3)
        Linear RGB radiance.
    eps : float > 0
        Added to the reference, in radiance (:data:`RELATIVE_ERROR_EPS`).

    Returns
    -------
    numpy.ndarray (H, W) float64
        Dimensionless.

    Examples
    --------
    A test of 2 against a reference of 1: 1 / (1 + eps):

    >>> import numpy as np
    >>> ref, test = np.ones((1, 1, 3)), np.full((1, 1, 3), 2.0)
    >>> relative_error_map(ref, test, eps=1.0).tolist()
    [[0.5]]
    """
    if not eps > 0:
        raise ValueError(f"eps must be > 0, got {eps!r}")
    r, t, _ = check_images(reference, test)
    return np.mean(np.abs(t - r) / (r + eps), axis=-1)


def error_maps(reference, test, *, exposure: float = 0.0, eps: float = RELATIVE_ERROR_EPS,
               ppd: float | None = None) -> dict[str, np.ndarray]:
    """All per-pixel error maps, each an (H, W) float64 array.

    Keys: ``"absolute"`` (:func:`absolute_error_map`), ``"relative"``
    (:func:`relative_error_map`, ``eps``), ``"delta_e"`` (:func:`delta_e_map`,
    display at ``exposure``), ``"flip"`` (:func:`flip_map`, LDR-FLIP at
    ``exposure``).

    Parameters
    ----------
    reference, test : array (H, W, 3)
        Linear RGB radiance.
    exposure : float
        Stops, for the display maps.
    eps : float > 0
        The relative map's epsilon, in radiance.
    ppd : None or float
        FLIP's pixels per degree.

    Returns
    -------
    dict of numpy.ndarray (H, W) float64
        In the order of :data:`ERROR_MAP_KINDS`.

    Examples
    --------
    >>> import numpy as np
    >>> maps = error_maps(np.ones((4, 4, 3)), np.full((4, 4, 3), 0.5))
    >>> list(maps), maps["absolute"][0, 0]
    (['absolute', 'relative', 'delta_e', 'flip'], 0.5)
    """
    r, t, _ = check_images(reference, test)
    return {
        "absolute": absolute_error_map(r, t),
        "relative": relative_error_map(r, t, eps=eps),
        "delta_e": _delta_e_map_checked(r, t, exposure),
        "flip": flip_map(r, t, exposure=exposure, ppd=ppd),
    }  # the keys of ERROR_MAP_KINDS, in order


# ----------------------------------------------------------------------------
# The registry


@dataclass(frozen=True)
class Metric:
    """One registered metric: what :func:`compute_all` computes and every table shows.

    Attributes
    ----------
    key : str, the result key (``compute_all(...)[key]``, CSV column, JSON key).
    function : callable ``f(reference, test, *, mask, **options)`` returning a
        :class:`MetricResult`, or a dict of them for a family computed in one
        go (:func:`delta_e` gives ``delta_e_mean``, ``_median`` and ``_p95``
        from one map; :func:`compute_all` calls it once).
    domain : ``"radiance"`` (linear radiance, never clipped) or ``"display"``
        (after exposure, clipping and sRGB encoding; Delta E then in CIELAB).
    unit : the value's unit in words or symbols (``"W m⁻² sr⁻¹"``, ``"dB"``,
        ``"1"`` for dimensionless).
    better : which value is best: ``"lower"``, ``"higher"``, ``"one"`` (a ratio,
        best at 1) or ``"zero"`` (a signed error, best at 0).
    label : the name shown beside the value (``"ΔE00 mean"``).
    short : a column title for compact tables (``"ΔE00"``).
    options : the keyword options of ``function`` that :func:`compute_all`
        passes on (``"exposure"``, ``"eps"``, ``"win_size"``, ``"ppd"``).
    table : shown in the metric tables of pages and summaries (mse is not:
        RMSE says the same in radiance units); every metric is in the CSV / JSON.
    description : one sentence on what the number is.
    """

    key: str
    function: Callable
    domain: str
    unit: str
    better: str
    label: str
    short: str
    options: tuple = ()
    table: bool = True
    description: str = ""

    def __post_init__(self):
        if self.domain not in DOMAINS:
            raise ValueError(f"metric {self.key!r}: domain must be one of {DOMAINS}, "
                             f"got {self.domain!r}")
        if self.better not in BETTER:
            raise ValueError(f"metric {self.key!r}: better must be one of {BETTER}, "
                             f"got {self.better!r}")


#: The two domains a metric can live in (module doc).
DOMAINS = ("radiance", "display")
#: What "better" can mean.
BETTER = ("lower", "higher", "one", "zero")

_RADIANCE_UNIT = "W m⁻² sr⁻¹"


def _registry() -> dict[str, Metric]:
    rows = (
        Metric("mse", mse, "radiance", f"({_RADIANCE_UNIT})²", "lower", "MSE", "MSE",
               table=False, description="mean squared error of the radiance"),
        Metric("rmse", rmse, "radiance", _RADIANCE_UNIT, "lower", "RMSE", "RMSE",
               description="root mean squared error of the radiance"),
        Metric("mae", mae, "radiance", _RADIANCE_UNIT, "lower", "MAE", "MAE",
               description="mean absolute error of the radiance"),
        Metric("relative_mse", relative_mse, "radiance", "1", "lower", "relative MSE",
               "rel. MSE", ("eps",),
               description="mean of (test − ref)² / (ref² + ε)"),
        Metric("bias", bias, "radiance", _RADIANCE_UNIT, "zero", "bias (mean of test − ref)",
               "bias", description="mean signed error; > 0: the test is brighter"),
        Metric("energy_ratio", energy_ratio, "radiance", "Y test / Y ref", "one",
               "energy ratio", "energy ratio",
               description="mean luminance of the test over the reference's"),
        Metric("psnr", psnr, "display", "dB", "higher", "PSNR", "PSNR (dB)", ("exposure",),
               description="peak signal-to-noise ratio of the displayed images"),
        Metric("ssim", ssim, "display", "1", "higher", "SSIM", "SSIM",
               ("exposure", "win_size"),
               description="structural similarity of the displayed images"),
        Metric("delta_e_mean", delta_e, "display", "ΔE00", "lower", "ΔE00 mean", "ΔE00 mean",
               ("exposure",), description="mean CIEDE2000 colour difference"),
        Metric("delta_e_median", delta_e, "display", "ΔE00", "lower", "ΔE00 median",
               "ΔE00 median", ("exposure",), description="median CIEDE2000 colour difference"),
        Metric("delta_e_p95", delta_e, "display", "ΔE00", "lower", "ΔE00 95th percentile",
               "ΔE00 p95", ("exposure",),
               description="95th percentile of the CIEDE2000 colour difference"),
        Metric("flip", flip, "display", "0–1", "lower", "FLIP (LDR)", "FLIP",
               ("exposure", "ppd"), description="mean LDR-FLIP error of the displayed images"),
        Metric("hdr_flip", hdr_flip, "radiance", "0–1", "lower", "HDR-FLIP", "HDR-FLIP",
               ("ppd",), description="mean HDR-FLIP error of the radiance"),
    )
    return {m.key: m for m in rows}


#: Every metric, by key, in the order of :func:`compute_all`'s result.
METRICS: Mapping[str, Metric] = MappingProxyType(_registry())


def metric(key: str) -> Metric:
    """The registered :class:`Metric` of ``key``; KeyError naming the known keys.

    Parameters
    ----------
    key : str
        A key of :data:`METRICS`.

    Returns
    -------
    Metric

    Examples
    --------
    >>> m = metric("psnr")
    >>> m.unit, m.better, m.domain
    ('dB', 'higher', 'display')
    """
    try:
        return METRICS[key]
    except KeyError:
        raise KeyError(f"unknown metric {key!r}; known: {', '.join(METRICS)}") from None


def metric_keys(*, table_only: bool = False, domain: str | None = None) -> tuple[str, ...]:
    """Registered keys in order; ``table_only``: those shown in metric tables;
    ``domain``: only ``"radiance"`` or ``"display"`` ones (e.g. for CLI choices).

    Parameters
    ----------
    table_only : bool
        Only the metrics shown in tables (not mse).
    domain : None or str
        ``"radiance"`` or ``"display"``.

    Returns
    -------
    tuple of str

    Examples
    --------
    >>> metric_keys(domain="display")[:2]
    ('psnr', 'ssim')
    >>> "mse" in metric_keys(table_only=True)
    False
    """
    return tuple(k for k, m in METRICS.items()
                 if (not table_only or m.table) and (domain is None or m.domain == domain))


def compute_all(reference, test, *, mask=None, exposure: float = 0.0,
                eps: float = RELATIVE_MSE_EPS, ssim_win_size: int | None = None,
                ppd: float | None = None,
                include_hdr_flip: bool = True, return_maps: bool = False):
    """Every registered metric (:data:`METRICS`), as ``{key: MetricResult}`` in registry order.

    mse, rmse, mae, relative_mse (``eps``), bias, energy_ratio (radiance);
    psnr, ssim (``ssim_win_size``), delta_e_mean, delta_e_median,
    delta_e_p95, flip (display at ``exposure`` stops); hdr_flip (radiance,
    left out when ``include_hdr_flip`` is False).

    A metric that is undefined for these images (:class:`UndefinedMetricError`)
    is kept as a result with ``value`` None and its ``reason``; bad input
    (shapes, NaN, negative radiance, empty mask) still raises ``ValueError``.

    ``eps`` is the relative MSE's (radiance squared, :data:`RELATIVE_MSE_EPS`).

    ``return_maps``: also return the per-pixel maps computed on the way, as
    ``(results, maps)`` with ``maps`` equal to :func:`error_maps` at the same
    ``exposure`` and ``ppd`` and its own default epsilon (radiance,
    :data:`RELATIVE_ERROR_EPS`) (keys ``"absolute"``, ``"relative"``,
    ``"delta_e"``, ``"flip"``; each (H, W) float64): the Delta E and FLIP maps
    are the very arrays the means came from, so a report need not compute
    them again.

    The images are checked once, and what several metrics derive from them
    (display values, CIELAB, FLIP's half of the reference) is computed once;
    the reference's is kept for the next call with the same reference (module
    docstring, "Work done once").

    Parameters
    ----------
    reference, test : array (H, W, 3)
        Linear RGB radiance.
    mask : None or bool array (H, W)
        The pixels that count.
    exposure : float
        Stops, for the display metrics.
    eps : float > 0
        The relative MSE's epsilon, in radiance^2.
    ssim_win_size : None or odd int
        SSIM's window.
    ppd : None or float
        FLIP's pixels per degree.
    include_hdr_flip : bool
        Compute HDR-FLIP.
    return_maps : bool
        Also return the maps.

    Returns
    -------
    dict of MetricResult, or (dict of MetricResult, dict of numpy.ndarray)

    Examples
    --------
    A grey test at half its grey reference's radiance:

    >>> import numpy as np
    >>> res = compute_all(np.ones((8, 8, 3)), np.full((8, 8, 3), 0.5))
    >>> list(res)[:6]
    ['mse', 'rmse', 'mae', 'relative_mse', 'bias', 'energy_ratio']
    >>> res["rmse"].value, res["bias"].value, res["energy_ratio"].value
    (0.5, -0.5, 0.5)
    >>> black = compute_all(np.zeros((8, 8, 3)), np.ones((8, 8, 3)))
    >>> black["energy_ratio"].value, black["energy_ratio"].defined
    (None, False)
    """
    from compare.analysis.flip import one_blas_thread

    r, t, m = check_images(reference, test, mask=mask)
    call = _Call(r, t, m)
    # a test image equal to one just measured against the same reference (a
    # comparison's variants often are: classic, fixed_function and blinn on a
    # scene without shadows or highlights) has the same numbers: its results
    # are copied, not computed again
    key = (call.digest, _digest(t), None if m is None else _digest(m), float(exposure),
           float(eps), ssim_win_size, ppd, bool(include_hdr_flip), bool(return_maps),
           tuple(id(spec.function) for spec in METRICS.values()))
    with _MEMO_LOCK:
        done = _RESULTS.get(key)
    if done is None:
        token = _CALL.set(call)
        try:
            with one_blas_thread():        # small products throughout: see compare.analysis.flip
                done = _compute_all(r, t, m, exposure=exposure, eps=eps,
                                    ssim_win_size=ssim_win_size, ppd=ppd,
                                    include_hdr_flip=include_hdr_flip, return_maps=return_maps)
        finally:
            _CALL.reset(token)
        with _MEMO_LOCK:
            _RESULTS[key] = done
            for old in list(_RESULTS)[:-RESULTS_SIZE]:
                _RESULTS.pop(old, None)
    return _copy_results(done)


#: :func:`compute_all`'s latest results, by the content of their images and
#: their settings: the latest :data:`RESULTS_SIZE`.
_RESULTS: dict = {}
RESULTS_SIZE = 4


def clear_caches() -> None:
    """Forget everything kept between :func:`compute_all` calls: results, the
    reference's display values, CIELAB and SSIM statistics, its FLIP halves
    (:func:`compare.analysis.flip.clear_caches`). Nothing needs it for
    correctness (all of it is kept by content); a benchmark calls it so that
    each comparison pays for its reference's share, as in a run."""
    from compare.analysis import flip as _flip

    with _MEMO_LOCK:
        _RESULTS.clear()
        _REFERENCE_MEMO.clear()
    _flip.clear_caches()


def _copy_results(done):
    """A copy of kept :func:`compute_all` results (their params and maps are the caller's)."""
    results, maps = done if isinstance(done, tuple) else (done, None)
    out = {k: MetricResult(v.name, v.value, copy.deepcopy(v.params), v.reason)
           for k, v in results.items()}
    return out if maps is None else (out, {k: v.copy() for k, v in maps.items()})


def _compute_all(r, t, m, *, exposure, eps, ssim_win_size, ppd, include_hdr_flip, return_maps):
    """:func:`compute_all` of checked images (its :class:`_Call` set)."""
    settings = {"exposure": exposure, "eps": eps, "win_size": ssim_win_size, "ppd": ppd}
    maps: dict[str, np.ndarray] = {}
    families: dict[int, Any] = {}
    out = {}
    for key, spec in METRICS.items():
        if key == "hdr_flip" and not include_hdr_flip:
            continue
        fid = id(spec.function)
        if fid not in families:
            families[fid] = _run_metric(spec, r, t, m, settings, maps)
        got = families[fid]
        if isinstance(got, UndefinedMetricError):
            params = _base_params(spec.domain, r.shape, m,
                                  **{o: settings[o] for o in spec.options
                                     if settings[o] is not None})
            reason = str(got)
            for prefix in (f"{key}: ", f"{spec.function.__name__}: "):
                reason = reason.removeprefix(prefix)
            out[key] = MetricResult(key, None, params, reason=reason)
        else:
            out[key] = got[key] if isinstance(got, dict) else got
    if not return_maps:
        return out
    maps["absolute"] = absolute_error_map(r, t)
    maps["relative"] = relative_error_map(r, t)
    if "delta_e" not in maps:
        maps["delta_e"] = _delta_e_map_checked(r, t, exposure)
    if "flip" not in maps:
        maps["flip"] = flip_map(r, t, exposure=exposure, ppd=ppd)
    return out, {k: maps[k] for k in ERROR_MAP_KINDS}


#: Keys of :func:`error_maps` (and of ``compute_all(..., return_maps=True)``'s maps).
ERROR_MAP_KINDS = ("absolute", "relative", "delta_e", "flip")


def _run_metric(spec: Metric, r, t, m, settings, maps):
    """Call a registered function once; the Delta E and FLIP maps are kept in ``maps``."""
    kwargs = {o: settings[o] for o in spec.options}
    try:
        if spec.function is delta_e:
            dmap = _delta_e_map_checked(r, t, settings["exposure"])
            maps["delta_e"] = dmap
            return _delta_e_summary(dmap, r.shape, m, settings["exposure"])
        if spec.function is flip:
            res, fmap = _flip_with_map(r, t, mask=m, **kwargs)
            maps["flip"] = fmap
            return res
        return spec.function(r, t, mask=m, **kwargs)
    except UndefinedMetricError as exc:
        return exc
