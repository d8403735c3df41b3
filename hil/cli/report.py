"""`hil report DIR`: the HTML test report of a finished run, suite or campaign, written (or written again)
as DIR/report.html; a suite's runs and a campaign's kept cases get theirs too, each linking back."""

from __future__ import annotations

import argparse
from pathlib import Path

from hil.cli.common import Context


def add(commands: argparse._SubParsersAction) -> None:
    report = commands.add_parser("report", help="write DIR/report.html for a finished run, suite or campaign: one "
                                                "self-contained page a browser opens offline")
    report.add_argument("dir", help="a run's, a suite's or a campaign's output directory")
    report.add_argument("--no-case-reports", action="store_true",
                        help="a suite's or a campaign's own page only, not one per run or kept case")
    report.set_defaults(run=_report)


def _report(args: argparse.Namespace, context: Context) -> int:
    from hil import errors
    from hil.cli.progress import progress_display
    from hil.pages import write_pages

    with progress_display() as bar:
        task = bar.add_task("report pages", total=None)
        pages = write_pages(Path(args.dir), cases=not args.no_case_reports,
                            progress=lambda done, total: bar.update(task, completed=done, total=total))
    print(f"wrote {pages[0]}" + (f" and {len(pages) - 1} pages of its runs" if len(pages) > 1 else ""))
    return errors.PASSED
