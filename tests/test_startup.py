"""What `hil run` does before and after its loop, as import graphs rather than times (times live in
docs/benchmarks.md): the plotter starts first, on the other core, so what starts it must import little;
the plotter loads matplotlib and the history, not the bench; the bench leaves the MCAP libraries to its
writer process, and pyarrow to the campaigns' tables; the regulator's scipy.linalg waits for the first gain
(hil.flight.gains keeps them: test_gains); the command's process ends with its objects frozen."""

import subprocess
import sys

from tests.support.bench import ROOT


def modules_after(code: str) -> set[str]:
    """The top-level packages a fresh interpreter holds after running `code`."""
    probe = f"import sys\n{code}\nprint(' '.join(sorted({{m.split('.')[0] for m in sys.modules}})))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True, cwd=ROOT)
    return set(out.stdout.split())


def test_what_starts_the_plotter_imports_neither_numpy_nor_the_scenario_models():
    loaded = modules_after("from hil.reporting.plotter import Plotter")
    assert not loaded & {"numpy", "pydantic", "cantools", "scipy", "matplotlib"}


def test_the_plotter_process_loads_matplotlib_and_the_history_but_not_the_bench():
    loaded = modules_after("import hil.reporting.plots, hil.judging.score; hil.reporting.plots.figure(1, 1)")
    assert {"matplotlib", "numpy"} <= loaded
    assert not loaded & {"pydantic", "cantools", "can", "fmpy", "mcap", "scipy", "firmware_model"}


def test_the_bench_leaves_the_mcap_libraries_to_the_writer_process():
    loaded = modules_after("import hil.running.runner, hil.cli")
    assert "scipy" not in loaded and not loaded & {"mcap", "foxglove", "matplotlib"}


def test_the_report_pages_leave_pyarrow_to_the_campaigns_tables():
    assert "pyarrow" not in modules_after("import hil.pages")


def test_the_regulator_imports_scipy_linalg_with_its_first_gain():
    code = ("import sys, firmware_model.autopilot as a, firmware_model.regulator as r\n"
            "before = 'scipy.linalg' in sys.modules\n"
            "gain = r.regulator_gain(0.1, 0.3)\n"
            "print(before, 'scipy.linalg' in sys.modules, gain.shape)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.split() == ["False", "True", "(1,", "2)"]


def test_the_command_returns_mains_exit_code_and_ends_with_its_objects_frozen(tmp_path):
    code = ("import gc, sys\nfrom hil.cli import command\n"
            f"sys.argv = ['hil', 'run', {str(tmp_path / 'missing.toml')!r}]\n"
            "exit_code = command()\nprint(exit_code, gc.get_freeze_count() > 0)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.split() == ["2", "True"]
    assert "missing.toml" in out.stderr and len(out.stderr.strip().splitlines()) == 1
