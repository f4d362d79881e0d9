#!/usr/bin/env bash
# The bash completion of the programs (tools/completion/handeye), run as bash
# runs it: COMP_WORDS and COMP_CWORD set, the completion function called,
# COMPREPLY read. The words come from each program's own parser.
set -euo pipefail
build=$1 source_dir=$2 cmake=${3:-cmake}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# Installed as bash-completion looks for it: under each program's name, the
# programs beside it; completed with the installed programs.
# The runtime component alone: the programs, their plugins and libraries.
"$cmake" --install "$build" --prefix "$work/prefix" --component runtime >/dev/null
for p in handeye handeyed handeye-learn handeye-bench handeye-experiment handeye-view handeye-servo \
  handeye-servo-emulator handeye-calibrate; do
  [ -f "$work/prefix/share/bash-completion/completions/$p" ] || { echo "FAIL: no completion installed for $p"; exit 1; }
  [ -x "$work/prefix/bin/$p" ] || { echo "FAIL: $p not installed"; exit 1; }
done
export PATH="$work/prefix/bin:$PATH"
# shellcheck source=/dev/null
source "$work/prefix/share/bash-completion/completions/handeye"
mkdir "$work/files"
touch "$work/files/view.jpg" "$work/files/other.txt"
cd "$work/files"

fails=0
# complete WORD... : the words offered for the last one
complete_words() {
  COMP_WORDS=("$@")
  COMP_CWORD=$((${#COMP_WORDS[@]} - 1))
  COMPREPLY=()
  _handeye_complete
  printf '%s\n' "${COMPREPLY[@]}" | sort | tr '\n' ' ' | sed 's/ $//'
}
expect() {  # expect "WANTED" WORD...
  local want=$1
  shift
  local got
  got=$(complete_words "$@")
  if [[ $got != "$want" ]]; then
    echo "FAIL: '$*' completes to '$got', not '$want'"
    fails=$((fails + 1))
  fi
}
expect_has() {  # expect_has WORD WORD...: the completions include the first
  local want=$1
  shift
  local got
  got=" $(complete_words "$@") "
  if [[ $got != *" $want "* ]]; then
    echo "FAIL: '$*' completes to '$got', without '$want'"
    fails=$((fails + 1))
  fi
}

expect "reach reject release reload" handeye re
expect_has status handeye ""
expect_has workspace handeye ""
expect "set" handeye learner ""
expect "--goal-timeout" handeye reach 0.3 0 0.1 --g
# The program's own options after a command (they go through to it).
expect "--domain" handeye reach --dom
expect "--json" handeye watch --js
expect "$work/files/view.jpg" handeye camera --out "$work/files/v"
expect "--fixations-only" handeye babble 10 --f
expect "debug" handeyed --log-level d
expect "debug error info warning" handeyed --log-level ""
expect "--check-config" handeyed --check
expect "learner" handeye-bench le
expect "--models" handeye-bench reachability --m
expect "info" handeye-learn i
expect "--learner" handeye-learn train --le
expect "detour" handeye-experiment --only de
expect "--bind" handeye-view --b
expect "probe sweep" handeye-servo ""
expect "maestro ssc32" handeye-servo probe /dev/ttyUSB0 --protocol ""
expect "head stereo synthesize" handeye-calibrate ""
expect "--link" handeye-servo-emulator --l
# Each option once, a command's and its program's together.
dups=$(complete_words handeye reach -- | tr ' ' '\n' | sort | uniq -d)
[[ -z $dups ]] || { echo "FAIL: 'handeye reach --' offers twice: $dups"; fails=$((fails + 1)); }
# A value an option takes is not a command.
expect "" handeye --domain st

# Every command `handeye --help` lists is offered.
listed=$(handeye --help | sed -n '/^Commands:/,/^$/p' | awk 'NF && !/:$/ {print $1}' | sort | tr '\n' ' ' | sed 's/ $//')
offered=$(complete_words handeye "")
[[ $listed == "$offered" ]] || { echo "FAIL: --help lists '$listed', completion offers '$offered'"; fails=$((fails + 1)); }

[[ $fails -eq 0 ]] || exit 1
echo "completion: ok"
