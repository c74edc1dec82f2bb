//! The chord section's production rule: closed discs plus a boundary correction on the arcs
//! where a circle and ∂Ω differ, with node counts adapted to the pose (see the parent module).
//!
//! By the divergence theorem with the boundary rule's field `G = P φ(b·P/λ1)/λ1`, `K = ∫_Ω dA/(λ1 +
//! 2a·P)` is the sum over the circles of the section (outer, passage, chamber discs) of the flux
//! of G through each circle's sub-arcs on ∂Ω (normal out of Ω). Per circle that flux is taken
//! either **directly** (Gauss on its arcs on ∂Ω) or as the **complement**: the full-disc closed form
//! `±2πR² t` (the closed section's, exact) minus the flux through its arcs *not* on ∂Ω (the outer
//! circle's arcs inside a hole, a hole's arcs outside the body or inside another hole or the
//! passage). The shorter set of arcs is integrated; a chamber disc that protrudes from the body is
//! taken as the complement only when its outside arcs are much shorter than its inside ones,
//! because its full disc needs `λ1 + 2a·P > 0` also outside the body.
//!
//! **Node counts.** On a circle (centre c, radius R) `λ1 + 2a·P = u + v cos(t − β)` with `u = λ1 +
//! 2a·c`, `v = 2Rκ`, `κ = |a|`: the integrand of an arc is analytic in t except where `u + v cos =
//! 0`, at `t = β + π ± i acosh(u/v)` (`u > v`) or at the real angles `β + π ± acos(u/v)` (`u ≤ v`,
//! outside Ω). Gauss–Legendre with n nodes on a piece of half-width h then errs like `ρ^(−2n)`,
//! ρ the Bernstein ellipse of the nearest singularity in the piece's variable. Each arc holds
//! rules split into 1 or 2 pieces (2 or 4 above a half turn) with n = 4…64 nodes per piece; a rule
//! is admitted at a pose when the nearest singularity lies outside the ellipse `ρ_n = e^(L/n)`,
//! `L = ½ ln(64/15 · 10¹⁷)` (Gauss's bound for 1e-17), with the distances shrunk by the safety
//! factor [`SAFETY`]: either its imaginary part (`u ≥ cosh(h sinh(L/n)/SAFETY) v`) or, for every
//! piece, its real angular distance from the piece's centre (`≥ h cosh(L/n)/SAFETY`, compared
//! through cosines). At κ → 0 every rule is admitted and the cheapest one whose n meets Gauss's
//! remainder for the trigonometric factor `P·n` alone (`(n!)⁴ (2h)^(2n)/((2n+1)((2n)!)³) ≤
//! 1e-17`) is taken. The cheapest admitted rule of each arc is used; a pose where some arc admits
//! none (or a complement disc has `u < COMPLEMENT_MARGIN v`) falls back to the boundary rule over all
//! of ∂Ω graded toward the singularity (`graded.rs`), which near the fold limit is the only rule left. Both are accurate to ~1e-15 where the switch
//! happens, so the integral is continuous there to that level (tested).
//!
//! **Series lengths.** The f64 kernels sum φ in `s = ε/(2 + ε)` through `T(s²)` in tiers of N
//! series terms (`boundary.rs`: N = 7, 9–15, 17, each evaluated by its interpolant of 6–12
//! terms). Each arc takes the tier its own range of ε needs: on an
//! arc `ε = (u − λ1 + 2R a·n(t))/λ1`, and `a·n(t)` ranges between its values at the arc's ends,
//! or up to ±κ where the arc holds the direction ±a/κ — bounds tighter than the circle's
//! `u ± v`, so that most arcs of the paper's modules take 9–14 terms rather than 17.
//!
//! **Lanes.** Each level's nodes are also stored as groups of four lanes `[X, Z, w]` (the last
//! padded with zero-weight nodes at the origin, each adding exactly zero), loaded without checks
//! by the four-lane kernels.
//!
//! Nothing depends on the bending direction: at κ = 0 every rule is admitted (v = 0) and values
//! and derivatives stay exact.

use super::boundary::{arc_node, node_groups, CircleArcs, NodeGroup};
use super::ClosedDisc;
use crate::math::gauss_legendre;
use std::f64::consts::PI;

