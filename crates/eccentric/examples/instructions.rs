//! Instructions per `update` of each compensator, for valgrind's callgrind.
//!
//! `instructions NAME` runs `N` updates of the compensator `NAME` inside the function
//! `measure`, after building it and its inputs outside; `instructions --list` prints the
//! names. `.ci/instructions` runs each under
//! `valgrind --tool=callgrind --toggle-collect=*measure*`, so that only the updates (and
//! the loop around them, the `harness` entry) are counted, divides by `N` and compares
//! with `.ci/instructions.baseline`. The count is deterministic: it does not depend on
//! the machine's load, unlike a timing.

use eccentric::aec::{AecConfig, AecParams, Integrator};
use eccentric::afc::{AfcState, LtvConfig, LtvState};
use eccentric::friction::{
    FrictionFeedforwardConfig, FrictionFeedforwardParams, FrictionFeedforwardState, LuGreParams,
};
use eccentric::harmonic_afc::HarmonicAfcState;
use eccentric::lookup_table::LookupTableState;
use eccentric::pi::{PiConfig, PiParams, PiState};
use eccentric::repetitive::{InnerLoop, IntervalModel, RepetitiveState};
use eccentric::{AfcInput, Compensator, Float, Measurement, Setpoint, VelocityInput};
use std::hint::black_box;

#[path = "../benches/common/mod.rs"]
#[allow(dead_code)]
mod common;

/// Updates counted per run.
pub const N: usize = 10_000;

/// Runs `f(k)` for `k` in `0..N`: the only function whose instructions are counted.
#[inline(never)]
fn measure(f: &mut dyn FnMut(usize) -> f64) -> f64 {
    let mut acc = 0.0;
    for k in 0..N {
        acc += f(black_box(k));
    }
    acc
}

fn aec<T: Float>(integrator: Integrator) -> f64 {
    let config = AecConfig::new(AecParams::<T>::paper_simulation())
        .unwrap()
        .with_integrator(integrator);
    let (start, inputs) = common::aec_closed_loop(&config, 2000, 1000);
    let mut state = start;
    let r = measure(&mut |k| {
        let i = k % inputs.len();
        if i == 0 {
            state = start;
        }
        config.update(&mut state, inputs[i]).as_f64()
    });
    assert_eq!(state.fault.count, 0, "the replayed loop must stay healthy");
    r
}

fn pi<T: Float>() -> f64 {
    let j = T::of(0.0022);
    let config = PiConfig::new(PiParams {
        kp: j * T::of(50.0),
        ki: j * T::of(400.0),
        inertia: j,
        sample_time: T::of(1e-3),
        output_limit: T::of(1.0),
    })
    .unwrap();
    let mut state = PiState::default();
    let input = VelocityInput::new(
        Setpoint {
            velocity: T::of(20.0),
            acceleration: T::zero(),
        },
        Measurement {
            position: T::zero(),
            velocity: T::of(19.5),
        },
    );
    measure(&mut |_| config.update(&mut state, input).as_f64())
}

fn afc<T: Float, const N_: usize>(ltv: bool) -> f64 {
    afc_padded::<T, N_>(N_, ltv)
}

/// The AFC with its filters of order `order` padded to `N_` states, as the laboratory
/// runs a plant estimate of low order in its filters of order `AFC_MAX_ORDER`.
fn afc_padded<T: Float, const N_: usize>(order: usize, ltv: bool) -> f64 {
    let config = common::afc_config_padded::<T, N_>(order);
    let inputs = common::afc_inputs::<T>();
    let input = |k: usize| {
        let (y, a, w) = inputs[k % inputs.len()];
        AfcInput::new(y, a, w)
    };
    if ltv {
        let config = LtvConfig::new(config);
        let mut state = LtvState::<T, N_>::new([T::zero(); 2]);
        measure(&mut |k| config.update(&mut state, input(k)).as_f64())
    } else {
        let mut state = AfcState::<T, N_>::default();
        measure(&mut |k| config.update(&mut state, input(k)).as_f64())
    }
}

fn repetitive<T: Float>(inner_loop: InnerLoop<T>, k2: &[f64]) -> f64 {
    let config = common::repetitive_config(inner_loop, k2);
    let mut state = RepetitiveState::new(&config, vec![T::zero(); config.state_len()]).unwrap();
    let inputs = common::repetitive_inputs::<T>();
    measure(&mut |k| config.update(&mut state, inputs[k % inputs.len()]).as_f64())
}

fn friction_feedforward<T: Float>() -> f64 {
    let config = FrictionFeedforwardConfig::new(FrictionFeedforwardParams {
        model: LuGreParams::<T>::table_i(),
        sample_time: T::of(1e-3),
    })
    .unwrap();
    let mut state = FrictionFeedforwardState::new();
    let inputs: Vec<VelocityInput<T>> = (0..1000)
        .map(|k| {
            let velocity = T::of(30.0 * (f64::from(k) * 1e-3 * 6.0).cos());
            VelocityInput::new(
                Setpoint {
                    velocity,
                    acceleration: T::zero(),
                },
                Measurement::default(),
            )
        })
        .collect();
    measure(&mut |k| config.update(&mut state, inputs[k % inputs.len()]).as_f64())
}

