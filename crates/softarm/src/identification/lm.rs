//! Bounded Levenberg–Marquardt for small least-squares problems.
//!
//! Written here because the released crates do not fit: `levenberg-marquardt` 0.15 needs
//! nalgebra 0.34 (a second, incompatible matrix type next to our 0.35) and argmin has no LM.
//! Method: Marquardt's scaled damping `(JᵀJ + μ diag(JᵀJ)) δ = −Jᵀr`
//! (invariant to the parameters' units), Nielsen's update of μ from the gain ratio, and bounds by
//! projection with an active set: a parameter on a bound whose gradient pushes outward is held
//! for the step, so the step in the free parameters is still a descent step.

use nalgebra::{DMatrix, DVector};

/// Why the solver stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LmTermination {
    /// The projected, scaled gradient is below tolerance: a (bounded) stationary point.
    Gradient,
    /// The step is below tolerance relative to the parameters.
    Step,
    /// The relative decrease of the cost is below tolerance for an accepted step.
    Cost,
    /// Iteration limit reached.
    MaxIterations,
    /// The damping grew without bound: no step lowers the cost (numerical noise floor or a
    /// model that fails near the current point).
    NoProgress,
    /// Set by the identification after a run that met a criterion: a fitted parameter is not
    /// determined inside the model's accepted range (within one standard error, or 0.1 % of its
    /// value, the description leaves it: the fit ran into the edge of the model, e.g. E → 0 against
    /// data without the information to fix it).
    Degenerate,
    /// Set by the identification after a run that met a criterion: the fitted model cannot
    /// reproduce its own training trials (forward statics at their measured pressures fails on
    /// more than half of them).
    ModelFailsAtSolution,
}

impl LmTermination {
    /// One of the convergence criteria.
    pub fn converged(self) -> bool {
        matches!(
            self,
            LmTermination::Gradient | LmTermination::Step | LmTermination::Cost
        )
    }
}

impl std::fmt::Display for LmTermination {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            LmTermination::Gradient => "converged (gradient below tolerance)",
            LmTermination::Step => "converged (step below tolerance)",
            LmTermination::Cost => "converged (cost decrease below tolerance)",
            LmTermination::MaxIterations => "iteration limit reached",
            LmTermination::NoProgress => "no step lowers the cost (damping limit)",
            LmTermination::Degenerate => {
                "degenerate: a fitted parameter is not determined inside the model's accepted range"
            }
            LmTermination::ModelFailsAtSolution => {
                "the model fails at the solution: forward statics at the measured pressures fails on most training trials"
            }
        })
    }
}

/// Tolerances and limits.
#[derive(Debug, Clone, PartialEq)]
pub struct LmOptions {
    /// Iteration limit (accepted and rejected steps).
    pub max_iterations: usize,
    /// Gradient test: `max_i |g_i| / sqrt((JᵀJ)_ii) ≤ gradient_tol · ‖r‖`.
    pub gradient_tol: f64,
    /// Step test: `|δ_i| ≤ step_tol (|x_i| + step_tol)` for all i.
    pub step_tol: f64,
    /// Cost test: `(F − F_new) ≤ cost_tol F` on an accepted step.
    pub cost_tol: f64,
}

impl Default for LmOptions {
    fn default() -> Self {
        LmOptions {
            max_iterations: 100,
            gradient_tol: 1e-10,
            step_tol: 1e-10,
            cost_tol: 1e-14,
        }
    }
}

/// Result of a run.
#[derive(Debug, Clone)]
pub struct LmResult {
    /// Final parameters.
    pub x: Vec<f64>,
    /// Residuals at `x`.
    pub residuals: DVector<f64>,
    /// Jacobian at `x`.
    pub jacobian: DMatrix<f64>,
    /// Steps taken (accepted + rejected).
    pub iterations: usize,
    /// Jacobian evaluations.
    pub jacobian_evaluations: usize,
    /// Why it stopped.
    pub termination: LmTermination,
}

/// Residuals at a point and, when requested, their Jacobian `∂r/∂x`.
pub type Evaluation = (DVector<f64>, Option<DMatrix<f64>>);

/// The problem: residuals and, on request, the Jacobian at x. `Err` = the model cannot be
/// evaluated there (the step is rejected; at the start it is the caller's error).
pub trait LeastSquares {
    /// Why the problem cannot be evaluated at a point.
    type Error;

    /// Residuals at x; with `jacobian`, also `∂r/∂x`.
    fn evaluate(&mut self, x: &[f64], jacobian: bool) -> Result<Evaluation, Self::Error>;

    /// `∂r/∂x` at x, called right after `evaluate(x, false)` succeeded: a problem that keeps the
    /// model solutions of that evaluation forms the Jacobian from them instead of solving again.
    fn jacobian_at_last(&mut self, x: &[f64]) -> Result<DMatrix<f64>, Self::Error> {
        let (_, j) = self.evaluate(x, true)?;
        Ok(j.expect("Jacobian requested"))
    }

