"""The Phong / Blinn-Phong illumination model as small pure functions.

Every function here runs unchanged on two kinds of input:

* **numpy** (and Python floats): vectors are arrays of shape ``(..., 3)``,
  the last axis holding x, y, z.  Dot products are taken over the last axis
  *with the axis kept*, shape ``(..., 1)``, so that they broadcast against RGB
  coefficients of shape ``(3,)`` or ``(..., 3)``; a scalar-per-point argument
  you pass yourself (``cos_theta``, ``r_dot_v``, ``distance``) should have that
  ``(..., 1)`` shape when it meets an RGB array.  Computation is in float64.
* **Dr.Jit** (``mi.Vector3f``, ``mi.Color3f``, ``mi.Float``, inside a
  renderer's kernel): vectors are ``mi.Vector3f`` (3 x N), dot products are
  ``mi.Float`` (N), RGB coefficients ``mi.Color3f`` or Python floats; nothing
  is evaluated, the operations are traced into the caller's kernel.

Dispatch is by type: if any argument is a Dr.Jit array the Dr.Jit operations
(``dr.dot``, ``dr.select``, ``dr.power`` ...) are used, otherwise numpy's.  The
two are not mixed in one call.  This module never imports Dr.Jit itself (so
importing it does not start Mitsuba, see :mod:`compare.backend`): a Dr.Jit
array can only exist once ``drjit`` is in ``sys.modules``.

Conventions (docs/design.md#radiometric-conventions):

* All direction vectors are unit length and point **away** from the surface
  point: ``l`` toward the light, ``v`` toward the eye, ``n`` the unit shading
  normal.  All in one common frame (world or local, the caller's choice).
* Negative dot products clamp to 0.  ``x^n`` of a clamped dot is 0 wherever
  the dot is <= 0, also for ``n = 0`` (no ``0^0 = 1``).
* Units: point-light intensity I in W/sr, irradiance E in W/m^2, radiance L
  in W/(m^2 sr), BRDFs in 1/sr; k-coefficients and cosines are dimensionless.
  Phong's light term I_i = I / (pi r^2) (point) or E0 / pi (directional) has
  units of radiance, so ``I_i * kd * (n.l)`` is a radiance and equals the
  Lambertian ``kd / pi * E``.

References
----------
B. T. Phong, "Illumination for computer generated pictures", CACM 18(6), 1975.
J. F. Blinn, "Models of light reflection for computer synthesized pictures",
SIGGRAPH 1977.
E. P. Lafortune, Y. D. Willems, "Using the modified Phong reflectance model
for physically based rendering", Tech. Rep. CW197, KU Leuven, 1994.
"""

from __future__ import annotations

import math
import sys

import numpy as np

__all__ = [
    "reflect",
    "refract",
    "halfway",
    "lambert",
    "lambert_brdf",
    "phong_specular",
    "blinn_specular",
    "normalized_phong_lobe",
    "normalized_phong_brdf",
    "ambient",
    "classic_phong",
    "blinn_phong",
    "point_light_term",
    "attenuated_light_term",
    "attenuated_irradiance",
    "spot_falloff_mitsuba",
    "spot_falloff_opengl",
    "directional_light_term",
    "point_irradiance",
    "directional_irradiance",
    "emitter_lobe",
    "check_normalized_coefficients",
    "directional_albedo",
    "FAULTY_LOBES",
]

INV_PI = 1.0 / math.pi
INV_TWO_PI = 0.5 / math.pi


# --------------------------------------------------------------------------
# The handful of operations everything below is written with
# --------------------------------------------------------------------------


def _drjit(*xs):
    """The ``drjit`` module if any of ``xs`` is a Dr.Jit array, else None."""
    dr = sys.modules.get("drjit")
    if dr is not None and any(dr.is_array_v(x) for x in xs):
        return dr
    return None


def _np(x):
    return np.asarray(x, dtype=np.float64)


def _dot(dr, a, b):
    """a.b: ``mi.Float`` (Dr.Jit) or shape ``(..., 1)`` (numpy)."""
    if dr is not None:
        return dr.dot(a, b)
    return np.sum(_np(a) * _np(b), axis=-1, keepdims=True)


def _max0(dr, x):
    return dr.maximum(x, 0.0) if dr is not None else np.maximum(x, 0.0)


def _select(dr, cond, a, b):
    return dr.select(cond, a, b) if dr is not None else np.where(cond, a, b)


def _sqrt(dr, x):
    return dr.sqrt(x) if dr is not None else np.sqrt(x)


def _clamped_power(dr, x, e):
    """max(0, x)^e, exactly 0 where x <= 0 (Dr.Jit's power(0, 0) is NaN)."""
    if dr is not None:
        return dr.select(x > 0.0, dr.power(dr.maximum(x, 0.0), e), 0.0)
    x = _np(x)
    return np.where(x > 0.0, np.power(np.maximum(x, 0.0), e), 0.0)


# --------------------------------------------------------------------------
# Geometry
# --------------------------------------------------------------------------


