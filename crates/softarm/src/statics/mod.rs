//! Statics by the principle of virtual work (MODEL.md §6).
//!
//! Total potential `Π(Q; p) = Σ_n [ W_S,n + Σ_j W_C,nj − Σ_j p_(channel of j) v_C,nj ] + V(Q)`, with
//! `Q = (q_1, …, q_N)`; equilibrium `∂Π/∂Q − Q_M = 0` (`Q_M`: tip moments).
//!
//! * **Inverse statics** (poses → pressures): per module `A p_n = b_n`, `A_ik = Σ_(j ∈ channel k)
//!   dv_C,j/dl_j ∂l_j/∂q_i`, `b = ∂(U + V)/∂q_n − Q_M,n`.
//! * **Forward statics** (pressures → pose): Newton on the equilibrium equations with the exact
//!   Jacobian (the Hessian of Π minus ∂Q_M/∂Q, per module in f64 from the energy's expansion,
//!   formed and solved in O(N) in its chain form), a backtracking line search on the residual norm
//!   in energy units and a domain guard (the step is halved while a validity check fails); when
//!   the cold start stalls, continuation in the pressures along the branch from the straight pose.
//!
//! Derivatives are taken module block by module block (3-dimensional dual numbers), so an arm of N
//! modules never needs 3N-dimensional duals: elastic and gas terms are block-diagonal, only V and
//! the moments couple modules.

use crate::body::Body;
use crate::chamber::ChamberGeometry;
use crate::error::DomainError;
use crate::kinematics::{chamber_length_from_gradient, chamber_length_gradient};
use crate::loads::{generalized_forces_and_frames, loads_potential, ArmFrames, Loads};
use crate::math::{Scalar, Vec3};
use crate::module_index::ModuleIndex;
use crate::robot::{Robot, CHANNELS};
use nalgebra::{DVector, Matrix3, SVector};
use num_dual::{gradient, hessian, Dual2SVec64, DualSVec64};

pub mod bounded;
mod chain_matrix;
mod forward;
mod inverse;
mod jacobian;
mod workspace;
pub use bounded::{
    ActiveBound, BoundedOptions, BoundedSolution, BoundedTarget, BoundedTermination, ControlError,
};
pub use forward::{ForwardOptions, ForwardSolution, Termination};
pub use inverse::{
    Infeasibility, InverseSolution, InverseWorkspace, ModuleInverse, PressureBound,
    PressureViolation,
};
pub use jacobian::EquilibriumJacobians;
pub use workspace::WorkspaceSample;

type M3 = Matrix3<f64>;

/// Pressures within this fraction of `max_pressure` outside `[0, max_pressure]` still count as
/// feasible: rounding of the solve, not a physical demand (1e-9 · 100 kPa = 0.1 mPa).
pub const FEASIBILITY_SLACK: f64 = 1e-9;

/// Problems with the inputs of a statics call (an honest non-convergence is not an error: it is
/// reported in [`ForwardSolution`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StaticsError {
    /// Wrong number of modules in the input.
    #[error("the robot has {expected} modules, the input gives {got}")]
    ModuleCount {
        /// Modules of the robot.
        expected: usize,
        /// Modules given.
        got: usize,
    },
    /// A non-finite number in the input.
    #[error("{module}: {what} is not a finite number")]
    NotFinite {
        /// The module.
        module: ModuleIndex,
        /// Which input.
        what: &'static str,
    },
    /// A result that is not a finite number: the model overflowed at this input. Never returned
    /// as a number.
    #[error("{module}: {quantity} = {value} is not finite (the model overflowed at this input)")]
    NotFiniteResult {
        /// The module.
        module: ModuleIndex,
        /// The quantity (`p1`, `q`, `min_eigenvalue`, …).
        quantity: String,
        /// Its value (NaN or ±inf).
        value: f64,
    },
    /// Invalid loads.
    #[error("loads: {0}")]
    Loads(String),
    /// The pose is outside the model's domain.
    #[error(transparent)]
    Domain(#[from] DomainError),
    /// The channel layout of a module cannot be inverted (A singular).
    #[error("{module}: the chamber layout gives a singular pressure matrix A (the channels cannot hold this pose)")]
    SingularLayout {
        /// The module.
        module: ModuleIndex,
    },
}

