//! The error budget: which error source makes which part of the error, from the sensitivities of
//! [`crate::run`].
//!
//! For each of the 33 sources of the article (24 sensor parameters, the initial position,
//! velocity and attitude errors) its **contribution** to every component (`dx .. dgamma`, `phi`)
//! at one output time is the linear model (8) run with that source alone at its present value and
//! every other source zero: `S(t) p(x_s)`, the source mapped exactly to `p` (a scale error alone
//! gives `M = K`, a non-orthogonality alone `M = N`) and the angles taken by eq. (9).
//!
//! Beside the contributions stand their **sum** and the **total**, the run with every source at once
//! (equal to [`Problem::run_linear`] to rounding). `dR`, `dV` and `phi` are linear in `p`, so the sum
//! differs from the total only through the terms that are not linear in the article's parameters:
//! the products `(1 + k_i) phi` of `M = (I + K)(I + N) - I`, and the joint initial attitude error
//! `A(angles + d) - A(angles)`. The angle errors (9) are nonlinear in `dA` as well, so their sum
//! misses the total by second-order terms (largest near pitch = +-90 deg).
//!
//! **Groups** (accelerometer bias / scale / non-orthogonality, gyro bias / scale /
//! non-orthogonality, initial position / velocity / attitude) are runs with the whole group at its
//! present values and the others zero.
//!
//! **Influence coefficients** are the first-order error per unit of each source in engineering units
//! (per m/s^2, ppm, arcmin for the accelerometer; deg/h, ppm, arcmin for the gyro; m, m/s, deg for
//! the initial errors), linearised about zero error: `d(component)/d(source)` at the nominal.
//!
//! Every value is SI with angles in radians (m, m/s, rad), like the run CSV ([`crate::CSV_HEADER`]).
use crate::analysis::{earth_map_at, mapped, EarthRow};
use crate::error::Result;
use crate::flight::LaunchFrame;

use crate::run::Problem;
use crate::run::{
    engineering_units, source_names, ArticleParameters, Components, Sensitivity, ARTICLE_PARAMETERS, COMPONENT_COUNT,
    GROUPS,
};

/// The columns of the budget CSV after `source`: all 12 components, `dx .. dgamma, phi_x .. phi_z`
/// (the errors of the run CSV, in its order).
pub const BUDGET_CSV_COMPONENTS: usize = COMPONENT_COUNT;

/// The contributions of every source to every component at one output time.
#[derive(Debug, Clone, PartialEq)]
pub struct Budget {
    /// The output time used, s (the output row nearest to the one asked for).
    pub t_s: f64,
    /// Its output row.
    pub row: usize,
    /// The 33 source names (`accelerometer.bias.x` .. `initial.attitude.gamma`).
    pub sources: Vec<&'static str>,
    /// The present value of each source, SI (m/s^2, 1, rad, rad/s, m, m/s, rad).
    pub present_si: Vec<f64>,
    /// Contribution of each source alone, per component of [`COMPONENTS`](crate::run::COMPONENTS) (m, m/s, rad).
    pub contributions: Vec<Components>,
    /// The sum of the contributions.
    pub sum: Components,
    /// The linear model with every source at once.
    pub total: Components,
    /// The nine groups: name and the run with the whole group alone.
    pub groups: Vec<(&'static str, Components)>,
    /// The same on the ground, with a launch site ([`Budget::with_earth`]); else `None`.
    pub earth: Option<EarthBudget>,
}

/// A [`Budget`] in the Earth-fixed frame: each contribution's `dR`, `dV` mapped to the nine
/// columns of `errors_earth.csv` (m, m/s) by the row's Earth map, linear, so they add up as the
/// inertial ones do.
#[derive(Debug, Clone, PartialEq)]
pub struct EarthBudget {
    /// Contribution of each source alone (the order of [`Budget::sources`]).
    pub contributions: Vec<EarthRow>,
    /// Their sum.
    pub sum: EarthRow,
    /// Every source at once.
    pub total: EarthRow,
    /// The nine groups.
    pub groups: Vec<(&'static str, EarthRow)>,
}

impl Budget {
    /// The budget of present values `x` at output row `row` of `sensitivity`.
    #[must_use]
    pub fn from_sensitivity(sensitivity: &Sensitivity, x: &ArticleParameters, row: usize) -> Self {
        let alone = |keep: &dyn Fn(usize) -> bool| sensitivity.components(row, &sensitivity.map.exact(&x.only(keep)));
        let contributions: Vec<Components> = (0..ARTICLE_PARAMETERS)
            .map(|j| if x.values[j] == 0.0 { [0.0; COMPONENT_COUNT] } else { alone(&|i| i == j) })
            .collect();
        let mut sum = [0.0; COMPONENT_COUNT];
        for c in &contributions {
            for (s, v) in sum.iter_mut().zip(c) {
                *s += v;
            }
        }
        let groups = GROUPS.iter().map(|(name, range)| (*name, alone(&|i| range.contains(&i)))).collect();
        Self {
            t_s: sensitivity.t_s[row],
            row,
            sources: source_names(x.attitude).to_vec(),
            present_si: x.values.to_vec(),
            contributions,
            sum,
            total: sensitivity.components(row, &sensitivity.map.exact(x)),
            groups,
            earth: None,
        }
    }

