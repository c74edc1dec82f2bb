//! Robot descriptions: the file form [`RobotSpec`] (TOML, unit-suffixed keys) and its validated,
//! SI form [`Robot`].
//!
//! A description is read with [`Robot::load`] (a built-in name or a file path),
//! [`Robot::from_toml_str`] or [`Robot::from_spec`]. Validation happens here, once (MODEL.md §7):
//! every problem of a description is collected and reported together in
//! [`DescriptionError::Invalid`], each line naming the module and, when relevant, the chamber or
//! tip body (all counted from 1), the field as written in the file and the offending value. Inside
//! the library a [`Robot`] is trusted.
//!
//! Every value is checked in SI after conversion against the accepted ranges of
//! [`crate::limits`] (where the model's formulas stay finite), vectors must have exactly three
//! components, and the derived quantities (masses, the section, each chamber at rest) must be
//! finite: a description that validates is one every computation can work with.
//!
//! # File form
//! ```toml
//! name = "paper-arm"
//! gravity_m_s2 = [0.0, -9.81, 0.0]   # world frame [m/s²]            default [0, -9.81, 0]
//! section = "auto"                   # "closed" | "chord" | "auto"    default "auto"
//! body_energy = "exact"              # "exact" | "paper"              default "exact"
//! chamber_model = "braided"          # "braided" | "simplified"       default "braided"
//!
//! [[module]]                         # one table per module, from the base
//! length_mm = 20.0
//! outer_radius_mm = 14.1
//! passage_radius_mm = 2.5            # default 0 (solid body)
//! youngs_modulus_kpa = 17.324
//! weight_n = 0.38259                 # exactly one of weight_n, mass_g, density_kg_m3
//! twist_deg = -31.2                  # default 0
//! max_pressure_kpa = 100.0           # default 100
//! min_pressure_kpa = 0.0             # default 0; lowest pressure the bounded inverse may send
//! tracked_point_mm = [0.0, 0.0, 0.0] # optional, tip frame; default the tip itself
//! load_point_mm = [0.0, 0.0, 0.0]    # optional, tip frame, or "tip"; default the tip:
//!                                    # where a measured force acts when its row gives no point
//! material = { model = "yeoh", c2_kpa = 0.5, c3_kpa = 0.0 }
//!                                    # optional; default { model = "neo-hookean" } (the
//!                                    # paper's); Yeoh adds C2 (I1−3)² + C3 (I1−3)³ to the
//!                                    # (E/6)(I1−3) of the body and of the chamber walls (one
//!                                    # silicone, like E); or { model = "mooney-rivlin",
//!                                    # c01_kpa = 2.0 }: C10 (I1−3) + C01 (I2−3) with
//!                                    # C10 = E/6 − C01, 0 ≤ C01 ≤ E/6 (the body stays
//!                                    # neo-Hookean, I2 = I1 in its plane-strain flexure; C01
//!                                    # acts in the chamber walls): see docs/model-extensions.md
//! notes = "free text"                # optional
//!
//! [[module.chamber]]                 # one table per chamber ...
//! angle_deg = 0.0
//! axis_radius_mm = 12.2
//! inner_radius_mm = 6.0
//! outer_radius_mm = 9.2
//! braid_angle_deg = 89.9
//! channel = 1                        # 1..=3
//!
//! [module.chamber_triad]             # ... and/or the paper's three-chamber layout
//! first_angle_deg = 0.0              # chambers at first + (0, +120°, -120°), channels 1, 2, 3
//! axis_radius_mm = 12.2
//! inner_radius_mm = 6.0
//! outer_radius_mm = 9.2
//! braid_angle_deg = 89.9
//!
//! [[module.tip_body]]                # optional, any number
//! weight_n = 0.13734                 # or mass_g
//! offset_mm = [0.0, 0.0, 0.0]        # centre of mass, module tip frame
//! ```
//!
//! # Conversions
//! mm → m, kPa → Pa, deg → rad, g → kg. A weight `w` \[N\] becomes the mass `w / |g|` with `g` the
//! robot's gravity vector; when `|g| = 0` (gravity switched off) [`WEIGHT_FALLBACK_G_M_S2`] = 9.81
//! m/s² is used instead, so that a weight still means the same mass. A density `ρ` \[kg/m³\] gives
//! `m = ρ l_i A_solid`, `A_solid = π (r_So² − r_Si²) − Σ_j π r_ii,j²` (body plus chamber walls,
//! MODEL.md §5). Channels are numbered 1..=3 in files and 0..=2 in [`Chamber::channel`].
//!
//! A module's chambers are, in order: the `[[module.chamber]]` tables as written, then the three
//! chambers of `[module.chamber_triad]`. Section findings ("chamber j: …") use that numbering.

use serde::{Deserialize, Serialize};

use crate::chamber::ChamberGeometry;
use crate::error::DescriptionError;
use crate::limits;
use crate::module_index::ModuleIndex;
use crate::robot::{
    BodyEnergyForm, Chamber, ChamberModel, ModelOptions, Module, Robot, SectionMode, TipBody,
    CHANNELS,
};
use crate::section::{Disc, Section, SectionKind};

/// Default gravity of a description \[m/s²\], world frame: an upright arm.
pub const DEFAULT_GRAVITY_M_S2: [f64; 3] = [0.0, -9.81, 0.0];

/// Default largest channel pressure \[kPa\] (gauge).
pub const DEFAULT_MAX_PRESSURE_KPA: f64 = 100.0;

/// Gravitational acceleration \[m/s²\] used to turn a weight into a mass when the robot's gravity
/// vector is zero.
pub const WEIGHT_FALLBACK_G_M_S2: f64 = 9.81;

/// The built-in robots: name and TOML text (files in the repository's `robots/`).
const BUILTINS: &[(&str, &str)] = &[
    (
        "stiff-flop-2016",
        include_str!("../../../robots/stiff-flop-2016.toml"),
    ),
    (
        "stiff-flop-module",
        include_str!("../../../robots/stiff-flop-module.toml"),
    ),
];

const BUILTIN_NAMES: &[&str] = &["stiff-flop-2016", "stiff-flop-module"];

/// Names of the built-in robot descriptions (usable with [`Robot::load`]).
///
/// * `stiff-flop-2016`: the paper's two-module arm, Table 1 with errata E11/E12 (MODEL.md §10).
/// * `stiff-flop-module`: the real hanging single module of the measured data set (see the README).
pub fn builtin_names() -> &'static [&'static str] {
    BUILTIN_NAMES
}

