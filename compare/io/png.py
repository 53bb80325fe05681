"""PNG files: display images (exposure, clip, sRGB) and masks.

Writes are atomic (:mod:`compare.io.atomic`). Reading checks the file with
Pillow's own :meth:`PIL.Image.Image.verify` (every chunk's CRC, the chunk
structure up to IEND) before decoding it, so a truncated or corrupt PNG is an
error, not an image with a missing part.
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
from PIL import Image, PngImagePlugin, UnidentifiedImageError

from compare.io.atomic import atomic_path
from compare.io.display import to_display
from compare.io.errors import ImageIOError, check_readable, check_rgb_image, save_as

__all__ = ["encode_png", "write_png", "read_png", "read_mask"]

_PNG_EXPOSURE_KEY = "lc.exposure"


def _save_png(pixels: np.ndarray, exposure: float, path: Path) -> None:
    """Encode and write one 8-bit RGB PNG (the one place Pillow writes)."""
    info = PngImagePlugin.PngInfo()
    info.add_text(_PNG_EXPOSURE_KEY, repr(float(exposure)))
    # compress_level 1: a report writes dozens of PNGs a page; zlib level 6 (the default)
    # costs twice the time for files about a fifth smaller
    Image.fromarray(pixels).save(path, format="PNG", pnginfo=info, compress_level=1)


def encode_png(path, image, *, exposure: float = 0.0) -> tuple[np.ndarray, float]:
    """Check and convert what :func:`write_png` writes: (uint8 pixels, exposure).

    Raises ImageIOError (naming ``path``) for what :func:`write_png` refuses;
    nothing is written.
    """
    path = Path(path)
    image = check_rgb_image(path, image)
    if not math.isfinite(exposure):
        raise ImageIOError(path, f"exposure {exposure!r} is not finite")
    display = to_display(image, exposure=exposure)
    nan_pixels = int(np.isnan(display).any(axis=-1).sum())
    if nan_pixels:
        raise ImageIOError(path, f"{nan_pixels} pixel(s) are NaN and have no display value")
    return np.rint(display * 255.0).astype(np.uint8), float(exposure)


def save_encoded(encoded: tuple[np.ndarray, float], tmp: Path, target: Path) -> None:
    """Write what :func:`encode_png` returned to ``tmp``; an I/O failure is an
    ImageIOError naming ``target`` (the user's path, not the temporary one)."""
    pixels, exposure = encoded
    save_as(lambda path: _save_png(pixels, exposure, path), tmp, target)


def write_png(path, image, *, exposure: float = 0.0) -> Path:
    """Write radiance as an 8-bit sRGB PNG, atomically.

    Parameters
    ----------
    path : str or os.PathLike, the ``.png`` file to create or replace.
    image : array (H, W, 3), linear RGB radiance (Rec.709/sRGB primaries).
    exposure : float, stops; see :func:`compare.io.display.to_display`.

    Returns
    -------
    pathlib.Path of the written file. Its pixels are
    ``round(255 * to_display(image, exposure=exposure))`` as uint8, and the
    exposure is stored in the text chunk ``lc.exposure`` (``repr`` of a float).

    Raises
    ------
    ImageIOError
        Wrong shape, a non-finite exposure, or NaN pixels (NaN has no display
        value; +-Inf clip to white / black like any other radiance); or the
        file cannot be written (the message names ``path``).
    """
    path = Path(path)
    encoded = encode_png(path, image, exposure=exposure)
    with atomic_path(path) as tmp:
        save_encoded(encoded, tmp, path)
    return path


def _pillow_reason(e: Exception) -> str:
    if isinstance(e, UnidentifiedImageError):
        return "its header cannot be decoded"
    return str(e) or type(e).__name__


def read_png(path) -> np.ndarray:
    """Read an 8-bit PNG as stored.

    Parameters
    ----------
    path : str or os.PathLike, the ``.png`` file.

    Returns
    -------
    array uint8: (H, W) grey, (H, W, 2) grey + alpha, (H, W, 3) RGB or
    (H, W, 4) RGBA; palette images are expanded to RGB(A), 1-bit to 0 / 255.
    Values are display-referred code values, not radiance.

    Raises
    ------
    ImageIOError
        Missing, empty, not a PNG (an EXR is named as such), truncated or
        corrupt (Pillow's ``verify()``: chunk CRCs and structure), or 16-bit.
    """
    path = Path(path)
    check_readable(path, "PNG")
    try:
        data = path.read_bytes()
    except OSError as e:
        raise ImageIOError(path, f"cannot be read: {e.strerror or e}") from e
    try:
        with Image.open(io.BytesIO(data), formats=["PNG"]) as im:
            im.verify()  # CRCs and chunks; the image must be opened again afterwards
    except Exception as e:  # Pillow raises OSError, SyntaxError, ValueError ...
        raise ImageIOError(path, f"PNG is truncated or corrupt: {_pillow_reason(e)}") from e
    try:
        with Image.open(io.BytesIO(data), formats=["PNG"]) as im:
            im.load()
            if im.mode == "P":
                im = im.convert("RGBA" if "transparency" in im.info else "RGB")
            elif im.mode == "1":
                im = im.convert("L")
            if im.mode not in ("L", "LA", "RGB", "RGBA"):
                raise ImageIOError(path, f"PNG mode {im.mode!r} is not 8-bit grey / RGB(A)")
            return np.array(im, dtype=np.uint8)
    except ImageIOError:
        raise
    except Exception as e:
        raise ImageIOError(
            path, f"PNG cannot be decoded (truncated or corrupt?): {_pillow_reason(e)}"
        ) from e


def read_mask(path, *, shape: tuple[int, int] | None = None) -> np.ndarray:
    """Read a PNG mask.

    Parameters
    ----------
    path : str or os.PathLike, an 8-bit PNG (grey, RGB, with or without alpha).
    shape : (H, W) the mask must have, or None to accept any.

    Returns
    -------
    array (H, W) bool: True (inside) where any colour channel is nonzero;
    alpha is ignored.

    Raises
    ------
    ImageIOError
        As :func:`read_png` (a mask that is not a PNG is called "not a PNG
        file"), or the mask is not ``shape``.
    """
    pixels = read_png(path)
    if pixels.ndim == 2:
        mask = pixels != 0
    else:
        colour_channels = 1 if pixels.shape[2] in (1, 2) else 3
        mask = (pixels[:, :, :colour_channels] != 0).any(axis=-1)
    if shape is not None and mask.shape != tuple(shape):
        raise ImageIOError(
            path, f"mask is {mask.shape[0]} x {mask.shape[1]}, expected {shape[0]} x {shape[1]}"
        )
    return mask
