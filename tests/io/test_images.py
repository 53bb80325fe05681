"""compare.io.images: bit-exact EXR round trips, PNG through to_display, atomic writes, clear errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PIL import Image

from compare.io import exr as exr_module
from compare.io import images as imageio
from compare.io import png as png_module
from compare.io.display import to_display
from compare.io.images import ImageIOError, read_exr, read_mask, read_png, write_exr, write_png

H, W = 13, 17


def awkward_float32(rng, shape) -> np.ndarray:
    """Random bit patterns (every float class) plus the special values spelled out."""
    bits = rng.integers(0, 2**32, size=shape, dtype=np.uint64).astype(np.uint32)
    values = bits.view(np.float32).copy()
    flat = values.reshape(-1)
    special = np.array(
        [
            0x00000001,  # smallest positive denormal
            0x807FFFFF,  # largest negative denormal
            0x7F800000,  # +Inf
            0xFF800000,  # -Inf
            0x7FC00000,  # quiet NaN
            0x7FA5A5A5,  # NaN with a payload
            0xFFC00001,  # negative NaN with a payload
            0x80000000,  # -0.0
            0xC2F60000,  # -123.0
        ],
        dtype=np.uint32,
    ).view(np.float32)
    flat[: special.size] = special
    return values


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return (
        a.dtype == b.dtype
        and a.shape == b.shape
        and np.array_equal(a.view(np.uint32), b.view(np.uint32))
    )


def leftovers(directory) -> list:
    return sorted(p.name for p in directory.iterdir() if ".tmp-" in p.name)


# ---------------------------------------------------------------- EXR round trips


def test01_exr_round_trip_is_bit_exact(tmp_path):
    rng = np.random.default_rng(1)
    image = awkward_float32(rng, (H, W, 3))
    path = write_exr(tmp_path / "a.exr", image)
    back = read_exr(path)
    assert same_bits(back.image, image)
    assert back.channels[:3] == ["B", "G", "R"]  # EXR sorts channels by name
    assert back.layers == {} and back.metadata == {}


def test02_strided_and_float64_input(tmp_path):
    # A channel taken as image[..., i] is a strided view; OpenEXR would write
    # it scrambled if write_exr passed it through.
    rng = np.random.default_rng(2)
    big = rng.standard_normal((H, 2 * W, 4))
    image = big[:, ::2, 1:]
    back = read_exr(write_exr(tmp_path / "s.exr", image))
    assert same_bits(back.image, image.astype(np.float32))


def test03_metadata_round_trip(tmp_path):
    metadata = {
        "scene": "cornell-box ünïcode",
        "renderer": "mitsuba",
        "spp": 1024,
        "seed": 2**40 + 3,
        "exposure": 0.1,  # not a float32: all 64 bits must survive
        "tiny": 5e-324,
        "inf": math.inf,
        "flag": True,
        "nothing": None,
        "settings": {
            "integrator": {"type": "path", "max_depth": 8},
            "resolution": [512, 384],
            "rr": 0.95,
        },
        "versions": {"mitsuba": "3.9.1", "drjit": "1.5.0"},
        "numpy_int": np.int64(7),
    }
    back = read_exr(write_exr(tmp_path / "m.exr", np.zeros((2, 3, 3)), metadata=metadata)).metadata
    assert back == metadata
    assert (
        type(back["spp"]) is int and type(back["exposure"]) is float and type(back["flag"]) is bool
    )
    nan = read_exr(
        write_exr(tmp_path / "n.exr", np.zeros((2, 3, 3)), metadata={"x": math.nan})
    ).metadata
    assert math.isnan(nan["x"])


@pytest.mark.parametrize(
    "bad",
    [{"t": (1, 2)}, {"a": {1: "int key"}}, {"o": object()}, {"": 1}, {"k" * 300: 1}],
    ids=["tuple", "int-dict-key", "object", "empty-key", "long-key"],
)
def test04_metadata_that_would_not_read_back_equal_is_refused(tmp_path, bad):
    with pytest.raises(ImageIOError):
        write_exr(tmp_path / "bad.exr", np.zeros((2, 2, 3)), metadata=bad)
    assert not (tmp_path / "bad.exr").exists()


def test05_layers_round_trip(tmp_path):
    rng = np.random.default_rng(5)
    layers = {
        "albedo": rng.random((H, W, 3)).astype(np.float32),  # R, G, B
        "rgba": rng.random((H, W, 4)).astype(np.float32),  # R, G, B, A
        "many": awkward_float32(rng, (H, W, 12)),  # 0 .. 11, numeric not lexicographic order
        "moment.m1": (rng.random((H, W, 3)).astype(np.float32), imageio.XYZ),
        "depth": rng.random((H, W)).astype(np.float32),  # one channel called "depth"
        "half": rng.random((H, W, 1)).astype(np.float16),
        "shape_id": rng.integers(0, 2**32, (H, W), dtype=np.uint64).astype(np.uint32),
        "named": (rng.random((H, W, 2)), ("u", "v")),  # float64 -> float32
    }
    back = read_exr(write_exr(tmp_path / "l.exr", np.ones((H, W, 3)), layers=layers))
    assert back.layer_channels == {
        "albedo": ("R", "G", "B"),
        "rgba": ("R", "G", "B", "A"),
        "many": tuple(str(i) for i in range(12)),
        "moment.m1": ("X", "Y", "Z"),
        "depth": (),
        "half": ("0",),
        "shape_id": (),
        "named": ("u", "v"),
    }
    assert (
        "moment.m1.X" in back.channels and "depth" in back.channels and "many.10" in back.channels
    )
    for name, spec in layers.items():
        written = np.asarray(spec[0] if isinstance(spec, tuple) else spec)
        expected = written.astype(np.float32) if written.dtype == np.float64 else written
        assert back.layers[name].dtype == expected.dtype, name
        assert np.array_equal(back.layers[name].view(np.uint8), expected.view(np.uint8)), name
    again = read_exr(write_exr(tmp_path / "l2.exr", back.image, layers=back.layers_for_write()))
    assert again.layer_channels == back.layer_channels


def test06_mitsuba_moment_convention(tmp_path):
    import OpenEXR

    rng = np.random.default_rng(6)
    m1 = rng.random((H, W, 3)).astype(np.float32)
    m2 = (m1**2 + rng.random((H, W, 3))).astype(np.float32)
    back = read_exr(
        write_exr(
            tmp_path / "mom.exr", m1, layers=imageio.moment_layers(m1, m2), metadata={"spp": 64}
        )
    )
    assert {"nested.X", "nested.Y", "nested.Z", "m2_nested.X", "m2_nested.Y", "m2_nested.Z"} <= set(
        back.channels
    )
    assert same_bits(back.layers[imageio.MOMENT_M1_LAYER], m1)
    assert same_bits(back.layers[imageio.MOMENT_M2_LAYER], m2)
    # A file as Mitsuba writes it (no lc_ attributes): layers found by name.
    channels = {c: np.ascontiguousarray(m1[:, :, i]) for i, c in enumerate("RGB")}
    channels.update({f"nested.{c}": np.ascontiguousarray(m1[:, :, i]) for i, c in enumerate("XYZ")})
    channels.update(
        {f"m2_nested.{c}": np.ascontiguousarray(m2[:, :, i]) for i, c in enumerate("XYZ")}
    )
    channels["A"] = np.ones((H, W), np.float32)
    OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION}, channels).write(
        str(tmp_path / "mitsuba.exr")
    )
    foreign = read_exr(tmp_path / "mitsuba.exr")
    assert foreign.layer_channels == {"A": (), "m2_nested": imageio.XYZ, "nested": imageio.XYZ}
    assert same_bits(foreign.layers["nested"], m1) and same_bits(foreign.layers["m2_nested"], m2)
    assert foreign.metadata == {}


@pytest.mark.parametrize(
    "image, layers",
    [
        (np.zeros((4, 5)), None),
        (np.zeros((4, 5, 4)), None),
        (np.zeros((0, 5, 3)), None),
        (np.zeros((4, 5, 3), complex), None),
        (np.zeros((4, 5, 3)), {"a": np.zeros((4, 6, 3))}),
        (np.zeros((4, 5, 3)), {"a": (np.zeros((4, 5, 3)), ("X", "Y"))}),
        (np.zeros((4, 5, 3)), {"a": (np.zeros((4, 5, 2)), ("X", "X"))}),
        (np.zeros((4, 5, 3)), {"R": np.zeros((4, 5))}),
        (np.zeros((4, 5, 3)), {"a": np.zeros((4, 5, 3)), "a.R": np.zeros((4, 5))}),
        (np.zeros((4, 5, 3)), {"a..b": np.zeros((4, 5))}),
    ],
    ids=[
        "2d",
        "4ch",
        "empty",
        "complex",
        "layer-size",
        "name-count",
        "name-repeat",
        "clash-rgb",
        "clash-layer",
        "bad-name",
    ],
)
def test07_wrong_shapes_and_names_raise(tmp_path, image, layers):
    with pytest.raises(ImageIOError, match="w.exr"):
        write_exr(tmp_path / "w.exr", image, layers=layers)
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------- EXR read errors


def test08_truncated_exr_raises_with_path(tmp_path):
    rng = np.random.default_rng(8)
    good = write_exr(
        tmp_path / "good.exr",
        rng.standard_normal((64, 48, 3)),
        layers={"n": rng.random((64, 48, 3))},
    )
    data = good.read_bytes()
    for cut in [8, 100, len(data) // 2, len(data) - 10, len(data) - 1]:
        bad = tmp_path / f"cut{cut}.exr"
        bad.write_bytes(data[:cut])
        with pytest.raises(ImageIOError, match=str(bad)):
            read_exr(bad)


def test09_corrupt_pixels_fail_the_checksum(tmp_path):
    # OpenEXR itself reads a flipped byte in a ZIP chunk as wrong pixels, silently.
    good = write_exr(tmp_path / "good.exr", np.random.default_rng(9).standard_normal((64, 48, 3)))
    data = bytearray(good.read_bytes())
    data[len(data) // 2] ^= 0xFF
    bad = tmp_path / "flipped.exr"
    bad.write_bytes(bytes(data))
    with pytest.raises(ImageIOError, match="flipped.exr"):
        read_exr(bad)


def test10_missing_empty_and_non_exr(tmp_path):
    with pytest.raises(ImageIOError, match="no such file"):
        read_exr(tmp_path / "missing.exr")
    (tmp_path / "empty.exr").write_bytes(b"")
    with pytest.raises(ImageIOError, match="empty"):
        read_exr(tmp_path / "empty.exr")
    (tmp_path / "text.exr").write_text("not an image at all")
    with pytest.raises(ImageIOError, match="not an OpenEXR file"):
        read_exr(tmp_path / "text.exr")
    with pytest.raises(ImageIOError, match="directory"):
        read_exr(tmp_path)
    assert issubclass(ImageIOError, ValueError)


# ---------------------------------------------------------------- PNG


def test11_png_is_to_display_times_255_rounded(tmp_path):
    rng = np.random.default_rng(11)
    radiance = rng.uniform(-0.2, 1.5, (H, W, 3))
    radiance[0, 0] = [np.inf, -np.inf, 0.5]
    for exposure in [0.0, -1.5, 2.0]:
        path = write_png(tmp_path / f"e{exposure}.png", radiance, exposure=exposure)
        expected = np.rint(to_display(radiance, exposure=exposure) * 255).astype(np.uint8)
        assert np.array_equal(read_png(path), expected)
        with Image.open(path) as im:
            assert float(im.text["lc.exposure"]) == exposure


def test12_png_refuses_nan_and_wrong_shapes(tmp_path):
    image = np.zeros((4, 5, 3))
    image[1, 2, 0] = np.nan
    with pytest.raises(ImageIOError, match="NaN"):
        write_png(tmp_path / "nan.png", image)
    with pytest.raises(ImageIOError, match="shape"):
        write_png(tmp_path / "flat.png", np.zeros((4, 5)))
    assert list(tmp_path.iterdir()) == []


def test13_read_mask_and_png_errors(tmp_path):
    grey = np.zeros((6, 7), np.uint8)
    grey[2:4, 3:6] = 1
    Image.fromarray(grey).save(tmp_path / "grey.png")
    assert np.array_equal(read_mask(tmp_path / "grey.png", shape=(6, 7)), grey != 0)
    rgba = np.zeros((6, 7, 4), np.uint8)
    rgba[..., 3] = 255  # opaque everywhere: alpha does not make a pixel inside
    rgba[1, 1, 2] = 9
    Image.fromarray(rgba).save(tmp_path / "rgba.png")
    mask = read_mask(tmp_path / "rgba.png")
    assert mask.dtype == bool and mask.sum() == 1 and mask[1, 1]
    with pytest.raises(ImageIOError, match="expected 7 x 6"):
        read_mask(tmp_path / "grey.png", shape=(7, 6))
    data = (tmp_path / "grey.png").read_bytes()
    # len - 20 is inside IDAT (Pillow's load() alone accepts it); len - 12 cuts IEND.
    # A cut inside IEND's CRC (len - 1) leaves every pixel intact; Pillow's
    # verify() accepts it, and so do we.
    for cut in [10, 30, len(data) - 20, len(data) - 12]:
        (tmp_path / "cut.png").write_bytes(data[:cut])
        with pytest.raises(ImageIOError, match="cut.png"):
            read_png(tmp_path / "cut.png")
    for pos in range(8, len(data) - 12):  # every byte before IEND is checked (CRC or structure)
        flipped = bytearray(data)
        flipped[pos] ^= 0x01
        (tmp_path / "flip.png").write_bytes(bytes(flipped))
        with pytest.raises(ImageIOError, match="flip.png: PNG .*(corrupt|decoded)"):
            read_png(tmp_path / "flip.png")
    Image.fromarray(np.zeros((3, 3), np.uint16) + 300).save(tmp_path / "deep.png")
    with pytest.raises(ImageIOError, match="8-bit"):
        read_png(tmp_path / "deep.png")


def test13b_a_bad_png_mask_is_not_called_an_exr(tmp_path):
    """Issue 10 class 9: a mask that is not a PNG was "not an OpenEXR file"."""
    exr = write_exr(tmp_path / "x.exr", np.zeros((2, 2, 3)))
    with pytest.raises(ImageIOError) as info:
        read_mask(exr)
    assert "not a PNG file (it is an OpenEXR file" in str(info.value)
    (tmp_path / "junk.png").write_bytes(b"GIF89a not a png at all")
    with pytest.raises(ImageIOError) as info:
        read_mask(tmp_path / "junk.png")
    assert "junk.png: not a PNG file (starts with b'GIF89a" in str(info.value)
    assert "OpenEXR" not in str(info.value)
    with pytest.raises(ImageIOError, match="not an OpenEXR file .it is a PNG file"):
        read_exr(write_png(tmp_path / "y.png", np.zeros((2, 2, 3))))


# ---------------------------------------------------------------- atomic writes


def half_then(exc):
    """A stand-in writer that leaves half a file behind, then raises ``exc``."""

    def writer(*args):
        target = args[-1]
        target.write_bytes(b"partial")
        raise exc

    return writer


@pytest.mark.parametrize(
    "exc", [KeyboardInterrupt(), RuntimeError("disk on fire")], ids=["ctrl-c", "error"]
)
def test14_interrupted_exr_and_png_writes_leave_nothing(tmp_path, monkeypatch, exc):
    old = write_exr(tmp_path / "old.exr", np.full((2, 2, 3), 7.0))
    old_bytes = old.read_bytes()
    old_png = write_png(tmp_path / "old.png", np.full((2, 2, 3), 0.5))
    old_png_bytes = old_png.read_bytes()
    monkeypatch.setattr(exr_module, "_save_exr", half_then(exc))
    monkeypatch.setattr(png_module, "_save_png", half_then(exc))
    # Ctrl-C goes through as itself; an I/O error is an ImageIOError naming the
    # target, never the temporary file it happened in.
    expected = KeyboardInterrupt if isinstance(exc, KeyboardInterrupt) else ImageIOError
    for writer, name in [
        (write_exr, "new.exr"),
        (write_exr, "old.exr"),
        (write_png, "new.png"),
        (write_png, "old.png"),
    ]:
        with pytest.raises(expected) as info:
            writer(tmp_path / name, np.zeros((2, 2, 3)))
        if expected is ImageIOError:
            assert str(info.value).startswith(f"{tmp_path / name}: cannot be written: disk on fire")
            assert ".tmp-" not in str(info.value)
    assert not (tmp_path / "new.exr").exists() and not (tmp_path / "new.png").exists()
    assert old.read_bytes() == old_bytes and old_png.read_bytes() == old_png_bytes
    assert leftovers(tmp_path) == []
    monkeypatch.undo()
    assert same_bits(read_exr(old).image, np.full((2, 2, 3), 7.0, np.float32))


def test15_atomic_path_and_text(tmp_path):
    target = tmp_path / "report.html"
    with pytest.raises(KeyboardInterrupt):
        with imageio.atomic_path(target) as tmp:
            assert (
                tmp.parent == tmp_path
                and tmp.name.startswith(".report.tmp-")
                and tmp.suffix == ".html"
            )
            tmp.write_text("half")
            raise KeyboardInterrupt
    assert not target.exists() and leftovers(tmp_path) == []
    imageio.atomic_write_text(target, "first\n")
    with pytest.raises(ValueError):
        with imageio.atomic_path(target) as tmp:
            tmp.write_text("second")
            raise ValueError("boom")
    assert target.read_text() == "first\n" and leftovers(tmp_path) == []
    assert imageio.atomic_write_text(target, "ünï\r\n") == target
    assert target.read_bytes() == "ünï\r\n".encode() and leftovers(tmp_path) == []
    with pytest.raises(FileNotFoundError, match="does not exist"):
        imageio.atomic_write_text(tmp_path / "no" / "dir.txt", "x")
