//! `softarm identify`: fit description fields to a measured data set
//! ([`softarm::identification`]), then report the fitted robot's errors on train and test.

use std::io::Write;
use std::path::Path;
use std::process::ExitCode;

use anyhow::Context;
use softarm::identification::{
    identify, train_indices, Identification, IdentificationError, IdentifyOptions, Objective,
    ParameterRequest, TrainSelection,
};
use softarm::statics::Arm;
use softarm::Robot;

use crate::input::Malformed;
use crate::output::{diag, Output};
use crate::robot_cmd::{load_spec, robot_file};
use crate::validate_cmd::load_dataset;

/// Extra help of `softarm identify`.
pub const IDENTIFY_HELP: &str = "\
Fit parameters (--fit, comma-separated): FIELD[@SCOPE][=LOW:HIGH]
  FIELD  a numeric key of a [[module]] table: youngs_modulus_kpa, twist_deg, length_mm,
         density_kg_m3, mass_g, weight_n, …; a dotted path into its tables: chamber.braid_angle_deg
         (every chamber), chamber.2.inner_radius_mm, chamber_triad.axis_radius_mm,
         tip_body.1.mass_g, tip_body.1.offset_mm.y; a vector component: tracked_point_mm.x;
         or a top-level key: gravity_m_s2.y. Numbers count from 1; components are x, y, z.
  SCOPE  none: one value shared by every module; N: module N only; each: one per module.
  LOW:HIGH  bounds in the field's unit (either side may be empty).
  Values are fitted in the description's units (kPa, deg, mm, g).
Objectives:
  pressure  inverse statics at the measured positions vs the measured pressures [kPa]
  position  forward statics at the measured pressures vs the measured positions [mm]
Train trials: --train ID,ID,… or --split-column (the data set's split = train); default all.
Method: bounded Levenberg–Marquardt; Jacobians through the solvers by implicit differentiation
  with exact (AD) stiffness and kinematic Jacobians. Uncertainties are linearised standard
  errors, s² (JᵀJ)⁻¹ with s² = ‖r‖²/(m − n).
Output: the fitted values with standard errors, the solver's report and the validation of the
  fitted robot (as `softarm validate`); --out writes the fitted description (TOML). A fit that
  does not converge is reported and exits with status 1 without writing --out.";

/// A request of `softarm identify`.
pub struct Request<'a> {
    /// Robot name or file.
    pub robot: &'a str,
    /// Data set file.
    pub data: &'a str,
    /// `--fit` list.
    pub fit: &'a str,
    /// Objective.
    pub objective: Objective,
    /// `--train` ids.
    pub train: Option<&'a str>,
    /// `--split-column`.
    pub split_column: bool,
    /// Output description.
    pub out: Option<&'a str>,
    /// JSON report.
    pub json: bool,
    /// Iteration limit.
    pub max_iterations: usize,
}

fn fmt_bound(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        "-".into()
    }
}

/// The fit as a table.
pub fn table(fit: &Identification) -> String {
    let mut out = String::new();
    out.push_str(&format!(
        "objective {} ({}), {} train trial(s), {} residuals: rms {:.6} → {:.6} {}\n",
        match fit.objective {
            Objective::Pressure => "pressure",
            Objective::Position => "position",
        },
        fit.objective.unit(),
        fit.train_trials.len(),
        fit.residual_count,
        fit.start_rms,
        fit.rms,
        fit.objective.unit()
    ));
    out.push_str(&format!(
        "solver: {} after {} step(s), {} Jacobian evaluation(s)\n",
        fit.termination, fit.iterations, fit.jacobian_evaluations
    ));
    out.push_str(&format!(
        "{:<28} {:>14} {:>14} {:>12}  bounds\n",
        "parameter", "start", "fitted", "std_error"
    ));
    for p in &fit.parameters {
        out.push_str(&format!(
            "{:<28} {:>14.6} {:>14.6} {:>12.6}  [{}, {}]{}\n",
            p.name,
            p.start,
            p.value,
            p.std_error,
            fmt_bound(p.lower),
            fmt_bound(p.upper),
            if p.at_bound { "  (at a bound)" } else { "" }
        ));
    }
    let comps = match fit.objective {
        Objective::Pressure => ["p1", "p2", "p3"],
        Objective::Position => ["x", "y", "z"],
    };
    out.push_str(&format!(
        "residuals at the solution [{}] (model − measured):\n{:<12} {:>6} {:>12} {:>12} {:>12}\n",
        fit.objective.unit(),
        "trial",
        "module",
        comps[0],
        comps[1],
        comps[2]
    ));
    for t in &fit.residuals {
        for (m, r) in t.residuals.iter().enumerate() {
            out.push_str(&format!(
                "{:<12} {:>6} {:>12.4} {:>12.4} {:>12.4}\n",
                t.trial,
                m + 1,
                r[0],
                r[1],
                r[2]
            ));
        }
    }
    if fit.parameters.len() > 1 {
        out.push_str("correlation:\n");
        for (p, row) in fit.parameters.iter().zip(&fit.correlation) {
            let cells: Vec<String> = row.iter().map(|c| format!("{c:>7.3}")).collect();
            out.push_str(&format!("  {:<26} {}\n", p.name, cells.join(" ")));
        }
    }
    out
}

