"""Spectra in scene files: the forms they take and the one RGB meaning of each.

Wherever a colour goes in a scene file (a material's ``kd``, ``ks``, ``ka``; a
light's ``intensity``, ``radiance``, ``irradiance``; an ambient ``Ia``), a
spectrum may go instead, as a TOML table of one of three forms:

sampled
    ``{ wavelengths = [400, 410, ...], values = [...] }``, optionally with
    ``scale = s`` (the values times s). Wavelengths in nm, strictly
    increasing, at least 2, within 300-900 nm; values finite and >= 0; a
    reflectance's values (after the scale) at most 1. An optional
    ``rgb = [r, g, b]`` (or one number for a grey) is the triple the RGB
    renders use in its place instead of its RGB meaning (below; the scale
    does not apply to it): the XML importer writes Mitsuba's own RGB of a
    file's spectrum there, so that the RGB rungs of an imported scene render
    what Mitsuba's RGB variant renders from the file (``Spectrum.rgb``).
a measured reflectance
    ``{ colorchecker = "dark skin" }``: a patch of colour-science's
    ``SDS_COLOURCHECKERS["BabelColor Average"]`` (380-730 nm, 10 nm), named
    as colour-science spells it (:data:`COLORCHECKER_NAMES`), case-insensitive.
    Reflectance only.
a named illuminant
    ``{ illuminant = "FL2", Y = 5 }`` or ``{ illuminant = "FL2", scale = 0.01 }``:
    any spectral distribution of ``colour.SDS_ILLUMINANTS`` (A, D65, E,
    FL1-FL12, LED-B1, ...; :func:`illuminant_names`), case-insensitive, with
    exactly one of ``Y`` (scaled so that the luminance of its RGB meaning, the
    project's luminance, equals Y) or ``scale`` (the tabulated values times
    scale; colour-science tabulates most illuminants relative to 100 at
    560 nm). Emission only.

A spectrum is a reflectance (dimensionless, in [0, 1]) or an emission, per nm:
W/(m^2 sr nm) for a radiance, W/(sr nm) for an intensity, W/(m^2 nm) for an
irradiance (:class:`Spectrum`, :data:`ROLES`). Between its samples it is
linear, outside its range it is zero: exactly what Mitsuba 3's ``regular`` /
``irregular`` spectra evaluate in its spectral variants (Mitsuba's scene
format: "linearly interpolated ... equals zero outside of the specified
wavelength range"), so the RGB meaning below and a spectral render see the
same function. A reflectance tabulated on 380-730 nm is therefore zero on
360-380 and 730-830 nm, in both.

The one RGB meaning
-------------------
Every spectrum has one linear Rec.709 RGB (:func:`spectrum_rgb`), which is
what the RGB renderers (the Phong renderer, Mitsuba's ``*_rgb`` variants) use
in its place (unless the table gives its own ``rgb``, which then stands for
it; :func:`rgb_meaning` is always the rule below):

- Observer: CIE 1931 2 degree (``colour.MSDS_CMFS["CIE 1931 2 Degree Standard
  Observer"]``, x̄ ȳ z̄ tabulated at 1 nm on 360-830 nm).
- Integration: a sum on the 1 nm grid 360, 361, ..., 830 nm (Mitsuba's
  wavelength range ``MI_CIE_MIN`` - ``MI_CIE_MAX``), the spectrum linearly
  interpolated onto it and zero outside its own range.
- RGB: ``M_709 XYZ`` with ``M_709`` the XYZ -> RGB matrix of
  ``colour.RGB_COLOURSPACES["ITU-R BT.709"]``
  (:data:`compare.colorimetry.BT709_XYZ_TO_RGB`); no chromatic adaptation.
- Emission: ``XYZ = sum S(λ) cmf(λ) / sum ȳ(λ)``, ``rgb = M_709 XYZ``. An
  equal-energy spectrum S = 1 has Y = 1. This is the normalisation Mitsuba 3's
  spectral film intends: its ``spectrum_to_xyz`` multiplies the CIE curves by
  ``MI_CIE_Y_NORMALIZATION = 1 / 106.7502593994140625`` "to ensure that a
  unit-valued spectrum integrates to a luminance of 1.0" (Mitsuba's
  ``include/mitsuba/core/spectrum.h``). Measured on Mitsuba 3.9.1, its own
  ȳ (``mi.cie1931_y``) integrates to 106.857 over 360-830 nm, as
  colour-science's does, so a spectral render of S converges to
  :func:`mitsuba_spectral_gain` = 106.857 / 106.750 = 1.0010 times this RGB
  (a unit emitter renders at Y = 1.0010; a test measures it).
- Reflectance: against the equal-energy white E, per channel,
  ``rgb = (M_709 XYZ_E(R)) / (M_709 XYZ_E(1))`` with
  ``XYZ_E(R) = sum R(λ) cmf(λ) / sum ȳ(λ)``, so a flat reflectance ρ over
  360-830 nm is the grey (ρ, ρ, ρ) (to float64 rounding).

Luminance is the project's one luminance, Mitsuba's ``mi.luminance`` weights
(0.212671, 0.715160, 0.072169) on linear Rec.709 (:data:`LUMINANCE_WEIGHTS`,
:data:`compare.colorimetry.LUMINANCE_WEIGHTS`, as the metrics'). Because those weights
are not exactly the Y row of colour-science's BT.709 matrix, the luminance of
E = 1's RGB is 1.0000091, not 1: ``Y =`` scaling uses the project luminance,
so it is exact in the project's terms.

What an RGB renderer gets wrong
-------------------------------
A diffuse patch of reflectance R under a light of spectrum S reflects R(λ)
S(λ); its true colour is the RGB meaning of that product
(:func:`product_spectrum`, emission rule), while an RGB renderer multiplies
the two RGB triples. :func:`rgb_error_prediction` returns both and
:func:`predicted_delta_e` their CIEDE2000 difference (in CIELAB with the
light's own white), before anything is rendered.

Mitsuba
-------
:func:`mitsuba_spectrum` gives the ``mi.load_dict`` form
``{"type": "spectrum", "value": [(wavelength, value), ...]}`` (Mitsuba 3's
documented dictionary form for wavelength-value pairs), restricted to
360-830 nm: for the spectral variants only. There Mitsuba makes a ``regular``
or ``irregular`` spectrum of it that evaluates to exactly :meth:`Spectrum.at`.
Mitsuba's RGB variants pre-integrate such a dictionary themselves: an
emission as :func:`spectrum_rgb` does (to 0.2 %), but a reflectance under
D65 rather than E (up to 0.04 apart on the ColorChecker; measured on 3.9.1).
RGB scenes therefore get ``{"type": "rgb", "value": spectrum_rgb(s)}``, never
this dictionary.

Mitsuba's XML spectra
---------------------
:func:`mitsuba_xml_spectrum` is the scene-file table of a ``<spectrum>``
property of a Mitsuba 3 XML file (``wavelength:value`` pairs, one value, or
a ``filename`` of an ``.spd`` file read by :func:`read_spd` as Mitsuba
reads it), as the function Mitsuba's spectral variants evaluate: pairs and
files are linear between their samples and zero outside (Mitsuba's
``irregular`` / ``regular``), one value is Mitsuba's ``uniform`` spectrum,
which on Mitsuba's sampled range 360-830 nm is ``{ wavelengths = [360,
830], values = [v, v] }``. Its ``rgb`` is Mitsuba's RGB of the property
(what ``llvm_ad_rgb`` renders), which the importer reads from the loaded
plugin. How far that is from the RGB meaning (measured on Mitsuba 3.9.1):
an emission within 0.2 % (Mitsuba's ``spectrum_list_to_srgb`` integrates on
its own grid; one value is the equal-energy spectrum in both), a
reflectance under D65 instead of E: the measured Cornell box's red wall
(``examples/foreign/mitsuba_data_cbox``) 4-8 % per channel, its green
wall's red channel 0.068 against 0.087.

Errors are :class:`SpectrumError` (a ``ValueError``), one line without the
field path, which the caller prefixes (:meth:`SpectrumError.at`).
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from compare.colorimetry import BT709_XYZ_TO_RGB, LUMINANCE_WEIGHTS

__all__ = [
    "Spectrum",
    "SpectrumError",
    "ROLES",
    "FORM_KEYS",
    "WAVELENGTH_RANGE",
    "CIE_RANGE",
    "MITSUBA_CIE_Y_NORMALIZATION",
    "LUMINANCE_WEIGHTS",
    "COLORCHECKER_DATASET",
    "COLORCHECKER_NAMES",
    "parse_spectrum",
    "is_spectrum",
    "only_rgb_message",
    "illuminant_names",
    "spectrum_xyz",
    "spectrum_rgb",
    "luminance",
    "mitsuba_spectral_gain",
    "product_spectrum",
    "rgb_error_prediction",
    "predicted_delta_e",
    "mitsuba_spectrum",
    "rgb_meaning",
    "read_spd",
    "mitsuba_xml_spectrum",
]

#: What a spectrum stands for: a reflectance (dimensionless, [0, 1]) or an
#: emission (per nm: radiance, intensity or irradiance).
ROLES = ("reflectance", "emission")

#: The keys that make a table a spectrum, one set per form.
FORM_KEYS = {
    "sampled": ("wavelengths", "values"),
    "colorchecker": ("colorchecker",),
    "illuminant": ("illuminant",),
}
_ALLOWED = {
    "sampled": ("wavelengths", "values", "scale", "rgb"),
    "colorchecker": ("colorchecker",),
    "illuminant": ("illuminant", "Y", "scale"),
}
_ALL_FORM_KEYS = frozenset(k for keys in FORM_KEYS.values() for k in keys)
_FORMS_HINT = (
    "{ wavelengths = [...], values = [...] } (optional scale, rgb), "
    '{ colorchecker = "dark skin" } or { illuminant = "D65", Y = 1 } (or scale = ...)'
)

#: Wavelengths a sampled spectrum in a scene file may have (nm, inclusive).
WAVELENGTH_RANGE = (300.0, 900.0)
#: The range integrated and the range Mitsuba samples (MI_CIE_MIN, MI_CIE_MAX), nm.
CIE_RANGE = (360.0, 830.0)
#: Mitsuba 3's ``MI_CIE_Y_NORMALIZATION`` (include/mitsuba/core/spectrum.h): its
#: spectral film's XYZ = MI_CIE_Y_NORMALIZATION x the integral of S against its CIE curves.
MITSUBA_CIE_Y_NORMALIZATION = 1.0 / 106.7502593994140625
#: The colour-science dataset behind ``{ colorchecker = ... }``.
COLORCHECKER_DATASET = "BabelColor Average"
#: The 24 patch names in chart order (row by row from dark skin to black), as
#: colour-science spells them.
COLORCHECKER_NAMES = (
    "dark skin",
    "light skin",
    "blue sky",
    "foliage",
    "blue flower",
    "bluish green",
    "orange",
    "purplish blue",
    "moderate red",
    "purple",
    "yellow green",
    "orange yellow",
    "blue",
    "green",
    "red",
    "yellow",
    "magenta",
    "cyan",
    "white 9.5 (.05 D)",
    "neutral 8 (.23 D)",
    "neutral 6.5 (.44 D)",
    "neutral 5 (.70 D)",
    "neutral 3.5 (1.05 D)",
    "black 2 (1.5 D)",
)

_FLOAT32_MAX = 3.4028234663852886e38
_OBSERVER = "CIE 1931 2 Degree Standard Observer"


class SpectrumError(ValueError):
    """A spectrum table is invalid. ``str(e)`` is one line without the field path;
    ``key`` is the sub-field it is about (``"wavelengths[3]"``, ``"Y"``) or None,
    ``reason`` the message without it."""

    def __init__(self, reason: str, key: str | None = None):
        self.reason = reason
        self.key = key
        super().__init__(f"{key}: {reason}" if key else reason)

    def at(self, path: str) -> str:
        """The message under the field path ``path`` (``materials.ball.kd``):
        ``materials.ball.kd.wavelengths[3]: found ...``."""
        return f"{path}.{self.key}: {self.reason}" if self.key else f"{path}: {self.reason}"


@dataclass(frozen=True, eq=False)
class Spectrum:
    """A spectrum: linear between its samples, zero outside their range.

    ``wavelengths`` in nm (float64, strictly increasing, at least 2);
    ``values`` the same length, >= 0, a reflectance's in [0, 1]; ``role`` one
    of :data:`ROLES`; ``label`` says where it came from (``"colorchecker 'dark
    skin'"``, ``"illuminant FL2 scaled to Y = 5"``, ``"sampled (31 values)"``).
    ``rgb``: None, or the (r, g, b) the RGB renders use in its place instead of
    its RGB meaning (finite, >= 0, a reflectance's at most 1; the scene file's
    ``rgb``, an imported file's Mitsuba RGB). Both arrays are read-only
    copies. Constructing one checks these rules (:class:`SpectrumError`) but
    not the scene file's 300-900 nm range.
    """

    wavelengths: np.ndarray
    values: np.ndarray
    role: str
    label: str
    rgb: tuple | None = None

    def __post_init__(self):
        if self.role not in ROLES:
            raise ValueError(f"role: found {self.role!r}, expected one of {', '.join(ROLES)}")
        wl = np.array(self.wavelengths, dtype=np.float64).reshape(-1)
        v = np.array(self.values, dtype=np.float64).reshape(-1)
        if wl.size < 2:
            raise SpectrumError(
                f"found {wl.size} wavelength(s), expected at least 2", "wavelengths"
            )
        if v.size != wl.size:
            raise SpectrumError(
                f"found {v.size} values for {wl.size} wavelengths, "
                "expected one value per wavelength",
                "values",
            )
        if not (np.all(np.isfinite(wl)) and np.all(np.isfinite(v))):
            raise SpectrumError("found a non-finite number, expected finite wavelengths and values")
        bad = np.flatnonzero(np.diff(wl) <= 0)
        if bad.size:
            i = int(bad[0]) + 1
            raise SpectrumError(
                f"found {wl[i]:g} after {wl[i - 1]:g}, expected strictly increasing "
                "wavelengths (nm)",
                f"wavelengths[{i}]",
            )
        bad = np.flatnonzero(v < 0)
        if bad.size:
            i = int(bad[0])
            raise SpectrumError(
                f"found {v[i]:g} (at {wl[i]:g} nm), expected values >= 0", f"values[{i}]"
            )
        if self.role == "reflectance":
            bad = np.flatnonzero(v > 1)
            if bad.size:
                i = int(bad[0])
                raise SpectrumError(
                    f"found {v[i]:g} (at {wl[i]:g} nm), expected a reflectance in [0, 1]",
                    f"values[{i}]",
                )
        wl.setflags(write=False)
        v.setflags(write=False)
        object.__setattr__(self, "wavelengths", wl)
        object.__setattr__(self, "values", v)
        object.__setattr__(self, "label", str(self.label))
        if self.rgb is not None:
            object.__setattr__(self, "rgb", _given_rgb(self.rgb, self.role))

    def __repr__(self):
        return (
            f"Spectrum({self.label!r}, {self.role}, {self.wavelengths.size} samples, "
            f"{self.wavelengths[0]:g}-{self.wavelengths[-1]:g} nm)"
        )

    def at(self, wavelengths) -> np.ndarray:
        """The spectrum at ``wavelengths`` (nm): linear between samples, 0 outside."""
        return np.interp(
            np.asarray(wavelengths, dtype=np.float64),
            self.wavelengths,
            self.values,
            left=0.0,
            right=0.0,
        )


# ----------------------------------------------------------------------------
# Data (colour-science, loaded on first use)
# ----------------------------------------------------------------------------


@lru_cache(maxsize=None)
def _observer():
    """(grid, cmf (N, 3), sum ȳ, M_709, M_709 XYZ_E(1)) on the 1 nm grid of CIE_RANGE."""
    import colour  # noqa: PLC0415 - colour-science takes ~1.4 s to import; only spectral scenes need it

    cmfs = colour.MSDS_CMFS[_OBSERVER]
    grid = np.arange(CIE_RANGE[0], CIE_RANGE[1] + 0.5, 1.0)
    wl = np.asarray(cmfs.wavelengths, dtype=np.float64)
    if not np.array_equal(wl, grid):  # colour-science tabulates exactly this grid; be safe anyway
        cmf = np.stack(
            [np.interp(grid, wl, cmfs.values[:, c], left=0.0, right=0.0) for c in range(3)], 1
        )
    else:
        cmf = np.asarray(cmfs.values, dtype=np.float64)
    y_sum = float(cmf[:, 1].sum())
    m709 = BT709_XYZ_TO_RGB
    rgb_white_e = m709 @ (cmf.sum(axis=0) / y_sum)
    for a in (grid, cmf, m709, rgb_white_e):
        a.setflags(write=False)
    return grid, cmf, y_sum, m709, rgb_white_e


@lru_cache(maxsize=None)
def _colorchecker(name: str) -> Spectrum:
    import colour  # noqa: PLC0415 - colour-science takes ~1.4 s to import; only spectral scenes need it

    sd = colour.SDS_COLOURCHECKERS[COLORCHECKER_DATASET][name]
    return Spectrum(sd.wavelengths, sd.values, "reflectance", f"colorchecker {name!r}")


@lru_cache(maxsize=None)
def illuminant_names() -> tuple:
    """The names ``{ illuminant = ... }`` accepts: colour-science's ``SDS_ILLUMINANTS``."""
    import colour  # noqa: PLC0415 - colour-science takes ~1.4 s to import; only spectral scenes need it

    return tuple(colour.SDS_ILLUMINANTS.keys())


@lru_cache(maxsize=None)
def _illuminant(name: str):
    import colour  # noqa: PLC0415 - colour-science takes ~1.4 s to import; only spectral scenes need it

    sd = colour.SDS_ILLUMINANTS[name]
    return np.asarray(sd.wavelengths, dtype=np.float64), np.asarray(sd.values, dtype=np.float64)


# ----------------------------------------------------------------------------
# Parsing
# ----------------------------------------------------------------------------


def _describe(value) -> str:
    if isinstance(value, bool):
        return f"{value!r} (a boolean)"
    if isinstance(value, str):
        return f"{value!r} (a string)"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, (list, tuple)):
        return "a list"
    if value is None:
        return "nothing"
    if isinstance(value, (int, np.integer)):
        return f"{value!r} (an integer)"
    return f"{value!r} (a {type(value).__name__})"


def _number(value, key: str) -> float:
    """A finite number (int or float, not bool, finite in float32) as float."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise SpectrumError(f"found {_describe(value)}, expected a number", key)
    try:
        x = float(value)
    except OverflowError:
        raise SpectrumError(
            "found an integer too large for a float, expected a finite number", key
        ) from None
    if not math.isfinite(x):
        raise SpectrumError(f"found {value!r}, expected a finite number", key)
    if abs(x) > _FLOAT32_MAX:
        raise SpectrumError(
            f"found {x:.4g}, expected a finite number "
            f"(|x| <= {_FLOAT32_MAX:.4g}: Mitsuba computes in float32)",
            key,
        )
    return x


def _numbers(value, key: str) -> np.ndarray:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, (list, tuple)):
        raise SpectrumError(f"found {_describe(value)}, expected a list of numbers", key)
    return np.array([_number(x, f"{key}[{i}]") for i, x in enumerate(value)], dtype=np.float64)


def _scale(raw: dict, key: str) -> float:
    x = _number(raw[key], key)
    if x < 0:
        raise SpectrumError(f"found {x:g}, expected a number >= 0", key)
    return x


def _suggest(name: str, names, n: int = 5) -> list:
    """Close names for ``name`` (case-insensitive): prefix matches, then difflib's."""
    lower = {nm.lower(): nm for nm in names}
    q = name.strip().lower()
    out = [nm for lo, nm in lower.items() if len(q) >= 2 and lo.startswith(q)]
    out += [lower[lo] for lo in difflib.get_close_matches(q, list(lower), n=n, cutoff=0.5)]
    seen = []
    for nm in out:
        if nm not in seen:
            seen.append(nm)
    return seen[:n]


def _lookup(name, names, key: str, what: str):
    """``(the name as spelt in names, [])`` for a case-insensitive hit, else
    ``(None, close names)``."""
    if not isinstance(name, str):
        raise SpectrumError(f"found {_describe(name)}, expected the name of {what}", key)
    hit = {nm.lower(): nm for nm in names}.get(name.strip().lower())
    return (hit, []) if hit is not None else (None, _suggest(name, names))


def _form(raw: dict) -> str:
    forms = [f for f, keys in FORM_KEYS.items() if any(k in raw for k in keys)]
    if not forms:
        keys = ", ".join(repr(k) for k in raw) or "none"
        raise SpectrumError(f"found a table with keys {keys}, expected a spectrum: {_FORMS_HINT}")
    if len(forms) > 1:
        keys = ", ".join(repr(k) for k in raw if k in _ALL_FORM_KEYS)
        raise SpectrumError(
            f"found keys of {len(forms)} spectrum forms ({keys}), expected exactly one "
            f"form: {_FORMS_HINT}"
        )
    form = forms[0]
    unknown = [k for k in raw if k not in _ALLOWED[form]]
    if unknown:
        allowed = ", ".join(_ALLOWED[form])
        words = ", ".join(repr(str(k)) for k in unknown)
        raise SpectrumError(
            f"unknown key{'s' if len(unknown) > 1 else ''} {words} in a {form} spectrum, "
            f"expected only {allowed}"
        )
    return form


def parse_spectrum(raw: dict, role: str) -> Spectrum:
    """The :class:`Spectrum` a scene file's spectrum table describes.

    ``role``: ``"reflectance"`` (kd, ks, ka) or ``"emission"`` (a light's
    intensity, radiance, irradiance; an ambient Ia). Raises
    :class:`SpectrumError` (one line, no field path) for a table that is not
    a valid spectrum of that role; a ``ValueError`` for a ``role`` not in
    :data:`ROLES` (the caller's mistake).
    """
    if role not in ROLES:
        raise ValueError(f"role: found {role!r}, expected one of {', '.join(ROLES)}")
    if not isinstance(raw, dict):
        raise SpectrumError(f"found {_describe(raw)}, expected a spectrum table: {_FORMS_HINT}")
    form = _form(raw)
    if form == "sampled":
        return _parse_sampled(raw, role)
    if form == "colorchecker":
        return _parse_colorchecker(raw, role)
    return _parse_illuminant(raw, role)


def _parse_sampled(raw: dict, role: str) -> Spectrum:
    for key in ("wavelengths", "values"):
        if key not in raw:
            raise SpectrumError(
                f"missing required field {key!r}: a sampled spectrum needs both "
                "wavelengths (nm) and values"
            )
    wl = _numbers(raw["wavelengths"], "wavelengths")
    v = _numbers(raw["values"], "values")
    if wl.size < 2:
        raise SpectrumError(
            f"found {wl.size} wavelength{'' if wl.size == 1 else 's'}, expected at least 2",
            "wavelengths",
        )
    if v.size != wl.size:
        raise SpectrumError(
            f"found {v.size} values for {wl.size} wavelengths, expected one value per wavelength",
            "values",
        )
    lo, hi = WAVELENGTH_RANGE
    for i, w in enumerate(wl):
        if not lo <= w <= hi:
            raise SpectrumError(
                f"found {w:g} nm, expected wavelengths within {lo:g}-{hi:g} nm", f"wavelengths[{i}]"
            )
        if i and w <= wl[i - 1]:
            raise SpectrumError(
                f"found {w:g} after {wl[i - 1]:g}, expected strictly increasing wavelengths (nm)",
                f"wavelengths[{i}]",
            )
    for i, x in enumerate(v):
        if x < 0:
            raise SpectrumError(
                f"found {x:g} (at {wl[i]:g} nm), expected values >= 0", f"values[{i}]"
            )
    label = f"sampled ({v.size} values)"
    if "scale" in raw:
        s = _scale(raw, "scale")
        scaled = v * s
        if not np.all(np.isfinite(scaled)) or np.any(scaled > _FLOAT32_MAX):
            raise SpectrumError(
                f"found {s:g}, which makes values beyond float32 (|x| <= {_FLOAT32_MAX:.4g})",
                "scale",
            )
        label += f" scaled by {s:g}"
    else:
        s, scaled = None, v
    if role == "reflectance":
        bad = np.flatnonzero(scaled > 1)
        if bad.size:
            i = int(bad[0])
            how = f"{scaled[i]:g} = {v[i]:g} x scale {s:g}" if s is not None else f"{v[i]:g}"
            raise SpectrumError(
                f"found {how} (at {wl[i]:g} nm), expected a reflectance in [0, 1]", f"values[{i}]"
            )
    rgb = None
    if "rgb" in raw:
        value = raw["rgb"]
        if isinstance(value, (list, tuple, np.ndarray)):
            rgb = tuple(_numbers(value, "rgb"))
        else:
            rgb = (_number(value, "rgb"),) * 3
        rgb = _given_rgb(rgb, role)
        label += " with its RGB given"
    return Spectrum(wl, scaled, role, label, rgb)


def _given_rgb(rgb, role: str) -> tuple:
    """A spectrum's given RGB checked: 3 finite numbers >= 0, a reflectance's <= 1."""
    if isinstance(rgb, np.ndarray):
        rgb = rgb.tolist()
    if not isinstance(rgb, (list, tuple)) or len(rgb) != 3:
        raise SpectrumError(
            f"found {_describe(rgb)} of {len(rgb) if isinstance(rgb, (list, tuple)) else 0} "
            "numbers, expected [r, g, b] (3 numbers) or one number",
            "rgb",
        )
    out = tuple(_number(x, f"rgb[{i}]") for i, x in enumerate(rgb))
    for i, x in enumerate(out):
        if x < 0 or (role == "reflectance" and x > 1):
            expected = "in [0, 1] (a reflectance)" if role == "reflectance" else ">= 0"
            raise SpectrumError(f"found {x:g}, expected a channel {expected}", f"rgb[{i}]")
    return out


def _parse_colorchecker(raw: dict, role: str) -> Spectrum:
    name = raw["colorchecker"]
    if role != "reflectance":
        raise SpectrumError(
            f"found {{ colorchecker = {name!r} }} where an emission spectrum goes; "
            "a ColorChecker patch is a reflectance: use { illuminant = ..., Y = ... } "
            "or a sampled spectrum here"
        )
    hit, close = _lookup(name, COLORCHECKER_NAMES, "colorchecker", "a ColorChecker patch")
    if hit is None:
        what = f"one of the 24 patches of colour-science's {COLORCHECKER_DATASET!r} ColorChecker"
        if close:
            raise SpectrumError(
                f"found {name!r} (did you mean {', '.join(repr(n) for n in close)}?), "
                f"expected {what}",
                "colorchecker",
            )
        raise SpectrumError(
            f"found {name!r}, expected {what}: {', '.join(COLORCHECKER_NAMES)}", "colorchecker"
        )
    return _colorchecker(hit)


def _parse_illuminant(raw: dict, role: str) -> Spectrum:
    name = raw["illuminant"]
    if role != "emission":
        raise SpectrumError(
            f"found {{ illuminant = {name!r} }} where a reflectance goes; an illuminant "
            "is an emission spectrum: use { colorchecker = ... } or a sampled spectrum "
            "with values in [0, 1] here"
        )
    names = illuminant_names()
    hit, close = _lookup(name, names, "illuminant", "an illuminant")
    if hit is None:
        hint = f" (close names: {', '.join(close)})" if close else ""
        raise SpectrumError(
            f"found {name!r}{hint}, expected one of colour-science's {len(names)} "
            "illuminants (colour.SDS_ILLUMINANTS), e.g. A, D65, E, FL1-FL12, LED-B1",
            "illuminant",
        )
    has_y, has_scale = "Y" in raw, "scale" in raw
    if has_y == has_scale:
        found = "both" if has_y else "neither"
        raise SpectrumError(
            f"found {found} of Y and scale, expected exactly one: Y = the luminance of "
            "its RGB, or scale = a factor on colour-science's tabulated values"
        )
    wl, v = _illuminant(hit)
    if has_scale:
        s = _scale(raw, "scale")
        return Spectrum(wl, v * s, "emission", f"illuminant {hit} scaled by {s:g}")
    y = _scale(raw, "Y")
    base = luminance(spectrum_rgb(Spectrum(wl, v, "emission", hit)))
    if not base > 0:  # pragma: no cover - every tabulated illuminant is visible
        raise SpectrumError(
            f"illuminant {hit} has no luminance between {CIE_RANGE[0]:g} and "
            f"{CIE_RANGE[1]:g} nm and cannot be scaled to Y = {y:g}",
            "Y",
        )
    return Spectrum(wl, v * (y / base), "emission", f"illuminant {hit} scaled to Y = {y:g}")


def is_spectrum(raw) -> bool:
    """Whether ``raw`` is meant as a spectrum: a table with a key of one of the
    forms (``wavelengths``, ``values``, ``colorchecker``, ``illuminant``) and no
    ``texture`` or ``type`` key (the project's textures, Mitsuba's plugin tables).
    It says nothing about validity: :func:`parse_spectrum` does."""
    return (
        isinstance(raw, dict)
        and any(k in raw for k in _ALL_FORM_KEYS)
        and "texture" not in raw
        and "type" not in raw
    )


def only_rgb_message(field: str) -> str:
    """The message for a spectrum table where only an RGB colour may go."""
    return (
        f"{field}: found a spectrum table, expected an RGB colour (a number or [r, g, b]); "
        "a spectrum may stand only for a material's kd, ks, ka or a light's intensity, "
        "radiance, irradiance or Ia"
    )


# ----------------------------------------------------------------------------
# The one RGB meaning
# ----------------------------------------------------------------------------


def _on_grid(s: Spectrum) -> np.ndarray:
    grid = _observer()[0]
    return s.at(grid)


def spectrum_xyz(s: Spectrum) -> tuple:
    """CIE 1931 XYZ: ``sum S cmf / sum ȳ`` on the 1 nm grid of 360-830 nm.
    For an emission that is its absolute XYZ (E = 1 has Y = 1), for a
    reflectance R it is ``XYZ_E(R)``, its colour under E = 1."""
    _, cmf, y_sum, _, _ = _observer()
    xyz = (_on_grid(s) @ cmf) / y_sum
    return tuple(float(c) for c in xyz)


def spectrum_rgb(s: Spectrum) -> tuple:
    """The linear Rec.709 RGB the RGB renders use for ``s``: its given
    ``rgb`` where it has one (an imported file's Mitsuba RGB), else its one RGB
    meaning (:func:`rgb_meaning`)."""
    if s.rgb is not None:
        return tuple(float(c) for c in s.rgb)
    return rgb_meaning(s)


def rgb_meaning(s: Spectrum) -> tuple:
    """The one linear Rec.709 RGB of ``s`` (module docstring): emission
    ``M_709 XYZ``; reflectance ``(M_709 XYZ_E(R)) / (M_709 XYZ_E(1))`` per channel,
    whatever RGB the spectrum is given."""
    _, _, _, m709, rgb_white_e = _observer()
    rgb = m709 @ np.asarray(spectrum_xyz(s))
    if s.role == "reflectance":
        rgb = rgb / rgb_white_e
    return tuple(float(c) for c in rgb)


def luminance(rgb) -> float:
    """The project's luminance of a linear Rec.709 triple (Mitsuba's weights)."""
    return float(np.dot(LUMINANCE_WEIGHTS, np.asarray(rgb, dtype=np.float64)))


def mitsuba_spectral_gain() -> float:
    """What Mitsuba's spectral film makes of this module's emission RGB:
    ``sum ȳ x MITSUBA_CIE_Y_NORMALIZATION`` = 1.0010 (its ȳ integrates to
    106.857, as colour-science's 1 nm table does, but it divides by 106.750).
    A spectral render of S converges to this times :func:`spectrum_rgb` (S),
    up to Mitsuba's XYZ -> sRGB matrix, which differs from colour-science's
    BT.709 matrix in the fourth decimal."""
    return _observer()[2] * MITSUBA_CIE_Y_NORMALIZATION


def product_spectrum(r: Spectrum, e: Spectrum) -> Spectrum:
    """R(λ) S(λ) of a reflectance and an emission, as an emission.

    Sampled on the union of both spectra's wavelengths and the 1 nm
    integration grid, within the range both cover (zero outside it, where one
    of them is zero), so that :func:`spectrum_rgb` of it is exactly the sum of
    R S cmf on the 1 nm grid. No overlap: the zero spectrum on 360-830 nm.
    """
    if r.role != "reflectance" or e.role != "emission":
        raise ValueError(f"product_spectrum(reflectance, emission): found ({r.role}, {e.role})")
    lo = max(r.wavelengths[0], e.wavelengths[0])
    hi = min(r.wavelengths[-1], e.wavelengths[-1])
    label = f"{r.label} x {e.label}"
    if not hi > lo:
        return Spectrum(np.array(CIE_RANGE), np.zeros(2), "emission", label)
    grid = _observer()[0]
    wl = np.union1d(np.union1d(r.wavelengths, e.wavelengths), grid)
    wl = wl[(wl >= lo) & (wl <= hi)]
    return Spectrum(wl, r.at(wl) * e.at(wl), "emission", label)


def rgb_error_prediction(r: Spectrum, e: Spectrum) -> tuple:
    """``(true, rgb_renderer)``: the RGB meaning of the product spectrum R S
    (what a spectral renderer converges to, up to the BRDF's constant) and the
    product of the two RGB triples (what an RGB renderer computes); each an
    (r, g, b) tuple of floats."""
    true = spectrum_rgb(product_spectrum(r, e))
    rr, re = spectrum_rgb(r), spectrum_rgb(e)
    return true, tuple(a * b for a, b in zip(rr, re))


def predicted_delta_e(r: Spectrum, e: Spectrum) -> float:
    """CIEDE2000 between the two triples of :func:`rgb_error_prediction`, in
    CIELAB with the light's own white (its XYZ, scaled to Y = 1): the colour
    error an RGB renderer makes on a diffuse patch R under the light e."""
    import colour  # noqa: PLC0415 - colour-science takes ~1.4 s to import; only spectral scenes need it

    m_inv = np.linalg.inv(_observer()[3])
    white = np.asarray(spectrum_xyz(e))
    if not white[1] > 0:
        raise ValueError(f"predicted_delta_e: {e.label} has no luminance, so no white for CIELAB")
    xy_white = white[:2] / white.sum()
    true, rgb = rgb_error_prediction(r, e)
    lab = [
        colour.XYZ_to_Lab(m_inv @ np.asarray(c) / white[1], illuminant=xy_white)
        for c in (true, rgb)
    ]
    return float(colour.delta_E(lab[0], lab[1], method="CIE 2000"))


# ----------------------------------------------------------------------------
# Mitsuba
# ----------------------------------------------------------------------------


def mitsuba_spectrum(s: Spectrum) -> dict:
    """``{"type": "spectrum", "value": [(wavelength, value), ...]}`` for
    ``mi.load_dict`` in Mitsuba's spectral variants, restricted to 360-830 nm
    (the range Mitsuba samples; values at 360 and 830 interpolated where the
    spectrum extends past them) so that Mitsuba's emitters never sample a
    wavelength the film does not see. A spectrum entirely outside that range
    becomes [(360, 0), (830, 0)]. Python floats throughout."""
    lo, hi = CIE_RANGE
    wl = s.wavelengths
    inside = wl[(wl > lo) & (wl < hi)]
    ends = [w for w in (lo, hi) if wl[0] <= w <= wl[-1]]
    grid = np.union1d(inside, ends)
    if grid.size < 2:
        return {"type": "spectrum", "value": [(lo, 0.0), (hi, 0.0)]}
    values = s.at(grid)
    return {"type": "spectrum", "value": [(float(w), float(v)) for w, v in zip(grid, values)]}


# ----------------------------------------------------------------------------
# Mitsuba's XML spectra
# ----------------------------------------------------------------------------


def read_spd(path) -> tuple:
    """(wavelengths nm, values) of a Mitsuba ``.spd`` spectrum file, read as
    Mitsuba 3's ``spectrum_from_file`` reads one: a ``wavelength value`` pair
    per line, blank lines and lines starting with ``#`` skipped. Raises
    :class:`SpectrumError` naming the file and line of anything else."""
    wavelengths, values = [], []
    with open(path, encoding="utf-8", errors="replace") as f:
        for number, line in enumerate(f, 1):
            text = line.strip()
            if not text or text.startswith("#"):
                continue
            parts = text.split()
            try:
                if len(parts) != 2:
                    raise ValueError
                w, v = float(parts[0]), float(parts[1])
            except ValueError:
                raise SpectrumError(
                    f"{path}:{number}: found {text!r}, expected 'wavelength value' "
                    "(two numbers) as Mitsuba's spectrum files have"
                ) from None
            wavelengths.append(w)
            values.append(v)
    if len(wavelengths) < 2:
        raise SpectrumError(f"{path}: found {len(wavelengths)} sample(s), expected at least 2")
    return np.array(wavelengths), np.array(values)


def mitsuba_xml_spectrum(value, role: str, rgb, path=None) -> dict:
    """The scene file's spectrum table of a Mitsuba XML ``<spectrum>`` property.

    ``value``: the property as :mod:`compare.scene.mitsuba_xml` reads it (a
    float for one value, a tuple of (nm, value) pairs) or, with ``value``
    None, the ``.spd`` file ``path``; ``role`` one of :data:`ROLES`; ``rgb``
    Mitsuba's RGB of it (what its RGB variant renders), written as the table's
    ``rgb``. The table is the function Mitsuba's spectral variant evaluates
    on the range it samples, 360-830 nm (module docstring, "Mitsuba's XML
    spectra"): pairs and files restricted to that range as
    :func:`mitsuba_spectrum` restricts them (values at 360 and 830
    interpolated where they extend past), one value v as [360, 830] x [v, v]
    (Mitsuba's ``uniform``). Raises :class:`SpectrumError` for a spectrum the
    scene format cannot hold (negative values, a reflectance above 1, fewer
    than 2 samples in 360-830 nm) with the reason."""
    if role not in ROLES:
        raise ValueError(f"role: found {role!r}, expected one of {', '.join(ROLES)}")
    lo, hi = CIE_RANGE
    if value is None:
        wl, v = read_spd(path)
        where = f"{path}: "
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        wl, v = np.array([lo, hi]), np.array([float(value)] * 2)
        where = ""
    else:
        pairs = np.asarray(value, dtype=np.float64).reshape(-1, 2)
        wl, v = pairs[:, 0], pairs[:, 1]
        where = ""
    try:
        whole = Spectrum(wl, v, role, "Mitsuba XML spectrum")
    except SpectrumError as exc:
        raise SpectrumError(f"{where}{exc}") from None
    if not (whole.wavelengths[0] < hi and whole.wavelengths[-1] > lo):
        raise SpectrumError(
            f"{where}found samples on {whole.wavelengths[0]:g}-{whole.wavelengths[-1]:g} nm, "
            f"expected a spectrum that overlaps {lo:g}-{hi:g} nm (the range Mitsuba samples)"
        )
    pairs = mitsuba_spectrum(whole)["value"]
    table = {
        "wavelengths": [float(w) for w, _ in pairs],
        "values": [float(x) for _, x in pairs],
        "rgb": [float(c) for c in rgb],
    }
    _parse_sampled(table, role)  # the scene format takes it (raises SpectrumError if not)
    return table
