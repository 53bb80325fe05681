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
reference that is black everywhere makes the library print "Start exposure
must be smaller than stop exposure!" and *exit the Python process*;
:func:`hdr_flip` refuses such a reference with a ``ValueError`` first.
flip-evaluator parallelises with OpenMP; :func:`flip` sets
``OMP_WAIT_POLICY=PASSIVE`` (unless set) before it loads, because spinning
OpenMP threads made it several times slower on a busy 2-core machine.
"""

from __future__ import annotations

import contextvars
import math
import os
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Callable, Mapping

import colour
import flip_evaluator
import numpy as np
from skimage.metrics import structural_similarity

from compare.arrays import NonFiniteImage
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
    "compared_exposure_range",
    "absolute_error_map",
    "relative_error_map",
    "error_maps",
    "ERROR_MAP_KINDS",
    "compute_all",
    "results_to_json",
]

#: Luminance Y of linear Rec.709 RGB as Mitsuba computes it (``mi.luminance``:
#: the Y row of Mitsuba's sRGB -> XYZ matrix, D65 white). The project's one
#: luminance: energy ratio, attribution energies, noise, histograms. Written
#: once, in :mod:`compare.colorimetry` (the Y row of its MITSUBA_RGB_TO_XYZ).
from compare.colorimetry import LUMINANCE_WEIGHTS  # noqa: E402  (a re-export)

#: White for CIELAB: CIE 1931 2 degree observer, illuminant D65, as xy.
LAB_ILLUMINANT = tuple(
    float(v) for v in colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]
)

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
            raise ValueError(
                f"MetricResult {self.name!r}: an undefined value (None) needs a "
                f"reason and a defined one must have none, got value="
                f"{self.value!r}, reason={self.reason!r}"
            )

    @property
    def defined(self) -> bool:
        """True when the metric has a value (``value`` is a float)."""
        return self.value is not None

    def to_dict(self) -> dict:
        """``{"name", "value", "params", "reason"}``: non-finite floats as strings,
        an undefined value as None (JSON null) with its reason."""
        return {
            "name": self.name,
            "value": to_jsonable(self.value),
            "params": to_jsonable(self.params),
            "reason": self.reason,
        }


def results_to_json(results) -> dict:
    """``{name: result.to_dict()}`` for a dict (or an iterable) of :class:`MetricResult`."""
    items = results.values() if isinstance(results, Mapping) else results
    return {r.name: r.to_dict() for r in items}


# ----------------------------------------------------------------------------
# Validation


def _where(bad: np.ndarray) -> str:
    y, x = np.argwhere(bad)[0][:2]
    return f"first at (y, x) = ({int(y)}, {int(x)})"


def _check_one(img, name: str, channels: int | None, allow_negative: bool) -> np.ndarray:
    arr = np.asarray(img)
    if arr.dtype == object or not (
        np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer)
    ):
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
        raise NonFiniteImage(
            name,
            int(bad_px.sum()),
            f"({n_nan} NaN, {n_inf} +/-Inf channel values), {_where(bad_px)}",
        )
    if not allow_negative:
        neg_px = (arr < 0).any(axis=-1)
        if neg_px.any():
            raise ValueError(
                f"{name} has negative radiance in {int(neg_px.sum())} pixel(s) "
                f"(min {arr.min():.6g}), {_where(neg_px)}; radiance must be >= 0"
            )
    return arr


#: The (reference, test, mask) that :func:`compute_all` has checked, while it
#: runs the registry: each metric function is public and checks its inputs,
#: and on these very objects (identity, not equality) the check is not run
#: again (13 metrics re-checked two images each: about 6 ms a variant at
#: 96 x 96, as much as the batches' statistics cost a comparison).
_CHECKED: contextvars.ContextVar = contextvars.ContextVar("checked_images", default=None)


def check_images(
    reference,
    test,
    *,
    mask=None,
    channels: int | None = 3,
    names=("reference", "test"),
    allow_negative: bool = False,
):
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
    checked = _CHECKED.get()
    if (
        checked is not None
        and reference is checked[0]
        and test is checked[1]
        and mask is checked[2]
        and channels == 3
        and not allow_negative
    ):
        return checked  # these very arrays passed the checks in compute_all
    ref = _check_one(reference, names[0], channels, allow_negative)
    tst = _check_one(test, names[1], channels, allow_negative)
    if ref.shape != tst.shape:
        raise ValueError(f"{names[0]} and {names[1]} differ in shape: {ref.shape} vs {tst.shape}")
    m = check_mask(mask, ref.shape[:2])
    return ref, tst, m


def check_mask(mask, hw) -> np.ndarray | None:
    """Validate a boolean (H, W) mask against image size ``hw``; None passes through."""
    if mask is None:
        return None
    m = np.asarray(mask)
    if m.shape != tuple(hw):
        raise ValueError(
            f"mask must have shape (H, W) = {tuple(hw)} to match the images, got {m.shape}"
        )
    if m.dtype != np.bool_:
        raise ValueError(
            f"mask must be boolean, got dtype {m.dtype}; "
            "pass mask.astype(bool) if 0/1 values are meant"
        )
    if not m.any():
        raise ValueError("mask selects no pixels (all False): nothing to compare")
    return m


def _select(arr: np.ndarray, mask) -> np.ndarray:
    """Pixels of ``arr`` (H, W, ...) inside ``mask`` as (N, ...); all pixels if None."""
    if mask is None:
        return arr.reshape((-1,) + arr.shape[2:])
    return arr[mask]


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
    """
    return np.asarray(rgb, dtype=np.float64) @ np.asarray(LUMINANCE_WEIGHTS)


