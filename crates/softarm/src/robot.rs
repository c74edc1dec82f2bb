//! The validated robot: an arm of modules, each a silicone body with braided fluidic chambers
//! (MODEL.md §1). Everything here is SI (m, kg, Pa, rad). A [`Robot`] is built once from a
//! [`RobotSpec`](crate::description::RobotSpec) — the unit-suffixed file form — by
//! [`Robot::from_spec`](crate::Robot::from_spec), which checks MODEL.md §7; inside the library a
//! `Robot` is trusted and never re-checked.

use crate::section::Section;

/// How the description asks the body cross-section integral `∫_Ω (I1 − 3) dA` to be evaluated
/// (MODEL.md §3); the description layer resolves it per module into a
/// [`SectionKind`](crate::section::SectionKind) (`auto`: closed where the closed form applies).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SectionMode {
    /// Full-disc subtraction in closed form; refused when holes leave the annulus or overlap.
    Closed,
    /// Numerical integration over the true section (holes clipped to the body); always valid.
    Chord,
    /// Closed where it is valid, chord otherwise (the default).
    #[default]
    Auto,
}

/// Which body energy is used (MODEL.md §3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BodyEnergyForm {
    /// The exact Rivlin flexure integral (default).
    #[default]
    Exact,
    /// The paper's binomial approximation (Eq. 26 with errata E6–E8), hollow cylinder without the
    /// chamber holes; kept for comparison only.
    Paper,
}

/// Chamber kinematics (MODEL.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ChamberModel {
    /// Inextensible braid: `λ2² = (1 − λ1² cos²γ0)/sin²γ0` (default).
    #[default]
    Braided,
    /// `λ2 = 1`: the outer radius of the chamber does not change.
    Simplified,
}

/// Model options shared by all modules of a robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ModelOptions {
    /// Section integral requested by the description (`auto` is resolved per module).
    pub section: SectionMode,
    /// Body energy form.
    pub body_energy: BodyEnergyForm,
    /// Chamber model.
    pub chamber_model: ChamberModel,
}

/// One braided fluidic chamber of a module (MODEL.md §1, §4).
#[derive(Debug, Clone, PartialEq)]
pub struct Chamber {
    /// `ψ_j` \[rad\]: position angle about the module's +y axis (x towards −z).
    pub angle_rad: f64,
    /// `r_Cj` \[m\]: distance of the chamber axis from the module axis.
    pub axis_radius_m: f64,
    /// `r_ii` \[m\]: lumen (inner) radius.
    pub inner_radius_m: f64,
    /// `r_oi` \[m\]: outer radius of the chamber wall (the braid).
    pub outer_radius_m: f64,
    /// `γ0` \[rad\]: braid angle, in (0, π/2]; π/2 = thread purely circumferential.
    pub braid_angle_rad: f64,
    /// Pressure channel, 0-based (files and the CLI count from 1).
    pub channel: usize,
}

impl Chamber {
    /// Chamber axis in the section plane, module frame \[m\]: `c_j = r_Cj (cos ψ, 0, −sin ψ)`.
    pub fn centre_m(&self) -> [f64; 3] {
        [
            self.axis_radius_m * self.angle_rad.cos(),
            0.0,
            -self.axis_radius_m * self.angle_rad.sin(),
        ]
    }
}

/// A rigid body fixed to a module's tip (a force sensor, a gripper).
#[derive(Debug, Clone, PartialEq)]
pub struct TipBody {
    /// Mass \[kg\].
    pub mass_kg: f64,
    /// Centre of mass in the module's tip frame \[m\].
    pub offset_m: [f64; 3],
}

/// Number of pressure channels of every module.
pub const CHANNELS: usize = 3;

/// One module of the arm, validated, SI.
#[derive(Debug, Clone)]
pub struct Module {
    /// `l_i` \[m\]: initial (unpressurised, unloaded) length.
    pub length_m: f64,
    /// `r_So` \[m\]: outer radius of the silicone body.
    pub outer_radius_m: f64,
    /// `r_Si` \[m\]: radius of the central passage (0 = solid).
    pub passage_radius_m: f64,
    /// `E` \[Pa\]: Young's modulus (incompressible neo-Hookean, shear modulus E/3).
    pub youngs_modulus_pa: f64,
    /// Mass of the module body and chamber walls \[kg\].
    pub mass_kg: f64,
    /// `φb` \[rad\]: twist of this module's base frame about its own +y axis relative to the
    /// previous module's tip frame (for module 1: relative to the world frame).
    pub twist_rad: f64,
    /// Largest admissible channel pressure \[Pa\] (gauge).
    pub max_pressure_pa: f64,
    /// Smallest admissible channel pressure \[Pa\] (gauge, `≤ max_pressure_pa`; default 0): the
    /// lower bound of the bounded inverse statics.
    pub min_pressure_pa: f64,
    /// The chambers; each belongs to one of the [`CHANNELS`] channels.
    pub chambers: Vec<Chamber>,
    /// Rigid bodies fixed to the tip.
    pub tip_bodies: Vec<TipBody>,
    /// Point tracked on this module (a marker), tip frame \[m\]; `[0, 0, 0]` = the tip itself.
    pub tracked_point_m: [f64; 3],
    /// Default point of application of a measured force on this module, tip frame \[m\] (where
    /// a data set or batch row gives a force without its own point); `[0, 0, 0]` = the tip.
    pub load_point_m: [f64; 3],
    /// Cross-section geometry and the section integral chosen for it (`auto` resolved).
    pub section: Section,
    /// Strain-energy density of the body (validated; default neo-Hookean).
    pub material: crate::material::Material,
}

/// A validated arm: modules from the base (index 0) to the tip.
#[derive(Debug, Clone)]
pub struct Robot {
    /// Name (from the description).
    pub name: String,
    /// Gravity vector in the world frame \[m/s²\]; upright arm `(0, −9.81, 0)`.
    pub gravity_m_s2: [f64; 3],
    /// Model options.
    pub options: ModelOptions,
    /// Modules from the base.
    pub modules: Vec<Module>,
    /// Non-fatal findings of validation (holes protruding from the body, touching, …).
    pub warnings: Vec<String>,
}
