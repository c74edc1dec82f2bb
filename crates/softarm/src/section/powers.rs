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

use super::boundary::{phi_log, phi_log1, phi_scalar, psi_sums_first_block, PsiSums};
use super::{ClosedDisc, Section, SectionKind, Taylor3};
use crate::math::Scalar;

/// Section integrals in `y = (λ1, a_X, a_Z)`: moments and inverse powers (see module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionPowers<S> {
    /// `M_j = ∫_Ω η^j dA`, j = 0..=3 \[m^(2)\] (η is dimensionless).
    pub moments: [S; 4],
    /// `K_m = ∫_Ω (λ1 + 2η)^(−m) dA`, m = 1..=3 \[m²\].
    pub inverse: [S; 3],
}

/// Pose-independent sums over the discs of a closed section, for
/// [`Section::closed_invariant_gradient`]: per disc (signed area `A = ±πR²`, centre c, radius R)
/// the factors of its inverse powers, and the sums that make the polynomial part `∫ s^j dA` a
/// polynomial in `(λ1, a)`. Built once with the section (empty for the chord kind).
#[derive(Debug, Clone, PartialEq, Default)]
pub(super) struct ClosedPowerConstants {
    /// The discs centred on the axis (c = 0: the outer disc and the passage) and the others.
    centred_discs: Vec<PowerDisc>,
    discs: Vec<PowerDisc>,
    /// `Σ A` \[m²\].
    area_m2: f64,
    /// `Σ A c` \[m³\].
    first_moment_m3: [f64; 2],
    /// `Σ A (c_X², c_X c_Z, c_Z²)` \[m⁴\].
    second_moment_m4: [f64; 3],
    /// `Σ A (c_X³, c_X² c_Z, c_X c_Z², c_Z³)` \[m⁵\].
    third_moment_m5: [f64; 4],
    /// `Σ A R²` \[m⁴\].
    radius_moment_m4: f64,
    /// `Σ A R² c` \[m⁵\].
    radius_first_moment_m5: [f64; 2],
}

/// One disc's constant factors in [`ClosedPowerConstants`].
#[derive(Debug, Clone, Copy, PartialEq)]
struct PowerDisc {
    /// `A = ±πR²` and `2A` \[m²\].
    area_m2: f64,
    two_area_m2: f64,
    /// `c` and `2c` \[m\].
    centre_m: [f64; 2],
    two_centre_m: [f64; 2],
    /// `C = 4R²`, `C/2` and `3C/2` \[m²\].
    four_r2: f64,
    half_four_r2: f64,
    three_half_four_r2: f64,
}

