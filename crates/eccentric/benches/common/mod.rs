//! Setups shared by the criterion benchmarks and the instruction counter
//! (`examples/instructions.rs`), so that both measure the same thing.

use eccentric::aec::{AecConfig, AecState};
use eccentric::afc::{AfcConfig, AfcParams, Algorithm};
use eccentric::filter::{StateSpaceFilter, StateSpaceParams};
use eccentric::harmonic_afc::{
    Design, HarmonicAfcConfig, HarmonicAfcParams, HoldCompensation, LoopModel, VelocityMeasurement,
};
use eccentric::lookup_table::{Interpolation, LookupTable, LookupTableConfig, LookupTableParams};
use eccentric::pi::{PiConfig, PiParams};
use eccentric::{Compensator, Float, Measurement, Mode, Setpoint, VelocityInput};

/// Criterion's measurement by the CPU time of the benchmarking thread
/// (`CLOCK_THREAD_CPUTIME_ID`, through the `cpu-time` crate) instead of the wall clock:
/// the build machine is shared, and time during which another process holds the core
/// is not the update's. What remains of the load (caches, frequency) still shows.
pub struct ThreadCpuTime {
    wall: criterion::measurement::WallTime,
}

impl Default for ThreadCpuTime {
    fn default() -> Self {
        Self {
            wall: criterion::measurement::WallTime,
        }
    }
}

impl criterion::measurement::Measurement for ThreadCpuTime {
    type Intermediate = cpu_time::ThreadTime;
    type Value = std::time::Duration;

    fn start(&self) -> Self::Intermediate {
        cpu_time::ThreadTime::now()
    }
    fn end(&self, i: Self::Intermediate) -> Self::Value {
        i.elapsed()
    }
    fn add(&self, v1: &Self::Value, v2: &Self::Value) -> Self::Value {
        *v1 + *v2
    }
    fn zero(&self) -> Self::Value {
        std::time::Duration::ZERO
    }
    fn to_f64(&self, value: &Self::Value) -> f64 {
        value.as_nanos() as f64
    }
    fn formatter(&self) -> &dyn criterion::measurement::ValueFormatter {
        // The same units as the wall clock's (ns, µs, …).
        criterion::measurement::Measurement::formatter(&self.wall)
    }
}

/// The criterion of the benchmarks: CPU time.
pub type Bench = criterion::Criterion<ThreadCpuTime>;

/// A criterion measuring CPU time.
pub fn criterion() -> Bench {
    criterion::Criterion::default().with_measurement(ThreadCpuTime::default())
}

/// `n` samples of the AEC in closed loop on the paper's rigid plant
/// `J dv/dt = u + 0.1 cos(0.2 x)` (integrated in f64 by 10 Euler substeps a sample),
/// tracking `20 cos(1.5 t)`, recorded after `warm` samples: the state at the start of
/// the record and the inputs the compensator saw. Replaying them from that state
/// repeats the closed loop exactly, without the plant's cost (an open-loop input makes
/// the observer diverge within seconds, and the update would then be timed on
/// infinities).
pub fn aec_closed_loop<T: Float>(
    config: &AecConfig<T>,
    warm: usize,
    n: usize,
) -> (AecState<T>, Vec<VelocityInput<T>>) {
    let mut state = AecState::new(T::zero());
    config.set_mode(&mut state, Mode::Compensator);
    let (j, h) = (0.0022, 1e-3);
    let (mut x, mut v) = (0.0f64, 20.0f64);
    let mut start = state;
    let mut inputs = Vec::with_capacity(n);
    for k in 0..warm + n {
        let t = k as f64 * h;
        let input = VelocityInput::new(
            Setpoint {
                velocity: T::of(20.0 * (1.5 * t).cos()),
                acceleration: T::of(-30.0 * (1.5 * t).sin()),
            },
            Measurement {
                position: T::of(x),
                velocity: T::of(v),
            },
        );
        if k == warm {
            start = state;
        }
        if k >= warm {
            inputs.push(input);
        }
        let u = config.update(&mut state, input).as_f64();
        for _ in 0..10 {
            let a = (u + 0.1 * (0.2 * x).cos()) / j;
            x += v * h / 10.0;
            v += a * h / 10.0;
        }
    }
    (start, inputs)
}

/// A stable order-N filter: a chain of lightly damped first-order sections.
pub fn filter<T: Float, const N: usize>(d: f64) -> StateSpaceFilter<T, N> {
    padded_filter(N, d)
}

/// The chain of [`filter`] of order `order`, padded with zeros to `N` states, as the
/// laboratory pads a sampled plant estimate to its fixed order.
pub fn padded_filter<T: Float, const N: usize>(order: usize, d: f64) -> StateSpaceFilter<T, N> {
    let mut p = StateSpaceParams::<T, N>::default();
    for i in 0..order {
        p.a[i][i] = T::of(0.999 - 0.001 * i as f64);
        if i > 0 {
            p.a[i][i - 1] = T::of(0.01);
        }
        p.c[i] = T::of(0.1);
    }
    p.b[0] = T::one();
    p.d = T::of(d);
    StateSpaceFilter::new(p).unwrap()
}

pub fn afc_config<T: Float, const N: usize>() -> AfcConfig<T, N> {
    afc_config_padded(N)
}

/// [`afc_config`] with filters of order `order` padded to `N` states.
pub fn afc_config_padded<T: Float, const N: usize>(order: usize) -> AfcConfig<T, N> {
    AfcConfig::new(AfcParams {
        plant_estimate: padded_filter(order, 0.0),
        regressor_estimate: padded_filter(order, 0.002),
        gain: T::of(100.0),
        sample_time: T::of(1e-3),
        algorithm: Algorithm::AugmentedError,
        command_lead: T::of(0.5e-3),
    })
    .unwrap()
}

