"""eccentric from Python in three steps.

1. Run the AEC paper's Fig. 2 scenario and read its metrics (and plot it, if matplotlib
   is installed).
2. Step an ``eccentric.Aec`` in a Python loop against a simple plant — the rigid rotor
   ``J dv/dt = u + 0.1 cos(0.2 x + 3)`` integrated here by RK4 — as a control loop
   talking to real hardware would, and watch it learn ``ω² = 0.04``.
3. Compare the loop's commands with the Rust closed loop of step 1.

    python examples/python/quickstart.py
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Dict, List

import numpy as np

import eccentric

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "aec-simulation.toml"

J, H, SUBSTEPS = 0.0022, 1e-3, 10  # kg m², s, RK4 steps a sample (as the scenario)


def disturbance(x: float) -> float:
    """d(x) = Λ cos(ω x + Φ): Λ = 0.1 N m, ω = 0.2, Φ = 3 rad (the paper's)."""
    return 0.1 * math.cos(0.2 * x + 3.0)


def python_loop(duration: float = 10.0) -> Dict[str, np.ndarray]:
    """The Fig. 2 experiment with the plant in Python and the AEC stepped each 1 ms."""
    aec = eccentric.Aec(inertia=J, kv=J * 40, k0=1.0, k1=5.0, gamma=5.0, sample_time=H)
    x, v = 0.0, 20.0  # the plant starts at the reference v_d(0) = 20 rad/s
    rate = math.pi / 2
    log: Dict[str, List[float]] = {"t": [], "u": [], "error": [], "theta_hat": []}
    for k in range(round(duration / H) + 1):
        t = k * H
        aec.mode = "compensator" if t >= 5.0 else "predictor"  # s = 1 from 5 s on
        vd, ad = 20.0 * math.cos(rate * t), -20.0 * rate * math.sin(rate * t)
        u = aec.update(vd, ad, x, v)  # N m, held until the next sample
        for name, value in (("t", t), ("u", u), ("error", vd - v), ("theta_hat", aec.theta_hat)):
            log[name].append(value)
        dt = H / SUBSTEPS
        for _ in range(SUBSTEPS):  # RK4 of dx/dt = v, J dv/dt = u + d(x)
            f = lambda x_, v_: (v_, (u + disturbance(x_)) / J)
            k1 = f(x, v)
            k2 = f(x + dt / 2 * k1[0], v + dt / 2 * k1[1])
            k3 = f(x + dt / 2 * k2[0], v + dt / 2 * k2[1])
            k4 = f(x + dt * k3[0], v + dt * k3[1])
            x += dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            v += dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return {k: np.array(vals) for k, vals in log.items()}


def rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values))))


def main() -> None:
    result = eccentric.run(SCENARIO)
    m = result.metrics["controllers"]["aec"]
    print("1. eccentric.run: the RMS tracking error (rad/s)")
    for window in ("before", "after"):
        print(f"   [{window:6}] {m['windows'][window]['rms_error']:.4e}")
    print(f"   final θ̂ = {m['final']['theta_hat']:.4f} (ω² = 0.04)")

    loop = python_loop()
    before = (loop["t"] >= 4.0) & (loop["t"] <= 5.0)
    after = loop["t"] >= 9.0
    print("2. an Aec stepped from Python against a Python plant")
    print(f"   [before] {rms(loop['error'][before]):.4e}")
    print(f"   [after ] {rms(loop['error'][after]):.4e}")
    print(f"   final θ̂ = {loop['theta_hat'][-1]:.4f}")

    rust_u = np.asarray(result.traces["aec"]["u"])
    gap = float(np.max(np.abs(loop["u"] - rust_u)))
    print(f"3. largest |u_python − u_rust| over the run: {gap:.1e} N m")

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("(matplotlib is not installed: no plot)")
        return
    trace = result.traces["aec"]
    fig, axes = plt.subplots(4, 1, sharex=True, figsize=(8, 9))
    axes[0].plot(trace["t"], trace["velocity"], label="v")
    axes[0].plot(trace["t"], trace["reference"], "--", label="v_d")
    axes[1].plot(trace["t"], trace["error"])
    axes[2].plot(trace["t"], trace["disturbance"], label="d")
    axes[2].plot(trace["t"], trace["disturbance_estimate"], "--", label="ẑ1")
    axes[3].plot(trace["t"], trace["theta_hat"], label="θ̂ (Rust)")
    axes[3].plot(loop["t"], loop["theta_hat"], ":", label="θ̂ (Python loop)")
    for ax, label in zip(axes, ["rad/s", "e (rad/s)", "N m", "θ̂"]):
        ax.set_ylabel(label)
        ax.legend(loc="upper right") if ax.get_legend_handles_labels()[0] else None
    axes[-1].set_xlabel("t (s)")
    fig.suptitle("AEC paper, Fig. 2")
    fig.savefig("quickstart.png", dpi=100)
    print("plotted quickstart.png")


if __name__ == "__main__":
    main()
