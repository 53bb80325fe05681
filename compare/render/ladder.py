"""The reference ladder (DESIGN.md): Mitsuba renders that each add one effect.

======  ===================  ======================  ============  ===============================
rung    lights               material                transport     adds over the rung below
======  ===================  ======================  ============  ===============================
R0      area lights as       normalized Phong BSDF   direct only   (equals normalized Phong up
        ``center`` lobes                                           to noise: the validation rung)
R1      true area lights     normalized Phong BSDF   direct only   soft shadows, light extent
R2      true area lights     normalized Phong BSDF   full paths    indirect light, colour bleeding
R3      true area lights     physically based        full paths    Fresnel, microfacet shadowing
======  ===================  ======================  ============  ===============================

Direct-only rungs use Mitsuba's ``direct`` integrator (one emitter and one
BSDF sample per sample, MIS); R0 renders it light by light on the Phong
renderer's camera samples (:func:`compare.render.passes.render_direct_per_light`),
so that it is the validation reference too. Every rung is rendered one
sample per pixel per pass (:func:`compare.render.passes.one_spp_per_pass`), as
the comparison's Phong renders are. Full transport uses ``path`` with the scene's
``max_depth`` and Russian roulette from depth 5 (Mitsuba's default
``rr_depth``). Every rung is rendered through ``moment`` for its per-pixel
variance. A rung that would equal the one below it is not rendered again:
R1 is R0 when the scene has no area light; R3 is R2 when every material is
diffuse with no override (the Phong BSDF with ks = 0 is Lambertian).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from compare.render.cache import Cache, render_key
from compare.render.compile import compile_scene
from compare.render.passes import one_spp_per_pass, render_direct_per_light, render_mitsuba
from compare.scene import Scene

__all__ = ["RUNGS", "RungSpec", "rung_specs", "render_ladder", "RR_DEPTH", "Ladder"]

RUNGS = ("R0", "R1", "R2", "R3")
#: Mitsuba's default depth at which Russian roulette starts.
RR_DEPTH = 5


@dataclass(frozen=True)
class RungSpec:
    """How to render one rung; ``same_as`` names the lower rung it equals, if any."""

    name: str
    label: str
    materials: str
    area_lights: str
    integrator: dict
    adds: str
    same_as: str | None = None
    per_light: bool = False

    def key_fields(self) -> dict:
        return {"materials": self.materials, "area_lights": self.area_lights,
                "integrator": self.integrator, "per_light": self.per_light}


def _needs_physical(scene: Scene) -> bool:
    return any(m.physical is not None or max(m.ks) > 0 for m in scene.materials.values())


def rung_specs(scene: Scene) -> list[RungSpec]:
    """The four rungs for ``scene``, with ``same_as`` set where a rung repeats one below."""
    direct = {"type": "direct"}
    path = {"type": "path", "max_depth": scene.render.max_depth, "rr_depth": RR_DEPTH}
    has_area = bool(scene.lights_of("area"))
    return [
        RungSpec("R0", "R0 matched", "phong", "center", direct, "the Phong renderer's lights",
                 per_light=True),
        RungSpec("R1", "R1 area lights", "phong", "area", direct, "soft shadows, light extent",
                 None if has_area else "R0"),
        RungSpec("R2", "R2 global illumination", "phong", "area", path,
                 "indirect light, colour bleeding"),
        RungSpec("R3", "R3 physical materials", "physical", "area", path,
                 "Fresnel, microfacet shadowing", None if _needs_physical(scene) else "R2"),
    ]


@dataclass(frozen=True)
class Ladder:
    """Rendered rungs: ``renders[name]`` (an alias shares its lower rung's
    Render), ``specs`` and ``cached[name]`` (True when read from the cache)."""

    specs: tuple
    renders: dict
    cached: dict

    def spec(self, name: str) -> RungSpec:
        return next(s for s in self.specs if s.name == name)


def render_ladder(scene: Scene, *, spp: int | None = None, seed: int | None = None,
                  cache: Cache | None = None, progress: bool = False,
                  rungs=RUNGS, on_rung=None) -> Ladder:
    """Render (or read from ``cache``) the requested rungs of ``scene``.

    ``spp`` / ``seed`` default to the scene's; each rung gets the same seed,
    so rungs that share a sub-path share its noise. ``on_rung(name, cached,
    seconds)`` is called after each rung (progress reporting).
    """
    spp = spp or scene.render.spp
    seed = scene.render.seed if seed is None else seed
    cache = cache or Cache(enabled=False)
    specs = rung_specs(scene)
    renders, cached = {}, {}
    compiled = {}
    for spec in specs:
        if spec.name not in rungs:
            continue
        if spec.same_as is not None and spec.same_as in renders:
            renders[spec.name] = renders[spec.same_as]
            cached[spec.name] = cached[spec.same_as]
            continue
        key = render_key("rung", scene, spp=spp, seed=seed, passes="one spp per pass",
                         max_depth=scene.render.max_depth, **spec.key_fields())

        def _render(spec=spec):
            if spec.per_light:
                render = render_direct_per_light(scene, materials=spec.materials,
                                                 area_lights=spec.area_lights, spp=spp, seed=seed,
                                                 progress=progress,
                                                 label=f"{scene.name} {spec.name}")
                return replace(render, settings={**render.settings, "rung": spec.name})
            modes = (spec.materials, spec.area_lights)
            if modes not in compiled:
                compiled[modes] = compile_scene(scene, materials=spec.materials,
                                                area_lights=spec.area_lights)
            render = render_mitsuba(compiled[modes], integrator=spec.integrator, spp=spp,
                                    max_samples_per_pass=one_spp_per_pass(scene),
                                    seed=seed, progress=progress,
                                    label=f"{scene.name} {spec.name}")
            return replace(render, settings={**render.settings, "rung": spec.name})

        render, was_cached = cache.get_or_render(key, _render, extra={"scene": scene.name,
                                                                      "rung": spec.name})
        renders[spec.name] = render
        cached[spec.name] = was_cached
        if on_rung is not None:
            on_rung(spec.name, was_cached, render.seconds)
    return Ladder(tuple(s for s in specs if s.name in renders), renders, cached)
