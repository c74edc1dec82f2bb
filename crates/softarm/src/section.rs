//! The module's cross-section Ω (MODEL.md §3): the annulus `r_Si ≤ |P| ≤ r_So` minus every chamber
//! disc, and the ways of integrating the Rivlin strain-energy density over it.
//!
//! * **Closed** (full-disc subtraction): `∫_Ω = J(0, r_So) − J(0, r_Si) − Σ_j J(x0_j, r_oi)`, valid
//!   when the holes lie inside the annulus and are disjoint.
//! * **Chord** (always valid): the integral over the true section (holes clipped to the body, their
//!   union). The integrand is affine in η = a·P apart from `1/(λ1(λ1 + 2η))`; that term is
//!   integrated numerically in two independent ways:
//!   - the **boundary rule**, used by the model: by the divergence theorem with
//!     `G = P φ(b·P/λ1)/λ1`, `φ(ε) = (ε − ln(1+ε))/ε²`, the area integral becomes a smooth line
//!     integral over the circular arcs of ∂Ω (Gauss–Legendre per arc). ~4× cheaper than slicing.
//!   - the **slice rule**, the cross-check: Ω sliced along the fixed X axis; each slice is a union
//!     of Z-intervals whose integral is exact (`atanh`), and X is integrated by Gauss–Legendre on
//!     the pieces between breakpoints (circle extents and circle–circle intersections) after
//!     `X = m − h cos t`, which makes the square-root ends of the chords smooth — MODEL.md's chord
//!     method, in a fixed direction.
//!
//!   Both work in fixed section coordinates, not along the Rivlin abscissa, so they do not depend
//!   on the bending direction φ, which is undefined at the straight pose: values and all
//!   derivatives stay exact at θ = 0. They agree with each other and with the closed section to
//!   ~1e-14 (tests), degrading near the fold limit `κ r_So → λ1/2`, where the pole of
//!   `1/(λ1 + 2η)` approaches the section (1e-9 at 97 % of the limit).
//!
//! The geometry and the quadrature nodes are f64 constants computed once per module.

use crate::math::{
    atanh_c, atanh_c_taylor, atanh_c_taylor0, atanh_c_taylor1, gauss_legendre, Scalar,
};
use crate::robot::SectionMode;
use std::f64::consts::PI;

/// A disc in the section plane: centre `(X, Z)` \[m\] in the module frame, radius \[m\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disc {
    /// Centre `(X, Z)` \[m\].
    pub centre_m: [f64; 2],
    /// Radius \[m\].
    pub radius_m: f64,
}

/// Gauss points per piece of the chord quadrature. Pieces are bisected until the rule agrees with
/// its bisection to ~1e-16 of r_So² on probe integrals (`chord_stations`); the closed and chord sections
/// then agree to ≤ 1e-14 relative (tested in `body`).
pub const CHORD_POINTS_PER_PIECE: usize = 16;

/// The slice rule's stations, and their intervals flattened for the hot loop:
/// (X, weight, z_mid, half-width).
#[derive(Debug, Clone, PartialEq)]
struct SliceRule {
    stations: Vec<Station>,
    cells: Vec<[f64; 4]>,
}

/// One X-station of the chord quadrature: weight (dX-measure), abscissa, and the Z-intervals of Ω.
#[derive(Debug, Clone, PartialEq)]
struct Station {
    x: f64,
    weight: f64,
    /// `(z_mid, half_width)` of each interval.
    intervals: Vec<(f64, f64)>,
}

/// The cross-section of one module: geometry and the resolved integration mode.
#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    /// `r_So` \[m\].
    pub outer_radius_m: f64,
    /// `r_Si` \[m\] (0 = solid).
    pub passage_radius_m: f64,
    /// Chamber discs (radius `r_oi`, centre `c_j`).
    pub holes: Vec<Disc>,
    /// `Closed` or `Chord` (never `Auto`).
    pub mode: SectionMode,
    /// True area of Ω \[m²\].
    pub area_m2: f64,
    /// First moment `∫_Ω (X, Z) dA` \[m³\].
    pub first_moment_m3: [f64; 2],
    /// The slice rule (cross-check only): built on first use.
    slices: std::sync::OnceLock<SliceRule>,
    /// Boundary quadrature of ∂Ω: (X, Z, weight = w·(P·n)·ds).
    boundary: Vec<[f64; 3]>,
}

/// What validation of a section found.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SectionFindings {
    /// Fatal problems (the section cannot be used as requested).
    pub errors: Vec<String>,
    /// Worth knowing, not fatal.
    pub warnings: Vec<String>,
}

const TOUCH_TOL: f64 = 1e-9; // relative: distances this close to tangency count as touching

