"""Scene files: TOML in, a validated, immutable :class:`Scene` out.

A scene file declares the camera, materials, shapes, lights and render
defaults (the README documents every field). Loading is two steps:

1. the parsed TOML is checked against a JSON schema (unknown keys, types,
   ranges), one error message per problem, each naming the file, the field
   path (``shapes[2].radius``), what was found and what was expected;
2. cross-field checks the schema cannot express: material references, mesh
   files (present, inside the scene's folder), a non-degenerate camera,
   uniform scale on spheres.

Conventions: positions in scene units (metres), angles in degrees, colours
as linear RGB (Rec.709 primaries) given as a scalar or an ``[r, g, b]``
triple; point-light intensity in W/sr, directional irradiance in W/m^2,
area-light radiance in W/(m^2 sr).
"""

from __future__ import annotations

import hashlib
import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import jsonschema
import numpy as np

__all__ = [
    "SceneError",
    "Camera",
    "Material",
    "Shape",
    "PointLight",
    "DirectionalLight",
    "AreaLight",
    "AmbientLight",
    "RenderSettings",
    "Scene",
    "load_scene",
    "parse_scene",
    "SCHEMA",
]


class SceneError(ValueError):
    """A scene file is invalid. ``problems`` lists one message per problem."""

    def __init__(self, path, problems):
        self.path = str(path)
        self.problems = list(problems)
        lines = [f"{self.path}: {p}" for p in self.problems]
        super().__init__("\n".join(lines))


# ----------------------------------------------------------------------------
# Schema
# ----------------------------------------------------------------------------

def _vec3(**extra):
    return {"type": "array", "items": {"type": "number", **extra}, "minItems": 3, "maxItems": 3}


def _rgb(minimum=0.0, maximum=None):
    """A colour: a scalar or an [r, g, b] triple, each within the bounds."""
    bounds = {"minimum": minimum}
    if maximum is not None:
        bounds["maximum"] = maximum
    return {"anyOf": [{"type": "number", **bounds}, _vec3(**bounds)]}


_COEFF = _rgb(0.0, 1.0)
_TRANSFORM = {
    "type": "array",
    "items": {
        "type": "object",
        "additionalProperties": False,
        "minProperties": 1,
        "maxProperties": 1,
        "properties": {
            "translate": _vec3(),
            "scale": {"anyOf": [{"type": "number", "exclusiveMinimum": 0},
                                _vec3(exclusiveMinimum=0)]},
            "rotate": {
                "type": "object", "additionalProperties": False,
                "required": ["axis", "angle"],
                "properties": {"axis": _vec3(), "angle": {"type": "number"}},
            },
        },
    },
}

_GEOMETRY = {
    "sphere": {"center": _vec3(), "radius": {"type": "number", "exclusiveMinimum": 0}},
    "rectangle": {"size": {"anyOf": [{"type": "number", "exclusiveMinimum": 0},
                                     {"type": "array", "minItems": 2, "maxItems": 2,
                                      "items": {"type": "number", "exclusiveMinimum": 0}}]}},
    "disk": {"radius": {"type": "number", "exclusiveMinimum": 0}},
    "cube": {"size": {"type": "number", "exclusiveMinimum": 0}},
    "mesh": {"file": {"type": "string", "minLength": 1},
             "face_normals": {"type": "boolean"}},
}
SHAPE_TYPES = tuple(_GEOMETRY)
_REQUIRED_GEOMETRY = {"mesh": ["file"]}


def _shape_schema(*, with_material: bool):
    branches = []
    for kind, props in _GEOMETRY.items():
        properties = {"type": {"const": kind}, "transform": _TRANSFORM, **props}
        if with_material:
            properties["material"] = {"type": "string"}
        required = list(_REQUIRED_GEOMETRY.get(kind, []))
        branches.append({
            "if": {"properties": {"type": {"const": kind}}, "required": ["type"]},
            "then": {"additionalProperties": False, "properties": properties,
                     "required": required},
        })
    required = ["type", "material"] if with_material else ["type"]
    return {"type": "object", "required": required,
            "properties": {"type": {"enum": list(SHAPE_TYPES)}},
            "allOf": branches}


