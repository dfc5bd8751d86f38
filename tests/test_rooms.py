"""The shape of the library (issue 21): rooms that import only the rooms below them, no import
cycle, a runtime that never loads fitting code, one name per module, a docstring that says what
each module holds, and the room table of docs/DEVELOPING.md as the tree has it."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "biotac_calib"


def _modules() -> dict[str, Path]:
    out = {}
    for p in PACKAGE.rglob("*.py"):
        name = ".".join(p.relative_to(ROOT).with_suffix("").parts)
        out[name.removesuffix(".__init__")] = p
    return out


def _imports(modules: dict[str, Path]) -> dict[str, set[str]]:
    """Every module each module imports (module level, inside functions and under
    TYPE_CHECKING alike), a package's own children left out."""
    def owner(name: str) -> str | None:
        while name and name not in modules:
            name = name.rpartition(".")[0]
        return name or None

    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        found: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                targets = [node.module, *(f"{node.module}.{a.name}" for a in node.names)]
            for t in targets:
                hit = owner(t) if t.startswith("biotac_calib") else None
                if hit and hit != name and not hit.startswith(name + "."):
                    found.add(hit)
        graph[name] = found
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = 0
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    x = stack.pop()
                    on.discard(x)
                    comp.append(x)
                    if x == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return out


def test_no_module_imports_another_in_a_cycle() -> None:
    assert _cycles(_imports(_modules())) == []


def test_the_cycle_finder_finds_a_cycle() -> None:
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_the_rooms_keep_their_layers() -> None:
    exe = shutil.which("lint-imports", path=str(Path(sys.executable).parent))
    if exe is None:
        pytest.skip("import-linter is not installed (pip install -e '.[dev]')")
    done = subprocess.run([exe], cwd=ROOT, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stdout[-3000:]
    assert "1 kept, 0 broken" in done.stdout


RUNTIME_PROBE = """
import sys
import numpy as np
import biotac_calib.estimators, biotac_calib.pipeline, biotac_calib.calibration
from biotac_calib.calibration import Calibration, load_calibration, save_calibration
from biotac_calib.estimators import ForceEstimator
from biotac_calib.pipeline.streaming import StreamingPipeline
path = sys.argv[1]
cal = (Calibration()
       .with_section("ff", "temperature", {"alpha": [0.1] * 19})
       .with_section("ff", "contact", {"method": "improved", "exponent": 1.1, "radius_mm": 7.0})
       .with_section("ff", "pdc", {"newtons_per_count": [0.01] * 19, "intercept_newton": [0.0] * 19,
                                  "linear_max_newton": 2.0}))
save_calibration(cal, path, provenance={"tool": "test"})
loaded = load_calibration(path)
est = ForceEstimator.from_calibration(loaded.sensors["ff"], kind="idw")
e = np.zeros(19); e[9] = -40.0
est.estimate(e, 60.0)
StreamingPipeline(alpha=np.asarray(loaded.sensors["ff"]["temperature"]["alpha"]))
rooms = {m.split(".")[1] for m in sys.modules if m.startswith("biotac_calib.") and "." in m}
print(" ".join(sorted(rooms)))
"""


def test_the_runtime_never_loads_fitting_plotting_sim_jobs_or_report(tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, "-c", RUNTIME_PROBE, str(tmp_path / "cal.yaml")],
                          capture_output=True, text=True, check=False, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    loaded = set(done.stdout.split())
    assert {"calibration", "estimators", "pipeline"} <= loaded
    assert not loaded & {"fit", "plots", "sim", "jobs", "report", "outputs", "grasp",
                         "evaluate"}, loaded


def test_no_two_modules_share_a_name_across_rooms() -> None:
    rooms: dict[str, set[str]] = defaultdict(set)
    for name in _modules():
        parts = name.split(".")
        if len(parts) >= 3:  # biotac_calib.<room>.<module...>
            rooms[parts[-1]].add(parts[1])
    shared = {mod: sorted(r) for mod, r in rooms.items() if len(r) > 1 and mod != "__init__"}
    assert shared == {}


def test_every_module_says_what_it_holds() -> None:
    missing = [name for name, path in _modules().items()
               if not (ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or "")
               .strip()]
    assert missing == []


def test_the_room_table_is_the_tree() -> None:
    done = subprocess.run([sys.executable, str(ROOT / "bench" / "rooms_table.py"), "--check"],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stdout
    doc = (ROOT / "docs" / "DEVELOPING.md").read_text(encoding="utf-8")
    for room in {p.parent.name for p in PACKAGE.glob("*/__init__.py")}:
        assert f"| `{room}/` |" in doc, room
