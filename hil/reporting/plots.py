"""A run's report: summary.json and the plots, drawn with matplotlib's Agg canvas straight to PNG (the
paper's Figs. D1-D3, the wheel speeds and voltages, the estimation error within the estimator's 3 sigma,
and for a real-time run its timing), from the run's
history in memory. `python -m hil.reporting.plots` is the plotter process the CLI starts when a run begins: it
pays for importing matplotlib while the run goes on, then draws what it is sent on stdin."""

from __future__ import annotations

import gc
import io
import os
import pickle
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from hil import child_process, quaternion
from hil.judging.score import History
from hil.reporting.files import (
    ESTIMATION_PLOT,
    PLOTS,
    REQUIREMENTS_PLOT,
    TIMING_PLOT,
    write_atomically,
    write_summary,
)
from hil.reporting.plotter import Plotter, Request

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def draw(request: Request) -> list[Path]:
    paths = write_plots(request.history, request.target, request.out_dir, request.title)
    if request.jitter and request.latencies:
        paths.append(write_timing_plot(request.jitter, request.latencies, request.period, request.out_dir,
                                       request.title))
    if request.history.estimation:
        paths.append(write_estimation_plot(request.history.estimation, request.out_dir, request.title))
    if request.series:
        paths.append(write_requirements_plot(request.requirements, request.series, request.mode_names,
                                             request.out_dir, request.title))
    return paths


def gammas(history: History, target: np.ndarray) -> np.ndarray:
    """gamma_i, the vector part of the attitude relative to the target with gamma0 >= 0 (Eq. 11)."""
    return quaternion.error(np.array(history.beta), target)[:, 1:]


