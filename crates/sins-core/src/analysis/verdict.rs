//! The verdict on requirements: each requirement's achieved value and margin, and the allocation of
//! the error budget among the sensor error groups, from the sensitivities of the linear model (8).
//!
//! # What is achieved
//! - `basis = "value"`: the linear model with the scenario's present errors, `|q(t)|`.
//! - `basis = "3sigma"`: `|mean(t)| + 3 sigma(t)`, the mean being the linear model at the present
//!   values and sigma that of the random constants (the linear propagation of
//!   [`crate::analysis`]) and of the sensor noise ([`crate::analysis`], the scenario's
//!   `[uncertainty.gyro]` / `[uncertainty.accelerometer]` processes) together: the sources are
//!   independent, so the variances add, `sigma^2 = var_constants + var_noise` per component. For a
//!   norm, `|mean vector| + 3 sqrt(trace of its covariance)`: the trace needs only the variances
//!   of its components, so the noise's variances are added there too. The noise has no mean: a
//!   `value` requirement does not see it. The noise covariance is recorded on the sensitivities'
//!   grid (every RK4 step when a requirement is `max` or at a time, else the output rows), the
//!   times checked to agree.
//!
//! `at = "end"` takes the end of the flight, `at = "max"` the largest value over every RK4 step
//! (whatever `output_every` keeps), `at = 30.0` (seconds of flight time) the RK4 step nearest to
//! 30 s (the result's `t_s` says which; a time outside the run is an error naming
//! `requirement[i].at`).
//! The verdict gives `margin = limit - achieved` and `ratio = achieved / limit` (met when <= 1).
//!
//! # Allocation
//! For each of the nine error groups of [`GROUPS`] whose present size is not zero (values, or
//! spread for a 3-sigma requirement), and, when some requirement is `3sigma`, each of the six
//! noise groups of [`NOISE_GROUPS`] with any noise, the largest multiple of its present size (a
//! constants' group: its present values and its spread scaled together; a noise group: its
//! densities and sigmas, so its variance by the multiple squared) for which every requirement is
//! still met with the other groups held; and the one uniform multiple of every group at once,
//! the noise groups included. A noise group is one process kind of one triad, all three axes
//! (`gyro.angle_random_walk`, `gyro.bias_instability`, `gyro.rate_random_walk`,
//! `accelerometer.velocity_random_walk`, `accelerometer.bias_instability`,
//! `accelerometer.acceleration_random_walk`): one datasheet line and one scenario key each, as the
//! constants' groups are one key each; a Gauss-Markov bias keeps its correlation time. Each noise
//! group's variance is propagated once at its present size and scaled (the covariance is linear
//! in each source's PSD and initial variance), so a check with every noise group costs up to six
//! noise covariances beside the sensitivities. The multiple is found on the
//! linear model by a scan over powers of two up to [`MAX_MULTIPLE`] and bisection to 1e-9
//! relative. For the 3-sigma basis the spread of a scaled group is its linearised spread at the
//! present values times the multiple (first order).
//!
//! In `check.json` ([`Verdict::to_json_string`]) each allocation's `binding` is the name of the
//! requirement that binds first (null when none does) and `binding_index` its 0-based index.
use crate::analysis::Inputs;
use crate::analysis::NoiseCovariance;
use crate::analysis::{earth_map_at, mapped, radius_holding, EarthRow, Measure, Quantity, THREE_SIGMA_PROBABILITY};
use crate::analysis::{At, Basis, Requirement, Requirements};
use crate::analysis::{Propagation, Uncertainty};
use crate::error::{Result, SinsError};
use crate::model::{NoiseModel, NOISE_SOURCES};
use crate::run::Problem;
use crate::run::{
    component_rows, ArticleParameters, Components, Sensitivity, COMPONENT_COUNT, EARTH_COLUMNS, GROUPS, GROUP_COUNT,
};
use nalgebra::SMatrix;
use serde::Serialize;
use std::fmt;

/// The largest multiple the allocation looks for; above it a group is reported unbounded.
pub const MAX_MULTIPLE: f64 = 1_048_576.0;

/// Number of noise groups of the allocation: one per process kind and triad.
pub const NOISE_GROUP_COUNT: usize = 6;

/// The noise groups of the allocation, after the nine groups of [`GROUPS`]: group `k` is the three
/// axes of sources `3k..3k + 3` of [`crate::model::NOISE_SOURCE_NAMES`] (one datasheet line, one
/// scenario key). Scaling a group by `m` scales its density or sigma by `m` (a Gauss-Markov
/// bias keeps its correlation time), so its variance by `m^2`.
pub const NOISE_GROUPS: [&str; NOISE_GROUP_COUNT] = [
    "gyro.angle_random_walk",
    "gyro.bias_instability",
    "gyro.rate_random_walk",
    "accelerometer.velocity_random_walk",
    "accelerometer.bias_instability",
    "accelerometer.acceleration_random_walk",
];

