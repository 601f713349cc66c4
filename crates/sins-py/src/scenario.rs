//! `sins.Scenario`: the scenario file (`sins_core::Scenario`) as a Python object, read from TOML, a
//! TOML string, JSON or a dict, and written back to each. Reading checks the structure (unknown
//! keys, types, array shapes); the values themselves are checked by `run` (and `validate`), which
//! name the field.
use crate::convert::{
    array2, atomic_file, from_toml, optional_path_arg, path_arg, rows3_of, rows4_of, str_arg, to_toml, type_name,
    vector, vector_of,
};
use crate::{core_error, sins_error};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use sins_core::{Scenario, SinsError, TriadErrors};
use std::path::{Path, PathBuf};

/// A whole scenario: flight, initial state and errors, sensor errors, step and duration.
#[pyclass(name = "Scenario", module = "sins._sins", eq)]
#[derive(Debug, Clone, PartialEq)]
pub struct PyScenario {
    pub(crate) inner: Scenario,
}

/// The inline flight arrays of `[flight]`, which may be numpy arrays.
const FLIGHT_ARRAYS: [&str; 6] = ["t_s", "accel_m_s2", "rate_rad_s", "position_m", "attitude_deg", "quaternion"];

/// The inline geodetic trajectory's arrays of `[flight]` (N,), which may be numpy arrays: the sins
/// name and pyins's (`t_s` is the first of [`FLIGHT_ARRAYS`]; pyins calls it `time`).
const GEODETIC_ARRAYS: [(&str, &str); 9] = [
    ("lat_deg", "lat"),
    ("lon_deg", "lon"),
    ("alt_m", "alt"),
    ("roll_deg", "roll"),
    ("pitch_deg", "pitch"),
    ("heading_deg", "heading"),
    ("vn_m_s", "VN"),
    ("ve_m_s", "VE"),
    ("vd_m_s", "VD"),
];

/// The geodetic arrays of a `[flight]` dict (by sins name or pyins's; both is an error), taken out
/// of it, and its `time` renamed `t_s`.
fn take_geodetic_arrays<'py>(flight: &Bound<'py, PyDict>) -> PyResult<Vec<(&'static str, Bound<'py, PyAny>)>> {
    let mut taken = Vec::new();
    for (name, pyins) in [("t_s", "time")].into_iter().chain(GEODETIC_ARRAYS) {
        let (own, theirs) = (flight.get_item(name)?, flight.get_item(pyins)?);
        if own.is_some() && theirs.is_some() {
            return Err(sins_error(format!("flight.{name}: give {name} or its pyins name {pyins}, not both")));
        }
        if let Some(value) = theirs {
            flight.del_item(pyins)?;
            flight.set_item(name, value)?;
        }
        if name != "t_s" {
            if let Some(value) = flight.get_item(name)?.filter(|v| !v.is_none()) {
                flight.del_item(name)?;
                taken.push((name, value));
            }
        }
    }
    Ok(taken)
}

