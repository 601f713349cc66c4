//! `sins.run` and its `sins.Result`: one run's time series as numpy arrays.
use crate::convert::{atomic_file, data_frame, path_arg, readonly, vector, vectors};
use crate::scenario::scenario_arg;
use crate::{guarded, interruptible_run, Method};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sins_core::run::{EarthErrors, NedErrors, EARTH_CSV_HEADER, NED_CSV_HEADER};
use sins_core::{ErrorHistory, CSV_HEADER};
use std::sync::Arc;

/// The errors ("computed minus true", inertial frame) and the nominal flight at the output times.
#[pyclass(name = "Result", module = "sins._sins", frozen)]
pub struct RunResult {
    history: ErrorHistory,
    /// Time, s, (T,).
    #[pyo3(get)]
    t: Py<PyAny>,
    /// Position error dR, m, (T, 3).
    #[pyo3(get)]
    dr: Py<PyAny>,
    /// Velocity error dV, m/s, (T, 3).
    #[pyo3(get)]
    dv: Py<PyAny>,
    /// Angle errors (dpsi, dtheta, dgamma) of eq. (9), rad, (T, 3).
    #[pyo3(get)]
    dangles: Py<PyAny>,
    /// Small rotation phi (inertial axes), rad, (T, 3).
    #[pyo3(get)]
    phi: Py<PyAny>,
    /// Nominal position R, m, (T, 3).
    #[pyo3(get)]
    r: Py<PyAny>,
    /// Nominal velocity V, m/s, (T, 3).
    #[pyo3(get)]
    v: Py<PyAny>,
    /// Nominal angles (psi, theta, gamma), rad, (T, 3).
    #[pyo3(get)]
    angles: Py<PyAny>,
    /// Nominal body apparent acceleration W, m/s^2, (T, 3).
    #[pyo3(get)]
    accel: Py<PyAny>,
    /// Nominal body angular rate omega, rad/s, (T, 3).
    #[pyo3(get)]
    rate: Py<PyAny>,
    /// The largest |value| of each error column of `CSV_HEADER[1:13]` (`dx .. phi_z`) over every
    /// RK4 step of the run, whatever `output_every` kept (m, m/s, rad), (12,).
    #[pyo3(get)]
    max_abs: Py<PyAny>,
    /// The time of each maximum (its first occurrence), s, (12,).
    #[pyo3(get)]
    max_abs_t: Py<PyAny>,
    /// Warnings that did not stop the run (also issued as `SinsWarning`): passes near pitch
    /// +-90 deg with their time span, errors beyond the linear model's validity.
    #[pyo3(get)]
    warnings: Vec<String>,
    /// "linear" or "nonlinear".
    #[pyo3(get)]
    method: &'static str,
    /// For a trajectory flight, how closely the integrated nominal reproduces the trajectory over
    /// every step (docs/METHOD.md section 9): a dict with `max_position_gap_m`, `position_gap_t_s`,
    /// `max_attitude_gap_rad`, `attitude_gap_t_s`; None for other flights.
    #[pyo3(get)]
    closure: Option<Py<PyDict>>,
    /// For a trajectory flight, what its samples do to the derived sensor truth
    /// (docs/METHOD.md section 9): a dict with `source`, `samples`, `fit` ("interpolant"),
    /// `residual_position_m`, `residual_attitude_rad` (the fit against its samples),
    /// `sample_noise_position_m`, `sample_noise_attitude_rad` (their scatter about a smooth curve,
    /// estimated from their sixth differences), `implied_accel_noise_m_s2`,
    /// `implied_rate_noise_rad_s` (what that scatter puts into W and omega, RMS),
    /// `accel_signal_m_s2`, `accel_noise_ratio` and `warning_ratio`; None for other flights.
    #[pyo3(get)]
    trajectory_fit: Option<Py<PyDict>>,
    /// For a run from a `[launch]` site, the errors in the Earth-fixed frame (`EarthErrors`);
    /// None otherwise.
    #[pyo3(get)]
    earth: Option<Py<PyEarthErrors>>,
    /// For a geodetic (aircraft) flight over a `[launch]` site, the errors in the local level
    /// (`NedErrors`); None otherwise.
    #[pyo3(get)]
    ned: Option<Py<PyNedErrors>>,
}

