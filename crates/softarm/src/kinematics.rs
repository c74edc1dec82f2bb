//! Constant-curvature kinematics of a module and the chain of modules (MODEL.md §2).
//!
//! A module's configuration is **q = (Θx, Θz, l)**: the bending vector `Θ = κ l (cos φ, sin φ)`
//! \[rad\] and the arc length `l` \[m\]. Unlike (κ, φ, l) these coordinates are regular at the
//! straight pose; every map below is an entire function of `s = θ² = Θx² + Θz²`, so values and
//! all derivatives are exact at θ = 0.
//!
//! Frames: a module's base frame has its axis along local +y; the world frame is module 1's base
//! frame before its twist. `F_1 = Ry(φb_1)`, `F_{n+1} = F_n · T_n(q_n) · Ry(φb_{n+1})`.

use crate::error::DomainError;
use crate::math::{
    atanh_c, c, cos_d_c, mul33, mul3tv, mul3v, rot_y, sin_cos_c, sin_cos_c_d, trig_all,
    trig_all_with_half, trig_second_from, Mat3, Scalar, Vec3,
};
use crate::module_index::ModuleIndex;
use crate::robot::Chamber;
use std::f64::consts::PI;

/// A rigid transform `x ↦ R x + p` (rotation, translation \[m\]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform<S: Scalar> {
    /// Rotation (columns: the frame's axes in the parent frame).
    pub rotation: Mat3<S>,
    /// Origin of the frame in the parent frame \[m\].
    pub translation: Vec3<S>,
}

impl<S: Scalar> Transform<S> {
    /// The identity.
    pub fn identity() -> Self {
        Transform {
            rotation: Mat3::identity(),
            translation: Vec3::zeros(),
        }
    }

    /// A pure rotation `Ry(a)` about +y by `a` \[rad\].
    pub fn rot_y(a: S) -> Self {
        Transform {
            rotation: rot_y(a),
            translation: Vec3::zeros(),
        }
    }

    /// `self · other` (apply `other` first).
    pub fn compose(&self, other: &Transform<S>) -> Transform<S> {
        Transform {
            rotation: mul33(&self.rotation, &other.rotation),
            translation: mul3v(&self.rotation, &other.translation) + self.translation,
        }
    }

    /// Maps a point given in this frame to the parent frame.
    pub fn apply(&self, point: &Vec3<S>) -> Vec3<S> {
        mul3v(&self.rotation, point) + self.translation
    }

    /// Maps a point of the parent frame into this frame.
    pub fn apply_inverse(&self, point: &Vec3<S>) -> Vec3<S> {
        mul3tv(&self.rotation, &(point - self.translation))
    }

    /// The value part (drops derivatives).
    pub fn re(&self) -> Transform<f64> {
        Transform {
            rotation: self.rotation.map(|x| x.re()),
            translation: self.translation.map(|x| x.re()),
        }
    }
}

/// Rotation vector of the tip frame, `ω = (−Θz, 0, −Θx)`: `R = exp([ω]×)`.
pub fn rotation_vector<S: Scalar>(q: &Vec3<S>) -> Vec3<S> {
    Vec3::new(-q[1], S::zero(), -q[0])
}

/// `I + a [ω]× + b [ω]×²` for `ω = (−Θz, 0, −Θx)`, written out (`[ω]×² = ωωᵀ − θ² I`).
#[inline]
fn rodrigues<S: Scalar>(tx: S, tz: S, a: S, b: S) -> Mat3<S> {
    let one = S::one();
    Mat3::new(
        one - b * tx * tx,
        a * tx,
        b * tz * tx,
        -(a * tx),
        one - b * (tx * tx + tz * tz),
        a * tz,
        b * tx * tz,
        -(a * tz),
        one - b * tz * tz,
    )
}

/// Tip frame of a module in its base frame:
/// `p = l (Θx C, S, −Θz C)`, `R = Ry(φ) Rz(−θ) Ry(−φ) = I + S [ω]× + C [ω]×²` (MODEL.md §2, erratum E1).
pub fn tip_transform<S: Scalar>(q: &Vec3<S>) -> Transform<S> {
    let s = q[0] * q[0] + q[1] * q[1];
    let (sc, cc) = sin_cos_c(s);
    let l = q[2];
    Transform {
        rotation: rodrigues(q[0], q[1], sc, cc),
        translation: Vec3::new(l * q[0] * cc, l * sc, -(l * q[1] * cc)),
    }
}

/// Tip rotation, tip position Jacobian and tip angular Jacobian together (base frame), sharing
/// one evaluation of the trigonometric functions: see [`tip_transform`],
/// [`tip_position_jacobian`], [`tip_angular_jacobian`].
pub fn tip_kinematics<S: Scalar>(q: &Vec3<S>) -> (Mat3<S>, Mat3<S>, Mat3<S>) {
    let (tx, tz, l) = (q[0], q[1], q[2]);
    let [sc, cc, dc, dsc, dcc] = trig_all(tx * tx + tz * tz);
    (
        rodrigues(tx, tz, sc, cc),
        position_jacobian(tx, tz, l, sc, cc, dsc, dcc),
        angular_jacobian(tx, tz, cc, dc),
    )
}

