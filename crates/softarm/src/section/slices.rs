//! The slice rule of the chord section (the independent cross-check of the boundary rule): Ω
//! sliced along the fixed X axis, exact in Z, Gauss–Legendre in X (see the parent module); and
//! the reference rules that stay accurate up to the fold limit ([`Section::chord_reference`],
//! [`Section::chord_reference_fixed_axis`]), the tests' yardstick for the chord rule there.

use super::{Disc, Section};
use crate::math::{atanh_c, gauss_legendre, Scalar};

/// Gauss points per piece of the chord quadrature. Pieces are bisected until the rule agrees with
/// its bisection to ~1e-16 of r_So² on probe integrals (`chord_stations`); the closed and chord sections
/// then agree to ≤ 1e-14 relative (tested in `body`).
pub const CHORD_POINTS_PER_PIECE: usize = 16;

/// The slice rule's stations, and their intervals flattened for the hot loop:
/// (X, weight, z_mid, half-width).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct SliceRule {
    pub(super) stations: Vec<Station>,
    pub(super) cells: Vec<[f64; 4]>,
}

/// One X-station of the chord quadrature: weight (dX-measure), abscissa, and the Z-intervals of Ω.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Station {
    x: f64,
    weight: f64,
    /// `(z_mid, half_width)` of each interval.
    intervals: Vec<(f64, f64)>,
}

