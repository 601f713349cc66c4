//! The horizontal error's circular error probable, exact for an elliptical Gaussian: for a
//! horizontal error x ~ N(m, S) (north, east; m), the radius of the circle about the truth that
//! holds a probability ([`radius_holding`], [`cep50_m`]), the probability a circle holds
//! ([`probability_within`]), the DRMS ([`drms_m`]) and the CEP's growth in nmi/h
//! ([`cep_rate_nmi_h`]). A CEP or "3sigma" requirement bounds the radial error, and the circular
//! approximation (one sigma for both axes, no mean) is tens of percent off for an elongated ellipse
//! or a biased error, so the probability is integrated: in the principal axes (`sigma_major >=
//! sigma_minor`), over the minor coordinate x2, its normal density times the probability that the
//! major coordinate lies on the chord |x1| <= sqrt(r^2 - x2^2), a difference of two normal CDFs.
//! The density is cut where its tails fall below the tolerance, x2 = +-(r - s^2) next to the
//! circle's edge removes the square root's end singularity, and adaptive Gauss-Kronrod (7, 15)
//! (QUADPACK's QK15, Piessens et al. 1983) integrates the rest. The radius is the root of P(r) = p,
//! by Newton steps kept in a bracket by bisection, to about 1e-12 relative. No minor spread is the
//! chord probability in closed form; no spread at all, the point |m|.
use crate::error::{all_finite, finite, short, Result, SinsError};
use libm::{erf, erfc};
use std::f64::consts::{FRAC_1_SQRT_2, FRAC_2_SQRT_PI};

/// The probability that a 1-D normal error lies within 3 sigma, erf(3/sqrt 2) = 0.99730020393674..,
/// the level of a "3sigma" requirement on the horizontal error.
pub const THREE_SIGMA_PROBABILITY: f64 = 0.997_300_203_936_739_8;

/// One nautical mile, m.
const NAUTICAL_MILE_M: f64 = 1852.0;

/// How far a covariance may be from symmetric (the off-diagonals' difference) and below positive
/// semi-definite (the smaller eigenvalue), as a fraction of its largest entry or eigenvalue: a
/// propagated covariance carries rounding of that order, a wrong one far more.
const COVARIANCE_TOLERANCE: f64 = 1e-9;

/// A sigma below this fraction of `max(sigma_major, |m|)` is no spread: the closed-form chord
/// probability then differs from the 2-D integral by at most ~sqrt of it (at the circle's edge).
const NO_SPREAD: f64 = 1e-30;

/// The quadrature's absolute tolerance on the probability of [`probability_within`] (about what
/// the rounding of the sum allows).
const PROBABILITY_TOLERANCE: f64 = 1e-15;

/// [`radius_holding`]'s relative tolerance on the radius (through the probability's: the radius
/// moves by dP / (dP/dr)).
const RADIUS_TOLERANCE: f64 = 1e-12;

/// How much looser than the final tolerance the probabilities far from the root are, at least and
/// at most.
const LOOSE_FACTORS: [f64; 2] = [1e4, 1e7];

/// The most Gauss-Kronrod panels one probability may use (a few dozen suffice; the cap only bounds
/// the cost of a pathological input).
const MAX_PANELS: usize = 2000;

/// The radius of the circle about the origin (the truth) holding `probability` of N(mean, covariance):
/// exact for any (elliptical, possibly singular) covariance and any mean, not the circular approximation.
///
/// `mean_m` and `covariance_m2` are north and east, m and m^2. The radius is found to about 1e-12
/// relative. `probability` must lie strictly between 0 and 1; the covariance must be finite,
/// symmetric and positive semi-definite (to rounding).
pub fn radius_holding(probability: f64, mean_m: [f64; 2], covariance_m2: [[f64; 2]; 2]) -> Result<f64> {
    radius_holding_near(probability, mean_m, covariance_m2, None)
}

/// [`radius_holding`] with a first guess of the radius, m (the previous time's, along a history:
/// Newton then starts close and needs fewer probabilities); the result is the same to its
/// tolerance whatever the guess.
pub fn radius_holding_near(
    probability: f64,
    mean_m: [f64; 2],
    covariance_m2: [[f64; 2]; 2],
    guess_m: Option<f64>,
) -> Result<f64> {
    if probability.is_nan() {
        return Err(SinsError::NonFinite { field: "probability".into(), value: probability });
    }
    if probability <= 0.0 || probability >= 1.0 {
        return Err(SinsError::OutOfRange {
            field: "probability".into(),
            value: probability,
            reason: "must lie strictly between 0 and 1".into(),
        });
    }
    let axes = PrincipalAxes::new(mean_m, covariance_m2)?;
    Ok(axes.radius_holding(probability, guess_m))
}

/// [`radius_holding`]`(0.5, ..)`: the CEP50, m.
pub fn cep50_m(mean_m: [f64; 2], covariance_m2: [[f64; 2]; 2]) -> Result<f64> {
    radius_holding(0.5, mean_m, covariance_m2)
}

/// The root-mean-square radial error about the truth, sqrt(trace S + |m|^2) (DRMS), m.
pub fn drms_m(mean_m: [f64; 2], covariance_m2: [[f64; 2]; 2]) -> Result<f64> {
    let axes = PrincipalAxes::new(mean_m, covariance_m2)?;
    let spread = axes.sigma_major.hypot(axes.sigma_minor);
    Ok(axes.scale_m * spread.hypot(axes.mean_major.hypot(axes.mean_minor)))
}

/// The probability that |x| <= r for x ~ N(mean, covariance) (the function [`radius_holding`]
/// inverts), to about 1e-15 absolute. `radius_m` must be finite and >= 0.
pub fn probability_within(radius_m: f64, mean_m: [f64; 2], covariance_m2: [[f64; 2]; 2]) -> Result<f64> {
    finite(|| "radius_m".into(), radius_m)?;
    if radius_m < 0.0 {
        return Err(SinsError::OutOfRange {
            field: "radius_m".into(),
            value: radius_m,
            reason: "a radius must be >= 0".into(),
        });
    }
    let axes = PrincipalAxes::new(mean_m, covariance_m2)?;
    if axes.scale_m == 0.0 {
        return Ok(1.0);
    }
    let r = radius_m / axes.scale_m;
    // Beyond 40 sigma past the mean the probability is 1 in f64 (and r^2 cannot overflow below).
    if r >= axes.mean_major.hypot(axes.mean_minor) + 40.0 * axes.sigma_major {
        return Ok(1.0);
    }
    Ok(axes.probability(r, PROBABILITY_TOLERANCE).0.clamp(0.0, 1.0))
}

