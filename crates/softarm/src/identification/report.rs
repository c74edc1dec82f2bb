//! The result of an identification: fitted values with standard errors, correlations, the
//! residuals at the solution and how the solver ended.

use crate::description::RobotSpec;

use super::{LmTermination, Objective};

/// A fitted parameter.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FittedParameter {
    /// Name (`youngs_modulus_kpa`, `twist_deg@2`, …).
    pub name: String,
    /// Start value (file unit).
    pub start: f64,
    /// Fitted value (file unit).
    pub value: f64,
    /// Standard error (file unit); NaN when not estimable (no more residuals than parameters).
    pub std_error: f64,
    /// Lower bound (file unit; `-inf` when none).
    pub lower: f64,
    /// Upper bound (file unit; `inf` when none).
    pub upper: f64,
    /// The fitted value sits on a bound.
    pub at_bound: bool,
}

/// Residuals of one train trial at the solution.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TrialResiduals {
    /// Trial id.
    pub trial: String,
    /// Per module: the three channel pressures \[kPa\] or position components \[mm\].
    pub residuals: Vec<[f64; 3]>,
}

/// Result of [`identify`](super::identify).
#[derive(Debug, Clone, serde::Serialize)]
pub struct Identification {
    /// Fitted parameters, in request order (`each` expanded).
    pub parameters: Vec<FittedParameter>,
    /// Correlation matrix of the estimates (row-major, n × n).
    pub correlation: Vec<Vec<f64>>,
    /// The objective.
    pub objective: Objective,
    /// Train trial ids.
    pub train_trials: Vec<String>,
    /// Residual count.
    pub residual_count: usize,
    /// Root-mean-square residual at the start (objective unit).
    pub start_rms: f64,
    /// Root-mean-square residual at the solution (objective unit).
    pub rms: f64,
    /// Residuals at the solution, per train trial.
    pub residuals: Vec<TrialResiduals>,
    /// Solver steps.
    pub iterations: usize,
    /// Jacobian evaluations.
    pub jacobian_evaluations: usize,
    /// Forward statics solves of the fit (position objective; 0 for the pressure objective):
    /// one per train trial at every point the solver evaluates (a second one when a warm-started
    /// solve does not converge), the Jacobian at a point formed from the same solutions. The
    /// checks of the solution are not counted.
    pub forward_solves: usize,
    /// Why the solver stopped, or why its result is not a fit ([`LmTermination::Degenerate`],
    /// [`LmTermination::ModelFailsAtSolution`]).
    pub termination: LmTermination,
    /// What the checks of the solution found (empty for a sound fit): the parameter or trials
    /// behind a `Degenerate` or `ModelFailsAtSolution` termination.
    pub diagnosis: String,
    /// The fitted description (the input with the fitted values written in).
    #[serde(skip)]
    pub spec: RobotSpec,
}

impl Identification {
    /// The solver met a convergence criterion.
    pub fn converged(&self) -> bool {
        self.termination.converged()
    }
}