/// The TOML text of a built-in robot, or `None` for an unknown name.
pub fn builtin_toml(name: &str) -> Option<&'static str> {
    BUILTINS.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

fn default_gravity() -> [f64; 3] {
    DEFAULT_GRAVITY_M_S2
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn default_max_pressure() -> f64 {
    DEFAULT_MAX_PRESSURE_KPA
}

/// A robot description as written in a file (units in the key names). Convert with
/// [`Robot::from_spec`]; the inverse is [`Robot::to_spec`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// Name of the robot.
    pub name: String,
    /// Gravity vector in the world frame \[m/s²\]; default `(0, −9.81, 0)` (upright arm).
    #[serde(default = "default_gravity", deserialize_with = "three::required")]
    pub gravity_m_s2: [f64; 3],
    /// Section integral requested (`auto` is resolved per module); default `auto`.
    #[serde(default)]
    pub section: SectionMode,
    /// Body energy form; default `exact`.
    #[serde(default)]
    pub body_energy: BodyEnergyForm,
    /// Chamber model; default `braided`.
    #[serde(default)]
    pub chamber_model: ChamberModel,
    /// Modules from the base (`[[module]]` tables).
    #[serde(rename = "module", default)]
    pub modules: Vec<ModuleSpec>,
}

/// Which strain-energy density a module's body has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MaterialModel {
    /// `W = (E/6)(I1 − 3)`.
    NeoHookean,
    /// `W = (E/6)(I1 − 3) + C2 (I1 − 3)² + C3 (I1 − 3)³`.
    Yeoh,
    /// `W = C10 (I1 − 3) + C01 (I2 − 3)`, `C10 = E/6 − C01`.
    MooneyRivlin,
}

/// A module's `material = { model = …, … }` table (file form of
/// [`Material`](crate::material::Material)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    /// `"neo-hookean"`, `"yeoh"` or `"mooney-rivlin"`.
    pub model: MaterialModel,
    /// Yeoh `C2` \[kPa\]; default 0 (yeoh only).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub c2_kpa: f64,
    /// Yeoh `C3` \[kPa\], ≥ 0; default 0 (yeoh only).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub c3_kpa: f64,
    /// Mooney–Rivlin `C01` \[kPa\], `0 ≤ C01 ≤ E/6`; default 0 (mooney-rivlin only).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub c01_kpa: f64,
}

impl MaterialSpec {
    /// The file form of a validated material.
    pub fn of(material: &crate::material::Material) -> MaterialSpec {
        match *material {
            crate::material::Material::NeoHookean => MaterialSpec {
                model: MaterialModel::NeoHookean,
                c2_kpa: 0.0,
                c3_kpa: 0.0,
                c01_kpa: 0.0,
            },
            crate::material::Material::Yeoh { c2_pa, c3_pa } => MaterialSpec {
                model: MaterialModel::Yeoh,
                c2_kpa: c2_pa / 1e3,
                c3_kpa: c3_pa / 1e3,
                c01_kpa: 0.0,
            },
            crate::material::Material::MooneyRivlin { c01_pa } => MaterialSpec {
                model: MaterialModel::MooneyRivlin,
                c2_kpa: 0.0,
                c3_kpa: 0.0,
                c01_kpa: c01_pa / 1e3,
            },
        }
    }

    /// Validates the table against the module's Young's modulus \[Pa\] and converts it to SI.
    ///
    /// # Errors
    /// [`MaterialError`](crate::material::MaterialError) naming the field (`c2_kpa`, `c3_kpa`,
    /// `c01_kpa`), also for a key of another model.
    pub fn to_material(
        &self,
        youngs_modulus_pa: f64,
    ) -> Result<crate::material::Material, crate::material::MaterialError> {
        // Each key belongs to one model; a nonzero key of another model is refused (NaN too).
        for (field, value, owner) in [
            ("c2_kpa", self.c2_kpa, MaterialModel::Yeoh),
            ("c3_kpa", self.c3_kpa, MaterialModel::Yeoh),
            ("c01_kpa", self.c01_kpa, MaterialModel::MooneyRivlin),
        ] {
            if value != 0.0 && self.model != owner {
                let owner_name = match owner {
                    MaterialModel::MooneyRivlin => "mooney-rivlin",
                    _ => "yeoh",
                };
                return Err(crate::material::MaterialError {
                    field,
                    value,
                    reason: format!("applies to model = \"{owner_name}\" only"),
                });
            }
        }
        let material = match self.model {
            MaterialModel::NeoHookean => crate::material::Material::NeoHookean,
            MaterialModel::Yeoh => crate::material::Material::Yeoh {
                c2_pa: self.c2_kpa * 1e3,
                c3_pa: self.c3_kpa * 1e3,
            },
            MaterialModel::MooneyRivlin => crate::material::Material::MooneyRivlin {
                c01_pa: self.c01_kpa * 1e3,
            },
        };
        material.validate(youngs_modulus_pa)?;
        Ok(material)
    }
}

