//! Bounded inverse statics: the channel pressures within `[p_min, p_max]` whose equilibrium puts
//! the tracked points closest to their targets (MODEL.md §6).
//!
//! # Problem
//! For targets `T_n` of a set S of modules with weights `w_n > 0`, find
//!
//! ```text
//! min_p  f(p) = ½ Σ_(n ∈ S) w_n ‖X_n(Q*(p)) − T_n‖² + ½ ρ² ‖p − p_ref‖²   s.t.  lo ≤ p ≤ hi
//! ```
//!
//! where `Q*(p)` is the equilibrium for the pressures p (forward statics, `r(Q*, p) = 0`),
//! `lo`/`hi` are each module's `min_pressure`/`max_pressure` (narrowed to `start ± max_step` when a
//! step limit is given) and `ρ ≥ 0` \[m/Pa\] an optional regularisation towards a reference
//! pressure, which makes redundant cases (fewer targeted coordinates than channels) well posed.
//!
//! # Algorithm and why it is correct
//! * **Fast path.** When every module is targeted, the kinematic inverse gives the unique
//!   configuration with `X(Q) = T` and `A(Q) p = b(Q)` the unique pressures holding it (exact
//!   inverse statics). If those pressures lie within the bounds, they are the answer: the tracking
//!   term is zero there, its global minimum, and the pressures are feasible. (Regularisation only
//!   ranks pressures of equal tracking error; with every module targeted there is one such
//!   pressure, so it is not applied.)
//! * **Otherwise** a projected Levenberg–Marquardt iteration over the pressures. The residual
//!   vector is `e = (√w_n (X_n − T_n))_(n ∈ S) ⊕ ρ (p − p_ref)` and its Jacobian uses the exact
//!   implicit derivative of the equilibrium, `dX/dp = (∂X/∂Q) K⁻¹ A` (see
//!   [`equilibrium_jacobians`](crate::statics::Arm::equilibrium_jacobians)); the gradient is
//!   `g = Jᵀe`. At each iterate the active set is the channels at a bound whose gradient points out
//!   of the box (`g_i > 0` at `lo`, `g_i < 0` at `hi`); the step solves
//!   `(H_F + λ D_F) δ_F = −g_F` on the free channels — those of them at a bound that the step
//!   would push outwards held too, and the step recomputed, so that it is the model's step on the
//!   face of the box the iterate is on (`refined_step`) — is projected onto the box, and is
//!   accepted only if f decreases and the trial's equilibrium is stable (every trial is an
//!   equilibrium solved to the tolerance of forward statics, so every accepted iterate is a
//!   stable equilibrium). `H` is the Gauss–Newton `JᵀJ` plus, where that stays positive
//!   definite, a secant estimate of the second-order term `Σ e_i ∇²e_i` (`Curvature`; it matters
//!   for targets out of reach, where the residual stays large and Gauss–Newton alone converges
//!   slowly), and λ follows the gain ratio of the accepted steps (`Damping`). As λ grows the
//!   projected step tends to a short projected-gradient step, which decreases f whenever the
//!   iterate is not stationary; so the iteration stops only at a point where no descent is
//!   possible.
//! * **Cost.** A trial's equilibrium starts from the first-order prediction
//!   `Q + (dQ/dp) δp` (the Jacobian's own `dQ/dp`) and is solved by the chord method with the
//!   current iterate's factorised `K`: residual evaluations only, the stiffness refactorised only
//!   when the contraction is slow, then `K` once at the result for the next Jacobian. Full Newton
//!   (forward statics with its line search) is the fallback. The first iterate starts from the
//!   exact inverse's configuration, and a rejected step is retried with a damping of at least
//!   1e-2 of the diagonal (below that the step barely changes). A warm start's equilibrium (a
//!   caller's previous configuration) is solved by the chord method with the stiffness there;
//!   along a path ([`Arm::track_path`]) each step starts from the previous step's final iterate
//!   itself — an equilibrium within this step's bounds whose stiffness and `dX/dp` do not depend
//!   on the targets — so a step costs only its own iterations (three or four along the benchmark's
//!   loop out of reach).
//! * **Configuration-space phase** (before the loop above, when no warm-start configuration is
//!   given). With Q free, the pressures of an equilibrium are explicit, `p(Q) = A(Q)⁻¹ b(Q)`
//!   (inverse statics: one 3×3 solve per module), and `dp/dQ = A⁻¹ K` (differentiating
//!   `r = b − A p = 0`), the inverse of `dQ/dp`. So the same Levenberg–Marquardt step `δp` (the
//!   same model, Jacobian and active set) is taken as `δQ = (dQ/dp) δp` and its trial evaluated by
//!   inverse statics at `Q + δQ` — an exact equilibrium of `p(Q + δQ)`, with no forward solve.
//!   `p(Q + δQ)` misses the step's pressures by the second-order remainder; the free channels keep
//!   it (they only have to stay in the box), the channels the step puts at a bound (and any that
//!   leave the box) are returned to it by corrections `δQ += (dQ/dp)_:,a (bound_a − p_a)` — the
//!   chord method on those channels alone — to a thousandth of the step (early, long steps) and
//!   to 1e-10 of the pressure scale at the end. Every accepted iterate is thus an equilibrium
//!   within the box to that tolerance, and f decreases monotonically. At its stationary point
//!   the equilibrium of the pressures with the held channels exactly on their bounds is solved (the
//!   chord method from its Q: the residual there is already at the tolerance's level) and the
//!   pressure-space loop starts from it: it confirms the KKT conditions at an exact equilibrium
//!   (usually at once) or finishes, so the result is correct whichever phase ends it. It pays
//!   where trial equilibria are expensive (many chord iterations, chord sections); with a warm
//!   start the pressure-space loop alone is faster.
//! * **Stopping** is the first-order (KKT) condition of the box problem: on the free channels the
//!   gradient vanishes (`|g_i| ≤ tol · ‖J_:,i‖ ‖e‖`, a scale-free angle test), and every channel at a
//!   bound has a multiplier of the right sign (`g_i ≥ 0` at `lo`, `≤ 0` at `hi`: pushing the
//!   pressure into the box would not reduce the error). A zero tracking error also stops it.
//!
//! The result is a local optimum; for targets outside the workspace it is the nearest reachable
//! point (in the weighted sense), reported with its residual, not an error.
//!
//! # Limits
//! * Pressures can have more than one stable equilibrium (an arm bent far, near a fold of its
//!   equilibria): the result is the one the iteration followed, continuously from its start; a
//!   forward solve from the straight pose may find the other.
//! * The model's domain (MODEL.md §7: e.g. how far a braid can extend) is not a constraint of
//!   the problem: trials outside it are rejected like failed solves. Where the nearest point lies
//!   on its boundary (targets far above the arm on `stiff-flop-2016`), the iteration ends next
//!   to it, stationary only to the precision of the last accepted steps.

use super::{Arm, ForwardOptions, StaticsError, FEASIBILITY_SLACK};
use crate::loads::{ArmFrames, Loads};
use crate::math::Vec3;
use crate::module_index::ModuleIndex;
use crate::robot::CHANNELS;
use nalgebra::{DMatrix, DVector};

/// Problems with the inputs of bounded inverse statics, Jacobians and paths.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// Invalid input of the underlying statics (module counts, non-finite numbers, loads, domain).
    #[error(transparent)]
    Statics(#[from] StaticsError),
    /// No target given.
    #[error("no target given: name at least one module's tracked point")]
    NoTargets,
    /// A module number outside the robot.
    #[error("{module} does not exist (the robot has {modules})")]
    TargetModule {
        /// The module named.
        module: ModuleIndex,
        /// Modules of the robot.
        modules: usize,
    },
    /// Two targets for one module.
    #[error("{module} has more than one target")]
    DuplicateTarget {
        /// The module.
        module: ModuleIndex,
    },
    /// A weight that is not a positive finite number.
    #[error("{module}: target weight {value} must be a positive finite number")]
    Weight {
        /// The module.
        module: ModuleIndex,
        /// The weight given.
        value: f64,
    },
    /// A non-finite or out-of-range option.
    #[error("{what} = {value}: {requirement}")]
    Option {
        /// Which option.
        what: &'static str,
        /// Its value.
        value: f64,
        /// What is required.
        requirement: &'static str,
    },
    /// The stiffness K is singular at the equilibrium (no Jacobian: a buckling point).
    #[error(
        "the stiffness matrix is singular at this equilibrium (a buckling point): no Jacobian"
    )]
    SingularStiffness,
    /// Forward statics did not converge where an equilibrium was required.
    #[error("forward statics did not converge: {0}")]
    NotConverged(String),
}

