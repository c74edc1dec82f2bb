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
//! * **chord section** (its decomposed rule: the closed discs' `K_m` above plus the boundary
//!   rule's integrand on the correction arcs, see `decomposed.rs`; moments by the boundary rule): a homogeneous polynomial of degree k integrates as
//!   `∫ p dA = ∮ p (P·n) ds/(k + 2)`, and `∫ f(ε) dA = ∮ ψ(ε) (P·n) ds` with `ε = 2η/λ1` and
//!   `ψ(ε) = ε⁻² ∫₀^ε τ f(τ) dτ`: for `f = (1 + ε)^(−m)`, `ψ1 = φ = (ε − ln(1 + ε))/ε²`,
//!   `ψ2 = 1/(1 + ε) − φ`, `ψ3 = 1/(2(1 + ε)²)` — all analytic at ε = 0, without cancellation.
//!
//! Both carry the scalar type through every operation (any derivative order).

use super::boundary::{phi_log, phi_log1, phi_scalar};
use super::{Section, SectionKind, Taylor3};
use crate::math::Scalar;

/// Section integrals in `y = (λ1, a_X, a_Z)`: moments and inverse powers (see module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionPowers<S> {
    /// `M_j = ∫_Ω η^j dA`, j = 0..=3 \[m^(2)\] (η is dimensionless).
    pub moments: [S; 4],
    /// `K_m = ∫_Ω (λ1 + 2η)^(−m) dA`, m = 1..=3 \[m²\].
    pub inverse: [S; 3],
}

impl<S: Scalar> SectionPowers<S> {
    /// `∫_Ω t^j dA` and `∫_Ω t^(−j) dA`, j = 1, 2, 3 \[m²\], at `λ1`: with `t = λ1² + 2λ1η`,
    /// `∫t = λ²M0 + 2λM1`, `∫t² = λ⁴M0 + 4λ³M1 + 4λ²M2`,
    /// `∫t³ = λ⁶M0 + 6λ⁵M1 + 12λ⁴M2 + 8λ³M3`, and `∫t^(−m) = K_m/λ1^m`.
    pub fn t_powers(&self, lambda1: S) -> ([S; 3], [S; 3]) {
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
        ([t1, t2, t3], [n1, n2, n3])
    }

    /// `∫_Ω (I1 − 3)^n dA` for n = 1, 2, 3 \[m²\]: the Laurent sums of
    /// [`t_powers`](Self::t_powers), `u = t + 1/t − 2`, `u² = t² + t⁻² − 4(t + t⁻¹) + 6`,
    /// `u³ = t³ + t⁻³ − 6(t² + t⁻²) + 15(t + t⁻¹) − 20`.
    pub fn invariant_powers(&self, lambda1: S) -> [S; 3] {
        let m0 = self.moments[0];
        let ([t1, t2, t3], [n1, n2, n3]) = self.t_powers(lambda1);
        let p1 = t1 + n1;
        let p2 = t2 + n2;
        [
            p1 - m0 * S::from(2.0),
            p2 - p1 * S::from(4.0) + m0 * S::from(6.0),
            t3 + n3 - p2 * S::from(6.0) + p1 * S::from(15.0) - m0 * S::from(20.0),
        ]
    }
}

impl Section {
    /// [`SectionPowers`] by the section's kind.
    pub fn powers<S: Scalar>(&self, lambda1: S, a: [S; 2]) -> SectionPowers<S> {
        match self.kind {
            SectionKind::Chord => self.chord_powers(lambda1, a),
            SectionKind::Closed => self.closed_powers(lambda1, a),
        }
    }