/// One `[[module]]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModuleSpec {
    /// `l_i` \[mm\]: initial length, > 0.
    pub length_mm: f64,
    /// `r_So` \[mm\]: outer radius of the body, > 0.
    pub outer_radius_mm: f64,
    /// `r_Si` \[mm\]: radius of the central passage, `0 ≤ r_Si < r_So`; default 0 (solid).
    #[serde(default)]
    pub passage_radius_mm: f64,
    /// `E` \[kPa\]: Young's modulus, > 0.
    pub youngs_modulus_kpa: f64,
    /// Weight of the module \[N\] (mass = weight / |g|). Exactly one of `weight_n`, `mass_g`,
    /// `density_kg_m3`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weight_n: Option<f64>,
    /// Mass of the module \[g\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_g: Option<f64>,
    /// Density of the silicone \[kg/m³\] (mass = ρ l_i A_solid, MODEL.md §5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density_kg_m3: Option<f64>,
    /// `φb` \[deg\]: twist of the module's base frame about its own +y axis relative to the previous
    /// module's tip frame (module 1: the world frame); default 0.
    #[serde(default)]
    pub twist_deg: f64,
    /// Largest admissible channel pressure \[kPa\] (gauge), > 0; default 100.
    #[serde(default = "default_max_pressure")]
    pub max_pressure_kpa: f64,
    /// Smallest admissible channel pressure \[kPa\] (gauge; negative = vacuum), finite and
    /// `≤ max_pressure_kpa`; default 0. Bounds the pressures of the bounded inverse statics.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub min_pressure_kpa: f64,
    /// Tracked point (a marker) in the module's tip frame \[mm\]; default the tip itself.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "three::optional"
    )]
    pub tracked_point_mm: Option<[f64; 3]>,
    /// Default point of application of a measured force, module tip frame: a point \[mm\] or
    /// `"tip"`; default the tip. Used for every force of a data set or batch row that gives no
    /// `load_point_*_mm` of its own. A point of its own, not tied to `tracked_point_mm`: where a
    /// force acts is a property of the load (a sensor's far end), while fitting the tracked point
    /// corrects where a marker sits.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub load_point_mm: Option<LoadPointSpec>,
    /// Strain-energy density of the module's silicone, the body's and the chamber walls' (they
    /// share E too); default neo-Hookean (see [`MaterialSpec`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub material: Option<MaterialSpec>,
    /// Free text (provenance); not kept in the [`Robot`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub notes: Option<String>,
    /// Explicit chambers (`[[module.chamber]]` tables).
    #[serde(rename = "chamber", default, skip_serializing_if = "Vec::is_empty")]
    pub chambers: Vec<ChamberSpec>,
    /// The paper's three-chamber layout (`[module.chamber_triad]`), added after the explicit chambers.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chamber_triad: Option<ChamberTriadSpec>,
    /// Rigid bodies fixed to the module's tip (`[[module.tip_body]]` tables).
    #[serde(rename = "tip_body", default, skip_serializing_if = "Vec::is_empty")]
    pub tip_bodies: Vec<TipBodySpec>,
}

/// The `load_point_mm` key of a module: a point in the tip frame \[mm\] or a named point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum LoadPointSpec {
    /// A point in the module's tip frame \[mm\].
    Point([f64; 3]),
    /// `"tip"`: the tip itself.
    Named(String),
}

/// Resolves and checks a module's `load_point_mm` (tip frame, m); `None` after a problem.
fn resolve_load_point(
    ctx: &str,
    spec: Option<&LoadPointSpec>,
    ck: &mut Checker,
) -> Option<[f64; 3]> {
    match spec {
        None => Some([0.0; 3]),
        Some(LoadPointSpec::Point(p)) => ck.finite3(ctx, "load_point_mm", *p).then(|| p.map(mm)),
        Some(LoadPointSpec::Named(name)) => match name.as_str() {
            "tip" => Some([0.0; 3]),
            other => {
                ck.push(
                    ctx,
                    format!(
                        "load_point_mm = {other:?}: expected a point [x, y, z] in mm or \"tip\""
                    ),
                );
                None
            }
        },
    }
}

/// One `[[module.chamber]]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChamberSpec {
    /// `ψ_j` \[deg\]: position angle about the module's +y axis (x towards −z).
    pub angle_deg: f64,
    /// `r_Cj` \[mm\]: distance of the chamber axis from the module axis, > 0.
    pub axis_radius_mm: f64,
    /// `r_ii` \[mm\]: lumen radius, `0 < r_ii < r_oi`.
    pub inner_radius_mm: f64,
    /// `r_oi` \[mm\]: outer radius of the chamber wall, > 0.
    pub outer_radius_mm: f64,
    /// `γ0` \[deg\]: braid angle, in (0, 90].
    pub braid_angle_deg: f64,
    /// Pressure channel, 1..=3.
    pub channel: i64,
}

/// A `[module.chamber_triad]` table: three identical chambers at `ψ = first + (0, +120°, −120°)`,
/// on channels 1, 2, 3 (the paper's layout).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChamberTriadSpec {
    /// `ψ_1` \[deg\]: angle of the first chamber (channel 1); default 0.
    #[serde(default)]
    pub first_angle_deg: f64,
    /// `r_C` \[mm\]: distance of the chamber axes from the module axis, > 0.
    pub axis_radius_mm: f64,
    /// `r_ii` \[mm\]: lumen radius, `0 < r_ii < r_oi`.
    pub inner_radius_mm: f64,
    /// `r_oi` \[mm\]: outer radius of the chamber walls, > 0.
    pub outer_radius_mm: f64,
    /// `γ0` \[deg\]: braid angle, in (0, 90].
    pub braid_angle_deg: f64,
}

/// One `[[module.tip_body]]` table: a rigid body fixed to the module's tip.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TipBodySpec {
    /// Weight \[N\] (mass = weight / |g|). Exactly one of `weight_n`, `mass_g`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weight_n: Option<f64>,
    /// Mass \[g\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_g: Option<f64>,
    /// Centre of mass in the module's tip frame \[mm\]; default the tip.
    #[serde(default, deserialize_with = "three::required")]
    pub offset_mm: [f64; 3],
}

/// Vectors of exactly three components (x, y, z): serde's fixed-size arrays would read the first
/// three of a longer list and drop the rest silently.
mod three {
    use serde::{Deserialize, Deserializer};

    fn exactly<'de, D: Deserializer<'de>>(v: Vec<f64>) -> Result<[f64; 3], D::Error> {
        <[f64; 3]>::try_from(v.as_slice()).map_err(|_| {
            serde::de::Error::custom(format!(
                "expected a vector of 3 components [x, y, z], got {} component{}",
                v.len(),
                if v.len() == 1 { "" } else { "s" }
            ))
        })
    }

    pub fn required<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
        exactly::<D>(Vec::<f64>::deserialize(d)?)
    }

    pub fn optional<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[f64; 3]>, D::Error> {
        Option::<Vec<f64>>::deserialize(d)?
            .map(exactly::<D>)
            .transpose()
    }
}

// ------------------------------------------------------------------------------------- validation

/// Collects problems; every check returns whether the value passed.
struct Checker {
    problems: Vec<String>,
}

impl Checker {
    fn push(&mut self, ctx: &str, msg: String) {
        if ctx.is_empty() {
            self.problems.push(msg);
        } else {
            self.problems.push(format!("{ctx}: {msg}"));
        }
    }

    fn finite(&mut self, ctx: &str, field: &str, v: f64) -> bool {
        if v.is_finite() {
            true
        } else {
            self.push(ctx, format!("{field} = {v}: must be a finite number"));
            false
        }
    }