/// A dict mirroring the TOML file. The arrays `flight.t_s` (N,), `flight.accel_m_s2` (N, 3) and
/// `flight.rate_rad_s` (N, 3), those of a trajectory, `flight.position_m` (N, 3),
/// `flight.attitude_deg` (N, 3) and `flight.quaternion` (N, 4), and those of a geodetic trajectory
/// (N,) by sins's names or pyins's ([`GEODETIC_ARRAYS`]), are read as numpy arrays (float64 in place, other numbers converted);
/// the rest goes through a TOML value tree into the core's deserialiser, with the key path in
/// errors.
pub(crate) fn scenario_from_dict(d: &Bound<'_, PyDict>, base_dir: Option<PathBuf>) -> PyResult<Scenario> {
    let d = d.copy()?;
    let mut arrays: [Option<Bound<'_, PyAny>>; 6] = Default::default();
    let mut geodetic = Vec::new();
    if let Some(flight) = d.get_item("flight")? {
        if let Ok(flight) = flight.cast::<PyDict>() {
            let flight = flight.copy()?;
            geodetic = take_geodetic_arrays(&flight)?;
            for (slot, key) in arrays.iter_mut().zip(FLIGHT_ARRAYS) {
                *slot = flight.get_item(key)?.filter(|v| !v.is_none());
                if slot.is_some() {
                    flight.del_item(key)?;
                }
            }
            d.set_item("flight", flight)?;
        }
    }
    let value = to_toml(d.as_any(), "")?.unwrap_or_else(|| toml::Value::Table(toml::Table::new()));
    let mut scenario: Scenario = serde_path_to_error::deserialize(value).map_err(|e| {
        // The path of serde_path_to_error (with list indices), and toml's bare message.
        let path = e.path().to_string();
        let inner = e.into_inner();
        // In the user's words, as a TOML file's errors are (`expected a number`, not `f64`).
        let said = sins_core::error::in_user_words(inner.message());
        let message = if path == "." { said } else { format!("{path}: {said}") };
        core_error(&SinsError::Parse { message })
    })?;
    let [t, accel, rate, position, attitude, quaternion] = arrays;
    if let Some(t) = t {
        scenario.flight.t_s = Some(vector_of(&t, "flight.t_s")?);
    }
    if let Some(accel) = accel {
        scenario.flight.accel_m_s2 = Some(rows3_of(&accel, "flight.accel_m_s2")?);
    }
    if let Some(rate) = rate {
        scenario.flight.rate_rad_s = Some(rows3_of(&rate, "flight.rate_rad_s")?);
    }
    if let Some(position) = position {
        scenario.flight.position_m = Some(rows3_of(&position, "flight.position_m")?);
    }
    if let Some(attitude) = attitude {
        scenario.flight.attitude_deg = Some(rows3_of(&attitude, "flight.attitude_deg")?);
    }
    if let Some(quaternion) = quaternion {
        scenario.flight.quaternion = Some(rows4_of(&quaternion, "flight.quaternion")?);
    }
    for (name, value) in geodetic {
        let values = Some(vector_of(&value, &format!("flight.{name}"))?);
        let f = &mut scenario.flight;
        let slot = match name {
            "lat_deg" => &mut f.lat_deg,
            "lon_deg" => &mut f.lon_deg,
            "alt_m" => &mut f.alt_m,
            "roll_deg" => &mut f.roll_deg,
            "pitch_deg" => &mut f.pitch_deg,
            "heading_deg" => &mut f.heading_deg,
            "vn_m_s" => &mut f.vn_m_s,
            "ve_m_s" => &mut f.ve_m_s,
            _ => &mut f.vd_m_s,
        };
        *slot = values;
    }
    scenario.base_dir = base_dir;
    Ok(scenario)
}

/// A `scenario` argument: a `Scenario`, or a dict taken as by `Scenario.from_dict`; any other type
/// is a `TypeError`.
pub(crate) fn scenario_arg(obj: &Bound<'_, PyAny>) -> PyResult<Scenario> {
    if let Ok(s) = obj.cast::<PyScenario>() {
        Ok(s.try_borrow()?.inner.clone())
    } else if let Ok(d) = obj.cast::<PyDict>() {
        scenario_from_dict(d, None)
    } else {
        Err(PyTypeError::new_err(format!(
            "scenario must be a sins.Scenario or a dict, not {} (a file: sins.Scenario.from_toml(path))",
            type_name(obj)
        )))
    }
}

/// The scenario's CSV path as it should be written into a file at `target`: unchanged unless it is
/// relative to a folder other than the target's, then absolute, so that the written file still
/// finds it.
fn csv_path_for(csv: Option<&PathBuf>, scenario: &Scenario, target: &Path) -> std::io::Result<Option<PathBuf>> {
    let (Some(csv), Some(dir)) = (csv, &scenario.base_dir) else { return Ok(None) };
    if csv.is_absolute() {
        return Ok(None);
    }
    let target_dir = std::path::absolute(target.parent().unwrap_or_else(|| Path::new("")))?;
    let dir = std::path::absolute(dir)?;
    Ok((target_dir != dir).then(|| dir.join(csv)))
}

/// A number set on a `Scenario` attribute (a float, an int, anything with `__float__`): another
/// type is a `TypeError`, an int too large for a float a `SinsError`, both naming the attribute.
fn number_arg(value: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    value.extract::<f64>().map_err(|_| {
        let shown = value.repr().map_or_else(|_| "?".to_owned(), |r| r.to_string());
        if value.is_instance_of::<pyo3::types::PyInt>() {
            sins_error(format!("{name} = {shown} is invalid: too large for a float"))
        } else {
            PyTypeError::new_err(format!("{name} must be a number, not {} ({shown})", type_name(value)))
        }
    })
}

#[pymethods]
impl PyScenario {
    /// Reads a TOML file (a `.json` file as JSON); a relative CSV path in it is taken from the
    /// file's folder.
    #[staticmethod]
    fn from_toml(path: &Bound<'_, PyAny>) -> PyResult<Self> {
        let path = path_arg(path, "path")?;
        Ok(Self { inner: Scenario::from_file(&path).map_err(|e| core_error(&e))? })
    }

    /// Parses TOML text; a relative CSV path is taken from `base_dir` (default: the working folder).
    #[staticmethod]
    #[pyo3(signature = (text, base_dir = None))]
    fn from_toml_str(text: &Bound<'_, PyAny>, base_dir: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let text = str_arg(text, "text")?;
        let base_dir = optional_path_arg(base_dir, "base_dir")?;
        let mut inner = Scenario::from_toml_str(&text).map_err(|e| core_error(&e))?;
        inner.base_dir = base_dir;
        Ok(Self { inner })
    }

    /// Parses JSON text (the form of `to_json`).
    #[staticmethod]
    #[pyo3(signature = (text, base_dir = None))]
    fn from_json(text: &Bound<'_, PyAny>, base_dir: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let text = str_arg(text, "text")?;
        let base_dir = optional_path_arg(base_dir, "base_dir")?;
        let mut inner = Scenario::from_json_str(&text).map_err(|e| core_error(&e))?;
        inner.base_dir = base_dir;
        Ok(Self { inner })
    }

    /// From a dict with the keys of the TOML file. `flight` may hold numpy arrays `t_s` (N,),
    /// `accel_m_s2` (N, 3), `rate_rad_s` (N, 3), or `segment` (a list of dicts), or `csv` (a path,
    /// relative to `base_dir`); or a trajectory: `t_s` (N,), `position_m` (N, 3) and `attitude_deg`
    /// (N, 3) or `quaternion` (N, 4), optionally `velocity_m_s` (3,), or `trajectory_csv` (a path);
    /// or a geodetic trajectory: `t_s`, `lat_deg`, `lon_deg`, `alt_m`, `roll_deg`, `pitch_deg`,
    /// `heading_deg`, optionally `vn_m_s`, `ve_m_s`, `vd_m_s`, each (N,), or the same under pyins's
    /// names (`time`, `lat`, `lon`, `alt`, `roll`, `pitch`, `heading`, `VN`, `VE`, `VD`). Unknown keys are errors; `None` means "not given".
    #[staticmethod]
    #[pyo3(signature = (d, base_dir = None))]
    fn from_dict(d: &Bound<'_, PyAny>, base_dir: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let d = d.cast::<PyDict>().map_err(|_| {
            PyTypeError::new_err(format!("d must be a dict with the keys of the TOML file, not {}", type_name(d)))
        })?;
        let base_dir = optional_path_arg(base_dir, "base_dir")?;
        Ok(Self { inner: scenario_from_dict(d, base_dir)? })
    }

    /// The dict form (the keys of the TOML file); inline flight arrays as numpy arrays.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let mut rest = self.inner.clone();
        let t = rest.flight.t_s.take();
        let accel = rest.flight.accel_m_s2.take();
        let rate = rest.flight.rate_rad_s.take();
        let position = rest.flight.position_m.take();
        let attitude = rest.flight.attitude_deg.take();
        let quaternion = rest.flight.quaternion.take();
        let f = &mut rest.flight;
        let geodetic = [
            ("lat_deg", f.lat_deg.take()),
            ("lon_deg", f.lon_deg.take()),
            ("alt_m", f.alt_m.take()),
            ("roll_deg", f.roll_deg.take()),
            ("pitch_deg", f.pitch_deg.take()),
            ("heading_deg", f.heading_deg.take()),
            ("vn_m_s", f.vn_m_s.take()),
            ("ve_m_s", f.ve_m_s.take()),
            ("vd_m_s", f.vd_m_s.take()),
        ];
        let value = toml::Value::try_from(&rest).map_err(|e| sins_error(format!("scenario cannot be written: {e}")))?;
        let d = from_toml(py, &value)?.cast_into::<PyDict>()?;
        let flight = match d.get_item("flight")? {
            Some(f) => f.cast_into::<PyDict>()?,
            None => PyDict::new(py),
        };
        if let Some(t) = t {
            flight.set_item("t_s", vector(py, &t))?;
        }
        for (key, rows) in
            [("accel_m_s2", accel), ("rate_rad_s", rate), ("position_m", position), ("attitude_deg", attitude)]
        {
            if let Some(rows) = rows {
                flight.set_item(key, array2(py, rows.len(), 3, rows.iter().flatten().copied().collect())?)?;
            }
        }
        if let Some(rows) = quaternion {
            flight.set_item("quaternion", array2(py, rows.len(), 4, rows.iter().flatten().copied().collect())?)?;
        }
        for (key, values) in geodetic {
            if let Some(values) = values {
                flight.set_item(key, vector(py, &values))?;
            }
        }
        d.set_item("flight", flight)?;
        Ok(d)
    }

    /// The scenario as TOML text; with `path`, also written there (a relative CSV path is kept
    /// valid from the new file's folder).
    #[pyo3(signature = (path = None))]
    fn to_toml(&self, path: Option<&Bound<'_, PyAny>>) -> PyResult<String> {
        let Some(path) = optional_path_arg(path, "path")? else {
            return self.inner.to_toml_string().map_err(|e| core_error(&e));
        };
        let io =
            |e: std::io::Error| core_error(&SinsError::Io { path: path.display().to_string(), reason: e.to_string() });
        let mut written = self.inner.clone();
        if let Some(csv) = csv_path_for(self.inner.flight.csv.as_ref(), &self.inner, &path).map_err(io)? {
            written.flight.csv = Some(csv);
        }
        if let Some(csv) = csv_path_for(self.inner.flight.trajectory_csv.as_ref(), &self.inner, &path).map_err(io)? {
            written.flight.trajectory_csv = Some(csv);
        }
        let text = written.to_toml_string().map_err(|e| core_error(&e))?;
        atomic_file(&path, |tmp| {
            std::fs::write(tmp, &text)
                .map_err(|e| SinsError::Io { path: tmp.display().to_string(), reason: e.to_string() })
        })?;
        Ok(text)
    }

    /// The scenario as JSON text (NaN and infinity, which JSON lacks, become null).
    fn to_json(&self) -> PyResult<String> {
        self.inner.to_json_string().map_err(|e| core_error(&e))
    }

    /// Checks everything a run checks (loads the CSV), raising `SinsError` naming the field.
    fn validate(&self) -> PyResult<()> {
        self.inner.to_problem().map(|_| ()).map_err(|e| core_error(&e))
    }

    /// True when the scenario has a site on the Earth (a `[launch]` section, or a geodetic
    /// trajectory, whose first sample is the site): its runs and statistics are then also given
    /// on the ground. Loads the flight as `validate` does.
    #[getter]
    fn has_site(&self) -> PyResult<bool> {
        self.inner.to_problem().map(|p| p.launch.is_some()).map_err(|e| core_error(&e))
    }

    /// True when the flight is a geodetic (aircraft) trajectory: its runs and statistics are then
    /// also given in the local level (north-east-down, roll, pitch, heading). Loads the flight.
    #[getter]
    fn is_geodetic(&self) -> PyResult<bool> {
        self.inner.to_problem().map(|p| p.geodetic_flight).map_err(|e| core_error(&e))
    }

    /// The sensor errors as one `run_batch` row: 24 SI numbers in the order of `PARAMETER_NAMES`.
    fn sensor_parameters<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        let (a, g) = (&self.inner.accelerometer, &self.inner.gyro);
        let accelerometer = TriadErrors::accelerometer(a.bias_m_s2, a.scale, a.nonorthogonality_arcmin).to_array();
        let gyro = TriadErrors::gyro(g.bias_deg_h, g.scale, g.nonorthogonality_arcmin).to_array();
        vector(py, &[accelerometer, gyro].concat())
    }

    /// Simulated time from the flight's first sample, s.
    #[getter]
    fn duration_s(&self) -> f64 {
        self.inner.duration_s
    }

    #[setter]
    fn set_duration_s(&mut self, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner.duration_s = number_arg(value, "duration_s")?;
        Ok(())
    }

    /// RK4 step, s.
    #[getter]
    fn step_s(&self) -> f64 {
        self.inner.step_s
    }

    #[setter]
    fn set_step_s(&mut self, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner.step_s = number_arg(value, "step_s")?;
        Ok(())
    }

    /// Keep every n-th step in the output (the first and last times are always kept).
    #[getter]
    fn output_every(&self) -> usize {
        self.inner.output_every
    }

    #[setter]
    fn set_output_every(&mut self, value: &Bound<'_, PyAny>) -> PyResult<()> {
        // Any integer, too large or not: an OverflowError for 2**64 would name nothing. Not an
        // integer at all (2.5, "3", None) is a TypeError.
        let shown = value.repr().map_or_else(|_| "?".to_owned(), |r| r.to_string());
        let refuse = || sins_error(format!("output_every = {shown} is invalid: must be an integer >= 1"));
        let n = value.extract::<i128>().map_err(|_| {
            if value.is_instance_of::<pyo3::types::PyInt>() {
                refuse()
            } else {
                PyTypeError::new_err(format!("output_every must be an integer, not {} ({shown})", type_name(value)))
            }
        })?;
        self.inner.output_every = usize::try_from(n).ok().filter(|n| *n >= 1).ok_or_else(refuse)?;
        Ok(())
    }

    /// The folder a relative `flight.csv` path is taken from (None: the working folder).
    #[getter]
    fn base_dir(&self) -> Option<String> {
        self.inner.base_dir.as_ref().map(|p| p.display().to_string())
    }

    fn __repr__(&self) -> String {
        let f = &self.inner.flight;
        let flight = if let Some(csv) = &f.csv {
            format!("csv {:?}", csv.display().to_string())
        } else if let Some(segments) = &f.segment {
            format!("{} segment(s)", segments.len())
        } else {
            format!("{} sample(s)", f.t_s.as_ref().map_or(0, Vec::len))
        };
        format!(
            "Scenario(duration_s={:?}, step_s={:?}, output_every={}, flight={flight})",
            self.inner.duration_s, self.inner.step_s, self.inner.output_every
        )
    }

    /// Pickling (and `copy.deepcopy`) through the TOML text.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let text = self.inner.to_toml_string().map_err(|e| core_error(&e))?;
        let rebuild = py.get_type::<Self>().getattr("from_toml_str")?;
        let args = (text, self.inner.base_dir.clone()).into_pyobject(py)?;
        PyTuple::new(py, [rebuild, args.into_any()])
    }
}
