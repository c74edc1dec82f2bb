//! Identification: the parameters of a robot description that make the model match measured
//! trials, by bounded Levenberg–Marquardt ([`lm`]) on one of two objectives:
//!
//! * [`Objective::Pressure`] (the paper's): per train trial, module and channel,
//!   `r = p_model − p_measured` \[kPa\], `p_model` from inverse statics at the measured tracked
//!   points. With `Q(θ)` the configuration that puts the tracked points there (`X(Q, θ) = X_meas`)
//!   and `R(Q, θ, p) = b − A p` the equilibrium residual, `R(Q(θ), θ, p(θ)) = 0` gives
//!   `dp/dθ = A⁻¹ (∂R/∂θ + K dQ/dθ)`, `dQ/dθ = −(∂X/∂Q)⁻¹ ∂X/∂θ`, `K = ∂R/∂Q`.
//! * [`Objective::Position`]: per train trial and module, `r = X_model − X_measured` \[mm\] (3
//!   components), `X_model` from forward statics at the measured pressures. Implicit
//!   differentiation of the equilibrium: `dQ*/dθ = −K⁻¹ ∂R/∂θ`, `dX/dθ = ∂X/∂Q dQ*/dθ + ∂X/∂θ`.
//!
//! **Derivatives.** `K` is the exact AD Hessian of the potential (minus the moment stiffness) and
//! `∂X/∂Q` the exact AD Jacobian of the kinematic chain, so everything through the solvers is
//! exact. The partial derivatives `∂R/∂θ`, `∂X/∂θ` at a fixed configuration are taken on the
//! description itself (the model's numbers are f64 precomputations of the description): exact for
//! parameters that enter affinely (E, masses, weights, density, tip-body offsets, tracked points:
//! a one-sided difference of any step is exact) and for the module twists (a dual number in the
//! twists of the chain, [`ArmFrames::with_twists`](crate::kinematics::ArmFrames::with_twists): only the loads and the tracked points depend on
//! them); by a fourth-order central difference of the closed-form equations otherwise (lengths,
//! radii, braid angles, gravity) — no solver inside the difference, so their relative error is
//! ~1e-10. The identification tests compare the whole Jacobian with finite differences through
//! the solvers.
//!
//! **Uncertainty.** The standard error of each parameter is `sqrt(s² (JᵀJ)⁻¹_ii)` with
//! `s² = ‖r‖²/(m − n)` (m residuals, n parameters) at the solution: the usual linearised estimate,
//! in the parameter's unit.
//!
//! **Checks of the solution.** A run that meets a convergence criterion is still not a fit when
//! a parameter is not determined inside the model's accepted ranges (one standard error, or 0.1 %
//! of the value, away from the fitted value the description is refused: the optimum lies at or
//! beyond the edge of the model, e.g. E → 0 against measured pressures that are all zero) —
//! [`LmTermination::Degenerate`] — or when forward statics at the measured pressures fails on
//! more than half of the training trials — [`LmTermination::ModelFailsAtSolution`]. Both count as
//! not converged; [`Identification::diagnosis`] names the parameter or the trials.
//!
//! **Layout.** `problem.rs` holds the least-squares problem over the train trials (residuals at a
//! parameter point, and the Jacobian at the point last evaluated, from the same model solutions);
//! `objectives.rs` the two objectives, per trial; `partials.rs` the parameter partial derivatives at
//! a fixed configuration; `fit.rs` the run of the solver and the checks of its solution; `report.rs`
//! the result; [`lm`] the solver; `parameters.rs` the fit fields of a description.

use crate::dataset::{DataSet, Split};
use crate::error::DescriptionError;
use crate::statics::{ForwardOptions, StaticsError};

mod fit;
pub mod lm;
mod objectives;
mod parameters;
mod partials;
mod problem;
mod report;

pub use fit::identify;
pub use lm::{LmOptions, LmTermination};
pub use parameters::{resolve, Parameter, ParameterRequest, Scope};
pub use problem::IdentificationProblem;
pub use report::{FittedParameter, Identification, TrialResiduals};

/// What the fit matches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Objective {
    /// Measured pressures vs inverse statics at the measured positions \[kPa\].
    #[default]
    Pressure,
    /// Measured tracked-point positions vs forward statics at the measured pressures \[mm\].
    Position,
}

impl Objective {
    /// Unit of the residuals.
    pub fn unit(self) -> &'static str {
        match self {
            Objective::Pressure => "kPa",
            Objective::Position => "mm",
        }
    }
}

/// Options of [`identify`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct IdentifyOptions {
    /// The objective.
    pub objective: Objective,
    /// Solver tolerances.
    pub lm: LmOptions,
    /// Forward statics (position objective).
    pub forward: ForwardOptions,
}