    fn finite3(&mut self, ctx: &str, field: &str, v: [f64; 3]) -> bool {
        if v.iter().all(|x| x.is_finite()) {
            true
        } else {
            self.push(
                ctx,
                format!(
                    "{field} = [{}, {}, {}]: every component must be a finite number",
                    v[0], v[1], v[2]
                ),
            );
            false
        }
    }

    fn positive(&mut self, ctx: &str, field: &str, v: f64) -> bool {
        if !self.finite(ctx, field, v) {
            return false;
        }
        if v > 0.0 {
            true
        } else {
            self.push(ctx, format!("{field} = {v}: must be positive"));
            false
        }
    }

    fn non_negative(&mut self, ctx: &str, field: &str, v: f64) -> bool {
        if !self.finite(ctx, field, v) {
            return false;
        }
        if v >= 0.0 {
            true
        } else {
            self.push(ctx, format!("{field} = {v}: must not be negative"));
            false
        }
    }

    /// `v` (file unit, finite) whose SI value `si` must lie in `[lo, hi]` (SI; `to_file` converts
    /// SI back to the file unit for the message). A relative allowance of 1e-12 absorbs the
    /// rounding of unit conversions, so a description written back by [`Robot::to_spec`] stays
    /// valid at the limits.
    #[allow(clippy::too_many_arguments)]
    fn range(
        &mut self,
        ctx: &str,
        field: &str,
        v: f64,
        si: f64,
        (lo, hi): (f64, f64),
        to_file: f64,
        unit: &str,
    ) -> bool {
        if si >= lo - 1e-12 * lo.abs() && si <= hi + 1e-12 * hi.abs() {
            true
        } else {
            self.push(
                ctx,
                format!(
                    "{field} = {}: outside the accepted range {} to {} {unit} (the limits where the model stays finite)",
                    show(v),
                    short(lo * to_file),
                    short(hi * to_file)
                ),
            );
            false
        }
    }

    /// A positive length or radius \[mm\] within [`limits::MIN_LENGTH_M`]..[`limits::MAX_LENGTH_M`].
    fn length(&mut self, ctx: &str, field: &str, v_mm: f64) -> bool {
        self.positive(ctx, field, v_mm)
            && self.range(
                ctx,
                field,
                v_mm,
                mm(v_mm),
                (limits::MIN_LENGTH_M, limits::MAX_LENGTH_M),
                1e3,
                "mm",
            )
    }

    /// A finite angle \[deg\] of magnitude at most [`limits::MAX_ANGLE_DEG`].
    fn angle(&mut self, ctx: &str, field: &str, v_deg: f64) -> bool {
        let max = limits::MAX_ANGLE_DEG.to_radians();
        self.finite(ctx, field, v_deg)
            && self.range(
                ctx,
                field,
                v_deg,
                v_deg.to_radians(),
                (-max, max),
                180.0 / std::f64::consts::PI,
                "deg",
            )
    }

    /// A finite point \[mm\] whose components are at most [`limits::MAX_LENGTH_M`] in magnitude.
    fn offset(&mut self, ctx: &str, field: &str, v_mm: [f64; 3]) -> bool {
        if !self.finite3(ctx, field, v_mm) {
            return false;
        }
        if limits::all_within(&v_mm.map(mm), limits::MAX_LENGTH_M * (1.0 + 1e-12)) {
            true
        } else {
            self.push(
                ctx,
                format!(
                    "{field} = [{}, {}, {}]: every component must lie within ±{} mm",
                    show(v_mm[0]),
                    show(v_mm[1]),
                    show(v_mm[2]),
                    short(limits::MAX_LENGTH_M * 1e3)
                ),
            );
            false
        }
    }

    /// A mass \[kg\] derived from `what` (the field as written) at most [`limits::MAX_MASS_KG`].
    fn mass(&mut self, ctx: &str, what: &str, mass_kg: f64) -> bool {
        if mass_kg.is_finite() && mass_kg <= limits::MAX_MASS_KG * (1.0 + 1e-12) {
            true
        } else {
            self.push(
                ctx,
                format!(
                    "{what} gives a mass of {mass_kg:e} kg: above the accepted {} kg",
                    short(limits::MAX_MASS_KG)
                ),
            );
            false
        }
    }

    /// Checks the chamber geometry shared by `[[module.chamber]]` and `[module.chamber_triad]`;
    /// returns whether the disc (axis radius, outer radius) is usable for the section.
    fn chamber_geometry(
        &mut self,
        ctx: &str,
        axis_mm: f64,
        inner_mm: f64,
        outer_mm: f64,
        braid_deg: f64,
    ) -> bool {
        let axis_ok = self.length(ctx, "axis_radius_mm", axis_mm);
        let inner_ok = self.length(ctx, "inner_radius_mm", inner_mm);
        let outer_ok = self.length(ctx, "outer_radius_mm", outer_mm);
        if inner_ok && outer_ok && inner_mm >= outer_mm {
            self.push(
                ctx,
                format!(
                    "inner_radius_mm = {inner_mm} must be less than outer_radius_mm = {outer_mm}"
                ),
            );
        }
        if self.finite(ctx, "braid_angle_deg", braid_deg) && (braid_deg <= 0.0 || braid_deg > 90.0)
        {
            self.push(
                ctx,
                format!("braid_angle_deg = {braid_deg}: must be in (0, 90]"),
            );
        } else if braid_deg < limits::MIN_BRAID_ANGLE_DEG {
            // 1/sin²γ0 enters the chamber's volume and its derivatives.
            self.push(
                ctx,
                format!(
                    "braid_angle_deg = {}: must be at least {}° (1/sin²γ0 must stay finite)",
                    show(braid_deg),
                    limits::MIN_BRAID_ANGLE_DEG
                ),
            );
        }
        axis_ok && outer_ok
    }
}

/// A chamber converted to SI together with what validation found about it.
struct ChamberIn {
    chamber: Chamber,
    /// Angle, axis radius and outer radius valid: the disc can go into the section.
    disc_ok: bool,
}

fn mm(v: f64) -> f64 {
    v / 1e3
}

/// A value for a message: plain decimals for ordinary magnitudes, scientific notation for extreme
/// ones (`5e-324`, not 324 digits).
fn show(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-5..1e16).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// A limit for a message: 12 significant digits, shortest form (`0.001`, not `0.0009999999999999998`).
fn short(v: f64) -> String {
    let rounded: f64 = format!("{v:.11e}").parse().unwrap_or(v);
    format!("{rounded}")
}

