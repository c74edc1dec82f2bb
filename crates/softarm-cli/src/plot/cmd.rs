//! The arguments of `softarm plot …` and their dispatch.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, Subcommand};

use super::poses::{solve, Source};
use super::style::{check_width, prepare_output, save};
use super::PLOT_HELP;
use crate::energy::module_index;
use crate::output::diag;
use crate::robot_cmd::{load_arm, robot_file};

/// `softarm plot` subcommands.
#[derive(Debug, Subcommand)]
pub enum PlotCommand {
    /// The equilibrium shape in front, side, top and isometric views (backbones, chamber axes,
    /// cross-sections, tip bodies, tracked points, gravity); several poses overlay.
    #[command(after_help = PLOT_HELP)]
    Shape(ShapeArgs),
    /// A module's initial and deformed cross-section (Rivlin's map) with the strain-energy
    /// density (E/6)(I1 − 3) as a colour map.
    #[command(after_help = PLOT_HELP)]
    Section(SectionArgs),
    /// Free-chamber pressure–stretch curve of one chamber, braided and simplified.
    #[command(after_help = PLOT_HELP)]
    Actuator(ActuatorArgs),
    /// Measured versus predicted pressures per trial and channel, and tip position errors.
    #[command(after_help = PLOT_HELP)]
    Validation(ValidationArgs),
    /// The reachable tracked points of a `softarm workspace` CSV in the front, side and top
    /// views, coloured by module.
    #[command(after_help = PLOT_HELP)]
    Workspace(WorkspaceArgs),
}

/// `softarm plot workspace`.
#[derive(Debug, Args)]
pub struct WorkspaceArgs {
    /// The robot's name for the title (a built-in name or TOML file).
    #[arg(long)]
    pub robot: String,
    /// The CSV of `softarm workspace`.
    #[arg(long, value_name = "WS.csv")]
    pub workspace: String,
    #[command(flatten)]
    pub output: Output,
}

/// Output options shared by every figure.
#[derive(Debug, Args)]
pub struct Output {
    /// Output file: .svg or .png.
    #[arg(long, value_name = "FILE.svg|FILE.png")]
    pub out: PathBuf,
    /// Figure width [px] (PNG pixels; SVG user units).
    #[arg(long = "width-px", default_value_t = 1000)]
    pub width_px: u32,
}

/// Poses to draw: exactly one of the two files.
#[derive(Debug, Args)]
#[group(required = true, multiple = false)]
pub struct PoseFile {
    /// CSV of channel pressures (columns of `softarm forward`): forward statics.
    #[arg(long, value_name = "P.csv")]
    pub pressures: Option<String>,
    /// CSV of tracked-point positions (columns of `softarm inverse`): inverse statics.
    #[arg(long, value_name = "X.csv")]
    pub poses: Option<String>,
}

impl PoseFile {
    fn source(&self) -> Source<'_> {
        match (&self.pressures, &self.poses) {
            (Some(p), _) => Source::Pressures(p),
            (None, Some(x)) => Source::Poses(x),
            (None, None) => unreachable!("clap requires one of --pressures, --poses"),
        }
    }
}

/// `softarm plot shape`.
#[derive(Debug, Args)]
pub struct ShapeArgs {
    /// Built-in robot name or TOML file.
    #[arg(long)]
    pub robot: String,
    #[command(flatten)]
    pub file: PoseFile,
    /// Pose id to draw (repeatable); default: every pose of the file.
    #[arg(long = "pose", value_name = "ID")]
    pub pose: Vec<String>,
    #[command(flatten)]
    pub output: Output,
}

/// `softarm plot section`.
#[derive(Debug, Args)]
pub struct SectionArgs {
    /// Built-in robot name or TOML file.
    #[arg(long)]
    pub robot: String,
    /// Module number, from 1 at the base.
    #[arg(long)]
    pub module: usize,
    #[command(flatten)]
    pub file: PoseFile,
    /// Pose id; default: the first pose of the file.
    #[arg(long = "pose", value_name = "ID")]
    pub pose: Option<String>,
    #[command(flatten)]
    pub output: Output,
}

