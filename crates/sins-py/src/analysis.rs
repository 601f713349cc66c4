//! `sins.sensitivity`, `sins.budget`, `sins.statistics` and `sins.check`: the error budget, the
//! statistics and the requirements verdict of `sins_core::{sensitivity, budget, statistics,
//! requirements}`, as Python objects holding numpy arrays. Every computation runs with the
//! interpreter released and behind the panic guard; the numerics are all in the core.
use crate::convert::{array2, atomic_file, pandas, path_arg, readonly, to_toml, type_name, vector};
use crate::scenario::scenario_arg;
use crate::{core_error, guarded, interruptible_run, sins_error};
use numpy::ndarray::{Array3, ArrayD, IxDyn};
use numpy::IntoPyArray;
use pyo3::exceptions::{PyRuntimeError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};
use sins_core::analysis::VarianceBudget;
use sins_core::analysis::{Allocation, AllocationStatus, At, Basis, Requirements, Verdict};
use sins_core::analysis::{Budget, InfluenceTable};
use sins_core::analysis::{MonteCarlo, MonteCarloPlan, Rows, Statistics};
use sins_core::run::{
    linear_parameters, ArticleParameters, Components, Sensitivity, COMPONENTS, COMPONENT_COUNT, COMPONENT_UNITS,
    LINEAR_PARAMETERS, LINEAR_PARAMETER_NAMES, STATE_NAMES, STATE_ROWS,
};
use sins_core::SinsError;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

fn strings(names: &[&str]) -> Vec<String> {
    names.iter().map(|s| (*s).to_owned()).collect()
}

/// Rows of components as an owned, read-only `(N, 12)` array.
fn components_array(py: Python<'_>, rows: &[Components]) -> PyResult<Py<PyAny>> {
    readonly(array2(py, rows.len(), COMPONENT_COUNT, rows.iter().flatten().copied().collect())?.into_any())
}

/// An owned, read-only `(N,)` array.
fn frozen_vector(py: Python<'_>, values: &[f64]) -> PyResult<Py<PyAny>> {
    readonly(vector(py, values).into_any())
}

/// The index of a component name in `COMPONENTS`, or an error naming `component`.
fn component_index(component: &str) -> PyResult<usize> {
    COMPONENTS.iter().position(|c| *c == component).ok_or_else(|| {
        sins_error(format!("component = {component:?} is invalid: expected one of {}", COMPONENTS.join(", ")))
    })
}

// --------------------------------------------------------------------------------------------
// Sensitivity

/// The sensitivities `S(t) = d(dV, dR, dA)/dp` of the error model (8) to its 39 linear parameters
/// `p`, at the output times of `run`. `matrix[i] @ p` is the linear run's state at `t[i]`.
#[pyclass(name = "Sensitivity", module = "sins._sins", frozen)]
pub struct PySensitivity {
    /// Output times, s, (T,).
    #[pyo3(get)]
    t: Py<PyAny>,
    /// `S(t)`, (T, 15, 39): rows in the order of `state_names`, columns of `parameter_names`.
    #[pyo3(get)]
    matrix: Py<PyAny>,
    /// The scenario's own `p`, (39,), SI: `matrix @ parameters` is its linear run.
    #[pyo3(get)]
    parameters: Py<PyAny>,
    /// The 39 linear parameters: biases (m/s^2, rad/s), the entries `m11`..`m33` of
    /// `M = (I + K)(I + N) - I` of each triad, `dR0` (m), `dV0` (m/s), the entries of `dA0`.
    #[pyo3(get)]
    parameter_names: Vec<String>,
    /// The 15 state rows: `dvx, dvy, dvz` (m/s), `dx, dy, dz` (m), `da11`..`da33`.
    #[pyo3(get)]
    state_names: Vec<String>,
    rows: usize,
}

#[pymethods]
impl PySensitivity {
    /// Number of output times T.
    fn __len__(&self) -> usize {
        self.rows
    }

    fn __repr__(&self) -> String {
        format!("Sensitivity({} times x {STATE_ROWS} states x {LINEAR_PARAMETERS} parameters)", self.rows)
    }
}

/// The sensitivities of `scenario`'s linear error model (8) to its 39 linear parameters along the
/// nominal flight, integrated once by the RK4 of `run` (the interpreter released).
#[pyfunction]
pub(crate) fn sensitivity(py: Python<'_>, scenario: &Bound<'_, PyAny>) -> PyResult<PySensitivity> {
    let scenario = scenario_arg(scenario)?;
    let (t, flat, p) = interruptible_run(py, move |cancel| {
        guarded(|| {
            let mut problem = scenario.to_problem()?;
            problem.cancel = Some(Arc::clone(cancel));
            let s = Sensitivity::compute(&problem)?;
            // nalgebra is column-major; the numpy array is (T, 15, 39) row-major: transpose.
            let mut flat = Vec::with_capacity(s.len() * STATE_ROWS * LINEAR_PARAMETERS);
            for m in &s.matrices {
                for r in 0..STATE_ROWS {
                    flat.extend((0..LINEAR_PARAMETERS).map(|c| m[(r, c)]));
                }
            }
            Ok((s.t_s, flat, linear_parameters(&problem)))
        })
    })??;
    let rows = t.len();
    let matrix = Array3::from_shape_vec((rows, STATE_ROWS, LINEAR_PARAMETERS), flat)
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?
        .into_pyarray(py);
    Ok(PySensitivity {
        t: frozen_vector(py, &t)?,
        matrix: readonly(matrix.into_any())?,
        parameters: frozen_vector(py, p.as_slice())?,
        parameter_names: strings(&LINEAR_PARAMETER_NAMES),
        state_names: strings(&STATE_NAMES),
        rows,
    })
}

