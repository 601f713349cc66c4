//! `sins.run_batch`: N runs of one scenario with N sets of sensor errors, on all cores (rayon) with
//! the interpreter released, driven from a worker thread. Rows run in chunks of about
//! [`CHUNK_SECONDS`], after each of which the calling thread calls the progress callback; it also
//! checks for Ctrl-C every 0.05 s and then stops the rows running through their cancel flag.
use crate::convert::{
    as_f64, atomic_file, check_shape, expected_text, numeric_array, path_arg, readonly, type_name, vector, vectors,
};
use crate::scenario::scenario_arg;
use crate::{guarded, interruptible, parameter_names, sins_error, Method};
use nalgebra::Vector3;
use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{IntoPyArray, PyArray1, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use sins_core::batch::{BatchOut, ExactBatch, LinearBatch, SimdPath, SuperposedBatch};
use sins_core::model::{angle_errors, small_rotation};
use sins_core::run::SENSOR_PARAMETERS;
use sins_core::{ErrorHistory, Problem, SinsError, TriadErrors};
use std::fmt::Write as _;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::Instant;

/// Wall time aimed at for one chunk of rows, s: how often progress is reported.
const CHUNK_SECONDS: f64 = 0.1;
/// Memory assumed available where the system does not say (no /proc/meminfo), bytes.
const FALLBACK_MEMORY_BYTES: f64 = 8.0 * GIB;
/// Share of the available memory a batch may take for its output.
const MEMORY_SHARE: f64 = 0.8;
const GIB: f64 = 1024.0 * 1024.0 * 1024.0;

/// What to do with a row that fails.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum OnError {
    /// Raise `SinsError` naming the row (the default).
    Raise,
    /// Keep going: the row is NaN in the output, `ok[row]` is False, `(row, message)` is in `errors`.
    Report,
}

impl OnError {
    fn parse(on_error: &str) -> PyResult<Self> {
        match on_error {
            "raise" => Ok(Self::Raise),
            "report" => Ok(Self::Report),
            other => Err(sins_error(format!("on_error = {other:?} is invalid: expected \"raise\" or \"report\""))),
        }
    }
}

/// N runs stacked: the error series (N, T, 3) (with `final_only`, the final values (N, 3)), the
/// nominal flight broadcast to the same shape (read-only views: it is the same for every row),
/// and which rows failed.
#[pyclass(name = "BatchResult", module = "sins._sins", frozen)]
pub struct BatchResult {
    /// Output times, s, (T,); with `final_only`, the final time alone, (1,).
    #[pyo3(get)]
    t: Py<PyAny>,
    /// Position errors dR, m, (N, T, 3) or (N, 3).
    #[pyo3(get)]
    dr: Py<PyAny>,
    /// Velocity errors dV, m/s.
    #[pyo3(get)]
    dv: Py<PyAny>,
    /// Angle errors (dpsi, dtheta, dgamma) of eq. (9), rad.
    #[pyo3(get)]
    dangles: Py<PyAny>,
    /// Small rotations phi (inertial axes), rad.
    #[pyo3(get)]
    phi: Py<PyAny>,
    /// Nominal position R, m (the same in every row: a read-only broadcast view).
    #[pyo3(get)]
    r: Py<PyAny>,
    /// Nominal velocity V, m/s (broadcast view).
    #[pyo3(get)]
    v: Py<PyAny>,
    /// Nominal angles (psi, theta, gamma), rad (broadcast view).
    #[pyo3(get)]
    angles: Py<PyAny>,
    /// Nominal body apparent acceleration W, m/s^2 (broadcast view).
    #[pyo3(get)]
    accel: Py<PyAny>,
    /// Nominal body angular rate omega, rad/s (broadcast view).
    #[pyo3(get)]
    rate: Py<PyAny>,
    /// The parameter rows used, (N, 24) float64, SI, in the order of `PARAMETER_NAMES`.
    #[pyo3(get)]
    params: Py<PyAny>,
    /// (N,) bool: True where the row ran.
    #[pyo3(get)]
    ok: Py<PyAny>,
    /// `(row, message)` of each failed row (only with `on_error="report"`).
    #[pyo3(get)]
    errors: Vec<(usize, String)>,
    /// Warnings of the nominal flight, the same for every row: the spans near pitch +-90 deg.
    #[pyo3(get)]
    warnings: Vec<String>,
    /// "linear" or "nonlinear".
    #[pyo3(get)]
    method: &'static str,
    /// True when only the final values were kept.
    #[pyo3(get)]
    final_only: bool,
    /// How the rows were computed: "lanes/<simd>" (each row integrated in SIMD lanes along the
    /// shared nominal), "sensitivities/<simd>" (linear final values superposed from the
    /// sensitivities) or "scalar" (one run per row).
    #[pyo3(get)]
    engine: String,
    rows: usize,
}

