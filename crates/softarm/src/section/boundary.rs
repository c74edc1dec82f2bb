//! The boundary rule of the chord section: the divergence theorem turns `∫_Ω dA/(λ1 + 2a·P)`
//! into a smooth integral over the circular arcs of ∂Ω (see the parent module). The integral the
//! model evaluates takes the same integrand on the arcs of the decomposed rule
//! (`decomposed.rs`); the full rule over ∂Ω is its fallback near the fold limit and a cross-check.

use super::{Disc, Section, Taylor3};
use crate::math::{gauss_legendre, Scalar};
use std::f64::consts::PI;

impl Section {
    /// `∫_Ω dA / (λ1 + 2 a·P)` of the chord section — the definition of the integral the model
    /// evaluates: the closed discs plus the boundary correction on the arcs of the decomposed rule
    /// (`decomposed.rs`), or the full boundary rule
    /// ([`chord_inverse_integral_boundary`](Self::chord_inverse_integral_boundary)) where the pose
    /// needs it. Each arc node contributes `w φ(ε)/λ1`, `ε = 2a·P/λ1` (the boundary rule's
    /// integrand, module docs); the discs their closed form
    /// ([`closed_inverse_powers`](Self::closed_inverse_powers)).
    ///
    /// For first- and second-order scalars the value, gradient and Hessian in `y = (λ1, a_X, a_Z)`
    /// are accumulated in f64 by the closed-form derivatives of φ and of the discs
    /// ([`chord_inverse_taylor`](Self::chord_inverse_taylor)) and lifted once; other scalars are
    /// carried through every node. The rule's choice depends on `y` only through f64 comparisons,
    /// so every scalar sees the same nodes. The full boundary rule and the slice rule
    /// [`chord_inverse_integral_slices`](Self::chord_inverse_integral_slices) are the independent
    /// cross-checks (tests compare the three and the closed section).
    pub fn chord_inverse_integral<S: Scalar>(&self, lambda1: S, a: [S; 2]) -> S {
        let y = [lambda1.re(), a[0].re(), a[1].re()];
        if S::NDERIV == 1 || S::NDERIV == 2 {
            return self.chord_inverse_taylor(y, S::NDERIV).lift(lambda1, a, y);
        }
        let il = lambda1.recip();
        let (bx, bz) = (a[0] * il * S::from(2.0), a[1] * il * S::from(2.0));
        let mut sum = S::zero();
        let decomposed = self
            .decomposition
            .visit(y, |nodes| phi_node_sum(nodes, bx, bz, &mut sum));
        if !decomposed {
            return self.chord_inverse_integral_fallback(lambda1, a);
        }
        sum * il + self.closed_inverse_powers(lambda1, a)[0]
    }

    /// The chord section's integral near the fold limit, where the decomposed rule admits no
    /// rule on some arc: the boundary rule over all of ∂Ω graded toward the singularity at this
    /// pose (`graded.rs`; its quadrature error stays below the rounding of the nodes up to the
    /// limit, so that the switch is continuous to ~1e-15), the scalar carried through every node.
    pub fn chord_inverse_integral_fallback<S: Scalar>(&self, lambda1: S, a: [S; 2]) -> S {
        let il = lambda1.recip();
        let (bx, bz) = (a[0] * il * S::from(2.0), a[1] * il * S::from(2.0));
        let mut sum = S::zero();
        let y = [lambda1.re(), a[0].re(), a[1].re()];
        self.fallback
            .visit(y, |nodes| phi_node_sum(nodes, bx, bz, &mut sum));
        sum * il
    }

    /// `∫_Ω dA / (λ1 + 2 a·P)` by the full boundary rule over ∂Ω, the scalar carried through every
    /// node, [`BOUNDARY_POINTS_PER_ARC`] nodes per quarter turn: a cross-check in tests (the
    /// fallback near the fold limit is the same rule graded toward the singularity,
    /// [`chord_inverse_integral_fallback`](Self::chord_inverse_integral_fallback)).
    ///
    /// With `G = P φ(b·P/λ1)/λ1`, `b = 2a`, `φ(ε) = (ε − ln(1 + ε))/ε²` (analytic at 0), `div G =
    /// 1/(λ1 + b·P)`, so by the divergence theorem the area integral is `∮_∂Ω (P·n) φ(ε)/λ1 ds`: a
    /// smooth integrand on the circular arcs of ∂Ω, integrated by Gauss–Legendre per arc
    /// ([`BOUNDARY_POINTS_PER_ARC`] per quarter turn), `K = Σ w φ(ε)/λ1`.
    pub fn chord_inverse_integral_boundary<S: Scalar>(&self, lambda1: S, a: [S; 2]) -> S {
        let il = lambda1.recip();
        let (bx, bz) = (a[0] * il * S::from(2.0), a[1] * il * S::from(2.0));
        let mut sum = S::zero();
        phi_node_sum(&self.boundary, bx, bz, &mut sum);
        sum * il
    }

    /// Value, gradient and (for `order` 2) Hessian in `y = (λ1, a_X, a_Z)` of
    /// [`chord_inverse_integral`](Self::chord_inverse_integral), in f64: its closed-form
    /// derivatives (tests compare them with AD of the definition), the same nodes and discs.
    /// `order` is 1 or 2.
    pub fn chord_inverse_taylor(&self, y: [f64; 3], order: usize) -> Taylor3 {
        let inv = 1.0 / y[0];
        let (bx, bz) = (2.0 * y[1] * inv, 2.0 * y[2] * inv); // b/λ1
        let (i2, i3) = (inv * inv, inv * inv * inv);
        let mut t = if order == 1 {
            // F = φ/α; F_α = −(φ + εφ′)/α²; F_b = φ′ P/α² (∂/∂a = 2 ∂/∂b).
            let mut acc = [0.0f64; 4];
            let mut sums = FirstSums::default();
            if !self.decomposition.visit_groups(y, |groups, terms| {
                phi_sums_first_block(groups, terms, bx, bz, &mut sums)
            }) {
                self.fallback
                    .visit(y, |nodes| phi_sums_first(nodes, bx, bz, &mut acc));
                return Taylor3::first_order(
                    acc[0] * inv,
                    [-acc[1] * i2, 2.0 * acc[2] * i2, 2.0 * acc[3] * i2],
                );
            }
            let acc = sums.finish(bx, bz);
            let (k0, g) = self.closed_inverse_gradient(y);
            Taylor3::first_order(
                k0 + acc[0] * inv,
                [
                    g[0] - acc[1] * i2,
                    g[1] + 2.0 * acc[2] * i2,
                    g[2] + 2.0 * acc[3] * i2,
                ],
            )
        } else {
            let mut acc = [0.0f64; 10];
            let mut sums = SecondSums::default();
            let closed = if self.decomposition.visit_groups(y, |groups, terms| {
                phi_sums_second_block(groups, terms, bx, bz, &mut sums)
            }) {
                acc = sums.finish(bx, bz);
                self.closed_inverse_hessian(y)
            } else {
                self.fallback
                    .visit(y, |nodes| phi_sums_second(nodes, bx, bz, &mut acc));
                Taylor3 {
                    value: 0.0,
                    grad: [0.0; 3],
                    hess: [0.0; 6],
                    order: 2,
                }
            };
            // F_αα, 2F_αb, 4F_bb with F_αα = (2φ + 4εφ′ + ε²φ″)/α³, F_αb = −P(εφ″ + 2φ′)/α³,
            // F_bb = φ″ P Pᵀ/α³.
            let arcs = [
                acc[4] * i3,
                -2.0 * acc[5] * i3,
                -2.0 * acc[6] * i3,
                4.0 * acc[7] * i3,
                4.0 * acc[8] * i3,
                4.0 * acc[9] * i3,
            ];
            let mut t = closed;
            t.value += acc[0] * inv;
            t.grad[0] -= acc[1] * i2;
            t.grad[1] += 2.0 * acc[2] * i2;
            t.grad[2] += 2.0 * acc[3] * i2;
            for (h, d) in t.hess.iter_mut().zip(arcs) {
                *h += d;
            }
            t
        };
        t.order = order.min(2);
        t
    }
}

