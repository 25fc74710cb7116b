#!/usr/bin/env python3
"""eccentric against python-control, side by side, at matched accuracy, in one sitting.

    python3 bench/python-control/bench.py            # everything; prints the table
    python3 bench/python-control/bench.py --quick    # one repetition each (a smoke run)
    python3 bench/python-control/bench.py --calibrate  # also time every solve_ivp setting

The first run creates a virtual environment beside this file (`.venv`, or the folder
`$PYBENCH_VENV` names) and installs requirements.txt into it with pip, then re-runs
itself there. It builds `eccentric` (`cargo build --release`, a no-op when up to date),
so after a change lands on main the same command measures the new code.

What it measures, for the AEC Fig. 2 loop (scenarios/aec-simulation.toml) and the AFC
Fig. 11 loop (scenarios/afc-fig11.toml, the augmented-error controller alone):

* accuracy: θ̂(10 s) and the RMS tracking error (AEC), the RMS of y over the late window
  (AFC), of each tool's timed setting against a tight reference, in significant digits.
  The reference is computed twice, independently: the Python loop with DOP853 at
  rtol 1e-12, atol 1e-14, and `eccentric` with its Dormand–Prince at the same
  tolerances (`integrator = "dopri5"`); the two must agree to more digits than are
  claimed, or the bench stops.
* simulation alone: eccentric's criterion benches (`aec_simulation_10s_run`,
  `afc_fig11_augmented_error_30s_run`, median wall time of an iteration) against the
  Python loop timed in this process (CPU and wall, trace kept in memory as a NumPy
  array, as the criterion benches keep theirs);
* whole process: `eccentric run FILE --out DIR` (parse, simulate, CSV, PNG,
  metrics.json), and the same with `--figure none` (the trace, which is all the Python
  script writes, and metrics.json), against `python loops.py LOOP FILE --trace OUT.csv` (interpreter start,
  imports, simulate, trace written with numpy.savetxt), each a fresh process, CPU (user
  + system, from wait4) and wall; the two tools alternate, so a change of the machine's
  load hits both.

The load average is printed before and after: the machine is shared.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
VENV = Path(os.environ.get("PYBENCH_VENV", HERE / ".venv"))
SCENARIOS = {"aec": ROOT / "scenarios/aec-simulation.toml", "afc": ROOT / "scenarios/afc-fig11.toml"}
CRITERION = {
    "aec": ("simulate", "aec_simulation_10s_run"),
    "afc": ("afc_simulate", "afc_fig11_augmented_error_30s_run"),
}
# The tight reference, and the digits the two references must share at least.
REFERENCE = ("DOP853", 1e-12, 1e-14)
REFERENCE_AGREEMENT = 11


def in_venv() -> bool:
    return Path(sys.prefix).resolve() == VENV.resolve()


def bootstrap() -> None:
    """Create the virtual environment with the pinned requirements, then re-exec in it."""
    py = VENV / "bin" / "python"
    stamp = VENV / ".requirements"
    req = (HERE / "requirements.txt").read_text()
    if not py.exists() or not stamp.exists() or stamp.read_text() != req:
        print(f"== creating {VENV} and installing requirements.txt", flush=True)
        subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True)
        subprocess.run([str(py), "-m", "pip", "install", "--quiet", "--upgrade", "pip"], check=True)
        subprocess.run([str(py), "-m", "pip", "install", "--quiet", "-r", str(HERE / "requirements.txt")],
                       check=True)
        stamp.write_text(req)
    os.execv(str(py), [str(py), str(Path(__file__).resolve()), *sys.argv[1:]])


def run_timed(cmd: list[str], **kw) -> tuple[float, float, subprocess.CompletedProcess | None]:
    """Runs `cmd` to completion; returns (CPU s: user + system of it and its children, wall s)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, **kw)
    _, status, ru = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    err = proc.stderr.read().decode() if proc.stderr else ""
    proc.stderr.close()
    code = os.waitstatus_to_exitcode(status)
    proc.returncode = code
    if code != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited with {code}:\n{err}")
    return ru.ru_utime + ru.ru_stime, wall, None


