"""`eccentric.identify` gives what `eccentric identify` writes to identify.json, on the
real ODRI log (a 3 s window of it, to keep the test short), from the file and from a
DataFrame; bad options and logs raise the errors the CLI reports."""

from __future__ import annotations

import json

import pytest

import eccentric
from conftest import REPO

LOG = REPO / "data" / "odri-cogging" / "speed_test1.csv"
FLAGS = [
    "--position", "Position", "--velocity", "Velocity", "--torque", "Iq", "--time", "Time",
    "--unit", "A", "--where", "Function Activated=0", "--compare", "Function Activated",
    "--max-order", "80", "--from", "2", "--to", "8",
]
KEYWORDS = dict(
    position="Position", velocity="Velocity", torque="Iq", time="Time", unit="A",
    where={"Function Activated": 0}, compare="Function Activated", max_order=80,
    from_=2.0, to=8.0,
)


@pytest.fixture(scope="module")
def cli_json(cli, tmp_path_factory):
    out = tmp_path_factory.mktemp("identify")
    cli("identify", str(LOG), *FLAGS, "--out", str(out), "-q")
    return json.loads((out / "identify.json").read_text())


def test_identify_equals_the_cli_json(cli_json):
    got = eccentric.identify(LOG, **KEYWORDS)
    assert got == cli_json
    # Not an empty agreement: the window has the orders the README's run finds.
    orders = [h["order"] for h in got["harmonics"]]
    assert 72 in orders and got["rows"]["selected"] > 1000
    assert [p["value"] for p in got["comparison"]["parts"]] == ["0"]  # the --where kept


def test_identify_of_a_dataframe_equals_the_file(cli_json):
    pd = pytest.importorskip("pandas")
    frame = pd.read_csv(LOG, skipinitialspace=True)
    got = eccentric.identify(frame, **KEYWORDS)
    assert got["source"] == "<DataFrame>"
    expected = dict(cli_json, source="<DataFrame>")
    assert got == expected


def test_identify_writes_the_cli_files_only_with_out(tmp_path, cli_json):
    got = eccentric.identify(LOG, **KEYWORDS, export=["odrive", "scenario"], bins=360,
                             out=tmp_path / "id")
    assert got == cli_json
    written = sorted(p.name for p in (tmp_path / "id").iterdir())
    assert {"identify.json", "table.csv", "odrive-cogging-map.json", "disturbance.toml",
            "report.md"} <= set(written)
    assert json.loads((tmp_path / "id" / "identify.json").read_text()) == cli_json
    assert len((tmp_path / "id" / "table.csv").read_text().splitlines()) == 361


def test_a_reference_is_set_beside_as_the_cli_does(tmp_path, cli, cli_json):
    # The window against the CLI's identification of itself: every order in both, ratio 1.
    ref = tmp_path / "ref.json"
    ref.write_text(json.dumps(cli_json))
    got = eccentric.identify(LOG, **KEYWORDS, reference=ref)
    out = tmp_path / "cli"
    cli("identify", str(LOG), *FLAGS, "--reference", str(ref), "--out", str(out), "-q")
    assert got == json.loads((out / "identify.json").read_text())
    orders = got["reference"]["orders"]
    assert [o["order"] for o in orders] == [h["order"] for h in cli_json["harmonics"]]
    assert all(o["ratio"] == 1.0 and o["phase_difference"] == 0.0 for o in orders)
    bad = tmp_path / "bad.json"
    bad.write_text("[]")
    with pytest.raises(eccentric.ConfigError) as e:
        eccentric.identify(LOG, **KEYWORDS, reference=bad)
    assert e.value.field == "reference" and "`harmonics`" in str(e.value)


def test_bad_options_name_the_keyword(cli):
    with pytest.raises(eccentric.ConfigError) as e:
        eccentric.identify(LOG, position="Position", torque="Iq", time="Time", sample_time=1e-3)
    assert e.value.field == "sample_time"
    p = cli("identify", str(LOG), "--position", "Position", "--torque", "Iq", "--time", "Time",
            "--sample-time", "0.001", "--out", "/tmp/unused-identify", check=False)
    assert p.returncode == 2 and str(e.value) in p.stderr
    with pytest.raises(eccentric.ConfigError) as e:
        eccentric.identify(LOG, position="Position", torque="Iq", time="Time", bins=1)
    assert e.value.field == "bins"
    with pytest.raises(eccentric.ConfigError) as e:
        eccentric.identify(LOG, position="Position", torque="Iq", time="Time", export=["excel"])
    assert e.value.field == "export"


def test_bad_logs_raise_identify_error_with_the_place(tmp_path, cli):
    bad = tmp_path / "bad.csv"
    bad.write_text("Time,Position,Iq\n0.0,0.0,0.1\n0.001,zero,0.1\n")
    with pytest.raises(eccentric.IdentifyError) as e:
        eccentric.identify(bad, position="Position", torque="Iq", time="Time")
    assert (e.value.path, e.value.line) == (str(bad), 3) and e.value.column is not None
    p = cli("identify", str(bad), "--position", "Position", "--torque", "Iq", "--time", "Time",
            "--out", str(tmp_path / "o"), check=False)
    assert p.returncode == 2 and str(e.value) in p.stderr
    with pytest.raises(eccentric.IdentifyError, match="Torque"):
        eccentric.identify(LOG, position="Position", torque="Torque", time="Time")
    assert isinstance(e.value, ValueError)
