"""Scene files: TOML in, a validated, immutable :class:`Scene` out.

A scene file declares the camera, materials, shapes, lights and render
defaults (the README documents every field). Loading is two steps:

1. the parsed TOML is checked against a JSON schema (unknown keys, types,
   ranges), one error message per problem, each naming the file, the field
   path (``shapes[2].radius``), what was found and what was expected;
2. cross-field checks the schema cannot express: material references, mesh
   files (present, inside the scene's folder, and loaded by Mitsuba's own
   loader: :mod:`compare.scene.assets`), conductor names Mitsuba has data
   for, a non-degenerate camera, uniform scale on spheres, a description
   that is not blank.

``kd + ks > 1`` is allowed with a warning that says what each model makes of
it (:class:`~compare.scene.model.Material`).

Conventions: positions in scene units (metres), angles in degrees, colours
as linear RGB (Rec.709 primaries) given as a scalar or an ``[r, g, b]``
triple; point-light intensity in W/sr, directional irradiance in W/m^2,
area-light radiance in W/(m^2 sr).
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from compare.scene.emitters import EMITTER_SHAPES, emitter_geometry
from compare.scene.assets import (
    PlyError,
    arrays_problems,
    bsdf_problems,
    conductor_names,
    image_header,
    mesh_problems,
    mesh_read_bytes,
    over_limit,
    ply_counts,
    texture_read_bytes,
    texture_stats,
)
from compare.scene.model import (
    AmbientLight,
    AreaLight,
    Camera,
    ConstantLight,
    DirectionalLight,
    DEFAULT_SHININESS,
    EnvmapLight,
    Material,
    PointLight,
    RenderSettings,
    Scene,
    Shape,
    SpotLight,
    emission_key,
    peak_emission,
    rgb3,
    transform_matrix,
)
from compare.scene.schema import (
    FLOAT32_TINY,
    MAX_EMISSION,
    MITSUBA_BSDF_TYPES,
    OUTSIDE_HINT,
    SceneError,
    field_path,
    load_toml,
    schema_problems,
)
from compare.scene.spectra import SpectrumError, parse_spectrum, spectrum_rgb

__all__ = [
    "load_scene",
    "parse_scene",
    "read_document",
    "LoadOptions",
    "SceneDocument",
    "SceneError",
    "MAX_PARAM_CHARS",
    "field_path",
]


# ----------------------------------------------------------------------------
# Parsing
# ----------------------------------------------------------------------------


def _matrix_problem(value) -> str | None:
    """What is wrong with a transform's 4 x 4 ``matrix`` (None if nothing):
    it must be affine (last row 0 0 0 1) and invertible."""
    m = np.asarray(value, dtype=np.float64)
    if not np.allclose(m[3], [0.0, 0.0, 0.0, 1.0], rtol=0, atol=1e-9):
        return f"found last row {m[3].tolist()}, expected [0, 0, 0, 1] (an affine transform)"
    if abs(np.linalg.det(m[:3, :3])) < 1e-12:
        return "found a singular matrix (determinant 0), expected an invertible transform"
    return None


def _uniform_scale(linear) -> bool:
    """The 3 x 3 ``linear`` part is a rotation times a uniform scale (no shear)."""
    g = linear.T @ linear
    s2 = np.trace(g) / 3.0
    return bool(np.allclose(g, s2 * np.eye(3), rtol=0, atol=1e-9 * max(s2, 1e-300)))


def _shape(
    raw: dict, where: str, folder: Path | None, problems: list, meshes=None, gate=None
) -> Shape:
    params = {k: v for k, v in raw.items() if k not in ("type", "material", "transform")}
    steps = tuple((next(iter(s)), next(iter(s.values()))) for s in raw.get("transform", []))
    for i, (op, value) in enumerate(steps):
        if op == "rotate" and np.linalg.norm(value["axis"]) == 0:
            problems.append(
                f"{where}.transform[{i}].rotate.axis: found [0, 0, 0], expected a non-zero axis"
            )
        if op == "matrix" and (problem := _matrix_problem(value)):
            problems.append(f"{where}.transform[{i}].matrix: {problem}")
    kind = raw["type"]
    if kind == "sphere":
        params.setdefault("center", [0.0, 0.0, 0.0])
        params.setdefault("radius", 1.0)
        scales = [rgb3(v) for op, v in steps if op == "scale"]
        if any(max(s) - min(s) > 1e-12 * max(s) for s in scales):
            problems.append(
                f"{where}.transform: found a non-uniform scale on a sphere, "
                "expected a uniform scale (use radius)"
            )
        elif any(op == "matrix" for op, _ in steps) and not problems_in(problems, where):
            if not _uniform_scale(Shape(kind, None, params, steps).to_world()[:3, :3]):
                problems.append(
                    f"{where}.transform: found a matrix that scales a sphere "
                    "non-uniformly or shears it, expected a rotation, uniform scale "
                    "and translation"
                )
    elif kind == "cylinder":
        params.setdefault("radius", 1.0)
        params.setdefault("p0", [0.0, 0.0, 0.0])
        params.setdefault("p1", [0.0, 0.0, 1.0])
        if np.linalg.norm(np.subtract(params["p1"], params["p0"])) == 0:
            problems.append(
                f"{where}.p1: found {params['p1']}, equal to p0, expected a "
                "cylinder of non-zero length"
            )
    elif kind == "rectangle":
        size = params.get("size", 2.0)
        params["size"] = (
            [float(size)] * 2 if isinstance(size, (int, float)) else [float(s) for s in size]
        )
    elif kind == "disk":
        params.setdefault("radius", 1.0)
    elif kind == "cube":
        params.setdefault("size", 2.0)
    elif kind == "mesh":
        params.setdefault("face_normals", False)
        if meshes is not None and params["file"] in meshes:  # an imported mesh, in memory
            arrays = meshes[params["file"]]
            problems += [
                f"{where}.file: {p}" for p in arrays_problems(arrays, repr(params["file"]))
            ]
            params["arrays"] = arrays
        elif folder is not None:
            rel = params["file"]
            target = _inside(folder, rel, f"{where}.file", "mesh file", problems, gate)
            if target is None:
                pass
            elif target.suffix.lower() not in (".obj", ".ply"):
                problems.append(f"{where}.file: found {rel!r}, expected an .obj or .ply file")
            elif (gate or _MemoryGate()).refuses(
                mesh_read_bytes(target), f"{where}.file", _mesh_found(rel, target), problems
            ):
                pass  # refused before Mitsuba's loader reads it
            else:
                problems += [
                    f"{where}.file: {p}"
                    for p in mesh_problems(target, repr(rel), face_normals=params["face_normals"])
                ]
            params["file"] = str(target or (folder / rel).resolve())
    return Shape(kind, raw.get("material"), params, steps)


class _MemoryGate:
    """Refuses a texture or mesh file, before it is decoded, whose reading
    would not fit in memory: the estimate from its header or size
    (:func:`~compare.scene.assets.texture_read_bytes`,
    :func:`~compare.scene.assets.mesh_read_bytes`) against ``limit`` (bytes:
    ``--memory-limit``), else ``$LIGHTING_COMPARE_MEMORY_LIMIT``, else the
    memory available now (:func:`compare.scene.assets.memory_limit`)."""

    def __init__(self, limit: int | None = None, *, allow_outside: bool = False):
        self.limit = limit
        #: files a scene names may lie outside its folder (``--allow-outside``)
        self.allow_outside = bool(allow_outside)

    def refuses(self, nbytes: int, where: str, found: str, problems: list) -> bool:
        """Record a problem at ``where`` and return True when ``nbytes`` is over the limit."""
        words = over_limit(nbytes, self.limit)
        if words is None:
            return False
        problems.append(f"{where}: found {found}: reading it needs an {words}")
        return True


def _mesh_found(rel: str, target: Path) -> str:
    """A mesh file as a refusal names it: a PLY by its header's counts, an OBJ by its size."""
    if target.suffix.lower() == ".ply":
        try:
            vertices, faces = ply_counts(target)
            return f"{rel!r}, a PLY of {vertices} vertices and {faces} faces (its header)"
        except (PlyError, OSError):
            pass
    return f"{rel!r}, an OBJ of {target.stat().st_size / 1e6:.1f} MB"


