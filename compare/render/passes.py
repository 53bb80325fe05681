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
from compare.render.batches import batch_count, batch_integrator, is_batched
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
    "moment_source",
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
    ``batch_xyz``: (B, H, W, 3) float32, the CIE XYZ mean of each pixel over
    each of the render's B batches of samples (:mod:`compare.render.batches`;
    their mean is ``m1_xyz``), or None (a render without batches).
    """

    image: np.ndarray
    spp: int
    seed: int
    seconds: float
    settings: dict = field(default_factory=dict)
    m1_xyz: np.ndarray | None = None
    m2_xyz: np.ndarray | None = None
    batch_xyz: np.ndarray | None = None

    @property
    def has_moments(self) -> bool:
        return self.m1_xyz is not None

    @property
    def batches(self) -> int:
        """B, the number of batches (0 for a render without them)."""
        return 0 if self.batch_xyz is None else int(self.batch_xyz.shape[0])

    def variance_of_mean_xyz(self) -> np.ndarray:
        """(H, W, 3) variance of each pixel's mean in XYZ, unbiased:
        max(0, m2 - m1^2) / (spp - 1) (:func:`compare.render.moments.variance_of_mean`)."""
        if not self.has_moments:
            raise ValueError("this render carries no moments")
        return variance_of_mean(self.m1_xyz, self.m2_xyz, self.spp)

    def layers(self) -> dict:
        """Extra EXR layers: the XYZ moments and batch means, when present."""
        if not self.has_moments:
            return {}
        return moment_layers(self.m1_xyz, self.m2_xyz, self.batch_xyz)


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


def pass_plan(
    width: int, height: int, spp: int, *, max_samples=MAX_SAMPLES_PER_PASS, multiple: int = 1
) -> PassPlan:
    """Split ``spp`` into passes of at most ``max_samples`` samples (>= 1 spp
    each), each pass's spp a multiple of ``multiple`` (the batch count: every
    pass then adds spp / B samples to each batch), whatever the sample limit."""
    per_pass = max(1, min(spp, max_samples // max(1, width * height)))
    per_pass = max(multiple, per_pass // multiple * multiple)
    return PassPlan(per_pass, spp // per_pass, spp % per_pass)


def pass_seed(seed: int, index: int) -> int:
    """Seed of pass ``index``: distinct per pass, fixed by the user's seed (32 bit)."""
    return (seed * 0x9E3779B1 + index * 0x85EBCA77 + 1) & 0xFFFFFFFF


@dataclass(frozen=True)
class MomentOutput:
    """The per-pixel means of one ``moment`` render over all its passes.

    ``names``: the channel names, ``R, G, B`` then ``moment``'s AOV names;
    ``data``: (H, W, C), each channel's mean over the pixel's samples (box
    filter): float32 from a single pass, float64 when passes were averaged.
    ``spp``, ``seed``, ``seconds`` (wall time), ``passes``; ``batch_xyz``:
    {source: (B, H, W, 3) float64 XYZ batch means} (:mod:`compare.render.batches`).
    """

    names: tuple
    data: np.ndarray
    spp: int
    seed: int
    seconds: float
    passes: int
    batch_xyz: dict = field(default_factory=dict)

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
        else:
            rgb = self.channels([f"nested.{prefix}.{c}" for c in "RGB"])
        source = moment_source(prefix)
        m1 = self.channels([f"{source}.{c}" for c in XYZ])
        m2 = self.channels([f"m2_{source}.{c}" for c in XYZ])
        batches = self.batch_xyz.get(source)
        settings = {
            **settings,
            "variant": backend.current().variant,
            "passes": self.passes,
            "batches": 0 if batches is None else len(batches),
        }

        def f32(x):  # a view of the output when it is float32 already
            return None if x is None else np.asarray(x, dtype=np.float32)

        return Render(
            f32(rgb), self.spp, self.seed, self.seconds, settings, f32(m1), f32(m2), f32(batches)
        )


def moment_source(prefix: str | None) -> str:
    """The name ``moment`` gives the first-moment XYZ AOVs of a colour: ``nested``
    for the nested integrator's own, ``nested.<prefix>`` for one it writes as
    AOVs ``<prefix>.X/Y/Z`` (the second moments add ``m2_``)."""
    return "nested" if prefix is None else f"nested.{prefix}"


