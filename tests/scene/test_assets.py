"""The PLY reader that guards Mitsuba's PLY loader, and the mesh checks'
agreement with Mitsuba's own buffers."""

import struct

import numpy as np
import pytest

from compare.scene.assets import PlyError, mesh_problems, read_ply

_HEAD = (
    "ply\nformat {fmt} 1.0\n{extra}element vertex {nv}\nproperty float x\nproperty float y\n"
    "property float z\nproperty float nx\nproperty float ny\nproperty float nz\n"
    "element face {nf}\nproperty list uchar uint vertex_indices\nend_header\n"
)
_VERTS = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
_FACES = [(0, 1, 2), (0, 2, 3)]


def _binary(order, faces, extra=b"", extra_head=""):
    head = _HEAD.format(
        fmt="binary_little_endian" if order == "<" else "binary_big_endian",
        extra=extra_head,
        nv=len(_VERTS),
        nf=len(faces),
    ).encode()
    body = b"".join(struct.pack(order + "6f", *v, 0, 0, 1) for v in _VERTS)
    body += b"".join(struct.pack(f"{order}B{len(f)}I", len(f), *f) for f in faces)
    return head + extra + body


@pytest.mark.parametrize("order", ["<", ">"])
@pytest.mark.parametrize(
    "faces, triangles", [(_FACES, 2), ([(0, 1, 2, 3)], 2), ([(0, 1, 2, 3), (0, 1, 2)], 3)]
)
def test01_binary(order, faces, triangles):
    positions, normals, indices, count = read_ply(_binary(order, faces))
    np.testing.assert_array_equal(positions, _VERTS)
    np.testing.assert_array_equal(normals, [(0, 0, 1)] * 4)
    assert indices.tolist() == [i for f in faces for i in f] and count == triangles


@pytest.mark.parametrize("faces, triangles", [(_FACES, 2), ([(0, 1, 2, 3), (0, 1, 2)], 3)])
def test02_ascii_with_an_element_before_the_vertices(faces, triangles):
    head = _HEAD.format(
        fmt="ascii",
        extra="comment made here\nelement camera 1\nproperty float k\n",
        nv=len(_VERTS),
        nf=len(faces),
    )
    rows = ["7.5"] + [" ".join(map(str, v)) + " 0 0 1" for v in _VERTS]
    rows += [" ".join(map(str, (len(f),) + f)) for f in faces]
    positions, _, indices, count = read_ply((head + "\n".join(rows) + "\n").encode())
    np.testing.assert_array_equal(positions, _VERTS)
    assert indices.tolist() == [i for f in faces for i in f] and count == triangles


@pytest.mark.parametrize(
    "data, expected",
    [
        (b"OFF\n", "not a PLY file"),
        (b"ply\nformat ascii 1.0\nelement vertex 3\n", "no 'end_header' line"),
        (b"ply\nformat ascii 1.0\nelement vertex 3\nproperty quad x\nend_header\n", "is not valid"),
        (b"ply\nformat ascii 2.0\nbogus\nend_header\n", "is not valid"),
        (_binary("<", _FACES)[:-3], "it ends before the data"),
        (
            _HEAD.format(fmt="ascii", extra="", nv=4, nf=0).encode()
            + b"0 0 0 0 0 1\n" * 3
            + b"0 0 0 0 0 x\n",
            "not a number",
        ),
        (_HEAD.format(fmt="ascii", extra="", nv=10**12, nf=0).encode(), "it ends before the data"),
        (
            _binary("<", _FACES).replace(b"element face 2", b"element face 999999999"),
            "it ends before the data",
        ),
    ],
)
def test03_unreadable(data, expected):
    with pytest.raises(PlyError, match=expected):
        read_ply(data)


def test04_checks_agree_with_mitsubas_buffers(tmp_path):
    """A valid PLY passes both the reader and Mitsuba's loader (whose buffers are checked too)."""
    path = tmp_path / "quad.ply"
    path.write_bytes(_binary("<", _FACES))
    assert mesh_problems(path) == []
    path.write_bytes(_binary("<", [(0, 1, 4)]))
    assert "face index 4 (1 out of range), expected indices from 0 to 3" in mesh_problems(path)[0]


