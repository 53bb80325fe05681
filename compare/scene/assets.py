"""What Mitsuba's own loaders accept: mesh files and conductor data.

Step 2 of loading a scene (:mod:`compare.scene.load`) asks these questions so
that ``check`` refuses what a render would refuse:

- :func:`mesh_problems`: the mesh file loaded by Mitsuba's ``obj`` / ``ply``
  plugin, then its buffers checked (at least one triangle, finite vertex
  positions and normals, face indices below the vertex count). Mitsuba's PLY
  loader does not check face indices (an index past the vertex buffer reads
  garbage or crashes the process), so a PLY file is first read here
  (:func:`read_ply`) and refused before Mitsuba sees it. Mitsuba is loaded
  only when a scene has a mesh.
- :func:`conductor_names`: the names Mitsuba's ``roughconductor`` has
  complex IOR data for (its ``data/ior`` folder), plus ``none``.
- :func:`arrays_problems`: the same checks on an importer's in-memory mesh.
- :func:`texture_stats`: a kd texture loaded by Mitsuba's ``bitmap`` /
  ``checkerboard`` plugin, its mean and maximum; :func:`bsdf_problems`: a
  user's own BSDF (an imported scene's) loaded by Mitsuba.
- Before any of these decodes a file, what it will need in memory is known
  from the file's header alone (:func:`image_header`: width, height,
  channels and bytes per channel of a PNG, JPEG, OpenEXR, Radiance HDR, PFM,
  PPM, BMP or TGA; :func:`ply_counts`: a PLY's vertex and face counts) or its
  size (an OBJ): :func:`texture_read_bytes`, :func:`mesh_read_bytes`, and
  what a render keeps, :func:`texture_render_bytes`, :func:`mesh_render_bytes`
  (:mod:`compare.analysis.budget` adds those to its estimates).

Messages are one line each, without the field path (the caller adds it).
"""

from __future__ import annotations

import functools
import importlib.util
import math
import os
import re
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from compare import backend
from compare.scene.mitsuba_errors import mitsuba_error_text

__all__ = [
    "mesh_problems",
    "read_ply",
    "conductor_names",
    "PlyError",
    "arrays_problems",
    "texture_plugin",
    "texture_stats",
    "bsdf_problems",
    "mitsuba_dict",
    "mesh_buffers",
    "ImageHeader",
    "image_header",
    "ply_counts",
    "texture_read_bytes",
    "texture_render_bytes",
    "mesh_read_bytes",
    "mesh_render_bytes",
    "GIB",
    "MEMORY_LIMIT_ENV",
    "BudgetError",
    "available_bytes",
    "parse_gib",
    "gib_text",
    "memory_limit",
    "over_limit",
]


# ----------------------------------------------------------------------------
# Conductors
# ----------------------------------------------------------------------------


@functools.lru_cache(maxsize=1)
def conductor_names() -> tuple:
    """Sorted names with both ``NAME.eta.spd`` and ``NAME.k.spd`` in Mitsuba's
    ``data/ior`` folder, then ``none`` (a perfect mirror); found without
    importing Mitsuba. Empty if the folder cannot be found."""
    spec = importlib.util.find_spec("mitsuba")  # once imported, Mitsuba's spec is an alias's
    folders = [Path(spec.origin).parent / "data" / "ior"] if spec and spec.origin else []
    for folder in folders:
        eta = {p.name[: -len(".eta.spd")] for p in folder.glob("*.eta.spd")}
        k = {p.name[: -len(".k.spd")] for p in folder.glob("*.k.spd")}
        if eta & k:
            return tuple(sorted(eta & k, key=str.lower)) + ("none",)
    return ()


# ----------------------------------------------------------------------------
# The memory limit (compare.analysis.budget re-exports these and estimates
# the work; the scene stage reads its files within the same limit)
# ----------------------------------------------------------------------------

GIB = 1 << 30
#: The environment variable that sets the limit (GiB) when ``--memory-limit`` is not given.
MEMORY_LIMIT_ENV = "LIGHTING_COMPARE_MEMORY_LIMIT"


class BudgetError(ValueError):
    """The estimated memory of some work exceeds the limit, or a limit is not
    a number of GiB (bad input: exit 2). The message is one line: what, the
    estimate, the limit, how to override."""

    bad_input = True


def gib_text(n: float) -> str:
    """Bytes as GiB for a message: one decimal, more digits below 0.1 GiB."""
    g = n / GIB
    return f"{g:.1f} GiB" if g >= 0.1 else f"{g:.2g} GiB"


