"""Bad input of every kind meets one line and a documented exit code, never a traceback: damaged, foreign
and hostile logs through every reading path (inspect, replay, export, the firmware check, python-can's
reader), and generated scenario files through run and suite. Property-based (hypothesis) as well as
by name."""

import io
import json
import math
import random
import struct
from pathlib import Path

import can
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from hil.log.reader import read_run
from hil.log.record import LogError
from tests.support.bench import autopilot_frames, rig_frames
from tests.support.cli import cli

DOCUMENTED = {0, 1, 2}  # of 0/1/2/3/130/143, what a reading or a refusal may give; 3 would be a bug of the bench


@pytest.fixture(scope="module")
def base(paper_3s) -> bytes:
    return (paper_3s / "run.mcap").read_bytes()


def every_reader(path: Path, work: Path) -> dict[str, tuple[int, str]]:
    """Each reading verb on one file: its exit code and what it said on stderr."""
    results = {}
    for verb, args in {"inspect": ["inspect", path], "inspect --json": ["inspect", path, "--json"],
                       "replay": ["replay", path, "--bus", "virtual", "--as-fast-as-possible"],
                       "export asc": ["export", path, "--out", work / "x.asc"],
                       "export blf": ["export", path, "--out", work / "x.blf"],
                       "check-firmware": ["replay", path, "--check-firmware"]}.items():
        code, _, err = cli(*args)
        results[verb] = (code, err)
    return results


def assert_one_line_and_documented(results: dict[str, tuple[int, str]]) -> None:
    for verb, (code, err) in results.items():
        assert code in DOCUMENTED, (verb, code, err)
        assert "Traceback" not in err and len(err.strip().splitlines()) <= 1, (verb, err)


def python_can_reads(path: Path) -> int | str:
    """What can.LogReader makes of it: the frames, or the one error it raised (our LogError)."""
    try:
        return len(list(can.LogReader(str(path))))
    except LogError as error:
        return str(error)


def rewritten(base: bytes, target: Path, frame=None, attachments=None) -> Path:
    """A copy of the log with its frame records (or attachments) replaced."""
    with open(target, "wb") as dst:
        reader, writer = make_reader(io.BytesIO(base)), Writer(dst)
        writer.start()
        schemas, channels, count = {}, {}, 0
        for schema, channel, message in reader.iter_messages():
            schemas.setdefault(schema.id, writer.register_schema(schema.name, schema.encoding, schema.data))
            channels.setdefault(channel.id, writer.register_channel(channel.topic, channel.message_encoding,
                                                                    schemas[schema.id]))
            data = message.data
            if frame and channel.topic == "/can/frames":
                data, count = frame(count, message.data), count + 1
            writer.add_message(channels[channel.id], message.log_time, data, message.publish_time)
        for a in reader.iter_attachments():
            writer.add_attachment(a.create_time, a.log_time, a.name, a.media_type,
                                  (attachments or {}).get(a.name, a.data))
        writer.finish()
    return target


def bomb(target: Path) -> Path:
    """A log whose one chunk claims a terabyte uncompressed."""
    with open(target, "wb") as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start()
        channel = writer.register_channel("/can/frames", "json", writer.register_schema("s", "jsonschema", b"{}"))
        writer.add_message(channel, 0, b"{}", 0)
        writer.finish()
    raw = bytearray(target.read_bytes())
    chunk = raw.index(bytes([0x06]), 8)  # the chunk record's opcode, after the magic and the header
    struct.pack_into("<Q", raw, chunk + 1 + 8 + 16, 2**40)  # its uncompressed_size field
    target.write_bytes(raw)
    return target


def flipped(data: bytes, position: int) -> bytes:
    damaged = bytearray(data)
    damaged[position] ^= 0x04
    return bytes(damaged)


