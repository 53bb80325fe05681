"""The three.js harness (examples/threejs, compare/external/threejs.py) against closed forms.

Every scene here is a hand-made glTF in the export's form (issue 22's
interface, compare/scene/export_gltf.py: KHR_lights_punctual lights, the
material's ``extras.phong``, the camera's ``extras`` width and height, the
scene's ``extras.ambient``, an area light's ``extras.area_light``): a plane
y = 0 (normal +y) seen from straight above, small images (64 x 48, not square,
so that the aspect ratio is tested), one browser for the module.

What the tests found (docs/design.md, "The three.js harness"), three r187 on
SwiftShader:

- The image is the closed form at the points the rasterizer samples (max
  relative difference 7e-7, float32), and those are the pixel centres of the
  triangles as *snapped* to 1/16 pixel (WebGL's SUBPIXEL_BITS = 4): against
  the exact pixel centres a pixel differs by up to 2^-5 pixel times the
  radiance gradient (:func:`subpixel_bound`; 3e-3 here).
  :func:`rasterized_points` reproduces the snapping to find those points.
- MeshLambertMaterial with PointLight(I, distance 0, decay 2) is
  kd / pi * I cos(theta) / d^2, per fragment (two triangles and a close light:
  per-vertex lighting would be off by a factor of about 6); DirectionalLight(E0)
  is kd / pi * E0 cos(theta) (6e-8).
- SpotLight is I smoothstep(cos outer, cos inner, cos gamma) (2e-6): not the
  project's ramp linear in gamma, which it exceeds by up to 0.133 (at 22.8
  degrees for a 20 / 30 degree spot) and crosses at 26.3 degrees.
- AmbientLight(A) adds A kd / pi: the harness uses A = pi Ia (7e-8).
- MeshPhongMaterial's specular is E F(v.h) (n / 2 + 1) / (4 pi) (n.h)^n, F
  Schlick's with three.js's exp2 fit and ks as F0 (3e-6); F = ks, no 1/4 or
  the unnormalized lobe miss by 4e-3, 0.69 and 1.5.
- An area light's ``center`` lights, cosine lobes included (the harness's
  shader chunk), are the project's I max(0, ne.w) point lights.
- Closer than 0.1 to a light three.js's 1 / d^2 saturates at 100
  (getDistanceAttenuation: 1 / max(d^decay, 0.01)).
- The harness's 2 % brighter lights and its missing 1 / pi are outside every
  tolerance above: no pixel within the snapping bound.
"""

from __future__ import annotations

import json
import math
import shutil
import stat
from pathlib import Path

import numpy as np
import pytest

from compare.external import (
    ExternalOutputError,
    ExternalRendererError,
    ExternalTimeout,
    HarnessUnavailable,
    check_external_image,
    read_pfm,
)
from compare.external.threejs import (
    HARNESS_DIR,
    SUBPIXEL_BITS,
    ThreejsHarness,
    find_chromium,
    subpixel_bound,
)

pytestmark = pytest.mark.browser

WIDTH, HEIGHT = 64, 48
YFOV = math.radians(50.0)
CAMERA = np.array([0.0, 2.0, 0.0])  # looking down -y, image up = world -z
KD = [0.5, 0.4, 0.3]
#: float32 shading (GLSL highp: pow, normalize, exp2 within a few ulp each,
#: some 20 operations a pixel) against float64 closed forms.
FLOAT32_RTOL = 1e-5


# --------------------------------------------------------------------------
# Scenes: hand-made glTF in the export's form