/// What statics needs of one module at q (f64, module base frame), from one `sin_cos` of θ/2
/// ([`trig_all_with_half`]) instead of one per quantity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModuleKinematics {
    /// Tip frame ([`tip_transform`]).
    pub tip: Transform<f64>,
    /// Mid-arc point \[m\] (where the module's weight acts): the tip of `q/2`.
    pub mid_arc_m: Vec3<f64>,
    /// `∂p_tip/∂q` ([`tip_position_jacobian`]) \[m/rad, m/rad, 1\].
    pub tip_position_jacobian: Mat3<f64>,
    /// Tip angular velocity Jacobian ([`tip_angular_jacobian`]) \[1, 1, 1/m\].
    pub tip_angular_jacobian: Mat3<f64>,
    /// `∂p_mid/∂q` = `½ ∂p_tip/∂q (q/2)` \[m/rad, m/rad, 1\].
    pub mid_arc_jacobian: Mat3<f64>,
}

impl ModuleKinematics {
    /// The kinematics at q = (Θx \[rad\], Θz \[rad\], l \[m\]).
    pub fn new(q: &Vec3<f64>) -> Self {
        let (tx, tz, l) = (q[0], q[1], q[2]);
        let ([sc, cc, dc, dsc, dcc], [sc2, cc2, dsc2, dcc2]) =
            trig_all_with_half(tx * tx + tz * tz);
        let (hx, hz, hl) = (0.5 * tx, 0.5 * tz, 0.5 * l);
        ModuleKinematics {
            tip: Transform {
                rotation: rodrigues(tx, tz, sc, cc),
                translation: Vec3::new(l * tx * cc, l * sc, -(l * tz * cc)),
            },
            mid_arc_m: Vec3::new(hl * hx * cc2, hl * sc2, -(hl * hz * cc2)),
            tip_position_jacobian: position_jacobian(tx, tz, l, sc, cc, dsc, dcc),
            tip_angular_jacobian: angular_jacobian(tx, tz, cc, dc),
            mid_arc_jacobian: position_jacobian(hx, hz, hl, sc2, cc2, dsc2, dcc2) * 0.5,
        }
    }
}

/// One module placed in the chain (world frame): its configuration, base and tip frames and its
/// local [`ModuleKinematics`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainLink {
    /// q = (Θx \[rad\], Θz \[rad\], l \[m\]).
    pub q: Vec3<f64>,
    /// Base frame in the world, `F_n`.
    pub base: Transform<f64>,
    /// Tip frame in the world, `F_n T_n` (before the next module's twist).
    pub tip: Transform<f64>,
    /// Kinematics in the base frame.
    pub kinematics: ModuleKinematics,
}

/// The twist frames `Ry(φb_n)` of the modules, for [`chain_links`] and
/// [`chain_from_world_points`] (computed once per robot).
pub fn twist_frames(twists_rad: &[f64]) -> Vec<Transform<f64>> {
    twists_rad.iter().map(|&tw| Transform::rot_y(tw)).collect()
}

/// The recurrence of the chain (MODEL.md §2), the one definition every walk of the arm uses:
/// `F_1 = Ry(φb_1)`, tip `F_n T_n(q_n)`, `F_{n+1} = F_n T_n Ry(φb_{n+1})`. Generic over the
/// scalar (frames with derivatives in q or in the twists) and over where the module's local tip
/// transform `T_n` comes from (computed alone, or fused with its Jacobians in f64).
#[derive(Debug, Clone, Copy)]
pub struct ChainWalk<S: Scalar> {
    base: Transform<S>,
}

impl<S: Scalar> ChainWalk<S> {
    /// The walk at module 1, whose base frame is its twist frame `Ry(φb_1)`.
    pub fn new(first_twist: Transform<S>) -> Self {
        ChainWalk { base: first_twist }
    }

    /// Base frame `F_n` (world) of the module to be placed next.
    pub fn base(&self) -> &Transform<S> {
        &self.base
    }

    /// Places the next module, its local tip transform `T_n` given: returns its base frame `F_n`
    /// and tip frame `F_n T_n` (world), and moves on to the next module, whose twist frame is
    /// `next_twist` (`None` after the last module).
    pub fn place(
        &mut self,
        local_tip: &Transform<S>,
        next_twist: Option<&Transform<S>>,
    ) -> (Transform<S>, Transform<S>) {
        let base = self.base;
        let tip = base.compose(local_tip);
        if let Some(tw) = next_twist {
            self.base = tip.compose(tw);
        } else {
            self.base = tip;
        }
        (base, tip)
    }
}

/// Frames of the arm at configuration `qs`: base frames of the modules and their tip frames.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmFrames<S: Scalar> {
    /// Base frame of each module (world), `F_n`.
    pub bases: Vec<Transform<S>>,
    /// Tip frame of each module (world), `F_n T_n`, before the next module's twist.
    pub tips: Vec<Transform<S>>,
}

impl<S: Scalar> ArmFrames<S> {
    /// Chains the modules of `robot` at `qs` ([`ChainWalk`]). The twists are constants: `Ry` in
    /// f64, lifted (no sin/cos of dual numbers).
    pub fn new(robot: &crate::robot::Robot, qs: &[Vec3<S>]) -> Self {
        let twist = |k: usize| {
            robot.modules.get(k).map(|m| Transform {
                rotation: rot_y(m.twist_rad).map(S::from),
                translation: Vec3::zeros(),
            })
        };
        Self::walk(qs, twist)
    }

