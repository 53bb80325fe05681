"""Image files: OpenEXR for radiance, PNG for display, atomic writes for both.

The stage's names in one place. The pieces live in:

- :mod:`compare.io.atomic`: :func:`atomic_path` (one file) and
  :func:`atomic_paths` (files replaced together or not at all);
- :mod:`compare.io.exr`: EXR conventions (pixels, layers, metadata, the
  checksum over all of them), :func:`write_exr`, :func:`read_exr`;
- :mod:`compare.io.png`: :func:`write_png`, :func:`read_png`,
  :func:`read_mask` (checked with Pillow's ``verify()``);
- :mod:`compare.io.errors`: :class:`ImageIOError`.

:func:`write_exr_and_png` writes a render's EXR and its display PNG as a pair:
both files are replaced, or neither is.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from compare.io import exr as _exr
from compare.io import png as _png
from compare.io.atomic import atomic_path, atomic_paths, atomic_write_text
from compare.io.errors import ImageIOError
from compare.io.exr import (
    MOMENT_M1_LAYER,
    MOMENT_M2_LAYER,
    XYZ,
    ExrImage,
    moment_layers,
    batch_layers,
    read_exr,
    read_exr_metadata,
    write_exr,
)
from compare.io.png import read_mask, read_png, write_png

__all__ = [
    "ImageIOError",
    "ExrImage",
    "XYZ",
    "MOMENT_M1_LAYER",
    "MOMENT_M2_LAYER",
    "moment_layers",
    "batch_layers",
    "write_exr",
    "read_exr",
    "read_exr_metadata",
    "write_png",
    "read_png",
    "read_mask",
    "write_exr_and_png",
    "atomic_path",
    "atomic_paths",
    "atomic_write_text",
]


def write_exr_and_png(
    exr_path,
    image,
    *,
    layers: Mapping | None = None,
    metadata: Mapping | None = None,
    png_path=None,
    exposure: float = 0.0,
) -> tuple[Path, Path]:
    """Write an EXR (as :func:`write_exr`) and its display PNG (as
    :func:`write_png`, of the same image) as one pair.

    ``png_path``: default ``exr_path`` with the suffix ``.png``. Both are
    checked and encoded first, then written to temporary files, then renamed
    together (:func:`compare.io.atomic.atomic_paths`): if either step fails
    (a NaN pixel for the PNG, a full disk, Ctrl-C), neither target changes
    and no temporary file is left, so an old EXR and PNG are never split.

    Returns (exr path, png path); raises ImageIOError naming the target.
    """
    exr_path = Path(exr_path)
    png_path = exr_path.with_suffix(".png") if png_path is None else Path(png_path)
    encoded_exr = _exr.encode_exr(exr_path, image, layers=layers, metadata=metadata)
    encoded_png = _png.encode_png(png_path, image, exposure=exposure)
    try:
        with atomic_paths(exr_path, png_path) as (tmp_exr, tmp_png):
            _exr.save_encoded(encoded_exr, tmp_exr, exr_path)
            _png.save_encoded(encoded_png, tmp_png, png_path)
    except OSError as e:  # creating the temporaries, or renaming them
        raise ImageIOError(
            exr_path, f"cannot be written (with {png_path.name}): {e.strerror or e}"
        ) from e
    return exr_path, png_path
