//! `sins._sins`: the Python bindings of `sins-core`, thin by design: conversion of Python values and
//! numpy arrays, validation of shapes, one error mapping ([`SinsError`]), and the interpreter
//! released around every integration. The numerics are all in `sins-core`.
//!
//! Modules: `convert` (dicts, TOML values and numpy arrays), `scenario` (`sins.Scenario`),
//! `result` (`sins.Result` and `sins.run`), `batch` (`sins.run_batch` and `sins.BatchResult`),
//! `analysis` (`sins.sensitivity`, `sins.budget`, `sins.statistics`, `sins.check` and their
//! results).
use pyo3::create_exception;
use pyo3::exceptions::PyUserWarning;
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::Arc;
use std::time::Duration;

mod analysis;
mod batch;
mod convert;
mod distributed;
mod result;
mod scenario;

create_exception!(
    sins,
    SinsError,
    PyValueError,
    "Every bad input and every failed run: the message names the field, the row or the time."
);

create_exception!(
    sins,
    SinsWarning,
    PyUserWarning,
    "What a run or a statistic found that the numbers alone do not say (a pass near pitch +-90 deg, errors \
     beyond the linear model's validity); the same texts are in `Result.warnings`, `Statistics.warnings`."
);

/// Issues each text as a [`SinsWarning`] from the caller's line.
pub(crate) fn warn_all(py: Python<'_>, texts: &[String]) -> PyResult<()> {
    let category = py.get_type::<SinsWarning>();
    for text in texts {
        let message = std::ffi::CString::new(text.replace('\0', " ")).unwrap_or_default();
        PyErr::warn(py, &category, &message, 1)?;
    }
    Ok(())
}

/// A Python [`SinsError`] with this message.
pub(crate) fn sins_error(message: impl Into<String>) -> PyErr {
    SinsError::new_err(message.into())
}

/// The one mapping of the core's errors: their `Display` text, which names the field, row or time;
/// a run stopped through its cancel flag (after Ctrl-C) is a `KeyboardInterrupt`.
pub(crate) fn core_error(e: &sins_core::SinsError) -> PyErr {
    match e {
        sins_core::SinsError::Cancelled { .. } | sins_core::SinsError::MonteCarloCancelled { .. } => {
            PyKeyboardInterrupt::new_err(e.to_string())
        }
        _ => sins_error(e.to_string()),
    }
}

/// Why a guarded computation failed: the core's error, or a panic (a bug).
#[derive(Debug)]
pub(crate) enum Failure {
    Core(sins_core::SinsError),
    Panic(String),
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Core(e) => e.fmt(f),
            Self::Panic(what) => write!(f, "internal error in sins (please report it): {what}"),
        }
    }
}

impl From<Failure> for PyErr {
    fn from(failure: Failure) -> Self {
        match failure {
            Failure::Core(e) => core_error(&e),
            Failure::Panic(_) => sins_error(failure.to_string()),
        }
    }
}

/// Runs a core computation, turning a panic (a bug, never expected) into an error message, so that
/// it reaches Python as an exception and never takes the interpreter down.
pub(crate) fn guarded<T>(f: impl FnOnce() -> sins_core::Result<T>) -> Result<T, Failure> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(value)) => Ok(value),
        Ok(Err(e)) => Err(Failure::Core(e)),
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_owned());
            Err(Failure::Panic(what))
        }
    }
}

/// How often the calling thread looks for Ctrl-C while a worker computes.
const SIGNAL_POLL: Duration = Duration::from_millis(50);
/// Stack of the worker thread (the main thread's usual size, more than a spawned thread's default).
const WORKER_STACK_BYTES: usize = 8 << 20;

/// Runs `work` on a worker thread while the calling thread, with the interpreter released, waits
/// for its messages (at most [`SIGNAL_POLL`] at a time), hands each to `on_message` (with the
/// interpreter: a progress callback) and checks for Ctrl-C. On Ctrl-C, or an error from
/// `on_message`, it sets `cancel` (which the problems being run watch), waits for the worker to
/// stop, and returns that error. `work` must not touch the interpreter.
pub(crate) fn interruptible<T: Send, M: Send>(
    py: Python<'_>,
    cancel: &AtomicBool,
    work: impl FnOnce(&mpsc::Sender<M>) -> T + Send,
    mut on_message: impl FnMut(M) -> PyResult<()>,
) -> PyResult<T> {
    std::thread::scope(|scope| {
        let (tx, rx) = mpsc::channel::<M>();
        let worker = std::thread::Builder::new()
            .name("sins-worker".into())
            .stack_size(WORKER_STACK_BYTES)
            .spawn_scoped(scope, move || work(&tx))
            .map_err(|e| PyRuntimeError::new_err(format!("sins cannot start a worker thread: {e}")))?;
        let mut rx = rx;
        let mut stop: Option<PyErr> = None;
        loop {
            let (received, back) = py.detach(move || (rx.recv_timeout(SIGNAL_POLL), rx));
            rx = back;
            match received {
                Ok(message) => {
                    if stop.is_none() {
                        if let Err(e) = on_message(message) {
                            cancel.store(true, Ordering::Relaxed);
                            stop = Some(e);
                        }
                    }
                }
                Err(RecvTimeoutError::Disconnected) => break,
                Err(RecvTimeoutError::Timeout) => {}
            }
            if stop.is_none() {
                if let Err(e) = py.check_signals() {
                    cancel.store(true, Ordering::Relaxed);
                    stop = Some(e);
                }
            }
        }
        let value = py.detach(move || worker.join()).unwrap_or_else(|payload| std::panic::resume_unwind(payload));
        stop.map_or(Ok(value), Err)
    })
}

