"""The AEC Fig. 2 loop and the AFC Fig. 11 loop, written as a python-control user would.

This is the *other side* of the comparison in docs/performance.md ("python-control
side by side"): the same two sampled-data loops that `eccentric run` simulates for
scenarios/aec-simulation.toml and scenarios/afc-fig11.toml, with python-control, SciPy
and NumPy. Parameters are read from the same TOML files; nothing is typed in.

Why a hand-written sampled-data loop and not `control.interconnect` +
`control.input_output_response`: both compensators are *sampled* (every 1 ms, command
held), and python-control cannot connect a continuous-time plant to a discrete-time
compensator (`interconnect` raises "Systems have incompatible timebases"; the bench
checks this). A continuous-time stand-in for the compensator is a different system
whose θ̂(10 s) differs from the sampled loop's in the third digit, so it cannot be
compared at matched accuracy. What a python-control user does for a sampled
compensator is this loop: at each sample the compensator's update (a plain function,
as the discrete `nlsys` update function would be), then `scipy.integrate.solve_ivp`
over the sample interval with the command held. python-control supplies the LTI
machinery of the AFC: the plant as `control.ss`, its zero-order-hold and
first-order-hold equivalents by `control.c2d`.

The compensators are the same discrete algorithms as `crates/eccentric/src/aec.rs` and
`afc.rs` (one RK4 step of the observer (27)–(30) with the velocity interpolated
linearly; the exact-step augmented-error update with the ZOH model read before the
update and the FOH regressor model), so the two tools compute the same thing and the
only difference in their results is the plant integration's error.

Run as a program, it is the whole process the bench times on the Python side:

    python loops.py aec SCENARIO --trace OUT.csv [--method DOP853 --rtol 1e-9 --atol 1e-12]
"""

from __future__ import annotations

import argparse
import math
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import control
import numpy as np
from scipy.integrate import solve_ivp


class ScenarioUnsupported(ValueError):
    """A scenario field this bench does not implement (named, never silently ignored)."""


def _get(table: dict, key: str, where: str):
    if key not in table:
        raise ScenarioUnsupported(f"{where}.{key}: missing")
    return table[key]


def _only(table: dict, allowed: set[str], where: str) -> None:
    extra = set(table) - allowed
    if extra:
        raise ScenarioUnsupported(f"{where}: field(s) {sorted(extra)} not supported by the bench")


@dataclass(frozen=True)
class Integration:
    """How `solve_ivp` integrates the plant over each sample interval."""

    method: str = "DOP853"
    rtol: float = 1e-9
    atol: float = 1e-12

    def label(self) -> str:
        return f"{self.method} rtol {self.rtol:g} atol {self.atol:g}"


def _simulation(doc: dict) -> tuple[float, float, int]:
    s = _get(doc, "simulation", "")
    duration, h = float(_get(s, "duration", "simulation")), float(_get(s, "sample_time", "simulation"))
    return duration, h, round(duration / h)


def _harmonics(dist: dict) -> list[tuple[int, float, float]]:
    out = []
    for i, hm in enumerate(_get(dist, "harmonics", "disturbance")):
        _only(hm, {"amplitude", "phase", "order"}, f"disturbance.harmonics[{i}]")
        out.append((int(hm.get("order", i + 1)), float(hm["amplitude"]), float(hm.get("phase", 0.0))))
    return out


# --------------------------------------------------------------------------------------
# AEC, Fig. 2: rigid rotor J dv/dt = u + Λ cos(ω x + Φ), sinusoidal reference


@dataclass(frozen=True)
class AecScenario:
    duration: float
    h: float
    steps: int
    inertia: float
    x0: float
    v0: float
    omega: float
    harmonics: list[tuple[int, float, float]]
    ref: tuple[float, float, float, float]  # offset, amplitude, rate, phase
    kv: float
    k0: float
    k1: float
    gamma: float
    substeps: int
    compensate_after: float
    theta0: float
    z10: float
    z20: float


