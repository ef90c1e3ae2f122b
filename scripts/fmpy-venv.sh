#!/usr/bin/env bash
# Creates (once) the Python virtual environment the FMU tests simulate in: FMPy from PyPI,
# pinned, under target/ so that it is never committed and `cargo clean` removes it.
# Prints the path of the environment's python.
set -euo pipefail
cd "$(dirname "$0")/.."
FMPY_VERSION=0.3.32
VENV=target/fmpy-venv
if ! "$VENV/bin/python" -c "import fmpy, sys; sys.exit(fmpy.__version__ != '$FMPY_VERSION')" 2>/dev/null; then
    python3 -m venv "$VENV" >&2
    "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check "fmpy==$FMPY_VERSION" >&2
fi
echo "$PWD/$VENV/bin/python"
