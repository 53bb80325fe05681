"""A validated scene as glTF 2.0 or as one plain JSON document (``lighting-compare export``).

Renderers other than the project's own (a WebGL or OpenGL shader, a course's
rasterizer) render the exported scene, and the comparison tests their images
against the same references as the project's Phong renderer (issue 22). So
the export carries the scene exactly as the harness renders it: the same
camera rays, the same lights in the same units, the Phong coefficients, and
every convention a renderer must follow to produce comparable numbers.

Files (:func:`write_export`): ``--format gltf`` writes ``DIR/<scene>.gltf``
(glTF 2.0 JSON), its binary buffer ``DIR/<scene>.bin`` and the sidecar
``DIR/<scene>.conventions.json``; ``--format json`` writes ``DIR/<scene>.json``,
the same facts as one plain document (arrays of numbers instead of glTF
buffers). Both copy the kd textures and environment maps to ``DIR/textures/``.
``<scene>`` is the scene's name made safe for a file name
(:func:`compare.io.paths.safe_name`).

Choices where the interface (issue 22) left one open, for whoever reads the files:

- **World space, identity nodes.** Every shape is one glTF node with no
  transform; its vertices and normals are already in the scene's world
  coordinates (scene units, metres). Nothing is rotated into glTF's +Y up:
  the scene's up is the camera's ``up`` vector (conventions ``up_axis``).
- **Winding**: counter-clockwise seen from the side the vertex normals point
  to (glTF's front face with an identity node): a triangle wound the other
  way (under a mirroring transform, or as a mesh file has it) is reversed.
- **Transforms** are the scene model's (compare/scene/model.py
  ``transform_matrix``; a rotation turns about its axis normalised), in
  float64, each vertex rounded to float32 once.
- **Analytic shapes are tessellated** at the resolution N
  (``--tessellation N``, default :data:`DEFAULT_TESSELLATION`): a sphere as a
  latitude-longitude grid of N segments around and N // 2 rings, the poles as
  fans (2 N (N // 2 - 1) triangles); a disk as a fan of
  N triangles; a cylinder (open, as Mitsuba's) as N facets; a rectangle as 2
  and a cube as 12 triangles (Mitsuba's own cube). Vertices lie on the true
  surface; normals are the analytic normals there; uvs are Mitsuba's own
  parameterisation of the shape (below), so that a kd texture maps alike.
- ``extras.tessellation_error`` (per node, scene units) is the Hausdorff
  distance between the triangles and the true surface: the largest distance
  from a point of either to the other. Sphere: computed from the triangles
  (the point of each triangle nearest the centre), exactly; disk and cylinder:
  the sagitta R (1 - cos(pi / N)); rectangle, cube and meshes: 0 (the
  triangles are the surface the path tracer intersects). It is exact where
  ``extras.tessellation_error_exact`` is true (a rotation and uniform scale of
  the shape, which a sphere always has); under a non-uniform scale or shear
  it is an upper bound (the sagitta times the largest stretch).
- **Meshes** are Mitsuba's own buffers of the file (its OBJ / PLY loader, so
  the vertices, the normals it computes for a file without them, and the
  uvs are the ones rendered), or an imported scene's in-memory arrays, moved
  to world space (normals by the inverse transpose). A mesh shaded with face
  normals (``face_normals`` or no normals at all) is written with its
  vertices split per triangle, each carrying its face normal.
- **uv** (``TEXCOORD_0``): Mitsuba's; v = 0 is the image's top row in both
  Mitsuba's ``bitmap`` and glTF, so uvs are written unchanged. Sphere:
  (phi / 2 pi, theta / pi) with theta from the local +z pole and phi =
  atan2(y, x) in [0, 2 pi); rectangle: ((x + 1) / 2, (y + 1) / 2) on its local
  [-1, 1]^2; disk: (r, phi / 2 pi); cylinder: (phi / 2 pi, z) on the unit
  cylinder Mitsuba builds from p0, p1 and radius; cube: Mitsuba's per-face
  uvs. Seam and pole vertices are duplicated so that every triangle
  interpolates its own uvs.
- **Camera.** ``znear`` and ``zfar`` are the harness's clip distances,
  Mitsuba's perspective defaults :data:`NEAR_CLIP` and :data:`FAR_CLIP` (the
  harness's ray starts at the near plane, on the same line as the pinhole
  ray). ``yfov`` is the vertical field of view whatever the scene's
  ``fov_axis``: 2 atan(tan(fov / 2) / aspect) for a horizontal one.
- **Lights.** A spot whose beam width equals its cutoff gets an
  ``innerConeAngle`` one float step below its ``outerConeAngle`` (glTF
  requires inner < outer); its ``extras`` keep the true angles. glTF
  ``range`` is never written (the inverse square has none); OpenGL's
  ``attenuation`` (kc, kl, kq) and the ``opengl`` falloff live in the light's
  ``extras`` only (glTF cannot express them). A directional light's record has
  ``irradiance`` (W/m^2), a point or spot light's ``intensity`` (W/sr); both
  also as ``rgb`` with its ``units``.
- **Area lights**: each is a mesh node named ``light_NNN`` (its index in the
  scene's lights), material black with the emission; the back face is black
  and emits nothing (``extras.area_light.one_sided``), so the material is
  double-sided and a renderer should draw the back black. Its
  ``center_lights`` are exactly what the Phong renderer's default ``center``
  strategy places (compare/render/phong_options.py ``area_sources``):
  ``cosine_lobe`` true means intensity I max(0, normal.w) toward w;
  ``shell_radius`` > 0 (a sphere light) means shadow rays toward it stop at
  that sphere; ``ignores_own_shape`` (a mesh, cube or cylinder light) means
  its own triangles do not shadow it. The emitter's mesh is opaque, black
  geometry for every other light.
- **Materials**: ``baseColorFactor`` is kd, or (1, 1, 1) with a
  ``baseColorTexture`` (glTF multiplies the two; a PNG or JPEG that
  Mitsuba decodes as sRGB, as glTF does, with its wrap mode and filter as the
  sampler, no mipmaps); a texture glTF cannot carry (a checkerboard, an EXR,
  a ``raw`` bitmap, one with a ``to_uv`` transform) leaves kd's mean as the
  factor and is described in ``extras.phong.kd_texture_settings`` (the file
  still copied). A transparent material (kt > 0) is
  ``alphaMode`` BLEND with alpha 1 - kt: the Phong renderer's default
  ``alpha`` mode, (1 - kt) L_surface + kt L_behind. ``doubleSided`` is true
  except for a one-sided material, whose back face the project shades black.
- **Ambient and environment** (``scenes[0].extras``): ``ambient.ia`` is the
  Ia the Phong renderer adds by default (ambient lights plus constant
  environments, radiance units, L_a = Ia ka, no 1/pi); ``environment`` lists
  each constant (its radiance) and environment map (its copied file, scale,
  rotation and Mitsuba's lat-long mapping).
- **JSON format**: the same records; arrays are flat lists (x0, y0, z0, x1,
  ...) of the very float32 values of the glTF buffer, written in their
  shortest round-trip form (parse as float64, cast to float32: the same bits);
  matrices are row-major nested lists (column vectors, p_world = M p), where
  glTF's node ``matrix`` is the same matrix column-major.

Pure functions from a validated :class:`~compare.scene.model.Scene`:
:func:`tessellate`, :func:`camera_record`, :func:`light_records`,
:func:`material_records`, :func:`conventions`, :func:`build_export` (all of
them), :func:`gltf_document` and :func:`json_document`; :func:`write_export`
writes the files (atomically, nothing before every target is known not to
clobber a file).
"""

from __future__ import annotations

import filecmp
import functools
import hashlib
import json
import math
import os
import shutil
import urllib.parse
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from compare.io.atomic import atomic_path, atomic_paths
from compare.io.jsonable import to_jsonable
from compare.io.paths import OutputPathError, check_writable_file, check_writable_folder, safe_name
from compare.scene.emitters import center_lobes, center_point, emitter_geometry
from compare.scene.export import TEMP_NAME_EXTRA, ExportError, name_limit
from compare.scene.imported import MeshArrays
from compare.scene.model import Material, Scene, Shape

