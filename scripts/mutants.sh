#!/usr/bin/env bash
# Mutation check: each tests/mutants/*.mutant plants one small bug in a scratch copy of the
# tree, rebuilds what the named tests run, and runs those tests (ctest -R): a failure is
# "killed", a pass is "survived". Not part of CI (a build per mutant); see tests/mutants/README.md.
#
#   scripts/mutants.sh                     every mutant
#   scripts/mutants.sh NAME|FILE...        those mutants (NAME: tests/mutants/NAME.mutant)
#   scripts/mutants.sh --list              the mutants, what each breaks and its tests
#   scripts/mutants.sh --check             parse every mutant and check it applies (no build)
#
# Options: -j N (build and ctest jobs, default 2), --no-baseline (skip running the named tests
# on the unmutated tree first). Environment: MUTANTS_DIR (scratch, default build/mutants: the
# copy of the tree in tree/ with its warm build in tree/build/release, logs in logs/),
# MUTANTS_TIMEOUT (seconds per test, default 900), PYTHON (default /usr/bin/python3).
# Be kind to shared machines: `nice -n 10 scripts/mutants.sh`.
#
# Exit status: 0 when every mutant was killed; 1 when one survived, did not apply, did not
# build or names no test; 2 on a usage error or when the named tests fail unmutated.
{ # the whole script is read before it runs: editing it during a run is safe
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
python="${PYTHON:-/usr/bin/python3}"
jobs=2
baseline=1
mode=run
names=()
while [ $# -gt 0 ]; do
  case "$1" in
    -j) jobs="${2:?-j needs a number}"; shift 2 ;;
    -j*) jobs="${1#-j}"; shift ;;
    --no-baseline) baseline=0; shift ;;
    --list) mode=list; shift ;;
    --check) mode=check; shift ;;
    -h|--help) sed -n '2,19p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) echo "mutants.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
    *) names+=("$1"); shift ;;
  esac
done
case "$jobs" in ''|*[!0-9]*) echo "mutants.sh: -j: expected a positive integer, got '$jobs'" >&2; exit 2 ;; esac

scratch="${MUTANTS_DIR:-$repo/build/mutants}"
tree="$scratch/tree"
build="$tree/build/release"
logs="$scratch/logs"
timeout="${MUTANTS_TIMEOUT:-900}"