/// The error columns of a batch table, in the order of `COMPONENTS`.
const ERROR_COLUMNS: [&str; 12] =
    ["dx", "dy", "dz", "dvx", "dvy", "dvz", "dpsi", "dtheta", "dgamma", "phi_x", "phi_y", "phi_z"];

/// The values of a float64 array of this result, row-major.
fn values_of(py: Python<'_>, array: &Py<PyAny>) -> PyResult<Vec<f64>> {
    let array = array.bind(py).cast::<PyArrayDyn<f64>>()?;
    let view = array.try_readonly().map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok(view.as_array().iter().copied().collect())
}

/// One line per (row, output time): `row`, `t`, the 24 parameters, the 12 errors, and the error
/// message of a failed row (empty for a good one).
struct Table {
    header: Vec<String>,
    /// `(row, floats, error)` per line; floats are `t`, the parameters and the errors.
    lines: Vec<(usize, Vec<f64>, String)>,
}

impl BatchResult {
    fn table(&self, py: Python<'_>) -> PyResult<Table> {
        let t = values_of(py, &self.t)?;
        let params = values_of(py, &self.params)?;
        let errors = [&self.dr, &self.dv, &self.dangles, &self.phi].map(|a| values_of(py, a));
        let [dr, dv, dangles, phi] = errors;
        let (dr, dv, dangles, phi) = (dr?, dv?, dangles?, phi?);
        let mut header = vec!["row".to_owned(), "t".to_owned()];
        header.extend(parameter_names());
        header.extend(ERROR_COLUMNS.iter().map(|c| (*c).to_owned()));
        header.push("error".to_owned());
        let message: std::collections::HashMap<usize, &str> =
            self.errors.iter().map(|(row, m)| (*row, m.as_str())).collect();
        let times = t.len();
        let mut lines = Vec::with_capacity(self.rows * times);
        for row in 0..self.rows {
            for (j, tj) in t.iter().enumerate() {
                let at = 3 * (row * times + j);
                let mut floats = Vec::with_capacity(1 + SENSOR_PARAMETERS + 12);
                floats.push(*tj);
                floats.extend_from_slice(&params[row * SENSOR_PARAMETERS..(row + 1) * SENSOR_PARAMETERS]);
                for series in [&dr, &dv, &dangles, &phi] {
                    floats.extend_from_slice(&series[at..at + 3]);
                }
                lines.push((row, floats, message.get(&row).copied().unwrap_or("").to_owned()));
            }
        }
        Ok(Table { header, lines })
    }
}

/// A CSV field: quoted when it holds a comma, a quote or a line break.
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_owned()
    }
}

