"""Mitsuba 3 XML scenes as the project's scene documents.

:func:`import_xml` reads a scene file with :mod:`compare.scene.mitsuba_xml`
(includes, ``$name`` parameters, references and transforms exactly as Mitsuba
3.6+ reads them) and maps it onto the project's scene format (README, "Scene
format"), returning an :class:`XMLImportResult` (an
:class:`~compare.scene.imported.ImportResult` with the accepted import
approximations, below): the document, the meshes it names (world space, as
Mitsuba's own ``obj`` / ``ply`` / ``serialized`` plugins load them) and one
:class:`~compare.scene.imported.MappingRow` per source element saying what it
became, ``exact``, ``approximated`` (and how; an import approximation's note
says so) or ``dropped`` (and why).

Every plugin the document keeps is also loaded with Mitsuba (``mi.load_dict``
on the element's own properties), so what Mitsuba would refuse (an unknown
property, an unknown IOR or conductor name, a bad colour) is refused here,
naming the element and its line. The user's BSDF goes unchanged into the
material's ``physical`` (a Mitsuba dict: colours ``{"type": "rgb", "value":
[r, g, b]}``, spectra ``{"type": "spectrum", "value": ...}``, file names
relative to the scene file's folder, a texture's ``to_uv`` as its 3 x 3
matrix and any other transform as its 4 x 4 matrix, row by row), so that rung
R3 renders what Mitsuba renders from the user's file. Colours given as
spectra, and named IORs and conductors, are read back from the loaded
Mitsuba plugin (its RGB of the spectrum, its IOR table and conductor data),
as float32 values written with the fewest digits that round-trip; a
``<spectrum>`` diffuse colour or emission is also kept as the spectrum itself
(:meth:`_Importer.spectrum`), so that rung R4 renders it.

Conventions of the document: positions in scene units, angles in degrees,
linear Rec.709 RGB; a transform step ``{"matrix": M}`` is 4 x 4 row-major,
column-vector convention (``p_world = M @ p``), double precision, so that
Mitsuba's float32 cast of it is Mitsuba's own matrix. Mitsuba's unit shapes
keep their own object space: a ``rectangle`` is ``size = 2`` (``[-1, 1]^2``),
a ``disk`` ``radius = 1``, a ``cube`` ``size = 2``.

Mapping rules
-------------

| Mitsuba element | becomes | status |
|---|---|---|
| `<sensor type='perspective'>` | `camera`: origin = M (0,0,0), target = origin + M (0,0,1), up = M (0,1,0) (M its `to_world`) | exact |
| `fov` + `fov_axis` `x` / `y` | `camera.fov`, `fov_axis` as given | exact |
| `fov_axis` `smaller` / `larger` | `smaller`: `y` on a landscape film (width > height), else `x`; `larger`: the other one, as Mitsuba picks | exact |
| `fov_axis` `diagonal`, `focal_length` | `fov_axis = "x"`, fov = Mitsuba's x fov: focal length f (mm, default 50): diagonal fov 2 atan(sqrt(36^2 + 24^2) / 2f); diagonal d -> x: 2 atan(tan(d/2) / sqrt(1 + 1/aspect^2)) | exact |
| mirrored `to_world` (det < 0) | the same camera unmirrored | approximation: the image is flipped left to right |
| scale or shear in the sensor's `to_world` | - | error (Mitsuba refuses it) |
| `<sensor type='thinlens'>` | a pinhole camera | approximation: no depth of field |
| other sensors (`orthographic`, ...) | - | error |
| `<film type='hdrfilm'>` `width`, `height` (default 768 x 576) | `camera.width`, `camera.height` | exact |
| crop window, `near_clip`/`far_clip` changed | dropped | approximated: the full frame is rendered |
| `principal_point_offset_*` | dropped | approximation: the image is centred |
| `<rfilter type='box'>` | the project's box filter | exact |
| no `<film>` or no `<rfilter>` (Mitsuba's default `gaussian`), any other filter | box | approximation |
| a film other than `hdrfilm` | linear RGB | approximation |
| `<sampler>` `sample_count` (default 4), `seed` (default 0) | `render.spp`, `render.seed` | exact (`independent`), approximated (other samplers: the project's is `independent`) |
| `<integrator type='path'>` `max_depth` | `render.max_depth`; -1 (unlimited, Mitsuba's default) -> 64 | exact; approximated when capped |
| `direct` (as max_depth 2), `volpath`, `volpathmis`, `prb`, `prbvolpath`, `rr_depth` != 5 | `path` with `max_depth` | approximated (the same expected image) |
| other integrators, `hide_emitters` | `path` with `max_depth` | approximation |
| `<shape type='obj' / 'ply' / 'serialized'>` | `{"type": "mesh", "file": "meshes/<key>.ply", "face_normals": ...}`, the mesh in world space in `ImportResult.meshes`; `face_normals` as Mitsuba loads it (a file without normals gets Mitsuba's computed vertex normals) | exact |
| `rectangle`, `disk`, `cube`, `cylinder` (`radius`, `p0`, `p1`) | the same shape, `to_world` as a matrix step | exact |
| `sphere` (`center`, `radius`, `to_world`) | `sphere` with `center`, `radius` and the matrix step; a non-uniform, sheared or mirrored `to_world`: the world-space sphere Mitsuba renders | exact / approximated |
| `flip_normals` | surfaces: nothing (a one-sided BSDF is one-sided in every render, about its shading normal); emitters: a rectangle or disk turned over (a half turn about its x axis), a mesh or cube with its triangles reversed | exact; approximation for sphere and cylinder lights (they emit outward) |
| a mirrored `to_world` (det < 0) on a light | disk: composed with a flip of its v axis, so that the normal the project derives (the cross product of its edges) is Mitsuba's; cube: the mesh Mitsuba builds | exact |
| shape with an `area` emitter | `lights[]`: `{"type": "area", "radiance": ..., "shape": ...}`; its BSDF is dropped (the project's area lights are black, only emitting) | exact with a black `diffuse`; approximation if its surface reflects light (no `<bsdf>`: Mitsuba's diffuse 0.5) |
| an `area` emitter declared at the top level with an `id` | the light of the shape that holds a `<ref>` to it (Mitsuba's data repository's Cornell box); attached to no shape: dropped (Mitsuba loads the file without it); to two shapes: error (Mitsuba's rule) | as above |
| shape without a BSDF | Mitsuba's default: `diffuse`, reflectance 0.5 | exact |
| `<emitter type='point'>` (`position` or `to_world`), `directional` (`direction` or `to_world`), `spot` (`to_world`, `cutoff_angle` 20, `beam_width` 3/4 of it) | `point`, `directional`, `spot` with `falloff = "mitsuba"` | exact |
| `<emitter type='constant'>` | `{"type": "constant", "radiance": ...}` | exact |
| `<emitter type='envmap'>` | `{"type": "envmap", "filename": ..., "scale": ..., "transform": [its rotation]}` | exact (a to_world that is not a rotation is refused) |
| `ies`, `projector` and every other emitter | - | error naming the plugin and its line |
| a `<spectrum>` (`wavelength:value` pairs, one value, an `.spd` `filename`) as a diffuse colour (`kd`) or an emitter's `radiance` / `intensity` / `irradiance` | the scene file's sampled spectrum table (compare.scene.spectra, "Mitsuba's XML spectra") with Mitsuba's RGB of it as its `rgb`: the RGB rungs render Mitsuba's RGB of it, R4 the spectrum; nested spectrum plugins (`d65`, `blackbody`, ...) and spectra elsewhere stay Mitsuba's RGB outside `physical` | exact |
| a textured emission, a spot's projected texture, `cutoff_angle` > 90 | its mean; dropped; 90 | approximation |

Phong coefficients of a BSDF, one rule per plugin (F0(eta) = ((eta - 1) /
(eta + 1))^2 with eta = int_ior / ext_ior; a conductor's F0 =
((eta - 1)^2 + k^2) / ((eta + 1)^2 + k^2) per channel, from its `eta` and
`k` or Mitsuba's data for its `material`; the shininess n inverts the rule of
docs/design.md#material-rules-for-imported-scenes, alpha = sqrt(2 / (n + 2)),
n = 2 / alpha^2 - 2, for either microfacet
distribution, capped at :data:`SMOOTH_SHININESS`; smooth BSDFs get
n = :data:`SMOOTH_SHININESS`, alpha = 0.014, a mirror-like lobe):

| BSDF | kd | ks | n | transmission, ior |
|---|---|---|---|---|
| `diffuse` | reflectance (0.5) | 0 | - | - |
| `plastic` | diffuse_reflectance (0.5) | F0(eta) specular_reflectance (polypropylene / air: 0.039) | smooth | - |
| `roughplastic` | diffuse_reflectance | as plastic | from alpha (0.1) | - |
| `conductor` | 0 | F0(eta, k) specular_reflectance (default `none`: a mirror, 1) | smooth | - |
| `roughconductor` | 0 | as conductor | from alpha, or sqrt(alpha_u alpha_v) | - |
| `dielectric` | 0 | F0(eta) specular_reflectance (bk7 / air: 0.041) | smooth | kt = (1 - F0) mean(specular_transmittance), ior = eta |
| `thindielectric` | 0 | R = 2 F0 / (1 + F0) (both faces, with interreflection) | smooth | kt = 1 - R, ior = eta |
| `roughdielectric` | 0 | as dielectric | from alpha | as dielectric |
| `principled` | base_color (1 - metallic)(1 - spec_trans) | (1 - metallic) F0 + metallic base_color, F0 = ((eta - 1)/(eta + 1))^2 = 0.08 specular | from alpha = roughness^2 | kt = (1 - metallic) spec_trans, ior = eta |
| `twosided` | its (front) BSDF's | | | |

Every BSDF but `diffuse` is ``approximated`` (a Phong lobe stands for a
microfacet or smooth one: what the ladder's material step measures). A
bitmap or checkerboard in the diffuse reflectance becomes a ``kd`` texture
(``{"texture": "bitmap", "filename": ..., "wrap_mode": ..., "filter_type":
...}`` with the file's settings, or ``{"texture": "checkerboard", "color0":
..., "color1": ...}``, with ``to_uv`` as a 3 x 3 matrix), which every render
evaluates with Mitsuba's own plugin. A BSDF that is not inside ``twosided``
is one-sided in every render (:attr:`compare.scene.model.Material.one_sided`:
black seen from behind, in rungs R0-R2 and the Phong renderer as in R3).

Import approximations
---------------------

The rungs and the Phong renderer share everything but what each step of the
ladder adds, so that a step measures one effect. Rung R3 renders the user's
own BSDFs (``physical``), and an accepted scene's R3 is what Mitsuba renders
from the file (tests/scene/test_import_xml_render.py). What the project
cannot render as the file says, in R3 or in the renders below it, is an
*import approximation* (:class:`~compare.scene.model.Approximation`): the
file is refused (:class:`ApproximationError`, exit 2, one line per
approximation naming the file, the line, the element and the feature)
unless the user accepts it (``approximate=True``, the command line's
``--approximate``). An accepted approximation is applied to every render
alike, R3 included (its ``physical`` dict is changed to match), so that no
step of the ladder carries it, and it is listed in the result's
``approximations`` (the scene's
:attr:`~compare.scene.model.Scene.approximations`) and its mapping row.
They are:

- the film: no ``<film>`` or ``<rfilter>`` (Mitsuba's default gaussian) or
  another filter than ``box`` (every render uses the box filter, which keeps
  pixels independent for the per-pixel statistics), a film other than
  ``hdrfilm``; the camera: a thin lens, a mirrored ``to_world``, a principal
  point offset;
- the integrator: one whose image may differ from the path tracer's (not in
  :data:`SAME_ESTIMAND_INTEGRATORS`), ``hide_emitters``;
- textures the Phong side cannot hold: a kd texture other than ``bitmap`` and
  ``checkerboard``, a texture in another parameter that sets a Phong
  coefficient (its mean, for R3 too; one of a lobe Phong has not, such as
  ``sheen``, stays in R3), a bitmap's ``raw``, ``format`` or ``accel``
  other than Mitsuba's default (the project's kd texture holds
  :data:`BITMAP_SETTINGS`);
- colours the Phong side cannot hold: a reflectance or transmittance outside
  [0, 1] (clamped), a coloured ``specular_transmittance`` (its mean), a
  ``twosided`` whose back face is another BSDF (the front's on both faces);
- lights: an area light whose surface also reflects (the project's are black),
  a textured emission (its mean), a spot's projected texture, a
  ``cutoff_angle`` above 90, a sphere or cylinder light emitting inward;
- a participating medium a shape holds (``interior`` / ``exterior``): every
  render, R3 included, renders the shape with a clear interior.

Problems the scene format finds in the document (a light brighter than the
moments can carry, a sphere that a zero scale leaves without radius) are
told at the XML element the field came from (:class:`ImportedDocumentError`),
one line per element.

What changes the noise only (another sampler, ``rr_depth``, an integrator
of :data:`SAME_ESTIMAND_INTEGRATORS`) or next to nothing (a crop window: the
full frame is rendered; the near and far clip; ``max_depth = -1`` capped at
:data:`MAX_DEPTH_CAP`, what paths longer than that carry) is a warning only.
"""

