"""Scenario files: every field validated with bounds from the ICD and the physics, one line naming the
file and the field for anything else; the library; defaults that are the FMU's own."""

import xml.etree.ElementTree as ET

import pytest

from hil.cli import main
from hil.flight.config import check_flyable
from hil.icd.database import database
from hil.plant.build import FMU_SOURCE_DIR
from hil.plant.parameters import plant_parameters
from hil.scenario.library import find_scenario, library, load_scenario
from hil.scenario.messages import ScenarioError
from hil.scenario.run_length import check_run_length
from hil.scenario.schema import Scenario, parse_scenario

BASE = {"name": "probe", "duration": 10.0, "manoeuvre": {"t_final": 10.0}}


def with_(**tables) -> dict:
    data = {**BASE}
    for key, value in tables.items():
        data[key] = {**data.get(key, {}), **value} if isinstance(value, dict) else value
    return data


@pytest.mark.parametrize(("data", "named"), [
    (with_(duration="long"), "duration must be a finite number, got 'long'"),
    (with_(duration="10"), "duration must be a finite number, got '10'"),  # a number in quotes is a string
    (with_(duration=1e308), "duration must be <= 1e+07"),
    (with_(colour=3), "unknown key colour (expected one of: autopilot, bus, criteria"),
    (with_(spacecraft={"bogus": 1}), "unknown key spacecraft.bogus (expected one of: I0, IA)"),
    ({"name": "probe", "duration": 10.0, "manoeuvre": {"t_finale": 100.0}},
     "unknown key manoeuvre.t_finale"),  # the typo named, not only the key it left missing
    ({"name": "probe", "duration": 10.0}, "missing field manoeuvre"),
    (with_(spacecraft={"I0": [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]]}),
     "spacecraft.I0 must be positive definite"),
    (with_(spacecraft={"I0": [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]}), "spacecraft.I0 must be symmetric"),
    (with_(spacecraft={"I0": [[1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]}), "spacecraft.I0 must have 3 components"),
    (with_(spacecraft={"I0": [[1e308, 0, 0], [0, 1, 0], [0, 0, 1]]}), "spacecraft.I0 principal moments up to 1e9"),
    (with_(spacecraft={"IA": 90.0}), "spacecraft.IA leaves I0 - IA not positive definite"),
    (with_(autopilot={"guidance": "magic"}), "autopilot.guidance must be 'open_loop' or 'discrete', got 'magic'"),
    (with_(autopilot={"rate_hz": 0.5}), "autopilot.rate_hz must be >= 0.9536753"),  # SYNC's period_us is 20 bits
    (with_(autopilot={"rate_hz": 1e6}), "autopilot.rate_hz must be <= 1000"),
    (with_(faults={"command_delay_cycles": -1}), "faults.command_delay_cycles must be >= 0, got -1"),
    (with_(faults={"command_delay_cycles": 1.5}), "faults.command_delay_cycles must be int, got 1.5"),
    (with_(faults={"command_delay_cycles": 10**9}), "faults.command_delay_cycles must be <= 10000"),
    (with_(motor={"V_bus": 48.0}), "motor.V_bus must be <= 32.767"),  # what WHEEL_CMD can carry
    (with_(motor={"k_m": 1e308}), "motor.k_m must be <= 100"),
    (with_(motor={"friction_coulomb": -1e-3}), "motor.friction_coulomb must be >= 0"),
    (with_(motor={"Omega_max": 2000.0}), "motor.Omega_max must be <= 1048.575"),  # what TACH can report
    (with_(bus={"bitrate": 0}), "bus.bitrate must be >= 10000, got 0"),
    (with_(bus={"bitrate": -1}), "bus.bitrate must be >= 10000, got -1"),
    (with_(bus={"mode": "kvaserx:0"}), "bus.mode must be virtual, processes or INTERFACE:CHANNEL"),
    (with_(sensors={"gyro_bias": [1e-6, 0.0]}), "sensors.gyro_bias must have 3 components"),
    (with_(sensors={"st_noise": -1.0}), "sensors.st_noise must be >= 0"),
    (with_(sensors={"st_rate": -1.0}), "sensors.st_rate must be >= 0"),
    (with_(sensors={"seed": 2**40}), "sensors.seed must be <= 2147483647"),  # the FMU's fmi2Integer
    (with_(disturbance={"torque": [0.0, 0.0]}), "disturbance.torque must have 3 components"),
    (with_(disturbance={"torque": [1e308, 0.0, 0.0]}), "disturbance.torque must be <= 100"),
    (with_(manoeuvre={"target_axis": [1.0, 0.0]}), "manoeuvre.target_axis must have 3 components"),
    (with_(manoeuvre={"target_axis": [0.0, 0.0, 0.0]}), "manoeuvre.target_axis must not be the zero vector"),
    (with_(manoeuvre={"t_final": 20000.0}), "manoeuvre.t_final must be <= 16777.215"),  # what AP_STATUS can announce
    (with_(initial={"axis": [0.0, 0.0, 0.0], "angle_deg": 30.0}), "initial.axis must not be the zero vector"),
    (with_(initial={"axis": [1.0, 0.0, 0.0]}), "initial.axis axis and angle_deg go together"),
    (with_(initial={"quaternion": [0.0, 0.0, 0.0, 0.0]}), "initial.quaternion must not be all zero"),
    (with_(initial={"omega": [1e308, 0.0, 0.0]}), "initial.omega must be <= 10"),
    (with_(initial={"Omega": [700.0, 0.0, 0.0]}), "initial.Omega a wheel starts beyond motor.Omega_max"),
    (with_(criteria={"final_mode": "HLD"}),
     "criteria.final_mode must be 'ACQUIRE', 'SLEW', 'HOLD', 'SAFE' or 'DETUMBLE'"),
    (with_(name="../../escaped"), "name must be letters, digits, '_', '.' or '-'"),
    (with_(name=".hidden"), "name must be letters, digits"),
    (with_(manoeuvre={"waypoints": [{"time": 5.0, "axis": [1, 0, 0], "angle_deg": 1.0},
                                                     {"time": 4.0, "axis": [1, 0, 0], "angle_deg": 1.0}]}),
     "manoeuvre.waypoints times must increase"),
])
def test_bad_fields_are_refused_naming_the_file_and_field(data, named):
    with pytest.raises(ScenarioError) as refused:
        parse_scenario(data, "probe.toml")
    assert str(refused.value).startswith("probe.toml: ") and named in str(refused.value), str(refused.value)


