"""An imported scene written as the project's own scene file (``lighting-compare import``).

:func:`write_import` turns an :class:`~compare.scene.imported.ImportResult`
into ``SCENE.toml`` plus its files beside it: every in-memory mesh as a
binary little-endian PLY as ``meshes/<scene>/<name>.ply`` (positions,
normals and uvs as float32, faces as uint32 index lists, written with numpy
in one pass each: no Python loop over vertices or faces), every texture the
document names copied next to the scene file at the same relative path (a
path that leaves the source's folder is copied into ``textures/``). Nothing
is written until every target is known not to clobber a file (an existing
one needs ``force``; the import's own inputs are never overwritten); the
TOML is written last, each file atomically, so that a stopped import leaves
no scene file that names missing meshes.

The target is checked before the source is read (:func:`check_import_target`):
a folder where the scene file should be, a folder that cannot be made or
written, a ``meshes`` path that is a file, a scene file name too long for the
file system are bad input (:class:`~compare.io.paths.OutputPathError`, exit
2, naming the path). A missing folder is made. Names the import makes itself
(a mesh file named after an MTL material, which may be 300 characters long)
are cut to what the file system takes (:func:`fit_name`: the rest becomes a
hash, so two long names stay two files).

:func:`mapping_table` is the table ``import`` prints: each source element,
what it became, and every approximation or drop with its reason.
"""

from __future__ import annotations

import copy
import hashlib
import os
import shutil
from pathlib import Path

import numpy as np
import tomli_w

from compare.io.atomic import atomic_write_bytes, atomic_write_text
from compare.io.paths import OutputPathError, check_writable_file, check_writable_folder

__all__ = [
    "write_import",
    "write_ply",
    "mapping_table",
    "document_toml",
    "ExportError",
    "check_import_target",
    "fit_name",
    "name_limit",
]

#: What an atomic write adds to a name for its temporary file:
#: ``.<stem>.tmp-<8 hex><suffix>`` (:func:`compare.io.atomic.temp_path`).
TEMP_NAME_EXTRA = len(".") + len(".tmp-") + 8
#: A file name's limit where the file system does not say (NAME_MAX of ext4,
#: XFS, Btrfs, tmpfs, APFS, NTFS: 255 bytes).
DEFAULT_NAME_MAX = 255


def name_limit(folder) -> int:
    """The longest file name (bytes, UTF-8) the import may give a file it
    writes in ``folder``: the file system's NAME_MAX (of ``folder``, or of
    its nearest existing ancestor) less :data:`TEMP_NAME_EXTRA`, so that the
    atomic write's temporary name fits too."""
    probe = Path(folder)
    while not probe.exists() and probe.parent != probe:
        probe = probe.parent
    try:
        limit = int(os.pathconf(probe, "PC_NAME_MAX"))
    except (OSError, ValueError, AttributeError):
        limit = DEFAULT_NAME_MAX
    return max(32, limit - TEMP_NAME_EXTRA)


def fit_name(name: str, limit: int) -> str:
    """``name`` if its UTF-8 form has at most ``limit`` bytes; else its stem
    cut (on a character boundary) and followed by ``-`` and 16 hex digits of
    the SHA-256 of the whole name, then its suffix: a name the file system
    takes, and two long names that differ anywhere stay two names."""
    if len(name.encode("utf-8")) <= limit:
        return name
    stem, suffix = os.path.splitext(name)
    tag = "-" + hashlib.sha256(name.encode("utf-8")).hexdigest()[:16]
    room = limit - len(tag.encode()) - len(suffix.encode("utf-8"))
    cut = stem.encode("utf-8")[: max(room, 1)].decode("utf-8", errors="ignore")
    return cut + tag + suffix


