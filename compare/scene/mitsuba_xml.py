"""Mitsuba 3 scene XML, read as Mitsuba 3.6+ reads it, into a tree of plugin nodes.

:func:`read_xml` parses a scene file and everything it includes and returns
an :class:`XMLDocument` whose ``root`` is the ``<scene>`` :class:`Node`. Each
node is one plugin object: its ``tag`` (``scene``, ``shape``, ``bsdf``,
``emitter``, ``sensor``, ``film``, ``sampler``, ``integrator``, ``texture``,
``rfilter``, ``spectrum``, ``medium``, ...), its plugin ``type``, ``id``,
``name`` (the property it fills when nested with ``name=``), typed
``properties`` and ``children`` (nested nodes and :class:`Reference`\\ s, in
document order), and the ``file`` and ``line`` it was written at.

What the reader does as Mitsuba's own parser (``src/core/parser.cpp``) does:

- ``$name`` in any attribute value is replaced by the caller's ``params``
  (command-line overrides, ``mitsuba -Dname=value``) or else by a
  ``<default name= value=/>`` met earlier in document order (a default never
  overrides a value already known); longer names are replaced first, ``\\$``
  is a literal dollar; a ``$name`` with neither is an error.
- ``<include filename=.../>`` reads another XML file. An included ``<scene>``
  adds its objects to the element holding the ``<include>``; any other root
  object becomes one child (named by the include's ``name=``). A missing file
  and an include cycle are errors.
- ``<ref id=.../>`` and ``<ref name=... id=.../>`` refer to the object with
  that ``id`` anywhere in the document (Mitsuba resolves references after
  parsing); an unknown id, a duplicate id and a circular reference are errors.
  ``<alias id= as=/>`` gives an object a second id.
- ``<transform name=...>`` composes ``translate`` (``x``/``y``/``z`` or
  ``value="x y z"``), ``rotate`` (``x``/``y``/``z`` or ``value`` axis, and
  ``angle`` in degrees; the axis is used as given, unnormalised, as Mitsuba
  does), ``scale`` (``value`` or ``x``/``y``/``z``), ``matrix`` (16 numbers
  row by row, or 9 for the linear part) and ``lookat`` (``origin``,
  ``target``, optional ``up``) in document order, each new step applied
  after the ones before (``M = step @ M``). The matrices are computed with
  Mitsuba's own ``ScalarAffineTransform4d``, in double precision as
  Mitsuba 3.6+ parses, so that casting to float32 gives Mitsuba's matrix bit
  for bit. A transform is a 4 x 4 numpy float64 array, column-vector
  convention (``p_world = M @ p``).
- ``<scene version="X.Y.Z">``: the root needs a three-part version; files
  older than 2.0.0 have their camelCase property names upgraded as Mitsuba
  does (``diffuse_reflectance`` of a ``diffuse`` becomes ``reflectance``,
  ``uoffset``/``voffset``/``uscale``/``vscale`` a ``to_uv`` transform).
- Property types: ``float``, ``integer``, ``boolean``, ``string``, ``rgb``
  (1 or 3 numbers), ``spectrum`` (a constant, ``wavelength:value`` pairs or
  a ``filename``), ``point`` and ``vector`` (``value`` of 1 or 3 numbers, or
  all of ``x``, ``y``, ``z``) and ``transform``; a property given twice, an
  unexpected or missing attribute, an unknown element and elements inside a
  property are errors, each with Mitsuba's rule.

File names are found as ``mi.load_file`` (Mitsuba 3.9, ``src/core/parser.cpp``
and ``src/core/python/parser.cpp``) finds them, with its file resolver, a
list of folders tried in order (an absolute name is taken as given):

- ``mi.load_file`` starts from the top file's folder, then Mitsuba's global
  folders (the working directory and Mitsuba's own folder); a name found in
  none of them is opened from the working directory.
- ``<path value=.../>`` (a child of a file's root element) puts its folder
  first: relative to the folder of the file it is written in, else found
  through the folders in force. In the top file it stays for the rest of the
  scene; in an included file it lasts until that file ends.
- ``<include>`` searches the folder of the file holding it first, then the
  folders in force; the included file is read with that list (so its own
  includes search its folder, then its includer's, and so on up).
- A ``<spectrum filename=>`` is found while reading (the folders in force
  where it is written); every other file (meshes, textures) is found when
  Mitsuba builds the plugin, after reading, through the top file's list
  alone: ``<path>``\\ s of the top file, newest first, then the top file's
  folder. Neither an included file's folder nor its ``<path>``\\ s find them
  (``examples/foreign/mitsuba_data_cbox``, Mitsuba's data repository's
  Cornell box, keeps ``meshes/`` beside the top file, and its
  ``fragments/shapes.xml`` names ``meshes/cbox_floor.obj``).

A file found outside the top scene file's folder is refused unless
``allow_outside=True`` (the command line's ``--allow-outside``; symbolic links
are followed before the check); a ``<path>`` reads nothing and may name any
folder.

Numbers (the project's rule: Mitsuba parses ``nan`` and ``inf`` and renders
what follows): every floating-point value must be finite and at most
:data:`~compare.scene.schema.FLOAT32_MAX` in magnitude (Mitsuba renders in
float32; ``nan``, ``inf`` and ``1e39`` are refused at the element that
writes them, naming the attribute), a transform must stay within it after
each step, and an integer must fit in 64 bits (Mitsuba's ``int64``).
Elements may nest at most :data:`MAX_NESTING` deep, references followed.

Every error is a :class:`~compare.scene.schema.SceneError` of one line,
``FILE:LINE: <element>: what is wrong``, e.g.
``scene.xml:14: <rotate>: rotation axis cannot be zero``; malformed XML gives
the XML parser's message at its line. File names are shown as the caller
wrote the top file's path, includes relative to it.
"""

from __future__ import annotations

import math
import os
import re
import xml.parsers.expat
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from compare import backend
from compare.scene.schema import FLOAT32_MAX, OUTSIDE_HINT, SceneError

