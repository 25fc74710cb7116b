#!/usr/bin/env python3
"""Golden values for the LTI toolkit (crates/eccentric-design/src/lti), from mpmath.

How it was run (mpmath 1.4.1, CPython 3.11; only mpmath and the standard library):

    python3 -m venv /tmp/lti-venv
    /tmp/lti-venv/bin/pip install mpmath==1.4.1
    /tmp/lti-venv/bin/python crates/eccentric-design/tests/golden/lti_golden.py \
        > crates/eccentric-design/tests/golden/lti_golden.json

The output is deterministic (random.Random with a fixed seed; Python floats are IEEE
doubles, so every input below is the same double the Rust test builds). The test
that reads it, crates/eccentric-design/tests/lti_golden.rs, does not need Python.

Every reference value is computed at 60 significant digits from the *double* inputs
(the coefficients and matrices as stored in the JSON), then rounded to the nearest
double. Beside each value the script stores the condition number (for roots and matrices)
or the absolute error scale (for responses: the value times its condition number,
finite also where the value is zero) that bounds what a double-precision computation
can achieve, so the test's tolerances are `C · u · condition` (or `C · u · scale`)
with `u = 2^-53` and a constant `C` stated per quantity there:

* roots (of polynomials; poles and zeros of transfer functions): for a simple root
  `r` of `p = Σ a_j s^(n-j)`, `cond = Σ |a_j| |r|^(n-j) / |p'(r)|` (absolute, in the
  units of `r`: the root's sensitivity to relative perturbations of the
  coefficients). For a root of multiplicity `m > 1` (reference roots within 1e-12 of
  each other), `cond = (m! Σ |a_j| |r|^(n-j) / |p^(m)(r)|)^(1/m)` and the test scales
  it by `u^(1/m)`. Backward errors need no reference: the test computes them.
* eigenvalues (poles of state spaces): `cond = ‖A‖_F ‖x‖ ‖y‖ / |y^H x|` for a simple
  eigenvalue (right and left eigenvectors `x`, `y`), and for a cluster of `m`:
  `cond = ‖A‖_F`, scaled by `u^(1/m)` in the test.
* frequency responses of transfer functions (Horner's rule on the coefficients):
  `scale = (Σ|n_i||s|^i + |G| Σ|d_i||s|^i) / |den(s)|`.
* frequency responses and DC gains of state spaces, `c (M^-1) b + d` with
  `M = sI - A` (or `zI - A`, `I - A`) solved by LU with partial pivoting: the
  componentwise (Skeel) bound `scale = |c| (|M^-1| (W |x| + |b|)) + |c||x| + |d|`
  with `x = M^-1 b` and `W = |s| I + |A| + P^T |L| |U|` (the rounding of forming `M`
  and the LU factors' growth).
* state space -> transfer function: `scale` is the Horner scale above for the
  *exact* transfer function of the double matrices (their characteristic
  polynomials at 100 digits): the error that rounding the exact coefficients to
  doubles alone would leave.
* zero- and first-order holds: `cond = ‖[[A, B], [0, 0]] h‖_1`; Tustin:
  `cond = κ_1(I - A h/2) (1 + ‖A h/2‖_1)`. The matrices are compared normwise.

Stability verdicts use the rule of src/lti/stability.rs (tolerance 1e-9: |z| - 1 in
discrete time, Re p / spectral radius in continuous time) on the 60-digit poles; the
script refuses any case whose deciding pole lies within a factor 100 of a band edge
(other than exactly on the boundary), so the verdict cannot depend on rounding.
"""

import json
import math
import random
import sys

import mpmath as mp

mp.mp.dps = 60
TAU = 1e-9
R = random.Random(20260311)


# ---------------------------------------------------------------- helpers


def cpx(z):
    z = mp.mpc(z)
    return [float(z.real), float(z.imag)]


def mpoly_eval(coeffs, s):
    acc = mp.mpc(0)
    for c in coeffs:
        acc = acc * s + mp.mpf(c)
    return acc


def mpoly_abs_eval(coeffs, x):
    acc = mp.mpf(0)
    for c in coeffs:
        acc = acc * x + abs(mp.mpf(c))
    return acc


def mpoly_deriv(coeffs, k):
    c = [mp.mpf(x) for x in coeffs]
    for _ in range(k):
        n = len(c) - 1
        c = [c[i] * (n - i) for i in range(n)]
    return c


def group(values, tol_rel=1e-12):
    """Clusters of (nearly) equal values: list of (members' indices)."""
    clusters = []
    for i, v in enumerate(values):
        for cl in clusters:
            w = values[cl[0]]
            if abs(v - w) <= tol_rel * max(1, abs(w)):
                cl.append(i)
                break
        else:
            clusters.append([i])
    return clusters


def strip_leading(c):
    i = 0
    while i < len(c) - 1 and c[i] == 0.0:
        i += 1
    return c[i:]