    /// [`SectionPowers`] by full-disc subtraction (closed section only): the moments
    /// ([`closed_moments`](Self::closed_moments)) and the inverse powers
    /// ([`closed_inverse_powers`](Self::closed_inverse_powers), the definition). For first-order
    /// scalars (gradients, the hot path) the inverse powers come from their closed-form first
    /// derivatives in f64 ([`closed_inverse_powers_gradient`](Self::closed_inverse_powers_gradient)),
    /// lifted once.
    pub fn closed_powers<S: Scalar>(&self, lambda1: S, a: [S; 2]) -> SectionPowers<S> {
        let inverse = if S::NDERIV == 1 {
            let y = [lambda1.re(), a[0].re(), a[1].re()];
            self.closed_inverse_powers_gradient(y)
                .map(|t| t.lift(lambda1, a, y))
        } else {
            self.closed_inverse_powers(lambda1, a)
        };
        SectionPowers {
            moments: self.closed_moments(a),
            inverse,
        }
    }

    /// `M_j = ∫_Ω η^j dA`, j = 0..=3, of the closed section: per disc (centre c, radius R,
    /// `η0 = a·c`) `±πR² (1, η0, η0² + κ²R²/4, η0³ + 3η0κ²R²/4)`.
    pub fn closed_moments<S: Scalar>(&self, a: [S; 2]) -> [S; 4] {
        let k2 = a[0] * a[0] + a[1] * a[1];
        let mut m = [S::zero(); 4];
        for d in &self.closed_discs {
            let area = 0.5 * d.weight_m2; // ±πR²
            let eta0 = a[0] * S::from(d.centre_m[0]) + a[1] * S::from(d.centre_m[1]);
            let spread = k2 * S::from(d.four_r2 / 16.0);
            m[0] += S::from(area);
            m[1] += eta0 * S::from(area);
            m[2] += (eta0 * eta0 + spread) * S::from(area);
            m[3] += eta0 * (eta0 * eta0 + spread * S::from(3.0)) * S::from(area);
        }
        m
    }

    /// `K_m = ∫_Ω (λ1 + 2a·P)^(−m) dA`, m = 1, 2, 3, of the closed section — the definition of the
    /// closed form (K1 is [`closed_inverse_integral`](Self::closed_inverse_integral)): per disc,
    /// `s0 = λ1 + 2a·c`, `w = √(s0² − 4R²κ²)`: `K1 = 2πR²/(s0 + w)`, `K2 = 2πR²/(w(s0 + w))`,
    /// `K3 = πR²/w³` (signed as the disc).
    pub fn closed_inverse_powers<S: Scalar>(&self, lambda1: S, a: [S; 2]) -> [S; 3] {
        let k2 = a[0] * a[0] + a[1] * a[1];
        let mut k = [S::zero(); 3];
        for d in &self.closed_discs {
            let [cx, cz] = d.centre_m;
            let s0 = lambda1 + (a[0] * S::from(cx) + a[1] * S::from(cz)) * S::from(2.0);
            let w = (s0 * s0 - k2 * S::from(d.four_r2)).sqrt();
            let inv_sum = (s0 + w).recip();
            let inv_w = w.recip();
            k[0] += inv_sum * S::from(d.weight_m2);
            k[1] += inv_sum * inv_w * S::from(d.weight_m2);
            k[2] += inv_w * inv_w * inv_w * S::from(0.5 * d.weight_m2);
        }
        k
    }

