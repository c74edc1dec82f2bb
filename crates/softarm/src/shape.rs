//! The drawn shape of the arm: geometry sampled from a solved configuration, for pictures and
//! viewers (f64 only; nothing here enters the statics).
//!
//! * **3-D shape** (MODEL.md §2): each module's backbone arc, its chamber axes, cross-section rings
//!   at a few stations, tip-body centres of mass and the tracked point, all in the world frame
//!   \[m\], from the frames of [`ArmFrames`] and [`arc_transform`]. A chamber axis is the arc
//!   through the centre of the deformed chamber disc (its section offset `c_j` moved by the
//!   flexure map below) carried by the moving frame, so that it runs inside the deformed rings; the
//!   model's chamber length `l_j = l − r_Cj (Θx cos ψ_j + Θz sin ψ_j)` ([`chamber_length`]) is
//!   the length of the arc at the undeformed offset.
//! * **Deformed cross-section** (MODEL.md §3): Rivlin's flexure map [`SectionMap`] of the initial
//!   section onto the deformed one (the body outline, the passage and the chamber discs, moved and
//!   stretched), and the strain-energy density `(E/6)(I1 − 3)` at a point, whose integral over the
//!   section times `l_i` is the body energy [`Body::energy`](crate::body::Body::energy).
//!
//! Rivlin's map (plane strain, incompressible): a section point `P = (X, Z)` with abscissa
//! `x = −P·d` (away from the centre of curvature, `d = (cos φ, −sin φ)` in (X, Z)) lies on a fibre
//! of deformed radius `r(x) = (1/κ) √(1 + 2κx/λ1)` about the centre of curvature, axial stretch
//! `λ_a = κ r λ1 = √(λ1² + 2λ1η)` (`η = κx`) and radial stretch `dr/dx = 1/λ_a`; the transverse
//! coordinate is unchanged. So `I1 − 3 = λ_a² + λ_a⁻² − 2 = λ1² − 2 + 2λ1η + 1/(λ1(λ1 + 2η))`,
//! and the deformed abscissa is, cancellation-free and regular at κ = 0,
//! `x* = r − 1/κ = 2x / (λ1 (1 + √(1 + 2η/λ1)))` (straight: `x* = x/λ1`).
//! The rings of the 3-D view are the deformed outline drawn in the frame at each station.

use crate::error::DomainError;
use crate::kinematics::{arc_transform, chamber_length, Arc, Transform};
use crate::loads::ArmFrames;
use crate::math::Vec3;
use crate::module_index::ModuleIndex;
use crate::robot::{Module, Robot};
use std::f64::consts::PI;

/// A configuration that cannot be drawn.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ShapeError {
    /// Wrong number of module configurations.
    #[error("the robot has {expected} modules, {got} configurations were given")]
    ModuleCount {
        /// Modules of the robot.
        expected: usize,
        /// Configurations given.
        got: usize,
    },
    /// A non-finite or non-positive-length configuration, or a section folded by the flexure map.
    #[error(transparent)]
    Domain(#[from] DomainError),
}

/// How finely the 3-D shape is sampled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ShapeOptions {
    /// Points per backbone and chamber axis (≥ 2, both ends included).
    pub arc_points: usize,
    /// Cross-section rings per module, at equally spaced stations `t/l = k/(rings − 1)`
    /// (0 = none, 1 = the base section only).
    pub rings: usize,
    /// Points per ring (≥ 3; the ring is closed: the first point is not repeated).
    pub ring_points: usize,
}

impl Default for ShapeOptions {
    fn default() -> Self {
        ShapeOptions {
            arc_points: 41,
            rings: 3,
            ring_points: 48,
        }
    }
}

/// The sampled shape of one module, world frame \[m\].
#[derive(Debug, Clone, PartialEq)]
pub struct ModuleShape {
    /// Module base frame `F_n` in the world.
    pub base: Transform<f64>,
    /// Module tip frame `F_n · T_n` in the world.
    pub tip: Transform<f64>,
    /// Backbone arc from base to tip \[m\] (`arc_points` points, last = tip origin).
    pub backbone_m: Vec<[f64; 3]>,
    /// One polyline per chamber (order of `Module::chambers`) \[m\].
    pub chamber_axes_m: Vec<Vec<[f64; 3]>>,
    /// Deformed outer outline of the section at each station, base first \[m\].
    pub rings_m: Vec<Vec<[f64; 3]>>,
    /// Arc fraction `t/l` of each ring.
    pub ring_fractions: Vec<f64>,
    /// Centre of mass of each tip body \[m\].
    pub tip_bodies_m: Vec<[f64; 3]>,
    /// The module's tracked point (tip-frame offset `Module::tracked_point_m`) \[m\].
    pub tracked_point_m: [f64; 3],
}

