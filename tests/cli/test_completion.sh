#!/usr/bin/env bash
# Sources completion/dcoupling.bash and completes as bash would (COMP_WORDS, COMP_CWORD), with
# the real binary first on PATH. Usage: test_completion.sh SOURCE_DIR BINARY
set -u
source_dir=$1 binary=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/bin" "$work/files/examples"
ln -s "$binary" "$work/bin/dcoupling"
touch "$work/files/examples/homing.yaml" "$work/files/examples/formation.yaml" "$work/files/notes.txt"
export PATH="$work/bin:$PATH"
cd "$work/files"
# shellcheck source=/dev/null
source "$source_dir/completion/dcoupling.bash"

passed=0 failed=0
# complete WORD... -> the sorted candidates for the last word
complete_line() {
  COMP_WORDS=("$@")
  COMP_CWORD=$(($# - 1))
  COMP_LINE="$*"
  COMP_POINT=${#COMP_LINE}
  COMPREPLY=()
  _dcoupling
  printf '%s\n' "${COMPREPLY[@]}" | sort | tr '\n' ' ' | sed 's/ $//'
}
expect() {  # expect "WANTED" WORD...: the candidates are exactly WANTED (sorted, space-separated)
  local wanted=$1
  shift
  local got
  got=$(complete_line "$@")
  if [ "$got" = "$wanted" ]; then passed=$((passed + 1)); else
    failed=$((failed + 1)); echo "FAIL: '$*' completed to '$got', expected '$wanted'"; fi
}
expect_has() {  # expect_has WORD CANDIDATES...: each WORD in the candidates
  local want=$1
  shift
  local got
  got=" $(complete_line "$@") "
  if [[ "$got" == *" $want "* ]]; then passed=$((passed + 1)); else
    failed=$((failed + 1)); echo "FAIL: '$*' completed to '$got', which lacks '$want'"; fi
}

complete -p dcoupling | grep -q _dcoupling || { echo "FAIL: no complete -F _dcoupling"; exit 1; }
# The program in a build tree, as typed from the source folder (README: "from the build tree").
for p in ./build/app/apps/dcoupling build/release/apps/dcoupling; do
  if complete -p "$p" 2>/dev/null | grep -q _dcoupling; then passed=$((passed + 1)); else
    failed=$((failed + 1)); echo "FAIL: no completion registered for $p"; fi
done
mkdir -p build/app/apps
ln -s "$binary" build/app/apps/dcoupling
expect "reproduce" ./build/app/apps/dcoupling rep
expect "gradient" ./build/app/apps/dcoupling new formation --law g
rm -r build
# Verbs, from --help: every verb there, and a prefix narrows them.
verbs=$(dcoupling --help | sed -n '/^Subcommands:/,/^$/s/^  \([a-z][a-z0-9-]*\) .*/\1/p')
[ "$(echo "$verbs" | wc -l)" -ge 8 ] || { echo "FAIL: few verbs in --help: $verbs"; exit 1; }
for v in $verbs; do expect_has "$v" dcoupling ""; done
expect "reproduce" dcoupling rep
expect "calibrate check" dcoupling c
# Flags of each verb: every flag --help prints completes after "--".
for v in $verbs; do
  for flag in $(dcoupling "$v" --help | sed -n 's/^  \(-[^ ]*\).*/\1/p' | tr ',' ' '); do
    [[ "$flag" == --* ]] && expect_has "$flag" dcoupling "$v" --
  done
done
expect "--out" dcoupling run --ou
expect "--quick --quiet" dcoupling reproduce --qu
# Flag values.
expect "2 3" dcoupling new formation --dimension ""
expect "gradient" dcoupling new formation --law g
expect "common formation homing" dcoupling new --keys ""
expect "all none png svg" dcoupling run x.yaml --figures ""
expect "double float" dcoupling export x.yaml --precision ""
expect "euler rk4" dcoupling run x.yaml --integrator ""
# Positionals: new's task, else file names; a flag's file value too.
expect "formation homing" dcoupling new ""
expect "examples" dcoupling run exa
expect "examples/formation.yaml examples/homing.yaml" dcoupling check examples/
expect "notes.txt" dcoupling run x.yaml --out no
# A switch takes no value: after --quick comes a flag or a file, not a value list.
expect "examples" dcoupling reproduce --quick ex

echo "completion: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
