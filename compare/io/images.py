"""Image files: OpenEXR for radiance, PNG for display, atomic writes for both.

Every file the project writes goes through :func:`atomic_path`, so a crash or
a Ctrl-C never leaves a half-written image (or report, or cache entry) at a
path where a later run would take it for a finished one.

EXR conventions
---------------
Pixels
    The image is stored as float32 channels ``R``, ``G``, ``B`` (linear RGB
    radiance, Rec.709/sRGB primaries), ZIP-compressed, so every bit pattern
    (negative values, denormals, NaN payloads, +-Inf) comes back unchanged.
Layers
    ``layers={name: array}`` adds channels named ``"<name>.<channel>"``. An
    (H, W, C) array gets the channel names ``R, G, B`` (C = 3),
    ``R, G, B, A`` (C = 4) or ``0 .. C-1`` (otherwise); ``{name: (array,
    names)}`` names them explicitly. An (H, W) array is one channel named
    ``<name>`` itself. Mitsuba's ``moment`` integrator output, first and
    second moments in CIE XYZ, is ``{"nested": (m1, XYZ), "m2_nested": (m2,
    XYZ)}`` (:func:`moment_layers`), the channel names Mitsuba itself writes.
    The layout (layer -> ordered channel names) is kept in the header
    attribute ``lc_layers``; files without it (Mitsuba's own) are grouped at
    the last ``"."`` of each channel name.
Metadata
    ``metadata={key: value}`` becomes one string attribute ``"lc.<key>"``
    holding ``json.dumps(value)``; :func:`read_exr` decodes it, so str, int,
    float (all 64 bits, NaN and Inf included), bool, None, lists and nested
    dicts come back equal to what was written. Header attributes of other
    tools are ignored.
Integrity
    OpenEXR has no checksum: a flipped byte in the pixel data reads back as
    wrong pixels without any error. The attribute ``lc_sha256`` holds a
    SHA-256 of the channels written; :func:`read_exr` checks it when present.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import io
import json
import math
import os
import secrets
import zlib
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

import numpy as np

from compare.io.display import to_display

__all__ = [
    "ImageIOError",
    "ExrImage",
    "XYZ",
    "MOMENT_M1_LAYER",
    "MOMENT_M2_LAYER",
    "moment_layers",
    "write_exr",
    "read_exr",
    "write_png",
    "read_png",
    "read_mask",
    "atomic_path",
    "atomic_write_text",
    "as_metadata",
]

#: Channel names of a CIE XYZ layer.
XYZ = ("X", "Y", "Z")
#: Layer names of Mitsuba's ``moment`` integrator (first and second moment, XYZ).
MOMENT_M1_LAYER = "nested"
MOMENT_M2_LAYER = "m2_nested"

METADATA_PREFIX = "lc."
_LAYOUT_ATTR = "lc_layers"
_CHECKSUM_ATTR = "lc_sha256"
_PNG_EXPOSURE_KEY = "lc.exposure"
_RGB = ("R", "G", "B")
_EXR_MAGIC = b"\x76\x2f\x31\x01"
_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
_MAX_ATTR_NAME = 255  # OpenEXR's limit on attribute names (bytes)


class ImageIOError(ValueError):
    """An image file cannot be read or written; the message names the path.

    Attributes
    ----------
    path : pathlib.Path, the file concerned.
    """

    def __init__(self, path, reason: str):
        self.path = Path(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")


@dataclasses.dataclass(frozen=True, eq=False)
class ExrImage:
    """What :func:`read_exr` returns.

    Attributes
    ----------
    image : array (H, W, 3) float32, linear RGB radiance (channels R, G, B).
    layers : dict name -> array (H, W, C) or (H, W), dtype as stored
        (float32, float16 or uint32).
    layer_channels : dict name -> tuple of the layer's channel names, in the
        order of the array's last axis (empty tuple for an (H, W) layer).
    metadata : dict key -> value, decoded from the ``lc.<key>`` attributes.
    channels : list of str, every channel name in the file, in file order.
    """

    image: np.ndarray
    layers: dict
    layer_channels: dict
    metadata: dict
    channels: list

    def layers_for_write(self) -> dict:
        """The ``layers`` argument of :func:`write_exr` that rewrites these layers."""
        return {
            name: (array, self.layer_channels[name]) if array.ndim == 3 else array
            for name, array in self.layers.items()
        }


# --------------------------------------------------------------------------
# Atomic writes


@contextlib.contextmanager
def atomic_path(target) -> Iterator[Path]:
    """Write a file through a temporary path that is renamed on success.

    Parameters
    ----------
    target : str or os.PathLike, the file to create or replace. Its directory
        must exist.

    Yields
    ------
    pathlib.Path of an empty temporary file ``.<stem>.tmp-<hex><suffix>`` in
    the target's directory (same suffix, for writers that go by extension).
    The body writes the whole file there (it may also replace it).

    Notes
    -----
    On normal exit the temporary file is fsynced and moved onto ``target``
    with :func:`os.replace` (atomic on POSIX), then the directory is fsynced.
    On any exception, KeyboardInterrupt included, the temporary file is
    removed and ``target`` is left as it was (absent, or the older file).
    """
    target = Path(target)
    directory = target.parent
    if not directory.is_dir():
        raise FileNotFoundError(f"cannot write {target}: directory {directory} does not exist")
    while True:
        tmp = directory / f".{target.stem}.tmp-{secrets.token_hex(4)}{target.suffix}"
        try:
            # 0o666 & ~umask, like an ordinary new file (mkstemp would give 0o600).
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
            break
        except FileExistsError:
            continue
    try:
        yield tmp
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    _fsync_directory(directory)


def _fsync_directory(directory: Path) -> None:
    """Make a rename in ``directory`` durable; best effort (not all systems allow it)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_write_text(path, text: str, *, encoding: str = "utf-8") -> Path:
    """Write a text file atomically (see :func:`atomic_path`).

    Parameters
    ----------
    path : str or os.PathLike, the file to create or replace.
    text : str, the whole content.
    encoding : str, text encoding.

    Returns
    -------
    pathlib.Path of the written file.
    """
    path = Path(path)
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding=encoding, newline="") as f:
            f.write(text)
    return path


