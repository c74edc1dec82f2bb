//! `softarm validate`: the errors of a robot on a measured data set
//! ([`softarm::validation`]).

use std::io::Write;
use std::path::Path;
use std::process::ExitCode;

use softarm::statics::ForwardOptions;
use softarm::validation::{
    trial_errors_all, trial_rows, ModuleErrors, TrialRow, ValidationReport, PRESSURISED_ABOVE_KPA,
};
use softarm::DataSet;

use crate::input::{read_text, Limits, Malformed};
use crate::output::{diag, Output};
use crate::robot_cmd::load_arm;

/// Extra help of `softarm validate`.
pub const VALIDATE_HELP: &str = "\
Data set (tidy CSV; columns by header name, any order, unknown columns ignored):
  trial,module,x_mm,y_mm,z_mm,p1_kpa,p2_kpa,p3_kpa [fx_n,fy_n,fz_n,mx_nmm,my_nmm,mz_nmm]
  [load_point_x_mm,load_point_y_mm,load_point_z_mm] [split]
  x,y,z: measured world position of the module's tracked point [mm]; p: measured gauge
  pressures [kPa]; optional loads (world frame, N and N·mm), the force acting at the load point
  (module tip frame [mm]; default the robot's load_point_mm, the tip unless it says otherwise);
  split: train, test or empty.
Per module, for the train trials, the test trials and all trials:
  pressure error: inverse statics at the measured positions vs the measured pressures, mean
  and max of |difference| over (trial, channel) [kPa];
  bounded pressure error (JSON and the lines under the table): the same with the bounded
  inverse's pressures (within each module's min/max_pressure_kpa: what a controller sends);
  tip error: forward statics from the measured pressures, distance of the model's tracked
  point to the measured one, mean and max over trials [mm].
Trials whose statics fail (outside the model's domain, not converged) are counted in the
table and listed on stderr; they make the exit status 1.
--json: {\"train\": [...], \"test\": [...], \"all\": [...]}, each a list of per-module objects
  module, pressure_mae_kpa, pressure_max_kpa, bounded_pressure_mae_kpa,
  bounded_pressure_max_kpa, tip_mae_mm, tip_max_mm, trials, inverse_failed,
  forward_failed (figures null when no trial of the group could be computed).
--trials: a second table, one row per (trial, module): split, channels (pressurised: above
  5 kPa), force_n (magnitude of the measured force [N]), pressure_mae_kpa and pressure_max_kpa
  (over the channels), tip_mm; \"-\" where the statics failed. With --json a \"trials\" list of
  objects with the same keys (null where failed).";

fn fmt(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.4}")
    } else {
        "-".into()
    }
}

/// The report as a table.
pub fn table(report: &ValidationReport) -> String {
    let mut out = String::from(
        "split  module  trials  pressure_mae_kpa  pressure_max_kpa  tip_mae_mm  tip_max_mm  inverse_failed  forward_failed\n",
    );
    let groups: [(&str, &Vec<ModuleErrors>); 3] = [
        ("train", &report.train),
        ("test", &report.test),
        ("all", &report.all),
    ];
    for (name, rows) in groups {
        for m in rows {
            out.push_str(&format!(
                "{name:<5}  {:>6}  {:>6}  {:>16}  {:>16}  {:>10}  {:>10}  {:>14}  {:>14}\n",
                m.module.number(),
                m.trials,
                fmt(m.pressure_mae_kpa),
                fmt(m.pressure_max_kpa),
                fmt(m.tip_mae_mm),
                fmt(m.tip_max_mm),
                m.inverse_failed,
                m.forward_failed
            ));
        }
    }
    out.push_str("bounded inverse (pressures within the bounds), pressure error mean/max [kPa]:\n");
    for (name, rows) in groups {
        for m in rows {
            out.push_str(&format!(
                "{name:<5}  module {}  {} / {}\n",
                m.module.number(),
                fmt(m.bounded_pressure_mae_kpa),
                fmt(m.bounded_pressure_max_kpa)
            ));
        }
    }
    out
}

fn opt(x: Option<f64>) -> String {
    x.map_or_else(|| "-".into(), fmt)
}

/// The per-trial rows as a table.
pub fn trials_table(rows: &[TrialRow]) -> String {
    let mut out = String::from(
        "trial  split  module  channels  force_n  pressure_mae_kpa  pressure_max_kpa  tip_mm\n",
    );
    for r in rows {
        out.push_str(&format!(
            "{:<5}  {:<5}  {:>6}  {:>8}  {:>7.4}  {:>16}  {:>16}  {:>6}\n",
            r.trial,
            r.split.as_str(),
            r.module.number(),
            r.pressurised_channels,
            r.force_n,
            opt(r.pressure_mae_kpa),
            opt(r.pressure_max_kpa),
            opt(r.tip_mm)
        ));
    }
    out
}

/// The report as JSON (`train`, `test`, `all`).
pub fn json(report: &ValidationReport) -> anyhow::Result<String> {
    #[derive(serde::Serialize)]
    struct Groups<'a> {
        train: &'a [ModuleErrors],
        test: &'a [ModuleErrors],
        all: &'a [ModuleErrors],
    }
    Ok(serde_json::to_string_pretty(&Groups {
        train: &report.train,
        test: &report.test,
        all: &report.all,
    })?)
}

/// Reads a data set file within [`Limits::DATASET`].
///
/// # Errors
/// [`Malformed`]: unreadable, over a limit, or not a valid data set.
pub fn load_dataset(path: &str) -> Result<DataSet, Malformed> {
    let text = read_text(Path::new(path), "data set", Limits::DATASET)?;
    DataSet::from_csv_str(&text, path).map_err(|e| Malformed(e.to_string()))
}

/// `softarm validate` (`trials`: also the per-trial rows).
pub fn run(robot: &str, data: &str, as_json: bool, trials: bool) -> anyhow::Result<ExitCode> {
    let arm = load_arm(robot)?;
    let dataset = load_dataset(data)?;
    dataset
        .check_against(arm.robot(), data)
        .map_err(|e| Malformed(e.to_string()))?;
    let errors = trial_errors_all(&arm, &dataset, &ForwardOptions::default())
        .map_err(|e| Malformed(format!("{data}: {e}")))?;
    let rows = trials.then(|| trial_rows(&dataset, &errors));
    let report = ValidationReport::from_trial_errors(&errors, arm.module_count());
    let mut out = Output::stdout();
    if as_json {
        let mut v: serde_json::Value = serde_json::from_str(&json(&report)?)?;
        if let Some(rows) = &rows {
            v["trials"] = serde_json::to_value(rows)?;
        }
        writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
    } else {
        write!(out, "{}", table(&report))?;
        if let Some(rows) = &rows {
            writeln!(
                out,
                "\nper trial (channels: pressurised above {PRESSURISED_ABOVE_KPA} kPa):"
            )?;
            write!(out, "{}", trials_table(rows))?;
        }
    }
    out.commit()?;
    for f in &report.failures {
        diag!(
            "trial {}: {} statics failed: {}",
            f.trial,
            match f.statics {
                softarm::validation::FailedStatics::Inverse => "inverse",
                softarm::validation::FailedStatics::Forward => "forward",
            },
            f.reason
        );
    }
    let failed_trials = {
        let mut ids: Vec<&str> = report.failures.iter().map(|f| f.trial.as_str()).collect();
        ids.dedup();
        ids.len()
    };
    diag!("{failed_trials} of {} trials failed", dataset.len());
    Ok(if report.failures.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}