// --------------------------------------------------------------------------------------------
// Budget and influence coefficients

/// Influence coefficients: the first-order change of every component per engineering unit of each
/// source (per m/s^2, ppm, arcmin; deg/h, ppm, arcmin; m, m/s, deg), about zero error.
#[pyclass(name = "InfluenceTable", module = "sins._sins", frozen)]
pub struct PyInfluenceTable {
    table: InfluenceTable,
    /// The output time used, s.
    #[pyo3(get)]
    t: f64,
    /// The 33 source names.
    #[pyo3(get)]
    sources: Vec<String>,
    /// The engineering unit of each source.
    #[pyo3(get)]
    units: Vec<String>,
    /// The 12 components (`dx` .. `phi_z`).
    #[pyo3(get)]
    components: Vec<String>,
    /// (33, 12): component change (m, m/s, rad) per unit of each source.
    #[pyo3(get)]
    coefficients: Py<PyAny>,
}

#[pymethods]
impl PyInfluenceTable {
    /// Writes `source,unit,dx,..,phi_z`, one row per source (atomically).
    fn to_csv(&self, path: &Bound<'_, PyAny>) -> PyResult<()> {
        atomic_file(&path_arg(path, "path")?, |tmp| self.table.to_csv_file(tmp))
    }

    /// A `pandas.DataFrame` indexed by source, with a `unit` column and one column per component.
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pd = pandas(py, "InfluenceTable")?;
        let kwargs = PyDict::new(py);
        kwargs.set_item("columns", &self.components)?;
        kwargs.set_item("index", index(py, &pd, &self.sources, "source")?)?;
        let frame = pd.getattr("DataFrame")?.call((self.coefficients.bind(py),), Some(&kwargs))?;
        frame.call_method1("insert", (0, "unit", &self.units))?;
        Ok(frame)
    }

    fn __repr__(&self) -> String {
        format!("InfluenceTable(t = {:?} s, {} sources)", self.t, self.sources.len())
    }
}

/// A `pandas.Index` of `names` called `name`.
fn index<'py>(py: Python<'py>, pd: &Bound<'py, PyModule>, names: &[String], name: &str) -> PyResult<Bound<'py, PyAny>> {
    let kwargs = PyDict::new(py);
    kwargs.set_item("name", name)?;
    pd.getattr("Index")?.call((names,), Some(&kwargs))
}

/// A `pandas.DataFrame` of one row of the 12 components per name, indexed by `source`: the table
/// of a budget (`owner` names the class in the message when pandas is missing).
fn source_frame<'py>(
    py: Python<'py>,
    owner: &str,
    names: &[String],
    rows: &[Components],
) -> PyResult<Bound<'py, PyAny>> {
    let pd = pandas(py, owner)?;
    let kwargs = PyDict::new(py);
    kwargs.set_item("columns", strings(&COMPONENTS))?;
    kwargs.set_item("index", index(py, &pd, names, "source")?)?;
    pd.getattr("DataFrame")?.call((components_array(py, rows)?.bind(py),), Some(&kwargs))
}

/// The error budget at one output time: the contribution of each of the 33 sources alone (the
/// linear model with only that source at its present value), their sum beside the total (every
/// source at once), the nine groups, and the influence coefficients. m, m/s, rad.
#[pyclass(name = "Budget", module = "sins._sins", frozen)]
pub struct PyBudget {
    budget: Budget,
    /// The output time used, s (the output row nearest to the one asked for).
    #[pyo3(get)]
    t: f64,
    /// Its output row.
    #[pyo3(get)]
    row: usize,
    /// The 33 sources, `accelerometer.bias.x` .. `initial.attitude.gamma`.
    #[pyo3(get)]
    sources: Vec<String>,
    /// The 12 components `dx, dy, dz, dvx, dvy, dvz, dpsi, dtheta, dgamma, phi_x, phi_y, phi_z`.
    #[pyo3(get)]
    components: Vec<String>,
    /// The unit of each component: m, m/s, rad.
    #[pyo3(get)]
    units: Vec<String>,
    /// The present value of each source, SI, (33,).
    #[pyo3(get)]
    present: Py<PyAny>,
    /// (33, 12): each source's contribution to each component.
    #[pyo3(get)]
    contributions: Py<PyAny>,
    /// (12,): the sum of the contributions.
    #[pyo3(get)]
    sum: Py<PyAny>,
    /// (12,): every source at once (the linear run at that time).
    #[pyo3(get)]
    total: Py<PyAny>,
    /// The nine group names (`accelerometer.bias` .. `initial.attitude`).
    #[pyo3(get)]
    group_names: Vec<String>,
    /// (9, 12): each group alone, rows in the order of `group_names`.
    #[pyo3(get)]
    groups: Py<PyAny>,
    /// The influence coefficients at the same time.
    #[pyo3(get)]
    influence: Py<PyInfluenceTable>,
}

