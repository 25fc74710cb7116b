//! The serde defaults the sections share (`#[serde(default = "…")]` needs a function).

/// `1`: one RK4 step a sample, first-order weights.
pub(super) fn one() -> u32 {
    1
}

/// `1.0`: unit gains.
pub(super) fn unit() -> f64 {
    1.0
}

/// `true`: features that are on unless switched off.
pub(super) fn yes() -> bool {
    true
}
