//! Measured data sets: trials of (tracked-point positions, channel pressures, tip loads), the
//! input of validation and identification.
//!
//! # The tidy CSV format
//! One row per (trial, module), a header row, columns found by header name in any order, cells
//! trimmed, unknown columns ignored:
//!
//! | column | unit | meaning |
//! |---|---|---|
//! | `trial` | text | trial id (any non-empty text; the rows of a trial need not be contiguous) |
//! | `module` | 1, 2, … | module number from the base |
//! | `x_mm, y_mm, z_mm` | mm | world position of the module's tracked point (`Module::tracked_point_m`; the tip when none is set) |
//! | `p1_kpa, p2_kpa, p3_kpa` | kPa | measured gauge pressures of channels 1–3 |
//! | `fx_n, fy_n, fz_n` | N | optional: force on the module, world frame, acting at the load point |
//! | `mx_nmm, my_nmm, mz_nmm` | N·mm | optional: moment on the module's tip, world frame |
//! | `load_point_x_mm, load_point_y_mm, load_point_z_mm` | mm | optional: where the force acts, in the module's **tip frame**; empty or absent = the module's default load point (`load_point_mm` of the robot description, default the tip) |
//! | `split` | `train`/`test` | optional: the trial's role in identification (empty = unspecified) |
//!
//! Load columns may be absent; a row whose six load cells are all empty (or absent) has no load
//! ([`ModuleRecord::load`] = `None`), otherwise an empty load cell means 0. Every row of a trial
//! must give the same `split`. The three load-point cells of a row are all given or all empty.
//!
//! # Checks
//! Reading fails with a [`DataSetError`] naming the file, the line and the column for: a missing
//! required column, an empty trial id, a module number that is not a positive integer, a
//! non-numeric, NaN or infinite number, an unknown split value, a split that differs between the
//! rows of one trial, a duplicated (trial, module), a trial missing a module that other trials
//! have (every trial must give modules 1 … M, M the largest module number of the file), and an
//! empty data set. [`DataSet::check_against`] adds the robot: every trial must give exactly the
//! robot's modules.
//!
//! Inside the library everything is SI (m, Pa, N, N·m); the file units are converted at the
//! boundary, so a write–read round trip reproduces the numbers to a few ulp.

use crate::module_index::ModuleIndex;
use std::collections::HashMap;
use std::io::{Read, Write};
use std::path::Path;

use crate::loads::{Loads, ModuleWrench};
use crate::robot::{Robot, CHANNELS};

/// Columns every data set must have.
pub const REQUIRED_COLUMNS: [&str; 8] = [
    "trial", "module", "x_mm", "y_mm", "z_mm", "p1_kpa", "p2_kpa", "p3_kpa",
];

/// Optional load columns: force \[N\] and moment \[N·mm\] on the module's tip, world frame.
pub const LOAD_COLUMNS: [&str; 6] = ["fx_n", "fy_n", "fz_n", "mx_nmm", "my_nmm", "mz_nmm"];

/// Optional load-point columns: where the force acts, module tip frame \[mm\].
pub const LOAD_POINT_COLUMNS: [&str; 3] = ["load_point_x_mm", "load_point_y_mm", "load_point_z_mm"];

/// Optional split column.
pub const SPLIT_COLUMN: &str = "split";

/// Role of a trial in identification.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    /// Used to fit parameters.
    Train,
    /// Held out: used to report the error of a fit.
    Test,
    /// Not given (an empty `split` cell or no `split` column).
    #[default]
    Unspecified,
}

impl Split {
    /// The file form: `train`, `test` or the empty string.
    pub fn as_str(&self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Test => "test",
            Split::Unspecified => "",
        }
    }

    /// Parses a `split` cell (case-insensitive; empty = [`Split::Unspecified`]).
    pub fn parse(cell: &str) -> Option<Split> {
        let c = cell.trim();
        if c.is_empty() {
            Some(Split::Unspecified)
        } else if c.eq_ignore_ascii_case("train") {
            Some(Split::Train)
        } else if c.eq_ignore_ascii_case("test") {
            Some(Split::Test)
        } else {
            None
        }
    }
}

