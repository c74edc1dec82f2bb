//! The scalar type of the model and the AD-safe special functions it needs.
//!
//! Every energy, map and residual is written once, generic over [`Scalar`]: with `f64` it gives
//! values, with num-dual's `DualVec`/`Dual2Vec` exact gradients and Hessians from the same code.
//! The straight pose (θ = 0) is the rest state, so nothing here may divide by θ: the kinematics uses
//! entire functions of `s = θ²` whose Taylor series are used below a threshold (ECOSYSTEM.md).

use nalgebra::{Matrix3, Vector3};
use num_dual::DualNum;

/// A real number or a (hyper-)dual number over `f64`.
pub trait Scalar: DualNum<Primitive = f64> + nalgebra::RealField + Copy + Send + Sync {}
impl<T: DualNum<Primitive = f64> + nalgebra::RealField + Copy + Send + Sync> Scalar for T {}

/// 3-vector of scalars.
pub type Vec3<S> = Vector3<S>;
/// 3×3 matrix of scalars.
pub type Mat3<S> = Matrix3<S>;

/// Lift an `f64` constant into the scalar type.
#[inline(always)]
pub fn c<S: Scalar>(x: f64) -> S {
    S::from(x)
}

/// Real part (value) of a scalar.
#[inline(always)]
pub fn re<S: Scalar>(x: S) -> f64 {
    x.re()
}

// Below this s = θ² the Taylor series are used. At s = 0.01 the first omitted term of each series is
// < 1e-22 relative: the series and the closed forms agree to rounding across the threshold.
const SERIES_BELOW: f64 = 1e-2;

/// Evaluates `Σ_k (−s)^k / (2k + a)!`-type series `Σ_k coef[k] s^k` by Horner's rule.
#[inline(always)]
fn horner<S: Scalar>(s: S, coef: &[f64]) -> S {
    let mut acc = c::<S>(coef[coef.len() - 1]);
    for &a in coef[..coef.len() - 1].iter().rev() {
        acc = acc * s + c::<S>(a);
    }
    acc
}

/// Inverse factorials with alternating sign: `(−1)^k / (2k + off)!` for k = 0..8.
const fn alt_inv_fact(off: usize) -> [f64; 8] {
    let mut out = [0.0; 8];
    let mut k = 0;
    while k < 8 {
        let n = 2 * k + off;
        let mut f = 1.0;
        let mut i = 2;
        while i <= n {
            f *= i as f64;
            i += 1;
        }
        out[k] = if k % 2 == 0 { 1.0 / f } else { -1.0 / f };
        k += 1;
    }
    out
}
const SIN_SERIES: [f64; 8] = alt_inv_fact(1); // sin√s/√s = Σ (−s)^k/(2k+1)!
const COS_SERIES: [f64; 8] = alt_inv_fact(2); // (1−cos√s)/s = Σ (−s)^k/(2k+2)!
const D_SERIES: [f64; 8] = alt_inv_fact(3); // (1 − S(s))/s = Σ (−s)^k/(2k+3)!

/// `S(s) = sin√s / √s` (= sin θ / θ with s = θ²), entire; `S(0) = 1`.
pub fn sin_c<S: Scalar>(s: S) -> S {
    if s.re() < SERIES_BELOW {
        horner(s, &SIN_SERIES)
    } else {
        let t = s.sqrt();
        t.sin() / t
    }
}

/// `C(s) = (1 − cos√s) / s` (= (1 − cos θ)/θ²), entire; `C(0) = 1/2`.
pub fn cos_c<S: Scalar>(s: S) -> S {
    if s.re() < SERIES_BELOW {
        horner(s, &COS_SERIES)
    } else {
        let t = s.sqrt();
        (S::one() - t.cos()) / s
    }
}

/// `D(s) = (1 − S(s)) / s` (= (θ − sin θ)/θ³), entire; `D(0) = 1/6`.
pub fn d_c<S: Scalar>(s: S) -> S {
    if s.re() < SERIES_BELOW {
        horner(s, &D_SERIES)
    } else {
        let t = s.sqrt();
        (S::one() - t.sin() / t) / s
    }
}

