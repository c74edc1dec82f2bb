//! The one way the library names a module of the arm.
//!
//! Inside the library modules are indexed from 0 at the base (`robot.modules()[i]`); people,
//! files, the CLI, the JSON API and Python count them from 1. A [`ModuleIndex`] holds the 0-based
//! index and converts only where it is read: [`Display`](std::fmt::Display) prints `module 2`
//! for the index 1, [`number`](ModuleIndex::number) gives the 1-based number and serde writes
//! that number. Errors and results that name a module carry a `ModuleIndex`, so that the two
//! numberings cannot be mixed up by an `n + 1` in the wrong place.

use std::fmt;

/// A module of the arm: 0-based index inside, 1-based number outside.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ModuleIndex(usize);

impl ModuleIndex {
    /// The module at 0-based `index` (0 = the base module).
    pub const fn new(index: usize) -> ModuleIndex {
        ModuleIndex(index)
    }

    /// The module people number `number` (1 = the base module); `None` for 0.
    pub const fn from_number(number: usize) -> Option<ModuleIndex> {
        match number.checked_sub(1) {
            Some(index) => Some(ModuleIndex(index)),
            None => None,
        }
    }

    /// The 0-based index (for `robot.modules()[…]`).
    pub const fn index(self) -> usize {
        self.0
    }

    /// The 1-based number people read.
    pub const fn number(self) -> usize {
        self.0 + 1
    }
}

/// `module N`, N from 1.
impl fmt::Display for ModuleIndex {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "module {}", self.number())
    }
}

/// Written as the 1-based number (files and JSON count modules from 1).
impl serde::Serialize for ModuleIndex {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_u64(self.number() as u64)
    }
}

#[cfg(test)]
mod tests {
    use super::ModuleIndex;

    #[test]
    fn index_and_number_differ_by_one_and_display_the_number() {
        let m = ModuleIndex::new(1);
        assert_eq!((m.index(), m.number()), (1, 2));
        assert_eq!(m.to_string(), "module 2");
        assert_eq!(ModuleIndex::new(0).to_string(), "module 1");
        assert_eq!(ModuleIndex::from_number(2), Some(m));
        assert_eq!(ModuleIndex::from_number(1), Some(ModuleIndex::new(0)));
        assert_eq!(ModuleIndex::from_number(0), None);
        assert_eq!(serde_json::to_string(&m).unwrap(), "2");
    }
}
