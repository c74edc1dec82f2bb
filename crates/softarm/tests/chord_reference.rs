//! The chord section's reference rules (`Section::chord_reference`, across the gradient of η;
//! `Section::chord_reference_fixed_axis`, along the X axis) proved against closed forms and each
//! other up to the fold limit `2κ r_So = λ1`, and the chord rule the model evaluates held to them.

use proptest::prelude::*;
use softarm::section::{ChordReference, Disc, Section, SectionKind};
use std::f64::consts::PI;

/// `y = (λ1, a_X, a_Z)` at `fold` of the validity limit `2κ r_So = λ1`, bending direction `dir`.
fn pose(ro: f64, l1: f64, fold: f64, dir: f64) -> [f64; 3] {
    let k = fold * 0.5 * l1 / ro;
    [l1, k * dir.cos(), k * dir.sin()]
}

/// Three chamber discs of radius `r` with axes on a circle of radius `rc`, the first at polar
/// angle `first` \[rad\] and the others 120° on.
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

/// The Hessian of one disc's K1 in `y` (upper triangle), signed: `K1 = 2πR² t(u, k)`,
/// `t = 1/(u + D)`, `u = λ1 + 2a·c`, `k = κ²`, `D = √(u² − 4R²k)` factored as in
/// [`disc_closed_form`]; `t_uu = 1/D³`, `t_uk = −(4R² t/(2D²))(t + 1/D)`,
/// `t_kk = ((4R²)² t²/(2D²))(t + 1/(2D))`, `t_k = 4R² t²/(2D)`, with `u_y = (1, 2c)`,
/// `k_y = (0, 2a)`, `k_yy = diag(0, 2, 2)`.
fn disc_closed_hessian(sign: f64, c: [f64; 2], r: f64, y: [f64; 3]) -> [f64; 6] {
    let kappa = y[1].hypot(y[2]);
    let u = y[0] + 2.0 * (y[1] * c[0] + y[2] * c[1]);
    let d = ((-2.0 * r).mul_add(kappa, u) * (2.0 * r).mul_add(kappa, u)).sqrt();
    let c4 = 4.0 * r * r;
    let t = 1.0 / (u + d);
    let t_k = c4 * t * t / (2.0 * d);
    let t_uu = 1.0 / (d * d * d);
    let t_uk = -(c4 * t / (2.0 * d * d)) * (t + 1.0 / d);
    let t_kk = (c4 * c4 * t * t / (2.0 * d * d)) * (t + 0.5 / d);
    let du = [1.0, 2.0 * c[0], 2.0 * c[1]];
    let dk = [0.0, 2.0 * y[1], 2.0 * y[2]];
    let weight = sign * 2.0 * PI * r * r;
    let mut h = [0.0; 6];
    let mut idx = 0;
    for i in 0..3 {
        for j in i..3 {
            let d2k = if i == j && i > 0 { 2.0 } else { 0.0 };
            h[idx] = weight
                * (t_uu * du[i] * du[j]
                    + t_uk * (du[i] * dk[j] + dk[i] * du[j])
                    + t_kk * dk[i] * dk[j]
                    + t_k * d2k);
            idx += 1;
        }
    }
    h
}