/// Every group the allocation scales: [`GROUPS`], then [`NOISE_GROUPS`].
const ALL_GROUPS: usize = GROUP_COUNT + NOISE_GROUP_COUNT;

/// The noise of `model` in noise group `k` of [`NOISE_GROUPS`] alone (the others zero).
#[must_use]
pub fn noise_group(model: &NoiseModel, k: usize) -> NoiseModel {
    let mut out = NoiseModel::default();
    let (from, to) = if k < 3 { (&model.gyro, &mut out.gyro) } else { (&model.accelerometer, &mut out.accelerometer) };
    match k % 3 {
        0 => to.white = from.white,
        1 => {
            to.bias_sigma = from.bias_sigma;
            to.correlation_s = from.correlation_s;
        }
        _ => to.random_walk = from.random_walk,
    }
    debug_assert!((0..NOISE_SOURCES).all(|j| out.source(j).is_active() == (j / 3 == k && model.source(j).is_active())));
    out
}

/// The verdict on one requirement.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RequirementResult {
    /// The requirement's label.
    pub name: String,
    /// The requirement as given.
    pub requirement: Requirement,
    /// The unit of `limit`, `achieved` and `margin`.
    pub unit: &'static str,
    /// What the linear model achieves.
    pub achieved: f64,
    /// When it is achieved, s (the end, or the time of the maximum).
    pub t_s: f64,
    /// `limit - achieved`.
    pub margin: f64,
    /// `achieved / limit`; met when <= 1.
    pub ratio: f64,
    /// `achieved <= limit`.
    pub met: bool,
}

/// How far a group may grow.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum AllocationStatus {
    /// Every requirement holds up to `multiple` and one fails just above it.
    Limited,
    /// Every requirement still holds at [`MAX_MULTIPLE`].
    Unbounded,
    /// No multiple checked (from 0 up) meets every requirement: the other groups alone fail.
    Infeasible,
}

/// The allocation of one group (or of all at once).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Allocation {
    /// The group name (`accelerometer.bias` .., `gyro.angle_random_walk` ..), or `uniform`.
    pub group: String,
    /// Limited, unbounded or infeasible.
    pub status: AllocationStatus,
    /// The largest multiple of the present size that meets every requirement ([`MAX_MULTIPLE`]
    /// when unbounded, 0 when infeasible).
    pub multiple: f64,
    /// The name (label) of the requirement that fails first above `multiple`; `binding` in
    /// `check.json` (null when none binds).
    #[serde(rename = "binding")]
    pub binding_name: Option<String>,
    /// The 0-based index of that requirement; `binding_index` in `check.json`.
    #[serde(rename = "binding_index")]
    pub binding: Option<usize>,
}

/// The verdict on a requirements file.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    /// One result per requirement, in the file's order.
    pub results: Vec<RequirementResult>,
    /// One allocation per group with a nonzero present size, in the order of [`GROUPS`], then the
    /// noise groups of [`NOISE_GROUPS`] (only with a `3sigma` requirement).
    pub allocation: Vec<Allocation>,
    /// The one multiple for every group at once.
    pub uniform: Allocation,
    /// Where the spread of a `3sigma` requirement passes the linear model's validity (the rules of
    /// [`crate::analysis::spread_warnings`]); the verdict then means little there. In
    /// `check.json` only when there is one (a verdict without keeps its released form).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
}

impl Verdict {
    /// True when every requirement is met.
    #[must_use]
    pub fn all_met(&self) -> bool {
        self.results.iter().all(|r| r.met)
    }

    /// The verdict as JSON (for `check.json`).
    pub fn to_json_string(&self) -> Result<String> {
        serde_json::to_string_pretty(self).map_err(|e| SinsError::Parse { message: e.to_string() })
    }
}

impl fmt::Display for Verdict {
    /// A table: one line per requirement, then the allocation.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let width = self.results.iter().map(|r| r.name.len()).max().unwrap_or(11).max(11);
        writeln!(
            f,
            "{:<width$}  {:>12}  {:>12}  {:>12}  {:>7}  verdict",
            "requirement", "achieved", "limit", "margin", "ratio"
        )?;
        for r in &self.results {
            writeln!(
                f,
                "{:<width$}  {:>12}  {:>12}  {:>12}  {:>7.3}  {}",
                r.name,
                format!("{:.4} {}", r.achieved, r.unit),
                format!("{} {}", r.requirement.limit, r.unit),
                format!("{:.4}", r.margin),
                r.ratio,
                if r.met { "met" } else { "NOT MET" }
            )?;
        }
        writeln!(f, "allocation: the largest multiple of each group's present size meeting every requirement")?;
        // As wide as the longest group's name (a noise group's reaches 38 characters), so the
        // values stay in one column.
        let groups = self.allocation.iter().chain(std::iter::once(&self.uniform));
        let group_width = groups.clone().map(|a| a.group.len()).max().unwrap_or(0).max(32);
        for a in groups {
            let value = match a.status {
                AllocationStatus::Limited => format!("{:.4}", a.multiple),
                AllocationStatus::Unbounded => format!(">= {MAX_MULTIPLE}"),
                AllocationStatus::Infeasible => "none (the others alone fail)".to_owned(),
            };
            let binding = a.binding.map(|i| format!("  (binding: {})", self.results[i].name)).unwrap_or_default();
            writeln!(f, "  {:<group_width$} {value}{binding}", a.group)?;
        }
        Ok(())
    }
}

