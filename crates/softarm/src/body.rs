//! Strain energy of the silicone body from Rivlin's flexure map (MODEL.md §3; errata E4–E9, E13).
//!
//! A section point P = (X, 0, Z) has Rivlin abscissa `x = −P·d` (away from the centre of
//! curvature) and `η = κ x = a·P` with `a = (−Θx/l, Θz/l)` \[1/m\]. With `λ1 = l/l_i`, plane strain:
//! `I1 − 3 = λ1² − 2 + 2 λ1 η + 1/(λ1 (λ1 + 2η))`, valid while `λ1 + 2η > 0` on the section, and
//! `W_S = (E/6) l_i ∫_Ω (I1 − 3) dA`.
//!
//! A disc of radius R whose centre has `η0 = κ x0` integrates in closed form (cancellation-free):
//! `J(η0, R) = π R² [λ1² − 2 + 2 λ1 η0 + 2 / (λ1² (1 + β + √((1 + β)² − g²)))]`,
//! `β = 2η0/λ1`, `g² = 4κ²R²/λ1²`. Only `κ² = θ²/l²` appears, so J is regular at θ = 0.

use crate::error::DomainError;
use crate::math::{atanh_c, atanh_c_rest, c, Scalar, Vec3};
use crate::robot::BodyEnergyForm;
use crate::section::{Section, Taylor3};
/// Body of one module as the energy needs it.
#[derive(Debug, Clone, Copy)]
pub struct Body<'a> {
    /// Cross-section (geometry, resolved integration mode, quadrature).
    pub section: &'a Section,
    /// `l_i` \[m\].
    pub initial_length_m: f64,
    /// `E` \[Pa\].
    pub youngs_modulus_pa: f64,
    /// Exact Rivlin integral or the paper's binomial form.
    pub form: BodyEnergyForm,
}

