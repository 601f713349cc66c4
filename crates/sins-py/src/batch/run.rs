//! `sins.run_batch`: its steps (the arguments, the job, the rows run in chunks on a worker thread
//! with progress and Ctrl-C, the result), and the chunk loop `run_chunks`.
use super::engine::{Engine, Job};
use super::inputs::{check_rows, params_array, progress_arg, FailedRows, OnError};
use super::result::BatchResult;
use crate::scenario::scenario_arg;
use crate::{guarded, interruptible, sins_error, Method};
use numpy::{PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use sins_core::run::SENSOR_PARAMETERS;
use sins_core::{ErrorHistory, Problem, TriadErrors};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::Instant;

/// Wall time aimed at for one chunk of rows, s: how often progress is reported.
const CHUNK_SECONDS: f64 = 0.1;

/// What a batch's worker hands back: the nominal history, the failed rows, the engine's name.
pub(super) type Finished = (ErrorHistory, FailedRows, String);

/// The nominal run (`nominal`, the scenario without sensor errors), then every row still `ok`, in
/// chunks of about [`CHUNK_SECONDS`], on a worker thread with the interpreter released. The calling
/// thread calls `progress(done, total)` after each chunk and checks for Ctrl-C every 0.05 s: then
/// it sets `cancel`, which every row's problem watches (a run stops within 1024 steps), and raises
/// `KeyboardInterrupt`. Returns the nominal history, the failed rows (with `OnError::Raise`,
/// raises at the first) and the engine's name.
#[allow(clippy::too_many_arguments)]
pub(super) fn run_chunks(
    py: Python<'_>,
    job: &Job,
    nominal: &Problem,
    cancel: &AtomicBool,
    params: &[f64],
    ok: &mut [bool],
    outs: &mut [Vec<f64>; 4],
    on_error: OnError,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<Finished> {
    let (rows, width) = (ok.len(), job.row_len);
    let work = |tx: &mpsc::Sender<usize>| -> PyResult<Finished> {
        let history = guarded(|| job.method.run(nominal))?;
        let engine = if rows == 0 { None } else { Engine::new(job) };
        let engine_name = engine.as_ref().map_or_else(|| "scalar".to_owned(), |e| e.name(job.path));
        let threads = rayon::current_num_threads().max(1);
        let mut errors = Vec::new();
        // Whole blocks of lanes per thread.
        let block = threads * job.path.lanes();
        let (mut done, mut chunk) = (0, block);
        while done < rows && !cancel.load(Ordering::Relaxed) {
            let end = (done + chunk).min(rows);
            let started = Instant::now();
            let [dr, dv, dangles, phi] = &mut *outs;
            let span = done * width..end * width;
            let slices = [&mut dr[span.clone()], &mut dv[span.clone()], &mut dangles[span.clone()], &mut phi[span]];
            let chunk_params = &params[done * SENSOR_PARAMETERS..end * SENSOR_PARAMETERS];
            let failed = job.run_rows(engine.as_ref(), chunk_params, done, slices, &mut ok[done..end]);
            if let (Some((row, message)), OnError::Raise) = (failed.first(), on_error) {
                return Err(sins_error(format!("params row {row}: {message}")));
            }
            errors.extend(failed);
            #[allow(clippy::cast_precision_loss)]
            let seconds_per_row = started.elapsed().as_secs_f64() / (end - done) as f64;
            done = end;
            // The calling thread may have stopped listening (Ctrl-C): nothing to report then.
            let _ = tx.send(done);
            // The next chunk: about CHUNK_SECONDS of work, a whole number of rows per thread.
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, clippy::cast_precision_loss)]
            let per_thread = (CHUNK_SECONDS / seconds_per_row.max(1e-9) / threads as f64).clamp(1.0, 1e6) as usize;
            chunk = (per_thread * threads).next_multiple_of(block);
        }
        if rows == 0 {
            let _ = tx.send(0);
        }
        Ok((history, errors, engine_name))
    };
    interruptible(py, cancel, work, |done| progress.map_or(Ok(()), |p| p.call1((done, rows)).map(drop)))?
}

