"""three.js as an external renderer: an exported glTF rendered in headless Chromium.

``examples/threejs/`` holds the harness: ``package.json`` pins three.js and
playwright-core (installed by ``npm ci``, ``scripts/setup.sh --test``; no
network at run time), ``render.mjs`` starts Chromium and a 127.0.0.1 server
for the page, three.js and the scene's folder, and ``harness.js`` renders.
This module runs it and checks what comes back:

- :func:`render`: one scene, one browser start, the image returned and
  written (EXR through :func:`compare.io.exr.write_exr`, or PFM);
- :class:`ThreejsHarness`: one browser for many renders (tests, batches);
- :func:`subpixel_bound`: how far a rasterizer's vertex snapping can move a
  pixel's value from the pixel-centre radiance.

The image (docs/design.md, "The three.js harness"): linear radiance
W/(m^2 sr), (H, W, 3) float32, row 0 at the top, H x W as the export's camera
``extras`` say; WebGL2 into an RGBA FloatType render target, NoToneMapping,
LinearSRGBColorSpace output, no MSAA, so one sample at each pixel centre of
the triangles as the rasterizer has placed them: WebGL2 under SwiftShader snaps
projected vertices to 1/16 pixel (``SUBPIXEL_BITS`` = 4), which moves the
point a pixel centre samples by up to 1/32 pixel along each axis.

Materials: ``"lambert"`` is ``MeshLambertMaterial`` (color = kd; three.js's
``BRDF_Lambert`` = kd / pi, per fragment), ``"phong"`` is
``MeshPhongMaterial`` (color = kd, specular = ks, shininess = n), whose
direct light is

    L = E [kd / pi + F(v.h) (n / 2 + 1) / (4 pi) max(0, n.h)^n],
    F(x) = ks + (1 - ks) 2^((-5.55473 x - 6.98316) x)

with E = I max(0, n.l) / d^2 (point, ``decay`` 2, ``distance`` 0), E0 max(0,
n.l) (directional), and a spot's I times smoothstep(cos outer, cos inner,
cos gamma), and 1 / d^2 saturates at 100 closer than 0.1 (1 / max(d^2, 0.01)).
Ambient: an ``AmbientLight`` of intensity A adds A kd / pi, so the harness
uses A = pi Ia for the export's Ia (``extras.ambient.ia``), plus Ia (ka - kd)
as emissive radiance where ka is not kd. An area light's mesh shows Le in
front, black behind; its ``center`` lights are point lights, a cosine lobe
I max(0, ne.w) through a shader chunk of the harness (``area_lights="none"``
leaves them out). No shadows. ``info["unsupported"]`` lists every scene
feature three.js cannot express (OpenGL attenuation and spot falloff, glTF
``range``, textures glTF cannot carry, transparency as alpha blending).

Errors are :mod:`compare.external`'s: a machine without Node.js, the npm
packages, Chromium, WebGL2 or float render targets raises
:class:`~compare.external.HarnessUnavailable` with the reason (never a silent
skip); a bad scene :class:`~compare.external.ExternalRendererError`; a bad
image :class:`~compare.external.ExternalOutputError`.
"""

from __future__ import annotations

import json
import os
import queue
import shutil
import signal
import subprocess
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from compare.external import (
    ExternalOutputError,
    ExternalRendererError,
    ExternalTimeout,
    HarnessUnavailable,
    check_external_image,
    expected_size,
    read_pfm,
)

__all__ = [
    "HARNESS_DIR",
    "MATERIALS",
    "AREA_LIGHTS",
    "FAULTS",
    "SUBPIXEL_BITS",
    "ThreejsResult",
    "ThreejsHarness",
    "render",
    "find_chromium",
    "subpixel_bound",
]

RENDERER = "three.js"
#: The harness: package.json, package-lock.json, render.mjs, harness.html, harness.js.
HARNESS_DIR = Path(__file__).resolve().parents[2] / "examples" / "threejs"
#: ``material`` values: three.js's MeshLambertMaterial and MeshPhongMaterial.
MATERIALS = ("lambert", "phong")
#: ``area_lights`` values: an area light's ``center`` lights as point lights
#: (cosine lobes through the harness's shader chunk), or left out.
AREA_LIGHTS = ("center", "none")
#: Deliberate faults of the harness (for the tests that must reject them):
#: every punctual light 2 % too bright; BRDF_Lambert without its 1 / pi.
FAULTS = ("intensity+2%", "no-1/pi")
#: Sub-pixel precision of the rasterizer the harness runs on (WebGL's
#: ``SUBPIXEL_BITS`` under SwiftShader, checked by the tests).
SUBPIXEL_BITS = 4
#: Node.js major version the pinned playwright-core needs (its ``engines``; Debian 12 has 18).
MIN_NODE_MAJOR = 18
#: Names tried for Chromium on PATH, in order.
CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
_SETUP_HINT = "scripts/setup.sh --test installs it"
_UNAVAILABLE_KINDS = ("packages", "chromium", "webgl2", "float_target")


