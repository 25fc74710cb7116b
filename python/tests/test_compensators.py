"""The compensators stepped from Python give the commands of the Rust closed loop: each
is replayed on the inputs a `eccentric.run` trace recorded (what the drive measured, the
reference) and must return the trace's commands and telemetry, bit for bit. And the
attributes are the core's telemetry."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest

import eccentric
from conftest import REPO, same_bits

STUB = Path(eccentric.__file__).with_name("_eccentric.pyi")


def trace_of(name: str, text: str | None = None):
    scenario = text if text is not None else REPO / "scenarios" / f"{name}.toml"
    result = eccentric.run(scenario)
    (trace,) = result.traces.values()
    return {k: np.asarray(v) for k, v in trace.items()}


def test_aec_replays_the_fig2_closed_loop_bit_for_bit():
    tr = trace_of("aec-simulation")
    aec = eccentric.Aec(inertia=0.0022, kv=0.088, k0=1.0, k1=5.0, gamma=5.0, sample_time=1e-3)
    amplitude, rate = 20.0, 1.5707963267948966  # the scenario's v_d = 20 cos(π t / 2)
    u, theta, z1 = [], [], []
    for t, x, v in zip(tr["t"], tr["position"], tr["velocity_measured"]):
        aec.mode = "compensator" if t >= 5.0 else "predictor"
        arg = rate * t + 0.0
        vd = 0.0 + amplitude * math.cos(arg)
        ad = -amplitude * rate * math.sin(arg)
        u.append(aec.update(vd, ad, x, v))
        theta.append(aec.theta_hat)
        z1.append(aec.z1_hat)
    assert same_bits(u, tr["u"])
    assert same_bits(theta, tr["theta_hat"])
    assert same_bits(z1, tr["disturbance_estimate"])
    # θ̂ has learnt ω² = 0.04 of d(x) = 0.1 cos(0.2 x + 3).
    assert abs(aec.theta_hat - 0.04) < 0.004


def test_aec_with_friction_feedforward_replays_the_rig_bit_for_bit():
    # Fig. 5 of the rig: encoder quantisation and a differentiated velocity, the AEC
    # plus the LuGre feedforward F̂ (eq. (42): u = u_AEC + F̂), a constant reference.
    tr = trace_of("aec-rig-fig5")
    aec = eccentric.Aec(inertia=0.0022, kv=0.088, k0=1.0, k1=5.0, gamma=2.0, sample_time=1e-3)
    ff = eccentric.FrictionFeedforward(
        sigma0=260.0, sigma1=0.6, sigma2=0.011, coulomb=0.38, sample_time=1e-3
    )
    u, f = [], []
    for t, x, v, vd in zip(tr["t"], tr["position"], tr["velocity_measured"], tr["reference"]):
        aec.mode = "compensator" if t >= 10.0 else "predictor"
        u.append(aec.update(vd, 0.0, x, v) + ff.update(vd, 0.0, x, v))
        f.append(ff.friction_feedforward)
    assert same_bits(u, tr["u"])
    assert same_bits(f, tr["friction_feedforward"])


def test_pi_replays_its_closed_loop_bit_for_bit():
    text = (REPO / "scenarios" / "aec-simulation.toml").read_text()
    head, _ = text.split("[[controller]]")
    text = head + '[[controller]]\nname = "pi"\ntype = "pi"\nkp = 0.11\nki = 0.88\noutput_limit = 0.3\n'
    tr = trace_of("pi", text)
    pi = eccentric.Pi(kp=0.11, ki=0.88, sample_time=1e-3, inertia=0.0022, output_limit=0.3)
    u = []
    for t, x, v in zip(tr["t"], tr["position"], tr["velocity_measured"]):
        arg = 1.5707963267948966 * t + 0.0
        u.append(pi.update(20.0 * math.cos(arg), -20.0 * 1.5707963267948966 * math.sin(arg), x, v))
    assert same_bits(u, tr["u"])
    assert pi.saturated in (0.0, 1.0)


K1_BAR = [-0.382, -0.146, -0.056, -0.021]


def test_repetitive_replays_its_angle_sampled_loop_bit_for_bit():
    text = (REPO / "scenarios" / "rep-fig2.toml").read_text()
    text = text.replace("rho = 1.0\nq = 11\nweight = { type = \"one\" }", f"k1_bar = {K1_BAR}\nk2 = [0.1, -0.05]")
    assert "k1_bar" in text
    tr = trace_of("rep", text)
    rep = eccentric.Repetitive(
        inertia=0.1, damping=1.0, input_gain=1.0, period_samples=36, k1_bar=K1_BAR, k2=[0.1, -0.05]
    )
    assert rep.trigger == ("angle", 2 * math.pi / 36)
    u, memory = [], []
    for x, v, r in zip(tr["position"], tr["velocity_measured"], tr["reference"]):
        u.append(rep.update(r, 0.0, x, v))
        memory.append(rep.memory)
    assert same_bits(u, tr["u"])
    assert same_bits(memory, tr["memory"])
    assert rep.samples == len(tr["u"]) and rep.faults == 0


def test_the_afc_forms_agree_and_cancel_a_sinusoid():
    # A first-order plant y = 2/(s + 2) [u − d], d = 0.5 cos(ω t) + 0.2 sin(ω t), sampled
    # exactly (ZOH for the held command, the disturbance integrated in closed form). The
    # gain is chosen so that g |P(jω)|² ≈ 2ω: much higher, and θ converges only as fast
    # as the regressor rotates (the component of θ − θ* across w_F decays at about
    # ω² / (g |P|²)).
    h, w = 1e-3, 3.0
    a = math.exp(-2.0 * h)
    forms = {f: eccentric.Afc(plant_num=[2.0], plant_den=[1.0, 2.0], gain=20.0, sample_time=h, form=f) for f in ("adaptive", "ltv")}
    commands = {}
    for form, afc in forms.items():
        y, u, out = 0.0, 0.0, []
        for k in range(6000):
            t = k * h
            u = afc.update(y, w * t, w)
            out.append(u)
            # Exact step of dy/dt = −2 y + 2 (u − d(t)) over [t, t+h] with u held.
            c, s = 0.5, 0.2
            def forced(tt):  # particular response to −2 d(t): amplitude/phase of 2/(s+2)
                g = 2.0 / complex(2.0, w)
                return -(g * complex(c, -s) * complex(math.cos(w * tt), math.sin(w * tt))).real
            y = a * (y - forced(t)) + forced(t + h) + (1 - a) * u
        commands[form] = np.array(out)
    assert np.max(np.abs(commands["adaptive"] - commands["ltv"])) < 1e-12
    afc = forms["adaptive"]
    assert abs(afc.theta_c - 0.5) < 1e-4 and abs(afc.theta_s - 0.2) < 1e-4
    assert abs(afc.adaptation_error) < 1e-5


def test_attributes_are_the_telemetry_and_reset_restarts():
    aec = eccentric.Aec(inertia=0.0022, kv=0.088, k0=1.0, k1=5.0, gamma=5.0, sample_time=1e-3,
                        theta_hat0=0.03, mode="compensator")
    first = [aec.update(20.0, 0.0, 0.0, 19.0 + 0.001 * k) for k in range(50)]
    names = [n for n, _, _ in aec.signals]
    assert names == ["disturbance_estimate", "theta_hat", "z2_hat", "v_hat", "s", "fault", "faults"]
    assert aec.telemetry() == {n: getattr(aec, n) for n in names}
    assert aec.z1_hat == aec.disturbance_estimate and aec.s == 1.0
    assert set(names + aec.fields) <= set(dir(aec))
    with pytest.raises(AttributeError, match="theta_hat"):
        aec.omega
    aec.reset()
    assert aec.mode == "compensator" and aec.theta_hat == 0.03
    assert [aec.update(20.0, 0.0, 0.0, 19.0 + 0.001 * k) for k in range(50)] == first
    aec.mode = "predictor"
    assert aec.update(20.0, 0.0, 0.0, 19.0) == pytest.approx(0.088 * 1.0, rel=0, abs=1e-15)


def stub_attributes():
    """The attributes each class of the stub declares (annotated names)."""
    tree = ast.parse(STUB.read_text())
    out = {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            out[node.name] = {
                n.target.id for n in node.body
                if isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name)
            }
    return out


@pytest.mark.parametrize(
    "make",
    [
        lambda: eccentric.Aec(inertia=0.0022, kv=0.088, k0=1.0, k1=5.0, gamma=5.0, sample_time=1e-3),
        lambda: eccentric.Pi(kp=0.1, ki=0.0, sample_time=1e-3),
        lambda: eccentric.FrictionFeedforward(sigma0=260.0, sigma1=0.6, sigma2=0.011, coulomb=0.38, sample_time=1e-3),
        lambda: eccentric.Repetitive(inertia=0.1, damping=1.0, input_gain=1.0, period_samples=36),
        lambda: eccentric.Afc(plant_num=[1.0], plant_den=[1.0, 1.0], gain=1.0, sample_time=1e-3),
        lambda: eccentric.Afc(plant_num=[1.0], plant_den=[1.0, 1.0], gain=1.0, sample_time=1e-3, form="ltv"),
        lambda: eccentric.Afc(plant_num=[1.0], plant_den=[1.0, 1.0], gain=1.0, sample_time=1e-3,
                              prefilter_num=[1.0], prefilter_den=[0.1, 1.0]),
        lambda: eccentric.LookupTable(table=[0.0, 1.0], inner=eccentric.Pi(kp=0.1, ki=1.0, sample_time=1e-3)),
        lambda: eccentric.HarmonicAfc(orders=[12, 18], inner=eccentric.Pi(kp=0.11, ki=0.88, sample_time=1e-3),
                                      inertia=0.0022, gain=1.0),
    ],
)
def test_the_stubs_declare_every_attribute(make):
    c = make()
    declared = stub_attributes()[type(c).__name__]
    attributes = {n for n, _, _ in c.signals} | set(c.fields)
    if type(c).__name__ == "HarmonicAfc":  # a_<k>, b_<k> by the orders configured
        assert {"a_12", "b_12", "a_18", "b_18"} <= attributes
        attributes -= {"a_12", "b_12", "a_18", "b_18"}
    if type(c).__name__ == "Afc":  # one class, both forms: the stub lists the union
        assert attributes <= declared
    else:
        assert attributes == declared
    assert isinstance(c, eccentric.Compensator)


# The table and the harmonic AFC against the Rust closed loop of
# crates/eccentric-sim/tests/python_reference.rs (its constants repeated here), which
# writes its traces when asked to.
J, H, SPEED, BAD_SAMPLE = 0.0022, 1e-3, 10.0, 700
COGGING = [(12, 0.02, 0.3), (18, 0.01, -1.1)]


@pytest.fixture(scope="module")
def rust_reference(tmp_path_factory):
    """The Rust loops' traces: runs the Rust test with ECCENTRIC_PYTHON_REFERENCE set."""
    import os
    import subprocess

    out = tmp_path_factory.mktemp("rust-reference")
    subprocess.run(
        ["cargo", "test", "-q", "--workspace", "--test", "python_reference"],
        cwd=REPO, check=True, env=dict(os.environ, ECCENTRIC_PYTHON_REFERENCE=str(out)),
    )
    from conftest import read_csv_columns

    return {name: read_csv_columns(out / f"{name}.csv") for name in ("pi", "lookup_table", "harmonic_afc")}