/// `(S(s), C(s))` together: one square root and one `sin_cos` above the series threshold.
pub fn sin_cos_c<S: Scalar>(s: S) -> (S, S) {
    if s.re() < SERIES_BELOW {
        (horner(s, &SIN_SERIES), horner(s, &COS_SERIES))
    } else {
        let t = s.sqrt();
        let (sn, cs) = t.sin_cos();
        (sn / t, (S::one() - cs) / s)
    }
}

/// `(S, C, S′, C′)` at s together (see [`sin_c_d`], [`cos_c_d`], [`trig_all`]).
pub fn sin_cos_c_d<S: Scalar>(s: S) -> (S, S, S, S) {
    let [sc, cc, _, dsc, dcc] = trig_all(s);
    (sc, cc, dsc, dcc)
}

/// `(S, C, D, S′, C′)` at s together: everything the kinematics and its Jacobians need, from one
/// square root and one `sin_cos`.
pub fn trig_all<S: Scalar>(s: S) -> [S; 5] {
    if s.re() < SERIES_BELOW {
        [
            horner(s, &SIN_SERIES),
            horner(s, &COS_SERIES),
            horner(s, &D_SERIES),
            horner(s, &derivative_series(&SIN_SERIES)),
            horner(s, &derivative_series(&COS_SERIES)),
        ]
    } else {
        let t = s.sqrt();
        let (sn, cs) = t.sin_cos();
        let inv = s.recip();
        let sc = sn / t;
        let cc = (S::one() - cs) * inv;
        [
            sc,
            cc,
            (S::one() - sc) * inv,
            (cs - sc) * inv * c::<S>(0.5),
            (sc * c::<S>(0.5) - cc) * inv,
        ]
    }
}

/// [`trig_all`] at `s = θ²` and `(S, C, S′, C′)` at `s/4` (the half arc), in f64 from one
/// `sin_cos(θ/2)`: with `x = θ/2`, `S(s) = S(x²) cos x`, `C(s) = S(x²)²/2` and
/// `C(x²) = S(x²)²/(1 + cos x)` (no cancellation; `(1 − cos x)/x²` once `cos x < 0`); the
/// derivatives by the closed forms of [`trig_all`], series below its threshold.
pub fn trig_all_with_half(s: f64) -> ([f64; 5], [f64; 4]) {
    let s4 = 0.25 * s;
    let half_series = |s4: f64| {
        [
            horner(s4, &SIN_SERIES),
            horner(s4, &COS_SERIES),
            horner(s4, &derivative_series(&SIN_SERIES)),
            horner(s4, &derivative_series(&COS_SERIES)),
        ]
    };
    if s < SERIES_BELOW {
        return (trig_all(s), half_series(s4));
    }
    let x = 0.5 * s.sqrt();
    let (sh, ch) = x.sin_cos();
    let sc4 = sh / x;
    let cc4 = if ch >= 0.0 {
        sc4 * sc4 / (1.0 + ch)
    } else {
        (1.0 - ch) / s4
    };
    let (sc, cc) = (sc4 * ch, 0.5 * sc4 * sc4);
    let cos_t = 1.0 - 2.0 * sh * sh;
    let inv = 1.0 / s;
    let full = [
        sc,
        cc,
        (1.0 - sc) * inv,
        (cos_t - sc) * inv * 0.5,
        (sc * 0.5 - cc) * inv,
    ];
    let half = if s4 < SERIES_BELOW {
        let [_, _, d_sc4, d_cc4] = half_series(s4);
        [sc4, cc4, d_sc4, d_cc4]
    } else {
        let inv4 = 4.0 * inv;
        [sc4, cc4, (ch - sc4) * inv4 * 0.5, (sc4 * 0.5 - cc4) * inv4]
    };
    (full, half)
}

