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
    assert names == ["disturbance_estimate", "theta_hat", "z2_hat", "v_hat", "s"]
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
    ],
)
def test_the_stubs_declare_every_attribute(make):
    c = make()
    declared = stub_attributes()[type(c).__name__]
    attributes = {n for n, _, _ in c.signals} | set(c.fields)
    if type(c).__name__ == "Afc":  # one class, both forms: the stub lists the union
        assert attributes <= declared
    else:
        assert attributes == declared
    assert isinstance(c, eccentric.Compensator)