@dataclass(frozen=True)
class ThreejsResult:
    """One render: ``image`` (H, W, 3) float32 linear radiance, row 0 at the
    top; ``info``: what the harness did (three.js revision, WebGL renderer,
    the lights as three.js holds them with decay, distance and spot cosines,
    the ambient light, ``unsupported``: each scene feature three.js could not
    express, and timings in ms)."""

    image: np.ndarray
    info: dict = field(default_factory=dict)


def find_chromium() -> str | None:
    """The path of a Chromium on PATH (:data:`CHROMIUM_NAMES`), or None."""
    for name in CHROMIUM_NAMES:
        found = shutil.which(name)
        if found:
            return found
    return None


def _pinned_versions(harness_dir: Path) -> dict:
    try:
        manifest = json.loads((harness_dir / "package.json").read_text())
    except (OSError, ValueError) as e:
        raise HarnessUnavailable(
            RENDERER, f"{harness_dir / 'package.json'} cannot be read ({e}): not the harness folder"
        ) from e
    return dict(manifest.get("dependencies", {}))


def check_installation(harness_dir: Path, node: str | None, chromium: str | None) -> tuple:
    """(node, chromium) paths once Node.js (>= 18), the pinned npm packages in
    ``harness_dir/node_modules`` and Chromium are there; else
    :class:`HarnessUnavailable` naming the missing piece and its install."""
    node = node or shutil.which("node")
    if not node or not Path(node).exists():
        raise HarnessUnavailable(
            RENDERER,
            f"Node.js is not installed ({node or 'no node on PATH'}); Debian: apt-get install "
            f"nodejs npm ({_SETUP_HINT})",
        )
    try:
        version = subprocess.run(
            [node, "--version"], capture_output=True, text=True, timeout=30, check=True
        ).stdout.strip()
        major = int(version.lstrip("v").split(".")[0])
    except (OSError, subprocess.SubprocessError, ValueError) as e:
        raise HarnessUnavailable(RENDERER, f"{node} --version failed ({e})") from e
    if major < MIN_NODE_MAJOR:
        raise HarnessUnavailable(
            RENDERER, f"Node.js {version} is too old; playwright-core needs >= {MIN_NODE_MAJOR}"
        )
    for package, pinned in _pinned_versions(harness_dir).items():
        installed_manifest = harness_dir / "node_modules" / package / "package.json"
        try:
            installed = json.loads(installed_manifest.read_text()).get("version")
        except (OSError, ValueError):
            installed = None
        if installed != pinned:
            what = f"version {installed}" if installed else "not installed"
            raise HarnessUnavailable(
                RENDERER,
                f"npm package {package} {pinned} is {what} in {harness_dir / 'node_modules'} "
                f"(run: cd {harness_dir} && npm ci; {_SETUP_HINT})",
            )
    chromium = chromium or find_chromium()
    if not chromium or not Path(chromium).exists():
        raise HarnessUnavailable(
            RENDERER,
            f"Chromium is not installed ({chromium or 'none of ' + ', '.join(CHROMIUM_NAMES) + ' on PATH'}); "
            f"Debian: apt-get install chromium ({_SETUP_HINT})",
        )
    return node, chromium


def _error_from_reply(reply: dict) -> ExternalRendererError:
    kind, reason = reply.get("kind", "internal"), reply.get("reason", "no reason given")
    if kind in _UNAVAILABLE_KINDS:
        what = {
            "packages": "npm packages missing",
            "chromium": "Chromium cannot run",
            "webgl2": "no WebGL2",
            "float_target": "no float render targets",
        }[kind]
        return HarnessUnavailable(RENDERER, f"{what}: {reason}")
    if kind == "timeout":
        return ExternalTimeout(RENDERER, reason)
    if kind == "input":
        return ExternalRendererError(RENDERER, f"the scene cannot be rendered: {reason}")
    return ExternalOutputError(RENDERER, f"the harness failed ({kind}): {reason}")


