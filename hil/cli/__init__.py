"""The `hil` command: a thin shell over the bench's library.

Exit codes (hil.errors): 0 passed, 1 a criterion failed, 2 bad input (one line naming the file and the
field or option), 3 internal error (one line; the traceback in a file it names), 130 interrupted (Ctrl-C),
143 terminated (SIGTERM). Environment: HIL_CACHE_DIR (where FMUs are built and unpacked and regulator gains
kept; default the user cache directory), HIL_MAX_CYCLES (the run-length limit, default 200 000 cycles), and
python-can's own CAN_INTERFACE, CAN_CHANNEL, CAN_BITRATE, CAN_CONFIG and ~/.canrc for commands that face a
bus."""

from __future__ import annotations

import argparse
import gc
import logging
import signal
import sys
import tempfile
import traceback
from pathlib import Path

from hil import errors
from hil.cli import autopilot, campaign, compare, export, fmu, inspect, replay, report, run, suite
from hil.cli.common import Context, Parser, UsageError, stopped


class Terminated(BaseException):
    """SIGTERM: unwinds like Ctrl-C, so every run finishes its log and stops its helper processes."""


def _terminate(signum: int, frame: object) -> None:
    raise Terminated


# the order `hil --help` lists
COMMANDS = (fmu, run, suite, campaign, report, autopilot, replay, inspect, compare, export)


def parser() -> argparse.ArgumentParser:
    from hil import __version__

    top = Parser(prog="hil", description="Spacecraft slew HIL bench",
                 epilog="exit codes: 0 passed, 1 a criterion failed, 2 bad input, 3 internal error, "
                        "130 interrupted, 143 terminated")
    top.add_argument("--version", action="version", version=f"hil {__version__}")
    top.add_argument("-v", "--verbose", action="count", default=0, help="log more (-v info, -vv debug)")
    commands = top.add_subparsers(dest="command", required=True)
    for module in COMMANDS:
        module.add(commands)
    return top


def _internal_error(context: Context, error: BaseException) -> int:
    folder = context.error_dir
    try:
        Path(folder).mkdir(parents=True, exist_ok=True)  # type: ignore[arg-type]
        path = Path(tempfile.mkstemp(dir=folder, prefix="hil-error-", suffix=".txt")[1])
    except (OSError, TypeError):
        path = Path(tempfile.mkstemp(prefix="hil-error-", suffix=".txt")[1])
    path.write_text(traceback.format_exc())
    print(f"hil: internal error: {type(error).__name__}: {str(error).splitlines()[0] if str(error) else ''} "
          f"(the traceback is in {path})", file=sys.stderr)
    return errors.INTERNAL_ERROR


def command() -> int:
    """The `hil` command as a process: main(), then the process ends with its objects frozen, so that the
    interpreter's shutdown collections do not walk all of them (0.09 s after a run)."""
    code = main()
    gc.freeze()
    return code


def main(argv: list[str] | None = None) -> int:
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        return _main(argv)
    finally:
        signal.signal(signal.SIGTERM, previous)


def _main(argv: list[str] | None) -> int:
    context = Context()
    try:
        words = sys.argv[1:] if argv is None else argv
        args = campaign.verb_arguments(words) or parser().parse_args(words)
        logging.basicConfig(level=(logging.WARNING, logging.INFO, logging.DEBUG)[min(args.verbose, 2)],
                            format="%(levelname)s %(name)s: %(message)s")
        if not args.verbose:  # python-can warns of every driver library it lacks; the bench says what matters
            logging.getLogger("can").setLevel(logging.ERROR)
        return args.run(args, context)
    except errors.BadInputError as error:
        print(error if isinstance(error, UsageError) else f"hil: {error}", file=sys.stderr)
        return errors.BAD_INPUT
    except KeyboardInterrupt:
        return stopped(context, "interrupted", errors.INTERRUPTED)
    except Terminated:
        return stopped(context, "terminated", errors.TERMINATED)
    except OSError as error:
        if error.filename is None:
            return _internal_error(context, error)
        print(f"hil: {error.strerror or error}: {error.filename}", file=sys.stderr)  # a file it was pointed at
        return errors.BAD_INPUT
    except Exception as error:  # the bench could not finish (BenchError), or a bug: the story is in the file
        return _internal_error(context, error)
