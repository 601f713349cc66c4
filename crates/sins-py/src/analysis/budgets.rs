//! `sins.budget` and `sins.variance_budget` with their results `sins.Budget`, `sins.InfluenceTable`
//! and `sins.VarianceBudget`: what each error source contributes at one output time, to the errors
//! and to their variance.
use super::arrays::{components_array, frozen_vector, strings};
use crate::convert::{atomic_file, pandas, path_arg};
use crate::scenario::scenario_arg;
use crate::{guarded, interruptible_run, sins_error};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sins_core::analysis::{Budget, EarthRow, InfluenceTable, VarianceBudget};
use sins_core::run::{
    ArticleParameters, Components, Sensitivity, COMPONENTS, COMPONENT_UNITS, EARTH_COLUMNS, EARTH_CSV_HEADER,
};
use std::sync::Arc;

/// The index of a component name in `COMPONENTS`, or an error naming `component`.
fn component_index(component: &str) -> PyResult<usize> {
    COMPONENTS.iter().position(|c| *c == component).ok_or_else(|| {
        sins_error(format!("component = {component:?} is invalid: expected one of {}", COMPONENTS.join(", ")))
    })
}

/// Rows of the nine Earth-fixed errors as an owned, read-only `(N, 9)` array.
fn earth_rows(py: Python<'_>, rows: &[EarthRow]) -> PyResult<Py<PyAny>> {
    crate::convert::readonly(
        crate::convert::array2(py, rows.len(), EARTH_COLUMNS, rows.iter().flatten().copied().collect())?.into_any(),
    )
}

/// Writes an Earth-fixed CSV atomically, or refuses without a site.
fn earth_csv(
    has_site: bool,
    path: &std::path::Path,
    write: impl FnOnce(&std::path::Path) -> sins_core::Result<()>,
) -> PyResult<()> {
    if !has_site {
        return Err(sins_error("no Earth-fixed budget: the scenario has no [launch] site (or geodetic trajectory)"));
    }
    atomic_file(path, write)
}

// --------------------------------------------------------------------------------------------
// Budget and influence coefficients

/// Influence coefficients: the first-order change of every component per engineering unit of each
/// source (per m/s^2, ppm, arcmin; deg/h, ppm, arcmin; m, m/s, deg), about zero error.
#[pyclass(name = "InfluenceTable", module = "sins._sins", frozen)]
pub struct PyInfluenceTable {
    table: InfluenceTable,
    /// The output time used, s.
    #[pyo3(get)]
    t: f64,
    /// The 33 source names.
    #[pyo3(get)]
    sources: Vec<String>,
    /// The engineering unit of each source.
    #[pyo3(get)]
    units: Vec<String>,
    /// The 12 components (`dx` .. `phi_z`).
    #[pyo3(get)]
    components: Vec<String>,
    /// (33, 12): component change (m, m/s, rad) per unit of each source.
    #[pyo3(get)]
    coefficients: Py<PyAny>,
}

#[pymethods]
impl PyInfluenceTable {
    /// Writes `source,unit,dx,..,phi_z`, one row per source (atomically).
    fn to_csv(&self, path: &Bound<'_, PyAny>) -> PyResult<()> {
        atomic_file(&path_arg(path, "path")?, |tmp| self.table.to_csv_file(tmp))
    }

    /// A `pandas.DataFrame` indexed by source, with a `unit` column and one column per component.
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pd = pandas(py, "InfluenceTable")?;
        let kwargs = PyDict::new(py);
        kwargs.set_item("columns", &self.components)?;
        kwargs.set_item("index", index(py, &pd, &self.sources, "source")?)?;
        let frame = pd.getattr("DataFrame")?.call((self.coefficients.bind(py),), Some(&kwargs))?;
        frame.call_method1("insert", (0, "unit", &self.units))?;
        Ok(frame)
    }

    fn __repr__(&self) -> String {
        format!("InfluenceTable(t = {:?} s, {} sources)", self.t, self.sources.len())
    }
}

/// A `pandas.Index` of `names` called `name`.
fn index<'py>(py: Python<'py>, pd: &Bound<'py, PyModule>, names: &[String], name: &str) -> PyResult<Bound<'py, PyAny>> {
    let kwargs = PyDict::new(py);
    kwargs.set_item("name", name)?;
    pd.getattr("Index")?.call((names,), Some(&kwargs))
}