__all__ = [
    "Node",
    "Property",
    "Reference",
    "ResolvedFile",
    "XMLDocument",
    "read_xml",
    "OBJECT_TAGS",
    "PROPERTY_KINDS",
    "MAX_INCLUDE_DEPTH",
    "MAX_ELEMENTS",
    "MAX_FILES",
    "MAX_NESTING",
    "OUTSIDE_HINT",
]

#: Element names of plugin objects (Mitsuba's object tags).
OBJECT_TAGS = (
    "scene",
    "bsdf",
    "emitter",
    "film",
    "integrator",
    "medium",
    "phase",
    "rfilter",
    "sampler",
    "sensor",
    "shape",
    "texture",
    "volume",
)
#: Element names of typed properties.
PROPERTY_KINDS = (
    "float",
    "integer",
    "boolean",
    "string",
    "rgb",
    "spectrum",
    "point",
    "vector",
    "transform",
)
_OTHER_TAGS = ("ref", "include", "alias", "default", "path")
_TRANSFORM_OPS = ("translate", "rotate", "scale", "lookat", "matrix")
#: Includes nested deeper than this are refused (Mitsuba's ``max_include_depth``).
MAX_INCLUDE_DEPTH = 15
#: A scene and everything it includes may hold at most this many elements, so
#: that an include fan-out (a file including another twice, nested: 2^15
#: copies) is refused at once instead of hanging; the largest scene of
#: Mitsuba's own repositories holds a few thousand.
MAX_ELEMENTS = 100_000
#: ... and be read from at most this many files (includes counted each time
#: they are read; Mitsuba's scenes include a few dozen at most).
MAX_FILES = 1_000
#: Objects may nest at most this deep (references followed, includes counted
#: where they are read), far below Python's recursion limit; Mitsuba's own
#: scenes nest fewer than 10 (a shape, its twosided, its BSDF, its texture).
MAX_NESTING = 100
_INT64 = (-(2**63), 2**63 - 1)

_FLOAT = re.compile(
    r"\s*[+-]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|inf(?:inity)?|nan)\s*", re.IGNORECASE
)
_INTEGER = re.compile(r"\s*-?\d+\s*")
_VERSION = re.compile(r"(\d+)\.(\d+)\.(\d+)")


# ----------------------------------------------------------------------------
# The tree
# ----------------------------------------------------------------------------


@dataclass(frozen=True)
class Property:
    """One typed property of a node.

    ``kind``: one of :data:`PROPERTY_KINDS`. ``value``: ``float``,
    ``integer`` -> int, ``boolean`` -> bool, ``string`` -> str, ``rgb`` ->
    (r, g, b) floats, ``point`` / ``vector`` -> (x, y, z) floats,
    ``transform`` -> 4 x 4 float64 array, ``spectrum`` -> a float (constant),
    a tuple of (wavelength nm, value) pairs, or a :class:`ResolvedFile`."""

    name: str
    kind: str
    value: object
    file: str
    line: int


@dataclass(eq=False)
class Reference:
    """A ``<ref>``: the object with ``id``, filling property ``name`` (None
    when unnamed) of the node that holds it; ``target`` once resolved."""

    name: str | None
    id: str
    file: str
    line: int
    target: "Node | None" = None


@dataclass(eq=False)
class Node:
    """One plugin object (module docstring). ``children`` holds nested
    :class:`Node`\\ s and :class:`Reference`\\ s in document order; use
    :meth:`objects` to walk them with references resolved. ``version`` is the
    (major, minor, patch) of the file it was read from."""

    tag: str
    type: str
    id: str | None
    name: str | None
    file: str
    line: int
    properties: dict = field(default_factory=dict)
    children: list = field(default_factory=list)
    version: tuple = (3, 0, 0)

    @property
    def where(self) -> str:
        """``"FILE:LINE"`` of the element."""
        return f"{self.file}:{self.line}"

    def describe(self) -> str:
        """The element as written, e.g. ``<bsdf type='roughconductor' id='metal'>``."""
        attrs = "" if self.tag == "scene" else f" type='{self.type}'"
        if self.id:
            attrs += f" id='{self.id}'"
        if self.name:
            attrs += f" name='{self.name}'"
        return f"<{self.tag}{attrs}>"

    def source(self) -> str:
        """The element and its place, for mapping rows: ``<shape type='obj'> (scene.xml:12)``."""
        return f"{self.describe()} ({self.where})"

    def error(self, message: str) -> SceneError:
        """A one-line :class:`SceneError` about this element."""
        return SceneError(self.where, [f"{self.describe()}: {message}"])

    def objects(self):
        """Yield ``(property name or None, node, reference or None)`` for each
        nested object, references resolved to their target."""
        for child in self.children:
            if isinstance(child, Reference):
                yield child.name, child.target, child
            else:
                yield child.name, child, None

    def child(self, name: str):
        """The nested object filling property ``name`` (None if there is none)."""
        for slot, node, _ in self.objects():
            if slot == name:
                return node
        return None

    def children_of(self, tag: str) -> list:
        """Nested objects with element name ``tag`` (references resolved), in order."""
        return [node for _, node, _ in self.objects() if node.tag == tag]

    def has(self, name: str) -> bool:
        """Whether property ``name`` is given (as a property or a nested object)."""
        return name in self.properties or self.child(name) is not None

    def get(self, name: str, default=None):
        """The value of property ``name`` (``default`` if absent)."""
        prop = self.properties.get(name)
        return default if prop is None else prop.value

    def kind(self, name: str) -> str | None:
        """The kind of property ``name`` (None if absent)."""
        prop = self.properties.get(name)
        return None if prop is None else prop.kind


@dataclass(frozen=True)
class ResolvedFile:
    """A file a scene names: ``path`` absolute, ``shown`` as messages name it,
    ``relative`` to the top scene file's folder (POSIX separators)."""

    path: Path
    shown: str
    relative: str


