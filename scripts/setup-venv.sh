#!/usr/bin/env bash
# Creates (once) and updates the persistent virtual environment, then builds and installs grasp6d
# into it in editable mode. torch is a large download: the venv lives outside the clone and is
# reused on later runs. Override its place with GRASP6D_VENV.
set -euo pipefail
VENV="${GRASP6D_VENV:-$HOME/.venvs/grasp6d}"
cd "$(dirname "$0")/.."
if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install -q --upgrade pip maturin
# the extension is built in release (rapier is ~100x slower unoptimised); extras: tests
VIRTUAL_ENV="$VENV" "$VENV/bin/python" -m pip install -q --no-build-isolation -e ".[${GRASP6D_EXTRAS:-test}]"
echo "grasp6d installed in $VENV"
