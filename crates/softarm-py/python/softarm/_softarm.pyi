"""Type stubs of the compiled module softarm._softarm (re-exported by ``softarm``).

Units: SI (m, Pa gauge, N, N·m, J, rad); positions in "mm" where a call says ``units="mm"``.
Batch arrays have shape (n_poses, n_modules, 3); a single pose (n_modules, 3) gives results
without the leading pose axis.

Every class pickles and deep-copies (an Arm as its description's TOML text) and compares equal
field by field (arrays by dtype, shape and value, NaN equal to NaN). Result constructors take
the fields in attribute order; they exist for unpickling: results come from Arm's methods.
"""

from os import PathLike
from typing import Any, Dict, List, Literal, Mapping, Optional, Tuple, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

__version__: str

Units = Literal["m", "mm"]
OnError = Literal["raise", "nan"]
"""What a batch does with a failing pose: "raise" (ValueError for the first one, by index) or
"nan" (NaN rows for it; the result's ok mask and errors messages say which and why)."""
Loads = Mapping[str, ArrayLike]
"""{"forces": N, "moments": N·m, "points": m}: world-frame forces and moments on each module,
each force acting at its point in the module's tip frame (without "points": the robot's
load_point_mm, the tip by default), each of shape (n_modules, 3) (the same for every pose) or
(n_poses, n_modules, 3)."""

def builtin_names() -> List[str]:
    """Names of the built-in robot descriptions (for Arm.builtin)."""

def _arm_from_toml(text: str) -> "Arm":
    """Rebuilds a pickled Arm (what Arm.__reduce__ names)."""

class InverseResult:
    """Result of Arm.inverse_statics."""

    @property
    def pressures(self) -> NDArray[np.float64]:
        """Channel pressures, Pa (gauge), channels 1..3: (n_poses, n_modules, 3)."""
    @property
    def feasible(self) -> NDArray[np.bool_]:
        """All of the module's pressures within 0 ≤ p ≤ max_pressure: (n_poses, n_modules)."""
    @property
    def q(self) -> NDArray[np.float64]:
        """Configuration (Θx rad, Θz rad, l m) of each module: (n_poses, n_modules, 3)."""
    @property
    def ok(self) -> NDArray[np.bool_]:
        """The pose was computed: (n_poses,) (all True unless on_error="nan")."""
    @property
    def errors(self) -> Union[List[Optional[str]], Optional[str]]:
        """Why each pose failed (the library's message), None where it did not."""

class ForwardResult:
    """Result of Arm.forward_statics."""

    @property
    def tips(self) -> NDArray[np.float64]:
        """Module tip origins in the world, in the call's units: (n_poses, n_modules, 3)."""
    @property
    def tracked(self) -> NDArray[np.float64]:
        """Tracked points (markers; the tips when none), call's units: (n_poses, n_modules, 3)."""
    @property
    def q(self) -> NDArray[np.float64]:
        """Equilibrium configuration (Θx rad, Θz rad, l m): (n_poses, n_modules, 3)."""
    @property
    def converged(self) -> NDArray[np.bool_]:
        """Newton converged to tolerance: (n_poses,)."""
    @property
    def iterations(self) -> NDArray[np.int64]:
        """Newton iterations taken: (n_poses,)."""
    @property
    def residual(self) -> NDArray[np.float64]:
        """Final residual ∞-norm of the equilibrium equations (N·m/rad and N): (n_poses,)."""
    @property
    def min_eigenvalue(self) -> NDArray[np.float64]:
        """Smallest stiffness eigenvalue in channel-length coordinates, N/m (< 0: unstable)."""
    @property
    def termination(self) -> Union[List[str], str]:
        """Why the solver stopped, per pose ("converged", "iteration limit reached", ...;
        "failed" for a pose of on_error="nan" that failed)."""
    @property
    def ok(self) -> NDArray[np.bool_]:
        """The pose was computed: (n_poses,) (all True unless on_error="nan")."""
    @property
    def errors(self) -> Union[List[Optional[str]], Optional[str]]:
        """Why each pose failed (the library's message), None where it did not."""

