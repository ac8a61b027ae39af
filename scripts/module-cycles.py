#!/usr/bin/env python3
"""Module dependency cycles inside each crate of the workspace (cargo-modules would need a
long build on a 2-core machine; this reads the sources instead).

A module `a` depends on `b` when a's non-test code names `crate::b` (in a path or a `use`), or
names an item that lib.rs re-exports from `b` (`use crate::Item`). Comments and `#[cfg(test)]`
items are left out: tests may reach anywhere. Prints each crate's edges that lie on a cycle
and exits 1 if any crate has one.

    scripts/module-cycles.py            # every crate of the workspace
    scripts/module-cycles.py --edges    # also print every edge
"""
import os
import re
import sys

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
CRATES = ["methods", "rl", "tasks", "viz", "experiments"]


def strip(text):
    """The text without comments and without `#[cfg(test)]` items."""
    text = re.sub(r"//[^\n]*", "", text)
    out, lines, i = [], text.split("\n"), 0
    while i < len(lines):
        if lines[i].strip() == "#[cfg(test)]":
            # Skip the item that follows: up to its closing brace (or `;` for a one-liner).
            depth, opened, i = 0, False, i + 1
            while i < len(lines):
                depth += lines[i].count("{") - lines[i].count("}")
                opened = opened or "{" in lines[i]
                i += 1
                if (opened and depth <= 0) or (not opened and lines[i - 1].rstrip().endswith(";")):
                    break
            continue
        out.append(lines[i])
        i += 1
    return "\n".join(out)


def names_in_braces(group):
    """Top-level names of a `{a, b::c, d::{e}}` use group."""
    depth, cur, names = 0, "", []
    for ch in group + ",":
        if ch == "{":
            depth += 1
        elif ch == "}":
            depth -= 1
        if ch == "," and depth == 0:
            names.append(cur.strip())
            cur = ""
        else:
            cur += ch
    return [re.split(r"::|\s", n)[0] for n in names if n]


def graph(src):
    files = {f[:-3]: os.path.join(src, f) for f in os.listdir(src) if f.endswith(".rs")}
    root = "lib" if "lib" in files else "main"
    mods = {m for m in files if m not in ("lib", "main")}
    # Items the crate root re-exports: `pub use module::Item;` or `pub use module::{A, B};`.
    reexports = {}
    for m, group in re.findall(r"pub use ([a-z_0-9]+)::(\{[^}]*\}|[A-Za-z_0-9]+);", strip(open(files[root]).read())):
        if m in mods:  # re-exports of another crate's modules are no edge here
            for name in names_in_braces(group.strip("{}")):
                reexports[name] = m
    g = {}
    for m in sorted(mods):
        text = strip(open(files[m]).read())
        named = set(re.findall(r"crate::([A-Za-z_0-9]+)", text))
        for group in re.findall(r"crate::\{([^;]*)\}", text):
            named.update(names_in_braces(group))
        deps = {n if n in mods else reexports.get(n) for n in named}
        g[m] = sorted(d for d in deps if d and d != m)
    return g


def cycles(g):
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in g[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            out.append(sorted(comp))

    for v in g:
        if v not in index:
            visit(v)
    return [c for c in out if len(c) > 1]


def main():
    show_edges = "--edges" in sys.argv
    found = False
    for crate in CRATES:
        g = graph(os.path.join(ROOT, crate, "src"))
        cyc = cycles(g)
        print(f"{crate}: {len(g)} modules, {sum(len(d) for d in g.values())} edges, {len(cyc)} cycles")
        if show_edges:
            for m, deps in g.items():
                print(f"  {m} -> {', '.join(deps) or '-'}")
        for comp in cyc:
            found = True
            for m in comp:
                print(f"  cycle: {m} -> {', '.join(d for d in g[m] if d in comp)}")
    sys.exit(1 if found else 0)


if __name__ == "__main__":
    main()
