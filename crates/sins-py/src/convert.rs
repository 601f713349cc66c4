//! Conversions between Python values and the core's types.
//!
//! A scenario dict goes through a TOML value tree, not JSON: TOML carries NaN and infinity, so a
//! `step_s = nan` reaches the core, whose validation names the field, instead of failing in a JSON
//! encoder that names nothing. Keys are tracked on the way in (`flight.segment[2].duration_s`).
//! Numpy arrays are read in place when they are float64 and converted once otherwise.
use crate::sins_error;
use nalgebra::Vector3;
use numpy::ndarray::{Array1, Array2};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyException, PyMemoryError, PyRuntimeError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use std::path::PathBuf;
use toml::Value;

/// `parent.key`, or `key` at the top.
fn child(parent: &str, key: &str) -> String {
    if parent.is_empty() {
        key.to_owned()
    } else {
        format!("{parent}.{key}")
    }
}

/// Deepest nesting of dicts and lists accepted in a scenario dict (a scenario is about 4 deep); a
/// deeper one, or one that contains itself, is refused instead of overflowing the stack.
pub(crate) const MAX_DEPTH: usize = 32;

/// A Python value as a TOML value; `None` (also inside a dict) means "not given". `path` names the
/// value in errors.
pub(crate) fn to_toml(obj: &Bound<'_, PyAny>, path: &str) -> PyResult<Option<Value>> {
    to_toml_at(obj, path, 0)
}

/// A `str` as a Rust string, or a `SinsError` naming `name` when it holds a lone surrogate
/// (`'\ud800'`), which Python allows and UTF-8 cannot hold.
pub(crate) fn text_of(s: &Bound<'_, PyString>, name: &str) -> PyResult<String> {
    s.to_cow().map(std::borrow::Cow::into_owned).map_err(|_| {
        sins_error(format!("{name}: the string is not valid Unicode (it holds a lone surrogate such as '\\ud800')"))
    })
}

/// A `str` argument (`text`), refused with `SinsError` naming it when it is not valid Unicode; any
/// other type is a `TypeError`.
pub(crate) fn str_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<String> {
    let s = obj.cast::<PyString>().map_err(|_| {
        let kind = obj.get_type().name().map_or_else(|_| "?".to_owned(), |n| n.to_string());
        PyTypeError::new_err(format!("{name} must be a str, not {kind}"))
    })?;
    text_of(s, name)
}

