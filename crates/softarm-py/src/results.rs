//! Result objects of the batch calls: NumPy arrays as read-only attributes.

use pyo3::prelude::*;

/// Result of `Arm.inverse_statics`. Shapes are for a batch input `(n_poses, n_modules, 3)`; a
/// single-pose input `(n_modules, 3)` gives the same arrays without the leading pose axis.
#[pyclass(frozen, module = "softarm")]
pub struct InverseResult {
    /// Channel pressures \[Pa\] (gauge), channels 1..3: float64 `(n_poses, n_modules, 3)`.
    #[pyo3(get)]
    pub pressures: Py<PyAny>,
    /// Every pressure of the module within `0 ≤ p ≤ max_pressure` (up to 1e-9 of
    /// `max_pressure`): bool `(n_poses, n_modules)`.
    #[pyo3(get)]
    pub feasible: Py<PyAny>,
    /// Configuration q = (Θx \[rad\], Θz \[rad\], l \[m\]) of each module: float64
    /// `(n_poses, n_modules, 3)`.
    #[pyo3(get)]
    pub q: Py<PyAny>,
}

#[pymethods]
impl InverseResult {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!(
            "InverseResult(pressures.shape={})",
            self.pressures.bind(py).getattr("shape")?.repr()?
        ))
    }
}

/// Result of `Arm.forward_statics`. Shapes are for a batch input; a single-pose input gives the
/// same arrays without the leading pose axis (and a str `termination`).
#[pyclass(frozen, module = "softarm")]
pub struct ForwardResult {
    /// Tip origin of each module in the world, in the call's `units` (m or mm): float64
    /// `(n_poses, n_modules, 3)`.
    #[pyo3(get)]
    pub tips: Py<PyAny>,
    /// Tracked point (marker) of each module in the world, in the call's `units`; equals `tips`
    /// for modules without a marker: float64 `(n_poses, n_modules, 3)`.
    #[pyo3(get)]
    pub tracked: Py<PyAny>,
    /// Equilibrium configuration q = (Θx \[rad\], Θz \[rad\], l \[m\]): float64
    /// `(n_poses, n_modules, 3)`.
    #[pyo3(get)]
    pub q: Py<PyAny>,
    /// Converged to tolerance: bool `(n_poses,)`.
    #[pyo3(get)]
    pub converged: Py<PyAny>,
    /// Newton iterations taken: int64 `(n_poses,)`.
    #[pyo3(get)]
    pub iterations: Py<PyAny>,
    /// Final residual ∞-norm of the equilibrium equations (N·m per rad and N): float64
    /// `(n_poses,)`.
    #[pyo3(get)]
    pub residual: Py<PyAny>,
    /// Smallest eigenvalue of the stiffness in channel-length coordinates \[N/m\]; negative = an
    /// unstable equilibrium: float64 `(n_poses,)`.
    #[pyo3(get)]
    pub min_eigenvalue: Py<PyAny>,
    /// Why the solver stopped, one str per pose ("converged", "iteration limit reached", …).
    #[pyo3(get)]
    pub termination: Py<PyAny>,
}

#[pymethods]
impl ForwardResult {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!(
            "ForwardResult(tips.shape={}, converged={})",
            self.tips.bind(py).getattr("shape")?.repr()?,
            self.converged.bind(py).call_method0("all")?.repr()?
        ))
    }
}

/// Result of `Arm.energy`. Shapes are for a batch input; a single-pose input drops the pose axis.
/// Modules with fewer chambers than the most-chambered module are padded with NaN.
#[pyclass(frozen, module = "softarm")]
pub struct EnergyResult {
    /// Body strain energy `W_S` \[J\]: float64 `(n_poses, n_modules)`.
    #[pyo3(get)]
    pub body: Py<PyAny>,
    /// Chamber wall strain energies `W_C` \[J\]: float64 `(n_poses, n_modules, n_chambers)`.
    #[pyo3(get)]
    pub chambers: Py<PyAny>,
    /// Chamber volumes `v_C` \[m³\]: float64 `(n_poses, n_modules, n_chambers)`.
    #[pyo3(get)]
    pub volumes: Py<PyAny>,
    /// Potential of gravity, tip bodies and point forces `V` \[J\]: float64 `(n_poses,)`.
    #[pyo3(get)]
    pub loads: Py<PyAny>,
    /// Total potential `Π = Σ (W_S + Σ W_C − Σ p v_C) + V` \[J\]: float64 `(n_poses,)`.
    #[pyo3(get)]
    pub potential: Py<PyAny>,
}

#[pymethods]
impl EnergyResult {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!(
            "EnergyResult(body.shape={})",
            self.body.bind(py).getattr("shape")?.repr()?
        ))
    }
}
