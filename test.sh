#!/usr/bin/env bash
# The test suite: the Rust tests, then the Python package's (crates/ergc-python/tests) against
# the release `ergc` binary. Needs only Rust, Python 3 and pip: the Python side creates
# target/py-venv (once; pip's cache makes a rerun cheap), builds the abi3 wheel with maturin (in
# the workspace's target dir, so the ergc library built by `cargo test --release` is reused),
# installs it there and runs pytest, which includes mypy's stubtest on the stubs the wheel ships.
#
#   ./test.sh                 everything
#   ./test.sh -p ergc         arguments go to `cargo test --release`; the Python tests still run
#   ERGC_SKIP_PYTHON=1 ./test.sh   the Rust tests only
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")"

cargo test --release "$@"
[ "${ERGC_SKIP_PYTHON:-}" = 1 ] && exit 0

PY="${PYTHON:-python3}"
VENV=target/py-venv
REQS="maturin==1.16.* numpy pytest mypy==2.4.* dask[distributed] mujoco==4.2.0 rotorpy==3.0.0 gymnasium==1.4.0 rtamt==0.4.10 antlr4-python3-runtime==4.7"
if [ ! -x "$VENV/bin/python" ]; then
    echo "== creating $VENV"
    "$PY" -m venv "$VENV"
fi
# Install once per requirement list (the stamp records it).
if [ "$(cat "$VENV/.ergc-reqs" 2>/dev/null)" != "$REQS" ]; then
    echo "== pip install $REQS"
    # shellcheck disable=SC2086 # one word per requirement
    "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check $REQS
    echo "$REQS" >"$VENV/.ergc-reqs"
fi
echo "== maturin build --release (crates/ergc-python), pip install the wheel"
cargo build --release --quiet --bin ergc
rm -rf target/wheels/test
"$VENV/bin/maturin" build --release --quiet -m crates/ergc-python/Cargo.toml -i "$VENV/bin/python" -o target/wheels/test
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps target/wheels/test/ergc-*.whl
echo "== pytest crates/ergc-python/tests"
ERGC_BIN="$PWD/target/release/ergc" "$VENV/bin/python" -m pytest -q crates/ergc-python/tests
