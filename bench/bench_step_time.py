"""The flight computer's control step, as its execution-time monitor reports it (AP_TIMING, thread CPU
time), through the whole bench: in lock-step for the paper's case and envelope cases, and in real time
for the library's real-time case (a tumble braked first, then a 150 deg slew) at 10 Hz and at 100 Hz,
each real-time run beside the machine's own pacing floor measured right after it (bench_loop's bare
loop: sleep to each deadline, then spin for what a bench cycle costs)."""

import argparse

import numpy as np
from bench_loop import machine_jitter  # the script beside this one

from hil.campaign.cases import case
from hil.campaign.loading import load_campaign
from hil.running.runner import run_scenario
from hil.scenario.library import library, load_scenario


def steps_ms(scenario) -> tuple[np.ndarray, dict]:
    """Every control step's thread CPU time (ms) as the rig read it from AP_TIMING, and the summary."""
    result = run_scenario(scenario, None, log="none")
    return np.array([cpu for cpu, _ in result.rig.firmware_steps]), result.summary


def row(label: str, steps: np.ndarray, extra: str = "") -> str:
    p50, p99, worst = np.percentile(steps, (50, 99, 100))
    return f"| {label} | {steps.size} | {p50:.3f} | {p99:.3f} | {worst:.3f} |{extra}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--cases", type=int, default=20, help="envelope cases in lock-step (default 20)")
    parser.add_argument("--runs", type=int, default=3, help="real-time runs per rate (default 3)")
    parser.add_argument("--realtime-only", action="store_true", help="the real-time runs alone")
    args = parser.parse_args()
    print("| run | steps | p50 ms | p99 ms | max ms | |")
    print("| --- | --- | --- | --- | --- | --- |")
    if not args.realtime_only:
        lock_step(args.cases)
    realtime = load_scenario(library()["realtime_tumble_150deg"])
    for rate in (10.0, 100.0):
        s = realtime.with_values({"autopilot.rate_hz": rate})
        for run in range(args.runs):
            steps, summary = steps_ms(s)
            _, floor99, floor_worst, floor_misses = machine_jitter(min(s.duration, 20.0), s.period, 0.3e-3)
            latency = summary["command_latency_ms_p50_p99_max"]
            print(row(f"real time {rate:.0f} Hz, run {run + 1}", steps,
                      f" latency max {latency[2]:.2f} ms, deadline misses {summary['deadline_misses']}, overruns "
                      f"{summary['firmware_overruns']}; floor: jitter p99 {floor99:.3f} ms, max {floor_worst:.2f} ms, "
                      f"misses {floor_misses} |"))


def lock_step(cases: int) -> None:
    """The paper's case and the first envelope cases, in lock-step."""
    paper = load_scenario(library()["vadali_junkins_100deg"])
    steps, summary = steps_ms(paper)
    print(row("lock-step: the paper's case", steps, f" overruns {summary['firmware_overruns']} |"))
    campaign, base, _ = load_campaign("envelope")
    pooled, worst_case = [], []
    for k in range(cases):
        steps, summary = steps_ms(case(campaign, base, k)[0])
        pooled.append(steps)
        worst_case.append(summary["firmware_overruns"])
    print(row(f"lock-step: {cases} envelope cases", np.concatenate(pooled), f" overruns {sum(worst_case)} |"))


if __name__ == "__main__":
    main()