__all__ = [
    "tessellated_scene",
    "FORMATS",
    "DEFAULT_TESSELLATION",
    "MIN_TESSELLATION",
    "MAX_TESSELLATION",
    "NEAR_CLIP",
    "FAR_CLIP",
    "PIXEL_CENTRES",
    "OUTPUT",
    "Tessellation",
    "ExportedMesh",
    "SceneExport",
    "parse_tessellation",
    "object_matrix",
    "tessellate",
    "sphere_error",
    "camera_to_world",
    "vertical_fov",
    "camera_record",
    "light_records",
    "center_lights",
    "material_records",
    "texture_files",
    "conventions",
    "build_export",
    "gltf_document",
    "json_document",
    "export_targets",
    "check_export_target",
    "write_export",
]

FORMATS = ("gltf", "json")
#: Segments around a full circle of a sphere, disk or cylinder by default. A
#: sphere of radius R is then within 1.5e-4 R of its triangles
#: (:func:`sphere_error`), far below a pixel in the suite's images.
DEFAULT_TESSELLATION = 256
MIN_TESSELLATION = 4
#: A sphere at this N has 4.2 million triangles (134 MiB of buffers).
MAX_TESSELLATION = 2048

#: Mitsuba's ``perspective`` sensor defaults, which the harness's sensor
#: keeps (compare/render/compile.py sets neither): the camera ray starts at
#: the near plane and ends at the far one.
NEAR_CLIP = 1e-2
FAR_CLIP = 1e4

#: The harness's pixel-centre rule (compare/render/phong.py,
#: ``_render_pixel_centers``: Mitsuba's ``sensor.sample_ray`` at film position
#: (x + 0.5, y + 0.5) / (width, height)).
PIXEL_CENTRES = (
    "pixel (i, j), i the column from the left (0 .. width - 1), j the row from the top "
    "(0 .. height - 1), is sampled by one ray from the camera's position through the film "
    "point ((i + 0.5) / width, (j + 0.5) / height), film (0, 0) the image's top-left corner: "
    "in the glTF camera's frame (looking down -Z, +Y up, +X right) its direction is "
    "((2 (i + 0.5) / width - 1) tan(yfov / 2) aspectRatio, (1 - 2 (j + 0.5) / height) "
    "tan(yfov / 2), -1), normalised. In OpenGL terms the pixel's centre, gl_FragCoord = "
    "(i + 0.5, height - 1 - j + 0.5), so rows read back with glReadPixels (bottom row "
    "first) must be flipped. The harness's ray (Mitsuba's perspective sensor) starts on "
    "that line at the near plane (znear)."
)
OUTPUT = "linear radiance, no tone mapping, no sRGB encoding, one sample at each pixel centre"

_FLOAT = 5126  # glTF componentType FLOAT
_UNSIGNED_INT = 5125
_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963
_WRAP = {"repeat": 10497, "mirror": 33648, "clamp": 33071}
_FILTER = {"bilinear": 9729, "nearest": 9728}  # LINEAR, NEAREST (Mitsuba's bitmap has no mipmaps)
_MIME = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}


def parse_tessellation(text) -> int:
    """``--tessellation N``: an integer from :data:`MIN_TESSELLATION` to
    :data:`MAX_TESSELLATION`; ``ValueError`` naming the range otherwise."""
    try:
        value = int(str(text).strip())
    except ValueError:
        value = None
    if value is None or not MIN_TESSELLATION <= value <= MAX_TESSELLATION:
        raise ValueError(
            f"found {text!r}, expected an integer from {MIN_TESSELLATION} to "
            f"{MAX_TESSELLATION} (segments around a sphere, disk or cylinder)"
        )
    return value


# ----------------------------------------------------------------------------
# Geometry
# ----------------------------------------------------------------------------


@dataclass(frozen=True)
class Tessellation:
    """Triangles of one shape in world space: ``positions`` (V, 3) and unit
    ``normals`` (V, 3) float64, ``uvs`` (V, 2) or None, ``indices`` (F, 3)
    int64, counter-clockwise seen from the side the normals point to.
    ``error``: the Hausdorff distance to the true surface (scene units),
    exact where ``exact``, else an upper bound; ``resolution``: N for a
    tessellated analytic shape, None otherwise."""

    positions: np.ndarray
    normals: np.ndarray
    uvs: np.ndarray | None
    indices: np.ndarray
    error: float
    exact: bool
    resolution: int | None


def object_matrix(shape: Shape) -> np.ndarray:
    """4 x 4 matrix (column vectors) from the Mitsuba shape's own object space to
    world: ``shape.to_world()`` after the size parameters Mitsuba's shape has
    built in (compare/render/compile.py ``_object_matrix``): sphere
    translate(center) scale(radius) of the unit sphere; rectangle
    scale(w / 2, h / 2, 1) of [-1, 1]^2; disk scale(R, R, 1) of the unit disk;
    cube scale(s / 2) of [-1, 1]^3; a cylinder translate(p0) frame(p1 - p0)
    scale(R, R, |p1 - p0|) of the unit cylinder (z from 0 to 1), the frame
    Mitsuba's ``coordinate_system`` of the axis (which sets where its u = 0 is);
    meshes none."""
    p = shape.params
    size = np.eye(4)
    if shape.type == "sphere":
        size = np.diag([float(p["radius"])] * 3 + [1.0])
        size[:3, 3] = p["center"]
    elif shape.type == "rectangle":
        size = np.diag([p["size"][0] / 2.0, p["size"][1] / 2.0, 1.0, 1.0])
    elif shape.type == "disk":
        size = np.diag([float(p["radius"])] * 2 + [1.0, 1.0])
    elif shape.type == "cube":
        size = np.diag([float(p["size"]) / 2.0] * 3 + [1.0])
    elif shape.type == "cylinder":
        p0 = np.asarray(p["p0"], dtype=np.float64)
        axis = np.asarray(p["p1"], dtype=np.float64) - p0
        length = float(np.linalg.norm(axis))
        s, t = _coordinate_system(axis / length)
        size[:3, 0] = s * float(p["radius"])
        size[:3, 1] = t * float(p["radius"])
        size[:3, 2] = axis
        size[:3, 3] = p0
    return shape.to_world() @ size


def _coordinate_system(n: np.ndarray) -> tuple:
    """Mitsuba's ``coordinate_system(n)`` (Duff et al. 2017, "Building an
    orthonormal basis, revisited"): unit s, t with (s, t, n) right-handed."""
    sign = math.copysign(1.0, n[2])
    a = -1.0 / (sign + n[2])
    b = n[0] * n[1] * a
    s = np.array([n[0] * n[0] * a * sign + 1.0, b * sign, -n[0] * sign])
    t = np.array([b, sign + n[1] * n[1] * a, -n[1]])
    return s, t


#: Mitsuba's ``cube`` mesh (src/shapes/cube.cpp, as loaded: 24 vertices, a
#: face of 4 each with its normal and uvs, 12 triangles counter-clockwise seen
#: from outside); checked against Mitsuba's own buffers by the tests.
_CUBE_POSITIONS = np.array(
    [
        [1, -1, -1], [1, -1, 1], [-1, -1, 1], [-1, -1, -1],
        [1, 1, -1], [-1, 1, -1], [-1, 1, 1], [1, 1, 1],
        [1, -1, -1], [1, 1, -1], [1, 1, 1], [1, -1, 1],
        [1, -1, 1], [1, 1, 1], [-1, 1, 1], [-1, -1, 1],
        [-1, -1, 1], [-1, 1, 1], [-1, 1, -1], [-1, -1, -1],
        [1, 1, -1], [1, -1, -1], [-1, -1, -1], [-1, 1, -1],
    ],
    dtype=np.float64,
)  # fmt: skip
_CUBE_NORMALS = np.repeat(
    np.array([[0, -1, 0], [0, 1, 0], [1, 0, 0], [0, 0, 1], [-1, 0, 0], [0, 0, -1]], np.float64),
    4,
    axis=0,
)
_CUBE_UVS = np.tile(np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float64), (6, 1))
_CUBE_FACES = np.array(
    [(4 * f + a, 4 * f + b, 4 * f + c) for f in range(6) for a, b, c in ((0, 1, 2), (3, 0, 2))],
    dtype=np.int64,
)


