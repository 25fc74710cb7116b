"""eccentric — rejection of position-dependent periodic disturbances, from Python.

* :func:`run` runs a scenario (a file, TOML text or a dict) and returns its traces and
  metrics, exactly those ``eccentric run`` writes;
* :func:`check` validates one, raising :class:`ScenarioError`;
* :func:`sweep` returns the points of a parameter grid (``eccentric sweep``'s), to run
  here or map over a cluster (Dask, Ray): each :class:`SweepPoint` runs itself and
  returns the rows of ``sweep.csv``;
* :class:`Aec`, :class:`Pi`, :class:`Afc`, :class:`Repetitive` and
  :class:`FrictionFeedforward` are the firmware compensators, stepped one sample at a
  time from a Python control loop.

Units are SI throughout: seconds, radians, rad/s, N m, kg m².
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

from . import _eccentric
from ._eccentric import (
    Aec,
    Afc,
    Compensator,
    FrictionFeedforward,
    OutputCompensator,
    Pi,
    Repetitive,
    VelocityCompensator,
)
from ._errors import ConfigError, ScenarioError, SweepError

__version__: str = _eccentric.__version__

__all__ = [
    "Aec",
    "Afc",
    "Compensator",
    "ConfigError",
    "FrictionFeedforward",
    "OutputCompensator",
    "Pi",
    "Repetitive",
    "Result",
    "ScenarioError",
    "Stop",
    "SweepError",
    "SweepPoint",
    "VelocityCompensator",
    "check",
    "run",
    "sweep",
]

#: What a scenario may be given as: a path, TOML text, or a dict of its tables.
ScenarioLike = Union[str, "os.PathLike[str]", Mapping[str, Any]]


def _source(scenario: ScenarioLike) -> Tuple[str, bool, str]:
    """``(text_or_path, is_path, origin)`` of a scenario argument.

    A ``str`` is TOML text if it contains a newline or ``=``, else a path.
    """
    if isinstance(scenario, Mapping):
        return _eccentric.toml_from_dict(dict(scenario)), False, "<dict>"
    if isinstance(scenario, os.PathLike):
        return os.fspath(scenario), True, os.fspath(scenario)
    if isinstance(scenario, str):
        if "\n" in scenario or "=" in scenario:
            return scenario, False, "<string>"
        return scenario, True, scenario
    raise TypeError(
        f"a scenario is a path, TOML text or a dict, not {type(scenario).__name__}"
    )


def _text(scenario: ScenarioLike) -> Tuple[str, str]:
    """The TOML text and origin of a scenario argument (files are read)."""
    source, is_path, origin = _source(scenario)
    if not is_path:
        return source, origin
    try:
        with open(source, encoding="utf-8") as f:
            return f.read(), origin
    except OSError as e:
        raise ScenarioError(
            f"{origin}: cannot read the scenario: {e.strerror or e}", origin, reason=str(e)
        ) from None


def _pandas():
    try:
        import pandas
    except ImportError:
        return None
    return pandas


@dataclass(frozen=True)
class Stop:
    """Why a run ended before its duration: at ``t`` (s), for ``reason`` (the sentence
    ``metrics.json`` has as ``stop_reason``)."""

    t: float
    reason: str


@dataclass
class Result:
    """What :func:`run` returns.

    Attributes:
        traces: one trace per compensator, by name: a ``pandas.DataFrame`` when pandas is
            importable, else a dict of numpy arrays; the columns of ``<name>.csv``
            (``t``, ``position``, ``velocity``, …, then the compensator's telemetry).
        metrics: the content of ``metrics.json`` (the Table II quantifiers over the whole
            run and each window, the final telemetry, how each run ended).
        stop: for each compensator, ``None`` if it ran to the end, else a :class:`Stop`.
    """

    traces: Dict[str, Any]
    metrics: Dict[str, Any]
    stop: Dict[str, Optional[Stop]] = field(default_factory=dict)


def run(
    scenario: ScenarioLike, *, out: Optional[Union[str, "os.PathLike[str]"]] = None
) -> Result:
    """Runs every compensator of a scenario (in parallel, the GIL released).

    Args:
        scenario: a path, TOML text, or a dict of the scenario's tables (the format of
            ``docs/scenarios.md``).
        out: a folder to write what ``eccentric run --out`` writes (CSV traces, PNG
            plots, ``metrics.json``); nothing is written without it.

    Raises:
        ScenarioError: the scenario is invalid (with its line, column and field).
    """
    source, is_path, origin = _source(scenario)
    traces, metrics, stops = _eccentric.run(
        source, is_path, origin, None if out is None else os.fspath(out)
    )
    pd = _pandas()
    frames: Dict[str, Any] = {}
    for name, columns, arrays in traces:
        table = dict(zip(columns, arrays))
        frames[name] = pd.DataFrame(table, copy=False) if pd is not None else table
    return Result(
        traces=frames,
        metrics=json.loads(metrics),
        stop={name: None if s is None else Stop(*s) for name, s in stops},
    )


def check(scenario: ScenarioLike) -> None:
    """Validates a scenario without running it.

    Raises:
        ScenarioError: with ``path``, ``line``, ``column``, ``field`` and the message the
            CLI prints.
    """
    source, is_path, origin = _source(scenario)
    _eccentric.check(source, is_path, origin)


@dataclass(frozen=True)
class SweepPoint:
    """One point of a sweep's grid: picklable, so that it can be shipped to a worker.

    Attributes:
        index: the point's number in the whole grid (``sweep.csv``'s ``point``).
        parameters: each axis's path and value, in the order of the axes.
        seed: the noise seed (``sensor.seed``), if the sweep has seeds.
        base: the scenario text the point is made from; ``origin`` names it.
    """

    index: int
    parameters: Dict[str, Any]
    seed: Optional[int]
    base: str = field(repr=False)
    origin: str = "<string>"

    def run(self) -> List[Dict[str, Any]]:
        """Runs the point (every compensator) and returns its rows: one dict per run,
        with the columns and values of ``eccentric sweep``'s ``sweep.csv``."""
        return _eccentric.sweep_point_rows(
            self.base, self.origin, self.index, list(self.parameters.items()), self.seed
        )

    def scenario(self) -> str:
        """The point's scenario as TOML text: the base with the point's values (and
        seed) written in, the rest of the file as it was."""
        return _eccentric.sweep_point_text(
            self.base, list(self.parameters.items()), self.seed
        )


