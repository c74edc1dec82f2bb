//! The validated robot: an arm of modules, each a silicone body with braided fluidic chambers
//! (MODEL.md §1). Everything here is SI (m, kg, Pa, rad). A [`Robot`] is built once from a
//! [`RobotSpec`](crate::description::RobotSpec) — the unit-suffixed file form — by
//! [`Robot::from_spec`](crate::Robot::from_spec), which checks MODEL.md §7; inside the library a
//! `Robot` is trusted and never re-checked. Its fields are private to the crate (read through
//! accessors), so that a validated value cannot be changed into an unchecked one from outside;
//! the validating `with_*` methods give a changed copy.

use crate::error::DescriptionError;
use crate::module_index::ModuleIndex;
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
    pub(crate) angle_rad: f64,
    /// `r_Cj` \[m\]: distance of the chamber axis from the module axis.
    pub(crate) axis_radius_m: f64,
    /// `r_ii` \[m\]: lumen (inner) radius.
    pub(crate) inner_radius_m: f64,
    /// `r_oi` \[m\]: outer radius of the chamber wall (the braid).
    pub(crate) outer_radius_m: f64,
    /// `γ0` \[rad\]: braid angle, in (0, π/2]; π/2 = thread purely circumferential.
    pub(crate) braid_angle_rad: f64,
    /// Pressure channel, 0-based (files and the CLI count from 1).
    pub(crate) channel: usize,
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
    pub(crate) mass_kg: f64,
    /// Centre of mass in the module's tip frame \[m\].
    pub(crate) offset_m: [f64; 3],
}

/// Number of pressure channels of every module.
pub const CHANNELS: usize = 3;

/// One module of the arm, validated, SI.
#[derive(Debug, Clone)]
pub struct Module {
    /// `l_i` \[m\]: initial (unpressurised, unloaded) length.
    pub(crate) length_m: f64,
    /// `r_So` \[m\]: outer radius of the silicone body.
    pub(crate) outer_radius_m: f64,
    /// `r_Si` \[m\]: radius of the central passage (0 = solid).
    pub(crate) passage_radius_m: f64,
    /// `E` \[Pa\]: Young's modulus (incompressible neo-Hookean, shear modulus E/3).
    pub(crate) youngs_modulus_pa: f64,
    /// Mass of the module body and chamber walls \[kg\].
    pub(crate) mass_kg: f64,
    /// `φb` \[rad\]: twist of this module's base frame about its own +y axis relative to the
    /// previous module's tip frame (for module 1: relative to the world frame).
    pub(crate) twist_rad: f64,
    /// Largest admissible channel pressure \[Pa\] (gauge).
    pub(crate) max_pressure_pa: f64,
    /// Smallest admissible channel pressure \[Pa\] (gauge, `≤ max_pressure_pa`; default 0): the
    /// lower bound of the bounded inverse statics.
    pub(crate) min_pressure_pa: f64,
    /// The chambers; each belongs to one of the [`CHANNELS`] channels.
    pub(crate) chambers: Vec<Chamber>,
    /// Rigid bodies fixed to the tip.
    pub(crate) tip_bodies: Vec<TipBody>,
    /// Point tracked on this module (a marker), tip frame \[m\]; `[0, 0, 0]` = the tip itself.
    pub(crate) tracked_point_m: [f64; 3],
    /// Default point of application of a measured force on this module, tip frame \[m\] (where
    /// a data set or batch row gives a force without its own point); `[0, 0, 0]` = the tip.
    pub(crate) load_point_m: [f64; 3],
    /// Cross-section geometry and the section integral chosen for it (`auto` resolved).
    pub(crate) section: Section,
    /// Strain-energy density of the body (validated; default neo-Hookean).
    pub(crate) material: crate::material::Material,
}

/// A validated arm: modules from the base (index 0) to the tip.
#[derive(Debug, Clone)]
pub struct Robot {
    /// Name (from the description).
    pub(crate) name: String,
    /// Gravity vector in the world frame \[m/s²\]; upright arm `(0, −9.81, 0)`.
    pub(crate) gravity_m_s2: [f64; 3],
    /// Model options.
    pub(crate) options: ModelOptions,
    /// Modules from the base.
    pub(crate) modules: Vec<Module>,
    /// Non-fatal findings of validation (holes protruding from the body, touching, …).
    pub(crate) warnings: Vec<String>,
}

impl Chamber {
    /// `ψ_j` \[rad\]: position angle about the module's +y axis (x towards −z).
    pub fn angle_rad(&self) -> f64 {
        self.angle_rad
    }

    /// `r_Cj` \[m\]: distance of the chamber axis from the module axis.
    pub fn axis_radius_m(&self) -> f64 {
        self.axis_radius_m
    }

    /// `r_ii` \[m\]: lumen (inner) radius.
    pub fn inner_radius_m(&self) -> f64 {
        self.inner_radius_m
    }

    /// `r_oi` \[m\]: outer radius of the chamber wall (the braid).
    pub fn outer_radius_m(&self) -> f64 {
        self.outer_radius_m
    }

    /// `γ0` \[rad\]: braid angle, in (0, π/2].
    pub fn braid_angle_rad(&self) -> f64 {
        self.braid_angle_rad
    }

    /// Pressure channel, 0-based (files and the CLI count from 1).
    pub fn channel(&self) -> usize {
        self.channel
    }
}

