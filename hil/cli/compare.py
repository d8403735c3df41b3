"""`hil compare A B`: two runs side by side, the first frame in which they part, overlay plots."""

from __future__ import annotations

import argparse
from pathlib import Path

from hil import errors
from hil.cli.common import Context
from hil.cli.tables import Column, show


def add(commands: argparse._SubParsersAction) -> None:
    compare = commands.add_parser("compare", help="two runs side by side: summaries, the first frame that "
                                                  "differs, overlay plots; exit 0 when they agree, 1 when not")
    compare.add_argument("a", help="a run's directory (run.mcap, summary.json) or a log")
    compare.add_argument("b", help="the other")
    compare.add_argument("--atol", action="append", default=[], metavar="KEY=VALUE",
                         help="a summary key's absolute tolerance, in its unit (repeatable; default 0: the same)")
    compare.add_argument("--rtol", type=float, default=0.0, help="relative tolerance on every summary number")
    compare.add_argument("--out", help="directory for the overlay plots of Figs. D1-D3 and the wheel speeds")
    compare.set_defaults(run=_compare)


def _compare(args: argparse.Namespace, context: Context) -> int:
    from rich.console import Console

    from hil.reviewing import comparison
    from hil.running.outdir import check_output_dir, refuse_another_run

    atol = comparison.tolerances(args.atol)
    if not args.rtol >= 0:
        raise errors.BadInputError(f"--rtol {args.rtol}: a tolerance is a number >= 0")
    if args.out:
        refuse_another_run(Path(args.out), "the overlay plots")  # a run's directory is not the comparison's
        check_output_dir(Path(args.out), "the overlay plots")
    a, b = comparison.load(args.a), comparison.load(args.b)
    for side, run in (("A", a), ("B", b)):
        if not run.log.complete:
            raise errors.BadInputError(f"{side}: {run.log.path} is damaged or cut short ({run.log.problem}): "
                                       "a comparison needs two whole logs")
    console = Console()
    console.print(f"A: {a.name}\nB: {b.name}", highlight=False)
    differences = []
    if a.summary is not None and b.summary is not None:
        differences = comparison.summary_differences(a.summary, b.summary, atol, args.rtol)
        _difference_table("summaries: the keys that differ", [d for d in differences if d.compared])
        _difference_table("not compared (the machine's numbers, or what a run could not measure)",
                          [d for d in differences if not d.compared])
        if not differences:
            console.print("summaries: the same")
    else:
        console.print("summaries: not compared (a summary.json is missing beside a log)")
    first = comparison.first_frame_difference(a.log, b.log)
    if first is None:
        console.print(f"frames: the same, {len(comparison.compared_frames(a.log))} of them (AP_TIMING left out: "
                      "it measures the machine)")
    else:
        console.print(f"frames: the first that differs is number {first.index + 1} (AP_TIMING left out; times "
                      f"from each log's first frame)\n"
                      f"  A: {comparison.describe_frame(first.a, comparison.start_time(a.log))}\n"
                      f"  B: {comparison.describe_frame(first.b, comparison.start_time(b.log))}",
                      highlight=False)
    if args.out and a.log.truth and b.log.truth:
        from hil.reporting.plots import write_overlay_plots

        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        paths = write_overlay_plots([("A", a.name, a.log.truth), ("B", b.name, b.log.truth)], out)
        console.print(f"wrote {len(paths)} overlay plots in {out}")
    agree = first is None and not any(d.compared for d in differences)
    console.print("AGREE" if agree else "DIFFER")
    return errors.PASSED if agree else errors.FAILED


def _difference_table(title: str, differences: list) -> None:
    from hil.reviewing.comparison import both_numbers

    if not differences:
        return
    rows = [(d.key + (f" ({d.unit})" if d.unit else ""), d.a, d.b,
             d.b - d.a if both_numbers(d.a, d.b) else None) for d in differences]
    show(title, ["key (unit)", Column("A"), Column("B"), Column("B - A")], rows, digits=9)
