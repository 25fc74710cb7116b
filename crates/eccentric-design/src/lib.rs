//! # eccentric-design — what is computed once, on a desktop, before the coefficients go into a drive
//!
//! The design tools of `eccentric`, apart from the laboratory: no simulator, no plots,
//! no files; nalgebra for the matrices and Clarabel for the one convex programme. A
//! firmware engineer depends on this crate and on the `no_std` core (`eccentric`) only.
//!
//! * [`lti`] — transfer functions and state space, their poles and stability, the
//!   zero- and first-order holds and Tustin, and the bridge to the core's fixed-size
//!   [`eccentric::filter::StateSpaceFilter`] (python-control's vocabulary);
//! * [`afc`] — Guo & Bodson's AFC from its continuous-time description to the core's
//!   configuration: the plant estimate sampled for the held command and for the
//!   regressor, the prefilter, each checked proper and stable;
//! * [`repetitive`] — the position-domain repetitive controller of Wu, She & Cai: the
//!   deadbeat `K1` by least squares, the `K2` of the weighted-sensitivity bound by
//!   second-order-cone programming, and the loop's poles around a plant that is not the
//!   design model.
//!
//! The laboratory (`eccentric-sim`) builds every scenario's compensator through these
//! same functions, so what a scenario runs is what this crate hands to firmware.
#![forbid(unsafe_code)]

pub mod afc;
pub mod lti;
pub mod repetitive;