from __future__ import annotations

import dataclasses
import math
import re
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from compare import backend
from compare.scene.assets import (
    image_header,
    mesh_read_bytes,
    mitsuba_dict,
    over_limit,
    read_ply,
    texture_read_bytes,
)
from compare.scene.imported import ImportResult, MappingRow, MeshArrays
from compare.scene.mitsuba_errors import mitsuba_error_text
from compare.scene.load import parse_scene
from compare.scene.mitsuba_xml import Node, read_xml
from compare.scene.model import Approximation
from compare.scene.schema import INT32_MAX, UINT32_MAX, SceneError
from compare.scene.spectra import SpectrumError, mitsuba_xml_spectrum

__all__ = [
    "import_xml",
    "XMLImportResult",
    "ApproximationError",
    "ImportedDocumentError",
    "BITMAP_SETTINGS",
    "SAME_ESTIMAND_INTEGRATORS",
    "physical_to_mitsuba",
    "shininess_from_alpha",
    "dielectric_f0",
    "conductor_f0",
    "mitsuba_x_fov",
    "SMOOTH_SHININESS",
    "MAX_DEPTH_CAP",
    "SHAPE_PLUGINS",
    "EMITTER_PLUGINS",
    "BSDF_PLUGINS",
    "SENSOR_PLUGINS",
]

#: The shininess of a smooth (delta) BSDF: GGX alpha = sqrt(2 / 10002) = 0.014.
SMOOTH_SHININESS = 10000.0
#: ``max_depth = -1`` (unlimited) becomes this many bounces (Russian roulette
#: from depth 5 ends almost every path well before).
MAX_DEPTH_CAP = 64
SHAPE_PLUGINS = ("obj", "ply", "serialized", "rectangle", "disk", "sphere", "cube", "cylinder")
EMITTER_PLUGINS = ("point", "directional", "spot", "area", "constant", "envmap")
BSDF_PLUGINS = (
    "diffuse",
    "plastic",
    "roughplastic",
    "conductor",
    "roughconductor",
    "twosided",
    "principled",
    "dielectric",
    "thindielectric",
    "roughdielectric",
)
SENSOR_PLUGINS = ("perspective", "thinlens")
_MESH_PLUGINS = ("obj", "ply", "serialized")
#: Mitsuba's default IORs (``int_ior`` / ``ext_ior``).
_DEFAULT_IOR = {
    "plastic": ("polypropylene", "air"),
    "roughplastic": ("polypropylene", "air"),
    "dielectric": ("bk7", "air"),
    "thindielectric": ("bk7", "air"),
    "roughdielectric": ("bk7", "air"),
}
_IDENTITY = np.eye(4)
#: Texture samples (per axis) for a texture's mean.
_MEAN_GRID = 64
#: The settings of Mitsuba's ``bitmap`` that the project's kd texture table
#: holds (the scene format's bitmap table, compare.scene.schema), and so
#: gives to every render alike.
BITMAP_SETTINGS = ("filename", "to_uv", "wrap_mode", "filter_type")
#: The bitmap's other settings and their defaults (Mitsuba's bitmap plugin): a
#: file that sets one otherwise is an import approximation.
_BITMAP_DEFAULTS = {"raw": False, "format": "auto", "accel": True}
#: Integrators whose image has the expectation of the project's path tracer
#: with the same max_depth (they differ in noise only): media aside, the
#: volumetric and differentiable path tracers; ``direct`` is max_depth 2.
SAME_ESTIMAND_INTEGRATORS = ("path", "direct", "volpath", "volpathmis", "prb", "prbvolpath")
#: An override that removes a property from a ``physical`` dict.
_DROP = object()
#: What every render does with a film's other reconstruction filter.
_BOX_FILTER = (
    "every render, R3 included, uses the box filter: the per-pixel statistics need "
    "independent pixels, and another filter correlates neighbouring pixels "
    "(compare.render.compile)"
)


@dataclass(frozen=True)
class XMLImportResult(ImportResult):
    """An :class:`~compare.scene.imported.ImportResult` with the import
    approximations the user accepted (``approximations``, each a
    :class:`~compare.scene.model.Approximation`, empty when there are none):
    :attr:`compare.scene.model.Scene.approximations` reads them."""

    approximations: tuple = ()
    #: The ``-D`` values the file was read with, as (name, value) string pairs:
    #: rung RF loads the same file with them (compare.render.file_reference).
    params: tuple = ()


class ApproximationError(SceneError):
    """The scene file asks for what the comparison cannot render as written
    (``approximations``), and the user did not accept it: one line per
    approximation, ``FILE:LINE: <element>: import approximation: ...``."""

    def __init__(self, path, approximations):
        self.approximations = tuple(approximations)
        self.path = str(path)
        self.problems = [
            f"{a.element}: import approximation: {a.feature}; with --approximate {a.instead}"
            for a in self.approximations
        ]
        ValueError.__init__(
            self,
            "\n".join(f"{a.where}: {p}" for a, p in zip(self.approximations, self.problems)),
        )


class ImportedDocumentError(SceneError):
    """The scene format refuses what an XML file's elements became: one line per
    element, ``FILE:LINE: <element>: what is wrong (the imported FIELD)``."""

    def __init__(self, path, lines):
        self.path = str(path)
        self.problems = [f"{node.describe()}: {text}" for node, text in lines]
        ValueError.__init__(
            self, "\n".join(f"{node.where}: {p}" for (node, _), p in zip(lines, self.problems))
        )


#: ``FIELD: message`` of a scene-format problem (compare.scene.load).
_FIELD_PROBLEM = re.compile(r"([A-Za-z_][\w-]*(?:\[\d+\])*(?:\.[\w-]+(?:\[\d+\])*)*): (.*)", re.S)


# ----------------------------------------------------------------------------
# The rules as functions
# ----------------------------------------------------------------------------


def shininess_from_alpha(alpha: float) -> float:
    """Phong exponent n of a microfacet roughness alpha: n = 2 / alpha^2 - 2,
    the inverse of alpha = sqrt(2 / (n + 2)) (docs/design.md#material-rules-for-imported-scenes);
    0 for alpha >= 1,
    at most :data:`SMOOTH_SHININESS` (also for alpha = 0)."""
    if alpha <= 0.0:
        return SMOOTH_SHININESS
    return float(min(SMOOTH_SHININESS, max(0.0, 2.0 / (alpha * alpha) - 2.0)))


def dielectric_f0(eta: float) -> float:
    """Fresnel reflectance at normal incidence of a dielectric interface of
    relative index ``eta``: ((eta - 1) / (eta + 1))^2 (0.04 at 1.5)."""
    return float(((eta - 1.0) / (eta + 1.0)) ** 2)


def conductor_f0(eta, k) -> tuple:
    """Per-channel normal-incidence reflectance of a conductor of complex
    index eta + i k: ((eta - 1)^2 + k^2) / ((eta + 1)^2 + k^2)."""
    eta, k = np.asarray(eta, dtype=float), np.asarray(k, dtype=float)
    f0 = ((eta - 1.0) ** 2 + k**2) / ((eta + 1.0) ** 2 + k**2)
    return tuple(float(x) for x in np.broadcast_to(f0, (3,)))


def mitsuba_x_fov(fov: float, axis: str, aspect: float) -> float:
    """Mitsuba's ``parse_fov``: the horizontal field of view (degrees) of a
    ``fov`` along ``axis`` (x, y, diagonal, smaller, larger) on a film of
    ``aspect`` = width / height, in double precision as Mitsuba computes it."""
    if axis == "smaller":
        axis = "y" if aspect > 1 else "x"
    elif axis == "larger":
        axis = "x" if aspect > 1 else "y"
    if axis == "x":
        return fov
    if axis == "y":
        return math.degrees(2.0 * math.atan(math.tan(0.5 * math.radians(fov)) * aspect))
    if axis == "diagonal":
        diagonal = 2.0 * math.tan(0.5 * math.radians(fov))
        width = diagonal / math.sqrt(1.0 + 1.0 / (aspect * aspect))
        return math.degrees(2.0 * math.atan(width * 0.5))
    raise ValueError(f"fov_axis must be one of x, y, diagonal, smaller, larger, got {axis!r}")


def _focal_fov(focal_mm: float) -> float:
    """Mitsuba's diagonal field of view of a focal length on a 36 x 24 mm frame."""
    return 2.0 * math.degrees(math.atan(math.sqrt(36.0 * 36 + 24 * 24) / (2.0 * focal_mm)))


# ----------------------------------------------------------------------------
# Small helpers
# ----------------------------------------------------------------------------


def _f32(x) -> float:
    """A float32 value as the shortest double that rounds back to it (numpy's
    shortest round-trip digits, whatever a library set np.set_printoptions to)."""
    return float(np.format_float_scientific(np.float32(x), unique=True, trim="-"))


def _rgb(values) -> tuple:
    """(r, g, b) floats from 1 or 3 values."""
    vals = [float(v) for v in np.asarray(values, dtype=float).ravel()]
    if len(vals) == 1:
        vals *= 3
    if len(vals) != 3:
        raise ValueError(f"expected 1 or 3 values, got {len(vals)}")
    return tuple(vals)


def _tidy(x: float) -> float:
    """A derived coefficient without its last-digit noise (12 significant
    digits, far below float32's resolution)."""
    return float(f"{float(x):.12g}")


