"""The Phong renderer's named choices, constants and light records.

The lowest layer of the renderer: :mod:`compare.render.phong` (options and
how to run it) and :mod:`compare.render.phong_integrator` (the Mitsuba
integrator) both import from here, and this module imports neither, so the
two do not import each other. Callers import these names from
:mod:`compare.render.phong`, which re-exports them; the integrator reads the
unroll limits here, at trace time (a test patches them here).

Importing this module does not start Mitsuba.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from compare.scene import Scene
from compare.scene.emitters import (
    center_lobes,
    center_point,
    emitter_geometry,
    parse_strategy,
    stratified_points,
)

__all__ = [
    "MODELS",
    "SHADOWS",
    "SHADING_MODES",
    "AMBIENT_MODES",
    "TRANSPARENCY_MODES",
    "TRANSPARENT_SHADOWS",
    "TRANSPARENCY_DEPTH",
    "SHADOW_CROSSINGS",
    "FLOAT32_MAX",
    "UNROLL_LIMIT",
    "UNROLL_LIMIT_TRANSPARENT",
    "MASKS",
    "PointSource",
    "Spot",
    "DirectionalSource",
    "scene_sources",
    "area_sources",
    "ENVIRONMENT_MODES",
    "MAX_ENVIRONMENT_LIGHTS",
    "parse_environment",
    "environment_sources",
]

MODELS = ("phong", "blinn", "normalized")
SHADOWS = ("none", "hard")
#: Which normal / where the model is evaluated (:class:`~compare.render.phong.PhongOptions` ``shading``).
SHADING_MODES = ("phong", "flat", "gouraud")
AMBIENT_MODES = ("scene", "off")
#: How the Phong renderer takes an environment map (``PhongOptions.environment``;
#: docs/design.md#environment-maps): ``lights:N`` its median-cut directional
#: lights with the variant's shadows (the chain variants, as rung R0),
#: ``ambient`` its mean radiance as an ambient Ia (added to the scene's, when
#: the variant's ambient is ``scene``), ``ibl`` image-based lighting as games
#: do it, unshadowed: nine spherical-harmonic coefficients' irradiance for the
#: diffuse term (Ramamoorthi and Hanrahan 2001) and Phong-lobe prefiltered maps
#: for the specular one (Miller and Hoffman 1984; Heidrich and Seidel 1999).
ENVIRONMENT_MODES = ("lights:N", "ambient", "ibl")
#: The most median-cut lights a ``lights:N`` strategy may ask for.
MAX_ENVIRONMENT_LIGHTS = 1024
#: How light passes a transparent surface (kt > 0) (``PhongOptions.transparency``).
TRANSPARENCY_MODES = ("opaque", "alpha", "refract")
#: What a shadow ray does at a transparent surface (``PhongOptions.transparent_shadows``).
TRANSPARENT_SHADOWS = ("scaled", "blocked")
#: Transparent surfaces a camera ray passes (alpha) or refractions it takes
#: (refract) by default; rung R0 passes the same number (:mod:`compare.render.matched`).
TRANSPARENCY_DEPTH = 4
#: A shadow ray passes at most this many transparent surfaces (scaling by
#: each one's kt); one more counts as blocked. R0 uses the same cap.
SHADOW_CROSSINGS = 8

#: The largest finite float32: the renderer computes in float32.
FLOAT32_MAX = float(np.finfo(np.float32).max)

#: Up to this many point sources of one kind (an area-light strategy's points;
#: the scene's point lights of one spot / attenuation configuration; its
#: directional lights) are unrolled into the kernel; more run in a symbolic
#: Dr.Jit loop over arrays of their parameters, so that the kernel does not
#: grow with the number of lights. The integrator reads it here at trace time
#: (tests patch ``compare.render.phong_options.UNROLL_LIMIT``).
UNROLL_LIMIT = 16
#: The same for an area-light strategy's points in a scene with transparent
#: surfaces, where each point's shadow test holds a walk through them: a
#: smaller kernel runs faster there (obj_table's Phong pass went from 3.7 to
#: 2.5 x its bare ray casts, bench_comparison's measure, one thread). The image
#: is the same bit for bit: a strategy's points are summed in the same order.
UNROLL_LIMIT_TRANSPARENT = 1

#: Per-pixel masks the Phong pass can write beside its images, each the mean
#: over the pixel's samples of per-sample AOV channels:
#: ``emitter``     1 where the camera ray hits an area light's shape (either side)
#:                 or sees the sky or an environment map past every shape;
#: ``ka``          (3) the ambient coefficient hit, 0 off surfaces (what Ia multiplies);
#: ``visibility``  (2) ``visible``: the unoccluded fraction of the area lights'
#:                 ``samples:N`` points that the surface faces and that face it,
#:                 ``facing``: 1 where there is at least one such point;
#:                 the pixel's visibility is visible / facing;
#: ``ray``         (3) the camera ray's direction (shows shared camera samples).
MASKS = {
    "emitter": ("emitter",),
    "ka": ("ka.R", "ka.G", "ka.B"),
    "visibility": ("visible", "facing"),
    "ray": ("ray.x", "ray.y", "ray.z"),
}


# ----------------------------------------------------------------------------
# Lights as the renderer sees them
# ----------------------------------------------------------------------------


@dataclass(frozen=True)
class PointSource:
    """A point light at ``position`` (world, m).

    ``intensity`` (RGB, W/sr): isotropic, or with ``normal`` (unit, the side
    that emits) the peak of the lobe I(w) = intensity max(0, normal.w), w the
    unit direction from the light toward the receiver. ``radius`` > 0: the
    light is a sphere light's centre and shadow rays stop at the sphere.
    ``spot``: a :class:`Spot` profile (the intensity is then its peak);
    ``attenuation``: OpenGL's (kc, kl, kq) replacing the inverse square
    (:func:`~compare.shading.phong.attenuated_light_term`), None for 1 / r^2.
    ``owner``: the index in ``scene.lights`` of the triangle emitter whose
    ``center`` lobe this is: its own shape does not shadow it.
    """

    position: tuple
    intensity: tuple
    normal: tuple | None = None
    radius: float = 0.0
    spot: "Spot | None" = None
    attenuation: tuple | None = None
    owner: int | None = None


@dataclass(frozen=True)
class Spot:
    """A point source's spot profile: I f(gamma) toward a receiver, cos(gamma) = axis.w.

    ``axis`` (unit, world): where the spot points; ``cutoff`` / ``beam``:
    cutoff angle and beam width in radians; ``exponent``: the opengl
    falloff's e; ``falloff``: ``"mitsuba"`` or ``"opengl"``
    (:func:`~compare.shading.phong.spot_falloff_mitsuba`,
    :func:`~compare.shading.phong.spot_falloff_opengl`)."""

    axis: tuple
    cutoff: float
    beam: float
    exponent: float = 0.0
    falloff: str = "mitsuba"


@dataclass(frozen=True)
class DirectionalSource:
    """A distant light travelling along ``direction`` (unit), irradiance E0 (RGB, W/m^2)."""

    direction: tuple
    irradiance: tuple


def _t(x) -> tuple:
    return tuple(float(v) for v in np.asarray(x, dtype=np.float64).ravel())


def scene_sources(scene: Scene) -> list:
    """The scene's point and directional lights as renderer records."""
    out = []
    for light in scene.lights:
        if light.type == "point":
            out.append(
                PointSource(_t(light.position), _t(light.intensity), attenuation=light.attenuation)
            )
        elif light.type == "spot":
            spot = Spot(
                _t(light.direction),
                math.radians(light.cutoff_angle),
                math.radians(light.beam_width),
                float(light.spot_exponent),
                light.falloff,
            )
            out.append(
                PointSource(
                    _t(light.position),
                    _t(light.intensity),
                    spot=spot,
                    attenuation=light.attenuation,
                )
            )
        elif light.type == "directional":
            out.append(DirectionalSource(_t(light.direction), _t(light.irradiance)))
    return out