/// The path of an `os.PathLike` whose `__fspath__` gives a `str`, or a `SinsError` naming `name`
/// (for `bytes`, which a scenario file could not hold either, for a lone surrogate, for a failing
/// `__fspath__`).
pub(crate) fn fs_path(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<PathBuf> {
    let refuse = |what: String| sins_error(format!("{name}: {what}"));
    let path = obj
        .py()
        .import("os")?
        .call_method1("fspath", (obj,))
        .map_err(|e| refuse(format!("the path-like cannot be read as a path: {e}")))?;
    let Ok(text) = path.cast::<PyString>() else {
        let kind = path.get_type().name().map_or_else(|_| "?".to_owned(), |n| n.to_string());
        return Err(refuse(format!(
            "the path-like gives a {kind} path ({}); give a str path (os.fsdecode it)",
            path.repr().map_or_else(|_| "?".to_owned(), |r| r.to_string())
        )));
    };
    Ok(PathBuf::from(text_of(text, name)?))
}

fn to_toml_at(obj: &Bound<'_, PyAny>, path: &str, depth: usize) -> PyResult<Option<Value>> {
    if obj.is_none() {
        return Ok(None);
    }
    let nested = || {
        if depth >= MAX_DEPTH {
            Err(sins_error(format!("{}: nested deeper than {MAX_DEPTH} levels", display(path))))
        } else {
            Ok(())
        }
    };
    let value = if let Ok(b) = obj.cast::<PyBool>() {
        Value::Boolean(b.is_true())
    } else if obj.is_instance_of::<PyInt>() {
        Value::Integer(obj.extract::<i64>().map_err(|_| sins_error(format!("{path}: integer {obj} is out of range")))?)
    } else if let Ok(f) = obj.cast::<PyFloat>() {
        Value::Float(f.value())
    } else if let Ok(s) = obj.cast::<PyString>() {
        Value::String(text_of(s, display(path))?)
    } else if let Ok(d) = obj.cast::<PyDict>() {
        nested()?;
        let mut table = toml::Table::new();
        for (key, item) in d.iter() {
            let key: String = match key.cast::<PyString>() {
                Ok(k) => text_of(k, &format!("{}: key {}", display(path), k.repr()?))?,
                Err(_) => return Err(sins_error(format!("{}: keys must be strings, found {key:?}", display(path)))),
            };
            if let Some(v) = to_toml_at(&item, &child(path, &key), depth + 1)? {
                table.insert(key, v);
            }
        }
        Value::Table(table)
    } else if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        nested()?;
        let mut items = Vec::new();
        for (i, item) in obj.try_iter()?.enumerate() {
            let name = format!("{path}[{i}]");
            items.push(to_toml_at(&item?, &name, depth + 1)?.ok_or_else(|| sins_error(format!("{name} is None")))?);
        }
        Value::Array(items)
    } else if is_numpy(obj)? {
        // Arrays and numpy scalars (np.int64, np.float32, ...) as Python lists and numbers.
        return to_toml_at(&obj.call_method0("tolist")?, path, depth);
    } else if obj.hasattr("__fspath__")? {
        Value::String(fs_path(obj, display(path))?.to_string_lossy().into_owned())
    } else {
        return Err(sins_error(format!(
            "{}: a value of type {} cannot be used; expected a number, a string, a list or a dict",
            display(path),
            obj.get_type().name()?
        )));
    };
    Ok(Some(value))
}

fn display(path: &str) -> &str {
    if path.is_empty() {
        "scenario"
    } else {
        path
    }
}

fn is_numpy(obj: &Bound<'_, PyAny>) -> PyResult<bool> {
    let np = obj.py().import("numpy")?;
    Ok(obj.is_instance(&np.getattr("ndarray")?)? || obj.is_instance(&np.getattr("generic")?)?)
}

/// A TOML value as plain Python values (dicts, lists, floats, ints, strings).
pub(crate) fn from_toml<'py>(py: Python<'py>, value: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        Value::Float(f) => f.into_pyobject(py)?.into_any(),
        Value::Boolean(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Datetime(d) => d.to_string().into_pyobject(py)?.into_any(),
        Value::Array(items) => {
            PyList::new(py, items.iter().map(|v| from_toml(py, v)).collect::<PyResult<Vec<_>>>()?)?.into_any()
        }
        Value::Table(table) => {
            let d = PyDict::new(py);
            for (k, v) in table {
                d.set_item(k, from_toml(py, v)?)?;
            }
            d.into_any()
        }
    })
}

/// `numpy.asarray(obj)`, refused naming `name` and the `expected` shape unless its dtype is a real
/// number type (float or integer; bool, complex, strings and objects are refused).
pub(crate) fn numeric_array<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    expected: &str,
) -> PyResult<Bound<'py, PyUntypedArray>> {
    let refuse = |what: String| sins_error(format!("{name} must be an array of numbers of shape {expected}; {what}"));
    let array = obj.py().import("numpy")?.call_method1("asarray", (obj,)).map_err(|e| {
        // Ctrl-C (KeyboardInterrupt, any BaseException not an Exception) and MemoryError
        // while numpy reads the argument are passed on, not disguised as bad input.
        let py = obj.py();
        if !e.is_instance_of::<PyException>(py) || e.is_instance_of::<PyMemoryError>(py) {
            e
        } else {
            refuse(format!("numpy cannot read it: {e}"))
        }
    })?;
    let array = array.cast_into::<PyUntypedArray>().map_err(|e| refuse(e.to_string()))?;
    let dtype = array.dtype();
    if !matches!(dtype.kind(), b'f' | b'i' | b'u') {
        return Err(refuse(format!("got dtype {dtype}")));
    }
    Ok(array)
}

