//! Forward statics (pressures → pose): Newton on the equilibrium equations with the exact
//! Jacobian, a line search and a domain guard (MODEL.md §6); from the straight pose, when Newton
//! stalls at the domain's edge, continuation in the pressures `t·p` with a tangent predictor. A
//! solve that still stops names the domain condition that held it
//! ([`ForwardSolution::domain_limit`]).

use super::chain_matrix::ChainMatrix;
use super::{Arm, StaticsError, M3};
use crate::error::DomainError;
use crate::kinematics::Arc;
use crate::limits;
use crate::loads::{load_stiffness_blocks, ArmFrames, LoadStiffnessBlocks, Loads};
use crate::math::Vec3;
use crate::module_index::ModuleIndex;
use crate::robot::CHANNELS;
use nalgebra::{DMatrix, DVector};

/// Why the forward solver stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Termination {
    /// Residual and step below tolerance.
    Converged,
    /// Iteration limit reached.
    MaxIterations,
    /// No step length reduced the residual (or stayed in the domain).
    LineSearchFailed,
    /// The Jacobian was singular.
    SingularJacobian,
    /// The iterates were held at the edge of the model's domain for many steps: the equilibrium
    /// for these pressures lies outside it (e.g. beyond the fold limit or the braid's extension).
    DomainBoundary,
}

impl std::fmt::Display for Termination {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Termination::Converged => "converged",
            Termination::MaxIterations => "iteration limit reached",
            Termination::LineSearchFailed => {
                "line search failed (no admissible step reduces the residual)"
            }
            Termination::SingularJacobian => "singular Jacobian",
            Termination::DomainBoundary => {
                "stuck at the boundary of the model's domain: the equilibrium needs a pose the model does not cover"
            }
        })
    }
}

/// Options of forward statics.
#[derive(Debug, Clone, PartialEq)]
pub struct ForwardOptions {
    /// Maximum Newton iterations of the cold start (or warm start). A cold start that stalls at
    /// the domain's edge before this limit is followed by continuation in the pressures, each of
    /// whose corrections takes at most this many iterations and at most 12 (`iterations` then
    /// counts them all); one stopped by the limit is reported as [`Termination::MaxIterations`].
    pub max_iterations: usize,
    /// Convergence: residual ∞-norm below `tolerance ×` the arm's force scale `E·A` \[N\].
    pub tolerance: f64,
    /// Start configuration (warm start); `None` = the straight unstretched pose.
    pub start: Option<Vec<[f64; 3]>>,
}

impl Default for ForwardOptions {
    fn default() -> Self {
        ForwardOptions {
            max_iterations: 100,
            tolerance: 1e-13,
            start: None,
        }
    }
}

/// Result of forward statics.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ForwardSolution {
    /// q per module (Θx \[rad\], Θz \[rad\], l \[m\]).
    pub q: Vec<[f64; 3]>,
    /// (κ, φ, l) per module.
    pub arcs: Vec<Arc>,
    /// Tip origin of each module in the world \[m\].
    pub tips_world_m: Vec<[f64; 3]>,
    /// Tracked point of each module in the world \[m\] (= tip when no marker).
    pub tracked_world_m: Vec<[f64; 3]>,
    /// Converged to tolerance.
    pub converged: bool,
    /// Why it stopped.
    pub termination: Termination,
    /// Newton iterations taken.
    pub iterations: usize,
    /// Final residual ∞-norm (generalised forces: N·m per rad and N).
    pub residual: f64,
    /// Smallest eigenvalue of the (symmetrised) stiffness in channel-length coordinates \[N/m\];
    /// negative = unstable equilibrium.
    pub min_eigenvalue: f64,
    /// For [`Termination::DomainBoundary`] and [`Termination::LineSearchFailed`]: the condition of
    /// the model's domain (MODEL.md §7) that the last refused step violated, with its module and
    /// value (e.g. `θ` reaching the full turn 2π, `κ·r_So` the fold limit, `λ2²` the braid's
    /// extension); `None` otherwise. Serialised as its message.
    #[serde(serialize_with = "serialize_domain_limit")]
    pub domain_limit: Option<DomainError>,
}

