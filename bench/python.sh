#!/usr/bin/env bash
# The Python benchmark (bench/python.py): builds the ergc wheel, installs it into bench/.venv
# next to the pinned peers of bench/requirements.txt (set up as bench/run.sh does), and writes
# bench/results-python.md. Not part of CI or the tests.
set -u
cd "$(dirname "$0")/.."
if [ ! -x bench/.venv/bin/python ]; then
    echo "bench: run bench/run.sh once first (it creates bench/.venv with the peers)" >&2
    exit 1
fi
bench/.venv/bin/pip install -q "maturin==1.16.*" || exit 1
bench/.venv/bin/maturin build --release --quiet -m crates/ergc-python/Cargo.toml -o target/wheels -i bench/.venv/bin/python || exit 1
bench/.venv/bin/pip install -q --force-reinstall --no-deps target/wheels/ergc-*-abi3-*.whl || exit 1
exec bench/.venv/bin/python bench/python.py
