"""Finding a shared libLLVM that Dr.Jit accepts, before drjit is imported.

Mitsuba's ``llvm_*`` variants JIT-compile through a shared libLLVM that
Dr.Jit opens at import time. A wrong one does not raise: Debian's
libLLVM 14 and 15 make Dr.Jit *abort the process* (``LLVM ERROR: Cannot
select ... fminimum``). The choice must therefore be made by inspecting file
names, never by trying a library in-process.

Everything here is pure logic over paths (testable with fake files); only
:func:`configure` touches ``os.environ``.
"""

from __future__ import annotations

import glob
import os
import re
import sys
from dataclasses import dataclass, field

__all__ = [
    "ENV_VAR",
    "KNOWN_ABORTING_MAJORS",
    "MIN_MAJOR",
    "LLVMChoice",
    "llvm_major_version",
    "candidate_paths",
    "find_libllvm",
    "configure",
    "install_hint",
]

#: The environment variable Dr.Jit reads to find libLLVM.
ENV_VAR = "DRJIT_LIBLLVM_PATH"

#: Majors that make Dr.Jit 1.x abort on these machines (measured, docs/design.md#libllvm).
KNOWN_ABORTING_MAJORS = frozenset({14, 15})

#: Oldest major accepted. Anything older than 14 is older than what aborts.
MIN_MAJOR = 16

#: A path that cannot exist: handing it to Dr.Jit disables its LLVM backend
#: cleanly (it reports "LLVM API initialization failed" and goes on), which
#: keeps it from searching the system and loading an aborting libLLVM itself.
DISABLED_PATH = "/nonexistent/libLLVM-disabled-by-lighting-compare.so"

DEFAULT_SEARCH_GLOBS = (
    "/usr/lib/x86_64-linux-gnu/libLLVM*.so*",
    "/usr/lib/aarch64-linux-gnu/libLLVM*.so*",
    "/usr/lib/llvm-*/lib/libLLVM*.so*",
    "/usr/lib64/libLLVM*.so*",
    "/usr/lib/libLLVM*.so*",
    "/usr/local/lib/libLLVM*.so*",
    "/opt/homebrew/opt/llvm/lib/libLLVM*.dylib",
    "/usr/local/opt/llvm/lib/libLLVM*.dylib",
)

_VERSION_PATTERNS = (
    re.compile(r"libLLVM-(\d+)"),  # libLLVM-19.so, libLLVM-14.0.6.so.1
    re.compile(r"libLLVM\.so\.(\d+)"),  # libLLVM.so.19.1
    re.compile(r"libLLVM\.(\d+)(?:\.\d+)*\.dylib"),
    re.compile(r"llvm-(\d+)/lib/"),  # /usr/lib/llvm-19/lib/libLLVM.so
)


@dataclass(frozen=True)
class LLVMChoice:
    """The outcome of the search.

    ``path`` is ``None`` when no acceptable libLLVM was found; ``reason`` says
    why in words a user can act on, ``rejected`` lists what was skipped.
    """

    path: str | None
    major: int | None
    reason: str
    rejected: tuple[str, ...] = field(default=())


def llvm_major_version(path: str, *, resolve: bool = True) -> int | None:
    """LLVM major version encoded in a library path, or ``None`` if unknown.

    The name is tried first, then (with ``resolve``) the target of a symlink,
    since ``libLLVM.so`` is often a link to ``libLLVM.so.19.1``.
    """
    names = [path]
    if resolve:
        real = os.path.realpath(path)
        if real != path:
            names.append(real)
    for name in names:
        for pattern in _VERSION_PATTERNS:
            match = pattern.search(name)
            if match:
                return int(match.group(1))
    return None


def _acceptable(major: int | None) -> bool:
    return major is not None and major >= MIN_MAJOR and major not in KNOWN_ABORTING_MAJORS


def candidate_paths(globs=DEFAULT_SEARCH_GLOBS) -> list[str]:
    """Existing libLLVM files matched by ``globs``, newest major first."""
    found = sorted(
        {p for g in globs for p in glob.glob(g) if os.path.isfile(p)},
        key=lambda p: (-(llvm_major_version(p) or -1), p),
    )
    unique, seen = [], set()
    for path in found:  # one entry per real file: links often name the same library
        real = os.path.realpath(path)
        if real not in seen:
            seen.add(real)
            unique.append(path)
    return unique


def find_libllvm(environ=None, globs=DEFAULT_SEARCH_GLOBS) -> LLVMChoice:
    """Choose a libLLVM for Dr.Jit without loading anything.

    A ``DRJIT_LIBLLVM_PATH`` set by the user wins when its file exists and its
    version is not known to abort; otherwise it is reported and the system
    search goes on.
    """
    environ = os.environ if environ is None else environ
    rejected = []
    user = environ.get(ENV_VAR)
    if user and user != DISABLED_PATH:
        major = llvm_major_version(user)
        if not os.path.isfile(user):
            rejected.append(f"{user} ({ENV_VAR} set, but no such file)")
        elif major in KNOWN_ABORTING_MAJORS:
            rejected.append(f"{user} ({ENV_VAR} set, but LLVM {major} makes Dr.Jit abort)")
        else:
            why = f"{ENV_VAR} set by the user"
            if major is None:
                why += " (version not recognised from the file name; trusted as given)"
            return LLVMChoice(user, major, why, tuple(rejected))
    chosen = None
    for path in candidate_paths(globs):
        major = llvm_major_version(path)
        if _acceptable(major):
            chosen = chosen or (path, major)
            continue
        if major in KNOWN_ABORTING_MAJORS:
            rejected.append(f"{path} (LLVM {major} makes Dr.Jit abort)")
        elif major is None:
            rejected.append(f"{path} (version unknown)")
        else:
            rejected.append(f"{path} (LLVM {major} is older than {MIN_MAJOR})")
    if chosen:
        return LLVMChoice(
            chosen[0], chosen[1], f"found LLVM {chosen[1]} on the system", tuple(rejected)
        )
    return LLVMChoice(None, None, "no compatible libLLVM (>= 16, not 14/15) found", tuple(rejected))


def configure(environ=None, globs=DEFAULT_SEARCH_GLOBS) -> LLVMChoice:
    """Set ``DRJIT_LIBLLVM_PATH`` for the coming ``import drjit``.

    With no acceptable library the variable points at a path that cannot
    exist, so that Dr.Jit disables its LLVM backend instead of loading an
    aborting library it found itself. Must run before drjit is imported.
    """
    environ = os.environ if environ is None else environ
    if "drjit" in sys.modules and environ is os.environ:
        # Too late to change anything; report what was chosen.
        return LLVMChoice(
            environ.get(ENV_VAR),
            llvm_major_version(environ.get(ENV_VAR, "")),
            "drjit was already imported",
        )
    choice = find_libllvm(environ, globs)
    environ[ENV_VAR] = choice.path if choice.path else DISABLED_PATH
    return choice


def install_hint() -> str:
    """What to install for a working libLLVM, in one line per platform."""
    return (
        "Install a shared libLLVM 16 or newer (not 14 or 15, which abort Dr.Jit):\n"
        "  Debian 12 / Ubuntu:  apt-get install libllvm19\n"
        "  Fedora:              dnf install llvm-libs\n"
        "  macOS (Homebrew):    brew install llvm\n"
        f"or point {ENV_VAR} at the library file."
    )
