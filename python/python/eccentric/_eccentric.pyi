"""Type stubs of the native module ``eccentric._eccentric`` (use the package
``eccentric``). Units are SI: s, rad, rad/s, N m, kg m²."""

from typing import Any, Dict, List, Literal, Optional, Sequence, Tuple

__version__: str

Mode = Literal["predictor", "compensator"]
FaultKind = Literal["not_finite", "out_of_range", "jump", "result"]

class Compensator:
    """Every compensator: its telemetry as attributes, its mode, its trigger."""

    @property
    def mode(self) -> Mode:
        """``"predictor"`` (learn, do not act; the AEC's s = 0) or ``"compensator"``
        (s = 1); from the next ``update`` on. Ignored by compensators without one."""
    @mode.setter
    def mode(self, mode: Mode) -> None: ...
    @property
    def signals(self) -> List[Tuple[str, str, str]]:
        """``[(name, unit, description), …]`` of the telemetry, in the core's order."""
    @property
    def fields(self) -> List[str]:
        """State fields readable as attributes besides the telemetry."""
    @property
    def trigger(self) -> Tuple[Literal["period", "angle"], float]:
        """``("period", h)`` (call every h seconds) or ``("angle", Δθ)`` (every Δθ rad)."""
    def telemetry(self) -> Dict[str, float]:
        """``{name: value}`` of every telemetry signal after the last update."""
    def reset(self) -> None:
        """Back to the initial state (the mode is kept)."""
    def __getattr__(self, name: str) -> Any: ...

class VelocityCompensator(Compensator):
    def update(
        self, velocity_ref: float, acceleration_ref: float, position: float, velocity: float
    ) -> float:
        """One sample: reference v_d (rad/s) and dv_d/dt (rad/s²), measured angle x (rad,
        unwrapped) and velocity v (rad/s). Returns the command u (N m) to hold until the
        next sample."""

class OutputCompensator(Compensator):
    def update(self, output: float, phase: float, frequency: float) -> float:
        """One sample: measured output y (before the new command acts), the
        disturbance's phase α_d (rad) and frequency ω_d (rad/s). Returns the command u."""

class Aec(VelocityCompensator):
    """Adaptive eccentricity compensator (Canudas de Wit & Praly 2000, eqs. (26)–(30))."""

    disturbance_estimate: float
    """ẑ1 (N m), the estimate of d(x)."""
    theta_hat: float
    """θ̂, the estimate of ω² (dimensionless)."""
    z2_hat: float
    """ẑ2 (N m), the quadrature estimate."""
    v_hat: float
    """v̂ (rad/s), the observer's velocity."""
    s: float
    """The mode as the paper's s (0 or 1)."""
    z1_hat: float
    """ẑ1 (N m) (the same value as ``disturbance_estimate``)."""
    phi_hat: float
    """φ̂ = θ̂ − (Jγ/2) v² ẑ2, the adaptation state (eq. (25))."""
    fault: float
    """1.0 if the last sample was refused (its last good command held), else 0.0."""
    faults: float
    """Samples refused so far."""
    fault_kind: Optional[FaultKind]
    """Why the last refused sample was refused (``None`` until one is)."""
    def __init__(
        self,
        *,
        inertia: float,
        kv: float,
        k0: float,
        k1: float,
        gamma: float,
        sample_time: float,
        substeps: int = 1,
        theta_hat0: float = 0.0,
        z1_hat0: float = 0.0,
        z2_hat0: float = 0.0,
        reversal_speed: Optional[float] = None,
        freeze_adaptation: bool = False,
        flip_on_reversal: bool = False,
        mode: Mode = "predictor",
    ) -> None:
        """J (kg m²), k_v (N m s/rad), k0 (N m s/rad), k1 (N m/rad), γ (1/(N² m² rad)),
        h (s), RK4 steps a sample; initial θ̂, ẑ1 (N m), ẑ2 (N m); the reversal band
        (rad/s) for plants whose disturbance follows sign(v)."""