/// Checks `array`'s shape against `expected` (`None` = any length), naming `name`; returns it.
pub(crate) fn check_shape(
    array: &Bound<'_, PyUntypedArray>,
    name: &str,
    expected: &[Option<usize>],
) -> PyResult<Vec<usize>> {
    let shape = array.shape().to_vec();
    let fits = shape.len() == expected.len() && shape.iter().zip(expected).all(|(n, e)| e.is_none_or(|e| *n == e));
    if fits {
        Ok(shape)
    } else {
        Err(sins_error(format!("{name} has shape {}; expected {}", shape_text(&shape), expected_text(expected))))
    }
}

/// `(5, 3)` or `(5,)`, as numpy prints shapes.
fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!("({})", shape.iter().map(ToString::to_string).collect::<Vec<_>>().join(", ")),
    }
}

/// `(N, 3)`: the expected shape, `N` for a free length.
pub(crate) fn expected_text(expected: &[Option<usize>]) -> String {
    let parts: Vec<String> = expected.iter().map(|e| e.map_or_else(|| "N".to_owned(), |n| n.to_string())).collect();
    match parts.as_slice() {
        [one] => format!("({one},)"),
        _ => format!("({})", parts.join(", ")),
    }
}

/// The array as float64: itself when it already is (no copy), else converted once (int to float).
pub(crate) fn as_f64<'py>(array: &Bound<'py, PyUntypedArray>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    if let Ok(a) = array.cast::<PyArrayDyn<f64>>() {
        return Ok(a.clone());
    }
    let converted = array.call_method1("astype", ("float64",))?;
    Ok(converted.cast_into::<PyArrayDyn<f64>>()?)
}

/// A numeric array-like of shape `expected`, as float64, with its shape; errors name `name`.
pub(crate) fn f64_array<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    expected: &[Option<usize>],
) -> PyResult<(Bound<'py, PyArrayDyn<f64>>, Vec<usize>)> {
    let array = numeric_array(obj, name, &expected_text(expected))?;
    let shape = check_shape(&array, name, expected)?;
    Ok((as_f64(&array)?, shape))
}

/// The values in row-major order: read in place from a C-contiguous array, gathered from any other.
pub(crate) fn with_values<T>(array: &Bound<'_, PyArrayDyn<f64>>, f: impl FnOnce(&[f64]) -> T) -> PyResult<T> {
    let view = array.try_readonly().map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok(match view.as_slice() {
        Ok(values) if array.is_c_contiguous() => f(values),
        _ => f(&view.as_array().iter().copied().collect::<Vec<f64>>()),
    })
}

/// An `(N,)` float array-like as a vector.
pub(crate) fn vector_of(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let (array, _) = f64_array(obj, name, &[None])?;
    with_values(&array, <[f64]>::to_vec)
}

/// An `(N, 3)` float array-like as rows.
pub(crate) fn rows3_of(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<[f64; 3]>> {
    let (array, _) = f64_array(obj, name, &[None, Some(3)])?;
    with_values(&array, |v| v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
}

/// An `(N, 4)` float array-like as rows (quaternions).
pub(crate) fn rows4_of(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<[f64; 4]>> {
    let (array, _) = f64_array(obj, name, &[None, Some(4)])?;
    with_values(&array, |v| v.chunks_exact(4).map(|c| [c[0], c[1], c[2], c[3]]).collect())
}

/// Flat row-major values as an owned `(rows, cols)` numpy array (no copy: numpy takes the buffer).
pub(crate) fn array2(py: Python<'_>, rows: usize, cols: usize, values: Vec<f64>) -> PyResult<Bound<'_, PyArray2<f64>>> {
    Ok(Array2::from_shape_vec((rows, cols), values)
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?
        .into_pyarray(py))
}

/// A series of vectors as an owned `(T, 3)` numpy array.
pub(crate) fn vectors<'py>(py: Python<'py>, series: &[Vector3<f64>]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    array2(py, series.len(), 3, series.iter().flat_map(|v| [v.x, v.y, v.z]).collect())
}

/// An owned `(T,)` numpy array.
pub(crate) fn vector<'py>(py: Python<'py>, values: &[f64]) -> Bound<'py, PyArray1<f64>> {
    Array1::from(values.to_vec()).into_pyarray(py)
}

/// The type name of `obj`, for messages.
pub(crate) fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type().name().map_or_else(|_| "?".to_owned(), |n| n.to_string())
}