/// The sampled shape of the whole arm: one [`ModuleShape`] per module, from the base.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmShape {
    /// Per module, from the base.
    pub modules: Vec<ModuleShape>,
    /// Gravity in the world frame \[m/s²\] (to draw its direction).
    pub gravity_m_s2: [f64; 3],
}

fn arr(v: &Vec3<f64>) -> [f64; 3] {
    [v[0], v[1], v[2]]
}

/// Checks a configuration: finite, `l > 0`, and the section not folded (`κ r_So < λ1/2`).
fn check_q(module: &Module, q: &Vec3<f64>, n: usize) -> Result<(), DomainError> {
    if !q.iter().all(|v| v.is_finite()) {
        return Err(
            DomainError::new("q", f64::NAN, "must be finite").in_module(ModuleIndex::new(n))
        );
    }
    SectionMap::new(module, q)
        .map(|_| ())
        .map_err(|e| e.in_module(ModuleIndex::new(n)))
}

/// Points `base · T(f·q) · offset` along a module for `f = 0 … 1` (`points` ≥ 2).
pub fn arc_points(
    base: &Transform<f64>,
    q: &Vec3<f64>,
    offset_m: [f64; 3],
    points: usize,
) -> Vec<[f64; 3]> {
    let points = points.max(2);
    let o = Vec3::from(offset_m);
    (0..points)
        .map(|k| {
            let f = k as f64 / (points - 1) as f64;
            arr(&base.compose(&arc_transform(q, f)).apply(&o))
        })
        .collect()
}

/// The module's backbone (its axis) from base to tip, world frame \[m\].
pub fn backbone(base: &Transform<f64>, q: &Vec3<f64>, points: usize) -> Vec<[f64; 3]> {
    arc_points(base, q, [0.0; 3], points)
}

/// The axis of chamber `chamber` (index into `Module::chambers`), world frame \[m\]: the centre of
/// the deformed chamber disc, the section offset `c_j` mapped by the module's flexure map `map`
/// (the same at every station), carried along the arc. So it runs through the chambers of the
/// deformed rings; its length is that of Rivlin's fibre through `c_j`, `l_i λ_a(c_j)`. (The
/// model's chamber length [`chamber_length`], linear in q, is the arc at the undeformed offset.)
pub fn chamber_axis(
    base: &Transform<f64>,
    map: &SectionMap,
    module: &Module,
    chamber: usize,
    q: &Vec3<f64>,
    points: usize,
) -> Vec<[f64; 3]> {
    let c = module.chambers[chamber].centre_m();
    let d = map.map_unchecked([c[0], c[2]]);
    arc_points(base, q, [d[0], c[1], d[1]], points)
}

/// `n` points (n ≥ 3) of the circle of `radius_m` about `centre_m = (X, Z)` \[m\], counter-clockwise
/// in (X, Z), not closed.
pub fn circle(centre_m: [f64; 2], radius_m: f64, n: usize) -> Vec<[f64; 2]> {
    let n = n.max(3);
    (0..n)
        .map(|k| {
            let t = 2.0 * PI * k as f64 / n as f64;
            [
                centre_m[0] + radius_m * t.cos(),
                centre_m[1] + radius_m * t.sin(),
            ]
        })
        .collect()
}

/// The deformed outer outline of the section at arc fraction `fraction` (0 = base, 1 = tip),
/// world frame \[m\]: the initial circle `r_So` mapped by [`SectionMap`] and placed in the frame
/// at that station.
///
/// # Errors
/// As [`SectionMap::new`].
pub fn section_ring(
    base: &Transform<f64>,
    module: &Module,
    q: &Vec3<f64>,
    fraction: f64,
    points: usize,
) -> Result<Vec<[f64; 3]>, DomainError> {
    let map = SectionMap::new(module, q)?;
    let frame = base.compose(&arc_transform(q, fraction));
    Ok(circle([0.0, 0.0], module.outer_radius_m, points)
        .into_iter()
        .map(|p| {
            let d = map.map_unchecked(p);
            arr(&frame.apply(&Vec3::new(d[0], 0.0, d[1])))
        })
        .collect())
}

