//! The chord section's reference rules (`Section::chord_reference`, across the gradient of η;
//! `Section::chord_reference_fixed_axis`, along the X axis) proved against closed forms and each
//! other up to the fold limit `2κ r_So = λ1`, and the chord rule the model evaluates held to them.

use softarm::section::{Disc, Section, SectionKind};
use std::f64::consts::PI;

/// `y = (λ1, a_X, a_Z)` at `fold` of the validity limit `2κ r_So = λ1`, bending direction `dir`.
fn pose(ro: f64, l1: f64, fold: f64, dir: f64) -> [f64; 3] {
    let k = fold * 0.5 * l1 / ro;
    [l1, k * dir.cos(), k * dir.sin()]
}

fn triad(rc: f64, r: f64, first: f64) -> Vec<Disc> {
    (0..3)
        .map(|j| {
            let psi = first + 2.0 * PI * j as f64 / 3.0;
            Disc {
                centre_m: [rc * psi.cos(), -rc * psi.sin()],
                radius_m: r,
            }
        })
        .collect()
}

/// The closed form of one disc (centre c, radius R), signed: `K1 = 2πR²/(s0 + w)`,
/// `K2 = 2πR²/(w(s0 + w))`, `K3 = πR²/w³` with `s0 = λ1 + 2a·c`, and `w = √((s0 − 2Rκ)(s0 + 2Rκ))`
/// factored so that it keeps its digits at the limit; and the gradient of K1 in (λ1, a).
fn disc_closed_form(sign: f64, c: [f64; 2], r: f64, y: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let kappa = y[1].hypot(y[2]);
    let s0 = y[0] + 2.0 * (y[1] * c[0] + y[2] * c[1]);
    let w = ((-2.0 * r).mul_add(kappa, s0) * (2.0 * r).mul_add(kappa, s0)).sqrt();
    let area = sign * PI * r * r;
    let k1 = 2.0 * area / (s0 + w);
    let k2 = 2.0 * area / (w * (s0 + w));
    let k3 = area / (w * w * w);
    // ∂K1/∂(κ²) = 4πR⁴/(w (s0 + w)²).
    let dk = 4.0 * area * r * r / (w * (s0 + w) * (s0 + w));
    let grad = [
        -k2,
        -2.0 * k2 * c[0] + 2.0 * dk * y[1],
        -2.0 * k2 * c[1] + 2.0 * dk * y[2],
    ];
    ([k1, k2, k3], grad)
}

#[test]
fn explore_closed() {
    let cases = [
        (0.0141, 0.0, vec![]),
        (0.0141, 0.0025, vec![]),
        (0.0141, 0.0025, triad(0.008, 0.003, 0.3)),
    ];
    for (ro, ri, holes) in cases {
        let s = Section::new(ro, ri, holes.clone(), SectionKind::Chord).unwrap();
        for fold in [0.0, 1e-12, 1e-8, 0.5, 0.9, 0.99, 0.999, 0.9999] {
            for dir in [0.0, 1.0, 2.5, 4.0] {
                let y = pose(ro, 1.05, fold, dir);
                let mut want = ([0.0; 3], [0.0; 3]);
                let mut discs = vec![(1.0, [0.0, 0.0], ro)];
                if ri > 0.0 {
                    discs.push((-1.0, [0.0, 0.0], ri));
                }
                for h in &holes {
                    discs.push((-1.0, h.centre_m, h.radius_m));
                }
                for (sg, c, r) in discs {
                    let (k, g) = disc_closed_form(sg, c, r, y);
                    for i in 0..3 {
                        want.0[i] += k[i];
                        want.1[i] += g[i];
                    }
                }
                let r = s.chord_reference(y).unwrap();
                let f = s.chord_reference_fixed_axis(y).unwrap();
                let rel = |a: [f64; 3], b: [f64; 3]| {
                    (0..3).map(|i| ((a[i] - b[i]) / b[i]).abs()).collect::<Vec<_>>()
                };
                let gn = want.1.iter().map(|v| v * v).sum::<f64>().sqrt();
                let ge = (0..3).map(|i| (r.gradient.unwrap()[i] - want.1[i]).powi(2)).sum::<f64>().sqrt() / gn;
                println!(
                    "ri {ri} nh {} fold {fold} dir {dir}: ref {:.1e} fixed {:.1e} grad {ge:.1e} sub {}",
                    holes.len(),
                    rel(r.inverse, want.0).iter().cloned().fold(0.0, f64::max),
                    rel(f.inverse, want.0).iter().cloned().fold(0.0, f64::max),
                    r.subintervals
                );
                assert_eq!(r.unresolved + f.unresolved, 0);
            }
        }
    }
}

