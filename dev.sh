#!/usr/bin/env bash
# One entry point for people and CI:
#   ./dev.sh app    set up (first time only) and start the dashboard on the sample data
#   ./dev.sh test   set up (first time only) and run every check: lint, format, types, then the whole test suite
#                   (unit + app + browser) in parallel; pytest arguments pass through (./dev.sh test -n 0 -x)
#   ./dev.sh screenshots   run the browser test, saving its page screenshots in docs/screenshots/ (the README's)
set -euo pipefail
cd "$(dirname "$0")"
VENV=.venv
PY="$VENV/bin/python"
# Python's bytecode cache, kept out of the source tree (in .venv, with the packages): every process of the suite
# (each pytest worker, the CLI's subprocesses, the dashboard servers) then compiles nnfb's and the tests' modules
# once instead of each time, which machines that set PYTHONDONTWRITEBYTECODE (to keep trees free of __pycache__)
# would turn off. The tree stays as it was; `rm -rf .venv` removes the cache with the packages.
export PYTHONPYCACHEPREFIX="$PWD/$VENV/pycache"
unset PYTHONDONTWRITEBYTECODE
CODE="nnfb ui tests app.py pages sample_data benchmarks"  # what lint and the format check cover

setup_python() {
  if [ ! -x "$PY" ]; then
    python3 -m venv "$VENV"
  fi
  local stamp="$VENV/.requirements.sha256"
  local want
  want=$(cat requirements.txt requirements-dev.txt | sha256sum | cut -d' ' -f1)
  if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
    "$PY" -m pip install --quiet --upgrade pip
    "$PY" -m pip install --quiet -r requirements-dev.txt
    echo "$want" > "$stamp"
  fi
}

setup_browser() {
  if [ ! -x /usr/bin/chromium ]; then
    if [ "$(id -u)" = "0" ]; then
      apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
    else
      echo "Browser tests need Debian's Chromium: sudo apt-get install -y chromium" >&2
    fi
  fi
}

case "${1:-}" in
  app)
    setup_python
    shift
    exec "$VENV/bin/streamlit" run app.py "$@"
    ;;
  test)
    setup_python
    setup_browser
    shift
    # Lint, format, types, then the tests in parallel (-n auto: one worker per core; pass -n 0 to run serially).
    "$VENV/bin/ruff" check $CODE
    "$VENV/bin/ruff" format --check $CODE
    "$VENV/bin/mypy"  # the library and the dashboard: nnfb/, ui/, pages/, app.py ([tool.mypy] in pyproject.toml)
    exec "$PY" -m pytest -n auto "$@"
    ;;
  screenshots)
    setup_python
    setup_browser
    shift
    NNFB_SCREENSHOTS_DIR="$PWD/docs/screenshots" exec "$PY" -m pytest -q tests/browser "$@"
    ;;
  *)
    echo "usage: ./dev.sh app | ./dev.sh test [pytest args] | ./dev.sh screenshots" >&2
    exit 2
    ;;
esac