    /// [`ArmFrames::new`] with the module twists `φb` \[rad\] as scalars of the computation (one
    /// per module), for derivatives with respect to the twists.
    pub fn with_twists(twists_rad: &[S], qs: &[Vec3<S>]) -> Self {
        Self::walk(qs, |k| twists_rad.get(k).map(|&tw| Transform::rot_y(tw)))
    }

    /// The walk with the twist frame of module k from `twist(k)` (`None` past the last module).
    fn walk(qs: &[Vec3<S>], twist: impl Fn(usize) -> Option<Transform<S>>) -> Self {
        let n = qs.len();
        let (mut bases, mut tips) = (Vec::with_capacity(n), Vec::with_capacity(n));
        let mut walk = ChainWalk::new(twist(0).expect("a robot has at least one module"));
        for (k, q) in qs.iter().enumerate() {
            let (base, tip) = walk.place(&tip_transform(q), twist(k + 1).as_ref());
            bases.push(base);
            tips.push(tip);
        }
        ArmFrames { bases, tips }
    }
}

/// Walks the chain in f64 with the fused [`ModuleKinematics`] of each module ([`ChainWalk`]):
/// `q_of(n, F_n)` gives module n's configuration from its base frame; the links are appended to
/// `out`.
fn walk_chain<E>(
    twist_frames: &[Transform<f64>],
    count: usize,
    mut q_of: impl FnMut(usize, &Transform<f64>) -> Result<Vec3<f64>, E>,
    out: &mut Vec<ChainLink>,
) -> Result<(), E> {
    let mut walk = ChainWalk::new(twist_frames[0]);
    for n in 0..count {
        let q = q_of(n, walk.base())?;
        let kinematics = ModuleKinematics::new(&q);
        let (base, tip) = walk.place(&kinematics.tip, twist_frames.get(n + 1));
        out.push(ChainLink {
            q,
            base,
            tip,
            kinematics,
        });
    }
    Ok(())
}

/// The chain at given configurations (forward kinematics, f64), appended to `out`;
/// `twist_frames` from [`twist_frames`].
pub fn chain_links(twist_frames: &[Transform<f64>], qs: &[Vec3<f64>], out: &mut Vec<ChainLink>) {
    let ok: Result<(), std::convert::Infallible> =
        walk_chain(twist_frames, qs.len(), |n, _| Ok(qs[n]), out);
    let Ok(()) = ok;
}

/// [`q_from_world_points`] keeping every module's frames and kinematics (appended to `out`);
/// the points as `Vec3` or `[f64; 3]` \[m\], `twist_frames` from [`twist_frames`].
pub fn chain_from_world_points<P: Copy + Into<Vec3<f64>>>(
    twist_frames: &[Transform<f64>],
    markers_m: &[[f64; 3]],
    points_world_m: &[P],
    out: &mut Vec<ChainLink>,
) -> Result<(), DomainError> {
    walk_chain(
        twist_frames,
        points_world_m.len(),
        |n, f| {
            let p: &Vec3<f64> = &points_world_m[n].into();
            if !p.iter().all(|v| v.is_finite()) {
                return Err(DomainError::new("tip position", f64::NAN, "must be finite")
                    .in_module(ModuleIndex::new(n)));
            }
            let local = f.apply_inverse(p);
            let marker = Vec3::from(markers_m[n]);
            if marker == Vec3::zeros() {
                q_from_local_tip(&local)
            } else {
                q_from_local_marker(&local, &marker)
            }
            .map_err(|e| e.in_module(ModuleIndex::new(n)))
        },
        out,
    )
}

/// Frame at the fraction `f = t/l ∈ [0, 1]` of the arc: the tip transform of `f·q`.
pub fn arc_transform<S: Scalar>(q: &Vec3<S>, fraction: f64) -> Transform<S> {
    tip_transform(&(q * c::<S>(fraction)))
}

/// Angular velocity Jacobian of the tip frame, in the module base frame: column i is `ω_i` with
/// `[ω_i]× = (∂R/∂q_i) Rᵀ`. `J_l(ω) ∂ω/∂q` with the left Jacobian `J_l = I + C [ω]× + D [ω]×²`.
pub fn tip_angular_jacobian<S: Scalar>(q: &Vec3<S>) -> Mat3<S> {
    let s = q[0] * q[0] + q[1] * q[1];
    let (cc, dc) = cos_d_c(s);
    angular_jacobian(q[0], q[1], cc, dc)
}

/// `J_l ∂ω/∂q` with `J_l = I + C [ω]× + D [ω]×²`: `∂ω/∂Θx = (0, 0, −1)`, `∂ω/∂Θz = (−1, 0, 0)`,
/// `∂ω/∂l = 0`, so the columns are `−J_l e_z`, `−J_l e_x`, 0.
#[inline]
fn angular_jacobian<S: Scalar>(tx: S, tz: S, cc: S, dc: S) -> Mat3<S> {
    let jl = rodrigues(tx, tz, cc, dc);
    let z = S::zero();
    Mat3::new(
        -jl[(0, 2)],
        -jl[(0, 0)],
        z,
        -jl[(1, 2)],
        -jl[(1, 0)],
        z,
        -jl[(2, 2)],
        -jl[(2, 0)],
        z,
    )
}

