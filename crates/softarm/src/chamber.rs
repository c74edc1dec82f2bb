//! Braided fluidic chamber: strain energy of its wall, enclosed volume and the free-chamber
//! actuator law (MODEL.md §4; errata E9, E10).
//!
//! The chamber is a neo-Hookean (paper), Yeoh or Mooney–Rivlin annulus `r_ii ≤ r ≤ r_oi` stretched axially by `λ1 = l_j / l_i`;
//! an inextensible braid of angle γ0 ties the outer-radius stretch to it,
//! `λ2² = (1 − λ1² cos²γ0) / sin²γ0` (`λ2 = 1` for the simplified chamber). With
//! `c = r_oi² (λ1 λ2² − 1)` (incompressibility: `r² ↦ (r² + c)/λ1` … per unit initial area):
//!
//! * `W_C = (E/6) l_i π [ (λ1² − 3 + 2/λ1)(r_oi² − r_ii²) + (c/λ1) ln( r_oi²(r_ii² + c) / (r_ii²(r_oi² + c)) ) ]`
//! * `v_C = π l_i [ r_ii² − r_oi² + λ1 λ2² r_oi² ]`, `dv_C/dλ1 = π l_i r_oi² (1 − 3 λ1² cos²γ0)/sin²γ0`.
//!
//! A Yeoh wall (the module's material, `W = (E/6)u + C2 u² + C3 u³`, `u = I1 − 3`) adds
//! `l_i π (C2 U2 + C3 U3)`, `U_n = ∫ u^n d(R²)` over the wall in closed form; a Mooney–Rivlin
//! wall (`W = (E/6 − C01)(I1 − 3) + C01 (I2 − 3)`) adds `l_i π C01 ∫(I2 − I1) d(R²)`, algebraic
//! in the neo-Hookean logarithm ([`ChamberGeometry::energy_and_volume`], derivations in
//! `docs/model-extensions.md`).

use crate::error::DomainError;
use crate::material::Material;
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
    /// Strain-energy density of the wall (the module's silicone).
    material: Material,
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
    /// `1/(4 r_ii²)`, `1/(4 r_oi²)` \[1/m²\] (the Yeoh wall's ends).
    quarter_inv_ri2: f64,
    quarter_inv_ro2: f64,
    /// What the wall's material adds to the neo-Hookean energy with E.
    wall_extra: WallExtra,
}