#[pymethods]
impl PyBudget {
    /// `(source, contribution)` to `component` (a name of `components`), largest magnitude first.
    fn ranked(&self, component: &str) -> PyResult<Vec<(String, f64)>> {
        let k = component_index(component)?;
        Ok(self.budget.ranked(k).into_iter().map(|(j, v)| (self.sources[j].clone(), v)).collect())
    }

    /// `(group, value)` for `component`, largest magnitude first.
    fn ranked_groups(&self, component: &str) -> PyResult<Vec<(String, f64)>> {
        let k = component_index(component)?;
        Ok(self.budget.ranked_groups(k).into_iter().map(|(g, v)| (g.to_owned(), v)).collect())
    }

    /// Writes the budget CSV: `source,dx,dy,dz,dvx,dvy,dvz,dpsi,dtheta,dgamma`, one row per source,
    /// then `sum` and `total` (m, m/s, rad).
    fn to_csv(&self, path: &Bound<'_, PyAny>) -> PyResult<()> {
        atomic_file(&path_arg(path, "path")?, |tmp| self.budget.to_csv_file(tmp))
    }

    /// Writes the group CSV: `group,dx,..,phi_z`, one row per group, then `total`.
    fn to_groups_csv(&self, path: &Bound<'_, PyAny>) -> PyResult<()> {
        atomic_file(&path_arg(path, "path")?, |tmp| self.budget.to_groups_csv_file(tmp))
    }

    /// A `pandas.DataFrame` indexed by source (then `sum` and `total`), one column per component.
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let b = &self.budget;
        let rows: Vec<Components> = b.contributions.iter().copied().chain([b.sum, b.total]).collect();
        let mut names = self.sources.clone();
        names.extend(["sum".to_owned(), "total".to_owned()]);
        source_frame(py, "Budget", &names, &rows)
    }

    fn __repr__(&self) -> String {
        format!("Budget(t = {:?} s, {} sources)", self.t, self.sources.len())
    }
}

/// The error budget of `scenario` at `at_s` (the nearest output time; `None`: the end), with the
/// influence coefficients there: one sensitivity integration, the interpreter released.
#[pyfunction]
#[pyo3(signature = (scenario, at_s = None))]
pub(crate) fn budget(py: Python<'_>, scenario: &Bound<'_, PyAny>, at_s: Option<f64>) -> PyResult<PyBudget> {
    let scenario = scenario_arg(scenario)?;
    let (budget, influence) = interruptible_run(py, move |cancel| {
        guarded(|| {
            let mut problem = scenario.to_problem()?;
            problem.cancel = Some(Arc::clone(cancel));
            let s = Sensitivity::compute(&problem)?;
            let row = s.row_at(at_s)?;
            let x = ArticleParameters::from_problem(&problem);
            Ok((Budget::from_sensitivity(&s, &x, row), InfluenceTable::from_sensitivity(&s, row, x.attitude)))
        })
    })??;
    let influence = PyInfluenceTable {
        t: influence.t_s,
        sources: strings(&influence.sources),
        units: strings(&influence.units),
        components: strings(&COMPONENTS),
        coefficients: components_array(py, &influence.coefficients)?,
        table: influence,
    };
    let group_rows: Vec<Components> = budget.groups.iter().map(|(_, c)| *c).collect();
    Ok(PyBudget {
        t: budget.t_s,
        row: budget.row,
        sources: strings(&budget.sources),
        components: strings(&COMPONENTS),
        units: strings(&COMPONENT_UNITS),
        present: frozen_vector(py, &budget.present_si)?,
        contributions: components_array(py, &budget.contributions)?,
        sum: frozen_vector(py, &budget.sum)?,
        total: frozen_vector(py, &budget.total)?,
        group_names: budget.groups.iter().map(|(n, _)| (*n).to_owned()).collect(),
        groups: components_array(py, &group_rows)?,
        influence: Py::new(py, influence)?,
        budget,
    })
}

// --------------------------------------------------------------------------------------------
// Variance budget

/// The variance budget at one output time: the variance of each of the 12 components from every
/// independent source alone, the 33 random constants of `[uncertainty]` and the 18 noise processes
/// (`gyro.angle_random_walk.x` ..); the sources sum to the total. m^2, (m/s)^2, rad^2.
#[pyclass(name = "VarianceBudget", module = "sins._sins", frozen)]
pub struct PyVarianceBudget {
    budget: VarianceBudget,
    /// The output time used, s (the output row nearest to the one asked for).
    #[pyo3(get)]
    t: f64,
    /// The 51 sources: the 33 constants, then the 18 noise processes.
    #[pyo3(get)]
    sources: Vec<String>,
    /// The 12 components `dx .. phi_z`.
    #[pyo3(get)]
    components: Vec<String>,
    /// The unit of each component's variance: m^2, (m/s)^2, rad^2.
    #[pyo3(get)]
    units: Vec<String>,
    /// (S, 12): each source's variance of each component.
    #[pyo3(get)]
    variance: Py<PyAny>,
    /// (12,): the variance with every source at once (the sum of `variance`).
    #[pyo3(get)]
    total: Py<PyAny>,
    /// Where the total spread passes the linear model's validity at `t` (also issued as
    /// `SinsWarning`).
    #[pyo3(get)]
    warnings: Vec<String>,
}

