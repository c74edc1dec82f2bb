//! Import of STIFF-FLOP tracker logs into tidy data sets ([`crate::dataset`]).
//!
//! The log format is the one of `data/stiff-flop-noload.csv`, converted from `exp/NoLoad.mat` of
//! the public TMTDyn repository (github.com/smhadisadati/TMTDyn, branch
//! `master_STIFF-FLOP_Examples`). This product includes software developed by the S.M.Hadi Sadati.
//!
//! # Log columns
//! One row per sample, columns found by header name (any order, unknown columns ignored):
//! `time_s`; `p0_bar, p1_bar, p2_bar` (channel pressures, **absolute**, bar); `base_x_mm,
//! base_y_mm, base_z_mm` (base coil position, tracker frame); `tip_x_mm, tip_y_mm, tip_z_mm` and
//! `tip_q0, tip_qx, tip_qy, tip_qz` (tip coil position and orientation, unit quaternion, scalar
//! first). The base quaternion columns are not read (in the published log they are not a unit
//! quaternion). Logs of loaded experiments add `fx_n, fy_n, fz_n, mx_nmm, my_nmm, mz_nmm`: the
//! force/torque sensor on the tip, in the tip frame (all six or none).
//!
//! Every cell must be a finite number; pressures, positions, forces and torques must lie within
//! the library's accepted magnitudes ([`crate::limits`]: 1e4 bar, 1e7 mm, 1e9 N, 1e12 N·mm), and
//! the tip quaternion within [`QUATERNION_NORM_TOLERANCE`] of unit norm (a zero or tiny one is a
//! logging fault, not a rotation) — otherwise an error names the line and the column(s). The
//! converted values of an import are checked finite before they become a data set.
//!
//! # Conversion (what [`convert`] does to one averaged sample)
//! With sample 0 (the first row, t = 0) as the reference ("tare"):
//! * **pressures**: gauge = absolute − sample 0's reading, bar → Pa; channels p0, p1, p2 become
//!   channels 1, 2, 3 (`p1_kpa, p2_kpa, p3_kpa`).
//! * **axes**: model x = tracker x, model y = tracker z (the module axis, base to tip), model
//!   z = −tracker y; as a matrix `v_model = M v_tracker`, `M = [[1,0,0],[0,0,1],[0,−1,0]]`
//!   (a proper rotation).
//! * **tip orientation**: relative to sample 0, `R_rel = R(q) R(q_0)ᵀ` (quaternions normalised
//!   first), in model axes `M R_rel Mᵀ`: at t = 0 the tip frame is taken parallel to the world
//!   frame (the module straight and unloaded at zero pressure).
//! * **position**: tip coil − base coil, mm → m, in model axes, minus the **coil offset** `o`
//!   (given in the tip frame, model axes) rotated with the tip: `x = M (tip − base) − R_rel o`.
//!   This is the processing of the repository's `sample_exp_data.m`, whose offset is
//!   `r_fo = (15 − 0.486, 0, 0) mm = (14.514, 0, 0)` mm ([`REPOSITORY_COIL_OFFSET_M`]); an offset of
//!   0 keeps the coil itself.
//! * **rest point** (optional): the repository then re-anchors the positions, `x ← x − x_0 +
//!   (0, 0, l_s + l_f)` (tracker axes), i.e. it keeps displacements from sample 0 and puts sample
//!   0 at the nominal tracked point (module length + force-sensor length along the axis). With
//!   [`Conversion::rest_point_m`] = `Some(r)` the same is done: `x ← x − x_0 + r` (x_0 = sample 0
//!   converted; `R_rel = I` there). With `None` the positions are absolute tip-minus-base vectors,
//!   which include the unknown placement of the base coil relative to the module's base.
//! * **loads** (logs with force/torque columns): reading − sample 0's reading (tare), rotated into
//!   the world frame: `f = M R_rel (f_s − f_s0)`, moments likewise (N·mm in the log). The force
//!   acts at [`Conversion::load_point_tip_m`] of the module's tip frame, by default the sensor's
//!   far end [`SENSOR_FAR_END_M`] (0, 14.5, 0) mm, as in the repository's processing: the 14.5 mm
//!   lever adds a bending moment that a force at the tip would lose.
//!
//! # Averaging
//! [`TrackerLog::average`] takes the samples with `|t − t0| ≤ w/2` and averages every column
//! (quaternions after aligning their signs with the window's first sample, `q` and `−q` being the
//! same rotation); [`convert`] is applied to the mean. On which clock `t` is read is the
//! [`Clock`]: the published equilibria file (`stiff-flop-noload-equilibria.csv`, 10 samples per
//! instant) is reproduced exactly with [`Clock::RunningSum`], see there.
//!
//! # Steady states
//! [`TrackerLog::detect_steady_states`]: a window of `w` seconds is steady when, over it, every
//! gauge pressure and every coordinate of tip − base stays within a tolerance (max − min);
//! a plateau is the union of a run of consecutive steady windows (windows starting at
//! consecutive samples), plateaus that overlap are merged, and each is reported once with its
//! middle as the instant to average around.

