"""An environment map as every render sees it: the pixels, Mitsuba's emitter, the N lights.

One reader for every render: the map's pixels come from Mitsuba's own
``Bitmap`` (OpenEXR, Radiance HDR; converted to float32 linear RGB as the
``envmap`` plugin converts it), and the same array is handed to Mitsuba's
``envmap`` emitter (rungs R1-R4, and the other compiles for the rays that
miss) and to the median cut (:func:`compare.shading.environment.median_cut`)
that gives rung R0 and the Phong renderer their ``lights:N`` directional
lights. So the lights carry exactly the map's power as the path tracer sees it
(docs/design.md#environment-maps).

Conventions: the map's frame is Mitsuba's (+y up, a direction d sees
u = atan2(d.x, -d.z) / (2 pi), v = acos(d.y) / pi), turned into the world by
the light's ``to_world`` rotation; radiance in W/(m^2 sr), times ``scale``;
a :class:`~compare.render.phong_options.DirectionalSource`'s ``direction`` is
its direction of travel (from the light into the scene), the negative of the
median cut's direction toward the light.

Importing this module does not start Mitsuba.
"""

from __future__ import annotations

import functools
import os
from typing import NamedTuple

import numpy as np

from compare import backend
from compare.scene.model import EnvmapLight
from compare.shading.environment import (
    check_environment_map,
    environment_power,
    median_cut,
    prefilter_phong,
    sh9_irradiance_matrix,
    sh9_project,
)

__all__ = [
    "DEFAULT_LIGHTS",
    "environment_map",
    "environment_lights",
    "envmap_emitter",
    "environment_mean",
    "rotation_of",
    "ImageBasedLight",
    "image_based_light",
    "prefilter_rows",
]

#: N of the ``lights:N`` strategy by default (Debevec's median cut; the issue
#: "Real scenes" asks for 16): R0 and the Phong chain variants use it.
DEFAULT_LIGHTS = 16


@functools.lru_cache(maxsize=8)
def _read(path: str, stamp: tuple) -> np.ndarray:
    mi = backend.mitsuba()
    bitmap = mi.Bitmap(path).convert(
        mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32, srgb_gamma=False
    )
    pixels = np.array(bitmap, dtype=np.float32, copy=True)
    pixels = check_environment_map(pixels, f"environment map {path}").astype(np.float32)
    pixels.setflags(write=False)
    return pixels


def environment_map(light: EnvmapLight) -> np.ndarray:
    """The map's pixels, (H, W, 3) float32 linear RGB radiance without ``scale``
    (read once per file version: cached on its path, size and modification time)."""
    st = os.stat(light.filename)
    return _read(str(light.filename), (st.st_size, st.st_mtime_ns))


def environment_mean(light: EnvmapLight) -> np.ndarray:
    """The map's mean radiance over the sphere times ``scale``, RGB W/(m^2 sr):
    its power (the integral of L dw, as Mitsuba interpolates the map) over 4 pi.
    The ``ambient`` stand-in's Ia: with ka = kd, Ia ka is what a diffuse
    surface reflects under the map's mean, unoccluded."""
    return environment_power(environment_map(light)) * (float(light.scale) / (4.0 * np.pi))


def rotation_of(light: EnvmapLight) -> np.ndarray:
    """The 3 x 3 rotation of the light's ``to_world`` (map frame -> world)."""
    return np.asarray(light.to_world(), np.float64)[:3, :3]


@functools.lru_cache(maxsize=32)
def _lights(path: str, stamp: tuple, rotation: tuple, scale: float, n: int) -> tuple:
    from compare.render.phong_options import DirectionalSource  # noqa: PLC0415 - phong_options imports this module

    found = median_cut(_read(path, stamp), n)
    r = np.asarray(rotation, np.float64).reshape(3, 3)
    out = []
    for toward, irradiance in zip(found.directions, found.irradiance):
        travel = -(r @ toward)
        travel = travel / np.linalg.norm(travel)
        out.append(
            DirectionalSource(
                tuple(float(c) for c in travel), tuple(float(c) * scale for c in irradiance)
            )
        )
    return tuple(out)


