//! Bounded inverse statics and the Jacobians of an equilibrium (MODEL.md §6): the exact inverse
//! where it is feasible, bounds, equilibrium and first-order optimality (KKT, with gradients by
//! central differences of forward statics) where it is not, a brute-force grid search, nearest
//! points for far targets, bad input, and the implicit Jacobians against central differences.
//!
//! Tolerances are stated where they are used. Positions are in m, pressures in Pa.

use nalgebra::{DMatrix, DVector};
use softarm::loads::{Loads, PointForce};
use softarm::math::Vec3;
use softarm::statics::{
    ActiveBound, Arm, BoundedOptions, BoundedSolution, BoundedTarget, BoundedTermination,
    ControlError, ForwardOptions, StaticsError,
};
use softarm::{builtin_toml, ModuleIndex, Robot};

const CLOSED_2: &str = include_str!("robots/closed-triad-2.toml");

/// A closed-section triad arm of `n` modules (the modules of `closed-triad-2`, a third added).
fn closed_arm(n: usize) -> Arm {
    let mut text =
        String::from("name = \"closed\"\ngravity_m_s2 = [0.0, -9.81, 0.0]\nsection = \"closed\"\n");
    let mods = [
        (
            20.0,
            6.0,
            -31.2,
            "[[module.tip_body]]\nmass_g = 3.0\noffset_mm = [0.0, 4.0, 0.0]\n",
        ),
        (25.0, 5.0, 2.4, "tracked_point_mm = [0.0, 5.0, 0.0]\n"),
        (22.0, 4.0, 15.0, ""),
    ];
    for (l, mass, twist, extra) in &mods[..n] {
        text += &format!(
            "\n[[module]]\nlength_mm = {l:?}\nouter_radius_mm = 14.1\npassage_radius_mm = 2.5\n\
             youngs_modulus_kpa = 40.0\nmass_g = {mass:?}\ntwist_deg = {twist:?}\n"
        );
        if extra.starts_with("tracked") {
            text += extra;
        }
        text += "[module.chamber_triad]\naxis_radius_mm = 8.0\ninner_radius_mm = 2.0\n\
                 outer_radius_mm = 3.0\nbraid_angle_deg = 85.0\n";
        if extra.starts_with("[[") {
            text += extra;
        }
    }
    arm_from(&text)
}

fn arm_from(text: &str) -> Arm {
    Arm::from_description(Robot::from_toml_str(text, "test robot").unwrap()).unwrap()
}

/// Deterministic uniform numbers in [0, 1) (an LCG: the tests need no random crate).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn forward(arm: &Arm, p: &[[f64; 3]], loads: &Loads) -> softarm::statics::ForwardSolution {
    forward_from(arm, p, loads, None)
}

/// Forward statics from `start` (the straight pose when `None`), converged.
fn forward_from(
    arm: &Arm,
    p: &[[f64; 3]],
    loads: &Loads,
    start: Option<&[[f64; 3]]>,
) -> softarm::statics::ForwardSolution {
    let options = ForwardOptions {
        start: start.map(|s| s.to_vec()),
        ..ForwardOptions::default()
    };
    let sol = arm.forward_statics(p, loads, &options).unwrap();
    assert!(sol.converged, "{}", sol.termination);
    sol
}