/// Adds `Σ w φ(ε)`, `ε = bx X + bz Z`, over boundary-rule nodes to `sum`, any scalar.
#[inline]
fn phi_node_sum<S: Scalar>(nodes: &[[f64; 3]], bx: S, bz: S, sum: &mut S) {
    for &[x, z, w] in nodes {
        *sum += phi_scalar(bx * S::from(x) + bz * S::from(z)) * S::from(w);
    }
}

/// The first-order sums `Σ w (φ, φ + εφ′, φ′X, φ′Z)` over boundary-rule nodes.
#[inline]
fn phi_sums_first(nodes: &[[f64; 3]], bx: f64, bz: f64, acc: &mut [f64; 4]) {
    let [mut s0, mut sa, mut sx, mut sz] = *acc;
    for &[x, z, w] in nodes {
        let e = bx * x + bz * z;
        let (f0, f1, _) = phi_log1(e);
        s0 += w * f0;
        sa += w * (f0 + e * f1);
        let wf1 = w * f1;
        sx += wf1 * x;
        sz += wf1 * z;
    }
    *acc = [s0, sa, sx, sz];
}

/// [`phi_sums_second`] for the tests of the arc rules.
#[cfg(test)]
pub(super) fn phi_sums_second_for_tests(nodes: &[[f64; 3]], bx: f64, bz: f64, acc: &mut [f64; 10]) {
    phi_sums_second(nodes, bx, bz, acc)
}

/// The second-order sums of [`Section::chord_inverse_taylor`] over boundary-rule nodes.
#[inline]
fn phi_sums_second(nodes: &[[f64; 3]], bx: f64, bz: f64, acc: &mut [f64; 10]) {
    for &[x, z, w] in nodes {
        let e = bx * x + bz * z;
        let (f0, f1, f2) = phi_log(e);
        acc[0] += w * f0;
        acc[1] += w * (f0 + e * f1);
        acc[2] += w * f1 * x;
        acc[3] += w * f1 * z;
        acc[4] += w * (2.0 * f0 + e * (4.0 * f1 + e * f2));
        let t = w * (e * f2 + 2.0 * f1);
        acc[5] += t * x;
        acc[6] += t * z;
        let w2 = w * f2;
        acc[7] += w2 * x * x;
        acc[8] += w2 * x * z;
        acc[9] += w2 * z * z;
    }
}

/// Gauss points per boundary arc (arcs are split to at most a quarter turn) of the boundary
/// rule of the cross-checks and of the polynomial moments.
pub const BOUNDARY_POINTS_PER_ARC: usize = 20;

/// Coefficients of `φ(ε) = Σ c_k ε^k`, `c_k = (−1)^k/(k + 2)`, and of φ′ and φ″.
pub(super) const PHI: [f64; 20] = {
    let mut a = [0.0; 20];
    let mut k = 0;
    while k < 20 {
        a[k] = if k % 2 == 0 { 1.0 } else { -1.0 } / (k + 2) as f64;
        k += 1;
    }
    a
};
const PHI_D1: [f64; 19] = {
    let mut a = [0.0; 19];
    let mut k = 0;
    while k < 19 {
        a[k] = (k + 1) as f64 * PHI[k + 1];
        k += 1;
    }
    a
};
const PHI_D2: [f64; 18] = {
    let mut a = [0.0; 18];
    let mut k = 0;
    while k < 18 {
        a[k] = ((k + 1) * (k + 2)) as f64 * PHI[k + 2];
        k += 1;
    }
    a
};

/// Horner on the first `n` coefficients; the lengths the tiers use are unrolled (the same
/// operations in the same order as the loop).
#[inline(always)]
fn horner_n(x: f64, coef: &[f64], n: usize) -> f64 {
    #[inline(always)]
    fn fixed<const N: usize>(x: f64, coef: &[f64]) -> f64 {
        let c: &[f64; N] = coef[..N].try_into().expect("enough coefficients");
        let mut acc = 0.0;
        for k in (0..N).rev() {
            acc = acc * x + c[k];
        }
        acc
    }
    match n {
        7 => fixed::<7>(x, coef),
        8 => fixed::<8>(x, coef),
        10 => fixed::<10>(x, coef),
        13 => fixed::<13>(x, coef),
        17 => fixed::<17>(x, coef),
        18 => fixed::<18>(x, coef),
        _ => {
            let mut acc = 0.0;
            for &c in coef[..n].iter().rev() {
                acc = acc * x + c;
            }
            acc
        }
    }
}

/// Series length for |ε|: the omitted terms stay below ~1e-18 (k² times that for φ″).
#[inline(always)]
pub(super) fn phi_terms(e: f64) -> usize {
    let a = e.abs();
    if a < 0.003 {
        8
    } else if a < 0.03 {
        13
    } else {
        18
    }
}

/// `φ(ε) = (ε − ln(1 + ε))/ε² = Σ (−ε)^k/(k + 2)` and its first two derivatives.
#[inline]
pub(super) fn phi_log(e: f64) -> (f64, f64, f64) {
    if e.abs() < 0.1 {
        let n = phi_terms(e);
        (
            horner_n(e, &PHI, n),
            horner_n(e, &PHI_D1, n),
            horner_n(e, &PHI_D2, n),
        )
    } else {
        let w = 1.0 / (1.0 + e);
        let f0 = phi_far(e);
        let f1 = (w - 2.0 * f0) / e;
        let f2 = -(w * w + 3.0 * f1) / e;
        (f0, f1, f2)
    }
}