def reflect(l, n):
    """Mirror direction of ``l`` about ``n``: r = 2 (n.l) n - l.

    No clamping: for l below the horizon r lies below it too.

    Parameters
    ----------
    l : array_like, shape (..., 3), or mi.Vector3f
        Unit direction toward the light, pointing away from the surface.
    n : array_like, shape (..., 3), or mi.Vector3f
        Unit shading normal.

    Returns
    -------
    numpy.ndarray, shape (..., 3), or mi.Vector3f
        The unit vector r, pointing away from the surface when n.l > 0.

    Examples
    --------
    With n = +z and l = (0.6, 0, 0.8): n.l = 0.8, r = 1.6 n - l = (-0.6, 0, 0.8).

    >>> reflect([0.6, 0.0, 0.8], [0.0, 0.0, 1.0]).tolist()
    [-0.6, 0.0, 0.8]

    Below the horizon (n.l = -0.8) the mirror direction is below it too,
    r = -1.6 n - l = (-0.6, 0, -0.8):

    >>> float(reflect([0.6, 0.0, -0.8], [0.0, 0.0, 1.0])[2])
    -0.8
    """
    dr = _drjit(l, n)
    if dr is None:
        l, n = _np(l), _np(n)
    return 2.0 * _dot(dr, n, l) * n - l


def refract(d, n, ior):
    """Whitted's transmitted direction of a ray crossing a surface (Snell's law, no Fresnel).

    With n_f the normal turned against d, cos_i = -d.n_f and
    k = 1 - eta^2 (1 - cos_i^2): t = eta d + (eta cos_i - sqrt(k)) n_f, or,
    where k < 0 (total internal reflection), the mirror direction d + 2 cos_i n_f.

    Parameters
    ----------
    d : array_like, shape (..., 3), or mi.Vector3f
        Unit direction the ray travels (toward the surface, unlike ``l`` and ``v``).
    n : array_like, shape (..., 3), or mi.Vector3f
        Unit normal of the surface's front face (either side of ``d``); the
        ray enters when d.n < 0 and leaves when d.n > 0.
    ior : float or array
        The surface's index of refraction relative to the front side;
        eta = 1 / ior entering, ior leaving.

    Returns
    -------
    t : numpy.ndarray, shape (..., 3), or mi.Vector3f
        The unit direction after the surface.
    tir : numpy.ndarray of bool, shape (...), or mi.Bool
        Whether it was total internal reflection.

    Examples
    --------
    Entering glass (ior 1.5) at 30 degrees: sin(theta_t) = sin(30) / 1.5 = 1/3,
    the tangential component of t.

    >>> d = [math.sin(math.radians(30)), 0.0, -math.cos(math.radians(30))]
    >>> t, tir = refract(d, [0.0, 0.0, 1.0], 1.5)
    >>> round(float(t[0]), 6), bool(tir)
    (0.333333, False)

    Leaving it at 60 degrees: k = 1 - 1.5^2 (1 - 0.5^2) = -0.6875 < 0, so the
    ray is mirrored back inside, d + 2 cos_i n_f = (0.866, 0, -0.5).

    >>> d = [math.sin(math.radians(60)), 0.0, 0.5]
    >>> t, tir = refract(d, [0.0, 0.0, 1.0], 1.5)
    >>> [round(float(x), 4) for x in t], bool(tir)
    ([0.866, 0.0, -0.5], True)
    """
    dr = _drjit(d, n)
    if dr is None:
        d, n = _np(d), _np(n)
    d_dot_n = _dot(dr, d, n)
    entering = d_dot_n < 0.0
    n_f = _select(dr, entering, n, -n)
    eta = _select(dr, entering, 1.0 / ior, ior * 1.0)
    cos_i = -_dot(dr, d, n_f)
    k = 1.0 - eta * eta * (1.0 - cos_i * cos_i)
    tir = k < 0.0
    t = eta * d + (eta * cos_i - _sqrt(dr, _max0(dr, k))) * n_f
    mirror = d + 2.0 * cos_i * n_f
    if dr is None:
        return np.where(tir, mirror, t), tir[..., 0]
    return dr.select(tir, mirror, t), tir


def halfway(l, v):
    """Blinn's half vector h = (l + v) / |l + v|.

    Parameters
    ----------
    l, v : array_like, shape (..., 3), or mi.Vector3f
        Unit directions toward the light and toward the eye, both pointing
        away from the surface.

    Returns
    -------
    numpy.ndarray, shape (..., 3), or mi.Vector3f
        The unit vector h; where l = -v (|l + v| = 0) the zero vector, so
        that n.h = 0 there and no highlight results.

    Examples
    --------
    l = (0.6, 0, 0.8) and its mirror image v = (-0.6, 0, 0.8): l + v = (0, 0, 1.6).

    >>> halfway([0.6, 0.0, 0.8], [-0.6, 0.0, 0.8]).tolist()
    [0.0, 0.0, 1.0]
    >>> halfway([1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]).tolist()
    [0.0, 0.0, 0.0]
    """
    dr = _drjit(l, v)
    if dr is None:
        l, v = _np(l), _np(v)
    s = l + v
    length = _sqrt(dr, _dot(dr, s, s))
    if dr is not None:
        return dr.select(length > 0.0, s / dr.maximum(length, 1e-30), 0.0)
    return np.divide(s, length, out=np.zeros(np.broadcast(s, length).shape), where=length > 0.0)