/// Tip-body centres of mass and the tracked point of a module, world frame \[m\].
pub fn tip_points(tip: &Transform<f64>, module: &Module) -> (Vec<[f64; 3]>, [f64; 3]) {
    let bodies = module
        .tip_bodies
        .iter()
        .map(|b| arr(&tip.apply(&Vec3::from(b.offset_m))))
        .collect();
    (bodies, arr(&tip.apply(&Vec3::from(module.tracked_point_m))))
}

/// Samples the whole arm at configurations `qs` (one q = (Θx \[rad\], Θz \[rad\], l \[m\]) per
/// module, e.g. `ForwardSolution::q` or `ModuleInverse::q`).
///
/// # Errors
/// [`ShapeError::ModuleCount`] for a wrong number of configurations; [`ShapeError::Domain`] for a
/// non-finite one, `l ≤ 0`, or a section folded by the flexure map (`κ r_So ≥ λ1/2`).
pub fn arm_shape(
    robot: &Robot,
    qs: &[[f64; 3]],
    options: &ShapeOptions,
) -> Result<ArmShape, ShapeError> {
    if qs.len() != robot.modules.len() {
        return Err(ShapeError::ModuleCount {
            expected: robot.modules.len(),
            got: qs.len(),
        });
    }
    let qs: Vec<Vec3<f64>> = qs.iter().map(|q| Vec3::from(*q)).collect();
    for (n, (m, q)) in robot.modules.iter().zip(&qs).enumerate() {
        check_q(m, q, n)?;
    }
    let frames = ArmFrames::new(robot, &qs);
    let mut modules = Vec::with_capacity(qs.len());
    for (n, (m, q)) in robot.modules.iter().zip(&qs).enumerate() {
        let (base, tip) = (frames.bases[n], frames.tips[n]);
        let map = SectionMap::new(m, q).map_err(|e| e.in_module(ModuleIndex::new(n)))?;
        let ring_fractions: Vec<f64> = match options.rings {
            0 => vec![],
            1 => vec![0.0],
            r => (0..r).map(|k| k as f64 / (r - 1) as f64).collect(),
        };
        let rings_m = ring_fractions
            .iter()
            .map(|&f| section_ring(&base, m, q, f, options.ring_points))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| e.in_module(ModuleIndex::new(n)))?;
        let (tip_bodies_m, tracked_point_m) = tip_points(&tip, m);
        modules.push(ModuleShape {
            base,
            tip,
            backbone_m: backbone(&base, q, options.arc_points),
            chamber_axes_m: (0..m.chambers.len())
                .map(|j| chamber_axis(&base, &map, m, j, q, options.arc_points))
                .collect(),
            rings_m,
            ring_fractions,
            tip_bodies_m,
            tracked_point_m,
        });
    }
    Ok(ArmShape {
        modules,
        gravity_m_s2: robot.gravity_m_s2,
    })
}

/// Rivlin's flexure map of one module's cross-section at a configuration (see the module docs):
/// initial section point `(X, Z)` \[m\] → deformed point in the section plane of the local frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionMap {
    /// Axial stretch of the centreline `λ1 = l/l_i`.
    pub lambda1: f64,
    /// Curvature κ \[1/m\] (≥ 0).
    pub kappa_per_m: f64,
    /// Bending direction `d = (cos φ, −sin φ)` in (X, Z): the unit vector from the axis towards
    /// the centre of curvature (points with `P·d > 0` have x < 0 and are compressed axially);
    /// `φ = 0` when straight.
    pub direction: [f64; 2],
}

impl SectionMap {
    /// The map of `module` at q = (Θx \[rad\], Θz \[rad\], l \[m\]).
    ///
    /// # Errors
    /// A [`DomainError`] when `l ≤ 0` or not finite, or the map folds the section
    /// (`κ r_So ≥ λ1/2`, MODEL.md §7): then every point with `|P| ≤ r_So` maps validly.
    pub fn new(module: &Module, q: &Vec3<f64>) -> Result<SectionMap, DomainError> {
        Self::from_q(q, module.length_m, module.outer_radius_m)
    }

