//! `softarm inverse --bounded` (pressures within each module's `[min_pressure_kpa,
//! max_pressure_kpa]` whose equilibrium comes closest to the targets) and `softarm jacobian`
//! (`dX/dp` and the compliance `dX/dF` at the equilibrium of given pressures), over the CSV
//! batches of [`crate::batch`].

use std::io::Write;
use std::path::Path;
use std::process::ExitCode;

use softarm::statics::{
    ActiveBound, Arm, BoundedOptions, BoundedTarget, ControlError, ForwardOptions,
};

use crate::batch::{self, Cell, Job, PoseIn, PoseOut};
use crate::output::{diag, Output};
use crate::robot_cmd::load_arm;

/// Extra help of `softarm inverse --bounded`.
pub const BOUNDED_HELP: &str = "\
With --bounded the output columns are
  pose,module,p1_kpa,p2_kpa,p3_kpa,achieved_x_mm,achieved_y_mm,achieved_z_mm,residual_mm,
  active_bounds,converged,status
  p: pressures within min_pressure_kpa..max_pressure_kpa of the module whose equilibrium brings
  the tracked points closest to the targets (least squares over all modules; the exact inverse
  when that is within the bounds); achieved: the tracked point of that equilibrium [mm];
  residual_mm: its distance from the target; active_bounds: the channels at a bound, e.g.
  \"p1=min p3=max\" (empty: none); status: exact (the exact inverse), reached, nearest (the
  closest reachable point: a first-order optimum), or why the solver stopped. Poses whose solver
  did not converge are counted on stderr and make the exit status 1.";

/// Bounded inverse statics of one pose per row group.
struct BoundedInverse {
    arm: Arm,
}

const BOUNDED_COLUMNS: &[&str] = &[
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
];

/// `p1=min p3=max`: the channels of one module at a bound.
pub fn active_text(active: &[ActiveBound; 3]) -> String {
    active
        .iter()
        .enumerate()
        .filter_map(|(k, a)| match a {
            ActiveBound::Free => None,
            ActiveBound::Lower => Some(format!("p{}=min", k + 1)),
            ActiveBound::Upper => Some(format!("p{}=max", k + 1)),
        })
        .collect::<Vec<_>>()
        .join(" ")
}

fn failed(n_modules: usize, e: &ControlError) -> PoseOut {
    let mut row = vec![Cell::Empty; BOUNDED_COLUMNS.len()];
    row[8] = Cell::Bool(false);
    row[9] = Cell::Text(e.to_string());
    PoseOut {
        rows: vec![row; n_modules],
        failure: Some("with invalid input".into()),
        note: None,
    }
}

impl Job for BoundedInverse {
    fn input_columns(&self) -> [&'static str; 3] {
        ["x_mm", "y_mm", "z_mm"]
    }

    fn output_columns(&self) -> &'static [&'static str] {
        BOUNDED_COLUMNS
    }

    fn module_count(&self) -> usize {
        self.arm.module_count()
    }

    fn compute(&self, pose: &PoseIn) -> PoseOut {
        let targets: Vec<BoundedTarget> = pose
            .modules
            .iter()
            .enumerate()
            .map(|(n, m)| BoundedTarget::new(n, m.values.map(|v| v / 1e3)))
            .collect();
        match self.arm.bounded_inverse_statics(
            &targets,
            &pose.loads(self.arm.robot()),
            &BoundedOptions::default(),
        ) {
            Ok(sol) => PoseOut {
                rows: (0..sol.pressures_pa.len())
                    .map(|n| {
                        let p = sol.pressures_pa[n];
                        let x = sol.tracked_world_m[n];
                        vec![
                            Cell::Num(p[0] / 1e3),
                            Cell::Num(p[1] / 1e3),
                            Cell::Num(p[2] / 1e3),
                            Cell::Num(x[0] * 1e3),
                            Cell::Num(x[1] * 1e3),
                            Cell::Num(x[2] * 1e3),
                            sol.residual_m[n].map_or(Cell::Empty, |r| Cell::Num(r * 1e3)),
                            Cell::Text(active_text(&sol.active[n])),
                            Cell::Bool(sol.converged),
                            Cell::Text(sol.termination.to_string()),
                        ]
                    })
                    .collect(),
                failure: (!sol.converged).then(|| format!("not converged ({})", sol.termination)),
                note: sol
                    .active
                    .iter()
                    .flatten()
                    .any(|a| *a != ActiveBound::Free)
                    .then_some("held at a pressure bound"),
            },
            Err(e) => failed(pose.modules.len(), &e),
        }
    }
}

