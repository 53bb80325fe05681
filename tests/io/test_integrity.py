"""The EXR checksum covers everything read_exr returns: pixels, layers and metadata."""

import numpy as np
import pytest

from compare.io.images import ImageIOError, read_exr, write_exr


def _write(tmp_path):
    rng = np.random.default_rng(5)
    return write_exr(
        tmp_path / "a.exr",
        rng.random((8, 6, 3)),
        layers={"nested": (rng.random((8, 6, 3)), ("X", "Y", "Z")), "depth": rng.random((8, 6))},
        metadata={"spp": 16, "seed": 3, "settings": {"rung": "R2", "max_depth": 6}},
    )


def test01_written_files_are_verified_in_full(tmp_path):
    assert read_exr(_write(tmp_path)).verified == "all"


@pytest.mark.parametrize(
    "old, new",
    [
        (b"\x02\x00\x00\x0016", b"\x02\x00\x00\x0017"),  # lc.spp "16" -> "17"
        (b'"rung": "R2"', b'"rung": "R3"'),  # inside a dict
        (b"lc.seed\x00", b"lc.sees\x00"),  # an attribute's name
        (b'"depth": []', b'"dapth": []'),  # the layer layout
    ],
    ids=["spp", "settings", "name", "layout"],
)
def test02_a_changed_metadata_or_layout_byte_fails(tmp_path, old, new):
    path = _write(tmp_path)
    data = path.read_bytes()
    assert data.count(old) == 1 and len(new) == len(old)
    path.write_bytes(data.replace(old, new))
    with pytest.raises(ImageIOError, match="a.exr: .*do not match the checksum"):
        read_exr(path)


def test03_a_changed_layer_byte_fails(tmp_path, monkeypatch):
    """Layers are data too: a layer written differently from what the checksum saw fails."""
    from compare.io import exr

    real = exr._save_exr

    def tamper(header, channels, path):
        channels = dict(channels)
        channels["depth"] = channels["depth"].copy()
        channels["depth"][0, 0] += 1.0
        real(header, channels, path)

    monkeypatch.setattr(exr, "_save_exr", tamper)
    path = _write(tmp_path)
    monkeypatch.undo()
    with pytest.raises(ImageIOError, match="checksum"):
        read_exr(path)


def test04_files_of_other_tools_read_unverified(tmp_path):
    import OpenEXR

    channels = {c: np.zeros((2, 2), np.float32) for c in "RGB"}
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, channels) as f:
        f.write(str(tmp_path / "foreign.exr"))
    assert read_exr(tmp_path / "foreign.exr").verified is None