@dataclass
class XMLDocument:
    """A parsed scene (module docstring). ``path``: the top file as the caller
    named it; ``folder``: its folder, absolute; ``files``: every XML file read
    (shown names, in reading order); ``comment``: the top file's first XML
    comment (None if none); ``params``: the ``$name`` values in force at the
    end, ``unused_params``: command-line values no attribute used;
    ``defaults`` and ``includes``: (node-like records) for mapping rows;
    ``resolver``: the folders Mitsuba's file resolver holds once the file is
    read (the top file's ``<path>`` folders, newest first, then its folder),
    where :meth:`resolve_file` looks."""

    root: Node
    path: str
    folder: Path
    files: list
    comment: str | None
    params: dict
    unused_params: dict
    defaults: list
    includes: list
    resolver: list
    allow_outside: bool = False

    def shown(self, path: Path) -> str:
        """How messages name absolute ``path``: relative to the top file as given."""
        return _shown(self.path, self.folder, path)

    def resolve_file(self, node: Node, filename: str, what: str = "file") -> ResolvedFile:
        """Find ``filename`` (a property of ``node``: a mesh, a texture) as
        Mitsuba does when it builds the plugin (module docstring): absolute
        as given, else the first of :attr:`resolver`, then Mitsuba's global
        folders, where it exists. Raises a one-line :class:`SceneError`
        naming ``node`` when the file is outside the top file's folder
        (unless ``allow_outside``) or found nowhere; ``what`` names the file
        in the message ("mesh file", "texture")."""
        return _resolve(node.where, node.describe(), filename, what, self.resolver, self)


@dataclass(frozen=True)
class _Context:
    """What the reader needs to know about the file it is in."""

    path: Path  # absolute
    shown: str
    version: tuple
    chain: tuple  # absolute paths of the including files, top first


@dataclass
class _Element:
    """An XML element as read by expat: tag, attributes, children, line, column."""

    tag: str
    attrib: dict
    line: int
    column: int
    children: list = field(default_factory=list)


# ----------------------------------------------------------------------------
# Helpers
# ----------------------------------------------------------------------------


def _count(el: _Element) -> int:
    """The number of elements in the tree under ``el``, ``el`` included."""
    total, todo = 0, [el]
    while todo:
        node = todo.pop()
        total += 1
        todo.extend(node.children)
    return total


def _shown(top: str, folder: Path, path: Path) -> str:
    """``path`` (absolute) as messages show it: relative to the folder of the
    top file as the caller named it."""
    try:
        rel = os.path.relpath(path, folder)
    except ValueError:  # another drive (Windows)
        return str(path)
    base = os.path.dirname(top)
    return (
        Path(os.path.normpath(os.path.join(base, rel))).as_posix() if base else Path(rel).as_posix()
    )


def _inside(path: Path, folder: Path) -> bool:
    """Whether ``path`` (symbolic links followed) lies inside ``folder``."""
    try:
        return path.resolve().is_relative_to(folder.resolve())
    except (OSError, RuntimeError):  # a name too long, a symbolic-link loop
        return False


def _exists(path: Path) -> bool:
    """``path.exists()``, false where the name itself cannot be looked up (too
    long for the file system, a symbolic-link loop): Mitsuba's ``fs::exists``."""
    try:
        return path.exists()
    except (OSError, ValueError):
        return False


def _global_folders() -> list:
    """The folders of Mitsuba's global file resolver (its working directory at
    start-up and its own folder), then the working directory, where a name
    found nowhere else is opened (``FileResolver::resolve`` returns it as given)."""
    folders = [Path(str(p)) for p in backend.mitsuba().file_resolver()]
    return folders + [Path.cwd()]


def _clip(text: str, limit: int = 40) -> str:
    """``text`` as a message quotes it: repr, the middle of a long value elided."""
    if len(text) <= limit:
        return repr(text)
    return repr(f"{text[: limit // 2]}...{text[-limit // 4 :]}") + f" ({len(text)} characters)"


def _resolve(where, element, filename, what, bases, doc_like) -> ResolvedFile:
    """Mitsuba's ``FileResolver::resolve`` and the existence check after it: an
    absolute name as given, else the first of ``bases`` (then Mitsuba's
    global folders) where it exists; then the folder rule (module docstring)."""
    if not filename:
        raise SceneError(where, [f"{element}: empty {what} name"])
    raw = Path(filename)
    if raw.is_absolute():
        found = raw if _exists(raw) else None
    else:
        found = next((Path(b) / raw for b in bases if _exists(Path(b) / raw)), None)
        if found is None:
            found = next((b / raw for b in _global_folders() if _exists(b / raw)), None)
    if found is None:
        raise SceneError(where, [f"{element}: {what} {_clip(filename)} not found"])
    target = Path(os.path.abspath(found))
    folder = doc_like.folder
    if not doc_like.allow_outside and not _inside(target, folder):
        naive = Path(os.path.abspath(folder / raw))
        at = "" if target == naive else f", found as {target}"
        raise SceneError(
            where,
            [
                f"{element}: {what} {_clip(filename)} is outside the scene's folder "
                f"{folder}{at} ({OUTSIDE_HINT})"
            ],
        )
    if not target.is_file():
        raise SceneError(where, [f"{element}: {what} {_clip(filename)} is a folder, not a file"])
    rel = Path(os.path.relpath(target, folder)).as_posix()
    return ResolvedFile(target, doc_like.shown(target), rel)


def _tokens(text: str) -> list[str]:
    """Mitsuba's ``string::tokenize``: split on commas and white space."""
    return [t for t in re.split(r"[,\s]+", text.strip()) if t]


def _camel_to_snake(name: str) -> str:
    """``intIOR`` -> ``int_ior``, as Mitsuba upgrades files older than 2.0.0."""
    out, i = [], 0
    while i < len(name):
        c = name[i]
        if i > 0 and name[i - 1].islower() and c.isupper():
            out.append("_" + c.lower())
            while i + 1 < len(name) and name[i + 1].isupper():
                i += 1
                out.append(name[i].lower())
        else:
            out.append(c)
        i += 1
    return "".join(out)