/// A target for one module's tracked point.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BoundedTarget {
    /// Module, 0-based.
    pub module: usize,
    /// Target of the tracked point in the world \[m\].
    pub point_world_m: [f64; 3],
    /// Weight `w_n` (> 0) of this module's squared error.
    pub weight: f64,
}

impl BoundedTarget {
    /// A target of weight 1.
    pub fn new(module: usize, point_world_m: [f64; 3]) -> Self {
        BoundedTarget {
            module,
            point_world_m,
            weight: 1.0,
        }
    }
}

/// Whether a channel pressure ends at a bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum ActiveBound {
    /// Strictly inside its bounds.
    Free,
    /// At its lower bound.
    Lower,
    /// At its upper bound.
    Upper,
}

/// Why the bounded inverse stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum BoundedTermination {
    /// The exact inverse statics is within the bounds (fast path).
    Exact,
    /// The tracking error reached zero (below 1e-12 m).
    Reached,
    /// First-order optimality (KKT) to tolerance, with a non-zero error.
    Stationary,
    /// No step reduced the objective before the conditions were met.
    NoDecrease,
    /// Iteration limit reached.
    MaxIterations,
    /// No pressure in the bounds has a converged equilibrium to start from.
    NoEquilibrium,
}

impl std::fmt::Display for BoundedTermination {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            BoundedTermination::Exact => "exact",
            BoundedTermination::Reached => "reached",
            BoundedTermination::Stationary => "nearest",
            BoundedTermination::NoDecrease => "no-decrease",
            BoundedTermination::MaxIterations => "max-iterations",
            BoundedTermination::NoEquilibrium => "no-equilibrium",
        })
    }
}

/// Options of the bounded inverse.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundedOptions {
    /// `ρ` \[m/Pa\] of the regularisation `½ ρ² ‖p − p_ref‖²`; 0 (default) = none.
    pub regularization_m_per_pa: f64,
    /// `p_ref` \[Pa\] per module; default the lower bounds.
    pub reference_pa: Option<Vec<[f64; CHANNELS]>>,
    /// Warm start: pressures \[Pa\] of a nearby solution (a path's previous step).
    pub start_pa: Option<Vec<[f64; CHANNELS]>>,
    /// Warm start: the equilibrium q of `start_pa`.
    pub start_q: Option<Vec<[f64; 3]>>,
    /// Largest change of any channel pressure from `start_pa` \[Pa\] (needs `start_pa`).
    pub max_step_pa: Option<f64>,
    /// Iteration limit of the Levenberg–Marquardt loop (default 200; the configuration-space
    /// phase takes at most half of it). Targets far out of reach on the built-in robots take up
    /// to about 100.
    pub max_iterations: usize,
    /// Stationarity tolerance (the angle test in the module docs).
    pub tolerance: f64,
    /// Take the steps in configuration space first (inverse statics at each trial, no forward
    /// solve; see the module docs) when no warm-start configuration `start_q` is given; default
    /// true. `false` keeps the pressure-space loop alone.
    pub configuration_space: bool,
}

impl Default for BoundedOptions {
    fn default() -> Self {
        BoundedOptions {
            regularization_m_per_pa: 0.0,
            reference_pa: None,
            start_pa: None,
            start_q: None,
            max_step_pa: None,
            max_iterations: 200,
            tolerance: 1e-8,
            configuration_space: true,
        }
    }
}

/// Result of the bounded inverse.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BoundedSolution {
    /// Channel pressures \[Pa\] per module, within the bounds.
    pub pressures_pa: Vec<[f64; CHANNELS]>,
    /// Equilibrium q per module.
    pub q: Vec<[f64; 3]>,
    /// Tracked points of the equilibrium in the world \[m\].
    pub tracked_world_m: Vec<[f64; 3]>,
    /// Distance from the target \[m\] per module (`None` for modules without a target).
    pub residual_m: Vec<Option<f64>>,
    /// Which channels end at a bound.
    pub active: Vec<[ActiveBound; CHANNELS]>,
    /// Bounds used \[Pa\] (the description's, narrowed by a step limit).
    pub lower_pa: Vec<[f64; CHANNELS]>,
    /// Upper bounds used \[Pa\].
    pub upper_pa: Vec<[f64; CHANNELS]>,
    /// `∂f/∂p` at the result \[m²/Pa\] (the KKT multipliers of active bounds).
    pub gradient: Vec<[f64; CHANNELS]>,
    /// The objective f \[m²\].
    pub objective_m2: f64,
    /// First-order optimality: the largest gradient angle `|g_i| / (‖J_:,i‖ ‖e‖)` over the channels
    /// not held at a bound (0 on the fast path).
    pub stationarity: f64,
    /// Stopped at an optimum (exact, reached or stationary).
    pub converged: bool,
    /// Why it stopped.
    pub termination: BoundedTermination,
    /// Levenberg–Marquardt iterations (0 on the fast path).
    pub iterations: usize,
}

/// One evaluated iterate: an equilibrium and its residual vector.
#[derive(Clone)]
struct Iterate {
    /// Stiffness K at the equilibrium (for the Jacobian); empty (0 × 0) for a trial of the chord
    /// method until it is accepted.
    k: DMatrix<f64>,
    p: DVector<f64>,
    q: Vec<Vec3<f64>>,
    x: Vec<[f64; 3]>,
    e: DVector<f64>,
    f: f64,
}

/// The exact linearisation at an iterate: the residual vector's Jacobian, `dQ/dp` and `dX/dp`.
#[derive(Clone)]
struct Linearisation {
    j: DMatrix<f64>,
    dq_dp: DMatrix<f64>,
    dx_dp: DMatrix<f64>,
}

/// What a path's step hands to the next: its final equilibrium with its stiffness and its
/// linearisation (which do not depend on the targets), so that the next step starts from it at
/// the cost of one residual vector.
#[derive(Clone)]
pub(crate) struct PathState {
    it: Iterate,
    dq_dp: DMatrix<f64>,
    dx_dp: DMatrix<f64>,
}

/// A start: pressures and, when known, a configuration to warm-start forward statics from.
type StartPoint = (DVector<f64>, Option<Vec<Vec3<f64>>>);

/// Validated problem data.
struct Problem<'a> {
    arm: &'a Arm,
    loads: &'a Loads,
    /// (module, target, √w).
    targets: Vec<(usize, Vec3<f64>, f64)>,
    lo: DVector<f64>,
    hi: DVector<f64>,
    rho: f64,
    reference: DVector<f64>,
    /// Equilibrium tolerance of forward statics \[N\]: its `tolerance ×` the arm's force scale.
    force_tolerance: f64,
}

/// The least relative damping λ after a rejected trial step.
const MIN_DAMPING_AFTER_REJECTION: f64 = 1e-2;
/// The relative damping beyond which a step is too short to show a decrease.
const MAX_DAMPING: f64 = 1e12;

/// The relative damping λ of the Levenberg–Marquardt steps, updated by the gain ratio
/// `ρ = actual / predicted decrease` of each accepted step (Nielsen's rule,
/// `λ ← λ · max(⅓, 1 − (2ρ − 1)³)`): a step whose decrease the model predicts well (ρ ≈ 1)
/// lowers λ by up to 3×, one it overestimates raises it (ρ < ½). With targets out of reach the
/// residual is large and the Gauss–Newton model misses the curvature `Σ e_i ∇²e_i`; a rule that
/// lowers λ by a fixed factor after every accepted step then overshoots the minimum each time
/// and zigzags across it with a contraction close to 1 (far targets on `stiff-flop-2016` ran into
/// the iteration limit so). The gain ratio keeps λ where the damped model
/// matches the objective, so the steps stop overshooting.
struct Damping {
    lambda: f64,
    /// Growth factor of the next rejection (doubled on each one in a row).
    nu: f64,
}

