//! One RK4 step of a time-correlated bias, exactly (docs/METHOD.md section 8): a first-order
//! Gauss-Markov bias `b' = -b/T + w` or a random walk `b' = w` (`1/T = 0`), `w` white of PSD `q`.
//!
//! Over a step `[0, h]` the error model sees the bias through its integrals, so the step carries,
//! beside the end value `b1 = b(h)`, the bias's projection on the straight lines of the step,
//! `b(t) ~ m0 + m1 l(t)` with `l(t) = 2t/h - 1`:
//! ```text
//! m0 = (1/h) int_0^h b dt          (the mean over the step)
//! m1 = (3/h) int_0^h l(t) b dt     (its first Legendre moment)
//! ```
//! Given the start value `b0`, `(m0, m1, b1)` is Gaussian with mean `alpha b0` and covariance
//! `q h C`, both exact for any `x = h/T` (the closed forms below, from the integrals of
//! `e^(-x s)` over the step; `scripts/bias_step_moments.py` derives them with sympy and checks them
//! with mpmath). The RK4 stages see `m0 - m1`, `m0`, `m0`, `m0 + m1`: for `h << T` that is the bias's
//! straight line between its ends, and for any `h/T` the integrals of `b` and of `t b` over the step
//! are exact, while the bias itself is never integrated by RK4 (which fails for `h > 2.8 T`).
//!
//! The same numbers drive the noise covariance and the noise sampling (both in `analysis`), so the Monte Carlo's sample covariance tends to the computed one.

/// The exact one-step statistics of a bias (see the module doc), in the order `(m0, m1, b1)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BiasStep {
    /// The mean of `(m0, m1, b1)` per unit of the start value `b0`.
    pub alpha: [f64; 3],
    /// The covariance of `(m0, m1, b1)` given `b0`: `q h C(h/T)`, in the bias's unit squared.
    pub covariance: [[f64; 3]; 3],
}

impl BiasStep {
    /// The step of length `h_s` of a bias with decay rate `decay_per_s = 1/T` (0 for a random walk)
    /// driven by white noise of PSD `psd` (`2 s^2 / T` for a Gauss-Markov bias of sigma `s`).
    #[must_use]
    pub fn new(h_s: f64, decay_per_s: f64, psd: f64) -> Self {
        let (alpha, c) = moments(h_s * decay_per_s);
        let scale = psd * h_s;
        Self { alpha, covariance: c.map(|row| row.map(|v| scale * v)) }
    }

    /// The lower-triangular factor `L` of [`Self::covariance`] (`L L^T`), for sampling; a pivot
    /// that rounding leaves at or below zero is taken as zero (the draw is then exact to rounding).
    #[must_use]
    pub fn cholesky(&self) -> [[f64; 3]; 3] {
        let c = &self.covariance;
        let mut l = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..=i {
                let sum: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
                if i == j {
                    l[i][i] = (c[i][i] - sum).max(0.0).sqrt();
                } else if l[j][j] > 0.0 {
                    l[i][j] = (c[i][j] - sum) / l[j][j];
                }
            }
        }
        l
    }
}

/// Below this `x = h/T` the moments come from the `phi` functions (Taylor series, no cancellation
/// near 0); above it from the closed forms in `1/x` and `e^(-x)` (no cancellation for large x).
const SERIES_BELOW: f64 = 2.0;

/// `alpha` and `C` of the module doc at `x = h/T >= 0`, order `(m0, m1, b1)`.
fn moments(x: f64) -> ([f64; 3], [[f64; 3]; 3]) {
    let (a, c) = if x < SERIES_BELOW { moments_small(x) } else { moments_large(x) };
    let [c00, c01, c02, c11, c12, c22] = c;
    (a, [[c00, c01, c02], [c01, c11, c12], [c02, c12, c22]])
}