/// A velocity-loop compensator over the incumbents' speed ramp.
fn velocity<T: Float, C: Compensator<T, Input = VelocityInput<T>>>(
    config: &C,
    mut state: C::State,
) -> f64 {
    let inputs = common::incumbent_inputs::<T>();
    measure(&mut |k| config.update(&mut state, inputs[k % inputs.len()]).as_f64())
}

fn lookup_truncate<T: Float>() -> f64 {
    velocity(
        &common::lookup_truncate::<T>(),
        LookupTableState::new(PiState::default()),
    )
}

fn lookup_linear<T: Float>() -> f64 {
    velocity(
        &common::lookup_linear::<T>(),
        LookupTableState::new(PiState::default()),
    )
}

fn harmonic_afc<T: Float>() -> f64 {
    velocity(
        &common::harmonic_afc::<T>(),
        HarmonicAfcState::new(PiState::default()),
    )
}

fn held<T: Float>() -> InnerLoop<T> {
    InnerLoop::Nonlinear {
        interval: IntervalModel::HeldSpeed,
        min_speed: T::of(0.01),
    }
}

type Entry = (&'static str, fn() -> f64);

/// Every counted compensator, by name.
const ENTRIES: &[Entry] = &[
    ("harness", || measure(&mut |k| k as f64)),
    ("aec_f32", || aec::<f32>(Integrator::ExponentialTrapezoid)),
    ("aec_f64", || aec::<f64>(Integrator::ExponentialTrapezoid)),
    ("aec_rk4_f32", || aec::<f32>(Integrator::Rk4)),
    ("aec_rk4_f64", || aec::<f64>(Integrator::Rk4)),
    ("pi_f32", pi::<f32>),
    ("pi_f64", pi::<f64>),
    ("afc_f64_order1", || afc::<f64, 1>(false)),
    ("afc_f64_order2", || afc::<f64, 2>(false)),
    ("afc_f64_order3", || afc::<f64, 3>(false)),
    ("afc_f64_order4", || afc::<f64, 4>(false)),
    ("afc_f64_order5", || afc::<f64, 5>(false)),
    ("afc_f64_order6", || afc::<f64, 6>(false)),
    ("afc_f64_order7", || afc::<f64, 7>(false)),
    ("afc_f64_order8", || afc::<f64, 8>(false)),
    ("afc_f64_order9", || afc::<f64, 9>(false)),
    ("afc_f64_order10", || afc::<f64, 10>(false)),
    ("afc_f64_order5_in_10", || afc_padded::<f64, 10>(5, false)),
    ("afc_f32_order5", || afc::<f32, 5>(false)),
    ("afc_ltv_f32_order5", || afc::<f32, 5>(true)),
    ("afc_ltv_f64_order5", || afc::<f64, 5>(true)),
    ("repetitive_held_speed_f32", || {
        repetitive::<f32>(held(), &[])
    }),
    ("repetitive_held_speed_f64", || {
        repetitive::<f64>(held(), &[])
    }),
    ("repetitive_exact_f64", || {
        repetitive::<f64>(
            InnerLoop::Nonlinear {
                interval: IntervalModel::Exact,
                min_speed: 0.01,
            },
            &[],
        )
    }),
    ("repetitive_linear_f64", || {
        repetitive::<f64>(
            InnerLoop::Linear {
                standard_speed: 20.0,
            },
            &[],
        )
    }),
    ("friction_feedforward_f32", friction_feedforward::<f32>),
    ("friction_feedforward_f64", friction_feedforward::<f64>),
    ("lookup_table_truncate_3600_f32", lookup_truncate::<f32>),
    ("lookup_table_truncate_3600_f64", lookup_truncate::<f64>),
    ("lookup_table_linear_1024_f32", lookup_linear::<f32>),
    ("lookup_table_linear_1024_f64", lookup_linear::<f64>),
    ("harmonic_afc_3_orders_f32", harmonic_afc::<f32>),
    ("harmonic_afc_3_orders_f64", harmonic_afc::<f64>),
];

fn main() {
    let arg = std::env::args().nth(1).unwrap_or_default();
    if arg == "--list" {
        for (name, _) in ENTRIES {
            println!("{name}");
        }
        return;
    }
    if arg == "--updates" {
        println!("{N}");
        return;
    }
    match ENTRIES.iter().find(|(name, _)| *name == arg) {
        Some((_, run)) => {
            black_box(run());
        }
        None => {
            eprintln!("unknown compensator `{arg}`; `--list` prints the names");
            std::process::exit(2);
        }
    }
}
