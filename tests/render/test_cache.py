"""The reference cache: hits return identical arrays without rendering, and
nothing that fails a check is ever used (issue 9 section 3.3, issue 10 class 5).

Renders here are numpy arrays wrapped in ``Render``: the cache must not
depend on the renderer."""

import os
import shutil

import numpy as np
import pytest

from compare.cli import main
from compare.io import exr as exr_module
from compare.io.images import read_exr, write_exr
from compare.render import cache as cache_module
from compare.render.cache import Cache, CacheError, cache_key, code_files, hash_files
from compare.render.passes import Render

from tests.conftest import SCENES
from tests.helpers import same_arrays

PLANE = str(SCENES / "lambert_plane.toml")


def _render(seed=0, spp=16):
    rng = np.random.default_rng(seed)
    img = rng.uniform(0, 1, (6, 5, 3)).astype(np.float32)
    return Render(
        img,
        spp,
        seed,
        0.5,
        {"renderer": "mitsuba", "rung": "R2", "spp_per_pass": 4},
        img * 0.9,
        (img * img).astype(np.float32),
    )


def _counting(render):
    calls = []

    def fn():
        calls.append(1)
        return render

    return fn, calls


def test01_hit_returns_identical_arrays_without_rendering(tmp_path):
    cache = Cache(tmp_path)
    key = cache_key({"scene": "x", "spp": 16})
    render, calls = _counting(_render())
    first, cached = cache.get_or_render(key, render)
    assert not cached and len(calls) == 1
    second, cached = cache.get_or_render(key, render)
    assert cached and len(calls) == 1
    assert same_arrays(first, second) and second.settings == first.settings
    assert second.spp == 16 and second.seed == 0 and second.seconds == first.seconds


def test02_corrupt_pixels_are_rerendered(tmp_path, capsys):
    cache = Cache(tmp_path)
    key = cache_key({"scene": "y"})
    cache.store(key, _render(1))
    path = cache.path(key)
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF  # one flipped byte in the pixel data
    path.write_bytes(bytes(data))
    assert cache.load(key) is None
    err = capsys.readouterr().err
    assert "unreadable" in err and err.count("\n") == 1
    assert not path.exists()
    path.write_bytes(b"truncated")
    assert cache.load(key) is None


def test03_key_depends_on_every_field():
    a = cache_key({"scene": "s", "spp": 16, "seed": 0})
    assert a == cache_key({"seed": 0, "spp": 16, "scene": "s"})
    assert a != cache_key({"scene": "s", "spp": 17, "seed": 0})
    assert a != cache_key({"scene": "t", "spp": 16, "seed": 0})


def test04_disabled_stores_nothing(tmp_path):
    off = Cache(tmp_path, enabled=False)
    key = cache_key({"k": 1})
    off.store(key, _render())
    assert off.load(key) is None and not list(tmp_path.iterdir())
    off.check()  # a disabled cache is never checked
    Cache(tmp_path / "file", enabled=False).check()


# ---------------------------------------------------------------- issue 9, 3.3: code and format


def test05_key_covers_the_reference_format_and_the_reference_code(monkeypatch):
    fields = {"scene": "s", "spp": 16}
    base = cache_key(fields)
    monkeypatch.setattr(cache_module, "REFERENCE_FORMAT", cache_module.REFERENCE_FORMAT + 1)
    assert cache_key(fields) != base
    monkeypatch.undo()
    assert cache_key(fields) == base
    monkeypatch.setattr(cache_module, "code_hash", lambda: "0" * 64)
    other = cache_key(fields)
    monkeypatch.setattr(cache_module, "code_hash", lambda: "1" * 64)
    assert other != base and cache_key(fields) != other


def test06_code_hash_covers_the_files_that_make_references(tmp_path):
    names = {p.relative_to(cache_module._PACKAGE).as_posix() for p in code_files()}
    assert {
        "render/passes.py",
        "render/compile.py",
        "render/cache.py",
        "shading/bsdf.py",
        "scene/emitters.py",
    } <= names
    assert not any(n.startswith(("analysis/", "report/", "io/")) for n in names)
    assert cache_module.code_hash() == cache_module.code_hash()  # once per process, stable
    # one byte of one file changes the hash; so does a file's name
    for name in ("a.py", "b.py"):
        (tmp_path / name).write_bytes(b"x = 1\n")
    files = sorted(tmp_path.glob("*.py"))
    before = hash_files(files, tmp_path)
    (tmp_path / "b.py").write_bytes(b"x = 2\n")
    assert hash_files(files, tmp_path) != before
    (tmp_path / "b.py").write_bytes(b"x = 1\n")
    assert hash_files(files, tmp_path) == before
    (tmp_path / "b.py").rename(tmp_path / "c.py")
    assert hash_files(sorted(tmp_path.glob("*.py")), tmp_path) != before


