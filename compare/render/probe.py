"""What the camera sees at each pixel centre, by Mitsuba's own ray casts.

:func:`shape_at_pixels` casts the sensor's ray through every pixel centre of
a :class:`~compare.render.compile.CompiledScene` and returns, per pixel, the
index in ``scene.shapes`` of the surface it hits first (-1: nothing, an
emitter or a proxy). The analysis uses it to average a render over one
shape (a ColorChecker patch, :mod:`compare.analysis.patches`).
"""

from __future__ import annotations

import numpy as np

from compare import backend

__all__ = ["shape_at_pixels"]


def shape_at_pixels(compiled, offset: tuple = (0.5, 0.5)) -> np.ndarray:
    """(H, W) int array: the ``scene.shapes`` index of the first surface hit
    by the ray through each pixel centre (sensor ``sample_ray`` at film
    position ((x + 0.5) / W, (y + 0.5) / H)), -1 where no scene surface is hit.
    ``offset``: another point of each pixel, (0, 0) its top-left corner."""
    mi = backend.mitsuba()
    import drjit as dr  # noqa: PLC0415 - drjit loads only after backend.mitsuba() has set libLLVM's path

    scene = compiled.scene
    w, h = scene.camera.width, scene.camera.height
    ys, xs = np.mgrid[0:h, 0:w]
    u = ((xs + offset[0]) / w).ravel().astype(np.float32)
    v = ((ys + offset[1]) / h).ravel().astype(np.float32)
    sensor = compiled.mi_scene.sensors()[0]
    ray, _ = sensor.sample_ray(
        mi.Float(0.0), mi.Float(0.0), mi.Point2f(mi.Float(u), mi.Float(v)), mi.Point2f(0.5, 0.5)
    )
    si = compiled.mi_scene.ray_intersect(ray)
    sid = np.asarray(dr.select(si.is_valid(), dr.reinterpret_array(mi.UInt32, si.shape), 0))
    table = np.full(max(compiled.records, default=0) + 1, -1, dtype=np.int64)
    for key, rec in compiled.records.items():
        if rec.role == "surface":
            table[key] = rec.index
    return table[sid].reshape(h, w)
