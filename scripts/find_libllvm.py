"""Exit 0 and print the path when a compatible libLLVM exists, else exit 1.

Used by scripts/setup.sh before the venv exists: imports only compare/llvm.py,
which needs the standard library alone.
"""

import importlib.util
import pathlib
import sys

spec = importlib.util.spec_from_file_location(
    "llvm", pathlib.Path(__file__).resolve().parent.parent / "compare" / "llvm.py"
)
llvm = importlib.util.module_from_spec(spec)
sys.modules["llvm"] = llvm
spec.loader.exec_module(llvm)

if "--hint" in sys.argv:
    print(llvm.install_hint())
    sys.exit(0)
choice = llvm.find_libllvm()
if choice.path is None:
    print(choice.reason, file=sys.stderr)
    sys.exit(1)
print(choice.path)