def read_aec(path: Path) -> AecScenario:
    doc = tomllib.loads(path.read_text())
    duration, h, steps = _simulation(doc)
    # As for the AFC: the Python loop integrates the plant by its own `Integration`, and
    # eccentric's integrator setting (RK4 or the shipped Dormand–Prince) does not enter it.
    if doc["simulation"].get("integrator", "rk4") not in ("rk4", "dopri5"):
        raise ScenarioUnsupported("simulation.integrator: the bench reads `rk4` or `dopri5`")
    plant = _get(doc, "plant", "")
    _only(plant, {"type", "inertia", "initial_position", "initial_velocity"}, "plant")
    if plant["type"] != "rigid":
        raise ScenarioUnsupported("plant.type: the AEC bench needs `rigid`")
    dist = _get(doc, "disturbance", "")
    _only(dist, {"frequency", "harmonics", "domain"}, "disturbance")
    if dist.get("domain", "position") != "position":
        raise ScenarioUnsupported("disturbance.domain: the AEC bench needs `position`")
    ref = _get(doc, "reference", "")
    _only(ref, {"type", "offset", "amplitude", "rate", "phase"}, "reference")
    if ref["type"] != "sinusoid":
        raise ScenarioUnsupported("reference.type: the AEC bench needs `sinusoid`")
    offset, amp, rate, phase = (float(ref.get(k, 0.0)) for k in ("offset", "amplitude", "rate", "phase"))
    if "sensor" in doc:
        raise ScenarioUnsupported("sensor: the bench measures exactly (no [sensor] section)")
    ctrls = _get(doc, "controller", "")
    if len(ctrls) != 1 or ctrls[0].get("type") != "aec":
        raise ScenarioUnsupported("controller: the AEC bench needs exactly one `aec` controller")
    c = ctrls[0]
    # (no `inertia`: the AEC uses the plant's, as the scenario parser does without one)
    _only(c, {"name", "type", "kv", "k0", "k1", "gamma", "substeps", "compensate_after",
              "theta_hat0", "z1_hat0", "z2_hat0"}, "controller[0]")
    inertia = float(plant["inertia"])
    return AecScenario(
        duration, h, steps, inertia,
        x0=float(plant.get("initial_position", 0.0)),
        # the scenario's default: the plant starts at the reference
        v0=float(plant.get("initial_velocity", offset + amp * math.cos(phase))),
        omega=float(_get(dist, "frequency", "disturbance")),
        harmonics=_harmonics(dist),
        ref=(offset, amp, rate, phase),
        kv=float(c["kv"]), k0=float(c["k0"]), k1=float(c["k1"]), gamma=float(c["gamma"]),
        substeps=int(c.get("substeps", 1)),
        compensate_after=float(c.get("compensate_after", 0.0)),
        theta0=float(c.get("theta_hat0", 0.0)), z10=float(c.get("z1_hat0", 0.0)),
        z20=float(c.get("z2_hat0", 0.0)),
    )