impl RunResult {
    pub(crate) fn new(py: Python<'_>, history: ErrorHistory, method: Method) -> PyResult<Self> {
        let h = &history;
        let series = |s: &[nalgebra::Vector3<f64>]| -> PyResult<Py<PyAny>> { readonly(vectors(py, s)?.into_any()) };
        Ok(Self {
            t: readonly(vector(py, &h.t_s).into_any())?,
            dr: series(&h.dr_m)?,
            dv: series(&h.dv_m_s)?,
            dangles: series(&h.dangles_rad)?,
            phi: series(&h.phi_rad)?,
            r: series(&h.r_m)?,
            v: series(&h.v_m_s)?,
            angles: series(&h.angles_rad)?,
            accel: series(&h.accel_m_s2)?,
            rate: series(&h.rate_rad_s)?,
            max_abs: readonly(vector(py, &h.max_abs).into_any())?,
            max_abs_t: readonly(vector(py, &h.max_abs_t_s).into_any())?,
            warnings: h.warnings.clone(),
            method: method.name(),
            closure: h.closure.map(|c| closure_dict(py, &c)).transpose()?,
            trajectory_fit: h.trajectory_fit.as_ref().map(|f| fit_dict(py, f)).transpose()?,
            earth: h.earth.as_ref().map(|e| Py::new(py, PyEarthErrors::new(py, e.clone())?)).transpose()?,
            ned: h.ned.as_ref().map(|e| Py::new(py, PyNedErrors::new(py, e.clone())?)).transpose()?,
            history,
        })
    }
}

/// The closure as the dict of `Result.closure`.
fn closure_dict(py: Python<'_>, c: &sins_core::run::Closure) -> PyResult<Py<PyDict>> {
    let d = PyDict::new(py);
    d.set_item("max_position_gap_m", c.max_position_gap_m)?;
    d.set_item("position_gap_t_s", c.position_gap_t_s)?;
    d.set_item("max_attitude_gap_rad", c.max_attitude_gap_rad)?;
    d.set_item("attitude_gap_t_s", c.attitude_gap_t_s)?;
    Ok(d.unbind())
}

/// The trajectory's fit report as the dict of `Result.trajectory_fit`.
pub(crate) fn fit_dict(py: Python<'_>, f: &sins_core::flight::TrajectoryFit) -> PyResult<Py<PyDict>> {
    let d = PyDict::new(py);
    d.set_item("source", &f.source)?;
    d.set_item("samples", f.samples)?;
    d.set_item("fit", "interpolant")?;
    d.set_item("residual_position_m", f.residual_position_m)?;
    d.set_item("residual_attitude_rad", f.residual_attitude_rad)?;
    d.set_item("sample_noise_position_m", f.noise.position_m)?;
    d.set_item("sample_noise_attitude_rad", f.noise.attitude_rad)?;
    d.set_item("implied_accel_noise_m_s2", f.noise.accel_m_s2)?;
    d.set_item("implied_rate_noise_rad_s", f.noise.rate_rad_s)?;
    d.set_item("accel_signal_m_s2", f.accel_signal_m_s2)?;
    d.set_item("accel_noise_ratio", f.accel_noise_ratio())?;
    d.set_item("warning_ratio", sins_core::flight::SAMPLE_NOISE_WARNING_RATIO)?;
    Ok(d.unbind())
}