def _sphere_grid(n: int):
    """The unit sphere's latitude-longitude tessellation in Mitsuba's frame:
    (positions, uvs, faces); N segments in phi, N // 2 rings in theta (theta
    from the +z pole), each pole a fan whose N pole vertices carry the uv of
    their triangle's middle; the seam phi = 2 pi repeats phi = 0 with u = 1."""
    rings = n // 2
    theta = np.linspace(0.0, math.pi, rings + 1)
    phi = np.linspace(0.0, 2.0 * math.pi, n + 1)
    inner_t, inner_p = np.meshgrid(theta[1:-1], phi, indexing="ij")  # (rings - 1, n + 1)

    def on_sphere(t, p):
        return np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=-1)

    grid = on_sphere(inner_t, inner_p).reshape(-1, 3)
    grid_uv = np.stack([inner_p / (2 * math.pi), inner_t / math.pi], axis=-1).reshape(-1, 2)
    middle = (np.arange(n) + 0.5) / n
    north = np.tile([0.0, 0.0, 1.0], (n, 1))
    south = np.tile([0.0, 0.0, -1.0], (n, 1))
    positions = np.concatenate([north, grid, south])
    uvs = np.concatenate(
        [np.stack([middle, np.zeros(n)], 1), grid_uv, np.stack([middle, np.ones(n)], 1)]
    )

    def g(k, j):  # grid vertex of ring k (1 .. rings - 1) and column j (0 .. n)
        return n + (k - 1) * (n + 1) + j

    j = np.arange(n)
    faces = [np.stack([j, g(1, j), g(1, j + 1)], 1)]  # north cap
    for k in range(1, rings - 1):
        a, b, c, d = g(k, j), g(k + 1, j), g(k + 1, j + 1), g(k, j + 1)
        faces += [np.stack([a, b, c], 1), np.stack([a, c, d], 1)]
    south0 = n + (rings - 1) * (n + 1)
    faces.append(np.stack([south0 + j, g(rings - 1, j + 1), g(rings - 1, j)], 1))
    return positions, uvs, np.concatenate(faces).astype(np.int64)


def _segment_distance(p0, p1):
    """Distance from the origin to each segment p0 p1 (arrays (..., 3))."""
    d = p1 - p0
    t = np.clip(-np.sum(p0 * d, -1) / np.maximum(np.sum(d * d, -1), 1e-300), 0.0, 1.0)
    return np.linalg.norm(p0 + t[..., None] * d, axis=-1)


def _origin_distance(tri: np.ndarray) -> np.ndarray:
    """Distance from the origin to each triangle (F, 3, 3): to its plane where
    the origin's projection falls inside it, else to its nearest edge."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    normal = np.cross(b - a, c - a)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    height = np.sum(a * normal, 1)
    foot = height[:, None] * normal  # the origin's projection onto the plane
    inside = np.ones(len(tri), dtype=bool)
    for u, v in ((a, b), (b, c), (c, a)):
        inside &= np.sum(np.cross(v - u, foot - u) * normal, 1) >= 0.0
    edges = np.minimum.reduce(
        [_segment_distance(a, b), _segment_distance(b, c), _segment_distance(c, a)]
    )
    return np.where(inside, np.abs(height), edges)


@functools.lru_cache(maxsize=16)
def sphere_error(n: int) -> float:
    """The Hausdorff distance between the unit sphere and its tessellation at
    N (:func:`_sphere_grid`): the triangles are inscribed in the convex sphere,
    so it is the largest gap 1 - |x| over their points x, 1 - the least
    distance from the centre to a triangle (Ericson's closest point, per
    triangle), which is also the largest distance from a point of the sphere
    to the triangles. Times the radius in scene units; about pi^2 / N^2 for
    large N (an equatorial cell of 2 pi / N by 2 pi / N; the closed form per
    ring is in tests/scene/test_export_gltf.py)."""
    positions, _, faces = _sphere_grid(n)
    return float(1.0 - _origin_distance(positions[faces]).min())


def _disk_fan(n: int):
    """The unit disk as N triangles from the centre (a centre vertex per
    triangle, uv (0, its middle phi / 2 pi)), the rim phi = 2 pi j / N, uv (1, j / N)."""
    phi = np.linspace(0.0, 2.0 * math.pi, n + 1)
    rim = np.stack([np.cos(phi), np.sin(phi), np.zeros(n + 1)], 1)
    centre = np.zeros((n, 3))
    positions = np.concatenate([centre, rim])
    uvs = np.concatenate(
        [
            np.stack([np.zeros(n), (np.arange(n) + 0.5) / n], 1),
            np.stack([np.ones(n + 1), phi / (2 * math.pi)], 1),
        ]
    )
    j = np.arange(n)
    return positions, uvs, np.stack([j, n + j, n + j + 1], 1).astype(np.int64)


def _cylinder_band(n: int):
    """The unit cylinder (radius 1, z from 0 to 1, no caps) as N facets;
    vertices at phi = 2 pi j / N on both rims (the seam repeated), uv (j / N, z);
    outward normals (cos phi, sin phi, 0)."""
    phi = np.linspace(0.0, 2.0 * math.pi, n + 1)
    ring = np.stack([np.cos(phi), np.sin(phi), np.zeros(n + 1)], 1)
    positions = np.concatenate([ring, ring + [0.0, 0.0, 1.0]])
    normals = np.concatenate([ring, ring])
    u = phi / (2 * math.pi)
    uvs = np.concatenate([np.stack([u, np.zeros(n + 1)], 1), np.stack([u, np.ones(n + 1)], 1)])
    j = np.arange(n)
    top = j + n + 1
    faces = np.concatenate([np.stack([j, j + 1, top + 1], 1), np.stack([j, top + 1, top], 1)])
    return positions, normals, uvs, faces.astype(np.int64)


def _to_world(matrix, positions, normals):
    """Positions by ``matrix``, normals by its linear part's inverse transpose,
    normalised."""
    lin = matrix[:3, :3]
    world = positions @ lin.T + matrix[:3, 3]
    n = normals @ np.linalg.inv(lin)  # (A^-T n^T)^T
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return world, n


def _stretch(columns: np.ndarray) -> tuple:
    """(largest stretch, whether a similarity) of the linear map whose columns
    are ``columns`` (3, k): its largest singular value, and whether all
    singular values are equal (orthogonal columns of one length)."""
    sv = np.linalg.svd(columns, compute_uv=False)
    return float(sv.max()), bool(sv.max() - sv.min() <= 1e-9 * sv.max())


def _orient(positions, normals, faces):
    """``faces`` with each triangle reversed whose face normal points against
    its vertex normals' mean (a mirroring transform turns the winding)."""
    tri = positions[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    wrong = np.sum(cross * normals[faces].sum(axis=1), 1) < 0.0
    out = faces.copy()
    out[wrong] = out[wrong][:, ::-1]
    return out


@functools.lru_cache(maxsize=32)
def _file_mesh(path: str, face_normals: bool, size: int, mtime_ns: int):
    """Mitsuba's own buffers of a mesh file in object space (positions,
    normals or None, uvs or None, faces), as its ``obj`` / ``ply`` plugin
    loads it for a render (compare/render/compile.py); cached by path, size
    and modification time."""
    from compare import backend  # noqa: PLC0415 - Mitsuba starts only for a scene with a mesh file

    mi = backend.mitsuba()
    kind = "ply" if path.lower().endswith(".ply") else "obj"
    mesh = mi.load_dict({"type": kind, "filename": path, "face_normals": face_normals})
    positions = np.asarray(mesh.vertex_positions_buffer(), dtype=np.float64).reshape(-1, 3)
    normals = (
        np.asarray(mesh.vertex_normals_buffer(), dtype=np.float64).reshape(-1, 3)
        if mesh.has_vertex_normals()
        else None
    )
    uvs = (
        np.asarray(mesh.vertex_texcoords_buffer(), dtype=np.float64).reshape(-1, 2)
        if mesh.has_vertex_texcoords()
        else None
    )
    faces = np.asarray(mesh.faces_buffer(), dtype=np.int64).reshape(-1, 3)
    return positions, normals, uvs, faces


def _mesh(shape: Shape) -> Tessellation:
    """A mesh shape's own triangles in world space (module docstring)."""
    face_normals = bool(shape.params.get("face_normals", False))
    if "arrays" in shape.params:
        a = shape.params["arrays"]
        positions = np.asarray(a.positions, dtype=np.float64)
        faces = np.asarray(a.indices, dtype=np.int64).reshape(-1, 3)
        normals = None if a.normals is None else np.asarray(a.normals, dtype=np.float64)
        uvs = None if a.uvs is None else np.asarray(a.uvs, dtype=np.float64)
    else:
        stat = os.stat(shape.params["file"])
        positions, normals, uvs, faces = _file_mesh(
            shape.params["file"], face_normals, stat.st_size, stat.st_mtime_ns
        )
    if face_normals:
        normals = None  # the renderer drops them (compile.py: _array_mesh, Mitsuba's loader)
    m = shape.to_world()
    lin = m[:3, :3]
    world = positions @ lin.T + m[:3, 3]
    if np.linalg.det(lin) < 0.0:  # a mirror reverses the winding; keep the front the front
        faces = faces[:, ::-1]
    if normals is None:  # flat: one vertex per triangle corner, the face normal
        tri = world[faces]
        cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        length = np.linalg.norm(cross, axis=1, keepdims=True)
        face_n = np.where(length > 0.0, cross / np.maximum(length, 1e-300), [0.0, 0.0, 1.0])
        world = tri.reshape(-1, 3)
        normals_w = np.repeat(face_n, 3, axis=0)
        uvs = None if uvs is None else uvs[faces].reshape(-1, 2)
        faces = np.arange(len(world), dtype=np.int64).reshape(-1, 3)
    else:
        normals_w = normals @ np.linalg.inv(lin)
        length = np.linalg.norm(normals_w, axis=1, keepdims=True)
        normals_w = np.where(length > 0.0, normals_w / np.maximum(length, 1e-300), 0.0)
        faces = _orient(world, normals_w, faces)  # a triangle wound against its normals turns
    return Tessellation(world, normals_w, uvs, faces, 0.0, True, None)


def tessellate(shape: Shape, n: int = DEFAULT_TESSELLATION) -> Tessellation:
    """The triangles of ``shape`` in world space (module docstring): analytic
    shapes at resolution ``n``, meshes as they are."""
    if shape.type == "mesh":
        return _mesh(shape)
    m = object_matrix(shape)
    lin = m[:3, :3]
    if shape.type == "sphere":
        local, uvs, faces = _sphere_grid(n)
        positions, normals = _to_world(m, local, local)
        scale, similar = _stretch(lin)
        error, exact = scale * sphere_error(n), similar
    elif shape.type == "disk":
        local, uvs, faces = _disk_fan(n)
        positions, normals = _to_world(m, local, np.tile([0.0, 0.0, 1.0], (len(local), 1)))
        scale, similar = _stretch(lin[:, :2])
        error, exact = scale * (1.0 - math.cos(math.pi / n)), similar
    elif shape.type == "cylinder":
        local, local_n, uvs, faces = _cylinder_band(n)
        positions, normals = _to_world(m, local, local_n)
        scale, similar = _stretch(lin[:, :2])
        upright = abs(float(lin[:, 2] @ lin[:, 0])) + abs(float(lin[:, 2] @ lin[:, 1]))
        error = scale * (1.0 - math.cos(math.pi / n))
        exact = similar and upright <= 1e-9 * scale * float(np.linalg.norm(lin[:, 2]))
    elif shape.type == "rectangle":
        local = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], dtype=np.float64)
        uvs = (local[:, :2] + 1.0) / 2.0
        faces = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64)
        positions, normals = _to_world(m, local, np.tile([0.0, 0.0, 1.0], (4, 1)))
        error, exact, n = 0.0, True, None
    elif shape.type == "cube":
        positions, normals = _to_world(m, _CUBE_POSITIONS, _CUBE_NORMALS)
        uvs, faces = _CUBE_UVS.copy(), _CUBE_FACES.copy()
        error, exact, n = 0.0, True, None
    else:  # pragma: no cover - the schema allows no other
        raise ValueError(f"cannot tessellate a shape of type {shape.type!r}")
    return Tessellation(
        positions, normals, uvs, _orient(positions, normals, faces), float(error), exact, n
    )


