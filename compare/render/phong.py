"""The project's Phong / Blinn-Phong renderer: options, lights, and how to run it.

The renderer is a Mitsuba integrator (:mod:`compare.render.phong_integrator`)
run like every other render (:func:`compare.render.passes.run_moment`): the
camera, the film, the sampler and the sub-pixel sample positions are
Mitsuba's, hits come from ``scene.ray_intersect`` and shadow tests from
``scene.ray_test`` on the scene of ``compile_scene(scene, area_lights="area")``
(emitter shapes included). Shading is :mod:`compare.shading`'s, through the
:class:`~compare.shading.model.ShadingModel` it is given.

Models (:class:`PhongOptions` ``model``), per surface hit, all vectors world
space and pointing away from the surface (``n`` shading normal, ``l`` toward
the light, ``v = -ray.d`` toward the eye):

``"phong"``       L = Ia ka + sum_i I_i [kd max(0, n.l) + ks max(0, r.v)^n]
``"blinn"``       as ``phong`` with (r.v) replaced by (n.h)
``"normalized"``  L = Ia ka + sum_i f(l, v) E_i,
                  f = kd / pi + ks' (n + 2) / (2 pi) max(0, r.v)^n

with Phong's light term I_i = I / (pi r^2) (point light of intensity I in
W/sr at distance r) or E0 / pi (directional light, irradiance E0), and the
irradiance E_i = I max(0, n.l) / r^2 or E0 max(0, n.l). No specular term
where n.l <= 0. ks' = min(ks, 1 - kd) per channel: the energy-conserving BRDF
never reflects more than it receives (:attr:`~compare.scene.model.Material.conserving_ks`);
the classic models use ks as given. Ambient Ia ka is added at every surface
hit in every model (``ambient="off"`` removes it).

Lights: any number of point, spot, directional and area lights. A spot is a
point light of peak intensity I times its angular factor f(gamma)
(:class:`Spot`); a point or spot light's ``attenuation`` (kc, kl, kq)
replaces the inverse square by 1 / (kc + kl d + kq d^2). Both Phong-only
choices (the ``opengl`` falloff, attenuation) shape the classic and Blinn
models; the normalized model keeps Mitsuba's spot profile and 1 / r^2, as
R0 does. An area light is
turned into point lights by the ``area_lights`` strategy
(:mod:`compare.scene.emitters`): ``center`` (one lobe Le A max(0, ne.w) at
the centroid; a sphere: isotropic Le pi R^2 at its centre, its shadow rays
stopping at the sphere's surface; a mesh or cube: a lobe per group of its
triangles' normals, not shadowed by its own shape) or ``samples:N`` (N lobes Le (A / N)
max(0, ne_k.w) at stratified points). With ``shadows="hard"`` each point
light gets one shadow ray (``si.spawn_ray_to``), each directional light an
infinite one; emitter shapes occlude like any geometry.

Back faces: every material is two-sided, as Mitsuba's ``twosided`` adapter
that :mod:`compare.render.compile` wraps around every BSDF: the shading
normal is flipped toward the viewer when n.v < 0. The exception is a
:attr:`~compare.scene.model.Material.one_sided` material (an imported BSDF
not inside ``twosided``, one-sided in R3): its back face is black (no
diffuse, specular or ambient term), as in every rung. Emitters are one-sided: a
camera ray hitting an emitter's front returns its radiance Le, the back
returns 0. A ray that hits nothing returns 0.

One pass, many images: :func:`render_phong_pass` renders any number of
variants (a :class:`PhongOptions` each) and per-pixel masks in one Mitsuba
render, sharing every camera ray, hit and shadow ray among them; each
variant comes back as a :class:`~compare.render.passes.Render` with its own
per-pixel XYZ moments. :func:`render_phong` is the one-variant case.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from compare.backend import require_vectorized
from compare.registry import resolve
from compare.render.compile import compile_scene
from compare.render.passes import MAX_SAMPLES_PER_PASS, Render, moment_source, run_moment

# The names and light records shared with the integrator live one layer down
# (compare.render.phong_options), so that the two modules do not import each other.
from compare.render.phong_options import (
    AMBIENT_MODES,
    FLOAT32_MAX,
    MASKS,
    MODELS,
    SHADING_MODES,
    SHADOW_CROSSINGS,
    SHADOWS,
    TRANSPARENCY_DEPTH,
    TRANSPARENCY_MODES,
    TRANSPARENT_SHADOWS,
    UNROLL_LIMIT,
    DirectionalSource,
    PointSource,
    Spot,
    area_sources,
    parse_environment,
    scene_sources,
)
from compare.render.environment import DEFAULT_LIGHTS, environment_mean
from compare.scene import Scene
from compare.scene.emitters import parse_strategy
from compare.shading.model import TRUE, ShadingModel

__all__ = [
    "PhongOptions",
    "PointSource",
    "Spot",
    "DirectionalSource",
    "render_phong",
    "render_phong_pass",
    "PhongPass",
    "MASKS",
    "MODELS",
    "SHADOWS",
    "SHADING_MODES",
    "UNROLL_LIMIT",
    "TRANSPARENCY_MODES",
    "TRANSPARENT_SHADOWS",
    "TRANSPARENCY_DEPTH",
    "SHADOW_CROSSINGS",
    "scene_sources",
    "area_sources",
]

# ----------------------------------------------------------------------------
# Options
# ----------------------------------------------------------------------------


@dataclass(frozen=True)
class PhongOptions:
    """How the Phong renderer shades.

    ``model``: ``"phong"`` (classic), ``"blinn"`` or ``"normalized"`` (the
    energy-normalized BRDF). ``shadows``: ``"none"`` or ``"hard"``.
    ``area_lights``: ``"center"`` or ``"samples:N"``. ``ambient``:
    ``"scene"`` (the scene's total Ia), ``"off"`` or an (r, g, b) tuple of Ia
    in radiance units.

    ``shading`` (the lecture's shading step, how colours reach pixels):
    ``"phong"`` (default) evaluates the model at every hit with the
    interpolated shading normal; ``"flat"`` with the geometric (face) normal
    ``si.n``; ``"gouraud"`` evaluates it at a mesh triangle's three vertices
    (their positions and vertex normals, shadow rays from the vertices, the
    view vector from each vertex toward the camera ray's origin) and
    interpolates the colours barycentrically at the hit. Shapes that are not
    scene meshes (sphere, rectangle, disk, cube) shade as ``"phong"`` in
    ``"gouraud"`` mode. Ambient is constant per material, so it is the same
    in every mode. Normals are always flipped toward the eye (two-sided; a
    one-sided material's back face is black, module docstring).

    ``transparency`` (surfaces with ``transmission`` kt > 0; the lecture's
    transparency, Whitted 1980 without Fresnel): ``"opaque"`` ignores kt
    (shadows too: the image is the scene's with kt = 0);
    ``"alpha"`` (default; fixed-function blending) returns (1 - kt) L_local +
    kt L_behind, L_behind along the same ray straight through the surface;
    ``"refract"`` the same with L_behind along the ray refracted by Snell's
    law (eta = 1 / ior entering the front face, ior leaving; total internal
    reflection mirrors the ray). L_local is the surface's own colour (its
    lights and ambient). At most ``depth`` transparent surfaces (alpha) or
    refractions (refract) per camera ray; beyond, the kt part is black.
    Surfaces behind a transparent one shade with their interpolated normals
    whatever ``shading`` says. ``transparent_shadows``: ``"scaled"`` (default)
    multiplies a shadow ray by kt at each transparent surface it passes,
    straight through (at most :data:`SHADOW_CROSSINGS`), which is what the
    alpha model traced physically (rungs R0-R2) does, so the default keeps
    validation exact; ``"blocked"`` lets every surface cast a full shadow, as
    an OpenGL shadow map does.
    """

    model: str = "phong"
    shadows: str = "hard"
    area_lights: str = "center"
    ambient: str | tuple = "scene"
    shading: str = "phong"
    transparency: str = "alpha"
    transparent_shadows: str = "scaled"
    depth: int = TRANSPARENCY_DEPTH
    environment: str = f"lights:{DEFAULT_LIGHTS}"

    def __post_init__(self):
        for name, choices in (
            ("model", MODELS),
            ("shadows", SHADOWS),
            ("shading", SHADING_MODES),
            ("transparency", TRANSPARENCY_MODES),
            ("transparent_shadows", TRANSPARENT_SHADOWS),
        ):
            resolve(choices, getattr(self, name), what=name)
        if (
            isinstance(self.depth, bool)
            or not isinstance(self.depth, int)
            or not 1 <= self.depth <= 64
        ):
            raise ValueError(f"depth must be an integer from 1 to 64, got {self.depth!r}")
        parse_strategy(self.area_lights)  # raises ValueError with its own message
        if parse_environment(self.environment)[0] == "ibl" and self.model == "blinn":
            raise ValueError(
                "environment 'ibl' needs model 'phong' or 'normalized': its prefiltered maps "
                "hold Phong's (r.v)^n lobe, not Blinn's (n.h)^n"
            )
        a = self.ambient
        if isinstance(a, str):
            if a not in AMBIENT_MODES:
                raise ValueError(f"ambient must be 'scene', 'off' or an (r, g, b) tuple, got {a!r}")
        else:
            try:
                values = tuple(float(x) for x in a)
            except (TypeError, ValueError):
                raise ValueError(
                    f"ambient must be 'scene', 'off' or an (r, g, b) tuple, got {a!r}"
                ) from None
            if len(values) != 3 or not all(0.0 <= x <= FLOAT32_MAX for x in values):
                raise ValueError(
                    f"ambient Ia must be 3 values >= 0, finite in float32 "
                    f"(<= {FLOAT32_MAX:.4g}), got {a!r}"
                )
            object.__setattr__(self, "ambient", values)

    @classmethod
    def from_strings(
        cls,
        *,
        model: str = "phong",
        shadows: str = "hard",
        area_lights: str = "center",
        ambient: str = "scene",
        shading: str = "phong",
        transparency: str = "alpha",
        transparent_shadows: str = "scaled",
        depth: int = TRANSPARENCY_DEPTH,
    ) -> "PhongOptions":
        """Options from command-line strings; ``ambient`` is ``scene``, ``off``,
        one value (``"0.1"``: grey) or three (``"0.1,0.2,0.3"``).
        Raises ``ValueError`` naming the bad value."""
        text = ambient.strip()
        if text in AMBIENT_MODES:
            value = text
        else:
            parts = [p.strip() for p in text.split(",")]
            try:
                numbers = [float(p) for p in parts]
            except ValueError:
                raise ValueError(
                    f"--ambient: found {ambient!r}, expected 'scene', 'off', a number "
                    "or three comma-separated numbers (r,g,b)"
                ) from None
            if len(numbers) not in (1, 3):
                raise ValueError(
                    f"--ambient: found {len(numbers)} numbers in {ambient!r}, "
                    "expected 1 or 3 (r,g,b)"
                )
            value = tuple(numbers * 3 if len(numbers) == 1 else numbers)
        return cls(
            model=model,
            shadows=shadows,
            area_lights=area_lights,
            ambient=value,
            shading=shading.strip(),
            transparency=transparency.strip(),
            transparent_shadows=transparent_shadows.strip(),
            depth=depth,
        )

    def ambient_ia(self, scene: Scene) -> tuple:
        """The ambient Ia (r, g, b) these options give for ``scene``: with
        ``ambient = "scene"`` the scene's (:attr:`~compare.scene.model.Scene.ambient`),
        plus, with ``environment = "ambient"``, each environment map's mean
        radiance (its power over 4 pi, times its ``scale``)."""
        if self.ambient == "scene":
            total = np.asarray(scene.ambient, np.float64)
            if self.environment == "ambient":
                for light in scene.lights_of("envmap"):
                    total = total + environment_mean(light)
            return tuple(float(x) for x in total)
        if self.ambient == "off":
            return (0.0, 0.0, 0.0)
        return tuple(self.ambient)

    def as_dict(self) -> dict:
        return {
            "model": self.model,
            "shadows": self.shadows,
            "area_lights": self.area_lights,
            "ambient": self.ambient if isinstance(self.ambient, str) else list(self.ambient),
            "shading_mode": self.shading,
            "transparency": self.transparency,
            "transparent_shadows": self.transparent_shadows,
            "depth": self.depth,
            "environment": self.environment,
        }


# ----------------------------------------------------------------------------
# Running it
# ----------------------------------------------------------------------------


@dataclass(frozen=True)
class PhongPass:
    """The result of :func:`render_phong_pass`: ``renders[key]`` per variant
    (image and XYZ moments), ``masks[name]`` per requested mask ((H, W) or
    (H, W, k) float64 per-pixel means, see :data:`MASKS`; ``visibility`` is
    already the ratio visible / facing, NaN where nothing faces an area
    light), ``seconds`` of the one render, and the ``ray`` directions if asked."""

    renders: dict
    masks: dict
    seconds: float


def _phong_compile(scene: Scene):
    return compile_scene(scene, materials="phong", area_lights="area")


def render_phong_pass(
    scene: Scene,
    variants: dict,
    *,
    spp: int | None = None,
    seed: int | None = None,
    masks=(),
    visibility_samples: int = 16,
    shading: ShadingModel = TRUE,
    compiled=None,
    progress: bool = False,
    label: str | None = None,
    max_samples_per_pass: int = MAX_SAMPLES_PER_PASS,
    batched=None,
) -> PhongPass:
    """Render every variant of ``variants`` ({key: PhongOptions}) and the
    ``masks`` (names of :data:`MASKS`) of ``scene`` in one Mitsuba render.

    ``spp`` / ``seed`` default to the scene's; the camera samples are those of
    every other render of the scene with the same seed and spp
    (:mod:`compare.render.passes`). ``visibility_samples``: N of the
    ``samples:N`` points behind the ``visibility`` mask. ``shading``: the
    illumination model (validation passes a deliberately wrong one).
    ``compiled``: a :class:`~compare.render.compile.CompiledScene` of this scene
    with ``area_lights="area"`` to reuse (its materials do not matter).
    ``batched``: the variant keys whose renders carry batch means
    (:mod:`compare.render.batches`; default all): each batched colour adds
    three atomic adds per sample (+4 ms of 36 ms on lambert_plane at preview,
    measured), so the comparison asks for those it reads
    (:data:`compare.analysis.comparison.BATCHED_VARIANTS`).
    """
    require_vectorized("the Phong renderer")
    from compare.render.phong_integrator import PhongIntegrator  # noqa: PLC0415 - it starts Mitsuba, which importing this module must not

    if not variants:
        raise ValueError("render_phong_pass needs at least one variant")
    for key, options in variants.items():
        if not isinstance(options, PhongOptions):
            raise TypeError(
                f"variant {key!r}: options must be a PhongOptions, got {type(options).__name__}"
            )
    unknown = [m for m in masks if m not in MASKS]
    if unknown:
        raise ValueError(f"unknown mask(s) {unknown}; expected some of {', '.join(MASKS)}")
    spp = int(spp or scene.render.spp)
    seed = int(scene.render.seed if seed is None else seed)
    if spp < 1:
        raise ValueError(f"spp must be >= 1, got {spp}")
    compiled = compiled or _phong_compile(scene)
    if compiled.area_lights != "area":
        raise ValueError(
            "the Phong renderer needs a scene compiled with area_lights='area' "
            f"(emitter shapes present), got {compiled.area_lights!r}"
        )
    integrator = PhongIntegrator.for_scene(
        compiled,
        variants,
        masks=tuple(masks),
        visibility_samples=visibility_samples,
        shading=shading,
    )
    first = next(iter(variants))  # the integrator's own colour; the others are AOVs

    def prefix(key):
        return None if integrator.source(key) == first else integrator.source(key)

    # every variant's colour in batches, shared ones once (compare.render.batches)
    sources = tuple(
        dict.fromkeys(moment_source(prefix(k)) for k in (variants if batched is None else batched))
    )
    out = run_moment(
        compiled.mi_scene,
        integrator,
        spp=spp,
        seed=seed,
        progress=progress,
        label=label or f"{scene.name} phong",
        max_samples_per_pass=max_samples_per_pass,
        batch_sources=sources,
    )
    # A variant that renders like an earlier one in this scene reads that one's image.
    renders = {
        key: out.render(
            {
                "renderer": "phong",
                **options.as_dict(),
                "ambient_ia": list(options.ambient_ia(scene)),
                "shading": shading.name,
            },
            prefix=prefix(key),
        )
        for key, options in variants.items()
    }
    found = {}
    for name in masks:
        values = out.channels([f"nested.{c}" for c in MASKS[name]])
        if name == "visibility":
            with np.errstate(invalid="ignore", divide="ignore"):
                facing = values[..., 1]
                values = np.where(facing > 0, values[..., 0] / np.maximum(facing, 1e-300), np.nan)
        elif values.shape[-1] == 1:
            values = values[..., 0]
        found[name] = values
    return PhongPass(renders, found, out.seconds)


def render_phong(
    scene: Scene,
    options: PhongOptions = PhongOptions(),
    *,
    spp: int | None = None,
    seed: int | None = None,
    shading: ShadingModel = TRUE,
    progress: bool = False,
    compiled=None,
    max_samples_per_pass: int = MAX_SAMPLES_PER_PASS,
    pixel_centers: bool = False,
) -> Render:
    """Render ``scene`` with the Phong renderer (module docstring): one variant.

    ``spp`` / ``seed`` default to the scene's render settings.
    ``pixel_centers``: one ray through each pixel's centre instead of the
    sampler's positions (deterministic, no moments; for analytic tests).
    Returns a :class:`~compare.render.passes.Render`: ``image`` (H, W, 3)
    float32 linear-RGB radiance and its per-pixel XYZ moments.
    """
    if pixel_centers:
        return _render_pixel_centers(scene, options, shading, compiled)
    result = render_phong_pass(
        scene,
        {"phong": options},
        spp=spp,
        seed=seed,
        shading=shading,
        compiled=compiled,
        progress=progress,
        max_samples_per_pass=max_samples_per_pass,
    )
    return result.renders["phong"]


def _render_pixel_centers(scene: Scene, options: PhongOptions, shading, compiled) -> Render:
    """The integrator evaluated on one ray through each pixel's centre
    (``sensor.sample_ray`` at film position (x + 0.5, y + 0.5) / size)."""
    require_vectorized("the Phong renderer")
    from compare.render.phong_integrator import PhongIntegrator  # noqa: PLC0415 - it starts Mitsuba, which importing this module must not
    from compare.render.rays import pixel_centre_rays  # noqa: PLC0415 - render.rays loads Mitsuba at import

    compiled = compiled or _phong_compile(scene)
    integrator = PhongIntegrator.for_scene(compiled, {"phong": options}, shading=shading)

    width, height = scene.camera.width, scene.camera.height
    start = time.perf_counter()
    ray = pixel_centre_rays(compiled.mi_scene, width, height)
    value = integrator.radiance(compiled.mi_scene, ray)["phong"]
    image = np.stack([np.asarray(value[c]) for c in range(3)], axis=-1)
    settings = {
        "renderer": "phong",
        **options.as_dict(),
        "pixel_centers": True,
        "ambient_ia": list(options.ambient_ia(scene)),
        "shading": shading.name,
    }
    return Render(
        image.reshape(height, width, 3).astype(np.float32),
        1,
        0,
        time.perf_counter() - start,
        settings,
    )
