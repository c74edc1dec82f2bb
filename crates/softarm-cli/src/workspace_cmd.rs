//! `softarm workspace`: tracked-point positions reachable with pressures within each module's
//! `[min_pressure_kpa, max_pressure_kpa]`, under gravity and an optional tip force.

use std::path::Path;
use std::process::ExitCode;

use softarm::loads::{Loads, PointForce};

use crate::bounded_cmd::write_whole;
use crate::fmt::f64_str;
use crate::input::Malformed;
use crate::output::{diag, Output};
use crate::robot_cmd::load_arm;

/// Extra help of `softarm workspace`.
pub const WORKSPACE_HELP: &str = "\
Output CSV: sample,module,p1_kpa,p2_kpa,p3_kpa,x_mm,y_mm,z_mm
  one row per (sample, module): the pressures (the corners of the pressure box first, then a
  Halton sequence over it) and the tracked point of the equilibrium they produce [mm], world
  frame. Samples whose forward statics does not converge to a stable equilibrium are left out
  (counted on stderr).
  `softarm plot workspace --robot R --workspace WS.csv --out FIG.svg` draws it.";

/// `FX,FY,FZ` \[N\].
fn parse_force(text: &str) -> Result<[f64; 3], Malformed> {
    let v: Vec<f64> = text
        .split(',')
        .map(|s| s.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| Malformed(format!("--force-n {text:?}: {e}")))?;
    match v.as_slice() {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok([*x, *y, *z]),
        _ => Err(Malformed(format!(
            "--force-n {text:?}: give three finite numbers FX,FY,FZ [N]"
        ))),
    }
}

/// `softarm workspace`.
pub fn run(
    robot: &str,
    samples: usize,
    force_n: Option<&str>,
    out: Option<&Path>,
) -> anyhow::Result<ExitCode> {
    let output = Output::for_command(out, robot, &[])?;
    let arm = load_arm(robot)?;
    if samples == 0 {
        return Err(Malformed("--samples 0: give at least one sample".into()).into());
    }
    let mut loads = Loads::none();
    if let Some(f) = force_n {
        loads.forces.push(PointForce {
            module: arm.module_count() - 1,
            point_tip_m: [0.0; 3],
            force_world_n: parse_force(f)?,
        });
    }
    let points = arm.workspace(samples, &loads)?;
    let mut text = String::with_capacity(points.len() * arm.module_count() * 100);
    text.push_str("sample,module,p1_kpa,p2_kpa,p3_kpa,x_mm,y_mm,z_mm\n");
    for (i, s) in points.iter().enumerate() {
        for (n, (p, x)) in s.pressures_pa.iter().zip(&s.tracked_world_m).enumerate() {
            let cells = [
                (i + 1).to_string(),
                (n + 1).to_string(),
                f64_str(p[0] / 1e3),
                f64_str(p[1] / 1e3),
                f64_str(p[2] / 1e3),
                f64_str(x[0] * 1e3),
                f64_str(x[1] * 1e3),
                f64_str(x[2] * 1e3),
            ];
            text.push_str(&cells.join(","));
            text.push('\n');
        }
    }
    write_whole(output, &text)?;
    diag!(
        "{} of {samples} samples converged to a stable equilibrium",
        points.len()
    );
    Ok(ExitCode::SUCCESS)
}