def nonzero_roots(c):
    """Roots of a polynomial with a non-zero constant term, to at least 40 digits:
    mpmath's Durand-Kerner iteration, or (for multiple roots, where it converges too
    slowly) the eigenvalues of the companion matrix at 400 digits, whose error for a
    root of multiplicity m is about 10^(-400/m)."""
    try:
        rs, err = mp.polyroots([mp.mpf(x) for x in c], maxsteps=4000, extraprec=600, error=True)
        if err < mp.mpf(10) ** -40:
            return [mp.mpc(r) for r in rs]
    except mp.libmp.NoConvergence:
        pass
    n = len(c) - 1
    with mp.workdps(400):
        M = mp.zeros(n, n)
        for j in range(n):
            M[0, j] = -mp.mpf(c[j + 1]) / mp.mpf(c[0])
        for i in range(1, n):
            M[i, i - 1] = 1
        E = mp.eig(M, left=False, right=False)
        return [mp.mpc(e) for e in E]


def refine(coeffs, r):
    """Newton's method at 300 digits: polyroots and the 400-digit eigenvalues are
    accurate to about 1e-60 *absolutely*, which a root of 1e-150 beside one of 1 is
    not; Newton makes every simple root accurate relative to itself (a multiple root
    only creeps, and is left where it is)."""
    with mp.workdps(300):
        c = [mp.mpf(x) for x in coeffs]
        dc = mpoly_deriv(c, 1)
        x = mp.mpc(r)
        for _ in range(200):
            p = mpoly_eval(c, x)
            d = mpoly_eval(dc, x)
            if d == 0:
                break
            step = p / d
            x -= step
            if abs(step) <= mp.mpf(10) ** -250 * abs(x):
                break
        return x if abs(x - r) <= mp.mpf(10) ** -20 * max(1, abs(r)) or abs(r) < 1e-20 else mp.mpc(r)


def reference_roots(coeffs):
    """Roots of the double polynomial at 60 digits, with multiplicity and condition."""
    c = strip_leading([float(x) for x in coeffs])
    if len(c) == 1:
        return []
    zeros = 0
    while len(c) > 1 and c[-1] == 0.0:
        c = c[:-1]
        zeros += 1
    roots = [mp.mpc(0)] * zeros
    if len(c) > 1:
        roots += nonzero_roots(c)
    full = strip_leading([float(x) for x in coeffs])
    roots = [refine(full, r) for r in roots]
    out = []
    for cl in group(roots):
        m = len(cl)
        center = sum(roots[i] for i in cl) / m
        scale = mpoly_abs_eval(full, abs(center))
        if m == 1:
            d = abs(mpoly_eval(mpoly_deriv(full, 1), center))
            cond = scale / d if d != 0 else mp.inf
        elif abs(center) == 0 and zeros >= m:
            cond = mp.mpf(0)  # exact zero roots: trailing zero coefficients
        else:
            d = abs(mpoly_eval(mpoly_deriv(full, m), center))
            cond = (mp.factorial(m) * scale / d) ** (mp.mpf(1) / m)
        for i in cl:
            out.append({"value": cpx(roots[i]), "multiplicity": m, "condition": float(cond)})
    return out


def verdict_continuous(poles):
    if not poles:
        return "stable"
    rho = max(abs(p) for p in poles)
    band = TAU * rho
    worst = max(mp.re(p) for p in poles)
    return classify(worst, band)


def verdict_discrete(poles):
    if not poles:
        return "stable"
    worst = max(abs(p) - 1 for p in poles)
    return classify(worst, mp.mpf(TAU))


def classify(d, band):
    if abs(d) > mp.mpf(10) ** -40 and band > 0:
        assert abs(d) > 100 * band or abs(d) < band / 100, (
            "verdict too close to an edge of the tolerance band",
            d,
            band,
        )
    if d > band:
        return "unstable"
    if d >= -band:
        return "marginal"
    return "stable"


def mat(rows):
    return mp.matrix(rows) if rows and rows[0] else mp.zeros(len(rows), 0)


def to_rows(m, nrows, ncols):
    return [[float(m[i, j]) for j in range(ncols)] for i in range(nrows)]


def mp_of(rows, nrows, ncols):
    m = mp.zeros(nrows, ncols)
    for i in range(nrows):
        for j in range(ncols):
            m[i, j] = mp.mpf(rows[i][j])
    return m


def eigen(a_rows):
    n = len(a_rows)
    if n == 0:
        return [], []
    A = mp_of(a_rows, n, n)
    E, EL, ER = mp.eig(A, left=True, right=True)
    fro = mp.sqrt(sum(abs(A[i, j]) ** 2 for i in range(n) for j in range(n)))
    out = []
    for cl in group(list(E)):
        m = len(cl)
        for i in cl:
            if m == 1:
                x = ER[:, i]
                y = EL[i, :]
                nx = mp.sqrt(sum(abs(x[k]) ** 2 for k in range(n)))
                ny = mp.sqrt(sum(abs(y[k]) ** 2 for k in range(n)))
                yx = abs(sum(y[k] * x[k] for k in range(n)))
                cond = fro * nx * ny / yx
            else:
                cond = fro
            out.append({"value": cpx(E[i]), "multiplicity": m, "condition": float(cond)})
    return out, list(E)