def problems_in(problems: list, where: str) -> bool:
    """Some problem is already recorded for field ``where`` (or inside it)."""
    return any(p.startswith(where) for p in problems)


def _inside(
    folder: Path, rel: str, where: str, what: str, problems: list, gate=None
) -> Path | None:
    """``folder / rel`` resolved (an absolute ``rel`` as it is), if it is a file
    inside ``folder`` or the ``gate`` allows files outside it (the command
    line's ``--allow-outside``); else a problem naming ``where`` (None)."""
    target = (folder / rel).resolve()
    outside = os.path.isabs(rel) or not target.is_relative_to(folder.resolve())
    if outside and not (gate is not None and gate.allow_outside):
        problems.append(
            f"{where}: found {rel!r}, expected a path inside the scene's folder {folder} "
            f"({OUTSIDE_HINT})"
        )
        return None
    if not target.is_file():
        problems.append(f"{where}: {what} {rel!r} not found (looked for {target})")
        return None
    return target


def _image_refused(file, shown: str, where: str, problems: list, gate) -> bool:
    """Whether the image ``file`` is refused before it is decoded: its header
    cannot be read, or reading it would not fit in memory (a problem at
    ``where`` either way). A file of no format the header reader knows is left
    to Mitsuba's loader."""
    try:
        header = image_header(file)
    except ValueError as exc:
        problems.append(f"{where}: found {shown}, which cannot be read as an image: {exc}")
        return True
    if header is None:
        return False
    return (gate or _MemoryGate()).refuses(
        texture_read_bytes(header), where, f"{shown}, {header}", problems
    )


