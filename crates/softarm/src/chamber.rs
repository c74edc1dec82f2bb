//! Braided fluidic chamber: strain energy of its wall, enclosed volume and the free-chamber
//! actuator law (MODEL.md §4; errata E9, E10).
//!
//! The chamber is a neo-Hookean annulus `r_ii ≤ r ≤ r_oi` stretched axially by `λ1 = l_j / l_i`;
//! an inextensible braid of angle γ0 ties the outer-radius stretch to it,
//! `λ2² = (1 − λ1² cos²γ0) / sin²γ0` (`λ2 = 1` for the simplified chamber). With
//! `c = r_oi² (λ1 λ2² − 1)` (incompressibility: `r² ↦ (r² + c)/λ1` … per unit initial area):
//!
//! * `W_C = (E/6) l_i π [ (λ1² − 3 + 2/λ1)(r_oi² − r_ii²) + (c/λ1) ln( r_oi²(r_ii² + c) / (r_ii²(r_oi² + c)) ) ]`
//! * `v_C = π l_i [ r_ii² − r_oi² + λ1 λ2² r_oi² ]`, `dv_C/dλ1 = π l_i r_oi² (1 − 3 λ1² cos²γ0)/sin²γ0`.

use crate::error::DomainError;
use crate::math::{c, two_atanh, Scalar};
use crate::robot::{Chamber, ChamberModel};
use std::f64::consts::PI;

/// Parameters of one chamber as the energy needs them (SI). Build it with [`new`](Self::new) or
/// [`from_parts`](Self::from_parts); the fields are read through accessors, because the braid's
/// trigonometry and the constants of the hot path are cached from them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChamberGeometry {
    /// `l_i` \[m\]: initial length of the module (and of the chamber).
    initial_length_m: f64,
    /// `r_ii` \[m\].
    inner_radius_m: f64,
    /// `r_oi` \[m\].
    outer_radius_m: f64,
    /// `γ0` \[rad\].
    braid_angle_rad: f64,
    /// `E` \[Pa\].
    youngs_modulus_pa: f64,
    /// Braided or simplified (λ2 = 1).
    model: ChamberModel,
    /// `cos²γ0` and `sin²γ0`.
    cos2: f64,
    sin2: f64,
    /// Constants of the first-order hot path, from the fields above.
    hot: HotConstants,
}

/// Per-chamber constants of [`ChamberGeometry::energy_volume_derivatives`] (computed once).
#[derive(Debug, Clone, Copy, PartialEq)]
struct HotConstants {
    /// `r_ii²`, `r_oi²` \[m²\].
    ri2: f64,
    ro2: f64,
    /// `r_oi² − r_ii²` \[m²\].
    wall: f64,
    /// `k = (r_oi² − r_ii²)/r_ii²` and `k r_oi²` \[m²\].
    k: f64,
    k_ro2: f64,
    /// `r_oi²/sin²γ0` \[m²\] (braided) or `r_oi²` (simplified).
    ro2_is2: f64,
    /// `(E/6) l_i π` \[Pa·m\] and `π l_i` \[m\].
    energy_scale: f64,
    volume_scale: f64,
}

impl ChamberGeometry {
    /// The geometry of `chamber` in a module of initial length `l_i` and modulus `E`.
    pub fn new(
        chamber: &Chamber,
        initial_length_m: f64,
        youngs_modulus_pa: f64,
        model: ChamberModel,
    ) -> Self {
        Self::from_parts(
            initial_length_m,
            chamber.inner_radius_m,
            chamber.outer_radius_m,
            chamber.braid_angle_rad,
            youngs_modulus_pa,
            model,
        )
    }

    /// From `l_i` \[m\], `r_ii` \[m\], `r_oi` \[m\], `γ0` \[rad\], `E` \[Pa\] and the model.
    pub fn from_parts(
        initial_length_m: f64,
        inner_radius_m: f64,
        outer_radius_m: f64,
        braid_angle_rad: f64,
        youngs_modulus_pa: f64,
        model: ChamberModel,
    ) -> Self {
        let (s, co) = braid_angle_rad.sin_cos();
        let (ri2, ro2) = (inner_radius_m.powi(2), outer_radius_m.powi(2));
        let k = (ro2 - ri2) / ri2;
        ChamberGeometry {
            initial_length_m,
            inner_radius_m,
            outer_radius_m,
            braid_angle_rad,
            youngs_modulus_pa,
            model,
            cos2: co * co,
            sin2: s * s,
            hot: HotConstants {
                ri2,
                ro2,
                wall: ro2 - ri2,
                k,
                k_ro2: k * ro2,
                ro2_is2: ro2 / (s * s),
                energy_scale: youngs_modulus_pa / 6.0 * initial_length_m * PI,
                volume_scale: PI * initial_length_m,
            },
        }
    }