/// A `pandas.DataFrame` of one row of the 12 components per name, indexed by `source`: the table
/// of a budget (`owner` names the class in the message when pandas is missing).
fn source_frame<'py>(
    py: Python<'py>,
    owner: &str,
    names: &[String],
    rows: &[Components],
) -> PyResult<Bound<'py, PyAny>> {
    let pd = pandas(py, owner)?;
    let kwargs = PyDict::new(py);
    kwargs.set_item("columns", strings(&COMPONENTS))?;
    kwargs.set_item("index", index(py, &pd, names, "source")?)?;
    pd.getattr("DataFrame")?.call((components_array(py, rows)?.bind(py),), Some(&kwargs))
}

/// The error budget at one output time: the contribution of each of the 33 sources alone (the
/// linear model with only that source at its present value), their sum beside the total (every
/// source at once), the nine groups, and the influence coefficients. m, m/s, rad.
#[pyclass(name = "Budget", module = "sins._sins", frozen)]
pub struct PyBudget {
    budget: Budget,
    /// The output time used, s (the output row nearest to the one asked for).
    #[pyo3(get)]
    t: f64,
    /// Its output row.
    #[pyo3(get)]
    row: usize,
    /// The 33 sources, `accelerometer.bias.x` .. `initial.attitude.gamma`.
    #[pyo3(get)]
    sources: Vec<String>,
    /// The 12 components `dx, dy, dz, dvx, dvy, dvz, dpsi, dtheta, dgamma, phi_x, phi_y, phi_z`.
    #[pyo3(get)]
    components: Vec<String>,
    /// The unit of each component: m, m/s, rad.
    #[pyo3(get)]
    units: Vec<String>,
    /// The present value of each source, SI, (33,).
    #[pyo3(get)]
    present: Py<PyAny>,
    /// (33, 12): each source's contribution to each component.
    #[pyo3(get)]
    contributions: Py<PyAny>,
    /// (12,): the sum of the contributions.
    #[pyo3(get)]
    sum: Py<PyAny>,
    /// With a site: (33, 9), each source's contribution to the nine Earth-fixed errors of
    /// `earth_columns` (m, m/s); else None.
    #[pyo3(get)]
    earth: Option<Py<PyAny>>,
    /// With a site: (9,), the sum of `earth`; else None.
    #[pyo3(get)]
    earth_sum: Option<Py<PyAny>>,
    /// With a site: (9,), every source at once on the ground; else None.
    #[pyo3(get)]
    earth_total: Option<Py<PyAny>>,
    /// The nine Earth-fixed columns, those of `errors_earth.csv` after `t`.
    #[pyo3(get)]
    earth_columns: Vec<String>,
    /// (12,): every source at once (the linear run at that time).
    #[pyo3(get)]
    total: Py<PyAny>,
    /// The nine group names (`accelerometer.bias` .. `initial.attitude`).
    #[pyo3(get)]
    group_names: Vec<String>,
    /// (9, 12): each group alone, rows in the order of `group_names`.
    #[pyo3(get)]
    groups: Py<PyAny>,
    /// The influence coefficients at the same time.
    #[pyo3(get)]
    influence: Py<PyInfluenceTable>,
}

#[pymethods]
impl PyBudget {
    /// `(source, contribution)` to `component` (a name of `components`), largest magnitude first.
    fn ranked(&self, component: &str) -> PyResult<Vec<(String, f64)>> {
        let k = component_index(component)?;
        Ok(self.budget.ranked(k).into_iter().map(|(j, v)| (self.sources[j].clone(), v)).collect())
    }

    /// `(group, value)` for `component`, largest magnitude first.
    fn ranked_groups(&self, component: &str) -> PyResult<Vec<(String, f64)>> {
        let k = component_index(component)?;
        Ok(self.budget.ranked_groups(k).into_iter().map(|(g, v)| (g.to_owned(), v)).collect())
    }

    /// Writes the budget CSV: `source,dx,dy,dz,dvx,dvy,dvz,dpsi,dtheta,dgamma`, one row per source,
    /// then `sum` and `total` (m, m/s, rad).
    fn to_csv(&self, path: &Bound<'_, PyAny>) -> PyResult<()> {
        atomic_file(&path_arg(path, "path")?, |tmp| self.budget.to_csv_file(tmp))
    }

    /// Writes the group CSV: `group,dx,..,phi_z`, one row per group, then `total`.
    fn to_groups_csv(&self, path: &Bound<'_, PyAny>) -> PyResult<()> {
        atomic_file(&path_arg(path, "path")?, |tmp| self.budget.to_groups_csv_file(tmp))
    }