def _colour(rgb):
    """A colour for the document: a number when grey, else [r, g, b]."""
    rgb = [float(v) for v in rgb]
    return rgb[0] if rgb[0] == rgb[1] == rgb[2] else rgb


def _fmt(value) -> str:
    """A number, colour or vector for a mapping row (4 significant digits)."""
    if isinstance(value, dict) and "wavelengths" in value:
        return f"spectrum ({len(value['values'])} samples, RGB {_fmt(value['rgb'])})"
    if isinstance(value, dict):
        return value.get("texture", "texture")
    if isinstance(value, (list, tuple, np.ndarray)):
        vals = [float(v) for v in value]
        if len(vals) == 3 and vals[0] == vals[1] == vals[2]:
            return f"{vals[0]:.4g}"
        return "[" + ", ".join(f"{v:.4g}" for v in vals) + "]"
    return f"{float(value):.4g}"


def _clamp01(rgb, what: str, notes: list) -> tuple:
    """``rgb`` clamped to [0, 1] per channel, with a note when that changed it."""
    out = tuple(min(1.0, max(0.0, v)) for v in rgb)
    if out != tuple(rgb):
        notes.append(f"{what} {_fmt(rgb)} clamped to [0, 1]")
    return out


def _nonneg(rgb, what: str, notes: list) -> tuple:
    out = tuple(max(0.0, v) for v in rgb)
    if out != tuple(rgb):
        notes.append(f"negative {what} {_fmt(rgb)} clamped to 0")
    return out


def _spectral(node: Node, name: str) -> str:
    """A row's remark when colour ``name`` was given as a spectrum."""
    if node.kind(name) != "spectrum":
        return ""
    return " (a spectrum: rung R4 renders it, the RGB renders Mitsuba's RGB of it)"


def _matrix_steps(m: np.ndarray) -> list:
    """The document's transform of a 4 x 4 matrix: none for the identity."""
    if np.array_equal(m, _IDENTITY):
        return []
    return [{"matrix": [[float(x) for x in row] for row in m]}]


def _uv_matrix(m: np.ndarray) -> list:
    """Mitsuba's 3 x 3 ``to_uv`` of a parsed 4 x 4 transform: rows and columns x, y, w."""
    sub = np.asarray(m)[np.ix_([0, 1, 3], [0, 1, 3])]
    return [[float(x) for x in row] for row in sub]


def _key(text: str) -> str:
    """A file- and TOML-friendly name."""
    out = re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("._")
    return out or "mesh"


# ----------------------------------------------------------------------------
# Meshes: index checks Mitsuba's loaders skip
# ----------------------------------------------------------------------------


def _serialized_faces(path: Path, shape_index: int):
    """(vertex count, face indices) of one mesh of a Mitsuba ``.serialized``
    file, read here because Mitsuba's loader does not check the indices.
    Raises ``ValueError`` saying what is wrong."""
    data = path.read_bytes()
    if len(data) < 4 or struct.unpack_from("<HH", data)[0] != 0x041C:
        raise ValueError("not a Mitsuba .serialized file")
    version = struct.unpack_from("<H", data, 2)[0]
    if version not in (3, 4):
        raise ValueError(f"unsupported .serialized version {version}")
    offset = 0
    if shape_index:
        count = struct.unpack_from("<I", data, len(data) - 4)[0]
        if shape_index >= count:
            raise ValueError(f"shape_index {shape_index} out of range (the file holds {count})")
        size = 8 if version == 4 else 4
        pos = len(data) - 4 - size * (count - shape_index)
        offset = struct.unpack_from("<Q" if version == 4 else "<I", data, pos)[0]
    body = zlib.decompressobj().decompress(data[offset + 4 :])
    flags = struct.unpack_from("<I", body)[0]
    pos = 4
    if version == 4:
        pos = body.index(b"\0", pos) + 1
    vertices, faces = struct.unpack_from("<QQ", body, pos)
    pos += 16
    width = 8 if flags & 0x2000 else 4
    per_vertex = 3 + 3 * bool(flags & 0x0001) + 2 * bool(flags & 0x0002) + 3 * bool(flags & 0x0008)
    pos += vertices * per_vertex * width
    index = np.dtype("<u8" if vertices > 0xFFFFFFFF else "<u4")
    if len(body) < pos + faces * 3 * index.itemsize:
        raise ValueError("it ends before the data its header declares")
    return int(vertices), np.frombuffer(body, index, faces * 3, pos)


# ----------------------------------------------------------------------------
# The importer
# ----------------------------------------------------------------------------


