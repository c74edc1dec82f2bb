//! Forward statics from the straight pose over a deterministic grid of the pressure box
//! `[0, max_pressure_kpa]³` per module, on both built-in robots and a closed-section two-module
//! arm (with and without gravity): how many solves converge, the histogram of their Newton
//! iterations, and why the others stop.
//!
//! ```text
//! cargo run --release -p softarm --example forward_convergence -- 5     # the README's histogram
//! cargo run --release -p softarm --example forward_convergence          # 3 levels (CI smoke run)
//! ```
//!
//! A solve that stops at the domain's boundary has followed the branch of equilibria from the
//! straight pose by continuation in the pressures first (see `Arm::forward_statics`), so these
//! cost more than converged ones.
//!
//! ```text
//! ```

use std::collections::BTreeMap;

use softarm::loads::Loads;
use softarm::statics::{Arm, ForwardOptions};
use softarm::Robot;

#[path = "common/closed_chain.rs"]
mod closed_chain;
use closed_chain::closed_chain_toml;

/// Every pressure set of the grid: `levels` equally spaced values in `[0, max]` per channel, all
/// combinations over the modules' channels (`levels^(3N)` sets).
fn grid(maxima_pa: &[f64], levels: usize) -> Vec<Vec<[f64; 3]>> {
    let channels = 3 * maxima_pa.len();
    let total = levels.pow(channels as u32);
    (0..total)
        .map(|mut index| {
            maxima_pa
                .iter()
                .map(|max| {
                    [0, 1, 2].map(|_| {
                        let level = index % levels;
                        index /= levels;
                        max * level as f64 / (levels - 1) as f64
                    })
                })
                .collect()
        })
        .collect()
}

fn main() {
    let levels = match std::env::args().nth(1).map(|a| a.parse::<usize>()) {
        None => 3,
        Some(Ok(n)) if n >= 2 => n,
        _ => {
            eprintln!("usage: forward_convergence [LEVELS]   (LEVELS ≥ 2 per channel; default 3)");
            std::process::exit(2);
        }
    };
    let closed = closed_chain_toml(2);
    let weightless = closed.replace(
        "gravity_m_s2 = [0.0, -9.81, 0.0]",
        "gravity_m_s2 = [0.0, 0.0, 0.0]",
    );
    let robots: Vec<(String, String)> = vec![
        (
            "stiff-flop-2016".into(),
            softarm::builtin_toml("stiff-flop-2016").unwrap().into(),
        ),
        (
            "stiff-flop-module".into(),
            softarm::builtin_toml("stiff-flop-module").unwrap().into(),
        ),
        ("closed-chain-2 (gravity)".into(), closed),
        ("closed-chain-2 (no gravity)".into(), weightless),
    ];
    for (name, text) in robots {
        let arm = Arm::from_description(Robot::from_toml_str(&text, &name).unwrap()).unwrap();
        let maxima: Vec<f64> = arm
            .robot()
            .modules()
            .iter()
            .map(|m| m.max_pressure_pa())
            .collect();
        let mut histogram: BTreeMap<usize, usize> = BTreeMap::new();
        let mut failures: BTreeMap<String, usize> = BTreeMap::new();
        let sets = grid(&maxima, levels);
        let start = std::time::Instant::now();
        for p in &sets {
            match arm.forward_statics(p, &Loads::none(), &ForwardOptions::default()) {
                Ok(sol) if sol.converged => *histogram.entry(sol.iterations).or_default() += 1,
                Ok(sol) => {
                    // The condition and module, not the value: one line per kind of stop.
                    let why = match &sol.domain_limit {
                        Some(limit) => format!(
                            "{} ({} of {})",
                            sol.termination,
                            limit.quantity,
                            limit.module.map(|m| m.to_string()).unwrap_or_default()
                        ),
                        None => sol.termination.to_string(),
                    };
                    *failures.entry(why).or_default() += 1;
                }
                Err(e) => *failures.entry(format!("error: {e}")).or_default() += 1,
            }
        }
        let converged: usize = histogram.values().sum();
        println!(
            "{name}: {converged} of {} pressure sets converged ({levels} levels per channel, {:.1} s)",
            sets.len(),
            start.elapsed().as_secs_f64()
        );
        println!(
            "  iterations: {}",
            histogram
                .iter()
                .map(|(k, v)| format!("{k}: {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        for (why, count) in &failures {
            println!("  {count} × {why}");
        }
    }
}