def _coordinate_system(n):
    """Mitsuba's ``coordinate_system(n)`` (Duff et al. 2017) in double
    precision: the first tangent of the frame around unit ``n`` (Dr.Jit's
    sign is +1 at +-0)."""
    sign = 1.0 if n[2] >= 0.0 else -1.0
    a = -1.0 / (sign + n[2])
    b = n[0] * n[1] * a
    return (sign * (n[0] * n[0] * a) + 1.0, sign * b, -sign * n[0])


class _Reader:
    """One :func:`read_xml` call: the parameters, ids and files met so far."""

    def __init__(self, path, params, allow_outside):
        self.top = str(path)
        self.top_abs = Path(os.path.abspath(path))
        self.folder = self.top_abs.parent
        self.allow_outside = allow_outside
        # [key "$name", value, used]; longest key first (Mitsuba's SortedParameters)
        self.params = [[f"${k}", str(v), False] for k, v in (params or {}).items()]
        self.params.sort(key=lambda p: -len(p[0]))
        self.cli = {f"${k}" for k in (params or {})}
        self.ids: dict[str, Node] = {}
        self.files: list[str] = []
        self.elements = 0  # read so far, in every file (MAX_ELEMENTS)
        # Mitsuba's file resolver while reading (module docstring): the top
        # file's list (kept for plugin files), replaced by a longer copy while
        # an included file is read; the global folders follow in _resolve
        self.top_resolver: list[Path] = [self.folder]
        self.resolver = self.top_resolver
        self.depth = 0  # objects open (MAX_NESTING)
        self.file_roots: set = set()  # id() of each file's root node: where <path> may go
        self.defaults: list = []
        self.includes: list = []
        self.comment: str | None = None
        self._mi = None

    # -- used by _resolve ------------------------------------------------
    def shown(self, path: Path) -> str:
        return _shown(self.top, self.folder, path)

    @property
    def mi(self):
        """Mitsuba, for its transform arithmetic (imported on first use)."""
        if self._mi is None:
            self._mi = backend.mitsuba()
        return self._mi

    # -- errors ------------------------------------------------------------
    @staticmethod
    def fail(ctx: _Context, el: _Element, message: str, element: str | None = None) -> SceneError:
        shown = element if element is not None else _describe_element(el)
        return SceneError(f"{ctx.shown}:{el.line}", [f"{shown}: {message}"])

    # -- files -------------------------------------------------------------
    def read_file(self, path: Path, ctx_chain: tuple, first: bool = False):
        """Parse one XML file into its root :class:`_Element`, with its context."""
        shown = self.top if first else self.shown(path)
        if len(ctx_chain) > MAX_INCLUDE_DEPTH:
            raise SceneError(shown, [f"includes nested deeper than {MAX_INCLUDE_DEPTH} files"])
        if len(self.files) >= MAX_FILES:
            raise SceneError(
                self.top,
                [
                    f"the scene and its includes are read from more than "
                    f"{MAX_FILES} files (at {shown}): an include fan-out?"
                ],
            )
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise SceneError(shown, [f"cannot be read ({exc.strerror})"]) from None
        root, comments = _parse_bytes(data, shown)
        self.elements += _count(root)
        if self.elements > MAX_ELEMENTS:
            raise SceneError(
                self.top,
                [
                    f"the scene and its includes hold more than "
                    f"{MAX_ELEMENTS} elements (at {shown}, after "
                    f"{len(self.files)} files): an include fan-out?"
                ],
            )
        self.files.append(shown)
        # the file's description: a comment before <scene> or before its first element
        # (not a section heading further down, like <!-- BSDFs -->)
        head = root.children[0].line if root.children else float("inf")
        leading = [text for line, text in comments if line <= head]
        if first and leading:
            self.comment = " ".join(leading[0].split()) or None
        if "version" not in root.attrib:
            raise SceneError(
                f"{shown}:{root.line}",
                [
                    f"{_describe_element(root)}: missing version attribute in the root "
                    'element (Mitsuba requires e.g. version="3.0.0")'
                ],
            )
        text = self.substitute(
            root.attrib["version"], _Context(path, shown, (3, 0, 0), ctx_chain), root
        )
        match = _VERSION.fullmatch(text.strip())
        if not match:
            raise SceneError(
                f"{shown}:{root.line}",
                [
                    f"{_describe_element(root)}: invalid version number {text!r}, "
                    "expected MAJOR.MINOR.PATCH such as 3.0.0"
                ],
            )
        version = tuple(int(g) for g in match.groups())
        return root, _Context(path, shown, version, ctx_chain)

    # -- parameters --------------------------------------------------------
    def substitute(self, value: str, ctx: _Context, el: _Element) -> str:
        """Replace ``$name`` in one attribute value (Mitsuba's rules, module docstring)."""
        if "$" not in value:
            return value
        for param in self.params:
            key, text = param[0], param[1]
            pos = 0
            while True:
                pos = value.find(key, pos)
                if pos < 0:
                    break
                if pos > 0 and value[pos - 1] == "\\":
                    pos += len(key)
                    continue
                value = value[:pos] + text + value[pos + len(key) :]
                param[2] = True
                pos += len(text)
        for match in re.finditer(r"\$(\w*)", value):
            if match.start() > 0 and value[match.start() - 1] == "\\":
                continue
            raise self.fail(
                ctx,
                el,
                f"undefined parameter ${match.group(1)} (no <default> for it and no value given)",
            )
        return value.replace("\\$", "$")

    def add_default(self, name: str, value: str, ctx: _Context, el: _Element):
        """``<default>``: a value for ``$name`` unless one is known already."""
        key = f"${name}"
        current = next((p for p in self.params if p[0] == key), None)
        if current is None:
            index = next(
                (i for i, p in enumerate(self.params) if len(key) > len(p[0])), len(self.params)
            )
            self.params.insert(index, [key, value, True])
            used, source = value, "default"
        else:
            used = current[1]
            source = "command line" if key in self.cli else "an earlier <default>"
        self.defaults.append((ctx.shown, el.line, name, value, used, source))

    # -- elements ----------------------------------------------------------
    def attributes(self, el: _Element, ctx: _Context) -> dict:
        return {k: self.substitute(v, ctx, el) for k, v in el.attrib.items()}

    def check(self, el, ctx, attrs, allowed, required=()):
        """Mitsuba's check_attributes: no unknown attribute, every required one."""
        for name in attrs:
            if name not in allowed:
                raise self.fail(
                    ctx, el, f"unexpected attribute {name!r} (allowed: {', '.join(allowed)})"
                )
        for name in required:
            if name not in attrs:
                raise self.fail(ctx, el, f"missing required attribute {name!r}")

    def parse_object(self, el: _Element, ctx: _Context, *, root: bool) -> Node:
        """An object element and everything inside it, at most
        :data:`MAX_NESTING` deep (before Python's recursion limit)."""
        if self.depth >= MAX_NESTING:
            raise self.fail(
                ctx,
                el,
                f"objects nested deeper than {MAX_NESTING} (includes counted where they are "
                "read; Mitsuba's own scenes nest fewer than 10)",
            )
        self.depth += 1
        try:
            return self._parse_object(el, ctx, root=root)
        finally:
            self.depth -= 1

    def _parse_object(self, el: _Element, ctx: _Context, *, root: bool) -> Node:
        attrs = self.attributes(el, ctx)
        if root:
            self.check(el, ctx, attrs, ("version", "type", "id", "name"))
        else:
            self.check(el, ctx, attrs, ("type", "id", "name"), ("type",))
        kind = attrs.get("type", "scene" if el.tag == "scene" else "")
        node = Node(
            el.tag,
            kind,
            attrs.get("id"),
            attrs.get("name"),
            ctx.shown,
            el.line,
            version=ctx.version,
        )
        if root:
            self.file_roots.add(id(node))
        if node.id is not None:
            previous = self.ids.get(node.id)
            if previous is not None:
                raise self.fail(
                    ctx,
                    el,
                    f"duplicate id {node.id!r} (first at {previous.where})",
                    node.describe(),
                )
            self.ids[node.id] = node
        for child in el.children:
            self.parse_child(child, node, ctx)
        if ctx.version < (2, 0, 0):
            _upgrade_v1(node)
        return node

    def parse_child(self, el: _Element, parent: Node, ctx: _Context):
        """One element inside object ``parent``."""
        tag = el.tag
        if tag == "spectrum" and "type" in el.attrib:
            parent.children.append(self.parse_object(el, ctx, root=False))
            return
        if tag in OBJECT_TAGS:
            if tag == "scene":
                raise self.fail(ctx, el, "a <scene> can only be the root element")
            parent.children.append(self.parse_object(el, ctx, root=False))
            return
        if tag in _TRANSFORM_OPS:
            raise self.fail(
                ctx, el, f"transform operation <{tag}> can only appear inside a <transform>"
            )
        if tag not in PROPERTY_KINDS and tag not in _OTHER_TAGS:
            raise self.fail(
                ctx,
                el,
                "unsupported XML element (expected an object such as "
                "<shape>, <bsdf>, <emitter>, a property such as <float>, "
                "<rgb>, <transform>, or <ref>, <include>, <default>)",
            )
        if tag != "transform":
            for sub in el.children:
                raise self.fail(ctx, sub, f"<{sub.tag}> cannot occur inside a property (<{tag}>)")
        attrs = self.attributes(el, ctx)
        if tag == "ref":
            self.check(el, ctx, attrs, ("id", "name"), ("id",))
            parent.children.append(Reference(attrs.get("name"), attrs["id"], ctx.shown, el.line))
        elif tag == "include":
            self.parse_include(el, attrs, parent, ctx)
        elif tag == "alias":
            self.check(el, ctx, attrs, ("id", "as"), ("id", "as"))
            if attrs["as"] in self.ids:
                raise self.fail(ctx, el, f"alias destination id {attrs['as']!r} already exists")
            if attrs["id"] not in self.ids:
                raise self.fail(ctx, el, f"alias source id {attrs['id']!r} not found")
            self.ids[attrs["as"]] = self.ids[attrs["id"]]
        elif tag == "default":
            self.check(el, ctx, attrs, ("name", "value"), ("name", "value"))
            if not attrs["name"]:
                raise self.fail(ctx, el, "name must be non-empty")
            self.add_default(attrs["name"], attrs["value"], ctx, el)
        elif tag == "path":
            self.parse_path(el, attrs, parent, ctx)
        else:
            self.parse_property(el, attrs, parent, ctx)

    def parse_path(self, el, attrs, parent: Node, ctx: _Context):
        """``<path value=.../>``: a folder put first in the file resolver in force
        (Mitsuba's rule, module docstring). It reads nothing, so it may lie
        outside the scene's folder; every file found through it is checked."""
        self.check(el, ctx, attrs, ("value",), ("value",))
        if id(parent) not in self.file_roots:
            raise self.fail(ctx, el, "<path> can only be a child of a file's root element")
        value = attrs["value"]
        folder = Path(value)
        if not folder.is_absolute():
            # the folder of the file it is written in, else through the resolver
            folder = ctx.path.parent / value
            if not _exists(folder):
                folder = next(
                    (b / value for b in self.resolver + _global_folders() if _exists(b / value)),
                    Path(value),
                )
        if not _exists(folder):
            raise self.fail(ctx, el, f"folder {_clip(value)} not found")
        self.resolver.insert(0, Path(os.path.abspath(folder)))

    def parse_include(self, el, attrs, parent: Node, ctx: _Context):
        """``<include>``: read the file, then merge its objects into ``parent``."""
        self.check(el, ctx, attrs, ("filename", "name"), ("filename",))
        # Mitsuba: a copy of the resolver in force, the including file's folder first
        bases = [ctx.path.parent] + self.resolver
        resolved = _resolve(
            f"{ctx.shown}:{el.line}",
            "<include>",
            attrs["filename"],
            "included file",
            bases,
            self,
        )
        here = ctx.chain + (ctx.path,)
        key = resolved.path.resolve()
        if any(key == p.resolve() for p in here):
            names = [self.shown(p) if p != self.top_abs else self.top for p in here]
            names.append(resolved.shown)
            raise self.fail(ctx, el, "include cycle: " + " -> ".join(names), "<include>")
        self.includes.append((ctx.shown, el.line, attrs["filename"], resolved.shown))
        outer, self.resolver = self.resolver, bases
        try:
            self.read_include(resolved, here, el, attrs, parent, ctx)
        finally:
            self.resolver = outer

    def read_include(self, resolved: ResolvedFile, here: tuple, el, attrs, parent: Node, ctx):
        """The included file read (with the include's resolver in force) and merged."""
        root_el, inc_ctx = self.read_file(resolved.path, here)
        if root_el.tag not in OBJECT_TAGS and not (
            root_el.tag == "spectrum" and "type" in root_el.attrib
        ):
            raise self.fail(
                inc_ctx,
                root_el,
                "the root element of an included file must be an object such as <scene>",
            )
        node = self.parse_object(root_el, inc_ctx, root=True)
        if node.tag == "scene":
            # Mitsuba copies the included scene's objects (not its other
            # properties, nor its bare references) into the including element.
            for child in node.children:
                if isinstance(child, Node):
                    parent.children.append(child)
        else:
            node.name = attrs.get("name")
            parent.children.append(node)

    def parse_property(self, el, attrs, parent: Node, ctx: _Context):
        """A typed property element into ``parent.properties``."""
        tag = el.tag
        if tag == "transform":
            self.check(el, ctx, attrs, ("name",), ("name",))
            value = self.parse_transform(el, ctx)
        elif tag == "spectrum":
            self.check(el, ctx, attrs, ("name", "value", "filename"), ("name",))
            value = self.parse_spectrum(el, attrs, ctx)
        elif tag in ("point", "vector"):
            whole = attrs.get("value")
            attrs = self.expand_xyz(el, attrs, ctx)
            self.check(el, ctx, attrs, ("name", "x", "y", "z"), ("name", "x", "y", "z"))
            value = tuple(
                self.number(el, ctx, attrs[a], attr=_written(el, a), whole=whole) for a in "xyz"
            )
        else:
            self.check(el, ctx, attrs, ("name", "value"), ("name", "value"))
            text = attrs["value"]
            if tag == "float":
                value = self.number(el, ctx, text, attr="value")
            elif tag == "integer":
                value = self.integer(el, ctx, text)
            elif tag == "boolean":
                if text.lower() not in ("true", "false"):
                    raise self.fail(
                        ctx,
                        el,
                        f"could not parse boolean value {text!r}, expected 'true' or 'false'",
                    )
                value = text.lower() == "true"
            elif tag == "string":
                value = text
            else:  # rgb
                tokens = _tokens(text)
                if len(tokens) not in (1, 3):
                    raise self.fail(ctx, el, f"<rgb> needs one or three values, got {len(tokens)}")
                numbers = [self.number(el, ctx, t, "RGB", "value", text) for t in tokens]
                value = tuple(numbers * 3 if len(numbers) == 1 else numbers)
        name = attrs["name"]
        if name.startswith("_"):
            raise self.fail(
                ctx,
                el,
                f"invalid property name {name!r}: a leading underscore is "
                "reserved for Mitsuba's internal names",
            )
        previous = parent.properties.get(name)
        if previous is not None or parent.child(name) is not None:
            first = f" (first at line {previous.line})" if previous is not None else ""
            raise self.fail(ctx, el, f"property {name!r} is given twice{first}")
        parent.properties[name] = Property(name, tag, value, ctx.shown, el.line)

    def number(
        self, el, ctx, text: str, what: str = "floating point", attr=None, whole=None
    ) -> float:
        """One number of attribute ``attr`` (its whole value ``whole`` when it
        holds several): Mitsuba's syntax, and finite within float32's range."""
        if not _FLOAT.fullmatch(text):
            raise self.fail(ctx, el, f"could not parse {what} value {_clip(text)}")
        x = float(text)
        if not math.isfinite(x) or abs(x) > FLOAT32_MAX:
            token = text.strip()
            several = whole is not None and whole.strip() != token
            name = f"{attr} {_clip(whole)}: " if several else f"{attr} = " if attr else ""
            # "1e400" and a million digits overflow to inf: out of range, as 1e39
            what = "not a finite number" if re.search("inf|nan", token, re.I) else "out of range"
            raise self.fail(
                ctx,
                el,
                f"{name}{token if len(token) <= 40 else _clip(token)} is {what} (expected "
                f"|x| <= {FLOAT32_MAX:.4g}: Mitsuba renders in float32)",
            )
        return x

    def integer(self, el, ctx, text: str) -> int:
        """An ``<integer>``'s value: Mitsuba's syntax, within its 64 bits (checked
        on the digits, before Python converts a number of a million digits)."""
        if not _INTEGER.fullmatch(text):
            raise self.fail(ctx, el, f"could not parse integer value {_clip(text)}")
        digits = text.strip().lstrip("-").lstrip("0")
        if len(digits) > 19 or not _INT64[0] <= int(text) <= _INT64[1]:
            raise self.fail(
                ctx,
                el,
                f"integer value {_clip(text.strip())} is out of range, expected "
                f"{_INT64[0]} to {_INT64[1]} (Mitsuba's integers have 64 bits)",
            )
        return int(text)

    def vector3(self, el, ctx, text: str, attr: str):
        tokens = _tokens(text)
        if len(tokens) != 3:
            raise self.fail(ctx, el, f"{attr!r} needs 3 values, got {len(tokens)}")
        return tuple(self.number(el, ctx, t, attr=attr, whole=text) for t in tokens)

    def expand_xyz(self, el, attrs, ctx) -> dict:
        """Mitsuba's expand_value_to_xyz: ``value`` of 1 or 3 numbers -> x, y, z."""
        if "value" not in attrs:
            return attrs
        if any(a in attrs for a in "xyz"):
            raise self.fail(ctx, el, "cannot mix 'value' with 'x'/'y'/'z'")
        tokens = _tokens(attrs["value"])
        if len(tokens) not in (1, 3):
            raise self.fail(ctx, el, f"'value' needs exactly 1 or 3 numbers, got {len(tokens)}")
        tokens = tokens * 3 if len(tokens) == 1 else tokens
        out = {k: v for k, v in attrs.items() if k != "value"}
        out.update(zip("xyz", tokens))
        return out

    def parse_spectrum(self, el, attrs, ctx):
        has_value, has_file = bool(attrs.get("value")), bool(attrs.get("filename"))
        if has_value == has_file:
            raise self.fail(ctx, el, "<spectrum> needs either 'value' or 'filename' (not both)")
        if has_file:
            return _resolve(
                f"{ctx.shown}:{el.line}",
                _describe_element(el),
                attrs["filename"],
                "spectrum file",
                self.resolver,
                self,
            )
        tokens = _tokens(attrs["value"])
        if len(tokens) == 1 and ":" not in tokens[0]:
            return self.number(el, ctx, tokens[0], attr="value")
        pairs = []
        for token in tokens:
            parts = token.split(":")
            if len(parts) != 2:
                raise self.fail(
                    ctx, el, f"invalid spectrum entry {token!r}, expected wavelength:value pairs"
                )
            pairs.append(tuple(self.number(el, ctx, x, attr="value", whole=token) for x in parts))
        return tuple(pairs)

    def parse_transform(self, el: _Element, ctx: _Context) -> np.ndarray:
        """A ``<transform>``'s operations composed in document order (module docstring)."""
        mi = self.mi
        T = mi.ScalarAffineTransform4d
        out = T()
        for op in el.children:
            attrs = self.attributes(op, ctx)
            if op.tag not in _TRANSFORM_OPS:
                raise self.fail(
                    ctx,
                    op,
                    "only translate, rotate, scale, matrix and lookat can "
                    "appear inside a <transform>",
                )
            for sub in op.children:
                raise self.fail(ctx, sub, f"<{sub.tag}> cannot occur inside <{op.tag}>")
            whole = attrs.get("value")
            if op.tag in ("translate", "rotate", "scale"):
                attrs = self.expand_xyz(op, attrs, ctx)
            if op.tag == "translate":
                self.check(op, ctx, attrs, ("x", "y", "z"))
                vec = [self.coordinate(op, ctx, attrs, a, 0.0, whole) for a in "xyz"]
                step = T().translate(mi.ScalarVector3d(*vec))
            elif op.tag == "scale":
                self.check(op, ctx, attrs, ("x", "y", "z"))
                vec = [self.coordinate(op, ctx, attrs, a, 1.0, whole) for a in "xyz"]
                step = T().scale(mi.ScalarVector3d(*vec))
            elif op.tag == "rotate":
                self.check(op, ctx, attrs, ("angle", "x", "y", "z"), ("angle",))
                axis = [self.coordinate(op, ctx, attrs, a, 0.0, whole) for a in "xyz"]
                if all(a == 0.0 for a in axis):
                    raise self.fail(ctx, op, "rotation axis cannot be zero")
                angle = self.number(op, ctx, attrs["angle"], attr="angle")
                step = T().rotate(mi.ScalarVector3d(*axis), angle)
            elif op.tag == "lookat":
                self.check(op, ctx, attrs, ("origin", "target", "up"), ("origin", "target"))
                origin = self.vector3(op, ctx, attrs["origin"], "origin")
                target = self.vector3(op, ctx, attrs["target"], "target")
                up = (
                    self.vector3(op, ctx, attrs["up"], "up") if attrs.get("up") else (0.0, 0.0, 0.0)
                )
                if all(u == 0.0 for u in up):
                    d = np.subtract(target, origin)
                    norm = float(np.linalg.norm(d))
                    up = _coordinate_system(d / norm) if norm > 0 else (math.nan,) * 3
                step = T().look_at(
                    mi.ScalarPoint3d(*origin), mi.ScalarPoint3d(*target), mi.ScalarVector3d(*up)
                )
                if not np.isfinite(np.array(step.matrix)).all():
                    raise self.fail(
                        ctx,
                        op,
                        "invalid lookat transformation (origin equals "
                        "target, or up is parallel to the view direction)",
                    )
            else:  # matrix
                self.check(op, ctx, attrs, ("value",), ("value",))
                tokens = _tokens(attrs["value"])
                if len(tokens) not in (9, 16):
                    raise self.fail(ctx, op, f"a matrix needs 9 or 16 values, got {len(tokens)}")
                n = 4 if len(tokens) == 16 else 3
                values = np.array(
                    [self.number(op, ctx, t, "matrix", "value", attrs["value"]) for t in tokens]
                ).reshape(n, n)
                m = np.eye(4)
                m[:n, :n] = values
                step = T(m.tolist())
            out = step @ out
            m = np.array(out.matrix, dtype=np.float64)
            if not (np.isfinite(m).all() and np.abs(m).max() <= FLOAT32_MAX):
                raise self.fail(
                    ctx,
                    op,
                    f"the transform's matrix leaves float32's range at this step (largest "
                    f"entry {np.abs(m).max():.4g}, at most {FLOAT32_MAX:.4g}: Mitsuba renders "
                    "in float32)",
                )
        return np.array(out.matrix, dtype=np.float64).reshape(4, 4)

    def coordinate(self, op, ctx, attrs: dict, axis: str, default: float, whole) -> float:
        """Coordinate ``axis`` of a translate, scale or rotate (``default`` when
        absent); ``whole``: the ``value`` it was expanded from, if any."""
        if axis not in attrs:
            return default
        return self.number(op, ctx, attrs[axis], attr=_written(op, axis), whole=whole)


