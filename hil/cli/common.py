"""What every command shares: the context the exit handler reads, the parser that turns a usage mistake into
bad input, argument types, the bus and plant options, and reading a log."""

from __future__ import annotations

import argparse
import sys
import typing
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import can.cli

from hil import errors
from hil.cli.tables import Column, show
from hil.icd.bus import BusChoice, choice_from_options, parse_bus, python_can_default


@dataclass
class Context:
    """What the exit handler needs of the command under way: where a traceback goes, and, for a command
    stopped by a signal, a line saying what it leaves."""

    error_dir: Path | None = None
    left: Callable[[], str] | None = None


class UsageError(errors.BadInputError):
    """A mistake in the command line: its message names the command itself."""


class Parser(argparse.ArgumentParser):
    """Usage mistakes are bad input like any other: one line, exit 2."""

    def error(self, message: str) -> typing.NoReturn:
        raise UsageError(f"{self.prog}: {message} (see {self.prog} --help)")


def number(low: float, high: float):
    """An argparse type: a finite number in [low, high]."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = float("nan")
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be a number from {low:g} to {high:g}, got {text!r}")
        return value

    return parse


def count(low: int, high: int):
    """An argparse type: a whole number in [low, high]."""

    def parse(text: str) -> int:
        if not text.strip().isdigit() or not low <= int(text) <= high:
            raise argparse.ArgumentTypeError(f"must be a whole number from {low} to {high}, got {text!r}")
        return int(text)

    return parse


def bus_choice(args: argparse.Namespace, fallback: bool) -> BusChoice | None:
    """--bus, else python-can's options (-i, -c, ...); with `fallback`, else python-can's own configuration."""
    if getattr(args, "bus", None):
        return parse_bus(args.bus)
    choice = choice_from_options(vars(args))
    if choice is None and fallback:
        return python_can_default()
    return choice


def bus_options(command: argparse.ArgumentParser, what: str) -> None:
    command.add_argument("--bus", help=f"{what}: virtual, processes, or INTERFACE:CHANNEL (e.g. socketcan:vcan0); "
                                       "or python-can's own options below")
    can.cli.add_bus_arguments(command, group_title="python-can bus options (instead of --bus)")


def plant_options(command: argparse.ArgumentParser) -> None:
    command.add_argument("--fmi", type=int, choices=[2, 3],
                         help="the plant FMU's FMI version, flown through fmpy's FMU2Slave or FMU3Slave "
                              "(default 2; 3 for --plant lsbus)")
    command.add_argument("--plant", choices=["fmu", "lsbus"], default="fmu",
                         help="fmu: the plain FMU and the Python rig (default); lsbus: the network FMU "
                              "SpacecraftCAN.fmu, which packs, checks and drives itself, bridged to the bus")


def plant_fmu(args: argparse.Namespace) -> tuple[int, bool]:
    """--fmi and --plant as the FMI version and whether the plant is the network FMU (FMI 3.0 only)."""
    network = args.plant == "lsbus"
    if network and args.fmi == 2:
        raise errors.BadInputError("--plant lsbus is an FMI 3.0 network FMU (FMI-LS-BUS needs clocks): drop --fmi 2")
    return args.fmi or (3 if network else 2), network


def read_log(path: str, keep_frames: bool = True, keep_truth: bool = False):
    from hil.log.reader import read_run

    return read_run(path, keep_frames=keep_frames, keep_truth=keep_truth)


def damaged(log, done: str = "") -> int:
    """Work done on what was intact still reports the damage, in one line: exit 2."""
    if log.complete:
        return errors.PASSED
    done = done or f"what was whole before that was used: {log.frame_count} frames"
    print(f"hil: {log.path} is damaged or cut short ({log.problem}); {done}", file=sys.stderr)
    return errors.BAD_INPUT


def stopped(context: Context, how: str, code: int) -> int:
    """One line for a command stopped by a signal: what it leaves, where the command says (`context.left`)."""
    left = context.left
    print(f"hil: {how}" + (f"; {left()}" if left else ""), file=sys.stderr)
    return code


def show_library(kind: str = "") -> int:
    from hil.campaign.loading import load_campaign
    from hil.scenario.library import library, load_scenario

    rows = [(name, load_campaign(path)[0].description if kind else load_scenario(path).description)
            for name, path in library(kind).items()]
    show("campaign library (hil campaign NAME)" if kind else "scenario library (hil run NAME)",
         [Column("name", right=False), "description"], rows)
    return errors.PASSED
