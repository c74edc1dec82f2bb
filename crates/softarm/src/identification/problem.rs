//! The least-squares problem over the train trials: residuals at a parameter point, and the
//! Jacobian at the point last evaluated, formed from the same model solutions.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use super::objectives::{self, TrialPoint};
use super::parameters::{self, resolve, Parameter, ParameterRequest};
use super::partials::{perturbed, Perturbed};
use super::{lm, EvaluationError, IdentificationError, IdentifyOptions, Objective};
use crate::dataset::{DataSet, Trial};
use crate::description::RobotSpec;
use crate::robot::Robot;
use crate::statics::{Arm, ForwardOptions};

/// The least-squares problem that [`identify`](super::identify) solves, for inspection: residuals and their
/// Jacobian at any parameter values.
pub struct IdentificationProblem<'a> {
    pub(super) params: Vec<Parameter>,
    pub(super) modules: usize,
    pub(super) problem: Problem<'a>,
}

impl<'a> IdentificationProblem<'a> {
    /// Checks the inputs (as [`identify`](super::identify)) and sets up the problem.
    ///
    /// # Errors
    /// As [`identify`](super::identify), except that the model is not evaluated yet.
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
                last: None,
                forward_solves: 0,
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
    pub fn residuals(&mut self, values: &[f64]) -> Result<DVector<f64>, EvaluationError> {
        self.problem.residuals_at(values)
    }

    /// Residuals and their Jacobian with respect to the parameters (objective unit per file unit).
    ///
    /// # Errors
    /// As [`residuals`](Self::residuals).
    pub fn residuals_and_jacobian(
        &mut self,
        values: &[f64],
    ) -> Result<(DVector<f64>, DMatrix<f64>), EvaluationError> {
        let (r, j) = self.problem.evaluate_full(values, true)?;
        Ok((r, j.expect("Jacobian requested")))
    }
}

/// The least-squares problem over the train trials.
pub(super) struct Problem<'a> {
    pub(super) table: toml::Value,
    pub(super) params: Vec<Parameter>,
    pub(super) trials: Vec<&'a Trial>,
    objective: Objective,
    forward: ForwardOptions,
    /// Accepted forward solutions (position objective): warm starts.
    warm: Vec<Option<Vec<[f64; 3]>>>,
    /// The point evaluated last: its Jacobian is formed from these solutions, and they become the
    /// warm starts when the point is accepted.
    last: Option<Evaluated>,
    /// Forward statics solves so far.
    pub(super) forward_solves: usize,
}

/// A parameter point and the model's solutions there, per train trial.
struct Evaluated {
    x: Vec<f64>,
    arm: Arm,
    trials: Vec<TrialPoint>,
}

impl Problem<'_> {
    /// The model at parameter values `x` (file units).
    pub(super) fn arm_at(&self, x: &[f64]) -> Result<Arm, EvaluationError> {
        let spec = parameters::spec_with(&self.table, &self.params, x)?;
        let robot = Robot::from_spec(&spec, "robot description")?;
        Ok(Arm::from_description(robot)?)
    }

    /// Residuals over the train trials at `x`: one model solve per trial, kept for the Jacobian.
    pub(super) fn residuals_at(&mut self, x: &[f64]) -> Result<DVector<f64>, EvaluationError> {
        self.last = None;
        let arm = self.arm_at(x)?;
        let (objective, forward) = (self.objective, &self.forward);
        let points: Vec<Result<TrialPoint, EvaluationError>> = self
            .trials
            .par_iter()
            .zip(&self.warm)
            .map(|(trial, warm)| objectives::evaluate(objective, &arm, trial, forward, warm))
            .collect();
        // Every solve counts, also those of an evaluation that fails at a later trial.
        self.forward_solves += points
            .iter()
            .flatten()
            .map(|p| p.forward_solves)
            .sum::<usize>();
        let points: Vec<TrialPoint> = points.into_iter().collect::<Result<_, _>>()?;
        let per = 3 * arm.module_count();
        let mut r = DVector::zeros(per * points.len());
        for (t, p) in points.iter().enumerate() {
            r.rows_mut(t * per, per).copy_from(&p.residuals);
        }
        self.last = Some(Evaluated {
            x: x.to_vec(),
            arm,
            trials: points,
        });
        Ok(r)
    }

    /// The Jacobian of the residuals at `x`, from the solutions of the last evaluation when it was
    /// at `x` (otherwise `x` is evaluated first).
    pub(super) fn jacobian_at(&mut self, x: &[f64]) -> Result<DMatrix<f64>, EvaluationError> {
        if self.last.as_ref().is_none_or(|l| l.x != x) {
            self.residuals_at(x)?;
        }
        let last = self.last.as_ref().expect("evaluated above");
        let perturbed: Vec<Perturbed> = (0..x.len())
            .into_par_iter()
            .map(|i| perturbed(self, x, i, &last.arm))
            .collect::<Result<_, _>>()?;
        let blocks: Vec<DMatrix<f64>> = self
            .trials
            .par_iter()
            .zip(&last.trials)
            .map(|(trial, point)| objectives::jacobian(&last.arm, trial, point, &perturbed))
            .collect::<Result<_, _>>()?;
        let per = 3 * last.arm.module_count();
        let mut j = DMatrix::zeros(per * blocks.len(), x.len());
        for (t, b) in blocks.iter().enumerate() {
            j.rows_mut(t * per, per).copy_from(b);
        }
        Ok(j)
    }

    /// Residuals (and Jacobian) over the train trials.
    pub(super) fn evaluate_full(
        &mut self,
        x: &[f64],
        jacobian: bool,
    ) -> Result<lm::Evaluation, EvaluationError> {
        let r = self.residuals_at(x)?;
        let j = if jacobian {
            Some(self.jacobian_at(x)?)
        } else {
            None
        };
        Ok((r, j))
    }
}

impl lm::LeastSquares for Problem<'_> {
    type Error = EvaluationError;

    fn evaluate(&mut self, x: &[f64], jacobian: bool) -> Result<lm::Evaluation, EvaluationError> {
        self.evaluate_full(x, jacobian)
    }

    fn jacobian_at_last(&mut self, x: &[f64]) -> Result<DMatrix<f64>, EvaluationError> {
        self.jacobian_at(x)
    }

    fn accept(&mut self) {
        if let Some(last) = &self.last {
            self.warm = last.trials.iter().map(TrialPoint::warm_start).collect();
        }
    }
}
