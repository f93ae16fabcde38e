# bash completion for dcoupling.
#   source completion/dcoupling.bash     (cmake --install puts it where bash-completion finds it)
# Verbs and flags come from the program's own --help (its verbs: apps/commands/verbs.cpp), so a
# new verb or flag completes without editing this file (and a program that cannot run completes
# no verb); the values of the flags below are listed here (and CLI11's {a,b} sets
# in --help are read as well). Everything else completes as a file name.

# Values of flags that take one of a few words (the formation laws, --law, come from the
# CLI11 set in --help: their list is control/formation_laws.hpp).
_dcoupling_flag_values() {
  case "$1" in
    --figures) echo "all png svg none" ;;
    --precision) echo "float double" ;;
    --integrator) echo "euler rk4" ;;
    --dimension) echo "2 3" ;;
    --keys) echo "common homing formation" ;;
  esac
}

# "--help" lines of one verb -> "FLAG VALUE?" per flag name ("1": the flag takes a value).
# CLI11 prints "  -q,--quiet   text" for a switch and "  --out TEXT   text" for an option.
_dcoupling_flags() {
  "$1" "$2" --help 2>/dev/null | sed -n -e 's/^  \(-[^ ]*\) [^ ].*/\1 1/p' -e 's/^  \(-[^ ]*\)\(  .*\)\{0,1\}$/\1 0/p' |
    while read -r names takes; do
      for n in ${names//,/ }; do echo "$n $takes"; done
    done
}

_dcoupling() {
  local cur="${COMP_WORDS[COMP_CWORD]}" prev="" cmd="${COMP_WORDS[0]}"
  [ "$COMP_CWORD" -gt 0 ] && prev="${COMP_WORDS[COMP_CWORD - 1]}"
  COMPREPLY=()
  command -v "$cmd" >/dev/null 2>&1 || cmd=dcoupling

  if [ "$COMP_CWORD" -eq 1 ]; then
    local verbs
    verbs=$("$cmd" --help 2>/dev/null | sed -n '/^Subcommands:/,/^$/s/^  \([a-z][a-z0-9-]*\) .*/\1/p')
    mapfile -t COMPREPLY < <(compgen -W "$verbs --help --version" -- "$cur")
    return 0
  fi

  local verb="${COMP_WORDS[1]}" flags
  flags=$(_dcoupling_flags "$cmd" "$verb")

  # The value of the previous flag: a listed one, or any flag --help shows with a value.
  local values=""
  [[ "$prev" == -* ]] && values=$(_dcoupling_flag_values "$prev")
  if [ -n "$values" ] || { [[ "$prev" == -* ]] && grep -qx -- "$prev 1" <<<"$flags"; }; then
    if [ -z "$values" ]; then  # a set printed by CLI11: "--law TEXT:{distance-coupled,gradient}"
      values=$("$cmd" "$verb" --help 2>/dev/null | grep -E -- "(^ *|,)${prev}( |,)" | sed -n 's/.*:{\([^}]*\)}.*/\1/p' | tr ',' ' ')
    fi
    if [ -n "$values" ]; then
      mapfile -t COMPREPLY < <(compgen -W "$values" -- "$cur")
    else
      compopt -o filenames 2>/dev/null
      mapfile -t COMPREPLY < <(compgen -f -- "$cur")
    fi
    return 0
  fi

  if [[ "$cur" == -* ]]; then
    mapfile -t COMPREPLY < <(compgen -W "$(cut -d' ' -f1 <<<"$flags")" -- "$cur")
    return 0
  fi

  # Positionals: new's task, else a file (scenario, or - for standard input).
  if [ "$verb" = new ]; then
    mapfile -t COMPREPLY < <(compgen -W "homing formation" -- "$cur")
    return 0
  fi
  compopt -o filenames 2>/dev/null
  mapfile -t COMPREPLY < <(compgen -f -- "$cur")
  return 0
}

# The installed name, and the program in a build tree as typed from the source folder (the
# two presets' paths, with and without ./). Another path: complete -F _dcoupling PATH.
complete -F _dcoupling dcoupling ./build/app/apps/dcoupling build/app/apps/dcoupling \
  ./build/release/apps/dcoupling build/release/apps/dcoupling