/// `φ(ε) = (ε − ln(1 + ε))/ε²` for any scalar: the series near 0 with the tiers of the f64
/// rule ([`phi_terms`]), the closed form from |ε| = 0.1.
pub(super) fn phi_scalar<S: Scalar>(e: S) -> S {
    let r = e.re();
    if r.abs() < 0.1 {
        let mut acc = S::zero();
        for &c in PHI[..phi_terms(r)].iter().rev() {
            acc = acc * e + S::from(c);
        }
        acc
    } else {
        let sr = r / (2.0 + r);
        if sr.abs() <= PHI_S_MAX {
            let s = e / (e + S::from(2.0));
            let x = s * s;
            let mut t = S::zero();
            for &c in PHI_S[..phi_s_terms(sr * sr)].iter().rev() {
                t = t * x + S::from(c);
            }
            let m = S::one() - s;
            (m - m * m * s * t) * S::from(0.5)
        } else {
            (e - e.ln_1p()) / (e * e)
        }
    }
}

/// `|s|` up to which φ is summed in `s = ε/(2 + ε)` ([`phi_far`]): `ε ∈ [−0.52, 1.08]`.
const PHI_S_MAX: f64 = 0.35;

/// `1/(2k + 3)`, the coefficients of `T(x) = Σ x^k/(2k + 3)` in [`phi_far`].
const PHI_S: [f64; 17] = {
    let mut a = [0.0; 17];
    let mut k = 0;
    while k < 17 {
        a[k] = 1.0 / (2 * k + 3) as f64;
        k += 1;
    }
    a
};

/// The tiers of `T(s²)`: `(N, x_N)`, N terms for `s² < x_N` (the last for `s² ≤ PHI_S_MAX²`),
/// `x_N` a little below the root of `x^N/((2N + 3)(1 − x)) = 1.3e-18`, the remainder bound of the
/// truncated series (`T ≥ 1/3`: 4e-18 relative).
pub(super) const PHI_S_TIERS: [(usize, f64); 9] = [
    (7, 0.0036),
    (9, 0.013),
    (10, 0.02),
    (11, 0.028),
    (12, 0.038),
    (13, 0.05),
    (14, 0.061),
    (15, 0.073),
    (17, f64::INFINITY),
];

/// `T(x)` on the range of the tier of N Taylor terms ([`PHI_S_TIERS`], the top tier up to
/// `PHI_S_MAX²`) as the polynomial the lane kernels evaluate: its Chebyshev interpolant at the
/// tier's range, of 6–12 terms instead of N (computed once in 50-digit arithmetic, the
/// coefficients rounded to f64; from x = 0 to the tier's bound it differs from T by at most 4e-18
/// relative beyond the rounding of `1/3`, the same bound as the truncated series; tested in f64
/// against the series). The derivative `T′` of the second order keeps the series
/// ([`PHI_S_D1`]): a derivative of an interpolant is less accurate than the interpolant.
#[inline(always)]
fn t_economized<const N: usize>() -> &'static [f64] {
    const T7: [f64; 6] = [
        0.3333333333333333,
        0.20000000000000143,
        0.1428571428525074,
        0.11111111660240577,
        0.09090615179853145,
        0.0776473861219853,
    ];
    const T9: [f64; 7] = [
        0.3333333333333333,
        0.19999999999999646,
        0.14285714286149467,
        0.11111110910501241,
        0.09090953087034001,
        0.07687363148804469,
        0.06941061927407867,
    ];
    const T10: [f64; 8] = [
        0.3333333333333333,
        0.2000000000000003,
        0.1428571428568459,
        0.11111111122972764,
        0.09090906766399352,
        0.07692554681053639,
        0.06652171121633021,
        0.06322127696900481,
    ];
    const T11: [f64; 8] = [
        0.3333333333333333,
        0.20000000000000306,
        0.14285714285484086,
        0.11111111176753809,
        0.0909089991103213,
        0.07693003327741622,
        0.06637584468439614,
        0.06509034197779619,
    ];
    const T12: [f64; 9] = [
        0.3333333333333333,
        0.1999999999999997,
        0.14285714285735296,
        0.11111111105446489,
        0.0909090985497087,
        0.07692249910506851,
        0.06669225407721889,
        0.05816721676312599,
        0.061571415184612725,
    ];
    const T13: [f64; 10] = [
        0.3333333333333333,
        0.20000000000000004,
        0.14285714285711587,
        0.11111111111800444,
        0.09090909001607723,
        0.07692314325288509,
        0.06666367538728198,
        0.05890664306807318,
        0.05124836287550146,
        0.06008410635222586,
    ];
    const T14: [f64; 10] = [
        0.3333333333333333,
        0.20000000000000026,
        0.1428571428570033,
        0.1111111111403192,
        0.09090908780996597,
        0.07692326538757148,
        0.06665971216133218,
        0.05898148885966539,
        0.0504867545469356,
        0.06331223983645275,
    ];
    const T15: [f64; 10] = [
        0.3333333333333333,
        0.20000000000000137,
        0.14285714285652085,
        0.11111111121982405,
        0.09090908127834131,
        0.07692356570132011,
        0.0666516235916082,
        0.059108200404090316,
        0.049417844254284936,
        0.06706588798657322,
    ];
    const T17: [f64; 12] = [
        0.3333333333333333,
        0.20000000000000023,
        0.14285714285704862,
        0.11111111112541945,
        0.09090908978921403,
        0.07692312850465376,
        0.0666651656362502,
        0.05885214573781383,
        0.05227031404617293,
        0.05059385246390304,
        0.028325375578906718,
        0.08161538066185793,
    ];
    match N {
        7 => &T7,
        9 => &T9,
        10 => &T10,
        11 => &T11,
        12 => &T12,
        13 => &T13,
        14 => &T14,
        15 => &T15,
        17 => &T17,
        _ => &PHI_S[..N],
    }
}

/// Terms of `T(s²)` for a remainder below 1e-17 relative (`s²` up to `PHI_S_MAX²`): the first
/// tier of [`PHI_S_TIERS`] that holds `s²`.
#[inline(always)]
fn phi_s_terms(s2: f64) -> usize {
    // The linear scan as a binary search (the same tier for every s², three or four
    // comparisons instead of up to nine; tested against the scan).
    const T: [(usize, f64); 9] = PHI_S_TIERS;
    let tier = |i: usize| if s2 < T[i].1 { T[i].0 } else { T[i + 1].0 };
    if s2 < T[4].1 {
        if s2 < T[1].1 {
            tier(0)
        } else if s2 < T[2].1 {
            T[2].0
        } else {
            tier(3)
        }
    } else if s2 < T[6].1 {
        tier(5)
    } else {
        tier(7)
    }
}