class _Importer:
    """One :func:`import_xml` call: the document being built and its rows."""

    def __init__(self, doc, approximate: bool = False):
        self.doc = doc
        self.approximate = approximate
        self.memory_limit = (
            None  # bytes (the --memory-limit), None: the environment or the memory available
        )
        self.approximations: list[Approximation] = []
        # what every render gets in place of an approximated property (R3's
        # ``physical`` dicts too): id(node) -> {property: value or _DROP};
        # nested objects left out of them (a twosided's second face)
        self.overrides: dict = {}
        self.left_out: set = set()
        self._mi = None
        self.rows: list[MappingRow] = []
        self.materials: dict = {}
        self.material_of: dict = {}  # id(bsdf node) -> material key
        self.shapes: list = []
        self.lights: list = []
        self.meshes: dict = {}
        self.files: list = list(doc.files)
        self.loaded: dict = {}  # id(node) -> Mitsuba object
        self.textures_seen: set = set()
        self.emitter_bsdfs: list = []  # BSDFs of area lights (dropped unless used elsewhere)
        # the element each field of the document comes from (a path prefix such
        # as "shapes[2]" or "materials.wood.kd"), so that a problem the scene
        # format finds in the document is told at its XML element
        self.fields: dict = {}

    @property
    def mi(self):
        if self._mi is None:
            self._mi = backend.mitsuba()
        return self._mi

    # -- bookkeeping -------------------------------------------------------
    def row(self, node: Node, became: str, notes=(), status: str | None = None):
        notes = [n for n in notes if n]
        if status is None:
            status = "approximated" if notes else "exact"
        self.rows.append(MappingRow(node.source(), became, status, "; ".join(notes)))

    def approximation(
        self, node: Node, feature: str, instead: str, notes: list, *, override=None
    ) -> None:
        """Record an import approximation of ``node`` (module docstring,
        "Import approximations"): ``feature`` what the file asks for,
        ``instead`` what every render does in its place; the row's note says
        both. ``override`` ({property: value or _DROP}) changes ``node``'s
        ``physical`` dict so that R3 does the same as the other renders."""
        found = Approximation(node.where, node.describe(), feature, instead)
        if found not in self.approximations:  # a texture two BSDFs share: once
            self.approximations.append(found)
        notes.append(f"import approximation: {feature}; {instead}")
        if override:
            self.overrides.setdefault(id(node), {}).update(override)

    def field(self, prefix: str, node: Node) -> str:
        """Record that document field ``prefix`` (and what lies under it) comes
        from ``node``; returns ``prefix``."""
        self.fields.setdefault(prefix, node)
        return prefix

    def add_file(self, shown: str):
        if shown not in self.files:
            self.files.append(shown)

    def unique(self, base: str, taken) -> str:
        name, i = base, 2
        while name in taken:
            name, i = f"{base}_{i}", i + 1
        return name

    # -- Mitsuba dicts and loads -------------------------------------------
    def value(self, node: Node, prop, *, physical: bool):
        """One property as a Mitsuba dict value (module docstring for ``physical``)."""
        kind, v = prop.kind, prop.value
        if kind == "rgb":
            return {"type": "rgb", "value": list(v)}
        if kind == "spectrum":
            if isinstance(v, float):
                return {"type": "spectrum", "value": v}
            if isinstance(v, tuple):
                return {"type": "spectrum", "value": [list(p) if physical else tuple(p) for p in v]}
            self.add_file(v.shown)
            return {"type": "spectrum", "filename": v.relative if physical else str(v.path)}
        if kind in ("point", "vector"):
            return list(v)
        if kind == "transform":
            if physical:
                return (
                    _uv_matrix(v)
                    if prop.name == "to_uv"
                    else [[float(x) for x in row] for row in v]
                )
            return self.mi.ScalarAffineTransform4d(v.tolist())
        if kind == "string" and prop.name == "filename":
            what = {"texture": "texture", "shape": "mesh file"}.get(node.tag, "file")
            f = self.doc.resolve_file(node, v, what)
            self.add_file(f.shown)
            return f.relative if physical else str(f.path)
        return v

    def mitsuba_dict(self, node: Node, *, physical: bool, skip=()) -> dict:
        """``node`` as a Mitsuba dict, nested objects included (except tags in
        ``skip``); a ``physical`` dict (R3's) with the approximations'
        overrides applied, so that R3 renders what the other renders do."""
        d = {"type": node.type}
        for prop in node.properties.values():
            d[prop.name] = self.value(node, prop, physical=physical)
        for slot, child, _ in node.objects():
            if child.tag in skip or (physical and id(child) in self.left_out):
                continue
            key = slot or self.unique(child.tag, d)
            d[key] = self.mitsuba_dict(child, physical=physical)
        if physical:
            for key, value in self.overrides.get(id(node), {}).items():
                if value is _DROP:
                    d.pop(key, None)
                else:
                    d[key] = value
        return d

    def fits(self, node: Node, d: dict) -> None:
        """Refuse, before Mitsuba decodes anything, a bitmap or mesh file that
        ``node``'s dict ``d`` names whose reading would not fit the memory
        limit (``memory_limit``): an image by its header (width x height x
        channels), a mesh by its PLY header's counts or its OBJ's size, as a
        TOML scene's files are (compare.scene.load)."""
        for key, value in d.items():
            if isinstance(value, dict):
                self.fits(node, value)
            elif key == "filename" and isinstance(value, str) and Path(value).is_file():
                kind = d.get("type")
                if kind == "bitmap":
                    try:
                        header = image_header(value)
                    except ValueError as exc:
                        raise node.error(f"{value!r} cannot be read as an image: {exc}") from None
                    nbytes = texture_read_bytes(header) if header is not None else 0
                elif kind in ("obj", "ply"):
                    nbytes = mesh_read_bytes(value)
                else:
                    continue
                words = over_limit(nbytes, self.memory_limit)
                if words is not None:
                    raise node.error(f"{Path(value).name!r}: reading it needs an {words}")

    def load(self, node: Node, skip=()):
        """``node`` loaded by Mitsuba (cached); its refusal as a one-line error;
        a file too big for the memory limit refused first (:meth:`fits`)."""
        key = (id(node), skip)
        if key not in self.loaded:
            d = self.mitsuba_dict(node, physical=False, skip=skip)
            self.fits(node, d)
            try:
                self.loaded[key] = self.mi.load_dict(d)
            except SceneError:
                raise
            except Exception as exc:  # noqa: BLE001 - Mitsuba's refusal is the input's fault
                raise node.error(f"Mitsuba refuses it: {mitsuba_error_text(exc)}") from None
        return self.loaded[key]

    def params(self, node: Node, skip=()) -> dict:
        """Mitsuba's parameters of the loaded ``node`` as numpy arrays."""
        out = {}
        params = self.mi.traverse(self.load(node, skip))
        for k in params.keys():
            try:
                out[k] = np.asarray(params[k], dtype=float).ravel()
            except (TypeError, ValueError):
                continue
        return out

    # -- values ------------------------------------------------------------
    def texture_mean(self, tex: Node) -> tuple:
        """Mean RGB of a texture over its unit uv square (a 64 x 64 grid of
        cell centres, evaluated by Mitsuba)."""
        mi = self.mi
        import drjit as dr  # noqa: PLC0415 - drjit loads only after backend.mitsuba() has set libLLVM's path

        obj = self.load(tex)
        n = _MEAN_GRID
        u, v = np.meshgrid((np.arange(n) + 0.5) / n, (np.arange(n) + 0.5) / n)
        si = dr.zeros(mi.SurfaceInteraction3f, n * n)
        si.uv = mi.Point2f(u.ravel().astype(np.float32), v.ravel().astype(np.float32))
        si.wi = mi.Vector3f(0, 0, 1)
        try:
            values = np.asarray(obj.eval(si), dtype=float).reshape(-1, n * n)
        except Exception as exc:  # noqa: BLE001
            raise tex.error(f"Mitsuba cannot evaluate it: {mitsuba_error_text(exc)}") from None
        return tuple(_f32(x) for x in np.broadcast_to(values.mean(axis=1), (3,)))

    def colour(self, node: Node, name: str, default, params: dict):
        """``("rgb", (r, g, b))`` or ``("texture", node)`` for colour parameter ``name``.

        rgb and float properties as written; spectra and constant textures as
        Mitsuba's loaded plugin holds them; ``default`` (Mitsuba's) if absent."""
        prop = node.properties.get(name)
        if prop is not None and prop.kind in ("rgb", "float"):
            return "rgb", _rgb(prop.value)
        if f"{name}.value" in params:
            return "rgb", tuple(_f32(x) for x in _rgb(params[f"{name}.value"]))
        child = node.child(name)
        if child is not None:
            return "texture", child
        if name in params and params[name].size in (1, 3):
            return "rgb", tuple(_f32(x) for x in _rgb(params[name]))
        return "rgb", _rgb(default)

    def constant(
        self, node: Node, name: str, default, params: dict, where: str, notes: list
    ) -> tuple:
        """A colour parameter (an albedo: a reflectance or transmittance) as one
        RGB, the same in every render. A texture counts as its mean (the
        project has no texture there): an import approximation, and R3's
        ``physical`` takes the mean too; a value outside [0, 1] as :meth:`albedo`."""
        kind, value = self.colour(node, name, default, params)
        if kind == "rgb":
            return self.albedo(node, name, value, notes)
        tex = value
        mean = self.texture_mean(tex)
        clamped = tuple(min(1.0, max(0.0, v)) for v in mean)
        self.approximation(
            node,
            f"{name} is a {tex.type} texture (the project has none there)",
            f"every render, R3 included, takes its mean {_fmt(clamped)}"
            + ("" if clamped == mean else f" (clamped to [0, 1] from {_fmt(mean)})"),
            notes,
            override={name: {"type": "rgb", "value": list(clamped)}},
        )
        self.texture_row(tex, f"{where}: mean {_fmt(mean)}", [f"{name}: its mean stands for it"])
        return clamped

    def albedo(self, node: Node, name: str, rgb: tuple, notes: list) -> tuple:
        """Colour parameter ``name`` of ``node`` in [0, 1]: a value outside
        (Mitsuba takes it, the Phong coefficients cannot) is clamped in every
        render, an import approximation that R3's ``physical`` follows."""
        clamped = tuple(min(1.0, max(0.0, v)) for v in rgb)
        if clamped != tuple(rgb):
            self.approximation(
                node,
                f"{name} {_fmt(rgb)} outside [0, 1]",
                f"every render, R3 included, clamps it to {_fmt(clamped)}",
                notes,
                override={name: {"type": "rgb", "value": list(clamped)}},
            )
        return clamped

    def scalar(
        self,
        node: Node,
        name: str,
        default: float,
        params: dict,
        where: str,
        notes: list,
        *,
        shared: bool = True,
    ) -> float:
        """A scalar parameter (roughness, metallic, ...). A texture counts as its
        mean over the uv square and the three channels: with ``shared`` (the
        number feeds a Phong coefficient) an import approximation that R3's
        ``physical`` follows; else (a lobe Phong has not, such as sheen) R3
        keeps the texture, part of the material model."""
        prop = node.properties.get(name)
        if prop is not None and prop.kind == "float":
            return float(prop.value)
        for key in (f"{name}.value", name):
            if key in params and params[key].size in (1, 3):
                return _f32(float(np.mean(params[key])))
        child = node.child(name)
        if child is not None:
            mean = float(np.mean(self.texture_mean(child)))
            if not shared:
                self.texture_row(child, f"{where}: {name} (rung R3 only: no Phong counterpart)")
                return mean
            self.approximation(
                node,
                f"{name} is a {child.type} texture (a Phong coefficient is one number)",
                f"every render, R3 included, takes its mean {mean:.4g}",
                notes,
                override={name: _f32(mean)},
            )
            self.texture_row(
                child, f"{where}: mean {mean:.4g}", [f"{name}: its mean stands for it"]
            )
            return mean
        return float(default)

    def texture_row(self, tex: Node, became: str, notes=()):
        if id(tex) not in self.textures_seen:
            self.textures_seen.add(id(tex))
            self.row(tex, became, notes)

    def named_ior(self, name: str) -> float:
        """Mitsuba's IOR of a material name ("bk7", "air", ...)."""
        obj = self.mi.load_dict({"type": "dielectric", "int_ior": name, "ext_ior": 1.0})
        return _f32(float(np.asarray(self.mi.traverse(obj)["eta"]).ravel()[0]))

    def ior(self, node: Node, name: str, default: str) -> float:
        prop = node.properties.get(name)
        if prop is not None and prop.kind == "float":
            return float(prop.value)
        return self.named_ior(prop.value if prop is not None else default)

    # -- materials ---------------------------------------------------------
    def default_material(self) -> str:
        """Mitsuba's BSDF for a shape without one: diffuse, reflectance 0.5."""
        if "default" not in self.material_of:
            key = self.unique("default", self.materials)
            self.materials[key] = {
                "kd": 0.5,
                "ks": 0.0,
                "twosided": False,
                "physical": {
                    "type": "diffuse",
                    "reflectance": {"type": "rgb", "value": [0.5, 0.5, 0.5]},
                },
            }
            self.material_of["default"] = key
            self.field(f"materials.{key}", self.doc.root)
        return self.material_of["default"]

    def material(self, bsdf: Node, hint: str | None = None) -> str:
        """The material key of a BSDF node (mapped once, with its row)."""
        if id(bsdf) in self.material_of:
            return self.material_of[id(bsdf)]
        if bsdf.type not in BSDF_PLUGINS:
            raise bsdf.error(
                f"unsupported bsdf plugin {bsdf.type!r}, expected one of {', '.join(BSDF_PLUGINS)}"
            )
        key = self.unique(_key(bsdf.id or hint or bsdf.type), self.materials)
        self.material_of[id(bsdf)] = key
        self.field(f"materials.{key}", bsdf)
        self.load(bsdf)
        notes: list = []
        entry = self.phong(bsdf, key, notes)
        entry["physical"] = self.mitsuba_dict(bsdf, physical=True)
        entry["twosided"] = False  # R3 renders the user's BSDF as Mitsuba does
        self.materials[key] = entry
        parts = [f"kd {_fmt(entry['kd'])}", f"ks {_fmt(entry['ks'])}"]
        if "shininess" in entry:
            parts.append(f"n {entry['shininess']:.4g}")
        if "transmission" in entry:
            parts.append(f"kt {entry['transmission']:.3g}, ior {entry['ior']:.4g}")
        inner = bsdf
        while inner.type == "twosided" and inner.children_of("bsdf"):
            inner = inner.children_of("bsdf")[0]
        status = "exact" if inner.type == "diffuse" and not notes else "approximated"
        self.row(bsdf, f"materials.{key}: " + ", ".join(parts), notes, status)
        return key

    def phong(self, bsdf: Node, key: str, notes: list) -> dict:
        """The Phong coefficients of one BSDF (module docstring, the rule table)."""
        t = bsdf.type
        if t == "twosided":
            inner = bsdf.children_of("bsdf")
            if not inner:
                raise bsdf.error("a twosided BSDF needs a nested <bsdf>")
            if len(inner) > 1 and inner[1] is not inner[0]:
                self.approximation(
                    bsdf,
                    f"its back face is another BSDF ({inner[1].describe()}; the project's "
                    "materials have one)",
                    f"every render, R3 included, shades both faces with the front's "
                    f"{inner[0].describe()}",
                    notes,
                )
                self.left_out.add(id(inner[1]))
            for node in inner:
                if node.type not in BSDF_PLUGINS or node.type == "twosided":
                    raise node.error(
                        f"unsupported bsdf plugin {node.type!r} inside twosided, "
                        "expected one of " + ", ".join(p for p in BSDF_PLUGINS if p != "twosided")
                    )
            return self.phong(inner[0], key, notes)
        params = self.params(bsdf)
        where = f"materials.{key}"
        entry: dict = {}
        if t == "diffuse":
            entry["kd"] = self.kd(bsdf, "reflectance", 0.5, params, key, notes)
            entry["ks"] = 0.0
            return entry
        if t in ("plastic", "roughplastic"):
            entry["kd"] = self.kd(bsdf, "diffuse_reflectance", 0.5, params, key, notes)
            eta = self.eta(bsdf)
            spec = self.constant(bsdf, "specular_reflectance", 1.0, params, where, notes)
            f0 = dielectric_f0(eta)
            entry["ks"] = _colour(_clamp01([_tidy(f0 * s) for s in spec], "ks", notes))
            entry["shininess"] = self.lobe(bsdf, params, where, notes)
            notes.append(f"the coating's Fresnel lobe (eta {eta:.4g}, F0 {f0:.3g}) as a Phong lobe")
            if bsdf.get("nonlinear", False):
                notes.append(
                    "nonlinear: Mitsuba's internal scattering darkens and saturates the "
                    "diffuse part, Phong's kd does not"
                )
            return entry
        if t in ("conductor", "roughconductor"):
            eta = _rgb(params.get("eta.value", 0.0))
            k = _rgb(params.get("k.value", 1.0))
            spec = self.constant(bsdf, "specular_reflectance", 1.0, params, where, notes)
            f0 = conductor_f0(eta, k)
            entry["kd"] = 0.0
            entry["ks"] = _colour(_clamp01([_tidy(f * s) for f, s in zip(f0, spec)], "ks", notes))
            entry["shininess"] = self.lobe(bsdf, params, where, notes)
            notes.append(
                "a conductor's Fresnel lobe as a Phong lobe of its normal-incidence reflectance"
            )
            return entry
        if t in ("dielectric", "thindielectric", "roughdielectric"):
            eta = self.eta(bsdf)
            f0 = dielectric_f0(eta)
            r = 2.0 * f0 / (1.0 + f0) if t == "thindielectric" else f0
            spec = self.constant(bsdf, "specular_reflectance", 1.0, params, where, notes)
            trans = self.constant(bsdf, "specular_transmittance", 1.0, params, where, notes)
            entry["kd"] = 0.0
            entry["ks"] = _colour(_clamp01([_tidy(r * s) for s in spec], "ks", notes))
            entry["shininess"] = self.lobe(bsdf, params, where, notes)
            entry["transmission"] = _tidy(min(1.0, max(0.0, (1.0 - r) * float(np.mean(trans)))))
            entry["ior"] = float(eta)
            if max(trans) - min(trans) > 0:
                grey = _f32(float(np.mean(trans)))
                self.approximation(
                    bsdf,
                    f"a coloured specular_transmittance {_fmt(trans)} (the project's kt is one "
                    "number)",
                    f"every render, R3 included, takes its mean {grey:.4g}",
                    notes,
                    override={"specular_transmittance": {"type": "rgb", "value": [grey] * 3}},
                )
            notes.append(
                "Phong's transparency (kt = 1 - R) stands for Fresnel-weighted refraction"
                if t != "thindielectric"
                else "a thin sheet: R = 2 F0 / (1 + F0), kt = 1 - R, no refraction"
            )
            return entry
        if t == "principled":
            return self.principled(bsdf, params, key, notes)
        raise bsdf.error(
            f"unsupported bsdf plugin {t!r}, expected one of {', '.join(BSDF_PLUGINS)}"
        )

    def eta(self, bsdf: Node) -> float:
        """int_ior / ext_ior, Mitsuba's defaults and named IORs included
        (an IOR given any other way: the ratio Mitsuba's plugin holds)."""
        if any(bsdf.kind(n) not in (None, "float", "string") for n in ("int_ior", "ext_ior")):
            return _f32(float(self.params(bsdf)["eta"][0]))
        int_default, ext_default = _DEFAULT_IOR[bsdf.type]
        return _tidy(
            self.ior(bsdf, "int_ior", int_default) / self.ior(bsdf, "ext_ior", ext_default)
        )

    def lobe(self, bsdf: Node, params: dict, where: str, notes: list) -> float:
        """Shininess n of a BSDF's specular lobe: smooth, or from its alpha."""
        if not bsdf.type.startswith("rough"):
            notes.append(f"a smooth (delta) lobe: n = {SMOOTH_SHININESS:g}, a mirror-like lobe")
            return SMOOTH_SHININESS
        if bsdf.has("alpha_u") or bsdf.has("alpha_v"):
            au = self.scalar(bsdf, "alpha_u", 0.1, params, where, notes)
            av = self.scalar(bsdf, "alpha_v", 0.1, params, where, notes)
            alpha = math.sqrt(au * av)
            if au != av:
                notes.append(
                    f"anisotropic alpha_u {au:.4g}, alpha_v {av:.4g}: Phong's lobe is "
                    f"isotropic, alpha = sqrt(alpha_u alpha_v) = {alpha:.4g}"
                )
        else:
            alpha = self.scalar(bsdf, "alpha", 0.1, params, where, notes)
        dist = bsdf.get("distribution", "beckmann")
        n = _tidy(shininess_from_alpha(alpha))
        notes.append(
            f"{dist} alpha {alpha:.4g} -> n = 2 / alpha^2 - 2 = {n:.4g}"
            + (" (capped)" if n == SMOOTH_SHININESS and alpha > 0 else "")
            + (" (alpha >= 1: n = 0)" if alpha >= 1 else "")
        )
        return n

    def principled(self, bsdf: Node, params: dict, key: str, notes: list) -> dict:
        where = f"materials.{key}"
        metallic = self.scalar(bsdf, "metallic", 0.0, params, where, notes)
        spec_trans = self.scalar(bsdf, "spec_trans", 0.0, params, where, notes)
        roughness = self.scalar(bsdf, "roughness", 0.5, params, where, notes)
        if bsdf.has("eta"):
            eta = self.scalar(bsdf, "eta", 1.5, params, where, notes)
        else:
            specular = self.scalar(bsdf, "specular", 0.5, params, where, notes)
            eta = 2.0 / (1.0 - math.sqrt(0.08 * specular)) - 1.0
        f0 = dielectric_f0(eta)
        scale = (1.0 - metallic) * (1.0 - spec_trans)
        kind, _ = self.colour(bsdf, "base_color", 0.5, params)
        if kind == "texture" and scale == 1.0 and metallic == 0.0:
            kd = self.kd(bsdf, "base_color", 0.5, params, key, notes)
            base_mean = None
        else:
            base_mean = self.constant(bsdf, "base_color", 0.5, params, where, notes)
            kd = _colour(_clamp01([scale * c for c in base_mean], "kd", notes))
        base_for_ks = base_mean if base_mean is not None else (0.0, 0.0, 0.0)
        ks = [_tidy((1.0 - metallic) * f0 + metallic * c) for c in base_for_ks]
        alpha = max(0.001, roughness * roughness)
        n = _tidy(shininess_from_alpha(alpha))
        entry = {"kd": kd, "ks": _colour(_clamp01(ks, "ks", notes)), "shininess": n}
        kt = (1.0 - metallic) * spec_trans
        if kt > 0:
            entry["transmission"] = _tidy(min(1.0, kt))
            entry["ior"] = _tidy(eta)
        notes.append(
            f"Disney's lobes as one Phong lobe: F0 {f0:.3g}, roughness {roughness:.4g} "
            f"-> alpha = roughness^2 = {alpha:.4g} -> n = {n:.4g}"
        )
        for name in ("sheen", "clearcoat", "spec_tint", "anisotropic"):
            if bsdf.has(name) and self.scalar(bsdf, name, 0.0, params, where, [], shared=False):
                notes.append(f"{name} has no Phong counterpart (physical keeps it)")
        return entry

    def kd(self, bsdf: Node, name: str, default, params: dict, key: str, notes: list):
        """The diffuse colour: a constant, or a bitmap / checkerboard kd texture
        with the file's settings (:data:`BITMAP_SETTINGS`), which every render
        then evaluates alike (:func:`compare.scene.assets.texture_plugin`)."""
        kind, value = self.colour(bsdf, name, default, params)
        if kind == "rgb":
            rgb = self.albedo(bsdf, name, value, notes)
            if rgb == tuple(value):  # not clamped: R3 keeps the file's spectrum
                spectrum = self.spectrum(bsdf, name, "reflectance", rgb, notes)
                if spectrum is not None:
                    return spectrum
            return _colour(rgb)
        tex = value
        where = self.field(f"materials.{key}.kd", tex)
        tex_notes: list = []
        if tex.type == "bitmap":
            f = self.doc.resolve_file(tex, tex.get("filename", ""), "texture")
            self.add_file(f.shown)
            out = {"texture": "bitmap", "filename": f.relative}
            settings = []
            for prop in tex.properties:
                if prop in ("wrap_mode", "filter_type"):
                    out[prop] = str(tex.get(prop))
                    settings.append(f"{prop} {out[prop]}")
                elif prop not in BITMAP_SETTINGS and tex.get(prop) != _BITMAP_DEFAULTS.get(prop):
                    self.approximation(
                        tex,
                        f"{prop} {tex.get(prop)!r} (the project's kd texture holds "
                        f"{', '.join(BITMAP_SETTINGS)} only)",
                        f"every render, R3 included, uses Mitsuba's default "
                        f"{prop} {_BITMAP_DEFAULTS.get(prop)!r}",
                        tex_notes,
                        override={prop: _DROP},
                    )
            became = f"{where}: bitmap {f.relative!r}" + "".join(f", {t}" for t in settings)
        elif tex.type == "checkerboard":
            tparams = self.params(tex)
            c0 = _clamp01(
                self.constant(tex, "color0", 0.4, tparams, where, tex_notes), "color0", tex_notes
            )
            c1 = _clamp01(
                self.constant(tex, "color1", 0.2, tparams, where, tex_notes), "color1", tex_notes
            )
            out = {"texture": "checkerboard", "color0": _colour(c0), "color1": _colour(c1)}
            became = f"{where}: checkerboard {_fmt(c0)} / {_fmt(c1)}"
        else:
            raw_mean = self.texture_mean(tex)
            mean = tuple(min(1.0, max(0.0, v)) for v in raw_mean)
            self.approximation(
                bsdf,
                f"{name} is a {tex.type} texture (the project's kd textures are bitmap "
                "and checkerboard)",
                f"every render, R3 included, takes its mean {_fmt(mean)}"
                + ("" if mean == raw_mean else f" (clamped to [0, 1] from {_fmt(raw_mean)})"),
                notes,
                override={name: {"type": "rgb", "value": list(mean)}},
            )
            self.texture_row(
                tex, f"{where}: mean {_fmt(mean)}", [f"{name}: its mean stands for it"]
            )
            return _colour(mean)
        if "to_uv" in tex.properties:
            out["to_uv"] = _uv_matrix(tex.get("to_uv"))
        self.texture_row(tex, became, tex_notes)
        return out

    # -- camera and render settings ---------------------------------------
    def camera(self, sensors: list) -> tuple[dict, dict]:
        if not sensors:
            raise self.doc.root.error("no <sensor>: the project needs a perspective camera")
        for extra in sensors[1:]:
            self.row(extra, "-", ["only the first sensor is used"], "dropped")
        sensor = sensors[0]
        if sensor.type not in SENSOR_PLUGINS:
            raise sensor.error(
                f"unsupported sensor plugin {sensor.type!r}, expected one of "
                f"{', '.join(SENSOR_PLUGINS)}"
            )
        self.load(sensor)
        notes: list = []
        films = sensor.children_of("film")
        film = films[0] if films else None
        width = int(film.get("width", 768)) if film is not None else 768
        height = int(film.get("height", 576)) if film is not None else 576
        aspect = width / height
        m = sensor.get("to_world", _IDENTITY)
        lin = m[:3, :3]
        if not np.allclose(lin.T @ lin, np.eye(3), atol=1e-3):
            raise sensor.error(
                "its to_world has a scale or shear (Mitsuba refuses scale factors "
                "in the camera-to-world transformation)"
            )
        if np.linalg.det(lin) < 0:
            self.approximation(
                sensor,
                "a mirrored to_world (det < 0)",
                "every render uses the same camera unmirrored: the image is flipped left "
                "to right (the project's look-at camera is not mirrored)",
                notes,
            )
        origin = m[:3, 3]
        forward, up = m[:3, 2], m[:3, 1]
        if sensor.has("fov") and sensor.has("focal_length"):
            raise sensor.error("give either fov or focal_length, not both (Mitsuba's rule)")
        if sensor.has("fov"):
            fov = float(sensor.get("fov"))
            axis = str(sensor.get("fov_axis", "x")).lower()
            given = f"fov {fov:g} along {axis}"
        else:
            raw = str(sensor.get("focal_length", "50mm"))
            text = raw[:-2] if raw.endswith("mm") else raw
            try:
                focal = float(text)
            except ValueError:
                raise sensor.error(f"focal_length {raw!r} is not of the form <x>mm") from None
            if not focal > 0:
                raise sensor.error(f"focal_length {raw!r} must be positive")
            fov, axis = _focal_fov(focal), "diagonal"
            given = f"focal length {focal:g} mm (diagonal fov {fov:.6g})"
        try:
            x_fov = mitsuba_x_fov(fov, axis, aspect)
        except ValueError as exc:
            raise sensor.error(str(exc)) from None
        if not 0.0 < x_fov < 180.0:
            raise sensor.error(f"horizontal field of view {x_fov:.6g} outside (0, 180)")
        if axis == "smaller":
            axis = "y" if aspect > 1 else "x"
        elif axis == "larger":
            axis = "x" if aspect > 1 else "y"
        if axis not in ("x", "y"):
            fov, axis = x_fov, "x"
        if sensor.type == "thinlens":
            self.approximation(
                sensor,
                "a thin lens (depth of field)",
                "every render uses a pinhole camera of the same field of view: no depth of field",
                notes,
            )
        for name, default in (
            ("near_clip", 0.01),
            ("far_clip", 10000.0),
            ("principal_point_offset_x", 0.0),
            ("principal_point_offset_y", 0.0),
        ):
            if sensor.has(name) and float(sensor.get(name)) != default:
                if name.startswith("principal"):
                    self.approximation(
                        sensor,
                        f"{name} {sensor.get(name)} (an off-centre projection)",
                        f"every render uses {default:g}: the image is centred on the view axis",
                        notes,
                    )
                else:  # only what lies nearer than near_clip or beyond far_clip differs
                    notes.append(
                        f"{name} {sensor.get(name)} dropped (the project uses {default:g})"
                    )
        self.field("camera", sensor)
        for name in ("width", "height"):
            self.field(f"camera.{name}", film if film is not None else sensor)
        camera = {
            "origin": [float(x) for x in origin],
            "target": [float(x) for x in origin + forward],
            "up": [float(x) for x in up],
            "fov": float(fov),
            "fov_axis": axis,
            "width": width,
            "height": height,
        }
        self.row(
            sensor,
            f"camera: origin {_fmt(origin)}, looking along {_fmt(forward)}, "
            f"fov {fov:.6g} ({axis}) from {given}",
            notes,
        )
        render = self.film_and_sampler(sensor, film, width, height)
        return camera, render

    def film_and_sampler(self, sensor: Node, film: Node | None, width: int, height: int) -> dict:
        render: dict = {}
        if film is None:
            notes = []
            self.approximation(
                sensor,
                "no <film>: Mitsuba's default hdrfilm and its gaussian reconstruction filter",
                _BOX_FILTER,
                notes,
            )
            self.row(sensor, "camera: 768 x 576 (Mitsuba's default hdrfilm)", notes)
        else:
            notes = []
            if film.type != "hdrfilm":
                self.approximation(
                    film,
                    f"a {film.type} film",
                    "every render develops linear Rec.709 RGB (an hdrfilm)",
                    notes,
                )
            crop = [
                n
                for n in ("crop_offset_x", "crop_offset_y", "crop_width", "crop_height")
                if film.has(n)
            ]
            if crop:
                notes.append(f"crop window ({', '.join(crop)}) dropped: the full frame is rendered")
            self.row(film, f"camera.width {width}, camera.height {height}", notes)
            filters = film.children_of("rfilter")
            if not filters:
                notes = []
                self.approximation(
                    film,
                    "no <rfilter>: Mitsuba's default gaussian reconstruction filter",
                    _BOX_FILTER,
                    notes,
                )
                self.row(film, "box filter", notes)
            for rf in filters:
                notes = []
                if rf.type != "box":
                    self.approximation(rf, f"a {rf.type} reconstruction filter", _BOX_FILTER, notes)
                self.row(rf, "box filter", notes)
        samplers = sensor.children_of("sampler")
        if samplers:
            sampler = samplers[0]
            spp = int(sampler.get("sample_count", 4))
            seed = int(sampler.get("seed", 0))
            if not 1 <= spp <= UINT32_MAX:
                raise sampler.error(f"sample_count {spp} outside [1, 2^32 - 1]")
            if not 0 <= seed <= UINT32_MAX:
                raise sampler.error(f"seed {seed} outside [0, 2^32 - 1]")
            notes = (
                []
                if sampler.type == "independent"
                else [
                    f"a {sampler.type} sampler becomes the project's independent sampler: the same "
                    "mean, other noise"
                ]
            )
            self.row(sampler, f"render.spp {spp}, render.seed {seed}", notes)
        else:
            spp, seed = 4, 0
            self.row(
                sensor,
                "render.spp 4, render.seed 0",
                ["no <sampler>: Mitsuba's default independent sampler with 4 samples"],
                "exact",
            )
        render["spp"], render["seed"] = spp, seed
        for name in ("spp", "seed"):
            self.field(f"render.{name}", samplers[0] if samplers else sensor)
        return render

    def integrator(self, integrators: list, render: dict):
        if not integrators:
            render["max_depth"] = MAX_DEPTH_CAP
            self.field("render.max_depth", self.doc.root)
            self.row(
                self.doc.root,
                f"render.max_depth {MAX_DEPTH_CAP}",
                [
                    f"no <integrator>: Mitsuba's default path tracer has unlimited depth, capped "
                    f"at {MAX_DEPTH_CAP}"
                ],
            )
            return
        for extra in integrators[1:]:
            self.row(extra, "-", ["only the first integrator is used"], "dropped")
        node = integrators[0]
        notes = []
        outer = node
        while node.type not in ("path", "direct") and node.children_of("integrator"):
            notes.append(f"the {node.type} integrator around it is dropped")
            node = node.children_of("integrator")[0]
        self.load(outer)
        depth = int(node.get("max_depth", -1))
        if node.type == "direct":
            notes.append(
                "direct lighting only in Mitsuba; the project's rungs trace full paths "
                "(R2, R3) with max_depth 2 being direct light"
            )
            depth = 2
        elif node.type in SAME_ESTIMAND_INTEGRATORS and node.type != "path":
            notes.append(
                f"a {node.type} integrator: the project's references use path (the same "
                "expected image, other noise)"
            )
        elif node.type != "path":
            self.approximation(
                node,
                f"a {node.type} integrator",
                "every render with full paths uses the path tracer with its max_depth "
                f"(other integrators than {', '.join(SAME_ESTIMAND_INTEGRATORS)} may render "
                "another image)",
                notes,
            )
        if depth < 0:
            depth = MAX_DEPTH_CAP
            notes.append(f"unlimited max_depth (-1) capped at {MAX_DEPTH_CAP}")
        elif depth == 0:
            depth = 1
            notes.append("max_depth 0 (nothing rendered) raised to 1, the project's least")
        depth = min(depth, INT32_MAX)
        if int(node.get("rr_depth", 5)) != 5:
            notes.append(
                f"rr_depth {node.get('rr_depth')}: the project starts Russian roulette at 5"
            )
        if node.get("hide_emitters", False):
            self.approximation(
                node,
                "hide_emitters (emitters seen directly are black)",
                "every render shows the emitters the camera sees",
                notes,
            )
        render["max_depth"] = depth
        self.field("render.max_depth", outer)
        self.row(outer, f"render.max_depth {depth}", notes)

    # -- shapes ------------------------------------------------------------
    def shape(self, node: Node):
        if node.type not in SHAPE_PLUGINS:
            raise node.error(
                f"unsupported shape plugin {node.type!r}, expected one of "
                f"{', '.join(SHAPE_PLUGINS)}"
            )
        emitters = node.children_of("emitter")
        bsdfs = node.children_of("bsdf")
        if len(emitters) > 1:
            raise node.error("a shape can hold only one emitter (Mitsuba's rule)")
        if len(bsdfs) > 1:
            raise node.error("a shape can hold only one BSDF (Mitsuba's rule)")
        for _, child, _ in node.objects():
            if child.tag not in ("emitter", "bsdf"):
                self.row(
                    child,
                    "-",
                    [f"a <{child.tag}> on a shape (participating media, ...) is not modelled"],
                    "dropped",
                )
        emitter = emitters[0] if emitters else None
        if emitter is not None and emitter.type != "area":
            raise emitter.error(
                f"unsupported emitter plugin {emitter.type!r} on a shape, expected 'area'"
            )
        notes: list = []
        geometry = self.geometry(node, emitting=emitter is not None, notes=notes)
        if emitter is None:
            key = self.material(bsdfs[0], hint=node.id) if bsdfs else self.default_material()
            self.shapes.append({**geometry, "material": key})
            self.field(f"shapes[{len(self.shapes) - 1}]", node)
            where = f"shapes[{len(self.shapes) - 1}]"
            extra = "" if bsdfs else " (no <bsdf>: Mitsuba's default diffuse 0.5)"
            self.row(node, f"{where}: {geometry['type']}, material {key!r}{extra}", notes)
            return
        self.load(emitter)
        emitter_notes: list = []
        radiance = self.emission(emitter, "radiance", emitter_notes)
        self.lights.append(
            {
                "type": "area",
                "radiance": self.emission_value(emitter, "radiance", radiance, emitter_notes),
                "shape": geometry,
            }
        )
        self.field(f"lights[{len(self.lights) - 1}]", emitter)
        self.field(f"lights[{len(self.lights) - 1}].shape", node)
        where = f"lights[{len(self.lights) - 1}]"
        self.row(
            emitter,
            f"{where}.radiance {_fmt(radiance)}{_spectral(emitter, 'radiance')}",
            emitter_notes,
        )
        shape_notes = notes
        if bsdfs:
            self.emitter_bsdfs.append(bsdfs[0])
            if self.reflects(bsdfs[0]):
                self.approximation(
                    node,
                    f"an area light whose surface also reflects light ({bsdfs[0].describe()})",
                    "every render, R3 included, makes the light's surface black, only "
                    "emitting (the project's area lights)",
                    shape_notes,
                )
            else:
                shape_notes.append(f"its black {bsdfs[0].describe()}: the project's area light")
        else:
            self.approximation(
                node,
                "an area light without a <bsdf>, whose surface also reflects light "
                "(Mitsuba's default diffuse 0.5)",
                "every render, R3 included, makes the light's surface black, only "
                "emitting (the project's area lights)",
                shape_notes,
            )
        self.row(node, f"{where}: area light, {geometry['type']}", shape_notes)

    def validate(self, document: dict):
        """The scene format's own checks (:func:`compare.scene.load.parse_scene`)
        on the document, each problem told at the XML element its field came
        from (:attr:`fields`), one line per element: a value the reader and
        the rules above let through (a light brighter than the moments can
        carry, a zero scale that leaves a sphere no radius) is refused in the
        file's words. The folder rule is the reader's (with ``allow_outside``):
        the check reads the document's files by their absolute names."""
        folder = self.doc.folder

        def absolute(value, key=None):
            if isinstance(value, dict):
                return {k: absolute(v, k) for k, v in value.items()}
            if isinstance(value, list):
                return [absolute(v) for v in value]
            if key == "filename" and isinstance(value, str):
                return str(folder / value)
            return value

        try:
            parse_scene(absolute(document), path=None, meshes=self.meshes)
        except SceneError as exc:
            raise self.located(exc.problems) from None

    def located(self, problems: list) -> "ImportedDocumentError":
        """``problems`` of the scene format (``FIELD: message``) as one line per
        XML element (the first problem, and how many more it has)."""
        by_node: dict = {}
        for problem in problems:
            match = _FIELD_PROBLEM.match(problem)
            field, message = (match.group(1), match.group(2)) if match else ("", problem)
            prefix = max(
                (
                    p
                    for p in self.fields
                    if field == p or field.startswith(p + ".") or field.startswith(p + "[")
                ),
                key=len,
                default=None,
            )
            node = self.fields[prefix] if prefix is not None else self.doc.root
            by_node.setdefault(id(node), (node, []))[1].append((field, message))
        lines = []
        for node, found in by_node.values():
            field, message = found[0]
            more = f"; and {len(found) - 1} more" if len(found) > 1 else ""
            imported = f" (the imported {field})" if field else ""
            lines.append((node, f"{message}{imported}{more}"))
        return ImportedDocumentError(self.doc.path, lines)

    def attached_emitters(self, top: list) -> set:
        """``id()`` of every emitter a top-level shape holds, nested or by
        ``<ref>`` (an area emitter declared at the top level with an ``id``, as
        Mitsuba's data repository's Cornell box has it); one held by two
        shapes is refused, as Mitsuba refuses it."""
        holders: dict = {}
        for node in top:
            if node.tag != "shape":
                continue
            for _, child, _ in node.objects():
                if child.tag == "emitter":
                    holders.setdefault(id(child), (child, []))[1].append(node)
        for emitter, shapes in holders.values():
            if len(shapes) > 1:
                raise emitter.error(
                    "an emitter can be attached to one shape only (Mitsuba refuses an "
                    "endpoint attached to several shapes), found in "
                    + " and ".join(s.source() for s in shapes[:2])
                    + (f" and {len(shapes) - 2} more" if len(shapes) > 2 else "")
                )
        return set(holders)

    def reflects(self, bsdf: Node) -> bool:
        """Whether a BSDF reflects any light: anything but a ``diffuse`` (or a
        ``twosided`` of them) of reflectance 0."""
        inner = bsdf.children_of("bsdf") if bsdf.type == "twosided" else [bsdf]
        for b in inner or [bsdf]:
            if b.type != "diffuse":
                return True
            kind, value = self.colour(b, "reflectance", 0.5, self.params(b))
            if kind != "rgb" or any(v != 0.0 for v in value):
                return True
        return False

    def geometry(self, node: Node, *, emitting: bool, notes: list) -> dict:
        """The document's shape (no material) for a Mitsuba shape node."""
        for slot, child, _ in node.objects():
            if child.tag == "medium":  # interior / exterior: the project models no media
                self.approximation(
                    child,
                    f"a participating medium ({slot or 'interior'}, {child.type})",
                    "every render, R3 included, renders the shape without it (a clear "
                    "interior; the project models no media)",
                    notes,
                )
        t = node.type
        m = node.get("to_world", _IDENTITY)
        flip = bool(node.get("flip_normals", False))
        det = float(np.linalg.det(m[:3, :3]))
        if t in _MESH_PLUGINS:
            self.check_mesh_indices(node)
            return self.mesh(node, flip)
        self.load(node, skip=("bsdf", "emitter", "medium"))
        if t == "rectangle" or t == "disk":
            out = (
                {"type": "rectangle", "size": 2.0}
                if t == "rectangle"
                else {"type": "disk", "radius": 1.0}
            )
            if emitting:
                if t == "disk" and det < 0:
                    # Mitsuba's disk normal follows the normal transform; the project's
                    # (and Mitsuba's rectangle) the cross product: agree again.
                    m = m @ np.diag([1.0, -1.0, 1.0, 1.0])
                if flip:
                    # turned over: a half turn about its x axis, the same surface
                    m = m @ np.diag([1.0, -1.0, -1.0, 1.0])
            steps = _matrix_steps(m)
            if steps:
                out["transform"] = steps
            return out
        if t == "cube":
            if emitting and (flip or det < 0):
                return self.mesh(node, flip)
            out = {"type": "cube", "size": 2.0}
            if _matrix_steps(m):
                out["transform"] = _matrix_steps(m)
            return out
        if t == "cylinder":
            out = {
                "type": "cylinder",
                "radius": float(node.get("radius", 1.0)),
                "p0": [float(x) for x in node.get("p0", (0.0, 0.0, 0.0))],
                "p1": [float(x) for x in node.get("p1", (0.0, 0.0, 1.0))],
            }
            if _matrix_steps(m):
                out["transform"] = _matrix_steps(m)
            if emitting and flip:
                self.approximation(
                    node,
                    "flip_normals on a cylinder light (Mitsuba's emits inward)",
                    "every render, R3 included, emits outward (the project's cylinder lights)",
                    notes,
                )
            return out
        # sphere
        center = np.asarray(node.get("center", (0.0, 0.0, 0.0)), dtype=float)
        radius = float(node.get("radius", 1.0))
        lin = m[:3, :3]
        gram = lin.T @ lin
        s2 = float(np.trace(gram) / 3.0)
        similar = np.allclose(gram, s2 * np.eye(3), rtol=0, atol=1e-9 * max(s2, 1e-300))
        if similar and det > 0:
            out = {"type": "sphere", "center": [float(x) for x in center], "radius": radius}
            if _matrix_steps(m):
                out["transform"] = _matrix_steps(m)
            inward = flip
        else:
            world = m @ np.block([[np.eye(3) * radius, center[:, None]], [np.zeros((1, 3)), 1.0]])
            u, sigma, vt = np.linalg.svd(world[:3, :3])
            stretch = vt.T @ np.diag(sigma) @ vt  # polar decomposition A = Q S
            out = {
                "type": "sphere",
                "center": [float(x) for x in world[:3, 3]],
                "radius": float(stretch[0, 0]),
            }
            if not similar:
                notes.append(
                    "to_world has a non-uniform scale or shear: Mitsuba warns and renders "
                    f"a sphere of radius {stretch[0, 0]:.4g} (its first scale factor); "
                    "imported as that sphere"
                )
            inward = flip != (det < 0)
        if emitting and inward:
            self.approximation(
                node,
                "a sphere light that emits inward (flip_normals or a mirrored to_world)",
                "every render, R3 included, emits outward (the project's sphere lights)",
                notes,
            )
        return out

    def check_mesh_indices(self, node: Node):
        """Refuse face indices past the vertices before Mitsuba's PLY and
        serialized loaders read them (they do not check, and may crash)."""
        if node.type == "obj":
            return
        f = self.doc.resolve_file(node, node.get("filename", ""), "mesh file")
        shown = f.shown
        try:
            if node.type == "ply":
                positions, _, indices, _ = read_ply(f.path.read_bytes())
                vertices = len(positions)
            else:
                vertices, indices = _serialized_faces(f.path, int(node.get("shape_index", 0)))
        except (ValueError, OSError, struct.error, zlib.error) as exc:
            raise node.error(f"mesh file {shown!r} cannot be read: {exc}") from None
        if indices.size and (int(indices.max()) >= vertices or int(indices.min()) < 0):
            bad = int(indices.max()) if int(indices.max()) >= vertices else int(indices.min())
            raise node.error(
                f"mesh file {shown!r} has face index {bad}, expected indices from 0 "
                f"to {vertices - 1} (its {vertices} vertices)"
            )

    def mesh(self, node: Node, flip: bool) -> dict:
        """A mesh shape: loaded by Mitsuba in world space, into ``meshes``."""
        shown = (
            self.doc.resolve_file(node, node.get("filename", ""), "mesh file").shown
            if node.type in _MESH_PLUGINS
            else node.describe()
        )
        try:
            shape = self.load(node, skip=("bsdf", "emitter", "medium"))
        except SceneError as exc:
            text = str(exc)
            for what in ("position", "normal"):
                if f"invalid vertex {what} data" in text:
                    raise node.error(
                        f"mesh file {shown!r} has non-finite vertex {what}s (NaN or inf)"
                    ) from None
            if shown not in text and Path(shown).name not in text:
                raise node.error(f"mesh file {shown!r}: {text.split(': ', 2)[-1]}") from None
            raise
        params = self.mi.traverse(shape)
        positions = np.asarray(params["vertex_positions"], dtype=np.float32).reshape(-1, 3)
        faces = np.asarray(params["faces"], dtype=np.uint32).reshape(-1, 3)
        normals = (
            np.asarray(params["vertex_normals"], dtype=np.float32).reshape(-1, 3)
            if shape.has_vertex_normals()
            else None
        )
        uvs = (
            np.asarray(params["vertex_texcoords"], dtype=np.float32).reshape(-1, 2)
            if shape.has_vertex_texcoords()
            else None
        )
        if faces.shape[0] == 0 or positions.shape[0] == 0:
            raise node.error(f"mesh file {shown!r} has no triangles")
        if not np.isfinite(positions).all():
            raise node.error(f"mesh file {shown!r} has non-finite vertex positions (NaN or inf)")
        if int(faces.max()) >= positions.shape[0]:
            raise node.error(
                f"mesh file {shown!r} has face indices past its {positions.shape[0]} vertices"
            )
        if normals is not None:
            if not np.isfinite(normals).all():
                raise node.error(f"mesh file {shown!r} has non-finite vertex normals (NaN or inf)")
            length = np.linalg.norm(normals, axis=1, keepdims=True)
            normals = np.where(length > 0, normals / np.where(length > 0, length, 1), normals)
            normals = normals.astype(np.float32)
        if flip:
            faces = faces[:, [0, 2, 1]]
            if normals is not None:
                normals = -normals
        stem = Path(str(node.get("filename", node.type))).stem
        if node.type == "serialized" and node.has("shape_index"):
            stem = f"{stem}_{int(node.get('shape_index'))}"
        taken = {Path(k).stem for k in self.meshes}
        key = self.unique(_key(node.id or stem), taken)
        file = f"meshes/{key}.ply"
        self.meshes[file] = MeshArrays(
            np.ascontiguousarray(positions),
            np.ascontiguousarray(faces),
            None if normals is None else np.ascontiguousarray(normals),
            None if uvs is None else np.ascontiguousarray(uvs),
        )
        return {"type": "mesh", "file": file, "face_normals": normals is None}

    # -- spectra -------------------------------------------------------------
    def spectrum(self, node: Node, name: str, role: str, rgb, notes: list):
        """The scene file's spectrum table of property ``name`` of ``node`` where
        the file gives it as a ``<spectrum>`` (wavelength:value pairs, one
        value or an ``.spd`` file; :func:`compare.scene.spectra.mitsuba_xml_spectrum`),
        with ``rgb`` (Mitsuba's RGB of it, read from the loaded plugin) as the
        RGB the RGB renders use, so that R0-R3 render what ``llvm_ad_rgb``
        renders from the file and R4 what ``llvm_ad_spectral`` renders. None
        for any other property, and for a spectrum the scene format cannot
        hold (a note says why: it stays Mitsuba's RGB, in R4 too)."""
        prop = node.properties.get(name)
        if prop is None or prop.kind != "spectrum":
            return None
        v = prop.value
        is_file = not isinstance(v, (float, tuple))
        try:
            return mitsuba_xml_spectrum(
                None if is_file else v, role, rgb, path=v.path if is_file else None
            )
        except SpectrumError as exc:
            notes.append(
                f"{name}: its spectrum stays Mitsuba's RGB {_fmt(rgb)} in every render, "
                f"rung R4 included ({exc})"
            )
            return None

    def emission_value(self, node: Node, name: str, rgb, notes: list):
        """A light's colour for the document: the file's spectrum (:meth:`spectrum`,
        with Mitsuba's RGB of it) or the RGB."""
        spectrum = self.spectrum(node, name, "emission", rgb, notes)
        return spectrum if spectrum is not None else _colour(rgb)

    # -- emitters ----------------------------------------------------------
    def emission(self, node: Node, name: str, notes: list) -> tuple:
        """An emitter's radiance / intensity / irradiance as RGB (Mitsuba's default 1)."""
        params = self.params(node)
        kind, value = self.colour(node, name, 1.0, params)
        if kind == "texture":
            mean = self.texture_mean(value)
            self.approximation(
                node,
                f"{name} is a {value.type} texture",
                f"every render, R3 included, emits its mean {_fmt(mean)} uniformly (the "
                "project's lights are uniform)",
                notes,
            )
            self.texture_row(
                value,
                f"{name} mean {_fmt(mean)}",
                ["the project's lights are uniform: the mean stands for it"],
            )
            value = mean
        return _nonneg(value, name, notes)

    def emitter(self, node: Node):
        t = node.type
        if t not in EMITTER_PLUGINS:
            raise node.error(
                f"unsupported emitter plugin {t!r}, expected one of {', '.join(EMITTER_PLUGINS)}"
            )
        self.load(node)
        notes: list = []
        index = len(self.lights)
        m = node.get("to_world", _IDENTITY)
        if t == "point":
            if node.has("position") and node.has("to_world"):
                raise node.error("give either position or to_world, not both (Mitsuba's rule)")
            position = np.asarray(node.get("position"), float) if node.has("position") else m[:3, 3]
            intensity = self.emission(node, "intensity", notes)
            light = {
                "type": "point",
                "position": [float(x) for x in position],
                "intensity": self.emission_value(node, "intensity", intensity, notes),
            }
            became = (
                f"lights[{index}]: point at {_fmt(position)}, intensity {_fmt(intensity)}"
                + _spectral(node, "intensity")
            )
        elif t == "directional":
            if node.has("direction") and node.has("to_world"):
                raise node.error("give either direction or to_world, not both (Mitsuba's rule)")
            d = np.asarray(node.get("direction"), float) if node.has("direction") else m[:3, 2]
            if not np.linalg.norm(d) > 0:
                raise node.error("its direction is zero")
            irradiance = self.emission(node, "irradiance", notes)
            light = {
                "type": "directional",
                "direction": [float(x) for x in d / np.linalg.norm(d)],
                "irradiance": self.emission_value(node, "irradiance", irradiance, notes),
            }
            became = (
                f"lights[{index}]: directional along {_fmt(d / np.linalg.norm(d))}, "
                f"irradiance {_fmt(irradiance)}" + _spectral(node, "irradiance")
            )
        elif t == "spot":
            position, axis = m[:3, 3], m[:3, 2]
            if not np.linalg.norm(axis) > 0:
                raise node.error("its to_world maps +z to zero: no spot axis")
            intensity = self.emission(node, "intensity", notes)
            cutoff = float(node.get("cutoff_angle", 20.0))
            beam = float(node.get("beam_width", cutoff * 3.0 / 4.0))
            if node.has("texture"):
                self.approximation(
                    node,
                    "a projected texture",
                    "every render, R3 included, drops it: the spot's intensity is uniform",
                    notes,
                )
            if cutoff > 90.0:
                self.approximation(
                    node,
                    f"cutoff_angle {cutoff:g} (above 90: Mitsuba's spot also lights behind it)",
                    "every render, R3 included, caps it at 90 (the project's limit)",
                    notes,
                )
                cutoff = 90.0
            if beam > cutoff:
                beam = cutoff  # Mitsuba: full intensity up to the cutoff, the same profile
            light = {
                "type": "spot",
                "position": [float(x) for x in position],
                "direction": [float(x) for x in axis / np.linalg.norm(axis)],
                "intensity": self.emission_value(node, "intensity", intensity, notes),
                "cutoff_angle": cutoff,
                "beam_width": beam,
                "falloff": "mitsuba",
            }
            became = (
                f"lights[{index}]: spot at {_fmt(position)} along "
                f"{_fmt(axis / np.linalg.norm(axis))}, intensity {_fmt(intensity)}, "
                f"cutoff {cutoff:g}, beam {beam:g}" + _spectral(node, "intensity")
            )
        elif t == "envmap":
            f = self.doc.resolve_file(node, node.get("filename", ""), "environment map")
            self.add_file(f.shown)
            rotation = m[:3, :3]
            if not (
                np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-6)
                and np.linalg.det(rotation) > 0.0
            ):
                raise node.error(
                    "its to_world is not a rotation (an environment map turns; the project "
                    "refuses a scaled or mirrored one)"
                )
            scale = float(node.get("scale", 1.0))
            if not scale > 0.0:
                raise node.error(f"scale = {scale:g}, expected a number > 0")
            matrix = np.eye(4)
            matrix[:3, :3] = rotation  # a translation does not move a map
            light = {
                "type": "envmap",
                "filename": f.relative,
                "scale": scale,
                "transform": [{"matrix": [[float(x) for x in row] for row in matrix]}],
            }
            became = (
                f"lights[{index}]: environment map {f.shown}, scale {scale:g}: the whole map "
                "in R0E-R4, its 16 median-cut lights in R0 and the Phong variants"
            )
        else:  # constant
            radiance = self.emission(node, "radiance", notes)
            light = {
                "type": "constant",
                "radiance": self.emission_value(node, "radiance", radiance, notes),
            }
            became = (
                f"lights[{index}]: constant environment, radiance {_fmt(radiance)}"
                + _spectral(node, "radiance")
            )
        self.lights.append(light)
        self.field(f"lights[{index}]", node)
        self.row(node, became, notes)

    # -- the whole scene ---------------------------------------------------
    def run(self) -> ImportResult:
        doc, root = self.doc, self.doc.root
        for file, line, name, value, used, source in doc.defaults:
            self.rows.append(
                MappingRow(
                    f"<default name='{name}' value='{value}'> ({file}:{line})",
                    f"${name} = {used!r}"
                    + ("" if source == "default" else f" (from the {source})"),
                )
            )
        for file, line, filename, shown in doc.includes:
            self.rows.append(
                MappingRow(
                    f"<include filename='{filename}'> ({file}:{line})",
                    f"the elements of {shown}, read in place",
                )
            )
        for name, value in doc.unused_params.items():
            self.rows.append(
                MappingRow(
                    f"parameter {name}={value!r}",
                    "-",
                    "dropped",
                    "no attribute of the file uses it",
                )
            )
        top: list = []
        for _, node, _ in root.objects():
            if not any(node is n for n in top):
                top.append(node)
        sensors = [n for n in top if n.tag == "sensor"]
        camera, render = self.camera(sensors)
        self.integrator([n for n in top if n.tag == "integrator"], render)
        attached = self.attached_emitters(top)
        for node in top:
            if node.tag == "shape":
                self.shape(node)
            elif node.tag == "emitter" and node.type == "area":
                if id(node) not in attached:  # Mitsuba loads the file without it
                    self.row(
                        node,
                        "-",
                        [
                            "an area emitter attached to no shape (no <ref> to it in a "
                            "<shape>): Mitsuba loads the file without it, no light"
                        ],
                        "dropped",
                    )
            elif node.tag == "emitter":
                self.emitter(node)
        dropped: set = set()
        for bsdf in self.emitter_bsdfs:
            if id(bsdf) not in self.material_of and id(bsdf) not in dropped:
                dropped.add(id(bsdf))
                self.row(
                    bsdf,
                    "-",
                    [
                        "the BSDF of an area light: the project's area lights are "
                        "black, only emitting"
                    ],
                    "dropped",
                )
        for node in top:
            if id(node) in dropped:
                continue
            if (
                node.tag in ("bsdf", "texture", "spectrum")
                and id(node) not in self.material_of
                and id(node) not in self.textures_seen
            ):
                self.row(node, "-", ["declared but used by no shape"], "dropped")
            elif node.tag in ("medium", "volume", "phase"):
                # a medium a shape holds is an approximation of that shape (geometry());
                # one declared alone reaches nothing in Mitsuba either unless a shape
                # or the sensor refers to it
                self.row(node, "-", ["participating media are not modelled"], "dropped")
            elif node.tag in ("film", "sampler", "rfilter") and not any(
                node is n for s in sensors for _, n, _ in s.objects()
            ):
                self.row(node, "-", ["not attached to the sensor"], "dropped")
        if not self.lights:
            raise root.error(
                "no emitter: the project needs at least one light (one of "
                f"{', '.join(EMITTER_PLUGINS)})"
            )
        if not self.materials:
            self.default_material()
        name = Path(doc.path).stem
        origin = f"Imported from {Path(doc.path).name} (Mitsuba 3 XML)."
        # the file's own words first (the index shows a scene's first sentence)
        description = f"{doc.comment.rstrip('.')}. {origin}" if doc.comment else origin
        document = {
            "name": name,
            "description": description,
            "camera": camera,
            "render": render,
            "materials": self.materials,
            "shapes": self.shapes,
            "lights": self.lights,
        }
        self.validate(document)
        if self.approximations and not self.approximate:
            raise ApproximationError(doc.path, self.approximations)
        return XMLImportResult(
            document=document,
            meshes=self.meshes,
            rows=tuple(self.rows),
            source=doc.path,
            format="xml",
            files=tuple(self.files),
            approximations=tuple(self.approximations),
        )