/// The least-squares slope through the origin of `cep50_m` against elapsed time `t_s - t_s[0]`,
/// sum(t c)/sum(t^2), converted to nautical miles per hour (1 nmi = 1852 m); 0 when every elapsed
/// time is 0 (or there are no samples).
pub fn cep_rate_nmi_h(t_s: &[f64], cep50_m: &[f64]) -> Result<f64> {
    if cep50_m.len() != t_s.len() {
        return Err(SinsError::LengthMismatch { field: "cep50_m".into(), expected: t_s.len(), found: cep50_m.len() });
    }
    all_finite("t_s", t_s)?;
    all_finite("cep50_m", cep50_m)?;
    let Some(&t0_s) = t_s.first() else { return Ok(0.0) };
    let (mut tc, mut tt) = (0.0, 0.0);
    for (t_s, c_m) in t_s.iter().zip(cep50_m) {
        let elapsed_s = t_s - t0_s;
        tc += elapsed_s * c_m;
        tt += elapsed_s * elapsed_s;
    }
    if tt == 0.0 {
        return Ok(0.0);
    }
    finite(|| "the CEP rate (sum(t c)/sum(t^2) overflows)".into(), tc / tt * 3600.0 / NAUTICAL_MILE_M)
}

/// N(m, S) in its principal axes, lengths divided by `scale_m = max(sigma_major, |m|)` (so that no
/// square overflows or underflows); the mean's components as magnitudes (the disc is symmetric).
#[derive(Debug, Clone, Copy)]
struct PrincipalAxes {
    scale_m: f64,
    sigma_major: f64,
    sigma_minor: f64,
    mean_major: f64,
    mean_minor: f64,
}

impl PrincipalAxes {
    fn new(mean_m: [f64; 2], covariance_m2: [[f64; 2]; 2]) -> Result<Self> {
        for (i, m) in mean_m.iter().enumerate() {
            finite(|| format!("mean_m[{i}]"), *m)?;
        }
        for (i, row) in covariance_m2.iter().enumerate() {
            for (j, s) in row.iter().enumerate() {
                finite(|| format!("covariance_m2[{i}][{j}]"), *s)?;
            }
        }
        let [[a, b01], [b10, d]] = covariance_m2;
        let size = a.abs().max(d.abs()).max(b01.abs()).max(b10.abs());
        if (b01 - b10).abs() > COVARIANCE_TOLERANCE * size {
            return Err(SinsError::Invalid {
                field: "covariance_m2".into(),
                reason: format!("is not symmetric: [0][1] = {} and [1][0] = {} m^2", short(b01), short(b10)),
            });
        }
        // The eigenvalues of the matrix divided by its largest entry (no overflow in a d or b^2).
        let (major, minor, angle_rad) = if size == 0.0 {
            (0.0, 0.0, 0.0)
        } else {
            let (a, b, d) = (a / size, (0.5 * b01 + 0.5 * b10) / size, d / size);
            let (half_trace, radius) = (0.5 * (a + d), (0.5 * (a - d)).hypot(b));
            let major = half_trace + radius;
            // det / major keeps a tiny minor eigenvalue's relative accuracy (the difference cancels).
            let minor = if major > 0.0 { a.mul_add(d, -b * b) / major } else { half_trace - radius };
            (major, minor, 0.5 * b.atan2(0.5 * (a - d)))
        };
        if major < 0.0 || minor < -COVARIANCE_TOLERANCE * major {
            return Err(SinsError::Invalid {
                field: "covariance_m2".into(),
                reason: format!(
                    "is not positive semi-definite: its eigenvalues are {} and {} m^2",
                    short(major * size),
                    short(minor * size)
                ),
            });
        }
        let sigma_major_m = size.sqrt() * major.sqrt();
        let sigma_minor_m = size.sqrt() * minor.max(0.0).sqrt();
        let (sin, cos) = angle_rad.sin_cos();
        let mean_major_m = (cos * mean_m[0] + sin * mean_m[1]).abs();
        let mean_minor_m = (cos * mean_m[1] - sin * mean_m[0]).abs();
        let mean_norm_m = finite(|| "|mean_m|".into(), mean_major_m.hypot(mean_minor_m))?;
        let scale_m = sigma_major_m.max(mean_norm_m);
        if scale_m == 0.0 {
            return Ok(Self { scale_m, sigma_major: 0.0, sigma_minor: 0.0, mean_major: 0.0, mean_minor: 0.0 });
        }
        Ok(Self {
            scale_m,
            sigma_major: sigma_major_m / scale_m,
            sigma_minor: sigma_minor_m / scale_m,
            mean_major: mean_major_m / scale_m,
            mean_minor: mean_minor_m / scale_m,
        })
    }