/// [`ForwardSolution::domain_limit`] as its message (or null).
fn serialize_domain_limit<S: serde::Serializer>(
    limit: &Option<DomainError>,
    serializer: S,
) -> Result<S::Ok, S::Error> {
    match limit {
        Some(e) => serializer.serialize_some(&e.to_string()),
        None => serializer.serialize_none(),
    }
}

impl ForwardSolution {
    /// One pass over the numbers of the solution: the first that is not finite as an error
    /// (an overflow inside the model is never returned as a number).
    fn check_finite(&self) -> Result<(), StaticsError> {
        let bad = |module: usize, quantity: &str, value: f64| StaticsError::NotFiniteResult {
            module: ModuleIndex::new(module),
            quantity: quantity.to_string(),
            value,
        };
        for (n, ((q, tip), tracked)) in self
            .q
            .iter()
            .zip(&self.tips_world_m)
            .zip(&self.tracked_world_m)
            .enumerate()
        {
            for (what, v) in [("q", q), ("tip position", tip), ("tracked point", tracked)] {
                if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                    return Err(bad(n, what, *x));
                }
            }
        }
        let last = self.q.len().saturating_sub(1);
        for (what, v) in [
            ("residual", self.residual),
            ("min_eigenvalue", self.min_eigenvalue),
        ] {
            if !v.is_finite() {
                return Err(bad(last, what, v));
            }
        }
        Ok(())
    }

    /// Converged with a positive-definite stiffness.
    pub fn stable(&self) -> bool {
        self.converged && self.min_eigenvalue > 0.0
    }

    /// Why the solver stopped, in words: the termination and, when the domain held the iterates,
    /// the violated condition ([`domain_limit`](Self::domain_limit)).
    pub fn stop_reason(&self) -> String {
        match &self.domain_limit {
            Some(limit) if !self.converged => format!("{} ({limit})", self.termination),
            _ => self.termination.to_string(),
        }
    }
}

/// A chain matrix of `D / 3` blocks as a fixed-size dense matrix (on the stack).
fn dense_fixed<const D: usize>(k: &ChainMatrix<3>) -> nalgebra::SMatrix<f64, D, D> {
    let mut m = nalgebra::SMatrix::<f64, D, D>::zeros();
    for b in 0..D / 3 {
        for a in 0..D / 3 {
            let block = match a.cmp(&b) {
                std::cmp::Ordering::Less => k.p[b].transpose() * k.q[a],
                std::cmp::Ordering::Equal => k.diagonal[b],
                std::cmp::Ordering::Greater => k.s[b].transpose() * k.t[a],
            };
            m.fixed_view_mut::<3, 3>(3 * b, 3 * a).copy_from(&block);
        }
    }
    m
}

/// Where a [`newton`](Arm::newton) run stopped: the last iterate, its residual and stiffness.
struct Newton {
    qs: Vec<Vec3<f64>>,
    r: DVector<f64>,
    k: ChainMatrix<3>,
    iterations: usize,
    termination: Termination,
    domain_limit: Option<DomainError>,
}

impl Arm {
    /// Force scale of the equilibrium tolerance: `E·A` of the stiffest module \[N\].
    pub(crate) fn force_scale(&self) -> f64 {
        self.robot
            .modules
            .iter()
            .map(|m| m.youngs_modulus_pa * m.section.area_m2())
            .fold(0.0, f64::max)
            .max(1e-12)
    }

    /// Residual `∂Π/∂Q − Q_M` at Q, stacked (3N).
    pub fn residual(
        &self,
        qs: &[Vec3<f64>],
        pressures_pa: &[[f64; CHANNELS]],
        loads: &Loads,
    ) -> DVector<f64> {
        let (b, _) = self.equilibrium_rhs(qs, loads);
        let mut r = DVector::zeros(3 * qs.len());
        for (n, q) in qs.iter().enumerate() {
            let a = self.pressure_matrix(n, q);
            let rn = b[n] - a * Vec3::from(pressures_pa[n]);
            r.fixed_rows_mut::<3>(3 * n).copy_from(&rn);
        }
        r
    }