/// N runs of `scenario`, row `i` with the sensor errors `params[i]`, on all cores with the
/// interpreter released; equal, number for number, to N calls of `run` (linear full histories and
/// every nonlinear batch, computed in SIMD lanes along a nominal computed once), except linear
/// `final_only` batches, superposed from the sensitivities: equal to rounding, within about 4e-13 of
/// each row's final values. `BatchResult.engine` says which.
///
/// `params`: (N, 24) array-like of sensor errors in SI, in the order of `PARAMETER_NAMES`:
/// accelerometer bias (3, m/s^2), scale (3), non-orthogonality phi1..phi6 (6, rad), then the gyro's
/// bias (3, rad/s), scale (3), non-orthogonality (6, rad). They replace the scenario's own sensor
/// errors; its initial errors are kept. Float64 C-order arrays are read in place; other layouts
/// and integer dtypes are converted.
///
/// `method`: "linear" (the error model (8)) or "nonlinear" (the exact error).
/// `progress`: `progress(done, total)`, called from the calling thread after each chunk of rows
/// (about every 0.1 s) and at the end with `done == total`; Ctrl-C stops the batch within about
/// 0.05 s (plus 1024 steps of each row running).
/// `on_error`: "raise" (default) raises `SinsError` at the first failed row, naming it
/// ("params row 7: accelerometer.bias.y (column 1) is not finite (NaN)"); "report" runs the others:
/// a failed row is NaN in the error arrays, False in `ok`, and `(row, message)` in `errors`.
/// `final_only`: keep only the final errors, (N, 3) arrays (and `t` of shape (1,)), for batches
/// whose whole histories (N, T, 3) would not fit in memory; such batches are refused, before
/// anything is allocated, with a message saying so.
#[pyfunction]
#[pyo3(signature = (scenario, params, *, method = "linear", progress = None, on_error = "raise", final_only = false))]
#[allow(clippy::needless_pass_by_value)]
pub(crate) fn run_batch(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    params: &Bound<'_, PyAny>,
    method: &str,
    progress: Option<Bound<'_, PyAny>>,
    on_error: &str,
    final_only: bool,
) -> PyResult<BatchResult> {
    let method = Method::parse(method)?;
    let on_error = OnError::parse(on_error)?;
    let progress = progress_arg(progress)?;
    let spec = scenario_arg(scenario)?;
    let (base, grid) = py.detach(|| {
        guarded(|| {
            let mut base = spec.to_problem()?;
            base.accelerometer = TriadErrors::ZERO;
            base.gyro = TriadErrors::ZERO;
            let grid = base.validate()?;
            Ok((base, grid))
        })
    })?;
    let times = if final_only { 1 } else { grid.output_rows() };

    // The rows: their shape, then the memory the output needs, and only then any conversion.
    let (array, rows) = params_array(params, times, final_only)?;
    let view = array.try_readonly().map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let gathered: Vec<f64>;
    let values: &[f64] = if let (Ok(v), true) = (view.as_slice(), array.is_c_contiguous()) {
        v // float64, C order: used in place
    } else {
        gathered = view.as_array().iter().copied().collect();
        &gathered
    };

    // Rows with a non-finite entry fail before anything runs.
    let (mut ok, errors) = check_rows(values, rows, on_error)?;

    // Ctrl-C sets this flag, shared by every row's problem (`with_sensor_parameters` clones it).
    let cancel = Arc::new(AtomicBool::new(false));
    let (job, nominal_problem) = Job::new(base, &cancel, method, final_only, times);
    let mut outs: [Vec<f64>; 4] = std::array::from_fn(|_| vec![f64::NAN; rows * job.row_len]);
    let finished =
        run_chunks(py, &job, &nominal_problem, &cancel, values, &mut ok, &mut outs, on_error, progress.as_ref())?;
    drop(view);
    BatchResult::from_run(py, &job, outs, &array, ok, errors, finished)
}
