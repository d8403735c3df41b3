"""The documentation says what the code does: its links lead somewhere, every scenario field and every
campaign dispersion kind is documented, the README's test command is the one CI runs."""

from __future__ import annotations

import re
import typing

import pytest
from pydantic import BaseModel

from hil.campaign.spec import KINDS
from hil.scenario.schema import Scenario
from tests.support.bench import ROOT

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def fields(model: type[BaseModel], prefix: str = "") -> list[str]:
    names = []
    for name, info in model.model_fields.items():
        optional = typing.get_args(info.annotation) if type(None) in typing.get_args(info.annotation) else ()
        section = next((t for t in (info.annotation, *optional)  # a section, or an optional one
                        if isinstance(t, type) and issubclass(t, BaseModel)), None)
        if section is not None:
            names += fields(section, f"{prefix}{name}.")
        else:
            names.append(prefix + name)
    return names


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_relative_link_leads_to_a_file(page):
    for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text()):
        if not target.startswith(("http://", "https://")):
            assert (page.parent / target).exists(), f"{page.name}: {target}"


def test_every_scenario_field_is_in_the_reference():
    reference = (ROOT / "docs" / "scenarios.md").read_text()
    for name in fields(Scenario):
        section, _, leaf = name.rpartition(".")
        assert f"`{name}`" in reference or (f"`{leaf}`" in reference and f"[{section}]" in reference), name


def test_every_dispersion_kind_is_documented():
    page = (ROOT / "docs" / "campaigns.md").read_text()
    assert all(f"`{kind} = " in page for kind in KINDS)


def test_the_readme_test_command_is_the_one_ci_runs():
    readme, ci = (ROOT / "README.md").read_text(), (ROOT / ".ci" / "run").read_text()
    assert ".venv/bin/pip install -e '.[test]' && .venv/bin/python -m pytest" in readme
    assert ".venv/bin/pip install -q -e '.[test]'" in ci and ".venv/bin/python -m pytest\n" in ci


def test_every_summary_key_and_scenario_number_has_its_unit_documented(tmp_path):
    """A real summary, lock-step and real time, has no key without a unit; the units table in the docs
    is the one the code has; every number a scenario holds has a unit."""
    from hil.running.runner import run_scenario
    from hil.scenario.library import load_scenario
    from hil.scenario.schema import FIELD_UNITS
    from hil.summary import NOT_MEASURED, UNITS
    from tests.support.bench import LIBRARY, short

    paper = load_scenario(LIBRARY["vadali_junkins_100deg"])
    keys = set()
    for pacing in ("lockstep", "realtime"):
        keys |= set(run_scenario(short(paper, 0.3, bus__pacing=pacing), None, log="none").summary)
    assert keys | {NOT_MEASURED} == set(UNITS)  # not_measured: a `hil rig` run's (test_processes)
    reference = (ROOT / "docs" / "scenarios.md").read_text()
    for key, unit in UNITS.items():
        assert f"| `{key}` | {unit} |" in reference, key
    numbers = [n for n in fields(Scenario) if n.split(".")[0] not in ("name", "description")
               and n not in ("manoeuvre.waypoints", "autopilot.guidance", "autopilot.regulator",
                             "autopilot.saturation_reset", "autopilot.fallback", "estimator.time_tagged", "bus.mode",
                             "bus.pacing",
                             "criteria.final_mode", "timeline", "requirement")]  # the last two: lists of tables
    assert sorted(set(numbers) - set(FIELD_UNITS)) == []


def test_results_parquet_carries_each_columns_unit():
    from hil.campaign.results import table

    rows = [{"case": 0, "seed": 3, "status": "pass", "reason": "", "terminal_attitude_error_rad": 1e-7,
             "h_inertial[2]": 0.9, "initial.omega[1]": 0.01, "rejected_by_reason.crc": 2}]
    schema = table(rows).schema
    units = {name: schema.field(name).metadata[b"unit"].decode() for name in schema.names}
    assert units == {"case": "1", "seed": "1", "status": "text", "reason": "text",
                     "terminal_attitude_error_rad": "rad", "h_inertial[2]": "N m s", "initial.omega[1]": "rad/s",
                     "rejected_by_reason.crc": "count"}
