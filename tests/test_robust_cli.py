"""`atlasjax optimize --config F.toml` with a `[robust]` section: the robust problem runs,
its settings reach result.json, and bad settings are refused naming the table and key."""

import json

import pytest

from atlasjax.cli import main

SMALL = """
preset = "atlas"
[platform]
vibration_model = "coupled"
gravity_m_per_s2 = [0.0, 0.0, -9.81]
[optimize.variables]
elevation = "tied"
[optimize.objective]
xi = 1.0
slip_margin = 0.25
[optimize.optimizer]
method = "adam"  # the robust problem, not the method: one start, two steps
num_starts = 1
steps = 2
[robust]
samples = 4
chunk_size = 3
measure = "quantile"
beta = 0.9
[[robust.chance]]
term = "slip_margin"
max_probability = 0.05
"""


def test_optimize_runs_the_robust_problem(tmp_path):
    f = tmp_path / "r.toml"
    f.write_text(SMALL)
    out = tmp_path / "out"
    assert main(["optimize", "--config", str(f), "--out", str(out), "--no-plots"]) == 0
    res = json.loads((out / "result.json").read_text())
    rob = res["robust"]
    assert rob["samples"] == 4 and rob["measure"] == "quantile" and rob["beta"] == 0.9
    assert rob["chance"][0]["term"] == "slip_margin"
    assert "placement_latitude_deg" in rob["spreads"]  # the default tolerances
    txt = (out / "config_used.toml").read_text()
    assert "[robust]" in txt


@pytest.mark.parametrize(
    "bad, message",
    [
        ('measure = "worst"', "measure"),
        ('measure = "quantile"\nbeta = 0.9\nresample_every = -1', "resample_every"),
        ('measure = "cvar"\nbeta = 1.5', "beta"),
    ],
)
def test_bad_robust_settings_name_the_key(tmp_path, capsys, bad, message):
    text = SMALL.replace('measure = "quantile"\nbeta = 0.9', bad)
    f = tmp_path / "r.toml"
    f.write_text(text)
    code = main(["optimize", "--config", str(f), "--out", str(tmp_path / "o"), "--no-plots"])
    err = capsys.readouterr().err
    assert code == 2
    assert "robust" in err and message in err


def test_chance_constraint_on_a_missing_term_is_refused(tmp_path, capsys):
    f = tmp_path / "r.toml"
    f.write_text(SMALL.replace('term = "slip_margin"', 'term = "vibration"'))
    code = main(["optimize", "--config", str(f), "--out", str(tmp_path / "o"), "--no-plots"])
    assert code == 2
    assert "vibration" in capsys.readouterr().err