_LIGHTS = {
    "point": ({"position": _vec3(), "intensity": _rgb()}, ["position", "intensity"]),
    "directional": ({"direction": _vec3(), "irradiance": _rgb()}, ["direction", "irradiance"]),
    "area": ({"shape": _shape_schema(with_material=False), "radiance": _rgb()},
             ["shape", "radiance"]),
    "ambient": ({"Ia": _rgb()}, ["Ia"]),
}
LIGHT_TYPES = tuple(_LIGHTS)

_PHYSICAL = {
    "type": "object",
    "required": ["type"],
    "properties": {"type": {"enum": ["diffuse", "roughplastic", "plastic", "roughconductor"]}},
    "allOf": [
        {"if": {"properties": {"type": {"const": "diffuse"}}},
         "then": {"additionalProperties": False,
                  "properties": {"type": {}, "reflectance": _COEFF}}},
        {"if": {"properties": {"type": {"enum": ["roughplastic", "plastic"]}}},
         "then": {"additionalProperties": False,
                  "properties": {"type": {}, "diffuse_reflectance": _COEFF,
                                 "alpha": {"type": "number", "exclusiveMinimum": 0, "maximum": 1},
                                 "int_ior": {"type": "number", "exclusiveMinimum": 1}}}},
        {"if": {"properties": {"type": {"const": "roughconductor"}}},
         "then": {"additionalProperties": False,
                  "properties": {"type": {}, "material": {"type": "string"},
                                 "specular_reflectance": _COEFF,
                                 "alpha": {"type": "number", "exclusiveMinimum": 0, "maximum": 1}}}},
    ],
}

SCHEMA = {
    "type": "object",
    "additionalProperties": False,
    "required": ["description", "camera", "materials", "shapes", "lights"],
    "properties": {
        "name": {"type": "string", "minLength": 1},
        "description": {"type": "string", "minLength": 1},
        "camera": {
            "type": "object", "additionalProperties": False,
            "required": ["origin", "target", "fov", "width", "height"],
            "properties": {
                "origin": _vec3(), "target": _vec3(), "up": _vec3(),
                "fov": {"type": "number", "exclusiveMinimum": 0, "exclusiveMaximum": 180},
                "fov_axis": {"enum": ["x", "y"]},
                "width": {"type": "integer", "minimum": 1, "maximum": 16384},
                "height": {"type": "integer", "minimum": 1, "maximum": 16384},
            },
        },
        "render": {
            "type": "object", "additionalProperties": False,
            "properties": {
                "spp": {"type": "integer", "minimum": 1},
                "seed": {"type": "integer", "minimum": 0},
                "max_depth": {"type": "integer", "minimum": 1},
                "exposure": {"type": "number", "minimum": -20, "maximum": 20},
            },
        },
        "materials": {
            "type": "object",
            "minProperties": 1,
            "additionalProperties": {
                "type": "object", "additionalProperties": False,
                "required": ["kd"],
                "properties": {
                    "kd": _COEFF, "ks": _COEFF, "ka": _COEFF,
                    "shininess": {"type": "number", "minimum": 0},
                    "physical": _PHYSICAL,
                },
            },
        },
        "shapes": {"type": "array", "items": _shape_schema(with_material=True)},
        "lights": {
            "type": "array",
            "minItems": 1,
            "items": {
                "type": "object", "required": ["type"],
                "properties": {"type": {"enum": list(LIGHT_TYPES)}},
                "allOf": [
                    {"if": {"properties": {"type": {"const": kind}}, "required": ["type"]},
                     "then": {"additionalProperties": False, "required": req,
                              "properties": {"type": {}, **props}}}
                    for kind, (props, req) in _LIGHTS.items()
                ],
            },
        },
    },
}


