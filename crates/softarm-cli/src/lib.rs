//! The library half of the `softarm` command-line tool: one module per command family, the CSV
//! streaming engine in [`batch`], the viewer's server in [`serve`]. The binary (`src/main.rs`) only
//! parses arguments and dispatches; the modules are a library so that tests and fuzz targets
//! (`fuzz/`) reach the file readers and the API handlers directly.

pub mod actuator;
pub mod batch;
pub mod bounded_cmd;
pub mod energy;
pub mod fmt;
pub mod identify_cmd;
pub mod import_cmd;
pub mod input;
pub mod output;
pub mod plot;
pub mod records;
pub mod robot_cmd;
pub mod serve;
pub mod statics_cmd;
pub mod track_cmd;
pub mod validate_cmd;
pub mod workspace_cmd;