/// A force (at a point of the module's tip frame) and a moment on a module, world frame.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct TipLoad {
    /// Force, world frame \[N\], acting at [`TipLoad::point_tip_m`].
    pub force_world_n: [f64; 3],
    /// Moment on the tip, world frame \[N·m\] (files: N·mm).
    pub moment_world_nm: [f64; 3],
    /// Where the force acts, module tip frame \[m\] (files: mm); `None` = the module's default
    /// load point ([`Module::load_point_m`](crate::robot::Module::load_point_m)).
    #[serde(default)]
    pub point_tip_m: Option<[f64; 3]>,
}

/// The measurement of one module in one trial (SI).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ModuleRecord {
    /// World position of the module's tracked point \[m\].
    pub position_world_m: [f64; 3],
    /// Measured gauge pressures of channels 1–3 \[Pa\].
    pub pressures_pa: [f64; CHANNELS],
    /// Measured load on the module's tip, if any.
    pub load: Option<TipLoad>,
}

/// One trial: every module's measurement (index 0 = module 1) and the trial's split.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Trial {
    /// Trial id as written in the file.
    pub id: String,
    /// Role in identification.
    pub split: Split,
    /// Per module, from the base.
    pub modules: Vec<ModuleRecord>,
}

impl Trial {
    /// Measured tracked-point positions, one per module \[m\] (the input of inverse statics).
    pub fn positions_world_m(&self) -> Vec<[f64; 3]> {
        self.modules.iter().map(|m| m.position_world_m).collect()
    }

    /// Measured pressures, one triple per module \[Pa\] (the input of forward statics).
    pub fn pressures_pa(&self) -> Vec<[f64; CHANNELS]> {
        self.modules.iter().map(|m| m.pressures_pa).collect()
    }

    /// The trial's loads as statics input on `robot` ([`Loads::at_points`]: each force at its
    /// recorded point, or at the module's default load point; no load = zero).
    pub fn loads(&self, robot: &Robot) -> Loads {
        let per_module: Vec<ModuleWrench> = self
            .modules
            .iter()
            .map(|m| {
                let l = m.load.unwrap_or_default();
                ModuleWrench {
                    force_world_n: l.force_world_n,
                    moment_world_nm: l.moment_world_nm,
                    point_tip_m: l.point_tip_m,
                }
            })
            .collect();
        Loads::at_points(robot, &per_module)
    }

    /// Number of channels of module `module` (0-based) whose measured pressure exceeds
    /// `threshold_pa`.
    pub fn pressurised_channels(&self, module: usize, threshold_pa: f64) -> usize {
        self.modules[module]
            .pressures_pa
            .iter()
            .filter(|p| **p > threshold_pa)
            .count()
    }

    /// Magnitude of the measured force on module `module` (0-based) \[N\]; 0 without a load.
    pub fn force_magnitude_n(&self, module: usize) -> f64 {
        self.modules[module].load.map_or(0.0, |l| {
            let f = l.force_world_n;
            (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt()
        })
    }
}

/// A data set: trials in file order (order of first appearance of each trial id).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DataSet {
    /// The trials.
    pub rows: Vec<Trial>,
}