#[pymethods]
impl BatchResult {
    /// Writes the batch as CSV (atomically): header `row,t,<PARAMETER_NAMES>,dx,..,phi_z,error`,
    /// one line per row (with `final_only`) or per row and output time, SI units and radians; a
    /// failed row has NaN errors and its message in `error` (empty for a good row).
    fn to_csv(&self, py: Python<'_>, path: &Bound<'_, PyAny>) -> PyResult<()> {
        let path = path_arg(path, "path")?;
        let table = self.table(py)?;
        let mut text = table.header.join(",");
        text.push('\n');
        for (row, floats, error) in &table.lines {
            text.push_str(&row.to_string());
            for v in floats {
                // Writing into a String cannot fail.
                let _ = write!(text, ",{v:?}");
            }
            text.push(',');
            text.push_str(&csv_field(error));
            text.push('\n');
        }
        atomic_file(&path, |tmp| {
            std::fs::write(tmp, &text)
                .map_err(|e| SinsError::Io { path: tmp.display().to_string(), reason: e.to_string() })
        })
    }

    /// A `pandas.DataFrame` with the columns of `to_csv` (needs pandas).
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pandas = crate::convert::pandas(py, "BatchResult")?;
        let table = self.table(py)?;
        let width = table.header.len() - 2;
        let floats: Vec<f64> = table.lines.iter().flat_map(|(_, f, _)| f.iter().copied()).collect();
        let data = crate::convert::array2(py, table.lines.len(), width, floats)?;
        let kwargs = PyDict::new(py);
        kwargs.set_item("columns", &table.header[1..=width])?;
        let frame = pandas.getattr("DataFrame")?.call((data,), Some(&kwargs))?;
        let rows: Vec<usize> = table.lines.iter().map(|(r, _, _)| *r).collect();
        frame.call_method1("insert", (0, "row", rows))?;
        let errors: Vec<&str> = table.lines.iter().map(|(_, _, e)| e.as_str()).collect();
        frame.call_method1("insert", (width + 1, "error", errors))?;
        Ok(frame)
    }

    /// Number of rows N.
    fn __len__(&self) -> usize {
        self.rows
    }

    fn __repr__(&self) -> String {
        format!(
            "BatchResult(method={:?}, {} rows, {} failed, final_only={})",
            self.method,
            self.rows,
            self.errors.len(),
            if self.final_only { "True" } else { "False" }
        )
    }
}

/// What every row shares: the scenario's problem (its own sensor errors replaced row by row), the
/// method, and the output layout.
struct Job {
    base: Problem,
    method: Method,
    final_only: bool,
    /// The SIMD path of the engine (the widest this processor has).
    path: SimdPath,
    /// Numbers per row in each output: 3 T, or 3 with `final_only`.
    row_len: usize,
}

/// The batch engine a call uses (`sins_core::batch`): the rows in SIMD lanes along a nominal
/// computed once. Linear full histories and exact errors equal one run per row bit for bit; linear
/// final values are superposed from the sensitivities (to rounding: at most 4e-13 of the row's
/// final values in the tests), 252 products per row instead of an integration.
enum Engine {
    Linear(LinearBatch),
    Superposed(SuperposedBatch),
    Exact(ExactBatch),
}

impl Engine {
    /// The engine for `job`, or `None` where the scalar path must run every row (a table beyond
    /// the engine's size, or a nominal it refuses: the scalar path then says why per row).
    fn new(job: &Job) -> Option<Self> {
        let engine = match (job.method, job.final_only) {
            (Method::Linear, true) => Self::Superposed(SuperposedBatch::new(&job.base).ok()?),
            (Method::Linear, false) => Self::Linear(LinearBatch::new(&job.base, false).ok()?),
            (Method::Nonlinear, final_only) => Self::Exact(ExactBatch::new(&job.base, final_only).ok()?),
        };
        (3 * engine.times() == job.row_len).then_some(engine)
    }

    fn times(&self) -> usize {
        match self {
            Self::Linear(b) => b.times(),
            Self::Superposed(b) => b.times(),
            Self::Exact(b) => b.times(),
        }
    }

    fn name(&self, path: SimdPath) -> String {
        let kind = if matches!(self, Self::Superposed(_)) { "sensitivities" } else { "lanes" };
        format!("{kind}/{}", path.name())
    }

