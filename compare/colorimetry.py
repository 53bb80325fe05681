"""The project's colour constants, each written once.

The bottom of the import graph: numpy only, no colour-science (importing it
takes seconds) and no Mitsuba, so that every stage may read these. Tests
check each against its source (``tests/test_colorimetry.py``).

Two RGB <-> XYZ conversions, for two different facts:

- :data:`BT709_RGB_TO_XYZ` / :data:`BT709_XYZ_TO_RGB`: colour-science's
  ITU-R BT.709 (``colour.RGB_COLOURSPACES["ITU-R BT.709"].matrix_RGB_to_XYZ``
  and ``.matrix_XYZ_to_RGB``: primaries and D65 white as xy, no chromatic
  adaptation), copied to float64 precision. The one RGB meaning of a spectrum
  (:mod:`compare.scene.spectra`) and of an MTL colour given as ``xyz``
  (:mod:`compare.scene.import_obj`).
- :data:`MITSUBA_RGB_TO_XYZ`: Mitsuba 3's ``srgb_to_xyz``, which ``moment``
  uses for the XYZ moments of every render. Its Y row is ``mi.luminance``,
  the project's one luminance (:data:`LUMINANCE_WEIGHTS`). It differs from
  :data:`BT709_RGB_TO_XYZ` by up to 3.1e-4 (Mitsuba writes the matrix rounded
  to six decimals), so an image's XYZ that is compared with a render's
  moments (:func:`compare.analysis.statistics.rgb_to_xyz`) uses this one.

The metrics' epsilons stay with the metrics
(:data:`compare.analysis.metrics.RELATIVE_MSE_EPS`, ``RELATIVE_ERROR_EPS``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["BT709_RGB_TO_XYZ", "BT709_XYZ_TO_RGB", "MITSUBA_RGB_TO_XYZ", "LUMINANCE_WEIGHTS"]


def _frozen(rows) -> np.ndarray:
    out = np.array(rows, dtype=np.float64)
    out.setflags(write=False)
    return out


#: Linear Rec.709 RGB -> CIE XYZ, rows X, Y, Z: colour-science's ITU-R BT.709
#: ``matrix_RGB_to_XYZ``.
BT709_RGB_TO_XYZ = _frozen(
    [
        [0.41239079926595934, 0.35758433938387796, 0.1804807884018343],
        [0.2126390058715103, 0.7151686787677559, 0.07219231536073371],
        [0.019330818715591825, 0.11919477979462595, 0.9505321522496606],
    ]
)

#: CIE XYZ -> linear Rec.709 RGB: colour-science's ITU-R BT.709 ``matrix_XYZ_to_RGB``.
BT709_XYZ_TO_RGB = _frozen(
    [
        [3.2409699419045226, -1.537383177570094, -0.49861076029300344],
        [-0.9692436362808798, 1.8759675015077206, 0.04155505740717563],
        [0.05563007969699364, -0.20397695888897655, 1.0569715142428786],
    ]
)

#: Linear Rec.709 RGB -> CIE XYZ as Mitsuba 3 computes it (``mi.srgb_to_xyz``),
#: rows X, Y, Z: the XYZ of every render's moments.
MITSUBA_RGB_TO_XYZ = _frozen(
    [[0.412453, 0.357580, 0.180423], [0.212671, 0.715160, 0.072169], [0.019334, 0.119193, 0.950227]]
)

#: Luminance Y of linear Rec.709 RGB, Mitsuba's ``mi.luminance``: the Y row of
#: :data:`MITSUBA_RGB_TO_XYZ`. The project's one luminance (energy ratio,
#: attribution energies, noise, histograms, ``Y =`` scaling of spectra).
LUMINANCE_WEIGHTS = tuple(float(w) for w in MITSUBA_RGB_TO_XYZ[1])
