//! Identification: the parameters of a robot description that make the model match measured
//! trials (issue 4), by bounded Levenberg–Marquardt ([`lm`]) on one of two objectives:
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
//! twists of the chain, [`ArmFrames::with_twists`]: only the loads and the tracked points depend on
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

use nalgebra::{DMatrix, DVector, SVector};
use num_dual::{Dual64, DualSVec64};
use rayon::prelude::*;

use crate::dataset::{DataSet, Split, Trial};
use crate::description::RobotSpec;
use crate::error::DescriptionError;
use crate::loads::{generalized_forces_in_frames, ArmFrames};
use crate::math::Vec3;
use crate::robot::{Robot, CHANNELS};
use crate::statics::{Arm, ForwardOptions};

pub mod lm;
mod parameters;

pub use lm::{LmOptions, LmTermination};
pub use parameters::{resolve, Parameter, ParameterRequest, Scope};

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

/// Result of [`identify`].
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

/// Fits `requests` of the description `spec` to the train trials `train` (indices into
/// `data.rows`, see [`train_indices`]).
///
/// A fit that stops without meeting a convergence criterion is returned (see
/// [`Identification::converged`]); the caller decides what to do with it.
///
/// # Errors
/// [`IdentificationError`] for bad parameters or data, a description that is invalid at the start
/// values, a model that cannot be evaluated there, or a parameter without influence.
pub fn identify(
    spec: &RobotSpec,
    data: &DataSet,
    train: &[usize],
    requests: &[ParameterRequest],
    options: &IdentifyOptions,
) -> Result<Identification, IdentificationError> {
    let mut fit = IdentificationProblem::new(spec, data, train, requests, options)?;
    let params = fit.params.clone();
    let n_mod = fit.modules;
    let trials = fit.problem.trials.clone();
    let problem = &mut fit.problem;
    let x0: Vec<f64> = params.iter().map(|p| p.start).collect();
    let (r0, j0) = problem
        .evaluate_full(&x0, true)
        .map_err(IdentificationError::Start)?;
    let j0 = j0.expect("Jacobian requested");
    if let Some(v) = r0.iter().chain(j0.iter()).find(|v| !v.is_finite()) {
        return Err(IdentificationError::Start(format!(
            "a residual or Jacobian entry at the start values is {v} (not finite)"
        )));
    }
    for (i, p) in params.iter().enumerate() {
        // Effect of a change by the parameter's own magnitude, in objective units (kPa or mm):
        // below 1e-9 it is rounding in the difference stencil, not an influence.
        if j0.column(i).amax() * p.start.abs().max(1.0) <= 1e-9 {
            return Err(IdentificationError::NoEffect(p.name.clone()));
        }
    }
    let lower: Vec<f64> = params.iter().map(|p| p.lower).collect();
    let upper: Vec<f64> = params.iter().map(|p| p.upper).collect();
    lm::LeastSquares::accept(problem);
    let res = lm::minimize_from(problem, &x0, (r0.clone(), j0), &lower, &upper, &options.lm);
    let m = res.residuals.len();
    let n = params.len();
    let jtj = res.jacobian.transpose() * &res.jacobian;
    let s2 = if m > n {
        res.residuals.norm_squared() / (m - n) as f64
    } else {
        f64::NAN
    };
    let cov = jtj
        .clone()
        .pseudo_inverse(1e-14 * jtj.amax())
        .unwrap_or_else(|_| DMatrix::from_element(n, n, f64::NAN))
        * s2;
    let std: Vec<f64> = (0..n).map(|i| cov[(i, i)].max(0.0).sqrt()).collect();
    let correlation = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| cov[(i, j)] / (std[i] * std[j]))
                .collect::<Vec<f64>>()
        })
        .collect();
    let fitted = parameters::spec_with(&problem.table, &params, &res.x)
        .map_err(|e| IdentificationError::Start(format!("fitted description: {e}")))?;
    let per = 3 * n_mod;
    let residuals = trials
        .iter()
        .enumerate()
        .map(|(t, trial)| TrialResiduals {
            trial: trial.id.clone(),
            residuals: (0..n_mod)
                .map(|k| std::array::from_fn(|c| res.residuals[t * per + 3 * k + c]))
                .collect(),
        })
        .collect();
    let rms = |r: &DVector<f64>| (r.norm_squared() / r.len().max(1) as f64).sqrt();
    let (termination, diagnosis) = if res.termination.converged() {
        check_solution(problem, &params, &res.x, &std, &options.forward)
            .unwrap_or((res.termination, String::new()))
    } else {
        (res.termination, String::new())
    };
    Ok(Identification {
        parameters: params
            .iter()
            .enumerate()
            .map(|(i, p)| FittedParameter {
                name: p.name.clone(),
                start: p.start,
                value: res.x[i],
                std_error: std[i],
                lower: p.lower,
                upper: p.upper,
                at_bound: res.x[i] <= p.lower || res.x[i] >= p.upper,
            })
            .collect(),
        correlation,
        objective: options.objective,
        train_trials: trials.iter().map(|t| t.id.clone()).collect(),
        residual_count: m,
        start_rms: rms(&r0),
        rms: rms(&res.residuals),
        residuals,
        iterations: res.iterations,
        jacobian_evaluations: res.jacobian_evaluations,
        termination,
        diagnosis,
        spec: fitted,
    })
}