/// Builds one module, pushing its problems and warnings. `None` when it has problems.
fn build_module(
    index: usize,
    m: &ModuleSpec,
    g_norm: f64,
    requested: SectionMode,
    chamber_model: ChamberModel,
    ck: &mut Checker,
    warnings: &mut Vec<String>,
) -> Option<Module> {
    let start = ck.problems.len();
    let ctx = ModuleIndex::new(index).to_string();
    let length_ok = ck.length(&ctx, "length_mm", m.length_mm);
    let outer_ok = ck.length(&ctx, "outer_radius_mm", m.outer_radius_mm);
    let passage_ok = ck.non_negative(&ctx, "passage_radius_mm", m.passage_radius_mm)
        && (m.passage_radius_mm == 0.0
            || ck.length(&ctx, "passage_radius_mm", m.passage_radius_mm));
    let modulus_ok = ck.positive(&ctx, "youngs_modulus_kpa", m.youngs_modulus_kpa)
        && ck.range(
            &ctx,
            "youngs_modulus_kpa",
            m.youngs_modulus_kpa,
            m.youngs_modulus_kpa * 1e3,
            (limits::MIN_YOUNGS_MODULUS_PA, limits::MAX_YOUNGS_MODULUS_PA),
            1e-3,
            "kPa",
        );
    ck.angle(&ctx, "twist_deg", m.twist_deg);
    if ck.positive(&ctx, "max_pressure_kpa", m.max_pressure_kpa) {
        ck.range(
            &ctx,
            "max_pressure_kpa",
            m.max_pressure_kpa,
            m.max_pressure_kpa * 1e3,
            (0.0, limits::MAX_PRESSURE_PA),
            1e-3,
            "kPa",
        );
    }
    if ck.finite(&ctx, "min_pressure_kpa", m.min_pressure_kpa)
        && ck.range(
            &ctx,
            "min_pressure_kpa",
            m.min_pressure_kpa,
            m.min_pressure_kpa * 1e3,
            (-limits::MAX_PRESSURE_PA, limits::MAX_PRESSURE_PA),
            1e-3,
            "kPa",
        )
        && m.max_pressure_kpa > 0.0
        && m.min_pressure_kpa > m.max_pressure_kpa
    {
        ck.push(
            &ctx,
            format!(
                "min_pressure_kpa = {} must not exceed max_pressure_kpa = {}",
                m.min_pressure_kpa, m.max_pressure_kpa
            ),
        );
    }
    if let Some(p) = m.tracked_point_mm {
        ck.offset(&ctx, "tracked_point_mm", p);
    }
    let too_many_chambers =
        m.chambers.len() + 3 * usize::from(m.chamber_triad.is_some()) > limits::MAX_CHAMBERS;
    if too_many_chambers {
        ck.push(
            &ctx,
            format!(
                "{} chambers: at most {} per module",
                m.chambers.len() + 3 * usize::from(m.chamber_triad.is_some()),
                limits::MAX_CHAMBERS
            ),
        );
        // Not built: their section would cost time for a description that is refused anyway.
        return None;
    }
    if m.tip_bodies.len() > limits::MAX_TIP_BODIES {
        ck.push(
            &ctx,
            format!(
                "{} tip bodies: at most {} per module",
                m.tip_bodies.len(),
                limits::MAX_TIP_BODIES
            ),
        );
        return None;
    }
    let load_point_m = resolve_load_point(&ctx, m.load_point_mm.as_ref(), ck);
    let mut radii_ok = outer_ok && passage_ok;
    if radii_ok && m.passage_radius_mm >= m.outer_radius_mm {
        ck.push(
            &ctx,
            format!(
                "passage_radius_mm = {} must be less than outer_radius_mm = {}",
                m.passage_radius_mm, m.outer_radius_mm
            ),
        );
        radii_ok = false;
    }

    // Chambers: explicit first, then the triad.
    let mut chambers: Vec<ChamberIn> = Vec::new();
    for (j, c) in m.chambers.iter().enumerate() {
        let cctx = format!("{ctx}, chamber {}", j + 1);
        let angle_ok = ck.angle(&cctx, "angle_deg", c.angle_deg);
        let disc_ok = ck.chamber_geometry(
            &cctx,
            c.axis_radius_mm,
            c.inner_radius_mm,
            c.outer_radius_mm,
            c.braid_angle_deg,
        );
        let channel_ok = (1..=CHANNELS as i64).contains(&c.channel);
        if !channel_ok {
            ck.push(&cctx, format!("channel = {}: must be 1, 2 or 3", c.channel));
        }
        chambers.push(ChamberIn {
            chamber: Chamber {
                angle_rad: c.angle_deg.to_radians(),
                axis_radius_m: mm(c.axis_radius_mm),
                inner_radius_m: mm(c.inner_radius_mm),
                outer_radius_m: mm(c.outer_radius_mm),
                braid_angle_rad: c.braid_angle_deg.to_radians(),
                channel: if channel_ok {
                    (c.channel - 1) as usize
                } else {
                    usize::MAX
                },
            },
            disc_ok: angle_ok && disc_ok,
        });
    }
    if let Some(t) = &m.chamber_triad {
        let tctx = format!("{ctx}, chamber_triad");
        // The triad's chambers sit at first + 120° and first − 120°: those must be in range too.
        let angle_ok = ck.angle(&tctx, "first_angle_deg", t.first_angle_deg)
            && ck.angle(&tctx, "first_angle_deg + 120", t.first_angle_deg + 120.0)
            && ck.angle(&tctx, "first_angle_deg - 120", t.first_angle_deg - 120.0);
        let disc_ok = ck.chamber_geometry(
            &tctx,
            t.axis_radius_mm,
            t.inner_radius_mm,
            t.outer_radius_mm,
            t.braid_angle_deg,
        );
        for (k, delta_deg) in [0.0, 120.0, -120.0].into_iter().enumerate() {
            chambers.push(ChamberIn {
                chamber: Chamber {
                    angle_rad: (t.first_angle_deg + delta_deg).to_radians(),
                    axis_radius_m: mm(t.axis_radius_mm),
                    inner_radius_m: mm(t.inner_radius_mm),
                    outer_radius_m: mm(t.outer_radius_mm),
                    braid_angle_rad: t.braid_angle_deg.to_radians(),
                    channel: k,
                },
                disc_ok: angle_ok && disc_ok,
            });
        }
    }
    if chambers.is_empty() {
        ck.push(
            &ctx,
            "no chamber: give [[module.chamber]] tables or a [module.chamber_triad] table".into(),
        );
    } else {
        for k in 0..CHANNELS {
            if !chambers.iter().any(|c| c.chamber.channel == k) {
                ck.push(&ctx, format!("channel {} has no chamber (each of the channels 1, 2, 3 needs at least one)", k + 1));
            }
        }
    }

    // Mass of the body: exactly one of weight_n, mass_g, density_kg_m3.
    let given: Vec<String> = [
        ("weight_n", m.weight_n),
        ("mass_g", m.mass_g),
        ("density_kg_m3", m.density_kg_m3),
    ]
    .iter()
    .filter_map(|(f, v)| v.map(|v| format!("{f} = {v}")))
    .collect();
    let mut mass_kg = f64::NAN;
    match given.len() {
        0 => ck.push(
            &ctx,
            "no mass: give exactly one of weight_n, mass_g, density_kg_m3".into(),
        ),
        1 => {
            if let Some(w) = m.weight_n {
                if ck.non_negative(&ctx, "weight_n", w)
                    && ck.mass(
                        &ctx,
                        &format!("weight_n = {} at |g| = {} m/s²", show(w), show(g_norm)),
                        w / g_norm,
                    )
                {
                    mass_kg = w / g_norm;
                }
            } else if let Some(g) = m.mass_g {
                if ck.non_negative(&ctx, "mass_g", g)
                    && ck.mass(&ctx, &format!("mass_g = {}", show(g)), g / 1e3)
                {
                    mass_kg = g / 1e3;
                }
            } else if let Some(rho) = m.density_kg_m3 {
                if ck.non_negative(&ctx, "density_kg_m3", rho)
                    && ck.range(
                        &ctx,
                        "density_kg_m3",
                        rho,
                        rho,
                        (0.0, limits::MAX_DENSITY_KG_M3),
                        1.0,
                        "kg/m³",
                    )
                    && length_ok
                    && radii_ok
                    && chambers.iter().all(|c| c.chamber.inner_radius_m > 0.0)
                {
                    let lumens: f64 = chambers
                        .iter()
                        .map(|c| c.chamber.inner_radius_m.powi(2))
                        .sum();
                    let ro = mm(m.outer_radius_mm);
                    let ri = mm(m.passage_radius_mm);
                    let area_m2 = std::f64::consts::PI * (ro * ro - ri * ri - lumens);
                    if area_m2 > 0.0 {
                        mass_kg = rho * mm(m.length_mm) * area_m2;
                        ck.mass(&ctx, &format!("density_kg_m3 = {}", show(rho)), mass_kg);
                    } else {
                        ck.push(
                            &ctx,
                            format!(
                                "density_kg_m3 = {rho} needs a positive solid area, but π(r_So² − r_Si²) − Σ π r_ii² = {:.6} mm² (outer_radius_mm, passage_radius_mm, chamber inner_radius_mm)",
                                area_m2 * 1e6
                            ),
                        );
                    }
                }
            }
        }
        _ => ck.push(
            &ctx,
            format!(
                "give exactly one of weight_n, mass_g, density_kg_m3, not {}",
                given.join(" and ")
            ),
        ),
    }

    // Tip bodies.
    let mut tip_bodies = Vec::with_capacity(m.tip_bodies.len());
    for (k, b) in m.tip_bodies.iter().enumerate() {
        let bctx = format!("{ctx}, tip_body {}", k + 1);
        ck.offset(&bctx, "offset_mm", b.offset_mm);
        let mass = match (b.weight_n, b.mass_g) {
            (Some(w), None) => (ck.non_negative(&bctx, "weight_n", w)
                && ck.mass(
                    &bctx,
                    &format!("weight_n = {} at |g| = {} m/s²", show(w), show(g_norm)),
                    w / g_norm,
                ))
            .then(|| w / g_norm),
            (None, Some(g)) => (ck.non_negative(&bctx, "mass_g", g)
                && ck.mass(&bctx, &format!("mass_g = {}", show(g)), g / 1e3))
            .then(|| g / 1e3),
            (None, None) => {
                ck.push(
                    &bctx,
                    "no mass: give exactly one of weight_n, mass_g".into(),
                );
                None
            }
            (Some(w), Some(g)) => {
                ck.push(
                    &bctx,
                    format!(
                        "give exactly one of weight_n, mass_g, not weight_n = {w} and mass_g = {g}"
                    ),
                );
                None
            }
        };
        tip_bodies.push(TipBody {
            mass_kg: mass.unwrap_or(f64::NAN),
            offset_m: b.offset_mm.map(mm),
        });
    }

    // Section: only with valid radii (Section::new's preconditions).
    let mut section = None;
    if radii_ok && !chambers.is_empty() && chambers.iter().all(|c| c.disc_ok) {
        let holes = chambers
            .iter()
            .map(|c| {
                let centre = c.chamber.centre_m();
                Disc {
                    centre_m: [centre[0], centre[2]],
                    radius_m: c.chamber.outer_radius_m,
                }
            })
            .collect::<Vec<_>>();
        let (ro, ri) = (mm(m.outer_radius_mm), mm(m.passage_radius_mm));
        let findings = Section::survey(ro, ri, &holes);
        // `auto` is resolved here: the closed form where it applies, else the chord rule.
        let kind = match requested {
            SectionMode::Closed => SectionKind::Closed,
            SectionMode::Chord => SectionKind::Chord,
            SectionMode::Auto if findings.closed_form_applies => SectionKind::Closed,
            SectionMode::Auto => SectionKind::Chord,
        };
        warnings.extend(findings.warnings.into_iter().map(|w| format!("{ctx}: {w}")));
        match Section::new(ro, ri, holes, kind) {
            Ok(s) => section = Some(s),
            Err(e) => {
                for p in e.problems {
                    let hint = if p.contains("outside the body") {
                        " (check axis_radius_mm, the chamber's outer_radius_mm and the module's outer_radius_mm)"
                    } else {
                        ""
                    };
                    ck.push(&ctx, format!("{p}{hint}"));
                }
            }
        }
    }

    let material = match &m.material {
        None => Some(crate::material::Material::NeoHookean),
        Some(spec) if modulus_ok => match spec.to_material(m.youngs_modulus_kpa * 1e3) {
            Ok(material) => Some(material),
            Err(e) => {
                ck.push(&ctx, e.to_string());
                None
            }
        },
        Some(_) => None,
    };
    if ck.problems.len() > start {
        return None;
    }
    let module = Module {
        length_m: mm(m.length_mm),
        outer_radius_m: mm(m.outer_radius_mm),
        passage_radius_m: mm(m.passage_radius_mm),
        youngs_modulus_pa: m.youngs_modulus_kpa * 1e3,
        mass_kg,
        twist_rad: m.twist_deg.to_radians(),
        max_pressure_pa: m.max_pressure_kpa * 1e3,
        min_pressure_pa: m.min_pressure_kpa * 1e3,
        chambers: chambers.into_iter().map(|c| c.chamber).collect(),
        tip_bodies,
        tracked_point_m: m.tracked_point_mm.unwrap_or([0.0; 3]).map(mm),
        load_point_m: load_point_m?,
        section: section?,
        material: material?,
    };
    if modulus_ok {
        check_derived(&ctx, &module, chamber_model, ck);
    }
    (ck.problems.len() == start).then_some(module)
}