/// `softarm inverse --bounded`.
pub fn inverse_bounded(
    robot: &str,
    poses: &str,
    out: Option<&Path>,
    json: bool,
) -> anyhow::Result<ExitCode> {
    let output = Output::for_command(out, robot, &[poses])?;
    let job = BoundedInverse {
        arm: load_arm(robot)?,
    };
    Ok(batch::run(&job, poses, output, json)?.report())
}

/// Extra help of `softarm jacobian`.
pub const JACOBIAN_HELP: &str = "\
Input CSV: as for `softarm forward` (pose,module,p1_kpa,p2_kpa,p3_kpa [loads]).
Output: a JSON array, one object per pose:
  {\"pose\", \"converged\", \"status\", \"tracked_mm\": [[x,y,z] per module],
   \"dx_dp_mm_per_kpa\": 3N rows (x,y,z of module 1, then module 2, …) × 3N columns (p1..p3 of
   module 1, …), \"dx_df_mm_per_n\": 3N rows × 3 columns (a world-frame force at the last module's
   tip)}
  exact derivatives of the equilibrium by implicit differentiation (K dQ/dp = A, K dQ/dF = J_Fᵀ).
  A pose whose forward statics does not converge has null matrices and makes the exit status 1.";

/// `softarm jacobian`.
pub fn jacobian(robot: &str, pressures: &str, out: Option<&Path>) -> anyhow::Result<ExitCode> {
    let output = Output::for_command(out, robot, &[pressures])?;
    let arm = load_arm(robot)?;
    let n = arm.module_count();
    let poses = batch::read_poses(pressures, ["p1_kpa", "p2_kpa", "p3_kpa"], n)?;
    let mut rows = Vec::with_capacity(poses.len());
    let mut failed = 0;
    for pose in &poses {
        let p: Vec<[f64; 3]> = pose
            .modules
            .iter()
            .map(|m| m.values.map(|v| v * 1e3))
            .collect();
        let solved = arm
            .jacobians_at_pressures(
                &p,
                &pose.loads(arm.robot()),
                &ForwardOptions::default(),
                n - 1,
            )
            .map_err(|e| e.to_string())
            .and_then(|j| {
                // JSON has no NaN: a non-finite derivative (a singular stiffness) is a failed
                // pose, not a silent `null` inside a matrix.
                let finite = j.tracked_world_m.iter().flatten().all(|v| v.is_finite())
                    && j.dx_dp.iter().all(|v| v.is_finite())
                    && j.dx_df.iter().all(|v| v.is_finite());
                if finite {
                    Ok(j)
                } else {
                    Err("a derivative is not finite (singular stiffness)".to_string())
                }
            });
        let value = match solved {
            Ok(j) => {
                serde_json::json!({
                    "pose": pose.id,
                    "converged": true,
                    "status": "",
                    "tracked_mm": j.tracked_world_m.iter().map(|x| x.map(|v| v * 1e3)).collect::<Vec<_>>(),
                    // m/Pa → mm/kPa: ×1e6; m/N → mm/N: ×1e3.
                    "dx_dp_mm_per_kpa": matrix(&j.dx_dp, 3 * n, 3 * n, 1e6),
                    "dx_df_mm_per_n": matrix(&j.dx_df, 3 * n, 3, 1e3),
                })
            }
            Err(e) => {
                failed += 1;
                serde_json::json!({
                    "pose": pose.id,
                    "converged": false,
                    "status": e,
                    "tracked_mm": null,
                    "dx_dp_mm_per_kpa": null,
                    "dx_df_mm_per_n": null,
                })
            }
        };
        rows.push(value);
    }
    let text = serde_json::to_string_pretty(&rows)? + "\n";
    write_whole(output, &text)?;
    diag!("{failed} of {} poses failed", poses.len());
    Ok(if failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// The rows of a matrix, each entry times `scale`.
fn matrix<M: std::ops::Index<(usize, usize), Output = f64>>(
    m: &M,
    rows: usize,
    cols: usize,
    scale: f64,
) -> Vec<Vec<f64>> {
    (0..rows)
        .map(|r| (0..cols).map(|c| m[(r, c)] * scale).collect())
        .collect()
}

/// Writes `text` to `output` whole or not at all.
pub fn write_whole(mut output: Output, text: &str) -> anyhow::Result<()> {
    output.write_all(text.as_bytes())?;
    output.commit()
}
