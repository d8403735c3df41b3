"""Reviewing finished runs: a log read back and shown (inspection), two runs set side by side (comparison)."""
