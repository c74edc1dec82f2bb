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

/// Result of `Arm.inverse_statics_bounded` and `Arm.track`. Shapes are for a batch input
/// `(n_poses, k, 3)` (for `track`: the steps of the path); a single-pose input drops the pose
/// axis (and gives a str `termination`). `k` is the number of targeted modules.
#[pyclass(frozen, module = "softarm")]
pub struct BoundedResult {
    /// Channel pressures \[Pa\] (gauge), within each module's `[min_pressure, max_pressure]`:
    /// float64 `(n_poses, n_modules, 3)`.
    #[pyo3(get)]
    pub pressures: Py<PyAny>,
    /// Tracked point of each module at the equilibrium those pressures produce, in the call's
    /// `units`: float64 `(n_poses, n_modules, 3)`.
    #[pyo3(get)]
    pub achieved: Py<PyAny>,
    /// Distance of each targeted module's achieved point from its target, in the call's
    /// `units`, in the order of `modules`: float64 `(n_poses, k)`.
    #[pyo3(get)]
    pub residual: Py<PyAny>,
    /// Channels at a bound: -1 at the lower bound, +1 at the upper bound, 0 free: int8
    /// `(n_poses, n_modules, 3)`.
    #[pyo3(get)]
    pub active: Py<PyAny>,
    /// Equilibrium configuration q = (Θx \[rad\], Θz \[rad\], l \[m\]): float64
    /// `(n_poses, n_modules, 3)`.
    #[pyo3(get)]
    pub q: Py<PyAny>,
    /// The solver met its conditions (exact, reached or stationary): bool `(n_poses,)`.
    #[pyo3(get)]
    pub converged: Py<PyAny>,
    /// Why the solver stopped ("exact", "reached", "nearest", …), one str per pose.
    #[pyo3(get)]
    pub termination: Py<PyAny>,
}

#[pymethods]
impl BoundedResult {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!(
            "BoundedResult(pressures.shape={}, converged={})",
            self.pressures.bind(py).getattr("shape")?.repr()?,
            self.converged.bind(py).call_method0("all")?.repr()?
        ))
    }
}

/// Result of `Arm.jacobian`: exact derivatives of the equilibrium (implicit differentiation).
/// Shapes are for a batch input; a single-pose input drops the pose axis.
#[pyclass(frozen, module = "softarm")]
pub struct JacobianResult {
    /// `dX/dp` \[m/Pa\]: row `3n + i` is coordinate i of module n's tracked point, column
    /// `3m + k` channel k of module m: float64 `(n_poses, 3 n_modules, 3 n_modules)`.
    #[pyo3(get)]
    pub dx_dp: Py<PyAny>,
    /// Compliance `dX/dF` \[m/N\] for a world-frame force at the tip of module `force_module`:
    /// float64 `(n_poses, 3 n_modules, 3)`.
    #[pyo3(get)]
    pub dx_df: Py<PyAny>,
    /// Tracked points of the equilibrium \[m\]: float64 `(n_poses, n_modules, 3)`.
    #[pyo3(get)]
    pub tracked: Py<PyAny>,
    /// Equilibrium configuration q (Θx \[rad\], Θz \[rad\], l \[m\]): float64
    /// `(n_poses, n_modules, 3)`.
    #[pyo3(get)]
    pub q: Py<PyAny>,
    /// Module (from 0) whose tip the force of `dx_df` acts on.
    #[pyo3(get)]
    pub force_module: usize,
}

#[pymethods]
impl JacobianResult {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!(
            "JacobianResult(dx_dp.shape={})",
            self.dx_dp.bind(py).getattr("shape")?.repr()?
        ))
    }
}

/// Result of `Arm.workspace`: pressure samples within the bounds and the tracked points of the
/// equilibria they produce (samples whose forward statics does not converge are left out).
#[pyclass(frozen, module = "softarm")]
pub struct WorkspaceResult {
    /// Channel pressures \[Pa\]: float64 `(n_samples, n_modules, 3)`.
    #[pyo3(get)]
    pub pressures: Py<PyAny>,
    /// Tracked points in the world \[m\]: float64 `(n_samples, n_modules, 3)`.
    #[pyo3(get)]
    pub tracked: Py<PyAny>,
}

#[pymethods]
impl WorkspaceResult {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!(
            "WorkspaceResult(tracked.shape={})",
            self.tracked.bind(py).getattr("shape")?.repr()?
        ))
    }
}
