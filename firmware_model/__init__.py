"""Autopilot firmware model: exact linearising slew control of a spacecraft with three reaction wheels."""
