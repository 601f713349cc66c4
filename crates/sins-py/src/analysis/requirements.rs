//! `sins.check` and its result `sins.Verdict`: a scenario against a requirements file (a path, TOML
//! text or a dict), with the allocation of its error groups.
use crate::convert::{path_arg, to_toml, type_name};
use crate::scenario::scenario_arg;
use crate::{core_error, guarded, sins_error};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};
use sins_core::analysis::{Allocation, AllocationStatus, At, Basis, Requirements, Verdict};
use std::path::PathBuf;

/// The verdict on a requirements file: one result per requirement with its margin, and the
/// allocation (the largest multiple of each error group's present size meeting every requirement).
#[pyclass(name = "Verdict", module = "sins._sins", frozen)]
pub struct PyVerdict {
    verdict: Verdict,
    /// True when every requirement is met.
    #[pyo3(get)]
    all_met: bool,
    /// One dict per requirement: `name`, `quantity`, `at`, `basis`, `unit`, `achieved`, `limit`,
    /// `margin` (limit - achieved), `ratio` (achieved / limit), `met`, `t_s` (s); `label` and `t`
    /// are the older names of `name` and `t_s`, with the same values.
    #[pyo3(get)]
    results: Py<PyAny>,
    /// One dict per sized error group: `group`, `status` (`limited`, `unbounded`, `infeasible`),
    /// `multiple`, `binding` (the name of the requirement that fails first above it, or None) and
    /// `binding_index` (its 0-based index in `results`, or None).
    #[pyo3(get)]
    allocation: Py<PyAny>,
    /// The one multiple for every group at once (a dict as in `allocation`, group `uniform`).
    #[pyo3(get)]
    uniform: Py<PyAny>,
    /// Where the spread of a `3sigma` requirement passes the linear model's validity (also issued
    /// as `SinsWarning`).
    #[pyo3(get)]
    warnings: Vec<String>,
}

fn allocation_dict<'py>(py: Python<'py>, a: &Allocation, verdict: &Verdict) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("group", &a.group)?;
    d.set_item(
        "status",
        match a.status {
            AllocationStatus::Limited => "limited",
            AllocationStatus::Unbounded => "unbounded",
            AllocationStatus::Infeasible => "infeasible",
        },
    )?;
    d.set_item("multiple", a.multiple)?;
    let binding = a.binding.filter(|i| *i < verdict.results.len());
    d.set_item("binding", binding.map(|i| verdict.results[i].name.clone()))?;
    d.set_item("binding_index", binding)?;
    Ok(d)
}

#[pymethods]
impl PyVerdict {
    /// The verdict as JSON (the content of `check.json`).
    fn to_json(&self) -> PyResult<String> {
        self.verdict.to_json_string().map_err(|e| core_error(&e))
    }

    /// The printed table: one line per requirement, then the allocation.
    fn __str__(&self) -> String {
        self.verdict.to_string()
    }

    fn __repr__(&self) -> String {
        let met = self.verdict.results.iter().filter(|r| r.met).count();
        format!("Verdict({met} of {} requirements met)", self.verdict.results.len())
    }
}

