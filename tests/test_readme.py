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
