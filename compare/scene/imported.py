"""What an importer returns: a project scene document, its meshes, and how each
source element was mapped.

Both importers (:mod:`compare.scene.import_xml` for Mitsuba 3 XML,
:mod:`compare.scene.import_obj` for OBJ + MTL) turn a file written for another
program into an :class:`ImportResult`:

``document``
    a dict in the project's scene-file format (what ``tomllib`` makes of a
    scene TOML; the README documents every field), accepted by
    :func:`compare.scene.load.parse_scene`. A mesh shape whose geometry exists
    only in memory (an OBJ group, a Mitsuba ``serialized`` shape) names it by
    a key of ``meshes``: ``{"type": "mesh", "file": "meshes/<key>.ply"}``;
    ``import`` writes it there, a command reading the source file directly
    hands the arrays to the loader instead.
``meshes``
    ``{relative file name: MeshArrays}``, world- or object-space as the
    document's transform says.
``rows``
    one :class:`MappingRow` per source element: what it was, what it became,
    and every approximation or drop with its reason.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["MappingRow", "MeshArrays", "ImportResult"]


@dataclass(frozen=True)
class MappingRow:
    """One source element and what it became.

    ``source``: the element as the user wrote it, with its place
    (``"<bsdf type='roughconductor' id='metal'> (scene.xml:14)"``);
    ``became``: the project's element (``"materials.metal: kd 0, ks 0.91, n 98"``);
    ``status``: ``"exact"`` (nothing lost), ``"approximated"`` (the Phong side
    differs, ``note`` says how) or ``"dropped"`` (``note`` says why).
    """

    source: str
    became: str
    status: str = "exact"
    note: str = ""

    @property
    def warning(self) -> str | None:
        """The one-line warning a command prints for this row (None if exact)."""
        if self.status == "exact":
            return None
        return (
            f"{self.source}: {self.status}: {self.note}"
            if self.note
            else f"{self.source}: {self.status}"
        )


@dataclass(frozen=True, eq=False)
class MeshArrays:
    """A triangle mesh as arrays: ``positions`` (V, 3) float32, ``indices``
    (F, 3) uint32 (counter-clockwise seen from the front), optional
    ``normals`` (V, 3) float32 (unit) and ``uvs`` (V, 2) float32."""

    positions: np.ndarray
    indices: np.ndarray
    normals: np.ndarray | None = None
    uvs: np.ndarray | None = None

    @property
    def triangle_count(self) -> int:
        return int(self.indices.shape[0])


@dataclass(frozen=True)
class ImportResult:
    """An imported scene: see the module docstring. ``source`` is the file read,
    ``format`` ``"xml"`` or ``"obj"``, ``files`` every file the import read
    (the source, includes, meshes, textures), for the scene's hash."""

    document: dict
    meshes: dict = field(default_factory=dict)
    rows: tuple = ()
    source: str = ""
    format: str = ""
    files: tuple = ()
    #: True for the scene of a sweep point (fields set after the import): no
    #: longer the file as written, so it has no rung RF (compare.render.file_reference)
    edited: bool = False

    @property
    def warnings(self) -> tuple:
        return tuple(w for w in (row.warning for row in self.rows) if w)
