//! The statistics on the ground (docs/METHOD.md section 9): the covariance, the mean and the Monte
//! Carlos of the components mapped to the nine Earth-fixed errors of `errors_earth.csv` by the
//! map of [`EarthMap`] (eq. 9.8-9.9, linear in `dR`, `dV`, so the map of a covariance is exact),
//! and the horizontal error's CEP50, DRMS and CEP rate.
use crate::analysis::{cep_rate_nmi_h, drms_m, radius_holding_near, ComponentCovariance, Covariance, MonteCarlo};
use crate::error::Result;
use crate::flight::LaunchFrame;
use crate::run::{Components, EarthMap, Sensitivity, COMPONENT_COUNT, EARTH_COLUMNS};
use nalgebra::{SMatrix, Vector3};

/// The nine Earth-fixed errors at one time, in the order of [`crate::run::EARTH_CSV_HEADER`] after
/// `t` (m, m/s).
pub type EarthRow = [f64; EARTH_COLUMNS];

/// The covariance of the nine Earth-fixed errors at one time.
pub type EarthCovariance = SMatrix<f64, EARTH_COLUMNS, EARTH_COLUMNS>;

/// The mean and spread of a Monte Carlo's own Earth-fixed errors (each sample's errors mapped as
/// its run's would be).
#[derive(Debug, Clone, PartialEq)]
pub struct EarthMoments {
    /// Sample mean at each row.
    pub mean: Vec<EarthRow>,
    /// Sample standard deviation (with `runs - 1`) at each row.
    pub sigma: Vec<EarthRow>,
}

/// The statistics of the errors in the Earth-fixed frame of a launch site, at the rows of the
/// inertial ones, sensor noise included as there.
#[derive(Debug, Clone, PartialEq)]
pub struct EarthStatistics {
    /// The rows' times, s.
    pub t_s: Vec<f64>,
    /// The mean (the linear model at the present values) mapped.
    pub mean: Vec<EarthRow>,
    /// The covariance `M P M^T`, `M` the Earth map of the components.
    pub covariance: Vec<EarthCovariance>,
    /// Its diagonal's square root.
    pub sigma: Vec<EarthRow>,
    /// The linear-model Monte Carlo's Earth-fixed errors, when it ran.
    pub monte_carlo: Option<EarthMoments>,
    /// The exact-error Monte Carlo's, when it ran.
    pub nonlinear: Option<EarthMoments>,
    /// The radius about the truth holding 50 % of the horizontal (north, east) Gaussian, m.
    pub cep50_m: Vec<f64>,
    /// The root-mean-square horizontal error about the truth, m.
    pub drms_m: Vec<f64>,
    /// The least-squares slope of CEP50 against the time elapsed, through the origin, nmi/h.
    pub cep_rate_nmi_h: f64,
}

/// The Earth map of the 12 components at one row: the map of `(dR, dV)`, zero on the angles.
#[must_use]
pub fn earth_component_map(map: &EarthMap) -> SMatrix<f64, EARTH_COLUMNS, COMPONENT_COUNT> {
    let mut m = SMatrix::<f64, EARTH_COLUMNS, COMPONENT_COUNT>::zeros();
    m.fixed_columns_mut::<6>(0).copy_from(&map.matrix);
    m
}

/// The Earth map of the components at output row `row` of `sensitivity` on the ground of `frame`.
#[must_use]
pub fn earth_map_at(
    frame: &LaunchFrame,
    sensitivity: &Sensitivity,
    row: usize,
) -> SMatrix<f64, EARTH_COLUMNS, COMPONENT_COUNT> {
    let elapsed_s = sensitivity.t_s[row] - sensitivity.t_s[0];
    earth_component_map(&EarthMap::new(frame, elapsed_s, &sensitivity.nominal[row].r_m))
}

