//! The module's cross-section Ω (MODEL.md §3): the annulus `r_Si ≤ |P| ≤ r_So` minus every chamber
//! disc, and the ways of integrating the Rivlin strain-energy density over it.
//!
//! * **Closed** (full-disc subtraction): `∫_Ω = J(0, r_So) − J(0, r_Si) − Σ_j J(x0_j, r_oi)`, valid
//!   when the holes lie inside the annulus and are disjoint.
//! * **Chord** (always valid): the integral over the true section (holes clipped to the body, their
//!   union). The integrand is affine in η = a·P apart from `1/(λ1(λ1 + 2η))`; that term's integral
//!   `K = ∫_Ω dA/(λ1 + 2a·P)` is evaluated by
//!   - the **decomposed rule**, used by the model (`decomposed.rs`): the closed form of full discs
//!     plus a boundary correction. By the divergence theorem with `G = P φ(b·P/λ1)/λ1`,
//!     `φ(ε) = (ε − ln(1+ε))/ε²`, `K` is the flux of G through the arcs of ∂Ω; per circle
//!     (outer, passage, chamber discs) that flux is either taken on its arcs on ∂Ω or as its full
//!     disc's closed form minus the flux through its arcs *not* on ∂Ω (a hole's arcs outside the
//!     body or inside another hole, the outer circle's arcs inside a hole), whichever arcs are
//!     shorter. Gauss–Legendre on those arcs with node counts adapted to the pose (4–64 per piece,
//!     from the distance of the integrand's complex singularity, tabulated conservatively and
//!     tested): 70–100 nodes on the paper's modules at moderate bends, against 211–364 for all of
//!     ∂Ω. φ and its derivatives are summed in `s = ε/(2 + ε)` (no logarithm, no cancellation,
//!     branch-free four-lane kernels in `boundary.rs`, the series length per arc from the arc's
//!     own range of ε; the same kernels give the arc sums of the Yeoh powers' first order).
//!     Near the fold limit, where some arc admits no rule, it falls back to the **graded rule**
//!     (`graded.rs`): the boundary rule over all of ∂Ω on pieces graded geometrically toward the
//!     singularity, with node counts from the same Bernstein-ellipse bound, formed per pose
//!     (200–400 nodes on the paper's module 1 from 90 % to 99.99 % of the limit; continuous to
//!     ~1e-13 at the switch, tested).
//!   - the **boundary rule** over all of ∂Ω (20 nodes per quarter turn), a cross-check and the
//!     source of the polynomial moments of the Yeoh powers (`powers.rs`);
//!   - the **slice rule**, the independent cross-check: Ω sliced along the fixed X axis; each slice
//!     is a union of Z-intervals whose integral is exact (`atanh`), and X is integrated by
//!     Gauss–Legendre on the pieces between breakpoints (circle extents and circle–circle
//!     intersections) after `X = m − h cos t`, which makes the square-root ends of the chords
//!     smooth — MODEL.md's chord method, in a fixed direction;
//!   - the **reference rules** (`slices.rs`, tests only) for poses up to the fold limit: slices
//!     across the gradient of η, where `λ1 + 2a·P` is constant on each slice, by adaptive
//!     Gauss–Legendre graded toward the pole (~1e-15, tested against the closed form to 99.99 %
//!     of the limit), checked by slices along X with the inner integral in closed form (2e-14 in
//!     K; in K2, K3 down to 5e-13 and 2e-12 at 99.9 %, where the rounding of the boundary's
//!     position near the pole shows). Against them the chord rule (decomposed, graded past
//!     ~95 %) holds 1e-12 in K, its gradient and Hessian and the Yeoh powers up to 99.9 % of the
//!     limit (worst 3e-13); to 99.99 % the rounding of the nodes' positions near the pole
//!     (~1e-16 in ε against 1 + ε ~ 1 − fold) leaves up to 2e-12 in K3 and the Hessian
//!     (`tests/chord_reference.rs`).
//!
//!   The first three work in fixed section coordinates, not along the Rivlin abscissa, so they
//!   do not depend on the bending direction φ, which is undefined at the straight pose: values
//!   and all derivatives stay exact at θ = 0. They agree with each other and with the closed section to
//!   ~1e-14 (tests: ≤ 1e-12 over random geometries up to 80 % of the fold limit `κ r_So → λ1/2`);
//!   nearer the limit, where the pole of `1/(λ1 + 2η)` approaches the section, the fixed boundary
//!   and slice rules degrade (1e-9 at 97 % of the limit), the graded rule does not.
//!
//! The geometry and the quadrature nodes are f64 constants computed once per module.

