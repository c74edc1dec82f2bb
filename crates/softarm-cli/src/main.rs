//! `softarm`: the command-line tool over the softarm library (statics of pneumatic soft
//! continuum manipulators). A thin layer: argument parsing and dispatch here, one module per
//! command family, the CSV streaming engine in [`batch`].
//!
//! Exit status: 0 success; 1 a computation failed (a pose outside the model's domain, a forward
//! solve that did not converge, `robot check` finding problems); 2 malformed input (a robot
//! description, a CSV file, an argument).

mod actuator;
mod batch;
mod energy;
mod fmt;
mod input;
mod robot_cmd;
mod statics_cmd;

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
#[command(after_help = statics_cmd::INVERSE_HELP)]
struct InverseArgs {
    /// Built-in robot name or TOML file.
    #[arg(long)]
    robot: String,
    /// CSV of poses (`-` = standard input).
    #[arg(long, value_name = "POSES.csv")]
    poses: String,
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
        Command::Inverse(a) => {
            statics_cmd::inverse(&a.robot, &a.poses, a.output.out.as_deref(), a.output.json)
        }
        Command::Forward(a) => statics_cmd::forward(
            &a.robot,
            &a.pressures,
            a.output.out.as_deref(),
            a.output.json,
        ),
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
            eprintln!("error: {e:#}");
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
