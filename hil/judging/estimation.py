"""Scoring the flight computer's attitude estimator against plant truth, with the bench's own quaternion
arithmetic: each cycle's estimation error (attitude, gyro bias) beside the estimator's own 3 sigma and
its NEES, and over the hold the statistics summary.json reports."""

from __future__ import annotations

import numpy as np

from hil import quaternion


def estimation_error(time: float, beta: np.ndarray, bias: np.ndarray, attitude: np.ndarray, bias_estimate: np.ndarray,
                     attitude_3sigma: np.ndarray, bias_3sigma: np.ndarray) -> dict:
    """One cycle's /bench/estimation_error record: the rotation from the estimate to the truth in body
    axes (twice the vector part of truth x estimate^-1, the shorter way), the bias error, and the
    attitude's NEES with the estimator's per-axis sigmas (3 degrees of freedom)."""
    relative = quaternion.error(np.asarray(beta, float), quaternion.normalized(attitude))
    error = 2.0 * relative[1:]
    bound = list(map(float, attitude_3sigma))
    # in floats, numpy's operations in numpy's order: the same bits at a fraction of numpy's cost on 3 elements
    nees = 0.0
    for e, b in zip(error.tolist(), bound):
        scaled = e / max(b / 3.0, 1e-12)  # a bound the ICD rounded to zero: 1e-12
        nees += scaled * scaled
    return {"time": time, "attitude": error.tolist(), "attitude_norm": float(np.linalg.norm(error)),
            "attitude_3sigma": bound, "bias": (np.asarray(bias, float) - bias_estimate).tolist(),
            "bias_3sigma": list(map(float, bias_3sigma)), "nees": nees}


def estimation_summary(records: list[dict], since: float | None) -> dict:
    """Over the records from `since` (the hold's start; None: the run never held, nothing to report):
    the attitude error's p50/p99/max, the mean NEES, and the last bias error with whether each axis is
    within the estimator's 3 sigma."""
    held = [r for r in records if since is not None and r["time"] >= since - 1e-9]
    if not held:
        return {"estimation_error_rad": None, "nees_mean": None, "gyro_bias_error_rad_s": None,
                "gyro_bias_within_3sigma": None}
    norms = np.array([r["attitude_norm"] for r in held])
    last = held[-1]
    return {"estimation_error_rad": [float(v) for v in np.percentile(norms, (50, 99, 100))],
            "nees_mean": float(np.mean([r["nees"] for r in held])),
            "gyro_bias_error_rad_s": float(np.linalg.norm(last["bias"])),
            "gyro_bias_within_3sigma": bool(np.all(np.abs(last["bias"]) <= np.asarray(last["bias_3sigma"])))}