    /// Writes `budget_earth.csv`: `source,dx,..,dup`, each source's contribution on the ground,
    /// then `sum` and `total`; a `SinsError` without a site.
    fn to_earth_csv(&self, path: &Bound<'_, PyAny>) -> PyResult<()> {
        earth_csv(self.budget.earth.is_some(), &path_arg(path, "path")?, |tmp| {
            self.budget.to_earth_csv_file(tmp).map(|_| ())
        })
    }

    /// A `pandas.DataFrame` indexed by source (then `sum` and `total`), one column per component.
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let b = &self.budget;
        let rows: Vec<Components> = b.contributions.iter().copied().chain([b.sum, b.total]).collect();
        let mut names = self.sources.clone();
        names.extend(["sum".to_owned(), "total".to_owned()]);
        source_frame(py, "Budget", &names, &rows)
    }

    fn __repr__(&self) -> String {
        format!("Budget(t = {:?} s, {} sources)", self.t, self.sources.len())
    }
}

/// The error budget of `scenario` at `at_s` (the nearest output time; `None`: the end), with the
/// influence coefficients there: one sensitivity integration, the interpreter released.
#[pyfunction]
#[pyo3(signature = (scenario, at_s = None))]
pub(crate) fn budget(py: Python<'_>, scenario: &Bound<'_, PyAny>, at_s: Option<f64>) -> PyResult<PyBudget> {
    let scenario = scenario_arg(scenario)?;
    let (budget, influence) = interruptible_run(py, move |cancel| {
        guarded(|| {
            let mut problem = scenario.to_problem()?;
            problem.cancel = Some(Arc::clone(cancel));
            let s = Sensitivity::compute(&problem)?;
            let row = s.row_at(at_s)?;
            let x = ArticleParameters::from_problem(&problem);
            let budget = Budget::from_sensitivity(&s, &x, row).with_earth(problem.launch.as_ref(), &s);
            Ok((budget, InfluenceTable::from_sensitivity(&s, row, x.attitude)))
        })
    })??;
    let influence = PyInfluenceTable {
        t: influence.t_s,
        sources: strings(&influence.sources),
        units: strings(&influence.units),
        components: strings(&COMPONENTS),
        coefficients: components_array(py, &influence.coefficients)?,
        table: influence,
    };
    let group_rows: Vec<Components> = budget.groups.iter().map(|(_, c)| *c).collect();
    Ok(PyBudget {
        t: budget.t_s,
        row: budget.row,
        sources: strings(&budget.sources),
        components: strings(&COMPONENTS),
        units: strings(&COMPONENT_UNITS),
        present: frozen_vector(py, &budget.present_si)?,
        contributions: components_array(py, &budget.contributions)?,
        sum: frozen_vector(py, &budget.sum)?,
        total: frozen_vector(py, &budget.total)?,
        earth: budget.earth.as_ref().map(|e| earth_rows(py, &e.contributions)).transpose()?,
        earth_sum: budget.earth.as_ref().map(|e| frozen_vector(py, &e.sum)).transpose()?,
        earth_total: budget.earth.as_ref().map(|e| frozen_vector(py, &e.total)).transpose()?,
        earth_columns: strings(&EARTH_CSV_HEADER[1..]),
        group_names: budget.groups.iter().map(|(n, _)| (*n).to_owned()).collect(),
        groups: components_array(py, &group_rows)?,
        influence: Py::new(py, influence)?,
        budget,
    })
}

// --------------------------------------------------------------------------------------------
// Variance budget