/// For a trajectory flight, how closely the nominal that the scenario's derived inputs fly
/// reproduces the trajectory (the dict of `Result.closure`, with the same numbers), its warnings,
/// and those of the samples' noise (`Result.trajectory_fit`), issued as `SinsWarning`; None for
/// other flights. What integrates many runs along one nominal
/// (`run_batch`, `statistics`, `budget`, `check`) reports this one.
#[pyfunction]
pub(crate) fn closure(py: Python<'_>, scenario: &Bound<'_, PyAny>) -> PyResult<Option<Py<PyDict>>> {
    let scenario = scenario_arg(scenario)?;
    let found = interruptible_run(py, move |cancel| {
        guarded(|| {
            let mut problem = scenario.to_problem()?;
            problem.cancel = Some(Arc::clone(cancel));
            Ok((problem.nominal_closure()?, problem.trajectory_fit()))
        })
    })??;
    let (Some(c), fit) = found else { return Ok(None) };
    crate::warn_all(py, &c.warnings())?;
    // And what the samples do to the derived inputs, which every run along this nominal shares.
    crate::warn_all(py, &fit.map(|f| f.warnings()).unwrap_or_default())?;
    closure_dict(py, &c).map(Some)
}

#[pymethods]
impl RunResult {
    /// Writes the CSV: header `CSV_HEADER`, SI units and radians, one row per output time; through
    /// a temporary file in the same folder, so a failed write leaves an earlier file intact.
    fn to_csv(&self, path: &Bound<'_, PyAny>) -> PyResult<()> {
        let path = path_arg(path, "path")?;
        atomic_file(&path, |tmp| self.history.to_csv_file(tmp))
    }

    /// A `pandas.DataFrame` with the columns of `CSV_HEADER` (needs pandas).
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let rows = self.history.len();
        data_frame(py, "Result", &CSV_HEADER, rows, (0..rows).flat_map(|i| self.history.row(i)).collect())
    }

    /// Number of output times T.
    fn __len__(&self) -> usize {
        self.history.len()
    }

    fn __repr__(&self) -> String {
        let end = self.history.t_s.last().copied().unwrap_or(f64::NAN);
        format!("Result(method={:?}, {} times up to t = {end:?} s)", self.method, self.history.len())
    }
}

/// The errors of a launch-site run in the Earth-fixed launch frame (docs/METHOD.md section 9), with
/// the columns of `errors_earth.csv`: `t`, `dx, dy, dz` (X downrange, Y up, Z crossrange, m),
/// `dvx, dvy, dvz` (the velocity relative to the Earth, m/s), `dnorth, deast, dup` (the position
/// error at the vehicle's geodetic position, m); each (T,).
#[pyclass(name = "EarthErrors", module = "sins._sins", frozen)]
pub struct PyEarthErrors {
    errors: EarthErrors,
    columns: Vec<Py<PyAny>>,
    /// Geodetic latitude of the nominal vehicle, rad, (T,).
    #[pyo3(get)]
    latitude: Py<PyAny>,
    /// Longitude of the nominal vehicle, rad, (T,).
    #[pyo3(get)]
    longitude: Py<PyAny>,
    /// Height of the nominal vehicle above the WGS84 ellipsoid, m, (T,).
    #[pyo3(get)]
    height: Py<PyAny>,
    /// The errors at the end: `downrange_m`, `crossrange_m`, `up_m`, `north_m`, `east_m`,
    /// `local_up_m`, `latitude_error_rad`, `longitude_error_rad` (None at a pole),
    /// `height_error_m`, and the vehicle's `latitude_deg`, `longitude_deg`, `height_m`.
    #[pyo3(get, name = "final")]
    final_errors: Py<PyDict>,
}

