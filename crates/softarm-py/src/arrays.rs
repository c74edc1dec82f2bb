//! NumPy arrays in and out: batches of per-module triples and the result arrays.

use numpy::{
    AllowTypeChange, Element, PyArray1, PyArrayLikeDyn, PyArrayMethods, PyUntypedArrayMethods,
};
use pyo3::prelude::*;

use crate::errors;

/// A batch of per-module triples (positions, pressures, q, forces, …), pose-major.
pub struct Triples {
    /// Pose i, module n at `i * modules + n`.
    pub data: Vec<[f64; 3]>,
    /// Number of poses (1 for an input without a pose axis).
    pub poses: usize,
    /// Modules per pose.
    pub modules: usize,
    /// The input had no pose axis (shape `(n_modules, 3)`): outputs drop it too.
    pub single: bool,
}

impl Triples {
    /// The triples of pose i.
    pub fn pose(&self, i: usize) -> &[[f64; 3]] {
        &self.data[i * self.modules..(i + 1) * self.modules]
    }

    /// Shape of a per-pose output with the given trailing axes (the pose axis dropped for a
    /// single-pose input).
    pub fn shape(&self, trailing: &[usize]) -> Vec<usize> {
        let mut s = if self.single {
            vec![]
        } else {
            vec![self.poses]
        };
        s.extend_from_slice(trailing);
        s
    }
}

/// Reads `value` (any array-like of numbers) as `(n_poses, n_modules, 3)` or `(n_modules, 3)`,
/// multiplying every entry by `scale` (a unit conversion to SI). `what` names the argument in
/// error messages. Non-finite entries are passed on: the library rejects them with its message.
pub fn triples(
    value: &Bound<'_, PyAny>,
    what: &str,
    modules: usize,
    scale: f64,
) -> PyResult<Triples> {
    let array: PyArrayLikeDyn<'_, f64, AllowTypeChange> = value.extract().map_err(|e| {
        errors::value(format!(
            "{what} must be an array of numbers of shape (n_poses, {modules}, 3) or ({modules}, 3): {e}"
        ))
    })?;
    let shape = array.shape().to_vec();
    let (poses, single) = match shape.as_slice() {
        [m, 3] if *m == modules => (1, true),
        [p, m, 3] if *m == modules => (*p, false),
        _ => {
            return Err(errors::value(format!(
                "{what} must have shape (n_poses, {modules}, 3) or ({modules}, 3) for this \
                 {modules}-module robot, got {}",
                py_shape(&shape)
            )))
        }
    };
    let view = array.as_array();
    // Iteration in logical (C) order, whatever the memory layout of the input.
    let mut flat = view.iter().map(|v| v * scale);
    let data = (0..poses * modules)
        .map(|_| std::array::from_fn(|_| flat.next().unwrap_or(f64::NAN)))
        .collect();
    Ok(Triples {
        data,
        poses,
        modules,
        single,
    })
}

/// A shape as Python prints it: `(3,)`, `(2, 3)`.
fn py_shape(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|n| n.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// A NumPy array of the given shape from row-major data.
pub fn array<T: Element>(py: Python<'_>, data: Vec<T>, shape: Vec<usize>) -> PyResult<Py<PyAny>> {
    Ok(PyArray1::from_vec(py, data)
        .reshape(shape)?
        .into_any()
        .unbind())
}

/// Row-major data of triples.
pub fn flatten(triples: impl IntoIterator<Item = [f64; 3]>, scale: f64) -> Vec<f64> {
    triples
        .into_iter()
        .flat_map(|t| t.map(|v| v * scale))
        .collect()
}
