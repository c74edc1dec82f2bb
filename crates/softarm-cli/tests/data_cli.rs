//! End-to-end tests of `softarm import stiff-flop-log` and `softarm validate`: outputs against the
//! library, the committed example data set regenerated, JSON keys, bad input (exit status 2 with
//! the file, line and column named).
//!
//! The real log is `../shared/data/stiff-flop-noload.csv` (TMTDyn,
//! github.com/smhadisadati/TMTDyn; this product includes software developed by the S.M.Hadi
//! Sadati).

mod common;

use std::path::Path;
use std::process::Output;

use common::{arm, assert_fails, path_str, softarm, stderr, stdout, temp_dir, AT, DATASET, LOG};
use serde_json::Value;
use softarm::dataset::{DataSet, ModuleRecord, Split, Trial};
use softarm::loads::Loads;
use softarm::statics::ForwardOptions;
use softarm::tracker::{Clock, Conversion, ImportOptions, SplitRule, TrackerLog};

/// The committed example is what the importer writes today (tested documentation), and the
/// command's output is the library's import, byte for byte.
#[test]
fn import_regenerates_the_example_data_set() {
    let dir = temp_dir("example");
    let out = dir.join("data.csv");
    let o = import_stiff_flop_log(LOG, AT, "alternate", &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        stderr(&o).matches("10 samples").count(),
        9,
        "{}",
        stderr(&o)
    );
    let written = std::fs::read_to_string(&out).unwrap();
    assert_eq!(written, std::fs::read_to_string(DATASET).unwrap());
    let log = TrackerLog::load(LOG).unwrap();
    let instants: Vec<f64> = AT.split(',').map(|s| s.parse().unwrap()).collect();
    let lib = log
        .import(
            &instants,
            &ImportOptions {
                window_s: 0.5,
                clock: Clock::RunningSum,
                // The command converts its mm arguments by / 1e3 (14.514 / 1e3 is one ulp
                // above the literal 0.014514).
                conversion: Conversion {
                    coil_offset_tip_m: [14.514 / 1e3, 0.0, 0.0],
                    rest_point_m: Some([0.0, 58.5 / 1e3, 0.0]),
                    load_point_tip_m: Some([0.0, 14.5 / 1e3, 0.0]),
                },
                split: SplitRule::Alternate,
            },
        )
        .unwrap();
    assert_eq!(written, lib.dataset.to_csv_string());
    let d = DataSet::load(DATASET).unwrap();
    assert_eq!(d.len(), 9);
    let splits: Vec<Split> = d.rows.iter().map(|t| t.split).collect();
    assert_eq!(splits.iter().filter(|s| **s == Split::Train).count(), 5);
    assert_eq!(splits.iter().filter(|s| **s == Split::Test).count(), 4);
}