impl Section {
    /// Builds and checks a section (MODEL.md §7). `requested = Auto` resolves to `Closed` when the
    /// holes lie inside the annulus and are disjoint, else to `Chord`.
    ///
    /// Radii must already be known positive (`r_So > 0`, `0 ≤ r_Si < r_So`, hole radii > 0).
    pub fn new(
        outer_radius_m: f64,
        passage_radius_m: f64,
        holes: Vec<Disc>,
        requested: SectionMode,
    ) -> (Option<Section>, SectionFindings) {
        let mut f = SectionFindings::default();
        let ro = outer_radius_m;
        let ri = passage_radius_m;
        let mut closed_ok = true;
        for (j, h) in holes.iter().enumerate() {
            let d = h.centre_m[0].hypot(h.centre_m[1]);
            let r = h.radius_m;
            let name = format!("chamber {}", j + 1);
            if d - r >= ro * (1.0 - TOUCH_TOL) {
                f.errors.push(format!(
                    "{name}: the chamber disc (axis at {:.4} mm, outer radius {:.4} mm) lies outside the body (outer radius {:.4} mm)",
                    d * 1e3, r * 1e3, ro * 1e3
                ));
                continue;
            }
            if d + r > ro * (1.0 + TOUCH_TOL) {
                closed_ok = false;
                f.warnings.push(format!(
                    "{name}: the chamber disc protrudes from the body by {:.4} mm (axis radius + chamber outer radius = {:.4} mm > body outer radius {:.4} mm)",
                    (d + r - ro) * 1e3, (d + r) * 1e3, ro * 1e3
                ));
            } else if d + r > ro * (1.0 - TOUCH_TOL) {
                f.warnings.push(format!(
                    "{name}: the chamber disc touches the body's outer surface"
                ));
            }
            if ri > 0.0 {
                if d - r < ri * (1.0 - TOUCH_TOL) {
                    closed_ok = false;
                    f.warnings.push(format!(
                        "{name}: the chamber disc cuts the central passage (axis radius − chamber outer radius = {:.4} mm < passage radius {:.4} mm)",
                        (d - r) * 1e3, ri * 1e3
                    ));
                } else if d - r < ri * (1.0 + TOUCH_TOL) {
                    f.warnings.push(format!(
                        "{name}: the chamber disc touches the central passage"
                    ));
                }
            } else if d < r {
                closed_ok = false;
                f.warnings
                    .push(format!("{name}: the chamber disc covers the module axis"));
            }
            for (k, g) in holes.iter().enumerate().skip(j + 1) {
                let dist = (h.centre_m[0] - g.centre_m[0]).hypot(h.centre_m[1] - g.centre_m[1]);
                let sum = r + g.radius_m;
                if dist < sum * (1.0 - TOUCH_TOL) {
                    closed_ok = false;
                    f.warnings.push(format!(
                        "chambers {} and {}: the discs overlap (centre distance {:.4} mm < sum of outer radii {:.4} mm)",
                        j + 1, k + 1, dist * 1e3, sum * 1e3
                    ));
                } else if dist < sum * (1.0 + TOUCH_TOL) {
                    f.warnings
                        .push(format!("chambers {} and {}: the discs touch", j + 1, k + 1));
                }
            }
        }
        let mode = match requested {
            SectionMode::Closed if !closed_ok => {
                f.errors.push(
                    "section = \"closed\" needs every chamber disc inside the annulus and the discs disjoint; use \"chord\" or \"auto\"".into(),
                );
                return (None, f);
            }
            SectionMode::Closed => SectionMode::Closed,
            SectionMode::Chord => SectionMode::Chord,
            SectionMode::Auto if closed_ok => SectionMode::Closed,
            SectionMode::Auto => SectionMode::Chord,
        };
        if !f.errors.is_empty() {
            return (None, f);
        }
        let (boundary, b_area, b_moment) = boundary_nodes(ro, ri, &holes, BOUNDARY_POINTS_PER_ARC);
        // Closed: the exact area and first moment of the discs (the closed form stays independent
        // of the quadratures). Chord: those of the boundary rule that evaluates it, so that the
        // straight pose cancels to rounding.
        let (area_m2, first_moment_m3) = if mode == SectionMode::Closed {
            let mut area = PI * (ro * ro - ri * ri);
            let mut m1 = [0.0, 0.0];
            for h in &holes {
                let a = PI * h.radius_m * h.radius_m;
                area -= a;
                m1[0] -= a * h.centre_m[0];
                m1[1] -= a * h.centre_m[1];
            }
            (area, m1)
        } else {
            (b_area, b_moment)
        };
        let section = Section {
            outer_radius_m: ro,
            passage_radius_m: ri,
            holes,
            mode,
            area_m2,
            first_moment_m3,
            boundary,
            slices: std::sync::OnceLock::new(),
        };
        (Some(section), f)
    }

    /// `∫_Ω dA / (λ1 + 2 a·P)` \[m²\] by the section's resolved mode: the closed form of the discs
    /// ([`closed_inverse_integral`](Self::closed_inverse_integral)) or the boundary rule
    /// ([`chord_inverse_integral`](Self::chord_inverse_integral)).
    pub fn inverse_integral<S: Scalar>(&self, lambda1: S, a: [S; 2]) -> S {
        match self.mode {
            SectionMode::Chord => self.chord_inverse_integral(lambda1, a),
            SectionMode::Closed | SectionMode::Auto => self.closed_inverse_integral(lambda1, a),
        }
    }

    /// `∫_Ω dA / (λ1 + 2 a·P)` by full-disc subtraction: each disc (centre c, radius R)
    /// contributes `±2πR² t`, `t = 1/(u + √(u² − 4R²κ²))`, `u = λ1 + 2 a·c`, `κ² = |a|²` — the
    /// last term of MODEL.md's `J(x0, R)`. As a function of `y = (λ1, a_X, a_Z)` its value,
    /// gradient and Hessian come from closed-form derivatives of t in (u, κ²) (f64) and are lifted
    /// once, like the chord rules. Valid for the closed section only (disjoint interior holes).
    pub fn closed_inverse_integral<S: Scalar>(&self, lambda1: S, a: [S; 2]) -> S {
        if S::NDERIV == 0 || S::NDERIV > 2 {
            return self.closed_inverse_integral_direct(lambda1, a);
        }
        let y = [lambda1.re(), a[0].re(), a[1].re()];
        self.closed_inverse_taylor(y, S::NDERIV).lift(lambda1, a, y)
    }

