"""Reporting: what a run leaves beside its log (files), and its pictures (plots, drawn in a plotter
process started with the run)."""