impl Damping {
    fn new() -> Self {
        Damping {
            lambda: 1e-6,
            nu: 2.0,
        }
    }

    /// After an accepted step of gain ratio `rho`.
    fn accepted(&mut self, rho: f64) {
        let factor = if rho.is_finite() {
            (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0)
        } else {
            1.0 / 3.0
        };
        self.lambda = (self.lambda * factor).clamp(1e-12, MAX_DAMPING);
        self.nu = 2.0;
    }

    /// After a rejected trial: damping far below the diagonal leaves the step almost the
    /// Gauss–Newton one, so it is raised at least to a level that changes the step visibly.
    fn rejected(&mut self) {
        self.lambda = (self.lambda * self.nu).max(MIN_DAMPING_AFTER_REJECTION);
        self.nu *= 2.0;
    }

    /// When the damped matrix is not positive definite or the step moves nothing.
    fn raise(&mut self) {
        self.lambda *= 8.0;
    }
}

/// Chord iterations allowed before falling back to full Newton.
const CHORD_ITERATIONS: usize = 16;
/// Stiffness refactorisations allowed in one chord solve.
const CHORD_REFRESHES: usize = 3;
/// Required reduction of the residual per chord iteration (a slower contraction means the
/// stiffness has changed too much since it was factorised).
const CHORD_CONTRACTION: f64 = 0.5;

fn flatten(p: &[[f64; CHANNELS]]) -> DVector<f64> {
    DVector::from_iterator(CHANNELS * p.len(), p.iter().flatten().copied())
}

fn unflatten(p: &DVector<f64>) -> Vec<[f64; CHANNELS]> {
    p.as_slice()
        .chunks(CHANNELS)
        .map(|c| [c[0], c[1], c[2]])
        .collect()
}

fn check_pressures(
    what: &'static str,
    p: &[[f64; CHANNELS]],
    modules: usize,
) -> Result<(), ControlError> {
    if p.len() != modules {
        return Err(StaticsError::ModuleCount {
            expected: modules,
            got: p.len(),
        }
        .into());
    }
    for (n, v) in p.iter().enumerate() {
        if !v.iter().all(|x| x.is_finite()) {
            return Err(StaticsError::NotFinite {
                module: ModuleIndex::new(n),
                what,
            }
            .into());
        }
    }
    Ok(())
}

impl<'a> Problem<'a> {
    fn new(
        arm: &'a Arm,
        targets: &[BoundedTarget],
        loads: &'a Loads,
        options: &BoundedOptions,
    ) -> Result<Self, ControlError> {
        let nmod = arm.module_count();
        arm.validate_inputs(nmod, loads)?;
        if targets.is_empty() {
            return Err(ControlError::NoTargets);
        }
        let mut seen = vec![false; nmod];
        let mut list = Vec::with_capacity(targets.len());
        for t in targets {
            if t.module >= nmod {
                return Err(ControlError::TargetModule {
                    module: ModuleIndex::new(t.module),
                    modules: nmod,
                });
            }
            if seen[t.module] {
                return Err(ControlError::DuplicateTarget {
                    module: ModuleIndex::new(t.module),
                });
            }
            seen[t.module] = true;
            if !(t.weight.is_finite() && t.weight > 0.0) {
                return Err(ControlError::Weight {
                    module: ModuleIndex::new(t.module),
                    value: t.weight,
                });
            }
            if !t.point_world_m.iter().all(|v| v.is_finite()) {
                return Err(StaticsError::NotFinite {
                    module: ModuleIndex::new(t.module),
                    what: "target position",
                }
                .into());
            }
            list.push((t.module, Vec3::from(t.point_world_m), t.weight.sqrt()));
        }
        list.sort_by_key(|t| t.0);
        let rho = options.regularization_m_per_pa;
        if !(rho.is_finite() && rho >= 0.0) {
            return Err(ControlError::Option {
                what: "regularization",
                value: rho,
                requirement: "must be a finite number ≥ 0",
            });
        }
        if !(options.tolerance.is_finite() && options.tolerance > 0.0) {
            return Err(ControlError::Option {
                what: "tolerance",
                value: options.tolerance,
                requirement: "must be a positive finite number",
            });
        }
        let mut lo = DVector::zeros(CHANNELS * nmod);
        let mut hi = DVector::zeros(CHANNELS * nmod);
        for (n, m) in arm.robot.modules.iter().enumerate() {
            for k in 0..CHANNELS {
                lo[CHANNELS * n + k] = m.min_pressure_pa;
                hi[CHANNELS * n + k] = m.max_pressure_pa;
            }
        }
        if let Some(s) = &options.start_pa {
            check_pressures("start pressure", s, nmod)?;
        }
        if let Some(q) = &options.start_q {
            if q.len() != nmod {
                return Err(StaticsError::ModuleCount {
                    expected: nmod,
                    got: q.len(),
                }
                .into());
            }
        }
        if let Some(step) = options.max_step_pa {
            if !(step.is_finite() && step > 0.0) {
                return Err(ControlError::Option {
                    what: "max pressure step [Pa]",
                    value: step,
                    requirement: "must be a positive finite number",
                });
            }
            let Some(s) = &options.start_pa else {
                return Err(ControlError::Option {
                    what: "max pressure step [Pa]",
                    value: step,
                    requirement: "needs the start pressures it limits the change from",
                });
            };
            // The window around the start (itself moved into the bounds first).
            let s = flatten(s).zip_zip_map(&lo, &hi, |s, l, h| s.clamp(l, h));
            for i in 0..lo.len() {
                lo[i] = lo[i].max(s[i] - step);
                hi[i] = hi[i].min(s[i] + step);
            }
        }
        let reference = match &options.reference_pa {
            Some(r) => {
                check_pressures("reference pressure", r, nmod)?;
                flatten(r)
            }
            None => lo.clone(),
        };
        Ok(Problem {
            arm,
            loads,
            targets: list,
            lo,
            hi,
            rho,
            reference,
            force_tolerance: ForwardOptions::default().tolerance * arm.force_scale(),
        })
    }

    fn clamp(&self, p: &DVector<f64>) -> DVector<f64> {
        p.zip_zip_map(&self.lo, &self.hi, |p, l, h| p.clamp(l, h))
    }

    fn residual_len(&self) -> usize {
        3 * self.targets.len() + if self.rho > 0.0 { self.lo.len() } else { 0 }
    }

    fn residual(&self, x: &[[f64; 3]], p: &DVector<f64>) -> DVector<f64> {
        let mut e = DVector::zeros(self.residual_len());
        for (r, (m, t, sw)) in self.targets.iter().enumerate() {
            for i in 0..3 {
                e[3 * r + i] = sw * (x[*m][i] - t[i]);
            }
        }
        if self.rho > 0.0 {
            let off = 3 * self.targets.len();
            for i in 0..p.len() {
                e[off + i] = self.rho * (p[i] - self.reference[i]);
            }
        }
        e
    }

    /// The equilibrium for p (warm-started from `start`), or `None` when forward statics fails.
    fn evaluate(&self, p: DVector<f64>, start: Option<&[Vec3<f64>]>) -> Option<Iterate> {
        let pressures = unflatten(&p);
        let options = ForwardOptions {
            start: start.map(|s| s.iter().map(|q| [q[0], q[1], q[2]]).collect()),
            ..ForwardOptions::default()
        };
        let (sol, k) = self
            .arm
            .forward_statics_with_stiffness(&pressures, self.loads, &options)
            .ok()?;
        if !sol.converged {
            return None;
        }
        let e = self.residual(&sol.tracked_world_m, &p);
        Some(Iterate {
            k,
            f: 0.5 * e.norm_squared(),
            q: sol.q.iter().map(|q| Vec3::from(*q)).collect(),
            x: sol.tracked_world_m,
            e,
            p,
        })
    }

