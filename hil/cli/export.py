"""`hil export`: a log's frames in any format python-can writes."""

from __future__ import annotations

import argparse
from pathlib import Path

from hil import errors
from hil.cli.common import Context, damaged, read_log
from hil.cli.tables import plural


def add(commands: argparse._SubParsersAction) -> None:
    export = commands.add_parser("export", help="write the frames of a log in another format, through python-can")
    export.add_argument("log")
    export.add_argument("--format", help="asc, blf, csv, db, log, trc, txt, ... (default: the suffix of --out)")
    export.add_argument("--out", help="output file (default: beside the log, with the format's suffix)")
    export.add_argument("--channel", type=int, default=1, help="the channel number ASC, BLF and TRC files get "
                                                                 "(default 1)")
    export.set_defaults(run=_export)


def _export(args: argparse.Namespace, context: Context) -> int:
    from hil.log.export import export, export_target
    from hil.running.outdir import check_output_file

    target, fmt = export_target(Path(args.log), args.format, Path(args.out) if args.out else None)
    check_output_file(target, "the export")
    log = read_log(args.log)
    if not log.complete:
        return damaged(log, "nothing was exported")
    export(log, target, fmt, args.channel)
    print(f"wrote {plural(log.frame_count, 'frame')} to {target}")
    return errors.PASSED