# ---------------------------------------------------------------- issue 10, class 5


def _replace_same_length(path, old: bytes, new: bytes):
    data = path.read_bytes()
    assert data.count(old) == 1 and len(old) == len(new)
    path.write_bytes(data.replace(old, new))


@pytest.mark.parametrize(
    "old, new",
    [
        (b"lc.spp\x00string\x00\x02\x00\x00\x0016", b"lc.spp\x00string\x00\x02\x00\x00\x0017"),
        (b'"spp_per_pass": 4', b'"spp_per_pass": 5'),  # inside the settings dict
        (b"lc.seed\x00", b"lc.sEed\x00"),  # an attribute's name
    ],
    ids=["spp", "settings", "key-name"],
)
def test07_one_changed_byte_of_metadata_is_a_miss(tmp_path, capsys, old, new):
    cache = Cache(tmp_path)
    key = cache_key({"scene": "meta"})
    cache.store(key, _render(3))
    path = cache.path(key)
    _replace_same_length(path, old, new)
    render, calls = _counting(_render(3))
    got, cached = cache.get_or_render(key, render)
    assert not cached and len(calls) == 1 and got.spp == 16
    err = capsys.readouterr().err
    assert (
        err.count("\n") == 1
        and err.startswith(f"cache: entry {path.name}")
        and "re-rendering" in err
    )
    again, cached = cache.get_or_render(key, render)  # the re-rendered entry replaced it
    assert cached and len(calls) == 1 and same_arrays(again, got)


def test08_an_entry_under_another_key_is_not_used(tmp_path, capsys):
    cache = Cache(tmp_path)
    a, b = cache_key({"rung": "R1"}), cache_key({"rung": "R2"})
    cache.store(a, _render(1))
    shutil.copyfile(cache.path(a), cache.path(b))  # a valid file, the wrong name
    assert read_exr(cache.path(b)).verified == "all"  # nothing is corrupt about it
    assert cache.load(b) is None
    err = capsys.readouterr().err
    assert "records the key" in err and err.count("\n") == 1
    assert not cache.path(b).exists()
    assert cache.load(a) is not None  # the original is still a hit


def test09_an_entry_without_the_full_checksum_is_not_used(tmp_path, capsys, monkeypatch):
    """An entry of an earlier version (checksum over the pixels only) is a miss."""
    cache = Cache(tmp_path)
    key = cache_key({"old": True})
    real_encode = exr_module.encode_exr

    def old_style(*args, **kw):
        header, channels = real_encode(*args, **kw)
        del header[exr_module._DIGEST_ATTR]
        header[exr_module._CHECKSUM_ATTR] = exr_module._checksum(channels)
        return header, channels

    monkeypatch.setattr(exr_module, "encode_exr", old_style)
    cache.store(key, _render(2))
    monkeypatch.undo()
    assert read_exr(cache.path(key)).verified == "pixels"
    assert cache.load(key) is None and "no checksum over its metadata" in capsys.readouterr().err


def test10_clear_removes_only_the_caches_own_entries(tmp_path):
    cache = Cache(tmp_path)
    keys = [cache_key({"n": i}) for i in range(3)]
    for i, key in enumerate(keys):
        cache.store(key, _render(i))
    own_leftover = tmp_path / f".{keys[0]}.tmp-0badf00d.exr"  # a killed store
    own_leftover.write_bytes(b"partial")
    stranger = cache_key({"n": "user"})
    user_files = {
        "mine.exr": lambda p: write_exr(p, np.ones((2, 2, 3))),
        f"{stranger}.exr": lambda p: write_exr(p, np.ones((2, 2, 3))),  # hex name, no key
        f"{cache_key({'n': 'copy'})}.exr": lambda p: shutil.copyfile(cache.path(keys[1]), p),
        "notes.txt": lambda p: p.write_text("keep me"),
        ".mine.tmp-x": lambda p: p.write_text("a user's hidden file"),
    }
    for name, make in user_files.items():
        make(tmp_path / name)
    assert sorted(cache.entries()) == sorted(cache.path(k) for k in keys)
    assert cache.clear() == 3
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == sorted(user_files)
    assert cache.load(keys[0]) is None