#[pymethods]
impl PyVarianceBudget {
    /// `(source, share of the total variance)` of `component`, largest first (sources with a
    /// zero share left out).
    fn ranked(&self, component: &str) -> PyResult<Vec<(String, f64)>> {
        let k = component_index(component)?;
        let total = self.budget.total[k];
        let mut ranked: Vec<(String, f64)> = self
            .budget
            .sources
            .iter()
            .zip(&self.budget.variance)
            .filter(|(_, v)| v[k] > 0.0)
            .map(|(name, v)| (name.clone(), if total > 0.0 { v[k] / total } else { 0.0 }))
            .collect();
        ranked.sort_by(|a, b| b.1.total_cmp(&a.1));
        Ok(ranked)
    }

    /// Writes `variance_budget.csv`: `source,dx,..,phi_z`, one row per source, then `total`.
    fn to_csv(&self, path: &Bound<'_, PyAny>) -> PyResult<()> {
        atomic_file(&path_arg(path, "path")?, |tmp| self.budget.to_csv_file(tmp))
    }

    /// A `pandas.DataFrame` indexed by source (then `total`), one column per component.
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let b = &self.budget;
        let rows: Vec<Components> = b.variance.iter().copied().chain([b.total]).collect();
        let mut names = self.sources.clone();
        names.push("total".to_owned());
        source_frame(py, "VarianceBudget", &names, &rows)
    }

    fn __repr__(&self) -> String {
        format!("VarianceBudget(t = {:?} s, {} sources)", self.t, self.sources.len())
    }
}

/// The variance budget of `scenario` (which needs an `[uncertainty]` section) at `at_s` (the
/// nearest output time; `None`: the end): every random constant and every noise process alone.
#[pyfunction]
#[pyo3(signature = (scenario, at_s = None))]
pub(crate) fn variance_budget(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    at_s: Option<f64>,
) -> PyResult<PyVarianceBudget> {
    let scenario = scenario_arg(scenario)?;
    let budget = interruptible_run(py, move |cancel| {
        guarded(|| {
            let mut inputs = scenario.inputs()?;
            inputs.problem.cancel = Some(Arc::clone(cancel));
            VarianceBudget::compute(&inputs, at_s)
        })
    })??;
    crate::warn_all(py, &budget.warnings)?;
    let units = COMPONENT_UNITS.iter().map(|u| if *u == "m/s" { "(m/s)^2".to_owned() } else { format!("{u}^2") });
    Ok(PyVarianceBudget {
        warnings: budget.warnings.clone(),
        t: budget.t_s,
        sources: budget.sources.clone(),
        components: strings(&COMPONENTS),
        units: units.collect(),
        variance: components_array(py, &budget.variance)?,
        total: frozen_vector(py, &budget.total)?,
        budget,
    })
}

// --------------------------------------------------------------------------------------------
// Statistics

/// The statistics of a scenario with an `[uncertainty]` section, every array (T, 12) over the
/// components of `components` (m, m/s, rad): the linear propagation (`sigma`, `mean`), and with
/// Monte Carlo runs their sample statistics (`mc_*`, `nl_*` for the exact nonlinear error).
#[pyclass(name = "Statistics", module = "sins._sins", frozen)]
pub struct PyStatistics {
    statistics: Statistics,
    /// Output times, s, (T,).
    #[pyo3(get)]
    t: Py<PyAny>,
    /// 1-sigma from the covariance `S Sigma S^T`, (T, 12).
    #[pyo3(get)]
    sigma: Py<PyAny>,
    /// The linear model at the mean (the present values), (T, 12).
    #[pyo3(get)]
    mean: Py<PyAny>,
    /// Sample mean of the linear-model Monte Carlo, (T, 12), or None without runs.
    #[pyo3(get)]
    mc_mean: Option<Py<PyAny>>,
    /// Sample standard deviation of the linear-model Monte Carlo, (T, 12), or None.
    #[pyo3(get)]
    mc_sigma: Option<Py<PyAny>>,
    /// The first (up to 50) linear Monte Carlo samples, (K, T, 12), or None.
    #[pyo3(get)]
    samples: Option<Py<PyAny>>,
    /// Sample mean of the nonlinear Monte Carlo, (T, 12), or None without nonlinear runs.
    #[pyo3(get)]
    nl_mean: Option<Py<PyAny>>,
    /// Sample standard deviation of the nonlinear Monte Carlo, (T, 12), or None.
    #[pyo3(get)]
    nl_sigma: Option<Py<PyAny>>,
    /// The first (up to 50) nonlinear samples, (K, T, 12), or None.
    #[pyo3(get)]
    nl_samples: Option<Py<PyAny>>,
    /// `"normal"` or `"uniform"`.
    #[pyo3(get)]
    distribution: &'static str,
    /// Linear Monte Carlo samples (0: none).
    #[pyo3(get)]
    runs: usize,
    /// Nonlinear Monte Carlo samples (0: none).
    #[pyo3(get)]
    nonlinear_runs: usize,
    /// The seed of the samples.
    #[pyo3(get)]
    seed: u64,
    /// The output times evaluated: `"all"`, `"end"`, or the time asked for (then `t` holds the
    /// output time nearest to it).
    #[pyo3(get)]
    at: String,
    /// The 12 components.
    #[pyo3(get)]
    components: Vec<String>,
    /// Spreads beyond the linear model's validity (3 sigma of a scale or non-orthogonality error,
    /// or of |phi|, above 0.05), also issued as `SinsWarning`.
    #[pyo3(get)]
    warnings: Vec<String>,
}