class ThreejsHarness:
    """One headless Chromium with the three.js page, for many renders.

    ``with ThreejsHarness() as harness: result = harness.render(gltf, out)``.
    Starting it checks the installation (:func:`check_installation`), starts
    ``node render.mjs --serve`` and waits until the page has WebGL2 and a float
    render target (``ready``: three.js revision, Chromium version, WebGL
    renderer). ``timeout_s`` bounds the start and each render (a render may
    pass its own).
    """

    def __init__(
        self,
        *,
        timeout_s: float = 60.0,
        node: str | None = None,
        chromium: str | None = None,
        harness_dir: Path | str | None = None,
    ):
        if not (timeout_s > 0):
            raise ExternalRendererError(RENDERER, f"timeout_s must be > 0 seconds, got {timeout_s}")
        self.harness_dir = Path(harness_dir) if harness_dir is not None else HARNESS_DIR
        self.timeout_s = float(timeout_s)
        self.node, self.chromium = check_installation(self.harness_dir, node, chromium)
        self._stderr = tempfile.TemporaryFile()
        self._lines: queue.Queue = queue.Queue()
        try:
            self._process = subprocess.Popen(
                [
                    self.node,
                    str(self.harness_dir / "render.mjs"),
                    "--serve",
                    "--chromium",
                    self.chromium,
                    "--timeout",
                    str(self.timeout_s),
                ],
                cwd=self.harness_dir,
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=self._stderr,
                text=True,
                bufsize=1,
                start_new_session=True,  # Node and its Chromium: one process group to end
            )
        except OSError as e:
            self._stderr.close()
            raise HarnessUnavailable(RENDERER, f"{self.node} cannot be started ({e})") from e
        threading.Thread(target=self._pump, daemon=True).start()
        try:
            reply = self._reply(2.0 * self.timeout_s + 2.0, "starting Chromium")
            if not reply.get("ok"):
                raise _error_from_reply(reply)
        except BaseException:
            self.close()
            raise
        self.ready = reply["ready"]

    def _pump(self):
        for line in self._process.stdout:
            self._lines.put(line)
        self._lines.put(None)

    def _stderr_tail(self) -> str:
        self._stderr.seek(0)
        text = self._stderr.read().decode("utf-8", "replace").strip()
        return text[-600:]

    def _reply(self, timeout_s: float, what: str) -> dict:
        """The next JSON line from Node within ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                line = self._lines.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                self._kill()
                raise ExternalTimeout(
                    RENDERER, f"{what} took longer than {timeout_s:g} s"
                ) from None
            if line is None:
                code = self._process.wait()
                tail = self._stderr_tail()
                raise ExternalOutputError(
                    RENDERER,
                    f"the harness (node render.mjs) ended with exit code {code} while "
                    f"{what}{': ' + tail if tail else ''}",
                )
            try:
                return json.loads(line)
            except ValueError:
                continue  # a stray line (a library's log): not a reply

    def render(
        self,
        gltf_path,
        out_path=None,
        *,
        material: str = "lambert",
        area_lights: str = "center",
        fault: str | None = None,
        timeout_s: float | None = None,
    ) -> ThreejsResult:
        """Render ``gltf_path`` with three.js's ``material`` (:data:`MATERIALS`).

        ``out_path``: None, an ``.exr`` (:func:`compare.io.exr.write_exr`, the
        harness's ``info`` as metadata) or a ``.pfm`` (standard PFM, rows from
        the bottom up); written only once the image has passed its checks
        (H x W as the camera's extras, 3 channels, finite). ``fault``: one of
        :data:`FAULTS`, for tests that must see the harness rejected.
        """
        if material not in MATERIALS:
            raise ExternalRendererError(
                RENDERER, f"material must be one of {', '.join(MATERIALS)}, got {material!r}"
            )
        if area_lights not in AREA_LIGHTS:
            raise ExternalRendererError(
                RENDERER,
                f"area_lights must be one of {', '.join(AREA_LIGHTS)}, got {area_lights!r}",
            )
        if fault is not None and fault not in FAULTS:
            raise ExternalRendererError(
                RENDERER, f"fault must be None or one of {', '.join(FAULTS)}, got {fault!r}"
            )
        gltf_path = Path(gltf_path)
        width, height = expected_size(gltf_path, renderer=RENDERER)
        out_path = Path(out_path) if out_path is not None else None
        if out_path is not None and out_path.suffix.lower() not in (".exr", ".pfm"):
            raise ExternalRendererError(
                RENDERER, f"{out_path}: the output must be an .exr or a .pfm file"
            )
        limit = self.timeout_s if timeout_s is None else float(timeout_s)
        with tempfile.TemporaryDirectory(prefix="lc-threejs-") as tmp:
            pfm = Path(tmp) / "render.pfm"
            request = {
                "gltf": str(gltf_path.resolve()),
                "out": str(pfm),
                "material": material,
                "area_lights": area_lights,
                "fault": fault,
                "timeout_s": limit,
            }
            if self._process.poll() is not None:
                raise ExternalOutputError(RENDERER, "the harness is not running (closed or ended)")
            try:
                self._process.stdin.write(json.dumps(request) + "\n")
                self._process.stdin.flush()
            except OSError as e:
                raise ExternalOutputError(
                    RENDERER, f"the harness stopped taking requests ({e})"
                ) from e
            reply = self._reply(2.0 * limit + 2.0, f"rendering {gltf_path}")
            if not reply.get("ok"):
                raise _error_from_reply(reply)
            info = reply["result"]
            image = read_pfm(pfm, renderer=RENDERER)
            image = check_external_image(
                image, width, height, renderer=RENDERER, source=f"the render of {gltf_path}"
            )
            if out_path is not None:
                _write(out_path, pfm, image, info, material)
        return ThreejsResult(image=image, info={**info, "ready": self.ready})

    def _kill(self):
        """End a harness that stopped answering (and the browser with it)."""
        process = getattr(self, "_process", None)
        if process is not None and process.poll() is None:
            try:
                os.killpg(process.pid, signal.SIGKILL)
            except OSError:
                process.kill()
            process.wait()
        self.close()

    def close(self):
        """Stop Node and Chromium (closing stdin ends the serve loop)."""
        process = getattr(self, "_process", None)
        if process is not None and process.poll() is None:
            try:
                process.stdin.close()
            except OSError:
                pass
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self._kill()
                return
        stderr = getattr(self, "_stderr", None)
        if stderr is not None and not stderr.closed:
            stderr.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _write(out_path: Path, pfm: Path, image: np.ndarray, info: dict, material: str):
    if out_path.suffix.lower() == ".pfm":
        shutil.copyfile(pfm, out_path.with_name(out_path.name + ".tmp"))
        os.replace(out_path.with_name(out_path.name + ".tmp"), out_path)
        return
    from compare.io.exr import write_exr  # noqa: PLC0415 - OpenEXR only where an EXR is written

    revision = info.get("revision")
    metadata = {
        "renderer": f"three.js r{revision} "
        + ("MeshLambertMaterial" if material == "lambert" else "MeshPhongMaterial"),
        "external": {
            key: info.get(key)
            for key in (
                "revision",
                "renderer",
                "material",
                "fault",
                "lights",
                "ambient",
                "background",
                "unsupported",
                "camera",
            )
        },
    }
    write_exr(out_path, image, metadata=metadata)


def render(
    gltf_path,
    out_path,
    *,
    material: str = "lambert",
    area_lights: str = "center",
    fault: str | None = None,
    timeout_s: float = 60.0,
    node: str | None = None,
    chromium: str | None = None,
) -> np.ndarray:
    """Render one exported glTF with three.js (browser start included) and
    return the (H, W, 3) float32 linear image, row 0 at the top; written to
    ``out_path`` (``.exr`` or ``.pfm``, or None for nothing) once checked.
    ``timeout_s`` bounds the browser's start and the render each.
    See :class:`ThreejsHarness` for the errors."""
    with ThreejsHarness(timeout_s=timeout_s, node=node, chromium=chromium) as harness:
        return harness.render(
            gltf_path, out_path, material=material, area_lights=area_lights, fault=fault
        ).image


def subpixel_bound(radiance, *, bits: int = SUBPIXEL_BITS) -> np.ndarray:
    """Per-pixel bound on |rasterized - pixel-centre radiance| from vertex snapping, W/(m^2 sr).

    A rasterizer with ``bits`` sub-pixel bits moves each projected vertex by
    at most 2^-(bits+1) pixel per axis (round to nearest); a pixel centre's
    interpolated attributes then belong to a point at most that far from the
    centre, so to first order

        |dL| <= 2^-(bits+1) (|dL/di| + |dL/dj|)

    with the derivatives in the pixel's column i and row j. ``radiance`` is
    the pixel-centre radiance (H, W) or (H, W, C); the derivatives are
    central differences (one-sided at the border), so the bound holds where
    L is smooth over a pixel's neighbours (away from silhouettes and shadow
    edges). For bits = 4: 1/32 pixel.
    """
    radiance = np.asarray(radiance, dtype=np.float64)
    shift = 2.0 ** -(bits + 1)
    d_row, d_col = np.gradient(radiance, axis=(0, 1))
    return shift * (np.abs(d_row) + np.abs(d_col))
