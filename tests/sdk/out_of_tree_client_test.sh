#!/usr/bin/env bash
# Installs only the client library from the build tree into a scratch
# prefix, builds an example program against it with
# find_package(handeye COMPONENTS client), and runs it against a daemon on
# the simulated robot: a reach goal, its progress and its end.
set -euo pipefail
build=$1 example=$2 source=$3 cmake=${4:-cmake}
work=$(mktemp -d)
pid=""
trap '[ -n "$pid" ] && kill -TERM $pid 2>/dev/null; rm -rf "$work"' EXIT
domain=231  # tests/CMakeLists.txt

"$cmake" --install "$build" --prefix "$work/prefix" --component client >/dev/null
[ -f "$work/prefix/include/handeye/client.hpp" ] || { echo "FAIL: no client.hpp installed"; exit 1; }
[ ! -e "$work/prefix/include/handeye/plugin.hpp" ] || { echo "FAIL: the client component installed the SDK"; exit 1; }
"$cmake" -S "$example" -B "$work/build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$work/prefix" >"$work/configure.log" || { cat "$work/configure.log"; exit 1; }
"$cmake" --build "$work/build" >"$work/build.log" || { cat "$work/build.log"; exit 1; }

xml="$source/etc/cyclonedds.xml"
export HANDEYE_DDS_CONFIG="$xml" CYCLONEDDS_URI="file://$xml"
# No daemon yet: the program says so.
set +e
"$work/build/reach_goal" 0.3 0.05 0.12 --domain $domain >"$work/none.log" 2>&1
rc=$?
set -e
[ $rc -eq 3 ] && grep -q "no daemon on domain $domain" "$work/none.log" || {
  cat "$work/none.log"; echo "FAIL: without a daemon (exit $rc)"; exit 1; }

sed -e "s|plugin_path: \[\]|plugin_path: [$build/lib/handeye/plugins]|" \
    -e "s|world: worlds/babble.yaml|world: $source/etc/worlds/babble.yaml|" \
    -e "s|config: cyclonedds.xml|config: $xml|" "$source/etc/experiment.yaml" >"$work/handeyed.yaml"
"$build/bin/handeyed" --config "$work/handeyed.yaml" --domain $domain --state-dir "$work/state" \
  >"$work/daemon.log" 2>&1 &
pid=$!
"$work/build/reach_goal" 0.3 0.05 0.12 --domain $domain >"$work/reach.log" 2>&1 || true
cat "$work/reach.log"
grep -q "^daemon 0\.1\.0, running" "$work/reach.log" || { echo "FAIL: no status"; exit 1; }
# Nothing is learned yet: the reach ends with the daemon's reason.
grep -Eq "^(failed|rejected): reach: .+" "$work/reach.log" || { echo "FAIL: no end with a reason"; exit 1; }
grep -q "reach request .* from client 'client-" "$work/daemon.log" || {
  cat "$work/daemon.log"; echo "FAIL: the daemon did not log the command"; exit 1; }
kill -TERM $pid
wait $pid
pid=""
echo "out-of-tree client: ok"
