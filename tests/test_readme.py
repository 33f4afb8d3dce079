"""The README stays true: its test command is what CI runs, its keys are the real ones."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def readme_commands() -> list[str]:
    return re.findall(r"```bash\n(.*?)\n```", (ROOT / "README.md").read_text(), flags=re.S)


def test_readme_starts_with_two_commands():
    text = (ROOT / "README.md").read_text()
    first_blocks = re.findall(r"```bash\n(.*?)\n```", text.split("\n## ")[0], flags=re.S)
    assert len(first_blocks) == 2
    assert "docksim numerical" in first_blocks[0] and "pip install -e ." in first_blocks[0]
    assert "pytest" in first_blocks[1]


def test_ci_runs_the_readme_test_command():
    test_command = readme_commands()[1].strip()
    assert test_command in (ROOT / ".ci" / "run").read_text()


def test_readme_documents_every_summary_key():
    from tests.test_numerical import SUMMARY_KEYS

    text = (ROOT / "README.md").read_text()
    for key in SUMMARY_KEYS:
        assert f"`{key}`" in text or f", `{key}`" in text or f"`{key}`," in text, key


GUIDES = ("README.md", "docs/performance.md")  # The documents whose commands are checked.
OPTION = re.compile(r"--[a-z][a-z-]*")


def docksim_invocations(name: str) -> list[str]:
    """Every `docksim ...` command line of a document: in its code blocks (a synopsis's
    indented continuation lines joined, comments cut) and in inline code."""
    text = (ROOT / name).read_text()
    found = []
    for block in re.findall(r"```[a-z]*\n(.*?)\n```", text, flags=re.S):
        lines = []
        for line in block.splitlines():
            if lines and line.startswith(" ") and line.strip().startswith("["):
                lines[-1] += " " + line.strip()
            else:
                lines.append(line)
        found += [line.split("  #")[0].strip() for line in lines if line.strip().startswith("docksim ")]
    found += re.findall(r"`(docksim [^`]+)`", text)
    return [line for line in found if not line.split()[1].endswith(":")]  # Not a message (`docksim hil: warning: ...`).


def subcommand_options() -> dict:
    import argparse

    from docksim_drake.cli.main import build_parser

    parser = build_parser()
    top = {s for a in parser._actions for s in a.option_strings}
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {name: top | {s for a in p._actions for s in a.option_strings} for name, p in sub.choices.items()}


def test_every_docksim_command_in_the_guides_names_real_options():
    options = subcommand_options()
    checked = 0
    for name in GUIDES:
        for line in docksim_invocations(name):
            words = line.split()
            command = words[1]
            if command in ("COMMAND", "--help"):
                continue
            assert command in options, f"{name}: {line!r}: no command {command!r}"
            for word in words[2:]:
                for option in OPTION.findall(word.split("=")[0]) if word.startswith(("--", "[--")) else ():
                    assert option in options[command], f"{name}: {line!r}: docksim {command} has no {option}"
            checked += 1
    assert checked > 20


def test_complete_commands_in_the_guides_parse_and_name_files_that_exist():
    """A command written out in full (no placeholder, no [option]) parses as it is
    written, and every repository file it names exists."""
    from docksim_drake.cli.main import build_parser

    complete = 0
    for name in GUIDES:
        for line in docksim_invocations(name):
            words = line.split()[1:]
            if any("[" in w or "|" in w or "..." in w or "…" in w or re.fullmatch(r"[A-Z_|.]+(\.yaml)?", w) for w in words):
                continue
            if len(words) < 2 or words[0] in ("COMMAND", "--help"):  # A command's name, not a command line.
                continue
            build_parser().parse_args(words)
            for w in words:
                if w.startswith(("diagrams/", "models/")):
                    assert (ROOT / w).exists(), f"{name}: {line!r}: no {w}"
            complete += 1
    assert complete >= 3


def test_scripts_the_guides_run_exist_with_their_options():
    for name in GUIDES:
        text = (ROOT / name).read_text()
        for script, rest in re.findall(r"python (scripts/[\w.]+\.py)([^\n`]*)", text):
            source = (ROOT / script).read_text()
            for option in OPTION.findall(rest.split("#")[0]):
                assert f'"{option}"' in source, f"{name}: {script} has no {option}"
