//! External loads and gravity (MODEL.md §5).
//!
//! * Gravity acts on each module at its mid-arc point and on each rigid tip body at its centre of
//!   mass: `V_g = −Σ m g·r` (world frame).
//! * A point force `f` (world frame) at a point given in a module's tip frame: `V_f = −f·r`.
//! * A moment `M` (world frame) on a module's tip is not a potential load; its generalised force is
//!   `Q_i = M·ω_i` with `[ω_i]× = (∂R/∂q_i) Rᵀ`. A rotation of module m moves every frame distal
//!   to it rigidly, so `Q_m = (Σ_{n ≥ m} M_n) · A_m J_ω(q_m)`, `A_m` = rotation of module m's base frame.

/// The frames of the chain, defined in [`kinematics`](crate::kinematics); re-exported here,
/// where the loads are evaluated on them.
pub use crate::kinematics::ArmFrames;
use crate::kinematics::{
    arc_transform, tip_angular_jacobian, tip_kinematics, tip_position_jacobian, ChainLink,
    ModuleKinematics,
};
use crate::limits;
use crate::math::{c, mul3tv, Scalar, Vec3};
use crate::robot::Robot;

/// A force applied at a point fixed to a module's tip frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PointForce {
    /// Module index, 0-based.
    pub module: usize,
    /// Point of application in the module's tip frame \[m\].
    pub point_tip_m: [f64; 3],
    /// Force in the world frame \[N\].
    pub force_world_n: [f64; 3],
}

/// A moment applied to a module's tip.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TipMoment {
    /// Module index, 0-based.
    pub module: usize,
    /// Moment in the world frame \[N·m\].
    pub moment_world_nm: [f64; 3],
}

/// A measured wrench on one module: a force at a point of its tip frame and a moment.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct ModuleWrench {
    /// Force, world frame \[N\].
    pub force_world_n: [f64; 3],
    /// Moment, world frame \[N·m\].
    pub moment_world_nm: [f64; 3],
    /// Where the force acts, module tip frame \[m\]; `None` = the module's default load point.
    pub point_tip_m: Option<[f64; 3]>,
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

    /// A force \[N\] and a moment \[N·m\] (world frame) on the tip of each module; zero entries are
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

    /// A force \[N\] and a moment \[N·m\] (world frame) per module, each force at its own point of
    /// its module's tip frame \[m\] or, where that is `None`, at the module's default load point
    /// ([`Module::load_point_m`](crate::robot::Module::load_point_m)); zero entries are dropped.
    /// `per_module` has at most one entry per module of `robot`.
    pub fn at_points(robot: &Robot, per_module: &[ModuleWrench]) -> Loads {
        let mut l = Loads::default();
        for (module, (w, m)) in per_module.iter().zip(&robot.modules).enumerate() {
            if w.force_world_n.iter().any(|v| *v != 0.0) {
                l.forces.push(PointForce {
                    module,
                    point_tip_m: w.point_tip_m.unwrap_or(m.load_point_m),
                    force_world_n: w.force_world_n,
                });
            }
            if w.moment_world_nm.iter().any(|v| *v != 0.0) {
                l.moments.push(TipMoment {
                    module,
                    moment_world_nm: w.moment_world_nm,
                });
            }
        }
        l
    }

    /// True when there are tip moments (the equilibrium equations are then not a gradient).
    pub fn has_moments(&self) -> bool {
        !self.moments.is_empty()
    }

    /// Every number finite and within the accepted magnitudes ([`crate::limits`]: forces,
    /// moments, points of application), every module index below `modules`.
    ///
    /// # Errors
    /// The first [`LoadsError`] found.
    pub fn check(&self, modules: usize) -> Result<(), LoadsError> {
        let beyond = |module: usize, quantity, unit, value: f64, limit| LoadsError::BeyondLimit {
            module,
            quantity,
            unit,
            value,
            limit,
        };
        for f in &self.forces {
            if f.module >= modules {
                return Err(LoadsError::NoSuchModule {
                    load: "force",
                    module: f.module,
                    modules,
                });
            }
            if !f
                .force_world_n
                .iter()
                .chain(&f.point_tip_m)
                .all(|v| v.is_finite())
            {
                return Err(LoadsError::NotFinite {
                    module: f.module,
                    quantity: "force or its point",
                });
            }
            if let Some(v) = f
                .force_world_n
                .iter()
                .find(|v| !limits::within(**v, limits::MAX_FORCE_N))
            {
                return Err(beyond(f.module, "force", "N", *v, limits::MAX_FORCE_N));
            }
            if let Some(v) = f
                .point_tip_m
                .iter()
                .find(|v| !limits::within(**v, limits::MAX_POSITION_M))
            {
                return Err(beyond(
                    f.module,
                    "point of application",
                    "m",
                    *v,
                    limits::MAX_POSITION_M,
                ));
            }
        }
        for m in &self.moments {
            if m.module >= modules {
                return Err(LoadsError::NoSuchModule {
                    load: "moment",
                    module: m.module,
                    modules,
                });
            }
            if !m.moment_world_nm.iter().all(|v| v.is_finite()) {
                return Err(LoadsError::NotFinite {
                    module: m.module,
                    quantity: "moment",
                });
            }
            if let Some(v) = m
                .moment_world_nm
                .iter()
                .find(|v| !limits::within(**v, limits::MAX_MOMENT_NM))
            {
                return Err(beyond(m.module, "moment", "N·m", *v, limits::MAX_MOMENT_NM));
            }
        }
        Ok(())
    }
}