def sweep(
    scenario: ScenarioLike,
    set: Optional[Mapping[str, Union[str, Iterable[Any]]]] = None,
    *,
    seeds: Optional[int] = None,
    shard: Optional[Tuple[int, int]] = None,
) -> List[SweepPoint]:
    """The points of ``eccentric sweep``'s grid, each validated, in ``sweep.csv`` order.

    Args:
        scenario: a path, TOML text or a dict.
        set: ``{path: values}``, one axis each, in order (the first varies slowest).
            A path names a scenario field (``reference.amplitude``), a controller by its
            name (``controller.aec.gamma``). Values are an iterable of numbers, booleans
            or strings, or a string in the CLI's syntax (``"1,2,5"``, ``"5:40:5"``).
        seeds: repeat every point over this many noise seeds (``sensor.seed`` = the
            scenario's seed + 0, 1, …).
        shard: ``(k, n)``: only the k-th of n slices of the grid (1 ≤ k ≤ n), as
            ``--shard k/n``.

    Returns:
        The points; ``[row for p in points for row in p.run()]`` are the rows of
        ``sweep.csv`` (map ``SweepPoint.run`` with Dask or Ray to spread them).

    Raises:
        SweepError: a bad axis, seed count, shard, or point (named).
        ScenarioError: the scenario itself is invalid.
    """
    text, origin = _text(scenario)
    axes = [
        (path, values if isinstance(values, str) else list(values))
        for path, values in (set or {}).items()
    ]
    _header, paths, points = _eccentric.sweep_points(text, origin, axes, seeds, shard)
    return [
        SweepPoint(
            index=index,
            parameters=dict(zip(paths, values)),
            seed=seed,
            base=text,
            origin=origin,
        )
        for index, values, seed in points
    ]