class Pi(VelocityCompensator):
    """PI / P velocity regulator, u = sat(J dv_d/dt + kp e + ki ∫e dt), e = v_d − v."""

    integral: float
    """The integral term (N m)."""
    saturated: float
    """1.0 if the last command was clamped, else 0.0."""
    fault: float
    """1.0 if the last sample was refused (its last good command held), else 0.0."""
    faults: float
    """Samples refused so far."""
    fault_kind: Optional[FaultKind]
    """Why the last refused sample was refused (``None`` until one is)."""
    def __init__(
        self,
        *,
        kp: float,
        ki: float,
        sample_time: float,
        inertia: float = 0.0,
        output_limit: float = ...,
    ) -> None:
        """kp (N m s/rad), ki (N m/rad), h (s), feedforward inertia (kg m²; 0: none),
        output limit (N m; infinite by default)."""

class FrictionFeedforward(VelocityCompensator):
    """LuGre friction feedforward F̂(v_d) (AEC paper, eqs. (43)–(44)); reads only v_d."""

    friction_feedforward: float
    """F̂ (N m)."""
    eta_hat: float
    """The predicted bristle deflection η̂ (rad)."""
    feedforward_fault: float
    """1.0 if the last reference was refused (not finite), else 0.0."""
    feedforward_faults: float
    """References refused so far."""
    feedforward_fault_kind: Optional[FaultKind]
    """Why the last refused reference was refused (``None`` until one is)."""
    def __init__(
        self,
        *,
        sigma0: float,
        sigma1: float,
        sigma2: float,
        coulomb: float,
        sample_time: float,
        static_friction: Optional[float] = None,
        stribeck_velocity: Optional[float] = None,
    ) -> None:
        """σ0 (N m/rad), σ1 (N m s/rad), σ2 (N m s/rad), F_C (N m), h (s); optionally the
        Stribeck curve F_S (N m), v0 (rad/s)."""

class Repetitive(VelocityCompensator):
    """Position-domain repetitive compensator (Wu, She & Cai); call every Δθ of rotation."""

    u_tilde: float
    """ũ (rad/s), the outer loop's command."""
    memory: float
    """m (rad/s), the repetitive memory."""
    d_hat: float
    """d̂ = ω − ũ(previous) (rad/s)."""
    interval: float
    """τ (s), the predicted time to the next sample."""
    phi: float
    """e^(Aτ)."""
    guarded: float
    """1.0 if the A3 guard acted at the last sample."""
    guard_count: int
    """Samples at which the A3 guard acted."""
    samples: int
    """Samples processed."""
    fault: float
    """1.0 if the last sample was refused (its last good command held), else 0.0."""
    faults: float
    """Samples refused so far."""
    fault_kind: Optional[FaultKind]
    """Why the last refused sample was refused (``None`` until one is)."""
    def __init__(
        self,
        *,
        inertia: float,
        damping: float,
        input_gain: float,
        period_samples: int,
        period: float = ...,
        k1_bar: Sequence[float] = (),
        k2: Sequence[float] = (),
        inner_loop: Literal["nonlinear", "linear"] = "nonlinear",
        interval: Literal["held_speed", "exact"] = "held_speed",
        min_speed: float = 0.01,
        standard_speed: Optional[float] = None,
        output_limit: float = ...,
    ) -> None:
        """J (kg m²), D (N m s/rad), B_u; L samples per period (rad, 2π by default); the
        K̄1 and K2 coefficients; the inner loop; ω_min or ω0 (rad/s); |u| limit."""

