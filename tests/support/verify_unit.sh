#!/usr/bin/env bash
# The generated unit passes systemd-analyze verify, with its binary pointed at
# this build's handeyed.
set -euo pipefail
unit=$1 bindir=$2 installed_bindir=$3
command -v systemd-analyze >/dev/null || { echo "systemd-analyze not installed"; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
sed "s|$installed_bindir/handeyed|$bindir/handeyed|g" "$unit" >"$work/handeyed.service"
out=$(systemd-analyze verify "$work/handeyed.service" 2>&1 || true)
if [ -n "$out" ]; then
  echo "$out"
  exit 1
fi
grep -q '^Type=notify$' "$work/handeyed.service"
grep -q '^WatchdogSec=' "$work/handeyed.service"
echo "unit: ok"