/// Gauss points per piece of the arc rules.
pub(super) const LEVELS: [usize; 17] =
    [4, 5, 6, 7, 8, 9, 10, 11, 12, 14, 16, 20, 24, 32, 40, 48, 64];

/// `L = ½ ln(64/15 · 10¹⁷)`: the Bernstein ellipse `ρ = e^(L/n)` makes Gauss's remainder
/// `(64/15) ρ^(−2n)` of a bounded analytic integrand 1e-17.
pub(super) const BERNSTEIN_LOG: f64 = 20.3;

/// Distances to the integrand's singularities are shrunk by this factor before they are compared
/// with the ellipse, for the growth of the integrand (and of the derivatives of φ) near it.
pub(super) const SAFETY: f64 = 0.8;

/// Gauss's remainder for the trigonometric factor alone must stay below this (relative).
pub(super) const FLOOR_TOL: f64 = 1e-19;

/// A complement disc needs `u ≥ COMPLEMENT_MARGIN · v` (its full disc well inside the validity of
/// `1/(λ1 + 2a·P)`), else the pose takes the full boundary rule.
const COMPLEMENT_MARGIN: f64 = 1.05;

/// A chamber disc that protrudes from the body is a complement only when its outside arcs are
/// shorter than this share of its inside arcs.
const PROTRUDING_COMPLEMENT_SHARE: f64 = 0.75;

/// The rule: per circle with arcs, per arc its candidate Gauss rules (their nodes formed on
/// first use: a pose takes one level per arc, and most levels are never needed).
#[derive(Debug, Clone, PartialEq, Default)]
pub(super) struct Decomposition {
    circles: Vec<RuleCircle>,
    arcs: Vec<RuleArc>,
}

/// The nodes of one candidate rule: `(X, Z, ±w (P·n) ds)`, the boundary rule's node form
/// (negative weights on the complement arcs), and the same as lane groups of four for the f64
/// kernels (the last one padded with zero-weight nodes).
#[derive(Debug, Clone, PartialEq, Default)]
pub(super) struct LevelNodes {
    pub(super) nodes: Vec<[f64; 3]>,
    pub(super) groups: Vec<NodeGroup>,
}

/// A level's nodes, formed on first use; equal whenever the levels are (derived from them).
#[derive(Debug, Clone, Default)]
struct NodeCache(std::sync::OnceLock<LevelNodes>);

impl PartialEq for NodeCache {
    fn eq(&self, _: &NodeCache) -> bool {
        true
    }
}

/// A circle whose arcs enter the rule: centre, `2R`, and whether its closed disc does too.
#[derive(Debug, Clone, Copy, PartialEq)]
struct RuleCircle {
    centre_m: [f64; 2],
    two_r: f64,
    complement: bool,
}

/// One arc: the circle it lies on and its candidate rules (1 or 2 splits, each with its levels).
#[derive(Debug, Clone, PartialEq)]
struct RuleArc {
    circle: usize,
    /// Unit vectors to the arc's ends and middle, and the cosine of its half-angle (bound the
    /// range of ε on it).
    ends: [[f64; 2]; 2],
    middle: [f64; 2],
    cos_half: f64,
    splits: Vec<Split>,
    /// Every level of every split in ascending cost (ties: the split of fewer pieces first): the
    /// first one admitted is the arc's cheapest admitted rule.
    candidates: Vec<Candidate>,
}

/// One level of one split of an arc with its admission thresholds ([`Level`]), for the scan of
/// [`Decomposition::select`] in cost order.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Candidate {
    q_min: f64,
    cos_h: f64,
    sin_h: f64,
    split: u32,
    level: u32,
}

/// An arc cut into equal pieces: the unit vectors to the pieces' centres and the levels (n
/// ascending), with what forming their nodes needs.
#[derive(Debug, Clone, PartialEq)]
struct Split {
    centres: Vec<[f64; 2]>,
    levels: Vec<Level>,
    /// The circle (its normal's sign) and the sign of the weights (−1 on complement arcs).
    circle: CircleArcs,
    weight_sign: f64,
    /// The pieces' centre angles and half-width \[rad\].
    centre_angles: Vec<f64>,
    half_width: f64,
}