    /// `l_i` \[m\]: initial length of the module (and of the chamber).
    pub fn initial_length_m(&self) -> f64 {
        self.initial_length_m
    }

    /// `r_ii` \[m\]: lumen radius.
    pub fn inner_radius_m(&self) -> f64 {
        self.inner_radius_m
    }

    /// `r_oi` \[m\]: outer radius of the wall (the braid).
    pub fn outer_radius_m(&self) -> f64 {
        self.outer_radius_m
    }

    /// `γ0` \[rad\]: braid angle.
    pub fn braid_angle_rad(&self) -> f64 {
        self.braid_angle_rad
    }

    /// `E` \[Pa\].
    pub fn youngs_modulus_pa(&self) -> f64 {
        self.youngs_modulus_pa
    }

    /// Braided or simplified (λ2 = 1).
    pub fn model(&self) -> ChamberModel {
        self.model
    }

    /// `λ2²` at axial stretch `λ1`.
    pub fn lambda2_sq<S: Scalar>(&self, lambda1: S) -> S {
        match self.model {
            ChamberModel::Simplified => S::one(),
            ChamberModel::Braided => {
                (S::one() - lambda1 * lambda1 * c::<S>(self.cos2)) * c::<S>(1.0 / self.sin2)
            }
        }
    }

    /// Checks the chamber's domain at stretch `λ1` (MODEL.md §7): `λ1 > 0`, `λ2² > 0` (braid not
    /// fully extended), lumen open (`r_ii² + c > 0`), `dv_C/dl > 0`.
    pub fn check(&self, lambda1: f64) -> Result<(), DomainError> {
        if self.in_domain(lambda1) {
            return Ok(());
        }
        if !(lambda1 > 0.0) || !lambda1.is_finite() {
            return Err(DomainError::new(
                "chamber stretch λ1",
                lambda1,
                "must be positive",
            ));
        }
        let l2 = self.lambda2_sq(lambda1);
        if !(l2 > 0.0) {
            return Err(DomainError::new(
                "λ2² (braid)",
                l2,
                "must be positive: the braid is fully extended at this chamber stretch",
            ));
        }
        let cc = self.c_coef(lambda1);
        if !(self.inner_radius_m.powi(2) + cc > 0.0) {
            return Err(DomainError::new(
                "chamber lumen r_ii² + c",
                self.inner_radius_m.powi(2) + cc,
                "must be positive: the lumen has collapsed",
            ));
        }
        let dv = self.dvolume_dlength(lambda1);
        if !(dv > 0.0) {
            return Err(DomainError::new(
                "dv_C/dl",
                dv,
                "must be positive: beyond this stretch pressure would shorten the chamber",
            ));
        }
        Ok(())
    }

    /// The conditions of [`check`](Self::check) as a predicate (the same expressions), for hot
    /// paths that build the error only on failure.
    #[inline]
    pub fn in_domain(&self, lambda1: f64) -> bool {
        lambda1 > 0.0
            && lambda1.is_finite()
            && self.lambda2_sq(lambda1) > 0.0
            && self.inner_radius_m.powi(2) + self.c_coef(lambda1) > 0.0
            && self.dvolume_dlength(lambda1) > 0.0
    }

    fn c_coef<S: Scalar>(&self, lambda1: S) -> S {
        c::<S>(self.outer_radius_m.powi(2)) * (lambda1 * self.lambda2_sq(lambda1) - S::one())
    }

    /// `W_C` \[J\] at axial stretch `λ1` (unchecked; call [`check`](Self::check) on the value).
    pub fn energy<S: Scalar>(&self, lambda1: S) -> S {
        self.energy_and_volume(lambda1).0
    }

    /// `v_C = π l_i (r_ii² + c)` \[m³\] from `c = r_oi²(λ1 λ2² − 1)`.
    fn volume_of_c<S: Scalar>(&self, cc: S) -> S {
        (cc + c::<S>(self.inner_radius_m.powi(2))) * c::<S>(PI * self.initial_length_m)
    }

    /// `(W_C [J], v_C [m³])` at stretch `λ1`, sharing `c = r_oi²(λ1 λ2² − 1)` — the definition of
    /// the chamber's energy and volume (the f64 derivatives below are its closed-form
    /// derivatives, tested against AD).
    pub fn energy_and_volume<S: Scalar>(&self, lambda1: S) -> (S, S) {
        let (ri2, ro2) = (self.inner_radius_m.powi(2), self.outer_radius_m.powi(2));
        let cc = self.c_coef(lambda1);
        let inv = lambda1.recip();
        // ln(r_oi²(r_ii² + c)/(r_ii²(r_oi² + c))) = ln1p(c (r_oi² − r_ii²)/(r_ii² (r_oi² + c))):
        // one logarithm, no cancellation near rest (c → 0).
        let log = (cc * c::<S>((ro2 - ri2) / ri2) / (cc + c::<S>(ro2))).ln_1p();
        let axial = (lambda1 * lambda1 - c::<S>(3.0) + inv * c::<S>(2.0)) * c::<S>(ro2 - ri2);
        let w = (axial + cc * inv * log)
            * c::<S>(self.youngs_modulus_pa / 6.0 * self.initial_length_m * PI);
        (w, self.volume_of_c(cc))
    }