def pi_loop():
    return eccentric.Pi(kp=50 * J, ki=400 * J, sample_time=H, inertia=J)


def replay(c, tr, columns):
    """Steps `c` on the trace's measurements and references (the bad sample's reference
    as NaN, as the Rust loop fed it) and collects the command and the named telemetry."""
    got = {name: [] for name in ["u", *columns]}
    for k, (x, v, vd) in enumerate(zip(tr["position"], tr["velocity_measured"], tr["reference"])):
        got["u"].append(c.update(math.nan if k == BAD_SAMPLE else vd, 0.0, x, v))
        for name in columns:
            got[name].append(getattr(c, name))
        if k == BAD_SAMPLE:  # refused, and held, by the first layer that checks it
            pre = "afc_" if isinstance(c, eccentric.HarmonicAfc) else ""
            assert getattr(c, pre + "fault") == 1.0
            assert getattr(c, pre + "fault_kind") == "not_finite"
    return got


def same_bits_or_nan(a, b):
    """Bit for bit where finite; NaN where the other is NaN (the CSV writes every NaN
    as `NaN`, so its sign and payload do not survive the file)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    nan = np.isnan(a)
    return np.array_equal(nan, np.isnan(b)) and same_bits(a[~nan], b[~nan])


def test_lookup_table_replays_the_rust_loop_bit_for_bit(rust_reference):
    tr = rust_reference["lookup_table"]
    # −d at the entries' angles x_i = i·2π/N, each operation as the Rust test does it.
    angles = [i * (2 * math.pi) / 256 for i in range(256)]
    entries = [-sum(a * math.cos(k * x + p) for k, a, p in COGGING) for x in angles]
    table = eccentric.LookupTable(table=entries, inner=pi_loop(), interpolation="linear", lead=H / 2)
    assert table.fault_kind is None and table.faults == 0.0
    got = replay(table, tr, ["table_value", "table_bin", "integral", "faults"])
    for name in ["u", "table_value", "table_bin", "faults"]:
        assert same_bits(got[name], tr[name]), name
    assert table.faults == 1.0 and table.fault == 0.0 and table.fault_kind == "not_finite"


def test_harmonic_afc_replays_the_rust_loop_bit_for_bit(rust_reference):
    tr = rust_reference["harmonic_afc"]
    afc = eccentric.HarmonicAfc(orders=[12, 18], inner=pi_loop(), inertia=J, gain=8.0,
                                gain_per_radian=2.0, amplitude_limit=1.0)
    names = ["a_12", "b_12", "a_18", "b_18", "afc_feedforward", "afc_error", "afc_rate",
             "faults", "afc_faults"]
    got = replay(afc, tr, names)
    for name in ["u", *names]:
        assert same_bits_or_nan(got[name], tr[name]), name
    # The bad sample is refused by the AFC as a whole: no NaN reaches its error or its
    # coefficients, and its own record counts it.
    assert not np.isnan(tr["afc_error"]).any() and tr["afc_faults"][BAD_SAMPLE] == 1.0
    # a cos + b sin = A cos(kx + Φ): the estimates head for (A cos Φ, −A sin Φ).
    assert abs(afc.a_12 - 0.02 * math.cos(0.3)) < 0.2 * 0.02
    assert abs(afc.b_12 + 0.02 * math.sin(0.3)) < 0.2 * 0.02
    # The PI alone leaves more ripple (the same loop, also from Rust).
    late = slice(1000, None)
    rms = lambda e: float(np.sqrt(np.mean(np.square(e[late]))))
    assert rms(tr["error"]) < 0.5 * rms(rust_reference["pi"]["error"])


def test_wrappers_take_a_copy_of_their_inner_loop():
    pi = pi_loop()
    pi.update(10.0, 0.0, 0.0, 9.0)
    table = eccentric.LookupTable(table=[0.0, 0.0], inner=pi)
    assert table.integral == pi.integral != 0.0
    table.update(10.0, 0.0, 0.1, 9.0)
    assert table.integral != pi.integral  # the copy moved, the original did not
    table.reset()
    assert table.integral == pi.integral


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: eccentric.LookupTable(table=[], inner=pi_loop()), "table"),
        (lambda: eccentric.LookupTable(table=[0.0, math.nan], inner=pi_loop()), "table"),
        (lambda: eccentric.LookupTable(table=[0.0], inner=pi_loop(), period=0.0), "period"),
        (lambda: eccentric.LookupTable(table=[0.0], inner=pi_loop(), lead=-1.0), "lead"),
        (lambda: eccentric.LookupTable(table=[0.0], inner=pi_loop(), interpolation="cubic"), "interpolation"),
        (lambda: eccentric.HarmonicAfc(orders=[], inner=pi_loop(), inertia=J, gain=1.0), "orders"),
        (lambda: eccentric.HarmonicAfc(orders=[12, 12], inner=pi_loop(), inertia=J, gain=1.0), "orders"),
        (lambda: eccentric.HarmonicAfc(orders=[12], inner=pi_loop(), inertia=-J, gain=1.0), "inertia"),
        (lambda: eccentric.HarmonicAfc(orders=[12], inner=pi_loop(), inertia=J, gain=0.0), "gain"),
        # gain × orders above kp/J = 50 s⁻¹: the loop of rotor, PI and AFC is unstable.
        (lambda: eccentric.HarmonicAfc(orders=[12, 18], inner=pi_loop(), inertia=J, gain=30.0), "gain"),
        (lambda: eccentric.HarmonicAfc(orders=[12], inner=pi_loop(), inertia=J, gain=1.0, velocity="x"), "velocity"),
        (lambda: eccentric.HarmonicAfc(orders=[12], inner=eccentric.Aec(inertia=J, kv=0.088, k0=1.0, k1=5.0, gamma=5.0, sample_time=H), inertia=J, gain=1.0), "inner"),
    ],
)
def test_incumbent_parameters_are_refused_by_name(make, field):
    with pytest.raises(ValueError) as e:
        make()
    assert isinstance(e.value, eccentric.ConfigError) and e.value.field == field


def test_every_compensator_reads_its_fault_record():
    cases = [
        (eccentric.Aec(inertia=J, kv=0.088, k0=1.0, k1=5.0, gamma=5.0, sample_time=H), (10.0, 0.0, 0.0)),
        (pi_loop(), (10.0, 0.0, 0.0)),
        (eccentric.FrictionFeedforward(sigma0=260.0, sigma1=0.6, sigma2=0.011, coulomb=0.38, sample_time=H), (10.0, 0.0, 0.0)),
        (eccentric.LookupTable(table=[0.0], inner=pi_loop()), (10.0, 0.0, 0.0)),
        (eccentric.HarmonicAfc(orders=[12], inner=pi_loop(), inertia=J, gain=1.0), (10.0, 0.0, 0.0)),
    ]
    for c, (vd, ad, x) in cases:
        # The feedforward checks its reference (it reads nothing else) and names its
        # record apart from the compensator's it is added to; so do the table and the
        # harmonic AFC, which check the angle and speed they read before their PI runs.
        ff = isinstance(c, eccentric.FrictionFeedforward)
        wrapper = isinstance(c, (eccentric.LookupTable, eccentric.HarmonicAfc))
        pre = {
            eccentric.FrictionFeedforward: "feedforward_",
            eccentric.LookupTable: "table_",
            eccentric.HarmonicAfc: "afc_",
        }.get(type(c), "")
        record = lambda: tuple(getattr(c, pre + n) for n in ("faults", "fault", "fault_kind"))
        assert record() == (0.0, 0.0, None), type(c).__name__
        good = c.update(vd, ad, x, 10.0)
        if ff:
            held = c.update(math.nan, ad, x, 10.0)
        else:
            held = c.update(vd, ad, x, math.inf)
        assert not wrapper or c.faults == 0.0  # refused before the PI saw it
        assert record() == (1.0, 1.0, "not_finite"), type(c).__name__
        assert held == good, type(c).__name__  # the last good command, held
        assert pre + "fault_kind" in c.fields and math.isfinite(c.update(vd, ad, x, 10.0))
        assert record()[:2] == (1.0, 0.0)
    afc = eccentric.Afc(plant_num=[1.0], plant_den=[1.0, 1.0], gain=1.0, sample_time=H)
    afc.update(math.nan, 0.0, 1.0)
    assert (afc.faults, afc.fault_kind) == (1.0, "not_finite")
