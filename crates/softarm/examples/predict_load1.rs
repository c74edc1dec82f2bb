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
    /// Another material than the paper's neo-Hookean one (body and chamber walls), with the
    /// start value \[kPa\] of its fitted coefficient.
    material: Option<(StartMaterial, f64)>,
}

/// A material switched on for a variant.
#[derive(Clone, Copy)]
enum StartMaterial {
    /// Yeoh with `C2` = the start value, `C3 = 0`.
    YeohC2,
    /// Mooney–Rivlin with `C01` = the start value.
    MooneyRivlinC01,
}

const VARIANTS: [Variant; 10] = [
    Variant {
        name: "paper model (E, twist), wrench at the sensor's far end",
        fit: "youngs_modulus_kpa,twist_deg",
        lever: true,
        material: None,
    },
    Variant {
        name: "paper model (E, twist), wrench at the tip (lever lost)",
        fit: "youngs_modulus_kpa,twist_deg",
        lever: false,
        material: None,
    },
    Variant {
        name: "+ coil offset x, z",
        fit: "youngs_modulus_kpa,twist_deg,tracked_point_mm.x,tracked_point_mm.z",
        lever: true,
        material: None,
    },
    Variant {
        name: "+ effective braid angle",
        fit: "youngs_modulus_kpa,twist_deg,chamber.braid_angle_deg",
        lever: true,
        material: None,
    },
    Variant {
        name: "+ module length",
        fit: "youngs_modulus_kpa,twist_deg,length_mm",
        lever: true,
        material: None,
    },
    Variant {
        name: "+ effective braid angle + module length",
        fit: "youngs_modulus_kpa,twist_deg,chamber.braid_angle_deg,length_mm",
        lever: true,
        material: None,
    },
    Variant {
        name: "+ Yeoh C2, body and walls (stiffening at large strain)",
        fit: "youngs_modulus_kpa,twist_deg,material.c2_kpa=0:",
        lever: true,
        material: Some((StartMaterial::YeohC2, 1.0)),
    },
    Variant {
        name: "+ Yeoh C2 (body, walls) + braid angle + length",
        fit: "youngs_modulus_kpa,twist_deg,chamber.braid_angle_deg,length_mm,material.c2_kpa=0:",
        lever: true,
        material: Some((StartMaterial::YeohC2, 1.0)),
    },
    Variant {
        name: "+ Mooney-Rivlin C01, walls (body: I2 = I1)",
        fit: "youngs_modulus_kpa,twist_deg,material.c01_kpa=0:15",
        lever: true,
        material: Some((StartMaterial::MooneyRivlinC01, 2.0)),
    },
    Variant {
        name: "+ Mooney-Rivlin C01 + braid angle + length",
        fit: "youngs_modulus_kpa,twist_deg,chamber.braid_angle_deg,length_mm,material.c01_kpa=0:15",
        lever: true,
        material: Some((StartMaterial::MooneyRivlinC01, 2.0)),
    },
];

/// Ceilings of the chosen model (the variant with the wrench where it acts and the smallest
/// NoLoad test error) on Load1: README figures plus a margin. README: Load1 tip 4.54 mm mean /
/// 11.61 mm max, pressure 8.83 kPa mean; NoLoad test 1.88 mm.
const MAX_LOAD1_TIP_MAE_MM: f64 = 5.0;
const MAX_LOAD1_TIP_MAX_MM: f64 = 12.5;
const MAX_LOAD1_PRESSURE_MAE_KPA: f64 = 9.7;
const MAX_NOLOAD_TEST_TIP_MAE_MM: f64 = 2.3;