    /// Jacobian of the residual: the Hessian of Π minus `∂Q_M/∂Q` (3N × 3N). The elastic and gas
    /// blocks are per-module Hessians (`module_hessian`: the f64 expansion of the energy, held
    /// equal to AD of the definition by a test); the load part is [`crate::loads::load_stiffness`].
    pub fn residual_jacobian(
        &self,
        qs: &[Vec3<f64>],
        pressures_pa: &[[f64; CHANNELS]],
        loads: &Loads,
    ) -> DMatrix<f64> {
        self.chain_jacobian(qs, pressures_pa, loads).dense()
    }

    /// [`residual_jacobian`](Self::residual_jacobian) in chain form, formed in O(N): the module
    /// Hessians minus the load stiffness on the diagonal, the load stiffness's factors off it
    /// (below `−C_bᵀ Ω_a`, above `−Ω_bᵀ C'_a`).
    pub(crate) fn chain_jacobian(
        &self,
        qs: &[Vec3<f64>],
        pressures_pa: &[[f64; CHANNELS]],
        loads: &Loads,
    ) -> ChainMatrix<3> {
        let LoadStiffnessBlocks {
            diagonal,
            omega,
            c_full,
            c_points,
        } = load_stiffness_blocks(&self.robot, qs, loads);
        // Formed in place of the load blocks (the collects reuse their vectors).
        ChainMatrix {
            diagonal: diagonal
                .into_iter()
                .enumerate()
                .map(|(n, kl)| self.module_hessian(n, &qs[n], &pressures_pa[n]) - kl)
                .collect(),
            p: c_full.into_iter().map(|c| -c).collect(),
            q: omega.clone(),
            s: omega,
            t: c_points.into_iter().map(|c| -c).collect(),
        }
    }

    /// Smallest eigenvalue of the symmetrised stiffness in channel-length coordinates of a
    /// stiffness in chain form: the dense eigen-solver for up to three modules, beyond that the
    /// inertia bisection of [`ChainMatrix`] (O(N) per step), dense only if that fails.
    fn min_chain_eigenvalue(&self, k: &ChainMatrix<3>) -> f64 {
        let n = k.blocks();
        // Up to three modules: the fixed-size dense eigen-solver on K_L = G⁻ᵀ K G⁻¹, symmetrised.
        let fixed = |d: usize| -> f64 {
            macro_rules! at {
                ($d:literal) => {{
                    let mut kl = dense_fixed::<$d>(k);
                    for a in 0..n {
                        for b in 0..n {
                            let block: M3 = kl.fixed_view::<3, 3>(3 * a, 3 * b).into_owned();
                            kl.fixed_view_mut::<3, 3>(3 * a, 3 * b).copy_from(
                                &(self.channel_map[a].1.transpose()
                                    * block
                                    * self.channel_map[b].1),
                            );
                        }
                    }
                    ((kl + kl.transpose()) * 0.5).symmetric_eigenvalues().min()
                }};
            }
            match d {
                1 => at!(3),
                2 => at!(6),
                _ => at!(9),
            }
        };
        if n <= 3 {
            return fixed(n);
        }
        // K_L = G⁻ᵀ K G⁻¹: the factors times G⁻¹; its symmetric part has, below the diagonal,
        // ½ (P̃_bᵀ Q̃_a + T̃_bᵀ S̃_a) = [P̃_b; T̃_b]ᵀ · ½ [Q̃_a; S̃_a].
        let g_inv = |b: usize| self.channel_map[b].1;
        let diagonal = (0..n)
            .map(|b| {
                let d = g_inv(b).transpose() * k.diagonal[b] * g_inv(b);
                (d + d.transpose()) * 0.5
            })
            .collect();
        if k.p == k.t && k.q == k.s {
            // Without tip moments K is the Hessian of Π, symmetric block by block: the factors
            // themselves (rank 3) give the symmetric part.
            let p: Vec<M3> = (0..n).map(|b| k.p[b] * g_inv(b)).collect();
            let q: Vec<M3> = (0..n).map(|b| k.q[b] * g_inv(b)).collect();
            let symmetric = ChainMatrix::<3> {
                diagonal,
                p: p.clone(),
                q: q.clone(),
                s: q,
                t: p,
            };
            return symmetric
                .min_symmetric_eigenvalue()
                .unwrap_or_else(|| self.min_stiffness_eigenvalue(&k.dense()));
        }
        let stack = |top: M3, bottom: M3, scale: f64| {
            nalgebra::SMatrix::<f64, 6, 3>::from_fn(|i, j| {
                scale
                    * if i < 3 {
                        top[(i, j)]
                    } else {
                        bottom[(i - 3, j)]
                    }
            })
        };
        let lower_left: Vec<_> = (0..n)
            .map(|b| stack(k.p[b] * g_inv(b), k.t[b] * g_inv(b), 1.0))
            .collect();
        let lower_right: Vec<_> = (0..n)
            .map(|b| stack(k.q[b] * g_inv(b), k.s[b] * g_inv(b), 0.5))
            .collect();
        let symmetric = ChainMatrix::<6> {
            diagonal,
            p: lower_left.clone(),
            q: lower_right.clone(),
            s: lower_right,
            t: lower_left,
        };
        symmetric
            .min_symmetric_eigenvalue()
            .unwrap_or_else(|| self.min_stiffness_eigenvalue(&k.dense()))
    }