def parse_environment(text: str):
    """``"lights:16"`` -> ("lights", 16); ``"ambient"`` -> ("ambient", 0).
    ``ValueError`` naming the accepted forms (1 <= N <= :data:`MAX_ENVIRONMENT_LIGHTS`)."""
    if text in ("ambient", "ibl"):
        return text, 0
    if isinstance(text, str) and text.startswith("lights:"):
        try:
            n = int(text.split(":", 1)[1])
        except ValueError:
            n = 0
        if 1 <= n <= MAX_ENVIRONMENT_LIGHTS:
            return "lights", n
    raise ValueError(
        f"environment: found {text!r}, expected 'lights:N' (1 <= N <= "
        f"{MAX_ENVIRONMENT_LIGHTS}), 'ambient' or 'ibl'"
    )


def environment_sources(scene: Scene, environment: str) -> tuple:
    """The scene's environment maps as the ``environment`` strategy lights them:
    their median-cut :class:`DirectionalSource` records for ``lights:N``
    (:func:`compare.render.environment.environment_lights`), none otherwise."""
    kind, n = parse_environment(environment)
    if kind != "lights":
        return ()
    from compare.render.environment import environment_lights  # noqa: PLC0415 - it imports this module

    return tuple(s for light in scene.lights_of("envmap") for s in environment_lights(light, n))


def area_sources(scene: Scene, area_lights: str) -> list:
    """The scene's area lights as point lights, by ``area_lights`` strategy."""
    kind, count = parse_strategy(area_lights)
    out = []
    for index, light in enumerate(scene.lights):
        if light.type != "area":
            continue
        le = np.asarray(light.radiance, dtype=np.float64)
        geo = emitter_geometry(light.shape)
        if kind == "center":
            if geo.lobes:  # a triangle emitter: one point per lobe
                out.extend(
                    PointSource(_t(p), _t(le * a), _t(n), owner=index)
                    for p, n, a in center_lobes(geo)
                )
            elif geo.kind == "sphere":
                out.append(
                    PointSource(
                        _t(geo.centroid), _t(le * math.pi * geo.radius**2), None, float(geo.radius)
                    )
                )
            else:
                out.append(PointSource(_t(center_point(geo)), _t(le * geo.area), _t(geo.normal)))
        else:
            pos, normals, area = stratified_points(light.shape, count)
            out.extend(PointSource(_t(p), _t(le * area), _t(nk)) for p, nk in zip(pos, normals))
    return out