/// The `N` errors of the components `x` through the linear map `m` (the Earth-fixed ones of
/// [`earth_map_at`], the local-level ones of `ned_map`).
#[must_use]
pub fn mapped<const N: usize>(m: &SMatrix<f64, N, COMPONENT_COUNT>, x: &Components) -> [f64; N] {
    (m * SMatrix::<f64, COMPONENT_COUNT, 1>::from_column_slice(x)).into()
}

/// The square roots of a covariance's diagonal (a rounding below zero read as zero).
pub(crate) fn sigma_of<const N: usize>(p: &SMatrix<f64, N, N>) -> [f64; N] {
    std::array::from_fn(|k| p[(k, k)].max(0.0).sqrt())
}

/// A Monte Carlo's mean and sigma at each row, mapped.
pub(crate) type MappedMoments<const N: usize> = (Vec<[f64; N]>, Vec<[f64; N]>);

/// A Monte Carlo's mean and spread through the maps of its rows: the samples' own mapped errors,
/// from their summed products (`None` when the Monte Carlo did not sum them).
pub(crate) fn mapped_moments<const N: usize>(
    maps: &[SMatrix<f64, N, COMPONENT_COUNT>],
    mc: &MonteCarlo,
) -> Option<MappedMoments<N>> {
    (mc.covariance.len() == maps.len()).then(|| {
        (
            maps.iter().zip(&mc.mean).map(|(m, x)| mapped(m, x)).collect(),
            maps.iter().zip(&mc.covariance).map(|(m, p)| sigma_of(&(m * p * m.transpose()))).collect(),
        )
    })
}

fn moments(maps: &[SMatrix<f64, EARTH_COLUMNS, COMPONENT_COUNT>], mc: &MonteCarlo) -> Option<EarthMoments> {
    mapped_moments(maps, mc).map(|(mean, sigma)| EarthMoments { mean, sigma })
}

impl EarthStatistics {
    /// The statistics of the components in `covariance` (and the Monte Carlos) on the ground of
    /// `frame`, the vehicle at `r_m` (inertial, nominal) at each row, `t_s[0]` the frame's time.
    pub fn compute(
        frame: &LaunchFrame,
        start_s: f64,
        r_m: &[Vector3<f64>],
        covariance: &Covariance,
        monte_carlo: Option<&MonteCarlo>,
        nonlinear: Option<&MonteCarlo>,
    ) -> Result<Self> {
        let maps: Vec<_> = covariance
            .t_s
            .iter()
            .zip(r_m)
            .map(|(t, r)| earth_component_map(&EarthMap::new(frame, t - start_s, r)))
            .collect();
        let mean: Vec<EarthRow> = maps.iter().zip(&covariance.mean).map(|(m, x)| mapped(m, x)).collect();
        let full: Vec<EarthCovariance> = maps
            .iter()
            .zip(&covariance.covariance)
            .map(|(m, p): (_, &ComponentCovariance)| m * p * m.transpose())
            .collect();
        let (mut cep, mut drms) = (Vec::with_capacity(full.len()), Vec::with_capacity(full.len()));
        for (p, x) in full.iter().zip(&mean) {
            let horizontal = [[p[(6, 6)], p[(6, 7)]], [p[(7, 6)], p[(7, 7)]]];
            // The previous time's CEP is close: Newton starts there.
            cep.push(radius_holding_near(0.5, [x[6], x[7]], horizontal, cep.last().copied())?);
            drms.push(drms_m([x[6], x[7]], horizontal)?);
        }
        Ok(Self {
            t_s: covariance.t_s.clone(),
            sigma: full.iter().map(sigma_of).collect(),
            mean,
            covariance: full,
            monte_carlo: monte_carlo.and_then(|mc| moments(&maps, mc)),
            nonlinear: nonlinear.and_then(|mc| moments(&maps, mc)),
            cep_rate_nmi_h: cep_rate_nmi_h(&covariance.t_s, &cep)?,
            cep50_m: cep,
            drms_m: drms,
        })
    }
}