class IdentifyResult:
    """Result of Arm.identify."""

    @property
    def arm(self) -> "Arm":
        """The fitted robot."""
    @property
    def parameters(self) -> List[Dict[str, Any]]:
        """Per parameter: name, start, value, std_error, lower, upper, at_bound (file units)."""
    @property
    def correlation(self) -> NDArray[np.float64]:
        """Correlation matrix of the estimates (n_parameters, n_parameters)."""
    @property
    def residuals(self) -> NDArray[np.float64]:
        """Model − measured at the solution, (n_train, n_modules, 3), kPa or mm."""
    @property
    def train_trials(self) -> List[str]:
        """Train trial ids."""
    @property
    def objective(self) -> str:
        """"pressure" or "position"."""
    @property
    def start_rms(self) -> float:
        """RMS residual at the start (kPa or mm)."""
    @property
    def rms(self) -> float:
        """RMS residual at the solution (kPa or mm)."""
    @property
    def converged(self) -> bool:
        """The solver met a convergence criterion."""
    @property
    def termination(self) -> str:
        """Why the solver stopped."""
    @property
    def iterations(self) -> int:
        """Solver steps."""

class EnergyResult:
    """Result of Arm.energy (modules with fewer chambers are padded with NaN)."""

    @property
    def body(self) -> NDArray[np.float64]:
        """Body strain energy W_S, J: (n_poses, n_modules)."""
    @property
    def chambers(self) -> NDArray[np.float64]:
        """Chamber wall strain energies W_C, J: (n_poses, n_modules, n_chambers)."""
    @property
    def volumes(self) -> NDArray[np.float64]:
        """Chamber volumes v_C, m³: (n_poses, n_modules, n_chambers)."""
    @property
    def loads(self) -> NDArray[np.float64]:
        """Potential of gravity, tip bodies and point forces V, J: (n_poses,)."""
    @property
    def potential(self) -> NDArray[np.float64]:
        """Total potential Π = Σ (W_S + Σ W_C − Σ p v_C) + V, J: (n_poses,)."""
    @property
    def ok(self) -> NDArray[np.bool_]:
        """The pose was computed: (n_poses,) (all True unless on_error="nan")."""
    @property
    def errors(self) -> Union[List[Optional[str]], Optional[str]]:
        """Why each pose failed (the library's message), None where it did not."""

class BoundedResult:
    """Result of Arm.inverse_statics_bounded and Arm.track (k = number of targeted modules)."""

    @property
    def pressures(self) -> NDArray[np.float64]:
        """Channel pressures within [min_pressure, max_pressure], Pa: (n_poses, n_modules, 3)."""
    @property
    def achieved(self) -> NDArray[np.float64]:
        """Tracked points of the equilibrium, call's units: (n_poses, n_modules, 3)."""
    @property
    def residual(self) -> NDArray[np.float64]:
        """Distance from the target of each targeted module, call's units: (n_poses, k)."""
    @property
    def active(self) -> NDArray[np.int8]:
        """Channels at a bound: -1 lower, +1 upper, 0 free: (n_poses, n_modules, 3)."""
    @property
    def q(self) -> NDArray[np.float64]:
        """Equilibrium configuration (Θx rad, Θz rad, l m): (n_poses, n_modules, 3)."""
    @property
    def converged(self) -> NDArray[np.bool_]:
        """The solver met its conditions: (n_poses,)."""
    @property
    def termination(self) -> Union[List[str], str]:
        """Why the solver stopped, per pose ("exact", "reached", "nearest", ...; "failed")."""
    @property
    def ok(self) -> NDArray[np.bool_]:
        """The pose was computed: (n_poses,) (all True unless on_error="nan")."""
    @property
    def errors(self) -> Union[List[Optional[str]], Optional[str]]:
        """Why each pose failed (the library's message), None where it did not."""