# --------------------------------------------------------------------------
# EXR writing


def moment_layers(m1, m2) -> dict:
    """The ``layers`` argument that stores Mitsuba ``moment`` AOVs.

    Parameters
    ----------
    m1 : array (H, W, 3), per-pixel first moment (mean) in CIE XYZ.
    m2 : array (H, W, 3), per-pixel second moment in CIE XYZ.

    Returns
    -------
    dict ``{"nested": (m1, XYZ), "m2_nested": (m2, XYZ)}``: channels
    ``nested.X/Y/Z`` and ``m2_nested.X/Y/Z``, as Mitsuba names them.
    """
    return {MOMENT_M1_LAYER: (m1, XYZ), MOMENT_M2_LAYER: (m2, XYZ)}


def _default_channel_names(count: int) -> tuple:
    if count == 3:
        return ("R", "G", "B")
    if count == 4:
        return ("R", "G", "B", "A")
    return tuple(str(i) for i in range(count))


def _as_channel_dtype(path, what: str, array: np.ndarray) -> np.ndarray:
    """float16 and uint32 are kept (EXR HALF, UINT); any other real type becomes float32."""
    if array.dtype in (np.float16, np.float32, np.uint32):
        return array
    if array.dtype.kind not in "biuf":
        raise ImageIOError(path, f"{what} has dtype {array.dtype}; a real numeric array is needed")
    return array.astype(np.float32)