/// A requirements argument: a path (an `os.PathLike`, or a `str` without a newline), TOML text (a
/// `str` with a newline), or a dict `{"requirement": [...]}`; another type is a `TypeError`. Errors
/// name the key (`requirement[1].quantity`). Only the newline decides, never the characters of a
/// path (`/tmp/a=b/req.toml` is a path): a TOML file always has one, a path never does.
fn requirements_arg(obj: &Bound<'_, PyAny>) -> PyResult<Requirements> {
    let (value, origin) = if obj.cast::<PyDict>().is_ok() {
        (to_toml(obj, "")?.unwrap_or_else(|| toml::Value::Table(toml::Table::new())), String::new())
    } else {
        let (text, origin) = match obj.cast::<PyString>() {
            Ok(s) => {
                let s = crate::convert::text_of(s, "requirements")?;
                if s.contains('\n') {
                    (s, String::new())
                } else {
                    read_requirements_file(&PathBuf::from(s), true)?
                }
            }
            Err(_) if obj.hasattr("__fspath__")? => read_requirements_file(&path_arg(obj, "requirements")?, false)?,
            Err(_) => {
                return Err(PyTypeError::new_err(format!(
                    "requirements must be a path (str or os.PathLike), TOML text (a str with a newline) or a dict, \
                     not {}",
                    type_name(obj)
                )))
            }
        };
        let table: toml::Table =
            text.parse().map_err(|e: toml::de::Error| sins_error(format!("requirements{origin}: {e}")))?;
        (toml::Value::Table(table), origin)
    };
    let requirements: Requirements = serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        if path == "." {
            sins_error(format!("requirements{origin}: {}", sins_core::error::in_user_words(inner.message())))
        } else {
            sins_error(format!("requirements{origin}: {path}: {}", sins_core::error::in_user_words(inner.message())))
        }
    })?;
    requirements.validate().map_err(|e| sins_error(format!("requirements{origin}: {e}")))?;
    Ok(requirements)
}

/// A requirements file's text and ` PATH` for messages. For a `str` that looks like TOML text
/// (`from_str` and holding `=`) the message of a missing file says how text is told from a path.
fn read_requirements_file(path: &std::path::Path, from_str: bool) -> PyResult<(String, String)> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        let mut reason = e.to_string();
        if from_str && e.kind() == std::io::ErrorKind::NotFound && path.to_string_lossy().contains('=') {
            reason.push_str(" (a str without a newline is a path; TOML text needs a newline)");
        }
        sins_error(format!("requirements: {}: {reason}", path.display()))
    })?;
    Ok((text, format!(" {}", path.display())))
}

/// The verdict on `requirements` for `scenario`: its present errors, and for `3sigma`
/// requirements its `[uncertainty]`, on the linear model (8); with the allocation. `requirements`
/// is a path (an `os.PathLike`, or a `str` without a newline), TOML text (a `str` with a newline)
/// or a dict `{"requirement": [...]}`.
#[pyfunction]
pub(crate) fn check(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    requirements: &Bound<'_, PyAny>,
) -> PyResult<PyVerdict> {
    let scenario = scenario_arg(scenario)?;
    let requirements = requirements_arg(requirements)?;
    let verdict = py.detach(move || guarded(|| sins_core::analysis::check(&scenario.inputs()?, &requirements)))?;
    crate::warn_all(py, &verdict.warnings)?;
    let results = PyList::empty(py);
    for r in &verdict.results {
        let d = PyDict::new(py);
        d.set_item("name", &r.name)?;
        d.set_item("label", &r.name)?;
        d.set_item("quantity", r.requirement.quantity.name())?;
        d.set_item("at", if r.requirement.at == At::End { "end" } else { "max" })?;
        d.set_item("basis", if r.requirement.basis == Basis::Value { "value" } else { "3sigma" })?;
        d.set_item("unit", r.unit)?;
        d.set_item("achieved", r.achieved)?;
        d.set_item("limit", r.requirement.limit)?;
        d.set_item("margin", r.margin)?;
        d.set_item("ratio", r.ratio)?;
        d.set_item("met", r.met)?;
        d.set_item("t_s", r.t_s)?;
        d.set_item("t", r.t_s)?;
        results.append(d)?;
    }
    let allocation = PyList::empty(py);
    for a in &verdict.allocation {
        allocation.append(allocation_dict(py, a, &verdict)?)?;
    }
    Ok(PyVerdict {
        all_met: verdict.all_met(),
        results: results.into_any().unbind(),
        allocation: allocation.into_any().unbind(),
        uniform: allocation_dict(py, &verdict.uniform, &verdict)?.into_any().unbind(),
        warnings: verdict.warnings.clone(),
        verdict,
    })
}
