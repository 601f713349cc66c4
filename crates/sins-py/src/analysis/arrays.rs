//! The conversions the analysis results share: name lists as `Vec<String>`, and rows of components
//! or values as owned, read-only numpy arrays.
use crate::convert::{array2, readonly, vector};
use pyo3::prelude::*;
use sins_core::run::{Components, COMPONENT_COUNT};

/// Owned copies of `names`.
pub(super) fn strings(names: &[&str]) -> Vec<String> {
    names.iter().map(|s| (*s).to_owned()).collect()
}

/// Rows of components as an owned, read-only `(N, 12)` array.
pub(super) fn components_array(py: Python<'_>, rows: &[Components]) -> PyResult<Py<PyAny>> {
    readonly(array2(py, rows.len(), COMPONENT_COUNT, rows.iter().flatten().copied().collect())?.into_any())
}

/// An owned, read-only `(N,)` array.
pub(super) fn frozen_vector(py: Python<'_>, values: &[f64]) -> PyResult<Py<PyAny>> {
    readonly(vector(py, values).into_any())
}