use crate::math::Scalar;
use std::f64::consts::PI;

/// A disc in the section plane: centre `(X, Z)` \[m\] in the module frame, radius \[m\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disc {
    /// Centre `(X, Z)` \[m\].
    pub centre_m: [f64; 2],
    /// Radius \[m\].
    pub radius_m: f64,
}

mod boundary;
mod decomposed;
mod graded;
mod powers;
mod slices;

pub use boundary::BOUNDARY_POINTS_PER_ARC;
use boundary::{boundary_nodes, section_circles};
use decomposed::Decomposition;
use graded::GradedRule;
pub use powers::SectionPowers;
use slices::SliceRule;
pub use slices::{ChordReference, CHORD_POINTS_PER_PIECE};

/// How the section integral is evaluated (MODEL.md §3): the description's `section = "auto"` is
/// resolved to one of these before a [`Section`] is built.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SectionKind {
    /// Full-disc subtraction in closed form (holes inside the annulus and disjoint).
    Closed,
    /// The true section (holes clipped to the body) by closed discs plus a boundary correction
    /// (the decomposed rule); always valid.
    Chord,
}

/// The cross-section of one module: geometry and its integration kind. Built and checked once
/// by [`Section::new`]; read through accessors, because the area, the first moment and the
/// quadrature nodes are derived from the geometry.
#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    /// `r_So` \[m\].
    outer_radius_m: f64,
    /// `r_Si` \[m\] (0 = solid).
    passage_radius_m: f64,
    /// Chamber discs (radius `r_oi`, centre `c_j`).
    holes: Vec<Disc>,
    /// Closed form or chord rule.
    kind: SectionKind,
    /// Area of Ω \[m²\].
    area_m2: f64,
    /// First moment `∫_Ω (X, Z) dA` \[m³\].
    first_moment_m3: [f64; 2],
    /// The slice rule (cross-check only): built on first use.
    slices: std::sync::OnceLock<SliceRule>,
    /// The full boundary rule of ∂Ω: (X, Z, weight = w·(P·n)·ds) (the chord section's
    /// cross-check and its polynomial moments).
    boundary: Vec<[f64; 3]>,
    /// The boundary rule graded toward the singularity per pose: the chord section's fallback
    /// near the fold limit (`graded.rs`).
    fallback: GradedRule,
    /// The discs of the closed form with their constant factors: for the closed kind the outer
    /// disc, the passage and the holes; for the chord kind the discs taken as complements by the
    /// decomposed rule (`decomposed.rs`).
    closed_discs: Vec<ClosedDisc>,
    /// The chord section's rule: closed discs plus arcs (empty for the closed kind).
    decomposition: Decomposition,
    /// Boundary-rule sums `Σ w (X², XZ, Z², X³, X²Z, XZ², Z³)` (pose-independent, for the
    /// moments `M2`, `M3` of the chord section).
    poly_sums: [f64; 7],
    /// The closed section's constants of the Yeoh powers' gradient (`powers.rs`).
    closed_power_constants: powers::ClosedPowerConstants,
}

/// One disc of the closed form, `±2πR² t(u, κ²)`, with its constant factors.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ClosedDisc {
    /// `±2πR²` \[m²\] (+ for the outer disc, − for the passage and the holes).
    weight_m2: f64,
    /// `4R²` \[m²\].
    four_r2: f64,
    /// Centre `(X, Z)` \[m\].
    centre_m: [f64; 2],
}

/// What the geometric checks of a section found ([`Section::survey`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SectionFindings {
    /// Fatal problems (no section can be built).
    pub errors: Vec<String>,
    /// Worth knowing, not fatal.
    pub warnings: Vec<String>,
    /// Whether the closed form applies: every chamber disc inside the annulus, the discs disjoint.
    pub closed_form_applies: bool,
}

