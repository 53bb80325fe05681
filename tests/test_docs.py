"""Every ``docs/...`` reference in the code and the README names a file that
exists and, where it has an ``#anchor``, a heading of that file whose
GitHub-style slug is the anchor (docs/design.md is what the code cites)."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
#: Where references are looked for: these folders (recursively) and files.
SOURCES = ("compare", "tests", "benchmarks", "scripts", "README.md")
SUFFIXES = {".py", ".md", ".toml", ".txt", ".cfg", ".sh", ".ipynb", ".html", ".j2", ".rst"}

#: ``docs/<path>.md`` with an optional ``#anchor``, not part of a longer path or
#: URL (``.../readthedocs.io/docs/x`` and ``mydocs/x`` are not references; nor
#: are the foreign corpus's ``docs/scenes/*.xml``, Mitsuba's own folder names).
REFERENCE = re.compile(r"(?<![\w./-])(docs/[\w./-]*\.md)(?:#([\w-]*))?")
_FENCE = re.compile(r"^ {0,3}(```|~~~)")
_HEADING = re.compile(r"^ {0,3}(#{1,6})[ \t]+(.*?)(?:[ \t]+#+)?[ \t]*$")
_HTML_ANCHOR = re.compile(r"""<a\s+(?:id|name)=["']([^"']+)["']""")


def slug(text: str) -> str:
    """GitHub's anchor of a heading: markup removed, lowercase, every
    character that is not a letter, digit, ``_``, ``-`` or space dropped,
    each space made a ``-`` (``"Phong's light term"`` -> ``phongs-light-term``)."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", text)  # [text](url) -> text
    text = re.sub(r"<[^>]+>", "", text)  # inline HTML tags
    return re.sub(r"[^\w\- ]", "", text.strip().lower()).replace(" ", "-")


def anchors(markdown: str) -> set[str]:
    """The anchors of a markdown text: its headings' slugs (outside fenced
    code, duplicates numbered ``-1``, ``-2`` as GitHub does) and explicit
    ``<a id="...">`` / ``<a name="...">`` anchors."""
    out, seen, fenced = set(), {}, False
    for line in markdown.splitlines():
        if _FENCE.match(line):
            fenced = not fenced
            continue
        if fenced:
            continue
        out.update(_HTML_ANCHOR.findall(line))
        match = _HEADING.match(line)
        if match:
            base = slug(match.group(2))
            n = seen.get(base, 0)
            seen[base] = n + 1
            out.add(base if n == 0 else f"{base}-{n}")
    return out


def references(text: str) -> list[tuple[str, str | None]]:
    """(path, anchor or None) of every ``docs/...`` reference in ``text``."""
    return [(m.group(1).rstrip("."), m.group(2)) for m in REFERENCE.finditer(text)]


def problems(text: str, where: str, root: Path = ROOT) -> list[str]:
    """What is wrong with the references of ``text`` (``where`` names it),
    files resolved against ``root``: one message per bad reference."""
    out = []
    for path, anchor in references(text):
        target = root / path
        if not target.is_file():
            out.append(f"{where}: {path} does not exist")
            continue
        if anchor is None:
            continue
        if not anchor:
            out.append(f"{where}: {path}# has an empty anchor")
        elif anchor not in anchors(target.read_text(encoding="utf-8")):
            out.append(f"{where}: {path}#{anchor}: no heading of {path} has that anchor")
    return out


def _source_files():
    this = Path(__file__).resolve()
    for name in SOURCES:
        base = ROOT / name
        files = [base] if base.is_file() else sorted(base.rglob("*")) if base.is_dir() else []
        for path in files:
            if (
                path.is_file()
                and path.suffix in SUFFIXES
                and path.resolve() != this
                and "__pycache__" not in path.parts
            ):
                yield path


def test01_every_docs_reference_names_a_file_and_a_heading():
    found, bad = 0, []
    for path in _source_files():
        text = path.read_text(encoding="utf-8", errors="replace")
        found += len(references(text))
        bad += problems(text, str(path.relative_to(ROOT)))
    assert found > 0, "no docs/... reference found: is the scan looking in the right places?"
    assert not bad, "\n".join(bad)


def test02_the_code_cites_the_design():
    """docs/design.md exists and is cited from the package (not only the tests)."""
    assert (ROOT / "docs" / "design.md").is_file()
    cited = [
        p
        for p in _source_files()
        if p.is_relative_to(ROOT / "compare")
        and any(path == "docs/design.md" for path, _ in references(p.read_text()))
    ]
    assert cited


@pytest.mark.parametrize(
    "heading, expected",
    [
        ("Radiometric conventions", "radiometric-conventions"),
        ("Identical scenes, identical pixels", "identical-scenes-identical-pixels"),
        ("Phong's light term", "phongs-light-term"),
        ("R0, the matched reference", "r0-the-matched-reference"),
        ("Variance of a pixel's mean", "variance-of-a-pixels-mean"),
        ("`moment` AOV names", "moment-aov-names"),
        ("load_dict and optimize=False", "load_dict-and-optimizefalse"),
        ("A - B", "a---b"),
        ("[Linked](https://example.org) text", "linked-text"),
    ],
)
def test03_slug_is_githubs(heading, expected):
    assert slug(heading) == expected


def test04_the_checker_rejects_bad_references(tmp_path):
    """Made-up references: a missing file, a missing heading, an empty anchor;
    fenced code is no heading, duplicate headings are numbered, HTML anchors count."""
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "x.md").write_text(
        '# Title\n\n## Same\n\n## Same\n\n<a id="custom"></a>\n\n```\n## Not a heading\n```\n'
    )
    d = "docs"  # built here so that this file holds no reference itself
    good = f"see {d}/x.md, {d}/x.md#title, {d}/x.md#same-1 and ({d}/x.md#custom)."
    assert references(good) == [
        ("docs/x.md", None),
        ("docs/x.md", "title"),
        ("docs/x.md", "same-1"),
        ("docs/x.md", "custom"),
    ]
    assert problems(good, "good", tmp_path) == []
    bad = f"{d}/missing.md and {d}/x.md#nope, {d}/x.md#same-2, {d}/x.md#not-a-heading, {d}/x.md#"
    found = problems(bad, "bad", tmp_path)
    assert len(found) == 5, found
    assert "docs/missing.md does not exist" in found[0]
    assert all("no heading" in f for f in found[1:4]) and "empty anchor" in found[4]
    # not references: part of a URL or of a longer name
    assert references(f"https://x.readthedocs.io/{d}/a.md my{d}/b.md") == []


def test05_links_inside_the_docs_resolve():
    """``](#anchor)`` links within each docs/*.md name one of its own headings."""
    bad = []
    for page in sorted((ROOT / "docs").rglob("*.md")):
        text = page.read_text(encoding="utf-8")
        own = anchors(text)
        bad += [
            f"{page.relative_to(ROOT)}: #{a}"
            for a in re.findall(r"\]\(#([^)]+)\)", text)
            if a not in own
        ]
    assert not bad, "\n".join(bad)
