"""The scene file's JSON schema and its error messages.

Step 1 of loading a scene (:mod:`compare.scene.load`): the parsed TOML is
checked against :data:`SCHEMA` (unknown keys, types, ranges), one message per
problem, each naming the field path (``shapes[2].radius``), what was found
and what was expected.
"""

from __future__ import annotations

import jsonschema

__all__ = ["SceneError", "SCHEMA", "SHAPE_TYPES", "LIGHT_TYPES", "field_path", "schema_problems"]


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


def schema_problems(data) -> list[str]:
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