DAMAGES = {  # name: (how to make it from the base log, whether any frame reads back)
    "one byte": lambda b, p: p.write_bytes(b[:1]),
    "empty": lambda b, p: p.write_bytes(b""),
    "the magic alone": lambda b, p: p.write_bytes(b[:8]),
    "cut 1 byte short": lambda b, p: p.write_bytes(b[:-1]),
    "cut 100 bytes short": lambda b, p: p.write_bytes(b[:-100]),
    "cut at 99 %": lambda b, p: p.write_bytes(b[:len(b) * 99 // 100]),
    "cut at half": lambda b, p: p.write_bytes(b[:len(b) // 2]),
    "a flip in the header": lambda b, p: p.write_bytes(flipped(b, 20)),
    "a flip in the ICD attachment": lambda b, p: p.write_bytes(flipped(b, b.index(b"BO_ 16 SYNC") + 3)),
    "a flip in a chunk": lambda b, p: p.write_bytes(flipped(b, len(b) // 2)),
    "a flip in the summary": lambda b, p: p.write_bytes(flipped(b, len(b) - 200)),
    "a zstd bomb": lambda b, p: bomb(p),
    "frames of a foreign schema": lambda b, p: rewritten(b, p, frame=lambda k, d: b'{"foo": 1}'),
    "frames that are not JSON": lambda b, p: rewritten(b, p, frame=lambda k, d: b"\x00\x01binary"),
    "a frame stamped 1e308 s": lambda b, p: rewritten(b, p, frame=lambda k, d: d if k != 20 else json.dumps(
        {**json.loads(d), "timestamp": 1e308}).encode()),
    "a binary ICD attachment": lambda b, p: rewritten(b, p, attachments={"spacecraft.dbc": bytes(range(256))}),
    "a binary scenario attachment": lambda b, p: rewritten(b, p, attachments={"scenario.json": bytes(range(256))}),
    "a scenario attachment the bench refuses": lambda b, p: rewritten(b, p, attachments={"scenario.json": b"{}"}),
}


WHOLE_FILE_BAD_ATTACHMENT = {"a binary ICD attachment", "a binary scenario attachment",
                             "a scenario attachment the bench refuses"}  # the file itself is whole


@pytest.mark.parametrize("damage", list(DAMAGES))
def test_every_reader_meets_a_damaged_log_with_one_line(base, tmp_path, damage):
    path = tmp_path / "damaged.mcap"
    DAMAGES[damage](base, path)
    results = every_reader(path, tmp_path)
    assert_one_line_and_documented(results)
    attachment_only = damage in WHOLE_FILE_BAD_ATTACHMENT
    for verb, (code, err) in results.items():
        if attachment_only and verb != "check-firmware":
            assert code == 0, (verb, err)  # the frames are whole: only the firmware check needs the attachment
        else:
            assert code == 2, (verb, code, err)
    assert isinstance(python_can_reads(path), int | str)


def test_a_log_cut_short_reads_as_far_as_it_is_whole(base, tmp_path):
    path = tmp_path / "cut.mcap"
    path.write_bytes(base[:len(base) * 99 // 100])
    code, out, err = cli("inspect", path, "--json")
    facts = json.loads(out)
    assert code == 2 and "is damaged or cut short" in err
    whole = rig_frames(30) + autopilot_frames(30)
    assert facts["complete"] is False and facts["frames"] > 0.9 * whole
    assert 0 < python_can_reads(path) <= whole


def test_an_intact_log_reads_clean_everywhere(base, tmp_path):
    path = tmp_path / "run.mcap"
    path.write_bytes(base)
    results = every_reader(path, tmp_path)
    assert {verb: code for verb, (code, _) in results.items()} == dict.fromkeys(results, 0)


@pytest.mark.slow
@settings(deadline=60_000, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(["flip", "cut", "splice", "zero"]),
       count=st.integers(1, 16))
def test_fuzz_mutated_logs_through_every_reader(base, tmp_path, seed, kind, count):
    rng = random.Random(seed)
    data = bytearray(base)
    if kind == "flip":
        for _ in range(count):
            data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
    elif kind == "cut":
        data = data[:rng.randrange(len(data))]
    elif kind == "splice":
        at = rng.randrange(len(data))
        data[at:at] = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 4096)))
    else:
        at = rng.randrange(len(data))
        data[at:at + count * 64] = bytes(len(data[at:at + count * 64]))
    path = tmp_path / "fuzzed.mcap"
    path.write_bytes(bytes(data))
    results = every_reader(path, tmp_path)
    for verb, (code, _) in results.items():
        event(f"{verb} exit {code}")  # --hypothesis-show-statistics counts what the probes met
    assert_one_line_and_documented(results)
    assert isinstance(python_can_reads(path), int | str)


KEYS = {  # a sample of each table's fields, and some that do not exist
    "": ["duration", "name", "description", "colour"],
    "manoeuvre": ["t_final", "target_axis", "target_angle_deg", "waypoints", "bogus"],
    "initial": ["quaternion", "axis", "angle_deg", "omega", "Omega"],
    "spacecraft": ["I0", "IA"],
    "motor": ["k_m", "R", "i_max", "V_bus", "Omega_max", "friction_coulomb"],
    "autopilot": ["rate_hz", "guidance", "regulator", "min_gamma0", "inertia_scale"],
    "sensors": ["seed", "gyro_bias", "st_noise", "st_rate"],
    "faults": ["frame_loss", "corrupt_every", "command_delay_cycles", "autopilot_crash_at"],
    "bus": ["mode", "bitrate", "pacing", "watchdog_cycles"],
    "criteria": ["terminal_attitude_error_rad", "final_mode", "max_replans"],
}
scalars = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-2**63, 2**63 - 1), st.booleans(),
                    st.text(max_size=12), st.sampled_from([0.0, 1.0, 10.0, 0.1, -1.0, 3, "virtual", "lockstep"]))
plausible = st.one_of(st.floats(0.01, 2.0), st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3))  # runs, often
values = st.one_of(plausible, plausible, scalars, st.lists(scalars, max_size=4),  # half of them plausible
                   st.lists(st.lists(st.floats(-2, 2), max_size=4), max_size=4))


def toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    return "[" + ", ".join(toml_value(v) for v in value) + "]"


@st.composite
def scenario_files(draw) -> str:
    lines = [f"duration = {toml_value(draw(st.sampled_from([0.5, 2.0, 2.0, 2.0, 2.0, 1e-9, 1e308, -1.0])))}"]
    tables: dict[str, list[str]] = {"manoeuvre": ["t_final = 2.0"]}
    for _ in range(draw(st.integers(0, 6))):
        table = draw(st.sampled_from(sorted(KEYS)))
        key = draw(st.sampled_from(KEYS[table]))
        entry = f"{key} = {toml_value(draw(values))}"
        (lines if table == "" else tables.setdefault(table, [])).append(entry)
    for table, entries in tables.items():
        lines += [f"[{table}]", *dict.fromkeys(entries)]
    return "\n".join(dict.fromkeys(lines)) + "\n"


@pytest.mark.slow
@settings(deadline=60_000, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=scenario_files())
def test_fuzz_generated_scenarios_through_run_and_suite(fmu_path, tmp_path, monkeypatch, text):
    monkeypatch.setenv("HIL_MAX_CYCLES", "40")  # a scenario that runs, runs briefly
    folder = tmp_path / "fuzz"
    folder.mkdir(exist_ok=True)
    (folder / "probe.toml").write_text(text)
    for args in (["run", folder / "probe.toml", "--out", tmp_path / "run"], ["suite", folder, "--out", tmp_path / "s"]):
        code, _, err = cli(*args)
        event(f"{args[0]} exit {code}")
        assert code in DOCUMENTED, (args[0], code, err, text)
        assert "Traceback" not in err, (text, err)


AXIS = st.tuples(st.floats(0.2, 1.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)).map(list)  # never zero
FLYABLE = {  # fields whose value a user may well set, with values inside their documented bounds
    "manoeuvre": {"target_angle_deg": st.floats(0.0, 180.0), "target_axis": AXIS},
    "initial": {"omega": st.lists(st.floats(-0.05, 0.05), min_size=3, max_size=3), "angle_deg": st.floats(0.0, 180.0)},
    "autopilot": {"rate_hz": st.sampled_from([5.0, 10.0, 20.0, 50.0]),
                  "guidance": st.sampled_from(["discrete", "open_loop"]), "regulator": st.booleans(),
                  "min_gamma0": st.floats(0.01, 0.5)},
    "sensors": {"seed": st.integers(0, 2**31), "st_noise": st.floats(0.0, 30.0), "st_rate": st.floats(1.0, 10.0),
                "gyro_bias": st.lists(st.floats(-1e-4, 1e-4), min_size=3, max_size=3)},
    "faults": {"frame_loss": st.floats(0.0, 0.2), "command_delay_cycles": st.integers(0, 5),
               "driver_current": st.floats(0.1, 1.0)},
    "motor": {"friction_coulomb": st.floats(0.0, 1e-3), "V_bus": st.floats(5.0, 28.0)},
}
TOGETHER = {("initial", "angle_deg"): ("axis", AXIS), ("manoeuvre", "target_angle_deg"): ("target_axis", AXIS)}


@st.composite
def flyable_scenarios(draw) -> str:
    lines = [f"duration = {draw(st.sampled_from([0.5, 1.0, 2.0, 3.0]))!r}"]
    tables = {"manoeuvre": {"t_final": draw(st.floats(1.0, 300.0))}}  # the one field a scenario must have
    for table, fields in FLYABLE.items():
        for key in draw(st.lists(st.sampled_from(sorted(fields)), unique=True, max_size=3)):
            entries = tables.setdefault(table, {})
            entries[key] = draw(fields[key])
            if (table, key) in TOGETHER:  # an angle needs its axis
                partner, strategy = TOGETHER[table, key]
                entries.setdefault(partner, draw(strategy))
    for table, entries in tables.items():
        lines += [f"[{table}]", *(f"{key} = {toml_value(value)}" for key, value in entries.items())]
    return "\n".join(lines) + "\n"


@pytest.mark.slow
@settings(deadline=60_000, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=flyable_scenarios())
def test_fuzz_flyable_scenarios_fly_to_a_verdict(fmu_path, tmp_path, monkeypatch, text):
    """Scenarios inside every documented bound: each flies to a verdict (0 pass, 1 a criterion failed),
    with its summary and log; a refusal (2) must name a field, and the bench never fails (3)."""
    (tmp_path / "probe.toml").write_text(text)
    code, _, err = cli("run", tmp_path / "probe.toml", "--out", tmp_path / "run")
    event(f"run exit {code}")
    assert code in DOCUMENTED and "Traceback" not in err, (code, err, text)
    if code == 2:
        assert len(err.strip().splitlines()) == 1, (err, text)
    else:
        assert json.loads((tmp_path / "run" / "summary.json").read_text())["status"] in ("pass", "fail")
        assert read_run(tmp_path / "run" / "run.mcap").complete


CAMPAIGN_KEYS = ["name", "description", "base", "runs", "seed", "retain", "duration_margin_s", "colour"]
DISPERSED = ["motor.k_m", "initial.omega", "initial.quaternion", "spacecraft.I0", "autopilot.I0",
             "sensors.gyro_noise_density", "faults.command_delay_cycles", "motor", "nosuch.field"]
KIND_VALUES = {
    "uniform": values, "choice": values,
    "normal": st.fixed_dictionaries({"sigma": values}, optional={"mean": values, "truncate": values}),
    "direction": st.fixed_dictionaries({"magnitude": st.fixed_dictionaries(
        {"uniform": values}, optional={"of": st.sampled_from(["rad/s", "wheel_storage", "x"])})}),
    "rotation": st.fixed_dictionaries({}, optional={"cone_deg": values}),
    "inertia": st.fixed_dictionaries({"moments_percent": values}, optional={"axes_deg": values}),
}


def toml_inline(value) -> str:
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {toml_inline(v)}" for k, v in value.items()) + " }"
    return toml_value(value)


@st.composite
def campaign_files(draw) -> str:
    lines = ['base = "rest_to_rest"', f"runs = {toml_value(draw(st.sampled_from([4, 20, 0, 2.5, '4', 10**7])))}",
             f"seed = {toml_value(draw(st.sampled_from([1, -1, 2**70, 'x'])))}"]
    for _ in range(draw(st.integers(0, 3))):
        lines.append(f"{draw(st.sampled_from(CAMPAIGN_KEYS))} = {toml_value(draw(values))}")
    lines = list(dict.fromkeys(lines))
    if draw(st.booleans()):
        key = draw(st.sampled_from(["min_success_rate", "bogus"]))
        lines += ["[criteria]", f"{key} = {toml_value(draw(st.one_of(st.floats(0, 1), values)))}"]
    for _ in range(draw(st.integers(0, 3))):
        lines += ["[[criteria.percentiles]]", f'key = "{draw(st.sampled_from(["terminal_attitude_error_rad", "x"]))}"',
                  f"percentile = {toml_value(draw(st.one_of(st.floats(0, 100), values)))}",
                  f"max = {toml_value(draw(values))}"]
    for _ in range(draw(st.integers(0, 3))):
        kind = draw(st.sampled_from(sorted(KIND_VALUES)))
        lines += ["[[dispersion]]", f'field = "{draw(st.sampled_from(DISPERSED))}"',
                  f"{kind} = {toml_inline(draw(KIND_VALUES[kind]))}"]
    return "\n".join(lines) + "\n"


@settings(suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=campaign_files())
def test_fuzz_generated_campaign_files_are_loaded_or_refused_in_one_line(tmp_path, text):
    """Campaign files as strict as scenario files: any file loads or is refused with one line naming it;
    never an internal error. `hil campaign` validates the file first of all: a refused one leaves no
    directory behind, so nothing flew."""
    from hil.campaign.loading import load_campaign
    from hil.scenario.messages import ScenarioError

    path = tmp_path / "fuzz.toml"
    path.write_text(text)
    try:
        load_campaign(path)
        event("loaded")
    except ScenarioError as error:
        event("refused")
        assert str(path) in str(error) and "\n" not in str(error), (text, error)
        code, _, err = cli("campaign", path, "--out", tmp_path / "out")
        assert code == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err, (text, err)
        assert not (tmp_path / "out").exists()
