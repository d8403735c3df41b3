"""The bench as a wheel: installed into a fresh environment, run from a directory with no checkout, it
finds its FMU sources, ICD and scenario library as package data and builds the FMU into its cache."""

import os
import site
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from tests.support.bench import ROOT


@pytest.mark.slow
def test_the_wheel_runs_a_scenario_from_an_empty_directory(tmp_path):
    dist = tmp_path / "dist"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dist),
                    str(ROOT)], check=True, capture_output=True)
    wheel = next(dist.glob("spacecraft_hil-*.whl"))
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {"hil/plant/fmu/modelDescription.xml", "hil/plant/fmu/sources/model.c", "hil/icd/spacecraft.dbc",
            "hil/scenarios/vadali_junkins_100deg.toml", "hil/log/foxglove_layout.json"} <= names
    assert any(n.startswith("hil/icd/_framecodec.") and n.endswith(".so") for n in names)  # the codec, compiled
    assert not any(n.startswith(("tests/", "bench/", "fmu/", "scenarios/")) for n in names)
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    python = venv / "bin" / "python"
    subprocess.run([str(python), "-m", "pip", "install", "-q", "--no-deps", str(wheel)], check=True,
                   capture_output=True)
    # the dependencies from this environment (not the bench: its editable finder is not loaded this way)
    fresh_site = next((venv / "lib").glob("python3*/site-packages"))
    (fresh_site / "dependencies.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {**os.environ, "HIL_CACHE_DIR": str(tmp_path / "cache")}
    hil = [str(venv / "bin" / "hil")]
    where = subprocess.run([str(python), "-c", "import hil; print(hil.__file__)"], capture_output=True, text=True,
                           cwd=elsewhere, env=env, check=True).stdout
    assert where.startswith(str(fresh_site)), where  # the wheel's copy, not the checkout
    listing = subprocess.run([*hil, "run", "--list"], capture_output=True, text=True, cwd=elsewhere, env=env)
    assert listing.returncode == 0 and "vadali_junkins_100deg" in listing.stdout, listing.stderr
    run = subprocess.run([*hil, "run", "rest_to_rest", "--duration", "2", "--out", "out"], capture_output=True,
                         text=True, cwd=elsewhere, env=env, timeout=600)
    assert run.returncode == 1, run.stderr  # 2 s of an 80 s slew: it ran, and has not arrived
    assert (elsewhere / "out" / "run.mcap").stat().st_size > 10_000 and (elsewhere / "out" / "summary.json").exists()
    assert list((tmp_path / "cache").glob("fmu-*/fmi2/Spacecraft.fmu"))  # built from the package data, into the cache
    assert Path(elsewhere / "out" / "fig_d1_gamma.png").exists()