def _quat_from_to(a, b):
    """Unit quaternion [x, y, z, w] rotating unit vector a onto unit vector b."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    axis, c = np.cross(a, b), float(np.dot(a, b))
    if c < -1 + 1e-12:  # opposite: half a turn about any axis normal to a
        axis = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        return [*(axis / np.linalg.norm(axis)), 0.0]
    q = np.array([*axis, 1.0 + c])
    return (q / np.linalg.norm(q)).tolist()


#: The camera node's rotation: local -Z (the view) onto world -y, local +Y onto world -z.
CAMERA_ROTATION = [-math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5)]


def plane(half: float, cells: int):
    """Vertices (N, 3) and CCW-from-above triangles (M, 3) of the square
    |x|, |z| <= half on y = 0, ``cells`` x ``cells`` quads."""
    s = np.linspace(-half, half, cells + 1)
    x, z = np.meshgrid(s, s)
    vertices = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], axis=1)
    a = (np.arange(cells)[:, None] * (cells + 1) + np.arange(cells)[None, :]).ravel()
    b, c, d = a + 1, a + cells + 1, a + cells + 2
    # (a, c, b): a -> c is +z, a -> b is +x, and (+z) x (+x) = +y, the normal.
    triangles = np.concatenate([np.stack([a, c, b], 1), np.stack([b, c, d], 1)])
    return vertices, triangles


def quad(centre, half: float, facing: float):
    """Vertices and triangles of a square |x - cx|, |z - cz| <= half at height
    cy, counter-clockwise seen from +y (``facing`` +1) or from -y (-1)."""
    cx, cy, cz = centre
    vertices = np.array(
        [
            [cx - half, cy, cz - half],
            [cx + half, cy, cz - half],
            [cx - half, cy, cz + half],
            [cx + half, cy, cz + half],
        ]
    )
    triangles = np.array([[0, 2, 1], [1, 2, 3]])  # CCW from +y
    return vertices, triangles if facing > 0 else triangles[:, ::-1]


def emitter(centre, half, facing, radiance, center_lights=()):
    """An area light's mesh as the export writes it: a black material with
    the emission, node extras.area_light with the normal and its center lights."""
    vertices, triangles = quad(centre, half, facing)
    peak = max(radiance)
    material = {
        "name": "emitter",
        "doubleSided": True,
        "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0.0},
        "emissiveFactor": [c / peak for c in radiance],
        "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": peak}},
        "extras": {"emitter": {"radiance": list(radiance), "back": "black"}},
    }
    area = {
        "radiance": list(radiance),
        "area": (2 * half) ** 2,
        "normal": [0.0, float(facing), 0.0],
        "one_sided": True,
        "center_lights": list(center_lights),
    }
    return vertices, triangles, material, {"area_light": area}


def write_scene(
    folder: Path,
    *,
    lights=(),
    ambient=None,
    phong=None,
    half: float = 0.8,
    cells: int = 1,
    name: str = "plane",
    camera_extras=True,
    emitters=(),
) -> Path:
    """A glTF of the plane, the camera above it, ``lights`` (each a dict:
    ``type`` point / spot / directional, ``intensity``, ``position``,
    ``direction`` (travel), ``inner`` / ``outer`` radians) and ``emitters``
    (:func:`emitter`); returns its path."""
    material_extras = {
        "kd": KD,
        "ks": [0.0, 0.0, 0.0],
        "ka": KD,
        "shininess": 1.0,
        "kt": 0.0,
        "ior": 1.5,
        "kd_texture": None,
        "twosided": True,
        **(phong or {}),
    }
    floor = {
        "name": "floor",
        "doubleSided": True,
        "pbrMetallicRoughness": {
            "baseColorFactor": [*KD, 1.0],
            "metallicFactor": 0.0,
            "roughnessFactor": 1.0,
        },
        "extras": {"phong": material_extras},
    }
    shapes = [(*plane(half, cells), floor, {})] + list(emitters)
    blob, views, accessors, meshes, materials, nodes = b"", [], [], [], [], []
    for k, (vertices, triangles, material, extras) in enumerate(shapes):
        positions = np.asarray(vertices, np.float32)
        v0, v1, v2 = (positions[triangles[0, c]].astype(float) for c in range(3))
        face = np.cross(v1 - v0, v2 - v0)  # CCW normal, the vertex normal of a flat shape
        normals = np.tile((face / np.linalg.norm(face)).astype(np.float32), (len(positions), 1))
        indices = np.asarray(triangles, np.uint32).ravel()
        first = len(accessors)
        for array, kind, target in (
            (positions, "VEC3", 34962),
            (normals, "VEC3", 34962),
            (indices, "SCALAR", 34963),
        ):
            views.append(
                {"buffer": 0, "byteOffset": len(blob), "byteLength": array.nbytes, "target": target}
            )
            accessor = {
                "bufferView": len(views) - 1,
                "count": len(array),
                "type": kind,
                "componentType": 5125 if kind == "SCALAR" else 5126,
            }
            if array is positions:
                accessor |= {"min": positions.min(0).tolist(), "max": positions.max(0).tolist()}
            accessors.append(accessor)
            blob += array.tobytes()
        meshes.append(
            {
                "primitives": [
                    {
                        "attributes": {"POSITION": first, "NORMAL": first + 1},
                        "indices": first + 2,
                        "material": k,
                    }
                ]
            }
        )
        materials.append(material)
        nodes.append({"mesh": k, "name": material["name"], "extras": extras})
    nodes.append({"camera": 0, "translation": CAMERA.tolist(), "rotation": CAMERA_ROTATION})
    gl_lights = []
    for k, light in enumerate(lights):
        gl = {
            "type": light["type"],
            "color": [1.0, 1.0, 1.0],
            "intensity": light["intensity"],
            "name": f"light{k}",
        }
        node = {"extensions": {"KHR_lights_punctual": {"light": k}}}
        if "position" in light:
            node["translation"] = list(light["position"])
        if "direction" in light:  # glTF lights shine along their local -Z
            node["rotation"] = _quat_from_to([0, 0, -1], light["direction"])
        if light["type"] == "spot":
            gl["spot"] = {"innerConeAngle": light["inner"], "outerConeAngle": light["outer"]}
        gl_lights.append(gl)
        nodes.append(node)
    camera = {
        "type": "perspective",
        "perspective": {"yfov": YFOV, "aspectRatio": WIDTH / HEIGHT, "znear": 0.01, "zfar": 100.0},
    }
    if camera_extras:
        camera["extras"] = {"width": WIDTH, "height": HEIGHT}
    doc = {
        "asset": {"version": "2.0", "generator": "tests/external/test_threejs.py"},
        "scene": 0,
        "scenes": [
            {
                "nodes": list(range(len(nodes))),
                "extras": {"ambient": {"ia": ambient}} if ambient is not None else {},
            }
        ],
        "nodes": nodes,
        "cameras": [camera],
        "meshes": meshes,
        "materials": materials,
        "buffers": [{"uri": f"{name}.bin", "byteLength": len(blob)}],
        "bufferViews": views,
        "accessors": accessors,
    }
    used = ["KHR_lights_punctual"] if gl_lights else []
    if emitters:
        used.append("KHR_materials_emissive_strength")
    if gl_lights:
        doc["extensions"] = {"KHR_lights_punctual": {"lights": gl_lights}}
    if used:
        doc["extensionsUsed"] = used
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{name}.bin").write_bytes(blob)
    path = folder / f"{name}.gltf"
    path.write_text(json.dumps(doc))
    return path


# --------------------------------------------------------------------------
# Where the rasterizer samples


def _window(points):
    """Window coordinates (x right, y up, pixels) and clip w of world points."""
    local = (points - CAMERA) @ np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]).T
    # local = (x, -z, y - 2) for the camera above: x right, +Y = world -z, -Z = world -y.
    t = math.tan(YFOV / 2)
    w = -local[:, 2]
    x = (local[:, 0] / w / (t * WIDTH / HEIGHT) + 1) / 2 * WIDTH
    y = (local[:, 1] / w / t + 1) / 2 * HEIGHT
    return x, y, w


def rasterized_points(half=0.8, cells=1, *, snap_bits=SUBPIXEL_BITS):
    """(H, W, 3) world point each pixel's fragment is shaded at (row 0 the
    top; NaN where no triangle covers the pixel centre): the pixel centre
    (i + 0.5, j + 0.5) inside the triangles whose projected vertices are
    rounded to 1 / 2^snap_bits pixel (None: not snapped), attributes
    interpolated perspective-correctly (barycentrics / w, renormalized)."""
    vertices, triangles = plane(half, cells)
    x, y, w = _window(vertices)
    if snap_bits is not None:
        q = 2.0**snap_bits
        x, y = np.round(x * q) / q, np.round(y * q) / q
    sx, sy = np.meshgrid(np.arange(WIDTH) + 0.5, np.arange(HEIGHT)[::-1] + 0.5)
    out = np.full((HEIGHT, WIDTH, 3), np.nan)
    for a, b, c in triangles:
        den = (y[b] - y[c]) * (x[a] - x[c]) + (x[c] - x[b]) * (y[a] - y[c])
        la = ((y[b] - y[c]) * (sx - x[c]) + (x[c] - x[b]) * (sy - y[c])) / den
        lb = ((y[c] - y[a]) * (sx - x[c]) + (x[a] - x[c]) * (sy - y[c])) / den
        lc = 1.0 - la - lb
        inside = (la >= 0) & (lb >= 0) & (lc >= 0)
        pa, pb, pc = la / w[a], lb / w[b], lc / w[c]
        s = pa + pb + pc
        point = (
            pa[..., None] * vertices[a] + pb[..., None] * vertices[b] + pc[..., None] * vertices[c]
        ) / s[..., None]
        out[inside] = point[inside]
    return out


def pixel_centre_points(half=0.8):
    """(H, W, 3) world point on y = 0 of the ray through each exact pixel centre
    (NaN off the plane): ((i + 0.5) / W, (j + 0.5) / H) of the image plane."""
    t = math.tan(YFOV / 2)
    i, j = np.meshgrid(np.arange(WIDTH) + 0.5, np.arange(HEIGHT) + 0.5)
    ndc_x, ndc_y = 2 * i / WIDTH - 1, 1 - 2 * j / HEIGHT
    # Ray direction in the world: (ndc_x t aspect, -1, -ndc_y t) from the camera, hits y = 0 at s = 2.
    p = np.stack(
        [CAMERA[1] * ndc_x * t * WIDTH / HEIGHT, np.zeros_like(i), -CAMERA[1] * ndc_y * t], axis=-1
    )
    p[(np.abs(p[..., 0]) > half) | (np.abs(p[..., 2]) > half)] = np.nan
    return p


# --------------------------------------------------------------------------
# Closed forms (float64), directions pointing away from the surface, n = +y


def lambert_point(p, position, intensity, kd=KD):
    """kd / pi * I max(0, n.l) / d^2 (the project's Lambert, docs/design.md#lights-and-irradiance)."""
    to_light = np.asarray(position) - p
    d2 = np.sum(to_light**2, axis=-1)
    cos = np.maximum(to_light[..., 1] / np.sqrt(d2), 0.0)
    return np.asarray(kd) / math.pi * (intensity * cos / d2)[..., None]


def smoothstep(e0, e1, x):
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3 - 2 * t)


