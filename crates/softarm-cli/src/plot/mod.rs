//! `softarm plot shape | section | actuator | validation | workspace`: figures as SVG or PNG (chosen by the
//! extension of `--out`), drawn with plotters over the library's geometry
//! ([`softarm::shape`]) and statics. No system font or library is needed: the DejaVu Sans subset
//! shipped in `assets/fonts/` is compiled in and registered before drawing ([`style`]).
//!
//! One file per figure kind; [`style`] holds the shared styling, the font and the backend
//! selection; [`poses`] solves the poses of a `--pressures` or `--poses` file with the same CSV
//! rules as `softarm forward` / `softarm inverse`.

pub mod actuator;
pub mod cmd;
pub mod poses;
pub mod section;
pub mod shape;
pub mod style;
pub mod validation;
pub mod workspace;

/// Extra help of `softarm plot`.
pub const PLOT_HELP: &str = "\
Output: the extension of --out chooses the format: .svg (vector) or .png (bitmap, --width-px
wide). Every figure has a title, axes with units and a legend.
Poses: --pressures P.csv (forward statics, the columns of `softarm forward`) or --poses X.csv
(inverse statics, the columns of `softarm inverse`); --pose ID picks poses (repeatable), default
all (shape) or the first (section).";
