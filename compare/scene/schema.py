"""The scene file's JSON schema and its error messages.

Step 1 of loading a scene (:mod:`compare.scene.load`): the parsed TOML is
checked against :data:`SCHEMA` (unknown keys, types, ranges), one message per
problem, each naming the field path (``shapes[2].radius``), what was found
and what was expected.

Every number is also checked to be finite, by one walk over the parsed data
(:func:`nonfinite_numbers`), before any bound: TOML allows ``nan`` and
``inf``, and NaN passes every comparison a bound makes. Finite means finite
as Mitsuba computes, in float32 (``|x| <= FLOAT32_MAX``). Integer limits are
Mitsuba's own: ``spp`` and ``seed`` are 32-bit unsigned, ``max_depth`` is a
32-bit signed int.
"""

from __future__ import annotations

import math
import re
import tomllib

import jsonschema

from compare.scene.spectra import only_rgb_message

__all__ = [
    "SceneError",
    "SCHEMA",
    "SHAPE_TYPES",
    "LIGHT_TYPES",
    "PHYSICAL_TYPES",
    "EXPOSURE_RANGE",
    "MITSUBA_BSDF_TYPES",
    "TEXTURE_TYPES",
    "UINT32_MAX",
    "INT32_MAX",
    "FLOAT32_MAX",
    "FLOAT32_TINY",
    "MAX_EMISSION",
    "IOR_RANGE",
    "MAX_NESTING",
    "field_path",
    "nonfinite_numbers",
    "schema_problems",
    "nesting_problem",
    "load_toml",
]

#: Mitsuba's limits: sampler ``sample_count`` and ``seed`` are uint32, the
#: integrators' ``max_depth`` is int32; float32 is the largest finite float.
UINT32_MAX = 2**32 - 1
INT32_MAX = 2**31 - 1
FLOAT32_MAX = 3.4028234663852886e38
#: The smallest normal float32 (2^-126): below it a float32 is subnormal, and
#: Dr.Jit's LLVM kernels flush subnormals to 0 (so 1 / x becomes inf).
FLOAT32_TINY = 1.1754943508222875e-38
#: Display exposure in stops, the scene's ``render.exposure`` and the CLI's ``--exposure``.
EXPOSURE_RANGE = (-20.0, 20.0)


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
#: A spectrum where a colour may go (compare.scene.spectra checks its content):
#: sampled values, a named measured reflectance or a named illuminant.
SPECTRUM_FORM = {
    "type": "object",
    "anyOf": [
        {"required": ["wavelengths"]},
        {"required": ["colorchecker"]},
        {"required": ["illuminant"]},
    ],
}


def _colour(base):
    """A colour schema that also takes a spectrum table."""
    return {"anyOf": [*base["anyOf"], SPECTRUM_FORM]}


_TRANSFORM = {
    "type": "array",
    "items": {
        "type": "object",
        "additionalProperties": False,
        "minProperties": 1,
        "maxProperties": 1,
        "properties": {
            "translate": _vec3(),
            "scale": {
                "anyOf": [{"type": "number", "exclusiveMinimum": 0}, _vec3(exclusiveMinimum=0)]
            },
            "rotate": {
                "type": "object",
                "additionalProperties": False,
                "required": ["axis", "angle"],
                "properties": {"axis": _vec3(), "angle": {"type": "number"}},
            },
            # an affine 4 x 4 matrix, row-major, column vectors (p_world = M p)
            "matrix": {
                "type": "array",
                "minItems": 4,
                "maxItems": 4,
                "items": {
                    "type": "array",
                    "minItems": 4,
                    "maxItems": 4,
                    "items": {"type": "number"},
                },
            },
        },
    },
}