/// The radius about the truth holding `probability` of the horizontal Gaussian of mean `e` (north,
/// east at 6, 7) and spread `v`; NaN (never met) should its covariance be invalid.
fn horizontal_radius(probability: f64, e: &EarthRow, v: &EarthSpread) -> f64 {
    let covariance = [[v[6], v[EARTH_COLUMNS]], [v[EARTH_COLUMNS], v[7]]];
    radius_holding(probability, [e[6], e[7]], covariance).unwrap_or(f64::NAN)
}

/// `achieved <= limit`; a NaN never meets a limit.
fn meets(achieved: f64, limit: f64) -> bool {
    achieved <= limit
}

/// The evaluation of every requirement for scaled groups.
struct Evaluator<'a> {
    sensitivity: &'a Sensitivity,
    present: ArticleParameters,
    requirements: &'a [Requirement],
    /// The rows evaluated: every row when some requirement is `max`, else the rows of `targets`.
    rows: Vec<usize>,
    /// Per requirement, its one output row (`end`, a time), or `None` for `max` (every row).
    targets: Vec<Option<usize>>,
    /// Per evaluated row, the variance of each component by group at the present values.
    variance_by_group: Option<Vec<[[f64; GROUP_COUNT]; COMPONENT_COUNT]>>,
    /// Per noise group with any noise (its index into [`NOISE_GROUPS`]), per evaluated row, the
    /// variance of each component that the group's noise causes at its present size (empty
    /// without noise or without a 3-sigma requirement).
    noise_variance_by_group: Vec<(usize, Vec<Components>)>,
    /// With a requirement on the ground: per evaluated row, the Earth map of the components.
    earth_maps: Vec<EarthComponentMap>,
    /// With those and a spread asked for: per evaluated row, per group, the Earth-fixed spread.
    earth_spread_by_group: Option<Vec<[EarthSpread; GROUP_COUNT]>>,
    /// Per noise group of `noise_variance_by_group`, per evaluated row, its Earth-fixed spread.
    earth_noise_by_group: Vec<Vec<EarthSpread>>,
    /// With `[[aiding]]`: per evaluated row, the variance the fixes' own noise leaves (no group
    /// scales it); else empty.
    fixed_variance: Vec<Components>,
    /// The same on the ground.
    fixed_earth: Vec<EarthSpread>,
}

/// The Earth map of the 12 components at one time.
type EarthComponentMap = SMatrix<f64, EARTH_COLUMNS, COMPONENT_COUNT>;

/// The part of an Earth-fixed covariance a requirement reads: the nine variances, then the
/// covariance of north and east (for the horizontal error's ellipse).
type EarthSpread = [f64; EARTH_COLUMNS + 1];

/// The [`EarthSpread`] of the covariance `p` of the components through `m`.
fn earth_spread(m: &EarthComponentMap, p: &crate::analysis::ComponentCovariance) -> EarthSpread {
    let e = m * p * m.transpose();
    std::array::from_fn(|k| if k < EARTH_COLUMNS { e[(k, k)] } else { e[(6, 7)] })
}

