"""Lights in the scene's own words, for the report's Scene section.

:func:`describe_light` turns one light record of :mod:`compare.scene.model`
into a short sentence with the quantities a scene file sets, in world space
and the scene's units (metres; radiance W m⁻² sr⁻¹, intensity W/sr,
irradiance W/m², linear Rec.709 RGB)::

    area light: rectangle 1.6 x 1.6 m at (0.6, 2.8, 0.3), facing -y, radiance 4 W m⁻² sr⁻¹
    point light at (1, 3, 1), 5 W/sr
    spot light at (0, 3, 0) pointing -y, 10 W/sr on the axis, cutoff 30°, beam 20°, mitsuba falloff
    directional light travelling (0, -1, 0), 1 W/m²
    ambient Ia 0.05

An area light's size, centre and facing are where its transform puts it
(:func:`compare.scene.emitters.emitter_geometry`); "facing" is the side the
one-sided emitter lights, named as an axis (``-y``) when it is one and as a
unit vector otherwise. A grey colour prints as one number, any other as
``(r, g, b)``. Numbers have 4 significant digits (:mod:`compare.report.format`).
"""

from __future__ import annotations

import math

import numpy as np

from compare.report.format import fmt
from compare.scene.emitters import emitter_geometry

__all__ = ["describe_light", "light_rows", "vector_text", "colour_text", "RADIANCE_UNIT"]

RADIANCE_UNIT = "W m⁻² sr⁻¹"
_AXES = ("x", "y", "z")


def _clean(values) -> list[float]:
    """Floats with transform round-off (|v| below 1e-12 of the largest) set to 0."""
    v = [float(x) for x in values]
    scale = max((abs(x) for x in v), default=0.0)
    return [0.0 if abs(x) <= 1e-12 * max(scale, 1.0) else x for x in v]


def vector_text(values, digits: int = 4) -> str:
    """``(x, y, z)`` with ``digits`` significant digits per component."""
    return "(" + ", ".join(fmt(x, digits) for x in _clean(values)) + ")"


def colour_text(rgb, unit: str = "", digits: int = 4) -> str:
    """A colour: one number when r = g = b, else ``(r, g, b)``; then the unit."""
    c = _clean(rgb)
    text = fmt(c[0], digits) if len(set(c)) == 1 else vector_text(c, digits)
    return f"{text} {unit}".rstrip()


def _facing(normal) -> str:
    """An axis name (``+x``, ``-y``) for an axis-aligned unit vector, else the vector."""
    n = np.asarray(normal, dtype=np.float64)
    i = int(np.argmax(np.abs(n)))
    if abs(abs(n[i]) - 1.0) < 1e-9:
        return ("+" if n[i] > 0 else "-") + _AXES[i]
    return vector_text(n, 3)


def _area_shape(shape) -> str:
    """``rectangle 1.6 x 1.6 m``, ``disk of radius 0.5 m``, ``sphere of radius 0.2 m``
    (world-space sizes, after the shape's transform)."""
    lin = shape.to_world()[:3, :3]
    if shape.type == "rectangle":
        w, h = shape.params["size"]
        ex = float(np.linalg.norm(lin @ [w, 0.0, 0.0]))
        ey = float(np.linalg.norm(lin @ [0.0, h, 0.0]))
        return f"rectangle {fmt(ex)} x {fmt(ey)} m"
    if shape.type == "disk":
        r = shape.params["radius"]
        a = float(np.linalg.norm(lin @ [r, 0.0, 0.0]))
        b = float(np.linalg.norm(lin @ [0.0, r, 0.0]))
        if math.isclose(a, b, rel_tol=1e-9):
            return f"disk of radius {fmt(a)} m"
        return f"elliptical disk with semi-axes {fmt(a)} and {fmt(b)} m"
    if shape.type == "sphere":
        return f"sphere of radius {fmt(emitter_geometry(shape).radius)} m"
    if shape.type in ("mesh", "cube"):
        geo = emitter_geometry(shape)
        return f"{shape.type} of {fmt(geo.area)} m² ({len(geo.lobes)} normal lobes)"
    return shape.type


