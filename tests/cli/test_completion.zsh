#!/usr/bin/zsh -f
# The zsh completion (completion/_dcoupling) under `zsh -f`: compinit finds it on fpath and
# binds it to dcoupling (#compdef), then _dcoupling is called as the completion system would
# (words, CURRENT, PREFIX) with compadd, _describe and _files replaced by functions that
# record the candidates, so what it offers is checked without a terminal.
# Usage: zsh -f test_completion.zsh SOURCE_DIR BINARY
emulate -L zsh
setopt err_return no_unset pipe_fail
source_dir=$1 binary=$2
work=$(mktemp -d)
trap 'rm -rf $work' EXIT
mkdir -p $work/bin $work/files/examples
ln -s $binary $work/bin/dcoupling
touch $work/files/examples/homing.yaml $work/files/notes.txt
path=($work/bin $path)
cd $work/files

integer passed=0 failed=0
fail() { (( ++failed )); print -r -- "FAIL: $*"; }
ok() { (( ++passed )) }

# Syntax, then compinit from the source tree's completion folder.
zsh -n $source_dir/completion/_dcoupling || { print "FAIL: zsh -n completion/_dcoupling"; exit 1; }
fpath=($source_dir/completion $fpath)
autoload -Uz compinit
compinit -u -d $work/zcompdump
[[ ${_comps[dcoupling]-} == _dcoupling ]] || { print "FAIL: compinit did not bind _dcoupling to dcoupling"; exit 1; }
# ... and to the program by a path (./build/app/apps/dcoupling).
[[ ${_patcomps[*/dcoupling]-} == _dcoupling ]] || { print "FAIL: compinit did not bind _dcoupling to */dcoupling"; exit 1; }

# Recording stand-ins for the completion builtins (functions win over builtins).
typeset -ga offered
compadd() {
  local -a items
  while (( $# )); do
    case $1 in
      -a) items+=(${(P)2}); shift 2 ;;
      --) shift; items+=("$@"); break ;;
      -*) shift ;;
      *) items+=("$1"); shift ;;
    esac
  done
  local item
  for item in $items; do [[ $item == ${PREFIX}* ]] && offered+=($item); done
  return 0
}
_describe() {  # _describe -t TAG DESCRIPTION ARRAY: entries are NAME:DESCRIPTION
  local name
  for name in ${(P)4}; do [[ ${name%%:*} == ${PREFIX}* ]] && offered+=(${name%%:*}); done
  return 0
}
_files() { offered+=(FILES) }

# complete WORD... -> the sorted candidates for the last word
complete_line() {
  local -a words
  words=("$@")
  local CURRENT=$# PREFIX=${@[-1]}
  offered=()
  _dcoupling
  local -a sorted
  sorted=(${(ou)offered})
  print -r -- ${(j: :)sorted}
}
expect() {  # expect "WANTED" WORD...: the candidates are exactly WANTED (sorted)
  local wanted=$1; shift
  local got=$(complete_line "$@")
  [[ $got == $wanted ]] && ok || fail "'$*' completed to '$got', expected '$wanted'"
}
expect_has() {  # expect_has WANT WORD...: WANT is among the candidates
  local want=$1; shift
  local got=" $(complete_line "$@") "
  [[ $got == *" $want "* ]] && ok || fail "'$*' completed to '$got', which lacks '$want'"
}

# Verbs: exactly those of --help.
verbs=(${(f)"$(dcoupling --help | sed -n '/^Subcommands:/,/^$/s/^  \([a-z][a-z0-9-]*\) .*/\1/p')"})
(( ${#verbs} >= 8 )) || { print "FAIL: few verbs in --help: $verbs"; exit 1; }
sorted_verbs=(${(o)verbs})
expect "${(j: :)sorted_verbs}" dcoupling ""
expect "reproduce" dcoupling rep
expect "calibrate check" dcoupling c
# Flags: every flag each verb's --help prints completes after "--" (one completion per verb).
for v in $verbs; do
  got=" $(complete_line dcoupling $v --) "
  for flag in ${(f)"$(dcoupling $v --help | sed -n 's/^  \(-[^ ]*\).*/\1/p' | tr ',' '\n')"}; do
    [[ $flag == --* ]] || continue
    [[ $got == *" $flag "* ]] && ok || fail "'dcoupling $v --' completed to '$got', which lacks '$flag'"
  done
done
expect "--out" dcoupling run --ou
# Flag values.
expect "2 3" dcoupling new formation --dimension ""
expect "gradient" dcoupling new formation --law g
expect "all none png svg" dcoupling run x.yaml --figures ""
expect "double float" dcoupling export x.yaml --precision ""
expect "euler rk4" dcoupling run x.yaml --integrator ""
# Sets CLI11 prints in --help ("--loss TEXT:{huber,cauchy}").
expect "cauchy huber" dcoupling survey --loss ""
expect "off on" dcoupling locate --robust ""
expect "FILES" dcoupling survey --ranges ""
# Positionals: new's task, else file names; a file-valued flag gets files.
expect "formation homing" dcoupling new ""
expect "FILES" dcoupling run exa
expect "FILES" dcoupling run x.yaml --out no
# A switch takes no value: after --quick comes a file, not a value list.
expect "FILES" dcoupling reproduce --quick ex

print "completion (zsh): $passed passed, $failed failed"
(( failed == 0 ))
