#!/usr/bin/env bash
# One command for the side-by-side benchmark: sets up bench/.venv with the pinned tools
# of bench/requirements.txt, builds ergc in release mode, writes the traces, runs every tool on the
# same work and writes bench/results.md and bench/scaling.svg. Not part of CI or the tests.
#
#   bench/run.sh            the full run (about 10–20 minutes on a quiet 2-core machine)
#   BENCH_QUICK=1 bench/run.sh   8,001 samples only
#   BENCH_REPS=N, BENCH_RTAMT_BUDGET=SECONDS   see bench/run.py
#
# A tool that does not install is reported as "not installed" in the table (with the reason);
# the script never fills in a number it did not measure.
set -u
cd "$(dirname "$0")/.."
mkdir -p bench/out

# stlrom needs Python >= 3.12 and builds from source with bison and flex.
PY=""
for cand in python3.13 python3.12 "$(command -v pyenv >/dev/null 2>&1 && echo "$(pyenv root)/versions/3.12.1/bin/python3.12")" python3; do
    if [ -n "$cand" ] && command -v "$cand" >/dev/null 2>&1; then
        if "$cand" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 12) else 1)' 2>/dev/null; then PY="$cand"; break; fi
        [ -z "$PY" ] && FALLBACK="$cand"
    fi
done
if [ -z "$PY" ]; then
    PY="${FALLBACK:-python3}"
    echo "bench: no Python >= 3.12 found; using $PY (stlrom and jax will not install: their rows will say so)" >&2
fi

if ! command -v bison >/dev/null || ! command -v flex >/dev/null; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        echo "bench: installing bison and flex (stlrom builds with them)" >&2
        (apt-get update -qq && apt-get install -y -qq bison flex) >bench/out/apt.log 2>&1 || echo "bench: apt-get failed (see bench/out/apt.log); stlrom may not build" >&2
    else
        echo "bench: bison/flex missing and cannot apt-get them; stlrom may not build" >&2
    fi
fi

if [ ! -x bench/.venv/bin/python ]; then
    "$PY" -m venv bench/.venv || { echo "bench: cannot create bench/.venv with $PY" >&2; exit 1; }
fi
# One requirement at a time, so that one tool that fails to install leaves the others measured.
: >bench/out/pip.log
grep -v '^\s*#' bench/requirements.txt | grep -v '^\s*$' | while read -r req; do
    # shellcheck disable=SC2086 # a line may name several packages that go together
    if ! bench/.venv/bin/pip install -q $req >>bench/out/pip.log 2>&1; then
        echo "bench: could not install $req (see bench/out/pip.log); its rows will say not installed" >&2
    fi
done

cargo build --release --bin ergc --example bench_ergc || { echo "bench: cargo build failed" >&2; exit 1; }
# The controller's per-step latency from Python (bench/controller.py → bench/results-controller.md),
# with the ergc wheel installed into bench/.venv as bench/python.sh does; the Rust side is the
# divan bench `cargo bench --bench simulate -- controller_step`.
if bench/.venv/bin/pip install -q "maturin==1.16.*" >>bench/out/pip.log 2>&1 \
    && bench/.venv/bin/maturin build --release --quiet -m crates/ergc-python/Cargo.toml -o target/wheels -i bench/.venv/bin/python \
    && bench/.venv/bin/pip install -q --force-reinstall --no-deps target/wheels/ergc-*-abi3-*.whl; then
    bench/.venv/bin/python bench/controller.py || echo "bench: bench/controller.py failed" >&2
else
    echo "bench: could not build the ergc wheel; bench/results-controller.md not written" >&2
fi
exec bench/.venv/bin/python bench/run.py