/// Loads that cannot be applied to a robot ([`Loads::check`]). Modules are 0-based here and
/// printed from 1.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LoadsError {
    /// A load on a module the robot does not have.
    #[error("a {load} is applied to module {}, but the robot has {modules}", module + 1)]
    NoSuchModule {
        /// `force` or `moment`.
        load: &'static str,
        /// Module index (0-based).
        module: usize,
        /// The robot's module count.
        modules: usize,
    },
    /// A number that is not finite.
    #[error("module {}: {quantity} is not finite", module + 1)]
    NotFinite {
        /// Module index (0-based).
        module: usize,
        /// `force or its point` or `moment`.
        quantity: &'static str,
    },
    /// A component beyond the accepted magnitude ([`crate::limits`]).
    #[error("module {}: {quantity} component {value:e} {unit} beyond the accepted magnitude {limit:e} {unit}", module + 1)]
    BeyondLimit {
        /// Module index (0-based).
        module: usize,
        /// `force`, `point of application` or `moment`.
        quantity: &'static str,
        /// Its unit (N, m, N·m).
        unit: &'static str,
        /// The component.
        value: f64,
        /// The accepted magnitude.
        limit: f64,
    },
}

/// Potential of gravity (modules and tip bodies) and of the point forces, `V` \[J\].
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
        let jw = tip_angular_jacobian(&qs[m]);
        out[m] = mul3tv(&jw, &mul3tv(&frames.bases[m].rotation, &distal[m]));
    }
    out
}

/// Generalised forces of every load on every module, `Q_n = −∂V/∂q_n + Q_M,n` (units of ∂Π/∂q).
///
/// By virtual work through the chain instead of differentiating V: a sweep from the tip gathers,
/// for each module, the resultant force `F` and moment `M` (about its tip) of everything distal to
/// its tip (later modules' weights, tip bodies, point forces, tip moments); then
/// `Q_n,i = F·v_i + M·ω_i + F_com·(∂r_com/∂q_i)`, with `v_i`, `ω_i` the world velocities of the tip
/// frame (analytic Jacobians). Equal to `−∇V + Q_M` (tested), without nested dual numbers.
pub fn generalized_forces<S: Scalar>(robot: &Robot, qs: &[Vec3<S>], loads: &Loads) -> Vec<Vec3<S>> {
    generalized_forces_and_frames(robot, qs, loads).0
}

/// [`generalized_forces`] and the frames they were computed with.
pub fn generalized_forces_and_frames<S: Scalar>(
    robot: &Robot,
    qs: &[Vec3<S>],
    loads: &Loads,
) -> (Vec<Vec3<S>>, ArmFrames<S>) {
    let frames = ArmFrames::new(robot, qs);
    (
        generalized_forces_in_frames(robot, qs, loads, &frames),
        frames,
    )
}

