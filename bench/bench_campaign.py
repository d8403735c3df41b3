"""Campaign throughput, measured side by side in one run: the lock-step loop of one paper run alone, N
cases of it on one Dask worker (the per-case overhead: dispatch, drawing, the row), the same N on two
workers (the scaling on this 2-core machine), and the cases per hour with the projected wall time of
10,000 cases. The workers are warmed up first (imports, the unpacked FMU): what is timed is the steady
state a long campaign lives in. Each figure is the best of --repeat runs."""

import argparse
import tempfile
import time
from pathlib import Path

from hil.campaign.cluster import client
from hil.campaign.loading import load_campaign
from hil.campaign.worker import Plan, run_case
from hil.plant.build import build_fmu
from hil.running.runner import NONE, run_scenario

CAMPAIGN = 'base = "vadali_junkins_100deg"\nruns = 1000\nseed = 1\nretain = "none"\n'


def loop_time(plan: Plan, fmu: bytes, repeat: int) -> float:
    """One case's lock-step loop in this process, as run_scenario times it (no Dask, no row)."""
    return min(run_scenario(plan.base, None, fmu=fmu, log=NONE).summary["wall_time_s"] for _ in range(repeat))


def cases_time(plan: Plan, fmu: bytes, workers: int, cases: int, repeat: int) -> float:
    """Wall time of `cases` cases on a warm local cluster of `workers` processes."""
    with client(workers) as dask:
        shipped_plan, shipped_fmu = dask.scatter([plan, fmu], broadcast=True)
        dask.gather([dask.submit(run_case, shipped_plan, k, shipped_fmu, pure=False) for k in range(workers)])
        best = float("inf")
        for r in range(repeat):
            start = time.perf_counter()
            futures = [dask.submit(run_case, shipped_plan, k, shipped_fmu, pure=False)
                       for k in range(workers + r * cases, workers + (r + 1) * cases)]
            rows = [outcome.row for outcome in dask.gather(futures)]
            best = min(best, time.perf_counter() - start)
            assert all(row["status"] == "pass" for row in rows), [row["reason"] for row in rows]
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--cases", type=int, default=12)
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "paper.toml"
        path.write_text(CAMPAIGN)
        campaign, base, _ = load_campaign(path)
    plan, fmu = Plan(campaign, base), build_fmu().read_bytes()
    loop_time(plan, fmu, 1)  # warm-up: imports, the unpacked FMU
    loop = loop_time(plan, fmu, args.repeat)
    one = cases_time(plan, fmu, 1, args.cases, args.repeat)
    two = cases_time(plan, fmu, 2, args.cases, args.repeat)
    print(f"{args.cases} cases of the paper's scenario (1000 cycles each), best of {args.repeat}:")
    print(f"  one run's lock-step loop alone:   {loop * 1e3:8.1f} ms")
    print(f"  per case on 1 worker:             {one / args.cases * 1e3:8.1f} ms  = "
          f"{one / (args.cases * loop):.3f} x the loop (goal <= 1.15)")
    print(f"  per case on 2 workers:            {two / args.cases * 1e3:8.1f} ms  -> throughput "
          f"{one / two:.2f} x of 1 worker (goal >= 1.7)")
    per_hour = {1: args.cases / one * 3600, 2: args.cases / two * 3600}
    for w, rate in per_hour.items():
        print(f"  {w} worker(s): {rate:8.0f} cases/hour; 10,000 cases in {10_000 / rate:.2f} h")
    per_worker = per_hour[1]
    for w in (8, 32, 128):
        print(f"  projected on {w} workers at the 1-worker rate: 10,000 cases in "
              f"{10_000 / (per_worker * w) * 60:.1f} min")


if __name__ == "__main__":
    main()