/// `(C(s), D(s))` together (see [`trig_all`]).
pub fn cos_d_c<S: Scalar>(s: S) -> (S, S) {
    let [_, cc, dc, _, _] = trig_all(s);
    (cc, dc)
}

/// `dS/ds = (cos θ − S)/(2s)`, entire (series below the threshold); `S'(0) = −1/6`.
pub fn sin_c_d<S: Scalar>(s: S) -> S {
    if s.re() < SERIES_BELOW {
        horner(s, &derivative_series(&SIN_SERIES))
    } else {
        let t = s.sqrt();
        (t.cos() - t.sin() / t) / (s * c::<S>(2.0))
    }
}

/// `dC/ds = (S/2 − C)/s`, entire (series below the threshold); `C'(0) = −1/24`.
pub fn cos_c_d<S: Scalar>(s: S) -> S {
    if s.re() < SERIES_BELOW {
        horner(s, &derivative_series(&COS_SERIES))
    } else {
        (sin_c(s) * c::<S>(0.5) - cos_c(s)) / s
    }
}

/// Coefficients of the derivative of a power series `Σ a_k s^k`.
const fn derivative_series(a: &[f64; 8]) -> [f64; 7] {
    let mut d = [0.0; 7];
    let mut k = 0;
    while k < 7 {
        d[k] = (k + 1) as f64 * a[k + 1];
        k += 1;
    }
    d
}

/// Coefficients of the derivative of a power series of 7 terms `Σ a_k s^k`.
const fn derivative_series7(a: &[f64; 7]) -> [f64; 6] {
    let mut d = [0.0; 6];
    let mut k = 0;
    while k < 6 {
        d[k] = (k + 1) as f64 * a[k + 1];
        k += 1;
    }
    d
}

/// Below this s = θ² [`trig_second`] uses the series: the closed forms divide differences by s
/// twice, the series' first omitted term is below 1e-16 relative up to here.
const SECOND_SERIES_BELOW: f64 = 0.25;

/// `(D′, S″, C″)` at s in f64 (derivatives in s of [`d_c`], [`sin_c`], [`cos_c`]): what the second
/// derivatives of the kinematics need beyond [`trig_all`]. Above the threshold from the
/// identities `s D′ = −(S′ + D)`, `S″ = (D′ − C′)/2`, `s C″ = S′/2 − 2C′`; entire, series below.
pub fn trig_second(s: f64) -> [f64; 3] {
    let [sc, _, _, dsc, dcc] = trig_all(s);
    trig_second_from(s, sc, dsc, dcc)
}

/// [`trig_second`] from `S`, `S′`, `C′` at s already evaluated (by [`trig_all`] or, at the half
/// arc, [`trig_all_with_half`]): no further trigonometric function.
pub fn trig_second_from(s: f64, sc: f64, dsc: f64, dcc: f64) -> [f64; 3] {
    if s < SECOND_SERIES_BELOW {
        const D1: [f64; 7] = derivative_series(&D_SERIES);
        const S2: [f64; 6] = derivative_series7(&derivative_series(&SIN_SERIES));
        const C2: [f64; 6] = derivative_series7(&derivative_series(&COS_SERIES));
        return [horner(s, &D1), horner(s, &S2), horner(s, &C2)];
    }
    let inv = 1.0 / s;
    let d = (1.0 - sc) * inv;
    let dd = -(dsc + d) * inv;
    [dd, 0.5 * (dd - dcc), (0.5 * dsc - 2.0 * dcc) * inv]
}

/// Evaluates `f(x)` for a scalar `x` from `f`, `f′`, `f″` at `x.re()` by the second-order Taylor
/// lift `f0 + δ f1 + δ² f2/2` with `δ = x − x.re()` (zero value part). Exact for every scalar type
/// that carries derivatives up to second order (f64, dual, hyper-dual, Dual2), which is what the
/// model uses; it replaces a long chain of dual operations by three.
#[inline(always)]
pub fn lift2<S: Scalar>(x: S, f0: f64, f1: f64, f2: f64) -> S {
    debug_assert!(S::NDERIV <= 2, "lift2 is exact only to second order");
    let d = x - c::<S>(x.re());
    d * (d * c::<S>(0.5 * f2) + c::<S>(f1)) + c::<S>(f0)
}

