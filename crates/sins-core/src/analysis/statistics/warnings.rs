//! Where the spread passes what the linear model can answer: the linearity of the 3-sigma tail,
//! parameters too large for first order, and spreads of position that reach the Earth's centre.
use crate::analysis::{Covariance, Uncertainty};
use crate::error::short;
use crate::model::Gravity;
use crate::run::LINEARITY_LIMIT;
use crate::run::{Components, Sensitivity};
use crate::units::DEG;
use nalgebra::Vector3;

/// How far 3 sigma may reach before the statistics warn: twice [`LINEARITY_LIMIT`], since a run
/// warns at the limit and the 3-sigma samples are the tail (the typical sample is a third of it;
/// the article's sensor table reaches 3.0 deg of `|phi|` at 3 sigma, where the exact-error Monte
/// Carlo agrees with the linear one to 1 %).
pub const STATISTICS_LINEARITY_LIMIT: f64 = 2.0 * LINEARITY_LIMIT;

/// Warnings where 3 sigma passes [`STATISTICS_LINEARITY_LIMIT`]: of a scale or non-orthogonality
/// parameter, or of the attitude error `|phi|` at some time. The covariance and the linear Monte
/// Carlo then drop terms of that relative size in the tail; the exact-error Monte Carlo does not.
/// ([`validity_warnings`] adds the position's rule.)
#[must_use]
pub fn linearity_warnings(covariance: &Covariance, uncertainty: &Uncertainty) -> Vec<String> {
    let mut out = parameter_warnings(uncertainty);
    out.extend(spread_warnings(&covariance.t_s, &covariance.sigma, None));
    out
}

/// [`linearity_warnings`] and the position's rule, as a run has it: 3 sigma of `|dR|` against the
/// nominal's distance to the Earth's centre at the sensitivities' rows (with gravity on).
#[must_use]
pub fn validity_warnings(
    covariance: &Covariance,
    uncertainty: &Uncertainty,
    sensitivity: &Sensitivity,
    gravity: &Gravity,
) -> Vec<String> {
    let positions: Vec<Vector3<f64>> = sensitivity.nominal.iter().map(|n| n.r_m).collect();
    let centre = (gravity.mu_m3_s2 > 0.0).then_some(gravity.earth_center_m);
    let mut out = parameter_warnings(uncertainty);
    out.extend(spread_warnings(&covariance.t_s, &covariance.sigma, centre.map(|c| (&positions[..], c))));
    out
}

/// The warning on the random constants' spread: 3 sigma of a scale or non-orthogonality parameter
/// past [`STATISTICS_LINEARITY_LIMIT`] (the largest).
#[must_use]
pub fn parameter_warnings(uncertainty: &Uncertainty) -> Vec<String> {
    let sd = uncertainty.standard_deviation();
    let names = crate::run::source_names(uncertainty.attitude.unwrap_or_default());
    let matrix_parameters = (3..12).chain(15..24);
    matrix_parameters
        .filter(|&j| 3.0 * sd[j] > STATISTICS_LINEARITY_LIMIT)
        .max_by(|&a, &b| sd[a].total_cmp(&sd[b]))
        .map(|j| {
            format!(
                "3 sigma of {} is {:.3e} (more than {STATISTICS_LINEARITY_LIMIT}): the linear model (8) drops terms of that \
                 relative size; compare with nonlinear runs",
                names[j],
                3.0 * sd[j]
            )
        })
        .into_iter()
        .collect()
}

/// The warnings on a spread at rows with times `t_s` and sigmas `sigma` (m, m/s, rad): 3 sigma of
/// `|phi|` past [`STATISTICS_LINEARITY_LIMIT`] rad, and, given the rows' nominal positions and the
/// Earth's centre, 3 sigma of `|dR|` past that fraction of the distance between them (the rules
/// of a run's warnings, [`crate::run::LINEARITY_LIMIT`], on the 3-sigma tail). Each names its
/// worst time.
#[must_use]
pub fn spread_warnings(
    t_s: &[f64],
    sigma: &[Components],
    positions: Option<(&[Vector3<f64>], Vector3<f64>)>,
) -> Vec<String> {
    let mut out = Vec::new();
    let phi = |s: &Components| 3.0 * (s[9] * s[9] + s[10] * s[10] + s[11] * s[11]).sqrt();
    if let Some((row, s)) = sigma.iter().enumerate().max_by(|a, b| phi(a.1).total_cmp(&phi(b.1))) {
        if phi(s) > STATISTICS_LINEARITY_LIMIT {
            out.push(format!(
                "3 sigma of the attitude error |phi| reaches {:.4} deg at t = {} s (more than {STATISTICS_LINEARITY_LIMIT} rad = \
                 {:.2} deg): the linear model (8) drops terms of that relative size; compare with nonlinear runs",
                phi(s) / DEG,
                short(t_s[row]),
                STATISTICS_LINEARITY_LIMIT / DEG
            ));
        }
    }
    if let Some((r_m, centre)) = positions {
        let dr = |s: &Components| 3.0 * (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
        let relative = |row: usize| dr(&sigma[row]) / (r_m[row] - centre).norm();
        if let Some(row) = (0..sigma.len().min(r_m.len())).max_by(|&a, &b| relative(a).total_cmp(&relative(b))) {
            if relative(row) > STATISTICS_LINEARITY_LIMIT {
                out.push(format!(
                    "3 sigma of the position error |dR| reaches {} m at t = {} s, {:.3} of the distance to the Earth's centre \
                     (more than {STATISTICS_LINEARITY_LIMIT}): the linear model (8) drops terms of that relative size (the \
                     gravity gradient's); the statistics mean little there; compare with nonlinear runs",
                    short(dr(&sigma[row])),
                    short(t_s[row]),
                    relative(row)
                ));
            }
        }
    }
    out
}
