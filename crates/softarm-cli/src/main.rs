//! `softarm`: the command-line tool over the softarm library (statics of pneumatic soft
//! continuum manipulators). A thin layer: argument parsing and dispatch here, one module per
//! command family, the CSV streaming engine in [`batch`].
//!
//! Exit status: 0 success; 1 a computation failed (a pose outside the model's domain, a forward
//! solve that did not converge, `robot check` finding problems); 2 malformed input (a robot
//! description, a CSV file, an argument).

use softarm_cli::{
    actuator, bounded_cmd, energy, identify_cmd, import_cmd, input, plot, robot_cmd, serve,
    statics_cmd, track_cmd, validate_cmd, workspace_cmd,
};

use std::io::Write as _;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};

const EXIT_STATUS: &str = "\
Exit status: 0 success; 1 a computation failed (a pose outside the model's domain, a forward \
solve that did not converge, `robot check` found problems); 2 malformed input (robot \
description, CSV file, argument).

Robots: a built-in name (`softarm robot list`) or a TOML file path.";

#[derive(Debug, Parser)]
#[command(
    name = "softarm",
    version,
    about = "Statics of pneumatic soft continuum manipulators (STIFF-FLOP): energies, actuator curves, inverse and forward statics",
    after_help = EXIT_STATUS
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Built-in robots and robot description files.
    #[command(subcommand)]
    Robot(RobotCommand),
    /// Energies, volumes and elastic forces of one module at a (κ, φ, l) pose.
    #[command(allow_negative_numbers = true)]
    Energy(EnergyArgs),
    /// Free-chamber pressure curve p(λ) of one chamber, braided and simplified (λ2 = 1) models.
    #[command(allow_negative_numbers = true)]
    Actuator(ActuatorArgs),
    /// Inverse statics of a CSV of poses: tracked-point positions → channel pressures.
    Inverse(InverseArgs),
    /// Forward statics of a CSV of channel pressures → equilibrium poses.
    Forward(ForwardArgs),
    /// Exact Jacobians at the equilibrium of each pressure set: tracked points against the
    /// channel pressures (dX/dp) and against a tip force (compliance dX/dF), as JSON.
    Jacobian(JacobianArgs),
    /// Bounded inverse statics along a path of targets (warm-started, optional pressure-step
    /// limit): pressures a real arm can take, and the path it achieves.
    Track(TrackArgs),
    /// The workspace: tracked points reachable with pressures within the bounds (CSV).
    Workspace(WorkspaceArgs),
    /// Import measured logs into the tidy data set (trial,module,x_mm,…,p1_kpa,…).
    #[command(subcommand, after_help = import_cmd::ACKNOWLEDGEMENT)]
    Import(ImportCommand),
    /// Errors of a robot on a measured data set: pressures (inverse statics) and tip positions
    /// (forward statics), per module, train/test/all.
    Validate(ValidateArgs),
    /// Figures as SVG or PNG: the arm's shape, a deformed cross-section, actuator curves,
    /// validation charts.
    #[command(subcommand)]
    Plot(plot::cmd::PlotCommand),
    /// Live browser viewer with a JSON API: move the pressures, drag the tip, see the arm
    /// (docs/api.md).
    Serve(ServeArgs),
    /// Fit description fields (E, twist, tracked point, …) to a measured data set by
    /// Levenberg–Marquardt; report values with uncertainties and validate the fitted robot.
    Identify(IdentifyArgs),
}