/// n Gauss nodes per piece and the admission thresholds (module docs).
#[derive(Debug, Clone, PartialEq)]
struct Level {
    /// Gauss points per piece.
    n: usize,
    /// Node count of the rule (pieces × n).
    cost: usize,
    /// `cosh(h sinh(L/n)/SAFETY)`: admitted when `u ≥ q_min v`.
    q_min: f64,
    /// `cos H`, `sin H`, `H = h cosh(L/n)/SAFETY` (`−∞`, 0 when H ≥ π): admitted when every piece's
    /// centre is at least H (plus the real singularities' offset) from the singularity.
    cos_h: f64,
    sin_h: f64,
    nodes: NodeCache,
}

impl Split {
    /// The nodes of `level` (formed on first use).
    fn nodes<'a>(&self, level: &'a Level) -> &'a LevelNodes {
        level.nodes.0.get_or_init(|| {
            let (h, n) = (self.half_width, level.n);
            let mut nodes = Vec::with_capacity(self.centre_angles.len() * n);
            for &tm in &self.centre_angles {
                for &(u, w) in &gauss_rules()[n] {
                    let mut node = arc_node(&self.circle, tm + h * u, w * h);
                    node[2] *= self.weight_sign;
                    nodes.push(node);
                }
            }
            LevelNodes {
                groups: node_groups(&nodes),
                nodes,
            }
        })
    }
}

/// The Gauss–Legendre rules of [`LEVELS`], indexed by n, computed once.
pub(super) fn gauss_rules() -> &'static [Vec<(f64, f64)>] {
    static RULES: std::sync::OnceLock<Vec<Vec<(f64, f64)>>> = std::sync::OnceLock::new();
    RULES.get_or_init(|| {
        (0..=LEVELS[LEVELS.len() - 1])
            .map(|n| {
                if LEVELS.contains(&n) {
                    gauss_legendre(n)
                } else {
                    Vec::new()
                }
            })
            .collect()
    })
}

/// `ln((n!)⁴/((2n+1)((2n)!)³))`: Gauss's remainder constant for the 2n-th derivative on [−1, 1]
/// scaled to an interval of length 1.
pub(super) fn ln_gauss_remainder(n: usize) -> f64 {
    static TABLE: std::sync::OnceLock<Vec<f64>> = std::sync::OnceLock::new();
    let table = TABLE.get_or_init(|| {
        let top = 2 * LEVELS[LEVELS.len() - 1];
        // ln m! for m = 0..=top.
        let mut ln_fact = vec![0.0; top + 1];
        for m in 2..=top {
            ln_fact[m] = ln_fact[m - 1] + (m as f64).ln();
        }
        (0..=LEVELS[LEVELS.len() - 1])
            .map(|n| 4.0 * ln_fact[n] - ((2 * n + 1) as f64).ln() - 3.0 * ln_fact[2 * n])
            .collect()
    });
    table[n]
}

impl Decomposition {
    /// The rule of a section from its classified circles ([`super::boundary::section_circles`]),
    /// with the discs whose closed form enters it. `ro` is the body's outer radius.
    pub(super) fn new(circles: &[CircleArcs], ro: f64) -> (Decomposition, Vec<ClosedDisc>) {
        let mut dec = Decomposition::default();
        let mut discs = Vec::new();
        for circle in circles {
            let len = |on: bool| -> f64 {
                circle
                    .arcs
                    .iter()
                    .filter(|a| a.2 == on)
                    .map(|a| a.1 - a.0)
                    .sum()
            };
            let (on_len, off_len) = (len(true), len(false));
            let [cx, cz] = circle.disc.centre_m;
            let r = circle.disc.radius_m;
            let protrudes = cx.hypot(cz) + r > ro * (1.0 + 1e-12);
            let share = if protrudes {
                PROTRUDING_COMPLEMENT_SHARE
            } else {
                1.0
            };
            let complement = off_len <= share * on_len;
            if complement {
                discs.push(ClosedDisc {
                    weight_m2: circle.sign * 2.0 * PI * r * r,
                    four_r2: 4.0 * r * r,
                    centre_m: circle.disc.centre_m,
                });
            }
            let arcs: Vec<(f64, f64)> = circle
                .arcs
                .iter()
                .filter(|a| a.2 != complement)
                .map(|a| (a.0, a.1))
                .collect();
            if arcs.is_empty() {
                continue;
            }
            let index = dec.circles.len();
            dec.circles.push(RuleCircle {
                centre_m: circle.disc.centre_m,
                two_r: 2.0 * r,
                complement,
            });
            let weight_sign = if complement { -1.0 } else { 1.0 };
            for (a, b) in arcs {
                let splits = if b - a <= PI { [1, 2] } else { [2, 4] };
                let splits: Vec<Split> = splits
                    .iter()
                    .map(|&pieces| Decomposition::split(circle, weight_sign, a, b, pieces))
                    .collect();
                let mut candidates: Vec<(usize, Candidate)> = Vec::new();
                for (si, split) in splits.iter().enumerate() {
                    for (li, level) in split.levels.iter().enumerate() {
                        candidates.push((
                            level.cost,
                            Candidate {
                                q_min: level.q_min,
                                cos_h: level.cos_h,
                                sin_h: level.sin_h,
                                split: si as u32,
                                level: li as u32,
                            },
                        ));
                    }
                }
                // Stable: on equal cost the split of fewer pieces stays first.
                candidates.sort_by_key(|c| c.0);
                let candidates = candidates.into_iter().map(|c| c.1).collect();
                let unit = |t: f64| [t.cos(), t.sin()];
                dec.arcs.push(RuleArc {
                    circle: index,
                    ends: [unit(a), unit(b)],
                    middle: unit(0.5 * (a + b)),
                    cos_half: (0.5 * (b - a)).cos(),
                    splits,
                    candidates,
                });
            }
        }
        (dec, discs)
    }

