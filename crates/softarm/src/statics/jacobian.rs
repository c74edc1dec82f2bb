//! Jacobians of an equilibrium by implicit differentiation (MODEL.md §6).
//!
//! At an equilibrium `r(Q, p, F) = ∂Π/∂Q − Q_M = 0` with `r = b(Q) − A(Q) p − J_Fᵀ F` (a point
//! force `F` at a point fixed to a module's tip frame has the potential `−F·x_F(Q)`, so it enters
//! the residual as `−J_Fᵀ F`, `J_F = ∂x_F/∂Q`). Differentiating `r(Q(p, F), p, F) = 0`:
//!
//! * `K dQ/dp = A`, with `K = ∂r/∂Q` the stiffness forward statics factorises and `A` the
//!   block-diagonal pressure matrix (`∂r/∂p = −A`);
//! * `K dQ/dF = J_Fᵀ`.
//!
//! The tracked points `X(Q)` then give `dX/dp = (∂X/∂Q) K⁻¹ A` \[m/Pa\] and the compliance
//! `dX/dF = (∂X/∂Q) K⁻¹ J_Fᵀ` \[m/N\]. Every factor is exact (AD Hessians for `K`, dual numbers
//! for `∂X/∂Q`), so the Jacobians are exact up to rounding; a singular `K` (a buckling point) has
//! no Jacobian and is reported as an error.

use super::bounded::ControlError;
use super::{Arm, ForwardOptions};
use crate::loads::{ArmFrames, Loads};
use crate::math::Vec3;
use crate::module_index::ModuleIndex;
use crate::robot::CHANNELS;
use nalgebra::{DMatrix, SVector};
use num_dual::DualSVec64;

/// Sensitivities of an equilibrium.
#[derive(Debug, Clone, PartialEq)]
pub struct EquilibriumJacobians {
    /// q per module at the equilibrium (Θx \[rad\], Θz \[rad\], l \[m\]).
    pub q: Vec<[f64; 3]>,
    /// Tracked point of each module in the world \[m\].
    pub tracked_world_m: Vec<[f64; 3]>,
    /// `dX/dp` \[m/Pa\], 3N × 3N: row `3n + i` is coordinate i (x, y, z) of module n's tracked
    /// point, column `3m + k` is channel k of module m.
    pub dx_dp: DMatrix<f64>,
    /// Compliance `dX/dF` \[m/N\], 3N × 3: the tracked points against a world-frame force at
    /// [`force_module`](Self::force_module)'s tip.
    pub dx_df: DMatrix<f64>,
    /// The module whose tip the force of `dx_df` acts on.
    pub force_module: ModuleIndex,
    /// `dQ/dp` (3N × 3N, rad/Pa and m/Pa).
    pub dq_dp: DMatrix<f64>,
}

impl Arm {
    /// World positions of points fixed to module tip frames, `(module, point in its tip frame
    /// [m])`, and their exact Jacobian with respect to Q (3P × 3N, block lower-triangular: a point
    /// on module n does not move with modules beyond n).
    pub fn points_jacobian(
        &self,
        qs: &[Vec3<f64>],
        points: &[(usize, [f64; 3])],
    ) -> (Vec<[f64; 3]>, DMatrix<f64>) {
        let n = qs.len();
        let frames = ArmFrames::new(&self.robot, qs);
        let positions = points
            .iter()
            .map(|(m, x)| frames.tips[*m].apply(&Vec3::from(*x)).into())
            .collect();
        let mut jac = DMatrix::zeros(3 * points.len(), 3 * n);
        for b in 0..n {
            // The frames with module b's q as 3-dual numbers: one pass gives every point's block.
            let lifted: Vec<Vec3<DualSVec64<3>>> = qs
                .iter()
                .enumerate()
                .map(|(k, q)| {
                    if k == b {
                        Vec3::from_fn(|i, _| {
                            DualSVec64::new(
                                q[i],
                                num_dual::Derivative::some(SVector::<f64, 3>::from_fn(|j, _| {
                                    if j == i {
                                        1.0
                                    } else {
                                        0.0
                                    }
                                })),
                            )
                        })
                    } else {
                        q.map(DualSVec64::from)
                    }
                })
                .collect();
            let frames = ArmFrames::new(&self.robot, &lifted);
            for (r, (m, x)) in points.iter().enumerate() {
                if *m < b {
                    continue;
                }
                let p = frames.tips[*m].apply(&Vec3::from(*x).map(DualSVec64::from));
                for i in 0..3 {
                    if let Some(d) = p[i].eps.0.as_ref() {
                        for k in 0..3 {
                            jac[(3 * r + i, 3 * b + k)] = d[k];
                        }
                    }
                }
            }
        }
        (positions, jac)
    }