/// Which trials train the fit.
#[derive(Debug, Clone, PartialEq)]
pub enum TrainSelection {
    /// Every trial.
    All,
    /// The trials with `split = train`.
    SplitColumn,
    /// The trials with these ids.
    Trials(Vec<String>),
}

/// Why an identification could not be run.
#[derive(Debug, thiserror::Error)]
pub enum IdentificationError {
    /// No parameter requested.
    #[error("no parameter to fit: give at least one field (e.g. youngs_modulus_kpa)")]
    NoParameters,
    /// A parameter that cannot be fitted.
    #[error("fit parameter `{parameter}`: {problem}")]
    BadParameter {
        /// The parameter as written.
        parameter: String,
        /// What is wrong.
        problem: String,
    },
    /// The bounds exclude the description's value.
    #[error("fit parameter `{parameter}`: the start value {start} lies outside the bounds [{lower}, {upper}]")]
    BoundsExcludeStart {
        /// Parameter.
        parameter: String,
        /// Start value.
        start: f64,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
    /// The data set has no trial.
    #[error("the data set has no trial")]
    EmptyData,
    /// No trial selected for training.
    #[error("no train trial: {0}")]
    NoTrainTrials(String),
    /// A requested train trial is not in the data set.
    #[error("train trial {0:?} is not in the data set")]
    UnknownTrial(String),
    /// A trial does not give the robot's modules.
    #[error("trial {trial:?} gives {got} module(s), the robot has {expected}")]
    ModuleCount {
        /// Trial id.
        trial: String,
        /// Robot's modules.
        expected: usize,
        /// Trial's modules.
        got: usize,
    },
    /// The description is invalid.
    #[error(transparent)]
    Description(#[from] DescriptionError),
    /// The model cannot be evaluated at the start values.
    #[error("the model cannot be evaluated at the start values: {0}")]
    Start(String),
    /// A parameter has no influence on the residuals.
    #[error("fit parameter `{0}` does not change the residuals (its Jacobian column is zero): it cannot be identified from these data with this objective")]
    NoEffect(String),
}

/// Why the model cannot be evaluated at a parameter point (the solver then rejects the step; at
/// the start values it is [`IdentificationError::Start`]).
#[derive(Debug, thiserror::Error)]
pub enum EvaluationError {
    /// The description with the parameter values written in does not read back.
    #[error(transparent)]
    Spec(#[from] toml::de::Error),
    /// The description with the parameter values is not valid.
    #[error(transparent)]
    Description(#[from] DescriptionError),
    /// The model cannot be built from it.
    #[error(transparent)]
    Model(#[from] StaticsError),
    /// No difference stencil about the value stays within valid descriptions.
    #[error("parameter {parameter} = {value}: the description is invalid at every nearby value")]
    NoValidNeighbourhood {
        /// Parameter name.
        parameter: String,
        /// Its value (file unit).
        value: f64,
    },
    /// A train trial cannot be evaluated.
    #[error("trial {trial:?}: {solver}: {reason}")]
    Trial {
        /// Trial id.
        trial: String,
        /// `inverse statics` (pressure objective) or `forward statics` (position objective).
        solver: &'static str,
        /// What failed (a domain error, no convergence, a singular Jacobian).
        reason: String,
    },
}

/// Selects the train trials (indices into `data.rows`).
///
/// # Errors
/// [`IdentificationError::EmptyData`], [`IdentificationError::UnknownTrial`],
/// [`IdentificationError::NoTrainTrials`].
pub fn train_indices(
    data: &DataSet,
    selection: &TrainSelection,
) -> Result<Vec<usize>, IdentificationError> {
    if data.rows.is_empty() {
        return Err(IdentificationError::EmptyData);
    }
    let idx: Vec<usize> = match selection {
        TrainSelection::All => (0..data.rows.len()).collect(),
        TrainSelection::SplitColumn => {
            let v: Vec<usize> = (0..data.rows.len())
                .filter(|&i| data.rows[i].split == Split::Train)
                .collect();
            if v.is_empty() {
                return Err(IdentificationError::NoTrainTrials(
                    "no trial has split = train".into(),
                ));
            }
            v
        }
        TrainSelection::Trials(ids) => {
            let mut v = Vec::new();
            for id in ids {
                let i = data
                    .rows
                    .iter()
                    .position(|t| &t.id == id)
                    .ok_or_else(|| IdentificationError::UnknownTrial(id.clone()))?;
                if !v.contains(&i) {
                    v.push(i);
                }
            }
            if v.is_empty() {
                return Err(IdentificationError::NoTrainTrials(
                    "the list is empty".into(),
                ));
            }
            v
        }
    };
    Ok(idx)
}