/// Checks a converged fit: every parameter determined inside the model's accepted range, and the
/// fitted model able to reproduce its training trials. `Some` (the termination to report and what
/// was found) when it is not a fit.
fn check_solution(
    problem: &Problem<'_>,
    params: &[Parameter],
    x: &[f64],
    std: &[f64],
    forward: &ForwardOptions,
) -> Option<(LmTermination, String)> {
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Some((
            LmTermination::Degenerate,
            format!("`{}` = {} is not finite", params[i].name, x[i]),
        ));
    }
    // A parameter whose neighbourhood (one standard error, at least 0.1 % of its value) leaves
    // the accepted descriptions: the optimum lies at or beyond the edge of the model.
    for (i, p) in params.iter().enumerate() {
        let h = if std[i].is_finite() { std[i] } else { 0.0 }.max(1e-3 * x[i].abs());
        for probe in [x[i] - h, x[i] + h] {
            let mut xp = x.to_vec();
            xp[i] = probe;
            if let Err(e) = problem.arm_at(&xp) {
                return Some((
                    LmTermination::Degenerate,
                    format!(
                        "`{}` = {} ± {}: at {probe} the description is no longer accepted ({}); the data do not determine it inside the model's range",
                        p.name,
                        x[i],
                        std[i],
                        e.lines().last().unwrap_or("").trim()
                    ),
                ));
            }
        }
    }
    let arm = match problem.arm_at(x) {
        Ok(arm) => arm,
        Err(e) => return Some((LmTermination::ModelFailsAtSolution, e)),
    };
    let failed: Vec<&str> = problem
        .trials
        .iter()
        .filter(|t| {
            !arm.forward_statics(&t.pressures_pa(), &t.loads(arm.robot()), forward)
                .is_ok_and(|s| s.converged)
        })
        .map(|t| t.id.as_str())
        .collect();
    if 2 * failed.len() > problem.trials.len() {
        return Some((
            LmTermination::ModelFailsAtSolution,
            format!(
                "forward statics at the measured pressures fails on {} of {} training trials ({})",
                failed.len(),
                problem.trials.len(),
                failed.join(", ")
            ),
        ));
    }
    None
}

/// The least-squares problem that [`identify`] solves, for inspection: residuals and their
/// Jacobian at any parameter values.
pub struct IdentificationProblem<'a> {
    params: Vec<Parameter>,
    modules: usize,
    problem: Problem<'a>,
}

