"""The illumination model as a value: which formula each radiometric term uses.

The Phong renderer (:mod:`compare.render.phong`) is handed a
:class:`ShadingModel` and computes every radiometric term through it: Phong's
light terms, the irradiance of point and directional lights, the emitter
lobe of an area light's point light, the diffuse factor and the diffuse BRDF.
:data:`TRUE` is the model of docs/design.md#radiometric-conventions, built
from :mod:`compare.shading.phong`.

:data:`FAULTS` are deliberately wrong models. Validation renders with one of
them to show that its statistical test rejects a wrong renderer: a fault is a
different model, not a patched module, so it reaches every light type the
renderer shades (point, directional, and area lights as emitter lobes).

Conventions as in :mod:`compare.shading.phong`: unit vectors point away from
the surface (``l`` toward the light, ``v`` toward the eye), intensity I in
W/sr, irradiance E in W/m^2, radiance in W/(m^2 sr), cosines clamped at 0.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from compare.shading import phong as pm

__all__ = ["ShadingModel", "TRUE", "FAULTS", "fault_model"]


def _normalized_lobe(ks, r_dot_v, shininess, n_dot_l):
    """The true specular half, :func:`~compare.shading.phong.normalized_phong_lobe`
    (``n_dot_l`` is not part of it; the signature is the faults' too)."""
    return pm.normalized_phong_lobe(ks, r_dot_v, shininess)


@dataclass(frozen=True)
class ShadingModel:
    """The functions the Phong renderer computes its radiometry with.

    ``point_light_term(I, r)``: Phong's I_i = I / (pi r^2), W/(m^2 sr).
    ``directional_light_term(E0)``: Phong's I_i = E0 / pi.
    ``point_irradiance(I, cos, r)``: E = I max(0, n.l) / r^2, W/m^2.
    ``directional_irradiance(E0, cos)``: E = E0 max(0, n.l).
    ``emitter_lobe(cos_e)``: an area light's point-light lobe, max(0, ne.w).
    ``diffuse(kd, cos)``: the classic diffuse factor kd max(0, n.l).
    ``diffuse_brdf(kd)``: the Lambertian BRDF kd / pi, 1/sr.
    ``attenuated_light_term(I, r, k)``: I / (pi (kc + kl r + kq r^2)) (OpenGL's attenuation).
    ``spot_mitsuba(cos_g, cutoff, beam)``: Mitsuba's spot profile (angles in radians).
    ``spot_opengl(cos_g, cutoff, e)``: cos(gamma)^e inside the cutoff.
    ``specular_lobe(ks, r_dot_v, n, n_dot_l)``: the normalized BRDF's specular
    half, ks (n + 2) / (2 pi) max(0, r.v)^n in 1/sr (n.l unused by the true one).
    A spot's I f(gamma) then passes through the point-light functions above.
    """

    name: str = "true"
    point_light_term: Callable = pm.point_light_term
    directional_light_term: Callable = pm.directional_light_term
    point_irradiance: Callable = pm.point_irradiance
    directional_irradiance: Callable = pm.directional_irradiance
    emitter_lobe: Callable = pm.emitter_lobe
    diffuse: Callable = pm.lambert
    diffuse_brdf: Callable = pm.lambert_brdf
    attenuated_light_term: Callable = pm.attenuated_light_term
    spot_mitsuba: Callable = pm.spot_falloff_mitsuba
    spot_opengl: Callable = pm.spot_falloff_opengl
    specular_lobe: Callable = _normalized_lobe

    def classic(self, kd, ks, shininess, n, l, v, light_term, *, blinn: bool = False):
        """Classic Phong (or Blinn-Phong) radiance from one light, W/(m^2 sr):
        I_i [kd max(0, n.l) + ks max(0, r.v)^n] (:func:`~compare.shading.phong.classic_phong`)."""
        shade = pm.blinn_phong if blinn else pm.classic_phong
        return shade(kd, ks, shininess, n, l, v, light_term, diffuse=self.diffuse)

    def normalized_brdf(self, kd, ks, shininess, n, l, v):
        """The normalized Phong BRDF f in 1/sr (:func:`~compare.shading.phong.normalized_phong_brdf`)."""
        return pm.normalized_phong_brdf(
            kd,
            ks,
            shininess,
            n,
            l,
            v,
            diffuse_brdf=self.diffuse_brdf,
            specular_lobe=self.specular_lobe,
        )


#: The model of docs/design.md#radiometric-conventions.
TRUE = ShadingModel()


def _brighter(f, factor=1.02):
    return lambda *args: factor * f(*args)


def _step(cos):
    """1 where cos > 0, else 0: a cosine factor left out, its horizon kept."""
    dr = sys.modules.get("drjit")
    if dr is not None and dr.is_array_v(cos):
        return dr.select(cos > 0.0, 1.0, 0.0)
    return np.where(np.asarray(cos) > 0.0, 1.0, 0.0)


def _opengl_no_cos(cos, cutoff, exponent):
    """The opengl spot factor with its cos(gamma)^e left out: 1 inside the cutoff."""
    return pm.spot_falloff_opengl(cos, cutoff, 0.0)


#: Deliberately wrong models, by name (``validate --inject-fault``):
#: ``no-pi``   the 1/pi left out (I_i = I / r^2 and E0, f_d = kd);
#: ``no-cos``  every cosine left out: the receiver's n.l in the diffuse
#:             factor and both irradiances, the emitter lobe's ne.w, and the
#:             opengl spot factor's cos(gamma)^e (its cutoff kept, as the
#:             lobe's horizon is); Mitsuba's spot profile is linear in the
#:             angle, not a cosine, and stays (a spot is still rejected through n.l);
#: ``light+2%`` every light 2 % too bright (light terms and irradiances; a
#:             spot's I f(gamma) passes through them, so its falloff is not
#:             brightened a second time).
#: Attenuated lights (classic and Blinn models only) get no-pi and light+2% too
#: (validation refuses them: they are not physical).
#: The faults of the normalized model's specular lobe, inside its formula
#: (:data:`compare.shading.phong.FAULTY_LOBES`; the classic and Blinn models
#: keep theirs, and a scene without a specular lobe cannot show them):
#: ``specular+5%``        the lobe 5 % too bright;
#: ``lobe-norm-n+1``      (n + 1) / (2 pi) instead of (n + 2) / (2 pi);
#: ``lobe-exponent-n-1``  max(0, r.v)^(n - 1) instead of ^n;
#: ``lobe-extra-cos``     an extra max(0, n.l) on the specular term only.
#: Each gives finite values, so only the statistics can reject it.
FAULTS = {
    "no-pi": replace(
        TRUE,
        name="no-pi",
        point_light_term=lambda i, r: i / (r * r),
        directional_light_term=lambda e: e,
        attenuated_light_term=lambda i, r, k: math.pi * pm.attenuated_light_term(i, r, k),
        diffuse_brdf=lambda kd: kd,
    ),
    "no-cos": replace(
        TRUE,
        name="no-cos",
        point_irradiance=lambda i, c, r: i / (r * r),
        directional_irradiance=lambda e, c: e,
        emitter_lobe=_step,
        spot_opengl=_opengl_no_cos,
        diffuse=lambda kd, c: kd,
    ),
    "light+2%": replace(
        TRUE,
        name="light+2%",
        point_light_term=_brighter(pm.point_light_term),
        directional_light_term=_brighter(pm.directional_light_term),
        point_irradiance=_brighter(pm.point_irradiance),
        directional_irradiance=_brighter(pm.directional_irradiance),
        attenuated_light_term=_brighter(pm.attenuated_light_term),
    ),
    **{
        name: replace(TRUE, name=name, specular_lobe=lobe) for name, lobe in pm.FAULTY_LOBES.items()
    },
}


def fault_model(name: str | None) -> ShadingModel:
    """:data:`TRUE` for None, else the fault of that name (``ValueError`` naming the choices)."""
    if name is None:
        return TRUE
    try:
        return FAULTS[name]
    except KeyError:
        raise ValueError(f"unknown fault {name!r}; expected one of {', '.join(FAULTS)}") from None
