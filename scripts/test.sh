#!/usr/bin/env bash
# Install what cooppin's tests need into .venv (created if missing); lint, type-check and test; build the docs.
# Usage: bash scripts/test.sh [pytest arguments]
set -euo pipefail
cd "$(dirname "$0")/.."

if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
fi
# shellcheck disable=SC1091
. .venv/bin/activate
python -m pip install --quiet --upgrade pip
python -m pip install --quiet -e ".[test,docs]"

# The viewer's browser tests drive Debian's headless chromium.
if ! command -v chromium >/dev/null 2>&1; then
    echo "scripts/test.sh: installing Debian's chromium for the browser tests" >&2
    SUDO=""
    if [ "$(id -u)" != 0 ]; then SUDO="sudo"; fi
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq chromium >/dev/null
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
