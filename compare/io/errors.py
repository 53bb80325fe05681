"""The error every image reader and writer raises, and the checks shared by EXR and PNG."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["ImageIOError", "check_readable", "check_rgb_image", "save_as"]


class ImageIOError(ValueError):
    """An image file cannot be read or written; the message names the path.

    Attributes
    ----------
    path : pathlib.Path, the file concerned.
    reason : str, what is wrong with it.
    """

    def __init__(self, path, reason: str):
        self.path = Path(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")


#: The first bytes of each format, and the name an error message gives it.
MAGIC = {
    "OpenEXR": b"\x76\x2f\x31\x01",
    "PNG": b"\x89PNG\r\n\x1a\n",
}


def check_readable(path: Path, kind: str | None) -> int:
    """Size of ``path`` in bytes, or ImageIOError saying why it cannot be a ``kind`` file.

    ``kind``: a key of :data:`MAGIC` (the file must start with its magic
    bytes), or None (any content). A file of another known kind is named as
    such ("it is an OpenEXR file"), so a mask given as EXR is not called
    "not an OpenEXR file".
    """
    path = Path(path)
    if not path.exists():
        raise ImageIOError(path, "no such file")
    if path.is_dir():
        raise ImageIOError(path, "is a directory, not an image file")
    try:
        with open(path, "rb") as f:
            head = f.read(8)
        size = path.stat().st_size
    except OSError as e:
        raise ImageIOError(path, f"cannot be read: {e.strerror or e}") from e
    if size == 0:
        raise ImageIOError(path, "empty file (0 bytes)")
    if kind is not None:
        magic = MAGIC[kind]
        if not head.startswith(magic):
            other = next((k for k, m in MAGIC.items() if k != kind and head.startswith(m)), None)
            what = (
                f"it is an {other} file"
                if other == "OpenEXR"
                else f"it is a {other} file"
                if other
                else f"starts with {head[: len(magic)]!r}"
            )
            raise ImageIOError(
                path,
                f"not a{'n' if kind[0] in 'AEIOU' else ''} {kind} file ({what}; "
                f"a {kind} file starts with {magic!r})",
            )
    return size


def save_as(save, tmp: Path, target: Path) -> None:
    """Run ``save(tmp)``, writing to a temporary file; an I/O failure becomes an
    ImageIOError naming ``target`` (the user's path, not the temporary one)."""
    try:
        save(tmp)
    except (OSError, RuntimeError) as e:
        reason = str(e).replace(str(tmp), str(target)) or type(e).__name__
        raise ImageIOError(target, f"cannot be written: {reason}") from e


def check_rgb_image(path, image):
    """``image`` as an array if it is (H, W, 3) with H, W >= 1, else an
    ImageIOError naming ``path`` (the file it was to be written to)."""
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.shape[0] < 1 or image.shape[1] < 1:
        raise ImageIOError(
            path, f"image has shape {image.shape}; expected (H, W, 3) with H, W >= 1"
        )
    return image