def digits(x: float, ref: float) -> float:
    """Significant digits of `x` against `ref` (16 when equal to rounding)."""
    if x == ref:
        return 16.0
    return min(16.0, -math.log10(abs(x - ref) / abs(ref)))


def afc_only(text: str, keep: str = "augmented_error") -> str:
    """The Fig. 11 scenario with only the controller `keep` (the others' blocks removed)."""
    parts = re.split(r"(?m)^(?=\[\[controller\]\]|\[metrics\])", text)
    out = [p for p in parts if not p.startswith("[[controller]]") or f'name = "{keep}"' in p]
    if sum(p.startswith("[[controller]]") for p in out) != 1:
        raise SystemExit(f"no single controller named {keep} in the AFC scenario")
    return "".join(out)


def dopri(text: str, rtol: float, atol: float) -> str:
    """The scenario with its plant integrated by eccentric's Dormand–Prince at these
    tolerances, whether it shipped with RK4 (`substeps = N`) or with `dopri5` already
    (its `integrator`, `rtol` and `atol` lines replaced); only `[simulation]` is edited."""
    m = re.search(r"(?ms)^\[simulation\][^\n]*\n(.*?)(?=^\[)", text)
    if m is None:
        raise SystemExit("expected a [simulation] section followed by another section")
    body, n = re.subn(r"(?m)^(substeps|integrator|rtol|atol) = [^\n]*\n", "", m.group(1))
    body, k = re.subn(r"(?m)^(sample_time = [^\n]*\n)",
                      lambda s: s.group(1) + f'integrator = "dopri5"\nrtol = {rtol!r}\natol = {atol!r}\n',
                      body, count=1)
    if n == 0 or k != 1:
        raise SystemExit("expected `sample_time` and `substeps` or `integrator` in [simulation]")
    return text[:m.start(1)] + body + text[m.end(1):]


def eccentric_metrics(out: Path, loop: str) -> dict[str, float]:
    m = json.loads((out / "metrics.json").read_text())
    (name, c), = m["controllers"].items()
    if not c["completed"]:
        raise RuntimeError(f"eccentric's {name} run stopped: {c['stop_reason']}")
    if loop == "aec":
        return {"theta_hat_final": c["final"]["theta_hat"], "rms_error": c["whole"]["rms_error"]}
    return {"late_rms_y": c["windows"]["late"]["rms_error"]}


def criterion(root: Path, bench: str, name: str) -> dict[str, float]:
    """Runs one criterion benchmark briefly (house rules) and reads its median."""
    cmd = ["cargo", "bench", "-q", "-p", "eccentric-sim", "--bench", bench, "--", name,
           "--warm-up-time", "1", "--measurement-time", "3"]
    cpu, wall, _ = run_timed(cmd, cwd=root)
    est = json.loads((root / "target/criterion" / name / "new/estimates.json").read_text())
    med = est["median"]
    return {"median": med["point_estimate"] * 1e-9,
            "lo": med["confidence_interval"]["lower_bound"] * 1e-9,
            "hi": med["confidence_interval"]["upper_bound"] * 1e-9,
            "utilisation": cpu / wall}


