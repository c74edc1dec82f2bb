//! Hyperelastic materials beyond neo-Hookean for the body and the chamber walls
//! (`docs/model-extensions.md`).
//!
//! Rivlin's flexure is a universal deformation of incompressible isotropic materials, so the
//! flexure map and the invariant `I1 − 3` of MODEL.md §3 stay; only the energy density changes.
//! **Yeoh**: `W = C1(I1 − 3) + C2(I1 − 3)² + C3(I1 − 3)³` with `C1 = E/6`, so E keeps its
//! meaning (the small-strain stiffness): the higher terms are of fourth and sixth order in the
//! strain and leave the stiffness at rest unchanged. The body energy is
//! `W_S = l_i [ (E/6) ∫u dA + C2 ∫u² dA + C3 ∫u³ dA ]`, `u = I1 − 3`, with the section integrals
//! of [`SectionPowers`](crate::section::SectionPowers). The chamber walls use the same density
//! ([`ChamberGeometry::with_material`](crate::chamber::ChamberGeometry::with_material)).
//! **Mooney–Rivlin**: `W = C10(I1 − 3) + C01(I2 − 3)` with `C10 = E/6 − C01`; the flexure is
//! plane strain, where `I2 = I1`, so the body is neo-Hookean and C01 acts in the chamber walls.

use crate::body::Body;
use crate::math::{c, Scalar, Vec3};

/// Strain-energy density of the silicone.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Material {
    /// `W = (E/6)(I1 − 3)` (the paper's model).
    #[default]
    NeoHookean,
    /// `W = (E/6)(I1 − 3) + C2(I1 − 3)² + C3(I1 − 3)³`.
    Yeoh {
        /// `C2` \[Pa\].
        c2_pa: f64,
        /// `C3` \[Pa\].
        c3_pa: f64,
    },
    /// `W = C10 (I1 − 3) + C01 (I2 − 3)` with `C10 + C01 = E/6` (E the small-strain modulus,
    /// `μ = 2(C10 + C01)`), so `C10 = E/6 − C01`. In the body's plane-strain flexure `I2 = I1`
    /// and the body is neo-Hookean; in the chamber walls `I2 ≠ I1` and C01 acts.
    MooneyRivlin {
        /// `C01` \[Pa\], `0 ≤ C01 ≤ E/6`.
        c01_pa: f64,
    },
}

/// A material parameter outside its valid range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("material.{field} = {value}: {reason}")]
pub struct MaterialError {
    /// The description's field name (e.g. `c2_kpa`).
    pub field: &'static str,
    /// Its value in the field's unit.
    pub value: f64,
    /// Why it is refused.
    pub reason: String,
}