    fn run(
        &self,
        path: SimdPath,
        params: &[f64],
        out: BatchOut<'_>,
        computed: &mut [bool],
        cancel: Option<&AtomicBool>,
    ) -> sins_core::Result<()> {
        match self {
            Self::Linear(b) => b.run(path, params, out, computed, cancel),
            Self::Superposed(b) => b.run(path, params, out, computed),
            Self::Exact(b) => b.run(path, params, out, computed, cancel),
        }
    }
}

/// One row's slices of the four error outputs.
struct RowOut<'a> {
    dr: &'a mut [f64],
    dv: &'a mut [f64],
    dangles: &'a mut [f64],
    phi: &'a mut [f64],
}

impl RowOut<'_> {
    fn fill(&mut self, value: f64) {
        for out in [&mut *self.dr, &mut *self.dv, &mut *self.dangles, &mut *self.phi] {
            out.fill(value);
        }
    }
}

fn write(out: &mut [f64], series: &[Vector3<f64>]) {
    for (o, v) in out.chunks_exact_mut(3).zip(series) {
        o.copy_from_slice(v.as_slice());
    }
}

/// The last output row of a history: `[dR, dV, dangles, phi]`.
fn last_errors(h: &ErrorHistory) -> [Vector3<f64>; 4] {
    let i = h.len() - 1;
    [h.dr_m[i], h.dv_m_s[i], h.dangles_rad[i], h.phi_rad[i]]
}

impl Job {
    /// Runs one parameter row and writes its errors.
    fn run_row(&self, params: &[f64; SENSOR_PARAMETERS], out: &mut RowOut<'_>) -> sins_core::Result<()> {
        let mut problem = self.base.with_sensor_parameters(params)?;
        if self.final_only {
            let [dr, dv, dangles, phi] = match self.method {
                Method::Linear => {
                    let (n, e) = problem.final_linear_state()?;
                    let extraction = problem.attitude_extraction;
                    [e.dr_m, e.dv_m_s, angle_errors(&n.a, &e.da, extraction), small_rotation(&n.a, &e.da)]
                }
                Method::Nonlinear => {
                    problem.output_every = usize::MAX;
                    last_errors(&problem.run_nonlinear()?)
                }
            };
            out.dr.copy_from_slice(dr.as_slice());
            out.dv.copy_from_slice(dv.as_slice());
            out.dangles.copy_from_slice(dangles.as_slice());
            out.phi.copy_from_slice(phi.as_slice());
        } else {
            let h = self.method.run(&problem)?;
            if 3 * h.len() != self.row_len {
                return Err(SinsError::Invalid {
                    field: "output".into(),
                    reason: format!("a run gave {} times, the batch expects {}", h.len(), self.row_len / 3),
                });
            }
            write(out.dr, &h.dr_m);
            write(out.dv, &h.dv_m_s);
            write(out.dangles, &h.dangles_rad);
            write(out.phi, &h.phi_rad);
        }
        Ok(())
    }