/// A data set that cannot be read, or does not fit a robot.
#[derive(Debug, thiserror::Error)]
pub enum DataSetError {
    /// The file could not be opened or read.
    #[error("cannot read data set {path}: {source}")]
    Io {
        /// Path as given.
        path: String,
        /// Underlying I/O error.
        source: std::io::Error,
    },
    /// The text is not well-formed CSV (a ragged row, invalid UTF-8, an unreadable header).
    #[error("{origin}: line {line}: malformed CSV: {message}")]
    Csv {
        /// File name.
        origin: String,
        /// Line (from 1).
        line: u64,
        /// The CSV parser's message.
        message: String,
    },
    /// A required column is absent from the header.
    #[error("{origin}: line 1: missing column {column:?} (required: {})", REQUIRED_COLUMNS.join(","))]
    MissingColumn {
        /// File name.
        origin: String,
        /// The missing column.
        column: &'static str,
    },
    /// A cell is not a valid value for its column.
    #[error("{origin}: line {line}, column {column_index} ({column}): {problem}: {}", excerpt(.value))]
    BadCell {
        /// File name.
        origin: String,
        /// Line (from 1).
        line: u64,
        /// Column name.
        column: String,
        /// Column number (from 1).
        column_index: usize,
        /// The cell as written.
        value: String,
        /// What is wrong (`not a number`, `not finite`, `not a module number (1, 2, …)`, …).
        problem: &'static str,
    },
    /// The rows of a trial disagree on the split.
    #[error("{origin}: line {line}, column {column_index} (split): trial {} is {first:?} on line {first_line} but {value:?} here", excerpt(.trial))]
    SplitMismatch {
        /// File name.
        origin: String,
        /// Line (from 1).
        line: u64,
        /// Column number (from 1).
        column_index: usize,
        /// Trial id.
        trial: String,
        /// Split of the trial's first row.
        first: &'static str,
        /// Line of the trial's first row.
        first_line: u64,
        /// Split of this row.
        value: &'static str,
    },
    /// The same (trial, module) twice.
    #[error("{origin}: line {line}, column {column_index} (module): trial {} gives {module} twice (first on line {first_line})", excerpt(.trial))]
    DuplicateModule {
        /// File name.
        origin: String,
        /// Line of the second occurrence.
        line: u64,
        /// Column number of `module` (from 1).
        column_index: usize,
        /// Trial id.
        trial: String,
        /// The module.
        module: ModuleIndex,
        /// Line of the first occurrence.
        first_line: u64,
    },
    /// A trial lacks a module (that other trials, or the robot, have).
    #[error("{origin}: line {line}: trial {} has no row for {module} (every trial must give modules 1..={modules})", excerpt(.trial))]
    MissingModule {
        /// File name.
        origin: String,
        /// First line of the trial.
        line: u64,
        /// Trial id.
        trial: String,
        /// The missing module.
        module: ModuleIndex,
        /// Modules expected.
        modules: usize,
    },
    /// A trial has fewer modules than the robot it is checked against.
    #[error("{origin}: trial {} has no row for {module}, but robot {} has {modules} module{}", excerpt(.trial), excerpt(.robot), if *modules == 1 { "" } else { "s" })]
    ModuleMissingForRobot {
        /// File name.
        origin: String,
        /// Trial id.
        trial: String,
        /// The first missing module.
        module: ModuleIndex,
        /// Robot name.
        robot: String,
        /// Modules of the robot.
        modules: usize,
    },
    /// A module number beyond the robot.
    #[error("{origin}: trial {} gives {module}, but robot {} has {modules} module{}", excerpt(.trial), excerpt(.robot), if *modules == 1 { "" } else { "s" })]
    ModuleBeyondRobot {
        /// File name.
        origin: String,
        /// Trial id.
        trial: String,
        /// The module.
        module: ModuleIndex,
        /// Robot name.
        robot: String,
        /// Modules of the robot.
        modules: usize,
    },
    /// No data row.
    #[error("{origin}: empty data set (no data rows)")]
    Empty {
        /// File name.
        origin: String,
    },
    /// Writing failed.
    #[error("cannot write data set: {0}")]
    Write(String),
}

/// Column indices of a data-set file.
struct Layout {
    required: [usize; 8],
    loads: [Option<usize>; 6],
    load_point: [Option<usize>; 3],
    split: Option<usize>,
}

impl Layout {
    fn new(header: &csv::StringRecord, origin: &str) -> Result<Layout, DataSetError> {
        let find = |name: &str| header.iter().position(|h| h.trim() == name);
        let mut required = [0; 8];
        for (k, name) in REQUIRED_COLUMNS.iter().enumerate() {
            required[k] = find(name).ok_or_else(|| DataSetError::MissingColumn {
                origin: origin.to_string(),
                column: name,
            })?;
        }
        Ok(Layout {
            required,
            loads: LOAD_COLUMNS.map(find),
            load_point: LOAD_POINT_COLUMNS.map(find),
            split: find(SPLIT_COLUMN),
        })
    }
}

