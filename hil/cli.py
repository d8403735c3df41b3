"""The `hil` command: a thin shell over the bench's library."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hil.bus import BusSetupError
from hil.fmu_build import FmuBuildError, build_fmu
from hil.scenario import ScenarioError, load_scenario, quaternion_from_axis_angle


def _fmu_build(args: argparse.Namespace) -> int:
    print("building Spacecraft.fmu from fmu/ (cached by source hash)", file=sys.stderr)
    print(build_fmu(force=args.force))
    return 0


def _autopilot(args: argparse.Namespace) -> int:
    from hil.autopilot_process import serve_autopilot
    from hil.bus import bus_config

    return serve_autopilot(load_scenario(args.scenario), bus_config(args.bus))


def _run(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.progress import Progress
    from rich.table import Table

    from hil.report import write_plots, write_summary
    from hil.runner import run_scenario

    scenario = load_scenario(args.scenario)
    out = Path(args.out or Path("runs") / scenario.name)
    console = Console(stderr=True)
    build_fmu()
    with Progress(console=console, transient=True) as bar:
        task = bar.add_task(f"{scenario.name}", total=round(scenario.duration / scenario.period))
        result = run_scenario(scenario, out, bus_mode=args.bus, external_autopilot=args.external,
                              progress=lambda k, n: bar.update(task, completed=k))
    summary = result.summary
    write_summary(summary, out)
    target = quaternion_from_axis_angle(scenario.manoeuvre.target_axis, scenario.manoeuvre.target_angle_deg)
    write_plots(result.history, target, out, scenario.name)
    table = Table(title=f"{scenario.name}: {'PASS' if summary['passed'] else 'FAIL'}")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    for key, value in summary.items():
        if key not in ("failures", "rejected_by_reason"):
            table.add_row(key, f"{value:.6g}" if isinstance(value, float) else str(value))
    Console().print(table)
    for event in result.events:
        print(event)
    for failure in summary["failures"]:
        print(f"FAIL: {failure}")
    print(f"wrote {out / 'run.mcap'}, {out / 'summary.json'} and plots in {out}")
    return 0 if summary["passed"] else 1


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(prog="hil", description="Spacecraft slew HIL bench")
    commands = top.add_subparsers(dest="command", required=True)
    fmu = commands.add_parser("fmu", help="the plant FMU").add_subparsers(dest="fmu_command", required=True)
    build = fmu.add_parser("build", help="build Spacecraft.fmu (cached) and print its path")
    build.add_argument("--force", action="store_true", help="rebuild even if the sources did not change")
    build.set_defaults(run=_fmu_build)
    run = commands.add_parser("run", help="run a scenario through the whole bench")
    run.add_argument("scenario", help="scenario TOML file")
    run.add_argument("--out", help="output directory (default runs/NAME)")
    run.add_argument("--bus", help="virtual, processes, or INTERFACE:CHANNEL (overrides the scenario)")
    run.set_defaults(run=_run, external=False)
    rig = commands.add_parser("rig", help="the plant side alone: FMU, rig and recorder, facing whatever "
                                          "flight computer answers on the bus")
    rig.add_argument("scenario")
    rig.add_argument("--bus", required=True, help="INTERFACE:CHANNEL, e.g. socketcan:can0 or remote:ws://HOST:PORT/")
    rig.add_argument("--out", help="output directory (default runs/NAME)")
    rig.set_defaults(run=_run, external=True)
    autopilot = commands.add_parser("autopilot", help="the emulated flight computer alone, on a bus")
    autopilot.add_argument("scenario", help="scenario TOML file (the firmware's configuration comes from it)")
    autopilot.add_argument("--bus", required=True, help="virtual:CHANNEL or INTERFACE:CHANNEL")
    autopilot.set_defaults(run=_autopilot)
    return top


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.run(args)
    except (FmuBuildError, ScenarioError, BusSetupError) as error:
        print(f"hil: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
