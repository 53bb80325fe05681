#!/usr/bin/env bash
# One-stop set-up used by the Makefile: system libraries, the .venv, the project.
#   scripts/setup.sh          libLLVM + .venv with the project installed
#   scripts/setup.sh --test   the same, plus the test extra and a headless Chromium
set -euo pipefail
cd "$(dirname "$0")/.."

want_test=0
[ "${1:-}" = "--test" ] && want_test=1
PYTHON=${PYTHON:-python3}

is_root() { [ "$(id -u)" = 0 ]; }
have_apt() { command -v apt-get >/dev/null 2>&1; }
apt_updated=0
apt_install() {
    if [ $apt_updated = 0 ]; then apt-get update -qq; apt_updated=1; fi
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@" >/dev/null
}

# 1. libLLVM for Mitsuba's llvm_ad_rgb variant (compare/llvm.py holds the rules).
if ! "$PYTHON" scripts/find_libllvm.py >/dev/null; then
    if is_root && have_apt; then
        echo "setup: installing Debian's libllvm19 (no compatible libLLVM found)"
        apt_install libllvm19
    else
        echo "setup: no compatible libLLVM found; Mitsuba will fall back to scalar_rgb." >&2
        "$PYTHON" scripts/find_libllvm.py --hint >&2 || true
    fi
fi

# 2. The virtual environment and the project in it (re-installed when pyproject.toml changes).
if [ ! -x .venv/bin/python ]; then
    echo "setup: creating .venv"
    "$PYTHON" -m venv .venv
    .venv/bin/python -m pip install -q --upgrade pip
fi
extra=""
[ $want_test = 1 ] && extra="[test]"
stamp=".venv/.installed${extra}"
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
    echo "setup: installing the project into .venv${extra:+ with $extra}"
    .venv/bin/python -m pip install -q -e ".${extra}"
    touch "$stamp"
fi

# 3. A headless browser for the report tests (Debian's chromium + chromedriver).
if [ $want_test = 1 ] && ! command -v chromedriver >/dev/null 2>&1; then
    if is_root && have_apt; then
        echo "setup: installing Debian's chromium and chromium-driver for the browser tests"
        apt_install chromium chromium-driver
    else
        echo "setup: chromium/chromedriver not found; the browser tests will be skipped." >&2
    fi
fi

# 4. The three.js harness (examples/threejs, compare/external/threejs.py): Node.js and npm,
#    the npm packages pinned in its package-lock.json (npm ci: exactly those versions, and
#    the only time the harness reaches a registry; it renders offline), and Chromium (step 3,
#    or here when chromedriver was there without it). The tests fail, never skip, without them.
if [ $want_test = 1 ]; then
    if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
        if is_root && have_apt; then
            echo "setup: installing Debian's nodejs and npm for the three.js harness"
            apt_install nodejs npm
        else
            echo "setup: Node.js/npm not found; the three.js tests will fail (install nodejs >= 18 and npm)." >&2
        fi
    fi
    if ! command -v chromium >/dev/null 2>&1; then
        if is_root && have_apt; then
            echo "setup: installing Debian's chromium for the three.js harness"
            apt_install chromium
        else
            echo "setup: chromium not found; the three.js tests will fail." >&2
        fi
    fi
    harness=examples/threejs
    lock_stamp="$harness/node_modules/.package-lock.json"
    if command -v npm >/dev/null 2>&1 \
        && { [ ! -f "$lock_stamp" ] || [ "$harness/package-lock.json" -nt "$lock_stamp" ]; }; then
        echo "setup: npm ci in $harness (three.js and playwright-core as pinned)"
        (cd "$harness" && npm ci --no-audit --no-fund --loglevel=error)
    fi
fi