class JacobianResult:
    """Result of Arm.jacobian: exact derivatives of the equilibrium."""

    @property
    def dx_dp(self) -> NDArray[np.float64]:
        """dX/dp, m/Pa: (n_poses, 3 n_modules, 3 n_modules), rows x,y,z per module."""
    @property
    def dx_df(self) -> NDArray[np.float64]:
        """Compliance dX/dF, m/N, force at force_module's tip: (n_poses, 3 n_modules, 3)."""
    @property
    def tracked(self) -> NDArray[np.float64]:
        """Tracked points of the equilibrium, m: (n_poses, n_modules, 3)."""
    @property
    def q(self) -> NDArray[np.float64]:
        """Equilibrium configuration (Θx rad, Θz rad, l m): (n_poses, n_modules, 3)."""
    @property
    def force_module(self) -> int:
        """Module (from 0) whose tip the force of dx_df acts on."""
    @property
    def ok(self) -> NDArray[np.bool_]:
        """The pose was computed: (n_poses,) (all True unless on_error="nan")."""
    @property
    def errors(self) -> Union[List[Optional[str]], Optional[str]]:
        """Why each pose failed (the library's message), None where it did not."""

class WorkspaceResult:
    """Result of Arm.workspace (samples whose forward statics fails are left out)."""

    @property
    def pressures(self) -> NDArray[np.float64]:
        """Sampled channel pressures, Pa: (n_samples, n_modules, 3)."""
    @property
    def tracked(self) -> NDArray[np.float64]:
        """Tracked points of the equilibria, m: (n_samples, n_modules, 3)."""