    /// Value, gradient and (for `order` ≥ 2) Hessian in y of
    /// [`closed_inverse_integral`](Self::closed_inverse_integral), in f64.
    pub fn closed_inverse_taylor(&self, y: [f64; 3], order: usize) -> Taylor3 {
        let second = order >= 2;
        let k2 = y[1] * y[1] + y[2] * y[2];
        let dk = [0.0, 2.0 * y[1], 2.0 * y[2]];
        let (mut k0, mut g, mut h) = (0.0, [0.0; 3], [0.0; 6]);
        let mut add = |sign: f64, centre: [f64; 2], r: f64| {
            let wgt = sign * 2.0 * PI * r * r;
            let cr = 4.0 * r * r;
            let u = y[0] + 2.0 * (y[1] * centre[0] + y[2] * centre[1]);
            let d = (u * u - cr * k2).sqrt();
            let t = 1.0 / (u + d);
            k0 += wgt * t;
            let du = [1.0, 2.0 * centre[0], 2.0 * centre[1]];
            // t_u = −t/D, t_k = c t²/(2D); t_uu = 1/D³, t_uk = −(c t/(2D²))(t + 1/D),
            // t_kk = (c² t²/(2D²))(t + 1/(2D)).
            let t_u = -t / d;
            let t_k = cr * t * t / (2.0 * d);
            for i in 0..3 {
                g[i] += wgt * (t_u * du[i] + t_k * dk[i]);
            }
            if !second {
                return;
            }
            let t_uu = 1.0 / (d * d * d);
            let t_uk = -(cr * t / (2.0 * d * d)) * (t + 1.0 / d);
            let t_kk = (cr * cr * t * t / (2.0 * d * d)) * (t + 0.5 / d);
            let mut idx = 0;
            for i in 0..3 {
                for j in i..3 {
                    let d2k = if i == j && i > 0 { 2.0 } else { 0.0 };
                    h[idx] += wgt
                        * (t_uu * du[i] * du[j]
                            + t_uk * (du[i] * dk[j] + dk[i] * du[j])
                            + t_kk * dk[i] * dk[j]
                            + t_k * d2k);
                    idx += 1;
                }
            }
        };
        add(1.0, [0.0, 0.0], self.outer_radius_m);
        if self.passage_radius_m > 0.0 {
            add(-1.0, [0.0, 0.0], self.passage_radius_m);
        }
        for hole in &self.holes {
            add(-1.0, hole.centre_m, hole.radius_m);
        }
        Taylor3 {
            value: k0,
            grad: g,
            hess: h,
            order: order.min(2),
        }
    }

    /// [`inverse_integral`](Self::inverse_integral) as f64 value, gradient and Hessian in
    /// `y = (λ1, a_X, a_Z)`.
    pub fn inverse_taylor(&self, y: [f64; 3], order: usize) -> Taylor3 {
        match self.mode {
            SectionMode::Chord => self.chord_inverse_taylor(y, order),
            SectionMode::Closed | SectionMode::Auto => self.closed_inverse_taylor(y, order),
        }
    }

    /// [`closed_inverse_integral`](Self::closed_inverse_integral) with the scalar type carried
    /// through every operation (any derivative order; the reference in tests).
    pub fn closed_inverse_integral_direct<S: Scalar>(&self, lambda1: S, a: [S; 2]) -> S {
        let kappa_sq = a[0] * a[0] + a[1] * a[1];
        let term = |u: S, r: f64| {
            let d = (u * u - kappa_sq * S::from(4.0 * r * r)).sqrt();
            (u + d).recip() * S::from(2.0 * PI * r * r)
        };
        let mut t = term(lambda1, self.outer_radius_m);
        if self.passage_radius_m > 0.0 {
            t -= term(lambda1, self.passage_radius_m);
        }
        for h in &self.holes {
            let eta0 = a[0] * S::from(h.centre_m[0]) + a[1] * S::from(h.centre_m[1]);
            t -= term(lambda1 + eta0 * S::from(2.0), h.radius_m);
        }
        t
    }

    /// `∫_Ω dA / (λ1 + 2 a·P)` by the boundary rule (the evaluation used by the model).
    ///
    /// With `G = P φ(b·P/λ1)/λ1`, `b = 2a`, `φ(ε) = (ε − ln(1 + ε))/ε²` (analytic at 0), `div G =
    /// 1/(λ1 + b·P)`, so by the divergence theorem the area integral is `∮_∂Ω (P·n) φ(ε)/λ1 ds`: a
    /// smooth integrand on the circular arcs of ∂Ω, integrated by Gauss–Legendre per arc. Value,
    /// gradient and Hessian in `y = (λ1, a_X, a_Z)` are accumulated in f64 (closed-form
    /// derivatives of φ) and lifted once, like [`chord_inverse_integral_slices`](Self::chord_inverse_integral_slices),
    /// which is the independent cross-check (tests compare the two and the closed section).
    pub fn chord_inverse_integral<S: Scalar>(&self, lambda1: S, a: [S; 2]) -> S {
        if S::NDERIV > 2 {
            return self.chord_inverse_integral_direct(lambda1, a);
        }
        let y = [lambda1.re(), a[0].re(), a[1].re()];
        self.chord_inverse_taylor(y, S::NDERIV).lift(lambda1, a, y)
    }

