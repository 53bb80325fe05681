"""Rungs R0 and R0E's integrator: direct light from every emitter, summed per sample.

R0 is the path tracer's side of validation
(docs/design.md#r0-the-matched-reference): each area light is
replaced by its ``center`` stand-in (:func:`compare.render.compile.compile_scene`
with ``area_lights="center"``), the material is the Phong BSDF, the transport
is direct light only. Mitsuba's ``direct`` integrator picks one emitter at
random per sample; where only a few of a pixel's samples land on a surface
that makes the pixel's estimate heavy-tailed (all of them may pick an unlit
light: a zero with "zero variance") and a per-pixel z-test loses its
calibration. This integrator instead takes one emitter sample from *every*
emitter per camera sample (Mitsuba's ``sample_direction``, its own shadow
ray, the BSDF's ``eval``) and returns their sum, so that ``moment`` gives
exact per-pixel moments of the sum in one pass like any other render.

Everything that makes its numbers is Mitsuba's (emitters, BSDFs,
intersection), none of it the Phong renderer's: that is what makes R0 an
independent reference. The one project rule it applies is the one of
docs/design.md#r0-the-matched-reference for sphere lights: their point
emitter sits inside the black shell of the
sphere, and its shadow rays stop at the shell (``shells``); the same for a
triangle emitter's lobe proxies, which its own black mesh does not shadow
(``owners``).

Conventions: ``ds.d`` (unit, world) points from the shading point toward the
emitter sample; ``bsdf.eval(ctx, si, wo)`` returns f cos(theta_o) with
``wo = si.to_local(ds.d)``; the emitter's sample weight is radiance over
the solid-angle pdf (for a point emitter I / r^2, for a ``spot`` I f(gamma) / r^2
with Mitsuba's own profile: spots need nothing here).

Transparent surfaces (``transparent=True``; the scene's materials with kt > 0
are Mitsuba's ``mask``, opacity 1 - kt): the camera ray goes on through each
one, as the Phong renderer's ``alpha`` mode does, at most
:data:`~compare.render.phong.TRANSPARENCY_DEPTH` times, its weight
multiplied by the surface's ``eval_null_transmission`` (kt); ``mask``'s
``eval`` already carries the 1 - kt of the surface's own reflection. Shadow
rays are scaled the same way, by ``eval_null_transmission`` of every surface
they pass, up to :data:`~compare.render.phong.SHADOW_CROSSINGS` of them
(opaque surfaces transmit 0).

The constant environment (docs/design.md#r0e-the-environment-rung): ``sky``
is the radiance a camera ray that misses sees (the Phong renderer's miss, in
every rung alike, so that what a miss sees lands in no step); ``sky_light``
(rung R0E, None in R0) also lights the surfaces with it as shadowed direct
light, the estimand of Mitsuba's ``direct`` for a ``constant`` emitter:

    L_sky(x, wi) = integral over the hemisphere of Le f(wi, wo) cos(theta_o) V(x, wo) dwo

with V = 1 where the ray from x along wo (world, pointing away from the
surface) meets nothing (through transparent surfaces: the product of their
kt, as for the lights' shadow rays), 0 where it meets any shape (the black
shapes of R0's area lights included, as their emitting shapes occlude the
sky in R1). One direction per surface point from Mitsuba's own BSDF
``sample`` (weight f cos / pdf, Mitsuba's convention), its shadow ray to
infinity: for a uniform sky that alone is an unbiased estimator with bounded
weights (a Lambertian surface's weight is kd exactly, only the visibility is
random), so no emitter sample and no MIS are needed; an environment map would
need both, as ``direct`` has them. A sample of the ``mask`` BSDF's null
component (straight through) is no reflection and weighs 0: the light through
a transparent surface is the camera ray's continuation (:meth:`_through`).
Wherever ``sky`` or ``sky_light`` is set, every surface point draws this
sample's three numbers, last of its draws, whether it uses them or not: R0
and R0E of one scene then draw the same random numbers for every light, and
their difference (the environment step) is the sky's term alone, without the
lights' noise.
"""

from __future__ import annotations

import math

from compare.backend import mitsuba, register_plugin
from compare.render.phong import SHADOW_CROSSINGS, TRANSPARENCY_DEPTH
from compare.render.compile import ENVMAP_LIGHT_SUFFIX
from compare.render.rays import continue_ray, transmittance

__all__ = ["MatchedDirectIntegrator", "PLUGIN_NAME"]

PLUGIN_NAME = "lc_matched_direct"

mi = mitsuba()
import drjit as dr  # noqa: E402  (after the backend has set the variant)