# --------------------------------------------------------------------------
# Terms
# --------------------------------------------------------------------------


def lambert(kd, cos_theta):
    """Classic diffuse factor kd max(0, cos_theta) (dimensionless).

    Multiplied by Phong's light term I_i (W/(m^2 sr)) it is the reflected
    radiance, equal to ``lambert_brdf(kd) * E``.

    Parameters
    ----------
    kd : float or RGB array
        Diffuse coefficient, 0..1.
    cos_theta : float or array, one value per point
        n.l, clamped to 0.

    Returns
    -------
    float or array
        kd max(0, n.l).

    Examples
    --------
    >>> float(lambert(0.5, 0.8))
    0.4
    >>> float(lambert(0.5, -0.3))
    0.0
    """
    dr = _drjit(kd, cos_theta)
    return kd * _max0(dr, cos_theta)


def lambert_brdf(kd):
    """Lambertian BRDF kd / pi (1/sr): L = kd / pi * E, E in W/m^2.

    Parameters
    ----------
    kd : float or RGB array
        Diffuse albedo, 0..1.

    Returns
    -------
    float or array
        kd / pi, in 1/sr.

    Examples
    --------
    >>> lambert_brdf(math.pi)
    1.0
    >>> round(lambert_brdf(0.5), 6)
    0.159155
    """
    return kd * INV_PI


def phong_specular(ks, r_dot_v, shininess):
    """Phong's specular factor ks max(0, r.v)^n (dimensionless).

    Parameters
    ----------
    ks : float or RGB array
        Specular coefficient, 0..1.
    r_dot_v : float or array, one value per point
        Cosine between the mirror direction r = reflect(l, n) and v; the
        factor is 0 wherever r.v <= 0, also for n = 0 (no 0^0 = 1).
    shininess : float >= 0
        Phong exponent n.

    Returns
    -------
    float or array
        ks max(0, r.v)^n.

    Examples
    --------
    0.5 * 0.5^2 = 0.125; nothing where r.v <= 0, whatever the exponent:

    >>> float(phong_specular(0.5, 0.5, 2.0))
    0.125
    >>> float(phong_specular(0.5, -0.5, 2.0)), float(phong_specular(1.0, 0.0, 0.0))
    (0.0, 0.0)
    """
    dr = _drjit(ks, r_dot_v, shininess)
    return ks * _clamped_power(dr, r_dot_v, shininess)


def blinn_specular(ks, n_dot_h, shininess):
    """Blinn's specular factor ks max(0, n.h)^n (dimensionless).

    Parameters
    ----------
    ks : float or RGB array
        Specular coefficient, 0..1.
    n_dot_h : float or array, one value per point
        Cosine between the normal and h = halfway(l, v); 0 wherever n.h <= 0.
    shininess : float >= 0
        Blinn exponent n.

    Returns
    -------
    float or array
        ks max(0, n.h)^n, as :func:`phong_specular`.

    Examples
    --------
    0.4 * 0.5^3 = 0.05:

    >>> float(blinn_specular(0.4, 0.5, 3.0))
    0.05
    """
    return phong_specular(ks, n_dot_h, shininess)


def normalized_phong_lobe(ks, r_dot_v, shininess):
    """Energy-normalized Phong lobe ks (n + 2) / (2 pi) max(0, r.v)^n (1/sr).

    The specular half of :func:`normalized_phong_brdf`; its cosine-weighted
    integral is ks at normal incidence and less elsewhere.

    Parameters
    ----------
    ks : float or RGB array
        Specular coefficient, 0..1.
    r_dot_v : float or array, one value per point
        Cosine between r = reflect(l, n) and v; 0 wherever r.v <= 0.
    shininess : float >= 0
        Phong exponent n.

    Returns
    -------
    float or array
        The lobe's value in 1/sr.

    Examples
    --------
    At the mirror direction (r.v = 1) with n = 2: (2 + 2) / (2 pi) = 2 / pi.

    >>> round(float(normalized_phong_lobe(1.0, 1.0, 2.0)), 6)
    0.63662
    """
    dr = _drjit(ks, r_dot_v, shininess)
    return ks * ((shininess + 2.0) * INV_TWO_PI) * _clamped_power(dr, r_dot_v, shininess)