def mse(reference, test, *, mask=None) -> MetricResult:
    """Mean squared error of linear radiance.

    ``mean((test - reference)^2)`` over the masked pixels and the 3 channels;
    units: radiance squared.
    """
    r, t, m = check_images(reference, test, mask=mask)
    d = _select(t - r, m)
    return MetricResult("mse", float(np.mean(d * d)), _base_params("radiance", r.shape, m))


def rmse(reference, test, *, mask=None) -> MetricResult:
    """Root mean squared error, ``sqrt(mse)``; units: radiance."""
    res = mse(reference, test, mask=mask)
    return MetricResult("rmse", math.sqrt(res.value), dict(res.params))


def mae(reference, test, *, mask=None) -> MetricResult:
    """Mean absolute error, ``mean(|test - reference|)`` over pixels and channels; radiance."""
    r, t, m = check_images(reference, test, mask=mask)
    return MetricResult(
        "mae", float(np.mean(np.abs(_select(t - r, m)))), _base_params("radiance", r.shape, m)
    )


def relative_mse(reference, test, *, mask=None, eps: float = RELATIVE_MSE_EPS) -> MetricResult:
    """Relative MSE, ``mean((test - reference)^2 / (reference^2 + eps))``, dimensionless.

    Per channel, then averaged over pixels and channels. ``eps`` (radiance
    squared, default 1e-2) keeps dark pixels from dominating.
    """
    if not eps > 0:
        raise ValueError(f"eps must be > 0, got {eps!r}")
    r, t, m = check_images(reference, test, mask=mask)
    rs, d = _select(r, m), _select(t - r, m)
    return MetricResult(
        "relative_mse",
        float(np.mean(d * d / (rs * rs + eps))),
        _base_params("radiance", r.shape, m, eps=float(eps), eps_unit="radiance^2"),
    )


def bias(reference, test, *, mask=None) -> MetricResult:
    """Mean signed error, ``mean(test - reference)``; radiance; > 0: test brighter."""
    r, t, m = check_images(reference, test, mask=mask)
    return MetricResult(
        "bias", float(np.mean(_select(t - r, m))), _base_params("radiance", r.shape, m)
    )


