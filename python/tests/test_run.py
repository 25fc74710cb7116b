"""`eccentric.run` gives what `eccentric run` writes, bit for bit."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

import eccentric
from conftest import REPO, read_csv_columns, same_bits

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    tomllib = None


@pytest.mark.parametrize("name", ["aec-simulation", "afc-fig11", "rep-fig2", "aec-rig-fig5"])
def test_traces_and_metrics_equal_the_clis_files(name, cli, in_repo, tmp_path):
    scenario = f"scenarios/{name}.toml"
    cli("run", scenario, "--out", str(tmp_path), "-q")
    result = eccentric.run(scenario)
    files = sorted(p.stem for p in tmp_path.glob("*.csv"))
    assert sorted(result.traces) == files
    for controller, trace in result.traces.items():
        want = read_csv_columns(tmp_path / f"{controller}.csv")
        assert list(trace.keys()) == list(want), controller
        for column, values in want.items():
            assert same_bits(np.asarray(trace[column]), values), (controller, column)
    assert result.metrics == json.loads((tmp_path / "metrics.json").read_text())
    for controller, stop in result.stop.items():
        m = result.metrics["controllers"][controller]
        if stop is None:
            assert m["completed"]
        else:
            assert (stop.t, stop.reason) == (m["stopped_at"], m["stop_reason"])


def test_afc_fig11_reports_the_gradients_divergence():
    result = eccentric.run(REPO / "scenarios" / "afc-fig11.toml")
    assert result.stop["augmented_error"] is None
    stop = result.stop["gradient"]
    assert isinstance(stop, eccentric.Stop)
    assert stop.reason.startswith("the command diverged")
    assert stop.t < 30.0


def test_text_dict_and_path_give_the_same_run(in_repo):
    path = "scenarios/aec-simulation.toml"
    text = Path(path).read_text()
    by_path = eccentric.run(path)
    by_text = eccentric.run(text)
    by_dict = eccentric.run(tomllib.loads(text))
    for other in (by_text, by_dict):
        for column, values in by_path.traces["aec"].items():
            assert same_bits(other.traces["aec"][column], values), column
    assert by_text.metrics["source"] == "<string>"
    assert by_dict.metrics["source"] == "<dict>"
    by_path.metrics.pop("source")
    by_text.metrics.pop("source")
    assert by_path.metrics == by_text.metrics


def test_an_existing_file_is_a_path_even_with_an_equals_sign(in_repo, tmp_path):
    # Sweep-style folder names (`gamma=5/`) must not turn a path into TOML text.
    folder = tmp_path / "gamma=5"
    folder.mkdir()
    copy = folder / "fig2.toml"
    copy.write_text(Path("scenarios/aec-simulation.toml").read_text())
    eccentric.check(str(copy))
    with pytest.raises(eccentric.ScenarioError):
        eccentric.check(str(folder / "missing.toml"))


def test_files_only_with_out(cli, in_repo, tmp_path):
    before = set(Path(".").iterdir())
    eccentric.run("scenarios/aec-simulation.toml")
    assert set(Path(".").iterdir()) == before
    mine, theirs = tmp_path / "python", tmp_path / "cli"
    eccentric.run("scenarios/aec-simulation.toml", out=mine)
    cli("run", "scenarios/aec-simulation.toml", "--out", str(theirs), "-q")
    # The outputs, and the manifest that lets the next run into the folder know them.
    assert sorted(p.name for p in mine.iterdir()) == [
        ".eccentric-outputs", "aec.csv", "aec.png", "metrics.json"]
    assert (mine / "aec.csv").read_bytes() == (theirs / "aec.csv").read_bytes()
    assert (mine / "metrics.json").read_bytes() == (theirs / "metrics.json").read_bytes()


def test_figure_none_writes_the_cli_s_files_without_the_figure(cli, in_repo, tmp_path):
    mine, theirs = tmp_path / "python", tmp_path / "cli"
    eccentric.run("scenarios/aec-simulation.toml", out=mine, figure="none")
    cli("run", "scenarios/aec-simulation.toml", "--out", str(theirs), "-q", "--figure", "none")
    assert sorted(p.name for p in mine.iterdir()) == [".eccentric-outputs", "aec.csv", "metrics.json"]
    for name in ("aec.csv", "metrics.json"):
        assert (mine / name).read_bytes() == (theirs / name).read_bytes(), name
    with pytest.raises(ValueError, match="figure"):
        eccentric.run("scenarios/aec-simulation.toml", out=tmp_path / "bad", figure="svg")
    assert not (tmp_path / "bad").exists()


def test_traces_are_dataframes_with_pandas_and_numpy_arrays_without(monkeypatch):
    pd = pytest.importorskip("pandas")
    path = REPO / "scenarios" / "aec-simulation.toml"
    frame = eccentric.run(path).traces["aec"]
    assert isinstance(frame, pd.DataFrame)
    assert len(frame) == 10_001
    assert frame["t"].iloc[-1] == 10.0
    monkeypatch.setattr(eccentric, "_pandas", lambda: None)
    arrays = eccentric.run(path).traces["aec"]
    assert isinstance(arrays, dict)
    assert all(isinstance(v, np.ndarray) and v.dtype == np.float64 for v in arrays.values())
    for column in frame:
        assert same_bits(arrays[column], frame[column].to_numpy()), column
