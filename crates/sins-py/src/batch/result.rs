//! `sins.BatchResult`: the stacked errors of a batch with the nominal flight as broadcast views, its
//! CSV and `pandas` frame; built by `sins.run_batch` or, from rows run elsewhere, by
//! `_batch_from_parts`.
use super::engine::{nominal_problem, Job};
use super::inputs::FailedRows;
use super::run::Finished;
use crate::convert::{atomic_file, path_arg, readonly, vector, vectors};
use crate::scenario::scenario_arg;
use crate::{guarded, parameter_names, sins_error, Method};
use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{IntoPyArray, PyArray1, PyArrayDyn, PyArrayMethods};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sins_core::run::SENSOR_PARAMETERS;
use sins_core::{ErrorHistory, SinsError};
use std::fmt::Write as _;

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

impl BatchResult {
    /// The result of `run_batch`: the error arrays `outs` of `job`'s rows, shaped (N, T, 3) or
    /// (N, 3) and read-only, the nominal flight's views, a read-only copy of `array` (the rows'
    /// parameters), `ok`, the failed rows (those of the checks, `errors`, then those of the run, in
    /// row order) and the engine's name.
    pub(super) fn from_run(
        py: Python<'_>,
        job: &Job,
        outs: [Vec<f64>; 4],
        array: &Bound<'_, PyArrayDyn<f64>>,
        ok: Vec<bool>,
        mut errors: FailedRows,
        finished: Finished,
    ) -> PyResult<Self> {
        let (nominal, failed, engine) = finished;
        let (rows, times, final_only) = (ok.len(), job.row_len / 3, job.final_only);
        // The nominal's own: the spans near pitch +-90 deg over every step, the same for every row.
        let warnings = nominal.warnings.clone();
        errors.extend(failed);
        errors.sort_unstable_by_key(|(row, _)| *row);

        let shape: Vec<usize> = if final_only { vec![rows, 3] } else { vec![rows, times, 3] };
        let [dr, dv, dangles, phi] = outs.map(|values| {
            ArrayD::from_shape_vec(IxDyn(&shape), values)
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))
                .and_then(|a| readonly(a.into_pyarray(py).into_any()))
        });
        let (t, [r, v, angles, accel, rate]) = nominal_views(py, &nominal, final_only, &shape)?;
        // A copy: `array` may be the caller's own array, which is theirs to change.
        let params = readonly(array.call_method0("copy")?)?;
        Ok(Self {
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
            method: job.method.name(),
            final_only,
            engine,
            rows,
        })
    }
}

/// `numpy.broadcast_to(array, shape)`: a read-only view, no copy.
fn broadcast<'py>(py: Python<'py>, array: &Bound<'py, PyAny>, shape: &[usize]) -> PyResult<Py<PyAny>> {
    Ok(py.import("numpy")?.call_method1("broadcast_to", (array, shape.to_vec()))?.unbind())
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
    let nominal = py.detach(|| guarded(|| method.run(&nominal_problem(spec.to_problem()?, final_only))))?;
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