def energy_ratio(reference, test, *, mask=None) -> MetricResult:
    """Ratio of mean luminances, ``mean(Y(test)) / mean(Y(reference))``, dimensionless.

    Y with Mitsuba's weights (:func:`luminance`); 1 means equal energy.
    Raises :class:`UndefinedMetricError` when the reference's mean luminance
    is 0 (no light reaches the camera in the compared pixels).
    """
    r, t, m = check_images(reference, test, mask=mask)
    yr = float(np.mean(_select(luminance(r), m)))
    yt = float(np.mean(_select(luminance(t), m)))
    if yr <= 0.0:
        raise UndefinedMetricError(
            "energy_ratio: the reference's mean luminance is 0 over the compared pixels "
            "(no light reaches the camera), so the ratio is undefined"
        )
    return MetricResult(
        "energy_ratio",
        yt / yr,
        _base_params(
            "radiance",
            r.shape,
            m,
            luminance_weights=list(LUMINANCE_WEIGHTS),
            mean_luminance_reference=yr,
            mean_luminance_test=yt,
        ),
    )


# ----------------------------------------------------------------------------
# Display-referred metrics


def _display_pair(reference, test, mask, exposure):
    r, t, m = check_images(reference, test, mask=mask)
    return to_display(r, exposure=exposure), to_display(t, exposure=exposure), m


def psnr(reference, test, *, mask=None, exposure: float = 0.0) -> MetricResult:
    """Peak signal-to-noise ratio of the display images, in dB.

    ``10 log10(1 / mse(to_display(ref), to_display(test)))`` with data range
    1 (display values in [0, 1]); ``inf`` for identical display images.
    ``exposure`` in stops as in :func:`compare.io.display.to_display`.
    """
    dr, dt, m = _display_pair(reference, test, mask, exposure)
    d = _select(dt - dr, m)
    err = float(np.mean(d * d))
    value = math.inf if err == 0.0 else 10.0 * math.log10(1.0 / err)
    return MetricResult(
        "psnr",
        value,
        _base_params(
            "display",
            dr.shape,
            m,
            exposure=float(exposure),
            data_range=1.0,
            display_mse=err,
            unit="dB",
        ),
    )


def ssim(
    reference,
    test,
    *,
    mask=None,
    exposure: float = 0.0,
    win_size: int | None = None,
    gaussian_weights: bool = False,
) -> MetricResult:
    """Structural similarity of the display images (scikit-image), in [-1, 1].

    ``skimage.metrics.structural_similarity(ref, test, channel_axis=-1,
    data_range=1.0, win_size=win_size, gaussian_weights=gaussian_weights)``
    on the display images; ``win_size=None`` means scikit-image's default
    (7, or 11 with ``gaussian_weights``, sigma 1.5), K1 = 0.01, K2 = 0.03 and
    sample covariances (scikit-image's defaults throughout). Without a mask the value is scikit-image's own
    mean (which leaves out a border of ``(win_size - 1) // 2`` pixels); with a
    mask the full SSIM map (mean over channels) is averaged over the masked
    pixels inside that same border, so an all-True mask gives the unmasked
    value. Images need at least ``win_size`` pixels in each direction.
    """

    dr, dt, m = _display_pair(reference, test, mask, exposure)
    if win_size is None:
        win_size = 11 if gaussian_weights else 7
    if int(win_size) != win_size or win_size < 3 or win_size % 2 == 0:
        raise ValueError(f"ssim: win_size must be an odd integer >= 3, got {win_size!r}")
    win_size = int(win_size)
    if min(dr.shape[:2]) < win_size:
        raise UndefinedMetricError(
            f"ssim needs images of at least {win_size} x {win_size} pixels "
            f"(win_size), got {dr.shape[0]} x {dr.shape[1]}"
        )
    mean, smap = structural_similarity(
        dr,
        dt,
        channel_axis=-1,
        data_range=1.0,
        win_size=win_size,
        gaussian_weights=gaussian_weights,
        full=True,
    )
    pad = (win_size - 1) // 2
    if m is None:
        value = float(mean)
    else:
        inner = np.zeros_like(m)
        inner[pad : m.shape[0] - pad, pad : m.shape[1] - pad] = True
        sel = m & inner
        if not sel.any():
            raise UndefinedMetricError(
                f"ssim: the mask selects no pixel farther than {pad} pixels "
                "from the image border, where SSIM is not defined"
            )
        value = float(np.mean(smap[sel], dtype=np.float64))
    return MetricResult(
        "ssim",
        value,
        _base_params(
            "display",
            dr.shape,
            m,
            exposure=float(exposure),
            data_range=1.0,
            win_size=int(win_size),
            gaussian_weights=bool(gaussian_weights),
            border_excluded=pad,
            K1=0.01,
            K2=0.03,
            use_sample_covariance=True,
            implementation="skimage.metrics.structural_similarity",
        ),
    )


