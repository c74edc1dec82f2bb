//! Result objects of the batch calls: NumPy arrays as read-only attributes. Every result
//! pickles (`__reduce__`), deep-copies and compares equal field by field (see `pickle.rs`).

use pyo3::prelude::*;

use crate::pickle::result_class;

result_class! {
    /// Result of `Arm.inverse_statics`. Shapes are for a batch input `(n_poses, n_modules, 3)`;
    /// a single-pose input `(n_modules, 3)` gives the same arrays without the leading pose axis.
    /// With `on_error="nan"` the rows of failed poses are NaN (`feasible` False) and `ok` and
    /// `errors` say which and why.
    InverseResult {
        /// Channel pressures \[Pa\] (gauge), channels 1..3: float64 `(n_poses, n_modules, 3)`.
        pressures,
        /// Every pressure of the module within `0 ≤ p ≤ max_pressure` (up to 1e-9 of
        /// `max_pressure`): bool `(n_poses, n_modules)`.
        feasible,
        /// Configuration q = (Θx \[rad\], Θz \[rad\], l \[m\]) of each module: float64
        /// `(n_poses, n_modules, 3)`.
        q,
        /// The pose was computed: bool `(n_poses,)` (all True unless `on_error="nan"`).
        ok,
        /// Why each pose failed (the library's message), None where it did not: a list of
        /// `n_poses` entries (a single str or None for a single-pose input).
        errors,
    }
    repr(me, py) {
        Ok(format!(
            "InverseResult(pressures.shape={})",
            me.pressures.bind(py).getattr("shape")?.repr()?
        ))
    }
}

result_class! {
    /// Result of `Arm.forward_statics`. Shapes are for a batch input; a single-pose input gives
    /// the same arrays without the leading pose axis (and a str `termination`). With
    /// `on_error="nan"` the rows of poses with bad input are NaN (`converged` False,
    /// `iterations` -1, `termination` "failed") and `ok`/`errors` say which and why; a solve
    /// that does not converge is not an error (see `converged`).
    ForwardResult {
        /// Tip origin of each module in the world, in the call's `units` (m or mm): float64
        /// `(n_poses, n_modules, 3)`.
        tips,
        /// Tracked point (marker) of each module in the world, in the call's `units`; equals
        /// `tips` for modules without a marker: float64 `(n_poses, n_modules, 3)`.
        tracked,
        /// Equilibrium configuration q = (Θx \[rad\], Θz \[rad\], l \[m\]): float64
        /// `(n_poses, n_modules, 3)`.
        q,
        /// Converged to tolerance: bool `(n_poses,)`.
        converged,
        /// Newton iterations taken: int64 `(n_poses,)`.
        iterations,
        /// Final residual ∞-norm of the equilibrium equations (N·m per rad and N): float64
        /// `(n_poses,)`.
        residual,
        /// Smallest eigenvalue of the stiffness in channel-length coordinates \[N/m\]; negative
        /// = an unstable equilibrium: float64 `(n_poses,)`.
        min_eigenvalue,
        /// Why the solver stopped, one str per pose ("converged", "iteration limit reached", …).
        termination,
        /// The pose was computed: bool `(n_poses,)` (all True unless `on_error="nan"`).
        ok,
        /// Why each pose failed, None where it did not: a list of `n_poses` entries.
        errors,
    }
    repr(me, py) {
        Ok(format!(
            "ForwardResult(tips.shape={}, converged={})",
            me.tips.bind(py).getattr("shape")?.repr()?,
            me.converged.bind(py).call_method0("all")?.repr()?
        ))
    }
}

result_class! {
    /// Result of `Arm.energy`. Shapes are for a batch input; a single-pose input drops the pose
    /// axis. Modules with fewer chambers than the most-chambered module are padded with NaN.
    EnergyResult {
        /// Body strain energy `W_S` \[J\]: float64 `(n_poses, n_modules)`.
        body,
        /// Chamber wall strain energies `W_C` \[J\]: float64 `(n_poses, n_modules, n_chambers)`.
        chambers,
        /// Chamber volumes `v_C` \[m³\]: float64 `(n_poses, n_modules, n_chambers)`.
        volumes,
        /// Potential of gravity, tip bodies and point forces `V` \[J\]: float64 `(n_poses,)`.
        loads,
        /// Total potential `Π = Σ (W_S + Σ W_C − Σ p v_C) + V` \[J\]: float64 `(n_poses,)`.
        potential,
        /// The pose was computed: bool `(n_poses,)` (all True unless `on_error="nan"`).
        ok,
        /// Why each pose failed, None where it did not: a list of `n_poses` entries.
        errors,
    }
    repr(me, py) {
        Ok(format!(
            "EnergyResult(body.shape={})",
            me.body.bind(py).getattr("shape")?.repr()?
        ))
    }
}

