"""The normalized (modified) Phong BRDF as a Mitsuba 3 BSDF plugin, ``lc_phong``.

    f(wi, wo) = kd / pi + ks (n + 2) / (2 pi) max(0, cos alpha)^n,

alpha the angle between the outgoing direction wo and the mirror direction
of the incident direction wi about the normal (E. P. Lafortune, Y. D.
Willems, "Using the modified Phong reflectance model for physically based
rendering", Tech. Rep. CW197, KU Leuven, 1994; docs/design.md#normalized-phong).

This is the *reference's* material: rungs R0-R2 path-trace it, and the
validation (:mod:`compare.analysis.validation`) tests the Phong renderer's
normalized model against it. So ``eval``, ``sample`` and ``pdf`` are written
here from the paper, in Dr.Jit, and share no code with the renderer's
formulas (:mod:`compare.shading.phong`, which this module does not import):
a slip in one of the two is then a difference the validation can see
(docs/design.md#validation-highlights-and-independent-formulas).

Parameters (``mi.load_dict``):

=============  ==========================================  ============
``kd``         diffuse albedo: float, [r, g, b], or any    0.5
               texture ({'type': 'rgb', 'value': [...]})
``ks``         specular coefficient, same forms            0
``shininess``  Phong exponent n >= 0 (float)               1 (a scene
                                                           file's default)
=============  ==========================================  ============

With constant kd and ks, kd, ks in [0, 1] and kd + ks <= 1 per channel are
enforced (above it the normalized BRDF creates energy; ValueError, which
``mi.load_dict`` reports as RuntimeError), and the shininess must be finite
and >= 0; textured coefficients are not checked.

Mitsuba's conventions: in every method ``si.wi`` (toward the camera / the
previous path vertex) and ``wo`` are unit vectors in the local shading frame
(z = shading normal), both pointing away from the surface.  ``eval`` returns
f * cos_theta_o; ``sample`` returns ``(BSDFSample3f, f * cos_theta_o / pdf)``.
The BSDF is one-sided: zero where cos_theta_i <= 0 or cos_theta_o <= 0.  The
project wraps every material in ``twosided`` so both faces shade alike,
except a :attr:`~compare.scene.model.Material.one_sided` one (an imported
BSDF not inside ``twosided``), which stays unwrapped, one-sided as R3's
(:mod:`compare.render.compile`).

In the local frame the mirror direction of wi = (x, y, z) is r = (-x, -y, z),
so cos(alpha) = r.wo = -wi.x wo.x - wi.y wo.y + wi.z wo.z; the lobe is 0
where cos(alpha) <= 0, also for n = 0 (no 0^0 = 1).

Sampling is a mixture, chosen with ``sample1``: with probability
``p_spec = Y(ks) / (Y(kd) + Y(ks))`` (Y = Mitsuba's luminance, ``mi.luminance``; 0 when both are
black) a direction from the cos^n lobe about r (Lafortune & Willems' sampling:
cos(alpha) = u^(1 / (n + 1)), phi = 2 pi v), pdf (n + 1) / (2 pi) cos^n(alpha);
otherwise cosine-weighted hemisphere sampling, pdf cos_theta_o / pi.  ``pdf``
returns the mixture density; lobe samples below the horizon get weight 0.
Components: 0 = diffuse, 1 = glossy; a BSDFContext that disables one drops it
from eval, pdf and sample.

Call :func:`register` (idempotent) before loading a scene that uses it.
Importing this module sets Mitsuba up (through :mod:`compare.backend`).
"""

from __future__ import annotations

import math

import numpy as np

from compare.backend import mitsuba, register_plugin
from compare.scene.model import DEFAULT_SHININESS

__all__ = ["PLUGIN_NAME", "register", "PhongBSDF", "check_coefficients"]

PLUGIN_NAME = "lc_phong"

mi = mitsuba()
import drjit as dr  # noqa: E402  (after the backend has set the variant)

Flags = mi.BSDFFlags
DIFFUSE = Flags.DiffuseReflection
GLOSSY = Flags.GlossyReflection

INV_PI = 1.0 / math.pi
INV_TWO_PI = 0.5 / math.pi
#: How far above 1 a constant kd + ks may be (float rounding of the scene's values).
SUM_TOLERANCE = 1e-6


