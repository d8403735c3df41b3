"""Run reports: summary.json and the plots (the paper's Figs. D1-D3, wheel speeds, voltages, and for a
real-time run its timing)."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from firmware_model.attitude import reduced_attitude, relative_to_target  # noqa: E402
from hil.scenario import quaternion_from_axis_angle  # noqa: E402


def write_report(result, scenario, out_dir: Path) -> None:
    """Everything a run leaves beside its run.mcap: summary.json, the plots, and for a real-time run
    its timing."""
    write_summary(result.summary, out_dir)
    target = quaternion_from_axis_angle(scenario.manoeuvre.target_axis, scenario.manoeuvre.target_angle_deg)
    write_plots(result.history, target, out_dir, scenario.name)
    if result.rig.jitter and result.rig.latencies:
        write_timing_plot(result.rig.jitter, result.rig.latencies, scenario.period, out_dir, scenario.name)


def write_summary(summary: dict, out_dir: Path) -> Path:
    path = out_dir / "summary.json"
    path.write_text(json.dumps(summary, indent=2) + "\n")
    return path


def write_plots(history, target: np.ndarray, out_dir: Path, title: str) -> list[Path]:
    t = np.array(history.time)
    gamma = np.array([reduced_attitude(relative_to_target(b, target)) for b in history.beta])
    panels = [
        ("fig_d1_gamma.png", "Fig. D1: reduced attitude parameters", r"$\gamma_i$ (-)", gamma),
        ("fig_d2_omega.png", "Fig. D2: body angular velocity", r"$\omega_i$ (rad/s)", np.array(history.omega)),
        ("fig_d3_torque.png", "Fig. D3: wheel torques", r"$\tau_i$ (N m)", np.array(history.tau)),
        ("wheel_speeds.png", "Wheel speeds relative to the body (Eq. D1)", r"$\Omega_i$ (rad/s)",
         np.array(history.Omega)),
        ("wheel_voltages.png", "Wheel voltage commands", "V (V)", np.array(history.voltage)),
    ]
    paths = []
    for filename, heading, ylabel, values in panels:
        fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
        for i, marker in enumerate(("s", "v", "o")):
            ax.plot(t, values[:, i], marker=marker, markevery=max(1, len(t) // 12), label=f"i = {i + 1}")
        ax.set_xlabel("t (s)")
        ax.set_ylabel(ylabel)
        ax.set_title(f"{heading}\n{title}", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend()
        fig.tight_layout()
        fig.savefig(out_dir / filename)
        plt.close(fig)
        paths.append(out_dir / filename)
    return paths


def write_timing_plot(jitter: list[float], latencies: list[float], period: float, out_dir: Path,
                      title: str) -> Path:
    """A real-time run: how late each cycle started (against the deadline-miss line at half a period)
    and the distribution of command latency (SYNC sent to its command received)."""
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
    path = out_dir / "timing.png"
    fig.savefig(path)
    plt.close(fig)
    return path