#: The image formats an ``envmap`` light reads (Mitsuba's Bitmap reads them as
#: linear radiance: OpenEXR and Radiance HDR), by file suffix.
ENVMAP_SUFFIXES = (".exr", ".hdr")


def _envmap(raw: dict, where: str, folder: Path | None, problems: list, gate=None):
    """An :class:`EnvmapLight` from its table, or None after a problem: its file
    inside the scene's folder, an OpenEXR or Radiance HDR image whose header
    reads and fits in memory (``gate``), its ``transform`` a rotation (a map
    has directions, not positions: no translation, scale or mirror)."""
    rel = raw["filename"]
    if Path(rel).suffix.lower() not in ENVMAP_SUFFIXES:
        problems.append(
            f"{where}.filename: found {rel!r}, expected an OpenEXR (.exr) or Radiance HDR "
            "(.hdr) image of linear radiance"
        )
        return None
    if folder is None:
        target = Path(rel).resolve()
        if not target.is_file():
            problems.append(f"{where}.filename: environment map {rel!r} not found")
            return None
    else:
        target = _inside(folder, rel, f"{where}.filename", "environment map", problems, gate)
        if target is None:
            return None
    if _image_refused(target, repr(rel), f"{where}.filename", problems, gate):
        return None
    steps = tuple((next(iter(s)), next(iter(s.values()))) for s in raw.get("transform", []))
    rotation = transform_matrix(steps)
    r = rotation[:3, :3]
    if (
        not np.allclose(rotation[:3, 3], 0.0, atol=1e-9)
        or not np.allclose(r @ r.T, np.eye(3), atol=1e-6)
        or np.linalg.det(r) <= 0.0
    ):
        problems.append(
            f"{where}.transform: expected a rotation (an environment map turns, it is not "
            "moved, scaled or mirrored)"
        )
        return None
    return EnvmapLight(str(target), float(raw.get("scale", 1.0)), steps)


def _texture(raw: dict, where: str, folder: Path | None, problems: list, gate=None):
    """A kd texture: (the table with its file resolved, mean RGB, max RGB), or
    None after a problem. Without ``folder`` (a dict scene) a bitmap's file is
    taken as given. A bitmap's size is read from its header first, and one
    that would not fit in memory is refused before it is decoded (``gate``)."""
    spec = dict(raw)
    if spec["texture"] == "bitmap" and folder is not None:
        target = _inside(
            folder, spec["filename"], f"{where}.filename", "texture file", problems, gate
        )
        if target is None:
            return None
        spec["filename"] = str(target)
    if spec["texture"] == "bitmap" and os.path.isfile(spec["filename"]):
        shown = repr(raw["filename"])
        if _image_refused(spec["filename"], shown, f"{where}.filename", problems, gate):
            return None
    try:
        mean, peak = texture_stats(spec)
    except ValueError as exc:
        problems.append(f"{where}: {exc}")
        return None
    return spec, mean, peak


def _resolve_files(value, folder: Path, where: str, problems: list, gate=None):
    """A Mitsuba dict with every ``filename`` resolved inside ``folder``; an
    image among them is refused before it is decoded if reading it would not
    fit in memory (``gate``, as a kd texture)."""
    if isinstance(value, dict):
        out = {}
        for key, item in value.items():
            if key == "filename" and isinstance(item, str):
                target = _inside(folder, item, f"{where}.filename", "file", problems, gate)
                if target is not None:
                    _image_refused(target, repr(item), f"{where}.filename", problems, gate)
                out[key] = str(target) if target is not None else item
            else:
                out[key] = _resolve_files(item, folder, f"{where}.{key}", problems, gate)
        return out
    return value


