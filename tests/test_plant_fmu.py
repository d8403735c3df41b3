"""The plant FMU against an independent scipy integration, conservation laws, FMI validation and a C host."""

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from hil.plant.build import FMU_SOURCE_DIR, build_fmu, guid, unpacked
from hil.plant.plant import Plant, vector
from hil.source_fmu import GLUE_DIR, GLUE_SOURCES
from tests.support.bench import hil, paper_initial_state
from tests.support.reference_plant import IA, K_M, PAPER_I0, R_W, hold_step, wheel_torque


def voltage_profile(t):
    return np.array([2.0 * np.sin(0.07 * t), -1.5 * np.cos(0.05 * t), 1.0 * np.sin(0.11 * t + 0.3)])


def run_plant(fmu_path, parameters, seconds=100.0, step=0.1):
    samples = []
    with Plant(fmu_path, {**paper_initial_state(), **parameters}, step=step) as plant:
        samples.append(plant.sample())
        for k in range(round(seconds / step)):
            samples.append(plant.step(voltage_profile(k * step)))
    return samples


def test_fmu_matches_scipy_reference(fmu_path):
    friction = {"friction_coulomb": 2e-4, "friction_viscous": 1e-5, "friction_speed": 0.5}
    samples = run_plant(fmu_path, friction)
    y = np.concatenate([samples[0].beta, samples[0].omega, samples[0].Omega])
    for k in range(len(samples) - 1):
        volts = voltage_profile(k * 0.1)
        y = hold_step(y, k * 0.1, 0.1, lambda W, v=volts: wheel_torque(v, W, (2e-4, 1e-5, 0.5)))
    final = samples[-1]
    assert np.max(np.abs(final.Omega)) > 1.0, "the wheels must actually spin in this test"
    for got, want in ((final.beta, y[:4]), (final.omega, y[4:7]), (final.Omega, y[7:10])):
        assert np.linalg.norm(got - want) <= 1e-9 * np.linalg.norm(want)


def test_inertial_momentum_is_conserved(fmu_path):
    samples = run_plant(fmu_path, {})
    h0 = samples[0].h_inertial
    assert np.max(np.abs(samples[-1].Omega)) > 1.0
    drift = max(np.linalg.norm(s.h_inertial - h0) for s in samples)
    assert drift <= 1e-10 * np.linalg.norm(h0)
    # |h^I| equals |I0 omega(0)| with the wheels at rest
    assert np.linalg.norm(h0) == pytest.approx(np.linalg.norm(np.array(PAPER_I0) @ samples[0].omega), rel=1e-14)


def independent_kinetic_energy(sample):
    J = np.array(PAPER_I0) - IA * np.eye(3)
    w, W = sample.omega, sample.Omega
    return 0.5 * w @ J @ w + 0.5 * IA * np.sum((w + W) ** 2)


def test_electrical_energy_balances_kinetic_and_losses(fmu_path):
    samples = run_plant(fmu_path, {"friction_coulomb": 5e-4, "friction_viscous": 2e-5})
    start, end = samples[0], samples[-1]
    assert end.energy["E_kinetic"] == pytest.approx(independent_kinetic_energy(end), rel=1e-12)
    gained = independent_kinetic_energy(end) - independent_kinetic_energy(start)
    losses = end.energy["E_resistive"] + end.energy["E_friction"]
    assert end.energy["E_friction"] > 0 and end.energy["E_resistive"] > 0
    assert end.energy["E_electrical"] == pytest.approx(gained + losses, rel=1e-9)


def test_driver_limits_torque_and_speed(fmu_path):
    with Plant(fmu_path, {"Omega_init[1]": 620.0, "Omega_init[2]": 100.0}, step=0.1) as plant:
        sample = plant.step(np.array([28.0, 60.0, 0.0]))
    # wheel 1 near 6000 rpm: back-EMF leaves (28 - 0.04*620)/2 = 1.6 A, less than the 5 A limit
    assert sample.tau[0] == pytest.approx(K_M * (28.0 - K_M * sample.Omega[0]) / R_W, rel=1e-9)
    assert sample.tau[1] == pytest.approx(K_M * 5.0)  # 60 V is clamped to the bus, then to the current limit
    assert sample.saturated == (False, True, False)
    with Plant(fmu_path, {"Omega_init[1]": 6000 * np.pi / 30}, step=0.1) as plant:
        sample = plant.step(np.array([28.0, 0.0, 0.0]))
    assert sample.saturated[0] and sample.tau[0] == 0.0


