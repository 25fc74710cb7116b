"""Shared helpers: the repository, the `eccentric` binary, CSV files read bit-exactly."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path
from typing import Dict, List

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "examples" / "python"))


def _binary() -> Path:
    """The CLI to compare with: $ECCENTRIC_BIN, else the repository's release build
    (built here if it is missing)."""
    given = os.environ.get("ECCENTRIC_BIN")
    if given:
        return Path(given)
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    exe = target / "release" / "eccentric"
    if not exe.exists():
        subprocess.run(
            ["cargo", "build", "--release", "-p", "eccentric-cli"], cwd=REPO, check=True
        )
    return exe


@pytest.fixture(scope="session")
def cli():
    """Runs the CLI from the repository's root; returns the completed process."""
    exe = _binary()

    def call(*args: str, check: bool = True) -> subprocess.CompletedProcess:
        p = subprocess.run(
            [str(exe), *args], cwd=REPO, capture_output=True, text=True
        )
        if check and p.returncode != 0:
            raise AssertionError(f"eccentric {' '.join(args)}: {p.stderr}")
        return p

    return call


@pytest.fixture()
def in_repo(monkeypatch):
    """Run the test from the repository's root (so relative paths match the CLI's)."""
    monkeypatch.chdir(REPO)
    return REPO


def read_csv_columns(path: Path) -> Dict[str, np.ndarray]:
    """A trace CSV as float64 columns (Python's float() reads the shortest round-trip
    form exactly, so the arrays are the run's bits)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    return {
        name: np.array([float(r[i]) for r in body], dtype=np.float64)
        for i, name in enumerate(header)
    }


def read_csv_rows(path: Path) -> List[Dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def same_bits(a, b) -> bool:
    a = np.ascontiguousarray(np.asarray(a, dtype=np.float64))
    b = np.ascontiguousarray(np.asarray(b, dtype=np.float64))
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


def short_fig2() -> str:
    """The Fig. 2 scenario shortened to 0.5 s (windows inside it), as TOML text."""
    return (
        (REPO / "scenarios" / "aec-simulation.toml")
        .read_text()
        .replace("duration = 10.0", "duration = 0.5")
        .replace("start = 4.0, end = 5.0", "start = 0.1, end = 0.2")
        .replace("start = 9.0, end = 10.0", "start = 0.4, end = 0.5")
    )
