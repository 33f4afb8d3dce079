"""The wheel carries its data: built with `pip wheel .` and installed into a fresh
virtual environment, `docksim numerical` and `docksim verify --quick` run from a
working directory outside the repository (docs/architecture.md, "Data in the package")."""

import json
import subprocess
import sys
import venv
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


def run(cmd, cwd, timeout):
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, f"{' '.join(map(str, cmd))} failed ({proc.returncode}):\n{proc.stderr[-3000:]}"
    return proc


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    root = tmp_path_factory.mktemp("wheel")
    wheels = root / "wheels"
    run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(wheels), str(REPO)], root, 600)
    (wheel,) = wheels.glob("docksim_drake-*.whl")
    env_dir = root / "venv"
    venv.EnvBuilder(with_pip=True).create(env_dir)
    python = env_dir / "bin" / "python"
    run([str(python), "-m", "pip", "install", "-q", str(wheel)], root, 900)
    elsewhere = root / "elsewhere"
    elsewhere.mkdir()
    return env_dir / "bin", elsewhere


def test_wheel_runs_numerical_from_another_directory(installed):
    bin_dir, cwd = installed
    proc = run([str(bin_dir / "docksim"), "numerical", "--out", "run", "--no-progress", "--no-preview"], cwd, 600)
    summary = json.loads((cwd / "run" / "summary.json").read_text())
    assert summary["status"] == "docked" and summary["steps"] == 452
    assert (cwd / "run" / "report.html").is_file()  # The rig file (models/) was found.
    assert "no report" not in proc.stderr
    # It ran the installed copy, not the repository's.
    where = run([str(bin_dir / "python"), "-c", "import docksim_drake, sys; print(docksim_drake.__file__)"], cwd, 60)
    assert "site-packages" in where.stdout and str(REPO) not in where.stdout


def test_wheel_runs_verify_quick_from_another_directory(installed):
    bin_dir, cwd = installed
    run([str(bin_dir / "docksim"), "verify", "--quick", "--out", "verification"], cwd, 600)
    assert json.loads((cwd / "verification" / "verification.json").read_text())["passed"] is True
