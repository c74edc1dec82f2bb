//! `softarm import stiff-flop-log`: a STIFF-FLOP tracker log → the tidy data set
//! ([`softarm::tracker`]).

use std::io::Write;
use std::path::Path;
use std::process::ExitCode;

use softarm::tracker::{Clock, Conversion, ImportOptions, SplitRule, SteadyOptions, TrackerLog};

use crate::input::{excerpt, malformed, read_text, Limits, Malformed};
use crate::output::{diag, Output};

/// Data acknowledgement shown by `softarm import --help`.
pub const ACKNOWLEDGEMENT: &str = "\
STIFF-FLOP logs: the public TMTDyn repository (github.com/smhadisadati/TMTDyn).
This product includes software developed by the S.M.Hadi Sadati.";

/// Extra help of `softarm import stiff-flop-log`.
pub const STIFF_FLOP_HELP: &str = "\
Log columns (by header name, any order, unknown columns ignored): time_s, p0_bar..p2_bar
(absolute), base_x_mm..base_z_mm, tip_x_mm..tip_z_mm, tip_q0,tip_qx,tip_qy,tip_qz (scalar first);
optionally fx_n,fy_n,fz_n,mx_nmm,my_nmm,mz_nmm (force/torque sensor, in the tip coil's frame).
Conversion (sample 0 = t = 0 is the reference): gauge pressure = reading - sample 0's [kPa],
channels p0,p1,p2 -> p1_kpa,p2_kpa,p3_kpa; position = tip coil - base coil in model axes
(model x = tracker x, model y = tracker z, model z = -tracker y) minus the coil offset rotated
with the tip (orientation relative to sample 0); with --rest-point-mm, displacements from sample
0 added to that point (the repository's processing uses module length + sensor length on the
axis); loads = sensor reading - sample 0's, rotated into the world frame.
Frames and points of the output columns:
  x_mm,y_mm,z_mm        world frame (model axes, origin at the module's base): the tip coil
                        minus the coil offset; with --rest-point-mm 0,58.5,0 the force sensor's
                        far end (the tracked point of the built-in stiff-flop-module)
  p1_kpa..p3_kpa        gauge pressures of channels p0,p1,p2
  fx_n,fy_n,fz_n        world frame; the force acts at the load point
  mx_nmm,my_nmm,mz_nmm  world frame, the sensor's moment (a free moment on the module)
  load_point_x_mm..z_mm the load point in the module's tip frame: (0, --sensor-length-mm, 0),
                        the sensor's far end (default 14.5 mm beyond the module's tip)
Each trial averages the samples with |t - instant| <= window/2. Without --at, steady plateaus
(every pressure within --tol-kpa and every tip coordinate within --tol-mm over --window-s) are
detected and each is averaged around its middle; they are listed on stderr.
Output: trial,module,x_mm,y_mm,z_mm,p1_kpa,p2_kpa,p3_kpa[,fx_n..mz_nmm,load_point_x_mm..
load_point_z_mm][,split], trials 1..n in time order, module 1; written whole (temporary file,
then renamed) or not at all.

Data: the STIFF-FLOP logs of the public TMTDyn repository (github.com/smhadisadati/TMTDyn).
This product includes software developed by the S.M.Hadi Sadati.";

/// The request of `softarm import stiff-flop-log`.
#[derive(Debug)]
pub struct Request<'a> {
    /// Log file.
    pub log: &'a Path,
    /// Instants \[s\] (comma-separated), or detection.
    pub at: Option<&'a str>,
    /// Window \[s\].
    pub window_s: f64,
    /// Output file (stdout when `None`).
    pub out: Option<&'a Path>,
    /// Coil offset, tip frame, model axes \[mm\] (comma-separated triple).
    pub coil_offset_mm: &'a str,
    /// Rest point \[mm\] (comma-separated triple).
    pub rest_point_mm: Option<&'a str>,
    /// Force-sensor length beyond the tip \[mm\]: the load point is (0, L, 0) in the tip frame.
    pub sensor_length_mm: f64,
    /// `logged` or `running-sum`.
    pub clock: &'a str,
    /// `alternate` or `none`.
    pub split: &'a str,
    /// Detection tolerance \[kPa\].
    pub tol_kpa: f64,
    /// Detection tolerance \[mm\].
    pub tol_mm: f64,
}