def physical_to_mitsuba(physical: dict, folder) -> dict:
    """A material's ``physical`` dict (as :func:`import_xml` writes it) as
    ``mi.load_dict`` takes it: every ``filename`` made absolute under ``folder``
    (the scene file's folder), a ``to_uv`` 3 x 3 list as ``ScalarTransform3f``,
    any other 4 x 4 list as ``ScalarTransform4f``; everything else as is."""

    def resolve(key, value):
        if isinstance(value, dict):
            return {k: resolve(k, v) for k, v in value.items()}
        if key == "filename" and isinstance(value, str):
            return str(Path(folder) / value)
        return value

    return mitsuba_dict(resolve(None, physical))


def import_xml(
    path,
    params: dict | None = None,
    *,
    allow_outside: bool = False,
    approximate: bool = False,
    memory_limit: int | None = None,
) -> XMLImportResult:
    """Import Mitsuba 3 scene XML file ``path`` (module docstring for the rules).

    ``params``: values for the file's ``$name`` parameters (strings, as on
    Mitsuba's command line; they win over its ``<default>``\\ s).
    ``allow_outside``: let includes, meshes and textures lie outside the
    scene file's folder. ``approximate``: accept the file's import
    approximations (module docstring, "Import approximations"; the command
    line's ``--approximate``), listed in the result's ``approximations``;
    without it a file with any is refused (:class:`ApproximationError`, one
    line per approximation). Returns an :class:`XMLImportResult`; raises a
    one-line :class:`~compare.scene.schema.SceneError` (``FILE:LINE:
    <element>: ...``) on the first other problem. ``memory_limit`` (bytes, the
    command line's ``--memory-limit``; default ``$LIGHTING_COMPARE_MEMORY_LIMIT``,
    else the memory available): a bitmap or mesh file whose reading would need
    more is refused before it is decoded.
    """
    doc = read_xml(path, params, allow_outside=allow_outside)
    importer = _Importer(doc, approximate)
    importer.memory_limit = memory_limit
    result = importer.run()
    given = tuple((str(k), str(v)) for k, v in (params or {}).items())
    return dataclasses.replace(result, params=given)