def lu_abs(M, n):
    """P^T |L| |U| of Gaussian elimination with partial pivoting (nalgebra's `lu`)."""
    U = M.copy()
    L = mp.eye(n)
    perm = list(range(n))
    for k in range(n):
        piv = max(range(k, n), key=lambda i: abs(U[i, k]))
        if piv != k:
            for j in range(n):
                U[k, j], U[piv, j] = U[piv, j], U[k, j]
            for j in range(k):
                L[k, j], L[piv, j] = L[piv, j], L[k, j]
            perm[k], perm[piv] = perm[piv], perm[k]
        if U[k, k] == 0:
            continue
        for i in range(k + 1, n):
            f = U[i, k] / U[k, k]
            L[i, k] = f
            for j in range(k, n):
                U[i, j] -= f * U[k, j]
    LU = L.apply(abs) * U.apply(abs)
    out = mp.zeros(n, n)
    for i in range(n):
        for j in range(n):
            out[perm[i], j] = LU[i, j]
    return out


def ss_response(A, B, C, D, s, n, m, p):
    """G(s) = C (sI - A)^-1 B + D per channel, with the Skeel condition."""
    if n == 0:
        return [[{"value": cpx(D[i, j]), "scale": float(abs(D[i, j]))} for j in range(m)] for i in range(p)]
    M = mp.eye(n) * s - A
    Minv = M ** -1
    # |s| I + |A| rather than |sI - A|: forming sI - A in doubles already errs by u
    # times that (I - A for a discrete DC gain, with A near I, loses everything);
    # and the LU factors' |L||U| (which can exceed |M| by the growth factor).
    absM = mp.eye(n) * abs(s) + A.apply(abs) + lu_abs(M, n)
    absMinv = Minv.apply(abs)
    out = []
    for i in range(p):
        row = []
        for j in range(m):
            b = B[:, j]
            x = Minv * b
            g = sum(C[i, k] * x[k] for k in range(n)) + D[i, j]
            absx = x.apply(abs)
            t = absMinv * (absM * absx + b.apply(abs))
            num = sum(abs(C[i, k]) * t[k] for k in range(n))
            num += sum(abs(C[i, k]) * absx[k] for k in range(n)) + abs(D[i, j])
            row.append({"value": cpx(g), "scale": float(num)})
        out.append(row)
    return out


def faddeev(A, n):
    """det(sI - A) at working precision (exact in rational arithmetic; stable enough
    at 100 digits for the orders here)."""
    with mp.workdps(100):
        c = [mp.mpf(1)]
        Mk = mp.eye(n)
        for k in range(1, n + 1):
            AM = A * Mk
            ck = -sum(AM[i, i] for i in range(n)) / k
            c.append(ck)
            Mk = AM + mp.eye(n) * ck
        return c


def exact_tf(A, b, c, d, n):
    """(num, den) of c (sI - A)^-1 b + d at 100 digits: the matrix determinant lemma."""
    with mp.workdps(100):
        den = faddeev(A, n)
        closed = A - b * c
        cl = faddeev(closed, n)
        num = [cl[i] - den[i] + d * den[i] for i in range(n + 1)]
        return num, den


def horner_scale(num, den, s):
    """|G(s)| times the Horner condition: (Σ|n_i||s|^i + |G| Σ|d_i||s|^i) / |den(s)|."""
    dv = mpoly_eval(den, s)
    g = abs(mpoly_eval(num, s) / dv)
    return (mpoly_abs_eval(num, abs(s)) + g * mpoly_abs_eval(den, abs(s))) / abs(dv)


def norm1(M, nrows, ncols):
    return max([sum(abs(M[i, j]) for i in range(nrows)) for j in range(ncols)] or [mp.mpf(0)])


def holds(a, b, c, d, h):
    """ZOH, FOH and Tustin of the double matrices, at 60 digits."""
    n, m, p = len(a), len(b[0]) if b else len(d[0]), len(c)
    A, B, C, D = mp_of(a, n, n), mp_of(b, n, m), mp_of(c, p, n), mp_of(d, p, m)
    h = mp.mpf(h)
    out = {}
    if n == 0:
        for k in ("zoh", "foh", "tustin"):
            out[k] = {"a": [], "b": [], "c": [[] for _ in range(p)], "d": d, "condition": 1.0}
        return out
    big = mp.zeros(n + m, n + m)
    for i in range(n):
        for j in range(n):
            big[i, j] = A[i, j] * h
        for j in range(m):
            big[i, n + j] = B[i, j] * h
    cond_hold = norm1(big, n + m, n + m)
    E = mp.expm(big)
    phi = E[0:n, 0:n]
    gamma = E[0:n, n : n + m]
    out["zoh"] = {"a": phi, "b": gamma, "c": C, "d": D, "condition": cond_hold}
    big2 = mp.zeros(n + 2 * m, n + 2 * m)
    for i in range(n + m):
        for j in range(n + m):
            big2[i, j] = big[i, j]
    for j in range(m):
        big2[n + j, n + m + j] = 1
    E2 = mp.expm(big2)
    g1 = E2[0:n, n : n + m]
    g2 = E2[0:n, n + m : n + 2 * m]
    out["foh"] = {
        "a": phi,
        "b": g1 - g2 + phi * g2,
        "c": C,
        "d": D + C * g2,
        "condition": cond_hold,
    }
    I = mp.eye(n)
    Mt = I - A * (h / 2)
    Minv = Mt ** -1
    bd = Minv * (B * h)
    kappa = norm1(Mt, n, n) * norm1(Minv, n, n) * (1 + norm1(A * (h / 2), n, n))
    out["tustin"] = {
        "a": Minv * (I + A * (h / 2)),
        "b": bd,
        "c": C * Minv,
        "d": D + C * bd / 2,
        "condition": kappa,
    }
    for k, v in out.items():
        v["a"] = to_rows(v["a"], n, n)
        v["b"] = to_rows(v["b"], n, m)
        v["c"] = to_rows(v["c"], p, n)
        v["d"] = to_rows(v["d"], p, m)
        v["condition"] = float(v["condition"])
    return out