impl Body<'_> {
    /// Checks `λ1 + 2η > 0` on the whole section (`κ r_So < λ1/2`, MODEL.md §7).
    pub fn check(&self, q: &Vec3<f64>) -> Result<(), DomainError> {
        let l = q[2];
        if !(l > 0.0) || !l.is_finite() {
            return Err(DomainError::new(
                "module length l [m]",
                l,
                "must be positive",
            ));
        }
        let lambda1 = l / self.initial_length_m;
        let kr = q[0].hypot(q[1]) / l * self.section.outer_radius_m();
        if !(kr < 0.5 * lambda1) {
            return Err(DomainError::new(
                "κ·r_So",
                kr,
                format!("must stay below λ1/2 = {:.6}: beyond it the flexure map folds the section (λ1 + 2η ≤ 0 at the outer surface)", 0.5 * lambda1),
            ));
        }
        Ok(())
    }

    /// The conditions of [`check`](Self::check) as a predicate for hot paths that build the error
    /// only on failure, `κ r_So < λ1/2` as `θ² r_So² < (l²/(2 l_i))²` with a 1e-12 margin:
    /// inside the margin it answers `false` and the caller's full check decides.
    #[inline]
    pub fn in_domain(&self, q: &Vec3<f64>) -> bool {
        let l = q[2];
        let fold = 0.5 * l * l / self.initial_length_m;
        l > 0.0
            && (q[0] * q[0] + q[1] * q[1]) * self.section.outer_radius_m().powi(2)
                < fold * fold * (1.0 - 1e-12)
    }

    /// `W_S` \[J\] at q = (Θx, Θz, l); unchecked (call [`check`](Self::check) on the value first).
    pub fn energy<S: Scalar>(&self, q: &Vec3<S>) -> S {
        let prefactor = c::<S>(self.youngs_modulus_pa / 6.0 * self.initial_length_m);
        match self.form {
            BodyEnergyForm::Exact => self.section_integral(q) * prefactor,
            BodyEnergyForm::Paper => self.paper_energy(q),
        }
    }

    /// The flexure coordinates `y = (λ1, a_X, a_Z) = (l/l_i, −Θx/l, Θz/l)` of q: the module's
    /// axial stretch and the gradient `a` of `η = a·P` over the section \[1/m\] (`|a| = κ`).
    pub fn flexure_coordinates<S: Scalar>(&self, q: &Vec3<S>) -> (S, [S; 2]) {
        let l = q[2];
        let inv_l = l.recip();
        (
            l / c::<S>(self.initial_length_m),
            [-(q[0] * inv_l), q[1] * inv_l],
        )
    }

    /// `∫_Ω (I1 − 3) dA` \[m²\] by the section's resolved mode — the definition of the exact body
    /// energy (`W_S = (E/6) l_i` times this).
    ///
    /// Σ over the section of `λ1² − 2 + 2λ1η + 1/(λ1(λ1 + 2η))` =
    /// `(λ1² − 2) A + 2 λ1 a·m1 + K/λ1`, `K = ∫ dA/(λ1 + 2η)` by the closed form of the discs or the
    /// chord (boundary) rule ([`Section::inverse_integral`], which expands K in f64 and lifts it
    /// once for first- and second-order scalars).
    pub fn section_integral<S: Scalar>(&self, q: &Vec3<S>) -> S {
        let sec = self.section;
        let (lambda1, a) = self.flexure_coordinates(q);
        let m = sec.first_moment_m3();
        (lambda1 * lambda1 - c::<S>(2.0)) * c::<S>(sec.area_m2())
            + c::<S>(2.0) * lambda1 * (a[0] * c::<S>(m[0]) + a[1] * c::<S>(m[1]))
            + sec.inverse_integral(lambda1, a) / lambda1
    }

    /// `W_S` \[J\] (exact form) and its gradient in q = (Θx, Θz, l) \[J/rad, J/rad, J/m\], f64: the
    /// first-order part of [`energy_taylor_q`](Self::energy_taylor_q), the hot path of inverse
    /// statics.
    #[inline]
    pub fn energy_gradient_q(&self, q: [f64; 3]) -> (f64, [f64; 3]) {
        let t = self.energy_taylor_q(q, 1);
        (t.value, t.grad)
    }

    /// `W_S` (exact form) as a [`Taylor3`] in q = (Θx, Θz, l), f64: value, gradient and (for
    /// `order` 2) Hessian — the closed-form derivatives of [`section_integral`](Self::section_integral),
    /// which is the definition (tests compare the two by AD). With
    /// `I(y) = (λ1² − 2)A + 2λ1 a·m + K/λ1` in `y = (λ1, a_X, a_Z) = (l/l_i, −Θx/l, Θz/l)`:
    /// `I_λ = 2λ1 A + 2a·m + K_λ/λ1 − K/λ1²`, `I_a = 2λ1 m + K_a/λ1`;
    /// `I_λλ = 2A + K_λλ/λ1 − 2K_λ/λ1² + 2K/λ1³`, `I_λa = 2m + K_λa/λ1 − K_a/λ1²`,
    /// `I_aa = K_aa/λ1`; chained through `J = ∂y/∂q` (sparse): `g_Θx = −I_aX/l`, `g_Θz = I_aZ/l`,
    /// `g_l = I_λ/l_i − (a·I_a)/l`, `H_q = Jᵀ H_y J + Σ_k I_y,k ∇²y_k`.
    #[inline(always)]
    pub fn energy_taylor_q(&self, q: [f64; 3], order: usize) -> Taylor3 {
        let sec = self.section;
        let (tx, tz, l) = (q[0], q[1], q[2]);
        let li = self.initial_length_m;
        // 1/l_i does not depend on q: off the critical path.
        let (il, ili) = (1.0 / l, 1.0 / li);
        let y = [l * ili, -tx * il, tz * il];
        let k = if order >= 2 {
            sec.inverse_hessian(y)
        } else {
            let (value, grad) = sec.inverse_gradient(y);
            Taylor3::first_order(value, grad)
        };
        let (lam, area, m) = (y[0], sec.area_m2(), sec.first_moment_m3());
        let ilam = li * il;
        let am = y[1] * m[0] + y[2] * m[1];
        let k_lam = k.value * ilam;
        let value = (lam * lam - 2.0) * area + 2.0 * lam * am + k_lam;
        let i_lam = 2.0 * lam * area + 2.0 * am + (k.grad[0] - k_lam) * ilam;
        let i_ax = 2.0 * lam * m[0] + k.grad[1] * ilam;
        let i_az = 2.0 * lam * m[1] + k.grad[2] * ilam;
        let pf = self.youngs_modulus_pa / 6.0 * li;
        let pf_l = pf * il;
        let grad = [
            -pf_l * i_ax,
            pf_l * i_az,
            pf * i_lam * ili - pf_l * (y[1] * i_ax + y[2] * i_az),
        ];
        let mut hess = [0.0; 6];
        if order >= 2 {
            let (kg, kh) = (k.grad, k.hess);
            let il2 = ilam * ilam;
            let hy = [
                2.0 * area + kh[0] * ilam - 2.0 * kg[0] * il2 + 2.0 * k.value * il2 * ilam,
                2.0 * m[0] + kh[1] * ilam - kg[1] * il2,
                2.0 * m[1] + kh[2] * ilam - kg[2] * il2,
                kh[3] * ilam,
                kh[4] * ilam,
                kh[5] * ilam,
            ];
            let hy_at = |i: usize, j: usize| {
                let (i, j) = if i <= j { (i, j) } else { (j, i) };
                hy[[[0, 1, 2], [1, 3, 4], [2, 4, 5]][i][j]]
            };
            let gy = [i_lam, i_ax, i_az];
            // J = ∂y/∂q (rows y, columns q).
            let j = [
                [0.0, 0.0, ili],
                [-il, 0.0, tx * il * il],
                [0.0, il, -tz * il * il],
            ];
            // ∇²y1: (Θx,l) = 1/l², (l,l) = −2Θx/l³; ∇²y2: (Θz,l) = −1/l², (l,l) = 2Θz/l³.
            let ql2 = il * il;
            let curv = |a: usize, b: usize| -> f64 {
                match (a, b) {
                    (0, 2) => gy[1] * ql2,
                    (1, 2) => -gy[2] * ql2,
                    (2, 2) => (-2.0 * tx * gy[1] + 2.0 * tz * gy[2]) * ql2 * il,
                    _ => 0.0,
                }
            };
            let mut idx = 0;
            for a in 0..3 {
                for b in a..3 {
                    let mut v = curv(a, b);
                    for r in 0..3 {
                        for s in 0..3 {
                            v += j[r][a] * hy_at(r, s) * j[s][b];
                        }
                    }
                    hess[idx] = pf * v;
                    idx += 1;
                }
            }
        }
        Taylor3 {
            value: pf * value,
            grad,
            hess,
            order: order.min(2),
        }
    }

    /// The paper's binomial form (Eq. 26 with errata E6–E8), for a hollow cylinder `r_Si..r_So`
    /// without chamber holes and with `I1` instead of `I1 − 3` (as printed):
    /// `W = l_i (w(r_So) − w(r_Si))`,
    /// `w(r) = (E/6)[(12 r_b² r + 80 r³(1 + λ1²) − 3 r_b³ λ1 A2 + 3 r_b³ λ1 A1)/(24 r) + r_b r (A2 − A1)/λ1]`.
    /// Rewritten with `ε = 2 r κ/λ1`, `A2 − A1 = 2 atanh ε`, as the entire function
    /// `w(r) = (E/6) r² [ (80(1 + λ1²) − 16/λ1²)/24 + 4 T(ε²)/λ1² − 8 r² κ² T₂(ε²)/λ1⁴ ]`
    /// (`T = atanh(ε)/ε`, `T₂ = (T − 1 − ε²/3)/ε⁴`), which equals the printed form for κ > 0 and is
    /// its limit at κ = 0, where the printed form is 0·∞.
    pub fn paper_energy<S: Scalar>(&self, q: &Vec3<S>) -> S {
        let (lambda1, a) = self.flexure_coordinates(q);
        let kappa_sq = a[0] * a[0] + a[1] * a[1];
        let l2 = lambda1 * lambda1;
        let w = |r: f64| -> S {
            if r == 0.0 {
                return S::zero();
            }
            let e2 = c::<S>(4.0 * r * r) * kappa_sq / l2;
            let bracket = (c::<S>(80.0) * (S::one() + l2) - c::<S>(16.0) / l2) / c::<S>(24.0)
                + c::<S>(4.0) * atanh_c(e2) / l2
                - c::<S>(8.0 * r * r) * kappa_sq * atanh_c_rest(e2) / (l2 * l2);
            bracket * c::<S>(r * r)
        };
        (w(self.section.outer_radius_m()) - w(self.section.passage_radius_m()))
            * c::<S>(self.youngs_modulus_pa / 6.0 * self.initial_length_m)
    }
}