/// A path argument: a `str` or an `os.PathLike` giving a `str`. Any other type, `bytes` included
/// (a path sins could not name in messages or in a scenario file), is a `TypeError` naming `name`;
/// a lone surrogate is a `SinsError`.
pub(crate) fn path_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<PathBuf> {
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(PathBuf::from(text_of(s, name)?));
    }
    let wrong = |kind: String| {
        PyTypeError::new_err(format!(
            "{name} must be a str or an os.PathLike path, not {kind}; give a str path (os.fsdecode a bytes path)"
        ))
    };
    if !obj.hasattr("__fspath__")? {
        return Err(wrong(type_name(obj)));
    }
    let path = obj.py().import("os")?.call_method1("fspath", (obj,))?;
    match path.cast::<PyString>() {
        Ok(text) => Ok(PathBuf::from(text_of(text, name)?)),
        Err(_) => Err(wrong(format!("a path-like giving {}", type_name(&path)))),
    }
}

/// An optional path argument (`None`: not given).
pub(crate) fn optional_path_arg(obj: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<Option<PathBuf>> {
    match obj {
        Some(o) if !o.is_none() => path_arg(o, name).map(Some),
        _ => Ok(None),
    }
}

/// `array` made read-only (`flags.writeable = False`): a result's arrays are its record, and
/// `to_csv`, `to_pandas`, ... read the core's copy, so an edit through them would be silently
/// ignored; refusing the edit says so. A copy (`array.copy()`) is writable.
pub(crate) fn readonly(array: Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
    let kwargs = PyDict::new(array.py());
    kwargs.set_item("write", false)?;
    array.call_method("setflags", (), Some(&kwargs))?;
    Ok(array.unbind())
}

/// The number of the next temporary file of [`atomic_file`] in this process.
static TEMPORARY_NUMBER: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// Writes a file through `write(temporary path)`, then renames it onto `path`: a failed or
/// interrupted write leaves an earlier file at `path` intact. Errors name `path`, not the
/// temporary file.
pub(crate) fn atomic_file(
    path: &std::path::Path,
    write: impl FnOnce(&std::path::Path) -> sins_core::Result<()>,
) -> PyResult<()> {
    let name = path.file_name().map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
    // The process id and a counter keep two writers (processes, threads) of one file apart.
    let number = TEMPORARY_NUMBER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = path.with_file_name(format!(".{name}.{}.r{number}.tmp", std::process::id()));
    let shown = |e: String| e.replace(&tmp.display().to_string(), &path.display().to_string());
    let outcome = write(&tmp)
        .map_err(|e| shown(e.to_string()))
        .and_then(|()| std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display())));
    outcome.map_err(|message| {
        let _ = std::fs::remove_file(&tmp);
        sins_error(message)
    })
}

/// `pandas`, or an `ImportError` saying what needs it and how to install it.
pub(crate) fn pandas<'py>(py: Python<'py>, what: &str) -> PyResult<Bound<'py, PyModule>> {
    py.import("pandas").map_err(|e| {
        pyo3::exceptions::PyImportError::new_err(format!(
            "{what}.to_pandas() needs pandas, which cannot be imported ({e}); install it with `pip install pandas` \
             (or `pip install 'sins[pandas]'`)"
        ))
    })
}

/// A `pandas.DataFrame` of `rows` rows of `columns` (`values` row-major), for `what.to_pandas()`.
pub(crate) fn data_frame<'py>(
    py: Python<'py>,
    what: &str,
    columns: &[&str],
    rows: usize,
    values: Vec<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let pd = pandas(py, what)?;
    let data = array2(py, rows, columns.len(), values)?;
    let kwargs = pyo3::types::PyDict::new(py);
    kwargs.set_item("columns", columns.to_vec())?;
    pd.getattr("DataFrame")?.call((data,), Some(&kwargs))
}
