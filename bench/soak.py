"""The full test tier run again and again with a second process loading the machine: how often the
README's test command is green, not how fast it is. Each run is `pytest` started as a terminal starts
it (SIGINT at its default), at a lower priority than the suite's own processes only by `nice 5`, while a
busy loop at `nice 19` takes what is left of the CPU; each run's exit code, its last line and its wall
time go to a JSON-lines file as it ends, so a soak stopped half way keeps what it measured.

    python bench/soak.py --runs 20 --out soak.jsonl     # from a clean checkout with its own venv
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

BUSY = "while True:\n    pass\n"


def _sigint_default() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)  # a runner started in the background inherits it ignored


def soak(runs: int, out: Path, pytest_args: list[str]) -> int:
    """The number of runs that were not green."""
    load = subprocess.Popen(["nice", "-n", "19", sys.executable, "-c", BUSY])
    red = 0
    try:
        for k in range(1, runs + 1):
            started = time.monotonic()
            run = subprocess.run(["nice", "-n", "5", sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                                  *pytest_args], capture_output=True, text=True, preexec_fn=_sigint_default)
            lines = run.stdout.strip().splitlines()
            record = {"run": k, "exit": run.returncode, "wall_s": round(time.monotonic() - started, 1),
                      "last_line": lines[-1] if lines else "",
                      "failed": [line for line in lines if line.startswith(("FAILED", "ERROR"))]}
            red += run.returncode != 0
            with out.open("a") as log:
                log.write(json.dumps(record) + "\n")
            print(f"run {k} of {runs}: exit {run.returncode} in {record['wall_s']:.0f} s, {record['last_line']}",
                  flush=True)
    finally:
        load.kill()
        load.wait()
    return red


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--out", type=Path, default=Path("soak.jsonl"))
    parser.add_argument("pytest_args", nargs="*", help="passed to pytest (default: the full tier)")
    args, rest = parser.parse_known_args()
    args.pytest_args += rest
    if os.environ.get("PYTEST_ADDOPTS"):
        print(f"note: PYTEST_ADDOPTS={os.environ['PYTEST_ADDOPTS']} applies to every run", flush=True)
    red = soak(args.runs, args.out, args.pytest_args)
    print(f"{args.runs - red} of {args.runs} runs green; each run in {args.out}")
    sys.exit(1 if red else 0)


if __name__ == "__main__":
    main()