# ----------------------------------------------------------------------------
# Camera, lights, materials
# ----------------------------------------------------------------------------


def _vec(x) -> list:
    return [float(v) for v in np.asarray(x, dtype=np.float64).ravel()]


def camera_to_world(camera) -> np.ndarray:
    """The glTF camera node's world matrix (4 x 4, column vectors): columns
    right, up, back (-forward) and the origin.

    Mitsuba's ``look_at`` (the harness's sensor, compare/render/compile.py
    ``_look_at``): forward f = normalize(target - origin), left =
    normalize(up x f), up' = f x left, columns (left, up', f, origin); its
    camera looks down +Z with +X to the image's left. glTF's looks down -Z with
    +X to the right: the same matrix times diag(-1, 1, -1, 1)."""
    origin = np.asarray(camera.origin, dtype=np.float64)
    forward = np.asarray(camera.target, dtype=np.float64) - origin
    forward /= np.linalg.norm(forward)
    left = np.cross(np.asarray(camera.up, dtype=np.float64), forward)
    left /= np.linalg.norm(left)
    up = np.cross(forward, left)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = -left, up, -forward, origin
    return m


def vertical_fov(camera) -> float:
    """yfov in radians: the scene's fov for ``fov_axis`` y, else
    2 atan(tan(fov_x / 2) / aspect), aspect = width / height (Mitsuba's
    perspective sensor relates its two angles so)."""
    fov = math.radians(camera.fov)
    if camera.fov_axis == "y":
        return fov
    return 2.0 * math.atan(math.tan(fov / 2.0) * camera.height / camera.width)


def camera_record(scene: Scene) -> dict:
    """The camera as glTF takes it (``yfov``, ``aspectRatio``, ``znear``,
    ``zfar``, ``matrix``: :func:`camera_to_world`) and its ``extras``."""
    cam = scene.camera
    return {
        "yfov": vertical_fov(cam),
        "aspectRatio": cam.width / cam.height,
        "znear": NEAR_CLIP,
        "zfar": FAR_CLIP,
        "matrix": camera_to_world(cam),
        "extras": {
            "width": int(cam.width),
            "height": int(cam.height),
            "fov_deg": float(cam.fov),
            "fov_axis": cam.fov_axis,
            "origin": _vec(cam.origin),
            "target": _vec(cam.target),
            "up": _vec(cam.up),
            "pixel_centres": PIXEL_CENTRES,
        },
    }


def _colour_split(rgb) -> tuple:
    """(glTF colour in [0, 1], intensity): rgb / max(rgb) and max(rgb), so that
    colour * intensity is the RGB (a channel below 0, which a spectrum's RGB
    meaning may have, is 0 in the colour; the record keeps the RGB)."""
    rgb = [float(c) for c in rgb]
    peak = max(rgb)
    if not peak > 0.0:
        return [0.0, 0.0, 0.0], 0.0
    return [max(c, 0.0) / peak for c in rgb], peak


def _look_rotation(direction) -> list:
    """The unit quaternion (x, y, z, w) that turns glTF's -Z onto ``direction``
    (a light node's orientation: glTF lights shine down their local -Z)."""
    a = np.array([0.0, 0.0, -1.0])
    b = np.asarray(direction, dtype=np.float64)
    b = b / np.linalg.norm(b)
    c = float(a @ b)
    if c < -1.0 + 1e-12:  # opposite: a half turn about x
        return [1.0, 0.0, 0.0, 0.0]
    q = np.concatenate([np.cross(a, b), [1.0 + c]])
    return _vec(q / np.linalg.norm(q))


