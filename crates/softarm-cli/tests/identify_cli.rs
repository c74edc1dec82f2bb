//! End-to-end tests of `softarm identify`: the fitted description written by `--out` holds the
//! values the library fits, validates with `softarm validate`, JSON output, and bad input (clear
//! message, non-zero exit, nothing written).
//!
//! The real data set is `examples/stiff-flop-noload-dataset.csv`, imported from
//! `../shared/data/stiff-flop-noload.csv` (TMTDyn, github.com/smhadisadati/TMTDyn; this product
//! includes software developed by the S.M.Hadi Sadati).

mod common;

use std::process::Output;

use common::{softarm, stderr, stdout, temp_dir, DATASET};
use serde_json::Value;
use softarm::identification::{
    identify, train_indices, IdentifyOptions, Objective, ParameterRequest, TrainSelection,
};
use softarm::{DataSet, Robot, RobotSpec};

#[test]
fn identify_writes_the_fitted_description_and_it_validates() {
    let dir = temp_dir("fitted");
    let out = dir.join("fitted.toml");
    let fit = "youngs_modulus_kpa=50:400,twist_deg";
    let o = softarm(&[
        "identify",
        "--robot",
        "stiff-flop-module",
        "--data",
        DATASET,
        "--fit",
        fit,
        "--objective",
        "position",
        "--split-column",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = stdout(&o);
    assert!(
        table.contains("youngs_modulus_kpa") && table.contains("validation of the fitted robot")
    );
    // The library's fit, for comparison.
    let data = DataSet::load(DATASET).unwrap();
    let spec = RobotSpec::load("stiff-flop-module").unwrap();
    let train = train_indices(&data, &TrainSelection::SplitColumn).unwrap();
    let lib = identify(
        &spec,
        &data,
        &train,
        &ParameterRequest::parse_list(fit).unwrap(),
        &IdentifyOptions {
            objective: Objective::Position,
            ..IdentifyOptions::default()
        },
    )
    .unwrap();
    let fitted = Robot::load(out.to_str().unwrap()).expect("the written description loads");
    let e_file = fitted.modules()[0].youngs_modulus_pa() / 1e3;
    assert!(
        (e_file - lib.parameters[0].value).abs() <= 1e-9 * e_file,
        "{e_file}"
    );
    assert!((e_file - 172.5).abs() < 1.0, "E = {e_file} kPa");
    // The committed fitted description (examples/, used by the README's figure) is this fit.
    let committed = Robot::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/stiff-flop-module-fitted.toml"
    ))
    .unwrap();
    let e_committed = committed.modules()[0].youngs_modulus_pa() / 1e3;
    assert!(
        (e_committed - e_file).abs() <= 1e-6 * e_file,
        "examples/stiff-flop-module-fitted.toml is stale: E {e_committed} vs {e_file} kPa"
    );
    let twist = fitted.modules()[0].twist_rad().to_degrees();
    assert!((twist - lib.parameters[1].value).abs() <= 1e-9, "{twist}");
    // Everything else of the description is kept (chambers, tip body, tracked point).
    let builtin = Robot::load("stiff-flop-module").unwrap();
    assert_eq!(
        fitted.modules()[0].chambers(),
        builtin.modules()[0].chambers()
    );
    assert_eq!(
        fitted.modules()[0].tip_bodies(),
        builtin.modules()[0].tip_bodies()
    );
    assert_eq!(
        fitted.modules()[0].tracked_point_m(),
        builtin.modules()[0].tracked_point_m()
    );
    // `softarm validate` on the fitted file: the test-trial tip error the README reports.
    let v = softarm(&[
        "validate",
        "--robot",
        out.to_str().unwrap(),
        "--data",
        DATASET,
        "--json",
    ]);
    assert!(v.status.success(), "{}", stderr(&v));
    let j: Value = serde_json::from_str(&stdout(&v)).unwrap();
    let test_tip = j["test"][0]["tip_mae_mm"].as_f64().unwrap();
    assert!(test_tip < 2.5, "test tip error {test_tip} mm");
}

#[test]
fn identify_json_reports_values_uncertainties_and_validation() {
    let o = softarm(&[
        "identify",
        "--robot",
        "stiff-flop-module",
        "--data",
        DATASET,
        "--fit",
        "youngs_modulus_kpa,twist_deg",
        "--train",
        "1,3,5,7,9",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(j["converged"], Value::Bool(true));
    assert_eq!(j["fit"]["objective"], "pressure");
    assert_eq!(j["fit"]["train_trials"].as_array().unwrap().len(), 5);
    let p = &j["fit"]["parameters"][0];
    assert_eq!(p["name"], "youngs_modulus_kpa");
    let (v, s) = (
        p["value"].as_f64().unwrap(),
        p["std_error"].as_f64().unwrap(),
    );
    assert!(
        v > 120.0 && v < 200.0 && s > 0.0 && s < 0.2 * v,
        "{v} ± {s}"
    );
    for key in ["train", "test", "all"] {
        assert!(
            j["validation"][key][0]["pressure_mae_kpa"]
                .as_f64()
                .is_some(),
            "{key}"
        );
    }
}

#[test]
fn identify_bad_input_is_a_clear_error() {
    let dir = temp_dir("bad");
    let out = dir.join("never.toml");
    let run = |extra: &[&str], data: &str| {
        let mut args = vec!["identify", "--robot", "stiff-flop-module", "--data", data];
        args.extend_from_slice(extra);
        softarm(&args)
    };
    let check = |o: Output, code: i32, needle: &str| {
        assert_eq!(o.status.code(), Some(code), "{}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains(needle), "expected {needle:?} in {e:?}");
    };
    check(
        run(&["--fit", "youngs_modulus"], DATASET),
        2,
        "no field `youngs_modulus`",
    );
    check(
        run(&["--fit", "chamber.1.channel"], DATASET),
        2,
        "integer setting",
    );
    check(
        run(&["--fit", "youngs_modulus_kpa=150:200"], DATASET),
        2,
        "outside the bounds",
    );
    check(
        run(&["--fit", "twist_deg", "--train", "1,42"], DATASET),
        2,
        "\"42\" is not in the data set",
    );
    check(
        run(
            &["--fit", "twist_deg", "--train", "1", "--split-column"],
            DATASET,
        ),
        2,
        "either --train or --split-column",
    );
    // An empty data set (header only) and a trial missing module 2 of a two-module robot.
    let empty = dir.join("empty.csv");
    std::fs::write(&empty, "trial,module,x_mm,y_mm,z_mm,p1_kpa,p2_kpa,p3_kpa\n").unwrap();
    check(
        run(&["--fit", "twist_deg"], empty.to_str().unwrap()),
        2,
        "empty",
    );
    let o = softarm(&[
        "identify",
        "--robot",
        "stiff-flop-2016",
        "--data",
        DATASET,
        "--fit",
        "twist_deg@1",
    ]);
    check(o, 2, "module 2");
    // A fit that cannot converge in one step: status 1, nothing written.
    let o = run(
        &[
            "--fit",
            "youngs_modulus_kpa,twist_deg",
            "--max-iterations",
            "1",
            "--out",
            out.to_str().unwrap(),
        ],
        DATASET,
    );
    check(o, 1, "did not converge");
    assert!(!out.exists(), "a non-converged fit must not write --out");
}