/// The quantities the model derives from a module's description: the section's area and first
/// moment, and each chamber's constants and domain at rest (`λ1 = 1`: the straight unloaded pose
/// that forward statics starts from). With the accepted ranges they are finite; a chamber whose
/// rest pose lies outside the domain (`dv_C/dl ≤ 0`: a braided chamber with γ0 below
/// `acos(1/√3) ≈ 54.74°` would shorten under pressure) makes every forward solve fail, so it is
/// refused here.
fn check_derived(ctx: &str, module: &Module, chamber_model: ChamberModel, ck: &mut Checker) {
    let s = &module.section;
    if !(s.area_m2().is_finite()
        && s.area_m2() > 0.0
        && s.first_moment_m3().iter().all(|v| v.is_finite()))
    {
        ck.push(
            ctx,
            format!(
                "the cross-section's area {:e} m² or first moment [{:e}, {:e}] m³ is not a positive finite number (outer_radius_mm, passage_radius_mm, the chambers' radii)",
                s.area_m2(), s.first_moment_m3()[0], s.first_moment_m3()[1]
            ),
        );
    }
    for (j, ch) in module.chambers.iter().enumerate() {
        let geo =
            ChamberGeometry::new(ch, module.length_m, module.youngs_modulus_pa, chamber_model)
                .with_material(module.material);
        let cctx = format!("{ctx}, chamber {}", j + 1);
        if let Err(e) = geo.check(1.0) {
            ck.push(
                &cctx,
                format!(
                    "at rest (λ1 = 1) {e}; braid_angle_deg = {} (a braided chamber needs more than acos(1/√3) = 54.7356°)",
                    short(ch.braid_angle_rad.to_degrees())
                ),
            );
            continue;
        }
        let [w, dw, v, dv] = geo.energy_volume_derivatives(1.0);
        if ![w, dw, v, dv].iter().all(|x| x.is_finite()) {
            ck.push(
                &cctx,
                format!("at rest W_C = {w:e} J, dW_C/dλ = {dw:e} J, v_C = {v:e} m³, dv_C/dλ = {dv:e} m³: not all finite (the chamber's radii, braid_angle_deg, the module's length_mm and youngs_modulus_kpa)"),
            );
        }
    }
}