    /// Value, gradient and (for `order` ≥ 2) Hessian in `y = (λ1, a_X, a_Z)` of the boundary rule
    /// of [`chord_inverse_integral`](Self::chord_inverse_integral), in f64.
    pub fn chord_inverse_taylor(&self, y: [f64; 3], order: usize) -> Taylor3 {
        let inv = 1.0 / y[0];
        let (bx, bz) = (2.0 * y[1] * inv, 2.0 * y[2] * inv); // b/λ1
        let (k0, g, h);
        match order {
            0 => {
                let sum: f64 = self
                    .boundary
                    .iter()
                    .map(|&[x, z, w]| w * phi_log0(bx * x + bz * z))
                    .sum();
                return Taylor3 {
                    value: sum * inv,
                    grad: [0.0; 3],
                    hess: [0.0; 6],
                    order: 0,
                };
            }
            1 => {
                // F = φ/α; F_α = −(φ + εφ′)/α²; F_b = φ′ P/α² (∂/∂a = 2 ∂/∂b).
                let (mut s0, mut sa, mut sx, mut sz) = (0.0, 0.0, 0.0, 0.0);
                for &[x, z, w] in &self.boundary {
                    let e = bx * x + bz * z;
                    let (f0, f1, _) = phi_log1(e);
                    s0 += w * f0;
                    sa += w * (f0 + e * f1);
                    sx += w * f1 * x;
                    sz += w * f1 * z;
                }
                k0 = s0 * inv;
                g = [-sa * inv * inv, 2.0 * sx * inv * inv, 2.0 * sz * inv * inv];
                h = [0.0; 6];
            }
            _ => {
                let mut acc = [0.0f64; 10];
                for &[x, z, w] in &self.boundary {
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
                let (i2, i3) = (inv * inv, inv * inv * inv);
                k0 = acc[0] * inv;
                g = [-acc[1] * i2, 2.0 * acc[2] * i2, 2.0 * acc[3] * i2];
                // F_αα, 2F_αb, 4F_bb with F_αα = (2φ + 4εφ′ + ε²φ″)/α³, F_αb = −P(εφ″ + 2φ′)/α³,
                // F_bb = φ″ P Pᵀ/α³.
                h = [
                    acc[4] * i3,
                    -2.0 * acc[5] * i3,
                    -2.0 * acc[6] * i3,
                    4.0 * acc[7] * i3,
                    4.0 * acc[8] * i3,
                    4.0 * acc[9] * i3,
                ];
            }
        }
        Taylor3 {
            value: k0,
            grad: g,
            hess: h,
            order: order.min(2),
        }
    }

    /// `∫_Ω dA / (λ1 + 2 a·P)` by the chord quadrature (exact in Z, Gauss in X), where
    /// `a = (a_X, a_Z)` \[1/m\] is the gradient of η = κx over the section.
    ///
    /// The integral is a function of the three numbers `y = (λ1, a_X, a_Z)`: its value, gradient
    /// and Hessian in y are accumulated in f64 over the stations (closed-form derivatives of each
    /// interval's integral) and lifted to the scalar type once by its second-order Taylor
    /// expansion — exact for every scalar up to second order, and 4–10× faster than carrying dual
    /// numbers through every station.
    pub fn chord_inverse_integral_slices<S: Scalar>(&self, lambda1: S, a: [S; 2]) -> S {
        if S::NDERIV > 2 {
            return self.chord_inverse_integral_direct(lambda1, a);
        }
        let y = [lambda1.re(), a[0].re(), a[1].re()];
        let order = S::NDERIV;
        let (mut k0, mut g, mut h) = (0.0, [0.0; 3], [0.0; 6]);
        match order {
            0 => {
                for &[x, wt, zm, hw] in &self.slice_rule().cells {
                    let inv = 1.0 / (y[0] + 2.0 * (y[1] * x + y[2] * zm));
                    let u = 2.0 * hw * y[2] * inv;
                    k0 += wt * 2.0 * hw * inv * atanh_c_taylor0(u * u);
                }
            }
            1 => {
                for &[x, wt, zm, hw] in &self.slice_rule().cells {
                    let inv = 1.0 / (y[0] + 2.0 * (y[1] * x + y[2] * zm));
                    let c2h = 2.0 * hw * inv;
                    let u = c2h * y[2];
                    let w = u * u;
                    let (t0, t1) = atanh_c_taylor1(w);
                    k0 += wt * c2h * t0;
                    // ∂I/∂D and ∂I/∂a for I(D, a) = (2h/D) T(w), w = (2ha/D)².
                    let i_d = -wt * c2h * inv * (t0 + 2.0 * w * t1);
                    let i_a = wt * 16.0 * hw * hw * hw * inv * inv * inv * y[2] * t1;
                    g[0] += i_d;
                    g[1] += i_d * 2.0 * x;
                    g[2] += i_d * 2.0 * zm + i_a;
                }
            }
            _ => {
                for &[x, wt, zm, hw] in &self.slice_rule().cells {
                    let inv = 1.0 / (y[0] + 2.0 * (y[1] * x + y[2] * zm));
                    let c2h = 2.0 * hw * inv;
                    let u = c2h * y[2];
                    let w = u * u;
                    let (t0, t1, t2) = atanh_c_taylor(w);
                    k0 += wt * c2h * t0;
                    let i_d = -wt * c2h * inv * (t0 + 2.0 * w * t1);
                    let h3 = wt * 16.0 * hw * hw * hw * inv * inv * inv;
                    let i_a = h3 * y[2] * t1;
                    let cv = [1.0, 2.0 * x, 2.0 * zm];
                    g[0] += i_d;
                    g[1] += i_d * cv[1];
                    g[2] += i_d * cv[2] + i_a;
                    let i_dd =
                        wt * 4.0 * hw * inv * inv * inv * (t0 + 5.0 * w * t1 + 2.0 * w * w * t2);
                    let i_da = -h3 * inv * y[2] * (3.0 * t1 + 2.0 * w * t2);
                    let i_aa = h3 * (t1 + 2.0 * w * t2);
                    // H = I_DD c cᵀ + I_Da (c e3ᵀ + e3 cᵀ) + I_aa e3 e3ᵀ, upper triangle (00 01 02 11 12 22).
                    h[0] += i_dd;
                    h[1] += i_dd * cv[1];
                    h[2] += i_dd * cv[2] + i_da;
                    h[3] += i_dd * cv[1] * cv[1];
                    h[4] += i_dd * cv[1] * cv[2] + i_da * cv[1];
                    h[5] += i_dd * cv[2] * cv[2] + 2.0 * i_da * cv[2] + i_aa;
                }
            }
        }
        Taylor3 {
            value: k0,
            grad: g,
            hess: h,
            order,
        }
        .lift(lambda1, a, y)
    }

    /// The same integral with the scalar type carried through every station (any derivative
    /// order; the reference for [`chord_inverse_integral`](Self::chord_inverse_integral)).
    pub fn chord_inverse_integral_direct<S: Scalar>(&self, lambda1: S, a: [S; 2]) -> S {
        let two = S::from(2.0);
        let ax2 = a[0] * two;
        let az = a[1];
        let mut total = S::zero();
        for st in &self.slice_rule().stations {
            let base = lambda1 + ax2 * S::from(st.x);
            let mut slice = S::zero();
            for &(zm, h) in &st.intervals {
                // ∫_{zm−h}^{zm+h} dZ/(Dm + 2 a_Z (Z − zm)) = (2h/Dm)·atanh(u)/u, u = 2 a_Z h / Dm.
                let dm = base + az * S::from(2.0 * zm);
                let inv = dm.recip();
                let u = az * S::from(2.0 * h) * inv;
                slice += inv * S::from(2.0 * h) * atanh_c(u * u);
            }
            total += slice * S::from(st.weight);
        }
        total
    }

    fn slice_rule(&self) -> &SliceRule {
        self.slices.get_or_init(|| {
            let stations = chord_stations(
                self.outer_radius_m,
                self.passage_radius_m,
                &self.holes,
                CHORD_POINTS_PER_PIECE,
            );
            let cells = stations
                .iter()
                .flat_map(|st| {
                    st.intervals
                        .iter()
                        .map(move |&(zm, h)| [st.x, st.weight, zm, h])
                })
                .collect();
            SliceRule { stations, cells }
        })
    }

    /// Area of Ω by the slice rule \[m²\] (a cross-check of `area_m2`).
    pub fn slice_area_m2(&self) -> f64 {
        self.slice_rule()
            .cells
            .iter()
            .map(|c| c[1] * 2.0 * c[3])
            .sum()
    }

    /// Number of boundary-rule nodes.
    pub fn boundary_node_count(&self) -> usize {
        self.boundary.len()
    }

    /// Number of (station, interval) cells of the chord quadrature.
    pub fn cell_count(&self) -> usize {
        self.slice_rule().cells.len()
    }

    /// Number of quadrature stations (for diagnostics and benchmarks).
    pub fn station_count(&self) -> usize {
        self.slice_rule().stations.len()
    }
}

/// A function of `y = (λ1, a_X, a_Z)` known at a point by its value, gradient and
/// upper-triangular Hessian (entries 00 01 02 11 12 22; zero when `order` < 2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Taylor3 {
    /// Value.
    pub value: f64,
    /// Gradient.
    pub grad: [f64; 3],
    /// Hessian, upper triangle row by row.
    pub hess: [f64; 6],
    /// Highest derivative order held (0, 1 or 2).
    pub order: usize,
}

