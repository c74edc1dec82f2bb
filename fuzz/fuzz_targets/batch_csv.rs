//! The batch CSVs of `softarm inverse` and `softarm forward`: the CLI's pose reader
//! (`softarm_cli::batch::read_poses`) on the pose columns `x_mm,y_mm,z_mm` and on the pressure
//! columns `p1_kpa,p2_kpa,p3_kpa`, for the two-module `stiff-flop-2016`; then inverse statics of
//! the first poses and forward statics of the first pressure set.
//!
//! Properties: no panic; an error message is bounded; an accepted file gives poses with a
//! non-empty id, one row per module, finite values and loads; a computation that succeeds gives
//! finite pressures, positions and configurations, and a pose marked feasible has its pressures
//! within `0 … max_pressure`.
#![no_main]

use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use softarm::statics::{Arm, ForwardOptions};
use softarm_cli::batch::{read_poses, PoseIn};
use softarm_fuzz::{assert_bounded_error, assert_finite, scratch_file};

/// Poses of an accepted file that go through inverse statics (each costs ~10 µs).
const INVERSE_POSES: usize = 4;

/// Newton iterations of the one forward solve (a pressure set far outside the workspace
/// needs many; the bound keeps one input well under a second).
const FORWARD_ITERATIONS: usize = 30;

fn arm() -> &'static Arm {
    static ARM: OnceLock<Arm> = OnceLock::new();
    ARM.get_or_init(|| softarm_cli::robot_cmd::load_arm("stiff-flop-2016").expect("built-in robot"))
}

fn read(path: &str, columns: [&'static str; 3]) -> Option<Vec<PoseIn>> {
    let modules = arm().module_count();
    match read_poses(path, columns, modules) {
        Ok(poses) => {
            for p in &poses {
                assert!(!p.id.is_empty(), "a pose with an empty id was accepted");
                assert_eq!(
                    p.modules.len(),
                    modules,
                    "pose {:?}: wrong module count",
                    p.id
                );
                for (m, row) in p.modules.iter().enumerate() {
                    let what = format!("pose {:?} module {}", p.id, m + 1);
                    assert_finite(&format!("{what} values"), &row.values);
                    assert_finite(&format!("{what} force"), &row.force_n);
                    assert_finite(&format!("{what} moment"), &row.moment_nm);
                }
            }
            Some(poses)
        }
        Err(e) => {
            assert_bounded_error("read_poses", path, &e.0);
            None
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let path = scratch_file("batch.csv", data);
    let arm = arm();

    if let Some(poses) = read(&path, ["x_mm", "y_mm", "z_mm"]) {
        for pose in poses.iter().take(INVERSE_POSES) {
            let points: Vec<[f64; 3]> = pose
                .modules
                .iter()
                .map(|r| r.values.map(|v| v / 1e3))
                .collect();
            match arm.inverse_statics(&points, &pose.loads(arm.robot())) {
                Ok(sol) => {
                    for (m, (module, spec)) in
                        sol.modules.iter().zip(arm.robot().modules()).enumerate()
                    {
                        let what = format!("inverse pose {:?} module {}", pose.id, m + 1);
                        assert_finite(&format!("{what} pressures_pa"), &module.pressures_pa);
                        assert_finite(&format!("{what} q"), &module.q);
                        assert_finite(&format!("{what} tip_world_m"), &module.tip_world_m);
                        if module.feasible() {
                            assert!(
                                module
                                    .pressures_pa
                                    .iter()
                                    .all(|&p| p >= 0.0 && p <= spec.max_pressure_pa()),
                                "{what}: feasible with pressures {:?} Pa",
                                module.pressures_pa
                            );
                        }
                    }
                }
                Err(e) => assert_bounded_error("inverse_statics", "", &e.to_string()),
            }
        }
    }

    if let Some(poses) = read(&path, ["p1_kpa", "p2_kpa", "p3_kpa"]) {
        if let Some(pose) = poses.first() {
            let pressures: Vec<[f64; 3]> = pose
                .modules
                .iter()
                .map(|r| r.values.map(|v| v * 1e3))
                .collect();
            let options = ForwardOptions {
                max_iterations: FORWARD_ITERATIONS,
                ..ForwardOptions::default()
            };
            match arm.forward_statics(&pressures, &pose.loads(arm.robot()), &options) {
                Ok(sol) => {
                    let what = format!("forward pose {:?}", pose.id);
                    if sol.converged {
                        assert_finite(
                            &format!("{what} residual"),
                            &[sol.residual, sol.min_eigenvalue],
                        );
                        for (m, q) in sol.q.iter().enumerate() {
                            assert_finite(&format!("{what} module {} q", m + 1), q);
                            assert_finite(
                                &format!("{what} module {} tip", m + 1),
                                &sol.tracked_world_m[m],
                            );
                        }
                    }
                }
                Err(e) => assert_bounded_error("forward_statics", "", &e.to_string()),
            }
        }
    }
});
