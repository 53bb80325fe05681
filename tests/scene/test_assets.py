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