def _written(el: _Element, axis: str) -> str:
    """The attribute an expanded coordinate came from: ``value`` when the
    element gave one (``<scale value="2"/>``), else the axis itself."""
    return "value" if "value" in el.attrib else axis


def _describe_element(el: _Element) -> str:
    """An element for messages: ``<emitter type='envmap'>``, ``<float name='fov'>``."""
    keys = [k for k in ("type", "id", "name") if k in el.attrib]
    attrs = "".join(f" {k}='{el.attrib[k]}'" for k in keys)
    return f"<{el.tag}{attrs}>"


def _parse_bytes(data: bytes, shown: str):
    """The root element of XML ``data`` and its comments as (line, text), via
    expat (line numbers kept)."""
    parser = xml.parsers.expat.ParserCreate()
    stack: list[_Element] = []
    roots: list[_Element] = []
    comments: list[str] = []

    def start(tag, attrib):
        el = _Element(tag, dict(attrib), parser.CurrentLineNumber, parser.CurrentColumnNumber + 1)
        (stack[-1].children if stack else roots).append(el)
        stack.append(el)

    def end(tag):
        stack.pop()

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CommentHandler = lambda text: comments.append((parser.CurrentLineNumber, text))
    try:
        parser.Parse(data, True)
    except xml.parsers.expat.ExpatError as exc:
        reason = xml.parsers.expat.ErrorString(exc.code)
        raise SceneError(
            f"{shown}:{exc.lineno}", [f"malformed XML: {reason} (column {exc.offset + 1})"]
        ) from None
    if not roots:
        raise SceneError(shown, ["malformed XML: no root element"])
    return roots[0], comments