def check_import_target(out, *, what: str = "-o") -> Path:
    """Check, before the source is read, that the scene file ``out`` and its
    ``meshes/<stem>/`` folder can be written (nothing is created): not a
    folder, its folder one that can be made and written, its ``meshes`` path
    not a file, its name within the file system's limit. Raises
    :class:`~compare.io.paths.OutputPathError` (exit 2) naming the path."""
    out = Path(out)
    limit = name_limit(out.parent)  # first: a name too long fails every stat of the path
    size = len(out.name.encode("utf-8"))
    if size > limit:
        raise OutputPathError(
            out,
            f"its name is {size} bytes long, expected at most {limit} (the file system's "
            f"limit, less {TEMP_NAME_EXTRA} for the temporary name of an atomic write)",
            what=what,
        )
    check_writable_file(out, what=what)
    check_writable_folder(out.parent / "meshes" / out.stem, what=what)
    return out


def write_ply(path, arrays) -> Path:
    """``arrays`` (a :class:`~compare.scene.imported.MeshArrays`) as a binary PLY
    that Mitsuba's ``ply`` plugin reads back to the same buffers (uvs as
    ``u``, ``v`` vertex properties, unchanged)."""
    pos = np.asarray(arrays.positions, dtype="<f4")
    idx = np.asarray(arrays.indices, dtype="<u4")
    fields = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
    columns = [pos]
    if arrays.normals is not None:
        fields += [("nx", "<f4"), ("ny", "<f4"), ("nz", "<f4")]
        columns.append(np.asarray(arrays.normals, dtype="<f4"))
    if arrays.uvs is not None:
        fields += [("u", "<f4"), ("v", "<f4")]
        columns.append(np.asarray(arrays.uvs, dtype="<f4"))
    vertices = np.empty(len(pos), dtype=fields)
    flat = np.concatenate(columns, axis=1)
    for k, (name, _) in enumerate(fields):
        vertices[name] = flat[:, k]
    faces = np.empty(len(idx), dtype=[("n", "u1"), ("i", "<u4", (3,))])
    faces["n"] = 3
    faces["i"] = idx
    header = [
        "ply",
        "format binary_little_endian 1.0",
        "comment written by lighting-compare import",
        f"element vertex {len(pos)}",
    ]
    header += [f"property float {name}" for name, _ in fields]
    header += [f"element face {len(idx)}", "property list uchar uint vertex_indices", "end_header"]
    data = ("\n".join(header) + "\n").encode("ascii") + vertices.tobytes() + faces.tobytes()
    atomic_write_bytes(Path(path), data)
    return Path(path)