/// The closed form of a section whose discs are disjoint and inside the annulus: the outer disc
/// minus the passage and the holes.
fn closed_section(ro: f64, ri: f64, holes: &[Disc], y: [f64; 3]) -> ([f64; 3], [f64; 3], [f64; 6]) {
    let mut discs = vec![(1.0, [0.0, 0.0], ro)];
    if ri > 0.0 {
        discs.push((-1.0, [0.0, 0.0], ri));
    }
    discs.extend(holes.iter().map(|h| (-1.0, h.centre_m, h.radius_m)));
    let (mut k, mut g, mut h) = ([0.0; 3], [0.0; 3], [0.0; 6]);
    for (sign, c, r) in discs {
        let (dk, dg) = disc_closed_form(sign, c, r, y);
        for i in 0..3 {
            k[i] += dk[i];
            g[i] += dg[i];
        }
        for (hi, dh) in h.iter_mut().zip(disc_closed_hessian(sign, c, r, y)) {
            *hi += dh;
        }
    }
    (k, g, h)
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

fn norm(v: [f64; 3]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Relative distance of two gradients (by the norm of the second).
fn rel_vec(a: [f64; 3], b: [f64; 3]) -> f64 {
    norm([a[0] - b[0], a[1] - b[1], a[2] - b[2]]) / norm(b)
}

/// Relative distance of two Hessians (upper triangles, Frobenius norm of the second).
fn rel_hess(a: [f64; 6], b: [f64; 6]) -> f64 {
    let weight = [1.0, 2.0, 2.0, 1.0, 2.0, 1.0];
    let n = |v: [f64; 6]| (0..6).map(|i| weight[i] * v[i] * v[i]).sum::<f64>().sqrt();
    n(std::array::from_fn(|i| a[i] - b[i])) / n(b)
}

/// Both reference rules at `y`, each resolved everywhere.
fn references(s: &Section, y: [f64; 3]) -> (ChordReference, ChordReference) {
    let across = s.chord_reference(y).expect("inside the limit");
    let along = s.chord_reference_fixed_axis(y).expect("inside the limit");
    assert_eq!(
        (across.unresolved, along.unresolved),
        (0, 0),
        "unresolved subintervals at {y:?}"
    );
    (across, along)
}

/// The fixed-axis rule's tolerance at `fold` of the limit: the rounding of the boundary's
/// position near the pole (ulp of r_So) moves `λ1 + 2a·P` there by ~1e-16 λ1, which K2 and K3
/// feel as the pole nears (K1 hardly); the rule across the gradient forms that distance exactly.
fn fixed_axis_tolerance(fold: f64) -> [f64; 3] {
    if fold <= 0.99 {
        [2e-14, 5e-14, 1e-13]
    } else if fold <= 0.999 {
        [2e-14, 5e-13, 2e-12]
    } else {
        [1e-13, 5e-12, 2e-11]
    }
}

/// The reference rules against the closed form, exact at any pose inside the limit, on sections
/// where it applies (solid, annulus, interior triads, four holes one of them near the outer
/// surface), from κ = 0 to 99.99 % of the fold limit, in every direction: the rule across the
/// gradient to 2e-15 in K1, K2, K3 and the gradient of K1, the fixed-axis rule to its
/// tolerance.
#[test]
fn reference_rules_equal_the_closed_form_up_to_the_fold_limit() {
    let mut four = triad(0.006, 0.002, 0.4);
    four.push(Disc {
        centre_m: [-0.0095, 0.003],
        radius_m: 0.0025,
    });
    let geometries = [
        (0.0141, 0.0, vec![]),
        (0.0141, 0.0025, vec![]),
        (0.0141, 0.0025, triad(0.008, 0.003, 0.3)),
        (0.0148, 0.0073, triad(0.0105, 0.0025, 1.0)),
        (0.0125, 0.0, four),
    ];
    for (ro, ri, holes) in geometries {
        assert!(Section::survey(ro, ri, &holes).closed_form_applies);
        let s = Section::new(ro, ri, holes.clone(), SectionKind::Chord).unwrap();
        let closed = Section::new(ro, ri, holes.clone(), SectionKind::Closed).unwrap();
        for l1 in [0.75, 1.05, 1.35] {
            for fold in [0.0, 1e-12, 1e-8, 0.3, 0.8, 0.95, 0.99, 0.999, 0.9999] {
                for d in 0..6 {
                    let y = pose(ro, l1, fold, 0.3 + d as f64 * PI / 3.0);
                    let (want, want_grad, want_hess) = closed_section(ro, ri, &holes, y);
                    let (across, along) = references(&s, y);
                    let tol = fixed_axis_tolerance(fold);
                    for m in 0..3 {
                        let e = rel(across.inverse[m], want[m]);
                        assert!(e <= 2e-15, "K{}: {e:e} at fold {fold}, {y:?}", m + 1);
                        let e = rel(along.inverse[m], want[m]);
                        assert!(e <= tol[m], "fixed axis K{}: {e:e} at fold {fold}", m + 1);
                    }
                    let e = rel_vec(across.gradient.unwrap(), want_grad);
                    assert!(e <= 2e-15, "gradient: {e:e} at fold {fold}, {y:?}");
                    assert!(along.gradient.is_none() && along.hessian.is_none());
                    let e = rel_hess(across.hessian.unwrap(), want_hess);
                    assert!(e <= 3e-15, "Hessian: {e:e} at fold {fold}, {y:?}");
                    // The library's closed form, D = √(u² − 4R²κ²) unfactored, agrees to its
                    // rounding (which grows as 1 − fold² shrinks).
                    let library = closed.closed_inverse_powers::<f64>(y[0], [y[1], y[2]]);
                    for m in 0..3 {
                        let e = rel(across.inverse[m], library[m]);
                        let tol = 1e-15 / (1.0 - fold * fold).powf(0.5 + m as f64);
                        assert!(e <= tol, "library closed K{}: {e:e} at fold {fold}", m + 1);
                    }
                    let e = rel_hess(
                        across.hessian.unwrap(),
                        closed.closed_inverse_hessian(y).hess,
                    );
                    assert!(
                        e <= 1e-14 / (1.0 - fold * fold).powf(1.5),
                        "library closed Hessian: {e:e} at fold {fold}"
                    );
                }
            }
        }
    }
}

/// Poses the reference rules refuse: at or past the fold limit, λ1 ≤ 0, non-finite numbers.
#[test]
fn reference_rules_refuse_poses_outside_the_limit() {
    let s = Section::new(
        0.0141,
        0.0025,
        triad(0.0122, 0.0092, 0.0),
        SectionKind::Chord,
    )
    .unwrap();
    for y in [
        pose(0.0141, 1.0, 1.0, 0.5),
        pose(0.0141, 1.0, 1.2, 2.0),
        [0.0, 0.0, 0.0],
        [-1.0, 1.0, 0.0],
        [f64::NAN, 0.0, 0.0],
        [1.0, f64::INFINITY, 0.0],
    ] {
        assert!(s.chord_reference(y).is_none(), "{y:?}");
        assert!(s.chord_reference_fixed_axis(y).is_none(), "{y:?}");
    }
}

fn unit7() -> impl Strategy<Value = [f64; 7]> {
    prop::array::uniform7(0.0f64..1.0)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, .. ProptestConfig::default() })]

    /// The two reference rules (slices across the gradient of η, slices along X) agree on random
    /// sections with protruding and overlapping holes, holes cutting the passage and solid
    /// bodies, from κ = 0 to 99.9 % of the fold limit: K1 to 2e-14, K2 and K3 to the fixed-axis
    /// rule's tolerance.
    #[test]
    fn reference_rules_agree_on_random_sections(
        u in unit7(),
        l1 in 0.7f64..1.4,
        fold in prop_oneof![Just(0.0), Just(1e-12), Just(1e-8), 0.0f64..0.99, 0.99f64..0.999],
        dir in 0.0f64..6.3,
    ) {
        let g = geometry(u);
        let Ok(s) = Section::new(g.0, g.1, g.2.clone(), SectionKind::Chord) else { return Ok(()) };
        let y = pose(g.0, l1, fold, dir);
        let (across, along) = references(&s, y);
        let tol = fixed_axis_tolerance(fold);
        for m in 0..3 {
            let e = rel(along.inverse[m], across.inverse[m]);
            prop_assert!(e <= tol[m], "K{}: {e:e} at fold {fold}", m + 1);
        }
    }

    /// The chord rule the model evaluates against the reference across the gradient, to 1e-12
    /// relative on random sections, from κ = 0 exactly and κ → 0 (1e-12 and 1e-8 of the limit)
    /// to 99.9 % of the fold limit: `K` (`chord_inverse_integral`), the Yeoh powers `K1, K2, K3`
    /// (`powers`), the gradient and the Hessian of `K` (`inverse_gradient`, `inverse_hessian`).
    /// Beyond ~95 % of the limit the rule is the graded rule (`section/graded.rs`).
    #[test]
    fn chord_rule_equals_the_reference(
        u in unit7(),
        l1 in 0.7f64..1.4,
        fold in prop_oneof![
            Just(0.0), Just(1e-12), Just(1e-8), 0.0f64..0.8, 0.8f64..0.95, 0.95f64..0.999
        ],
        dir in 0.0f64..6.3,
    ) {
        let g = geometry(u);
        let Ok(s) = Section::new(g.0, g.1, g.2.clone(), SectionKind::Chord) else { return Ok(()) };
        let y = pose(g.0, l1, fold, dir);
        let errors = chord_rule_errors(&s, y);
        let names = ["K", "K1", "K2", "K3", "gradient of K", "Hessian of K"];
        for (what, e) in names.iter().zip(errors) {
            prop_assert!(e <= 1e-12, "{what}: {e:e} at fold {fold}, {y:?}, {g:?}");
        }
    }
}