def spot_factor_threejs(cos_gamma, inner, outer):
    """three.js's getSpotAttenuation: smoothstep(cos outer, cos inner, cos gamma)."""
    return smoothstep(math.cos(outer), math.cos(inner), cos_gamma)


def spot_factor_project(cos_gamma, inner, outer):
    """The project's (Mitsuba's) spot: 1 in the beam, linear in gamma to 0 at the cutoff."""
    from compare.shading.phong import spot_falloff_mitsuba  # noqa: PLC0415 - only the spot test

    return spot_falloff_mitsuba(cos_gamma, outer, inner)


def blinn_phong_threejs(p, position, intensity, kd, ks, shininess):
    """three.js's MeshPhongMaterial under one point light (bsdfs.glsl.js,
    lights_phong_pars_fragment.glsl.js, three r187):

        E = I max(0, n.l) / d^2
        L = E [kd / pi + F (1/4) (n / 2 + 1) / pi max(0, n.h)^n]
        F = ks + (1 - ks) 2^((-5.55473 v.h - 6.98316) v.h)

    (RE_Direct_BlinnPhong: irradiance * (BRDF_Lambert + BRDF_BlinnPhong), with
    G_BlinnPhong_Implicit = 1/4, D_BlinnPhong, F_Schlick(specular, 1, v.h))."""
    n = np.array([0.0, 1.0, 0.0])
    to_light = np.asarray(position) - p
    d2 = np.sum(to_light**2, axis=-1, keepdims=True)
    l = to_light / np.sqrt(d2)
    v = CAMERA - p
    v = v / np.linalg.norm(v, axis=-1, keepdims=True)
    h = l + v
    h = h / np.linalg.norm(h, axis=-1, keepdims=True)
    n_dot_l = np.clip(l @ n, 0, 1)[..., None]
    n_dot_h = np.clip(h @ n, 0, 1)[..., None]
    v_dot_h = np.clip(np.sum(v * h, axis=-1, keepdims=True), 0, 1)
    fresnel = np.exp2((-5.55473 * v_dot_h - 6.98316) * v_dot_h)
    f = np.asarray(ks) * (1 - fresnel) + fresnel
    d = (shininess * 0.5 + 1.0) / math.pi * n_dot_h**shininess
    irradiance = intensity * n_dot_l / d2
    specular = irradiance * f * 0.25 * d
    return irradiance * np.asarray(kd) / math.pi + specular, specular, f


