//! One forward solve on a chain of `N` closed-section modules (the arm of the benchmark
//! `forward/closed_N_modules`: the two modules of `closed_2_modules` repeated), for instruction
//! counts that do not depend on the load of the machine:
//!
//! ```text
//! cargo build --release -p softarm --example forward_chain
//! valgrind --tool=callgrind --callgrind-out-file=cg.out target/release/examples/forward_chain 64
//! callgrind_annotate --inclusive=yes cg.out | grep -m1 'forward_statics \['
//! ```
//!
//! Without `N` it solves chains of 2, 8, 32 and 64 modules once each (CI runs it so).

use softarm::loads::Loads;
use softarm::statics::{Arm, ForwardOptions};
use softarm::Robot;

#[path = "common/closed_chain.rs"]
mod closed_chain;
use closed_chain::closed_chain_toml;

fn main() {
    // Without an argument (as CI runs the examples): each of the benchmark's chain lengths once.
    let lengths: Vec<usize> = match std::env::args().nth(1).map(|a| a.parse::<usize>()) {
        None => vec![2, 8, 32, 64],
        Some(Ok(n)) if n > 0 => vec![n],
        _ => {
            eprintln!("usage: forward_chain [N]   (N ≥ 1 modules; without N: 2, 8, 32 and 64)");
            std::process::exit(2);
        }
    };
    for n in lengths {
        if let Err(e) = solve_chain(n) {
            eprintln!("{n} modules: {e}");
            std::process::exit(1);
        }
    }
}

/// One forward solve on a chain of `n` modules, its summary printed.
fn solve_chain(n: usize) -> Result<(), String> {
    let robot = Robot::from_toml_str(&closed_chain_toml(n), "chain").map_err(|e| e.to_string())?;
    let arm = Arm::from_description(robot).map_err(|e| e.to_string())?;
    let pressures: Vec<[f64; 3]> = (0..n)
        .map(|k| {
            if k % 2 == 0 {
                [6e3, 2e3, 4e3]
            } else {
                [3e3, 7e3, 1e3]
            }
        })
        .collect();
    let sol = arm
        .forward_statics(&pressures, &Loads::none(), &ForwardOptions::default())
        .map_err(|e| e.to_string())?;
    println!(
        "{n} modules: {} ({} Newton iterations, residual {:e}, smallest stiffness eigenvalue {:e} N/m)",
        sol.termination, sol.iterations, sol.residual, sol.min_eigenvalue
    );
    Ok(())
}