    /// `K1, K2, K3` of the closed section with their gradients in `y = (λ1, a_X, a_Z)` (f64). Per
    /// disc, with `u = λ1 + 2a·c`, `k = κ²`, `c = 4R²`, `w = √(u² − ck)`:
    /// `∂_u K1 = −K2`, `∂_k K1 = πR² c/(w(u + w)²)`; `∂_u K2 = −2K3`,
    /// `∂_k K2 = πR² c(u + 2w)/(w³(u + w)²)`; `∂_u K3 = −3πR² u/w⁵`, `∂_k K3 = 3πR² c/(2w⁵)`;
    /// `u_y = (1, 2c_X, 2c_Z)`, `k_y = (0, 2a_X, 2a_Z)`.
    pub fn closed_inverse_powers_gradient(&self, y: [f64; 3]) -> [Taylor3; 3] {
        let k2 = y[1] * y[1] + y[2] * y[2];
        let mut out = [Taylor3 {
            value: 0.0,
            grad: [0.0; 3],
            hess: [0.0; 6],
            order: 1,
        }; 3];
        for d in &self.closed_discs {
            let area = 0.5 * d.weight_m2; // ±πR²
            let c = d.four_r2;
            let [cx, cz] = d.centre_m;
            let u = y[0] + 2.0 * (y[1] * cx + y[2] * cz);
            let w = (u * u - c * k2).sqrt();
            // One division: ρ = 1/(w(u + w)), t = wρ = 1/(u + w), 1/w = (u + w)ρ.
            let rho = 1.0 / (w * (u + w));
            let t = w * rho;
            let iw = (u + w) * rho;
            let iw3 = iw * iw * iw;
            let k = [2.0 * area * t, 2.0 * area * t * iw, area * iw3];
            let du = [-k[1], -2.0 * k[2], -3.0 * area * u * iw3 * iw * iw];
            let dk = [
                area * c * iw * t * t,
                area * c * (u + 2.0 * w) * iw3 * t * t,
                1.5 * area * c * iw3 * iw * iw,
            ];
            for (o, ((kv, ku), kk)) in out.iter_mut().zip(k.iter().zip(&du).zip(&dk)) {
                o.value += kv;
                o.grad[0] += ku;
                o.grad[1] += ku * 2.0 * cx + kk * 2.0 * y[1];
                o.grad[2] += ku * 2.0 * cz + kk * 2.0 * y[2];
            }
        }
        out
    }