    /// The levels of one split of the arc `(a, b)` of `circle` into `pieces` equal pieces.
    fn split(circle: &CircleArcs, sign: f64, a: f64, b: f64, pieces: usize) -> Split {
        let h = 0.5 * (b - a) / pieces as f64;
        let centres: Vec<f64> = (0..pieces).map(|k| a + (2 * k + 1) as f64 * h).collect();
        let mut levels = Vec::new();
        for &n in &LEVELS {
            // The value's trigonometric factor P·n has degree 1, the gradient's (P·n) X degree 2,
            // the Hessian's (P·n) X² degree 3: a d-th harmonic scales the remainder by d^(2n).
            // Every order takes the Hessian's floor, so that every scalar type sees the same
            // nodes (the straight pose then cancels to rounding in all of them).
            if ln_gauss_remainder(n) + 2.0 * n as f64 * (2.0 * h * 3.0).ln() > FLOOR_TOL.ln() {
                continue;
            }
            let l = BERNSTEIN_LOG / n as f64;
            let q_min = (h * l.sinh() / SAFETY).cosh();
            let big_h = h * l.cosh() / SAFETY;
            let (cos_h, sin_h) = if big_h < PI {
                (big_h.cos(), big_h.sin())
            } else {
                (f64::NEG_INFINITY, 0.0)
            };
            levels.push(Level {
                n,
                cost: pieces * n,
                q_min,
                cos_h,
                sin_h,
                nodes: NodeCache::default(),
            });
        }
        Split {
            centres: centres.iter().map(|t| [t.cos(), t.sin()]).collect(),
            levels,
            circle: CircleArcs {
                disc: circle.disc,
                sign: circle.sign,
                whole: circle.whole,
                arcs: Vec::new(),
            },
            weight_sign: sign,
            centre_angles: centres,
            half_width: h,
        }
    }

    /// Calls `visit` on the node blocks the rule takes at `y = (λ1, a_X, a_Z)` and returns true, or
    /// returns false without calling it when the pose needs the full boundary rule.
    #[inline]
    pub(super) fn visit(&self, y: [f64; 3], mut visit: impl FnMut(&[[f64; 3]])) -> bool {
        self.visit_levels(y, |nodes, _| visit(&nodes.nodes))
    }

    /// As [`visit`](Self::visit), the blocks as lane groups of four nodes with the number of
    /// terms of `T(s²)` that serves every node of the block to 1e-17 (0 when some node of its
    /// circle lies outside `|s| ≤ 0.35`, `s = ε/(2 + ε)`, see `boundary.rs`).
    #[inline]
    pub(super) fn visit_groups(
        &self,
        y: [f64; 3],
        mut visit: impl FnMut(&[NodeGroup], usize),
    ) -> bool {
        self.visit_levels(y, |nodes, terms| visit(&nodes.groups, terms))
    }

