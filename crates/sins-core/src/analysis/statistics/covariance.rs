//! The covariance of the random constants propagated through the sensitivities to first order,
//! `sigma_c(t)^2 = (R_c S(t)) J Sigma_x J^T (R_c S(t))^T` (see the folder's doc), and its check
//! for overflow naming the source.
use crate::analysis::Uncertainty;
use crate::error::{short, Result, SinsError};
use crate::run::{
    component_rows, components_of, ArticleParameters, Components, Sensitivity, ARTICLE_PARAMETERS, COMPONENTS,
    COMPONENT_COUNT, GROUP_COUNT, LINEAR_PARAMETERS,
};
use nalgebra::SMatrix;

/// The covariance of the 12 components at one time (m, m/s, rad; in the order of [`COMPONENTS`]).
pub type ComponentCovariance = SMatrix<f64, COMPONENT_COUNT, COMPONENT_COUNT>;

/// The linear propagation: the mean (the linear model at the present values), the covariance and
/// the standard deviation of every component at every output time.
#[derive(Debug, Clone, PartialEq)]
pub struct Covariance {
    /// Output times, s.
    pub t_s: Vec<f64>,
    /// The linear model (8) at the mean, components of [`COMPONENTS`] (m, m/s, rad).
    pub mean: Vec<Components>,
    /// 1-sigma of each component, the square root of the covariance's diagonal (m, m/s, rad).
    pub sigma: Vec<Components>,
    /// The covariance of the components, `(R S) Sigma (R S)^T` (plus the noise's, with noise): what
    /// any linear map of the components (the Earth-fixed errors) takes its covariance from.
    pub covariance: Vec<ComponentCovariance>,
}

/// The first-order map from standardised parameters (one unit = one standard deviation) to the
/// components at each output row: `C(t) = R(t) S(t) J diag(sd)`, 12x33.
pub(crate) struct Propagation {
    scaled_jacobian: SMatrix<f64, LINEAR_PARAMETERS, ARTICLE_PARAMETERS>,
    mean_p: crate::run::LinearParameters,
}

impl Propagation {
    pub(crate) fn new(sensitivity: &Sensitivity, mean: &ArticleParameters, uncertainty: &Uncertainty) -> Self {
        let sd = uncertainty.standard_deviation();
        let mut scaled_jacobian = sensitivity.map.jacobian(mean);
        for (j, s) in sd.iter().enumerate() {
            scaled_jacobian.column_mut(j).scale_mut(*s);
        }
        Self { scaled_jacobian, mean_p: sensitivity.map.exact(mean) }
    }

    /// `(mean components, C)` at `row`.
    pub(crate) fn at(
        &self,
        sensitivity: &Sensitivity,
        row: usize,
    ) -> (Components, SMatrix<f64, COMPONENT_COUNT, ARTICLE_PARAMETERS>) {
        let e = sensitivity.error_state(row, &self.mean_p);
        let a = &sensitivity.nominal[row].a;
        let rows = component_rows(a, &e.da, sensitivity.attitude_extraction);
        let mean = components_of(a, &e, sensitivity.attitude_extraction);
        (mean, rows * sensitivity.matrices[row] * self.scaled_jacobian)
    }

    /// The variance of each component by group at `row` (their sum over groups is the variance).
    pub(crate) fn variance_by_group(
        c: &SMatrix<f64, COMPONENT_COUNT, ARTICLE_PARAMETERS>,
    ) -> [[f64; GROUP_COUNT]; COMPONENT_COUNT] {
        let mut out = [[0.0; GROUP_COUNT]; COMPONENT_COUNT];
        for (g, (_, range)) in crate::run::GROUPS.iter().enumerate() {
            for (k, row) in out.iter_mut().enumerate() {
                row[g] = range.clone().map(|j| c[(k, j)].powi(2)).sum();
            }
        }
        out
    }
}

/// The covariance of every component at every output time, by linear propagation.
#[must_use]
pub fn covariance(sensitivity: &Sensitivity, mean: &ArticleParameters, uncertainty: &Uncertainty) -> Covariance {
    let propagation = Propagation::new(sensitivity, mean, uncertainty);
    let n = sensitivity.len();
    let (mut means, mut sigma, mut full) = (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
    for row in 0..n {
        let (m, c) = propagation.at(sensitivity, row);
        means.push(m);
        let mut s = [0.0; COMPONENT_COUNT];
        for (k, v) in s.iter_mut().enumerate() {
            *v = c.row(k).norm();
        }
        sigma.push(s);
        full.push(c * c.transpose());
    }
    Covariance { t_s: sensitivity.t_s.clone(), mean: means, sigma, covariance: full }
}

/// Refuses a covariance with a non-finite sigma, naming the source whose spread overflows it.
pub fn check_covariance(
    covariance: &Covariance,
    sensitivity: &Sensitivity,
    mean: &ArticleParameters,
    uncertainty: &Uncertainty,
) -> Result<()> {
    let Some((row, c)) = covariance.sigma.iter().enumerate().find_map(|(row, s)| {
        (0..COMPONENT_COUNT).find(|&c| !(s[c].is_finite() && covariance.mean[row][c].is_finite())).map(|c| (row, c))
    }) else {
        return Ok(());
    };
    let propagation = Propagation::new(sensitivity, mean, uncertainty);
    let (_, map) = propagation.at(sensitivity, row);
    let names = crate::run::source_names(mean.attitude);
    // The source whose own contribution is not finite, else the one contributing most.
    let j = (0..ARTICLE_PARAMETERS)
        .find(|&j| !(map[(c, j)] * map[(c, j)]).is_finite())
        .or_else(|| (0..ARTICLE_PARAMETERS).max_by(|&a, &b| map[(c, a)].abs().total_cmp(&map[(c, b)].abs())))
        .unwrap_or(0);
    Err(SinsError::Invalid {
        field: format!("uncertainty ({})", names[j]),
        reason: format!(
            "its spread makes the covariance of {} at t = {} s overflow (sigma {}): no finite statistic follows; \
             such a spread is also far beyond the linear model",
            COMPONENTS[c],
            short(covariance.t_s[row]),
            short(covariance.sigma[row][c])
        ),
    })
}