    /// As [`new`](Self::new) from the initial length `l_i` \[m\] and the radius \[m\] within which
    /// the map must not fold.
    ///
    /// # Errors
    /// As [`new`](Self::new).
    pub fn from_q(
        q: &Vec3<f64>,
        initial_length_m: f64,
        outer_radius_m: f64,
    ) -> Result<SectionMap, DomainError> {
        let l = q[2];
        if !(l > 0.0) || !l.is_finite() {
            return Err(DomainError::new(
                "module length l [m]",
                l,
                "must be positive",
            ));
        }
        let arc = Arc::from_q(q);
        let lambda1 = l / initial_length_m;
        let kr = arc.kappa_per_m * outer_radius_m;
        if !(kr < 0.5 * lambda1) {
            return Err(DomainError::new(
                "κ·r_So",
                kr,
                format!(
                    "must stay below λ1/2 = {:.6}: beyond it the flexure map folds the section",
                    0.5 * lambda1
                ),
            ));
        }
        Ok(SectionMap {
            lambda1,
            kappa_per_m: arc.kappa_per_m,
            direction: [arc.phi_rad.cos(), -arc.phi_rad.sin()],
        })
    }

    /// `η = κ x` at `p = (X, Z)` \[m\], `x = −p·d` (dimensionless).
    pub fn eta(&self, p: [f64; 2]) -> f64 {
        -self.kappa_per_m * (p[0] * self.direction[0] + p[1] * self.direction[1])
    }

    /// Axial stretch of the fibre through p: `λ_a = √(λ1² + 2λ1η)`; `None` where `λ1 + 2η ≤ 0`.
    pub fn axial_stretch(&self, p: [f64; 2]) -> Option<f64> {
        let t = self.lambda1 * (self.lambda1 + 2.0 * self.eta(p));
        (t > 0.0).then(|| t.sqrt())
    }

    /// The deformed position of p = (X, Z) \[m\] in the local section plane \[m\]; `None` where the
    /// map is not defined (`λ1 + 2η ≤ 0`, only outside `r_So`).
    pub fn map(&self, p: [f64; 2]) -> Option<[f64; 2]> {
        self.axial_stretch(p).map(|_| self.map_unchecked(p))
    }

    /// [`map`](Self::map) for a point known to be inside `r_So`.
    fn map_unchecked(&self, p: [f64; 2]) -> [f64; 2] {
        let d = self.direction;
        let x = -(p[0] * d[0] + p[1] * d[1]);
        let root = (1.0 + 2.0 * self.eta(p) / self.lambda1).max(0.0).sqrt();
        let x_star = 2.0 * x / (self.lambda1 * (1.0 + root));
        // P = −x d + z t  →  P* = −x* d + z t = P + (x − x*) d.
        [p[0] + (x - x_star) * d[0], p[1] + (x - x_star) * d[1]]
    }

    /// `I1 − 3 = λ1² − 2 + 2λ1η + 1/(λ1(λ1 + 2η))` at p (MODEL.md §3); `None` where undefined.
    pub fn i1_minus_3(&self, p: [f64; 2]) -> Option<f64> {
        let (l1, eta) = (self.lambda1, self.eta(p));
        let t = l1 + 2.0 * eta;
        (t > 0.0).then(|| l1 * l1 - 2.0 + 2.0 * l1 * eta + 1.0 / (l1 * t))
    }

    /// Strain-energy density `(E/6)(I1 − 3)` at p \[J/m³ = Pa\], per unit initial volume.
    pub fn energy_density_pa(&self, youngs_modulus_pa: f64, p: [f64; 2]) -> Option<f64> {
        self.i1_minus_3(p).map(|i| youngs_modulus_pa / 6.0 * i)
    }
}

/// The initial outlines of a module's section (X, Z) \[m\], for drawing: outer circle, passage
/// (if any), and per chamber its outer (braid) and inner (lumen) circles.
#[derive(Debug, Clone, PartialEq)]
pub struct SectionOutlines {
    /// The body's outer surface `r_So`.
    pub outer: Vec<[f64; 2]>,
    /// The central passage `r_Si` (`None` for a solid body).
    pub passage: Option<Vec<[f64; 2]>>,
    /// Per chamber: the disc `r_oi` about `c_j`.
    pub chamber_outer: Vec<Vec<[f64; 2]>>,
    /// Per chamber: the lumen `r_ii` about `c_j`.
    pub chamber_inner: Vec<Vec<[f64; 2]>>,
}

impl SectionOutlines {
    /// The outlines of `module` with `points` points per circle.
    pub fn new(module: &Module, points: usize) -> SectionOutlines {
        let centre = |c: [f64; 3]| [c[0], c[2]];
        SectionOutlines {
            outer: circle([0.0, 0.0], module.outer_radius_m, points),
            passage: (module.passage_radius_m > 0.0)
                .then(|| circle([0.0, 0.0], module.passage_radius_m, points)),
            chamber_outer: module
                .chambers
                .iter()
                .map(|c| circle(centre(c.centre_m()), c.outer_radius_m, points))
                .collect(),
            chamber_inner: module
                .chambers
                .iter()
                .map(|c| circle(centre(c.centre_m()), c.inner_radius_m, points))
                .collect(),
        }
    }