/// The mean, sigma and kept samples of a Monte Carlo as numpy arrays.
type MonteCarloArrays = (Option<Py<PyAny>>, Option<Py<PyAny>>, Option<Py<PyAny>>);

fn monte_carlo_arrays(py: Python<'_>, mc: Option<&MonteCarlo>) -> PyResult<MonteCarloArrays> {
    let Some(mc) = mc else { return Ok((None, None, None)) };
    let samples = if mc.samples.is_empty() {
        None
    } else {
        let times = mc.rows.len();
        let flat: Vec<f64> = mc.samples.iter().flat_map(|s| s.iter().flatten().copied()).collect();
        let array = ArrayD::from_shape_vec(IxDyn(&[mc.samples.len(), times, COMPONENT_COUNT]), flat)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Some(readonly(array.into_pyarray(py).into_any())?)
    };
    Ok((Some(components_array(py, &mc.mean)?), Some(components_array(py, &mc.sigma)?), samples))
}

#[pymethods]
impl PyStatistics {
    /// Writes the statistics CSV: `t`, `sigma_dx .. sigma_dgamma` (covariance), `mean_*`, then with
    /// a Monte Carlo `mc_mean_*`, `mc_sigma_*`, with a nonlinear one `nl_mean_*`, `nl_sigma_*`.
    fn to_csv(&self, path: &Bound<'_, PyAny>) -> PyResult<()> {
        atomic_file(&path_arg(path, "path")?, |tmp| self.statistics.to_csv_file(tmp))
    }

    /// A `pandas.DataFrame`: `t`, then `sigma_*`, `mean_*`, `mc_mean_*`, `mc_sigma_*`, `nl_mean_*`,
    /// `nl_sigma_*` (those present) for all 12 components.
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pd = pandas(py, "Statistics")?;
        let data = PyDict::new(py);
        data.set_item("t", self.t.bind(py))?;
        let blocks = [
            ("sigma", Some(&self.sigma)),
            ("mean", Some(&self.mean)),
            ("mc_mean", self.mc_mean.as_ref()),
            ("mc_sigma", self.mc_sigma.as_ref()),
            ("nl_mean", self.nl_mean.as_ref()),
            ("nl_sigma", self.nl_sigma.as_ref()),
        ];
        for (prefix, array) in blocks {
            let Some(array) = array else { continue };
            let array = array.bind(py);
            for (k, name) in COMPONENTS.iter().enumerate() {
                let column = array.get_item((py.Ellipsis(), k))?;
                data.set_item(format!("{prefix}_{name}"), column)?;
            }
        }
        pd.getattr("DataFrame")?.call1((data,))
    }

    /// Number of output times T.
    fn __len__(&self) -> usize {
        self.statistics.covariance.t_s.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Statistics(distribution={:?}, {} times, runs={}, nonlinear_runs={}, seed={})",
            self.distribution,
            self.statistics.covariance.t_s.len(),
            self.runs,
            self.nonlinear_runs,
            self.seed
        )
    }
}

/// A Python integer >= 0 that fits 64 bits (None: 0): another type is a `TypeError`, a negative or
/// too large integer a `SinsError` (not an `OverflowError` for -1 or 2**64), naming `name`.
fn whole_number(obj: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<u64> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else { return Ok(0) };
    // An int, or anything numpy-like with __index__ (np.int64); 1.5 and "2" are not integers.
    if !obj.is_instance_of::<pyo3::types::PyInt>() && !obj.hasattr("__index__")? {
        return Err(PyTypeError::new_err(format!("{name} must be an integer, not {} ({obj})", type_name(obj))));
    }
    obj.extract::<u64>()
        .map_err(|_| sins_error(format!("{name} = {obj} is invalid: must be an integer from 0 to 2**64 - 1")))
}

fn to_usize(value: u64, name: &str) -> PyResult<usize> {
    usize::try_from(value).map_err(|_| sins_error(format!("{name} = {value} is invalid: too large for this platform")))
}

/// A Monte Carlo needs at least 2 samples; said here with the count as an integer (the core's
/// message prints it as a float).
fn check_count(value: usize, name: &str) -> PyResult<()> {
    if value == 1 {
        return Err(sins_error(format!("{name} = 1 is invalid: a Monte Carlo needs at least 2 samples (0: none)")));
    }
    Ok(())
}

/// The output times the statistics are evaluated at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum StatsAt {
    /// Every output time (the default).
    All,
    /// The last output time.
    End,
    /// The output time nearest to this one, s.
    Seconds(f64),
}

