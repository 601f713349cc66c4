//! `sins.EarthStatistics`: the statistics of a launch-site (or geodetic) scenario on the ground,
//! `Statistics.earth`, with the columns of `errors_earth.csv`.
use super::arrays::{frozen_vector, strings};
use crate::convert::{array2, atomic_file, pandas, path_arg, readonly};
use numpy::ndarray::{ArrayD, IxDyn};
use numpy::IntoPyArray;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sins_core::analysis::{EarthCovariance, EarthMoments, EarthRow, EarthStatistics, NedStatistics};
use sins_core::run::{EARTH_COLUMNS, EARTH_CSV_HEADER, NED_CSV_HEADER};

/// The statistics in the Earth-fixed frame of the site, arrays (T, 9) over `columns` (m, m/s):
/// the covariance mapped, the Monte Carlos' own Earth-fixed errors, and the horizontal CEP50,
/// DRMS and CEP rate.
#[pyclass(name = "EarthStatistics", module = "sins._sins", frozen)]
pub struct PyEarthStatistics {
    statistics: EarthStatistics,
    /// The nine columns of `errors_earth.csv` after `t`.
    #[pyo3(get)]
    columns: Vec<String>,
    /// Output times, s, (T,).
    #[pyo3(get)]
    t: Py<PyAny>,
    /// 1-sigma, (T, 9).
    #[pyo3(get)]
    sigma: Py<PyAny>,
    /// The covariance, (T, 9, 9).
    #[pyo3(get)]
    covariance: Py<PyAny>,
    /// The linear model at the mean, (T, 9).
    #[pyo3(get)]
    mean: Py<PyAny>,
    /// The linear-model Monte Carlo's sample mean, (T, 9), or None.
    #[pyo3(get)]
    mc_mean: Option<Py<PyAny>>,
    /// Its sample standard deviation, (T, 9), or None.
    #[pyo3(get)]
    mc_sigma: Option<Py<PyAny>>,
    /// The exact-error Monte Carlo's sample mean, (T, 9), or None.
    #[pyo3(get)]
    nl_mean: Option<Py<PyAny>>,
    /// Its sample standard deviation, (T, 9), or None.
    #[pyo3(get)]
    nl_sigma: Option<Py<PyAny>>,
    /// The radius about the truth holding 50 % of the horizontal (north, east) Gaussian, m, (T,).
    #[pyo3(get)]
    cep50_m: Py<PyAny>,
    /// The root-mean-square horizontal error about the truth, m, (T,).
    #[pyo3(get)]
    drms_m: Py<PyAny>,
    /// The least-squares slope of CEP50 against elapsed time through the origin, nmi/h.
    #[pyo3(get)]
    cep_rate_nmi_h: f64,
}

fn rows_array(py: Python<'_>, rows: &[EarthRow]) -> PyResult<Py<PyAny>> {
    readonly(array2(py, rows.len(), EARTH_COLUMNS, rows.iter().flatten().copied().collect())?.into_any())
}

fn covariance_array(py: Python<'_>, rows: &[EarthCovariance]) -> PyResult<Py<PyAny>> {
    // Row-major (i, j) per time: nalgebra stores columns, so read each transposed.
    let flat: Vec<f64> = rows.iter().flat_map(|p| p.transpose().iter().copied().collect::<Vec<_>>()).collect();
    let array = ArrayD::from_shape_vec(IxDyn(&[rows.len(), EARTH_COLUMNS, EARTH_COLUMNS]), flat)
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    readonly(array.into_pyarray(py).into_any())
}

type Moments = (Option<Py<PyAny>>, Option<Py<PyAny>>);

fn moments(py: Python<'_>, m: Option<&EarthMoments>) -> PyResult<Moments> {
    let Some(m) = m else { return Ok((None, None)) };
    Ok((Some(rows_array(py, &m.mean)?), Some(rows_array(py, &m.sigma)?)))
}

impl PyEarthStatistics {
    pub(crate) fn new(py: Python<'_>, statistics: EarthStatistics) -> PyResult<Self> {
        let (mc_mean, mc_sigma) = moments(py, statistics.monte_carlo.as_ref())?;
        let (nl_mean, nl_sigma) = moments(py, statistics.nonlinear.as_ref())?;
        Ok(Self {
            columns: strings(&EARTH_CSV_HEADER[1..]),
            t: frozen_vector(py, &statistics.t_s)?,
            sigma: rows_array(py, &statistics.sigma)?,
            covariance: covariance_array(py, &statistics.covariance)?,
            mean: rows_array(py, &statistics.mean)?,
            mc_mean,
            mc_sigma,
            nl_mean,
            nl_sigma,
            cep50_m: frozen_vector(py, &statistics.cep50_m)?,
            drms_m: frozen_vector(py, &statistics.drms_m)?,
            cep_rate_nmi_h: statistics.cep_rate_nmi_h,
            statistics,
        })
    }
}

