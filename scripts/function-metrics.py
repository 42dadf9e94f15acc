#!/usr/bin/python3
"""Function length and nesting depth of seamap's C++ (issue: no function over
~150 lines or nested deeper than 4 in stages/ and the core library).

Usage: scripts/function-metrics.py [--max-lines N] [--max-depth D] [--check] [PATH ...]
(default: stages pipeline). Prints every function over either limit, longest
first, then a summary line; exits 0, or with --check 1 when a function is over
a limit (the ctest lint.FunctionSizes).

A function is a brace block at namespace or class level whose header ends in
`)` (with qualifiers such as const/override/noexcept or a trailing return
type); its length counts the lines from its header to its closing brace. The
nesting depth counts the control blocks (if, else, for, while, do, switch,
try, catch) and lambda bodies inside the body; braces of initialisers do not
count. Comments, strings and character literals are blanked first.
"""
import argparse
import os
import re
import sys

CONTROL = re.compile(r"(?:\b(?:if|for|while|switch|catch)\s*\(.*\)|\b(?:else|do|try))\s*$", re.S)
LAMBDA = re.compile(r"\][^\[\]]*\)\s*(?:mutable\s*)?(?:->\s*[\w:<>,\s*&]+)?\s*$", re.S)
FUNCTION = re.compile(
    r"\)\s*(?:const\s*)?(?:noexcept\s*)?(?:override\s*)?(?:final\s*)?(?:->\s*[\w:<>,\s*&]+)?\s*"
    r"(?::\s*[\w:]+\s*[\({][^;]*)?$", re.S)


def blank(text):
    """Comments and literals replaced by spaces (newlines kept)."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif text.startswith('R"', i) and re.match(r'R"([^(]*)\(', text[i:]):
            delim = re.match(r'R"([^(]*)\(', text[i:]).group(1)
            j = text.find(")" + delim + '"', i)
            j = n if j < 0 else j + len(delim) + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c in "\"'":
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            out.append(c + " " * (j - i - 1) + c)
            i = j + 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def functions(path):
    text = blank(open(path, encoding="utf-8", errors="replace").read())
    # Each open brace: (kind, line, depth of control blocks, header start line).
    stack = []
    results = []
    start = 0  # where the current statement's text begins
    line = 1
    parens = 0  # a `;` inside parentheses (a for header) ends no statement
    for i, c in enumerate(text):
        if c == "\n":
            line += 1
        elif c == "(":
            parens += 1
        elif c == ")":
            parens = max(0, parens - 1)
        if c not in "{};":
            continue
        header = text[start:i]
        if c == ";":
            if parens == 0:
                start = i + 1
            continue
        parens = 0
        if c == "{":
            in_function = any(k == "function" for k, *_ in stack)
            h = header.strip()
            if not in_function and FUNCTION.search(h) and not re.match(r"^(namespace|struct|class|enum|union)\b", h):
                lead = len(header) - len(header.lstrip())
                first = text.count("\n", 0, start + lead) + 1  # the header's first line
                stack.append(["function", first, 0, 0])
            elif in_function and (CONTROL.search(h) or LAMBDA.search(h)):
                depth = stack[-1][2] + 1 if stack else 1
                stack.append(["control", line, depth, 0])
                for entry in reversed(stack):
                    if entry[0] == "function":
                        entry[3] = max(entry[3], depth)
                        break
            else:
                depth = stack[-1][2] if stack else 0
                stack.append(["other", line, depth if in_function else 0, 0])
        else:  # }
            if stack:
                kind, first, _, deepest = stack.pop()
                if kind == "function":
                    results.append((first, line, deepest))
        start = i + 1
    names = []
    lines = text.split("\n")
    for first, last, deepest in results:
        header = " ".join(l.strip() for l in lines[first - 1:first + 2])
        m = re.search(r"([\w:~]+(?:operator\S*)?)\s*\(", header)
        names.append((path, first, last - first + 1, deepest, m.group(1) if m else header[:40]))
    return names


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("paths", nargs="*", default=["stages", "pipeline"])
    parser.add_argument("--max-lines", type=int, default=150)
    parser.add_argument("--max-depth", type=int, default=4)
    parser.add_argument("--check", action="store_true", help="exit 1 when a function is over a limit")
    args = parser.parse_args()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    found = []
    for p in args.paths:
        p = p if os.path.isabs(p) else os.path.join(root, p)
        if os.path.isfile(p):
            found += functions(p)
        for dirpath, _, files in os.walk(p):
            for f in sorted(files):
                if f.endswith((".cc", ".h")):
                    found += functions(os.path.join(dirpath, f))
    over = [f for f in found if f[2] > args.max_lines or f[3] > args.max_depth]
    for path, first, length, depth, name in sorted(over, key=lambda f: (-f[2], -f[3])):
        print(f"{os.path.relpath(path, root)}:{first}: {name}: {length} lines, depth {depth}")
    if not found:
        print("no functions found")
        return 0
    longest = max(found, key=lambda f: f[2])
    print(f"{len(found)} functions; {sum(f[2] > args.max_lines for f in found)} over {args.max_lines} lines, "
          f"{sum(f[3] > args.max_depth for f in found)} nested deeper than {args.max_depth}; "
          f"longest {longest[2]} lines ({longest[4]})")
    return 1 if args.check and over else 0


if __name__ == "__main__":
    sys.exit(main())