/// Terms of `T(s²)` for 1e-17 up to `|s| = s_max`, or 0 beyond [`PHI_S_MAX`].
pub(super) fn phi_s_terms_or_zero(s_max: f64) -> usize {
    if s_max <= PHI_S_MAX {
        phi_s_terms(s_max * s_max)
    } else {
        0
    }
}

/// 2φ and 2φ′ at four values of ε in s = ε/(2 + ε) (see [`phi_sums_first_columns`]), with the
/// intermediate quantities the second derivative reuses: the one definition of the lane
/// kernel, so that both orders sum the same φ and φ′ to the bit. Doubled because the lane
/// groups hold half weights ([`NodeGroup`]): `(w/2)(2φ)` is `wφ` to the bit (scaling by 2 is
/// exact) and saves the two halvings per node.
struct PhiLanes {
    f0x2: wide::f64x4,
    f1x2: wide::f64x4,
    sv: wide::f64x4,
    m: wide::f64x4,
    r: wide::f64x4,
    q: wide::f64x4,
    t: wide::f64x4,
}

#[inline(always)]
fn phi_lanes<const N: usize>(e: wide::f64x4) -> PhiLanes {
    use wide::f64x4;
    let (one, two, half) = (f64x4::splat(1.0), f64x4::splat(2.0), f64x4::splat(0.5));
    let (d1, d2) = (two + e, one + e);
    let inv = one / (d1 * d2);
    let sv = e * d2 * inv;
    let r = half * d1 * d1 * inv;
    let q = sv * sv;
    let c = t_economized::<N>();
    let mut t = f64x4::splat(c[c.len() - 1]);
    for k in (0..c.len() - 1).rev() {
        t = t * q + f64x4::splat(c[k]);
    }
    let m = one - sv;
    let m2 = m * m;
    let f0x2 = m - m2 * sv * t;
    let f1x2 = m2 * (m * t - r);
    PhiLanes {
        f0x2,
        f1x2,
        sv,
        m,
        r,
        q,
        t,
    }
}

/// The first-order sums `Σ w (φ, φ + εφ′, φ′X, φ′Z)` over a block whose nodes all have
/// `|s| ≤ PHI_S_MAX` in the tier of `N` series terms (`phi_s_terms`; T by the tier's
/// interpolant, [`t_economized`]): branch-free, four
/// lanes. In s: `φ = (m − m² s T)/2`, `m = 1 − s`, and since `1/(1 + ε) = m/(1 + s)`,
/// `φ′ = (1/(1 + ε) − 2φ)/ε = (m²/2)(m T − 1/(1 + s))` — one series for both, free of
/// cancellation at ε → 0 (`m T → 1/3` against `1/(1 + s) → 1`). One division per node:
/// with `D = (2 + ε)(1 + ε)`, `s = ε(1 + ε)/D` and `1/(1 + s) = (2 + ε)²/(2D)`.
#[inline]
fn phi_sums_first_columns<const N: usize>(
    groups: &[NodeGroup],
    bx: f64,
    bz: f64,
    lanes: &mut [wide::f64x4; 3],
) {
    // Four nodes at a time in `wide`'s portable vectors (the same IEEE operations per lane), as
    // in `phi_sums_second_columns`, so that both orders sum the same numbers in the same order.
    // `Σ w(φ + εφ′)` is not summed per node: with `ε = bx X + bz Z` it is `Σ wφ + bx Σ wφ′X +
    // bz Σ wφ′Z`, formed once over all blocks ([`FirstSums::finish`]).
    use wide::f64x4;
    let [mut s0, mut sx, mut sz] = *lanes;
    let (vbx, vbz) = (f64x4::splat(bx), f64x4::splat(bz));
    for_each_group(groups, |x, z, w| {
        let e = vbx * x + vbz * z;
        // Half weights times 2φ, 2φ′.
        let PhiLanes { f0x2, f1x2, .. } = phi_lanes::<N>(e);
        s0 += w * f0x2;
        let wf1 = w * f1x2;
        sx += wf1 * x;
        sz += wf1 * z;
    });
    *lanes = [s0, sx, sz];
}

/// The first-order sums `Σ w (φ, φ + εφ′, φ′X, φ′Z)` of the decomposed rule's blocks, kept as
/// lanes across the blocks (summed once, [`FirstSums::finish`]), and those of the blocks taken
/// per node.
#[derive(Default)]
struct FirstSums {
    /// `Σ w (φ, φ′X, φ′Z)` per lane.
    lanes: [wide::f64x4; 3],
    /// The four sums of the blocks taken per node.
    direct: [f64; 4],
}

impl FirstSums {
    /// The four sums, the lanes pairwise and `Σ w(φ + εφ′) = Σ wφ + bx Σ wφ′X + bz Σ wφ′Z`.
    fn finish(&self, bx: f64, bz: f64) -> [f64; 4] {
        let [s0, sx, sz] = self.lanes.map(lane_sum);
        let d = self.direct;
        [
            s0 + d[0],
            s0 + (bx * sx + bz * sz) + d[1],
            sx + d[2],
            sz + d[3],
        ]
    }
}

/// The second-order sums of [`Section::chord_inverse_taylor`] of the decomposed rule's blocks as
/// [`FirstSums`]: the six summed per node as lanes across the blocks, the ten of the blocks
/// taken per node.
#[derive(Default)]
struct SecondSums {
    /// `Σ w (φ, φ′X, φ′Z, φ″X², φ″XZ, φ″Z²)` per lane.
    lanes: [wide::f64x4; 6],
    direct: [f64; 10],
}

impl SecondSums {
    /// The ten sums, the other four formed from the six per node by `ε = bx X + bz Z`:
    /// `Σ w(φ + εφ′) = S0 + bx Sx + bz Sz`,
    /// `Σ w(2φ + 4εφ′ + ε²φ″) = 2S0 + 4(bx Sx + bz Sz) + bx² Sxx + 2bx bz Sxz + bz² Szz`,
    /// `Σ w(εφ″ + 2φ′)(X, Z) = (bx Sxx + bz Sxz + 2Sx, bx Sxz + bz Szz + 2Sz)`.
    fn finish(&self, bx: f64, bz: f64) -> [f64; 10] {
        let [s0, sx, sz, sxx, sxz, szz] = self.lanes.map(lane_sum);
        let de = bx * sx + bz * sz;
        let (exx, exz) = (bx * sxx + bz * sxz, bx * sxz + bz * szz);
        let derived = [
            s0,
            s0 + de,
            sx,
            sz,
            2.0 * s0 + 4.0 * de + (bx * exx + bz * exz),
            exx + 2.0 * sx,
            exz + 2.0 * sz,
            sxx,
            sxz,
            szz,
        ];
        let mut out = self.direct;
        for (a, d) in out.iter_mut().zip(derived) {
            *a += d;
        }
        out
    }
}

