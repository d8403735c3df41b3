"""The hot path's codec (hil.icd.packing: C, from each frame's table out of the DBC) against cantools, the
oracle, and crccheck's CRC-8 SAE J1850, for every frame of the ICD: the same bytes for any physical values
over each signal's whole range and for any alive counter, the same values (and their types) for any 8
bytes with a good CRC, a bad CRC always refused; beyond a range the codec refuses, or with clamp sends
cantools' bytes of the limit."""

from __future__ import annotations

import gc
import sys
import weakref
from collections import Counter

import cantools
import pytest
from crccheck.crc import Crc8SaeJ1850
from hypothesis import given
from hypothesis import strategies as st

from hil.icd import _framecodec, packing
from hil.icd.codec import Codec
from hil.icd.database import database, payload_signals, signals
from hil.icd.packing import BAD_CRC, Field, fields, frame_codes

MESSAGES = database().messages


def values_of(message) -> st.SearchStrategy[dict[str, float]]:
    """Any physical values of the payload signals within their ranges; integers for the signals coded as
    themselves."""
    parts = {}
    for s in message.signals:
        if s.name not in payload_signals(message):
            continue
        low, high = float(s.minimum or 0), float(s.maximum or 0)
        whole = s.conversion.scale == 1 and s.conversion.offset == 0
        parts[s.name] = st.integers(int(low), int(high)) if whole else st.one_of(
            st.floats(low, high, allow_nan=False), st.sampled_from([low, high, 0.0, -0.0 if low < 0 else 0.0]))
    return st.fixed_dictionaries(parts)


def cantools_frame(message, values: dict[str, float], counter: int) -> bytes:
    """cantools' bytes with the E2E counter, the CRC byte crccheck's over the id and bytes 0-6."""
    seven = message.encode({**values, f"{message.name}_counter": counter, f"{message.name}_crc": 0}, scaling=True,
                           padding=False, strict=False)[:7]
    return seven + bytes([Crc8SaeJ1850.calc(message.frame_id.to_bytes(2, "little") + seven)])


def with_crc(message, payload: bytes) -> bytes:
    return payload[:7] + bytes([Crc8SaeJ1850.calc(message.frame_id.to_bytes(2, "little") + payload[:7])])


@pytest.mark.parametrize("message", MESSAGES, ids=lambda m: m.name)
@given(data=st.data())
def test_encoding_is_cantools_to_the_bit_over_every_signals_range(message, data):
    values, counter = data.draw(values_of(message)), data.draw(st.integers(0, 15))
    encoded = frame_codes()[message.name].encode(values, counter, False, Counter())
    assert bytes(encoded) == cantools_frame(message, values, counter)


@pytest.mark.parametrize("message", MESSAGES, ids=lambda m: m.name)
@given(payload=st.binary(min_size=8, max_size=8))
def test_decoding_any_eight_bytes_is_cantools_value_for_value(message, payload):
    frame = with_crc(message, payload)
    ours, theirs = frame_codes()[message.frame_id].decode(frame), signals(message, frame)
    outside = [s.name for s in message.signals if s.name in payload_signals(message)
               and not float(s.minimum or 0) - 1e-9 <= theirs[s.name] <= float(s.maximum or 0) + 1e-9]
    if outside:
        assert ours == f"out of range: {', '.join(outside)}"
    else:
        assert ours == theirs and all(type(ours[k]) is type(theirs[k]) for k in theirs)


@pytest.mark.parametrize("message", MESSAGES, ids=lambda m: m.name)
@given(payload=st.binary(min_size=8, max_size=8))
def test_a_wrong_crc_byte_is_always_refused(message, payload):
    if payload != with_crc(message, payload):
        assert frame_codes()[message.frame_id].decode(bytearray(payload)) is BAD_CRC


@pytest.mark.parametrize("message", [m for m in MESSAGES if m.senders], ids=lambda m: m.name)
@given(data=st.data())
def test_beyond_a_range_the_codec_refuses_or_sends_cantools_bytes_of_the_limit(message, data):
    payload = [s for s in message.signals if s.name in payload_signals(message)]
    signal = data.draw(st.sampled_from(payload))
    low, high = float(signal.minimum or 0), float(signal.maximum or 0)
    size = data.draw(st.floats(1e-3, 1e6)) * max(1.0, abs(high))
    limit, beyond = data.draw(st.sampled_from([(high, high + size), (low, low - size)]))
    values = data.draw(values_of(message))
    with pytest.raises(cantools.database.EncodeError, match=signal.name):
        Codec().encode(message.name, {**values, signal.name: beyond})
    with pytest.raises(cantools.database.EncodeError):
        Codec().encode(message.name, {**values, signal.name: float("nan")}, clamp=True)
    codec = Codec()
    frame = codec.encode(message.name, {**values, signal.name: beyond}, clamp=True)
    assert codec.clamped == {signal.name: 1}
    assert bytes(frame.data) == cantools_frame(message, {**values, signal.name: limit}, 0)