def colour_of(raw: dict, key: str, where: str, role: str, problems: list, default=0.0):
    """(RGB, Spectrum or None) of colour field ``key`` of table ``raw``: a
    number or triple as given, or a spectrum table (:mod:`compare.scene.spectra`)
    and its one RGB meaning, clamped at 0 (a Rec.709 triple cannot hold a
    colour outside the gamut, such as the cyan patch's -0.0006 red)."""
    value = raw.get(key, default)
    if not isinstance(value, dict):
        return rgb3(value), None
    try:
        spectrum = parse_spectrum(value, role)
    except SpectrumError as exc:
        problems.append(exc.at(f"{where}.{key}"))
        return (0.0, 0.0, 0.0), None
    return tuple(max(0.0, c) for c in spectrum_rgb(spectrum)), spectrum


def _rounded(values) -> list:
    return [round(v, 6) for v in values]


def _energy_warning(mat: Material) -> str:
    """What kd + ks > 1 means, for every model (the team's decision, see Material)."""
    total = [d + s for d, s in zip(mat.kd, mat.ks)]
    return (
        f"materials.{mat.name}: kd + ks = {_rounded(total)} > 1: the classic and Blinn models "
        "use it as given; the energy-conserving BRDF (normalized variant, rungs R0-R2) uses "
        f"ks = min(ks, 1 - kd) = {_rounded(mat.conserving_ks)}"
    )


def _check_physical(mat: Material, where: str, problems: list):
    """What Mitsuba's BSDF plugins refuse that the schema cannot see; a BSDF
    type the schema does not spell out (an imported scene's own) is loaded by
    Mitsuba to see that it can be."""
    phys = mat.physical or {}
    if phys.get("type") in MITSUBA_BSDF_TYPES:
        problems += [f"{where}: {p}" for p in bsdf_problems(phys)]
    if phys.get("type") == "roughconductor" and "material" in phys:
        names = conductor_names()
        name = phys["material"]
        if names and name not in names:
            close = [n for n in names if n.lower() == name.strip().lower()]
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            problems.append(
                f"{where}.material: found {name!r}{hint}, expected one of the conductors "
                f"Mitsuba has data for: {', '.join(names)}"
            )


def _camera(raw: dict, problems: list) -> Camera:
    origin = np.asarray(raw["origin"], dtype=float)
    target = np.asarray(raw["target"], dtype=float)
    up = np.asarray(raw.get("up", [0.0, 1.0, 0.0]), dtype=float)
    view = target - origin
    if np.linalg.norm(view) < 1e-9:
        problems.append(
            f"camera.target: found {raw['target']}, equal to camera.origin; "
            "expected a target away from the origin"
        )
    elif np.linalg.norm(np.cross(view / np.linalg.norm(view), up)) < 1e-6:
        problems.append(
            f"camera.up: found {raw.get('up')}, parallel to the view direction; "
            "expected an up vector not parallel to target - origin"
        )
    return Camera(
        tuple(map(float, origin)),
        tuple(map(float, target)),
        tuple(map(float, up)),
        float(raw["fov"]),
        raw.get("fov_axis", "y"),
        int(raw["width"]),
        int(raw["height"]),
    )


def _attenuation(raw: dict, where: str, problems: list) -> tuple | None:
    """(kc, kl, kq) of a point or spot light, None without the key; the
    denominator kc + kl d + kq d^2 must be positive at every d > 0, so not
    all three may be 0 (the schema makes each >= 0), and none may be a
    subnormal float32 (0 < k < 2^-126 = 1.18e-38, e.g. 1e-45 or 1e-38:
    float32 arithmetic keeps few or no digits of it, may flush it to 0, and
    1 / k overflows)."""
    if "attenuation" not in raw:
        return None
    k = tuple(float(x) for x in raw["attenuation"])
    for j, x in enumerate(k):
        if 0.0 < x < FLOAT32_TINY:
            problems.append(
                f"{where}.attenuation[{j}]: found {x:g}, a subnormal float32, expected 0 or "
                f"at least {FLOAT32_TINY:.4g} (float32's smallest normal number: below it "
                "the renderer's float32 arithmetic loses its digits or flushes them to 0, "
                "and 1 / k overflows)"
            )
            return k
    if not any(x > 0.0 for x in k):
        problems.append(
            f"{where}.attenuation: found {raw['attenuation']}, expected [kc, kl, kq] "
            "with at least one > 0 (1 / (kc + kl d + kq d^2) must be finite)"
        )
    return k