def test_sensors_are_deterministic_and_noisy_as_specified(fmu_path):
    noisy = {"gyro_noise_density": 1e-5, "gyro_quantum": 1e-8, "tach_resolution": 1e-3, "st_noise": 5.0,
             "st_rate": 2.0}

    def gyro_errors(seed):
        with Plant(fmu_path, noisy, seed=seed, step=0.1) as plant:
            out = [plant.step(np.zeros(3)) for _ in range(400)]
        return np.array([s.gyro - s.omega for s in out]), out

    errors, samples = gyro_errors(7)
    again, _ = gyro_errors(7)
    other, _ = gyro_errors(8)
    assert np.array_equal(errors, again)
    assert not np.array_equal(errors, other)
    assert np.std(errors) == pytest.approx(1e-5 / np.sqrt(0.1), rel=0.1)
    assert np.allclose(np.array([s.gyro for s in samples]) / 1e-8, np.round(np.array([s.gyro for s in samples]) / 1e-8))
    assert sum(s.st_valid for s in samples) == 80  # 2 Hz over 40 s
    angle = [2 * np.arccos(min(1.0, abs(s.st_beta @ s.beta))) for s in samples if s.st_valid]
    assert np.degrees(np.sqrt(np.mean(np.square(angle)))) * 3600 == pytest.approx(5.0 * np.sqrt(3), rel=0.2)


def test_ideal_sensors_equal_truth(fmu_path):
    with Plant(fmu_path, {**paper_initial_state(), "st_rate": 0.0}, step=0.1) as plant:
        sample = plant.step(np.array([1.0, 0.0, -1.0]))
    assert np.array_equal(sample.gyro, sample.omega) and np.array_equal(sample.tach, sample.Omega)
    assert np.array_equal(sample.st_beta, sample.beta) and sample.st_valid


@pytest.mark.parametrize("fmi", [2, 3])
def test_fmpy_validates_the_fmu(fmi):
    fmu = build_fmu(fmi=fmi)
    assert validate_fmu(str(fmu)) == []
    names = set(zipfile.ZipFile(fmu).namelist())
    assert {"sources/model.c", "sources/sensors.c", "sources/glue.c", f"sources/fmi{fmi}.c", "sources/model.h",
            "sources/guid.h", "sources/lifecycle.c"} <= names
    assert fmi == 2 or "sources/buildDescription.xml" in names


def test_the_fmu_describes_itself(fmu_path):
    md = read_model_description(str(fmu_path))
    assert md.guid == guid() and md.generationTool.startswith("spacecraft-hil ") and md.generationDateAndTime
    units = {u.name: u for u in md.unitDefinitions}
    assert units["N.m"].baseUnit.kg == 1 and units["N.m"].baseUnit.m == 2 and units["N.m"].baseUnit.s == -2
    assert {d.name for d in units["rad/s"].displayUnits} == {"deg/s", "rpm"}
    assert {"logStatusError", "logAll"} <= {c.name for c in md.logCategories}
    assert md.outputs and all(o.dependencies == [] for o in md.outputs)  # no output feeds straight through


def test_no_output_moves_when_an_input_changes_until_the_next_step(fmu_path):
    """What the declared dependencies say: outputs depend on inputs only through the step."""
    outputs = [o.variable.name for o in read_model_description(str(fmu_path)).outputs
               if o.variable.type == "Real"]
    with Plant(fmu_path, paper_initial_state()) as plant:
        plant.step(np.array([1.0, -1.0, 0.5]))
        before = plant.read(outputs)
        for name in vector("V") + vector("T_ext"):
            plant.set_real(name, 3.0)
            assert plant.read(outputs) == before, f"an output moved when {name} was set"
        after = plant.step(np.full(3, 3.0), np.full(3, 3.0))
    assert not np.allclose(after.tau, [before[outputs.index(n)] for n in vector("tau")])


def test_only_the_fmi_functions_are_exported(fmu_path):
    library = unpacked(fmu_path) / "binaries" / "linux64" / "Spacecraft.so"
    symbols = subprocess.run(["nm", "-D", "--defined-only", str(library)], capture_output=True, text=True,
                             check=True).stdout.split()
    exported = {s for s in symbols if s[0].isalpha() and s.isidentifier() and len(s) > 1}
    assert exported and all(s.startswith("fmi2") for s in exported), sorted(exported - {"fmi2"})