    /// The radius holding `p` (0 < p < 1), m.
    fn radius_holding(&self, p: f64, guess_m: Option<f64>) -> f64 {
        if self.scale_m == 0.0 {
            return 0.0;
        }
        let mean = self.mean_major.hypot(self.mean_minor);
        if self.sigma_major <= NO_SPREAD {
            return self.scale_m * mean;
        }
        // P(|x - m| <= k sigma_major) >= P(|z| <= k) = 1 - exp(-k^2/2) = p for the 2-D standard z:
        // the circle of radius |m| + k sigma_major holds at least p, the bracket's upper end.
        let k = (-2.0 * (-p).ln_1p()).sqrt();
        // Exact for a circular error about the truth, within tens of percent otherwise.
        let spread2 = self.sigma_major.powi(2) + self.sigma_minor.powi(2);
        let guess = guess_m
            .map(|g| g / self.scale_m)
            .filter(|g| g.is_finite() && *g > 0.0)
            .unwrap_or_else(|| (mean * mean - spread2 * (-p).ln_1p()).sqrt());
        // r dP/dr is about 2p near the centre and (1 - p) r^2/sigma^2 = -2 (1 - p) ln(1 - p) in the
        // tail: the probability's tolerance that gives the radius to RADIUS_TOLERANCE.
        let slope_scale = if p < 0.5 { 2.0 * p } else { -2.0 * (1.0 - p) * (-p).ln_1p() };
        let tolerance = (RADIUS_TOLERANCE * slope_scale).max(f64::MIN_POSITIVE);
        let r = if self.sigma_minor <= NO_SPREAD {
            // The chord half-length h = sqrt(r^2 - m_minor^2) with P(|x_major| <= h) = p.
            let upper = self.mean_major + k * self.sigma_major;
            let guess = (self.mean_major.powi(2) - self.sigma_major.powi(2) * (-p).ln_1p()).sqrt();
            let h = solve_increasing(|h, _| self.chord(h), p, 0.0, upper, guess, tolerance);
            h.hypot(self.mean_minor)
        } else {
            solve_increasing(|r, tol| self.probability(r, tol), p, 0.0, mean + k * self.sigma_major, guess, tolerance)
        };
        self.scale_m * r
    }

    /// P(|x1| <= h) for the major coordinate `x1 ~ N(mean_major, sigma_major^2)`, and its
    /// derivative in h. With a = (m - h)/(sqrt 2 sigma) <= b = (m + h)/(sqrt 2 sigma) it is
    /// (erf(b) - erf(a))/2, written as a difference of erfc (a >= 0) or a sum of erf (a < 0) so
    /// that it keeps its relative accuracy; the far end's terms are skipped where they fall below
    /// 1e-16 of the rest (most of the nodes), as erf and erfc cost an exp or two each.
    fn chord(&self, h: f64) -> (f64, f64) {
        let w = FRAC_1_SQRT_2 / self.sigma_major;
        let (a, b) = ((self.mean_major - h) * w, (self.mean_major + h) * w);
        // e^(a^2 - b^2) < 1e-16: erfc(b) and e^(-b^2) are negligible beside erfc(a) and e^(-a^2).
        let far_negligible = b * b - a * a > 37.0;
        let p = if a >= 0.0 {
            0.5 * (erfc(a) - if far_negligible { 0.0 } else { erfc(b) })
        } else if a == -b {
            erf(b)
        } else {
            // erf(b) is 1 to 2e-17 past 6.
            0.5 * (erf(-a) + if b > 6.0 { 1.0 } else { erf(b) })
        };
        let density_w = if far_negligible {
            (-a * a).exp()
        } else if a == -b {
            2.0 * (-a * a).exp()
        } else {
            (-a * a).exp() + (-b * b).exp()
        };
        (p, density_w * w * (0.5 * FRAC_2_SQRT_PI))
    }

    /// P(|x| <= r) (r scaled, > 0) to `tolerance` absolute, and dP/dr.
    fn probability(&self, r: f64, tolerance: f64) -> (f64, f64) {
        if r <= 0.0 {
            return (0.0, 0.0);
        }
        if self.sigma_major <= NO_SPREAD {
            let inside = r >= self.mean_major.hypot(self.mean_minor);
            return (if inside { 1.0 } else { 0.0 }, 0.0);
        }
        let (mu, sigma) = (self.mean_minor, self.sigma_minor);
        // r - mu is exact when the two are close (Sterbenz), where the density's edge needs it.
        let (r_minus_mu, r_plus_mu) = (r - mu, r + mu);
        if sigma <= NO_SPREAD {
            if r_minus_mu <= 0.0 {
                return (0.0, 0.0);
            }
            let h = (r_minus_mu * r_plus_mu).sqrt();
            let (p, dp_dh) = self.chord(h);
            return (p, dp_dh * r / h);
        }
        // The minor coordinate's density beyond mu +- k sigma holds less than the tolerance.
        let k = (-2.0 * tolerance.ln()).sqrt();
        if r_minus_mu <= -k * sigma {
            return (0.0, 0.0);
        }
        let density = 0.5 * FRAC_2_SQRT_PI * FRAC_1_SQRT_2 / sigma;
        let gauss = |u: f64| (-0.5 * u * u).exp();
        // The integrand in s, x2 = +-(r - s^2): h = s sqrt(2r - s^2) and |dx2| = 2s ds, so that
        // (r/h) dx2 = 2r/sqrt(2r - s^2) ds, all smooth in s.
        let edge = |u: f64, s: f64| {
            let root = (2.0 * r - s * s).sqrt();
            let (p, dp_dh) = self.chord(s * root);
            let g = density * gauss(u);
            [g * p * 2.0 * s, g * dp_dh * 2.0 * r / root]
        };
        let mut panels = MAX_PANELS;
        // Panels start 2 minor sigmas wide (QK15 integrates such a slice of a Gaussian to 1e-16):
        // cut at u_j = -k + j du of the minor coordinate, mapped into each piece's variable.
        let n = k.ceil();
        let du = 2.0 * k / n;
        let grid = move |j: f64| -k + j * du;
        let up = move || (1_u32..).map(f64::from).take_while(move |j| *j < n);
        let near_plus = r_minus_mu - k * sigma < 2.0 * k * sigma;
        let near_minus = r_plus_mu - k * sigma < 2.0 * k * sigma;
        let sum = if !near_plus && !near_minus {
            // The whole window lies well inside the circle: x2 = mu + sigma u, dx2 = sigma du.
            let inner = |u: f64| {
                let h = ((r_minus_mu - sigma * u) * (r_plus_mu + sigma * u)).sqrt();
                let (p, dp_dh) = self.chord(h);
                let g = density * sigma * gauss(u);
                [g * p, g * dp_dh * r / h]
            };
            let cuts = up().map(grid);
            integrate_cut(&inner, -k, k, cuts, tolerance, &mut panels)
        } else {
            // The window [mu - k sigma, mu + k sigma] within [-r, r], split at x2 = 0 if it reaches
            // the far edge too, each part integrated in s from its edge.
            let plus_end = (r_minus_mu - k * sigma).max(0.0).sqrt();
            let split_at_zero = near_minus && r_plus_mu - k * sigma < r;
            let plus_start = if split_at_zero { r } else { r_minus_mu + k * sigma }.sqrt();
            let cuts = up().map(|j| (r_minus_mu - sigma * grid(n - j)).sqrt());
            let plus_f = |s: f64| edge((r_minus_mu - s * s) / sigma, s);
            let plus = integrate_cut(&plus_f, plus_end, plus_start, cuts, 0.5 * tolerance, &mut panels);
            if split_at_zero {
                let minus_end = (r_plus_mu - k * sigma).max(0.0).sqrt();
                let cuts = up().map(|j| (r_plus_mu + sigma * grid(j)).sqrt());
                let minus_f = |s: f64| edge((s * s - r_plus_mu) / sigma, s);
                let minus = integrate_cut(&minus_f, minus_end, r.sqrt(), cuts, 0.5 * tolerance, &mut panels);
                [plus[0] + minus[0], plus[1] + minus[1]]
            } else {
                plus
            }
        };
        (sum[0], sum[1])
    }
}

