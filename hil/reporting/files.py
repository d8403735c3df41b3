"""What a run leaves beside its log, by name, and summary.json written so that no reader sees half of it."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

PLOTS = ("fig_d1_gamma.png", "fig_d2_omega.png", "fig_d3_torque.png", "wheel_speeds.png", "wheel_voltages.png")
TIMING_PLOT = "timing.png"
ESTIMATION_PLOT = "estimation.png"
REQUIREMENTS_PLOT = "requirements.png"
SUMMARY_JSON = "summary.json"
REPORT_PAGE = "report.html"  # the HTML test report (hil.pages)
UMASK = os.umask(0o022)
os.umask(UMASK)


def write_atomically(path: Path, data: bytes) -> None:
    """Write to a temporary name beside `path`, then rename over it: a reader never sees half a file, and a
    symbolic link at `path` is replaced, never followed."""
    try:
        handle, partial = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    except OSError as error:  # named by the path asked for, never by the temporary name
        raise OSError(error.errno, error.strerror, str(path)) from None
    try:
        with os.fdopen(handle, "wb") as file:
            file.write(data)
        os.chmod(partial, 0o666 & ~UMASK)  # as open() would have made it, not mkstemp's owner-only
        os.replace(partial, path)
    except BaseException:
        Path(partial).unlink(missing_ok=True)
        raise


def write_summary(summary: dict, out_dir: Path) -> Path:
    path = out_dir / SUMMARY_JSON
    write_atomically(path, (json.dumps(summary, indent=2) + "\n").encode())
    return path
