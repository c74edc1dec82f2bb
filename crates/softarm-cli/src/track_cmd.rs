//! `softarm track`: bounded inverse statics along a path of targets, each step warm-started from
//! the previous one, with an optional limit on the pressure change per step.

use std::path::Path;
use std::process::ExitCode;

use softarm::statics::BoundedOptions;
use softarm::statics::BoundedTarget;

use crate::batch;
use crate::bounded_cmd::{active_text, write_whole};
use crate::input::Malformed;
use crate::output::{diag, Output};
use crate::robot_cmd::load_arm;

/// Extra help of `softarm track`.
pub const TRACK_HELP: &str = "\
Input CSV: as for `softarm inverse` (pose,module,x_mm,y_mm,z_mm [loads]); each pose is one step
  of the path, in file order (loads apply to every step: those of the first step are used).
Output CSV: pose,module,p1_kpa,p2_kpa,p3_kpa,achieved_x_mm,achieved_y_mm,achieved_z_mm,
  residual_mm,active_bounds,converged,status (as `softarm inverse --bounded`). Each step starts
  from the previous step's pressures and equilibrium (one continuous solution branch); with
  --max-step-kpa no channel changes by more than that between steps. A summary (largest error,
  largest pressure step) goes to stderr; steps that did not converge make the exit status 1.";

/// `softarm track`.
pub fn run(
    robot: &str,
    path: &str,
    max_step_kpa: Option<f64>,
    out: Option<&Path>,
) -> anyhow::Result<ExitCode> {
    let output = Output::for_command(out, robot, &[path])?;
    let arm = load_arm(robot)?;
    if let Some(s) = max_step_kpa {
        if !(s.is_finite() && s > 0.0) {
            return Err(Malformed(format!(
                "--max-step-kpa {s}: must be a positive finite number"
            ))
            .into());
        }
    }
    let steps = batch::read_poses(path, ["x_mm", "y_mm", "z_mm"], arm.module_count())?;
    let Some(first) = steps.first() else {
        return Err(Malformed(format!("{path}: no step in the path")).into());
    };
    let loads = first.loads(arm.robot());
    let targets: Vec<Vec<BoundedTarget>> = steps
        .iter()
        .map(|s| {
            s.modules
                .iter()
                .enumerate()
                .map(|(n, m)| BoundedTarget::new(n, m.values.map(|v| v / 1e3)))
                .collect()
        })
        .collect();
    let options = BoundedOptions {
        max_step_pa: max_step_kpa.map(|s| s * 1e3),
        ..BoundedOptions::default()
    };
    let solutions = arm.track_path(&targets, &loads, &options)?;

    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "pose",
        "module",
        "p1_kpa",
        "p2_kpa",
        "p3_kpa",
        "achieved_x_mm",
        "achieved_y_mm",
        "achieved_z_mm",
        "residual_mm",
        "active_bounds",
        "converged",
        "status",
    ])?;
    let (mut worst, mut largest_step, mut failed) = (0.0f64, 0.0f64, 0);
    let mut previous: Option<&Vec<[f64; 3]>> = None;
    for (step, sol) in steps.iter().zip(&solutions) {
        if !sol.converged {
            failed += 1;
        }
        for n in 0..sol.pressures_pa.len() {
            let p = sol.pressures_pa[n];
            let x = sol.tracked_world_m[n];
            // Every module is targeted, so every module has a residual; an empty cell otherwise.
            let r = sol.residual_m[n];
            worst = worst.max(r.unwrap_or(0.0));
            if let Some(prev) = previous {
                for k in 0..3 {
                    largest_step = largest_step.max((p[k] - prev[n][k]).abs());
                }
            }
            let num = |v: f64| crate::fmt::f64_str(v);
            w.write_record([
                step.id.clone(),
                (n + 1).to_string(),
                num(p[0] / 1e3),
                num(p[1] / 1e3),
                num(p[2] / 1e3),
                num(x[0] * 1e3),
                num(x[1] * 1e3),
                num(x[2] * 1e3),
                r.map_or(String::new(), |r| num(r * 1e3)),
                active_text(&sol.active[n]),
                sol.converged.to_string(),
                sol.termination.to_string(),
            ])?;
        }
        previous = Some(&sol.pressures_pa);
    }
    let text = String::from_utf8(w.into_inner()?)?;
    write_whole(output, &text)?;
    diag!(
        "{} steps: largest error {:.4} mm, largest pressure step {:.4} kPa; {failed} did not converge",
        steps.len(),
        worst * 1e3,
        largest_step / 1e3
    );
    Ok(if failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