def _upgrade_v1(node: Node):
    """Mitsuba's upgrade of a node read from a file older than 2.0.0."""
    renamed = {}
    for name, prop in node.properties.items():
        new = _camel_to_snake(name)
        renamed[new] = Property(new, prop.kind, prop.value, prop.file, prop.line)
    node.properties = renamed
    for child in node.children:
        if child.name:
            child.name = _camel_to_snake(child.name)
    if node.type == "diffuse" and "diffuse_reflectance" in node.properties:
        prop = node.properties.pop("diffuse_reflectance")
        node.properties["reflectance"] = Property(
            "reflectance", prop.kind, prop.value, prop.file, prop.line
        )
    for child in node.children:
        if child.name == "diffuse_reflectance" and node.type == "diffuse":
            child.name = "reflectance"
    keys = ("uoffset", "voffset", "uscale", "vscale")
    if any(k in node.properties for k in keys):
        first = next(node.properties[k] for k in keys if k in node.properties)
        off = [node.properties.pop(k).value if k in node.properties else 0.0 for k in keys[:2]]
        scl = [node.properties.pop(k).value if k in node.properties else 1.0 for k in keys[2:]]
        m = np.diag([scl[0], scl[1], 1.0, 1.0])
        m[0, 3], m[1, 3] = scl[0] * off[0], scl[1] * off[1]  # scale(s) @ translate(o)
        node.properties["to_uv"] = Property("to_uv", "transform", m, first.file, first.line)