/// `phi_k(z) = sum_n z^n / (n + k)!` (`phi_0 = e^z`, `phi_(k+1)(z) = (phi_k(z) - 1/k!) / z`), by its
/// Taylor series: for `-4 <= z <= 0` 48 terms reach rounding.
fn phi(k: u32, z: f64) -> f64 {
    let mut term = 1.0 / (1..=k).map(f64::from).product::<f64>();
    let mut sum = term;
    for n in 1..48_u32 {
        term *= z / f64::from(n + k);
        sum += term;
    }
    sum
}

/// The moments as combinations of `phi_k(-x)` and `phi_k(-2x)` (exact, bounded as `x -> 0`).
fn moments_small(x: f64) -> ([f64; 3], [f64; 6]) {
    let p = |k| phi(k, -x);
    let q = |k| phi(k, -2.0 * x);
    let alpha = [p(1), 3.0 * p(1) - 6.0 * p(2), p(0)];
    let c = [
        -2.0 * p(3) + 4.0 * q(3),
        6.0 * p(4) + 12.0 * q(3) - 48.0 * q(4),
        -p(2) + 2.0 * q(2),
        18.0 * p(3) - 36.0 * p(4) + 36.0 * q(3) - 288.0 * q(4) + 576.0 * q(5),
        3.0 * p(2) + 6.0 * q(2) - 24.0 * q(3),
        q(1),
    ];
    (alpha, c)
}