    #[inline]
    fn visit_levels(&self, y: [f64; 3], mut visit: impl FnMut(&LevelNodes, usize)) -> bool {
        const INLINE: usize = 16;
        let mut inline = [(0u32, 0u32, 0u32); INLINE];
        let mut spill = Vec::new();
        if self.arcs.len() > INLINE {
            spill.resize(self.arcs.len(), (0u32, 0u32, 0u32));
        }
        let chosen: &mut [(u32, u32, u32)] = if self.arcs.len() > INLINE {
            &mut spill
        } else {
            &mut inline[..self.arcs.len()]
        };
        if !self.select(y, chosen) {
            return false;
        }
        for (arc, &(split, level, terms)) in self.arcs.iter().zip(chosen.iter()) {
            let split = &arc.splits[split as usize];
            visit(split.nodes(&split.levels[level as usize]), terms as usize);
        }
        true
    }

    /// The cheapest admitted rule of every arc at `y` (module docs), or false.
    fn select(&self, y: [f64; 3], chosen: &mut [(u32, u32, u32)]) -> bool {
        let a = [y[1], y[2]];
        // κ = |a| (a square root rather than `hypot`: |a| is far from overflow).
        let kappa = (a[0] * a[0] + a[1] * a[1]).sqrt();
        // Per circle: u, v, and for u < v the offset terms q = u/v, √(1 − q²).
        let mut last = usize::MAX;
        let (mut u, mut v, mut q, mut g, mut r2) = (0.0, 0.0, 1.0, 0.0, 0.0);
        for (arc, out) in self.arcs.iter().zip(chosen.iter_mut()) {
            if arc.circle != last {
                last = arc.circle;
                let c = &self.circles[arc.circle];
                u = y[0] + 2.0 * (a[0] * c.centre_m[0] + a[1] * c.centre_m[1]);
                r2 = c.two_r;
                v = r2 * kappa;
                if c.complement && u < COMPLEMENT_MARGIN * v {
                    return false;
                }
                if !(u > 0.0) {
                    return false;
                }
                (q, g) = if u >= v {
                    (1.0, 0.0)
                } else {
                    let q = u / v;
                    (q, (1.0 - q * q).sqrt())
                };
            }
            // The range of ε = (u − λ1 + 2R a·n(t))/λ1 on the arc: a·n at its ends, or ±κ
            // where the arc holds the direction ±a/κ (cos of its angle from the arc's middle at
            // least cos h); s = ε/(2 + ε) = (u − λ1 + 2R a·n)/(u + λ1 + 2R a·n) is monotone in
            // a·n, one division per end; ε > −1 where u + 2R a·n > 0.
            let dot = |n: [f64; 2]| a[0] * n[0] + a[1] * n[1];
            let (pa, pb, pm) = (dot(arc.ends[0]), dot(arc.ends[1]), dot(arc.middle));
            let bound = kappa * arc.cos_half;
            let (near, far) = if pa < pb { (pa, pb) } else { (pb, pa) };
            let hi = if pm >= bound { kappa } else { far };
            let lo = if -pm >= bound { -kappa } else { near };
            let (lo, hi) = (u + r2 * lo, u + r2 * hi);
            let terms = if lo > 0.0 {
                let (s_lo, s_hi) = ((lo - y[0]) / (lo + y[0]), (hi - y[0]) / (hi + y[0]));
                super::boundary::phi_s_terms_or_zero(s_lo.abs().max(s_hi.abs()))
            } else {
                0
            };
            let mut pick = None;
            for c in &arc.candidates {
                let admitted = u >= c.q_min * v || {
                    // cos of the smallest admitted distance from the singularity (at −a/κ,
                    // offset by acos q when u < v): cos(H + γ) = cos H q − sin H √(1 − q²).
                    let wraps = u < v && c.cos_h < 0.0 && q < -c.cos_h;
                    let bound = kappa * (c.cos_h * q - c.sin_h * g);
                    !wraps
                        && arc.splits[c.split as usize]
                            .centres
                            .iter()
                            .all(|n0| -(a[0] * n0[0] + a[1] * n0[1]) <= bound)
                };
                if admitted {
                    pick = Some((c.split, c.level));
                    break;
                }
            }
            match pick {
                Some((split, level)) => *out = (split, level, terms as u32),
                None => return false,
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Disc, Section, SectionKind};
    use super::*;
    use nalgebra::SVector;
    use num_dual::{hessian, Dual2SVec64};
    use proptest::prelude::*;

    use crate::section::triad;

    /// `y = (λ1, a)` at `fold` of the section's validity limit `2κ r_So = λ1`, direction `dir`.
    fn pose(ro: f64, l1: f64, fold: f64, dir: f64) -> [f64; 3] {
        let k = fold * 0.5 * l1 / ro;
        [l1, k * dir.cos(), k * dir.sin()]
    }

    /// Random sections of every kind the chord rule meets: triads protruding or not (up to the
    /// paper's 9.2 mm chambers on a 14.1 mm body), overlapping pairs, holes cutting the passage,
    /// solid bodies.
    fn geometry() -> impl Strategy<Value = (f64, f64, Vec<Disc>)> {
        (
            0.010f64..0.016,
            0.0f64..0.5,
            0.45f64..0.95,
            0.12f64..0.65,
            0.0f64..6.3,
            0usize..3,
            0.0f64..1.0,
        )
            .prop_map(|(ro, ri_share, rc_share, r_share, first, extra, solid)| {
                let ri = if solid < 0.25 { 0.0 } else { ri_share * ro };
                let rc = rc_share * ro;
                // The chamber reaches at most 1.5 r_So and never past the far side of the axis.
                let r = (r_share * ro).min(1.5 * ro - rc).min(0.9 * (ro + rc));
                let mut holes = triad(rc, r, first);
                for k in 0..extra {
                    // A disc overlapping the first one of the triad (and maybe the passage).
                    let psi = first + 0.4 + 0.9 * k as f64;
                    holes.push(Disc {
                        centre_m: [0.8 * rc * psi.cos(), -0.8 * rc * psi.sin()],
                        radius_m: 0.6 * r,
                    });
                }
                (ro, ri, holes)
            })
    }

    fn section(g: &(f64, f64, Vec<Disc>)) -> Option<Section> {
        Section::new(g.0, g.1, g.2.clone(), SectionKind::Chord).ok()
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 256, .. ProptestConfig::default() })]

