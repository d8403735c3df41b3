"""A cycle's telecommands as the flight node assembles them from their frames: a slew only from both of its
frames of one sequence number (one alone is INCOMPLETE: applied whole or not at all), its target the unit
quaternion whose vector part they carry, a vector part longer than one MALFORMED, a mode command not in
the ICD's table MALFORMED; each cycle's frames forgotten once taken; every answer a TC_ACK the ICD encodes."""

from __future__ import annotations

import numpy as np
import pytest

from firmware_model.telecommand import Answer, Order, Result
from hil.flight.uplink import Uplink, acknowledgement
from hil.icd.codec import Codec
from hil.icd.database import TC_ACK, message, signals


def test_a_slew_is_taken_whole_or_not_at_all():
    uplink = Uplink()
    uplink.take("TC_SLEW_1", {"slew_seq": 3, "target_q1": 0.6, "target_q2": 0.0})
    uplink.take("TC_SLEW_2", {"slew2_seq": 4, "target_q3": 0.0, "arrival": 50.0})
    first, second = uplink.commands()
    assert [(c.seq, c.problem) for c in (first, second)] == [(3, Result.INCOMPLETE), (4, Result.INCOMPLETE)]
    assert uplink.commands() == ()  # the cycle's frames forgotten
    uplink.take("TC_SLEW_2", {"slew2_seq": 5, "target_q3": 0.0, "arrival": 50.0})
    uplink.take("TC_SLEW_1", {"slew_seq": 5, "target_q1": 0.6, "target_q2": 0.0})
    (slew,) = uplink.commands()
    assert slew.problem is None and slew.order == Order.SLEW and slew.arrival == 50.0
    assert np.allclose(slew.target, [0.8, 0.6, 0.0, 0.0]) and slew.target[0] > 0


@pytest.mark.parametrize(("frames", "seq"), [
    ({"TC_SLEW_1": {"slew_seq": 7, "target_q1": 0.8, "target_q2": 0.7},
      "TC_SLEW_2": {"slew2_seq": 7, "target_q3": 0.1, "arrival": 9.0}}, 7),  # |vector| > 1
    ({"TC_MODE": {"mode_seq": 8, "command": 6, "resume_arrival": 0.0}}, 8),  # no such command in the table
])
def test_what_cannot_be_a_command_is_malformed(frames, seq):
    uplink = Uplink()
    for name, values in frames.items():
        uplink.take(name, values)
    (command,) = uplink.commands()
    assert (command.seq, command.problem) == (seq, Result.MALFORMED)


def test_an_answer_is_a_tc_ack_the_icd_carries():
    answer = Answer(12, Order.RESUME, Result.ARRIVAL_UNREACHABLE, 5000.0, 3)
    frame = Codec().encode(TC_ACK, acknowledgement(answer))
    read = signals(message(TC_ACK), bytes(frame.data))
    assert (read["ack_seq"], read["ack_command"], read["result"], read["ack_mode"]) == (12, 2, 4, 3)
    assert read["ack_time"] == 4194.303  # beyond the field: at its limit