def test_a_run_longer_than_the_run_length_limit_is_refused(monkeypatch):
    long = parse_scenario(with_(duration=1e7, autopilot={"rate_hz": 1000.0}), "probe.toml")
    with pytest.raises(ScenarioError, match="10000000000 cycles, more than the run-length limit of 200000"):
        check_run_length(long, "probe.toml")
    monkeypatch.setenv("HIL_MAX_CYCLES", "20000000000")
    check_run_length(long, "probe.toml")  # the limit is the user's to raise


def test_a_run_too_short_for_one_cycle_still_runs_one():
    assert parse_scenario(with_(duration=1e-9), "probe.toml").cycles == 1


def test_the_control_period_is_a_whole_number_of_microseconds():
    """What SYNC carries: the plant steps and the firmware's clock agree exactly."""
    assert parse_scenario(with_(autopilot={"rate_hz": 30.0}), "probe.toml").period == 0.033333
    assert parse_scenario(BASE, "probe.toml").period == 0.1


def test_binary_and_latin_1_files_are_refused_in_one_line(tmp_path):
    for name, data in (("binary.toml", bytes(range(256))), ("latin.toml", "description = 'café'\n".encode("latin-1"))):
        (tmp_path / name).write_bytes(data)
        with pytest.raises(ScenarioError, match=f"{name}: not UTF-8 text"):
            load_scenario(tmp_path / name)
    (tmp_path / "bad.toml").write_text("duration = = 3\n")
    with pytest.raises(ScenarioError, match="bad.toml: not valid TOML"):
        load_scenario(tmp_path / "bad.toml")
    with pytest.raises(ScenarioError, match="no such file"):
        load_scenario(tmp_path / "missing.toml")


def test_the_plant_defaults_are_the_fmus_start_values():
    root = ET.parse(FMU_SOURCE_DIR / "modelDescription.xml").getroot()
    start = {v.get("name"): float(next(iter(v)).get("start")) for v in root.iter("ScalarVariable")
             if v.get("causality") == "parameter" and v.get("name") != "seed"}
    defaults = plant_parameters(parse_scenario(BASE, "probe.toml"))
    assert {k: v for k, v in defaults.items() if k in start} == {k: start[k] for k in defaults}


def test_every_library_scenario_loads_and_is_found_by_name():
    names = library()
    assert "vadali_junkins_100deg" in names and len(names) >= 9
    for name, path in names.items():
        scenario = load_scenario(path)
        assert scenario.name == name and find_scenario(name) == path
    with pytest.raises(ScenarioError, match="no scenario of that name in the library"):
        find_scenario("no_such_scenario")


def test_with_values_sets_fields_by_dotted_name_and_validates_them():
    s = parse_scenario(BASE, "probe.toml")
    moved = s.with_values({"motor.k_m": 0.05, "initial.omega": [0.01, 0.0, 0.0]})
    assert moved.motor.k_m == 0.05 and moved.initial.omega == (0.01, 0.0, 0.0) and s.motor.k_m != 0.05
    with pytest.raises(ScenarioError, match="no field motor.colour"):
        s.with_values({"motor.colour": 1})
    with pytest.raises(ScenarioError, match="motor.V_bus must be <= 32.767"):
        s.with_values({"motor.V_bus": 100.0})


def test_a_slew_appendix_c_rejects_without_a_fallback_is_refused_before_anything_runs():
    s = parse_scenario(with_(duration=200.0, manoeuvre={"t_final": 200.0},
                             initial={"quaternion": [0.64278761, 0.44227597, 0.44227597, 0.44227597],
                                      "omega": [0.03, 0.03, 0.03]}, autopilot={"fallback": False}), "tumble.toml")
    with pytest.raises(ScenarioError, match=r"tumble.toml: initial.omega: Appendix C rejects the direct slew \(gamma0"):
        check_flyable(s, "tumble.toml")