def _check_metadata(path, metadata: Mapping) -> dict:
    """Encode metadata as ``{"lc.<key>": json}``; refuse what would not read back equal."""
    attributes = {}
    for key, value in metadata.items():
        if not isinstance(key, str) or not key or any(ord(c) < 32 for c in key):
            raise ImageIOError(path, f"metadata key {key!r} must be a non-empty printable string")
        name = METADATA_PREFIX + key
        if len(name.encode()) > _MAX_ATTR_NAME:
            raise ImageIOError(path, f"metadata key {key!r} is too long for an EXR attribute name")
        value = _plain(path, key, value)
        attributes[name] = json.dumps(value, ensure_ascii=True, allow_nan=True)
    return attributes


def as_metadata(obj):
    """A copy of ``obj`` that :func:`write_exr` stores and reads back as itself:
    dataclasses as dicts, tuples as lists, numpy scalars as Python numbers,
    dict keys as str, anything else as its ``str``."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: as_metadata(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, Mapping):
        return {str(k): as_metadata(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [as_metadata(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    if obj is None or isinstance(obj, (str, bool, int, float)):
        return obj
    return str(obj)


def _plain(path, key: str, value):
    """``value`` as plain JSON types (numpy scalars unwrapped), or ImageIOError."""
    if isinstance(value, np.generic):
        value = value.item()
    if value is None or isinstance(value, (str, bool, int, float)):
        return value
    if isinstance(value, list):
        return [_plain(path, key, v) for v in value]
    if isinstance(value, dict):
        for k in value:
            if not isinstance(k, str):
                raise ImageIOError(path, f"metadata {key!r}: dict key {k!r} is not a str (JSON keys are)")
        return {k: _plain(path, key, v) for k, v in value.items()}
    raise ImageIOError(
        path,
        f"metadata {key!r}: {type(value).__name__} would not read back as itself; "
        "use str, int, float, bool, None, list or dict (a tuple as a list)",
    )


def _layer_channels(path, image_shape, layers: Mapping) -> tuple[dict, dict]:
    """Validate layers; return (full channel name -> 2-D array, layer -> channel names)."""
    height, width = image_shape
    channels: dict = {}
    layout: dict = {}
    for name, spec in layers.items():
        if not isinstance(name, str) or not name or "" in name.split("."):
            raise ImageIOError(path, f"layer name {name!r} must be a non-empty string without empty '.' parts")
        if isinstance(spec, tuple):
            if len(spec) != 2:
                raise ImageIOError(path, f"layer {name!r}: give an array or (array, channel names)")
            array, names = np.asarray(spec[0]), tuple(spec[1])
        else:
            array, names = np.asarray(spec), None
        if array.ndim == 2:
            if names:
                raise ImageIOError(path, f"layer {name!r} is (H, W): it is one channel named {name!r}, without channel names")
            planes = {name: array}
            names = ()
        elif array.ndim == 3:
            count = array.shape[2]
            names = _default_channel_names(count) if names is None else names
            if count < 1 or len(names) != count:
                raise ImageIOError(path, f"layer {name!r} has {count} channels but {len(names)} channel names {names!r}")
            for c in names:
                if not isinstance(c, str) or not c or "." in c:
                    raise ImageIOError(path, f"layer {name!r}: channel name {c!r} must be a non-empty str without '.'")
            if len(set(names)) != len(names):
                raise ImageIOError(path, f"layer {name!r}: channel names {names!r} repeat")
            planes = {f"{name}.{c}": array[:, :, i] for i, c in enumerate(names)}
        else:
            raise ImageIOError(path, f"layer {name!r} has shape {array.shape}; expected (H, W) or (H, W, C)")
        if array.shape[:2] != (height, width):
            raise ImageIOError(path, f"layer {name!r} is {array.shape[0]} x {array.shape[1]}, the image {height} x {width}")
        for full, plane in planes.items():
            if full in _RGB or full in channels:
                raise ImageIOError(path, f"layer {name!r}: channel {full!r} is already taken")
            channels[full] = np.ascontiguousarray(_as_channel_dtype(path, f"layer {name!r}", plane))
        layout[name] = list(names)
    return channels, layout


def _checksum(channels: Mapping[str, np.ndarray]) -> str:
    """SHA-256 over channel names, dtypes, shapes and pixel bytes, in sorted name order."""
    digest = hashlib.sha256()
    for name in sorted(channels):
        plane = np.ascontiguousarray(channels[name])
        digest.update(f"{name}\0{plane.dtype.str}\0{plane.shape}\0".encode())
        digest.update(memoryview(plane).cast("B"))
    return digest.hexdigest()


def _save_exr(header: dict, channels: dict, path: Path) -> None:
    """Encode and write one EXR file (the one place OpenEXR writes)."""
    import OpenEXR

    with OpenEXR.File(header, channels) as f:
        f.write(str(path))


def write_exr(path, image, *, layers: Mapping | None = None, metadata: Mapping | None = None) -> Path:
    """Write radiance, layers and metadata to an OpenEXR file, atomically.

    Parameters
    ----------
    path : str or os.PathLike, the ``.exr`` file to create or replace.
    image : array (H, W, 3), linear RGB radiance (Rec.709/sRGB primaries).
        Stored as float32 channels R, G, B; NaN and Inf are data and are kept.
    layers : mapping name -> array (H, W, C) or (H, W), or name -> (array
        (H, W, C), channel names); see the module docstring for the channel
        names. float16 and uint32 layers keep their type, others are float32.
    metadata : mapping str -> JSON-able value (str, int, float, bool, None,
        list, dict), e.g. scene, renderer, settings, spp, seed, versions.

    Returns
    -------
    pathlib.Path of the written file.

    Raises
    ------
    ImageIOError
        Wrong shape or dtype, clashing channel names, or metadata that would
        not read back equal. Nothing is written then.
    """
    path = Path(path)
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.shape[0] < 1 or image.shape[1] < 1:
        raise ImageIOError(path, f"image has shape {image.shape}; expected (H, W, 3) with H, W >= 1")
    if image.dtype.kind not in "biuf":
        raise ImageIOError(path, f"image has dtype {image.dtype}; a real numeric array is needed")
    image = image.astype(np.float32, copy=False)
    # OpenEXR reads a channel's memory as if it were C-contiguous: a strided
    # view such as image[..., 0] would be written scrambled, without an error.
    channels = {c: np.ascontiguousarray(image[:, :, i]) for i, c in enumerate(_RGB)}
    extra, layout = _layer_channels(path, image.shape[:2], layers or {})
    channels.update(extra)
    import OpenEXR

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    header.update(_check_metadata(path, metadata or {}))
    header[_LAYOUT_ATTR] = json.dumps(layout, ensure_ascii=True)
    header[_CHECKSUM_ATTR] = _checksum(channels)
    with atomic_path(path) as tmp:
        _save_exr(header, channels, tmp)
    return path


# --------------------------------------------------------------------------
# EXR reading


def _check_readable(path: Path, magic: bytes | None) -> int:
    """Size of ``path`` in bytes, or ImageIOError saying why it cannot be an image file."""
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
    if magic is not None and not head.startswith(magic):
        raise ImageIOError(path, f"not an OpenEXR file (starts with {head[:4]!r}, expected {magic!r})")
    return size


def _channel_order(names: Sequence[str]) -> list:
    """Order of a foreign layer's channels: RGBA, XYZ, numeric, else as in the file."""
    for canonical in (("R", "G", "B", "A"), XYZ):
        if set(names) <= set(canonical):
            return [c for c in canonical if c in names]
    if all(n.isdigit() for n in names):
        return sorted(names, key=int)
    return list(names)