def light_records(scene: Scene) -> list:
    """The point, spot and directional lights as ``KHR_lights_punctual``
    takes them, each with its node (``name`` light_NNN, ``translation``,
    ``rotation``) and ``extras`` (the harness's record; module docstring)."""
    out = []
    for i, light in enumerate(scene.lights):
        if light.type not in ("point", "spot", "directional"):
            continue
        rgb = light.irradiance if light.type == "directional" else light.intensity
        colour, intensity = _colour_split(rgb)
        extras = {
            "type": light.type,
            "rgb": _vec(rgb),
            "units": "W/m^2" if light.type == "directional" else "W/sr",
        }
        gltf = {"type": light.type, "color": colour, "intensity": intensity}
        node = {"name": f"light_{i:03d}"}
        if light.type == "directional":
            extras |= {"irradiance": _vec(rgb), "direction": _vec(light.direction)}
            node["rotation"] = _look_rotation(light.direction)
        else:
            extras |= {
                "intensity": _vec(rgb),
                "position": _vec(light.position),
                "attenuation": None if light.attenuation is None else _vec(light.attenuation),
            }
            node["translation"] = _vec(light.position)
        if light.type == "spot":
            outer = math.radians(light.cutoff_angle)
            inner = math.radians(light.beam_width)
            if inner >= outer:  # glTF wants inner < outer
                inner = math.nextafter(outer, 0.0)
            gltf["spot"] = {"innerConeAngle": inner, "outerConeAngle": outer}
            extras |= {
                "direction": _vec(light.direction),
                "falloff": light.falloff,
                "spot_exponent": float(light.spot_exponent),
                "cutoff_angle": float(light.cutoff_angle),
                "beam_width": float(light.beam_width),
            }
            node["rotation"] = _look_rotation(light.direction)
        gltf["name"] = node["name"]
        out.append({"index": i, "gltf": gltf, "node": node, "extras": extras})
    return out


def center_lights(scene: Scene, index: int) -> list:
    """The point lights the Phong renderer's ``center`` strategy puts for the
    area light ``scene.lights[index]``, as compare/render/phong_options.py
    ``area_sources`` builds them (the scene stage cannot import the render
    stage; the tests check the two agree): a mesh, cube or cylinder light one
    cosine lobe per normal group (compare.scene.emitters.center_lobes), a
    sphere light one isotropic point Le pi R^2 at its centre whose shadow rays
    stop at the sphere, a rectangle or disk one lobe Le A at the centroid
    nudged along its normal. Each: ``position``, ``intensity`` (RGB, W/sr;
    the peak of a lobe), ``cosine_lobe`` (I max(0, normal.w) toward w),
    ``normal``, ``shell_radius``, ``ignores_own_shape``."""
    light = scene.lights[index]
    le = np.asarray(light.radiance, dtype=np.float64)
    geo = emitter_geometry(light.shape)

    def record(position, intensity, normal=None, radius=0.0, own=False):
        return {
            "position": _vec(position),
            "intensity": _vec(intensity),
            "cosine_lobe": normal is not None,
            "normal": None if normal is None else _vec(normal),
            "shell_radius": float(radius),
            "ignores_own_shape": own,
        }

    if geo.lobes:
        return [record(p, le * a, n, own=True) for p, n, a in center_lobes(geo)]
    if geo.kind == "sphere":
        return [record(geo.centroid, le * math.pi * geo.radius**2, None, geo.radius)]
    return [record(center_point(geo), le * geo.area, geo.normal)]


def _texture_target(path: str, taken: dict) -> str:
    """``textures/<name>`` for the source file ``path`` (its stem made safe; a
    second file of the same name gets 8 hex of its path's SHA-256); ``taken``
    ({source: target}) gains it."""
    if path in taken:
        return taken[path]
    src = Path(path)
    stem = safe_name(src.stem, default="texture")
    rel = f"textures/{stem}{src.suffix.lower()}"
    if rel in taken.values():
        digest = hashlib.sha256(str(src.resolve()).encode("utf-8")).hexdigest()[:8]
        rel = f"textures/{stem}-{digest}{src.suffix.lower()}"
    taken[path] = rel
    return rel


def texture_files(scene: Scene) -> dict:
    """{source file: ``textures/...`` target} of the files an export copies:
    the materials' bitmap kd textures, then the environment maps, in the
    scene's order (cheap: no geometry)."""
    taken: dict = {}
    for mat in scene.materials.values():
        if mat.textured and mat.kd_texture["texture"] == "bitmap":
            _texture_target(mat.kd_texture["filename"], taken)
    for light in scene.lights_of("envmap"):
        _texture_target(light.filename, taken)
    return taken


def _texture_encoding(path: str, spec: dict) -> str:
    """How Mitsuba's ``bitmap`` decodes the file: "sRGB" where its reader marks
    the image sRGB-encoded (PNG and JPEG, 8- and 16-bit alike, as glTF's
    baseColorTexture is read) and ``raw`` is not set, else "linear" (EXR, HDR)."""
    from compare import backend  # noqa: PLC0415 - the scene's loader has started Mitsuba for its texture already

    mi = backend.mitsuba()
    srgb = bool(mi.Bitmap(path).srgb_gamma())
    return "sRGB" if srgb and not spec.get("raw", False) else "linear"


def material_records(scene: Scene, textures: dict | None = None) -> dict:
    """{material name: record} of every scene material: the glTF fields
    (``baseColorFactor``, ``texture`` (its ``textures/...`` path, sampler) or
    None, ``alphaMode``, ``doubleSided``) and ``extras.phong``; ``textures``
    as :func:`texture_files` gives them."""
    textures = texture_files(scene) if textures is None else textures
    out = {}
    for name, mat in scene.materials.items():
        out[name] = _material_record(mat, textures)
    return out


def _material_record(mat: Material, textures: dict) -> dict:
    kd_file, settings, texture = None, None, None
    factor = [*_vec(mat.kd), 1.0]
    if mat.textured:
        spec = dict(mat.kd_texture)
        settings = {k: to_jsonable(v) for k, v in spec.items() if k != "filename"}
        if spec["texture"] == "bitmap":
            kd_file = textures[spec["filename"]]
            settings["encoding"] = _texture_encoding(spec["filename"], spec)
            mime = _MIME.get(Path(spec["filename"]).suffix.lower())
            gltf_carries = mime is not None and settings["encoding"] == "sRGB"
            if gltf_carries and "to_uv" not in spec:
                texture = {
                    "uri": kd_file,
                    "mimeType": mime,
                    "wrap": _WRAP.get(spec.get("wrap_mode", "repeat"), _WRAP["repeat"]),
                    "filter": _FILTER.get(spec.get("filter_type", "bilinear"), _FILTER["bilinear"]),
                }
                factor = [1.0, 1.0, 1.0, 1.0]
    alpha = 1.0 - float(mat.transmission)
    factor[3] = alpha
    phong = {
        "kd": _vec(mat.kd),
        "ks": _vec(mat.ks),
        "ka": _vec(mat.ka),
        "shininess": float(mat.shininess),
        "kt": float(mat.transmission),
        "ior": float(mat.ior),
        "kd_texture": kd_file,
        "twosided": not mat.one_sided,
        "kd_texture_settings": settings,
        "kd_is_texture_mean": bool(mat.textured),
        "ka_is_kd_texture": bool(mat.ka_texture),
        "conserving_ks": _vec(mat.conserving_ks),
        "physical": to_jsonable(mat.physical),
    }
    return {
        "name": mat.name,
        "baseColorFactor": factor,
        "texture": texture,
        "alphaMode": "BLEND" if mat.transparent else "OPAQUE",
        "doubleSided": not mat.one_sided,
        "extras": {"phong": phong},
    }


# ----------------------------------------------------------------------------
# Conventions
# ----------------------------------------------------------------------------

