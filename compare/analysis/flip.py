"""LDR-FLIP and HDR-FLIP as flip-evaluator 1.7 computes them, in numpy, fast.

:func:`compare.analysis.metrics.flip` and :func:`~compare.analysis.metrics.hdr_flip`
compute FLIP (Andersson et al. 2020) and HDR-FLIP (Andersson et al. 2021)
here instead of calling ``flip_evaluator.evaluate``: the numbers are the
library's to float32 rounding (its C++ code, ``FLIP.h`` of NVlabs/flip,
followed step by step: the same constants, filters, colour transforms and
order of operations, in float32), but a comparison gets them several times
faster:

- HDR-FLIP runs LDR-FLIP once per exposure, ``ceil(stop - start)`` of them
  (5 to 23 on the suite, where dark pixels push the stop exposure up to
  +24): here all exposures go through each step at once, as one array;
- the two separable filterings of each channel are matrix products (a
  band matrix per filter and image size, clamp-to-edge borders folded in),
  which BLAS runs many times faster than the library's loops;
- everything FLIP computes from the reference alone (its exposure range,
  tonemapped and filtered colours in Hunt-adjusted L*a*b*, edge and point
  features) is kept (:class:`FlipHalf`) and reused for every test image
  compared with the same reference: a comparison measures five to seven
  variants against one reference;
- a test image's half is computed only where FLIP can differ from 0 and
  from its value at the exposure before (:func:`flip_against`);
- numpy's OpenBLAS runs on one thread (:func:`one_blas_thread`) and the
  per-test arrays are reused (:class:`_Buffers`): on these shared 2-core
  machines OpenBLAS's threads and fresh memory's page faults each cost more
  than the work (measured). A second thread of numpy work did not help:
  the machine's two cores share their caches.

What differs from flip-evaluator is the order in which float32 sums are
taken (the filters' sums inside BLAS, 3 x 3 colour matrices folded into one)
and numpy's float32 ``power`` for C's ``powf``. FLIP's (.)^0.7 of the colour
difference magnifies such rounding where two images almost agree, so maps
agree to within 2e-4 (1.2e-4 measured on the suite's preview images, at
pixels whose FLIP is itself a few 1e-4 or 0 on one side), means to 6e-6
relative (7.5e-7 absolute where FLIP is a rounding's 1e-5 throughout, as on
lambert_plane), and the exposure ranges exactly (``tests/analysis/test_flip.py``).
Where flip-evaluator reads a setting oddly, this module does the same: only
the lower-case names ``"reinhard"`` and ``"hable"`` select those tone
mappers, and the median luminance is at least float32's epsilon. The library
stays the reference for the tests and the fallback for settings this module
does not take (fewer than two exposures).

Conventions: images (H, W, 3) float; LDR inputs are sRGB-encoded display
values in [0, 1] (as flip-evaluator takes them), HDR inputs linear Rec.709
radiance >= 0; maps (H, W) float32 in [0, 1]; ``ppd`` pixels per degree
(FLIP's default :data:`DEFAULT_PPD`, 0.7 m from a 0.7 m wide 3840-pixel
display).

References
----------
P. Andersson, J. Nilsson, T. Akenine-Moller, M. Oskarsson, K. Astrom,
M. D. Fairchild, "FLIP: A Difference Evaluator for Alternating Images",
Proc. ACM Comput. Graph. Interact. Tech. 3(2), 2020.
P. Andersson, J. Nilsson, P. Shirley, T. Akenine-Moller, "Visualizing Errors
in Rendered High Dynamic Range Images", Eurographics 2021 short papers.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import math
import threading
from dataclasses import dataclass

import numpy as np

__all__ = ["DEFAULT_PPD", "TONEMAPPERS", "FlipHalf", "EmptyExposureRange", "exposure_range",
           "exposures", "ldr_half", "hdr_half", "flip_of_halves", "flip_against", "ldr_flip_map",
           "hdr_flip_map",
           "cached_half", "clear_caches", "one_blas_thread"]

_F = np.float32
_PI = _F(3.14159265358979)
_PI_SQ = _F(_PI * _PI)

#: FLIP's default pixels per degree: 0.7 m from a 0.7 m wide display of 3840
#: pixels (``FLIP::calculatePPD(0.7, 3840, 0.7)`` in float32), 67.0206...
DEFAULT_PPD = float(_F(0.7) * (_F(3840.0) / _F(0.7)) * (_PI / _F(180.0)))

# FLIP's constants (FLIP.h ``FLIPConstants``): colour exponent qc, cut-off pc,
# cut-off target pt, feature width w (degrees), feature exponent qf.
_GQC, _GPC, _GPT, _GW, _GQF = _F(0.7), _F(0.4), _F(0.95), _F(0.082), _F(0.5)

#: FLIP's tone mappers: coefficients (a, b, c, d, e, f) of
#: ``(a x^2 + b x + c) / (d x^2 + e x + f)`` (``ToneMappingCoefficients``).
TONEMAPPERS = {
    "reinhard": tuple(_F(v) for v in (0.0, 1.0, 0.0, 0.0, 1.0, 1.0)),
    "aces": (_F(_F(0.6) * _F(0.6)) * _F(2.51), _F(0.6) * _F(0.03), _F(0.0),
             _F(_F(0.6) * _F(0.6)) * _F(2.43), _F(0.6) * _F(0.59), _F(0.14)),
    "hable": tuple(_F(v) for v in (0.231683, 0.013791, 0.0, 0.18, 0.3, 0.018)),
}

# Linear RGB -> XYZ (FLIP.h ``LinearRGBToXYZ``, float32 quotients), XYZ -> linear RGB.
_RGB2XYZ = np.array([[_F(10135552.0) / _F(24577794.0), _F(8788810.0) / _F(24577794.0),
                      _F(4435075.0) / _F(24577794.0)],
                     [_F(2613072.0) / _F(12288897.0), _F(8788810.0) / _F(12288897.0),
                      _F(887015.0) / _F(12288897.0)],
                     [_F(1425312.0) / _F(73733382.0), _F(8788810.0) / _F(73733382.0),
                      _F(70074185.0) / _F(73733382.0)]], dtype=np.float64)
_XYZ2RGB = np.array([[3.241003275, -1.537398934, -0.498615861],
                     [-0.969224334, 1.875930071, 0.041554224],
                     [0.055639423, -0.204011202, 1.057148933]], dtype=_F).astype(np.float64)
_ILLUM = np.array([0.950428545, 1.0, 1.088900371], dtype=_F).astype(np.float64)
_INV_ILLUM = np.array([1.052156925, 1.0, 0.918357670], dtype=_F).astype(np.float64)

# Linear RGB -> (Y, Cx, Cz): XYZToYCxCz(LinearRGBToXYZ(rgb)), one matrix (and -16 on Y).
_LAB_ROWS = np.array([[0.0, 116.0, 0.0], [500.0, -500.0, 0.0], [0.0, 200.0, -200.0]])
_TO_YCXCZ = (_LAB_ROWS @ np.diag(_INV_ILLUM) @ _RGB2XYZ).astype(_F)
# Filtered (Y, Cx, Cz) -> linear RGB: XYZToLinearRGB(YCxCzToXYZ(.)), a matrix and an offset.
_YCXCZ2XYZ = np.diag(_ILLUM) @ np.array([[1 / 116, 1 / 500, 0.0], [1 / 116, 0.0, 0.0],
                                        [1 / 116, 0.0, -1 / 200]])
_FROM_YCXCZ = (_XYZ2RGB @ _YCXCZ2XYZ).astype(_F)
_FROM_YCXCZ_OFFSET = (_XYZ2RGB @ (_ILLUM * (16 / 116))).astype(_F)
# Clamped linear RGB -> XYZ / white (the argument of CIELAB's f).
_TO_LAB_T = (np.diag(_INV_ILLUM) @ _RGB2XYZ).astype(_F)
_LAB_F = (_LAB_ROWS).astype(_F)                         # f(X, Y, Z) -> (L + 16, a, b)
_DELTA = _F(6.0) / _F(29.0)
_DELTA_CUBE = _DELTA * (_DELTA * _DELTA)
_LAB_FACTOR = _F(1.0) / (_F(3.0) * (_DELTA * _DELTA))
_LAB_TERM = _F(4.0) / _F(29.0)
_THIRD = _F(1.0) / _F(3.0)

# FLIP's luminance of linear RGB (tone mapping, exposure range): Rec.709's rounded weights.
_FLIP_LUMINANCE = (_F(0.2126), _F(0.7152), _F(0.0722))

#: Largest number of array elements (pixels x exposures) per block of work:
#: HDR-FLIP goes through its exposures in blocks this big, so that memory stays
#: bounded (about 30 float32 arrays of this size are alive at a time).
BLOCK_ELEMENTS = 1 << 20


# ----------------------------------------------------------------------------
# Filters


def _gaussian(x2, a, b):
    """FLIP.h ``Gaussian(x2, a, b)`` in float32: a sqrt(pi / b) exp(-pi^2 x2 / b)."""
    a, b = _F(a), _F(b)
    return (a * np.sqrt(_PI / b)) * np.exp((-_PI_SQ * x2) / b)


def _gaussian_sqrt(x2, a, b):
    """FLIP.h ``GaussianSqrt``: sqrt(a sqrt(pi / b)) exp(-pi^2 x2 / b)."""
    a, b = _F(a), _F(b)
    return np.sqrt(a * np.sqrt(_PI / b)) * np.exp((-_PI_SQ * x2) / b)


@functools.lru_cache(maxsize=8)
def _kernels(ppd: float):
    """The 1-D filters of FLIP at ``ppd``, float32: the colour filters (Y, Cx, and
    Cz's two Gaussians, FLIP.h ``setSpatialFilters``) and the feature filters
    (Gaussian, its first and second derivative, ``setFeatureFilter``)."""
    ppd = _F(ppd)
    max_b = _F(0.04)                                   # the largest of b1, b2
    radius = int(math.ceil(_F(3.0) * np.sqrt(max_b / (_F(2.0) * _PI_SQ)) * ppd))
    dx = _F(1.0) / ppd
    ix = (np.arange(2 * radius + 1, dtype=_F) - _F(radius)) * dx
    ix2 = ix * ix
    g_y, g_cx = _gaussian(ix2, 1.0, 0.0047), _gaussian(ix2, 1.0, 0.0053)
    g_cz1, g_cz2 = _gaussian_sqrt(ix2, 34.1, 0.04), _gaussian_sqrt(ix2, 13.5, 0.025)
    g_y = g_y * (_F(1.0) / _sum32(g_y))
    g_cx = g_cx * (_F(1.0) / _sum32(g_cx))
    norm_cz = _F(1.0) / np.sqrt(_sum32(g_cz1) * _sum32(g_cz1) + _sum32(g_cz2) * _sum32(g_cz2))
    g_cz1, g_cz2 = g_cz1 * norm_cz, g_cz2 * norm_cz

    sd = _F(0.5) * _GW * ppd
    fr = int(math.ceil(_F(3.0) * sd))
    xx = np.arange(-fr, fr + 1).astype(_F)
    g = np.exp(-(xx * xx) / (_F(2.0) * sd * sd))
    dg = -xx * g
    ddg = (xx * xx / (sd * sd) - _F(1.0)) * g
    g = g / _sum32(g)
    dg = np.where(dg > 0, dg / _sum32(dg[dg > 0]), dg / _sum32(-dg[dg <= 0]))
    ddg = np.where(ddg > 0, ddg / _sum32(ddg[ddg > 0]), ddg / _sum32(-ddg[ddg <= 0]))
    return {"y": g_y, "cx": g_cx, "cz1": g_cz1, "cz2": g_cz2,
            "g": g.astype(_F), "dg": dg.astype(_F), "ddg": ddg.astype(_F)}


def _sum32(values) -> np.float32:
    """A float32 sum in order, as FLIP's loops take it."""
    total = _F(0.0)
    for v in np.asarray(values, dtype=_F):
        total = _F(total + v)
    return total


@functools.lru_cache(maxsize=32)
def _band(name: str, ppd: float, n: int) -> np.ndarray:
    """(n, n) float32 matrix of filter ``name`` along an axis of n pixels:
    ``out = x @ M`` filters the rows of x, with FLIP's clamp-to-edge border
    (``M[j, i]`` = the sum of the weights with which output i reads input j)."""
    w = _kernels(ppd)[name].astype(np.float64)
    r = len(w) // 2
    m = np.zeros((n, n))
    out = np.arange(n)
    for k, weight in enumerate(w):
        np.add.at(m, (np.clip(out + k - r, 0, n - 1), out), weight)
    return np.ascontiguousarray(m.astype(_F))


@functools.lru_cache(maxsize=32)
def _band_t(name: str, ppd: float, n: int) -> np.ndarray:
    """The transpose of :func:`_band`, contiguous: ``M.T @ x`` filters columns."""
    return np.ascontiguousarray(_band(name, ppd, n).T)


#: Filters run as products with blocks of this many output pixels of their band
#: matrix (and the band's reach around them): small products, which BLAS runs on
#: one thread from the cache, several times faster on a busy 2-core machine than
#: the whole (n, n) product (measured: 0.6 ms against 8-16 ms for 144 x 23 x 192).
TILE = 16


@functools.lru_cache(maxsize=1)
def _openblas():
    """(get, set) of the thread count of numpy's bundled OpenBLAS, or None."""
    import ctypes
    import glob
    import os

    folder = os.path.join(os.path.dirname(np.__file__), os.pardir, "numpy.libs")
    for path in sorted(glob.glob(os.path.join(folder, "*openblas*"))):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for get, set_ in (("scipy_openblas_get_num_threads64_", "scipy_openblas_set_num_threads64_"),
                          ("openblas_get_num_threads64_", "openblas_set_num_threads64_"),
                          ("openblas_get_num_threads", "openblas_set_num_threads")):
            if hasattr(lib, get) and hasattr(lib, set_):
                getter, setter = getattr(lib, get), getattr(lib, set_)
                getter.restype, setter.argtypes = ctypes.c_int, [ctypes.c_int]
                return getter, setter
    return None


_BLAS_LOCK = threading.Lock()
_BLAS_STATE = {"depth": 0, "before": None}


@contextlib.contextmanager
def one_blas_thread():
    """Run a block with numpy's OpenBLAS on one thread (restored afterwards):
    FLIP's many small products (:data:`TILE`) are several times faster so,
    and steady, where OpenBLAS's threads would wait for busy cores."""
    lib = _openblas()
    if lib is None:
        yield
        return
    with _BLAS_LOCK:                # nested or concurrent blocks: the first sets, the last restores
        if _BLAS_STATE["depth"] == 0:
            _BLAS_STATE["before"] = lib[0]()
            lib[1](1)
        _BLAS_STATE["depth"] += 1
    try:
        yield
    finally:
        with _BLAS_LOCK:
            _BLAS_STATE["depth"] -= 1
            if _BLAS_STATE["depth"] == 0:
                lib[1](_BLAS_STATE["before"])


def _tiles(n: int, reach: int):
    """(out_lo, out_hi, in_lo, in_hi) blocks of an axis of n pixels."""
    for a in range(0, n, TILE):
        b = min(n, a + TILE)
        yield a, b, max(0, a - reach), min(n, b + reach)


def _rows(x: np.ndarray, name: str, ppd: float, region=None, out=None) -> np.ndarray:
    """Filter (H, N, W) ``x`` along W. ``region`` = (n, in_lo, out_lo, out_hi):
    ``x`` holds columns [in_lo, in_lo + its width) of an image n pixels wide,
    and the outputs [out_lo, out_hi) are wanted (whole :data:`TILE` blocks, or
    up to n); the products are the very ones of the whole image's (the same
    blocks of the same band matrix). ``out``: a buffer for the result."""
    h, m, w = x.shape
    n, in_lo, out_lo, out_hi = region or (w, 0, 0, w)
    band, reach = _band(name, ppd, n), len(_kernels(ppd)[name]) // 2
    src = x.reshape(h * m, w)
    res = (np.empty((h, m, out_hi - out_lo), dtype=_F) if out is None else out)
    flat = res.reshape(h * m, out_hi - out_lo)
    for a, b, lo, hi in _tiles(n, reach):
        if out_lo <= a and b <= out_hi:
            np.matmul(src[:, lo - in_lo:hi - in_lo], band[lo:hi, a:b],
                      out=flat[:, a - out_lo:b - out_lo])
    return res


def _cols(x: np.ndarray, name: str, ppd: float, region=None, out=None) -> np.ndarray:
    """Filter (H, N, W) ``x`` along H; ``region`` as in :func:`_rows`, for rows."""
    h, m, w = x.shape
    n, in_lo, out_lo, out_hi = region or (h, 0, 0, h)
    band, reach = _band_t(name, ppd, n), len(_kernels(ppd)[name]) // 2
    src = x.reshape(h, m * w)
    res = (np.empty((out_hi - out_lo, m, w), dtype=_F) if out is None else out)
    flat = res.reshape(out_hi - out_lo, m * w)
    for a, b, lo, hi in _tiles(n, reach):
        if out_lo <= a and b <= out_hi:
            np.matmul(band[a:b, lo:hi], src[lo - in_lo:hi - in_lo], out=flat[a - out_lo:b - out_lo])
    return res


def _reach(ppd: float) -> int:
    """The widest of FLIP's filters' radii at ``ppd``, in pixels."""
    return max(len(k) // 2 for k in _kernels(ppd).values())


# ----------------------------------------------------------------------------
# One image's half of FLIP


@dataclass(frozen=True)
class FlipHalf:
    """What FLIP computes from one image alone, for N exposures (N = 1 for LDR).

    Attributes
    ----------
    lab : array (3, H, N, W) float32, the filtered colours in CIELAB with
        Hunt's adjustment (L*, 0.01 L* a*, 0.01 L* b*).
    edge, point : arrays (H, N, W) float32, edge and point feature strengths
        of the normalised luminance.
    source : array (3, H, N, W) float32 or None, the linear RGB in [0, 1]
        they were computed from (the tone-mapped image for HDR): where a test
        image's equals it over a filter's reach, FLIP is 0 there
        (:func:`flip_against`).
    changed : array (H, N, W) bool or None, where ``source`` differs from the
        exposure before (True at the first).
    """

    lab: np.ndarray
    edge: np.ndarray
    point: np.ndarray
    source: np.ndarray | None = None
    changed: np.ndarray | None = None


class _Buffers:
    """Float32 arrays by (name, shape), handed out again on the next request:
    the steps of a test image's half and of the differences allocate nothing
    once the shapes have been seen. Fresh memory costs a page fault per 4 KiB
    when first written, which on these machines made those steps 1.5x slower
    (measured). :func:`_fresh` is the allocator for arrays that are kept (the
    reference's half). One per thread; emptied with a new reference
    (:func:`cached_half`) or past :data:`BUFFER_BYTES`."""

    def __init__(self):
        self.arrays: dict = {}
        self.nbytes = 0

    def __call__(self, name: str, shape, dtype=_F) -> np.ndarray:
        key = (name, tuple(shape))
        arr = self.arrays.get(key)
        if arr is None:
            arr = np.empty(key[1], dtype=dtype)
            if self.nbytes + arr.nbytes > BUFFER_BYTES:
                self.arrays.clear()
                self.nbytes = 0
            self.arrays[key] = arr
            self.nbytes += arr.nbytes
        return arr


#: The most memory the reusable buffers of one thread may hold (bytes).
BUFFER_BYTES = 256 << 20

_THREAD = threading.local()


def _buffers() -> _Buffers:
    if not hasattr(_THREAD, "buffers"):
        _THREAD.buffers = _Buffers()
    return _THREAD.buffers


def _fresh(name: str, shape, dtype=_F) -> np.ndarray:
    return np.empty(shape, dtype=dtype)


def _matmul3(m: np.ndarray, planes: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """(3, 3) float32 ``m`` applied to (3, ...) ``planes`` (in blocks: see :data:`TILE`)."""
    src = planes.reshape(3, -1)
    res = np.empty(planes.shape, dtype=_F) if out is None else out
    flat = res.reshape(3, -1)
    step = 1 << 15
    for a in range(0, src.shape[1], step):
        np.matmul(m, src[:, a:a + step], out=flat[:, a:a + step])
    return res


def _half(rgb: np.ndarray, ppd: float, region=None, buf=_fresh) -> FlipHalf:
    """FLIP's per-image steps (``LDR_FLIP`` up to the differences) of linear
    RGB in [0, 1], planes (3, H, N, W) float32. ``region`` = (rows, cols),
    each (n, in_lo, out_lo, out_hi) as in :func:`_rows`: ``rgb`` is a crop of
    a larger image and the half of the outputs' crop is returned (no
    ``source``). ``buf(name, shape)`` gives the arrays (:class:`_Buffers` for
    a half that is used once)."""
    rows, cols = region or (None, None)
    _, h_in, n, w_in = rgb.shape
    h = rows[3] - rows[2] if rows else h_in
    w = cols[3] - cols[2] if cols else w_in
    ycc = _matmul3(_TO_YCXCZ, rgb, buf("ycc", rgb.shape))
    ycc[0] -= _F(16.0)
    y, cx, cz = ycc
    across = buf("across", (h_in, n, w))

    def both(x, name_x, name_y, out):
        return _cols(_rows(x, name_x, ppd, cols, across), name_y, ppd, rows, out)

    # colour: the spatial filters (Cz's is a sum of two separable Gaussians)
    filtered = buf("filtered", (3, h, n, w))
    both(y, "y", "y", filtered[0])
    both(cx, "cx", "cx", filtered[1])
    both(cz, "cz1", "cz1", filtered[2])
    filtered[2] += both(cz, "cz2", "cz2", buf("cz2", (h, n, w)))
    lin = _matmul3(_FROM_YCXCZ, filtered, buf("lin", (3, h, n, w)))
    lin += _FROM_YCXCZ_OFFSET.reshape(3, 1, 1, 1)
    np.clip(lin, _F(0.0), _F(1.0), out=lin)
    t = _matmul3(_TO_LAB_T, lin, filtered)             # filtered is free again
    # CIELAB's f: t > delta^3 ? t^(1/3) : t / (3 delta^2) + 4/29, as
    # f(max(t, delta^3)) + (linear part of min(t, delta^3)) - delta: each side
    # is delta at delta^3, so one of the two terms cancels the -delta (to a
    # float32 rounding), without a masked select (several times slower)
    lin_part = np.minimum(t, _DELTA_CUBE, out=lin)
    lin_part *= _LAB_FACTOR
    lin_part += _LAB_TERM - _DELTA
    np.maximum(t, _DELTA_CUBE, out=t)
    f = _cbrt(t, buf)
    f += lin_part
    lab = _matmul3(_LAB_F, f, buf("lab", (3, h, n, w)))
    lab[0] -= _F(16.0)
    hunt = np.multiply(lab[0], _F(0.01), out=buf("hunt", (h, n, w)))
    lab[1] *= hunt
    lab[2] *= hunt
    # features: edges and points of the luminance normalised to [0, 1]
    yn = np.multiply(y, _F(1.0) / _F(116.0), out=buf("yn", (h_in, n, w_in)))
    yn += _F(16.0) / _F(116.0)
    dx = both(yn, "dg", "g", buf("dx", (h, n, w)))
    ddx = both(yn, "ddg", "g", buf("ddx", (h, n, w)))
    gy = _rows(yn, "g", ppd, cols, across)
    dy = _cols(gy, "dg", ppd, rows, buf("dy", (h, n, w)))
    ddy = _cols(gy, "ddg", ppd, rows, buf("ddy", (h, n, w)))
    if region:
        return FlipHalf(lab, _norm(dx, dy), _norm(ddx, ddy))
    return FlipHalf(lab, _norm(dx, dy), _norm(ddx, ddy), rgb, _changed(rgb))


def _changed(rgb: np.ndarray, out=None) -> np.ndarray:
    """(H, N, W) bool: where planes (3, H, N, W) differ from the exposure before
    (True at the first)."""
    _, h, n, w = rgb.shape
    ch = np.ones((h, n, w), dtype=np.bool_) if out is None else out
    if n > 1:
        later, before = rgb[:, :, 1:], rgb[:, :, :-1]
        np.not_equal(later[0], before[0], out=ch[:, 1:])
        ch[:, 1:] |= later[1] != before[1]
        ch[:, 1:] |= later[2] != before[2]
    else:
        ch[...] = True
    return ch


def _cbrt(t: np.ndarray, buf=_fresh) -> np.ndarray:
    """Cube root of float32 ``t`` > 0, within 1 ulp like FLIP's ``powf(t, 1/3)``
    (mean 0.12 ulp, measured; numpy's float32 power: 0.28 ulp and twice the
    time; ``exp(log(t) / 3)``: 4 ulp, which a* = 500 (fx - fy) magnifies): a
    first guess from the float's bits, three Newton steps, one correction by
    the residual t - y^3."""
    y = buf("cbrt_y", t.shape)
    yi = y.view(np.int32)
    np.floor_divide(t.view(np.int32), np.int32(3), out=yi)
    yi += np.int32(709921077)
    yy = buf("cbrt_yy", t.shape)
    for _ in range(3):                                  # y <- (2 y + t / y^2) / 3
        np.multiply(y, y, out=yy)
        np.divide(t, yy, out=yy)
        y += y
        y += yy
        y *= _THIRD
    np.multiply(y, y, out=yy)
    r = np.multiply(yy, y, out=buf("cbrt_r", t.shape))
    np.subtract(t, r, out=r)
    yy *= _F(3.0)
    r /= yy
    y += r
    return y


def _norm(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """sqrt(x^2 + y^2) in float32 as FLIP takes it (``np.hypot`` is 5x slower), in x."""
    x *= x
    y *= y
    x += y
    return np.sqrt(x, out=x)


@functools.lru_cache(maxsize=1)
def _cmax() -> tuple[np.float32, np.float32]:
    """(cmax, pc cmax): FLIP's largest colour difference (green against blue)."""
    def lab_hunt(rgb):
        t = (_TO_LAB_T.astype(np.float64) @ np.asarray(rgb, np.float64)).astype(_F)
        f = np.where(t > _DELTA_CUBE, np.power(t, _THIRD), t * _LAB_FACTOR + _LAB_TERM)
        L = _F(116.0) * f[1] - _F(16.0)
        return L, _F(0.01) * L * (_F(500.0) * (f[0] - f[1])), _F(0.01) * L * (_F(200.0) * (f[1] - f[2]))
    g, b = lab_hunt([0.0, 1.0, 0.0]), lab_hunt([0.0, 0.0, 1.0])
    hyab = abs(g[0] - b[0]) + np.sqrt((g[1] - b[1]) ** 2 + (g[2] - b[2]) ** 2)
    cmax = _F(np.power(_F(hyab), _GQC))
    return cmax, _GPC * cmax


def flip_of_halves(ref: FlipHalf, test: FlipHalf, buf=_fresh, keep=None) -> np.ndarray:
    """FLIP's per-pixel error from the two halves, the largest over their
    exposures: (H, W) float32 in [0, 1]. ``test``'s arrays are overwritten
    when ``buf`` is not :func:`_fresh`; ``keep`` (H, N, W) bool: the errors
    outside it are 0."""
    cmax, pccmax = _cmax()
    shape = ref.edge.shape
    d = np.subtract(ref.lab, test.lab, out=buf("d", ref.lab.shape))
    c = np.abs(d[0], out=buf("c", shape))
    c += _norm(d[1], d[2])
    # c^qc as exp(qc log c) (0 stays 0): twice as fast as numpy's power, and
    # its few ulp do not grow after it (unlike the cube root's, see _cbrt)
    with np.errstate(divide="ignore"):
        np.log(c, out=c)
    c *= _GQC
    np.exp(c, out=c)
    # FLIP's re-mapping of the colour difference: [0, pc cmax) linearly to
    # [0, pt), the rest to [pt, 1]; concave and continuous, so the smaller of
    # the two lines
    high = np.subtract(c, pccmax, out=buf("high", shape))
    high *= (_F(1.0) - _GPT) / (cmax - pccmax)
    high += _GPT
    c *= _GPT / pccmax
    np.minimum(c, high, out=c)
    fe = np.subtract(ref.edge, test.edge, out=buf("fe", shape))
    np.abs(fe, out=fe)
    fp = np.subtract(ref.point, test.point, out=buf("fp", shape))
    np.abs(fp, out=fp)
    np.maximum(fe, fp, out=fe)
    fe *= _F(1.0) / np.sqrt(_F(2.0))
    np.sqrt(fe, out=fe)                                 # pow(., qf = 0.5)
    np.subtract(_F(1.0), fe, out=fe)
    np.power(c, fe, out=c)
    if keep is not None:
        c *= keep
    return c.max(axis=1)


def _near(mask: np.ndarray, reach: int, buf=_fresh) -> np.ndarray:
    """(H, N, W) bool: within ``reach`` pixels (a square) of a pixel set in ``mask``."""
    from scipy.ndimage import maximum_filter1d

    size = 2 * reach + 1
    u8 = mask.view(np.uint8)
    tmp = maximum_filter1d(u8, size, axis=0, mode="constant", output=buf("near0", mask.shape, np.uint8))
    out = maximum_filter1d(tmp, size, axis=2, mode="constant", output=buf("near", mask.shape, np.uint8))
    return out.view(np.bool_)


#: Exposures whose regions (:func:`_regions`) differ by less than this factor
#: in area go through the steps together (one array), the others apart.
GROUP_SLACK = 1.25


def _regions(diff: np.ndarray, reach: int, changed: np.ndarray | None = None):
    """(e0, e1, y0, y1, x0, x1) blocks of exposures and the pixels where FLIP
    may differ from 0 and from its value at the exposure before: within
    ``reach`` of a pixel where ``diff`` (H, N, W) is set (elsewhere the two
    images' footprints agree, so FLIP is 0) and within ``reach`` of one where
    ``changed`` (H, N, W) is (elsewhere neither image changed from the
    exposure before, so FLIP is what it was, already in the maximum); the
    bounding boxes of the two, intersected, widened to whole :data:`TILE`
    blocks. Exposures with nothing left are left out."""
    h, n, w = diff.shape
    rows, cols = diff.any(axis=2), diff.any(axis=0)           # (H, N), (N, W)
    if changed is not None:
        c_rows, c_cols = changed.any(axis=2), changed.any(axis=0)

    def span(flags, size):
        idx = np.flatnonzero(flags)
        return max(0, int(idx[0]) - reach), min(size, int(idx[-1]) + 1 + reach)

    def tiles(lo, hi, size):
        return (lo // TILE) * TILE, min(size, -(-hi // TILE) * TILE)

    def area(b):
        return (b[1] - b[0]) * (b[3] - b[2])

    group = None
    for e in range(n):
        box = None
        if rows[:, e].any() and (changed is None or c_rows[:, e].any()):
            (y0, y1), (x0, x1) = span(rows[:, e], h), span(cols[e], w)
            if changed is not None:
                (cy0, cy1), (cx0, cx1) = span(c_rows[:, e], h), span(c_cols[e], w)
                y0, y1, x0, x1 = max(y0, cy0), min(y1, cy1), max(x0, cx0), min(x1, cx1)
            if y0 < y1 and x0 < x1:
                box = tiles(y0, y1, h) + tiles(x0, x1, w)
        if box is None:
            if group:
                yield group
            group = None
            continue
        if group:
            union = (min(group[2], box[0]), max(group[3], box[1]),
                     min(group[4], box[2]), max(group[5], box[3]))
            if area(union) <= GROUP_SLACK * min(area(group[2:]), area(box)):
                group = (group[0], e + 1) + union
                continue
            yield group
        group = (e, e + 1) + box
    if group:
        yield group


def _crop(half: FlipHalf, e0, e1, y0, y1, x0, x1) -> FlipHalf:
    return FlipHalf(half.lab[:, y0:y1, e0:e1, x0:x1], half.edge[y0:y1, e0:e1, x0:x1],
                    half.point[y0:y1, e0:e1, x0:x1])


def flip_against(ref: FlipHalf, test: np.ndarray, ppd: float) -> np.ndarray:
    """FLIP (H, W) float32 of linear RGB planes ``test`` (3, H, N, W) in [0, 1]
    against the reference's half (its ``source`` the same shape), the largest
    over the N exposures. The test's half is computed only where it can change
    that maximum (:func:`_regions`): within the filters' reach of a pixel where
    the two sources differ (elsewhere the two halves are the same numbers, so
    FLIP is 0, as in flip-evaluator) and of one where either source changed
    from the exposure before (elsewhere FLIP is what it was at that exposure).
    On the suite that leaves 0.5 to 0.9 of the work of the whole images, less
    where both images saturate to white at the high exposures. Where a
    pixel's footprint holds no difference the value is 0 exactly; elsewhere
    it is the whole images' computation's to float32 rounding (within 3.2e-5
    on the suite's images) (a crop's products round otherwise than the whole
    image's, and FLIP's (.)^0.7 magnifies that where the images almost agree,
    as it does flip-evaluator's own rounding: ``tests/analysis/test_flip.py``."""
    _, h, n, w = test.shape
    reach = _reach(ppd)
    buf = _buffers()
    ne = np.not_equal(test, ref.source, out=buf("ne", test.shape, np.bool_))
    diff = np.logical_or(ne[0], ne[1], out=buf("diff", test.shape[1:], np.bool_))
    diff |= ne[2]
    changed = _changed(test, buf("changed", test.shape[1:], np.bool_))
    changed |= ref.changed
    # where a pixel's footprint holds no difference, FLIP is 0 exactly (as in
    # flip-evaluator, which computes the two halves alike); a crop's products
    # can round otherwise than the whole reference's, so such pixels inside a
    # region are set to 0 rather than left at a rounding's 1e-5
    near = _near(diff, reach, buf)
    fmap = np.zeros((h, w), dtype=_F)
    for e0, e1, y0, y1, x0, x1 in _regions(diff, reach, changed):
        ry = (h, max(0, y0 - reach), y0, y1)
        rx = (w, max(0, x0 - reach), x0, x1)
        view = test[:, ry[1]:min(h, y1 + reach), e0:e1, rx[1]:min(w, x1 + reach)]
        crop = buf("crop", view.shape)
        np.copyto(crop, view)
        half = _half(crop, ppd, (ry, rx), buf)
        block = flip_of_halves(_crop(ref, e0, e1, y0, y1, x0, x1), half, buf,
                               near[y0:y1, e0:e1, x0:x1])
        np.maximum(fmap[y0:y1, x0:x1], block, out=fmap[y0:y1, x0:x1])
    return fmap


# ----------------------------------------------------------------------------
# LDR and HDR


def _planes(img) -> np.ndarray:
    """(H, W, 3) -> (3, H, 1, W) float32 planes."""
    a = np.asarray(img, dtype=_F)
    return np.ascontiguousarray(np.moveaxis(a, -1, 0)[:, :, None, :])


def _srgb_to_linear(x: np.ndarray) -> np.ndarray:
    """FLIP.h ``sRGBToLinearRGB`` on float32 values."""
    low = x <= _F(0.04045)
    out = np.power((x + _F(0.055)) / _F(1.055), _F(2.4))
    np.copyto(out, x / _F(12.92), where=low)
    return out


def _ldr_source(display) -> np.ndarray:
    """LDR-FLIP's linear RGB planes (3, H, 1, W) of sRGB-encoded ``display``."""
    lin = _srgb_to_linear(_planes(display))
    return np.clip(lin, _F(0.0), _F(1.0), out=lin)


def ldr_half(display, ppd: float = DEFAULT_PPD) -> FlipHalf:
    """The per-image half of LDR-FLIP of sRGB-encoded ``display`` (H, W, 3)."""
    return _half(_ldr_source(display), float(_F(ppd)))


def ldr_flip_map(reference, test, ppd: float = DEFAULT_PPD) -> np.ndarray:
    """LDR-FLIP map (H, W) float32 of two sRGB-encoded images in [0, 1]
    (``flip_evaluator.evaluate(ref, test, "LDR")``'s map)."""
    with one_blas_thread():
        return flip_against(cached_half("ldr", reference, ppd), _ldr_source(test), float(_F(ppd)))


def exposure_range(reference, tonemapper: str = "aces") -> tuple[float, float]:
    """HDR-FLIP's exposure range (start, stop) in stops, from the reference's
    luminance (FLIP.h ``computeExposures``): the exposures at which the tone
    mapper maps the brightest and the median luminance to 0.85. Float32
    values as FLIP computes them (the median is the upper one, and at least
    float32's epsilon, 2^-23, as in flip-evaluator 1.7); ``start`` is inf for a
    black reference."""
    a_, b_, c_, d_, e_, f_ = TONEMAPPERS[tonemapper]
    t = _F(0.85)
    a, b, c = a_ - t * d_, b_ - t * e_, c_ - t * f_
    if a == 0.0:
        x_max = -c / b
    else:
        d1 = _F(-0.5) * (b / a)
        x_max = d1 + np.sqrt((d1 * d1) - (c / a))
    img = np.asarray(reference, dtype=_F)
    lum = (_FLIP_LUMINANCE[0] * img[..., 0] + _FLIP_LUMINANCE[1] * img[..., 1]) \
        + _FLIP_LUMINANCE[2] * img[..., 2]
    lum = lum.ravel()
    y_max = lum.max()
    mid = lum.size // 2
    # flip-evaluator 1.7 takes at least float32's epsilon for the median (measured:
    # a median of 0, 1e-9 or 1.1e-7 all give the stop exposure log2(x_max / 2^-23))
    y_median = max(np.partition(lum, mid)[mid], np.finfo(_F).eps)
    start = float(_F(math.log2(x_max / y_max))) if y_max > 0 else math.inf
    stop = float(_F(math.log2(x_max / y_median)))
    return start, stop


def exposures(start: float, stop: float, num: int | None = None) -> np.ndarray:
    """HDR-FLIP's exposures (float32, stops): ``num`` (default
    ``max(2, ceil(stop - start))``) from ``start`` to ``stop``."""
    start, stop = _F(start), _F(stop)
    if num is None:
        num = int(max(_F(2.0), math.ceil(stop - start)))
    step = (stop - start) / _F(num - 1)
    return np.array([start + _F(i) * step for i in range(num)], dtype=_F)


def _tonemap(x: np.ndarray, tonemapper: str, buf=_fresh) -> np.ndarray:
    """FLIP.h ``toneMap`` and ``clamp`` of exposed planes (3, H, N, W), in place."""
    if tonemapper == "reinhard":
        lum = np.multiply(x[0], _FLIP_LUMINANCE[0], out=buf("tm_lum", x.shape[1:]))
        tmp = np.multiply(x[1], _FLIP_LUMINANCE[1], out=buf("tm_tmp", x.shape[1:]))
        lum += tmp
        np.multiply(x[2], _FLIP_LUMINANCE[2], out=tmp)
        lum += tmp
        lum += _F(1.0)
        np.divide(_F(1.0), lum, out=lum)
        x *= lum
    else:                           # ((x x) a + x b + c) / ((x x) d + x e + f), in FLIP's order
        a, b, c, d, e, f = TONEMAPPERS[tonemapper]
        sq = np.multiply(x, x, out=buf("tm_sq", x.shape))
        num = np.multiply(sq, a, out=buf("tm_num", x.shape))
        tmp = np.multiply(x, b, out=buf("tm_tmp", x.shape))
        num += tmp
        if c != 0:
            num += c
        sq *= d
        np.multiply(x, e, out=tmp)
        sq += tmp
        sq += f
        np.divide(num, sq, out=x)
    np.clip(x, _F(0.0), _F(1.0), out=x)
    return x


def _hdr_sources(linear, levels: np.ndarray, tonemapper: str, buf=_fresh):
    """HDR-FLIP's tone-mapped linear RGB planes (3, H, n, W) of ``linear``, in
    blocks of exposures (:data:`BLOCK_ELEMENTS`); ``buf`` as in :func:`_half`."""
    base = _planes(linear)
    h, w = base.shape[1], base.shape[3]
    per = max(1, BLOCK_ELEMENTS // (h * w))
    for start in range(0, len(levels), per):
        # FLIP.h ``expose``: times powf(2, exposure), in float32
        scale = np.power(_F(2.0), np.asarray(levels[start:start + per], dtype=_F))
        x = np.multiply(base, scale.reshape(1, 1, -1, 1),
                        out=buf("source", (3, h, len(scale), w)))
        yield _tonemap(x, tonemapper, buf)


def _hdr_blocks(linear, levels: np.ndarray, ppd: float, tonemapper: str):
    """:func:`hdr_half`'s blocks, one at a time."""
    for source in _hdr_sources(linear, levels, tonemapper):
        yield _half(source, float(_F(ppd)))


def hdr_half(linear, levels: np.ndarray, ppd: float = DEFAULT_PPD,
             tonemapper: str = "aces") -> list[FlipHalf]:
    """The per-image half of HDR-FLIP of linear ``linear`` (H, W, 3) at the
    exposures ``levels`` (stops, float32), one :class:`FlipHalf` per block of
    exposures (:data:`BLOCK_ELEMENTS`)."""
    return list(_hdr_blocks(linear, levels, ppd, tonemapper))


class EmptyExposureRange(ValueError):
    """HDR-FLIP's start exposure is above its stop exposure (:func:`hdr_flip_map`)."""


def hdr_flip_map(reference, test, ppd: float = DEFAULT_PPD, *, start: float | None = None,
                 stop: float | None = None, num: int | None = None,
                 tonemapper: str = "aces") -> tuple[np.ndarray, dict]:
    """HDR-FLIP map (H, W) float32 of linear images and the parameters used
    (``flip_evaluator.evaluate(ref, test, "HDR", parameters=...)``'s map and
    parameters): exposures from :func:`exposure_range` where ``start`` /
    ``stop`` are None; ``num`` from :func:`exposures` where None.
    ``tonemapper`` as flip-evaluator reads it: ``"reinhard"`` and ``"hable"``
    select those, any other name ACES (it is reported as given). ValueError
    where the start exposure comes out above the stop exposure (flip-evaluator
    would end the process), as for a reference whose brightest luminance is
    below float32's epsilon."""
    mapper = tonemapper if tonemapper in ("reinhard", "hable") else "aces"
    digest = _digest(reference)
    if start is None or stop is None:
        with _LOCK:
            auto = _RANGES.get((digest, mapper))
        if auto is None:
            auto = exposure_range(reference, mapper)
            with _LOCK:
                if len(_RANGES) >= 8:
                    _RANGES.clear()
                _RANGES[(digest, mapper)] = auto
        start = auto[0] if start is None else start
        stop = auto[1] if stop is None else stop
    if not _F(start) <= _F(stop):
        raise EmptyExposureRange(f"HDR-FLIP: the start exposure ({float(start):.6g}) is above the stop "
                         f"exposure ({float(stop):.6g})")
    levels = exposures(start, stop, num)
    key = (mapper, tuple(float(v) for v in levels))
    with one_blas_thread():
        ref_blocks = cached_half("hdr", reference, ppd, key, digest=digest)
        fmap = None
        for r, t in zip(ref_blocks, _hdr_sources(test, levels, mapper, _buffers())):
            block = flip_against(r, t, float(_F(ppd)))
            fmap = block if fmap is None else np.maximum(fmap, block, out=fmap)
    used = {"ppd": float(_F(ppd)), "startExposure": float(_F(start)),
            "stopExposure": float(_F(stop)), "numExposures": float(len(levels)),
            "tonemapper": tonemapper}
    return fmap, used


# ----------------------------------------------------------------------------
# The reference's half, once per reference


_CACHE: dict = {}
#: HDR-FLIP's exposure ranges of the latest references, by content and tone mapper.
_RANGES: dict = {}
_LOCK = threading.Lock()
#: How many references' halves are kept (per mode); a comparison needs one.
CACHE_SIZE = 2


def _digest(img) -> str:
    a = np.ascontiguousarray(img, dtype=_F)
    return hashlib.blake2b(a.tobytes(), digest_size=16).hexdigest() + str(a.shape)


def clear_caches() -> None:
    """Forget the kept reference halves, exposure ranges and this thread's buffers."""
    with _LOCK:
        _CACHE.clear()
        _RANGES.clear()
    _buffers().__init__()


def cached_half(mode: str, image, ppd: float, key=None, *, digest: str | None = None):
    """The half of ``image`` for ``mode`` ("ldr": :func:`ldr_half`, ``image``
    sRGB-encoded; "hdr": :func:`hdr_half` with ``key`` = (tone mapper,
    exposures)), computed once per image content and settings: the
    :data:`CACHE_SIZE` latest are kept."""
    ident = (mode, digest or _digest(image), float(_F(ppd)), key)
    with _LOCK:
        hit = _CACHE.pop(ident, None)
    if hit is None:
        _buffers().__init__()                          # other shapes will follow
        if mode == "ldr":
            hit = ldr_half(image, ppd)
        else:
            hit = hdr_half(image, np.asarray(key[1], dtype=_F), ppd, key[0])
    with _LOCK:
        _CACHE[ident] = hit                            # most recent last
        same_mode = [k for k in _CACHE if k[0] == mode]
        for old in same_mode[:-CACHE_SIZE]:
            _CACHE.pop(old, None)
    return hit