    /// Runs rows `first..` (as many as `ok` holds) in parallel, skipping rows already marked
    /// failed; returns the rows that failed, in order. With an engine, the rows run in its lanes
    /// and only those it leaves (a check failed, or a bad row) run one by one, which names the
    /// failure as a single run does.
    fn run_rows(
        &self,
        engine: Option<&Engine>,
        params: &[f64],
        first: usize,
        outs: [&mut [f64]; 4],
        ok: &mut [bool],
    ) -> Vec<(usize, String)> {
        let Some(engine) = engine else { return self.run_rows_one_by_one(params, first, outs, ok) };
        let [dr, dv, dangles, phi] = outs;
        let mut computed = vec![false; ok.len()];
        let cancel = self.base.cancel.as_deref();
        let out = BatchOut { dr: &mut *dr, dv: &mut *dv, dangles: &mut *dangles, phi: &mut *phi };
        if let Err(failure) = guarded(|| engine.run(self.path, params, out, &mut computed, cancel)) {
            // Cancelled (Ctrl-C), or a failure of the whole block: every row of it reports it,
            // NaN like any failed row.
            let message = failure.to_string();
            for out in [dr, dv, dangles, phi] {
                out.fill(f64::NAN);
            }
            return ok
                .iter_mut()
                .enumerate()
                .filter(|(_, ok)| **ok)
                .map(|(i, ok)| {
                    *ok = false;
                    (first + i, message.clone())
                })
                .collect();
        }
        let w = self.row_len;
        let mut failed = Vec::new();
        for (i, row) in params.chunks_exact(SENSOR_PARAMETERS).enumerate() {
            if ok[i] && !computed[i] {
                let span = i * w..(i + 1) * w;
                let mut out = RowOut {
                    dr: &mut dr[span.clone()],
                    dv: &mut dv[span.clone()],
                    dangles: &mut dangles[span.clone()],
                    phi: &mut phi[span],
                };
                failed.extend(self.run_one(first + i, row, &mut out, &mut ok[i]));
            }
        }
        failed
    }

    /// One row on the scalar path: its errors into `out`, or `(row, message)` with `ok` false and
    /// the row NaN.
    fn run_one(&self, index: usize, row: &[f64], out: &mut RowOut<'_>, ok: &mut bool) -> Option<(usize, String)> {
        let result = guarded(|| {
            let row: &[f64; SENSOR_PARAMETERS] = row
                .try_into()
                .map_err(|_| SinsError::Invalid { field: "params".into(), reason: "row of the wrong length".into() })?;
            self.run_row(row, out)
        });
        result.err().map(|failure| {
            *ok = false;
            out.fill(f64::NAN);
            (index, in_parameter_names(&failure.to_string()))
        })
    }

    /// [`Self::run_rows`] without an engine: every row a single run, in parallel.
    fn run_rows_one_by_one(
        &self,
        params: &[f64],
        first: usize,
        outs: [&mut [f64]; 4],
        ok: &mut [bool],
    ) -> Vec<(usize, String)> {
        let w = self.row_len;
        let [dr, dv, dangles, phi] = outs;
        (
            dr.par_chunks_mut(w),
            dv.par_chunks_mut(w),
            dangles.par_chunks_mut(w),
            phi.par_chunks_mut(w),
            ok.par_iter_mut(),
        )
            .into_par_iter()
            .zip(params.par_chunks_exact(SENSOR_PARAMETERS))
            .enumerate()
            .filter_map(|(i, ((dr, dv, dangles, phi, ok), row))| {
                if !*ok {
                    return None;
                }
                self.run_one(first + i, row, &mut RowOut { dr, dv, dangles, phi }, ok)
            })
            .collect()
    }
}

/// A row's error in the words of its columns: the core names a row's sensor errors as a
/// scenario's keys (`accelerometer.scale[2]`, `gyro.nonorthogonality[0]`, from
/// `TriadErrors::validate`), the params array by `PARAMETER_NAMES` (`accelerometer.scale.z`) and
/// column index, as [`check_row`] does.
fn in_parameter_names(message: &str) -> String {
    let mut out = message.to_owned();
    for (c, name) in parameter_names().iter().enumerate() {
        let (triad, j) = (if c < 12 { "accelerometer" } else { "gyro" }, c % 12);
        let (quantity, i) = match j {
            0..3 => ("bias", j),
            3..6 => ("scale", j - 3),
            _ => ("nonorthogonality", j - 6),
        };
        for key in [format!("{triad}.{quantity}[{i}]"), format!("{triad}[{j}]")] {
            out = out.replace(&key, &format!("{name} (column {c})"));
        }
    }
    out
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

/// `numpy.broadcast_to(array, shape)`: a read-only view, no copy.
fn broadcast<'py>(py: Python<'py>, array: &Bound<'py, PyAny>, shape: &[usize]) -> PyResult<Py<PyAny>> {
    Ok(py.import("numpy")?.call_method1("broadcast_to", (array, shape.to_vec()))?.unbind())
}

