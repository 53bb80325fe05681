"""Wavefront OBJ + MTL in: a project scene document, its meshes, and a mapping row per element.

:func:`import_obj` reads an OBJ file and the MTL files it names (``mtllib``)
and returns an :class:`~compare.scene.imported.ImportResult`: the scene
document (the project's scene-file dict), one :class:`MeshArrays` per
material (``meshes/<key>.ply``), and a :class:`MappingRow` for every source
element, with every approximation and drop and its reason.

Reading the OBJ
---------------
The OBJ is read by this module's own reader, vectorized over the file's bytes
with numpy (no Python loop over vertices or faces: a million triangles take
seconds). trimesh 5.2.5, the project's first choice, is not used for the
OBJ: it resolves a negative index against the file's *last* vertex instead of
the vertices read so far (wrong for every file that interleaves vertices and
faces, the reason exporters use negative indices), takes index 0 as vertex 1,
ignores a missing MTL or texture without a word, and reports a bad index as a
bare ``IndexError`` without a line. The reader follows the OBJ specification
and Mitsuba's own ``obj`` loader:

- statements ``v``, ``vt``, ``vn``, ``f``, ``usemtl``, ``mtllib``, ``g``, ``o``
  and ``s`` are read; every other statement (``l``, ``p``, curves and
  surfaces, ...) is dropped with one row per keyword;
- indices count from 1; a negative index counts back from the last ``v``
  (``vt``, ``vn``) read *before* the face, and a face may only use vertices
  defined before it (Mitsuba's loader refuses forward references too);
- a polygon of k > 3 vertices becomes the fan (v0, v_i, v_i+1), i = 1..k-2,
  as in Mitsuba's loader: exact for convex planar polygons;
- ``#`` starts a comment at the start of a line or after white space; CRLF and
  CR line ends, tabs and ``\\`` line continuations are read as written;
  messages give the line numbers of the file as written.

The meshes
----------
One :class:`MeshArrays` per material, keyed ``meshes/<key>.ply`` (``<key>``
the material's key in the document), in world space (OBJ has no transform):
``positions`` float32, ``indices`` uint32 (counter-clockwise from the front,
as the OBJ winds them), triangles in file order. Its vertices are the
distinct (v, vt, vn) triples its faces use, in the order of ``v``; vertices
are never merged by position. ``normals`` are the file's ``vn``, normalized,
when every face of the material has them; ``uvs`` are its ``vt`` in
Mitsuba's convention (u, 1 - v), the flip Mitsuba's own obj loader applies
(its ply loader does not), when every face has them. A material whose faces
have no ``vn`` gets ``face_normals = true`` (flat, as the OBJ specification
shades faces without normals) unless a smoothing group (``s 1``) is on for
any of its faces: then Mitsuba computes smooth vertex normals over the
shared vertices, and smoothing-group boundaries are not kept (a row says so).

MTL rules
---------
A material is the ``newmtl`` block of that name. The MTL specification
(Alias|Wavefront, *File Formats* 4.2, 1995, chapter 5) gives a default only for
``d`` (1.0, opaque) and ``sharpness`` (60); for a statement it gives no
default, a missing one takes tinyobjloader's (a widely used reader, whose
models are part of the corpus, ``examples/foreign/tinyobjloader``; its
``InitMaterial``): Kd 0, Ks 0, Tf 0, Ns 1, Ni 1 (:data:`MTL_DEFAULTS`), except
Ka (below). A material row is ``exact`` only where nothing
was assumed: a default that changes the image (a missing Kd, a highlight model
without Ks or Ns, a refracting model without Tf or Ni, Ka under an ambient
light) makes it ``approximated``, its note saying ``assumed:`` and naming
the value. Colours are one number (grey) or three; ``Kd xyz X Y Z`` is
converted to linear Rec.709 by the BT.709 matrix of a spectrum's RGB meaning
(:data:`compare.colorimetry.BT709_XYZ_TO_RGB`); ``Kd spectral`` is dropped
(the default is used). Coefficients outside [0, 1] are clamped (approximated).
kd + ks > 1 is kept (the loader warns). No ``physical`` override is written:
the project derives the physically based material from the Phong
coefficients.

Ka absent is ka = kd (the project's default: no ``ka`` key), not
tinyobjloader's 0: with ka = kd the ambient term Ia ka is a diffuse surface's
response to a uniform environment, the meaning the project gives ``ambient``
and ``constant`` lights (:class:`compare.scene.model.ConstantLight`), so an
overlay's environment lights the Phong side as it lights the path-traced
rungs. Ka only multiplies an ambient light: the row is ``exact`` in a scene
without one (an OBJ has none unless the overlay adds it) and ``approximated``
(assumed) in one with one.

The transmitted light (the specification's illumination models and ``d``):
every model is dissolved into what lies behind by ``d`` (d = 1 opaque; not
spectral, no thickness, no bending); illum 6 and 7 add light refracted
through the surface by Ni, weighted T = (1 - Ks) Tf per channel; other models
have no transmitted term, so their Tf is unused (nothing lost). Seen
together, colour = d (S + T It) + (1 - d) B, S the surface's own terms (Ka,
Kd, Ks), It the refracted light, B the light straight behind. The project's
material has one fraction kt with one ior, colour = (1 - kt) S' + kt X
(:class:`compare.scene.model.Material`), so:

- kt = 1 - d (1 - T), T one number: T itself when Tf and Ks are grey, else
  the luminance of the colour T (approximated: the light through is grey);
- ior: Ni (illum 6 and 7 with T > 0; Ni 1 assumed when absent); 1.0 for a
  dissolve alone (it does not bend light: only illum 6 and 7 refract); with
  both d < 1 and T > 0 the dissolved part refracts too (approximated);
- S' = S / (1 - T): kd, ka and ks are divided by 1 - T, so that
  (1 - kt) S' = d S, the weight the specification gives the surface
  (approximated where a coefficient would pass 1, or kd is a texture, or
  T = 1 with a surface that is not black).

| MTL | becomes | status |
|---|---|---|
| `newmtl NAME` | `materials.NAME`; characters outside `A-Za-z0-9_-` become `_` | exact |
| `Kd` | `kd` | exact |
| no `Kd` | kd 0 (tinyobjloader's) | approximated (assumed) |
| `Ka` | `ka` | exact |
| no `Ka` | ka = kd (the project's default, above) | exact; approximated (assumed) under an ambient, constant or envmap light |
| `Ks` | `ks` (illum 2 and up) | exact |
| no `Ks` | ks 0 | exact; approximated (assumed) where illum 2 or up is given (it asks for a highlight) |
| `Ns` | `shininess`, the exponent as written (the specification's illum 2 raises N.H to it, Blinn's form: the project's Blinn variant does the same, the classic variant raises R.V) | exact |
| no `Ns` | shininess 1 (tinyobjloader's and the project's default) | exact where ks = 0, else approximated (assumed) |
| `Ke` (non-zero) | the material's faces become `{"type": "area", "radiance": Ke, "shape": {"type": "mesh", "file": "meshes/NAME.ply"}}` in `lights`, not in `shapes` (one-sided: they emit on their counter-clockwise front); its other statements are unused | exact |
| `d` | kt = 1 - d (no Tf term), ior 1.0 (:data:`DISSOLVE_IOR`) | exact; `d -halo f` approximated: the view-dependent dissolve 1 - (N.V)(1 - f) as its face-on value f |
| `Tr` (not in the specification) | d = 1 - Tr, as tinyobjloader reads it; `d` wins where both are given | exact |
| `Tf` (`Kt`: tinyobjloader's other name for it) with illum 6 or 7 | kt and ior as above; a grey Tf with a grey Ks is exact, a coloured one's luminance | exact / approximated |
| `Tf` with another illum (or none) | nothing: that model has no transmitted term | exact (unused); approximated (assumed) with no illum, since illum 6 or 7 would use it |
| `Ni` | `ior` with refraction (above); unused otherwise (the material's row says so) | exact |
| `illum 0` | colour without lighting: approximated as kd lit by the scene's lights, ks 0 | approximated |
| `illum 1` | diffuse: kd, Ks ignored | exact |
| `illum 2` (or none) | kd, ks, shininess | exact |
| `illum 3` | as illum 2; dropped: the ray-traced mirror reflection Ks Ir (Ks of the radiance Ir seen in the mirror direction; the project's Material has no mirror coefficient) | approximated where Ks > 0 |
| `illum 4` | as illum 3, the dissolve as above; dropped: Ks Ir and the glass model's opacity that rises with the highlights | approximated where Ks > 0 |
| `illum 5` | as illum 2; dropped: the Fresnel mirror reflection Fr(N.V) Ks Ir and the Fresnel factor on the highlights | approximated where Ks > 0 |
| `illum 6` | refraction: kt, ior as above; dropped: the mirror reflection Ks Ir | approximated where Ks > 0 |
| `illum 7` | as illum 6, the Fresnel factor on the transmission being each renderer's own (R2T and R3 trace a dielectric of ior Ni, with Fresnel; the Phong side refracts without, as Whitted); dropped: Fr(N.V) Ks Ir and the Fresnel factor on the highlights | approximated where Ks > 0 |
| `illum 8`, `illum 9` | as illum 3 and 4, with the reflection map's Ks Ir dropped | approximated where Ks > 0 |
| `illum 10` | as illum 2: the shadow matte (an invisible surface that only receives shadows) is not supported | approximated |
| `map_Kd [options] FILE` | `kd = {"texture": "bitmap", "filename": FILE}`, the path relative to the OBJ's folder (FILE itself relative to the MTL's folder, `\\` read as `/`); the specification multiplies it by Kd, the project's texture has no factor | exact where Kd is 1 1 1; approximated where Kd is another colour (the texture alone) or absent (assumed Kd 1: 0 would make it black) |
| `-colorspace sRGB` / `linear` in `map_Kd` (tinyobjloader's option) | Mitsuba reads 8-bit images as sRGB, OpenEXR, HDR and PFM as linear | exact where it agrees; approximated where not (the project's bitmap has no `raw`) |
| the other `map_Kd` options (`-o`, `-s`, `-t`, `-mm`, `-clamp`, `-blendu`, `-blendv`, `-bm`, `-boost`, `-cc`, `-imfchan`, `-texres`, `-type`) | parsed with their arguments; the texture is read at the file's uv as it is | dropped; an option the specification and tinyobjloader do not know is an error (its arguments, hence the file name, are unknown) |
| `map_Ks`, `map_Ns`, `bump`, `map_Bump`, `norm`, `map_Ka`, `map_d`, `map_Ke`, `disp`, `decal`, `refl` | nothing: one row each, naming the file and what stays (ks, shininess, the mesh's unperturbed normal, ...); the project's ks, shininess, ka and opacity are one value per material and neither renderer perturbs normals | dropped |
| `sharpness`, PBR extensions (`Pr`, `Pm`, `Ps`, `Pc`, `Pcr`, `aniso`, `anisor`), unknown statements | nothing | dropped |
| `usemtl NAME` that no MTL defines | `materials.NAME`, grey: kd 0.8 (:data:`DEFAULT_KD`) | approximated |
| faces before any `usemtl` | `materials.default`, grey: kd 0.8 | approximated |
| a `mtllib` file that does not exist | nothing: its materials are grey (the row above) | dropped |

Faces with no material at all (no ``usemtl``, or one no MTL defines) keep
the grey kd 0.8 (:data:`DEFAULT_KD`), not tinyobjloader's black: nothing in
the file describes them, and a grey surface shows the geometry.

Camera, render settings, lights
-------------------------------
OBJ has none. The default framing (:func:`default_camera`): with c the centre
of the bounding box of every face (emitters included) and r half its
diagonal (the box's bounding sphere; r = 1 for a point), the camera looks at
c from c + d w, d = r / sin 20 deg so that the sphere just fits the 40 degree
vertical field of view; 320 x 240 pixels; ``render`` spp 64, max_depth 8.
The direction w is chosen by the box's *open side* (:func:`side_coverage`,
:func:`open_side`): each of the six sides of the bounding box is sampled at
the centres of a 16 x 16 grid of cells, and a sample is *covered* when some
triangle lies between the box's mid-plane and the sample (the line through
the sample along the side's axis crosses a triangle beyond the centre, on
the side's half). A side is open when less than half its samples are
covered. The camera looks in from the first open side in the order +z, -z,
+x, -x, +y, -y (so a scene open on several sides, objects on a floor, is
seen from +z as before), and from +z when no side is open (a closed object
or room, framed from outside). w is the side's outward axis raised 10 degrees
towards +y for the four horizontal sides (up +y), straight down from +y (up
-z) and straight up from -y (up +z). A Cornell box open at -z, as the
original measurements' box is, is seen from -z looking in.

If no material emits and the overlay adds no light, one default point light
(:func:`default_light`) sits near the camera: at o + (|t - o| / 4) u (o, t,
u the final camera's origin, target and unit up), with intensity
I = |p - c|^2 x 1 W/m^2 (W/sr), so that a surface at the bounding-box centre
facing it receives 1 W/m^2; a row says so.

The overlay
-----------
``<stem>.overlay.toml`` beside the OBJ (:data:`OVERLAY_SUFFIX`,
:func:`overlay_path`, :func:`read_overlay`): a small TOML the caller reads and
passes as ``overlay``. ``description`` and ``name`` replace the derived ones;
``[camera]`` and ``[render]`` keys replace the derived keys one by one (the
framing is not recomputed); ``[[lights]]`` are added after the area lights of
emissive materials (and suppress the default light); ``[materials.NAME]``
replaces the imported coefficients of the imported material NAME (keys kd,
ks, ka, shininess, transmission, ior, physical). Unknown keys and unknown
material names are errors naming the key.

Errors
------
Each a :class:`~compare.scene.schema.SceneError` naming the file (the OBJ,
the MTL, or the overlay) and the element (line and statement): a file that
is not text (a NUL or other control byte), an OBJ without faces, a vertex
that is not finite in float32 (NaN, inf, beyond 3.4e38), a face with fewer
than 3 vertices, an index 0 or one that refers to a vertex (texture
coordinate, normal) not defined before the face, a zero or non-finite
normal, a number that is not one, an ``mtllib`` or texture path outside the
OBJ's folder (unless ``allow_outside``), an MTL statement with bad values (an
``illum`` outside 0..10), a ``map_Kd`` texture that does not exist or is not
an image format Mitsuba reads, a ``map_Kd`` option that neither the
specification nor tinyobjloader knows (its arguments, and so the file name,
cannot be told apart), a scene whose faces all emit.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import warnings
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

import numpy as np

from compare.colorimetry import BT709_XYZ_TO_RGB, LUMINANCE_WEIGHTS
from compare.scene.assets import over_limit
from compare.scene.imported import ImportResult, MappingRow, MeshArrays
from compare.scene.model import DEFAULT_SHININESS
from compare.scene.schema import FLOAT32_MAX, IOR_RANGE, OUTSIDE_HINT, SceneError, load_toml

__all__ = [
    "import_obj",
    "read_obj",
    "ObjData",
    "OVERLAY_SUFFIX",
    "overlay_path",
    "read_overlay",
    "apply_overlay",
    "default_camera",
    "default_light",
    "side_coverage",
    "open_side",
    "DEFAULT_KD",
    "MTL_DEFAULTS",
    "DISSOLVE_IOR",
    "FRAMING_ELEVATION",
    "FRAMING_FOV",
    "FRAMING_GRID",
    "OPEN_COVERAGE",
    "SIDES",
    "DEFAULT_RENDER",
    "DEFAULT_IRRADIANCE",
]

#: The overlay beside ``scene.obj`` is ``scene.overlay.toml``.
OVERLAY_SUFFIX = ".overlay.toml"
#: Diffuse reflectance of faces with no material: no ``usemtl``, a ``usemtl`` that no
#: MTL defines, or a missing ``mtllib`` (grey, so that the geometry shows).
DEFAULT_KD = 0.8
#: What a ``newmtl`` block without the statement gets: the MTL specification gives no
#: default for these, so tinyobjloader's (its ``InitMaterial``); Ka is ka = kd instead
#: (module docstring, "MTL rules"). Colours are grey values.
MTL_DEFAULTS = {"Kd": 0.0, "Ks": 0.0, "Tf": 0.0, "Ns": DEFAULT_SHININESS, "Ni": 1.0}
#: The ior of a material whose transmission is a dissolve (``d``, ``Tr``) alone: the
#: specification's dissolve has no thickness and does not bend light.
DISSOLVE_IOR = 1.0
#: Default framing: elevation of the view above the horizontal side's axis and the
#: vertical fov, degrees.
FRAMING_ELEVATION = 10.0
FRAMING_FOV = 40.0
#: Samples per axis of the grid over each side of the bounding box (:func:`side_coverage`).
FRAMING_GRID = 16
#: A side is open when less than this fraction of its samples is covered.
OPEN_COVERAGE = 0.5
#: The bounding box's sides, in the order the default framing prefers an open one.
SIDES = ("+z", "-z", "+x", "-x", "+y", "-y")
DEFAULT_SIZE = (320, 240)
DEFAULT_RENDER = {"spp": 64, "max_depth": 8}
#: Irradiance (W/m^2) the default light gives a surface at the bounding-box centre facing it.
DEFAULT_IRRADIANCE = 1.0

#: Lights that the ambient term Ia ka stands for on the Phong side (Ka matters under them).
_AMBIENT_LIGHTS = ("ambient", "constant", "envmap")
_OVERLAY_KEYS = ("camera", "description", "lights", "materials", "name", "render")
_CAMERA_KEYS = ("fov", "fov_axis", "height", "origin", "target", "up", "width")
_RENDER_KEYS = ("exposure", "max_depth", "seed", "spp")
_MATERIAL_KEYS = ("ior", "ka", "kd", "ks", "physical", "shininess", "transmission")
#: Image formats Mitsuba's ``bitmap`` texture reads.
_BITMAP_SUFFIXES = (
    ".bmp",
    ".exr",
    ".hdr",
    ".jpeg",
    ".jpg",
    ".pfm",
    ".png",
    ".ppm",
    ".rgbe",
    ".tga",
)

# Statement kinds of the OBJ reader.
_OTHER, _V, _VT, _VN, _F, _USEMTL, _MTLLIB, _G, _O, _S = range(10)
_KEYWORDS = {
    b"v": _V,
    b"vt": _VT,
    b"vn": _VN,
    b"f": _F,
    b"usemtl": _USEMTL,
    b"mtllib": _MTLLIB,
    b"g": _G,
    b"o": _O,
    b"s": _S,
}
_DROPPED_WHY = {
    "l": "polylines are not surfaces",
    "p": "points are not surfaces",
    "vp": "free-form curves and surfaces are not supported",
    **{
        k: "free-form curves and surfaces are not supported"
        for k in (
            "cstype",
            "deg",
            "bmat",
            "step",
            "curv",
            "curv2",
            "surf",
            "parm",
            "trim",
            "hole",
            "scrv",
            "sp",
            "end",
            "con",
            "ctech",
            "stech",
        )
    },
    "mg": "merging groups are not supported",
    "lod": "level of detail is not supported",
    "bevel": "display attributes are not supported",
    "c_interp": "display attributes are not supported",
    "d_interp": "display attributes are not supported",
    "usemap": "texture maps are set in the MTL",
    "maplib": "texture maps are set in the MTL",
    "shadow_obj": "shadow objects are not supported",
    "trace_obj": "ray-tracing objects are not supported",
    "call": "calling other files is not supported",
    "csh": "shell commands are not run",
}


# ----------------------------------------------------------------------------
# Text as numpy bytes
# ----------------------------------------------------------------------------

#: Bytes that text files do not contain (control characters other than tab, LF, VT, FF, CR).
_CONTROL = re.compile(rb"[\x00-\x08\x0e-\x1f]")
#: White space (tab, VT, FF, CR) to a space; "solid" bytes (neither space nor newline).
_BLANK = bytes.maketrans(b"\t\x0b\x0c\r", b"    ")
_SOLID = np.ones(256, bool)
_SOLID[[32, 10]] = False


def _read_bytes(path: Path, what: str) -> bytearray:
    """The file's bytes and one newline more (every line then ends in one), read into a
    bytearray (numpy views it without a copy); a :class:`SceneError` if it is missing,
    unreadable or not text (a NUL or a control byte other than tab, LF, VT, FF, CR)."""
    try:
        with open(path, "rb") as file:
            size = os.fstat(file.fileno()).st_size
            data = bytearray(size + 1)
            data[-1] = 10
            got = file.readinto(memoryview(data)[:size])
            if got != size:
                raise OSError(f"read {got} of {size} bytes")
    except FileNotFoundError:
        raise SceneError(path, [f"no such {what} file"]) from None
    except OSError as exc:
        raise SceneError(path, [f"cannot read the {what} file: {exc.strerror or exc}"]) from None
    control = _CONTROL.search(data)
    if control:
        raise SceneError(
            path,
            [
                f"not a text file (byte {data[control.start()]:#04x} at offset "
                f"{control.start()}); expected a Wavefront {what} text file"
            ],
        )
    return data


def _decode(data: bytes) -> str:
    """UTF-8 text, Latin-1 where it is not (old exporters write names in Latin-1)."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def _ranges_mask(size: int, begin: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Boolean mask of length ``size``, True on [begin[i], end[i]) (sorted, disjoint ranges)."""
    edges = np.empty(2 * len(begin) + 2, np.int64)
    edges[0], edges[-1] = 0, size
    edges[1:-1:2], edges[2:-1:2] = begin, end
    values = np.zeros(len(edges) - 1, bool)
    values[1::2] = True
    return np.repeat(values, np.diff(edges))