    /// The equilibrium for p by the chord (simplified Newton) method from `start` with the
    /// factorised stiffness `lu` of a nearby iterate: residual evaluations only while they contract
    /// fast; when one does not, the stiffness is refactorised at the current point (a Newton step),
    /// at most [`CHORD_REFRESHES`] times; then the stiffness once at the result. It stops at the
    /// tolerance of forward statics (so its result is an equilibrium to the same precision) and
    /// gives `None` when the iteration fails to decrease the residual or leaves the domain — the
    /// caller then solves by full Newton with its line search.
    fn evaluate_chord(
        &self,
        p: &DVector<f64>,
        start: Vec<Vec3<f64>>,
        lu: &nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>,
    ) -> Option<Iterate> {
        let pressures = unflatten(p);
        let mut q = start;
        let mut r = self.arm.residual(&q, &pressures, self.loads);
        let mut refreshed: Option<nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>> = None;
        let mut refreshes = 0;
        let mut converged = false;
        for _ in 0..CHORD_ITERATIONS {
            let norm = r.amax();
            if !norm.is_finite() {
                return None;
            }
            if norm <= self.force_tolerance {
                converged = true;
                break;
            }
            let step = refreshed.as_ref().unwrap_or(lu).solve(&(-&r))?;
            let trial: Vec<Vec3<f64>> = q
                .iter()
                .enumerate()
                .map(|(n, q)| q + step.fixed_rows::<3>(3 * n))
                .collect();
            self.arm.check_pose(&trial).ok()?;
            let rt = self.arm.residual(&trial, &pressures, self.loads);
            let rnorm = rt.amax();
            if rnorm <= CHORD_CONTRACTION * norm || rnorm <= self.force_tolerance {
                q = trial;
                r = rt;
                continue;
            }
            if refreshes >= CHORD_REFRESHES || !(rnorm < norm) {
                return None;
            }
            // A decrease too slow for the old stiffness: keep it and refactorise here.
            q = trial;
            r = rt;
            refreshes += 1;
            refreshed = Some(self.arm.residual_jacobian(&q, &pressures, self.loads).lu());
        }
        if !converged {
            return None;
        }
        let frames = ArmFrames::new(&self.arm.robot, &q);
        let x: Vec<[f64; 3]> = frames
            .tips
            .iter()
            .zip(&self.arm.markers)
            .map(|(t, m)| t.apply(&Vec3::from(*m)).into())
            .collect();
        if !x.iter().flatten().all(|v| v.is_finite()) {
            return None;
        }
        let e = self.residual(&x, p);
        Some(Iterate {
            // Formed by `jacobian` if the trial is accepted.
            k: DMatrix::zeros(0, 0),
            f: 0.5 * e.norm_squared(),
            q,
            x,
            e,
            p: p.clone(),
        })
    }

    /// The stiffness K of an iterate, formed if it is not yet.
    fn form_stiffness(&self, it: &mut Iterate) {
        if it.k.nrows() == 0 {
            it.k = self
                .arm
                .residual_jacobian(&it.q, &unflatten(&it.p), self.loads);
        }
    }

    /// Forms the iterate's stiffness K and tells whether its equilibrium is stable: the
    /// symmetric part of K positive definite (the test of forward statics' `stable`; definiteness
    /// does not depend on the coordinates). The equilibria of given pressures are not unique —
    /// past a fold of the equilibrium surface (a module bent far by pressures near the upper
    /// bound) an unstable branch continues the stable one, and both the configuration-space
    /// steps (`p(Q)` exists for every Q) and the chord method's continuation follow it there. An
    /// arm cannot be held in an unstable equilibrium (forward statics from rest finds another,
    /// centimetres away), so such trials are rejected like failed solves.
    fn stiffen(&self, it: &mut Iterate) -> bool {
        self.form_stiffness(it);
        let symmetric = (&it.k + it.k.transpose()) * 0.5;
        symmetric.cholesky().is_some()
    }

    /// Jacobian of the residual vector with respect to p at an iterate, and `dQ/dp` there (the
    /// predictor of the next trial's equilibrium).
    fn jacobian(&self, it: &mut Iterate) -> Result<Linearisation, ControlError> {
        self.form_stiffness(it);
        let jac = self.arm.jacobians_with_stiffness(&it.q, it.k.clone(), 0)?;
        Ok(Linearisation {
            j: self.residual_jacobian(&jac.dx_dp),
            dq_dp: jac.dq_dp,
            dx_dp: jac.dx_dp,
        })
    }

    /// The Jacobian of the residual vector from `dX/dp` (the targeted modules' rows, weighted,
    /// and the regularisation's diagonal).
    fn residual_jacobian(&self, dx_dp: &DMatrix<f64>) -> DMatrix<f64> {
        let mut j = DMatrix::zeros(self.residual_len(), self.lo.len());
        for (r, (m, _, sw)) in self.targets.iter().enumerate() {
            j.rows_mut(3 * r, 3)
                .copy_from(&(dx_dp.rows(3 * m, 3) * *sw));
        }
        if self.rho > 0.0 {
            let off = 3 * self.targets.len();
            for i in 0..self.lo.len() {
                j[(off + i, i)] = self.rho;
            }
        }
        j
    }

    /// The first-order prediction `Q + (dQ/dp) (p_trial − p)` of the equilibrium at `trial` from
    /// the iterate `it`, when it lies in the model's domain: a warm start that leaves forward
    /// statics only the second-order remainder to remove (it still converges to the full
    /// tolerance, so the trial is an equilibrium exactly as from any other start).
    fn predict(
        &self,
        it: &Iterate,
        dq_dp: &DMatrix<f64>,
        trial: &DVector<f64>,
    ) -> Option<Vec<Vec3<f64>>> {
        let dq = dq_dp * (trial - &it.p);
        let q: Vec<Vec3<f64>> =
            it.q.iter()
                .enumerate()
                .map(|(n, q)| q + dq.fixed_rows::<3>(3 * n))
                .collect();
        let finite = q.iter().all(|q| q.iter().all(|v| v.is_finite()));
        (finite && self.arm.check_pose(&q).is_ok()).then_some(q)
    }

    /// The point of configuration space Q: its pressures `p(Q) = A(Q)⁻¹ b(Q)` (exact inverse
    /// statics, so Q is an equilibrium of them exactly) and its tracked points, with the stiffness
    /// left empty (computed only for an accepted iterate). `None` outside the model's domain. The
    /// pressures may lie slightly outside the bounds: see [`Problem::violation`].
    fn evaluate_q(&self, q: Vec<Vec3<f64>>) -> Option<Iterate> {
        let inv = self.arm.inverse_statics_q(&q, self.loads).ok()?;
        let x: Vec<[f64; 3]> = inv
            .modules
            .iter()
            .zip(&self.arm.markers)
            .map(|(m, marker)| {
                std::array::from_fn(|i| {
                    m.tip_world_m[i]
                        + (0..3)
                            .map(|j| m.tip_rotation[i][j] * marker[j])
                            .sum::<f64>()
                })
            })
            .collect();
        if !x.iter().flatten().all(|v| v.is_finite()) {
            return None;
        }
        let p = flatten(
            &inv.modules
                .iter()
                .map(|m| m.pressures_pa)
                .collect::<Vec<_>>(),
        );
        let e = self.residual(&x, &p);
        Some(Iterate {
            k: DMatrix::zeros(0, 0),
            f: 0.5 * e.norm_squared(),
            q,
            x,
            e,
            p,
        })
    }

    /// The largest distance \[Pa\] of a pressure outside its bounds (0 within them).
    fn violation(&self, p: &DVector<f64>) -> f64 {
        (0..p.len())
            .map(|i| (self.lo[i] - p[i]).max(p[i] - self.hi[i]).max(0.0))
            .fold(0.0, f64::max)
    }

