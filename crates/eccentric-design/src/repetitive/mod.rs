//! Offline design of compensator parameters: what is computed once, on a desktop, before
//! the coefficients go into a drive.
//!
//! * [`k1`] — the ripple-free deadbeat `K1 = 1 + (1 − λ)K̄1` of the position-domain
//!   repetitive controller (Wu, She & Cai, Section 3.2.1), by least squares.
//! * [`k2`] — its `K2` minimising the weighted sensitivity `‖W̃(1 − λK2)‖∞` (Section
//!   3.2.2), as an FIR filter on a frequency grid, by second-order-cone programming.
//! * [`loop_poles`] — the poles of the repetitive loop around a plant that is not the
//!   design model (the linear design away from its standard speed).

pub mod k1;
pub mod k2;
pub mod loop_poles;

/// Why a design could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DesignError {
    /// A parameter is out of its range.
    #[error("`{field}`: {reason}")]
    Invalid {
        /// The parameter, named as in scenario files.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The optimiser did not return a solution.
    #[error("the convex solver failed: {0}")]
    Solver(String),
}
