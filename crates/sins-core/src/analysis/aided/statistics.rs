//! The statistics of an aided scenario: the true covariance of the corrected error in the
//! components (what `sigma` is), the filter's own, the free one beside them, and the filter's
//! Monte Carlo (docs/METHOD.md section 10).
use super::lincov::{aided_covariance, AidedCovariance, Keep, Setup};
use super::monte_carlo::{filter_monte_carlo, Evaluation, FilterMonteCarlo};
use crate::analysis::{noise_component_map, ComponentCovariance, Covariance, NAV_STATES};
use crate::error::Result;
use crate::run::{component_rows, Components, Sensitivity, COMPONENT_COUNT};
use nalgebra::SMatrix;

/// What aiding adds to the statistics, at their rows.
#[derive(Debug, Clone, PartialEq)]
pub struct AidedStatistics {
    /// The 1-sigma of the same scenario without aiding (the free inertial error).
    pub free_sigma: Vec<Components>,
    /// The filter's own 1-sigma (its formal covariance; zero where it carries no state).
    pub filter_sigma: Vec<Components>,
    /// The filter's own covariance of the components.
    pub filter_covariance: Vec<ComponentCovariance>,
    /// The fixes applied (after the outages), s.
    pub fix_times_s: Vec<f64>,
    /// Every aiding's outages, `[a, b)`, s.
    pub outages_s: Vec<[f64; 2]>,
    /// The filter Monte Carlo's mean NEES at each row (with runs), over `nees_dof` states.
    pub nees: Option<Vec<f64>>,
    /// The states of the NEES at each row (the rank of the filter's covariance there).
    pub nees_dof: Option<Vec<usize>>,
}

/// The component maps `(phi, dV, dR)` -> components at every row of `sensitivity`, linearised at
/// the free mean (as the free statistics are).
pub(crate) fn component_maps(
    sensitivity: &Sensitivity,
    mean: &crate::run::ArticleParameters,
) -> Vec<SMatrix<f64, COMPONENT_COUNT, NAV_STATES>> {
    let mean_p = sensitivity.map.exact(mean);
    (0..sensitivity.len())
        .map(|r| {
            let da = sensitivity.error_state(r, &mean_p).da;
            let a = &sensitivity.nominal[r].a;
            noise_component_map(a, &component_rows(a, &da, sensitivity.attitude_extraction))
        })
        .collect()
}

/// The aided statistics of `setup` at every row of `free` (the free statistics of the same
/// problem, from `sensitivity`): the true covariance, the aided part, and with `runs` the filter's
/// Monte Carlo at `selected` (`None` when no fix falls in the flight: the free numbers stand, bit
/// for bit, and so does the free Monte Carlo).
pub(crate) fn aided_statistics(
    setup: &Setup<'_>,
    sensitivity: &Sensitivity,
    free: &Covariance,
    selected: &[usize],
    (runs, seed, keep, products): (usize, u64, usize, bool),
) -> Result<(Covariance, AidedStatistics, Option<FilterMonteCarlo>)> {
    let with_fixes = !setup.fixes.is_empty();
    let monte_carlo = runs > 0 && with_fixes;
    let cov: AidedCovariance =
        aided_covariance(setup, &Keep { gains: monte_carlo, filter_full: monte_carlo, parts_at: Vec::new() })?;
    let maps = component_maps(sensitivity, &setup.mean);
    let mut truth = free.clone();
    let mut filter_covariance = Vec::with_capacity(maps.len());
    for (r, c) in maps.iter().enumerate() {
        filter_covariance.push(c * cov.filter[r] * c.transpose());
        if with_fixes {
            let p = c * cov.truth[r] * c.transpose();
            let shift = c * cov.mean_shift[r];
            truth.mean[r] = std::array::from_fn(|k| free.mean[r][k] + shift[k]);
            truth.sigma[r] = std::array::from_fn(|k| p[(k, k)].max(0.0).sqrt());
            truth.covariance[r] = p;
        }
    }
    let filter_sigma: Vec<Components> =
        filter_covariance.iter().map(|p| std::array::from_fn(|k| p[(k, k)].max(0.0).sqrt())).collect();
    let mc = if monte_carlo {
        let pick = |v: &[Components]| -> Vec<Components> { selected.iter().map(|&r| v[r]).collect() };
        let free_nav: Vec<_> = selected.iter().map(|&r| cov.free_nav[r]).collect();
        let maps_at: Vec<_> = selected.iter().map(|&r| maps[r]).collect();
        let (free_mean, mean) = (pick(&free.mean), pick(&truth.mean));
        let at = Evaluation { rows: selected, maps: &maps_at, free_mean: &free_mean, mean: &mean, free_nav: &free_nav };
        Some(filter_monte_carlo(setup, &cov, &at, runs, seed, keep, products)?)
    } else {
        None
    };
    let pick = |v: &[Components]| -> Vec<Components> { selected.iter().map(|&r| v[r]).collect() };
    let aided = AidedStatistics {
        free_sigma: pick(&free.sigma),
        filter_sigma: pick(&filter_sigma),
        filter_covariance: selected.iter().map(|&r| filter_covariance[r]).collect(),
        fix_times_s: cov.fix_times_s.clone(),
        outages_s: setup.aided.aidings.iter().flat_map(|a| a.outages_s.iter().copied()).collect(),
        nees: mc.as_ref().map(|m| m.nees.clone()),
        nees_dof: mc.as_ref().map(|m| m.nees_dof.clone()),
    };
    Ok((truth, aided, mc))
}