def covered(image, points):
    """Pixels the plane covers in both the image and ``points``."""
    return np.isfinite(points[..., 0]) & (image[..., 0] > 0)


def interior(image, *point_sets):
    """Pixels the plane covers in the image and in each of ``point_sets``, and
    whose four neighbours it covers too (where the radiance gradient is defined)."""
    inner = np.ones(image.shape[:2], bool)
    for points in point_sets:
        inner &= covered(image, points)
    out = np.zeros_like(inner)
    out[1:-1, 1:-1] = (
        inner[1:-1, 1:-1] & inner[:-2, 1:-1] & inner[2:, 1:-1] & inner[1:-1, :-2] & inner[1:-1, 2:]
    )
    return out


def within_snap(image, centre):
    """Pixels whose value is the pixel-centre radiance ``centre`` up to the
    vertex snapping (subpixel_bound) and float32 (FLOAT32_RTOL)."""
    bound = subpixel_bound(np.where(np.isfinite(centre), centre, 0.0))
    return np.all(np.abs(image - centre) <= bound + FLOAT32_RTOL * np.abs(centre), axis=-1)


def max_rel(image, reference, mask):
    return float(np.max(np.abs(image[mask] / reference[mask] - 1.0)))


# --------------------------------------------------------------------------
# The harness, started once for the module


@pytest.fixture(scope="module")
def harness():
    """One browser for the module. A machine without Node.js, the npm packages,
    Chromium, WebGL2 or float render targets fails every test here with the
    reason (scripts/setup.sh --test installs what it can): never a skip."""
    unavailable = None
    try:
        h = ThreejsHarness(timeout_s=60)
    except HarnessUnavailable as e:
        unavailable = str(e)
    if unavailable is not None:
        pytest.fail(
            f"the three.js harness cannot run on this machine: {unavailable}", pytrace=False
        )
    yield h
    h.close()


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    return tmp_path_factory.mktemp("threejs-scenes")


LIGHT = {"type": "point", "position": [0.3, 0.5, -0.2], "intensity": 1.5}


def test01_the_browser_has_webgl2_a_float_target_and_the_pinned_three(harness):
    ready = harness.ready
    pinned = json.loads((HARNESS_DIR / "package.json").read_text())["dependencies"]["three"]
    assert ready["webgl2"] and ready["float_target"]
    assert ready["revision"] == pinned.split(".")[1]  # "0.187.0" is r187
    assert "SwiftShader" in ready["renderer"]  # WebGL2 on the CPU: the same rasterizer everywhere
    assert ready["subpixel_bits"] == SUBPIXEL_BITS


def test02_lambert_point_light_is_kd_over_pi_I_cos_over_d2_per_fragment(harness, scenes):
    """Two triangles and a light 0.5 m above the plane: per-vertex (Gouraud)
    lighting would interpolate four corner values and be off by a factor of
    several; per fragment, the image is the closed form at the rasterized points."""
    result = harness.render(write_scene(scenes / "point", lights=[LIGHT]), material="lambert")
    image = result.image.astype(np.float64)
    points = rasterized_points()
    mask = covered(image, points)
    reference = lambert_point(points, LIGHT["position"], LIGHT["intensity"])
    assert mask.sum() > 0.5 * WIDTH * HEIGHT
    assert max_rel(image, reference, mask) < FLOAT32_RTOL
    # What three.js made of the glTF light: decay 2, no range window.
    (light,) = result.info["lights"]
    assert (light["type"], light["decay"], light["distance"]) == ("PointLight", 2, 0)
    assert result.info["canvas"] == [WIDTH, HEIGHT]
    assert result.info["camera"]["aspect"] == pytest.approx(WIDTH / HEIGHT)
    # Off the plane the background is black, exactly.
    assert np.all(image[~np.isfinite(points[..., 0])] == 0.0)


