//! `softarm robot list | show | check`.

use std::process::ExitCode;

use anyhow::Context;
use softarm::statics::Arm;
use softarm::{Robot, SectionMode};

/// Loads a robot (built-in name or TOML file); description errors keep their type (exit 2).
pub fn load(name_or_path: &str) -> anyhow::Result<Robot> {
    Ok(Robot::load(name_or_path)?)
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

/// `softarm robot list`: one built-in robot per line, name first.
pub fn list() -> anyhow::Result<ExitCode> {
    for name in softarm::builtin_names() {
        let robot = load(name)?;
        println!("{name}\t{} module(s)", robot.modules.len());
    }
    Ok(ExitCode::SUCCESS)
}

/// The resolved description as TOML (`Robot::to_spec`), then derived quantities as comments.
pub fn show_text(robot: &Robot) -> anyhow::Result<String> {
    let mut out = toml::to_string(&robot.to_spec()).context("serialising the description")?;
    out.push_str("\n# ---- derived quantities (comments; not part of the description) ----\n");
    for (n, m) in robot.modules.iter().enumerate() {
        let tip_g = m.tip_bodies.iter().fold(0.0, |a, b| a + b.mass_kg * 1e3);
        out.push_str(&format!(
            "# module {}: section = {} (requested {}), section area = {} mm², mass = {} g, tip bodies = {} g, {} chamber(s)\n",
            n + 1,
            section_name(m.section.mode),
            section_name(robot.options.section),
            m.section.area_m2 * 1e6,
            m.mass_kg * 1e3,
            tip_g,
            m.chambers.len(),
        ));
    }
    if robot.warnings.is_empty() {
        out.push_str("# warnings: none\n");
    } else {
        for w in &robot.warnings {
            out.push_str(&format!("# warning: {w}\n"));
        }
    }
    Ok(out)
}

/// `softarm robot show NAME|FILE`.
pub fn show(name_or_path: &str) -> anyhow::Result<ExitCode> {
    let robot = load(name_or_path)?;
    print!("{}", show_text(&robot)?);
    Ok(ExitCode::SUCCESS)
}

/// `softarm robot check FILE`: "ok" plus warnings, or every problem on stderr and status 1.
pub fn check(file: &str) -> anyhow::Result<ExitCode> {
    let robot = match Robot::load(file) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(ExitCode::FAILURE);
        }
    };
    let warnings = robot.warnings.clone();
    if let Err(e) = Arm::from_description(robot) {
        eprintln!("error: {file}: {e}");
        return Ok(ExitCode::FAILURE);
    }
    println!("ok");
    for w in &warnings {
        println!("warning: {w}");
    }
    Ok(ExitCode::SUCCESS)
}