impl<'a> IdentificationProblem<'a> {
    /// Checks the inputs (as [`identify`]) and sets up the problem.
    ///
    /// # Errors
    /// As [`identify`], except that the model is not evaluated yet.
    pub fn new(
        spec: &RobotSpec,
        data: &'a DataSet,
        train: &[usize],
        requests: &[ParameterRequest],
        options: &IdentifyOptions,
    ) -> Result<IdentificationProblem<'a>, IdentificationError> {
        let robot = Robot::from_spec(spec, "robot description")?;
        if data.rows.is_empty() {
            return Err(IdentificationError::EmptyData);
        }
        if train.is_empty() {
            return Err(IdentificationError::NoTrainTrials(
                "the list is empty".into(),
            ));
        }
        let n_mod = robot.modules.len();
        for t in &data.rows {
            if t.modules.len() != n_mod {
                return Err(IdentificationError::ModuleCount {
                    trial: t.id.clone(),
                    expected: n_mod,
                    got: t.modules.len(),
                });
            }
        }
        if let Some(&i) = train.iter().find(|&&i| i >= data.rows.len()) {
            return Err(IdentificationError::UnknownTrial(format!("#{i}")));
        }
        let params = resolve(requests, spec)?;
        let trials: Vec<&Trial> = train.iter().map(|&i| &data.rows[i]).collect();
        let n_trials = trials.len();
        Ok(IdentificationProblem {
            problem: Problem {
                table: parameters::spec_table(spec),
                params: params.clone(),
                trials,
                objective: options.objective,
                forward: options.forward.clone(),
                warm: vec![None; n_trials],
                pending: vec![None; n_trials],
            },
            params,
            modules: n_mod,
        })
    }

    /// The resolved parameters (start values = the description's).
    pub fn parameters(&self) -> &[Parameter] {
        &self.params
    }

    /// Residuals at `values` (one per parameter, file units), stacked per train trial, module and
    /// component (objective unit).
    ///
    /// # Errors
    /// The reason the model cannot be evaluated there (invalid description, a trial outside the
    /// domain, forward statics not converged).
    pub fn residuals(&mut self, values: &[f64]) -> Result<DVector<f64>, String> {
        Ok(self.problem.evaluate_full(values, false)?.0)
    }

    /// Residuals and their Jacobian with respect to the parameters (objective unit per file unit).
    ///
    /// # Errors
    /// As [`residuals`](Self::residuals).
    pub fn residuals_and_jacobian(
        &mut self,
        values: &[f64],
    ) -> Result<(DVector<f64>, DMatrix<f64>), String> {
        let (r, j) = self.problem.evaluate_full(values, true)?;
        Ok((r, j.expect("Jacobian requested")))
    }
}

/// World positions of the tracked points at Q, generic (for `∂X/∂Q` by dual numbers).
fn tracked_points<S: crate::math::Scalar>(robot: &Robot, qs: &[Vec3<S>]) -> Vec<Vec3<S>> {
    let frames = ArmFrames::new(robot, qs);
    frames
        .tips
        .iter()
        .zip(&robot.modules)
        .map(|(t, m)| t.apply(&Vec3::from(m.tracked_point_m).map(S::from)))
        .collect()
}

/// `∂X/∂Q` (3N × 3N, block lower-triangular), exact: a 3-dual pass per (module block, point).
fn tracked_points_jacobian(robot: &Robot, qs: &[Vec3<f64>]) -> DMatrix<f64> {
    let n = qs.len();
    let mut jac = DMatrix::zeros(3 * n, 3 * n);
    for b in 0..n {
        for m in b..n {
            let (_, block) = num_dual::jacobian(
                |qb: SVector<DualSVec64<3>, 3>| {
                    let lifted: Vec<Vec3<DualSVec64<3>>> = qs
                        .iter()
                        .enumerate()
                        .map(|(k, q)| if k == b { qb } else { q.map(DualSVec64::from) })
                        .collect();
                    tracked_points(robot, &lifted)[m]
                },
                &qs[b],
            );
            jac.fixed_view_mut::<3, 3>(3 * m, 3 * b).copy_from(&block);
        }
    }
    jac
}

/// A difference stencil: (offset in steps, weight), and the step.
struct Stencil {
    points: Vec<(f64, f64)>,
    h: f64,
}

/// The least-squares problem over the train trials.
struct Problem<'a> {
    table: toml::Value,
    params: Vec<Parameter>,
    trials: Vec<&'a Trial>,
    objective: Objective,
    forward: ForwardOptions,
    /// Accepted forward solutions (position objective): warm starts.
    warm: Vec<Option<Vec<[f64; 3]>>>,
    /// Solutions of the last evaluation, kept as warm starts when the step is accepted.
    pending: Vec<Option<Vec<[f64; 3]>>>,
}