/// A section that cannot be built as asked: the problems, each a sentence.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}", .problems.join("; "))]
pub struct SectionError {
    /// The problems found (a chamber disc outside the body, the closed form asked where it does
    /// not apply).
    pub problems: Vec<String>,
}

const TOUCH_TOL: f64 = 1e-9; // relative: distances this close to tangency count as touching

impl Section {
    /// The geometric checks of a section (MODEL.md §7): chamber discs outside the body (fatal),
    /// protruding, touching, cutting the passage or overlapping (warnings, and the closed form
    /// does not apply).
    ///
    /// Radii must already be known positive (`r_So > 0`, `0 ≤ r_Si < r_So`, hole radii > 0).
    pub fn survey(outer_radius_m: f64, passage_radius_m: f64, holes: &[Disc]) -> SectionFindings {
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
        f.closed_form_applies = closed_ok;
        f
    }

    /// Builds a section of the given kind (its warnings are [`survey`](Self::survey)'s).
    ///
    /// Radii must already be known positive (`r_So > 0`, `0 ≤ r_Si < r_So`, hole radii > 0).
    ///
    /// # Errors
    /// [`SectionError`] when a chamber disc lies outside the body, or `kind` is
    /// [`SectionKind::Closed`] where the closed form does not apply.
    pub fn new(
        outer_radius_m: f64,
        passage_radius_m: f64,
        holes: Vec<Disc>,
        kind: SectionKind,
    ) -> Result<Section, SectionError> {
        let (ro, ri) = (outer_radius_m, passage_radius_m);
        let findings = Section::survey(ro, ri, &holes);
        let mut problems = findings.errors;
        if kind == SectionKind::Closed && !findings.closed_form_applies {
            problems.push(
                "section = \"closed\" needs every chamber disc inside the annulus and the discs disjoint; use \"chord\" or \"auto\"".into(),
            );
        }
        if !problems.is_empty() {
            return Err(SectionError { problems });
        }
        let (boundary, _, _) = boundary_nodes(ro, ri, &holes, BOUNDARY_POINTS_PER_ARC);
        let fallback = if kind == SectionKind::Chord {
            GradedRule::new(ro, ri, &holes)
        } else {
            GradedRule::default()
        };
        let disc = |sign: f64, centre_m: [f64; 2], r: f64| ClosedDisc {
            weight_m2: sign * 2.0 * PI * r * r,
            four_r2: 4.0 * r * r,
            centre_m,
        };
        let mut poly_sums = [0.0; 7];
        for &[x, z, w] in &boundary {
            let (x2, z2) = (x * x, z * z);
            for (acc, v) in
                poly_sums
                    .iter_mut()
                    .zip([x2, x * z, z2, x2 * x, x2 * z, x * z2, z2 * z])
            {
                *acc += w * v;
            }
        }
        let mut section = Section {
            closed_discs: Vec::new(),
            outer_radius_m: ro,
            passage_radius_m: ri,
            holes,
            kind,
            area_m2: 0.0,
            first_moment_m3: [0.0, 0.0],
            boundary,
            fallback,
            slices: std::sync::OnceLock::new(),
            decomposition: Decomposition::default(),
            poly_sums,
            closed_power_constants: Default::default(),
        };
        if kind == SectionKind::Closed {
            // The exact area and first moment of the discs (the closed form stays independent of
            // the quadratures).
            let mut area = PI * (ro * ro - ri * ri);
            let mut m1 = [0.0, 0.0];
            let mut discs = vec![disc(1.0, [0.0, 0.0], ro)];
            if ri > 0.0 {
                discs.push(disc(-1.0, [0.0, 0.0], ri));
            }
            for h in &section.holes {
                let a = PI * h.radius_m * h.radius_m;
                area -= a;
                m1[0] -= a * h.centre_m[0];
                m1[1] -= a * h.centre_m[1];
                discs.push(disc(-1.0, h.centre_m, h.radius_m));
            }
            section.closed_power_constants = powers::ClosedPowerConstants::new(&discs);
            section.closed_discs = discs;
            section.area_m2 = area;
            section.first_moment_m3 = m1;
        } else {
            let circles = section_circles(ro, ri, &section.holes);
            let (decomposition, discs) = Decomposition::new(&circles, ro);
            section.decomposition = decomposition;
            section.closed_discs = discs;
            // The area and first moment of the rule that evaluates the integral, so that the
            // straight pose cancels to rounding: K(1, 0) = A and ∂K/∂a(1, 0) = −2 ∫P dA.
            let k = section.chord_inverse_taylor([1.0, 0.0, 0.0], 1);
            section.area_m2 = k.value;
            section.first_moment_m3 = [-0.5 * k.grad[1], -0.5 * k.grad[2]];
        }
        Ok(section)
    }