/// Model of a robot ready for statics: the validated [`Robot`] plus per-module derived data.
#[derive(Debug, Clone)]
pub struct Arm {
    robot: Robot,
    chambers: Vec<Vec<ChamberGeometry>>,
    /// Per module: `∂l_j/∂q` for each chamber.
    length_gradients: Vec<Vec<[f64; 3]>>,
    /// Per module: channel-length map `L = G q` (`L_k` = mean length of channel k's chambers) and
    /// its inverse, for chamber-length-coordinate outputs.
    channel_map: Vec<(M3, M3)>,
    /// Residual and Jacobian at the straight rest pose, linear in the pressures (no external
    /// loads): the first Newton step of every cold forward solve costs no evaluation.
    rest: RestLinearization,
    /// Module twist frames `Ry(φb)` and tracked points (tip frame \[m\]), for the kinematic inverse.
    twist_frames: Vec<crate::kinematics::Transform<f64>>,
    markers: Vec<[f64; 3]>,
    /// Per module with one chamber per channel: `G⁻ᵀ` and the chamber of each channel. Then
    /// `A = Gᵀ diag(dv_C/dl)` and `A p = b` is `p_k = (G⁻ᵀ b)_k / (dv_C/dl)_k`.
    direct_solve: Vec<Option<(M3, [usize; CHANNELS])>>,
}

/// `r(q0, p) = r0 − A0 p` and `K(q0, p) = K0 − Σ_k p_k H_k` at the rest pose q0.
#[derive(Debug, Clone)]
struct RestLinearization {
    r0: DVector<f64>,
    a0: Vec<M3>,
    k0: chain_matrix::ChainMatrix<3>,
    /// Per module, per channel: Hessian of the channel volume at rest.
    hv: Vec<[M3; CHANNELS]>,
}

/// Energies and volumes of one module at a configuration (f64 outputs of `softarm energy`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ModuleEnergies {
    /// Chamber arc lengths `l_j` \[m\].
    pub chamber_lengths_m: Vec<f64>,
    /// Chamber stretches `λ_j = l_j/l_i`.
    pub stretches: Vec<f64>,
    /// Body energy `W_S` \[J\].
    pub w_s_j: f64,
    /// Chamber wall energies `W_C` \[J\].
    pub w_c_j: Vec<f64>,
    /// Chamber volumes `v_C` \[m³\].
    pub v_c_m3: Vec<f64>,
    /// `dv_C/dl_j` \[m²\].
    pub dvc_dl_m2: Vec<f64>,
    /// Gradient of the module's elastic energy `W_S + Σ W_C` with respect to the channel lengths
    /// (the chamber lengths for one chamber per channel) \[J/m = N\].
    pub grad_elastic_j_per_m: Vec<f64>,
    /// Gradient of the elastic energy with respect to q = (Θx, Θz, l) \[J/rad, J/rad, J/m\].
    pub grad_elastic_q: [f64; 3],
}

/// `f(λ) = W_C(λ) − p v_C(λ)` of one chamber and its first two derivatives in the stretch
/// (the second only for `order` 2), in f64: the closed-form first derivative
/// ([`ChamberGeometry::energy_volume_derivatives`]) for order ≤ 1, f64 second-order duals in the
/// single variable λ through the definition ([`ChamberGeometry::energy_and_volume`]) for order 2.
#[inline(always)]
fn chamber_expansion(
    geo: &ChamberGeometry,
    lambda: f64,
    pressure_pa: f64,
    order: usize,
) -> [f64; 3] {
    if order <= 1 {
        let [w, dw, v, dv] = geo.energy_volume_derivatives(lambda);
        return [w - pressure_pa * v, dw - pressure_pa * dv, 0.0];
    }
    let x = num_dual::Dual2_64::from(lambda).derivative();
    let (w, v) = geo.energy_and_volume(x);
    let f = w - v * pressure_pa;
    [f.re, f.v1, f.v2]
}

/// `W_C(λ) − p v_C(λ)` of one chamber. For first- and second-order scalars it is expanded in f64
/// in the single variable λ (linear in q, [`chamber_expansion`]) and lifted once — exact to
/// second order and ~3× cheaper than carrying 3-variable duals through the chamber formulas.
#[inline]
fn chamber_term<S: Scalar>(geo: &ChamberGeometry, lambda: S, pressure_pa: f64) -> S {
    if S::NDERIV == 0 || S::NDERIV > 2 {
        let (w, v) = geo.energy_and_volume(lambda);
        return w - v * S::from(pressure_pa);
    }
    let [f0, f1, f2] = chamber_expansion(geo, lambda.re(), pressure_pa, S::NDERIV);
    crate::math::lift2(lambda, f0, f1, f2)
}

