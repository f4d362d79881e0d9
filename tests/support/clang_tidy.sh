#!/usr/bin/env bash
# clang-tidy over the host and the shipped plugins, with the repository's
# .clang-tidy; any finding fails.
set -euo pipefail
src=$1 build=$2
command -v clang-tidy >/dev/null || { echo "clang-tidy not installed"; exit 1; }
cd "$src"
out=$(clang-tidy -p "$build" --quiet core/src/*.cpp plugins/*/*/*.cpp 2>&1 | grep -E "(warning|error):" || true)
if [ -n "$out" ]; then
  echo "$out"
  exit 1
fi
echo "clang-tidy: clean"
