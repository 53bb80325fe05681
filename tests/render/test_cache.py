"""The reference cache: hits return identical arrays without rendering, a
corrupt entry is re-rendered, never used."""

import numpy as np

from compare.render.cache import Cache, cache_key, same_arrays
from compare.render.passes import Render


def _render(seed=0):
    rng = np.random.default_rng(seed)
    img = rng.uniform(0, 1, (6, 5, 3)).astype(np.float32)
    return Render(img, 16, seed, 0.5, {"renderer": "mitsuba", "rung": "R2"},
                  img * 0.9, (img * img).astype(np.float32))


def test01_hit_returns_identical_arrays_without_rendering(tmp_path):
    cache = Cache(tmp_path)
    key = cache_key({"scene": "x", "spp": 16})
    calls = []

    def render():
        calls.append(1)
        return _render()

    first, cached = cache.get_or_render(key, render)
    assert not cached and len(calls) == 1
    second, cached = cache.get_or_render(key, render)
    assert cached and len(calls) == 1
    assert same_arrays(first, second) and second.settings == first.settings
    assert second.spp == 16 and second.seed == 0


def test02_corrupt_entry_is_rerendered(tmp_path, capsys):
    cache = Cache(tmp_path)
    key = cache_key({"scene": "y"})
    cache.store(key, _render(1))
    path = cache.path(key)
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF           # one flipped byte in the pixel data
    path.write_bytes(bytes(data))
    assert cache.load(key) is None
    assert "unreadable" in capsys.readouterr().err
    assert not path.exists()
    path.write_bytes(b"truncated")
    assert cache.load(key) is None


def test03_key_depends_on_every_field():
    a = cache_key({"scene": "s", "spp": 16, "seed": 0})
    assert a == cache_key({"seed": 0, "spp": 16, "scene": "s"})
    assert a != cache_key({"scene": "s", "spp": 17, "seed": 0})
    assert a != cache_key({"scene": "t", "spp": 16, "seed": 0})


def test04_disabled_and_clear(tmp_path):
    off = Cache(tmp_path, enabled=False)
    off.store("k", _render())
    assert off.load("k") is None and not list(tmp_path.iterdir())
    on = Cache(tmp_path)
    on.store("k1", _render())
    on.store("k2", _render(2))
    assert on.clear() == 2 and on.load("k1") is None
