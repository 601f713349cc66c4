#!/usr/bin/env python3
"""The layering of sins-core (the crate doc of crates/sins-core/src/lib.rs), checked.

Each folder of `crates/sins-core/src` is a layer and may use only the layers before it in `LAYERS`;
`error` and `units` sit below every layer, `article` above them all. Within a folder, the files may
use each other but not in a circle. A file's uses are its `crate::layer::Name` paths: for the layers,
code and doc links alike (a doc link to a later layer sends a reader the wrong way); for the circles,
code only (a doc link is not an import). A name is resolved to the file of its folder that defines it.
Its `super::` paths are uses too: `super::file::Name` is that sibling file, `super::Name` the file of
the parent module's folder that defines the name (or the parent module's own file). A `super::` path
after an inline `mod name {` (a file's tests) is not read: there `super` is the file itself. Prints
every violation and exits 1 if there is one.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "crates" / "sins-core" / "src"
LAYERS = ["error", "units", "model", "flight", "run", "batch", "analysis", "io", "article"]
DEFINITION = re.compile(
    r"^\s*pub(?:\((?:crate|super)\))?\s+(?:const\s+fn|unsafe\s+fn|fn|struct|enum|const|static|type|trait|use)\s+([A-Za-z_][A-Za-z0-9_]*)",
    re.M,
)
PATH = re.compile(r"\bcrate::([a-z_]+)(?:::\{([^}]*)\}|::([A-Za-z_][A-Za-z0-9_]*))?")
SUPER = re.compile(r"\bsuper::(?:\{([^}]*)\}|([A-Za-z_][A-Za-z0-9_]*)(?:::\{([^}]*)\}|::([A-Za-z_][A-Za-z0-9_]*))?)")
INLINE_MOD = re.compile(r"^\s*(?:pub(?:\([a-z]+\))?\s+)?mod\s+[a-z_][a-z0-9_]*\s*\{", re.M)


def layer_of(path: Path) -> str:
    relative = path.relative_to(SRC)
    return relative.parts[0] if len(relative.parts) > 1 else relative.stem


def names_in(group: str | None) -> list[str]:
    """The names of a `{A, B as C, c::D}` list or of a single name."""
    return [n.strip().split(" ")[0] for n in (group or "").split(",") if n.strip()]


def parent_module(f: Path) -> tuple[Path | None, Path]:
    """The file of `f`'s parent module (None for the crate root) and the folder of its children."""
    folder = f.parent.parent if f.name == "mod.rs" else f.parent
    if folder == SRC:
        return None, SRC
    if (folder / "mod.rs").exists():
        return folder / "mod.rs", folder
    return folder.with_suffix(".rs"), folder


def super_uses(f: Path, text: str, defined: dict[tuple[str, str], Path]) -> set[Path]:
    """The files of `f`'s own folder (or its parent module's) that its `super::` paths name."""
    parent, children = parent_module(f)
    if parent is None:
        return set()
    inline = INLINE_MOD.search(text)
    text = text[: inline.start()] if inline else text
    layer = layer_of(f)
    used: set[Path] = set()
    for m in SUPER.finditer(text):
        # `super::{a::B, C}` names each path of the list, `super::a::B` or `super::C` one.
        for path in names_in(m.group(1)) if m.group(1) is not None else [m.group(2)]:
            head = path.split("::")[0]
            if head in ("super", "self", "*"):
                continue
            child = next((c for c in (children / f"{head}.rs", children / head / "mod.rs") if c.exists()), None)
            used.add(child if child is not None else defined.get((layer, path.split("::")[-1]), parent))
    used.discard(f)
    return used


def main() -> int:
    files = sorted(p for p in SRC.rglob("*.rs") if p.name != "lib.rs")
    defined: dict[tuple[str, str], Path] = {}
    for f in files:
        for name in DEFINITION.findall(f.read_text(encoding="utf-8")):
            defined.setdefault((layer_of(f), name), f)
    problems: list[str] = []
    edges: dict[Path, set[Path]] = {f: set() for f in files}
    for f in files:
        here = layer_of(f)
        text = f.read_text(encoding="utf-8")
        for m in PATH.finditer(text):
            if m.group(1) in LAYERS and LAYERS.index(m.group(1)) > LAYERS.index(here):
                problems.append(f"{f.relative_to(SRC)} uses crate::{m.group(1)}, a later layer than {here}")
        code = "\n".join(line for line in text.splitlines() if not line.lstrip().startswith("//"))
        for m in PATH.finditer(code):
            if m.group(1) != here:
                continue
            for name in names_in(m.group(2) or m.group(3)):
                other = defined.get((here, name))
                if other is not None and other != f:
                    edges[f].add(other)
        edges[f] |= super_uses(f, text, defined)
    # Circles among the files of one folder (depth-first search, each circle printed once).
    state: dict[Path, int] = {}
    stack: list[Path] = []

    def visit(f: Path) -> None:
        state[f] = 1
        stack.append(f)
        for g in sorted(edges[f]):
            if state.get(g) == 1:
                circle = stack[stack.index(g) :]
                problems.append("circle: " + " -> ".join(str(p.relative_to(SRC)) for p in [*circle, g]))
            elif g not in state:
                visit(g)
        stack.pop()
        state[f] = 2

    for f in files:
        if f not in state:
            visit(f)
    for p in problems:
        print(p)
    print(f"{len(files)} files in {len(set(map(layer_of, files)))} layers: {len(problems)} problems")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
