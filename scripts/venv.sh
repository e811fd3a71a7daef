# Sourced by setup-venv.sh and test.sh: `make_venv DIR` makes a virtual environment at DIR with
# uv in it, and sets PY and UV. uv keeps its package cache (~/.cache/uv, or UV_CACHE_DIR), so
# torch and the rest are downloaded once per machine; pip's cache does the same for uv itself.
make_venv() {
    python3 -m venv "$1"
    "$1/bin/python" -m pip install -q --disable-pip-version-check uv
    PY="$1/bin/python"
    UV="$1/bin/uv"
    export VIRTUAL_ENV="$1"
}