class Arm:
    """A soft continuum arm (validated robot description) ready for statics.

    Bad input raises ValueError with the library's message; a failing pose of a batch is
    named by its index ("pose 17: ..."), or, with on_error="nan", gets NaN rows. Pickles as
    its description (TOML text); two arms are equal when their descriptions are.

    A description (TOML file, text or dict) has the keys of the repository's README "Robot
    description" section, among them per module the body material:
    ``material = {"model": "yeoh", "c2_kpa": ..., "c3_kpa": ...}`` (default neo-Hookean, E in
    youngs_modulus_kpa), ``min_pressure_kpa``/``max_pressure_kpa`` (bounds of the bounded
    inverse), ``tracked_point_mm`` and ``load_point_mm``.
    """

    @staticmethod
    def builtin(name: str) -> Arm:
        """A built-in robot ("stiff-flop-2016", "stiff-flop-module"); ValueError if unknown."""
    @staticmethod
    def from_file(path: Union[str, PathLike[str]]) -> Arm:
        """A TOML robot description file (keys with units: length_mm, youngs_modulus_kpa, ...)."""
    @staticmethod
    def from_toml(text: str) -> Arm:
        """A robot description as TOML text."""
    @staticmethod
    def from_dict(description: Mapping[str, Any]) -> Arm:
        """A robot description as a dict with the TOML file's keys (modules under "module")."""
    def to_dict(self) -> Dict[str, Any]:
        """The description as a dict; Arm.from_dict(arm.to_dict()) is the same robot."""
    def to_toml(self) -> str:
        """The description as TOML text; Arm.from_toml(arm.to_toml()) is the same robot."""
    @property
    def name(self) -> str:
        """Name of the robot."""
    @property
    def n_modules(self) -> int:
        """Number of modules."""
    @property
    def max_pressures(self) -> NDArray[np.float64]:
        """Largest admissible pressure of each module, Pa: (n_modules,)."""
    @property
    def lengths(self) -> NDArray[np.float64]:
        """Initial length of each module, m: (n_modules,)."""
    @property
    def warnings(self) -> List[str]:
        """Non-fatal findings of validation."""
    def inverse_statics(
        self,
        tips: ArrayLike,
        units: Units = "m",
        loads: Optional[Loads] = None,
        on_error: OnError = "raise",
    ) -> InverseResult:
        """Channel pressures (Pa) holding each module's tracked point at `tips` (world, `units`).

        tips: (n_poses, n_modules, 3) or (n_modules, 3). loads: forces N, moments N·m, points
        m (tip frame). Raises ValueError for a bad shape, or (on_error="raise") a pose that
        is not finite, cannot be reached or lies outside the model's domain; with
        on_error="nan" such poses get NaN rows and ok/errors.
        """
    def forward_statics(
        self,
        pressures: ArrayLike,
        loads: Optional[Loads] = None,
        units: Units = "m",
        max_iterations: int = 100,
        tolerance: float = 1e-13,
        start: Optional[ArrayLike] = None,
        on_error: OnError = "raise",
    ) -> ForwardResult:
        """Equilibrium pose under gauge channel pressures (Pa), (n_poses, n_modules, 3).

        `units` is the length unit of the returned positions; `start` an optional start q
        (rad, rad, m); tolerance relative to the force scale E·A. Non-convergence is reported
        in the result; bad input raises ValueError (on_error="nan": NaN rows, ok/errors).
        """
    def energy(
        self,
        q: ArrayLike,
        pressures: Optional[ArrayLike] = None,
        loads: Optional[Loads] = None,
        on_error: OnError = "raise",
    ) -> EnergyResult:
        """Energies (J) and chamber volumes (m³) at configurations q (Θx rad, Θz rad, l m),
        with the gas work of `pressures` (Pa) in the potential."""
    def forward_kinematics(
        self, q: ArrayLike, units: Units = "m"
    ) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(tips, tracked) world positions in `units` for configurations q (rad, rad, m)."""
    def identify(
        self,
        data: Union[str, "PathLike[str]", Mapping[str, Any]],
        fit: List[str],
        objective: Literal["pressure", "position"] = "pressure",
        train: Union[None, Literal["split"], List[str], List[int]] = None,
        max_iterations: int = 100,
    ) -> IdentifyResult:
        """Fit description fields (FIELD[@N|@each][=LOW:HIGH], file units) to measured trials.

        data: a tidy CSV path or {"positions": (n, n_modules, 3), "pressures": (n, n_modules, 3)
        Pa, "units": "m"|"mm", "trial": ids, "split": [...]}. Raises ValueError for bad input;
        a fit that does not converge is returned with converged = False.
        """
    def inverse_statics_bounded(
        self,
        targets: ArrayLike,
        units: Units = "m",
        loads: Optional[Loads] = None,
        modules: Optional[List[int]] = None,
        weights: Optional[List[float]] = None,
        reference: Optional[ArrayLike] = None,
        regularization: float = 0.0,
        start: Optional[ArrayLike] = None,
        max_step: Optional[float] = None,
        max_iterations: int = 200,
        tolerance: float = 1e-8,
        on_error: OnError = "raise",
    ) -> BoundedResult:
        """Pressures (Pa) within the bounds whose equilibrium comes closest to `targets`.

        targets: (n_poses, k, 3) or (k, 3) in `units`, k = len(modules) (default all, from
        0); weights > 0; reference/start: (n_modules, 3) Pa; regularization ρ in m/Pa;
        max_step in Pa (needs start). The exact inverse where it is within the bounds, else
        the nearest reachable point. Bad input raises ValueError.
        """
    def track(
        self,
        path: ArrayLike,
        units: Units = "m",
        loads: Optional[Loads] = None,
        max_step: Optional[float] = None,
        max_iterations: int = 200,
        tolerance: float = 1e-8,
    ) -> BoundedResult:
        """Bounded inverse along a path (n_steps, n_modules, 3), warm-started step to step.

        max_step: largest pressure change per step, Pa. Bad input raises ValueError.
        """
    def jacobian(
        self,
        pressures: ArrayLike,
        loads: Optional[Loads] = None,
        force_module: Optional[int] = None,
        max_iterations: int = 100,
        tolerance: float = 1e-13,
        on_error: OnError = "raise",
    ) -> JacobianResult:
        """dX/dp (m/Pa) and dX/dF (m/N) at the equilibrium under `pressures` (Pa).

        A pose whose forward statics does not converge raises ValueError (by index), or with
        on_error="nan" gets NaN rows and ok/errors.
        """
    def workspace(self, samples: int, loads: Optional[Loads] = None) -> WorkspaceResult:
        """Tracked points (m) of `samples` pressure vectors (Pa) sampled within the bounds
        (the box's corners, then a Halton sequence); non-converged samples are left out."""