def test_the_sources_compile_warning_free(tmp_path):
    """Every source, with the ICD's table the build writes and the one FMI 3.0 glue, pedantic C11."""
    import fmpy

    from hil.plant.network_fmu import icd_sources

    (tmp_path / "guid.h").write_text(f'#define MODEL_GUID "{guid()}"\n')
    for name, text in zip(("icd.h", "icd.c"), icd_sources()):
        (tmp_path / name).write_text(text)
    sources = [*sorted((FMU_SOURCE_DIR / "sources").glob("*.c")), *(p for p in GLUE_SOURCES if p.suffix == ".c"),
               tmp_path / "icd.c"]
    subprocess.run(["cc", "-std=c11", "-Wall", "-Wextra", "-Werror", "-pedantic", "-fsyntax-only",
                    "-I", str(Path(fmpy.__file__).parent / "c-code"), "-I", str(tmp_path),
                    "-I", str(FMU_SOURCE_DIR / "sources"), "-I", str(GLUE_DIR), *map(str, sources)], check=True)


def test_build_is_cached(fmu_path):
    mtime = fmu_path.stat().st_mtime_ns
    assert build_fmu() == fmu_path
    assert fmu_path.stat().st_mtime_ns == mtime


def test_plain_c_host_runs_the_fmu(fmu_path, tmp_path):
    import fmpy

    with zipfile.ZipFile(fmu_path) as archive:
        archive.extractall(tmp_path / "fmu")
    host = tmp_path / "host"
    include = Path(fmpy.__file__).parent / "c-code"
    subprocess.run(["cc", "-std=c99", "-Wall", "-Werror", "-I", str(include), "-o", str(host),
                    str(Path(__file__).parent / "support" / "c_host" / "host.c"), "-ldl"], check=True)
    guid_ = read_model_description(str(fmu_path)).guid
    out = subprocess.run([str(host), str(tmp_path / "fmu/binaries/linux64/Spacecraft.so"), guid_, "50"],
                         check=True, capture_output=True, text=True).stdout.split()
    with Plant(fmu_path, {"omega_init[1]": 0.01, "omega_init[2]": 0.005, "omega_init[3]": 0.001}) as plant:
        for _ in range(50):
            sample = plant.step(np.array([1.0, -0.5, 0.25]))
    expected = np.concatenate([sample.beta, sample.omega, sample.Omega])
    assert np.array_equal(np.array(out, dtype=float), expected)


def test_hil_fmu_build_prints_the_path_last_and_does_not_rebuild(fmu_path):
    before = fmu_path.stat().st_mtime_ns
    runs = [hil("fmu", "build") for _ in range(2)]
    paths = [Path(run.stdout.strip().splitlines()[-1]) for run in runs]
    assert paths[0] == paths[1] == fmu_path and paths[0].is_file()
    assert fmu_path.stat().st_mtime_ns == before  # the same file, not built again


def test_the_c_defaults_are_the_start_values_the_fmu_declares(fmu_path):
    """The FMU holds its defaults twice, in model.c and in modelDescription.xml: they must agree."""
    md = read_model_description(str(fmu_path))
    declared = {v.name: float(v.start) for v in md.modelVariables
                if v.causality == "parameter" and v.type == "Real"}
    with Plant(fmu_path) as plant:
        assert dict(zip(declared, plant.read(list(declared)))) == declared


@pytest.mark.parametrize("fmi", [2, 3])
def test_fmu_manipulation_toolbox_finds_it_conform(fmi):
    """A second, independent checker of the FMI standard (fmutool -check), on either build."""
    run = subprocess.run([str(Path(sys.executable).with_name("fmutool")), "-input", str(build_fmu(fmi=fmi)),
                          "-check"], capture_output=True, text=True, timeout=120)
    said = run.stdout + run.stderr
    assert run.returncode == 0 and f"seems to be compliant with FMI-{fmi}.0" in said, said
    assert f"No semantic error against the FMI-{fmi} standard" in said and "ERROR" not in said


@pytest.mark.slow
def test_two_processes_building_the_same_fmu_at_once_both_get_it(tmp_path):
    """Both packed to one shared partial name, and the second rename failed (found when two runs started
    together after a change to the DBC)."""
    script = "from hil.plant.build import build_fmu; print(build_fmu())"
    env = {**os.environ, "HIL_CACHE_DIR": str(tmp_path / "cache")}
    builds = [subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, env=env) for _ in range(2)]
    done = [b.communicate(timeout=300) for b in builds]
    assert [b.returncode for b in builds] == [0, 0], done
    paths = {out.strip() for out, _ in done}
    assert len(paths) == 1 and zipfile.ZipFile(paths.pop()).testzip() is None