    /// `Σ_n c_n U_n`, `U_n = ∫_Ω (I1 − 3)^n dA` (n = 1, 2, 3) \[m²·c\], on the closed section and
    /// its gradient in `y = (λ1, a_X, a_Z)`, in closed form (f64): the first-order hot path of
    /// Yeoh bodies, the closed-form derivative of [`closed_powers`](Self::closed_powers) +
    /// [`invariant_powers`](SectionPowers::invariant_powers) (the definition; tests compare the
    /// two by AD).
    ///
    /// One pass over the discs. With `∫t^j = λ1^j ∫s^j` and `∫t^(−j) = λ1^(−j) K_j`, per disc
    /// (signed area `A = ±πR²`, `u = λ1 + 2a·c`, `k = κ²`, `b = kR²`, `C = 4R²`; `ζ = a·(P − c)`
    /// has disc moments 0, `AkR²/4`, 0): `∫s = Au`, `∫s² = A(u² + b)`, `∫s³ = Au(u² + 3b)`; and
    /// with `D = √(u² − Ck)`, `ρ = 1/(D(u + D))` (one square root, one division),
    /// `t = Dρ = 1/(u + D)`, `1/D = (u + D)ρ`: `K1 = 2At`, `K2 = 2At/D` (`= −∂_u K1`),
    /// `K3 = A/D³` (`= ½ ∂²_u K1`), `∂_u K3 = −3Au/D⁵`, `∂_k K1 = ACt²/D`,
    /// `∂_k K2 = ACt(t + 1/D)/D²`, `∂_k K3 = 3AC/(2D⁵)`. The chain to y: `u_y = (1, 2c_X, 2c_Z)`,
    /// `k_y = (0, 2a_X, 2a_Z)`, plus the explicit `λ1^(±j)` in `∂/∂λ1`. Value and explicit
    /// λ-derivative come from six sums `Σ A (∫s^j, K_j)` after the loop; the u- and
    /// k-derivatives are combined per disc. Every power `X_j = ∫t^j + ∫t^(−j)` is large (∼A)
    /// and the `U_n` are its small Laurent combinations (`U2 = X2 − 4X1 + 6A`, …): they are
    /// formed first and only then weighted by `c_n`, so that the result is a smooth function of
    /// each `c_n` (weighting the powers by folded coefficients such as `c1 − 4c2 + 15c3` would
    /// add a rounding of the size of the largest `c_n` times A, not smooth in the others).
    pub fn closed_invariant_gradient(&self, y: [f64; 3], c: [f64; 3]) -> (f64, [f64; 3]) {
        let lam = y[0];
        let k = y[1] * y[1] + y[2] * y[2];
        let il = 1.0 / lam;
        let (l2, il2) = (lam * lam, il * il);
        let (l3, il3) = (l2 * lam, il2 * il);
        // The Laurent combinations of (X1, X2, X3) weighted by c: Σ_n c_n U_n(X).
        let combine = |x1: f64, x2: f64, x3: f64| {
            c[0] * x1 + c[1] * (x2 - 4.0 * x1) + c[2] * (x3 - 6.0 * x2 + 15.0 * x1)
        };
        // Σ A·(∫s, ∫s², ∫s³, K1, K2, K3) per unit A; Σ A ∂_u (·1, ·c_X, ·c_Z); Σ A ∂_k.
        let mut sums = [0.0; 6];
        let (mut gu, mut gx, mut gz, mut gk) = (0.0, 0.0, 0.0, 0.0);
        for d in &self.closed_discs {
            let area = 0.5 * d.weight_m2; // ±πR²
            let cr = d.four_r2;
            let [cx, cz] = d.centre_m;
            let u = lam + 2.0 * (y[1] * cx + y[2] * cz);
            let uu = u * u;
            // ∫s², ∫s³ per unit A (b = kR²).
            let b = 0.25 * cr * k;
            let s2 = uu + b;
            let s3 = u * (s2 + 2.0 * b);
            // K_j per unit A: 2t, 2t/D, 1/D³.
            let dd = (uu - cr * k).sqrt();
            let sum = u + dd;
            let rho = 1.0 / (dd * sum);
            let t = dd * rho;
            let id = sum * rho;
            let id2 = id * id;
            let k1 = 2.0 * t;
            let k2 = k1 * id;
            let k3 = id2 * id;
            let k3id2 = k3 * id2;
            for (acc, x) in sums.iter_mut().zip([u, s2, s3, k1, k2, k3]) {
                *acc += area * x;
            }
            // ∂_u X_j and ∂_k X_j/C per unit A, then their Laurent combinations.
            let du = combine(
                lam - il * k2,
                2.0 * l2 * u - 2.0 * il2 * k3,
                3.0 * l3 * s2 - 3.0 * il3 * u * k3id2,
            );
            let dk = combine(
                0.5 * il * t * k2,
                0.25 * l2 + 0.5 * il2 * k2 * (t + id) * id,
                0.75 * l3 * u + 1.5 * il3 * k3id2,
            );
            let du = area * du;
            gu += du;
            gx += du * cx;
            gz += du * cz;
            gk += area * cr * dk;
        }
        let [s1, s2, s3, k1, k2, k3] = sums;
        let m0: f64 = self.closed_discs.iter().map(|d| 0.5 * d.weight_m2).sum();
        let (p1, p2, p3) = (lam * s1, l2 * s2, l3 * s3);
        let (n1, n2, n3) = (il * k1, il2 * k2, il3 * k3);
        // U_n = X-combinations with the constant terms −2A, 6A, −20A (A = Σ A of the same sums,
        // so that U_n vanishes at rest to the rounding of the sums themselves).
        let (x1, x2) = (p1 + n1, p2 + n2);
        let u1 = x1 - 2.0 * m0;
        let u2 = x2 - 4.0 * x1 + 6.0 * m0;
        let u3 = p3 + n3 - 6.0 * x2 + 15.0 * x1 - 20.0 * m0;
        let value = c[0] * u1 + c[1] * u2 + c[2] * u3;
        // λ × the explicit λ-derivative of X_j: j (∫t^j − ∫t^(−j)).
        let e = combine(p1 - n1, 2.0 * (p2 - n2), 3.0 * (p3 - n3));
        (
            value,
            [e * il + gu, 2.0 * (gx + gk * y[1]), 2.0 * (gz + gk * y[2])],
        )
    }

