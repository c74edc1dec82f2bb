//! The accepted ranges of every number the library takes in (SI), chosen so that the model's
//! formulas stay finite: finite in, finite out (MODEL.md §7).
//!
//! **Why these bounds keep the model finite.** Every energy is at most of the order
//! `E · l · r²` (body and chamber walls, MODEL.md §3–4) with stretches of order one, every gas
//! work `p · v ≤ p · l · r²`, every potential of gravity `m · |g| · |r|` and of a force `|f| · |r|`;
//! with the largest values below (E ≤ 1e12 Pa, l, r ≤ 10 m, p ≤ 1e9 Pa, m ≤ 1e6 kg,
//! |g| ≤ 1e3 m/s², |f| ≤ 1e9 N, positions ≤ 1e4 m, 256 modules) none exceeds ~1e20 J, and their
//! derivatives divided by the smallest lengths (1 µm) and areas (1e-12 m²) stay below ~1e40 —
//! far inside f64 (1.8e308), so no intermediate overflows. The braid's `1/sin²γ0` is at most
//! `1/sin²(1°) ≈ 3283`. The lower bounds keep divisions finite: `l_i ≥ 1 µm` (`λ = l/l_i`),
//! radii ≥ 1 µm (`r_ii²` divides the chamber's logarithm), `E ≥ 1 Pa` (the forward solver's force
//! scale `E·A`).
//!
//! The upper bounds also keep one evaluation's cost plausible: at most [`MAX_MODULES`] modules of
//! [`MAX_CHAMBERS`] chambers and [`MAX_TIP_BODIES`] tip bodies.

/// Most modules of a robot.
pub const MAX_MODULES: usize = 256;

/// Most chambers of one module.
pub const MAX_CHAMBERS: usize = 32;

/// Most rigid tip bodies of one module.
pub const MAX_TIP_BODIES: usize = 32;

/// Smallest length or radius of a description (`l_i`, `r_So`, `r_Si > 0`, `r_Cj`, `r_ii`,
/// `r_oi`) \[m\]: 1 µm.
pub const MIN_LENGTH_M: f64 = 1e-6;

/// Largest length, radius or offset of a description \[m\]: 10 m (also each component of a
/// tracked point or tip-body offset).
pub const MAX_LENGTH_M: f64 = 10.0;

/// Smallest Young's modulus `E` \[Pa\].
pub const MIN_YOUNGS_MODULUS_PA: f64 = 1.0;

/// Largest Young's modulus `E` \[Pa\] (1 TPa, stiffer than diamond).
pub const MAX_YOUNGS_MODULUS_PA: f64 = 1e12;

/// Smallest braid angle `γ0` \[deg\]: `1/sin²γ0` stays below ~3283.
pub const MIN_BRAID_ANGLE_DEG: f64 = 1.0;

/// Largest magnitude of an angle of a description (`ψ_j`, `φb`) \[deg\]: ten turns.
pub const MAX_ANGLE_DEG: f64 = 3600.0;

/// Largest pressure \[Pa\]: `max_pressure` of a module and any channel pressure given to forward
/// statics or found in a data set (1 GPa, gauge; negative pressures down to −1 GPa).
pub const MAX_PRESSURE_PA: f64 = 1e9;

/// Largest mass of a module or tip body \[kg\] (also bounds `weight_n / |g|` and
/// `density · l · A`).
pub const MAX_MASS_KG: f64 = 1e6;

/// Largest density \[kg/m³\] (osmium is 22 590).
pub const MAX_DENSITY_KG_M3: f64 = 1e5;

/// Largest magnitude of the gravity vector \[m/s²\] (100 g).
pub const MAX_GRAVITY_M_S2: f64 = 1e3;

/// Largest magnitude of a force component \[N\].
pub const MAX_FORCE_N: f64 = 1e9;

/// Largest magnitude of a moment component \[N·m\].
pub const MAX_MOMENT_NM: f64 = 1e9;

/// Largest magnitude of a position component \[m\] (targets of inverse statics, points of
/// application, measured positions): 10 km, far beyond any reach of [`MAX_MODULES`] modules of
/// [`MAX_LENGTH_M`].
pub const MAX_POSITION_M: f64 = 1e4;

/// `|v| ≤ limit` for a finite `v` (false for NaN and ±inf).
#[inline]
pub fn within(v: f64, limit: f64) -> bool {
    v.abs() <= limit
}

/// Every component finite and within `limit` in magnitude.
#[inline]
pub fn all_within(v: &[f64], limit: f64) -> bool {
    v.iter().all(|x| x.abs() <= limit)
}