/// The sum of the four lanes, pairwise (the one order every kernel uses).
#[inline(always)]
fn lane_sum(v: wide::f64x4) -> f64 {
    let v = v.to_array();
    (v[0] + v[1]) + (v[2] + v[3])
}

/// Calls `step` on the lane groups `[X, Z, w]` of a block.
#[inline(always)]
fn for_each_group(
    groups: &[NodeGroup],
    mut step: impl FnMut(wide::f64x4, wide::f64x4, wide::f64x4),
) {
    use wide::f64x4;
    for [x, z, w] in groups {
        step(f64x4::from(*x), f64x4::from(*z), f64x4::from(*w));
    }
}

/// Four nodes as lanes: X, Z and **half** the weight `±w (P·n) ds` of each (a group padded with
/// zero-weight nodes at the origin: ε = 0 there, every term finite, each adds exactly zero). The
/// lane kernels multiply the half weights by 2φ, 2φ′, 2φ″ ([`PhiLanes`]), which is the same
/// number to the bit as `w` times φ, φ′, φ″ and spares the halvings of the φ formulas in s.
pub(super) type NodeGroup = [[f64; 4]; 3];

/// Nodes `(X, Z, w)` as lane groups `(X, Z, w/2)`, the last one padded.
pub(super) fn node_groups(nodes: &[[f64; 3]]) -> Vec<NodeGroup> {
    nodes
        .chunks(4)
        .map(|chunk| {
            let mut g = [[0.0; 4]; 3];
            for (l, &[x, z, w]) in chunk.iter().enumerate() {
                g[0][l] = x;
                g[1][l] = z;
                g[2][l] = 0.5 * w;
            }
            g
        })
        .collect()
}

/// `T′(x) = Σ k x^(k−1)/(2k + 3)` (k ≥ 1): the coefficients of the derivative of `T`.
const PHI_S_D1: [f64; 16] = {
    let mut a = [0.0; 16];
    let mut k = 0;
    while k < 16 {
        a[k] = (k + 1) as f64 / (2 * k + 5) as f64;
        k += 1;
    }
    a
};

/// The second-order sums of [`Section::chord_inverse_taylor`] over a block as
/// [`phi_sums_first_columns`] (the same lanes, the same φ and φ′, so that both orders see the
/// same numbers), with `φ″ = (m²/2)[−m(m T − r) + (m²/2)(−T + 2 m s T′ + r²)]`, `r = 1/(1 + s)`
/// (the s-derivative of φ′ times `ds/dε = m²/2`; no cancellation, `φ″(0) = 1/2`).
#[inline]
fn phi_sums_second_columns<const N: usize>(
    groups: &[NodeGroup],
    bx: f64,
    bz: f64,
    lanes: &mut [wide::f64x4; 6],
) {
    // Summed per node: `Σ w (φ, φ′X, φ′Z, φ″X², φ″XZ, φ″Z²)`; the other four sums are their
    // combinations by `ε = bx X + bz Z`, formed once over all blocks ([`SecondSums::finish`]).
    use wide::f64x4;
    let mut sums = *lanes;
    let (vbx, vbz) = (f64x4::splat(bx), f64x4::splat(bz));
    let (two, half) = (f64x4::splat(2.0), f64x4::splat(0.5));
    for_each_group(groups, |x, z, w| {
        let e = vbx * x + vbz * z;
        let PhiLanes {
            f0x2,
            f1x2,
            sv,
            m,
            r,
            q,
            t,
        } = phi_lanes::<N>(e);
        let mut tp = f64x4::splat(PHI_S_D1[N - 2]);
        for k in (0..N - 2).rev() {
            tp = tp * q + f64x4::splat(PHI_S_D1[k]);
        }
        let m2 = m * m;
        let mtr = m * t - r;
        // Half weights times 2φ, 2φ′, 2φ″.
        let f2x2 = m2 * (half * m2 * (two * m * sv * tp + r * r - t) - m * mtr);
        sums[0] += w * f0x2;
        let wf1 = w * f1x2;
        sums[1] += wf1 * x;
        sums[2] += wf1 * z;
        let w2 = w * f2x2;
        let w2x = w2 * x;
        sums[3] += w2x * x;
        sums[4] += w2x * z;
        sums[5] += w2 * z * z;
    });
    *lanes = sums;
}

/// [`phi_sums_second_columns`] with the block's term count (0: the general per-node rule).
#[inline]
fn phi_sums_second_block(
    groups: &[NodeGroup],
    terms: usize,
    bx: f64,
    bz: f64,
    sums: &mut SecondSums,
) {
    let acc = &mut sums.lanes;
    match terms {
        7 => phi_sums_second_columns::<7>(groups, bx, bz, acc),
        9 => phi_sums_second_columns::<9>(groups, bx, bz, acc),
        10 => phi_sums_second_columns::<10>(groups, bx, bz, acc),
        11 => phi_sums_second_columns::<11>(groups, bx, bz, acc),
        12 => phi_sums_second_columns::<12>(groups, bx, bz, acc),
        13 => phi_sums_second_columns::<13>(groups, bx, bz, acc),
        14 => phi_sums_second_columns::<14>(groups, bx, bz, acc),
        15 => phi_sums_second_columns::<15>(groups, bx, bz, acc),
        17 => phi_sums_second_columns::<17>(groups, bx, bz, acc),
        _ => {
            let direct = &mut sums.direct;
            for_each_node(groups, |x, z, w| {
                phi_sums_second(&[[x, z, w]], bx, bz, direct)
            });
        }
    }
}

/// [`phi_sums_first_columns`] with the block's term count (0: the general per-node rule).
#[inline]
fn phi_sums_first_block(
    groups: &[NodeGroup],
    terms: usize,
    bx: f64,
    bz: f64,
    sums: &mut FirstSums,
) {
    let acc = &mut sums.lanes;
    match terms {
        7 => phi_sums_first_columns::<7>(groups, bx, bz, acc),
        9 => phi_sums_first_columns::<9>(groups, bx, bz, acc),
        10 => phi_sums_first_columns::<10>(groups, bx, bz, acc),
        11 => phi_sums_first_columns::<11>(groups, bx, bz, acc),
        12 => phi_sums_first_columns::<12>(groups, bx, bz, acc),
        13 => phi_sums_first_columns::<13>(groups, bx, bz, acc),
        14 => phi_sums_first_columns::<14>(groups, bx, bz, acc),
        15 => phi_sums_first_columns::<15>(groups, bx, bz, acc),
        17 => phi_sums_first_columns::<17>(groups, bx, bz, acc),
        _ => {
            let [mut s0, mut sa, mut sx, mut sz] = sums.direct;
            for_each_node(groups, |x, z, w| {
                let e = bx * x + bz * z;
                let (f0, f1, _) = phi_log1(e);
                s0 += w * f0;
                sa += w * (f0 + e * f1);
                let wf1 = w * f1;
                sx += wf1 * x;
                sz += wf1 * z;
            });
            sums.direct = [s0, sa, sx, sz];
        }
    }
}

