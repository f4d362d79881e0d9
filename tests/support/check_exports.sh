#!/usr/bin/env bash
# Every shipped plugin exports handeye_plugin_entry and nothing else.
set -euo pipefail
dir=$1
status=0
shopt -s nullglob
plugins=("$dir"/*.so)
[ ${#plugins[@]} -gt 0 ] || { echo "no plugins in $dir"; exit 1; }
for so in "${plugins[@]}"; do
  exported=$(nm -D --defined-only "$so" | awk '{print $3}' | sort)
  if [ "$exported" != "handeye_plugin_entry" ]; then
    echo "FAIL $so exports: $(echo $exported | tr '\n' ' ')"
    status=1
  else
    echo "ok   $so"
  fi
done
exit $status
