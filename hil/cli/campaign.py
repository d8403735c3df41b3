"""`hil campaign`: a Monte Carlo campaign on a Dask cluster, and its verbs on a finished one: `rerun` a
case alone, the `worst` cases by a key, a `plot` of any two columns."""

from __future__ import annotations

import argparse
from pathlib import Path

from hil import errors
from hil.cli.common import Context, Parser, count, show_library
from hil.cli.progress import progress_display
from hil.cli.run import print_run
from hil.cli.tables import Column, cell, plural, show
from hil.summary import label


def add(commands: argparse._SubParsersAction) -> None:
    campaign = commands.add_parser(
        "campaign", help="a Monte Carlo campaign: dispersed cases through the bench, on a Dask cluster",
        usage="hil campaign CAMPAIGN [--out DIR] [--workers N | --scheduler ADDRESS] [--resume] [--bus MODE]\n"
              "       hil campaign --list\n" + "".join(f"       hil campaign {verb} {usage}\n"
                                                      for verb, (usage, _, _) in VERBS.items()))
    campaign.add_argument("campaign", nargs="?", metavar="CAMPAIGN", help="a campaign file or library name")
    campaign.add_argument("--list", action="store_true", help="list the campaign library")
    campaign.add_argument("--out", help="output directory (default runs/NAME)")
    campaign.add_argument("--workers", type=count(1, 4096), help="worker processes of the local cluster "
                                                                "(default one per core)")
    campaign.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask cluster, e.g. tcp://HOST:8786")
    campaign.add_argument("--resume", action="store_true", help="run only the cases DIR does not hold yet")
    campaign.add_argument("--bus", help="every case's bus: virtual (default), processes, INTERFACE:CHANNEL")
    campaign.add_argument("--no-case-reports", action="store_true",
                          help="the campaign's report.html only, none for each kept case")
    campaign.set_defaults(run=_campaign)


def verb_arguments(argv: list[str]) -> argparse.Namespace | None:
    """`hil [-v] campaign VERB ...` parsed by that verb's own parser (its arguments and nothing else), or
    None for any other command line."""
    commands = [i for i, word in enumerate(argv) if not word.startswith("-")]
    if len(commands) < 2 or argv[commands[0]] != "campaign" or argv[commands[1]] not in VERBS:
        return None
    first, verb = commands[0], argv[commands[1]]
    _, about, arguments = VERBS[verb]
    parser = Parser(prog=f"hil campaign {verb}", description=about)
    parser.add_argument("-v", "--verbose", action="count", default=0, help="log more (-v info, -vv debug)")
    arguments(parser)
    return parser.parse_args(argv[:first] + argv[commands[1] + 1:])


def _rerun_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("directory", metavar="DIR", help="a finished campaign's output directory")
    parser.add_argument("case", metavar="CASE", type=count(0, 10**9), help="the case number")
    parser.add_argument("--out", help="where the case's run goes (default DIR/rerun/CASE)")
    parser.set_defaults(run=_rerun)


def _worst_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("directory", metavar="DIR", help="a finished campaign's output directory")
    parser.add_argument("key", metavar="KEY", help="a numeric column of its results.parquet")
    parser.add_argument("-n", type=count(1, 1_000_000), default=10, help="how many cases (default 10)")
    parser.set_defaults(run=_worst)


def _plot_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("directory", metavar="DIR", help="a finished campaign's output directory")
    parser.add_argument("x", metavar="X", help="the column along the horizontal axis")
    parser.add_argument("y", metavar="Y", help="the column along the vertical axis")
    parser.add_argument("--color", metavar="Z", help="the column that colours the points")
    parser.add_argument("--out", metavar="PNG", help="the picture (default DIR/plot_X_Y.png)")
    parser.set_defaults(run=_plot)


def _campaign(args: argparse.Namespace, context: Context) -> int:
    if args.list:
        return show_library("campaigns")
    if args.campaign is None:
        raise errors.BadInputError("hil campaign: give one campaign file or library name (or rerun DIR CASE, "
                                   "worst DIR KEY, plot DIR X Y)")
    from hil.campaign.loading import load_campaign
    from hil.campaign.runner import run_campaign

    campaign, _, _ = load_campaign(args.campaign)
    out = Path(args.out or Path("runs") / campaign.name)
    context.error_dir = out
    context.left = lambda: _campaign_left(out, args.campaign)
    with progress_display() as bar:
        task = bar.add_task(campaign.name, total=campaign.runs)

        def progress(done: int, total: int, bad: int) -> None:
            bar.update(task, completed=done, description=f"{campaign.name} ({bad} not passed so far)")

        result = run_campaign(args.campaign, out, workers=args.workers, scheduler=args.scheduler,
                              resume=args.resume, bus=args.bus, progress=progress,
                              announce=lambda link: bar.console.print(f"Dask dashboard: {link}"))
    print_campaign_summary(result.summary)
    from hil.pages import write_pages

    with progress_display() as bar:
        task = bar.add_task("report pages", total=None)
        pages = write_pages(out, cases=not args.no_case_reports,
                            progress=lambda done, total: bar.update(task, completed=done, total=total))
    print(f"wrote {out / 'results.parquet'}, {out / 'campaign.json'}, plots and {pages[0]} in {out}"
          + (f" ({len(pages) - 1} kept cases' reports beside their logs)" if len(pages) > 1 else ""))
    return errors.PASSED if result.summary["passed"] else errors.FAILED


