//! The LQR design and the Kalman estimators.

use crate::value_error;
use numpy::{PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;
use regulus::env::make_with_config;

/// The LQR gain K (m × n) for env `id`: continuous, or discrete with step `dt` (default: the
/// env's control interval).
#[pyfunction]
#[pyo3(signature = (env_id, discrete = false, dt = None, q = None, r = None))]
pub(crate) fn lqr<'py>(
    py: Python<'py>,
    env_id: &str,
    discrete: bool,
    dt: Option<f64>,
    q: Option<Vec<f64>>,
    r: Option<Vec<f64>>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    use regulus::control::{Design, Lqr};
    let env = make_with_config(env_id, "").map_err(value_error)?;
    let design = if discrete { Design::Discrete { dt: dt.unwrap_or(env.dt()) } } else { Design::Continuous };
    let lqr = Lqr::for_env(env.as_ref(), q.as_deref(), r.as_deref(), design).map_err(value_error)?;
    let (m, n) = lqr.k.shape();
    let rows: Vec<Vec<f64>> = (0..m).map(|i| (0..n).map(|j| lqr.k[(i, j)]).collect()).collect();
    PyArray2::from_vec2(py, &rows).map_err(value_error)
}

fn dmatrix(name: &str, m: PyReadonlyArray2<'_, f64>) -> PyResult<nalgebra::DMatrix<f64>> {
    let a = m.as_array();
    let (r, c) = a.dim();
    if r == 0 || c == 0 {
        return Err(value_error(format!("{name} is empty ({r}×{c}); pass a 2-D array")));
    }
    Ok(nalgebra::DMatrix::from_fn(r, c, |i, j| a[[i, j]]))
}

fn to_numpy<'py>(py: Python<'py>, m: &nalgebra::DMatrix<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows: Vec<Vec<f64>> = (0..m.nrows()).map(|i| m.row(i).iter().copied().collect()).collect();
    PyArray2::from_vec2(py, &rows).map_err(value_error)
}

fn poles(py: Python<'_>, p: &[nalgebra::Complex<f64>]) -> PyResult<PyObject> {
    let v: Vec<(f64, f64)> = p.iter().map(|z| (z.re, z.im)).collect();
    Ok(v.into_pyobject(py)?.into_any().unbind())
}

/// A NumPy matrix handed back to Python.
type Array2<'py> = Bound<'py, PyArray2<f64>>;

type Matrices<'py> = (
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
);

fn estimator_inputs(m: Matrices<'_>) -> PyResult<[nalgebra::DMatrix<f64>; 5]> {
    Ok([dmatrix("A", m.0)?, dmatrix("G", m.1)?, dmatrix("C", m.2)?, dmatrix("QN", m.3)?, dmatrix("RN", m.4)?])
}

/// The continuous Kalman gain, python-control's `lqe(A, G, C, QN, RN)`: (L, P, poles as
/// (re, im) pairs).
#[pyfunction]
#[pyo3(name = "lqe")]
pub(crate) fn lqe_py<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    g: PyReadonlyArray2<'py, f64>,
    c: PyReadonlyArray2<'py, f64>,
    qn: PyReadonlyArray2<'py, f64>,
    rn: PyReadonlyArray2<'py, f64>,
) -> PyResult<(Array2<'py>, Array2<'py>, PyObject)> {
    let [a, g, c, qn, rn] = estimator_inputs((a, g, c, qn, rn))?;
    let k = regulus::control::lqe(&a, &g, &c, &qn, &rn).map_err(value_error)?;
    Ok((to_numpy(py, &k.l)?, to_numpy(py, &k.p)?, poles(py, &k.poles)?))
}

/// The discrete Kalman gains, python-control's `dlqe(A, G, C, QN, RN)` and MATLAB's `dlqe`:
/// (L, M, P, Z, poles as (re, im) pairs).
#[pyfunction]
#[pyo3(name = "dlqe")]
pub(crate) fn dlqe_py<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    g: PyReadonlyArray2<'py, f64>,
    c: PyReadonlyArray2<'py, f64>,
    qn: PyReadonlyArray2<'py, f64>,
    rn: PyReadonlyArray2<'py, f64>,
) -> PyResult<(Array2<'py>, Array2<'py>, Array2<'py>, Array2<'py>, PyObject)> {
    let [a, g, c, qn, rn] = estimator_inputs((a, g, c, qn, rn))?;
    let k = regulus::control::dlqe(&a, &g, &c, &qn, &rn).map_err(value_error)?;
    Ok((
        to_numpy(py, &k.l)?,
        to_numpy(py, &k.m)?,
        to_numpy(py, &k.p)?,
        to_numpy(py, &k.z)?,
        poles(py, &k.poles)?,
    ))
}