class Afc(OutputCompensator):
    """Adaptive feedforward cancellation with an augmented error (Guo & Bodson)."""

    theta_c: float
    """θ_c, the cosine coefficient."""
    theta_s: float
    """θ_s, the sine coefficient."""
    adaptation_error: float
    """The error adapted on (e_a, or y for the gradient)."""
    wf_c: float
    """w_F,c, the filtered regressor (adaptive form)."""
    wf_s: float
    """w_F,s (adaptive form)."""
    estimate: float
    """P̂[ū] (adaptive form)."""
    u_bar: float
    """ū, the law's output (before any prefilter)."""
    omega_d: float
    """ω_d (rad/s) of the last sample."""
    step: float
    """κ ≈ g h, the step of the last sample (adaptive form)."""
    x_c1: float
    """x_c,1, the LTV state (ltv form)."""
    x_c2: float
    """x_c,2 (ltv form)."""
    b_1: float
    """B = R w_F, first entry (ltv form)."""
    b_2: float
    """B, second entry (ltv form)."""
    fault: float
    """1.0 if the last sample was refused (its last good command held), else 0.0."""
    faults: float
    """Samples refused so far."""
    fault_kind: Optional[FaultKind]
    """Why the last refused sample was refused (``None`` until one is)."""
    prefilter_fault: float
    """1.0 if the prefilter refused the last command (with a prefilter), else 0.0."""
    prefilter_faults: float
    """Commands the prefilter refused so far (with a prefilter)."""
    prefilter_fault_kind: Optional[FaultKind]
    """Why the prefilter last refused a command (with a prefilter)."""
    def __init__(
        self,
        *,
        plant_num: Sequence[float],
        plant_den: Sequence[float],
        gain: float,
        sample_time: float,
        algorithm: Literal["augmented_error", "gradient"] = "augmented_error",
        form: Literal["adaptive", "ltv"] = "adaptive",
        regressor_discretization: Literal["foh", "zoh", "tustin"] = "foh",
        command_lead: Optional[float] = None,
        theta0: Tuple[float, float] = (0.0, 0.0),
        prefilter_num: Optional[Sequence[float]] = None,
        prefilter_den: Optional[Sequence[float]] = None,
        prefilter_discretization: Literal["foh", "zoh", "tustin"] = "tustin",
    ) -> None:
        """P̂(s) = num/den (highest power first), g, h (s), the law and form, the lead ℓ
        (s; h/2 by default), θ(0), an optional prefilter P̂2⁻¹(s)."""

class LookupTable(VelocityCompensator):
    """Lookup-table anticogging as ODrive and moteus ship it: u = C[e] + t(x + v ℓ), the
    table's entry at the measured angle added to an inner speed loop's command. Its
    attributes are its own, then the inner loop's (a ``Pi``'s: ``integral``,
    ``saturated``, its fault record)."""

    table_value: float
    """t(x) (N m), the table value added to the last command."""
    table_fault: float
    """1.0 if the table refused the last sample (a non-finite or implausible angle or
    speed: its last good command held, the inner loop not run), else 0.0."""
    table_faults: float
    """Samples the table refused so far."""
    table_fault_kind: Optional[FaultKind]
    """Why the table refused its last refused sample (``None`` until one is)."""
    table_bin: float
    """The entry read at the last sample (the left one of a linear read)."""
    integral: float
    """The inner PI's integral term (N m)."""
    saturated: float
    """1.0 if the inner PI's command was clamped."""
    fault: float
    """1.0 if the last sample was refused (its last good command held), else 0.0."""
    faults: float
    """Samples refused so far."""
    fault_kind: Optional[FaultKind]
    """Why the last refused sample was refused (``None`` until one is)."""
    def __init__(
        self,
        *,
        table: Sequence[float],
        inner: VelocityCompensator,
        interpolation: Literal["truncate", "nearest", "linear"] = "truncate",
        period: float = ...,
        offset: float = 0.0,
        lead: float = 0.0,
    ) -> None:
        """N entries t_i (N m, the compensating torque ≈ −d(x_i)); a copy of ``inner``
        (its state and mode now); ODrive's ``"truncate"`` read, ``"nearest"``, or
        moteus's ``"linear"``; the period P (rad, 2π), entry 0's angle x_0 (rad), the
        read lead ℓ (s)."""