    /// The Newton step `K⁻¹ (−r)`: the O(N) block elimination of the chain form, checked by its
    /// residual; the dense LU with partial pivoting when a pivot block is singular or the check
    /// fails, and for up to three modules (where it is the cheaper). `None`: K singular.
    fn newton_step(k: &ChainMatrix<3>, r: &DVector<f64>) -> Option<DVector<f64>> {
        // Up to three modules a fixed-size dense LU (on the stack) is the cheaper.
        macro_rules! fixed {
            ($d:literal) => {{
                let b = nalgebra::SVector::<f64, $d>::from_fn(|i, _| -r[i]);
                return dense_fixed::<$d>(k)
                    .lu()
                    .solve(&b)
                    .map(|x| DVector::from_column_slice(x.as_slice()));
            }};
        }
        match k.blocks() {
            1 => fixed!(3),
            2 => fixed!(6),
            3 => fixed!(9),
            _ => {}
        }
        let rhs = -r;
        if let Some(step) = k.lu().and_then(|lu| lu.solve(&rhs)) {
            let defect = (k.mul_vec(&step) - &rhs).amax();
            if defect <= 1e-10 * rhs.amax() {
                return Some(step);
            }
        }
        k.dense().lu().solve(&rhs)
    }

    /// Merit of a residual for the line search: its 2-norm in energy units, the length rows (N)
    /// times the module's rest length `l_i` like the bending rows (J/rad). The plain norm mixes
    /// N·m with N; a step that gets the bend right but leaves a small axial force then looks worse
    /// than the straight start, and the search cut good steps from far away. Newton's direction
    /// descends on every weighted norm, so the test stays a descent test.
    fn merit(&self, r: &DVector<f64>) -> f64 {
        self.robot
            .modules
            .iter()
            .enumerate()
            .map(|(n, m)| {
                let (x, z, l) = (r[3 * n], r[3 * n + 1], r[3 * n + 2] * m.length_m);
                x * x + z * z + l * l
            })
            .sum::<f64>()
            .sqrt()
    }

    /// Smallest eigenvalue of the symmetrised stiffness `K` in channel-length coordinates \[N/m\].
    pub fn min_stiffness_eigenvalue(&self, k: &DMatrix<f64>) -> f64 {
        let n = self.module_count();
        // K_L = G⁻ᵀ K G⁻¹ block by block (G⁻¹ is block-diagonal), symmetrised.
        let mut sym = DMatrix::zeros(3 * n, 3 * n);
        for a in 0..n {
            for b in 0..n {
                let blk: M3 = k.fixed_view::<3, 3>(3 * a, 3 * b).into_owned();
                let kl = self.channel_map[a].1.transpose() * blk * self.channel_map[b].1;
                let mut dst = sym.fixed_view_mut::<3, 3>(3 * a, 3 * b);
                dst += kl * 0.5;
                let mut dst_t = sym.fixed_view_mut::<3, 3>(3 * b, 3 * a);
                dst_t += kl.transpose() * 0.5;
            }
        }
        // Fixed-size eigen-solvers for the common arm sizes (cheaper than the dynamic one).
        macro_rules! fixed {
            ($d:literal) => {
                nalgebra::SMatrix::<f64, $d, $d>::from_fn(|i, j| sym[(i, j)])
                    .symmetric_eigenvalues()
                    .min()
            };
        }
        match n {
            1 => fixed!(3),
            2 => fixed!(6),
            3 => fixed!(9),
            _ => sym.symmetric_eigenvalues().min(),
        }
    }