/// What a batch's worker hands back: the nominal history, the failed rows, the engine's name.
type Finished = (ErrorHistory, Vec<(usize, String)>, String);

/// The nominal run (`nominal`, the scenario without sensor errors), then every row still `ok`, in
/// chunks of about [`CHUNK_SECONDS`], on a worker thread with the interpreter released. The calling
/// thread calls `progress(done, total)` after each chunk and checks for Ctrl-C every 0.05 s: then
/// it sets `cancel`, which every row's problem watches (a run stops within 1024 steps), and raises
/// `KeyboardInterrupt`. Returns the nominal history, the failed rows (with `OnError::Raise`,
/// raises at the first) and the engine's name.
#[allow(clippy::too_many_arguments)]
fn run_chunks(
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

/// The nominal series of `nominal` (all its times, or the last) broadcast to `shape`, and its times.
fn nominal_views(
    py: Python<'_>,
    nominal: &ErrorHistory,
    final_only: bool,
    shape: &[usize],
) -> PyResult<(Vec<f64>, [Py<PyAny>; 5])> {
    let first = if final_only { nominal.len() - 1 } else { 0 };
    let all = [&nominal.r_m, &nominal.v_m_s, &nominal.angles_rad, &nominal.accel_m_s2, &nominal.rate_rad_s];
    let mut views = Vec::with_capacity(all.len());
    for series in all {
        let one = vectors(py, &series[first..])?;
        let one = if final_only { one.reshape([3])?.into_any() } else { one.into_any() };
        views.push(broadcast(py, &one, shape)?);
    }
    let views = views.try_into().map_err(|_| PyRuntimeError::new_err("five nominal series"))?;
    Ok((nominal.t_s[first..].to_vec(), views))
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
    let progress = progress.filter(|p| !p.is_none());
    if let Some(p) = progress.as_ref().filter(|p| !p.is_callable()) {
        return Err(PyTypeError::new_err(format!(
            "progress must be a callable progress(done, total) or None, not {}",
            type_name(p)
        )));
    }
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
    let expected = [None, Some(SENSOR_PARAMETERS)];
    let raw = numeric_array(params, "params", &expected_text(&expected))?;
    let rows = check_shape(&raw, "params", &expected)?[0];
    check_memory(rows, times, final_only)?;
    let array = as_f64(&raw)?;
    let view = array.try_readonly().map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let gathered: Vec<f64>;
    let values: &[f64] = if let (Ok(v), true) = (view.as_slice(), array.is_c_contiguous()) {
        v // float64, C order: used in place
    } else {
        gathered = view.as_array().iter().copied().collect();
        &gathered
    };

    // Rows with a non-finite entry fail before anything runs.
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

    // Ctrl-C sets this flag, shared by every row's problem (`with_sensor_parameters` clones it).
    let cancel = Arc::new(AtomicBool::new(false));
    let mut base = base;
    base.cancel = Some(Arc::clone(&cancel));
    // The nominal flight, the same for every row, from one run without sensor errors.
    let mut nominal_problem = base.clone();
    nominal_problem.accelerometer = sins_core::TriadErrors::ZERO;
    nominal_problem.gyro = sins_core::TriadErrors::ZERO;
    nominal_problem.initial_errors = sins_core::InitialErrors::default();
    if final_only {
        nominal_problem.output_every = usize::MAX;
    }
    let job = Job { base, method, final_only, path: SimdPath::detected(), row_len: 3 * times };
    let mut outs: [Vec<f64>; 4] = std::array::from_fn(|_| vec![f64::NAN; rows * job.row_len]);
    let (nominal, failed, engine) =
        run_chunks(py, &job, &nominal_problem, &cancel, values, &mut ok, &mut outs, on_error, progress.as_ref())?;
    // The nominal's own: the spans near pitch +-90 deg over every step, the same for every row.
    let warnings = nominal.warnings.clone();
    errors.extend(failed);
    errors.sort_unstable_by_key(|(row, _)| *row);
    drop(view);

    let shape: Vec<usize> = if final_only { vec![rows, 3] } else { vec![rows, times, 3] };
    let [dr, dv, dangles, phi] = outs.map(|values| {
        ArrayD::from_shape_vec(IxDyn(&shape), values)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))
            .and_then(|a| readonly(a.into_pyarray(py).into_any()))
    });
    let (t, [r, v, angles, accel, rate]) = nominal_views(py, &nominal, final_only, &shape)?;
    // A copy: `array` may be the caller's own array, which is theirs to change.
    let params = readonly(array.call_method0("copy")?)?;
    Ok(BatchResult {
        t: readonly(vector(py, &t).into_any())?,
        dr: dr?,
        dv: dv?,
        dangles: dangles?,
        phi: phi?,
        r,
        v,
        angles,
        accel,
        rate,
        params,
        ok: readonly(PyArray1::from_vec(py, ok).into_any())?,
        errors,
        warnings,
        method: method.name(),
        final_only,
        engine,
        rows,
    })
}

