//! The crossing: numpy arrays in and out, with the shapes checked and the
//! errors naming the argument.

use crate::errors::{Res, argument};
use nalgebra::{DMatrix, DVector};
use numpy::ndarray::{Array1, Array2, Array3, ArrayViewD};
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayLikeDyn};
use pyo3::prelude::*;
use wirecal::model::Model;
use wirecal::model::poses::Pose;

/// An array-like argument of floats, any shape (lists and integer arrays
/// are converted, as `numpy.asarray(x, float)` would).
pub type Floats<'py> = PyArrayLikeDyn<'py, f64, AllowTypeChange>;

/// Joint vectors: one (shape `(N,)`) or many (`(n, N)`) for a model of
/// `N` joints, rad (m for a prismatic joint).
pub struct Poses {
    /// The joint vectors.
    pub poses: Vec<Pose>,
    /// Whether one was given as a 1-D array (results drop the pose axis).
    pub single: bool,
}

/// The joint vectors of argument `name`, one value per joint of `model`.
pub fn poses(name: &str, a: &Floats<'_>, model: &Model) -> Res<Poses> {
    let v = a.as_array();
    let shape = v.shape().to_vec();
    let joints = model.n_joints();
    let (single, n) = match shape[..] {
        [w] if w == joints => (true, 1),
        [n, w] if w == joints => (false, n),
        _ => {
            return Err(argument(
                name,
                format!(
                    "expected joint angles of shape ({joints},) or (n, {joints}) (one per joint of robot `{}`), rad, found shape {shape:?}",
                    model.robot().name
                ),
            ));
        }
    };
    let flat: Vec<f64> = v.iter().copied().collect();
    let poses = (0..n)
        .map(|k| Pose::from_fn(joints, |j| flat[k * joints + j]))
        .collect();
    Ok(Poses { poses, single })
}

/// Readings of argument `name` for `n` poses of `model`: shape `(n, m)`,
/// or flat `(n·m,)` pose-major, `m` readings a pose; pose-major out.
pub fn readings(name: &str, a: &Floats<'_>, n: usize, model: &Model) -> Res<Vec<f64>> {
    let v: ArrayViewD<f64> = a.as_array();
    let m = model.n_readings();
    let ok = match v.shape() {
        [k] => *k == n * m,
        [k, r] => *k == n && *r == m,
        _ => false,
    };
    if !ok {
        return Err(argument(
            name,
            format!(
                "expected {n} × {m} readings (shape ({n}, {m}), or ({},) flat, one row per pose), found shape {:?}",
                n * m,
                v.shape()
            ),
        ));
    }
    Ok(v.iter().copied().collect())
}

/// A parameter vector of `model` (argument `name`), or its nominal one.
pub fn params(name: &str, a: Option<&Floats<'_>>, model: &Model) -> Res<DVector<f64>> {
    let Some(a) = a else {
        return Ok(model.nominal_params());
    };
    vector(
        name,
        a,
        model.n_params(),
        "parameters (model.names order, SI units)",
    )
}

/// A vector of `len` floats (argument `name`, `what` they are).
pub fn vector(name: &str, a: &Floats<'_>, len: usize, what: &str) -> Res<DVector<f64>> {
    let v = a.as_array();
    if v.shape() != [len] {
        return Err(argument(
            name,
            format!("expected {len} {what}, found shape {:?}", v.shape()),
        ));
    }
    Ok(DVector::from_iterator(len, v.iter().copied()))
}

/// A vector out.
pub fn out_vector<'py>(py: Python<'py>, v: &DVector<f64>) -> Bound<'py, PyArray1<f64>> {
    Array1::from_iter(v.iter().copied()).into_pyarray(py)
}

/// A slice out.
pub fn out_slice<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    Array1::from(v.to_vec()).into_pyarray(py)
}

/// A matrix out, row-major as numpy wants it.
pub fn out_matrix<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
}

/// Rows of `width` out (`rows.len() / width` by `width`).
pub fn out_rows<'py>(py: Python<'py>, rows: Vec<f64>, width: usize) -> Bound<'py, PyArray2<f64>> {
    let n = rows.len().checked_div(width).unwrap_or(0);
    Array2::from_shape_vec((n, width), rows)
        .expect("rows hold n × width values")
        .into_pyarray(py)
}

/// Joint vectors of `joints` values out, `(n, joints)`.
pub fn out_poses<'py>(py: Python<'py>, poses: &[Pose], joints: usize) -> Bound<'py, PyArray2<f64>> {
    out_rows(py, poses.iter().flatten().copied().collect(), joints)
}

/// One matrix per pose out: `(n, r, c)`, or `(r, c)` for a single pose.
pub fn out_matrices<'py>(py: Python<'py>, ms: &[DMatrix<f64>], single: bool) -> Bound<'py, PyAny> {
    if single {
        return out_matrix(py, &ms[0]).into_any();
    }
    let (r, c) = ms.first().map_or((0, 0), |m| (m.nrows(), m.ncols()));
    let a: Bound<'py, PyArray3<f64>> =
        Array3::from_shape_fn((ms.len(), r, c), |(k, i, j)| ms[k][(i, j)]).into_pyarray(py);
    a.into_any()
}

/// One vector per pose out: `(n, m)`, or `(m,)` for a single pose.
pub fn out_per_pose<'py>(py: Python<'py>, rows: Vec<Vec<f64>>, single: bool) -> Bound<'py, PyAny> {
    if single {
        return Array1::from(rows.into_iter().next().unwrap_or_default())
            .into_pyarray(py)
            .into_any();
    }
    let m = rows.first().map_or(0, Vec::len);
    out_rows(py, rows.concat(), m).into_any()
}

/// A serializable value as Python objects, as `json.loads` of its JSON
/// would give them (`report.json`'s spelling: m and rad, NaN as None).
pub fn to_py<'py, T: serde::Serialize>(py: Python<'py>, v: &T) -> Res<Bound<'py, PyAny>> {
    let value =
        serde_json::to_value(v).map_err(|e| wirecal::Error::output("JSON encoding failed", e))?;
    Ok(json_to_py(py, &value)?)
}

fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use pyo3::IntoPyObjectExt;
    use pyo3::types::{PyDict, PyList};
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_bound_py_any(py)?,
        Value::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_bound_py_any(py)?,
            (None, Some(u)) => u.into_bound_py_any(py)?,
            _ => n.as_f64().unwrap_or(f64::NAN).into_bound_py_any(py)?,
        },
        Value::String(s) => s.into_bound_py_any(py)?,
        Value::Array(a) => {
            let items = a
                .iter()
                .map(|x| json_to_py(py, x))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}
