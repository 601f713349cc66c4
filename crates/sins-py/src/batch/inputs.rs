//! The checks of `sins.run_batch`'s arguments, all before anything runs: `on_error`, `progress`, the
//! shape of `params`, the memory the output needs, and the rows with a non-finite entry.
use crate::convert::{as_f64, check_shape, expected_text, numeric_array, type_name};
use crate::{parameter_names, sins_error};
use numpy::PyArrayDyn;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use sins_core::run::SENSOR_PARAMETERS;

/// Memory assumed available where the system does not say (no /proc/meminfo), bytes.
const FALLBACK_MEMORY_BYTES: f64 = 8.0 * GIB;
/// Share of the available memory a batch may take for its output.
const MEMORY_SHARE: f64 = 0.8;
const GIB: f64 = 1024.0 * 1024.0 * 1024.0;

/// What to do with a row that fails.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum OnError {
    /// Raise `SinsError` naming the row (the default).
    Raise,
    /// Keep going: the row is NaN in the output, `ok[row]` is False, `(row, message)` is in `errors`.
    Report,
}

impl OnError {
    pub(super) fn parse(on_error: &str) -> PyResult<Self> {
        match on_error {
            "raise" => Ok(Self::Raise),
            "report" => Ok(Self::Report),
            other => Err(sins_error(format!("on_error = {other:?} is invalid: expected \"raise\" or \"report\""))),
        }
    }
}

/// The `progress` argument: None, or a callable `progress(done, total)` (another object is a
/// `TypeError`).
pub(super) fn progress_arg(progress: Option<Bound<'_, PyAny>>) -> PyResult<Option<Bound<'_, PyAny>>> {
    let progress = progress.filter(|p| !p.is_none());
    if let Some(p) = progress.as_ref().filter(|p| !p.is_callable()) {
        return Err(PyTypeError::new_err(format!(
            "progress must be a callable progress(done, total) or None, not {}",
            type_name(p)
        )));
    }
    Ok(progress)
}

/// The `params` argument as a float64 array, with its number of rows N: its shape `(N, 24)` first,
/// then the memory the output of N rows of `times` output times needs, and only then any
/// conversion.
pub(super) fn params_array<'py>(
    params: &Bound<'py, PyAny>,
    times: usize,
    final_only: bool,
) -> PyResult<(Bound<'py, PyArrayDyn<f64>>, usize)> {
    let expected = [None, Some(SENSOR_PARAMETERS)];
    let raw = numeric_array(params, "params", &expected_text(&expected))?;
    let rows = check_shape(&raw, "params", &expected)?[0];
    check_memory(rows, times, final_only)?;
    Ok((as_f64(&raw)?, rows))
}

/// The `(row, message)` of each failed row.
pub(super) type FailedRows = Vec<(usize, String)>;

/// The rows with a non-finite entry, which fail before anything runs: `ok` per row (of `rows`) and
/// the `(row, message)` of each such row; with `OnError::Raise`, the first raises `SinsError`
/// naming it.
pub(super) fn check_rows(values: &[f64], rows: usize, on_error: OnError) -> PyResult<(Vec<bool>, FailedRows)> {
    let names = parameter_names();
    let mut ok = vec![true; rows];
    let mut errors = Vec::new();
    for (i, row) in values.chunks_exact(SENSOR_PARAMETERS).enumerate() {
        if let Some(message) = check_row(row, &names) {
            if on_error == OnError::Raise {
                return Err(sins_error(format!("params row {i}: {message}")));
            }
            ok[i] = false;
            errors.push((i, message));
        }
    }
    Ok((ok, errors))
}

/// The first non-finite entry of a row, as an error message naming the parameter.
fn check_row(row: &[f64], names: &[String]) -> Option<String> {
    row.iter()
        .zip(names)
        .enumerate()
        .find(|(_, (v, _))| !v.is_finite())
        .map(|(c, (v, name))| format!("{name} (column {c}) is not finite ({v})"))
}

/// Memory the system reports available (`MemAvailable`), bytes.
fn available_memory_bytes() -> f64 {
    let Ok(text) = std::fs::read_to_string("/proc/meminfo") else { return FALLBACK_MEMORY_BYTES };
    text.lines()
        .find_map(|l| l.strip_prefix("MemAvailable:"))
        .and_then(|rest| rest.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(FALLBACK_MEMORY_BYTES, |kib| kib * 1024.0)
}

/// Refuses, before anything is allocated, an output that would not fit in memory; the advice
/// depends on whether only the final values are kept already.
fn check_memory(rows: usize, times: usize, final_only: bool) -> PyResult<()> {
    #[allow(clippy::cast_precision_loss)]
    let needed = 4.0 * 3.0 * 8.0 * rows as f64 * times as f64;
    let available = available_memory_bytes();
    if needed <= MEMORY_SHARE * available {
        return Ok(());
    }
    let advice = if final_only {
        "even with final_only=True, which keeps only the final errors: split params into smaller batches"
    } else {
        "pass final_only=True to keep only the final errors ((N, 3) arrays), raise the scenario's output_every, or \
         split params into smaller batches"
    };
    Err(sins_error(format!(
        "run_batch output for {rows} runs x {times} output times would need {:.1} GiB, more than {:.0} % of the \
         memory available ({:.1} GiB): {advice}",
        needed / GIB,
        100.0 * MEMORY_SHARE,
        available / GIB
    )))
}