def discrete_block(disc, h, omegas):
    """Reference values for the *double* discrete matrices in `disc`."""
    n, p = len(disc["a"]), len(disc["c"])
    m = len(disc["d"][0])
    A = mp_of(disc["a"], n, n)
    B = mp_of(disc["b"], n, m)
    C = mp_of(disc["c"], p, n)
    D = mp_of(disc["d"], p, m)
    _, E = eigen(disc["a"])
    disc["stability"] = verdict_discrete(E)
    fr = []
    for w in omegas:
        theta = w * h  # the double product, as the Rust code forms it
        z = mp.exp(mp.mpc(0, theta))
        fr.append({"omega": w, "response": ss_response(A, B, C, D, z, n, m, p)})
    disc["frequency_response"] = fr
    one_is_pole = any(abs(e - 1) < mp.mpf(10) ** -30 for e in E)
    if one_is_pole:
        disc["dc_gain"] = None
    else:
        disc["dc_gain"] = ss_response(A, B, C, D, mp.mpf(1), n, m, p)
    if p == 1 and m == 1 and n > 0:
        num, den = exact_tf(A, B[:, 0], C[0, :], D[0, 0], n)
        conds = []
        for w in omegas:
            z = mp.exp(mp.mpc(0, w * h))
            conds.append(float(horner_scale(num, den, z)))
        disc["tf_scale"] = conds
    return disc


def frequencies(poles, scale_hint=1.0):
    """A few frequencies around the poles' magnitudes, none on an imaginary-axis pole."""
    mags = sorted({float(abs(p)) for p in poles if abs(p) > 0}) or [scale_hint]
    lo, hi = mags[0], mags[-1]
    ws = [0.1 * lo, 0.5 * lo, lo * 1.37, math.sqrt(lo * hi) * 0.91, hi * 0.77, 3.1 * hi, 20.0 * hi]
    out = []
    for w in ws:
        w = float("%.6g" % w)
        if all(abs(mp.mpc(0, w) - p) > 1e-6 * max(1, abs(p)) for p in poles):
            out.append(w)
    return sorted(set(out))


# ---------------------------------------------------------------- cases


def poly_from_roots(roots):
    c = [mp.mpc(1)]
    for r in roots:
        nxt = [mp.mpc(0)] * (len(c) + 1)
        for i, ci in enumerate(c):
            nxt[i] += ci
            nxt[i + 1] -= ci * r
        c = nxt
    return [float(mp.re(x)) for x in c]


def polymul(p, q):
    out = [0.0] * (len(p) + len(q) - 1)
    for i, a in enumerate(p):
        for j, b in enumerate(q):
            out[i + j] += a * b
    return out


def random_roots(n, lo=-30.0, hi=-0.1, unstable=False):
    roots = []
    while len(roots) < n:
        re = R.uniform(lo, hi) if not unstable or R.random() < 0.6 else R.uniform(0.1, 5)
        if len(roots) + 2 <= n and R.random() < 0.5:
            im = R.uniform(0.2, 40)
            roots += [mp.mpc(re, im), mp.mpc(re, -im)]
        else:
            roots.append(mp.mpc(re))
    return roots