    /// The pressure scale \[Pa\] of the bounds (their largest magnitude, at least 1 Pa).
    fn pressure_scale(&self) -> f64 {
        self.lo
            .iter()
            .chain(self.hi.iter())
            .fold(1.0, |a: f64, v| a.max(v.abs()))
    }

    /// The configuration-space phase (see the module docs): Levenberg–Marquardt steps of the same
    /// model as the pressure-space loop, taken in Q (`δQ = (dQ/dp) δp`) and evaluated by inverse
    /// statics at the trial Q, with no forward solve. The channels the step puts at a bound (or
    /// that leave the box) are returned to it by [`Problem::hold_at_bounds`], so every accepted
    /// iterate is an equilibrium whose pressures are within [`CONFIGURATION_VIOLATION`] of the
    /// box and f decreases monotonically. It returns the last accepted iterate once stationary
    /// (or when no step reduces f, or after half of `max_iterations`) with the count of iterations; the
    /// caller then solves the equilibrium of the clamped pressures and confirms optimality in
    /// pressure space.
    fn configuration_phase(
        &self,
        start: Iterate,
        options: &BoundedOptions,
    ) -> Result<(Iterate, DVector<f64>, usize), ControlError> {
        let tolerance = CONFIGURATION_VIOLATION * self.pressure_scale();
        let mut cur = start;
        let first = self.jacobian(&mut cur)?;
        let (mut jac, mut dq_dp) = (first.j, first.dq_dp);
        let mut damping = Damping::new();
        let mut curvature = Curvature::new(self.lo.len());
        let mut iterations = 0;
        // The channels the last accepted trial held at a bound, with the bound.
        let mut held_at: Vec<(usize, f64)> = Vec::new();
        // Half the iteration budget at most: the pressure-space loop keeps the rest to finish.
        while iterations < options.max_iterations / 2 {
            let g = jac.transpose() * &cur.e;
            // The channels held at a bound count as at it (p(Q) reaches a bound only to the
            // hold's tolerance), and so do those within the final tolerance of one.
            let mut clamped = self.snap(&self.clamp(&cur.p), tolerance);
            for &(i, bound) in &held_at {
                clamped[i] = bound;
            }
            let free = free_channels(self, &clamped, &g);
            let angle = stationarity(&jac, &cur.e, &g, &free);
            if self.violation(&cur.p) <= tolerance
                && (self.tracking_error(&cur.x) <= 1e-12 || angle <= options.tolerance)
            {
                break;
            }
            iterations += 1;
            let mut accepted = None;
            let mut first = true;
            while damping.lambda <= MAX_DAMPING {
                let Some((moving, reduced, step)) =
                    refined_step(self, &jac, &g, &curvature, &clamped, &free, damping.lambda)
                else {
                    damping.raise();
                    continue;
                };
                let predicted = reduced.predicted_decrease(&step);
                if first && predicted <= 1e-13 * cur.f {
                    break;
                }
                first = false;
                let mut trial = clamped.clone();
                for (c, &i) in moving.iter().enumerate() {
                    trial[i] += step[c];
                }
                let trial = self.clamp(&trial);
                if trial == clamped {
                    damping.raise();
                    continue;
                }
                let held: Vec<usize> = (0..trial.len())
                    .filter(|&i| trial[i] <= self.lo[i] || trial[i] >= self.hi[i])
                    .collect();
                // Early, long steps hold their channels only to a fraction of the step (the next
                // step returns the rest); near the optimum the steps, and so this, shrink to the
                // tolerance.
                let hold = tolerance.max(CONFIGURATION_HOLD_FRACTION * (&trial - &clamped).amax());
                let dq = &dq_dp * (&trial - &cur.p);
                if let Some(mut it) = self.hold_at_bounds(&cur.q, &dq, &dq_dp, held, hold) {
                    if it.0.f < cur.f && self.stiffen(&mut it.0) {
                        let taken = reduced.predicted_decrease_of(&(&trial - &clamped), &moving);
                        damping.accepted((cur.f - it.0.f) / taken);
                        accepted = Some(it);
                        break;
                    }
                }
                damping.rejected();
            }
            let Some((mut it, held)) = accepted else {
                break;
            };
            held_at = held;
            let Ok(next) = self.jacobian(&mut it) else {
                break;
            };
            curvature.update(&cur, &it, &jac, &next.j);
            (jac, dq_dp) = (next.j, next.dq_dp);
            cur = it;
        }
        // The pressures to solve the final equilibrium for: the held channels on their bounds.
        let mut pressures = self.snap(&self.clamp(&cur.p), tolerance);
        for &(i, bound) in &held_at {
            pressures[i] = bound;
        }
        Ok((cur, pressures, iterations))
    }

    /// Channels within `tolerance` of a bound moved onto it.
    fn snap(&self, p: &DVector<f64>, tolerance: f64) -> DVector<f64> {
        p.zip_zip_map(&self.lo, &self.hi, |p, l, h| {
            if p - l <= tolerance {
                l
            } else if h - p <= tolerance {
                h
            } else {
                p
            }
        })
    }

    /// The trial configuration `Q + δQ`, its channels `held` (and any that leave the box) then
    /// returned to their bounds by corrections `δQ = (dQ/dp)_:,a (bound_a − p_a(Q))` — the
    /// chord method on those channels alone, the free ones left where the equilibrium puts them —
    /// until within `tolerance` \[Pa\]. `None` outside the domain or when the corrections do not
    /// converge in [`CONFIGURATION_CORRECTIONS`].
    fn hold_at_bounds(
        &self,
        q0: &[Vec3<f64>],
        dq: &DVector<f64>,
        dq_dp: &DMatrix<f64>,
        mut held: Vec<usize>,
        tolerance: f64,
    ) -> Option<(Iterate, Vec<(usize, f64)>)> {
        let mut dq = dq.clone();
        for _ in 0..=CONFIGURATION_CORRECTIONS {
            if !dq.iter().all(|v| v.is_finite()) {
                return None;
            }
            let q: Vec<Vec3<f64>> = q0
                .iter()
                .enumerate()
                .map(|(n, q)| q + dq.fixed_rows::<3>(3 * n))
                .collect();
            let it = self.evaluate_q(q)?;
            for i in 0..it.p.len() {
                if (it.p[i] < self.lo[i] || it.p[i] > self.hi[i]) && !held.contains(&i) {
                    held.push(i);
                }
            }
            let clamped = self.clamp(&it.p);
            let miss = held
                .iter()
                .map(|&i| {
                    let bound =
                        if (clamped[i] - self.lo[i]).abs() <= (clamped[i] - self.hi[i]).abs() {
                            self.lo[i]
                        } else {
                            self.hi[i]
                        };
                    (i, bound, bound - it.p[i])
                })
                .collect::<Vec<_>>();
            if miss.iter().all(|(_, _, d)| d.abs() <= tolerance) {
                let bounds = miss.iter().map(|&(i, bound, _)| (i, bound)).collect();
                return Some((it, bounds));
            }
            for (i, _, d) in miss {
                dq += dq_dp.column(i) * d;
            }
        }
        None
    }

    fn tracking_error(&self, x: &[[f64; 3]]) -> f64 {
        self.targets
            .iter()
            .map(|(m, t, _)| (Vec3::from(x[*m]) - t).norm_squared())
            .sum::<f64>()
            .sqrt()
    }
}

/// The configuration-space phase holds the channels at a bound to this fraction of the pressure
/// scale: the equilibrium of the clamped pressures then moves the tracked points by
/// `(dX/dp) Δp`, far below the stationarity tolerance.
const CONFIGURATION_VIOLATION: f64 = 1e-10;
/// Corrections allowed to return a trial's channels to their bounds (each one inverse statics;
/// they contract like the chord method, fast for the small second-order remainder of a step).
const CONFIGURATION_CORRECTIONS: usize = 6;
/// A trial's channels are held at their bounds to this fraction of its pressure step (at least to
/// [`CONFIGURATION_VIOLATION`]).
const CONFIGURATION_HOLD_FRACTION: f64 = 1e-3;