use nalgebra::{Matrix3, Vector3};
use std::io::Read;
use std::path::Path;

use crate::dataset::{parse_finite, DataSet, ModuleRecord, Split, TipLoad, Trial};
use crate::limits;

/// Required log columns.
pub const LOG_COLUMNS: [&str; 14] = [
    "time_s",
    "p0_bar",
    "p1_bar",
    "p2_bar",
    "base_x_mm",
    "base_y_mm",
    "base_z_mm",
    "tip_x_mm",
    "tip_y_mm",
    "tip_z_mm",
    "tip_q0",
    "tip_qx",
    "tip_qy",
    "tip_qz",
];

/// Largest accepted deviation of a tip quaternion's norm from 1: the logged quaternions are unit
/// quaternions up to the logger's rounding; a zero, tiny or scaled one is a logging fault.
pub const QUATERNION_NORM_TOLERANCE: f64 = 0.1;

/// Optional force/torque columns (tip frame; N and N·mm).
pub const FT_COLUMNS: [&str; 6] = ["fx_n", "fy_n", "fz_n", "mx_nmm", "my_nmm", "mz_nmm"];

/// The coil offset removed by the repository's processing (`sample_exp_data.m`:
/// `r_fo = (15 − 0.486, 0, 0)` mm), tip frame \[m\] (tracker x = model x).
pub const REPOSITORY_COIL_OFFSET_M: [f64; 3] = [0.014514, 0.0, 0.0];

/// One raw log sample (tracker frame, the log's units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogSample {
    /// Time \[s\] as logged.
    pub time_s: f64,
    /// Absolute channel pressures p0, p1, p2 \[bar\].
    pub pressures_bar: [f64; 3],
    /// Base coil position, tracker frame \[mm\].
    pub base_mm: [f64; 3],
    /// Tip coil position, tracker frame \[mm\].
    pub tip_mm: [f64; 3],
    /// Tip coil orientation (q0 scalar, qx, qy, qz), tracker frame.
    pub tip_quaternion: [f64; 4],
    /// Force/torque sensor reading, tip frame: fx, fy, fz \[N\], mx, my, mz \[N·mm\].
    pub force_torque: Option<[f64; 6]>,
}

/// On which clock the averaging window is placed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Clock {
    /// The `time_s` column as written.
    #[default]
    Logged,
    /// The acquisition clock reconstructed as a running sum `t_k = t_(k−1) + Δt` in f64 from
    /// `t_0`, with `Δt` the mean sample period rounded to 1 µs; refused unless every logged time
    /// is within 1 % of a period of it. The published equilibria were evidently averaged on this
    /// clock: the CSV prints the times rounded (8.45, 8.95), so both ends of a ±0.25 s window lie
    /// exactly 0.25 s from the instant and a closed window holds 11 samples, while on the running
    /// sum they fall in or out by rounding (8.449999999999985 out, 8.949999999999992 in) and the
    /// window holds the file's 10 samples at each of the nine instants, with its mean times.
    RunningSum,
}

/// How an averaged sample is converted (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conversion {
    /// Coil offset in the tip frame, model axes \[m\]; [`REPOSITORY_COIL_OFFSET_M`] or 0.
    pub coil_offset_tip_m: [f64; 3],
    /// Where sample 0 (t = 0) is placed, world frame \[m\]; `None` = absolute tip − base.
    pub rest_point_m: Option<[f64; 3]>,
    /// Where the sensor's wrench acts, module tip frame, model axes \[m\] (written to the
    /// `load_point_*_mm` columns); `None` = no point recorded (the robot's default load point).
    pub load_point_tip_m: Option<[f64; 3]>,
}

/// The far end of the STIFF-FLOP force/torque sensor and mount, module tip frame, model axes
/// \[m\]: 14.5 mm along the module axis beyond the tip, where the repository's processing applies
/// the measured wrench.
pub const SENSOR_FAR_END_M: [f64; 3] = [0.0, 0.0145, 0.0];

