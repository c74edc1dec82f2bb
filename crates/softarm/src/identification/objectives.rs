//! The two objectives, per train trial: the residuals at a parameter point (one model solve), and
//! their Jacobian from that solve's configuration (no second solve).
//!
//! * Pressure: `r = p_model − p_measured` \[kPa\], `p_model` by inverse statics at the measured
//!   tracked points; `dp/dθ = A⁻¹ (∂R/∂θ + K dQ/dθ)`, `dQ/dθ = −(∂X/∂Q)⁻¹ ∂X/∂θ`.
//! * Position: `r = X_model − X_measured` \[mm\], `X_model` by forward statics at the measured
//!   pressures; `dQ*/dθ = −K⁻¹ ∂R/∂θ`, `dX/dθ = ∂X/∂Q dQ*/dθ + ∂X/∂θ`.

use nalgebra::{DMatrix, DVector};

use super::partials::{parameter_partials, tracked_points_jacobian, Perturbed};
use super::{EvaluationError, Objective};
use crate::dataset::Trial;
use crate::loads::Loads;
use crate::math::Vec3;
use crate::robot::CHANNELS;
use crate::statics::{Arm, ForwardOptions};

/// One trial evaluated at a parameter point: what its Jacobian there needs.
pub(super) struct TrialPoint {
    /// Residuals (objective unit), per module and component.
    pub residuals: DVector<f64>,
    /// The configuration Q: from the measured tracked points (pressure objective) or the
    /// equilibrium at the measured pressures (position objective).
    qs: Vec<Vec3<f64>>,
    /// The pressures \[Pa\] at Q: the model's (pressure objective) or the measured ones.
    pressures: Vec<[f64; CHANNELS]>,
    /// The trial's loads on this arm.
    loads: Loads,
    /// The objective the point was evaluated for.
    objective: Objective,
    /// Forward statics solves it took.
    pub forward_solves: usize,
}

impl TrialPoint {
    /// The equilibrium configuration, a warm start for the next forward solve (position objective).
    pub fn warm_start(&self) -> Option<Vec<[f64; 3]>> {
        match self.objective {
            Objective::Pressure => None,
            Objective::Position => Some(self.qs.iter().map(|q| [q[0], q[1], q[2]]).collect()),
        }
    }
}

/// The residuals of `trial` on `arm` (`warm`: the last accepted equilibrium, position objective).
pub(super) fn evaluate(
    objective: Objective,
    arm: &Arm,
    trial: &Trial,
    forward: &ForwardOptions,
    warm: &Option<Vec<[f64; 3]>>,
) -> Result<TrialPoint, EvaluationError> {
    match objective {
        Objective::Pressure => pressure_residuals(arm, trial),
        Objective::Position => position_residuals(arm, trial, forward, warm),
    }
}

fn pressure_residuals(arm: &Arm, trial: &Trial) -> Result<TrialPoint, EvaluationError> {
    let robot = arm.robot();
    let loads = trial.loads(robot);
    let twists: Vec<f64> = robot.modules.iter().map(|m| m.twist_rad).collect();
    let markers: Vec<[f64; 3]> = robot.modules.iter().map(|m| m.tracked_point_m).collect();
    let pts: Vec<Vec3<f64>> = trial
        .positions_world_m()
        .iter()
        .map(|p| Vec3::from(*p))
        .collect();
    let fail = |reason: String| EvaluationError::Trial {
        trial: trial.id.clone(),
        solver: "inverse statics",
        reason,
    };
    let qs = crate::kinematics::q_from_world_points(&twists, &markers, &pts)
        .map_err(|e| fail(e.to_string()))?;
    let sol = arm
        .inverse_statics_q(&qs, &loads)
        .map_err(|e| fail(e.to_string()))?;
    let p_model: Vec<[f64; CHANNELS]> = sol.modules.iter().map(|m| m.pressures_pa).collect();
    let residuals = DVector::from_iterator(
        3 * qs.len(),
        p_model
            .iter()
            .zip(&trial.modules)
            .flat_map(|(p, rec)| (0..3).map(move |c| (p[c] - rec.pressures_pa[c]) / 1e3)),
    );
    Ok(TrialPoint {
        residuals,
        qs,
        pressures: p_model,
        loads,
        objective: Objective::Pressure,
        forward_solves: 0,
    })
}