/// `2 atanh(s) = ln((1 + s)/(1 − s))` for `|s| < 1` (f64) — `ln(1 + x)` with `s = x/(2 + x)`.
/// Inline odd series `2 Σ s^(2k+1)/(2k+1)` for `|s| < 0.2` (9 terms below |s| = 0.05, 13 up to
/// 0.2: the first omitted one is below 6e-19 relative), else the library `atanh`. No cancellation
/// at `s → 0`, and no call into libm on the chamber hot path (usable poses give `|s| < 0.2`).
#[inline]
pub fn two_atanh(s: f64) -> f64 {
    let s2 = s * s;
    if s2 < 0.0025 {
        2.0 * s * (1.0 + s2 * estrin8(s2, &first::<8, 22>(&ATANH_SERIES_TAIL)))
    } else if s2 < 0.04 {
        let c = &ATANH_SERIES_TAIL;
        let s4 = (s2 * s2) * (s2 * s2);
        let s8 = s4 * s4;
        let head = estrin8(s2, &first::<8, 22>(c));
        let tail = (c[8] + c[9] * s2) + (s2 * s2) * (c[10] + c[11] * s2);
        2.0 * s * (1.0 + s2 * (head + s8 * tail))
    } else {
        2.0 * s.atanh()
    }
}

/// `1/(2k + 3)` for k = 0..: the tail of [`ATANH_SERIES`] after its leading 1.
const ATANH_SERIES_TAIL: [f64; 22] = {
    let mut a = [0.0; 22];
    let mut k = 0;
    while k < 22 {
        a[k] = 1.0 / (2 * k + 3) as f64;
        k += 1;
    }
    a
};

/// `A·B` for 3×3 matrices, written out: nalgebra's generic product routes dual-number scalars
/// through its BLAS-like kernels (copies of every scalar), several times slower here.
#[inline]
pub fn mul33<S: Scalar>(a: &Mat3<S>, b: &Mat3<S>) -> Mat3<S> {
    Mat3::from_fn(|i, j| a[(i, 0)] * b[(0, j)] + a[(i, 1)] * b[(1, j)] + a[(i, 2)] * b[(2, j)])
}

/// `A·v` for a 3×3 matrix (see [`mul33`]).
#[inline]
pub fn mul3v<S: Scalar>(a: &Mat3<S>, v: &Vec3<S>) -> Vec3<S> {
    Vec3::from_fn(|i, _| a[(i, 0)] * v[0] + a[(i, 1)] * v[1] + a[(i, 2)] * v[2])
}

/// `Aᵀ·v` for a 3×3 matrix (see [`mul33`]).
#[inline]
pub fn mul3tv<S: Scalar>(a: &Mat3<S>, v: &Vec3<S>) -> Vec3<S> {
    Vec3::from_fn(|i, _| a[(0, i)] * v[0] + a[(1, i)] * v[1] + a[(2, i)] * v[2])
}

/// The cross-product matrix `[v]×`.
pub fn skew<S: Scalar>(v: &Vec3<S>) -> Mat3<S> {
    let z = S::zero();
    Mat3::new(z, -v[2], v[1], v[2], z, -v[0], -v[1], v[0], z)
}

/// `Ry(a)`: rotation by `a` about +y (x towards −z), MODEL.md §1.
pub fn rot_y<S: Scalar>(a: S) -> Mat3<S> {
    let (s, co) = a.sin_cos();
    let z = S::zero();
    let o = S::one();
    Mat3::new(co, z, s, z, o, z, -s, z, co)
}