def normalized_phong_brdf(kd, ks, shininess, n, l, v, *, diffuse_brdf=None, specular_lobe=None):
    """Modified Phong BRDF (Lafortune & Willems 1994), in 1/sr.

        f = kd / pi + ks (n + 2) / (2 pi) max(0, r.v)^n,  r = 2 (n.l) n - l

    The reflected radiance is ``f * E`` with E = I max(0, n.l) / r^2.

    Parameters
    ----------
    kd, ks : float or RGB array ((3,), (..., 3), mi.Color3f)
        Coefficients, kd + ks <= 1 per channel for energy conservation
        (see :func:`check_normalized_coefficients`).
    shininess : float >= 0
        Phong exponent n.
    n, l, v : array_like, shape (..., 3), or mi.Vector3f
        Unit vectors pointing away from the surface: normal, toward the
        light, toward the eye.
    diffuse_brdf : callable, optional
        The diffuse half's function (default :func:`lambert_brdf`;
        :mod:`compare.shading.model` passes its own).
    specular_lobe : callable, optional
        The specular half's function ``(ks, r_dot_v, shininess, n_dot_l)``
        in 1/sr (default: :func:`normalized_phong_lobe`, which does not use
        n.l; :mod:`compare.shading.model` passes its own, and the deliberate
        faults of :data:`FAULTY_LOBES` take this route).

    Returns
    -------
    numpy.ndarray, shape (..., 1) or (..., 3), or mi.Color3f
        f in 1/sr, one-sided: 0 where n.l <= 0 or n.v <= 0.

    Examples
    --------
    The eye at the light's mirror direction (r.v = 1), kd = ks = 0.5, n = 10:
    f = 0.5 / pi + 0.5 * 12 / (2 pi) = 3.5 / pi = 1.114085.

    >>> z = np.array([0.0, 0.0, 1.0])
    >>> l, v = np.array([0.6, 0.0, 0.8]), np.array([-0.6, 0.0, 0.8])
    >>> np.round(normalized_phong_brdf(0.5, 0.5, 10.0, z, l, v), 6).tolist()
    [1.114085]

    The eye below the surface sees nothing (a signed zero, 0 (n.l) (n.v)):

    >>> bool(normalized_phong_brdf(0.5, 0.5, 10.0, z, l, -v)[0] == 0.0)
    True
    """
    dr = _drjit(kd, ks, shininess, n, l, v)
    n_dot_l = _dot(dr, n, l)
    n_dot_v = _dot(dr, n, v)
    r_dot_v = _dot(dr, reflect(l, n), v)
    if specular_lobe is None:
        lobe = normalized_phong_lobe(ks, r_dot_v, shininess)
    else:
        lobe = specular_lobe(ks, r_dot_v, shininess, n_dot_l)
    f = (diffuse_brdf or lambert_brdf)(kd) + lobe
    # Below either horizon f is 0; 0 * (n.l) (n.v) rather than 0 so that a NaN
    # direction gives NaN, not a fake finite 0 (the cosines of unit vectors are finite).
    return _select(dr, (n_dot_l > 0.0) & (n_dot_v > 0.0), f, 0.0 * n_dot_l * n_dot_v)


def ambient(ia, ka):
    """Ambient radiance Ia ka, in W/(m^2 sr).

    Parameters
    ----------
    ia : float or RGB array
        Ambient intensity Ia, W/(m^2 sr).
    ka : float or RGB array
        Ambient coefficient, 0..1 (the project defaults it to kd).

    Returns
    -------
    float or array
        Ia ka, W/(m^2 sr).

    Examples
    --------
    >>> ambient(0.1, 0.5)
    0.05
    >>> ambient(np.array([0.2, 0.2, 0.2]), np.array([1.0, 0.5, 0.0])).tolist()
    [0.2, 0.1, 0.0]
    """
    return ia * ka


def _classic(kd, ks, shininess, n, l, v, light_term, blinn, diffuse=None):
    dr = _drjit(kd, ks, shininess, n, l, v, light_term)
    n_dot_l = _dot(dr, n, l)
    if blinn:
        spec_cos = _dot(dr, n, halfway(l, v))
    else:
        spec_cos = _dot(dr, reflect(l, n), v)
    spec = _select(dr, n_dot_l > 0.0, phong_specular(ks, spec_cos, shininess), 0.0)
    return light_term * ((diffuse or lambert)(kd, n_dot_l) + spec)


def classic_phong(kd, ks, shininess, n, l, v, light_term, *, diffuse=None):
    """Radiance from one light in the classic Phong model, W/(m^2 sr).

        L_i = I_i [kd max(0, n.l) + ks max(0, r.v)^n],  r = reflect(l, n)

    with no specular term where n.l <= 0. Shadowing is the caller's business.
    Not energy-conserving, and not one-sided in v: add :func:`ambient` and
    sum over lights for the full model.

    Parameters
    ----------
    kd, ks : float or RGB array
        Diffuse and specular coefficients.
    shininess : float >= 0
        Phong exponent n.
    n, l, v : array_like, shape (..., 3), or mi.Vector3f
        Unit vectors pointing away from the surface: normal, toward the
        light, toward the eye.
    light_term : float or array
        I_i (W/(m^2 sr), RGB or one value per point):
        :func:`point_light_term` or :func:`directional_light_term`.
    diffuse : callable, optional
        The diffuse factor's function (default :func:`lambert`;
        :mod:`compare.shading.model` passes its own).

    Returns
    -------
    numpy.ndarray, shape (..., 1) or (..., 3), or mi.Color3f
        L_i in W/(m^2 sr).

    Examples
    --------
    n = +z, l = (0.6, 0, 0.8) (n.l = 0.8), the eye overhead: r = (-0.6, 0, 0.8),
    r.v = 0.8. With kd = 0.5, ks = 0.25, n = 2, I_i = 2:
    L = 2 (0.5 * 0.8 + 0.25 * 0.8^2) = 2 (0.4 + 0.16) = 1.12.

    >>> z, l = np.array([0.0, 0.0, 1.0]), np.array([0.6, 0.0, 0.8])
    >>> classic_phong(0.5, 0.25, 2.0, z, l, z, 2.0).tolist()
    [1.12]

    The eye at the mirror direction (r.v = 1), n = 1: 2 (0.4 + 0.25) = 1.3.

    >>> classic_phong(0.5, 0.25, 1.0, z, l, np.array([-0.6, 0.0, 0.8]), 2.0).tolist()
    [1.3]
    """
    return _classic(kd, ks, shininess, n, l, v, light_term, blinn=False, diffuse=diffuse)


