//! The chord section's rule near the fold limit: the boundary rule over all of ∂Ω (the field
//! `G = P φ(b·P/λ1)/λ1` of the parent module, nodes `(X, Z, w (P·n) ds)`), on pieces graded
//! geometrically toward the integrand's singularity and node counts from the Bernstein-ellipse
//! bound, formed per pose. It is taken where the decomposed rule (`decomposed.rs`) admits no rule
//! on some arc.
//!
//! On a circle (centre c, radius R) `λ1 + 2a·P = u + v cos(t − β)` with `u = λ1 + 2a·c`,
//! `v = 2Rκ`, `β` the direction of `a`: the integrand is analytic in the angle t except at
//! `t = β + π ± i acosh(u/v)` (`u > v`; `acosh(u/v) → 0` at the fold limit on the outer circle) or
//! at the real angles `β + π ± acos(u/v)` (`u ≤ v`, off ∂Ω). A fixed rule on a quarter turn errs
//! like `ρ^(−2n)` with `ρ → 1` as the singularity nears the real axis; here each arc on ∂Ω is
//! split at its point `t0` nearest the singularity, and from `t0` outwards the pieces grow with
//! their distance from it: a piece starting at distance D has length `GRADE · D` (at most a
//! quarter turn), so that the singularity stays a fixed number of half-widths away from every
//! piece and its Bernstein ellipse `ρ` stays bounded below (lengths grow by `1 + GRADE` per
//! piece: a few pieces per side even at 99.99 % of the limit). Each piece takes the fewest
//! Gauss nodes of the decomposed rule's levels for which, with the singularity's offset from the
//! piece's centre shrunk by the decomposed rule's `SAFETY`, `ρ^(−2n)` meets its 1e-17 bound
//! and the trigonometric factor `P·n` its remainder floor (the same constants and Gauss rules as
//! the decomposed rule's table). The nodes depend on `y` only through f64 comparisons, so every
//! scalar type sees the same nodes.
//!
//! Against the reference rule (`tests/chord_reference.rs`) the chord section holds 1e-12 relative
//! in K, the Yeoh powers, the gradient and the Hessian up to 99.9 % of the limit (worst 3e-13,
//! in K3 and the Hessian), and to 99.99 % up to 2e-12 there: the rounding of the nodes'
//! positions (~1e-16 in ε against `1 + ε ~ 1 − fold` near the pole), not the rule — halving
//! `GRADE` changes none of those errors. On the paper's module 1 the rule takes 200–400 nodes
//! from 90 % to 99.99 % of the limit; the nodes are formed per pose into a reused thread-local
//! buffer (one sine and cosine per symmetric pair), ~6–8× the instructions of the decomposed
//! rule at moderate bends (`examples/fold_cost.rs`).

use super::boundary::{arc_node_at, section_circles, CircleArcs};
use super::decomposed::{
    gauss_rules, ln_gauss_remainder, BERNSTEIN_LOG, FLOOR_TOL, LEVELS, SAFETY,
};
use super::{Disc, Section};
use std::cell::RefCell;
use std::f64::consts::PI;

/// A piece starting at distance D from the singularity (complex, in the angle) is `GRADE · D`
/// long, so consecutive pieces grow by `1 + GRADE`.
const GRADE: f64 = 2.0;

/// The longest piece \[rad\]: a quarter turn, as the fixed boundary rule.
const LONGEST_PIECE: f64 = 0.5 * PI;

/// At most this many pieces on either side of the split point (the last takes the rest of the
/// arc): bounds the work of a pose whose singularity lies on ∂Ω (outside the validity limit).
const MOST_PIECES_PER_SIDE: usize = 40;

/// The arcs of ∂Ω (every circle's sub-arcs on the boundary, normal out of Ω).
#[derive(Debug, Clone, PartialEq, Default)]
pub(super) struct GradedRule {
    /// The circles with arcs on ∂Ω, their arcs reduced to those on ∂Ω.
    circles: Vec<CircleArcs>,
}