impl Default for Conversion {
    fn default() -> Self {
        Conversion {
            coil_offset_tip_m: REPOSITORY_COIL_OFFSET_M,
            rest_point_m: None,
            load_point_tip_m: Some(SENSOR_FAR_END_M),
        }
    }
}

/// How trials get their split.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SplitRule {
    /// No split.
    #[default]
    None,
    /// Odd trials (1, 3, …) train, even trials test.
    Alternate,
}

/// Options of [`TrackerLog::import`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImportOptions {
    /// Averaging window \[s\] (samples with `|t − t0| ≤ window/2`).
    pub window_s: f64,
    /// Clock of the window.
    pub clock: Clock,
    /// Conversion of the averages.
    pub conversion: Conversion,
    /// Splits of the trials.
    pub split: SplitRule,
}

impl Default for ImportOptions {
    fn default() -> Self {
        ImportOptions {
            window_s: 0.5,
            clock: Clock::Logged,
            conversion: Conversion::default(),
            split: SplitRule::None,
        }
    }
}

/// Options of steady-state detection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteadyOptions {
    /// Minimum duration of a steady window \[s\].
    pub window_s: f64,
    /// Largest range (max − min) of each gauge pressure over a window \[kPa\].
    pub tolerance_kpa: f64,
    /// Largest range of each coordinate of tip − base over a window \[mm\].
    pub tolerance_mm: f64,
}

impl Default for SteadyOptions {
    /// 0.5 s, 2 kPa, 1 mm: above the published log's noise (pressure readings scatter over
    /// ~1.2 kPa, positions over ~0.2 mm plus creep of up to ~0.5 mm/s after a step).
    fn default() -> Self {
        SteadyOptions {
            window_s: 0.5,
            tolerance_kpa: 2.0,
            tolerance_mm: 1.0,
        }
    }
}

/// A steady plateau found by [`TrackerLog::detect_steady_states`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plateau {
    /// First sample's time \[s\].
    pub start_s: f64,
    /// Last sample's time \[s\].
    pub end_s: f64,
    /// The middle, `(start + end)/2` \[s\]: the instant averaged around.
    pub instant_s: f64,
}

/// The mean of the samples in a window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// The instant \[s\].
    pub instant_s: f64,
    /// Component-wise mean (quaternion sign-aligned, not normalised; `time_s` = mean logged time).
    pub mean: LogSample,
    /// Number of samples averaged.
    pub samples: usize,
    /// Logged time of the first and the last sample \[s\].
    pub span_s: (f64, f64),
}

/// The result of an import: the data set and, per trial, the window it averages.
#[derive(Debug, Clone, PartialEq)]
pub struct Imported {
    /// Trials `1..n` in time order, one module each.
    pub dataset: DataSet,
    /// Per trial, the averaging window.
    pub windows: Vec<Window>,
}

