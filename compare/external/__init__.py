"""Renderers outside the project that render an exported scene (issue 22).

An external renderer gets the glTF of ``lighting-compare export SCENE --format
gltf`` and gives back a linear radiance image, (H, W, 3) float32, W/(m^2 sr),
row 0 the top of the image, pixel (i, j) shaded once at its centre. This
package holds what every such renderer shares:

- the errors, all ``ValueError`` subclasses (bad input: exit 2 on the command
  line), each one line with the reason: :class:`ExternalRendererError` (the
  base; a scene the renderer cannot take), :class:`HarnessUnavailable` (this
  machine lacks a piece the renderer needs: a program, a package, WebGL2, a
  float render target; never a silent skip), :class:`ExternalOutputError`
  (the renderer's output is missing or malformed: size, channels, NaN),
  :class:`ExternalTimeout`;
- :func:`read_pfm` and :func:`check_external_image`, the reading and checking
  of an output image;
- :func:`expected_size`, the image size the export's camera states.

:mod:`compare.external.threejs` is the first renderer: three.js in headless
Chromium (docs/design.md, "The three.js harness").
"""

from __future__ import annotations

import json
import re
import struct
from pathlib import Path

import numpy as np

__all__ = [
    "ExternalRendererError",
    "HarnessUnavailable",
    "ExternalOutputError",
    "ExternalTimeout",
    "read_pfm",
    "check_external_image",
    "expected_size",
]

_PFM_HEADER = re.compile(rb"(P[Ff])\s+(\d{1,9})\s+(\d{1,9})\s+(\S{1,32})\s")


class ExternalRendererError(ValueError):
    """An external render cannot be made (exit 2); ``reason`` says why.

    Attributes
    ----------
    renderer : str, the renderer's name (``"three.js"``).
    reason : str, one line.
    """

    def __init__(self, renderer: str, reason: str):
        self.renderer = renderer
        self.reason = reason
        super().__init__(f"{renderer}: {reason}")


class HarnessUnavailable(ExternalRendererError):
    """This machine cannot run the renderer: a program, a package, WebGL2 or
    float render targets are missing. The reason names the piece and how the
    project installs it (``scripts/setup.sh --test``)."""


class ExternalOutputError(ExternalRendererError):
    """The renderer ran but its image is missing or wrong (size, channels,
    non-finite values): bad input, nothing is written from it."""


class ExternalTimeout(ExternalRendererError):
    """The renderer did not finish within its time limit."""


def read_pfm(path, *, renderer: str = "external renderer") -> np.ndarray:
    """A PFM file as an (H, W, C) float32 array, **row 0 the top of the image**.

    PFM (the Portable Float Map of Debevec's HDRShop, also read by OpenCV and
    Netpbm's ``pfmtopam``): a text header ``PF`` (RGB) or ``Pf`` (grey), a
    line ``<width> <height>``, a line with the scale, whose sign is the byte
    order (negative: little-endian), then the float32 pixels row by row **from
    the bottom row up**, which this function turns upside down.

    Raises
    ------
    ExternalOutputError
        No such file, a header that is not PFM, or a pixel block of the
        wrong length; the message names the path.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise ExternalOutputError(renderer, f"{path}: no output image was written") from None
    except OSError as e:
        raise ExternalOutputError(renderer, f"{path}: cannot be read ({e.strerror or e})") from e
    # The magic and three whitespace-separated tokens, then exactly one whitespace byte.
    header = _PFM_HEADER.match(data)
    if header is None:
        raise ExternalOutputError(
            renderer,
            f"{path}: not a PFM file (starts with {data[:16]!r}; a PFM starts with "
            "b'PF', the width, the height and the scale)",
        )
    channels = 3 if header[1] == b"PF" else 1
    width, height = int(header[2]), int(header[3])
    try:
        scale = float(header[4])
    except ValueError:
        scale = float("nan")
    if width < 1 or height < 1 or scale == 0.0 or not np.isfinite(scale):
        raise ExternalOutputError(
            renderer, f"{path}: PFM header gives {width} x {height}, scale {header[4]!r}"
        )
    header_end = header.end()
    pixels = data[header_end:]
    expected = width * height * channels * 4
    if len(pixels) != expected:
        raise ExternalOutputError(
            renderer,
            f"{path}: {len(pixels)} bytes of pixels, expected {expected} "
            f"({width} x {height} x {channels} float32)",
        )
    dtype = "<f4" if scale < 0 else ">f4"
    image = np.frombuffer(pixels, dtype=dtype).reshape(height, width, channels)
    return np.ascontiguousarray(image[::-1], dtype=np.float32)


def check_external_image(image, width: int, height: int, *, renderer: str, source) -> np.ndarray:
    """``image`` as (H, W, 3) float32 if it is height x width RGB and finite,
    else :class:`ExternalOutputError` naming ``source`` and what is wrong."""
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3:
        got = f"{image.shape[2]} channel(s)" if image.ndim == 3 else f"shape {image.shape}"
        raise ExternalOutputError(renderer, f"{source}: {got}; expected RGB (3 channels)")
    if image.shape[:2] != (height, width):
        raise ExternalOutputError(
            renderer,
            f"{source}: {image.shape[1]} x {image.shape[0]} pixels; the scene's camera is "
            f"{width} x {height}",
        )
    bad = ~np.isfinite(image)
    if bad.any():
        j, i = (int(v) for v in np.argwhere(bad.any(axis=2))[0])
        raise ExternalOutputError(
            renderer,
            f"{source}: {int(bad.any(axis=2).sum())} pixel(s) are NaN or infinite, the first "
            f"at column {i}, row {j} from the top",
        )
    return image.astype(np.float32, copy=False)


def _gltf_json(path: Path) -> dict:
    """The JSON of a .gltf file, or of a .glb file's first chunk."""
    data = path.read_bytes()
    if data[:4] == b"glTF":
        if len(data) < 20:
            raise ValueError("a .glb shorter than its header")
        length, kind = struct.unpack_from("<I4s", data, 12)
        if kind != b"JSON":
            raise ValueError(f"the first .glb chunk is {kind!r}, not JSON")
        data = data[20 : 20 + length]
    return json.loads(data)


def expected_size(gltf_path, *, renderer: str = "external renderer") -> tuple[int, int]:
    """(width, height) of the image an export's camera asks for: the
    ``extras`` ``width`` and ``height`` of its first camera (or of the node
    that holds it), integers >= 1. :class:`ExternalRendererError` naming the
    file otherwise."""
    path = Path(gltf_path)
    try:
        doc = _gltf_json(path)
    except FileNotFoundError:
        raise ExternalRendererError(renderer, f"{path}: no such file") from None
    except (OSError, ValueError, UnicodeDecodeError) as e:
        raise ExternalRendererError(renderer, f"{path}: not a glTF file ({e})") from e
    cameras = doc.get("cameras") if isinstance(doc, dict) else None
    if not cameras:
        raise ExternalRendererError(renderer, f"{path}: the glTF has no camera")
    extras = dict(cameras[0].get("extras") or {})
    for node in doc.get("nodes") or []:
        if node.get("camera") == 0:
            extras = {**extras, **(node.get("extras") or {})}
    width, height = extras.get("width"), extras.get("height")
    for name, v in (("width", width), ("height", height)):
        if not isinstance(v, int) or isinstance(v, bool) or v < 1:
            raise ExternalRendererError(
                renderer,
                f"{path}: cameras[0].extras.{name} must be a positive integer (the image "
                f"size), got {v!r}",
            )
    return width, height