/// The terms a wall material adds to `(E/6) l_i π U1` (the neo-Hookean wall), with their
/// constant factors.
#[derive(Debug, Clone, Copy, PartialEq)]
enum WallExtra {
    /// Neo-Hookean (or a material that reduces to it exactly).
    None,
    /// Yeoh: `k2 U2 + k3 U3`, `(k2, k3) = l_i π (C2, C3)` \[Pa·m\].
    Yeoh { k2: f64, k3: f64 },
    /// Mooney–Rivlin: `k01 (V1 − U1)`, `k01 = l_i π C01` \[Pa·m\], `V1 = ∫ (I2 − 3) dρ`.
    MooneyRivlin { k01: f64 },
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
            material: Material::NeoHookean,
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
                quarter_inv_ri2: 0.25 / ri2,
                quarter_inv_ro2: 0.25 / ro2,
                wall_extra: WallExtra::None,
            },
        }
    }

    /// The same chamber with its wall made of `material` (a validated material, as the module's
    /// body: [`Material::validate`]). The constructors give the paper's neo-Hookean wall.
    pub fn with_material(mut self, material: Material) -> Self {
        self.material = material;
        let scale = self.initial_length_m * PI;
        self.hot.wall_extra = match material {
            Material::Yeoh { c2_pa, c3_pa } if c2_pa != 0.0 || c3_pa != 0.0 => WallExtra::Yeoh {
                k2: scale * c2_pa,
                k3: scale * c3_pa,
            },
            Material::MooneyRivlin { c01_pa } if c01_pa != 0.0 => WallExtra::MooneyRivlin {
                k01: scale * c01_pa,
            },
            _ => WallExtra::None,
        };
        self
    }

    /// Strain-energy density of the wall.
    pub fn material(&self) -> Material {
        self.material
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
        let radial = cc * inv * log;
        let neo_hookean =
            (axial + radial) * c::<S>(self.youngs_modulus_pa / 6.0 * self.initial_length_m * PI);
        let w = match self.hot.wall_extra {
            WallExtra::None => neo_hookean,
            WallExtra::Yeoh { k2, k3 } => {
                let [u2, u3] = self.wall_higher_powers(lambda1, cc, radial);
                neo_hookean + u2 * c::<S>(k2) + u3 * c::<S>(k3)
            }
            WallExtra::MooneyRivlin { k01 } => {
                neo_hookean + self.wall_invariant_difference(lambda1, radial) * c::<S>(k01)
            }
        };
        (w, self.volume_of_c(cc))
    }

    /// `U_n = ∫ u^n dρ` over the wall, n = 2, 3 \[m²\] (`π U_n = ∫ u^n dA`), `ρ = R²` from `r_ii²`
    /// to `r_oi²`, given `c` and `T1 = (c/λ1) L` (the neo-Hookean radial term). A ring at initial
    /// radius R has `λ_θ² = (ρ + c)/(λ1 ρ)` and `λ_r² = 1/(λ1² λ_θ²)`, so
    /// `u = I1 − 3 = A + (c²/λ1)/(ρ(ρ + c))` with `A = λ1² − 3 + 2/λ1`: `u^n` is a binomial in
    /// A and `T_n = (c²/λ1)^n ∫ (ρ(ρ + c))^(−n) dρ`. With `x = c/(2ρ + c)` (so `s = ρ + c/2 = e/x`,
    /// `e = c/2`, `ρ(ρ + c) = s² − e²`) the integral is
    /// `T_n = 2^(2n−1) (c/λ1^n) [P_n(x_i) − P_n(x_o)]`, `P_n(x) = ∫₀^x τ^(2n−2)/(1 − τ²)^n dτ`
    /// ([`wall_p`]); `T1` is the neo-Hookean `(c/λ1) L` itself. Then
    /// `U2 = A²Δ + 2A T1 + T2`, `U3 = A³Δ + 3A² T1 + 3A T2 + T3`, `Δ = r_oi² − r_ii²`.
    fn wall_higher_powers<S: Scalar>(&self, lambda1: S, cc: S, t1: S) -> [S; 2] {
        let h = &self.hot;
        let inv = lambda1.recip();
        let a = lambda1 * lambda1 - c::<S>(3.0) + inv * c::<S>(2.0);
        let [p2i, p3i] = wall_p(cc / (cc + c::<S>(2.0 * h.ri2)));
        let [p2o, p3o] = wall_p(cc / (cc + c::<S>(2.0 * h.ro2)));
        let c_inv = cc * inv;
        let t2 = c_inv * inv * (p2i - p2o) * c::<S>(8.0);
        let t3 = c_inv * inv * inv * (p3i - p3o) * c::<S>(32.0);
        let wall = c::<S>(h.wall);
        let u2 = a * a * wall + a * t1 * c::<S>(2.0) + t2;
        let u3 = a * a * a * wall + a * a * t1 * c::<S>(3.0) + a * t2 * c::<S>(3.0) + t3;
        [u2, u3]
    }

    /// `V1 − U1 = ∫ (I2 − I1) dρ` over the wall \[m²\] (`ρ = R²`), given `T1 = (c/λ1) L`: the
    /// Mooney–Rivlin wall's C01 term. A ring's stretches are `λ1, λ_θ, 1/(λ1 λ_θ)` with
    /// `λ_θ² = (ρ + c)/(λ1 ρ)`, so `I2 = λ1⁻² + λ_θ⁻² + λ1² λ_θ²` and
    /// `I2 − 3 = B + λ1 c²/(ρ(ρ + c))`, `B = λ1⁻² − 3 + 2λ1`, beside
    /// `I1 − 3 = A + (c²/λ1)/(ρ(ρ + c))`: `V1 = BΔ + λ1² T1` (algebraic, the same logarithm as
    /// the neo-Hookean wall) and `V1 − U1 = (B − A)Δ + (λ1² − 1) T1` with
    /// `B − A = −(λ1 − 1)³(λ1 + 1)/λ1²` (factored: no cancellation near rest).
    fn wall_invariant_difference<S: Scalar>(&self, lambda1: S, t1: S) -> S {
        let (m, p) = (lambda1 - S::one(), lambda1 + S::one());
        let il = lambda1.recip();
        m * p * (t1 - m * m * il * il * c::<S>(self.hot.wall))
    }

    /// `(E_Y, E_Y′)`, `E_Y = k2 U2 + k3 U3` of [`wall_higher_powers`](Self::wall_higher_powers)
    /// and its derivative in λ1 in closed form (f64), from `c`, `c′`, the neo-Hookean logarithm
    /// `L`, `T1 = (c/λ1) L` and `T1′`, with the coefficients folded in first:
    /// `E_Y = Δ h0 + h1 T1 + g2 T2 + k3 T3` with `h0 = A²(k2 + k3 A)`,
    /// `h1 = A(2k2 + 3k3 A) = ∂h0/∂A`, `g2 = k2 + 3k3 A = ½ ∂h1/∂A`, so
    /// `E_Y′ = A′(Δ h1 + 2 g2 T1 + 3k3 T2) + h1 T1′ + g2 T2′ + k3 T3′`, `A′ = 2λ1 − 2/λ1²`,
    /// `T_n′ = 2^(2n−1) λ1^(−n) [(c′ − n c/λ1) ΔP_n + c ΔP_n′]`.
    ///
    /// The differences `ΔP_n = P_n(x_i) − P_n(x_o)` come from the closed forms of [`wall_p`]
    /// without its logarithm: `atanh x = ½ ln((ρ + c)/ρ)` at each end, so
    /// `Δ atanh = L/2` is the neo-Hookean wall's own logarithm, and with `y = x/(1 − x²)`,
    /// `ΔP2 = ½(Δy − L/2)`, `ΔP3 = ¼ Δ(y/(1 − x²)) − (5/8) Δy + (3/16) L`. At each end
    /// (`x = c/(c + 2ρ)`) one division gives `1/(ρ + c)`, and with `e = c/(4ρ(ρ + c))`:
    /// `y = e(2ρ + c)`, `z = x²/(1 − x²) = e c`, `1/(1 − x²) = 1 + z`, and the chain
    /// `P_n′ x′` is `P2′ x′ = z c′/(2(ρ + c))`, `P3′ x′ = z² c′/(2(ρ + c))`. The closed forms
    /// cancel to `x³` and `x⁵` (where the definition sums the series): their rounding is
    /// `~ε x` in `P_n`, i.e. `~ε c` in `E_Y` — of the order of the rounding of the neo-Hookean
    /// wall's own `T1 = (c/λ1) L` times `C3/C1`, not relative to `E_Y` itself (tests hold it to
    /// the definition by AD at the scale of the neo-Hookean energy, as every wall derivative).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn yeoh_wall_derivatives(
        &self,
        lambda1: f64,
        cc: f64,
        dc: f64,
        log: f64,
        t1: f64,
        dt1: f64,
        k2: f64,
        k3: f64,
    ) -> [f64; 2] {
        let h = &self.hot;
        let inv = 1.0 / lambda1;
        let a = lambda1 * lambda1 - 3.0 + 2.0 * inv;
        let da = 2.0 * lambda1 - 2.0 * inv * inv;
        // Each end: y, y/(1 − x²) and the λ1-derivatives P_n′ x′ without their common factor
        // c′/2.
        let end = |rho: f64, quarter_inv_rho: f64| {
            let inv_rc = 1.0 / (rho + cc);
            let e = cc * inv_rc * quarter_inv_rho;
            let y = e * (rho + rho + cc);
            let z = e * cc;
            let d2 = z * inv_rc;
            [y, y + y * z, d2, z * d2]
        };
        let [yi, y2i, d2i, d3i] = end(h.ri2, h.quarter_inv_ri2);
        let [yo, y2o, d2o, d3o] = end(h.ro2, h.quarter_inv_ro2);
        let dy = yi - yo;
        // 8 ΔP2 and 32 ΔP3/λ1 (T2 = (c/λ1²)·p2, T3 = (c/λ1²)·p3), 8 ΔP2′ x′ and 32 ΔP3′ x′/λ1.
        let p2 = 4.0 * dy - 2.0 * log;
        let p3 = inv * (8.0 * (y2i - y2o) - 20.0 * dy + 6.0 * log);
        let dp2 = 4.0 * dc * (d2i - d2o);
        let dp3 = 16.0 * inv * dc * (d3i - d3o);
        let k3a = k3 * a;
        let g2 = k2 + 3.0 * k3a;
        let h1 = a * (k2 + g2);
        let h0 = a * a * (k2 + k3a);
        // g2 T2 + k3 T3 = (c/λ1²) G and its derivative
        // (c′/λ1²) G + (c/λ1²)(g2 dp2 + k3 dp3) − (c/λ1³)(2 g2 p2 + 3 k3 p3).
        let inv2 = inv * inv;
        let c2 = cc * inv2;
        let g2p2 = g2 * p2;
        let k3p3 = k3 * p3;
        let big_g = g2p2 + k3p3;
        let e = h.wall * h0 + h1 * t1 + c2 * big_g;
        let de = da * (h.wall * h1 + 2.0 * g2 * t1 + 3.0 * k3 * c2 * p2)
            + h1 * dt1
            + dc * inv2 * big_g
            + c2 * (g2 * dp2 + k3 * dp3 - inv * (2.0 * big_g + k3p3));
        [e, de]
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
        let radial = c_inv * log;
        let dradial = (dc - c_inv) * inv * log + c_inv * dlog;
        let mut w = h.energy_scale * ((lambda1 * lambda1 - 3.0 + 2.0 * inv) * h.wall + radial);
        let mut dw = h.energy_scale * ((2.0 * lambda1 - 2.0 * inv * inv) * h.wall + dradial);
        match h.wall_extra {
            WallExtra::None => {}
            WallExtra::Yeoh { k2, k3 } => {
                let [e, de] =
                    self.yeoh_wall_derivatives(lambda1, cc, dc, log, radial, dradial, k2, k3);
                w += e;
                dw += de;
            }
            WallExtra::MooneyRivlin { k01 } => {
                // V1 − U1 = m p (T1 − m² Δ/λ²), m = λ − 1, p = λ + 1; its derivative
                // 2λ T1 + m p T1′ − 2 m² (λ² + λ + 1) Δ/λ³.
                let (m, p) = (lambda1 - 1.0, lambda1 + 1.0);
                let m2_wall = m * m * h.wall * inv * inv;
                let diff = m * p * (radial - m2_wall);
                let ddiff = 2.0 * lambda1 * radial + m * p * dradial
                    - 2.0 * m2_wall * (lambda1 * lambda1 + lambda1 + 1.0) * inv;
                w += k01 * diff;
                dw += k01 * ddiff;
            }
        }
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

/// `P2(x) = ∫₀^x τ²/(1 − τ²)² dτ` and `P3(x) = ∫₀^x τ⁴/(1 − τ²)³ dτ` for `|x| < 1` (the radial
/// integrals of a Yeoh wall, `ChamberGeometry::wall_higher_powers`). Closed forms
/// `P2 = ½(x/(1 − x²) − atanh x)`, `P3 = x/(4(1 − x²)²) − (5/8) x/(1 − x²) + (3/8) atanh x`
/// cancel to `x³/3` and `x⁵/5` near 0, so for `x² < 1/16` the series
/// `P2 = x³ Σ_k (k + 1) x^(2k)/(2k + 3)`, `P3 = x⁵ Σ_k ((k + 1)(k + 2)/2) x^(2k)/(2k + 5)` is
/// used, with as many terms as `|x|` needs (the first omitted term below ~1e-17 relative:
/// 7 terms for `x² < 1/400`, 9 for `x² < 1/100`, 12 for `x² < 0.03`, 16 for `x² < 1/16`),
/// summed as two interleaved Horner chains (the hot path is latency-bound);
/// above, the closed forms lose at most `1.25/x⁴ ≤ 320` ulps.
#[inline(always)]
pub fn wall_p<S: Scalar>(x: S) -> [S; 2] {
    let x2 = x * x;
    let x3 = x2 * x;
    // Typical walls (|x| < 0.05 up to ~10 % stretch) need 7 terms: (1/400)^7 < 1e-18.
    let [s2, s3] = if x2.re() < 0.0025 {
        horner_pair(x2, &WALL_SERIES_7)
    } else if x2.re() < 0.01 {
        // (1/100)^9 · 12 < 2e-17.
        horner_pair(x2, &WALL_SERIES_9)
    } else if x2.re() < 0.03 {
        // 0.03^12 · 12 < 1e-17.
        horner_pair(x2, &WALL_SERIES_12)
    } else if x2.re() < 0.0625 {
        horner_pair(x2, &WALL_SERIES)
    } else {
        let q = (S::one() - x2).recip();
        let xq = x * q;
        // atanh x = ½ ln1p(2x/(1 − x)).
        let atanh = (x * c::<S>(2.0) / (S::one() - x)).ln_1p() * c::<S>(0.5);
        return [
            (xq - atanh) * c::<S>(0.5),
            xq * q * c::<S>(0.25) - xq * c::<S>(0.625) + atanh * c::<S>(0.375),
        ];
    };
    [x3 * s2, x3 * x2 * s3]
}

/// Two series `Σ_(k<N) coef[k][0..2] z^k` by Horner's rule split into its even and odd terms
/// (two independent chains in `z²`, half the latency of one chain; fixed length: unrolled).
#[inline(always)]
fn horner_pair<S: Scalar, const N: usize>(z: S, coef: &[[f64; 2]; N]) -> [S; 2] {
    let z2 = z * z;
    let chain = |top: usize| {
        let mut acc = [c::<S>(coef[top][0]), c::<S>(coef[top][1])];
        let mut k = top;
        while k >= 2 {
            k -= 2;
            acc = [
                acc[0] * z2 + c::<S>(coef[k][0]),
                acc[1] * z2 + c::<S>(coef[k][1]),
            ];
        }
        acc
    };
    let (even, odd) = if N % 2 == 1 {
        (chain(N - 1), chain(N - 2))
    } else {
        (chain(N - 2), chain(N - 1))
    };
    [even[0] + z * odd[0], even[1] + z * odd[1]]
}

const WALL_SERIES_TERMS: usize = 16;

/// `[(k + 1)/(2k + 3), (k + 1)(k + 2)/(2(2k + 5))]`: the series of [`wall_p`]'s `P2/x³` and
/// `P3/x⁵`.
const WALL_SERIES: [[f64; 2]; WALL_SERIES_TERMS] = {
    let mut a = [[0.0; 2]; WALL_SERIES_TERMS];
    let mut k = 0;
    while k < WALL_SERIES_TERMS {
        a[k] = [
            (k + 1) as f64 / (2 * k + 3) as f64,
            ((k + 1) * (k + 2)) as f64 / (2 * (2 * k + 5)) as f64,
        ];
        k += 1;
    }
    a
};

/// The first N terms of [`WALL_SERIES`].
const fn wall_series_head<const N: usize>() -> [[f64; 2]; N] {
    let mut a = [[0.0; 2]; N];
    let mut k = 0;
    while k < N {
        a[k] = WALL_SERIES[k];
        k += 1;
    }
    a
}

const WALL_SERIES_7: [[f64; 2]; 7] = wall_series_head::<7>();
const WALL_SERIES_9: [[f64; 2]; 9] = wall_series_head::<9>();
const WALL_SERIES_12: [[f64; 2]; 12] = wall_series_head::<12>();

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

    fn yeoh(c2_pa: f64, c3_pa: f64) -> Material {
        Material::Yeoh { c2_pa, c3_pa }
    }

    /// `∫ u^n dρ` (ρ = R²) over the wall by Gauss–Legendre quadrature in R of the stretches of a
    /// material ring (independent of the closed form's `u = A + (c²/λ1)/(ρ(ρ + c))`).
    fn wall_powers_by_quadrature(g: &ChamberGeometry, l1: f64) -> [f64; 3] {
        let cc = g.outer_radius_m.powi(2) * (l1 * g.lambda2_sq(l1) - 1.0);
        let (a, b) = (g.inner_radius_m, g.outer_radius_m);
        let mut out = [0.0; 3];
        // Two panels: the integrand is steepest at the lumen.
        let mid = 0.5 * (a + b);
        for (lo, hi) in [(a, mid), (mid, b)] {
            for &(u, w) in &crate::math::gauss_legendre(60) {
                let r0 = 0.5 * (lo + hi) + 0.5 * (hi - lo) * u;
                let lt2 = (r0 * r0 + cc) / (l1 * r0 * r0);
                let lr2 = 1.0 / (l1 * l1 * lt2);
                let i1 = l1 * l1 + lt2 + lr2;
                let f = i1 - 3.0;
                let dw = 0.5 * (hi - lo) * w * 2.0 * r0;
                out[0] += dw * f;
                out[1] += dw * f * f;
                out[2] += dw * f * f * f;
            }
        }
        out
    }

    /// The Yeoh wall's closed form against radial quadrature: each power `∫ u^n dA` and the
    /// energy, braided (two angles) and simplified, from compression to 45 % stretch.
    #[test]
    fn yeoh_wall_powers_match_radial_quadrature() {
        let (c2, c3) = (0.4 * 17324.0, 0.15 * 17324.0);
        for model in [ChamberModel::Braided, ChamberModel::Simplified] {
            for deg in [89.9, 80.7] {
                let g = with_braid(deg, model).with_material(yeoh(c2, c3));
                for l1 in [0.9, 0.97, 1.01, 1.03, 1.2, 1.45] {
                    let want = wall_powers_by_quadrature(&g, l1);
                    let cc = g.c_coef(l1);
                    let log = (cc * g.hot.k / (cc + g.hot.ro2)).ln_1p();
                    let radial = cc / l1 * log;
                    let u1 = (l1 * l1 - 3.0 + 2.0 / l1) * g.hot.wall + radial;
                    let [u2, u3] = g.wall_higher_powers(l1, cc, radial);
                    for (n, (got, want)) in [u1, u2, u3].into_iter().zip(want).enumerate() {
                        assert!(
                            (got - want).abs() <= 1e-12 * want.abs(),
                            "{model:?} {deg}° λ1 = {l1} n = {}: {got} vs {want}",
                            n + 1
                        );
                    }
                    let energy = g.initial_length_m
                        * PI
                        * (17324.0 / 6.0 * want[0] + c2 * want[1] + c3 * want[2]);
                    let got = g.energy(l1);
                    assert!(
                        (got - energy).abs() <= 1e-12 * energy,
                        "{model:?} {deg}° λ1 = {l1}: {got} vs {energy}"
                    );
                    // The higher terms stiffen the wall away from rest.
                    assert!(got > with_braid(deg, model).energy(l1) * (1.0 + 1e-6));
                }
            }
        }
    }

    /// Near rest (c → 0) the series branch of P2, P3 keeps full relative accuracy where the
    /// closed forms cancel; the two branches agree where they meet.
    #[test]
    fn wall_p_series_and_closed_forms_agree() {
        for x in [
            1e-6, -3e-3, 0.05, 0.2, 0.2499, 0.25, 0.2501, -0.2499, -0.25001, 0.3, -0.6,
        ] {
            let [p2, p3] = wall_p(x);
            // Reference: Gauss–Legendre of the integrands on [0, x] (smooth for |x| ≤ 0.6, no
            // cancellation at small x).
            let (mut q2, mut q3) = (0.0, 0.0);
            for &(u, w) in &crate::math::gauss_legendre(60) {
                let t = 0.5 * x * (u + 1.0);
                let d = 1.0 - t * t;
                q2 += 0.5 * x * w * t * t / (d * d);
                q3 += 0.5 * x * w * t.powi(4) / (d * d * d);
            }
            assert!((p2 - q2).abs() <= 2e-14 * q2.abs(), "P2({x}): {p2} vs {q2}");
            assert!((p3 - q3).abs() <= 1e-13 * q3.abs(), "P3({x}): {p3} vs {q3}");
        }
    }

    #[test]
    fn yeoh_wall_with_zero_higher_terms_is_neo_hookean_exactly() {
        for model in [ChamberModel::Braided, ChamberModel::Simplified] {
            let g0 = with_braid(80.7, model);
            let g = g0.with_material(yeoh(0.0, 0.0));
            for l1 in [0.9, 1.0, 1.03, 1.2] {
                assert_eq!(g.energy(l1), g0.energy(l1));
                assert_eq!(
                    g.energy_volume_derivatives(l1),
                    g0.energy_volume_derivatives(l1)
                );
                assert_eq!(g.free_pressure(l1), g0.free_pressure(l1));
            }
        }
    }

    /// A wall material `g` against the neo-Hookean wall `g0` of the same geometry: its f64
    /// closed-form derivative equals AD of its definition (1e-14 / 1e-13 of the energy scale), AD
    /// equals central differences (1e-8), the volume is the neo-Hookean one, and at rest the
    /// energy, slope and stiffness are the neo-Hookean ones.
    fn wall_derivatives_match_ad_and_differences(
        g0: &ChamberGeometry,
        g: &ChamberGeometry,
        model: ChamberModel,
        deg: f64,
    ) {
        let scale = g.youngs_modulus_pa * g.initial_length_m * g.outer_radius_m.powi(2);
        for l1 in [0.9, 1.0, 1.0004, 1.03, 1.1] {
            let [w, dw, v, dv] = g.energy_volume_derivatives(l1);
            let (w_ad, dw_ad) = num_dual::first_derivative(|x| g.energy(x), l1);
            assert!(
                (w - w_ad).abs() <= 1e-14 * scale,
                "{model:?} {deg} {l1}: {w} vs {w_ad}"
            );
            assert!(
                (dw - dw_ad).abs() <= 1e-13 * scale,
                "{model:?} {deg} {l1}: {dw} vs {dw_ad}"
            );
            assert_eq!([v, dv], g0.energy_volume_derivatives(l1)[2..]);
            let step = 1e-6;
            let fd = (g.energy(l1 + step) - g.energy(l1 - step)) / (2.0 * step);
            assert!((fd - dw_ad).abs() <= 1e-8 * scale, "{fd} vs {dw_ad}");
        }
        let (w, dw, d2w) = num_dual::second_derivative(|x| g.energy(x), 1.0f64);
        let (_, dw0, d2w0) = num_dual::second_derivative(|x| g0.energy(x), 1.0f64);
        assert!(w.abs() <= 1e-20 && (dw - dw0).abs() <= 1e-16 * scale);
        assert!((d2w - d2w0).abs() <= 1e-12 * d2w0.abs(), "{d2w} vs {d2w0}");
    }

    /// The f64 closed-form derivative of the Yeoh wall against AD of its definition, and AD
    /// against central differences; at rest the higher terms leave W_C and its first two
    /// derivatives unchanged (u², u³ are of fourth and sixth order in the strain).
    #[test]
    fn yeoh_wall_derivatives_match_ad_and_differences() {
        for model in [ChamberModel::Braided, ChamberModel::Simplified] {
            for deg in [89.9, 80.7, 60.0] {
                let g0 = with_braid(deg, model);
                let g = g0.with_material(yeoh(0.5 * 17324.0, 0.2 * 17324.0));
                wall_derivatives_match_ad_and_differences(&g0, &g, model, deg);
            }
        }
    }

    fn mooney_rivlin(c01_pa: f64) -> Material {
        Material::MooneyRivlin { c01_pa }
    }

    /// The Mooney–Rivlin wall's closed form against radial quadrature of
    /// `C10(I1 − 3) + C01(I2 − 3)`, I2 formed from a material ring's principal stretches
    /// (`λ1⁻² + λ_θ⁻² + λ_r⁻²`, independent of the closed form's `B + λ1 c²/(ρ(ρ + c))`),
    /// braided (two angles) and simplified, from compression to 45 % stretch.
    #[test]
    fn mooney_rivlin_wall_matches_radial_quadrature() {
        let e = 17324.0;
        for c01 in [0.3 * e / 6.0, e / 6.0] {
            for model in [ChamberModel::Braided, ChamberModel::Simplified] {
                for deg in [89.9, 80.7] {
                    let g0 = with_braid(deg, model);
                    let g = g0.with_material(mooney_rivlin(c01));
                    for l1 in [0.9, 0.97, 1.01, 1.03, 1.2, 1.45] {
                        let cc = g.c_coef(l1);
                        let (a, b) = (g.inner_radius_m, g.outer_radius_m);
                        let mid = 0.5 * (a + b);
                        let mut want = 0.0;
                        for (lo, hi) in [(a, mid), (mid, b)] {
                            for &(u, w) in &crate::math::gauss_legendre(60) {
                                let r0 = 0.5 * (lo + hi) + 0.5 * (hi - lo) * u;
                                let lt2 = (r0 * r0 + cc) / (l1 * r0 * r0);
                                let lr2 = 1.0 / (l1 * l1 * lt2);
                                let i1 = l1 * l1 + lt2 + lr2;
                                let i2 = 1.0 / (l1 * l1) + 1.0 / lt2 + 1.0 / lr2;
                                let density = (e / 6.0 - c01) * (i1 - 3.0) + c01 * (i2 - 3.0);
                                want += 0.5 * (hi - lo) * w * density * 2.0 * PI * r0;
                            }
                        }
                        want *= g.initial_length_m;
                        let got = g.energy(l1);
                        assert!(
                            (got - want).abs() <= 1e-12 * want.abs(),
                            "{model:?} {deg}° λ1 = {l1} C01 = {c01}: {got} vs {want}"
                        );
                        // Under axial extension I2 − I1 = (V1 − U1) > 0 in the wall: C01
                        // stiffens it (in compression it softens it).
                        if l1 > 1.02 {
                            assert!(got > g0.energy(l1) * (1.0 + 1e-4), "λ1 = {l1}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn mooney_rivlin_wall_with_zero_c01_is_neo_hookean_exactly() {
        for model in [ChamberModel::Braided, ChamberModel::Simplified] {
            let g0 = with_braid(80.7, model);
            let g = g0.with_material(mooney_rivlin(0.0));
            for l1 in [0.9, 1.0, 1.03, 1.2] {
                assert_eq!(g.energy(l1), g0.energy(l1));
                assert_eq!(
                    g.energy_volume_derivatives(l1),
                    g0.energy_volume_derivatives(l1)
                );
                assert_eq!(g.free_pressure(l1), g0.free_pressure(l1));
            }
        }
    }

    /// The f64 closed-form derivative of the Mooney–Rivlin wall against AD of its definition,
    /// AD against central differences, and at rest the same energy, slope and stiffness as the
    /// neo-Hookean wall of the same E (I1 − 3 and I2 − 3 agree to second order in the strain).
    #[test]
    fn mooney_rivlin_wall_derivatives_match_ad_and_differences() {
        for model in [ChamberModel::Braided, ChamberModel::Simplified] {
            for deg in [89.9, 80.7, 60.0] {
                let g0 = with_braid(deg, model);
                let g = g0.with_material(mooney_rivlin(0.1 * 17324.0));
                wall_derivatives_match_ad_and_differences(&g0, &g, model, deg);
                // Away from rest the free-chamber pressure differs.
                let p = g.free_pressure(1.1).unwrap();
                let p0 = g0.free_pressure(1.1).unwrap();
                assert!((p - p0).abs() > 1e-3 * p0.abs(), "{p} vs {p0}");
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

    /// The Yeoh wall's f64 path forms `ΔP2`, `ΔP3` from the closed forms with the neo-Hookean
    /// logarithm, which cancel to `x³`, `x⁵` near rest, where the definition sums their series:
    /// on a dense grid of stretches, from compression to 45 % and down to 1e-9 from rest, with
    /// C3 up to 5 C1, value and derivative stay within the tolerances of the AD comparison above
    /// (1e-14 and 1e-13 of `E l_i r_oi²`), and the derivative is continuous across rest.
    #[test]
    fn yeoh_wall_f64_path_is_exact_near_rest_and_across_the_stretch_range() {
        let mut stretches: Vec<f64> = (0..=120).map(|i| 0.85 + 0.005 * i as f64).collect();
        for e in [1e-9, 1e-7, 1e-5, 1e-4, 1e-3, 1e-2] {
            stretches.extend([1.0 - e, 1.0 + e]);
        }
        for model in [ChamberModel::Braided, ChamberModel::Simplified] {
            for deg in [89.9, 80.7] {
                let g0 = with_braid(deg, model);
                let scale = g0.youngs_modulus_pa * g0.initial_length_m * g0.outer_radius_m.powi(2);
                for (c2, c3) in [(0.5, 0.2), (0.0, 5.0), (3.0, 0.0), (-0.5, 1.0)] {
                    let c1 = 17324.0 / 6.0;
                    let g = g0.with_material(yeoh(c2 * c1, c3 * c1));
                    for &l1 in &stretches {
                        if !g.in_domain(l1) {
                            continue;
                        }
                        let [w, dw, ..] = g.energy_volume_derivatives(l1);
                        let (w_ad, dw_ad) = num_dual::first_derivative(|x| g.energy(x), l1);
                        assert!(
                            (w - w_ad).abs() <= 1e-14 * scale,
                            "{model:?} {deg} C2 {c2} C3 {c3} λ {l1}: {w} vs {w_ad}"
                        );
                        assert!(
                            (dw - dw_ad).abs() <= 1e-13 * scale,
                            "{model:?} {deg} C2 {c2} C3 {c3} λ {l1}: {dw} vs {dw_ad}"
                        );
                    }
                    // Across rest the slope moves by the stiffness times the step.
                    let (_, _, d2w) = num_dual::second_derivative(|x| g.energy(x), 1.0f64);
                    let below = g.energy_volume_derivatives(1.0 - 1e-9)[1];
                    let above = g.energy_volume_derivatives(1.0 + 1e-9)[1];
                    assert!(
                        ((above - below) / 2e-9 - d2w).abs() <= 1e-6 * d2w.abs(),
                        "{model:?} {deg}: {} vs {d2w}",
                        (above - below) / 2e-9
                    );
                }
            }
        }
    }
}