/// Jacobian of the tip position `p = l (Θx C, S, −Θz C)` with respect to q (columns Θx, Θz, l),
/// in the module base frame; analytic in the entire functions C, S and their derivatives.
pub fn tip_position_jacobian<S: Scalar>(q: &Vec3<S>) -> Mat3<S> {
    let (tx, tz, l) = (q[0], q[1], q[2]);
    let (sc, cc, dsc, dcc) = sin_cos_c_d(tx * tx + tz * tz);
    position_jacobian(tx, tz, l, sc, cc, dsc, dcc)
}

#[inline]
fn position_jacobian<S: Scalar>(tx: S, tz: S, l: S, sc: S, cc: S, dsc: S, dcc: S) -> Mat3<S> {
    let two = c::<S>(2.0);
    Mat3::new(
        l * (cc + two * tx * tx * dcc),
        l * two * tx * tz * dcc,
        tx * cc,
        l * two * tx * dsc,
        l * two * tz * dsc,
        sc,
        -(l * two * tz * tx * dcc),
        -(l * (cc + two * tz * tz * dcc)),
        -(tz * cc),
    )
}

/// Hessian in q of `f·p(q)` for a fixed vector f (module base frame), `p` the tip position of
/// [`tip_transform`]: the second derivatives of the tip position contracted with f, in f64 closed
/// form. With `u = f_x Θx − f_z Θz`, `f·p = l g`, `g = C u + f_y S`.
pub fn tip_position_hessian_dot(q: &Vec3<f64>, f: &Vec3<f64>) -> Mat3<f64> {
    let s = q[0] * q[0] + q[1] * q[1];
    let [sc, cc, _, dsc, dcc] = trig_all(s);
    let [_, ddsc, ddcc] = trig_second_from(s, sc, dsc, dcc);
    position_hessian_dot(q, f, [cc, dsc, dcc, ddsc, ddcc])
}

/// [`tip_position_hessian_dot`] from `(C, S′, C′, S″, C″)` at `s = Θx² + Θz²`.
pub(crate) fn position_hessian_dot(q: &Vec3<f64>, f: &Vec3<f64>, trig: [f64; 5]) -> Mat3<f64> {
    let (tx, tz, l) = (q[0], q[1], q[2]);
    let [cc, dsc, dcc, ddsc, ddcc] = trig;
    let u = f[0] * tx - f[2] * tz;
    // ∂g/∂Θx, ∂g/∂Θz.
    let first = 2.0 * (dcc * u + f[1] * dsc);
    let gx = first * tx + cc * f[0];
    let gz = first * tz - cc * f[2];
    let second = 4.0 * (ddcc * u + f[1] * ddsc);
    let gxx = second * tx * tx + first + 4.0 * tx * f[0] * dcc;
    let gzz = second * tz * tz + first - 4.0 * tz * f[2] * dcc;
    let gxz = second * tx * tz + 2.0 * dcc * (tz * f[0] - tx * f[2]);
    Mat3::new(l * gxx, l * gxz, gx, l * gxz, l * gzz, gz, gx, gz, 0.0)
}

/// `∂(J_ω(q)ᵀ w)/∂q` for a fixed vector w (module base frame), `J_ω` the tip angular Jacobian of
/// [`tip_angular_jacobian`]: entry (i, j) is `∂(ω_i·w)/∂q_j`, in f64 closed form. With
/// `ω_Θx = (−D Θx Θz, −C Θz, D Θz² − 1)`, `ω_Θz = (D Θx² − 1, C Θx, −D Θx Θz)` and `ω_l = 0`.
pub fn tip_angular_jacobian_derivative_dot(q: &Vec3<f64>, w: &Vec3<f64>) -> Mat3<f64> {
    let s = q[0] * q[0] + q[1] * q[1];
    let [sc, cc, dc, dsc, dcc] = trig_all(s);
    let [ddc, _, _] = trig_second_from(s, sc, dsc, dcc);
    angular_jacobian_derivative_dot(q, w, [cc, dc, dcc, ddc])
}

/// [`tip_angular_jacobian_derivative_dot`] from `(C, D, C′, D′)` at `s = Θx² + Θz²`.
pub(crate) fn angular_jacobian_derivative_dot(
    q: &Vec3<f64>,
    w: &Vec3<f64>,
    trig: [f64; 4],
) -> Mat3<f64> {
    let (tx, tz) = (q[0], q[1]);
    let [cc, dc, dcc, ddc] = trig;
    // φ_x = ω_Θx·w = D (Θz² w_z − Θx Θz w_x) − C Θz w_y − w_z, and its derivatives (D′, C′ by
    // ∂s/∂Θ = 2Θ).
    let ax = tz * tz * w[2] - tx * tz * w[0];
    let dx_x = 2.0 * tx * (ddc * ax - dcc * tz * w[1]) - dc * tz * w[0];
    let dx_z =
        2.0 * tz * (ddc * ax - dcc * tz * w[1]) + dc * (2.0 * tz * w[2] - tx * w[0]) - cc * w[1];
    // φ_z = ω_Θz·w = D (Θx² w_x − Θx Θz w_z) + C Θx w_y − w_x.
    let az = tx * tx * w[0] - tx * tz * w[2];
    let dz_x =
        2.0 * tx * (ddc * az + dcc * tx * w[1]) + dc * (2.0 * tx * w[0] - tz * w[2]) + cc * w[1];
    let dz_z = 2.0 * tz * (ddc * az + dcc * tx * w[1]) - dc * tx * w[2];
    Mat3::new(dx_x, dx_z, 0.0, dz_x, dz_z, 0.0, 0.0, 0.0, 0.0)
}