def figure(width: float, height: float) -> Figure:
    """A figure drawn straight to PNG (Agg, no pyplot: nothing of a GUI is loaded), margins fixed (a
    computed tight layout costs more than the drawing). matplotlib is imported here, on first use."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=110)
    FigureCanvasAgg(fig)
    return fig


def write_plots(history: History, target: np.ndarray, out_dir: Path, title: str) -> list[Path]:
    t = np.array(history.time)
    panels = [  # subscripts in Unicode, not mathtext: its parser costs a tenth of a second on first use
        ("Fig. D1: reduced attitude parameters", "γᵢ (-)", gammas(history, target)),
        ("Fig. D2: body angular velocity", "ωᵢ (rad/s)", np.array(history.omega)),
        ("Fig. D3: wheel torques", "τᵢ (N m)", np.array(history.tau)),
        ("Wheel speeds relative to the body (Eq. D1)", "Ωᵢ (rad/s)", np.array(history.Omega)),
        ("Wheel voltage commands", "V (V)", np.array(history.voltage)),
    ]
    paths = []
    fig = figure(7, 4)
    fig.subplots_adjust(left=0.13, right=0.97, bottom=0.12, top=0.86)
    ax = fig.add_subplot()
    ax.set_xlabel("t (s)")
    ax.grid(alpha=0.3)
    lines = [ax.plot(t, t, marker=marker, markevery=max(1, len(t) // 12), label=f"i = {i + 1}")[0]
             for i, marker in enumerate(("s", "v", "o"))]
    ax.legend()
    for filename, (heading, ylabel, values) in zip(PLOTS, panels):  # one figure, its lines given new data
        for i, line in enumerate(lines):
            line.set_ydata(values[:, i])
        ax.relim()
        ax.autoscale_view()
        ax.set_ylabel(ylabel)
        ax.set_title(f"{heading}\n{title}", fontsize=10, y=1.0)  # placed, not fitted around the ticks: no top ticks
        paths.append(save(fig, out_dir / filename))
    return paths


def save(fig: Figure, path: Path) -> Path:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", pil_kwargs={"compress_level": 1})  # fast to write; a few KB more
    write_atomically(path, buffer.getvalue())
    return path


def write_timing_plot(jitter: list[float], latencies: list[float], period: float, out_dir: Path,
                      title: str) -> Path:
    """A real-time run: how late each cycle started (against the deadline-miss line at half a period)
    and the distribution of command latency (SYNC sent to its command received)."""
    late_ms, latency_ms = np.array(jitter) * 1e3, np.array(latencies) * 1e3
    fig = figure(10, 4)
    ax_late, ax_latency = fig.subplots(1, 2)
    ax_late.plot(np.arange(late_ms.size) * period, np.maximum(late_ms, 1e-3), ".", markersize=2)
    ax_late.axhline(0.5 * period * 1e3, color="C3", label="deadline miss")
    ax_late.set_yscale("log")
    ax_late.set_xlabel("cycle start (s)")
    ax_late.set_ylabel("lateness (ms)")
    ax_late.legend()
    ax_latency.hist(latency_ms, bins=np.logspace(np.log10(max(latency_ms.min(), 1e-3)),
                                                 np.log10(latency_ms.max() * 1.01), 40))
    ax_latency.set_xscale("log")
    ax_latency.set_xlabel("command latency (ms)")
    ax_latency.set_ylabel("cycles")
    for ax in (ax_late, ax_latency):
        ax.grid(alpha=0.3)
    fig.suptitle(f"Real-time pacing at {1 / period:.0f} Hz: {title}", fontsize=10)
    fig.tight_layout()
    return save(fig, out_dir / TIMING_PLOT)


def write_estimation_plot(records: list[dict], out_dir: Path, title: str) -> Path:
    """The flight computer's estimation error against plant truth, per body axis, within the estimator's
    own +-3 sigma: the attitude (top) and the gyro bias (bottom)."""
    t = np.array([r["time"] for r in records])
    fig = figure(7, 6)
    fig.subplots_adjust(left=0.14, right=0.97, bottom=0.09, top=0.9, hspace=0.35)
    for ax, key, unit in zip(fig.subplots(2, 1, sharex=True), ("attitude", "bias"), ("rad", "rad/s")):
        error, bound = np.array([r[key] for r in records]), np.array([r[f"{key}_3sigma"] for r in records])
        for i in range(3):
            ax.plot(t, error[:, i], color=f"C{i}", linewidth=0.8, label=f"axis {i + 1}")
            ax.plot(t, bound[:, i], color=f"C{i}", linewidth=0.6, linestyle="--")
            ax.plot(t, -bound[:, i], color=f"C{i}", linewidth=0.6, linestyle="--")
        ax.set_ylabel(f"{key} error ({unit})")
        ax.grid(alpha=0.3)
    ax.set_xlabel("t (s)")
    fig.axes[0].legend(fontsize=8, ncol=3)
    fig.suptitle(f"Estimation error against plant truth, within the estimator's ±3σ (dashed)\n{title}", fontsize=10)
    return save(fig, out_dir / ESTIMATION_PLOT)


OVERLAYS = (("compare_d1_gamma.png", "Fig. D1: reduced attitude parameters", "γᵢ (-)", "gamma"),
            ("compare_d2_omega.png", "Fig. D2: body angular velocity", "ωᵢ (rad/s)", "omega"),
            ("compare_d3_torque.png", "Fig. D3: wheel torques", "τᵢ (N m)", "tau"),
            ("compare_wheel_speeds.png", "Wheel speeds relative to the body", "Ωᵢ (rad/s)", "Omega"))


def write_overlay_plots(runs: list[tuple[str, str, list[dict]]], out_dir: Path) -> list[Path]:
    """Figs. D1-D3 and the wheel speeds of two runs over each other (/plant/state records), each run a
    (label, where it came from, records): the first solid, the second dashed, one colour per axis."""
    paths = []
    for filename, heading, ylabel, field in OVERLAYS:
        fig = figure(7, 4)
        fig.subplots_adjust(left=0.13, right=0.97, bottom=0.12, top=0.82)
        ax = fig.add_subplot()
        for (label, _, records), style in zip(runs, ("-", "--")):
            t = np.array([r["time"] for r in records])
            values = np.array([r[field] for r in records]).reshape(len(records), -1)
            for i in range(values.shape[1]):
                ax.plot(t, values[:, i], style, color=f"C{i}", linewidth=1.0, label=f"{label}: {i + 1}")
        ax.set_xlabel("t (s)")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=2)
        (a, a_source, _), (b, b_source, _) = runs
        ax.set_title(f"{heading}\n{a} (solid): {a_source}\n{b} (dashed): {b_source}", fontsize=8)
        paths.append(save(fig, out_dir / filename))
    return paths


def write_requirements_plot(requirements: list[dict], series: dict[str, tuple[np.ndarray, np.ndarray]],
                            mode_names: tuple[str, ...], out_dir: Path, title: str) -> Path:
    """A panel per quantity judged: its value over the run, each requirement's bound drawn and its windows
    shaded (green where it was met, red where not)."""
    fig = figure(9.0, 2.4 * len(series) + 0.6)
    axes = fig.subplots(len(series), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (quantity, (t, values)) in zip(axes, series.items()):
        named = quantity == "mode"
        ax.step(t, values, where="post", linewidth=1.0, color="C0") if named else \
            ax.semilogy(t, np.maximum(values, 1e-12), linewidth=1.0, color="C0")
        for r in (r for r in requirements if r["quantity"] == quantity):
            colour = "C2" if r["passed"] else "C3"
            for start, end in r["windows"]:
                ax.axvspan(start, end, color=colour, alpha=0.15, linewidth=0)
            if not named and r["bound"] is not None:
                ax.axhline(r["bound"], color=colour, linestyle="--", linewidth=1.0, label=f"{r['id']}: {r['bound']:g}")
            elif named:
                ax.axhline(mode_names.index(r["bound"]), color=colour, linestyle="--", linewidth=1.0, label=r["id"])
        if named:
            ax.set_yticks(range(len(mode_names)), mode_names, fontsize=7)
        ax.set_ylabel(quantity.replace("_", " "), fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=4, loc="upper right")
    axes[0].set_title(f"{title}: requirements, their windows (green met, red not) and bounds", fontsize=9)
    axes[-1].set_xlabel("t (s)")
    return save(fig, out_dir / REQUIREMENTS_PLOT)


def write_report(result, scenario, out_dir: Path, plots: bool = True, plotter: Plotter | None = None) -> None:
    """Everything a run leaves beside its run.mcap: summary.json, the plots, and for a real-time run
    its timing. With a plotter the plots are under way on return (`plotter.finish()` waits for them)."""
    write_summary(result.summary, out_dir)
    if not plots:
        return
    from hil.icd.database import mode_numbers  # the bench's process: the plotter's stays without cantools

    modes = tuple(sorted(mode_numbers(), key=mode_numbers().__getitem__))
    request = Request(result.history, scenario.target, out_dir, scenario.name, scenario.period, result.pacing.jitter,
                      result.rig.latencies, result.summary["requirements"], result.requirement_series, modes)
    if plotter is not None:
        plotter.send(request)
    else:
        draw(request)


def main() -> None:
    child_process.die_with_parent()
    os.nice(10)  # the run comes first: this process imports and waits on what the two cores leave over
    figure(1, 1)  # matplotlib imported now, while the run goes on
    request = pickle.load(sys.stdin.buffer)
    draw(request)
    gc.freeze()  # matplotlib's objects die with the process: shutdown does not walk them (0.05-0.1 s)


if __name__ == "__main__":
    main()