impl TipBody {
    /// Mass \[kg\].
    pub fn mass_kg(&self) -> f64 {
        self.mass_kg
    }

    /// Centre of mass in the module's tip frame \[m\].
    pub fn offset_m(&self) -> [f64; 3] {
        self.offset_m
    }
}

impl Module {
    /// `l_i` \[m\]: initial (unpressurised, unloaded) length.
    pub fn length_m(&self) -> f64 {
        self.length_m
    }

    /// `r_So` \[m\]: outer radius of the silicone body.
    pub fn outer_radius_m(&self) -> f64 {
        self.outer_radius_m
    }

    /// `r_Si` \[m\]: radius of the central passage (0 = solid).
    pub fn passage_radius_m(&self) -> f64 {
        self.passage_radius_m
    }

    /// `E` \[Pa\]: Young's modulus (incompressible neo-Hookean, shear modulus E/3).
    pub fn youngs_modulus_pa(&self) -> f64 {
        self.youngs_modulus_pa
    }

    /// Mass of the module body and chamber walls \[kg\].
    pub fn mass_kg(&self) -> f64 {
        self.mass_kg
    }

    /// `φb` \[rad\]: twist of this module's base frame about its own +y axis relative to the
    /// previous module's tip frame (for module 1: relative to the world frame).
    pub fn twist_rad(&self) -> f64 {
        self.twist_rad
    }

    /// Largest admissible channel pressure \[Pa\] (gauge).
    pub fn max_pressure_pa(&self) -> f64 {
        self.max_pressure_pa
    }

    /// Smallest admissible channel pressure \[Pa\] (gauge, `≤ max_pressure_pa`).
    pub fn min_pressure_pa(&self) -> f64 {
        self.min_pressure_pa
    }

    /// The chambers; each belongs to one of the [`CHANNELS`] channels.
    pub fn chambers(&self) -> &[Chamber] {
        &self.chambers
    }

    /// Rigid bodies fixed to the tip.
    pub fn tip_bodies(&self) -> &[TipBody] {
        &self.tip_bodies
    }

    /// Point tracked on this module (a marker), tip frame \[m\]; `[0, 0, 0]` = the tip itself.
    pub fn tracked_point_m(&self) -> [f64; 3] {
        self.tracked_point_m
    }

    /// Default point of application of a measured force on this module, tip frame \[m\].
    pub fn load_point_m(&self) -> [f64; 3] {
        self.load_point_m
    }

    /// Cross-section geometry and the section integral chosen for it.
    pub fn section(&self) -> &Section {
        &self.section
    }

    /// Strain-energy density of the body.
    pub fn material(&self) -> crate::material::Material {
        self.material
    }
}

impl Robot {
    /// Name (from the description).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Gravity vector in the world frame \[m/s²\].
    pub fn gravity_m_s2(&self) -> [f64; 3] {
        self.gravity_m_s2
    }

    /// Model options.
    pub fn options(&self) -> ModelOptions {
        self.options
    }

    /// Modules from the base (index 0).
    pub fn modules(&self) -> &[Module] {
        &self.modules
    }

    /// The module `module`, if the robot has it.
    pub fn module(&self, module: ModuleIndex) -> Option<&Module> {
        self.modules.get(module.index())
    }

    /// Non-fatal findings of validation (holes protruding from the body, touching, …).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The same robot under another gravity vector \[m/s²\] (world frame; `[0, 0, 0]` for none),
    /// checked as a description's `gravity_m_s2` is: finite, magnitude at most
    /// [`MAX_GRAVITY_M_S2`](crate::limits::MAX_GRAVITY_M_S2). The masses are unchanged.
    ///
    /// # Errors
    /// [`DescriptionError::Invalid`] naming the value.
    pub fn with_gravity_m_s2(&self, gravity_m_s2: [f64; 3]) -> Result<Robot, DescriptionError> {
        let [x, y, z] = gravity_m_s2;
        let norm = x.hypot(y).hypot(z);
        if !(norm <= crate::limits::MAX_GRAVITY_M_S2) {
            return Err(DescriptionError::Invalid {
                origin: self.name.clone(),
                problems: vec![format!(
                    "gravity_m_s2 = [{x}, {y}, {z}]: must be finite, of magnitude at most {} m/s²",
                    crate::limits::MAX_GRAVITY_M_S2
                )],
            });
        }
        let mut robot = self.clone();
        robot.gravity_m_s2 = gravity_m_s2;
        Ok(robot)
    }

    /// The same robot with another body material in module `module`, checked against the
    /// module's Young's modulus as a description's `[module.material]` is.
    ///
    /// # Errors
    /// [`DescriptionError::Invalid`] naming the module: no such module, or a material outside
    /// its valid range.
    pub fn with_material(
        &self,
        module: ModuleIndex,
        material: crate::material::Material,
    ) -> Result<Robot, DescriptionError> {
        let invalid = |problem: String| DescriptionError::Invalid {
            origin: self.name.clone(),
            problems: vec![format!("{module}: {problem}")],
        };
        let Some(m) = self.module(module) else {
            return Err(invalid(format!(
                "no such module (the robot has {})",
                self.modules.len()
            )));
        };
        material
            .validate(m.youngs_modulus_pa)
            .map_err(|e| invalid(e.to_string()))?;
        let mut robot = self.clone();
        robot.modules[module.index()].material = material;
        Ok(robot)
    }
}