impl StatsAt {
    pub(crate) fn parse(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let Some(obj) = obj.filter(|o| !o.is_none()) else { return Ok(Self::All) };
        if let Ok(text) = obj.cast::<PyString>() {
            return match crate::convert::text_of(text, "at")?.as_str() {
                "all" => Ok(Self::All),
                "end" => Ok(Self::End),
                other => Err(sins_error(format!(
                    "at = {other:?} is invalid: expected \"all\", \"end\" or a time in s (a number)"
                ))),
            };
        }
        if obj.is_instance_of::<pyo3::types::PyBool>() {
            return Err(PyTypeError::new_err("at must be \"all\", \"end\" or a number of seconds, not bool"));
        }
        let t: f64 = obj.extract().map_err(|_| {
            PyTypeError::new_err(format!("at must be \"all\", \"end\" or a number of seconds, not {}", type_name(obj)))
        })?;
        if !t.is_finite() {
            return Err(sins_error(format!("at = {t} is invalid: must be a finite time in s")));
        }
        Ok(Self::Seconds(t))
    }

    pub(crate) fn name(self) -> String {
        match self {
            Self::All => "all".to_owned(),
            Self::End => "end".to_owned(),
            Self::Seconds(t) => format!("{t}"),
        }
    }
}

/// The output row nearest `at_s` on the problem's grid (the start, every `output_every`-th step,
/// the end), refused outside the run naming `at`.
fn output_row_nearest(problem: &sins_core::Problem, at_s: f64) -> sins_core::Result<usize> {
    let grid = problem.validate()?;
    let end_s = grid.time_s(grid.steps - 1) + grid.last_step_s;
    let time_of = |row: usize| {
        let step = row * grid.output_every;
        if step >= grid.steps {
            end_s
        } else {
            grid.time_s(step)
        }
    };
    let tolerance = 1e-9 * (end_s - grid.start_s).abs().max(1.0);
    if !(at_s >= grid.start_s - tolerance && at_s <= end_s + tolerance) {
        return Err(SinsError::OutOfRange {
            field: "at".into(),
            value: at_s,
            reason: format!(
                "outside the run, {} s to {} s",
                sins_core::error::short(grid.start_s),
                sins_core::error::short(end_s)
            ),
        });
    }
    let rows = grid.output_rows();
    Ok((0..rows).min_by(|&i, &j| (time_of(i) - at_s).abs().total_cmp(&(time_of(j) - at_s).abs())).unwrap_or(0))
}

/// The statistics of a scenario at `at` (every output row, the end, or the row nearest a time),
/// by the core's `statistics_with_parts`: the covariance of the constants and the noise, and the
/// Monte Carlos at the chosen rows only, which is what makes a million samples at the end take a
/// second instead of minutes.
fn scenario_statistics_at(
    scenario: &sins_core::Scenario,
    runs: usize,
    seed: u64,
    nonlinear_runs: usize,
    at: StatsAt,
    progress: Option<&(dyn Fn(usize, usize) + Sync)>,
) -> sins_core::Result<Statistics> {
    let plan = MonteCarloPlan::new(runs, seed, nonlinear_runs).at(stats_rows(scenario, at)?);
    let (statistics, _parts) = sins_core::analysis::statistics_with_parts(&scenario.inputs()?, &plan, progress)?;
    Ok(statistics)
}

/// The output rows of `at` on `scenario`'s grid.
pub(crate) fn stats_rows(scenario: &sins_core::Scenario, at: StatsAt) -> sins_core::Result<Rows> {
    Ok(match at {
        StatsAt::All => Rows::All,
        StatsAt::End => Rows::Last,
        StatsAt::Seconds(t) => Rows::Indices(vec![output_row_nearest(&scenario.to_problem()?, t)?]),
    })
}

/// The panic payload that stops a computation from its progress callback (Ctrl-C, or an exception
/// in the callback); the reason is kept beside it and raised instead.
struct Stopped;