/// The x in [lo, hi] where the increasing `f` (value and slope at x, given the absolute tolerance
/// on the value) reaches `target` (f(lo) <= target <= f(hi)), to about 1e-13 x or what `tolerance`
/// resolves. Newton steps on the nearer tail's logarithm; a bisection when a step leaves the bracket
/// or two running fail to halve. Far from the root the values are computed more loosely (they
/// decide the bracket only where their sign is sure); once a step falls below 1e-5 x, one value at
/// the full tolerance usually ends it, its Newton step leaving an error of about f''/2f' step^2.
fn solve_increasing(
    f: impl Fn(f64, f64) -> (f64, f64),
    target: f64,
    mut lo: f64,
    mut hi: f64,
    guess: f64,
    tolerance: f64,
) -> f64 {
    let mut x = if guess > lo && guess <= hi { guess } else { 0.5 * (lo + hi) };
    let (mut last_step, mut slow_steps) = (hi - lo, 0);
    let (mut loose, mut last_residual) = (true, 1.0_f64);
    let mut previous: Option<(f64, f64)> = None;
    for _ in 0..200 {
        // Newton squares the residual: a value good to a hundredth of the next one's size will do.
        let tolerance_now = if loose {
            (0.01 * last_residual * last_residual).min(LOOSE_FACTORS[1] * tolerance).max(LOOSE_FACTORS[0] * tolerance)
        } else {
            tolerance
        };
        let (value, slope) = f(x, tolerance_now);
        let residual = value - target;
        last_residual = residual.abs();
        if !loose || residual.abs() > 2.0 * tolerance_now {
            if residual < 0.0 {
                lo = x;
            } else {
                hi = x;
            }
        }
        // Newton on the nearer tail's logarithm in the variable that makes it nearly linear:
        // -ln(1 - P) in x^2 (x^2/2 sigma^2 for a circular error), ln P in ln x (P ~ x^2 or x
        // near 0), so the steps neither crawl nor overshoot in the tails; NaN (a bisection) where
        // P is 0 or 1.
        let newton = if slope <= 0.0 {
            f64::NAN
        } else if target > 0.5 {
            let drho = -((1.0 - target) / (1.0 - value)).ln() * (1.0 - value) * 2.0 * x / slope;
            (x * x + drho).sqrt()
        } else {
            x * (-(value / target).ln() * value / (x * slope)).exp()
        };
        let step = (newton - x).abs();
        // f''/2f' from the last two slopes: the error left after this step is about that x step^2.
        let curvature =
            previous.map_or(f64::INFINITY, |(x0, slope0)| (slope - slope0).abs() / (2.0 * slope * (x - x0).abs()));
        if loose && step <= 1e-5 * x {
            // Near enough: the next value is the final tolerance's, at the Newton point.
            loose = false;
            previous = Some((x, slope));
            x = newton.clamp(lo, hi);
            continue;
        } else if !loose && (step <= (1e-13 * x).max(4.0 * tolerance / slope) || curvature * step * step <= 1e-13 * x) {
            return newton.clamp(lo, hi);
        }
        previous = Some((x, slope));
        let next = if newton >= lo && newton <= hi && slow_steps < 2 {
            newton
        } else {
            slow_steps = 0;
            0.5 * (lo + hi)
        };
        let moved = (next - x).abs();
        if moved <= 1e-15 * hi {
            return next;
        }
        slow_steps = if moved > 0.5 * last_step { slow_steps + 1 } else { 0 };
        last_step = moved;
        x = next;
    }
    x
}

/// The positive Kronrod abscissae of QUADPACK's QK15 (the Gauss-7 ones at odd indices, 0 last).
const KRONROD_X: [f64; 8] = [
    0.991_455_371_120_812_6,
    0.949_107_912_342_758_5,
    0.864_864_423_359_769_1,
    0.741_531_185_599_394_4,
    0.586_087_235_467_691_1,
    0.405_845_151_377_397_2,
    0.207_784_955_007_898_5,
    0.0,
];
/// The Kronrod weights of [`KRONROD_X`].
const KRONROD_W: [f64; 8] = [
    0.022_935_322_010_529_22,
    0.063_092_092_629_978_55,
    0.104_790_010_322_250_2,
    0.140_653_259_715_525_9,
    0.169_004_726_639_267_9,
    0.190_350_578_064_785_4,
    0.204_432_940_075_298_9,
    0.209_482_141_084_727_8,
];
/// The Gauss-7 weights of `KRONROD_X[1]`, `[3]`, `[5]`, `[7]`.
const GAUSS_W: [f64; 4] =
    [0.129_484_966_168_869_7, 0.279_705_391_489_276_7, 0.381_830_050_505_118_9, 0.417_959_183_673_469_4];

