"""eccentric — rejection of position-dependent periodic disturbances, from Python.

* :func:`run` runs a scenario (a file, TOML text or a dict) and returns its traces and
  metrics, exactly those ``eccentric run`` writes;
* :func:`check` validates one, raising :class:`ScenarioError`;
* :func:`sweep` returns the points of a parameter grid (``eccentric sweep``'s), to run
  here or map over a cluster (Dask, Ray): each :class:`SweepPoint` runs itself and
  returns the rows of ``sweep.csv``;
* :func:`identify` finds a drive log's position-periodic disturbance (orders,
  amplitudes, phases with intervals), ``identify.json`` as ``eccentric identify``
  writes it;
* :class:`Aec`, :class:`Pi`, :class:`Afc`, :class:`Repetitive`,
  :class:`FrictionFeedforward`, :class:`LookupTable` and :class:`HarmonicAfc` are the
  firmware compensators, stepped one sample at a time from a Python control loop.

Units are SI throughout: seconds, radians, rad/s, N m, kg m².
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, Dict, Iterable, List, Literal, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _eccentric
from ._eccentric import (
    Aec,
    Afc,
    Compensator,
    FrictionFeedforward,
    HarmonicAfc,
    LookupTable,
    OutputCompensator,
    Pi,
    Repetitive,
    VelocityCompensator,
)
from ._errors import ConfigError, IdentifyError, ScenarioError, SweepError

__version__: str = _eccentric.__version__

__all__ = [
    "Aec",
    "Afc",
    "Compensator",
    "ConfigError",
    "FrictionFeedforward",
    "HarmonicAfc",
    "IdentifyError",
    "LookupTable",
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
    "identify",
    "run",
    "sweep",
]

#: What a scenario may be given as: a path, TOML text, or a dict of its tables.
ScenarioLike = Union[str, "os.PathLike[str]", Mapping[str, Any]]


def _source(scenario: ScenarioLike) -> Tuple[str, bool, str]:
    """``(text_or_path, is_path, origin)`` of a scenario argument.

    A ``str`` without a newline that names an existing file is a path (so a folder
    named ``gamma=5`` is no trap); any other ``str`` is TOML text if it contains a
    newline or ``=``, else a path.
    """
    if isinstance(scenario, Mapping):
        return _eccentric.toml_from_dict(dict(scenario)), False, "<dict>"
    if isinstance(scenario, os.PathLike):
        return os.fspath(scenario), True, os.fspath(scenario)
    if isinstance(scenario, str):
        if "\n" not in scenario and os.path.isfile(scenario):
            return scenario, True, scenario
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
    scenario: ScenarioLike,
    *,
    out: Optional[Union[str, "os.PathLike[str]"]] = None,
    figure: Literal["png", "none"] = "png",
) -> Result:
    """Runs every compensator of a scenario (in parallel, the GIL released).

    Args:
        scenario: a path, TOML text, or a dict of the scenario's tables (the format of
            ``docs/scenarios.md``).
        out: a folder to write what ``eccentric run --out`` writes (CSV traces, PNG
            plots, ``metrics.json``); nothing is written without it.
        figure: ``"png"`` (the default) or ``"none"``: with ``out``, whether the PNG
            plots are drawn, as ``eccentric run --figure``.

    Raises:
        ScenarioError: the scenario is invalid (with its line, column and field).
        ValueError: ``figure`` is neither ``"png"`` nor ``"none"``.
    """
    source, is_path, origin = _source(scenario)
    traces, metrics, stops = _eccentric.run(
        source, is_path, origin, None if out is None else os.fspath(out), figure
    )
    pd = _pandas()
    frames: Dict[str, Any] = {}
    for name, columns, buffers in traces:
        table = {c: np.frombuffer(b, dtype=np.float64) for c, b in zip(columns, buffers)}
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


PathLike = Union[str, "os.PathLike[str]"]


def identify(
    log: Union[PathLike, Any],
    *,
    position: str,
    torque: str,
    velocity: Optional[str] = None,
    time: Optional[str] = None,
    sample_time: Optional[float] = None,
    torque_constant: float = 1.0,
    unit: str = "unit of the torque column",
    inertia: Optional[float] = None,
    counts_per_rev: Optional[float] = None,
    orders: Optional[Sequence[int]] = None,
    max_order: int = 60,
    alpha: float = 0.01,
    where: Union[None, Mapping[str, Any], Sequence[str]] = None,
    compare: Optional[str] = None,
    from_: Optional[float] = None,
    to: Optional[float] = None,
    skip_bad_rows: bool = False,
    aec: bool = True,
    bins: int = 3600,
    export: Sequence[str] = (),
    reference: Optional[PathLike] = None,
    out: Optional[PathLike] = None,
) -> Dict[str, Any]:
    """Identifies the position-periodic disturbance in a drive's log, as
    ``eccentric identify`` does (``docs/identify.md``): the same options (its flags, as
    keywords) and the same result, the content of ``identify.json``.

    Args:
        log: a CSV file with a header row, or a pandas DataFrame (or a dict of columns),
            which is written to a temporary CSV file and read as the CLI reads files.
        position: column of the shaft angle (rad, unwrapped or wrapped; counts with
            ``counts_per_rev``).
        torque: column of the torque or current the speed loop commanded.
        velocity: column of the velocity (rad/s); default: the position differentiated.
        time: column of the time (s); or give ``sample_time`` (s) instead.
        torque_constant: multiplies the torque column (N m per A, say); ``unit`` labels
            the result.
        inertia: J (torque unit · s²/rad); default: estimated from the log.
        counts_per_rev: encoder counts per revolution, when the position is in counts.
        orders: fit these orders instead of choosing them among ``1 … max_order`` at
            family-wise error rate ``alpha``.
        where: keep only rows where ``column == value``: a dict, or ``"COLUMN=VALUE"``
            strings (``--where``).
        compare: compare the parts of the log by the values of this column.
        from_, to: the first and last time kept (s) (``--from``, ``--to``).
        skip_bad_rows: drop rows with NaN or infinite values instead of refusing the log.
        aec: run the AEC observer diagnostic (``--no-aec`` is ``aec=False``).
        bins, export: rows of ``table.csv`` and the exports (``"odrive"``, ``"moteus"``,
            ``"c"``, ``"scenario"``), written only with ``out``.
        reference: an earlier ``identify.json`` to set the harmonics beside, order by
            order (the result's ``reference``; ``--reference``).
        out: a folder to write everything ``eccentric identify --out`` writes; nothing
            is written without it.

    Returns:
        ``identify.json`` as a dict: ``harmonics`` (order, amplitude, phase, their
        intervals and p-value, largest first) of ``d(x) = Σ A_k cos(k x + Φ_k)``, the
        friction and inertia estimates, ``selection``, ``aec``, ``rows``, ``warnings``…

    Raises:
        IdentifyError: the log cannot be read or does not support the fit (with
            ``path``, ``line``, ``column``).
        ConfigError: an option is invalid (``field`` names the keyword).
    """
    conditions: List[str]
    if where is None:
        conditions = []
    elif isinstance(where, Mapping):
        conditions = [f"{k}={v}" for k, v in where.items()]
    else:
        conditions = list(where)
    options = dict(
        position=position,
        torque=torque,
        velocity=velocity,
        time=time,
        sample_time=sample_time,
        torque_constant=torque_constant,
        unit=unit,
        inertia=inertia,
        counts_per_rev=counts_per_rev,
        orders=None if orders is None else [int(k) for k in orders],
        max_order=max_order,
        alpha=alpha,
        conditions=conditions,
        compare=compare,
        from_=from_,
        to=to,
        skip_bad_rows=skip_bad_rows,
        aec=aec,
        bins=bins,
        export=list(export),
        reference=None if reference is None else os.fspath(reference),
        out=None if out is None else os.fspath(out),
    )
    if isinstance(log, (str, os.PathLike)):
        return json.loads(_eccentric.identify(os.fspath(log), **options))
    import tempfile

    with tempfile.TemporaryDirectory(prefix="eccentric-identify-") as tmp:
        path = os.path.join(tmp, "log.csv")
        _write_columns(log, path)
        return json.loads(
            _eccentric.identify(path, source="<DataFrame>", **options)
        )


def _write_columns(log: Any, path: str) -> None:
    """Writes a DataFrame or a dict of columns as a CSV file with a header row; floats
    in their shortest round-trip form (``repr``), so the file holds the values' bits."""
    import csv

    if hasattr(log, "to_csv") and hasattr(log, "columns"):
        names = [str(c) for c in log.columns]
        columns = [log[c].tolist() for c in log.columns]
    elif isinstance(log, Mapping):
        names = [str(c) for c in log]
        columns = [list(v) for v in log.values()]
    else:
        raise TypeError(
            f"a log is a path, a pandas DataFrame or a dict of columns, not {type(log).__name__}"
        )
    lengths = {len(c) for c in columns}
    if len(lengths) > 1:
        raise ValueError(f"the log's columns differ in length: {sorted(lengths)}")
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(names)
        for row in zip(*columns):
            w.writerow([repr(v) if isinstance(v, float) else v for v in row])