impl Evaluator<'_> {
    /// The Earth-fixed spread at evaluated row `ri` with the groups scaled by `scales` (`None`
    /// without a spread or without a requirement on the ground).
    fn earth_spread(&self, ri: usize, scales: &[f64; ALL_GROUPS]) -> Option<EarthSpread> {
        self.earth_spread_by_group.as_ref().map(|v| {
            let mut out = [0.0; EARTH_COLUMNS + 1];
            for (g, spread) in v[ri].iter().enumerate() {
                for (o, x) in out.iter_mut().zip(spread) {
                    *o += x * scales[g] * scales[g];
                }
            }
            for ((k, _), rows) in self.noise_variance_by_group.iter().zip(&self.earth_noise_by_group) {
                let s = scales[GROUP_COUNT + k];
                for (o, x) in out.iter_mut().zip(&rows[ri]) {
                    *o += x * s * s;
                }
            }
            if let Some(fixed) = self.fixed_earth.get(ri) {
                for (o, x) in out.iter_mut().zip(fixed) {
                    *o += x;
                }
            }
            out
        })
    }

    /// The variance of each component at evaluated row `ri` with the groups scaled by `scales`
    /// (`None` without a 3-sigma requirement).
    fn variance(&self, ri: usize, scales: &[f64; ALL_GROUPS]) -> Option<Components> {
        self.variance_by_group.as_ref().map(|v| {
            let mut var = [0.0; COMPONENT_COUNT];
            for (c, by_group) in var.iter_mut().zip(&v[ri]) {
                *c = by_group.iter().zip(scales).map(|(v, s)| v * s * s).sum();
            }
            // The noise: independent of the constants, its variance adds; linear in each
            // source's PSD (and initial variance), so a group scaled by m has m^2 times it.
            for (k, rows) in &self.noise_variance_by_group {
                let s = scales[GROUP_COUNT + k];
                for (c, n) in var.iter_mut().zip(&rows[ri]) {
                    *c += n * s * s;
                }
            }
            if let Some(fixed) = self.fixed_variance.get(ri) {
                for (c, n) in var.iter_mut().zip(fixed) {
                    *c += n;
                }
            }
            var
        })
    }

    /// The statistics' validity warnings on the spread at the present sizes, over the evaluated
    /// rows ([`crate::analysis::spread_warnings`]); none without a 3-sigma requirement.
    fn warnings(&self, uncertainty: Option<&Uncertainty>, gravity: &crate::model::Gravity) -> Vec<String> {
        let (Some(u), Some(_)) = (uncertainty, &self.variance_by_group) else { return Vec::new() };
        let ones = [1.0; ALL_GROUPS];
        let sigma: Vec<Components> =
            (0..self.rows.len()).filter_map(|ri| self.variance(ri, &ones)).map(|v| v.map(f64::sqrt)).collect();
        let t_s: Vec<f64> = self.rows.iter().map(|&r| self.sensitivity.t_s[r]).collect();
        let positions: Vec<_> = self.rows.iter().map(|&r| self.sensitivity.nominal[r].r_m).collect();
        let centre = (gravity.mu_m3_s2 > 0.0).then_some(gravity.earth_center_m);
        let mut out = crate::analysis::parameter_warnings(u);
        out.extend(crate::analysis::spread_warnings(&t_s, &sigma, centre.map(|c| (&positions[..], c))));
        out
    }

    /// `(achieved in the quantity's unit, time)` per requirement, with group `g` scaled by
    /// `scales[g]` (the groups of [`GROUPS`], then those of [`NOISE_GROUPS`]).
    fn achieved(&self, scales: &[f64; ALL_GROUPS]) -> Vec<(f64, f64)> {
        let mut x = self.present;
        for (g, (_, range)) in GROUPS.iter().enumerate() {
            for j in range.clone() {
                x.values[j] *= scales[g];
            }
        }
        let p = self.sensitivity.map.exact(&x);
        let last = self.sensitivity.last();
        let mut out = vec![(f64::NEG_INFINITY, self.sensitivity.t_s[last]); self.requirements.len()];
        for (ri, &row) in self.rows.iter().enumerate() {
            let mean = self.sensitivity.components(row, &p);
            let variance = self.variance(ri, scales);
            let earth_mean = self.earth_maps.get(ri).map(|m| mapped(m, &mean));
            let earth_spread = self.earth_spread(ri, scales);
            for ((r, o), target) in self.requirements.iter().zip(out.iter_mut()).zip(&self.targets) {
                if target.is_some_and(|t| t != row) {
                    continue;
                }
                let three_sigma = r.basis == Basis::ThreeSigma;
                let value = match (r.quantity.measure(), &earth_mean) {
                    (Measure::Components(range, norm), _) => {
                        let magnitude =
                            |v: &[f64]| if norm { v.iter().map(|x| x * x).sum::<f64>().sqrt() } else { v[0].abs() };
                        let mut value = magnitude(&mean[range.clone()]);
                        if let (true, Some(var)) = (three_sigma, &variance) {
                            value += 3.0 * var[range].iter().sum::<f64>().sqrt();
                        }
                        value
                    }
                    (Measure::Earth(k), Some(e)) => {
                        let spread = earth_spread.filter(|_| three_sigma).map_or(0.0, |v| 3.0 * v[k].max(0.0).sqrt());
                        e[k].abs() + spread
                    }
                    (Measure::Horizontal, Some(e)) => match (three_sigma, &earth_spread) {
                        (true, Some(v)) => horizontal_radius(THREE_SIGMA_PROBABILITY, e, v),
                        _ => e[6].hypot(e[7]),
                    },
                    (Measure::Cep50, Some(e)) => earth_spread.map_or(f64::NAN, |v| horizontal_radius(0.5, e, &v)),
                    // Refused before: a requirement on the ground needs a site.
                    (_, None) => f64::NAN,
                };
                let value = value / r.quantity.si_per_unit();
                if value > o.0 {
                    *o = (value, self.sensitivity.t_s[row]);
                }
            }
        }
        out
    }

    /// The requirement failing worst (largest ratio) when any fails.
    fn failing(&self, scales: &[f64; ALL_GROUPS]) -> Option<usize> {
        let achieved = self.achieved(scales);
        let worst = achieved
            .iter()
            .zip(self.requirements)
            .enumerate()
            .filter(|(_, ((a, _), r))| !meets(*a, r.limit))
            .max_by(|(_, ((a, _), r)), (_, ((b, _), s))| (a / r.limit).total_cmp(&(b / s.limit)));
        worst.map(|(i, _)| i)
    }

    /// The largest multiple of the groups in `which` (the others at 1).
    fn allocate(&self, group: &str, which: &[usize]) -> Allocation {
        let scales = |m: f64| {
            let mut s = [1.0; ALL_GROUPS];
            for &g in which {
                s[g] = m;
            }
            s
        };
        let result = |status, multiple, binding: Option<usize>| Allocation {
            group: group.to_owned(),
            status,
            multiple,
            binding_name: binding.map(|i| self.requirements[i].label()),
            binding,
        };
        if self.failing(&scales(MAX_MULTIPLE)).is_none() {
            return result(AllocationStatus::Unbounded, MAX_MULTIPLE, None);
        }
        // Scan down from the top for the largest feasible grid point: 2^20 .. 2^-20, then 0.
        let mut grid: Vec<f64> = (-20..=20).rev().map(|k| 2.0_f64.powi(k)).collect();
        grid.push(0.0);
        let Some(k) = grid.iter().position(|&m| self.failing(&scales(m)).is_none()) else {
            return result(AllocationStatus::Infeasible, 0.0, self.failing(&scales(0.0)));
        };
        let (mut lo, mut hi) = (grid[k], if k == 0 { MAX_MULTIPLE } else { grid[k - 1] });
        for _ in 0..200 {
            if hi - lo <= 1e-9 * hi {
                break;
            }
            let mid = if lo == 0.0 { 0.5 * hi } else { (lo * hi).sqrt() };
            if self.failing(&scales(mid)).is_none() {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        result(AllocationStatus::Limited, lo, self.failing(&scales(hi)))
    }
}

/// The verdict on `requirements` for `inputs`: a `value` requirement reads the run at the mean, a
/// `3sigma` one the sigma of the random constants of `inputs.uncertainty` (required then) and of the
/// sensor noise together (the noise plays no part in a `value` requirement: its mean is zero). A
/// noise group with any noise is allocated when some requirement is `3sigma`.
#[allow(clippy::too_many_lines)]
pub fn check(inputs: &Inputs, requirements: &Requirements) -> Result<Verdict> {
    let (problem, uncertainty, noise) = (&inputs.problem, inputs.uncertainty.as_ref(), &inputs.noise);
    requirements.validate()?;
    noise.validate()?;
    let reqs = &requirements.requirement;
    // A spread is read by a 3-sigma requirement and by a CEP50.
    let is_cep = |r: &Requirement| r.quantity == Quantity::Cep50;
    let three_sigma = reqs.iter().any(|r| r.basis == Basis::ThreeSigma || is_cep(r));
    if let (true, None) = (three_sigma, uncertainty) {
        let i = reqs.iter().position(|r| r.basis == Basis::ThreeSigma || is_cep(r)).unwrap_or(0);
        let (key, what) = if is_cep(&reqs[i]) { ("quantity", "cep50") } else { ("basis", "3sigma") };
        return Err(SinsError::Invalid {
            field: format!("requirement[{i}].{key}"),
            reason: format!("{what} needs an [uncertainty] section in the scenario"),
        });
    }
    let on_the_ground = reqs.iter().any(|r| r.quantity.on_the_ground());
    if let (true, None) = (on_the_ground, &problem.launch) {
        let i = reqs.iter().position(|r| r.quantity.on_the_ground()).unwrap_or(0);
        return Err(SinsError::Invalid {
            field: format!("requirement[{i}].quantity"),
            reason: format!(
                "{} is an error on the ground: it needs a [launch] site (or a geodetic trajectory)",
                reqs[i].quantity.name()
            ),
        });
    }
    let present = match uncertainty {
        Some(u) => u.mean_for(problem)?,
        None => ArticleParameters::from_problem(problem),
    };
    // A maximum is over every RK4 step, not only the output rows that `output_every` keeps; a
    // time is the step nearest it.
    let every_step = reqs.iter().any(|r| r.at != At::End);
    let sensitivity =
        if every_step { Sensitivity::compute_every_step(problem)? } else { Sensitivity::compute(problem)? };
    let targets = target_rows(&sensitivity, reqs)?;
    let rows = evaluated_rows(&targets, sensitivity.len());
    let earth_maps: Vec<EarthComponentMap> = match (&problem.launch, on_the_ground) {
        (Some(frame), true) => rows.iter().map(|&row| earth_map_at(frame, &sensitivity, row)).collect(),
        _ => Vec::new(),
    };
    // The aided covariance at the sensitivities' rows (every step for a requirement at a time).
    let dense_inputs;
    let aided_inputs = if every_step {
        let mut dense = inputs.clone();
        dense.problem.output_every = 1;
        dense_inputs = dense;
        &dense_inputs
    } else {
        inputs
    };
    let aided = crate::analysis::Setup::new(aided_inputs)?.filter(|s| !s.fixes.is_empty());
    if aided.is_some() {
        refuse_with_aiding(reqs)?;
    }
    let (variance_by_group, earth_spread_by_group) = match (three_sigma, uncertainty, aided.is_some()) {
        (true, Some(u), false) => {
            let propagation = Propagation::new(&sensitivity, &present, u);
            let maps: Vec<_> = rows.iter().map(|&row| propagation.at(&sensitivity, row).1).collect();
            let earth = (!earth_maps.is_empty()).then(|| {
                maps.iter()
                    .zip(&earth_maps)
                    .map(|(c, m)| {
                        let mc = m * c;
                        std::array::from_fn(|g| {
                            let range = GROUPS[g].1.clone();
                            let var = |k: usize| range.clone().map(|j| mc[(k, j)] * mc[(k, j)]).sum::<f64>();
                            std::array::from_fn(|k| {
                                if k < EARTH_COLUMNS {
                                    var(k)
                                } else {
                                    range.clone().map(|j| mc[(6, j)] * mc[(7, j)]).sum()
                                }
                            })
                        })
                    })
                    .collect()
            });
            (Some(maps.iter().map(Propagation::variance_by_group).collect()), earth)
        }
        _ => (None, None),
    };
    let noise_groups: Vec<usize> = if three_sigma && uncertainty.is_some() {
        (0..NOISE_GROUP_COUNT).filter(|&k| !noise_group(noise, k).is_zero()).collect()
    } else {
        Vec::new()
    };
    let noise = NoiseRows { noise, groups: &noise_groups, rows: &rows, every_step, earth_maps: &earth_maps };
    let (mut variance_by_group, mut earth_spread_by_group) = (variance_by_group, earth_spread_by_group);
    let (noise_variance_by_group, earth_noise_by_group, fixed_variance, fixed_earth) = if let Some(setup) = &aided {
        let spreads = aided_spreads(setup, &sensitivity, &rows, &earth_maps, &noise_groups)?;
        variance_by_group = Some(spreads.constants);
        earth_spread_by_group = spreads.earth_constants;
        (spreads.noise, spreads.earth_noise, spreads.fixed, spreads.earth_fixed)
    } else {
        let (n, e) = noise_variance_by_group(problem, &sensitivity, &present, &noise)?;
        (n, e, Vec::new(), Vec::new())
    };
    let evaluator = Evaluator {
        sensitivity: &sensitivity,
        present,
        requirements: reqs,
        rows,
        targets,
        variance_by_group,
        noise_variance_by_group,
        earth_maps,
        earth_spread_by_group,
        earth_noise_by_group,
        fixed_variance,
        fixed_earth,
    };
    let results = requirement_results(&evaluator, reqs);
    // The groups to allocate: the constants' groups with a present value or (for 3sigma) a spread,
    // then the noise groups with noise.
    let sized: Vec<usize> = (0..GROUP_COUNT)
        .filter(|&g| {
            GROUPS[g].1.clone().any(|j| evaluator.present.values[j] != 0.0)
                || (three_sigma && uncertainty.is_some_and(|u| u.group_is_uncertain(g)))
        })
        .collect();
    let mut allocation: Vec<Allocation> = sized.iter().map(|&g| evaluator.allocate(GROUPS[g].0, &[g])).collect();
    allocation.extend(noise_groups.iter().map(|&k| evaluator.allocate(NOISE_GROUPS[k], &[GROUP_COUNT + k])));
    let all: Vec<usize> = sized.iter().copied().chain(noise_groups.iter().map(|k| GROUP_COUNT + k)).collect();
    let uniform = evaluator.allocate("uniform", &all);
    let warnings = evaluator.warnings(uncertainty, &problem.gravity);
    Ok(Verdict { results, allocation, uniform, warnings })
}

/// What the requirements cannot read with `[[aiding]]`: a `value` (the deterministic run is not
/// what an aided SINS shows), a CEP50 (a value too), a maximum (the sawtooth between fixes would
/// need every step's parts).
fn refuse_with_aiding(reqs: &[Requirement]) -> Result<()> {
    for (i, r) in reqs.iter().enumerate() {
        let (key, reason) = if r.quantity == Quantity::Cep50 {
            ("quantity", "cep50 reads the mean error, which the fixes change: with [[aiding]] use horizontal at basis = \"3sigma\"")
        } else if r.basis != Basis::ThreeSigma {
            ("basis", "with [[aiding]] a requirement reads the aided statistics: basis = \"3sigma\"")
        } else if r.at == At::Max {
            ("at", "with [[aiding]] a maximum over every step is not evaluated: give the time (at = t) or \"end\"")
        } else {
            continue;
        };
        return Err(SinsError::Invalid { field: format!("requirement[{i}].{key}"), reason: reason.into() });
    }
    Ok(())
}

/// The spreads of an aided scenario at the evaluated rows, per group (docs/METHOD.md section 10:
/// with the filter's gains fixed, each source's part of the true covariance; scaling a group
/// scales its part's variance by the square, the gains held).
struct AidedSpreads {
    constants: Vec<[[f64; GROUP_COUNT]; COMPONENT_COUNT]>,
    earth_constants: Option<Vec<[EarthSpread; GROUP_COUNT]>>,
    noise: Vec<(usize, Vec<Components>)>,
    earth_noise: Vec<Vec<EarthSpread>>,
    fixed: Vec<Components>,
    earth_fixed: Vec<EarthSpread>,
}

fn aided_spreads(
    setup: &crate::analysis::Setup<'_>,
    sensitivity: &Sensitivity,
    rows: &[usize],
    earth_maps: &[EarthComponentMap],
    noise_groups: &[usize],
) -> Result<AidedSpreads> {
    let mut sorted = rows.to_vec();
    sorted.sort_unstable();
    sorted.dedup();
    let keep = crate::analysis::Keep { parts_at: sorted.clone(), ..Default::default() };
    let cov = crate::analysis::aided_covariance(setup, &keep)?;
    if cov.parts.len() != sorted.len() {
        return Err(SinsError::Invalid {
            field: "aiding".into(),
            reason: format!(
                "the aided covariance kept {} rows of parts, the requirements read {}: the rows do not align",
                cov.parts.len(),
                sorted.len()
            ),
        });
    }
    let parts_at = |row: usize| &cov.parts[sorted.binary_search(&row).unwrap_or(0)];
    let maps = crate::analysis::component_maps(sensitivity, &setup.mean);
    let zero_earth = [0.0; EARTH_COLUMNS + 1];
    let mut out = AidedSpreads {
        constants: Vec::with_capacity(rows.len()),
        earth_constants: (!earth_maps.is_empty()).then(Vec::new),
        noise: noise_groups.iter().map(|&k| (k, Vec::with_capacity(rows.len()))).collect(),
        earth_noise: noise_groups.iter().map(|_| Vec::new()).collect(),
        fixed: Vec::with_capacity(rows.len()),
        earth_fixed: Vec::new(),
    };
    for (ri, &row) in rows.iter().enumerate() {
        let parts = parts_at(row);
        let c = &maps[row];
        let mut constants = [[0.0; GROUP_COUNT]; COMPONENT_COUNT];
        let mut earth_constants = [zero_earth; GROUP_COUNT];
        let mut noise = vec![[0.0; COMPONENT_COUNT]; NOISE_GROUP_COUNT];
        let mut earth_noise = vec![zero_earth; NOISE_GROUP_COUNT];
        let (mut fixed, mut earth_fixed) = ([0.0; COMPONENT_COUNT], zero_earth);
        for (s, part) in parts.iter().enumerate() {
            let p = c * part * c.transpose();
            let e = earth_maps.get(ri).map_or(zero_earth, |m| earth_spread(m, &p));
            let add = |to: &mut EarthSpread| to.iter_mut().zip(&e).for_each(|(t, x)| *t += x);
            if s < crate::run::ARTICLE_PARAMETERS {
                let g = crate::run::group_of(s);
                for (k, row) in constants.iter_mut().enumerate() {
                    row[g] += p[(k, k)];
                }
                add(&mut earth_constants[g]);
            } else if s < crate::run::ARTICLE_PARAMETERS + crate::model::NOISE_SOURCES {
                let k = (s - crate::run::ARTICLE_PARAMETERS) / 3;
                for (c, v) in noise[k].iter_mut().enumerate() {
                    *v += p[(c, c)];
                }
                add(&mut earth_noise[k]);
            } else {
                for (c, v) in fixed.iter_mut().enumerate() {
                    *v += p[(c, c)];
                }
                add(&mut earth_fixed);
            }
        }
        out.constants.push(constants);
        if let Some(e) = out.earth_constants.as_mut() {
            e.push(earth_constants);
        }
        for ((k, rows), earth) in out.noise.iter_mut().zip(out.earth_noise.iter_mut()) {
            rows.push(noise[*k]);
            earth.push(earth_noise[*k]);
        }
        out.fixed.push(fixed);
        if !earth_maps.is_empty() {
            out.earth_fixed.push(earth_fixed);
        }
    }
    Ok(out)
}

/// The row each requirement reads: the last for `end`, the step nearest a time (a time outside the
/// run is refused naming the requirement), `None` for `max` (every row).
fn target_rows(sensitivity: &Sensitivity, reqs: &[Requirement]) -> Result<Vec<Option<usize>>> {
    reqs.iter()
        .enumerate()
        .map(|(i, r)| match r.at {
            At::End => Ok(Some(sensitivity.last())),
            At::Max => Ok(None),
            At::Time(t) => sensitivity.row_at(Some(t)).map(Some).map_err(|e| match e {
                SinsError::OutOfRange { value, reason, .. } => {
                    SinsError::OutOfRange { field: format!("requirement[{i}].at"), value, reason }
                }
                other => other,
            }),
        })
        .collect()
}

/// The rows the evaluation needs: every row when a requirement is a maximum, else the targets'.
fn evaluated_rows(targets: &[Option<usize>], len: usize) -> Vec<usize> {
    if targets.iter().any(Option::is_none) {
        return (0..len).collect();
    }
    let mut rows: Vec<usize> = targets.iter().flatten().copied().collect();
    rows.sort_unstable();
    rows.dedup();
    rows
}

/// Each requirement's achieved value with every group at its present size, its margin and verdict.
fn requirement_results(evaluator: &Evaluator<'_>, reqs: &[Requirement]) -> Vec<RequirementResult> {
    evaluator
        .achieved(&[1.0; ALL_GROUPS])
        .into_iter()
        .zip(reqs)
        .map(|((achieved, t_s), r)| RequirementResult {
            name: r.label(),
            requirement: r.clone(),
            unit: r.quantity.unit(),
            achieved,
            t_s,
            margin: r.limit - achieved,
            ratio: achieved / r.limit,
            met: meets(achieved, r.limit),
        })
        .collect()
}

/// The noise rows a verdict reads: the groups, the evaluated rows, whether on every step, and the
/// Earth maps at those rows (empty without a requirement on the ground).
struct NoiseRows<'a> {
    noise: &'a NoiseModel,
    groups: &'a [usize],
    rows: &'a [usize],
    every_step: bool,
    earth_maps: &'a [EarthComponentMap],
}