def test_the_frame_modes_are_the_criteria_modes():
    modes = database().get_message_by_name("AP_STATUS").get_signal_by_name("mode").choices
    assert Scenario.model_fields["criteria"].annotation is not None
    for name in map(str, modes.values()):
        parse_scenario(with_(criteria={"final_mode": name}), "probe.toml")


@pytest.mark.parametrize(("content", "said"), [
    ("duration = \"long\"\n[manoeuvre]\nt_final = 10.0\n", "duration must be a finite number"),
    ("duration = 10.0\n", "missing field manoeuvre"),
    ("duration = 10.0\n[manoeuvre]\nt_final = 10.0\n[motor]\nV_bus = 48.0\n", "motor.V_bus must be <= 32.767"),
])
def test_the_cli_says_it_in_one_line_and_exits_2(tmp_path, capsys, content, said):
    (tmp_path / "bad.toml").write_text(content)
    code = main(["run", str(tmp_path / "bad.toml"), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert said in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


SLEW = {"at": 2.0, "slew": {"target_axis": [0.0, 0.0, 1.0], "target_angle_deg": 10.0, "arrival": 8.0}}
PNT = {"id": "PNT-010", "quantity": "pointing_error", "bound": 1e-5}


@pytest.mark.parametrize(("data", "named"), [
    (with_(timeline=[SLEW, {"at": 2.0}]), "timeline[2] an entry is one of slew, mode or fault, got none"),
    (with_(timeline=[{**SLEW, "mode": "SAFE"}]), "an entry is one of slew, mode or fault, got slew, mode"),
    (with_(timeline=[{"at": 2.0, "mode": "RESUME"}]), "timeline[1].arrival RESUME needs one"),
    (with_(timeline=[{"at": 2.0, "mode": "PAUSE"}]), "timeline[1].mode must be 'SAFE', 'RESUME' or 'HOLD'"),
    (with_(timeline=[{"at": 2.0, "fault": "frame_loss"}]), "timeline[1].duration frame_loss and st_outage need one"),
    (with_(timeline=[{"at": 2.0, "fault": "st_outlier"}]), "timeline[1].angle_deg st_outlier needs one"),
    (with_(timeline=[{**SLEW, "at": 12.0}]), "timeline entry 1 at 12 s is not within the run's duration 10 s"),
    (with_(timeline=[{"at": 2.0, "fault": "crash"}], faults={"autopilot_crash_at": 3.0}),
     "a crash is given both here and as faults.autopilot_crash_at"),
    (with_(timeline=[SLEW], requirement=[{**PNT, "bound": None}]),
     "requirement[1].bound pointing_error is judged against a bound (rad)"),
    (with_(requirement=[{"id": "MOD-1", "quantity": "mode", "value": "HLD"}]),
     "requirement[1].value mode is judged against one of ACQUIRE, SLEW, HOLD, SAFE, DETUMBLE, got 'HLD'"),
    (with_(requirement=[PNT, PNT]), "requirement id PNT-010 is given twice"),
    (with_(requirement=[{**PNT, "window": {"anchor": "arrival", "command": 2}}]),
     "requirement PNT-010: window.command 2: the timeline has 0"),
    (with_(requirement=[{**PNT, "window": {"anchor": "mode"}}]),
     "requirement[1].window.mode the anchor \"mode\" needs one"),
    (with_(requirement=[{**PNT, "window": {"start": 5.0, "end": 2.0}}]),
     "requirement[1].window.end must come after window.start"),
    (with_(requirement=[{**PNT, "quantity": "answer_latency"}]), "answer_latency is judged for commands sent"),
    (with_(requirement=[{**PNT, "id": "no spaces"}]), "requirement[1].id must be a letter, then letters"),
    (with_(requirement=[{**PNT, "windw": {}}]), "unknown key requirement[1].windw (expected one of: bound, id"),
])
def test_a_bad_timeline_or_requirement_is_refused_naming_the_field(data, named):
    with pytest.raises(ScenarioError) as refused:
        parse_scenario(data, "probe.toml")
    assert str(refused.value).startswith("probe.toml: ") and named in str(refused.value), str(refused.value)


@pytest.mark.parametrize("bound", [16777.215, 1 / 1.048575, 1e7, 0.1, 2 / 3, 628.3185307179586, 1e-9 / 3, 0.0])
def test_a_bound_the_message_shows_allows_what_it_says(bound):
    """A refusal's bound, shown at 7 digits where 10 do not hold it, is rounded inwards: the value the
    message names is itself allowed (1 / 1.048575 once showed as >= 0.9536752, a value it refused)."""
    from hil.scenario.messages import shown_bound

    assert float(shown_bound(bound, upper=True)) <= bound and float(shown_bound(bound, upper=False)) >= bound
    assert len(shown_bound(bound, upper=True).replace("-", "")) <= 12