/// Stationarity accepted when no step can decrease f any more: `θ ≈ √(1e-13)` (f is evaluated
/// to ~1e-13 relative), with a margin.
const FLOOR_STATIONARITY: f64 = 1e-6;

/// Channels not held at a bound: a channel at a bound is held when its gradient points out of the
/// box (`g_i > 0` at `lo`, `g_i < 0` at `hi`).
fn free_channels(problem: &Problem, p: &DVector<f64>, g: &DVector<f64>) -> Vec<usize> {
    (0..p.len())
        .filter(|&i| {
            !((p[i] <= problem.lo[i] && g[i] > 0.0) || (p[i] >= problem.hi[i] && g[i] < 0.0))
        })
        .collect()
}

/// The damped step on the free channels, with those of them at a bound that the step would push
/// out of the box held there too (and the step recomputed without them, until none is left).
///
/// A channel at a bound is free when its own gradient points into the box, but the coupled
/// Gauss–Newton step may still push it outwards; projecting such a step back onto the box
/// leaves a direction the model did not choose, and when two channels at one bound take turns
/// at this (the free set alternating between iterations) the iteration crawls. Holding them
/// gives the model's optimal step on the face of the box the iterate lies on. `None` when the
/// damped matrix is not positive definite or no channel is left to move.
fn refined_step(
    problem: &Problem,
    jac: &DMatrix<f64>,
    g: &DVector<f64>,
    curvature: &Curvature,
    p: &DVector<f64>,
    free: &[usize],
    lambda: f64,
) -> Option<(Vec<usize>, ReducedSystem, DVector<f64>)> {
    let mut moving = free.to_vec();
    loop {
        if moving.is_empty() {
            return None;
        }
        let reduced = ReducedSystem::new(jac, g, &moving, curvature);
        let step = reduced.damped_step(lambda)?;
        let outwards = |c: usize| {
            let i = moving[c];
            (p[i] <= problem.lo[i] && step[c] < 0.0) || (p[i] >= problem.hi[i] && step[c] > 0.0)
        };
        let keep: Vec<usize> = (0..moving.len())
            .filter(|&c| !outwards(c))
            .map(|c| moving[c])
            .collect();
        if keep.len() == moving.len() {
            return Some((moving, reduced, step));
        }
        moving = keep;
    }
}

/// A secant estimate `S` of the second-order part `Σ_i e_i ∇²e_i` of the Hessian of
/// `f = ½‖e‖²` that Gauss–Newton leaves out (the structured update of Dennis, Gay and Welsch used
/// by NL2SOL). For targets within reach `e → 0` and the Gauss–Newton model `JᵀJ` is the Hessian
/// at the solution; for targets out of reach the residual stays large, `Σ e_i ∇²e_i` does not
/// vanish, and Gauss–Newton converges only linearly (slowly where the arm's reach curves,
/// e.g. along a module's elongation). Each accepted step `s` gives
/// `y# = (J₊ − J)ᵀ e₊ ≈ S₊ s` from the exact Jacobians at both ends, and `S` is updated to
/// satisfy it (a symmetric rank-two update, after sizing `S` down to `|sᵀy#| / sᵀSs`). The model
/// `JᵀJ + S` is used where it is positive definite on the free channels; the steps are still
/// accepted only when f decreases, so `S` changes the speed, not what the iteration converges
/// to (the stopping test is on the exact gradient).
struct Curvature {
    s: DMatrix<f64>,
}

impl Curvature {
    fn new(n: usize) -> Self {
        Curvature {
            s: DMatrix::zeros(n, n),
        }
    }

    /// After the accepted step from `old` (Jacobian `jac_old`) to `new` (Jacobian `jac_new`).
    fn update(
        &mut self,
        old: &Iterate,
        new: &Iterate,
        jac_old: &DMatrix<f64>,
        jac_new: &DMatrix<f64>,
    ) {
        let step = &new.p - &old.p;
        let y = jac_new.transpose() * &new.e - jac_old.transpose() * &old.e;
        let y_sharp = (jac_new - jac_old).transpose() * &new.e;
        let ys = y.dot(&step);
        if !(ys > 0.0 && ys.is_finite() && y_sharp.iter().all(|v| v.is_finite())) {
            return;
        }
        let ss = step.dot(&(&self.s * &step));
        if ss != 0.0 {
            let tau = (y_sharp.dot(&step).abs() / ss.abs()).min(1.0);
            self.s *= tau;
        }
        let w = &y_sharp - &self.s * &step;
        let ws = w.dot(&step);
        self.s += (&w * y.transpose() + &y * w.transpose()) / ys
            - (&y * y.transpose()) * (ws / (ys * ys));
    }
}

/// The Gauss–Newton model of `f = ½‖e‖²` restricted to the free channels: `H = J_fᵀJ_f`, `g_f`,
/// shared by the configuration-space phase and the pressure-space iteration.
struct ReducedSystem {
    h: DMatrix<f64>,
    g: DVector<f64>,
    /// The largest diagonal entry of `H` (the scale of the damping floor).
    dmax: f64,
}

impl ReducedSystem {
    fn new(jac: &DMatrix<f64>, g: &DVector<f64>, free: &[usize], curvature: &Curvature) -> Self {
        let jf = DMatrix::from_fn(jac.nrows(), free.len(), |r, c| jac[(r, free[c])]);
        let gauss_newton = jf.transpose() * &jf;
        // The augmented model where it is convex on these channels, else Gauss–Newton.
        let augmented = &gauss_newton
            + DMatrix::from_fn(free.len(), free.len(), |r, c| {
                curvature.s[(free[r], free[c])]
            });
        let h = if augmented.clone().cholesky().is_some() {
            augmented
        } else {
            gauss_newton
        };
        let g = DVector::from_fn(free.len(), |c, _| g[free[c]]);
        let dmax = (0..free.len()).map(|c| h[(c, c)]).fold(0.0, f64::max);
        ReducedSystem { h, g, dmax }
    }

    /// The Levenberg–Marquardt step at damping `lambda` (Marquardt's diagonal scaling, floored so
    /// that a channel that moves nothing still gets a finite step); `None` when the damped matrix
    /// is not positive definite (the caller raises `lambda`).
    fn damped_step(&self, lambda: f64) -> Option<DVector<f64>> {
        let mut m = self.h.clone();
        for c in 0..m.nrows() {
            m[(c, c)] += lambda * self.h[(c, c)].max(1e-12 * self.dmax) + 1e-15 * self.dmax;
        }
        m.cholesky().map(|c| c.solve(&(-&self.g)))
    }

    /// The decrease of `f` the quadratic model predicts for `step`.
    fn predicted_decrease(&self, step: &DVector<f64>) -> f64 {
        -(self.g.dot(step) + 0.5 * (step.transpose() * &self.h * step)[0])
    }

    /// [`predicted_decrease`](Self::predicted_decrease) of the step `full` over all channels
    /// (the step taken, after the projection onto the box), restricted to the free ones.
    fn predicted_decrease_of(&self, full: &DVector<f64>, free: &[usize]) -> f64 {
        self.predicted_decrease(&DVector::from_fn(free.len(), |c, _| full[free[c]]))
    }
}

/// The largest gradient angle over the free channels, `|g_i| / (‖J_:,i‖ ‖e‖)` (0 for channels that
/// move nothing).
fn stationarity(j: &DMatrix<f64>, e: &DVector<f64>, g: &DVector<f64>, free: &[usize]) -> f64 {
    let enorm = e.norm();
    free.iter()
        .map(|&i| {
            let scale = j.column(i).norm() * enorm;
            if scale > 0.0 {
                g[i].abs() / scale
            } else {
                0.0
            }
        })
        .fold(0.0, f64::max)
}