impl Material {
    /// Checks the parameters (kPa in messages, as the description writes them): finite, and for
    /// Yeoh `dW/du = C1 + 2C2 u + 3C3 u² > 0` for every `u = I1 − 3 ≥ 0` (positive definite at
    /// rest, energy monotone in I1 over the whole reachable range): `C3 ≥ 0`, and `C2 ≥ 0` or
    /// (`C3 > 0` and `C2² < 3 C1 C3`); for Mooney–Rivlin `0 ≤ C01 ≤ E/6` (`C10, C01 ≥ 0`, the
    /// condition for `W ≥ 0` under every deformation; `C10 + C01 = E/6 > 0` by E's own check).
    ///
    /// # Errors
    /// [`MaterialError`] naming the field.
    pub fn validate(&self, youngs_modulus_pa: f64) -> Result<(), MaterialError> {
        let err = |field, value_pa: f64, reason: &str| MaterialError {
            field,
            value: value_pa / 1e3,
            reason: reason.into(),
        };
        let (c2_pa, c3_pa) = match *self {
            Material::NeoHookean => return Ok(()),
            Material::Yeoh { c2_pa, c3_pa } => (c2_pa, c3_pa),
            Material::MooneyRivlin { c01_pa } => {
                // W ≥ 0 for every deformation iff C10 ≥ 0 and C01 ≥ 0: under uniaxial stretch
                // I1 − 3 grows as λ², I2 − 3 as 2λ; under equibiaxial stretch I2 − 3 as λ⁴.
                let c1 = youngs_modulus_pa / 6.0;
                if !c01_pa.is_finite() {
                    return Err(err("c01_kpa", c01_pa, "must be finite"));
                }
                if c01_pa < 0.0 {
                    return Err(err(
                        "c01_kpa",
                        c01_pa,
                        "must be ≥ 0: with C01 < 0 the energy becomes negative under equibiaxial stretch",
                    ));
                }
                if c01_pa > c1 {
                    return Err(err(
                        "c01_kpa",
                        c01_pa,
                        &format!(
                            "must be ≤ E/6 = {:.6} kPa (C10 = E/6 − C01 ≥ 0): with C10 < 0 the energy becomes negative under uniaxial stretch",
                            c1 / 1e3
                        ),
                    ));
                }
                return Ok(());
            }
        };
        if !c2_pa.is_finite() {
            return Err(err("c2_kpa", c2_pa, "must be finite"));
        }
        if !c3_pa.is_finite() {
            return Err(err("c3_kpa", c3_pa, "must be finite"));
        }
        if c3_pa < 0.0 {
            return Err(err(
                "c3_kpa",
                c3_pa,
                "must be ≥ 0: with C3 < 0 the energy decreases in I1 at large strain",
            ));
        }
        let c1 = youngs_modulus_pa / 6.0;
        if c2_pa < 0.0 && !(c2_pa * c2_pa < 3.0 * c1 * c3_pa) {
            return Err(err(
                "c2_kpa",
                c2_pa,
                &format!(
                    "a negative C2 needs C2² < 3·C1·C3 (C1 = E/6 = {:.6} kPa, C3 = {:.6} kPa): otherwise dW/dI1 = C1 + 2C2(I1−3) + 3C3(I1−3)² vanishes at a reachable strain",
                    c1 / 1e3,
                    c3_pa / 1e3
                ),
            ));
        }
        Ok(())
    }

    /// `W_S` \[J\] of `body` at q = (Θx, Θz, l) with this material (unchecked: call
    /// [`Body::check`] first). Neo-Hookean is [`Body::energy`] itself, and so are Yeoh with
    /// `C2 = C3 = 0` and every Mooney–Rivlin body: Rivlin's flexure is plane strain (principal
    /// stretches `s, 1/s, 1`), where `I2 = s⁻² + s² + 1 = I1`, so
    /// `C10(I1 − 3) + C01(I2 − 3) = (C10 + C01)(I1 − 3) = (E/6)(I1 − 3)`.
    pub fn body_energy<S: Scalar>(&self, body: &Body, q: &Vec3<S>) -> S {
        match *self {
            Material::Yeoh { c2_pa, c3_pa } if c2_pa != 0.0 || c3_pa != 0.0 => {
                // One pass over the section for all three powers (its first power is the
                // neo-Hookean integral, equal to Body::section_integral to rounding).
                let [u1, u2, u3] = yeoh_higher_integrals(body, q);
                (u1 * c::<S>(body.youngs_modulus_pa / 6.0)
                    + u2 * c::<S>(c2_pa)
                    + u3 * c::<S>(c3_pa))
                    * c::<S>(body.initial_length_m)
            }
            _ => body.energy(q),
        }
    }
}

impl Material {
    /// `W_S` \[J\] and its gradient in q = (Θx, Θz, l) \[J/rad, J/rad, J/m\] in closed form (f64),
    /// the first-order hot path: neo-Hookean (and Yeoh with `C2 = C3 = 0`) is
    /// [`Body::energy_gradient_q`]; a Yeoh body on a closed section is
    /// `l_i (C1 U1 + C2 U2 + C3 U3)` by
    /// [`Section::closed_invariant_gradient`](crate::section::Section::closed_invariant_gradient),
    /// chained through `y = (l/l_i, −Θx/l, Θz/l)`: `g_Θx = −W_aX/l`, `g_Θz = W_aZ/l`,
    /// `g_l = W_λ/l_i − (a·W_a)/l`. `None` for a Yeoh body on a chord section (its gradient is
    /// formed by first-order dual numbers through [`body_energy`](Self::body_energy)).
    /// Unchecked, like `body_energy`.
    pub fn body_energy_gradient_q(&self, body: &Body, q: [f64; 3]) -> Option<(f64, [f64; 3])> {
        let (c2_pa, c3_pa) = match *self {
            Material::Yeoh { c2_pa, c3_pa } if c2_pa != 0.0 || c3_pa != 0.0 => (c2_pa, c3_pa),
            _ => return Some(body.energy_gradient_q(q)),
        };
        if body.section.kind() != crate::section::SectionKind::Closed {
            return None;
        }
        let li = body.initial_length_m;
        // 1/l_i does not depend on q: off the critical path.
        let (il, ili) = (1.0 / q[2], 1.0 / li);
        let y = [q[2] * ili, -q[0] * il, q[1] * il];
        let coefficients = [body.youngs_modulus_pa / 6.0 * li, c2_pa * li, c3_pa * li];
        let (value, gy) = body.section.closed_invariant_gradient(y, coefficients);
        let grad = [
            -gy[1] * il,
            gy[2] * il,
            gy[0] * ili - (y[1] * gy[1] + y[2] * gy[2]) * il,
        ];
        Some((value, grad))
    }
}

