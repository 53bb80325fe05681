"""Batches: every render's samples split into B interleaved groups, in one launch.

The noise of a comparison's numbers (a step's energy, the total RMSE, the
shares) comes from the spread of *batch means*
(:mod:`compare.analysis.batch_stats`): each render's samples of a pixel are
split into ``B`` = :func:`batch_count` (spp) groups, and every render of a
comparison puts the same samples in the same batch. Since all renders of a
comparison share their seed and spp (:mod:`compare.render.passes`), batch
``b`` of one rung and batch ``b`` of another trace the same camera samples
with the same random numbers wherever they compute alike, so the difference
of two rungs' batch ``b`` carries their correlation, and a step between two
identical rungs is exactly 0 in every batch.

How: Mitsuba's ``SamplingIntegrator.render`` (JIT variants) launches one
wavefront of ``pixels x spp`` samples in which lane ``i`` is sample
``i % spp`` of pixel ``i // spp`` (``src/render/integrator.cpp``,
``idx = arange(wavefront_size) / spp_per_pass``); the integrator's
``sample`` sees its lanes in that order. ``BatchedMoment`` (made by
:func:`batch_integrator`) wraps the ``moment`` integrator, puts sample ``s``
of a pixel in batch ``s % B`` and adds, per requested XYZ source
(``moment``'s first-moment AOVs, e.g. ``nested`` or ``nested.classic``), the
sample's XYZ into a sum per (pixel, batch) with an atomic add, in the same
launch; :func:`compare.render.passes.run_moment` divides the sums by spp / B
after the render's passes. Each sample counts in its own pixel only, which
is the box filter every render uses. Separate launches per batch were
measured 20-65 % slower on the suite's small images; the atomic adds cost
about 5 ms a render there. :func:`batch_counts` is the check that the lane
order is as assumed (every pixel gets exactly spp / B samples in each batch).

With a sampler that stratifies a pixel's samples jointly (``stratified``,
``multijitter``, ...), the batches are not independent of one another and
their spread over-estimates the noise (a conservative error); the
``independent`` sampler, the project's default, gives independent batches.
"""

from __future__ import annotations

import numpy as np

from compare import backend

__all__ = [
    "MAX_BATCHES",
    "batch_count",
    "batch_spp",
    "separate_batch_seeds",
    "batch_integrator",
    "is_batched",
    "batch_counts",
    "sum_bytes",
    "reduce_mode",
    "SLOT",
]

#: Most batches per render: enough degrees of freedom (B - 1 = 7) for the
#: t-intervals of :mod:`compare.analysis.batch_stats`, few sums per pixel.
MAX_BATCHES = 8


def batch_count(spp: int) -> int:
    """B = min(:data:`MAX_BATCHES`, spp): the number of batches of a render at ``spp``."""
    spp = int(spp)
    if spp < 1:
        raise ValueError(f"spp must be >= 1, got {spp}")
    return min(MAX_BATCHES, spp)


def separate_batch_seeds(seed: int, count: int) -> tuple:
    """Seeds of ``count`` batches rendered as separate launches, fixed by
    ``seed`` and distinct from it (32 bit): the validation's paired R0 and
    Phong batches, rung RF's batches (:mod:`compare.render.file_reference`)."""
    return tuple(
        (int(seed) * 0x2545F491 + (k + 1) * 0x9E3779B9 + 0x7F4A7C15) & 0xFFFFFFFF
        for k in range(count)
    )