impl Taylor3 {
    /// Lift by the input vector itself: `f + g·δ + ½ δᵀHδ`, `δ = x − x0` (see [`lift`](Self::lift)).
    pub fn lift_vec<S: Scalar>(&self, x: &crate::math::Vec3<S>, x0: [f64; 3]) -> S {
        self.lift(x[0], [x[1], x[2]], x0)
    }

    /// Hessian entry (i, j) of the upper-triangular storage.
    pub fn h(&self, i: usize, j: usize) -> f64 {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        self.hess[[0, 1, 2, 3, 4, 5][match (i, j) {
            (0, 0) => 0,
            (0, 1) => 1,
            (0, 2) => 2,
            (1, 1) => 3,
            (1, 2) => 4,
            _ => 5,
        }]]
    }

    /// Second-order Taylor lift to the scalar type: `f + g·δ + ½ δᵀHδ` with `δ = x − x.re()`, exact
    /// for every scalar up to second order (`x = (λ1, a_X, a_Z)` evaluated at `y`).
    pub fn lift<S: Scalar>(&self, lambda1: S, a: [S; 2], y: [f64; 3]) -> S {
        if self.order == 0 {
            return S::from(self.value);
        }
        let (g, h) = (self.grad, self.hess);
        let d = [
            lambda1 - S::from(y[0]),
            a[0] - S::from(y[1]),
            a[1] - S::from(y[2]),
        ];
        let mut out = S::from(self.value);
        for i in 0..3 {
            out += d[i] * S::from(g[i]);
        }
        if self.order >= 2 {
            let half = |x: f64| S::from(0.5 * x);
            out += d[0] * (d[0] * half(h[0]) + d[1] * S::from(h[1]) + d[2] * S::from(h[2]))
                + d[1] * (d[1] * half(h[3]) + d[2] * S::from(h[4]))
                + d[2] * d[2] * half(h[5]);
        }
        out
    }
}

/// Gauss points per boundary arc (arcs are split to at most a quarter turn).
pub const BOUNDARY_POINTS_PER_ARC: usize = 20;