/// `∫_Ω (I1 − 3)^n dA`, n = 1, 2, 3 \[m²\], at q = (Θx, Θz, l) by the section's mode.
pub fn yeoh_higher_integrals<S: Scalar>(body: &Body, q: &Vec3<S>) -> [S; 3] {
    let (lambda1, a) = body.flexure_coordinates(q);
    body.section.powers(lambda1, a).invariant_powers(lambda1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::gauss_legendre;
    use crate::robot::BodyEnergyForm;
    use crate::section::{Disc, Section, SectionKind};
    use nalgebra::SVector;
    use num_dual::{gradient, hessian, Dual2SVec64, DualSVec64};
    use std::f64::consts::PI;

    const E: f64 = 17324.0;

    use crate::section::triad;

    fn section(kind: SectionKind, holes: Vec<Disc>) -> Section {
        Section::new(0.0141, 0.0025, holes, kind).unwrap()
    }

    fn body(section: &Section) -> Body<'_> {
        Body {
            section,
            initial_length_m: 0.02,
            youngs_modulus_pa: E,
            form: BodyEnergyForm::Exact,
        }
    }

    fn q_of(theta: f64, phi: f64, l: f64) -> Vec3<f64> {
        Vec3::new(theta * phi.cos(), theta * phi.sin(), l)
    }

    /// `∫ (I1 − 3)^n dA` over a full disc by 2-D polar Gauss quadrature (independent of the
    /// closed forms and of the boundary rule).
    fn disc_by_polar_quadrature(lambda1: f64, a: [f64; 2], centre: [f64; 2], r: f64) -> [f64; 3] {
        let (radial, angular) = (gauss_legendre(60), gauss_legendre(120));
        let mut total = [0.0; 3];
        for &(u, wu) in &radial {
            let rho = 0.5 * r * (u + 1.0);
            for &(v, wv) in &angular {
                let t = PI * (v + 1.0);
                let (x, z) = (centre[0] + rho * t.cos(), centre[1] + rho * t.sin());
                let eta = a[0] * x + a[1] * z;
                let f = lambda1 * lambda1 - 2.0
                    + 2.0 * lambda1 * eta
                    + 1.0 / (lambda1 * (lambda1 + 2.0 * eta));
                let w = 0.5 * r * wu * PI * wv * rho;
                total[0] += w * f;
                total[1] += w * f * f;
                total[2] += w * f * f * f;
            }
        }
        total
    }

    fn section_by_polar_quadrature(s: &Section, lambda1: f64, a: [f64; 2]) -> [f64; 3] {
        let mut want = disc_by_polar_quadrature(lambda1, a, [0.0, 0.0], s.outer_radius_m());
        let mut sub = |c: [f64; 2], r: f64| {
            let d = disc_by_polar_quadrature(lambda1, a, c, r);
            for n in 0..3 {
                want[n] -= d[n];
            }
        };
        sub([0.0, 0.0], s.passage_radius_m());
        for h in s.holes() {
            sub(h.centre_m, h.radius_m);
        }
        want
    }

    /// Poses from rest to 80 % of the fold limit `κ r_So = λ1/2`, in several directions.
    fn poses() -> Vec<Vec3<f64>> {
        let mut out = vec![];
        for (fold, phi, lambda1) in [
            (0.0, 0.0, 1.0),
            (0.0, 0.0, 1.3),
            (0.0, 0.0, 0.8),
            (1e-7, 0.4, 1.05),
            (0.2, 0.7, 1.1),
            (0.5, -2.3, 0.95),
            (0.8, 2.9, 1.25),
        ] {
            let l = 0.02 * lambda1;
            out.push(q_of(fold * 0.5 * lambda1 / 0.0141 * l, phi, l));
        }
        out
    }

    fn y_of(q: &Vec3<f64>) -> (f64, [f64; 2]) {
        (q[2] / 0.02, [-q[0] / q[2], q[1] / q[2]])
    }

    #[test]
    fn closed_and_chord_powers_match_polar_quadrature() {
        let closed = section(SectionKind::Closed, triad(0.008, 0.003, 0.3));
        let chord = section(SectionKind::Chord, triad(0.008, 0.003, 0.3));
        for q in poses() {
            let (lambda1, a) = y_of(&q);
            let want = section_by_polar_quadrature(&closed, lambda1, a);
            for s in [&closed, &chord] {
                let got = s.powers(lambda1, a).invariant_powers(lambda1);
                for n in 0..3 {
                    // u^n vanishes at rest to order 2n in the strain, while the Laurent form
                    // sums terms of size ∼20 A: near rest its absolute rounding is ∼1e-14 A, so
                    // the scale is floored at 0.1 A (1e-13 A absolute; a Yeoh energy error of
                    // 1e-13 of the natural unit C1·l_i·A when C2, C3 ≲ C1).
                    let floor = 1e-1 * s.area_m2();
                    assert!(
                        (got[n] - want[n]).abs() <= 1e-12 * want[n].abs().max(floor),
                        "{:?} q = {q:?} n = {}: {} vs {}",
                        s.kind(),
                        n + 1,
                        got[n],
                        want[n]
                    );
                }
            }
        }
    }

    #[test]
    fn lifted_chord_powers_equal_the_direct_dual_form() {
        let s = section(SectionKind::Chord, triad(0.0122, 0.0092, 0.0));
        for q0 in poses() {
            let w = |q: &Vec3<Dual2SVec64<3>>| {
                let lambda1 = q[2] / 0.02;
                let a = [-(q[0] / q[2]), q[1] / q[2]];
                let p = s.chord_powers(lambda1, a);
                let d = s.chord_powers_direct(lambda1, a);
                (p.invariant_powers(lambda1), d.invariant_powers(lambda1))
            };
            for n in 0..3 {
                let (v, g, h) = hessian(|q: SVector<Dual2SVec64<3>, 3>| w(&q).0[n], &q0);
                let (vd, gd, hd) = hessian(|q: SVector<Dual2SVec64<3>, 3>| w(&q).1[n], &q0);
                let scale = 1e-1 * s.area_m2();
                assert!((v - vd).abs() <= 1e-12 * vd.abs().max(scale), "{v} vs {vd}");
                assert!((g - gd).norm() <= 1e-12 * gd.norm().max(scale / 0.02));
                assert!(
                    (h - hd).norm() <= 1e-11 * hd.norm().max(scale / 4e-4),
                    "n = {}: {h} vs {hd}",
                    n + 1
                );
            }
        }
    }

    /// The closed section's powers by the definition, the scalar carried through every
    /// operation (the lifted closed forms of `closed_powers` are tested against it).
    fn definition<S: crate::math::Scalar>(
        s: &Section,
        lambda1: S,
        a: [S; 2],
    ) -> crate::section::SectionPowers<S> {
        crate::section::SectionPowers {
            moments: s.closed_moments(a),
            inverse: s.closed_inverse_powers(lambda1, a),
        }
    }

    /// The closed-form second derivatives of the inverse powers (`closed_inverse_powers_hessian`,
    /// lifted by `closed_powers` for second-order scalars) against AD of the definition: value,
    /// gradient and Hessian of each `K_m` in y ≤ 1e-12 of their scale, at rest and up to 80 % of
    /// the fold limit; and `U_n` through `closed_powers` with second-order duals equal to the
    /// definition's.
    #[test]
    fn closed_form_hessian_of_closed_inverse_powers_matches_ad() {
        let s = section(SectionKind::Closed, triad(0.008, 0.003, 0.3));
        for q0 in poses() {
            let (lambda1, a) = y_of(&q0);
            let y = [lambda1, a[0], a[1]];
            let y0 = SVector::from(y);
            let got = s.closed_inverse_powers_hessian(y);
            for m in 0..3 {
                let (v, g, h) = hessian(
                    |y: SVector<Dual2SVec64<3>, 3>| s.closed_inverse_powers(y[0], [y[1], y[2]])[m],
                    &y0,
                );
                let t = got[m];
                assert_eq!(t.order, 2);
                assert!(
                    (t.value - v).abs() <= 1e-12 * v.abs(),
                    "K{}: {} vs {v}",
                    m + 1,
                    t.value
                );
                let gn = SVector::<f64, 3>::from(t.grad);
                assert!(
                    (gn - g).norm() <= 1e-12 * g.norm().max(v.abs()),
                    "K{}: {gn} vs {g}",
                    m + 1
                );
                let mut worst: f64 = 0.0;
                for i in 0..3 {
                    for j in 0..3 {
                        worst = worst.max((t.h(i, j) - h[(i, j)]).abs());
                    }
                }
                assert!(
                    worst <= 1e-12 * h.norm().max(v.abs()),
                    "K{} q = {q0:?}: Hessian off by {worst:e} of {:e}",
                    m + 1,
                    h.norm()
                );
            }
            for n in 0..3 {
                let f = |y: SVector<Dual2SVec64<3>, 3>, lifted: bool| {
                    let p = if lifted {
                        s.closed_powers(y[0], [y[1], y[2]])
                    } else {
                        definition(&s, y[0], [y[1], y[2]])
                    };
                    p.invariant_powers(y[0])[n]
                };
                let (v, g, h) = hessian(|y| f(y, true), &y0);
                let (vd, gd, hd) = hessian(|y| f(y, false), &y0);
                let scale = 1e-1 * s.area_m2();
                assert!((v - vd).abs() <= 1e-12 * vd.abs().max(scale));
                assert!((g - gd).norm() <= 1e-12 * gd.norm().max(scale));
                assert!(
                    (h - hd).norm() <= 1e-11 * hd.norm().max(scale),
                    "U{} q = {q0:?}: {h} vs {hd}",
                    n + 1
                );
            }
        }
    }

    /// First-order duals take the closed-form gradients of the inverse powers (lifted);
    /// second-order duals through the definition carry the scalar: their gradients agree.
    #[test]
    fn lifted_closed_powers_equal_the_direct_dual_form() {
        let s = section(SectionKind::Closed, triad(0.008, 0.003, 0.3));
        for q0 in poses() {
            for n in 0..3 {
                let (v, g) = gradient(
                    |q: SVector<DualSVec64<3>, 3>| {
                        let (lambda1, a) = body(&s).flexure_coordinates(&q);
                        s.closed_powers(lambda1, a).invariant_powers(lambda1)[n]
                    },
                    &q0,
                );
                let (vd, gd, _) = hessian(
                    |q: SVector<Dual2SVec64<3>, 3>| {
                        let (lambda1, a) = body(&s).flexure_coordinates(&q);
                        definition(&s, lambda1, a).invariant_powers(lambda1)[n]
                    },
                    &q0,
                );
                let scale = 1e-1 * s.area_m2();
                assert!((v - vd).abs() <= 1e-12 * vd.abs().max(scale), "{v} vs {vd}");
                assert!(
                    (g - gd).norm() <= 1e-12 * gd.norm().max(scale / 0.02),
                    "n = {}: {g} vs {gd}",
                    n + 1
                );
            }
        }
    }

    /// The f64 closed-form gradient of `Σ c_n U_n` on the closed section against AD (second-order
    /// duals through the definition, the inverse powers then carried by the scalar) — each power
    /// alone and two combinations — and the body's gradient in q against AD of `body_energy`.
    #[test]
    fn closed_form_gradient_of_closed_powers_matches_ad() {
        let s = section(SectionKind::Closed, triad(0.008, 0.003, 0.3));
        let b = body(&s);
        let m = Material::Yeoh {
            c2_pa: 0.5 * E,
            c3_pa: 0.2 * E,
        };
        let coefficients = [
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.5, 0.2],
            [0.7, -0.3, 1.3],
        ];
        for q0 in poses() {
            let (lambda1, a) = y_of(&q0);
            let y0 = SVector::from([lambda1, a[0], a[1]]);
            for c in coefficients {
                let (value, grad) = s.closed_invariant_gradient([lambda1, a[0], a[1]], c);
                let (v, g, _) = hessian(
                    |y: SVector<Dual2SVec64<3>, 3>| {
                        let u = definition(&s, y[0], [y[1], y[2]]).invariant_powers(y[0]);
                        u[0] * c[0] + u[1] * c[1] + u[2] * c[2]
                    },
                    &y0,
                );
                let scale = 1e-1 * s.area_m2();
                assert!(
                    (value - v).abs() <= 1e-12 * v.abs().max(scale),
                    "{c:?}: {value} vs {v}"
                );
                // Floored near rest as the values are (∂/∂λ1 of u^n is of the order of u^n's scale).
                let gn = SVector::<f64, 3>::from(grad);
                assert!(
                    (gn - g).norm() <= 1e-12 * g.norm().max(scale),
                    "{c:?} q = {q0:?}: {gn} vs {g}"
                );
            }
            let (w, gq) = m.body_energy_gradient_q(&b, [q0[0], q0[1], q0[2]]).unwrap();
            let (w_ad, g_ad, h_ad) =
                hessian(|q: SVector<Dual2SVec64<3>, 3>| m.body_energy(&b, &q), &q0);
            let natural = E / 6.0 * 0.02 * s.area_m2();
            assert!((w - w_ad).abs() <= 1e-12 * w_ad.abs().max(0.1 * natural));
            assert!(
                (SVector::<f64, 3>::from(gq) - g_ad).norm()
                    <= 1e-12 * g_ad.norm().max(h_ad.norm() * 2e-5),
                "q = {q0:?}: {gq:?} vs {g_ad}"
            );
        }
        // Chord sections have no f64 path; neo-Hookean is the body's own.
        let chord = section(SectionKind::Chord, triad(0.0122, 0.0092, 0.0));
        assert!(m
            .body_energy_gradient_q(&body(&chord), [0.1, 0.2, 0.021])
            .is_none());
        let q = [0.1, 0.2, 0.021];
        assert_eq!(
            Material::NeoHookean.body_energy_gradient_q(&b, q),
            Some(b.energy_gradient_q(q))
        );
    }

    #[test]
    fn first_power_is_the_neo_hookean_section_integral() {
        for s in [
            section(SectionKind::Closed, triad(0.008, 0.003, 0.0)),
            section(SectionKind::Chord, triad(0.0122, 0.0092, 0.0)), // protruding holes
        ] {
            let b = body(&s);
            for q in poses() {
                let want = b.section_integral(&q);
                let got = yeoh_higher_integrals(&b, &q)[0];
                assert!(
                    (got - want).abs() <= 1e-13 * want.abs().max(1e-2 * s.area_m2()),
                    "{got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn chord_powers_with_protruding_holes_match_the_slice_rule_first_power() {
        // The boundary rule's K1 for a protruding-hole section equals the slice rule's (an
        // independent quadrature of the same clipped section).
        let s = section(SectionKind::Chord, triad(0.0122, 0.0092, 0.0));
        for q in poses() {
            let (lambda1, a) = y_of(&q);
            let got = s.chord_powers(lambda1, a).inverse[0];
            let want = s.chord_inverse_integral_slices(lambda1, a);
            assert!((got - want).abs() <= 1e-12 * want, "{got} vs {want}");
        }
    }

    #[test]
    fn yeoh_with_zero_higher_terms_is_neo_hookean_exactly() {
        let s = section(SectionKind::Chord, triad(0.0122, 0.0092, 0.0));
        let b = body(&s);
        let m = Material::Yeoh {
            c2_pa: 0.0,
            c3_pa: 0.0,
        };
        for q in poses() {
            assert_eq!(m.body_energy(&b, &q), b.energy(&q));
            let (_, g, h) = hessian(|q: SVector<Dual2SVec64<3>, 3>| m.body_energy(&b, &q), &q);
            let (_, g0, h0) = hessian(|q: SVector<Dual2SVec64<3>, 3>| b.energy(&q), &q);
            assert_eq!((g, h), (g0, h0));
        }
    }

    #[test]
    fn stiffness_at_rest_is_the_neo_hookean_one() {
        let m = Material::Yeoh {
            c2_pa: 0.5 * E,
            c3_pa: 0.2 * E,
        };
        for s in [
            section(SectionKind::Closed, triad(0.008, 0.003, 0.3)),
            section(SectionKind::Chord, triad(0.0122, 0.0092, 0.0)),
        ] {
            let b = body(&s);
            let rest = SVector::from([0.0, 0.0, 0.02]);
            let (w, g, h) = hessian(|q: SVector<Dual2SVec64<3>, 3>| m.body_energy(&b, &q), &rest);
            let (w0, g0, h0) = hessian(|q: SVector<Dual2SVec64<3>, 3>| b.energy(&q), &rest);
            let natural = E / 6.0 * 0.02 * s.area_m2();
            assert!(
                (w - w0).abs() <= 1e-12 * natural,
                "energy at rest {w} vs {w0}"
            );
            assert!((g - g0).norm() <= 1e-12 * h0.norm() * 0.02, "{g} vs {g0}");
            assert!(
                (h - h0).norm() <= 1e-10 * h0.norm(),
                "{:?}: rel {:e}",
                s.kind(),
                (h - h0).norm() / h0.norm()
            );
            // Away from rest the higher terms stiffen the body.
            let bent = q_of(0.5, 0.3, 0.022);
            assert!(m.body_energy(&b, &bent) > b.energy(&bent) * 1.001);
        }
    }

    #[test]
    fn ad_derivatives_match_central_differences() {
        let m = Material::Yeoh {
            c2_pa: 0.4 * E,
            c3_pa: 0.1 * E,
        };
        for s in [
            section(SectionKind::Closed, triad(0.008, 0.003, 0.0)),
            section(SectionKind::Chord, triad(0.0122, 0.0092, 0.0)),
        ] {
            let b = body(&s);
            let f = |q: &Vec3<f64>| m.body_energy(&b, q);
            for q0 in [
                q_of(0.0, 0.0, 0.02),
                q_of(0.3, 0.8, 0.022),
                q_of(0.5, -2.2, 0.019),
            ] {
                let (_, g, h) = hessian(|q: SVector<Dual2SVec64<3>, 3>| m.body_energy(&b, &q), &q0);
                let (_, g1) = gradient(|q: SVector<DualSVec64<3>, 3>| m.body_energy(&b, &q), &q0);
                // Two evaluations (lifted f64 first-order path, scalar carried through): equal to
                // rounding, floored at rest (where g = 0) by the Hessian times a strain of 1e-3.
                assert!(
                    (g - g1).norm() <= 1e-12 * g.norm().max(h.norm() * 2e-5),
                    "{g} vs {g1}"
                );
                for i in 0..3 {
                    let step = if i == 2 { 1e-6 } else { 1e-5 };
                    let (mut qp, mut qm) = (q0, q0);
                    qp[i] += step;
                    qm[i] -= step;
                    let fd = (f(&qp) - f(&qm)) / (2.0 * step);
                    let scale = g.norm().max(h.norm() * 1e-3);
                    assert!(
                        (fd - g[i]).abs() <= 1e-6 * scale,
                        "q = {q0} ∂{i}: {fd} vs {}",
                        g[i]
                    );
                    let (_, gp) =
                        gradient(|q: SVector<DualSVec64<3>, 3>| m.body_energy(&b, &q), &qp);
                    let (_, gm) =
                        gradient(|q: SVector<DualSVec64<3>, 3>| m.body_energy(&b, &q), &qm);
                    let fdh = (gp - gm) / (2.0 * step);
                    assert!(
                        (fdh - h.column(i)).norm() <= 1e-6 * h.norm(),
                        "Hessian column {i}"
                    );
                }
            }
        }
    }

    /// The Mooney–Rivlin body is neo-Hookean with `C10 + C01 = E/6`: the energy by polar
    /// quadrature of `C10(I1 − 3) + C01(I2 − 3)` over the section, with the flexure's principal
    /// stretches `s, 1/s, 1` (`s² = λ1(λ1 + 2η)`, MODEL.md §3) and `I2 = ½(I1² − tr C²)` formed
    /// from them, against `body_energy` (≤ 1e-12); `body_energy` and the f64 gradient equal the
    /// neo-Hookean body's bit for bit.
    #[test]
    fn mooney_rivlin_body_is_neo_hookean_in_plane_strain() {
        let s = section(SectionKind::Closed, triad(0.008, 0.003, 0.3));
        let b = body(&s);
        for c01 in [0.0, 0.25 * E / 6.0, E / 6.0] {
            let m = Material::MooneyRivlin { c01_pa: c01 };
            let c10 = E / 6.0 - c01;
            for q in poses() {
                let (lambda1, a) = y_of(&q);
                let density = |x: f64, z: f64| {
                    let s2 = lambda1 * (lambda1 + 2.0 * (a[0] * x + a[1] * z));
                    let stretches_sq = [s2, 1.0 / s2, 1.0];
                    let i1: f64 = stretches_sq.iter().sum();
                    let tr_c2: f64 = stretches_sq.iter().map(|l| l * l).sum();
                    let i2 = 0.5 * (i1 * i1 - tr_c2);
                    c10 * (i1 - 3.0) + c01 * (i2 - 3.0)
                };
                let disc = |centre: [f64; 2], r: f64| {
                    let (radial, angular) = (gauss_legendre(60), gauss_legendre(120));
                    let mut total = 0.0;
                    for &(u, wu) in &radial {
                        let rho = 0.5 * r * (u + 1.0);
                        for &(v, wv) in &angular {
                            let t = PI * (v + 1.0);
                            let (x, z) = (centre[0] + rho * t.cos(), centre[1] + rho * t.sin());
                            total += 0.5 * r * wu * PI * wv * rho * density(x, z);
                        }
                    }
                    total
                };
                let mut want =
                    disc([0.0, 0.0], s.outer_radius_m()) - disc([0.0, 0.0], s.passage_radius_m());
                for h in s.holes() {
                    want -= disc(h.centre_m, h.radius_m);
                }
                want *= 0.02;
                let got = m.body_energy(&b, &q);
                let natural = E / 6.0 * 0.02 * s.area_m2();
                assert!(
                    (got - want).abs() <= 1e-12 * want.abs().max(0.1 * natural),
                    "C01 = {c01} q = {q:?}: {got} vs {want}"
                );
                assert_eq!(got, b.energy(&q));
                let q0 = [q[0], q[1], q[2]];
                assert_eq!(
                    m.body_energy_gradient_q(&b, q0),
                    Some(b.energy_gradient_q(q0))
                );
            }
        }
    }

    #[test]
    fn invalid_parameters_are_refused_with_the_field_named() {
        let yeoh = |c2_kpa: f64, c3_kpa: f64| Material::Yeoh {
            c2_pa: c2_kpa * 1e3,
            c3_pa: c3_kpa * 1e3,
        };
        let c1_kpa = E / 6e3;
        for (m, field) in [
            (yeoh(f64::NAN, 0.0), "c2_kpa"),
            (yeoh(0.0, f64::INFINITY), "c3_kpa"),
            (yeoh(1.0, -0.1), "c3_kpa"),
            (yeoh(-0.1, 0.0), "c2_kpa"),
            (yeoh(-(3.0f64 * c1_kpa * 1.0).sqrt() * 1.001, 1.0), "c2_kpa"),
        ] {
            let e = m.validate(E).unwrap_err();
            assert_eq!(e.field, field, "{e}");
            assert!(e.to_string().contains(field));
        }
        let mooney = |c01_kpa: f64| Material::MooneyRivlin {
            c01_pa: c01_kpa * 1e3,
        };
        for (m, needle) in [
            (mooney(f64::NAN), "finite"),
            (mooney(f64::NEG_INFINITY), "finite"),
            (mooney(-0.01), "≥ 0"),
            (mooney(c1_kpa * 1.0001), "E/6"),
        ] {
            let e = m.validate(E).unwrap_err();
            assert_eq!(e.field, "c01_kpa", "{e}");
            assert!(
                e.to_string().contains("c01_kpa") && e.to_string().contains(needle),
                "{e}"
            );
        }
        for m in [
            Material::NeoHookean,
            mooney(0.0),
            mooney(0.5 * c1_kpa),
            mooney(c1_kpa),
            yeoh(0.0, 0.0),
            yeoh(2.0, 0.0),
            yeoh(-(3.0f64 * c1_kpa * 1.0).sqrt() * 0.999, 1.0),
        ] {
            assert!(m.validate(E).is_ok(), "{m:?}");
        }
    }
}
