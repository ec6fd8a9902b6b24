#!/usr/bin/env bash
# Every test, Rust and Python, in one command (the README's): the crate's tests, then the
# Python package built from the same crate into a virtual environment under target/
# (its build backend and test tools from the package registry) and its pytest suite,
# which compares it with the command line the first step built.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --release
venv=target/python-venv
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/python" -m pip install -q maturin pytest numpy pandas matplotlib
PATH="$PWD/$venv/bin:$PATH" "$venv/bin/python" -m pip install -q --no-build-isolation --force-reinstall --no-deps ./python
"$venv/bin/python" -m pytest -q python/tests