def test11_a_cache_path_that_is_a_file_fails_before_any_rendering(tmp_path):
    file = tmp_path / "cache"
    file.write_text("I am a file")
    for folder in (file, file / "below"):
        cache = Cache(folder)
        with pytest.raises(CacheError) as info:
            cache.check()
        assert str(info.value).startswith(f"cache folder {folder}: ") and info.value.bad_input
        render, calls = _counting(_render())
        with pytest.raises(CacheError):
            cache.get_or_render(cache_key({"f": 1}), render)
        assert calls == []
    Cache(tmp_path / "new" / "folder").check()  # creatable: fine, nothing created
    assert not (tmp_path / "new").exists()


def test12_a_store_that_fails_after_rendering_keeps_the_render(tmp_path, capsys):
    cache = Cache(tmp_path / "c").check()
    (tmp_path / "c").write_text("replaced by a file meanwhile")
    made = _render()
    render, calls = _counting(made)
    got, cached = cache.get_or_render(cache_key({"late": 1}), render)
    assert not cached and calls == [1] and got is made
    assert "cache: cannot store" in capsys.readouterr().err


def test13_keys_are_what_cache_key_makes(tmp_path):
    with pytest.raises(ValueError, match="64 lower-case hex"):
        Cache(tmp_path).path("../../etc/passwd")


# ---------------------------------------------------------------- through the command line


#: The modules the command line reaches: imported before anything is patched,
#: so that none binds a stand-in by name at its own import and keeps it.
_CLI_MODULES = (
    "compare.analysis.comparison",
    "compare.analysis.sweep",
    "compare.analysis.validation",
    "compare.report.tables",
    "compare.report.build",
)


def _fake_module(monkeypatch, name, **attrs):
    """Patch ``attrs`` onto the real module ``name`` (undone after the test)."""
    import importlib

    for other in _CLI_MODULES:
        importlib.import_module(other)
    module = importlib.import_module(name)
    for key, value in attrs.items():
        monkeypatch.setattr(module, key, value)  # a renamed name fails here, loudly
    return module


def _must_not_run(*args, **kw):
    raise AssertionError("work started although the cache path is unusable")


@pytest.mark.parametrize(
    "argv",
    [
        ["compare", PLANE, "--quiet"],
        ["sweep", PLANE, "--set", "camera.fov=30:40:2", "--quiet"],
        ["report", PLANE, "--quiet"],
        ["validate", PLANE, "--quiet"],
        ["cache", "info"],
        ["cache", "clear"],
    ],
    ids=lambda a: a[0] + ("-" + a[1] if a[0] == "cache" else ""),
)
def test14_cli_refuses_a_cache_path_that_is_a_file(argv, tmp_path, monkeypatch, capsys):
    """Exit 2 and one message naming the path, before any work (the commands'
    work is replaced by stand-ins that fail if called)."""
    file = tmp_path / "cache-file"
    file.write_text("x")
    monkeypatch.setenv("LIGHTING_COMPARE_CACHE", str(file))
    monkeypatch.chdir(tmp_path)
    _fake_module(monkeypatch, "compare.analysis.comparison", compare_scene=_must_not_run)
    _fake_module(monkeypatch, "compare.report.tables", comparison_text=_must_not_run)
    _fake_module(monkeypatch, "compare.analysis.sweep", parse_sweep=lambda *a, **k: object())
    _fake_module(
        monkeypatch,
        "compare.pipeline",
        run_sweep=_must_not_run,
        build_report=_must_not_run,
        compare_scenes=_must_not_run,
    )
    _fake_module(
        monkeypatch,
        "compare.analysis.validation",
        validate_files=_must_not_run,
        default_validation_scenes=lambda: [],
        format_table=_must_not_run,
    )
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: cache folder {file}: is a file, not a folder")
    assert err.count("\n") == 1 and "Traceback" not in err
    assert file.read_text() == "x"


def test15_cache_info_and_clear_leave_a_users_files(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("LIGHTING_COMPARE_CACHE", str(tmp_path))
    cache = Cache(tmp_path)
    cache.store(cache_key({"cli": 1}), _render())
    write_exr(tmp_path / "mine.exr", np.ones((2, 2, 3)))
    assert main(["cache", "info"]) == 0
    out = capsys.readouterr().out
    assert "1 cached render(s)" in out and "1 other file(s)" in out
    assert main(["cache", "clear"]) == 0
    assert "removed 1 cached render(s)" in capsys.readouterr().out
    assert sorted(os.listdir(tmp_path)) == ["mine.exr"]
