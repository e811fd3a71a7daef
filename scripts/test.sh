#!/usr/bin/env bash
# Every check and every test, from scratch, as a stranger's machine would run them (CI runs this:
# .ci/run). Cheapest first:
#   1. a new virtual environment (uv, from its package cache: torch is downloaded once per machine)
#   2. ruff (lint, format), the documentation site (strict), rustfmt, clippy -D warnings
#   3. cargo test (the Rust core)
#   4. the wheel, built by maturin and installed (not an editable checkout)
#   5. mypy on the package and the benchmarks, stubtest of grasp6d._core against the installed extension
#   6. pytest from outside the source tree, against the installed package
#   7. grasp6d demo from the installed wheel, in an empty folder
# Arguments are passed to pytest. GRASP6D_KEEP=1 keeps the scratch folder.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
cd "$ROOT"
WORK="$(mktemp -d "${TMPDIR:-/tmp}/grasp6d-test.XXXXXX")"
[ "${GRASP6D_KEEP:-0}" = 1 ] || trap 'rm -rf "$WORK"' EXIT
step() { printf '\n== %s (at %d s)\n' "$1" "$SECONDS"; }

step "a new virtual environment in $WORK/venv"
source "$ROOT/scripts/venv.sh"
make_venv "$WORK/venv"
"$UV" pip install -q --python "$PY" --group pyproject.toml:dev --group pyproject.toml:docs
BIN="$WORK/venv/bin"

step "ruff"
"$BIN/ruff" check grasp6d tests benchmarks
"$BIN/ruff" format --check grasp6d tests benchmarks
step "the documentation site (mkdocs build --strict: a broken link or a missing docstring fails)"
# not --quiet: it hides the warnings that strict mode turns into a failure
NO_MKDOCS_2_WARNING=1 "$BIN/mkdocs" build --strict --site-dir "$WORK/site"
step "rustfmt"
cargo fmt --all --check
step "clippy"
cargo clippy --workspace --all-targets --locked -- -D warnings

step "cargo test"
cargo test --workspace --locked --release

step "the wheel"
"$BIN/maturin" build --release --locked --quiet --out "$WORK/dist"
WHEEL="$(ls "$WORK"/dist/grasp6d-*.whl)"
"$UV" pip install -q --python "$PY" "grasp6d[test] @ file://$WHEEL"
echo "installed $(basename "$WHEEL")"

step "mypy"
"$PY" -m mypy
step "stubtest"
# from outside the tree, so that grasp6d is the installed package (with its extension)
(cd "$WORK" && "$PY" -m mypy.stubtest grasp6d._core)

step "pytest (installed package, outside the source tree)"
mkdir -p "$WORK/pytest"
set +e
(cd "$WORK/pytest" && GRASP6D_REQUIRE_INSTALLED=1 "$PY" -m pytest -q -p no:cacheprovider --durations=15 "$ROOT/tests" "$@")
rc=$?
set -e
if [ "$rc" -eq 5 ]; then
    echo "pytest collected no tests: failing on purpose" >&2
    exit 1
fi
[ "$rc" -eq 0 ] || exit "$rc"

step "grasp6d demo (installed wheel, empty folder)"
mkdir -p "$WORK/demo"
(cd "$WORK/demo" && "$BIN/grasp6d" demo --out demo-out)
n=$(find "$WORK/demo/demo-out" -name '*.png' | wc -l)
[ "$n" -gt 0 ] || { echo "grasp6d demo drew no pictures" >&2; exit 1; }
echo "the demo drew $n pictures"
step "all checks passed"