impl Robot {
    /// Validates a description and converts it to SI (see the [module docs](crate::description)).
    /// `origin` (a file path or built-in name) prefixes the error message.
    ///
    /// # Errors
    /// [`DescriptionError::Invalid`] listing every problem found (MODEL.md §7).
    pub fn from_spec(spec: &RobotSpec, origin: &str) -> Result<Robot, DescriptionError> {
        let mut ck = Checker {
            problems: Vec::new(),
        };
        let mut gravity_ok = ck.finite3("", "gravity_m_s2", spec.gravity_m_s2);
        let g = spec.gravity_m_s2;
        // hypot: no underflow of a tiny gravity to 0 (which would turn a weight into the mass at
        // the fallback g instead of refusing it).
        let norm = g[0].hypot(g[1]).hypot(g[2]);
        if gravity_ok && !(norm <= limits::MAX_GRAVITY_M_S2 * (1.0 + 1e-12)) {
            ck.push(
                "",
                format!(
                    "gravity_m_s2 = [{}, {}, {}]: magnitude {norm:e} m/s² above the accepted {} m/s²",
                    g[0],
                    g[1],
                    g[2],
                    short(limits::MAX_GRAVITY_M_S2)
                ),
            );
            gravity_ok = false;
        }
        let g_norm = if gravity_ok && norm > 0.0 {
            norm
        } else {
            WEIGHT_FALLBACK_G_M_S2
        };
        if spec.modules.is_empty() {
            ck.push("", "no module: give at least one [[module]] table".into());
        }
        if spec.modules.len() > limits::MAX_MODULES {
            // Refused before any module is built: a huge description must not cost time.
            ck.push(
                "",
                format!(
                    "{} modules: at most {} per robot",
                    spec.modules.len(),
                    limits::MAX_MODULES
                ),
            );
            return Err(DescriptionError::Invalid {
                origin: origin.to_string(),
                problems: ck.problems,
            });
        }
        let mut warnings = Vec::new();
        let modules: Option<Vec<Module>> = spec
            .modules
            .iter()
            .enumerate()
            .map(|(i, m)| {
                build_module(
                    i,
                    m,
                    g_norm,
                    spec.section,
                    spec.chamber_model,
                    &mut ck,
                    &mut warnings,
                )
            })
            // Build every module first (all problems recorded), then gather.
            .collect::<Vec<_>>()
            .into_iter()
            .collect();
        let modules = match modules {
            Some(modules) if ck.problems.is_empty() => modules,
            _ => {
                if ck.problems.is_empty() {
                    // Not reachable: a module is only missing when a problem was recorded.
                    ck.push("", "a module could not be built".into());
                }
                return Err(DescriptionError::Invalid {
                    origin: origin.to_string(),
                    problems: ck.problems,
                });
            }
        };
        Ok(Robot {
            name: spec.name.clone(),
            gravity_m_s2: spec.gravity_m_s2,
            options: ModelOptions {
                section: spec.section,
                body_energy: spec.body_energy,
                chamber_model: spec.chamber_model,
            },
            modules,
            warnings,
        })
    }

