//! Statics of multi-module arms (MODEL.md §5–6): round
//! trips on random poses and pressures, a ladder of physics checks, the exact Jacobian against
//! finite differences, convergence of forward statics over the pressure range of the built-in
//! robots, unstable equilibria and bad input.
//!
//! Every tolerance is stated where it is used. Generalised forces mix units (J/rad for Θ, N for
//! l); where components are compared together the l-rows are multiplied by the module's initial
//! length `l_i` ([`in_joules`]), so that every entry is in joules.
//!
//! Debug builds are slow (one forward solve of the chord-section `stiff-flop-2016` takes ~0.5 s
//! unoptimised, ~10 ms of it per Newton iteration is the exact Hessian), so the property tests run
//! modest case counts; the proptest runners print how many cases were feasible or converged.
//! `STATICS_CASES_FACTOR=N` multiplies every case count (for a stress run, e.g.
//! `STATICS_CASES_FACTOR=200 cargo test --release -p softarm --test statics`).

use std::cell::Cell;
use std::f64::consts::PI;
use std::fmt::Debug;

use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};
use softarm::kinematics::ArmFrames;
use softarm::kinematics::{chamber_length, tip_transform, Arc};
use softarm::loads::{Loads, PointForce, TipMoment};
use softarm::math::Vec3;
use softarm::statics::{
    Arm, ForwardOptions, ForwardSolution, InverseWorkspace, PressureBound, StaticsError,
    Termination,
};
use softarm::{builtin_toml, ModuleIndex, Robot, RobotSpec, SectionKind};

// ------------------------------------------------------------------------------------ robots

const UPRIGHT: [f64; 3] = [0.0, -9.81, 0.0];
const HANGING: [f64; 3] = [0.0, 9.81, 0.0];
const NO_GRAVITY: [f64; 3] = [0.0, 0.0, 0.0];

/// One module of a closed-section triad arm: r_So = 14.1 mm, r_Si = 2.5 mm, chambers at
/// r_C = 8 mm with r_ii = 2 mm, r_oi = 3 mm, γ0 = 89.9° (holes 5..11 mm from the axis, 13.9 mm
/// apart: inside the annulus and disjoint, so the closed section applies).
#[derive(Debug, Clone, Copy)]
struct Mod {
    length_mm: f64,
    e_kpa: f64,
    mass_g: f64,
    twist_deg: f64,
    /// Tip body: mass [g] and centre of mass in the tip frame [mm].
    tip: Option<(f64, [f64; 3])>,
}

/// The standard 3-module closed-section arm (its first n modules are the n-module arm). Tip
/// bodies on the axis, so that straight upright poses are symmetric.
const ARM3: [Mod; 3] = [
    Mod {
        length_mm: 20.0,
        e_kpa: 17.324,
        mass_g: 6.0,
        twist_deg: -31.2,
        tip: Some((3.0, [0.0, 4.0, 0.0])),
    },
    Mod {
        length_mm: 25.0,
        e_kpa: 17.324,
        mass_g: 5.0,
        twist_deg: 2.4,
        tip: None,
    },
    Mod {
        length_mm: 22.0,
        e_kpa: 17.324,
        mass_g: 4.0,
        twist_deg: 15.0,
        tip: Some((2.0, [0.0, 3.0, 0.0])),
    },
];

fn triad_toml(mods: &[Mod], gravity: [f64; 3]) -> String {
    let mut t = format!(
        "name = \"triad-{}\"\ngravity_m_s2 = {gravity:?}\nsection = \"closed\"\n",
        mods.len()
    );
    for m in mods {
        t += &format!(
            "\n[[module]]\nlength_mm = {:?}\nouter_radius_mm = 14.1\npassage_radius_mm = 2.5\n\
             youngs_modulus_kpa = {:?}\nmass_g = {:?}\ntwist_deg = {:?}\n\n\
             [module.chamber_triad]\naxis_radius_mm = 8.0\ninner_radius_mm = 2.0\n\
             outer_radius_mm = 3.0\nbraid_angle_deg = 89.9\n",
            m.length_mm, m.e_kpa, m.mass_g, m.twist_deg
        );
        if let Some((mass, offset)) = m.tip {
            t += &format!("\n[[module.tip_body]]\nmass_g = {mass:?}\noffset_mm = {offset:?}\n");
        }
    }
    t
}

fn arm_from(text: &str) -> Arm {
    let robot = Robot::from_toml_str(text, "test robot").unwrap_or_else(|e| panic!("{e}"));
    Arm::from_description(robot).unwrap()
}

fn triad_arm(mods: &[Mod], gravity: [f64; 3]) -> Arm {
    let arm = arm_from(&triad_toml(mods, gravity));
    for m in arm.robot().modules() {
        assert_eq!(m.section().kind(), SectionKind::Closed);
    }
    assert!(
        arm.robot().warnings().is_empty(),
        "{:?}",
        arm.robot().warnings()
    );
    arm
}

/// Replaces the value of every line `key = value  # comment` by `f(value)`.
fn map_key(text: &str, key: &str, f: impl Fn(f64) -> f64) -> String {
    let mut hits = 0;
    let out = text
        .lines()
        .map(|line| {
            let Some(rest) = line.strip_prefix(key) else {
                return line.to_string();
            };
            let Some(value) = rest.trim_start().strip_prefix('=') else {
                return line.to_string();
            };
            let value = value.split('#').next().unwrap().trim();
            hits += 1;
            format!("{key} = {:?}", f(value.parse::<f64>().unwrap()))
        })
        .collect::<Vec<_>>()
        .join("\n");
    assert!(hits > 0, "no line {key} = …");
    out
}