def blinn_phong(kd, ks, shininess, n, l, v, light_term, *, diffuse=None):
    """As :func:`classic_phong` with (r.v) replaced by (n.h), h = halfway(l, v).

        L_i = I_i [kd max(0, n.l) + ks max(0, n.h)^n]

    Parameters and return value as :func:`classic_phong`.

    Examples
    --------
    The geometry of :func:`classic_phong`'s first example: l + v = (0.6, 0, 1.8),
    n.h = 1.8 / sqrt(3.6) = 3 / sqrt(10), (n.h)^2 = 0.9:
    L = 2 (0.5 * 0.8 + 0.25 * 0.9) = 2 (0.4 + 0.225) = 1.25.

    >>> z, l = np.array([0.0, 0.0, 1.0]), np.array([0.6, 0.0, 0.8])
    >>> blinn_phong(0.5, 0.25, 2.0, z, l, z, 2.0).tolist()
    [1.25]
    """
    return _classic(kd, ks, shininess, n, l, v, light_term, blinn=True, diffuse=diffuse)


# --------------------------------------------------------------------------
# Lights
# --------------------------------------------------------------------------


def point_light_term(intensity, distance):
    """Phong's light term of a point light, I_i = I / (pi r^2), W/(m^2 sr).

    Parameters
    ----------
    intensity : float or RGB array
        Radiant intensity I toward the shaded point, W/sr.
    distance : float or array, one value per point
        r > 0, m.

    Returns
    -------
    float or array
        I_i in W/(m^2 sr).

    Examples
    --------
    I = pi W/sr at 2 m: pi / (pi * 4) = 0.25.

    >>> point_light_term(math.pi, 2.0)
    0.25
    """
    return intensity * INV_PI / (distance * distance)


def _attenuation_denominator(distance, attenuation):
    """kc + kl d + kq d^2 (m^2 when it replaces d^2); [0, 0, 1] gives d * d exactly."""
    kc, kl, kq = (float(k) for k in attenuation)
    return kc + kl * distance + kq * (distance * distance)


def attenuated_light_term(intensity, distance, attenuation):
    """Phong's light term with OpenGL's distance attenuation, W/(m^2 sr):

        I_i = I / (pi (kc + kl d + kq d^2))

    replacing the inverse square of :func:`point_light_term` (the 1/pi
    convention of docs/design.md#phongs-light-term kept). Not physical
    unless (0, 0, 1), which gives the inverse square bit for bit.

    Parameters
    ----------
    intensity : float or RGB array
        Radiant intensity I toward the shaded point, W/sr.
    distance : float or array, one value per point
        d > 0, m.
    attenuation : (kc, kl, kq)
        Python floats >= 0, not all 0.

    Returns
    -------
    float or array
        I_i in W/(m^2 sr).

    Examples
    --------
    (kc, kl, kq) = (1, 0.5, 0.25) at d = 2: 1 + 1 + 1 = 3, so I = 3 pi gives 1.

    >>> round(attenuated_light_term(3.0 * math.pi, 2.0, (1.0, 0.5, 0.25)), 12)
    1.0
    >>> attenuated_light_term(2.0, 3.0, (0, 0, 1)) == point_light_term(2.0, 3.0)
    True
    """
    return intensity * INV_PI / _attenuation_denominator(distance, attenuation)


def attenuated_irradiance(intensity, cos_theta, distance, attenuation):
    """Irradiance with OpenGL's attenuation, E = I max(0, cos_theta) / (kc + kl d + kq d^2), W/m^2.

    As :func:`point_irradiance` with the inverse square replaced.

    Parameters
    ----------
    intensity : float or RGB array
        Radiant intensity I toward the shaded point, W/sr.
    cos_theta : float or array, one value per point
        n.l at the shaded point, clamped to 0.
    distance : float or array
        d > 0, m.
    attenuation : (kc, kl, kq)
        As :func:`attenuated_light_term`.

    Returns
    -------
    float or array
        E in W/m^2.

    Examples
    --------
    I = 2, n.l = 0.5, d = 2, (1, 0.5, 0.25): 2 * 0.5 / 3 = 1/3.

    >>> round(float(attenuated_irradiance(2.0, 0.5, 2.0, (1.0, 0.5, 0.25))), 6)
    0.333333
    """
    dr = _drjit(intensity, cos_theta, distance)
    return intensity * _max0(dr, cos_theta) / _attenuation_denominator(distance, attenuation)


