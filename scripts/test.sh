#!/usr/bin/env bash
# Installs what is needed and runs every test: the Rust core's `cargo test`, then pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${GRASP6D_VENV:-$HOME/.venvs/grasp6d}"
bash scripts/setup-venv.sh
# --release: reuse the optimised build that the install step just made (same profile and features)
cargo test --workspace --locked --release
set +e
"$VENV/bin/python" -m pytest -q -p no:cacheprovider tests "$@"
rc=$?
set -e
if [ "$rc" -eq 5 ]; then
    echo "pytest collected no tests: failing on purpose" >&2
    exit 1
fi
exit "$rc"