    /// This budget with its [`EarthBudget`] on the ground of `frame` (`None`: unchanged), the
    /// budget's row of `sensitivity`.
    #[must_use]
    pub fn with_earth(mut self, frame: Option<&LaunchFrame>, sensitivity: &Sensitivity) -> Self {
        if let Some(frame) = frame {
            let m = earth_map_at(frame, sensitivity, self.row);
            self.earth = Some(EarthBudget {
                contributions: self.contributions.iter().map(|c| mapped(&m, c)).collect(),
                sum: mapped(&m, &self.sum),
                total: mapped(&m, &self.total),
                groups: self.groups.iter().map(|(n, c)| (*n, mapped(&m, c))).collect(),
            });
        }
        self
    }

    /// `(source index, contribution)` to component `component` (index into [`COMPONENTS`](crate::run::COMPONENTS)),
    /// largest magnitude first.
    #[must_use]
    pub fn ranked(&self, component: usize) -> Vec<(usize, f64)> {
        let mut out: Vec<(usize, f64)> = self.contributions.iter().map(|c| c[component]).enumerate().collect();
        out.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()).then(a.0.cmp(&b.0)));
        out
    }

    /// The groups ranked by magnitude for component `component`.
    #[must_use]
    pub fn ranked_groups(&self, component: usize) -> Vec<(&'static str, f64)> {
        let mut out: Vec<(&'static str, f64)> = self.groups.iter().map(|(n, c)| (*n, c[component])).collect();
        out.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
        out
    }
}

/// The budget of a problem's present errors at `at_s` (the nearest output time; `None`: the end).
pub fn budget(problem: &Problem, at_s: Option<f64>) -> Result<Budget> {
    let sensitivity = Sensitivity::compute(problem)?;
    let row = sensitivity.row_at(at_s)?;
    let budget = Budget::from_sensitivity(&sensitivity, &ArticleParameters::from_problem(problem), row);
    Ok(budget.with_earth(problem.launch.as_ref(), &sensitivity))
}

/// Influence coefficients: the first-order change of every component per engineering unit of each
/// source, about zero error, at one output time.
#[derive(Debug, Clone, PartialEq)]
pub struct InfluenceTable {
    /// The output time used, s.
    pub t_s: f64,
    /// The 33 source names.
    pub sources: Vec<&'static str>,
    /// The engineering unit of each source (`m/s^2`, `ppm`, `arcmin`, `deg/h`, `m`, `m/s`, `deg`).
    pub units: Vec<&'static str>,
    /// Per source, the change of each component of [`COMPONENTS`](crate::run::COMPONENTS) (m, m/s, rad) per unit.
    pub coefficients: Vec<Components>,
}

impl InfluenceTable {
    /// The table at output row `row`, with the attitude error read as `attitude` says.
    #[must_use]
    pub fn from_sensitivity(
        sensitivity: &Sensitivity,
        row: usize,
        attitude: crate::run::AttitudeParametrization,
    ) -> Self {
        let zero = ArticleParameters { values: [0.0; ARTICLE_PARAMETERS], attitude };
        let jacobian = sensitivity.component_jacobian(row, &zero);
        let units = engineering_units();
        let coefficients = (0..ARTICLE_PARAMETERS)
            .map(|j| {
                let mut c = [0.0; COMPONENT_COUNT];
                for (k, v) in c.iter_mut().enumerate() {
                    *v = jacobian[(k, j)] * units[j].1;
                }
                c
            })
            .collect();
        Self {
            t_s: sensitivity.t_s[row],
            sources: source_names(attitude).to_vec(),
            units: units.iter().map(|u| u.0).collect(),
            coefficients,
        }
    }
}

/// The influence coefficients of a problem's nominal at `at_s` (`None`: the end).
pub fn influence_coefficients(problem: &Problem, at_s: Option<f64>) -> Result<InfluenceTable> {
    let sensitivity = Sensitivity::compute(problem)?;
    let row = sensitivity.row_at(at_s)?;
    Ok(InfluenceTable::from_sensitivity(&sensitivity, row, ArticleParameters::from_problem(problem).attitude))
}