/// The statistics of `scenario` with its `[uncertainty]` section: the covariance and, with `runs`
/// (`nonlinear_runs`), a Monte Carlo of the linear model (of the exact error) with `seed`, at the
/// output times `at`: `"all"` (default), `"end"`, or the output time nearest a number of seconds.
/// `progress(stage, done, total)`, stage `"linear"` or `"nonlinear"`, is called from the calling
/// thread as each Monte Carlo proceeds; Ctrl-C stops it there.
///
/// `runs`, `seed` and `nonlinear_runs` are integers >= 0 (None: 0; a Monte Carlo needs at least
/// 2): another type raises `TypeError`, a negative or too large one `SinsError`, naming it.
#[pyfunction]
#[pyo3(
    signature = (scenario, runs = None, seed = None, nonlinear_runs = None, *, at = None, progress = None),
    text_signature = "(scenario, runs=0, seed=0, nonlinear_runs=0, *, at='all', progress=None)"
)]
#[allow(clippy::needless_pass_by_value, clippy::too_many_arguments)]
pub(crate) fn statistics(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    runs: Option<&Bound<'_, PyAny>>,
    seed: Option<&Bound<'_, PyAny>>,
    nonlinear_runs: Option<&Bound<'_, PyAny>>,
    at: Option<&Bound<'_, PyAny>>,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<PyStatistics> {
    let runs = whole_number(runs, "runs")?;
    let seed = whole_number(seed, "seed")?;
    let nonlinear_runs = whole_number(nonlinear_runs, "nonlinear_runs")?;
    let (runs, nonlinear_runs) = (to_usize(runs, "runs")?, to_usize(nonlinear_runs, "nonlinear_runs")?);
    check_count(runs, "runs")?;
    check_count(nonlinear_runs, "nonlinear_runs")?;
    let at = StatsAt::parse(at)?;
    let progress = progress.filter(|p| !p.is_none());
    if let Some(p) = progress.as_ref().filter(|p| !p.is_callable()) {
        return Err(PyTypeError::new_err(format!(
            "progress must be a callable progress(stage, done, total) or None, not {}",
            type_name(p)
        )));
    }
    let scenario = scenario_arg(scenario)?;
    let callback = progress.map(Bound::unbind);
    let stopped: Mutex<Option<PyErr>> = Mutex::new(None);
    let linear_done = AtomicBool::new(runs == 0);
    let report = |done: usize, total: usize| {
        let stage = if linear_done.load(Ordering::Relaxed) { "nonlinear" } else { "linear" };
        if stage == "linear" && done >= runs {
            linear_done.store(true, Ordering::Relaxed);
        }
        let outcome = Python::attach(|py| -> PyResult<()> {
            py.check_signals()?;
            if let Some(cb) = &callback {
                cb.call1(py, (stage, done, total))?;
            }
            Ok(())
        });
        if let Err(e) = outcome {
            if let Ok(mut slot) = stopped.lock() {
                *slot = Some(e);
            }
            // Unwinds to the guard without the panic hook's message.
            std::panic::resume_unwind(Box::new(Stopped));
        }
    };
    let result =
        py.detach(|| guarded(|| scenario_statistics_at(&scenario, runs, seed, nonlinear_runs, at, Some(&report))));
    let statistics = match result {
        Ok(s) => s,
        Err(failure) => {
            let reason = stopped.lock().ok().and_then(|mut slot| slot.take());
            return Err(reason.unwrap_or_else(|| failure.into()));
        }
    };
    statistics_object(py, statistics, runs, nonlinear_runs, seed, at)
}

/// The Python object of `statistics` (its warnings issued as `SinsWarning`).
pub(crate) fn statistics_object(
    py: Python<'_>,
    statistics: Statistics,
    runs: usize,
    nonlinear_runs: usize,
    seed: u64,
    at: StatsAt,
) -> PyResult<PyStatistics> {
    crate::warn_all(py, &statistics.warnings)?;
    let (mc_mean, mc_sigma, samples) = monte_carlo_arrays(py, statistics.monte_carlo.as_ref())?;
    let (nl_mean, nl_sigma, nl_samples) = monte_carlo_arrays(py, statistics.nonlinear.as_ref())?;
    let c = &statistics.covariance;
    Ok(PyStatistics {
        t: frozen_vector(py, &c.t_s)?,
        sigma: components_array(py, &c.sigma)?,
        mean: components_array(py, &c.mean)?,
        mc_mean,
        mc_sigma,
        samples,
        nl_mean,
        nl_sigma,
        nl_samples,
        distribution: match statistics.distribution {
            sins_core::analysis::Distribution::Normal => "normal",
            sins_core::analysis::Distribution::Uniform => "uniform",
        },
        runs,
        nonlinear_runs,
        seed,
        at: at.name(),
        components: strings(&COMPONENTS),
        warnings: statistics.warnings.clone(),
        statistics,
    })
}

// --------------------------------------------------------------------------------------------
// Requirements

/// The verdict on a requirements file: one result per requirement with its margin, and the
/// allocation (the largest multiple of each error group's present size meeting every requirement).
#[pyclass(name = "Verdict", module = "sins._sins", frozen)]
pub struct PyVerdict {
    verdict: Verdict,
    /// True when every requirement is met.
    #[pyo3(get)]
    all_met: bool,
    /// One dict per requirement: `name`, `quantity`, `at`, `basis`, `unit`, `achieved`, `limit`,
    /// `margin` (limit - achieved), `ratio` (achieved / limit), `met`, `t_s` (s); `label` and `t`
    /// are the older names of `name` and `t_s`, with the same values.
    #[pyo3(get)]
    results: Py<PyAny>,
    /// One dict per sized error group: `group`, `status` (`limited`, `unbounded`, `infeasible`),
    /// `multiple`, `binding` (the name of the requirement that fails first above it, or None) and
    /// `binding_index` (its 0-based index in `results`, or None).
    #[pyo3(get)]
    allocation: Py<PyAny>,
    /// The one multiple for every group at once (a dict as in `allocation`, group `uniform`).
    #[pyo3(get)]
    uniform: Py<PyAny>,
    /// Where the spread of a `3sigma` requirement passes the linear model's validity (also issued
    /// as `SinsWarning`).
    #[pyo3(get)]
    warnings: Vec<String>,
}

fn allocation_dict<'py>(py: Python<'py>, a: &Allocation, verdict: &Verdict) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("group", &a.group)?;
    d.set_item(
        "status",
        match a.status {
            AllocationStatus::Limited => "limited",
            AllocationStatus::Unbounded => "unbounded",
            AllocationStatus::Infeasible => "infeasible",
        },
    )?;
    d.set_item("multiple", a.multiple)?;
    let binding = a.binding.filter(|i| *i < verdict.results.len());
    d.set_item("binding", binding.map(|i| verdict.results[i].name.clone()))?;
    d.set_item("binding_index", binding)?;
    Ok(d)
}