def _resolve_references(root: Node, ids: dict):
    """Point every :class:`Reference` at its target; refuse unknown ids and cycles."""
    seen = set()
    stack = [root]
    while stack:
        node = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        for child in node.children:
            if isinstance(child, Reference):
                target = ids.get(child.id)
                if target is None:
                    raise SceneError(
                        f"{child.file}:{child.line}",
                        [
                            f"<ref id='{child.id}'>: unresolved reference: no object "
                            f"has id={child.id!r}"
                        ],
                    )
                child.target = target
                stack.append(target)
            else:
                stack.append(child)
    # Cycles and nesting depth, references followed: an iterative depth-first
    # walk (a chain of references as long as the file allows must not meet
    # Python's recursion limit); height = the longest chain of objects below.
    height: dict = {}
    on_path: set = set()
    path: list[Node] = []
    todo: list = [(root, False)]
    while todo:
        node, leaving = todo.pop()
        if leaving:
            on_path.discard(id(node))
            path.pop()
            height[id(node)] = 1 + max((height[id(c)] for _, c, _ in node.objects()), default=0)
            if height[id(node)] > MAX_NESTING:
                raise node.error(
                    f"objects nested deeper than {MAX_NESTING} through references "
                    "(Mitsuba's own scenes nest fewer than 10)"
                )
            continue
        if id(node) in height:
            continue
        on_path.add(id(node))
        path.append(node)
        todo.append((node, True))
        for _, child, _ in node.objects():
            if id(child) in on_path:
                start = next(i for i, n in enumerate(path) if n is child)
                cycle = " -> ".join(n.id or n.describe() for n in path[start:] + [child])
                raise child.error(f"circular reference: {cycle}")
            if id(child) not in height:
                todo.append((child, False))