#[pymethods]
impl PyEarthStatistics {
    /// Writes `stats_earth.csv`: `t`, `sigma_*` of the nine, `cep50_m`, `drms_m`, `mean_*`, then
    /// `mc_mean_*`, `mc_sigma_*`, `nl_mean_*`, `nl_sigma_*` when present.
    fn to_csv(&self, path: &Bound<'_, PyAny>) -> PyResult<()> {
        atomic_file(&path_arg(path, "path")?, |tmp| self.statistics.to_csv_file(tmp))
    }

    /// A `pandas.DataFrame` with the columns of `to_csv`.
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pd = pandas(py, "EarthStatistics")?;
        let data = PyDict::new(py);
        data.set_item("t", self.t.bind(py))?;
        let add = |prefix: &str, array: &Py<PyAny>| -> PyResult<()> {
            for (k, name) in self.columns.iter().enumerate() {
                data.set_item(format!("{prefix}_{name}"), array.bind(py).get_item((py.Ellipsis(), k))?)?;
            }
            Ok(())
        };
        add("sigma", &self.sigma)?;
        data.set_item("cep50_m", self.cep50_m.bind(py))?;
        data.set_item("drms_m", self.drms_m.bind(py))?;
        add("mean", &self.mean)?;
        for (prefix, array) in [
            ("mc_mean", &self.mc_mean),
            ("mc_sigma", &self.mc_sigma),
            ("nl_mean", &self.nl_mean),
            ("nl_sigma", &self.nl_sigma),
        ] {
            if let Some(array) = array {
                add(prefix, array)?;
            }
        }
        pd.getattr("DataFrame")?.call1((data,))
    }

    /// Number of output times T.
    fn __len__(&self) -> usize {
        self.statistics.t_s.len()
    }

    fn __repr__(&self) -> String {
        let end = |v: &[f64]| v.last().map_or_else(|| "-".to_owned(), |x| sins_core::error::short(*x));
        format!(
            "EarthStatistics({} times, CEP50 at the end {} m, CEP rate {} nmi/h)",
            self.statistics.t_s.len(),
            end(&self.statistics.cep50_m),
            sins_core::error::short(self.cep_rate_nmi_h)
        )
    }
}

/// The statistics of a geodetic (aircraft) flight in the local level, arrays (T, 9) over
/// `columns` (m, m/s, rad; the columns of `errors_ned.csv`, whose angles are in deg): the covariance
/// mapped by the first-order map of the runs' local-level errors, and the Monte Carlos' own.
#[pyclass(name = "NedStatistics", module = "sins._sins", frozen)]
pub struct PyNedStatistics {
    /// The nine columns of `errors_ned.csv` after `t`; the three angles here in rad.
    #[pyo3(get)]
    columns: Vec<String>,
    /// Output times, s, (T,).
    #[pyo3(get)]
    t: Py<PyAny>,
    /// 1-sigma, (T, 9).
    #[pyo3(get)]
    sigma: Py<PyAny>,
    /// The covariance, (T, 9, 9).
    #[pyo3(get)]
    covariance: Py<PyAny>,
    /// The linear model at the mean, (T, 9).
    #[pyo3(get)]
    mean: Py<PyAny>,
    /// The linear-model Monte Carlo's sample mean, (T, 9), or None.
    #[pyo3(get)]
    mc_mean: Option<Py<PyAny>>,
    /// Its sample standard deviation, (T, 9), or None.
    #[pyo3(get)]
    mc_sigma: Option<Py<PyAny>>,
    /// The exact-error Monte Carlo's sample mean, (T, 9), or None.
    #[pyo3(get)]
    nl_mean: Option<Py<PyAny>>,
    /// Its sample standard deviation, (T, 9), or None.
    #[pyo3(get)]
    nl_sigma: Option<Py<PyAny>>,
    rows: usize,
}

fn pair(py: Python<'_>, m: Option<&(Vec<EarthRow>, Vec<EarthRow>)>) -> PyResult<Moments> {
    let Some((mean, sigma)) = m else { return Ok((None, None)) };
    Ok((Some(rows_array(py, mean)?), Some(rows_array(py, sigma)?)))
}

impl PyNedStatistics {
    pub(crate) fn new(py: Python<'_>, statistics: &NedStatistics) -> PyResult<Self> {
        let (mc_mean, mc_sigma) = pair(py, statistics.monte_carlo.as_ref())?;
        let (nl_mean, nl_sigma) = pair(py, statistics.nonlinear.as_ref())?;
        Ok(Self {
            columns: strings(&NED_CSV_HEADER[1..]),
            t: frozen_vector(py, &statistics.t_s)?,
            sigma: rows_array(py, &statistics.sigma)?,
            covariance: covariance_array(py, &statistics.covariance)?,
            mean: rows_array(py, &statistics.mean)?,
            mc_mean,
            mc_sigma,
            nl_mean,
            nl_sigma,
            rows: statistics.t_s.len(),
        })
    }
}

#[pymethods]
impl PyNedStatistics {
    /// Number of output times T.
    fn __len__(&self) -> usize {
        self.rows
    }

    fn __repr__(&self) -> String {
        format!("NedStatistics({} times)", self.rows)
    }
}
