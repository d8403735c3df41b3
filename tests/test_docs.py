"""The documentation says what the code does: its links lead somewhere, every scenario field and every
campaign dispersion kind is documented, the README's test command is the one CI runs."""

from __future__ import annotations

import re

import pytest
from pydantic import BaseModel

from hil.campaign.spec import KINDS
from hil.scenario import Scenario
from tests.conftest import ROOT

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def fields(model: type[BaseModel], prefix: str = "") -> list[str]:
    names = []
    for name, info in model.model_fields.items():
        if isinstance(info.annotation, type) and issubclass(info.annotation, BaseModel):
            names += fields(info.annotation, f"{prefix}{name}.")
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
