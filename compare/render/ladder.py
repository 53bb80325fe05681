"""The reference ladder (docs/design.md#the-reference-ladder): Mitsuba renders
that each add one effect.

======  ===================  ======================  ============  ===============================
rung    lights               material                transport     adds over the rung below
======  ===================  ======================  ============  ===============================
R0      area lights as       normalized Phong BSDF   direct only   (equals normalized Phong up
        ``center`` lobes                                           to noise: the validation rung)
R0E     R0's, and the        normalized Phong BSDF   direct only   the constant environment's
        constant environment                                       light on surfaces, shadowed
R1      true area lights     normalized Phong BSDF   direct only   soft shadows, light extent
R2      true area lights     normalized Phong BSDF   full paths    indirect light, colour bleeding
R2T     true area lights     R2's, transparent parts full paths    refraction, Fresnel and caustics
                             as R3's dielectric                    of transparent surfaces
R3      true area lights     physically based        full paths    Fresnel, microfacet shadowing
R4      true area lights     R3's, with the scene's  full paths,   spectra instead of RGB triples
                             spectra                 spectral
RF      the imported file    the file's              the file's    what the import approximated
        as written                                   integrator    (only for such a Mitsuba file)
======  ===================  ======================  ============  ===============================

R4 renders R3 in Mitsuba's spectral variant (:func:`compare.backend.spectral`,
in this process) with every spectrum the scene file gives (reflectances,
emission), the film developed to the same linear Rec.709 as the RGB rungs;
it repeats R3 in a scene without spectra. Its scene and integrator are made
in the spectral variant once per comparison (:meth:`Compiles.spectral`) and
render from the RGB variant, so the variant is not switched per render.

RF is Mitsuba's own render of an imported XML file whose import approximated
something (a gaussian film filter, a thin lens: ``--approximate``), with its
own sensor, filter, sampler and integrator (:mod:`compare.render.file_reference`);
it repeats R4 for every other scene. Where it is rendered, it is the reference
of the comparison and R4 - RF is the step "import approximation".

The constant environment (a ``constant`` light, Mitsuba's ``constant``
emitter; docs/design.md#r0e-the-environment-rung) enters at R0E, its own
rung, so that the sky's light on the surfaces is one step ("environment
light", R0 - R0E) in every scene, with or without area lights: R0 is the
validation rung and stays without it (its Phong counterpart, the normalized
variant, has no ambient), R0E is R0 plus the sky as shadowed direct light
(the matched integrator, :mod:`compare.render.matched`, with ``sky_light``),
and R1 - R4 have it from Mitsuba's ``constant`` emitter in their compile.
R0E is the estimand of R1 with every area light shrunk to its ``center``
lobes: ``direct`` samples the sky (one emitter sample, uniform on the
sphere, and one BSDF sample, MIS) for exactly the integral of Le f cos V
over the hemisphere that R0E samples from the BSDF alone, with the same
occluders (R0's black area-light shapes occlude as R1's emitting ones do).
A camera ray that misses sees the sky's radiance in every rung alike, R0
included, so what a miss sees is in no step. R0E repeats R0 in a scene
without a constant environment, and R1 repeats R0E in a scene with no area
light (the same estimand, as R1 repeated R0 before R0E was), so a scene
without a sky renders the rungs it rendered before, with the same numbers.

Transparent materials (kt > 0) are Mitsuba's ``mask`` (opacity 1 - kt) over
the Phong BSDF in R0-R2 (:mod:`compare.render.compile`): the Phong
renderer's ``alpha`` mode traced physically. Mitsuba's ``direct`` and
``path`` cannot see a light through such a surface (their shadow rays stop
at it), so in scenes with a transparent material R1 is ``volpath`` with
max_depth 2 (direct light; its shadow rays pass ``mask`` surfaces scaled by
kt, and passing one does not count as a bounce) and R2, R2T and R3 are
``volpath`` with the scene's max_depth: the same estimands as ``direct`` and
``path`` on opaque scenes. R2T repeats R2 in a scene with no transparent
material.

:data:`RUNGS` is the registry: every other module (the comparison, the
tables, the report) reads the rungs, their labels and the reason a rung
repeats another from it. R0 and R0E are rendered by the matched integrator
(:mod:`compare.render.matched`: every light's contribution per sample), R1
by Mitsuba's ``direct`` (one emitter and one BSDF sample per sample, MIS),
R2 and R3 by ``path`` with the scene's ``max_depth`` and Russian roulette
from depth 5 (Mitsuba's default ``rr_depth``), by the one rule of
:func:`compare.render.integrators.mitsuba_integrator`, which ``render
--integrator`` follows too. Every rung runs through
``moment`` with the scene's seed and spp (:mod:`compare.render.passes`), so
all rungs and the Phong renders share their camera samples. A rung that
would equal the one below it is not rendered again (:attr:`Rung.repeats`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from compare import backend
from compare.render.cache import Cache, render_key
from compare.render.compile import compile_scene, own_shells, sphere_shells
from compare.render.environment import DEFAULT_LIGHTS
from compare.render.file_reference import file_source, render_file
from compare.render.integrators import RR_DEPTH, has_transparency, mitsuba_integrator
from compare.render.passes import Render, moment_integrator, run_moment
from compare.scene import Scene

__all__ = [
    "RUNGS",
    "RUNG_NAMES",
    "Rung",
    "RungSpec",
    "rung_specs",
    "render_ladder",
    "RR_DEPTH",
    "Ladder",
    "Compiles",
    "render_matched",
    "has_transparency",
    "has_spectra",
    "has_sky",
    "rung_key",
    "ladder_keys",
]


def _has_no_area_light(scene: Scene) -> bool:
    return not scene.lights_of("area")


def _sky(scene: Scene):
    """The summed radiance of the scene's constant lights, None without one."""
    lights = scene.lights_of("constant")
    if not lights:
        return None
    return tuple(float(sum(l.radiance[c] for l in lights)) for c in range(3))