/// Gauss–Legendre nodes and weights on \[−1, 1\].
///
/// Written here (Newton on the three-term recurrence, ~20 lines) because the quadrature crates
/// either pull another nalgebra version or give no control over accuracy; nodes are accurate to
/// rounding for the orders used (≤ 128).
pub fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    let mut out = vec![(0.0, 0.0); n];
    let nf = n as f64;
    for i in 0..n.div_ceil(2) {
        // Tricomi's initial guess, then Newton.
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (nf + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let kf = k as f64;
                let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
                p0 = p1;
                p1 = p2;
            }
            let pn = if n == 0 { 1.0 } else { p1 };
            let pm = if n == 0 { 0.0 } else { p0 };
            dp = nf * (x * pn - pm) / (x * x - 1.0);
            let dx = pn / dp;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        out[i] = (-x, w);
        out[n - 1 - i] = (x, w);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::SVector;
    use num_dual::{hessian, Dual2SVec64};

    #[test]
    fn series_and_closed_forms_agree_at_the_threshold() {
        for s in [SERIES_BELOW * (1.0 - 1e-12), SERIES_BELOW * (1.0 + 1e-12)] {
            let t = f64::sqrt(s);
            assert!((sin_c(s) - t.sin() / t).abs() < 4e-16);
            assert!((cos_c(s) - (1.0 - t.cos()) / s).abs() < 1e-13);
            assert!((d_c(s) - (1.0 - t.sin() / t) / s).abs() < 1e-11);
        }
        assert_eq!(sin_c(0.0), 1.0);
        assert_eq!(cos_c(0.0), 0.5);
        assert!((d_c(0.0f64) - 1.0 / 6.0).abs() < 1e-17);
    }

    /// Against the 8-term series (exact to < 1e-19 for s ≤ 0.5) and, beyond, [`trig_all`]. The
    /// derivative closed forms cancel just above the series threshold (`(S/2 − C)/s` at s = 0.01
    /// keeps ~12 digits), hence the 1e-11 relative bound on them.
    #[test]
    fn half_angle_trig_matches_the_direct_forms() {
        let series = |s: f64| {
            [
                horner(s, &SIN_SERIES),
                horner(s, &COS_SERIES),
                horner(s, &D_SERIES),
                horner(s, &derivative_series(&SIN_SERIES)),
                horner(s, &derivative_series(&COS_SERIES)),
            ]
        };
        let reference = |s: f64| if s <= 0.5 { series(s) } else { trig_all(s) };
        for s in [
            0.0, 1e-6, 9.9e-3, 0.0101, 0.039, 0.041, 0.3, 0.6, 2.0, 9.0, 20.0, 39.0,
        ] {
            let (full, half) = trig_all_with_half(s);
            let (want, want_half) = (reference(s), reference(0.25 * s));
            // trig_all's `(1 − cos θ)/θ²` itself cancels as θ → 2π (1e-13 at θ = 6.24).
            let tol = |i: usize| match (i < 2, s <= 0.5) {
                (true, true) => 1e-15,
                (true, false) => 1e-12,
                _ => 1e-11,
            };
            for i in 0..5 {
                assert!(
                    (full[i] - want[i]).abs() <= tol(i) * want[i].abs(),
                    "s = {s}, full[{i}]: {} vs {}",
                    full[i],
                    want[i]
                );
            }
            for (i, j) in [(0, 0), (1, 1), (2, 3), (3, 4)] {
                assert!(
                    (half[i] - want_half[j]).abs() <= tol(i) * want_half[j].abs(),
                    "s = {s}, half[{i}]: {} vs {}",
                    half[i],
                    want_half[j]
                );
            }
        }
    }

    #[test]
    fn derivatives_of_entire_functions_are_exact_at_zero() {
        // d/ds S = −1/6, d²/ds² S = 2/120 at s = 0; d/ds C = −1/24.
        let (v, g, h) = hessian(
            |x: SVector<Dual2SVec64<1>, 1>| sin_c(x[0]),
            &SVector::from([0.0]),
        );
        assert_eq!(v, 1.0);
        assert!((g[0] + 1.0 / 6.0).abs() < 1e-17);
        assert!((h[(0, 0)] - 2.0 / 120.0).abs() < 1e-17);
        let (_, g, _) = hessian(
            |x: SVector<Dual2SVec64<1>, 1>| cos_c(x[0]),
            &SVector::from([0.0]),
        );
        assert!((g[0] + 1.0 / 24.0).abs() < 1e-17);
    }

    #[test]
    fn gauss_legendre_integrates_polynomials_exactly() {
        for n in [1, 2, 5, 16, 31, 64] {
            let rule = gauss_legendre(n);
            assert!((rule.iter().map(|&(_, w)| w).sum::<f64>() - 2.0).abs() < 1e-13);
            // ∫_{-1}^{1} x^(2n−2) = 2/(2n−1)
            let k = 2 * n as i32 - 2;
            let got: f64 = rule.iter().map(|&(x, w)| w * x.powi(k)).sum();
            assert!((got - 2.0 / (k as f64 + 1.0)).abs() < 1e-13, "n = {n}");
        }
    }
}

