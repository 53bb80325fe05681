"""Path-traced references rendered by Mitsuba, with per-pixel moments.

Every reference is rendered through Mitsuba's ``moment`` integrator wrapped
around the requested one, in passes of bounded size (memory stays bounded at
any resolution and spp; each pass has its own seed, derived from the user's
seed, so a result is reproducible from it). The passes' moments are averaged,
so the result is the same estimator as one render with the total spp.

``moment`` returns, after the nested integrator's RGB, the per-sample first
and second moments as AOVs ``nested.X/Y/Z`` and ``m2_nested.X/Y/Z``: CIE XYZ
even in ``*_rgb`` variants (DESIGN.md). The variance of a pixel's mean is
then (m2 - m1^2) / (spp - 1) per XYZ channel (the unbiased estimate; DESIGN.md's
/ spp is the plug-in value, 25 % low at 4 spp).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from compare import backend
from compare.io.images import as_metadata
from compare.progress import progress as show_progress

__all__ = ["Render", "render_mitsuba", "render_direct_per_light", "iter_passes", "pass_plan",
           "pass_seed", "one_spp_per_pass", "MAX_SAMPLES_PER_PASS"]

#: Samples (pixels x spp) per pass; bounds the wavefront's memory (~100 B a sample).
MAX_SAMPLES_PER_PASS = 1 << 22


@dataclass(frozen=True)
class Render:
    """A rendered image and how it was made.

    ``image``: (H, W, 3) float32 linear RGB radiance (Rec.709 primaries),
    never clipped. ``m1_xyz`` / ``m2_xyz``: (H, W, 3) float32 per-sample first
    and second moments in CIE XYZ, or None for deterministic renders.
    ``settings``: everything needed to reproduce it (renderer, integrator,
    modes, variant); ``seconds``: wall time of the rendering itself.
    """

    image: np.ndarray
    spp: int
    seed: int
    seconds: float
    settings: dict = field(default_factory=dict)
    m1_xyz: np.ndarray | None = None
    m2_xyz: np.ndarray | None = None

    @property
    def has_moments(self) -> bool:
        return self.m1_xyz is not None

    def variance_of_mean_xyz(self) -> np.ndarray:
        """(H, W, 3) variance of each pixel's mean in XYZ, unbiased:
        max(0, m2 - m1^2) / (spp - 1) (:func:`compare.analysis.statistics.variance_of_mean`)."""
        from compare.analysis.statistics import variance_of_mean

        if not self.has_moments:
            raise ValueError("this render carries no moments")
        return variance_of_mean(self.m1_xyz, self.m2_xyz, self.spp)

    def layers(self) -> dict:
        """Extra EXR layers: the XYZ moments, when present."""
        if not self.has_moments:
            return {}
        from compare.io.images import moment_layers

        return moment_layers(self.m1_xyz, self.m2_xyz)


def pass_plan(width: int, height: int, spp: int, *, max_samples=MAX_SAMPLES_PER_PASS) -> list[int]:
    """Split ``spp`` into passes of at most ``max_samples`` samples (>= 1 spp each)."""
    per_pass = max(1, min(spp, max_samples // max(1, width * height)))
    plan = [per_pass] * (spp // per_pass)
    if spp % per_pass:
        plan.append(spp % per_pass)
    return plan


def one_spp_per_pass(scene) -> int:
    """``max_samples_per_pass`` for passes of one sample per pixel.

    Every render of a comparison (ladder rungs, Phong variants, masks) uses
    it, so that pass ``i`` holds sample ``i`` of every pixel in all of them:
    the renders share their camera samples and their noise is correlated, and
    the light-by-light rung R0 (:func:`render_direct_per_light`) can be summed
    sample by sample."""
    return scene.camera.width * scene.camera.height


def pass_seed(seed: int, index: int) -> int:
    """Seed of pass ``index``: distinct per pass, fixed by the user's seed (32 bit)."""
    return (seed * 0x9E3779B1 + index * 0x85EBCA77 + 1) & 0xFFFFFFFF


class _MomentSum:
    """Running weighted sums of per-pixel RGB and XYZ first / second moments (float64)."""

    def __init__(self, height: int, width: int):
        self.rgb = np.zeros((height, width, 3))
        self.m1 = np.zeros((height, width, 3))
        self.m2 = np.zeros((height, width, 3))

    def add(self, rgb, m1, m2, *, weight: float):
        self.rgb += weight * rgb
        self.m1 += weight * m1
        self.m2 += weight * m2

    def render(self, spp, seed, seconds, settings) -> Render:
        return Render(self.rgb.astype(np.float32), spp, seed, seconds, settings,
                      self.m1.astype(np.float32), self.m2.astype(np.float32))