/// Comma-separated finite numbers.
fn numbers(text: &str, what: &str) -> Result<Vec<f64>, Malformed> {
    text.split(',')
        .map(|s| {
            let s = s.trim();
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    malformed!(
                        "{what}: {} is not a number (expected comma-separated numbers)",
                        excerpt(s)
                    )
                })
        })
        .collect()
}

fn triple(text: &str, what: &str) -> Result<[f64; 3], Malformed> {
    let v = numbers(text, what)?;
    <[f64; 3]>::try_from(v.as_slice()).map_err(|_| {
        malformed!(
            "{what}: expected three comma-separated numbers X,Y,Z, got {}",
            excerpt(text)
        )
    })
}

/// `softarm import stiff-flop-log`.
pub fn stiff_flop_log(r: &Request) -> anyhow::Result<ExitCode> {
    let clock = match r.clock {
        "logged" => Clock::Logged,
        "running-sum" => Clock::RunningSum,
        other => {
            return Err(
                malformed!("--clock: {} is not logged or running-sum", excerpt(other)).into(),
            )
        }
    };
    let split = match r.split {
        "alternate" => SplitRule::Alternate,
        "none" => SplitRule::None,
        other => {
            return Err(malformed!("--split: {} is not alternate or none", excerpt(other)).into())
        }
    };
    let coil = triple(r.coil_offset_mm, "--coil-offset-mm")?;
    let rest = r
        .rest_point_mm
        .map(|t| triple(t, "--rest-point-mm"))
        .transpose()?;
    if !r.sensor_length_mm.is_finite() {
        return Err(malformed!(
            "--sensor-length-mm: {} is not a finite number",
            r.sensor_length_mm
        )
        .into());
    }
    let options = ImportOptions {
        window_s: r.window_s,
        clock,
        conversion: Conversion {
            coil_offset_tip_m: coil.map(|v| v / 1e3),
            rest_point_m: rest.map(|p| p.map(|v| v / 1e3)),
            load_point_tip_m: Some([0.0, r.sensor_length_mm / 1e3, 0.0]),
        },
        split,
    };
    // Refused up front when it names the log; replaced only by a complete import.
    let mut out = Output::create(r.out, &[r.log])?;
    let text = read_text(r.log, "tracker log", Limits::LOG)?;
    let log = TrackerLog::from_csv_str(&text, &r.log.display().to_string())
        .map_err(|e| Malformed(e.to_string()))?;
    drop(text);
    let instants = match r.at {
        Some(text) => numbers(text, "--at")?,
        None => {
            let plateaus = log
                .detect_steady_states(&SteadyOptions {
                    window_s: r.window_s,
                    tolerance_kpa: r.tol_kpa,
                    tolerance_mm: r.tol_mm,
                })
                .map_err(|e| Malformed(e.to_string()))?;
            diag!("{} steady plateaus:", plateaus.len());
            for p in &plateaus {
                diag!(
                    "  {:.3} .. {:.3} s, averaged around {:.3} s",
                    p.start_s,
                    p.end_s,
                    p.instant_s
                );
            }
            plateaus.iter().map(|p| p.instant_s).collect()
        }
    };
    let imported = log
        .import(&instants, &options)
        .map_err(|e| Malformed(e.to_string()))?;
    out.write_all(imported.dataset.to_csv_string().as_bytes())?;
    out.commit()?;
    for (t, w) in imported.dataset.rows.iter().zip(&imported.windows) {
        diag!(
            "trial {}: {} samples around {:.3} s ({:.3} .. {:.3} s){}",
            t.id,
            w.samples,
            w.instant_s,
            w.span_s.0,
            w.span_s.1,
            if t.split.as_str().is_empty() {
                String::new()
            } else {
                format!(", {}", t.split.as_str())
            }
        );
    }
    Ok(ExitCode::SUCCESS)
}