def _emission_problems(light, raw: dict, where: str, problems: list) -> None:
    """What ``light`` delivers (:func:`~compare.scene.model.peak_emission`)
    must stay within :data:`~compare.scene.schema.MAX_EMISSION`: the schema
    bounds each number, this the products: a spectrum's RGB meaning and its
    largest value (an illuminant's ``Y`` or ``scale``, sampled values), and a
    point or spot light's I / kc. One problem per light, naming the field
    that makes it too bright."""
    if problems_in(problems, where):
        return  # one problem per light (a subnormal kc says it already)
    key = emission_key(light)
    peak = peak_emission(light)
    if peak <= MAX_EMISSION:
        return
    why = f"expected at most {MAX_EMISSION:g} (the moments square every sample in float32)"
    value = raw.get(key)
    attenuation = getattr(light, "attenuation", None)
    alone = peak_emission(light, attenuated=False)
    if isinstance(value, dict) and alone > MAX_EMISSION:  # a spectrum: the key that scales it
        sub = next((k for k in ("Y", "scale") if k in value), "values")
        found = f"{value[sub]:g}" if sub != "values" else "its values"
        problems.append(
            f"{where}.{key}.{sub}: found {found}, which makes an emission of up to "
            f"{alone:g} (its RGB meaning or largest spectral value), {why}"
        )
    elif attenuation is not None and attenuation[0] > 0.0:
        intensity = max(light.intensity)
        problems.append(
            f"{where}.attenuation[0]: found kc = {attenuation[0]:g} with {key} up to "
            f"{intensity:g} W/sr: near the light it delivers I / kc = {peak:g}, expected "
            f"I / kc <= {MAX_EMISSION:g} (the moments square every sample in float32), "
            f"i.e. kc >= {intensity / MAX_EMISSION:.4g}"
        )
    else:  # pragma: no cover - the schema bounds a plain number at MAX_EMISSION
        problems.append(f"{where}.{key}: found up to {peak:g}, {why}")


def _zero_area_problem(shape: Shape, where: str, problems: list) -> None:
    """An area light's shape must have an area the renders can spread its
    radiance over (:func:`~compare.scene.emitters.emitter_geometry` refuses a
    mesh of degenerate triangles): ``check`` refuses what a render would."""
    if problems_in(problems, where):
        return
    try:
        geometry = emitter_geometry(shape)
    except ValueError as exc:
        problems.append(f"{where}: {exc} (found a total area of 0 m^2)")
        return
    except Exception:  # noqa: BLE001 - a mesh Mitsuba cannot load: its check said so
        return
    if not geometry.area > 0.0:
        problems.append(
            f"{where}: found a total area of {geometry.area:g} m^2, expected an "
            "emitter of non-zero area"
        )


def _spot(raw: dict, where: str, problems: list) -> SpotLight | None:
    """A spot light: exactly one of direction / target, a non-zero axis,
    beam_width <= cutoff_angle (default: Mitsuba's 20 and 3/4 of the cutoff),
    spot_exponent only with the opengl falloff."""
    position = np.asarray(raw["position"], dtype=float)
    count = ("direction" in raw) + ("target" in raw)
    if count != 1:
        found = "both" if count == 2 else "neither"
        problems.append(f"{where}: found {found} of direction and target, expected exactly one")
        return None
    axis = (
        np.asarray(raw["direction"], dtype=float)
        if "direction" in raw
        else np.asarray(raw["target"], dtype=float) - position
    )
    if not np.linalg.norm(axis) > 0.0:
        key = "direction" if "direction" in raw else "target"
        what = "[0, 0, 0]" if key == "direction" else f"{raw['target']}, equal to the position"
        problems.append(f"{where}.{key}: found {what}, expected a non-zero spot axis")
        return None
    cutoff = float(raw.get("cutoff_angle", 20.0))
    beam = float(raw.get("beam_width", cutoff * 3.0 / 4.0))
    if beam > cutoff:
        problems.append(
            f"{where}.beam_width: found {raw['beam_width']}, expected a number "
            f"<= cutoff_angle ({cutoff:g})"
        )
    falloff = raw.get("falloff", "mitsuba")
    if "spot_exponent" in raw and falloff != "opengl":
        problems.append(
            f"{where}.spot_exponent: found {raw['spot_exponent']} with falloff "
            f"{falloff!r}, expected it only with falloff = 'opengl'"
        )
    return SpotLight(
        tuple(map(float, position)),
        tuple(float(x) for x in axis / np.linalg.norm(axis)),
        (0.0, 0.0, 0.0),
        cutoff,
        beam,
        falloff,
        float(raw.get("spot_exponent", 0.0)),
        _attenuation(raw, where, problems),
    )