impl PyEarthErrors {
    fn new(py: Python<'_>, errors: EarthErrors) -> PyResult<Self> {
        let columns = (0..EARTH_CSV_HEADER.len())
            .map(|c| {
                let values: Vec<f64> = (0..errors.len()).map(|i| errors.row(i)[c]).collect();
                readonly(vector(py, &values).into_any())
            })
            .collect::<PyResult<_>>()?;
        let of = |f: fn(&sins_core::flight::Geodetic) -> f64| -> PyResult<Py<PyAny>> {
            readonly(vector(py, &errors.position.iter().map(f).collect::<Vec<_>>()).into_any())
        };
        let d = PyDict::new(py);
        if let Some(f) = errors.final_errors() {
            d.set_item("downrange_m", f.downrange_m)?;
            d.set_item("crossrange_m", f.crossrange_m)?;
            d.set_item("up_m", f.up_m)?;
            d.set_item("north_m", f.north_m)?;
            d.set_item("east_m", f.east_m)?;
            d.set_item("local_up_m", f.local_up_m)?;
            d.set_item("latitude_error_rad", f.latitude_error_rad)?;
            d.set_item("longitude_error_rad", f.longitude_error_rad)?;
            d.set_item("height_error_m", f.height_error_m)?;
            d.set_item("latitude_deg", f.position.latitude_rad.to_degrees())?;
            d.set_item("longitude_deg", f.position.longitude_rad.to_degrees())?;
            d.set_item("height_m", f.position.height_m)?;
        }
        Ok(Self {
            columns,
            latitude: of(|g| g.latitude_rad)?,
            longitude: of(|g| g.longitude_rad)?,
            height: of(|g| g.height_m)?,
            final_errors: d.unbind(),
            errors,
        })
    }
}

#[pymethods]
impl PyEarthErrors {
    /// The column names of `errors_earth.csv`, in order.
    #[classattr]
    fn columns() -> Vec<&'static str> {
        EARTH_CSV_HEADER.to_vec()
    }

    #[getter]
    fn t(&self, py: Python<'_>) -> Py<PyAny> {
        self.columns[0].clone_ref(py)
    }
    #[getter]
    fn dx(&self, py: Python<'_>) -> Py<PyAny> {
        self.columns[1].clone_ref(py)
    }
    #[getter]
    fn dy(&self, py: Python<'_>) -> Py<PyAny> {
        self.columns[2].clone_ref(py)
    }
    #[getter]
    fn dz(&self, py: Python<'_>) -> Py<PyAny> {
        self.columns[3].clone_ref(py)
    }
    #[getter]
    fn dvx(&self, py: Python<'_>) -> Py<PyAny> {
        self.columns[4].clone_ref(py)
    }
    #[getter]
    fn dvy(&self, py: Python<'_>) -> Py<PyAny> {
        self.columns[5].clone_ref(py)
    }
    #[getter]
    fn dvz(&self, py: Python<'_>) -> Py<PyAny> {
        self.columns[6].clone_ref(py)
    }
    #[getter]
    fn dnorth(&self, py: Python<'_>) -> Py<PyAny> {
        self.columns[7].clone_ref(py)
    }
    #[getter]
    fn deast(&self, py: Python<'_>) -> Py<PyAny> {
        self.columns[8].clone_ref(py)
    }
    #[getter]
    fn dup(&self, py: Python<'_>) -> Py<PyAny> {
        self.columns[9].clone_ref(py)
    }

    /// Writes `errors_earth.csv` (the columns above) through a temporary file in the same folder.
    fn to_csv(&self, path: &Bound<'_, PyAny>) -> PyResult<()> {
        let path = path_arg(path, "path")?;
        atomic_file(&path, |tmp| self.errors.to_csv_file(tmp))
    }

    /// A `pandas.DataFrame` with the columns of `errors_earth.csv` (needs pandas).
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let rows = self.errors.len();
        data_frame(py, "EarthErrors", &EARTH_CSV_HEADER, rows, (0..rows).flat_map(|i| self.errors.row(i)).collect())
    }

    /// Number of output times T.
    fn __len__(&self) -> usize {
        self.errors.len()
    }
}

