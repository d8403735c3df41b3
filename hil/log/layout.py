"""The Foxglove layout that ships with the bench (`foxglove_layout.json` beside this module): the paper's
Figs. D1-D3 as Plot panels, the wheel speeds, the spacecraft turning in the 3D panel (inertial -> body
from /plant/attitude), the flight modes, the control step against its budget, the estimation error
against the estimator's 3 sigma and the events. Built
with the foxglove-sdk's layout types; `python -m hil.log.layout` writes it again, and a test checks the
two agree."""

from __future__ import annotations

import json
from importlib.resources import files
from pathlib import Path

import foxglove.layouts as fl

from hil.log.record import ATTITUDE, ESTIMATION_ERROR, EVENTS, REQUIREMENT_WINDOWS, TRUTH

LAYOUT_PATH = Path(str(files("hil.log") / "foxglove_layout.json"))


def _plot(title: str, field: str, unit: str) -> fl.PlotPanel:
    series = [fl.PlotSeries(value=f"{TRUTH}.{field}[{i}]", label=f"{field}_{i + 1}") for i in range(3)]
    return fl.PlotPanel(title=f"{title} ({unit})", config=fl.PlotConfig(paths=series, show_legend=True))


def _split(direction: str, *panels: object) -> fl.SplitContainer:
    return fl.SplitContainer(direction=direction, items=[fl.SplitItem(content=p) for p in panels])  # type: ignore[arg-type]


def layout() -> fl.Layout:
    figures = _split("column", _plot("Fig. D1: reduced attitude gamma_i", "gamma", "-"),
                     _plot("Fig. D2: body rate omega_i", "omega", "rad/s"),
                     _plot("Fig. D3: wheel torque tau_i", "tau", "N m"))
    attitude = fl.ThreeDeePanel(title=f"Attitude ({ATTITUDE}: inertial -> body)",
                                config=fl.ThreeDeeConfig(follow_tf="inertial", fixed_frame="inertial",
                                                         follow_mode="follow-none"))
    modes = fl.StateTransitionsPanel(title="Flight mode (AP_STATUS) and rig state (RIG_STATUS)",
                                     config=fl.StateTransitionsConfig(paths=[
                                         fl.StateTransitionsSeries(value="/can/AP_STATUS.mode", label="mode"),
                                         fl.StateTransitionsSeries(value="/can/RIG_STATUS.state", label="rig")]))
    timing = fl.PlotPanel(title="Control step against its budget (AP_TIMING, ms)", config=fl.PlotConfig(paths=[
        fl.PlotSeries(value="/can/AP_TIMING.step_cpu", label="step, thread CPU"),
        fl.PlotSeries(value="/can/AP_TIMING.step_wall", label="step, wall"),
        fl.PlotSeries(value="/can/AP_TIMING.step_budget", label="budget")], show_legend=True))
    estimation = fl.PlotPanel(title=f"Estimation error within +-3 sigma, axis 1 ({ESTIMATION_ERROR}, rad)",
                              config=fl.PlotConfig(paths=[
                                  fl.PlotSeries(value=f"{ESTIMATION_ERROR}.attitude[0]", label="error, axis 1"),
                                  fl.PlotSeries(value=f"{ESTIMATION_ERROR}.attitude_3sigma[0]", label="+3 sigma"),
                                  fl.PlotSeries(value=f"{ESTIMATION_ERROR}.attitude_norm", label="|error|")],
                                  show_legend=True))
    windows = fl.StateTransitionsPanel(title=f"Requirement windows as they open and close ({REQUIREMENT_WINDOWS})",
                                       config=fl.StateTransitionsConfig(paths=[
                                           fl.StateTransitionsSeries(value=f"{REQUIREMENT_WINDOWS}.id",
                                                                     label="requirement"),
                                           fl.StateTransitionsSeries(value=f"{REQUIREMENT_WINDOWS}.state",
                                                                     label="window")]))
    side = _split("column", attitude, _plot("Wheel speeds Omega_i", "Omega", "rad/s"), modes, timing, estimation,
                  windows, fl.LogPanel(title="Events", config=fl.LogConfig(topic_to_render=EVENTS)))
    return fl.Layout(content=_split("row", figures, side))


def as_text() -> str:
    return json.dumps(json.loads(layout().to_json()), indent=2) + "\n"


if __name__ == "__main__":
    LAYOUT_PATH.write_text(as_text())
    print(LAYOUT_PATH)