def read_xml(path, params: dict | None = None, *, allow_outside: bool = False) -> XMLDocument:
    """Read Mitsuba 3 scene XML file ``path`` as Mitsuba does (module docstring).

    ``params``: ``{name: value}`` for ``$name`` (strings, as on Mitsuba's
    command line; they win over ``<default>``\\ s). ``allow_outside``: let
    includes and files leave the scene's folder. Raises a one-line
    :class:`SceneError` on the first problem; returns an :class:`XMLDocument`.
    """
    reader = _Reader(path, params, allow_outside)
    if not reader.top_abs.is_file():
        raise SceneError(str(path), ["no such scene file"])
    root_el, ctx = reader.read_file(reader.top_abs, (), first=True)
    if root_el.tag != "scene":
        raise SceneError(
            f"{ctx.shown}:{root_el.line}",
            [f"{_describe_element(root_el)}: the root element must be <scene>"],
        )
    root = reader.parse_object(root_el, ctx, root=True)
    _resolve_references(root, reader.ids)
    unused = {p[0][1:]: p[1] for p in reader.params if p[0] in reader.cli and not p[2]}
    return XMLDocument(
        root=root,
        path=reader.top,
        folder=reader.folder,
        files=list(reader.files),
        comment=reader.comment,
        params={p[0][1:]: p[1] for p in reader.params},
        unused_params=unused,
        defaults=list(reader.defaults),
        includes=list(reader.includes),
        resolver=list(reader.top_resolver),
        allow_outside=allow_outside,
    )
