"""`eccentric.sweep` gives `eccentric sweep`'s points; their rows are the CLI's
`sweep.csv`, whether run here or mapped over a Dask cluster (the example)."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

import eccentric
from conftest import read_csv_rows, short_fig2

AXES = {"controller.aec.gamma": [1, 2.5, 10], "reference.amplitude": "5:15:5"}
CLI_SETS = ["--set", "controller.aec.gamma=1,2.5,10", "--set", "reference.amplitude=5:15:5"]


def same(cell: str, value) -> bool:
    """A CSV cell and a Python row value are the same: floats to the bit."""
    if value is None:
        return cell == ""
    if isinstance(value, bool):
        return cell == ("true" if value else "false")
    if isinstance(value, int):
        return cell == str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return cell == "NaN"
        return struct.pack("<d", float(cell)) == struct.pack("<d", value)
    return cell == value


def assert_rows_equal(csv_rows, py_rows):
    assert len(csv_rows) == len(py_rows)
    for want, got in zip(csv_rows, py_rows):
        assert list(want) == list(got)
        for k in want:
            assert same(want[k], got[k]), (k, want[k], got[k])


@pytest.fixture()
def fig2(tmp_path):
    path = tmp_path / "fig2.toml"
    path.write_text(short_fig2())
    return path


def test_points_and_rows_are_the_clis(fig2, cli, tmp_path):
    out = tmp_path / "cli"
    cli("sweep", str(fig2), *CLI_SETS, "--seeds", "2", "--out", str(out), "-q")
    points = eccentric.sweep(fig2, AXES, seeds=2)
    assert [p.index for p in points] == list(range(18))
    assert points[5].parameters == {"controller.aec.gamma": 1, "reference.amplitude": 15}
    assert points[5].seed == 1
    rows = [r for p in points for r in p.run()]
    assert_rows_equal(read_csv_rows(out / "sweep.csv"), rows)
    text = points[5].scenario()
    assert "gamma = 1\n" in text and "amplitude = 15\n" in text
    assert text.endswith("[sensor]\nseed = 1\n")


def test_a_shard_is_the_clis_shard(fig2, cli, tmp_path):
    out = tmp_path / "cli"
    cli("sweep", str(fig2), *CLI_SETS, "--shard", "2/4", "--out", str(out), "-q")
    points = eccentric.sweep(fig2, AXES, shard=(2, 4))
    assert [p.index for p in points] == [2, 3]  # ⌊9·1/4⌋ … ⌊9·2/4⌋ − 1
    assert_rows_equal(read_csv_rows(out / "sweep.csv"), [r for p in points for r in p.run()])


def test_points_pickle_and_run_the_same(fig2):
    import pickle

    (p,) = eccentric.sweep(fig2, {"controller.aec.gamma": [2.0]})
    q = pickle.loads(pickle.dumps(p))
    assert q == p and q.run() == p.run()


def test_the_dask_example_gives_the_clis_table(fig2, cli, tmp_path):
    pytest.importorskip("dask.distributed")
    from dask.distributed import Client, LocalCluster

    import dask_sweep

    out = tmp_path / "cli"
    cli("sweep", str(fig2), *CLI_SETS, "--out", str(out), "-q")
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster, Client(cluster) as client:
        table = dask_sweep.sweep_table(client, fig2, AXES)
        workers = {w for w in client.run(lambda: 1)}
    assert len(workers) == 2
    rows = table.replace({np.nan: None}).to_dict("records")
    for r in rows:  # pandas widens ints in mixed columns; compare as the CSV reads
        for k, v in r.items():
            if isinstance(v, float) and v.is_integer() and k in ("point", "samples"):
                r[k] = int(v)
    assert_rows_equal(read_csv_rows(out / "sweep.csv"), rows)


def test_the_quickstart_loop_gives_the_rust_loops_commands():
    import quickstart

    loop = quickstart.python_loop()
    rust = eccentric.run(quickstart.SCENARIO).traces["aec"]
    u = np.asarray(rust["u"])
    # Same compensator, same plant and integrator written twice: the loops differ only
    # by rounding in the plant's integration.
    assert np.max(np.abs(loop["u"] - u)) < 1e-9 * np.max(np.abs(u))
    assert abs(loop["theta_hat"][-1] - 0.04) < 0.004
