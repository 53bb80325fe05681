"""Every render of the project: a Mitsuba integrator inside ``moment``, in passes.

The rungs (Mitsuba's ``direct`` and ``path``, the matched R0 integrator of
:mod:`compare.render.matched`) and the Phong renderer
(:mod:`compare.render.phong_integrator`) are all Mitsuba integrators, run by
:func:`run_moment`: wrapped in Mitsuba's ``moment`` integrator, on the
scene's sensor, sampler and film (box filter), in passes of at most
:data:`MAX_SAMPLES_PER_PASS` samples (pixels x spp), so memory stays bounded
at any resolution and spp; pass ``i`` is seeded ``pass_seed(seed, i)``.

Shared camera samples, by construction: Mitsuba's ``SamplingIntegrator``
draws a sample's film position as the sampler's first 2D sample, before the
integrator draws anything of its own, and the pass plan depends only on the
resolution and spp. So every render of one scene with the same seed and spp
puts its samples at the same sub-pixel positions, and the noise of two
renders is correlated where they compute alike.

``moment`` returns, after the nested integrator's RGB, the nested
integrator's own AOVs and the XYZ of its RGB (``nested.<aov>``,
``nested.X/Y/Z``), then the second moment of each (``m2_nested...``): CIE
XYZ even in ``*_rgb`` variants (docs/design.md#moment-aov-names). The variance of a pixel's mean
is (m2 - m1^2) / (spp - 1) (the unbiased estimate, docs/design.md#variance-of-a-pixels-mean;
/ spp would be the plug-in value, 25 % low at 4 spp). The passes' per-pixel means are averaged
with weights n_pass / spp, so the result is the estimator of one render of
the total spp.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from compare import backend
from compare.io.images import moment_layers
from compare.io.jsonable import to_jsonable
from compare.progress import progress as show_progress
from compare.render.integrators import mitsuba_integrator
from compare.render.moments import variance_of_mean

__all__ = [
    "Render",
    "MomentOutput",
    "run_moment",
    "moment_integrator",
    "render_mitsuba",
    "pass_plan",
    "PassPlan",
    "pass_seed",
    "MAX_SAMPLES_PER_PASS",
    "XYZ",
]

#: Samples (pixels x spp) per pass; bounds the wavefront's memory (~100 B a sample).
MAX_SAMPLES_PER_PASS = 1 << 22
#: The channels of a colour's moments, as ``moment`` names them.
XYZ = ("X", "Y", "Z")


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
        max(0, m2 - m1^2) / (spp - 1) (:func:`compare.render.moments.variance_of_mean`)."""
        if not self.has_moments:
            raise ValueError("this render carries no moments")
        return variance_of_mean(self.m1_xyz, self.m2_xyz, self.spp)

    def layers(self) -> dict:
        """Extra EXR layers: the XYZ moments, when present."""
        if not self.has_moments:
            return {}
        return moment_layers(self.m1_xyz, self.m2_xyz)


@dataclass(frozen=True)
class PassPlan:
    """How a render's spp are split into passes: ``full`` passes of ``per_pass``
    spp, then one of ``rest`` spp if ``rest`` > 0. Iterating yields each pass's
    spp; nothing is materialised, whatever the spp."""

    per_pass: int
    full: int
    rest: int

    def __iter__(self):
        for _ in range(self.full):
            yield self.per_pass
        if self.rest:
            yield self.rest

    def __len__(self) -> int:
        return self.full + (1 if self.rest else 0)