/// A `BatchResult` from rows computed elsewhere (`sins.run_batch` with `client=`: contiguous
/// chunks of rows run by `run_batch` on Dask workers and concatenated in row order): the error
/// arrays, `ok`, the failed rows (`(row, message)`, row indices of the whole batch) and the
/// engine the chunks used, with the nominal flight (its views, times and warnings) of one run here.
/// The arrays are taken as they are (the caller made them) and set read-only.
#[pyfunction]
#[pyo3(signature = (scenario, params, method, final_only, dr, dv, dangles, phi, ok, errors, engine))]
#[allow(clippy::too_many_arguments, clippy::needless_pass_by_value)]
pub(crate) fn _batch_from_parts(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    params: Bound<'_, PyAny>,
    method: &str,
    final_only: bool,
    dr: Bound<'_, PyAny>,
    dv: Bound<'_, PyAny>,
    dangles: Bound<'_, PyAny>,
    phi: Bound<'_, PyAny>,
    ok: Bound<'_, PyAny>,
    errors: Vec<(usize, String)>,
    engine: String,
) -> PyResult<BatchResult> {
    let method = Method::parse(method)?;
    let spec = scenario_arg(scenario)?;
    let rows = params.len()?;
    let nominal = py.detach(|| {
        guarded(|| {
            let mut nominal_problem = spec.to_problem()?;
            nominal_problem.accelerometer = TriadErrors::ZERO;
            nominal_problem.gyro = TriadErrors::ZERO;
            nominal_problem.initial_errors = sins_core::InitialErrors::default();
            if final_only {
                nominal_problem.output_every = usize::MAX;
            }
            method.run(&nominal_problem)
        })
    })?;
    let times = if final_only { 1 } else { nominal.len() };
    let shape: Vec<usize> = if final_only { vec![rows, 3] } else { vec![rows, times, 3] };
    for (name, array) in [("dr", &dr), ("dv", &dv), ("dangles", &dangles), ("phi", &phi)] {
        let got: Vec<usize> = array.getattr("shape")?.extract()?;
        if got != shape {
            return Err(sins_error(format!("{name} has shape {got:?}, the batch's is {shape:?}")));
        }
    }
    let (t, [r, v, angles, accel, rate]) = nominal_views(py, &nominal, final_only, &shape)?;
    Ok(BatchResult {
        t: readonly(vector(py, &t).into_any())?,
        dr: readonly(dr)?,
        dv: readonly(dv)?,
        dangles: readonly(dangles)?,
        phi: readonly(phi)?,
        r,
        v,
        angles,
        accel,
        rate,
        params: readonly(params)?,
        ok: readonly(ok)?,
        errors,
        warnings: nominal.warnings.clone(),
        method: method.name(),
        final_only,
        engine,
        rows,
    })
}