def batch_spp(spp: int) -> int:
    """``spp`` rounded up to a multiple of its :func:`batch_count` (so every
    batch of every pixel holds the same number of samples)."""
    b = batch_count(spp)
    return -(-int(spp) // b) * b


#: Floats per (source, pixel, batch): its X, Y, Z and a count (:func:`batch_counts`;
#: 0 unless counting). Four contiguous floats make one packet scatter-add on the
#: LLVM backend (Dr.Jit's ``JitFlag.PacketOps`` with ``ReduceMode.Expand``).
SLOT = 4

#: Most bytes the expanded copies of the sums may take (one copy per thread of
#: Dr.Jit's pool, ``ReduceMode.Expand``): beyond it, plain atomic adds. 32 MiB
#: covers the suite's preview renders on 2 threads (160 x 120, three colours:
#: 15 MiB) and keeps a final-quality one, or a machine of many cores, from
#: holding a copy per core (obj_table at final: 55 MiB on 2 threads).
EXPAND_BYTES = 32 << 20


def sum_bytes(pixels: int, spp: int, sources: int) -> int:
    """The most memory (bytes) a render's batch sums take while it runs:
    ``sources`` colours x B batches x ``pixels`` x :data:`SLOT` float32, plus
    one copy per thread of Dr.Jit's pool where :func:`reduce_mode` expands
    them (the memory estimate of :mod:`compare.analysis.budget` reads this)."""
    size = max(1, int(sources)) * batch_count(spp) * int(pixels) * SLOT
    copies = 1 + (_threads() if 4 * size * _threads() <= EXPAND_BYTES else 0)
    return 4 * size * copies


def _threads() -> int:
    """Dr.Jit's thread pool (its default, the cores, before Mitsuba is loaded)."""
    import os  # noqa: PLC0415 - only the estimate asks

    return max(1, os.cpu_count() or 1)


def reduce_mode(size: int):
    """How a render adds into sums of ``size`` floats: on the LLVM backend
    ``ReduceMode.Expand`` (a copy per thread, non-atomic packet adds, merged
    after the launch) while the copies fit in :data:`EXPAND_BYTES`, else
    ``ReduceMode.Direct`` (atomic adds, the CUDA backend's way).

    Measured on lambert_plane at preview (96 x 96, 64 spp, 3 batched colours,
    2 threads): the batches cost 10 ms of a 45 ms Phong pass with one atomic
    add per float, 1.6 ms with the 4-wide packets."""
    import drjit as dr  # noqa: PLC0415 - drjit loads only after backend.mitsuba() has set libLLVM's path

    mi = backend.mitsuba()
    if (
        dr.backend_v(mi.Float) == dr.JitBackend.LLVM
        and 4 * size * max(1, dr.thread_count()) <= EXPAND_BYTES
    ):
        return dr.ReduceMode.Expand
    return dr.ReduceMode.Direct


_CLASSES: dict = {}


def _batched_class():
    """The wrapper class for the Mitsuba variant in force (Mitsuba's Python
    integrators are per variant: rung R4 makes its own in the spectral one)."""
    mi = backend.mitsuba()
    variant = mi.variant()
    if variant in _CLASSES:
        return _CLASSES[variant]
    import drjit as dr  # noqa: PLC0415 - drjit loads only after backend.mitsuba() has set libLLVM's path

    UInt32, Float = mi.UInt32, mi.Float
    Array4f = mi.Vector4f

    class BatchedMoment(mi.SamplingIntegrator):
        """``moment`` plus per-batch sums of some of its XYZ AOVs (module docstring)."""

        def __init__(self, props=None):
            super().__init__(props if props is not None else mi.Properties())
            self.nested = None
            self.batches = 0
            self.spp = 1
            self.where = []  # (index of source.X in the nested AOVs, source)
            self.counting = False
            self.sums = None  # Float[S * B * pixels * 4]: (source, pixel, batch, XYZ + count)
            self.pixels = 0
            self.mode = dr.ReduceMode.Direct

        def aov_names(self):
            return list(self.nested.aov_names())

        def start(self, pixels: int):
            """Zero the sums for a render of ``pixels`` film pixels (all its passes)."""
            self.pixels = int(pixels)
            size = max(1, len(self.where)) * self.batches * self.pixels * SLOT
            self.sums = dr.zeros(Float, max(1, size))
            self.mode = reduce_mode(size)

        def sample(self, scene, sampler, ray, medium=None, active=True):
            spec, valid, aovs = self.nested.sample(scene, sampler, ray, medium, active)
            if self.batches and self.where:
                aovs = list(aovs)
                lane = dr.arange(UInt32, dr.width(aovs[0]))
                pixel = lane // self.spp  # Mitsuba's lane -> pixel rule
                batch = (lane - pixel * self.spp) % self.batches
                cell = pixel * self.batches + batch  # a lane's neighbours write near it
                cells = self.batches * self.pixels
                for k, (index, _) in enumerate(self.where):
                    count = Float(1.0 if self.counting and k == 0 else 0.0)
                    value = Array4f(aovs[index], aovs[index + 1], aovs[index + 2], count)
                    # one 4-wide packet per sample and source: slots cell * 4 .. cell * 4 + 3
                    dr.scatter_reduce(
                        dr.ReduceOp.Add, self.sums, value, cell + k * cells, active, mode=self.mode
                    )
            return spec, valid, aovs

        def configure(self, *, batches: int, sources=()):
            """Sum ``batches`` batches of each XYZ AOV group in ``sources``
            (0 batches: none); ValueError for a group ``moment`` does not write."""
            names = list(self.nested.aov_names())
            where = []
            for source in sources:
                try:
                    index = names.index(f"{source}.X")
                except ValueError:
                    raise ValueError(
                        f"batches: the moment integrator has no XYZ AOVs {source}.X/Y/Z "
                        f"(it has {names})"
                    ) from None
                if names[index + 1 : index + 3] != [f"{source}.Y", f"{source}.Z"]:
                    raise ValueError(f"batches: {source}.X/Y/Z are not consecutive in {names}")
                where.append((index, source))
            self.batches = int(batches)
            self.where = where

        def sources(self) -> list:
            return [source for _, source in self.where]

        def batch_sums(self):
            """(B, pixels, K) numpy float64 of the sums (after the render's passes):
            K = 3 per source (its XYZ), plus the count with ``counting``."""
            sums = np.asarray(self.sums, dtype=np.float64)
            sums = sums.reshape(len(self.where), self.pixels, self.batches, SLOT)
            parts = [sums[k, ..., :3] for k in range(len(self.where))]
            if self.counting and self.where:
                parts.append(sums[0, ..., 3:])
            return np.concatenate(parts, axis=-1).transpose(1, 0, 2)

    name = "lc_batched_moment"
    mi.register_integrator(name, lambda props: BatchedMoment(props))
    _CLASSES[variant] = (BatchedMoment, name)
    return _CLASSES[variant]


def batch_integrator(moment, *, batches: int, sources=("nested",), counting: bool = False):
    """``moment`` (Mitsuba's ``moment`` integrator, made in the variant in
    force) wrapped so that it also sums ``batches`` batches of each of
    ``sources`` (names of XYZ first-moment AOV groups of ``moment``:
    ``nested`` for the nested integrator's colour, ``nested.<prefix>`` for a
    colour the nested integrator writes as AOVs ``<prefix>.X/Y/Z``).
    ``counting`` also sums 1 per sample, so that :func:`batch_counts` can
    check the lane order. Before each render, ``configure`` sets
    the batches and sources and the attribute ``spp`` that render's spp (a
    multiple of the batches): :func:`compare.render.passes.run_moment` does."""
    mi = backend.mitsuba()
    _, name = _batched_class()
    integrator = mi.load_dict({"type": name})
    integrator.nested = moment
    integrator.counting = bool(counting)
    integrator.configure(batches=batches, sources=sources if batches else ())
    return integrator


def is_batched(integrator) -> bool:
    """Whether ``integrator`` is a :func:`batch_integrator` wrapper (of any variant)."""
    return any(isinstance(integrator, cls) for cls, _ in _CLASSES.values())


def batch_counts(integrator, spp: int) -> np.ndarray:
    """(B, pixels) the samples each batch got in each pixel, as a fraction of
    spp / B, of a render made with ``counting=True``: 1.0 everywhere when the
    lane order is the one of the module docstring."""
    sums = integrator.batch_sums()
    return sums[..., -1] / (spp / integrator.batches)
