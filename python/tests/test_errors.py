"""Errors map to Python as said: ScenarioError with the CLI's message and position,
SweepError with `eccentric sweep`'s message, ConfigError (a ValueError) naming the
compensator parameter."""

from __future__ import annotations

import math
import pickle
from pathlib import Path

import pytest

import eccentric
from conftest import REPO, short_fig2

FIG2 = (REPO / "scenarios" / "aec-simulation.toml").read_text()

BAD = {
    "negative-inertia": FIG2.replace("inertia = 0.0022", "inertia = -0.0022"),
    "unknown-field": FIG2.replace("k1 = 5.0", "k1 = 5.0\nk2 = 1.0"),
    "syntax": FIG2.replace("[plant]", "[plant"),
    "bad-gain": FIG2.replace("gamma = 5.0", "gamma = -5.0"),
    "wrong-type": FIG2.replace("kv = 0.088", 'kv = "fast"'),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_scenario_errors_carry_the_clis_message_and_position(case, cli, tmp_path):
    path = tmp_path / f"{case}.toml"
    path.write_text(BAD[case])
    p = cli("check", str(path), check=False)
    assert p.returncode == 2
    with pytest.raises(eccentric.ScenarioError) as caught:
        eccentric.check(str(path))
    e = caught.value
    assert isinstance(e, ValueError)
    assert p.stderr == f"error: {e}\n"
    assert e.path == str(path)
    assert str(e) == f"{path}:{e.line}:{e.column}: {e.field}: {e.reason}"
    # The position is the offending value's (or its table's): its line holds the field's
    # key or table header.
    line = BAD[case].splitlines()[e.line - 1]
    key = e.field.split(".")[-1].split("[")[0]
    assert key in line or "(syntax)" == e.field, (line, e.field)
    # The same error through eccentric.run, and after a round trip through pickle.
    with pytest.raises(eccentric.ScenarioError) as again:
        eccentric.run(path)
    assert str(again.value) == str(e)
    back = pickle.loads(pickle.dumps(e))
    assert (back.path, back.line, back.column, back.field, str(back)) == (
        e.path, e.line, e.column, e.field, str(e)
    )


def test_the_readme_example_of_a_refused_file(tmp_path):
    path = tmp_path / "x.toml"
    path.write_text(BAD["negative-inertia"])
    with pytest.raises(eccentric.ScenarioError) as caught:
        eccentric.check(path)
    e = caught.value
    assert (e.field, e.reason) == ("plant.inertia", "must be positive, got -0.0022")


def test_a_missing_file_and_text_and_dicts(tmp_path, cli):
    missing = tmp_path / "none.toml"
    p = cli("check", str(missing), check=False)
    with pytest.raises(eccentric.ScenarioError) as caught:
        eccentric.check(str(missing))
    assert p.stderr == f"error: {caught.value}\n"
    assert caught.value.line is None and caught.value.field is None
    with pytest.raises(eccentric.ScenarioError) as caught:
        eccentric.check(BAD["bad-gain"])
    assert caught.value.path == "<string>"
    assert caught.value.field == "controller[0].gamma"
    with pytest.raises(eccentric.ScenarioError) as caught:
        eccentric.check({"name": "x", "simulation": {"duration": -1.0, "sample_time": 1e-3}})
    assert caught.value.path == "<dict>"
    assert caught.value.field == "simulation.duration"
    with pytest.raises(TypeError, match="plant.inertia"):
        eccentric.check({"name": "x", "plant": {"inertia": object()}})
    eccentric.check(FIG2)


@pytest.mark.parametrize(
    "axes, kwargs",
    [
        ({"controller.aec.gammma": [1, 2]}, {}),
        ({"controller.aec.gamma": "1,abc"}, {}),
        ({"controller.aec.gamma": ["1", 2.0]}, {}),
        ({"reference.amplitude": "5:40:0"}, {}),
        ({"controller.lqr.gamma": [1]}, {}),
        ({"controller.aec.k1": [5.0, -1.0]}, {}),
        ({}, {"shard": (0, 4)}),
        ({}, {"shard": (5, 4)}),
        ({}, {"seeds": 0}),
    ],
)
def test_sweep_errors_are_the_clis(axes, kwargs, cli, tmp_path):
    path = tmp_path / "fig2.toml"
    path.write_text(short_fig2())
    args = ["sweep", str(path), "--out", str(tmp_path / "out")]
    for k, v in axes.items():
        values = v if isinstance(v, str) else ",".join(
            f'"{x}"' if isinstance(x, str) else repr(x) for x in v
        )
        args += ["--set", f"{k}={values}"]
    if "shard" in kwargs:
        args += ["--shard", "{}/{}".format(*kwargs["shard"])]
    if "seeds" in kwargs:
        args += ["--seeds", str(kwargs["seeds"])]
    p = cli(*args, check=False)
    assert p.returncode == 2, p.stderr
    with pytest.raises(eccentric.SweepError) as caught:
        eccentric.sweep(str(path), axes, **kwargs)
    assert p.stderr == f"error: {caught.value}\n"
    assert isinstance(caught.value, ValueError)


AEC = dict(inertia=0.0022, kv=0.088, k0=1.0, k1=5.0, gamma=5.0, sample_time=1e-3)
PI = dict(kp=0.11, ki=0.88, sample_time=1e-3)
FF = dict(sigma0=260.0, sigma1=0.6, sigma2=0.011, coulomb=0.38, sample_time=1e-3)
REP = dict(inertia=0.1, damping=1.0, input_gain=1.0, period_samples=36)
AFC = dict(plant_num=[1.0], plant_den=[1.0, 2.0], gain=100.0, sample_time=1e-3)


@pytest.mark.parametrize(
    "cls, good, field, bad",
    [
        (eccentric.Aec, AEC, "inertia", 0.0),
        (eccentric.Aec, AEC, "kv", -1.0),
        (eccentric.Aec, AEC, "k0", 10.0),  # the observer too fast for RK4 at h = 1 ms
        (eccentric.Aec, AEC, "k1", math.nan),
        (eccentric.Aec, AEC, "gamma", math.inf),
        (eccentric.Aec, AEC, "sample_time", 0.0),
        (eccentric.Aec, AEC, "substeps", 0),
        (eccentric.Aec, AEC, "theta_hat0", math.nan),
        (eccentric.Aec, AEC, "mode", "compensating"),
        (eccentric.Aec, AEC, "reversal_speed", 1.0),
        (eccentric.Pi, PI, "kp", 0.0),
        (eccentric.Pi, PI, "ki", -1.0),
        (eccentric.Pi, PI, "output_limit", 0.0),
        (eccentric.Pi, PI, "inertia", -1.0),
        (eccentric.FrictionFeedforward, FF, "sigma0", -260.0),
        (eccentric.FrictionFeedforward, FF, "coulomb", 0.0),
        (eccentric.FrictionFeedforward, FF, "stribeck_velocity", 0.01),
        (eccentric.FrictionFeedforward, {**FF, "static_friction": 0.42, "stribeck_velocity": 0.01}, "static_friction", 0.1),
        (eccentric.Repetitive, REP, "period_samples", 1),
        (eccentric.Repetitive, REP, "input_gain", 0.0),
        (eccentric.Repetitive, REP, "min_speed", -1.0),
        (eccentric.Repetitive, REP, "inner_loop", "adaptive"),
        (eccentric.Repetitive, REP, "k2", [math.inf]),
        (eccentric.Afc, AFC, "gain", -1.0),
        (eccentric.Afc, AFC, "sample_time", 0.0),
        (eccentric.Afc, AFC, "command_lead", -1e-3),
        (eccentric.Afc, AFC, "form", "theta"),
        (eccentric.Afc, AFC, "theta0", (math.nan, 0.0)),
    ],
)
def test_invalid_parameters_raise_value_errors_naming_them(cls, good, field, bad):
    cls(**good)
    with pytest.raises(eccentric.ConfigError) as caught:
        cls(**{**good, field: bad})
    assert isinstance(caught.value, ValueError)
    assert caught.value.field == field
    assert f"`{field}`" in str(caught.value) or field in str(caught.value)


def test_an_unstable_plant_estimate_is_named():
    with pytest.raises(eccentric.ConfigError) as caught:
        eccentric.Afc(**{**AFC, "plant_den": [1.0, -2.0]})
    assert caught.value.field == "plant_estimate"
    assert "not stable" in str(caught.value)