/// [`generalized_forces`] on given frames of the chain at `qs` (e.g. [`ArmFrames::with_twists`]).
pub fn generalized_forces_in_frames<S: Scalar>(
    robot: &Robot,
    qs: &[Vec3<S>],
    loads: &Loads,
    frames: &ArmFrames<S>,
) -> Vec<Vec3<S>> {
    let n = robot.modules.len();
    let g = Vec3::from(robot.gravity_m_s2).map(c::<S>);
    // Per module: loads attached to its tip frame (force, moment about the world origin).
    let mut tip_force = vec![Vec3::<S>::zeros(); n];
    let mut tip_moment = vec![Vec3::<S>::zeros(); n];
    let mut add = |k: usize, r: Vec3<S>, f: Vec3<S>| {
        tip_force[k] += f;
        tip_moment[k] += r.cross(&f);
    };
    for (k, m) in robot.modules.iter().enumerate() {
        for b in &m.tip_bodies {
            let r = frames.tips[k].apply(&Vec3::from(b.offset_m).map(c::<S>));
            add(k, r, g * c::<S>(b.mass_kg));
        }
    }
    for f in &loads.forces {
        let r = frames.tips[f.module].apply(&Vec3::from(f.point_tip_m).map(c::<S>));
        add(f.module, r, Vec3::from(f.force_world_n).map(c::<S>));
    }
    for mo in &loads.moments {
        tip_moment[mo.module] += Vec3::from(mo.moment_world_nm).map(c::<S>);
    }
    // Weight of each module at its mid-arc point and the local Jacobian of that point.
    let coms: Vec<(Vec3<S>, Vec3<S>)> = robot
        .modules
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let r = frames.bases[k].apply(&arc_transform(&qs[k], 0.5).translation);
            (r, g * c::<S>(m.mass_kg))
        })
        .collect();
    let mut out = vec![Vec3::zeros(); n];
    // Resultant distal to the tip of module k: force F and moment about the world origin Mo.
    let (mut f_d, mut mo_d) = (Vec3::<S>::zeros(), Vec3::<S>::zeros());
    for k in (0..n).rev() {
        f_d += tip_force[k];
        mo_d += tip_moment[k];
        let p_tip = frames.tips[k].translation;
        let m_tip = mo_d - p_tip.cross(&f_d);
        let rb = frames.bases[k].rotation;
        // Qᵢ = vᵢ·F + ωᵢ·M + (∂r_com/∂qᵢ)·F_com with world velocities R_b J: as (R_b J)ᵀ x = Jᵀ (R_bᵀ x).
        let (r_com, f_com) = coms[k];
        let (_, jp, jw) = tip_kinematics(&qs[k]);
        let jcom = tip_position_jacobian(&(qs[k] * c::<S>(0.5)));
        out[k] = mul3tv(&jp, &mul3tv(&rb, &f_d))
            + mul3tv(&jw, &mul3tv(&rb, &m_tip))
            + mul3tv(&jcom, &mul3tv(&rb, &f_com)) * c::<S>(0.5);
        // Module k's own weight is distal to module k − 1's tip.
        f_d += f_com;
        mo_d += r_com.cross(&f_com);
    }
    out
}

/// [`generalized_forces`] in f64 on a chain already walked ([`ChainLink`]s: frames and Jacobians
/// of every module), the hot path of inverse statics: the same sweep from the tip, the loads of
/// each module gathered as the sweep reaches it (no per-call buffers). `emit(n, Q_n)` receives the
/// modules from the tip down.
pub fn generalized_forces_on_chain(
    robot: &Robot,
    links: &[ChainLink],
    loads: &Loads,
    mut emit: impl FnMut(usize, Vec3<f64>),
) {
    let g = Vec3::from(robot.gravity_m_s2);
    // Resultant distal to the tip of module k: force F and moment about the world origin Mo.
    let (mut f_d, mut mo_d) = (Vec3::<f64>::zeros(), Vec3::<f64>::zeros());
    for (k, (m, link)) in robot.modules.iter().zip(links).enumerate().rev() {
        let mut add = |r: Vec3<f64>, f: Vec3<f64>| {
            f_d += f;
            mo_d += r.cross(&f);
        };
        for b in &m.tip_bodies {
            add(link.tip.apply(&Vec3::from(b.offset_m)), g * b.mass_kg);
        }
        for f in loads.forces.iter().filter(|f| f.module == k) {
            add(
                link.tip.apply(&Vec3::from(f.point_tip_m)),
                Vec3::from(f.force_world_n),
            );
        }
        for mo in loads.moments.iter().filter(|mo| mo.module == k) {
            mo_d += Vec3::from(mo.moment_world_nm);
        }
        let m_tip = mo_d - link.tip.translation.cross(&f_d);
        let rb = &link.base.rotation;
        let kin = &link.kinematics;
        let f_com = g * m.mass_kg;
        // Qᵢ = vᵢ·F + ωᵢ·M + (∂r_com/∂qᵢ)·F_com with world velocities R_b J: (R_b J)ᵀ x = Jᵀ (R_bᵀ x).
        emit(
            k,
            mul3tv(&kin.tip_position_jacobian, &mul3tv(rb, &f_d))
                + mul3tv(&kin.tip_angular_jacobian, &mul3tv(rb, &m_tip))
                + mul3tv(&kin.mid_arc_jacobian, &mul3tv(rb, &f_com)),
        );
        // Module k's own weight is distal to module k − 1's tip.
        f_d += f_com;
        mo_d += link.base.apply(&kin.mid_arc_m).cross(&f_com);
    }
}

/// Load stiffness `K_L = ∂Q/∂Q` (3N × 3N) of the generalised forces of [`generalized_forces`], in
/// f64 from the chain's rigid-motion structure (the residual's Jacobian is the elastic Hessian
/// minus this): [`load_stiffness_blocks`] as a dense matrix.
pub fn load_stiffness(robot: &Robot, qs: &[Vec3<f64>], loads: &Loads) -> nalgebra::DMatrix<f64> {
    let blocks = load_stiffness_blocks(robot, qs, loads);
    let n = blocks.diagonal.len();
    let mut k = nalgebra::DMatrix::zeros(3 * n, 3 * n);
    for b in 0..n {
        for a in 0..n {
            k.fixed_view_mut::<3, 3>(3 * b, 3 * a)
                .copy_from(&blocks.block(b, a));
        }
    }
    k
}