def available_bytes() -> int | None:
    """Memory the machine can give now, in bytes: /proc/meminfo's
    ``MemAvailable``, else ``os.sysconf`` free pages x page size; None when
    neither is known (then nothing is refused)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024  # kB
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (OSError, ValueError, AttributeError):
        return None


def parse_gib(text, *, what: str | None = "--memory-limit") -> int:
    """A memory limit given in GiB (a finite number > 0, e.g. ``"4"`` or
    ``"0.5"``) as bytes; :class:`BudgetError` (a ValueError) otherwise, its
    message starting with ``what`` (None: without it, for argparse)."""
    try:
        value = float(str(text).strip())
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0) or value * GIB > 2.0**63:
        reason = f"found {str(text)!r}, expected a number of GiB > 0 (1 GiB = 2^30 bytes)"
        raise BudgetError(reason if what is None else f"{what}: {reason}")
    return int(value * GIB)


def memory_limit(limit: int | None = None, *, source: str | None = None, available=None) -> tuple:
    """(the limit in bytes or None, how a message names it): ``limit`` (bytes,
    ``--memory-limit``; ``source`` names it otherwise), else
    ``$LIGHTING_COMPARE_MEMORY_LIMIT`` in GiB, else ``available()`` (default
    :func:`available_bytes`); (None, "") when none is known (then nothing is
    refused)."""
    if limit is None and os.environ.get(MEMORY_LIMIT_ENV, "").strip():
        limit = parse_gib(os.environ[MEMORY_LIMIT_ENV], what=MEMORY_LIMIT_ENV)
        source = MEMORY_LIMIT_ENV
    if limit is None:
        limit = (available or available_bytes)()
        if limit is None:
            return None, ""
        return limit, f"the {gib_text(limit)} available (--memory-limit GIB to override)"
    return limit, f"the {source or '--memory-limit'} of {gib_text(limit)} (raise it to override)"


def over_limit(
    nbytes: int, limit: int | None = None, *, source: str | None = None, available=None
) -> str | None:
    """None when ``nbytes`` fits the limit (:func:`memory_limit`), else the
    words of a refusal: ``estimated 2.0 GiB, more than the --memory-limit of
    1.0 GiB (raise it to override)``."""
    bound, words = memory_limit(limit, source=source, available=available)
    if bound is None or nbytes <= bound:
        return None
    return f"estimated {gib_text(nbytes)}, more than {words}"


# ----------------------------------------------------------------------------
# Headers: what a file will need in memory, before it is decoded
# ----------------------------------------------------------------------------


@dataclass(frozen=True)
class ImageHeader:
    """An image file's size from its header: ``width`` x ``height`` pixels of
    ``channels`` channels of ``channel_bytes`` bytes each, as decoded
    (a palette PNG decodes to 3 channels of 1 byte); ``format`` its name."""

    format: str
    width: int
    height: int
    channels: int
    channel_bytes: int

    @property
    def pixels(self) -> int:
        return self.width * self.height

    @property
    def decoded_bytes(self) -> int:
        """width x height x channels x bytes: the image as its format decodes it."""
        return self.pixels * self.channels * self.channel_bytes

    def __str__(self) -> str:
        return (
            f"a {self.width} x {self.height} {self.format} of {self.channels} channel"
            f"{'s' if self.channels != 1 else ''} x {8 * self.channel_bytes} bits"
        )


#: Bytes read from the start of a file for its header (a JPEG's frame header
#: may follow large EXIF / ICC segments: they are skipped by their lengths).
_HEAD_BYTES = 1 << 16

_PNG_CHANNELS = {0: 1, 2: 3, 3: 3, 4: 2, 6: 4}  # by colour type (3: palette, decoded to RGB)
#: JPEG start-of-frame markers (SOF0-SOF15 except DHT, JPG and DAC).
_JPEG_SOF = set(range(0xC0, 0xD0)) - {0xC4, 0xC8, 0xCC}


def _png(f) -> ImageHeader:
    head = f.read(33)
    if len(head) < 33 or head[12:16] != b"IHDR":
        raise ValueError("its PNG header has no IHDR chunk")
    width, height, depth, colour = struct.unpack(">IIBB", head[16:26])
    if colour not in _PNG_CHANNELS or depth not in (1, 2, 4, 8, 16):
        raise ValueError(f"its PNG header is not valid (bit depth {depth}, colour type {colour})")
    return ImageHeader("PNG", width, height, _PNG_CHANNELS[colour], 2 if depth == 16 else 1)


def _jpeg(f) -> ImageHeader:
    f.read(2)
    while True:
        marker = f.read(2)
        if len(marker) < 2 or marker[0] != 0xFF:
            raise ValueError("its JPEG header has no frame header (SOF)")
        if marker[1] in (0xD8, 0x01) or 0xD0 <= marker[1] <= 0xD7:  # markers without a length
            continue
        length = f.read(2)
        if len(length) < 2:
            raise ValueError("its JPEG header ends before its frame header")
        size = struct.unpack(">H", length)[0]
        if marker[1] in _JPEG_SOF:
            body = f.read(6)
            if len(body) < 6:
                raise ValueError("its JPEG frame header is cut short")
            precision, height, width, components = struct.unpack(">BHHB", body)
            return ImageHeader("JPEG", width, height, components, 2 if precision > 8 else 1)
        f.seek(size - 2, 1)


#: OpenEXR pixel types: 0 UINT (4 B), 1 HALF (2 B), 2 FLOAT (4 B).
_EXR_BYTES = {0: 4, 1: 2, 2: 4}


def _exr(f) -> ImageHeader:
    """The first part's ``dataWindow`` and ``channels`` (OpenEXR's file layout:
    magic, version, then ``name\\0 type\\0 size value`` attributes until a 0 byte)."""
    head = f.read(_HEAD_BYTES)
    pos, window, channels = 8, None, None
    while pos < len(head) and head[pos] != 0:
        name_end = head.find(b"\0", pos)
        type_end = head.find(b"\0", name_end + 1)
        if name_end < 0 or type_end < 0 or type_end + 5 > len(head):
            break
        name = head[pos:name_end]
        (size,) = struct.unpack("<i", head[type_end + 1 : type_end + 5])
        value = head[type_end + 5 : type_end + 5 + size]
        if name == b"dataWindow" and len(value) == 16:
            window = struct.unpack("<4i", value)
        elif name == b"channels":
            channels, at = [], 0
            while at < len(value) and value[at] != 0:
                end = value.find(b"\0", at)
                if end < 0 or end + 17 > len(value):
                    break
                (kind,) = struct.unpack("<i", value[end + 1 : end + 5])
                channels.append(_EXR_BYTES.get(kind, 4))
                at = end + 17
        pos = type_end + 5 + size
    if window is None or not channels:
        raise ValueError("its OpenEXR header has no dataWindow or no channels")
    x0, y0, x1, y1 = window
    return ImageHeader(
        "OpenEXR", max(0, x1 - x0 + 1), max(0, y1 - y0 + 1), len(channels), max(channels)
    )


def _radiance(f) -> ImageHeader:
    """Radiance RGBE: text lines, an empty line, then the resolution (``-Y H +X W``)."""
    head = f.read(_HEAD_BYTES).split(b"\n")
    for i, line in enumerate(head):
        if not line.strip() and i + 1 < len(head):
            tok = head[i + 1].split()
            if len(tok) == 4 and tok[0][1:] in (b"Y", b"X") and tok[2][1:] in (b"Y", b"X"):
                a, b = int(tok[1]), int(tok[3])
                width, height = (b, a) if tok[0][1:] == b"Y" else (a, b)
                # RGBE: 4 bytes a pixel in the file, decoded to float32 RGB
                return ImageHeader("Radiance HDR", width, height, 3, 4)
            break
    raise ValueError("its Radiance HDR header has no resolution line")


def _netpbm(f) -> ImageHeader:
    """PFM (``PF``/``Pf``, W H, scale) or PPM / PGM (``P6``/``P5``/``P3``, W H, maxval)."""
    text = f.read(4096)
    tokens = re.sub(rb"#[^\n]*", b" ", text).split()
    if len(tokens) < 4:
        raise ValueError("its header is cut short")
    magic = tokens[0]
    width, height = int(tokens[1]), int(tokens[2])
    if magic in (b"PF", b"Pf"):
        return ImageHeader("PFM", width, height, 3 if magic == b"PF" else 1, 4)
    wide = int(tokens[3]) > 255
    return ImageHeader("PPM", width, height, 1 if magic == b"P5" else 3, 2 if wide else 1)


def _bmp(f) -> ImageHeader:
    head = f.read(30)
    if len(head) < 30:
        raise ValueError("its BMP header is cut short")
    width, height = struct.unpack("<ii", head[18:26])
    (bits,) = struct.unpack("<H", head[28:30])
    return ImageHeader("BMP", abs(width), abs(height), 4 if bits == 32 else 3, 1)


def _tga(f) -> ImageHeader:
    head = f.read(18)
    if len(head) < 18:
        raise ValueError("its TGA header is cut short")
    width, height, bits = struct.unpack("<HHB", head[12:17])
    return ImageHeader("TGA", width, height, max(1, bits // 8), 1)


def image_header(path) -> ImageHeader | None:
    """The size of the image file ``path`` from its header alone (nothing is
    decoded), by its first bytes as Mitsuba's ``Bitmap`` tells the formats
    apart (a ``.tga`` by its suffix); None for a file of none of these
    formats (Mitsuba's loader then says what it makes of it). ``ValueError``
    (one line) for a header that cannot be read."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            magic = f.read(10)
            f.seek(0)
            try:
                if magic.startswith(b"\x89PNG\r\n\x1a\n"):
                    return _png(f)
                if magic.startswith(b"\xff\xd8"):
                    return _jpeg(f)
                if magic.startswith(b"\x76\x2f\x31\x01"):
                    return _exr(f)
                if magic.startswith(b"#?"):
                    return _radiance(f)
                if magic[:2] in (b"PF", b"Pf", b"P6", b"P5", b"P3"):
                    return _netpbm(f)
                if magic.startswith(b"BM"):
                    return _bmp(f)
                if path.suffix.lower() == ".tga":
                    return _tga(f)
            except (struct.error, ValueError, IndexError) as exc:
                reason = str(exc) if isinstance(exc, ValueError) and str(exc) else ""
                raise ValueError(reason or "its image header cannot be read") from None
    except OSError as exc:
        raise ValueError(f"cannot be read ({exc.strerror or exc})") from None
    return None


#: Bytes per texel of the float32 RGB copy that :func:`texture_stats` reads a
#: texture into (Mitsuba's ``Bitmap.convert``), and of the float32 texture a
#: compiled scene holds (Mitsuba's ``bitmap`` plugin: 3 channels, 1 for a grey
#: image). Measured (``ru_maxrss``, a 4000 x 4000 8-bit RGB PNG, Mitsuba
#: 3.9.1): reading it for its statistics peaked 229 MiB above the process =
#: 15.0 B a texel = its 3 decoded bytes + 12; the plugin alone held 171 MiB.
TEXTURE_FLOAT_BYTES = 4


def _texture_channels(header: ImageHeader) -> int:
    return 1 if header.channels <= 2 else 3


def texture_read_bytes(header: ImageHeader) -> int:
    """The peak memory (bytes) of reading a texture for its statistics
    (:func:`texture_stats`): the image as decoded (width x height x channels
    x bytes) plus its float32 RGB copy."""
    return header.decoded_bytes + header.pixels * 3 * TEXTURE_FLOAT_BYTES


def texture_render_bytes(header: ImageHeader) -> int:
    """What one compiled scene holds of a texture (bytes): Mitsuba's float32
    texels, 3 channels (1 for a grey image)."""
    return header.pixels * _texture_channels(header) * TEXTURE_FLOAT_BYTES


#: Measured (``ru_maxrss``; a 708 x 708 grid, 501264 vertices and 999698
#: triangles, Mitsuba 3.9.1): checking the 37.4 MB OBJ (Mitsuba's loader, then
#: its buffers as numpy) peaked 129 MiB above the process, 3.6 B a byte of the
#: file; the 19.0 MB binary PLY (read here, then by Mitsuba) 90 MiB, within
#: PLY_READ_BYTES_PER_VERTEX V + PLY_READ_BYTES_PER_FACE F = 112 MB. A compile
#: holds (Mitsuba's buffers, Embree's BVH) 152 MiB of the OBJ, 4.3 B a byte,
#: and 185 MiB of the PLY: PLY_RENDER_BYTES_PER_VERTEX V +
#: PLY_RENDER_BYTES_PER_FACE F = 192 MB.
OBJ_READ_BYTES_PER_FILE_BYTE = 4
PLY_READ_BYTES_PER_VERTEX = 72
PLY_READ_BYTES_PER_FACE = 76
OBJ_RENDER_BYTES_PER_FILE_BYTE = 5
PLY_RENDER_BYTES_PER_VERTEX = 24
PLY_RENDER_BYTES_PER_FACE = 180


def ply_counts(path) -> tuple[int, int]:
    """(vertices, faces) a PLY file's header declares, from the header alone;
    :class:`PlyError` if it cannot be read."""
    with open(path, "rb") as f:
        head = f.read(_HEAD_BYTES)
    _, elements, _ = _ply_header(head)
    counts = {name: count for name, count, _ in elements}
    return counts.get("vertex", 0), counts.get("face", 0)


def _mesh_size(path) -> tuple[str, int, int]:
    """("ply", vertices, faces) from a PLY's header, or ("obj", file bytes, 0)."""
    path = Path(path)
    if path.suffix.lower() == ".ply":
        try:
            vertices, faces = ply_counts(path)
            return "ply", vertices, faces
        except (PlyError, OSError):
            pass  # an unreadable header: its size stands in (the checks name the fault)
    return "obj", path.stat().st_size, 0


def mesh_read_bytes(path) -> int:
    """The peak memory (bytes) of checking the mesh file ``path``
    (:func:`mesh_problems`): from a PLY's vertex and face counts (its header),
    from an OBJ's size."""
    kind, a, b = _mesh_size(path)
    if kind == "ply":
        return a * PLY_READ_BYTES_PER_VERTEX + b * PLY_READ_BYTES_PER_FACE
    return a * OBJ_READ_BYTES_PER_FILE_BYTE


def mesh_render_bytes(path) -> int:
    """What one compiled scene holds of the mesh file ``path`` (bytes):
    Mitsuba's buffers and Embree's BVH, from a PLY's counts or an OBJ's size."""
    kind, a, b = _mesh_size(path)
    if kind == "ply":
        return a * PLY_RENDER_BYTES_PER_VERTEX + b * PLY_RENDER_BYTES_PER_FACE
    return a * OBJ_RENDER_BYTES_PER_FILE_BYTE


# ----------------------------------------------------------------------------
# PLY
# ----------------------------------------------------------------------------


class PlyError(ValueError):
    """A PLY file that cannot be read (message: what is wrong)."""


_PLY_TYPES = {
    "char": "i1",
    "int8": "i1",
    "uchar": "u1",
    "uint8": "u1",
    "short": "i2",
    "int16": "i2",
    "ushort": "u2",
    "uint16": "u2",
    "int": "i4",
    "int32": "i4",
    "uint": "u4",
    "uint32": "u4",
    "float": "f4",
    "float32": "f4",
    "double": "f8",
    "float64": "f8",
    "long": "i8",
    "int64": "i8",
    "ulong": "u8",
    "uint64": "u8",
    "half": "f2",
    "float16": "f2",
}
_FACE_LISTS = ("vertex_indices", "vertex_index")


def _ply_header(data: bytes):
    if not data.startswith(b"ply"):
        raise PlyError("not a PLY file (its first line is not 'ply')")
    end = re.search(rb"^end_header[ \t]*\r?\n", data, re.MULTILINE)
    if end is None:
        raise PlyError("not a PLY file (no 'end_header' line)")
    try:
        lines = data[: end.start()].decode("ascii").splitlines()[1:]
    except UnicodeDecodeError:
        raise PlyError("its PLY header is not ASCII text") from None
    fmt, elements = None, []
    for line in lines:
        tok = line.split()
        try:
            if not tok or tok[0] in ("comment", "obj_info"):
                continue
            if tok[0] == "format":
                fmt = tok[1]
            elif tok[0] == "element":
                elements.append((tok[1], int(tok[2]), []))
            elif tok[0] == "property" and tok[1] == "list":
                elements[-1][2].append((tok[4], _PLY_TYPES[tok[2]], _PLY_TYPES[tok[3]]))
            elif tok[0] == "property":
                elements[-1][2].append((tok[2], _PLY_TYPES[tok[1]], None))
            else:
                raise ValueError
        except (IndexError, KeyError, ValueError):
            raise PlyError(f"its PLY header line {line.strip()!r} is not valid") from None
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise PlyError(
            f"its PLY format {fmt!r} is not ascii, binary_little_endian or binary_big_endian"
        )
    if any(count < 0 for _, count, _ in elements):
        raise PlyError("its PLY header declares a negative element count")
    return fmt, elements, data[end.end() :]


def _row_layout(props, counts):
    """The fields of one row's numpy dtype, given each list property's count."""
    fields = []
    for (name, kind, item), n in zip(props, counts):
        if item is None:
            fields.append((name, kind))
        else:
            fields += [(name + ".count", kind), (name, item, (n,))]
    return fields


def _read_binary(body, offset, props, count, order):
    """(rows as a structured array or a list of dicts, new offset)."""

    def dtype(counts):
        return np.dtype([(n, order + k, *shape) for n, k, *shape in _row_layout(props, counts)])

    lists = [i for i, p in enumerate(props) if p[2] is not None]
    if count == 0:
        return [], offset
    if count * sum(np.dtype(kind).itemsize for _, kind, _ in props) > len(body) - offset:
        raise PlyError("it ends before the data its PLY header declares")
    counts = []
    pos = offset
    for _, kind, item in props:  # the first row fixes the layout
        if item is None:
            pos += np.dtype(kind).itemsize
        else:
            if pos + np.dtype(kind).itemsize > len(body):
                raise PlyError("it ends before the data its PLY header declares")
            n = int(np.frombuffer(body, order + kind, 1, pos)[0])
            counts.append(n)
            pos += np.dtype(kind).itemsize + n * np.dtype(item).itemsize
    full = [counts[lists.index(i)] if i in lists else 0 for i in range(len(props))]
    dt = dtype(full) if min(full, default=0) >= 0 else None
    if dt is not None and offset + count * dt.itemsize <= len(body):
        rows = np.frombuffer(body, dt, count, offset)
        if all((rows[props[i][0] + ".count"] == full[i]).all() for i in lists):
            return rows, offset + count * dt.itemsize
    rows, pos = [], offset  # lists of varying length: row by row
    for _ in range(count):
        row = {}
        for name, kind, item in props:
            size = np.dtype(kind).itemsize
            if pos + size > len(body):
                raise PlyError("it ends before the data its PLY header declares")
            value = np.frombuffer(body, order + kind, 1, pos)[0]
            pos += size
            if item is not None:
                n, size = int(value), np.dtype(item).itemsize
                if n < 0 or pos + n * size > len(body):
                    raise PlyError("it ends before the data its PLY header declares")
                value = np.frombuffer(body, order + item, n, pos)
                pos += n * size
            row[name] = value
        rows.append(row)
    return rows, pos


def _read_ascii(tokens, offset, props, count):
    """(rows as one dict of columns or a list of dicts, new offset)."""
    lists = [p for p in props if p[2] is not None]
    try:
        if not lists or (len(props) == 1 and count and offset < len(tokens)):
            n = int(tokens[offset]) if lists else 0  # the first row fixes the layout
            width = 1 + n if lists else len(props)
            block = tokens[offset : offset + count * width]
            if len(block) == count * width:
                values = np.array(block, dtype=float).reshape(count, width)
                if not lists:
                    return {p[0]: values[:, i] for i, p in enumerate(props)}, offset + count * width
                if (values[:, 0] == n).all():
                    return {props[0][0]: values[:, 1:].astype(np.int64)}, offset + count * width
            elif not lists:
                raise IndexError
        rows, pos = [], offset
        for _ in range(count):
            row = {}
            for name, _, item in props:
                if item is None:
                    row[name] = float(tokens[pos])
                    pos += 1
                else:
                    n = int(tokens[pos])
                    row[name] = np.array(tokens[pos + 1 : pos + 1 + n], dtype=np.int64)
                    if n < 0 or len(row[name]) < n:
                        raise IndexError
                    pos += 1 + n
            rows.append(row)
    except IndexError:
        raise PlyError("it ends before the data its PLY header declares") from None
    except (ValueError, OverflowError):
        raise PlyError("its PLY data holds a value that is not a number") from None
    return rows, pos


def _column(rows, name):
    """One property of an element's rows: an array (one row per entry) or a list of arrays."""
    if isinstance(rows, (dict, np.ndarray)):
        return rows[name]
    return [r[name] for r in rows]


def read_ply(data: bytes):
    """``(positions, normals, indices, triangles)`` of a PLY file's bytes:
    vertex positions (N, 3), vertex normals (N, 3) or None, every face's
    vertex indices in one flat int64 array, and the number of triangles the
    faces make (a face of k vertices makes k - 2).

    Reads ASCII and binary PLY, every element (to find where each starts),
    keeping ``vertex`` (x, y, z, nx, ny, nz) and ``face`` (``vertex_indices``
    or ``vertex_index``). Raises :class:`PlyError` saying what is wrong.
    """
    try:
        return _read_ply(data)
    except PlyError:
        raise
    except (ValueError, TypeError, OverflowError) as exc:  # e.g. two properties of one name
        raise PlyError(f"its PLY data cannot be read ({exc})") from None


def _read_ply(data: bytes):
    fmt, elements, body = _ply_header(data)
    tokens = body.split() if fmt == "ascii" else None
    order = "<" if fmt == "binary_little_endian" else ">"
    pos, found = 0, {}
    for name, count, props in elements:
        if fmt == "ascii":
            rows, pos = _read_ascii(tokens, pos, props, count)
        else:
            rows, pos = _read_binary(body, pos, props, count, order)
        found[name] = (rows, [p[0] for p in props])

    def vectors(names):
        rows, props = found.get("vertex", ([], []))
        if not all(n in props for n in names):
            return None
        return np.stack(
            [np.asarray(_column(rows, n), dtype=float).reshape(-1) for n in names], axis=1
        )

    positions = vectors(("x", "y", "z"))
    if positions is None:
        raise PlyError("its PLY header declares no vertex element with x, y, z")
    normals = vectors(("nx", "ny", "nz"))
    rows, props = found.get("face", ([], []))
    key = next((k for k in _FACE_LISTS if k in props), None)
    if key is None:
        if len(rows):
            raise PlyError("its PLY faces have no vertex_indices list")
        return positions, normals, np.zeros(0, np.int64), 0
    faces = _column(rows, key)
    if isinstance(faces, np.ndarray):  # one length for every face
        faces = faces.astype(np.int64)
        return positions, normals, faces.ravel(), len(faces) * max(0, faces.shape[1] - 2)
    flat = np.concatenate(faces) if faces else np.zeros(0, np.int64)
    return positions, normals, flat.astype(np.int64), int(sum(max(0, len(f) - 2) for f in faces))


# ----------------------------------------------------------------------------
# Mesh files
# ----------------------------------------------------------------------------


def _buffer_problems(positions, normals, indices, triangles, shown) -> list[str]:
    """Checks shared by the PLY reader and Mitsuba's loaded buffers."""
    n_vertices = len(positions)
    if n_vertices == 0 or triangles == 0:
        return [f"found {shown} with no triangles, expected a mesh with at least one triangle"]
    problems = []
    if not np.isfinite(positions).all():
        problems.append(
            f"found {shown} with non-finite vertex positions (NaN or inf), expected finite numbers"
        )
    if normals is not None and len(normals) and not np.isfinite(normals).all():
        problems.append(
            f"found {shown} with non-finite vertex normals (NaN or inf), expected finite numbers"
        )
    bad = indices[(indices < 0) | (indices >= n_vertices)]
    if bad.size:
        problems.append(
            f"found {shown} with face index {int(bad[0])} ({bad.size} out of range), "
            f"expected indices from 0 to {n_vertices - 1} (its {n_vertices} vertices)"
        )
    return problems


def _mitsuba_message(exc: Exception, shown: str) -> str:
    """One line from Mitsuba's loader exception; misleading ones translated."""
    try:
        text = str(exc)
    except Exception:  # noqa: BLE001 - a message that is not text
        text = ""
    if isinstance(exc, UnicodeDecodeError) or not text:
        return f"found {shown}, which Mitsuba cannot read as a mesh (not mesh text)"
    if "Storing new normals" in text or "incompatible sizes" in text:
        return f"found {shown} with no triangles Mitsuba can read, expected a mesh with at least one triangle"
    if "invalid vertex position data" in text:
        return (
            f"found {shown} with non-finite vertex positions (NaN or inf), expected finite numbers"
        )
    if "invalid vertex normal data" in text:
        return f"found {shown} with non-finite vertex normals (NaN or inf), expected finite numbers"
    match = re.search(r"reference to invalid (vertex|normal|texture coordinate) (\d+)", text)
    if match:
        return (
            f"found {shown} with a face that refers to {match[1]} {match[2]}, which the file "
            "does not define, expected indices of the entries it defines"
        )
    return f"found {shown}, which Mitsuba cannot load: {mitsuba_error_text(exc)}"


@functools.lru_cache(maxsize=256)
def _mesh_problems(path: str, shown: str, face_normals: bool, size: int, mtime_ns: int) -> tuple:
    file = Path(path)
    if size == 0:
        return (f"found {shown}, an empty file (0 bytes), expected an OBJ or PLY mesh",)
    kind = "ply" if file.suffix.lower() == ".ply" else "obj"
    if kind == "ply":
        try:
            problems = _buffer_problems(*read_ply(file.read_bytes()), shown)
        except PlyError as exc:
            return (f"found {shown}, which cannot be read: {exc}",)
        if problems:  # refused before Mitsuba, whose PLY loader would read past its buffers
            return tuple(problems)
    mi = backend.mitsuba()
    try:
        shape = mi.load_dict({"type": kind, "filename": str(file), "face_normals": face_normals})
    except Exception as exc:  # noqa: BLE001 - every loader failure is the file's
        return (_mitsuba_message(exc, shown),)
    positions = np.asarray(shape.vertex_positions_buffer(), dtype=float).reshape(-1, 3)
    normals = (
        np.asarray(shape.vertex_normals_buffer(), dtype=float).reshape(-1, 3)
        if shape.has_vertex_normals()
        else None
    )
    indices = np.asarray(shape.faces_buffer(), dtype=np.int64)
    return tuple(_buffer_problems(positions, normals, indices, int(shape.face_count()), shown))


def mesh_problems(path, shown: str | None = None, *, face_normals: bool = False) -> list[str]:
    """What is wrong with mesh file ``path`` (an existing .obj or .ply), one
    message per problem; ``shown`` names it in messages (default: the path);
    ``face_normals`` as the shape loads it. Results are cached by path, size
    and modification time."""
    path = Path(path)
    stat = path.stat()
    return list(
        _mesh_problems(
            str(path), shown or repr(str(path)), bool(face_normals), stat.st_size, stat.st_mtime_ns
        )
    )


def arrays_problems(arrays, shown: str) -> list[str]:
    """What is wrong with an importer's in-memory mesh (a
    :class:`~compare.scene.imported.MeshArrays`), as :func:`mesh_problems` says it
    of a file: no triangle, non-finite positions or normals, indices out of range,
    buffers of the wrong shape."""
    pos = np.asarray(arrays.positions)
    idx = np.asarray(arrays.indices)
    if pos.ndim != 2 or pos.shape[1] != 3 or idx.ndim != 2 or idx.shape[1] != 3:
        return [
            f"found {shown} with buffers of shape {pos.shape} and {idx.shape}, expected "
            "(V, 3) positions and (F, 3) indices"
        ]
    problems = _buffer_problems(pos, arrays.normals, idx.astype(np.int64), len(idx), shown)
    for name, buf, width in (("normals", arrays.normals, 3), ("uvs", arrays.uvs, 2)):
        if buf is not None and np.asarray(buf).shape != (len(pos), width):
            problems.append(
                f"found {shown} with {name} of shape {np.asarray(buf).shape}, "
                f"expected ({len(pos)}, {width}), one per vertex"
            )
    if arrays.uvs is not None and not np.isfinite(arrays.uvs).all():
        problems.append(
            f"found {shown} with non-finite texture coordinates, expected finite numbers"
        )
    return problems


# ----------------------------------------------------------------------------
# Textures and BSDFs (Mitsuba's plugins)
# ----------------------------------------------------------------------------


def texture_plugin(spec: dict) -> dict:
    """The Mitsuba plugin dict of a scene-file texture (``kd = { texture = ... }``,
    its file already resolved): ``bitmap`` (8-bit images read as sRGB, as Mitsuba
    does) or ``checkerboard``; ``to_uv`` a 3 x 3 matrix."""
    mi = backend.mitsuba()
    out = {"type": spec["texture"]}
    for key, value in spec.items():
        if key == "texture":
            continue
        if key in ("color0", "color1"):
            v = [float(value)] * 3 if isinstance(value, (int, float)) else [float(x) for x in value]
            out[key] = {"type": "rgb", "value": v}
        elif key == "to_uv":
            out[key] = mi.ScalarTransform3f(np.asarray(value, dtype=np.float64).tolist())
        else:
            out[key] = value
    return out


def texture_stats(spec: dict) -> tuple:
    """(mean, max) linear RGB of a texture, each an (r, g, b) tuple, as Mitsuba
    evaluates it; ``ValueError`` with a one-line message if Mitsuba cannot load
    it or a value is outside [0, 1] (kd is an albedo).

    A bitmap is read once as float32 RGB (Mitsuba's own sRGB-to-linear
    conversion) and summed in blocks of rows, then freed before Mitsuba's
    ``bitmap`` plugin loads it to see that it can: the peak is the decoded
    image plus its float32 copy (:func:`texture_read_bytes`), not a float64
    copy on top."""
    if spec["texture"] == "checkerboard":
        c0 = np.asarray(_rgb_value(spec.get("color0", 0.4)))
        c1 = np.asarray(_rgb_value(spec.get("color1", 0.2)))
        mean, peak = (c0 + c1) / 2, np.maximum(c0, c1)
        return tuple(float(x) for x in mean), tuple(float(x) for x in peak)
    mi = backend.mitsuba()

    def refused(exc):
        return ValueError(
            _mitsuba_message(exc, repr(spec["filename"])).replace("as a mesh", "as an image")
        )

    try:
        bitmap = mi.Bitmap(spec["filename"]).convert(
            mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32, srgb_gamma=False
        )
    except Exception as exc:  # noqa: BLE001 - every loader failure is the file's
        raise refused(exc) from None
    texels = np.asarray(bitmap).reshape(-1, 3)  # a view of the float32 RGB, no copy
    total = np.zeros(3)
    peak = np.full(3, -np.inf)
    low, finite = np.inf, True
    for start in range(0, len(texels), _STATS_BLOCK):
        block = texels[start : start + _STATS_BLOCK]
        finite = finite and bool(np.isfinite(block).all())
        total += block.sum(axis=0, dtype=np.float64)
        peak = np.maximum(peak, block.max(axis=0))
        low = min(low, float(block.min()))
    count = len(texels)
    del texels, bitmap
    if not finite:
        raise ValueError(
            f"found {spec['filename']!r} with non-finite pixels, expected finite values"
        )
    if peak.max() > 1.0 + 1e-6 or low < 0.0:
        raise ValueError(
            f"found {spec['filename']!r} with values in [{low:.3g}, "
            f"{peak.max():.3g}], expected an albedo in [0, 1]"
        )
    # The plugin (its filter, wrap mode and to_uv) loads as a render would load it.
    try:
        mi.load_dict(texture_plugin(spec))
    except Exception as exc:  # noqa: BLE001 - every loader failure is the file's
        raise refused(exc) from None
    mean = total / max(count, 1)
    return tuple(float(x) for x in mean), tuple(float(x) for x in peak)


#: Texels per block of :func:`texture_stats`' sums (12 MiB of float32 RGB).
_STATS_BLOCK = 1 << 20


def _rgb_value(value):
    return [float(value)] * 3 if isinstance(value, (int, float)) else [float(x) for x in value]


def bsdf_problems(physical: dict) -> list[str]:
    """What Mitsuba's loader says of a BSDF dict (scene-file form: colours as
    numbers or {type = "rgb", value = [...]}); [] when it loads."""
    mi = backend.mitsuba()
    try:
        mi.load_dict(mitsuba_dict(physical))
    except Exception as exc:  # noqa: BLE001 - the user's BSDF, Mitsuba's word on it
        return [f"Mitsuba cannot load this BSDF: {mitsuba_error_text(exc)}"]
    return []


def mitsuba_dict(value):
    """A scene file's Mitsuba plugin table as ``mi.load_dict`` takes it: nested
    tables stay tables; a 3-list under a key ending in ``reflectance``,
    ``transmittance``, ``eta`` or ``k`` becomes an RGB spectrum; a 3 x 3
    ``to_uv`` list becomes a ``ScalarTransform3f``, any 4 x 4 list a
    ``ScalarTransform4f`` (row-major)."""
    mi = backend.mitsuba()
    if isinstance(value, dict):
        out = {}
        for key, item in value.items():
            if isinstance(item, dict):
                out[key] = mitsuba_dict(item)
            elif key == "to_uv" and isinstance(item, list):
                out[key] = mi.ScalarTransform3f(np.asarray(item, dtype=np.float64).tolist())
            elif (
                isinstance(item, list)
                and len(item) == 4
                and all(isinstance(r, list) and len(r) == 4 for r in item)
            ):
                out[key] = mi.ScalarTransform4f(np.asarray(item, dtype=np.float64).tolist())
            elif (
                isinstance(item, list)
                and len(item) == 3
                and key.endswith(("reflectance", "transmittance", "eta", "k", "base_color"))
            ):
                out[key] = {"type": "rgb", "value": [float(x) for x in item]}
            else:
                out[key] = item
        return out
    return value


@functools.lru_cache(maxsize=32)
def _file_buffers(path: str, size: int, mtime_ns: int):
    mi = backend.mitsuba()
    kind = "ply" if path.lower().endswith(".ply") else "obj"
    shape = mi.load_dict({"type": kind, "filename": path})
    positions = np.asarray(shape.vertex_positions_buffer(), dtype=np.float64).reshape(-1, 3)
    faces = np.asarray(shape.faces_buffer(), dtype=np.int64).reshape(-1, 3)
    return positions, faces


def mesh_buffers(path) -> tuple:
    """(positions (V, 3) float64, faces (F, 3) int64) of a mesh file as Mitsuba's
    own loader reads it (object space); cached by path, size and modification time."""
    stat = Path(path).stat()
    return _file_buffers(str(path), stat.st_size, stat.st_mtime_ns)