def _pack8(buf: np.ndarray, starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """The first 8 bytes of each token as a little-endian uint64 (zero past its end)."""
    code = np.zeros(len(starts), np.uint64)
    last = len(buf) - 1
    for j in range(8):
        byte = buf[np.minimum(starts + j, last)].astype(np.uint64)
        byte[lengths <= j] = 0
        code |= byte << np.uint64(8 * j)
    return code


def _code(keyword: bytes) -> int:
    """A keyword packed as :func:`_pack8` packs a token."""
    return int.from_bytes(keyword[:8].ljust(8, b"\0"), "little")


class _Text:
    """An OBJ file as numpy bytes, tokens and statements (one per non-blank line).

    ``buf``: the file's bytes and a final newline, with CR, tabs, comments and
    line continuations blanked (so offsets are the file's); ``nl``: positions of
    the newlines that end statements; ``starts``/``ends``: tokens (whitespace
    separated); per statement ``stmt_tok`` (its keyword token), ``ntok`` (tokens
    with the keyword), ``kind`` and ``line`` (the file's line number, from 1).
    """

    def __init__(self, path: Path):
        """Read and tokenize the OBJ at ``path`` (:func:`_read_bytes` errors)."""
        data = _read_bytes(path, "OBJ")
        if data.find(b"\n", 0, len(data) - 1) < 0 and b"\r" in data:  # classic Mac line ends
            data = data.replace(b"\r", b"\n")
        data = data.translate(_BLANK)
        if data.startswith(b"\xef\xbb\xbf"):  # UTF-8 byte order mark
            data[:3] = b"   "
        buf = np.frombuffer(data, np.uint8)
        # offsets as int32 where the file allows (halves the largest arrays, and searchsorted
        # is fastest with both sides of one dtype)
        index = np.int32 if len(buf) < 2**31 - 1 else np.int64
        self.file_nl = np.flatnonzero(buf == 10).astype(index)
        # a backslash ending a line joins the next one ("\\ \n": a CRLF's CR is blanked already)
        cont = np.zeros(0, np.int64)
        if 92 in data:
            lf = np.flatnonzero((buf[:-1] == 92) & (buf[1:] == 10))
            cr = np.flatnonzero((buf[:-2] == 92) & (buf[1:-1] == 32) & (buf[2:] == 10))
            cont = np.concatenate([lf + 1, cr + 2])  # the newlines that go
            buf[np.concatenate([lf, cr])] = 32
            buf[cont] = 32
        nl = np.flatnonzero(buf == 10).astype(index) if len(cont) else self.file_nl
        hashes = np.flatnonzero(buf == 35)
        if len(hashes):
            prev = buf[np.maximum(hashes - 1, 0)]
            hashes = hashes[(hashes == 0) | (prev == 32) | (prev == 10)]
            line = np.searchsorted(nl, hashes)
            keep = np.ones(len(hashes), bool)
            keep[1:] = line[1:] != line[:-1]
            hashes, line = hashes[keep], line[keep]
            buf[_ranges_mask(len(buf), hashes, nl[line])] = 32
        self.buf, self.nl = buf, nl

        solid = _SOLID[buf]
        edge = np.diff(solid.view(np.int8))  # buf ends with a newline: no token at the end
        self.starts = (np.flatnonzero(edge == 1) + 1).astype(index)
        if solid[0]:
            self.starts = np.concatenate([np.zeros(1, index), self.starts])
        self.ends = (np.flatnonzero(edge == -1) + 1).astype(index)
        del solid, edge
        tline = np.searchsorted(nl, self.starts)
        first = np.ones(len(tline), bool)
        first[1:] = tline[1:] != tline[:-1]
        del tline
        self.first = first
        self.stmt_tok = np.flatnonzero(first)
        self.ntok = np.diff(np.append(self.stmt_tok, len(first)))
        kw_start = self.starts[self.stmt_tok]
        kw_len = self.ends[self.stmt_tok] - kw_start
        code = _pack8(buf, kw_start, kw_len)
        self.kind = np.full(len(code), _OTHER, np.int8)
        for keyword, kind in _KEYWORDS.items():
            self.kind[code == np.uint64(_code(keyword))] = kind
        self.code = code
        self.line = np.searchsorted(self.file_nl, kw_start) + 1

    def statements(self, kind: int) -> np.ndarray:
        """Indices of the statements of ``kind``, in file order."""
        return np.flatnonzero(self.kind == kind)

    def line_text(self, line: int) -> str:
        """The file's line ``line`` (from 1) without its comment, stripped, at most 80 characters."""
        begin = self.file_nl[line - 2] + 1 if line >= 2 else 0
        text = _decode(self.buf[begin : self.file_nl[line - 1]].tobytes()).strip()
        return text if len(text) <= 80 else text[:77] + "..."

    def rest(self, stmt: int) -> str:
        """A statement's arguments as text (after the keyword, comments removed)."""
        begin = self.ends[self.stmt_tok[stmt]]
        end = self.nl[np.searchsorted(self.nl, begin)]
        return _decode(self.buf[begin:end].tobytes()).strip()

    def keyword(self, stmt: int) -> str:
        """A statement's keyword as written."""
        tok = self.stmt_tok[stmt]
        return _decode(self.buf[self.starts[tok] : self.ends[tok]].tobytes())

    def argument_bytes(self, stmts: np.ndarray) -> bytes:
        """The arguments of ``stmts`` (after their keywords, through their newlines), joined."""
        begin = self.ends[self.stmt_tok[stmts]]
        end = self.nl[np.searchsorted(self.nl, begin)] + 1
        return self.buf[_ranges_mask(len(self.buf), begin, end)]


def _numbers(
    text: _Text, stmts: np.ndarray, dtype, where: Path, what: str, slash=False
) -> np.ndarray:
    """Every argument of ``stmts`` as one flat array of ``dtype`` (``slash``: '/'
    separates numbers, as in faces); a :class:`SceneError` at the first line
    with an argument that is not a number of that kind."""
    blob = text.argument_bytes(stmts)
    if not _SOLID[blob].any():  # np.fromstring reads a blank string as one number
        return np.zeros(0, dtype)
    if slash:
        blob[blob == 47] = 32
    blob = blob.tobytes()
    expected = int((text.ntok[stmts] - 1).sum()) if not slash else None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            values = np.fromstring(blob, dtype=dtype, sep=" ")
        if expected is None or len(values) == expected:
            return values
    except (ValueError, DeprecationWarning):
        pass
    # error path: find the first line whose arguments do not parse
    convert = int if np.issubdtype(dtype, np.integer) else float
    for stmt in stmts:
        for token in text.rest(int(stmt)).split():
            for part in token.split("/") if slash else [token]:
                try:
                    if part or not slash:
                        convert(part)
                except ValueError:
                    line = int(text.line[stmt])
                    raise SceneError(
                        where,
                        [
                            f"line {line}: {text.line_text(line)!r}: {part!r} is "
                            f"not {'an integer' if convert is int else 'a number'} "
                            f"({what})"
                        ],
                    ) from None
    raise SceneError(where, [f"{what}: the numbers could not be read"])


def _first_bad(text: _Text, where: Path, stmts: np.ndarray, bad: np.ndarray, message: str):
    """Raise a :class:`SceneError` at the first of ``stmts`` flagged in ``bad``."""
    line = int(text.line[stmts[int(np.argmax(bad))]])
    raise SceneError(where, [f"line {line}: {text.line_text(line)!r}: {message}"])


# ----------------------------------------------------------------------------
# The OBJ reader
# ----------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ObjData:
    """An OBJ file's geometry as arrays, before it is split by material.

    ``positions`` (V, 3), ``texcoords`` (T, 2) (as written: v up), ``normals``
    (N, 3) (as written), all float64; ``corner_v``/``corner_vt``/``corner_vn``:
    per face corner the 0-based index into them (-1: absent); ``triangles``
    (F, 3): corners of the fan triangles, in file order; per triangle
    ``triangle_material`` (index into ``material_names``, -1 before any
    ``usemtl``) and ``triangle_smooth`` (a smoothing group is on);
    ``mtllibs``: (file name, line) in order; ``rows``: what was read, dropped
    or approximated.
    """

    positions: np.ndarray
    texcoords: np.ndarray
    normals: np.ndarray
    corner_v: np.ndarray
    corner_vt: np.ndarray
    corner_vn: np.ndarray
    triangles: np.ndarray
    triangle_material: np.ndarray
    triangle_smooth: np.ndarray
    material_names: tuple
    material_lines: tuple
    mtllibs: tuple
    rows: tuple
    face_count: int


def _mtllib_names(rest: str) -> list:
    """File names of one ``mtllib`` statement: tokens up to one ending in ``.mtl``
    make one name (names with spaces), the remainder one more."""
    names, current = [], []
    for token in rest.split():
        current.append(token)
        if token.lower().endswith(".mtl"):
            names.append(" ".join(current))
            current = []
    if current:
        names.append(" ".join(current))
    return names


def _names(text: _Text, stmts: np.ndarray) -> tuple:
    """The arguments of ``stmts`` as names: (distinct names in order of first use, per
    statement the index of its name, per name the statement that first uses it)."""
    if not len(stmts):
        return [], np.zeros(0, np.int64), np.zeros(0, np.int64)
    parts = [p.strip() for p in text.argument_bytes(stmts).tobytes().split(b"\n")[:-1]]
    distinct, first, inverse = np.unique(
        np.array(parts, dtype=object), return_index=True, return_inverse=True
    )
    order = np.argsort(first)  # in order of first use
    rank = np.empty(len(order), np.int64)
    rank[order] = np.arange(len(order))
    return [_decode(bytes(distinct[i])) for i in order], rank[inverse.ravel()], stmts[first[order]]


def _state_of(stmt_of_face: np.ndarray, markers: np.ndarray, values: np.ndarray, default):
    """Per face, the value set by the last marker statement before it (``default`` before any)."""
    at = np.searchsorted(markers, stmt_of_face) - 1
    table = np.append(np.asarray(values), default)
    return table[np.where(at >= 0, at, len(values))]


def _indices(raw, present, before, total_what, where, text, face_stmts, corner_face):
    """OBJ indices (1-based, negative: back from the last one read) to 0-based; -1 where
    ``present`` is false. Errors on 0 and on anything not defined before its face."""
    resolved = np.where(raw > 0, raw - 1, before + raw)
    resolved[~present] = -1
    zero = present & (raw == 0)
    if zero.any():
        _first_bad(
            text,
            where,
            face_stmts,
            np.bincount(corner_face[zero], minlength=len(face_stmts)) > 0,
            f"{total_what} index 0 (OBJ counts from 1)",
        )
    bad = present & ((resolved < 0) | (resolved >= before))
    if bad.any():
        at = int(np.argmax(bad))
        face = int(corner_face[at])
        line = int(text.line[face_stmts[face]])
        count = int(before[at])
        raise SceneError(
            where,
            [
                f"line {line}: {text.line_text(line)!r}: {total_what} {int(raw[at])} "
                f"refers to a missing {total_what} ({count} defined before this line)"
            ],
        )
    return resolved


def read_obj(path) -> ObjData:
    """Read an OBJ file's geometry (no MTL): see the module docstring for the rules.

    Raises :class:`SceneError` naming the file and the line of the first problem.
    """
    path = Path(path)
    text = _Text(path)
    name = path.name
    rows = []

    # vertices, texture coordinates, normals
    v_stmts, vt_stmts, vn_stmts = text.statements(_V), text.statements(_VT), text.statements(_VN)
    count = text.ntok[v_stmts] - 1
    if (count < 3).any():
        _first_bad(text, path, v_stmts, count < 3, "a vertex needs three coordinates x y z")
    values = _numbers(text, v_stmts, np.float64, path, "vertex coordinates")
    offset = np.cumsum(count) - count
    positions = values[offset[:, None] + np.arange(3)]
    finite = np.all(np.abs(positions) <= FLOAT32_MAX, axis=1)  # False for NaN too
    if not finite.all():
        _first_bad(
            text,
            path,
            v_stmts,
            ~finite,
            "the vertex is not finite in float32 (NaN, inf or "
            f"beyond {FLOAT32_MAX:.4g}; Mitsuba computes in float32)",
        )
    colours = (count == 6) | (count == 7)
    if colours.any():
        line = int(text.line[v_stmts[int(np.argmax(colours))]])
        rows.append(
            MappingRow(
                f"vertex colours ({name}:{line}, {int(colours.sum())} vertices)",
                "nothing",
                "dropped",
                "per-vertex colours are not a material the project has",
            )
        )
    weighted = (
        (count == 4) & (values[np.minimum(offset + 3, len(values) - 1)] != 1.0)
        if len(values)
        else []
    )
    if np.any(weighted):
        line = int(text.line[v_stmts[int(np.argmax(weighted))]])
        rows.append(
            MappingRow(
                f"vertex weights w ({name}:{line})",
                "nothing",
                "dropped",
                "rational weights only matter for free-form geometry",
            )
        )
    del values

    count = text.ntok[vt_stmts] - 1
    if (count < 1).any():
        _first_bad(text, path, vt_stmts, count < 1, "a texture coordinate needs u [v]")
    values = _numbers(text, vt_stmts, np.float64, path, "texture coordinates")
    offset = np.cumsum(count) - count
    texcoords = np.zeros((len(vt_stmts), 2))
    if len(vt_stmts):
        texcoords[:, 0] = values[offset]
        texcoords[:, 1] = np.where(count >= 2, values[np.minimum(offset + 1, len(values) - 1)], 0.0)
        bad = ~np.all(np.abs(texcoords) <= FLOAT32_MAX, axis=1)
        if bad.any():
            _first_bad(text, path, vt_stmts, bad, "the texture coordinate is not finite in float32")

    count = text.ntok[vn_stmts] - 1
    if (count != 3).any():
        _first_bad(text, path, vn_stmts, count != 3, "a normal needs exactly three components")
    normals = _numbers(text, vn_stmts, np.float64, path, "normals").reshape(-1, 3)
    length = np.linalg.norm(normals, axis=1) if len(normals) else np.zeros(0)
    bad = ~((length > 0) & (length <= FLOAT32_MAX) & np.all(np.abs(normals) <= FLOAT32_MAX, axis=1))
    if bad.any():
        _first_bad(text, path, vn_stmts, bad, "the normal is zero or not finite")

    # faces
    f_stmts = text.statements(_F)
    if not len(f_stmts):
        what = (
            f"{len(v_stmts)} vertices but no faces" if len(v_stmts) else "no vertices and no faces"
        )
        raise SceneError(path, [f"the OBJ has {what} (f statements): nothing to import"])
    corners = text.ntok[f_stmts] - 1
    if (corners < 3).any():
        _first_bad(text, path, f_stmts, corners < 3, "a face needs at least 3 vertices")
    first_arg = text.stmt_tok[f_stmts] + 1
    tok = np.flatnonzero(_ranges_mask(len(text.starts), first_arg, first_arg + corners))
    del first_arg
    t_start, t_end = text.starts[tok], text.ends[tok]
    corner_face = np.repeat(np.arange(len(f_stmts)), corners)
    buf = text.buf
    if (buf[t_start] == 47).any():
        _first_bad(
            text,
            path,
            f_stmts,
            np.bincount(corner_face[buf[t_start] == 47], minlength=len(f_stmts)) > 0,
            "a face vertex without its vertex index ('/...')",
        )
    slash = np.flatnonzero(buf == 47)
    slash_tok = np.searchsorted(text.starts, slash, "right") - 1
    slash_corner = np.searchsorted(tok, slash_tok)  # the face corner (token) of each slash
    keep = (slash_corner < len(tok)) & (tok[np.minimum(slash_corner, len(tok) - 1)] == slash_tok)
    slash, slash_corner = slash[keep], slash_corner[keep]
    del slash_tok, keep
    n_slash = np.bincount(slash_corner, minlength=len(tok))
    if (n_slash > 2).any():
        _first_bad(
            text,
            path,
            f_stmts,
            np.bincount(corner_face[n_slash > 2], minlength=len(f_stmts)) > 0,
            "a face vertex has more than v/vt/vn",
        )
    group = np.cumsum(n_slash) - n_slash
    first_slash = np.where(
        n_slash >= 1, slash[np.minimum(group, max(len(slash) - 1, 0))] if len(slash) else 0, -1
    )
    second_slash = np.where(
        n_slash == 2, slash[np.minimum(group + 1, max(len(slash) - 1, 0))] if len(slash) else 0, -1
    )
    has_vt = (
        (n_slash >= 1) & (first_slash + 1 < t_end) & (buf[np.maximum(first_slash, 0) + 1] != 47)
    )
    has_vn = (n_slash == 2) & (second_slash + 1 < t_end)
    del first_slash, second_slash, group, slash, n_slash, t_start, t_end, tok
    values = _numbers(text, f_stmts, np.int64, path, "face indices", slash=True)
    n_values = 1 + has_vt.astype(np.int64) + has_vn
    if len(values) != int(n_values.sum()):
        raise SceneError(path, ["face indices: the numbers could not be read"])
    offset = np.cumsum(n_values) - n_values
    del n_values
    v_raw = values[offset]
    vt_raw = np.where(has_vt, values[np.minimum(offset + 1, len(values) - 1)], 0)
    vn_raw = np.where(has_vn, values[np.minimum(offset + 1 + has_vt, len(values) - 1)], 0)
    del values, offset
    kinds = text.kind
    before = {k: np.cumsum(kinds == k)[f_stmts][corner_face] for k in (_V, _VT, _VN)}
    corner_v = _indices(
        v_raw, np.ones(len(v_raw), bool), before[_V], "vertex", path, text, f_stmts, corner_face
    )
    corner_vt = _indices(
        vt_raw, has_vt, before[_VT], "texture coordinate", path, text, f_stmts, corner_face
    )
    corner_vn = _indices(vn_raw, has_vn, before[_VN], "normal", path, text, f_stmts, corner_face)
    del before, v_raw, vt_raw, vn_raw, corner_face

    # triangle fans
    n_tri = corners - 2
    tri_face = np.repeat(np.arange(len(f_stmts)), n_tri)
    j = np.arange(len(tri_face)) - np.repeat(np.cumsum(n_tri) - n_tri, n_tri)
    first_corner = (np.cumsum(corners) - corners)[tri_face]
    triangles = np.stack([first_corner, first_corner + j + 1, first_corner + j + 2], axis=1)
    del j, first_corner
    polygons = int((corners > 3).sum())

    # materials, smoothing, groups
    use_stmts = text.statements(_USEMTL)
    names, use_ids, firsts = _names(text, use_stmts)
    face_material = _state_of(f_stmts, use_stmts, use_ids, -1)
    s_stmts = text.statements(_S)
    values, s_ids, _ = _names(text, s_stmts)
    s_on = np.array([v.lower() not in ("off", "0", "") for v in values], bool)[s_ids]
    face_smooth = _state_of(f_stmts, s_stmts, s_on, False)
    tri_mat = face_material[tri_face]

    for kind, label in ((_G, "g"), (_O, "o")):
        stmts = text.statements(kind)
        if not len(stmts):
            continue
        labels, label_ids, label_firsts = _names(text, stmts)
        if len(labels) > 50:
            rows.append(
                MappingRow(
                    f"{len(labels)} distinct {label} names ({name})",
                    "merged into the per-material meshes",
                    "exact",
                    "group names are not kept",
                )
            )
            continue
        tri_label = _state_of(f_stmts, stmts, label_ids, -1)[tri_face]
        for k, lab in enumerate(labels):
            mask = tri_label == k
            used = [m for m in np.unique(tri_mat[mask])]
            used.sort(key=lambda m: -1 if m < 0 else int(firsts[m]))
            mats = ", ".join("(no usemtl)" if m < 0 else names[m] for m in used) or "no faces"
            rows.append(
                MappingRow(
                    f"{label} {lab or '(unnamed)'} ({name}:{int(text.line[label_firsts[k]])})",
                    f"{int(mask.sum())} triangles of the meshes of {mats}",
                    "exact",
                    "merged into the per-material meshes; the name is not kept",
                )
            )

    mtllibs = []
    for stmt in text.statements(_MTLLIB):
        for lib in _mtllib_names(text.rest(int(stmt))):
            mtllibs.append((lib, int(text.line[stmt])))

    other = text.statements(_OTHER)
    if len(other):
        codes, first, counts = np.unique(text.code[other], return_index=True, return_counts=True)
        for at, n in sorted(zip(first, counts)):
            stmt = int(other[at])
            keyword = text.keyword(stmt)
            why = _DROPPED_WHY.get(keyword, "not an OBJ statement the importer knows")
            rows.append(
                MappingRow(
                    f"{keyword} ({name}:{int(text.line[stmt])}, {int(n)} statements)",
                    "nothing",
                    "dropped",
                    why,
                )
            )

    summary = f"{len(v_stmts)} v, {len(vt_stmts)} vt, {len(vn_stmts)} vn, {len(f_stmts)} f"
    note = (
        f"{polygons} polygons of more than 3 vertices split into triangle fans (exact for convex "
        "planar polygons)"
        if polygons
        else ""
    )
    rows.insert(0, MappingRow(f"{name}: {summary}", f"{len(triangles)} triangles", "exact", note))
    return ObjData(
        positions=positions,
        texcoords=texcoords,
        normals=normals,
        corner_v=corner_v,
        corner_vt=corner_vt,
        corner_vn=corner_vn,
        triangles=triangles,
        triangle_material=face_material[tri_face],
        triangle_smooth=face_smooth[tri_face],
        material_names=tuple(names),
        material_lines=tuple(int(text.line[f]) for f in firsts),
        mtllibs=tuple(mtllibs),
        rows=tuple(rows),
        face_count=len(f_stmts),
    )


# ----------------------------------------------------------------------------
# Splitting by material
# ----------------------------------------------------------------------------


def _mesh(obj: ObjData, mask: np.ndarray, label: str) -> tuple:
    """The triangles ``mask`` selects (a boolean mask or indices) as :class:`MeshArrays` (see
    the module docstring), and notes (one string each) on attributes dropped because only
    some of its faces have them."""
    corners = obj.triangles[mask].ravel()
    cv = obj.corner_v[corners]
    ct = obj.corner_vt[corners]
    cn = obj.corner_vn[corners]
    notes = []
    use_t = bool(len(ct)) and bool((ct >= 0).all())
    use_n = bool(len(cn)) and bool((cn >= 0).all())
    if not use_t and (ct >= 0).any():
        notes.append(f"{label}: only some faces have texture coordinates (vt): uvs dropped")
    if not use_n and (cn >= 0).any():
        notes.append(f"{label}: only some faces have normals (vn): normals dropped")
    sizes = [
        len(obj.positions),
        len(obj.texcoords) if use_t else 1,
        len(obj.normals) if use_n else 1,
    ]
    if math.prod(max(s, 1) for s in sizes) < 2**62:
        key = cv.copy()
        if use_t:
            key = key * sizes[1] + ct
        if use_n:
            key = key * sizes[2] + cn
        _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    else:
        stacked = np.stack(
            [cv, ct if use_t else np.zeros_like(cv), cn if use_n else np.zeros_like(cv)], 1
        )
        _, first, inverse = np.unique(stacked, axis=0, return_index=True, return_inverse=True)
    positions = obj.positions[cv[first]].astype(np.float32)
    normals = uvs = None
    if use_n:
        n = obj.normals[cn[first]]
        normals = (n / np.linalg.norm(n, axis=1, keepdims=True)).astype(np.float32)
    if use_t:
        t = obj.texcoords[ct[first]]
        uvs = np.stack([t[:, 0], 1.0 - t[:, 1]], axis=1).astype(np.float32)
    indices = inverse.reshape(-1, 3).astype(np.uint32)
    return MeshArrays(positions, indices, normals, uvs), notes


# ----------------------------------------------------------------------------
# MTL
# ----------------------------------------------------------------------------


@dataclass
class _MtlMaterial:
    """One ``newmtl`` block: statements by lower-case keyword -> (arguments, line, keyword)."""

    name: str
    file: Path
    line: int
    statements: dict


def _strip_comment(line: str) -> str:
    """An MTL line without its comment (``#`` at the start or after white space), stripped."""
    return re.sub(r"(^|\s)#.*", "", line).strip()


def _read_mtl(path: Path, rows: list) -> dict:
    """The ``newmtl`` blocks of an MTL file by name (a later block of a name replaces an earlier one)."""
    text = _decode(bytes(_read_bytes(path, "MTL")))
    materials, current = {}, None
    for number, raw in enumerate(text.splitlines(), 1):
        line = _strip_comment(raw.replace("\t", " "))
        if not line:
            continue
        keyword, _, rest = line.partition(" ")
        key = keyword.lower()
        if key == "newmtl":
            name = rest.strip()
            if not name:
                raise SceneError(path, [f"line {number}: {raw.strip()!r}: newmtl without a name"])
            if name in materials:
                first = materials[name].line
                rows.append(
                    MappingRow(
                        f"newmtl {name} ({path.name}:{number})",
                        f"materials.{name}",
                        "approximated",
                        f"defined again (first at line {first}): the later definition is used",
                    )
                )
            current = materials[name] = _MtlMaterial(name, path, number, {})
        elif current is None:
            rows.append(
                MappingRow(
                    f"{keyword} ({path.name}:{number})",
                    "nothing",
                    "dropped",
                    "a statement before any newmtl belongs to no material",
                )
            )
        else:
            current.statements[key] = (rest.strip(), number, keyword)
    return materials


def _inside(target: Path, folder: Path) -> bool:
    """Whether ``target`` resolves (links followed) to a path inside ``folder``."""
    return target.resolve().is_relative_to(folder.resolve())


def _read_libraries(obj: ObjData, path: Path, allow_outside: bool, rows: list, files: list) -> dict:
    """Every ``mtllib`` file's materials, later files overriding earlier ones; a missing
    file is a dropped row, one outside the OBJ's folder an error (unless ``allow_outside``)."""
    folder = path.parent
    library = {}
    for name, line in obj.mtllibs:
        rel = name.replace("\\", "/")
        target = folder / rel
        if (os.path.isabs(rel) or not _inside(target, folder)) and not allow_outside:
            raise SceneError(
                path,
                [
                    f"line {line}: mtllib {name!r}: the MTL file is outside the OBJ's "
                    f"folder {folder} ({OUTSIDE_HINT})"
                ],
            )
        if not target.is_file():
            rows.append(
                MappingRow(
                    f"mtllib {name} ({path.name}:{line})",
                    "nothing",
                    "dropped",
                    f"the MTL file does not exist (looked for {target}); its materials are "
                    f"grey (kd {DEFAULT_KD})",
                )
            )
            continue
        files.append(str(target))
        library.update(_read_mtl(target, rows))
    return library


#: What an illumination model adds to illum 2 that the project's material cannot hold,
#: for a material with Ks > 0 (the specification's formulas, "Illumination models";
#: ``{ks}`` the material's Ks). Ir is the radiance seen in the mirror direction.
_ILLUM_DROPS = {
    3: "the ray-traced mirror reflection Ks Ir (Ks {ks} of the radiance seen in the mirror "
    "direction)",
    4: "the ray-traced mirror reflection Ks Ir (Ks {ks} of the radiance seen in the mirror "
    "direction) and the glass model's opacity that rises with the highlights",
    5: "the Fresnel mirror reflection Fr(N.V, Ks, Ns) Ks Ir (Ks {ks} of the radiance seen in "
    "the mirror direction face-on, rising to all of it at grazing angles) and the Fresnel "
    "factor Fr(L.H) on the highlights",
    6: "the ray-traced mirror reflection Ks Ir (Ks {ks} of the radiance seen in the mirror "
    "direction)",
    7: "the Fresnel mirror reflection Fr(N.V, Ks, Ns) Ks Ir (Ks {ks} of the radiance seen in "
    "the mirror direction face-on, rising to all of it at grazing angles) and the Fresnel "
    "factor Fr(L.H) on the highlights",
    8: "the reflection map's Ks Ir (Ks {ks} of the map's radiance in the mirror direction)",
    9: "the reflection map's Ks Ir (Ks {ks} of the map's radiance in the mirror direction) "
    "and the glass model's opacity that rises with the highlights",
}
#: Why no mirror term survives: the project's material has none.
_NO_MIRROR = "the project's Material has no mirror coefficient (compare/scene/model.py)"
#: Texture statements the renderers cannot use: (what it is, what stays in its place).
_MAP_WHAT = {
    "map_ka": ("the ambient texture", "ka stays one colour"),
    "map_ks": ("the specular texture (the specification multiplies Ks by it)", "ks stays {ks}"),
    "map_ns": (
        "the specular-exponent texture (the specification multiplies Ns by it)",
        "shininess stays {ns}",
    ),
    "map_d": ("the dissolve texture (the specification multiplies d by it)", "kt stays {kt}"),
    "map_tr": ("the transparency texture", "kt stays {kt}"),
    "map_ke": ("the emission texture", "the emission stays one colour"),
    "bump": ("the bump map", "the shading normal stays the mesh's, unperturbed"),
    "map_bump": ("the bump map", "the shading normal stays the mesh's, unperturbed"),
    "norm": (
        "the normal map (tinyobjloader's extension)",
        "the shading normal stays the mesh's, unperturbed",
    ),
    "disp": ("the displacement map", "the surface is not displaced"),
    "map_disp": ("the displacement map", "the surface is not displaced"),
    "decal": ("the decal", "the material's colours are not replaced"),
    "refl": ("the reflection map", "nothing reflects it (illum 8 and 9's Ir)"),
    "map_refl": ("the reflection map", "nothing reflects it (illum 8 and 9's Ir)"),
}
#: Why each kind of dropped texture reaches no render.
_MAP_WHY = {
    "normal": "neither renderer perturbs normals (the rungs would need Mitsuba's bumpmap and "
    "the Phong side the same perturbed normal)",
    "coefficient": "a material's coefficients are one value each (compare/scene/model.py, "
    "Material): only kd may be a texture",
    "other": "the project has no such texture",
}
#: Texture-map options: (kind, fewest, most arguments), ``number`` ones taking that many
#: numbers, ``word`` ones one word: the specification's ("Options for texture map
#: statements") and tinyobjloader's ``-colorspace``.
_MAP_OPTIONS = {
    "-blendu": ("word", 1, 1),
    "-blendv": ("word", 1, 1),
    "-bm": ("number", 1, 1),
    "-boost": ("number", 1, 1),
    "-cc": ("word", 1, 1),
    "-clamp": ("word", 1, 1),
    "-colorspace": ("word", 1, 1),
    "-imfchan": ("word", 1, 1),
    "-mm": ("number", 1, 2),
    "-o": ("number", 1, 3),
    "-s": ("number", 1, 3),
    "-t": ("number", 1, 3),
    "-texres": ("word", 1, 1),
    "-type": ("word", 1, 1),
}
#: Image formats Mitsuba's bitmap reads as linear (the others, 8-bit, as sRGB).
_LINEAR_SUFFIXES = (".exr", ".hdr", ".pfm", ".rgbe")
_KNOWN = {"kd", "ka", "ks", "ke", "ns", "d", "tr", "tf", "kt", "ni", "illum", "map_kd"}


def _map_parts(rest: str) -> tuple:
    """A texture statement's arguments as (options, file name, unknown option): each
    option with its arguments as written, the file name (every token after the options,
    joined by a space: names with spaces), and the first token that starts with '-' and
    is no option (None if none; the name then starts there)."""
    tokens, options, i = rest.split(), [], 0
    while i < len(tokens) - 1 and tokens[i].startswith("-"):
        spec = _MAP_OPTIONS.get(tokens[i].lower())
        if spec is None:
            return options, " ".join(tokens[i:]), tokens[i]
        kind, _fewest, most = spec
        j = i + 2
        if kind == "number":
            j = i + 1
            while j < len(tokens) - 1 and j - i <= most and _is_number(tokens[j]):
                j += 1
        j = min(j, len(tokens) - 1)  # the last token is the file name
        options.append(" ".join(tokens[i:j]))
        i = j
    return options, " ".join(tokens[i:]), None


class _Mtl:
    """Reads one material's statements into project values, collecting rows; errors name the MTL line."""

    def __init__(self, entry: _MtlMaterial, key: str):
        """``entry``: the block; ``key``: its material key in the document."""
        self.entry, self.key, self.rows = entry, key, []

    def source(self, keyword: str, line: int) -> str:
        """A mapping row's source for one statement of this material."""
        return f"{keyword} of newmtl {self.entry.name} ({self.entry.file.name}:{line})"

    def fail(self, key: str, message: str):
        """Raise a :class:`SceneError` at the MTL line of statement ``key``."""
        rest, line, keyword = self.entry.statements[key]
        raise SceneError(self.entry.file, [f"line {line}: {keyword} {rest}: {message}"])

    def numbers(self, key: str, tokens=None) -> list:
        """``tokens`` (default: statement ``key``'s arguments) as finite float32 numbers."""
        rest = self.entry.statements[key][0]
        out = []
        for token in rest.split() if tokens is None else tokens:
            try:
                value = float(token)
            except ValueError:
                self.fail(key, f"{token!r} is not a number")
            if not math.isfinite(value) or abs(value) > FLOAT32_MAX:
                self.fail(key, f"{token} is not a finite number")
            out.append(value)
        return out

    def colour(self, key: str, lo=0.0, hi=1.0):
        """An RGB triple from ``key`` (1 or 3 numbers, ``xyz X Y Z``), clamped to [lo, hi]; None
        when absent or spectral (dropped with a row)."""
        if key not in self.entry.statements:
            return None
        rest, line, keyword = self.entry.statements[key]
        tokens = rest.split()
        if tokens and tokens[0].lower() == "spectral":
            self.rows.append(
                MappingRow(
                    self.source(keyword, line),
                    "nothing",
                    "dropped",
                    "spectral curves (.rfl files) are not read; the default is used",
                )
            )
            return None
        xyz = bool(tokens) and tokens[0].lower() == "xyz"
        values = self.numbers(key, tokens[1:] if xyz else tokens)
        if len(values) not in (1, 3):
            self.fail(key, f"found {len(values)} numbers, expected 1 (grey) or 3 (r g b)")
        rgb = values * 3 if len(values) == 1 else values
        if xyz:
            rgb = [float(c) for c in BT709_XYZ_TO_RGB @ np.array(rgb)]  # the one RGB meaning
            self.rows.append(
                MappingRow(
                    self.source(keyword, line),
                    f"materials.{self.key}",
                    "approximated",
                    "CIE XYZ converted to linear Rec.709",
                )
            )
        clamped = [min(max(float(c), lo), hi) for c in rgb]
        if clamped != rgb:
            bound = f"[{lo:g}, {hi:g}]" if hi != math.inf else f">= {lo:g}"
            self.rows.append(
                MappingRow(
                    self.source(keyword, line),
                    f"materials.{self.key}",
                    "approximated",
                    f"{rgb} clamped to {bound}",
                )
            )
        return clamped

    def scalar(self, key: str, lo: float, hi: float, options=()) -> float | None:
        """One number from ``key`` (after any of ``options``, dropped with a row), clamped to [lo, hi]."""
        if key not in self.entry.statements:
            return None
        rest, line, keyword = self.entry.statements[key]
        tokens = rest.split()
        dropped = [t for t in tokens if t.lower() in options]
        if dropped:
            halo = key == "d" and "-halo" in [t.lower() for t in dropped]
            self.rows.append(
                MappingRow(
                    self.source(keyword, line),
                    f"materials.{self.key}",
                    "approximated" if halo else "dropped",
                    "d -halo f: the view-dependent dissolve 1 - (N.V)(1 - f) is rendered as "
                    "its face-on value f"
                    if halo
                    else f"option {' '.join(dropped)} is not supported",
                )
            )
            tokens = [t for t in tokens if t.lower() not in options]
        values = self.numbers(key, tokens)
        if len(values) != 1:
            self.fail(key, f"found {len(values)} numbers, expected one")
        value = min(max(values[0], lo), hi)
        if value != values[0]:
            self.rows.append(
                MappingRow(
                    self.source(keyword, line),
                    f"materials.{self.key}",
                    "approximated",
                    f"{values[0]:g} clamped to [{lo:g}, {hi:g}]",
                )
            )
        return value

    def texture(self, obj_folder: Path, allow_outside: bool, files: list) -> dict | None:
        """``map_Kd`` as a bitmap texture dict (path relative to the OBJ's folder), or None;
        rows for its options (``-colorspace`` exact or approximated, the others dropped)."""
        if "map_kd" not in self.entry.statements:
            return None
        rest, line, keyword = self.entry.statements["map_kd"]
        options, name, unknown = _map_parts(rest)
        if unknown is not None:
            self.fail(
                "map_kd",
                f"unknown texture option {unknown!r} (the options the MTL specification and "
                f"tinyobjloader know: {', '.join(_MAP_OPTIONS)}): its arguments, and so "
                "where the file name starts, are unknown",
            )
        name = name.replace("\\", "/")
        if not name:
            self.fail("map_kd", "no texture file name")
        mtl_folder = self.entry.file.parent
        target = Path(name) if os.path.isabs(name) else mtl_folder / name
        where = f"line {line}: {keyword} {rest}"
        if not allow_outside and (os.path.isabs(name) or not _inside(target, obj_folder)):
            raise SceneError(
                self.entry.file,
                [
                    f"{where}: the texture {name!r} is outside the OBJ's folder "
                    f"{obj_folder} ({OUTSIDE_HINT})"
                ],
            )
        if not target.is_file():
            raise SceneError(
                self.entry.file, [f"{where}: texture file {name!r} not found (looked for {target})"]
            )
        if target.suffix.lower() not in _BITMAP_SUFFIXES:
            raise SceneError(
                self.entry.file,
                [
                    f"{where}: texture {name!r} is not an image format Mitsuba's "
                    f"bitmap reads ({', '.join(_BITMAP_SUFFIXES)})"
                ],
            )
        files.append(os.path.normpath(target))
        rel = PurePosixPath(*Path(os.path.relpath(target, obj_folder)).parts).as_posix()
        spaces = [o for o in options if o.lower().startswith("-colorspace")]
        options = [o for o in options if o not in spaces]
        for option in spaces:
            declared = option.split()[1].lower() if len(option.split()) > 1 else ""
            linear = target.suffix.lower() in _LINEAR_SUFFIXES
            read = "linear" if linear else "srgb"
            image = "an OpenEXR, HDR or PFM image" if linear else "an 8-bit image"
            agrees = declared == read
            self.rows.append(
                MappingRow(
                    self.source(keyword, line),
                    f"materials.{self.key}.kd",
                    "exact" if agrees else "approximated",
                    f"texture option {option}: as Mitsuba reads {image}"
                    if agrees
                    else f"texture option {option}: Mitsuba reads {image} as "
                    f"{'linear' if linear else 'sRGB'} (the project's bitmap has no raw "
                    "option); every render decodes it so",
                )
            )
        if options:
            self.rows.append(
                MappingRow(
                    self.source(keyword, line),
                    f"materials.{self.key}.kd",
                    "dropped",
                    f"texture options {'; '.join(options)} are not applied: the texture is "
                    "read at the mesh's uv as it is",
                )
            )
        return {"texture": "bitmap", "filename": rel}

    def dropped_map(self, key: str, values: dict) -> MappingRow:
        """The row of a texture statement the renderers cannot use (``_MAP_WHAT``), naming
        its file and options and what stays in its place (``values``: ks, ns, kt shown)."""
        rest, line, keyword = self.entry.statements[key]
        options, name, _unknown = _map_parts(rest)
        what, stays = _MAP_WHAT.get(key, ("the texture", "nothing reads it"))
        kind = (
            "normal"
            if key in ("bump", "map_bump", "norm")
            else "coefficient"
            if key in ("map_ka", "map_ks", "map_ns", "map_d", "map_tr", "map_ke")
            else "other"
        )
        shown = f"{what} {name!r}" + (f" ({'; '.join(options)})" if options else "")
        return MappingRow(
            self.source(keyword, line),
            "nothing",
            "dropped",
            f"{shown} is not used, {stays.format(**values)}: {_MAP_WHY[kind]}",
        )


def _is_number(token: str) -> bool:
    """Whether ``token`` reads as a float."""
    try:
        float(token)
        return True
    except ValueError:
        return False


def _rounded(values) -> list:
    """Numbers rounded to 6 decimals (float32 has about 7 digits), as a list."""
    return [round(float(v), 6) for v in values]


def _shown(value) -> str:
    """A material value as a mapping row shows it: a texture by its file, numbers rounded."""
    if isinstance(value, dict):
        return value["filename"]
    return str(_rounded(value) if isinstance(value, list) else round(value, 6))


def _grey(values) -> bool:
    """Whether an RGB triple is one grey value (to float precision)."""
    return max(values) - min(values) <= 1e-9


def _material(entry: _MtlMaterial, key: str, obj_folder: Path, allow_outside: bool, files: list):
    """One MTL material as the project's: ``("material", dict, rows, ka_absent)`` or, when
    Ke is non-zero, ``("light", radiance, rows, False)``; ``ka_absent``: Ka was not given
    and the model uses it (the caller marks the row assumed when an ambient light reaches
    it). The rules are the module docstring's ("MTL rules")."""
    m = _Mtl(entry, key)
    st = entry.statements
    source = f"newmtl {entry.name} ({entry.file.name}:{entry.line})"
    renamed = f" (renamed from {entry.name!r})" if key != entry.name else ""
    ke = m.colour("ke", 0.0, math.inf)
    if ke is not None and any(c > 0 for c in ke):
        unused = sorted(st[k][2] for k in st if k not in ("ke",))
        note = "emits on the counter-clockwise front of its faces"
        if unused:
            note += f"; {', '.join(unused)} unused (an area light in the project does not reflect)"
        m.rows.insert(
            0,
            MappingRow(
                source,
                f"an area light of radiance {_rounded(ke)} on meshes/{key}.ply" + renamed,
                "exact",
                note,
            ),
        )
        return "light", ke, m.rows, False

    illum = None
    if "illum" in st:
        value = m.scalar("illum", -math.inf, math.inf)
        if value != int(value) or not 0 <= value <= 10:
            m.fail("illum", "expected an illumination model 0..10")
        illum = int(value)
    model = 2 if illum is None else illum  # no illum: the Phong model (module docstring)
    kd = m.colour("kd")
    texture = m.texture(obj_folder, allow_outside, files)
    ks = m.colour("ks")
    ka = m.colour("ka")
    ns = m.scalar("ns", 0.0, math.inf)
    d = m.scalar("d", 0.0, 1.0, options=("-halo",))
    tr = m.scalar("tr", 0.0, 1.0)
    tf_key = "tf" if "tf" in st else "kt" if "kt" in st else None
    tf = m.colour(tf_key, 0.0, 1.0) if tf_key else None
    tf_word = st[tf_key][2] if tf_key else "Tf"
    if "tf" in st and "kt" in st:
        m.rows.append(
            MappingRow(
                m.source(st["kt"][2], st["kt"][1]),
                "nothing",
                "dropped",
                "Kt (tinyobjloader's other name for Tf) and Tf both given: Tf is used",
            )
        )
    ni = m.scalar("ni", 0.0, math.inf) if "ni" in st else None

    assumed, approximated, notes = [], [], []
    uses_ks = model >= 2  # illum 0 and 1 have no highlight
    ks_value = ks if ks is not None else [MTL_DEFAULTS["Ks"]] * 3
    highlight = uses_ks and any(c > 0 for c in ks_value)

    # diffuse
    if texture is not None:
        kd_value = texture
        if kd is None:
            assumed.append(
                "no Kd: the texture alone is kd, as if Kd were 1 1 1 (the specification "
                f"multiplies map_Kd by Kd; the default Kd {MTL_DEFAULTS['Kd']:g} would make it "
                "black)"
            )
        elif not all(abs(c - 1.0) <= 1e-9 for c in kd):
            m.rows.append(
                MappingRow(
                    m.source(st["kd"][2], st["kd"][1]),
                    f"materials.{key}.kd",
                    "approximated",
                    f"the specification multiplies map_Kd by Kd {_rounded(kd)}; the project's "
                    "texture has no factor, so the texture alone is kd (exporters often write "
                    "Kd as the texture's fallback colour)",
                )
            )
        else:
            notes.append("map_Kd times Kd 1 1 1: the texture")
    elif kd is not None:
        kd_value = kd
    else:
        kd_value = [MTL_DEFAULTS["Kd"]] * 3
        spectral = " (its spectral curve dropped)" if "kd" in st else ""
        assumed.append(f"no Kd{spectral}: kd {MTL_DEFAULTS['Kd']:g}")
    material = {"kd": kd_value}

    # the illumination model's terms
    if illum == 0:
        approximated.append(
            "illum 0 (colour Kd without lighting) rendered as kd under the scene's lights, ks 0"
        )
    elif illum == 1:
        if ks is not None and any(ks):
            notes.append(f"illum 1 (diffuse): Ks {_rounded(ks)} ignored")
    if uses_ks:
        if ks is not None:
            material["ks"] = ks
        elif illum is not None:
            assumed.append(
                f"no Ks though illum {illum} adds a highlight: ks {MTL_DEFAULTS['Ks']:g}"
            )
        if ns is not None:
            material["shininess"] = ns
        elif highlight:
            assumed.append(f"no Ns: shininess {MTL_DEFAULTS['Ns']:g}")
    if ka is not None:
        material["ka"] = ka
    if model in _ILLUM_DROPS:
        if highlight:
            ks_shown = _rounded(ks_value) if not _grey(ks_value) else f"{ks_value[0]:g}"
            approximated.append(
                f"illum {model}: dropped {_ILLUM_DROPS[model].format(ks=ks_shown)}; {_NO_MIRROR}"
            )
        else:
            notes.append(f"illum {model}'s mirror term Ks Ir is 0 (Ks 0)")
    elif model == 10:
        approximated.append(
            "illum 10 as illum 2: the shadow matte (an invisible surface that only receives "
            "shadows) is not supported"
        )

    # transmitted light: the dissolve d, and illum 6 and 7's (1 - Ks) Tf
    if d is not None and tr is not None and abs((1.0 - tr) - d) > 1e-6:
        m.rows.append(
            MappingRow(
                m.source(st["tr"][2], st["tr"][1]),
                f"materials.{key}",
                "dropped",
                f"Tr {tr:g} disagrees with d {d:g}: d is used",
            )
        )
    opacity = d if d is not None else (1.0 - tr if tr is not None else 1.0)
    refracts = model in (6, 7)
    through = 0.0  # T, the refracted light's weight, one number
    if refracts:
        if tf is None:
            assumed.append(
                f"no Tf though illum {model} refracts: Tf {MTL_DEFAULTS['Tf']:g}, no light refracts"
            )
        tf_value = tf if tf is not None else [MTL_DEFAULTS["Tf"]] * 3
        weight = [(1.0 - s) * f for s, f in zip(ks_value, tf_value)]
        if _grey(weight):
            through = weight[0]
        else:
            through = float(np.dot(LUMINANCE_WEIGHTS, weight))
            off = max(abs(w - through) for w in weight)
            approximated.append(
                f"the light through is (1 - Ks) {tf_word} = {_rounded(weight)}, a colour: kt "
                f"takes its luminance {through:.4g}, so it passes grey (each channel off by "
                f"up to {off:.3g})"
            )
    elif tf is not None and any(c > 0 for c in tf):
        if illum is None:
            assumed.append(
                f"no illum: illum 2, whose formula has no transmitted term, so {tf_word} "
                f"{_rounded(tf)} is unused (illum 6 or 7 would refract with it)"
            )
        else:
            notes.append(
                f"{tf_word} unused: illum {model} has no transmitted term (only illum 6 and "
                "7 refract)"
            )
    kt = 1.0 - opacity * (1.0 - through)
    if kt > 0.0:
        material["transmission"] = kt
        if through > 0.0:
            ior = MTL_DEFAULTS["Ni"]
            if ni is None:
                assumed.append(f"no Ni though illum {model} refracts: ior {ior:g} (no bending)")
            elif ni < 1.0:
                m.rows.append(
                    MappingRow(
                        m.source(st["ni"][2], st["ni"][1]),
                        f"materials.{key}",
                        "dropped",
                        f"Ni {ni:g} < 1 is not the IOR of a material in air: ior {ior:g}",
                    )
                )
            elif ni > IOR_RANGE[1]:
                ior = IOR_RANGE[1]
                approximated.append(f"Ni {ni:g} clamped to {ior:g}, the largest ior")
            else:
                ior = ni
            material["ior"] = ior
            if opacity < 1.0:
                approximated.append(
                    f"the dissolved part 1 - d = {1.0 - opacity:g} refracts with ior {ior:g} "
                    "too (the specification's dissolve goes straight through; kt is one "
                    "fraction with one ior)"
                )
        else:
            material["ior"] = DISSOLVE_IOR
            notes.append(
                f"a dissolve (kt = 1 - d): ior {DISSOLVE_IOR:g}, it does not bend light"
                + ("; Ni unused: only illum 6 and 7 refract" if ni is not None else "")
            )
    elif ni is not None:
        notes.append("Ni unused: the material is opaque")
    if through > 0.0:
        _surface_weight(material, through, uses_ks, approximated, notes)

    ka_absent = ka is None and illum != 0  # illum 0 has no ambient term
    for k, (_rest, line, keyword) in st.items():
        if k in _KNOWN:
            continue
        if k in _MAP_WHAT:
            shown = {
                "ks": _rounded(material.get("ks", ks_value)) if uses_ks else "0 (illum 0, 1)",
                "ns": _shown(material.get("shininess", MTL_DEFAULTS["Ns"])),
                "kt": f"{kt:g}",
            }
            m.rows.append(m.dropped_map(k, shown))
            continue
        why = (
            "a texture the project has no use for"
            if k.startswith("map_")
            else "the sharpness of reflections from a reflection map: none is used"
            if k == "sharpness"
            else "a physically based extension: the project derives its physical material itself"
            if k in ("pr", "pm", "ps", "pc", "pcr", "aniso", "anisor")
            else "not an MTL statement the importer uses"
        )
        m.rows.append(MappingRow(m.source(keyword, line), "nothing", "dropped", why))
    became = f"materials.{key}{renamed}: " + ", ".join(
        f"{k} {_shown(v)}" for k, v in material.items()
    )
    status = "approximated" if assumed or approximated else "exact"
    note = "; ".join(approximated + ([f"assumed: {'; '.join(assumed)}"] if assumed else []) + notes)
    m.rows.insert(0, MappingRow(source, became, status, note))
    return "material", material, m.rows, ka_absent


def _ka_assumed(row: MappingRow, ambient: str | None) -> MappingRow:
    """A material's row where Ka was absent (ka = kd, the project's default): noted, and
    assumed (approximated) where an ``ambient`` light (its type) reaches the material."""
    if ambient is None:
        return dataclasses.replace(
            row, note="; ".join(x for x in (row.note, "no Ka: ka = kd (no ambient light)") if x)
        )
    assumed = (
        f"no Ka: ka = kd, the project's default (the specification gives none, "
        f"tinyobjloader's is 0), and the scene's {ambient} light reaches it"
    )
    if "assumed: " in row.note:  # the row has assumptions already: one list
        note = row.note.replace("assumed: ", f"assumed: {assumed}; ", 1)
    else:
        note = "; ".join(x for x in (row.note, f"assumed: {assumed}") if x)
    return dataclasses.replace(row, status="approximated", note=note)


def _surface_weight(material: dict, through: float, uses_ks: bool, approximated, notes):
    """Divide ``material``'s kd, ka and ks by 1 - T (T = ``through``, the refracted light's
    weight), so that the project's (1 - kt) kd equals the specification's d Kd (module
    docstring, "MTL rules"); what cannot be divided goes to ``approximated``."""
    keys = [k for k in ("kd", "ka", "ks") if k in material and (k != "ks" or uses_ks)]
    lit = [k for k in keys if isinstance(material[k], dict) or any(c > 0 for c in material[k])]
    if not lit:
        return  # a black surface: nothing to weigh
    if through >= 1.0 - 1e-12:
        approximated.append(
            f"T = 1: the project weighs the surface's own terms ({', '.join(lit)}) by 1 - kt = 0, "
            "the specification by d: they are lost"
        )
        return
    scale = 1.0 / (1.0 - through)
    divided, clamped = [], []
    for k in lit:
        if isinstance(material[k], dict):
            approximated.append(
                f"kd is a texture, which cannot be divided by 1 - T = {1.0 - through:.4g}: the "
                f"diffuse term is {1.0 - through:.4g} of the specification's"
            )
            continue
        value = [c * scale for c in material[k]]
        if max(value) > 1.0:
            clamped.append(k)
            value = [min(c, 1.0) for c in value]
        material[k] = value
        divided.append(k)
    if divided:
        notes.append(
            f"{', '.join(divided)} divided by 1 - T = {1.0 - through:.4g}, so that (1 - kt) kd "
            "= d Kd, the weight the specification gives the surface"
        )
    if clamped:
        approximated.append(
            f"{', '.join(clamped)} / (1 - T) clamped to 1: the surface is darker than the "
            "specification's"
        )


def _keys(names) -> list:
    """Document keys for material names, in order: characters outside [A-Za-z0-9_-] become
    '_', and a key taken already gets a suffix _2, _3, ..."""
    keys, used = [], set()
    for name in names:
        base = re.sub(r"[^A-Za-z0-9_-]", "_", name) or "material"
        key, n = base, 2
        while key in used:
            key, n = f"{base}_{n}", n + 1
        used.add(key)
        keys.append(key)
    return keys


# ----------------------------------------------------------------------------
# Camera, default light, overlay
# ----------------------------------------------------------------------------


#: Per side: (axis, sign, outward direction of the view before the elevation, up).
_SIDE_FRAMES = {
    "+z": (2, 1.0, (0.0, 0.0, 1.0), (0.0, 1.0, 0.0)),
    "-z": (2, -1.0, (0.0, 0.0, -1.0), (0.0, 1.0, 0.0)),
    "+x": (0, 1.0, (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    "-x": (0, -1.0, (-1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    "+y": (1, 1.0, (0.0, 1.0, 0.0), (0.0, 0.0, -1.0)),
    "-y": (1, -1.0, (0.0, -1.0, 0.0), (0.0, 0.0, 1.0)),
}
#: Triangles per chunk, and (triangle, sample) pairs per batch, of :func:`side_coverage`.
_COVERAGE_CHUNK = 1 << 16
_COVERAGE_PAIRS = 1 << 18


def side_coverage(positions, triangles, lo, hi, grid: int = FRAMING_GRID) -> dict:
    """The fraction of each side of the bounding box [lo, hi] that the triangles cover.

    ``positions``: (V, 3) vertices (world space); ``triangles``: (F, 3) indices into
    them (gathered in chunks, so a large mesh needs little memory). Each side (``"+z"``
    ... ``"-y"``, :data:`SIDES`) is sampled at the centres of a ``grid`` x ``grid`` grid
    of cells over it; a sample is covered when the line through it along the side's axis
    crosses a triangle strictly beyond the box's mid-plane on the side's half (by more
    than 1e-6 of the box's diagonal): the triangle lies between the centre and the
    sample. A triangle seen edge-on (its projection along the axis has no area) covers
    nothing, nor does anything cover a side of zero area (a flat scene's edges).
    Returns {side: covered fraction}.
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    margin = 1e-6 * (float(np.linalg.norm(hi - lo)) or 1.0)
    positions, triangles = np.asarray(positions), np.asarray(triangles)
    covered = {side: np.zeros(grid * grid, bool) for side in SIDES}
    axes = [
        (axis, (u, v))
        for axis, (u, v) in ((0, (1, 2)), (1, (0, 2)), (2, (0, 1)))
        if hi[u] - lo[u] > margin and hi[v] - lo[v] > margin  # a side of zero area: none
    ]
    for begin in range(0, len(triangles), _COVERAGE_CHUNK):
        tri = positions[triangles[begin : begin + _COVERAGE_CHUNK]].astype(float)
        for axis, (u, v) in axes:
            _cover(tri, axis, u, v, lo, hi, margin, grid, covered)
    return {side: float(c.mean()) for side, c in covered.items()}


def _cover(tri, axis: int, u: int, v: int, lo, hi, margin: float, grid: int, covered: dict):
    """Mark in ``covered`` the samples of the two sides on ``axis`` that the triangles
    ``tri`` (n, 3, 3) cover (:func:`side_coverage`); (u, v) are the other two axes."""
    centre = (lo[axis] + hi[axis]) / 2.0
    # corners in grid units: sample (i, j) sits at (i, j), the cells' centres
    gu = (tri[:, :, u] - lo[u]) / (hi[u] - lo[u]) * grid - 0.5
    gv = (tri[:, :, v] - lo[v]) / (hi[v] - lo[v]) * grid - 0.5
    depth = tri[:, :, axis]
    i0 = np.clip(np.ceil(gu.min(axis=1)), 0, grid).astype(np.int64)
    i1 = np.clip(np.floor(gu.max(axis=1)), -1, grid - 1).astype(np.int64)
    j0 = np.clip(np.ceil(gv.min(axis=1)), 0, grid).astype(np.int64)
    j1 = np.clip(np.floor(gv.max(axis=1)), -1, grid - 1).astype(np.int64)
    width, height = np.maximum(i1 - i0 + 1, 0), np.maximum(j1 - j0 + 1, 0)
    n = width * height  # samples inside each triangle's bounding rectangle
    some = np.flatnonzero(n)
    if not len(some):
        return
    bounds = np.searchsorted(
        np.cumsum(n[some]), np.arange(1, 1 + n.sum() // _COVERAGE_PAIRS) * _COVERAGE_PAIRS
    )
    plus, minus = covered["+" + "xyz"[axis]], covered["-" + "xyz"[axis]]
    for part in np.split(some, bounds):  # at most about _COVERAGE_PAIRS pairs each
        if not len(part):
            continue
        k = n[part]
        t = np.repeat(part, k)
        local = np.arange(int(k.sum())) - np.repeat(np.cumsum(k) - k, k)
        i = i0[t] + local % width[t]
        j = j0[t] + local // width[t]
        x0, y0 = gu[t, 0], gv[t, 0]
        ex1, ey1 = gu[t, 1] - x0, gv[t, 1] - y0
        ex2, ey2 = gu[t, 2] - x0, gv[t, 2] - y0
        area = ex1 * ey2 - ex2 * ey1  # twice the projection's area, in grid cells
        seen = np.abs(area) > 1e-12  # not edge-on
        t, i, j = t[seen], i[seen], j[seen]
        x0, y0, ex1, ey1, ex2, ey2, area = (q[seen] for q in (x0, y0, ex1, ey1, ex2, ey2, area))
        px, py = i - x0, j - y0
        b1 = (px * ey2 - ex2 * py) / area  # barycentric coordinates of the sample
        b2 = (ex1 * py - px * ey1) / area
        inside = (b1 >= -1e-9) & (b2 >= -1e-9) & (b1 + b2 <= 1.0 + 1e-9)
        z = depth[t]
        at = z[:, 0] + b1 * (z[:, 1] - z[:, 0]) + b2 * (z[:, 2] - z[:, 0])
        sample = i * grid + j
        plus[sample[inside & (at > centre + margin)]] = True
        minus[sample[inside & (at < centre - margin)]] = True


def open_side(coverage: dict) -> str | None:
    """The side the default framing looks in from: the first of :data:`SIDES` whose
    covered fraction (:func:`side_coverage`) is below :data:`OPEN_COVERAGE`; None when no
    side is open."""
    return next((side for side in SIDES if coverage[side] < OPEN_COVERAGE), None)


def default_camera(lo, hi, side: str = "+z") -> dict:
    """The default framing of a bounding box [lo, hi] (see the module docstring) seen from
    ``side`` (one of :data:`SIDES`): the bounding sphere (centre c, radius
    r = |hi - lo| / 2) fills the vertical fov from c + d w, d = r / sin(fov / 2), w the
    side's outward axis raised e = FRAMING_ELEVATION towards +y (the four horizontal sides;
    up +y), or +-y itself (up -z from above, +z from below)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    centre = (lo + hi) / 2.0
    radius = float(np.linalg.norm(hi - lo)) / 2.0 or 1.0
    distance = radius / math.sin(math.radians(FRAMING_FOV / 2.0))
    _axis, _sign, outward, up = _SIDE_FRAMES[side]
    w = np.asarray(outward, float)
    if up == (0.0, 1.0, 0.0):  # a horizontal side: raised towards +y
        elevation = math.radians(FRAMING_ELEVATION)
        w = math.cos(elevation) * w + math.sin(elevation) * np.array([0.0, 1.0, 0.0])
    origin = centre + distance * w
    return {
        "origin": _rounded(origin),
        "target": _rounded(centre),
        "up": list(up),
        "fov": FRAMING_FOV,
        "fov_axis": "y",
        "width": DEFAULT_SIZE[0],
        "height": DEFAULT_SIZE[1],
    }


def default_light(camera: dict, centre) -> dict:
    """The default point light near ``camera``: at p = o + (|t - o| / 4) u (origin o, target t,
    unit up u), intensity |p - c|^2 x DEFAULT_IRRADIANCE W/sr, so that a surface at the
    bounding-box centre c facing it receives 1 W/m^2."""
    o = np.asarray(camera["origin"], float)
    t = np.asarray(camera["target"], float)
    up = np.asarray(camera.get("up", [0.0, 1.0, 0.0]), float)
    up = up / (np.linalg.norm(up) or 1.0)
    position = o + np.linalg.norm(t - o) / 4.0 * up
    intensity = float(np.sum((position - np.asarray(centre, float)) ** 2)) * DEFAULT_IRRADIANCE
    return {"type": "point", "position": _rounded(position), "intensity": round(intensity, 6)}


def _check_memory(path: Path, memory_limit: int | None) -> None:
    """A :class:`SceneError` if reading the OBJ at ``path`` would not fit in memory."""
    try:
        size = path.stat().st_size
    except OSError:
        return  # the reader says what is wrong with it
    words = over_limit(size * OBJ_IMPORT_BYTES_PER_FILE_BYTE, memory_limit)
    if words is not None:
        raise SceneError(
            path, [f"found an OBJ of {size / 1e6:.1f} MB: reading it needs an {words}"]
        )


def overlay_path(path) -> Path:
    """Where the overlay of ``scene.obj`` is: ``scene.overlay.toml`` beside it."""
    path = Path(path)
    return path.with_name(path.stem + OVERLAY_SUFFIX)


def read_overlay(path) -> dict | None:
    """The overlay of the OBJ at ``path`` as a dict, None if there is none; a
    :class:`SceneError` naming the overlay if it is not valid TOML."""
    where = overlay_path(path)
    if not where.is_file():
        return None
    try:
        text = where.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise SceneError(where, [f"not UTF-8 text: {exc}"]) from None
    return load_toml(text, where)


def _unknown(keys, allowed, where: str) -> list:
    """One message per key of ``keys`` not in ``allowed`` (``where``: the table, '' at the top)."""
    at = f" at {where}" if where else ""
    return [
        f"unknown key {k!r}{at} (expected one of: {', '.join(allowed)})"
        for k in sorted(set(keys) - set(allowed))
    ]


def apply_overlay(document: dict, overlay: dict, *, where) -> dict:
    """``document`` with ``overlay`` applied (see the module docstring), a new dict;
    a :class:`SceneError` at ``where`` (the overlay file) listing every unknown key or
    material and every table that is not one."""
    doc = {
        k: (dict(v) if isinstance(v, dict) else list(v) if isinstance(v, list) else v)
        for k, v in document.items()
    }
    doc["materials"] = {k: dict(v) for k, v in document["materials"].items()}
    problems = _unknown(overlay, _OVERLAY_KEYS, "")
    for key, allowed in (("camera", _CAMERA_KEYS), ("render", _RENDER_KEYS)):
        if key in overlay:
            if not isinstance(overlay[key], dict):
                problems.append(f"{key}: found {overlay[key]!r}, expected a table")
            else:
                problems += _unknown(overlay[key], allowed, key)
                doc[key] = {**doc.get(key, {}), **overlay[key]}
    for key in ("description", "name"):
        if key in overlay:
            if isinstance(overlay[key], str):
                doc[key] = overlay[key]
            else:
                problems.append(f"{key}: found {overlay[key]!r}, expected a string")
    if "lights" in overlay:
        lights = overlay["lights"]
        if not isinstance(lights, list) or not all(
            isinstance(x, dict) and "type" in x for x in lights
        ):
            problems.append("lights: expected an array of tables ([[lights]]), each with a type")
        else:
            doc["lights"] = doc["lights"] + [dict(x) for x in lights]
    if "materials" in overlay:
        materials = overlay["materials"]
        if not isinstance(materials, dict):
            problems.append(f"materials: found {materials!r}, expected a table")
        else:
            for name, values in materials.items():
                if name not in doc["materials"]:
                    problems.append(
                        f"unknown material {name!r} at materials.{name} (the imported materials: "
                        f"{', '.join(sorted(doc['materials']))})"
                    )
                elif not isinstance(values, dict):
                    problems.append(f"materials.{name}: found {values!r}, expected a table")
                else:
                    problems += _unknown(values, _MATERIAL_KEYS, f"materials.{name}")
                    doc["materials"][name].update(values)
    if problems:
        raise SceneError(where, problems)
    return doc


# ----------------------------------------------------------------------------
# The importer
# ----------------------------------------------------------------------------


#: Peak memory of reading an OBJ (:func:`read_obj` and the meshes), per byte of
#: the file: measured 484 MiB (``ru_maxrss``) for a 37.4 MB OBJ of 1 M
#: triangles, 13.6 B a byte.
OBJ_IMPORT_BYTES_PER_FILE_BYTE = 14


def import_obj(
    path, overlay: dict | None = None, *, allow_outside=False, memory_limit: int | None = None
) -> ImportResult:
    """Import the OBJ at ``path`` and its MTL files as an :class:`ImportResult`.

    ``overlay``: the parsed ``<stem>.overlay.toml`` (:func:`read_overlay`), applied
    after the import; ``allow_outside``: read ``mtllib`` and texture files outside the
    OBJ's folder; ``memory_limit`` (bytes, ``--memory-limit``; default
    ``$LIGHTING_COMPARE_MEMORY_LIMIT``, else the memory available): an OBJ whose
    reading would need more, by its size (:data:`OBJ_IMPORT_BYTES_PER_FILE_BYTE`),
    is refused before it is read. Rules, defaults and errors: the module docstring.
    """
    path = Path(path)
    _check_memory(path, memory_limit)
    obj = read_obj(path)
    folder = path.parent
    rows = list(obj.rows)
    files = [str(path)]
    library = _read_libraries(obj, path, allow_outside, rows, files)

    order = np.argsort(obj.triangle_material, kind="stable")  # triangles by material, in file order
    used, begin = np.unique(obj.triangle_material[order], return_index=True)
    end = np.append(begin[1:], len(order))
    names = [None if m < 0 else obj.material_names[m] for m in used]  # None: before any usemtl
    keys = _keys(["default" if n is None else n for n in names])
    materials, shapes, lights, meshes = {}, [], [], {}
    ka_rows = {}  # material key -> index in rows of its row, where Ka was assumed ka = kd
    used_v = np.zeros(len(obj.positions), bool)
    used_v[obj.corner_v] = True
    lo, hi = obj.positions[used_v].min(axis=0), obj.positions[used_v].max(axis=0)
    for m, name, key, b, e in zip(used, names, keys, begin, end):
        mask = order[b:e]  # this material's triangles
        label = "the faces before any usemtl" if name is None else f"the faces of {name}"
        if m < 0:
            kind, value = "material", {"kd": [DEFAULT_KD] * 3}
            rows.append(
                MappingRow(
                    f"faces before any usemtl ({path.name})",
                    f"materials.{key}: kd {DEFAULT_KD}",
                    "approximated",
                    "no material: grey",
                )
            )
        elif name in library:
            kind, value, mat_rows, ka_absent = _material(
                library[name], key, folder, allow_outside, files
            )
            if ka_absent:
                ka_rows[key] = len(rows)
            rows += mat_rows
        else:
            kind, value = "material", {"kd": [DEFAULT_KD] * 3}
            rows.append(
                MappingRow(
                    f"usemtl {name} ({path.name}:{obj.material_lines[m]})",
                    f"materials.{key}: kd {DEFAULT_KD}",
                    "approximated",
                    "no MTL defines this material: grey",
                )
            )
        file = f"meshes/{key}.ply"
        mesh, notes = _mesh(obj, mask, f"materials.{key}")
        meshes[file] = mesh
        rows += [MappingRow(label, f"{file}", "dropped", note) for note in notes]
        shape = {"type": "mesh", "file": file}
        if mesh.normals is None:
            if obj.triangle_smooth[mask].any():
                rows.append(
                    MappingRow(
                        f"s (smoothing groups) of {label}",
                        file,
                        "approximated",
                        "no vn: Mitsuba computes smooth vertex normals over shared vertices; "
                        "smoothing-group boundaries are not kept",
                    )
                )
            else:
                shape["face_normals"] = True
        if kind == "light":
            lights.append({"type": "area", "radiance": value, "shape": shape})
        else:
            materials[key] = value
            shapes.append(
                {"type": "mesh", "material": key, **{k: v for k, v in shape.items() if k != "type"}}
            )
    for name, entry in library.items():
        if name not in names:
            rows.append(
                MappingRow(
                    f"newmtl {name} ({entry.file.name}:{entry.line})",
                    "nothing",
                    "dropped",
                    "no face uses it",
                )
            )
    if not materials:
        raise SceneError(
            path,
            ["every face belongs to an emissive material (Ke): nothing for the light to fall on"],
        )

    triangles = len(obj.triangles)
    coverage = side_coverage(obj.positions, obj.corner_v[obj.triangles], lo, hi)
    side = open_side(coverage)
    document = {
        "description": (
            f"Imported from {path.name} (Wavefront OBJ + MTL): {triangles} triangles, "
            f"{len(materials)} materials, {len(lights)} area lights."
        ),
        "camera": default_camera(lo, hi, side or "+z"),
        "render": dict(DEFAULT_RENDER),
        "materials": materials,
        "shapes": shapes,
        "lights": lights,
    }
    if overlay is not None:
        document = apply_overlay(document, overlay, where=overlay_path(path))
        files.append(str(overlay_path(path)))  # an input: never written over
        rows.append(
            MappingRow(
                f"overlay ({overlay_path(path).name})",
                ", ".join(sorted(overlay)) or "nothing",
                "exact",
            )
        )
    given = sorted((overlay or {}).get("camera", {}))
    if {"origin", "target"} <= set(given):
        rows.append(
            MappingRow(f"camera ({path.name} has none)", "camera: from the overlay", "exact")
        )
    else:
        covered = ", ".join(f"{k} {100 * coverage[k]:.0f} %" for k in SIDES)
        seen = (
            f"looking into the bounding box from {side}, the first of its open sides in the "
            f"order {' '.join(SIDES)}"
            if side
            else "no side of the bounding box is open: framed from outside, from +z"
        )
        rows.append(
            MappingRow(
                f"camera ({path.name} has none)",
                "camera: the default framing"
                + (f", overlay keys {', '.join(given)}" if given else ""),
                "approximated",
                f"{seen} (covered, of a {FRAMING_GRID} x {FRAMING_GRID} grid per side: "
                f"{covered}; open below {100 * OPEN_COVERAGE:.0f} %)"
                + (f", raised {FRAMING_ELEVATION:g} degrees" if side not in ("+y", "-y") else "")
                + f", fov {FRAMING_FOV:g}, {DEFAULT_SIZE[0]} x {DEFAULT_SIZE[1]}; "
                f"to choose the view, write {overlay_path(path).name} beside it "
                "with a [camera] table (origin, target, fov, width, height)",
            )
        )
    ambient = [x["type"] for x in document["lights"] if x["type"] in _AMBIENT_LIGHTS]
    for key, at in ka_rows.items():
        if "ka" in document["materials"].get(key, {}):
            continue  # the overlay gives it
        rows[at] = _ka_assumed(rows[at], ambient[0] if ambient else None)
    if not document["lights"]:
        light = default_light(document["camera"], (lo + hi) / 2.0)
        document["lights"] = [light]
        rows.append(
            MappingRow(
                f"lights ({path.name} has no emissive material, no overlay light)",
                f"lights[0]: point light at {light['position']}, intensity {light['intensity']}",
                "approximated",
                "a default light near the camera: 1 W/m^2 at the bounding-box centre",
            )
        )
    return ImportResult(
        document=document,
        meshes=meshes,
        rows=tuple(rows),
        source=str(path),
        format="obj",
        files=tuple(dict.fromkeys(files)),
    )