/// `T(e2) = atanh(√e2)/√e2 = Σ e2^k/(2k+1)`, analytic for `e2 < 1` (also for `e2 < 0`, where it is
/// `atan(√−e2)/√−e2`); `T(0) = 1`. Evaluated in f64 with its first two derivatives and lifted
/// ([`lift2`]): this sits in the innermost loop of the chord section.
pub fn atanh_c<S: Scalar>(e2: S) -> S {
    match S::NDERIV {
        0 => atanh_c_direct(e2),
        1 => {
            let (t0, t1) = atanh_c_taylor1(e2.re());
            lift2(e2, t0, t1, 0.0)
        }
        2 => {
            let (t0, t1, t2) = atanh_c_taylor(e2.re());
            lift2(e2, t0, t1, t2)
        }
        _ => atanh_c_direct(e2),
    }
}

/// `T` at `e` (f64).
#[inline]
pub fn atanh_c_taylor0(e: f64) -> f64 {
    if e.abs() < 1e-3 {
        horner_f64(e, &first::<6, 22>(&ATANH_SERIES))
    } else if e.abs() < ATANH_SERIES_BELOW {
        horner_f64(e, &first::<11, 22>(&ATANH_SERIES))
    } else {
        atanh_c_direct(e)
    }
}

/// `T` and `T′` at `e` (f64).
#[inline]
pub fn atanh_c_taylor1(e: f64) -> (f64, f64) {
    if e.abs() < 1e-3 {
        // 6 terms: 1e-3^6 < 1e-17.
        (
            horner_f64(e, &first::<6, 22>(&ATANH_SERIES)),
            horner_f64(e, &first::<6, 21>(&ATANH_D1)),
        )
    } else if e.abs() < ATANH_SERIES_BELOW {
        (
            horner_f64(e, &first::<11, 22>(&ATANH_SERIES)),
            horner_f64(e, &first::<11, 21>(&ATANH_D1)),
        )
    } else {
        let t0 = atanh_c_direct(e);
        (t0, (1.0 / (1.0 - e) - t0) / (2.0 * e))
    }
}

/// Below this |e| the series are used (11 terms: 0.01^11 < 1e-22; the closed-form derivatives
/// lose ~log10(1/e) and 2·log10(1/e) digits above it, i.e. at most 2 and 4).
const ATANH_SERIES_BELOW: f64 = 0.01;

const fn first<const M: usize, const N: usize>(a: &[f64; N]) -> [f64; M] {
    let mut out = [0.0; M];
    let mut k = 0;
    while k < M {
        out[k] = a[k];
        k += 1;
    }
    out
}