/// Coefficients of `φ(ε) = Σ c_k ε^k`, `c_k = (−1)^k/(k + 2)`, and of φ′ and φ″.
const PHI: [f64; 20] = {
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

/// Horner on the first `n` coefficients.
#[inline(always)]
fn horner_n(x: f64, coef: &[f64], n: usize) -> f64 {
    let mut acc = 0.0;
    for &c in coef[..n].iter().rev() {
        acc = acc * x + c;
    }
    acc
}

/// Series length for |ε|: the omitted terms stay below ~1e-18 (k² times that for φ″).
#[inline(always)]
fn phi_terms(e: f64) -> usize {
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
fn phi_log(e: f64) -> (f64, f64, f64) {
    if e.abs() < 0.1 {
        let n = phi_terms(e);
        (
            horner_n(e, &PHI, n),
            horner_n(e, &PHI_D1, n),
            horner_n(e, &PHI_D2, n),
        )
    } else {
        let w = 1.0 / (1.0 + e);
        let f0 = (e - e.ln_1p()) / (e * e);
        let f1 = (w - 2.0 * f0) / e;
        let f2 = -(w * w + 3.0 * f1) / e;
        (f0, f1, f2)
    }
}

/// `φ` alone.
#[inline]
fn phi_log0(e: f64) -> f64 {
    if e.abs() < 0.1 {
        horner_n(e, &PHI, phi_terms(e))
    } else {
        (e - e.ln_1p()) / (e * e)
    }
}

/// `φ` and `φ′` (the third entry unused), cheaper than [`phi_log`].
#[inline]
fn phi_log1(e: f64) -> (f64, f64, f64) {
    if e.abs() < 0.1 {
        let n = phi_terms(e);
        (horner_n(e, &PHI, n), horner_n(e, &PHI_D1, n), 0.0)
    } else {
        let f0 = (e - e.ln_1p()) / (e * e);
        (f0, (1.0 / (1.0 + e) - 2.0 * f0) / e, 0.0)
    }
}

/// The circular arcs of ∂Ω and their Gauss nodes `(X, Z, w (P·n) ds)`, with the area and first
/// moment of Ω by the same rule (`A = ½∮P·n ds`, `∫X dA = ∮ X²/2 n_X ds`, `∫Z dA = ∮ Z²/2 n_Z ds`).
///
/// Every circle (outer, passage, holes) is cut at its intersections with the others; a sub-arc
/// belongs to ∂Ω when its midpoint lies on the closure of Ω and on no other hole — which also
/// handles overlapping and protruding holes. Normals point out of Ω: outwards on the outer circle,
/// into the hole on the passage and the chambers.
fn boundary_nodes(ro: f64, ri: f64, holes: &[Disc], n: usize) -> (Vec<[f64; 3]>, f64, [f64; 2]) {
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
    let rule = gauss_legendre(n);
    let (mut nodes, mut area, mut m1) = (Vec::new(), 0.0, [0.0, 0.0]);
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
        let arcs: Vec<(f64, f64)> = if cuts.is_empty() {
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
        for (a, b) in arcs {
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
            if !on_boundary || b - a <= 0.0 {
                continue;
            }
            let mut push = |t: f64, wt: f64| {
                let (ct, st) = (t.cos(), t.sin());
                let (x, z) = (cx + r * ct, cz + r * st);
                let ds = wt * r;
                let (nx, nz) = (sign * ct, sign * st);
                let pn = x * nx + z * nz;
                nodes.push([x, z, ds * pn]);
                area += 0.5 * ds * pn;
                m1[0] += 0.5 * ds * x * x * nx;
                m1[1] += 0.5 * ds * z * z * nz;
            };
            // A whole circle lying well inside the body (the passage, interior holes): the
            // integrand is periodic and analytic, so the trapezoidal rule converges like ρ^N with
            // ρ = max|P|/r_So ≥ max|ε| (at the fold limit); take N for 1e-17.
            let rho = (cx.hypot(cz) + r) / ro;
            if cuts.is_empty() && i != 0 && rho < 0.6 {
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

/// Builds the X-stations of the chord quadrature with `n` Gauss points per piece.
fn chord_stations(ro: f64, ri: f64, holes: &[Disc], n: usize) -> Vec<Station> {
    // All circles: outer, passage, holes.
    let mut circles: Vec<Disc> = vec![Disc {
        centre_m: [0.0, 0.0],
        radius_m: ro,
    }];
    if ri > 0.0 {
        circles.push(Disc {
            centre_m: [0.0, 0.0],
            radius_m: ri,
        });
    }
    circles.extend_from_slice(holes);
    let mut breaks: Vec<f64> = vec![-ro, ro];
    for c in &circles {
        breaks.push(c.centre_m[0] - c.radius_m);
        breaks.push(c.centre_m[0] + c.radius_m);
    }
    for (i, a) in circles.iter().enumerate() {
        for b in &circles[i + 1..] {
            for x in intersection_abscissae(a, b) {
                breaks.push(x);
            }
        }
    }
    breaks.retain(|x| x.is_finite() && *x >= -ro && *x <= ro);
    breaks.sort_by(f64::total_cmp);
    breaks.dedup_by(|a, b| (*a - *b).abs() <= 1e-13 * ro);

    let rule = gauss_legendre(n);
    let mut out = Vec::with_capacity(n * breaks.len());
    // A chord's square-root branch point just beyond a piece end (the far extent of a circle that
    // spans the piece) slows Gauss convergence; such pieces are bisected until the rule agrees with
    // its bisection on probe integrands (area and second moments of Ω).
    let scale = ro.powi(2);
    for w in breaks.windows(2) {
        let mut todo = vec![(w[0], w[1], 0u32)];
        while let Some((a, b, depth)) = todo.pop() {
            if b - a <= 0.0 {
                continue;
            }
            let whole = piece_stations(a, b, ro, ri, holes, &rule);
            let mid = 0.5 * (a + b);
            let halves: Vec<Station> = piece_stations(a, mid, ro, ri, holes, &rule)
                .into_iter()
                .chain(piece_stations(mid, b, ro, ri, holes, &rule))
                .collect();
            let (pw, ph) = (probe(&whole, scale), probe(&halves, scale));
            let err = pw
                .iter()
                .zip(&ph)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            if err <= 1e-16 * scale || depth >= 20 {
                out.extend(whole);
            } else {
                todo.push((a, mid, depth + 1));
                todo.push((mid, b, depth + 1));
            }
        }
    }
    out
}

/// Probe integrals of a set of stations: `∫dA`, `∫X² dA / r_So²`, `∫Z² dA / r_So²`.
fn probe(stations: &[Station], scale: f64) -> [f64; 3] {
    let mut p = [0.0; 3];
    for s in stations {
        for &(m, h) in &s.intervals {
            p[0] += s.weight * 2.0 * h;
            p[1] += s.weight * 2.0 * h * s.x * s.x / scale;
            p[2] += s.weight * (2.0 * h * m * m + 2.0 * h.powi(3) / 3.0) / scale;
        }
    }
    p
}

/// Stations of one piece `[a, b]` with the substitution `X = m − h cos t`.
fn piece_stations(
    a: f64,
    b: f64,
    ro: f64,
    ri: f64,
    holes: &[Disc],
    rule: &[(f64, f64)],
) -> Vec<Station> {
    let (m, h) = (0.5 * (a + b), 0.5 * (b - a));
    let mut out = Vec::with_capacity(rule.len());
    for &(u, wu) in rule {
        // t ∈ (0, π): X = m − h cos t, dX = h sin t dt, dt = (π/2) du.
        let t = 0.5 * std::f64::consts::PI * (u + 1.0);
        let x = m - h * t.cos();
        let weight = wu * 0.5 * std::f64::consts::PI * h * t.sin();
        let intervals = slice_intervals(x, ro, ri, holes);
        if !intervals.is_empty() {
            out.push(Station {
                x,
                weight,
                intervals,
            });
        }
    }
    out
}

/// X-coordinates of the intersection points of two circles (none, one or two).
fn intersection_abscissae(a: &Disc, b: &Disc) -> Vec<f64> {
    let dx = b.centre_m[0] - a.centre_m[0];
    let dz = b.centre_m[1] - a.centre_m[1];
    let d2 = dx * dx + dz * dz;
    if d2 == 0.0 {
        return vec![];
    }
    let d = d2.sqrt();
    let (ra, rb) = (a.radius_m, b.radius_m);
    if d > ra + rb || d < (ra - rb).abs() {
        return vec![];
    }
    let along = (d2 + ra * ra - rb * rb) / (2.0 * d);
    let across = (ra * ra - along * along).max(0.0).sqrt();
    let (ux, uz) = (dx / d, dz / d);
    let px = a.centre_m[0] + along * ux;
    // Perpendicular direction (−uz, ux): X-components ±across·(−uz).
    vec![px - across * uz, px + across * uz]
}

/// Z-intervals of Ω on the line X = x, as `(midpoint, half-width)`.
fn slice_intervals(x: f64, ro: f64, ri: f64, holes: &[Disc]) -> Vec<(f64, f64)> {
    let half = (ro * ro - x * x).max(0.0).sqrt();
    if half == 0.0 {
        return vec![];
    }
    let mut cuts: Vec<(f64, f64)> = Vec::new();
    if ri > x.abs() {
        let w = (ri * ri - x * x).sqrt();
        cuts.push((-w, w));
    }
    for h in holes {
        let u = x - h.centre_m[0];
        if u.abs() < h.radius_m {
            let w = (h.radius_m * h.radius_m - u * u).sqrt();
            cuts.push((h.centre_m[1] - w, h.centre_m[1] + w));
        }
    }
    cuts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out = Vec::new();
    let mut lo = -half;
    for (c0, c1) in cuts {
        if c0 > lo {
            let hi = c0.min(half);
            if hi > lo {
                out.push((0.5 * (lo + hi), 0.5 * (hi - lo)));
            }
        }
        lo = lo.max(c1);
        if lo >= half {
            break;
        }
    }
    if half > lo {
        out.push((0.5 * (lo + half), 0.5 * (half - lo)));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn triad(rc: f64, r: f64) -> Vec<Disc> {
        (0..3)
            .map(|j| {
                let psi = 2.0 * PI * j as f64 / 3.0;
                Disc {
                    centre_m: [rc * psi.cos(), -rc * psi.sin()],
                    radius_m: r,
                }
            })
            .collect()
    }

    #[test]
    fn area_of_a_closed_section_is_the_annulus_minus_the_discs() {
        let (s, f) = Section::new(0.0141, 0.0025, triad(0.008, 0.003), SectionMode::Auto);
        let s = s.unwrap();
        assert!(f.errors.is_empty() && f.warnings.is_empty(), "{f:?}");
        assert_eq!(s.mode, SectionMode::Closed);
        let want = PI * (0.0141f64.powi(2) - 0.0025f64.powi(2) - 3.0 * 0.003f64.powi(2));
        assert!(
            (s.area_m2 - want).abs() < 1e-14 * want,
            "{} vs {want}",
            s.area_m2
        );
        assert!(s.first_moment_m3[0].abs() < 1e-18 && s.first_moment_m3[1].abs() < 1e-18);
    }

    #[test]
    fn protruding_holes_resolve_to_chord_and_are_refused_as_closed() {
        let holes = triad(0.0122, 0.0092);
        let (s, f) = Section::new(0.0141, 0.0025, holes.clone(), SectionMode::Auto);
        assert_eq!(s.unwrap().mode, SectionMode::Chord);
        assert_eq!(f.warnings.len(), 3, "{f:?}");
        let (s, f) = Section::new(0.0141, 0.0025, holes, SectionMode::Closed);
        assert!(s.is_none());
        assert!(f.errors[0].contains("closed"), "{f:?}");
    }

    #[test]
    fn clipped_area_matches_circle_geometry() {
        // One disc of radius r centred on the outer circle (d = R): the lens inside the body has area
        // R²(θ1 − sinθ1 cosθ1)... use the classic two-circle lens formula.
        let (ro, r) = (0.01, 0.004);
        let holes = vec![Disc {
            centre_m: [ro, 0.0],
            radius_m: r,
        }];
        let (s, _) = Section::new(ro, 0.0, holes, SectionMode::Chord);
        let d = ro;
        let lens = r * r * ((d * d + r * r - ro * ro) / (2.0 * d * r)).acos()
            + ro * ro * ((d * d + ro * ro - r * r) / (2.0 * d * ro)).acos()
            - 0.5 * ((-d + r + ro) * (d + r - ro) * (d - r + ro) * (d + r + ro)).sqrt();
        let want = PI * ro * ro - lens;
        let s = s.unwrap();
        for got in [s.area_m2, s.slice_area_m2()] {
            assert!((got - want).abs() < 1e-14 * want, "{got} vs {want}");
        }
    }

    #[test]
    fn accumulated_taylor_form_equals_the_direct_dual_form() {
        use nalgebra::SVector;
        use num_dual::{hessian, Dual2SVec64};
        let (s, _) = Section::new(0.0141, 0.0025, triad(0.0122, 0.0092), SectionMode::Chord);
        let s = s.unwrap();
        for y in [
            [1.0, 0.0, 0.0],
            [1.1, 5.0, -3.0],
            [0.95, -20.0, 12.0],
            [1.2, 0.0, 30.0],
        ] {
            let f = |v: SVector<Dual2SVec64<3>, 3>| s.chord_inverse_integral(v[0], [v[1], v[2]]);
            let g =
                |v: SVector<Dual2SVec64<3>, 3>| s.chord_inverse_integral_direct(v[0], [v[1], v[2]]);
            let (v1, g1, h1) = hessian(f, &SVector::from(y));
            let (v2, g2, h2) = hessian(g, &SVector::from(y));
            assert!((v1 - v2).abs() <= 1e-14 * v2.abs(), "{v1} vs {v2}");
            assert!((g1 - g2).norm() <= 1e-13 * g2.norm(), "{g1} vs {g2}");
            assert!((h1 - h2).norm() <= 1e-12 * h2.norm(), "{h1} vs {h2}");
            let v0: f64 = s.chord_inverse_integral(y[0], [y[1], y[2]]);
            assert!((v0 - v2).abs() <= 1e-14 * v2.abs());
        }
    }

    /// The boundary rule (used by the model) against the slice rule (independent cross-check):
    /// value, gradient and Hessian, on protruding, overlapping and closed geometries, including the
    /// straight pose and strong bends.
    #[test]
    fn boundary_rule_equals_slice_rule() {
        use nalgebra::SVector;
        use num_dual::{hessian, Dual2SVec64};
        let mut overlapping = triad(0.0085, 0.003);
        overlapping.push(Disc {
            centre_m: [0.0085 * 0.3f64.cos(), -0.0085 * 0.3f64.sin()],
            radius_m: 0.003,
        });
        let geometries = [
            (0.0141, 0.0025, triad(0.0122, 0.0092)),
            (0.0148, 0.0073, triad(0.0131, 0.0035)),
            (0.0141, 0.0025, triad(0.008, 0.003)),
            (0.0125, 0.0045, overlapping),
        ];
        for (ro, ri, holes) in geometries {
            let s = Section::new(ro, ri, holes, SectionMode::Chord).0.unwrap();
            for fold in [0.0, 0.3, 0.7, 0.9] {
                for dir in [0.0, 1.0, 2.5] {
                    let l1 = 1.05;
                    let k = fold * 0.5 * l1 / ro;
                    let y = [l1, k * f64::cos(dir), k * f64::sin(dir)];
                    let f = |v: SVector<Dual2SVec64<3>, 3>| {
                        s.chord_inverse_integral(v[0], [v[1], v[2]])
                    };
                    let g = |v: SVector<Dual2SVec64<3>, 3>| {
                        s.chord_inverse_integral_slices(v[0], [v[1], v[2]])
                    };
                    let (v1, g1, h1) = hessian(f, &SVector::from(y));
                    let (v2, g2, h2) = hessian(g, &SVector::from(y));
                    let tol = if fold > 0.8 { 1e-10 } else { 1e-13 };
                    assert!(
                        (v1 - v2).abs() <= tol * v2.abs(),
                        "ro {ro} fold {fold}: {v1} vs {v2}"
                    );
                    assert!(
                        (g1 - g2).norm() <= tol * 10.0 * g2.norm().max(v2),
                        "ro {ro} fold {fold}: {g1} vs {g2}"
                    );
                    assert!(
                        (h1 - h2).norm() <= tol * 100.0 * h2.norm().max(v2),
                        "ro {ro} fold {fold}: {h1} vs {h2}"
                    );
                    let v0: f64 = s.chord_inverse_integral(y[0], [y[1], y[2]]);
                    let (_, gd) = num_dual::gradient(
                        |v: SVector<num_dual::DualSVec64<3>, 3>| {
                            s.chord_inverse_integral(v[0], [v[1], v[2]])
                        },
                        &SVector::from(y),
                    );
                    assert!(
                        (v0 - v1).abs() <= 1e-15 * v1.abs()
                            && (gd - g1).norm() <= 1e-13 * g1.norm().max(v1)
                    );
                }
            }
        }
    }

    #[test]
    fn lifted_closed_form_equals_the_direct_dual_form() {
        use nalgebra::SVector;
        use num_dual::{hessian, Dual2SVec64};
        let s = Section::new(0.0141, 0.0025, triad(0.008, 0.003), SectionMode::Closed)
            .0
            .unwrap();
        for y in [
            [1.0, 0.0, 0.0],
            [1.1, 5.0, -3.0],
            [0.95, -20.0, 12.0],
            [1.2, 0.0, 30.0],
        ] {
            let f = |v: SVector<Dual2SVec64<3>, 3>| s.closed_inverse_integral(v[0], [v[1], v[2]]);
            let g = |v: SVector<Dual2SVec64<3>, 3>| {
                s.closed_inverse_integral_direct(v[0], [v[1], v[2]])
            };
            let (v1, g1, h1) = hessian(f, &SVector::from(y));
            let (v2, g2, h2) = hessian(g, &SVector::from(y));
            assert!((v1 - v2).abs() <= 1e-15 * v2.abs(), "{v1} vs {v2}");
            assert!(
                (g1 - g2).norm() <= 1e-14 * g2.norm().max(v2),
                "{g1} vs {g2}"
            );
            assert!(
                (h1 - h2).norm() <= 1e-13 * h2.norm().max(v2),
                "{h1} vs {h2}"
            );
        }
    }

    #[test]
    fn phi_series_tiers_match_the_closed_form() {
        // The tiers (8 / 13 / 18 terms, closed form from |ε| = 0.1) against the full 20-term
        // series evaluated by AD, on both sides of each threshold.
        for e in [
            1e-4, 2.9e-3, 3.1e-3, 0.029, 0.031, 0.0999, -0.0999, -0.031, -2.9e-3,
        ] {
            let (f0, f1, f2) = phi_log(e);
            let full = |x: num_dual::Dual2_64| {
                let mut acc = num_dual::Dual2_64::from(0.0);
                for &c in PHI.iter().rev() {
                    acc = acc * x + c;
                }
                acc
            };
            let (t0, t1, t2) = num_dual::second_derivative(full, e);
            assert!((f0 - t0).abs() < 1e-17, "φ({e})");
            assert!((f1 - t1).abs() < 1e-16, "φ′({e}): {f1} vs {t1}");
            assert!((f2 - t2).abs() < 1e-15, "φ″({e}): {f2} vs {t2}");
            let (g0, g1, _) = phi_log1(e);
            assert!(g0 == f0 && g1 == f1 && phi_log0(e) == f0);
        }
        // The series and the closed form agree where they switch (|ε| = 0.1).
        for e in [0.0999999f64, -0.0999999] {
            let (s0, s1, s2) = phi_log(e);
            let w = 1.0 / (1.0 + e);
            let c0 = (e - e.ln_1p()) / (e * e);
            let c1 = (w - 2.0 * c0) / e;
            let c2 = -(w * w + 3.0 * c1) / e;
            assert!(
                (c0 - s0).abs() < 1e-15 && (c1 - s1).abs() < 1e-14 && (c2 - s2).abs() < 1e-13,
                "{e}: {:e} {:e} {:e}",
                c0 - s0,
                c1 - s1,
                c2 - s2
            );
        }
    }

    #[test]
    fn a_disc_outside_the_body_is_an_error() {
        let holes = vec![Disc {
            centre_m: [0.03, 0.0],
            radius_m: 0.002,
        }];
        let (s, f) = Section::new(0.01, 0.0, holes, SectionMode::Auto);
        assert!(s.is_none());
        assert!(f.errors[0].contains("outside the body"));
    }
}