/// `softarm plot actuator`.
#[derive(Debug, Args)]
pub struct ActuatorArgs {
    /// Built-in robot name or TOML file.
    #[arg(long)]
    pub robot: String,
    /// Module number, from 1 at the base.
    #[arg(long)]
    pub module: usize,
    /// Chamber number within the module, from 1.
    #[arg(long)]
    pub chamber: usize,
    /// Axial stretches λ1 as FIRST:LAST:STEP (LAST included).
    #[arg(long, default_value = "1.0:1.6:0.01")]
    pub stretch: String,
    #[command(flatten)]
    pub output: Output,
}

/// `softarm plot validation`.
#[derive(Debug, Args)]
pub struct ValidationArgs {
    /// Built-in robot name or TOML file (e.g. a fitted description).
    #[arg(long)]
    pub robot: String,
    /// The data set (tidy CSV of `softarm validate`).
    #[arg(long, value_name = "DATA.csv")]
    pub data: String,
    /// Extra caption line(s) under the figure (repeatable), e.g. the data's provenance.
    #[arg(long, value_name = "TEXT")]
    pub caption: Vec<String>,
    #[command(flatten)]
    pub output: Output,
}

/// Runs one `softarm plot` command.
pub fn run(command: PlotCommand) -> anyhow::Result<ExitCode> {
    let out = match &command {
        PlotCommand::Shape(a) => &a.output,
        PlotCommand::Section(a) => &a.output,
        PlotCommand::Actuator(a) => &a.output,
        PlotCommand::Validation(a) => &a.output,
        PlotCommand::Workspace(a) => &a.output,
    };
    let width = check_width(out.width_px)?;
    let (robot, file) = match &command {
        PlotCommand::Shape(a) => (&a.robot, Some(a.file.source().file())),
        PlotCommand::Section(a) => (&a.robot, Some(a.file.source().file())),
        PlotCommand::Actuator(a) => (&a.robot, None),
        PlotCommand::Validation(a) => (&a.robot, Some(a.data.as_str())),
        PlotCommand::Workspace(a) => (&a.robot, Some(a.workspace.as_str())),
    };
    let inputs: Vec<&Path> = robot_file(robot)
        .into_iter()
        .chain(file.map(Path::new))
        .collect();
    // A bad path (or one of the inputs) fails before any computation.
    let file_out = prepare_output(&out.out, &inputs)?;
    match &command {
        PlotCommand::Shape(a) => {
            let arm = load_arm(&a.robot)?;
            let solved = solve(&arm, a.file.source(), &a.pose, false)?;
            let fig = super::shape::ShapeFigure::new(arm.robot(), &a.robot, &solved)?;
            save(&fig, file_out, &out.out, width)?;
        }
        PlotCommand::Section(a) => {
            let arm = load_arm(&a.robot)?;
            let n = module_index(&a.robot, a.module, arm.module_count())?;
            let ids: Vec<String> = a.pose.iter().cloned().collect();
            let mut solved = solve(&arm, a.file.source(), &ids, true)?;
            if a.pose.is_none() {
                diag!(
                    "drawing the first pose, {} (--pose ID picks another)",
                    solved[0].id
                );
            }
            let pose = solved.swap_remove(0);
            let fig = super::section::SectionFigure::new(arm.robot(), &a.robot, n, &pose)?;
            save(&fig, file_out, &out.out, width)?;
        }
        PlotCommand::Actuator(a) => {
            let fig =
                super::actuator::ActuatorFigure::new(&a.robot, a.module, a.chamber, &a.stretch)?;
            save(&fig, file_out, &out.out, width)?;
        }
        PlotCommand::Validation(a) => {
            let fig = super::validation::ValidationFigure::new(&a.robot, &a.data, &a.caption)?;
            save(&fig, file_out, &out.out, width)?;
        }
        PlotCommand::Workspace(a) => {
            let fig = super::workspace::WorkspaceFigure::from_csv(&a.robot, &a.workspace)?;
            save(&fig, file_out, &out.out, width)?;
        }
    }
    diag!("wrote {}", out.out.display());
    Ok(ExitCode::SUCCESS)
}
