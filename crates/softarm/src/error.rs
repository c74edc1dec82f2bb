//! Typed errors of the library, one enum per concern.

use crate::module_index::ModuleIndex;

/// A robot description that cannot be read or is not physical (MODEL.md §7).
#[derive(Debug, thiserror::Error)]
pub enum DescriptionError {
    /// The file could not be read.
    #[error("cannot read robot description {path}: {source}")]
    Io {
        /// Path as given.
        path: String,
        /// Underlying I/O error.
        source: std::io::Error,
    },
    /// The TOML is malformed or a key is missing, unknown or of the wrong type.
    #[error("{origin}: {message}")]
    Parse {
        /// File path or built-in name.
        origin: String,
        /// The parser's message (with line and column).
        message: String,
    },
    /// Neither a built-in robot nor an existing file.
    #[error("unknown robot {name:?}: not a built-in robot ({builtins}) and no such file")]
    UnknownRobot {
        /// The name or path given.
        name: String,
        /// Names of the built-in robots.
        builtins: String,
    },
    /// The description parsed but is not physical; every problem is listed.
    #[error("{origin}: invalid robot description ({} problem{}):\n  {}", problems.len(), if problems.len() == 1 { "" } else { "s" }, problems.join("\n  "))]
    Invalid {
        /// File path or built-in name.
        origin: String,
        /// One line per problem, each naming module, chamber, field and value.
        problems: Vec<String>,
    },
}

/// A configuration outside the model's domain (MODEL.md §7, per evaluation).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{quantity} = {value:.6e}: {requirement}", module.map(|m| format!("{m}: ")).unwrap_or_default())]
pub struct DomainError {
    /// The module, when known.
    pub module: Option<ModuleIndex>,
    /// The offending quantity (e.g. `κ·r_So`, `λ2² of chamber 2`).
    pub quantity: String,
    /// Its value.
    pub value: f64,
    /// What the model requires.
    pub requirement: String,
}

impl DomainError {
    /// A domain error without a module attached yet.
    pub fn new(quantity: impl Into<String>, value: f64, requirement: impl Into<String>) -> Self {
        DomainError {
            module: None,
            quantity: quantity.into(),
            value,
            requirement: requirement.into(),
        }
    }

    /// Attach the module if none is attached yet.
    pub fn in_module(mut self, module: ModuleIndex) -> Self {
        self.module.get_or_insert(module);
        self
    }
}