    /// [`SectionPowers`] of the chord section by its rule (the closed discs plus the arcs of the
    /// decomposed rule, or the fallback boundary rule where the pose needs it, as
    /// [`chord_inverse_integral`](Self::chord_inverse_integral)). `M0` and `M1` are the section's
    /// own area and first moment (the same rule), `M2`, `M3` the boundary rule's polynomial sums.
    /// For first- and second-order scalars the arc sums are formed in f64 with closed-form
    /// derivatives of ψ and lifted once (exact to second order, like the neo-Hookean rule), the
    /// discs by their closed-form gradient (first order) or carried through (second order);
    /// otherwise the scalar type is carried through everything
    /// ([`chord_powers_direct`](Self::chord_powers_direct), the definition).
    pub fn chord_powers<S: Scalar>(&self, lambda1: S, a: [S; 2]) -> SectionPowers<S> {
        let order = S::NDERIV;
        if order == 0 || order > 2 {
            return self.chord_powers_direct(lambda1, a);
        }
        let y = [lambda1.re(), a[0].re(), a[1].re()];
        let (decomposed, taylors) = self.chord_boundary_sums(y, order);
        let il = lambda1.recip();
        let [f1, f2, f3] = taylors.map(|t| t.lift(lambda1, a, y));
        let mut inverse = [f1 * il, f2 * il * il, f3 * il * il * il];
        if decomposed {
            let closed = if order == 1 {
                self.closed_inverse_powers_gradient(y)
                    .map(|t| t.lift(lambda1, a, y))
            } else {
                self.closed_inverse_powers(lambda1, a)
            };
            for (k, c) in inverse.iter_mut().zip(closed) {
                *k += c;
            }
        }
        SectionPowers {
            moments: self.chord_moments(a),
            inverse,
        }
    }

    /// `M0..M3` of the chord section: its area and first moment, and from the boundary sums
    /// `Σ w (X², XZ, Z², X³, X²Z, XZ², Z³)` (a homogeneous polynomial of degree k integrates as
    /// `∮ p (P·n) ds/(k + 2)`).
    fn chord_moments<S: Scalar>(&self, a: [S; 2]) -> [S; 4] {
        let m = self.first_moment_m3;
        let (ax, az) = (a[0], a[1]);
        let [xx, xz, zz, xxx, xxz, xzz, zzz] = self.poly_sums.map(S::from);
        let m2 = (ax * ax * xx + ax * az * xz * S::from(2.0) + az * az * zz) * S::from(0.25);
        let m3 = (ax * ax * ax * xxx
            + ax * ax * az * xxz * S::from(3.0)
            + ax * az * az * xzz * S::from(3.0)
            + az * az * az * zzz)
            * S::from(0.2);
        [
            S::from(self.area_m2),
            ax * S::from(m[0]) + az * S::from(m[1]),
            m2,
            m3,
        ]
    }

