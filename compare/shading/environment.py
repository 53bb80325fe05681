"""Environment maps for the Phong side: Mitsuba's lat-long map as numbers.

Pure numpy, float64 inside; nothing here imports Mitsuba (the tests check the
mapping against Mitsuba itself, ``tests/shading/test_environment.py``). The
stand-ins that real-time rendering uses for image-based lighting
(docs/design.md#environment-maps):

* :func:`sh9_project` / :func:`sh9_irradiance`: nine spherical-harmonic
  coefficients of the radiance and the irradiance they give (Ramamoorthi and
  Hanrahan 2001), for the diffuse term;
* :func:`prefilter_phong` / :func:`sample_prefiltered`: Phong-lobe prefiltered
  maps over the reflection direction (Miller and Hoffman 1984; Heidrich and
  Seidel 1999), for the specular term;
* :func:`median_cut`: the map as N directional lights (Debevec 2005).

The map
-------
``L`` is an array of shape (H, W, 3): linear Rec.709 RGB radiance in
W/(m^2 sr), as Mitsuba 3's ``envmap`` emitter reads its bitmap (``scale`` not
applied), in the emitter's **local frame** (before ``to_world``: a renderer
passes to_world^-1 of its world directions). Directions are unit vectors
pointing **from the scene toward the sky**, like ``l`` in
docs/design.md#directions-and-vectors: a camera ray of direction d that
escapes sees L(d), and light from the map reaches a surface point from the
directions w it integrates over. Read from Mitsuba 3.9.1's
``src/emitters/envmap.cpp`` and checked against Mitsuba by the tests:

* u = atan2(d.x, -d.z) / (2 pi) mod 1, v = acos(d.y) / pi: +y is up (v = 0),
  u = 0 looks along -z, u = 1/4 along +x;
  d = (sin(2 pi u) sin(pi v), cos(pi v), -cos(2 pi u) sin(pi v)).
* Column i (0-based) is centred at u = (i + 0.5) / W (texel-centred, periodic
  in u); row j sits at v = j / (H - 1) (align-corners: row 0 *is* the +y pole,
  row H - 1 the -y pole). Between these nodes Mitsuba interpolates
  bilinearly in (u, v), wrapping in u and clamping v.
* Mitsuba's own importance sampling weights node (i, j) by
  luminance * sin(pi j / (H - 1)).

So the radiance Mitsuba renders is the continuous function
L(u, v) = sum_ij L_ij hat_i(u) hat_j(v) (tent functions on the nodes). Every
integral here is over that function: :func:`texel_solid_angles` are the exact
integrals of the tents times sin(theta) (they sum to 4 pi), and
:func:`sh9_project` integrates the basis against the bilinear function exactly
(Gauss-Legendre between nodes), so a map's power and its nine coefficients
are those of what the path tracer sees, to float rounding (the lights of
:func:`median_cut` carry that power too).

References
----------
R. Ramamoorthi, P. Hanrahan, "An Efficient Representation for Irradiance
Environment Maps", SIGGRAPH 2001.
G. S. Miller, C. R. Hoffman, "Illumination and Reflection Maps: Simulated
Objects in Simulated and Real Environments", SIGGRAPH 1984 course notes.
W. Heidrich, H.-P. Seidel, "Realistic, Hardware-accelerated Shading and
Lighting", SIGGRAPH 1999.
P. Debevec, "A Median Cut Algorithm for Light Probe Sampling", SIGGRAPH 2005
poster / Tech. Rep.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from compare.colorimetry import LUMINANCE_WEIGHTS

__all__ = [
    "MIN_ROWS",
    "MIN_COLUMNS",
    "SH_BAND_WEIGHTS",
    "PREFILTER_TEXELS_PER_WIDTH",
    "PREFILTER_MAX_SPACING",
    "PREFILTER_MAX_ROWS",
    "PREFILTER_LOBE_CUTOFF",
    "check_environment_map",
    "direction_to_uv",
    "uv_to_direction",
    "texel_directions",
    "texel_solid_angles",
    "environment_radiance",
    "environment_power",
    "sh9_basis",
    "sh9_project",
    "sh9_irradiance",
    "sh9_irradiance_matrix",
    "prefilter_phong",
    "sample_prefiltered",
    "MedianCutLights",
    "median_cut",
]

#: Mitsuba's smallest envmap that it renders as given (3.9 pads smaller maps
#: by repeating the last row / column, which changes the map).
MIN_ROWS = 3
MIN_COLUMNS = 2

#: Convolution weights of the clamped cosine per SH band l = 0, 1, 2
#: (Ramamoorthi and Hanrahan 2001, eq. 8): A0 = pi, A1 = 2 pi / 3, A2 = pi / 4.
SH_BAND_WEIGHTS = (math.pi, 2.0 * math.pi / 3.0, math.pi / 4.0)

#: Prefiltering for exponent n works on the map projected onto a working grid
#: of node spacing s = min(w_n / PREFILTER_TEXELS_PER_WIDTH, PREFILTER_MAX_SPACING),
#: w_n = 1 / sqrt(n) the lobe's width (cos^n x ~ exp(-n x^2 / 2)), at most
#: PREFILTER_MAX_ROWS rows; see :func:`prefilter_phong` for the error these give.
PREFILTER_TEXELS_PER_WIDTH = 5.0
PREFILTER_MAX_SPACING = math.pi / 96.0
PREFILTER_MAX_ROWS = 1024
#: Rows of the resampled map whose lobe weight is below this fraction of the
#: lobe's peak everywhere are skipped (the error this leaves is at most this
#: fraction of the largest prefiltered value).
PREFILTER_LOBE_CUTOFF = 1e-6

# Real SH normalisations (Ramamoorthi and Hanrahan 2001, eq. 3).
_Y00 = 0.5 / math.sqrt(math.pi)
_Y1 = math.sqrt(3.0 / (4.0 * math.pi))
_Y2 = 0.5 * math.sqrt(15.0 / math.pi)
_Y20 = 0.25 * math.sqrt(5.0 / math.pi)
_Y22 = 0.25 * math.sqrt(15.0 / math.pi)


# --------------------------------------------------------------------------
# Input checks


def check_environment_map(L, name: str = "environment map") -> np.ndarray:
    """The map as float64 (H, W, 3), or a ValueError naming what was expected.

    ``L``: linear RGB radiance in W/(m^2 sr), finite and >= 0, at least
    :data:`MIN_ROWS` x :data:`MIN_COLUMNS` texels.

    >>> check_environment_map(np.ones((3, 2, 3))).dtype
    dtype('float64')
    >>> check_environment_map(np.ones((2, 4, 3)))
    Traceback (most recent call last):
    ...
    ValueError: environment map: expected an array of shape (H, W, 3) with H >= 3 rows and W >= 2 columns (Mitsuba's smallest envmap), got shape (2, 4, 3)
    """
    try:
        arr = np.asarray(L, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected a numeric array of shape (H, W, 3) ({exc})") from None
    if arr.ndim != 3 or arr.shape[2] != 3 or arr.shape[0] < MIN_ROWS or arr.shape[1] < MIN_COLUMNS:
        raise ValueError(
            f"{name}: expected an array of shape (H, W, 3) with H >= {MIN_ROWS} rows and "
            f"W >= {MIN_COLUMNS} columns (Mitsuba's smallest envmap), got shape {arr.shape}"
        )
    bad = ~np.isfinite(arr)
    if bad.any():
        j, i, c = (int(x) for x in np.argwhere(bad)[0])
        raise ValueError(
            f"{name}: texel radiance must be finite, found {arr[j, i, c]} at row {j}, "
            f"column {i}, channel {c} ({int(bad.sum())} non-finite values)"
        )
    neg = arr < 0
    if neg.any():
        j, i, c = (int(x) for x in np.argwhere(neg)[0])
        raise ValueError(
            f"{name}: texel radiance must be >= 0 W/(m^2 sr), found {arr[j, i, c]:g} at "
            f"row {j}, column {i}, channel {c} ({int(neg.sum())} negative values)"
        )
    return arr


def _check_directions(d, name: str) -> np.ndarray:
    """Unit vectors (..., 3) as float64, or a ValueError."""
    try:
        arr = np.asarray(d, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected unit vectors of shape (..., 3) ({exc})") from None
    if arr.ndim < 1 or arr.shape[-1] != 3:
        raise ValueError(f"{name}: expected unit vectors of shape (..., 3), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name}: expected finite unit vectors, found non-finite components")
    norm = np.linalg.norm(arr, axis=-1)
    if arr.size and np.abs(norm - 1.0).max() > 1e-4:
        worst = float(norm.flat[np.abs(norm - 1.0).argmax()])
        raise ValueError(
            f"{name}: expected unit vectors (|d| = 1 within 1e-4), found |d| = {worst:g}"
        )
    return arr


def _check_size(H, W, name="map size") -> tuple[int, int]:
    try:
        H, W = int(H), int(W)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected integers (H, W), got {H!r}, {W!r}") from None
    if H < MIN_ROWS or W < MIN_COLUMNS:
        raise ValueError(
            f"{name}: expected H >= {MIN_ROWS} rows and W >= {MIN_COLUMNS} columns "
            f"(Mitsuba's smallest envmap), got ({H}, {W})"
        )
    return H, W


# --------------------------------------------------------------------------
# The mapping


def direction_to_uv(directions) -> np.ndarray:
    """Lat-long coordinates (u, v) of unit directions, Mitsuba's ``envmap``.

    ``directions`` (..., 3): unit vectors in the map's local frame, pointing
    from the scene toward the sky. Returns (..., 2): u = atan2(x, -z) / (2 pi)
    wrapped into [0, 1), v = acos(y) / pi in [0, 1] (v = 0 is +y, up).

    >>> direction_to_uv([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]).round(6).tolist()
    [[0.0, 0.5], [0.25, 0.5], [0.5, 0.0]]
    """
    d = _check_directions(directions, "directions")
    u = np.arctan2(d[..., 0], -d[..., 2]) / (2.0 * math.pi)
    u = u - np.floor(u)
    u = np.where(u >= 1.0, 0.0, u)  # -tiny + 1 rounds to 1.0
    v = np.arccos(np.clip(d[..., 1], -1.0, 1.0)) / math.pi
    return np.stack([u, v], axis=-1)


def uv_to_direction(uv) -> np.ndarray:
    """Unit direction (..., 3) of lat-long coordinates (..., 2), Mitsuba's ``envmap``.

    d = (sin(2 pi u) sin(pi v), cos(pi v), -cos(2 pi u) sin(pi v)): pointing
    from the scene toward the sky, in the map's local frame.

    >>> (uv_to_direction([0.25, 0.5]).round(6) + 0.0).tolist()
    [1.0, 0.0, 0.0]
    """
    uv = np.asarray(uv, dtype=np.float64)
    if uv.ndim < 1 or uv.shape[-1] != 2:
        raise ValueError(f"uv: expected an array of shape (..., 2), got shape {uv.shape}")
    phi, theta = 2.0 * math.pi * uv[..., 0], math.pi * uv[..., 1]
    st = np.sin(theta)
    return np.stack([np.sin(phi) * st, np.cos(theta), -np.cos(phi) * st], axis=-1)


def _node_angles(H: int, W: int) -> tuple[np.ndarray, np.ndarray]:
    """theta_j = pi j / (H - 1) (H,), phi_i = 2 pi (i + 0.5) / W (W,)."""
    return np.arange(H) * (math.pi / (H - 1)), (np.arange(W) + 0.5) * (2.0 * math.pi / W)


def texel_directions(H: int, W: int) -> np.ndarray:
    """Directions of the texel nodes of an (H, W) map: array (H, W, 3).

    Node (j, i) at u = (i + 0.5) / W, v = j / (H - 1) (Mitsuba's convention:
    row 0 is the +y pole, row H - 1 the -y pole); unit vectors from the scene
    toward the sky, map's local frame.

    >>> (texel_directions(3, 4)[1, 0].round(6) + 0.0).tolist()
    [0.707107, 0.0, -0.707107]
    """
    H, W = _check_size(H, W)
    theta, phi = _node_angles(H, W)
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    out = np.empty((H, W, 3))
    out[..., 0] = st * np.sin(phi)[None, :]
    out[..., 1] = ct
    out[..., 2] = -st * np.cos(phi)[None, :]
    return out


def _one_minus_sinc(a: float) -> float:
    """1 - sin(a) / a without cancellation (Taylor series below 0.5)."""
    if a >= 0.5:
        return 1.0 - math.sin(a) / a
    # sum_k>=1 (-1)^(k+1) a^(2k) / (2k + 1)!; 10 terms leave < 1e-30.
    return sum((-1) ** (k + 1) * a ** (2 * k) / math.factorial(2 * k + 1) for k in range(1, 11))


def _row_weights(H: int) -> np.ndarray:
    """Integral over theta of each row's tent times sin(theta), (H,).

    With a = pi / (H - 1): rows 0 and H - 1 get 1 - sin(a) / a, interior rows
    2 sin(theta_j) (1 - cos a) / a = 4 sin(theta_j) sin^2(a / 2) / a. They sum
    to 2 = integral of sin over [0, pi] because the tents sum to 1.
    """
    a = math.pi / (H - 1)
    theta = np.arange(H) * a
    w = 4.0 * np.sin(theta) * math.sin(a / 2.0) ** 2 / a
    w[0] = w[-1] = _one_minus_sinc(a)
    return w


def texel_solid_angles(H: int, W: int) -> np.ndarray:
    """Solid angle (sr) each texel node carries in Mitsuba's bilinear map: (H, W).

    The exact integral over the sphere of the node's tent function
    hat_i(u) hat_j(v) in d omega = sin(theta) d theta d phi: (2 pi / W) times
    the row weight of :func:`_row_weights`. So sum(L * omega) is the exact
    integral of the radiance Mitsuba renders (its power per unit area facing
    all directions, W/m^2), and the weights sum to 4 pi to float rounding.

    >>> round(float(texel_solid_angles(5, 8).sum() / (4 * np.pi)), 12)
    1.0
    """
    H, W = _check_size(H, W)
    return np.repeat((_row_weights(H) * (2.0 * math.pi / W))[:, None], W, axis=1)


def environment_power(L) -> np.ndarray:
    """Integral of the map's radiance over the sphere, sum(L dw): RGB in W/m^2.

    For a constant map L0 this is 4 pi L0.

    >>> (environment_power(np.full((4, 6, 3), 2.0)) / np.pi).round(12).tolist()
    [8.0, 8.0, 8.0]
    """
    L = check_environment_map(L)
    return np.einsum("jic,ji->c", L, texel_solid_angles(*L.shape[:2]))


def _bilinear(L: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Mitsuba's lookup (``eval_spectrum``): u texel-centred and periodic,
    v align-corners and clamped; L (H, W, 3), uv (..., 2) -> (..., 3)."""
    H, W = L.shape[:2]
    x = (uv[..., 0] - np.floor(uv[..., 0])) * W - 0.5
    y = np.clip(uv[..., 1], 0.0, 1.0) * (H - 1)
    x0 = np.floor(x)
    fx = (x - x0)[..., None]
    i0 = x0.astype(np.int64) % W
    i1 = (i0 + 1) % W
    j0 = np.minimum(np.floor(y).astype(np.int64), H - 2)
    fy = (y - j0)[..., None]
    top = L[j0, i0] * (1.0 - fx) + L[j0, i1] * fx
    bottom = L[j0 + 1, i0] * (1.0 - fx) + L[j0 + 1, i1] * fx
    return top * (1.0 - fy) + bottom * fy


def environment_radiance(L, directions) -> np.ndarray:
    """Radiance (W/(m^2 sr), RGB) the map shows in each direction: Mitsuba's
    ``envmap`` ``eval`` (with ``scale = 1``, ``to_world`` = identity).

    ``directions`` (..., 3): unit vectors from the scene toward the sky (a
    camera ray of direction d that escapes sees ``environment_radiance(L, d)``).
    Returns (..., 3).

    >>> L = np.zeros((3, 4, 3)); L[1, 0] = 1.0
    >>> environment_radiance(L, texel_directions(3, 4)[1, 0]).round(12).tolist()
    [1.0, 1.0, 1.0]
    """
    L = check_environment_map(L)
    return _bilinear(L, direction_to_uv(directions))


# --------------------------------------------------------------------------
# Exact integrals of the bilinear map against smooth functions


def _gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(n)
    return x, w


def _row_quadrature(H: int, n_gl: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """Points theta (H, Q) and weights (H, Q) with
    integral_0^pi hat_j(theta) g(theta) sin(theta) dtheta = sum_q w[j, q] g(theta[j, q])
    to float rounding for smooth g: Gauss-Legendre on each linear piece of the tent
    (between nodes the integrand is linear times smooth)."""
    a = math.pi / (H - 1)
    x, wq = _gauss_legendre(n_gl)
    # Interval k runs from node k to node k + 1; on it hat_k falls, hat_{k+1} rises.
    t = (x + 1.0) / 2.0  # fraction along the interval, in (0, 1)
    k = np.arange(H - 1)[:, None]
    theta = (k + t[None, :]) * a  # (H - 1, n_gl)
    base = (a / 2.0) * wq[None, :] * np.sin(theta)
    pts = np.zeros((H, 2 * n_gl))
    wts = np.zeros((H, 2 * n_gl))
    # Node j takes the falling piece of interval j and the rising piece of j - 1.
    pts[:-1, :n_gl], wts[:-1, :n_gl] = theta, base * (1.0 - t)[None, :]
    pts[1:, n_gl:], wts[1:, n_gl:] = theta, base * t[None, :]
    return pts, wts


def _column_weights(W: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    """(integral of hat_i(phi) cos(m phi) dphi, the same with sin), each (W,).

    The periodic tent of half-width D = 2 pi / W centred at phi_i integrates
    cos(m phi) to D sinc^2(m D / 2) cos(m phi_i) (its odd part drops out)."""
    D = 2.0 * math.pi / W
    phi = (np.arange(W) + 0.5) * D
    factor = D if m == 0 else D * (math.sin(m * D / 2.0) / (m * D / 2.0)) ** 2
    return factor * np.cos(m * phi), factor * np.sin(m * phi)


# --------------------------------------------------------------------------
# Spherical harmonics (bands 0-2)


def sh9_basis(directions) -> np.ndarray:
    """The nine real SH basis functions Y_lm at unit directions: (..., 9).

    Order and normalisation of Ramamoorthi and Hanrahan (2001), orthonormal on
    the sphere: Y00 = 0.282095; Y1-1 = 0.488603 y, Y10 = 0.488603 z,
    Y11 = 0.488603 x; Y2-2 = 1.092548 xy, Y2-1 = 1.092548 yz,
    Y20 = 0.315392 (3 z^2 - 1), Y21 = 1.092548 xz, Y22 = 0.546274 (x^2 - y^2),
    with (x, y, z) the components in the map's local frame (the basis spans the
    same functions whichever axis is called polar).

    >>> (sh9_basis([0.0, 0.0, 1.0]).round(6) + 0.0).tolist()
    [0.282095, 0.0, 0.488603, 0.0, 0.0, 0.0, 0.630783, 0.0, 0.0]
    """
    d = _check_directions(directions, "directions")
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.stack(
        [
            np.full_like(x, _Y00),
            _Y1 * y,
            _Y1 * z,
            _Y1 * x,
            _Y2 * x * y,
            _Y2 * y * z,
            _Y20 * (3.0 * z * z - 1.0),
            _Y2 * x * z,
            _Y22 * (x * x - y * y),
        ],
        axis=-1,
    )


def sh9_project(L) -> np.ndarray:
    """Nine SH coefficients of the map's radiance: (9, 3), W/(m^2 sr) (RGB).

    c_lm = integral over the sphere of L(w) Y_lm(w) dw, with L Mitsuba's
    bilinear radiance function and Y_lm of :func:`sh9_basis`, integrated
    exactly: in phi by the tents' closed-form Fourier factors, in theta by
    Gauss-Legendre on each piece between rows (float rounding, about 1e-15
    relative). A constant map L0 gives c00 = 2 sqrt(pi) L0 and zeros.

    >>> c = sh9_project(np.full((8, 16, 3), 1.0))
    >>> round(float(c[0, 0] / (2 * np.sqrt(np.pi))), 12), float(np.abs(c[1:]).max()) < 1e-14
    (1.0, True)
    """
    L = check_environment_map(L)
    H, W = L.shape[:2]
    # In phi: 1, cos phi, sin phi, cos 2 phi, sin 2 phi (columns of A).
    c0, _ = _column_weights(W, 0)
    c1, s1 = _column_weights(W, 1)
    c2, s2 = _column_weights(W, 2)
    A = np.stack([c0, c1, s1, c2, s2], axis=1)  # (W, 5)
    T = np.matmul(L.transpose(0, 2, 1), A).transpose(0, 2, 1)  # (H, 5, 3), by BLAS
    # In theta: 1, cos, sin, sin cos, cos^2, sin^2 (columns of B).
    pts, wts = _row_quadrature(H)
    ct, st = np.cos(pts), np.sin(pts)
    B = np.stack(
        [
            wts.sum(1),
            (wts * ct).sum(1),
            (wts * st).sum(1),
            (wts * st * ct).sum(1),
            (wts * ct * ct).sum(1),
            (wts * st * st).sum(1),
        ],
        axis=1,
    )  # (H, 6)
    P = np.einsum("jg,jfc->gfc", B, T)  # P[g, f] = integral of L g(theta) f(phi) dw
    ONE, COS, SIN, SINCOS, COS2, SIN2 = range(6)
    F1, FC1, FS1, FC2, FS2 = range(5)
    # x = sin t sin p, y = cos t, z = -sin t cos p; z^2 = sin^2 t (1 + cos 2p) / 2,
    # xz = -sin^2 t sin 2p / 2, x^2 - y^2 = sin^2 t (1 - cos 2p) / 2 - cos^2 t.
    return np.stack(
        [
            _Y00 * P[ONE, F1],
            _Y1 * P[COS, F1],
            -_Y1 * P[SIN, FC1],
            _Y1 * P[SIN, FS1],
            _Y2 * P[SINCOS, FS1],
            -_Y2 * P[SINCOS, FC1],
            _Y20 * (1.5 * (P[SIN2, F1] + P[SIN2, FC2]) - P[ONE, F1]),
            -0.5 * _Y2 * P[SIN2, FS2],
            _Y22 * (0.5 * (P[SIN2, F1] - P[SIN2, FC2]) - P[COS2, F1]),
        ],
        axis=0,
    )


def _check_coeffs(coeffs) -> np.ndarray:
    c = np.asarray(coeffs, dtype=np.float64)
    if c.shape != (9, 3) or not np.isfinite(c).all():
        raise ValueError(
            f"SH coefficients: expected a finite array of shape (9, 3) (sh9_project's "
            f"output), got shape {c.shape}"
        )
    return c


def sh9_irradiance(coeffs, normals) -> np.ndarray:
    """Irradiance E(n) = integral of L(w) max(0, n.w) dw from nine SH
    coefficients: (..., 3) in W/m^2.

    ``coeffs`` (9, 3) from :func:`sh9_project`; ``normals`` (..., 3) unit
    vectors in the map's local frame (for a map with ``to_world`` R, pass
    R^-1 n), pointing out of the surface. E(n) = sum_l A_l sum_m c_lm Y_lm(n)
    with A = (pi, 2 pi / 3, pi / 4) (:data:`SH_BAND_WEIGHTS`): unshadowed, and
    band-limited: the order-2 truncation of the clamped cosine rings
    (a single bright texel of power P gives P (1/4 + x/2 + 5/16 P2(x)),
    x = n.d: 17/16 P facing it and -19/480 P at x = -8/15, where the true
    irradiance is P max(0, x)). A diffuse surface's radiance is kd E / pi.

    >>> c = sh9_project(np.full((8, 16, 3), 1.0))
    >>> (sh9_irradiance(c, [0.0, 1.0, 0.0]) / np.pi).round(12).tolist()
    [1.0, 1.0, 1.0]
    """
    c = _check_coeffs(coeffs)
    Y = sh9_basis(normals)
    band = np.repeat(np.asarray(SH_BAND_WEIGHTS), [1, 3, 5])
    return np.einsum("...k,kc->...c", Y * band, c)


def sh9_irradiance_matrix(coeffs) -> np.ndarray:
    """The quadratic form of :func:`sh9_irradiance`: M (3, 4, 4), one per RGB
    channel, with E_c(n) = [x y z 1] M_c [x y z 1]^T (Ramamoorthi and Hanrahan
    2001, eq. 12; the form a renderer's kernel evaluates with a few dot products).

    >>> M = sh9_irradiance_matrix(sh9_project(np.full((8, 16, 3), 1.0)))
    >>> round(float(M[0, 3, 3] / np.pi), 12)
    1.0
    """
    c = _check_coeffs(coeffs)
    A0, A1, A2 = SH_BAND_WEIGHTS
    # R&H's c1 .. c5; an off-diagonal pair (i, j), (j, i) carries the cross term.
    k1 = A2 * _Y22  # x^2 - y^2 (c1 = 0.429043)
    k2 = A1 * _Y1 / 2.0  # linear, each half (c2 = 0.511664)
    k3 = 3.0 * A2 * _Y20  # z^2 (c3 = 0.743125)
    k4 = A0 * _Y00  # constant (c4 = 0.886227)
    k5 = A2 * _Y20  # constant part of Y20 (c5 = 0.247708)
    kxy = A2 * _Y2 / 2.0  # xy, yz, xz, each half (c1 again)
    M = np.zeros((3, 4, 4))
    L00, L1m1, L10, L11, L2m2, L2m1, L20, L21, L22 = c
    M[:, 0, 0] = k1 * L22
    M[:, 1, 1] = -k1 * L22
    M[:, 2, 2] = k3 * L20
    M[:, 3, 3] = k4 * L00 - k5 * L20
    M[:, 0, 1] = M[:, 1, 0] = kxy * L2m2
    M[:, 0, 2] = M[:, 2, 0] = kxy * L21
    M[:, 1, 2] = M[:, 2, 1] = kxy * L2m1
    M[:, 0, 3] = M[:, 3, 0] = k2 * L11
    M[:, 1, 3] = M[:, 3, 1] = k2 * L1m1
    M[:, 2, 3] = M[:, 3, 2] = k2 * L10
    return M


# --------------------------------------------------------------------------
# Phong-lobe prefiltering


def _band(
    total: np.ndarray,
    rows: np.ndarray,
    first: np.ndarray,
    cols: np.ndarray,
    weights: np.ndarray,
    period: int | None,
) -> None:
    """Add ``weights`` at (rows, cols) of a banded matrix stored as
    total[row, col - first[row]] (cols taken modulo ``period`` when given)."""
    offset = cols - first[rows]
    if period is not None:
        offset %= period
    keep = (offset >= 0) & (offset < total.shape[1])
    np.add.at(total, (rows[keep], offset[keep]), weights[keep])


def _tent_overlap_columns(W: int, Ws: int, n_gl: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Integrals over phi of (working tent K) x (map tent i), both periodic and
    texel-centred (nodes at 2 pi (K + 0.5) / Ws and 2 pi (i + 0.5) / W), as a
    band: (index (Ws, P) into the map's columns, weight (Ws, P)). Exact:
    Gauss-Legendre on the pieces between the merged nodes, where both are linear."""
    P = int(math.ceil(2.0 * W / Ws)) + 4
    first = np.floor((np.arange(Ws) - 0.5) * (W / Ws) - 0.5).astype(np.int64) - 1
    knots = np.unique(
        np.concatenate([(np.arange(W) + 0.5) / W, (np.arange(Ws) + 0.5) / Ws, [0.0, 1.0]])
    )
    x, wq = _gauss_legendre(n_gl)
    lo, span = knots[:-1, None], np.diff(knots)[:, None]
    u = (lo + span * (x + 1.0) / 2.0).ravel()  # in turns, [0, 1)
    q = (span * wq / 2.0).ravel() * (2.0 * math.pi)
    xs, xm = u * Ws - 0.5, u * W - 0.5
    k0, i0 = np.floor(xs).astype(np.int64), np.floor(xm).astype(np.int64)
    f, g = xs - k0, xm - i0
    total = np.zeros((Ws, P))
    for dk, wk in ((0, 1.0 - f), (1, f)):
        for di, wi in ((0, 1.0 - g), (1, g)):
            _band(total, (k0 + dk) % Ws, first, i0 + di, q * wk * wi, W)
    index = (first[:, None] + np.arange(P)[None, :]) % W
    return index, total


def _tent_overlap_rows(H: int, Hs: int, n_gl: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Integrals over theta of (working row tent t) x (map row tent j) x sin(theta),
    nodes at pi t / (Hs - 1) and pi j / (H - 1), as a band: (index (Hs, P),
    weight (Hs, P)). Exact (Gauss-Legendre between the merged nodes)."""
    a, b = math.pi / (H - 1), math.pi / (Hs - 1)
    P = int(math.ceil(2.0 * b / a)) + 4
    first = np.floor(np.arange(Hs) * (b / a) - b / a).astype(np.int64) - 1
    knots = np.unique(np.concatenate([np.arange(H) * a, np.arange(Hs) * b, [0.0, math.pi]]))
    knots = knots[(knots >= 0.0) & (knots <= math.pi)]
    x, wq = _gauss_legendre(n_gl)
    lo, span = knots[:-1, None], np.diff(knots)[:, None]
    th = (lo + span * (x + 1.0) / 2.0).ravel()
    q = (span * wq / 2.0).ravel() * np.sin(th)
    ys, ym = th / b, th / a
    t0 = np.minimum(np.floor(ys).astype(np.int64), Hs - 2)
    j0 = np.minimum(np.floor(ym).astype(np.int64), H - 2)
    f, g = ys - t0, ym - j0
    total = np.zeros((Hs, P))
    for dt, wt in ((0, 1.0 - f), (1, f)):
        for dj, wj in ((0, 1.0 - g), (1, g)):
            _band(total, t0 + dt, first, j0 + dj, q * wt * wj, None)
    index = np.clip(first[:, None] + np.arange(P)[None, :], 0, H - 1)
    return index, total


def _working_grid(n: float, w_out: int) -> tuple[int, int]:
    """Rows and columns of the working grid for exponent n (see the constants):
    node spacing at most s in theta and, at the equator, in phi."""
    width = 1.0 / math.sqrt(max(n, 1.0))
    s = min(width / PREFILTER_TEXELS_PER_WIDTH, PREFILTER_MAX_SPACING)
    Hs = min(int(math.ceil(math.pi / s)) + 1, PREFILTER_MAX_ROWS)
    m = max(1, int(math.ceil(2.0 * (Hs - 1) / w_out)))
    return Hs, m * w_out


def _lobe(dot: np.ndarray, n: float, cutoff: float = 0.0) -> np.ndarray:
    """max(0, dot)^n, 0 where dot <= 0 (also for n = 0); also 0 where dot <= cutoff."""
    pos = dot > cutoff
    out = np.zeros_like(dot)
    out[pos] = dot[pos] ** n
    return out


def _check_exponents(exponents) -> np.ndarray:
    try:
        e = np.atleast_1d(np.asarray(exponents, dtype=np.float64))
    except (TypeError, ValueError):
        raise ValueError(f"Phong exponents: expected numbers, got {exponents!r}") from None
    if e.ndim != 1 or e.size == 0 or not np.isfinite(e).all() or (e < 0).any():
        raise ValueError(
            f"Phong exponents: expected a non-empty 1-D list of finite numbers >= 0, got {exponents!r}"
        )
    return e


def prefilter_phong(L, exponents, out_shape=(64, 128)) -> np.ndarray:
    """Phong-lobe prefiltered maps over the reflection direction: (E, h, w, 3).

    For each exponent n (Phong's shininess) a lat-long map, in Mitsuba's
    convention (nodes at u = (i + 0.5) / w, v = j / (h - 1); read it with
    :func:`sample_prefiltered`), of

        S_n(r) = (n + 1) / (2 pi) * integral of L(w) max(0, r.w)^n dw,

    r a unit direction in the map's local frame, pointing from the surface
    toward the sky (the mirror of the view direction, r = 2 (n.v) n - v). The
    lobe integrates to 1 over the sphere, so S_n is a radiance (W/(m^2 sr)):
    a constant map gives the constant back (exactly: the discrete lobe is
    normalised per output row).

    How a renderer uses it (unshadowed, as games do): every direction w of
    the map acts as a directional light of irradiance L(w) dw, and r_l.v =
    r.w by the mirror symmetry, so

    * classic Phong, ks (r_l.v)^n I_i with I_i = E0 / pi, becomes
      ks / pi * integral of L max(0, r.w)^n dw = ks * 2 / (n + 1) * S_n(r);
    * the normalized lobe ks' (n + 2) / (2 pi) (r_l.v)^n times the cosine
      n.w at the surface becomes ks' (n + 2) / (n + 1) * S_n(r) when that
      cosine is dropped (for a narrow lobe it is about n.r = n.v; multiplying
      by it is the first-order correction). Both drop the n.l > 0 cut-off and
      shadowing.

    ``exponents``: Phong exponents n >= 0, in the order of the output maps.
    ``out_shape``: (h, w) of each output map (h >= 3, w >= 2).

    Method (docs/design.md#environment-maps): for each n the map is
    projected onto a working lat-long grid of the same convention, node
    spacing s = min(w_n / 5, pi / 96) (w_n = 1 / sqrt(n) the lobe's width;
    at most 1024 rows; columns a multiple of w): each working node gets the
    exact integral of Mitsuba's bilinear radiance against its tent, which
    keeps the power and the first moments, so a point source lands on the
    grid as the bilinear blend of its neighbours and the error is second
    order in s / w_n. Each output row is then a circular correlation over phi
    (FFT) of the working rows with the lobe at the nodes, divided by the same
    sum for a constant map, skipping rows where the lobe is below 1e-6 of its
    peak everywhere.

    Error against brute-force quadrature of the same map, at the output
    nodes, for 1 <= n <= 1000 (``tests/shading/test_environment.py``;
    ``benchmarks/bench_environment.py --accuracy`` on 1024 x 512 at 128 x 64):

    * a point source (one bright texel), the worst case: at most 1 % of the
      largest S_n, the bilinear blend of the lobe's peak between nodes
      (2 (s / w_n)^2 / 8 = 1 %); measured 0.75 %;
    * a small disc: at most 0.5 % of the largest S_n, up to 2-3 % of the
      local value on the flanks of its lobe;
    * smooth maps: at most 0.03 % of the local value;
    * a constant map: returned to 1e-10 (FFT rounding).

    Above n = 4200 the 1024-row cap makes the lobe narrower than 5 nodes and
    S_n tends to a bilinear interpolation of L. Reading the output between
    its nodes adds the output's own interpolation error
    (:func:`sample_prefiltered`): at 128 x 64 the nodes are 0.05 rad apart,
    wider than the n = 1000 lobe (0.03 rad), so a sun's highlight is blurred
    and its peak lowered there by the lookup, not by the convolution.

    >>> S = prefilter_phong(np.full((8, 16, 3), 0.5), [1.0, 100.0], out_shape=(5, 8))
    >>> S.shape, bool(np.allclose(S, 0.5, rtol=1e-12))
    ((2, 5, 8, 3), True)
    """
    L = check_environment_map(L)
    e = _check_exponents(exponents)
    try:
        h, w = (int(x) for x in out_shape)
    except (TypeError, ValueError):
        raise ValueError(f"out_shape: expected (h, w) integers, got {out_shape!r}") from None
    h, w = _check_size(h, w, "out_shape")
    H, W = L.shape[:2]
    theta_out = np.arange(h) * (math.pi / (h - 1))
    out = np.empty((e.size, h, w, 3))
    cache: dict = {}
    for index, n in enumerate(e):
        Hs, Ws = _working_grid(float(n), w)
        if Hs not in cache:
            # Rows first (the working grid has fewer rows than the map for all
            # but the sharpest lobes), then the columns of those rows.
            ri, rw = _tent_overlap_rows(H, Hs)
            cache[Hs] = sum(L[ri[:, p]] * rw[:, p, None, None] for p in range(ri.shape[1]))
        if (Hs, Ws) not in cache:
            ci, cw = _tent_overlap_columns(W, Ws)
            rows_of_map = cache[Hs]
            energy = sum(
                rows_of_map[:, ci[:, p]] * cw[None, :, p, None] for p in range(ci.shape[1])
            )
            # energy[t, K] = integral of L(w) tent_tK(w) dw (W/m^2); the working
            # nodes' solid angles are those of a (Hs, Ws) map.
            # Channels first: the per-row products below then run over contiguous rows.
            spectrum = np.ascontiguousarray(np.fft.rfft(energy, axis=1).transpose(2, 0, 1))
            cache[(Hs, Ws)] = spectrum, _row_weights(Hs) * (2.0 * math.pi / Ws)
        spectrum, omega = cache[(Hs, Ws)]
        theta_s = np.arange(Hs) * (math.pi / (Hs - 1))
        m = Ws // w
        # Offsets from an output column's centre to the working columns' centres.
        cos_dphi = np.cos(2.0 * math.pi * (np.arange(Ws) + 0.5 - m / 2.0) / Ws)
        cutoff = PREFILTER_LOBE_CUTOFF ** (1.0 / n) if n > 0 else 0.0
        reach = math.acos(min(cutoff, 1.0))
        # Output rows j and h - 1 - j mirror each other about the equator, and
        # so do the working rows: the mirrored row's kernel is this one's rows
        # reversed (cos(pi - a) = -cos a), so each kernel serves both.
        for j in range((h + 1) // 2):
            tj = theta_out[j]
            near = np.nonzero(np.abs(theta_s - tj) <= reach)[0]
            r0, r1 = int(near[0]), int(near[-1]) + 1  # a contiguous band of rows
            dot = (
                math.cos(tj) * np.cos(theta_s[r0:r1])[:, None]
                + math.sin(tj) * np.sin(theta_s[r0:r1])[:, None] * cos_dphi[None, :]
            )
            kernel = _lobe(dot, float(n), cutoff)
            weight = kernel.sum(1)
            conj = np.conj(np.fft.rfft(kernel, axis=1))
            corr = (conj[None] * spectrum[:, r0:r1]).sum(1)  # (3, Ws // 2 + 1)
            out[index, j] = np.fft.irfft(corr, n=Ws)[:, ::m].T / (weight @ omega[r0:r1])
            mirror = h - 1 - j
            if mirror != j:
                m0, m1 = Hs - r1, Hs - r0
                corr = (conj[None, ::-1] * spectrum[:, m0:m1]).sum(1)
                norm = weight[::-1] @ omega[m0:m1]
                out[index, mirror] = np.fft.irfft(corr, n=Ws)[:, ::m].T / norm
    return out


def sample_prefiltered(maps, exponent_index, directions) -> np.ndarray:
    """Look up prefiltered maps at reflection directions: (..., 3), W/(m^2 sr).

    ``maps`` (E, h, w, 3) from :func:`prefilter_phong`; ``exponent_index``:
    which map, an int or an integer array broadcasting against
    ``directions.shape[:-1]``; ``directions`` (..., 3): unit reflection
    directions r (map's local frame, from the surface toward the sky).
    Bilinear in (u, v) exactly as Mitsuba's ``envmap`` reads its map (periodic
    in u, clamped in v).

    >>> S = prefilter_phong(np.full((8, 16, 3), 2.0), [10.0], out_shape=(5, 8))
    >>> sample_prefiltered(S, 0, [0.6, 0.0, 0.8]).round(12).tolist()
    [2.0, 2.0, 2.0]
    """
    M = np.asarray(maps, dtype=np.float64)
    if M.ndim != 4 or M.shape[3] != 3 or M.shape[1] < MIN_ROWS or M.shape[2] < MIN_COLUMNS:
        raise ValueError(
            f"prefiltered maps: expected shape (E, h, w, 3) with h >= {MIN_ROWS}, w >= "
            f"{MIN_COLUMNS} (prefilter_phong's output), got {M.shape}"
        )
    d = _check_directions(directions, "directions")
    idx = np.asarray(exponent_index)
    if not np.issubdtype(idx.dtype, np.integer) or (idx < 0).any() or (idx >= M.shape[0]).any():
        raise ValueError(
            f"exponent_index: expected integers in [0, {M.shape[0]}) (one per prefiltered map), "
            f"got {exponent_index!r}"
        )
    uv = direction_to_uv(d)
    idx = np.broadcast_to(idx, d.shape[:-1])
    if idx.ndim == 0:
        return _bilinear(M[int(idx)], uv)
    h, w = M.shape[1:3]
    x = (uv[..., 0] - np.floor(uv[..., 0])) * w - 0.5
    y = np.clip(uv[..., 1], 0.0, 1.0) * (h - 1)
    x0 = np.floor(x)
    fx = (x - x0)[..., None]
    i0 = x0.astype(np.int64) % w
    i1 = (i0 + 1) % w
    j0 = np.minimum(np.floor(y).astype(np.int64), h - 2)
    fy = (y - j0)[..., None]
    top = M[idx, j0, i0] * (1.0 - fx) + M[idx, j0, i1] * fx
    bottom = M[idx, j0 + 1, i0] * (1.0 - fx) + M[idx, j0 + 1, i1] * fx
    return top * (1.0 - fy) + bottom * fy


# --------------------------------------------------------------------------
# Median cut


class MedianCutLights(NamedTuple):
    """N directional lights standing for a map (:func:`median_cut`).

    ``directions`` (N, 3): unit vectors from the surface toward each light (the
    scene file's directional ``direction``, its direction of travel, is the
    negative); ``irradiance`` (N, 3): RGB E0 in W/m^2 that each delivers on a
    surface facing it (the integral of L dw over its region).
    """

    directions: np.ndarray
    irradiance: np.ndarray


def _luminance(L: np.ndarray) -> np.ndarray:
    return L @ np.asarray(LUMINANCE_WEIGHTS)


def median_cut(L, n_lights: int = 16) -> MedianCutLights:
    """The map as ``n_lights`` directional lights, Debevec's median cut (2005).

    Regions are rectangles of texel nodes. A region is split along its longer
    angular side (rows: count x pi / (H - 1); columns: count x 2 pi / W x
    sin(theta) at its middle row; rows when equal), at the energy median (the
    cut whose two sides' energies are closest, the first of equals), energy
    being luminance (``compare.colorimetry.LUMINANCE_WEIGHTS``) times the
    node's solid angle (:func:`texel_solid_angles`). A side one node thick is
    not cut; a single node is never split. Splitting goes level by level:
    while at least as many lights are still missing as there are regions,
    every region is split (so a power of two gives Debevec's tree); then the
    most energetic regions are split, one each, until there are ``n_lights``
    (so any N >= 1 works).

    Each light sits at its region's energy centroid as a direction (the
    normalised luminance-energy-weighted mean of the node directions; the
    region's middle if that mean vanishes) and carries the region's
    integral of L dw, so the lights' irradiance sums to the map's power
    (:func:`environment_power`) to float rounding. Lights come sorted by
    decreasing luminance of their irradiance (equals keep region order), and
    the output depends on nothing but the map.

    >>> L = np.zeros((9, 16, 3)); L[4, 3] = 10.0
    >>> lights = median_cut(L, 4)
    >>> bool(np.allclose(lights.directions[0], texel_directions(9, 16)[4, 3]))
    True
    """
    L = check_environment_map(L)
    H, W = L.shape[:2]
    if isinstance(n_lights, bool) or not isinstance(n_lights, (int, np.integer)) or n_lights < 1:
        raise ValueError(f"n_lights: expected an integer >= 1, got {n_lights!r}")
    if n_lights > H * W:
        raise ValueError(
            f"n_lights: at most one light per texel ({H * W} for this map), got {n_lights}"
        )
    omega = texel_solid_angles(H, W)
    energy = _luminance(L) * omega  # (H, W), luminance W/m^2 per node
    dirs = texel_directions(H, W)
    a = math.pi / (H - 1)
    D = 2.0 * math.pi / W
    # Summed-area table: energy of any rectangle in O(1).
    sat = np.zeros((H + 1, W + 1))
    sat[1:, 1:] = energy.cumsum(0).cumsum(1)

    def region_energy(r):
        j0, j1, i0, i1 = r
        return sat[j1, i1] - sat[j0, i1] - sat[j1, i0] + sat[j0, i0]

    def split(r):
        j0, j1, i0, i1 = r
        rows, cols = j1 - j0, i1 - i0
        middle = 0.5 * (j0 + j1 - 1) * a
        height, width = rows * a, cols * D * math.sin(middle)
        if rows > 1 and (height >= width or cols == 1):
            profile = energy[j0:j1, i0:i1].sum(1)
        elif cols > 1:
            profile = energy[j0:j1, i0:i1].sum(0)
        else:
            return None
        along_rows = rows > 1 and (height >= width or cols == 1)
        total = profile.sum()
        count = profile.size
        if total > 0:
            before = np.cumsum(profile)[:-1]  # energy on the first side of cut c = 1 .. count - 1
            c = int(np.argmin(np.abs(2.0 * before - total))) + 1
        else:
            c = count // 2
        if along_rows:
            return (j0, j0 + c, i0, i1), (j0 + c, j1, i0, i1)
        return (j0, j1, i0, i0 + c), (j0, j1, i0 + c, i1)

    regions = [(0, H, 0, W)]
    while len(regions) < n_lights:
        splittable = [k for k, r in enumerate(regions) if r[1] - r[0] > 1 or r[3] - r[2] > 1]
        missing = n_lights - len(regions)
        if missing < len(splittable):
            by_energy = sorted(splittable, key=lambda k: -region_energy(regions[k]))
            chosen = set(by_energy[:missing])
        else:
            chosen = set(splittable)
        new = []
        for k, r in enumerate(regions):
            new.extend(split(r) if k in chosen else (r,))
        regions = new

    directions = np.empty((n_lights, 3))
    irradiance = np.empty((n_lights, 3))
    for k, (j0, j1, i0, i1) in enumerate(regions):
        e = energy[j0:j1, i0:i1]
        irradiance[k] = np.einsum("jic,ji->c", L[j0:j1, i0:i1], omega[j0:j1, i0:i1])
        mean = np.einsum("ji,jid->d", e, dirs[j0:j1, i0:i1])
        size = np.linalg.norm(mean)
        if size > 1e-12 * max(e.sum(), 1e-300):
            directions[k] = mean / size
        else:
            u = 0.5 * (i0 + i1) / W
            v = 0.5 * (j0 + j1 - 1) / (H - 1)
            directions[k] = uv_to_direction([u, v])
    order = np.argsort(-_luminance(irradiance), kind="stable")
    return MedianCutLights(directions[order], irradiance[order])