impl Arm {
    /// Bounded inverse statics (see the [module docs](self)): the channel pressures within each
    /// module's `[min_pressure, max_pressure]` whose equilibrium under gravity, tip bodies and
    /// `loads` brings the tracked points of the targeted modules closest to their targets.
    ///
    /// # Errors
    /// Bad input only ([`ControlError`]): no target, a target module outside the robot or given
    /// twice, a weight ≤ 0, non-finite numbers, bounds with min > max, bad options. Unreachable
    /// targets are answered with the nearest reachable point.
    pub fn bounded_inverse_statics(
        &self,
        targets: &[BoundedTarget],
        loads: &Loads,
        options: &BoundedOptions,
    ) -> Result<BoundedSolution, ControlError> {
        self.bounded_from(targets, loads, options, None)
            .map(|(sol, _)| sol)
    }

    /// [`bounded_inverse_statics`](Self::bounded_inverse_statics), starting (when the exact
    /// inverse is not the answer) from a path's previous step `previous` — its equilibrium is
    /// within the bounds of this step (they are the description's, or the step limit's window
    /// around it) and its stiffness and `dX/dp` do not depend on the targets, so it is an
    /// evaluated iterate at once — and returning this step's state for the next.
    fn bounded_from(
        &self,
        targets: &[BoundedTarget],
        loads: &Loads,
        options: &BoundedOptions,
        previous: Option<&PathState>,
    ) -> Result<(BoundedSolution, Option<PathState>), ControlError> {
        let problem = Problem::new(self, targets, loads, options)?;
        let nmod = self.module_count();
        let slack = |i: usize| FEASIBILITY_SLACK * problem.lo[i].abs().max(problem.hi[i].abs());
        // Fast path: every module targeted and the exact inverse within the bounds.
        let mut exact_start = None;
        if problem.targets.len() == nmod {
            let points: Vec<[f64; 3]> = problem
                .targets
                .iter()
                .map(|(_, t, _)| [t[0], t[1], t[2]])
                .collect();
            if let Ok(inv) = self.inverse_statics(&points, loads) {
                let p = flatten(
                    &inv.modules
                        .iter()
                        .map(|m| m.pressures_pa)
                        .collect::<Vec<_>>(),
                );
                let inside = (0..p.len())
                    .all(|i| p[i] >= problem.lo[i] - slack(i) && p[i] <= problem.hi[i] + slack(i));
                let q: Vec<Vec3<f64>> = inv.modules.iter().map(|m| Vec3::from(m.q)).collect();
                if inside {
                    // Rounding slack aside the exact inverse is feasible: clamp it into the box so
                    // that no pressure leaves the bounds at all.
                    let p = problem.clamp(&p);
                    return Ok((self.exact_solution(&problem, p, &q), None));
                }
                exact_start = Some((problem.clamp(&p), q));
            }
        }
        // The start: the clamped exact inverse, else the warm start, else the reference.
        let warm_q: Option<Vec<Vec3<f64>>> = options
            .start_q
            .as_ref()
            .map(|s| s.iter().map(|q| Vec3::from(*q)).collect());
        let mut candidates: Vec<StartPoint> = Vec::new();
        if let Some((p, q)) = exact_start {
            // The exact inverse's configuration is an equilibrium of the unclamped pressures:
            // near the clamped one's when no warm start is given.
            candidates.push((p, warm_q.clone().or(Some(q))));
        }
        if let Some(s) = &options.start_pa {
            candidates.push((problem.clamp(&flatten(s)), warm_q.clone()));
        }
        candidates.push((problem.clamp(&problem.reference), None));
        candidates.push((problem.lo.clone(), None));
        let mut current = None;
        let mut linearisation = None;
        if let Some(state) = previous.filter(|s| {
            (0..s.it.p.len()).all(|i| s.it.p[i] >= problem.lo[i] && s.it.p[i] <= problem.hi[i])
        }) {
            let e = problem.residual(&state.it.x, &state.it.p);
            current = Some(Iterate {
                f: 0.5 * e.norm_squared(),
                e,
                ..state.it.clone()
            });
            linearisation = Some(Linearisation {
                j: problem.residual_jacobian(&state.dx_dp),
                dq_dp: state.dq_dp.clone(),
                dx_dp: state.dx_dp.clone(),
            });
            candidates.clear();
        }
        for (p, q) in candidates {
            // From a warm start (a path's previous step, near the equilibrium) the chord method
            // with the stiffness there is cheaper than Newton; Newton is the fallback. (From the
            // exact inverse's configuration, far from the clamped pressures' equilibrium, the
            // chord method contracts too slowly to pay.)
            let chord = q
                .as_ref()
                .filter(|_| options.start_q.is_some())
                .and_then(|q| {
                    let lu = problem.arm.residual_jacobian(q, &unflatten(&p), loads).lu();
                    problem.evaluate_chord(&p, q.clone(), &lu)
                });
            if let Some(mut it) = chord
                .or_else(|| problem.evaluate(p.clone(), q.as_deref()))
                .or_else(|| problem.evaluate(p, None))
            {
                if problem.stiffen(&mut it) {
                    current = Some(it);
                    break;
                }
            }
        }
        let Some(mut cur) = current else {
            let none = BoundedSolution {
                pressures_pa: unflatten(&problem.lo),
                q: vec![[f64::NAN; 3]; nmod],
                tracked_world_m: vec![[f64::NAN; 3]; nmod],
                residual_m: vec![None; nmod],
                active: vec![[ActiveBound::Lower; CHANNELS]; nmod],
                lower_pa: unflatten(&problem.lo),
                upper_pa: unflatten(&problem.hi),
                gradient: vec![[f64::NAN; CHANNELS]; nmod],
                objective_m2: f64::NAN,
                stationarity: f64::NAN,
                converged: false,
                termination: BoundedTermination::NoEquilibrium,
                iterations: 0,
            };
            return Ok((none, None));
        };
        let mut damping = Damping::new();
        let mut curvature = Curvature::new(problem.lo.len());
        let mut iterations = 0;
        let Linearisation {
            j: mut jac,
            mut dq_dp,
            mut dx_dp,
        } = match linearisation {
            Some(l) => l,
            None => problem.jacobian(&mut cur)?,
        };
        let mut lu = cur.k.clone().lu();
        // The configuration-space phase, then the equilibrium of its clamped pressures (a chord
        // solve from its Q, where the residual is already tiny) for the pressure-space loop to
        // confirm or finish.
        // With a warm-start configuration (a path's step) the pressure-space loop alone is the
        // faster: its trials start next to their equilibria and take a chord iteration or two,
        // while the phase adds its final equilibrium solve and Jacobian.
        if options.configuration_space && options.start_q.is_none() {
            let start_f = cur.f;
            let (q_it, p, q_iterations) = problem.configuration_phase(cur.clone(), options)?;
            if q_iterations > 0 && q_it.f < start_f {
                let q_lu = q_it.k.clone().lu();
                let solved = problem
                    .evaluate_chord(&p, q_it.q.clone(), &q_lu)
                    .or_else(|| problem.evaluate(p, Some(&q_it.q)));
                if let Some(mut it) = solved {
                    if it.f < cur.f && problem.stiffen(&mut it) {
                        cur = it;
                        Linearisation {
                            j: jac,
                            dq_dp,
                            dx_dp,
                        } = problem.jacobian(&mut cur)?;
                        lu = cur.k.clone().lu();
                        iterations = q_iterations;
                    }
                }
            }
        }
        let termination = loop {
            let g = jac.transpose() * &cur.e;
            let free = free_channels(&problem, &cur.p, &g);
            if problem.tracking_error(&cur.x) <= 1e-12 {
                break BoundedTermination::Reached;
            }
            if stationarity(&jac, &cur.e, &g, &free) <= options.tolerance {
                break BoundedTermination::Stationary;
            }
            if iterations >= options.max_iterations {
                break BoundedTermination::MaxIterations;
            }
            iterations += 1;
            let mut accepted = None;
            let mut first = true;
            while damping.lambda <= MAX_DAMPING {
                let Some((moving, reduced, step)) = refined_step(
                    &problem,
                    &jac,
                    &g,
                    &curvature,
                    &cur.p,
                    &free,
                    damping.lambda,
                ) else {
                    damping.raise();
                    continue;
                };
                // The decrease the quadratic model predicts: below the rounding of f (the
                // equilibria are solved to ~1e-13 relative) no trial can show it.
                let predicted = reduced.predicted_decrease(&step);
                if first && predicted <= 1e-13 * cur.f {
                    break;
                }
                first = false;
                let mut trial = cur.p.clone();
                for (c, &i) in moving.iter().enumerate() {
                    trial[i] += step[c];
                }
                let trial = problem.clamp(&trial);
                if trial == cur.p {
                    damping.raise();
                    continue;
                }
                let evaluated = match problem.predict(&cur, &dq_dp, &trial) {
                    Some(start) => problem
                        .evaluate_chord(&trial, start.clone(), &lu)
                        .or_else(|| problem.evaluate(trial.clone(), Some(&start)))
                        .or_else(|| problem.evaluate(trial, Some(&cur.q))),
                    None => problem.evaluate(trial, Some(&cur.q)),
                };
                if let Some(mut it) = evaluated {
                    if it.f < cur.f && problem.stiffen(&mut it) {
                        let taken = reduced.predicted_decrease_of(&(&it.p - &cur.p), &moving);
                        damping.accepted((cur.f - it.f) / taken);
                        accepted = Some(it);
                        break;
                    }
                }
                // A rejected step at a point already stationary to the precision of the
                // equilibrium solves: more damping cannot show a decrease either.
                if stationarity(&jac, &cur.e, &g, &free) <= FLOOR_STATIONARITY {
                    break;
                }
                // Damping far below the diagonal leaves the step almost the Gauss–Newton one: a
                // rejected step is retried with a damping that changes it visibly.
                damping.rejected();
            }
            match accepted {
                Some(it) => {
                    let mut it = it;
                    let next = problem.jacobian(&mut it)?;
                    curvature.update(&cur, &it, &jac, &next.j);
                    cur = it;
                    Linearisation {
                        j: jac,
                        dq_dp,
                        dx_dp,
                    } = next;
                    lu = cur.k.clone().lu();
                }
                // No visible decrease: stationary to the precision of the equilibrium solves
                // (a gradient angle θ allows a decrease of only ~θ² f), or stuck.
                None if stationarity(&jac, &cur.e, &g, &free) <= FLOOR_STATIONARITY => {
                    break BoundedTermination::Stationary
                }
                None => break BoundedTermination::NoDecrease,
            }
        };
        let g = jac.transpose() * &cur.e;
        let free = free_channels(&problem, &cur.p, &g);
        let angle = stationarity(&jac, &cur.e, &g, &free);
        let state = PathState {
            it: cur.clone(),
            dq_dp,
            dx_dp,
        };
        Ok((
            self.finish(&problem, cur, &g, angle, termination, iterations),
            Some(state),
        ))
    }