#[derive(Debug, Args)]
#[command(after_help = identify_cmd::IDENTIFY_HELP)]
struct IdentifyArgs {
    /// Built-in robot name or TOML file: the start values.
    #[arg(long)]
    robot: String,
    /// The data set (tidy CSV, as for `softarm validate`).
    #[arg(long, value_name = "DATA.csv")]
    data: String,
    /// Fields to fit, comma-separated: FIELD[@N|@each][=LOW:HIGH] (see below).
    #[arg(long, value_name = "FIELDS")]
    fit: String,
    /// What to match: measured pressures (inverse statics) or positions (forward statics).
    #[arg(long, value_enum, default_value = "pressure")]
    objective: ObjectiveArg,
    /// Train trial ids, comma-separated (default: every trial).
    #[arg(long, value_name = "IDS")]
    train: Option<String>,
    /// Train on the trials whose `split` is `train`.
    #[arg(long)]
    split_column: bool,
    /// Write the fitted description (TOML) here.
    #[arg(long, value_name = "FITTED.toml")]
    out: Option<String>,
    /// Print the fit and its validation as JSON.
    #[arg(long)]
    json: bool,
    /// Solver iteration limit.
    #[arg(long, default_value_t = 100)]
    max_iterations: usize,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum ObjectiveArg {
    Pressure,
    Position,
}

#[derive(Debug, Args)]
struct ServeArgs {
    /// Robot shown first: a built-in name or a TOML file (the page can switch).
    #[arg(long, default_value = "stiff-flop-2016")]
    robot: String,
    /// TCP port (0 = any free port; the URL is printed).
    #[arg(long, default_value_t = 8080)]
    port: u16,
    /// Interface to listen on. Only loopback by default: the viewer has no authentication.
    #[arg(long, default_value = "127.0.0.1")]
    bind: String,
}

#[derive(Debug, Subcommand)]
enum ImportCommand {
    /// A STIFF-FLOP tracker log (the columns of data/stiff-flop-noload.csv). This product
    /// includes software developed by the S.M.Hadi Sadati.
    #[command(name = "stiff-flop-log", after_help = import_cmd::STIFF_FLOP_HELP)]
    StiffFlopLog(StiffFlopLogArgs),
}

#[derive(Debug, Args)]
struct StiffFlopLogArgs {
    /// The log (CSV).
    log: PathBuf,
    /// Instants to average around [s], comma-separated (e.g. 8.7,15.15); default: detect steady
    /// plateaus.
    #[arg(long, value_name = "T1,T2,…")]
    at: Option<String>,
    /// Averaging window [s]: samples with |t − instant| ≤ window/2; also the minimum duration of
    /// a steady plateau.
    #[arg(long = "window-s", default_value_t = 0.5)]
    window_s: f64,
    /// Write the data set to FILE instead of standard output.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Tip coil offset in the tip frame, model axes [mm] (the repository's processing:
    /// 14.514,0,0; 0,0,0 keeps the coil itself).
    #[arg(
        long = "coil-offset-mm",
        value_name = "X,Y,Z",
        default_value = "14.514,0,0",
        allow_hyphen_values = true
    )]
    coil_offset_mm: String,
    /// Place the first sample (t = 0) at this world point [mm] and keep displacements from it
    /// (e.g. 0,58.5,0: module length 44 mm + force sensor 14.5 mm on the axis); default: absolute
    /// tip − base coil positions.
    #[arg(
        long = "rest-point-mm",
        value_name = "X,Y,Z",
        allow_hyphen_values = true
    )]
    rest_point_mm: Option<String>,
    /// Length of the force/torque sensor and mount beyond the module's tip [mm]: the measured
    /// force acts at its far end, (0, L, 0) in the module's tip frame (written to the
    /// load_point_x_mm..load_point_z_mm columns); 0 puts it at the module's tip.
    #[arg(long = "sensor-length-mm", default_value_t = 14.5, value_name = "L")]
    sensor_length_mm: f64,
    /// Clock of the averaging window: `logged` (time_s as written) or `running-sum` (t_k =
    /// t_(k−1) + period, the clock that reproduces the published equilibria's 10-sample windows).
    #[arg(long, default_value = "logged", value_name = "CLOCK")]
    clock: String,
    /// Split column: `alternate` (odd trials train, even trials test) or `none`.
    #[arg(long, default_value = "alternate", value_name = "RULE")]
    split: String,
    /// Steady-state detection: largest range of each pressure over the window [kPa].
    #[arg(long = "tol-kpa", default_value_t = 2.0)]
    tol_kpa: f64,
    /// Steady-state detection: largest range of each tip coordinate over the window [mm].
    #[arg(long = "tol-mm", default_value_t = 1.0)]
    tol_mm: f64,
}

#[derive(Debug, Args)]
#[command(after_help = validate_cmd::VALIDATE_HELP)]
struct ValidateArgs {
    /// Built-in robot name or TOML file (e.g. a fitted description).
    #[arg(long)]
    robot: String,
    /// The data set (tidy CSV).
    #[arg(long, value_name = "DATA.csv")]
    data: String,
    /// Print a JSON object {train, test, all} instead of a table.
    #[arg(long)]
    json: bool,
    /// Also give every trial's errors with its number of pressurised channels and the magnitude
    /// of its measured force (a second table; with --json a "trials" list).
    #[arg(long)]
    trials: bool,
}