/// Parses a finite number; `Err(problem)` otherwise.
pub(crate) fn parse_finite(cell: &str) -> Result<f64, &'static str> {
    match cell.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err("not a finite number"),
        Err(_) if cell.trim().is_empty() => Err("empty cell, a number is required"),
        Err(_) => Err("not a number"),
    }
}

/// A cell quoted for an error message: at most 40 characters, then `…` and the length in bytes
/// (a malformed cell may be megabytes long).
pub(crate) fn excerpt(value: &str) -> String {
    match value.char_indices().nth(40) {
        None => format!("{value:?}"),
        Some((cut, _)) => format!("{:?}… ({} bytes)", &value[..cut], value.len()),
    }
}

/// Line of a record (from 1).
fn line_of(record: &csv::StringRecord) -> u64 {
    record.position().map_or(0, |p| p.line())
}

/// A csv error as a [`DataSetError::Csv`] (or `Io`).
fn csv_error(e: csv::Error, origin: &str) -> DataSetError {
    let line = e.position().map_or(0, |p| p.line());
    if e.is_io_error() {
        if let csv::ErrorKind::Io(source) = e.into_kind() {
            return DataSetError::Io {
                path: origin.to_string(),
                source,
            };
        }
        unreachable!("is_io_error() holds");
    }
    DataSetError::Csv {
        origin: origin.to_string(),
        line,
        message: e.to_string(),
    }
}

/// A trial being assembled: module number → (record, line), split and its line.
struct PartialTrial {
    id: String,
    first_line: u64,
    split: Split,
    modules: HashMap<ModuleIndex, (ModuleRecord, u64)>,
}

impl DataSet {
    /// Number of trials.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// No trial.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Number of modules per trial (0 for an empty data set).
    pub fn module_count(&self) -> usize {
        self.rows.first().map_or(0, |t| t.modules.len())
    }

    /// True when some module record has a load.
    pub fn has_loads(&self) -> bool {
        self.rows
            .iter()
            .any(|t| t.modules.iter().any(|m| m.load.is_some()))
    }

    /// True when some trial has a split.
    pub fn has_split(&self) -> bool {
        self.rows.iter().any(|t| t.split != Split::Unspecified)
    }