    /// Damped Newton from `qs` (in the domain) with its residual and stiffness `first`: the
    /// backtracking line search on [`merit`](Self::merit), halving while the domain guard
    /// refuses the trial pose.
    fn newton(
        &self,
        mut qs: Vec<Vec3<f64>>,
        first: (DVector<f64>, ChainMatrix<3>),
        pressures_pa: &[[f64; CHANNELS]],
        loads: &Loads,
        tol: f64,
        max_iterations: usize,
    ) -> Newton {
        let (mut r, k0) = first;
        let mut next_k = Some(k0);
        let mut iterations = 0;
        let mut termination = Termination::MaxIterations;
        let mut last_k = None;
        // Consecutive steps cut short by the domain guard (see Termination::DomainBoundary).
        let mut held_at_boundary = 0;
        // The domain condition of the last step the guard refused (reported on failure).
        let mut domain_limit = None;
        while iterations < max_iterations {
            let k = match next_k.take() {
                Some(k) => k,
                None => self.chain_jacobian(&qs, pressures_pa, loads),
            };
            let norm0 = r.amax();
            if norm0 <= tol {
                termination = Termination::Converged;
                last_k = Some(k);
                break;
            }
            iterations += 1;
            // The Jacobian is consumed by its factorisation; the rare failure paths below
            // recompute it at the same iterate for the eigenvalue report.
            let Some(step) = Self::newton_step(&k, &r) else {
                termination = Termination::SingularJacobian;
                break;
            };
            // Backtracking: stay in the domain, then require a decrease of |r|.
            let mut alpha = 1.0;
            let mut accepted = None;
            let mut domain_cut = false;
            domain_limit = None;
            for _ in 0..60 {
                let trial: Vec<Vec3<f64>> = qs
                    .iter()
                    .enumerate()
                    .map(|(n, q)| q + step.fixed_rows::<3>(3 * n) * alpha)
                    .collect();
                match self.check_pose(&trial) {
                    Ok(()) => {
                        let rt = self.residual(&trial, pressures_pa, loads);
                        if self.merit(&rt) <= (1.0 - 1e-4 * alpha) * self.merit(&r)
                            || rt.amax() <= tol
                        {
                            accepted = Some((trial, rt));
                            break;
                        }
                    }
                    Err(e) => {
                        domain_cut = true;
                        domain_limit = Some(e);
                    }
                }
                alpha *= 0.5;
            }
            match accepted {
                Some((trial, rt)) => {
                    qs = trial;
                    r = rt;
                }
                None => {
                    termination = Termination::LineSearchFailed;
                    break;
                }
            }
            held_at_boundary = if domain_cut && alpha < 0.1 {
                held_at_boundary + 1
            } else {
                0
            };
            if held_at_boundary >= 8 {
                termination = Termination::DomainBoundary;
                break;
            }
        }
        let k = match last_k {
            Some(k) => k,
            None => self.chain_jacobian(&qs, pressures_pa, loads),
        };
        if termination == Termination::MaxIterations && r.amax() <= tol {
            termination = Termination::Converged;
        }
        Newton {
            qs,
            r,
            k,
            iterations,
            termination,
            domain_limit,
        }
    }