#[derive(Debug, Subcommand)]
enum RobotCommand {
    /// List the built-in robots (name, number of modules).
    List,
    /// Print the resolved description as TOML, then derived quantities and warnings as comments.
    Show {
        /// Built-in name or TOML file.
        robot: String,
    },
    /// Validate a description: "ok" (and warnings), or every problem and exit status 1.
    Check {
        /// TOML file (or built-in name).
        file: String,
    },
}

#[derive(Debug, Args)]
struct EnergyArgs {
    /// Built-in robot name or TOML file.
    #[arg(long)]
    robot: String,
    /// Module number, from 1 at the base.
    #[arg(long)]
    module: usize,
    /// Curvature κ \[1/m\] (≥ 0; φ gives the direction).
    #[arg(long = "kappa-per-m")]
    kappa_per_m: f64,
    /// Bending direction φ \[deg\] about the module's +y axis.
    #[arg(long = "phi-deg")]
    phi_deg: f64,
    /// Arc length l \[mm\] of the module axis.
    #[arg(long = "length-mm")]
    length_mm: f64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct ActuatorArgs {
    /// Built-in robot name or TOML file.
    #[arg(long)]
    robot: String,
    /// Module number, from 1 at the base.
    #[arg(long)]
    module: usize,
    /// Chamber number within the module, from 1 (the order of `softarm robot show`).
    #[arg(long)]
    chamber: usize,
    /// Axial stretches λ1 as FIRST:LAST:STEP (LAST included), e.g. 1.0:1.5:0.05.
    #[arg(long, default_value = "1.0:1.5:0.05")]
    stretch: String,
    /// Print a JSON array of rows instead of a table.
    #[arg(long)]
    json: bool,
}

/// Options shared by the two batch commands.
#[derive(Debug, Args)]
struct BatchOutput {
    /// Write the results to FILE instead of standard output.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Write a JSON array of row objects instead of CSV.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
#[command(after_help = format!("{}\n\n{}", statics_cmd::INVERSE_HELP, bounded_cmd::BOUNDED_HELP))]
struct InverseArgs {
    /// Built-in robot name or TOML file.
    #[arg(long)]
    robot: String,
    /// CSV of poses (`-` = standard input).
    #[arg(long, value_name = "POSES.csv")]
    poses: String,
    /// Pressures within each module's min/max_pressure_kpa whose equilibrium comes closest to
    /// the targets (other output columns: see below).
    #[arg(long)]
    bounded: bool,
    #[command(flatten)]
    output: BatchOutput,
}

#[derive(Debug, Args)]
#[command(after_help = statics_cmd::FORWARD_HELP)]
struct ForwardArgs {
    /// Built-in robot name or TOML file.
    #[arg(long)]
    robot: String,
    /// CSV of channel pressures (`-` = standard input).
    #[arg(long, value_name = "PRESSURES.csv")]
    pressures: String,
    #[command(flatten)]
    output: BatchOutput,
}

#[derive(Debug, Args)]
#[command(after_help = bounded_cmd::JACOBIAN_HELP)]
struct JacobianArgs {
    /// Built-in robot name or TOML file.
    #[arg(long)]
    robot: String,
    /// CSV of channel pressures (`-` = standard input).
    #[arg(long, value_name = "PRESSURES.csv")]
    pressures: String,
    /// Write the JSON to FILE instead of standard output.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
}

#[derive(Debug, Args)]
#[command(after_help = track_cmd::TRACK_HELP)]
struct TrackArgs {
    /// Built-in robot name or TOML file.
    #[arg(long)]
    robot: String,
    /// CSV of targets, one pose per step (`-` = standard input).
    #[arg(long, value_name = "PATH.csv")]
    path: String,
    /// Largest change of any channel pressure between steps [kPa].
    #[arg(long = "max-step-kpa", value_name = "KPA", allow_hyphen_values = true)]
    max_step_kpa: Option<f64>,
    /// Write the results to FILE instead of standard output.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
}

#[derive(Debug, Args)]
#[command(after_help = workspace_cmd::WORKSPACE_HELP)]
struct WorkspaceArgs {
    /// Built-in robot name or TOML file.
    #[arg(long)]
    robot: String,
    /// Number of pressure samples.
    #[arg(long, default_value_t = 10_000)]
    samples: usize,
    /// A force on the last module's tip, world frame [N].
    #[arg(long = "force-n", value_name = "FX,FY,FZ", allow_hyphen_values = true)]
    force_n: Option<String>,
    /// Write the CSV to FILE instead of standard output.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
}

fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Robot(RobotCommand::List) => robot_cmd::list(),
        Command::Robot(RobotCommand::Show { robot }) => robot_cmd::show(&robot),
        Command::Robot(RobotCommand::Check { file }) => robot_cmd::check(&file),
        Command::Energy(a) => energy::run(&energy::Request {
            robot: &a.robot,
            module: a.module,
            kappa_per_m: a.kappa_per_m,
            phi_deg: a.phi_deg,
            length_mm: a.length_mm,
            json: a.json,
        }),
        Command::Actuator(a) => actuator::run(&a.robot, a.module, a.chamber, &a.stretch, a.json),
        Command::Inverse(a) if a.bounded => {
            bounded_cmd::inverse_bounded(&a.robot, &a.poses, a.output.out.as_deref(), a.output.json)
        }
        Command::Inverse(a) => {
            statics_cmd::inverse(&a.robot, &a.poses, a.output.out.as_deref(), a.output.json)
        }
        Command::Workspace(a) => {
            workspace_cmd::run(&a.robot, a.samples, a.force_n.as_deref(), a.out.as_deref())
        }
        Command::Track(a) => track_cmd::run(&a.robot, &a.path, a.max_step_kpa, a.out.as_deref()),
        Command::Jacobian(a) => bounded_cmd::jacobian(&a.robot, &a.pressures, a.out.as_deref()),
        Command::Forward(a) => statics_cmd::forward(
            &a.robot,
            &a.pressures,
            a.output.out.as_deref(),
            a.output.json,
        ),
        Command::Import(ImportCommand::StiffFlopLog(a)) => {
            import_cmd::stiff_flop_log(&import_cmd::Request {
                log: &a.log,
                at: a.at.as_deref(),
                window_s: a.window_s,
                out: a.out.as_deref(),
                coil_offset_mm: &a.coil_offset_mm,
                rest_point_mm: a.rest_point_mm.as_deref(),
                sensor_length_mm: a.sensor_length_mm,
                clock: &a.clock,
                split: &a.split,
                tol_kpa: a.tol_kpa,
                tol_mm: a.tol_mm,
            })
        }
        Command::Validate(a) => validate_cmd::run(&a.robot, &a.data, a.json, a.trials),
        Command::Identify(a) => identify_cmd::run(&identify_cmd::Request {
            robot: &a.robot,
            data: &a.data,
            fit: &a.fit,
            objective: match a.objective {
                ObjectiveArg::Pressure => softarm::identification::Objective::Pressure,
                ObjectiveArg::Position => softarm::identification::Objective::Position,
            },
            train: a.train.as_deref(),
            split_column: a.split_column,
            out: a.out.as_deref(),
            json: a.json,
            max_iterations: a.max_iterations,
        }),
        Command::Plot(c) => plot::cmd::run(c),
        Command::Serve(a) => serve::run(&serve::Options {
            robot: &a.robot,
            bind: &a.bind,
            port: a.port,
        }),
    }
}

/// Malformed input (a description, a CSV, an argument) exits with 2, anything else with 1.
fn exit_status(e: &anyhow::Error) -> u8 {
    let malformed = e
        .chain()
        .any(|c| c.is::<input::Malformed>() || c.is::<softarm::DescriptionError>());
    if malformed {
        2
    } else {
        1
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        // A closed pipe (`softarm … | head`) is the reader's choice, not a failure.
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            // A closed or full stderr loses the message; the status still says it.
            let _ = writeln!(std::io::stderr(), "error: {e:#}");
            ExitCode::from(exit_status(&e))
        }
    }
}

/// True when the error chain holds an I/O error of kind `BrokenPipe`.
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>().is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
            || c.downcast_ref::<csv::Error>().is_some_and(|ce| matches!(ce.kind(), csv::ErrorKind::Io(io) if io.kind() == std::io::ErrorKind::BrokenPipe))
    })
}