/// The integral of `f` over [a, b], both components, by bisection until the error estimate of
/// [`kronrod15`] for the first is below `tolerance` (halved for each half) or the rounding floor;
/// `panels` is the budget of rules left.
fn integrate(f: &impl Fn(f64) -> [f64; 2], a: f64, b: f64, tolerance: f64, panels: &mut usize) -> [f64; 2] {
    if b <= a {
        return [0.0, 0.0];
    }
    let (value, error, rounding) = kronrod15(f, a, b);
    *panels = panels.saturating_sub(1);
    if error <= tolerance.max(rounding) || *panels == 0 {
        return value;
    }
    let middle = 0.5 * (a + b);
    if middle <= a || middle >= b {
        return value;
    }
    let left = integrate(f, a, middle, 0.5 * tolerance, panels);
    let right = integrate(f, middle, b, 0.5 * tolerance, panels);
    [left[0] + right[0], left[1] + right[1]]
}

/// [`integrate`] over [a, b] cut at the increasing `cuts` that fall inside (NaN ones do not), each
/// panel with its share of `tolerance` by length.
fn integrate_cut(
    f: &impl Fn(f64) -> [f64; 2],
    a: f64,
    b: f64,
    cuts: impl Iterator<Item = f64>,
    tolerance: f64,
    panels: &mut usize,
) -> [f64; 2] {
    let share = tolerance / (b - a);
    let (mut sum, mut from) = ([0.0, 0.0], a);
    for to in cuts.filter(|c| *c > a && *c < b).chain(std::iter::once(b)) {
        let part = integrate(f, from, to, share * (to - from), panels);
        (sum[0], sum[1], from) = (sum[0] + part[0], sum[1] + part[1], to);
    }
    sum
}

/// QK15 on [a, b]: the Kronrod value of both components, an error estimate for the first, and the
/// rounding floor 50 eps int |f|. The estimate is QUADPACK's, I |e/I|^1.5 with e = |Kronrod - Gauss|
/// and I the integral of |f - mean|, without its safety factor 200: e is about the Gauss-7 error,
/// and for an analytic integrand the Kronrod-15 error goes as that to the power 23/14. Ours are
/// analytic (Gaussians and erfs, the edge singularity mapped out), and QUADPACK's factor would
/// split Gaussian slices whose Kronrod value is already exact to rounding.
fn kronrod15(f: &impl Fn(f64) -> [f64; 2], a: f64, b: f64) -> ([f64; 2], f64, f64) {
    let (center, half) = (0.5 * (a + b), 0.5 * (b - a));
    let mut values = [[0.0; 2]; 15];
    values[7] = f(center);
    for j in 0..7 {
        values[j] = f(center - half * KRONROD_X[j]);
        values[14 - j] = f(center + half * KRONROD_X[j]);
    }
    let weight = |i: usize| KRONROD_W[i.min(14 - i)];
    let mut kronrod = [0.0; 2];
    let mut absolute = 0.0;
    for (i, v) in values.iter().enumerate() {
        kronrod[0] += weight(i) * v[0];
        kronrod[1] += weight(i) * v[1];
        absolute += weight(i) * v[0].abs();
    }
    // The Gauss-7 nodes are the Kronrod ones at odd distances from the ends, and the centre.
    let gauss = GAUSS_W[3] * values[7][0]
        + (0..3).map(|g| GAUSS_W[g] * (values[2 * g + 1][0] + values[13 - 2 * g][0])).sum::<f64>();
    let mean = 0.5 * kronrod[0];
    let spread: f64 = values.iter().enumerate().map(|(i, v)| weight(i) * (v[0] - mean).abs()).sum::<f64>() * half;
    let mut error = ((kronrod[0] - gauss) * half).abs();
    if spread > 0.0 && error > 0.0 {
        error = spread * (error / spread).powf(1.5).min(1.0);
    }
    ([kronrod[0] * half, kronrod[1] * half], error, 50.0 * f64::EPSILON * absolute * half)
}

#[cfg(test)]
mod tests {
    use super::*;
    use libm::erf;
    use std::f64::consts::{LN_2, PI};

    /// P(|x| <= r) for x ~ N(m, S) by another route: polar coordinates about the truth, the density
    /// integrated along each ray in closed form (a Gaussian in the ray's length), the trapezoid rule
    /// over the ray's direction (spectrally accurate for a smooth periodic function) with `rays` and
    /// 2 `rays`, which must agree, so the reference is converged. S is given by its inverse and
    /// determinant (`Density`): inverting a thin rotated S in floating point would lose digits.
    fn reference_probability(r: f64, m: [f64; 2], density: &Density, rays: usize) -> f64 {
        let (form, det) = (|u, v| density.form(u, v), density.det());
        // int_0^r rho exp(-(a rho^2 - 2 b rho + c)/2) drho along the direction phi.
        let ray = |phi: f64| {
            let u = [phi.cos(), phi.sin()];
            let (a, b) = (form(u, u), form(u, m));
            let (rho0, w) = (b / a, (0.5 * a).sqrt());
            // The least q along the ray, (m^T S^-1 m) a - b^2 over a, by Lagrange's identity: the
            // difference cancels for a mean many minor sigmas off.
            let gap = (m[0] * u[1] - m[1] * u[0]).powi(2) / (det * a);
            (-0.5 * gap).exp()
                * (((-0.5 * a * rho0 * rho0).exp() - (-0.5 * a * (r - rho0).powi(2)).exp()) / a
                    + rho0 * (PI / (2.0 * a)).sqrt() * (erf(w * (r - rho0)) + erf(w * rho0)))
        };
        let (mut even, mut odd) = (0.0, 0.0);
        for j in 0..2 * rays {
            let value = ray(PI * j as f64 / rays as f64);
            if j % 2 == 0 {
                even += value;
            } else {
                odd += value;
            }
        }
        let coarse = even / (rays as f64 * det.sqrt());
        let fine = (even + odd) / (2.0 * rays as f64 * det.sqrt());
        assert!((coarse - fine).abs() < 1e-12, "reference not converged at r {r}, {m:?} {rays}: {coarse} vs {fine}");
        fine
    }

