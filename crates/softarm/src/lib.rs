#![doc = include_str!("../README.md")]
pub mod body;
pub mod chamber;
pub mod description;
pub mod error;
pub mod kinematics;
pub mod loads;
pub mod math;
pub mod robot;
pub mod section;
pub mod statics;

pub use description::{builtin_names, builtin_toml, RobotSpec};
pub use error::{DescriptionError, DomainError};
pub use robot::{
    BodyEnergyForm, Chamber, ChamberModel, ModelOptions, Module, Robot, SectionMode, TipBody,
};