    /// `(W_C, dW_C/dλ1, v_C, dv_C/dλ1)` at stretch `λ1` in closed form (f64), for the first-order
    /// hot path (inverse statics, residuals). With `c(λ) = r_oi²(λ λ2²(λ) − 1)`,
    /// `L = ln1p(c k/(c + r_oi²))`, `k = (r_oi² − r_ii²)/r_ii²`:
    /// `W′ = K[(2λ − 2/λ²)(r_oi² − r_ii²) + (c′/λ − c/λ²) L + (c/λ) L′]`,
    /// `L′ = k r_oi² c′/((c + r_oi²)(c + r_oi² + c k))`, `v′ = π l_i c′` (`K = (E/6) l_i π`).
    ///
    /// `L = 2 atanh(c k/(2(c + r_oi²) + c k))` by [`two_atanh`] (inline series), three independent
    /// divisions, the constants cached by the constructor.
    #[inline(always)]
    pub fn energy_volume_derivatives(&self, lambda1: f64) -> [f64; 4] {
        let h = &self.hot;
        // den = c + r_oi² = r_oi² λ λ2², formed directly (one operation less on the chain).
        let (den, dc) = match self.model {
            ChamberModel::Simplified => (h.ro2 * lambda1, h.ro2),
            ChamberModel::Braided => {
                let l2c = lambda1 * lambda1 * self.cos2;
                (
                    h.ro2_is2 * (lambda1 * (1.0 - l2c)),
                    h.ro2_is2 * (1.0 - 3.0 * l2c),
                )
            }
        };
        let cc = den - h.ro2;
        let inv = 1.0 / lambda1;
        let ck = cc * h.k;
        let den_k = den + ck;
        // L = ln1p(x), x = c k/den: 1 + x = den_k/den, so L = 2 atanh(c k/(den + den_k)).
        let log = two_atanh(ck / (den + den_k));
        let dlog = h.k_ro2 * dc / (den * den_k);
        let c_inv = cc * inv;
        let w = h.energy_scale * ((lambda1 * lambda1 - 3.0 + 2.0 * inv) * h.wall + c_inv * log);
        let dw = h.energy_scale
            * ((2.0 * lambda1 - 2.0 * inv * inv) * h.wall
                + (dc - c_inv) * inv * log
                + c_inv * dlog);
        [w, dw, h.volume_scale * (cc + h.ri2), h.volume_scale * dc]
    }

    /// `v_C` \[m³\]: volume enclosed by the chamber at stretch `λ1`.
    pub fn volume<S: Scalar>(&self, lambda1: S) -> S {
        self.volume_of_c(self.c_coef(lambda1))
    }

    /// `dv_C/dl_j` \[m²\] = `(1/l_i) dv_C/dλ1`: the closed-form derivative of
    /// [`volume`](Self::volume) (tested against AD).
    pub fn dvolume_dlength<S: Scalar>(&self, lambda1: S) -> S {
        let ro2 = self.outer_radius_m.powi(2);
        match self.model {
            ChamberModel::Simplified => c::<S>(PI * ro2),
            ChamberModel::Braided => {
                (S::one() - lambda1 * lambda1 * c::<S>(3.0 * self.cos2))
                    * c::<S>(PI * ro2 / self.sin2)
            }
        }
    }