#[test]
fn import_to_stdout_detects_steady_states_without_at() {
    let o = softarm(&["import", "stiff-flop-log", LOG, "--split", "none"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("19 steady plateaus"), "{}", stderr(&o));
    let d = DataSet::from_csv_str(&stdout(&o), "stdout").unwrap();
    assert_eq!(d.len(), 19);
    assert!(!d.has_split());
    assert!(stdout(&o).starts_with("trial,module,x_mm,y_mm,z_mm,p1_kpa,p2_kpa,p3_kpa\n"));
}

#[test]
fn import_help_carries_the_acknowledgement() {
    for args in [
        &["import", "stiff-flop-log", "--help"][..],
        &["import", "--help"][..],
    ] {
        let o = softarm(args);
        assert!(o.status.success());
        assert!(
            stdout(&o).contains("This product includes software developed by the S.M.Hadi Sadati."),
            "{}",
            stdout(&o)
        );
    }
}

#[test]
fn import_of_bad_logs_exits_2_with_a_clear_message() {
    let dir = temp_dir("badlog");
    let text = std::fs::read_to_string(LOG).unwrap();
    let mut lines: Vec<String> = text.lines().take(30).map(String::from).collect();
    let bad_cell = {
        let mut l = lines.clone();
        l[4] = l[4].replacen(",1.", ",x1.", 1);
        l.join("\n") + "\n"
    };
    let missing = lines[0].replace("tip_q0", "tip_w");
    lines[0] = missing;
    let missing_col = lines.join("\n") + "\n";
    let cases: Vec<(&str, String, Vec<&str>, &[&str])> = vec![
        (
            "cell.csv",
            bad_cell,
            vec!["line 5", "p0_bar", "not a number"],
            &["--at", "0.5"],
        ),
        (
            "col.csv",
            missing_col,
            vec!["missing column \"tip_q0\""],
            &["--at", "0.5"],
        ),
        (
            "empty.csv",
            String::new(),
            vec!["missing column \"time_s\""],
            &[],
        ),
        (
            "late.csv",
            text.lines().take(30).collect::<Vec<_>>().join("\n") + "\n",
            vec!["instant 8.7 s is outside the log"],
            &["--at", "8.7"],
        ),
        (
            "arg.csv",
            text.lines().take(30).collect::<Vec<_>>().join("\n") + "\n",
            vec!["--at", "\"soon\" is not a number"],
            &["--at", "0.5,soon"],
        ),
        (
            "off.csv",
            text.lines().take(30).collect::<Vec<_>>().join("\n") + "\n",
            vec!["--coil-offset-mm", "three"],
            &["--at", "0.5", "--coil-offset-mm", "1,2"],
        ),
    ];
    for (name, content, needles, extra) in cases {
        let p = dir.join(name);
        std::fs::write(&p, content).unwrap();
        let mut args = vec!["import", "stiff-flop-log", path_str(&p)];
        args.extend_from_slice(extra);
        let o = softarm(&args);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        for n in needles {
            assert!(
                stderr(&o).contains(n),
                "{name}: {:?} lacks {n:?}",
                stderr(&o)
            );
        }
        assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    }
    let o = softarm(&["import", "stiff-flop-log", "/nonexistent/log.csv"]);
    assert_fails(&o, 2, "cannot read tracker log /nonexistent/log.csv");
}

/// Synthetic data from forward statics: validation is exact, the JSON has exactly the keys of
/// the README's validation section (plus counts), the table has one line per split and module.
#[test]
fn validate_json_keys_and_exact_synthetic_data() {
    let arm = arm("stiff-flop-module");
    let rows = [[10.0, 0.0, 0.0], [0.0, 40.0, 5.0], [30.0, 30.0, 80.0]]
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let p_pa = p.map(|v: f64| v * 1e3);
            let sol = arm
                .forward_statics(&[p_pa], &Loads::none(), &ForwardOptions::default())
                .unwrap();
            Trial {
                id: format!("{}", k + 1),
                split: if k == 1 { Split::Test } else { Split::Train },
                modules: vec![ModuleRecord {
                    position_world_m: sol.tracked_world_m[0],
                    pressures_pa: p_pa,
                    load: None,
                }],
            }
        })
        .collect();
    let dir = temp_dir("validate");
    let data = dir.join("synthetic.csv");
    std::fs::write(&data, DataSet { rows }.to_csv_string()).unwrap();
    let o = softarm(&[
        "validate",
        "--robot",
        "stiff-flop-module",
        "--data",
        path_str(&data),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let top: Vec<&String> = v.as_object().unwrap().keys().collect();
    assert_eq!(top.len(), 3);
    for k in ["train", "test", "all"] {
        let group = v[k].as_array().unwrap_or_else(|| panic!("{k}"));
        assert_eq!(group.len(), 1);
        let m = group[0].as_object().unwrap();
        let mut keys: Vec<&str> = m.keys().map(String::as_str).collect();
        keys.sort_unstable();
        assert_eq!(
            keys,
            [
                "bounded_pressure_mae_kpa",
                "bounded_pressure_max_kpa",
                "forward_failed",
                "inverse_failed",
                "module",
                "pressure_mae_kpa",
                "pressure_max_kpa",
                "tip_mae_mm",
                "tip_max_mm",
                "trials"
            ]
        );
        assert_eq!(m["module"], 1);
        for f in [
            "pressure_mae_kpa",
            "pressure_max_kpa",
            "bounded_pressure_mae_kpa",
            "bounded_pressure_max_kpa",
            "tip_mae_mm",
            "tip_max_mm",
        ] {
            assert!(m[f].as_f64().unwrap() <= 1e-6, "{k}.{f} = {}", m[f]);
        }
    }
    assert_eq!(v["train"][0]["trials"], 2);
    assert_eq!(v["test"][0]["trials"], 1);
    assert_eq!(v["all"][0]["trials"], 3);
    let o = softarm(&[
        "validate",
        "--robot",
        "stiff-flop-module",
        "--data",
        path_str(&data),
    ]);
    assert!(o.status.success());
    let table = stdout(&o);
    // Header and three groups, then the bounded inverse's header and three groups.
    assert_eq!(table.lines().count(), 8, "{table}");
    assert!(table.starts_with("split  module  trials  pressure_mae_kpa"));
    assert!(stderr(&o).contains("0 of 3 trials failed"));
}

/// The real data with the unfitted built-in module: large errors (E = 120 kPa is a start value),
/// no failure. The figures are written in examples/README.md.
#[test]
fn validate_the_real_example_with_the_builtin_module() {
    let o = softarm(&[
        "validate",
        "--robot",
        "stiff-flop-module",
        "--data",
        DATASET,
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let all = &v["all"][0];
    assert_eq!(all["trials"], 9);
    assert_eq!(all["inverse_failed"], 0);
    assert_eq!(all["forward_failed"], 0);
    let f = |k: &str| all[k].as_f64().unwrap();
    eprintln!(
        "real data, stiff-flop-module (E = 120 kPa): pressure {:.2} / {:.2} kPa, tip {:.2} / {:.2} mm",
        f("pressure_mae_kpa"),
        f("pressure_max_kpa"),
        f("tip_mae_mm"),
        f("tip_max_mm")
    );
    assert!((f("pressure_mae_kpa") - 15.70).abs() < 0.01, "{all}");
    assert!((f("tip_mae_mm") - 14.04).abs() < 0.01, "{all}");
}

#[test]
fn validate_bad_data_files_exit_2_with_a_clear_message() {
    let dir = temp_dir("baddata");
    let h = "trial,module,x_mm,y_mm,z_mm,p1_kpa,p2_kpa,p3_kpa";
    let cases: &[(&str, String, &[&str])] = &[
        ("empty.csv", format!("{h}\n"), &["empty data set"]),
        (
            "cell.csv",
            format!("{h}\n1,1,0,58,0,1,2,3\n2,1,0,fifty,0,1,2,3\n"),
            &["line 3", "column 4 (y_mm)", "not a number", "fifty"],
        ),
        (
            "col.csv",
            "trial,module,x_mm,y_mm,p1_kpa,p2_kpa,p3_kpa\n1,1,0,58,1,2,3\n".into(),
            &["missing column \"z_mm\""],
        ),
        (
            "two.csv",
            format!("{h}\n1,1,0,58,0,1,2,3\n1,2,0,58,0,1,2,3\n"),
            &["gives module 2, but robot \"stiff-flop-module\" has 1 module"],
        ),
        (
            "dup.csv",
            format!("{h}\n1,1,0,58,0,1,2,3\n1,1,0,58,0,1,2,3\n"),
            &["line 3", "module 1 twice"],
        ),
        (
            "split.csv",
            format!("{h},split\n1,1,0,58,0,1,2,3,holdout\n"),
            &["line 2", "unknown split", "holdout"],
        ),
    ];
    for (name, content, needles) in cases {
        let p = dir.join(name);
        std::fs::write(&p, content).unwrap();
        let o = softarm(&[
            "validate",
            "--robot",
            "stiff-flop-module",
            "--data",
            path_str(&p),
        ]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        assert!(stderr(&o).contains(path_str(&p)), "{name}: {}", stderr(&o));
        for n in *needles {
            assert!(
                stderr(&o).contains(n),
                "{name}: {:?} lacks {n:?}",
                stderr(&o)
            );
        }
    }
    let o = softarm(&[
        "validate",
        "--robot",
        "stiff-flop-module",
        "--data",
        "/nonexistent.csv",
    ]);
    assert_fails(&o, 2, "cannot read data set /nonexistent.csv");
    let o = softarm(&["validate", "--robot", "no-such-robot", "--data", DATASET]);
    assert_eq!(o.status.code(), Some(2));
}

/// A trial outside the model's domain is counted in the table, listed on stderr, exit status 1.
#[test]
fn validate_counts_failed_trials_and_exits_1() {
    let dir = temp_dir("fail");
    let p = dir.join("fail.csv");
    std::fs::write(
        &p,
        "trial,module,x_mm,y_mm,z_mm,p1_kpa,p2_kpa,p3_kpa\nok,1,0,58.7,0,0,0,0\nfar,1,0,-500,0,50000,0,0\n",
    )
    .unwrap();
    let o = softarm(&[
        "validate",
        "--robot",
        "stiff-flop-module",
        "--data",
        path_str(&p),
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["all"][0]["inverse_failed"], 1);
    assert_eq!(v["all"][0]["forward_failed"], 1);
    assert_eq!(v["all"][0]["trials"], 2);
    assert!(
        stderr(&o).contains("trial far: inverse statics failed"),
        "{}",
        stderr(&o)
    );
    assert!(
        stderr(&o).contains("trial far: forward statics failed"),
        "{}",
        stderr(&o)
    );
    assert!(
        stderr(&o).contains("1 of 2 trials failed"),
        "{}",
        stderr(&o)
    );
    // Groups without trials: figures null, counts 0.
    assert!(v["train"][0]["pressure_mae_kpa"].is_null());
    assert_eq!(v["train"][0]["trials"], 0);
}

const LOAD1_LOG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../../shared/data/stiff-flop-load1.csv"
);
const LOAD1_EXAMPLE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../examples/stiff-flop-load1-dataset.csv"
);
const LOAD1_AT: &str = "8.9,15.7,18.1,26.7,30,33,36.3,42.4,44.8,52.4,55";

/// `softarm import stiff-flop-log <log> --at <at> --split <split> --out <out>` with the settings
/// of the committed data sets (0.5 s windows, the running-sum clock, the coil offset and rest
/// point of the STIFF-FLOP set-up), and `extra`.
fn import_stiff_flop_log(log: &str, at: &str, split: &str, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "import",
        "stiff-flop-log",
        log,
        "--at",
        at,
        "--window-s",
        "0.5",
        "--clock",
        "running-sum",
        "--coil-offset-mm",
        "14.514,0,0",
        "--rest-point-mm",
        "0,58.5,0",
        "--split",
        split,
        "--out",
        path_str(out),
    ];
    args.extend_from_slice(extra);
    softarm(&args)
}

/// [`import_stiff_flop_log`] of the loaded log, unsplit.
fn import_load1(out: &Path, extra: &[&str]) -> Output {
    import_stiff_flop_log(LOAD1_LOG, LOAD1_AT, "none", out, extra)
}

/// The loaded log (Load1; TMTDyn, this product includes software developed by the S.M.Hadi
/// Sadati): the README's command regenerates the committed data set byte for byte, every force
/// at the sensor's far end (0, 14.5, 0) mm of the tip frame; `--sensor-length-mm 0` puts it at
/// the tip and the prediction error grows (the lever's bending moment is lost); the output never
/// replaces the input log.
#[test]
fn load1_import_places_the_wrench_at_the_sensor_far_end() {
    let dir = temp_dir("load1");
    let out = dir.join("load1.csv");
    let o = import_load1(&out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let written = std::fs::read_to_string(&out).unwrap();
    assert_eq!(written, std::fs::read_to_string(LOAD1_EXAMPLE).unwrap());
    let d = DataSet::load(&out).unwrap();
    assert_eq!(d.len(), 11);
    for t in &d.rows {
        let l = t.modules[0].load.expect("a measured load");
        let p = l.point_tip_m.expect("a load point");
        assert!(
            (p[1] - 0.0145).abs() < 1e-15 && p[0] == 0.0 && p[2] == 0.0,
            "{p:?}"
        );
    }
    let at_tip = dir.join("tip.csv");
    let o = import_load1(&at_tip, &["--sensor-length-mm", "0"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let tip = DataSet::load(&at_tip).unwrap();
    assert!(tip
        .rows
        .iter()
        .all(|t| t.modules[0].load.unwrap().point_tip_m == Some([0.0; 3])));
    let fitted = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/stiff-flop-module-fitted.toml"
    );
    let tip_mae = |data: &Path| {
        let o = softarm(&[
            "validate",
            "--robot",
            fitted,
            "--data",
            path_str(data),
            "--json",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
        v["all"][0]["tip_mae_mm"].as_f64().unwrap()
    };
    let (far, near) = (tip_mae(&out), tip_mae(&at_tip));
    // README: 5.58 mm with the lever, 8.81 mm without.
    assert!((far - 5.58).abs() < 0.01, "{far}");
    assert!((near - 8.81).abs() < 0.01, "{near}");
    let o = import_load1(Path::new(LOAD1_LOG), &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("is the input") && stderr(&o).contains("refusing to overwrite"),
        "{}",
        stderr(&o)
    );
    let o = import_load1(&dir.join("nan.csv"), &["--sensor-length-mm", "NaN"]);
    assert_fails(&o, 2, "--sensor-length-mm");
    assert!(!dir.join("nan.csv").exists());
}

/// `validate --trials`: one row per trial with its pressurised channels and force magnitude,
/// in the table and in the JSON (`trials`), the summary groups unchanged.
#[test]
fn validate_trials_lists_channels_force_and_errors() {
    let fitted = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/stiff-flop-module-fitted.toml"
    );
    let o = softarm(&[
        "validate",
        "--robot",
        fitted,
        "--data",
        LOAD1_EXAMPLE,
        "--trials",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let rows = v["trials"].as_array().unwrap();
    assert_eq!(rows.len(), 11);
    let d = DataSet::load(LOAD1_EXAMPLE).unwrap();
    let mut tips = Vec::new();
    for (r, t) in rows.iter().zip(&d.rows) {
        assert_eq!(r["trial"], json_str(&t.id));
        assert_eq!(
            r["pressurised_channels"].as_u64().unwrap() as usize,
            t.pressurised_channels(0, 5e3)
        );
        assert!((r["force_n"].as_f64().unwrap() - t.force_magnitude_n(0)).abs() < 1e-15);
        tips.push(r["tip_mm"].as_f64().unwrap());
    }
    let mean = tips.iter().sum::<f64>() / tips.len() as f64;
    assert!((mean - v["all"][0]["tip_mae_mm"].as_f64().unwrap()).abs() < 1e-12);
    // Trial 5 (two channels): the largest error.
    assert_eq!(rows[4]["pressurised_channels"], 2);
    assert!(tips.iter().all(|t| *t <= tips[4]));
    let o = softarm(&[
        "validate",
        "--robot",
        fitted,
        "--data",
        LOAD1_EXAMPLE,
        "--trials",
    ]);
    assert!(o.status.success());
    let table = stdout(&o);
    assert!(table.contains(
        "trial  split  module  channels  force_n  pressure_mae_kpa  pressure_max_kpa  tip_mm"
    ));
    assert!(table.contains("bounded inverse (pressures within the bounds)"));
    // The module table (4 lines), the bounded inverse's lines (4), a blank line and the
    // per-trial heading (2), the per-trial column heading and the 11 trials.
    assert_eq!(table.lines().count(), 4 + 4 + 2 + 1 + 11, "{table}");
}

fn json_str(s: &str) -> Value {
    Value::String(s.to_string())
}
