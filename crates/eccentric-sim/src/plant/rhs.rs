//! A plant with its command held, as the right-hand side the integrators take.

use super::Plant;
use crate::ode::Rhs;

/// `dx/dt = f(t, x, u)` with `u` held, and the plant's stiff rates and linear part.
pub(crate) struct Held<'p> {
    /// The plant.
    pub plant: &'p dyn Plant,
    /// The held command.
    pub u: f64,
}

impl Rhs for Held<'_> {
    fn eval(&mut self, t: f64, x: &[f64], dx: &mut [f64]) {
        self.plant.derivatives(t, x, self.u, dx);
    }

    fn stiff_rates(&mut self, t: f64, x: &[f64], rates: &mut [f64]) {
        self.plant.stiff_rates(t, x, rates);
    }

    fn linear_part(&self) -> Option<&[f64]> {
        self.plant.linear_part()
    }

    fn forcing(&mut self, t: f64, zero: &[f64], dx: &mut [f64]) {
        self.plant.forcing(t, self.u, zero, dx);
    }
}
