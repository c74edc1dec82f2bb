//! The partial derivatives of the model's residual and tracked points with respect to the fit
//! parameters at a fixed configuration (`∂R/∂θ`, `∂X/∂θ`), and the exact kinematic Jacobian
//! `∂X/∂Q` that carries them through the solvers.

use nalgebra::{DMatrix, DVector, SVector};
use num_dual::{Dual64, DualSVec64};

use super::problem::Problem;
use super::EvaluationError;
use crate::kinematics::ArmFrames;
use crate::loads::{generalized_forces_in_frames, Loads};
use crate::math::{Scalar, Vec3};
use crate::robot::{Robot, CHANNELS};
use crate::statics::Arm;

/// A difference stencil: (offset in steps, weight), and the step.
struct Stencil {
    points: Vec<(f64, f64)>,
    h: f64,
}

/// How the partial derivatives of one parameter at a fixed pose are formed.
pub(super) enum Perturbed {
    /// A difference stencil: per point, its weight (including 1/h) and the arm there.
    Stencil(Vec<(f64, Arm)>),
    /// Module twists (`twist_deg` of these modules, 0-based): exact, by a dual number in the
    /// twists of the chain (only the frames, hence the loads and the tracked points, depend on them).
    Twist(Vec<usize>),
}

/// How the partials of parameter i at x are formed: the arms of its difference stencil, or the
/// twists it moves.
pub(super) fn perturbed(
    problem: &Problem<'_>,
    x: &[f64],
    i: usize,
    base: &Arm,
) -> Result<Perturbed, EvaluationError> {
    let p = &problem.params[i];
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
                    problem.arm_at(&xp).ok()?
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
    Err(EvaluationError::NoValidNeighbourhood {
        parameter: p.name.clone(),
        value: x[i],
    })
}

/// `(∂R/∂θ, ∂X/∂θ)` at (Q, p) for every parameter (per file unit).
pub(super) fn parameter_partials(
    arm: &Arm,
    perturbed: &[Perturbed],
    qs: &[Vec3<f64>],
    pressures: &[[f64; CHANNELS]],
    loads: &Loads,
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
/// World positions of the tracked points at Q, generic (for `∂X/∂Q` by dual numbers).
pub(super) fn tracked_points<S: Scalar>(robot: &Robot, qs: &[Vec3<S>]) -> Vec<Vec3<S>> {
    let frames = ArmFrames::new(robot, qs);
    frames
        .tips
        .iter()
        .zip(&robot.modules)
        .map(|(t, m)| t.apply(&Vec3::from(m.tracked_point_m).map(S::from)))
        .collect()
}

/// `∂X/∂Q` (3N × 3N, block lower-triangular), exact: a 3-dual pass per (module block, point).
pub(super) fn tracked_points_jacobian(robot: &Robot, qs: &[Vec3<f64>]) -> DMatrix<f64> {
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