def has_sky(scene: Scene) -> bool:
    """The scene has an environment: a constant one (a ``constant`` light,
    Mitsuba's ``constant`` emitter) or a map (an ``envmap`` light): the light
    that rung R0E adds (for a map, in place of its median-cut lights)."""
    return bool(scene.lights_of("constant") or scene.lights_of("envmap"))


def _environment_mode(scene: Scene, rung: "Rung"):
    """The matched integrator's ``environment`` for ``rung`` of ``scene``:
    None without an environment map, else ``"map"`` for the rung lit by the
    environment (R0E) and ``"lights"`` for R0 (its median-cut lights)."""
    if not scene.lights_of("envmap"):
        return None
    return "map" if rung.sky_light else "lights"


def _no_sky(scene: Scene) -> bool:
    return not has_sky(scene)


def has_spectra(scene: Scene) -> bool:
    """Some colour of the scene file is a spectrum (a material's or a light's)."""
    return bool(
        any(m.spectra for m in scene.materials.values())
        or any(getattr(l, "spectrum", None) is not None for l in scene.lights)
    )


def _no_spectra(scene: Scene) -> bool:
    return not has_spectra(scene)


def _no_file_reference(scene: Scene) -> bool:
    return file_source(scene) is None


def _opaque(scene: Scene) -> bool:
    return not has_transparency(scene)


def _all_diffuse(scene: Scene) -> bool:
    return not any(m.physical is not None or max(m.ks) > 0 for m in scene.materials.values())


@dataclass(frozen=True)
class Rung:
    """One rung of the ladder, as registered.

    ``materials`` / ``area_lights``: the compile modes
    (:func:`~compare.render.compile.compile_scene`); ``integrator``:
    ``"matched"``, ``"direct"`` or ``"path"``; ``adds``: the effect it adds
    over the rung below; ``repeats``: the lower rung it equals when
    ``repeats_when(scene)`` holds, ``repeat_reason`` says why; ``spectral``:
    rendered in Mitsuba's spectral variant with the scene's spectra;
    ``sky_light`` (matched rungs only): the scene's constant environment
    lights the surfaces as shadowed direct light
    (:class:`~compare.render.matched.MatchedDirectIntegrator`); the Mitsuba
    integrators light with it whatever this says, as their compile has the
    ``constant`` emitter.
    """

    name: str
    label: str
    materials: str
    area_lights: str
    integrator: str
    adds: str
    repeats: str | None = None
    repeats_when: Callable | None = None
    repeat_reason: str = ""
    spectral: bool = False
    sky_light: bool = False

    def integrator_dict(self, scene: Scene) -> dict:
        """The Mitsuba integrator as data (for the cache key and the metadata):
        ``matched`` as it is (``"sky_light": "shadowed direct"`` added for a
        rung lit by the environment, so that R0E and R0 never share a cache
        entry), ``direct`` and ``path`` by the rule that ``render
        --integrator`` uses too
        (:func:`compare.render.integrators.mitsuba_integrator`: ``volpath``
        where the scene has a transparent material)."""
        if self.integrator == "file":  # the file's own integrator, with its -D values
            source = file_source(scene)
            return {"type": "file", "params": dict(source.params) if source else {}}
        if self.integrator == "matched":
            out = (
                {"type": "matched", "sky_light": "shadowed direct"}
                if self.sky_light
                else {"type": "matched"}
            )
            if _environment_mode(scene, self) == "lights":
                out["environment"] = f"lights:{DEFAULT_LIGHTS}"
            return out
        return mitsuba_integrator(self.integrator, scene)