/// How the partial derivatives of one parameter at a fixed pose are formed.
enum Perturbed {
    /// A difference stencil: per point, its weight (including 1/h) and the arm there.
    Stencil(Vec<(f64, Arm)>),
    /// Module twists (`twist_deg` of these modules, 0-based): exact, by a dual number in the
    /// twists of the chain (only the frames, hence the loads and the tracked points, depend on them).
    Twist(Vec<usize>),
}

impl Problem<'_> {
    fn arm_at(&self, x: &[f64]) -> Result<Arm, String> {
        let spec = parameters::spec_with(&self.table, &self.params, x)?;
        let robot = Robot::from_spec(&spec, "robot description").map_err(|e| e.to_string())?;
        Arm::from_description(robot).map_err(|e| e.to_string())
    }

    /// The arms of the difference stencil of parameter i at x.
    fn perturbed(&self, x: &[f64], i: usize, base: &Arm) -> Result<Perturbed, String> {
        let p = &self.params[i];
        if p.field == "twist_deg" {
            return Ok(Perturbed::Twist(p.modules.clone()));
        }
        let scale = x[i].abs().max(1.0);
        let try_stencil = |s: &Stencil| -> Option<Vec<(f64, Arm)>> {
            s.points
                .iter()
                .map(|&(k, w)| {
                    let arm = if k == 0.0 {
                        base.clone()
                    } else {
                        let mut xp = x.to_vec();
                        xp[i] += k * s.h;
                        self.arm_at(&xp).ok()?
                    };
                    Some((w / s.h, arm))
                })
                .collect()
        };
        let stencils: Vec<Stencil> = if p.affine {
            // Exact for any step: the equations are affine in the parameter.
            vec![
                Stencil {
                    points: vec![(0.0, -1.0), (1.0, 1.0)],
                    h: 0.5 * scale,
                },
                Stencil {
                    points: vec![(-1.0, -1.0), (0.0, 1.0)],
                    h: 0.5 * scale.min(x[i].abs().max(1e-6)),
                },
            ]
        } else {
            let h = 1e-3 * scale;
            vec![
                // Fourth-order central; near a validity limit, second-order one-sided.
                Stencil {
                    points: vec![
                        (-2.0, 1.0 / 12.0),
                        (-1.0, -8.0 / 12.0),
                        (1.0, 8.0 / 12.0),
                        (2.0, -1.0 / 12.0),
                    ],
                    h,
                },
                Stencil {
                    points: vec![(0.0, -1.5), (1.0, 2.0), (2.0, -0.5)],
                    h: 1e-5 * scale,
                },
                Stencil {
                    points: vec![(0.0, 1.5), (-1.0, -2.0), (-2.0, 0.5)],
                    h: 1e-5 * scale,
                },
            ]
        };
        for s in &stencils {
            if let Some(arms) = try_stencil(s) {
                return Ok(Perturbed::Stencil(arms));
            }
        }
        Err(format!(
            "parameter {} = {}: the description is invalid at every nearby value",
            p.name, x[i]
        ))
    }

    /// Residuals (and Jacobian) over the train trials.
    fn evaluate_full(
        &mut self,
        x: &[f64],
        jacobian: bool,
    ) -> Result<(DVector<f64>, Option<DMatrix<f64>>), String> {
        let arm = self.arm_at(x)?;
        let perturbed: Vec<Perturbed> = if jacobian {
            (0..x.len())
                .into_par_iter()
                .map(|i| self.perturbed(x, i, &arm))
                .collect::<Result<_, _>>()?
        } else {
            vec![]
        };
        let objective = self.objective;
        let per_trial: Vec<TrialEval> = self
            .trials
            .par_iter()
            .zip(&self.warm)
            .map(|(trial, warm)| match objective {
                Objective::Pressure => pressure_trial(&arm, trial, &perturbed, jacobian),
                Objective::Position => {
                    position_trial(&arm, trial, &perturbed, jacobian, &self.forward, warm)
                }
            })
            .collect::<Result<_, _>>()?;
        let per = 3 * arm.module_count();
        let m = per * per_trial.len();
        let mut r = DVector::zeros(m);
        let mut j = jacobian.then(|| DMatrix::zeros(m, x.len()));
        self.pending = Vec::with_capacity(per_trial.len());
        for (t, ev) in per_trial.into_iter().enumerate() {
            r.rows_mut(t * per, per).copy_from(&ev.residuals);
            if let (Some(j), Some(jt)) = (j.as_mut(), ev.jacobian) {
                j.rows_mut(t * per, per).copy_from(&jt);
            }
            self.pending.push(ev.solution);
        }
        Ok((r, j))
    }
}

