"""Where a run came from, for its log's metadata and its report: the versions of the bench and what it
runs on, the bench's git commit when it runs from a checkout, the machine and the Python."""

from __future__ import annotations

import functools
import importlib.metadata
import os
import platform
import subprocess
from pathlib import Path

VERSIONS = ("fmpy", "python-can", "python-can-remote", "cantools", "mcap", "numpy", "scipy", "spacecraft-hil")
ROOT = Path(__file__).resolve().parents[2]  # the checkout, when the bench runs from one


@functools.cache
def source_commit() -> str:
    """The checkout's commit (`-dirty` when it has changes), or why there is none."""
    if not (ROOT / ".git").exists() or not (ROOT / "hil" / "running").is_dir():
        return "not a git checkout (an installed package)"
    try:
        described = subprocess.run(["git", "-C", str(ROOT), "describe", "--always", "--dirty", "--abbrev=40"],
                                   capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired) as error:
        return f"unknown ({error})"
    return described.stdout.strip() if described.returncode == 0 else f"unknown ({described.stderr.strip()})"


@functools.cache
def provenance() -> dict[str, str]:
    """The run record's provenance keys: version.<package> for each of VERSIONS, commit, machine, python."""
    record = {f"version.{p}": importlib.metadata.version(p) for p in VERSIONS}
    record.update(commit=source_commit(), python=platform.python_version(),
                  machine=f"{platform.node()}: {platform.platform()}, {os.cpu_count()} cores")
    return record