/// A log that cannot be read or imported.
#[derive(Debug, thiserror::Error)]
pub enum TrackerError {
    /// The file could not be opened or read.
    #[error("cannot read tracker log {path}: {source}")]
    Io {
        /// Path as given.
        path: String,
        /// Underlying I/O error.
        source: std::io::Error,
    },
    /// Not well-formed CSV.
    #[error("{origin}: line {line}: malformed CSV: {message}")]
    Csv {
        /// File name.
        origin: String,
        /// Line (from 1).
        line: u64,
        /// The parser's message.
        message: String,
    },
    /// A required column is missing.
    #[error("{origin}: line 1: missing column {column:?} (a STIFF-FLOP tracker log needs {})", LOG_COLUMNS.join(","))]
    MissingColumn {
        /// File name.
        origin: String,
        /// The column.
        column: &'static str,
    },
    /// Some but not all force/torque columns.
    #[error("{origin}: line 1: force/torque columns must be all of {} or none; {column:?} is missing", FT_COLUMNS.join(","))]
    IncompleteForceTorque {
        /// File name.
        origin: String,
        /// A missing one.
        column: &'static str,
    },
    /// A cell that is not a finite number.
    #[error("{origin}: line {line}, column {column_index} ({column}): {problem}: {}", crate::dataset::excerpt(.value))]
    BadCell {
        /// File name.
        origin: String,
        /// Line (from 1).
        line: u64,
        /// Column name.
        column: String,
        /// Column number (from 1).
        column_index: usize,
        /// The cell.
        value: String,
        /// What is wrong.
        problem: &'static str,
    },
    /// A cell beyond the accepted magnitude of its quantity ([`crate::limits`]).
    #[error("{origin}: line {line}, column {column_index} ({column}): {value:e} is beyond the accepted magnitude {limit:e} {unit}")]
    Implausible {
        /// File name.
        origin: String,
        /// Line (from 1).
        line: u64,
        /// Column name.
        column: &'static str,
        /// Column number (from 1).
        column_index: usize,
        /// The value.
        value: f64,
        /// The accepted magnitude.
        limit: f64,
        /// Its unit (the column's).
        unit: &'static str,
    },
    /// A tip quaternion that is not (close to) a unit quaternion: zero, tiny or far from norm 1.
    #[error("{origin}: line {line}, columns {column_index}..{} (tip_q0, tip_qx, tip_qy, tip_qz): quaternion [{}, {}, {}, {}] has norm {norm}; a unit quaternion is required (|‖q‖ − 1| ≤ {QUATERNION_NORM_TOLERANCE})", column_index + 3, quaternion[0], quaternion[1], quaternion[2], quaternion[3])]
    BadQuaternion {
        /// File name.
        origin: String,
        /// Line (from 1).
        line: u64,
        /// Column number of `tip_q0` (from 1).
        column_index: usize,
        /// The quaternion (scalar first).
        quaternion: [f64; 4],
        /// Its norm.
        norm: f64,
    },
    /// A converted value that is not finite (never written to a data set).
    #[error("{origin}: instant {instant_s} s: {quantity} is not finite")]
    NotFinite {
        /// File name.
        origin: String,
        /// The instant imported.
        instant_s: f64,
        /// Which value.
        quantity: &'static str,
    },
    /// Times not strictly increasing.
    #[error("{origin}: line {line}: time_s = {time_s} does not increase (previous sample: {previous_s})")]
    TimeNotIncreasing {
        /// File name.
        origin: String,
        /// Line.
        line: u64,
        /// This sample's time.
        time_s: f64,
        /// The previous one.
        previous_s: f64,
    },
    /// No sample.
    #[error("{origin}: empty tracker log (no samples)")]
    Empty {
        /// File name.
        origin: String,
    },
    /// An instant outside the log.
    #[error("{origin}: instant {instant_s} s is outside the log ({first_s}..{last_s} s)")]
    InstantOutsideLog {
        /// File name.
        origin: String,
        /// The instant.
        instant_s: f64,
        /// First sample's time.
        first_s: f64,
        /// Last sample's time.
        last_s: f64,
    },
    /// No sample within the window.
    #[error("{origin}: no sample within ±{half_s} s of {instant_s} s")]
    EmptyWindow {
        /// File name.
        origin: String,
        /// The instant.
        instant_s: f64,
        /// Half window.
        half_s: f64,
    },
    /// The running-sum clock does not fit the logged times.
    #[error("{origin}: line {line}: the log is not uniformly sampled (time_s = {time_s}, a uniform clock of period {period_s} s gives {expected_s}): use the logged clock")]
    IrregularClock {
        /// File name.
        origin: String,
        /// Line.
        line: u64,
        /// Logged time.
        time_s: f64,
        /// The clock's time.
        expected_s: f64,
        /// The period.
        period_s: f64,
    },
    /// An option out of range.
    #[error("{0}")]
    Option(String),
    /// Nothing to import (no instant given and no steady state found).
    #[error("{origin}: no instant to import (no steady state found)")]
    NothingToImport {
        /// File name.
        origin: String,
    },
}

/// A parsed tracker log.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackerLog {
    /// Name of the log in messages.
    pub origin: String,
    /// Samples in time order.
    pub samples: Vec<LogSample>,
    /// File line of each sample.
    pub lines: Vec<u64>,
}

/// `v_model = M v_tracker`.
pub fn tracker_to_model() -> Matrix3<f64> {
    Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0)
}

/// Rotation of a (normalised) scalar-first quaternion: `R v = q (0, v) q*`.
pub fn quaternion_rotation(q: [f64; 4]) -> Matrix3<f64> {
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    let [w, x, y, z] = q.map(|v| v / n);
    Matrix3::new(
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    )
}

/// Tip orientation relative to the reference sample, model axes: `M R(q) R(q_0)ᵀ Mᵀ`.
pub fn relative_tip_rotation(reference: &LogSample, sample: &LogSample) -> Matrix3<f64> {
    let m = tracker_to_model();
    let r = quaternion_rotation(sample.tip_quaternion)
        * quaternion_rotation(reference.tip_quaternion).transpose();
    m * r * m.transpose()
}