impl lm::LeastSquares for Problem<'_> {
    fn evaluate(
        &mut self,
        x: &[f64],
        jacobian: bool,
    ) -> Result<(DVector<f64>, Option<DMatrix<f64>>), String> {
        self.evaluate_full(x, jacobian)
    }

    fn accept(&mut self) {
        self.warm.clone_from(&self.pending);
    }
}

/// One trial's contribution.
struct TrialEval {
    residuals: DVector<f64>,
    jacobian: Option<DMatrix<f64>>,
    solution: Option<Vec<[f64; 3]>>,
}

/// `(∂R/∂θ, ∂X/∂θ)` at (Q, p) for every parameter (per file unit).
fn parameter_partials(
    arm: &Arm,
    perturbed: &[Perturbed],
    qs: &[Vec3<f64>],
    pressures: &[[f64; CHANNELS]],
    loads: &crate::loads::Loads,
) -> Vec<(DVector<f64>, DVector<f64>)> {
    let n = qs.len();
    perturbed
        .iter()
        .map(|p| {
            let mut dr = DVector::zeros(3 * n);
            let mut dx = DVector::zeros(3 * n);
            match p {
                Perturbed::Stencil(arms) => {
                    for (w, arm) in arms {
                        dr += arm.residual(qs, pressures, loads) * *w;
                        for (k, xk) in tracked_points(arm.robot(), qs).iter().enumerate() {
                            let mut seg = dx.fixed_rows_mut::<3>(3 * k);
                            seg += xk * *w;
                        }
                    }
                }
                Perturbed::Twist(modules) => {
                    // R = ∇U − Q(loads) − A p: only the generalised forces of the loads depend on
                    // the twists. Direction: every listed twist moves by 1° (π/180 rad).
                    let robot = arm.robot();
                    let twists: Vec<Dual64> = robot
                        .modules
                        .iter()
                        .enumerate()
                        .map(|(k, m)| {
                            let d = if modules.contains(&k) {
                                std::f64::consts::PI / 180.0
                            } else {
                                0.0
                            };
                            Dual64::new(m.twist_rad, d)
                        })
                        .collect();
                    let qd: Vec<Vec3<Dual64>> = qs.iter().map(|q| q.map(Dual64::from)).collect();
                    let frames = ArmFrames::with_twists(&twists, &qd);
                    let forces = generalized_forces_in_frames(robot, &qd, loads, &frames);
                    for (k, f) in forces.iter().enumerate() {
                        for c in 0..3 {
                            dr[3 * k + c] = -f[c].eps;
                        }
                    }
                    for (k, (t, m)) in frames.tips.iter().zip(&robot.modules).enumerate() {
                        let xk = t.apply(&Vec3::from(m.tracked_point_m).map(Dual64::from));
                        for c in 0..3 {
                            dx[3 * k + c] = xk[c].eps;
                        }
                    }
                }
            }
            (dr, dx)
        })
        .collect()
}