def parse_scene(
    data: dict,
    *,
    path=None,
    name=None,
    meshes: dict | None = None,
    warnings=(),
    memory_limit: int | None = None,
    allow_outside: bool = False,
) -> Scene:
    """Validate parsed TOML ``data``; raises :class:`SceneError` listing every problem.

    ``path`` (the file) anchors relative mesh and texture paths and names the
    scene in messages; without it mesh files are not checked. ``meshes``
    ({file: :class:`~compare.scene.imported.MeshArrays`}, an importer's) are
    meshes in memory that mesh shapes name by ``file``; ``warnings`` are the
    importer's, kept with the scene's own. ``memory_limit`` (bytes, the
    command line's ``--memory-limit``; default ``$LIGHTING_COMPARE_MEMORY_LIMIT``,
    else the memory available): a texture or mesh file whose reading would
    need more, by its header or size, is a problem, found before it is decoded.
    ``allow_outside``: the files it names may lie outside its folder (the
    command line's ``--allow-outside``).
    """
    where = str(path) if path is not None else "<scene>"
    problems = schema_problems(data)
    if problems:
        raise SceneError(where, problems)
    folder = Path(path).resolve().parent if path is not None else None
    warnings = list(warnings)
    gate = _MemoryGate(memory_limit, allow_outside=allow_outside)

    if not data["description"].strip():
        problems.append("description: is blank, expected a non-empty description")

    materials = {}
    for mname, raw in data["materials"].items():
        texture = kd_max = None
        at = f"materials.{mname}"
        spectra = {}
        if isinstance(raw["kd"], dict) and "texture" in raw["kd"]:
            found = _texture(raw["kd"], f"{at}.kd", folder, problems, gate)
            if found is None:
                continue
            texture, kd, kd_max = found
        else:
            kd, spectra["kd"] = colour_of(raw, "kd", at, "reflectance", problems)
        ks, spectra["ks"] = colour_of(raw, "ks", at, "reflectance", problems)
        ka = kd
        if "ka" in raw:
            ka, spectra["ka"] = colour_of(raw, "ka", at, "reflectance", problems)
        elif texture is None:
            spectra["ka"] = spectra["kd"]
        spectra = {k: v for k, v in spectra.items() if v is not None}
        physical = raw.get("physical")
        if physical is not None and folder is not None:
            physical = _resolve_files(
                physical, folder, f"materials.{mname}.physical", problems, gate
            )
        mat = Material(
            mname,
            kd,
            ks,
            ka,
            float(raw.get("shininess", DEFAULT_SHININESS)),
            physical,
            float(raw.get("transmission", 0.0)),
            float(raw.get("ior", 1.5)),
            texture,
            kd_max,
            texture is not None and "ka" not in raw,
            bool(raw.get("twosided", True)),
            spectra,
        )
        if not mat.energy_conserving:
            warnings.append(_energy_warning(mat))
        if not problems_in(problems, f"materials.{mname}.physical"):
            _check_physical(mat, f"materials.{mname}.physical", problems)
        materials[mname] = mat

    shapes = []
    for i, raw in enumerate(data["shapes"]):
        if raw["material"] not in data["materials"]:
            problems.append(
                f"shapes[{i}].material: found {raw['material']!r}, expected one of "
                f"the materials: {', '.join(sorted(data['materials']))}"
            )
        shapes.append(_shape(raw, f"shapes[{i}]", folder, problems, meshes, gate))

    lights = []
    for i, raw in enumerate(data["lights"]):
        kind = raw["type"]
        at = f"lights[{i}]"
        count = len(lights)
        if kind == "point":
            intensity, spectrum = colour_of(raw, "intensity", at, "emission", problems)
            lights.append(
                PointLight(
                    tuple(map(float, raw["position"])),
                    intensity,
                    _attenuation(raw, at, problems),
                    spectrum=spectrum,
                )
            )
        elif kind == "spot":
            spot = _spot(raw, at, problems)
            if spot is not None:
                intensity, spectrum = colour_of(raw, "intensity", at, "emission", problems)
                lights.append(replace(spot, intensity=intensity, spectrum=spectrum))
        elif kind == "directional":
            d = np.asarray(raw["direction"], dtype=float)
            if np.linalg.norm(d) == 0:
                problems.append(
                    f"lights[{i}].direction: found [0, 0, 0], expected a non-zero vector"
                )
                continue
            irradiance, spectrum = colour_of(raw, "irradiance", at, "emission", problems)
            lights.append(
                DirectionalLight(tuple(d / np.linalg.norm(d)), irradiance, spectrum=spectrum)
            )
        elif kind == "area":
            if raw["shape"]["type"] not in EMITTER_SHAPES:
                problems.append(
                    f"lights[{i}].shape.type: found {raw['shape']['type']!r}, expected "
                    f"one of {', '.join(map(repr, EMITTER_SHAPES))} for an area light"
                )
            shape = _shape(raw["shape"], f"lights[{i}].shape", folder, problems, meshes, gate)
            _zero_area_problem(shape, f"lights[{i}].shape", problems)
            radiance, spectrum = colour_of(raw, "radiance", at, "emission", problems)
            lights.append(AreaLight(shape, radiance, spectrum=spectrum))
        elif kind == "ambient":
            ia, spectrum = colour_of(raw, "Ia", at, "emission", problems)
            lights.append(AmbientLight(ia, spectrum=spectrum))
        elif kind == "constant":
            radiance, spectrum = colour_of(raw, "radiance", at, "emission", problems)
            lights.append(ConstantLight(radiance, spectrum=spectrum))
        elif kind == "envmap":
            found = _envmap(raw, at, folder, problems, gate)
            if found is not None:
                lights.append(found)
        if len(lights) > count and lights[-1].type != "envmap":  # what the light delivers
            _emission_problems(lights[-1], raw, at, problems)
    environments = [i for i, l in enumerate(data["lights"]) if l["type"] in ("constant", "envmap")]
    if any(data["lights"][i]["type"] == "envmap" for i in environments) and len(environments) > 1:
        problems.append(
            f"lights[{environments[1]}]: found a second environment (lights "
            f"{', '.join(str(i) for i in environments)} are constant or envmap), expected one "
            "envmap at most and no constant beside it (Mitsuba's scene holds one environment "
            "emitter)"
        )

    camera = _camera(data["camera"], problems)
    if problems:
        raise SceneError(where, problems)

    r = data.get("render", {})
    render = RenderSettings(
        int(r.get("spp", 64)),
        int(r.get("seed", 0)),
        int(r.get("max_depth", 8)),
        float(r.get("exposure", 0.0)),
    )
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
        source_hash=_source_hash(data, shapes, lights, materials),
        warnings=tuple(warnings),
    )