/// The errors of a geodetic (aircraft) flight in the local level (docs/METHOD.md section 9, "Errors
/// in the local level (aircraft)"), with the columns of `errors_ned.csv`: `t`, `dnorth_m, deast_m,
/// ddown_m` (the position error at the vehicle), `dvn_m_s, dve_m_s, dvd_m_s` (the velocity relative
/// to the Earth, each in the north-east-down of its own position), `droll_deg, dpitch_deg,
/// dheading_deg` (against the local level of each position, the heading error in (-180, 180]);
/// each (T,). What the SINS indicates minus the truth, to first order.
#[pyclass(name = "NedErrors", module = "sins._sins", frozen)]
pub struct PyNedErrors {
    errors: NedErrors,
    columns: Vec<Py<PyAny>>,
    /// Geodetic latitude of the nominal vehicle, rad, (T,).
    #[pyo3(get)]
    latitude: Py<PyAny>,
    /// Longitude of the nominal vehicle, rad, (T,).
    #[pyo3(get)]
    longitude: Py<PyAny>,
    /// Height of the nominal vehicle above the WGS84 ellipsoid, m, (T,).
    #[pyo3(get)]
    height: Py<PyAny>,
    /// The nominal vehicle's roll, pitch and heading, rad, (T, 3).
    #[pyo3(get)]
    attitude: Py<PyAny>,
}

impl PyNedErrors {
    fn new(py: Python<'_>, errors: NedErrors) -> PyResult<Self> {
        let columns = (0..NED_CSV_HEADER.len())
            .map(|c| {
                let values: Vec<f64> = (0..errors.len()).map(|i| errors.row(i)[c]).collect();
                readonly(vector(py, &values).into_any())
            })
            .collect::<PyResult<_>>()?;
        let of = |f: fn(&sins_core::flight::Geodetic) -> f64| -> PyResult<Py<PyAny>> {
            readonly(vector(py, &errors.position.iter().map(f).collect::<Vec<_>>()).into_any())
        };
        Ok(Self {
            columns,
            latitude: of(|g| g.latitude_rad)?,
            longitude: of(|g| g.longitude_rad)?,
            height: of(|g| g.height_m)?,
            attitude: readonly(vectors(py, &errors.euler_rad)?.into_any())?,
            errors,
        })
    }
}

#[pymethods]
impl PyNedErrors {
    /// The column names of `errors_ned.csv`, in order.
    #[classattr]
    fn columns() -> Vec<&'static str> {
        NED_CSV_HEADER.to_vec()
    }

    #[getter]
    fn t(&self, py: Python<'_>) -> Py<PyAny> {
        self.columns[0].clone_ref(py)
    }
    #[getter]
    fn dnorth_m(&self, py: Python<'_>) -> Py<PyAny> {
        self.columns[1].clone_ref(py)
    }
    #[getter]
    fn deast_m(&self, py: Python<'_>) -> Py<PyAny> {
        self.columns[2].clone_ref(py)
    }
    #[getter]
    fn ddown_m(&self, py: Python<'_>) -> Py<PyAny> {
        self.columns[3].clone_ref(py)
    }
    #[getter]
    fn dvn_m_s(&self, py: Python<'_>) -> Py<PyAny> {
        self.columns[4].clone_ref(py)
    }
    #[getter]
    fn dve_m_s(&self, py: Python<'_>) -> Py<PyAny> {
        self.columns[5].clone_ref(py)
    }
    #[getter]
    fn dvd_m_s(&self, py: Python<'_>) -> Py<PyAny> {
        self.columns[6].clone_ref(py)
    }
    #[getter]
    fn droll_deg(&self, py: Python<'_>) -> Py<PyAny> {
        self.columns[7].clone_ref(py)
    }
    #[getter]
    fn dpitch_deg(&self, py: Python<'_>) -> Py<PyAny> {
        self.columns[8].clone_ref(py)
    }
    #[getter]
    fn dheading_deg(&self, py: Python<'_>) -> Py<PyAny> {
        self.columns[9].clone_ref(py)
    }

    /// Writes `errors_ned.csv` (the columns above) through a temporary file in the same folder.
    fn to_csv(&self, path: &Bound<'_, PyAny>) -> PyResult<()> {
        let path = path_arg(path, "path")?;
        atomic_file(&path, |tmp| self.errors.to_csv_file(tmp))
    }

    /// A `pandas.DataFrame` with the columns of `errors_ned.csv` (needs pandas).
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let rows = self.errors.len();
        data_frame(py, "NedErrors", &NED_CSV_HEADER, rows, (0..rows).flat_map(|i| self.errors.row(i)).collect())
    }

    /// Number of output times T.
    fn __len__(&self) -> usize {
        self.errors.len()
    }
}

