//! The CSV streaming engine of `softarm inverse` and `softarm forward`.
//!
//! # Input
//! A CSV file with a header row; columns are found by header name (any order, unknown columns
//! ignored): `pose`, `module`, three value columns chosen by the command, and the optional load
//! columns [`LOAD_COLUMNS`] (force on the module \[N\] and moment \[N·mm\] on its tip, world
//! frame; a missing column or an empty cell in one means 0) and [`LOAD_POINT_COLUMNS`] (where the
//! force acts, in the module's **tip frame** \[mm\]; all three or none per row; none = the robot's
//! default load point, `load_point_mm` of its description, default the tip). Cells are trimmed
//! (ASCII white space); numbers are what `str::parse::<f64>` accepts, to the same value
//! ([`parse_f64`]).
//!
//! * `pose` is any non-empty text; the rows of one pose are contiguous and give every module of
//!   the robot exactly once (`module` = 1 … N from the base, any order within the pose).
//! * Malformed input — a missing column, a non-numeric, NaN or infinite cell, a duplicate
//!   `(pose, module)`, a module the robot does not have, a pose missing a module, a pose id that
//!   reappears after other poses — stops the run with a [`Malformed`] error naming the file, the
//!   line and the column.
//!
//! # Streaming
//! Three stages overlap, each on its own thread, joined by channels of [`CHANNEL_CHUNKS`] chunks
//! of [`CHUNK_POSES`] poses: a reader thread parses the next chunks; a compute thread has rayon
//! solve and render the current chunk in tasks of [`POSES_PER_TASK`] poses (`par_chunks`, order
//! kept), each task keeping its buffers from pose to pose ([`Job::compute_into`], [`Scratch`]);
//! the calling thread writes the rendered chunk before it. Computed chunks go back to the reader,
//! which reuses their poses' buffers, so a pose costs no allocation. Memory is bounded by the
//! chunks in flight and does not grow with the file — except for the set of seen pose ids, kept
//! to detect a pose id that reappears in a later block. Ids that are whole numbers larger than
//! every number before them (`1, 2, 3, …`, also with gaps) are kept as runs of consecutive
//! numbers, 16 bytes per run: nothing grows for consecutively numbered poses (16–32 bytes per pose
//! when every number leaves a gap). Every other id is kept as a 64-bit hash: 8 bytes per pose
//! id, in a hash table that holds them at 44–88 % load (9 bytes per slot), so 10–20 bytes per
//! pose, and twice that for a moment while the table doubles (41 MB peak for 10⁶ such poses
//! against 14 MB for 10⁵). Two different ids with the same hash would be reported as a
//! reappearing pose: the chance is about n²/2⁶⁵ (3·10⁻⁸ for 10⁶ poses).
//!
//! Rows are bounded ([`Limits::BATCH_CSV`]: 64 KiB) as the bytes arrive and cells (1 KiB,
//! [`check_cells`]) as each record is parsed, so a file without line breaks fails at once
//! instead of filling memory; messages quote at most an [`excerpt`] of a bad value.
//!
//! # Output
//! CSV (header `pose,module,…`) or, with `--json`, a JSON array of row objects with the same keys
//! (`pose` as a string, empty cells as `null`), streamed into an [`Output`]: a file is replaced
//! only when the whole input has been read (never on a malformed row). Numbers are shortest round-trip
//! ([`crate::fmt`]). A progress spinner is drawn on stderr only when stderr is a terminal.

use std::collections::{BTreeMap, HashSet};
use std::fs::File;
use std::hash::{BuildHasherDefault, Hash, Hasher};
use std::io::{IsTerminal, Read, Write};
use std::process::ExitCode;
use std::sync::mpsc::sync_channel;

use csv::ByteRecord;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use softarm::loads::{Loads, ModuleWrench};
use softarm::Robot;

use crate::fmt::{push_csv_text, push_f64, push_json_f64, push_json_text, push_u64};
use crate::input::{
    check_cells, excerpt, excerpt_n, malformed, violation_in, BoundedReader, Limits, Malformed,
    MAX_CELL_BYTES,
};
use crate::output::{diag, Output};
use crate::records::Records;

/// Poses read, computed and written at a time.
pub const CHUNK_POSES: usize = 4096;

/// Poses computed and rendered by one rayon task (fewer, larger output buffers).
pub const POSES_PER_TASK: usize = 64;

/// Chunks that may wait between two stages (reader → compute → writer).
pub const CHANNEL_CHUNKS: usize = 2;

/// Optional load columns: force \[N\] and moment \[N·mm\] on the module's tip, world frame.
pub const LOAD_COLUMNS: [&str; 6] = ["fx_n", "fy_n", "fz_n", "mx_nmm", "my_nmm", "mz_nmm"];

/// Optional load-point columns: where the force acts, module tip frame \[mm\].
pub const LOAD_POINT_COLUMNS: [&str; 3] = softarm::dataset::LOAD_POINT_COLUMNS;

/// One input row (one module of one pose), SI loads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModuleRow {
    /// The command's three value columns, as written (mm or kPa).
    pub values: [f64; 3],
    /// Force on the module's tip, world frame \[N\].
    pub force_n: [f64; 3],
    /// Moment on the module's tip, world frame \[N·m\] (converted from N·mm).
    pub moment_nm: [f64; 3],
    /// Where the force acts, module tip frame \[m\] (converted from mm); `None` = the robot's
    /// default load point.
    pub load_point_m: Option<[f64; 3]>,
}