    /// [`points_jacobian`](Self::points_jacobian) in closed form (f64): a point fixed to module
    /// m's tip frame moves with module b ≤ m's coordinate `q_bj` as a point carried by b's tip
    /// frame, `∂x/∂q_bj = R_b v_bj + (R_b ω_bj) × (x − o_b)`, with `R_b` the rotation of b's base
    /// frame, `o_b` the origin of its tip frame, and `v_bj`, `ω_bj` the columns of the tip's
    /// position and angular-velocity Jacobians in the base frame ([`ModuleKinematics`]). Equal to
    /// the dual-number definition (unit test below); it costs a fraction of its passes.
    ///
    /// [`ModuleKinematics`]: crate::kinematics::ModuleKinematics
    pub(crate) fn points_jacobian_closed(
        &self,
        qs: &[Vec3<f64>],
        points: &[(usize, [f64; 3])],
    ) -> (Vec<[f64; 3]>, DMatrix<f64>) {
        let n = qs.len();
        let mut links = Vec::with_capacity(n);
        crate::kinematics::chain_links(&self.twist_frames, qs, &mut links);
        let positions: Vec<Vec3<f64>> = points
            .iter()
            .map(|(m, x)| links[*m].tip.apply(&Vec3::from(*x)))
            .collect();
        let mut jac = DMatrix::zeros(3 * points.len(), 3 * n);
        for (b, link) in links.iter().enumerate() {
            let rotation = link.base.rotation;
            let v = rotation * link.kinematics.tip_position_jacobian;
            let w = rotation * link.kinematics.tip_angular_jacobian;
            for (r, (m, _)) in points.iter().enumerate() {
                if *m < b {
                    continue;
                }
                let arm = positions[r] - link.tip.translation;
                for j in 0..3 {
                    let column = v.column(j) + w.column(j).cross(&arm);
                    for i in 0..3 {
                        jac[(3 * r + i, 3 * b + j)] = column[i];
                    }
                }
            }
        }
        (positions.iter().map(|x| [x[0], x[1], x[2]]).collect(), jac)
    }

    /// `dX/dp` and the compliance `dX/dF` at the equilibrium `qs` under `pressures_pa` and `loads`
    /// (see the module docs). `qs` must be an equilibrium (e.g. from
    /// [`forward_statics`](Self::forward_statics)); the force acts at the tip of `force_module`.
    ///
    /// # Errors
    /// Wrong module counts, non-finite input, a configuration outside the model's domain, or a
    /// singular stiffness.
    pub fn equilibrium_jacobians(
        &self,
        qs: &[[f64; 3]],
        pressures_pa: &[[f64; CHANNELS]],
        loads: &Loads,
        force_module: usize,
    ) -> Result<EquilibriumJacobians, ControlError> {
        let nmod = self.module_count();
        self.validate_inputs(qs.len(), loads)?;
        self.validate_inputs(pressures_pa.len(), loads)?;
        if force_module >= nmod {
            return Err(ControlError::TargetModule {
                module: ModuleIndex::new(force_module),
                modules: nmod,
            });
        }
        for (n, p) in pressures_pa.iter().enumerate() {
            if !p.iter().all(|v| v.is_finite()) {
                return Err(super::StaticsError::NotFinite {
                    module: ModuleIndex::new(n),
                    what: "pressure",
                }
                .into());
            }
        }
        let q: Vec<Vec3<f64>> = qs.iter().map(|q| Vec3::from(*q)).collect();
        self.check_pose(&q).map_err(super::StaticsError::from)?;
        let k = self.residual_jacobian(&q, pressures_pa, loads);
        self.jacobians_with_stiffness(&q, k, force_module)
    }

