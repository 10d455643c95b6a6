#!/usr/bin/env bash
# The code generation consumers: renders the fixtures with the real `causa`
# binary and runs their consumers on them (pytest): CasADi, SymPy, JAX,
# onnxruntime, fmpy, gcc, node and headless chromium (the html target).
# Installs the pinned consumers (requirements.txt) into target/codegen-venv;
# skips, saying so, when Python or pip cannot provide them.
set -euo pipefail
cd "$(dirname "$0")/../.."

python="${PYTHON:-python3}"
venv=target/codegen-venv
if ! command -v "$python" >/dev/null; then
  echo "codegen consumers: SKIPPED, no $python on PATH"
  exit 0
fi
if [[ ! -x "$venv/bin/python" ]] && ! "$python" -m venv "$venv"; then
  echo "codegen consumers: SKIPPED, $python cannot create a virtual environment"
  exit 0
fi
if ! "$venv/bin/python" -m pip --version >/dev/null 2>&1; then
  echo "codegen consumers: SKIPPED, pip is unavailable in $venv"
  exit 0
fi
if ! "$venv/bin/python" -m pip install -q --disable-pip-version-check -r tests/codegen/requirements.txt; then
  echo "codegen consumers: SKIPPED, pip could not install tests/codegen/requirements.txt"
  exit 0
fi
# The html target's browser test drives Debian's chromium through the
# webview's playwright-core (never a downloaded browser).
if [[ ! -d webview/node_modules/playwright-core ]] && command -v npm >/dev/null; then
  (cd webview && npm ci --no-audit --no-fund --silent) || echo "codegen consumers: webview npm ci failed, the html test will skip"
fi
cargo build -q -p causa-cli
CAUSA_BIN="${CARGO_TARGET_DIR:-$PWD/target}/debug/causa" "$venv/bin/python" -m pytest tests/codegen -q -p no:cacheprovider "$@"
