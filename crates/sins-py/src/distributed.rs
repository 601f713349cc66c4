//! The pieces `sins.statistics(..., client=)` spreads over Dask workers (`sins._distributed`): the
//! number of units of a Monte Carlo, the sums of a range of units (computed on a worker, handed back
//! as numpy arrays, which pickle), and the statistics finished from the sums merged in unit order
//! on the client, bit for bit those of one process (`sins_core::analysis::partial_sums`).
use crate::analysis::{statistics_object, stats_rows, PyStatistics, StatsAt};
use crate::convert::array2;
use crate::scenario::scenario_arg;
use crate::{guarded, sins_error};
use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{IntoPyArray, PyArrayDyn, PyArrayMethods};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sins_core::analysis::{
    partial_sums, statistics_from_sums, unit_count, unit_samples, ComponentCovariance, MonteCarloPlan, MonteCarloSums,
    Sampling,
};
use sins_core::run::{Components, COMPONENT_COUNT};

fn sampling_arg(sampling: &str) -> PyResult<Sampling> {
    match sampling {
        "linear" => Ok(Sampling::Linear),
        "nonlinear" => Ok(Sampling::Exact),
        other => Err(sins_error(format!("sampling = {other:?} is invalid: expected \"linear\" or \"nonlinear\""))),
    }
}

/// `(units, samples per unit)` of the Monte Carlo `sampling` (`"linear"` or `"nonlinear"`) of
/// `runs` samples of `scenario`: its chunks or blocks of samples, the last one possibly shorter.
#[pyfunction]
pub(crate) fn _monte_carlo_units(scenario: &Bound<'_, PyAny>, sampling: &str, runs: usize) -> PyResult<(usize, usize)> {
    let sampling = sampling_arg(sampling)?;
    let scenario = scenario_arg(scenario)?;
    Ok(guarded(|| {
        // The noise alone decides the unit: the flight is not loaded to count units.
        let noise = scenario.noise_si()?;
        Ok((unit_count(&noise, sampling, runs), unit_samples(sampling, noise.is_zero())))
    })?)
}

fn rows_array<'py>(py: Python<'py>, rows: &[Components]) -> PyResult<Bound<'py, PyAny>> {
    Ok(array2(py, rows.len(), COMPONENT_COUNT, rows.iter().flatten().copied().collect())?.into_any())
}

/// The sums of units `start..stop` of the Monte Carlo `sampling` of `runs` samples with `seed` that
/// `sins.statistics(scenario, ..., at=at)` runs: one dict per unit, in order, with `unit` (its
/// index), `first` and `second` ((R, 12) float64: the sums of `x - shift` and its square per
/// evaluated row and component), with a site `products` ((R, 12, 12): the sums of the products of
/// each pair) and `kept` ((K, R, 12): the samples it keeps for plots, K = 0 past
/// the first units). Computed on all cores of this process with the interpreter released.
#[pyfunction]
#[pyo3(signature = (scenario, sampling, runs, seed, at, start, stop))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn _monte_carlo_partials<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    sampling: &str,
    runs: usize,
    seed: u64,
    at: Option<&Bound<'py, PyAny>>,
    start: usize,
    stop: usize,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let sampling = sampling_arg(sampling)?;
    let at = StatsAt::parse(at)?;
    let scenario = scenario_arg(scenario)?;
    let parts = py.detach(|| {
        guarded(|| {
            let rows = stats_rows(&scenario, at)?;
            // The plan's count for this sampling is `runs`; the other Monte Carlo is not run here.
            let plan = match sampling {
                Sampling::Linear => MonteCarloPlan::new(runs, seed, 0),
                Sampling::Exact => MonteCarloPlan::new(0, seed, runs),
            };
            partial_sums(&scenario.inputs()?, sampling, &plan.at(rows), start..stop)
        })
    })?;
    let mut out = Vec::with_capacity(parts.len());
    for (k, part) in parts.into_iter().enumerate() {
        let d = PyDict::new(py);
        d.set_item("unit", start + k)?;
        d.set_item("first", rows_array(py, &part.first)?)?;
        d.set_item("second", rows_array(py, &part.second)?)?;
        if !part.products.is_empty() {
            let flat: Vec<f64> =
                part.products.iter().flat_map(|p| p.transpose().iter().copied().collect::<Vec<_>>()).collect();
            let products =
                ArrayD::from_shape_vec(IxDyn(&[part.products.len(), COMPONENT_COUNT, COMPONENT_COUNT]), flat)
                    .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
            d.set_item("products", products.into_pyarray(py))?;
        }
        let width = part.first.len();
        let flat: Vec<f64> = part.kept.iter().flat_map(|s| s.iter().flatten().copied()).collect();
        let kept = ArrayD::from_shape_vec(IxDyn(&[part.kept.len(), width, COMPONENT_COUNT]), flat)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        d.set_item("kept", kept.into_pyarray(py))?;
        out.push(d);
    }
    Ok(out)
}