def polynomial_cases():
    cases = []

    def add(name, coeffs):
        cases.append({"name": name, "coefficients": [float(x) for x in coeffs]})

    # The even polynomials (no odd terms) and neighbours.
    for n in (4, 6, 8, 10, 12, 20, 30):
        add(f"s^{n}+1", [1.0] + [0.0] * (n - 1) + [1.0])
    for n in (4, 6, 8, 10):
        add(f"s^{n}-1", [1.0] + [0.0] * (n - 1) + [-1.0])
    add("2s^4+2", [2.0, 0, 0, 0, 2.0])
    add("s^4+16", [1.0, 0, 0, 0, 16.0])
    add("s^4+s^2+1", [1.0, 0, 1.0, 0, 1.0])
    add("s^4+4", [1.0, 0, 0, 0, 4.0])
    add("s^6+s^3+1", [1.0, 0, 0, 1.0, 0, 0, 1.0])
    add("s^8+3s^4+1", [1.0, 0, 0, 0, 3.0, 0, 0, 0, 1.0])
    # Badly scaled: coefficients from 1 down to 2e-13.
    add("scaled 1..2e-13 (issue)", [1.0, 2e-1, 1.5e-3, 4e-6, 3e-9, 2e-13])
    add("(s+1)(s+1e-1)(s+1e-2)(s+1e-3)", poly_from_roots([-1, -0.1, -0.01, -0.001]))
    for k in range(8):
        n = R.randint(3, 9)
        mags = sorted((10 ** R.uniform(-13, 0) for _ in range(n)), reverse=True)
        coeffs = [1.0] + [m * R.choice((1, -1)) for m in mags]
        coeffs[-1] = 2e-13 * R.choice((1, -1)) if k % 2 == 0 else coeffs[-1]
        add(f"log-uniform coefficients {k}", coeffs)
    for k in range(3):
        n = R.randint(4, 7)
        add(f"graded roots {k}", poly_from_roots([-(10.0 ** (-R.uniform(0, 4))) for _ in range(n)]))
    # Random coefficients and random roots.
    for k in range(10):
        n = R.randint(2, 20)
        add(f"random coefficients {k} (degree {n})", [R.gauss(0, 1) for _ in range(n + 1)])
    for k in range(10):
        n = R.randint(2, 12)
        add(f"random roots {k} (degree {n})", poly_from_roots(random_roots(n, unstable=k % 3 == 0)))
    # Multiple, clustered and widely separated roots.
    add("(s+1)^2", [1.0, 2.0, 1.0])
    add("(s+1)^3", [1.0, 3.0, 3.0, 1.0])
    add("(s+1)^4", [1.0, 4.0, 6.0, 4.0, 1.0])
    add("(s+2)^2(s+3)", polymul([1.0, 4.0, 4.0], [1.0, 3.0]))
    add("(s^2+1)^2", [1.0, 0, 2.0, 0, 1.0])
    add("(s+0.1)^3", poly_from_roots([-0.1] * 3))
    add("cluster 1, 1.001, 0.999", poly_from_roots([-1, -1.001, -0.999]))
    add("(s+1e6)(s+1e-6)", poly_from_roots([-1e6, -1e-6]))
    add("(s+1e8)(s+1)(s+1e-8)", poly_from_roots([-1e8, -1, -1e-8]))
    add("Wilkinson 10", poly_from_roots([-k for k in range(1, 11)]))
    add("Chebyshev T10", [512.0, 0, -1280.0, 0, 1120.0, 0, -400.0, 0, 50.0, 0, -1.0])
    # Zero roots and extreme scales.
    add("s^3(s+1)", [1.0, 1.0, 0, 0, 0])
    add("s^2(s^2+2s+200)", [1.0, 2.0, 200.0, 0, 0])
    add("1e100 (s^2+3s+2)", [1e100, 3e100, 2e100])
    add("1e-100 (s^2+3s+2)", [1e-100, 3e-100, 2e-100])
    add("s^2+1e150", [1.0, 0, 1e150])
    add("(s+1e-150)(s+1)", poly_from_roots([-1e-150, -1]))
    add("1e-300 s^2 + s + 1", [1e-300, 1.0, 1.0])
    add("degree 1", [4.0, -2.0])
    add("s^2", [1.0, 0, 0])
    add("constant", [5.0])
    return cases


