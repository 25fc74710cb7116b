//! # eccentric-sim — the laboratory
//!
//! Plant models, a sampled-data simulator, metrics and scenario files, in which the
//! compensators of the `eccentric` core crate are tuned, compared and checked. Data flows one way:
//!
//! ```text
//! scenario -> plant + compensator -> simulate -> trace -> metrics / plots / report
//! ```
//!
//! The design tools (LTI systems, the AFC's sampled models, the repetitive controller's
//! `K1` and `K2`) are the `eccentric-design` crate's: the scenario parser builds every
//! compensator through them. The simulator knows nothing of the command line; the `eccentric` binary is a thin
//! layer over [`scenario`] and [`output`]; the papers' claims are measured in the
//! `eccentric-reproduce` crate.
#![forbid(unsafe_code)]

pub mod aec_theory;
pub mod afc_theory;
pub mod calibration;
pub mod controller;
pub mod disturbance;
pub mod identify;
pub mod machine;
pub mod metrics;
pub mod ode;
pub mod output;
pub mod plant;
pub mod plot;
pub mod reference;
pub mod scenario;
pub mod sensor;
pub mod simulate;
pub mod spectrum;
pub mod suite;
pub mod sweep;
pub mod table_format;
pub mod trace;
pub mod trig;