def _group_layers(names: Sequence[str]) -> dict:
    """Layout of a file written without ``lc_layers``: split at the last '.'."""
    layout: dict = {}
    for full in names:
        if full in _RGB:
            continue
        layer, dot, channel = full.rpartition(".")
        if dot:
            layout.setdefault(layer, []).append(channel)
        else:
            layout[full] = []
    return {layer: _channel_order(chs) if chs else [] for layer, chs in layout.items()}


def read_exr(path) -> ExrImage:
    """Read an OpenEXR file written by :func:`write_exr` (or by Mitsuba).

    Parameters
    ----------
    path : str or os.PathLike, the ``.exr`` file.

    Returns
    -------
    ExrImage with ``image`` (H, W, 3) float32 linear RGB radiance, bit for
    bit as written, plus its layers, metadata and channel names.

    Raises
    ------
    ImageIOError
        The file is missing, empty, not an EXR, truncated or corrupt, has
        several parts, subsampled channels or no R, G, B channels, its
        pixels fail the stored checksum, or an ``lc.`` attribute is not JSON.
    """
    path = Path(path)
    size = _check_readable(path, _EXR_MAGIC)
    import OpenEXR

    try:
        # Everything is taken out inside the ``with``: File.__exit__ empties
        # its parts (headers, channel dicts) in place.
        with OpenEXR.File(str(path), separate_channels=True) as f:
            n_parts = len(f.parts)
            if n_parts == 1:
                part = f.parts[0]
                header = dict(part.header)
                height, width = part.height(), part.width()
                found = {name: c.pixels for name, c in part.channels.items()}
    except Exception as e:  # OpenEXR raises bare RuntimeError / ValueError
        raise ImageIOError(path, f"OpenEXR cannot read it (truncated or corrupt?): {e}") from e
    if n_parts == 0:
        # What OpenEXR 3.5 does with a file cut short inside the pixel data:
        # it prints a warning on stdout and returns a File without parts.
        raise ImageIOError(path, f"pixel data cannot be read: file truncated or corrupt ({size} bytes)")
    if n_parts > 1:
        raise ImageIOError(path, f"multi-part EXR ({n_parts} parts); one part expected")
    declared = [c.name for c in header.get("channels", [])]
    planes: dict = {}
    for c in header.get("channels", []):
        if c.xSampling != 1 or c.ySampling != 1:
            raise ImageIOError(path, f"channel {c.name!r} is subsampled; not supported")
        pixels = found.get(c.name)
        if pixels is None or pixels.shape != (height, width):
            raise ImageIOError(path, f"channel {c.name!r} cannot be read: file truncated or corrupt ({size} bytes)")
        planes[c.name] = pixels
    stored = header.get(_CHECKSUM_ATTR)
    if isinstance(stored, str) and _checksum(planes) != stored:
        raise ImageIOError(path, "pixel data do not match the checksum stored when it was written (file corrupt)")
    missing = [c for c in _RGB if c not in planes]
    if missing:
        raise ImageIOError(path, f"no {', '.join(missing)} channel(s); channels are {declared}")
    for c in _RGB:
        if planes[c].dtype.kind != "f":
            raise ImageIOError(path, f"channel {c!r} has dtype {planes[c].dtype}; float expected")
    image = np.stack([planes[c].astype(np.float32, copy=False) for c in _RGB], axis=-1)

    layout_json = header.get(_LAYOUT_ATTR)
    try:
        layout = json.loads(layout_json) if isinstance(layout_json, str) else _group_layers(declared)
    except json.JSONDecodeError as e:
        raise ImageIOError(path, f"attribute {_LAYOUT_ATTR!r} is not valid JSON: {e}") from e
    layers, layer_channels = {}, {}
    for name, names in layout.items():
        full = [f"{name}.{c}" for c in names] if names else [name]
        absent = [n for n in full if n not in planes]
        if absent:
            raise ImageIOError(path, f"layer {name!r}: channels {absent} are missing")
        layers[name] = np.stack([planes[n] for n in full], axis=-1) if names else planes[name]
        layer_channels[name] = tuple(names)

    metadata = {}
    for key, value in header.items():
        if isinstance(key, str) and key.startswith(METADATA_PREFIX) and isinstance(value, str):
            try:
                metadata[key[len(METADATA_PREFIX):]] = json.loads(value)
            except json.JSONDecodeError as e:
                raise ImageIOError(path, f"metadata attribute {key!r} is not valid JSON: {e}") from e
    return ExrImage(image=image, layers=layers, layer_channels=layer_channels, metadata=metadata, channels=declared)


