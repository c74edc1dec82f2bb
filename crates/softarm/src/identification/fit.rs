//! The run of the solver on the identification problem, the linearised uncertainty at the
//! solution, and the checks that a converged run is a fit.

use nalgebra::{DMatrix, DVector};

use super::lm::{self, LeastSquares};
use super::parameters::{self, Parameter, ParameterRequest};
use super::problem::{IdentificationProblem, Problem};
use super::report::{FittedParameter, Identification, TrialResiduals};
use super::{IdentificationError, IdentifyOptions, LmTermination};
use crate::dataset::DataSet;
use crate::description::RobotSpec;
use crate::statics::ForwardOptions;

/// Fits `requests` of the description `spec` to the train trials `train` (indices into
/// `data.rows`, see [`train_indices`](super::train_indices)).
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
        .map_err(|e| IdentificationError::Start(e.to_string()))?;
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
    problem.accept();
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
        forward_solves: problem.forward_solves,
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
                        e.to_string().lines().last().unwrap_or("").trim()
                    ),
                ));
            }
        }
    }
    let arm = match problem.arm_at(x) {
        Ok(arm) => arm,
        Err(e) => return Some((LmTermination::ModelFailsAtSolution, e.to_string())),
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
