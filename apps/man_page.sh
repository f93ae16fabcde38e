#!/bin/sh
# dcoupling.1 from the program's help: `dcoupling --help` (verbs, examples) is the body, and
# each verb's --help becomes a section, so the page says what the program says.
# Usage: sh man_page.sh HELP2MAN DCOUPLING OUTPUT
set -eu
help2man=$1 program=$2 output=$3
include="$output.include"
{
  echo "[VERB OPTIONS]"
  for verb in $("$program" --help | sed -n '/^Subcommands:/,/^$/s/^  \([a-z][a-z0-9-]*\) .*/\1/p'); do
    echo ".SS \"dcoupling $verb\""
    echo ".nf"
    "$program" "$verb" --help | sed -e 's/\\/\\e/g' -e 's/^\./\\\&./' -e "s|$program|dcoupling|g"
    echo ".fi"
  done
  echo "[SEE ALSO]"
  echo "The README and docs/scenarios.md (every scenario key) of the dcoupling sources."
} >"$include"
"$help2man" --no-info --no-discard-stderr --section 1 \
  --name "distance-coupled position and formation control" --include "$include" --output "$output" "$program"
rm -f "$include"