#: The Phong renderer's formulas (compare/shading/phong.py, the integrator
#: compare/render/phong_integrator.py): unit vectors from the surface point,
#: l toward the light, v toward the eye, n the shading normal turned toward
#: the eye, r = 2 (n.l) n - l, h = (l + v) / |l + v|; d the distance to the light.
PHONG_MODEL = {
    "vectors": (
        "unit vectors from the shaded point: l toward the light, v toward the eye, n the "
        "interpolated shading normal turned toward the eye (both faces shade alike, except "
        "a one-sided material's back face, which is black); r = 2 (n.l) n - l, "
        "h = (l + v) / |l + v|; d the distance to a point light; every dot product "
        "clamped at 0 (max(0, x)^n is 0 where x <= 0, also for n = 0)"
    ),
    "light_term": (
        "I_i = I / (pi d^2) for a point light (a spot: I f(gamma)); I / (pi (kc + kl d + "
        "kq d^2)) with an attenuation; E0 / pi for a directional light; the 1/pi makes "
        "I_i kd (n.l) equal Lambert's kd / pi E"
    ),
    "phong": (
        "the default model (classic): L = Ia ka + sum_i I_i [kd max(0, n.l) + "
        "ks max(0, r.v)^n], the specular term 0 where n.l <= 0"
    ),
    "blinn": "as phong with ks max(0, n.h)^n in place of ks max(0, r.v)^n",
    "normalized": (
        "L = Ia ka + sum_i f E_i, f = kd / pi + ks' (n + 2) / (2 pi) max(0, r.v)^n where "
        "n.l > 0 and n.v > 0 (else 0), E_i = I max(0, n.l) / d^2 or E0 max(0, n.l), "
        "ks' = min(ks, 1 - kd) per channel (conserving_ks); always Mitsuba's spot profile "
        "and the inverse square (no attenuation, no opengl falloff)"
    ),
    "ambient": "L_a = Ia ka, added at every surface hit, no 1/pi (extras.ambient.ia)",
    "spot_falloff": (
        "f(gamma), cos(gamma) = axis.w, w from the light toward the point: 'mitsuba' 1 for "
        "gamma <= beam_width, (cutoff - gamma) / (cutoff - beam_width) between, 0 from the "
        "cutoff (linear in the angle); 'opengl' max(0, cos gamma)^spot_exponent inside the "
        "cutoff, 0 beyond"
    ),
    "area_lights": (
        "the default 'center' strategy: each area light is the point lights of its "
        "extras.area_light.center_lights, a lobe I max(0, normal.w) toward w or isotropic; "
        "a camera ray that meets an emitter's front sees its radiance Le, its back is black"
    ),
    "shadows": "hard: one shadow ray per point light (default); a surface with kt > 0 "
    "passes kt of the light (scaled shadows)",
    "transparency": (
        "kt > 0, the default 'alpha' mode: L = (1 - kt) L_surface + kt L_behind, L_behind "
        "along the same ray through the surface (glTF alphaMode BLEND, alpha 1 - kt)"
    ),
    "textures": "a kd texture gives kd at the hit's uv (and ka where ka_is_kd_texture)",
}


def conventions(scene: Scene) -> dict:
    """The conventions a renderer must follow (asset ``extras.conventions`` and
    the sidecar, identical)."""
    up = _vec(scene.camera.up)
    return {
        "units": {
            "length": "scene units (metres), the scene's world coordinates",
            "radiance": "W m^-2 sr^-1, linear Rec.709 RGB",
            "point_and_spot_intensity": (
                "W/sr, passed 1:1 as KHR_lights_punctual intensity (glTF says cd)"
            ),
            "directional_irradiance": (
                "W/m^2 on a surface facing the light, passed 1:1 as intensity (glTF says lux)"
            ),
            "area_light_radiance": (
                "W m^-2 sr^-1: emissiveFactor * KHR_materials_emissive_strength"
            ),
            "ambient_ia": "radiance units: L_a = Ia ka",
            "angles": "radians in glTF fields, degrees in the harness's records where named _deg "
            "or cutoff_angle / beam_width",
        },
        "up_axis": {
            "scene_up": up,
            "coordinates_rotated": False,
            "note": (
                "coordinates are the scene's world coordinates as they are (right-handed), not "
                "rotated into glTF's +Y up; scene_up is the camera's up vector"
            ),
        },
        "geometry": (
            "every shape one node with the identity transform, its vertices and unit normals in "
            "world space, triangles counter-clockwise seen from the side the normals point to; "
            "analytic shapes tessellated (extras.tessellation_error: the Hausdorff distance to "
            "the true surface in scene units, exact where extras.tessellation_error_exact)"
        ),
        "pixel_centres": PIXEL_CENTRES,
        "output": OUTPUT,
        "phong_model": PHONG_MODEL,
        "attenuation": (
            "the inverse square law 1 / d^2 unless a light's extras.attenuation gives OpenGL's "
            "(kc, kl, kq): 1 / (kc + kl d + kq d^2), classic and Blinn models only"
        ),
        "matrices": (
            "glTF node matrix: column-major; the JSON format's matrices: row-major nested "
            "lists; both with column vectors, p_world = M p"
        ),
    }


# ----------------------------------------------------------------------------
# The export
# ----------------------------------------------------------------------------


@dataclass(frozen=True)
class ExportedMesh:
    """One node: ``name`` (shape_NNN, light_NNN), ``material`` (an index into
    the export's materials), its :class:`Tessellation` and node ``extras``."""

    name: str
    material: int
    tess: Tessellation
    extras: dict


@dataclass(frozen=True)
class SceneExport:
    """Everything :func:`gltf_document` and :func:`json_document` write:
    ``stem`` (the file names' stem), ``asset`` (asset extras), ``camera``
    (:func:`camera_record`), ``lights`` (:func:`light_records`),
    ``materials`` (a list of material records, the scene's then one per
    area light), ``meshes``, ``scene_extras`` (ambient, environment),
    ``textures`` ({source path: relative target}), ``conventions``."""

    stem: str
    asset: dict
    camera: dict
    lights: list
    materials: list
    meshes: list
    scene_extras: dict
    textures: dict
    conventions: dict


def _mesh_extras(shape: Shape, source: str, tess: Tessellation) -> dict:
    return {
        "source": source,
        "shape": shape.type,
        "tessellation": tess.resolution,
        "tessellation_error": tess.error,
        "tessellation_error_exact": tess.exact,
        "triangles": int(len(tess.indices)),
    }


def build_export(scene: Scene, tessellation: int = DEFAULT_TESSELLATION) -> SceneExport:
    """The export of ``scene`` (module docstring), analytic shapes at N =
    ``tessellation``."""
    parse_tessellation(tessellation)
    textures = texture_files(scene)
    records = material_records(scene, textures)
    names = list(records)
    materials = [records[n] for n in names]
    meshes = []
    for i, shape in enumerate(scene.shapes):
        tess = tessellate(shape, tessellation)
        extras = _mesh_extras(shape, f"shapes[{i}]", tess) | {"material": shape.material}
        meshes.append(ExportedMesh(f"shape_{i:03d}", names.index(shape.material), tess, extras))
    for i, light in enumerate(scene.lights):
        if light.type != "area":
            continue
        tess = tessellate(light.shape, tessellation)
        geo = emitter_geometry(light.shape)
        colour, strength = _colour_split(light.radiance)
        materials.append(
            {
                "name": f"light_{i:03d}_emitter",
                "baseColorFactor": [0.0, 0.0, 0.0, 1.0],
                "texture": None,
                "alphaMode": "OPAQUE",
                "doubleSided": True,
                "emissiveFactor": colour,
                "emissiveStrength": strength,
                "extras": {"emitter": {"radiance": _vec(light.radiance), "back": "black"}},
            }
        )
        extras = _mesh_extras(light.shape, f"lights[{i}].shape", tess) | {
            "area_light": {
                "radiance": _vec(light.radiance),
                "area": float(geo.area),
                "normal": None if geo.normal is None else _vec(geo.normal),
                "one_sided": True,
                "emits": "outward" if geo.kind == "sphere" else "toward normal side",
                "center_lights": center_lights(scene, i),
            }
        }
        meshes.append(ExportedMesh(f"light_{i:03d}", len(materials) - 1, tess, extras))
    environment = []
    for i, light in enumerate(scene.lights):
        if light.type == "constant":
            environment.append(
                {"type": "constant", "source": f"lights[{i}]", "radiance": _vec(light.radiance)}
            )
        elif light.type == "envmap":
            environment.append(
                {
                    "type": "envmap",
                    "source": f"lights[{i}]",
                    "file": textures[light.filename],
                    "scale": float(light.scale),
                    "to_world": light.to_world()[:3, :3].tolist(),
                    "mapping": (
                        "Mitsuba's envmap: a unit direction d toward the sky, in the map's frame "
                        "(d_map = to_world^T d_world), sees u = atan2(d.x, -d.z) / (2 pi) mod 1, "
                        "v = acos(d.y) / pi; column i centred at u = (i + 0.5) / W, row j at "
                        "v = j / (H - 1); bilinear; radiance W m^-2 sr^-1 times scale "
                        "(compare/shading/environment.py). The Phong renderer lights with the "
                        "map's 16 median-cut directional lights by default "
                        "(compare/render/environment.py), not exported"
                    ),
                }
            )
    ia_ambient = np.zeros(3)
    for light in scene.lights_of("ambient"):
        ia_ambient += light.ia
    le_constant = np.zeros(3)
    for light in scene.lights_of("constant"):
        le_constant += light.radiance
    scene_extras = {
        "ambient": {
            "ia": _vec(scene.ambient),
            "from_ambient_lights": _vec(ia_ambient),
            "from_constant_environment": _vec(le_constant),
            "formula": "L_a = Ia ka at every surface hit (no 1/pi)",
        },
        "environment": environment,
    }
    stem = safe_name(scene.name)
    asset = {
        "scene": scene.name,
        "description": scene.description,
        "source_file": None if scene.path is None else Path(scene.path).name,
        "source_hash": scene.source_hash,
        "tessellation": int(tessellation),
        "warnings": [str(w) for w in scene.warnings],
        "conventions": conventions(scene),
    }
    return SceneExport(
        stem,
        asset,
        camera_record(scene),
        light_records(scene),
        materials,
        meshes,
        scene_extras,
        textures,
        asset["conventions"],
    )