    /// Forward statics from `pressures_pa`, then [`equilibrium_jacobians`](Self::equilibrium_jacobians)
    /// at the equilibrium found.
    ///
    /// # Errors
    /// As `equilibrium_jacobians`, and [`ControlError::NotConverged`] when forward statics does not
    /// converge.
    pub fn jacobians_at_pressures(
        &self,
        pressures_pa: &[[f64; CHANNELS]],
        loads: &Loads,
        options: &ForwardOptions,
        force_module: usize,
    ) -> Result<EquilibriumJacobians, ControlError> {
        let sol = self.forward_statics(pressures_pa, loads, options)?;
        if !sol.converged {
            return Err(ControlError::NotConverged(sol.termination.to_string()));
        }
        self.equilibrium_jacobians(&sol.q, pressures_pa, loads, force_module)
    }

    /// The Jacobians given the stiffness `K` at Q (the bounded inverse reuses its own `K`).
    pub(crate) fn jacobians_with_stiffness(
        &self,
        q: &[Vec3<f64>],
        k: DMatrix<f64>,
        force_module: usize,
    ) -> Result<EquilibriumJacobians, ControlError> {
        let nmod = q.len();
        let mut points: Vec<(usize, [f64; 3])> = (0..nmod).map(|n| (n, self.markers[n])).collect();
        points.push((force_module, [0.0; 3]));
        let (positions, jx) = self.points_jacobian_closed(q, &points);
        let mut rhs = DMatrix::zeros(3 * nmod, 3 * nmod + 3);
        for n in 0..nmod {
            rhs.fixed_view_mut::<3, 3>(3 * n, 3 * n)
                .copy_from(&self.pressure_matrix(n, &q[n]));
        }
        // J_Fᵀ: the force point's rows of ∂x/∂Q, transposed.
        let jf = jx.rows(3 * nmod, 3).transpose();
        rhs.columns_mut(3 * nmod, 3).copy_from(&jf);
        let lu = k.lu();
        let sol = lu.solve(&rhs).ok_or(ControlError::SingularStiffness)?;
        if !sol.iter().all(|v| v.is_finite()) {
            return Err(ControlError::SingularStiffness);
        }
        let jxq = jx.rows(0, 3 * nmod).into_owned();
        let dq_dp = sol.columns(0, 3 * nmod).into_owned();
        Ok(EquilibriumJacobians {
            q: q.iter().map(|q| [q[0], q[1], q[2]]).collect(),
            tracked_world_m: positions[..nmod].to_vec(),
            dx_dp: &jxq * &dq_dp,
            dx_df: &jxq * sol.columns(3 * nmod, 3),
            force_module: ModuleIndex::new(force_module),
            dq_dp,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Robot;

    /// The closed-form point Jacobian equals the dual-number one (1e-12 of its largest entry) on
    /// a bent three-module arm with twists, for tracked points off the axis and a tip point.
    #[test]
    fn the_closed_form_points_jacobian_equals_the_dual_numbers() {
        let mut text = String::from("name = \"t\"\nsection = \"closed\"\n");
        for twist in [-31.2, 2.4, 15.0] {
            text += &format!(
                "\n[[module]]\nlength_mm = 22.0\nouter_radius_mm = 14.1\npassage_radius_mm = 2.5\n\
                 youngs_modulus_kpa = 40.0\nmass_g = 5.0\ntwist_deg = {twist:?}\n\
                 [module.chamber_triad]\naxis_radius_mm = 8.0\ninner_radius_mm = 2.0\n\
                 outer_radius_mm = 3.0\nbraid_angle_deg = 85.0\n"
            );
        }
        let arm = Arm::from_description(Robot::from_toml_str(&text, "t").unwrap()).unwrap();
        let qs = [
            Vec3::new(0.31, -0.42, 0.023),
            Vec3::new(-0.7, 0.25, 0.021),
            Vec3::new(1e-9, 0.9, 0.026),
        ];
        let points = [
            (0, [0.0, 0.004, 0.0]),
            (1, [0.003, 0.005, -0.002]),
            (2, [0.0; 3]),
            (1, [0.0; 3]),
        ];
        let (xd, jd) = arm.points_jacobian(&qs, &points);
        let (xc, jc) = arm.points_jacobian_closed(&qs, &points);
        for (a, b) in xd.iter().zip(&xc) {
            for i in 0..3 {
                assert!((a[i] - b[i]).abs() <= 1e-15, "{a:?} vs {b:?}");
            }
        }
        let scale = jd.amax();
        assert!(scale > 1e-3);
        assert!((&jd - &jc).amax() <= 1e-12 * scale, "{jd} vs {jc}");
    }
}
