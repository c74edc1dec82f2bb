//! Benchmarks of the hot paths (targets: the README's Speed table):
//!
//! | benchmark | target |
//! |---|---|
//! | `energy_gradient/closed` — W_S + Σ W_C and its q-gradient, one module, closed section | ≤ 200 ns |
//! | `energy_gradient/chord` — the same, stiff-flop-2016 module 1 (chord section) | ≤ 5 µs |
//! | `energy_gradient/closed_yeoh`, `…/chord_yeoh` — the same with a Yeoh body | ≤ 2× the neo-Hookean case |
//! | `energy_gradient/closed_mooney_rivlin` — the same with a Mooney–Rivlin material (walls) | ≤ 2× the neo-Hookean case |
//! | `inverse/closed_2_modules` — one pose, tips → pressures | ≤ 2 µs |
//! | `inverse/closed_yeoh_2_modules` — the same with a Yeoh material (body and walls) | ≤ 2× `closed_2_modules` |
//! | `inverse/chord_2_modules` — the same on stiff-flop-2016 | — |
//! | `forward/closed_2_modules` — pressures → equilibrium from the straight pose | ≤ 10 µs |
//! | `forward/closed_yeoh_2_modules` — the same with a Yeoh material (Hessians by dual numbers) | — |
//! | `forward/closed_{8,32,64}_modules` — the same on chains of those two modules repeated | ≤ N/2 × the 2-module time |
//! | `forward/peer_{10,45}_deg` — the peer comparison's module (`benches/peer/module.toml`) under a pure tip moment | 45° ≤ 2× 10° |
//! | `forward/chord_2_modules` — the same on stiff-flop-2016 | ≤ 30 µs |
//! | `inverse_batch_rayon/…` — 1000 poses in parallel | (≤ 5 µs per pose for the CLI's 1e6 poses in 5 s on 2 cores) |
//!
//! Run: `cargo bench -p softarm --bench model -- --warm-up-time 1 --measurement-time 3`.

use std::f64::consts::PI;
use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::SVector;
use num_dual::{gradient, DualSVec64};
use rayon::prelude::*;
use softarm::kinematics::Arc;
use softarm::kinematics::ArmFrames;
use softarm::loads::Loads;
use softarm::math::Vec3;
use softarm::statics::{Arm, ForwardOptions};
use softarm::{Robot, SectionKind};

#[path = "../examples/common/closed_chain.rs"]
mod closed_chain;
use closed_chain::closed_chain_toml;

/// The pressures of the chain's forward benchmark: those of `forward/closed_2_modules` repeated.
fn closed_chain_pressures(n: usize) -> Vec<[f64; 3]> {
    (0..n)
        .map(|k| {
            if k % 2 == 0 {
                [6e3, 2e3, 4e3]
            } else {
                [3e3, 7e3, 1e3]
            }
        })
        .collect()
}

fn closed_arm() -> Arm {
    let arm = Arm::from_description(Robot::from_toml_str(&closed_chain_toml(2), "bench").unwrap())
        .unwrap();
    assert!(arm
        .robot()
        .modules()
        .iter()
        .all(|m| m.section().kind() == SectionKind::Closed));
    arm
}

fn chord_arm() -> Arm {
    let arm = Arm::from_description(Robot::load("stiff-flop-2016").unwrap()).unwrap();
    assert!(arm
        .robot()
        .modules()
        .iter()
        .all(|m| m.section().kind() == SectionKind::Chord));
    arm
}

/// The same arm with a Yeoh body (C2 = 0.3 E, C3 = 0.05 E) in every module.
fn yeoh(arm: Arm) -> Arm {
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
}

/// The same arm with a Mooney–Rivlin material (C01 = C10 = E/12) in every module.
fn mooney_rivlin(arm: Arm) -> Arm {
    let mut robot = arm.robot().clone();
    for (n, m) in arm.robot().modules().iter().enumerate() {
        let material = softarm::material::Material::MooneyRivlin {
            c01_pa: m.youngs_modulus_pa() / 12.0,
        };
        robot = robot
            .with_material(softarm::ModuleIndex::new(n), material)
            .unwrap();
    }
    Arm::from_description(robot).unwrap()
}

/// q of a module from (θ, φ, λ).
fn q_of(arm: &Arm, n: usize, theta: f64, phi: f64, lambda: f64) -> Vec3<f64> {
    let l = lambda * arm.robot().modules()[n].length_m();
    Arc {
        kappa_per_m: theta / l,
        phi_rad: phi,
        length_m: l,
    }
    .to_q()
}

/// World tip positions of a pose.
fn tips(arm: &Arm, qs: &[Vec3<f64>]) -> Vec<[f64; 3]> {
    ArmFrames::new(arm.robot(), qs)
        .tips
        .iter()
        .map(|t| [t.translation[0], t.translation[1], t.translation[2]])
        .collect()
}

/// A bent two-module pose.
fn pose(arm: &Arm) -> Vec<[f64; 3]> {
    let qs = [q_of(arm, 0, 0.3, 0.7, 1.05), q_of(arm, 1, 0.25, -1.2, 1.1)];
    tips(arm, &qs)
}

