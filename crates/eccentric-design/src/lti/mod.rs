//! Linear time-invariant systems: transfer functions, state space, discretisation and
//! frequency response (python-control's vocabulary: `tf`, `ss`, `zoh`, `tustin`,
//! `frequency_response`, `poles`, `dc_gain`).
//!
//! * [`Polynomial`] — real polynomials in descending powers, with their roots (the
//!   eigenvalues of the balanced companion matrix, [`eig`], polished by Newton);
//! * [`TransferFunction`] — continuous SISO `num(s)/den(s)`, realised in controllable
//!   canonical form;
//! * [`StateSpace`] — continuous MIMO `dx/dt = A x + B u, y = C x + D u`, with its
//!   transfer functions (the controller-Hessenberg form, [`ss2tf`]), the zero-
//!   and first-order holds through the matrix exponential (nalgebra's `exp()`) and the
//!   Tustin transform;
//! * [`DiscreteStateSpace`] — the sampled system, with the output read before the
//!   update (how a sampled loop sees a plant with feedthrough) and the bridge to the
//!   core crate's fixed-size [`eccentric::filter::StateSpaceFilter`];
//! * [`Stability`] — stable, marginal or unstable, with the stated tolerance
//!   [`MARGINAL_TOLERANCE`] around the imaginary axis or the unit circle.
//!
//! Matrices are nalgebra's `DMatrix<f64>`; complex numbers `nalgebra::Complex<f64>`.
//!
//! ## Termination and accuracy
//!
//! Every iterative computation here has a cap and an error that says what failed:
//! the eigenvalues (poles, roots) at most `30 · max(10, n)` QR iterations without a
//! deflation ([`LtiError::NoConvergence`]), balancing at most 100 sweeps, the matrix
//! exponential at most about 80 squarings ([`MAX_EXPONENT_NORM`],
//! [`LtiError::OutOfRange`]); the rest (LU solves, the transfer-function recursion)
//! is direct. The results are checked against golden values computed with mpmath at
//! 60 digits for 71 polynomials, 76 transfer functions and 63 state spaces
//! (`tests/golden/lti_golden.py`, `tests/lti_golden.rs`), with the tolerances stated
//! there per quantity.
//!
//! ## Example: the plant models of an AFC for firmware
//!
//! The core crate's AFC takes `P̂` sampled twice (see `eccentric::afc`): by the
//! zero-order hold read before the update, for the held command, and by the
//! first-order hold, for the smooth regressor. Computed here once, the matrices can be
//! printed into the firmware's source:
//!
//! ```
//! use eccentric::afc::{AfcConfig, AfcParams, Algorithm};
//! use eccentric_design::lti::TransferFunction;
//!
//! // Eq. (18) of Guo & Bodson, sampled at 1 ms.
//! let p = TransferFunction::new(&[1.0, 2.0, 200.0, 0.0, 0.0], &[1.0, 3.0, 301.0, 200.0, 10000.0])?;
//! let ss = p.to_state_space()?;
//! let h = 1e-3;
//! let held = ss.zoh(h)?.output_before_update(); // order 5, D = 0
//! let smooth = ss.foh(h)?.to_filter::<5>()?; // order 4 with feedthrough, padded to 5
//! assert!(!smooth.is_strictly_proper() && held.d()[(0, 0)] == 0.0);
//! let config = AfcConfig::new(AfcParams {
//!     plant_estimate: held.to_filter::<5>()?,
//!     regressor_estimate: smooth,
//!     gain: 100.0,
//!     sample_time: h,
//!     algorithm: Algorithm::AugmentedError,
//!     command_lead: h / 2.0,
//! })
//! .map_err(|e| e.to_string())?;
//! println!("{:?}", config.params().plant_estimate.params().a);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod discrete;
pub mod eig;
mod poly;
mod ss;
pub mod ss2tf;
mod stability;
mod tf;

pub use discrete::DiscreteStateSpace;
pub use eig::eigenvalues;
pub use poly::Polynomial;
pub use ss::{MAX_EXPONENT_NORM, StateSpace};
pub use ss::{expm, one_norm};
pub use stability::{MARGINAL_TOLERANCE, Stability};
pub use tf::TransferFunction;

/// Why an LTI object could not be built or transformed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LtiError {
    /// A coefficient or matrix entry is NaN or infinite.
    #[error("a coefficient is not a finite number")]
    NotFinite,
    /// The denominator is the zero polynomial.
    #[error("the denominator is zero")]
    ZeroDenominator,
    /// The transfer function has more zeros than poles.
    #[error("the transfer function is improper (numerator degree above the denominator's)")]
    Improper,
    /// Matrix shapes do not fit together.
    #[error("inconsistent dimensions: {0}")]
    Dimensions(String),
    /// A sample time that is not a positive finite number.
    #[error("the sample time must be positive and finite, got {0}")]
    SampleTime(f64),
    /// A matrix that had to be inverted is singular.
    #[error("a matrix to invert is singular")]
    Singular,
    /// The shifted QR iteration for the eigenvalues (poles, roots) reached its cap.
    #[error(
        "the eigenvalue iteration (shifted QR) for a {order}×{order} matrix did not converge within {iterations} iterations"
    )]
    NoConvergence {
        /// The order of the matrix (the polynomial's degree, the system's order).
        order: usize,
        /// The iterations spent without a deflation.
        iterations: usize,
    },
    /// A result or an intermediate value would overflow.
    #[error("{0}")]
    OutOfRange(String),
    /// The order exceeds what a fixed-size filter holds.
    #[error("order {order} exceeds the largest supported order {max}")]
    TooLarge {
        /// The system's order.
        order: usize,
        /// The largest allowed.
        max: usize,
    },
    /// The core filter refused the matrices.
    #[error("{0}")]
    Filter(String),
}
