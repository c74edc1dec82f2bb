//! Inverse statics (poses → pressures): per module `A p_n = b_n` (MODEL.md §6).

use super::{Arm, StaticsError, FEASIBILITY_SLACK};
use crate::kinematics::{q_from_world_points, Arc, Transform};
use crate::loads::Loads;
use crate::math::Vec3;
use crate::robot::CHANNELS;

/// Result of inverse statics for one module.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ModuleInverse {
    /// Channel pressures \[Pa\] (gauge), channel 1..3.
    pub pressures_pa: [f64; CHANNELS],
    /// q = (Θx \[rad\], Θz \[rad\], l \[m\]).
    pub q: [f64; 3],
    /// (κ, φ, l) view.
    pub arc: Arc,
    /// Tip frame in the world: rotation (row-major) and origin \[m\].
    pub tip_rotation: [[f64; 3]; 3],
    /// Tip origin in the world \[m\].
    pub tip_world_m: [f64; 3],
    /// All pressures within `0 ≤ p ≤ max_pressure` (up to [`FEASIBILITY_SLACK`]).
    pub feasible: bool,
    /// Why not feasible (empty when feasible).
    pub status: String,
}

/// Result of inverse statics for a pose of the arm.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct InverseSolution {
    /// Per module, from the base.
    pub modules: Vec<ModuleInverse>,
}

impl InverseSolution {
    /// Every module feasible.
    pub fn feasible(&self) -> bool {
        self.modules.iter().all(|m| m.feasible)
    }
}

impl Arm {
    /// Inverse statics: the channel pressures that hold each module's tracked point at the given
    /// world position \[m\] (module tips when no marker is set), under gravity, tip bodies and `loads`.
    pub fn inverse_statics(
        &self,
        points_world_m: &[[f64; 3]],
        loads: &Loads,
    ) -> Result<InverseSolution, StaticsError> {
        self.validate_inputs(points_world_m.len(), loads)?;
        for (n, p) in points_world_m.iter().enumerate() {
            if !p.iter().all(|v| v.is_finite()) {
                return Err(StaticsError::NotFinite {
                    module: n + 1,
                    what: "tip position",
                });
            }
        }
        let (twists, markers) = (&self.twists, &self.markers);
        let pts: Vec<Vec3<f64>> = points_world_m.iter().map(|p| Vec3::from(*p)).collect();
        let qs = q_from_world_points(twists, markers, &pts)?;
        self.inverse_statics_q(&qs, loads)
    }

    /// Inverse statics at a given configuration Q (one q per module).
    pub fn inverse_statics_q(
        &self,
        qs: &[Vec3<f64>],
        loads: &Loads,
    ) -> Result<InverseSolution, StaticsError> {
        self.validate_inputs(qs.len(), loads)?;
        self.check_pose(qs)?;
        let (b, frames) = self.equilibrium_rhs(qs, loads);
        let mut modules = Vec::with_capacity(qs.len());
        for (n, q) in qs.iter().enumerate() {
            let a = self.pressure_matrix(n, q);
            let p = a
                .lu()
                .solve(&b[n])
                .ok_or(StaticsError::SingularLayout { module: n + 1 })?;
            let pmax = self.robot.modules[n].max_pressure_pa;
            // Rounding allowance: a pose computed from 0 kPa comes back as −1e-15 kPa.
            let slack = FEASIBILITY_SLACK * pmax;
            let mut status = Vec::new();
            for (k, pk) in p.iter().enumerate() {
                if *pk < -slack {
                    status.push(format!("channel {} needs {:.4} kPa < 0", k + 1, pk / 1e3));
                } else if *pk > pmax + slack {
                    status.push(format!(
                        "channel {} needs {:.4} kPa > max {:.4} kPa",
                        k + 1,
                        pk / 1e3,
                        pmax / 1e3
                    ));
                }
            }
            let tip: &Transform<f64> = &frames.tips[n];
            let r = tip.rotation;
            modules.push(ModuleInverse {
                pressures_pa: [p[0], p[1], p[2]],
                q: [q[0], q[1], q[2]],
                arc: Arc::from_q(q),
                tip_rotation: [
                    [r[(0, 0)], r[(0, 1)], r[(0, 2)]],
                    [r[(1, 0)], r[(1, 1)], r[(1, 2)]],
                    [r[(2, 0)], r[(2, 1)], r[(2, 2)]],
                ],
                tip_world_m: [tip.translation[0], tip.translation[1], tip.translation[2]],
                feasible: status.is_empty(),
                status: status.join("; "),
            });
        }
        Ok(InverseSolution { modules })
    }
}