/// One pose: every module's row, from the base.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PoseIn {
    /// The pose id as written.
    pub id: String,
    /// One row per module, index 0 = module 1.
    pub modules: Vec<ModuleRow>,
}

impl PoseIn {
    /// The loads of the pose on `robot` ([`Loads::at_points`]): one (force at its point,
    /// moment) per module.
    pub fn loads(&self, robot: &Robot) -> Loads {
        // The common case of a batch: nothing to convert (and nothing allocated).
        let unloaded = |v: &[f64; 3]| v.iter().all(|c| *c == 0.0);
        if self
            .modules
            .iter()
            .all(|m| unloaded(&m.force_n) && unloaded(&m.moment_nm))
        {
            return Loads::none();
        }
        let per_module: Vec<ModuleWrench> = self
            .modules
            .iter()
            .map(|m| ModuleWrench {
                force_world_n: m.force_n,
                moment_world_nm: m.moment_nm,
                point_tip_m: m.load_point_m,
            })
            .collect();
        Loads::at_points(robot, &per_module)
    }
}

/// One output cell.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// A number (shortest round-trip).
    Num(f64),
    /// A count.
    Int(u64),
    /// `true` / `false`.
    Bool(bool),
    /// Text (quoted as needed).
    Text(String),
    /// Nothing (CSV empty, JSON `null`).
    Empty,
}

/// The result of one pose.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PoseOut {
    /// One row of cells per module (the columns after `pose,module`).
    pub rows: Vec<Vec<Cell>>,
    /// Why the computation failed (the category counted in the summary), if it did.
    pub failure: Option<String>,
    /// A noteworthy but successful outcome (e.g. infeasible pressures), counted apart.
    pub note: Option<&'static str>,
}

/// A batch computation: what it reads, what it writes, how it computes one pose.
pub trait Job: Sync {
    /// The three per-module value columns of the input (after `pose`, `module`).
    fn input_columns(&self) -> [&'static str; 3];
    /// Output columns after `pose,module`.
    fn output_columns(&self) -> &'static [&'static str];
    /// Number of modules of the robot.
    fn module_count(&self) -> usize;
    /// Computes one pose (never fails: a failure is a row with a status).
    fn compute(&self, pose: &PoseIn) -> PoseOut;
    /// [`compute`](Self::compute) into `out`, whose buffers (and those of `scratch`) a job may
    /// reuse from the pose before: the batch keeps both over the poses of a rayon task.
    fn compute_into(&self, pose: &PoseIn, scratch: &mut Scratch, out: &mut PoseOut) {
        let _ = scratch;
        *out = self.compute(pose);
    }
}

/// Buffers a [`Job`] may keep from one pose to the next ([`Job::compute_into`]).
#[derive(Debug, Default)]
pub struct Scratch {
    /// Tracked points or pressures of the pose, SI.
    pub values: Vec<[f64; 3]>,
    /// The inverse statics' chain and solution.
    pub inverse: softarm::statics::InverseWorkspace,
}

/// Sets `rows` to `modules` rows of cells, each filled by `fill(module, row)` from empty, keeping
/// the buffers of the rows already there.
pub fn fill_rows(
    rows: &mut Vec<Vec<Cell>>,
    modules: usize,
    mut fill: impl FnMut(usize, &mut Vec<Cell>),
) {
    rows.truncate(modules);
    rows.resize_with(modules, Vec::new);
    for (n, row) in rows.iter_mut().enumerate() {
        row.clear();
        fill(n, row);
    }
}

/// Counts of a finished run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Summary {
    /// Poses computed.
    pub poses: u64,
    /// Failed poses per reason.
    pub failures: BTreeMap<String, u64>,
    /// Noteworthy poses per note.
    pub notes: BTreeMap<&'static str, u64>,
}

impl Summary {
    /// Number of failed poses.
    pub fn failed(&self) -> u64 {
        self.failures.values().sum()
    }

    /// Prints the counts on stderr (last line: `N of M poses failed…`); status 1 when any failed.
    pub fn report(&self) -> ExitCode {
        for (note, count) in &self.notes {
            diag!("{count} of {} poses {note} (not a failure)", self.poses);
        }
        let failed = self.failed();
        if failed == 0 {
            diag!("0 of {} poses failed", self.poses);
            ExitCode::SUCCESS
        } else {
            let reasons: Vec<String> = self
                .failures
                .iter()
                .map(|(reason, n)| format!("{n} {reason}"))
                .collect();
            diag!(
                "{failed} of {} poses failed: {}",
                self.poses,
                reasons.join(", ")
            );
            ExitCode::FAILURE
        }
    }
}

/// Passes a u64 (already a hash) through unchanged.
#[derive(Default)]
struct PassThrough(u64);

impl Hasher for PassThrough {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = self.0.rotate_left(8) ^ u64::from(b);
        }
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = v;
    }
}

type PoseIdSet = HashSet<u64, BuildHasherDefault<PassThrough>>;

fn id_hash(id: &[u8]) -> u64 {
    let mut h = std::hash::DefaultHasher::new();
    id.hash(&mut h);
    h.finish()
}

