"""Run reports: summary.json and the plots (the paper's Figs. D1-D3, wheel speeds, voltages, and for a
real-time run its timing), drawn from the run's history in memory."""

from __future__ import annotations

import io
import json
import os
import tempfile
from pathlib import Path

import numpy as np

from hil import quaternion
from hil.score import History

PLOTS = ("fig_d1_gamma.png", "fig_d2_omega.png", "fig_d3_torque.png", "wheel_speeds.png", "wheel_voltages.png")
TIMING_PLOT = "timing.png"


def write_atomically(path: Path, data: bytes) -> None:
    """Write to a temporary name beside `path`, then rename over it: a reader never sees half a file, and a
    symbolic link at `path` is replaced, never followed."""
    handle, partial = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(handle, "wb") as file:
            file.write(data)
        os.replace(partial, path)
    except BaseException:
        Path(partial).unlink(missing_ok=True)
        raise


def write_summary(summary: dict, out_dir: Path) -> Path:
    path = out_dir / "summary.json"
    write_atomically(path, (json.dumps(summary, indent=2) + "\n").encode())
    return path


def gammas(history: History, target: np.ndarray) -> np.ndarray:
    """gamma_i, the vector part of the attitude relative to the target with gamma0 >= 0 (Eq. 11)."""
    return np.array([quaternion.error(b, target)[1:] for b in history.beta])


def write_plots(history: History, target: np.ndarray, out_dir: Path, title: str) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.array(history.time)
    panels = [
        ("Fig. D1: reduced attitude parameters", r"$\gamma_i$ (-)", gammas(history, target)),
        ("Fig. D2: body angular velocity", r"$\omega_i$ (rad/s)", np.array(history.omega)),
        ("Fig. D3: wheel torques", r"$\tau_i$ (N m)", np.array(history.tau)),
        ("Wheel speeds relative to the body (Eq. D1)", r"$\Omega_i$ (rad/s)", np.array(history.Omega)),
        ("Wheel voltage commands", "V (V)", np.array(history.voltage)),
    ]
    paths = []
    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    for filename, (heading, ylabel, values) in zip(PLOTS, panels):
        ax.clear()
        for i, marker in enumerate(("s", "v", "o")):
            ax.plot(t, values[:, i], marker=marker, markevery=max(1, len(t) // 12), label=f"i = {i + 1}")
        ax.set_xlabel("t (s)")
        ax.set_ylabel(ylabel)
        ax.set_title(f"{heading}\n{title}", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend()
        fig.tight_layout()
        paths.append(_save(fig, out_dir / filename))
    plt.close(fig)
    return paths


def _save(fig, path: Path) -> Path:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    write_atomically(path, buffer.getvalue())
    return path


def write_timing_plot(jitter: list[float], latencies: list[float], period: float, out_dir: Path,
                      title: str) -> Path:
    """A real-time run: how late each cycle started (against the deadline-miss line at half a period)
    and the distribution of command latency (SYNC sent to its command received)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    late_ms, latency_ms = np.array(jitter) * 1e3, np.array(latencies) * 1e3
    fig, (ax_late, ax_latency) = plt.subplots(1, 2, figsize=(10, 4), dpi=110)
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
    path = _save(fig, out_dir / TIMING_PLOT)
    plt.close(fig)
    return path


def write_report(result, scenario, out_dir: Path, plots: bool = True) -> None:
    """Everything a run leaves beside its run.mcap: summary.json, the plots, and for a real-time run
    its timing."""
    write_summary(result.summary, out_dir)
    if not plots:
        return
    write_plots(result.history, scenario.target, out_dir, scenario.name)
    if result.pacing.jitter and result.rig.latencies:
        write_timing_plot(result.pacing.jitter, result.rig.latencies, scenario.period, out_dir, scenario.name)