/// Relative errors of the chord rule against the reference at `y`: `K`, the powers `K1, K2, K3`,
/// the gradient of `K`.
fn chord_rule_errors(s: &Section, y: [f64; 3]) -> [f64; 6] {
    let across = s.chord_reference(y).expect("inside the limit");
    assert_eq!(across.unresolved, 0, "unresolved at {y:?}");
    let k: f64 = s.chord_inverse_integral(y[0], [y[1], y[2]]);
    let powers = s.powers::<f64>(y[0], [y[1], y[2]]).inverse;
    let (_, grad) = s.inverse_gradient(y);
    let want = across.inverse;
    [
        rel(k, want[0]),
        rel(powers[0], want[0]),
        rel(powers[1], want[1]),
        rel(powers[2], want[2]),
        rel_vec(grad, across.gradient.unwrap()),
        rel_hess(s.inverse_hessian(y).hess, across.hessian.unwrap()),
    ]
}

/// The paper's two modules in 24 bending directions, λ1 from 0.8 to 1.25, up to 99.9 % of the
/// fold limit: the chord rule to 1e-12 of the reference in K, K1, K2, K3, the gradient and the
/// Hessian of K.
#[test]
fn chord_rule_equals_the_reference_on_the_paper_modules() {
    for (ro, ri, holes) in [
        (0.0141, 0.0025, triad(0.0122, 0.0092, 0.0)),
        (0.0148, 0.0073, triad(0.0131, 0.0035, 0.0)),
    ] {
        let s = Section::new(ro, ri, holes, SectionKind::Chord).unwrap();
        for l1 in [0.8, 1.0, 1.25] {
            for fold in [0.0, 1e-12, 1e-8, 0.5, 0.8, 0.9, 0.95, 0.97, 0.99, 0.999] {
                for d in 0..24 {
                    let y = pose(ro, l1, fold, d as f64 * PI / 12.0);
                    for (i, e) in chord_rule_errors(&s, y).into_iter().enumerate() {
                        assert!(e <= 1e-12, "quantity {i}: {e:e} at fold {fold}, {y:?}");
                    }
                }
            }
        }
    }
}