thread_local! {
    /// The nodes of the last pose, reused: no allocation per evaluation once it has grown.
    static NODES: RefCell<Vec<[f64; 3]>> = const { RefCell::new(Vec::new()) };
}

impl GradedRule {
    /// The rule of the section `r_So = ro`, `r_Si = ri`, chamber discs `holes` \[m\].
    pub(super) fn new(ro: f64, ri: f64, holes: &[Disc]) -> GradedRule {
        let circles = section_circles(ro, ri, holes)
            .into_iter()
            .filter_map(|mut c| {
                c.arcs.retain(|arc| arc.2);
                (!c.arcs.is_empty()).then_some(c)
            })
            .collect();
        GradedRule { circles }
    }

    /// Calls `visit` on the rule's nodes `(X, Z, w (P·n) ds)` at `y = (λ1, a_X, a_Z)` and returns
    /// what it returns.
    pub(super) fn visit<R>(&self, y: [f64; 3], visit: impl FnOnce(&[[f64; 3]]) -> R) -> R {
        NODES.with(|cell| match cell.try_borrow_mut() {
            Ok(mut nodes) => {
                nodes.clear();
                self.nodes_into(y, &mut nodes);
                visit(&nodes)
            }
            // Only if `visit` itself evaluates the rule again.
            Err(_) => {
                let mut nodes = Vec::new();
                self.nodes_into(y, &mut nodes);
                visit(&nodes)
            }
        })
    }

    /// Appends the nodes at `y` to `out`.
    fn nodes_into(&self, y: [f64; 3], out: &mut Vec<[f64; 3]>) {
        let kappa = y[1].hypot(y[2]);
        let beta = y[2].atan2(y[1]);
        for circle in &self.circles {
            let singularity = Singularity::of(circle, y, kappa, beta);
            if circle.whole {
                // A whole circle: split at the angle nearest the singularity, half a turn each way.
                let t0 = singularity.real().first().copied().unwrap_or(0.0);
                side(circle, &singularity, t0, PI, 1.0, out);
                side(circle, &singularity, t0, PI, -1.0, out);
                continue;
            }
            for &(a, b, _) in &circle.arcs {
                let t0 = singularity.nearest_point(a, b);
                side(circle, &singularity, t0, b - t0, 1.0, out);
                side(circle, &singularity, t0, t0 - a, -1.0, out);
            }
        }
    }
}

/// Where `u + v cos(t − β)` vanishes on one circle, as offsets in the angle: real parts (mod 2π,
/// the first `count` of `real`) and the common imaginary part; none when κ = 0.
struct Singularity {
    real: [f64; 2],
    count: usize,
    imag: f64,
}

impl Singularity {
    fn of(circle: &CircleArcs, y: [f64; 3], kappa: f64, beta: f64) -> Singularity {
        let c = circle.disc.centre_m;
        let u = y[0] + 2.0 * (y[1] * c[0] + y[2] * c[1]);
        let v = 2.0 * circle.disc.radius_m * kappa;
        let opposite = beta + PI;
        if !(v > 0.0 && u.is_finite() && v.is_finite()) {
            Singularity {
                real: [0.0; 2],
                count: 0,
                imag: 0.0,
            }
        } else if u > v {
            // acosh(1 + δ) = ln(1 + δ + √(δ(2 + δ))), δ = (u − v)/v: its digits near the limit.
            let d = (u - v) / v;
            Singularity {
                real: [opposite, 0.0],
                count: 1,
                imag: (d + (d * (2.0 + d)).sqrt()).ln_1p(),
            }
        } else {
            let off = (u / v).max(-1.0).acos();
            Singularity {
                real: [opposite - off, opposite + off],
                count: 2,
                imag: 0.0,
            }
        }
    }

    /// The real parts.
    fn real(&self) -> &[f64] {
        &self.real[..self.count]
    }