pub fn afc_inputs<T: Float>() -> Vec<(T, T, T)> {
    (0..1000)
        .map(|k| {
            let t = f64::from(k) * 1e-3;
            let alpha = 18.0 * t - 2.4 * (6.0 * t).sin();
            (
                T::of(0.1 * (25.0 * t).sin()),
                T::of(alpha.rem_euclid(std::f64::consts::TAU)),
                T::of(18.0 - 14.4 * (6.0 * t).cos()),
            )
        })
        .collect()
}

/// The repetitive compensator of the benchmarks: the paper's plant, `L = 36`, a 12-tap
/// `K̄1` (the least-squares design's shape), the given `K2` and inner loop.
pub fn repetitive_config<T: Float>(
    inner_loop: eccentric::repetitive::InnerLoop<T>,
    k2: &[f64],
) -> eccentric::repetitive::RepetitiveConfig<T, Vec<T>> {
    use eccentric::repetitive::{FirstOrderModel, RepetitiveConfig, RepetitiveParams};
    let k1_bar: Vec<T> = [
        -0.3820, -0.1459, -0.0557, -0.0213, -0.0081, -0.0031, -0.0012, -0.0005, -0.0002, -0.0001,
        -0.00003, -0.00001,
    ]
    .iter()
    .map(|&x| T::of(x))
    .collect();
    RepetitiveConfig::new(RepetitiveParams {
        model: FirstOrderModel::from_physical(T::of(0.1), T::one(), T::one()),
        sample_angle: T::of(core::f64::consts::TAU / 36.0),
        period_samples: 36,
        k1_bar,
        k2: k2.iter().map(|&x| T::of(x)).collect(),
        inner_loop,
        output_limit: T::infinity(),
    })
    .unwrap()
}

/// A periodic speed ripple at 20 rad/s, one sample per `2π/36` of rotation.
pub fn repetitive_inputs<T: Float>() -> Vec<VelocityInput<T>> {
    let dtheta = core::f64::consts::TAU / 36.0;
    (0..360)
        .map(|i| {
            let theta = f64::from(i) * dtheta;
            VelocityInput::new(
                Setpoint {
                    velocity: T::of(20.0),
                    acceleration: T::zero(),
                },
                Measurement {
                    position: T::of(theta),
                    velocity: T::of(20.0 + 0.2 * theta.sin() + 0.05 * (3.0 * theta).cos()),
                },
            )
        })
        .collect()
}

/// The PI regulator the incumbents (lookup table, harmonic AFC) run over: Table I's
/// inertia, 50 and 400 rad/s corners, 1 ms.
pub fn incumbent_pi_params<T: Float>() -> PiParams<T> {
    let j = T::of(0.0022);
    PiParams {
        kp: j * T::of(50.0),
        ki: j * T::of(400.0),
        inertia: j,
        sample_time: T::of(1e-3),
        output_limit: T::of(1.0),
    }
}

/// 1000 samples of a speed ramp from 10 rad/s at 40 rad/s², with a 12th-order ripple
/// on the measured speed.
pub fn incumbent_inputs<T: Float>() -> Vec<VelocityInput<T>> {
    (0..1000)
        .map(|k| {
            let t = f64::from(k) * 1e-3;
            let v = 10.0 + 40.0 * t;
            let x = 10.0 * t + 20.0 * t * t;
            VelocityInput {
                setpoint: Setpoint {
                    velocity: T::of(v),
                    acceleration: T::of(40.0),
                },
                measurement: Measurement {
                    position: T::of(x),
                    velocity: T::of(v + 0.01 * (12.0 * x).cos()),
                },
            }
        })
        .collect()
}

/// A 12th-order cogging table of `n` entries a revolution.
pub fn cogging_table<T: Float>(n: usize) -> Vec<T> {
    (0..n)
        .map(|i| T::of(0.02 * (12.0 * i as f64 * core::f64::consts::TAU / n as f64).cos()))
        .collect()
}

/// ODrive's table: 3600 entries, read by truncation, over the PI.
pub fn lookup_truncate<T: Float>() -> LookupTableConfig<PiConfig<T>, Vec<T>, T> {
    LookupTableConfig::new(
        PiConfig::new(incumbent_pi_params::<T>()).unwrap(),
        LookupTable::new(
            cogging_table::<T>(3600),
            LookupTableParams::firmware(Interpolation::Truncate),
        )
        .unwrap(),
    )
}

/// moteus's table: 1024 entries, read by linear interpolation one sample ahead, over the PI.
pub fn lookup_linear<T: Float>() -> LookupTableConfig<PiConfig<T>, Vec<T>, T> {
    LookupTableConfig::new(
        PiConfig::new(incumbent_pi_params::<T>()).unwrap(),
        LookupTable::new(
            cogging_table::<T>(1024),
            LookupTableParams::latency_compensated(Interpolation::Linear, T::of(1e-3)),
        )
        .unwrap(),
    )
}

/// The harmonic AFC at orders 12, 18 and 36 over the PI.
pub fn harmonic_afc<T: Float>() -> HarmonicAfcConfig<PiConfig<T>, T, 4> {
    let p = incumbent_pi_params::<T>();
    HarmonicAfcConfig::new(
        PiConfig::new(p).unwrap(),
        &[12, 18, 36],
        HarmonicAfcParams {
            model: LoopModel::from_pi(&p, p.inertia, VelocityMeasurement::Exact),
            design: Design::Sampled,
            hold: HoldCompensation::IntervalAverage,
            gain: T::of(16.0),
            gain_per_radian: T::one(),
            amplitude_limit: T::one(),
        },
    )
    .unwrap()
}