    /// `r_So` \[m\]: outer radius of the body.
    pub fn outer_radius_m(&self) -> f64 {
        self.outer_radius_m
    }

    /// `r_Si` \[m\]: radius of the central passage (0 = solid).
    pub fn passage_radius_m(&self) -> f64 {
        self.passage_radius_m
    }

    /// The chamber discs (radius `r_oi`, centre `c_j`).
    pub fn holes(&self) -> &[Disc] {
        &self.holes
    }

    /// Closed form or chord rule.
    pub fn kind(&self) -> SectionKind {
        self.kind
    }

    /// Area of Ω \[m²\]: the exact one of the discs for the closed kind, the chord rule's for
    /// the chord kind (so that the straight pose cancels to rounding).
    pub fn area_m2(&self) -> f64 {
        self.area_m2
    }

    /// First moment `∫_Ω (X, Z) dA` \[m³\] (as [`area_m2`](Self::area_m2)).
    pub fn first_moment_m3(&self) -> [f64; 2] {
        self.first_moment_m3
    }

    /// `∫_Ω dA / (λ1 + 2 a·P)` \[m²\] by the section's kind: the closed form of the discs
    /// ([`closed_inverse_integral`](Self::closed_inverse_integral)) or the chord rule
    /// ([`chord_inverse_integral`](Self::chord_inverse_integral)).
    pub fn inverse_integral<S: Scalar>(&self, lambda1: S, a: [S; 2]) -> S {
        match self.kind {
            SectionKind::Chord => self.chord_inverse_integral(lambda1, a),
            SectionKind::Closed => self.closed_inverse_integral(lambda1, a),
        }
    }

    /// `∫_Ω dA / (λ1 + 2 a·P)` by full-disc subtraction, `K1` of
    /// [`closed_inverse_powers`](Self::closed_inverse_powers) (the definition): each disc (centre c,
    /// radius R) contributes `±2πR² t`, `t = 1/(u + √(u² − 4R²κ²))`, `u = λ1 + 2 a·c`, `κ² = |a|²`
    /// — the last term of MODEL.md's `J(x0, R)`. Valid for the closed
    /// section only (disjoint interior holes). First-order scalars (gradients, the hot path) take
    /// the closed-form gradient [`closed_inverse_gradient`](Self::closed_inverse_gradient) in f64,
    /// second-order scalars (Newton's Hessians) the closed-form second derivatives
    /// [`closed_inverse_hessian`](Self::closed_inverse_hessian), each lifted once; every other
    /// scalar (f64 values, third order) is carried through the formula.
    pub fn closed_inverse_integral<S: Scalar>(&self, lambda1: S, a: [S; 2]) -> S {
        if S::NDERIV == 1 || S::NDERIV == 2 {
            let y = [lambda1.re(), a[0].re(), a[1].re()];
            let t = if S::NDERIV == 1 {
                let (value, grad) = self.closed_inverse_gradient(y);
                Taylor3::first_order(value, grad)
            } else {
                self.closed_inverse_hessian(y)
            };
            return t.lift(lambda1, a, y);
        }
        self.closed_inverse_powers(lambda1, a)[0]
    }