fn pressure_trial(
    arm: &Arm,
    trial: &Trial,
    perturbed: &[Perturbed],
    jacobian: bool,
) -> Result<TrialEval, String> {
    let robot = arm.robot();
    let loads = trial.loads(arm.robot());
    let twists: Vec<f64> = robot.modules.iter().map(|m| m.twist_rad).collect();
    let markers: Vec<[f64; 3]> = robot.modules.iter().map(|m| m.tracked_point_m).collect();
    let pts: Vec<Vec3<f64>> = trial
        .positions_world_m()
        .iter()
        .map(|p| Vec3::from(*p))
        .collect();
    let fail = |e: String| format!("trial {:?}: inverse statics: {e}", trial.id);
    let qs = crate::kinematics::q_from_world_points(&twists, &markers, &pts)
        .map_err(|e| fail(e.to_string()))?;
    let sol = arm
        .inverse_statics_q(&qs, &loads)
        .map_err(|e| fail(e.to_string()))?;
    let p_model: Vec<[f64; CHANNELS]> = sol.modules.iter().map(|m| m.pressures_pa).collect();
    let n = qs.len();
    let residuals = DVector::from_iterator(
        3 * n,
        p_model
            .iter()
            .zip(&trial.modules)
            .flat_map(|(p, rec)| (0..3).map(move |c| (p[c] - rec.pressures_pa[c]) / 1e3)),
    );
    let jacobian = jacobian.then(|| {
        let k = arm.residual_jacobian(&qs, &p_model, &loads);
        let jx = tracked_points_jacobian(robot, &qs);
        let jx_lu = jx.lu();
        let a: Vec<_> = (0..n)
            .map(|m| arm.pressure_matrix(m, &qs[m]).lu())
            .collect();
        let partials = parameter_partials(arm, perturbed, &qs, &p_model, &loads);
        let mut jac = DMatrix::zeros(3 * n, partials.len());
        for (i, (dr, dx)) in partials.iter().enumerate() {
            let dq = jx_lu.solve(dx).map(|v| -v).unwrap_or_else(|| dx * f64::NAN);
            let rhs = dr + &k * dq;
            for m in 0..n {
                let dp = a[m]
                    .solve(&rhs.fixed_rows::<3>(3 * m).into_owned())
                    .unwrap_or_else(|| Vec3::repeat(f64::NAN));
                for c in 0..3 {
                    jac[(3 * m + c, i)] = dp[c] / 1e3;
                }
            }
        }
        jac
    });
    if let Some(j) = &jacobian {
        if !j.iter().all(|v| v.is_finite()) {
            return Err(fail("singular kinematic or pressure Jacobian".into()));
        }
    }
    Ok(TrialEval {
        residuals,
        jacobian,
        solution: None,
    })
}

fn position_trial(
    arm: &Arm,
    trial: &Trial,
    perturbed: &[Perturbed],
    jacobian: bool,
    forward: &ForwardOptions,
    warm: &Option<Vec<[f64; 3]>>,
) -> Result<TrialEval, String> {
    let loads = trial.loads(arm.robot());
    let pressures = trial.pressures_pa();
    let solve = |start: Option<Vec<[f64; 3]>>| {
        let opts = ForwardOptions {
            start,
            ..forward.clone()
        };
        arm.forward_statics(&pressures, &loads, &opts)
    };
    let fail = |e: String| format!("trial {:?}: forward statics: {e}", trial.id);
    let mut sol = solve(warm.clone()).map_err(|e| fail(e.to_string()))?;
    if !sol.converged && warm.is_some() {
        sol = solve(None).map_err(|e| fail(e.to_string()))?;
    }
    if !sol.converged {
        return Err(fail(format!("not converged: {}", sol.termination)));
    }
    let n = sol.q.len();
    let residuals = DVector::from_iterator(
        3 * n,
        sol.tracked_world_m
            .iter()
            .zip(&trial.modules)
            .flat_map(|(x, rec)| (0..3).map(move |c| (x[c] - rec.position_world_m[c]) * 1e3)),
    );
    let qs: Vec<Vec3<f64>> = sol.q.iter().map(|q| Vec3::from(*q)).collect();
    let jacobian = jacobian.then(|| {
        let k = arm.residual_jacobian(&qs, &pressures, &loads).lu();
        let jx = tracked_points_jacobian(arm.robot(), &qs);
        let partials = parameter_partials(arm, perturbed, &qs, &pressures, &loads);
        let mut jac = DMatrix::zeros(3 * n, partials.len());
        for (i, (dr, dx)) in partials.iter().enumerate() {
            let dq = k.solve(dr).map(|v| -v).unwrap_or_else(|| dr * f64::NAN);
            let col = (&jx * dq + dx) * 1e3;
            jac.set_column(i, &col);
        }
        jac
    });
    if let Some(j) = &jacobian {
        if !j.iter().all(|v| v.is_finite()) {
            return Err(fail("singular stiffness at the equilibrium".into()));
        }
    }
    Ok(TrialEval {
        residuals,
        jacobian,
        solution: Some(sol.q),
    })
}