def _f32(a) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(a, dtype="<f4"))


def gltf_document(export: SceneExport, bin_name: str) -> tuple:
    """(glTF 2.0 JSON text, the binary buffer's bytes) of ``export``; the
    buffer's ``uri`` is ``bin_name`` (beside the .gltf). The document is
    written as plain JSON: pygltflib 1.16 drops every key whose value is null
    from ``extras`` (``{"kd_texture": None}`` comes out ``{}``), and the
    records' nulls are facts (no texture, no attenuation)."""
    blob = bytearray()
    accessors, views = [], []

    def add(array, kind, target, ctype=_FLOAT, bounds=False):
        data = np.ascontiguousarray(array)
        while len(blob) % 4:  # every view 4-byte aligned (glTF 3.6.2.4)
            blob.append(0)
        views.append(
            {"buffer": 0, "byteOffset": len(blob), "byteLength": data.nbytes, "target": target}
        )
        blob.extend(data.tobytes())
        acc = {
            "bufferView": len(views) - 1,
            "componentType": ctype,
            "count": len(data),
            "type": kind,
        }
        if bounds:  # POSITION needs them (glTF 3.7.2.1)
            acc["min"] = [float(x) for x in data.min(axis=0)]
            acc["max"] = [float(x) for x in data.max(axis=0)]
        accessors.append(acc)
        return len(accessors) - 1

    images, samplers, textures, materials = [], [], [], []
    for m in export.materials:
        pbr = {
            "baseColorFactor": list(m["baseColorFactor"]),
            "metallicFactor": 0.0,
            "roughnessFactor": 1.0,
        }
        if m["texture"] is not None:
            t = m["texture"]
            images.append({"uri": urllib.parse.quote(t["uri"]), "mimeType": t["mimeType"]})
            samplers.append(
                {
                    "magFilter": t["filter"],
                    "minFilter": t["filter"],
                    "wrapS": t["wrap"],
                    "wrapT": t["wrap"],
                }
            )
            textures.append({"source": len(images) - 1, "sampler": len(samplers) - 1})
            pbr["baseColorTexture"] = {"index": len(textures) - 1, "texCoord": 0}
        mat = {
            "name": m["name"],
            "pbrMetallicRoughness": pbr,
            "alphaMode": m["alphaMode"],
            "doubleSided": m["doubleSided"],
            "extras": m["extras"],
        }
        if "emissiveFactor" in m:
            mat["emissiveFactor"] = list(m["emissiveFactor"])
            mat["extensions"] = {
                "KHR_materials_emissive_strength": {"emissiveStrength": m["emissiveStrength"]}
            }
        materials.append(mat)

    cam = export.camera
    nodes = [
        {
            "name": "camera",
            "camera": 0,
            "matrix": [float(x) for x in cam["matrix"].flatten(order="F")],  # column-major
        }
    ]
    meshes = []
    for mesh in export.meshes:
        tess = mesh.tess
        attributes = {
            "POSITION": add(_f32(tess.positions), "VEC3", _ARRAY_BUFFER, bounds=True),
            "NORMAL": add(_f32(tess.normals), "VEC3", _ARRAY_BUFFER),
        }
        if tess.uvs is not None:
            attributes["TEXCOORD_0"] = add(_f32(tess.uvs), "VEC2", _ARRAY_BUFFER)
        indices = add(
            np.asarray(tess.indices, dtype="<u4").ravel(),
            "SCALAR",
            _ELEMENT_ARRAY_BUFFER,
            _UNSIGNED_INT,
        )
        primitive = {"attributes": attributes, "indices": indices, "material": mesh.material}
        meshes.append({"name": mesh.name, "primitives": [primitive | {"mode": 4}]})
        nodes.append({"name": mesh.name, "mesh": len(meshes) - 1, "extras": mesh.extras})
    lights = []
    for light in export.lights:
        lights.append(dict(light["gltf"]) | {"extras": light["extras"]})
        node = {"name": light["node"]["name"]}
        node |= {k: light["node"][k] for k in ("translation", "rotation") if k in light["node"]}
        node["extensions"] = {"KHR_lights_punctual": {"light": len(lights) - 1}}
        nodes.append(node)
    used = []
    if lights:
        used.append("KHR_lights_punctual")
    if any("emissiveFactor" in m for m in export.materials):
        used.append("KHR_materials_emissive_strength")
    doc = {
        "asset": {"version": "2.0", "generator": "lighting-compare export", "extras": export.asset},
        "extensionsUsed": used,
        "scene": 0,
        "scenes": [
            {
                "name": export.asset["scene"],
                "nodes": list(range(len(nodes))),
                "extras": export.scene_extras,
            }
        ],
        "nodes": nodes,
        "cameras": [
            {
                "name": "camera",
                "type": "perspective",
                "perspective": {
                    "yfov": cam["yfov"],
                    "aspectRatio": cam["aspectRatio"],
                    "znear": cam["znear"],
                    "zfar": cam["zfar"],
                },
                "extras": cam["extras"],
            }
        ],
        "meshes": meshes,
        "materials": materials,
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"uri": urllib.parse.quote(bin_name), "byteLength": len(blob)}],
    }
    for key, value in (("images", images), ("samplers", samplers), ("textures", textures)):
        if value:  # glTF: a top-level array, where present, is not empty
            doc[key] = value
    if not used:
        del doc["extensionsUsed"]
    if lights:
        doc["extensions"] = {"KHR_lights_punctual": {"lights": lights}}
    return json.dumps(to_jsonable(doc), indent=1, allow_nan=False), bytes(blob)


def _flat_text(array, integer: bool = False) -> str:
    """A JSON list of the array's values, flat: float32 values in the shortest
    text that reads back to the same float32 (numpy's ``str`` of a float32
    in its modern print mode, set here whatever a library set: with
    ``legacy='1.13'`` it prints 7 digits, which need not read back), integers
    as they are."""
    flat = np.asarray(array).ravel()
    if integer:
        return "[" + ",".join(map(str, flat.astype(np.int64).tolist())) + "]"
    with np.printoptions(legacy=False, sign="-"):
        return "[" + ",".join(map(str, _f32(flat))) + "]"


