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

Messages are one line each, without the field path (the caller adds it).
"""

from __future__ import annotations

import functools
import importlib.util
import re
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
    it or a value is outside [0, 1] (kd is an albedo)."""
    if spec["texture"] == "checkerboard":
        c0 = np.asarray(_rgb_value(spec.get("color0", 0.4)))
        c1 = np.asarray(_rgb_value(spec.get("color1", 0.2)))
        mean, peak = (c0 + c1) / 2, np.maximum(c0, c1)
    else:
        mi = backend.mitsuba()
        try:
            tex = mi.load_dict(texture_plugin(spec))
        except Exception as exc:  # noqa: BLE001 - every loader failure is the file's
            raise ValueError(
                _mitsuba_message(exc, repr(spec["filename"])).replace("as a mesh", "as an image")
            ) from None
        # The plugin's stored data may be raw 8-bit sRGB; Mitsuba's own conversion
        # gives the linear values that the texture evaluates to.
        del tex
        bitmap = mi.Bitmap(spec["filename"]).convert(
            mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32, srgb_gamma=False
        )
        data = np.asarray(bitmap, dtype=np.float64).reshape(-1, 3)
        if not np.isfinite(data).all():
            raise ValueError(
                f"found {spec['filename']!r} with non-finite pixels, expected finite values"
            )
        mean, peak = data.mean(axis=0), data.max(axis=0)
        if peak.max() > 1.0 + 1e-6 or data.min() < 0.0:
            raise ValueError(
                f"found {spec['filename']!r} with values in [{data.min():.3g}, "
                f"{peak.max():.3g}], expected an albedo in [0, 1]"
            )
    return tuple(float(x) for x in mean), tuple(float(x) for x in peak)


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
