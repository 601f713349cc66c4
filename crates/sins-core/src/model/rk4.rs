//! The classic fixed-step fourth-order Runge-Kutta step, shared by the navigation equations, the
//! error model (8) and the exact nonlinear error, so that all of them see the same discretisation.
/// A state that RK4 can combine: `self + h k` without allocation.
pub trait OdeState: Copy {
    /// `self + h * k`.
    #[must_use]
    fn add_scaled(&self, k: &Self, h: f64) -> Self;
}

/// One RK4 step of `dx/dt = f(x, inputs)` over `h`, with the inputs at the start, the middle and
/// the end of the step (`inputs[0..3]`); time enters only through them. The two middle stages
/// share `inputs[1]`, so whatever `I` precomputes from the inputs is computed three times a step,
/// not four.
#[inline]
pub fn rk4_step<S: OdeState, I>(x: &S, h: f64, inputs: &[I; 3], f: impl Fn(&S, &I) -> S) -> S {
    let k1 = f(x, &inputs[0]);
    let k2 = f(&x.add_scaled(&k1, 0.5 * h), &inputs[1]);
    let k3 = f(&x.add_scaled(&k2, 0.5 * h), &inputs[1]);
    let k4 = f(&x.add_scaled(&k3, h), &inputs[2]);
    x.add_scaled(&k1, h / 6.0).add_scaled(&k2, h / 3.0).add_scaled(&k3, h / 3.0).add_scaled(&k4, h / 6.0)
}

impl<A: OdeState, B: OdeState> OdeState for (A, B) {
    #[inline]
    fn add_scaled(&self, k: &Self, h: f64) -> Self {
        (self.0.add_scaled(&k.0, h), self.1.add_scaled(&k.1, h))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Clone, Copy)]
    struct Scalar(f64);
    impl OdeState for Scalar {
        fn add_scaled(&self, k: &Self, h: f64) -> Self {
            Scalar(self.0 + h * k.0)
        }
    }

    #[test]
    fn one_step_of_exponential_growth_is_the_fourth_order_taylor_polynomial() {
        let h = 0.1;
        let x = rk4_step(&Scalar(1.0), h, &[(); 3], |x, ()| Scalar(x.0));
        let taylor = 1.0 + h + h * h / 2.0 + h.powi(3) / 6.0 + h.powi(4) / 24.0;
        assert!((x.0 - taylor).abs() < 1e-16);
    }
}