/// `id` as a whole number when it is one written canonically (ASCII digits without a leading
/// zero, below 2⁶⁴): then no other id text names the same number.
fn canonical_u64(id: &str) -> Option<u64> {
    let b = id.as_bytes();
    if b.is_empty() || b.len() > 20 || (b[0] == b'0' && b.len() > 1) {
        return None;
    }
    let mut v: u64 = 0;
    for &d in b {
        if !d.is_ascii_digit() {
            return None;
        }
        v = v.checked_mul(10)?.checked_add(u64::from(d - b'0'))?;
    }
    Some(v)
}

/// The pose ids seen so far (see the [module docs](self)): whole numbers above every number
/// seen before as sorted runs of consecutive numbers, everything else as 64-bit hashes.
#[derive(Default)]
struct SeenIds {
    /// Disjoint runs `[first, last]` of canonical whole-number ids, in increasing order.
    runs: Vec<(u64, u64)>,
    /// Hashes of every other id ([`id_hash`] of its text).
    hashes: PoseIdSet,
}

impl SeenIds {
    /// Records `id`; false when it had been seen.
    fn insert(&mut self, id: &str) -> bool {
        if let Some(v) = canonical_u64(id) {
            let i = self.runs.partition_point(|r| r.0 <= v);
            if i > 0 && v <= self.runs[i - 1].1 {
                return false;
            }
            if i == self.runs.len() {
                // Above every number seen: no hash can hold it (only numbers below the
                // largest go to the hashes).
                match self.runs.last_mut() {
                    Some(last) if last.1 + 1 == v => last.1 = v,
                    _ => self.runs.push((v, v)),
                }
                return true;
            }
        }
        self.hashes.insert(id_hash(id.as_bytes()))
    }
}

