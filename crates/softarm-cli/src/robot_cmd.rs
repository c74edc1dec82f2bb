//! `softarm robot list | show | check`, and the loading of robots for every command.

use std::io::Write;
use std::path::Path;
use std::process::ExitCode;

use anyhow::Context;
use softarm::statics::Arm;
use softarm::{DescriptionError, Robot, RobotSpec, SectionKind, SectionMode};

use crate::input::{read_text, Limits};
use crate::output::{diag, Output};

/// The file a robot argument names: `None` for a built-in name (which wins over a file of the
/// same name) or a path that does not exist.
pub fn robot_file(name_or_path: &str) -> Option<&Path> {
    let path = Path::new(name_or_path);
    (softarm::builtin_toml(name_or_path).is_none() && path.exists()).then_some(path)
}

/// Longest line of a TOML parser message kept (the parser quotes the offending source line).
const MESSAGE_LINE_CHARS: usize = 160;

/// A description error with every line of a parser message cut to [`MESSAGE_LINE_CHARS`].
fn shortened(e: DescriptionError) -> DescriptionError {
    match e {
        DescriptionError::Parse { origin, message } => DescriptionError::Parse {
            origin,
            message: message
                .lines()
                .map(|l| match l.char_indices().nth(MESSAGE_LINE_CHARS) {
                    Some((cut, _)) => format!("{}…", &l[..cut]),
                    None => l.to_string(),
                })
                .collect::<Vec<_>>()
                .join("\n"),
        },
        other => other,
    }
}

/// The text of a description file, read within [`Limits::DESCRIPTION`]; `None` for a built-in
/// name or a missing file (the library names those).
fn description_text(name_or_path: &str) -> anyhow::Result<Option<String>> {
    Ok(match robot_file(name_or_path) {
        Some(path) => Some(read_text(path, "robot description", Limits::DESCRIPTION)?),
        None => None,
    })
}

/// Loads a robot (built-in name or TOML file, at most 4 MiB); description errors keep their
/// type (exit 2).
pub fn load(name_or_path: &str) -> anyhow::Result<Robot> {
    Ok(match description_text(name_or_path)? {
        Some(text) => Robot::from_toml_str(&text, name_or_path).map_err(shortened)?,
        None => Robot::load(name_or_path)?,
    })
}

/// Loads a description without validating its numbers, as [`load`].
pub fn load_spec(name_or_path: &str) -> anyhow::Result<RobotSpec> {
    Ok(match description_text(name_or_path)? {
        Some(text) => RobotSpec::from_toml_str(&text, name_or_path).map_err(shortened)?,
        None => RobotSpec::load(name_or_path)?,
    })
}

/// Loads a robot and prepares it for statics.
pub fn load_arm(name_or_path: &str) -> anyhow::Result<Arm> {
    let robot = load(name_or_path)?;
    Arm::from_description(robot).with_context(|| format!("robot {name_or_path}"))
}

fn section_name(mode: SectionMode) -> &'static str {
    match mode {
        SectionMode::Closed => "closed",
        SectionMode::Chord => "chord",
        SectionMode::Auto => "auto",
    }
}

fn section_kind_name(kind: SectionKind) -> &'static str {
    match kind {
        SectionKind::Closed => "closed",
        SectionKind::Chord => "chord",
    }
}

/// `softarm robot list`: one built-in robot per line, name first.
pub fn list() -> anyhow::Result<ExitCode> {
    let mut out = Output::stdout();
    for name in softarm::builtin_names() {
        let robot = load(name)?;
        writeln!(out, "{name}\t{} module(s)", robot.modules().len())?;
    }
    out.commit()?;
    Ok(ExitCode::SUCCESS)
}

/// The resolved description as TOML (`Robot::to_spec`), then derived quantities as comments.
pub fn show_text(robot: &Robot) -> anyhow::Result<String> {
    let mut out = toml::to_string(&robot.to_spec()).context("serialising the description")?;
    out.push_str("\n# ---- derived quantities (comments; not part of the description) ----\n");
    for (n, m) in robot.modules().iter().enumerate() {
        let tip_g = m
            .tip_bodies()
            .iter()
            .fold(0.0, |a, b| a + b.mass_kg() * 1e3);
        out.push_str(&format!(
            "# module {}: section = {} (requested {}), section area = {} mm², mass = {} g, tip bodies = {} g, {} chamber(s)\n",
            n + 1,
            section_kind_name(m.section().kind()),
            section_name(robot.options().section),
            m.section().area_m2() * 1e6,
            m.mass_kg() * 1e3,
            tip_g,
            m.chambers().len(),
        ));
    }
    if robot.warnings().is_empty() {
        out.push_str("# warnings: none\n");
    } else {
        for w in robot.warnings() {
            out.push_str(&format!("# warning: {w}\n"));
        }
    }
    Ok(out)
}

/// `softarm robot show NAME|FILE`.
pub fn show(name_or_path: &str) -> anyhow::Result<ExitCode> {
    let robot = load(name_or_path)?;
    let mut out = Output::stdout();
    out.write_all(show_text(&robot)?.as_bytes())?;
    out.commit()?;
    Ok(ExitCode::SUCCESS)
}

/// `softarm robot check FILE`: "ok" plus warnings, or every problem on stderr and status 1.
pub fn check(file: &str) -> anyhow::Result<ExitCode> {
    let robot = match load(file) {
        Ok(r) => r,
        Err(e) => {
            diag!("error: {e:#}");
            return Ok(ExitCode::FAILURE);
        }
    };
    let warnings = robot.warnings().to_vec();
    if let Err(e) = Arm::from_description(robot) {
        diag!("error: {file}: {e}");
        return Ok(ExitCode::FAILURE);
    }
    let mut out = Output::stdout();
    writeln!(out, "ok")?;
    for w in &warnings {
        writeln!(out, "warning: {w}")?;
    }
    out.commit()?;
    Ok(ExitCode::SUCCESS)
}
