"""OpenEXR files: radiance, layers, metadata, and a checksum over all of them.

Conventions
-----------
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
    OpenEXR has no checksum: a flipped byte in the pixel data or in a header
    attribute reads back as wrong pixels or a wrong value without any error.
    The attribute ``lc_digest`` holds a SHA-256 over everything
    :func:`read_exr` returns: every channel (name, type, shape, bytes), the
    ``lc_layers`` layout and every ``lc.<key>`` metadata attribute (name and
    value). :func:`read_exr` checks it and says in ``ExrImage.verified``
    what was checked: ``"all"``; ``"pixels"`` for files of earlier versions,
    whose ``lc_sha256`` covers the channels only; None for files of other
    tools.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import OpenEXR

from compare.io.atomic import atomic_path
from compare.io.errors import ImageIOError, check_readable, check_rgb_image, save_as

__all__ = [
    "ExrImage",
    "XYZ",
    "MOMENT_M1_LAYER",
    "MOMENT_M2_LAYER",
    "METADATA_PREFIX",
    "moment_layers",
    "batch_layers",
    "BATCH_LAYER_PREFIX",
    "encode_exr",
    "write_exr",
    "read_exr",
    "read_exr_metadata",
]

#: Channel names of a CIE XYZ layer.
XYZ = ("X", "Y", "Z")
#: Layer names of Mitsuba's ``moment`` integrator (first and second moment, XYZ).
MOMENT_M1_LAYER = "nested"
MOMENT_M2_LAYER = "m2_nested"
#: Layer names ``batch0``, ``batch1``, ...: the XYZ means of a render's batches.
BATCH_LAYER_PREFIX = "batch"

METADATA_PREFIX = "lc."
_LAYOUT_ATTR = "lc_layers"
_DIGEST_ATTR = "lc_digest"  # channels + layout + metadata (this version)
_CHECKSUM_ATTR = "lc_sha256"  # channels only (files of earlier versions)
_DIGEST_VERSION = b"lc_digest 1\0"
_RGB = ("R", "G", "B")
_MAX_ATTR_NAME = 255  # OpenEXR's limit on attribute names (bytes)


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
    verified : what the stored checksum covered and matched: ``"all"``
        (pixels, layers and metadata), ``"pixels"`` (an older file's
        channel checksum) or None (no checksum: a file of another tool).
    """

    image: np.ndarray
    layers: dict
    layer_channels: dict
    metadata: dict
    channels: list
    verified: str | None = None

    def layers_for_write(self) -> dict:
        """The ``layers`` argument of :func:`write_exr` that rewrites these layers."""
        return {
            name: (array, self.layer_channels[name]) if array.ndim == 3 else array
            for name, array in self.layers.items()
        }


# --------------------------------------------------------------------------
# EXR writing


def moment_layers(m1, m2, batches=None) -> dict:
    """The ``layers`` argument that stores Mitsuba ``moment`` AOVs.

    Parameters
    ----------
    m1 : array (H, W, 3), per-pixel first moment (mean) in CIE XYZ.
    m2 : array (H, W, 3), per-pixel second moment in CIE XYZ.
    batches : array (B, H, W, 3) or None, per-pixel CIE XYZ means of the
        render's B batches (:mod:`compare.render.batches`).

    Returns
    -------
    dict ``{"nested": (m1, XYZ), "m2_nested": (m2, XYZ)}``: channels
    ``nested.X/Y/Z`` and ``m2_nested.X/Y/Z``, as Mitsuba names them; with
    ``batches``, also ``batch<b>.X/Y/Z`` for b = 0 .. B - 1
    (:func:`batch_layers` reads them back).
    """
    out = {MOMENT_M1_LAYER: (m1, XYZ), MOMENT_M2_LAYER: (m2, XYZ)}
    if batches is not None:
        for b in range(len(batches)):
            out[f"{BATCH_LAYER_PREFIX}{b}"] = (batches[b], XYZ)
    return out