/// Column indices of an input file.
struct Layout {
    pose: usize,
    module: usize,
    values: [(usize, &'static str); 3],
    loads: [Option<usize>; 6],
    load_point: [Option<usize>; 3],
}

fn layout(
    file: &str,
    headers: &ByteRecord,
    value_cols: [&'static str; 3],
) -> Result<Layout, Malformed> {
    let names: Vec<String> = headers
        .iter()
        .map(|h| String::from_utf8_lossy(h).into_owned())
        .collect();
    let find = |col: &str| -> Result<Option<usize>, Malformed> {
        let hits: Vec<usize> = (0..names.len()).filter(|&i| names[i] == col).collect();
        match hits[..] {
            [] => Ok(None),
            [i] => Ok(Some(i)),
            _ => Err(malformed!(
                "{file}: line 1: column {col} appears {} times in the header",
                hits.len()
            )),
        }
    };
    let mut required = vec!["pose", "module"];
    required.extend(value_cols);
    let mut found = Vec::new();
    let mut missing = Vec::new();
    for col in &required {
        match find(col)? {
            Some(i) => found.push(i),
            None => missing.push(*col),
        }
    }
    if !missing.is_empty() {
        return Err(malformed!(
            "{file}: line 1: missing column{} {} (required: {}; optional: {}; found: {})",
            if missing.len() == 1 { "" } else { "s" },
            missing.join(", "),
            required.join(","),
            LOAD_COLUMNS
                .iter()
                .chain(&LOAD_POINT_COLUMNS)
                .copied()
                .collect::<Vec<_>>()
                .join(","),
            if names.is_empty() {
                "no header".to_string()
            } else {
                excerpt_n(&names.join(","), 200)
            }
        ));
    }
    let mut loads = [None; 6];
    for (k, col) in LOAD_COLUMNS.iter().enumerate() {
        loads[k] = find(col)?;
    }
    let mut load_point = [None; 3];
    for (k, col) in LOAD_POINT_COLUMNS.iter().enumerate() {
        load_point[k] = find(col)?;
    }
    Ok(Layout {
        pose: found[0],
        module: found[1],
        values: [
            (found[2], value_cols[0]),
            (found[3], value_cols[1]),
            (found[4], value_cols[2]),
        ],
        loads,
        load_point,
    })
}

/// A pose whose rows are being read (the rows themselves are in [`PoseReader::slots`]).
struct Building {
    /// The pose with its id (its modules are filled by [`PoseReader::finish`]).
    pose: PoseIn,
    last_line: u64,
}

/// Reads poses from a CSV, checking every rule of the [module docs](self).
struct PoseReader<R: Read> {
    records: Records<R>,
    file: String,
    layout: Layout,
    modules: usize,
    seen: SeenIds,
    headers: ByteRecord,
    pending: Option<Building>,
    /// The rows of the pending pose so far, by module: one buffer for the whole file.
    slots: Vec<Option<ModuleRow>>,
    /// Poses of computed chunks, handed back ([`PoseReader::recycle`]) so that their id and row
    /// buffers are reused instead of allocated for every pose.
    spare: Vec<PoseIn>,
    /// Emptied chunk buffers handed back.
    empty_chunks: Vec<Vec<PoseIn>>,
}

impl<R: Read> PoseReader<R> {
    fn open(
        src: R,
        file: &str,
        value_cols: [&'static str; 3],
        modules: usize,
    ) -> Result<Self, Malformed> {
        // Cells are trimmed where they are read ([`PoseReader::cell`]), not copied into a
        // trimmed record as the csv crate's `Trim::All` does.
        let mut records = Records::new(src);
        records.next_record().map_err(|e| read_error(file, &e))?;
        let headers: ByteRecord = records.iter().map(<[u8]>::trim_ascii).collect();
        check_cells(file, 1, &headers, &ByteRecord::new())?;
        let layout = layout(file, &headers, value_cols)?;
        Ok(PoseReader {
            records,
            file: file.to_string(),
            layout,
            modules,
            seen: SeenIds::default(),
            headers,
            pending: None,
            slots: vec![None; modules],
            spare: Vec::new(),
            empty_chunks: Vec::new(),
        })
    }

    fn cell_error(&self, line: u64, col: &str, msg: impl std::fmt::Display) -> Malformed {
        malformed!("{}: line {line}, column {col}: {msg}", self.file)
    }

    /// Cell `idx` of the current record without its leading and trailing ASCII white space
    /// (empty when the record is shorter).
    fn cell(&self, idx: usize) -> &[u8] {
        self.records.get(idx).unwrap_or_default().trim_ascii()
    }

    fn text(&self, line: u64, idx: usize, col: &str) -> Result<&str, Malformed> {
        std::str::from_utf8(self.cell(idx))
            .map_err(|_| self.cell_error(line, col, "not valid UTF-8"))
    }

    fn number(&self, line: u64, idx: usize, col: &str, optional: bool) -> Result<f64, Malformed> {
        let bytes = self.cell(idx);
        if bytes.is_empty() {
            return if optional {
                Ok(0.0)
            } else {
                Err(self.cell_error(line, col, "empty cell (a number is required)"))
            };
        }
        match parse_f64(bytes) {
            Some(v) if v.is_finite() => Ok(v),
            // Only ASCII parses: the text of a parsed cell is valid UTF-8.
            Some(_) => {
                let s = self.text(line, idx, col)?;
                Err(self.cell_error(line, col, format!("{} is not a finite number", excerpt(s))))
            }
            None => {
                let s = self.text(line, idx, col)?;
                Err(self.cell_error(line, col, format!("{} is not a number", excerpt(s))))
            }
        }
    }

    /// [`check_cells`] on the trimmed cells of the current record.
    fn check_record_cells(&self, line: u64) -> Result<(), Malformed> {
        if self.records.iter().all(|c| c.len() <= MAX_CELL_BYTES) {
            return Ok(());
        }
        let trimmed: ByteRecord = self.records.iter().map(<[u8]>::trim_ascii).collect();
        check_cells(&self.file, line, &trimmed, &self.headers)
    }

    /// The row's load point \[m\]: all three cells or none.
    fn load_point(&self, line: u64) -> Result<Option<[f64; 3]>, Malformed> {
        let mut given = [None; 3];
        for (k, idx) in self.layout.load_point.iter().enumerate() {
            if let Some(idx) = *idx {
                if !self.text(line, idx, LOAD_POINT_COLUMNS[k])?.is_empty() {
                    given[k] = Some(self.number(line, idx, LOAD_POINT_COLUMNS[k], false)? / 1e3);
                }
            }
        }
        match given {
            [Some(x), Some(y), Some(z)] => Ok(Some([x, y, z])),
            [None, None, None] => Ok(None),
            _ => {
                let k = given.iter().position(Option::is_none).unwrap_or(0);
                Err(self.cell_error(
                    line,
                    LOAD_POINT_COLUMNS[k],
                    "a load point needs all three of load_point_x_mm, load_point_y_mm, load_point_z_mm",
                ))
            }
        }
    }

    /// Takes back the poses of a chunk that has been computed, for their buffers.
    fn recycle(&mut self, mut chunk: Vec<PoseIn>) {
        self.spare.append(&mut chunk);
        self.empty_chunks.push(chunk);
    }

    /// The pose `b` from its rows in [`PoseReader::slots`], which are emptied for the next.
    fn finish(&mut self, b: Building) -> Result<PoseIn, Malformed> {
        if self.slots.iter().any(Option::is_none) {
            let given: Vec<String> = (0..self.modules)
                .filter(|&m| self.slots[m].is_some())
                .map(|m| (m + 1).to_string())
                .collect();
            let missing: Vec<String> = (0..self.modules)
                .filter(|&m| self.slots[m].is_none())
                .map(|m| (m + 1).to_string())
                .collect();
            return Err(self.cell_error(
                b.last_line,
                "module",
                format!(
                    "pose {} gives module(s) {} but not {} (every pose needs one row for each module 1 to {}, in contiguous rows)",
                    excerpt(&b.pose.id),
                    given.join(", "),
                    missing.join(", "),
                    self.modules
                ),
            ));
        }
        let mut pose = b.pose;
        pose.modules.clear();
        pose.modules
            .extend(self.slots.iter_mut().filter_map(Option::take));
        Ok(pose)
    }

    /// The next chunk of at most `max` poses; `None` at the end of the file.
    fn next_chunk(&mut self, max: usize) -> Result<Option<Vec<PoseIn>>, Malformed> {
        let mut chunk = self
            .empty_chunks
            .pop()
            .unwrap_or_else(|| Vec::with_capacity(max));
        loop {
            let more = self
                .records
                .next_record()
                .map_err(|e| read_error(&self.file, &e))?;
            if !more {
                if let Some(b) = self.pending.take() {
                    chunk.push(self.finish(b)?);
                }
                return Ok((!chunk.is_empty()).then_some(chunk));
            }
            let line = self.records.line();
            if self.records.len() != self.headers.len() {
                return Err(malformed!(
                    "{}: line {line}: {} field(s), but the header has {}",
                    self.file,
                    self.records.len(),
                    self.headers.len()
                ));
            }
            self.check_record_cells(line)?;
            // The id is read from the record's own field, so that a spare pose can be taken
            // while it is borrowed.
            let id_cell = self
                .records
                .get(self.layout.pose)
                .unwrap_or_default()
                .trim_ascii();
            let Ok(id) = std::str::from_utf8(id_cell) else {
                return Err(self.cell_error(line, "pose", "not valid UTF-8"));
            };
            if id.is_empty() {
                return Err(self.cell_error(line, "pose", "empty pose id"));
            }
            if self.pending.as_ref().is_none_or(|b| b.pose.id != id) {
                let mut pose = self.spare.pop().unwrap_or_default();
                pose.id.clear();
                pose.id.push_str(id);
                let id = &pose.id;
                if !self.seen.insert(id) {
                    return Err(self.cell_error(
                        line,
                        "pose",
                        format!(
                            "pose {} appears again after other poses (the rows of a pose must be contiguous)",
                            excerpt(id)
                        ),
                    ));
                }
                if let Some(done) = self.pending.take() {
                    chunk.push(self.finish(done)?);
                }
                self.pending = Some(Building {
                    pose,
                    last_line: line,
                });
            }
            let module = self.module(line)?;
            let mut row = ModuleRow {
                values: [0.0; 3],
                force_n: [0.0; 3],
                moment_nm: [0.0; 3],
                load_point_m: None,
            };
            for (k, (idx, col)) in self.layout.values.iter().enumerate() {
                row.values[k] = self.number(line, *idx, col, false)?;
            }
            for (k, idx) in self.layout.loads.iter().enumerate() {
                if let Some(idx) = idx {
                    let v = self.number(line, *idx, LOAD_COLUMNS[k], true)?;
                    if k < 3 {
                        row.force_n[k] = v;
                    } else {
                        row.moment_nm[k - 3] = v / 1e3;
                    }
                }
            }
            row.load_point_m = self.load_point(line)?;
            if self.slots[module].is_some() {
                let id = self.pending.as_ref().map_or("", |b| &b.pose.id);
                return Err(self.cell_error(
                    line,
                    "module",
                    format!(
                        "duplicate row for pose {}, module {}",
                        excerpt(id),
                        module + 1
                    ),
                ));
            }
            self.slots[module] = Some(row);
            if let Some(b) = self.pending.as_mut() {
                b.last_line = line;
            }
            if chunk.len() >= max {
                return Ok(Some(chunk));
            }
        }
    }

    /// The 0-based module index of the current record.
    fn module(&self, line: u64) -> Result<usize, Malformed> {
        let s = self.text(line, self.layout.module, "module")?;
        let n = self.modules;
        match s.parse::<usize>() {
            Ok(m) if (1..=n).contains(&m) => Ok(m - 1),
            Ok(m) => Err(self.cell_error(
                line,
                "module",
                format!("module {m}: the robot has {n} module(s), numbered 1 to {n} from the base"),
            )),
            Err(_) => Err(self.cell_error(
                line,
                "module",
                format!(
                    "{} is not a module number (a whole number from 1 to {n})",
                    excerpt(s)
                ),
            )),
        }
    }
}

/// A number cell as `f64`, nearest to the decimal value, or `None` when `bytes` is not a number:
/// the same numbers `str::parse::<f64>` accepts (optional sign, digits with an optional point and
/// exponent, `inf`, `infinity`, `nan` in any case) and the same value, bit for bit, parsed by
/// fast-float2 (Eisel–Lemire with an exact fallback): about 230 instructions for a 17-digit
/// number such as softarm itself writes, against 280 for `str::parse` on a `&str` checked as
/// UTF-8 first.
pub fn parse_f64(bytes: &[u8]) -> Option<f64> {
    fast_float2::parse::<f64, _>(bytes).ok()
}

fn read_error(file: &str, e: &std::io::Error) -> Malformed {
    match violation_in(e) {
        Some(v) => v.clone(),
        None => malformed!("cannot read {file}: {e}"),
    }
}

/// Appends one pose's rows as CSV lines or JSON objects (JSON: `,\n` between rows, none before
/// the first).
fn render(s: &mut Vec<u8>, pose: &PoseIn, out: &PoseOut, columns: &[&str], json: bool) {
    for (m, cells) in out.rows.iter().enumerate() {
        if json {
            if m > 0 {
                s.extend_from_slice(b",\n");
            }
            s.extend_from_slice(b"{\"pose\": ");
            push_json_text(s, &pose.id);
            s.extend_from_slice(b", \"module\": ");
            push_u64(s, m as u64 + 1);
            for (col, cell) in columns.iter().zip(cells) {
                s.extend_from_slice(b", \"");
                s.extend_from_slice(col.as_bytes());
                s.extend_from_slice(b"\": ");
                match cell {
                    Cell::Num(x) => push_json_f64(s, *x),
                    Cell::Int(i) => push_u64(s, *i),
                    Cell::Bool(b) => s.extend_from_slice(if *b { b"true" } else { b"false" }),
                    Cell::Text(t) => push_json_text(s, t),
                    Cell::Empty => s.extend_from_slice(b"null"),
                }
            }
            s.push(b'}');
        } else {
            push_csv_text(s, &pose.id);
            s.push(b',');
            push_u64(s, m as u64 + 1);
            for cell in cells {
                s.push(b',');
                match cell {
                    Cell::Num(x) => push_f64(s, *x),
                    Cell::Int(i) => push_u64(s, *i),
                    Cell::Bool(b) => s.extend_from_slice(if *b { b"true" } else { b"false" }),
                    Cell::Text(t) => push_csv_text(s, t),
                    Cell::Empty => {}
                }
            }
            s.push(b'\n');
        }
    }
}

/// Rendered output and counts of a slice of poses.
#[derive(Default)]
struct Piece {
    text: Vec<u8>,
    poses: u64,
    failures: BTreeMap<String, u64>,
    notes: BTreeMap<&'static str, u64>,
}

/// Computes and renders a few consecutive poses (one rayon task).
fn compute_piece<J: Job>(job: &J, poses: &[PoseIn], json: bool) -> Piece {
    let mut piece = Piece {
        text: Vec::with_capacity(poses.len() * job.module_count() * 200),
        ..Piece::default()
    };
    let mut scratch = Scratch::default();
    let mut o = PoseOut::default();
    for pose in poses {
        compute_guarded(job, pose, &mut scratch, &mut o);
        if json && piece.poses > 0 {
            piece.text.extend_from_slice(b",\n");
        }
        render(&mut piece.text, pose, &o, job.output_columns(), json);
        piece.poses += 1;
        if let Some(f) = o.failure.take() {
            *piece.failures.entry(f).or_default() += 1;
        }
        if let Some(n) = o.note {
            *piece.notes.entry(n).or_default() += 1;
        }
    }
    piece
}

/// Computes one pose, turning a panic of the library into a failed row instead of an abort.
fn compute_guarded<J: Job>(job: &J, pose: &PoseIn, scratch: &mut Scratch, out: &mut PoseOut) {
    let computed = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        job.compute_into(pose, scratch, out);
    }));
    if computed.is_err() {
        // Whatever the panic left in the buffers is not kept.
        *scratch = Scratch::default();
        let n = job.output_columns().len();
        let mut row = vec![Cell::Empty; n];
        row[n - 1] = Cell::Text("internal error: the library panicked on this pose".into());
        *out = PoseOut {
            rows: vec![row; job.module_count()],
            failure: Some("internal errors".into()),
            note: None,
        };
    }
}

fn progress_bar() -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new_spinner();
    if let Ok(style) =
        ProgressStyle::with_template("{spinner} {human_pos} poses  {per_sec}  {elapsed}")
    {
        pb.set_style(style);
    }
    pb.enable_steady_tick(std::time::Duration::from_millis(120));
    pb
}