def tf_cases():
    cases = []

    def add(name, num, den, h=1e-3):
        cases.append({"name": name, "num": [float(x) for x in num], "den": [float(x) for x in den], "sample_time": h})

    p_num = [1.0, 2.0, 200.0, 0.0, 0.0]
    p_den = [1.0, 3.0, 301.0, 200.0, 10000.0]
    add("two-mass eq. (18)", p_num, p_den)
    for sigma in (1000.0, 100.0, 10.0, 1.0):
        add(f"sigma/(s+sigma) P, sigma = {sigma}", polymul([sigma], p_num), polymul([1.0, sigma], p_den))
    add("P P2 (control on mass 1)", polymul(p_num, [1.0, 100.0]), polymul(p_den, [1.0, 2.0, 200.0]))
    add("fig. 14 prefilter", polymul([1000.0], [1.0, 2.0, 200.0]), polymul([1.0, 1000.0], [1.0, 100.0]))
    add("static gain 2.5", [2.5], [1.0])
    add("static gain -3/2", [-3.0], [2.0])
    add("zero function", [0.0], [1.0, 1.0])
    # The hard cases.
    add("1/(s^4+1)", [1.0], [1.0, 0, 0, 0, 1.0])
    add("1/(s^6+1)", [1.0], [1.0, 0, 0, 0, 0, 0, 1.0])
    add("(s+1)/(s^8-1)", [1.0, 1.0], [1.0, 0, 0, 0, 0, 0, 0, 0, -1.0])
    add("1/(2s^4+2)", [1.0], [2.0, 0, 0, 0, 2.0])
    add("1/(s^4+16)", [1.0], [1.0, 0, 0, 0, 16.0])
    add("1/(s^4+s^2+1)", [1.0], [1.0, 0, 1.0, 0, 1.0])
    add("1/(s^10+1)", [1.0], [1.0] + [0.0] * 9 + [1.0])
    add("1/s^3", [1.0], [1.0, 0, 0, 0])
    add("1/(s^2+1e6)", [1.0], [1.0, 0, 1e6])
    add("1/(s^2+1)", [1.0], [1.0, 0, 1.0])
    add("1/(s(s+1))", [1.0], [1.0, 1.0, 0])
    add("1/s^2", [1.0], [1.0, 0, 0])
    add("1/(s-1)", [1.0], [1.0, -1.0])
    add("scaled den 1..2e-13", [2e-13], [1.0, 2e-1, 1.5e-3, 4e-6, 3e-9, 2e-13], h=1.0)
    # Lightly damped, biproper, non-minimum phase.
    for zeta in (0.01, 0.001):
        for order in (2, 4, 6):
            poles = []
            for k in range(order // 2):
                w = 3.0 * 5 ** k
                poles += [mp.mpc(-zeta * w, w * math.sqrt(1 - zeta * zeta)), mp.mpc(-zeta * w, -w * math.sqrt(1 - zeta * zeta))]
            den = poly_from_roots(poles)
            add(f"lightly damped zeta = {zeta}, order {order}", [den[-1]], den)
    for k in range(30):
        n = R.randint(1, 8)
        rel = R.randint(0, min(3, n))
        poles = random_roots(n, lo=-50.0, hi=-0.2)
        zeros = random_roots(n - rel, lo=-20.0, hi=20.0)
        gain = R.uniform(0.5, 20.0) * R.choice((1, -1))
        num = [gain * x for x in poly_from_roots(zeros)]
        den = poly_from_roots(poles)
        h = R.choice((1e-3, 1e-2, 1e-1))
        add(f"random stable {k} (order {n}, relative degree {rel})", num, den, h)
    for k in range(10):
        n = R.randint(8, 10)
        poles = random_roots(n, lo=-200.0, hi=-0.5)
        zeros = random_roots(R.randint(0, n), lo=-100.0, hi=100.0)
        add(f"random stable {30 + k} (order {n})", poly_from_roots(zeros), poly_from_roots(poles))
    for k in range(6):
        n = R.randint(2, 6)
        poles = random_roots(n, unstable=True)
        num = poly_from_roots(random_roots(R.randint(0, n - 1)))
        add(f"random unstable {k}", num, poly_from_roots(poles))
    return cases


def realise(num, den):
    """The controllable canonical form exactly as TransferFunction::to_state_space
    forms it in doubles (normalise by 1/den[0], C_i = b_i - b_0 a_i)."""
    num = strip_leading(num)
    den = strip_leading(den)
    k = 1.0 / den[0]
    a = [x * k for x in den]
    b = [x * k for x in num]
    n = len(a) - 1
    b = [0.0] * (n + 1 - len(b)) + b
    d = b[0]
    A = [[0.0] * n for _ in range(n)]
    for j in range(n):
        A[0][j] = -a[j + 1]
    for i in range(1, n):
        A[i][i - 1] = 1.0
    B = [[1.0 if i == 0 else 0.0] for i in range(n)]
    C = [[b[j + 1] - d * a[j + 1] for j in range(n)]]
    return {"a": A, "b": B, "c": C, "d": [[d]]}


def ss_cases():
    cases = []

    def add(name, a, b, c, d, h=1e-3):
        cases.append({"name": name, "a": a, "b": b, "c": c, "d": d, "sample_time": h})

    def orthogonal(n):
        cols = []
        for _ in range(n):
            v = [mp.mpf(R.gauss(0, 1)) for _ in range(n)]
            for u in cols:
                dot = sum(v[i] * u[i] for i in range(n))
                v = [v[i] - dot * u[i] for i in range(n)]
            nv = mp.sqrt(sum(x * x for x in v))
            cols.append([x / nv for x in v])
        return mp.matrix([[cols[j][i] for j in range(n)] for i in range(n)])

    def modal(poles):
        n = len(poles)
        A = [[0.0] * n for _ in range(n)]
        i = 0
        for p in poles:
            if mp.im(p) < 0:
                continue
            if mp.im(p) == 0:
                A[i][i] = float(mp.re(p))
                i += 1
            else:
                re, im = float(mp.re(p)), float(mp.im(p))
                A[i][i], A[i][i + 1], A[i + 1][i], A[i + 1][i + 1] = re, im, -im, re
                i += 2
        return A

    def rotate(A, B, C, scale_spread=1.0):
        """Q A Q^T with an orthogonal Q, optionally after a diagonal scaling."""
        n = len(A)
        Q = orthogonal(n)
        S = mp.diag([mp.mpf(scale_spread) ** (R.uniform(-1, 1)) for _ in range(n)])
        T = Q * S
        Ti = T ** -1
        Am = T * mp_of(A, n, n) * Ti
        Bm = T * mp_of(B, n, len(B[0]))
        Cm = mp_of(C, len(C), n) * Ti
        return to_rows(Am, n, n), to_rows(Bm, n, len(B[0])), to_rows(Cm, len(C), n)

    def rand_vec(n, m):
        return [[R.gauss(0, 1) for _ in range(m)] for _ in range(n)]

    # The two-mass plant from masses and springs, inputs [u, d].
    a = [[0.0, 1.0, 0.0, 0.0], [-200.0, -2.0, 100.0, 1.0], [0.0, 0.0, 0.0, 1.0], [100.0, 1.0, -100.0, -1.0]]
    add("two-mass, control on mass 2, acceleration", a, [[0, 0], [0, 0], [0, 0], [1.0, 1.0]], [a[3]], [[1.0, 1.0]])
    add("two-mass, control on mass 1, acceleration", a, [[0, 0], [1.0, 0], [0, 0], [0, 1.0]], [a[3]], [[0.0, 1.0]])
    add("two-mass, position output", a, [[0], [0], [0], [1.0]], [[0, 0, 1.0, 0]], [[0.0]])
    # Order 7: lightly damped and biproper, in modal form and rotated.
    z1 = 0.01
    light = [mp.mpc(-1)]
    for w in (1.0, 10.0, 100.0):
        light += [mp.mpc(-z1 * w, w * math.sqrt(1 - z1 * z1)), mp.mpc(-z1 * w, -w * math.sqrt(1 - z1 * z1))]
    fast = [mp.mpc(-x) for x in (1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0)]
    for name, poles, d in (("lightly damped", light, 0.0), ("biproper lightly damped", light, 2.0), ("biproper fast", fast, 1.0)):
        A = modal(poles)
        B = rand_vec(7, 1)
        C = [[R.gauss(0, 1) for _ in range(7)]]
        add(f"order 7 {name}, modal", A, B, C, [[d]], 1e-3)
        Ar, Br, Cr = rotate(A, B, C)
        add(f"order 7 {name}, rotated", Ar, Br, Cr, [[d]], 1e-3)
        Ar, Br, Cr = rotate(A, B, C, scale_spread=10.0)
        add(f"order 7 {name}, rotated and scaled", Ar, Br, Cr, [[d]], 1e-3)
        # Sampled slowly enough for the z-domain polynomials to be well conditioned.
        add(f"order 7 {name}, rotated, h = 0.02", Ar, Br, Cr, [[d]], 0.02)
    # Order 7 over a wide band (a real pole at 0.1, ζ = 0.01 up to 3000 or 10⁴ rad/s),
    # where Faddeev-LeVerrier's power sums lose most: rotated and mildly scaled.
    for top in (3000.0, 1e4):
        band = [mp.mpc(-0.1)]
        for w in (1.0, math.sqrt(top), top):
            band += [mp.mpc(-z1 * w, w * math.sqrt(1 - z1 * z1)), mp.mpc(-z1 * w, -w * math.sqrt(1 - z1 * z1))]
        for name, d in (("lightly damped", 0.0), ("biproper", 2.0)):
            Ar, Br, Cr = rotate(modal(band), rand_vec(7, 1), [[R.gauss(0, 1) for _ in range(7)]], 3.0)
            add(f"order 7 {name} to {top:g} rad/s, rotated and scaled", Ar, Br, Cr, [[d]], 1e-4)
    # Random dense systems, orders 1..10.
    for k in range(34):
        n = R.randint(1, 10)
        m = 1 if k % 6 else 2
        p = 1 if k % 4 else 2
        poles = random_roots(n, lo=-20.0, hi=-0.3, unstable=k % 5 == 0)
        A, B, C = rotate(modal(poles), rand_vec(n, m), [[R.gauss(0, 1) for _ in range(n)] for _ in range(p)], 3.0)
        D = [[R.choice((0.0, R.gauss(0, 1))) for _ in range(m)] for _ in range(p)]
        add(f"random dense {k} (order {n}, {m} in, {p} out)", A, B, C, D, R.choice((1e-3, 1e-2, 0.1)))
    # Companion forms that stall the unshifted QR, and nilpotent ones.
    for n in (3, 4, 6):
        A = [[0.0] * n for _ in range(n)]
        A[0][n - 1] = -1.0
        for i in range(1, n):
            A[i][i - 1] = 1.0
        add(f"companion of s^{n}+1", A, [[1.0]] + [[0.0]] * (n - 1), [[0.0] * (n - 1) + [1.0]], [[0.0]])
    nil = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    add("1/s^3 (nilpotent companion)", nil, [[1.0], [0.0], [0.0]], [[0.0, 0.0, 1.0]], [[0.0]])
    add("undamped oscillator w = 1000", [[0.0, -1e6], [1.0, 0.0]], [[1.0], [0.0]], [[0.0, 1.0]], [[0.0]])
    add("undamped oscillator w = 1, Tustin", [[0.0, -1.0], [1.0, 0.0]], [[1.0], [0.0]], [[0.0, 1.0]], [[0.0]], 1e-3)
    add("integrator", [[0.0]], [[1.0]], [[1.0]], [[0.0]], 0.2)
    add("static, 2 in 1 out", [], [], [[], ], [[2.5, -1.0]])
    add("static 1x1", [], [], [[]], [[2.5]])
    add("uncontrollable mode", [[-1.0, 0, 0], [0, -2.0, 0], [0, 0, -3.0]], [[1.0], [0.0], [1.0]], [[1.0, 1.0, 0.0]], [[0.0]])
    return cases


# ---------------------------------------------------------------- references


def polynomial_reference(case):
    case["roots"] = reference_roots(case["coefficients"])
    return case


def tf_reference(case):
    num, den, h = case["num"], case["den"], case["sample_time"]
    case["poles"] = reference_roots(den)
    case["zeros"] = reference_roots(num) if any(x != 0 for x in num) else []
    poles_mp = [mp.mpc(*p["value"]) for p in case["poles"]]
    # The verdict from the 60-digit roots (not the rounded ones).
    exact_poles = []
    dd = strip_leading(den)
    if len(dd) > 1:
        z = 0
        while dd[-1] == 0.0:
            dd = dd[:-1]
            z += 1
        exact_poles = [mp.mpc(0)] * z
        if len(dd) > 1:
            exact_poles += nonzero_roots(dd)
    case["stability"] = verdict_continuous(exact_poles)
    ws = frequencies(poles_mp)
    case["frequency_response"] = []
    for w in ws:
        s = mp.mpc(0, w)
        g = mpoly_eval(num, s) / mpoly_eval(den, s)
        case["frequency_response"].append({"omega": w, "value": cpx(g), "scale": float(horner_scale(num, den, s))})
    d0 = mp.mpf(den[-1])
    case["dc_gain"] = float(mp.mpf(num[-1]) / d0) if d0 != 0 else None
    case["realisation"] = realise(num, den)
    sys_ = case["realisation"]
    n = len(sys_["a"])
    A, B, C, D = mp_of(sys_["a"], n, n), mp_of(sys_["b"], n, 1), mp_of(sys_["c"], 1, n), mp_of(sys_["d"], 1, 1)
    case["realisation_response"] = [
        {"omega": w, "response": ss_response(A, B, C, D, mp.mpc(0, w), n, 1, 1)} for w in ws
    ]
    dws = discrete_frequencies(h, poles_mp)
    hold = holds(sys_["a"], sys_["b"], sys_["c"], sys_["d"], h)
    for key in ("zoh", "foh", "tustin"):
        case[key] = discrete_block(hold[key], h, dws)
    return case


def discrete_frequencies(h, poles):
    nyq = math.pi / h
    ws = [float("%.6g" % (f * nyq)) for f in (1e-3, 0.01, 0.1, 0.37, 0.8)]
    out = []
    for w in ws:
        if all(abs(mp.mpc(0, w) - p) > 1e-6 * max(1, abs(p)) for p in poles):
            out.append(w)
    return out


def ss_reference(case):
    a, b, c, d, h = case["a"], case["b"], case["c"], case["d"], case["sample_time"]
    n, p = len(a), len(c)
    m = len(d[0])
    A, B, C, D = mp_of(a, n, n), mp_of(b, n, m), mp_of(c, p, n), mp_of(d, p, m)
    poles, E = eigen(a)
    case["poles"] = poles
    case["stability"] = verdict_continuous(E)
    ws = frequencies(E)
    case["frequency_response"] = [{"omega": w, "response": ss_response(A, B, C, D, mp.mpc(0, w), n, m, p)} for w in ws]
    singular = n > 0 and any(abs(e) < mp.mpf(10) ** -30 for e in E)
    case["dc_gain"] = None if singular else ss_response(A, B, C, D, mp.mpf(0), n, m, p)
    # Exact transfer functions per channel, for the conversion's achievable accuracy.
    conv = []
    for i in range(p):
        row = []
        for j in range(m):
            if n == 0:
                row.append([float(abs(D[i, j])) for _ in ws])
                continue
            num, den = exact_tf(A, B[:, j], C[i, :], D[i, j], n)
            row.append([float(horner_scale(num, den, mp.mpc(0, w))) for w in ws])
        conv.append(row)
    case["tf_scale"] = conv
    hold = holds(a, b, c, d, h)
    dws = discrete_frequencies(h, E)
    for key in ("zoh", "foh", "tustin"):
        case[key] = discrete_block(hold[key], h, dws)
    return case


def main():
    polys = [polynomial_reference(c) for c in polynomial_cases()]
    tfs = [tf_reference(c) for c in tf_cases()]
    sss = [ss_reference(c) for c in ss_cases()]
    doc = {
        "generator": "crates/eccentric-design/tests/golden/lti_golden.py",
        "mpmath": mp.__version__,
        "digits": mp.mp.dps,
        "marginal_tolerance": TAU,
        "polynomials": polys,
        "transfer_functions": tfs,
        "state_spaces": sss,
    }
    print(
        f"{len(polys)} polynomials, {len(tfs)} transfer functions, {len(sss)} state spaces",
        file=sys.stderr,
    )
    json.dump(doc, sys.stdout, indent=None, separators=(",", ":"), allow_nan=False)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
