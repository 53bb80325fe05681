"""The one rule from what a Mitsuba render estimates to the integrator that renders it.

``render --integrator`` and the rungs of the ladder (:mod:`compare.render.ladder`)
both ask :func:`mitsuba_integrator`, so a ``direct`` render from the command line
is R1's integrator and a ``path`` render is R2's:

==========  ==================================  =========================================
kind        opaque scene                        a scene with a transparent material
==========  ==================================  =========================================
direct      ``direct``                          ``volpath``, max_depth 2
path        ``path``, the scene's max_depth     ``volpath``, the scene's max_depth
volpath     ``volpath``, the scene's max_depth  ``volpath``, the scene's max_depth
==========  ==================================  =========================================

Russian roulette starts at depth :data:`RR_DEPTH` (Mitsuba's default), written
out so that the cache key and the metadata say it. Mitsuba's ``direct`` and
``path`` cannot see a light through a ``mask`` surface (their shadow rays stop
at it); ``volpath``'s shadow rays pass it scaled by its opacity, and passing one
does not count as a bounce, so on a transparent scene ``volpath`` with max_depth
2 estimates what ``direct`` estimates on an opaque one (the ladder's docstring).

A light module: no Mitsuba import.
"""

from __future__ import annotations

__all__ = ["INTEGRATORS", "RR_DEPTH", "has_transparency", "mitsuba_integrator"]

#: The kinds :func:`mitsuba_integrator` takes (``render --integrator``'s choices).
INTEGRATORS = ("direct", "path", "volpath")
#: Mitsuba's default depth at which Russian roulette starts.
RR_DEPTH = 5


def has_transparency(scene) -> bool:
    """Some material of the scene lets light through (kt > 0)."""
    return any(m.transparent for m in scene.materials.values())


def mitsuba_integrator(kind: str, scene) -> dict:
    """The Mitsuba integrator dict that renders ``kind`` (one of
    :data:`INTEGRATORS`) on ``scene``: ``volpath`` in place of ``direct`` and
    ``path`` where the scene has a transparent material (module docstring)."""
    if kind not in INTEGRATORS:
        raise ValueError(f"integrator: found {kind!r}, expected one of {', '.join(INTEGRATORS)}")
    transparent = has_transparency(scene)
    if kind == "direct":
        if not transparent:
            return {"type": "direct"}
        return {"type": "volpath", "max_depth": 2, "rr_depth": RR_DEPTH}
    return {
        "type": "volpath" if transparent or kind == "volpath" else "path",
        "max_depth": scene.render.max_depth,
        "rr_depth": RR_DEPTH,
    }