/// The CSV `input` (a path, or `-` for stdin) as a [`BoundedReader`], and its name for messages.
fn open_input(input: &str) -> Result<(BoundedReader<Box<dyn Read + Send>>, String), Malformed> {
    let src: Box<dyn Read + Send> = if input == "-" {
        Box::new(std::io::stdin())
    } else {
        Box::new(File::open(input).map_err(|e| malformed!("cannot read {input}: {e}"))?)
    };
    let name = if input == "-" { "<stdin>" } else { input };
    Ok((
        BoundedReader::new(src, name, Limits::BATCH_CSV),
        name.to_string(),
    ))
}

/// Runs `job` over the CSV `input` (a path, or `-` for stdin), writing to `out`, which is
/// committed when every row has been read and written.
///
/// # Errors
/// [`Malformed`] for bad input: `out` is then not committed (a file keeps its previous
/// content; on standard output the rows of the chunks before the error have been written, and
/// a JSON array is left unclosed, so that it does not parse); I/O errors while writing.
pub fn run<J: Job>(job: &J, input: &str, mut out: Output, json: bool) -> anyhow::Result<Summary> {
    let (src, name) = open_input(input)?;
    let mut reader = PoseReader::open(src, &name, job.input_columns(), job.module_count())?;

    let w = &mut out;
    if json {
        w.write_all(b"[\n")?;
    } else {
        w.write_all(format!("pose,module,{}\n", job.output_columns().join(",")).as_bytes())?;
    }

    let pb = progress_bar();
    let mut summary = Summary::default();
    let mut input_error = None;
    // Three stages overlap: the reader thread parses the next chunks, a compute thread has the
    // current chunk solved and rendered by rayon, and this thread writes the chunk before it (the
    // output is written here: standard output's lock stays on the thread that took it). Each
    // channel holds at most CHANNEL_CHUNKS chunks, so memory is bounded by a fixed number of
    // chunks in flight, and chunks arrive in the order they were read.
    std::thread::scope(|s| -> anyhow::Result<()> {
        let (tx, rx) = sync_channel::<Result<Vec<PoseIn>, Malformed>>(CHANNEL_CHUNKS);
        // Computed chunks go back to the reader for their buffers (dropped when it has enough).
        let (used_tx, used_rx) = sync_channel::<Vec<PoseIn>>(CHANNEL_CHUNKS);
        s.spawn(move || loop {
            while let Ok(used) = used_rx.try_recv() {
                reader.recycle(used);
            }
            let msg = match reader.next_chunk(CHUNK_POSES) {
                Ok(Some(chunk)) => Ok(chunk),
                Ok(None) => return,
                Err(e) => Err(e),
            };
            let stop = msg.is_err();
            if tx.send(msg).is_err() || stop {
                return;
            }
        });
        let (done_tx, done_rx) = sync_channel::<Result<Vec<Piece>, Malformed>>(CHANNEL_CHUNKS);
        s.spawn(move || {
            for msg in rx {
                let out = msg.map(|chunk| {
                    let pieces = chunk
                        .par_chunks(POSES_PER_TASK)
                        .map(|poses| compute_piece(job, poses, json))
                        .collect();
                    let _ = used_tx.try_send(chunk);
                    pieces
                });
                let stop = out.is_err();
                // A closed channel: the writer stopped on an error of its own.
                if done_tx.send(out).is_err() || stop {
                    return;
                }
            }
        });
        for msg in done_rx {
            let pieces = match msg {
                Ok(pieces) => pieces,
                Err(e) => {
                    input_error = Some(e);
                    break;
                }
            };
            let mut poses = 0;
            for piece in pieces {
                if json && summary.poses > 0 {
                    w.write_all(b",\n")?;
                }
                w.write_all(&piece.text)?;
                summary.poses += piece.poses;
                poses += piece.poses;
                for (f, n) in piece.failures {
                    *summary.failures.entry(f).or_default() += n;
                }
                for (note, n) in piece.notes {
                    *summary.notes.entry(note).or_default() += n;
                }
            }
            pb.inc(poses);
        }
        Ok(())
    })?;
    pb.finish_and_clear();
    if let Some(e) = input_error {
        // Not committed: a file target keeps its previous content.
        return Err(e.into());
    }
    if json {
        w.write_all(if summary.poses > 0 { b"\n]\n" } else { b"]\n" })?;
    }
    out.commit()?;
    Ok(summary)
}

