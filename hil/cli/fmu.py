"""`hil fmu build`: the plant FMU (FMI 2.0 or 3.0, or the LS-BUS network FMU) or the flight computer's
network FMU, built or found in the cache, its path printed."""

from __future__ import annotations

import argparse
import sys

from hil import errors
from hil.cli.common import Context, plant_fmu, plant_options


def add(commands: argparse._SubParsersAction) -> None:
    fmu = commands.add_parser("fmu", help="the plant FMU").add_subparsers(dest="fmu_command", required=True)
    build = fmu.add_parser("build", help="build Spacecraft.fmu (cached) and print its path")
    build.add_argument("--force", action="store_true", help="rebuild even if the sources did not change")
    plant_options(build)
    build.add_argument("--flight", metavar="SCENARIO",
                       help="build SpacecraftFlight.fmu instead: the flight computer as an FMI-LS-BUS CAN network FMU, "
                            "configured for this scenario (file or library name); it runs the bench's Python flight "
                            "software in the importing Python process")
    build.set_defaults(run=_fmu_build)


def _fmu_build(args: argparse.Namespace, context: Context) -> int:
    if args.flight:
        from hil.flight.fmu import build_flight_fmu
        from hil.scenario.library import find_scenario, load_scenario

        path = find_scenario(args.flight)
        load_scenario(path)  # refused here, with the field, rather than when the FMU is instantiated
        what = f"SpacecraftFlight.fmu for {path}, the flight computer as an FMI-LS-BUS CAN network FMU"
        return _built(what, lambda announce: build_flight_fmu(path, force=args.force, announce=announce))
    from hil.plant.build import build_fmu

    fmi, network = plant_fmu(args)
    what = "SpacecraftCAN.fmu, FMI 3.0 co-simulation with an FMI-LS-BUS CAN terminal" if network else \
        f"Spacecraft.fmu, FMI {fmi}.0 co-simulation"
    return _built(what, lambda announce: build_fmu(force=args.force, fmi=fmi, network=network, announce=announce))


def _built(what: str, build) -> int:
    """Build (or find in the cache) an FMU and print its path; stderr says which of the two it was."""
    announced = []

    def announce() -> None:
        announced.append(True)
        print(f"building {what}", file=sys.stderr)

    path = build(announce)
    if not announced:
        print(f"{what}: found in the cache (built from the same sources)", file=sys.stderr)
    print(path)
    return errors.PASSED