/// [`interruptible`] for a computation without progress messages: `work` gets the cancel flag to
/// put into the problems it runs.
pub(crate) fn interruptible_run<T: Send>(
    py: Python<'_>,
    work: impl FnOnce(&Arc<AtomicBool>) -> T + Send,
) -> PyResult<T> {
    let cancel = Arc::new(AtomicBool::new(false));
    let flag = &cancel;
    interruptible(py, &cancel, move |_: &mpsc::Sender<()>| work(flag), |()| Ok(()))
}

/// Which error the run computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Method {
    /// The error model (8), linearised (docs/METHOD.md section 4).
    Linear,
    /// The exact error: two nonlinear navigation runs (docs/METHOD.md section 6).
    Nonlinear,
}

impl Method {
    pub(crate) fn parse(method: &str) -> PyResult<Self> {
        match method {
            "linear" => Ok(Self::Linear),
            "nonlinear" => Ok(Self::Nonlinear),
            other => Err(sins_error(format!("method = {other:?} is invalid: expected \"linear\" or \"nonlinear\""))),
        }
    }

    pub(crate) fn name(self) -> &'static str {
        match self {
            Self::Linear => "linear",
            Self::Nonlinear => "nonlinear",
        }
    }

    /// The whole history of one run.
    pub(crate) fn run(self, problem: &sins_core::Problem) -> sins_core::Result<sins_core::ErrorHistory> {
        match self {
            Self::Linear => problem.run_linear(),
            Self::Nonlinear => problem.run_nonlinear(),
        }
    }
}

/// The names of the 24 sensor parameters of a `run_batch` row, in order
/// (`sins_core::run::SENSOR_PARAMETERS`): the first 24 of the budget's sources
/// (`sins_core::run::source_names`): per triad, accelerometer then gyro, the bias (x, y,
/// z), the scale-factor errors (x, y, z), the non-orthogonality phi1..phi6.
pub(crate) fn parameter_names() -> Vec<String> {
    let names = sins_core::run::source_names(sins_core::run::AttitudeParametrization::Angles);
    names[..sins_core::run::SENSOR_PARAMETERS].iter().map(|s| (*s).to_owned()).collect()
}

/// The embedded default scenario: the article's example (docs/METHOD.md section 7).
#[pyfunction]
fn article_example() -> scenario::PyScenario {
    scenario::PyScenario { inner: sins_core::article::article_example() }
}

#[pymodule]
fn _sins(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("SinsError", py.get_type::<SinsError>())?;
    m.add("SinsWarning", py.get_type::<SinsWarning>())?;
    m.add("PARAMETER_NAMES", PyTuple::new(py, parameter_names())?)?;
    m.add("CSV_HEADER", PyTuple::new(py, sins_core::CSV_HEADER)?)?;
    m.add("COMPONENTS", PyTuple::new(py, sins_core::run::COMPONENTS)?)?;
    m.add_class::<scenario::PyScenario>()?;
    m.add_class::<result::RunResult>()?;
    m.add_class::<result::PyImu>()?;
    m.add_class::<result::PyEarthErrors>()?;
    m.add_class::<result::PyNedErrors>()?;
    m.add_class::<batch::BatchResult>()?;
    m.add_class::<analysis::PySensitivity>()?;
    m.add_class::<analysis::PyBudget>()?;
    m.add_class::<analysis::PyInfluenceTable>()?;
    m.add_class::<analysis::PyStatistics>()?;
    m.add_class::<analysis::PyEarthStatistics>()?;
    m.add_class::<analysis::PyNedStatistics>()?;
    m.add_class::<analysis::PyVarianceBudget>()?;
    m.add_class::<analysis::PyVerdict>()?;
    m.add_function(wrap_pyfunction!(result::run, m)?)?;
    m.add_function(wrap_pyfunction!(result::imu, m)?)?;
    m.add_function(wrap_pyfunction!(result::closure, m)?)?;
    m.add_function(wrap_pyfunction!(batch::run_batch, m)?)?;
    m.add_function(wrap_pyfunction!(batch::_batch_from_parts, m)?)?;
    m.add_function(wrap_pyfunction!(distributed::_monte_carlo_units, m)?)?;
    m.add_function(wrap_pyfunction!(distributed::_monte_carlo_partials, m)?)?;
    m.add_function(wrap_pyfunction!(distributed::_statistics_from_sums, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::sensitivity, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::budget, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::statistics, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::variance_budget, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::check, m)?)?;
    m.add_function(wrap_pyfunction!(article_example, m)?)?;
    m.add_function(wrap_pyfunction!(result::article_comparison, m)?)?;
    Ok(())
}