    /// The r in [0, upper] where the increasing `p_of` reaches `p`, by bisection.
    fn bisect(p: f64, upper: f64, p_of: impl Fn(f64) -> f64) -> f64 {
        let (mut lo, mut hi) = (0.0, upper);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if p_of(mid) < p {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    /// A covariance S through the quadratic form u^T S^-1 v and its determinant (m^4).
    #[derive(Debug, Clone, Copy)]
    enum Density {
        /// Principal directions and sigmas: the form as a sum over the axes, which a thin rotated
        /// ellipse needs (the entries of its inverse cancel to the major axis's small term).
        Axes { directions: [[f64; 2]; 2], sigma_m: [f64; 2] },
        /// A well-conditioned S, inverted directly.
        Matrix { inverse: [[f64; 2]; 2], det: f64 },
    }

    impl Density {
        /// Principal sigmas, the first along `angle_rad` from north.
        fn of_axes(sigma_m: [f64; 2], angle_rad: f64) -> Self {
            let (s, c) = angle_rad.sin_cos();
            Self::Axes { directions: [[c, s], [-s, c]], sigma_m }
        }

        fn of_matrix(s: [[f64; 2]; 2]) -> Self {
            let det = s[0][0] * s[1][1] - s[0][1] * s[1][0];
            Self::Matrix { inverse: [[s[1][1] / det, -s[0][1] / det], [-s[1][0] / det, s[0][0] / det]], det }
        }

        fn form(&self, u: [f64; 2], v: [f64; 2]) -> f64 {
            match self {
                Self::Axes { directions: e, sigma_m } => (0..2)
                    .map(|k| (e[k][0] * u[0] + e[k][1] * u[1]) * (e[k][0] * v[0] + e[k][1] * v[1]) / sigma_m[k].powi(2))
                    .sum(),
                Self::Matrix { inverse: i, .. } => {
                    u[0] * (i[0][0] * v[0] + i[0][1] * v[1]) + u[1] * (i[1][0] * v[0] + i[1][1] * v[1])
                }
            }
        }

        fn det(&self) -> f64 {
            match self {
                Self::Axes { sigma_m, .. } => (sigma_m[0] * sigma_m[1]).powi(2),
                Self::Matrix { det, .. } => *det,
            }
        }
    }

    /// The covariance with principal sigmas `sigma_m`, the first along `angle_rad` from north.
    fn rotated(sigma_m: [f64; 2], angle_rad: f64) -> [[f64; 2]; 2] {
        let (s, c) = angle_rad.sin_cos();
        let (a, b) = (sigma_m[0].powi(2), sigma_m[1].powi(2));
        [[a * c * c + b * s * s, (a - b) * s * c], [(a - b) * s * c, a * s * s + b * c * c]]
    }

    #[test]
    fn the_three_sigma_probability_is_erf_3_over_sqrt_2() {
        assert!((THREE_SIGMA_PROBABILITY - erf(3.0 / 2.0_f64.sqrt())).abs() <= f64::EPSILON);
        // 1 - p = erfc(3/sqrt 2) = 0.0026997960632601890533.. (mpmath, 40 digits).
        assert!(((1.0 - THREE_SIGMA_PROBABILITY) / 0.002_699_796_063_260_189 - 1.0).abs() < 1e-13);
    }

    #[test]
    fn circular_zero_mean_has_the_rayleigh_radii() {
        for sigma_m in [1e-3, 1.0, 250.0, 3e7] {
            let s = [[sigma_m * sigma_m, 0.0], [0.0, sigma_m * sigma_m]];
            let cep = cep50_m([0.0, 0.0], s).unwrap();
            // P(|x| <= r) = 1 - exp(-r^2 / 2 sigma^2): CEP50 = sqrt(2 ln 2) sigma.
            assert!((cep / (sigma_m * (2.0 * LN_2).sqrt()) - 1.0).abs() < 1e-9, "{sigma_m}: {cep}");
            assert!((cep / (1.177_410_022_515_474_7 * sigma_m) - 1.0).abs() < 1e-9);
            let p = THREE_SIGMA_PROBABILITY;
            let r = radius_holding(p, [0.0, 0.0], s).unwrap();
            assert!((r / (sigma_m * (-2.0 * (1.0 - p).ln()).sqrt()) - 1.0).abs() < 1e-9, "{sigma_m}: {r}");
            for k in [0.1, 1.0, 2.5, 5.0] {
                let within = probability_within(k * sigma_m, [0.0, 0.0], s).unwrap();
                assert!((within - (1.0 - (-0.5 * k * k).exp())).abs() < 1e-14, "{sigma_m} {k}: {within}");
            }
        }
    }

    #[test]
    fn elliptical_and_biased_errors_match_an_independent_integral() {
        let sigma = 100.0;
        let axes = |minor: f64, angle_rad: f64| {
            (rotated([sigma, minor], angle_rad), Density::of_axes([sigma, minor], angle_rad))
        };
        let correlated = [[4e4, 1.5e4], [1.5e4, 1e4]];
        let correlated = (correlated, Density::of_matrix(correlated));
        // (mean, covariance, rays of the reference): zero-mean ellipses (1:0.5, 1:0.1, 1:0.001, a
        // rotated one with correlation), biased ones 2 sigma off.
        let cases = [
            ([0.0, 0.0], axes(0.5 * sigma, 0.0), 1 << 10),
            ([0.0, 0.0], axes(0.1 * sigma, 0.0), 1 << 11),
            ([0.0, 0.0], axes(1e-3 * sigma, 0.0), 1 << 16),
            ([0.0, 0.0], axes(0.3 * sigma, 2.2), 1 << 11),
            ([0.0, 0.0], correlated, 1 << 11),
            ([2.0 * sigma, 0.0], axes(sigma, 0.0), 1 << 10),
            ([2.0 * sigma * 0.3, 2.0 * sigma * 0.95], correlated, 1 << 11),
            ([2.0 * sigma * 0.8, -2.0 * sigma * 0.6], axes(0.5 * sigma, 0.4), 1 << 11),
            // A thin ellipse 2 sigma off along its major axis, and along its minor one (the circle's
            // edge then crosses the density's narrow band).
            (rotate_vector([2.0 * sigma, 0.0], 0.6), axes(1e-3 * sigma, 0.6), 1 << 16),
            (rotate_vector([0.0, 2.0 * sigma], 0.6), axes(1e-3 * sigma, 0.6), 1 << 17),
        ];
        for (mean, (s, density), rays) in cases {
            for p in [0.5, THREE_SIGMA_PROBABILITY, 0.05] {
                let r = radius_holding(p, mean, s).unwrap();
                let at_r = reference_probability(r, mean, &density, rays);
                assert!((at_r - p).abs() < 1e-7, "{mean:?} {s:?} p {p}: P(r) = {at_r}");
                let upper = mean[0].hypot(mean[1]) + 10.0 * (s[0][0] + s[1][1]).sqrt();
                let expected = bisect(p, upper, |x| reference_probability(x, mean, &density, rays));
                assert!((r / expected - 1.0).abs() < 1e-6, "{mean:?} {s:?} p {p}: {r} vs {expected}");
                let within = probability_within(r, mean, s).unwrap();
                assert!((within - at_r).abs() < 1e-9, "{mean:?} {s:?} p {p}: {within} vs {at_r}");
            }
        }
    }

    fn rotate_vector(v: [f64; 2], angle_rad: f64) -> [f64; 2] {
        let (s, c) = angle_rad.sin_cos();
        [c * v[0] - s * v[1], s * v[0] + c * v[1]]
    }

    /// P(|m1 + s1 z| <= sqrt(r^2 - m2^2)) for a standard normal z.
    fn one_dimensional(r: f64, m1: f64, m2: f64, s1: f64) -> f64 {
        if r <= m2.abs() {
            return 0.0;
        }
        let h = (r * r - m2 * m2).sqrt();
        0.5 * (erf((h - m1) / (s1 * 2.0_f64.sqrt())) - erf((-h - m1) / (s1 * 2.0_f64.sqrt())))
    }

    #[test]
    fn without_minor_spread_it_is_the_one_dimensional_closed_form() {
        let (s1, angle) = (40.0, 0.5);
        let s = rotated([s1, 0.0], angle);
        for (m1, m2) in [(0.0, 0.0), (30.0, 0.0), (30.0, 50.0), (-90.0, -20.0)] {
            let mean = rotate_vector([m1, m2], angle);
            for p in [0.5, THREE_SIGMA_PROBABILITY, 0.01] {
                let r = radius_holding(p, mean, s).unwrap();
                let expected = bisect(p, 1e3, |x| one_dimensional(x, m1, m2, s1));
                assert!((r / expected - 1.0).abs() < 1e-9, "({m1}, {m2}) p {p}: {r} vs {expected}");
                assert!((one_dimensional(r, m1, m2, s1) - p).abs() < 1e-12);
            }
            for r in [0.5 * m2.abs(), m2.abs() + 1.0, 60.0, 200.0] {
                let within = probability_within(r, mean, s).unwrap();
                assert!((within - one_dimensional(r, m1, m2, s1)).abs() < 1e-13, "({m1}, {m2}) r {r}: {within}");
            }
        }
    }

    #[test]
    fn a_nearly_flat_ellipse_tends_to_the_one_dimensional_limit() {
        // sigma_minor = 1e-7 sigma_major: the 2-D integral (not the closed form) is within ~1e-7 of
        // the 1-D answer, also where the circle's edge crosses the band (r near m2).
        let s = rotated([40.0, 40.0e-7], 0.3);
        for (m1, m2) in [(0.0, 0.0), (30.0, 50.0)] {
            let mean = rotate_vector([m1, m2], 0.3);
            for p in [0.5, THREE_SIGMA_PROBABILITY] {
                let r = radius_holding(p, mean, s).unwrap();
                let expected = bisect(p, 1e3, |x| one_dimensional(x, m1, m2, 40.0));
                assert!((r / expected - 1.0).abs() < 1e-6, "({m1}, {m2}) p {p}: {r} vs {expected}");
            }
            for r in [(m2 - 1e-5_f64).max(0.0), m2 + 1e-5, m2 + 1.0, 60.0] {
                let within = probability_within(r, mean, s).unwrap();
                let expected = one_dimensional(r, m1, m2, 40.0);
                assert!((within - expected).abs() < 1e-3, "({m1}, {m2}) r {r}: {within} vs {expected}");
            }
        }
    }

    #[test]
    fn extreme_probabilities_and_scales_stay_finite_and_invert() {
        for scale_m in [1e-150, 1.0, 1e150] {
            let s = [[4.0 * scale_m * scale_m, scale_m * scale_m], [scale_m * scale_m, scale_m * scale_m]];
            let m = [3.0 * scale_m, -scale_m];
            let mut last = 0.0;
            for p in [1e-12, 0.01, 0.5, THREE_SIGMA_PROBABILITY, 1.0 - 1e-12] {
                let r = radius_holding(p, m, s).unwrap();
                assert!(r.is_finite() && r > last, "{scale_m} p {p}: {r}");
                let back = probability_within(r, m, s).unwrap();
                assert!((back - p).abs() <= 1e-9 * p.min(1.0 - p) + 5e-15, "{scale_m} p {p}: {back}");
                last = r;
            }
        }
    }

    #[test]
    fn a_point_error_is_at_its_mean() {
        let zero = [[0.0; 2]; 2];
        assert_eq!(radius_holding(0.9, [3.0, -4.0], zero).unwrap(), 5.0);
        assert_eq!(cep50_m([0.0, 0.0], zero).unwrap(), 0.0);
        assert_eq!(probability_within(4.99, [3.0, -4.0], zero).unwrap(), 0.0);
        assert_eq!(probability_within(5.0, [3.0, -4.0], zero).unwrap(), 1.0);
        assert_eq!(probability_within(0.0, [0.0, 0.0], zero).unwrap(), 1.0);
    }

    #[test]
    fn turning_the_error_turns_nothing() {
        let (mean, sigma) = ([30.0, -12.0], [25.0, 7.0]);
        let reference = radius_holding(0.7, mean, rotated(sigma, 0.2)).unwrap();
        for turn in [0.4, 1.9, -2.5] {
            let r = radius_holding(0.7, rotate_vector(mean, turn), rotated(sigma, 0.2 + turn)).unwrap();
            assert!((r / reference - 1.0).abs() < 1e-12, "{turn}: {r} vs {reference}");
        }
    }

    #[test]
    fn drms_is_the_root_of_trace_plus_bias_squared() {
        // trace 25, |m|^2 144: sqrt(169) = 13.
        let drms = drms_m([12.0, 0.0], [[9.0, 2.0], [2.0, 16.0]]).unwrap();
        assert!((drms - 13.0).abs() < 1e-14, "{drms}");
        assert_eq!(drms_m([0.0, 0.0], [[0.0; 2]; 2]).unwrap(), 0.0);
    }

    #[test]
    fn the_cep_rate_of_a_line_is_its_slope() {
        // c = 0.5 m/s (t - t0): 0.5 * 3600 / 1852 nmi/h, whatever t0.
        let t_s: Vec<f64> = (0..50).map(|i| 100.0 + 4.0 * f64::from(i)).collect();
        let cep_m: Vec<f64> = t_s.iter().map(|t| 0.5 * (t - 100.0)).collect();
        let rate = cep_rate_nmi_h(&t_s, &cep_m).unwrap();
        assert!((rate - 1800.0 / 1852.0).abs() <= 2.0 * f64::EPSILON, "{rate}");
        let k_nmi_h = 3.7;
        let cep_m: Vec<f64> = t_s.iter().map(|t| k_nmi_h * 1852.0 / 3600.0 * (t - 100.0)).collect();
        let rate = cep_rate_nmi_h(&t_s, &cep_m).unwrap();
        assert!((rate / k_nmi_h - 1.0).abs() < 1e-15, "{rate}");
        assert_eq!(cep_rate_nmi_h(&[5.0, 5.0], &[1.0, 2.0]).unwrap(), 0.0);
        assert_eq!(cep_rate_nmi_h(&[], &[]).unwrap(), 0.0);
        assert!(matches!(cep_rate_nmi_h(&[0.0, 1.0], &[1.0]), Err(SinsError::LengthMismatch { .. })));
        assert!(matches!(cep_rate_nmi_h(&[0.0, f64::NAN], &[1.0, 2.0]), Err(SinsError::NonFinite { .. })));
    }

    #[test]
    fn bad_input_is_an_error_naming_it() {
        let (m, s) = ([1.0, 2.0], [[4.0, 1.0], [1.0, 3.0]]);
        for p in [0.0, 1.0, -0.5, 1.5, f64::INFINITY] {
            let error = radius_holding(p, m, s).unwrap_err();
            assert!(matches!(&error, SinsError::OutOfRange { field, .. } if field == "probability"), "{error}");
        }
        assert!(matches!(radius_holding(f64::NAN, m, s), Err(SinsError::NonFinite { .. })));
        let nan = [[4.0, f64::NAN], [1.0, 3.0]];
        let error = cep50_m(m, nan).unwrap_err();
        assert!(matches!(&error, SinsError::NonFinite { field, .. } if field == "covariance_m2[0][1]"), "{error}");
        assert!(matches!(drms_m([f64::NAN, 0.0], s), Err(SinsError::NonFinite { .. })));
        for bad in
            [[[-1.0, 0.0], [0.0, -1.0]], [[1.0, 0.0], [0.0, -1e-3]], [[1.0, 2.0], [2.0, 1.0]], [[0.0, 1.0], [1.0, 0.0]]]
        {
            let error = cep50_m(m, bad).unwrap_err();
            assert!(error.to_string().contains("not positive semi-definite"), "{bad:?}: {error}");
            assert!(probability_within(1.0, m, bad).is_err());
        }
        let error = cep50_m(m, [[4.0, 1.0], [1.1, 3.0]]).unwrap_err();
        assert!(error.to_string().contains("not symmetric"), "{error}");
        // Rounding below zero is not an error: a rank-1 covariance built in floating point.
        let v = [0.1, 0.7];
        let rank_one = [[v[0] * v[0], v[0] * v[1]], [v[1] * v[0], v[1] * v[1] * (1.0 - 1e-15)]];
        assert!(cep50_m(m, rank_one).unwrap().is_finite());
        assert!(matches!(probability_within(-1.0, m, s), Err(SinsError::OutOfRange { .. })));
        assert!(matches!(probability_within(f64::NAN, m, s), Err(SinsError::NonFinite { .. })));
    }

    #[test]
    fn the_kronrod_rule_integrates_polynomials_exactly() {
        // QK15 is exact to degree 22, its Gauss-7 part to degree 13: x^n on [0, 1] is 1/(n+1).
        for n in 0..=22 {
            let (value, _, _) = kronrod15(&|x: f64| [x.powi(n), 0.0], 0.0, 1.0);
            assert!((value[0] - 1.0 / f64::from(n + 1)).abs() < 1e-15, "x^{n}: {}", value[0]);
        }
        // The error estimate vanishes where the Gauss part is exact too.
        for n in 0..=13 {
            let (_, error, _) = kronrod15(&|x: f64| [x.powi(n), 0.0], 0.0, 1.0);
            assert!(error < 1e-15, "x^{n}: {error}");
        }
    }

    #[test]
    fn a_first_guess_changes_nothing_but_the_start() {
        let (mean, covariance) = ([30.0, -12.0], [[625.0, 40.0], [40.0, 49.0]]);
        for p in [0.5, THREE_SIGMA_PROBABILITY] {
            let r = radius_holding(p, mean, covariance).unwrap();
            for guess in [1e-6, 0.5 * r, 0.999 * r, r, 3.0 * r, 1e9, f64::NAN, -1.0] {
                let near = radius_holding_near(p, mean, covariance, Some(guess)).unwrap();
                assert!((near - r).abs() <= 1e-11 * r, "p {p}, guess {guess}: {near} against {r}");
            }
        }
    }
}