def environment_lights(light: EnvmapLight, n: int = DEFAULT_LIGHTS) -> tuple:
    """The map as ``n`` directional lights (median cut, world space, ``scale``
    applied): a tuple of :class:`~compare.render.phong_options.DirectionalSource`,
    brightest first; their irradiances sum to the map's power times ``scale``."""
    st = os.stat(light.filename)
    rotation = tuple(float(x) for x in rotation_of(light).ravel())
    stamp = (st.st_size, st.st_mtime_ns)
    return _lights(str(light.filename), stamp, rotation, float(light.scale), int(n))


def envmap_emitter(mi, light: EnvmapLight) -> dict:
    """Mitsuba's ``envmap`` emitter dict of ``light``: the same pixels
    (:func:`environment_map`) as a Bitmap, its ``scale`` and ``to_world``."""
    return {
        "type": "envmap",
        "bitmap": mi.Bitmap(np.array(environment_map(light), dtype=np.float32)),  # a writable copy
        "scale": float(light.scale),
        "to_world": mi.ScalarTransform4f(np.asarray(light.to_world(), np.float64).tolist()),
    }


class ImageBasedLight(NamedTuple):
    """What the Phong renderer's ``ibl`` stand-in reads of a map (module docstring
    of :mod:`compare.shading.environment` for the conventions).

    ``irradiance`` (3, 4, 4): per RGB channel the quadratic form of the
    nine-coefficient irradiance in *world* space, E_c(n) = [n 1] M_c [n 1]^T in
    W/m^2 for a unit world normal n, ``scale`` applied; ``exponents`` (E,) the
    Phong exponents prefiltered, ``maps`` (E, h, w, 3) float32 the
    prefiltered radiance S_n over the reflection direction in the *map's*
    frame (``scale`` applied), ``to_map`` (3, 3) the rotation world -> map."""

    irradiance: np.ndarray
    exponents: tuple
    maps: np.ndarray
    to_map: np.ndarray


def prefilter_rows(exponents) -> int:
    """Rows of the prefiltered maps (columns twice as many): 64, or 128 once an
    exponent passes 100, whose lobe (1 / sqrt(n) = 0.1 rad wide) the 64 rows'
    0.05 rad spacing no longer resolves; at n = 1000 the 128 rows' 0.025 rad
    are about the lobe's width, and the lookup's bilinear error is stated in
    :func:`compare.shading.environment.prefilter_phong`."""
    return 128 if max(exponents, default=0.0) > 100.0 else 64


@functools.lru_cache(maxsize=8)
def _ibl(path: str, stamp: tuple, rotation: tuple, scale: float, exponents: tuple):
    pixels = _read(path, stamp).astype(np.float64)
    r = np.asarray(rotation, np.float64).reshape(3, 3)  # map -> world
    local = sh9_irradiance_matrix(sh9_project(pixels)) * scale
    # [n_map 1] = A [n_world 1] with A = diag(R^T, 1): M_world = A^T M A
    a = np.eye(4)
    a[:3, :3] = r.T
    world = np.einsum("ij,cjk,kl->cil", a.T, local, a)
    rows = prefilter_rows(exponents)
    maps = (prefilter_phong(pixels, list(exponents), out_shape=(rows, 2 * rows)) * scale).astype(
        np.float32
    )
    return ImageBasedLight(world, exponents, maps, r.T.copy())


def image_based_light(light: EnvmapLight, exponents) -> ImageBasedLight:
    """The ``ibl`` stand-in's data for ``light`` and the Phong exponents of the
    scene's glossy materials (cached per file version, rotation, scale and exponents)."""
    st = os.stat(light.filename)
    rotation = tuple(float(x) for x in rotation_of(light).ravel())
    exps = tuple(sorted({float(e) for e in exponents})) or (1.0,)
    return _ibl(
        str(light.filename), (st.st_size, st.st_mtime_ns), rotation, float(light.scale), exps
    )