def _plain(value):
    """The document as TOML can hold it: numpy numbers as Python numbers, no None."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value if v is not None]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    return value


def document_toml(document: dict) -> str:
    """The scene document as TOML text (``description`` first, as in the suite)."""
    data = _plain(document)
    ordered = {k: data[k] for k in ("name", "description") if k in data}
    ordered.update({k: v for k, v in data.items() if k not in ordered})
    return tomli_w.dumps(ordered)


def _texture_files(document: dict):
    """Every (container dict, key) whose value is a texture's file name: kd
    textures and ``filename`` entries anywhere in a ``physical`` BSDF."""

    def walk(value):
        if isinstance(value, dict):
            for key, item in value.items():
                if key == "filename" and isinstance(item, str):
                    yield value, key
                else:
                    yield from walk(item)
        elif isinstance(value, list):
            for item in value:
                yield from walk(item)

    for material in document.get("materials", {}).values():
        yield from walk(material)


class ExportError(ValueError):
    """An import that would overwrite files (message: which, and what to do)."""


def _mesh_entries(document: dict):
    """Every mesh shape table of the document (surfaces and area lights)."""
    for shape in document.get("shapes", []):
        if shape.get("type") == "mesh":
            yield shape
    for light in document.get("lights", []):
        if light.get("type") == "area" and light.get("shape", {}).get("type") == "mesh":
            yield light["shape"]


def write_import(result, out, *, force: bool = False, what: str = "-o") -> list[Path]:
    """Write ``result`` as the scene file ``out`` (``.toml``) with its meshes
    (``meshes/<out stem>/<name>.ply``, so that two scenes imported into one
    folder never share a mesh file; a name too long for the file system cut
    by :func:`fit_name`) and textures beside it; returns the paths written,
    the scene file first. The target is checked first
    (:func:`check_import_target`: OutputPathError naming it, ``what`` the
    option); every file is known before anything is written: one that exists
    is refused unless ``force``, one that is a file the import read (its
    source, an include, a mesh, a texture) always (:class:`ExportError`)."""
    out = check_import_target(out, what=what)
    folder = out.parent
    source_folder = Path(result.source).parent
    document = copy.deepcopy(result.document)
    plan = []  # (target, write function)
    renamed = {}
    limit = name_limit(folder / "meshes" / out.stem)
    taken = set()
    for name, arrays in result.meshes.items():
        base = fit_name(Path(name).name, limit)
        file, n = base, 2
        while file in taken:  # two cut names that collide (a hash's tail apart)
            stem, suffix = os.path.splitext(base)
            file, n = fit_name(f"{stem}_{n}{suffix}", limit), n + 1
        taken.add(file)
        rel = Path("meshes") / out.stem / file
        renamed[name] = rel.as_posix()
        plan.append((folder / rel, lambda t, a=arrays: write_ply(t, a)))
    for shape in _mesh_entries(document):
        if shape.get("file") in renamed:
            shape["file"] = renamed[shape["file"]]
    for container, key in _texture_files(document):
        rel = Path(container[key])
        src = (source_folder / rel).resolve()
        target_rel = (
            rel if not rel.is_absolute() and ".." not in rel.parts else Path("textures") / rel.name
        )
        container[key] = target_rel.as_posix()
        if src != (folder / target_rel).resolve():
            plan.append((folder / target_rel, lambda t, s=src: _copy(s, t)))
    plan.append(
        (out, lambda t: atomic_write_text(t, document_toml(document)))
    )  # the scene file last
    inputs = [Path(f) for f in (*result.files, result.source) if f]
    clobbered = sorted({str(t) for t, _ in plan if _is_one_of(t, inputs)})
    if clobbered:
        raise ExportError(
            f"the import would overwrite its own input {clobbered[0]}; choose another -o folder"
        )
    existing = sorted({str(t) for t, _ in plan if t.exists()})
    if existing and not force:
        more = f" (and {len(existing) - 1} more)" if len(existing) > 1 else ""
        raise ExportError(f"{existing[0]}{more} exists; pass --force to replace")
    written = []
    folder.mkdir(parents=True, exist_ok=True)  # checked above: it can be made
    for target, write in plan:
        write(target)
        if target not in written:
            written.append(target)
    return [out] + [p for p in written if p != out]


def _is_one_of(target: Path, inputs) -> bool:
    """Whether writing ``target`` would change one of ``inputs``: the same
    resolved path, or the same file under another name (a hard link: the
    same device and inode)."""
    resolved = target.resolve()
    try:
        st = target.stat()
    except OSError:
        st = None
    for f in inputs:
        if f.resolve() == resolved:
            return True
        if st is not None:
            try:
                other = f.stat()
            except OSError:
                continue
            if (other.st_dev, other.st_ino) == (st.st_dev, st.st_ino):
                return True
    return False


def _copy(src: Path, target: Path):
    target.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(src, target)


def mapping_table(rows, base=None) -> str:
    """The mapping as a fixed-width text table: source, became, status, note;
    ``base`` (the source file's folder, or several spellings of it) is left
    out of the places named."""
    rows = list(rows)
    if not rows:
        return "(nothing to map)"
    prefixes = sorted(
        {
            f"{Path(b)}/"
            for b in (base if isinstance(base, (list, tuple)) else [base])
            if b is not None
        },
        key=len,
        reverse=True,
    )

    def short(text):
        for prefix in prefixes:
            text = text.replace(prefix, "")
        return text

    head = ("source element", "became", "status", "note")
    cells = [(short(r.source), r.became, r.status, short(r.note)) for r in rows]
    widths = [
        min(limit, max(len(head[i]), *(len(c[i]) for c in cells)))
        for i, limit in enumerate((72, 56, 12))
    ]

    def line(c):
        return "  ".join(str(x)[:w].ljust(w) for x, w in zip(c[:3], widths)) + "  " + c[3]

    return "\n".join([line(head), "-" * (sum(widths) + 10), *(line(c) for c in cells)])