def _source_hash(data, shapes, lights, materials) -> str:
    """SHA-256 over the scene's content (canonical JSON of the parsed TOML, so
    comments and layout do not count, overrides do) and every mesh and
    texture and environment map it uses (files, or an importer's arrays)."""
    h = hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode())
    for s in list(shapes) + [l.shape for l in lights if l.type == "area"]:
        if s.type != "mesh":
            continue
        if "arrays" in s.params:
            a = s.params["arrays"]
            for buf in (a.positions, a.indices, a.normals, a.uvs):
                if buf is not None:
                    h.update(np.ascontiguousarray(buf).tobytes())
        elif os.path.isfile(s.params["file"]):
            h.update(Path(s.params["file"]).read_bytes())
    for m in materials.values():
        if m.textured and m.kd_texture.get("filename") and os.path.isfile(m.kd_texture["filename"]):
            h.update(Path(m.kd_texture["filename"]).read_bytes())
    for light in lights:
        if light.type == "envmap" and os.path.isfile(light.filename):
            h.update(Path(light.filename).read_bytes())
    return h.hexdigest()


#: The longest name or value of a ``-D NAME=VALUE`` parameter, in characters.
MAX_PARAM_CHARS = 4096


@dataclass(frozen=True)
class LoadOptions:
    """How scene files other than the project's own are read: ``params``
    ({name: value} strings for a Mitsuba XML file's ``$name`` parameters,
    the command line's ``-D name=value``), ``allow_outside`` (files a
    scene names may lie outside its folder) and ``approximate`` (accept an
    import's approximations, the command line's ``--approximate``:
    :mod:`compare.scene.import_xml`, "Import approximations") and
    ``memory_limit`` (bytes, the command line's ``--memory-limit``: a texture
    or mesh file that would need more to read is refused before it is
    decoded; None: ``$LIGHTING_COMPARE_MEMORY_LIMIT``, else the memory
    available).

    A parameter's name and value are at most :data:`MAX_PARAM_CHARS`
    characters each (a number, a name or a file path; Python refuses to
    convert an integer of more than 4300 digits): ValueError naming it."""

    params: tuple = ()
    allow_outside: bool = False
    approximate: bool = False
    memory_limit: int | None = None

    def __post_init__(self):
        for name, value in self.params:
            for what, text in (("name", name), ("value", value)):
                if len(str(text)) > MAX_PARAM_CHARS:
                    shown = str(name) if what == "value" else f"{str(name)[:20]}..."
                    raise ValueError(
                        f"-D {shown}: found a {what} of {len(str(text))} characters, expected "
                        f"at most {MAX_PARAM_CHARS} (a number, a name or a file path)"
                    )

    @property
    def params_dict(self) -> dict:
        return dict(self.params)