# --------------------------------------------------------------------------
# PNG


def _save_png(pixels: np.ndarray, exposure: float, path: Path) -> None:
    """Encode and write one 8-bit RGB PNG (the one place Pillow writes)."""
    from PIL import Image, PngImagePlugin

    info = PngImagePlugin.PngInfo()
    info.add_text(_PNG_EXPOSURE_KEY, repr(float(exposure)))
    Image.fromarray(pixels).save(path, format="PNG", pnginfo=info)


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
        value; +-Inf clip to white / black like any other radiance).
    """
    path = Path(path)
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.shape[0] < 1 or image.shape[1] < 1:
        raise ImageIOError(path, f"image has shape {image.shape}; expected (H, W, 3) with H, W >= 1")
    if not math.isfinite(exposure):
        raise ImageIOError(path, f"exposure {exposure!r} is not finite")
    display = to_display(image, exposure=exposure)
    nan_pixels = int(np.isnan(display).any(axis=-1).sum())
    if nan_pixels:
        raise ImageIOError(path, f"{nan_pixels} pixel(s) are NaN and have no display value")
    pixels = np.rint(display * 255.0).astype(np.uint8)
    with atomic_path(path) as tmp:
        _save_png(pixels, exposure, tmp)
    return path


def _check_png_chunks(path: Path, data: bytes) -> None:
    """Walk the PNG chunks: each must fit, pass its CRC, and the last be IEND.

    Pillow decodes a PNG cut short after its image data (IEND gone) without
    a word; this walk catches truncation and corruption anywhere.
    """
    pos = len(_PNG_MAGIC)
    while pos + 8 <= len(data):
        length = int.from_bytes(data[pos:pos + 4], "big")
        kind = data[pos + 4:pos + 8]
        end = pos + 12 + length
        if end > len(data):
            raise ImageIOError(path, f"PNG truncated inside chunk {kind!r} ({len(data)} bytes)")
        if zlib.crc32(data[pos + 4:end - 4]) != int.from_bytes(data[end - 4:end], "big"):
            raise ImageIOError(path, f"PNG chunk {kind!r} fails its CRC (file corrupt)")
        if kind == b"IEND":
            return
        pos = end
    raise ImageIOError(path, f"PNG truncated: no IEND chunk ({len(data)} bytes)")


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
        Missing, empty, not a PNG, truncated or corrupt, or 16-bit.
    """
    path = Path(path)
    _check_readable(path, _PNG_MAGIC)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise ImageIOError(path, f"cannot be read: {e.strerror or e}") from e
    _check_png_chunks(path, data)
    from PIL import Image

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
    except Exception as e:  # Pillow raises OSError, SyntaxError, ValueError ...
        raise ImageIOError(path, f"cannot decode PNG (truncated or corrupt?): {e}") from e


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
        As :func:`read_png`, or the mask is not ``shape``.
    """
    pixels = read_png(path)
    if pixels.ndim == 2:
        mask = pixels != 0
    else:
        colour_channels = 1 if pixels.shape[2] in (1, 2) else 3
        mask = (pixels[:, :, :colour_channels] != 0).any(axis=-1)
    if shape is not None and mask.shape != tuple(shape):
        raise ImageIOError(path, f"mask is {mask.shape[0]} x {mask.shape[1]}, expected {shape[0]} x {shape[1]}")
    return mask