/// One run of `scenario` (a `Scenario`, or a dict as for `Scenario.from_dict`): the linear error
/// model (8) (`method="linear"`) or the exact error of two nonlinear navigation runs
/// (`method="nonlinear"`). The interpreter is released while it integrates; Ctrl-C stops it
/// within about 0.05 s (plus 1024 steps). Bad input raises
/// `SinsError` naming the field.
#[pyfunction]
#[pyo3(signature = (scenario, method = "linear"))]
pub(crate) fn run(py: Python<'_>, scenario: &Bound<'_, PyAny>, method: &str) -> PyResult<RunResult> {
    let method = Method::parse(method)?;
    let scenario = scenario_arg(scenario)?;
    let history = interruptible_run(py, move |cancel| {
        guarded(|| {
            let mut problem = scenario.to_problem()?;
            problem.cancel = Some(Arc::clone(cancel));
            method.run(&problem)
        })
    })??;
    crate::warn_all(py, &history.warnings)?;
    RunResult::new(py, history, method)
}

/// The article's published figures beside the same figures of `result`: a list of dicts with keys
/// `name`, `unit`, `article`, `computed`, `ratio` (computed / article).
#[pyfunction]
pub(crate) fn article_comparison<'py>(py: Python<'py>, result: &RunResult) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let Some(figures) = sins_core::article::compare(&result.history) else { return Ok(Vec::new()) };
    figures
        .iter()
        .map(|f| {
            let d = PyDict::new(py);
            d.set_item("name", f.published.name)?;
            d.set_item("unit", f.published.unit)?;
            d.set_item("article", f.published.value)?;
            d.set_item("computed", f.computed)?;
            d.set_item("ratio", f.ratio())?;
            Ok(d)
        })
        .collect()
}

/// The sensor truth a run uses on its step grid (`sins.imu`): ideal accelerometer and gyro
/// outputs, body axes, SI.
#[pyclass(name = "Imu", module = "sins._sins", frozen)]
pub struct PyImu {
    truth: sins_core::run::SensorTruth,
    increments: sins_core::run::SensorIncrements,
    /// The end of each RK4 step of the run (split at segment boundaries as the run's are), s, (K,).
    #[pyo3(get)]
    increment_t_s: Py<PyAny>,
    /// The velocity increment `int W dt` over each step, body axes, m/s, (K, 3).
    #[pyo3(get)]
    dv_m_s: Py<PyAny>,
    /// The angle increment `int omega dt` over each step, body axes, rad, (K, 3).
    #[pyo3(get)]
    dtheta_rad: Py<PyAny>,
    /// Times, s, (T,).
    #[pyo3(get)]
    t_s: Py<PyAny>,
    /// Apparent acceleration W, m/s^2, (T, 3).
    #[pyo3(get)]
    accel_m_s2: Py<PyAny>,
    /// Absolute angular rate omega, rad/s, (T, 3).
    #[pyo3(get)]
    rate_rad_s: Py<PyAny>,
    /// For a trajectory flight, what its samples do to the derived sensor truth (the dict of
    /// `Result.trajectory_fit`); None for other flights.
    #[pyo3(get)]
    trajectory_fit: Option<Py<PyDict>>,
    /// Warnings about the sensor truth (also issued as `SinsWarning`): trajectory samples whose
    /// scatter puts noise above `warning_ratio` of the flight's acceleration into W.
    #[pyo3(get)]
    warnings: Vec<String>,
    /// The body axes of the vectors: `"sins"` (X forward, Y up, Z right) or `"frd"` (forward,
    /// right, down).
    #[pyo3(get)]
    body: &'static str,
}