RUNGS = (
    Rung("R0", "R0 matched", "phong", "center", "matched", "the Phong renderer's lights"),
    Rung(
        "R0E",
        "R0E environment light",
        "phong",
        "center",
        "matched",
        "the environment's light on surfaces, shadowed",
        "R0",
        _no_sky,
        "the scene has no environment (constant or map)",
        sky_light=True,
    ),
    Rung(
        "R1",
        "R1 area lights",
        "phong",
        "area",
        "direct",
        "soft shadows, light extent",
        "R0E",
        _has_no_area_light,
        "the scene has no area light",
    ),
    Rung(
        "R2", "R2 global illumination", "phong", "area", "path", "indirect light, colour bleeding"
    ),
    Rung(
        "R2T",
        "R2T physical transparency",
        "dielectric",
        "area",
        "path",
        "refraction, Fresnel, caustics",
        "R2",
        _opaque,
        "the scene has no transparent material",
    ),
    Rung(
        "R3",
        "R3 physical materials",
        "physical",
        "area",
        "path",
        "Fresnel, microfacet shadowing",
        "R2T",
        _all_diffuse,
        "every material is diffuse with no physical override, and the Phong BSDF with "
        "ks = 0 is Lambertian",
    ),
    Rung(
        "R4",
        "R4 spectral",
        "physical",
        "area",
        "path",
        "spectra instead of RGB triples",
        "R3",
        _no_spectra,
        "the scene file gives no spectrum",
        spectral=True,
    ),
    Rung(
        "RF",
        "RF the file as written",
        "file",
        "file",
        "file",
        "what the import approximated (Mitsuba's own render of the file)",
        "R4",
        _no_file_reference,
        "the scene is not a Mitsuba file whose import approximated anything",
    ),
)
RUNG_NAMES = tuple(r.name for r in RUNGS)


@dataclass(frozen=True)
class RungSpec:
    """A rung for one scene: the registered :class:`Rung` and ``same_as``,
    the lower rung it equals for this scene (None: rendered)."""

    rung: Rung
    same_as: str | None = None

    @property
    def name(self) -> str:
        return self.rung.name

    @property
    def label(self) -> str:
        return self.rung.label

    @property
    def adds(self) -> str:
        return self.rung.adds


def rung_specs(scene: Scene) -> list[RungSpec]:
    """The rungs for ``scene``, with ``same_as`` set where a rung repeats one below."""
    return [
        RungSpec(r, r.repeats if r.repeats_when is not None and r.repeats_when(scene) else None)
        for r in RUNGS
    ]


class Compiles:
    """The scene compiled once per (materials, area_lights) mode, shared by
    every render of a comparison (ladder and Phong pass), and once in Mitsuba's
    spectral variant for rung R4 (:meth:`spectral`)."""

    def __init__(self, scene: Scene):
        self.scene = scene
        self._done = {}

    def get(self, materials: str, area_lights: str):
        key = (materials, area_lights)
        if key not in self._done:
            self._done[key] = compile_scene(
                self.scene, materials=materials, area_lights=area_lights
            )
        return self._done[key]

    def spectral(self, rung: "Rung"):
        """(compiled scene, ``moment`` integrator, variant name) of the spectral
        ``rung``, made in Mitsuba's spectral variant once: the variant is set
        once (one :func:`compare.backend.spectral` block) for all of the
        renders of this scene's spectral rung, which then run from the RGB
        variant (Mitsuba's objects render in C++ whatever variant is set;
        ``tests/render/test_spectral.py`` checks the image is the same). Each
        switch of variant costs about 0.09 s (Mitsuba reloads its Python
        integrators, measured), as much as half the spectral render itself at
        preview quality."""
        key = ("spectral", rung.name, rung.materials, rung.area_lights)
        if key not in self._done:
            with backend.spectral() as mi:
                compiled = compile_scene(
                    self.scene,
                    materials=rung.materials,
                    area_lights=rung.area_lights,
                    spectral=True,
                )
                moment = moment_integrator(rung.integrator_dict(self.scene))
                self._done[key] = (compiled, moment, mi.variant())
        return self._done[key]