/// The load stiffness `K_L` of [`load_stiffness`] in its chain form: 3×3 diagonal blocks and, off
/// the diagonal, products of one 3×3 factor per module.
///
/// For modules a < b everything carried by module b moves rigidly with module a's twist, so
/// `∂u/∂q_aj = ω_aj × u` for any point velocity `u = ∂r/∂q_bi` and `∂ω_bi/∂q_aj = ω_aj × ω_bi`:
/// `K[bi, aj] = ω_aj · C_bi`, `C_bi = Σ u_bi × f + ω_bi × M_d`, and `K[bi, aj] = ω_bi · (C_aj − ω_aj × M_d)`
/// for a > b. The diagonal blocks are local: the Hessian of `f_loc·p(q) + tr(Gᵀ R(q)) +
/// f_com·p(q/2)` and the Jacobian of `J_ω(q)ᵀ M_loc`, in f64 closed form (`LocalLoads`).
#[derive(Debug, Clone, PartialEq)]
pub struct LoadStiffnessBlocks {
    /// `K_L[b, b]` per module.
    pub diagonal: Vec<crate::math::Mat3<f64>>,
    /// `Ω_b`: columns the world angular velocities `ω_bi` of module b's tip frame.
    pub omega: Vec<crate::math::Mat3<f64>>,
    /// `C_b`: columns `C_bi` (below the diagonal `K_L[b, a] = C_bᵀ Ω_a`, b > a).
    pub c_full: Vec<crate::math::Mat3<f64>>,
    /// `C'_b`: columns `C_bi − ω_bi × M_d,b` (above the diagonal `K_L[b, a] = Ω_bᵀ C'_a`, b < a).
    pub c_points: Vec<crate::math::Mat3<f64>>,
}

impl LoadStiffnessBlocks {
    /// The 3×3 block `K_L[b, a]`.
    pub fn block(&self, b: usize, a: usize) -> crate::math::Mat3<f64> {
        match a.cmp(&b) {
            std::cmp::Ordering::Less => self.c_full[b].transpose() * self.omega[a],
            std::cmp::Ordering::Equal => self.diagonal[b],
            std::cmp::Ordering::Greater => self.omega[b].transpose() * self.c_points[a],
        }
    }
}

/// The loads distal to one module's tip as seen in its base frame, for the diagonal block of the
/// load stiffness: `K_L[b, b] = ∂φ/∂q_b` of the local generalised force [`LocalLoads::forces`].
#[derive(Debug, Clone, Copy)]
struct LocalLoads {
    /// `f_loc`: the resultant force on the tip's rigid load points \[N\].
    force: Vec3<f64>,
    /// `G = Σ f_loc xᵀ`, x the points in the tip frame \[N·m\].
    moment_of_points: crate::math::Mat3<f64>,
    /// `M_loc`: the resultant tip moment distal to the module \[N·m\].
    moment: Vec3<f64>,
    /// The module's own weight, acting at its mid-arc point \[N\].
    own_weight: Vec3<f64>,
}

impl LocalLoads {
    /// The definition: `φ(q) = J_pᵀ f_loc + J_ωᵀ (h(q) + M_loc) + ½ J_p(q/2)ᵀ f_own` with
    /// `h = Σ_l R_l × G_l` (columns of the tip rotation R(q) and of G), generic over the scalar
    /// (the f64 sweeps carry its value; its derivative [`stiffness`](Self::stiffness) is tested
    /// against AD of this).
    #[cfg(test)]
    fn forces<S: Scalar>(&self, q: &Vec3<S>) -> Vec3<S> {
        let lift = |v: &Vec3<f64>| v.map(S::from);
        let (rot, jp, jw) = tip_kinematics(q);
        let mut hv = lift(&self.moment);
        for l in 0..3 {
            let rl: Vec3<S> = rot.column(l).into();
            hv += rl.cross(&lift(&Vec3::from(self.moment_of_points.column(l))));
        }
        let half = tip_position_jacobian(&(q * S::from(0.5)));
        mul3tv(&jp, &lift(&self.force))
            + mul3tv(&jw, &hv)
            + mul3tv(&half, &lift(&self.own_weight)) * S::from(0.5)
    }

    /// `∂φ/∂q` of [`forces`](Self::forces) in f64 closed form (held equal to AD of the
    /// definition by a test): the tip position's Hessian contracted with `f_loc` (and with
    /// `f_own` at q/2, a quarter), `∂J_ωᵀ/∂q (h + M_loc)`, and `J_ωᵀ ∂h/∂q` with
    /// `∂h/∂q_j = Σ_l (ω_j × R_l) × G_l` (`∂R/∂q_j = [ω_j]× R`).
    #[cfg(test)]
    fn stiffness(&self, q: &Vec3<f64>) -> crate::math::Mat3<f64> {
        let (rot, _, jw) = tip_kinematics(q);
        self.stiffness_at(q, &rot, &jw)
    }

