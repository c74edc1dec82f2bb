//! The module's cross-section Ω (MODEL.md §3): the annulus `r_Si ≤ |P| ≤ r_So` minus every chamber
//! disc, and the two ways of integrating the Rivlin strain-energy density over it.
//!
//! * **Closed** (full-disc subtraction): `∫_Ω = J(0, r_So) − J(0, r_Si) − Σ_j J(x0_j, r_oi)`, valid
//!   when the holes lie inside the annulus and are disjoint.
//! * **Chord** (always valid): Ω sliced along the section's fixed X axis. At each abscissa X the
//!   slice is a union of Z-intervals; the integrand is affine in η = a·P apart from the term
//!   `1/(λ1(λ1 + 2η))`, whose Z-integral over an interval is exact (`atanh`), so only the
//!   X-direction is integrated numerically: Gauss–Legendre on each piece between breakpoints (circle
//!   extents and circle–circle intersections) after `X = m − h cos t`, which makes the
//!   square-root ends of the chords smooth. Slicing in a fixed direction, rather than along the
//!   Rivlin abscissa, keeps the quadrature independent of the bending direction φ, which is
//!   undefined at the straight pose: values and all derivatives stay exact at θ = 0.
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
    stations: Vec<Station>,
    /// The stations' intervals flattened for the hot loop: (X, weight, z_mid, half-width).
    cells: Vec<[f64; 4]>,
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
        let stations = chord_stations(ro, ri, &holes, CHORD_POINTS_PER_PIECE);
        let area_m2 = stations
            .iter()
            .map(|s| s.weight * s.intervals.iter().map(|&(_, h)| 2.0 * h).sum::<f64>())
            .sum();
        let first_moment_m3 = [
            stations
                .iter()
                .map(|s| s.weight * s.x * s.intervals.iter().map(|&(_, h)| 2.0 * h).sum::<f64>())
                .sum(),
            stations
                .iter()
                .map(|s| s.weight * s.intervals.iter().map(|&(m, h)| 2.0 * h * m).sum::<f64>())
                .sum(),
        ];
        // A closed section uses the exact area and first moment of its discs, so the closed form
        // stays independent of the chord quadrature (they are compared in tests).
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
            (area_m2, first_moment_m3)
        };
        let section = Section {
            outer_radius_m: ro,
            passage_radius_m: ri,
            holes,
            mode,
            area_m2,
            first_moment_m3,
            cells: stations
                .iter()
                .flat_map(|st| {
                    st.intervals
                        .iter()
                        .map(move |&(zm, h)| [st.x, st.weight, zm, h])
                })
                .collect(),
            stations,
        };
        (Some(section), f)
    }

    /// `∫_Ω dA / (λ1 + 2 a·P)` by the chord quadrature (exact in Z, Gauss in X), where
    /// `a = (a_X, a_Z)` \[1/m\] is the gradient of η = κx over the section.
    ///
    /// The integral is a function of the three numbers `y = (λ1, a_X, a_Z)`: its value, gradient
    /// and Hessian in y are accumulated in f64 over the stations (closed-form derivatives of each
    /// interval's integral) and lifted to the scalar type once by its second-order Taylor
    /// expansion — exact for every scalar up to second order, and 4–10× faster than carrying dual
    /// numbers through every station.
    pub fn chord_inverse_integral<S: Scalar>(&self, lambda1: S, a: [S; 2]) -> S {
        if S::NDERIV > 2 {
            return self.chord_inverse_integral_direct(lambda1, a);
        }
        let y = [lambda1.re(), a[0].re(), a[1].re()];
        let order = S::NDERIV;
        let (mut k0, mut g, mut h) = (0.0, [0.0; 3], [0.0; 6]);
        match order {
            0 => {
                for &[x, wt, zm, hw] in &self.cells {
                    let inv = 1.0 / (y[0] + 2.0 * (y[1] * x + y[2] * zm));
                    let u = 2.0 * hw * y[2] * inv;
                    k0 += wt * 2.0 * hw * inv * atanh_c_taylor0(u * u);
                }
            }
            1 => {
                for &[x, wt, zm, hw] in &self.cells {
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
                for &[x, wt, zm, hw] in &self.cells {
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
        if order == 0 {
            return S::from(k0);
        }
        // Second-order Taylor lift in the three variables.
        let d = [
            lambda1 - S::from(y[0]),
            a[0] - S::from(y[1]),
            a[1] - S::from(y[2]),
        ];
        let mut out = S::from(k0);
        for i in 0..3 {
            out += d[i] * S::from(g[i]);
        }
        if order >= 2 {
            let half = |x: f64| S::from(0.5 * x);
            out += d[0] * (d[0] * half(h[0]) + d[1] * S::from(h[1]) + d[2] * S::from(h[2]))
                + d[1] * (d[1] * half(h[3]) + d[2] * S::from(h[4]))
                + d[2] * d[2] * half(h[5]);
        }
        out
    }

    /// The same integral with the scalar type carried through every station (any derivative
    /// order; the reference for [`chord_inverse_integral`](Self::chord_inverse_integral)).
    pub fn chord_inverse_integral_direct<S: Scalar>(&self, lambda1: S, a: [S; 2]) -> S {
        let two = S::from(2.0);
        let ax2 = a[0] * two;
        let az = a[1];
        let mut total = S::zero();
        for st in &self.stations {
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

    /// Number of (station, interval) cells of the chord quadrature.
    pub fn cell_count(&self) -> usize {
        self.cells.len()
    }

    /// Number of quadrature stations (for diagnostics and benchmarks).
    pub fn station_count(&self) -> usize {
        self.stations.len()
    }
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
        let got = s.unwrap().area_m2;
        assert!((got - want).abs() < 1e-14 * want, "{got} vs {want}");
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