# ----------------------------------------------------------------------------
# Headers: the size of a texture or mesh before it is decoded (issue 20, class 5)
# ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name, kind",
    [
        ("x.png", "RGB"),
        ("grey.png", "L"),
        ("palette.png", "P"),
        ("alpha.png", "RGBA"),
        ("x.jpg", "RGB"),
        ("x.bmp", "RGB"),
        ("x.tga", "RGB"),
        ("x.ppm", "RGB"),
        ("x.hdr", "float"),
        ("x.pfm", "float"),
        ("x.exr", "float"),
    ],
)
def test05_image_headers_agree_with_mitsubas_bitmap(tmp_path, name, kind):
    """Width, height, channels and bytes per channel from the header alone are
    what Mitsuba's Bitmap decodes (a palette PNG decodes to 3 channels)."""
    from PIL import Image

    from compare import backend
    from compare.scene.assets import image_header

    mi = backend.mitsuba()
    rgb = (np.random.default_rng(0).random((7, 11, 3)) * 255).astype(np.uint8)
    path = tmp_path / name
    if kind == "float":
        mi.Bitmap(rgb.astype(np.float32) / 255).write(str(path))
    elif kind == "RGBA":
        Image.fromarray(np.dstack([rgb, rgb[..., :1]])).save(path)
    else:
        Image.fromarray(rgb).convert(kind).save(path)
    header = image_header(path)
    bitmap = mi.Bitmap(str(path))
    assert (header.width, header.height) == (bitmap.width(), bitmap.height()) == (11, 7)
    assert header.channels == bitmap.channel_count()
    size = {mi.Struct.Type.UInt8: 1, mi.Struct.Type.Float16: 2, mi.Struct.Type.Float32: 4}
    assert header.channel_bytes == size[bitmap.component_format()]


def test06_image_header_reads_only_the_header(tmp_path):
    """A PNG whose IHDR says 100000 x 100000 and whose body is 20 bytes: the
    header's numbers, nothing decoded; a file of no known format is None."""
    from compare.scene.assets import image_header, texture_read_bytes, texture_render_bytes

    ihdr = struct.pack(">IIBBBBB", 100000, 50000, 16, 2, 0, 0, 0)
    path = tmp_path / "huge.png"
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + struct.pack(">I", 13) + b"IHDR" + ihdr + bytes(24))
    header = image_header(path)
    assert str(header) == "a 100000 x 50000 PNG of 3 channels x 16 bits"
    assert header.decoded_bytes == 100000 * 50000 * 3 * 2
    assert texture_read_bytes(header) == 100000 * 50000 * (6 + 12)  # + its float32 RGB copy
    assert texture_render_bytes(header) == 100000 * 50000 * 12
    (tmp_path / "notes.txt").write_text("not an image")
    assert image_header(tmp_path / "notes.txt") is None
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(4))
    with pytest.raises(ValueError, match="no IHDR chunk"):
        image_header(path)


def test07_mesh_sizes_from_the_ply_header_and_the_obj_size(tmp_path):
    from compare.scene.assets import (
        OBJ_READ_BYTES_PER_FILE_BYTE,
        PLY_READ_BYTES_PER_FACE,
        PLY_READ_BYTES_PER_VERTEX,
        mesh_read_bytes,
        ply_counts,
    )

    ply = tmp_path / "m.ply"
    ply.write_bytes(_binary("<", _FACES))
    assert ply_counts(ply) == (4, 2)
    assert mesh_read_bytes(ply) == 4 * PLY_READ_BYTES_PER_VERTEX + 2 * PLY_READ_BYTES_PER_FACE
    obj = tmp_path / "m.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    assert mesh_read_bytes(obj) == obj.stat().st_size * OBJ_READ_BYTES_PER_FILE_BYTE


def test08_texture_stats_match_a_float64_reference(tmp_path):
    """The block-wise sums (float64 accumulators of float32 blocks) give the
    mean and maximum of the whole image in float64, to float32 rounding."""
    from PIL import Image

    from compare import backend
    from compare.scene import assets

    rgb = (np.random.default_rng(3).random((300, 500, 3)) * 255).astype(np.uint8)
    Image.fromarray(rgb).save(tmp_path / "t.png")
    mi = backend.mitsuba()
    linear = np.asarray(
        mi.Bitmap(str(tmp_path / "t.png")).convert(
            mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32, srgb_gamma=False
        ),
        dtype=np.float64,
    ).reshape(-1, 3)
    old, assets._STATS_BLOCK = assets._STATS_BLOCK, 4096  # several blocks, one short
    try:
        mean, peak = assets.texture_stats(
            {"texture": "bitmap", "filename": str(tmp_path / "t.png")}
        )
    finally:
        assets._STATS_BLOCK = old
    np.testing.assert_allclose(mean, linear.mean(axis=0), rtol=1e-6)
    np.testing.assert_array_equal(peak, linear.max(axis=0))