def json_document(export: SceneExport) -> str:
    """The plain JSON document of ``export`` (module docstring): the same
    records as the glTF, arrays inline."""
    arrays = {}

    def hold(text: str) -> str:
        key = f"@@array{len(arrays)}@@"
        arrays[key] = text
        return key

    cam = export.camera
    meshes = []
    for mesh in export.meshes:
        tess = mesh.tess
        meshes.append(
            {
                "name": mesh.name,
                "material": mesh.material,
                "positions": hold(_flat_text(tess.positions)),
                "normals": hold(_flat_text(tess.normals)),
                "uvs": None if tess.uvs is None else hold(_flat_text(tess.uvs)),
                "indices": hold(_flat_text(tess.indices, integer=True)),
                "extras": mesh.extras,
            }
        )
    lights = []
    for light in export.lights:
        g = light["gltf"]
        record = {
            "name": g["name"],
            "type": g["type"],
            "color": g["color"],
            "intensity": g["intensity"],
        }
        if "spot" in g:
            record["spot"] = dict(g["spot"])
        record |= {k: light["node"][k] for k in ("translation", "rotation") if k in light["node"]}
        record["extras"] = light["extras"]
        lights.append(record)
    materials = []
    for m in export.materials:
        record = {
            "name": m["name"],
            "baseColorFactor": m["baseColorFactor"],
            "metallicFactor": 0.0,
            "roughnessFactor": 1.0,
            "baseColorTexture": None if m["texture"] is None else dict(m["texture"]),
            "alphaMode": m["alphaMode"],
            "doubleSided": m["doubleSided"],
            "emissiveFactor": m.get("emissiveFactor", [0.0, 0.0, 0.0]),
            "emissiveStrength": m.get("emissiveStrength", 1.0),
            "extras": m["extras"],
        }
        materials.append(record)
    document = {
        "format": "lighting-compare scene export",
        "format_version": 1,
        "asset": export.asset,
        "camera": {
            "yfov": cam["yfov"],
            "aspectRatio": cam["aspectRatio"],
            "znear": cam["znear"],
            "zfar": cam["zfar"],
            "matrix": cam["matrix"].tolist(),
            "extras": cam["extras"],
        },
        "lights": lights,
        "materials": materials,
        "meshes": meshes,
        "scene_extras": export.scene_extras,
        "layout": (
            "meshes[].positions and normals: flat float32 lists, 3 per vertex; uvs 2 per vertex; "
            "indices 3 per triangle (0-based); materials[] indexed by meshes[].material; "
            "camera.matrix and lights' translation / rotation (x, y, z, w) as glTF's nodes"
        ),
    }
    text = json.dumps(to_jsonable(document), indent=1, allow_nan=False)
    for key, value in arrays.items():
        text = text.replace(f'"{key}"', value, 1)
    return text


# ----------------------------------------------------------------------------
# Files
# ----------------------------------------------------------------------------


def export_targets(stem: str, fmt: str) -> list:
    """The files (relative to DIR) an export of format ``fmt`` writes besides
    its textures: glTF first its buffer, sidecar and document; JSON its document."""
    if fmt == "gltf":
        return [f"{stem}.bin", f"{stem}.conventions.json", f"{stem}.gltf"]
    return [f"{stem}.json"]


def check_export_target(folder, *, what: str = "-o") -> Path:
    """Check, before the scene is read, that ``folder`` is (or can be made) a
    writable folder and that its ``textures`` path is not a file (nothing is
    created). Raises :class:`~compare.io.paths.OutputPathError` naming the path."""
    folder = Path(folder)
    check_writable_folder(folder, what=what)
    check_writable_folder(folder / "textures", what=what)
    return folder


def _inputs(scene: Scene) -> list:
    """The files the scene was read from: the scene file, mesh files, textures
    and environment maps (an export never overwrites one)."""
    files = [scene.path] if scene.path else []
    for shape in [*scene.shapes, *(l.shape for l in scene.lights if l.type == "area")]:
        if shape.type == "mesh" and "file" in shape.params and "arrays" not in shape.params:
            files.append(shape.params["file"])
    for mat in scene.materials.values():
        if mat.textured and "filename" in mat.kd_texture:
            files.append(mat.kd_texture["filename"])
    files += [l.filename for l in scene.lights_of("envmap")]
    files += list(getattr(scene.origin, "files", ()) or ())
    return [Path(f) for f in files if f]


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or os.path.samefile(a, b)
    except OSError:
        return False


def _same_bytes(a: Path, b: Path) -> bool:
    try:
        return b.is_file() and filecmp.cmp(a, b, shallow=False)
    except OSError:
        return False


def write_export(
    scene: Scene,
    folder,
    *,
    fmt: str = "gltf",
    force: bool = False,
    tessellation: int = DEFAULT_TESSELLATION,
    what: str = "-o",
) -> list:
    """Write the export of ``scene`` into ``folder``; returns the paths
    written, the document first. Every target is known before anything is
    written: one that exists is refused unless ``force``, one that is a file
    the scene was read from always (:class:`~compare.scene.export.ExportError`);
    a texture already in place (the same file, or a file of the same bytes:
    the other format's export into the same folder) is not copied again.
    The textures are written first, then the buffer, sidecar and document
    together (:func:`compare.io.atomic.atomic_paths`)."""
    if fmt not in FORMATS:
        raise ValueError(f"--format: found {fmt!r}, expected one of {', '.join(FORMATS)}")
    parse_tessellation(tessellation)
    folder = check_export_target(folder, what=what)
    stem = safe_name(scene.name)
    files = export_targets(stem, fmt)
    textures = texture_files(scene)
    limit = name_limit(folder)
    for rel in [*files, *textures.values()]:
        size = len(Path(rel).name.encode("utf-8"))
        if size > limit:
            raise OutputPathError(
                folder / rel,
                f"its name is {size} bytes long, expected at most {limit} (the file system's "
                f"limit, less {TEMP_NAME_EXTRA} for the temporary name of an atomic write)",
                what=what,
            )
        check_writable_file(folder / rel, what=what)
    copies = [  # a texture already there (the same file, or the same bytes) stays
        (Path(src), folder / rel)
        for src, rel in textures.items()
        if not _same_file(Path(src), folder / rel) and not _same_bytes(Path(src), folder / rel)
    ]
    targets = [folder / f for f in files] + [t for _, t in copies]
    inputs = _inputs(scene)
    clobbered = [t for t in targets if t.exists() and any(_same_file(t, f) for f in inputs)]
    if clobbered:
        raise ExportError(
            f"the export would overwrite its own input {clobbered[0]}; choose another -o folder"
        )
    existing = sorted(str(t) for t in targets if t.exists())
    if existing and not force:
        more = f" (and {len(existing) - 1} more)" if len(existing) > 1 else ""
        raise ExportError(f"{existing[0]}{more} exists; pass --force to replace")
    export = build_export(scene, tessellation)
    if fmt == "gltf":
        text, blob = gltf_document(export, files[0])
        contents = [blob, _conventions_text(export), text.encode("utf-8")]
    else:
        contents = [json_document(export).encode("utf-8")]
    folder.mkdir(parents=True, exist_ok=True)
    for src, target in copies:
        target.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(target) as tmp:
            shutil.copyfile(src, tmp)
    with atomic_paths(*[folder / f for f in files]) as temps:
        for tmp, data in zip(temps, contents):
            tmp.write_bytes(data)
    documents = [folder / files[-1]] + [folder / f for f in files[:-1]]
    return documents + [t for _, t in copies]


def _conventions_text(export: SceneExport) -> bytes:
    return (json.dumps(to_jsonable(export.conventions), indent=1) + "\n").encode("utf-8")


def tessellated_scene(scene: Scene, n: int = DEFAULT_TESSELLATION) -> Scene:
    """``scene`` with every surface shape replaced by the triangles the export
    writes for it (:func:`tessellate`, world space, the same normals and uvs):
    what an outside renderer draws from the export, so that a reference
    rendered from it (docs/design.md, "External images") differs from the
    outside image by the renderer alone. Area lights keep their shapes: their
    ``center`` point lights are the export's own, and their pixels are left
    out of an external comparison."""
    shapes = []
    for shape in scene.shapes:
        t = tessellate(shape, n)
        arrays = MeshArrays(
            t.positions.astype(np.float32),
            t.indices.astype(np.uint32),
            t.normals.astype(np.float32),
            None if t.uvs is None else t.uvs.astype(np.float32),
        )
        shapes.append(Shape(type="mesh", material=shape.material, params={"arrays": arrays}))
    return replace(scene, shapes=tuple(shapes))