impl ClosedPowerConstants {
    /// From the discs of the closed form.
    pub(super) fn new(discs: &[ClosedDisc]) -> Self {
        let mut out = Self::default();
        for d in discs {
            let area = 0.5 * d.weight_m2;
            let [cx, cz] = d.centre_m;
            let area_r2 = area * 0.25 * d.four_r2;
            let power_disc = PowerDisc {
                area_m2: area,
                two_area_m2: d.weight_m2,
                centre_m: d.centre_m,
                two_centre_m: [2.0 * cx, 2.0 * cz],
                four_r2: d.four_r2,
                half_four_r2: 0.5 * d.four_r2,
                three_half_four_r2: 1.5 * d.four_r2,
            };
            if d.centre_m == [0.0, 0.0] {
                out.centred_discs.push(power_disc);
            } else {
                out.discs.push(power_disc);
            }
            out.area_m2 += area;
            out.first_moment_m3[0] += area * cx;
            out.first_moment_m3[1] += area * cz;
            for (acc, v) in out
                .second_moment_m4
                .iter_mut()
                .zip([cx * cx, cx * cz, cz * cz])
            {
                *acc += area * v;
            }
            for (acc, v) in out.third_moment_m5.iter_mut().zip([
                cx * cx * cx,
                cx * cx * cz,
                cx * cz * cz,
                cz * cz * cz,
            ]) {
                *acc += area * v;
            }
            out.radius_moment_m4 += area_r2;
            out.radius_first_moment_m5[0] += area_r2 * cx;
            out.radius_first_moment_m5[1] += area_r2 * cz;
        }
        out
    }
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
    /// ([`closed_inverse_powers`](Self::closed_inverse_powers), the definition). For first- and
    /// second-order scalars (gradients, the hot path; Hessians of forward statics) the inverse
    /// powers come from their closed-form derivatives in f64
    /// ([`closed_inverse_powers_gradient`](Self::closed_inverse_powers_gradient),
    /// [`closed_inverse_powers_hessian`](Self::closed_inverse_powers_hessian)), lifted once.
    pub fn closed_powers<S: Scalar>(&self, lambda1: S, a: [S; 2]) -> SectionPowers<S> {
        let inverse = if S::NDERIV == 1 {
            let y = [lambda1.re(), a[0].re(), a[1].re()];
            self.closed_inverse_powers_gradient(y)
                .map(|t| t.lift(lambda1, a, y))
        } else if S::NDERIV == 2 {
            let y = [lambda1.re(), a[0].re(), a[1].re()];
            self.closed_inverse_powers_hessian(y)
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

    /// `K1, K2, K3` of the closed section with their gradients and Hessians in
    /// `y = (λ1, a_X, a_Z)` (f64), for second-order scalars (the Hessians of forward statics).
    /// Per disc (`A = ±πR²`, `C = 4R²`, `u = λ1 + 2a·c`, `k = κ²`, `D = √(u² − Ck)`,
    /// `t = 1/(u + D)`), beside the first derivatives of
    /// [`closed_inverse_powers_gradient`](Self::closed_inverse_powers_gradient):
    /// `∂_uu K1 = 2K3`, `∂_uk K1 = −∂_k K2`, `∂_kk K1 = AC²(t³/D² + t²/(2D³))`;
    /// `∂_uu K2 = 6Au/D⁵`, `∂_uk K2 = −3AC/D⁵`, `∂_kk K2 = AC²(t³/D³ + 3t²/(2D⁴) + 3t/(2D⁵))`;
    /// `∂_uu K3 = −3A/D⁵ + 15Au²/D⁷`, `∂_uk K3 = −15ACu/(2D⁷)`, `∂_kk K3 = 15AC²/(4D⁷)`; chained
    /// by `u_y = (1, 2c_X, 2c_Z)`, `k_y = (0, 2a_X, 2a_Z)`, `k_yy = diag(0, 2, 2)`:
    /// `H = K_uu u_y u_yᵀ + K_uk (u_y k_yᵀ + k_y u_yᵀ) + K_kk k_y k_yᵀ + K_k k_yy`.
    pub fn closed_inverse_powers_hessian(&self, y: [f64; 3]) -> [Taylor3; 3] {
        let k = y[1] * y[1] + y[2] * y[2];
        let ky = [0.0, 2.0 * y[1], 2.0 * y[2]];
        let mut out = [Taylor3 {
            value: 0.0,
            grad: [0.0; 3],
            hess: [0.0; 6],
            order: 2,
        }; 3];
        for d in &self.closed_discs {
            let area = 0.5 * d.weight_m2; // ±πR²
            let c = d.four_r2;
            let [cx, cz] = d.centre_m;
            let u = y[0] + 2.0 * (y[1] * cx + y[2] * cz);
            let dd = (u * u - c * k).sqrt();
            let t = 1.0 / (u + dd);
            let id = 1.0 / dd;
            let (id2, id3) = (id * id, id * id * id);
            let (id5, id7) = (id3 * id2, id3 * id2 * id2);
            let (t2, t3) = (t * t, t * t * t);
            let ac = area * c;
            let acc = ac * c;
            // [value, ∂_u, ∂_k, ∂_uu, ∂_uk, ∂_kk] of K1, K2, K3.
            let k3 = area * id3;
            let dk2 = ac * t * (t + id) * id2;
            let dk3 = 1.5 * ac * id5;
            let parts = [
                [
                    2.0 * area * t,
                    -2.0 * area * t * id,
                    ac * t2 * id,
                    2.0 * k3,
                    -dk2,
                    acc * (t3 * id2 + 0.5 * t2 * id3),
                ],
                [
                    2.0 * area * t * id,
                    -2.0 * k3,
                    dk2,
                    6.0 * area * u * id5,
                    -2.0 * dk3,
                    acc * (t3 * id3 + 1.5 * t2 * id2 * id2 + 1.5 * t * id5),
                ],
                [
                    k3,
                    -3.0 * area * u * id5,
                    dk3,
                    -3.0 * area * id5 + 15.0 * area * u * u * id7,
                    -7.5 * ac * u * id7,
                    3.75 * acc * id7,
                ],
            ];
            let uy = [1.0, 2.0 * cx, 2.0 * cz];
            for (o, [v, du, dk, duu, duk, dkk]) in out.iter_mut().zip(parts) {
                o.value += v;
                let mut n = 0;
                for i in 0..3 {
                    o.grad[i] += du * uy[i] + dk * ky[i];
                    for j in i..3 {
                        o.hess[n] += duu * uy[i] * uy[j]
                            + duk * (uy[i] * ky[j] + ky[i] * uy[j])
                            + dkk * ky[i] * ky[j]
                            + if i == j && i > 0 { 2.0 * dk } else { 0.0 };
                        n += 1;
                    }
                }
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
    /// With `X_j = λ1^j S_j + λ1^(−j) K_j`, `S_j = ∫_Ω s^j dA`, `s = λ1 + 2η`:
    /// `U1 = X1 − 2A`, `U2 = X2 − 4X1 + 6A`, `U3 = X3 − 6X2 + 15X1 − 20A`.
    ///
    /// * The polynomial part `S_j` is a polynomial in `(λ1, a)` whose coefficients are fixed
    ///   sums over the discs (`ClosedPowerConstants`, built with the section): with
    ///   `M1 = a·m`, `Q = aᵀ(Σ A c cᵀ)a`, `O = Σ A (a·c)³`, `r0 = Σ A R²`, `R1 = a·Σ A R² c`,
    ///   `k = κ²`: `S1 = λ1 A + 2M1`, `S2 = λ1² A + 4λ1 M1 + 4Q + k r0`,
    ///   `S3 = λ1³ A + 6λ1² M1 + 12λ1 Q + 8O + 3k(λ1 r0 + 2R1)` (per disc `∫s² = A(u² + kR²)`,
    ///   `∫s³ = Au(u² + 3kR²)`, `u = λ1 + 2a·c`), so it costs nothing per disc.
    /// * The inverse powers are summed per disc (signed area `A = ±πR²`, `C = 4R²`): with
    ///   `D = √(u² − Ck)` and `ρ = 1/(D(u + D))` (one square root, one division),
    ///   `t = Dρ = 1/(u + D)`, `1/D = (u + D)ρ`: `K1 = 2At`, `K2 = 2At/D`, `K3 = A/D³`;
    ///   `∂_u K1 = −K2`, `∂_u K2 = −2K3`, `∂_u K3 = −3Au/D⁵`; `∂_k K1 = (C/2) K2 t`,
    ///   `∂_k K2 = (C/2) K2 (t + 1/D)/D`, `∂_k K3 = (3C/2) A/D⁵`. The chain to y:
    ///   `u_y = (1, 2c_X, 2c_Z)`, `k_y = (0, 2a_X, 2a_Z)`, plus the explicit `λ1^(±j)`.
    ///
    /// Every `X_j` and each of its derivatives is large (∼A) and the `U_n` are its small Laurent
    /// combinations: they are formed first (from sums that do not depend on c) and only then
    /// weighted by `c_n`, so that the result is a smooth function of each `c_n` (weighting the
    /// powers by folded coefficients such as `c1 − 4c2 + 15c3` would add a rounding of the size
    /// of the largest `c_n` times A, not smooth in the others).
    pub fn closed_invariant_gradient(&self, y: [f64; 3], c: [f64; 3]) -> (f64, [f64; 3]) {
        let lam = y[0];
        let (ax, az) = (y[1], y[2]);
        let k = ax * ax + az * az;
        // Σ K1, K2, K3; Σ (K2, K3, A u/D⁵)·(c_X, c_Z); Σ A u/D⁵; Σ ∂_k K1, K2, K3.
        let p = &self.closed_power_constants;
        // Per disc: K1, K2, K3 and the factors of their derivatives (see above).
        let disc = |d: &PowerDisc, u: f64| {
            let dd = (u * u - d.four_r2 * k).sqrt();
            let sum = u + dd;
            let rho = 1.0 / (dd * sum);
            let t = dd * rho;
            let id = sum * rho;
            let id2 = id * id;
            let k1 = d.two_area_m2 * t;
            let k2 = k1 * id;
            let k3 = d.area_m2 * id2 * id;
            let k5 = k3 * id2; // A/D⁵
            let h = d.half_four_r2 * k2;
            // K1, K2, K3, A u/D⁵, ∂_k K1, ∂_k K2, ∂_k K3.
            [
                k1,
                k2,
                k3,
                k5 * u,
                h * t,
                h * (t + id) * id,
                d.three_half_four_r2 * k5,
            ]
        };
        // Σ K1, K2, K3, A u/D⁵, ∂_k K1, K2, K3 over all discs; Σ (K2, K3, A u/D⁵)·(c_X, c_Z)
        // over the discs off the centre (the outer disc and the passage have c = 0, u = λ1).
        let mut sums = [0.0; 7];
        for d in &p.centred_discs {
            for (acc, v) in sums.iter_mut().zip(disc(d, lam)) {
                *acc += v;
            }
        }
        let (mut v2x, mut v2z, mut v3x, mut v3z) = (0.0, 0.0, 0.0, 0.0);
        let (mut wx, mut wz) = (0.0, 0.0);
        for d in &p.discs {
            let u = lam + ax * d.two_centre_m[0] + az * d.two_centre_m[1];
            let values = disc(d, u);
            for (acc, v) in sums.iter_mut().zip(values) {
                *acc += v;
            }
            let [cx, cz] = d.centre_m;
            let [_, k2, k3, wu, ..] = values;
            v2x += k2 * cx;
            v2z += k2 * cz;
            v3x += k3 * cx;
            v3z += k3 * cz;
            wx += wu * cx;
            wz += wu * cz;
        }
        let [v1, v2, v3, w, g1, g2, g3] = sums;
        let m0 = p.area_m2;
        let m = p.first_moment_m3;
        // The polynomial part from M1 = a·m, Qa, Q = a·Qa, oa = Σ A (a·c)² c, O = a·oa,
        // R1 = a·Σ A R² c.
        let sm = p.second_moment_m4;
        let qa = [sm[0] * ax + sm[1] * az, sm[1] * ax + sm[2] * az];
        let o = p.third_moment_m5;
        let (axx, axz, azz) = (ax * ax, ax * az, az * az);
        let oa = [
            o[0] * axx + o[1] * (2.0 * axz) + o[2] * azz,
            o[1] * axx + o[2] * (2.0 * axz) + o[3] * azz,
        ];
        let r0 = p.radius_moment_m4;
        let r1v = p.radius_first_moment_m5;
        let m1 = ax * m[0] + az * m[1];
        let q = ax * qa[0] + az * qa[1];
        let o3 = ax * oa[0] + az * oa[1];
        let r1 = ax * r1v[0] + az * r1v[1];
        let l2 = lam * lam;
        let il = 1.0 / lam;
        let il2 = il * il;
        let lr = lam * r0 + 2.0 * r1;
        // S_j = ∫ s^j dA and P_j = λ1^j S_j = ∫ t^j dA.
        let s1 = lam * m0 + 2.0 * m1;
        let s2 = l2 * m0 + 4.0 * (lam * m1 + q) + k * r0;
        let s3 = lam * (l2 * m0 + 6.0 * lam * m1 + 12.0 * q) + 8.0 * o3 + 3.0 * k * lr;
        let (p1, p2, p3) = (lam * s1, l2 * s2, l2 * lam * s3);
        let (n1, n2, n3) = (il * v1, il2 * v2, il2 * il * v3);
        // X_j and the constant terms −2A, 6A, −20A (A = Σ A of the same sums, so that U_n
        // vanishes at rest to the rounding of the sums themselves).
        let (x1, x2) = (p1 + n1, p2 + n2);
        let u1 = x1 - 2.0 * m0;
        let u2 = x2 - 4.0 * x1 + 6.0 * m0;
        let u3 = p3 + n3 - 6.0 * x2 + 15.0 * x1 - 20.0 * m0;
        let value = c[0] * u1 + c[1] * u2 + c[2] * u3;
        // The Laurent combinations of (∂X1, ∂X2, ∂X3) weighted by c: Σ_n c_n ∂U_n.
        let combine = |x1: f64, x2: f64, x3: f64| {
            c[0] * x1 + c[1] * (x2 - 4.0 * x1) + c[2] * (x3 - 6.0 * x2 + 15.0 * x1)
        };
        // ∂S_j/∂λ1 = j S_(j−1), so ∂X_j/∂λ1 = j [(P_j − N_j)/λ1 + λ1 P_(j−1)] + λ1^(−j) Σ ∂_u K_j
        // (P_0 = A; Σ ∂_u K_j = −V2, −2V3, −3W).
        let gl = combine(
            il * (p1 - n1) + lam * (m0 - n2),
            2.0 * (il * (p2 - n2) + lam * (p1 - n3)),
            3.0 * (il * (p3 - n3) + lam * p2 - il2 * il * w),
        );
        // ∇_a S_j = 2j F_(j−1), F_j = ∫ s^j P dA: F0 = m, F1 = λ1 m + 2Qa + (r0/2) a,
        // F2 = λ1² m + 4λ1 Qa + 4 oa + k Σ A R² c + (λ1 r0 + 2R1) a; so
        // ∇_a X_j = 2j [λ1^j F_(j−1) + λ1^(−j) (a G_j/j − V_j)] with G_j = Σ ∂_k K_j and
        // V_j = Σ (K2, K3, A u/D⁵) c (Σ ∂_u K_j c = −j V_j).
        let l3 = l2 * lam;
        let il3 = il2 * il;
        let grad_a = |i: usize, ai: f64, vx: [f64; 3]| {
            let f1 = lam * m[i] + 2.0 * qa[i] + 0.5 * r0 * ai;
            let f2 = lam * (lam * m[i] + 4.0 * qa[i]) + 4.0 * oa[i] + k * r1v[i] + lr * ai;
            combine(
                2.0 * (lam * m[i] + il * (ai * g1 - vx[0])),
                4.0 * (l2 * f1 + il2 * (0.5 * ai * g2 - vx[1])),
                6.0 * (l3 * f2 + il3 * (ai * g3 * (1.0 / 3.0) - vx[2])),
            )
        };
        let gx = grad_a(0, ax, [v2x, v3x, wx]);
        let gz = grad_a(1, az, [v2z, v3z, wz]);
        (value, [gl, gx, gz])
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
        let decomposed = if order == 1 {
            // The four-lane kernels on blocks whose nodes all take the s-series: per m,
            // Σ w (ψ, ψ′X, ψ′Z), and Σ w ψ′ε = bx Σ w ψ′X + bz Σ w ψ′Z.
            let mut sums = PsiSums::default();
            let decomposed = self.decomposition.visit_groups(y, |groups, terms| {
                psi_sums_first_block(groups, terms, bx, bz, &mut sums, |node| {
                    psi_sums(node, bx, bz, il, order, &mut out)
                })
            });
            for (t, [s0, sx, sz]) in out.iter_mut().zip(sums.finish()) {
                t.value += s0;
                t.grad[0] -= (bx * sx + bz * sz) * il;
                t.grad[1] += 2.0 * sx * il;
                t.grad[2] += 2.0 * sz * il;
            }
            decomposed
        } else {
            self.decomposition
                .visit(y, |nodes| psi_sums(nodes, bx, bz, il, order, &mut out))
        };
        if !decomposed {
            self.fallback
                .visit(y, |nodes| psi_sums(nodes, bx, bz, il, order, &mut out));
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

#[cfg(test)]
mod tests {
    use super::super::{triad, Section, SectionKind};
    use nalgebra::SVector;
    use num_dual::{gradient, DualSVec64};
    use std::f64::consts::PI;

    /// First-order duals take the arc sums of the chord rule from the four-lane ψ kernels
    /// (lifted once); the definition carries the dual through every node and disc. Their values
    /// and gradients in y agree to 1e-12 relative on the paper's module 1 (chambers protruding)
    /// and on a section whose holes overlap and cut the passage, at the straight pose, κ → 0,
    /// and bends up to 90 % of the fold limit (the fallback rule included) in 24 directions.
    #[test]
    fn lane_kernel_chord_powers_equal_the_direct_dual_form() {
        let mut holes = triad(0.006, 0.004, 0.3);
        holes.push(super::super::Disc {
            centre_m: [0.003, 0.002],
            radius_m: 0.003,
        });
        let sections = [
            Section::new(
                0.0141,
                0.0025,
                triad(0.0122, 0.0092, 0.0),
                SectionKind::Chord,
            )
            .unwrap(),
            Section::new(0.0100, 0.0030, holes, SectionKind::Chord).unwrap(),
        ];
        let mut lanes_used = 0;
        let mut fallback_used = 0;
        for s in &sections {
            let ro = s.outer_radius_m();
            for fold in [0.0, 1e-9, 0.1, 0.3, 0.5, 0.7, 0.8, 0.9] {
                for d in 0..24 {
                    let dir = d as f64 * PI / 12.0 + 0.1;
                    for l1 in [0.8, 1.05, 1.3] {
                        let k = fold * 0.5 * l1 / ro;
                        let y = [l1, k * dir.cos(), k * dir.sin()];
                        if s.chord_node_count(y).is_some() {
                            lanes_used += 1;
                        } else {
                            fallback_used += 1;
                        }
                        for m in 0..3 {
                            let lifted = |v: SVector<DualSVec64<3>, 3>| {
                                s.chord_powers(v[0], [v[1], v[2]]).inverse[m]
                            };
                            let direct = |v: SVector<DualSVec64<3>, 3>| {
                                s.chord_powers_direct(v[0], [v[1], v[2]]).inverse[m]
                            };
                            let (v1, g1) = gradient(lifted, &SVector::from(y));
                            let (v2, g2) = gradient(direct, &SVector::from(y));
                            assert!(
                                (v1 - v2).abs() <= 1e-12 * v2.abs(),
                                "K{}: {v1} vs {v2} at {y:?}",
                                m + 1
                            );
                            assert!(
                                (g1 - g2).norm() <= 1e-12 * g2.norm().max(v2.abs() * ro),
                                "K{}: {g1} vs {g2} at {y:?}",
                                m + 1
                            );
                        }
                    }
                }
            }
        }
        assert!(
            lanes_used > 0 && fallback_used > 0,
            "{lanes_used} {fallback_used}"
        );
    }
}
