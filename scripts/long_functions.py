#!/usr/bin/env python3
"""Lists the functions longer than a limit (default 80 lines), longest first, as
LINES FILE:LINE SIGNATURE, from their first line to their closing brace.

    scripts/long_functions.py [--max N] [FILE...]   (default: the tracked C++ sources)

Braces are matched (string and character literals and // comments skipped); namespace,
class, struct, union and extern "C" bodies are containers (their member functions are
counted one by one), brace initialisers and enums are not functions. A signature spread over
several lines counts from its first. Exit status 1 when a function is over the limit.
"""
import re
import subprocess
import sys

CONTAINER = re.compile(r'^\s*(template\s*<.*>\s*)?(namespace|class|struct|union|extern\s+"C")\b')
DATA = re.compile(r'(=|\benum\b[^(]*|\breturn\b.*)\s*$')


def strip(line):
    line = re.sub(r'"([^"\\]|\\.)*"', '""', line)
    line = re.sub(r"'(\\.|[^'\\])'", "''", line)
    return re.sub(r'//.*', '', line)


def functions(path):
    lines = open(path, errors='replace').read().split('\n')
    stack, found, in_comment = [], [], False
    for i, raw in enumerate(lines):
        code = strip(raw)
        if in_comment:
            if '*/' not in code:
                continue
            code, in_comment = code.split('*/', 1)[1], False
        code = re.sub(r'/\*.*?\*/', '', code)
        if '/*' in code:
            code, in_comment = code.split('/*', 1)[0], True
        for at, ch in enumerate(code):
            if ch == '{':
                before = code[:at]
                outer = all(kind == 'container' for kind, _ in stack)
                if CONTAINER.match(code) or (outer and before.strip() == '' and stack_top_is_container_decl(lines, i)):
                    kind = 'container'
                elif DATA.search(before) or not outer:
                    kind = 'block'
                else:
                    kind = 'function'
                stack.append((kind, signature_start(lines, i) if kind == 'function' else i))
            elif ch == '}' and stack:
                kind, start = stack.pop()
                if kind == 'function':
                    found.append((i - start + 1, start + 1, lines[start].strip()))
    return found


def stack_top_is_container_decl(lines, i):
    """A '{' alone on its line opens a container when the line before declares one."""
    k = i - 1
    while k >= 0 and not lines[k].strip():
        k -= 1
    return k >= 0 and bool(CONTAINER.match(lines[k]))


def signature_start(lines, i):
    """The first line of the declaration whose body opens on line i."""
    k = i
    while k > 0:
        prev = strip(lines[k - 1]).rstrip()
        if not prev or prev.endswith((';', '{', '}', ':')) or prev.lstrip().startswith('#') \
                or lines[k - 1].lstrip().startswith('//'):
            break
        k -= 1
    return k


def main(argv):
    limit = 80
    if len(argv) >= 2 and argv[0] == '--max':
        limit, argv = int(argv[1]), argv[2:]
    files = argv or subprocess.check_output(
        ['git', 'ls-files', 'src', 'apps', 'include', 'python/src', 'bench', 'runtime', 'tests'],
        text=True).split()
    long = []
    for path in files:
        if path.endswith(('.cpp', '.hpp', '.h', '.cc')):
            long += [(n, path, line, sig) for n, line, sig in functions(path) if n > limit]
    for n, path, line, sig in sorted(long, reverse=True):
        print(f'{n} {path}:{line} {sig[:90]}')
    return 1 if long else 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
