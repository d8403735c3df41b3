"""Scenario files: read from TOML and validated, and the ones that ship with the bench found by name."""

from __future__ import annotations

import os
import tomllib
from importlib.resources import files
from pathlib import Path

from hil.scenario.messages import ScenarioError
from hil.scenario.schema import Scenario, parse_scenario


def load_scenario(path: str | Path) -> Scenario:
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ScenarioError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise ScenarioError(f"{path}: is a directory, not a scenario file") from None
    except OSError as error:
        raise ScenarioError(f"{path}: cannot read it: {error.strerror}") from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as error:
        raise ScenarioError(f"{path}: not UTF-8 text (byte {error.start}): a scenario is a TOML file") from None
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(f"{path}: not valid TOML: {error}") from None
    data.setdefault("name", path.stem)
    return parse_scenario(data, str(path))


def library(kind: str = "") -> dict[str, Path]:
    """The scenarios (kind "campaigns": the campaigns) that ship with the bench, by name."""
    folder = Path(str(files("hil.scenarios"))) / kind
    return {p.stem: p for p in sorted(folder.glob("*.toml"))}


def find_scenario(name_or_path: str, kind: str = "") -> Path:
    """A scenario (or campaign) file by path, or by the name of one in the library."""
    path = Path(name_or_path)
    if path.exists() or path.suffix == ".toml" or os.sep in name_or_path:
        return path
    bundled = library(kind)
    if name_or_path in bundled:
        return bundled[name_or_path]
    what, listing = ("campaign", "hil campaign --list") if kind else ("scenario", "hil run --list")
    raise ScenarioError(f"{name_or_path}: no such file, and no {what} of that name in the library "
                        f"({', '.join(bundled)}; `{listing}`)")