class Aec:
    """The sampled AEC of Canudas de Wit & Praly, eqs. (25)–(30), as aec.rs discretises it:
    at each sample, `substeps` RK4 steps of the observer over the last interval with the
    held command and the velocity and reference interpolated linearly, then eq. (26)."""

    def __init__(self, sc: AecScenario):
        self.J, self.kv, self.k0, self.k1, self.gamma = sc.inertia, sc.kv, sc.k0, sc.k1, sc.gamma
        self.c = sc.inertia * sc.gamma / 2.0
        self.m = sc.substeps
        self.dt = sc.h / sc.substeps
        self.vh, self.z1, self.z2, self.phi = 0.0, sc.z10, sc.z20, 0.0
        self.theta = sc.theta0
        self.primed = False
        self.last_v = self.last_vd = self.last_u = self.last_s = 0.0

    def _field(self, vh, z1, z2, phi, v, u, vd, s):
        J, k0, k1, g = self.J, self.k0, self.k1, self.gamma
        theta = phi + self.c * v * v * z2
        return (
            (u + z1 - k0 * (vh - v)) / J,
            v * theta * z2 - k1 * (vh - v) - s * k1 * (vd - v),
            -v * z1,
            -g * v * (z2 * (z1 + u) - 0.5 * J * v * v * z1),
        )

    def update(self, v: float, vd: float, ad: float, s: float) -> float:
        if self.primed:
            v0, vd0, u, sl = self.last_v, self.last_vd, self.last_u, self.last_s
            q = (self.vh, self.z1, self.z2, self.phi)
            dt, m = self.dt, self.m
            f = self._field
            for j in range(m):
                f0 = j / m
                fm, f1 = f0 + 0.5 / m, f0 + 1.0 / m
                va, vm, vb = v0 + (v - v0) * f0, v0 + (v - v0) * fm, v0 + (v - v0) * f1
                ra, rm, rb = vd0 + (vd - vd0) * f0, vd0 + (vd - vd0) * fm, vd0 + (vd - vd0) * f1
                k1 = f(*q, va, u, ra, sl)
                k2 = f(*(a + 0.5 * dt * b for a, b in zip(q, k1)), vm, u, rm, sl)
                k3 = f(*(a + 0.5 * dt * b for a, b in zip(q, k2)), vm, u, rm, sl)
                k4 = f(*(a + dt * b for a, b in zip(q, k3)), vb, u, rb, sl)
                q = tuple(a + dt / 6.0 * (b + 2.0 * c + 2.0 * d + e)
                          for a, b, c, d, e in zip(q, k1, k2, k3, k4))
            self.vh, self.z1, self.z2, self.phi = q
        else:
            self.vh = v
            self.phi = self.theta - self.c * v * v * self.z2
            self.primed = True
        self.theta = self.phi + self.c * v * v * self.z2
        u = self.J * ad - self.kv * (v - vd) - s * self.z1
        self.last_v, self.last_vd, self.last_u, self.last_s = v, vd, u, s
        return u


AEC_COLUMNS = ["t", "position", "velocity", "reference", "error", "u", "disturbance",
               "velocity_measured", "disturbance_estimate", "theta_hat", "z2_hat", "v_hat", "s"]


def simulate_aec(sc: AecScenario, how: Integration) -> np.ndarray:
    """The sampled-data loop: sample, update the AEC, hold its command over the interval
    while `solve_ivp` integrates the rotor. One row per sample, columns AEC_COLUMNS."""
    J, omega, harm = sc.inertia, sc.omega, sc.harmonics
    off, amp, rate, ph = sc.ref

    def disturbance(x):
        return sum(a * math.cos(n * omega * x + p) for n, a, p in harm)

    def rotor(t, y, u):
        return [y[1], (u + disturbance(y[0])) / J]

    aec = Aec(sc)
    out = np.empty((sc.steps + 1, len(AEC_COLUMNS)))
    y = np.array([sc.x0, sc.v0])
    for k in range(sc.steps + 1):
        t = k * sc.h
        arg = rate * t + ph
        vd, ad = off + amp * math.cos(arg), -amp * rate * math.sin(arg)
        s = 1.0 if t >= sc.compensate_after else 0.0
        x, v = float(y[0]), float(y[1])
        u = aec.update(v, vd, ad, s)
        out[k] = (t, x, v, vd, vd - v, u, disturbance(x), v, aec.z1, aec.theta, aec.z2, aec.vh, s)
        if k == sc.steps:
            break
        sol = solve_ivp(rotor, (t, (k + 1) * sc.h), y, method=how.method, rtol=how.rtol,
                        atol=how.atol, args=(u,))
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed at t = {t}: {sol.message}")
        y = sol.y[:, -1]
    return out


