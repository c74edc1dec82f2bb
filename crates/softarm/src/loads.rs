//! External loads and gravity (MODEL.md §5).
//!
//! * Gravity acts on each module at its mid-arc point and on each rigid tip body at its centre of
//!   mass: `V_g = −Σ m g·r` (world frame).
//! * A point force `f` (world frame) at a point given in a module's tip frame: `V_f = −f·r`.
//! * A moment `M` (world frame) on a module's tip is not a potential load; its generalised force is
//!   `Q_i = M·ω_i` with `[ω_i]× = (∂R/∂q_i) Rᵀ`. A rotation of module m moves every frame distal
//!   to it rigidly, so `Q_m = (Σ_{n ≥ m} M_n) · A_m J_ω(q_m)`, `A_m` = rotation of module m's base frame.

use crate::kinematics::{arc_transform, chain, tip_angular_jacobian, tip_transform, Transform};
use crate::math::{c, Scalar, Vec3};
use crate::robot::Robot;

/// A force applied at a point fixed to a module's tip frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PointForce {
    /// Module index, 0-based.
    pub module: usize,
    /// Point of application in the module's tip frame [m].
    pub point_tip_m: [f64; 3],
    /// Force in the world frame [N].
    pub force_world_n: [f64; 3],
}

/// A moment applied to a module's tip.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TipMoment {
    /// Module index, 0-based.
    pub module: usize,
    /// Moment in the world frame [N·m].
    pub moment_world_nm: [f64; 3],
}

/// External loads on the arm (gravity and tip bodies come from the robot description).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Loads {
    /// Point forces.
    pub forces: Vec<PointForce>,
    /// Tip moments.
    pub moments: Vec<TipMoment>,
}

impl Loads {
    /// No external load.
    pub fn none() -> Loads {
        Loads::default()
    }

    /// A force [N] and a moment [N·m] (world frame) on the tip of each module; zero entries are
    /// dropped.
    pub fn at_tips(per_module: &[([f64; 3], [f64; 3])]) -> Loads {
        let mut l = Loads::default();
        for (module, (f, m)) in per_module.iter().enumerate() {
            if f.iter().any(|v| *v != 0.0) {
                l.forces.push(PointForce {
                    module,
                    point_tip_m: [0.0; 3],
                    force_world_n: *f,
                });
            }
            if m.iter().any(|v| *v != 0.0) {
                l.moments.push(TipMoment {
                    module,
                    moment_world_nm: *m,
                });
            }
        }
        l
    }

    /// True when there are tip moments (the equilibrium equations are then not a gradient).
    pub fn has_moments(&self) -> bool {
        !self.moments.is_empty()
    }

    /// Every number finite and every module index below `modules`.
    pub fn check(&self, modules: usize) -> Result<(), String> {
        for f in &self.forces {
            if f.module >= modules {
                return Err(format!(
                    "a force is applied to module {}, but the robot has {modules}",
                    f.module + 1
                ));
            }
            if !f
                .force_world_n
                .iter()
                .chain(&f.point_tip_m)
                .all(|v| v.is_finite())
            {
                return Err(format!(
                    "module {}: force or its point is not finite",
                    f.module + 1
                ));
            }
        }
        for m in &self.moments {
            if m.module >= modules {
                return Err(format!(
                    "a moment is applied to module {}, but the robot has {modules}",
                    m.module + 1
                ));
            }
            if !m.moment_world_nm.iter().all(|v| v.is_finite()) {
                return Err(format!("module {}: moment is not finite", m.module + 1));
            }
        }
        Ok(())
    }
}

/// Frames of the arm at configuration `qs`: base frames of the modules and their tip frames.
pub struct ArmFrames<S: Scalar> {
    /// Base frame of each module (world).
    pub bases: Vec<Transform<S>>,
    /// Tip frame of each module (world), before the next module's twist.
    pub tips: Vec<Transform<S>>,
}

impl<S: Scalar> ArmFrames<S> {
    /// Chains the modules (MODEL.md §2).
    pub fn new(robot: &Robot, qs: &[Vec3<S>]) -> Self {
        let twists: Vec<f64> = robot.modules.iter().map(|m| m.twist_rad).collect();
        let mut bases = chain(&twists, qs);
        bases.pop();
        let tips = bases
            .iter()
            .zip(qs)
            .map(|(b, q)| b.compose(&tip_transform(q)))
            .collect();
        ArmFrames { bases, tips }
    }
}

/// Potential of gravity (modules and tip bodies) and of the point forces, `V` [J].
pub fn loads_potential<S: Scalar>(robot: &Robot, qs: &[Vec3<S>], loads: &Loads) -> S {
    let frames = ArmFrames::new(robot, qs);
    let g = Vec3::from(robot.gravity_m_s2).map(c::<S>);
    let mut v = S::zero();
    for (n, m) in robot.modules.iter().enumerate() {
        if m.mass_kg != 0.0 {
            let com = frames.bases[n].apply(&arc_transform(&qs[n], 0.5).translation);
            v -= g.dot(&com) * c::<S>(m.mass_kg);
        }
        for b in &m.tip_bodies {
            let r = frames.tips[n].apply(&Vec3::from(b.offset_m).map(c::<S>));
            v -= g.dot(&r) * c::<S>(b.mass_kg);
        }
    }
    for f in &loads.forces {
        let r = frames.tips[f.module].apply(&Vec3::from(f.point_tip_m).map(c::<S>));
        v -= Vec3::from(f.force_world_n).map(c::<S>).dot(&r);
    }
    v
}

/// Generalised forces of the tip moments, `Q_M` per module (units of ∂Π/∂q: J per unit of q).
pub fn moment_forces<S: Scalar>(robot: &Robot, qs: &[Vec3<S>], loads: &Loads) -> Vec<Vec3<S>> {
    let n = robot.modules.len();
    let mut out = vec![Vec3::zeros(); n];
    if loads.moments.is_empty() {
        return out;
    }
    let frames = ArmFrames::new(robot, qs);
    // Σ_{k ≥ m} M_k, from the tip down.
    let mut distal = vec![Vec3::<S>::zeros(); n + 1];
    for mo in &loads.moments {
        distal[mo.module] += Vec3::from(mo.moment_world_nm).map(c::<S>);
    }
    for m in (0..n).rev() {
        let next = distal[m + 1];
        distal[m] += next;
    }
    for m in 0..n {
        let jw = frames.bases[m].rotation * tip_angular_jacobian(&qs[m]);
        out[m] = jw.transpose() * distal[m];
    }
    out
}