    /// Reads a tidy CSV data set (see the module docs). `origin` names the text in messages.
    ///
    /// # Errors
    /// Every problem listed in the module docs, as a [`DataSetError`] with file, line and column.
    pub fn from_csv_reader<R: Read>(reader: R, origin: &str) -> Result<DataSet, DataSetError> {
        let mut rdr = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(reader);
        let header = rdr.headers().map_err(|e| csv_error(e, origin))?.clone();
        let layout = Layout::new(&header, origin)?;
        let bad =
            |record: &csv::StringRecord, col: usize, problem: &'static str| DataSetError::BadCell {
                origin: origin.to_string(),
                line: line_of(record),
                column: header.get(col).unwrap_or("").to_string(),
                column_index: col + 1,
                value: record.get(col).unwrap_or("").to_string(),
                problem,
            };
        let mut order: Vec<PartialTrial> = Vec::new();
        let mut index: HashMap<String, usize> = HashMap::new();
        let mut record = csv::StringRecord::new();
        loop {
            match rdr.read_record(&mut record) {
                Ok(true) => {}
                Ok(false) => break,
                Err(e) => return Err(csv_error(e, origin)),
            }
            let line = line_of(&record);
            let cell = |col: usize| record.get(col).unwrap_or("");
            let [c_trial, c_module, cx, cy, cz, cp1, cp2, cp3] = layout.required;
            let id = cell(c_trial);
            if id.is_empty() {
                return Err(bad(&record, c_trial, "empty trial id"));
            }
            let module = match cell(c_module)
                .parse::<usize>()
                .map(ModuleIndex::from_number)
            {
                Ok(Some(m)) => m,
                _ => return Err(bad(&record, c_module, "not a module number (1, 2, …)")),
            };
            let num = |col: usize| parse_finite(cell(col)).map_err(|p| bad(&record, col, p));
            // A finite number within the accepted magnitude of its quantity (crate::limits).
            let bounded = |col: usize, limit: f64, problem: &'static str| {
                num(col).and_then(|v| {
                    if crate::limits::within(v, limit) {
                        Ok(v)
                    } else {
                        Err(bad(&record, col, problem))
                    }
                })
            };
            let position = |col| {
                bounded(
                    col,
                    crate::limits::MAX_POSITION_M * 1e3,
                    "beyond the accepted magnitude of a position (1e7 mm)",
                )
            };
            let pressure = |col| {
                bounded(
                    col,
                    crate::limits::MAX_PRESSURE_PA / 1e3,
                    "beyond the accepted magnitude of a pressure (1e6 kPa)",
                )
            };
            let position_world_m = [
                position(cx)? / 1e3,
                position(cy)? / 1e3,
                position(cz)? / 1e3,
            ];
            let pressures_pa = [
                pressure(cp1)? * 1e3,
                pressure(cp2)? * 1e3,
                pressure(cp3)? * 1e3,
            ];
            let mut load_values = [0.0; 6];
            let mut any_load = false;
            for (k, col) in layout.loads.iter().enumerate() {
                if let Some(col) = *col {
                    if !cell(col).is_empty() {
                        any_load = true;
                        load_values[k] = if k < 3 {
                            bounded(
                                col,
                                crate::limits::MAX_FORCE_N,
                                "beyond the accepted magnitude of a force (1e9 N)",
                            )?
                        } else {
                            bounded(
                                col,
                                crate::limits::MAX_MOMENT_NM * 1e3,
                                "beyond the accepted magnitude of a moment (1e12 N·mm)",
                            )?
                        };
                    }
                }
            }
            let mut point = [None; 3];
            for (k, col) in layout.load_point.iter().enumerate() {
                if let Some(col) = *col {
                    if !cell(col).is_empty() {
                        point[k] = Some(num(col)? / 1e3);
                    }
                }
            }
            let point_tip_m = match point {
                [Some(x), Some(y), Some(z)] => Some([x, y, z]),
                [None, None, None] => None,
                _ => {
                    let col = layout.load_point
                        [point.iter().position(Option::is_none).unwrap_or(0)]
                    .or(layout.load_point.iter().flatten().next().copied())
                    .unwrap_or(0);
                    return Err(bad(
                        &record,
                        col,
                        "a load point needs all three of load_point_x_mm, load_point_y_mm, load_point_z_mm",
                    ));
                }
            };
            if point_tip_m.is_some() && !any_load {
                let col = layout
                    .load_point
                    .iter()
                    .flatten()
                    .next()
                    .copied()
                    .unwrap_or(0);
                return Err(bad(
                    &record,
                    col,
                    "a load point without a load (give fx_n..mz_nmm)",
                ));
            }
            let load = any_load.then(|| TipLoad {
                force_world_n: [load_values[0], load_values[1], load_values[2]],
                moment_world_nm: [
                    load_values[3] / 1e3,
                    load_values[4] / 1e3,
                    load_values[5] / 1e3,
                ],
                point_tip_m,
            });
            let split = match layout.split {
                Some(col) => Split::parse(cell(col))
                    .ok_or_else(|| bad(&record, col, "unknown split (train, test or empty)"))?,
                None => Split::Unspecified,
            };
            let k = match index.get(id) {
                Some(&k) => k,
                None => {
                    index.insert(id.to_string(), order.len());
                    order.push(PartialTrial {
                        id: id.to_string(),
                        first_line: line,
                        split,
                        modules: HashMap::new(),
                    });
                    order.len() - 1
                }
            };
            let t = &mut order[k];
            if t.split != split {
                return Err(DataSetError::SplitMismatch {
                    origin: origin.to_string(),
                    line,
                    column_index: layout.split.map_or(0, |c| c + 1),
                    trial: t.id.clone(),
                    first: t.split.as_str(),
                    first_line: t.first_line,
                    value: split.as_str(),
                });
            }
            let rec = ModuleRecord {
                position_world_m,
                pressures_pa,
                load,
            };
            if let Some((_, first_line)) = t.modules.get(&module) {
                return Err(DataSetError::DuplicateModule {
                    origin: origin.to_string(),
                    line,
                    column_index: c_module + 1,
                    trial: t.id.clone(),
                    module,
                    first_line: *first_line,
                });
            }
            t.modules.insert(module, (rec, line));
        }
        if order.is_empty() {
            return Err(DataSetError::Empty {
                origin: origin.to_string(),
            });
        }
        let modules = order
            .iter()
            .flat_map(|t| t.modules.keys().map(|m| m.number()))
            .max()
            .unwrap_or(0);
        let mut rows = Vec::with_capacity(order.len());
        for mut t in order {
            // At most as many records as the trial has rows: `modules` comes from a cell and may
            // be huge (the loop stops at the first missing module).
            let mut recs = Vec::with_capacity(modules.min(t.modules.len()));
            for m in (0..modules).map(ModuleIndex::new) {
                match t.modules.remove(&m) {
                    Some((rec, _)) => recs.push(rec),
                    None => {
                        return Err(DataSetError::MissingModule {
                            origin: origin.to_string(),
                            line: t.first_line,
                            trial: t.id,
                            module: m,
                            modules,
                        })
                    }
                }
            }
            rows.push(Trial {
                id: t.id,
                split: t.split,
                modules: recs,
            });
        }
        Ok(DataSet { rows })
    }

    /// [`DataSet::from_csv_reader`] over a string.
    ///
    /// # Errors
    /// As [`DataSet::from_csv_reader`].
    pub fn from_csv_str(text: &str, origin: &str) -> Result<DataSet, DataSetError> {
        DataSet::from_csv_reader(text.as_bytes(), origin)
    }

    /// Reads a data-set file.
    ///
    /// # Errors
    /// [`DataSetError::Io`] when the file cannot be opened; otherwise as
    /// [`DataSet::from_csv_reader`].
    pub fn load(path: impl AsRef<Path>) -> Result<DataSet, DataSetError> {
        let path = path.as_ref();
        let origin = path.display().to_string();
        let file = std::fs::File::open(path).map_err(|source| DataSetError::Io {
            path: origin.clone(),
            source,
        })?;
        DataSet::from_csv_reader(std::io::BufReader::new(file), &origin)
    }

    /// Checks the data set against a robot: every trial gives exactly the robot's modules.
    /// `origin` names the data set in messages.
    ///
    /// # Errors
    /// [`DataSetError::Empty`], [`DataSetError::ModuleBeyondRobot`] or
    /// [`DataSetError::MissingModule`] (line 0: the trial's line is not kept after reading).
    pub fn check_against(&self, robot: &Robot, origin: &str) -> Result<(), DataSetError> {
        if self.rows.is_empty() {
            return Err(DataSetError::Empty {
                origin: origin.to_string(),
            });
        }
        let n = robot.modules.len();
        for t in &self.rows {
            if t.modules.len() > n {
                return Err(DataSetError::ModuleBeyondRobot {
                    origin: origin.to_string(),
                    trial: t.id.clone(),
                    module: ModuleIndex::new(n),
                    robot: robot.name.clone(),
                    modules: n,
                });
            }
            if t.modules.len() < n {
                return Err(DataSetError::ModuleMissingForRobot {
                    origin: origin.to_string(),
                    trial: t.id.clone(),
                    module: ModuleIndex::new(t.modules.len()),
                    robot: robot.name.clone(),
                    modules: n,
                });
            }
        }
        Ok(())
    }

    /// Writes the tidy CSV: the required columns, the load columns when some record has a
    /// load (empty cells for records without), the load-point columns when some load has a
    /// point, the `split` column when some trial has a split.
    /// Numbers in shortest round-trip form.
    ///
    /// # Errors
    /// [`DataSetError::Write`] when the writer fails.
    pub fn write_csv<W: Write>(&self, writer: W) -> Result<(), DataSetError> {
        let loads = self.has_loads();
        let points = self.rows.iter().any(|t| {
            t.modules
                .iter()
                .any(|m| m.load.is_some_and(|l| l.point_tip_m.is_some()))
        });
        let split = self.has_split();
        let mut w = csv::Writer::from_writer(writer);
        let werr = |e: csv::Error| DataSetError::Write(e.to_string());
        let mut header: Vec<&str> = REQUIRED_COLUMNS.to_vec();
        if loads {
            header.extend(LOAD_COLUMNS);
        }
        if points {
            header.extend(LOAD_POINT_COLUMNS);
        }
        if split {
            header.push(SPLIT_COLUMN);
        }
        w.write_record(&header).map_err(werr)?;
        for t in &self.rows {
            for (n, m) in t.modules.iter().enumerate() {
                let mut rec: Vec<String> = vec![t.id.clone(), (n + 1).to_string()];
                rec.extend(m.position_world_m.iter().map(|v| number(v * 1e3)));
                rec.extend(m.pressures_pa.iter().map(|v| number(v / 1e3)));
                if loads {
                    match m.load {
                        Some(l) => {
                            rec.extend(l.force_world_n.iter().map(|v| number(*v)));
                            rec.extend(l.moment_world_nm.iter().map(|v| number(v * 1e3)));
                        }
                        None => rec.extend(std::iter::repeat_n(String::new(), 6)),
                    }
                }
                if points {
                    match m.load.and_then(|l| l.point_tip_m) {
                        Some(p) => rec.extend(p.iter().map(|v| number(v * 1e3))),
                        None => rec.extend(std::iter::repeat_n(String::new(), 3)),
                    }
                }
                if split {
                    rec.push(t.split.as_str().to_string());
                }
                w.write_record(&rec).map_err(werr)?;
            }
        }
        w.flush().map_err(|e| DataSetError::Write(e.to_string()))
    }

    /// The tidy CSV as a string ([`DataSet::write_csv`]).
    pub fn to_csv_string(&self) -> String {
        let mut out = Vec::new();
        // Writing into a Vec cannot fail.
        let _ = self.write_csv(&mut out);
        String::from_utf8_lossy(&out).into_owned()
    }
}

