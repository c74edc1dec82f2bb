//! A deterministic loop over the model's hot calls, for instruction counts under callgrind
//! (load-independent, unlike wall-clock benchmarks on a shared machine):
//!
//! ```text
//! cargo build --release -p softarm --example hot_paths
//! valgrind --tool=callgrind --callgrind-out-file=/dev/null target/release/examples/hot_paths energy_closed 0
//! valgrind --tool=callgrind --callgrind-out-file=/dev/null target/release/examples/hot_paths energy_closed 1000
//! ```
//!
//! The difference of the two totals (`Collected`), divided by the iteration count, is the count
//! per call. Calls: `energy_closed`, `energy_chord` (W_S + Σ W_C and its q-gradient of one module,
//! the f64 path), `energy_closed_dual`, `energy_chord_dual` (the same through num-dual's
//! `gradient`), `energy_closed_yeoh`, `energy_chord_yeoh` (the f64 path with a Yeoh body and
//! chamber walls), `energy_closed_mooney_rivlin` (the closed one with a Mooney–Rivlin material),
//! `inverse_closed`, `inverse_chord` (one two-module pose), `forward_closed`,
//! `forward_chord` (one two-module pose from the straight pose, the pressures of
//! `forward/closed_2_modules` and `forward/chord_2_modules`), `inverse_closed_yeoh`,
//! `forward_closed_yeoh` (the closed ones with the Yeoh material of `energy_closed_yeoh`), `bounded_closed_active`,
//! `bounded_chord_active` (the bounded inverse of `benches/bounded.rs` with bounds active, closed
//! arm and `stiff-flop-2016`), `track_out_of_reach` (its 1,000-step path out of reach; not in the
//! smoke run). Without arguments every call runs 20 times (a smoke run in well under a second)
//! and the example prints a checksum.

use std::hint::black_box;

use nalgebra::SVector;
use num_dual::{gradient, DualSVec64};
use softarm::kinematics::Arc;
use softarm::loads::{ArmFrames, Loads};
use softarm::math::Vec3;
use softarm::statics::{Arm, BoundedOptions, BoundedTarget, ForwardOptions};
use softarm::Robot;

#[path = "common/closed_chain.rs"]
mod closed_chain;
use closed_chain::closed_chain_toml;

/// The closed-section two-module arm of `benches/bounded.rs` (E = 40 kPa).
const CLOSED_TRIAD_2: &str = include_str!("../tests/robots/closed-triad-2.toml");

/// q of module n from (θ, φ, λ).
fn q_of(arm: &Arm, n: usize, theta: f64, phi: f64, lambda: f64) -> Vec3<f64> {
    let l = lambda * arm.robot().modules()[n].length_m();
    Arc {
        kappa_per_m: theta / l,
        phi_rad: phi,
        length_m: l,
    }
    .to_q()
}

/// World tips of the bent two-module pose of the benchmarks.
fn pose(arm: &Arm) -> Vec<[f64; 3]> {
    let qs = [q_of(arm, 0, 0.3, 0.7, 1.05), q_of(arm, 1, 0.25, -1.2, 1.1)];
    ArmFrames::new(arm.robot(), &qs)
        .tips
        .iter()
        .map(|t| [t.translation[0], t.translation[1], t.translation[2]])
        .collect()
}

/// The same description with a Yeoh material (body and chamber walls) in every module
/// (C2 = 5 kPa, C3 = 1 kPa).
fn yeoh(toml: &str) -> Arm {
    let text = toml.replace(
        "[[module]]\n",
        "[[module]]\nmaterial = { model = \"yeoh\", c2_kpa = 5.0, c3_kpa = 1.0 }\n",
    );
    Arm::from_description(Robot::from_toml_str(&text, "yeoh").unwrap()).unwrap()
}

/// The same description with a Mooney–Rivlin material in every module (C01 = 1 kPa of
/// E/6 = 2.887 kPa).
fn mooney_rivlin(toml: &str) -> Arm {
    let text = toml.replace(
        "[[module]]\n",
        "[[module]]\nmaterial = { model = \"mooney-rivlin\", c01_kpa = 1.0 }\n",
    );
    Arm::from_description(Robot::from_toml_str(&text, "mooney-rivlin").unwrap()).unwrap()
}