def batch_layers(layers: dict):
    """(B, H, W, 3) of the ``batch<b>`` layers of a read EXR's ``layers``
    (:func:`moment_layers`), or None when it has none; the batches must be
    numbered 0 .. B - 1 (ValueError otherwise: a damaged or foreign file)."""
    found = sorted(
        int(name[len(BATCH_LAYER_PREFIX) :])
        for name in layers
        if name.startswith(BATCH_LAYER_PREFIX) and name[len(BATCH_LAYER_PREFIX) :].isdigit()
    )
    if not found:
        return None
    if found != list(range(len(found))):
        raise ValueError(f"batch layers numbered {found}, expected 0 .. {len(found) - 1}")
    return np.stack([layers[f"{BATCH_LAYER_PREFIX}{b}"] for b in found])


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
                raise ImageIOError(
                    path, f"metadata {key!r}: dict key {k!r} is not a str (JSON keys are)"
                )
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
            raise ImageIOError(
                path, f"layer name {name!r} must be a non-empty string without empty '.' parts"
            )
        if isinstance(spec, tuple):
            if len(spec) != 2:
                raise ImageIOError(path, f"layer {name!r}: give an array or (array, channel names)")
            array, names = np.asarray(spec[0]), tuple(spec[1])
        else:
            array, names = np.asarray(spec), None
        if array.ndim == 2:
            if names:
                raise ImageIOError(
                    path,
                    f"layer {name!r} is (H, W): it is one channel named {name!r}, without channel names",
                )
            planes = {name: array}
            names = ()
        elif array.ndim == 3:
            count = array.shape[2]
            names = _default_channel_names(count) if names is None else names
            if count < 1 or len(names) != count:
                raise ImageIOError(
                    path,
                    f"layer {name!r} has {count} channels but {len(names)} channel names {names!r}",
                )
            for c in names:
                if not isinstance(c, str) or not c or "." in c:
                    raise ImageIOError(
                        path,
                        f"layer {name!r}: channel name {c!r} must be a non-empty str without '.'",
                    )
            if len(set(names)) != len(names):
                raise ImageIOError(path, f"layer {name!r}: channel names {names!r} repeat")
            planes = {f"{name}.{c}": array[:, :, i] for i, c in enumerate(names)}
        else:
            raise ImageIOError(
                path, f"layer {name!r} has shape {array.shape}; expected (H, W) or (H, W, C)"
            )
        if array.shape[:2] != (height, width):
            raise ImageIOError(
                path,
                f"layer {name!r} is {array.shape[0]} x {array.shape[1]}, the image {height} x {width}",
            )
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


def _digested_attributes(header: Mapping) -> list[tuple[str, str]]:
    """The header attributes that :func:`read_exr` reads back: layout and ``lc.<key>`` strings."""
    return sorted(
        (k, v)
        for k, v in header.items()
        if isinstance(k, str)
        and isinstance(v, str)
        and (k.startswith(METADATA_PREFIX) or k == _LAYOUT_ATTR)
    )


def _digest(channels: Mapping[str, np.ndarray], header: Mapping) -> str:
    """SHA-256 over the channels (:func:`_checksum`) and the attributes read back."""
    digest = hashlib.sha256(_DIGEST_VERSION)
    digest.update(_checksum(channels).encode())
    for name, value in _digested_attributes(header):
        for text in (name, value):
            data = text.encode("utf-8", "surrogatepass")
            digest.update(f"{len(data)}:".encode())
            digest.update(data)
    return digest.hexdigest()


def _save_exr(header: dict, channels: dict, path: Path) -> None:
    """Encode and write one EXR file (the one place OpenEXR writes)."""
    with OpenEXR.File(header, channels) as f:
        f.write(str(path))


def save_encoded(encoded: tuple[dict, dict], tmp: Path, target: Path) -> None:
    """Write what :func:`encode_exr` returned to ``tmp``; an I/O failure is an
    ImageIOError naming ``target`` (the user's path, not the temporary one)."""
    header, channels = encoded
    save_as(lambda path: _save_exr(header, channels, path), tmp, target)


def encode_exr(
    path, image, *, layers: Mapping | None = None, metadata: Mapping | None = None
) -> tuple[dict, dict]:
    """Check and encode what :func:`write_exr` writes: (header, channels).

    Raises ImageIOError (naming ``path``) for what :func:`write_exr` refuses;
    nothing is written.
    """
    path = Path(path)
    image = check_rgb_image(path, image)
    if image.dtype.kind not in "biuf":
        raise ImageIOError(path, f"image has dtype {image.dtype}; a real numeric array is needed")
    image = image.astype(np.float32, copy=False)
    # OpenEXR reads a channel's memory as if it were C-contiguous: a strided
    # view such as image[..., 0] would be written scrambled, without an error.
    channels = {c: np.ascontiguousarray(image[:, :, i]) for i, c in enumerate(_RGB)}
    extra, layout = _layer_channels(path, image.shape[:2], layers or {})
    channels.update(extra)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    header.update(_check_metadata(path, metadata or {}))
    header[_LAYOUT_ATTR] = json.dumps(layout, ensure_ascii=True)
    header[_DIGEST_ATTR] = _digest(channels, header)
    return header, channels


