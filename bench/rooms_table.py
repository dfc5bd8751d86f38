"""The room table of ``docs/DEVELOPING.md``, generated from the tree: every room of
``biotac_calib`` (highest layer first, as the import-linter contract in pyproject.toml lists
them) with every module and the first line of its docstring.

    python bench/rooms_table.py          # rewrite the table in docs/DEVELOPING.md
    python bench/rooms_table.py --check  # exit 1 when the table is out of date

``tests/test_rooms.py`` runs the check.
"""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "biotac_calib"
DOC = ROOT / "docs" / "DEVELOPING.md"
BEGIN, END = "<!-- rooms: begin (bench/rooms_table.py) -->", "<!-- rooms: end -->"


def first_line(path: Path) -> str:
    """The first line of a module's docstring ('' without one)."""
    doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8")))
    return doc.strip().splitlines()[0] if doc else ""


def layers() -> list[list[str]]:
    """The rooms of the layers contract, highest first (siblings share a layer)."""
    conf = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    contract = conf["tool"]["importlinter"]["contracts"][0]
    return [[r.strip().removeprefix("biotac_calib.") for r in layer.split("|")]
            for layer in contract["layers"]]


def table() -> str:
    """The markdown between the markers."""
    out = ["| layer | room | module | holds |", "|---|---|---|---|"]
    order = layers()
    for depth, rooms in enumerate(order):
        for room in rooms:
            folder = PACKAGE / room
            mods = sorted(p for p in folder.rglob("*.py"))
            for p in mods:
                rel = p.relative_to(folder)
                name = "`__init__`" if rel.name == "__init__.py" and rel.parent == Path() else \
                    f"`{rel.with_suffix('').as_posix()}`"
                line = first_line(p).replace("|", "\\|")
                out.append(f"| {len(order) - depth} | `{room}/` | {name} | {line} |")
    top = sorted(p.name for p in PACKAGE.glob("*.py"))
    for name in top:
        out.append(f"| - | `biotac_calib` | `{name[:-3]}` | "
                   f"{first_line(PACKAGE / name).replace('|', chr(92) + '|')} |")
    return "\n".join(out)


def rooms_on_disk() -> set[str]:
    """Every top-level package of ``biotac_calib`` (a room)."""
    return {p.parent.name for p in PACKAGE.glob("*/__init__.py")}


def main(argv: list[str]) -> int:
    text = DOC.read_text(encoding="utf-8")
    block = f"{BEGIN}\n{table()}\n{END}"
    new = re.sub(re.escape(BEGIN) + ".*?" + re.escape(END), lambda _: block, text, flags=re.S)
    if "--check" in argv:
        if new != text:
            print("docs/DEVELOPING.md's room table is out of date: run python bench/rooms_table.py")
            return 1
        return 0
    DOC.write_text(new, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