def display_to_lab(display) -> np.ndarray:
    """CIE L*a*b* of display-referred sRGB values, array (..., 3) -> (..., 3) float64.

    ``colour.sRGB_to_XYZ`` (sRGB decoding, sRGB primaries, D65; XYZ with
    Y = 1 for display white) then ``colour.XYZ_to_Lab`` with the white
    :data:`LAB_ILLUMINANT` (D65, CIE 1931 2 degree). L* in [0, 100]. (Display
    white maps to L* = 100 with |a*|, |b*| < 0.01: the sRGB matrix's rounding.)
    """
    xyz = colour.sRGB_to_XYZ(
        np.asarray(display, dtype=np.float64), illuminant=np.asarray(LAB_ILLUMINANT)
    )
    return np.asarray(
        colour.XYZ_to_Lab(xyz, illuminant=np.asarray(LAB_ILLUMINANT)), dtype=np.float64
    )


def delta_e_lab(lab_reference, lab_test) -> np.ndarray:
    """CIEDE2000 colour difference of L*a*b* values, arrays (..., 3) -> (...) float64.

    ``colour.delta_E(a, b, method="CIE 2000")`` with kL = kC = kH = 1. This is
    the function every Delta E of the project goes through (and the one the
    Sharma, Wu and Dalal 2005 test data check). Inputs broadcast.

    References
    ----------
    G. Sharma, W. Wu, E. N. Dalal, "The CIEDE2000 color-difference formula:
    implementation notes, supplementary test data, and mathematical
    observations", Color Res. Appl. 30(1), 21-30, 2005.
    """
    a = np.asarray(lab_reference, dtype=np.float64)
    b = np.asarray(lab_test, dtype=np.float64)
    if a.shape[-1:] != (3,) or b.shape[-1:] != (3,):
        raise ValueError(
            f"delta_e_lab needs L*a*b* arrays of shape (..., 3), got {a.shape} and {b.shape}"
        )
    a, b = np.broadcast_arrays(a, b)
    return np.asarray(colour.delta_E(a, b, method="CIE 2000"), dtype=np.float64)


def _delta_e_map_checked(r, t, exposure) -> np.ndarray:
    return delta_e_lab(
        display_to_lab(to_display(r, exposure=exposure)),
        display_to_lab(to_display(t, exposure=exposure)),
    )


def delta_e_map(reference, test, *, exposure: float = 0.0) -> np.ndarray:
    """Per-pixel CIEDE2000 of the display images, array (H, W) float64.

    radiance -> :func:`~compare.io.display.to_display` -> :func:`display_to_lab`
    -> :func:`delta_e_lab`.
    """
    r, t, _ = check_images(reference, test)
    return _delta_e_map_checked(r, t, exposure)


def delta_e(reference, test, *, mask=None, exposure: float = 0.0) -> dict[str, MetricResult]:
    """Mean, median and 95th percentile of the CIEDE2000 map over the mask.

    Returns ``{"delta_e_mean", "delta_e_median", "delta_e_p95"}`` results;
    the percentile uses numpy's default linear interpolation. Units: Delta
    E 2000 (about 1 = just noticeable).
    """
    r, t, m = check_images(reference, test, mask=mask)
    return _delta_e_summary(_delta_e_map_checked(r, t, exposure), r.shape, m, exposure)