/// The paper's printed Eq. 26 (with errata E6–E8) evaluated literally, for κ > 0 — used to test
/// [`Body::paper_energy`] and in the docs' comparison. `w_S(r)` \[J/m\] per unit initial length.
pub fn paper_printed_w(youngs_modulus_pa: f64, lambda1: f64, kappa_per_m: f64, r: f64) -> f64 {
    let rb = 1.0 / kappa_per_m;
    let a1 = (rb * lambda1 / 2.0 - r).ln();
    let a2 = (rb * lambda1 / 2.0 + r).ln();
    youngs_modulus_pa / 6.0
        * ((12.0 * rb * rb * r + 80.0 * r.powi(3) * (1.0 + lambda1 * lambda1)
            - 3.0 * rb.powi(3) * lambda1 * a2
            + 3.0 * rb.powi(3) * lambda1 * a1)
            / (24.0 * r)
            + rb * r * (a2 - a1) / lambda1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::gauss_legendre;
    use crate::section::{Disc, SectionKind};
    use nalgebra::SVector;
    use num_dual::{gradient, hessian, Dual2SVec64, DualSVec64};
    use proptest::prelude::*;
    use std::f64::consts::PI;

    /// `J(η0, R) / (π R²)`: the disc integral of `I1 − 3` per unit area (module docs), written
    /// independently of the section's closed form: the oracle of the polar-quadrature tests.
    fn disc_integral_per_area<S: Scalar>(lambda1: S, kappa_sq: S, eta0: S, radius_m: f64) -> S {
        let two = c::<S>(2.0);
        let beta1 = S::one() + two * eta0 / lambda1;
        let g2 = c::<S>(4.0 * radius_m * radius_m) * kappa_sq / (lambda1 * lambda1);
        lambda1 * lambda1 - two
            + two * lambda1 * eta0
            + two / (lambda1 * lambda1 * (beta1 + (beta1 * beta1 - g2).sqrt()))
    }

    fn triad(rc: f64, r: f64, first: f64) -> Vec<Disc> {
        (0..3)
            .map(|j| {
                let psi = first + 2.0 * PI * [0.0, 1.0, -1.0][j] / 3.0;
                Disc {
                    centre_m: [rc * psi.cos(), -rc * psi.sin()],
                    radius_m: r,
                }
            })
            .collect()
    }

    fn sections(ro: f64, ri: f64, holes: Vec<Disc>) -> (Section, Section) {
        let closed = Section::new(ro, ri, holes.clone(), SectionKind::Closed).unwrap();
        let chord = Section::new(ro, ri, holes, SectionKind::Chord).unwrap();
        (closed, chord)
    }

    fn body(section: &Section) -> Body<'_> {
        Body {
            section,
            initial_length_m: 0.02,
            youngs_modulus_pa: 17324.0,
            form: BodyEnergyForm::Exact,
        }
    }

    fn q_of(theta: f64, phi: f64, l: f64) -> Vec3<f64> {
        Vec3::new(theta * phi.cos(), theta * phi.sin(), l)
    }

    /// 2-D polar Gauss quadrature of `I1 − 3` over a full disc: an independent check of J.
    fn disc_by_polar_quadrature(lambda1: f64, a: [f64; 2], centre: [f64; 2], r: f64) -> f64 {
        let (radial, angular) = (gauss_legendre(40), gauss_legendre(80));
        let mut total = 0.0;
        for &(u, wu) in &radial {
            let rho = 0.5 * r * (u + 1.0);
            for &(v, wv) in &angular {
                let t = PI * (v + 1.0);
                let (x, z) = (centre[0] + rho * t.cos(), centre[1] + rho * t.sin());
                let eta = a[0] * x + a[1] * z;
                let f = lambda1 * lambda1 - 2.0
                    + 2.0 * lambda1 * eta
                    + 1.0 / (lambda1 * (lambda1 + 2.0 * eta));
                total += 0.5 * r * wu * PI * wv * rho * f;
            }
        }
        total
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        /// J(η0, R) against 2-D quadrature, including the straight pose and κ → 0.
        #[test]
        fn disc_closed_form_matches_polar_quadrature(
            lambda1 in 0.7..1.6f64, k_frac in prop_oneof![Just(0.0), 0.0..1e-6, 0.0..0.45],
            dir in -PI..PI, cx in -0.01..0.01f64, cz in -0.01..0.01f64, r in 0.001..0.005f64,
        ) {
            // κ chosen so that λ1 + 2η > 0 on the disc: κ (|c| + r) < λ1/2 · 0.9·2 ...
            let reach = cx.hypot(cz) + r;
            let kappa = k_frac * lambda1 / reach;
            let a = [kappa * dir.cos(), kappa * dir.sin()];
            let eta0 = a[0] * cx + a[1] * cz;
            let got = disc_integral_per_area(lambda1, kappa * kappa, eta0, r) * PI * r * r;
            let want = disc_by_polar_quadrature(lambda1, a, [cx, cz], r);
            prop_assert!((got - want).abs() <= 1e-12 * want.abs().max(PI * r * r * 1e-3), "{} vs {}", got, want);
        }

        /// Closed section == chord section whenever both apply, up to 80 % of the fold limit
        /// `κ r_So = λ1/2` (closer to it the pole of 1/(λ1 + 2η) nears the section and the chord
        /// quadrature loses digits: ~1e-10 at 97 %, see `chord_accuracy_near_the_fold_limit`).
        #[test]
        fn closed_and_chord_sections_agree(
            fold in prop_oneof![Just(0.0), 0.0..1e-6, 0.0..0.8], phi in -PI..PI,
            lambda1 in 0.8..1.5f64, rc in 0.006..0.009f64, first in -PI..PI,
        ) {
            let (closed, chord) = sections(0.0141, 0.0025, triad(rc, 0.003, first));
            let l = 0.02 * lambda1;
            let theta = fold * 0.5 * lambda1 / 0.0141 * l;
            let q = q_of(theta, phi, l);
            let (bc, bh) = (body(&closed), body(&chord));
            prop_assert!(bc.check(&q).is_ok());
            let (wc, wh) = (bc.energy(&q), bh.energy(&q));
            // Near rest both forms carry the rounding of λ1² − 2 + 1/λ1²: floor the scale at 1 % of
            // the natural energy unit (E/6)·l_i·A.
            let natural = 17324.0 / 6.0 * 0.02 * closed.area_m2();
            prop_assert!((wc - wh).abs() <= 1e-12 * wc.abs().max(1e-2 * natural), "closed {} chord {}", wc, wh);
        }
    }

    #[test]
    fn chord_accuracy_near_the_fold_limit() {
        let (closed, chord) = sections(0.0141, 0.0025, triad(0.006, 0.003, 0.0));
        for (fold, tol) in [(0.9, 1e-11), (0.97, 1e-9)] {
            let q = q_of(fold * 0.5 / 0.0141 * 0.02, 0.0, 0.02);
            let (wc, wh) = (body(&closed).energy(&q), body(&chord).energy(&q));
            assert!(
                (wc - wh).abs() <= tol * wc,
                "fold {fold}: rel {:e}",
                (wc - wh).abs() / wc
            );
        }
    }

    #[test]
    fn closed_and_chord_agree_to_rounding_on_the_reference_geometry() {
        // Arm G of vectors/public.json, module 2 (rSi = 3 mm, rC = 9 mm, holes 3.5 mm).
        let (closed, chord) = sections(0.0148, 0.003, triad(0.009, 0.0035, 0.0));
        for (theta, phi, lambda1) in [
            (0.0, 0.0, 1.0),
            (0.0, 0.0, 1.1),
            (0.3, 0.7, 1.05),
            (0.6, -2.5, 1.2),
        ] {
            let q = q_of(theta, phi, 0.02 * lambda1);
            let (wc, wh) = (body(&closed).energy(&q), body(&chord).energy(&q));
            let natural = 17324.0 / 6.0 * 0.02 * closed.area_m2();
            assert!(
                (wc - wh).abs() <= 1e-14 * wc.abs().max(natural),
                "θ = {theta}: {wc} vs {wh}"
            );
        }
    }

    /// Chord section with protruding holes against an independent 2-D quadrature:
    /// W = ∫(outer disc) − ∫(passage) − Σ ∫(hole ∩ outer), the last by polar quadrature about each
    /// hole centre, radially clipped at the outer circle.
    #[test]
    fn chord_section_with_protruding_holes_matches_clipped_polar_quadrature() {
        let (ro, ri) = (0.0141, 0.0025);
        let holes = triad(0.0122, 0.0092, 0.0); // Table 1 module 1: holes protrude (E13)
        let chord = Section::new(ro, ri, holes.clone(), SectionKind::Chord).unwrap();
        for (theta, phi, lambda1) in [
            (0.0, 0.0, 1.0),
            (0.0, 0.0, 1.2),
            (0.25, -0.6, 1.12),
            (0.6, 2.0, 1.1),
        ] {
            let q = q_of(theta, phi, 0.02 * lambda1);
            let a = [-q[0] / q[2], q[1] / q[2]];
            let kappa_sq = a[0] * a[0] + a[1] * a[1];
            let f = |x: f64, z: f64| {
                let eta = a[0] * x + a[1] * z;
                lambda1 * lambda1 - 2.0
                    + 2.0 * lambda1 * eta
                    + 1.0 / (lambda1 * (lambda1 + 2.0 * eta))
            };
            let mut want = disc_integral_per_area(lambda1, kappa_sq, 0.0, ro) * PI * ro * ro
                - disc_integral_per_area(lambda1, kappa_sq, 0.0, ri) * PI * ri * ri;
            for h in &holes {
                let (cx, cz, r) = (h.centre_m[0], h.centre_m[1], h.radius_m);
                // Ray from the hole centre at angle t leaves the outer circle at s(t).
                let d = cx.hypot(cz);
                let t0 = cz.atan2(cx); // direction to the outside
                let half = ((ro * ro - d * d - r * r) / (2.0 * d * r))
                    .clamp(-1.0, 1.0)
                    .acos();
                // Angles within `half` of t0 are clipped; split there.
                let pieces = [
                    (t0 - half, t0 + half, true),
                    (t0 + half, t0 + 2.0 * PI - half, false),
                ];
                let (ang, rad) = (gauss_legendre(60), gauss_legendre(40));
                for (lo, hi, clipped) in pieces {
                    for &(v, wv) in &ang {
                        let t = 0.5 * (lo + hi) + 0.5 * (hi - lo) * v;
                        let (ux, uz) = (t.cos(), t.sin());
                        let b = cx * ux + cz * uz;
                        let smax = if clipped {
                            -b + (b * b - d * d + ro * ro).sqrt()
                        } else {
                            r
                        };
                        let smax = smax.min(r);
                        for &(u, wu) in &rad {
                            let s = 0.5 * smax * (u + 1.0);
                            want -= 0.5
                                * (hi - lo)
                                * wv
                                * 0.5
                                * smax
                                * wu
                                * s
                                * f(cx + s * ux, cz + s * uz);
                        }
                    }
                }
            }
            let got = body(&chord).section_integral(&q);
            assert!(
                (got - want).abs() <= 1e-11 * want.abs().max(1e-7),
                "θ = {theta}: {got} vs {want}"
            );
        }
    }

    #[test]
    fn straight_pose_stiffness_is_four_thirds_e_i_and_e_a() {
        let (ro, ri, rc, r) = (0.0141, 0.0025, 0.008, 0.003);
        let (closed, chord) = sections(ro, ri, triad(rc, r, 0.3));
        let e = 17324.0;
        let li = 0.02;
        let area = PI * (ro * ro - ri * ri - 3.0 * r * r);
        // I about the bending axis (isotropic for the triad): Σ over discs of π r⁴/4 + π r² d², d² averaged = rc²/2.
        let inertia = PI / 4.0 * (ro.powi(4) - ri.powi(4))
            - 3.0 * (PI * r.powi(4) / 4.0 + PI * r * r * rc * rc / 2.0);
        for s in [&closed, &chord] {
            let b = body(s);
            let (_, g, h) = hessian(
                |q: SVector<Dual2SVec64<3>, 3>| b.energy(&q),
                &SVector::from([0.0, 0.0, li]),
            );
            assert!(g.norm() < 1e-13 * h.norm() * li, "rest is stress-free: {g}");
            let want_bend = 4.0 / 3.0 * e * inertia / li;
            assert!(
                (h[(0, 0)] - want_bend).abs() < 1e-12 * want_bend,
                "{} vs {want_bend}",
                h[(0, 0)]
            );
            assert!((h[(1, 1)] - want_bend).abs() < 1e-12 * want_bend);
            let want_axial = 4.0 / 3.0 * e * area / li;
            assert!(
                (h[(2, 2)] - want_axial).abs() < 1e-12 * want_axial,
                "{} vs {want_axial}",
                h[(2, 2)]
            );
            assert!(h[(0, 1)].abs() < 1e-9 * want_bend && h[(0, 2)].abs() < 1e-9 * want_bend);
        }
    }

    #[test]
    fn ad_derivatives_match_central_differences() {
        let (closed, chord) = sections(0.0141, 0.0025, triad(0.008, 0.003, 0.0));
        let protruding = Section::new(
            0.0141,
            0.0025,
            triad(0.0122, 0.0092, 0.0),
            SectionKind::Chord,
        )
        .unwrap();
        for s in [&closed, &chord, &protruding] {
            for form in [BodyEnergyForm::Exact, BodyEnergyForm::Paper] {
                let b = Body { form, ..body(s) };
                for q0 in [
                    q_of(0.0, 0.0, 0.02),
                    q_of(0.3, 0.8, 0.022),
                    q_of(0.5, -2.2, 0.019),
                ] {
                    let (_, g, h) = hessian(|q: SVector<Dual2SVec64<3>, 3>| b.energy(&q), &q0);
                    let (_, g1) = gradient(|q: SVector<DualSVec64<3>, 3>| b.energy(&q), &q0);
                    assert!(
                        (g - g1).norm() <= 1e-12 * g.norm().max(1e-12),
                        "{g} vs {g1}"
                    );
                    for i in 0..3 {
                        let step = if i == 2 { 1e-6 } else { 1e-5 };
                        let mut qp = q0;
                        qp[i] += step;
                        let mut qm = q0;
                        qm[i] -= step;
                        let fd = (b.energy(&qp) - b.energy(&qm)) / (2.0 * step);
                        let scale = g.norm().max(h.norm() * 1e-3);
                        assert!(
                            (fd - g[i]).abs() <= 1e-6 * scale,
                            "{form:?} q = {q0} ∂{i}: {fd} vs {}",
                            g[i]
                        );
                        let (_, gp) = gradient(|q: SVector<DualSVec64<3>, 3>| b.energy(&q), &qp);
                        let (_, gm) = gradient(|q: SVector<DualSVec64<3>, 3>| b.energy(&q), &qm);
                        let fdh = (gp - gm) / (2.0 * step);
                        assert!(
                            (fdh - h.column(i)).norm() <= 1e-6 * h.norm(),
                            "{form:?} Hessian column {i}"
                        );
                    }
                }
            }
        }
    }

    /// The f64 closed-form derivatives ([`Body::energy_taylor_q`], the hot paths) against AD of the
    /// definition ([`Body::section_integral`]): second-order duals (the same K expansion lifted,
    /// so the assembly and the chain through y(q) are checked exactly), and third-order duals
    /// along a direction, which carry the scalar through everything (K's formula for the closed
    /// section, the boundary rule node by node for the chord section).
    #[test]
    fn closed_form_derivatives_equal_ad_of_the_definition() {
        let (closed, chord) = sections(0.0141, 0.0025, triad(0.008, 0.003, 0.4));
        for s in [&closed, &chord] {
            let b = body(s);
            for q0 in [
                q_of(0.0, 0.0, 0.02),
                q_of(0.3, 0.8, 0.022),
                q_of(0.5, -2.2, 0.019),
            ] {
                let t = b.energy_taylor_q([q0[0], q0[1], q0[2]], 2);
                let (v, g, h) = hessian(|q: SVector<Dual2SVec64<3>, 3>| b.energy(&q), &q0);
                // At rest W_S = 0: floor the scale at the natural energy unit (E/6)·l_i·A.
                let scale = v.abs().max(17324.0 / 6.0 * 0.02 * s.area_m2());
                assert!((t.value - v).abs() <= 1e-14 * scale, "{} vs {v}", t.value);
                for i in 0..3 {
                    assert!(
                        (t.grad[i] - g[i]).abs() <= 1e-13 * g.norm().max(scale),
                        "∂{i}: {} vs {}",
                        t.grad[i],
                        g[i]
                    );
                    for j in 0..3 {
                        assert!(
                            (t.h(i, j) - h[(i, j)]).abs() <= 1e-12 * h.norm(),
                            "∂{i}∂{j}: {} vs {}",
                            t.h(i, j),
                            h[(i, j)]
                        );
                    }
                }
                let (v1, g1) = b.energy_gradient_q([q0[0], q0[1], q0[2]]);
                // The first-order path (one division per disc for K) equals the second-order one
                // to rounding.
                assert!((v1 - t.value).abs() <= 1e-14 * scale);
                for i in 0..3 {
                    assert!((g1[i] - t.grad[i]).abs() <= 1e-13 * g.norm().max(scale));
                }
                let dir = Vec3::new(0.3, -0.2, 0.004);
                let (f, d1, d2, _) = num_dual::third_derivative(
                    |x: num_dual::Dual3_64| {
                        let q = q0.map(num_dual::Dual3_64::from)
                            + dir.map(num_dual::Dual3_64::from) * x;
                        b.energy(&q)
                    },
                    0.0,
                );
                let (gv, vhv) = t.directional([dir[0], dir[1], dir[2]]);
                assert!((t.value - f).abs() <= 1e-12 * scale, "{} vs {f}", t.value);
                assert!(
                    (gv - d1).abs() <= 1e-12 * d1.abs().max(scale),
                    "{gv} vs {d1}"
                );
                assert!(
                    (vhv - d2).abs() <= 1e-11 * d2.abs().max(scale),
                    "{vhv} vs {d2}"
                );
            }
        }
    }

    #[test]
    fn paper_form_matches_the_printed_equation_and_overstates_bending_by_18_8_percent() {
        let (ro, ri) = (0.0141, 0.0025);
        let s = Section::new(ro, ri, vec![], SectionKind::Closed).unwrap();
        let b = Body {
            form: BodyEnergyForm::Paper,
            ..body(&s)
        };
        for (theta, lambda1) in [(0.05, 1.0), (0.4, 1.1), (0.5, 0.95)] {
            let l = 0.02 * lambda1;
            let kappa = theta / l;
            let printed = 0.02
                * (paper_printed_w(17324.0, lambda1, kappa, ro)
                    - paper_printed_w(17324.0, lambda1, kappa, ri));
            let got = b.energy(&q_of(theta, 0.3, l));
            assert!(
                (got - printed).abs() < 1e-7 * printed.abs(),
                "{got} vs {printed}"
            );
        }
        let exact = Body {
            form: BodyEnergyForm::Exact,
            ..b
        };
        let stiffness = |b: &Body| {
            let (_, _, h) = hessian(
                |q: SVector<Dual2SVec64<3>, 3>| b.energy(&q),
                &SVector::from([0.0, 0.0, 0.02]),
            );
            h[(0, 0)]
        };
        let ratio = stiffness(&b) / stiffness(&exact);
        assert!((ratio - 56.0 / (15.0 * PI)).abs() < 1e-12, "ratio {ratio}");
        assert!((ratio - 1.188).abs() < 5e-4);
    }

    #[test]
    fn folding_the_section_is_a_domain_error() {
        let s = Section::new(0.0141, 0.0025, vec![], SectionKind::Closed).unwrap();
        let b = body(&s);
        // κ r_So = λ1/2 exactly at θ = l/(2 r_So)
        let l = 0.02;
        let e = b
            .check(&q_of(l / (2.0 * 0.0141) * 1.0001, 0.0, l))
            .unwrap_err();
        assert!(e.quantity.contains("κ·r_So"), "{e}");
        assert!(b.check(&q_of(l / (2.0 * 0.0141) * 0.999, 0.0, l)).is_ok());
        assert!(b.check(&q_of(0.0, 0.0, -0.01)).is_err());
        assert!(b.check(&q_of(f64::NAN, 0.0, 0.02)).is_err());
        // The predicate agrees with the check outside its 1e-12 margin.
        for (theta, l) in [
            (l / (2.0 * 0.0141) * 1.0001, l),
            (l / (2.0 * 0.0141) * 0.999, l),
            (0.0, -0.01),
            (f64::NAN, 0.02),
            (0.3, 0.02),
        ] {
            let q = q_of(theta, 0.0, l);
            assert_eq!(b.in_domain(&q), b.check(&q).is_ok(), "θ = {theta}, l = {l}");
        }
    }
}