def iter_passes(compiled, *, integrator: dict, spp: int, seed: int,
                max_samples_per_pass: int = MAX_SAMPLES_PER_PASS):
    """Render pass by pass: yields ``(n, out)`` per pass, ``n`` its spp and
    ``out`` the (H, W, 9) float64 output of ``moment`` around ``integrator``
    (R, G, B, m1 X, Y, Z, m2 X, Y, Z). Pass ``i`` is seeded ``pass_seed(seed, i)``."""
    mi = backend.mitsuba()
    moment = mi.load_dict({"type": "moment", "nested": integrator})
    cam = compiled.scene.camera
    for index, n in enumerate(pass_plan(cam.width, cam.height, spp,
                                        max_samples=max_samples_per_pass)):
        yield n, np.array(mi.render(compiled.mi_scene, integrator=moment, spp=n,
                                    seed=pass_seed(seed, index)), dtype=np.float64)


def render_mitsuba(compiled, *, integrator: dict | None = None, spp: int | None = None,
                   seed: int | None = None, progress: bool = False, label: str = "mitsuba",
                   max_samples_per_pass: int = MAX_SAMPLES_PER_PASS) -> Render:
    """Path-trace ``compiled`` (a :class:`~compare.render.compile.CompiledScene`).

    ``integrator``: a Mitsuba integrator dict (default ``path`` with the
    scene's max depth), wrapped in ``moment``. ``spp`` / ``seed`` default to the
    scene's render settings. ``progress`` shows a bar over the passes.
    """
    scene = compiled.scene
    spp = spp or scene.render.spp
    seed = scene.render.seed if seed is None else seed
    nested = integrator or {"type": "path", "max_depth": scene.render.max_depth}
    w, h = scene.camera.width, scene.camera.height

    moments = _MomentSum(h, w)
    start = time.perf_counter()
    passes = 0
    with show_progress(spp, label, enabled=progress) as advance:
        for n, out in iter_passes(compiled, integrator=nested, spp=spp, seed=seed,
                                  max_samples_per_pass=max_samples_per_pass):
            moments.add(out[..., 0:3], out[..., 3:6], out[..., 6:9], weight=n / spp)
            passes += 1
            advance(n)
    seconds = time.perf_counter() - start
    settings = {
        "renderer": "mitsuba",
        "integrator": as_metadata(nested),
        "materials": compiled.materials,
        "area_lights": compiled.area_lights,
        "variant": backend.current().variant,
        "passes": passes,
    }
    return moments.render(spp, seed, seconds, settings)


def render_direct_per_light(scene, *, materials: str, area_lights: str = "center",
                            spp: int | None = None, seed: int | None = None,
                            progress: bool = False, label: str = "mitsuba") -> Render:
    """Direct light, light by light: the matched reference (rung R0, validation).

    Mitsuba's emitter sampling picks one light at random per sample; at edge
    pixels where only a few samples land on a surface that makes the pixel's
    estimate heavy-tailed (all samples may pick an unlit light: a zero with
    "zero variance"), and a per-pixel z-test loses its calibration. Here each
    light is rendered on its own (the others dark, their shapes still
    casting shadows) with Mitsuba's ``direct`` integrator, one sample per
    pixel per pass (so pass ``i`` with seed ``pass_seed(seed, i)`` holds
    sample ``i`` of every pixel), and the lights' per-sample values are summed
    before the moments are taken. The result estimates the same image with
    exact per-pixel moments of the sum, on the same camera samples as the
    Phong renderer run with ``max_samples_per_pass = width * height``.
    """
    from compare.render.compile import compile_scene
    from compare.analysis.statistics import rgb_to_xyz

    spp = spp or scene.render.spp
    seed = scene.render.seed if seed is None else seed
    w, h = scene.camera.width, scene.camera.height
    lights = [i for i, light in enumerate(scene.lights) if light.type != "ambient"]
    direct = {"type": "direct"}
    passes = [iter_passes(compile_scene(scene, materials=materials, area_lights=area_lights,
                                        emitting={i}),
                          integrator=direct, spp=spp, seed=seed,
                          max_samples_per_pass=one_spp_per_pass(scene))
              for i in lights]
    moments = _MomentSum(h, w)
    start = time.perf_counter()
    with show_progress(spp, label, enabled=progress) as advance:
        for outs in zip(*passes):               # one sample per pixel, every light
            sample = sum(out[..., 0:3] for _, out in outs)
            xyz = rgb_to_xyz(sample)
            moments.add(sample, xyz, xyz * xyz, weight=1.0 / spp)
            advance(1)
    settings = {"renderer": "mitsuba", "integrator": direct, "materials": materials,
                "area_lights": area_lights, "per_light": True, "lights": len(lights),
                "variant": backend.current().variant, "passes": spp}
    return moments.render(spp, seed, time.perf_counter() - start, settings)
