"""The run summary has one schema (hil/summary.py): a run's summary holds exactly its keys, and no other
module of the bench declares a list of summary keys of its own, the twin that a new metric would have to
be added to by hand."""

import ast

from hil.summary import KEYS, NOT_MEASURED
from tests.support.bench import ROOT

# the schema, and the code that produces a summary (its dict literals) or judges it (the criteria's table)
PRODUCERS = {"hil/summary.py", "hil/running/runner.py", "hil/judging/estimation.py", "hil/judging/score.py"}


def key_lists(source: str) -> list[tuple[int, list[str]]]:
    """Each tuple, list, set or dict literal in the source naming two or more summary keys, by line."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Dict):
            items = node.keys
        elif isinstance(node, ast.Tuple | ast.List | ast.Set):
            items = node.elts
        else:
            continue
        named = [i.value for i in items if isinstance(i, ast.Constant) and i.value in KEYS]
        if len(named) >= 2:
            found.append((node.lineno, named))
    return found


def test_no_module_but_the_schema_and_the_producers_declares_summary_keys():
    twins = {str(path.relative_to(ROOT)): key_lists(path.read_text()) for path in sorted((ROOT / "hil").rglob("*.py"))}
    assert {path: lists for path, lists in twins.items() if lists and path not in PRODUCERS} == {}
    assert twins["hil/summary.py"]  # the scan finds what it looks for


def test_a_twin_of_the_schema_is_found():
    twin = ('MACHINE_KEYS = frozenset({"wall_time_s", "real_time_factor"})\n'
            'LABELS = {"arrival_time_s": "x", "cycles": 1}\n')
    assert sorted(line for line, _ in key_lists(twin)) == [1, 2]


def test_a_runs_summary_holds_the_schemas_keys(fmu_path):
    from hil.running.runner import run_scenario
    from hil.scenario.library import load_scenario
    from tests.support.bench import PAPER_FILE, short

    summary = run_scenario(short(load_scenario(PAPER_FILE), 0.3), None, log="none").summary
    assert set(summary) - set(KEYS) == set()
    assert set(KEYS) - set(summary) <= {NOT_MEASURED, "command_latency_ms_p50_p99_max", "cycle_jitter_ms_p50_p99_max",
                                        "deadline_misses"}  # a `hil rig` run's; a real-time run's