#: A texture where a colour may go (``kd``): Mitsuba's ``bitmap`` (an image file
#: relative to the scene, 8-bit images read as sRGB) or ``checkerboard``.
_UV = {
    "type": "array",
    "minItems": 3,
    "maxItems": 3,
    "items": {"type": "array", "minItems": 3, "maxItems": 3, "items": {"type": "number"}},
}
TEXTURE_TYPES = ("bitmap", "checkerboard")
_TEXTURE = {
    "type": "object",
    "required": ["texture"],
    "properties": {"texture": {"enum": list(TEXTURE_TYPES)}},
    "allOf": [
        {
            "if": {"properties": {"texture": {"const": "bitmap"}}},
            "then": {
                "additionalProperties": False,
                "required": ["filename"],
                "properties": {
                    "texture": {},
                    "filename": {"type": "string", "minLength": 1},
                    "filter_type": {"enum": ["bilinear", "nearest"]},
                    "wrap_mode": {"enum": ["repeat", "mirror", "clamp"]},
                    "to_uv": _UV,
                },
            },
        },
        {
            "if": {"properties": {"texture": {"const": "checkerboard"}}},
            "then": {
                "additionalProperties": False,
                "properties": {
                    "texture": {},
                    "color0": _rgb(0.0, 1.0),
                    "color1": _rgb(0.0, 1.0),
                    "to_uv": _UV,
                },
            },
        },
    ],
}