/// Arc length of a chamber \[m\]: `l_j = l − r_Cj (Θx cos ψ_j + Θz sin ψ_j)` (linear in q).
pub fn chamber_length<S: Scalar>(q: &Vec3<S>, chamber: &Chamber) -> S {
    chamber_length_from_gradient(q, &chamber_length_gradient(chamber))
}

/// `l_j = ∂l_j/∂q · q` \[m\] from a precomputed [`chamber_length_gradient`]: the definition of
/// the chamber length (and, divided by `l_i`, of the chamber stretch `λ_j`) that every
/// evaluation uses.
#[inline]
pub fn chamber_length_from_gradient<S: Scalar>(q: &Vec3<S>, gradient: &[f64; 3]) -> S {
    q[0] * c::<S>(gradient[0]) + q[1] * c::<S>(gradient[1]) + q[2]
}

/// `∂l_j/∂q` = `(−r_C cos ψ, −r_C sin ψ, 1)`.
pub fn chamber_length_gradient(chamber: &Chamber) -> [f64; 3] {
    let r = chamber.axis_radius_m;
    [
        -r * chamber.angle_rad.cos(),
        -r * chamber.angle_rad.sin(),
        1.0,
    ]
}

/// The (κ, φ, l) view of a configuration, for output only (singular at the straight pose, E14).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Arc {
    /// Curvature κ \[1/m\] (≥ 0).
    pub kappa_per_m: f64,
    /// Bending direction φ \[rad\] in (−π, π]; 0 when straight (θ ≤ 1e-12 rad).
    pub phi_rad: f64,
    /// Arc length l \[m\].
    pub length_m: f64,
}

impl Arc {
    /// From q = (Θx, Θz, l).
    pub fn from_q(q: &Vec3<f64>) -> Arc {
        let theta = q[0].hypot(q[1]);
        Arc {
            kappa_per_m: theta / q[2],
            // Below 1e-12 rad the direction is rounding noise of a straight module: report 0.
            phi_rad: if theta <= 1e-12 {
                0.0
            } else {
                q[1].atan2(q[0])
            },
            length_m: q[2],
        }
    }

    /// To q = (Θx, Θz, l): `Θ = κ l (cos φ, sin φ)`.
    pub fn to_q(&self) -> Vec3<f64> {
        let theta = self.kappa_per_m * self.length_m;
        Vec3::new(
            theta * self.phi_rad.cos(),
            theta * self.phi_rad.sin(),
            self.length_m,
        )
    }
}

/// Inverse kinematics of one module: q from the tip position `(x, y, z)` \[m\] in its base frame.
///
/// `ρ = √(x² + z²)`, `θ = 2 atan2(ρ, y)`, `Θ = θ (x, −z)/ρ`, `l = (ρ² + y²) θ/(2ρ)`; the ratio θ/ρ
/// is evaluated as `(2/y)·atan(ρ/y)/(ρ/y)` for y > 0, which is regular at ρ = 0 (errata E2, E3).
pub fn q_from_local_tip<S: Scalar>(p: &Vec3<S>) -> Result<Vec3<S>, DomainError> {
    let (x, y, z) = (p[0], p[1], p[2]);
    let rho2 = x * x + z * z;
    let r2 = rho2 + y * y;
    if !(r2.re() > 0.0) || !r2.re().is_finite() {
        return Err(DomainError::new(
            "tip distance from the base",
            r2.re().sqrt(),
            "must be positive and finite",
        ));
    }
    let theta_over_rho = if y.re() > 0.0 {
        atanh_c(-(rho2 / (y * y))) * c::<S>(2.0) / y
    } else {
        let rho = rho2.sqrt();
        if rho.re() == 0.0 {
            return Err(DomainError::new(
                "θ",
                2.0 * PI,
                "a tip on the module axis below its base needs θ = 2π; the model requires θ < 2π",
            ));
        }
        rho.atan2(y) * c::<S>(2.0) / rho
    };
    let theta = theta_over_rho.re() * rho2.re().sqrt();
    if theta >= 2.0 * PI {
        return Err(DomainError::new("θ", theta, "the model requires θ < 2π"));
    }
    Ok(Vec3::new(
        theta_over_rho * x,
        -(theta_over_rho * z),
        r2 * theta_over_rho * c::<S>(0.5),
    ))
}

/// Base frames of every module and the arm tip frame: `F_1 = Ry(φb_1)`,
/// `F_{n+1} = F_n · T_n(q_n) · Ry(φb_{n+1})` ([`ChainWalk`]). Returns `N + 1` frames: the base
/// frames of modules 1..N and, last, the tip frame of module N (`F_N · T_N`, no twist).
pub fn chain<S: Scalar>(twists_rad: &[f64], qs: &[Vec3<S>]) -> Vec<Transform<S>> {
    debug_assert_eq!(twists_rad.len(), qs.len());
    let frames = ArmFrames::walk(qs, |k| {
        twists_rad.get(k).map(|&tw| Transform::rot_y(c::<S>(tw)))
    });
    let mut out = frames.bases;
    out.extend(frames.tips.last().copied());
    out
}