/// Converts one (averaged) sample into a module record, `reference` = sample 0 of the log (see
/// the module docs for every step).
pub fn convert(reference: &LogSample, sample: &LogSample, conversion: &Conversion) -> ModuleRecord {
    let m = tracker_to_model();
    let rel = relative_tip_rotation(reference, sample);
    let coil = |s: &LogSample| m * Vector3::from_fn(|i, _| (s.tip_mm[i] - s.base_mm[i]) * 1e-3);
    let offset = Vector3::from(conversion.coil_offset_tip_m);
    let mut x = coil(sample) - rel * offset;
    if let Some(rest) = conversion.rest_point_m {
        x += Vector3::from(rest) - (coil(reference) - offset);
    }
    let pressures_pa =
        std::array::from_fn(|k| (sample.pressures_bar[k] - reference.pressures_bar[k]) * 1e5);
    let load = match (sample.force_torque, reference.force_torque) {
        (Some(ft), Some(ft0)) => {
            let d = |k: usize| {
                Vector3::new(
                    ft[k] - ft0[k],
                    ft[k + 1] - ft0[k + 1],
                    ft[k + 2] - ft0[k + 2],
                )
            };
            let f = rel * (m * d(0));
            let mo = rel * (m * d(3)) * 1e-3;
            Some(TipLoad {
                force_world_n: [f[0], f[1], f[2]],
                moment_world_nm: [mo[0], mo[1], mo[2]],
                point_tip_m: conversion.load_point_tip_m,
            })
        }
        _ => None,
    };
    ModuleRecord {
        position_world_m: [x[0], x[1], x[2]],
        pressures_pa,
        load,
    }
}

fn csv_error(e: csv::Error, origin: &str) -> TrackerError {
    let line = e.position().map_or(0, |p| p.line());
    if e.is_io_error() {
        if let csv::ErrorKind::Io(source) = e.into_kind() {
            return TrackerError::Io {
                path: origin.to_string(),
                source,
            };
        }
        unreachable!("is_io_error() holds");
    }
    TrackerError::Csv {
        origin: origin.to_string(),
        line,
        message: e.to_string(),
    }
}