def write_exr(
    path, image, *, layers: Mapping | None = None, metadata: Mapping | None = None
) -> Path:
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
        not read back equal (nothing is written then); or the file cannot be
        written (the message names ``path``, which is left as it was).
    """
    path = Path(path)
    encoded = encode_exr(path, image, layers=layers, metadata=metadata)
    with atomic_path(path) as tmp:
        save_encoded(encoded, tmp, path)
    return path


# --------------------------------------------------------------------------
# EXR reading


@contextlib.contextmanager
def _warnings_to_stderr():
    """OpenEXR's Python binding prints its warnings ("Warning: Exception raised
    reading pixel data ...") through Python's ``sys.stdout`` (pybind11's
    ``print``): send them to stderr, so that stdout keeps only a program's
    own output (``--json`` stays JSON)."""
    with contextlib.redirect_stdout(sys.stderr):
        yield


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


def _decode_metadata(path: Path, header: Mapping) -> dict:
    metadata = {}
    for key, value in header.items():
        if isinstance(key, str) and key.startswith(METADATA_PREFIX) and isinstance(value, str):
            try:
                metadata[key[len(METADATA_PREFIX) :]] = json.loads(value)
            except json.JSONDecodeError as e:
                raise ImageIOError(
                    path, f"metadata attribute {key!r} is not valid JSON: {e}"
                ) from e
    return metadata


def read_exr_metadata(path) -> dict:
    """The ``lc.<key>`` metadata of an EXR file, from its header alone (no
    pixels are read, nothing is verified: for recognising files, not for data).

    Raises ImageIOError when the file is not an EXR or its header cannot be read.
    """
    path = Path(path)
    check_readable(path, "OpenEXR")
    try:
        with _warnings_to_stderr(), OpenEXR.File(str(path), header_only=True) as f:
            headers = [dict(part.header) for part in f.parts]
    except Exception as e:  # OpenEXR raises bare RuntimeError / ValueError
        raise ImageIOError(
            path, f"OpenEXR cannot read its header (truncated or corrupt?): {e}"
        ) from e
    if len(headers) != 1:
        raise ImageIOError(path, f"{len(headers)} parts; one part expected")
    return _decode_metadata(path, headers[0])


def read_exr(path) -> ExrImage:
    """Read an OpenEXR file written by :func:`write_exr` (or by Mitsuba).

    Parameters
    ----------
    path : str or os.PathLike, the ``.exr`` file.

    Returns
    -------
    ExrImage with ``image`` (H, W, 3) float32 linear RGB radiance, bit for
    bit as written, plus its layers, metadata and channel names, and
    ``verified`` (what the stored checksum covered).

    Raises
    ------
    ImageIOError
        The file is missing, empty, not an EXR, truncated or corrupt, has
        several parts, subsampled channels or no R, G, B channels, its
        pixels, layers or metadata fail the stored checksum, or an ``lc.``
        attribute is not JSON.

    Notes
    -----
    OpenEXR 3.5 prints a warning on ``sys.stdout`` for a file cut short in
    its pixel data; it is sent to stderr here, so stdout holds only what the
    program itself prints.
    """
    path = Path(path)
    size = check_readable(path, "OpenEXR")
    try:
        # Everything is taken out inside the ``with``: File.__exit__ empties
        # its parts (headers, channel dicts) in place.
        with _warnings_to_stderr(), OpenEXR.File(str(path), separate_channels=True) as f:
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
        # it prints a warning (sent to stderr above) and returns a File without parts.
        raise ImageIOError(
            path, f"pixel data cannot be read: file truncated or corrupt ({size} bytes)"
        )
    if n_parts > 1:
        raise ImageIOError(path, f"multi-part EXR ({n_parts} parts); one part expected")
    declared = [c.name for c in header.get("channels", [])]
    planes: dict = {}
    for c in header.get("channels", []):
        if c.xSampling != 1 or c.ySampling != 1:
            raise ImageIOError(path, f"channel {c.name!r} is subsampled; not supported")
        pixels = found.get(c.name)
        if pixels is None or pixels.shape != (height, width):
            raise ImageIOError(
                path, f"channel {c.name!r} cannot be read: file truncated or corrupt ({size} bytes)"
            )
        planes[c.name] = pixels
    verified = None
    if isinstance(header.get(_DIGEST_ATTR), str):
        if _digest(planes, header) != header[_DIGEST_ATTR]:
            raise ImageIOError(
                path,
                "pixels, layers or metadata do not match the checksum stored "
                "when it was written (file corrupt)",
            )
        verified = "all"
    elif isinstance(header.get(_CHECKSUM_ATTR), str):
        if _checksum(planes) != header[_CHECKSUM_ATTR]:
            raise ImageIOError(
                path,
                "pixel data do not match the checksum stored when it was written (file corrupt)",
            )
        verified = "pixels"
    missing = [c for c in _RGB if c not in planes]
    if missing:
        raise ImageIOError(path, f"no {', '.join(missing)} channel(s); channels are {declared}")
    for c in _RGB:
        if planes[c].dtype.kind != "f":
            raise ImageIOError(path, f"channel {c!r} has dtype {planes[c].dtype}; float expected")
    image = np.stack([planes[c].astype(np.float32, copy=False) for c in _RGB], axis=-1)

    layout_json = header.get(_LAYOUT_ATTR)
    try:
        layout = (
            json.loads(layout_json) if isinstance(layout_json, str) else _group_layers(declared)
        )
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

    metadata = _decode_metadata(path, header)
    return ExrImage(
        image=image,
        layers=layers,
        layer_channels=layer_channels,
        metadata=metadata,
        channels=declared,
        verified=verified,
    )