class HarmonicAfc(VelocityCompensator):
    """Adaptive feedforward cancellation per order k of the shaft angle (α_k = k x,
    ω_k = k v) behind a PI: u = C[e] − Σ Re(ĉ_k Q e^{jα_k}), ĉ_k = a_k − j b_k. Besides
    the attributes below, ``a_<k>`` and ``b_<k>`` (N m) for each configured order k."""

    afc_feedforward: float
    """The feedforward added to the last command (N m)."""
    afc_error: float
    """y = v_m − v_d (rad/s), the error adapted on."""
    afc_fault: float
    """1.0 if the AFC refused the last sample (any non-finite or implausible input: its
    last good command held, the coefficients and the inner loop untouched), else 0.0."""
    afc_faults: float
    """Samples the AFC refused so far."""
    afc_fault_kind: Optional[FaultKind]
    """Why the AFC refused its last refused sample (``None`` until one is)."""
    afc_rate: float
    """g_eff = min(g, gain_per_radian |v|) (1/s) of the last sample."""
    integral: float
    """The inner PI's integral term (N m)."""
    saturated: float
    """1.0 if the inner PI's command was clamped."""
    fault: float
    """1.0 if the last sample was refused (its last good command held), else 0.0."""
    faults: float
    """Samples refused so far."""
    fault_kind: Optional[FaultKind]
    """Why the last refused sample was refused (``None`` until one is)."""
    def __init__(
        self,
        *,
        orders: Sequence[int],
        inner: Pi,
        inertia: float,
        gain: float,
        velocity: Literal["exact", "difference"] = "exact",
        design: Literal["sampled", "continuous"] = "sampled",
        hold: Literal["interval_average", "plain"] = "interval_average",
        gain_per_radian: float = ...,
        amplitude_limit: float = ...,
    ) -> None:
        """1–16 distinct orders; a copy of the PI the loop model is taken from; J of the
        rotor (kg m²); g (1/s, g × len(orders) ≤ kp/J); how the speed is measured; the
        design model; the hold compensation; the rate per radian (1/rad) and the
        amplitude limit per order (N m), both infinite by default."""

def run(
    source: str,
    is_path: bool,
    origin: str,
    out: Optional[str] = None,
    figure: Literal["png", "none"] = "png",
) -> Tuple[
    List[Tuple[str, List[str], List[bytearray]]],
    str,
    List[Tuple[str, Optional[Tuple[float, str]]]],
]: ...
def check(source: str, is_path: bool, origin: str) -> None: ...
def toml_from_dict(scenario: Dict[str, Any]) -> str: ...
def sweep_points(
    text: str,
    origin: str,
    axes: List[Tuple[str, Any]],
    seeds: Optional[int] = None,
    shard: Optional[Tuple[int, int]] = None,
) -> Tuple[List[str], List[str], List[Tuple[int, List[Any], Optional[int]]]]: ...
def sweep_point_rows(
    text: str,
    origin: str,
    index: int,
    assignments: List[Tuple[str, Any]],
    seed: Optional[int] = None,
) -> List[Dict[str, Any]]: ...
def sweep_point_text(
    text: str, assignments: List[Tuple[str, Any]], seed: Optional[int] = None
) -> str: ...
def identify(
    path: str,
    *,
    position: str,
    torque: str,
    velocity: Optional[str] = None,
    time: Optional[str] = None,
    sample_time: Optional[float] = None,
    torque_constant: float = 1.0,
    unit: str = ...,
    inertia: Optional[float] = None,
    counts_per_rev: Optional[float] = None,
    orders: Optional[List[int]] = None,
    max_order: int = 60,
    alpha: float = 0.01,
    conditions: List[str] = ...,
    compare: Optional[str] = None,
    from_: Optional[float] = None,
    to: Optional[float] = None,
    skip_bad_rows: bool = False,
    aec: bool = True,
    bins: int = 3600,
    export: List[str] = ...,
    reference: Optional[str] = None,
    out: Optional[str] = None,
    source: Optional[str] = None,
) -> str: ...
