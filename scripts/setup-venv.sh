#!/usr/bin/env bash
# Installs grasp6d, as a user would (`pip install .`: the Rust extension built in release by
# maturin), into a virtual environment that persists: ~/.venvs/grasp6d, or GRASP6D_VENV.
# Made on first use; later runs reinstall the package into it. Extras: GRASP6D_EXTRAS=bench,ray.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
VENV="${GRASP6D_VENV:-$HOME/.venvs/grasp6d}"
source "$ROOT/scripts/venv.sh"
if [ -x "$VENV/bin/uv" ]; then
    PY="$VENV/bin/python" UV="$VENV/bin/uv"
    export VIRTUAL_ENV="$VENV"
else
    make_venv "$VENV"
fi
spec="$ROOT"
[ -z "${GRASP6D_EXTRAS:-}" ] || spec="$ROOT[$GRASP6D_EXTRAS]"
# --reinstall-package: rebuild grasp6d even when its version has not changed
"$UV" pip install -q --python "$PY" --reinstall-package grasp6d "$spec"
echo "grasp6d installed in $VENV"
