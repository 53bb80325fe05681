"""Write scenes/envmaps/studio.exr: a photographer's studio as a lat-long environment map.

A dim grey room (radiance 0.12 above the horizon fading to 0.04 at the
floor) with two soft boxes: a warm key light (radiance 8, about 34 x 22
degrees, 40 degrees up, to the camera's front left) and a cool fill (radiance
2.5, about 22 x 22 degrees, 15 degrees up, front right). Their edges fall off
over about 3 degrees, so that the map is smooth enough for the Phong side's
prefiltering and for Mitsuba's bilinear lookups alike.

Mitsuba 3's ``envmap`` convention (compare.shading.environment): +y is up, a
direction d sees the texel at u = atan2(d.x, -d.z) / (2 pi), v = acos(d.y) /
pi, row j at v = j / (H - 1). The scene's camera looks along -z, so u = 0 is
straight ahead of it. Linear Rec.709 RGB radiance in W/(m^2 sr), float32.

Usage: python scripts/make_studio_envmap.py [WIDTH]   (default 256; height WIDTH / 2 + 1)
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from compare.io.exr import write_exr  # noqa: E402
from compare.shading.environment import environment_power, texel_directions  # noqa: E402

#: (centre azimuth from -z towards +x, elevation, half-width, half-height) in
#: degrees, and RGB radiance, of each soft box.
SOFT_BOXES = (
    ((-40.0, 40.0, 17.0, 11.0), (8.0, 7.4, 6.4)),  # key, warm
    ((55.0, 15.0, 11.0, 11.0), (2.1, 2.4, 2.8)),  # fill, cool
)
#: Width of the soft boxes' edges (degrees): a smoothstep over it.
EDGE = 3.0


def _smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def studio_map(width: int = 256) -> np.ndarray:
    """The studio map as an (width / 2 + 1, width, 3) float32 array (module docstring)."""
    height = width // 2 + 1
    d = texel_directions(height, width)
    azimuth = np.degrees(np.arctan2(d[..., 0], -d[..., 2]))
    elevation = np.degrees(np.arcsin(np.clip(d[..., 1], -1.0, 1.0)))
    # the room: brighter above the horizon, a dark floor below
    room = 0.04 + 0.08 * _smoothstep((elevation + 10.0) / 40.0)
    out = np.repeat(room[..., None], 3, axis=-1) * np.array([1.0, 0.98, 0.95])
    for (az, el, half_w, half_h), radiance in SOFT_BOXES:
        # angular distance from the box's centre, the azimuth wrapped to [-180, 180)
        da = (azimuth - az + 180.0) % 360.0 - 180.0
        da = da * np.cos(np.radians(elevation))  # arc length along the parallel
        de = elevation - el
        inside = _smoothstep((half_w - np.abs(da)) / EDGE + 0.5) * _smoothstep(
            (half_h - np.abs(de)) / EDGE + 0.5
        )
        out = out + inside[..., None] * np.asarray(radiance)
    return out.astype(np.float32)


if __name__ == "__main__":
    width = int(sys.argv[1]) if len(sys.argv) > 1 else 256
    if width < 8 or width % 2:
        raise SystemExit(f"WIDTH must be an even number >= 8, got {width}")
    target = ROOT / "scenes" / "envmaps" / "studio.exr"
    target.parent.mkdir(parents=True, exist_ok=True)
    image = studio_map(width)
    write_exr(target, image, metadata={"source": "scripts/make_studio_envmap.py"})
    print(f"{target}: {image.shape[1]} x {image.shape[0]}, peak {image.max():.2f}")
    power = environment_power(image)
    print(f"integral of the radiance over the sphere: {np.round(power, 3)} W/m^2")