def spot_falloff_mitsuba(cos_gamma, cutoff_angle, beam_width):
    """Mitsuba 3's ``spot`` profile f(gamma), dimensionless in [0, 1]:

        f = 1                                               gamma <= beam_width
        f = (cutoff - gamma) / (cutoff - beam_width)        beam_width < gamma < cutoff
        f = 0                                               gamma >= cutoff

    linear in the angle across the transition band (Mitsuba's
    ``falloff_curve``: 1 where cos(gamma) >= cos(beam_width), 0 where
    cos(gamma) <= cos(cutoff), else the ramp with gamma = acos(cos(gamma))).
    The spot's intensity toward w is I f, I the peak on the axis.

    Parameters
    ----------
    cos_gamma : float or array, one value per point
        a.w, a the spot's unit axis (the direction it points) and w the unit
        direction from the light toward the receiver (w = -l).
    cutoff_angle, beam_width : float
        Radians, 0 < beam_width <= cutoff_angle <= pi / 2 (Python floats).

    Returns
    -------
    float or array
        f(gamma).

    Examples
    --------
    Cutoff 30 degrees, beam 20: 1 on the axis, halfway down the ramp at 25
    degrees, 0 beyond the cutoff.

    >>> cutoff, beam = math.radians(30), math.radians(20)
    >>> [round(float(spot_falloff_mitsuba(math.cos(math.radians(g)), cutoff, beam)), 6)
    ...  for g in (0, 25, 35)]
    [1.0, 0.5, 0.0]
    """
    dr = _drjit(cos_gamma)
    cos_beam, cos_cutoff = math.cos(beam_width), math.cos(cutoff_angle)
    width = cutoff_angle - beam_width
    inv_width = 1.0 / width if width > 0.0 else 0.0  # no band: the ramp is never used
    if dr is not None:
        ramp = (cutoff_angle - dr.acos(dr.clip(cos_gamma, -1.0, 1.0))) * inv_width
    else:
        ramp = (cutoff_angle - np.arccos(np.clip(_np(cos_gamma), -1.0, 1.0))) * inv_width
    inner = _select(dr, cos_gamma >= cos_beam, 1.0, ramp)
    return _select(dr, cos_gamma > cos_cutoff, inner, 0.0)


def spot_falloff_opengl(cos_gamma, cutoff_angle, exponent):
    """OpenGL's fixed-function spot factor, dimensionless in [0, 1]:

        f = max(0, cos gamma)^e   where gamma < cutoff (cos gamma > cos cutoff), else 0

    The peak intensity I is on the axis.

    Parameters
    ----------
    cos_gamma : float or array, one value per point
        a.w as :func:`spot_falloff_mitsuba` (a the unit spot axis, w the unit
        direction from the light toward the receiver).
    cutoff_angle : float
        Radians, (0, pi / 2].
    exponent : float
        e >= 0 (``GL_SPOT_EXPONENT``; e = 0 gives a hard-edged uniform cone).

    Returns
    -------
    float or array
        f(gamma).

    Examples
    --------
    gamma = 60 degrees (cos 0.5), e = 2, cutoff 70 degrees: 0.5^2 = 0.25;
    gamma = 80 degrees is beyond the cutoff.

    >>> cutoff = math.radians(70)
    >>> float(spot_falloff_opengl(0.5, cutoff, 2.0))
    0.25
    >>> float(spot_falloff_opengl(math.cos(math.radians(80)), cutoff, 2.0))
    0.0
    """
    dr = _drjit(cos_gamma)
    inside = cos_gamma > math.cos(cutoff_angle)
    return _select(dr, inside, _clamped_power(dr, cos_gamma, float(exponent)), 0.0)


def directional_light_term(irradiance):
    """Phong's light term of a directional light, I_i = E0 / pi, W/(m^2 sr).

    Parameters
    ----------
    irradiance : float or RGB array
        E0 on a surface facing the light, W/m^2.

    Returns
    -------
    float or array
        I_i in W/(m^2 sr).

    Examples
    --------
    >>> directional_light_term(math.pi)
    1.0
    """
    return irradiance * INV_PI


def point_irradiance(intensity, cos_theta, distance):
    """Irradiance from a point light, E = I max(0, cos_theta) / r^2, W/m^2.

    Parameters
    ----------
    intensity : float or RGB array
        Radiant intensity I, W/sr.
    cos_theta : float or array, one value per point
        n.l at the shaded point, clamped to 0.
    distance : float or array
        r > 0, m.

    Returns
    -------
    float or array
        E in W/m^2.

    Examples
    --------
    8 W/sr at 2 m, 60 degrees off the normal: 8 * 0.5 / 4 = 1.

    >>> float(point_irradiance(8.0, 0.5, 2.0))
    1.0
    """
    dr = _drjit(intensity, cos_theta, distance)
    return intensity * _max0(dr, cos_theta) / (distance * distance)


def directional_irradiance(irradiance, cos_theta):
    """Irradiance from a directional light, E = E0 max(0, cos_theta), W/m^2.

    Parameters
    ----------
    irradiance : float or RGB array
        E0 on a surface facing the light, W/m^2.
    cos_theta : float or array, one value per point
        n.l at the shaded point, l toward the light (against the light's
        direction of travel), clamped to 0.

    Returns
    -------
    float or array
        E in W/m^2.

    Examples
    --------
    >>> float(directional_irradiance(2.0, 0.25)), float(directional_irradiance(2.0, -0.3))
    (0.5, 0.0)
    """
    dr = _drjit(irradiance, cos_theta)
    return irradiance * _max0(dr, cos_theta)


