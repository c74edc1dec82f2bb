//! softarm: statics of pneumatic soft continuum manipulators.
pub mod error;
pub mod math;
pub mod robot;
pub mod section;

pub use error::{DescriptionError, DomainError};
pub use robot::{BodyEnergyForm, Chamber, ChamberModel, ModelOptions, Module, Robot, SectionMode, TipBody};