        /// The decomposed rule against independent rules: the reference
        /// ([`Section::chord_reference`](super::super::Section::chord_reference)) to 1e-12
        /// relative in the value, 1e-11 in the gradient and 1e-10 in the Hessian (AD of the rule)
        /// up to 95 % of the validity limit; the plain slice rule alike up to 50 %; the full
        /// boundary rule to 1e-12 up to 80 % and 1e-7 beyond, where its fixed nodes degrade;
        /// including κ = 0 exactly and κ → 0.
        #[test]
        fn decomposed_rule_equals_the_slice_and_boundary_rules(
            g in geometry(),
            l1 in 0.7f64..1.4,
            fold in prop_oneof![Just(0.0), Just(1e-9), 0.0f64..0.8, 0.8f64..0.95],
            dir in 0.0f64..6.3,
        ) {
            let Some(s) = section(&g) else { return Ok(()) };
            let y = pose(g.0, l1, fold, dir);
            let new: f64 = s.chord_inverse_integral(y[0], [y[1], y[2]]);
            // The reference (slices across the bending direction, graded toward the pole) is
            // accurate to ~1e-15 up to the limit; the plain slice rule drifts past ~80 % of it
            // (1.3e-9 seen at 94 %, 1.5e-11 in the gradient at 80 %), so it is the second,
            // independent check only where it is itself accurate.
            let reference = s.chord_reference(y).expect("inside the limit");
            let k = reference.inverse[0];
            prop_assert!((new - k).abs() <= 1e-12 * k.abs(), "{new} vs reference {k}");
            let f = |v: SVector<Dual2SVec64<3>, 3>| s.chord_inverse_integral(v[0], [v[1], v[2]]);
            let (_, g1, h1) = hessian(f, &SVector::from(y));
            let g_ref = SVector::from(reference.gradient.expect("gradient"));
            let [h00, h01, h02, h11, h12, h22] = reference.hessian.expect("Hessian");
            let h_ref = nalgebra::Matrix3::new(h00, h01, h02, h01, h11, h12, h02, h12, h22);
            prop_assert!((g1 - g_ref).norm() <= 1e-11 * g_ref.norm().max(k), "{g1} vs {g_ref}");
            prop_assert!((h1 - h_ref).norm() <= 1e-10 * h_ref.norm().max(k), "{h1} vs {h_ref}");
            let boundary: f64 = s.chord_inverse_integral_boundary(y[0], [y[1], y[2]]);
            // The full boundary rule's fixed 20 nodes per quarter turn degrade faster near the limit.
            let tol_boundary = if fold <= 0.8 { 1e-12 } else { 1e-7 };
            prop_assert!((new - boundary).abs() <= tol_boundary * boundary.abs(), "{new} vs boundary {boundary}");
            // The plain slice rule, value and derivatives by second-order AD.
            if fold <= 0.5 {
                let slices: f64 = s.chord_inverse_integral_slices(y[0], [y[1], y[2]]);
                prop_assert!((new - slices).abs() <= 1e-12 * slices.abs(), "{new} vs slices {slices}");
                let h = |v: SVector<Dual2SVec64<3>, 3>| s.chord_inverse_integral_slices(v[0], [v[1], v[2]]);
                let (v2, g2, h2) = hessian(h, &SVector::from(y));
                prop_assert!((g1 - g2).norm() <= 1e-11 * g2.norm().max(v2), "{g1} vs {g2}");
                prop_assert!((h1 - h2).norm() <= 1e-10 * h2.norm().max(v2), "{h1} vs {h2}");
            }
        }