def pass_plan(width: int, height: int, spp: int, *, max_samples=MAX_SAMPLES_PER_PASS) -> PassPlan:
    """Split ``spp`` into passes of at most ``max_samples`` samples (>= 1 spp each)."""
    per_pass = max(1, min(spp, max_samples // max(1, width * height)))
    return PassPlan(per_pass, spp // per_pass, spp % per_pass)


def pass_seed(seed: int, index: int) -> int:
    """Seed of pass ``index``: distinct per pass, fixed by the user's seed (32 bit)."""
    return (seed * 0x9E3779B1 + index * 0x85EBCA77 + 1) & 0xFFFFFFFF


@dataclass(frozen=True)
class MomentOutput:
    """The per-pixel means of one ``moment`` render over all its passes.

    ``names``: the channel names, ``R, G, B`` then ``moment``'s AOV names;
    ``data``: (H, W, C), each channel's mean over the pixel's samples (box
    filter): float32 from a single pass, float64 when passes were averaged. ``spp``, ``seed``, ``seconds`` (wall time), ``passes``.
    """

    names: tuple
    data: np.ndarray
    spp: int
    seed: int
    seconds: float
    passes: int

    def channels(self, names) -> np.ndarray:
        """(H, W, len(names)) of the named channels."""
        index = {n: i for i, n in enumerate(self.names)}
        missing = [n for n in names if n not in index]
        if missing:
            raise KeyError(f"no channel(s) {missing} in this render (has {list(self.names)})")
        where = [index[n] for n in names]
        if where == list(range(where[0], where[0] + len(where))):
            return self.data[..., where[0] : where[0] + len(where)]  # a view: no gather
        return self.data[..., where]

    def aov(self, name: str) -> np.ndarray:
        """(H, W) mean of the nested integrator's AOV ``name``."""
        return self.channels([f"nested.{name}"])[..., 0]

    def render(self, settings: dict, *, prefix: str | None = None) -> Render:
        """A :class:`Render` of the nested integrator's colour (``prefix`` None)
        or of the colour it writes as AOVs ``<prefix>.R/G/B/X/Y/Z``."""
        if prefix is None:
            rgb = self.channels(("R", "G", "B"))
            m1 = self.channels([f"nested.{c}" for c in XYZ])
            m2 = self.channels([f"m2_nested.{c}" for c in XYZ])
        else:
            rgb = self.channels([f"nested.{prefix}.{c}" for c in "RGB"])
            m1 = self.channels([f"nested.{prefix}.{c}" for c in XYZ])
            m2 = self.channels([f"m2_nested.{prefix}.{c}" for c in XYZ])
        settings = {**settings, "variant": backend.current().variant, "passes": self.passes}

        def f32(x):  # a view of the output when it is float32 already
            return np.asarray(x, dtype=np.float32)

        return Render(f32(rgb), self.spp, self.seed, self.seconds, settings, f32(m1), f32(m2))


def moment_integrator(integrator):
    """Mitsuba's ``moment`` around ``integrator`` (a Mitsuba integrator or its
    dict), made in the variant in force. :func:`run_moment` takes the result as
    it is: rung R4 makes its own once in the spectral variant and renders it
    from the RGB variant (Mitsuba's objects render in C++, whatever variant the
    Python module has set)."""
    mi = backend.mitsuba()
    nested = integrator if not isinstance(integrator, dict) else mi.load_dict(integrator)
    return mi.load_dict({"type": "moment", "nested": nested})


def _is_moment(integrator) -> bool:
    name = getattr(integrator, "class_name", None)
    return callable(name) and name() == "MomentIntegrator"


def run_moment(
    mi_scene,
    integrator,
    *,
    spp: int,
    seed: int,
    progress: bool = False,
    label: str = "render",
    max_samples_per_pass: int = MAX_SAMPLES_PER_PASS,
) -> MomentOutput:
    """Render ``mi_scene`` with ``integrator`` (a Mitsuba integrator object or
    dict) nested in ``moment``, pass by pass (module docstring); a ``moment``
    integrator already made (:func:`moment_integrator`) is used as it is.

    The pass plan depends only on the film size, ``spp`` and
    ``max_samples_per_pass``: keep the default so that every render of a
    comparison shares its camera samples. ``progress`` shows a bar over the
    samples per pixel on stderr.
    """
    moment = integrator if _is_moment(integrator) else moment_integrator(integrator)
    names = ("R", "G", "B") + tuple(moment.aov_names())
    film = mi_scene.sensors()[0].film()
    width, height = (int(x) for x in film.size())
    plan = pass_plan(width, height, spp, max_samples=max_samples_per_pass)
    start = time.perf_counter()
    total = None
    with show_progress(spp, label, enabled=progress) as advance:
        for index, n in enumerate(plan):
            # The integrator's own render(), not mi.render(): no differentiable
            # wrapper around it, so Ctrl-C between passes arrives as KeyboardInterrupt.
            out = np.asarray(moment.render(mi_scene, 0, pass_seed(seed, index), n))
            if len(plan) == 1:
                total = out  # one pass: the film's float32 means as they are
            elif total is None:
                total = (n / spp) * out.astype(np.float64)
            else:
                total += (n / spp) * out
            advance(n)
    return MomentOutput(names, total, spp, seed, time.perf_counter() - start, len(plan))


def render_mitsuba(
    compiled,
    *,
    integrator: dict | None = None,
    spp: int | None = None,
    seed: int | None = None,
    progress: bool = False,
    label: str = "mitsuba",
    max_samples_per_pass: int = MAX_SAMPLES_PER_PASS,
) -> Render:
    """Path-trace ``compiled`` (a :class:`~compare.render.compile.CompiledScene`).

    ``integrator``: a Mitsuba integrator dict (default ``path`` as rung R2
    renders it, :func:`~compare.render.integrators.mitsuba_integrator`),
    wrapped in ``moment``. ``spp`` / ``seed`` default to the
    scene's render settings. ``progress`` shows a bar over the passes.
    """
    scene = compiled.scene
    spp = int(spp or scene.render.spp)
    seed = int(scene.render.seed if seed is None else seed)
    nested = integrator or mitsuba_integrator("path", scene)
    out = run_moment(
        compiled.mi_scene,
        nested,
        spp=spp,
        seed=seed,
        progress=progress,
        label=label,
        max_samples_per_pass=max_samples_per_pass,
    )
    return out.render(
        {
            "renderer": "mitsuba",
            "integrator": to_jsonable(nested),
            "materials": compiled.materials,
            "area_lights": compiled.area_lights,
        }
    )