class MatchedDirectIntegrator(mi.SamplingIntegrator):
    """Direct light from every emitter per sample (module docstring).

    ``shells``: {emitter id: radius R} of point emitters inside a sphere's
    shell. ``aovs``: ``("ray",)`` adds the camera ray's direction as AOVs
    ``ray.x/y/z`` (the Phong renderer's ``ray`` mask: shared camera samples).
    """

    def __init__(self, props=None):
        super().__init__(props if props is not None else mi.Properties())
        self._shells = {}
        self._aovs = ()
        self._transparent = False
        self._owners = {}
        self._sky = None
        self._sky_light = None
        self._environment = None

    @classmethod
    def create(
        cls,
        *,
        shells: dict | None = None,
        aovs=(),
        transparent: bool = False,
        owners: dict | None = None,
        sky=None,
        sky_light=None,
        environment: str | None = None,
    ) -> "MatchedDirectIntegrator":
        """``owners``: {emitter id: shape id} of proxies that their own (black)
        original shape must not shadow (:func:`compare.render.compile.own_shells`);
        ``sky``: the (r, g, b) radiance a ray that misses sees (the scene's
        constant lights), as the Phong renderer shows it, directly or through
        transparent surfaces; ``sky_light``: the (r, g, b) radiance Le of the
        uniform environment that lights the surfaces as shadowed direct light
        (rung R0E; None: not lit by it, R0, whose Phong counterpart takes the
        sky as its ambient term). W/(m^2 sr) both. ``environment``: in a
        scene with an environment map (Mitsuba's ``envmap`` in the compile),
        ``"lights"`` (rung R0) lights the surfaces with the map's median-cut
        directional lights and not with the map, ``"map"`` (rung R0E) with
        the whole map as shadowed direct light (an emitter and a BSDF sample,
        MIS) and not with its lights; a ray that misses sees the map in both."""
        register_plugin("integrator", PLUGIN_NAME, lambda props: MatchedDirectIntegrator(props))
        integrator = mi.load_dict({"type": PLUGIN_NAME})
        integrator._shells = dict(shells or {})
        integrator._aovs = tuple(aovs)
        integrator._transparent = bool(transparent)
        integrator._owners = dict(owners or {})
        integrator._sky = tuple(sky) if sky is not None else None
        integrator._sky_light = _radiance(sky_light, "sky_light")
        if environment not in (None, "lights", "map"):
            raise ValueError(f"environment: expected None, 'lights' or 'map', got {environment!r}")
        integrator._environment = environment
        return integrator

    def aov_names(self):
        return ["ray.x", "ray.y", "ray.z"] if "ray" in self._aovs else []

    def sample(self, scene, sampler, ray, medium=None, active=True):
        si = scene.ray_intersect(ray, mi.RayFlags.All, True, active)
        valid = si.is_valid()
        result = self._direct(scene, sampler, si, ray, mi.Bool(active))
        if self._transparent:
            result = self._through(scene, sampler, si, ray, valid, result)
        aovs = [ray.d.x, ray.d.y, ray.d.z] if "ray" in self._aovs else []
        return result, valid, aovs

    def _through(self, scene, sampler, si, ray, valid, result):
        """``result`` plus the direct light seen through transparent surfaces:
        the camera ray goes on through each (at most TRANSPARENCY_DEPTH times),
        weighted by the product of their transmissions. A Dr.Jit loop, so that
        the lanes (and the CPU's vector packets of them) that met an opaque
        surface stop at once; unrolled, every lane paid for every crossing
        (2.3x Mitsuba's ``direct`` on glass_sphere against 1.3x, measured)."""

        def cond(sampler, result, throughput, current, current_ray, depth):
            return (throughput > 0.0) & (depth < TRANSPARENCY_DEPTH)

        def body(sampler, result, throughput, current, current_ray, depth):
            alive = throughput > 0.0
            current_ray = continue_ray(current, current_ray.d)
            current = scene.ray_intersect(current_ray, mi.RayFlags.All, False, alive)
            result += dr.select(
                alive, throughput * self._direct(scene, sampler, current, current_ray, alive), 0.0
            )
            alive &= current.is_valid()
            throughput = dr.select(alive, throughput * self._null(current, current_ray, alive), 0.0)
            return sampler, result, throughput, current, current_ray, depth + 1

        start = (
            sampler,
            mi.Color3f(result),
            self._null(si, ray, valid),
            si,
            mi.Ray3f(ray),
            dr.zeros(mi.UInt32, dr.width(si.p)),
        )
        return dr.while_loop(
            state=start,
            cond=cond,
            body=body,
            labels=("sampler", "result", "throughput", "si", "ray", "depth"),
            label="lc_matched_direct transparency",
        )[1]

    @staticmethod
    def _shape_id(emitter) -> str:
        """The id of the shape an area emitter sits on (the scene key), else its own."""
        shape = emitter.get_shape() if hasattr(emitter, "get_shape") else None
        return shape.id() if shape is not None else emitter.id()

    @staticmethod
    def _null(si, ray, active):
        """The fraction that passes the surface straight on (mi.Float):
        ``eval_null_transmission`` (kt for ``mask``, 0 for opaque BSDFs)."""
        return dr.select(active, si.bsdf(ray).eval_null_transmission(si, active)[0], 0.0)

    def _direct(self, scene, sampler, si, ray, active):
        """Emitted radiance seen at ``si`` (the sky where the ray missed) plus one
        emitter sample from every emitter, for the lanes in ``active``."""
        valid = active & si.is_valid()
        result = dr.zeros(mi.Color3f, dr.width(si.p))
        # A camera ray that hits an emitter sees its radiance (masked from
        # comparisons); one that misses sees the environment map, if any (the
        # constant sky is added below: the center compile has no emitter for it).
        seen = valid if self._environment is None else active
        result += dr.select(seen, si.emitter(scene).eval(si, seen), 0.0)
        if self._sky is not None:
            result += dr.select(active & ~si.is_valid(), mi.Color3f(self._sky), 0.0)
        bsdf = si.bsdf(ray)
        ctx = mi.BSDFContext()
        for emitter in scene.emitters():
            if _is_environment(emitter):
                continue  # sampled by _environment_direct (R0E), or not at all (R0)
            ds, weight = emitter.sample_direction(si, sampler.next_2d(valid), valid)
            lit = valid & (ds.pdf > 0.0)
            if self._environment == "map" and ENVMAP_LIGHT_SUFFIX in emitter.id():
                # R0E: the map's lights are replaced by the map; their numbers
                # are still drawn, so that R0 and R0E share every other light's
                lit &= False
            if mi.has_flag(emitter.flags(), mi.EmitterFlags.DeltaDirection):
                # a directional light is at infinity: its shadow rays are parallel
                # to its direction (spawn_ray_to its sample point 2 scene radii away
                # tilts them by offset / distance, 2e-5 rad, enough to move a
                # grazing light's shadow edges off the Phong renderer's)
                shadow = si.spawn_ray(ds.d)
            else:
                shadow = si.spawn_ray_to(ds.p)  # maxt = |p - o| (1 - eps)
            radius = self._shells.get(emitter.id())
            if radius is not None:
                shadow.maxt = (dr.norm(ds.p - shadow.o) - radius) * (1.0 - mi.math.ShadowEpsilon)
            f = bsdf.eval(ctx, si, si.to_local(ds.d), lit)
            owner = self._owners.get(self._shape_id(emitter))
            if owner is not None:  # not shadowed by its own mesh
                own = next(sh for sh in scene.shapes() if sh.id() == owner)
                owner = dr.reinterpret_array(mi.UInt32, mi.ShapePtr(own))[0]
            if owner is not None and not self._transparent:
                first = scene.ray_intersect(shadow, mi.RayFlags.Minimal, False, lit)
                same = dr.reinterpret_array(mi.UInt32, first.shape) == owner
                lit &= ~first.is_valid() | same
                result += dr.select(lit, f * weight, 0.0)
            elif self._transparent:
                passed = self._transmittance(scene, shadow, lit, owner)
                result += dr.select(lit, passed * f * weight, 0.0)
            else:
                lit &= ~scene.ray_test(shadow, lit)
                result += dr.select(lit, f * weight, 0.0)
        if self._sky is not None or self._sky_light is not None:
            # drawn in R0 too (module docstring): R0 and R0E share every light's numbers
            u1, u2 = sampler.next_1d(valid), sampler.next_2d(valid)
            if self._sky_light is not None:
                result += self._sky_direct(scene, si, bsdf, ctx, u1, u2, valid)
        if self._environment is not None:
            # drawn in R0 too, for the same reason
            u1, u2, ue = sampler.next_1d(valid), sampler.next_2d(valid), sampler.next_2d(valid)
            if self._environment == "map":
                result += self._environment_direct(scene, si, bsdf, ctx, (u1, u2, ue), valid)
        return result

    def _visible(self, scene, ray, active):
        """1 where ``ray`` (to infinity) meets nothing, through transparent
        surfaces the product of their kt; 0 where it meets a shape."""
        if self._transparent:
            return self._transmittance(scene, ray, active)
        return dr.select(scene.ray_test(ray, active), 0.0, 1.0)

    def _environment_direct(self, scene, si, bsdf, ctx, numbers, active):
        """One sample of the environment map's shadowed direct light at ``si``,
        the estimator of Mitsuba's ``direct`` for an ``envmap``: an emitter
        sample (``sample_direction``, weight L / p_e) and a BSDF sample
        (weight f cos / p_b, times L), each shadow-tested to infinity and
        weighted by the power heuristic p^2 / (p_e^2 + p_b^2) (Veach 1997,
        ch. 9). Directions are world vectors pointing away from the surface;
        ``bsdf.eval`` returns f cos(theta_o); ``envmap.eval`` reads ``-si.wi``."""
        u1, u2, ue = numbers
        env = scene.environment()
        n = dr.width(si.p)
        # the emitter sample
        ds, weight = env.sample_direction(si, ue, active)
        lit = active & (ds.pdf > 0.0)
        wo = si.to_local(ds.d)
        f = bsdf.eval(ctx, si, wo, lit)
        p_b = bsdf.pdf(ctx, si, wo, lit)
        mis = dr.square(ds.pdf) / (dr.square(ds.pdf) + dr.square(p_b))
        seen = self._visible(scene, si.spawn_ray(ds.d), lit)
        result = dr.select(lit, seen * f * weight * mis, 0.0)
        # the BSDF sample (a null one, straight through, is no reflection)
        bs, weight = bsdf.sample(ctx, si, u1, u2, active)
        reflect = active & (bs.pdf > 0.0) & ~mi.has_flag(bs.sampled_type, mi.BSDFFlags.Null)
        direction = si.to_world(bs.wo)
        sky = dr.zeros(mi.SurfaceInteraction3f, n)
        sky.wi = -direction
        sky.wavelengths = si.wavelengths
        toward = dr.zeros(mi.DirectionSample3f, n)
        toward.d = direction
        p_e = env.pdf_direction(si, toward, reflect)
        mis = dr.square(bs.pdf) / (dr.square(bs.pdf) + dr.square(p_e))
        seen = self._visible(scene, si.spawn_ray(direction), reflect)
        radiance = env.eval(sky, reflect)
        result += dr.select(reflect, seen * weight * radiance * mis, 0.0)
        return result

    def _sky_direct(self, scene, si, bsdf, ctx, u1, u2, active):
        """One sample of the uniform sky's shadowed direct light at ``si``
        (module docstring): Le (f cos / pdf) V along a direction from the
        BSDF's ``sample``; 0 for a null (pass-through) sample."""
        bs, weight = bsdf.sample(ctx, si, u1, u2, active)
        reflect = active & (bs.pdf > 0.0) & ~mi.has_flag(bs.sampled_type, mi.BSDFFlags.Null)
        shadow = si.spawn_ray(si.to_world(bs.wo))  # maxt infinite: the sky
        if self._transparent:
            passed = self._transmittance(scene, shadow, reflect)
        else:
            passed = dr.select(scene.ray_test(shadow, reflect), 0.0, 1.0)
        return dr.select(reflect, passed * weight * mi.Color3f(self._sky_light), 0.0)

    @staticmethod
    def _transmittance(scene, ray, active, owner=None):
        """Product of ``eval_null_transmission`` over the surfaces ``ray`` meets
        before its maxt (0 after SHADOW_CROSSINGS of them); ``owner`` (a shape
        id) ends the ray where it meets that shape."""
        return transmittance(
            scene,
            ray,
            active,
            lambda si, r, hit: si.bsdf(r).eval_null_transmission(si, hit)[0],
            cap=SHADOW_CROSSINGS,
            owner=owner,
        )

    def to_string(self):
        return (
            f"MatchedDirectIntegrator[shells = {self._shells}, sky = {self._sky}, "
            f"sky_light = {self._sky_light}]"
        )


def _is_environment(emitter) -> bool:
    """An environment emitter (infinitely far, not a single direction: an
    ``envmap`` or a ``constant``), as opposed to a ``directional`` one."""
    flags = emitter.flags()
    return mi.has_flag(flags, mi.EmitterFlags.Infinite) and not mi.has_flag(
        flags, mi.EmitterFlags.DeltaDirection
    )


def _radiance(value, what: str):
    """``value`` as an (r, g, b) tuple of finite radiances >= 0, W/(m^2 sr)
    (None stays None); ValueError naming ``what`` otherwise."""
    if value is None:
        return None
    try:
        rgb = tuple(float(c) for c in value)
    except (TypeError, ValueError):
        rgb = ()
    if len(rgb) != 3 or not all(math.isfinite(c) and c >= 0.0 for c in rgb):
        raise ValueError(
            f"{what}: expected three finite radiances >= 0 (r, g, b), W/(m^2 sr); got {value!r}"
        )
    return rgb
