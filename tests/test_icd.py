"""The interface control document: the codec's E2E protection, every kind of bad frame rejected and
counted, and a DBC that other tools read (cantools dump, canmatrix), with the firmware's modes in it."""

import copy
import os
import random
import subprocess
import sys

import can
import cantools
import pytest
from crccheck.crc import Crc8SaeJ1850

from firmware_model.autopilot import Mode
from hil.icd.codec import Codec
from hil.icd.database import (
    AUTOPILOT,
    DBC_PATH,
    FRAME_BITS_WORST,
    GROUND,
    ON_EVENT,
    RIG,
    TC_ACK,
    bus_load_percent,
    database,
    frames_per_cycle,
    payload_signals,
    sensor_frames,
    sent_by,
)
from hil.icd.packing import crc8_j1850


def test_crc8_sae_j1850_check_value_and_agreement_with_crccheck():
    assert crc8_j1850(b"123456789") == 0x4B  # the published check value of CRC-8/SAE-J1850
    rng = random.Random(5)
    for _ in range(1000):
        data = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 16)))
        assert crc8_j1850(data) == Crc8SaeJ1850.calc(data)


def test_round_trip_meets_the_resolution_requirements():
    tx, rx = Codec(), Codec()
    decoded = rx.decode(tx.encode("GYRO_1", {"rate_x": 0.4999999, "rate_y": -0.1234567}))
    assert decoded.signals["rate_x"] == pytest.approx(0.4999999, abs=0.5e-7)
    assert decoded.signals["rate_y"] == pytest.approx(-0.1234567, abs=0.5e-7)
    volts = rx.decode(tx.encode("WHEEL_CMD", {"voltage_1": 27.9995, "voltage_2": -1e-3, "voltage_3": 0,
                                              "sync_echo": 3}))
    assert volts.signals["voltage_1"] == pytest.approx(27.9995, abs=0.5e-3)


def test_bad_frames_are_rejected_by_reason():
    tx, rx = Codec(), Codec()
    first = tx.encode("GYRO_2", {"rate_z": 0.01})
    assert rx.decode(first) is not None
    corrupted = bytearray(tx.encode("GYRO_2", {"rate_z": 0.01}).data)
    corrupted[1] ^= 0x01
    frames = [
        can.Message(arbitration_id=0x21, data=bytes(corrupted), is_extended_id=False),
        can.Message(arbitration_id=0x21, data=first.data[:6], is_extended_id=False),
        first,
        can.Message(arbitration_id=0x7FF, data=bytes(8), is_extended_id=False),
        can.Message(arbitration_id=0x21, data=bytes(first.data), is_extended_id=False, is_fd=True),
    ]
    assert all(rx.decode(f) is None for f in frames)
    assert rx.rejected.counts == {"bad CRC": 1, "wrong length 6": 1, "repeated counter": 1, "unknown id": 1,
                                  "not a classic data frame": 1}
    assert rx.decode(tx.encode("GYRO_2", {"rate_z": 0.02})) is not None  # the node goes on


def test_a_node_skips_its_own_frames_echoed_back_without_counting_them():
    rig = Codec(RIG)
    echo = rig.encode("SYNC", {"cycle": 1, "period_us": 100000})
    assert rig.decode(echo) is None and rig.rejected.total == 0
    assert Codec(AUTOPILOT).decode(echo).name == "SYNC"


def test_out_of_range_value_is_refused_or_sent_at_the_limit_when_encoding():
    with pytest.raises(cantools.database.EncodeError, match="GYRO_2: rate_z = 2.0 is outside"):
        Codec().encode("GYRO_2", {"rate_z": 2.0})
    codec = Codec()
    at_limit = codec.encode("GYRO_2", {"rate_z": -2.0}, clamp=True)
    assert at_limit.data[:3] == (-(2**23)).to_bytes(3, "little", signed=True)
    assert codec.clamped == {"rate_z": 1}
    with pytest.raises(cantools.database.EncodeError, match="rate_z = nan"):
        codec.encode("GYRO_2", {"rate_z": float("nan")}, clamp=True)  # no limit to clamp a NaN to


def test_frame_deep_copy_is_the_python_can_deep_copy():
    """The virtual bus deep-copies each frame per receiver; Frame's faster copy must be the same copy."""
    frame = Codec().encode("WHEEL_CMD", {"voltage_1": 1.0, "voltage_2": -2.0, "voltage_3": 3.0, "sync_echo": 5})
    frame.channel, frame.timestamp = "bus-a", 12.5
    ours, theirs = copy.deepcopy(frame), can.Message.__deepcopy__(frame, {})
    assert ours.equals(theirs, timestamp_delta=0.0, check_channel=True, check_direction=True)
    assert ours.data is not frame.data and type(ours.data) is bytearray
    slots = [s for s in can.Message.__slots__ if s != "__weakref__"]
    assert {s: getattr(ours, s) for s in slots} == {s: getattr(theirs, s) for s in slots}  # every field, not some


def test_frames_per_cycle_follow_from_the_dbc():
    names = {m.name for m in database().messages}
    assert set(sensor_frames()) == {"GYRO_1", "GYRO_2", "TACH_1", "TACH_2", "ATTITUDE_1", "ATTITUDE_2",
                                    "ATTITUDE_TAG"} <= names
    assert frames_per_cycle(RIG, True) == frames_per_cycle(RIG, False) + 3  # the attitude frames and tag need a fix
    assert frames_per_cycle(AUTOPILOT, True) == 14  # status, timing, 6 telemetry, 5 of the estimate, the command
    # 16 frames a cycle at 10 Hz on 1 Mbit/s, each at worst-case stuffing
    assert bus_load_percent(16 * 10, 1.0, 1_000_000) == pytest.approx(100 * 160 * FRAME_BITS_WORST / 1e6)