def test03_against_exact_pixel_centres_the_difference_is_the_subpixel_snap(harness, scenes):
    """Without snapping, the points differ from the image by up to ~1e-3; every
    pixel stays within 2^-5 pixel of gradient (subpixel_bound)."""
    path = write_scene(scenes / "grid", lights=[LIGHT], cells=4)
    image = harness.render(path).image.astype(np.float64)
    snapped, exact = rasterized_points(cells=4), pixel_centre_points()
    reference = lambert_point(exact, LIGHT["position"], LIGHT["intensity"])
    inner = interior(image, exact, snapped)
    assert (
        max_rel(image, lambert_point(snapped, LIGHT["position"], LIGHT["intensity"]), inner)
        < FLOAT32_RTOL
    )
    off_centre = max_rel(image, reference, inner)
    assert 1e-4 < off_centre < 5e-3, off_centre  # measured 1.9e-3 at 64 x 48, 32 triangles
    assert np.all(within_snap(image, reference)[inner])


def test04_directional_light_is_kd_over_pi_E0_cos(harness, scenes):
    direction = np.array([0.3, -0.8, 0.2])
    direction /= np.linalg.norm(direction)
    light = {"type": "directional", "direction": direction.tolist(), "intensity": 2.5}
    image = harness.render(write_scene(scenes / "sun", lights=[light])).image.astype(np.float64)
    mask = covered(image, rasterized_points())
    expected = np.asarray(KD) / math.pi * 2.5 * -direction[1]  # n.l = -direction.y
    assert float(np.max(np.abs(image[mask] / expected - 1.0))) < FLOAT32_RTOL


def test05_closer_than_0_1_the_inverse_square_saturates(harness, scenes):
    """getDistanceAttenuation is 1 / max(d^decay, 0.01): a light 0.05 above the
    plane gives at most I * 100, not I / d^2 = I * 400, within 0.1 of it."""
    near = {"type": "point", "position": [0.0, 0.05, 0.0], "intensity": 0.01}
    image = harness.render(write_scene(scenes / "near", lights=[near])).image.astype(np.float64)
    points = rasterized_points()
    mask = covered(image, points)
    to_light = np.asarray(near["position"]) - points
    d2 = np.sum(to_light**2, axis=-1)
    cos = to_light[..., 1] / np.sqrt(d2)
    three = np.asarray(KD) / math.pi * (0.01 * cos / np.maximum(d2, 0.01))[..., None]
    assert max_rel(image, three, mask) < FLOAT32_RTOL
    close = mask & (d2 < 0.01)
    assert close.sum() > 4
    inverse_square = lambert_point(points, near["position"], near["intensity"])
    assert np.all(image[close][:, 0] < 0.99 * inverse_square[close][:, 0])


def test06_spot_is_smoothstep_in_cos_not_the_projects_linear_ramp(harness, scenes):
    inner, outer = math.radians(20.0), math.radians(30.0)
    light = {
        "type": "spot",
        "position": [0.0, 1.0, 0.0],
        "direction": [0.0, -1.0, 0.0],
        "intensity": 2.0,
        "inner": inner,
        "outer": outer,
    }
    result = harness.render(write_scene(scenes / "spot", lights=[light]))
    image = result.image.astype(np.float64)
    (info,) = result.info["lights"]
    assert info["cone_cos"] == pytest.approx(math.cos(outer))
    assert info["penumbra_cos"] == pytest.approx(math.cos(inner))
    points = rasterized_points()
    on_plane = np.isfinite(points[..., 0])
    to_receiver = points - np.asarray(light["position"])
    cos_gamma = -to_receiver[..., 1] / np.linalg.norm(to_receiver, axis=-1)
    unshaped = lambert_point(points, light["position"], light["intensity"])
    three = unshaped * spot_factor_threejs(cos_gamma, inner, outer)[..., None]
    # float32 error in the spot factor f is absolute (t = (cos gamma - cos outer) / (cos inner -
    # cos outer) loses relative precision as t -> 0), so compare f, not f's relative error.
    factor_error = np.abs(image - three)[on_plane] / unshaped[on_plane]
    assert float(np.max(factor_error)) < FLOAT32_RTOL
    dark = on_plane & (cos_gamma < math.cos(outer) - 1e-6)
    assert np.all(image[dark] == 0.0)
    # The project's linear ramp: the same in the beam, different across the band.
    project = unshaped * spot_factor_project(cos_gamma, inner, outer)[..., None]
    beam = on_plane & (cos_gamma > math.cos(inner))
    band = on_plane & ~beam & ~dark
    assert max_rel(image, project, beam) < FLOAT32_RTOL
    factor = image[band][:, 0] / unshaped[band][:, 0]
    linear = spot_factor_project(cos_gamma[band], inner, outer)
    assert float(np.max(np.abs(factor - linear))) > 0.1  # 0.133 at most, at 22.8 degrees
    # smoothstep above the ramp nearer the axis than 26.3 degrees, below it beyond
    gamma = np.degrees(np.arccos(cos_gamma[band]))
    assert np.all((factor > linear)[(gamma > 20.5) & (gamma < 26.0)])
    assert np.all((factor < linear)[(gamma > 26.7) & (gamma < 29.5)])