    /// Called after a step is accepted (warm starts).
    fn accept(&mut self) {}
}

/// Minimises `½‖r(x)‖²` over `lower ≤ x ≤ upper` from `x0` (inside the bounds).
///
/// # Errors
/// The problem's message when it cannot be evaluated at `x0`.
pub fn minimize<P: LeastSquares>(
    problem: &mut P,
    x0: &[f64],
    lower: &[f64],
    upper: &[f64],
    options: &LmOptions,
) -> Result<LmResult, P::Error> {
    let (r0, j0) = problem.evaluate(x0, true)?;
    problem.accept();
    Ok(minimize_from(
        problem,
        x0,
        (r0, j0.expect("Jacobian requested")),
        lower,
        upper,
        options,
    ))
}

/// [`minimize`] with the residuals and Jacobian at `x0` already evaluated (and accepted).
pub fn minimize_from(
    problem: &mut impl LeastSquares,
    x0: &[f64],
    start: (DVector<f64>, DMatrix<f64>),
    lower: &[f64],
    upper: &[f64],
    options: &LmOptions,
) -> LmResult {
    let n = x0.len();
    let mut x = x0.to_vec();
    let (mut r, mut j) = start;
    let mut jac_evals = 1;
    let mut cost = 0.5 * r.norm_squared();
    let mut mu: Option<f64> = None;
    let mut nu = 2.0;
    let mut iterations = 0;
    let termination = loop {
        let jtj = j.transpose() * &j;
        let g = j.transpose() * &r;
        // Active set: on a bound with the descent direction pointing out.
        let free: Vec<usize> = (0..n)
            .filter(|&i| !((x[i] <= lower[i] && g[i] > 0.0) || (x[i] >= upper[i] && g[i] < 0.0)))
            .collect();
        let scale = |i: usize| jtj[(i, i)].sqrt().max(1e-300);
        let gmax = free
            .iter()
            .map(|&i| g[i].abs() / scale(i))
            .fold(0.0, f64::max);
        if free.is_empty() || gmax <= options.gradient_tol * r.norm().max(1e-300) {
            break LmTermination::Gradient;
        }
        if iterations >= options.max_iterations {
            break LmTermination::MaxIterations;
        }
        // Marquardt's damping scales diag(JᵀJ): μ is dimensionless, 1e-3 ≈ Gauss–Newton.
        let mu_now = *mu.get_or_insert(1e-3);
        let k = free.len();
        let mut a = DMatrix::zeros(k, k);
        let mut b = DVector::zeros(k);
        for (ii, &i) in free.iter().enumerate() {
            b[ii] = -g[i];
            for (jj, &jx) in free.iter().enumerate() {
                a[(ii, jj)] = jtj[(i, jx)];
            }
            a[(ii, ii)] += mu_now * jtj[(i, i)].max(1e-300);
        }
        iterations += 1;
        let Some(step) = a.cholesky().map(|c| c.solve(&b)) else {
            mu = Some(mu_now * nu);
            nu *= 2.0;
            if mu_now > 1e20 {
                break LmTermination::NoProgress;
            }
            continue;
        };
        let mut x_new = x.clone();
        for (ii, &i) in free.iter().enumerate() {
            x_new[i] = (x[i] + step[ii]).clamp(lower[i], upper[i]);
        }
        let delta = DVector::from_iterator(n, (0..n).map(|i| x_new[i] - x[i]));
        if (0..n).all(|i| delta[i].abs() <= options.step_tol * (x[i].abs() + options.step_tol)) {
            break LmTermination::Step;
        }
        // Predicted decrease of the Gauss–Newton model for the projected step.
        let predicted = -(g.dot(&delta) + 0.5 * (delta.transpose() * &jtj * &delta)[0]);
        let trial = problem.evaluate(&x_new, false);
        let (rho, r_new) = match trial {
            Ok((r_new, _)) if r_new.iter().all(|v| v.is_finite()) => {
                let c = 0.5 * r_new.norm_squared();
                ((cost - c) / predicted.max(1e-300), Some((r_new, c)))
            }
            _ => (-1.0, None),
        };
        match r_new {
            Some((r_acc, c)) if rho > 0.0 => {
                let decrease = cost - c;
                // The Jacobian at the point just evaluated: the residuals are those of that
                // evaluation, the model is not solved again.
                let jac = match problem.jacobian_at_last(&x_new) {
                    // A Jacobian with a number that is not finite would poison every later step.
                    Ok(j2) if j2.iter().all(|v| v.is_finite()) => j2,
                    _ => {
                        // The residuals could be evaluated but not the Jacobian: treat as rejected.
                        mu = Some(mu_now * nu);
                        nu *= 2.0;
                        continue;
                    }
                };
                jac_evals += 1;
                problem.accept();
                x = x_new;
                r = r_acc;
                j = jac;
                cost = c;
                mu = Some(mu_now * (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3)));
                nu = 2.0;
                if decrease <= options.cost_tol * (cost + decrease) {
                    break LmTermination::Cost;
                }
            }
            _ => {
                mu = Some(mu_now * nu);
                nu *= 2.0;
                if mu_now * nu > 1e20 {
                    break LmTermination::NoProgress;
                }
            }
        }
    };
    LmResult {
        x,
        residuals: r,
        jacobian: j,
        iterations,
        jacobian_evaluations: jac_evals,
        termination,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rosenbrock as least squares: r = (10 (x2 − x1²), 1 − x1); minimum (1, 1).
    struct Rosenbrock;
    impl LeastSquares for Rosenbrock {
        type Error = std::convert::Infallible;
        fn evaluate(&mut self, x: &[f64], jacobian: bool) -> Result<Evaluation, Self::Error> {
            let r = DVector::from_vec(vec![10.0 * (x[1] - x[0] * x[0]), 1.0 - x[0]]);
            let j =
                jacobian.then(|| DMatrix::from_row_slice(2, 2, &[-20.0 * x[0], 10.0, -1.0, 0.0]));
            Ok((r, j))
        }
    }

    /// Rosenbrock counting its residual evaluations, with a Jacobian from the last evaluation.
    #[derive(Default)]
    struct CountingRosenbrock {
        evaluations: usize,
        last: Option<Vec<f64>>,
    }
    impl LeastSquares for CountingRosenbrock {
        type Error = std::convert::Infallible;
        fn evaluate(&mut self, x: &[f64], jacobian: bool) -> Result<Evaluation, Self::Error> {
            self.evaluations += 1;
            self.last = Some(x.to_vec());
            Rosenbrock.evaluate(x, jacobian)
        }
        fn jacobian_at_last(&mut self, x: &[f64]) -> Result<DMatrix<f64>, Self::Error> {
            assert_eq!(
                self.last.as_deref(),
                Some(x),
                "not the point evaluated last"
            );
            Ok(Rosenbrock.evaluate(x, true)?.1.expect("Jacobian requested"))
        }
    }

    #[test]
    fn an_accepted_point_is_evaluated_once() {
        let inf = f64::INFINITY;
        let mut problem = CountingRosenbrock::default();
        let res = minimize(
            &mut problem,
            &[-1.2, 1.0],
            &[-inf, -inf],
            &[inf, inf],
            &LmOptions::default(),
        )
        .unwrap();
        assert!(res.termination.converged(), "{:?}", res.termination);
        let accepted = res.jacobian_evaluations - 1;
        assert!(accepted >= 5, "{accepted} accepted steps");
        // The start, then at most one evaluation per step; evaluating an accepted point again for
        // its Jacobian would add `accepted`.
        assert!(
            problem.evaluations <= 1 + res.iterations,
            "{} evaluations for {} steps ({accepted} accepted)",
            problem.evaluations,
            res.iterations
        );
    }

    #[test]
    fn finds_the_rosenbrock_minimum() {
        let inf = f64::INFINITY;
        let res = minimize(
            &mut Rosenbrock,
            &[-1.2, 1.0],
            &[-inf, -inf],
            &[inf, inf],
            &LmOptions::default(),
        )
        .unwrap();
        assert!(res.termination.converged(), "{:?}", res.termination);
        assert!(
            (res.x[0] - 1.0).abs() < 1e-8 && (res.x[1] - 1.0).abs() < 1e-8,
            "{:?}",
            res.x
        );
    }

    #[test]
    fn stops_on_an_active_bound() {
        // With x1 ≤ 0.5 the constrained minimum of Rosenbrock is at x1 = 0.5, x2 = 0.25.
        let inf = f64::INFINITY;
        let res = minimize(
            &mut Rosenbrock,
            &[-1.2, 1.0],
            &[-inf, -inf],
            &[0.5, inf],
            &LmOptions::default(),
        )
        .unwrap();
        assert!(res.termination.converged(), "{:?}", res.termination);
        assert_eq!(res.x[0], 0.5);
        assert!((res.x[1] - 0.25).abs() < 1e-8, "{:?}", res.x);
    }

    #[test]
    fn reports_the_iteration_limit() {
        let inf = f64::INFINITY;
        let res = minimize(
            &mut Rosenbrock,
            &[-1.2, 1.0],
            &[-inf, -inf],
            &[inf, inf],
            &LmOptions {
                max_iterations: 2,
                ..LmOptions::default()
            },
        )
        .unwrap();
        assert_eq!(res.termination, LmTermination::MaxIterations);
        assert!(!res.termination.converged());
    }
}
