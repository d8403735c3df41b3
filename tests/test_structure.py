"""The house's walls hold: each import-linter contract breaks when a module crosses it (tried in a
temporary copy of the tree, the intact copy kept first), the CLI stays a module per command, no module
grows past 400 lines, and the mode machine is a table."""

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.support.bench import ROOT

LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")


def copy_of_the_tree(tmp_path: Path) -> Path:
    for package in ("hil", "firmware_model"):
        shutil.copytree(ROOT / package, tmp_path / package, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path)
    return tmp_path


def lint(tree: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(LINT_IMPORTS), "--no-cache"], cwd=tree, capture_output=True, text=True,
                          env={"PATH": "/usr/bin:/bin", "PYTHONPATH": str(tree), "COLUMNS": "400"}, timeout=300)


def test_the_intact_tree_keeps_every_contract(tmp_path):
    done = lint(copy_of_the_tree(tmp_path))
    assert done.returncode == 0 and "0 broken" in done.stdout, done.stdout + done.stderr


@pytest.mark.parametrize(("module", "line", "contract"), [
    ("hil/reporting/plots.py", "import firmware_model.attitude", "Only the flight side's node, its uplink"),
    ("hil/campaign/exploration.py", "from firmware_model.planner import TORQUE_MARGIN", "Only the flight side's node"),
    ("firmware_model/attitude.py", "import socket", "The firmware model is pure"),
    ("firmware_model/planner.py", "import threading", "The firmware model is pure"),
    ("firmware_model/safe.py", "import time", "The firmware model is pure"),
    ("hil/flight/node.py", "import hil.plant.rig", "The flight side never imports the plant side"),
    ("hil/scenario/messages.py", "import hil.scenario.schema", "Scenarios: the library"),
    ("hil/campaign/spec.py", "import hil.campaign.verdict", "Campaigns: the runner"),
    ("hil/running/outdir.py", "import hil.running.runner", "Running: a suite"),
    ("hil/reporting/files.py", "import hil.reporting.plots", "Reporting: the plots"),
    ("hil/judging/score.py", "import hil.running.runner", "Layers: orchestration"),
])
def test_a_module_crossing_a_contract_breaks_it(tmp_path, module, line, contract):
    tree = copy_of_the_tree(tmp_path)
    path = tree / module
    text = path.read_text()
    head, _, body = text.partition("from __future__ import annotations\n")
    path.write_text(f"{head}from __future__ import annotations\n{line}\n{body}")
    done = lint(tree)
    broken = [row.split(" BROKEN")[0] for row in done.stdout.splitlines() if " BROKEN" in row]
    assert done.returncode == 1 and any(name.startswith(contract) for name in broken), done.stdout


def test_the_cli_is_a_module_per_command_none_over_200_lines():
    modules = {path.name: len(path.read_text().splitlines()) for path in (ROOT / "hil" / "cli").glob("*.py")}
    assert {"run.py", "suite.py", "campaign.py", "fmu.py", "autopilot.py", "replay.py", "inspect.py", "export.py",
            "compare.py"} <= set(modules)
    assert max(modules.values()) <= 200, modules


def test_no_python_module_is_over_400_lines():
    sizes = {str(path.relative_to(ROOT)): len(path.read_text().splitlines())
             for package in ("hil", "firmware_model") for path in (ROOT / package).rglob("*.py")}
    assert max(sizes.values()) <= 400, sorted(sizes.items(), key=lambda item: -item[1])[:3]


def test_every_mode_has_its_handler_and_no_callback_changes_the_mode_later():
    from firmware_model.autopilot import HANDLERS
    from firmware_model.modes import Mode

    assert set(HANDLERS) == set(Mode)
    for name in ("autopilot.py", "safe_handler.py"):
        source = (ROOT / "firmware_model" / name).read_text()
        methods = [f for c in ast.walk(ast.parse(source)) if isinstance(c, ast.ClassDef) for f in c.body
                   if isinstance(f, ast.FunctionDef)]
        closures = [f"{m.name}: {n.name}" for m in methods for n in ast.walk(m)
                    if isinstance(n, ast.FunctionDef) and n is not m]
        assert closures == [], name  # transitions are returned, never left in a closure to fire later
        assert source.count("self.mode = ") == (2 if name == "autopilot.py" else 0)  # the start, and _apply