def test07_ambient_light_adds_A_kd_over_pi_so_the_harness_uses_pi_Ia(harness, scenes):
    ia = [0.2, 0.1, 0.05]
    result = harness.render(write_scene(scenes / "ambient", ambient=ia))
    image = result.image.astype(np.float64)
    ambient_light = result.info["ambient"]["ambient_light"]
    assert ambient_light == pytest.approx([math.pi * x for x in ia], rel=1e-6)
    mask = covered(image, rasterized_points())
    # L = A kd / pi with A = pi Ia: the project's Ia ka (ka = kd here).
    expected = np.asarray(ambient_light) * np.asarray(KD) / math.pi
    assert np.allclose(image[mask], np.asarray(ia) * np.asarray(KD), rtol=FLOAT32_RTOL, atol=0)
    assert np.allclose(image[mask], expected, rtol=FLOAT32_RTOL, atol=0)


def test08_ambient_with_ka_other_than_kd_is_ia_ka(harness, scenes):
    ia, ka = [0.2, 0.1, 0.05], [0.1, 0.2, 0.6]
    image = harness.render(write_scene(scenes / "ka", ambient=ia, phong={"ka": ka})).image
    mask = covered(image, rasterized_points())
    assert np.allclose(image[mask], np.asarray(ia) * np.asarray(ka), rtol=FLOAT32_RTOL, atol=1e-9)


def test09_phong_specular_is_threejs_normalized_blinn_phong_with_schlick(harness, scenes):
    kd, ks, shininess = [0.4, 0.3, 0.2], [0.3, 0.1, 0.02], 30.0
    light = {"type": "point", "position": [0.6, 0.3, 0.0], "intensity": 1.5}
    path = write_scene(
        scenes / "phong", lights=[light], phong={"kd": kd, "ks": ks, "shininess": shininess}
    )
    image = harness.render(path, material="phong").image.astype(np.float64)
    points = rasterized_points()
    mask = covered(image, points)
    total, specular, fresnel = blinn_phong_threejs(
        points, light["position"], light["intensity"], kd, ks, shininess
    )
    assert max_rel(image, total, mask) < FLOAT32_RTOL
    # One pixel by hand: the brightest highlight pixel, where the specular term dominates.
    j, i = np.unravel_index(np.nanargmax(np.where(mask, specular[..., 0], np.nan)), mask.shape)
    assert specular[j, i, 0] / total[j, i, 0] > 0.5
    assert image[j, i, 0] == pytest.approx(total[j, i, 0], rel=FLOAT32_RTOL)
    # Other readings of BRDF_BlinnPhong miss the image by far more than the tolerance:
    # F = ks (no Fresnel; seen in the blue channel, ks = 0.02, 0.4 %), no implicit
    # G = 1/4, the unnormalized lobe (n.h)^n without (n / 2 + 1) / pi.
    diffuse = total - specular
    for other in (
        diffuse + specular * np.asarray(ks) / fresnel,
        diffuse + specular * 4.0,
        diffuse + specular * math.pi / (shininess / 2 + 1),
    ):
        assert max_rel(image, other, mask) > 100 * FLOAT32_RTOL


@pytest.mark.parametrize("fault, factor", [("intensity+2%", 1.02), ("no-1/pi", math.pi)])
def test10_the_harness_faults_fail_the_closed_form(harness, scenes, fault, factor):
    path = write_scene(scenes / "fault", lights=[LIGHT])
    image = harness.render(path, fault=fault).image.astype(np.float64)
    points = rasterized_points()
    mask = covered(image, points)
    reference = lambert_point(points, LIGHT["position"], LIGHT["intensity"])
    ratio = image[mask] / reference[mask]
    assert np.allclose(ratio, factor, rtol=FLOAT32_RTOL)
    # Against the exact pixel centres with the snapping bound: every pixel rejected.
    exact = pixel_centre_points()
    centre = lambert_point(exact, LIGHT["position"], LIGHT["intensity"])
    inner = interior(image, exact, points)
    assert inner.sum() > 0.5 * WIDTH * HEIGHT
    assert not np.any(within_snap(image, centre)[inner])


def test11_the_exr_holds_the_image_and_what_three_did(harness, scenes, tmp_path):
    from compare.io.exr import read_exr  # noqa: PLC0415 - OpenEXR for this test only

    out = tmp_path / "point.exr"
    result = harness.render(write_scene(scenes / "exr", lights=[LIGHT]), out)
    back = read_exr(out)
    assert np.array_equal(back.image, result.image)
    assert back.metadata["renderer"] == "three.js r187 MeshLambertMaterial"
    assert back.metadata["external"]["lights"][0]["decay"] == 2
    pfm = tmp_path / "point.pfm"
    harness.render(write_scene(scenes / "exr", lights=[LIGHT]), pfm)
    assert np.array_equal(read_pfm(pfm), result.image)


