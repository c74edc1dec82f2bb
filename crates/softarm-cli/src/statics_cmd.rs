//! `softarm inverse` and `softarm forward`: the statics of MODEL.md §6 over CSV batches
//! (see [`crate::batch`] for the input rules and the streaming).

use std::path::Path;
use std::process::ExitCode;

use softarm::statics::{Arm, ForwardOptions, StaticsError};

use crate::batch::{self, Cell, Job, PoseIn, PoseOut, Scratch};
use crate::output::Output;
use crate::robot_cmd::load_arm;

/// Extra help of `softarm inverse`.
pub const INVERSE_HELP: &str = "\
Input CSV (columns found by header name, any order, unknown columns ignored):
  pose,module,x_mm,y_mm,z_mm  [fx_n,fy_n,fz_n,mx_nmm,my_nmm,mz_nmm]
  x,y,z: world position of the module's tracked point (its tip unless the robot sets
  tracked_point_mm) [mm]; optional force [N] and moment [N·mm] on the module's tip, world frame.
  Modules numbered from 1 at the base; the rows of a pose are contiguous, one per module.
Output CSV (or --json rows with the same keys):
  pose,module,p1_kpa,p2_kpa,p3_kpa,kappa_per_m,phi_deg,length_mm,feasible,status
  feasible = every pressure within 0..max_pressure_kpa; status says why not, or why the pose
  could not be computed (outside the model's domain: empty pressures). Such poses are counted on
  stderr and make the exit status 1; infeasible but computed poses do not.";

/// Extra help of `softarm forward`.
pub const FORWARD_HELP: &str = "\
Input CSV (columns found by header name, any order, unknown columns ignored):
  pose,module,p1_kpa,p2_kpa,p3_kpa  [fx_n,fy_n,fz_n,mx_nmm,my_nmm,mz_nmm]
  p1..p3: gauge pressure of channels 1..3 [kPa]; optional force [N] and moment [N·mm] on the
  module's tip, world frame. Modules numbered from 1 at the base; the rows of a pose are
  contiguous, one per module.
Output CSV (or --json rows with the same keys):
  pose,module,x_mm,y_mm,z_mm,kappa_per_m,phi_deg,length_mm,converged,iterations,min_eigenvalue,status
  x,y,z: world position of the module's tracked point [mm]; min_eigenvalue: smallest eigenvalue
  of the stiffness in channel-length coordinates [N/m]. status: empty when converged and stable,
  \"unstable equilibrium (min eigenvalue < 0)\" (still converged), the solver's termination
  reason when not converged, with the domain condition that stopped it (e.g. a module bent
  through a full turn; the last iterate is printed), or the error. Non-converged and
  failed poses are counted on stderr and make the exit status 1.";

/// Failure category of a statics error (the summary's reason).
fn category(e: &StaticsError) -> String {
    match e {
        StaticsError::Domain(_) => "outside the model's domain".into(),
        StaticsError::SingularLayout { .. } => "with a singular pressure matrix".into(),
        StaticsError::NotFiniteResult { .. } => "with a non-finite result".into(),
        _ => "with invalid input".into(),
    }
}

/// A pose that could not be computed: empty cells, `flag` false, the message as status.
fn failed_rows(n_modules: usize, n_cols: usize, flag_col: usize, e: &StaticsError) -> PoseOut {
    let mut row = vec![Cell::Empty; n_cols];
    row[flag_col] = Cell::Bool(false);
    row[n_cols - 1] = Cell::Text(e.to_string());
    PoseOut {
        rows: vec![row; n_modules],
        failure: Some(category(e)),
        note: None,
    }
}

/// Inverse statics of one pose per row group.
struct Inverse {
    arm: Arm,
}

const INVERSE_COLUMNS: &[&str] = &[
    "p1_kpa",
    "p2_kpa",
    "p3_kpa",
    "kappa_per_m",
    "phi_deg",
    "length_mm",
    "feasible",
    "status",
];

impl Job for Inverse {
    fn input_columns(&self) -> [&'static str; 3] {
        ["x_mm", "y_mm", "z_mm"]
    }

    fn output_columns(&self) -> &'static [&'static str] {
        INVERSE_COLUMNS
    }

    fn module_count(&self) -> usize {
        self.arm.module_count()
    }

    fn compute(&self, pose: &PoseIn) -> PoseOut {
        let mut out = PoseOut::default();
        self.compute_into(pose, &mut Scratch::default(), &mut out);
        out
    }

    fn compute_into(&self, pose: &PoseIn, scratch: &mut Scratch, out: &mut PoseOut) {
        let points = &mut scratch.values;
        points.clear();
        points.extend(pose.modules.iter().map(|m| m.values.map(|v| v / 1e3)));
        let loads = pose.loads(self.arm.robot());
        match self
            .arm
            .inverse_statics_in(points, &loads, &mut scratch.inverse)
        {
            Ok(sol) => {
                out.note = (!sol.feasible())
                    .then_some("infeasible: a pressure below 0 or above the limit");
                out.failure = None;
                batch::fill_rows(&mut out.rows, sol.modules.len(), |n, row| {
                    let m = &sol.modules[n];
                    row.extend([
                        Cell::Num(m.pressures_pa[0] / 1e3),
                        Cell::Num(m.pressures_pa[1] / 1e3),
                        Cell::Num(m.pressures_pa[2] / 1e3),
                        Cell::Num(m.arc.kappa_per_m),
                        Cell::Num(m.arc.phi_rad.to_degrees()),
                        Cell::Num(m.arc.length_m * 1e3),
                        Cell::Bool(m.feasible()),
                        // Empty when feasible, without a pass through the formatter.
                        Cell::Text(if m.feasible() {
                            String::new()
                        } else {
                            m.infeasibility.to_string()
                        }),
                    ]);
                });
            }
            Err(e) => *out = failed_rows(pose.modules.len(), INVERSE_COLUMNS.len(), 6, &e),
        }
    }
}