def _campaign_left(out: Path, target: str) -> str:
    from hil.campaign.results import JOURNAL, read_journal

    finished = len(read_journal(out / JOURNAL))
    if not finished:
        return "no case had finished"
    return (f"the {finished} finished cases are in {out / JOURNAL}; `hil campaign {target} --out {out} --resume` "
            "flies the rest")


def print_campaign_summary(summary: dict) -> None:
    """A campaign's verdict and percentiles as a table that keeps every number whole at any width."""
    low, high = summary["success_rate_95"]
    title = (f"campaign {summary['campaign']}: {summary['status'].upper()}: {summary['passed_cases']} passed, "
             f"{summary['failed_cases']} failed, {summary['error_cases']} errors of {summary['finished']}; "
             f"success rate {cell(summary['success_rate'])} (95 % {low:.4f} to {high:.4f})")
    columns = ("p50", "p90", "p99", "max", "missing")
    rows = [(label(key), *(spread[c] for c in columns))
            for key, spread in summary["percentiles"].items()]
    show(title, ["quantity", *map(Column, columns)], rows, digits=4)
    if summary.get("requirement_rates"):
        show("requirements: the cases meeting each", ["id", *map(Column, ("met", "cases", "rate", "95 % low",
                                                                           "never anchored", "not measured"))],
             [(name, r["met"], r["cases"], r["rate"], r["rate_95"][0], r["never_anchored"], r["not_measured"])
              for name, r in summary["requirement_rates"].items()], digits=4)
    for failure in summary["failures"]:
        print(f"FAIL: {failure}")


def _worst(args: argparse.Namespace, context: Context) -> int:
    from hil.campaign import exploration

    directory = Path(args.directory)
    rows = exploration.load_rows(directory)
    key = exploration.checked(args.key, rows, "hil campaign worst:")
    cases = exploration.worst(rows, key, args.n)
    which = f"the {plural(len(cases), 'worst case')}" if len(cases) == args.n else \
        f"all {plural(len(cases), 'case')} with a {key}"
    show(f"{which} of {directory} by {key} ({exploration.unit(key)}), largest first",
         [Column("case"), Column(key), Column("status", right=False)],
         [(row["case"], row[key], row.get("status")) for row in cases])
    for row in cases:  # whole lines, to copy: a table cell would fold them at the terminal's width
        print(f"hil campaign rerun {directory} {row['case']}")
    return errors.PASSED


def _plot(args: argparse.Namespace, context: Context) -> int:
    from hil.campaign import exploration
    from hil.running.outdir import check_output_file

    directory = Path(args.directory)
    rows = exploration.load_rows(directory)
    x, y = (exploration.checked(c, rows, f"hil campaign plot: {axis}") for axis, c in (("X", args.x), ("Y", args.y)))
    color = None if args.color is None else exploration.checked(args.color, rows, "hil campaign plot: --color")
    path = Path(args.out) if args.out else directory / f"plot_{x}_{y}.png".replace("[", "_").replace("]", "")
    check_output_file(path, "the plot")
    exploration.write_scatter(rows, x, y, color, f"campaign {exploration.campaign_name(directory)}: {y} against {x}, "
                                                 f"{plural(len(rows), 'case')}", path)
    print(f"wrote {path}")
    return errors.PASSED


def _rerun(args: argparse.Namespace, context: Context) -> int:
    from hil.campaign.runner import rerun_case

    directory, k = Path(args.directory), args.case
    out = Path(args.out or directory / "rerun" / f"{k:05d}")
    context.error_dir = out
    with progress_display() as bar:
        task = bar.add_task(f"case {k}", total=None)
        result, differences, machine = rerun_case(directory, k, out,
                                                  progress=lambda done, n: bar.update(task, completed=done, total=n))
    print_run(result, f"case {k}")
    from hil.pages import write_pages

    write_pages(out)
    if differences:
        raise errors.BenchError(f"case {k} did not reproduce the campaign's row: {', '.join(differences)} differ")
    print(f"case {k} reproduces the campaign's row (timing left out); its run is in {out}")
    if machine:
        print(f"the campaign failed case {k} on the machine's timing, which this run did not: {'; '.join(machine)}")
    return errors.PASSED if result.summary["passed"] else errors.FAILED


VERBS = {  # a finished campaign's verbs: their usage, what each does, and its arguments
    "rerun": ("DIR CASE [--out OUT]", "a case flown again alone, as the campaign flew it, with its full log and plots",
              _rerun_arguments),
    "worst": ("DIR KEY [-n N]", "the cases with the largest values of a key, each with its rerun command",
              _worst_arguments),
    "plot": ("DIR X Y [--color Z] [--out PNG]", "any two columns of results.parquet against each other, coloured by "
             "a third", _plot_arguments),
}