def test12_center_lights_are_point_lights_with_the_cosine_lobe(harness, scenes):
    """An area light's center lights (the Phong renderer's `center` strategy): a
    lobe I max(0, ne.w) tilted off the vertical and an isotropic one, beside a
    glTF point light, so the shader chunk must give each light its own lobe."""
    tilted = np.array([0.5, -1.0, 0.2]) / np.linalg.norm([0.5, -1.0, 0.2])
    lobe = {
        "position": [0.2, 0.6, 0.1],
        "intensity": [0.8, 0.8, 0.8],
        "cosine_lobe": True,
        "normal": tilted.tolist(),
        "shell_radius": 0.0,
        "ignores_own_shape": False,
    }
    isotropic = {
        "position": [-0.3, 0.7, -0.2],
        "intensity": [0.5, 0.5, 0.5],
        "cosine_lobe": False,
        "normal": None,
        "shell_radius": 0.0,
        "ignores_own_shape": False,
    }
    # The emitter's own mesh above the camera, out of sight: only its lights matter here.
    source = emitter([0.0, 3.0, 0.0], 0.1, -1.0, [40.0, 40.0, 40.0], [lobe, isotropic])
    path = write_scene(scenes / "center", lights=[LIGHT], emitters=[source])
    result = harness.render(path)
    image = result.image.astype(np.float64)
    assert result.info["unsupported"] == []
    points = rasterized_points()
    mask = covered(image, points)
    w = points - np.asarray(lobe["position"])
    w /= np.linalg.norm(w, axis=-1, keepdims=True)
    lobe_factor = np.maximum(w @ tilted, 0.0)[..., None]
    expected = (
        lambert_point(points, LIGHT["position"], LIGHT["intensity"])
        + lambert_point(points, lobe["position"], 0.8) * lobe_factor
        + lambert_point(points, isotropic["position"], 0.5)
    )
    assert max_rel(image, expected, mask) < FLOAT32_RTOL
    # Without the chunk (every light isotropic) the image would be far off.
    isotropic_all = expected + lambert_point(points, lobe["position"], 0.8) * (1 - lobe_factor)
    assert max_rel(image, isotropic_all, mask) > 0.1
    left_out = harness.render(path, area_lights="none").image.astype(np.float64)
    alone = lambert_point(points, LIGHT["position"], LIGHT["intensity"])
    assert max_rel(left_out, alone, mask) < FLOAT32_RTOL