    /// The arc sums of the chord rule as [`Taylor3`] in `y = (λ1, a_X, a_Z)`,
    /// `F_m = Σ w ψ_m(ε)` (so that the arcs' share of `K_m` is `λ1^(−m) F_m`),
    /// `ε = 2(a_X X + a_Z Z)/λ1`: `F_y = Σ w ψ′ ε_y`, `F_yy = Σ w (ψ″ ε_y ε_yᵀ + ψ′ ε_yy)` with
    /// `ε_y = (−ε, 2X, 2Z)/λ1`, `ε_λλ = 2ε/λ1²`, `ε_λa = −ε_a/λ1`, `ε_aa = 0`; and whether they are
    /// the decomposed rule's (the closed discs to be added) or the full boundary rule's.
    pub fn chord_boundary_sums(&self, y: [f64; 3], order: usize) -> (bool, [Taylor3; 3]) {
        let il = 1.0 / y[0];
        let (bx, bz) = (2.0 * y[1] * il, 2.0 * y[2] * il);
        let mut out = [Taylor3 {
            value: 0.0,
            grad: [0.0; 3],
            hess: [0.0; 6],
            order: order.min(2),
        }; 3];
        let mut add = |nodes: &[[f64; 3]]| psi_sums(nodes, bx, bz, il, order, &mut out);
        let decomposed = self.decomposition.visit(y, &mut add);
        if !decomposed {
            self.fallback.visit(y, add);
        }
        (decomposed, out)
    }

    /// [`chord_powers`](Self::chord_powers) with the scalar type carried through every node and
    /// disc (any derivative order): the definition, the reference in tests.
    pub fn chord_powers_direct<S: Scalar>(&self, lambda1: S, a: [S; 2]) -> SectionPowers<S> {
        let y = [lambda1.re(), a[0].re(), a[1].re()];
        let il = lambda1.recip();
        let (bx, bz) = (a[0] * il * S::from(2.0), a[1] * il * S::from(2.0));
        let mut k = [S::zero(); 3];
        let mut add = |nodes: &[[f64; 3]]| {
            for &[x, z, w] in nodes {
                let e = bx * S::from(x) + bz * S::from(z);
                let phi = phi_scalar(e);
                let inv1 = (S::one() + e).recip();
                k[0] += phi * S::from(w);
                k[1] += (inv1 - phi) * S::from(w);
                k[2] += inv1 * inv1 * S::from(0.5 * w);
            }
        };
        let decomposed = self.decomposition.visit(y, &mut add);
        if !decomposed {
            self.fallback.visit(y, add);
        }
        let mut inverse = [k[0] * il, k[1] * il * il, k[2] * il * il * il];
        if decomposed {
            for (k, c) in inverse
                .iter_mut()
                .zip(self.closed_inverse_powers(lambda1, a))
            {
                *k += c;
            }
        }
        SectionPowers {
            moments: self.chord_moments(a),
            inverse,
        }
    }
}

/// Adds `Σ w ψ_m` and its derivatives (see [`Section::chord_boundary_sums`]) over the nodes.
fn psi_sums(nodes: &[[f64; 3]], bx: f64, bz: f64, il: f64, order: usize, out: &mut [Taylor3; 3]) {
    for &[x, z, w] in nodes {
        let e = bx * x + bz * z;
        let (f0, f1, f2) = if order >= 2 { phi_log(e) } else { phi_log1(e) };
        let inv = 1.0 / (1.0 + e);
        let inv2 = inv * inv;
        // (ψ, ψ′, ψ″) for m = 1, 2, 3.
        let psi = [
            (f0, f1, f2),
            (inv - f0, -inv2 - f1, 2.0 * inv2 * inv - f2),
            (0.5 * inv2, -inv2 * inv, 3.0 * inv2 * inv2),
        ];
        let de = [-e * il, 2.0 * x * il, 2.0 * z * il];
        for (t, &(p0, p1, p2)) in out.iter_mut().zip(&psi) {
            t.value += w * p0;
            let wp1 = w * p1;
            for i in 0..3 {
                t.grad[i] += wp1 * de[i];
            }
            if order >= 2 {
                let wp2 = w * p2;
                let mut idx = 0;
                for i in 0..3 {
                    for j in i..3 {
                        let d2e = match (i, j) {
                            (0, 0) => 2.0 * e * il * il,
                            (0, j) => -de[j] * il,
                            _ => 0.0,
                        };
                        t.hess[idx] += wp2 * de[i] * de[j] + wp1 * d2e;
                        idx += 1;
                    }
                }
            }
        }
    }
}