def _turn_text(rotation) -> str:
    """``, turned 120° about (0, 1, 0)`` for a rotation matrix (axis-angle,
    the axis's sign chosen so the angle is in [0, 180]), nothing for the identity."""
    r = np.asarray(rotation, dtype=np.float64)
    angle = math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(r) - 1.0) / 2.0))))
    if angle < 1e-6:
        return ""
    axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    if np.linalg.norm(axis) < 1e-9:  # a half turn: the axis from r + I
        w, v = np.linalg.eigh((r + r.T) / 2.0)
        axis = v[:, int(np.argmax(w))]
    axis = axis / np.linalg.norm(axis)
    return f", turned {fmt(angle)}° about {vector_text(axis, 3)}"


def _attenuation_text(light) -> str:
    """``, attenuation 1 / (kc + kl d + kq d²)`` with the numbers, or nothing (1 / d²)."""
    k = getattr(light, "attenuation", None)
    if k is None:
        return ""
    kc, kl, kq = (fmt(x) for x in k)
    return f", attenuation 1 / ({kc} + {kl} d + {kq} d²) (Phong only)"


def describe_light(light) -> str:
    """One light as a sentence in the scene's terms (see the module doc).

    ``light``: a :class:`~compare.scene.model.PointLight`,
    :class:`~compare.scene.model.SpotLight`,
    :class:`~compare.scene.model.DirectionalLight`,
    :class:`~compare.scene.model.AreaLight` or
    :class:`~compare.scene.model.AmbientLight`; any other record prints as its
    type and fields, so a new kind of light never breaks the page.
    """
    kind = getattr(light, "type", type(light).__name__)
    if kind == "point":
        return (
            f"point light at {vector_text(light.position)}, "
            f"{colour_text(light.intensity, 'W/sr')}{_attenuation_text(light)}"
        )
    if kind == "spot":
        profile = f"beam {fmt(light.beam_width)}°, " + (
            f"opengl falloff cos^{fmt(light.spot_exponent)}"
            if light.falloff == "opengl"
            else "mitsuba falloff"
        )
        return (
            f"spot light at {vector_text(light.position)} pointing "
            f"{_facing(light.direction)}, {colour_text(light.intensity, 'W/sr')} on the axis, "
            f"cutoff {fmt(light.cutoff_angle)}°, {profile}{_attenuation_text(light)}"
        )
    if kind == "directional":
        return (
            f"directional light travelling {vector_text(light.direction, 3)}, "
            f"{colour_text(light.irradiance, 'W/m²')}"
        )
    if kind == "area":
        geo = emitter_geometry(light.shape)
        where = f"{_area_shape(light.shape)} at {vector_text(geo.centroid)}"
        facing = (
            "emitting along its triangles' normals"
            if geo.lobes
            else "emitting outward"
            if geo.normal is None
            else f"facing {_facing(geo.normal)}"
        )
        return (
            f"area light: {where}, {facing}, radiance {colour_text(light.radiance, RADIANCE_UNIT)}"
        )
    if kind == "ambient":
        return f"ambient Ia {colour_text(light.ia)}"
    if kind == "constant":
        return (
            f"uniform environment, radiance {colour_text(light.radiance, RADIANCE_UNIT)} "
            "(the path-traced rungs; Phong's ambient Ia)"
        )
    if kind == "envmap":
        from pathlib import Path  # noqa: PLC0415 - only the map's name is shown

        return (
            f"environment map {Path(light.filename).name}, scale {fmt(light.scale)}"
            f"{_turn_text(light.to_world()[:3, :3])} (the path-traced rungs; R0 and Phong: "
            "its 16 median-cut directional lights)"
        )
    fields = getattr(light, "__dataclass_fields__", {})
    parts = [f"{name} {getattr(light, name)}" for name in fields if name != "type"]
    return f"{kind} light" + (": " + ", ".join(parts) if parts else "")


def light_rows(lights) -> list[dict]:
    """``[{"type", "text"}]`` for the page's Lights list, in scene order."""
    return [
        {"type": getattr(light, "type", type(light).__name__), "text": describe_light(light)}
        for light in lights
    ]
