"""Per patch: RGB rendering against spectral rendering (rung R3 against R4).

For a scene whose materials have spectral reflectances (a ColorChecker's
patches, each a shape), :func:`patch_table` averages R3 and R4 over each
such shape's pixels (the pixels whose centre ray hits it first,
:func:`compare.render.probe.shape_at_pixels`, shrunk by one pixel so that no
edge pixel mixes in the board) and gives per patch the two mean radiances
(linear Rec.709, W/(m^2 sr)), their CIEDE2000 difference as the project
measures every Delta E (display-referred at the scene's exposure,
:func:`compare.analysis.metrics.delta_e_map`), and the Delta E the spectra
predict before anything is rendered: the patch's reflectance times the
light's spectrum against the product of their RGB triples
(:func:`compare.scene.spectra.predicted_delta_e`, for a scene with one
spectral light).
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import binary_erosion

from compare.analysis.metrics import delta_e_map
from compare.scene.spectra import predicted_delta_e

__all__ = ["patch_table", "PATCH_FIELDS"]

#: The columns of a patch row.
PATCH_FIELDS = (
    "shape",
    "material",
    "patch",
    "pixels",
    "rgb_R3",
    "rgb_R4",
    "delta_e",
    "predicted_delta_e",
)


def patch_table(
    scene, shape_index: np.ndarray, r3: np.ndarray, r4: np.ndarray, *, exposure: float = 0.0
) -> list[dict]:
    """One row per shape whose material has a spectral kd (see the module
    docstring); ``shape_index`` (H, W) from :func:`shape_at_pixels`,
    ``r3`` / ``r4`` (H, W, 3) radiance. Rows in shape order."""
    lights = [l for l in scene.lights if getattr(l, "spectrum", None) is not None]
    light = lights[0].spectrum if len(lights) == 1 else None
    rows = []
    for i, shape in enumerate(scene.shapes):
        material = scene.materials[shape.material]
        spectrum = material.spectra.get("kd")
        if spectrum is None:
            continue
        mask = binary_erosion(shape_index == i)
        if not mask.any():
            continue
        a = np.asarray(r3, np.float64)[mask].mean(axis=0)
        b = np.asarray(r4, np.float64)[mask].mean(axis=0)
        de = float(delta_e_map(b[None, None], a[None, None], exposure=exposure)[0, 0])
        rows.append(
            {
                "shape": i,
                "material": material.name,
                "patch": spectrum.label,
                "pixels": int(mask.sum()),
                "rgb_R3": a.tolist(),
                "rgb_R4": b.tolist(),
                "delta_e": de,
                "predicted_delta_e": (
                    predicted_delta_e(spectrum, light) if light is not None else None
                ),
            }
        )
    return rows