/// One variant's figures.
struct Scores {
    converged: bool,
    noload_test_tip_mm: f64,
    load1: ModuleErrors,
    load1_failures: usize,
    rows: Vec<softarm::validation::TrialRow>,
}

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
    let mut scores = Vec::new();
    for v in &VARIANTS {
        let requests = ParameterRequest::parse_list(v.fit).unwrap();
        let mut start = spec.clone();
        if let Some((material, start_kpa)) = v.material {
            use softarm::description::{MaterialModel, MaterialSpec};
            let (model, c2_kpa, c01_kpa) = match material {
                StartMaterial::YeohC2 => (MaterialModel::Yeoh, start_kpa, 0.0),
                StartMaterial::MooneyRivlinC01 => (MaterialModel::MooneyRivlin, 0.0, start_kpa),
            };
            for m in &mut start.modules {
                m.material = Some(MaterialSpec {
                    model,
                    c2_kpa,
                    c3_kpa: 0.0,
                    c01_kpa,
                });
            }
        }
        let fit = identify(
            &start,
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
        let (tr, te, all) = (&no.train[0], &no.test[0], &l1.all[0]);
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
            .map(|p| format!("{} = {:.2} ± {:.2}", p.name, p.value, p.std_error))
            .collect();
        println!("    {}", fitted.join(", "));
        if !fit.converged() {
            println!(
                "    not a fit ({:?}{}): not eligible for the choice",
                fit.termination,
                if fit.diagnosis.is_empty() {
                    String::new()
                } else {
                    format!(": {}", fit.diagnosis)
                }
            );
        }
        scores.push(Scores {
            converged: fit.converged(),
            noload_test_tip_mm: te.tip_mae_mm,
            load1: all.clone(),
            load1_failures: l1.failures.len(),
            rows: trial_rows(set, &errors),
        });
    }
    // The choice uses NoLoad only: the smallest held-out NoLoad error among the variants that
    // apply the wrench where it acts.
    let chosen = (0..VARIANTS.len())
        .filter(|&k| VARIANTS[k].lever && scores[k].converged)
        .min_by(|&a, &b| {
            scores[a]
                .noload_test_tip_mm
                .total_cmp(&scores[b].noload_test_tip_mm)
        })
        .expect("a converged variant");
    let c = &scores[chosen];
    println!(
        "\nchosen by the NoLoad test error: {} (NoLoad test {:.2} mm)",
        VARIANTS[chosen].name, c.noload_test_tip_mm
    );
    let ok = c.load1_failures == 0
        && c.load1.tip_mae_mm <= MAX_LOAD1_TIP_MAE_MM
        && c.load1.tip_max_mm <= MAX_LOAD1_TIP_MAX_MM
        && c.load1.pressure_mae_kpa <= MAX_LOAD1_PRESSURE_MAE_KPA
        && c.noload_test_tip_mm <= MAX_NOLOAD_TEST_TIP_MAE_MM;
    if !ok {
        eprintln!(
            "REGRESSION: {}: {} failed trials, Load1 tip {:.3} / {:.3} mm (ceilings {MAX_LOAD1_TIP_MAE_MM} / {MAX_LOAD1_TIP_MAX_MM}), pressure {:.3} kPa (ceiling {MAX_LOAD1_PRESSURE_MAE_KPA}), NoLoad test {:.3} mm (ceiling {MAX_NOLOAD_TEST_TIP_MAE_MM})",
            VARIANTS[chosen].name,
            c.load1_failures,
            c.load1.tip_mae_mm,
            c.load1.tip_max_mm,
            c.load1.pressure_mae_kpa,
            c.noload_test_tip_mm
        );
    }
    let chosen_rows = &c.rows;

    println!("\nLoad1 per trial (channels: pressurised above 5 kPa):");
    println!(
        "trial  channels  force [N]  tip [mm]: paper  chosen   mean |Δp| [kPa]: paper  chosen"
    );
    let dash = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.2}"));
    for (p, r) in scores[0].rows.iter().zip(chosen_rows) {
        println!(
            "{:>5}  {:>8}  {:>9.3}  {:>15}  {:>6}  {:>22}  {:>6}",
            r.trial,
            r.pressurised_channels,
            r.force_n,
            dash(p.tip_mm),
            dash(r.tip_mm),
            dash(p.pressure_mae_kpa),
            dash(r.pressure_mae_kpa)
        );
    }
    for (name, rows) in [("paper", &scores[0].rows), ("chosen", chosen_rows)] {
        let mean_by = |pick: &dyn Fn(usize) -> bool| {
            let v: Vec<f64> = rows
                .iter()
                .filter(|r| pick(r.pressurised_channels))
                .filter_map(|r| r.tip_mm)
                .collect();
            (v.iter().sum::<f64>() / v.len().max(1) as f64, v.len())
        };
        let (single, ns) = mean_by(&|c| c <= 1);
        let (multi, nm) = mean_by(&|c| c >= 2);
        println!(
            "{name}: mean tip error {single:.2} mm over the {ns} trials with at most one channel, {multi:.2} mm over the {nm} with two or more"
        );
    }
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
