"""Rung RF: Mitsuba's own render of an imported file, as written.

An imported Mitsuba XML scene may ask for what the comparison cannot render
alike on every side (a gaussian reconstruction filter, a thin lens, a
mirrored camera, another sampler: the importer's *approximations*, accepted
with ``--approximate``). Every other render then draws the scene as the
importer rendered it. RF draws the file itself: ``mi.load_file`` of the
source with the same ``-D`` parameters, its own sensor, film filter,
sampler and integrator, so that the step R4 - RF, "import approximation",
is what the approximations change in the image, never folded into a step of
the physics (docs/design.md, "Import approximations").

Only three things are set from the comparison: the film's size (the quality
preset's, which is the file's own at ``preview``; a crop window is widened to
the whole film, as the import renders the whole film), the samples per pixel
and the seeds. The variant is R4's: the spectral one where the scene has
spectra (R4 is spectral), the RGB one otherwise.

Noise from separate launches. A reconstruction filter wider than a pixel
(Mitsuba's default ``gaussian``) spreads each sample over neighbouring
pixels, so the per-pixel moments that ``moment`` keeps would not give a
pixel's variance (neighbours correlate: 0.37 measured). RF is therefore
rendered as B = :func:`~compare.render.batches.batch_count` (spp) separate
launches of spp / B samples with the seeds of
:func:`~compare.render.batches.separate_batch_seeds`; the image is their
mean, the batch means are the B images (in CIE XYZ, Mitsuba's matrix), and
the second moments are set so that the variance of a pixel's mean is the
batches' (``m2 = m1^2 + (spp - 1) s_b^2 / B``, ``s_b^2`` the batches' sample
variance): every statistic downstream reads one consistent variance. RF's
batches share no samples with the other rungs', so a step against RF
has no pairing to gain from, and its batch differences are independent all
the same.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from compare import backend
from compare.colorimetry import MITSUBA_RGB_TO_XYZ
from compare.render.batches import batch_count, separate_batch_seeds
from compare.render.passes import Render
from compare.scene import Scene

__all__ = ["FileSource", "file_source", "render_file"]


@dataclass(frozen=True)
class FileSource:
    """Where RF comes from: the imported file ``path`` and its ``-D``
    parameters ``params`` ((name, value) pairs, as ``mi.load_file`` takes them)."""

    path: str
    params: tuple = ()


def file_source(scene: Scene) -> FileSource | None:
    """The file RF renders for ``scene``: its Mitsuba XML source when the scene
    was read from one, the import approximated something and no field was set
    since (a sweep point's scene is not the file as written); otherwise None:
    RF is R4."""
    origin = scene.origin
    if origin is None or getattr(origin, "format", "") != "xml" or not scene.approximations:
        return None
    if getattr(origin, "edited", False):
        return None
    return FileSource(str(origin.source), tuple(getattr(origin, "params", ()) or ()))


def _load(mi, source: FileSource, width: int, height: int):
    """The file loaded by Mitsuba, its film set to ``width`` x ``height`` (the crop
    window widened to the whole film)."""
    mi_scene = mi.load_file(str(Path(source.path)), **dict(source.params))
    params = mi.traverse(mi_scene)
    sensor = mi_scene.sensors()[0]
    prefix = next((k[: -len("film.size")] for k in params.keys() if k.endswith("film.size")), None)
    if prefix is None:  # a film Mitsuba does not expose (never seen): refuse, never guess
        raise ValueError(f"{source.path}: the film's size cannot be set for rung RF")
    size = mi.ScalarVector2u(width, height)
    params[prefix + "film.size"] = size
    params[prefix + "film.crop_size"] = size
    params[prefix + "film.crop_offset"] = mi.ScalarPoint2u(0, 0)
    params.update()
    got = tuple(int(x) for x in sensor.film().crop_size())
    if got != (width, height):
        raise ValueError(
            f"{source.path}: rung RF's film is {got[0]} x {got[1]}, not {width} x {height}"
        )
    return mi_scene


def render_file(scene: Scene, source: FileSource, *, spp: int, seed: int, spectral: bool) -> Render:
    """Rung RF of ``scene`` (already scaled to its quality): ``source`` rendered
    by Mitsuba at the scene's resolution, ``spp`` samples per pixel in
    :func:`batch_count` separate launches (module docstring), in the spectral
    variant when ``spectral``. Returns a :class:`~compare.render.passes.Render`
    (linear Rec.709 radiance, clipped at 0 as R4's; XYZ moments and batch means)."""
    width, height = scene.camera.width, scene.camera.height
    count = batch_count(spp)
    per_batch = spp // count
    start = time.perf_counter()
    images = []

    def run(mi):
        mi_scene = _load(mi, source, width, height)
        integrator = mi_scene.integrator()
        for s in separate_batch_seeds(seed, count):
            # the integrator's own render(), as every render of the project
            out = integrator.render(mi_scene, 0, s, per_batch)
            images.append(np.asarray(out, np.float64)[..., :3])
        return mi.variant()

    if spectral:
        with backend.spectral() as mi:
            variant = run(mi)
    else:
        variant = run(backend.mitsuba())
    rgb_batches = np.stack(images)  # (B, H, W, 3)
    xyz_batches = rgb_batches @ np.asarray(MITSUBA_RGB_TO_XYZ, np.float64).T
    m1 = xyz_batches.mean(axis=0)
    spread = xyz_batches.var(axis=0, ddof=1) if count > 1 else np.zeros_like(m1)
    # the variance of the mean is the batches' (module docstring), through moments
    m2 = m1 * m1 + (spp - 1) * spread / count
    settings = {
        "renderer": "mitsuba",
        "rung": "RF",
        "file": source.path,
        "params": dict(source.params),
        "variant": variant,
        "batches": count,
        "launches": count,
        "gamut": "clipped at 0",
    }
    f32 = np.float32
    return Render(
        np.maximum(rgb_batches.mean(axis=0), 0.0).astype(f32),
        int(spp),
        int(seed),
        time.perf_counter() - start,
        settings,
        m1.astype(f32),
        m2.astype(f32),
        xyz_batches.astype(f32),
    )