def check_coefficients(kd, ks, shininess) -> None:
    """Refuse what the normalized BRDF cannot take (ValueError naming the value):
    kd, ks (floats or [r, g, b]) outside [0, 1] per channel, kd + ks > 1 in a
    channel (it would reflect more energy than it receives), a shininess
    that is not a finite number >= 0."""
    kd = np.atleast_1d(np.asarray(kd, dtype=np.float64))
    ks = np.atleast_1d(np.asarray(ks, dtype=np.float64))
    for name, c in (("kd", kd), ("ks", ks)):
        if not (np.all(np.isfinite(c)) and np.all((c >= 0.0) & (c <= 1.0))):
            raise ValueError(f"lc_phong: {name} must lie in [0, 1] per channel, got {c.tolist()}")
    if np.any(kd + ks > 1.0 + SUM_TOLERANCE):
        raise ValueError(
            f"lc_phong: kd + ks = {(kd + ks).tolist()} exceeds 1: the normalized Phong BRDF "
            "would reflect more energy than it receives"
        )
    n = float(shininess)
    if not (math.isfinite(n) and n >= 0.0):
        raise ValueError(f"lc_phong: shininess must be a finite number >= 0, got {shininess}")


def mirror_cosine(wi, wo):
    """cos(alpha) = r.wo, r = (-wi.x, -wi.y, wi.z) the mirror direction of wi
    about the local normal z (both unit vectors, local frame)."""
    return wi.z * wo.z - wi.x * wo.x - wi.y * wo.y


def cos_power(cos_alpha, n):
    """max(0, cos alpha)^n, exactly 0 where cos alpha <= 0 (Dr.Jit's power(0, 0) is NaN)."""
    return dr.select(cos_alpha > 0.0, dr.power(dr.maximum(cos_alpha, 1e-30), n), 0.0)


def _texture(props, name, default):
    """A texture parameter; a 3-element list is taken as a linear RGB colour
    (Rec.709 primaries, as everywhere in the ``*_rgb`` variants)."""
    if name in props and props.type(name) == mi.Properties.Type.Vector:
        value = [float(c) for c in props.get(name)]
        return mi.load_dict({"type": "rgb", "value": value})
    return props.get_texture(name, default)


def _constant_value(tex):
    """[r, g, b] of a spatially constant texture, else None."""
    if tex.is_spatially_varying():
        return None
    c = np.asarray(tex.eval(dr.zeros(mi.SurfaceInteraction3f, 1)), dtype=np.float64)
    return [float(v) for v in c.reshape(3, -1)[:, 0]]  # (3, 1) vectorised, (3,) scalar