/// The fitted description with a provenance header.
fn fitted_toml(fit: &Identification, req: &Request) -> String {
    let mut head = format!(
        "# Fitted by `softarm identify --robot {} --data {} --fit {} --objective {}`\n\
         # on {} train trial(s) ({}): rms {:.6} → {:.6} {}; {}.\n",
        req.robot,
        req.data,
        req.fit,
        match fit.objective {
            Objective::Pressure => "pressure",
            Objective::Position => "position",
        },
        fit.train_trials.len(),
        fit.train_trials.join(","),
        fit.start_rms,
        fit.rms,
        fit.objective.unit(),
        fit.termination
    );
    for p in &fit.parameters {
        head.push_str(&format!(
            "#   {} = {} ± {} (start {})\n",
            p.name, p.value, p.std_error, p.start
        ));
    }
    head.push('\n');
    head + &fit.spec.to_toml_string()
}

/// `softarm identify`.
pub fn run(req: &Request) -> anyhow::Result<ExitCode> {
    // The fitted description's file, refused up front when it names an input; replaced only
    // by a converged fit.
    let fitted_out = match req.out {
        Some(path) => {
            let inputs: Vec<&Path> = robot_file(req.robot)
                .into_iter()
                .chain([Path::new(req.data)])
                .collect();
            Some(Output::create(Some(Path::new(path)), &inputs)?)
        }
        None => None,
    };
    let spec = load_spec(req.robot)?;
    // Validate the description up front: its errors are the user's, with the usual message.
    let robot = Robot::from_spec(&spec, req.robot)?;
    let data = load_dataset(req.data)?;
    data.check_against(&robot, req.data)
        .map_err(|e| Malformed(e.to_string()))?;
    let selection = match (req.train, req.split_column) {
        (Some(_), true) => {
            return Err(Malformed("give either --train or --split-column, not both".into()).into())
        }
        (Some(ids), false) => TrainSelection::Trials(
            ids.split(',')
                .map(|s| s.trim().to_string())
                .filter(|s| !s.is_empty())
                .collect(),
        ),
        (None, true) => TrainSelection::SplitColumn,
        (None, false) => TrainSelection::All,
    };
    let malformed = |e: IdentificationError| -> anyhow::Error {
        match e {
            IdentificationError::Start(_) | IdentificationError::NoEffect(_) => {
                anyhow::Error::new(e)
            }
            other => Malformed(format!("{}: {other}", req.data)).into(),
        }
    };
    let train = train_indices(&data, &selection).map_err(malformed)?;
    let requests = ParameterRequest::parse_list(req.fit).map_err(|e| Malformed(e.to_string()))?;
    let mut options = IdentifyOptions {
        objective: req.objective,
        ..IdentifyOptions::default()
    };
    options.lm.max_iterations = req.max_iterations;
    let fit = identify(&spec, &data, &train, &requests, &options).map_err(malformed)?;
    let fitted_arm = Robot::from_spec(&fit.spec, "fitted description")
        .map_err(anyhow::Error::new)
        .and_then(|r| Arm::from_description(r).map_err(anyhow::Error::new))
        .context("the fitted description")?;
    let report = softarm::validate(&fitted_arm, &data)?;
    let mut out = Output::stdout();
    if req.json {
        #[derive(serde::Serialize)]
        struct Out<'a> {
            fit: &'a Identification,
            converged: bool,
            validation: serde_json::Value,
        }
        let validation: serde_json::Value =
            serde_json::from_str(&crate::validate_cmd::json(&report)?)?;
        writeln!(
            out,
            "{}",
            serde_json::to_string_pretty(&Out {
                fit: &fit,
                converged: fit.converged(),
                validation,
            })?
        )?;
    } else {
        write!(out, "{}", table(&fit))?;
        writeln!(out, "\nvalidation of the fitted robot:")?;
        write!(out, "{}", crate::validate_cmd::table(&report))?;
    }
    if !fit.converged() {
        out.commit()?;
        diag!(
            "error: the fit did not converge ({} after {} steps); nothing written. \
             Try other start values in the description, bounds, fewer parameters or --max-iterations.",
            fit.termination, fit.iterations
        );
        if !fit.diagnosis.is_empty() {
            eprintln!("error: {}", fit.diagnosis);
        }
        return Ok(ExitCode::FAILURE);
    }
    // The file first: a reader of the report that closes the pipe early does not cancel it.
    if let Some(mut file) = fitted_out {
        file.write_all(fitted_toml(&fit, req).as_bytes())?;
        let name = file.name().to_string();
        file.commit()?;
        diag!("fitted description written to {name}");
    }
    out.commit()?;
    for f in &report.failures {
        diag!("validation: trial {}: {}", f.trial, f.reason);
    }
    Ok(ExitCode::SUCCESS)
}