def _delta_e_summary(dmap, shape, m, exposure) -> dict[str, MetricResult]:
    """The three :func:`delta_e` results from its (H, W) map."""
    vals = _select(dmap, m)
    p = _base_params(
        "display",
        shape,
        m,
        exposure=float(exposure),
        difference_space="CIELAB",
        method="CIE 2000",
        illuminant="D65 (CIE 1931 2 degree)",
        illuminant_xy=list(LAB_ILLUMINANT),
        colourspace="sRGB",
    )
    return {
        "delta_e_mean": MetricResult("delta_e_mean", float(np.mean(vals)), dict(p)),
        "delta_e_median": MetricResult("delta_e_median", float(np.median(vals)), dict(p)),
        "delta_e_p95": MetricResult(
            "delta_e_p95",
            float(np.percentile(vals, 95.0)),
            dict(p, percentile=95.0, interpolation="linear"),
        ),
    }


# ----------------------------------------------------------------------------
# FLIP


def _flip_params(ppd, extra=None) -> dict:
    p = {} if ppd is None else {"ppd": float(ppd)}
    if extra:
        p.update(extra)
    return p


def _flip_run(ref, test, mode: str, parameters: dict):
    """flip_evaluator.evaluate on float32 copies; returns (map (H, W) float64, params)."""
    # FLIP runs on OpenMP (its own libgomp). GOMP's default is to spin-wait
    # between parallel regions; where the cores are shared (2 cores and other
    # work) that made each call 4x slower and 5x the CPU (measured: 176 ms
    # against 42 ms for 128 x 96). PASSIVE waits sleep instead. The variable is
    # read once, when libgomp loads (the import below); a user's own setting wins.
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

    r32 = np.ascontiguousarray(ref, dtype=np.float32)
    t32 = np.ascontiguousarray(test, dtype=np.float32)
    kwargs = {"applyMagma": False}
    if parameters:
        kwargs["parameters"] = dict(parameters)
    fmap, _mean, used = flip_evaluator.evaluate(r32, t32, mode, **kwargs)
    fmap = np.asarray(fmap, dtype=np.float64).reshape(ref.shape[:2])
    return fmap, {str(k): (v if isinstance(v, str) else float(v)) for k, v in used.items()}


def flip_map(reference, test, *, exposure: float = 0.0, ppd: float | None = None) -> np.ndarray:
    """LDR-FLIP error map of the display images, array (H, W) float64 in [0, 1]."""
    r, t, _ = check_images(reference, test)
    fmap, _ = _flip_run(
        to_display(r, exposure=exposure), to_display(t, exposure=exposure), "LDR", _flip_params(ppd)
    )
    return fmap


def flip(
    reference, test, *, mask=None, exposure: float = 0.0, ppd: float | None = None
) -> MetricResult:
    """Mean LDR-FLIP error of the display images, in [0, 1] (0: identical).

    ``flip_evaluator.evaluate(to_display(ref), to_display(test), "LDR")`` on
    float32 copies; the map is averaged over the mask in float64 (without a
    mask it equals FLIP's own mean to float32 precision). ``ppd``: pixels per
    degree, FLIP's default (67.02) when None. FLIP's parameters are recorded
    under ``params["flip"]``.
    """
    r, t, m = check_images(reference, test, mask=mask)
    return _flip_with_map(r, t, mask=m, exposure=exposure, ppd=ppd)[0]


def _flip_with_map(r, t, *, mask, exposure, ppd):
    """(:func:`flip` result, its (H, W) map) of checked images."""
    fmap, used = _flip_run(
        to_display(r, exposure=exposure), to_display(t, exposure=exposure), "LDR", _flip_params(ppd)
    )
    return MetricResult(
        "flip",
        float(np.mean(_select(fmap, mask))),
        _base_params("display", r.shape, mask, exposure=float(exposure), mode="LDR", flip=used),
    ), fmap


