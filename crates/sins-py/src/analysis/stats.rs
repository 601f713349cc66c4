//! `sins.statistics` and its result `sins.Statistics`: the covariance and the Monte Carlos of a
//! scenario's `[uncertainty]`, with the checks of their arguments (`runs`, `seed`, `at`, `progress`).
use super::arrays::{components_array, frozen_vector, strings};
use crate::convert::{atomic_file, pandas, path_arg, readonly, type_name};
use crate::scenario::scenario_arg;
use crate::{guarded, sins_error};
use numpy::ndarray::{ArrayD, IxDyn};
use numpy::IntoPyArray;
use pyo3::exceptions::{PyRuntimeError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use sins_core::analysis::{ComponentCovariance, MonteCarlo, MonteCarloPlan, OutputRows, Statistics};
use sins_core::run::{COMPONENTS, COMPONENT_COUNT};
use sins_core::SinsError;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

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
    /// The covariance of the components (constants and noise), (T, 12, 12).
    #[pyo3(get)]
    covariance: Py<PyAny>,
    /// The statistics in the Earth-fixed frame, with a site; else None.
    #[pyo3(get)]
    earth: Option<Py<super::PyEarthStatistics>>,
    /// The statistics in the local level, for a geodetic (aircraft) flight; else None.
    #[pyo3(get)]
    ned: Option<Py<super::PyNedStatistics>>,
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
    /// True when the scenario has `[[aiding]]`: `sigma` is then the true sigma of the corrected error.
    #[pyo3(get)]
    aided: bool,
    /// The filter's own 1-sigma, (T, 12), or None without aiding.
    #[pyo3(get)]
    filter_sigma: Option<Py<PyAny>>,
    /// The 1-sigma of the same scenario without aiding, (T, 12), or None without aiding.
    #[pyo3(get)]
    free_sigma: Option<Py<PyAny>>,
    /// The fixes applied (after the outages), s, (F,); empty without aiding.
    #[pyo3(get)]
    fix_times: Py<PyAny>,
    /// Every aiding's outages `[a, b)`, s, (K, 2).
    #[pyo3(get)]
    outages: Py<PyAny>,
    /// The filter Monte Carlo's mean NEES at each row, (T,), or None.
    #[pyo3(get)]
    nees: Option<Py<PyAny>>,
    /// The states the NEES is taken over at each row, (T,), or None.
    #[pyo3(get)]
    nees_dof: Option<Py<PyAny>>,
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

/// `(T, 12, 12)` covariances, row-major per time.
fn component_covariances(py: Python<'_>, rows: &[ComponentCovariance]) -> PyResult<Py<PyAny>> {
    let flat: Vec<f64> = rows.iter().flat_map(|p| p.transpose().iter().copied().collect::<Vec<_>>()).collect();
    let array = ArrayD::from_shape_vec(IxDyn(&[rows.len(), COMPONENT_COUNT, COMPONENT_COUNT]), flat)
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    readonly(array.into_pyarray(py).into_any())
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
pub(crate) fn stats_rows(scenario: &sins_core::Scenario, at: StatsAt) -> sins_core::Result<OutputRows> {
    Ok(match at {
        StatsAt::All => OutputRows::All,
        StatsAt::End => OutputRows::Last,
        StatsAt::Seconds(t) => OutputRows::Indices(vec![output_row_nearest(&scenario.to_problem()?, t)?]),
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
    let aided = statistics.aided.as_ref();
    Ok(PyStatistics {
        t: frozen_vector(py, &c.t_s)?,
        sigma: components_array(py, &c.sigma)?,
        mean: components_array(py, &c.mean)?,
        covariance: component_covariances(py, &c.covariance)?,
        earth: statistics.earth.clone().map(|e| Py::new(py, super::PyEarthStatistics::new(py, e)?)).transpose()?,
        ned: statistics.ned.as_ref().map(|n| Py::new(py, super::PyNedStatistics::new(py, n)?)).transpose()?,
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
        aided: statistics.aided.is_some(),
        filter_sigma: aided.map(|a| components_array(py, &a.filter_sigma)).transpose()?,
        free_sigma: aided.map(|a| components_array(py, &a.free_sigma)).transpose()?,
        fix_times: frozen_vector(py, aided.map_or(&[][..], |a| &a.fix_times_s[..]))?,
        outages: {
            let pairs = aided.map_or(&[][..], |a| &a.outages_s[..]);
            let flat: Vec<f64> = pairs.iter().flatten().copied().collect();
            let array = ArrayD::from_shape_vec(IxDyn(&[pairs.len(), 2]), flat)
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
            readonly(array.into_pyarray(py).into_any())?
        },
        nees: aided.and_then(|a| a.nees.as_deref()).map(|n| frozen_vector(py, n)).transpose()?,
        nees_dof: aided
            .and_then(|a| a.nees_dof.as_deref())
            .map(|n| {
                let v: Vec<i64> = n.iter().map(|&d| i64::try_from(d).unwrap_or(i64::MAX)).collect();
                readonly(numpy::PyArray1::from_vec(py, v).into_any())
            })
            .transpose()?,
        statistics,
    })
}