    /// Value and gradient in `y = (λ1, a_X, a_Z)` of
    /// [`closed_inverse_integral`](Self::closed_inverse_integral) in f64: its closed-form first
    /// derivative (tests compare it with AD of the definition), the hot path of energy gradients.
    /// Per disc one square root and one division: with `D = √(u² − cκ²)`, `c = 4R²`,
    /// `ρ = 1/(D (u + D))` one has `t = D ρ`, `t_u = −ρ` and `t_k = c t ρ/2`; the κ² parts of the
    /// gradient are summed once over the discs.
    #[inline]
    pub fn closed_inverse_gradient(&self, y: [f64; 3]) -> (f64, [f64; 3]) {
        let k2 = y[1] * y[1] + y[2] * y[2];
        // Σ w t, Σ w t_u (1, 2cX, 2cZ), Σ w t_k.
        let (mut k0, mut g0, mut gx, mut gz, mut gk) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for disc in &self.closed_discs {
            let [cx, cz] = disc.centre_m;
            let u = y[0] + 2.0 * (y[1] * cx + y[2] * cz);
            let d = (u * u - disc.four_r2 * k2).sqrt();
            let rho = 1.0 / (d * (u + d));
            let wt = disc.weight_m2 * d * rho;
            k0 += wt;
            let wt_u = -disc.weight_m2 * rho;
            g0 += wt_u;
            gx += wt_u * cx;
            gz += wt_u * cz;
            gk += wt * disc.four_r2 * rho;
        }
        // dk = (0, 2a_X, 2a_Z) and t_k = c t ρ/2: the factor 2 of dk cancels the 1/2.
        (k0, [g0, 2.0 * gx + gk * y[1], 2.0 * gz + gk * y[2]])
    }