    /// [`stiffness`](Self::stiffness) with the tip rotation and angular Jacobian at q given.
    fn stiffness_at(
        &self,
        q: &Vec3<f64>,
        rot: &crate::math::Mat3<f64>,
        jw: &crate::math::Mat3<f64>,
    ) -> crate::math::Mat3<f64> {
        use crate::kinematics::{angular_jacobian_derivative_dot, position_hessian_dot};
        use crate::math::{trig_all_with_half, trig_second_from};
        let g = &self.moment_of_points;
        let mut hv = self.moment;
        for l in 0..3 {
            hv += Vec3::from(rot.column(l)).cross(&Vec3::from(g.column(l)));
        }
        // The entire functions at s = θ² and at the half arc s/4, from one sine and cosine.
        let s = q[0] * q[0] + q[1] * q[1];
        let ([sc, cc, dc, dsc, dcc], [sc4, cc4, dsc4, dcc4]) = trig_all_with_half(s);
        let [ddc, ddsc, ddcc] = trig_second_from(s, sc, dsc, dcc);
        let [_, ddsc4, ddcc4] = trig_second_from(0.25 * s, sc4, dsc4, dcc4);
        let mut k = position_hessian_dot(q, &self.force, [cc, dsc, dcc, ddsc, ddcc])
            + position_hessian_dot(
                &(q * 0.5),
                &self.own_weight,
                [cc4, dsc4, dcc4, ddsc4, ddcc4],
            ) * 0.25
            + angular_jacobian_derivative_dot(q, &hv, [cc, dc, dcc, ddc]);
        // J_ωᵀ ∂h/∂q: the column for l is zero (ω_l = 0).
        for j in 0..2 {
            let wj = Vec3::from(jw.column(j));
            let mut dh = Vec3::zeros();
            for l in 0..3 {
                dh += wj
                    .cross(&Vec3::from(rot.column(l)))
                    .cross(&Vec3::from(g.column(l)));
            }
            for i in 0..2 {
                k[(i, j)] += Vec3::from(jw.column(i)).dot(&dh);
            }
        }
        k
    }
}

