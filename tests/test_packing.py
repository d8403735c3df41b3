"""The hot path's packer (hil.icd.packing) against cantools, the oracle, for every frame of the ICD: the
same bytes for any physical values over each signal's whole range, the same values (and their types)
for any 8 bytes; beyond a range the codec refuses, or with clamp sends the limit, as before."""

from __future__ import annotations

import cantools
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hil.icd.codec import Codec
from hil.icd.database import database, signals
from hil.icd.packing import pack, unpack

MESSAGES = database().messages


def values_of(message) -> st.SearchStrategy[dict[str, float]]:
    """Any physical values within each signal's range; integers for the signals coded as themselves."""
    parts = {}
    for s in message.signals:
        low, high = float(s.minimum or 0), float(s.maximum or 0)
        whole = s.conversion.scale == 1 and s.conversion.offset == 0
        parts[s.name] = st.integers(int(low), int(high)) if whole else st.one_of(
            st.floats(low, high, allow_nan=False), st.sampled_from([low, high, 0.0, -0.0 if low < 0 else 0.0]))
    return st.fixed_dictionaries(parts)


@pytest.mark.parametrize("message", MESSAGES, ids=lambda m: m.name)
@given(data=st.data())
def test_packing_is_cantools_to_the_bit_over_every_signals_range(message, data):
    values = data.draw(values_of(message))
    assert pack(message.frame_id, values) == message.encode(values, scaling=True, padding=False, strict=False)


@pytest.mark.parametrize("message", MESSAGES, ids=lambda m: m.name)
@given(payload=st.binary(min_size=8, max_size=8))
def test_unpacking_any_eight_bytes_is_cantools_value_for_value(message, payload):
    ours, theirs = unpack(message.frame_id, payload), signals(message, payload)
    assert ours == theirs and all(type(ours[k]) is type(theirs[k]) for k in theirs)


@pytest.mark.parametrize("message", [m for m in MESSAGES if m.senders], ids=lambda m: m.name)
@given(data=st.data())
def test_beyond_a_range_the_codec_refuses_or_clamps_to_the_limit(message, data):
    payload = [s for s in message.signals if not s.name.endswith(("_counter", "_crc"))]
    signal = data.draw(st.sampled_from(payload))
    high = float(signal.maximum or 0)
    beyond = high + data.draw(st.floats(1e-3, 1e6)) * max(1.0, abs(high))
    values = {**data.draw(values_of(message)), signal.name: beyond}
    with pytest.raises(cantools.database.EncodeError):
        Codec().encode(message.name, values)
    codec = Codec()
    frame = codec.encode(message.name, values, clamp=True)
    assert codec.clamped[signal.name] == 1
    assert signals(message, bytes(frame.data))[signal.name] == pytest.approx(high, abs=float(signal.scale))