@dataclass(frozen=True)
class SceneDocument:
    """A scene file read but not yet validated: ``data`` (the scene-file dict),
    ``meshes`` (an importer's in-memory meshes), ``imported`` (the
    :class:`~compare.scene.imported.ImportResult`, None for a TOML file)."""

    path: Path
    data: dict
    meshes: dict
    imported: object = None
    memory_limit: int | None = None
    allow_outside: bool = False

    @classmethod
    def imported_from(cls, path: Path, result, options: "LoadOptions") -> "SceneDocument":
        """The document of an importer's ``result`` for ``path``, read with ``options``."""
        return cls(
            path,
            result.document,
            result.meshes,
            result,
            memory_limit=options.memory_limit,
            allow_outside=options.allow_outside,
        )

    def parse(self, data: dict | None = None) -> Scene:
        """The validated scene of ``data`` (default: the file's own), its files
        read within ``memory_limit`` (:func:`parse_scene`)."""
        warnings = self.imported.warnings if self.imported is not None else ()
        scene = parse_scene(
            self.data if data is None else data,
            path=self.path,
            meshes=self.meshes,
            warnings=warnings,
            memory_limit=self.memory_limit,
            allow_outside=self.allow_outside,
        )
        if self.imported is not None:
            edited = data is not None and data is not self.data  # a sweep point's fields
            origin = replace(self.imported, edited=True) if edited else self.imported
            scene = replace(scene, origin=origin)
        return scene


def read_document(path, options: LoadOptions | None = None) -> SceneDocument:
    """Read a scene file by its suffix: ``.toml`` (the project's format),
    ``.xml`` (Mitsuba 3, :mod:`compare.scene.import_xml`) or ``.obj`` (with its
    MTL and an optional ``<stem>.overlay.toml``, :mod:`compare.scene.import_obj`).
    Raises :class:`SceneError` (one line naming the file and the element)."""
    options = options or LoadOptions()
    path = Path(path)
    if not path.is_file():
        raise SceneError(path, ["no such scene file"])
    suffix = path.suffix.lower()
    if suffix == ".xml":
        from compare.scene.import_xml import import_xml  # noqa: PLC0415 - only .xml scenes need it, ~35 ms to import

        result = import_xml(
            path,
            options.params_dict,
            allow_outside=options.allow_outside,
            approximate=options.approximate,
            memory_limit=options.memory_limit,
        )
        return SceneDocument.imported_from(path, result, options)
    if suffix == ".obj":
        from compare.scene.import_obj import import_obj, read_overlay  # noqa: PLC0415 - only .obj scenes need it, ~20 ms to import

        result = import_obj(
            path,
            read_overlay(path),
            allow_outside=options.allow_outside,
            memory_limit=options.memory_limit,
        )
        return SceneDocument.imported_from(path, result, options)
    if suffix != ".toml":
        raise SceneError(
            path,
            [
                f"found a {suffix or 'suffix-less'} file, expected a scene file: "
                ".toml (the project's format), .xml (Mitsuba 3) or .obj (with its .mtl)"
            ],
        )
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise SceneError(path, [f"not UTF-8 text: {exc}"]) from None
    return SceneDocument(
        path,
        load_toml(text, path),
        {},
        memory_limit=options.memory_limit,
        allow_outside=options.allow_outside,
    )


def load_scene(path, options: LoadOptions | None = None) -> Scene:
    """Read and validate a scene file (:func:`read_document`); raises
    :class:`SceneError` on any problem. An imported scene's ``origin`` is the
    importer's :class:`~compare.scene.imported.ImportResult` (its mapping rows)."""
    return read_document(path, options).parse()