    /// Free-chamber actuator law `p(λ1) = (dW_C/dλ1)/(dv_C/dλ1)` \[Pa\]: the pressure that holds an
    /// unconstrained chamber at stretch `λ1`.
    ///
    /// # Errors
    /// [`DomainError`] outside the chamber's domain ([`check`](Self::check)) or when the pressure
    /// is not finite (the energy overflows at an extreme stretch).
    pub fn free_pressure(&self, lambda1: f64) -> Result<f64, DomainError> {
        self.check(lambda1)?;
        let (_, dw) = num_dual::first_derivative(|x| self.energy(x), lambda1);
        let p = dw / (self.dvolume_dlength(lambda1) * self.initial_length_m);
        if p.is_finite() {
            Ok(p)
        } else {
            Err(DomainError::new(
                "free-chamber pressure p [Pa]",
                p,
                "must be a finite number: the chamber's energy overflows at this stretch",
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table1_module1(model: ChamberModel) -> ChamberGeometry {
        with_braid(89.9, model)
    }

    fn with_braid(deg: f64, model: ChamberModel) -> ChamberGeometry {
        ChamberGeometry::from_parts(0.02, 0.006, 0.0092, deg.to_radians(), 17324.0, model)
    }

    /// MODEL.md §4: p = 0.7961, 1.4453, 2.4535, 4.3786 kPa at λ1 = 1.05, 1.1, 1.2, 1.5.
    #[test]
    fn actuator_curve_of_table1_module1() {
        let g = table1_module1(ChamberModel::Braided);
        for (l, p_kpa) in [(1.05, 0.7961), (1.1, 1.4453), (1.2, 2.4535), (1.5, 4.3786)] {
            let p = g.free_pressure(l).unwrap() / 1e3;
            assert!((p - p_kpa).abs() < 5e-5, "λ1 = {l}: {p} kPa vs {p_kpa}");
        }
        assert!(g.free_pressure(1.0).unwrap().abs() < 1e-12);
    }

    /// W_C against a radial Gauss quadrature of the neo-Hookean density over the wall annulus:
    /// a material ring at radius R moves to r² = (R² + c)/λ1 … with λ_θ = r/R, λ_r = 1/(λ1 λ_θ).
    #[test]
    fn wall_energy_matches_radial_quadrature() {
        for model in [ChamberModel::Braided, ChamberModel::Simplified] {
            let g = with_braid(80.7, model);
            for l1 in [0.9, 1.0, 1.03, 1.2, 1.45] {
                let cc = g.outer_radius_m.powi(2) * (l1 * g.lambda2_sq(l1) - 1.0);
                let (a, b) = (g.inner_radius_m, g.outer_radius_m);
                let rule = crate::math::gauss_legendre(60);
                let mut integral = 0.0;
                for &(u, w) in &rule {
                    let r0 = 0.5 * (a + b) + 0.5 * (b - a) * u;
                    let lt2 = (r0 * r0 + cc) / (l1 * r0 * r0);
                    let lr2 = 1.0 / (l1 * l1 * lt2);
                    let i1 = l1 * l1 + lt2 + lr2;
                    integral += 0.5 * (b - a) * w * (i1 - 3.0) * 2.0 * PI * r0;
                }
                let want = g.youngs_modulus_pa / 6.0 * g.initial_length_m * integral;
                let got = g.energy(l1);
                assert!(
                    (got - want).abs() <= 1e-12 * want.abs() + 1e-25,
                    "{model:?} λ1 = {l1}: {got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn volume_derivative_matches_ad() {
        let g = table1_module1(ChamberModel::Braided);
        for l1 in [0.95, 1.0, 1.3] {
            let (_, dv) = num_dual::first_derivative(|x| g.volume(x), l1);
            assert!((dv / g.initial_length_m - g.dvolume_dlength(l1)).abs() < 1e-15);
        }
        assert!((g.volume(1.0) - PI * 0.02 * 0.006f64.powi(2)).abs() < 1e-20);
    }

    #[test]
    fn closed_form_first_derivatives_match_ad() {
        for model in [ChamberModel::Braided, ChamberModel::Simplified] {
            for deg in [89.9, 80.7, 60.0] {
                let g = with_braid(deg, model);
                for l1 in [0.9, 1.0, 1.03, 1.1] {
                    let [w, dw, v, dv] = g.energy_volume_derivatives(l1);
                    let (w_ad, dw_ad) = num_dual::first_derivative(|x| g.energy(x), l1);
                    let (v_ad, dv_ad) = num_dual::first_derivative(|x| g.volume(x), l1);
                    let scale = g.youngs_modulus_pa * g.initial_length_m * g.outer_radius_m.powi(2);
                    assert!(
                        (w - w_ad).abs() <= 1e-14 * scale,
                        "{model:?} {deg} {l1}: {w} vs {w_ad}"
                    );
                    assert!(
                        (dw - dw_ad).abs() <= 1e-13 * scale,
                        "{model:?} {deg} {l1}: {dw} vs {dw_ad}"
                    );
                    assert!(
                        (v - v_ad).abs() <= 1e-15 * v_ad.abs()
                            && (dv - dv_ad).abs() <= 1e-14 * dv_ad.abs()
                    );
                }
            }
        }
    }

    #[test]
    fn over_extended_braid_is_a_domain_error() {
        let g = with_braid(60.0, ChamberModel::Braided);
        // λ2² = 0 at λ1 = 1/cos γ0 = 2; dv/dl = 0 already at λ1 = 1/(√3 cos γ0) ≈ 1.155.
        let e = g.check(1.2).unwrap_err();
        assert!(e.quantity.contains("dv_C/dl"), "{e}");
        let e = g.check(2.1).unwrap_err();
        assert!(e.quantity.contains("λ2²"), "{e}");
        assert!(g.check(-0.1).is_err());
    }
}
