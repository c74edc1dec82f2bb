//! The paper's experiment as a worked example: identify the real STIFF-FLOP module on
//! the train trials of `examples/stiff-flop-noload-dataset.csv` (imported from
//! `../shared/data/stiff-flop-noload.csv`, see examples/README.md) and validate on the test trials.
//!
//! The data: TMTDyn (github.com/smhadisadati/TMTDyn), exp/NoLoad.mat. This product includes
//! software developed by the S.M.Hadi Sadati.
//!
//! Run: `cargo run --release -p softarm --example identify_stiff_flop`. CI runs it; it fails
//! (exit status 1) when a test error rises above the figures written in the README (plus a
//! margin), so a regression in the model shows up.

use std::process::ExitCode;
use std::time::Instant;

use softarm::identification::{
    identify, train_indices, IdentifyOptions, Objective, ParameterRequest, TrainSelection,
};
use softarm::statics::Arm;
use softarm::{validate, DataSet, Robot, RobotSpec};

/// One fit and the ceilings its validation must stay under.
struct Case {
    objective: Objective,
    fit: &'static str,
    /// Largest admissible test-trial mean tip error \[mm\] (README figure + margin).
    max_test_tip_mae_mm: f64,
    /// Largest admissible test-trial mean pressure error \[kPa\] (README figure + margin).
    max_test_pressure_mae_kpa: f64,
}

const CASES: [Case; 3] = [
    // README: test 2.25 mm / 19.0 kPa.
    Case {
        objective: Objective::Position,
        fit: "youngs_modulus_kpa,twist_deg",
        max_test_tip_mae_mm: 2.5,
        max_test_pressure_mae_kpa: 21.0,
    },
    // README: test 2.40 mm / 18.3 kPa.
    Case {
        objective: Objective::Position,
        fit: "youngs_modulus_kpa,twist_deg,tracked_point_mm.x,tracked_point_mm.z",
        max_test_tip_mae_mm: 2.65,
        max_test_pressure_mae_kpa: 20.0,
    },
    // README: test 2.54 mm / 17.0 kPa.
    Case {
        objective: Objective::Pressure,
        fit: "youngs_modulus_kpa,twist_deg",
        max_test_tip_mae_mm: 2.8,
        max_test_pressure_mae_kpa: 18.7,
    },
];

fn main() -> ExitCode {
    println!("Data: TMTDyn exp/NoLoad.mat. This product includes software developed by the S.M.Hadi Sadati.\n");
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/stiff-flop-noload-dataset.csv"
    );
    let data = DataSet::load(path).expect("the committed data set");
    let spec = RobotSpec::load("stiff-flop-module").expect("built-in robot");
    let train = train_indices(&data, &TrainSelection::SplitColumn).expect("split column");
    let unfitted = Arm::from_description(Robot::from_spec(&spec, "built-in").unwrap()).unwrap();
    let before = validate(&unfitted, &data).unwrap();
    println!(
        "unfitted (E = {} kPa): test tip {:.2} mm mean / {:.2} max, pressure {:.2} kPa mean / {:.2} max\n",
        spec.modules[0].youngs_modulus_kpa,
        before.test[0].tip_mae_mm,
        before.test[0].tip_max_mm,
        before.test[0].pressure_mae_kpa,
        before.test[0].pressure_max_kpa
    );
    let mut ok = true;
    for case in &CASES {
        let requests = ParameterRequest::parse_list(case.fit).unwrap();
        let t0 = Instant::now();
        let fit = identify(
            &spec,
            &data,
            &train,
            &requests,
            &IdentifyOptions {
                objective: case.objective,
                ..IdentifyOptions::default()
            },
        )
        .expect("identification runs");
        let elapsed = t0.elapsed();
        let arm = Arm::from_description(Robot::from_spec(&fit.spec, "fitted").unwrap()).unwrap();
        let report = validate(&arm, &data).unwrap();
        let (train_e, test_e) = (&report.train[0], &report.test[0]);
        println!(
            "objective {:?}, fit {} ({} train trials): {} in {} steps, {:.1} ms",
            case.objective,
            case.fit,
            fit.train_trials.len(),
            fit.termination,
            fit.iterations,
            elapsed.as_secs_f64() * 1e3
        );
        for p in &fit.parameters {
            println!("  {:<22} = {:>10.4} ± {:.4}", p.name, p.value, p.std_error);
        }
        println!(
            "  train: tip {:.2} / {:.2} mm, pressure {:.2} / {:.2} kPa (mean / max)",
            train_e.tip_mae_mm,
            train_e.tip_max_mm,
            train_e.pressure_mae_kpa,
            train_e.pressure_max_kpa
        );
        println!(
            "  test:  tip {:.2} / {:.2} mm, pressure {:.2} / {:.2} kPa (mean / max)\n",
            test_e.tip_mae_mm, test_e.tip_max_mm, test_e.pressure_mae_kpa, test_e.pressure_max_kpa
        );
        if !fit.converged()
            || !(test_e.tip_mae_mm <= case.max_test_tip_mae_mm)
            || !(test_e.pressure_mae_kpa <= case.max_test_pressure_mae_kpa)
        {
            eprintln!(
                "REGRESSION: {:?} {}: converged {}, test tip {:.3} mm (ceiling {}), test pressure {:.3} kPa (ceiling {})",
                case.objective,
                case.fit,
                fit.converged(),
                test_e.tip_mae_mm,
                case.max_test_tip_mae_mm,
                test_e.pressure_mae_kpa,
                case.max_test_pressure_mae_kpa
            );
            ok = false;
        }
    }
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
