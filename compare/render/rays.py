"""Rays that go on through a surface, shared by the Phong renderer and rung R0.

Mitsuba's ``si.spawn_ray(d)`` starts the new ray at the hit point offset
along the surface normal (by ``(1 + max|p|) RayEpsilon``, to clear the
surface). For a ray that continues *through* the surface in the same
direction (alpha transparency, a shadow ray passing a transparent surface)
that offset shifts the line sideways: about 1e-3 m per crossing in a scene
of a few metres, a visible error against a closed form. :func:`continue_ray`
keeps the offset's distance from the surface but moves along the ray
instead, so the continued ray lies on the original line.

Importing this module sets Mitsuba up (through :mod:`compare.backend`).
"""

from __future__ import annotations

from compare.backend import mitsuba

__all__ = ["continue_ray"]

mi = mitsuba()
import drjit as dr  # noqa: E402  (after the backend has set the variant)

#: Smallest |cos| between the ray and the normal used to turn the normal offset
#: into a step along the ray (grazing rays step at most 1e4 offsets).
MIN_COS = 1e-4


def continue_ray(si, d):
    """A ray from ``si`` on along unit direction ``d`` (world), starting on
    the line si.p + t d at the distance from the surface at which Mitsuba's
    ``spawn_ray`` would start it: si.p + d (offset / max(|d.n|, MIN_COS)),
    with n the geometric normal ``si.n``. ``maxt`` is infinite."""
    spawned = si.spawn_ray(d)
    offset = dr.norm(spawned.o - si.p)                 # Mitsuba's distance from the surface
    cos = dr.maximum(dr.abs(dr.dot(d, si.n)), MIN_COS)
    ray = mi.Ray3f(spawned)
    ray.o = si.p + d * (offset / cos)
    return ray