def aec_metrics(trace: np.ndarray) -> dict[str, float]:
    """θ̂ at the last sample and the RMS of the tracking error over the whole run."""
    e = trace[:, AEC_COLUMNS.index("error")]
    return {"theta_hat_final": float(trace[-1, AEC_COLUMNS.index("theta_hat")]),
            "rms_error": float(np.sqrt(np.mean(e * e)))}


# --------------------------------------------------------------------------------------
# AFC, Fig. 11: two-mass-spring-damper, augmented error, g = 100


@dataclass(frozen=True)
class AfcScenario:
    duration: float
    h: float
    steps: int
    a: np.ndarray
    b: np.ndarray  # columns [u, d]
    c: np.ndarray
    d: np.ndarray
    profile: tuple[float, float, float, float]  # offset, amplitude, rate, phase of ω_d(t)
    harmonics: list[tuple[int, float, float]]
    gain: float
    algorithm: str
    lead: float
    theta0: tuple[float, float]
    window: tuple[float, float]


def two_mass(plant: dict) -> control.StateSpace:
    """The two-mass-spring-damper of the AFC paper's Fig. 8, inputs [u, d], y = ẍ2."""
    _only(plant, {"type", "m1", "m2", "k1", "k2", "c1", "c2", "control", "output"}, "plant")
    if plant.get("type") != "two_mass":
        raise ScenarioUnsupported("plant.type: the AFC bench needs `two_mass`")
    if plant.get("output") != "acceleration":
        raise ScenarioUnsupported("plant.output: the AFC bench needs `acceleration`")
    m1, m2, k1, k2, c1, c2 = (float(plant[k]) for k in ("m1", "m2", "k1", "k2", "c1", "c2"))
    a = np.array([
        [0.0, 1.0, 0.0, 0.0],
        [-(k1 + k2) / m1, -(c1 + c2) / m1, k2 / m1, c2 / m1],
        [0.0, 0.0, 0.0, 1.0],
        [k2 / m2, c2 / m2, -k2 / m2, -c2 / m2],
    ])
    b = np.zeros((4, 2))
    if plant.get("control") == "mass1":
        b[1, 0] = 1.0 / m1
    elif plant.get("control") == "mass2":
        b[3, 0] = 1.0 / m2
    else:
        raise ScenarioUnsupported("plant.control: `mass1` or `mass2`")
    b[3, 1] = 1.0 / m2
    return control.ss(a, b, a[3:4, :], b[3:4, :])


def read_afc(path: Path, controller: str = "augmented_error") -> AfcScenario:
    doc = tomllib.loads(path.read_text())
    duration, h, steps = _simulation(doc)
    # The Python loop integrates the plant by its own `Integration`; eccentric's
    # integrator setting (RK4, Dormand–Prince, or the exact LTI step the scenario ships
    # with) does not enter it.
    if doc["simulation"].get("integrator", "rk4") not in ("rk4", "dopri5", "exact"):
        raise ScenarioUnsupported(
            "simulation.integrator: the bench reads `rk4`, `dopri5` or `exact`")
    p = two_mass(_get(doc, "plant", ""))
    dist = _get(doc, "disturbance", "")
    _only(dist, {"domain", "harmonics", "frequency"}, "disturbance")
    if dist.get("domain") != "time":
        raise ScenarioUnsupported("disturbance.domain: the AFC bench needs `time`")
    fr = dist["frequency"]
    _only(fr, {"type", "offset", "amplitude", "rate", "phase"}, "disturbance.frequency")
    if fr.get("type") != "sinusoid":
        raise ScenarioUnsupported("disturbance.frequency.type: the AFC bench needs `sinusoid`")
    profile = tuple(float(fr.get(k, 0.0)) for k in ("offset", "amplitude", "rate", "phase"))
    if profile[2] == 0.0:
        raise ScenarioUnsupported("disturbance.frequency.rate: the bench needs a nonzero rate")
    if "sensor" in doc:
        raise ScenarioUnsupported("sensor: the bench measures exactly (no [sensor] section)")
    found = [c for c in _get(doc, "controller", "") if c.get("name") == controller]
    if len(found) != 1 or found[0].get("type") != "afc":
        raise ScenarioUnsupported(f"controller: no single `afc` controller named {controller}")
    c = found[0]
    _only(c, {"name", "type", "algorithm", "gain", "plant_estimate", "command_lead", "theta0"},
          f"controller {controller}")
    if c.get("plant_estimate", "plant") != "plant":
        raise ScenarioUnsupported("plant_estimate: the bench needs `plant` (P̂ = P)")
    windows = {w["name"]: (float(w["start"]), float(w["end"]))
               for w in doc.get("metrics", {}).get("windows", [])}
    if "late" not in windows:
        raise ScenarioUnsupported("metrics.windows: the AFC bench reads the `late` window")
    th0 = c.get("theta0", [0.0, 0.0])
    return AfcScenario(
        duration, h, steps, np.asarray(p.A), np.asarray(p.B), np.asarray(p.C), np.asarray(p.D),
        profile, _harmonics(dist), float(c["gain"]), c.get("algorithm", "augmented_error"),
        float(c.get("command_lead", h / 2.0)), (float(th0[0]), float(th0[1])), windows["late"],
    )


