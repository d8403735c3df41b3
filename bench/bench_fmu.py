"""Microseconds per doStep (10 ms communication step, 1 ms RK4 sub-step) through fmpy, beside the bare C sub-steps."""

import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from hil.plant.build import FMU_SOURCE_DIR, build_fmu
from hil.plant.plant import Plant

STEPS = 20000


def fmpy_us_per_do_step(fmu: Path) -> float:
    with Plant(fmu, {"omega_init[1]": 0.01}, step=0.01) as plant:
        voltages = np.array([1.0, 0.0, 0.0])
        start = time.perf_counter()
        for _ in range(STEPS):
            plant.step(voltages)
        return (time.perf_counter() - start) / STEPS * 1e6


def bare_us_per_sub_step() -> float:
    with tempfile.TemporaryDirectory() as tmp:
        exe = Path(tmp) / "rk4_bare"
        sources = FMU_SOURCE_DIR / "sources"
        c_files = [Path(__file__).with_name("rk4_bare.c"), sources / "model.c", sources / "sensors.c"]
        subprocess.run(["cc", "-O2", "-std=c99", "-I", sources, "-o", exe, *c_files, "-lm"], check=True)
        run = subprocess.run([exe, str(STEPS * 10)], capture_output=True, text=True, check=True)
        return float(run.stdout.split()[0])


def main() -> None:
    fmu = build_fmu()
    bare = bare_us_per_sub_step() * 10
    through_fmpy = fmpy_us_per_do_step(fmu)
    print(f"doStep through fmpy (set V, doStep, get outputs): {through_fmpy:8.2f} us")
    print(f"10 bare C RK4 sub-steps:                          {bare:8.2f} us")
    print(f"ratio fmpy / bare:                                {through_fmpy / bare:8.1f} x")


if __name__ == "__main__":
    main()
