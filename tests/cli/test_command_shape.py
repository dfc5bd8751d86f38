"""The shape every command follows (docs/DEVELOPING.md): thin commands over library jobs,
library messages that name parameters (never flags), rooms of bounded size."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest
from builders import run_cli
from conftest import REPO

LIBRARY = REPO / "biotac_calib"
WORKFLOW = ("inspect", "export", "synth", "replay", "fit-temperature", "sweep-exponent",
            "fit-electrodes", "fit-pdc", "fit-sensor-model", "fit-learned", "evaluate",
            "simulate-grasp",
            "replay-grasp", "report", "render", "compare")
"""Every command, in the order ``--help`` lists them (the workflow's)."""
SIMULATIONS = ("simulate-grasp",)
"""Commands that read no recording (they simulate one)."""
RUN_READERS = ("render", "compare")
"""Commands that read run folders, not recordings."""
FLAG = re.compile(r"(^|[\s(\"'])--[a-z]")


def _strings(node: ast.AST) -> list[str]:
    """The literal text of a call's arguments (f-string parts included)."""
    out: list[str] = []
    for sub in ast.walk(node):
        if isinstance(sub, ast.Constant) and isinstance(sub.value, str):
            out.append(sub.value)
    return out


def _message_calls(tree: ast.AST) -> list[ast.Call]:
    """Calls whose text reaches the user: raised errors, warnings lists, notes."""
    calls: list[ast.Call] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Raise) and isinstance(node.exc, ast.Call):
            calls.append(node.exc)
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
              and node.func.attr == "append"):
            calls.append(node)
    return calls


def test_no_library_message_names_a_cli_flag() -> None:
    offenders = []
    for path in sorted(LIBRARY.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for call in _message_calls(tree):
            for text in _strings(call):
                if FLAG.search(text):
                    offenders.append(f"{path.relative_to(REPO)}:{call.lineno}: {text.strip()}")
    assert not offenders, "\n".join(offenders)


def test_the_flag_check_catches_a_flag() -> None:
    # the check above must be able to fail: a message naming --min-force is found
    tree = ast.parse('def f():\n    raise ValueError(f"lower --min-force to {x}")\n')
    assert any(FLAG.search(t) for c in _message_calls(tree) for t in _strings(c))


def _command_functions() -> list[tuple[Path, ast.FunctionDef]]:
    out = []
    for path in sorted((REPO / "cli").glob("cmd_*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef) and any(
                    isinstance(d, ast.Call) and getattr(d.func, "attr", "") == "command"
                    for d in node.decorator_list):
                out.append((path, node))
    return out


def test_command_functions_are_at_most_40_lines() -> None:
    sizes = {f"{p.name}:{f.name}": (f.end_lineno or f.lineno) - f.lineno + 1
             for p, f in _command_functions()}
    assert len(sizes) == len(WORKFLOW), sizes
    assert all(n <= 40 for n in sizes.values()), sizes


READING_FLAGS = ("--msg-dir", "--time-source", "--tactile-topic", "--wrench-topic", "--tag-topic")
"""How a command reads its recordings (``ReadingOptions``)."""


def test_the_reading_flags_are_declared_once() -> None:
    declared = dict.fromkeys(READING_FLAGS, 0)
    for path in sorted((REPO / "cli").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "Option":
                for arg in node.args:
                    if isinstance(arg, ast.Constant) and arg.value in declared:
                        declared[arg.value] += 1
    assert declared == dict.fromkeys(READING_FLAGS, 1)
    # ... and every command that reads a recording has them (the first three at least)
    import typer

    from biotac_calib_cli.app import app

    commands = typer.main.get_command(app).commands  # type: ignore[attr-defined]
    readers = [c for c in WORKFLOW if c not in (*SIMULATIONS, *RUN_READERS, "synth")]
    flags = {c: {o for p in commands[c].params for o in p.opts} for c in readers}
    assert {c: f for c, f in flags.items() if not set(READING_FLAGS[:3]) <= f} == {}


def test_library_modules_are_at_most_600_lines() -> None:
    sizes = {str(p.relative_to(REPO)): len(p.read_text(encoding="utf-8").splitlines())
             for p in LIBRARY.rglob("*.py")}
    assert {k: v for k, v in sizes.items() if v > 600} == {}


def test_cli_imports_no_private_typer_or_click_api() -> None:
    for path in sorted((REPO / "cli").glob("*.py")):
        text = path.read_text(encoding="utf-8")
        assert "typer._" not in text and "import click" not in text, path


def test_help_lists_commands_in_workflow_order_with_whole_summaries(
        capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run_cli(["--help"], capsys)
    assert code == 0
    order = list(WORKFLOW)
    at = [re.search(rf"^\W*{re.escape(c)}\s", out, flags=re.M) for c in order]
    assert all(at), out
    positions = [m.start() for m in at if m]
    assert positions == sorted(positions), out
    assert "(eq.\n" not in out and not re.search(r"\(eq\.\s*│", out)


@pytest.mark.parametrize("command", WORKFLOW)
def test_every_command_help_has_panels_metavars_and_examples(
        command: str, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run_cli([command, "--help"], capsys)
    assert code == 0
    assert "Examples:" in out and f"$ biotac-calib {command}" in out
    # Options show readable metavars (PATH, FLOAT, ID); typer 0.29 prints the type of a list
    # argument itself, which its public API cannot change (docs/decisions.md).
    rows = [line for line in out.splitlines() if re.match(r"\W*(--|-o)", line.lstrip("│ "))
            and "--help" not in line]
    assert rows, out
    assert not [r for r in rows if re.search(r"<(str|path|float|int|bool|list\[)", r)], rows
    if command in RUN_READERS:
        assert "RUN_DIR" in out, out
    elif command not in SIMULATIONS:
        assert re.search(r"RECORDING|SCENARIO", out), out


def test_a_library_option_error_prints_as_its_flag(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run_cli(["sweep-exponent", "--n-max", "900", "--n-step", "0.01", "-o",
                            str(tmp_path / "o")], capsys)
    assert code == 2
    assert err.startswith("error: --n-step 0.01 gives 9e+04 exponents") and "`" not in err
    assert not (tmp_path / "o").exists()
