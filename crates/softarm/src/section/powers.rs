//! The section integrals that higher powers of the Rivlin invariant need (hyperelastic models
//! beyond neo-Hookean, `docs/model-extensions.md`).
//!
//! With `s = λ1 + 2η` and `t = λ1 s`, the invariant of MODEL.md §3 is `I1 − 3 = t + 1/t − 2`, so
//! `(I1 − 3)^n` is a Laurent polynomial in t of degrees −n..n. Its section integral needs the
//! moments `M_j = ∫_Ω η^j dA` (j ≤ n) and the inverse powers `K_m = ∫_Ω s^(−m) dA` (m ≤ n):
//!
//! * **closed section**: per disc (centre c, radius R, `η0 = a·c`, `s0 = λ1 + 2η0`,
//!   `w = √(s0² − 4R²κ²)`): `M2 = πR²(η0² + κ²R²/4)`, `M3 = πR²(η0³ + 3η0κ²R²/4)`,
//!   `K1 = 2πR²/(s0 + w)`, `K2 = −∂K1/∂s0 = 2πR²/(w(s0 + w))`, `K3 = −½∂K2/∂s0 = πR²/w³`;
//! * **chord section** (boundary rule): a homogeneous polynomial of degree k integrates as
//!   `∫ p dA = ∮ p (P·n) ds/(k + 2)`, and `∫ f(ε) dA = ∮ ψ(ε) (P·n) ds` with `ε = 2η/λ1` and
//!   `ψ(ε) = ε⁻² ∫₀^ε τ f(τ) dτ`: for `f = (1 + ε)^(−m)`, `ψ1 = φ = (ε − ln(1 + ε))/ε²`,
//!   `ψ2 = 1/(1 + ε) − φ`, `ψ3 = 1/(2(1 + ε)²)` — all analytic at ε = 0, without cancellation.
//!
//! Both carry the scalar type through every operation (any derivative order).

use super::boundary::{phi_terms, PHI};
use super::Section;
use crate::math::Scalar;
use crate::robot::SectionMode;
use std::f64::consts::PI;

/// Section integrals in `y = (λ1, a_X, a_Z)`: moments and inverse powers (see module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionPowers<S> {
    /// `M_j = ∫_Ω η^j dA`, j = 0..=3 \[m^(2)\] (η is dimensionless).
    pub moments: [S; 4],
    /// `K_m = ∫_Ω (λ1 + 2η)^(−m) dA`, m = 1..=3 \[m²\].
    pub inverse: [S; 3],
}

impl<S: Scalar> SectionPowers<S> {
    /// `∫_Ω (I1 − 3)^n dA` for n = 1, 2, 3 \[m²\], from `t = λ1² + 2λ1η`:
    /// `u = t + 1/t − 2`, `u² = t² + t⁻² − 4(t + t⁻¹) + 6`,
    /// `u³ = t³ + t⁻³ − 6(t² + t⁻²) + 15(t + t⁻¹) − 20`.
    pub fn invariant_powers(&self, lambda1: S) -> [S; 3] {
        let [m0, m1, m2, m3] = self.moments;
        let al = lambda1 * lambda1;
        let be = lambda1 * S::from(2.0);
        let t1 = al * m0 + be * m1;
        let t2 = al * al * m0 + al * be * m1 * S::from(2.0) + be * be * m2;
        let t3 = al * al * al * m0
            + al * al * be * m1 * S::from(3.0)
            + al * be * be * m2 * S::from(3.0)
            + be * be * be * m3;
        let il = lambda1.recip();
        let n1 = self.inverse[0] * il;
        let n2 = self.inverse[1] * il * il;
        let n3 = self.inverse[2] * il * il * il;
        let p1 = t1 + n1;
        let p2 = t2 + n2;
        [
            p1 - m0 * S::from(2.0),
            p2 - p1 * S::from(4.0) + m0 * S::from(6.0),
            t3 + n3 - p2 * S::from(6.0) + p1 * S::from(15.0) - m0 * S::from(20.0),
        ]
    }
}

