"""A hardware-in-the-loop bench, emulated in software, for exact nonlinear spacecraft slew control:
`hil.run(scenario, out)` runs a scenario through the whole bench (plant FMU, CAN bus, autopilot node,
MCAP log) and returns its result; the `hil` command is a thin shell over the same library."""

from __future__ import annotations

from importlib.metadata import version
from typing import Any

__version__ = version("spacecraft-hil")


def __getattr__(name: str) -> Any:
    if name == "run":  # imported on first use: `import hil` stays cheap for the CLI's --help
        from hil.running.runner import run

        return run
    raise AttributeError(name)