/// `(first, second, kept)` arrays as merged sums, or an error naming `name`.
fn sums_arg(name: &str, sums: &Bound<'_, PyAny>) -> PyResult<MonteCarloSums> {
    let part = |key: &str| -> PyResult<Vec<f64>> {
        let array = sums.get_item(key)?;
        let array = array
            .cast::<PyArrayDyn<f64>>()
            .map_err(|_| sins_error(format!("{name}[{key:?}] must be a float64 numpy array")))?;
        let view = array.try_readonly().map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok(view.as_array().iter().copied().collect())
    };
    let rows_of = |flat: Vec<f64>, key: &str| -> PyResult<Vec<Components>> {
        if flat.len() % COMPONENT_COUNT != 0 {
            return Err(sins_error(format!("{name}[{key:?}] does not have {COMPONENT_COUNT} columns")));
        }
        Ok(flat.chunks_exact(COMPONENT_COUNT).map(|c| c.try_into().unwrap_or([f64::NAN; COMPONENT_COUNT])).collect())
    };
    let first = rows_of(part("first")?, "first")?;
    let second = rows_of(part("second")?, "second")?;
    let kept_rows = rows_of(part("kept")?, "kept")?;
    let width = first.len().max(1);
    let kept = kept_rows.chunks(width).map(<[Components]>::to_vec).collect();
    // The products' sums (row-major 12x12 per row), present when a site made the units sum them.
    let products = if sums.contains("products")? {
        let flat = part("products")?;
        let square = COMPONENT_COUNT * COMPONENT_COUNT;
        if flat.len() != first.len() * square {
            return Err(sins_error(format!("{name}[\"products\"] must be ({}, 12, 12)", first.len())));
        }
        flat.chunks_exact(square).map(ComponentCovariance::from_row_slice).collect()
    } else {
        Vec::new()
    };
    Ok(MonteCarloSums { first, second, kept, products })
}

/// `sins.statistics(scenario, runs, seed, nonlinear_runs, at=at)` with its Monte Carlos finished from
/// the sums of every unit merged in unit order (dicts with `first`, `second`, `kept` as
/// `_monte_carlo_partials` gives, `kept` stacked over the units): `linear` for `runs`,
/// `nonlinear` for `nonlinear_runs`. The covariance is computed here.
#[pyfunction]
#[pyo3(signature = (scenario, runs, seed, nonlinear_runs, at, linear, nonlinear))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn _statistics_from_sums(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    runs: usize,
    seed: u64,
    nonlinear_runs: usize,
    at: Option<&Bound<'_, PyAny>>,
    linear: Option<&Bound<'_, PyAny>>,
    nonlinear: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyStatistics> {
    let at = StatsAt::parse(at)?;
    let scenario = scenario_arg(scenario)?;
    let linear = linear.filter(|o| !o.is_none()).map(|s| sums_arg("linear", s)).transpose()?;
    let nonlinear = nonlinear.filter(|o| !o.is_none()).map(|s| sums_arg("nonlinear", s)).transpose()?;
    let statistics = py.detach(|| {
        guarded(|| {
            let plan = MonteCarloPlan::new(runs, seed, nonlinear_runs).at(stats_rows(&scenario, at)?);
            let (s, _) = statistics_from_sums(&scenario.inputs()?, &plan, linear.as_ref(), nonlinear.as_ref())?;
            Ok(s)
        })
    })?;
    statistics_object(py, statistics, runs, nonlinear_runs, seed, at)
}
