"""The package's layout: imports point down the flow, and the serial road loads no cluster code.

The stages, in the order the data passes through them (README "Project
layout"): a module may import from its own stage or an earlier one, never a
later one, at the top of a file or inside a function alike.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "compare"

#: compare's top-level modules and subpackages, earliest first; a name on one
#: line may import any name on the same line or an earlier one.
STAGES = (
    ("__init__", "llvm", "registry", "progress", "colorimetry", "arrays"),
    ("backend", "provenance"),
    ("io",),
    ("scene",),
    ("shading",),
    ("render", "external"),  # external: renderers outside the project (three.js)
    ("analysis",),
    ("report",),
    ("pipeline",),
    ("api",),
    ("cli", "__main__"),
)
RANK = {name: i for i, names in enumerate(STAGES) for name in names}


def _stage(module: str) -> str:
    """``compare.render.phong`` -> ``render``; ``compare`` -> ``__init__``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every ``compare.*`` import in the file."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
            if (
                node.module == "compare"
            ):  # ``from compare import x``: a module, or a name of compare/__init__
                names = [
                    f"compare.{a.name}"
                    if (PACKAGE / a.name).is_dir() or (PACKAGE / f"{a.name}.py").is_file()
                    else "compare"
                    for a in node.names
                ]
            out += [(node.lineno, n) for n in names if n.split(".")[0] == "compare"]
        elif isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.split(".")[0] == "compare"]
    return out


def _violations(root: Path = PACKAGE) -> list[str]:
    bad = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root.parent).with_suffix("")
        own = _stage(".".join(rel.parts))
        for line, module in _imports(path):
            target = _stage(module)
            if target not in RANK:
                bad.append(f"{rel}:{line}: {module}: stage {target!r} is not in STAGES")
            elif RANK[target] > RANK[own]:
                bad.append(f"{rel}:{line}: {own} imports {module}, a later stage")
    return bad


def test01_every_module_is_in_a_stage():
    found = {
        p.stem if p.parent == PACKAGE else p.parent.name
        for p in PACKAGE.rglob("*.py")
        if p.parent == PACKAGE or p.parent.parent == PACKAGE
    }
    assert found <= set(RANK), sorted(found - set(RANK))


def test02_imports_point_down_the_flow():
    assert _violations() == []


def test03_the_checker_sees_an_import_up_the_flow(tmp_path):
    pkg = tmp_path / "compare"
    (pkg / "analysis").mkdir(parents=True)
    (pkg / "analysis" / "x.py").write_text("def f():\n    from compare.report.notebook import g\n")
    assert _violations(pkg) == [
        "compare/analysis/x:2: analysis imports compare.report.notebook, a later stage"
    ]


@pytest.mark.parametrize(
    "module",
    ["compare.analysis.comparison", "compare.analysis.sweep", "compare.pipeline", "compare.cli"],
)
def test04_the_serial_road_loads_no_cluster_code(module):
    code = (
        f"import sys, {module}; "
        "print(sorted(m for m in ('distributed', 'dask') if m in sys.modules))"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "[]"


def test05_analysis_does_not_load_the_report_stage():
    code = (
        "import sys, compare.analysis.comparison, compare.analysis.sweep; "
        "print(sorted(m for m in sys.modules if m.startswith('compare.report')))"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "[]"
