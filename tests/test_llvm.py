"""libLLVM discovery, with fake files only: nothing is ever loaded."""

import os

import pytest

from compare import llvm


def _touch(path):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"\x7fELF fake")
    return path


@pytest.mark.parametrize(
    "name, major",
    [
        ("libLLVM.so.19.1", 19),
        ("libLLVM-19.so", 19),
        ("libLLVM-14.0.6.so.1", 14),
        ("libLLVM-15.so.1", 15),
        ("libLLVM.18.dylib", 18),
        ("libLLVM.so", None),
    ],
)
def test01_version_from_name(name, major):
    assert llvm.llvm_major_version(f"/x/{name}", resolve=False) == major


def test02_version_through_symlink(tmp_path):
    real = _touch(tmp_path / "libLLVM.so.19.1")
    link = tmp_path / "libLLVM.so"
    link.symlink_to(real)
    assert llvm.llvm_major_version(str(link)) == 19


def test03_prefers_compatible_and_skips_aborting(tmp_path):
    for name in ("libLLVM-14.so.1", "libLLVM-15.so.1", "libLLVM.so.19.1"):
        _touch(tmp_path / name)
    choice = llvm.find_libllvm({}, globs=[str(tmp_path / "libLLVM*")])
    assert choice.path == str(tmp_path / "libLLVM.so.19.1") and choice.major == 19
    assert any("14" in r and "abort" in r for r in choice.rejected)
    assert any("15" in r and "abort" in r for r in choice.rejected)


def test04_only_aborting_versions_gives_none(tmp_path):
    for name in ("libLLVM-14.so.1", "libLLVM-15.so.1"):
        _touch(tmp_path / name)
    choice = llvm.find_libllvm({}, globs=[str(tmp_path / "libLLVM*")])
    assert choice.path is None and len(choice.rejected) == 2


def test05_user_path_honoured(tmp_path):
    user = _touch(tmp_path / "custom" / "libLLVM-17.so")
    _touch(tmp_path / "libLLVM.so.19.1")
    choice = llvm.find_libllvm({llvm.ENV_VAR: str(user)}, globs=[str(tmp_path / "libLLVM*")])
    assert choice.path == str(user) and "user" in choice.reason


def test06_user_path_known_to_abort_is_refused(tmp_path):
    bad = _touch(tmp_path / "libLLVM-15.so.1")
    good = _touch(tmp_path / "other" / "libLLVM.so.19.1")
    choice = llvm.find_libllvm({llvm.ENV_VAR: str(bad)}, globs=[str(good)])
    assert choice.path == str(good)
    assert "abort" in choice.rejected[0] and llvm.ENV_VAR in choice.rejected[0]


def test07_user_path_missing_file(tmp_path):
    choice = llvm.find_libllvm({llvm.ENV_VAR: str(tmp_path / "nope.so")}, globs=[])
    assert choice.path is None and "no such file" in choice.rejected[0]


def test08_configure_sets_env_or_disables(tmp_path):
    env = {}
    _touch(tmp_path / "libLLVM.so.19.1")
    llvm.configure(env, globs=[str(tmp_path / "libLLVM*")])
    assert env[llvm.ENV_VAR] == str(tmp_path / "libLLVM.so.19.1")
    env = {}
    _touch(tmp_path / "b" / "libLLVM-14.so")
    llvm.configure(env, globs=[str(tmp_path / "b" / "libLLVM*")])
    # never left unset: Dr.Jit would search by itself and might load LLVM 14
    assert env[llvm.ENV_VAR] == llvm.DISABLED_PATH and not os.path.exists(llvm.DISABLED_PATH)


def test09_install_hint_names_the_package():
    assert "apt-get install libllvm19" in llvm.install_hint()