    /// Continuation from the straight pose along the pressures `t·p`, `t` from 0 to 1: each
    /// step predicted by the tangent `dQ/dt = K⁻¹ A p` at the last equilibrium and corrected by
    /// [`newton`](Self::newton); a failed step is halved (down to 1/64 of the range), a
    /// converged one lets the next grow. Stops at the first `t` the branch cannot pass: then the
    /// result carries the domain condition that held the last correction.
    fn continuation(
        &self,
        pressures_pa: &[[f64; CHANNELS]],
        loads: &Loads,
        tol: f64,
        max_iterations: usize,
    ) -> Newton {
        let scaled = |t: f64| -> Vec<[f64; CHANNELS]> {
            pressures_pa.iter().map(|p| p.map(|x| x * t)).collect()
        };
        let rest = self.rest_pose();
        let zero = scaled(0.0);
        let first = (
            self.residual(&rest, &zero, loads),
            self.chain_jacobian(&rest, &zero, loads),
        );
        let mut at = self.newton(rest, first, &zero, loads, tol, max_iterations);
        if at.termination != Termination::Converged {
            return at;
        }
        let mut iterations = at.iterations;
        let (mut t, mut h) = (0.0f64, 0.25f64);
        let mut steps = 0;
        let mut domain_limit = None;
        while t < 1.0 && steps < 64 {
            steps += 1;
            let next = (t + h).min(1.0);
            let p_next = scaled(next);
            // Tangent predictor: K dQ = A Δp (the residual is b(Q) − A(Q) p).
            let mut push = DVector::zeros(3 * at.qs.len());
            for (n, q) in at.qs.iter().enumerate() {
                let dp = Vec3::from(pressures_pa[n]) * (next - t);
                push.fixed_rows_mut::<3>(3 * n)
                    .copy_from(&(self.pressure_matrix(n, q) * dp));
            }
            let predicted = Self::newton_step(&at.k, &(-push))
                .map(|dq| {
                    at.qs
                        .iter()
                        .enumerate()
                        .map(|(n, q)| q + dq.fixed_rows::<3>(3 * n))
                        .collect::<Vec<_>>()
                })
                .filter(|qs| self.check_pose(qs).is_ok())
                .unwrap_or_else(|| at.qs.clone());
            let first = (
                self.residual(&predicted, &p_next, loads),
                self.chain_jacobian(&predicted, &p_next, loads),
            );
            // A predicted step converges in a few iterations or is better halved.
            let step = self.newton(
                predicted,
                first,
                &p_next,
                loads,
                tol,
                max_iterations.min(12),
            );
            iterations += step.iterations;
            if step.termination == Termination::Converged {
                at = step;
                t = next;
                h *= 2.0;
            } else {
                domain_limit = step.domain_limit.or(domain_limit);
                h *= 0.5;
                if h < 1.0 / 64.0 {
                    break;
                }
            }
        }
        if t < 1.0 {
            at.termination = Termination::DomainBoundary;
            at.domain_limit = domain_limit;
        }
        at.iterations = iterations;
        at
    }

    /// Forward statics: the equilibrium pose under channel pressures \[Pa\] (one triple per module),
    /// gravity, tip bodies and `loads`.
    pub fn forward_statics(
        &self,
        pressures_pa: &[[f64; CHANNELS]],
        loads: &Loads,
        options: &ForwardOptions,
    ) -> Result<ForwardSolution, StaticsError> {
        self.forward_statics_chain(pressures_pa, loads, options)
            .map(|(sol, _)| sol)
    }

    /// [`forward_statics`](Self::forward_statics) and the stiffness `K` at the last iterate (the
    /// Jacobians of the bounded inverse reuse it).
    pub(crate) fn forward_statics_with_stiffness(
        &self,
        pressures_pa: &[[f64; CHANNELS]],
        loads: &Loads,
        options: &ForwardOptions,
    ) -> Result<(ForwardSolution, DMatrix<f64>), StaticsError> {
        self.forward_statics_chain(pressures_pa, loads, options)
            .map(|(sol, k)| (sol, k.dense()))
    }

