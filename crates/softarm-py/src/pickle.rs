//! Pickling and equality of the result objects.
//!
//! Every result class is frozen and holds NumPy arrays (and a few plain values); it pickles as
//! `(class, (field, …))`, its constructor taking the fields in the order of its `__reduce__`.
//! Equality compares field by field with [`values_equal`], so an unpickled result (new arrays,
//! new lists) equals its original.

use numpy::{PyArrayDescrMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyFloat, PyList, PyTuple};

/// Structural equality of two result fields: NumPy arrays of the same dtype and shape with equal
/// entries (NaN equal to NaN: the rows of failed poses), floats likewise, lists/tuples and dicts
/// element by element, anything else by Python's `==`.
pub fn values_equal(a: &Bound<'_, PyAny>, b: &Bound<'_, PyAny>) -> PyResult<bool> {
    if let (Ok(x), Ok(y)) = (a.cast::<PyUntypedArray>(), b.cast::<PyUntypedArray>()) {
        let (dx, dy) = (x.dtype(), y.dtype());
        if !dx.is_equiv_to(&dy) || x.shape() != y.shape() {
            return Ok(false);
        }
        let numpy = a.py().import("numpy")?;
        let kwargs = PyDict::new(a.py());
        // `equal_nan` is only defined for inexact dtypes.
        kwargs.set_item("equal_nan", matches!(dx.kind(), b'f' | b'c'))?;
        return numpy
            .getattr("array_equal")?
            .call((x, y), Some(&kwargs))?
            .is_truthy();
    }
    if let (Ok(x), Ok(y)) = (a.cast::<PyFloat>(), b.cast::<PyFloat>()) {
        let (x, y) = (x.value(), y.value());
        return Ok(x == y || (x.is_nan() && y.is_nan()));
    }
    if let (Ok(x), Ok(y)) = (a.cast::<PyList>(), b.cast::<PyList>()) {
        return sequences_equal(x.iter(), y.iter(), x.len(), y.len());
    }
    if let (Ok(x), Ok(y)) = (a.cast::<PyTuple>(), b.cast::<PyTuple>()) {
        return sequences_equal(x.iter(), y.iter(), x.len(), y.len());
    }
    if let (Ok(x), Ok(y)) = (a.cast::<PyDict>(), b.cast::<PyDict>()) {
        if x.len() != y.len() {
            return Ok(false);
        }
        for (key, value) in x.iter() {
            match y.get_item(&key)? {
                Some(other) if values_equal(&value, &other)? => {}
                _ => return Ok(false),
            }
        }
        return Ok(true);
    }
    a.eq(b)
}

fn sequences_equal<'py>(
    a: impl Iterator<Item = Bound<'py, PyAny>>,
    b: impl Iterator<Item = Bound<'py, PyAny>>,
    len_a: usize,
    len_b: usize,
) -> PyResult<bool> {
    if len_a != len_b {
        return Ok(false);
    }
    for (x, y) in a.zip(b) {
        if !values_equal(&x, &y)? {
            return Ok(false);
        }
    }
    Ok(true)
}

/// `values_equal` over corresponding fields of two results.
pub fn all_equal(py: Python<'_>, pairs: &[(&Py<PyAny>, &Py<PyAny>)]) -> PyResult<bool> {
    for (a, b) in pairs {
        if !values_equal(a.bind(py), b.bind(py))? {
            return Ok(false);
        }
    }
    Ok(true)
}

/// A frozen result class whose fields are Python objects (NumPy arrays, lists, str, numbers),
/// read-only attributes, with a constructor taking the fields in order (what unpickling
/// calls), `__reduce__`, `__eq__` (structural, [`values_equal`]) and the given `__repr__`.
macro_rules! result_class {
    (
        $(#[$meta:meta])*
        $name:ident {
            $( $(#[$field_meta:meta])* $field:ident ),+ $(,)?
        }
        repr($slf:ident, $py:ident) $repr:block
    ) => {
        $(#[$meta])*
        #[pyo3::pyclass(frozen, module = "softarm")]
        pub struct $name {
            $( $(#[$field_meta])* #[pyo3(get)] pub $field: pyo3::Py<pyo3::PyAny>, )+
        }

        #[pyo3::pymethods]
        impl $name {
            /// The fields in the order of the attributes (what unpickling calls; results are
            /// made by the methods of `Arm`).
            #[new]
            #[allow(clippy::too_many_arguments)]
            fn new($($field: pyo3::Py<pyo3::PyAny>),+) -> Self {
                Self { $($field),+ }
            }

            fn __reduce__<'py>(
                slf: &pyo3::Bound<'py, Self>,
            ) -> pyo3::PyResult<(
                pyo3::Bound<'py, pyo3::types::PyType>,
                pyo3::Bound<'py, pyo3::types::PyTuple>,
            )> {
                let py = slf.py();
                let me = slf.get();
                let fields = [$(me.$field.clone_ref(py)),+];
                Ok((slf.get_type(), pyo3::types::PyTuple::new(py, fields)?))
            }

            fn __eq__(
                &self,
                py: pyo3::Python<'_>,
                other: &pyo3::Bound<'_, pyo3::PyAny>,
            ) -> pyo3::PyResult<bool> {
                match other.cast::<Self>() {
                    Ok(other) => {
                        let other = other.get();
                        $crate::pickle::all_equal(py, &[$((&self.$field, &other.$field)),+])
                    }
                    Err(_) => Ok(false),
                }
            }

            fn __repr__(&self, py: pyo3::Python<'_>) -> pyo3::PyResult<String> {
                let $slf = self;
                let $py = py;
                $repr
            }
        }
    };
}
pub(crate) use result_class;