/// Forward statics of one pressure set per row group.
struct Forward {
    arm: Arm,
    options: ForwardOptions,
}

const FORWARD_COLUMNS: &[&str] = &[
    "x_mm",
    "y_mm",
    "z_mm",
    "kappa_per_m",
    "phi_deg",
    "length_mm",
    "converged",
    "iterations",
    "min_eigenvalue",
    "status",
];

/// Status of a converged forward solution with a negative stiffness eigenvalue.
pub const UNSTABLE: &str = "unstable equilibrium (min eigenvalue < 0)";

impl Job for Forward {
    fn input_columns(&self) -> [&'static str; 3] {
        ["p1_kpa", "p2_kpa", "p3_kpa"]
    }

    fn output_columns(&self) -> &'static [&'static str] {
        FORWARD_COLUMNS
    }

    fn module_count(&self) -> usize {
        self.arm.module_count()
    }

    fn compute(&self, pose: &PoseIn) -> PoseOut {
        let pressures: Vec<[f64; 3]> = pose
            .modules
            .iter()
            .map(|m| m.values.map(|v| v * 1e3))
            .collect();
        match self
            .arm
            .forward_statics(&pressures, &pose.loads(self.arm.robot()), &self.options)
        {
            Ok(sol) => {
                let unstable = sol.converged && sol.min_eigenvalue < 0.0;
                // The row's status names the violated domain condition; the stderr summary
                // groups by the termination alone.
                let status = if !sol.converged {
                    sol.stop_reason()
                } else if unstable {
                    UNSTABLE.to_string()
                } else {
                    String::new()
                };
                PoseOut {
                    rows: (0..sol.q.len())
                        .map(|n| {
                            let p = sol.tracked_world_m[n];
                            let a = sol.arcs[n];
                            vec![
                                Cell::Num(p[0] * 1e3),
                                Cell::Num(p[1] * 1e3),
                                Cell::Num(p[2] * 1e3),
                                Cell::Num(a.kappa_per_m),
                                Cell::Num(a.phi_rad.to_degrees()),
                                Cell::Num(a.length_m * 1e3),
                                Cell::Bool(sol.converged),
                                Cell::Int(sol.iterations as u64),
                                Cell::Num(sol.min_eigenvalue),
                                Cell::Text(status.clone()),
                            ]
                        })
                        .collect(),
                    failure: (!sol.converged)
                        .then(|| format!("not converged ({})", sol.termination)),
                    note: unstable.then_some("converged to an unstable equilibrium"),
                }
            }
            Err(e) => failed_rows(pose.modules.len(), FORWARD_COLUMNS.len(), 6, &e),
        }
    }
}

/// `softarm inverse`.
pub fn inverse(
    robot: &str,
    poses: &str,
    out: Option<&Path>,
    json: bool,
) -> anyhow::Result<ExitCode> {
    let output = Output::for_command(out, robot, &[poses])?;
    let job = Inverse {
        arm: load_arm(robot)?,
    };
    Ok(batch::run(&job, poses, output, json)?.report())
}

/// `softarm forward`.
pub fn forward(
    robot: &str,
    pressures: &str,
    out: Option<&Path>,
    json: bool,
) -> anyhow::Result<ExitCode> {
    let output = Output::for_command(out, robot, &[pressures])?;
    let job = Forward {
        arm: load_arm(robot)?,
        options: ForwardOptions::default(),
    };
    Ok(batch::run(&job, pressures, output, json)?.report())
}