/// Calls `step` on every node `(X, Z, w)` of the groups (the padding included: it adds zero),
/// the full weight restored from the groups' half weights (exactly).
#[inline]
fn for_each_node(groups: &[NodeGroup], mut step: impl FnMut(f64, f64, f64)) {
    for [x, z, w] in groups {
        for l in 0..4 {
            step(x[l], z[l], 2.0 * w[l]);
        }
    }
}

/// The first-order sums of the Yeoh powers' arc integrands `ψ1 = φ`, `ψ2 = 1/(1 + ε) − φ`,
/// `ψ3 = 1/(2(1 + ε)²)` over a block (see `powers.rs`): per m, `Σ w (ψ_m, ψ_m′X, ψ_m′Z)`, from the
/// lanes of [`phi_lanes`] with `1/(1 + ε) = m/(1 + s)` (m = 1 − s); `N` as in
/// [`phi_sums_first_columns`].
#[inline]
fn psi_sums_first_columns<const N: usize>(
    groups: &[NodeGroup],
    bx: f64,
    bz: f64,
    lanes: &mut [[wide::f64x4; 3]; 3],
) {
    use wide::f64x4;
    let mut sums = *lanes;
    let (vbx, vbz) = (f64x4::splat(bx), f64x4::splat(bz));
    for_each_group(groups, |x, z, w| {
        let e = vbx * x + vbz * z;
        let PhiLanes {
            f0x2, f1x2, m, r, ..
        } = phi_lanes::<N>(e);
        let inv = m * r;
        let inv2 = inv * inv;
        // Twice each ψ and ψ′ against the half weights (the same products to the bit).
        let (inv_x2, inv2_x2) = (inv + inv, inv2 + inv2);
        let psi = [
            (f0x2, f1x2),
            (inv_x2 - f0x2, -inv2_x2 - f1x2),
            (inv2, -inv2_x2 * inv),
        ];
        for (sum, (p0, p1)) in sums.iter_mut().zip(psi) {
            sum[0] += w * p0;
            let wp1 = w * p1;
            sum[1] += wp1 * x;
            sum[2] += wp1 * z;
        }
    });
    *lanes = sums;
}

/// Per m the sums `Σ w (ψ_m, ψ_m′X, ψ_m′Z)` of [`psi_sums_first_columns`], kept as lanes across
/// an evaluation's blocks and summed once ([`PsiSums::finish`]).
#[derive(Default)]
pub(super) struct PsiSums {
    lanes: [[wide::f64x4; 3]; 3],
}

impl PsiSums {
    /// The sums, the lanes pairwise.
    pub(super) fn finish(&self) -> [[f64; 3]; 3] {
        self.lanes.map(|sum| sum.map(lane_sum))
    }
}

/// [`psi_sums_first_columns`] with the block's term count; 0: `per_node` on each node `[X, Z, w]`
/// (the general per-node rule).
#[inline]
pub(super) fn psi_sums_first_block(
    groups: &[NodeGroup],
    terms: usize,
    bx: f64,
    bz: f64,
    sums: &mut PsiSums,
    mut per_node: impl FnMut(&[[f64; 3]]),
) {
    let acc = &mut sums.lanes;
    match terms {
        7 => psi_sums_first_columns::<7>(groups, bx, bz, acc),
        9 => psi_sums_first_columns::<9>(groups, bx, bz, acc),
        10 => psi_sums_first_columns::<10>(groups, bx, bz, acc),
        11 => psi_sums_first_columns::<11>(groups, bx, bz, acc),
        12 => psi_sums_first_columns::<12>(groups, bx, bz, acc),
        13 => psi_sums_first_columns::<13>(groups, bx, bz, acc),
        14 => psi_sums_first_columns::<14>(groups, bx, bz, acc),
        15 => psi_sums_first_columns::<15>(groups, bx, bz, acc),
        17 => psi_sums_first_columns::<17>(groups, bx, bz, acc),
        _ => for_each_node(groups, |x, z, w| per_node(&[[x, z, w]])),
    }
}

/// `φ(ε)` for `|ε| ≥ 0.1` without a logarithm where `|s| ≤ PHI_S_MAX`, `s = ε/(2 + ε)`: with
/// `ln(1 + ε) = 2 atanh s` and `ε = 2s/(1 − s)`,
/// `φ = (1 − s)/2 − ((1 − s)²/2) s T(s²)`, `T(x) = Σ x^k/(2k + 3)` — both terms of one sign
/// ratio, no cancellation (unlike `ε − ln(1 + ε)`); the closed form with `ln_1p` beyond.
#[inline(always)]
fn phi_far(e: f64) -> f64 {
    let s = e / (2.0 + e);
    if s.abs() <= PHI_S_MAX {
        let x = s * s;
        let t = horner_n(x, &PHI_S, phi_s_terms(x));
        let m = 1.0 - s;
        (m - m * m * s * t) * 0.5
    } else {
        (e - e.ln_1p()) / (e * e)
    }
}

/// `φ` and `φ′` (the third entry unused), cheaper than [`phi_log`].
#[inline]
pub(super) fn phi_log1(e: f64) -> (f64, f64, f64) {
    if e.abs() < 0.1 {
        let n = phi_terms(e);
        (horner_n(e, &PHI, n), horner_n(e, &PHI_D1, n), 0.0)
    } else {
        let f0 = phi_far(e);
        (f0, (1.0 / (1.0 + e) - 2.0 * f0) / e, 0.0)
    }
}

/// One circle of the section (outer, passage or a chamber disc) cut at its intersections with
/// the others: its disc, the sign of its normal (+1 outwards on the outer circle, −1 into the hole
/// on the passage and the chambers: the normal points out of Ω) and its arcs.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct CircleArcs {
    pub(super) disc: Disc,
    pub(super) sign: f64,
    /// Whether the circle has no intersection with any other (one arc, the whole circle).
    pub(super) whole: bool,
    /// `(from, to, on ∂Ω)`: angles \[rad\] about the circle's centre, `from < to ≤ from + 2π`.
    pub(super) arcs: Vec<(f64, f64, bool)>,
}