/// Tip frame (world) of module n from its base frame: `F_n · T_n`.
pub fn tip_frame<S: Scalar>(base: &Transform<S>, q: &Vec3<S>) -> Transform<S> {
    base.compose(&tip_transform(q))
}

/// Configurations of every module from the world positions of their tracked points \[m\]
/// (MODEL.md §2): for n = 1..N, `P_loc = F_n⁻¹ P_n`, invert, then `F_{n+1}`. `markers_m[n]` is the
/// tracked point in module n's tip frame; a non-zero marker is solved by Newton on `T_n(q)·o = P_loc`
/// from the closed-form guess.
pub fn q_from_world_points(
    twists_rad: &[f64],
    markers_m: &[[f64; 3]],
    points_world_m: &[Vec3<f64>],
) -> Result<Vec<Vec3<f64>>, DomainError> {
    let mut links = Vec::with_capacity(points_world_m.len());
    let twists = twist_frames(twists_rad);
    chain_from_world_points(&twists, markers_m, points_world_m, &mut links)?;
    Ok(links.iter().map(|link| link.q).collect())
}

/// Solves `T(q)·o = p` for q by Newton (exact Jacobian from dual numbers), starting from the
/// closed-form inverse of `p − o` rotated back by the guess' tip rotation.
pub fn q_from_local_marker(p: &Vec3<f64>, marker: &Vec3<f64>) -> Result<Vec3<f64>, DomainError> {
    use num_dual::{jacobian, DualSVec64};
    let mut q = q_from_local_tip(&(p - marker))?;
    // One fixed-point refinement of the guess: the marker is rotated with the tip.
    if let Ok(q1) = q_from_local_tip(&(p - tip_transform(&q).rotation * marker)) {
        q = q1;
    }
    for _ in 0..50 {
        let (f, jac) = jacobian(
            |q: Vec3<DualSVec64<3>>| {
                let t = tip_transform(&q);
                t.apply(&marker.map(DualSVec64::from)) - p.map(DualSVec64::from)
            },
            &q,
        );
        if f.norm() <= 1e-15 * (1.0 + p.norm()) {
            return Ok(q);
        }
        let step = jac.lu().solve(&f).ok_or_else(|| {
            DomainError::new(
                "marker Jacobian determinant",
                0.0,
                "the marker position does not determine the pose here",
            )
        })?;
        q -= step;
        if !q.iter().all(|v| v.is_finite()) || q[2] <= 0.0 {
            break;
        }
    }
    Err(DomainError::new(
        "marker position residual",
        f64::NAN,
        "Newton did not converge: no module pose puts the tracked point there",
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::{jacobian, DualSVec64};
    use proptest::prelude::*;

    fn q_of(theta: f64, phi: f64, l: f64) -> Vec3<f64> {
        Arc {
            kappa_per_m: theta / l,
            phi_rad: phi,
            length_m: l,
        }
        .to_q()
    }

    #[test]
    fn tip_in_the_bending_plane_matches_the_kappa_phi_formula() {
        // T = Ry(φ) [Rz(−κl), ((1 − cos κl)/κ, sin κl/κ, 0)] Ry(−φ)
        let (theta, phi, l) = (0.7, 0.4, 0.02);
        let k = theta / l;
        let t = tip_transform(&q_of(theta, phi, l));
        let local = Vec3::new((1.0 - theta.cos()) / k, theta.sin() / k, 0.0);
        let want = rot_y(phi) * local;
        assert!((t.translation - want).norm() < 1e-17);
        let rz = Mat3::new(
            theta.cos(),
            theta.sin(),
            0.0,
            -theta.sin(),
            theta.cos(),
            0.0,
            0.0,
            0.0,
            1.0,
        );
        let want_r = rot_y(phi) * rz * rot_y(-phi);
        assert!((t.rotation - want_r).norm() < 1e-15);
    }

    #[test]
    fn straight_pose_is_ordinary() {
        let q = Vec3::new(0.0, 0.0, 0.03);
        let t = tip_transform(&q);
        assert_eq!(t.translation, Vec3::new(0.0, 0.03, 0.0));
        assert_eq!(t.rotation, Mat3::identity());
        // The Jacobian of the tip position at θ = 0: ∂p/∂Θx = (l/2, 0, 0), ∂p/∂Θz = (0, 0, −l/2).
        let (_, j) = jacobian(|q: Vec3<DualSVec64<3>>| tip_transform(&q).translation, &q);
        let want = nalgebra::Matrix3::new(0.015, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -0.015, 0.0);
        assert!((j - want).norm() < 1e-17, "{j}");
        assert!((q_from_local_tip(&t.translation).unwrap() - q).norm() < 1e-17);
    }

    #[test]
    fn a_tip_needing_a_full_turn_is_refused() {
        let e = q_from_local_tip(&Vec3::new(0.0, -0.01, 0.0)).unwrap_err();
        assert!(e.to_string().contains("2π"), "{e}");
        assert!(q_from_local_tip(&Vec3::new(0.0, 0.0, 0.0)).is_err());
    }

    #[test]
    fn angular_jacobian_matches_the_derivative_of_the_rotation() {
        for q in [
            Vec3::new(0.0, 0.0, 0.02),
            Vec3::new(0.3, -0.8, 0.025),
            Vec3::new(2.0, 1.5, 0.02),
        ] {
            let jw = tip_angular_jacobian(&q);
            let r = tip_transform(&q).rotation;
            for i in 0..3 {
                let h = 1e-6;
                let mut qp = q;
                qp[i] += h;
                let mut qm = q;
                qm[i] -= h;
                let dr = (tip_transform(&qp).rotation - tip_transform(&qm).rotation) / (2.0 * h);
                let w = dr * r.transpose();
                let got = Vec3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
                assert!((got - jw.column(i)).norm() < 1e-8, "q = {q}, i = {i}");
            }
        }
    }

    #[test]
    fn tip_position_jacobian_matches_ad() {
        for q in [
            Vec3::new(0.0, 0.0, 0.02),
            Vec3::new(1e-4, -2e-4, 0.02),
            Vec3::new(0.3, -0.8, 0.025),
            Vec3::new(2.0, 1.5, 0.02),
        ] {
            let (_, j) = jacobian(|q: Vec3<DualSVec64<3>>| tip_transform(&q).translation, &q);
            assert!((tip_position_jacobian(&q) - j).norm() < 1e-15, "q = {q}");
        }
    }

    /// The closed-form second derivatives of the tip position and angular Jacobian against AD of
    /// the first derivatives, on both sides of the series thresholds (s = 0.01 and 0.25) and at
    /// the straight pose.
    #[test]
    fn second_derivatives_of_the_tip_kinematics_match_ad() {
        let f = Vec3::new(0.3, -1.7, 0.8);
        let w = Vec3::new(-0.4, 0.9, 1.3);
        for q in [
            Vec3::new(0.0, 0.0, 0.02),
            Vec3::new(1e-4, -2e-4, 0.02),
            Vec3::new(0.06, 0.07, 0.021),
            Vec3::new(0.3, -0.35, 0.025),
            Vec3::new(0.36, 0.34, 0.02),
            Vec3::new(2.0, 1.5, 0.02),
            Vec3::new(-4.0, 3.5, 0.03),
        ] {
            let lift = |v: &Vec3<f64>| v.map(DualSVec64::<3>::from);
            let (_, hp) = jacobian(
                |q: Vec3<DualSVec64<3>>| tip_position_jacobian(&q).transpose() * lift(&f),
                &q,
            );
            let got = tip_position_hessian_dot(&q, &f);
            assert!(
                (got - hp).amax() <= 1e-13 * hp.amax().max(1e-3),
                "q = {q}: {got} vs AD {hp}"
            );
            let (_, hw) = jacobian(
                |q: Vec3<DualSVec64<3>>| tip_angular_jacobian(&q).transpose() * lift(&w),
                &q,
            );
            let got = tip_angular_jacobian_derivative_dot(&q, &w);
            assert!(
                (got - hw).amax() <= 1e-13 * hw.amax().max(1.0),
                "q = {q}: {got} vs AD {hw}"
            );
        }
    }

    #[test]
    fn fused_tip_kinematics_match_the_separate_functions() {
        for q in [
            Vec3::new(0.0, 0.0, 0.02),
            Vec3::new(0.05, -0.02, 0.02),
            Vec3::new(0.3, -0.8, 0.025),
            Vec3::new(2.0, 1.5, 0.02),
        ] {
            let (r, jp, jw) = tip_kinematics(&q);
            assert!((r - tip_transform(&q).rotation).norm() < 1e-15);
            assert!((jp - tip_position_jacobian(&q)).norm() < 1e-15);
            assert!((jw - tip_angular_jacobian(&q)).norm() < 1e-15);
            // The written-out Rodrigues form against the matrix products.
            let w = crate::math::skew(&rotation_vector(&q));
            let s = q[0] * q[0] + q[1] * q[1];
            let want = Mat3::identity() + w * crate::math::sin_c(s) + w * w * crate::math::cos_c(s);
            assert!((r - want).norm() < 1e-15, "q = {q}");
        }
    }

    /// The one-`sin_cos` kinematics against the separate functions (which cancel somewhat more
    /// near θ = 0.1 and θ → 2π: the bounds are theirs).
    #[test]
    fn module_kinematics_match_the_separate_functions() {
        for q in [
            Vec3::new(0.0, 0.0, 0.02),
            Vec3::new(0.05, -0.02, 0.02),
            Vec3::new(0.1, 0.03, 0.021),
            Vec3::new(0.3, -0.8, 0.025),
            Vec3::new(2.0, 1.5, 0.02),
            Vec3::new(-4.0, 4.5, 0.03),
        ] {
            let k = ModuleKinematics::new(&q);
            let tip = tip_transform(&q);
            let (_, jp, jw) = tip_kinematics(&q);
            let half = q * 0.5;
            let close = |a: &Mat3<f64>, b: &Mat3<f64>, what: &str| {
                assert!(
                    (a - b).norm() <= 1e-14 * b.norm().max(1e-3),
                    "q = {q}, {what}: {a} vs {b}"
                )
            };
            close(&k.tip.rotation, &tip.rotation, "rotation");
            assert!((k.tip.translation - tip.translation).norm() <= 1e-17);
            assert!((k.mid_arc_m - arc_transform(&q, 0.5).translation).norm() <= 1e-17);
            close(&k.tip_position_jacobian, &jp, "∂p/∂q");
            close(&k.tip_angular_jacobian, &jw, "J_ω");
            close(
                &k.mid_arc_jacobian,
                &(tip_position_jacobian(&half) * 0.5),
                "∂p_mid/∂q",
            );
        }
    }

    #[test]
    fn chain_places_module_two_on_module_one_tip_with_the_twist() {
        let q1 = q_of(0.4, 1.0, 0.022);
        let q2 = q_of(0.3, -2.0, 0.03);
        let frames = chain(&[-0.5, 0.04], &[q1, q2]);
        let f2 = Transform::rot_y(-0.5)
            .compose(&tip_transform(&q1))
            .compose(&Transform::rot_y(0.04));
        assert!((frames[1].translation - f2.translation).norm() < 1e-17);
        assert!((frames[1].rotation - f2.rotation).norm() < 1e-15);
        let tips = [
            tip_frame(&frames[0], &q1).translation,
            frames[2].translation,
        ];
        let back = q_from_world_points(&[-0.5, 0.04], &[[0.0; 3]; 2], &tips).unwrap();
        assert!((back[0] - q1).norm() < 1e-14 && (back[1] - q2).norm() < 1e-14);
    }

    /// The f64 walk with fused kinematics (inverse statics' hot path), the generic frames and
    /// [`chain`] are the same chain: equal to rounding, 1e-14 in the rotations and 1e-16 m in the
    /// positions of a 0.1 m arm (the fused tip transform shares its series with the Jacobians).
    #[test]
    fn the_fused_f64_walk_equals_the_generic_frames() {
        let twists = [0.3, -0.5, 1.1];
        let qs = [
            q_of(0.4, 1.0, 0.022),
            q_of(0.0, 0.0, 0.03),
            q_of(2.2, -2.5, 0.041),
        ];
        let mut links = Vec::new();
        chain_links(&twist_frames(&twists), &qs, &mut links);
        let frames = ArmFrames::with_twists(&twists, &qs);
        let lifted = chain(&twists, &qs);
        assert_eq!(links.len(), 3);
        assert_eq!(lifted.len(), 4);
        let close = |a: &Transform<f64>, b: &Transform<f64>, what: &str| {
            assert!(
                (a.rotation - b.rotation).amax() < 1e-14
                    && (a.translation - b.translation).amax() < 1e-16,
                "{what}: {a:?} vs {b:?}"
            );
        };
        for (k, link) in links.iter().enumerate() {
            close(&link.base, &frames.bases[k], "base frame");
            close(&link.tip, &frames.tips[k], "tip frame");
            close(&lifted[k], &frames.bases[k], "chain base frame");
        }
        close(&lifted[3], &frames.tips[2], "arm tip frame");
        // With the twists as dual numbers, the value part is the same chain and the derivative
        // is that of the frames with respect to the middle module's twist.
        let h = 1e-6;
        let dual: Vec<num_dual::Dual64> = twists
            .iter()
            .enumerate()
            .map(|(k, &t)| num_dual::Dual64::new(t, if k == 1 { 1.0 } else { 0.0 }))
            .collect();
        let qd: Vec<Vec3<num_dual::Dual64>> = qs.iter().map(|q| q.map(Into::into)).collect();
        let fd = ArmFrames::with_twists(&dual, &qd);
        let shifted = |d: f64| {
            let mut t = twists;
            t[1] += d;
            ArmFrames::with_twists(&t, &qs).tips[2].translation
        };
        let diff = (shifted(h) - shifted(-h)) / (2.0 * h);
        let ad = fd.tips[2].translation.map(|v| v.eps);
        assert!((ad - diff).amax() < 1e-9, "{ad:?} vs {diff:?}");
        close(&fd.tips[2].re(), &frames.tips[2], "dual tip frame");
    }

    #[test]
    fn marker_offset_inverse_closes() {
        let q = q_of(0.9, 0.7, 0.044);
        let marker = Vec3::new(0.0145, 0.0145, -0.003);
        let p = tip_transform(&q).apply(&marker);
        let back = q_from_local_marker(&p, &marker).unwrap();
        assert!((back - q).norm() < 1e-13, "{back} vs {q}");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        #[test]
        fn inverse_of_forward_is_identity(theta in prop_oneof![0.0..1e-7, 1e-7..1e-3, 1e-3..6.2], phi in -PI..PI, l in 0.005..0.1f64) {
            let q = q_of(theta, phi, l);
            let t = tip_transform(&q);
            // Orthonormal rotation with determinant +1.
            prop_assert!((t.rotation.transpose() * t.rotation - Mat3::identity()).norm() < 1e-14);
            prop_assert!((t.rotation.determinant() - 1.0).abs() < 1e-14);
            let back = q_from_local_tip(&t.translation).unwrap();
            prop_assert!((back - q).norm() < 1e-12 * (1.0 + q.norm()), "{} vs {}", back, q);
        }

        #[test]
        fn chamber_lengths_match_the_kappa_phi_formula(theta in 0.0..3.0f64, phi in -PI..PI, l in 0.01..0.05f64, psi in -PI..PI, rc in 0.001..0.02f64) {
            let ch = Chamber { angle_rad: psi, axis_radius_m: rc, inner_radius_m: 1e-3, outer_radius_m: 2e-3, braid_angle_rad: 1.5, channel: 0 };
            let want = l * (1.0 - theta / l * rc * (psi - phi).cos());
            prop_assert!((chamber_length(&q_of(theta, phi, l), &ch) - want).abs() < 1e-15);
        }
    }
}