def test_the_dbc_says_what_tools_read():
    db = database()
    assert db.dbc.attributes["BusType"].value == "CAN" and db.dbc.attributes["Baudrate"].value == 1_000_000
    assert {n.name for n in db.nodes} == {RIG, AUTOPILOT, GROUND}
    names = [s.name for m in db.messages for s in m.signals]
    assert len(names) == len(set(names)), "signal names must be unique across the database"
    for m in db.messages:
        assert (m.cycle_time, m.send_type) in ((100, "Cyclic"), (100, "CyclicIfActive"), (None, ON_EVENT)), m.name
        for s in m.signals:
            if s.name in payload_signals(m) and (s.scale != 1 or s.unit):
                assert s.unit, f"{m.name}.{s.name} is physical and has no unit"
            assert repr(float(s.maximum)) == repr(round(float(s.maximum), 12)), f"{s.name}: float noise in its limit"
    modes = db.get_message_by_name("AP_STATUS").get_signal_by_name("mode").choices
    assert {int(k): str(v) for k, v in modes.items()} == {m.value: m.name for m in Mode}
    assert set(map(str, db.get_message_by_name("RIG_STATUS").get_signal_by_name("state").choices.values())) == {
        "RUNNING", "WATCHDOG"}


def test_the_telecommands_value_tables_are_the_firmwares():
    """TC_ACK.result and .ack_command, TC_MODE.command: the numbers the firmware answers with."""
    from firmware_model.telecommand import Order, Result

    ack = database().get_message_by_name(TC_ACK)
    for signal, enum in (("result", Result), ("ack_command", Order)):
        assert {int(k): str(v) for k, v in ack.get_signal_by_name(signal).choices.items()} == \
            {m.value: m.name for m in enum}
    mode = database().get_message_by_name("TC_MODE").get_signal_by_name("command").choices
    assert {int(k): str(v) for k, v in mode.items()} == {m.value: m.name for m in Order if m != Order.SLEW}
    assert ack.get_signal_by_name("ack_mode").choices == database().get_message_by_name(
        "AP_STATUS").get_signal_by_name("mode").choices
    assert frames_per_cycle(AUTOPILOT, True) == len(sent_by(AUTOPILOT)) - 1  # TC_ACK only when answering


def test_cantools_dump_shows_cycle_times_and_mode_names():
    dump = subprocess.run([sys.executable, "-m", "cantools", "dump", str(DBC_PATH)], capture_output=True, text=True,
                          check=True).stdout
    assert dump.count("Cycle time:     100 ms") == sum(m.send_type != ON_EVENT for m in database().messages)
    assert all(name in dump for name in ("ACQUIRE", "SLEW", "HOLD", "SAFE", "WATCHDOG"))


def _canmatrix(source, target, *options):
    subprocess.run([sys.executable, "-m", "canmatrix.cli.convert", *options, str(source), str(target)], check=True,
                   capture_output=True, env={**os.environ, "PYTHONWARNINGS": "ignore"})


def _signals(message, *, scaling=True):
    def signal(s):
        scaled = (s.is_signed, s.scale, s.offset, s.minimum, s.maximum) if scaling else ()
        return (s.name, s.start, s.length, s.unit, *scaled, tuple((k, str(v)) for k, v in (s.choices or {}).items()))

    return {signal(s) for s in message.signals}


def test_the_dbc_survives_canmatrix_exactly(tmp_path):
    _canmatrix(DBC_PATH, tmp_path / "again.dbc")
    back = cantools.database.load_file(str(tmp_path / "again.dbc"))
    for m in database().messages:
        other = back.get_message_by_frame_id(m.frame_id)
        assert (other.name, other.length, other.senders, other.cycle_time, other.send_type) == (
            m.name, m.length, m.senders, m.cycle_time, m.send_type)
        assert _signals(other) == _signals(m)


def test_the_dbc_goes_through_canmatrix_to_arxml_and_back_into_cantools(tmp_path):
    """DBC -> ARXML (AUTOSAR 4.1) -> DBC with canmatrix, then cantools: every frame, signal, bit, unit and
    value table survives. Scaling does not, through no fault of the DBC: canmatrix 1.3 writes each ARXML
    scale factor and limit with one decimal ("%.1f", formats/arxml.py), so 1e-7 rad/s per bit becomes 0.0,
    and it writes AUTOSAR 4 base types without the BASE-TYPE-ENCODING cantools needs to read ARXML
    directly."""
    _canmatrix(DBC_PATH, tmp_path / "spacecraft.arxml")
    _canmatrix(tmp_path / "spacecraft.arxml", tmp_path / "back.dbc")
    back = cantools.database.load_file(str(next(tmp_path.glob("back*.dbc"))))
    assert {m.frame_id for m in back.messages} == {m.frame_id for m in database().messages}
    for m in database().messages:
        other = back.get_message_by_frame_id(m.frame_id)
        assert other.name.endswith(m.name) and other.length == m.length and other.senders == m.senders
        assert _signals(other, scaling=False) == _signals(m, scaling=False)
