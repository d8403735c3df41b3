"""Running: a scenario flown through the whole bench (runner), the cycle's order (scheduler), who runs
where (topology), the run's directory (outdir) and a suite of scenarios (suite)."""