def test13_an_emitter_shows_its_radiance_in_front_and_black_behind(harness, scenes):
    radiance = [12.0, 6.0, 3.0]
    front = emitter([-0.4, 0.05, 0.0], 0.2, +1.0, radiance)  # faces the camera
    back = emitter([0.4, 0.05, 0.0], 0.2, -1.0, radiance)  # faces the floor
    image = harness.render(write_scene(scenes / "emitters", emitters=[front, back])).image
    i = np.arange(WIDTH)
    # Pixel columns at x = -0.4 and 0.4 on the image's middle row (x = 2 ndc t aspect).
    t = math.tan(YFOV / 2) * WIDTH / HEIGHT
    x = CAMERA[1] * (2 * (i + 0.5) / WIDTH - 1) * t
    row = image[HEIGHT // 2]
    facing, away = np.abs(x + 0.4) < 0.15, np.abs(x - 0.4) < 0.15
    assert facing.sum() >= 4 and away.sum() >= 4
    assert np.all(row[facing] == np.float32(radiance))  # Le exactly, no lighting on it
    assert np.all(row[away] == 0.0)  # its back: black, not the floor behind it


# --------------------------------------------------------------------------
# Clear errors


def test14_a_scene_the_harness_cannot_take_is_named(harness, scenes):
    with pytest.raises(ExternalRendererError, match=r"extras\.width must be a positive integer"):
        harness.render(write_scene(scenes / "nosize", camera_extras=False))
    path = write_scene(scenes / "nophong", lights=[LIGHT])
    doc = json.loads(path.read_text())
    del doc["materials"][0]["extras"]
    path.write_text(json.dumps(doc))
    with pytest.raises(ExternalRendererError, match=r'material "floor" has no extras\.phong'):
        harness.render(path)
    with pytest.raises(ExternalRendererError, match="material must be one of lambert, phong"):
        harness.render(path, material="toon")
    # The browser is still usable after a refused scene.
    assert harness.render(write_scene(scenes / "after", lights=[LIGHT])).image.shape == (
        HEIGHT,
        WIDTH,
        3,
    )


def test15_missing_npm_packages_are_named_with_the_install_command(tmp_path):
    bare = tmp_path / "threejs"
    bare.mkdir()
    for name in ("package.json", "package-lock.json", "render.mjs", "harness.html", "harness.js"):
        shutil.copy(HARNESS_DIR / name, bare / name)
    with pytest.raises(HarnessUnavailable, match=r"npm package \S+ \S+ is not installed .*npm ci"):
        ThreejsHarness(harness_dir=bare)


def test16_missing_chromium_and_node_are_named(tmp_path):
    with pytest.raises(HarnessUnavailable, match="Chromium is not installed"):
        ThreejsHarness(chromium=str(tmp_path / "no-chromium"))
    with pytest.raises(HarnessUnavailable, match="Node.js is not installed"):
        ThreejsHarness(node=str(tmp_path / "no-node"))


def test17_a_browser_without_webgl2_is_named(tmp_path):
    """Chromium started with --disable-webgl2 (a wrapper around the real one)."""
    chromium = find_chromium()
    wrapper = tmp_path / "chromium-without-webgl2"
    wrapper.write_text(f'#!/bin/sh\nexec "{chromium}" --disable-webgl2 "$@"\n')
    wrapper.chmod(wrapper.stat().st_mode | stat.S_IEXEC)
    with pytest.raises(HarnessUnavailable, match="no WebGL2"):
        ThreejsHarness(chromium=str(wrapper))


def _fake_node(tmp_path, reply: str, code: int = 3) -> str:
    """A 'node' that answers --version as Node 20 and anything else with ``reply``."""
    fake = tmp_path / "node"
    fake.write_text(
        "#!/bin/sh\n"
        'if [ "$1" = "--version" ]; then echo v20.0.0; exit 0; fi\n'
        f"echo '{reply}'\nexit {code}\n"
    )
    fake.chmod(fake.stat().st_mode | stat.S_IEXEC)
    return str(fake)


def test18_a_browser_without_float_render_targets_is_named(tmp_path):
    reply = json.dumps(
        {"ok": False, "kind": "float_target", "reason": "EXT_color_buffer_float is missing"}
    )
    with pytest.raises(HarnessUnavailable, match="no float render targets: EXT_color_buffer_float"):
        ThreejsHarness(node=_fake_node(tmp_path, reply))


def test19_a_harness_that_dies_or_hangs_is_an_error_not_an_image(tmp_path):
    with pytest.raises(ExternalOutputError, match="ended with exit code 1"):
        ThreejsHarness(node=_fake_node(tmp_path, "not json", code=1))
    hung = tmp_path / "hung-node"
    hung.write_text(
        '#!/bin/sh\n[ "$1" = "--version" ] && { echo v20.0.0; exit 0; }\nexec sleep 30\n'
    )
    hung.chmod(hung.stat().st_mode | stat.S_IEXEC)
    with pytest.raises(ExternalTimeout, match="starting Chromium took longer than 3 s"):
        ThreejsHarness(node=str(hung), timeout_s=0.5)


def test20_malformed_output_images_are_refused(tmp_path):
    def pfm(name, header: bytes, floats):
        path = tmp_path / name
        path.write_bytes(header + np.asarray(floats, "<f4").tobytes())
        return path

    good = pfm("good.pfm", b"PF\n2 1\n-1.0\n", [1, 2, 3, 4, 5, 6])
    assert read_pfm(good).tolist() == [[[1, 2, 3], [4, 5, 6]]]
    two_rows = pfm("rows.pfm", b"PF\n1 2\n-1.0\n", [1, 1, 1, 2, 2, 2])  # bottom row first
    assert read_pfm(two_rows)[:, 0, 0].tolist() == [2.0, 1.0]
    with pytest.raises(ExternalOutputError, match="expected 24"):
        read_pfm(pfm("short.pfm", b"PF\n2 1\n-1.0\n", [1, 2, 3]))
    with pytest.raises(ExternalOutputError, match="not a PFM file"):
        read_pfm(pfm("png.pfm", b"\x89PNG\r\n\x1a\n", [0]))
    with pytest.raises(ExternalOutputError, match="no output image"):
        read_pfm(tmp_path / "missing.pfm")
    grey = read_pfm(pfm("grey.pfm", b"Pf\n2 1\n-1.0\n", [1, 2]))
    with pytest.raises(ExternalOutputError, match="1 channel"):
        check_external_image(grey, 2, 1, renderer="r", source="grey.pfm")
    with pytest.raises(ExternalOutputError, match="the scene's camera is 3 x 1"):
        check_external_image(read_pfm(good), 3, 1, renderer="r", source="good.pfm")
    nan = read_pfm(pfm("nan.pfm", b"PF\n2 1\n-1.0\n", [1, 2, 3, 4, np.nan, 6]))
    with pytest.raises(
        ExternalOutputError, match="1 pixel.* NaN or infinite, the first at column 1"
    ):
        check_external_image(nan, 2, 1, renderer="r", source="nan.pfm")
    assert issubclass(ExternalOutputError, ValueError) and issubclass(
        HarnessUnavailable, ValueError
    )


def test21_subpixel_bound_is_the_gradient_times_a_32nd_pixel():
    ramp = np.tile(np.arange(5.0), (3, 1))  # dL/di = 1, dL/dj = 0
    assert np.allclose(subpixel_bound(ramp), 1 / 32)
    assert np.allclose(subpixel_bound(ramp, bits=8), 1 / 512)