def moment_integrator(integrator):
    """Mitsuba's ``moment`` around ``integrator`` (a Mitsuba integrator or its
    dict), made in the variant in force, inside the project's batch wrapper
    (:func:`compare.render.batches.batch_integrator`; :func:`run_moment` sets
    its batches per render). :func:`run_moment` takes the result as it is:
    rung R4 makes its own once in the spectral variant and renders it from the
    RGB variant (Mitsuba's objects render in C++, whatever variant the Python
    module has set)."""
    mi = backend.mitsuba()
    nested = integrator if not isinstance(integrator, dict) else mi.load_dict(integrator)
    moment = mi.load_dict({"type": "moment", "nested": nested})
    if not backend.current().vectorized:
        # scalar variants render pixel by pixel (no wavefront lanes to put in
        # batches), and a Python wrapper would run per sample: no batches there
        return moment
    return batch_integrator(moment, batches=0)


def _is_moment(integrator) -> bool:
    """Mitsuba's own ``moment`` (what :func:`moment_integrator` makes in a scalar variant)."""
    name = getattr(integrator, "class_name", None)
    return callable(name) and name() == "MomentIntegrator"


def default_batches(spp: int) -> int:
    """The batches a render at ``spp`` gets by default: :func:`batch_count`
    when it divides ``spp``, else 0 (no batches; the comparison rounds its spp
    up, :func:`compare.render.batches.batch_spp`, so it always has them)."""
    b = batch_count(spp)
    return b if spp % b == 0 else 0


def run_moment(
    mi_scene,
    integrator,
    *,
    spp: int,
    seed: int,
    progress: bool = False,
    label: str = "render",
    max_samples_per_pass: int = MAX_SAMPLES_PER_PASS,
    batches: int | None = None,
    batch_sources=("nested",),
) -> MomentOutput:
    """Render ``mi_scene`` with ``integrator`` (a Mitsuba integrator object or
    dict) nested in ``moment``, pass by pass (module docstring); a ``moment``
    integrator already made (:func:`moment_integrator`) is used as it is.

    ``batches``: B, the batches of the samples (:mod:`compare.render.batches`;
    default :func:`default_batches`, 0 for none; always none in a scalar
    variant); ``spp`` must be a multiple of it. ``batch_sources``: the XYZ AOV groups that get batch means
    (``nested``: the nested integrator's colour). The pass plan depends only
    on the film size, ``spp``, B and ``max_samples_per_pass``: keep the
    default so that every render of a comparison shares its camera samples.
    ``progress`` shows a bar over the samples per pixel on stderr.
    """
    if is_batched(integrator) or _is_moment(integrator):
        moment = integrator  # made already (rung R4's, in the spectral variant)
    else:
        moment = moment_integrator(integrator)
    batches = default_batches(spp) if batches is None else int(batches)
    if batches < 0 or (batches and spp % batches):
        raise ValueError(f"spp ({spp}) must be a multiple of the batch count ({batches})")
    batched = is_batched(moment)  # not in scalar variants (moment_integrator)
    if batched:
        moment.configure(batches=batches, sources=tuple(batch_sources) if batches else ())
    else:
        batches = 0
    names = ("R", "G", "B") + tuple(moment.aov_names())
    film = mi_scene.sensors()[0].film()
    width, height = (int(x) for x in film.crop_size())
    if batched:
        moment.start(width * height)
    plan = pass_plan(width, height, spp, max_samples=max_samples_per_pass, multiple=max(1, batches))
    start = time.perf_counter()
    total = None
    with show_progress(spp, label, enabled=progress) as advance:
        for index, n in enumerate(plan):
            if batched:
                moment.spp = n  # the lane -> batch rule needs the pass's spp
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
    batch_xyz = {}
    if batches and moment.sources():
        # sums over spp / B samples per batch and pixel -> batch means, (B, H, W, 3)
        # each, float32 as the sums are (and as the cache's EXR layers keep them)
        sums = (moment.batch_sums() / (spp / batches)).astype(np.float32)
        for k, source in enumerate(moment.sources()):
            batch_xyz[source] = sums[..., 3 * k : 3 * k + 3].reshape(batches, height, width, 3)
    return MomentOutput(names, total, spp, seed, time.perf_counter() - start, len(plan), batch_xyz)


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