/// The same moments in closed form, written in `1/x` and `e^(-x)` so that nothing overflows or
/// cancels for large x (`e^(-x)` is 0 below rounding, far beyond x = 745).
fn moments_large(x: f64) -> ([f64; 3], [f64; 6]) {
    let (u, e) = (1.0 / x, (-x).exp());
    let (u2, u3) = (u * u, u * u * u);
    let (u4, u5) = (u2 * u2, u2 * u3);
    let e2 = e * e;
    let alpha = [(1.0 - e) * u, 6.0 * u2 - 3.0 * u - e * (3.0 * u + 6.0 * u2), e];
    let c = [
        u2 - 1.5 * u3 + 2.0 * e * u3 - 0.5 * e2 * u3,
        1.5 * u3 - 3.0 * u4 + 6.0 * e * u4 - e2 * (1.5 * u3 + 3.0 * u4),
        0.5 * (1.0 - e) * (1.0 - e) * u2,
        3.0 * u2 - 13.5 * u3 + 18.0 * u4 + 18.0 * u5
            - e * (18.0 * u3 + 36.0 * u4)
            - e2 * (4.5 * u3 + 18.0 * u4 + 18.0 * u5),
        1.5 * u2 - 3.0 * u3 + 3.0 * e * u2 + e2 * (1.5 * u2 + 3.0 * u3),
        0.5 * (1.0 - e2) * u,
    ];
    (alpha, c)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The moments by brute force: the integrals of the module doc by the midpoint rule on `n`
    /// cells of the noise time `r`, each kernel itself by the midpoint rule (second order: a
    /// wrong coefficient is off by percents, the rule by ~1e-5).
    fn brute_force(x: f64, n: usize) -> ([f64; 3], [[f64; 3]; 3]) {
        // Kernels at r in [0, 1]: b1: e^(-x(1-r)); m0: int_r^1 e^(-x(s-r)) ds;
        // m1: 3 int_r^1 (2s - 1) e^(-x(s-r)) ds; each inner integral by the midpoint rule too.
        let inner = |r: f64, f: &dyn Fn(f64) -> f64| {
            let m = 400;
            let w = (1.0 - r) / f64::from(m);
            (0..m).map(|j| f(r + (f64::from(j) + 0.5) * w)).sum::<f64>() * w
        };
        let mut c = [[0.0; 3]; 3];
        for i in 0..n {
            let r = (i as f64 + 0.5) / n as f64;
            let g = [
                inner(r, &|s| (-x * (s - r)).exp()),
                inner(r, &|s| 3.0 * (2.0 * s - 1.0) * (-x * (s - r)).exp()),
                (-x * (1.0 - r)).exp(),
            ];
            for a in 0..3 {
                for b in 0..3 {
                    c[a][b] += g[a] * g[b] / n as f64;
                }
            }
        }
        let alpha =
            [inner(0.0, &|s| (-x * s).exp()), inner(0.0, &|s| 3.0 * (2.0 * s - 1.0) * (-x * s).exp()), (-x).exp()];
        (alpha, c)
    }

    #[test]
    fn the_moments_agree_with_brute_force_integration() {
        for x in [0.0, 1e-3, 0.3, 1.0, 1.999, 2.0, 3.0, 10.0] {
            let (a, c) = moments(x);
            let (ab, cb) = brute_force(x, 400);
            for i in 0..3 {
                assert!((a[i] - ab[i]).abs() < 2e-4 * ab[i].abs().max(1e-3), "x {x} alpha[{i}] {} {}", a[i], ab[i]);
                for j in 0..3 {
                    let scale = (cb[i][i] * cb[j][j]).sqrt();
                    assert!((c[i][j] - cb[i][j]).abs() < 2e-4 * scale, "x {x} C[{i}][{j}] {} {}", c[i][j], cb[i][j]);
                }
            }
        }
    }

    #[test]
    fn the_two_forms_meet_at_the_switch_and_the_limits_are_right() {
        // At the switch both forms give the same numbers to rounding (each is exact; the
        // cancellation of either costs about two digits there).
        let (a1, c1) = moments_small(SERIES_BELOW);
        let (a2, c2) = moments_large(SERIES_BELOW);
        for i in 0..3 {
            assert!((a1[i] - a2[i]).abs() < 1e-14, "{i}");
        }
        for i in 0..6 {
            assert!((c1[i] - c2[i]).abs() < 1e-13 * c2[i].abs(), "{i} {} {}", c1[i], c2[i]);
        }
        // x = 0: a random walk (Brownian functionals): var m0 = 1/3, cov(m0, m1) = 1/4,
        // cov(m0, b1) = 1/2, var m1 = 3/10, cov(m1, b1) = 1/2, var b1 = 1 (per q h).
        let (a, c) = moments(0.0);
        assert_eq!(a, [1.0, 0.0, 1.0]);
        let expected = [[1.0 / 3.0, 0.25, 0.5], [0.25, 0.3, 0.5], [0.5, 0.5, 1.0]];
        for i in 0..3 {
            for j in 0..3 {
                assert!((c[i][j] - expected[i][j]).abs() < 1e-15, "{i}{j}");
            }
        }
        // x -> infinity: white noise of PSD q/lambda^2 averaged over the step: var m0 = 1/x^2,
        // var m1 = 3/x^2 (per q h), var b1 = 1/(2x) (the stationary s^2).
        let x = 1e9;
        let (_, c) = moments(x);
        assert!((c[0][0] * x * x - 1.0).abs() < 1e-7 && (c[1][1] * x * x - 3.0).abs() < 1e-7);
        assert!((c[2][2] * 2.0 * x - 1.0).abs() < 1e-12);
        assert!(moments(1e300).1.iter().flatten().all(|v| v.is_finite()));
    }

    #[test]
    fn the_factor_reproduces_the_covariance() {
        for x in [0.0, 0.01, 2.0, 50.0, 1e6] {
            let step = BiasStep::new(0.01, x / 0.01, 3.0);
            let l = step.cholesky();
            for i in 0..3 {
                for j in 0..3 {
                    let llt: f64 = (0..3).map(|k| l[i][k] * l[j][k]).sum();
                    let c = step.covariance[i][j];
                    let scale = (step.covariance[i][i] * step.covariance[j][j]).sqrt();
                    assert!((llt - c).abs() < 1e-12 * scale, "x {x} [{i}][{j}] {llt} {c}");
                }
            }
        }
    }
}
