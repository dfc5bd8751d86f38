"""Compare two report run folders file by file: the same names and the same bytes, ``run.log``
aside (it holds the step times).

    SOURCE_DATE_EPOCH=1700000000 biotac-calib report -o /tmp/before    # on the old tree
    SOURCE_DATE_EPOCH=1700000000 biotac-calib report -o /tmp/after     # on the new one
    python bench/same_run_folder.py /tmp/before /tmp/after

Exit 0 when they are the same, 1 with the differing files listed.
"""

from __future__ import annotations

import sys
from pathlib import Path

TIMED = {"run.log"}
"""Files that hold wall-clock times and differ between any two runs."""


def differences(a: Path, b: Path) -> list[str]:
    """The relative paths that are in one folder only or differ in their bytes."""
    def files(root: Path) -> dict[str, Path]:
        return {p.relative_to(root).as_posix(): p for p in sorted(root.rglob("*")) if p.is_file()}

    fa, fb = files(a), files(b)
    out = [f"only in {a}: {k}" for k in sorted(fa.keys() - fb.keys())]
    out += [f"only in {b}: {k}" for k in sorted(fb.keys() - fa.keys())]
    out += [f"differs: {k}" for k in sorted(fa.keys() & fb.keys())
            if k not in TIMED and fa[k].read_bytes() != fb[k].read_bytes()]
    return out


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: same_run_folder.py RUN_A RUN_B", file=sys.stderr)
        return 2
    diff = differences(Path(argv[0]), Path(argv[1]))
    for line in diff:
        print(line)
    n = len([p for p in Path(argv[0]).rglob("*") if p.is_file()])
    print(f"{n} files compared: " + ("the same (run.log aside)" if not diff else
                                     f"{len(diff)} differences"))
    return 1 if diff else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