# The mutant files, in name order.
files=()
if [ ${#names[@]} -eq 0 ]; then
  for f in "$repo"/tests/mutants/*.mutant; do [ -e "$f" ] && files+=("$f"); done
else
  for n in "${names[@]}"; do
    if [ -f "$n" ]; then files+=("$(cd "$(dirname "$n")" && pwd)/$(basename "$n")")
    elif [ -f "$repo/tests/mutants/$n.mutant" ]; then files+=("$repo/tests/mutants/$n.mutant")
    elif [ -f "$repo/tests/mutants/$n" ]; then files+=("$repo/tests/mutants/$n")
    else echo "mutants.sh: no mutant '$n' (expected tests/mutants/$n.mutant)" >&2; exit 2
    fi
  done
fi
[ ${#files[@]} -gt 0 ] || { echo "mutants.sh: no mutants in tests/mutants/" >&2; exit 2; }

# The small jobs bash does badly, in Python: parse a mutant, sync the scratch tree, apply
# and restore, read ctest's test list.
tool() {
  "$python" - "$@" <<'PY'
import json, os, shutil, subprocess, sys

def parse(path):
    """file/what/tests from the header; the find and replace blocks as whole lines."""
    text = open(path, encoding="utf-8").read().split("\n")
    header, find, replace, block = {}, [], [], None
    for number, line in enumerate(text, 1):
        if line.rstrip() == "--- find" and block is None:
            block = find
        elif line.rstrip() == "--- replace" and block is find:
            block = replace
        elif block is None:
            if not line.strip() or line.lstrip().startswith("#"):
                continue
            key, sep, value = line.partition(":")
            if not sep or key.strip() not in ("file", "what", "tests"):
                sys.exit(f"{path}:{number}: expected 'file:', 'what:', 'tests:' or '--- find', got '{line}'")
            header[key.strip()] = value.strip()
        else:
            block.append(line)
    for key in ("file", "what", "tests"):
        if not header.get(key):
            sys.exit(f"{path}: expected a non-empty '{key}:' line")
    if block is not replace:
        sys.exit(f"{path}: expected a '--- find' block followed by a '--- replace' block")
    while find and not find[-1].strip(): find.pop()
    while replace and not replace[-1].strip(): replace.pop()
    if not find:
        sys.exit(f"{path}: the '--- find' block is empty")
    f = "\n".join(find) + "\n"
    r = "\n".join(replace) + "\n" if replace else ""
    if f == r:
        sys.exit(f"{path}: find and replace are the same text")
    return header, f, r

def occurrences(content, find):
    """Where `find` starts at the start of a line."""
    padded, needle, at, out = "\n" + content, "\n" + find, 0, []
    while (i := padded.find(needle, at)) >= 0:
        out.append(i)
        at = i + 1
    return out

cmd = sys.argv[1]
if cmd == "field":  # field MUTANT KEY
    header, _, _ = parse(sys.argv[2])
    print(header[sys.argv[3]])
elif cmd == "apply":  # apply MUTANT ROOT BACKUP: mutate ROOT/file, keep the original in BACKUP
    header, find, replace = parse(sys.argv[2])
    target = os.path.join(sys.argv[3], header["file"])
    if not os.path.isfile(target):
        sys.exit(f"does not apply: {header['file']} is not in the tree")
    content = open(target, encoding="utf-8").read()
    hits = occurrences(content, find)
    if len(hits) != 1:
        sys.exit(f"does not apply: find text occurs {len(hits)} times in {header['file']} (expected once, whole lines)")
    print(f"{header['file']}:{content.count(chr(10), 0, hits[0]) + 1}")
    if len(sys.argv) > 4:
        shutil.copyfile(target, sys.argv[4])
        with open(target, "w", encoding="utf-8") as out:
            out.write(content[:hits[0]] + replace + content[hits[0] + len(find):])
elif cmd == "restore":  # restore BACKUP TARGET: a fresh mtime, so make rebuilds what the mutant built
    shutil.copyfile(sys.argv[2], sys.argv[3])
    os.remove(sys.argv[2])
elif cmd == "sync":  # sync REPO TREE: the repo's files (tracked and untracked, not ignored) into TREE
    repo, tree = sys.argv[2], sys.argv[3]
    listed = subprocess.run(["git", "-C", repo, "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                            check=True, capture_output=True).stdout.decode().split("\0")
    listed = sorted({p for p in listed if p and os.path.isfile(os.path.join(repo, p))})
    manifest = os.path.join(tree, ".mutants-manifest")
    old = set(open(manifest).read().split("\0")) - {""} if os.path.exists(manifest) else set()
    copied = 0
    for p in listed:
        src, dst = os.path.join(repo, p), os.path.join(tree, p)
        with open(src, "rb") as s:
            data = s.read()
        if os.path.isfile(dst):
            with open(dst, "rb") as d:
                if d.read() == data:
                    continue  # same bytes: keep the mtime, so nothing rebuilds
        os.makedirs(os.path.dirname(dst), exist_ok=True)
        with open(dst, "wb") as d:  # a fresh mtime: make rebuilds what depends on it
            d.write(data)
        shutil.copymode(src, dst)
        copied += 1
    for p in sorted(old - set(listed)):
        if os.path.isfile(os.path.join(tree, p)):
            os.remove(os.path.join(tree, p))
    with open(manifest, "w") as m:
        m.write("\0".join(listed))
    print(copied)
elif cmd in ("tests", "numbers"):  # tests|numbers BUILD REGEX...: of the tests any REGEX selects,
    # "tests": "count target..." ("*": build all); "numbers": ctest's -I list of their numbers
    build, regexes = sys.argv[2], sys.argv[3:]
    def listed(*selection):
        shown = subprocess.run(["ctest", "--test-dir", build, "-N", *selection, "--show-only=json-v1"],
                               check=True, capture_output=True, text=True).stdout
        return json.loads(shown).get("tests", [])
    # One ctest -R per regex (CMake's regex allows few groups, so no union regex).
    selected = {t["name"]: t for regex in regexes for t in listed("-R", regex)}
    if cmd == "numbers":
        number = {t["name"]: i + 1 for i, t in enumerate(listed())}
        print(",".join(["0", "0", "0"] + [str(number[n]) for n in sorted(selected, key=number.get)]))
        sys.exit(0)
    targets = set()
    for t in selected.values():
        command = t.get("command") or [""]
        exe = os.path.realpath(command[0]) if command[0] else ""
        name = os.path.basename(exe)
        # A gtest binary not built yet is one placeholder test TARGET_NOT_BUILT (no command);
        # a binary in the build tree is its target's name; anything else (cmake -P, bash):
        # build everything.
        if t["name"].endswith("_NOT_BUILT"):
            targets.add(t["name"][: -len("_NOT_BUILT")])
        elif exe.startswith(os.path.realpath(build) + os.sep):
            targets.add(name)
        else:
            targets.add("*")
    print(len(selected), *(["*"] if "*" in targets else sorted(targets)))
PY
}

if [ "$mode" = list ]; then
  for f in "${files[@]}"; do
    printf '%-34s %s\n%-34s   file: %s  tests: %s\n' "$(basename "$f" .mutant)" "$(tool field "$f" what)" "" \
      "$(tool field "$f" file)" "$(tool field "$f" tests)"
  done
  exit 0
fi
if [ "$mode" = check ]; then
  bad=0
  for f in "${files[@]}"; do
    if msg=$(tool apply "$f" "$repo" 2>&1); then echo "applies  $(basename "$f" .mutant) at $msg"
    else echo "FAILS    $(basename "$f" .mutant): $msg"; bad=1
    fi
  done
  exit $bad
fi

mkdir -p "$tree" "$logs"
stage() { echo "== [$(date -u +%H:%M:%S)] $*"; }
updated=$(tool sync "$repo" "$tree")
stage "scratch copy $tree ($updated files updated)"
export CCACHE_BASEDIR="$tree"
# A scratch build another generator configured (the presets were Unix Makefiles before Ninja):
# configured afresh, as CMake refuses to switch generators in place.
if [ -f "$tree/build/release/CMakeCache.txt" ] &&
  ! grep -qx 'CMAKE_GENERATOR:INTERNAL=Ninja' "$tree/build/release/CMakeCache.txt"; then
  rm -rf "$tree/build/release/CMakeCache.txt" "$tree/build/release/CMakeFiles"
fi
(cd "$tree" && cmake --preset release >"$logs/configure.log" 2>&1) ||
  { echo "mutants.sh: configure failed: $logs/configure.log" >&2; exit 2; }

# build_for LOG REGEX...: build what the tests matching a REGEX run (everything when one of
# them is not a build-tree binary).
build_for() {
  local log="$1" info count targets=() regex
  shift
  # A regex that matches no test yet (a test new since its binary was last built is not in its
  # list): everything, so the lists are current.
  for regex in "$@"; do
    if [ "$(test_count "$regex")" = 0 ]; then
      cmake --build "$build" -j "$jobs" >>"$log" 2>&1
      return
    fi
  done
  info=$(tool tests "$build" "$@") || return 1
  read -r count info <<<"$info"
  read -r -a targets <<<"$info"
  if [ ${#targets[@]} -eq 0 ] || [ "${targets[0]}" = "*" ]; then
    cmake --build "$build" -j "$jobs" >>"$log" 2>&1
  else
    cmake --build "$build" -j "$jobs" --target "${targets[@]}" >>"$log" 2>&1
  fi
}
test_count() { local info; info=$(tool tests "$build" "$@"); echo "${info%% *}"; }
run_tests() {
  ctest --test-dir "$build" -R "$1" -j "$jobs" --timeout "$timeout" --no-tests=error --output-on-failure "${@:2}"
}

# The first build of the scratch tree: the test binaries (gtest's test lists exist once
# they are built), nothing else.
first=()
read -r -a first <<<"$(tool tests "$build" '_NOT_BUILT$' | cut -s -d' ' -f2-)"
if [ ${#first[@]} -gt 0 ]; then
  stage "first build of the scratch tree: ${first[*]} (log: $logs/build.log)"
  cmake --build "$build" -j "$jobs" --target "${first[@]}" >"$logs/build.log" 2>&1 ||
    { echo "mutants.sh: the unmutated tree does not build: $logs/build.log" >&2; exit 2; }
fi

# Build what the named tests run (so their list is current), then run them unmutated: a
# mutant is killed only by tests that pass without it.
regexes=()
for f in "${files[@]}"; do regexes+=("$(tool field "$f" tests)"); done
: >"$logs/baseline.log"
build_for "$logs/baseline.log" "${regexes[@]}" ||
  { echo "mutants.sh: the unmutated tree does not build: $logs/baseline.log" >&2; exit 2; }
if [ "$baseline" = 1 ]; then
  stage "baseline: the named tests on the unmutated tree ($(test_count "${regexes[@]}") tests; log: $logs/baseline.log)"
  ctest --test-dir "$build" -I "$(tool numbers "$build" "${regexes[@]}")" -j "$jobs" --timeout "$timeout" \
    --no-tests=error --output-on-failure >>"$logs/baseline.log" 2>&1 ||
    { echo "mutants.sh: the named tests fail on the unmutated tree (fix them first): $logs/baseline.log" >&2
      grep -E '^\s*[0-9]+/[0-9]+ Test +#[0-9]+: .*\*\*\*' "$logs/baseline.log" >&2 || true
      exit 2; }
fi

backup="$scratch/original.bak"
restore_target=""
cleanup() { if [ -n "$restore_target" ] && [ -f "$backup" ]; then tool restore "$backup" "$restore_target"; fi; }
trap cleanup EXIT
trap 'exit 130' INT TERM

killed=0 survived=0 broken=0
rows=()
for f in "${files[@]}"; do
  name=$(basename "$f" .mutant)
  log="$logs/$name.log"
  : >"$log"
  regex=$(tool field "$f" tests 2>>"$log") || { rows+=("bad-file|$name|$(tail -1 "$log")"); broken=$((broken + 1)); continue; }
  file=$(tool field "$f" file)
  stage "$name: $(tool field "$f" what)"
  count=$(test_count "$regex")
  if [ "$count" = 0 ]; then
    rows+=("no-tests|$name|tests: '$regex' matches no test (ctest -N -R)"); broken=$((broken + 1)); continue
  fi
  if ! msg=$(tool apply "$f" "$tree" "$backup" 2>&1); then
    rows+=("not-applied|$name|$msg"); broken=$((broken + 1)); echo "   not applied: $msg"; continue
  fi
  echo "   at $msg; tests: $regex ($count)"
  restore_target="$tree/$file"
  start=$SECONDS
  if ! build_for "$log" "$regex"; then
    status="not-built"; detail="the mutant does not compile (log: $log)"; broken=$((broken + 1))
  elif run_tests "$regex" >>"$log" 2>&1; then
    status="SURVIVED"; detail="$count tests pass"; survived=$((survived + 1))
  else
    failed=$(grep -cE '^\s*[0-9]+/[0-9]+ Test +#[0-9]+: .*\*\*\*' "$log" || true)
    first=$(grep -m1 -E '^\s*[0-9]+/[0-9]+ Test +#[0-9]+: .*\*\*\*' "$log" | sed -E 's/.*Test +#[0-9]+: ([^ ]+).*/\1/' || true)
    status="killed"; detail="$failed of $count tests fail, e.g. ${first:-?}"; killed=$((killed + 1))
  fi
  tool restore "$backup" "$restore_target"
  restore_target=""
  rows+=("$status|$name|$detail ($((SECONDS - start)) s)")
  echo "   $status: $detail"
done

echo
printf '%-12s %-34s %s\n' result mutant detail
for r in "${rows[@]}"; do
  IFS='|' read -r status name detail <<<"$r"
  printf '%-12s %-34s %s\n' "$status" "$name" "$detail"
done
total=${#files[@]}
echo "killed $killed of $total ($((total ? 100 * killed / total : 0)) %); survived $survived; did not run $broken"
[ "$survived" -eq 0 ] && [ "$broken" -eq 0 ] && exit 0
exit 1
}