fn all_targets(points: &[[f64; 3]]) -> Vec<BoundedTarget> {
    points
        .iter()
        .enumerate()
        .map(|(n, x)| BoundedTarget::new(n, *x))
        .collect()
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The objective `½ Σ w ‖X − T‖²` of pressures p, by a forward solve from `start` (cold when
/// `None`).
fn objective(
    arm: &Arm,
    targets: &[BoundedTarget],
    p: &[[f64; 3]],
    loads: &Loads,
    start: Option<&[[f64; 3]]>,
) -> f64 {
    let x = forward_from(arm, p, loads, start).tracked_world_m;
    targets
        .iter()
        .map(|t| 0.5 * t.weight * dist(x[t.module], t.point_world_m).powi(2))
        .sum()
}

/// Central differences (step 1 Pa) of the objective and of the weighted tracked points, by
/// forward solves from `start` (cold when `None`).
fn fd_gradient_and_jacobian(
    arm: &Arm,
    targets: &[BoundedTarget],
    p: &[[f64; 3]],
    loads: &Loads,
    start: Option<&[[f64; 3]]>,
) -> (DVector<f64>, DMatrix<f64>) {
    let dim = 3 * p.len();
    let h = 1.0;
    let mut g = DVector::zeros(dim);
    let mut j = DMatrix::zeros(3 * targets.len(), dim);
    for i in 0..dim {
        let mut plus = p.to_vec();
        let mut minus = p.to_vec();
        plus[i / 3][i % 3] += h;
        minus[i / 3][i % 3] -= h;
        g[i] = (objective(arm, targets, &plus, loads, start)
            - objective(arm, targets, &minus, loads, start))
            / (2.0 * h);
        let xp = forward_from(arm, &plus, loads, start).tracked_world_m;
        let xm = forward_from(arm, &minus, loads, start).tracked_world_m;
        for (r, t) in targets.iter().enumerate() {
            for c in 0..3 {
                j[(3 * r + c, i)] =
                    t.weight.sqrt() * (xp[t.module][c] - xm[t.module][c]) / (2.0 * h);
            }
        }
    }
    (g, j)
}

/// Checks a bounded solution that is not the exact inverse: bounds, equilibrium, KKT.
fn check_optimum(
    arm: &Arm,
    targets: &[BoundedTarget],
    sol: &BoundedSolution,
    loads: &Loads,
) -> usize {
    check_optimum_on(arm, targets, sol, loads, None)
}

/// [`check_optimum`] on the branch of equilibria that forward statics finds from `start` (the
/// straight pose when `None`; the solution's own q where the pressures have more than one stable
/// equilibrium): the equilibrium check and the central differences solve from there. The
/// solution's equilibrium must be stable (the stiffness's symmetric part positive definite).
fn check_optimum_on(
    arm: &Arm,
    targets: &[BoundedTarget],
    sol: &BoundedSolution,
    loads: &Loads,
    start: Option<&[[f64; 3]]>,
) -> usize {
    assert!(
        sol.converged,
        "{} (stationarity {:e}, {} iterations)",
        sol.termination, sol.stationarity, sol.iterations
    );
    // No pressure leaves the bounds (exactly: the iterates are projected).
    for (n, m) in arm.robot().modules().iter().enumerate() {
        for k in 0..3 {
            let p = sol.pressures_pa[n][k];
            assert!(
                p >= m.min_pressure_pa() && p <= m.max_pressure_pa(),
                "module {n} channel {k}: {p} Pa"
            );
        }
    }
    // An equilibrium: forward statics from the pressures gives the same points to 1e-9 m (from
    // the straight pose unless a start is given)...
    let cold = forward_from(arm, &sol.pressures_pa, loads, start);
    for n in 0..arm.module_count() {
        let d = dist(cold.tracked_world_m[n], sol.tracked_world_m[n]);
        assert!(d <= 1e-9, "module {n}: {d:e} m from the forward solution");
    }
    for t in targets {
        let r = sol.residual_m[t.module].unwrap();
        assert!((r - dist(sol.tracked_world_m[t.module], t.point_world_m)).abs() <= 1e-15);
    }
    // KKT by central differences: the projected gradient vanishes, active bounds push outwards.
    // ... and a stable one.
    let q: Vec<Vec3<f64>> = sol.q.iter().map(|q| Vec3::from(*q)).collect();
    let k = arm.residual_jacobian(&q, &sol.pressures_pa, loads);
    let lowest = arm.min_stiffness_eigenvalue(&k);
    assert!(
        lowest > 0.0,
        "unstable: lowest stiffness eigenvalue {lowest:e}"
    );
    let (g, j) = fd_gradient_and_jacobian(arm, targets, &sol.pressures_pa, loads, start);
    let e = (2.0 * sol.objective_m2).sqrt();
    let mut active = 0;
    for i in 0..g.len() {
        // The scale of a component: |J_i| |e| (the gradient is J_iᵀ e); the central differences
        // are good to ~1e-7 of it.
        let scale = j.column(i).norm() * e;
        let (n, k) = (i / 3, i % 3);
        // The library's exact gradient equals the differences.
        assert!(
            (sol.gradient[n][k] - g[i]).abs() <= 1e-5 * scale + 1e-18,
            "gradient {i}: {} vs {}",
            sol.gradient[n][k],
            g[i]
        );
        match sol.active[n][k] {
            ActiveBound::Free => assert!(
                g[i].abs() <= 1e-5 * scale + 1e-18,
                "free channel {i}: gradient {:e} (scale {scale:e})",
                g[i]
            ),
            ActiveBound::Lower => {
                active += 1;
                assert!(g[i] >= -1e-5 * scale, "lower bound {i}: {:e}", g[i]);
            }
            ActiveBound::Upper => {
                active += 1;
                assert!(g[i] <= 1e-5 * scale, "upper bound {i}: {:e}", g[i]);
            }
        }
    }
    active
}

// ------------------------------------------------------------------------------ feasible targets

#[test]
fn feasible_targets_give_the_exact_inverse_1_2_3_modules() {
    let mut rng = Lcg(7);
    for n in 1..=3 {
        let arm = closed_arm(n);
        for _ in 0..4 {
            let p: Vec<[f64; 3]> = (0..n)
                .map(|_| [0; 3].map(|_| 2e3 + 25e3 * rng.next()))
                .collect();
            let fwd = forward(&arm, &p, &Loads::none());
            let inv = arm
                .inverse_statics(&fwd.tracked_world_m, &Loads::none())
                .unwrap();
            assert!(inv.feasible());
            let sol = arm
                .bounded_inverse_statics(
                    &all_targets(&fwd.tracked_world_m),
                    &Loads::none(),
                    &BoundedOptions::default(),
                )
                .unwrap();
            assert_eq!(sol.termination, BoundedTermination::Exact);
            assert!(sol.converged);
            for (m, e) in sol.pressures_pa.iter().zip(&inv.modules) {
                for k in 0..3 {
                    // The exact inverse to 1e-9 of the pressure range (0.1 mPa).
                    assert!((m[k] - e.pressures_pa[k]).abs() <= 1e-9 * 100e3);
                    // And the pressures that made the pose, to 1e-6 of the range.
                    assert!(sol.active.iter().flatten().all(|a| *a == ActiveBound::Free));
                }
            }
            for (a, b) in sol.pressures_pa.iter().zip(&p) {
                for k in 0..3 {
                    assert!((a[k] - b[k]).abs() <= 1e-6 * 100e3, "{a:?} vs {b:?}");
                }
            }
            for r in &sol.residual_m {
                assert!(r.unwrap() <= 1e-12);
            }
        }
    }
}

// ---------------------------------------------------------------------------- infeasible targets

#[test]
fn infeasible_targets_give_a_bounded_equilibrium_at_a_kkt_point_1_2_3_modules() {
    let mut rng = Lcg(11);
    let mut total_active = 0;
    for n in 1..=3 {
        let arm = closed_arm(n);
        for case in 0..2 {
            // Poses that need a negative pressure on one channel per module, or one above the limit.
            let p: Vec<[f64; 3]> = (0..n)
                .map(|m| {
                    let mut p = [0; 3].map(|_| 3e3 + 15e3 * rng.next());
                    p[(m + case) % 3] = if case == 0 { -8e3 } else { 115e3 };
                    p
                })
                .collect();
            let loads = Loads::none();
            let fwd = forward(&arm, &p, &loads);
            let targets = all_targets(&fwd.tracked_world_m);
            let inv = arm.inverse_statics(&fwd.tracked_world_m, &loads).unwrap();
            assert!(!inv.feasible());
            let sol = arm
                .bounded_inverse_statics(&targets, &loads, &BoundedOptions::default())
                .unwrap();
            assert_eq!(sol.termination, BoundedTermination::Stationary);
            total_active += check_optimum(&arm, &targets, &sol, &loads);
            assert!(sol.residual_m.iter().any(|r| r.unwrap() > 1e-6));
        }
    }
    assert!(total_active >= 6, "{total_active} active bounds");
}

#[test]
fn a_subset_of_modules_with_weights_and_regularisation() {
    let arm = closed_arm(2);
    let loads = Loads::none();
    let fwd = forward(&arm, &[[5e3, 12e3, 2e3], [9e3, 1e3, 14e3]], &loads);
    // The tip alone (3 coordinates, 6 channels): reachable, so the error goes to zero.
    let tip = [BoundedTarget {
        module: 1,
        point_world_m: fwd.tracked_world_m[1],
        weight: 2.5,
    }];
    let sol = arm
        .bounded_inverse_statics(&tip, &loads, &BoundedOptions::default())
        .unwrap();
    assert_eq!(sol.termination, BoundedTermination::Reached);
    assert!(sol.residual_m[1].unwrap() <= 1e-12);
    assert!(sol.residual_m[0].is_none());
    let cold = forward(&arm, &sol.pressures_pa, &loads);
    assert!(dist(cold.tracked_world_m[1], fwd.tracked_world_m[1]) <= 1e-9);
    // With regularisation towards a reference the problem is a KKT point of the regularised
    // objective: the pressures move towards the reference, the tip stays within 0.1 mm.
    let reference = vec![[6e3; 3]; 2];
    let options = BoundedOptions {
        regularization_m_per_pa: 1e-9,
        reference_pa: Some(reference.clone()),
        ..BoundedOptions::default()
    };
    let reg = arm.bounded_inverse_statics(&tip, &loads, &options).unwrap();
    assert!(reg.converged, "{}", reg.termination);
    assert!(reg.residual_m[1].unwrap() <= 1e-4);
    let spread = |s: &BoundedSolution| -> f64 {
        s.pressures_pa
            .iter()
            .flatten()
            .zip(reference.iter().flatten())
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
    };
    assert!(spread(&reg) <= spread(&sol) + 1e-6);
    // Weights: an unreachable pair of targets; raising module 2's weight lowers its residual.
    let far = [
        BoundedTarget::new(0, [0.0, 0.06, 0.0]),
        BoundedTarget::new(1, [0.03, 0.03, 0.0]),
    ];
    let even = arm
        .bounded_inverse_statics(&far, &loads, &BoundedOptions::default())
        .unwrap();
    let mut heavy = far;
    heavy[1].weight = 50.0;
    let tipped = arm
        .bounded_inverse_statics(&heavy, &loads, &BoundedOptions::default())
        .unwrap();
    check_optimum(&arm, &far, &even, &loads);
    check_optimum(&arm, &heavy, &tipped, &loads);
    assert!(tipped.residual_m[1].unwrap() < even.residual_m[1].unwrap() - 1e-5);
}

#[test]
fn single_module_grid_search_does_no_better() {
    let arm = closed_arm(1);
    let loads = Loads::none();
    let pmax = arm.robot().modules()[0].max_pressure_pa();
    let steps = 12;
    // Grid of the pressure box, solved in a snake order with warm starts.
    let mut grid = Vec::new();
    let mut start: Option<Vec<[f64; 3]>> = None;
    for a in 0..=steps {
        for b in 0..=steps {
            let b = if a % 2 == 0 { b } else { steps - b };
            for c in 0..=steps {
                let c = if (a * (steps + 1) + b) % 2 == 0 {
                    c
                } else {
                    steps - c
                };
                let p = [a, b, c].map(|i| pmax * i as f64 / steps as f64);
                let options = ForwardOptions {
                    start: start.clone(),
                    ..ForwardOptions::default()
                };
                let sol = arm.forward_statics(&[p], &loads, &options).unwrap();
                assert!(sol.converged);
                start = Some(sol.q.clone());
                grid.push((p, sol.tracked_world_m[0]));
            }
        }
    }
    for target in [
        [0.02, 0.03, 0.01],
        [-0.015, 0.005, -0.02],
        [0.0, 0.08, 0.0],
        [0.004, 0.021, 0.0],
    ] {
        let targets = [BoundedTarget::new(0, target)];
        let sol = arm
            .bounded_inverse_statics(&targets, &loads, &BoundedOptions::default())
            .unwrap();
        if sol.termination != BoundedTermination::Exact {
            check_optimum(&arm, &targets, &sol, &loads);
        }
        let best = grid
            .iter()
            .map(|(_, x)| dist(*x, target))
            .fold(f64::INFINITY, f64::min);
        let r = sol.residual_m[0].unwrap();
        // No grid point is closer (1e-12 m: rounding of the two distances).
        assert!(r <= best + 1e-12, "bounded {r:e} m, grid {best:e} m");
    }
}

#[test]
fn far_targets_are_answered_with_the_nearest_reachable_point() {
    for arm in [
        closed_arm(2),
        arm_from(builtin_toml("stiff-flop-module").unwrap()),
    ] {
        let loads = Loads::none();
        let n = arm.module_count();
        // 1 m away, beyond any pose (the kinematic inverse itself fails).
        let target = [1.0, 0.3, -0.5];
        let targets = [BoundedTarget::new(n - 1, target)];
        let sol = arm
            .bounded_inverse_statics(&targets, &loads, &BoundedOptions::default())
            .unwrap();
        check_optimum(&arm, &targets, &sol, &loads);
        let r = sol.residual_m[n - 1].unwrap();
        assert!(r > 0.9 && r < 1.3, "{r}");
        // Nearer than the corners of the pressure box.
        let pmax = arm.robot().modules()[0].max_pressure_pa();
        for corner in 0..8 {
            let p = [0, 1, 2].map(|k| if corner >> k & 1 == 1 { pmax } else { 0.0 });
            let x = forward(&arm, &vec![p; n], &loads).tracked_world_m[n - 1];
            assert!(r <= dist(x, target) + 1e-12);
        }
        // Every module targeted, also far: the same holds.
        let all: Vec<BoundedTarget> = (0..n)
            .map(|m| BoundedTarget::new(m, [0.3, -0.2 + 0.1 * m as f64, 0.4]))
            .collect();
        let sol = arm
            .bounded_inverse_statics(&all, &loads, &BoundedOptions::default())
            .unwrap();
        check_optimum(&arm, &all, &sol, &loads);
    }
}

/// Targets partly or wholly out of reach on the built-in robots, among them the pose
/// `[[0, 21, 0], [80, 10, 0]]` mm of `stiff-flop-2016` and others that used to end at the
/// iteration limit (the Gauss–Newton model zigzagging across the minimum, two channels at one
/// bound taking turns, slow progress along a module's elongation): every one converges to a KKT
/// point (bounds, an equilibrium to 1e-9 m, the gradient by central differences) inside the
/// iteration limit, and is no farther from the targets than any sample of the workspace (400
/// points of the pressure box, its corners and a Halton sequence, `Arm::workspace`; on
/// `stiff-flop-2016` most of them lie outside the model's domain).
#[test]
fn far_and_partly_unreachable_targets_on_the_built_ins_converge() {
    let loads = Loads::none();
    let mm = |p: [f64; 3]| p.map(|v| v * 1e-3);
    let two: Vec<[[f64; 3]; 2]> = vec![
        [[0.0, 21.0, 0.0], [80.0, 10.0, 0.0]],
        [[-18.0, 21.0, 18.0], [90.0, 20.0, -60.0]],
        [[10.0, 30.0, 0.0], [40.0, 60.0, 20.0]],
        [[-5.0, 25.0, 5.0], [-30.0, 50.0, -30.0]],
        [[30.0, 0.0, 0.0], [-60.0, 0.0, 30.0]],
    ];
    let one: Vec<[f64; 3]> = vec![
        [7.5, 20.0, 0.0],
        [-22.5, 70.0, 15.0],
        [22.5, 120.0, -15.0],
        [15.0, 0.0, 30.0],
        [0.0, 10.0, 0.0],
        [60.0, 30.0, -60.0],
    ];
    let cases: Vec<(&str, Vec<Vec<BoundedTarget>>)> = vec![
        (
            "stiff-flop-2016",
            two.iter()
                .map(|t| {
                    vec![
                        BoundedTarget::new(0, mm(t[0])),
                        BoundedTarget::new(1, mm(t[1])),
                    ]
                })
                .collect(),
        ),
        (
            "stiff-flop-module",
            one.iter()
                .map(|t| vec![BoundedTarget::new(0, mm(*t))])
                .collect(),
        ),
    ];
    for (name, targets) in cases {
        let arm = arm_from(builtin_toml(name).unwrap());
        let n = arm.module_count();
        let options = BoundedOptions::default();
        // The corners of the pressure box and a Halton sample of it whose equilibria the model
        // covers.
        let samples: Vec<Vec<[f64; 3]>> = arm
            .workspace(400, &loads)
            .unwrap()
            .into_iter()
            .map(|s| s.tracked_world_m)
            .collect();
        assert!(samples.len() >= 30, "{name}: {}", samples.len());
        let mut bistable = 0;
        for t in targets {
            let sol = arm.bounded_inverse_statics(&t, &loads, &options).unwrap();
            let at = t.iter().map(|t| t.point_world_m).collect::<Vec<_>>();
            assert!(
                sol.iterations < options.max_iterations,
                "{name} {at:?}: {} after {} iterations",
                sol.termination,
                sol.iterations
            );
            if sol.termination == BoundedTermination::Exact {
                continue;
            }
            // Where the cold forward solve finds another equilibrium of the same pressures (an arm
            // bent near a fold), the optimum is checked on its own branch.
            let cold = forward(&arm, &sol.pressures_pa, &loads);
            let same =
                (0..n).all(|m| dist(cold.tracked_world_m[m], sol.tracked_world_m[m]) <= 1e-9);
            if !same {
                bistable += 1;
            }
            check_optimum_on(&arm, &t, &sol, &loads, (!same).then_some(&sol.q[..]));
            let f = sol.objective_m2;
            for x in &samples {
                let sample: f64 = t
                    .iter()
                    .map(|t| 0.5 * t.weight * dist(x[t.module], t.point_world_m).powi(2))
                    .sum();
                assert!(
                    f <= sample + 1e-15,
                    "{name} {at:?}: {f:e} > sample {sample:e}"
                );
            }
        }
        // Most answers are the equilibrium forward statics finds from the straight pose.
        assert!(
            bistable <= 2,
            "{name}: {bistable} answers on another branch"
        );
    }
}

/// A target whose nearest point lies where module 2, bent by pressures at the upper bound,
/// reaches a fold of its equilibria: beyond it the branch continues unstable (and the arm jumps
/// to a second stable equilibrium 2 cm away, the one forward statics finds from the straight
/// pose). The answer is a stable equilibrium of its pressures within the bounds (it used to be an
/// unstable one, lowest stiffness eigenvalue −1.13 N/m), converged.
#[test]
fn the_answer_is_a_stable_equilibrium_also_next_to_a_fold() {
    let arm = arm_from(builtin_toml("stiff-flop-2016").unwrap());
    let loads = Loads::none();
    let targets = [
        BoundedTarget::new(0, [0.018, 0.021, 0.006]),
        BoundedTarget::new(1, [0.03, 0.1, 0.06]),
    ];
    let sol = arm
        .bounded_inverse_statics(&targets, &loads, &BoundedOptions::default())
        .unwrap();
    assert!(sol.converged, "{}", sol.termination);
    let q: Vec<Vec3<f64>> = sol.q.iter().map(|q| Vec3::from(*q)).collect();
    for (n, m) in arm.robot().modules().iter().enumerate() {
        for k in 0..3 {
            let p = sol.pressures_pa[n][k];
            assert!(p >= m.min_pressure_pa() && p <= m.max_pressure_pa());
        }
    }
    // An equilibrium of its pressures (the residual within forward statics' tolerance)...
    let r = arm.residual(&q, &sol.pressures_pa, &loads).amax();
    assert!(r <= 1e-11, "residual {r:e} N");
    let warm = forward_from(&arm, &sol.pressures_pa, &loads, Some(&sol.q));
    for n in 0..2 {
        assert!(dist(warm.tracked_world_m[n], sol.tracked_world_m[n]) <= 1e-9);
    }
    // ... and a stable one.
    let k = arm.residual_jacobian(&q, &sol.pressures_pa, &loads);
    assert!(arm.min_stiffness_eigenvalue(&k) > 0.0);
    // The pressures have a second stable equilibrium, far away.
    let cold = forward(&arm, &sol.pressures_pa, &loads);
    assert!(cold.stable());
    assert!(dist(cold.tracked_world_m[1], sol.tracked_world_m[1]) > 1e-3);
}

#[test]
fn min_pressure_and_a_step_limit_bound_the_result() {
    let text = CLOSED_2.replace(
        "youngs_modulus_kpa = 40.0",
        "youngs_modulus_kpa = 40.0\nmin_pressure_kpa = 4.0\nmax_pressure_kpa = 30.0",
    );
    let arm = arm_from(&text);
    assert_eq!(arm.robot().modules()[1].min_pressure_pa(), 4e3);
    let loads = Loads::none();
    // Made with 2 kPa on two channels: below the new lower bound.
    let fwd = forward(&arm, &[[2e3, 10e3, 20e3], [12e3, 2e3, 6e3]], &loads);
    let targets = all_targets(&fwd.tracked_world_m);
    let sol = arm
        .bounded_inverse_statics(&targets, &loads, &BoundedOptions::default())
        .unwrap();
    assert!(check_optimum(&arm, &targets, &sol, &loads) >= 1);
    assert_eq!(sol.active[0][0], ActiveBound::Lower);
    // A step limit around a start: no channel moves more than 1 kPa.
    let start = vec![[10e3; 3]; 2];
    let options = BoundedOptions {
        start_pa: Some(start.clone()),
        max_step_pa: Some(1e3),
        ..BoundedOptions::default()
    };
    let stepped = arm
        .bounded_inverse_statics(&targets, &loads, &options)
        .unwrap();
    assert!(stepped.converged, "{}", stepped.termination);
    for (a, b) in stepped
        .pressures_pa
        .iter()
        .flatten()
        .zip(start.iter().flatten())
    {
        assert!((a - b).abs() <= 1e3, "{a} from {b}");
    }
}

#[test]
fn bad_input_is_a_typed_error() {
    let arm = closed_arm(2);
    let loads = Loads::none();
    let ok = [0.0, 0.05, 0.0];
    let solve = |t: &[BoundedTarget], o: &BoundedOptions| arm.bounded_inverse_statics(t, &loads, o);
    let d = BoundedOptions::default();
    assert_eq!(solve(&[], &d).unwrap_err(), ControlError::NoTargets);
    let mut t = BoundedTarget::new(1, ok);
    for w in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        t.weight = w;
        assert!(matches!(
            solve(&[t], &d).unwrap_err(),
            ControlError::Weight { module, .. } if module.number() == 2
        ));
    }
    assert!(matches!(
        solve(&[BoundedTarget::new(2, ok)], &d).unwrap_err(),
        ControlError::TargetModule {
            module,
            modules: 2
        } if module.number() == 3
    ));
    // The messages name the module people number (the target's 0-based index + 1).
    let mut t = BoundedTarget::new(1, ok);
    t.weight = -1.0;
    assert_eq!(
        solve(&[t], &d).unwrap_err().to_string(),
        "module 2: target weight -1 must be a positive finite number"
    );
    assert_eq!(
        solve(&[BoundedTarget::new(2, ok)], &d)
            .unwrap_err()
            .to_string(),
        "module 3 does not exist (the robot has 2)"
    );
    assert_eq!(
        solve(&[BoundedTarget::new(1, ok), BoundedTarget::new(1, ok)], &d)
            .unwrap_err()
            .to_string(),
        "module 2 has more than one target"
    );
    assert!(matches!(
        solve(&[BoundedTarget::new(0, ok), BoundedTarget::new(0, ok)], &d).unwrap_err(),
        ControlError::DuplicateTarget { module } if module.number() == 1
    ));
    assert!(matches!(
        solve(&[BoundedTarget::new(0, [f64::NAN, 0.0, 0.0])], &d).unwrap_err(),
        ControlError::Statics(StaticsError::NotFinite { module, .. }) if module.number() == 1
    ));
    for o in [
        BoundedOptions {
            regularization_m_per_pa: -1.0,
            ..d.clone()
        },
        BoundedOptions {
            max_step_pa: Some(1e3),
            ..d.clone()
        },
        BoundedOptions {
            start_pa: Some(vec![[0.0; 3]; 2]),
            max_step_pa: Some(0.0),
            ..d.clone()
        },
    ] {
        assert!(matches!(
            solve(&[BoundedTarget::new(0, ok)], &o).unwrap_err(),
            ControlError::Option { .. }
        ));
    }
    assert!(matches!(
        solve(
            &[BoundedTarget::new(0, ok)],
            &BoundedOptions {
                start_pa: Some(vec![[0.0; 3]; 3]),
                ..d.clone()
            }
        )
        .unwrap_err(),
        ControlError::Statics(StaticsError::ModuleCount { .. })
    ));
    // min > max: refused by the description, and by the solver for a robot built in code.
    let text = CLOSED_2.replacen(
        "youngs_modulus_kpa = 40.0",
        "youngs_modulus_kpa = 40.0\nmin_pressure_kpa = 120.0",
        1,
    );
    let err = Robot::from_toml_str(&text, "t").unwrap_err().to_string();
    assert!(
        err.contains("module 1: min_pressure_kpa = 120 must not exceed max_pressure_kpa = 100"),
        "{err}"
    );
    let nan = CLOSED_2.replacen(
        "youngs_modulus_kpa = 40.0",
        "youngs_modulus_kpa = 40.0\nmin_pressure_kpa = nan",
        1,
    );
    let err = Robot::from_toml_str(&nan, "t").unwrap_err().to_string();
    assert!(
        err.contains("min_pressure_kpa = NaN: must be a finite number"),
        "{err}"
    );
    // Only the description builds a Robot (its fields are private): `min ≤ max` holds for
    // every robot the bounded inverse can be given, so it is not re-checked there.
}

// ------------------------------------------------------------------------------------ Jacobians

/// `dX/dp` and `dX/dF` against central differences of forward statics: ≤ 1e-6 relative (in the
/// Frobenius norm of each matrix, and entry by entry with a floor of 1e-6 of the largest entry).
fn check_jacobians(arm: &Arm, p: &[[f64; 3]], loads: &Loads, force_module: usize) {
    let n = arm.module_count();
    let jac = arm
        .jacobians_at_pressures(p, loads, &ForwardOptions::default(), force_module)
        .unwrap();
    assert_eq!(jac.force_module, ModuleIndex::new(force_module));
    let warm = |pp: &[[f64; 3]], l: &Loads| {
        let o = ForwardOptions {
            start: Some(jac.q.clone()),
            ..ForwardOptions::default()
        };
        let s = arm.forward_statics(pp, l, &o).unwrap();
        assert!(s.converged);
        s.tracked_world_m
    };
    let close = |exact: &DMatrix<f64>, fd: &DMatrix<f64>, what: &str| {
        let rel = (exact - fd).norm() / exact.norm();
        assert!(rel <= 1e-6, "{what}: relative difference {rel:e}");
        let floor = 1e-6 * exact.amax();
        for (a, b) in exact.iter().zip(fd.iter()) {
            assert!(
                (a - b).abs() <= 1e-6 * a.abs() + floor,
                "{what}: {a:e} vs {b:e}"
            );
        }
    };
    let h = 1.0;
    let mut fd = DMatrix::zeros(3 * n, 3 * n);
    for c in 0..3 * n {
        let mut plus = p.to_vec();
        let mut minus = p.to_vec();
        plus[c / 3][c % 3] += h;
        minus[c / 3][c % 3] -= h;
        let (xp, xm) = (warm(&plus, loads), warm(&minus, loads));
        for r in 0..3 * n {
            fd[(r, c)] = (xp[r / 3][r % 3] - xm[r / 3][r % 3]) / (2.0 * h);
        }
    }
    close(&jac.dx_dp, &fd, "dX/dp");
    let hf = 1e-5;
    let mut fd = DMatrix::zeros(3 * n, 3);
    for c in 0..3 {
        let with = |s: f64| {
            let mut l = loads.clone();
            let mut f = [0.0; 3];
            f[c] = s;
            l.forces.push(PointForce {
                module: force_module,
                point_tip_m: [0.0; 3],
                force_world_n: f,
            });
            warm(p, &l)
        };
        let (xp, xm) = (with(hf), with(-hf));
        for r in 0..3 * n {
            fd[(r, c)] = (xp[r / 3][r % 3] - xm[r / 3][r % 3]) / (2.0 * hf);
        }
    }
    close(&jac.dx_df, &fd, "dX/dF");
}

#[test]
fn jacobians_equal_central_differences_1_2_3_modules() {
    let loads = Loads::at_tips(&[([0.0; 3], [0.0; 3]), ([0.02, -0.01, 0.005], [0.0; 3])]);
    for n in 1..=3 {
        let arm = closed_arm(n);
        let p: Vec<[f64; 3]> = (0..n).map(|m| [4e3 + 3e3 * m as f64, 15e3, 1e3]).collect();
        check_jacobians(&arm, &p, &Loads::none(), n - 1);
        if n >= 2 {
            check_jacobians(&arm, &p, &loads, 0);
        }
    }
}

#[test]
fn jacobians_equal_central_differences_stiff_flop_2016() {
    let arm = arm_from(builtin_toml("stiff-flop-2016").unwrap());
    check_jacobians(
        &arm,
        &[[20e3, 5e3, 0.0], [0.0, 10e3, 30e3]],
        &Loads::none(),
        1,
    );
}

#[test]
fn jacobian_input_errors() {
    let arm = closed_arm(2);
    let loads = Loads::none();
    let q = vec![[0.0, 0.0, 0.02], [0.0, 0.0, 0.025]];
    assert!(matches!(
        arm.equilibrium_jacobians(&q, &[[0.0; 3]; 2], &loads, 2)
            .unwrap_err(),
        ControlError::TargetModule { module, .. } if module.number() == 3
    ));
    assert!(matches!(
        arm.equilibrium_jacobians(&q, &[[f64::NAN, 0.0, 0.0], [0.0; 3]], &loads, 1)
            .unwrap_err(),
        ControlError::Statics(StaticsError::NotFinite { module, .. }) if module.number() == 1
    ));
    assert!(matches!(
        arm.equilibrium_jacobians(&q[..1], &[[0.0; 3]; 2], &loads, 1)
            .unwrap_err(),
        ControlError::Statics(StaticsError::ModuleCount { .. })
    ));
}

// ----------------------------------------------------------------------------------------- paths

/// Tracks the tracked points of forward statics under `pressures(s)` (some outside the box) with
/// a step limit; checks the limit, the bounds, convergence, a zero error (≤ 1e-9 m) at every
/// step whose generating pressures are within the bounds and within reach of the step limit,
/// and at every other step the optimum ([`check_optimum`]: an equilibrium, stable, KKT by
/// central differences, with the bounds narrowed by the step limit).
fn check_path(arm: &Arm, pressures: &[Vec<[f64; 3]>], max_step_pa: f64) -> usize {
    let loads = Loads::none();
    let pmax = arm.robot().modules()[0].max_pressure_pa();
    let path: Vec<Vec<BoundedTarget>> = pressures
        .iter()
        .map(|p| all_targets(&forward(arm, p, &loads).tracked_world_m))
        .collect();
    let options = BoundedOptions {
        max_step_pa: Some(max_step_pa),
        ..BoundedOptions::default()
    };
    let sols = arm.track_path(&path, &loads, &options).unwrap();
    let mut unreachable = 0;
    for (s, sol) in sols.iter().enumerate() {
        assert!(sol.converged, "step {s}: {}", sol.termination);
        let inside = pressures[s]
            .iter()
            .flatten()
            .all(|p| *p >= 0.0 && *p <= pmax);
        for (n, p) in sol.pressures_pa.iter().enumerate() {
            for k in 0..3 {
                assert!(p[k] >= 0.0 && p[k] <= pmax);
                if s > 0 {
                    let step = (p[k] - sols[s - 1].pressures_pa[n][k]).abs();
                    assert!(step <= max_step_pa * (1.0 + 1e-12), "step {s}: {step} Pa");
                }
            }
        }
        let err = sol
            .residual_m
            .iter()
            .map(|r| r.unwrap())
            .fold(0.0, f64::max);
        // Reachable steps whose predecessor was reachable too (so the step limit is no obstacle:
        // the generating pressures move by less than the limit per step).
        let prev_inside = s == 0
            || pressures[s - 1]
                .iter()
                .flatten()
                .all(|p| *p >= 0.0 && *p <= pmax);
        if inside && prev_inside {
            assert!(err <= 1e-9, "step {s}: reachable, error {err:e} m");
        }
        if sol.termination != BoundedTermination::Exact {
            check_optimum(arm, &path[s], sol, &loads);
        }
        // Clearly outside the box (by 1 kPa): the pose itself is out of reach (the pressures
        // holding a pose are unique).
        let outside = pressures[s]
            .iter()
            .flatten()
            .any(|p| *p < -1e3 || *p > pmax + 1e3);
        if outside {
            unreachable += 1;
            assert!(err > 1e-7, "step {s}: unreachable, error {err:e} m");
        }
    }
    unreachable
}

/// A circle in pressure space around `centre` of radius `amp` (three phases 120° apart), which
/// leaves the box below 0 where `amp > centre`: its points form a closed loop of targets.
fn circle(n: usize, centre: f64, amp: f64, steps: usize) -> Vec<Vec<[f64; 3]>> {
    (0..steps)
        .map(|s| {
            let t = 2.0 * std::f64::consts::PI * s as f64 / steps as f64;
            (0..n)
                .map(|m| {
                    [0, 1, 2].map(|k| {
                        centre
                            + amp
                                * (t + 2.0 * std::f64::consts::PI * k as f64 / 3.0 + m as f64).cos()
                    })
                })
                .collect()
        })
        .collect()
}

/// A straight line in pressure space from inside the box to beyond a bound (below 0 when `to` is
/// negative).
fn line(n: usize, from: f64, to: f64, steps: usize) -> Vec<Vec<[f64; 3]>> {
    (0..steps)
        .map(|s| {
            let a = from + (to - from) * s as f64 / (steps - 1) as f64;
            (0..n).map(|m| [a, 0.3 * a, 5e3 * m as f64]).collect()
        })
        .collect()
}

#[test]
fn tracking_a_circle_and_a_line_through_unreachable_space_closed_arm() {
    let arm = closed_arm(2);
    // The loop of the path benchmark (every step out of reach), in 40 steps.
    assert!(check_path(&arm, &circle(2, 8e3, 10e3, 40), 5e3) >= 20);
    assert!(check_path(&arm, &circle(2, 8e3, 11e3, 16), 9e3) >= 3);
    let pmax = arm.robot().modules()[0].max_pressure_pa();
    assert!(check_path(&arm, &line(2, 0.6 * pmax, 1.3 * pmax, 8), 12e3) >= 3);
    assert!(check_path(&arm, &line(2, 30e3, -15e3, 6), 12e3) >= 2);
}

#[test]
fn tracking_a_circle_and_a_line_stiff_flop_module() {
    let arm = arm_from(builtin_toml("stiff-flop-module").unwrap());
    assert!(check_path(&arm, &circle(1, 15e3, 20e3, 10), 25e3) >= 2);
    assert!(check_path(&arm, &line(1, 30e3, -15e3, 6), 12e3) >= 2);
}

#[test]
fn tracking_a_circle_and_a_line_stiff_flop_2016() {
    let arm = arm_from(builtin_toml("stiff-flop-2016").unwrap());
    // Smaller pressures than for the module: under a channel at 35 kPa with the others near 5 kPa
    // this arm's forward statics leaves the model's domain (braid extension).
    assert!(check_path(&arm, &circle(2, 10e3, 12e3, 8), 20e3) >= 2);
    assert!(check_path(&arm, &line(2, 12e3, -8e3, 6), 12e3) >= 2);
}

/// The configuration-space phase and the pressure-space loop alone find the same optimum: the
/// benchmark's pose needing −8 kPa on one channel per module, and random infeasible poses, on the
/// closed arm and `stiff-flop-2016`; both results pass the optimality checks, their pressures agree
/// to 1e-7 of the upper bound (both stop at the stationarity tolerance 1e-8, which fixes the pressures
/// along flat directions of f only to about that) and their tracked points to 1e-9 m.
#[test]
fn the_configuration_space_phase_finds_the_pressure_space_optimum() {
    let loads = Loads::none();
    for arm in [
        closed_arm(2),
        arm_from(builtin_toml("stiff-flop-2016").unwrap()),
    ] {
        let mut rng = Lcg(1613);
        let mut poses = vec![vec![[-8e3, 12e3, 6e3], [9e3, -8e3, 14e3]]];
        for _ in 0..4 {
            poses.push(
                (0..2)
                    .map(|_| [0; 3].map(|_| -15e3 + 55e3 * rng.next()))
                    .collect(),
            );
        }
        let mut compared = 0;
        for p in poses {
            // Random pressures whose equilibrium the model covers.
            let Ok(fwd) = arm.forward_statics(&p, &loads, &ForwardOptions::default()) else {
                continue;
            };
            if !fwd.converged {
                continue;
            }
            let targets = all_targets(&fwd.tracked_world_m);
            compared += 1;
            let q_space = arm
                .bounded_inverse_statics(&targets, &loads, &BoundedOptions::default())
                .unwrap();
            let p_space = arm
                .bounded_inverse_statics(
                    &targets,
                    &loads,
                    &BoundedOptions {
                        configuration_space: false,
                        ..BoundedOptions::default()
                    },
                )
                .unwrap();
            check_optimum(&arm, &targets, &q_space, &loads);
            check_optimum(&arm, &targets, &p_space, &loads);
            for n in 0..2 {
                for k in 0..3 {
                    let d = (q_space.pressures_pa[n][k] - p_space.pressures_pa[n][k]).abs();
                    let pmax = arm.robot().modules()[n].max_pressure_pa();
                    assert!(
                        d <= 1e-7 * pmax,
                        "{p:?}: module {n} channel {k}: {d:e} Pa apart"
                    );
                }
                let d = dist(q_space.tracked_world_m[n], p_space.tracked_world_m[n]);
                assert!(d <= 1e-9, "{p:?}: module {n}: {d:e} m apart");
            }
        }
        assert!(compared >= 3, "only {compared} poses compared");
    }
}

// ------------------------------------------------------------------------------------ validation

/// `validate` on the real NoLoad trials of one module: the bounded inverse's pressure errors are
/// reported next to the exact inverse's, and they are the errors of pressures a controller can
/// send — recomputed here from the bounded inverse of each trial's measured tracked point, whose
/// pressures lie within the bounds — and are smaller than the exact inverse's (which asks for
/// negative pressures on idle channels): 7.21 kPa against 15.70 kPa on average.
#[test]
fn validation_reports_the_bounded_inverse_next_to_the_exact_one() {
    let text = include_str!("../../../examples/stiff-flop-noload-dataset.csv");
    let data = softarm::dataset::DataSet::from_csv_reader(text.as_bytes(), "noload").unwrap();
    let arm = arm_from(builtin_toml("stiff-flop-module").unwrap());
    let report = softarm::validation::validate(&arm, &data).unwrap();
    let all = &report.all[0];
    assert_eq!(all.trials, 9);
    assert!(
        all.bounded_pressure_mae_kpa < 0.6 * all.pressure_mae_kpa,
        "bounded {} kPa, exact {} kPa",
        all.bounded_pressure_mae_kpa,
        all.pressure_mae_kpa
    );
    assert!((all.bounded_pressure_mae_kpa - 7.2121).abs() < 1e-3);
    assert!((all.pressure_mae_kpa - 15.7018).abs() < 1e-3);
    let pmax = arm.robot().modules()[0].max_pressure_pa();
    let (mut sum, mut max, mut count) = (0.0, 0.0_f64, 0);
    for trial in &data.rows {
        let targets = all_targets(&trial.positions_world_m());
        let sol = arm
            .bounded_inverse_statics(&targets, &Loads::none(), &BoundedOptions::default())
            .unwrap();
        assert!(sol.converged, "{}: {}", trial.id, sol.termination);
        for (p, m) in sol.pressures_pa[0].iter().zip(trial.pressures_pa()[0]) {
            assert!((0.0..=pmax).contains(p), "{}: {p} Pa", trial.id);
            let e = (p - m).abs() / 1e3;
            sum += e;
            max = max.max(e);
            count += 1;
        }
    }
    assert!((sum / count as f64 - all.bounded_pressure_mae_kpa).abs() <= 1e-9);
    assert!((max - all.bounded_pressure_max_kpa).abs() <= 1e-9);
}

// ------------------------------------------------------------------------------------- workspace

/// The workspace keeps only the samples whose forward statics from the straight pose converges
/// to a stable equilibrium: recomputed here for every sample kept, and some of `stiff-flop-2016`'s
/// pressure box is left out (outside the model's domain, or unstable).
#[test]
fn workspace_samples_are_stable_equilibria_within_the_bounds() {
    let loads = Loads::none();
    let arm = arm_from(builtin_toml("stiff-flop-2016").unwrap());
    let samples = arm.workspace(80, &loads).unwrap();
    assert!(
        !samples.is_empty() && samples.len() < 80,
        "{}",
        samples.len()
    );
    let pmax = arm.robot().modules()[0].max_pressure_pa();
    for s in &samples {
        assert!(s
            .pressures_pa
            .iter()
            .flatten()
            .all(|p| (0.0..=pmax).contains(p)));
        let sol = arm
            .forward_statics(&s.pressures_pa, &loads, &ForwardOptions::default())
            .unwrap();
        assert!(sol.stable());
        assert_eq!(sol.tracked_world_m, s.tracked_world_m);
    }
}