def field_path(parts) -> str:
    """``["shapes", 2, "radius"]`` -> ``"shapes[2].radius"``."""
    out = ""
    for part in parts:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


def _describe(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _expected(schema) -> str:
    """A short human description of what a (sub)schema accepts."""
    if "anyOf" in schema:
        return " or ".join(_expected(s) for s in schema["anyOf"])
    kind = schema.get("type")
    if "enum" in schema:
        return "one of " + ", ".join(repr(v) for v in schema["enum"])
    if "const" in schema:
        return repr(schema["const"])
    if kind == "array":
        n = schema.get("minItems")
        item = _expected(schema.get("items", {}))
        count = f"{n} " if n is not None and n == schema.get("maxItems") else ""
        noun, _, bounds = item.partition(" ")
        return f"a list of {count}{noun}s" + (f" (each {bounds})" if bounds else "")
    bounds = []
    if "minimum" in schema:
        bounds.append(f">= {schema['minimum']}")
    if "exclusiveMinimum" in schema:
        bounds.append(f"> {schema['exclusiveMinimum']}")
    if "maximum" in schema:
        bounds.append(f"<= {schema['maximum']}")
    if "exclusiveMaximum" in schema:
        bounds.append(f"< {schema['exclusiveMaximum']}")
    names = {"number": "number", "integer": "integer", "string": "string",
             "boolean": "boolean (true/false)", "object": "table"}
    base = names.get(kind, kind or "value")
    return base + (" " + " and ".join(bounds) if bounds else "")


def _message(error: jsonschema.ValidationError) -> str:
    where = field_path(error.absolute_path)
    v = error.validator
    if v == "additionalProperties":
        allowed = sorted(error.schema.get("properties", {}))
        extra = sorted(set(error.instance) - set(allowed))
        keys = ", ".join(repr(k) for k in extra)
        prefix = f"{where}.".replace("(top level).", "")
        return (f"unknown key {keys} at {prefix}{extra[0] if len(extra) == 1 else '*'}"
                f" (expected one of: {', '.join(allowed)})")
    if v == "required":
        missing = error.message.split("'")[1] if "'" in error.message else error.message
        return f"{where}: missing required field '{missing}'"
    if v in ("minProperties", "maxProperties") and error.schema is _TRANSFORM["items"]:
        return f"{where}: found {_describe(error.instance)}, expected exactly one of translate, rotate, scale"
    if v == "minProperties":
        return f"{where}: is empty, expected at least {error.validator_value} entry"
    if v in ("minItems", "maxItems") and error.schema.get("type") == "array" and "items" in error.schema:
        return f"{where}: found {_describe(error.instance)}, expected {_expected(error.schema)}"
    return f"{where}: found {_describe(error.instance)}, expected {_expected(error.schema)}"


def _schema_problems(data) -> list[str]:
    validator = jsonschema.Draft202012Validator(SCHEMA)
    problems = []
    seen = set()
    for error in sorted(validator.iter_errors(data), key=lambda e: list(map(str, e.absolute_path))):
        # anyOf failures: report once, at the field, with both alternatives.
        key = tuple(error.absolute_path)
        if error.validator == "if":
            continue
        msg = _message(error)
        if key in seen and error.validator not in ("additionalProperties", "required"):
            continue
        seen.add(key)
        problems.append(msg)
    return problems


# ----------------------------------------------------------------------------
# Records
# ----------------------------------------------------------------------------

RGB = tuple  # (r, g, b) floats


def _rgb3(value) -> RGB:
    if isinstance(value, (int, float)):
        return (float(value),) * 3
    return tuple(float(x) for x in value)


@dataclass(frozen=True)
class Camera:
    """A pinhole camera looking from ``origin`` at ``target``; fov in degrees
    along ``fov_axis`` ('x' horizontal, 'y' vertical)."""

    origin: tuple
    target: tuple
    up: tuple
    fov: float
    fov_axis: str
    width: int
    height: int


@dataclass(frozen=True)
class Material:
    """Phong coefficients, each a linear RGB triple in [0, 1].

    ``shininess`` is the Phong exponent n; ``ka`` defaults to ``kd``;
    ``physical`` is an optional physically based override for the R3 rung
    (a dict with a Mitsuba BSDF ``type`` and its parameters).
    """

    name: str
    kd: RGB
    ks: RGB
    ka: RGB
    shininess: float
    physical: dict | None = None

    @property
    def energy_conserving(self) -> bool:
        """kd + ks <= 1 in every channel (the normalized BRDF requires it)."""
        return all(d + s <= 1.0 + 1e-9 for d, s in zip(self.kd, self.ks))


@dataclass(frozen=True)
class Shape:
    """One piece of geometry in object space, placed by ``transform``.

    Object-space definitions (Mitsuba's): sphere of ``radius`` at ``center``;
    rectangle [-w/2, w/2] x [-h/2, h/2] in z = 0, normal +z; disk of ``radius``
    in z = 0, normal +z; cube [-s/2, s/2]^3; mesh from ``file`` (absolute,
    resolved). ``transform`` is a tuple of ("translate" | "rotate" | "scale",
    value) applied in the listed order.
    """

    type: str
    material: str | None
    params: dict
    transform: tuple = ()

    def to_world(self) -> np.ndarray:
        """4 x 4 object-to-world matrix (column vectors: p_world = M @ p)."""
        return transform_matrix(self.transform)


@dataclass(frozen=True)
class PointLight:
    """Isotropic point light: ``intensity`` I in W/sr (RGB) at ``position``."""

    position: tuple
    intensity: RGB
    type: str = "point"


@dataclass(frozen=True)
class DirectionalLight:
    """Distant light travelling along ``direction`` (unit, from the light into
    the scene); ``irradiance`` E0 in W/m^2 on a surface facing it."""

    direction: tuple
    irradiance: RGB
    type: str = "directional"


@dataclass(frozen=True)
class AreaLight:
    """One-sided emitting ``shape`` of uniform ``radiance`` Le, W/(m^2 sr),
    emitting on the side its normal points to (both sides for a sphere: outward)."""

    shape: Shape
    radiance: RGB
    type: str = "area"


@dataclass(frozen=True)
class AmbientLight:
    """The Phong ambient intensity Ia (RGB, radiance units): L_a = Ia ka."""

    ia: RGB
    type: str = "ambient"


@dataclass(frozen=True)
class RenderSettings:
    """Defaults: samples per pixel, seed, the path tracer's max depth, and the
    display exposure (stops) used for the scene's PNGs and display metrics."""

    spp: int = 64
    seed: int = 0
    max_depth: int = 8
    exposure: float = 0.0


@dataclass(frozen=True)
class Scene:
    """A validated scene. ``path`` is the source file (None if parsed from a dict);
    ``source_hash`` is the SHA-256 of its content and meshes; ``warnings``
    lists allowed-but-suspicious settings (kd + ks > 1)."""

    name: str
    description: str
    camera: Camera
    materials: dict
    shapes: tuple
    lights: tuple
    render: RenderSettings
    path: str | None = None
    source_hash: str = ""
    warnings: tuple = field(default=())

    def lights_of(self, kind: str) -> list:
        return [light for light in self.lights if light.type == kind]

    @property
    def ambient(self) -> RGB:
        """Sum of the scene's ambient lights' Ia (zero if none)."""
        total = np.zeros(3)
        for light in self.lights_of("ambient"):
            total += light.ia
        return tuple(float(x) for x in total)


# ----------------------------------------------------------------------------
# Transforms
# ----------------------------------------------------------------------------

def rotation_matrix(axis, angle_deg) -> np.ndarray:
    """3 x 3 right-handed rotation by ``angle_deg`` about ``axis`` (Rodrigues)."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    t = math.radians(angle_deg)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(t) * k + (1 - math.cos(t)) * (k @ k)


def transform_matrix(steps) -> np.ndarray:
    """4 x 4 matrix of a list of (op, value) steps, the first applied first."""
    m = np.eye(4)
    for op, value in steps:
        step = np.eye(4)
        if op == "translate":
            step[:3, 3] = value
        elif op == "scale":
            step[:3, :3] = np.diag(_rgb3(value))
        elif op == "rotate":
            step[:3, :3] = rotation_matrix(value["axis"], value["angle"])
        else:  # pragma: no cover - the schema forbids it
            raise ValueError(f"unknown transform {op!r}")
        m = step @ m
    return m


# ----------------------------------------------------------------------------
# Parsing
# ----------------------------------------------------------------------------

def _shape(raw: dict, where: str, folder: Path | None, problems: list) -> Shape:
    params = {k: v for k, v in raw.items() if k not in ("type", "material", "transform")}
    steps = tuple((next(iter(s)), next(iter(s.values()))) for s in raw.get("transform", []))
    for i, (op, value) in enumerate(steps):
        if op == "rotate" and np.linalg.norm(value["axis"]) == 0:
            problems.append(f"{where}.transform[{i}].rotate.axis: found [0, 0, 0], expected a non-zero axis")
    kind = raw["type"]
    if kind == "sphere":
        params.setdefault("center", [0.0, 0.0, 0.0])
        params.setdefault("radius", 1.0)
        scales = [_rgb3(v) for op, v in steps if op == "scale"]
        if any(max(s) - min(s) > 1e-12 * max(s) for s in scales):
            problems.append(f"{where}.transform: found a non-uniform scale on a sphere, "
                            "expected a uniform scale (use radius)")
    elif kind == "rectangle":
        size = params.get("size", 2.0)
        params["size"] = [float(size)] * 2 if isinstance(size, (int, float)) else [float(s) for s in size]
    elif kind == "disk":
        params.setdefault("radius", 1.0)
    elif kind == "cube":
        params.setdefault("size", 2.0)
    elif kind == "mesh":
        params.setdefault("face_normals", False)
        if folder is not None:
            rel = params["file"]
            target = (folder / rel).resolve()
            if os.path.isabs(rel) or not target.is_relative_to(folder.resolve()):
                problems.append(f"{where}.file: found {rel!r}, expected a path inside the scene's "
                                f"folder {folder}")
            elif not target.is_file():
                problems.append(f"{where}.file: mesh file {rel!r} not found (looked for {target})")
            elif target.suffix.lower() not in (".obj", ".ply"):
                problems.append(f"{where}.file: found {rel!r}, expected an .obj or .ply file")
            params["file"] = str(target)
    return Shape(kind, raw.get("material"), params, steps)


def _camera(raw: dict, problems: list) -> Camera:
    origin = np.asarray(raw["origin"], dtype=float)
    target = np.asarray(raw["target"], dtype=float)
    up = np.asarray(raw.get("up", [0.0, 1.0, 0.0]), dtype=float)
    view = target - origin
    if np.linalg.norm(view) < 1e-9:
        problems.append(f"camera.target: found {raw['target']}, equal to camera.origin; "
                        "expected a target away from the origin")
    elif np.linalg.norm(np.cross(view / np.linalg.norm(view), up)) < 1e-6:
        problems.append(f"camera.up: found {raw.get('up')}, parallel to the view direction; "
                        "expected an up vector not parallel to target - origin")
    return Camera(tuple(map(float, origin)), tuple(map(float, target)), tuple(map(float, up)), float(raw["fov"]),
                  raw.get("fov_axis", "y"), int(raw["width"]), int(raw["height"]))


def parse_scene(data: dict, *, path=None, name=None) -> Scene:
    """Validate parsed TOML ``data``; raises :class:`SceneError` listing every problem.

    ``path`` (the file) anchors relative mesh paths and names the scene in
    messages; without it mesh files are not checked.
    """
    where = str(path) if path is not None else "<scene>"
    problems = _schema_problems(data)
    if problems:
        raise SceneError(where, problems)
    folder = Path(path).resolve().parent if path is not None else None
    warnings = []

    materials = {}
    for mname, raw in data["materials"].items():
        kd = _rgb3(raw["kd"])
        ks = _rgb3(raw.get("ks", 0.0))
        mat = Material(mname, kd, ks, _rgb3(raw.get("ka", raw["kd"])),
                       float(raw.get("shininess", 1.0)), raw.get("physical"))
        if not mat.energy_conserving:
            warnings.append(f"materials.{mname}: kd + ks > 1 reflects more energy than it receives; "
                            "allowed for the classic model, refused by the normalized BRDF")
        materials[mname] = mat

    shapes = []
    for i, raw in enumerate(data["shapes"]):
        if raw["material"] not in materials:
            problems.append(f"shapes[{i}].material: found {raw['material']!r}, expected one of "
                            f"the materials: {', '.join(sorted(materials))}")
        shapes.append(_shape(raw, f"shapes[{i}]", folder, problems))

    lights = []
    for i, raw in enumerate(data["lights"]):
        kind = raw["type"]
        if kind == "point":
            lights.append(PointLight(tuple(map(float, raw["position"])), _rgb3(raw["intensity"])))
        elif kind == "directional":
            d = np.asarray(raw["direction"], dtype=float)
            if np.linalg.norm(d) == 0:
                problems.append(f"lights[{i}].direction: found [0, 0, 0], expected a non-zero vector")
                continue
            lights.append(DirectionalLight(tuple(d / np.linalg.norm(d)), _rgb3(raw["irradiance"])))
        elif kind == "area":
            if raw["shape"]["type"] not in ("rectangle", "disk", "sphere"):
                problems.append(f"lights[{i}].shape.type: found {raw['shape']['type']!r}, expected "
                                "'rectangle', 'disk' or 'sphere' for an area light")
            shape = _shape(raw["shape"], f"lights[{i}].shape", folder, problems)
            lights.append(AreaLight(shape, _rgb3(raw["radiance"])))
        elif kind == "ambient":
            lights.append(AmbientLight(_rgb3(raw["Ia"])))

    camera = _camera(data["camera"], problems)
    if problems:
        raise SceneError(where, problems)

    r = data.get("render", {})
    render = RenderSettings(int(r.get("spp", 64)), int(r.get("seed", 0)), int(r.get("max_depth", 8)),
                            float(r.get("exposure", 0.0)))
    default_name = Path(path).stem if path is not None else "scene"
    return Scene(
        name=data.get("name", name or default_name),
        description=data["description"].strip(),
        camera=camera,
        materials=materials,
        shapes=tuple(shapes),
        lights=tuple(lights),
        render=render,
        path=str(path) if path is not None else None,
        source_hash=_source_hash(data, shapes, lights),
        warnings=tuple(warnings),
    )


def _source_hash(data, shapes, lights) -> str:
    """SHA-256 over the scene's content (canonical JSON of the parsed TOML, so
    comments and layout do not count, overrides do) and every mesh it uses."""
    import json

    h = hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode())
    for s in list(shapes) + [l.shape for l in lights if l.type == "area"]:
        if s.type == "mesh" and os.path.isfile(s.params["file"]):
            h.update(Path(s.params["file"]).read_bytes())
    return h.hexdigest()


def load_scene(path) -> Scene:
    """Read and validate a scene file; raises :class:`SceneError` on any problem."""
    path = Path(path)
    if not path.is_file():
        raise SceneError(path, ["no such scene file"])
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(path, [f"not valid TOML: {exc}"]) from None
    except UnicodeDecodeError as exc:
        raise SceneError(path, [f"not UTF-8 text: {exc}"]) from None
    return parse_scene(data, path=path)