    /// Distance in the complex angle from the real angle `t` to the nearest singularity (∞ if
    /// none).
    fn distance(&self, t: f64) -> f64 {
        let im2 = self.imag * self.imag;
        self.real()
            .iter()
            .map(|&p| {
                let re = wrap(t - p);
                (re * re + im2).sqrt()
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// The point of the arc `[a, b]` nearest the singularity: an end or the angle of a real part
    /// that the arc holds.
    fn nearest_point(&self, a: f64, b: f64) -> f64 {
        let mut best = (self.distance(a), a);
        let mut consider = |t: f64| {
            let d = self.distance(t);
            if d < best.0 {
                best = (d, t);
            }
        };
        consider(b);
        for &p in self.real() {
            let t = a + (p - a).rem_euclid(2.0 * PI);
            if t <= b {
                consider(t);
            }
        }
        best.1
    }

    /// The smallest Bernstein-ellipse parameter `ρ` of the singularities for the piece of centre
    /// `m` and half-width `h` \[rad\], their offsets shrunk by [`SAFETY`] (∞ if none).
    fn rho(&self, m: f64, h: f64) -> f64 {
        self.real()
            .iter()
            .map(|&p| bernstein_rho(SAFETY * wrap(p - m) / h, SAFETY * self.imag / h))
            .fold(f64::INFINITY, f64::min)
    }
}

/// `x` wrapped to `[−π, π)`.
fn wrap(x: f64) -> f64 {
    (x + PI).rem_euclid(2.0 * PI) - PI
}

/// `ρ = |z + √(z² − 1)|` (the branch with `ρ ≥ 1`) of `z = x + i y`: the ellipse with foci ±1
/// through z.
fn bernstein_rho(x: f64, y: f64) -> f64 {
    // w = √(z² − 1), principal branch; z² − 1 = (x² − y² − 1) + 2xy i.
    let (re, im) = (x * x - y * y - 1.0, 2.0 * x * y);
    let modulus = re.hypot(im);
    let wr = (0.5 * (modulus + re)).max(0.0).sqrt();
    let wi = (0.5 * (modulus - re)).max(0.0).sqrt().copysign(im);
    let plus = (x + wr).hypot(y + wi);
    let minus = (x - wr).hypot(y - wi);
    plus.max(minus)
}

/// Gauss points for a piece of half-width `h` \[rad\] whose nearest singularity has ellipse
/// parameter `rho`: the fewest of the decomposed rule's levels with `ρ^(−2n)` at its bound and
/// the trigonometric factor's remainder below its floor, at most the finest level.
fn points_for(h: f64, rho: f64) -> usize {
    let need = if rho > 1.0 {
        BERNSTEIN_LOG / rho.ln()
    } else {
        f64::INFINITY
    };
    LEVELS
        .iter()
        .copied()
        .find(|&n| {
            n as f64 >= need
                && ln_gauss_remainder(n) + 2.0 * n as f64 * (2.0 * h * 3.0).ln() <= FLOOR_TOL.ln()
        })
        .unwrap_or(LEVELS[LEVELS.len() - 1])
}

/// The graded pieces of one side of a split point: from `t0` a length `len` \[rad\] in direction
/// `dir` (±1), their nodes appended to `out`.
fn side(
    circle: &CircleArcs,
    singularity: &Singularity,
    t0: f64,
    len: f64,
    dir: f64,
    out: &mut Vec<[f64; 3]>,
) {
    if !(len > 0.0) {
        return;
    }
    let mut start = 0.0;
    for piece in 0..MOST_PIECES_PER_SIDE {
        let rest = len - start;
        let mut step = (GRADE * singularity.distance(t0 + dir * start)).min(LONGEST_PIECE);
        // The last piece takes the rest; so does a piece that would leave a sliver.
        let last = piece + 1 == MOST_PIECES_PER_SIDE || step >= 0.75 * rest;
        if last {
            step = rest;
        }
        let (p, q) = (t0 + dir * start, t0 + dir * (start + step));
        let (m, h) = (0.5 * (p + q), 0.5 * step);
        let n = points_for(h, singularity.rho(m, h));
        // The nodes m ± h x of a symmetric pair from one sine and cosine of h x (rule[i] and
        // rule[n − 1 − i] are −x and x).
        let rule = &gauss_rules()[n];
        let (sm, cm) = m.sin_cos();
        for i in 0..n / 2 {
            let (x, w) = rule[n - 1 - i];
            let (s, c) = (h * x).sin_cos();
            out.push(arc_node_at(circle, cm * c + sm * s, sm * c - cm * s, w * h));
            out.push(arc_node_at(circle, cm * c - sm * s, sm * c + cm * s, w * h));
        }
        if n % 2 == 1 {
            let (x, w) = rule[n / 2];
            let (s, c) = (m + h * x).sin_cos();
            out.push(arc_node_at(circle, c, s, w * h));
        }
        if last {
            return;
        }
        start += step;
    }
}

impl Section {
    /// Number of nodes of the graded rule near the fold limit at `y = (λ1, a_X, a_Z)` (the rule the
    /// chord section takes where [`chord_node_count`](Self::chord_node_count) is `None`;
    /// diagnostics, benchmarks, tests); 0 for the closed kind.
    pub fn graded_node_count(&self, y: [f64; 3]) -> usize {
        self.fallback.visit(y, |nodes| nodes.len())
    }
}

#[cfg(test)]
mod tests {
    use super::super::{triad, SectionKind};
    use super::*;

    fn module_1() -> Section {
        Section::new(
            0.0141,
            0.0025,
            triad(0.0122, 0.0092, 0.0),
            SectionKind::Chord,
        )
        .unwrap()
    }

    /// `y` at `fold` of the limit `2κ r_So = λ1` on module 1, λ1 = 1, direction `dir`.
    fn pose(fold: f64, dir: f64) -> [f64; 3] {
        let k = fold * 0.5 / 0.0141;
        [1.0, k * dir.cos(), k * dir.sin()]
    }

    /// The rule's size grows like the log of the singularity's distance: on the paper's module 1
    /// (chambers protruding), in 24 directions, a few hundred nodes from 95 % to 99.99 % of the
    /// limit; and at κ = 0 it integrates the area to rounding (the section's
    /// own area is the decomposed rule's).
    #[test]
    fn node_counts_grow_slowly_toward_the_limit() {
        let s = module_1();
        let mut most = [0usize; 4];
        for d in 0..24 {
            let dir = d as f64 * PI / 12.0 + 0.05;
            for (m, fold) in most.iter_mut().zip([0.95, 0.99, 0.999, 0.9999]) {
                *m = (*m).max(s.graded_node_count(pose(fold, dir)));
            }
        }
        // 228, 276, 338 and 386 nodes at most; the fixed rule of 48 nodes per quarter turn
        // it replaces took 463 at every pose.
        assert!(most[0] <= 260 && most[3] <= 430, "{most:?}");
        assert!(most.windows(2).all(|w| w[0] <= w[1]), "{most:?}");
        let area: f64 = s.chord_inverse_integral_fallback(1.0, [0.0, 0.0]);
        assert!((area - s.area_m2()).abs() <= 1e-15 * area, "{area}");
    }

    /// Poses at and past the fold limit (outside the validity domain, refused upstream) still give
    /// a bounded rule: at most [`MOST_PIECES_PER_SIDE`] pieces per side of every arc.
    #[test]
    fn poses_past_the_limit_give_a_bounded_rule() {
        let s = module_1();
        let arcs: usize = s.fallback.circles.iter().map(|c| c.arcs.len()).sum();
        for fold in [1.0, 1.0 + 1e-12, 1.5, 10.0] {
            for d in 0..8 {
                let n = s.graded_node_count(pose(fold, d as f64 * 0.8));
                assert!(n <= arcs * 2 * MOST_PIECES_PER_SIDE * 64, "{n}");
            }
        }
        for y in [
            [1.0, f64::NAN, 0.0],
            [f64::INFINITY, 1.0, 1.0],
            [0.0, 0.0, 0.0],
        ] {
            assert!(s.graded_node_count(y) > 0);
        }
    }

    /// On a section where the closed form applies (passage, three interior chambers, one near the
    /// outer surface), the graded rule against the library's closed form from 90 % to 99.99 % of
    /// the limit in 12 directions: K to 2e-14 plus the closed form's own rounding
    /// (`1e-15/√(1 − fold²)`), and its gradient and Hessian by AD through the rule to the closed
    /// form's rounding (`1e-14/(1 − fold²)^1.5`).
    #[test]
    fn graded_rule_equals_the_closed_form() {
        use nalgebra::SVector;
        use num_dual::{hessian, Dual2SVec64};
        let mut holes = triad(0.008, 0.003, 0.3);
        holes.push(Disc {
            centre_m: [-0.0105, 0.004],
            radius_m: 0.0025,
        });
        let chord = Section::new(0.0141, 0.0025, holes.clone(), SectionKind::Chord).unwrap();
        let closed = Section::new(0.0141, 0.0025, holes, SectionKind::Closed).unwrap();
        for l1 in [0.8, 1.2] {
            for fold in [0.9, 0.97, 0.99, 0.999, 0.9999] {
                for d in 0..12 {
                    let k = fold * 0.5 * l1 / 0.0141;
                    let dir = d as f64 * PI / 6.0 + 0.1;
                    let y = [l1, k * dir.cos(), k * dir.sin()];
                    let got: f64 = chord.chord_inverse_integral_fallback(y[0], [y[1], y[2]]);
                    let want = closed.closed_inverse_powers::<f64>(y[0], [y[1], y[2]])[0];
                    let room = 1.0 - fold * fold;
                    assert!(
                        (got - want).abs() <= (2e-14 + 1e-15 / room.sqrt()) * want,
                        "K at {fold}: {got} vs {want}"
                    );
                    let f = |v: SVector<Dual2SVec64<3>, 3>| {
                        chord.chord_inverse_integral_fallback(v[0], [v[1], v[2]])
                    };
                    let (_, g, h) = hessian(f, &SVector::from(y));
                    let exact = closed.closed_inverse_hessian(y);
                    let tol = 1e-14 / room.powf(1.5);
                    let gw = SVector::<f64, 3>::from(exact.grad);
                    assert!(
                        (g - gw).norm() <= tol * gw.norm(),
                        "gradient at {fold}: {g} vs {gw}"
                    );
                    let mut idx = 0;
                    let mut scale: f64 = 0.0;
                    let mut diff: f64 = 0.0;
                    for i in 0..3 {
                        for j in i..3 {
                            scale = scale.max(exact.hess[idx].abs());
                            diff = diff.max((h[(i, j)] - exact.hess[idx]).abs());
                            idx += 1;
                        }
                    }
                    assert!(
                        diff <= tol * scale,
                        "Hessian at {fold}: {diff:e} of {scale:e}"
                    );
                }
            }
        }
    }

    /// ρ of points on the ellipse of foci ±1 and semi-axes cosh r, sinh r is e^r.
    #[test]
    fn bernstein_rho_of_points_on_an_ellipse() {
        for r in [0.01f64, 0.1, 0.5, 1.0, 2.0] {
            for k in 0..16 {
                let t = k as f64 * PI / 8.0 + 0.1;
                let (x, y) = (r.cosh() * t.cos(), r.sinh() * t.sin());
                let rho = bernstein_rho(x, y);
                assert!((rho - r.exp()).abs() <= 1e-13 * r.exp(), "{r} {t}: {rho}");
            }
        }
        // On the segment [−1, 1]: ρ = 1.
        assert!((bernstein_rho(0.3, 0.0) - 1.0).abs() < 1e-15);
    }
}