/// Errors in short exponent form.
fn short(v: &[f64]) -> String {
    v.iter()
        .map(|e| format!("{e:.1e}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The criterion up to the fold limit: random sections and poses in bands of the fold limit from
/// κ = 0 (every 50th case κ = 0, 1e-12 or 1e-8 of the limit) to 99.9 %; the chord rule (K, K1,
/// K2, K3, gradient, Hessian of K) to 1e-12 of the reference across the gradient, and the
/// fixed-axis reference to its tolerance. Beyond ~95 % the chord rule takes the graded rule
/// (`section/graded.rs`). `--nocapture` prints the worst relative error per band (the heavier
/// sweep to 99.99 %: `chord_rule_to_the_fold_limit_heavy`, ignored).
#[test]
fn chord_rule_to_the_fold_limit() {
    fold_limit_sweep(700, &[0.0, 0.8, 0.95, 0.97, 0.99, 0.999]);
}

/// [`chord_rule_to_the_fold_limit`] with 4,000 cases and bands to 99.99 % of the limit (beyond
/// 99.9 % to [`chord_tolerance`]). Run with `--ignored --nocapture`.
#[test]
#[ignore = "heavy: 4,000 sections and poses (~25 s unoptimised)"]
fn chord_rule_to_the_fold_limit_heavy() {
    fold_limit_sweep(
        4000,
        &[0.0, 0.8, 0.95, 0.96, 0.97, 0.98, 0.99, 0.999, 0.9999],
    );
}

/// `cases` random sections and poses spread over the bands of the fold limit `bands` (ascending,
/// from 0): prints the worst errors per band and asserts the chord rule to [`chord_tolerance`]
/// and the references to theirs everywhere.
fn fold_limit_sweep(cases: usize, bands: &[f64]) {
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let count = bands.len() - 1;
    let mut worst = vec![[0.0f64; 6]; count];
    let mut worst_references = vec![[0.0f64; 3]; count];
    let (mut references_ok, mut chord_ok) = (true, true);
    let mut tested = 0;
    for case in 0..cases {
        let g = geometry(std::array::from_fn(|_| next()));
        let Ok(s) = Section::new(g.0, g.1, g.2.clone(), SectionKind::Chord) else {
            continue;
        };
        let band = case % count;
        let fold = match case % 50 {
            0 => 0.0,
            1 => 1e-12,
            2 => 1e-8,
            _ => bands[band] + (bands[band + 1] - bands[band]) * next(),
        };
        let band = bands
            .windows(2)
            .position(|w| fold < w[1])
            .unwrap_or(count - 1);
        let y = pose(g.0, 0.7 + 0.7 * next(), fold, 6.3 * next());
        let tol = chord_tolerance(fold);
        for (i, (w, e)) in worst[band]
            .iter_mut()
            .zip(chord_rule_errors(&s, y))
            .enumerate()
        {
            *w = w.max(e);
            chord_ok &= e <= tol[i];
        }
        let (across, along) = references(&s, y);
        let tol = fixed_axis_tolerance(fold);
        for m in 0..3 {
            let e = rel(along.inverse[m], across.inverse[m]);
            worst_references[band][m] = worst_references[band][m].max(e);
            references_ok &= e <= tol[m];
        }
        tested += 1;
    }
    assert!(tested > cases / 2, "only {tested} valid sections");
    for (b, w) in bands.windows(2).enumerate() {
        println!(
            "fold {}..{}: chord rule K, K1, K2, K3, gradient, Hessian {}; fixed axis K1, K2, K3 {}",
            w[0],
            w[1],
            short(&worst[b]),
            short(&worst_references[b])
        );
    }
    assert!(references_ok, "the reference rules disagree");
    assert!(chord_ok, "the chord rule misses its tolerance");
}

/// The chord rule's tolerance against the reference at `fold` of the limit (K, K1, K2, K3,
/// gradient, Hessian of K): 1e-12 up to 99.9 %; beyond, the rounding of the nodes' position
/// near the pole (~1e-16 in `ε`, against `1 + ε ~ 1 − fold`) bounds K2, K3 and the derivatives, as
/// it bounds the fixed-axis reference ([`fixed_axis_tolerance`]): a finer grading leaves those
/// errors unchanged.
fn chord_tolerance(fold: f64) -> [f64; 6] {
    if fold <= 0.999 {
        [1e-12; 6]
    } else {
        [1e-13, 1e-13, 2e-12, 5e-12, 2e-12, 5e-12]
    }
}