@dataclass(frozen=True)
class Ladder:
    """Rendered rungs: ``renders[name]`` (an alias shares its lower rung's
    Render), ``specs`` and ``cached[name]`` (True when read from the cache)."""

    specs: tuple
    renders: dict
    cached: dict

    def spec(self, name: str) -> RungSpec:
        return next(s for s in self.specs if s.name == name)


def _render_rung(rung: Rung, compiles: Compiles, *, spp, seed, progress) -> Render:
    scene = compiles.scene
    if rung.integrator == "file":  # RF: Mitsuba renders the file itself
        return render_file(
            scene, file_source(scene), spp=spp, seed=seed, spectral=has_spectra(scene)
        )
    if rung.spectral:  # its own compile, made in the spectral variant once
        compiled, moment, variant = compiles.spectral(rung)
        out = run_moment(
            compiled.mi_scene,
            moment,
            spp=spp,
            seed=seed,
            progress=progress,
            label=f"{scene.name} {rung.name}",
        )
        render = out.render(
            {
                "renderer": "mitsuba",
                "rung": rung.name,
                "spectral_variant": variant,
                "integrator": rung.integrator_dict(scene),
                "materials": rung.materials,
                "area_lights": rung.area_lights,
                "gamut": "clipped at 0",
            }
        )
        # The film develops spectra to linear Rec.709; a colour outside its gamut
        # (a saturated cyan under a spiky light) comes out with a negative channel,
        # which no radiance image can hold: clipped at 0, as the RGB meaning of a
        # spectrum is (compare.scene.load.colour_of). The XYZ moments are untouched.
        return replace(render, image=np.maximum(render.image, 0.0))
    compiled = compiles.get(rung.materials, rung.area_lights)
    if rung.integrator == "matched":
        integrator = matched_integrator(scene, rung)
    else:
        integrator = rung.integrator_dict(scene)
    out = run_moment(
        compiled.mi_scene,
        integrator,
        spp=spp,
        seed=seed,
        progress=progress,
        label=f"{scene.name} {rung.name}",
    )
    return out.render(
        {
            "renderer": "mitsuba",
            "rung": rung.name,
            "integrator": rung.integrator_dict(scene),
            "materials": rung.materials,
            "area_lights": rung.area_lights,
        }
    )


def matched_integrator(scene: Scene, rung: Rung | None = None):
    """The matched direct integrator of rung R0 (or of ``rung``, R0E) for
    ``scene``: every light sampled per sample, the area lights' shells and
    own shapes, the sky a miss sees and, for R0E, the sky's light."""
    from compare.render.matched import MatchedDirectIntegrator  # noqa: PLC0415 - render.matched loads Mitsuba at import (~0.5 s); compare_scene must import without it

    rung = rung or RUNGS[0]
    return MatchedDirectIntegrator.create(
        shells=sphere_shells(scene),
        transparent=has_transparency(scene),
        owners=own_shells(scene),
        sky=_sky(scene),
        sky_light=_sky(scene) if rung.sky_light else None,
        environment=_environment_mode(scene, rung),
    )


def r0_at_pixel_centres(scene: Scene, *, compiles: Compiles | None = None) -> Render:
    """Rung R0 evaluated once on the ray through each pixel centre (the
    sensor's ``sample_ray`` at film position ((x + 0.5) / W, (y + 0.5) / H), as
    :func:`compare.render.probe.shape_at_pixels`): the reference of an image
    rendered elsewhere by a renderer that samples each pixel at its centre
    once (a rasterizer; docs/design.md, "External images"). With point, spot
    and directional lights and area lights as their ``center`` point lights,
    R0 draws no random number there: the image is deterministic (no
    moments). Returns a :class:`~compare.render.passes.Render`, spp 1."""
    import time  # noqa: PLC0415 - only this reference times itself

    mi = backend.mitsuba()
    rung = RUNGS[0]
    compiles = compiles or Compiles(scene)
    compiled = compiles.get(rung.materials, rung.area_lights)
    integrator = matched_integrator(scene, rung)
    from compare.render.rays import pixel_centre_rays  # noqa: PLC0415 - render.rays loads Mitsuba at import

    width, height = scene.camera.width, scene.camera.height
    start = time.perf_counter()
    ray = pixel_centre_rays(compiled.mi_scene, width, height)
    sampler = mi.load_dict({"type": "independent"})
    sampler.seed(0, width * height)
    value, _, _ = integrator.sample(compiled.mi_scene, sampler, ray)
    image = np.stack([np.asarray(value[c]) for c in range(3)], axis=-1)
    settings = {
        "renderer": "mitsuba",
        "rung": "R0",
        "pixel_centres": True,
        "integrator": rung.integrator_dict(scene),
        "materials": rung.materials,
        "area_lights": rung.area_lights,
    }
    return Render(
        image.reshape(height, width, 3).astype(np.float32),
        1,
        0,
        time.perf_counter() - start,
        settings,
    )


