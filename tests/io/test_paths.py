"""Output names and destinations (issue 10 class 6): one safe-name rule for
every output, and writability checked before the work, naming the user's path."""

import os
from pathlib import Path

import pytest

from compare.io.paths import OutputPathError, check_writable_file, check_writable_folder, safe_name
from tests.helpers import refuse_write_probes

HOSTILE = [
    "../../../x",
    "..",
    ".",
    "",
    "/etc/passwd",
    "a/../../b",
    "..\\..\\win",
    "-rf",
    "--",
    "\x00",
    "name\nnewline",
    "ünïcødé",
    "🙂",
    " spaced out ",
    ".hidden",
    "x" * 500,
    "index.html",
    "CON",
    "a:b*c?d",
]


@pytest.mark.parametrize("name", HOSTILE)
def test01_safe_name_is_one_harmless_component(tmp_path, name):
    slug = safe_name(name)
    assert slug and len(slug) <= 64
    assert all(c.isascii() and (c.isalnum() or c in "-_") for c in slug)
    assert slug not in (".", "..") and not slug.startswith(("-", "."))
    target = (tmp_path / f"{slug}_mitsuba.exr").resolve()
    assert target.parent == tmp_path.resolve()


def test02_safe_name_keeps_ordinary_names():
    assert safe_name("cornell_box") == "cornell_box"
    assert safe_name("Cornell Box 2") == "Cornell_Box_2"
    assert safe_name("../../../x") == "x"
    assert safe_name("") == "scene" and safe_name("...", default="d") == "d"


def test03_a_folder_below_a_file_is_named(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OutputPathError) as info:
        check_writable_file(blocker / "sub" / "out.exr", what="--out")
    assert (
        str(info.value)
        == f"--out {blocker / 'sub' / 'out.exr'}: cannot be written: {blocker} is a file, not a folder"
    )
    assert info.value.bad_input
    with pytest.raises(OutputPathError, match="is a file, not a folder"):
        check_writable_folder(blocker)
    with pytest.raises(OutputPathError, match="is a folder; expected a file name"):
        check_writable_file(tmp_path)
    assert sorted(os.listdir(tmp_path)) == ["file"]  # nothing created, no probe left


def test04_an_unwritable_folder_is_named(tmp_path, monkeypatch):
    """What a read-only folder does (simulated: root writes into mode 0o500 folders)."""
    refuse_write_probes(monkeypatch)
    with pytest.raises(OutputPathError) as info:
        check_writable_file(tmp_path / "x.exr", what="--out")
    assert (
        str(info.value)
        == f"--out {tmp_path / 'x.exr'}: cannot be written: {tmp_path} is not writable (Permission denied)"
    )


def test05_a_missing_folder_is_checked_through_its_parent(tmp_path):
    assert check_writable_file(tmp_path / "a" / "b" / "x.exr") == tmp_path / "a" / "b" / "x.exr"
    assert check_writable_folder(tmp_path / "new") == Path(tmp_path / "new")
    assert os.listdir(tmp_path) == []
