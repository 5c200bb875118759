#!/usr/bin/env bash
# Install everything the tests need on a fresh Debian machine (Chromium included) and run the
# whole suite: lint, type check, then pytest (browser tests included, never skipped).
set -euo pipefail
cd "$(dirname "$0")/.."
SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO=sudo
apt_install() {
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "$@" >/dev/null
}
if ! [ -x .venv/bin/python ]; then
  # a bare Debian/Ubuntu python3 lacks ensurepip until python3-venv is installed
  python3 -m venv .venv 2>/dev/null || { rm -rf .venv; apt_install python3-venv; python3 -m venv .venv; }
fi
# Debian's Chromium for the browser tests (never Playwright's own download: it cannot work
# here), and its headless shell where this Debian has it (what the tests then drive: the same
# pages for less CPU), fetched and unpacked beside pip's work
browsers() {
  apt_install chromium
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq chromium-headless-shell \
    >/dev/null 2>&1 || echo "tests/run.sh: no chromium-headless-shell here; the tests drive chromium"
}
apt=""
if ! [ -x /usr/bin/chromium ]; then browsers & apt=$!; fi
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -e '.[test]'
if [ -n "$apt" ]; then wait "$apt"; fi
echo "tests/run.sh: installed in ${SECONDS} s"
# compile the numba kernels once, beside the lint and the type check (each is single-threaded),
# instead of in every pytest worker at once
.venv/bin/python -m app.warmup &
warmup=$!
.venv/bin/ruff check .
.venv/bin/mypy
wait "$warmup"
echo "tests/run.sh: lint, type check and kernels done at ${SECONDS} s; pytest next"
# both cores: one pytest worker per core, each with its own Chromium; an idle worker takes the
# next test, longest first (tests/conftest.py), so neither core waits for the other at the end
.venv/bin/pytest -n "${PYTEST_WORKERS:-auto}" --dist load --maxschedchunk 1 --durations=15 "$@"