/// 1000 deterministic poses spread over θ ∈ [0, 0.5], φ ∈ (−π, π], λ ∈ [0.95, 1.2].
fn batch(arm: &Arm) -> Vec<Vec<[f64; 3]>> {
    (0..1000)
        .map(|i| {
            let x = i as f64;
            let qs: Vec<Vec3<f64>> = (0..2)
                .map(|n| {
                    let k = x + 0.5 * n as f64;
                    q_of(
                        arm,
                        n,
                        0.25 * (1.0 + (0.37 * k).sin()),
                        PI * (0.61 * k + n as f64).sin(),
                        1.075 + 0.125 * (0.23 * k).cos(),
                    )
                })
                .collect();
            tips(arm, &qs)
        })
        .collect()
}

fn energy_gradient(c: &mut Criterion) {
    let mut g = c.benchmark_group("energy_gradient");
    for (name, arm) in [
        ("closed", closed_arm()),
        ("chord", chord_arm()),
        ("closed_yeoh", yeoh(closed_arm())),
        ("chord_yeoh", yeoh(chord_arm())),
        ("closed_mooney_rivlin", mooney_rivlin(closed_arm())),
    ] {
        let q = q_of(&arm, 0, 0.3, 0.7, 1.05);
        // Through num-dual's `gradient` of the generic function …
        g.bench_function(format!("{name}_dual"), |b| {
            b.iter(|| {
                gradient(
                    |q: SVector<DualSVec64<3>, 3>| arm.elastic_energy(0, &q),
                    black_box(&q),
                )
            })
        });
        // … and the f64 API that inverse statics uses (the same expansion, without the lift).
        g.bench_function(name, |b| {
            b.iter(|| arm.elastic_energy_gradient(0, black_box(&q)))
        });
    }
    g.finish();
}

fn inverse(c: &mut Criterion) {
    let mut g = c.benchmark_group("inverse");
    let none = Loads::none();
    for (name, arm) in [
        ("closed_2_modules", closed_arm()),
        ("closed_yeoh_2_modules", yeoh(closed_arm())),
        ("chord_2_modules", chord_arm()),
    ] {
        let tips = pose(&arm);
        g.bench_function(name, |b| {
            b.iter(|| arm.inverse_statics(black_box(&tips), &none).unwrap())
        });
    }
    g.finish();
}

fn forward(c: &mut Criterion) {
    let mut g = c.benchmark_group("forward");
    let none = Loads::none();
    let options = ForwardOptions::default();
    let mut cases: Vec<(String, Arm, Vec<[f64; 3]>)> = [2, 8, 32, 64]
        .into_iter()
        .map(|n| {
            let arm = Arm::from_description(
                Robot::from_toml_str(&closed_chain_toml(n), "bench").unwrap(),
            )
            .unwrap();
            (
                format!("closed_{n}_modules"),
                arm,
                closed_chain_pressures(n),
            )
        })
        .collect();
    cases.push((
        "closed_yeoh_2_modules".into(),
        yeoh(closed_arm()),
        closed_chain_pressures(2),
    ));
    cases.push((
        "chord_2_modules".into(),
        chord_arm(),
        vec![[2e3, 1e3, 0.0], [0.0, 1.5e3, 3e3]],
    ));
    for (name, arm, p) in &cases {
        let sol = arm.forward_statics(p, &none, &options).unwrap();
        assert!(sol.converged);
        eprintln!("forward/{name}: {} Newton iterations", sol.iterations);
        g.bench_function(name.as_str(), |b| {
            b.iter(|| arm.forward_statics(black_box(p), &none, &options).unwrap())
        });
    }
    // The peer benchmark's module: the moments θ·E·I/L for θ = 10° and 45° (E·I of the annulus).
    let peer_toml = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../benches/peer/module.toml"
    ))
    .unwrap();
    let peer = Arm::from_description(Robot::from_toml_str(&peer_toml, "peer").unwrap()).unwrap();
    for (name, moment_nm) in [("peer_10_deg", 4.68e-3), ("peer_45_deg", 21.07e-3)] {
        let loads = Loads {
            forces: vec![],
            moments: vec![softarm::loads::TipMoment {
                module: 0,
                moment_world_nm: [0.0, 0.0, moment_nm],
            }],
        };
        let p = [[0.0; 3]];
        let sol = peer.forward_statics(&p, &loads, &options).unwrap();
        assert!(sol.converged);
        eprintln!("forward/{name}: {} Newton iterations", sol.iterations);
        g.bench_function(name, |b| {
            b.iter(|| {
                peer.forward_statics(black_box(&p), &loads, &options)
                    .unwrap()
            })
        });
    }
    g.finish();
}

fn inverse_batch(c: &mut Criterion) {
    let mut g = c.benchmark_group("inverse_batch_rayon");
    g.throughput(Throughput::Elements(1000));
    let none = Loads::none();
    for (name, arm) in [
        ("closed_2_modules_1000_poses", closed_arm()),
        ("chord_2_modules_1000_poses", chord_arm()),
    ] {
        let poses = batch(&arm);
        assert!(poses.iter().all(|t| arm.inverse_statics(t, &none).is_ok()));
        g.bench_function(name, |b| {
            b.iter(|| {
                poses
                    .par_iter()
                    .map(|t| arm.inverse_statics(t, &none).unwrap())
                    .collect::<Vec<_>>()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, energy_gradient, inverse, forward, inverse_batch);
criterion_main!(benches);