/// Every circle of the section cut at its intersections with the others; a sub-arc belongs to ∂Ω
/// when its midpoint lies on the closure of Ω and on no other hole — which also handles overlapping
/// and protruding holes. Circles in the order outer, passage (if any), chamber discs.
pub(super) fn section_circles(ro: f64, ri: f64, holes: &[Disc]) -> Vec<CircleArcs> {
    let mut circles: Vec<(Disc, f64)> = vec![(
        Disc {
            centre_m: [0.0, 0.0],
            radius_m: ro,
        },
        1.0,
    )];
    if ri > 0.0 {
        circles.push((
            Disc {
                centre_m: [0.0, 0.0],
                radius_m: ri,
            },
            -1.0,
        ));
    }
    for h in holes {
        circles.push((*h, -1.0));
    }
    let inside = |p: [f64; 2], d: &Disc| {
        (p[0] - d.centre_m[0]).hypot(p[1] - d.centre_m[1]) < d.radius_m * (1.0 - 1e-12)
    };
    let mut out = Vec::with_capacity(circles.len());
    for (i, (ci, sign)) in circles.iter().enumerate() {
        let (cx, cz, r) = (ci.centre_m[0], ci.centre_m[1], ci.radius_m);
        let mut cuts: Vec<f64> = Vec::new();
        for (j, (cj, _)) in circles.iter().enumerate() {
            if i != j {
                for p in intersection_points(ci, cj) {
                    cuts.push((p[1] - cz).atan2(p[0] - cx).rem_euclid(2.0 * PI));
                }
            }
        }
        cuts.sort_by(f64::total_cmp);
        cuts.dedup_by(|a, b| (*a - *b).abs() < 1e-14);
        let spans: Vec<(f64, f64)> = if cuts.is_empty() {
            vec![(0.0, 2.0 * PI)]
        } else {
            (0..cuts.len())
                .map(|k| {
                    let a = cuts[k];
                    let b = if k + 1 < cuts.len() {
                        cuts[k + 1]
                    } else {
                        cuts[0] + 2.0 * PI
                    };
                    (a, b)
                })
                .collect()
        };
        let mut arcs = Vec::with_capacity(spans.len());
        for (a, b) in spans {
            if b - a <= 0.0 {
                continue;
            }
            let tm = 0.5 * (a + b);
            let mid = [cx + r * tm.cos(), cz + r * tm.sin()];
            let on_boundary = if i == 0 {
                !circles[1..].iter().any(|(d, _)| inside(mid, d))
            } else {
                mid[0].hypot(mid[1]) < ro * (1.0 - 1e-12)
                    && circles
                        .iter()
                        .enumerate()
                        .all(|(j, (d, _))| j == 0 || j == i || !inside(mid, d))
            };
            arcs.push((a, b, on_boundary));
        }
        out.push(CircleArcs {
            disc: *ci,
            sign: *sign,
            whole: cuts.is_empty(),
            arcs,
        });
    }
    out
}

/// The boundary-rule node `(X, Z, w (P·n) ds)` at angle `t` of a circle, Gauss weight `wt` (in t).
pub(super) fn arc_node(circle: &CircleArcs, t: f64, wt: f64) -> [f64; 3] {
    arc_node_at(circle, t.cos(), t.sin(), wt)
}

/// [`arc_node`] from `cos t` and `sin t`.
pub(super) fn arc_node_at(circle: &CircleArcs, ct: f64, st: f64, wt: f64) -> [f64; 3] {
    let ([cx, cz], r) = (circle.disc.centre_m, circle.disc.radius_m);
    let (x, z) = (cx + r * ct, cz + r * st);
    let (nx, nz) = (circle.sign * ct, circle.sign * st);
    [x, z, wt * r * (x * nx + z * nz)]
}

/// The circular arcs of ∂Ω and their Gauss nodes `(X, Z, w (P·n) ds)`, with the area and first
/// moment of Ω by the same rule (`A = ½∮P·n ds`, `∫X dA = ∮ X²/2 n_X ds`, `∫Z dA = ∮ Z²/2 n_Z ds`):
/// the full boundary rule, `n` Gauss points per arc of at most a quarter turn
/// ([`section_circles`] classifies the arcs).
pub(super) fn boundary_nodes(
    ro: f64,
    ri: f64,
    holes: &[Disc],
    n: usize,
) -> (Vec<[f64; 3]>, f64, [f64; 2]) {
    let rule = gauss_legendre(n);
    let (mut nodes, mut area, mut m1) = (Vec::new(), 0.0, [0.0, 0.0]);
    for (i, circle) in section_circles(ro, ri, holes).iter().enumerate() {
        let ([cx, cz], r) = (circle.disc.centre_m, circle.disc.radius_m);
        for &(a, b, on_boundary) in &circle.arcs {
            if !on_boundary {
                continue;
            }
            let mut push = |t: f64, wt: f64| {
                let node = arc_node(circle, t, wt);
                let (ct, st) = (t.cos(), t.sin());
                let (nx, nz) = (circle.sign * ct, circle.sign * st);
                let ds = wt * r;
                nodes.push(node);
                area += 0.5 * node[2];
                m1[0] += 0.5 * ds * node[0] * node[0] * nx;
                m1[1] += 0.5 * ds * node[1] * node[1] * nz;
            };
            // A whole circle lying well inside the body (the passage, interior holes): the
            // integrand is periodic and analytic, so the trapezoidal rule converges like ρ^N with
            // ρ = max|P|/r_So ≥ max|ε| (at the fold limit); take N for 1e-17.
            let rho = (cx.hypot(cz) + r) / ro;
            if circle.whole && i != 0 && rho < 0.6 {
                let m = ((1e-17f64.ln() / rho.ln()).ceil() as usize + 8).max(16);
                for k in 0..m {
                    push(2.0 * PI * k as f64 / m as f64, 2.0 * PI / m as f64);
                }
                continue;
            }
            let pieces = ((b - a) / (0.5 * PI)).ceil().max(1.0) as usize;
            let step = (b - a) / pieces as f64;
            for k in 0..pieces {
                let (lo, hi) = (a + k as f64 * step, a + (k + 1) as f64 * step);
                let (mt, ht) = (0.5 * (lo + hi), 0.5 * (hi - lo));
                for &(u, wu) in &rule {
                    push(mt + ht * u, wu * ht);
                }
            }
        }
    }
    (nodes, area, m1)
}