/// [`LoadStiffnessBlocks`] at Q, in O(N): the aggregates of the loads distal to each module are
/// gathered in one sweep from the tip.
pub fn load_stiffness_blocks(
    robot: &Robot,
    qs: &[Vec3<f64>],
    loads: &Loads,
) -> LoadStiffnessBlocks {
    use crate::math::{mul33, Mat3};

    let n = robot.modules.len();
    let frames = ArmFrames::new(robot, qs);
    let g = Vec3::from(robot.gravity_m_s2);
    let mut blocks = LoadStiffnessBlocks {
        diagonal: vec![Mat3::zeros(); n],
        omega: vec![Mat3::zeros(); n],
        c_full: vec![Mat3::zeros(); n],
        c_points: vec![Mat3::zeros(); n],
    };
    // Aggregates of the points rigidly distal to b's tip (its tip loads and everything carried by
    // later modules): F = Σ f, S = Σ r fᵀ (world), Σ f rᵀ; and M_d = Σ_{k ≥ b} M_k.
    let (mut fd, mut sd, mut fr) = (Vec3::zeros(), Mat3::<f64>::zeros(), Mat3::<f64>::zeros());
    let mut md = Vec3::<f64>::zeros();
    fn add_point(
        (fd, sd, fr): (&mut Vec3<f64>, &mut Mat3<f64>, &mut Mat3<f64>),
        r: Vec3<f64>,
        f: Vec3<f64>,
    ) {
        *fd += f;
        *sd += r * f.transpose();
        *fr += f * r.transpose();
    }
    for b in (0..n).rev() {
        // Loads attached to b's tip frame: its tip bodies and point forces (no temporary lists:
        // this runs once per Newton iteration).
        let tip = &frames.tips[b];
        let module = &robot.modules[b];
        for body in &module.tip_bodies {
            add_point(
                (&mut fd, &mut sd, &mut fr),
                tip.apply(&Vec3::from(body.offset_m)),
                g * body.mass_kg,
            );
        }
        for f in loads.forces.iter().filter(|f| f.module == b) {
            add_point(
                (&mut fd, &mut sd, &mut fr),
                tip.apply(&Vec3::from(f.point_tip_m)),
                Vec3::from(f.force_world_n),
            );
        }
        for mo in loads.moments.iter().filter(|mo| mo.module == b) {
            md += Vec3::from(mo.moment_world_nm);
        }
        let f_own = g * module.mass_kg;
        let rb = frames.bases[b].rotation;
        let p_tip = tip.translation;
        // Tip frame, Jacobians and the mid-arc point from one sine and cosine of θ/2.
        let kin = ModuleKinematics::new(&qs[b]);
        let (rot, jw) = (kin.tip.rotation, kin.tip_angular_jacobian);
        let (w, v) = (mul33(&rb, &jw), mul33(&rb, &kin.tip_position_jacobian));
        let jcom = mul33(&rb, &kin.mid_arc_jacobian);
        let tr = sd.trace();
        for i in 0..3 {
            let wi: Vec3<f64> = w.column(i).into();
            let nu = Vec3::from(v.column(i)) - wi.cross(&p_tip);
            let pts =
                nu.cross(&fd) + (sd * wi - wi * tr) + Vec3::from(jcom.column(i)).cross(&f_own);
            blocks.c_points[b].set_column(i, &pts);
            blocks.c_full[b].set_column(i, &(pts + wi.cross(&md)));
        }
        blocks.omega[b] = w;
        // Diagonal block: local second derivatives. Σ f xᵀ with x = R_tipᵀ (r − p_tip) the point in
        // b's tip frame is (Σ f rᵀ − F p_tipᵀ) R_tip.
        let sfr = (fr - fd * p_tip.transpose()) * tip.rotation;
        let local = LocalLoads {
            force: rb.transpose() * fd,
            moment_of_points: rb.transpose() * sfr,
            moment: rb.transpose() * md,
            own_weight: rb.transpose() * f_own,
        };
        blocks.diagonal[b] = local.stiffness_at(&qs[b], &rot, &jw);
        // Module b's own weight is distal to module b − 1's tip.
        if module.mass_kg != 0.0 {
            add_point(
                (&mut fd, &mut sd, &mut fr),
                frames.bases[b].apply(&kin.mid_arc_m),
                f_own,
            );
        }
    }
    blocks
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::Arc;
    use nalgebra::SVector;
    use num_dual::{gradient, DualSVec64};

    #[test]
    fn bad_loads_are_typed_errors_naming_the_module() {
        let force = |module, force_world_n, point_tip_m| Loads {
            forces: vec![PointForce {
                module,
                point_tip_m,
                force_world_n,
            }],
            moments: vec![],
        };
        let moment = |module, moment_world_nm| Loads {
            forces: vec![],
            moments: vec![TipMoment {
                module,
                moment_world_nm,
            }],
        };
        let cases = [
            (
                force(2, [1.0; 3], [0.0; 3]).check(2),
                LoadsError::NoSuchModule {
                    load: "force",
                    module: 2,
                    modules: 2,
                },
                "a force is applied to module 3, but the robot has 2".to_string(),
            ),
            (
                force(1, [1.0, f64::NAN, 0.0], [0.0; 3]).check(2),
                LoadsError::NotFinite {
                    module: 1,
                    quantity: "force or its point",
                },
                "module 2: force or its point is not finite".to_string(),
            ),
            (
                force(0, [0.0; 3], [0.0, 0.0, 2.0 * limits::MAX_POSITION_M]).check(2),
                LoadsError::BeyondLimit {
                    module: 0,
                    quantity: "point of application",
                    unit: "m",
                    value: 2.0 * limits::MAX_POSITION_M,
                    limit: limits::MAX_POSITION_M,
                },
                format!(
                    "module 1: point of application component {:e} m beyond the accepted magnitude {:e} m",
                    2.0 * limits::MAX_POSITION_M,
                    limits::MAX_POSITION_M
                ),
            ),
            (
                moment(0, [0.0, f64::INFINITY, 0.0]).check(1),
                LoadsError::NotFinite {
                    module: 0,
                    quantity: "moment",
                },
                "module 1: moment is not finite".to_string(),
            ),
            (
                moment(0, [-3.0 * limits::MAX_MOMENT_NM, 0.0, 0.0]).check(1),
                LoadsError::BeyondLimit {
                    module: 0,
                    quantity: "moment",
                    unit: "N·m",
                    value: -3.0 * limits::MAX_MOMENT_NM,
                    limit: limits::MAX_MOMENT_NM,
                },
                format!(
                    "module 1: moment component {:e} N·m beyond the accepted magnitude {:e} N·m",
                    -3.0 * limits::MAX_MOMENT_NM,
                    limits::MAX_MOMENT_NM
                ),
            ),
        ];
        for (got, error, message) in cases {
            assert_eq!(got, Err(error));
            assert_eq!(got.unwrap_err().to_string(), message);
        }
        assert_eq!(force(1, [1.0; 3], [0.01; 3]).check(2), Ok(()));
    }

    /// The closed-form diagonal block against AD of its definition, at the straight pose, small
    /// and large bends (both sides of the series thresholds of the kinematics).
    #[test]
    fn the_local_load_stiffness_equals_ad_of_the_local_forces() {
        let local = LocalLoads {
            force: Vec3::new(0.3, -1.2, 0.5),
            moment_of_points: crate::math::Mat3::new(
                0.01, -0.02, 0.005, 0.03, 0.004, -0.01, -0.006, 0.02, 0.015,
            ),
            moment: Vec3::new(0.004, -0.01, 0.02),
            own_weight: Vec3::new(0.0, -0.05, 0.01),
        };
        for q in [
            Vec3::new(0.0, 0.0, 0.02),
            Vec3::new(1e-5, -3e-5, 0.02),
            Vec3::new(0.06, -0.05, 0.021),
            Vec3::new(0.3, 0.4, 0.025),
            Vec3::new(-1.8, 2.2, 0.03),
            Vec3::new(4.0, -3.9, 0.05),
        ] {
            let (_, ad) = num_dual::jacobian(|q: SVector<DualSVec64<3>, 3>| local.forces(&q), &q);
            let got = local.stiffness(&q);
            assert!(
                (got - ad).amax() <= 1e-13 * ad.amax(),
                "q = {q}: {got} vs AD {ad}"
            );
        }
    }

    #[test]
    fn load_stiffness_equals_the_ad_jacobian_of_the_generalized_forces() {
        let (robot, qs, loads) = three_module_case();
        let k = load_stiffness(&robot, &qs, &loads);
        let n = qs.len();
        for m in 0..n {
            let (_, jm) = num_dual::jacobian(
                |qm: SVector<DualSVec64<3>, 3>| {
                    let lifted: Vec<Vec3<DualSVec64<3>>> = qs
                        .iter()
                        .enumerate()
                        .map(|(j, q)| if j == m { qm } else { q.map(DualSVec64::from) })
                        .collect();
                    let f = generalized_forces(&robot, &lifted, &loads);
                    nalgebra::DVector::from_iterator(
                        3 * n,
                        f.iter().flat_map(|v| v.iter().copied()),
                    )
                },
                &qs[m],
            );
            let got = k.columns(3 * m, 3);
            assert!(
                (got - &jm).amax() <= 1e-12 * jm.amax(),
                "columns of module {m}:\n{got}\nvs AD\n{jm}"
            );
        }
    }

    /// With the twists as dual numbers, the derivative of the generalised forces with respect to
    /// a twist equals a central difference of the f64 forces over robots with that twist moved.
    #[test]
    fn twist_derivative_of_the_generalized_forces_matches_differences() {
        let (robot, qs, loads) = three_module_case();
        let frames = ArmFrames::with_twists(
            &robot
                .modules
                .iter()
                .map(|m| m.twist_rad)
                .collect::<Vec<_>>(),
            &qs,
        );
        let plain = generalized_forces(&robot, &qs, &loads);
        let same = generalized_forces_in_frames(&robot, &qs, &loads, &frames);
        for (a, b) in plain.iter().zip(&same) {
            assert!((a - b).amax() <= 1e-15 * a.amax().max(1e-12), "{a} vs {b}");
        }
        for k in 0..robot.modules.len() {
            let twists: Vec<num_dual::Dual64> = robot
                .modules
                .iter()
                .enumerate()
                .map(|(j, m)| num_dual::Dual64::new(m.twist_rad, f64::from(u8::from(j == k))))
                .collect();
            let qd: Vec<Vec3<num_dual::Dual64>> =
                qs.iter().map(|q| q.map(num_dual::Dual64::from)).collect();
            let exact = generalized_forces_in_frames(
                &robot,
                &qd,
                &loads,
                &ArmFrames::with_twists(&twists, &qd),
            );
            let h = 1e-5;
            let at = |d: f64| {
                let mut r = robot.clone();
                r.modules[k].twist_rad += d;
                generalized_forces(&r, &qs, &loads)
            };
            let (plus, minus) = (at(h), at(-h));
            for m in 0..qs.len() {
                for c in 0..3 {
                    let fd = (plus[m][c] - minus[m][c]) / (2.0 * h);
                    let scale = plus[m].amax().max(1e-9);
                    assert!(
                        (exact[m][c].eps - fd).abs() <= 1e-7 * scale,
                        "twist {k}, module {m}, component {c}: {} vs {fd}",
                        exact[m][c].eps
                    );
                }
            }
        }
    }

    fn three_module_case() -> (Robot, Vec<Vec3<f64>>, Loads) {
        let text = crate::description::builtin_toml("stiff-flop-2016")
            .unwrap()
            .replace(
                "gravity_m_s2 = [0.0, -9.81, 0.0]",
                "gravity_m_s2 = [1.0, -9.81, 0.5]",
            );
        let mut robot = Robot::from_toml_str(&text, "test").unwrap();
        let mut third = robot.modules[1].clone();
        third.tip_bodies.push(crate::robot::TipBody {
            mass_kg: 0.02,
            offset_m: [0.003, 0.01, -0.002],
        });
        third.twist_rad = 0.7;
        robot.modules.push(third);
        let qs: Vec<Vec3<f64>> = [(0.3, 1.0, 0.021), (0.0, 0.0, 0.03), (0.5, -2.0, 0.027)]
            .iter()
            .map(|&(t, p, l)| {
                Arc {
                    kappa_per_m: t / l,
                    phi_rad: p,
                    length_m: l,
                }
                .to_q()
            })
            .collect();
        let loads = Loads {
            forces: vec![
                PointForce {
                    module: 0,
                    point_tip_m: [0.001, 0.002, 0.0],
                    force_world_n: [0.1, -0.2, 0.3],
                },
                PointForce {
                    module: 2,
                    point_tip_m: [0.0, 0.0, 0.0],
                    force_world_n: [-0.05, 0.0, 0.2],
                },
            ],
            moments: vec![
                TipMoment {
                    module: 1,
                    moment_world_nm: [0.001, 0.002, -0.003],
                },
                TipMoment {
                    module: 2,
                    moment_world_nm: [-0.002, 0.0, 0.001],
                },
            ],
        };
        (robot, qs, loads)
    }

    #[test]
    fn the_f64_sweep_on_a_walked_chain_equals_the_generic_forces() {
        let (robot, qs, loads) = three_module_case();
        let want = generalized_forces(&robot, &qs, &loads);
        let twists: Vec<f64> = robot.modules.iter().map(|m| m.twist_rad).collect();
        let mut links = Vec::new();
        let frames = crate::kinematics::twist_frames(&twists);
        crate::kinematics::chain_links(&frames, &qs, &mut links);
        let mut seen = 0;
        generalized_forces_on_chain(&robot, &links, &loads, |n, got| {
            assert_eq!(n, 2 - seen);
            seen += 1;
            assert!(
                (got - want[n]).norm() <= 1e-14 * want[n].norm(),
                "module {n}: {got} vs {}",
                want[n]
            );
        });
        assert_eq!(seen, 3);
    }

    /// A force at a point offset from the tip: its generalised force (the force on the tip plus the
    /// moment of the lever r × f, through the chain) equals a central finite difference of the
    /// potential `V = −f·r(q)`, and differs from the same force at the tip by the lever's moment.
    #[test]
    fn a_force_at_an_offset_point_does_the_virtual_work_of_its_potential() {
        let (mut robot, qs, _) = three_module_case();
        robot.gravity_m_s2 = [0.0; 3];
        for m in &mut robot.modules {
            m.tip_bodies.clear();
        }
        let offset = [0.004, 0.0145, -0.003];
        let force = [0.3, -0.2, 0.5];
        let at = |point: [f64; 3]| Loads {
            forces: vec![PointForce {
                module: 1,
                point_tip_m: point,
                force_world_n: force,
            }],
            moments: vec![],
        };
        let loads = at(offset);
        let q = generalized_forces(&robot, &qs, &loads);
        let h = 1e-6;
        for n in 0..qs.len() {
            for i in 0..3 {
                let shifted = |d: f64| {
                    let mut s = qs.clone();
                    s[n][i] += d;
                    loads_potential(&robot, &s, &loads)
                };
                let fd = -(shifted(h) - shifted(-h)) / (2.0 * h);
                assert!(
                    (q[n][i] - fd).abs() <= 1e-7 * q[n].amax().max(1e-9),
                    "module {n}, coordinate {i}: {} vs finite difference {fd}",
                    q[n][i]
                );
            }
        }
        // Module 3 carries nothing; modules 1 and 2 see the lever: the offset point changes Q.
        assert_eq!(q[2], Vec3::zeros());
        let at_tip = generalized_forces(&robot, &qs, &at([0.0; 3]));
        assert!((q[1] - at_tip[1]).norm() > 1e-3 * q[1].norm());
        // The difference is the lever's moment (R_tip offset) × f applied as a tip moment.
        let frames = ArmFrames::new(&robot, &qs);
        let lever = frames.tips[1].rotation * Vec3::from(offset);
        let moment = lever.cross(&Vec3::from(force));
        let with_moment = generalized_forces(
            &robot,
            &qs,
            &Loads {
                forces: at([0.0; 3]).forces,
                moments: vec![TipMoment {
                    module: 1,
                    moment_world_nm: moment.into(),
                }],
            },
        );
        for n in 0..2 {
            assert!(
                (q[n] - with_moment[n]).norm() <= 1e-12 * q[n].norm(),
                "module {n}: {} vs {}",
                q[n],
                with_moment[n]
            );
        }
    }

    /// The virtual-work sweep equals −∇V (AD through the chain) plus the moment forces, on a
    /// three-module arm with tip bodies, point forces off the tip and moments.
    #[test]
    fn generalized_forces_equal_minus_the_gradient_of_v_plus_moments() {
        let (robot, qs, loads) = three_module_case();
        let got = generalized_forces(&robot, &qs, &loads);
        let moments = moment_forces(&robot, &qs, &loads);
        for n in 0..3 {
            let (_, g) = gradient(
                |qn: SVector<DualSVec64<3>, 3>| {
                    let lifted: Vec<Vec3<DualSVec64<3>>> = qs
                        .iter()
                        .enumerate()
                        .map(|(k, q)| if k == n { qn } else { q.map(DualSVec64::from) })
                        .collect();
                    loads_potential(&robot, &lifted, &loads)
                },
                &qs[n],
            );
            let want = -g + moments[n];
            assert!(
                (got[n] - want).norm() <= 1e-13 * want.norm(),
                "module {n}: {} vs {}",
                got[n],
                want
            );
        }
    }
}
