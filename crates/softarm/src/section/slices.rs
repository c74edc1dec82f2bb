//! The slice rule of the chord section (the independent cross-check of the boundary rule): Ω
//! sliced along the fixed X axis, exact in Z, Gauss–Legendre in X (see the parent module).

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