    /// Value, gradient and Hessian in `y = (λ1, a_X, a_Z)` of
    /// [`closed_inverse_integral`](Self::closed_inverse_integral) in f64: its closed-form second
    /// derivatives (tests compare them with AD of the definition), for the Hessians of forward
    /// statics. Per disc `t(u, k)`, `u = λ1 + 2a·c`, `k = κ²`, `c = 4R²`, `D = √(u² − ck)`:
    /// `t_u = −t/D`, `t_k = c t²/(2D)`; `t_uu = 1/D³`, `t_uk = −(c t/(2D²))(t + 1/D)`,
    /// `t_kk = (c² t²/(2D²))(t + 1/(2D))`; `u_y = (1, 2c_X, 2c_Z)`, `k_y = (0, 2a_X, 2a_Z)`.
    pub fn closed_inverse_hessian(&self, y: [f64; 3]) -> Taylor3 {
        let k2 = y[1] * y[1] + y[2] * y[2];
        let dk = [0.0, 2.0 * y[1], 2.0 * y[2]];
        let (mut k0, mut g, mut h) = (0.0, [0.0; 3], [0.0; 6]);
        for disc in &self.closed_discs {
            let (wgt, cr, [cx, cz]) = (disc.weight_m2, disc.four_r2, disc.centre_m);
            let u = y[0] + 2.0 * (y[1] * cx + y[2] * cz);
            let d = (u * u - cr * k2).sqrt();
            let t = 1.0 / (u + d);
            k0 += wgt * t;
            let du = [1.0, 2.0 * cx, 2.0 * cz];
            let t_u = -t / d;
            let t_k = cr * t * t / (2.0 * d);
            for i in 0..3 {
                g[i] += wgt * (t_u * du[i] + t_k * dk[i]);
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
        }
        Taylor3 {
            value: k0,
            grad: g,
            hess: h,
            order: 2,
        }
    }

    /// [`inverse_integral`](Self::inverse_integral)'s value, gradient and Hessian in
    /// `y = (λ1, a_X, a_Z)`, f64, by the section's kind.
    pub fn inverse_hessian(&self, y: [f64; 3]) -> Taylor3 {
        match self.kind {
            SectionKind::Chord => self.chord_inverse_taylor(y, 2),
            SectionKind::Closed => self.closed_inverse_hessian(y),
        }
    }

    /// [`inverse_integral`](Self::inverse_integral)'s value and gradient in
    /// `y = (λ1, a_X, a_Z)`, f64, by the section's kind.
    #[inline]
    pub fn inverse_gradient(&self, y: [f64; 3]) -> (f64, [f64; 3]) {
        match self.kind {
            SectionKind::Chord => {
                let k = self.chord_inverse_taylor(y, 1);
                (k.value, k.grad)
            }
            SectionKind::Closed => self.closed_inverse_gradient(y),
        }
    }

    /// Number of nodes of the full boundary rule.
    pub fn boundary_node_count(&self) -> usize {
        self.boundary.len()
    }

    /// Number of nodes the chord section's decomposed rule takes at `y = (λ1, a_X, a_Z)`, or `None`
    /// where it falls back to the full boundary rule (diagnostics, benchmarks, tests).
    pub fn chord_node_count(&self, y: [f64; 3]) -> Option<usize> {
        let mut n = 0;
        self.decomposition
            .visit(y, |nodes| n += nodes.len())
            .then_some(n)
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
    /// A first-order expansion: value and gradient, no Hessian.
    pub fn first_order(value: f64, grad: [f64; 3]) -> Taylor3 {
        Taylor3 {
            value,
            grad,
            hess: [0.0; 6],
            order: 1,
        }
    }

    /// Lift by the input vector itself: `f + g·δ + ½ δᵀHδ`, `δ = x − x0` (see [`lift`](Self::lift)).
    pub fn lift_vec<S: Scalar>(&self, x: &crate::math::Vec3<S>, x0: [f64; 3]) -> S {
        self.lift(x[0], [x[1], x[2]], x0)
    }

    /// The first two directional derivatives along v, `(g·v, vᵀHv)` (for tests against AD along
    /// a line).
    #[cfg(test)]
    pub(crate) fn directional(&self, v: [f64; 3]) -> (f64, f64) {
        let mut vhv = 0.0;
        for i in 0..3 {
            for j in 0..3 {
                vhv += v[i] * self.h(i, j) * v[j];
            }
        }
        ((0..3).map(|i| self.grad[i] * v[i]).sum(), vhv)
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

/// Three chamber discs of radius `r` with axes on a circle of radius `rc`, the first at polar angle
/// `first` \[rad\] and the others 120° on (the tests' common layout).
#[cfg(test)]
pub(crate) fn triad(rc: f64, r: f64, first: f64) -> Vec<Disc> {
    (0..3)
        .map(|j| {
            let psi = first + 2.0 * PI * j as f64 / 3.0;
            Disc {
                centre_m: [rc * psi.cos(), -rc * psi.sin()],
                radius_m: r,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::boundary::{phi_log, phi_log1, phi_scalar, PHI};
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn area_of_a_closed_section_is_the_annulus_minus_the_discs() {
        let f = Section::survey(0.0141, 0.0025, &triad(0.008, 0.003, 0.0));
        assert!(f.errors.is_empty() && f.warnings.is_empty(), "{f:?}");
        assert!(f.closed_form_applies);
        let s = Section::new(
            0.0141,
            0.0025,
            triad(0.008, 0.003, 0.0),
            SectionKind::Closed,
        )
        .unwrap();
        assert_eq!(s.kind(), SectionKind::Closed);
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
        let holes = triad(0.0122, 0.0092, 0.0);
        let f = Section::survey(0.0141, 0.0025, &holes);
        assert!(!f.closed_form_applies && f.errors.is_empty());
        assert_eq!(f.warnings.len(), 3, "{f:?}");
        assert!(Section::new(0.0141, 0.0025, holes.clone(), SectionKind::Chord).is_ok());
        let e = Section::new(0.0141, 0.0025, holes, SectionKind::Closed).unwrap_err();
        assert_eq!(e.problems.len(), 1, "{e}");
        assert!(e.problems[0].contains("closed"), "{e}");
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
        let s = Section::new(ro, 0.0, holes, SectionKind::Chord);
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
    fn accumulated_taylor_form_equals_the_slice_rule() {
        use nalgebra::SVector;
        use num_dual::{hessian, Dual2SVec64};
        let s = Section::new(
            0.0141,
            0.0025,
            triad(0.0122, 0.0092, 0.0),
            SectionKind::Chord,
        );
        let s = s.unwrap();
        for y in [
            [1.0, 0.0, 0.0],
            [1.1, 5.0, -3.0],
            [0.95, -20.0, 12.0],
            [1.2, 0.0, 30.0],
        ] {
            let f = |v: SVector<Dual2SVec64<3>, 3>| s.chord_inverse_integral(v[0], [v[1], v[2]]);
            let g =
                |v: SVector<Dual2SVec64<3>, 3>| s.chord_inverse_integral_slices(v[0], [v[1], v[2]]);
            let (v1, g1, h1) = hessian(f, &SVector::from(y));
            let (v2, g2, h2) = hessian(g, &SVector::from(y));
            assert!((v1 - v2).abs() <= 1e-14 * v2.abs(), "{v1} vs {v2}");
            assert!((g1 - g2).norm() <= 1e-13 * g2.norm(), "{g1} vs {g2}");
            assert!((h1 - h2).norm() <= 1e-12 * h2.norm(), "{h1} vs {h2}");
            let v0: f64 = s.chord_inverse_integral(y[0], [y[1], y[2]]);
            assert!((v0 - v2).abs() <= 1e-14 * v2.abs());
        }
    }

    /// The chord rule's closed-form derivatives (first- and second-order duals, lifted) against
    /// AD of its definition (third-order duals carry the scalar through every node), along
    /// fixed directions; f64 values against the same definition.
    #[test]
    fn boundary_rule_derivatives_equal_ad_of_the_definition() {
        use nalgebra::SVector;
        use num_dual::{gradient, hessian, Dual2SVec64, Dual3_64, DualSVec64};
        let mut overlapping = triad(0.0085, 0.003, 0.0);
        overlapping.push(Disc {
            centre_m: [0.0085 * 0.3f64.cos(), -0.0085 * 0.3f64.sin()],
            radius_m: 0.003,
        });
        // The paper's two modules and overlapping chambers; poses from straight to one past the
        // decomposed rule's reach (the fallback rule: 0.97 of the fold limit on module 1).
        for (s, far) in [
            (
                Section::new(
                    0.0141,
                    0.0025,
                    triad(0.0122, 0.0092, 0.0),
                    SectionKind::Chord,
                ),
                0.97,
            ),
            (
                Section::new(
                    0.0148,
                    0.0073,
                    triad(0.0131, 0.0035, 0.0),
                    SectionKind::Chord,
                ),
                0.9,
            ),
            (
                Section::new(0.0125, 0.0045, overlapping, SectionKind::Chord),
                0.9,
            ),
        ] {
            let s = s.unwrap();
            let k_far = far * 0.5 * 1.05 / s.outer_radius_m();
            for y in [
                [1.0, 0.0, 0.0],
                [1.1, 5.0, -3.0],
                [0.95, -20.0, 12.0],
                [1.2, 0.0, 30.0],
                [1.05, k_far * 2.5f64.cos(), k_far * 2.5f64.sin()],
            ] {
                let (v2, g2, h2) = hessian(
                    |v: SVector<Dual2SVec64<3>, 3>| s.chord_inverse_integral(v[0], [v[1], v[2]]),
                    &SVector::from(y),
                );
                let (v1, g1) = gradient(
                    |v: SVector<DualSVec64<3>, 3>| s.chord_inverse_integral(v[0], [v[1], v[2]]),
                    &SVector::from(y),
                );
                for dir in [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.2, -3.0, 5.0]] {
                    let (f, d1, d2, _) = num_dual::third_derivative(
                        |x: Dual3_64| {
                            let at = |i: usize| Dual3_64::from(y[i]) + x * dir[i];
                            s.chord_inverse_integral(at(0), [at(1), at(2)])
                        },
                        0.0,
                    );
                    let d = SVector::from(dir);
                    assert!((v2 - f).abs() <= 1e-14 * f.abs(), "{v2} vs {f}");
                    assert!((v1 - f).abs() <= 1e-14 * f.abs(), "{v1} vs {f}");
                    let scale = g2.norm().max(f);
                    assert!(
                        (g2.dot(&d) - d1).abs() <= 1e-13 * scale,
                        "{} vs {d1}",
                        g2.dot(&d)
                    );
                    assert!(
                        (g1.dot(&d) - d1).abs() <= 1e-13 * scale,
                        "{} vs {d1}",
                        g1.dot(&d)
                    );
                    let dhd = (d.transpose() * h2 * d)[0];
                    assert!(
                        (dhd - d2).abs() <= 1e-12 * h2.norm().max(f),
                        "{dhd} vs {d2}"
                    );
                }
                let v0: f64 = s.chord_inverse_integral(y[0], [y[1], y[2]]);
                assert!((v0 - v2).abs() <= 1e-14 * v2.abs());
            }
        }
    }

    /// The boundary rule (used by the model) against the slice rule (independent cross-check):
    /// value, gradient and Hessian, on protruding, overlapping and closed geometries, including the
    /// straight pose and strong bends.
    #[test]
    fn boundary_rule_equals_slice_rule() {
        use nalgebra::SVector;
        use num_dual::{hessian, Dual2SVec64};
        let mut overlapping = triad(0.0085, 0.003, 0.0);
        overlapping.push(Disc {
            centre_m: [0.0085 * 0.3f64.cos(), -0.0085 * 0.3f64.sin()],
            radius_m: 0.003,
        });
        let geometries = [
            (0.0141, 0.0025, triad(0.0122, 0.0092, 0.0)),
            (0.0148, 0.0073, triad(0.0131, 0.0035, 0.0)),
            (0.0141, 0.0025, triad(0.008, 0.003, 0.0)),
            (0.0125, 0.0045, overlapping),
        ];
        for (ro, ri, holes) in geometries {
            let s = Section::new(ro, ri, holes, SectionKind::Chord).unwrap();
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

    /// The first-order hot path (one division per disc) against AD of the definition: a
    /// second-order dual takes the formula itself (only first-order scalars take the hot path),
    /// and its gradient is exact.
    #[test]
    fn closed_form_gradient_equals_ad_of_the_definition() {
        use nalgebra::SVector;
        use num_dual::{gradient, hessian, Dual2SVec64, DualSVec64};
        let s = Section::new(
            0.0141,
            0.0025,
            triad(0.008, 0.003, 0.0),
            SectionKind::Closed,
        )
        .unwrap();
        for y in [
            [1.0, 0.0, 0.0],
            [1.1, 5.0, -3.0],
            [0.95, -20.0, 12.0],
            [1.2, 0.0, 30.0],
        ] {
            let (value, grad) = s.closed_inverse_gradient(y);
            let (v, g, _) = hessian(
                |v: SVector<Dual2SVec64<3>, 3>| s.closed_inverse_integral(v[0], [v[1], v[2]]),
                &SVector::from(y),
            );
            assert!((value - v).abs() <= 1e-15 * v.abs(), "{value} vs {v}");
            assert!(
                (SVector::from(grad) - g).norm() <= 1e-14 * g.norm().max(v),
                "{grad:?} vs {g}"
            );
            // Third-order duals take the formula itself: value, gradient and Hessian of the
            // closed-form second derivatives against them (directional, along a fixed v).
            let t = s.closed_inverse_hessian(y);
            let v3 = [0.3, -0.7, 0.5];
            let (_, d1, d2, _) = num_dual::third_derivative(
                |x: num_dual::Dual3_64| {
                    let at = |i: usize| num_dual::Dual3_64::from(y[i]) + x * v3[i];
                    s.closed_inverse_integral(at(0), [at(1), at(2)])
                },
                0.0,
            );
            let (gv, vhv) = t.directional(v3);
            assert!((t.value - v).abs() <= 1e-15 * v.abs());
            assert!((gv - d1).abs() <= 1e-14 * g.norm().max(v), "{gv} vs {d1}");
            assert!((vhv - d2).abs() <= 1e-13 * d2.abs().max(v), "{vhv} vs {d2}");
            // First-order duals: the lifted hot path, the same numbers.
            let (v1, g1) = gradient(
                |v: SVector<DualSVec64<3>, 3>| s.closed_inverse_integral(v[0], [v[1], v[2]]),
                &SVector::from(y),
            );
            assert!(v1 == value && SVector::from(grad) == g1);
            let v0: f64 = s.closed_inverse_integral(y[0], [y[1], y[2]]);
            assert!((v0 - v).abs() <= 1e-15 * v.abs());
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
            assert!(g0 == f0 && g1 == f1 && phi_scalar(e) == f0);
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
        assert!(Section::survey(0.01, 0.0, &holes).errors[0].contains("outside the body"));
        for kind in [SectionKind::Closed, SectionKind::Chord] {
            let e = Section::new(0.01, 0.0, holes.clone(), kind).unwrap_err();
            assert!(e.problems[0].contains("outside the body"), "{e}");
        }
    }
}
