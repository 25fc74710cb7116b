"""A parameter sweep of the AEC paper's Fig. 2 spread over a Dask cluster.

``eccentric.sweep`` returns the grid's points (the same points, in the same order, as
``eccentric sweep``); each ``SweepPoint`` is picklable and runs itself, returning the
rows of ``sweep.csv``. Dask maps them over its workers; the rows are gathered in point
order, so the table is the CLI's ``sweep.csv``.

Here the cluster is a ``LocalCluster`` of two worker processes on this machine. On a real
cluster, start a scheduler and workers (``dask scheduler``, ``dask worker ADDRESS``, or
dask-jobqueue / dask-kubernetes) and give the client its address instead:
``Client("tcp://scheduler:8786")`` — nothing else changes.

    python examples/python/dask_sweep.py [OUT.csv]
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any, Dict, Iterable, Mapping, Optional

import pandas as pd
from dask.distributed import Client, LocalCluster

import eccentric

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "aec-simulation.toml"


def sweep_table(
    client: Client,
    scenario: Any,
    axes: Mapping[str, Iterable[Any]],
    seeds: Optional[int] = None,
) -> pd.DataFrame:
    """Runs every point of the grid on the client's workers; one row per run."""
    points = eccentric.sweep(scenario, axes, seeds=seeds)
    # `pure=False`: each point is run once, whatever Dask's hashing of its arguments.
    futures = client.map(eccentric.SweepPoint.run, points, pure=False)
    rows = [row for point_rows in client.gather(futures) for row in point_rows]
    return pd.DataFrame(rows)


def main(out: Optional[str] = None) -> pd.DataFrame:
    axes: Dict[str, Any] = {
        "controller.aec.gamma": [1.0, 2.0, 5.0, 10.0],
        "reference.amplitude": "5:40:5",  # the CLI's range syntax works here too
    }
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster, Client(cluster) as client:
        table = sweep_table(client, SCENARIO, axes)
    print(
        table.pivot(
            index="reference.amplitude",
            columns="controller.aec.gamma",
            values="windows.after.rms_error",
        ).to_string(float_format="{:.3e}".format)
    )
    if out:
        table.to_csv(out, index=False)
    return table


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)