/// The variance budget at one output time: the variance of each of the 12 components from every
/// independent source alone, the 33 random constants of `[uncertainty]` and the 18 noise processes
/// (`gyro.angle_random_walk.x` ..); the sources sum to the total. m^2, (m/s)^2, rad^2.
#[pyclass(name = "VarianceBudget", module = "sins._sins", frozen)]
pub struct PyVarianceBudget {
    budget: VarianceBudget,
    /// The output time used, s (the output row nearest to the one asked for).
    #[pyo3(get)]
    t: f64,
    /// The 51 sources: the 33 constants, then the 18 noise processes.
    #[pyo3(get)]
    sources: Vec<String>,
    /// The 12 components `dx .. phi_z`.
    #[pyo3(get)]
    components: Vec<String>,
    /// The unit of each component's variance: m^2, (m/s)^2, rad^2.
    #[pyo3(get)]
    units: Vec<String>,
    /// (S, 12): each source's variance of each component.
    #[pyo3(get)]
    variance: Py<PyAny>,
    /// (12,): the variance with every source at once (the sum of `variance`).
    #[pyo3(get)]
    total: Py<PyAny>,
    /// With a site: (S, 9), each source's variance of the nine Earth-fixed errors of
    /// `earth_columns` (m^2, (m/s)^2); else None.
    #[pyo3(get)]
    earth: Option<Py<PyAny>>,
    /// With a site: (9,), the Earth-fixed variance with every source at once; else None.
    #[pyo3(get)]
    earth_total: Option<Py<PyAny>>,
    /// The nine Earth-fixed columns, those of `errors_earth.csv` after `t`.
    #[pyo3(get)]
    earth_columns: Vec<String>,
    /// Where the total spread passes the linear model's validity at `t` (also issued as
    /// `SinsWarning`).
    #[pyo3(get)]
    warnings: Vec<String>,
}

#[pymethods]
impl PyVarianceBudget {
    /// `(source, share of the total variance)` of `component`, largest first (sources with a
    /// zero share left out).
    fn ranked(&self, component: &str) -> PyResult<Vec<(String, f64)>> {
        let k = component_index(component)?;
        let total = self.budget.total[k];
        let mut ranked: Vec<(String, f64)> = self
            .budget
            .sources
            .iter()
            .zip(&self.budget.variance)
            .filter(|(_, v)| v[k] > 0.0)
            .map(|(name, v)| (name.clone(), if total > 0.0 { v[k] / total } else { 0.0 }))
            .collect();
        ranked.sort_by(|a, b| b.1.total_cmp(&a.1));
        Ok(ranked)
    }

    /// Writes `variance_budget.csv`: `source,dx,..,phi_z`, one row per source, then `total`.
    fn to_csv(&self, path: &Bound<'_, PyAny>) -> PyResult<()> {
        atomic_file(&path_arg(path, "path")?, |tmp| self.budget.to_csv_file(tmp))
    }

    /// Writes `variance_budget_earth.csv`: `source,dx,..,dup`, one row per source, then `total`;
    /// a `SinsError` without a site.
    fn to_earth_csv(&self, path: &Bound<'_, PyAny>) -> PyResult<()> {
        earth_csv(self.budget.earth.is_some(), &path_arg(path, "path")?, |tmp| {
            self.budget.to_earth_csv_file(tmp).map(|_| ())
        })
    }

    /// A `pandas.DataFrame` indexed by source (then `total`), one column per component.
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let b = &self.budget;
        let rows: Vec<Components> = b.variance.iter().copied().chain([b.total]).collect();
        let mut names = self.sources.clone();
        names.push("total".to_owned());
        source_frame(py, "VarianceBudget", &names, &rows)
    }

    fn __repr__(&self) -> String {
        format!("VarianceBudget(t = {:?} s, {} sources)", self.t, self.sources.len())
    }
}

/// The variance budget of `scenario` (which needs an `[uncertainty]` section) at `at_s` (the
/// nearest output time; `None`: the end): every random constant and every noise process alone.
#[pyfunction]
#[pyo3(signature = (scenario, at_s = None))]
pub(crate) fn variance_budget(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    at_s: Option<f64>,
) -> PyResult<PyVarianceBudget> {
    let scenario = scenario_arg(scenario)?;
    let budget = interruptible_run(py, move |cancel| {
        guarded(|| {
            let mut inputs = scenario.inputs()?;
            inputs.problem.cancel = Some(Arc::clone(cancel));
            VarianceBudget::compute(&inputs, at_s)
        })
    })??;
    crate::warn_all(py, &budget.warnings)?;
    let units = COMPONENT_UNITS.iter().map(|u| if *u == "m/s" { "(m/s)^2".to_owned() } else { format!("{u}^2") });
    Ok(PyVarianceBudget {
        warnings: budget.warnings.clone(),
        t: budget.t_s,
        sources: budget.sources.clone(),
        components: strings(&COMPONENTS),
        units: units.collect(),
        variance: components_array(py, &budget.variance)?,
        total: frozen_vector(py, &budget.total)?,
        earth: budget.earth.as_ref().map(|e| earth_rows(py, &e.variance)).transpose()?,
        earth_total: budget.earth.as_ref().map(|e| frozen_vector(py, &e.total)).transpose()?,
        earth_columns: strings(&EARTH_CSV_HEADER[1..]),
        budget,
    })
}