/// The TOML of a built-in robot with its gravity vector replaced.
fn builtin_with_gravity(name: &str, gravity: [f64; 3]) -> String {
    let text = builtin_toml(name).unwrap();
    let mut hits = 0;
    let out = text
        .lines()
        .map(|l| {
            if l.starts_with("gravity_m_s2") {
                hits += 1;
                format!("gravity_m_s2 = {gravity:?}")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    assert_eq!(hits, 1);
    out
}

fn builtin(name: &str) -> Arm {
    Arm::from_description(Robot::load(name).unwrap()).unwrap()
}

// ------------------------------------------------------------------------------------ helpers

/// A random module configuration (θ [rad], φ [rad], λ = l/l_i); θ = 0 (straight) is drawn often.
type RawQ = (f64, f64, f64);

fn raw_q() -> impl Strategy<Value = RawQ> {
    (
        prop_oneof![1 => Just(0.0), 5 => 0.0..=0.5f64],
        -PI..=PI,
        0.95..=1.2f64,
    )
}

fn qs_of(arm: &Arm, raw: &[RawQ]) -> Vec<Vec3<f64>> {
    raw.iter()
        .zip(arm.robot().modules())
        .map(|(&(theta, phi, lambda), m)| {
            let l = lambda * m.length_m();
            Arc {
                kappa_per_m: theta / l,
                phi_rad: phi,
                length_m: l,
            }
            .to_q()
        })
        .collect()
}

fn rest_pose(arm: &Arm, lambda: f64) -> Vec<Vec3<f64>> {
    arm.robot()
        .modules()
        .iter()
        .map(|m| Vec3::new(0.0, 0.0, lambda * m.length_m()))
        .collect()
}

/// World positions of every module's tracked point (the tip when no marker is set) at Q.
fn tracked_points(arm: &Arm, qs: &[Vec3<f64>]) -> Vec<[f64; 3]> {
    let frames = ArmFrames::new(arm.robot(), qs);
    frames
        .tips
        .iter()
        .zip(arm.robot().modules())
        .map(|(t, m)| {
            let p = t.apply(&Vec3::from(m.tracked_point_m()));
            [p[0], p[1], p[2]]
        })
        .collect()
}

fn pressures_of(inv: &softarm::statics::InverseSolution) -> Vec<[f64; 3]> {
    inv.modules.iter().map(|m| m.pressures_pa).collect()
}

fn q_vecs(sol: &ForwardSolution) -> Vec<Vec3<f64>> {
    sol.q.iter().map(|q| Vec3::from(*q)).collect()
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    (Vec3::from(a) - Vec3::from(b)).norm()
}

/// Generalised forces with every l-row multiplied by that module's `l_i`: all entries in joules.
fn in_joules(arm: &Arm, v: &DVector<f64>) -> DVector<f64> {
    let mut out = v.clone();
    for (n, m) in arm.robot().modules().iter().enumerate() {
        out[3 * n + 2] *= m.length_m();
    }
    out
}

/// The Jacobian in the coordinates (Θx, Θz, l/l_i) of every module: all entries in joules.
fn jacobian_in_joules(arm: &Arm, k: &DMatrix<f64>) -> DMatrix<f64> {
    let mut d = DMatrix::identity(k.nrows(), k.ncols());
    for (n, m) in arm.robot().modules().iter().enumerate() {
        d[(3 * n + 2, 3 * n + 2)] = m.length_m();
    }
    &d * k * &d
}

/// Step of the central differences in coordinate i of module n: `h` for Θ, `h·l_i` for l.
fn step(arm: &Arm, n: usize, i: usize, h: f64) -> f64 {
    if i == 2 {
        h * arm.robot().modules()[n].length_m()
    } else {
        h
    }
}

fn perturbed(qs: &[Vec3<f64>], n: usize, i: usize, d: f64) -> Vec<Vec3<f64>> {
    let mut q = qs.to_vec();
    q[n][i] += d;
    q
}

/// Central differences of a scalar function of Q (step 1e-5 in Θ, 1e-5·l_i in l: truncation
/// ~1e-10 relative, rounding ~1e-13 J for potentials of ~1e-2 J).
fn fd_gradient(arm: &Arm, qs: &[Vec3<f64>], f: impl Fn(&[Vec3<f64>]) -> f64) -> DVector<f64> {
    let mut g = DVector::zeros(3 * qs.len());
    for n in 0..qs.len() {
        for i in 0..3 {
            let h = step(arm, n, i, 1e-5);
            g[3 * n + i] = (f(&perturbed(qs, n, i, h)) - f(&perturbed(qs, n, i, -h))) / (2.0 * h);
        }
    }
    g
}

/// Generalised forces of the tip moments from finite differences of the tip rotations:
/// `Q_i = Σ M·ω_i`, `[ω_i]× = (∂R/∂q_i) Rᵀ`, R = world rotation of the loaded module's tip frame.
fn moment_forces_fd(arm: &Arm, qs: &[Vec3<f64>], loads: &Loads) -> DVector<f64> {
    let rot = |q: &[Vec3<f64>], n: usize| ArmFrames::new(arm.robot(), q).tips[n].rotation;
    let mut out = DVector::zeros(3 * qs.len());
    for mo in &loads.moments {
        let r = rot(qs, mo.module);
        for n in 0..qs.len() {
            for i in 0..3 {
                let h = step(arm, n, i, 1e-6);
                let dr = (rot(&perturbed(qs, n, i, h), mo.module)
                    - rot(&perturbed(qs, n, i, -h), mo.module))
                    / (2.0 * h);
                let w = dr * r.transpose();
                let omega = Vec3::new(
                    0.5 * (w[(2, 1)] - w[(1, 2)]),
                    0.5 * (w[(0, 2)] - w[(2, 0)]),
                    0.5 * (w[(1, 0)] - w[(0, 1)]),
                );
                out[3 * n + i] += Vec3::from(mo.moment_world_nm).dot(&omega);
            }
        }
    }
    out
}

/// The equilibrium residual `∂Π/∂Q − Q_M` by finite differences of `arm.potential` and of the
/// tip rotations.
fn residual_fd(arm: &Arm, qs: &[Vec3<f64>], p: &[[f64; 3]], loads: &Loads) -> DVector<f64> {
    fd_gradient(arm, qs, |q| arm.potential(q, p, loads)) - moment_forces_fd(arm, qs, loads)
}

/// Runs a property with a fixed number of cases (the runner of the `proptest!` macro, without
/// failure persistence, so that the caller can count outcomes).
fn run_cases<S: Strategy>(
    name: &str,
    cases: u32,
    strategy: S,
    test: impl Fn(S::Value) -> Result<(), TestCaseError>,
) where
    S::Value: Debug,
{
    let factor: u32 = std::env::var("STATICS_CASES_FACTOR")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    let mut runner = TestRunner::new(Config {
        cases: cases * factor,
        failure_persistence: None,
        max_shrink_iters: 64,
        ..Config::default()
    });
    if let Err(e) = runner.run(&strategy, test) {
        panic!("{name}: {e}");
    }
}

fn fail(e: StaticsError) -> TestCaseError {
    TestCaseError::fail(format!("unexpected error: {e}"))
}

/// A force and a moment on two modules' tips (world frame), for runs with external loads.
fn some_loads(modules: usize) -> Loads {
    Loads {
        forces: vec![PointForce {
            module: modules - 1,
            point_tip_m: [0.002, 0.001, -0.001],
            force_world_n: [0.02, -0.01, 0.015],
        }],
        moments: vec![TipMoment {
            module: 0,
            moment_world_nm: [1e-3, 2e-4, -5e-4],
        }],
    }
}

// ------------------------------------------------------------------------------ round trips

/// forward(inverse(x)) = x: the tracked points of a pose → pressures → equilibrium from the
/// straight pose → the same points to ≤ 1e-9 m. Returns whether the pose was feasible
/// (0 ≤ p ≤ max): feasibility is not needed — forward statics accepts negative pressures.
fn pose_round_trip(
    arm: &Arm,
    qs: &[Vec3<f64>],
    loads: &Loads,
) -> Result<(bool, f64), TestCaseError> {
    let points = tracked_points(arm, qs);
    let inv = arm.inverse_statics(&points, loads).map_err(fail)?;
    for (n, m) in inv.modules.iter().enumerate() {
        // Kinematic inverse of the chain (closed form, or Newton for a marker).
        prop_assert!(
            (Vec3::from(m.q) - qs[n]).norm() <= 1e-11,
            "module {}: q {:?} back from the points, want {}",
            n + 1,
            m.q,
            qs[n]
        );
    }
    let p = pressures_of(&inv);
    let fwd = arm
        .forward_statics(&p, loads, &ForwardOptions::default())
        .map_err(fail)?;
    prop_assert!(
        fwd.converged,
        "forward did not converge for p = {:?}: {} after {} iterations, residual {:e}",
        p,
        fwd.termination,
        fwd.iterations,
        fwd.residual
    );
    let mut worst = 0.0f64;
    for n in 0..qs.len() {
        let d = dist(fwd.tracked_world_m[n], points[n]);
        worst = worst.max(d);
        prop_assert!(
            d <= 1e-9,
            "module {}: forward gives {:?}, want {:?} (|Δ| = {:e} m) for p = {:?}; q {:?} vs {}",
            n + 1,
            fwd.tracked_world_m[n],
            points[n],
            d,
            p,
            fwd.q[n],
            qs[n]
        );
    }
    Ok((inv.feasible(), worst))
}

fn pose_round_trips(name: &str, arm: &Arm, cases: u32, loads: &Loads) {
    let feasible = Cell::new(0usize);
    let total = Cell::new(0usize);
    let worst = Cell::new(0.0f64);
    run_cases(
        name,
        cases,
        proptest::collection::vec(raw_q(), arm.module_count()),
        |raw| {
            let (ok, err) = pose_round_trip(arm, &qs_of(arm, &raw), loads)?;
            total.set(total.get() + 1);
            feasible.set(feasible.get() + ok as usize);
            worst.set(worst.get().max(err));
            Ok(())
        },
    );
    println!(
        "{name}: {} poses closed, largest error {:.1e} m; {} feasible (the others need a negative pressure or one above the limit)",
        total.get(),
        worst.get(),
        feasible.get(),
    );
}

#[test]
fn forward_of_inverse_closes_one_module_closed_section() {
    pose_round_trips(
        "1-module closed",
        &triad_arm(&ARM3[..1], UPRIGHT),
        32,
        &Loads::none(),
    );
}

#[test]
fn forward_of_inverse_closes_two_modules_closed_section() {
    pose_round_trips(
        "2-module closed",
        &triad_arm(&ARM3[..2], UPRIGHT),
        32,
        &Loads::none(),
    );
}

#[test]
fn forward_of_inverse_closes_three_modules_closed_section() {
    pose_round_trips(
        "3-module closed",
        &triad_arm(&ARM3, UPRIGHT),
        24,
        &Loads::none(),
    );
}

#[test]
fn forward_of_inverse_closes_with_a_tip_force_and_moment() {
    let arm = triad_arm(&ARM3[..2], UPRIGHT);
    pose_round_trips("2-module closed, loaded", &arm, 24, &some_loads(2));
}

#[test]
fn forward_of_inverse_closes_chord_section_stiff_flop_2016() {
    let arm = builtin("stiff-flop-2016");
    assert!(arm
        .robot()
        .modules()
        .iter()
        .all(|m| m.section().kind() == SectionKind::Chord));
    pose_round_trips("stiff-flop-2016 (chord)", &arm, 24, &Loads::none());
}

#[test]
fn forward_of_inverse_closes_with_a_marker_stiff_flop_module() {
    // Tracked point 14.5 mm beyond the tip (marker Newton in the inverse), six chambers in pairs.
    let arm = builtin("stiff-flop-module");
    assert_ne!(arm.robot().modules()[0].tracked_point_m(), [0.0; 3]);
    pose_round_trips("stiff-flop-module (marker)", &arm, 24, &Loads::none());
}

/// inverse(forward(p)) = p: pressures → equilibrium → its tracked points → pressures, ≤ 1e-6 Pa.
fn pressure_round_trips(name: &str, arm: &Arm, cases: u32, max_pa: f64, loads: &Loads) {
    let nmod = arm.module_count();
    let worst = Cell::new(0.0f64);
    let total = Cell::new(0usize);
    run_cases(
        name,
        cases,
        proptest::collection::vec(prop::array::uniform3(0.0..=max_pa), nmod),
        |p| {
            let fwd = arm
                .forward_statics(&p, loads, &ForwardOptions::default())
                .map_err(fail)?;
            prop_assert!(
                fwd.converged,
                "forward did not converge for p = {:?}: {} after {} iterations",
                p,
                fwd.termination,
                fwd.iterations
            );
            let inv = arm
                .inverse_statics(&fwd.tracked_world_m, loads)
                .map_err(fail)?;
            for n in 0..nmod {
                for k in 0..3 {
                    let d = (inv.modules[n].pressures_pa[k] - p[n][k]).abs();
                    worst.set(worst.get().max(d));
                    prop_assert!(
                        d <= 1e-6,
                        "module {} channel {}: {} Pa back, {} Pa in (|Δ| = {:e} Pa)",
                        n + 1,
                        k + 1,
                        inv.modules[n].pressures_pa[k],
                        p[n][k],
                        d
                    );
                }
            }
            total.set(total.get() + 1);
            Ok(())
        },
    );
    println!(
        "{name}: {} pressure sets closed, largest error {:.1e} Pa",
        total.get(),
        worst.get()
    );
}

#[test]
fn inverse_of_forward_closes_closed_section_1_2_3_modules() {
    for (n, cases) in [(1, 24), (2, 24), (3, 16)] {
        let arm = triad_arm(&ARM3[..n], UPRIGHT);
        // 0–20 kPa: elongation up to ~8 %, bending up to ~0.1 rad per module on this arm.
        pressure_round_trips(
            &format!("{n}-module closed"),
            &arm,
            cases,
            2e4,
            &Loads::none(),
        );
    }
    let arm = triad_arm(&ARM3, UPRIGHT);
    pressure_round_trips("3-module closed, loaded", &arm, 8, 2e4, &some_loads(3));
}

#[test]
fn inverse_of_forward_closes_chord_section_stiff_flop_2016() {
    // E ≈ 17 kPa with 9.2 mm chambers: a few kPa already bend module 1 by ~0.2 rad.
    let arm = builtin("stiff-flop-2016");
    pressure_round_trips("stiff-flop-2016 (chord)", &arm, 24, 4e3, &Loads::none());
}

#[test]
fn inverse_of_forward_closes_stiff_flop_module() {
    let arm = builtin("stiff-flop-module");
    pressure_round_trips("stiff-flop-module", &arm, 24, 1e5, &Loads::none());
}

/// Negative (suction) pressures are ordinary inputs to forward statics: the equilibrium is solved
/// (a module under uniform suction shortens), and inverse statics returns the same pressures and
/// reports the pose infeasible, naming the channel.
#[test]
fn negative_pressures_are_solved_and_reported_infeasible() {
    let arm = triad_arm(&ARM3[..2], UPRIGHT);
    let p = [[-3e3, -3e3, -3e3], [-2e3, 1e3, -1e3]];
    let fwd = arm
        .forward_statics(&p, &Loads::none(), &ForwardOptions::default())
        .unwrap();
    assert!(fwd.converged && fwd.stable(), "{}", fwd.termination);
    let rest = arm
        .forward_statics(&[[0.0; 3]; 2], &Loads::none(), &ForwardOptions::default())
        .unwrap();
    assert!(
        fwd.q[0][2] < rest.q[0][2] - 1e-4,
        "{:?} vs {:?}",
        fwd.q[0],
        rest.q[0]
    );
    let inv = arm
        .inverse_statics(&fwd.tracked_world_m, &Loads::none())
        .unwrap();
    assert!(!inv.feasible());
    for (n, m) in inv.modules.iter().enumerate() {
        let status = m.infeasibility.to_string();
        assert!(!m.feasible() && status.contains("< 0"), "{status}");
        assert!(m
            .infeasibility
            .iter()
            .all(|v| v.bound == PressureBound::Zero
                && v.pressure_pa == m.pressures_pa[v.channel]
                && v.pressure_pa < 0.0
                && v.module == ModuleIndex::new(n)));
        for k in 0..3 {
            assert!((m.pressures_pa[k] - p[n][k]).abs() <= 1e-6);
        }
    }
    let status = inv.modules[1].infeasibility.to_string();
    assert!(status.contains("channel 1") && !status.contains("channel 2"));
    let infeasible = &inv.modules[1].infeasibility;
    assert!(infeasible.channel(0).is_some() && infeasible.channel(1).is_none());
}

/// Warm start: started at its own solution, forward statics stops at once with the same
/// pose; started from a nearby pose it converges to the same equilibrium.
#[test]
fn warm_start_from_the_solution_stops_at_once() {
    let arm = triad_arm(&ARM3, UPRIGHT);
    let p = [[6e3, 2e3, 4e3], [3e3, 7e3, 1e3], [2e3, 2e3, 8e3]];
    let cold = arm
        .forward_statics(&p, &some_loads(3), &ForwardOptions::default())
        .unwrap();
    assert!(cold.converged && cold.iterations > 0);
    let warm = arm
        .forward_statics(
            &p,
            &some_loads(3),
            &ForwardOptions {
                start: Some(cold.q.clone()),
                ..ForwardOptions::default()
            },
        )
        .unwrap();
    assert!(warm.converged && warm.iterations == 0);
    assert_eq!(warm.q, cold.q);
    let nearby: Vec<[f64; 3]> = cold
        .q
        .iter()
        .map(|q| [q[0] + 0.02, q[1] - 0.01, q[2] * 1.01])
        .collect();
    let near = arm
        .forward_statics(
            &p,
            &some_loads(3),
            &ForwardOptions {
                start: Some(nearby),
                ..ForwardOptions::default()
            },
        )
        .unwrap();
    assert!(
        near.converged,
        "{} after {}",
        near.termination, near.iterations
    );
    for n in 0..3 {
        assert!(dist(near.tips_world_m[n], cold.tips_world_m[n]) < 1e-12);
    }
}

/// A pose that needs more than `max_pressure_kpa` is computed and reported infeasible.
#[test]
fn pressures_above_the_limit_are_reported_infeasible() {
    let arm = builtin("stiff-flop-module");
    let inv = arm
        .inverse_statics_q(&rest_pose(&arm, 1.7), &Loads::none())
        .unwrap();
    let m = &inv.modules[0];
    assert!(
        m.pressures_pa
            .iter()
            .all(|&p| p > arm.robot().modules()[0].max_pressure_pa()),
        "{:?}",
        m.pressures_pa
    );
    assert!(
        !m.feasible() && m.infeasibility.to_string().contains("> max"),
        "{}",
        m.infeasibility
    );
    // The typed value: every channel above the module's bound, with the pressure the pose
    // needs; the text is formed from it with four decimals in kPa.
    let max_pressure_pa = arm.robot().modules()[0].max_pressure_pa();
    let mut text = Vec::new();
    for k in 0..3 {
        let v = m.infeasibility.channel(k).unwrap();
        assert_eq!(v.module, ModuleIndex::new(0));
        assert_eq!(v.channel, k);
        assert_eq!(v.pressure_pa, m.pressures_pa[k]);
        assert_eq!(v.bound, PressureBound::Max { max_pressure_pa });
        text.push(format!(
            "channel {} needs {:.4} kPa > max {:.4} kPa",
            k + 1,
            m.pressures_pa[k] / 1e3,
            max_pressure_pa / 1e3
        ));
    }
    assert_eq!(m.infeasibility.iter().count(), 3);
    assert_eq!(m.infeasibility.to_string(), text.join("; "));
}

// ------------------------------------------------------------------------- physics ladder

/// MODEL.md §6: with no gravity and no loads the straight pose at rest length is the unloaded
/// equilibrium, so it needs zero pressure (|p| < 1e-9 Pa), and zero pressure gives it back.
#[test]
fn rest_pose_needs_no_pressure_without_gravity() {
    let arms = [
        triad_arm(&ARM3, NO_GRAVITY),
        arm_from(&builtin_with_gravity("stiff-flop-2016", NO_GRAVITY)),
        arm_from(&builtin_with_gravity("stiff-flop-module", NO_GRAVITY)),
    ];
    for arm in &arms {
        let rest = rest_pose(arm, 1.0);
        let inv = arm
            .inverse_statics(&tracked_points(arm, &rest), &Loads::none())
            .unwrap();
        for (n, m) in inv.modules.iter().enumerate() {
            for p in m.pressures_pa {
                assert!(
                    p.abs() < 1e-9,
                    "{} module {}: {p:e} Pa at rest",
                    arm.robot().name(),
                    n + 1
                );
            }
        }
        let zero = vec![[0.0; 3]; arm.module_count()];
        let fwd = arm
            .forward_statics(&zero, &Loads::none(), &ForwardOptions::default())
            .unwrap();
        assert!(fwd.converged && fwd.min_eigenvalue > 0.0);
        for (q, r) in fwd.q.iter().zip(&rest) {
            assert!((Vec3::from(*q) - r).norm() < 1e-15, "{q:?} vs {r}");
        }
    }
}

/// Pure elongation (every module straight, λ = 1.1, no gravity): by the three-fold symmetry of
/// the layouts (the triad, and stiff-flop-module's three pairs) the three channels need the same
/// pressure (relative 1e-12), and it is positive.
#[test]
fn pure_elongation_needs_equal_pressures() {
    let arms = [
        triad_arm(&ARM3, NO_GRAVITY),
        arm_from(&builtin_with_gravity("stiff-flop-2016", NO_GRAVITY)),
        arm_from(&builtin_with_gravity("stiff-flop-module", NO_GRAVITY)),
    ];
    for arm in &arms {
        let inv = arm
            .inverse_statics_q(&rest_pose(arm, 1.1), &Loads::none())
            .unwrap();
        for (n, m) in inv.modules.iter().enumerate() {
            let p = m.pressures_pa;
            assert!(p[0] > 0.0, "{p:?}");
            for k in 1..3 {
                assert!(
                    (p[k] - p[0]).abs() <= 1e-12 * p[0],
                    "{} module {}: {p:?}",
                    arm.robot().name(),
                    n + 1
                );
            }
        }
    }
}

/// Bending with Θ ∥ (cos ψ_j, sin ψ_j) shortens chamber j (`l_j = l − r_C θ`) and moves the tip
/// towards it; holding that pose needs less pressure in channel j than in the other two, which are
/// equal by mirror symmetry (relative 1e-9). No gravity: the modules decouple.
#[test]
fn bending_towards_a_chamber_lowers_its_pressure() {
    let cases: Vec<(Arm, Vec<f64>)> = vec![
        // Triad: chambers at ψ = 0, +120°, −120°; the pair directions of stiff-flop-module.
        (
            triad_arm(&ARM3, NO_GRAVITY),
            vec![0.0, 120f64.to_radians(), -120f64.to_radians()],
        ),
        (
            arm_from(&builtin_with_gravity("stiff-flop-2016", NO_GRAVITY)),
            vec![0.0, 120f64.to_radians(), -120f64.to_radians()],
        ),
        (
            arm_from(&builtin_with_gravity("stiff-flop-module", NO_GRAVITY)),
            vec![90f64.to_radians(), -30f64.to_radians(), 210f64.to_radians()],
        ),
    ];
    for (arm, directions) in &cases {
        for (j, &psi) in directions.iter().enumerate() {
            let qs: Vec<Vec3<f64>> = arm
                .robot()
                .modules()
                .iter()
                .map(|m| {
                    let l = 1.1 * m.length_m();
                    Arc {
                        kappa_per_m: 0.3 / l,
                        phi_rad: psi,
                        length_m: l,
                    }
                    .to_q()
                })
                .collect();
            let inv = arm.inverse_statics_q(&qs, &Loads::none()).unwrap();
            for (n, m) in inv.modules.iter().enumerate() {
                let module = &arm.robot().modules()[n];
                // The convention: channel j's chambers are the shortest, the tip moves towards them.
                let mean_len = |k: usize| {
                    let members: Vec<f64> = module
                        .chambers()
                        .iter()
                        .filter(|c| c.channel() == k)
                        .map(|c| chamber_length(&qs[n], c))
                        .collect();
                    members.iter().sum::<f64>() / members.len() as f64
                };
                let local_tip = tip_transform(&qs[n]).translation;
                let towards = Vec3::new(psi.cos(), 0.0, -psi.sin());
                assert!(
                    (local_tip
                        - towards * local_tip.dot(&towards)
                        - Vec3::new(0.0, local_tip[1], 0.0))
                    .norm()
                        < 1e-15
                        && local_tip.dot(&towards) > 0.0
                );
                let p = m.pressures_pa;
                let others: Vec<usize> = (0..3).filter(|&k| k != j).collect();
                for &k in &others {
                    assert!(mean_len(j) < mean_len(k));
                    assert!(
                        p[j] < p[k],
                        "{} module {}, bent towards channel {}: p = {p:?}",
                        arm.robot().name(),
                        n + 1,
                        j + 1
                    );
                }
                let (a, b) = (p[others[0]], p[others[1]]);
                assert!(
                    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()),
                    "{} module {}: mirror channels {a} vs {b}",
                    arm.robot().name(),
                    n + 1
                );
            }
        }
    }
}

/// MODEL.md §3–4: every elastic energy is proportional to E and the volumes do not depend on it,
/// so with gravity and loads off the pressures of a pose scale with E: p(3E) = 3 p(E), relative
/// 1e-12 of the module's largest pressure; and forward statics of (3E, 3p) gives the pose of (E, p).
#[test]
fn scaling_e_scales_pressures() {
    let k = 3.0;
    let scaled_mods: Vec<Mod> = ARM3
        .iter()
        .map(|m| Mod {
            e_kpa: k * m.e_kpa,
            ..*m
        })
        .collect();
    let chord = builtin_with_gravity("stiff-flop-2016", NO_GRAVITY);
    let pairs = [
        (
            triad_arm(&ARM3, NO_GRAVITY),
            triad_arm(&scaled_mods, NO_GRAVITY),
        ),
        (
            arm_from(&chord),
            arm_from(&map_key(&chord, "youngs_modulus_kpa", |e| k * e)),
        ),
    ];
    for (soft, stiff) in &pairs {
        let name = soft.robot().name().to_string();
        run_cases(
            &format!("E scaling, {name}"),
            16,
            proptest::collection::vec(raw_q(), soft.module_count()),
            |raw| {
                let qs = qs_of(soft, &raw);
                let a = soft.inverse_statics_q(&qs, &Loads::none()).map_err(fail)?;
                let b = stiff.inverse_statics_q(&qs, &Loads::none()).map_err(fail)?;
                for (ma, mb) in a.modules.iter().zip(&b.modules) {
                    let scale = ma.pressures_pa.iter().fold(0.0f64, |s, p| s.max(p.abs()));
                    for c in 0..3 {
                        prop_assert!(
                            (mb.pressures_pa[c] - k * ma.pressures_pa[c]).abs()
                                <= 1e-12 * k * scale,
                            "{:?} vs {:?}",
                            mb.pressures_pa,
                            ma.pressures_pa
                        );
                    }
                }
                Ok(())
            },
        );
    }
    let (soft, stiff) = &pairs[0];
    let p = [[6e3, 2e3, 4e3], [3e3, 7e3, 1e3], [2e3, 2e3, 8e3]];
    let p3: Vec<[f64; 3]> = p.iter().map(|t| t.map(|x| k * x)).collect();
    let a = soft
        .forward_statics(&p, &Loads::none(), &ForwardOptions::default())
        .unwrap();
    let b = stiff
        .forward_statics(&p3, &Loads::none(), &ForwardOptions::default())
        .unwrap();
    assert!(a.converged && b.converged);
    for n in 0..3 {
        assert!(dist(a.tips_world_m[n], b.tips_world_m[n]) < 1e-12);
    }
}

/// Equilibrium under point forces: the forward solution is a stationary point of the total
/// potential. Its gradient by central differences of `arm.potential` (no AD involved) must vanish
/// to 1e-7 of the generalised force of the point forces alone (in joules, see [`in_joules`]); and
/// the forces matter (they move the tip by more than a millimetre).
#[test]
fn tip_force_equilibrium_is_stationary_under_virtual_work() {
    let arm = triad_arm(&ARM3, UPRIGHT);
    let p = [[6e3, 2e3, 4e3], [3e3, 7e3, 1e3], [2e3, 2e3, 8e3]];
    let loads = Loads {
        forces: vec![
            PointForce {
                module: 2,
                point_tip_m: [0.0, 0.002, 0.001],
                force_world_n: [0.03, -0.02, 0.04],
            },
            PointForce {
                module: 0,
                point_tip_m: [0.004, 0.0, 0.0],
                force_world_n: [0.0, 0.0, -0.02],
            },
        ],
        moments: vec![],
    };
    let sol = arm
        .forward_statics(&p, &loads, &ForwardOptions::default())
        .unwrap();
    assert!(sol.converged, "{}", sol.termination);
    let qs = q_vecs(&sol);
    let grad = in_joules(
        &arm,
        &fd_gradient(&arm, &qs, |q| arm.potential(q, &p, &loads)),
    );
    let force_term = in_joules(
        &arm,
        &fd_gradient(&arm, &qs, |q| {
            arm.loads_potential(q, &loads) - arm.loads_potential(q, &Loads::none())
        }),
    );
    println!(
        "tip force: |∂Π/∂Q|_FD = {:e} J, generalised force of the point forces {:e} J",
        grad.amax(),
        force_term.amax()
    );
    assert!(
        grad.amax() <= 1e-7 * force_term.amax(),
        "{grad} vs {force_term}"
    );
    let unloaded = arm
        .forward_statics(&p, &Loads::none(), &ForwardOptions::default())
        .unwrap();
    assert!(dist(unloaded.tips_world_m[2], sol.tips_world_m[2]) > 1e-3);
}

/// Tip moments (MODEL.md §5): the library's residual equals central differences of the potential
/// minus the virtual work of the moments, `Q_i = M·ω_i` with `[ω_i]× = (∂R/∂q_i)Rᵀ` and R the
/// world rotation of the loaded tip frame from `ArmFrames` (relative 1e-7 in joules), at random
/// poses; and at the forward equilibrium under the moments that residual vanishes.
#[test]
fn tip_moment_residual_matches_virtual_work_of_the_rotation() {
    let arm = triad_arm(&ARM3, UPRIGHT);
    let p = [[6e3, 2e3, 4e3], [3e3, 7e3, 1e3], [2e3, 2e3, 8e3]];
    let loads = Loads {
        forces: vec![PointForce {
            module: 1,
            point_tip_m: [0.001, 0.0, 0.002],
            force_world_n: [-0.01, 0.0, 0.02],
        }],
        moments: vec![
            TipMoment {
                module: 2,
                moment_world_nm: [2e-3, -1e-3, 1.5e-3],
            },
            TipMoment {
                module: 0,
                moment_world_nm: [0.0, 5e-4, -1e-3],
            },
        ],
    };
    let only_moments = Loads {
        forces: vec![],
        moments: loads.moments.clone(),
    };
    run_cases(
        "tip moment residual",
        12,
        proptest::collection::vec(raw_q(), 3),
        |raw| {
            let qs = qs_of(&arm, &raw);
            let got = in_joules(&arm, &arm.residual(&qs, &p, &loads));
            let want = in_joules(&arm, &residual_fd(&arm, &qs, &p, &loads));
            prop_assert!(
                (&got - &want).amax() <= 1e-7 * want.amax(),
                "residual {} vs FD {}",
                got,
                want
            );
            // The moment part alone: r(with moments) − r(without) = −Q_M.
            let qm_lib = in_joules(
                &arm,
                &(arm.residual(&qs, &p, &Loads::none()) - arm.residual(&qs, &p, &only_moments)),
            );
            let qm_fd = in_joules(&arm, &moment_forces_fd(&arm, &qs, &only_moments));
            prop_assert!(
                (&qm_lib - &qm_fd).amax() <= 1e-7 * qm_fd.amax(),
                "moment forces {} vs FD {}",
                qm_lib,
                qm_fd
            );
            Ok(())
        },
    );
    let sol = arm
        .forward_statics(&p, &loads, &ForwardOptions::default())
        .unwrap();
    assert!(sol.converged, "{}", sol.termination);
    let qs = q_vecs(&sol);
    let r = in_joules(&arm, &residual_fd(&arm, &qs, &p, &loads));
    let qm = in_joules(&arm, &moment_forces_fd(&arm, &qs, &loads));
    assert!(r.amax() <= 1e-7 * qm.amax(), "{r} vs {qm}");
}

/// The ladder of physics checks: an N-module arm with only module 1 pressurised and massless distal
/// modules is the one-module arm: module 1's pose (forward) and pressures (inverse) are those of
/// the arm made of module 1 alone, and the distal modules stay straight at rest length with zero
/// pressure. Gravity on (module 1 and its tip body have mass).
#[test]
fn one_active_module_with_massless_distal_modules_is_the_one_module_arm() {
    let massless = |m: &Mod| Mod {
        mass_g: 0.0,
        tip: None,
        ..*m
    };
    let long = triad_arm(&[ARM3[0], massless(&ARM3[1]), massless(&ARM3[2])], UPRIGHT);
    let single = triad_arm(&ARM3[..1], UPRIGHT);
    // Δp ≈ 25 kPa bends this module by ~0.1 rad (θ = 0.5 needs ~150 kPa).
    let p1 = [30e3, 5e3, 15e3];
    let fl = long
        .forward_statics(
            &[p1, [0.0; 3], [0.0; 3]],
            &Loads::none(),
            &ForwardOptions::default(),
        )
        .unwrap();
    let fs = single
        .forward_statics(&[p1], &Loads::none(), &ForwardOptions::default())
        .unwrap();
    assert!(fl.converged && fs.converged);
    assert!(dist(fl.tips_world_m[0], fs.tips_world_m[0]) < 1e-12);
    assert!((Vec3::from(fl.q[0]) - Vec3::from(fs.q[0])).norm() < 1e-12);
    assert!(
        fs.q[0][0].hypot(fs.q[0][1]) > 0.05,
        "module 1 should bend: {:?}",
        fs.q[0]
    );
    for n in 1..3 {
        let rest = Vec3::new(0.0, 0.0, long.robot().modules()[n].length_m());
        assert!((Vec3::from(fl.q[n]) - rest).norm() < 1e-12, "{:?}", fl.q[n]);
    }

    // Inverse, closed and chord sections.
    let chord_long = arm_from(
        &builtin_toml("stiff-flop-2016")
            .unwrap()
            .replace("weight_n = 0.1962", "weight_n = 0.0"),
    );
    assert_eq!(chord_long.robot().modules()[1].mass_kg(), 0.0);
    // The first module alone, from the same description (a Robot is built only from one).
    let chord_single = {
        let mut spec = RobotSpec::from_toml_str(
            &builtin_toml("stiff-flop-2016")
                .unwrap()
                .replace("weight_n = 0.1962", "weight_n = 0.0"),
            "t",
        )
        .unwrap();
        spec.modules.truncate(1);
        Arm::from_description(Robot::from_spec(&spec, "t").unwrap()).unwrap()
    };
    for (long, single) in [(&long, &single), (&chord_long, &chord_single)] {
        let q1 = Arc {
            kappa_per_m: 12.0,
            phi_rad: 2.0,
            length_m: 1.07 * long.robot().modules()[0].length_m(),
        }
        .to_q();
        let mut qs = rest_pose(long, 1.0);
        qs[0] = q1;
        let il = long.inverse_statics_q(&qs, &Loads::none()).unwrap();
        let is = single.inverse_statics_q(&[q1], &Loads::none()).unwrap();
        let scale = is.modules[0]
            .pressures_pa
            .iter()
            .fold(0.0f64, |s, p| s.max(p.abs()));
        for k in 0..3 {
            assert!(
                (il.modules[0].pressures_pa[k] - is.modules[0].pressures_pa[k]).abs()
                    <= 1e-12 * scale
            );
        }
        for m in &il.modules[1..] {
            assert!(
                m.pressures_pa.iter().all(|p| p.abs() < 1e-9),
                "{:?}",
                m.pressures_pa
            );
        }
    }
}

/// Gravity on/off in symmetric poses: a straight arm along the gravity line (upright triad and
/// stiff-flop-2016, hanging stiff-flop-module) needs equal pressures on its three channels, and
/// gravity adds exactly the weight it carries divided by the pressure area:
/// `Δp_n = −g_y (m_n/2 + Σ_{k>n} m_k + Σ_{k≥n} tip masses) / Σ_j dv_C,j/dl` (relative 1e-9).
#[test]
fn gravity_on_a_straight_arm_along_its_axis_needs_equal_pressures() {
    let cases = [
        (triad_toml(&ARM3, UPRIGHT), triad_toml(&ARM3, NO_GRAVITY)),
        (
            builtin_toml("stiff-flop-2016").unwrap().to_string(),
            builtin_with_gravity("stiff-flop-2016", NO_GRAVITY),
        ),
        (
            builtin_toml("stiff-flop-module").unwrap().to_string(),
            builtin_with_gravity("stiff-flop-module", NO_GRAVITY),
        ),
    ];
    for (with, without) in &cases {
        let (with, without) = (arm_from(with), arm_from(without));
        let robot = with.robot();
        let g_y = robot.gravity_m_s2()[1];
        for lambda in [1.0, 1.08] {
            let qs = rest_pose(&with, lambda);
            let pg = with.inverse_statics_q(&qs, &Loads::none()).unwrap();
            let p0 = without.inverse_statics_q(&qs, &Loads::none()).unwrap();
            for n in 0..qs.len() {
                let p = pg.modules[n].pressures_pa;
                for k in 1..3 {
                    assert!(
                        (p[k] - p[0]).abs() <= 1e-12 * p[0].abs(),
                        "{} module {}: {p:?}",
                        robot.name(),
                        n + 1
                    );
                }
                let carried: f64 = 0.5 * robot.modules()[n].mass_kg()
                    + robot.modules()[n + 1..]
                        .iter()
                        .map(|m| m.mass_kg())
                        .sum::<f64>()
                    + robot.modules()[n..]
                        .iter()
                        .flat_map(|m| m.tip_bodies())
                        .map(|b| b.mass_kg())
                        .sum::<f64>();
                let area: f64 = with
                    .module_energies(n, &qs[n])
                    .unwrap()
                    .dvc_dl_m2
                    .iter()
                    .sum();
                let want = -g_y * carried / area;
                let got = p[0] - p0.modules[n].pressures_pa[0];
                assert!(
                    (got - want).abs() <= 1e-9 * want.abs(),
                    "{} module {} λ {lambda}: Δp = {got} Pa, weight/area = {want} Pa",
                    robot.name(),
                    n + 1
                );
            }
        }
    }
}

// ------------------------------------------------------------------------- exact Jacobian

/// `arm.residual_jacobian` (AD Hessian of Π minus ∂Q_M/∂Q) against central differences of
/// `arm.residual` (step 1e-6 in Θ, 1e-6·l_i in l), in joules, relative 1e-6 of the largest entry;
/// at random poses including the straight one, with and without loads and moments.
fn jacobian_matches_differences(name: &str, arm: &Arm, cases: u32, max_pa: f64) {
    let nmod = arm.module_count();
    let loaded = Loads {
        forces: vec![PointForce {
            module: nmod - 1,
            point_tip_m: [0.003, 0.002, -0.001],
            force_world_n: [0.02, -0.03, 0.01],
        }],
        moments: vec![
            TipMoment {
                module: nmod - 1,
                moment_world_nm: [1.5e-3, -1e-3, 2e-3],
            },
            TipMoment {
                module: 0,
                moment_world_nm: [-1e-3, 0.0, 5e-4],
            },
        ],
    };
    run_cases(
        name,
        cases,
        (
            proptest::collection::vec(raw_q(), nmod),
            proptest::collection::vec(prop::array::uniform3(0.0..=max_pa), nmod),
        ),
        |(raw, p)| {
            let qs = qs_of(arm, &raw);
            for loads in [&Loads::none(), &loaded] {
                let k = arm.residual_jacobian(&qs, &p, loads);
                let mut fd = DMatrix::zeros(3 * nmod, 3 * nmod);
                for n in 0..nmod {
                    for i in 0..3 {
                        let h = step(arm, n, i, 1e-6);
                        let col = (arm.residual(&perturbed(&qs, n, i, h), &p, loads)
                            - arm.residual(&perturbed(&qs, n, i, -h), &p, loads))
                            / (2.0 * h);
                        fd.set_column(3 * n + i, &col);
                    }
                }
                let (k, fd) = (jacobian_in_joules(arm, &k), jacobian_in_joules(arm, &fd));
                let err = (&k - &fd).amax();
                prop_assert!(
                    err <= 1e-6 * fd.amax(),
                    "{} moments: |K − K_FD| = {:e} of {:e}\nK = {}K_FD = {}",
                    if loads.has_moments() {
                        "with"
                    } else {
                        "without"
                    },
                    err,
                    fd.amax(),
                    k,
                    fd
                );
            }
            Ok(())
        },
    );
}

#[test]
fn residual_jacobian_matches_differences_two_modules_closed() {
    let mut mods = ARM3;
    mods[1].tip = Some((4.0, [1.5, 4.0, -0.5])); // off-axis tip body
    jacobian_matches_differences(
        "Jacobian, 2-module closed",
        &triad_arm(&mods[..2], UPRIGHT),
        16,
        2e4,
    );
}

#[test]
fn residual_jacobian_matches_differences_three_modules_closed() {
    let mut mods = ARM3;
    mods[2].tip = Some((4.0, [1.5, 4.0, -0.5]));
    jacobian_matches_differences(
        "Jacobian, 3-module closed",
        &triad_arm(&mods, UPRIGHT),
        12,
        2e4,
    );
}

#[test]
fn residual_jacobian_matches_differences_chord_stiff_flop_2016() {
    jacobian_matches_differences(
        "Jacobian, stiff-flop-2016",
        &builtin("stiff-flop-2016"),
        6,
        4e3,
    );
}

// ------------------------------------------------------------ convergence over 0–100 kPa

/// Forward statics from the straight pose for random channel pressures in 0–100 kPa. A result
/// reported as converged must be one: its residual, recomputed here, is at most the tolerance
/// times the force scale max_n E_n·A_n, and the pose is inside the model's domain. A result not
/// converged must say so with a termination reason. Returns (converged, total).
fn forward_over_the_pressure_range(
    name: &str,
    arm: &Arm,
    cases: u32,
    options: &ForwardOptions,
) -> (usize, usize) {
    let force_scale = arm
        .robot()
        .modules()
        .iter()
        .map(|m| m.youngs_modulus_pa() * m.section().area_m2())
        .fold(0.0, f64::max);
    let tol = options.tolerance * force_scale;
    let converged = Cell::new(0usize);
    let total = Cell::new(0usize);
    let reasons = std::cell::RefCell::new(Vec::new());
    run_cases(
        name,
        cases,
        proptest::collection::vec(prop::array::uniform3(0.0..=1e5f64), arm.module_count()),
        |p| {
            let sol = match arm.forward_statics(&p, &Loads::none(), options) {
                Ok(sol) => sol,
                // A domain error is an honest answer too (the start is the straight pose, which
                // is in the domain, so none is expected).
                Err(StaticsError::Domain(e)) => {
                    total.set(total.get() + 1);
                    reasons.borrow_mut().push(format!("domain error: {e}"));
                    return Ok(());
                }
                Err(e) => return Err(fail(e)),
            };
            let qs = q_vecs(&sol);
            for (n, q) in qs.iter().enumerate() {
                // The solver only accepts steps that stay in the domain.
                prop_assert!(
                    arm.check_module(n, q).is_ok(),
                    "{:?}",
                    arm.check_module(n, q)
                );
            }
            let r = arm.residual(&qs, &p, &Loads::none()).amax();
            prop_assert!(
                (r - sol.residual).abs() <= 1e-12 * r.max(tol),
                "reported residual {:e}, recomputed {:e}",
                sol.residual,
                r
            );
            prop_assert_eq!(sol.converged, sol.termination == Termination::Converged);
            prop_assert!(sol.min_eigenvalue.is_finite());
            if sol.converged {
                prop_assert!(
                    r <= tol,
                    "converged with residual {:e} > {:e} for p = {:?}",
                    r,
                    tol,
                    p
                );
                converged.set(converged.get() + 1);
                let theta = sol.arcs.iter().map(|a| a.kappa_per_m * a.length_m);
                let stretch = sol
                    .arcs
                    .iter()
                    .zip(arm.robot().modules())
                    .map(|(a, m)| a.length_m / m.length_m());
                reasons.borrow_mut().push(format!(
                    "converged in {} iterations: p = {:.1?} kPa, θ = {:.3?}, λ = {:.3?}, min eigenvalue {:.3e} N/m",
                    sol.iterations,
                    p.iter().map(|t| t.map(|x| x / 1e3)).collect::<Vec<_>>(),
                    theta.collect::<Vec<_>>(),
                    stretch.collect::<Vec<_>>(),
                    sol.min_eigenvalue
                ));
            } else {
                reasons.borrow_mut().push(format!(
                    "not converged: {} after {} iterations, residual {:.3e} N",
                    sol.termination, sol.iterations, sol.residual
                ));
            }
            total.set(total.get() + 1);
            Ok(())
        },
    );
    println!(
        "{name}: {} of {} random pressure sets in 0–100 kPa converged from the straight pose",
        converged.get(),
        total.get()
    );
    for r in reasons.borrow().iter() {
        println!("  {r}");
    }
    (converged.get(), total.get())
}

#[test]
fn forward_converges_over_0_to_100_kpa_stiff_flop_module() {
    let (ok, total) = forward_over_the_pressure_range(
        "stiff-flop-module",
        &builtin("stiff-flop-module"),
        32,
        &ForwardOptions::default(),
    );
    assert_eq!(
        ok, total,
        "every pressure in 0–100 kPa must converge on stiff-flop-module"
    );
}

#[test]
fn forward_over_0_to_100_kpa_never_claims_false_convergence_stiff_flop_2016() {
    // E ≈ 17 kPa (Table 1, MODEL.md E14): most of 0–100 kPa lies far beyond this arm's domain, and
    // Newton then runs against the domain guard.
    forward_over_the_pressure_range(
        "stiff-flop-2016",
        &builtin("stiff-flop-2016"),
        32,
        &ForwardOptions::default(),
    );
    // The low end of the range must converge.
    let arm = builtin("stiff-flop-2016");
    let sol = arm
        .forward_statics(
            &[[2e3, 1e3, 0.0], [0.0, 1.5e3, 3e3]],
            &Loads::none(),
            &ForwardOptions::default(),
        )
        .unwrap();
    assert!(
        sol.converged && sol.iterations <= 8,
        "{} in {}",
        sol.termination,
        sol.iterations
    );
}

// -------------------------------------------------------------------- unstable equilibria

/// A tall soft upright arm under gravity buckles: its straight equilibrium (which Newton finds
/// from the straight start, by symmetry) has a negative stiffness eigenvalue and is flagged
/// unstable; the same arm hanging, or made stiffer, is stable. Euler's estimate for the tip load
/// alone, π²(4/3)EI/(4L²) ≈ 0.04 N at E = 5 kPa, is below the 0.1 N tip weight; at 200 kPa ≈ 1.5 N.
#[test]
fn a_tall_soft_upright_arm_is_flagged_unstable() {
    let tall = |e_kpa: f64| -> Vec<Mod> {
        (0..3)
            .map(|n| Mod {
                length_mm: 40.0,
                e_kpa,
                mass_g: 5.0,
                twist_deg: 0.0,
                tip: (n == 2).then_some((10.0, [0.0, 0.0, 0.0])),
            })
            .collect()
    };
    let zero = [[0.0; 3]; 3];
    let solve = |mods: &[Mod], g: [f64; 3]| {
        let arm = triad_arm(mods, g);
        let sol = arm
            .forward_statics(&zero, &Loads::none(), &ForwardOptions::default())
            .unwrap();
        assert!(sol.converged, "{}", sol.termination);
        for q in &sol.q {
            assert!(q[0].hypot(q[1]) < 1e-12, "straight by symmetry: {q:?}");
        }
        // The flag agrees with the Jacobian at the solution.
        let k = arm.residual_jacobian(&q_vecs(&sol), &zero, &Loads::none());
        assert!((arm.min_stiffness_eigenvalue(&k) - sol.min_eigenvalue).abs() < 1e-9);
        sol
    };
    // Independent of AD and of the channel-length map: the Hessian of Π by second differences,
    // in joules. Its inertia (signs of the eigenvalues) is that of the stiffness in any coordinates.
    let fd_min_eigenvalue = |mods: &[Mod], g: [f64; 3], sol: &ForwardSolution| {
        let arm = triad_arm(mods, g);
        let qs = q_vecs(sol);
        let pi = |q: &[Vec3<f64>]| arm.potential(q, &zero, &Loads::none());
        let n = 3 * qs.len();
        let mut h = DMatrix::zeros(n, n);
        for a in 0..n {
            for b in 0..n {
                let (da, db) = (
                    step(&arm, a / 3, a % 3, 1e-4),
                    step(&arm, b / 3, b % 3, 1e-4),
                );
                let at = |sa: f64, sb: f64| {
                    let mut q = perturbed(&qs, a / 3, a % 3, sa * da);
                    q[b / 3][b % 3] += sb * db;
                    pi(&q)
                };
                h[(a, b)] = (at(1.0, 1.0) - at(1.0, -1.0) - at(-1.0, 1.0) + at(-1.0, -1.0))
                    / (4.0 * da * db);
            }
        }
        let h = jacobian_in_joules(&arm, &h);
        ((&h + h.transpose()) * 0.5).symmetric_eigenvalues().min()
    };
    let upright = solve(&tall(5.0), UPRIGHT);
    assert!(fd_min_eigenvalue(&tall(5.0), UPRIGHT, &upright) < 0.0);
    println!(
        "tall soft upright arm: min eigenvalue {} N/m",
        upright.min_eigenvalue
    );
    assert!(upright.min_eigenvalue < 0.0 && !upright.stable());
    let hanging = solve(&tall(5.0), HANGING);
    assert!(hanging.min_eigenvalue > 0.0 && hanging.stable());
    assert!(fd_min_eigenvalue(&tall(5.0), HANGING, &hanging) > 0.0);
    let stiff = solve(&tall(200.0), UPRIGHT);
    assert!(stiff.min_eigenvalue > 0.0 && stiff.stable());
    assert!(fd_min_eigenvalue(&tall(200.0), UPRIGHT, &stiff) > 0.0);
}

// ------------------------------------------------------------------------------ bad input

fn domain_quantity(r: Result<impl Debug, StaticsError>) -> (Option<usize>, String, String) {
    match r {
        Err(StaticsError::Domain(e)) => (
            e.module.map(ModuleIndex::index),
            e.quantity.clone(),
            e.to_string(),
        ),
        other => panic!("expected a domain error, got {other:?}"),
    }
}

#[test]
fn wrong_module_counts_are_refused() {
    let arm = triad_arm(&ARM3[..2], UPRIGHT);
    let none = Loads::none();
    let opts = ForwardOptions::default();
    let count = |e: Result<(), StaticsError>| match e {
        Err(StaticsError::ModuleCount { expected: 2, got }) => got,
        other => panic!("expected ModuleCount, got {other:?}"),
    };
    assert_eq!(
        count(arm.forward_statics(&[[0.0; 3]], &none, &opts).map(|_| ())),
        1
    );
    assert_eq!(
        count(
            arm.forward_statics(&[[0.0; 3]; 3], &none, &opts)
                .map(|_| ())
        ),
        3
    );
    assert_eq!(
        count(arm.inverse_statics(&[[0.0, 0.02, 0.0]], &none).map(|_| ())),
        1
    );
    assert_eq!(count(arm.inverse_statics(&[], &none).map(|_| ())), 0);
    assert_eq!(
        count(
            arm.inverse_statics_q(&rest_pose(&triad_arm(&ARM3, UPRIGHT), 1.0), &none)
                .map(|_| ())
        ),
        3
    );
    let start = ForwardOptions {
        start: Some(vec![[0.0, 0.0, 0.02]]),
        ..ForwardOptions::default()
    };
    assert_eq!(
        count(
            arm.forward_statics(&[[0.0; 3]; 2], &none, &start)
                .map(|_| ())
        ),
        1
    );
}

/// Each input error of the statics names the module at fault: the second of two here, whose
/// 0-based index is 1 and whose message says `module 2` (the message starts with it, so that
/// `module 1` or `module 3` cannot pass).
#[test]
fn statics_errors_name_the_module_at_fault() {
    let arm = triad_arm(&ARM3[..2], UPRIGHT);
    let none = Loads::none();
    let opts = ForwardOptions::default();
    let second = ModuleIndex::new(1);
    let expect = |e: StaticsError, text: &str| {
        let module = match &e {
            StaticsError::NotFinite { module, .. } => Some(*module),
            StaticsError::Domain(d) => d.module,
            other => panic!("unexpected error {other:?}"),
        };
        assert_eq!(module, Some(second), "{e}");
        assert!(e.to_string().starts_with(text), "{e}");
    };
    expect(
        arm.forward_statics(&[[0.0; 3], [0.0, f64::NAN, 0.0]], &none, &opts)
            .unwrap_err(),
        "module 2: pressure is not a finite number",
    );
    let mut tips = tracked_points(&arm, &rest_pose(&arm, 1.0));
    tips[1][0] = f64::INFINITY;
    expect(
        arm.inverse_statics(&tips, &none).unwrap_err(),
        "module 2: tip position is not a finite number",
    );
    tips[1][0] = 1e300;
    expect(
        arm.inverse_statics(&tips, &none).unwrap_err(),
        "module 2: tip position [m] = 1.000000e300",
    );
    let mut qs = rest_pose(&arm, 1.0);
    qs[1][2] = -0.01;
    expect(arm.inverse_statics_q(&qs, &none).unwrap_err(), "module 2: ");
    let start = ForwardOptions {
        start: Some(vec![[0.0, 0.0, 0.02], [f64::NAN, 0.0, 0.025]]),
        ..ForwardOptions::default()
    };
    expect(
        arm.forward_statics(&[[0.0; 3]; 2], &none, &start)
            .unwrap_err(),
        "module 2: start configuration q is not a finite number",
    );
}

#[test]
fn non_finite_inputs_are_refused() {
    let arm = triad_arm(&ARM3[..2], UPRIGHT);
    let none = Loads::none();
    let opts = ForwardOptions::default();
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        match arm.forward_statics(&[[0.0; 3], [1e3, bad, 0.0]], &none, &opts) {
            Err(StaticsError::NotFinite { module, what }) if module.number() == 2 => {
                assert!(what.contains("pressure"))
            }
            other => panic!("expected NotFinite, got {other:?}"),
        }
        let tips = tracked_points(&arm, &rest_pose(&arm, 1.0));
        let mut bad_tips = tips.clone();
        bad_tips[0][2] = bad;
        match arm.inverse_statics(&bad_tips, &none) {
            Err(StaticsError::NotFinite { module, what }) if module.number() == 1 => {
                assert!(what.contains("tip"))
            }
            other => panic!("expected NotFinite, got {other:?}"),
        }
        // A non-finite configuration is outside the domain.
        let mut qs = rest_pose(&arm, 1.0);
        qs[1][0] = bad;
        let (module, quantity, _) = domain_quantity(arm.inverse_statics_q(&qs, &none));
        assert_eq!((module, quantity.as_str()), (Some(1), "q"));
        let start = ForwardOptions {
            start: Some(vec![[0.0, 0.0, 0.02], [bad, 0.0, 0.025]]),
            ..ForwardOptions::default()
        };
        assert!(arm.forward_statics(&[[0.0; 3]; 2], &none, &start).is_err());
        // Non-finite loads.
        let loads = Loads {
            forces: vec![PointForce {
                module: 0,
                point_tip_m: [0.0; 3],
                force_world_n: [bad, 0.0, 0.0],
            }],
            moments: vec![],
        };
        assert!(matches!(
            arm.forward_statics(&[[0.0; 3]; 2], &loads, &opts),
            Err(StaticsError::Loads(_))
        ));
        let loads = Loads {
            forces: vec![],
            moments: vec![TipMoment {
                module: 1,
                moment_world_nm: [0.0, bad, 0.0],
            }],
        };
        assert!(matches!(
            arm.inverse_statics(&tips, &loads),
            Err(StaticsError::Loads(_))
        ));
    }
}

#[test]
fn unreachable_poses_are_domain_errors_naming_the_quantity() {
    let arm = triad_arm(&ARM3[..2], UPRIGHT);
    let none = Loads::none();
    let rest_tips = tracked_points(&arm, &rest_pose(&arm, 1.0));

    // A tip on the module axis below its base needs θ = 2π.
    let mut tips = rest_tips.clone();
    tips[0] = [0.0, -0.01, 0.0];
    let (module, quantity, message) = domain_quantity(arm.inverse_statics(&tips, &none));
    assert_eq!((module, quantity.as_str()), (Some(0), "θ"));
    assert!(
        message.starts_with("module 1: θ") && message.contains("2π"),
        "{message}"
    );

    // The base itself: no pose puts the tip there.
    tips[0] = [0.0, 0.0, 0.0];
    let (_, quantity, _) = domain_quantity(arm.inverse_statics(&tips, &none));
    assert!(quantity.contains("tip distance"), "{quantity}");

    // θ ≥ 2π given as a configuration.
    let mut qs = rest_pose(&arm, 1.0);
    qs[1] = Vec3::new(2.0 * PI + 0.1, 0.0, 0.5);
    let (module, quantity, _) = domain_quantity(arm.inverse_statics_q(&qs, &none));
    assert_eq!((module, quantity.as_str()), (Some(1), "θ"));

    // Beyond the fold limit κ r_So ≥ λ1/2 (θ ≥ l λ1/(2 r_So) = 0.7092 at l = l_i = 20 mm), given as a
    // configuration and as the tip position of that configuration.
    let over = Vec3::new(0.75 * 0.6f64.cos(), 0.75 * 0.6f64.sin(), 0.02);
    let mut qs = rest_pose(&arm, 1.0);
    qs[0] = over;
    let (module, quantity, message) = domain_quantity(arm.inverse_statics_q(&qs, &none));
    assert_eq!((module, quantity.as_str()), (Some(0), "κ·r_So"));
    assert!(message.contains("λ1/2"), "{message}");
    let (module, quantity, _) =
        domain_quantity(arm.inverse_statics(&tracked_points(&arm, &qs), &none));
    assert_eq!((module, quantity.as_str()), (Some(0), "κ·r_So"));
    // The same on module 2 (l_i = 25 mm: limit θ = 0.8865).
    let mut qs = rest_pose(&arm, 1.0);
    qs[1] = Vec3::new(0.0, -0.9, 0.025);
    let (module, quantity, _) =
        domain_quantity(arm.inverse_statics(&tracked_points(&arm, &qs), &none));
    assert_eq!((module, quantity.as_str()), (Some(1), "κ·r_So"));
    // Just inside the limit it is fine.
    qs[1] = Vec3::new(0.0, -0.88, 0.025);
    assert!(arm
        .inverse_statics(&tracked_points(&arm, &qs), &none)
        .is_ok());

    // A chamber-level limit: stiff-flop-2016 module 2 (γ0 = 80.7°) has dv_C/dl ≤ 0 beyond
    // λ1 = 1/(√3 cos γ0) ≈ 3.57.
    let chord = builtin("stiff-flop-2016");
    let mut qs = rest_pose(&chord, 1.0);
    qs[1][2] *= 3.7;
    let (module, quantity, _) = domain_quantity(chord.inverse_statics_q(&qs, &none));
    assert_eq!(module, Some(1));
    assert!(
        quantity.contains("dv_C/dl") && quantity.contains("chamber"),
        "{quantity}"
    );

    // A tracked point (marker 14.5 mm beyond the tip of stiff-flop-module) that no pose reaches:
    // 1 mm above the base.
    let marked = builtin("stiff-flop-module");
    let r = marked.inverse_statics(&[[0.0, 0.001, 0.0]], &none);
    let (module, quantity, _) = domain_quantity(r);
    assert_eq!(module, Some(0));
    println!("unreachable marker: {quantity}");

    // A warm start outside the domain is refused, not iterated from.
    let start = ForwardOptions {
        start: Some(vec![[over[0], over[1], over[2]], [0.0, 0.0, 0.025]]),
        ..ForwardOptions::default()
    };
    let (module, quantity, _) = domain_quantity(arm.forward_statics(&[[0.0; 3]; 2], &none, &start));
    assert_eq!((module, quantity.as_str()), (Some(0), "κ·r_So"));
}

#[test]
fn loads_on_a_missing_module_are_refused() {
    let arm = triad_arm(&ARM3[..2], UPRIGHT);
    let tips = tracked_points(&arm, &rest_pose(&arm, 1.0));
    let force = Loads {
        forces: vec![PointForce {
            module: 2,
            point_tip_m: [0.0; 3],
            force_world_n: [0.0, 0.0, 0.01],
        }],
        moments: vec![],
    };
    let moment = Loads {
        forces: vec![],
        moments: vec![TipMoment {
            module: 7,
            moment_world_nm: [0.0, 0.0, 1e-3],
        }],
    };
    for loads in [&force, &moment] {
        for r in [
            arm.inverse_statics(&tips, loads).map(|_| ()),
            arm.inverse_statics_q(&rest_pose(&arm, 1.0), loads)
                .map(|_| ()),
            arm.forward_statics(&[[0.0; 3]; 2], loads, &ForwardOptions::default())
                .map(|_| ()),
        ] {
            match r {
                Err(e @ StaticsError::Loads(_)) => {
                    assert!(e.to_string().contains("robot has 2"), "{e}")
                }
                other => panic!("expected Loads, got {other:?}"),
            }
        }
    }
}

/// Absurd pressures are an honest non-convergence (or a domain error), never a panic or a NaN pose.
#[test]
fn absurd_pressures_do_not_panic() {
    let arm = triad_arm(&ARM3[..2], UPRIGHT);
    let options = ForwardOptions {
        max_iterations: 10,
        ..ForwardOptions::default()
    };
    for p in [1e9, -1e9, 1e300] {
        match arm.forward_statics(&[[p, 0.0, 0.0], [0.0, p, p]], &Loads::none(), &options) {
            Ok(sol) => {
                assert!(!sol.converged, "p = {p}: {:?}", sol);
                assert!(sol.q.iter().flatten().all(|v| v.is_finite()));
                for (n, q) in q_vecs(&sol).iter().enumerate() {
                    assert!(arm.check_module(n, q).is_ok());
                }
            }
            Err(e) => assert!(matches!(e, StaticsError::Domain(_)), "{e}"),
        }
    }
}

/// A Yeoh material (C2 = 0.3 E, C3 = 0.05 E; body and chamber walls) in both sections: forward
/// statics of the inverse closes, as for the neo-Hookean body (the statics take the material's
/// energy through the generic path).
#[test]
fn forward_of_inverse_closes_with_a_yeoh_body() {
    let yeoh = |arm: Arm| {
        let mut robot = arm.robot().clone();
        for (n, m) in arm.robot().modules().iter().enumerate() {
            let yeoh = softarm::material::Material::Yeoh {
                c2_pa: 0.3 * m.youngs_modulus_pa(),
                c3_pa: 0.05 * m.youngs_modulus_pa(),
            };
            robot = robot
                .with_material(softarm::ModuleIndex::new(n), yeoh)
                .unwrap();
        }
        Arm::from_description(robot).unwrap()
    };
    pose_round_trips(
        "2-module closed, Yeoh",
        &yeoh(triad_arm(&ARM3[..2], UPRIGHT)),
        12,
        &some_loads(2),
    );
    pose_round_trips(
        "stiff-flop-2016 (chord), Yeoh",
        &yeoh(builtin("stiff-flop-2016")),
        12,
        &Loads::none(),
    );
}

/// With a Yeoh material the body and the chamber walls are Yeoh: the f64 first-order path
/// (`elastic_energy_gradient`: the closed section's f64 gradient and the walls' closed-form
/// derivative) equals AD of the generic definition (second-order duals, which take neither), and
/// the energy exceeds the neo-Hookean one away from rest in the walls as in the body.
#[test]
fn yeoh_elastic_gradient_fast_path_equals_ad_of_the_definition() {
    let neo = triad_arm(&ARM3[..2], UPRIGHT);
    let arm = with_material_everywhere(&neo, |e| softarm::material::Material::Yeoh {
        c2_pa: 0.3 * e,
        c3_pa: 0.05 * e,
    });
    elastic_gradient_equals_ad_at_sample_poses(&arm, |n, q, theta| {
        if theta > 0.0 {
            let e = arm.module_energies(n, q).unwrap();
            let e0 = neo.module_energies(n, q).unwrap();
            assert!(e.w_s_j > e0.w_s_j);
            for (wc, wc0) in e.w_c_j.iter().zip(&e0.w_c_j) {
                assert!(wc > wc0, "module {n}: W_C {wc} vs neo-Hookean {wc0}");
            }
        }
    });
}

/// At three poses per module (straight at rest, two bends), `elastic_energy_gradient` equals
/// second-order AD of `elastic_energy` (the generic definition) to 1e-12: the energy relative, the
/// gradient relative and floored at rest (g = 0) by the Hessian times a strain of 1e-3. Then
/// `more(n, q, θ)` for the material's own checks.
fn elastic_gradient_equals_ad_at_sample_poses(
    arm: &Arm,
    mut more: impl FnMut(usize, &Vec3<f64>, f64),
) {
    use nalgebra::SVector;
    use num_dual::{hessian, Dual2SVec64};
    for n in 0..arm.robot().modules().len() {
        let li = arm.robot().modules()[n].length_m();
        for (theta, phi, stretch) in [(0.0f64, 0.0f64, 1.0), (0.3, 0.7, 1.05), (0.6, -2.1, 0.97)] {
            let q = Vec3::new(theta * phi.cos(), theta * phi.sin(), li * stretch);
            let (w, g) = arm.elastic_energy_gradient(n, &q);
            let (w_ad, g_ad, h_ad) = hessian(
                |q: SVector<Dual2SVec64<3>, 3>| arm.elastic_energy(n, &q),
                &q,
            );
            assert!(
                (w - w_ad).abs() <= 1e-12 * w_ad.abs().max(1e-12),
                "module {n} q = {q:?}: {w} vs {w_ad}"
            );
            assert!(
                (g - g_ad).norm() <= 1e-12 * g_ad.norm().max(h_ad.norm() * li * 1e-3),
                "module {n} q = {q:?}: {g} vs {g_ad}"
            );
            more(n, &q, theta);
        }
    }
}

/// The same arm with `material(E)` in every module.
fn with_material_everywhere(
    arm: &Arm,
    material: impl Fn(f64) -> softarm::material::Material,
) -> Arm {
    let mut robot = arm.robot().clone();
    for (n, m) in arm.robot().modules().iter().enumerate() {
        robot = robot
            .with_material(ModuleIndex::new(n), material(m.youngs_modulus_pa()))
            .unwrap();
    }
    Arm::from_description(robot).unwrap()
}

/// A Mooney–Rivlin material (C01 = 0.5 E/6, so C10 = C01; walls and body) in both sections:
/// forward statics of the inverse closes (Newton's Hessians through the generic path).
#[test]
fn forward_of_inverse_closes_with_a_mooney_rivlin_material() {
    let mooney = |e: f64| softarm::material::Material::MooneyRivlin {
        c01_pa: 0.5 * e / 6.0,
    };
    pose_round_trips(
        "2-module closed, Mooney-Rivlin",
        &with_material_everywhere(&triad_arm(&ARM3[..2], UPRIGHT), mooney),
        12,
        &some_loads(2),
    );
    pose_round_trips(
        "stiff-flop-2016 (chord), Mooney-Rivlin",
        &with_material_everywhere(&builtin("stiff-flop-2016"), mooney),
        12,
        &Loads::none(),
    );
}

/// With a Mooney–Rivlin material the f64 first-order path equals AD of the generic definition;
/// the body's energy is the neo-Hookean one exactly (plane strain: I2 = I1), the walls' differs
/// away from rest.
#[test]
fn mooney_rivlin_elastic_gradient_fast_path_equals_ad_of_the_definition() {
    let neo = triad_arm(&ARM3[..2], UPRIGHT);
    let arm = with_material_everywhere(&neo, |e| softarm::material::Material::MooneyRivlin {
        c01_pa: 0.5 * e / 6.0,
    });
    elastic_gradient_equals_ad_at_sample_poses(&arm, |n, q, theta| {
        let e = arm.module_energies(n, q).unwrap();
        let e0 = neo.module_energies(n, q).unwrap();
        assert_eq!(e.w_s_j, e0.w_s_j);
        if theta > 0.0 {
            for (wc, wc0) in e.w_c_j.iter().zip(&e0.w_c_j) {
                assert!(
                    (wc - wc0).abs() > 1e-6 * wc0.abs(),
                    "module {n}: W_C {wc} vs neo-Hookean {wc0}"
                );
            }
        }
    });
}

/// The batch entry point `inverse_statics_in` gives `inverse_statics`'s solution bit for bit
/// with one workspace reused over many poses of both built-ins and a closed-section arm, with
/// loads and after a failed pose (the workspace keeps nothing of a previous pose).
#[test]
fn inverse_statics_in_a_reused_workspace_equals_inverse_statics() {
    let loads = Loads {
        forces: vec![PointForce {
            module: 0,
            point_tip_m: [0.0, 0.0, 0.0],
            force_world_n: [0.05, -0.1, 0.02],
        }],
        moments: vec![TipMoment {
            module: 0,
            moment_world_nm: [0.0, 0.001, -0.002],
        }],
    };
    let arms = [
        builtin("stiff-flop-2016"),
        builtin("stiff-flop-module"),
        triad_arm(&ARM3, UPRIGHT),
    ];
    for arm in &arms {
        let mut runner = TestRunner::new(Config::with_cases(64));
        let n = arm.module_count();
        let workspace = std::cell::RefCell::new(InverseWorkspace::default());
        let compared = Cell::new(0);
        runner
            .run(&proptest::collection::vec(raw_q(), n), |raw| {
                let points = tracked_points(arm, &qs_of(arm, &raw));
                for l in [&Loads::none(), &loads] {
                    let want = arm.inverse_statics(&points, l);
                    let mut ws = workspace.borrow_mut();
                    let got = arm.inverse_statics_in(&points, l, &mut ws).cloned();
                    prop_assert_eq!(format!("{got:?}"), format!("{want:?}"));
                    compared.set(compared.get() + 1);
                }
                // A pose outside the domain fails the same way and leaves nothing behind.
                let mut far = points.clone();
                far[n - 1][0] = 1e9;
                let want = arm.inverse_statics(&far, &loads).unwrap_err();
                let got = arm
                    .inverse_statics_in(&far, &loads, &mut workspace.borrow_mut())
                    .unwrap_err();
                prop_assert_eq!(got.to_string(), want.to_string());
                Ok(())
            })
            .unwrap();
        assert!(compared.get() >= 128, "{}", compared.get());
    }
}
