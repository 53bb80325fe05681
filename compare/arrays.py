"""Names for the arrays that travel between the stages, with their shapes and units.

Every image the project passes around is a numpy array; these aliases say in
a signature which one it is. They are aliases, not new types: numpy cannot
check a shape, so each names it in words.
"""

from __future__ import annotations

from typing import TypeAlias

import numpy as np
from numpy.typing import NDArray

__all__ = ["Image", "ImageXYZ", "Mask", "Map", "NonFiniteImage"]

#: (H, W, 3) float32 linear radiance, W m^-2 sr^-1, Rec.709 primaries; never clipped.
Image: TypeAlias = NDArray[np.float32]

#: (H, W, 3) float32 CIE 1931 XYZ (the moment layers), same units as :data:`Image`.
ImageXYZ: TypeAlias = NDArray[np.float32]

#: (H, W) bool: True where a pixel is compared.
Mask: TypeAlias = NDArray[np.bool_]

#: (H, W) float64 per-pixel error map (absolute, relative, Delta E, FLIP).
Map: TypeAlias = NDArray[np.float64]


class NonFiniteImage(ValueError):
    """An image given to a computation holds NaN or inf: the checks of the
    metrics, the moments and the statistics raise it (a ``ValueError``, so a
    caller that only knows bad values still catches it). ``name``: the image's
    name in the signature (``"test"``, ``"m1"``); ``pixels``: how many hold a
    non-finite channel. The last guard of the pipeline
    (:mod:`compare.render.finite`) turns it into a result that names the
    render and the scene field, by these fields rather than by its text."""

    def __init__(self, name: str, pixels: int, detail: str = "") -> None:
        self.name = name
        self.pixels = int(pixels)
        self.detail = detail
        super().__init__(
            f"{name} has non-finite values in {self.pixels} pixel(s)"
            + (f" {detail}" if detail else "")
        )

    def __reduce__(self) -> tuple[object, tuple[str, int, str]]:  # rebuilt from its fields
        return NonFiniteImage, (self.name, self.pixels, self.detail)