_GEOMETRY = {
    "sphere": {"center": _vec3(), "radius": {"type": "number", "exclusiveMinimum": 0}},
    "rectangle": {
        "size": {
            "anyOf": [
                {"type": "number", "exclusiveMinimum": 0},
                {
                    "type": "array",
                    "minItems": 2,
                    "maxItems": 2,
                    "items": {"type": "number", "exclusiveMinimum": 0},
                },
            ]
        }
    },
    "disk": {"radius": {"type": "number", "exclusiveMinimum": 0}},
    "cube": {"size": {"type": "number", "exclusiveMinimum": 0}},
    "cylinder": {"radius": {"type": "number", "exclusiveMinimum": 0}, "p0": _vec3(), "p1": _vec3()},
    "mesh": {"file": {"type": "string", "minLength": 1}, "face_normals": {"type": "boolean"}},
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
        branches.append(
            {
                "if": {"properties": {"type": {"const": kind}}, "required": ["type"]},
                "then": {
                    "additionalProperties": False,
                    "properties": properties,
                    "required": required,
                },
            }
        )
    required = ["type", "material"] if with_material else ["type"]
    return {
        "type": "object",
        "required": required,
        "properties": {"type": {"enum": list(SHAPE_TYPES)}},
        "allOf": branches,
    }


#: The largest emission a light may have (radiance W/(m^2 sr), intensity W/sr,
#: irradiance W/m^2, an ambient Ia): every render accumulates in float32 and
#: its moments square each sample (float32's largest square is 3.4e38, from
#: values of 1.8e19), so a brighter light overflows to inf; 1e18 leaves a
#: factor 18 for the geometry and the BRDF. A file that asks for more is
#: refused when it is read, naming the field, not after minutes of rendering.
#: The bound is on what the light delivers, not on one coefficient
#: (:func:`compare.scene.model.peak_emission`): a spectrum's RGB meaning and
#: its largest value (an illuminant scaled to ``Y``), and I / kc for a point
#: or spot light with OpenGL attenuation (kc = 1e-30 is a normal float, and
#: I / kc overflows all the same); :mod:`compare.scene.load` checks those.
#: How a message says that a file outside the scene's folder can be read: the
#: command line's flag and the Python keyword (import_xml, LoadOptions).
OUTSIDE_HINT = "--allow-outside reads it; allow_outside=True in Python"

MAX_EMISSION = 1e18
_EMISSION = _colour(_rgb(0.0, MAX_EMISSION))

#: OpenGL's distance attenuation [kc, kl, kq]: 1 / (kc + kl d + kq d^2), Phong renderer only.
_ATTENUATION = _vec3(minimum=0)

#: An index of refraction (a material's ``ior``, relative to the outside; a
#: physical BSDF's ``int_ior`` / ``ext_ior``): real dielectrics at visible
#: wavelengths lie from 1 (vacuum) to about 4 (silicon, germanium), and the
#: ratio of two of them (an air bubble in water: 0.75) within [1/4, 4];
#: [0.1, 10] holds every such value with room to spare and keeps eta and
#: 1 / eta, which Fresnel's equations square in float32, far from overflow
#: (Mitsuba itself takes any positive value; 1e30 is no material).
IOR_RANGE = (0.1, 10.0)
_IOR = {"type": "number", "minimum": IOR_RANGE[0], "maximum": IOR_RANGE[1]}
_ANGLE = {"type": "number", "exclusiveMinimum": 0, "maximum": 90}

_LIGHTS = {
    "point": (
        {"position": _vec3(), "intensity": _EMISSION, "attenuation": _ATTENUATION},
        ["position", "intensity"],
    ),
    "spot": (
        {
            "position": _vec3(),
            "direction": _vec3(),
            "target": _vec3(),
            "intensity": _EMISSION,
            "cutoff_angle": _ANGLE,
            "beam_width": _ANGLE,
            "falloff": {"enum": ["mitsuba", "opengl"]},
            "spot_exponent": {"type": "number", "minimum": 0},
            "attenuation": _ATTENUATION,
        },
        ["position", "intensity"],
    ),
    "directional": (
        {"direction": _vec3(), "irradiance": _EMISSION},
        ["direction", "irradiance"],
    ),
    "area": (
        {"shape": _shape_schema(with_material=False), "radiance": _EMISSION},
        ["shape", "radiance"],
    ),
    "ambient": ({"Ia": _EMISSION}, ["Ia"]),
    # a uniform environment of radiance Le (Mitsuba's constant): the Phong side's ambient
    "constant": ({"radiance": _EMISSION}, ["radiance"]),
    # an environment map (Mitsuba's envmap): a lat-long image of radiance, times scale
    "envmap": (
        {
            "filename": {"type": "string", "minLength": 1},
            "scale": {"type": "number", "exclusiveMinimum": 0, "maximum": MAX_EMISSION},
            "transform": _TRANSFORM,
        },
        ["filename"],
    ),
}
LIGHT_TYPES = tuple(_LIGHTS)

PHYSICAL_TYPES = ("diffuse", "roughplastic", "plastic", "roughconductor")
#: A colour of a physical BSDF: a number or [r, g, b] in [0, 1], or a Mitsuba
#: plugin table (an RGB, a spectrum or a texture; Mitsuba's loader checks it).
_SPECTRUM = {"anyOf": [_COEFF, {"type": "object", "required": ["type"]}]}
#: Mitsuba BSDFs a ``physical`` override may also name (an imported scene keeps
#: the user's own BSDF): any parameters, checked by Mitsuba's own loader.
MITSUBA_BSDF_TYPES = (
    "conductor",
    "twosided",
    "principled",
    "dielectric",
    "thindielectric",
    "roughdielectric",
    "blendbsdf",
    "mask",
    "bumpmap",
    "normalmap",
    "pplastic",
    "measured",
    "hair",
    "null",
    "polarizer",
    "retarder",
    "circular",
    "principledthin",
)
_PHYSICAL = {
    "type": "object",
    "required": ["type"],
    "properties": {"type": {"enum": list(PHYSICAL_TYPES + MITSUBA_BSDF_TYPES)}},
    "allOf": [
        {
            "if": {"properties": {"type": {"const": "diffuse"}}},
            "then": {
                "additionalProperties": False,
                "properties": {"type": {}, "reflectance": _SPECTRUM},
            },
        },
        {
            "if": {"properties": {"type": {"const": "roughplastic"}}},
            "then": {
                "additionalProperties": False,
                "properties": {
                    "type": {},
                    "diffuse_reflectance": _SPECTRUM,
                    "specular_reflectance": _SPECTRUM,
                    "alpha": {"type": "number", "exclusiveMinimum": 0, "maximum": 1},
                    "distribution": {"enum": ["ggx", "beckmann"]},
                    "int_ior": {"type": "number", "exclusiveMinimum": 1, "maximum": IOR_RANGE[1]},
                    "ext_ior": _IOR,
                    "nonlinear": {"type": "boolean"},
                    "sample_visible": {"type": "boolean"},
                },
            },
        },
        # plastic is Mitsuba's smooth coating: no alpha (roughplastic has one)
        {
            "if": {"properties": {"type": {"const": "plastic"}}},
            "then": {
                "additionalProperties": False,
                "properties": {
                    "type": {},
                    "diffuse_reflectance": _SPECTRUM,
                    "specular_reflectance": _SPECTRUM,
                    "int_ior": {"type": "number", "exclusiveMinimum": 1, "maximum": IOR_RANGE[1]},
                    "ext_ior": _IOR,
                    "nonlinear": {"type": "boolean"},
                },
            },
        },
        {
            "if": {"properties": {"type": {"const": "roughconductor"}}},
            "then": {
                "additionalProperties": False,
                "properties": {
                    "type": {},
                    "material": {"type": "string"},
                    "specular_reflectance": _SPECTRUM,
                    "eta": _SPECTRUM,
                    "k": _SPECTRUM,
                    "distribution": {"enum": ["ggx", "beckmann"]},
                    "alpha": {"type": "number", "exclusiveMinimum": 0, "maximum": 1},
                    "alpha_u": {"type": "number", "exclusiveMinimum": 0, "maximum": 1},
                    "alpha_v": {"type": "number", "exclusiveMinimum": 0, "maximum": 1},
                    "sample_visible": {"type": "boolean"},
                },
            },
        },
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
            "type": "object",
            "additionalProperties": False,
            "required": ["origin", "target", "fov", "width", "height"],
            "properties": {
                "origin": _vec3(),
                "target": _vec3(),
                "up": _vec3(),
                "fov": {"type": "number", "exclusiveMinimum": 0, "exclusiveMaximum": 180},
                "fov_axis": {"enum": ["x", "y"]},
                "width": {"type": "integer", "minimum": 1, "maximum": 16384},
                "height": {"type": "integer", "minimum": 1, "maximum": 16384},
            },
        },
        "render": {
            "type": "object",
            "additionalProperties": False,
            "properties": {
                "spp": {"type": "integer", "minimum": 1, "maximum": UINT32_MAX},
                "seed": {"type": "integer", "minimum": 0, "maximum": UINT32_MAX},
                "max_depth": {"type": "integer", "minimum": 1, "maximum": INT32_MAX},
                "exposure": {
                    "type": "number",
                    "minimum": EXPOSURE_RANGE[0],
                    "maximum": EXPOSURE_RANGE[1],
                },
            },
        },
        "materials": {
            "type": "object",
            "minProperties": 1,
            "additionalProperties": {
                "type": "object",
                "additionalProperties": False,
                "required": ["kd"],
                "properties": {
                    "kd": {"anyOf": [*_COEFF["anyOf"], _TEXTURE, SPECTRUM_FORM]},
                    "ks": _colour(_COEFF),
                    "ka": _colour(_COEFF),
                    "shininess": {"type": "number", "minimum": 0},
                    "transmission": {"type": "number", "minimum": 0, "maximum": 1},
                    "twosided": {"type": "boolean"},
                    "ior": _IOR,
                    "physical": _PHYSICAL,
                },
            },
        },
        "shapes": {"type": "array", "items": _shape_schema(with_material=True)},
        "lights": {
            "type": "array",
            "minItems": 1,
            "items": {
                "type": "object",
                "required": ["type"],
                "properties": {"type": {"enum": list(LIGHT_TYPES)}},
                "allOf": [
                    {
                        "if": {"properties": {"type": {"const": kind}}, "required": ["type"]},
                        "then": {
                            "additionalProperties": False,
                            "required": req,
                            "properties": {"type": {}, **props},
                        },
                    }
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


def _finite(value) -> bool:
    """A number Mitsuba can compute with: not NaN, not +-inf, within float32's range."""
    try:
        return math.isfinite(value) and abs(value) <= FLOAT32_MAX
    except OverflowError:  # an int too large for a float
        return False


def nonfinite_numbers(data, parts=()):
    """Yield ``(path parts, value)`` for every number in ``data`` (parsed TOML:
    dicts, lists, scalars) that is not finite in float32; booleans are not numbers."""
    if isinstance(data, dict):
        for key, value in data.items():
            yield from nonfinite_numbers(value, parts + (key,))
    elif isinstance(data, list):
        for i, value in enumerate(data):
            yield from nonfinite_numbers(value, parts + (i,))
    elif isinstance(data, (int, float)) and not isinstance(data, bool) and not _finite(data):
        yield parts, data


def _nonfinite_message(parts, value) -> str:
    where = field_path(parts)
    if isinstance(value, float) and not math.isfinite(value):
        return f"{where}: found {value!r}, expected a finite number"
    return (
        f"{where}: found {value:.4g}, expected a finite number "
        f"(|x| <= {FLOAT32_MAX:.4g}: Mitsuba computes in float32)"
    )


def _has_nonfinite(value) -> bool:
    return next(nonfinite_numbers(value), None) is not None


#: What an empty string or list at a field is missing, by the field's name.
_NOUNS = {
    "description": "a non-empty description",
    "name": "a non-empty name",
    "file": "a mesh file path",
    "lights": "at least one light",
    "materials": "at least one material",
}
_LIMITS = {UINT32_MAX: "2^32 - 1, Mitsuba's limit", INT32_MAX: "2^31 - 1, Mitsuba's limit"}


def _bound(op, value) -> str:
    note = _LIMITS.get(value) if isinstance(value, int) else None
    return f"{op} {value}" + (f" ({note})" if note else "")


def _expected(schema) -> str:
    """A short human description of what a (sub)schema accepts."""
    if "anyOf" in schema:
        if schema is SPECTRUM_FORM:
            return "a spectrum table (wavelengths, colorchecker or illuminant)"
        return " or ".join(dict.fromkeys(_expected(s) for s in schema["anyOf"]))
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
        bounds.append(_bound(">=", schema["minimum"]))
    if "exclusiveMinimum" in schema:
        bounds.append(_bound(">", schema["exclusiveMinimum"]))
    if "maximum" in schema:
        bounds.append(_bound("<=", schema["maximum"]))
    if "exclusiveMaximum" in schema:
        bounds.append(_bound("<", schema["exclusiveMaximum"]))
    names = {
        "number": "number",
        "integer": "integer",
        "string": "string",
        "boolean": "boolean (true/false)",
        "object": "table",
    }
    base = names.get(kind, kind or "value")
    return base + (" " + " and ".join(bounds) if bounds else "")


def _message(error: jsonschema.ValidationError) -> str:
    where = field_path(error.absolute_path)
    last = error.absolute_path[-1] if error.absolute_path else None
    v = error.validator
    if (
        v in ("type", "anyOf")
        and isinstance(error.instance, dict)
        and any(k in error.instance for k in ("wavelengths", "colorchecker", "illuminant"))
    ):
        return only_rgb_message(where)
    if v == "anyOf" and isinstance(error.instance, dict) and "texture" in error.instance:
        # a texture table: what is wrong inside it, not the list of every alternative
        deeper = [
            e
            for e in error.context
            if len(e.absolute_path) > len(error.absolute_path)
            or e.validator in ("additionalProperties", "required", "enum")
        ]
        if deeper:
            return _message(max(deeper, key=lambda e: len(e.absolute_path)))
    if v == "additionalProperties":
        allowed = sorted(error.schema.get("properties", {}))
        extra = sorted(set(error.instance) - set(allowed))
        keys = ", ".join(repr(k) for k in extra)
        prefix = f"{where}.".replace("(top level).", "")
        hint = ""
        if error.instance.get("type") == "plastic" and "alpha" in extra:
            hint = "; plastic is smooth, use type = 'roughplastic' for a rough coating with alpha"
        return (
            f"unknown key {keys} at {prefix}{extra[0] if len(extra) == 1 else '*'}"
            f" (expected one of: {', '.join(allowed)}{hint})"
        )
    if v == "required":
        missing = error.message.split("'")[1] if "'" in error.message else error.message
        return f"{where}: missing required field '{missing}'"
    if v in ("minProperties", "maxProperties") and error.schema is _TRANSFORM["items"]:
        return (
            f"{where}: found {_describe(error.instance)}, expected exactly one of translate, "
            "rotate, scale, matrix"
        )
    if v in ("minProperties", "minItems", "minLength") and not error.instance:
        noun = _NOUNS.get(last, f"at least {error.validator_value} entry")
        return f"{where}: is empty, expected {noun}"
    return f"{where}: found {_describe(error.instance)}, expected {_expected(error.schema)}"


#: Schema checks of a value that a non-finite number inside it fails or
#: passes by accident; the finiteness message replaces them.
_VALUE_CHECKS = {"type", "anyOf", "minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"}


def schema_problems(data) -> list[str]:
    """One message per problem of parsed TOML ``data``, sorted by field path:
    non-finite numbers first (:func:`nonfinite_numbers`), then the schema."""
    validator = jsonschema.Draft202012Validator(SCHEMA)
    found = [(parts, _nonfinite_message(parts, value)) for parts, value in nonfinite_numbers(data)]
    seen = {tuple(parts) for parts, _ in found}
    for error in sorted(validator.iter_errors(data), key=lambda e: list(map(str, e.absolute_path))):
        # anyOf failures: report once, at the field, with both alternatives.
        key = tuple(error.absolute_path)
        if error.validator == "if":
            continue
        if error.validator in _VALUE_CHECKS and _has_nonfinite(error.instance):
            continue
        if key in seen and error.validator not in ("additionalProperties", "required"):
            continue
        seen.add(key)
        found.append((key, _message(error)))
    return [msg for _, msg in sorted(found, key=lambda item: list(map(str, item[0])))]


# ----------------------------------------------------------------------------
# Nesting
# ----------------------------------------------------------------------------

#: The deepest nesting of arrays and tables a scene file may have. The
#: project's deepest field is 8 levels down (``lights[0].shape.transform[0]
#: .matrix[0][0]``), an imported BSDF a dozen (``blendbsdf`` of ``twosided``
#: of ...); every reader of the data (tomllib, the schema, the finiteness
#: walk, the hash) recurses once or a few times per level, so a bound far
#: below Python's recursion limit (1000 frames) refuses a hostile file with
#: its own message instead of a RecursionError.
MAX_NESTING = 64

#: The tokens of TOML text that matter for nesting: strings and comments
#: (skipped: a bracket inside them does not nest), and brackets.
_TOML_TOKENS = re.compile(
    r'"""(?:[^\\]|\\.)*?"""|\'\'\'.*?\'\'\'|"(?:[^"\\\n]|\\.)*"|\'[^\'\n]*\'|#[^\n]*|[\[\]{}]',
    re.DOTALL,
)


def nesting_problem(text: str) -> str | None:
    """What is wrong with the nesting of TOML ``text`` (None: nothing), before
    it is parsed: arrays and inline tables (``[``, ``{``) more than
    :data:`MAX_NESTING` deep, outside strings and comments; the message names
    the line. Table headers (``[a]``, ``[[a]]``) count as the brackets they
    are (at most 2): the depth of their dotted keys is
    :func:`data_depth`'s, once parsed."""
    depth = 0
    for token in _TOML_TOKENS.finditer(text):
        bracket = token.group()
        if bracket in "[{":
            depth += 1
            if depth > MAX_NESTING:
                return (
                    f"arrays or tables nested more than {MAX_NESTING} deep "
                    f"({_line_column(text, token.start())}), expected at most "
                    f"{MAX_NESTING} levels (the project's deepest field needs 8)"
                )
        elif bracket in "]}":
            depth = max(0, depth - 1)
    return None


def _line_column(text: str, offset: int) -> str:
    """``at line L, column C`` of ``offset`` in ``text`` (from 1), as tomllib says it."""
    line = text.count("\n", 0, offset) + 1
    return f"at line {line}, column {offset - text.rfind(chr(10), 0, offset)}"


def data_depth(data) -> int:
    """How many levels of tables and arrays ``data`` (parsed TOML) nests below
    its top-level table (``x = [[1]]``: 2); an iterative walk, so that it
    cannot itself exceed the recursion limit."""
    deepest, stack = 0, [(data, 0)]
    while stack:
        value, depth = stack.pop()
        if isinstance(value, dict):
            children = value.values()
        elif isinstance(value, list):
            children = value
        else:
            continue
        deepest = max(deepest, depth)
        if deepest > MAX_NESTING:
            return deepest
        stack.extend((child, depth + 1) for child in children)
    return deepest


def load_toml(text: str, path) -> dict:
    """Parsed TOML ``text`` of the file ``path``; :class:`SceneError` (one line
    naming the file) for nesting beyond :data:`MAX_NESTING` (by brackets
    before parsing, by dotted keys after: ``[a.a.a...]`` builds its tables
    without brackets), an integer literal of more than 4300 digits (Python's
    limit for converting one) or invalid TOML."""
    problem = nesting_problem(text)
    if problem is not None:
        raise SceneError(path, [problem])
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(path, [f"not valid TOML: {exc}"]) from None
    except ValueError:  # int() of a literal beyond Python's 4300 digits (tomllib lets it through)
        digits = re.search(r"\d{4301,}", text)
        where = f" ({_line_column(text, digits.start())})" if digits else ""
        raise SceneError(
            path,
            [
                f"not valid TOML: a number of more than 4300 digits{where}, "
                "expected one that fits a field (integers of at most 64 bits)"
            ],
        ) from None
    except RecursionError:  # pragma: no cover - the bracket count refuses it first
        raise SceneError(
            path, [f"nested too deep to read, expected at most {MAX_NESTING} levels"]
        ) from None
    if data_depth(data) > MAX_NESTING:
        raise SceneError(
            path,
            [
                f"tables nested more than {MAX_NESTING} deep (dotted keys), expected at most "
                f"{MAX_NESTING} levels (the project's deepest field needs 8)"
            ],
        )
    return data
