//! Bounded inverse statics and Jacobians (the targets of the control features):
//!
//! | benchmark | target |
//! |---|---|
//! | `bounded/closed_2_free` — one pose of the two-module closed arm, the exact inverse feasible | ≤ 20 µs |
//! | `bounded/closed_2_active` — a pose needing −8 kPa on one channel per module (bounds active) | ≤ 200 µs |
//! | `bounded/chord_2_free`, `bounded/chord_2_active` — the same on `stiff-flop-2016` | ≤ 100 µs, ≤ 1 ms |
//! | `jacobian/closed_2` — `dX/dp` and `dX/dF` at a given equilibrium | — |
//! | `track/closed_2_1000_steps_reachable` — a 1,000-step loop of targets within reach | ≤ 50 ms |
//! | `track/closed_2_1000_steps_out_of_reach` — a loop whose every step is out of reach | ≤ 50 ms |
//! | `workspace/closed_2_100000` — 100,000 pressure samples → equilibria (rayon) | ≤ 2 s |
//!
//! Run: `cargo bench -p softarm --bench bounded -- --warm-up-time 1 --measurement-time 3`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use softarm::loads::Loads;
use softarm::statics::{Arm, BoundedOptions, BoundedTarget, ForwardOptions};
use softarm::{builtin_toml, Robot};

/// The closed-section two-module arm of the identification tests (E = 40 kPa).
const CLOSED_2: &str = include_str!("../tests/robots/closed-triad-2.toml");

fn arm(text: &str) -> Arm {
    Arm::from_description(Robot::from_toml_str(text, "bench").unwrap()).unwrap()
}

/// Targets: the tracked points of the equilibrium under pressures p.
fn targets(arm: &Arm, p: &[[f64; 3]]) -> Vec<BoundedTarget> {
    let sol = arm
        .forward_statics(p, &Loads::none(), &ForwardOptions::default())
        .unwrap();
    assert!(sol.converged);
    sol.tracked_world_m
        .iter()
        .enumerate()
        .map(|(n, x)| BoundedTarget::new(n, *x))
        .collect()
}

fn bounded(c: &mut Criterion) {
    let mut g = c.benchmark_group("bounded");
    for (name, text) in [
        ("closed_2", CLOSED_2),
        ("chord_2", builtin_toml("stiff-flop-2016").unwrap()),
    ] {
        let arm = arm(text);
        let free = targets(&arm, &[[5e3, 12e3, 2e3], [9e3, 1e3, 14e3]]);
        let active = targets(&arm, &[[-8e3, 12e3, 6e3], [9e3, -8e3, 14e3]]);
        let options = BoundedOptions::default();
        for (kind, t) in [("free", &free), ("active", &active)] {
            let sol = arm
                .bounded_inverse_statics(t, &Loads::none(), &options)
                .unwrap();
            assert!(sol.converged, "{name} {kind}: {}", sol.termination);
            eprintln!(
                "{name} {kind}: {} after {} iterations, residual {:?} m",
                sol.termination, sol.iterations, sol.residual_m
            );
            g.bench_function(format!("{name}_{kind}"), |b| {
                b.iter(|| {
                    arm.bounded_inverse_statics(black_box(t), &Loads::none(), &options)
                        .unwrap()
                })
            });
        }
    }
    g.finish();
}

fn jacobian(c: &mut Criterion) {
    let mut g = c.benchmark_group("jacobian");
    let arm = arm(CLOSED_2);
    let p = [[5e3, 12e3, 2e3], [9e3, 1e3, 14e3]];
    let sol = arm
        .forward_statics(&p, &Loads::none(), &ForwardOptions::default())
        .unwrap();
    g.bench_function("closed_2", |b| {
        b.iter(|| {
            arm.equilibrium_jacobians(black_box(&sol.q), &p, &Loads::none(), 1)
                .unwrap()
        })
    });
    g.finish();
}

/// A loop of targets: the equilibria of a circle in pressure space (three phases 120° apart)
/// around `centre` with amplitude `amp` [Pa]: for
/// `centre = 10 kPa, amp = 9 kPa` every step is reachable; for `8, 10` none is (some channel of
/// some module is always below 0).
fn loop_path(arm: &Arm, steps: usize, centre: f64, amp: f64) -> Vec<Vec<BoundedTarget>> {
    (0..steps)
        .map(|s| {
            let t = 2.0 * std::f64::consts::PI * s as f64 / steps as f64;
            let p: Vec<[f64; 3]> = (0..2)
                .map(|m| {
                    [0, 1, 2].map(|k| {
                        centre
                            + amp
                                * (t + 2.0 * std::f64::consts::PI * k as f64 / 3.0 + m as f64).cos()
                    })
                })
                .collect();
            targets(arm, &p)
        })
        .collect()
}

fn track(c: &mut Criterion) {
    let mut g = c.benchmark_group("track");
    g.sample_size(10);
    let arm = arm(CLOSED_2);
    let options = BoundedOptions {
        max_step_pa: Some(5e3),
        ..BoundedOptions::default()
    };
    for (name, centre, amp) in [("reachable", 10e3, 9e3), ("out_of_reach", 8e3, 10e3)] {
        let path = loop_path(&arm, 1000, centre, amp);
        let sols = arm.track_path(&path, &Loads::none(), &options).unwrap();
        let held = sols
            .iter()
            .filter(|s| s.termination != softarm::statics::BoundedTermination::Exact)
            .count();
        eprintln!("track {name}: {held} of 1000 steps not exact (out of reach or step-limited)");
        g.bench_function(format!("closed_2_1000_steps_{name}"), |b| {
            b.iter(|| {
                arm.track_path(black_box(&path), &Loads::none(), &options)
                    .unwrap()
            })
        });
    }
    g.finish();
}

fn workspace(c: &mut Criterion) {
    let mut g = c.benchmark_group("workspace");
    g.sample_size(10);
    let arm = arm(CLOSED_2);
    g.bench_function("closed_2_100000", |b| {
        b.iter(|| arm.workspace(black_box(100_000), &Loads::none()).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bounded, jacobian, track, workspace);
criterion_main!(benches);
