"""Any renderer, as a command: ``--external 'COMMAND {scene} {out}'``.

The command is run once per scene, without a shell (the template is split
as a shell would, ``{scene}`` replaced by the exported glTF's path and
``{out}`` by the image it must write: ``.exr`` unless the template's
``{out}`` is followed by another suffix, ``{out}.pfm``), with a time limit.
Its image is read (:func:`read_image`: OpenEXR or PFM, linear radiance,
row 0 the top) and checked (:func:`compare.external.check_external_image`:
size, channels, NaN). Whatever the command does wrong is bad input: an
:class:`~compare.external.ExternalOutputError` or
:class:`~compare.external.ExternalTimeout` with the reason (exit 2), and
nothing else is written.
"""

from __future__ import annotations

import shlex
import subprocess
from pathlib import Path

import numpy as np

from compare.external import (
    ExternalOutputError,
    ExternalRendererError,
    ExternalTimeout,
    check_external_image,
    read_pfm,
)

__all__ = [
    "read_image",
    "read_png16",
    "png_quantum",
    "PNG_MAX",
    "command_line",
    "run_command",
    "IMAGE_SUFFIXES",
]

#: The image files an outside renderer may write.
IMAGE_SUFFIXES = (".exr", ".pfm", ".png")

#: A 16-bit PNG's largest code value: code c is the linear radiance
#: c / PNG_MAX * scale (``--png-scale``, W m^-2 sr^-1 at the code 65535).
PNG_MAX = 65535


def png_quantum(scale: float) -> float:
    """The radiance step of a 16-bit PNG of linear ``scale`` (W m^-2 sr^-1):
    rounding to the nearest code is off by at most half of it."""
    return float(scale) / PNG_MAX


def read_png16(path, *, scale: float = 1.0, renderer: str = "external renderer") -> np.ndarray:
    """A 16-bit RGB (or RGBA: alpha dropped) PNG of *linear* radiance as
    (H, W, 3) float32, code c -> c / 65535 * ``scale``; row 0 the top. An
    8-bit PNG (its 256 levels, usually sRGB-encoded, cannot hold radiance) or
    another layout is an :class:`~compare.external.ExternalOutputError`."""
    import png  # noqa: PLC0415 - pypng, only for a PNG input

    path = Path(path)
    if not path.is_file():
        raise ExternalOutputError(renderer, f"{path}: no output image was written")
    try:
        width, height, rows, info = png.Reader(filename=str(path)).asDirect()
        pixels = np.vstack([np.asarray(row, np.uint32) for row in rows])
    except (png.Error, OSError, ValueError) as exc:
        raise ExternalOutputError(renderer, f"{path}: not a readable PNG ({exc})") from None
    planes = int(info["planes"])
    if info["bitdepth"] != 16 or planes not in (3, 4):
        raise ExternalOutputError(
            renderer,
            f"{path}: a {info['bitdepth']}-bit PNG with {planes} channel(s); an image must be "
            "16-bit RGB of linear radiance (code / 65535 * --png-scale)",
        )
    image = pixels.reshape(height, width, planes)[..., :3]
    return (image.astype(np.float64) * (float(scale) / PNG_MAX)).astype(np.float32)


def read_image(path, *, renderer: str = "external renderer", png_scale: float = 1.0) -> np.ndarray:
    """An outside renderer's image as (H, W, C) float32 linear radiance, row 0
    the top: OpenEXR (its R, G, B), PFM or a 16-bit linear PNG
    (:func:`read_png16`, ``png_scale``). Anything else is an
    :class:`~compare.external.ExternalOutputError` naming the file."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".pfm":
        return read_pfm(path, renderer=renderer)
    if suffix == ".png":
        return read_png16(path, scale=png_scale, renderer=renderer)
    if suffix != ".exr":
        raise ExternalOutputError(
            renderer,
            f"{path}: an image must be OpenEXR (.exr), PFM (.pfm) or a 16-bit PNG (.png), "
            "linear radiance",
        )
    if not path.is_file():
        raise ExternalOutputError(renderer, f"{path}: no output image was written")
    from compare.io.exr import read_exr  # noqa: PLC0415 - OpenEXR loads only for an EXR
    from compare.io.images import ImageIOError  # noqa: PLC0415 - with it

    try:
        return np.asarray(read_exr(path).image, np.float32)
    except (ImageIOError, OSError, ValueError) as exc:
        raise ExternalOutputError(renderer, f"{path}: {exc}") from None


def command_line(template: str, scene: Path, out: Path) -> list[str]:
    """The argument list of ``template`` with ``{scene}`` and ``{out}`` set."""
    try:
        words = shlex.split(template)
    except ValueError as exc:
        raise ExternalRendererError("--external", f"{template!r}: {exc}") from None
    if not any("{scene}" in w for w in words) or not any("{out}" in w for w in words):
        raise ExternalRendererError(
            "--external", f"{template!r} must name {{scene}} and {{out}} (the glTF and the image)"
        )
    return [w.replace("{scene}", str(scene)).replace("{out}", str(out)) for w in words]


def run_command(
    template: str, gltf: Path, workdir: Path, width: int, height: int, *, timeout_s: float = 120.0
) -> np.ndarray:
    """Run ``template`` for the exported ``gltf``; the image it writes into
    ``workdir``, read and checked against ``width`` x ``height``."""
    out = Path(workdir) / "image"
    words = command_line(template, gltf, out)
    # the image's name: {out} as written, with the suffix the template gives it (default .exr)
    target = next(Path(w) for w in words if str(out) in w)
    if target.suffix.lower() not in (".exr", ".pfm"):  # a command's image: no PNG scale to state
        target = target.with_suffix(".exr")
        words = [w.replace(str(out), str(target)) if str(out) in w else w for w in words]
    name = Path(words[0]).name
    try:
        done = subprocess.run(
            words, capture_output=True, text=True, timeout=timeout_s, cwd=workdir, check=False
        )
    except subprocess.TimeoutExpired:
        raise ExternalTimeout(name, f"no image after {timeout_s:g} s") from None
    except OSError as exc:
        raise ExternalRendererError(
            name, f"cannot run {words[0]!r}: {exc.strerror or exc}"
        ) from None
    if done.returncode != 0:
        last = (done.stderr or done.stdout).strip().splitlines()[-1:] or ["no message"]
        raise ExternalOutputError(name, f"exited with status {done.returncode}: {last[0]}")
    image = read_image(target, renderer=name)
    return check_external_image(image, width, height, renderer=name, source=target)