def test_the_table_holds_the_dbc_constants():
    """GYRO_1's rates as the DBC says (bits 0-23 and 24-47, signed, 1e-7 rad/s, the 24 bits' whole
    range), its E2E fields unsigned integers that are not the sender's."""
    table = {f.name: f for f in fields(database().get_message_by_name("GYRO_1"))}
    assert table["rate_y"] == Field("rate_y", 24, 24, True, False, True, 1e-07, 0.0, -0.8388608, 0.8388607,
                                    -0.8388608 - 1e-9, 0.8388607 + 1e-9)
    assert (table["rate_x"].start, table["GYRO_1_counter"].start, table["GYRO_1_crc"].start) == (0, 52, 56)
    assert table["GYRO_1_crc"].is_integer and not table["GYRO_1_crc"].is_payload


def test_the_codec_refuses_what_it_cannot_take():
    code = frame_codes()["GYRO_1"]
    with pytest.raises(ValueError, match="alive counter"):
        code.encode({"rate_x": 0.0, "rate_y": 0.0}, 16, False, Counter())
    with pytest.raises(KeyError, match="rate_y"):
        code.encode({"rate_x": 0.0}, 0, False, Counter())
    with pytest.raises(TypeError):
        code.encode({"rate_x": 0.0, "rate_y": None}, 0, False, Counter())
    with pytest.raises(ValueError, match="8 bytes"):
        code.decode(bytes(7))
    message = database().get_message_by_name("GYRO_1")
    with pytest.raises(ValueError, match="256 entries"):
        _framecodec.Packer(message.name, 0, bytes(255), fields(message), packing._beyond, BAD_CRC)
    beyond_the_frame = fields(message)[0]._replace(start=60, length=8)
    with pytest.raises(ValueError, match="64 bits"):
        _framecodec.Packer(message.name, 0, bytes(256), (beyond_the_frame,), packing._beyond, BAD_CRC)
    assert code.encode({"rate_x": "0.25", "rate_y": 0}, 0, False, Counter()) == \
        code.encode({"rate_x": 0.25, "rate_y": 0.0}, 0, False, Counter())  # taken as float() takes it


def test_a_frame_the_packer_cannot_pack_right_is_refused_when_its_code_is_made():
    dbc = cantools.database.load_string(
        'VERSION ""\nBS_:\nBU_: A\nBO_ 1 F: 8 A\n SG_ x : 0|16@0+ (1,0) [0|100] "" A\n'
        ' SG_ F_counter : 52|4@1+ (1,0) [0|15] "" A\n SG_ F_crc : 56|8@1+ (1,0) [0|255] "" A\n', "dbc")
    with pytest.raises(ValueError, match="little-endian"):
        fields(dbc.get_message_by_name("F"))
    moved = cantools.database.load_string(
        'VERSION ""\nBS_:\nBU_: A\nBO_ 1 F: 8 A\n SG_ x : 0|16@1+ (1,0) [0|100] "" A\n'
        ' SG_ F_counter : 48|4@1+ (1,0) [0|15] "" A\n SG_ F_crc : 56|8@1+ (1,0) [0|255] "" A\n', "dbc")
    with pytest.raises(ValueError, match="E2E counter"):
        fields(moved.get_message_by_name("F"))


def test_a_frame_code_dropped_releases_what_it_held():
    """The C code holds its frame's names, BAD_CRC and its _beyond; dropped, even in a reference cycle
    through its _beyond (which the garbage collector breaks), it gives every one back."""

    class Beyond:  # _beyond, holding the code that holds it
        def __call__(self, *args):
            return packing._beyond(*args)

    message = database().get_message_by_name("GYRO_1")
    table = fields(message)
    held = (BAD_CRC, *(f.name for f in table))
    before = [sys.getrefcount(obj) for obj in held]
    gone = []
    for _ in range(100):
        beyond = Beyond()
        beyond.code = _framecodec.Packer(message.name, 0, bytes(packing.J1850), table, beyond, BAD_CRC)
        gone.append(weakref.ref(beyond))
    del beyond
    gc.collect()
    assert not any(ref() for ref in gone)
    assert [sys.getrefcount(obj) for obj in held] == before
