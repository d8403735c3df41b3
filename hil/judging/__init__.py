"""Judging a flight from plant truth with the bench's own arithmetic: its history, the terminal
criteria (score) and the estimator's error (estimation)."""