fn position_residuals(
    arm: &Arm,
    trial: &Trial,
    forward: &ForwardOptions,
    warm: &Option<Vec<[f64; 3]>>,
) -> Result<TrialPoint, EvaluationError> {
    let loads = trial.loads(arm.robot());
    let pressures = trial.pressures_pa();
    let mut forward_solves = 0;
    let mut solve = |start: Option<Vec<[f64; 3]>>| {
        forward_solves += 1;
        let opts = ForwardOptions {
            start,
            ..forward.clone()
        };
        arm.forward_statics(&pressures, &loads, &opts)
    };
    let fail = |reason: String| EvaluationError::Trial {
        trial: trial.id.clone(),
        solver: "forward statics",
        reason,
    };
    let mut sol = solve(warm.clone()).map_err(|e| fail(e.to_string()))?;
    if !sol.converged && warm.is_some() {
        sol = solve(None).map_err(|e| fail(e.to_string()))?;
    }
    if !sol.converged {
        return Err(fail(format!("not converged: {}", sol.termination)));
    }
    let residuals = DVector::from_iterator(
        3 * sol.q.len(),
        sol.tracked_world_m
            .iter()
            .zip(&trial.modules)
            .flat_map(|(x, rec)| (0..3).map(move |c| (x[c] - rec.position_world_m[c]) * 1e3)),
    );
    Ok(TrialPoint {
        residuals,
        qs: sol.q.iter().map(|q| Vec3::from(*q)).collect(),
        pressures,
        loads,
        objective: Objective::Position,
        forward_solves,
    })
}

/// `∂r/∂θ` of one trial at the point it was evaluated (`arm`: the arm of that point).
pub(super) fn jacobian(
    arm: &Arm,
    trial: &Trial,
    point: &TrialPoint,
    perturbed: &[Perturbed],
) -> Result<DMatrix<f64>, EvaluationError> {
    let (qs, pressures, loads) = (&point.qs, &point.pressures, &point.loads);
    let n = qs.len();
    let partials = parameter_partials(arm, perturbed, qs, pressures, loads);
    let mut jac = DMatrix::zeros(3 * n, partials.len());
    let jx = tracked_points_jacobian(arm.robot(), qs);
    match point.objective {
        Objective::Pressure => {
            let k = arm.residual_jacobian(qs, pressures, loads);
            let jx_lu = jx.lu();
            let a: Vec<_> = (0..n)
                .map(|m| arm.pressure_matrix(m, &qs[m]).lu())
                .collect();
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
            if !jac.iter().all(|v| v.is_finite()) {
                return Err(EvaluationError::Trial {
                    trial: trial.id.clone(),
                    solver: "inverse statics",
                    reason: "singular kinematic or pressure Jacobian".into(),
                });
            }
        }
        Objective::Position => {
            let k = arm.residual_jacobian(qs, pressures, loads).lu();
            for (i, (dr, dx)) in partials.iter().enumerate() {
                let dq = k.solve(dr).map(|v| -v).unwrap_or_else(|| dr * f64::NAN);
                let col = (&jx * dq + dx) * 1e3;
                jac.set_column(i, &col);
            }
            if !jac.iter().all(|v| v.is_finite()) {
                return Err(EvaluationError::Trial {
                    trial: trial.id.clone(),
                    solver: "forward statics",
                    reason: "singular stiffness at the equilibrium".into(),
                });
            }
        }
    }
    Ok(jac)
}