    fn exact_solution(
        &self,
        problem: &Problem,
        p: DVector<f64>,
        q: &[Vec3<f64>],
    ) -> BoundedSolution {
        let frames = ArmFrames::new(&self.robot, q);
        let x: Vec<[f64; 3]> = frames
            .tips
            .iter()
            .zip(&self.markers)
            .map(|(t, m)| t.apply(&Vec3::from(*m)).into())
            .collect();
        let e = problem.residual(&x, &p);
        let it = Iterate {
            k: DMatrix::zeros(0, 0),
            f: 0.5 * e.norm_squared(),
            q: q.to_vec(),
            x,
            e,
            p,
        };
        let g = DVector::zeros(problem.lo.len());
        self.finish(problem, it, &g, 0.0, BoundedTermination::Exact, 0)
    }

    fn finish(
        &self,
        problem: &Problem,
        it: Iterate,
        g: &DVector<f64>,
        stationarity: f64,
        termination: BoundedTermination,
        iterations: usize,
    ) -> BoundedSolution {
        let nmod = self.module_count();
        let mut residual_m = vec![None; nmod];
        for (m, t, _) in &problem.targets {
            residual_m[*m] = Some((Vec3::from(it.x[*m]) - t).norm());
        }
        let active = (0..nmod)
            .map(|n| {
                std::array::from_fn(|k| {
                    let i = CHANNELS * n + k;
                    let s = FEASIBILITY_SLACK * problem.lo[i].abs().max(problem.hi[i].abs());
                    if it.p[i] <= problem.lo[i] + s {
                        ActiveBound::Lower
                    } else if it.p[i] >= problem.hi[i] - s {
                        ActiveBound::Upper
                    } else {
                        ActiveBound::Free
                    }
                })
            })
            .collect();
        BoundedSolution {
            pressures_pa: unflatten(&it.p),
            q: it.q.iter().map(|q| [q[0], q[1], q[2]]).collect(),
            tracked_world_m: it.x,
            residual_m,
            active,
            lower_pa: unflatten(&problem.lo),
            upper_pa: unflatten(&problem.hi),
            gradient: unflatten(g),
            objective_m2: it.f,
            stationarity,
            converged: matches!(
                termination,
                BoundedTermination::Exact
                    | BoundedTermination::Reached
                    | BoundedTermination::Stationary
            ),
            termination,
            iterations,
        }
    }
}

impl Arm {
    /// Bounded inverse statics along a path: `path[s]` holds the targets of step s. Each step is
    /// warm-started from the previous step's pressures and equilibrium, so the solution follows
    /// one branch continuously (a local method started at the previous optimum stays in its
    /// basin); with `options.max_step_pa` no channel changes by more than that between steps (the
    /// first step is limited from `options.start_pa` when given, else free). With a
    /// regularisation weight the reference is the previous step's pressures.
    ///
    /// # Errors
    /// As [`bounded_inverse_statics`](Self::bounded_inverse_statics), for the first bad step.
    pub fn track_path(
        &self,
        path: &[Vec<BoundedTarget>],
        loads: &Loads,
        options: &BoundedOptions,
    ) -> Result<Vec<BoundedSolution>, ControlError> {
        let mut out: Vec<BoundedSolution> = Vec::with_capacity(path.len());
        let mut step_options = options.clone();
        let limit = options.max_step_pa;
        if options.start_pa.is_none() {
            step_options.max_step_pa = None;
        }
        let mut state: Option<PathState> = None;
        for targets in path {
            if let Some(prev) = out.last() {
                if prev.termination != BoundedTermination::NoEquilibrium {
                    step_options.start_pa = Some(prev.pressures_pa.clone());
                    step_options.start_q = Some(prev.q.clone());
                    step_options.max_step_pa = limit;
                    if options.regularization_m_per_pa > 0.0 {
                        step_options.reference_pa = Some(prev.pressures_pa.clone());
                    }
                }
            }
            let (sol, next) = self.bounded_from(targets, loads, &step_options, state.as_ref())?;
            state = next;
            out.push(sol);
        }
        Ok(out)
    }
}

/// `|p_bounded − p_measured|` per module and channel \[kPa\] of one measured pose: the bounded
/// inverse of the measured tracked points (all modules, weight 1) against the measured pressures
/// \[Pa\]; `None` when it fails or does not converge (validation reports it next to the exact
/// inverse's error).
pub fn pressure_errors_kpa(
    arm: &Arm,
    points_world_m: &[[f64; 3]],
    measured_pa: &[[f64; CHANNELS]],
    loads: &Loads,
) -> Option<Vec<[f64; CHANNELS]>> {
    let targets: Vec<BoundedTarget> = points_world_m
        .iter()
        .enumerate()
        .map(|(n, x)| BoundedTarget::new(n, *x))
        .collect();
    let sol = arm
        .bounded_inverse_statics(&targets, loads, &BoundedOptions::default())
        .ok()?;
    sol.converged.then(|| {
        sol.pressures_pa
            .iter()
            .zip(measured_pa)
            .map(|(p, m)| std::array::from_fn(|k| (p[k] - m[k]).abs() / 1e3))
            .collect()
    })
}
