#!/usr/bin/env bash
# clang-tidy over the host and the shipped plugins, with the repository's
# .clang-tidy; any finding fails.
set -euo pipefail
src=$1 build=$2
command -v clang-tidy >/dev/null || { echo "clang-tidy not installed"; exit 1; }
cd "$src"
# One file per clang-tidy, two at a time (it is the slowest test otherwise).
out=$(printf '%s\n' core/src/*.cpp core/client/*.cpp plugins/*/*/*.cpp |
  xargs -P 2 -n 1 clang-tidy -p "$build" --quiet 2>&1 | grep -E "(warning|error):" || true)
if [ -n "$out" ]; then
  echo "$out"
  exit 1
fi
echo "clang-tidy: clean"