    /// Every outline mapped by `map` (points inside `r_So` always map).
    pub fn deformed(&self, map: &SectionMap) -> SectionOutlines {
        let f = |v: &Vec<[f64; 2]>| v.iter().map(|&p| map.map_unchecked(p)).collect();
        SectionOutlines {
            outer: f(&self.outer),
            passage: self.passage.as_ref().map(f),
            chamber_outer: self.chamber_outer.iter().map(f).collect(),
            chamber_inner: self.chamber_inner.iter().map(f).collect(),
        }
    }
}

/// True when `(X, Z)` \[m\] lies in the initial section Ω of `module`: inside `r_So`, outside the
/// passage and every chamber disc `r_oi` (MODEL.md §3: the chamber walls are the chamber model's).
pub fn in_section(module: &Module, p: [f64; 2]) -> bool {
    let r = p[0].hypot(p[1]);
    r <= module.outer_radius_m
        && r >= module.passage_radius_m
        && module.chambers.iter().all(|c| {
            let o = c.centre_m();
            (p[0] - o[0]).hypot(p[1] - o[2]) >= c.outer_radius_m
        })
}

/// Length of a polyline \[m\].
pub fn polyline_length(points: &[[f64; 3]]) -> f64 {
    points
        .windows(2)
        .map(|w| ((0..3).map(|i| (w[1][i] - w[0][i]).powi(2)).sum::<f64>()).sqrt())
        .sum()
}