def hdr_flip(
    reference,
    test,
    *,
    mask=None,
    ppd: float | None = None,
    start_exposure: float | None = None,
    stop_exposure: float | None = None,
    num_exposures: int | None = None,
    tonemapper: str | None = None,
    return_map: bool = False,
):
    """Mean HDR-FLIP error of the linear images, in [0, 1] (0: identical).

    ``flip_evaluator.evaluate(ref, test, "HDR")`` on float32 copies of the
    linear radiance. FLIP chooses the exposure range (in stops) from the
    reference unless ``start_exposure`` / ``stop_exposure`` are given: from
    the median and the maximum of its luminance. With a ``mask`` that leaves
    pixels out, the range is FLIP's own rule applied to the compared pixels
    only (:func:`compared_exposure_range`): the mean is taken over them, so a
    visible light source the comparison leaves out must not stretch the range
    (an emitter 1000 times the median adds 10 exposures, each a whole
    LDR-FLIP; its pixels are clipped alike in both images at every exposure
    of the compared range). Without a mask, or one that keeps every pixel,
    the range is FLIP's default. The range actually used is recorded in
    ``params["flip"]`` (``startExposure``, ``stopExposure``,
    ``numExposures``, ``tonemapper``, ``ppd``) and where it came from in
    ``params["exposure_range"]``. With ``return_map`` the (H, W) float64 map
    is returned too, as ``(result, map)``.

    Raises :class:`UndefinedMetricError` for a reference that is black
    everywhere (or on every compared pixel) without an explicit exposure
    range (flip-evaluator would exit the process).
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
        raise ValueError(
            f"hdr_flip: start_exposure ({start_exposure}) must be <= "
            f"stop_exposure ({stop_exposure})"
        )
    if num_exposures is not None:
        extra["numExposures"] = int(num_exposures)
    if tonemapper is not None:
        extra["tonemapper"] = str(tonemapper)
    if start_exposure is None and not (luminance(r) > 0).any():
        raise UndefinedMetricError(
            "hdr_flip: the reference is black everywhere, so FLIP has no exposure range to "
            "choose (give start_exposure and stop_exposure to compute it anyway)"
        )
    source = "given" if start_exposure is not None else "FLIP's default (the whole reference)"
    if start_exposure is None and m is not None and not m.all():
        extra.update(compared_exposure_range(r, m, tonemapper=tonemapper))
        if num_exposures is not None:
            extra["numExposures"] = int(num_exposures)
        source = "FLIP's rule on the compared pixels"
    fmap, used = _flip_run(r, t, "HDR", _flip_params(ppd, extra))
    res = MetricResult(
        "hdr_flip",
        float(np.mean(_select(fmap, m))),
        _base_params("radiance", r.shape, m, mode="HDR", flip=used, exposure_range=source),
    )
    return (res, fmap) if return_map else res


#: The luminance FLIP's exposure rule reads (BT.709 Y rounded to 4 digits, in
#: flip-evaluator's ``linearRGBToLuminance``), not the project's
#: :data:`LUMINANCE_WEIGHTS`: the range must be the library's own.
_FLIP_LUMINANCE = np.array([0.2126, 0.7152, 0.0722], np.float32)


def compared_exposure_range(reference, mask, *, tonemapper: str | None = None) -> dict:
    """HDR-FLIP's exposure range for the pixels of ``mask`` (H, W) of the
    linear ``reference`` (H, W, 3): ``{"startExposure", "stopExposure",
    "numExposures"}`` in stops, as flip-evaluator chooses them for a whole
    image, from the compared pixels only.

    FLIP's rule (Andersson et al. 2021, "Visualizing Errors in Rendered High
    Dynamic Range Images", section 4.2) reads two numbers of the reference,
    the median and the maximum of its luminance Y = 0.2126 R + 0.7152 G +
    0.0722 B (float32; the median being the upper middle value, element n // 2 of the
    sorted n). Rather than restate the rule's tone-mapper constants, the
    library is asked for the range of a 1 x 3 grey probe whose luminances are
    (median, median, maximum): the same two numbers, so the same range
    (tests check it against the library's own choice on whole images).

    Raises :class:`UndefinedMetricError` when every compared pixel is black.
    """
    compared = np.asarray(reference, np.float32)[np.asarray(mask, bool)]
    y = compared @ _FLIP_LUMINANCE  # float32, as FLIP computes it
    if not (y > 0).any():
        raise UndefinedMetricError(
            "hdr_flip: the reference is black on every compared pixel, so FLIP has no "
            "exposure range to choose (give start_exposure and stop_exposure to compute it anyway)"
        )
    median = float(np.partition(y, y.size // 2)[y.size // 2])
    probe = np.array([[[median] * 3, [median] * 3, [float(y.max())] * 3]], np.float32)
    _, used = _flip_run(probe, probe, "HDR", {"tonemapper": tonemapper} if tonemapper else {})
    return {
        "startExposure": used["startExposure"],
        "stopExposure": used["stopExposure"],
        "numExposures": int(used["numExposures"]),
    }


# ----------------------------------------------------------------------------
# Error maps


def absolute_error_map(reference, test) -> np.ndarray:
    """``mean_c |test - reference|``, array (H, W) float64, radiance units."""
    r, t, _ = check_images(reference, test)
    return np.mean(np.abs(t - r), axis=-1)


def relative_error_map(reference, test, *, eps: float = RELATIVE_ERROR_EPS) -> np.ndarray:
    """``mean_c |test - reference| / (reference + eps)``, array (H, W), dimensionless.

    ``eps`` in radiance units (default 1e-2).
    """
    if not eps > 0:
        raise ValueError(f"eps must be > 0, got {eps!r}")
    r, t, _ = check_images(reference, test)
    return np.mean(np.abs(t - r) / (r + eps), axis=-1)


def error_maps(
    reference,
    test,
    *,
    exposure: float = 0.0,
    eps: float = RELATIVE_ERROR_EPS,
    ppd: float | None = None,
) -> dict[str, np.ndarray]:
    """All per-pixel error maps, each an (H, W) float64 array.

    Keys: ``"absolute"`` (:func:`absolute_error_map`), ``"relative"``
    (:func:`relative_error_map`, ``eps``), ``"delta_e"`` (:func:`delta_e_map`,
    display at ``exposure``), ``"flip"`` (:func:`flip_map`, LDR-FLIP at
    ``exposure``).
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
            raise ValueError(
                f"metric {self.key!r}: domain must be one of {DOMAINS}, got {self.domain!r}"
            )
        if self.better not in BETTER:
            raise ValueError(
                f"metric {self.key!r}: better must be one of {BETTER}, got {self.better!r}"
            )


#: The two domains a metric can live in (module doc).
DOMAINS = ("radiance", "display")
#: What "better" can mean.
BETTER = ("lower", "higher", "one", "zero")

_RADIANCE_UNIT = "W m⁻² sr⁻¹"


def _registry() -> dict[str, Metric]:
    rows = (
        Metric(
            "mse",
            mse,
            "radiance",
            f"({_RADIANCE_UNIT})²",
            "lower",
            "MSE",
            "MSE",
            table=False,
            description="mean squared error of the radiance",
        ),
        Metric(
            "rmse",
            rmse,
            "radiance",
            _RADIANCE_UNIT,
            "lower",
            "RMSE",
            "RMSE",
            description="root mean squared error of the radiance",
        ),
        Metric(
            "mae",
            mae,
            "radiance",
            _RADIANCE_UNIT,
            "lower",
            "MAE",
            "MAE",
            description="mean absolute error of the radiance",
        ),
        Metric(
            "relative_mse",
            relative_mse,
            "radiance",
            "1",
            "lower",
            "relative MSE",
            "rel. MSE",
            ("eps",),
            description="mean of (test − ref)² / (ref² + ε)",
        ),
        Metric(
            "bias",
            bias,
            "radiance",
            _RADIANCE_UNIT,
            "zero",
            "bias (mean of test − ref)",
            "bias",
            description="mean signed error; > 0: the test is brighter",
        ),
        Metric(
            "energy_ratio",
            energy_ratio,
            "radiance",
            "Y test / Y ref",
            "one",
            "energy ratio",
            "energy ratio",
            description="mean luminance of the test over the reference's",
        ),
        Metric(
            "psnr",
            psnr,
            "display",
            "dB",
            "higher",
            "PSNR",
            "PSNR (dB)",
            ("exposure",),
            description="peak signal-to-noise ratio of the displayed images",
        ),
        Metric(
            "ssim",
            ssim,
            "display",
            "1",
            "higher",
            "SSIM",
            "SSIM",
            ("exposure", "win_size"),
            description="structural similarity of the displayed images",
        ),
        Metric(
            "delta_e_mean",
            delta_e,
            "display",
            "ΔE00",
            "lower",
            "ΔE00 mean",
            "ΔE00 mean",
            ("exposure",),
            description="mean CIEDE2000 colour difference",
        ),
        Metric(
            "delta_e_median",
            delta_e,
            "display",
            "ΔE00",
            "lower",
            "ΔE00 median",
            "ΔE00 median",
            ("exposure",),
            description="median CIEDE2000 colour difference",
        ),
        Metric(
            "delta_e_p95",
            delta_e,
            "display",
            "ΔE00",
            "lower",
            "ΔE00 95th percentile",
            "ΔE00 p95",
            ("exposure",),
            description="95th percentile of the CIEDE2000 colour difference",
        ),
        Metric(
            "flip",
            flip,
            "display",
            "0–1",
            "lower",
            "FLIP (LDR)",
            "FLIP",
            ("exposure", "ppd"),
            description="mean LDR-FLIP error of the displayed images",
        ),
        Metric(
            "hdr_flip",
            hdr_flip,
            "radiance",
            "0–1",
            "lower",
            "HDR-FLIP",
            "HDR-FLIP",
            ("ppd",),
            description="mean HDR-FLIP error of the radiance",
        ),
    )
    return {m.key: m for m in rows}


#: Every metric, by key, in the order of :func:`compute_all`'s result.
METRICS: Mapping[str, Metric] = MappingProxyType(_registry())


def metric(key: str) -> Metric:
    """The registered :class:`Metric` of ``key``; KeyError naming the known keys."""
    try:
        return METRICS[key]
    except KeyError:
        raise KeyError(f"unknown metric {key!r}; known: {', '.join(METRICS)}") from None


def metric_keys(*, table_only: bool = False, domain: str | None = None) -> tuple[str, ...]:
    """Registered keys in order; ``table_only``: those shown in metric tables;
    ``domain``: only ``"radiance"`` or ``"display"`` ones (e.g. for CLI choices)."""
    return tuple(
        k
        for k, m in METRICS.items()
        if (not table_only or m.table) and (domain is None or m.domain == domain)
    )


def compute_all(
    reference,
    test,
    *,
    mask=None,
    exposure: float = 0.0,
    eps: float = RELATIVE_MSE_EPS,
    ssim_win_size: int | None = None,
    ppd: float | None = None,
    include_hdr_flip: bool = True,
    return_maps: bool = False,
):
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
    """
    r, t, m = check_images(reference, test, mask=mask)
    token = _CHECKED.set((r, t, m))
    try:
        return _compute_checked(
            r, t, m, exposure, eps, ssim_win_size, ppd, include_hdr_flip, return_maps
        )
    finally:
        _CHECKED.reset(token)


def _compute_checked(r, t, m, exposure, eps, ssim_win_size, ppd, include_hdr_flip, return_maps):
    """:func:`compute_all` on checked images."""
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
            params = _base_params(
                spec.domain,
                r.shape,
                m,
                **{o: settings[o] for o in spec.options if settings[o] is not None},
            )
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
