"""Rays that go on through a surface, shared by the Phong renderer and rung R0.

Mitsuba's ``si.spawn_ray(d)`` starts the new ray at the hit point offset
along the surface normal (by ``(1 + max|p|) RayEpsilon``, to clear the
surface). For a ray that continues *through* the surface in the same
direction (alpha transparency, a shadow ray passing a transparent surface)
that offset shifts the line sideways: about 1e-3 m per crossing in a scene
of a few metres, a visible error against a closed form. :func:`continue_ray`
keeps the offset's distance from the surface but moves along the ray
instead, so the continued ray lies on the original line.
:func:`transmittance` follows a shadow ray through transparent surfaces
(the Phong renderer's scaled shadows, R0's ``mask`` surfaces) that way.

Importing this module sets Mitsuba up (through :mod:`compare.backend`).
"""

from __future__ import annotations

from compare.backend import mitsuba

__all__ = ["continue_ray", "transmittance", "pixel_centre_rays"]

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
    offset = dr.norm(spawned.o - si.p)  # Mitsuba's distance from the surface
    cos = dr.maximum(dr.abs(dr.dot(d, si.n)), MIN_COS)
    ray = mi.Ray3f(spawned)
    ray.o = si.p + d * (offset / cos)
    return ray


def transmittance(scene, ray, active, kt_of, *, cap: int, owner=None, clear: bool = False):
    """Product of the transmission of the surfaces ``ray`` meets before its
    maxt (mi.Float): ``kt_of(si, r, hit)`` (mi.Float, 0 for an opaque surface)
    at each hit, each crossing continued on the ray's own line
    (:func:`continue_ray`) with the distance left; 0 after ``cap`` crossings.
    ``owner`` (a shape id, mi.UInt32 or int, 0 for none): a hit on that shape
    ends the ray with the product so far (a triangle emitter's own shell does
    not shadow its ``center`` lobes). A Dr.Jit loop: lanes stop when done.
    ``clear``: return (product, clear), ``clear`` (mi.Bool) where the ray met
    no surface before its maxt (or first met ``owner``): what
    ``~scene.ray_test(ray, active)`` says, without a second ray."""

    def body(o, d, maxt, t, crossings, alive):
        r = mi.Ray3f(o, d)
        r.maxt = maxt
        si = scene.ray_intersect(r, mi.RayFlags.Minimal, False, alive)
        hit = alive & si.is_valid()
        if owner is not None:
            own = dr.reinterpret_array(mi.UInt32, si.shape) == owner
            hit &= ~(own & (owner != 0))
        kt = kt_of(si, r, hit)
        t = dr.select(hit, t * kt, t)
        crossings = dr.select(hit, crossings + 1, crossings)
        t = dr.select(hit & (crossings > cap), 0.0, t)
        onward = continue_ray(si, d)
        o = dr.select(hit, onward.o, o)
        maxt = dr.select(hit, maxt - dr.norm(onward.o - r.o), maxt)
        return o, d, maxt, t, crossings, hit & (t > 0.0)

    start = (
        mi.Point3f(ray.o),
        mi.Vector3f(ray.d),
        mi.Float(ray.maxt),
        dr.select(active, mi.Float(1.0), 0.0),
        dr.zeros(mi.UInt32, dr.width(ray.o)),
        mi.Bool(active),
    )
    out = dr.while_loop(state=start, cond=lambda *state: state[-1], body=body)
    return (out[3], out[4] == 0) if clear else out[3]


def pixel_centre_rays(mi_scene, width: int, height: int):
    """One camera ray through each pixel centre of ``mi_scene``'s first
    sensor, lane ``y * width + x`` for pixel (x, y), row 0 the top: the
    sensor's ``sample_ray`` at film position ((x + 0.5) / W, (y + 0.5) / H),
    aperture sample (0.5, 0.5), time 0 (the pixel-centre renders of the
    Phong renderer and of R0, :mod:`compare.analysis.external`)."""
    idx = dr.arange(mi.UInt32, width * height)
    y = idx // width
    x = idx - y * width
    film = mi.Point2f((mi.Float(x) + 0.5) / width, (mi.Float(y) + 0.5) / height)
    ray, _ = mi_scene.sensors()[0].sample_ray(0.0, 0.0, film, mi.Point2f(0.5))
    return ray