/// Runs `call` `iterations` times; returns a checksum of its results.
fn run(call: &str, iterations: usize, closed: &Arm, chord: &Arm) -> f64 {
    let none = Loads::none();
    let mut sum = 0.0;
    match call {
        "energy_closed_yeoh" | "energy_chord_yeoh" | "energy_closed_mooney_rivlin" => {
            let arm = match call {
                "energy_closed_yeoh" => yeoh(&closed_chain_toml(2)),
                "energy_chord_yeoh" => yeoh(softarm::builtin_toml("stiff-flop-2016").unwrap()),
                _ => mooney_rivlin(&closed_chain_toml(2)),
            };
            let q = q_of(&arm, 0, 0.3, 0.7, 1.05);
            for _ in 0..iterations {
                sum += arm.elastic_energy_gradient(0, black_box(&q)).1[0];
            }
        }
        "energy_closed" | "energy_chord" => {
            let arm = if call == "energy_closed" {
                closed
            } else {
                chord
            };
            let q = q_of(arm, 0, 0.3, 0.7, 1.05);
            for _ in 0..iterations {
                sum += arm.elastic_energy_gradient(0, black_box(&q)).1[0];
            }
        }
        "energy_closed_dual" | "energy_chord_dual" => {
            let arm = if call == "energy_closed_dual" {
                closed
            } else {
                chord
            };
            let q = q_of(arm, 0, 0.3, 0.7, 1.05);
            for _ in 0..iterations {
                let (_, g) = gradient(
                    |q: SVector<DualSVec64<3>, 3>| arm.elastic_energy(0, &q),
                    black_box(&q),
                );
                sum += g[0];
            }
        }
        "inverse_closed" | "inverse_chord" | "inverse_closed_yeoh" => {
            let yeoh_arm;
            let arm = match call {
                "inverse_closed" => closed,
                "inverse_chord" => chord,
                _ => {
                    yeoh_arm = yeoh(&closed_chain_toml(2));
                    &yeoh_arm
                }
            };
            let tips = pose(arm);
            for _ in 0..iterations {
                let s = arm.inverse_statics(black_box(&tips), &none).unwrap();
                sum += s.modules[0].pressures_pa[0];
            }
        }
        "forward_closed" | "forward_chord" | "forward_closed_yeoh" => {
            // The pressures of `forward/closed_2_modules` and `forward/chord_2_modules`.
            let yeoh_arm;
            let (arm, p) = match call {
                "forward_closed" => (closed, [[6e3, 2e3, 4e3], [3e3, 7e3, 1e3]]),
                "forward_chord" => (chord, [[2e3, 1e3, 0.0], [0.0, 1.5e3, 3e3]]),
                _ => {
                    yeoh_arm = yeoh(&closed_chain_toml(2));
                    (&yeoh_arm, [[6e3, 2e3, 4e3], [3e3, 7e3, 1e3]])
                }
            };
            let options = ForwardOptions::default();
            for _ in 0..iterations {
                let s = arm.forward_statics(black_box(&p), &none, &options).unwrap();
                assert!(s.converged);
                sum += s.tips_world_m[1][0];
            }
        }
        "bounded_closed_active" | "bounded_chord_active" => {
            // The pose of `benches/bounded.rs` needing −8 kPa on one channel per module.
            let arm = if call == "bounded_closed_active" {
                Arm::from_description(
                    Robot::from_toml_str(CLOSED_TRIAD_2, "closed-triad-2").unwrap(),
                )
                .unwrap()
            } else {
                chord.clone()
            };
            let p = [[-8e3, 12e3, 6e3], [9e3, -8e3, 14e3]];
            let sol = arm
                .forward_statics(&p, &none, &ForwardOptions::default())
                .unwrap();
            let targets: Vec<BoundedTarget> = sol
                .tracked_world_m
                .iter()
                .enumerate()
                .map(|(n, x)| BoundedTarget::new(n, *x))
                .collect();
            let options = BoundedOptions::default();
            for _ in 0..iterations {
                let s = arm
                    .bounded_inverse_statics(black_box(&targets), &none, &options)
                    .unwrap();
                assert!(
                    s.converged,
                    "{call}: {} after {}",
                    s.termination, s.iterations
                );
                sum += s.pressures_pa[0][1];
            }
        }
        "track_out_of_reach" => {
            // The 1,000-step loop of `benches/bounded.rs` whose every step is out of reach.
            let arm = Arm::from_description(
                Robot::from_toml_str(CLOSED_TRIAD_2, "closed-triad-2").unwrap(),
            )
            .unwrap();
            let path: Vec<Vec<BoundedTarget>> = (0..1000)
                .map(|s| {
                    let t = 2.0 * std::f64::consts::PI * s as f64 / 1000.0;
                    let p: Vec<[f64; 3]> = (0..2)
                        .map(|m| {
                            [0, 1, 2].map(|k| {
                                8e3 + 10e3
                                    * (t + 2.0 * std::f64::consts::PI * k as f64 / 3.0 + m as f64)
                                        .cos()
                            })
                        })
                        .collect();
                    let sol = arm
                        .forward_statics(&p, &none, &ForwardOptions::default())
                        .unwrap();
                    sol.tracked_world_m
                        .iter()
                        .enumerate()
                        .map(|(n, x)| BoundedTarget::new(n, *x))
                        .collect()
                })
                .collect();
            let options = BoundedOptions {
                max_step_pa: Some(5e3),
                ..BoundedOptions::default()
            };
            for _ in 0..iterations {
                let s = arm.track_path(black_box(&path), &none, &options).unwrap();
                sum += s[999].pressures_pa[0][1];
            }
        }
        other => {
            eprintln!("unknown call {other}");
            std::process::exit(2);
        }
    }
    sum
}

fn main() {
    let closed =
        Arm::from_description(Robot::from_toml_str(&closed_chain_toml(2), "closed").unwrap())
            .unwrap();
    let chord = Arm::from_description(Robot::load("stiff-flop-2016").unwrap()).unwrap();
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let [call, iterations] = args.as_slice() {
        let Ok(n) = iterations.parse::<usize>() else {
            eprintln!("the iteration count must be a whole number, not {iterations}");
            std::process::exit(2);
        };
        println!("{call} × {n}: {:e}", run(call, n, &closed, &chord));
        return;
    }
    for call in [
        "energy_closed",
        "energy_chord",
        "energy_closed_dual",
        "energy_chord_dual",
        "energy_closed_yeoh",
        "energy_chord_yeoh",
        "energy_closed_mooney_rivlin",
        "inverse_closed",
        "inverse_chord",
        "inverse_closed_yeoh",
        "forward_closed",
        "forward_chord",
        "forward_closed_yeoh",
        "bounded_closed_active",
        "bounded_chord_active",
    ] {
        println!("{call}: {:e}", run(call, 20, &closed, &chord));
    }
}