/// Reads every pose of the CSV `input` (a path, or `-` for stdin) into memory, with the rules of
/// the [module docs](self): for commands that need all poses at once (`softarm plot`).
///
/// # Errors
/// [`Malformed`] for unreadable or malformed input.
pub fn read_poses(
    input: &str,
    value_cols: [&'static str; 3],
    modules: usize,
) -> Result<Vec<PoseIn>, Malformed> {
    let (src, name) = open_input(input)?;
    let mut reader = PoseReader::open(src, &name, value_cols, modules)?;
    let mut all = Vec::new();
    while let Some(chunk) = reader.next_chunk(CHUNK_POSES)? {
        all.extend(chunk);
    }
    Ok(all)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_all(text: &str, modules: usize) -> Result<Vec<PoseIn>, Malformed> {
        let mut r = PoseReader::open(text.as_bytes(), "t.csv", ["x_mm", "y_mm", "z_mm"], modules)?;
        let mut all = Vec::new();
        while let Some(c) = r.next_chunk(2)? {
            all.extend(c);
        }
        Ok(all)
    }

    #[test]
    fn poses_are_grouped_and_chunked() {
        let text = "junk,module,z_mm,y_mm,x_mm,pose,mz_nmm\n\
                    a,2,3,2,1,p1,1000\n\
                    a,1,3,2,1,p1,\n\
                    a,1,6,5,4,p2,0\n\
                    a,2,6,5,4,p2,0\n\
                    a,1,1,1,1,p3,0\n\
                    a,2,1,1,1,p3,0\n";
        let poses = read_all(text, 2).unwrap();
        assert_eq!(poses.len(), 3);
        assert_eq!(poses[0].id, "p1");
        assert_eq!(poses[0].modules[1].values, [1.0, 2.0, 3.0]);
        assert_eq!(poses[0].modules[1].moment_nm, [0.0, 0.0, 1.0]);
        assert_eq!(poses[0].modules[0].moment_nm, [0.0; 3]);
        assert_eq!(poses[1].modules[0].values, [4.0, 5.0, 6.0]);
    }

    #[test]
    fn malformed_rows_name_line_and_column() {
        let head = "pose,module,x_mm,y_mm,z_mm\n";
        for (body, want) in [
            (
                "1,1,0,20,0\n1,1,0,20,0\n",
                "line 3, column module: duplicate",
            ),
            (
                "1,1,0,20,0\n1,3,0,20,0\n",
                "line 3, column module: module 3",
            ),
            (
                "1,1,0,20,0\n2,1,0,20,0\n2,2,0,1,0\n",
                "line 2, column module: pose \"1\" gives",
            ),
            ("1,1,0,x,0\n", "line 2, column y_mm: \"x\" is not a number"),
            (
                "1,1,0,NaN,0\n",
                "line 2, column y_mm: \"NaN\" is not a finite",
            ),
            ("1,1,0,,0\n", "line 2, column y_mm: empty cell"),
            ("1,1.5,0,1,0\n", "line 2, column module"),
            ("1,1,0,1\n", "line 2: 4 field(s), but the header has 5"),
            (
                "1,1,0,1,0\n1,2,0,1,0\n2,1,0,1,0\n2,2,0,1,0\n1,1,0,1,0\n1,2,0,1,0\n",
                "line 6, column pose: pose \"1\" appears again",
            ),
        ] {
            let e = read_all(&format!("{head}{body}"), 2).unwrap_err();
            assert!(e.0.contains(want), "{body:?}: {e}");
            assert!(e.0.starts_with("t.csv: line "), "{e}");
        }
        let e = read_all("pose,module,x_mm,z_mm\n", 1).unwrap_err();
        assert!(e.0.contains("missing column y_mm"), "{e}");
        let e = read_all("", 1).unwrap_err();
        assert!(e.0.contains("missing columns pose, module"), "{e}");
        let e = read_all("pose,module,x_mm,y_mm,z_mm,x_mm\n", 1).unwrap_err();
        assert!(e.0.contains("x_mm appears 2 times"), "{e}");
    }

    #[test]
    fn cells_are_trimmed_before_they_are_read_and_measured() {
        let pad = " \t".repeat(600);
        let text = format!(
            " pose , module ,x_mm,\ty_mm\t,z_mm\n{pad}p{pad},{pad}1{pad}, 1.5 ,\t-2e-3\t,{pad}7{pad}\n"
        );
        let poses = read_all(&text, 1).unwrap();
        assert_eq!(poses.len(), 1);
        assert_eq!(poses[0].id, "p");
        assert_eq!(poses[0].modules[0].values, [1.5, -2e-3, 7.0]);
        // Over the cell limit after trimming: refused, naming the line and the column.
        let long = "1".repeat(MAX_CELL_BYTES + 1);
        let e = read_all(&format!("pose,module,x_mm,y_mm,z_mm\np,1,0,{long},0\n"), 1).unwrap_err();
        assert!(
            e.0.contains("line 2, column y_mm: a cell longer than"),
            "{e}"
        );
        let e = read_all("pose,module,x_mm,y_mm,z_mm\np,1,0,\u{e9},0\n", 1).unwrap_err();
        assert!(e.0.contains("\"\u{e9}\" is not a number"), "{e}");
    }

    /// A parse result as: refused (`None`), not finite (`Some(None)`), or the bits of the `f64`.
    fn class(parsed: Option<f64>) -> Option<Option<u64>> {
        parsed.map(|v| v.is_finite().then(|| v.to_bits()))
    }

    #[test]
    fn parse_f64_accepts_what_str_parse_accepts() {
        for s in [
            "0", "-0", "+1", "1.", ".5", "-.5e-3", "1e5", "1E+5", "1e", "1e+", "e5", ".", "-", "+",
            "", "inf", "-Infinity", "+INF", "nan", "NaN", "-nan", "infinit", "1_000", "0x10", "1,5",
            "1e400", "-1e400", "1e-400", "2.2250738585072011e-308", "4.9406564584124654e-324",
            "179769313486231570000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000.0",
            "0.30000000000000004", "00012.5000", "1 2", "١",
        ] {
            assert_eq!(class(parse_f64(s.as_bytes())), class(s.parse().ok()), "{s:?}");
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(2000))]

        #[test]
        fn parse_f64_agrees_with_str_parse_on_number_like_text(
            s in "[+-]?[0-9]{0,25}(\\.[0-9]{0,25})?([eE][+-]?[0-9]{0,4})?|[-+.0-9eEinfatyINFATY]{0,10}",
        ) {
            proptest::prop_assert_eq!(class(parse_f64(s.as_bytes())), class(s.parse().ok()), "{:?}", s);
        }

        #[test]
        fn printed_numbers_parse_back_bit_for_bit(bits in proptest::prelude::any::<u64>()) {
            let x = f64::from_bits(bits);
            proptest::prop_assume!(x.is_finite());
            let mut text = Vec::new();
            push_f64(&mut text, x);
            proptest::prop_assert_eq!(parse_f64(&text).map(f64::to_bits), Some(bits));
            let text = String::from_utf8(text).unwrap();
            proptest::prop_assert_eq!(text.parse::<f64>().map(f64::to_bits), Ok(bits), "{}", text);
        }
    }

    /// The seen-id set against a plain set of the id texts, on ids in increasing, decreasing
    /// and mixed order, numbers written canonically or not, and other text.
    #[test]
    fn seen_ids_find_exactly_the_ids_seen_before() {
        let mut ids: Vec<String> = (0..300u64).map(|v| v.to_string()).collect();
        ids.extend(
            [
                "007",
                "0",
                "00",
                "+5",
                "5 ",
                "1e3",
                "x",
                "18446744073709551615",
            ]
            .map(String::from),
        );
        ids.extend(["18446744073709551616", "99999999999999999999999"].map(String::from));
        let mut rng = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = |n: usize| {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng % n as u64) as usize
        };
        for round in 0..50 {
            let mut seen = SeenIds::default();
            let mut plain = HashSet::new();
            for k in 0..600 {
                let id = match round % 3 {
                    0 => &ids[(k * 7 + round) % ids.len()],
                    1 => &ids[ids.len() - 1 - (k / 2) % ids.len()],
                    _ => &ids[next(ids.len())],
                };
                assert_eq!(seen.insert(id), plain.insert(id.clone()), "{id:?}");
            }
        }
        // Increasing numbers, also with gaps, are held in runs: no hash for them.
        let mut seen = SeenIds::default();
        for v in (1..=1000u64).chain((2000..3000).step_by(7)) {
            assert!(seen.insert(&v.to_string()));
        }
        assert!(seen.hashes.is_empty());
        assert!(!seen.insert("500") && !seen.insert("2007") && seen.insert("2008"));
        assert_eq!(canonical_u64("18446744073709551615"), Some(u64::MAX));
        assert_eq!(canonical_u64("18446744073709551616"), None);
        assert_eq!(canonical_u64("01"), None);
        assert_eq!(canonical_u64("0"), Some(0));
    }

    #[test]
    fn pass_through_hasher_keeps_the_hash() {
        let mut h = PassThrough::default();
        h.write_u64(42);
        assert_eq!(h.finish(), 42);
        assert_ne!(id_hash(b"1"), id_hash(b"2"));
    }
}