/// Per noise group (its index), per evaluated row, the variance of each component; and per group,
/// per row, the Earth-fixed spread (empty without Earth maps).
type NoiseSpreads = (Vec<(usize, Vec<Components>)>, Vec<Vec<EarthSpread>>);

/// Per noise group of `groups`, per row of `rows`, the variance of each component from that
/// group's noise alone, through the component map linearised at the mean of the constants (as
/// [`crate::analysis::total_covariance`] does), and with Earth maps its Earth-fixed spread. The
/// covariance is recorded at the sensitivities' times (`every_step` as they were computed),
/// checked to agree.
fn noise_variance_by_group(
    problem: &Problem,
    sensitivity: &Sensitivity,
    mean: &ArticleParameters,
    noise: &NoiseRows<'_>,
) -> Result<NoiseSpreads> {
    let NoiseRows { noise, groups, rows, every_step, earth_maps } = *noise;
    if groups.is_empty() {
        return Ok((Vec::new(), Vec::new()));
    }
    let mean_p = sensitivity.map.exact(mean);
    let maps: Vec<_> = rows
        .iter()
        .map(|&row| {
            let da = sensitivity.error_state(row, &mean_p).da;
            component_rows(&sensitivity.nominal[row].a, &da, sensitivity.attitude_extraction)
        })
        .collect();
    let mut by_group = Vec::with_capacity(groups.len());
    let mut earth_by_group = Vec::with_capacity(groups.len());
    for &k in groups {
        let model = noise_group(noise, k);
        let covariance = if every_step {
            NoiseCovariance::compute_every_step(problem, &model)?
        } else {
            NoiseCovariance::compute(problem, &model)?
        };
        if covariance.t_s != sensitivity.t_s {
            return Err(SinsError::Invalid {
                field: "noise covariance".into(),
                reason: format!(
                    "recorded at {} times, the sensitivities at {}: the rows do not align",
                    covariance.len(),
                    sensitivity.len()
                ),
            });
        }
        let variance = rows.iter().zip(&maps).map(|(&row, map)| covariance.component_variance(row, map)).collect();
        by_group.push((k, variance));
        earth_by_group.push(
            rows.iter()
                .zip(&maps)
                .zip(earth_maps)
                .map(|((&row, map), m)| earth_spread(m, &covariance.component_covariance(row, map)))
                .collect(),
        );
    }
    Ok((by_group, earth_by_group))
}
