#!/usr/bin/env bash
# End-to-end tests of `causa lsp` with a real LSP client (pytest-lsp, from
# PyPI). Builds the binary, installs pytest-lsp if missing, runs the suite.
# The MSL test runs when CAUSA_MSL points at Modelica 4.1.0.
set -euo pipefail
cd "$(dirname "$0")"
repo="$(cd ../../.. && pwd)"
target="${CARGO_TARGET_DIR:-$repo/target}"
(cd "$repo" && cargo build -q -p causa-cli)
export CAUSA_BIN="${CAUSA_BIN:-$target/debug/causa}"
if ! python3 -c 'import pytest_lsp' 2>/dev/null; then
  python3 -m pip install --quiet 'pytest-lsp>=1.0,<2'
fi
exec python3 -m pytest -q -p no:cacheprovider "$@"
