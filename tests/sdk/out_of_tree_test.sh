#!/usr/bin/env bash
# Installs the SDK from the build tree into a scratch prefix, builds an
# example behaviour and learner against it with find_package(handeye), and has the daemon
# list them, run the behaviour in the daemon and the learner in handeye-learn.
set -euo pipefail
build=$1 example=$2 cmake=${3:-cmake}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

"$cmake" --install "$build" --prefix "$work/prefix" --component sdk >/dev/null
"$cmake" -S "$example" -B "$work/build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$work/prefix" >"$work/configure.log" || { cat "$work/configure.log"; exit 1; }
"$cmake" --build "$work/build" >"$work/build.log" || { cat "$work/build.log"; exit 1; }

listing=$("$build/bin/handeyed" --list-plugins --plugin-path "$work/build/plugins")
echo "$listing"
grep -q "accepted  behaviour  example_counter      1.0.0" <<<"$listing" || {
  echo "FAIL: the out-of-tree plugin was not accepted"; exit 1; }
grep -q "accepted  learner    example_nearest      1.0.0" <<<"$listing" || {
  echo "FAIL: the out-of-tree learner was not accepted"; exit 1; }

# The out-of-tree learner trained, saved, found by its file and used by
# handeye-learn, like a shipped one.
printf 'a,b,y\n0,0,1\n1,0,2\n0,1,3\n' >"$work/train.csv"
printf 'a,b\n0.1,0.1\n0.9,0.2\n' >"$work/query.csv"
"$build/bin/handeye-learn" train --learner example_nearest --data "$work/train.csv" --inputs a,b --outputs y \
  --save "$work/nn.model" --plugin-path "$work/build/plugins" --json >"$work/train.json"
python3 -c 'import json, sys; assert json.load(open(sys.argv[1]))["local_models"] == [3]' "$work/train.json" || { cat "$work/train.json"; echo "FAIL: training"; exit 1; }
"$build/bin/handeye-learn" predict --model "$work/nn.model" --data "$work/query.csv" --out "$work/pred.csv" \
  --plugin-path "$build/lib/handeye/plugins:$work/build/plugins" >/dev/null
[ "$(cut -d, -f3 "$work/pred.csv" | tr '\n' ' ')" = "y_pred 1 2 " ] || {
  cat "$work/pred.csv"; echo "FAIL: out-of-tree predictions"; exit 1; }

# Run it in the daemon for a moment beside the shipped mock hardware.
cat >"$work/handeyed.yaml" <<YAML
daemon:
  plugin_path: [$build/lib/handeye/plugins, $work/build/plugins]
  stats_period_s: 0
executive:
  period_s: 0.001
components:
  - name: arm
    plugin: mock_hardware
    kind: hardware
    params: {joints: [J1], min_position: [-1], max_position: [1], max_velocity: [1]}
  - name: counter
    plugin: example_counter
    kind: behaviour
YAML
"$build/bin/handeyed" --config "$work/handeyed.yaml" >"$work/run.log" 2>&1 &
pid=$!
for _ in $(seq 100); do grep -q "running:" "$work/run.log" && break; sleep 0.05; done
kill -TERM $pid
wait $pid
cat "$work/run.log"
grep -q "counter: active" "$work/run.log" || { echo "FAIL: counter not activated"; exit 1; }
grep -q "counter: finalized" "$work/run.log" || { echo "FAIL: counter not finalized"; exit 1; }
echo "out-of-tree plugin: ok"