/// Intersection points of two circles (none, one or two).
fn intersection_points(a: &Disc, b: &Disc) -> Vec<[f64; 2]> {
    let dx = b.centre_m[0] - a.centre_m[0];
    let dz = b.centre_m[1] - a.centre_m[1];
    let d2 = dx * dx + dz * dz;
    let (ra, rb) = (a.radius_m, b.radius_m);
    if d2 == 0.0 {
        return vec![];
    }
    let d = d2.sqrt();
    if d > ra + rb || d < (ra - rb).abs() {
        return vec![];
    }
    let along = (d2 + ra * ra - rb * rb) / (2.0 * d);
    let across = (ra * ra - along * along).max(0.0).sqrt();
    let (ux, uz) = (dx / d, dz / d);
    let (px, pz) = (a.centre_m[0] + along * ux, a.centre_m[1] + along * uz);
    vec![
        [px - across * uz, pz + across * ux],
        [px + across * uz, pz - across * ux],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// φ summed in s against φ carried in num-dual's `Dual2` through the closed form with the
    /// series of ln(1 + ε) at 40 digits would need a big-float; instead against the ε-series
    /// (exact to 1e-17 up to |ε| = 0.1) at the switch, and against the closed form with `ln_1p`,
    /// whose rounding error is `~2 ulp/ε` relative, across the range of the s-series.
    /// The branch-free column kernels (φ, φ′ and φ″ summed in s) against the per-node rule, node
    /// by node over |s| ≤ 0.35 with each tier's term count at its upper bound of |s|.
    #[test]
    fn column_kernel_equals_the_per_node_rule() {
        for (terms, bound) in PHI_S_TIERS {
            // Each tier at the top of its range of |s|.
            let s_max = if bound.is_finite() {
                bound.sqrt() * (1.0 - 1e-9)
            } else {
                PHI_S_MAX
            };
            assert_eq!(phi_s_terms_or_zero(s_max), terms);
            let mut k = 0;
            while k <= 40 {
                // ε from s across [−s_max, s_max].
                let s = s_max * (k as f64 / 20.0 - 1.0);
                let e = 2.0 * s / (1.0 - s);
                let groups = node_groups(&[[e, 0.0, 1.0]]);
                let mut sums = FirstSums::default();
                phi_sums_first_block(&groups, terms, 1.0, 0.3, &mut sums);
                let got = sums.finish(1.0, 0.3);
                let mut want = [0.0; 4];
                phi_sums_first(&[[e, 0.0, 1.0]], 1.0, 0.3, &mut want);
                for i in 0..4 {
                    let scale = want[i].abs().max(1e-3);
                    assert!(
                        (got[i] - want[i]).abs()
                            <= 3e-15 * scale.max(1.0 / e.abs().max(0.1) * 1e-1),
                        "tier {terms}, ε = {e}, sum {i}: {} vs {}",
                        got[i],
                        want[i]
                    );
                }
                let mut sums2 = SecondSums::default();
                phi_sums_second_block(&groups, terms, 1.0, 0.3, &mut sums2);
                let got2 = sums2.finish(1.0, 0.3);
                // The reference: φ, φ′, φ″ by AD of the generic φ (the per-node rule's φ″ loses
                // ~1e-14 to cancellation beyond |ε| = 0.1).
                let (f0, f1, f2) = num_dual::second_derivative(phi_scalar, e);
                let want2 = [
                    f0,
                    f0 + e * f1,
                    f1 * e,
                    0.0,
                    2.0 * f0 + e * (4.0 * f1 + e * f2),
                    (e * f2 + 2.0 * f1) * e,
                    0.0,
                    f2 * e * e,
                    0.0,
                    0.0,
                ];
                for i in 0..10 {
                    let scale = want2[i].abs().max(1e-3);
                    assert!(
                        (got2[i] - want2[i]).abs() <= 1e-14 * scale.max(1e-2 / e.abs().max(0.1)),
                        "second order, tier {terms}, ε = {e}, sum {i}: {} vs {}",
                        got2[i],
                        want2[i]
                    );
                }
                // Both orders share φ and φ′ to the bit.
                assert_eq!(got[..4], got2[..4]);
                k += 1;
            }
        }
        assert_eq!(phi_s_terms_or_zero(0.36), 0);
    }

    /// The tier lookup is the first tier of [`PHI_S_TIERS`] holding s², at and around every bound.
    #[test]
    fn tier_lookup_equals_the_linear_scan() {
        let scan = |s2: f64| PHI_S_TIERS.iter().find(|t| s2 < t.1).map_or(17, |t| t.0);
        let mut points = vec![0.0, PHI_S_MAX * PHI_S_MAX, 1.0];
        for (_, b) in PHI_S_TIERS.iter().filter(|t| t.1.is_finite()) {
            points.extend([*b, b.next_down(), b.next_up(), 0.5 * b, 1.5 * b]);
        }
        for k in 0..=2000 {
            points.push(0.13 * k as f64 / 2000.0);
        }
        for s2 in points {
            assert_eq!(phi_s_terms(s2), scan(s2), "s² = {s2}");
        }
    }

    #[test]
    fn phi_in_s_matches_the_series_and_the_closed_form() {
        for e in [0.1f64, -0.1, 0.1000001, -0.1000001] {
            let series = horner_n(e, &PHI, 20);
            assert!((phi_far(e) - series).abs() <= 2e-16 * series, "{e}");
        }
        let mut e: f64 = -0.52;
        while e < 1.08 {
            if e.abs() >= 0.1 {
                let closed = (e - e.ln_1p()) / (e * e);
                let tol = 4.0 * f64::EPSILON / e.abs() + 2.0 * f64::EPSILON;
                assert!(
                    (phi_far(e) - closed).abs() <= tol * closed,
                    "{e}: {} vs {closed}",
                    phi_far(e)
                );
                assert_eq!(phi_scalar(e), phi_far(e));
                let d = phi_scalar(num_dual::Dual64::from(e));
                assert!((d.re - phi_far(e)).abs() <= 4e-16 * d.re, "{e}");
            }
            e += 0.0173;
        }
    }

    /// Each tier's polynomial of the lane kernels against the series of T (40 terms) across the
    /// tier's range of x = s²: the constant terms are both `1/3` rounded, and the rest,
    /// `x (c1 + c2 x + …)` (below 0.04), agrees to 1.5e-17 of T — the interpolants' own error is
    /// 4e-18, f64 rounding of the rest ~1e-17 (the sums themselves, each rounded once more, can
    /// differ by an ulp of T).
    #[test]
    fn economized_t_matches_the_series_on_each_tier() {
        fn check<const N: usize>(top: f64) {
            let c = t_economized::<N>();
            assert!(c.len() < N, "tier {N}: {} terms", c.len());
            assert_eq!(c[0], 1.0 / 3.0, "tier {N}");
            for i in 0..=400 {
                let x = top * i as f64 / 400.0;
                let mut series = 0.0;
                for k in (1..40).rev() {
                    series = series * x + 1.0 / (2 * k + 3) as f64;
                }
                let series_rest = series * x;
                let mut p = c[c.len() - 1];
                for k in (1..c.len() - 1).rev() {
                    p = p * x + c[k];
                }
                let rest = p * x;
                assert!(
                    (rest - series_rest).abs() <= 1.5e-17 * (1.0 / 3.0 + series_rest),
                    "tier {N}, x = {x}: {rest} vs {series_rest}"
                );
            }
        }
        let top = |n: usize| {
            let bound = PHI_S_TIERS.iter().find(|t| t.0 == n).unwrap().1;
            bound.min(PHI_S_MAX * PHI_S_MAX)
        };
        check::<7>(top(7));
        check::<9>(top(9));
        check::<10>(top(10));
        check::<11>(top(11));
        check::<12>(top(12));
        check::<13>(top(13));
        check::<14>(top(14));
        check::<15>(top(15));
        check::<17>(top(17));
    }
}