class PhongBSDF(mi.BSDF):
    """Normalized modified Phong BRDF (see the module docstring)."""

    def __init__(self, props):
        mi.BSDF.__init__(self, props)
        self.kd = _texture(props, "kd", 0.5)
        self.ks = _texture(props, "ks", 0.0)
        self.shininess = mi.Float(float(props.get("shininess", DEFAULT_SHININESS)))
        self._check()
        self.m_components = [DIFFUSE | Flags.FrontSide, GLOSSY | Flags.FrontSide]
        self.m_flags = DIFFUSE | GLOSSY | Flags.FrontSide

    def _check(self):
        """Refuse constant kd + ks > 1 and shininess < 0 (:func:`check_coefficients`)."""
        kd_c, ks_c = _constant_value(self.kd), _constant_value(self.ks)
        check_coefficients(
            kd_c if kd_c is not None else 0.0,
            ks_c if ks_c is not None else 0.0,
            float(np.asarray(self.shininess).ravel()[0]),
        )

    # -- pieces -----------------------------------------------------------

    def _enabled(self, ctx):
        return ctx.is_enabled(DIFFUSE, 0), ctx.is_enabled(GLOSSY, 1)

    def _coefficients(self, ctx, si, active):
        """(kd, ks) at si, zeroed for components the context disables."""
        has_d, has_g = self._enabled(ctx)
        kd = self.kd.eval(si, active) if has_d else mi.Color3f(0.0)
        ks = self.ks.eval(si, active) if has_g else mi.Color3f(0.0)
        return kd, ks

    def _spec_probability(self, kd, ks):
        """Probability of sampling the glossy lobe: Y(ks) / (Y(kd) + Y(ks))."""
        yd, ys = mi.luminance(kd), mi.luminance(ks)
        total = yd + ys
        return dr.select(total > 0.0, ys / dr.maximum(total, 1e-30), 0.0)

    def _lobe_pdf(self, cos_alpha):
        """Density of the lobe sampler, (n + 1) / (2 pi) max(0, cos alpha)^n, per sr
        (it integrates to 1 over the sphere: 2 pi (n + 1) / (2 pi) / (n + 1))."""
        n = self.shininess
        return (n + 1.0) * INV_TWO_PI * cos_power(cos_alpha, n)

    def _pdf(self, kd, ks, si, wo):
        cos_i = mi.Frame3f.cos_theta(si.wi)
        cos_o = mi.Frame3f.cos_theta(wo)
        p_spec = self._spec_probability(kd, ks)
        pdf_d = cos_o * INV_PI  # cosine-weighted hemisphere (negative below: masked)
        pdf_s = self._lobe_pdf(mirror_cosine(si.wi, wo))
        pdf = (1.0 - p_spec) * pdf_d + p_spec * pdf_s
        return dr.select((cos_i > 0.0) & (cos_o > 0.0), pdf, 0.0)

    def _eval(self, kd, ks, si, wo):
        """f(wi, wo) cos_theta_o: (kd / pi + ks (n + 2) / (2 pi) max(0, cos alpha)^n) cos_theta_o,
        0 unless both wi and wo are above the surface."""
        n = self.shininess
        cos_i = mi.Frame3f.cos_theta(si.wi)
        cos_o = mi.Frame3f.cos_theta(wo)
        lobe = (n + 2.0) * INV_TWO_PI * cos_power(mirror_cosine(si.wi, wo), n)
        f = kd * INV_PI + ks * lobe
        return dr.select((cos_i > 0.0) & (cos_o > 0.0), f * cos_o, 0.0)

    # -- BSDF interface -----------------------------------------------------

    def eval(self, ctx, si, wo, active=True):
        kd, ks = self._coefficients(ctx, si, active)
        return dr.select(active, self._eval(kd, ks, si, wo), 0.0)

    def pdf(self, ctx, si, wo, active=True):
        kd, ks = self._coefficients(ctx, si, active)
        return dr.select(active, self._pdf(kd, ks, si, wo), 0.0)

    def eval_pdf(self, ctx, si, wo, active=True):
        kd, ks = self._coefficients(ctx, si, active)
        value = dr.select(active, self._eval(kd, ks, si, wo), 0.0)
        pdf = dr.select(active, self._pdf(kd, ks, si, wo), 0.0)
        return value, pdf

    def sample(self, ctx, si, sample1, sample2, active=True):
        kd, ks = self._coefficients(ctx, si, active)
        cos_i = mi.Frame3f.cos_theta(si.wi)
        choose_spec = sample1 < self._spec_probability(kd, ks)

        # Lobe about the mirror direction r: with the density (n + 1) / (2 pi) cos^n(alpha)
        # per sr, P(cos(alpha) <= c) = c^(n + 1); inverted, cos(alpha) = u^(1 / (n + 1)).
        cos_a = dr.power(sample2.x, 1.0 / (self.shininess + 1.0))
        sin_a = dr.safe_sqrt(1.0 - cos_a * cos_a)
        sin_phi, cos_phi = dr.sincos(2.0 * math.pi * sample2.y)
        lobe_local = mi.Vector3f(sin_a * cos_phi, sin_a * sin_phi, cos_a)
        mirror = mi.Vector3f(-si.wi.x, -si.wi.y, si.wi.z)
        wo_spec = mi.Frame3f(mirror).to_world(lobe_local)
        wo_diff = mi.warp.square_to_cosine_hemisphere(sample2)

        bs = mi.BSDFSample3f()
        bs.wo = dr.select(choose_spec, wo_spec, wo_diff)
        bs.eta = 1.0
        bs.sampled_component = dr.select(choose_spec, mi.UInt32(1), mi.UInt32(0))
        bs.sampled_type = dr.select(choose_spec, mi.UInt32(+GLOSSY), mi.UInt32(+DIFFUSE))

        value = self._eval(kd, ks, si, bs.wo)
        bs.pdf = self._pdf(kd, ks, si, bs.wo)
        ok = active & (cos_i > 0.0) & (mi.Frame3f.cos_theta(bs.wo) > 0.0) & (bs.pdf > 0.0)
        bs.pdf = dr.select(ok, bs.pdf, 0.0)
        weight = dr.select(ok, value / dr.maximum(bs.pdf, 1e-30), 0.0)
        return bs, weight

    def eval_diffuse_reflectance(self, si, active=True):
        return self.kd.eval(si, active)

    def traverse(self, callback):
        callback.put("kd", self.kd, mi.ParamFlags.Differentiable)
        callback.put("ks", self.ks, mi.ParamFlags.Differentiable)
        callback.put("shininess", self.shininess, mi.ParamFlags.NonDifferentiable)

    def parameters_changed(self, keys=()):
        self._check()

    def to_string(self):
        return (
            f"PhongBSDF[\n  kd = {self.kd},\n  ks = {self.ks},\n  shininess = {self.shininess}\n]"
        )


def register() -> str:
    """Register ``lc_phong`` with Mitsuba (only the first call does); returns its name."""
    return register_plugin("bsdf", PLUGIN_NAME, lambda props: PhongBSDF(props))