/// Shortest round-trip decimal form: plain for moderate magnitudes, exponent notation otherwise.
pub(crate) fn number(x: f64) -> String {
    let a = x.abs();
    if a == 0.0 || (1e-5..1e16).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str = "\
trial,module,x_mm,y_mm,z_mm,p1_kpa,p2_kpa,p3_kpa,extra
a,1,1,2,3,10,20,30,ignored
b,1,4,5,6,40,50,60,
";

    #[test]
    fn reads_a_minimal_file_and_ignores_unknown_columns() {
        let d = DataSet::from_csv_str(SMALL, "small.csv").unwrap();
        assert_eq!(d.len(), 2);
        assert_eq!(d.module_count(), 1);
        assert_eq!(d.rows[0].id, "a");
        assert_eq!(d.rows[1].modules[0].position_world_m, [0.004, 0.005, 0.006]);
        assert_eq!(d.rows[1].modules[0].pressures_pa, [40e3, 50e3, 60e3]);
        assert_eq!(d.rows[0].split, Split::Unspecified);
        assert!(!d.has_loads());
    }

    #[test]
    fn numbers_are_written_in_shortest_form() {
        assert_eq!(number(0.1 + 0.2), "0.30000000000000004");
        assert_eq!(number(1e-7), "1e-7");
        assert_eq!(number(0.0), "0");
        assert_eq!(number(-12.5), "-12.5");
    }

    #[test]
    fn a_bad_cell_is_quoted_as_a_short_excerpt() {
        let huge = "7".repeat(100_000) + "x";
        let text =
            format!("trial,module,x_mm,y_mm,z_mm,p1_kpa,p2_kpa,p3_kpa\na,1,{huge},2,3,10,20,30\n");
        let e = DataSet::from_csv_str(&text, "d.csv")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            format!(
                "d.csv: line 2, column 3 (x_mm): not a number: \"{}\"… (100001 bytes)",
                "7".repeat(40)
            )
        );
        let e = DataSet::from_csv_str(&text.replace(&huge, "1.5x"), "d.csv").unwrap_err();
        assert!(e.to_string().ends_with("not a number: \"1.5x\""), "{e}");
    }
}
