#!/usr/bin/env bash
# Install what cooppin's tests need into .venv (created if missing); lint, type-check and test; build the docs.
# Usage: bash scripts/test.sh [pytest arguments]     the whole suite (what CI runs)
#        bash scripts/test.sh --quick               lint and the quick subset below, well under a minute
set -euo pipefail
cd "$(dirname "$0")/.."

# The quick subset: the front door of every layer (scenarios, the controllers and their guards,
# the batched model, typos, grasps, metrics, trajectories), no browser, no study, no subprocess-heavy file.
QUICK_TESTS=(
    tests/test_imports.py tests/test_scenario.py tests/test_did_you_mean.py tests/test_user_code.py
    tests/test_model_batch.py tests/test_controllers.py tests/test_grasp.py tests/test_metrics.py
    tests/test_trajectories.py tests/test_disturbances.py
)
quick=0
if [ "${1:-}" = "--quick" ]; then
    quick=1
    shift
fi

if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
fi
# shellcheck disable=SC1091
. .venv/bin/activate
if [ "$quick" = 0 ] || ! python -c "import cooppin, pytest, xdist, ruff" >/dev/null 2>&1; then
    python -m pip install --quiet --upgrade pip
    python -m pip install --quiet -e ".[test,docs]"
fi

if [ "$quick" = 1 ]; then
    python -m ruff check cooppin tests scripts examples
    python -m pytest -q -n auto "${QUICK_TESTS[@]}" "$@"
    echo "scripts/test.sh: quick subset passed (the whole suite: bash scripts/test.sh)"
    exit 0
fi

# The viewer's browser tests drive Debian's headless chromium: installed only when it is missing.
# Another apt (an unattended upgrade, a colleague's install) may hold dpkg's lock: wait for it
# (up to 10 minutes) rather than fail.
if ! command -v chromium >/dev/null 2>&1; then
    echo "scripts/test.sh: installing Debian's chromium for the browser tests" >&2
    SUDO=""
    if [ "$(id -u)" != 0 ]; then SUDO="sudo"; fi
    APT=(apt-get -o DPkg::Lock::Timeout=600)
    $SUDO "${APT[@]}" update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO "${APT[@]}" install -y -qq chromium >/dev/null
fi

# Lint and types first: they take seconds and name the file and line of what is wrong.
python -m ruff check cooppin tests scripts examples
python -m mypy
# One pytest worker per core (pytest-xdist): the suite is mostly independent subprocess and
# simulation tests, so two cores take about two thirds of the time of one.
python -m pytest -q -n auto "$@"

# The documentation site (docs/, mkdocs.yml) must build without a warning.
site=$(mktemp -d)
trap 'rm -rf "$site"' EXIT
NO_MKDOCS_2_WARNING=1 python -m mkdocs build --strict --quiet --site-dir "$site"
echo "scripts/test.sh: docs built (mkdocs build --strict)"