class Afc:
    """Guo & Bodson's AFC, sampled as afc.rs does it: P̂ = P sampled by the zero-order
    hold read before the update (for the held command) and by the first-order hold (for
    the smooth regressor), both from `control.c2d`; the exact step
    κ = (1 − e^{−g h |w_F|²}) / |w_F|²; the command evaluated a lead ahead."""

    def __init__(self, sc: AfcScenario):
        h = sc.h
        p = control.ss(sc.a, sc.b[:, :1], sc.c, sc.d[:, :1])  # u → y: P(s) of eq. (18)
        z = control.c2d(p, h, "zoh")
        n = z.nstates
        # Read before the update: y_k = C x_k + D u_{k−1}, with a state holding u_{k−1}:
        # [x; u⁻]_{k+1} = [[Φ, 0], [0, 0]] [x; u⁻]_k + [Γ; 1] u_k, output [C, D], no feedthrough.
        self.ae = np.zeros((n + 1, n + 1))
        self.ae[:n, :n] = z.A
        self.be = np.concatenate([np.asarray(z.B)[:, 0], [1.0]])
        self.ce = np.concatenate([np.asarray(z.C)[0], np.asarray(z.D)[0]])
        f = control.c2d(p, h, "foh")
        self.af, self.bf = np.asarray(f.A), np.asarray(f.B)[:, 0]
        self.cf, self.df = np.asarray(f.C)[0], float(np.asarray(f.D)[0, 0])
        self.gh = sc.gain * h
        self.augmented = {"augmented_error": True, "gradient": False}[sc.algorithm]
        self.lead = sc.lead
        self.theta = list(sc.theta0)
        self.xi_c = np.zeros(f.nstates)
        self.xi_s = np.zeros(f.nstates)
        self.xu = np.zeros(n + 1)
        self.wf = (0.0, 0.0)
        self.estimate = self.error = self.u = self.freq = 0.0

    def update(self, y: float, phase: float, freq: float) -> float:
        s, c = math.sin(phase), math.cos(phase)
        cf, df = self.cf, self.df
        wf0, wf1 = float(cf @ self.xi_c) + df * c, float(cf @ self.xi_s) + df * s
        est = float(self.ce @ self.xu)
        th_c, th_s = self.theta
        err = y + wf0 * th_c + wf1 * th_s - est if self.augmented else y
        norm2 = wf0 * wf0 + wf1 * wf1
        x = self.gh * norm2
        kappa = -math.expm1(-x) / norm2 if x > sys.float_info.epsilon else self.gh * (1.0 - 0.5 * x)
        self.theta = [th_c - kappa * wf0 * err, th_s - kappa * wf1 * err]
        lead = phase + freq * self.lead
        u = math.cos(lead) * self.theta[0] + math.sin(lead) * self.theta[1]
        self.xi_c = self.af @ self.xi_c + self.bf * c
        self.xi_s = self.af @ self.xi_s + self.bf * s
        self.xu = self.ae @ self.xu + self.be * u
        self.wf, self.estimate, self.error, self.u, self.freq = (wf0, wf1), est, err, u, freq
        return u