impl Arm {
    /// Prepares a validated robot for statics.
    pub fn from_description(robot: Robot) -> Result<Arm, StaticsError> {
        let mut chambers = Vec::new();
        let mut length_gradients = Vec::new();
        let mut channel_map = Vec::new();
        for (n, m) in robot.modules.iter().enumerate() {
            chambers.push(
                m.chambers
                    .iter()
                    .map(|ch| {
                        ChamberGeometry::new(
                            ch,
                            m.length_m,
                            m.youngs_modulus_pa,
                            robot.options.chamber_model,
                        )
                        .with_material(m.material)
                    })
                    .collect(),
            );
            let grads: Vec<[f64; 3]> = m.chambers.iter().map(chamber_length_gradient).collect();
            let mut g = M3::zeros();
            for k in 0..CHANNELS {
                let members: Vec<&[f64; 3]> = grads
                    .iter()
                    .zip(&m.chambers)
                    .filter(|(_, ch)| ch.channel == k)
                    .map(|(g, _)| g)
                    .collect();
                for i in 0..3 {
                    g[(k, i)] =
                        members.iter().map(|gr| gr[i]).sum::<f64>() / members.len().max(1) as f64;
                }
            }
            let inv = g.try_inverse().ok_or(StaticsError::SingularLayout {
                module: ModuleIndex::new(n),
            })?;
            channel_map.push((g, inv));
            length_gradients.push(grads);
        }
        let direct_solve = robot
            .modules
            .iter()
            .zip(&channel_map)
            .map(|(m, (_, g_inv))| {
                let mut chamber_of = [usize::MAX; CHANNELS];
                for (j, ch) in m.chambers.iter().enumerate() {
                    if chamber_of[ch.channel] != usize::MAX {
                        return None;
                    }
                    chamber_of[ch.channel] = j;
                }
                chamber_of
                    .iter()
                    .all(|&j| j != usize::MAX)
                    .then(|| (g_inv.transpose(), chamber_of))
            })
            .collect();
        let twists: Vec<f64> = robot.modules.iter().map(|m| m.twist_rad).collect();
        let twist_frames = crate::kinematics::twist_frames(&twists);

        let markers = robot.modules.iter().map(|m| m.tracked_point_m).collect();
        let mut arm = Arm {
            robot,
            chambers,
            length_gradients,
            channel_map,
            twist_frames,
            markers,
            direct_solve,
            rest: RestLinearization {
                r0: DVector::zeros(0),
                a0: vec![],
                k0: chain_matrix::ChainMatrix {
                    diagonal: vec![],
                    p: vec![],
                    q: vec![],
                    s: vec![],
                    t: vec![],
                },
                hv: vec![],
            },
        };
        arm.rest = arm.rest_linearization();
        Ok(arm)
    }

    fn rest_pose(&self) -> Vec<Vec3<f64>> {
        self.robot
            .modules
            .iter()
            .map(|m| Vec3::new(0.0, 0.0, m.length_m))
            .collect()
    }

    fn rest_linearization(&self) -> RestLinearization {
        let q0 = self.rest_pose();
        let n = q0.len();
        let zero = vec![[0.0; CHANNELS]; n];
        let none = Loads::none();
        let hv = (0..n)
            .map(|m| {
                std::array::from_fn(|k| {
                    hessian(
                        |q: SVector<Dual2SVec64<3>, 3>| self.channel_volumes(m, &q)[k],
                        &q0[m],
                    )
                    .2
                })
            })
            .collect();
        RestLinearization {
            r0: self.residual(&q0, &zero, &none),
            a0: (0..n).map(|m| self.pressure_matrix(m, &q0[m])).collect(),
            k0: self.chain_jacobian(&q0, &zero, &none),
            hv,
        }
    }