def rung_key(rung: Rung, scene: Scene, *, spp: int, seed: int) -> str:
    """The cache key of ``rung`` rendered for ``scene`` at ``spp`` and ``seed``."""
    return render_key(
        "rung",
        scene,
        spp=spp,
        seed=seed,
        materials=rung.materials,
        area_lights=rung.area_lights,
        integrator=rung.integrator_dict(scene),
        matched=rung.integrator == "matched",
        spectral=rung.spectral,
    )


def ladder_keys(scene: Scene, *, spp: int | None = None, seed: int | None = None) -> dict:
    """{rung name: cache key} of every rung :func:`render_ladder` renders for
    ``scene`` (not the ones that repeat a lower rung): what a client looks up
    in its cache before it sends the scene to a worker."""
    spp = int(spp or scene.render.spp)
    seed = int(scene.render.seed if seed is None else seed)
    return {
        s.name: rung_key(s.rung, scene, spp=spp, seed=seed)
        for s in rung_specs(scene)
        if s.same_as is None
    }


def _cached_rung(rung: Rung, compiles: Compiles, *, spp, seed, cache, progress):
    """(render, was_cached) of one rung through ``cache``."""
    scene = compiles.scene
    key = rung_key(rung, scene, spp=spp, seed=seed)
    return cache.get_or_render(
        key,
        lambda: _render_rung(rung, compiles, spp=spp, seed=seed, progress=progress),
        extra={"scene": scene.name, "rung": rung.name},
    )


def render_matched(
    scene: Scene,
    *,
    materials: str = "phong",
    spp: int | None = None,
    seed: int | None = None,
    cache: Cache | None = None,
    progress: bool = False,
    compiles: Compiles | None = None,
) -> tuple[Render, bool]:
    """(render, was_cached) of rung R0 with ``materials`` (``"phong"``: R0
    itself; ``"diffuse"``: Mitsuba's own Lambertian, to validate the classic
    model against an implementation independent of the project's)."""
    spp = int(spp or scene.render.spp)
    seed = int(scene.render.seed if seed is None else seed)
    return _cached_rung(
        replace(RUNGS[0], materials=materials),
        compiles or Compiles(scene),
        spp=spp,
        seed=seed,
        cache=cache or Cache(enabled=False),
        progress=progress,
    )


def render_ladder(
    scene: Scene,
    *,
    spp: int | None = None,
    seed: int | None = None,
    cache: Cache | None = None,
    progress: bool = False,
    rungs=RUNG_NAMES,
    on_rung=None,
    compiles: Compiles | None = None,
) -> Ladder:
    """Render (or read from ``cache``) the requested rungs of ``scene``.

    ``spp`` / ``seed`` default to the scene's; each rung gets the same seed,
    so rungs that share a sub-path share its noise. ``on_rung(name, cached,
    seconds)`` is called after each rung (progress reporting). ``compiles``:
    the comparison's shared compiles (one is made if not given).
    """
    spp = int(spp or scene.render.spp)
    seed = int(scene.render.seed if seed is None else seed)
    cache = cache or Cache(enabled=False)
    compiles = compiles or Compiles(scene)
    specs = rung_specs(scene)
    renders, cached = {}, {}
    for spec in specs:
        if spec.name not in rungs:
            continue
        if spec.same_as is not None and spec.same_as in renders:
            renders[spec.name] = renders[spec.same_as]
            cached[spec.name] = cached[spec.same_as]
            continue
        render, was_cached = _cached_rung(
            spec.rung, compiles, spp=spp, seed=seed, cache=cache, progress=progress
        )
        renders[spec.name] = render
        cached[spec.name] = was_cached
        if on_rung is not None:
            on_rung(spec.name, was_cached, render.seconds)
    return Ladder(tuple(s for s in specs if s.name in renders), renders, cached)
