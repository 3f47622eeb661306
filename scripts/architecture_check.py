#!/usr/bin/env python3
"""Checks two rules of docs/architecture.md on src/ and exits 1 when one is broken.

1. No function is longer than LIMIT lines (default 120, from its `fn` line to its closing brace).
2. No import cycle between the concept folders of src/ (sph, tank, search, scene, io, studies,
   cli), nor between the modules of one folder. Doc links and `#[cfg(test)]` modules do not count.

    python3 scripts/architecture_check.py [--limit 120] [--top 5]

It prints the longest functions and the folder graph.
"""
import argparse
import collections
import pathlib
import re
import sys

FN = re.compile(r"\s*(pub(\([^)]*\))?\s+)?(const\s+)?(unsafe\s+)?fn\s+(\w+)")


def code_lines(text):
    """The lines of a Rust file without comments, string and char literals, and without the
    `#[cfg(test)]` module at its end (the convention of this code base)."""
    out = []
    for line in text.split("\n"):
        if line.startswith("#[cfg(test)]"):
            break
        s = re.sub(r'"(\\.|[^"\\])*"', '""', line)
        s = re.sub(r"'(\\.|[^'\\])'", "''", s)
        out.append(s.split("//")[0])
    return out


def function_lengths(path, root):
    lines = code_lines(path.read_text())
    found = []
    for i, line in enumerate(lines):
        m = FN.match(line)
        if not m:
            continue
        depth, opened = 0, False
        for j in range(i, len(lines)):
            for ch in lines[j]:
                if ch == "{":
                    depth, opened = depth + 1, True
                elif ch == "}":
                    depth -= 1
            if opened and depth <= 0:
                found.append((j - i + 1, f"{path.relative_to(root)}:{i + 1}", m.group(5)))
                break
            if not opened and lines[j].rstrip().endswith(";"):
                break
    return found


def module_graph(src):
    """Edges folder -> folder, and (folder, module) -> (folder, module) within a folder."""
    folders = collections.defaultdict(set)
    modules = collections.defaultdict(set)
    for p in src.rglob("*.rs"):
        parts = p.relative_to(src).parts
        if len(parts) < 2:
            continue
        top, mod = parts[0], parts[1].removesuffix(".rs")
        text = "\n".join(l for l in code_lines(p.read_text()) if not l.lstrip().startswith("//"))
        for m in re.finditer(r"crate::(\w+)", text):
            if m.group(1) != top:
                folders[top].add(m.group(1))
        if mod == "mod":
            continue
        for m in re.finditer(r"crate::%s::(\w+)" % top, text):
            if m.group(1) != mod:
                modules[(top, mod)].add((top, m.group(1)))
        sup = r"super::(\w+)" if len(parts) == 2 else r"super::super::(\w+)"
        for m in re.finditer(sup, text):
            if m.group(1) != mod:
                modules[(top, mod)].add((top, m.group(1)))
    return folders, modules


def cycles(graph):
    found = set()

    def walk(node, stack):
        for nxt in graph.get(node, ()):
            if nxt in stack:
                cyc = stack[stack.index(nxt):]
                k = cyc.index(min(cyc))
                found.add(tuple(cyc[k:] + cyc[:k]))
            elif len(stack) < 12:
                walk(nxt, stack + [nxt])

    for n in list(graph):
        walk(n, [n])
    return sorted(found)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--limit", type=int, default=120)
    ap.add_argument("--top", type=int, default=5)
    ap.add_argument("--src", default=str(pathlib.Path(__file__).resolve().parent.parent / "src"))
    a = ap.parse_args()
    src = pathlib.Path(a.src)
    lengths = sorted((f for p in src.rglob("*.rs") for f in function_lengths(p, src.parent)), reverse=True)
    print("longest functions:")
    for n, where, name in lengths[: a.top]:
        print(f"  {n:4d} lines  {name}  {where}")
    folders, modules = module_graph(src)
    print("folder graph:")
    for k in sorted(folders):
        print(f"  {k} -> {', '.join(sorted(folders[k]))}")
    bad = False
    over = [f for f in lengths if f[0] > a.limit]
    for n, where, name in over:
        print(f"error: {name} ({where}) is {n} lines, over {a.limit}")
        bad = True
    for c in cycles(folders) + cycles(modules):
        print("error: import cycle " + " -> ".join(map(str, c + (c[0],))))
        bad = True
    if not bad:
        print(f"ok: no function over {a.limit} lines, no import cycle")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