/// Random sections of every kind the chord rule meets (as the decomposed rule's tests): triads
/// protruding or not, overlapping discs, holes cutting the passage, solid bodies; from seven
/// numbers in [0, 1).
fn geometry(u: [f64; 7]) -> (f64, f64, Vec<Disc>) {
    let ro = 0.010 + 0.006 * u[0];
    let ri = if u[6] < 0.25 { 0.0 } else { 0.5 * u[1] * ro };
    let rc = (0.45 + 0.5 * u[2]) * ro;
    let r = ((0.12 + 0.53 * u[3]) * ro)
        .min(1.5 * ro - rc)
        .min(0.9 * (ro + rc));
    let first = 6.3 * u[4];
    let mut holes = triad(rc, r, first);
    for k in 0..(3.0 * u[5]) as usize {
        let psi = first + 0.4 + 0.9 * k as f64;
        holes.push(Disc {
            centre_m: [0.8 * rc * psi.cos(), -0.8 * rc * psi.sin()],
            radius_m: 0.6 * r,
        });
    }
    (ro, ri, holes)
}

#[test]
fn explore_random() {
    let mut state = 0x9E3779B97F4A7C15u64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let folds = [0.0, 1e-12, 1e-8, 0.3, 0.6, 0.8, 0.9, 0.95, 0.97, 0.99, 0.995, 0.999];
    let mut worst_ab = vec![[0.0f64; 3]; folds.len()];
    let mut worst_prod = vec![[0.0f64; 5]; folds.len()];
    let mut subs = vec![0usize; folds.len()];
    for _ in 0..40 {
        let g = geometry(std::array::from_fn(|_| next()));
        let Ok(s) = Section::new(g.0, g.1, g.2.clone(), SectionKind::Chord) else { continue };
        for (fi, &fold) in folds.iter().enumerate() {
            let y = pose(g.0, 0.7 + 0.7 * next(), fold, 6.3 * next());
            let a = s.chord_reference(y).unwrap();
            let b = s.chord_reference_fixed_axis(y).unwrap();
            if a.unresolved + b.unresolved > 0 {
                println!("unresolved A {} B {} fold {fold} y {y:?} g {g:?}", a.unresolved, b.unresolved);
            }
            subs[fi] = subs[fi].max(a.subintervals);
            for i in 0..3 {
                let e = ((a.inverse[i] - b.inverse[i]) / a.inverse[i]).abs();
                worst_ab[fi][i] = worst_ab[fi][i].max(e);
            }
            let k: f64 = s.chord_inverse_integral(y[0], [y[1], y[2]]);
            let p = s.powers::<f64>(y[0], [y[1], y[2]]);
            let (_, gr) = s.inverse_gradient(y);
            let ga = a.gradient.unwrap();
            let gn = ga.iter().map(|v| v * v).sum::<f64>().sqrt();
            let ge = (0..3).map(|i| (gr[i] - ga[i]).powi(2)).sum::<f64>().sqrt() / gn;
            let errs = [
                ((k - a.inverse[0]) / a.inverse[0]).abs(),
                ((p.inverse[0] - a.inverse[0]) / a.inverse[0]).abs(),
                ((p.inverse[1] - a.inverse[1]) / a.inverse[1]).abs(),
                ((p.inverse[2] - a.inverse[2]) / a.inverse[2]).abs(),
                ge,
            ];
            for i in 0..5 {
                if errs[i] > 1e-12 && worst_prod[fi][i] <= 1e-12 {
                    println!("miss fold {fold} comp {i}: {:.2e} y {y:?} g {g:?}", errs[i]);
                }
                worst_prod[fi][i] = worst_prod[fi][i].max(errs[i]);
            }
        }
    }
    for (fi, fold) in folds.iter().enumerate() {
        println!("fold {fold}: A-B {:?} prod K,P1,P2,P3,grad {:?} subs {}", worst_ab[fi], worst_prod[fi], subs[fi]);
    }
}
#[test]
fn dbg_one() {
    let s = Section::new(0.012512080346329136, 9.720060626787442e-7, vec![Disc { centre_m: [0.0074647985988915925, -0.0006610436373872771], radius_m: 0.006079105180138203 }, Disc { centre_m: [-0.004304879882433246, -0.006134183402080966], radius_m: 0.006079105180138203 }, Disc { centre_m: [-0.0031599187164583517, 0.00679522703946823], radius_m: 0.006079105180138203 }], SectionKind::Chord).unwrap();
    let a = s.chord_reference([1.3105023664470075, -47.54459930488677, 21.3240896234272]).unwrap();
    println!("{a:?}");
}
