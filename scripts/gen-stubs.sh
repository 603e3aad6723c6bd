#!/usr/bin/env bash
# Regenerates the type stubs of the private extension (python/holoscene/_core/*.pyi) with pybind11-stubgen.
# Run after changing a binding; tests/python/test_stubs.py fails when the committed stubs drift.
set -euo pipefail
cd "$(dirname "$0")/.."
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
python3 -m pybind11_stubgen holoscene._core -o "$out" --exit-code
rm -rf python/holoscene/_core
cp -r "$out/holoscene/_core" python/holoscene/_core
echo "stubs written to python/holoscene/_core/"
