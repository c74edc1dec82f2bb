//! Per-pose outcomes of a batch and the `on_error` policy of the batch methods: `"raise"` (the
//! first failing pose, by index, raises `ValueError`) or `"nan"` (failed poses give NaN rows,
//! the result's `ok` mask says which and its `errors` why, and the other poses are as they
//! would be alone).

use pyo3::prelude::*;

use crate::arrays::array;
use crate::errors;

/// What a batch does with a pose that fails.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OnError {
    /// Raise `ValueError` for the first failing pose.
    Raise,
    /// Give the pose NaN rows and record why.
    Nan,
}

impl OnError {
    /// The `on_error` argument; ValueError naming a value that is neither.
    pub fn parse(value: &str) -> PyResult<OnError> {
        match value {
            "raise" => Ok(OnError::Raise),
            "nan" => Ok(OnError::Nan),
            other => Err(errors::value(format!(
                "on_error must be \"raise\" or \"nan\", got {other:?}"
            ))),
        }
    }
}

/// The per-pose results of a batch: a value for every computed pose, the library's message
/// for every failed one.
pub struct Outcomes<T> {
    rows: Vec<Option<T>>,
    errors: Vec<Option<String>>,
    /// The input had no pose axis: `ok` and `errors` are scalars.
    single: bool,
}

impl<T> Outcomes<T> {
    /// Sorts the results by `on_error`: with `Raise` the first error (lowest pose index)
    /// becomes the exception.
    pub fn collect<E: std::fmt::Display>(
        results: Vec<Result<T, E>>,
        single: bool,
        on_error: OnError,
    ) -> PyResult<Outcomes<T>> {
        let mut rows = Vec::with_capacity(results.len());
        let mut messages = Vec::with_capacity(results.len());
        for (i, r) in results.into_iter().enumerate() {
            match r {
                Ok(v) => {
                    rows.push(Some(v));
                    messages.push(None);
                }
                Err(e) if on_error == OnError::Raise => return Err(errors::pose(i, single, e)),
                Err(e) => {
                    rows.push(None);
                    messages.push(Some(e.to_string()));
                }
            }
        }
        Ok(Outcomes {
            rows,
            errors: messages,
            single,
        })
    }

    /// Shape of a per-pose output with the given trailing axes (the pose axis dropped for a
    /// single-pose input).
    pub fn shape(&self, trailing: &[usize]) -> Vec<usize> {
        let mut s = if self.single {
            vec![]
        } else {
            vec![self.rows.len()]
        };
        s.extend_from_slice(trailing);
        s
    }

    /// Pose-major data: `f(row)` (`width` values) for each computed pose, `width` copies of
    /// `missing` for each failed one.
    pub fn gather<V: Clone, I: IntoIterator<Item = V>>(
        &self,
        width: usize,
        missing: V,
        f: impl Fn(&T) -> I,
    ) -> Vec<V> {
        let mut out = Vec::with_capacity(self.rows.len() * width);
        for row in &self.rows {
            match row {
                Some(v) => {
                    let before = out.len();
                    out.extend(f(v));
                    debug_assert_eq!(out.len() - before, width, "a row of the wrong width");
                }
                None => out.extend(std::iter::repeat_n(missing.clone(), width)),
            }
        }
        out
    }

    /// One str per pose (`f(row)`, `missing` for failed poses): a list, or a str for a
    /// single-pose input.
    pub fn strings(
        &self,
        py: Python<'_>,
        missing: &str,
        f: impl Fn(&T) -> String,
    ) -> PyResult<Py<PyAny>> {
        let v: Vec<String> = self
            .rows
            .iter()
            .map(|r| r.as_ref().map_or_else(|| missing.to_string(), &f))
            .collect();
        if self.single {
            Ok(v[0].clone().into_pyobject(py)?.into_any().unbind())
        } else {
            Ok(v.into_pyobject(py)?.into_any().unbind())
        }
    }

    /// The `ok` mask: bool `(n_poses,)` (0-d for a single-pose input).
    pub fn ok(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        array(
            py,
            self.rows.iter().map(Option::is_some).collect(),
            self.shape(&[]),
        )
    }

    /// The `errors`: a list of str or None per pose (a str or None for a single-pose input).
    pub fn errors(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        if self.single {
            Ok(self.errors[0]
                .clone()
                .into_pyobject(py)?
                .into_any()
                .unbind())
        } else {
            Ok(self.errors.clone().into_pyobject(py)?.into_any().unbind())
        }
    }
}
