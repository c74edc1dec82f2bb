#![doc = include_str!("../README.md")]
pub mod body;
pub mod chamber;
pub mod dataset;
pub mod description;
pub mod error;
pub mod identification;
pub mod kinematics;
pub mod limits;
pub mod loads;
pub mod material;
pub mod math;
pub mod module_index;
pub mod robot;
pub mod section;
pub mod shape;
pub mod statics;
pub mod tracker;
pub mod validation;

pub use dataset::{DataSet, DataSetError, ModuleRecord, Split, TipLoad, Trial};
pub use description::{builtin_names, builtin_toml, RobotSpec};
pub use error::{DescriptionError, DomainError};
pub use module_index::ModuleIndex;
pub use robot::{
    BodyEnergyForm, Chamber, ChamberModel, ModelOptions, Module, Robot, SectionMode, TipBody,
};
pub use section::SectionKind;
pub use tracker::{TrackerError, TrackerLog};
pub use validation::{validate, ValidationError, ValidationReport};
