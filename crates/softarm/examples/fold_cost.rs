//! The cost of the chord section's rules near the fold limit, for instruction counts under
//! callgrind (load-independent): one evaluation of `K = ∫_Ω dA/(λ1 + 2a·P)` with its gradient
//! (`gradient`) or its Hessian (`hessian`), or of the Yeoh powers `K1..K3` (`powers`), on the paper's
//! module 1 (stiff-flop-2016, chambers protruding) at `fold` of the limit `2κ r_So = λ1`, in 16
//! bending directions in turn. Up to ~95 % of the limit the decomposed rule serves, beyond it the
//! graded rule (`section/graded.rs`).
//!
//! ```text
//! cargo build --release -p softarm --example fold_cost
//! valgrind --tool=callgrind --callgrind-out-file=/dev/null target/release/examples/fold_cost gradient 0.999 0
//! valgrind --tool=callgrind --callgrind-out-file=/dev/null target/release/examples/fold_cost gradient 0.999 1600
//! ```
//!
//! The difference of the two totals (`Collected`) divided by the iteration count is the count per
//! evaluation. Without arguments it prints the node counts of both rules per fold.

use std::f64::consts::PI;
use std::hint::black_box;

use softarm::section::{Disc, Section, SectionKind};

/// The paper's module 1: r_So = 14.1 mm, r_Si = 2.5 mm, three 9.2 mm chambers on a 12.2 mm circle.
fn module_1() -> Section {
    let holes = (0..3)
        .map(|j| {
            let psi = 2.0 * PI * j as f64 / 3.0;
            Disc {
                centre_m: [0.0122 * psi.cos(), -0.0122 * psi.sin()],
                radius_m: 0.0092,
            }
        })
        .collect();
    Section::new(0.0141, 0.0025, holes, SectionKind::Chord).expect("module 1")
}

/// `y = (λ1, a_X, a_Z)` at `fold` of the limit, λ1 = 1, the `k`-th of 16 directions.
fn pose(fold: f64, k: usize) -> [f64; 3] {
    let kappa = fold * 0.5 / 0.0141;
    let dir = (k % 16) as f64 * PI / 8.0 + 0.05;
    [1.0, kappa * dir.cos(), kappa * dir.sin()]
}

fn main() {
    let s = module_1();
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let [what, fold, iterations] = args.as_slice() {
        let (Ok(fold), Ok(n)) = (fold.parse::<f64>(), iterations.parse::<usize>()) else {
            eprintln!("usage: fold_cost gradient|hessian|powers <fold> <iterations>");
            std::process::exit(2);
        };
        let mut sum = 0.0;
        for i in 0..n {
            let y = black_box(pose(fold, i));
            sum += match what.as_str() {
                "gradient" => s.inverse_gradient(y).1[1],
                "hessian" => s.inverse_hessian(y).hess[3],
                "powers" => s.powers::<f64>(y[0], [y[1], y[2]]).inverse[2],
                _ => {
                    eprintln!("unknown evaluation {what}: gradient, hessian or powers");
                    std::process::exit(2);
                }
            };
        }
        println!("{what} at {fold} × {n}: {sum:e}");
        return;
    }
    for fold in [0.5, 0.9, 0.95, 0.97, 0.99, 0.999, 0.9999] {
        let counts: Vec<String> = (0..16)
            .map(|k| match s.chord_node_count(pose(fold, k)) {
                Some(n) => format!("{n}"),
                None => format!("g{}", s.graded_node_count(pose(fold, k))),
            })
            .collect();
        println!(
            "fold {fold}: nodes per direction (g: graded) {}",
            counts.join(" ")
        );
    }
}