impl TrackerLog {
    /// Reads a log (see the module docs for the columns).
    ///
    /// # Errors
    /// [`TrackerError`]: malformed CSV, a missing column, incomplete force/torque columns, a cell
    /// that is not a finite number (line and column named), times not increasing, no sample.
    pub fn from_csv_reader<R: Read>(reader: R, origin: &str) -> Result<TrackerLog, TrackerError> {
        let mut rdr = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(reader);
        let header = rdr.headers().map_err(|e| csv_error(e, origin))?.clone();
        let find = |name: &str| header.iter().position(|h| h == name);
        let mut cols = [0usize; 14];
        for (k, name) in LOG_COLUMNS.iter().enumerate() {
            cols[k] = find(name).ok_or_else(|| TrackerError::MissingColumn {
                origin: origin.to_string(),
                column: name,
            })?;
        }
        let ft_found = FT_COLUMNS.map(find);
        let ft_cols = if ft_found.iter().any(Option::is_some) {
            let mut c = [0usize; 6];
            for (k, f) in ft_found.iter().enumerate() {
                c[k] = f.ok_or_else(|| TrackerError::IncompleteForceTorque {
                    origin: origin.to_string(),
                    column: FT_COLUMNS[k],
                })?;
            }
            Some(c)
        } else {
            None
        };
        let mut samples: Vec<LogSample> = Vec::new();
        let mut lines = Vec::new();
        let mut record = csv::StringRecord::new();
        loop {
            match rdr.read_record(&mut record) {
                Ok(true) => {}
                Ok(false) => break,
                Err(e) => return Err(csv_error(e, origin)),
            }
            let line = record.position().map_or(0, |p| p.line());
            let num = |col: usize| {
                let cell = record.get(col).unwrap_or("");
                parse_finite(cell).map_err(|problem| TrackerError::BadCell {
                    origin: origin.to_string(),
                    line,
                    column: header.get(col).unwrap_or("").to_string(),
                    column_index: col + 1,
                    value: cell.to_string(),
                    problem,
                })
            };
            let implausible = |k: usize, col: usize, value: f64, limit: f64, unit: &'static str| {
                TrackerError::Implausible {
                    origin: origin.to_string(),
                    line,
                    column: if k < 14 {
                        LOG_COLUMNS[k]
                    } else {
                        FT_COLUMNS[k - 14]
                    },
                    column_index: col + 1,
                    value,
                    limit,
                    unit,
                }
            };
            let mut v = [0.0; 14];
            for k in 0..14 {
                v[k] = num(cols[k])?;
                // Pressures [bar] and positions [mm] within the library's limits.
                let (limit, unit) = match k {
                    1..=3 => (limits::MAX_PRESSURE_PA / 1e5, "bar"),
                    4..=9 => (limits::MAX_POSITION_M * 1e3, "mm"),
                    _ => (f64::INFINITY, ""),
                };
                if !limits::within(v[k], limit) {
                    return Err(implausible(k, cols[k], v[k], limit, unit));
                }
            }
            let q = [v[10], v[11], v[12], v[13]];
            let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
            if !(norm >= 1e-6 && (norm - 1.0).abs() <= QUATERNION_NORM_TOLERANCE) {
                return Err(TrackerError::BadQuaternion {
                    origin: origin.to_string(),
                    line,
                    column_index: cols[10] + 1,
                    quaternion: q,
                    norm,
                });
            }
            let force_torque = match ft_cols {
                Some(c) => {
                    let mut ft = [0.0; 6];
                    for k in 0..6 {
                        ft[k] = num(c[k])?;
                        // Forces [N] and torques [N·mm].
                        let (limit, unit) = if k < 3 {
                            (limits::MAX_FORCE_N, "N")
                        } else {
                            (limits::MAX_MOMENT_NM * 1e3, "N·mm")
                        };
                        if !limits::within(ft[k], limit) {
                            return Err(implausible(14 + k, c[k], ft[k], limit, unit));
                        }
                    }
                    Some(ft)
                }
                None => None,
            };
            if let Some(prev) = samples.last() {
                if !(v[0] > prev.time_s) {
                    return Err(TrackerError::TimeNotIncreasing {
                        origin: origin.to_string(),
                        line,
                        time_s: v[0],
                        previous_s: prev.time_s,
                    });
                }
            }
            samples.push(LogSample {
                time_s: v[0],
                pressures_bar: [v[1], v[2], v[3]],
                base_mm: [v[4], v[5], v[6]],
                tip_mm: [v[7], v[8], v[9]],
                tip_quaternion: [v[10], v[11], v[12], v[13]],
                force_torque,
            });
            lines.push(line);
        }
        if samples.is_empty() {
            return Err(TrackerError::Empty {
                origin: origin.to_string(),
            });
        }
        Ok(TrackerLog {
            origin: origin.to_string(),
            samples,
            lines,
        })
    }

    /// [`TrackerLog::from_csv_reader`] over a string.
    ///
    /// # Errors
    /// As [`TrackerLog::from_csv_reader`].
    pub fn from_csv_str(text: &str, origin: &str) -> Result<TrackerLog, TrackerError> {
        TrackerLog::from_csv_reader(text.as_bytes(), origin)
    }

    /// Reads a log file.
    ///
    /// # Errors
    /// [`TrackerError::Io`], otherwise as [`TrackerLog::from_csv_reader`].
    pub fn load(path: impl AsRef<Path>) -> Result<TrackerLog, TrackerError> {
        let path = path.as_ref();
        let origin = path.display().to_string();
        let file = std::fs::File::open(path).map_err(|source| TrackerError::Io {
            path: origin.clone(),
            source,
        })?;
        TrackerLog::from_csv_reader(std::io::BufReader::new(file), &origin)
    }

    /// Sample 0: the tare of pressures and forces and the reference tip orientation.
    pub fn reference(&self) -> &LogSample {
        &self.samples[0]
    }

    /// Has force/torque columns.
    pub fn has_force_torque(&self) -> bool {
        self.samples[0].force_torque.is_some()
    }

    /// The sample times on a clock.
    ///
    /// # Errors
    /// [`TrackerError::IrregularClock`] for [`Clock::RunningSum`] on a non-uniform log.
    pub fn clock_times(&self, clock: Clock) -> Result<Vec<f64>, TrackerError> {
        let logged: Vec<f64> = self.samples.iter().map(|s| s.time_s).collect();
        match clock {
            Clock::Logged => Ok(logged),
            Clock::RunningSum => {
                let n = logged.len();
                if n < 2 {
                    return Ok(logged);
                }
                let mean = (logged[n - 1] - logged[0]) / (n - 1) as f64;
                let period = (mean * 1e6).round() / 1e6;
                let mut t = logged[0];
                let mut out = Vec::with_capacity(n);
                for (k, &tl) in logged.iter().enumerate() {
                    if k > 0 {
                        t += period;
                    }
                    if !((t - tl).abs() <= 0.01 * period) {
                        return Err(TrackerError::IrregularClock {
                            origin: self.origin.clone(),
                            line: self.lines[k],
                            time_s: tl,
                            expected_s: t,
                            period_s: period,
                        });
                    }
                    out.push(t);
                }
                Ok(out)
            }
        }
    }

    /// Mean of the samples with `|t − instant| ≤ window/2` on `clock` (see the module docs).
    ///
    /// # Errors
    /// A non-positive window, an instant outside the log, an empty window, an irregular clock.
    pub fn average(
        &self,
        instant_s: f64,
        window_s: f64,
        clock: Clock,
    ) -> Result<Window, TrackerError> {
        let times = self.clock_times(clock)?;
        self.average_on(&times, instant_s, window_s)
    }

    fn average_on(
        &self,
        times: &[f64],
        instant_s: f64,
        window_s: f64,
    ) -> Result<Window, TrackerError> {
        if !(window_s > 0.0) || !window_s.is_finite() {
            return Err(TrackerError::Option(format!(
                "the averaging window must be a positive number of seconds, got {window_s}"
            )));
        }
        let (first, last) = (
            self.samples[0].time_s,
            self.samples[self.samples.len() - 1].time_s,
        );
        if !(instant_s >= first && instant_s <= last) {
            return Err(TrackerError::InstantOutsideLog {
                origin: self.origin.clone(),
                instant_s,
                first_s: first,
                last_s: last,
            });
        }
        let half = window_s / 2.0;
        let idx: Vec<usize> = (0..times.len())
            .filter(|&k| (times[k] - instant_s).abs() <= half)
            .collect();
        if idx.is_empty() {
            return Err(TrackerError::EmptyWindow {
                origin: self.origin.clone(),
                instant_s,
                half_s: half,
            });
        }
        let n = idx.len() as f64;
        let q_ref = self.samples[idx[0]].tip_quaternion;
        let mut mean = LogSample {
            time_s: 0.0,
            pressures_bar: [0.0; 3],
            base_mm: [0.0; 3],
            tip_mm: [0.0; 3],
            tip_quaternion: [0.0; 4],
            force_torque: self.samples[0].force_torque.map(|_| [0.0; 6]),
        };
        for &k in &idx {
            let s = &self.samples[k];
            mean.time_s += s.time_s;
            for i in 0..3 {
                mean.pressures_bar[i] += s.pressures_bar[i];
                mean.base_mm[i] += s.base_mm[i];
                mean.tip_mm[i] += s.tip_mm[i];
            }
            let dot: f64 = (0..4).map(|i| s.tip_quaternion[i] * q_ref[i]).sum();
            let sign = if dot < 0.0 { -1.0 } else { 1.0 };
            for i in 0..4 {
                mean.tip_quaternion[i] += sign * s.tip_quaternion[i];
            }
            if let (Some(acc), Some(ft)) = (mean.force_torque.as_mut(), s.force_torque) {
                for i in 0..6 {
                    acc[i] += ft[i];
                }
            }
        }
        mean.time_s /= n;
        for i in 0..3 {
            mean.pressures_bar[i] /= n;
            mean.base_mm[i] /= n;
            mean.tip_mm[i] /= n;
        }
        for v in &mut mean.tip_quaternion {
            *v /= n;
        }
        if let Some(acc) = mean.force_torque.as_mut() {
            for v in acc.iter_mut() {
                *v /= n;
            }
        }
        Ok(Window {
            instant_s,
            mean,
            samples: idx.len(),
            span_s: (
                self.samples[idx[0]].time_s,
                self.samples[idx[idx.len() - 1]].time_s,
            ),
        })
    }

    /// Steady plateaus (see the module docs), in time order.
    ///
    /// # Errors
    /// [`TrackerError::Option`] for a non-positive window or negative tolerances.
    pub fn detect_steady_states(
        &self,
        options: &SteadyOptions,
    ) -> Result<Vec<Plateau>, TrackerError> {
        let o = options;
        let valid = o.window_s > 0.0
            && o.window_s.is_finite()
            && o.tolerance_kpa >= 0.0
            && o.tolerance_mm >= 0.0;
        if !valid {
            return Err(TrackerError::Option(format!(
                "steady-state detection needs a positive window and non-negative tolerances, got {} s, {} kPa, {} mm",
                o.window_s, o.tolerance_kpa, o.tolerance_mm
            )));
        }
        let s = &self.samples;
        let n = s.len();
        let eps = 1e-9 * o.window_s;
        // Per sample: gauge pressures [kPa] (any tare: ranges only) and tip − base [mm].
        let vals: Vec<[f64; 6]> = s
            .iter()
            .map(|x| {
                [
                    x.pressures_bar[0] * 100.0,
                    x.pressures_bar[1] * 100.0,
                    x.pressures_bar[2] * 100.0,
                    x.tip_mm[0] - x.base_mm[0],
                    x.tip_mm[1] - x.base_mm[1],
                    x.tip_mm[2] - x.base_mm[2],
                ]
            })
            .collect();
        let tol = [
            o.tolerance_kpa,
            o.tolerance_kpa,
            o.tolerance_kpa,
            o.tolerance_mm,
            o.tolerance_mm,
            o.tolerance_mm,
        ];
        // Per window start: the last sample of a steady window, if steady.
        let mut steady_end: Vec<Option<usize>> = vec![None; n];
        let mut j = 0;
        for i in 0..n {
            j = j.max(i);
            while j + 1 < n && s[j + 1].time_s - s[i].time_s <= o.window_s + eps {
                j += 1;
            }
            if s[j].time_s - s[i].time_s < o.window_s - eps {
                break; // later windows are shorter still
            }
            let ok = (0..6).all(|c| {
                let (lo, hi) = vals[i..=j]
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                        (lo.min(v[c]), hi.max(v[c]))
                    });
                hi - lo <= tol[c]
            });
            if ok {
                steady_end[i] = Some(j);
            }
        }
        let mut spans: Vec<(usize, usize)> = Vec::new();
        let mut i = 0;
        while i < n {
            if let Some(mut end) = steady_end[i] {
                let start = i;
                while i + 1 < n {
                    match steady_end[i + 1] {
                        Some(e) => {
                            end = e;
                            i += 1;
                        }
                        None => break,
                    }
                }
                match spans.last_mut() {
                    // Overlapping plateaus (a run broken by one noisy window) are one plateau.
                    Some(last) if start <= last.1 => last.1 = last.1.max(end),
                    _ => spans.push((start, end)),
                }
            }
            i += 1;
        }
        Ok(spans
            .into_iter()
            .map(|(a, b)| Plateau {
                start_s: s[a].time_s,
                end_s: s[b].time_s,
                instant_s: 0.5 * (s[a].time_s + s[b].time_s),
            })
            .collect())
    }

    /// Imports the log at the given instants (sorted: trials `1..n` in time order), one module per
    /// trial.
    ///
    /// # Errors
    /// No instant, and as [`TrackerLog::average`].
    pub fn import(
        &self,
        instants_s: &[f64],
        options: &ImportOptions,
    ) -> Result<Imported, TrackerError> {
        if instants_s.is_empty() {
            return Err(TrackerError::NothingToImport {
                origin: self.origin.clone(),
            });
        }
        let mut instants = instants_s.to_vec();
        if let Some(bad) = instants.iter().find(|t| !t.is_finite()) {
            return Err(TrackerError::Option(format!(
                "instant {bad} is not a finite time"
            )));
        }
        instants.sort_by(f64::total_cmp);
        let times = self.clock_times(options.clock)?;
        let mut rows = Vec::with_capacity(instants.len());
        let mut windows = Vec::with_capacity(instants.len());
        for (k, &t) in instants.iter().enumerate() {
            let w = self.average_on(&times, t, options.window_s)?;
            let record = convert(self.reference(), &w.mean, &options.conversion);
            let not_finite = |quantity| TrackerError::NotFinite {
                origin: self.origin.clone(),
                instant_s: t,
                quantity,
            };
            if !record.position_world_m.iter().all(|x| x.is_finite()) {
                return Err(not_finite("the tracked point's position"));
            }
            if !record.pressures_pa.iter().all(|x| x.is_finite()) {
                return Err(not_finite("a pressure"));
            }
            if let Some(load) = &record.load {
                if !load.force_world_n.iter().all(|x| x.is_finite()) {
                    return Err(not_finite("the tip force"));
                }
                if !load.moment_world_nm.iter().all(|x| x.is_finite()) {
                    return Err(not_finite("the tip moment"));
                }
            }
            let split = match options.split {
                SplitRule::None => Split::Unspecified,
                SplitRule::Alternate if k % 2 == 0 => Split::Train,
                SplitRule::Alternate => Split::Test,
            };
            rows.push(Trial {
                id: (k + 1).to_string(),
                split,
                modules: vec![record],
            });
            windows.push(w);
        }
        Ok(Imported {
            dataset: DataSet { rows },
            windows,
        })
    }
}
