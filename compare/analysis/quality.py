"""Quality presets: how much bigger and longer than the scene file a comparison renders.

A registry read by the comparison, the CLI's ``--quality`` choices, the
report and the benchmarks.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from compare.registry import resolve
from compare.render.batches import batch_spp
from compare.scene import Scene

__all__ = ["Quality", "QUALITIES", "resolve_quality", "scaled_scene"]


@dataclass(frozen=True)
class Quality:
    """A preset: resolution ``scale`` of the scene's camera, ``spp_factor`` on
    the scene's spp (references and Phong alike), and N of ``samples:N``."""

    name: str
    scale: float
    spp_factor: float
    samples: int
    description: str


QUALITIES = {
    "preview": Quality("preview", 1.0, 1.0, 16, "the scene files' resolution and spp"),
    "final": Quality("final", 2.0, 4.0, 64, "twice the resolution, four times the spp"),
    "tiny": Quality("tiny", 0.25, 0.25, 4, "for tests: a quarter of the resolution and spp"),
}


def resolve_quality(quality: str | Quality) -> Quality:
    """The :class:`Quality` of a preset name (or a ``Quality``, as it is);
    ValueError / TypeError naming the choices otherwise."""
    return resolve(QUALITIES, quality, what="quality", kind=Quality)


def scaled_scene(scene: Scene, quality: Quality) -> Scene:
    """``scene`` at the quality's resolution and spp (seed unchanged), the spp
    rounded up to a multiple of its batch count
    (:func:`compare.render.batches.batch_spp`: every render of a comparison
    is made in batches of equal size)."""
    cam = scene.camera
    w = max(8, int(round(cam.width * quality.scale)))
    h = max(8, int(round(cam.height * quality.scale)))
    spp = batch_spp(max(2, int(round(scene.render.spp * quality.spp_factor))))
    return replace(
        scene, camera=replace(cam, width=w, height=h), render=replace(scene.render, spp=spp)
    )