impl Section {
    /// `∫_Ω dA / (λ1 + 2 a·P)` by the slice rule (exact in Z, Gauss in X), where
    /// `a = (a_X, a_Z)` \[1/m\] is the gradient of η = κx over the section: the independent
    /// cross-check of the boundary rule [`chord_inverse_integral`](Self::chord_inverse_integral)
    /// (tests only compare the two; the model never evaluates this). The scalar type is carried
    /// through every station (any derivative order).
    pub fn chord_inverse_integral_slices<S: Scalar>(&self, lambda1: S, a: [S; 2]) -> S {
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

    pub(super) fn slice_rule(&self) -> &SliceRule {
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
}

/// Builds the X-stations of the chord quadrature with `n` Gauss points per piece.
fn chord_stations(ro: f64, ri: f64, holes: &[Disc], n: usize) -> Vec<Station> {
    let breaks = breakpoints(ro, ri, holes);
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

/// The abscissae where the slices of Ω change shape: the extents of every circle (outer, passage,
/// holes) along the slicing axis (X, the first coordinate) and the circle–circle intersections,
/// sorted, within `[−r_So, r_So]`.
fn breakpoints(ro: f64, ri: f64, holes: &[Disc]) -> Vec<f64> {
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
    breaks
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
    let mut out = Vec::new();
    merge_cuts(half, &mut cuts, |lo, hi| {
        out.push((0.5 * (lo + hi), 0.5 * (hi - lo)));
    });
    out
}

/// The parts `(lo, hi)` of the chord `[−half, half]` outside the cuts (the passage and the
/// holes on the slice), in ascending order.
fn merge_cuts(half: f64, cuts: &mut [(f64, f64)], mut part: impl FnMut(f64, f64)) {
    if half == 0.0 {
        return;
    }
    cuts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut lo = -half;
    for &(c0, c1) in cuts.iter() {
        if c0 > lo {
            let hi = c0.min(half);
            if hi > lo {
                part(lo, hi);
            }
        }
        lo = lo.max(c1);
        if lo >= half {
            return;
        }
    }
    if half > lo {
        part(lo, half);
    }
}

/// Gauss–Legendre points per subinterval of the reference rules.
const REFERENCE_POINTS: usize = 20;

/// A subinterval of the reference rules is accepted when its rule and the sum over its halves
/// differ by at most this share of a lower bound of the whole integral (or by rounding).
const REFERENCE_TOL: f64 = 1e-17;

/// Bisections of a piece's parameter interval before a subinterval is taken as it is (counted in
/// [`ChordReference::unresolved`]).
const REFERENCE_DEPTH: u32 = 40;

/// Subintervals of one evaluation beyond which none is bisected further (a guard: counted in
/// [`ChordReference::unresolved`]).
const REFERENCE_MAX_SUBINTERVALS: usize = 1 << 16;

/// The chord section's integrals at one pose by the reference rules
/// ([`Section::chord_reference`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChordReference {
    /// `K_m = ∫_Ω (λ1 + 2a·P)^(−m) dA`, m = 1, 2, 3 \[m²\].
    pub inverse: [f64; 3],
    /// The gradient of `K1` in `y = (λ1, a_X, a_Z)` (by [`Section::chord_reference`] only):
    /// `(−K2, −2∫_Ω X (λ1 + 2a·P)^(−2) dA, −2∫_Ω Z (λ1 + 2a·P)^(−2) dA)` \[m², m³, m³\].
    pub gradient: Option<[f64; 3]>,
    /// The Hessian of `K1` in `y` (by [`Section::chord_reference`] only), upper triangle row by
    /// row (00 01 02 11 12 22, as [`Taylor3`](super::Taylor3)): `∂²K1/∂λ1² = 2K3`,
    /// `∂²K1/∂λ1∂a = 4∫_Ω P (λ1 + 2a·P)^(−3) dA`, `∂²K1/∂a² = 8∫_Ω P Pᵀ (λ1 + 2a·P)^(−3) dA`.
    pub hessian: Option<[f64; 6]>,
    /// Subintervals the adaptive rule took (cost diagnostics).
    pub subintervals: usize,
    /// Subintervals taken without agreeing with their halves, at the bisection limit or past the
    /// guard on their number (0 when the rule resolved the integrand everywhere).
    pub unresolved: usize,
}

/// Where a node of a piece `[a, b]` lies: its abscissa and its distances from both ends, each
/// computed without cancellation (`x − a = 2h sin²(t/2)`, `b − x = 2h cos²(t/2)`).
#[derive(Debug, Clone, Copy)]
struct PieceNode {
    x: f64,
    from_a: f64,
    to_b: f64,
    a: f64,
    b: f64,
}

impl PieceNode {
    /// `x − e` for a circle extent `e`: exact to rounding of the distance when `e` is a piece end
    /// (the chord's square root `√((x − e_lo)(e_hi − x))` keeps its digits at the end).
    fn minus(&self, e: f64) -> f64 {
        if e == self.a {
            self.from_a
        } else if e == self.b {
            -self.to_b
        } else {
            self.x - e
        }
    }
}

impl Section {
    /// `K_m = ∫_Ω (λ1 + 2a·P)^(−m) dA` (m = 1, 2, 3) and the gradient and Hessian of `K1` at
    /// `y = (λ1, a_X, a_Z)` by the reference rule, accurate to ~1e-15 relative up to the fold
    /// limit: an independent cross-check of the chord rule in tests (the model never evaluates
    /// this).
    ///
    /// Ω is sliced across the gradient `a` of η = κx: with `ξ = â·P` (`â = a/κ`, the X axis at
    /// κ = 0), `λ1 + 2a·P = λ1 + 2κξ` is constant on each slice, so the inner integral is the
    /// slice's length (and its first and second moments for the derivatives), exact. The outer
    /// integral in ξ is split at the circles' extents and intersections, each piece is mapped by
    /// `ξ = m − h cos t` (smooth at the chords' square-root ends) and integrated by adaptive
    /// Gauss–Legendre in t (20 points, bisected until a subinterval agrees with its halves). Near
    /// the fold limit the integrand's pole `λ1 + 2κξ = 0` approaches the section's edge at
    /// `ξ = −r_So`, a piece end, where the distance `ξ + r_So` and `λ1 + 2κξ = (λ1 − 2κr_So) +
    /// 2κ(ξ + r_So)` are formed without cancellation and the bisection grades toward the pole.
    ///
    /// `None` when `y` is not finite, `λ1 ≤ 0` or the pose reaches the fold limit
    /// `2κ r_So ≥ λ1`.
    pub fn chord_reference(&self, y: [f64; 3]) -> Option<ChordReference> {
        let (lambda1, kappa) = self.reference_pose(y)?;
        let axis = if kappa > 0.0 {
            [y[1] / kappa, y[2] / kappa]
        } else {
            [1.0, 0.0]
        };
        // Section coordinates (ξ, ζ) = (â·P, â⊥·P), â⊥ = (−â_Z, â_X).
        let holes: Vec<Disc> = self
            .holes
            .iter()
            .map(|h| {
                let [cx, cz] = h.centre_m;
                Disc {
                    centre_m: [axis[0] * cx + axis[1] * cz, axis[0] * cz - axis[1] * cx],
                    radius_m: h.radius_m,
                }
            })
            .collect();
        let (ro, ri) = (self.outer_radius_m, self.passage_radius_m);
        let two_k = 2.0 * kappa;
        let s_at = |x: f64| two_k.mul_add(x, lambda1);
        let scale = self.reference_scale(lambda1, kappa);
        let scales = [
            scale[0],
            scale[1],
            scale[2],
            ro * scale[1],
            ro * scale[1],
            ro * scale[2],
            ro * scale[2],
            ro * ro * scale[2],
            ro * ro * scale[2],
            ro * ro * scale[2],
        ];
        let mut cuts = Vec::new();
        let (sums, subintervals, unresolved) =
            adaptive_pieces(&breakpoints(ro, ri, &holes), scales, |node: PieceNode| {
                // λ1 + 2κξ from the nearer piece end.
                let s = if node.from_a <= node.to_b {
                    two_k.mul_add(node.from_a, s_at(node.a))
                } else {
                    (-two_k).mul_add(node.to_b, s_at(node.b))
                };
                // The slice's ∫dζ, ∫ζ dζ, ∫ζ² dζ.
                let (mut length, mut moment, mut second) = (0.0, 0.0, 0.0);
                let gross = exact_intervals(node, ro, ri, &holes, &mut cuts, |lo, hi| {
                    length += hi - lo;
                    moment += 0.5 * (hi - lo) * (hi + lo);
                    second += (hi - lo) * (hi * hi + hi * lo + lo * lo) / 3.0;
                });
                let inv = 1.0 / s;
                let inv2 = inv * inv;
                let inv3 = inv2 * inv;
                let xi = node.x;
                let values = [
                    length * inv,
                    length * inv2,
                    length * inv3,
                    xi * length * inv2,
                    moment * inv2,
                    xi * length * inv3,
                    moment * inv3,
                    xi * xi * length * inv3,
                    xi * moment * inv3,
                    second * inv3,
                ];
                // The slice's length and moment cancel between the chord and its cuts: their
                // rounding is relative to the chord and the cuts' total length and to r_So.
                let sizes = [
                    gross * inv,
                    gross * inv2,
                    gross * inv3,
                    ro * gross * inv2,
                    ro * gross * inv2,
                    ro * gross * inv3,
                    ro * gross * inv3,
                    ro * ro * gross * inv3,
                    ro * ro * gross * inv3,
                    ro * ro * gross * inv3,
                ];
                (values, sizes)
            });
        let [k1, k2, k3, xi2, zeta2, xi3, zeta3, xixi3, xizeta3, zetazeta3] = sums;
        // P = ξ â + ζ â⊥ = R (ξ, ζ), R = [â â⊥].
        let r = [[axis[0], -axis[1]], [axis[1], axis[0]]];
        let rotate = |v: [f64; 2]| [0, 1].map(|i| r[i][0] * v[0] + r[i][1] * v[1]);
        let [x2, z2] = rotate([xi2, zeta2]);
        let [x3, z3] = rotate([xi3, zeta3]);
        // ∫P Pᵀ s⁻³ = R [[ξξ, ξζ], [ξζ, ζζ]] Rᵀ.
        let m = [[xixi3, xizeta3], [xizeta3, zetazeta3]];
        let pp = |i: usize, j: usize| {
            let mut acc = 0.0;
            for (k, mk) in m.iter().enumerate() {
                for (l, mkl) in mk.iter().enumerate() {
                    acc += r[i][k] * mkl * r[j][l];
                }
            }
            acc
        };
        Some(ChordReference {
            inverse: [k1, k2, k3],
            gradient: Some([-k2, -2.0 * x2, -2.0 * z2]),
            hessian: Some([
                2.0 * k3,
                4.0 * x3,
                4.0 * z3,
                8.0 * pp(0, 0),
                8.0 * pp(0, 1),
                8.0 * pp(1, 1),
            ]),
            subintervals,
            unresolved,
        })
    }

    /// `K_m = ∫_Ω (λ1 + 2a·P)^(−m) dA` (m = 1, 2, 3) at `y = (λ1, a_X, a_Z)` by a second
    /// reference rule, independent of [`chord_reference`](Self::chord_reference)'s slicing: Ω
    /// sliced along the fixed X axis as by the slice rule, the Z-integral of each interval in
    /// closed form (`ln(D_hi/D_lo)/(2a_Z)`, or `(2h/D_m) atanh(u)/u` with `u = 2a_Z h/D_m` for
    /// `|u| ≤ ½`; `2h/(D_lo D_hi)`; `h (D_lo + D_hi)/(D_lo² D_hi²)`, `D = λ1 + 2a·P` at the
    /// interval's ends and middle), the X-integral by the same adaptive rule. Near the fold
    /// limit the integrand's log-like point lies inside a piece; the bisection grades toward it.
    ///
    /// `None` as for [`chord_reference`](Self::chord_reference).
    pub fn chord_reference_fixed_axis(&self, y: [f64; 3]) -> Option<ChordReference> {
        let (lambda1, kappa) = self.reference_pose(y)?;
        let (ro, ri) = (self.outer_radius_m, self.passage_radius_m);
        let (ax2, az2) = (2.0 * y[1], 2.0 * y[2]);
        let mut cuts = Vec::new();
        let (inverse, subintervals, unresolved) = adaptive_pieces(
            &breakpoints(ro, ri, &self.holes),
            self.reference_scale(lambda1, kappa),
            |node: PieceNode| {
                // λ1 + 2a_X X from the nearer piece end (the pole may sit at one).
                let base = if node.from_a <= node.to_b {
                    ax2.mul_add(node.from_a, ax2.mul_add(node.a, lambda1))
                } else {
                    (-ax2).mul_add(node.to_b, ax2.mul_add(node.b, lambda1))
                };
                let (mut k, mut sizes) = ([0.0; 3], [0.0; 3]);
                let _ = exact_intervals(node, ro, ri, &self.holes, &mut cuts, |lo, hi| {
                    let (d_lo, d_hi) = (az2.mul_add(lo, base), az2.mul_add(hi, base));
                    let d_mid = az2.mul_add(0.5 * (lo + hi), base);
                    let width = hi - lo;
                    let u = az2 * 0.5 * width / d_mid;
                    let k0 = if u.abs() <= 0.5 {
                        width / d_mid * atanh_c(u * u)
                    } else {
                        (d_hi / d_lo).ln() / az2
                    };
                    let inv = 1.0 / (d_lo * d_hi);
                    let k1 = width * inv;
                    let k2 = 0.5 * width * (d_lo + d_hi) * inv * inv;
                    k[0] += k0;
                    k[1] += k1;
                    k[2] += k2;
                    // D at the interval's ends carries rounding ~ε λ1 (an end near the pole
                    // dominates): the terms' sensitivities to it are their rounding sizes.
                    let ends = lambda1 * (1.0 / d_lo + 1.0 / d_hi);
                    sizes[0] += k0 + ends * k0.min(width / d_lo.min(d_hi));
                    sizes[1] += k1 * (1.0 + ends);
                    sizes[2] += k2 * (1.0 + 2.0 * ends);
                });
                (k, sizes)
            },
        );
        Some(ChordReference {
            inverse,
            gradient: None,
            hessian: None,
            subintervals,
            unresolved,
        })
    }

    /// `(λ1, κ)` of a pose the reference rules take: finite, `λ1 > 0`, `2κ r_So < λ1`.
    fn reference_pose(&self, y: [f64; 3]) -> Option<(f64, f64)> {
        let kappa = y[1].hypot(y[2]);
        let inside = y.iter().all(|v| v.is_finite())
            && y[0] > 0.0
            && 2.0 * kappa * self.outer_radius_m < y[0];
        inside.then_some((y[0], kappa))
    }

    /// Lower bounds of `K_m`, m = 1, 2, 3 (`A (λ1 + 2κ r_So)^(−m)`): the reference rules' scale.
    fn reference_scale(&self, lambda1: f64, kappa: f64) -> [f64; 3] {
        let s_max = lambda1 + 2.0 * kappa * self.outer_radius_m;
        let area = self.area_m2;
        [area / s_max, area / (s_max * s_max), area / s_max.powi(3)]
    }
}

/// `Σ_pieces ∫ f(x) dx` by adaptive Gauss–Legendre on each piece between consecutive
/// `breaks`, after `x = m − h cos t`: a subinterval of t is bisected until its rule and its
/// halves agree to [`REFERENCE_TOL`] of `scales` (or to rounding), at most [`REFERENCE_DEPTH`]
/// times. `f` gives the integrand's values and the sizes its rounding is relative to. Returns the
/// sums, the number of subintervals taken and how many of them were taken at the limit.
fn adaptive_pieces<const N: usize>(
    breaks: &[f64],
    scales: [f64; N],
    mut f: impl FnMut(PieceNode) -> ([f64; N], [f64; N]),
) -> ([f64; N], usize, usize) {
    let rule = gauss_legendre(REFERENCE_POINTS);
    let mut total = [0.0; N];
    let (mut count, mut unresolved) = (0, 0);
    for w in breaks.windows(2) {
        let (a, b) = (w[0], w[1]);
        if b - a <= 0.0 {
            continue;
        }
        let (m, h) = (0.5 * (a + b), 0.5 * (b - a));
        // The rule on [t0, t1]: the sums and the sums of their absolute values.
        let mut gauss = |t0: f64, t1: f64| {
            let (tm, th) = (0.5 * (t0 + t1), 0.5 * (t1 - t0));
            let (mut sum, mut abs) = ([0.0; N], [0.0; N]);
            for &(u, wu) in &rule {
                let t = tm + th * u;
                let (sin_half, cos_half) = (0.5 * t).sin_cos();
                let node = PieceNode {
                    x: m - h * t.cos(),
                    from_a: 2.0 * h * sin_half * sin_half,
                    to_b: 2.0 * h * cos_half * cos_half,
                    a,
                    b,
                };
                // dx = h sin t dt.
                let weight = wu * th * h * t.sin();
                let (values, sizes) = f(node);
                for i in 0..N {
                    sum[i] += weight * values[i];
                    abs[i] += (weight * sizes[i]).abs();
                }
            }
            (sum, abs)
        };
        // Four quarters to start, so that no feature hides between the first nodes.
        let quarter = 0.25 * std::f64::consts::PI;
        let mut todo: Vec<(f64, f64, [f64; N], u32)> = (0..4)
            .map(|q| {
                let (t0, t1) = (q as f64 * quarter, (q + 1) as f64 * quarter);
                (t0, t1, gauss(t0, t1).0, 0)
            })
            .collect();
        while let Some((t0, t1, whole, depth)) = todo.pop() {
            let tm = 0.5 * (t0 + t1);
            let (left, left_abs) = gauss(t0, tm);
            let (right, right_abs) = gauss(tm, t1);
            let converged = (0..N).all(|i| {
                let halves = left[i] + right[i];
                let noise = 64.0 * f64::EPSILON * (left_abs[i] + right_abs[i]);
                (halves - whole[i]).abs() <= (REFERENCE_TOL * scales[i]).max(noise)
            });
            if converged || depth >= REFERENCE_DEPTH || count >= REFERENCE_MAX_SUBINTERVALS {
                for i in 0..N {
                    total[i] += left[i] + right[i];
                }
                count += 2;
                unresolved += usize::from(!converged);
            } else {
                todo.push((t0, tm, left, depth + 1));
                todo.push((tm, t1, right, depth + 1));
            }
        }
    }
    (total, count, unresolved)
}

/// The Z-intervals `(lo, hi)` of Ω on the slice at a piece node (as `slice_intervals`, with each
/// chord's half-width `√((x − e_lo)(e_hi − x))` from the node's exact distances to the piece
/// ends); `cuts` is scratch space. Returns the total length of the body's chord and of the cuts
/// (the size the slice's rounding is relative to).
fn exact_intervals(
    node: PieceNode,
    ro: f64,
    ri: f64,
    holes: &[Disc],
    cuts: &mut Vec<(f64, f64)>,
    part: impl FnMut(f64, f64),
) -> f64 {
    // Half-width of the chord of a circle (centre abscissa c, radius r), if the slice cuts it.
    let chord = |c: f64, r: f64| {
        let (from_lo, to_hi) = (node.minus(c - r), -node.minus(c + r));
        (from_lo > 0.0 && to_hi > 0.0).then(|| (from_lo * to_hi).sqrt())
    };
    let Some(half) = chord(0.0, ro) else {
        return 0.0;
    };
    cuts.clear();
    if ri > 0.0 {
        if let Some(w) = chord(0.0, ri) {
            cuts.push((-w, w));
        }
    }
    for h in holes {
        if let Some(w) = chord(h.centre_m[0], h.radius_m) {
            cuts.push((h.centre_m[1] - w, h.centre_m[1] + w));
        }
    }
    merge_cuts(half, cuts, part);
    2.0 * half + cuts.iter().map(|c| c.1 - c.0).sum::<f64>()
}