/// `φ(ε) = (ε − ln(1 + ε))/ε²` for any scalar: its series near 0 (the tiers of the f64 rule).
fn phi_scalar<S: Scalar>(e: S) -> S {
    let r = e.re();
    if r.abs() < 0.1 {
        let n = phi_terms(r);
        let mut acc = S::zero();
        for &c in PHI[..n].iter().rev() {
            acc = acc * e + S::from(c);
        }
        acc
    } else {
        (e - (S::one() + e).ln()) / (e * e)
    }
}

impl Section {
    /// [`SectionPowers`] by the section's resolved mode.
    pub fn powers<S: Scalar>(&self, lambda1: S, a: [S; 2]) -> SectionPowers<S> {
        match self.mode {
            SectionMode::Chord => self.chord_powers(lambda1, a),
            SectionMode::Closed | SectionMode::Auto => self.closed_powers(lambda1, a),
        }
    }

    /// [`SectionPowers`] by full-disc subtraction (closed section only).
    pub fn closed_powers<S: Scalar>(&self, lambda1: S, a: [S; 2]) -> SectionPowers<S> {
        let k2 = a[0] * a[0] + a[1] * a[1];
        let mut m = [S::zero(); 4];
        let mut k = [S::zero(); 3];
        let mut add = |sign: f64, centre: [f64; 2], r: f64| {
            let area = sign * PI * r * r;
            let eta0 = a[0] * S::from(centre[0]) + a[1] * S::from(centre[1]);
            let spread = k2 * S::from(r * r / 4.0);
            m[0] += S::from(area);
            m[1] += eta0 * S::from(area);
            m[2] += (eta0 * eta0 + spread) * S::from(area);
            m[3] += eta0 * (eta0 * eta0 + spread * S::from(3.0)) * S::from(area);
            let s0 = lambda1 + eta0 * S::from(2.0);
            let w = (s0 * s0 - k2 * S::from(4.0 * r * r)).sqrt();
            let inv_sum = (s0 + w).recip();
            let inv_w = w.recip();
            k[0] += inv_sum * S::from(2.0 * area);
            k[1] += inv_sum * inv_w * S::from(2.0 * area);
            k[2] += inv_w * inv_w * inv_w * S::from(area);
        };
        add(1.0, [0.0, 0.0], self.outer_radius_m);
        if self.passage_radius_m > 0.0 {
            add(-1.0, [0.0, 0.0], self.passage_radius_m);
        }
        for hole in &self.holes {
            add(-1.0, hole.centre_m, hole.radius_m);
        }
        SectionPowers {
            moments: m,
            inverse: k,
        }
    }

    /// [`SectionPowers`] by the boundary rule (any section; the model's rule for chord sections).
    /// `M0` and `M1` are the section's own area and first moment (the same rule).
    pub fn chord_powers<S: Scalar>(&self, lambda1: S, a: [S; 2]) -> SectionPowers<S> {
        let il = lambda1.recip();
        let (bx, bz) = (a[0] * il * S::from(2.0), a[1] * il * S::from(2.0));
        let (mut m2, mut m3) = (S::zero(), S::zero());
        let (mut k1, mut k2, mut k3) = (S::zero(), S::zero(), S::zero());
        for &[x, z, w] in &self.boundary {
            let eta = a[0] * S::from(x) + a[1] * S::from(z);
            let eta2 = eta * eta;
            m2 += eta2 * S::from(w / 4.0);
            m3 += eta2 * eta * S::from(w / 5.0);
            let e = bx * S::from(x) + bz * S::from(z);
            let phi = phi_scalar(e);
            let inv1 = (S::one() + e).recip();
            k1 += phi * S::from(w);
            k2 += (inv1 - phi) * S::from(w);
            k3 += inv1 * inv1 * S::from(0.5 * w);
        }
        let m = self.first_moment_m3;
        SectionPowers {
            moments: [
                S::from(self.area_m2),
                a[0] * S::from(m[0]) + a[1] * S::from(m[1]),
                m2,
                m3,
            ],
            inverse: [k1 * il, k2 * il * il, k3 * il * il * il],
        }
    }
}