    /// Residual and Jacobian at the rest pose for pressures p, from the precomputed linearization.
    fn rest_residual_and_jacobian(
        &self,
        pressures_pa: &[[f64; CHANNELS]],
    ) -> (DVector<f64>, chain_matrix::ChainMatrix<3>) {
        let rest = &self.rest;
        let mut r = rest.r0.clone();
        let mut k = rest.k0.clone();
        for (m, p) in pressures_pa.iter().enumerate() {
            let ap = rest.a0[m] * Vec3::from(*p);
            let mut rm = r.fixed_rows_mut::<3>(3 * m);
            rm -= ap;
            for c in 0..CHANNELS {
                k.diagonal[m] -= rest.hv[m][c] * p[c];
            }
        }
        (r, k)
    }

    /// The robot.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// Number of modules.
    pub fn module_count(&self) -> usize {
        self.robot.modules.len()
    }

    fn body(&self, n: usize) -> Body<'_> {
        let m = &self.robot.modules[n];
        Body {
            section: &m.section,
            initial_length_m: m.length_m,
            youngs_modulus_pa: m.youngs_modulus_pa,
            form: self.robot.options.body_energy,
        }
    }

    /// Channel-length map of module n: `L = G q` and `G⁻¹`.
    pub fn channel_map(&self, n: usize) -> (M3, M3) {
        self.channel_map[n]
    }

    /// Checks module n's configuration against the model's domain (MODEL.md §7).
    pub fn check_module(&self, n: usize, q: &Vec3<f64>) -> Result<(), DomainError> {
        let fail = |e: DomainError| e.in_module(ModuleIndex::new(n));
        if !q.iter().all(|v| v.is_finite()) {
            return Err(fail(DomainError::new("q", f64::NAN, "must be finite")));
        }
        let theta = q[0].hypot(q[1]);
        if theta >= 2.0 * std::f64::consts::PI {
            return Err(fail(DomainError::new(
                "θ",
                theta,
                "the model requires θ < 2π (a module bent through a full turn or more)",
            )));
        }
        self.body(n).check(q).map_err(fail)?;
        for (j, geo) in self.chambers[n].iter().enumerate() {
            let lambda = self.stretch(n, j, q);
            geo.check(lambda).map_err(|mut e| {
                e.quantity = format!("{} of chamber {}", e.quantity, j + 1);
                fail(e)
            })?;
        }
        Ok(())
    }

    /// [`check_module`](Self::check_module) with the error built only on failure: the same
    /// conditions as a predicate, θ and `κ r_So` compared squared with a 1e-12 margin (inside it
    /// the full check decides, so the answer is the full check's).
    pub(crate) fn check_module_fast(&self, n: usize, q: &Vec3<f64>) -> Result<(), DomainError> {
        let s = q[0] * q[0] + q[1] * q[1];
        let margin = 1.0 - 1e-12;
        let two_pi_sq = 4.0 * std::f64::consts::PI * std::f64::consts::PI;
        let ok = q.iter().all(|v| v.is_finite())
            && s < two_pi_sq * margin
            && self.body(n).in_domain(q)
            && (0..self.chambers[n].len())
                .all(|j| self.chambers[n][j].in_domain(self.stretch(n, j, q)));
        if ok {
            Ok(())
        } else {
            self.check_module(n, q)
        }
    }

    /// Stretch `λ_j = l_j / l_i` of chamber j of module n (precomputed `∂l_j/∂q`).
    #[inline]
    fn stretch<S: Scalar>(&self, n: usize, j: usize, q: &Vec3<S>) -> S {
        chamber_length_from_gradient(q, &self.length_gradients[n][j])
            * S::from(1.0 / self.robot.modules[n].length_m)
    }

    /// Elastic energy of module n, `W_S + Σ_j W_C,j` \[J\] (unchecked).
    pub fn elastic_energy<S: Scalar>(&self, n: usize, q: &Vec3<S>) -> S {
        if let Some(t) = self.module_taylor(n, q, &[0.0; CHANNELS]) {
            return t;
        }
        let mut u = self.robot.modules[n].material.body_energy(&self.body(n), q);
        for (j, geo) in self.chambers[n].iter().enumerate() {
            u += chamber_term(geo, self.stretch(n, j, q), 0.0);
        }
        u
    }

    /// Gas volume of each channel of module n, `Σ_(j ∈ k) v_C,j` \[m³\] (unchecked).
    pub fn channel_volumes<S: Scalar>(&self, n: usize, q: &Vec3<S>) -> [S; CHANNELS] {
        let m = &self.robot.modules[n];
        let mut v = [S::zero(); CHANNELS];
        for (j, (ch, geo)) in m.chambers.iter().zip(&self.chambers[n]).enumerate() {
            v[ch.channel] += geo.volume(self.stretch(n, j, q));
        }
        v
    }

    /// Module-local part of Π: elastic energy minus gas work `Σ_k p_k v_k` \[J\].
    pub fn module_potential<S: Scalar>(
        &self,
        n: usize,
        q: &Vec3<S>,
        pressures_pa: &[f64; CHANNELS],
    ) -> S {
        if let Some(t) = self.module_taylor(n, q, pressures_pa) {
            return t;
        }
        let m = &self.robot.modules[n];
        let mut pi = m.material.body_energy(&self.body(n), q);
        for (j, (ch, geo)) in m.chambers.iter().zip(&self.chambers[n]).enumerate() {
            pi += chamber_term(geo, self.stretch(n, j, q), pressures_pa[ch.channel]);
        }
        pi
    }

    /// Hessian in q of [`module_potential`](Self::module_potential) of module n at q \[J per
    /// unit of q²\]: the f64 expansion of the fast path read directly (no dual numbers), AD of
    /// the definition where there is none (the paper's body form, other materials).
    pub(crate) fn module_hessian(
        &self,
        n: usize,
        q: &Vec3<f64>,
        pressures_pa: &[f64; CHANNELS],
    ) -> Matrix3<f64> {
        if let Some(t) = self.module_taylor_f64(n, [q[0], q[1], q[2]], pressures_pa, 2) {
            let h = t.hess;
            return Matrix3::new(h[0], h[1], h[2], h[1], h[3], h[4], h[2], h[4], h[5]);
        }
        hessian(
            |q: SVector<Dual2SVec64<3>, 3>| self.module_potential(n, &q, pressures_pa),
            q,
        )
        .2
    }

    /// Fast path of [`module_potential`](Self::module_potential) for first- and second-order
    /// scalars with the exact body energy: value, gradient and Hessian in q formed in f64 (body
    /// through its Taylor expansion in (λ1, a), chambers through their stretch, linear in q) and
    /// lifted once by q itself — exact to second order, the dual arithmetic reduced to the lift.
    fn module_taylor<S: Scalar>(
        &self,
        n: usize,
        q: &Vec3<S>,
        pressures_pa: &[f64; CHANNELS],
    ) -> Option<S> {
        let order = S::NDERIV;
        if order == 0 || order > 2 {
            return None;
        }
        let q0 = [q[0].re(), q[1].re(), q[2].re()];
        self.module_taylor_f64(n, q0, pressures_pa, order)
            .map(|t| t.lift_vec(q, q0))
    }

    /// The f64 expansion behind [`module_taylor`](Self::module_taylor): value, gradient and (order
    /// 2) Hessian in q of `W_S + Σ_j (W_C,j − p v_C,j)`; `None` for the paper's body form.
    fn module_taylor_f64(
        &self,
        n: usize,
        q0: [f64; 3],
        pressures_pa: &[f64; CHANNELS],
        order: usize,
    ) -> Option<crate::section::Taylor3> {
        if self.robot.options.body_energy != crate::robot::BodyEnergyForm::Exact {
            return None;
        }
        // Yeoh: first order through the f64 chambers below; second order generic. Mooney–Rivlin's
        // body is neo-Hookean (plane strain, I2 = I1) and its walls are expanded by duals in
        // `chamber_expansion`, so it takes the neo-Hookean second-order path.
        if order >= 2
            && matches!(
                self.robot.modules[n].material,
                crate::material::Material::Yeoh { .. }
            )
        {
            return None;
        }
        if order <= 1 {
            let (value, grad) = self.module_gradient_f64(n, q0, pressures_pa);
            return Some(crate::section::Taylor3 {
                value,
                grad,
                hess: [0.0; 6],
                order,
            });
        }
        let mut t = self.body(n).energy_taylor_q(q0, order);
        self.add_chamber_terms(
            n,
            q0,
            pressures_pa,
            order,
            &mut t.value,
            &mut t.grad,
            &mut t.hess,
        );
        Some(t)
    }

    /// Adds `Σ_j (W_C,j − p v_C,j)` of module n to a value, gradient and (order 2) Hessian in q,
    /// from each chamber's expansion in its stretch `λ_j` (linear in q): `∂λ_j/∂q = g_j/l_i`,
    /// so the gradient gains `f′ g_j/l_i` and the Hessian `f″ g_j g_jᵀ/l_i²`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn add_chamber_terms(
        &self,
        n: usize,
        q0: [f64; 3],
        pressures_pa: &[f64; CHANNELS],
        order: usize,
        value: &mut f64,
        grad: &mut [f64; 3],
        hess: &mut [f64; 6],
    ) {
        let m = &self.robot.modules[n];
        let il = 1.0 / m.length_m;
        let q = Vec3::from(q0);
        // Σ_j f′(λ_j) ∂l_j/∂q (times 1/l_i below); ∂l_j/∂l = 1.
        let mut gl = [0.0; 3];
        for ((ch, geo), g) in m
            .chambers
            .iter()
            .zip(&self.chambers[n])
            .zip(&self.length_gradients[n])
        {
            let lambda = chamber_length_from_gradient(&q, g) * il;
            let [f0, f1, f2] = chamber_expansion(geo, lambda, pressures_pa[ch.channel], order);
            *value += f0;
            gl[0] += f1 * g[0];
            gl[1] += f1 * g[1];
            gl[2] += f1;
            if order == 2 {
                let mut idx = 0;
                for a in 0..3 {
                    for b in a..3 {
                        hess[idx] += f2 * g[a] * g[b] * il * il;
                        idx += 1;
                    }
                }
            }
        }
        for i in 0..3 {
            grad[i] += gl[i] * il;
        }
    }

    /// Value and gradient in q of `W_S + Σ_j (W_C,j − p v_C,j)` (exact body form), in f64: the
    /// first-order hot path (inverse statics, residuals, gradients by dual numbers).
    #[inline]
    fn module_gradient_f64(
        &self,
        n: usize,
        q0: [f64; 3],
        pressures_pa: &[f64; CHANNELS],
    ) -> (f64, [f64; 3]) {
        let m = &self.robot.modules[n];
        let body = self.body(n);
        let (mut value, mut grad) = if let Some(vg) = m.material.body_energy_gradient_q(&body, q0) {
            vg
        } else {
            let (v, g) = gradient(
                |q: SVector<DualSVec64<3>, 3>| m.material.body_energy(&body, &q),
                &Vec3::from(q0),
            );
            (v, [g[0], g[1], g[2]])
        };
        self.add_chamber_terms(n, q0, pressures_pa, 1, &mut value, &mut grad, &mut [0.0; 6]);
        (value, grad)
    }

    /// Elastic energy `W_S + Σ W_C` \[J\] of module n and its gradient in q (exact, in f64: the
    /// same expansion as the dual-number path, without the lift). Unchecked.
    pub fn elastic_energy_gradient(&self, n: usize, q: &Vec3<f64>) -> (f64, Vec3<f64>) {
        if self.robot.options.body_energy != crate::robot::BodyEnergyForm::Exact {
            return gradient(|q: SVector<DualSVec64<3>, 3>| self.elastic_energy(n, &q), q);
        }
        let (value, grad) = self.module_gradient_f64(n, [q[0], q[1], q[2]], &[0.0; CHANNELS]);
        (value, Vec3::from(grad))
    }

    /// Total potential Π(Q; p) \[J\] (without the non-potential moments), unchecked.
    pub fn potential<S: Scalar>(
        &self,
        qs: &[Vec3<S>],
        pressures_pa: &[[f64; CHANNELS]],
        loads: &Loads,
    ) -> S {
        let mut pi = loads_potential(&self.robot, qs, loads);
        for (n, q) in qs.iter().enumerate() {
            pi += self.module_potential(n, q, &pressures_pa[n]);
        }
        pi
    }

    /// Potential of gravity, tip bodies and point forces, V(Q) \[J\].
    pub fn loads_potential<S: Scalar>(&self, qs: &[Vec3<S>], loads: &Loads) -> S {
        loads_potential(&self.robot, qs, loads)
    }

    /// Energies and volumes of module n at q (checked), for reports and the CLI.
    ///
    /// # Errors
    /// [`DomainError`] when q is outside the model's domain or a result is not finite (the
    /// quantity named).
    pub fn module_energies(&self, n: usize, q: &Vec3<f64>) -> Result<ModuleEnergies, DomainError> {
        self.check_module(n, q)?;
        let e = self.module_energies_unchecked(n, q);
        let not_finite = |quantity: String, value: f64| {
            Err(DomainError::new(
                quantity,
                value,
                "must be a finite number (the model overflowed at this pose)",
            )
            .in_module(ModuleIndex::new(n)))
        };
        for (name, values) in [
            ("chamber length l_j [m]", &e.chamber_lengths_m),
            ("stretch λ_j", &e.stretches),
            ("W_C [J]", &e.w_c_j),
            ("v_C [m³]", &e.v_c_m3),
            ("dv_C/dl [m²]", &e.dvc_dl_m2),
            ("∂U/∂L [N]", &e.grad_elastic_j_per_m),
        ] {
            if let Some((j, v)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return not_finite(format!("{name} of chamber/channel {}", j + 1), *v);
            }
        }
        if !e.w_s_j.is_finite() {
            return not_finite("W_S [J]".into(), e.w_s_j);
        }
        if let Some(v) = e.grad_elastic_q.iter().find(|v| !v.is_finite()) {
            return not_finite("∂U/∂q".into(), *v);
        }
        Ok(e)
    }

    fn module_energies_unchecked(&self, n: usize, q: &Vec3<f64>) -> ModuleEnergies {
        let m = &self.robot.modules[n];
        let lengths: Vec<f64> = self.length_gradients[n]
            .iter()
            .map(|g| chamber_length_from_gradient(q, g))
            .collect();
        let stretches: Vec<f64> = (0..m.chambers.len())
            .map(|j| self.stretch(n, j, q))
            .collect();
        let geo = &self.chambers[n];
        let (_, grad_q) = gradient(|q: SVector<DualSVec64<3>, 3>| self.elastic_energy(n, &q), q);
        let grad_l = self.channel_map[n].1.transpose() * grad_q;
        ModuleEnergies {
            w_s_j: self.robot.modules[n].material.body_energy(&self.body(n), q),
            w_c_j: stretches
                .iter()
                .zip(geo)
                .map(|(l, g)| g.energy(*l))
                .collect(),
            v_c_m3: stretches
                .iter()
                .zip(geo)
                .map(|(l, g)| g.volume(*l))
                .collect(),
            dvc_dl_m2: stretches
                .iter()
                .zip(geo)
                .map(|(l, g)| g.dvolume_dlength(*l))
                .collect(),
            chamber_lengths_m: lengths,
            stretches,
            grad_elastic_j_per_m: grad_l.iter().copied().collect(),
            grad_elastic_q: [grad_q[0], grad_q[1], grad_q[2]],
        }
    }

    fn check_pose(&self, qs: &[Vec3<f64>]) -> Result<(), DomainError> {
        qs.iter()
            .enumerate()
            .try_for_each(|(n, q)| self.check_module(n, q))
    }

    /// `A` of module n at q: `A_ik = Σ_(j ∈ channel k) dv_C,j/dl_j ∂l_j/∂q_i` \[m²\].
    pub fn pressure_matrix(&self, n: usize, q: &Vec3<f64>) -> M3 {
        let m = &self.robot.modules[n];
        let mut a = M3::zeros();
        for (j, ((ch, geo), g)) in m
            .chambers
            .iter()
            .zip(&self.chambers[n])
            .zip(&self.length_gradients[n])
            .enumerate()
        {
            let dv = geo.dvolume_dlength(self.stretch(n, j, q));
            for i in 0..3 {
                a[(i, ch.channel)] += dv * g[i];
            }
        }
        a
    }

    /// Gradient of `U + V` minus the moment forces at Q: `b` of every module.
    fn equilibrium_rhs(&self, qs: &[Vec3<f64>], loads: &Loads) -> (Vec<Vec3<f64>>, ArmFrames<f64>) {
        let (forces, frames) = generalized_forces_and_frames(&self.robot, qs, loads);
        let b = (0..qs.len())
            .map(|n| self.elastic_energy_gradient(n, &qs[n]).1 - forces[n])
            .collect();
        (b, frames)
    }

    fn validate_inputs(&self, n_given: usize, loads: &Loads) -> Result<(), StaticsError> {
        if n_given != self.module_count() {
            return Err(StaticsError::ModuleCount {
                expected: self.module_count(),
                got: n_given,
            });
        }
        loads
            .check(self.module_count())
            .map_err(|e| StaticsError::Loads(e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lifted fast paths (f64 Taylor expansions lifted once) against the fully generic
    /// evaluation: a third-order dual (`Dual3`, NDERIV = 3) takes the generic code everywhere, so
    /// its first two directional derivatives must equal `g·v` and `vᵀHv` from the fast paths.
    #[test]
    fn lifted_fast_paths_equal_the_generic_evaluation() {
        let base = crate::description::builtin_toml("stiff-flop-2016").unwrap();
        let closed = base
            .replace("axis_radius_mm = 12.2", "axis_radius_mm = 8.0")
            .replace("inner_radius_mm = 6.0", "inner_radius_mm = 2.0")
            .replace("outer_radius_mm = 9.2", "outer_radius_mm = 3.0")
            .replace("axis_radius_mm = 13.1", "axis_radius_mm = 9.0")
            .replace("passage_radius_mm = 7.3", "passage_radius_mm = 3.0");
        // Mooney–Rivlin takes the neo-Hookean second-order path (its body is neo-Hookean).
        let mooney = |t: &str| {
            t.replace(
                "[[module]]",
                "[[module]]\nmaterial = { model = \"mooney-rivlin\", c01_kpa = 1.0 }",
            )
        };
        let (base_mr, closed_mr) = (mooney(base), mooney(&closed));
        for text in [base.to_string(), closed, base_mr, closed_mr] {
            let arm = Arm::from_description(Robot::from_toml_str(&text, "t").unwrap()).unwrap();
            let p = [3000.0, 1000.0, 500.0];
            for (q0, v) in [
                (Vec3::new(0.0, 0.0, 0.02), Vec3::new(0.3, -0.2, 0.004)),
                (Vec3::new(0.2, -0.35, 0.021), Vec3::new(-0.1, 0.4, 0.002)),
            ] {
                for n in 0..2 {
                    let (_, g, h) = hessian(
                        |q: SVector<Dual2SVec64<3>, 3>| arm.module_potential(n, &q, &p),
                        &q0,
                    );
                    let (_, g1) = gradient(
                        |q: SVector<DualSVec64<3>, 3>| arm.elastic_energy(n, &q),
                        &q0,
                    );
                    let (f, d1, d2, _) = num_dual::third_derivative(
                        |t: num_dual::Dual3_64| {
                            let q = q0.map(num_dual::Dual3_64::from)
                                + v.map(num_dual::Dual3_64::from) * t;
                            arm.module_potential(n, &q, &p)
                        },
                        0.0,
                    );
                    let (_, e1, _, _) = num_dual::third_derivative(
                        |t: num_dual::Dual3_64| {
                            let q = q0.map(num_dual::Dual3_64::from)
                                + v.map(num_dual::Dual3_64::from) * t;
                            arm.elastic_energy(n, &q)
                        },
                        0.0,
                    );
                    let value: f64 = arm.module_potential(n, &q0, &p);
                    // For the chord section both take the boundary rule (the generic path node by
                    // node, the fast path by its f64 derivatives). Floors: 1e-12 of the energy
                    // scale of these poses (~1e-3 J).
                    assert!(
                        (value - f).abs() <= 1e-13 * f.abs() + 1e-16,
                        "{value} vs {f}"
                    );
                    assert!(
                        (g.dot(&v) - d1).abs() <= 1e-12 * d1.abs() + 1e-15,
                        "{} vs {d1}",
                        g.dot(&v)
                    );
                    assert!(
                        (g1.dot(&v) - e1).abs() <= 1e-12 * e1.abs() + 1e-15,
                        "{} vs {e1}",
                        g1.dot(&v)
                    );
                    // The Hessian of the Newton matrix, read from the f64 expansion, is the AD one.
                    let direct = arm.module_hessian(n, &q0, &p);
                    assert!((direct - h).amax() <= 1e-13 * h.amax(), "{direct} vs {h}");
                    let vhv = (v.transpose() * h * v)[0];
                    assert!(
                        (vhv - d2).abs() <= 1e-11 * d2.abs() + 1e-15,
                        "{vhv} vs {d2}"
                    );
                }
            }
        }
    }
}