/// `Σ_(k<8) c_k x^k` by Estrin's scheme: three levels of independent multiply–adds instead of
/// Horner's chain of seven (the hot paths are latency-bound).
#[inline(always)]
fn estrin8(x: f64, c: &[f64; 8]) -> f64 {
    let x2 = x * x;
    let x4 = x2 * x2;
    let p01 = c[0] + c[1] * x;
    let p23 = c[2] + c[3] * x;
    let p45 = c[4] + c[5] * x;
    let p67 = c[6] + c[7] * x;
    (p01 + x2 * p23) + x4 * (p45 + x2 * p67)
}

#[inline(always)]
fn horner_f64<const N: usize>(x: f64, coef: &[f64; N]) -> f64 {
    let mut acc = coef[N - 1];
    for k in (0..N - 1).rev() {
        acc = acc * x + coef[k];
    }
    acc
}

/// `T`, `T′`, `T″` at `e` (f64).
pub fn atanh_c_taylor(e: f64) -> (f64, f64, f64) {
    if e.abs() < 1e-3 {
        (
            horner_f64(e, &first::<6, 22>(&ATANH_SERIES)),
            horner_f64(e, &first::<7, 21>(&ATANH_D1)),
            horner_f64(e, &first::<8, 20>(&ATANH_D2)),
        )
    } else if e.abs() < ATANH_SERIES_BELOW {
        (
            horner_f64(e, &first::<11, 22>(&ATANH_SERIES)),
            horner_f64(e, &first::<11, 21>(&ATANH_D1)),
            horner_f64(e, &first::<11, 20>(&ATANH_D2)),
        )
    } else {
        let t0 = atanh_c_direct(e);
        let w = 1.0 / (1.0 - e);
        let t1 = (w - t0) / (2.0 * e);
        let t2 = (w * w - 3.0 * t1) / (2.0 * e);
        (t0, t1, t2)
    }
}

const ATANH_D1: [f64; 21] = {
    let mut a = [0.0; 21];
    let mut k = 0;
    while k < 21 {
        a[k] = (k + 1) as f64 / (2 * k + 3) as f64;
        k += 1;
    }
    a
};

const ATANH_D2: [f64; 20] = {
    let mut a = [0.0; 20];
    let mut k = 0;
    while k < 20 {
        a[k] = ((k + 1) * (k + 2)) as f64 / (2 * k + 5) as f64;
        k += 1;
    }
    a
};

fn atanh_c_direct<S: Scalar>(e2: S) -> S {
    let x = e2.re();
    if x.abs() < 0.02 {
        // 11 terms: the first omitted one is 0.02^11/23 < 1e-20.
        horner(e2, &ATANH_SERIES[..11])
    } else if x > 0.0 {
        let t = e2.sqrt();
        t.atanh() / t
    } else {
        let t = (-e2).sqrt();
        t.atan() / t
    }
}

/// `(T(e2) − 1 − e2/3)/e2² = Σ_{k≥2} e2^(k−2)/(2k+1)`, analytic for `e2 < 1`; value 1/5 at 0.
pub fn atanh_c_rest<S: Scalar>(e2: S) -> S {
    if e2.re().abs() < 0.1 {
        // 20 terms: 0.1^20/45 < 1e-21.
        horner(e2, &ATANH_SERIES[2..22])
    } else {
        (atanh_c(e2) - S::one() - e2 / c::<S>(3.0)) / (e2 * e2)
    }
}

const ATANH_SERIES: [f64; 22] = {
    let mut a = [0.0; 22];
    let mut k = 0;
    while k < 22 {
        a[k] = 1.0 / (2 * k + 1) as f64;
        k += 1;
    }
    a
};

#[cfg(test)]
mod atanh_tests {
    use super::*;

    /// The inline series of `two_atanh` against the library `ln_1p` (within 2 ulp, both sides of
    /// the switch at |s| = 0.2).
    #[test]
    fn two_atanh_is_ln1p() {
        for i in -400..=400 {
            let s = i as f64 * 6e-4 + 1e-7;
            let x = 2.0 * s / (1.0 - s);
            let (got, want) = (two_atanh(s), x.ln_1p());
            assert!(
                (got - want).abs() <= 4.5e-16 * want.abs(),
                "s = {s}: {got} vs {want}"
            );
        }
        assert_eq!(two_atanh(0.0), 0.0);
        assert!((two_atanh(0.5) - 3f64.ln()).abs() < 1e-15);
    }

