"""Campaign files: each mistake gets one line naming the file and the field, exit 2, and nothing runs;
the library's campaigns all load."""

from __future__ import annotations

import subprocess
import sys

import pytest

from hil.campaign.loading import load_campaign
from hil.cli import main
from hil.scenario.library import library

GOOD = 'base = "vadali_junkins_100deg"\nruns = 4\nseed = 1\n'


@pytest.mark.parametrize(("text", "said"), [
    ("runs = 4\nseed = 1\n", "missing field base"),
    (GOOD.replace("runs = 4", "runs = 0"), "runs must be >= 1, got 0"),
    (GOOD.replace("seed = 1", "seed = -1"), "seed must be >= 0, got -1"),
    (GOOD.replace("vadali_junkins_100deg", "nosuch"), "base: nosuch: no such file, and no scenario of that name"),
    (GOOD + "colour = 1\n", "unknown key colour"),
    (GOOD + 'retain = "some"\n', "retain must be 'none', 'failures' or 'all'"),
    (GOOD + '[[dispersion]]\nfield = "motor.k_m"\n', "give exactly one of normal, uniform, choice"),
    (GOOD + '[[dispersion]]\nfield = "motor.k_m"\nuniform = [1, 2]\nchoice = [1]\n', "got uniform, choice"),
    (GOOD + '[[dispersion]]\nfield = "motor.km"\nuniform = [0.01, 0.02]\n', "a scenario has no field motor.km"),
    (GOOD + '[[dispersion]]\nfield = "motor"\nuniform = [0.01, 0.02]\n', "motor is a section; name one of its fields"),
    (GOOD + '[[dispersion]]\nfield = "initial.omega"\nuniform = [0.0, 0.1]\n',
     "dispersion.uniform: initial.omega is 3 components, got 0.0"),
    (GOOD + '[[dispersion]]\nfield = "motor.k_m"\nrotation = {}\n', "a rotation disperses initial.quaternion"),
    (GOOD + '[[dispersion]]\nfield = "motor.k_m"\ninertia = { moments_percent = 5 }\n',
     "an inertia dispersion disperses spacecraft.I0 or autopilot.I0"),
    (GOOD + '[[dispersion]]\nfield = "spacecraft.I0"\ninertia = { moments_percent = 60 }\n',
     "dispersion[1].inertia.moments_percent must be < 50"),
    (GOOD + '[[dispersion]]\nfield = "motor.k_m"\nnormal = { sigma = -1 }\n', "sigma"),
    (GOOD + '[[dispersion]]\nfield = "motor.k_m"\nchoice = []\n', "dispersion[1].choice must not be empty"),
    (GOOD + '[[dispersion]]\nfield = "initial.quaternion"\nrotation = { cone_deg = 200 }\n',
     "dispersion[1].rotation.cone_deg must be <= 180"),
    (GOOD + '[[dispersion]]\nfield = "autopilot.I0"\nnormal = { sigma = 1.0 }\n',
     "autopilot.I0 has no value in the base scenario"),
    (GOOD + '[[dispersion]]\nfield = "motor.k_m"\ndirection = { magnitude = { uniform = [0, 1], '
            'of = "wheel_storage" } }\n', "a magnitude of the wheels' storage is for initial.omega"),
    (GOOD + '[set]\n"motor.k_m" = -1.0\n', "set: motor.k_m must be > 0"),
    (GOOD + '[set]\n"motor.nope" = 1.0\n', "no field motor.nope"),
    (GOOD + '[criteria]\nmin_success_rate = 1.5\n', "criteria.min_success_rate must be <= 1"),
    ("runs = [", "not a TOML file"),
    # issue 24: as strict as a scenario
    (GOOD.replace("runs = 4", 'runs = "20"'), "runs must be int, got '20'"),
    (GOOD.replace("runs = 4", "runs = 4.0"), "runs must be int"),
    (GOOD + '[[dispersion]]\nfield = "motor.k_m"\nuniform = [4.0, 3.0]\n', "low must not exceed high"),
    (GOOD + '[[dispersion]]\nfield = "motor.k_m"\nuniform = [nan, 3.0]\n', "must be a finite number"),
    (GOOD + '[[dispersion]]\nfield = "motor.k_m"\nuniform = [3.0, inf]\n', "must be a finite number"),
    (GOOD + '[[dispersion]]\nfield = "motor.k_m"\nuniform = ["0.01", 0.02]\n', "must be a finite number"),
    (GOOD + '[[dispersion]]\nfield = "initial.omega"\nnormal = { sigma = [0.01, 0.01] }\n',
     "dispersion.normal.sigma: initial.omega is 3 components, got [0.01, 0.01]"),
    (GOOD + '[[dispersion]]\nfield = "initial.omega"\nuniform = [[0, 0], [0.1, 0.1]]\n',
     "dispersion.uniform: initial.omega is 3 components"),
    (GOOD + '[[dispersion]]\nfield = "initial.omega"\nuniform = [[0, 0, 0], [0.1, 0.1]]\n',
     "low and high must have as many components"),
    (GOOD + '[[dispersion]]\nfield = "motor.k_m"\nnormal = { sigma = 0.1, mean = [1.0, 2.0] }\n',
     "dispersion.normal.mean: motor.k_m is one number"),
    (GOOD + '[[dispersion]]\nfield = "motor.k_m"\nuniform = [-1e308, 1e308]\n', "case 0 draws"),
    (GOOD + '[[dispersion]]\nfield = "initial.omega"\ndirection = { magnitude = { uniform = [0.2, 0.1] } }\n',
     "low must not exceed high"),
    (GOOD + '[[criteria.percentiles]]\nkey = "terminal_error"\npercentile = 99\nmax = 1e-6\n',
     "no summary has a number 'terminal_error' (one of: arrival_lower_bound_s"),
    (GOOD + '[[criteria.percentiles]]\nkey = "final_mode"\npercentile = 99\nmax = 1\n', "no summary has a number"),
    (GOOD.replace("runs = 4", "runs = 20") + '[criteria]\nmin_success_rate = 0.995\n',
     "0.995 cannot be shown with 20 runs (all passing gives a 95 % lower bound of 0.8389); it needs runs >= 765"),
    (GOOD + '[criteria]\nmin_success_rate = 1.0\n', "no run count can show 1"),
    (GOOD + '[set]\n"manoeuvre.t_finale" = 100.0\n', "no field manoeuvre.t_finale"),
    ('extends = "nosuch"\n', "extends: nosuch: no such file, and no campaign of that name"),
    ('extends = 3\n', "extends: a campaign's name or file, got 3"),
    ('extends = "bad.toml"\n', "extends: bad.toml extends this campaign again (a cycle)"),
    ('extends = "smoke"\n[set]\n"motor.km" = 1.0\n', "no field motor.km"),
])
def test_a_bad_campaign_file_gets_one_line_and_exit_2(tmp_path, capsys, text, said):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code = main(["campaign", str(path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2, (code, err)
    assert said in err and str(path) in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "out").exists()  # nothing ran


@pytest.mark.parametrize(("args", "said"), [
    (["campaign"], "give one campaign file or library name"),
    (["campaign", "nosuch_campaign"], "no campaign of that name in the library"),
    (["campaign", "smoke", "--workers", "0"], "--workers: must be a whole number from 1"),
    (["campaign", "smoke", "--workers", "2", "--scheduler", "tcp://127.0.0.1:9"], "--workers sizes a local"),
    pytest.param(["campaign", "smoke", "--scheduler", "tcp://127.0.0.1:9"], "cannot reach a Dask scheduler there",
                 marks=pytest.mark.slow),  # Dask tries for its connect timeout
    (["campaign", "rerun", "{tmp}"], "hil campaign rerun: the following arguments are required: CASE"),
    (["campaign", "rerun", "{tmp}", "x"], "hil campaign rerun: argument CASE: must be a whole number"),
    (["campaign", "rerun", "{tmp}", "3"], "not a campaign's directory"),
    (["campaign", "rerun", "{tmp}", "3", "--workers", "2"], "hil campaign rerun: unrecognized arguments: --workers"),
    (["-v", "campaign", "worst", "{tmp}"], "hil campaign worst: the following arguments are required: KEY"),
    (["campaign", "plot", "{tmp}", "a", "b", "-n", "3"], "hil campaign plot: unrecognized arguments: -n 3"),
    (["campaign", "smoke", "-n", "3"], "hil: unrecognized arguments: -n 3"),
])
def test_bad_campaign_options_get_one_line_and_exit_2(tmp_path, capsys, monkeypatch, args, said):
    monkeypatch.chdir(tmp_path)
    code = main([a.format(tmp=tmp_path) for a in args])
    err = capsys.readouterr().err
    assert code == 2, (code, err)
    assert said in err and len(err.strip().splitlines()) == 1, err


def test_a_campaign_that_extends_another_is_it_with_its_own_keys_over_and_its_set_merged(tmp_path):
    """good_sensors_latency_untagged is good_sensors_latency with one field set: the same cases but for it."""
    tagged, base, _ = load_campaign("good_sensors_latency")
    untagged, base_untagged, _ = load_campaign("good_sensors_latency_untagged")
    assert untagged.name == "good_sensors_latency_untagged" and untagged.description != tagged.description
    assert untagged.set == {**tagged.set, "estimator.time_tagged": False}
    assert (untagged.runs, untagged.seed, untagged.dispersion, untagged.criteria) == \
        (tagged.runs, tagged.seed, tagged.dispersion, tagged.criteria)
    assert base.estimator.time_tagged and not base_untagged.estimator.time_tagged
    assert base_untagged.with_values({"estimator.time_tagged": True}) == base
    (tmp_path / "mine.toml").write_text(f'extends = "{tmp_path / "theirs.toml"}"\nruns = 3\n')
    (tmp_path / "theirs.toml").write_text('base = "scenario.toml"\nruns = 5\nseed = 4\n')
    (tmp_path / "scenario.toml").write_text((library()["rest_to_rest"]).read_text())
    mine, _, found = load_campaign(tmp_path / "mine.toml")
    assert (mine.name, mine.runs, mine.seed) == ("mine", 3, 4) and found == tmp_path / "scenario.toml"


def test_the_library_campaigns_load_and_list(capsys):
    campaigns = library("campaigns")
    assert {"smoke"} <= set(campaigns)
    for path in campaigns.values():
        campaign, base, _ = load_campaign(path)
        assert campaign.runs >= 1 and campaign.description
    assert main(["campaign", "--list"]) == 0
    assert "smoke" in capsys.readouterr().out


UNGUARDED = """from hil.campaign.runner import run_campaign
run_campaign("smoke", {out!r}, workers=1)
"""


def test_a_script_without_a_main_guard_gets_one_clear_error_before_any_worker_starts(tmp_path):
    script = tmp_path / "campaign_script.py"
    script.write_text(UNGUARDED.format(out=str(tmp_path / "out")))
    run = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert run.returncode != 0
    last = run.stderr.strip().splitlines()[-1]
    assert f"{script}:2: a campaign on a local cluster starts worker processes" in last
    assert 'if __name__ == "__main__":' in last and "Nanny" not in run.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(("source", "guarded"), [
    ('run()\n', False),
    ('if __name__ == "__main__":\n    run()\n', True),
    ("if '__main__' == __name__:\n    run()\n", True),
    ('if __name__ == "__main__" or True:\n    run()\n', False),
    ('def main():\n    run()\n\nmain()\n', False),
])
def test_the_main_guard_is_found_where_it_is(source, guarded):
    import ast

    from hil.campaign.cluster import in_main_guard

    tree = ast.parse(source)
    line = max(n.lineno for n in ast.walk(tree) if isinstance(n, ast.Call) and ast.unparse(n.func) in ("run", "main"))
    assert in_main_guard(tree, line) == guarded
