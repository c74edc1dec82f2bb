//! Python bindings of the softarm library: the extension module `softarm._softarm`, re-exported
//! by the Python package `softarm` (python/softarm/__init__.py, with type stubs).
//!
//! A thin layer: NumPy arrays in, the library's [`softarm::statics::Arm`] per pose, NumPy arrays
//! out. Batches are computed with the GIL released and in parallel over poses (rayon). Every
//! library error becomes a Python exception carrying the library's message (`ValueError` for bad
//! input, `OSError` for an unreadable file); nothing panics on user input.
//!
//! Units are SI throughout (m, Pa, N, N·m, J, rad) except where a call takes `units="mm"`, which
//! applies to positions only.

use pyo3::prelude::*;

mod arm;
mod arrays;
mod errors;
mod identify;
mod loads;
mod outcomes;
mod pickle;
mod results;
mod threads;

/// Names of the built-in robot descriptions (for `Arm.builtin`).
#[pyfunction]
fn builtin_names() -> Vec<&'static str> {
    softarm::builtin_names().to_vec()
}

/// The extension module.
#[pymodule]
fn _softarm(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(builtin_names, m)?)?;
    m.add_function(wrap_pyfunction!(arm::_arm_from_toml, m)?)?;
    m.add_class::<arm::PyArm>()?;
    m.add_class::<results::InverseResult>()?;
    m.add_class::<results::ForwardResult>()?;
    m.add_class::<results::EnergyResult>()?;
    m.add_class::<identify::IdentifyResult>()?;
    m.add_class::<results::BoundedResult>()?;
    m.add_class::<results::JacobianResult>()?;
    m.add_class::<results::WorkspaceResult>()?;
    Ok(())
}
