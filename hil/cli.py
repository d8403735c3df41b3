"""The `hil` command: a thin shell over the bench's library."""

from __future__ import annotations

import argparse
import sys

from hil.fmu_build import FmuBuildError, build_fmu


def _fmu_build(args: argparse.Namespace) -> int:
    print("building Spacecraft.fmu from fmu/ (cached by source hash)", file=sys.stderr)
    print(build_fmu(force=args.force))
    return 0


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(prog="hil", description="Spacecraft slew HIL bench")
    commands = top.add_subparsers(dest="command", required=True)
    fmu = commands.add_parser("fmu", help="the plant FMU").add_subparsers(dest="fmu_command", required=True)
    build = fmu.add_parser("build", help="build Spacecraft.fmu (cached) and print its path")
    build.add_argument("--force", action="store_true", help="rebuild even if the sources did not change")
    build.set_defaults(run=_fmu_build)
    return top


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.run(args)
    except FmuBuildError as error:
        print(f"hil: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
