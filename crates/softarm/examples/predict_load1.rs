//! Predicting a loaded log: identify the real STIFF-FLOP module on the NoLoad log only
//! (`examples/stiff-flop-noload-dataset.csv`, train trials), then predict the Load1 log
//! (`examples/stiff-flop-load1-dataset.csv`: several channels pressurised at once and external
//! loads measured by the tip's force/torque sensor, its wrench applied at the sensor's far end).
//! Load1 is a test set: nothing is fitted on it and no variant is chosen by it.
//!
//! The data: TMTDyn (github.com/smhadisadati/TMTDyn), exp/NoLoad.mat and exp/Load1.mat. This
//! product includes software developed by the S.M.Hadi Sadati.
//!
//! Run: `cargo run --release -p softarm --example predict_load1`. CI runs it; it fails (exit
//! status 1) when the chosen model's Load1 errors rise above the figures written in the README
//! (plus a margin), so a regression in the loads or the model shows up.

use std::process::ExitCode;

use softarm::identification::{
    identify, train_indices, IdentifyOptions, Objective, ParameterRequest, TrainSelection,
};
use softarm::statics::Arm;
use softarm::validation::{trial_errors_all, trial_rows, ModuleErrors, ValidationReport};
use softarm::{DataSet, Robot, RobotSpec};

/// One predictor: what is fitted on NoLoad and where Load1's measured force acts.
struct Variant {
    name: &'static str,
    fit: &'static str,
    /// The measured force at the sensor's far end (the data set's load points) or at the tip.
    lever: bool,
}

const VARIANTS: [Variant; 3] = [
    // The chosen model: the paper's, E and twist fitted on NoLoad, the wrench where it acts.
    Variant {
        name: "paper model, wrench at the sensor's far end",
        fit: "youngs_modulus_kpa,twist_deg",
        lever: true,
    },
    Variant {
        name: "paper model, wrench at the module's tip (lever lost)",
        fit: "youngs_modulus_kpa,twist_deg",
        lever: false,
    },
    Variant {
        name: "paper model + fitted coil offset, wrench at the far end",
        fit: "youngs_modulus_kpa,twist_deg,tracked_point_mm.x,tracked_point_mm.z",
        lever: true,
    },
];

/// Ceilings of the chosen model (variant 0) on Load1: README figures plus a margin.
/// README: Load1 tip 5.58 mm mean / 13.37 mm max, pressure 8.64 kPa mean.
const MAX_LOAD1_TIP_MAE_MM: f64 = 6.0;
const MAX_LOAD1_TIP_MAX_MM: f64 = 14.5;
const MAX_LOAD1_PRESSURE_MAE_KPA: f64 = 9.5;
/// README: NoLoad test 2.25 mm.
const MAX_NOLOAD_TEST_TIP_MAE_MM: f64 = 2.5;

fn data(name: &str) -> DataSet {
    let path = format!("{}/../../examples/{name}", env!("CARGO_MANIFEST_DIR"));
    DataSet::load(&path).unwrap_or_else(|e| panic!("the committed data set {name}: {e}"))
}