def fmt_s(x: float) -> str:
    if x >= 1.0:
        return f"{x:.2f} s"
    if x >= 1e-3:
        return f"{x * 1e3:.3g} ms"
    return f"{x * 1e6:.3g} µs"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="Python runs per measurement (default 3)")
    ap.add_argument("--repeat-eccentric", type=int, default=10,
                    help="eccentric whole-process runs per loop (default 10)")
    ap.add_argument("--quick", action="store_true", help="one repetition of everything")
    ap.add_argument("--calibrate", action="store_true",
                    help="first time the loops at each solve_ivp setting of the ladder, with their digits")
    ap.add_argument("--method", default="RK45", help="solve_ivp method of the timed Python runs")
    ap.add_argument("--rtol", type=float, default=1e-3, help="solve_ivp rtol of the timed runs")
    ap.add_argument("--atol", type=float, default=1e-6, help="solve_ivp atol of the timed runs")
    ap.add_argument("--digits", type=float, default=10.0,
                    help="the accuracy both tools must meet, in significant digits (default 10)")
    ap.add_argument("--loops", default="aec,afc", help="which loops (default aec,afc)")
    ap.add_argument("--table", type=Path, help="also write the markdown table to this file")
    args = ap.parse_args()
    if not in_venv():
        bootstrap()
    if args.quick:
        args.repeat, args.repeat_eccentric = 1, 1

    import control
    import numpy
    import scipy

    sys.path.insert(0, str(HERE))
    import loops as L

    loop_names = [x for x in args.loops.split(",") if x]
    load0 = os.getloadavg()
    started = time.strftime("%Y-%m-%d %H:%M")
    print(f"== load average at start: {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}", flush=True)

    # python-control cannot close a loop of a continuous plant and a discrete compensator:
    # the reason the Python side is a hand-written sampled-data loop (see loops.py).
    try:
        p = control.nlsys(lambda t, x, u, q: u, None, inputs=1, outputs=1, states=1, name="p")
        k = control.nlsys(None, lambda t, x, u, q: -u, inputs=1, outputs=1, dt=1e-3, name="k")
        control.interconnect([p, k], connections=[["p.u[0]", "k.y[0]"], ["k.u[0]", "p.y[0]"]],
                             outlist=["p.y[0]"])
        mixed = "accepted"
    except ValueError as e:
        mixed = f"refused ({e})"
    print(f"== python-control {control.__version__}: continuous plant + discrete compensator: {mixed}")

    print("== cargo build --release", flush=True)
    subprocess.run(["cargo", "build", "--release", "-q", "--bin", "eccentric"], cwd=ROOT, check=True)
    exe = ROOT / "target/release/eccentric"
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    dirty = subprocess.run(["git", "status", "--porcelain", "--", "crates", "Cargo.lock", "scenarios"],
                           cwd=ROOT, capture_output=True, text=True).stdout.strip()
    work = Path(tempfile.mkdtemp(prefix="pybench-"))
    how = L.Integration(args.method, args.rtol, args.atol)
    ref_how = L.Integration(*REFERENCE)
    rows = {}
    try:
        scen = {}
        for loop in loop_names:
            text = SCENARIOS[loop].read_text()
            if loop == "afc":
                text = afc_only(text)
            scen[loop] = work / f"{loop}.toml"
            scen[loop].write_text(text)
            (work / f"{loop}-reference.toml").write_text(dopri(text, REFERENCE[1], REFERENCE[2]))

        def py_scenario(loop):
            return L.read_aec(scen[loop]) if loop == "aec" else L.read_afc(scen[loop])

        def py_simulate(loop, h):
            sc = py_scenario(loop)
            if loop == "aec":
                return L.aec_metrics(L.simulate_aec(sc, h))
            return L.afc_metrics(L.simulate_afc(sc, h), sc.window)

        # ---- accuracy: two independent tight references, then each tool's setting
        refs = {}
        for loop in loop_names:
            print(f"== {loop}: references (Python {ref_how.label()}; eccentric dopri5 at the same)", flush=True)
            ref_py = py_simulate(loop, ref_how)
            out = work / f"{loop}-reference"
            run_timed([str(exe), "run", str(work / f"{loop}-reference.toml"), "--out", str(out), "-q"])
            ref_ecc = eccentric_metrics(out, loop)
            agree = min(digits(ref_ecc[k], ref_py[k]) for k in ref_py)
            print(f"   python {ref_py}\n   eccentric {ref_ecc}\n   agree to {agree:.1f} digits")
            if agree < REFERENCE_AGREEMENT:
                raise SystemExit(f"the two references of {loop} agree to only {agree:.1f} digits "
                                 f"(< {REFERENCE_AGREEMENT}): the two implementations differ")
            refs[loop] = ref_py

        if args.calibrate:
            print("== calibration: each solve_ivp setting, CPU of one run and its digits", flush=True)
            for loop in loop_names:
                for method in ("RK23", "RK45", "DOP853"):
                    for rtol in (1e-3, 1e-6, 1e-9):
                        h = L.Integration(method, rtol, rtol * 1e-3)
                        c0 = time.process_time()
                        m = py_simulate(loop, h)
                        cpu = time.process_time() - c0
                        d = min(digits(m[k], refs[loop][k]) for k in m)
                        print(f"   {loop} {h.label():32s} {cpu:7.2f} s CPU  {d:5.1f} digits", flush=True)

        # ---- eccentric, simulation alone: criterion
        crit = {}
        print("== cargo bench --no-run (compiling the criterion benches)", flush=True)
        for loop in loop_names:
            subprocess.run(["cargo", "bench", "-q", "--no-run", "-p", "eccentric-sim", "--bench",
                            CRITERION[loop][0]], cwd=ROOT, check=True, capture_output=True)

        # ---- timings, interleaved
        for loop in loop_names:
            print(f"== {loop}: timing", flush=True)
            bench, name = CRITERION[loop]
            crit[loop] = criterion(ROOT, bench, name)
            print(f"   eccentric criterion {name}: {fmt_s(crit[loop]['median'])} "
                  f"(process utilisation {crit[loop]['utilisation']:.0%})", flush=True)
            sim_cpu, sim_wall, py_whole, ecc_whole, acc_py, acc_ecc = [], [], [], [], [], []
            ecc_bare = []
            trace = work / f"{loop}-python.csv"
            py_cmd = [sys.executable, str(HERE / "loops.py"), loop, str(scen[loop]), "--trace", str(trace),
                      "--method", how.method, "--rtol", repr(how.rtol), "--atol", repr(how.atol)]
            out = work / f"{loop}-eccentric"
            ecc_cmd = [str(exe), "run", str(scen[loop]), "--out", str(out), "-q"]
            # the same files as the Python script writes: the trace (and metrics.json), no figure
            bare = work / f"{loop}-eccentric-bare"
            bare_cmd = [str(exe), "run", str(scen[loop]), "--out", str(bare), "-q", "--figure", "none"]
            n_ecc = max(args.repeat_eccentric, args.repeat)
            for i in range(max(args.repeat, 1)):
                c0, w0 = time.process_time(), time.perf_counter()
                m = py_simulate(loop, how)
                sim_wall.append(time.perf_counter() - w0)
                sim_cpu.append(time.process_time() - c0)
                acc_py.append(m)
                cpu, wall, _ = run_timed(py_cmd)
                py_whole.append((cpu, wall))
                for _ in range(n_ecc // max(args.repeat, 1) + (i < n_ecc % max(args.repeat, 1))):
                    cpu, wall, _ = run_timed(ecc_cmd)
                    ecc_whole.append((cpu, wall))
                    acc_ecc.append(eccentric_metrics(out, loop))
                    cpu, wall, _ = run_timed(bare_cmd)
                    ecc_bare.append((cpu, wall))
                    acc_ecc.append(eccentric_metrics(bare, loop))
                print(f"   repetition {i + 1}: python simulation {sim_cpu[-1]:.2f} s CPU, "
                      f"{sim_wall[-1]:.2f} s wall; whole {py_whole[-1][0]:.2f} / {py_whole[-1][1]:.2f} s; "
                      f"eccentric whole {ecc_whole[-1][0] * 1e3:.1f} / {ecc_whole[-1][1] * 1e3:.1f} ms",
                      flush=True)
            # the whole-process Python trace must carry the same numbers
            data = numpy.loadtxt(trace, delimiter=",", skiprows=1)
            whole_m = L.aec_metrics(data) if loop == "aec" else L.afc_metrics(data, py_scenario(loop).window)
            d_py = min(digits(v, refs[loop][k]) for m in acc_py + [whole_m] for k, v in m.items())
            d_ecc = min(digits(v, refs[loop][k]) for m in acc_ecc for k, v in m.items())
            rows[loop] = {
                "crit": crit[loop],
                "sim_cpu": statistics.median(sim_cpu), "sim_wall": statistics.median(sim_wall),
                "py_cpu": statistics.median(c for c, _ in py_whole),
                "py_wall": statistics.median(w for _, w in py_whole),
                "ecc_cpu": statistics.median(c for c, _ in ecc_whole),
                "ecc_wall": statistics.median(w for _, w in ecc_whole),
                "bare_cpu": statistics.median(c for c, _ in ecc_bare),
                "bare_wall": statistics.median(w for _, w in ecc_bare),
                "d_py": d_py, "d_ecc": d_ecc, "ref": refs[loop], "n_py": len(sim_cpu), "n_ecc": len(ecc_whole),
            }
    finally:
        shutil.rmtree(work, ignore_errors=True)
    load1 = os.getloadavg()
    print(f"== load average at end: {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}")

    cpu_model = "?"
    try:
        for line in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines():
            if line.startswith("Model name:"):
                cpu_model = line.split(":", 1)[1].strip()
    except OSError:
        pass
    rustc = subprocess.run(["rustc", "--version"], capture_output=True, text=True).stdout.strip()
    title = {"aec": "AEC Fig. 2 (10 s, 10 001 samples)", "afc": "AFC Fig. 11, augmented error (30 s, 30 001 samples)"}
    lines = [
        f"Measured {started} on {platform.machine()} ({cpu_model}, {os.cpu_count()} CPUs), load average "
        f"{load0[0]:.1f} at the start and {load1[0]:.1f} at the end; eccentric at {commit}"
        f"{' (with local changes)' if dirty else ''}, {rustc}; Python {platform.python_version()}, "
        f"python-control {control.__version__}, SciPy {scipy.__version__}, NumPy {numpy.__version__}; "
        f"Python's plant integrated by solve_ivp {how.label()} over each sample interval.",
        "",
        "| loop | measurement | eccentric | Python (python-control + SciPy) | ratio CPU | ratio wall |",
        "|---|---|---|---|---|---|",
    ]
    for loop, r in rows.items():
        c = r["crit"]
        lines.append(
            f"| {title[loop]} | simulation alone | {fmt_s(c['median'])} wall [{fmt_s(c['lo'])}, "
            f"{fmt_s(c['hi'])}] (criterion median; process at {c['utilisation']:.0%} of a core) "
            f"| {fmt_s(r['sim_cpu'])} CPU, {fmt_s(r['sim_wall'])} wall (median of {r['n_py']}) "
            f"| {r['sim_cpu'] / c['median']:.0f}× | {r['sim_wall'] / c['median']:.0f}× |")
        lines.append(
            f"| | whole process | {fmt_s(r['ecc_cpu'])} CPU, {fmt_s(r['ecc_wall'])} wall (median of {r['n_ecc']}; "
            f"CSV, PNG, metrics.json) | {fmt_s(r['py_cpu'])} CPU, {fmt_s(r['py_wall'])} wall (median of "
            f"{r['n_py']}; CSV by numpy.savetxt) | {r['py_cpu'] / r['ecc_cpu']:.0f}× "
            f"| {r['py_wall'] / r['ecc_wall']:.0f}× |")
        lines.append(
            f"| | whole process, the same files (no figure: `--figure none`) | {fmt_s(r['bare_cpu'])} CPU, "
            f"{fmt_s(r['bare_wall'])} wall (median of {r['n_ecc']}; CSV, metrics.json) | as above "
            f"| {r['py_cpu'] / r['bare_cpu']:.0f}× | {r['py_wall'] / r['bare_wall']:.0f}× |")
    lines += ["", "| loop | reference (DOP853 rtol 1e-12, atol 1e-14; eccentric's dopri5 agrees) "
                  "| digits: eccentric as shipped | digits: Python timed setting |", "|---|---|---|---|"]
    for loop, r in rows.items():
        ref = ", ".join(f"{k} = {v:.12g}" for k, v in r["ref"].items())
        lines.append(f"| {loop} | {ref} | {r['d_ecc']:.1f} | {r['d_py']:.1f} |")
    table = "\n".join(lines)
    print()
    print(table)
    worst = min(min(r["d_py"], r["d_ecc"]) for r in rows.values()) if rows else 0.0
    if worst < args.digits:
        print(f"\nWARNING: a timed setting meets only {worst:.1f} digits, fewer than the {args.digits:g} asked")
    if args.table:
        args.table.write_text(table + "\n")
    return 0 if worst >= args.digits else 1


if __name__ == "__main__":
    sys.exit(main())