/// Arc length of chamber j in the drawn shape, from the model \[m\] (for checks): [`chamber_length`].
pub fn model_chamber_length(module: &Module, chamber: usize, q: &[f64; 3]) -> f64 {
    chamber_length(&Vec3::from(*q), &module.chambers[chamber])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::Body;
    use crate::kinematics::{chain, tip_transform};
    use crate::math::gauss_legendre;
    use crate::robot::BodyEnergyForm;
    use crate::section::{Disc, Section, SectionKind};

    fn robot(name: &str) -> Robot {
        Robot::load(name).unwrap()
    }

    fn q_of(theta: f64, phi: f64, l: f64) -> [f64; 3] {
        [theta * phi.cos(), theta * phi.sin(), l]
    }

    fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
        ((0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>()).sqrt()
    }

    /// The backbone ends at the tip transform, and every module starts where the previous ended
    /// (the chain of MODEL.md §2), to rounding.
    #[test]
    fn backbone_ends_at_the_tip_transform() {
        let r = robot("stiff-flop-2016");
        let qs = [q_of(0.6, 0.4, 0.021), q_of(0.9, -2.0, 0.031)];
        let shape = arm_shape(&r, &qs, &ShapeOptions::default()).unwrap();
        let qv: Vec<Vec3<f64>> = qs.iter().map(|q| Vec3::from(*q)).collect();
        let twists: Vec<f64> = r.modules.iter().map(|m| m.twist_rad).collect();
        let frames = chain(&twists, &qv);
        for n in 0..2 {
            let m = &shape.modules[n];
            let tip = frames[n].compose(&tip_transform(&qv[n]));
            let end = *m.backbone_m.last().unwrap();
            assert!(dist(end, arr(&tip.translation)) < 1e-15, "module {n}");
            assert!(dist(m.backbone_m[0], arr(&frames[n].translation)) < 1e-15);
            // Sampled length: each of the 40 chords of angle α = θ/40 falls short of its arc by
            // the relative α²/24 (to O(α⁴)).
            let theta = qs[n][0].hypot(qs[n][1]);
            let deficit = 1.0 - polyline_length(&m.backbone_m) / qs[n][2];
            let want = (theta / 40.0).powi(2) / 24.0;
            assert!((deficit - want).abs() < 1e-3 * want, "{deficit} vs {want}");
        }
        assert!(
            dist(
                shape.modules[1].backbone_m[0],
                shape.modules[0].backbone_m[40]
            ) < 1e-15
        );
    }

    /// The arc at a chamber's undeformed offset is as long as the model's chamber length `l_j`
    /// (to the polyline's chord error, < 1e-6 relative at 400 points); the drawn axis, at the
    /// deformed offset, as long as Rivlin's fibre through the chamber centre, `l_i λ_a(c_j)`.
    #[test]
    fn chamber_axes_have_the_model_chamber_lengths() {
        let r = robot("stiff-flop-module");
        let m = &r.modules[0];
        let q = q_of(0.8, 0.3, 0.05);
        let shape = arm_shape(
            &r,
            &[q],
            &ShapeOptions {
                arc_points: 400,
                ..ShapeOptions::default()
            },
        )
        .unwrap();
        let map = SectionMap::new(m, &Vec3::from(q)).unwrap();
        for j in 0..m.chambers.len() {
            let c = m.chambers[j].centre_m();
            let undeformed = arc_points(&Transform::identity(), &Vec3::from(q), c, 400);
            let got = polyline_length(&undeformed);
            let want = model_chamber_length(m, j, &q);
            assert!(
                (got - want).abs() < 1e-6 * want,
                "chamber {j}: {got} vs {want}"
            );
            let got = polyline_length(&shape.modules[0].chamber_axes_m[j]);
            let want = m.length_m * map.axial_stretch([c[0], c[2]]).unwrap();
            assert!(
                (got - want).abs() < 1e-6 * want,
                "chamber {j} axis: {got} vs Rivlin's fibre {want}"
            );
        }
        let straight = arm_shape(&r, &[[0.0, 0.0, 0.044]], &ShapeOptions::default()).unwrap();
        let axis = &straight.modules[0].chamber_axes_m[0];
        let c = m.chambers[0].centre_m();
        assert!(dist(axis[0], c) < 1e-15 && dist(axis[40], [c[0], 0.044, c[2]]) < 1e-15);
    }

    /// The chamber axes run through the deformed chamber discs of the section at every ring
    /// station (within 2 % of `r_oi` of the centroid of the mapped disc), also where the module is
    /// stretched so far that the undeformed offset lies outside the deformed disc.
    #[test]
    fn chamber_axes_run_through_the_deformed_chambers() {
        let r = robot("stiff-flop-module");
        let m = &r.modules[0];
        let l_i = m.length_m;
        for q in [
            q_of(0.0, 0.0, 1.6 * l_i),
            q_of(0.6, 0.4, 1.5 * l_i),
            q_of(0.9, -2.0, 1.1 * l_i),
        ] {
            let options = ShapeOptions {
                rings: 5,
                ..ShapeOptions::default()
            };
            let shape = arm_shape(&r, &[q], &options).unwrap();
            let ms = &shape.modules[0];
            let qv = Vec3::from(q);
            let map = SectionMap::new(m, &qv).unwrap();
            let discs = SectionOutlines::new(m, 256).deformed(&map).chamber_outer;
            let mut outside = 0;
            for (j, disc) in discs.iter().enumerate() {
                let n = disc.len() as f64;
                let centroid = [
                    disc.iter().map(|p| p[0]).sum::<f64>() / n,
                    disc.iter().map(|p| p[1]).sum::<f64>() / n,
                ];
                let r_oi = m.chambers[j].outer_radius_m;
                let c = m.chambers[j].centre_m();
                if (c[0] - centroid[0]).hypot(c[2] - centroid[1]) > r_oi {
                    outside += 1;
                }
                let axis = &ms.chamber_axes_m[j];
                for &f in &ms.ring_fractions {
                    let k = (f * (axis.len() - 1) as f64).round() as usize;
                    let frame = ms.base.compose(&arc_transform(&qv, f));
                    let local = frame.apply_inverse(&Vec3::from(axis[k]));
                    assert!(
                        local[1].abs() < 1e-15,
                        "{q:?} chamber {j}: off the section plane"
                    );
                    let off = (local[0] - centroid[0]).hypot(local[2] - centroid[1]);
                    assert!(
                        off < 0.02 * r_oi,
                        "{q:?} chamber {j} at t/l = {f}: {off} m from the deformed disc's centre"
                    );
                }
            }
            if q[2] > 1.5 * l_i {
                assert!(
                    outside > 0,
                    "{q:?}: no undeformed chamber offset outside its disc"
                );
            }
        }
    }

    /// At θ = 0 the flexure map is the pure stretch x* = x/λ1 along d, z unchanged; identity at
    /// λ1 = 1 — exactly.
    #[test]
    fn straight_section_map_is_the_plane_strain_stretch() {
        let m = &robot("stiff-flop-module").modules[0];
        let id = SectionMap::new(m, &Vec3::new(0.0, 0.0, m.length_m)).unwrap();
        for p in [[0.003, -0.002], [-0.012, 0.001], [0.0, 0.0125]] {
            assert_eq!(id.map(p).unwrap(), p);
            assert_eq!(id.i1_minus_3(p).unwrap(), 0.0);
        }
        let lam = 1.25;
        let s = SectionMap::new(m, &Vec3::new(0.0, 0.0, lam * m.length_m)).unwrap();
        assert_eq!(s.direction, [1.0, -0.0]);
        let got = s.map([0.004, 0.003]).unwrap();
        assert!((got[0] - 0.004 / lam).abs() < 1e-18 && got[1] == 0.003);
        // Straight limit of the energy density: λ1² + λ1⁻² − 2.
        let want = lam * lam + 1.0 / (lam * lam) - 2.0;
        assert!((s.i1_minus_3([0.004, 0.003]).unwrap() - want).abs() < 1e-15);
    }

    /// Incompressibility of the map: the area Jacobian times the fibre's axial stretch is 1
    /// (central differences, 1e-7), and the centreline stays on the axis; the concave side
    /// (towards the centre of curvature) is compressed.
    #[test]
    fn flexure_map_conserves_volume() {
        let m = &robot("stiff-flop-module").modules[0];
        let q = Vec3::new(0.5, -0.7, 0.052);
        let s = SectionMap::new(m, &q).unwrap();
        assert_eq!(s.map([0.0, 0.0]).unwrap(), [0.0, 0.0]);
        let h = 1e-7;
        for p in [
            [0.004, 0.002],
            [-0.01, 0.005],
            [0.0, -0.011],
            [0.007, 0.007],
        ] {
            let f = |dx: f64, dz: f64| s.map([p[0] + dx, p[1] + dz]).unwrap();
            let (xp, xm, zp, zm) = (f(h, 0.0), f(-h, 0.0), f(0.0, h), f(0.0, -h));
            let j = [
                [(xp[0] - xm[0]) / (2.0 * h), (zp[0] - zm[0]) / (2.0 * h)],
                [(xp[1] - xm[1]) / (2.0 * h), (zp[1] - zm[1]) / (2.0 * h)],
            ];
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            let la = s.axial_stretch(p).unwrap();
            assert!((det * la - 1.0).abs() < 1e-7, "{p:?}: {}", det * la);
        }
        let d = s.direction;
        let towards = [0.01 * d[0], 0.01 * d[1]];
        assert!(s.axial_stretch(towards).unwrap() < s.lambda1);
    }

    /// `l_i ∫_Ω (E/6)(I1 − 3) dA` by polar Gauss quadrature (annulus minus the chamber discs, a
    /// closed section) equals `Body::energy` to 1e-10 relative.
    #[test]
    fn energy_density_integrates_to_the_body_energy() {
        let r = robot("stiff-flop-2016");
        let mut m = r.modules[0].clone();
        // A closed section: three disjoint chamber discs inside the annulus.
        for c in &mut m.chambers {
            c.axis_radius_m = 0.008;
            c.outer_radius_m = 0.003;
            c.inner_radius_m = 0.002;
        }
        m.outer_radius_m = 0.0141;
        m.passage_radius_m = 0.0025;
        let holes: Vec<Disc> = m
            .chambers
            .iter()
            .map(|c| Disc {
                centre_m: [c.centre_m()[0], c.centre_m()[2]],
                radius_m: c.outer_radius_m,
            })
            .collect();
        let section = Section::new(
            m.outer_radius_m,
            m.passage_radius_m,
            holes,
            SectionKind::Closed,
        )
        .unwrap();
        assert_eq!(section.kind(), SectionKind::Closed);
        let body = Body {
            section: &section,
            initial_length_m: m.length_m,
            youngs_modulus_pa: m.youngs_modulus_pa,
            form: BodyEnergyForm::Exact,
        };
        let (gr, ga) = (gauss_legendre(40), gauss_legendre(80));
        // ∫ over the disc (centre, r0..r1) of the density by polar Gauss.
        let disc = |s: &SectionMap, c: [f64; 2], r0: f64, r1: f64| -> f64 {
            let mut total = 0.0;
            for &(u, wu) in &gr {
                let rho = r0 + 0.5 * (r1 - r0) * (u + 1.0);
                for &(v, wv) in &ga {
                    let t = PI * (v + 1.0);
                    let p = [c[0] + rho * t.cos(), c[1] + rho * t.sin()];
                    let w = s.energy_density_pa(m.youngs_modulus_pa, p).unwrap();
                    total += 0.5 * (r1 - r0) * wu * PI * wv * rho * w;
                }
            }
            total
        };
        for q in [
            q_of(0.0, 0.0, 0.024),
            q_of(0.4, 0.9, 0.02),
            q_of(0.45, -2.5, 0.0175),
        ] {
            let qv = Vec3::from(q);
            let s = SectionMap::new(&m, &qv).unwrap();
            let mut integral = disc(&s, [0.0, 0.0], m.passage_radius_m, m.outer_radius_m);
            for c in &m.chambers {
                integral -= disc(
                    &s,
                    [c.centre_m()[0], c.centre_m()[2]],
                    0.0,
                    c.outer_radius_m,
                );
            }
            let got = m.length_m * integral;
            let want = body.energy(&qv);
            assert!(
                (got - want).abs() < 1e-10 * want.abs().max(1e-12),
                "{q:?}: {got} vs {want}"
            );
        }
    }

    /// Rings: the base ring of a straight, unstretched module is the initial outer circle; a ring
    /// lies in the plane of its station's frame (normal = the frame's y axis).
    #[test]
    fn rings_sit_in_their_section_planes() {
        let r = robot("stiff-flop-module");
        let m = &r.modules[0];
        let straight = arm_shape(&r, &[[0.0, 0.0, m.length_m]], &ShapeOptions::default()).unwrap();
        for p in &straight.modules[0].rings_m[0] {
            assert!((p[0].hypot(p[2]) - m.outer_radius_m).abs() < 1e-15 && p[1] == 0.0);
        }
        let q = q_of(0.9, 1.1, 0.05);
        let shape = arm_shape(&r, &[q], &ShapeOptions::default()).unwrap();
        let ms = &shape.modules[0];
        assert_eq!(ms.rings_m.len(), 3);
        for (ring, &f) in ms.rings_m.iter().zip(&ms.ring_fractions) {
            let frame = ms.base.compose(&arc_transform(&Vec3::from(q), f));
            for p in ring {
                let local = frame.apply_inverse(&Vec3::from(*p));
                assert!(local[1].abs() < 1e-15, "{f}: {}", local[1]);
            }
        }
        assert!(
            dist(
                ms.tracked_point_m,
                arr(&ms.tip.apply(&Vec3::from(m.tracked_point_m)))
            ) == 0.0
        );
        assert_eq!(ms.tip_bodies_m.len(), m.tip_bodies.len());
    }

    /// Bad configurations are errors, not NaN pictures.
    #[test]
    fn bad_configurations_are_refused() {
        let r = robot("stiff-flop-module");
        let o = ShapeOptions::default();
        assert!(matches!(
            arm_shape(&r, &[], &o),
            Err(ShapeError::ModuleCount {
                expected: 1,
                got: 0
            })
        ));
        assert!(arm_shape(&r, &[[f64::NAN, 0.0, 0.04]], &o).is_err());
        assert!(arm_shape(&r, &[[0.0, 0.0, -0.04]], &o).is_err());
        // κ r_So ≥ λ1/2: θ = 3 rad over 44 mm with r_So = 12.5 mm folds the section.
        let e = arm_shape(&r, &[[3.0, 0.0, 0.044]], &o).unwrap_err();
        assert!(e.to_string().contains("κ·r_So"), "{e}");
        let m = &r.modules[0];
        assert!(in_section(m, [0.012, 0.0]) && !in_section(m, [0.0, 0.0]));
    }

    /// A bad configuration of the second module is reported as module 2 (index 1), whichever
    /// check refuses it.
    #[test]
    fn bad_configurations_name_their_module() {
        let r = robot("stiff-flop-2016");
        let o = ShapeOptions::default();
        let ok = [0.0, 0.0, r.modules[0].length_m];
        for (bad, quantity) in [
            ([f64::NAN, 0.0, 0.04], "q = NaN"),
            ([0.0, 0.0, -0.04], ""),
            ([3.0, 0.0, 0.044], "κ·r_So"),
        ] {
            match arm_shape(&r, &[ok, bad], &o) {
                Err(ShapeError::Domain(e)) => {
                    assert_eq!(e.module, Some(ModuleIndex::new(1)), "{e}");
                    let text = e.to_string();
                    assert!(text.starts_with("module 2: "), "{text}");
                    assert!(text.contains(quantity), "{text}");
                }
                other => panic!("expected a domain error, got {other:?}"),
            }
        }
    }
}