    /// [`forward_statics`](Self::forward_statics) and the stiffness at the last iterate in chain
    /// form.
    fn forward_statics_chain(
        &self,
        pressures_pa: &[[f64; CHANNELS]],
        loads: &Loads,
        options: &ForwardOptions,
    ) -> Result<(ForwardSolution, ChainMatrix<3>), StaticsError> {
        let nmod = self.module_count();
        self.validate_inputs(pressures_pa.len(), loads)?;
        for (n, p) in pressures_pa.iter().enumerate() {
            if !p.iter().all(|v| v.is_finite()) {
                return Err(StaticsError::NotFinite {
                    module: ModuleIndex::new(n),
                    what: "pressure",
                });
            }
            if let Some(v) = p
                .iter()
                .find(|v| !limits::within(**v, limits::MAX_PRESSURE_PA))
            {
                // Beyond the accepted magnitude the model's numbers may overflow: outside its domain.
                return Err(StaticsError::Domain(
                    DomainError::new(
                        "pressure [Pa]",
                        *v,
                        format!(
                            "beyond the accepted magnitude {:e} Pa",
                            limits::MAX_PRESSURE_PA
                        ),
                    )
                    .in_module(ModuleIndex::new(n)),
                ));
            }
        }
        let qs: Vec<Vec3<f64>> = match &options.start {
            Some(s) => {
                if s.len() != nmod {
                    return Err(StaticsError::ModuleCount {
                        expected: nmod,
                        got: s.len(),
                    });
                }
                if let Some((n, _)) = s
                    .iter()
                    .enumerate()
                    .find(|(_, q)| !q.iter().all(|v| v.is_finite()))
                {
                    return Err(StaticsError::NotFinite {
                        module: ModuleIndex::new(n),
                        what: "start configuration q",
                    });
                }
                s.iter().map(|q| Vec3::from(*q)).collect()
            }
            None => self
                .robot
                .modules
                .iter()
                .map(|m| Vec3::new(0.0, 0.0, m.length_m))
                .collect(),
        };
        self.check_pose(&qs)?;
        let tol = options.tolerance * self.force_scale();
        // A cold start without external loads begins at the rest pose, whose residual and
        // Jacobian are linear in p and precomputed.
        let from_rest =
            options.start.is_none() && loads.forces.is_empty() && loads.moments.is_empty();
        let first = if from_rest {
            self.rest_residual_and_jacobian(pressures_pa)
        } else {
            let r = self.residual(&qs, pressures_pa, loads);
            let k = self.chain_jacobian(&qs, pressures_pa, loads);
            (r, k)
        };
        let mut run = self.newton(qs, first, pressures_pa, loads, tol, options.max_iterations);
        let stalled = !matches!(
            run.termination,
            Termination::Converged | Termination::MaxIterations
        );
        if stalled && options.start.is_none() {
            // From far away Newton may stall at the domain's edge although the branch of
            // equilibria from the straight pose reaches these pressures: follow it. Not when
            // the iteration limit stopped it: that limit is the caller's.
            let continued = self.continuation(pressures_pa, loads, tol, options.max_iterations);
            let iterations = run.iterations + continued.iterations;
            if continued.termination == Termination::Converged {
                run = continued;
            } else if continued.domain_limit.is_some() {
                // The branch leaves the domain before these pressures: its edge is the answer.
                run = Newton {
                    domain_limit: continued.domain_limit,
                    termination: Termination::DomainBoundary,
                    ..run
                };
            }
            run.iterations = iterations;
        }
        let Newton {
            qs,
            r,
            k,
            iterations,
            termination,
            domain_limit,
        } = run;
        let frames = ArmFrames::new(&self.robot, &qs);
        let min_eigenvalue = self.min_chain_eigenvalue(&k);
        let solution = ForwardSolution {
            tips_world_m: frames
                .tips
                .iter()
                .map(|t| [t.translation[0], t.translation[1], t.translation[2]])
                .collect(),
            tracked_world_m: frames
                .tips
                .iter()
                .zip(&self.robot.modules)
                .map(|(t, m)| {
                    let p = t.apply(&Vec3::from(m.tracked_point_m));
                    [p[0], p[1], p[2]]
                })
                .collect(),
            arcs: qs.iter().map(Arc::from_q).collect(),
            q: qs.iter().map(|q| [q[0], q[1], q[2]]).collect(),
            converged: termination == Termination::Converged,
            termination,
            iterations,
            residual: r.amax(),
            min_eigenvalue,
            domain_limit: if termination == Termination::Converged {
                None
            } else {
                domain_limit
            },
        };
        solution.check_finite()?;
        Ok((solution, k))
    }
}