#[pymethods]
impl PyImu {
    /// Writes `imu.csv` (`t_s,ax_m_s2,ay_m_s2,az_m_s2,wx_rad_s,wy_rad_s,wz_rad_s`, the flight CSV
    /// format sins reads) through a temporary file in the same folder.
    fn to_csv(&self, path: &Bound<'_, PyAny>) -> PyResult<()> {
        let path = path_arg(path, "path")?;
        atomic_file(&path, |tmp| self.truth.to_csv_file(tmp))
    }

    /// Writes `imu_increments.csv` (`t_s,dvx_m_s,dvy_m_s,dvz_m_s,dthx_rad,dthy_rad,dthz_rad`, the
    /// increments over each step, stamped with its end) through a temporary file in the same folder.
    fn to_increments_csv(&self, path: &Bound<'_, PyAny>) -> PyResult<()> {
        let path = path_arg(path, "path")?;
        atomic_file(&path, |tmp| self.increments.to_csv_file(tmp))
    }

    /// Number of times T.
    fn __len__(&self) -> usize {
        self.truth.t_s.len()
    }
}

/// The body axes `sins.imu` writes its vectors in: sins's own, or forward-right-down.
fn body_arg(body: &str) -> PyResult<bool> {
    match body {
        "sins" => Ok(false),
        "frd" => Ok(true),
        other => Err(crate::sins_error(format!(
            "body = {other:?} is invalid: expected \"sins\" (X forward, Y up, Z right) or \"frd\" (forward, right, down)"
        ))),
    }
}

/// The sensor truth of `scenario` (a `Scenario`, or a dict as for `Scenario.from_dict`) at every
/// step time of its run; for a trajectory flight, the derived `W` and `omega`. `body="frd"` gives
/// the vectors in forward-right-down axes, `(x, y, z)_frd = (X, Z, -Y)` of sins's body axes.
#[pyfunction]
#[pyo3(signature = (scenario, *, body = "sins"))]
pub(crate) fn imu(py: Python<'_>, scenario: &Bound<'_, PyAny>, body: &str) -> PyResult<PyImu> {
    let frd = body_arg(body)?;
    let scenario = scenario_arg(scenario)?;
    let (truth, increments, fit) = py
        .detach(|| {
            scenario.to_problem().and_then(|p| Ok((p.sensor_truth()?, p.sensor_increments()?, p.trajectory_fit())))
        })
        .map_err(|e| crate::core_error(&e))?;
    let (truth, increments) = if frd { (truth.in_frd(), increments.in_frd()) } else { (truth, increments) };
    let warnings = fit.as_ref().map(sins_core::flight::TrajectoryFit::warnings).unwrap_or_default();
    crate::warn_all(py, &warnings)?;
    Ok(PyImu {
        trajectory_fit: fit.as_ref().map(|f| fit_dict(py, f)).transpose()?,
        warnings,
        increment_t_s: readonly(vector(py, &increments.t_s).into_any())?,
        dv_m_s: readonly(vectors(py, &increments.dv_m_s)?.into_any())?,
        dtheta_rad: readonly(vectors(py, &increments.dtheta_rad)?.into_any())?,
        increments,
        t_s: readonly(vector(py, &truth.t_s).into_any())?,
        accel_m_s2: readonly(vectors(py, &truth.accel_m_s2)?.into_any())?,
        rate_rad_s: readonly(vectors(py, &truth.rate_rad_s)?.into_any())?,
        truth,
        body: if frd { "frd" } else { "sins" },
    })
}
