"""Names for the arrays that travel between the stages, with their shapes and units.

Every image the project passes around is a numpy array; these aliases say in
a signature which one it is. They are aliases, not new types: numpy cannot
check a shape, so each names it in words.
"""

from __future__ import annotations

from typing import TypeAlias

import numpy as np
from numpy.typing import NDArray

__all__ = ["Image", "ImageXYZ", "Mask", "Map"]

#: (H, W, 3) float32 linear radiance, W m^-2 sr^-1, Rec.709 primaries; never clipped.
Image: TypeAlias = NDArray[np.float32]

#: (H, W, 3) float32 CIE 1931 XYZ (the moment layers), same units as :data:`Image`.
ImageXYZ: TypeAlias = NDArray[np.float32]

#: (H, W) bool: True where a pixel is compared.
Mask: TypeAlias = NDArray[np.bool_]

#: (H, W) float64 per-pixel error map (absolute, relative, Delta E, FLIP).
Map: TypeAlias = NDArray[np.float64]
