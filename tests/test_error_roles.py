"""Library errors name the role of the bad input, never a command-line flag; the CLI
names the flag (cli.main.ROLE_FLAGS) when it prints the error (docs/architecture.md §7,
core/errors.py)."""

import argparse
import ast
import re
from pathlib import Path

import pytest

import docksim_drake
from docksim_drake.cli.main import ROLE_FLAGS, build_parser, main
from docksim_drake.core.errors import ROLES, UserError

PACKAGE = Path(docksim_drake.__file__).parent
FLAG = re.compile(r"--[a-z][a-z-]*")

# String constants of library modules that may name a flag: what a generated report
# (not an error or a printed message) shows the user to type or reads as.
REPORT_TEXT = {
    ("report/verification/render.py", "--quick"),  # verification.html's header: which suite ran.
    ("report/hil_report.py", "--realtime"),  # A HIL report's timing figure: how to get one.
    ("sweep/report.py", "--scenario-file"),  # The sweep report's command that reruns the worst case.
    ("sweep/report.py", "--scenario"),
}


def parser_flags() -> set:
    """Every option string of every docksim subcommand (--help aside)."""
    flags = set()
    stack = [build_parser()]
    while stack:
        parser = stack.pop()
        for action in parser._actions:
            flags.update(s for s in action.option_strings if s.startswith("--"))
            if isinstance(action, argparse._SubParsersAction):
                stack.extend(action.choices.values())
    return flags - {"--help"}


def docstring_nodes(tree) -> set:
    ids = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and isinstance(first.value.value, str):
                ids.add(id(first.value))
    return ids


def test_no_library_string_names_a_cli_flag():
    flags = parser_flags()
    assert {"--scenario-file", "--set", "--db", "--out", "--force", "--workers"} <= flags
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        if rel.startswith("cli/"):
            continue
        tree = ast.parse(path.read_text(), filename=str(path))
        docstrings = docstring_nodes(tree)
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docstrings:
                for flag in FLAG.findall(node.value):
                    if flag in flags and (rel, flag) not in REPORT_TEXT:
                        found.append(f"{rel}:{node.lineno}: {flag}")
    assert not found, "library strings that name a CLI flag (name the role instead, core/errors.py):\n" + "\n".join(found)


def test_every_role_has_one_flag():
    assert set(ROLE_FLAGS) == set(ROLES)


def _raises_role(call, role: str) -> UserError:
    with pytest.raises(UserError) as info:
        call()
    e = info.value
    assert e.role == role, (e.role, str(e))
    assert str(e).startswith(f"{role}: "), str(e)
    assert not FLAG.search(str(e)), str(e)
    return e


def _cli_error(capsys, argv) -> str:
    capsys.readouterr()
    assert main(argv) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("docksim: error: "), lines
    return lines[0][len("docksim: error: "):]


def test_scenario_roles(tmp_path, capsys):
    from docksim_drake.model.scenario import DEFAULT_SCENARIO_FILE, load_scenario, parse_set

    missing = tmp_path / "none.yaml"
    _raises_role(lambda: load_scenario(missing), "scenario file")
    assert _cli_error(capsys, ["numerical", "--scenario-file", str(missing)]).startswith("--scenario-file: no such file")
    _raises_role(lambda: load_scenario(DEFAULT_SCENARIO_FILE, "NoSuchScenario"), "scenario name")
    assert _cli_error(capsys, ["numerical", "--scenario", "NoSuchScenario"]).startswith("--scenario: no scenario 'NoSuchScenario'")
    _raises_role(lambda: parse_set("duration"), "override")
    assert _cli_error(capsys, ["numerical", "--set", "duration"]).startswith("--set: expected PATH=VALUE")


def test_report_option_roles(tmp_path, capsys):
    from docksim_drake.report.requirements import check_options, load_rig

    _raises_role(lambda: load_rig(tmp_path / "none.yaml"), "rig file")
    _raises_role(lambda: check_options(0.5, 10, 0.1), "safety factor")
    _raises_role(lambda: check_options(2.0, 0, 0.1), "samples per contact")
    _raises_role(lambda: check_options(2.0, 10, 2.0), "accuracy fraction")
    run = tmp_path / "run"  # Refused before the folder is read.
    run.mkdir()
    assert _cli_error(capsys, ["report", str(run), "--rig", str(tmp_path / "none.yaml")]).startswith("--rig: no such file")
    assert _cli_error(capsys, ["report", str(run), "--safety-factor", "0.5"]).startswith("--safety-factor: must be")


def test_sweep_roles(tmp_path, capsys):
    from docksim_drake.run.run_folder import check_file
    from docksim_drake.sweep.campaign import check_workers

    _raises_role(lambda: check_workers(0), "workers")
    assert _cli_error(capsys, ["sweep", str(tmp_path / "spec.yaml"), "--workers", "0"]).startswith("--workers: must be")
    _raises_role(lambda: check_file(tmp_path, "database"), "database")
    spec = Path(docksim_drake.__file__).parents[1] / "diagrams" / "sweeps" / "capture_envelope.yaml"
    assert _cli_error(capsys, ["sweep", str(spec), "--db", str(tmp_path), "--no-progress"]).startswith(
        f"--db: {tmp_path} is a folder")


def test_output_folder_role_and_the_force_it_mentions(tmp_path, capsys):
    from docksim_drake.run.run_folder import RunFolder

    out = tmp_path / "run"
    out.mkdir()
    (out / "summary.json").write_text("{}")
    e = _raises_role(lambda: RunFolder(out), "output folder")
    assert "`force` to replace it" in str(e) and e.mentions == ("force",)
    text = _cli_error(capsys, ["numerical", "--out", str(out), "--no-progress"])
    assert text.startswith(f"--out: {out} already holds a run") and text.endswith("or --force to replace it"), text