def emitter_lobe(cos_emitter):
    """Angular factor of a small one-sided flat emitter, max(0, ne.w) (dimensionless).

    A flat emitter of radiance Le and area A then has the radiant intensity
    I(w) = Le A max(0, ne.w) in W/sr (docs/design.md#area-lights, the
    ``center`` strategy): no light behind it.

    Parameters
    ----------
    cos_emitter : float or array, one value per point
        ne.w, ne the emitter's unit normal (the side that emits) and w the
        unit direction from the emitter toward the receiver.

    Returns
    -------
    float or array
        max(0, ne.w).

    Examples
    --------
    >>> float(emitter_lobe(0.5)), float(emitter_lobe(-0.5))
    (0.5, 0.0)
    """
    dr = _drjit(cos_emitter)
    return _max0(dr, cos_emitter)


def check_normalized_coefficients(kd, ks, shininess, *, tolerance=1e-6):
    """Refuse coefficients the normalized BRDF cannot take (numpy / floats).

    Parameters
    ----------
    kd, ks : float or RGB array (3,)
        In [0, 1] with kd + ks <= 1 per channel
        (docs/design.md#energy-conservation: above that the normalized BRDF
        creates energy).
    shininess : float
        >= 0 and finite.
    tolerance : float, optional
        How far above 1 kd + ks may be (float rounding).

    Returns
    -------
    None

    Raises
    ------
    ValueError
        Naming the offending value.

    Examples
    --------
    >>> check_normalized_coefficients([0.5, 0.4, 0.2], 0.5, 20.0)
    >>> check_normalized_coefficients(0.7, 0.4, 20.0)
    Traceback (most recent call last):
    ...
    ValueError: kd + ks = 1.1 exceeds 1: the normalized Phong BRDF would reflect more energy than it receives (allowed only in classic mode)
    """
    kd, ks = _np(kd), _np(ks)
    if not (np.all(np.isfinite(kd)) and np.all((kd >= 0.0) & (kd <= 1.0))):
        raise ValueError(f"kd must lie in [0, 1] per channel, got {kd.tolist()}")
    if not (np.all(np.isfinite(ks)) and np.all((ks >= 0.0) & (ks <= 1.0))):
        raise ValueError(f"ks must lie in [0, 1] per channel, got {ks.tolist()}")
    if np.any(kd + ks > 1.0 + tolerance):
        raise ValueError(
            f"kd + ks = {(kd + ks).tolist()} exceeds 1: the normalized Phong BRDF would "
            "reflect more energy than it receives (allowed only in classic mode)"
        )
    if not (math.isfinite(float(shininess)) and float(shininess) >= 0.0):
        raise ValueError(f"shininess must be a finite number >= 0, got {shininess}")


# --------------------------------------------------------------------------
# Deliberate faults of the specular lobe (validation only)
# --------------------------------------------------------------------------
#
# Wrong versions of :func:`normalized_phong_lobe`, each a slip one could make
# writing the formula, for ``validate --inject-fault`` (through
# :data:`compare.shading.model.FAULTS`). Each gives finite values wherever the
# true lobe does (no NaN, no inf), so only the statistics can tell them from
# the true one. Signature ``(ks, r_dot_v, shininess, n_dot_l)`` as the
# ``specular_lobe`` of :func:`normalized_phong_brdf`; units 1/sr.


def lobe_fault_norm_n_plus_1(ks, r_dot_v, shininess, n_dot_l):
    """The lobe normalised with (n + 1) / (2 pi) (the sampling pdf's constant)
    instead of the BRDF's (n + 2) / (2 pi): (n + 1) / (n + 2) of the true lobe,
    -8 % at n = 10, -1.6 % at n = 60, -0.5 % at n = 200.

    Examples
    --------
    >>> round(float(lobe_fault_norm_n_plus_1(1.0, 1.0, 2.0, 1.0)), 6), round(3 / (2 * math.pi), 6)
    (0.477465, 0.477465)
    """
    dr = _drjit(ks, r_dot_v, shininess, n_dot_l)
    return ks * ((shininess + 1.0) * INV_TWO_PI) * _clamped_power(dr, r_dot_v, shininess)


def lobe_fault_exponent_n_minus_1(ks, r_dot_v, shininess, n_dot_l):
    """The lobe with the exponent n - 1 (clamped at 0, so that n < 1 stays
    finite at r.v -> 0) under the true (n + 2) / (2 pi): 1 / (r.v) of the true
    lobe, a wider and brighter highlight (its energy about (n + 1) / n of the true one).

    Examples
    --------
    At r.v = 0.5 and n = 3: 5 / (2 pi) * 0.5^2 = 0.198944 instead of 0.099472.

    >>> round(float(lobe_fault_exponent_n_minus_1(1.0, 0.5, 3.0, 1.0)), 6)
    0.198944
    """
    dr = _drjit(ks, r_dot_v, shininess, n_dot_l)
    exponent = (
        dr.maximum(shininess - 1.0, 0.0)
        if dr is not None
        else np.maximum(_np(shininess) - 1.0, 0.0)
    )
    return ks * ((shininess + 2.0) * INV_TWO_PI) * _clamped_power(dr, r_dot_v, exponent)