    #[test]
    fn lifted_atanh_c_has_exact_derivatives() {
        use nalgebra::SVector;
        use num_dual::{hessian, Dual2SVec64};
        for e in [0.0, 0.05, -0.05, 0.099, 0.101, 0.4, -0.4, 0.9] {
            let (v, g, h) = hessian(
                |x: SVector<Dual2SVec64<1>, 1>| atanh_c(x[0]),
                &SVector::from([e]),
            );
            let (v2, g2, h2) = hessian(
                |x: SVector<Dual2SVec64<1>, 1>| atanh_c_direct(x[0]),
                &SVector::from([e]),
            );
            assert!((v - v2).abs() < 1e-15 && (g[0] - g2[0]).abs() < 1e-13 * g2[0].abs().max(1.0));
            assert!(
                (h[(0, 0)] - h2[(0, 0)]).abs() < 1e-11 * h2[(0, 0)].abs().max(1.0),
                "e = {e}: {} vs {}",
                h[(0, 0)],
                h2[(0, 0)]
            );
        }
    }

    #[test]
    fn fused_trig_functions_match_the_single_ones() {
        for s in [0.0f64, 0.005, 0.0099999, 0.0100001, 0.3, 4.0, 30.0] {
            let (a, b) = sin_cos_c(s);
            let (a2, b2, c2, d2) = sin_cos_c_d(s);
            let (b3, e3) = cos_d_c(s);
            let all = trig_all(s);
            assert!(
                (all[0] - a).abs() < 1e-16
                    && (all[1] - b).abs() < 1e-16
                    && (all[2] - e3).abs() < 1e-16
            );
            assert!((all[3] - c2).abs() < 1e-16 && (all[4] - d2).abs() < 1e-16);
            assert!((a - sin_c(s)).abs() < 1e-16 && (b - cos_c(s)).abs() < 1e-16);
            assert!((a2 - a).abs() < 1e-16 && (b2 - b).abs() < 1e-16 && (b3 - b).abs() < 1e-16);
            assert!((c2 - sin_c_d(s)).abs() < 1e-15 && (d2 - cos_c_d(s)).abs() < 1e-15);
            assert!((e3 - d_c(s)).abs() < 1e-15, "s = {s}");
        }
    }

    #[test]
    fn derivatives_of_sin_c_and_cos_c() {
        for s in [0.0f64, 0.005, 0.0099999, 0.0100001, 0.3, 4.0, 30.0] {
            let (_, ds) = num_dual::first_derivative(sin_c, s);
            let (_, dc) = num_dual::first_derivative(cos_c, s);
            assert!((sin_c_d(s) - ds).abs() < 1e-13, "s = {s}");
            assert!((cos_c_d(s) - dc).abs() < 1e-13, "s = {s}");
        }
    }

    #[test]
    fn atanh_c_matches_its_definition_on_both_sides_of_the_thresholds() {
        for e2 in [
            0.019_999, 0.020_001, 0.099_999, 0.100_001, 0.5, -0.019_999, -0.3,
        ] {
            let want = if e2 > 0.0 {
                f64::atanh(e2.sqrt()) / e2.sqrt()
            } else {
                f64::atan((-e2).sqrt()) / (-e2).sqrt()
            };
            assert!((atanh_c(e2) - want).abs() < 1e-15, "e2 = {e2}");
            let rest = (want - 1.0 - e2 / 3.0) / (e2 * e2);
            assert!(
                (atanh_c_rest(e2) - rest).abs() < 1e-11 / e2.abs().max(1e-3),
                "e2 = {e2}"
            );
        }
        assert_eq!(atanh_c(0.0), 1.0);
        assert_eq!(atanh_c_rest(0.0), 0.2);
    }
}