AFC_COLUMNS = ["t", "y", "u", "disturbance", "theta_c", "theta_s", "adaptation_error",
               "wf_c", "wf_s", "estimate", "u_bar", "omega_d"]


def simulate_afc(sc: AfcScenario, how: Integration) -> np.ndarray:
    """The sampled-data loop: y measured with the command of the last interval, the AFC
    update, then `solve_ivp` over the interval with the new command held and the
    disturbance d(t) = Σ Λ cos(n α(t) + Φ) unheld. Columns AFC_COLUMNS."""
    off, amp, rate, ph = sc.profile
    harm = sc.harmonics
    a = sc.a
    bu, bd = sc.b[:, 0].copy(), sc.b[:, 1].copy()
    cy, du, dd = sc.c[0], float(sc.d[0, 0]), float(sc.d[0, 1])

    def alpha(t):  # α(t) = ∫ω_d, in closed form
        return off * t + amp / rate * (math.sin(rate * t + ph) - math.sin(ph))

    def disturbance(t):
        al = alpha(t)
        return sum(am * math.cos(n * al + p) for n, am, p in harm)

    def plant(t, x, u):
        return a @ x + bu * u + bd * disturbance(t)

    afc = Afc(sc)
    out = np.empty((sc.steps + 1, len(AFC_COLUMNS)))
    x = np.zeros(4)
    held = 0.0
    for k in range(sc.steps + 1):
        t = k * sc.h
        d = disturbance(t)
        y = float(cy @ x) + du * held + dd * d
        u = afc.update(y, alpha(t), off + amp * math.cos(rate * t + ph))
        th = afc.theta
        out[k] = (t, y, u, d, th[0], th[1], afc.error, afc.wf[0], afc.wf[1], afc.estimate, u, afc.freq)
        if k == sc.steps:
            break
        held = u
        sol = solve_ivp(plant, (t, (k + 1) * sc.h), x, method=how.method, rtol=how.rtol,
                        atol=how.atol, args=(u,))
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed at t = {t}: {sol.message}")
        x = sol.y[:, -1]
    return out


def afc_metrics(trace: np.ndarray, window: tuple[float, float]) -> dict[str, float]:
    """The RMS of y over the late window (both ends included, as eccentric's metrics)."""
    t, y = trace[:, 0], trace[:, AFC_COLUMNS.index("y")]
    sel = (t >= window[0]) & (t <= window[1])
    return {"late_rms_y": float(np.sqrt(np.mean(y[sel] ** 2)))}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("loop", choices=["aec", "afc"])
    ap.add_argument("scenario", type=Path)
    ap.add_argument("--trace", type=Path, required=True, help="CSV trace to write (numpy.savetxt)")
    ap.add_argument("--method", default=Integration.method)
    ap.add_argument("--rtol", type=float, default=Integration.rtol)
    ap.add_argument("--atol", type=float, default=Integration.atol)
    args = ap.parse_args(argv)
    how = Integration(args.method, args.rtol, args.atol)
    if args.loop == "aec":
        trace, columns = simulate_aec(read_aec(args.scenario), how), AEC_COLUMNS
    else:
        trace, columns = simulate_afc(read_afc(args.scenario), how), AFC_COLUMNS
    np.savetxt(args.trace, trace, delimiter=",", header=",".join(columns), comments="", fmt="%.17g")
    return 0


if __name__ == "__main__":
    sys.exit(main())