def lobe_fault_extra_cos(ks, r_dot_v, shininess, n_dot_l):
    """The true lobe times an extra max(0, n.l) (cos(theta_i), the light's
    cosine at the receiver) on the specular term only: the reflected radiance
    then carries cos^2(theta_i) in its specular half.

    Examples
    --------
    >>> round(float(lobe_fault_extra_cos(1.0, 1.0, 2.0, 0.5)), 6), round(0.5 * 2 / math.pi, 6)
    (0.31831, 0.31831)
    """
    dr = _drjit(ks, r_dot_v, shininess, n_dot_l)
    return normalized_phong_lobe(ks, r_dot_v, shininess) * _max0(dr, n_dot_l)


def lobe_fault_brighter(factor):
    """The true lobe times ``factor`` (1.05: a specular lobe 5 % too bright),
    as a ``specular_lobe`` function.

    Examples
    --------
    >>> round(float(lobe_fault_brighter(1.05)(1.0, 1.0, 2.0, 1.0) / normalized_phong_lobe(1.0, 1.0, 2.0)), 12)
    1.05
    """

    def lobe(ks, r_dot_v, shininess, n_dot_l):
        return factor * normalized_phong_lobe(ks, r_dot_v, shininess)

    return lobe


#: The faulty lobes by the name ``--inject-fault`` gives their model
#: (:data:`compare.shading.model.FAULTS`).
FAULTY_LOBES = {
    "specular+5%": lobe_fault_brighter(1.05),
    "lobe-norm-n+1": lobe_fault_norm_n_plus_1,
    "lobe-exponent-n-1": lobe_fault_exponent_n_minus_1,
    "lobe-extra-cos": lobe_fault_extra_cos,
}


def directional_albedo(kd, ks, shininess, cos_theta_v, *, n_alpha=2000, n_phi=400):
    """Directional albedo of :func:`normalized_phong_brdf`, by quadrature (numpy only).

        rho(v) = integral over the hemisphere of f(l, v) max(0, n.l) dl

    For kd + ks <= 1 it is <= 1; it equals kd + ks at normal incidence.

    Midpoint rule on a (alpha, phi) grid about r = reflect(v, n), alpha in
    [0, pi] (the whole sphere, so the cut at the horizon is taken by the
    integrand's zeros), dl = sin(alpha) dalpha dphi.  The integrand is
    continuous (f cos -> 0 at the horizon); the error grows like
    n / n_alpha^2: with the defaults about 1e-4 at n = 1000 (whose lobe,
    ~1/sqrt(n) rad wide, spans ~20 alpha steps), 1e-6 at n = 10.

    Parameters
    ----------
    kd, ks : float or RGB array (3,)
        The BRDF's coefficients.
    shininess : float >= 0
        Phong exponent n.
    cos_theta_v : float in (0, 1]
        n.v of the viewing direction.
    n_alpha, n_phi : int, optional
        The quadrature grid.

    Returns
    -------
    float or numpy.ndarray
        rho (dimensionless, the shape of kd + ks), float64.

    Examples
    --------
    At normal incidence the albedo is kd + ks; a Lambertian surface keeps kd
    at every angle.

    >>> round(float(directional_albedo(0.3, 0.6, 100.0, 1.0)), 3)
    0.9
    >>> round(float(directional_albedo(0.5, 0.0, 10.0, 0.5)), 4)
    0.5
    """
    cos_v = float(cos_theta_v)
    sin_v = math.sqrt(max(0.0, 1.0 - cos_v * cos_v))
    normal = np.array([0.0, 0.0, 1.0])
    v = np.array([sin_v, 0.0, cos_v])
    r = reflect(v, normal)
    # orthonormal frame (t, b, r) about the mirror direction
    t = np.cross(r, [0.0, 1.0, 0.0]) if abs(r[1]) < 0.9 else np.cross(r, [1.0, 0.0, 0.0])
    t /= np.linalg.norm(t)
    b = np.cross(r, t)
    d_alpha, d_phi = math.pi / n_alpha, 2.0 * math.pi / n_phi
    alpha = (np.arange(n_alpha) + 0.5) * d_alpha
    phi = (np.arange(n_phi) + 0.5) * d_phi
    sa, ca = np.sin(alpha)[:, None, None], np.cos(alpha)[:, None, None]
    sp, cp = np.sin(phi)[None, :, None], np.cos(phi)[None, :, None]
    l = sa * cp * t + sa * sp * b + ca * r  # (n_alpha, n_phi, 3)
    cos_l = np.maximum(l[..., 2:3], 0.0)
    weight = cos_l * sa * (d_alpha * d_phi)  # cos(theta_l) dl
    kd_, ks_ = _np(kd), _np(ks)
    diffuse = normalized_phong_brdf(1.0, 0.0, shininess, normal, l, v)
    lobe = normalized_phong_brdf(0.0, 1.0, shininess, normal, l, v)
    return kd_ * np.sum(diffuse * weight) + ks_ * np.sum(lobe * weight)