        /// Every rule the table admits at a pose is accurate: on every arc, at random poses, the
        /// admitted rule and every costlier admitted level agree with the arc's most accurate rule
        /// (its finest split at 64 nodes per piece) relative to the arc's magnitude `Σ |w|`, the
        /// section's area or the sum itself, whichever is largest: 4e-15 in the value of `Σ w φ(ε)`,
        /// 1e-14 in its gradient sums and 1e-13 in its Hessian sums.
        #[test]
        fn admitted_arc_rules_are_accurate(
            g in geometry(),
            l1 in 0.7f64..1.4,
            fold in 0.0f64..0.97,
            dir in 0.0f64..6.3,
        ) {
            let Some(s) = section(&g) else { return Ok(()) };
            let y = pose(g.0, l1, fold, dir);
            let dec = &s.decomposition;
            let mut chosen = vec![(0u32, 0u32, 0u32); dec.arcs.len()];
            if !dec.select(y, &mut chosen) {
                return Ok(());
            }
            let inv = 1.0 / y[0];
            let (bx, bz) = (2.0 * y[1] * inv, 2.0 * y[2] * inv);
            let sums = |nodes: &[[f64; 3]]| {
                let mut acc = [0.0; 10];
                super::super::boundary::phi_sums_second_for_tests(nodes, bx, bz, &mut acc);
                acc
            };
            let scale = s.area_m2();
            for (arc, &pick) in dec.arcs.iter().zip(&chosen) {
                let last = arc.splits.last().unwrap();
                let finest = &last.nodes(last.levels.last().unwrap()).nodes;
                let reference = sums(finest);
                let split = &arc.splits[pick.0 as usize];
                let got = sums(&split.nodes(&split.levels[pick.1 as usize]).nodes);
                let magnitude: f64 = finest.iter().map(|n| n[2].abs()).sum();
                let scale = scale.max(magnitude);
                for (i, (a, b)) in got.iter().zip(&reference).enumerate() {
                    // Derivative sums carry powers of |P| ≤ 2 r_So; scale them alike.
                    let sc = (scale * [1.0, 1.0, g.0, g.0, 1.0, g.0, g.0, g.0 * g.0, g.0 * g.0, g.0 * g.0][i])
                        .max(b.abs());
                    let tol = [4e-15, 1e-14, 1e-14, 1e-14, 1e-13, 1e-13, 1e-13, 1e-13, 1e-13, 1e-13][i];
                    prop_assert!((a - b).abs() <= tol * sc, "sum {i}: {a} vs {b} (rule {pick:?})");
                }
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 256, .. ProptestConfig::default() })]

        /// The series length chosen per arc from its range of ε serves every node of the arc:
        /// each node's |s| lies in the range of the arc's tier (or the arc takes the per-node
        /// rule), at random geometries and poses up to 97 % of the fold limit.
        #[test]
        fn each_arc_series_length_serves_its_nodes(
            g in geometry(),
            l1 in 0.7f64..1.4,
            fold in prop_oneof![Just(0.0), Just(1e-9), 0.0f64..0.97],
            dir in 0.0f64..6.3,
        ) {
            let Some(s) = section(&g) else { return Ok(()) };
            let y = pose(g.0, l1, fold, dir);
            let dec = &s.decomposition;
            let mut chosen = vec![(0u32, 0u32, 0u32); dec.arcs.len()];
            if !dec.select(y, &mut chosen) {
                return Ok(());
            }
            for (arc, &(split, level, terms)) in dec.arcs.iter().zip(&chosen) {
                if terms == 0 {
                    continue;
                }
                let split = &arc.splits[split as usize];
                for n in &split.nodes(&split.levels[level as usize]).nodes {
                    let e = 2.0 * (y[1] * n[0] + y[2] * n[1]) / y[0];
                    let node_terms = super::super::boundary::phi_s_terms_or_zero((e / (2.0 + e)).abs());
                    prop_assert!(
                        node_terms != 0 && node_terms <= terms as usize,
                        "node at ε = {e} needs {node_terms} terms, its arc takes {terms}"
                    );
                }
            }
        }
    }

    /// The switch to the fallback boundary rule near the limit is continuous to ~1e-13: on the
    /// paper's module 1 (chambers protruding by 7.3 mm), along rays of poses, the decomposed rule
    /// and the fallback rule agree at the last pose before the switch, and the first pose after
    /// it takes the fallback rule.
    #[test]
    fn the_fallback_switch_is_continuous() {
        let s = Section::new(
            0.0141,
            0.0025,
            triad(0.0122, 0.0092, 0.0),
            SectionKind::Chord,
        )
        .unwrap();
        let mut switches = 0;
        for d in 0..24 {
            let dir = d as f64 * PI / 12.0;
            let mut switched = None;
            let mut last = 0.0;
            for k in 0..400 {
                let fold = 0.5 + 0.45 * k as f64 / 400.0;
                if s.chord_node_count(pose(0.0141, 1.0, fold, dir)).is_none() {
                    switched = Some((last, fold));
                    break;
                }
                last = fold;
            }
            let Some((before, after)) = switched else {
                continue;
            };
            switches += 1;
            assert!(before > 0.8, "falls back only near the limit: {before}");
            check_switch(
                &s,
                pose(0.0141, 1.0, before, dir),
                pose(0.0141, 1.0, after, dir),
            );
        }
        assert!(switches > 0, "no ray falls back");
    }

    fn check_switch(s: &Section, y: [f64; 3], y_after: [f64; 3]) {
        let new: f64 = s.chord_inverse_integral(y[0], [y[1], y[2]]);
        let fallback: f64 = s.chord_inverse_integral_fallback(y[0], [y[1], y[2]]);
        let slices: f64 = s.chord_inverse_integral_slices(y[0], [y[1], y[2]]);
        assert!(
            (new - fallback).abs() <= 1e-13 * new,
            "{new} vs {fallback} at {y:?}"
        );
        assert!(
            (new - slices).abs() <= 1e-12 * new,
            "{new} vs {slices} at {y:?}"
        );
        let y = y_after;
        let at: f64 = s.chord_inverse_integral(y[0], [y[1], y[2]]);
        let fallback: f64 = s.chord_inverse_integral_fallback(y[0], [y[1], y[2]]);
        assert_eq!(at, fallback);
    }

    /// The paper's modules at the benchmarks' pose take a fraction of the full boundary rule's
    /// nodes, and the straight pose the fewest.
    #[test]
    fn node_counts_on_the_paper_modules() {
        for (ro, ri, holes, most) in [
            (0.0141, 0.0025, triad(0.0122, 0.0092, 0.0), 110),
            (0.0148, 0.0073, triad(0.0131, 0.0035, 0.0), 80),
        ] {
            let s = Section::new(ro, ri, holes, SectionKind::Chord).unwrap();
            let straight = s.chord_node_count([1.0, 0.0, 0.0]).unwrap();
            for d in 0..16 {
                let dir = d as f64 * PI / 8.0;
                let k = 0.3 / 0.021;
                let n = s
                    .chord_node_count([1.05, k * dir.cos(), k * dir.sin()])
                    .unwrap();
                assert!(
                    straight <= n && n <= most,
                    "{n} nodes (straight {straight})"
                );
                assert!(2 * n < s.boundary_node_count());
            }
        }
    }
}