fn main() -> ExitCode {
    println!("Data: TMTDyn exp/NoLoad.mat and exp/Load1.mat. This product includes software developed by the S.M.Hadi Sadati.\n");
    let noload = data("stiff-flop-noload-dataset.csv");
    let load1 = data("stiff-flop-load1-dataset.csv");
    // The same loads with the force moved to the module's tip.
    let mut load1_at_tip = load1.clone();
    for t in &mut load1_at_tip.rows {
        for m in &mut t.modules {
            if let Some(l) = m.load.as_mut() {
                l.point_tip_m = Some([0.0; 3]);
            }
        }
    }
    let spec = RobotSpec::load("stiff-flop-module").expect("built-in robot");
    let train = train_indices(&noload, &TrainSelection::SplitColumn).expect("split column");
    println!(
        "{:<56} {:>10} {:>10} {:>16} {:>16}",
        "predictor (identified on NoLoad train trials only)",
        "NoLoad tr",
        "NoLoad te",
        "Load1 tip",
        "Load1 pressure"
    );
    println!(
        "{:<56} {:>10} {:>10} {:>16} {:>16}",
        "", "tip [mm]", "tip [mm]", "mean/max [mm]", "mean/max [kPa]"
    );
    let mut ok = true;
    let mut chosen_rows = Vec::new();
    for (k, v) in VARIANTS.iter().enumerate() {
        let requests = ParameterRequest::parse_list(v.fit).unwrap();
        let fit = identify(
            &spec,
            &noload,
            &train,
            &requests,
            &IdentifyOptions {
                objective: Objective::Position,
                ..IdentifyOptions::default()
            },
        )
        .expect("identification runs");
        let arm = Arm::from_description(Robot::from_spec(&fit.spec, "fitted").unwrap()).unwrap();
        let no = softarm::validate(&arm, &noload).unwrap();
        let set = if v.lever { &load1 } else { &load1_at_tip };
        let errors = trial_errors_all(&arm, set, &Default::default()).unwrap();
        let l1 = ValidationReport::from_trial_errors(&errors, 1);
        let (tr, te, all): (&ModuleErrors, &ModuleErrors, &ModuleErrors) =
            (&no.train[0], &no.test[0], &l1.all[0]);
        println!(
            "{:<56} {:>10.2} {:>10.2} {:>7.2} / {:>6.2} {:>7.2} / {:>6.2}",
            v.name,
            tr.tip_mae_mm,
            te.tip_mae_mm,
            all.tip_mae_mm,
            all.tip_max_mm,
            all.pressure_mae_kpa,
            all.pressure_max_kpa
        );
        let fitted: Vec<String> = fit
            .parameters
            .iter()
            .map(|p| format!("{} = {:.3}", p.name, p.value))
            .collect();
        println!("{:<56} {}", "", fitted.join(", "));
        if k == 0 {
            chosen_rows = trial_rows(set, &errors);
            let fails = !fit.converged()
                || !l1.failures.is_empty()
                || !(all.tip_mae_mm <= MAX_LOAD1_TIP_MAE_MM)
                || !(all.tip_max_mm <= MAX_LOAD1_TIP_MAX_MM)
                || !(all.pressure_mae_kpa <= MAX_LOAD1_PRESSURE_MAE_KPA)
                || !(te.tip_mae_mm <= MAX_NOLOAD_TEST_TIP_MAE_MM);
            if fails {
                eprintln!(
                    "REGRESSION: {}: converged {}, {} failed trials, Load1 tip {:.3} / {:.3} mm (ceilings {MAX_LOAD1_TIP_MAE_MM} / {MAX_LOAD1_TIP_MAX_MM}), pressure {:.3} kPa (ceiling {MAX_LOAD1_PRESSURE_MAE_KPA}), NoLoad test {:.3} mm (ceiling {MAX_NOLOAD_TEST_TIP_MAE_MM})",
                    v.name,
                    fit.converged(),
                    l1.failures.len(),
                    all.tip_mae_mm,
                    all.tip_max_mm,
                    all.pressure_mae_kpa,
                    te.tip_mae_mm
                );
                ok = false;
            }
        }
    }
    println!("\nLoad1 per trial, chosen model (channels: pressurised above 5 kPa):");
    println!("trial  channels  force [N]  tip [mm]  mean |Δp| [kPa]");
    let dash = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.2}"));
    for r in &chosen_rows {
        println!(
            "{:>5}  {:>8}  {:>9.3}  {:>8}  {:>15}",
            r.trial,
            r.pressurised_channels,
            r.force_n,
            dash(r.tip_mm),
            dash(r.pressure_mae_kpa)
        );
    }
    let mean_by = |pick: &dyn Fn(usize) -> bool| {
        let v: Vec<f64> = chosen_rows
            .iter()
            .filter(|r| pick(r.pressurised_channels))
            .filter_map(|r| r.tip_mm)
            .collect();
        (v.iter().sum::<f64>() / v.len().max(1) as f64, v.len())
    };
    let (single, ns) = mean_by(&|c| c <= 1);
    let (multi, nm) = mean_by(&|c| c >= 2);
    println!(
        "mean tip error: {single:.2} mm over {ns} trials with at most one channel, {multi:.2} mm over {nm} with two or more"
    );
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
