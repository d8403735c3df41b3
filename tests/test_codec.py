"""The DBC codec: E2E counter and CRC, and every kind of bad frame rejected and counted."""

import copy

import can
import cantools
import pytest

from hil.icd.codec import Codec, crc8_j1850


def test_crc8_sae_j1850_check_value():
    assert crc8_j1850(b"123456789") == 0x4B  # the published check value of CRC-8/SAE-J1850


def test_round_trip_meets_the_resolution_requirements():
    tx, rx = Codec(), Codec()
    values = {"rate_x": 0.4999999, "rate_y": -0.1234567}
    decoded = rx.decode(tx.encode("GYRO_1", values))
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
    ]
    assert all(rx.decode(f) is None for f in frames)
    assert rx.rejected.counts == {"bad CRC": 1, "wrong length 6": 1, "repeated counter": 1, "unknown id": 1}
    assert rx.decode(tx.encode("GYRO_2", {"rate_z": 0.02})) is not None  # the node goes on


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
