//! `sins.sensitivity` and its result `sins.Sensitivity`: the sensitivities `S(t)` of the error model
//! (8) to its 39 linear parameters along the nominal flight.
use super::arrays::{frozen_vector, strings};
use crate::convert::readonly;
use crate::scenario::scenario_arg;
use crate::{guarded, interruptible_run};
use numpy::ndarray::Array3;
use numpy::IntoPyArray;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use sins_core::run::{
    linear_parameters, Sensitivity, LINEAR_PARAMETERS, LINEAR_PARAMETER_NAMES, STATE_NAMES, STATE_ROWS,
};
use std::sync::Arc;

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