#[pymethods]
impl PyVerdict {
    /// The verdict as JSON (the content of `check.json`).
    fn to_json(&self) -> PyResult<String> {
        self.verdict.to_json_string().map_err(|e| core_error(&e))
    }

    /// The printed table: one line per requirement, then the allocation.
    fn __str__(&self) -> String {
        self.verdict.to_string()
    }

    fn __repr__(&self) -> String {
        let met = self.verdict.results.iter().filter(|r| r.met).count();
        format!("Verdict({met} of {} requirements met)", self.verdict.results.len())
    }
}

/// A requirements argument: a path (an `os.PathLike`, or a `str` without a newline), TOML text (a
/// `str` with a newline), or a dict `{"requirement": [...]}`; another type is a `TypeError`. Errors
/// name the key (`requirement[1].quantity`). Only the newline decides, never the characters of a
/// path (`/tmp/a=b/req.toml` is a path): a TOML file always has one, a path never does.
fn requirements_arg(obj: &Bound<'_, PyAny>) -> PyResult<Requirements> {
    let (value, origin) = if obj.cast::<PyDict>().is_ok() {
        (to_toml(obj, "")?.unwrap_or_else(|| toml::Value::Table(toml::Table::new())), String::new())
    } else {
        let (text, origin) = match obj.cast::<PyString>() {
            Ok(s) => {
                let s = crate::convert::text_of(s, "requirements")?;
                if s.contains('\n') {
                    (s, String::new())
                } else {
                    read_requirements_file(&PathBuf::from(s), true)?
                }
            }
            Err(_) if obj.hasattr("__fspath__")? => read_requirements_file(&path_arg(obj, "requirements")?, false)?,
            Err(_) => {
                return Err(PyTypeError::new_err(format!(
                    "requirements must be a path (str or os.PathLike), TOML text (a str with a newline) or a dict, \
                     not {}",
                    type_name(obj)
                )))
            }
        };
        let table: toml::Table =
            text.parse().map_err(|e: toml::de::Error| sins_error(format!("requirements{origin}: {e}")))?;
        (toml::Value::Table(table), origin)
    };
    let requirements: Requirements = serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        if path == "." {
            sins_error(format!("requirements{origin}: {}", sins_core::error::in_user_words(inner.message())))
        } else {
            sins_error(format!("requirements{origin}: {path}: {}", sins_core::error::in_user_words(inner.message())))
        }
    })?;
    requirements.validate().map_err(|e| sins_error(format!("requirements{origin}: {e}")))?;
    Ok(requirements)
}

/// A requirements file's text and ` PATH` for messages. For a `str` that looks like TOML text
/// (`from_str` and holding `=`) the message of a missing file says how text is told from a path.
fn read_requirements_file(path: &std::path::Path, from_str: bool) -> PyResult<(String, String)> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        let mut reason = e.to_string();
        if from_str && e.kind() == std::io::ErrorKind::NotFound && path.to_string_lossy().contains('=') {
            reason.push_str(" (a str without a newline is a path; TOML text needs a newline)");
        }
        sins_error(format!("requirements: {}: {reason}", path.display()))
    })?;
    Ok((text, format!(" {}", path.display())))
}

/// The verdict on `requirements` for `scenario`: its present errors, and for `3sigma`
/// requirements its `[uncertainty]`, on the linear model (8); with the allocation. `requirements`
/// is a path (an `os.PathLike`, or a `str` without a newline), TOML text (a `str` with a newline)
/// or a dict `{"requirement": [...]}`.
#[pyfunction]
pub(crate) fn check(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    requirements: &Bound<'_, PyAny>,
) -> PyResult<PyVerdict> {
    let scenario = scenario_arg(scenario)?;
    let requirements = requirements_arg(requirements)?;
    let verdict = py.detach(move || guarded(|| sins_core::analysis::check(&scenario.inputs()?, &requirements)))?;
    crate::warn_all(py, &verdict.warnings)?;
    let results = PyList::empty(py);
    for r in &verdict.results {
        let d = PyDict::new(py);
        d.set_item("name", &r.name)?;
        d.set_item("label", &r.name)?;
        d.set_item("quantity", r.requirement.quantity.name())?;
        d.set_item("at", if r.requirement.at == At::End { "end" } else { "max" })?;
        d.set_item("basis", if r.requirement.basis == Basis::Value { "value" } else { "3sigma" })?;
        d.set_item("unit", r.unit)?;
        d.set_item("achieved", r.achieved)?;
        d.set_item("limit", r.requirement.limit)?;
        d.set_item("margin", r.margin)?;
        d.set_item("ratio", r.ratio)?;
        d.set_item("met", r.met)?;
        d.set_item("t_s", r.t_s)?;
        d.set_item("t", r.t_s)?;
        results.append(d)?;
    }
    let allocation = PyList::empty(py);
    for a in &verdict.allocation {
        allocation.append(allocation_dict(py, a, &verdict)?)?;
    }
    Ok(PyVerdict {
        all_met: verdict.all_met(),
        results: results.into_any().unbind(),
        allocation: allocation.into_any().unbind(),
        uniform: allocation_dict(py, &verdict.uniform, &verdict)?.into_any().unbind(),
        warnings: verdict.warnings.clone(),
        verdict,
    })
}