    /// Parses a TOML description and validates it. `origin` names the text in error messages.
    ///
    /// # Errors
    /// [`DescriptionError::Parse`] with the TOML parser's message (line, column and key) for
    /// malformed TOML, missing, unknown or mistyped keys; [`DescriptionError::Invalid`] as
    /// [`Robot::from_spec`].
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Robot, DescriptionError> {
        let spec: RobotSpec = toml::from_str(text).map_err(|e| parse_error(origin, &e))?;
        Robot::from_spec(&spec, origin)
    }

    /// Loads a built-in robot by name ([`builtin_names`]) or, failing that, a TOML file by path.
    ///
    /// # Errors
    /// [`DescriptionError::UnknownRobot`] when the argument is neither a built-in name nor an
    /// existing path; [`DescriptionError::Io`] when the file cannot be read; otherwise as
    /// [`Robot::from_toml_str`].
    pub fn load(name_or_path: &str) -> Result<Robot, DescriptionError> {
        if let Some(text) = builtin_toml(name_or_path) {
            return Robot::from_toml_str(text, name_or_path);
        }
        let path = std::path::Path::new(name_or_path);
        if !path.exists() {
            return Err(DescriptionError::UnknownRobot {
                name: name_or_path.to_string(),
                builtins: BUILTIN_NAMES.join(", "),
            });
        }
        let text = std::fs::read_to_string(path).map_err(|source| DescriptionError::Io {
            path: name_or_path.to_string(),
            source,
        })?;
        Robot::from_toml_str(&text, name_or_path)
    }

    /// The file form of this robot: explicit chambers, masses as `mass_g`, the requested section
    /// mode. `Robot::from_spec(&robot.to_spec(), _)` reproduces the robot's numbers to rounding
    /// (unit conversions are not exact inverses in binary: a few ulp). Notes are not kept in a
    /// [`Robot`] and come back empty.
    pub fn to_spec(&self) -> RobotSpec {
        let m_to_mm = |v: f64| v * 1e3;
        RobotSpec {
            name: self.name.clone(),
            gravity_m_s2: self.gravity_m_s2,
            section: self.options.section,
            body_energy: self.options.body_energy,
            chamber_model: self.options.chamber_model,
            modules: self
                .modules
                .iter()
                .map(|m| ModuleSpec {
                    length_mm: m_to_mm(m.length_m),
                    outer_radius_mm: m_to_mm(m.outer_radius_m),
                    passage_radius_mm: m_to_mm(m.passage_radius_m),
                    youngs_modulus_kpa: m.youngs_modulus_pa / 1e3,
                    weight_n: None,
                    mass_g: Some(m.mass_kg * 1e3),
                    density_kg_m3: None,
                    twist_deg: m.twist_rad.to_degrees(),
                    max_pressure_kpa: m.max_pressure_pa / 1e3,
                    min_pressure_kpa: m.min_pressure_pa / 1e3,
                    tracked_point_mm: (m.tracked_point_m != [0.0; 3])
                        .then(|| m.tracked_point_m.map(m_to_mm)),
                    load_point_mm: (m.load_point_m != [0.0; 3])
                        .then(|| LoadPointSpec::Point(m.load_point_m.map(m_to_mm))),
                    material: (m.material != crate::material::Material::NeoHookean)
                        .then(|| MaterialSpec::of(&m.material)),
                    notes: None,
                    chambers: m
                        .chambers
                        .iter()
                        .map(|c| ChamberSpec {
                            angle_deg: c.angle_rad.to_degrees(),
                            axis_radius_mm: m_to_mm(c.axis_radius_m),
                            inner_radius_mm: m_to_mm(c.inner_radius_m),
                            outer_radius_mm: m_to_mm(c.outer_radius_m),
                            braid_angle_deg: c.braid_angle_rad.to_degrees(),
                            channel: c.channel as i64 + 1,
                        })
                        .collect(),
                    chamber_triad: None,
                    tip_bodies: m
                        .tip_bodies
                        .iter()
                        .map(|b| TipBodySpec {
                            weight_n: None,
                            mass_g: Some(b.mass_kg * 1e3),
                            offset_mm: b.offset_m.map(m_to_mm),
                        })
                        .collect(),
                })
                .collect(),
        }
    }
}

impl RobotSpec {
    /// Parses a TOML description without validating its numbers (see [`Robot::from_spec`]).
    ///
    /// # Errors
    /// [`DescriptionError::Parse`] as [`Robot::from_toml_str`].
    pub fn from_toml_str(text: &str, origin: &str) -> Result<RobotSpec, DescriptionError> {
        toml::from_str(text).map_err(|e| parse_error(origin, &e))
    }

    /// Loads a built-in description by name or a TOML file by path (as [`Robot::load`]), without
    /// validating its numbers.
    ///
    /// # Errors
    /// As [`Robot::load`], except [`DescriptionError::Invalid`].
    pub fn load(name_or_path: &str) -> Result<RobotSpec, DescriptionError> {
        if let Some(text) = builtin_toml(name_or_path) {
            return RobotSpec::from_toml_str(text, name_or_path);
        }
        let path = std::path::Path::new(name_or_path);
        if !path.exists() {
            return Err(DescriptionError::UnknownRobot {
                name: name_or_path.to_string(),
                builtins: BUILTIN_NAMES.join(", "),
            });
        }
        let text = std::fs::read_to_string(path).map_err(|source| DescriptionError::Io {
            path: name_or_path.to_string(),
            source,
        })?;
        RobotSpec::from_toml_str(&text, name_or_path)
    }

    /// The description as TOML text.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("a RobotSpec always serializes to TOML")
    }
}

/// Longest line of a TOML parser message kept: the parser quotes the offending source line,
/// which may be a whole file without line breaks.
pub const PARSE_MESSAGE_LINE_CHARS: usize = 160;

/// [`DescriptionError::Parse`] with every line of the parser's message cut to
/// [`PARSE_MESSAGE_LINE_CHARS`] characters (`…` marks a cut).
fn parse_error(origin: &str, e: &toml::de::Error) -> DescriptionError {
    let message = e
        .to_string()
        .lines()
        .map(|l| match l.char_indices().nth(PARSE_MESSAGE_LINE_CHARS) {
            Some((cut, _)) => format!("{}…", &l[..cut]),
            None => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    DescriptionError::Parse {
        origin: origin.to_string(),
        message,
    }
}

impl TryFrom<&RobotSpec> for Robot {
    type Error = DescriptionError;

    /// [`Robot::from_spec`] with origin `"robot description"`.
    fn try_from(spec: &RobotSpec) -> Result<Robot, DescriptionError> {
        Robot::from_spec(spec, "robot description")
    }
}
