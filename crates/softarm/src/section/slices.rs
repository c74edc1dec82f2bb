//! The slice rule of the chord section (the independent cross-check of the boundary rule): Ω
//! sliced along the fixed X axis, exact in Z, Gauss–Legendre in X (see the parent module).

use super::{Disc, Section, Taylor3};
use crate::math::{
    atanh_c, atanh_c_taylor, atanh_c_taylor0, atanh_c_taylor1, gauss_legendre, Scalar,
};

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