result_class! {
    /// Result of `Arm.inverse_statics_bounded` and `Arm.track`. Shapes are for a batch input
    /// `(n_poses, k, 3)` (for `track`: the steps of the path); a single-pose input drops the
    /// pose axis (and gives a str `termination`). `k` is the number of targeted modules. With
    /// `on_error="nan"` failed poses have NaN rows, `active` 0, `converged` False and
    /// `termination` "failed".
    BoundedResult {
        /// Channel pressures \[Pa\] (gauge), within each module's `[min_pressure, max_pressure]`:
        /// float64 `(n_poses, n_modules, 3)`.
        pressures,
        /// Tracked point of each module at the equilibrium those pressures produce, in the
        /// call's `units`: float64 `(n_poses, n_modules, 3)`.
        achieved,
        /// Distance of each targeted module's achieved point from its target, in the call's
        /// `units`, in the order of `modules`: float64 `(n_poses, k)`.
        residual,
        /// Channels at a bound: -1 at the lower bound, +1 at the upper bound, 0 free: int8
        /// `(n_poses, n_modules, 3)`.
        active,
        /// Equilibrium configuration q = (Θx \[rad\], Θz \[rad\], l \[m\]): float64
        /// `(n_poses, n_modules, 3)`.
        q,
        /// The solver met its conditions (exact, reached or stationary): bool `(n_poses,)`.
        converged,
        /// Why the solver stopped ("exact", "reached", "nearest", …), one str per pose.
        termination,
        /// The pose was computed: bool `(n_poses,)` (all True unless `on_error="nan"`).
        ok,
        /// Why each pose failed, None where it did not: a list of `n_poses` entries.
        errors,
    }
    repr(me, py) {
        Ok(format!(
            "BoundedResult(pressures.shape={}, converged={})",
            me.pressures.bind(py).getattr("shape")?.repr()?,
            me.converged.bind(py).call_method0("all")?.repr()?
        ))
    }
}

result_class! {
    /// Result of `Arm.jacobian`: exact derivatives of the equilibrium (implicit
    /// differentiation). Shapes are for a batch input; a single-pose input drops the pose axis.
    /// With `on_error="nan"` the rows of failed poses (e.g. forward statics not converging) are
    /// NaN.
    JacobianResult {
        /// `dX/dp` \[m/Pa\]: row `3n + i` is coordinate i of module n's tracked point, column
        /// `3m + k` channel k of module m: float64 `(n_poses, 3 n_modules, 3 n_modules)`.
        dx_dp,
        /// Compliance `dX/dF` \[m/N\] for a world-frame force at the tip of module
        /// `force_module`: float64 `(n_poses, 3 n_modules, 3)`.
        dx_df,
        /// Tracked points of the equilibrium \[m\]: float64 `(n_poses, n_modules, 3)`.
        tracked,
        /// Equilibrium configuration q (Θx \[rad\], Θz \[rad\], l \[m\]): float64
        /// `(n_poses, n_modules, 3)`.
        q,
        /// Module (from 0) whose tip the force of `dx_df` acts on (an int).
        force_module,
        /// The pose was computed: bool `(n_poses,)` (all True unless `on_error="nan"`).
        ok,
        /// Why each pose failed, None where it did not: a list of `n_poses` entries.
        errors,
    }
    repr(me, py) {
        Ok(format!(
            "JacobianResult(dx_dp.shape={})",
            me.dx_dp.bind(py).getattr("shape")?.repr()?
        ))
    }
}

result_class! {
    /// Result of `Arm.workspace`: pressure samples within the bounds and the tracked points of
    /// the equilibria they produce (samples whose forward statics does not converge are left
    /// out).
    WorkspaceResult {
        /// Channel pressures \[Pa\]: float64 `(n_samples, n_modules, 3)`.
        pressures,
        /// Tracked points in the world \[m\]: float64 `(n_samples, n_modules, 3)`.
        tracked,
    }
    repr(me, py) {
        Ok(format!(
            "WorkspaceResult(tracked.shape={})",
            me.tracked.bind(py).getattr("shape")?.repr()?
        ))
    }
}
