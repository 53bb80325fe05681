"""What pyproject.toml promises about the package."""

import ast
import tomllib

from tests.conftest import ROOT


def _uses(name: str) -> bool:
    """Some module of the package imports or calls ``name``."""
    for path in (ROOT / "compare").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import) and any(a.name == name for a in node.names):
                return True
            if isinstance(node, ast.Attribute) and node.attr == name:
                return True
    return False


def test01_requires_the_python_the_code_needs():
    """tomllib (and BaseException.add_note) came with Python 3.11."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    assert project["requires-python"] == ">=3.11"
    assert _uses("tomllib")
