"""An EXR and its PNG are replaced together or not at all (issue 10 class 6)."""

import os

import numpy as np
import pytest

from compare.io import atomic, exr, png
from compare.io.images import ImageIOError, read_exr, read_png, write_exr_and_png


def leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if ".tmp-" in p.name)


def _pair(tmp_path, value):
    return write_exr_and_png(tmp_path / "r.exr", np.full((3, 4, 3), value), metadata={"v": value})


def _snapshot(tmp_path):
    return {name: (tmp_path / name).read_bytes() for name in ("r.exr", "r.png")}


def test01_pair_round_trip(tmp_path):
    exr_path, png_path = _pair(tmp_path, 0.25)
    assert png_path == tmp_path / "r.png"
    assert read_exr(exr_path).metadata == {"v": 0.25} and read_png(png_path).shape == (3, 4, 3)
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("fail", ["png-write", "png-nan", "exr-write", "ctrl-c"])
def test02_a_failing_step_leaves_the_old_pair(tmp_path, monkeypatch, fail):
    _pair(tmp_path, 0.25)
    old = _snapshot(tmp_path)
    image = np.full((3, 4, 3), 0.75)

    def boom(*args):
        args[-1].write_bytes(b"half")  # a partial file at the temporary path
        raise KeyboardInterrupt if fail == "ctrl-c" else OSError(28, "No space left on device")

    if fail in ("png-write", "ctrl-c"):
        monkeypatch.setattr(png, "_save_png", boom)
    elif fail == "exr-write":
        monkeypatch.setattr(exr, "_save_exr", boom)
    else:
        image[1, 1, 1] = np.nan  # a PNG has no NaN: refused before writing
    with pytest.raises(KeyboardInterrupt if fail == "ctrl-c" else ImageIOError) as info:
        write_exr_and_png(tmp_path / "r.exr", image, metadata={"v": 0.75})
    if fail != "ctrl-c":
        assert str(info.value).startswith(str(tmp_path / "r."))
        assert ".tmp-" not in str(info.value)
    assert _snapshot(tmp_path) == old
    assert leftovers(tmp_path) == []


def test03_a_failed_second_rename_puts_the_first_back(tmp_path, monkeypatch):
    _pair(tmp_path, 0.25)
    old = _snapshot(tmp_path)
    real_replace = os.replace
    calls = []

    def flaky(src, dst):
        calls.append(dst)
        if str(dst).endswith("r.png"):
            raise OSError(5, "Input/output error")
        return real_replace(src, dst)

    monkeypatch.setattr(atomic.os, "replace", flaky)
    with pytest.raises(ImageIOError, match="Input/output error"):
        _pair(tmp_path, 0.75)
    monkeypatch.undo()
    assert any(str(c).endswith("r.exr") for c in calls)  # the EXR had been replaced ...
    assert _snapshot(tmp_path) == old  # ... and was put back
    assert leftovers(tmp_path) == []


def test04_a_new_pair_that_fails_leaves_nothing(tmp_path, monkeypatch):
    monkeypatch.setattr(png, "_save_png", lambda *a: (_ for _ in ()).throw(OSError(28, "full")))
    with pytest.raises(ImageIOError):
        write_exr_and_png(tmp_path / "n.exr", np.zeros((2, 2, 3)))
    assert os.listdir(tmp_path) == []
