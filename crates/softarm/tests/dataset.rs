//! Data sets, the import of STIFF-FLOP tracker logs and validation (the parts without
//! parameter derivatives).
//!
//! The real log is `../shared/data/stiff-flop-noload.csv` and its published equilibria
//! `stiff-flop-noload-equilibria.csv` (TMTDyn, github.com/smhadisadati/TMTDyn; this product
//! includes software developed by the S.M.Hadi Sadati). Tolerances are stated where they are used.

use softarm::dataset::{DataSet, DataSetError, ModuleRecord, Split, TipLoad, Trial};
use softarm::loads::Loads;
use softarm::statics::{Arm, ForwardOptions};
use softarm::tracker::{
    convert, Clock, Conversion, ImportOptions, SplitRule, SteadyOptions, TrackerError, TrackerLog,
    REPOSITORY_COIL_OFFSET_M,
};
use softarm::validation::{validate, FailedStatics};
use softarm::{ModuleIndex, Robot};

const LOG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../../shared/data/stiff-flop-noload.csv"
);
const EQUILIBRIA: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../../shared/data/stiff-flop-noload-equilibria.csv"
);
const INSTANTS: [f64; 9] = [8.7, 15.15, 21.7, 26.2, 31.1, 35.1, 39.2, 44.6, 50.9];

/// The `samples` column of the equilibria file.
fn equilibria_sample_counts() -> Vec<usize> {
    let mut rdr = csv::Reader::from_path(EQUILIBRIA).unwrap();
    let col = rdr
        .headers()
        .unwrap()
        .iter()
        .position(|h| h == "samples")
        .unwrap();
    rdr.records()
        .map(|r| r.unwrap()[col].parse().unwrap())
        .collect()
}

fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs {b} (tolerance {tol})");
}

// ------------------------------------------------------------------------- import vs published

/// The importer, on the running-sum clock, averages exactly the samples of the published
/// equilibria file (10 per instant, same mean times and columns), and converts them like the
/// file's averages: positions and pressures agree to 1e-9 (mm, kPa).
#[test]
fn import_reproduces_the_published_equilibria() {
    let log = TrackerLog::load(LOG).unwrap();
    // The equilibria file has the log's columns (plus t_equil_s and samples, ignored).
    let eq = TrackerLog::load(EQUILIBRIA).unwrap();
    let counts = equilibria_sample_counts();
    assert_eq!(eq.samples.len(), 9);
    for conversion in [
        Conversion::default(),
        Conversion {
            coil_offset_tip_m: [0.0; 3],
            rest_point_m: None,
            ..Conversion::default()
        },
        Conversion {
            coil_offset_tip_m: REPOSITORY_COIL_OFFSET_M,
            rest_point_m: Some([0.0, 0.0585, 0.0]),
            ..Conversion::default()
        },
    ] {
        let options = ImportOptions {
            window_s: 0.5,
            clock: Clock::RunningSum,
            conversion,
            split: SplitRule::Alternate,
        };
        let imported = log.import(&INSTANTS, &options).unwrap();
        assert_eq!(imported.dataset.len(), 9);
        let (mut dx_max, mut dp_max) = (0.0f64, 0.0f64);
        for (k, (trial, window)) in imported
            .dataset
            .rows
            .iter()
            .zip(&imported.windows)
            .enumerate()
        {
            assert_eq!(trial.id, (k + 1).to_string());
            assert_eq!(
                trial.split,
                if k % 2 == 0 {
                    Split::Train
                } else {
                    Split::Test
                }
            );
            assert_eq!(window.samples, counts[k], "instant {}", INSTANTS[k]);
            let file = &eq.samples[k];
            // The raw means: same samples, same mean. The file prints positions (3 decimals) and
            // quaternions (5) exactly — means of 10 values with 2 and 4 decimals — but rounds the
            // pressures to 5 decimals (their means have 6): half a unit of the 5th decimal.
            assert_close(window.mean.time_s, file.time_s, 1e-9, "mean time");
            for i in 0..3 {
                assert_close(
                    window.mean.pressures_bar[i],
                    file.pressures_bar[i],
                    5e-6 + 1e-12,
                    "p bar",
                );
                assert_close(window.mean.tip_mm[i], file.tip_mm[i], 1e-9, "tip");
                assert_close(window.mean.base_mm[i], file.base_mm[i], 1e-9, "base");
            }
            for i in 0..4 {
                assert_close(
                    window.mean.tip_quaternion[i],
                    file.tip_quaternion[i],
                    1e-9,
                    "q",
                );
            }
            let expected = convert(log.reference(), file, &options.conversion);
            let got = &trial.modules[0];
            for i in 0..3 {
                assert_close(
                    got.position_world_m[i] * 1e3,
                    expected.position_world_m[i] * 1e3,
                    1e-9,
                    "position [mm]",
                );
                // The file's pressures are rounded to 1e-5 bar = 1e-3 kPa: half of that.
                assert_close(
                    got.pressures_pa[i] / 1e3,
                    expected.pressures_pa[i] / 1e3,
                    5e-4 + 1e-9,
                    "pressure [kPa]",
                );
                // From the file's own rounding of our means, exactly the same pressures.
                let rounded = window.mean.pressures_bar[i];
                let rounded = (rounded * 1e5).round() / 1e5;
                let from_rounded = (rounded - log.reference().pressures_bar[i]) * 1e2;
                assert_close(
                    from_rounded,
                    expected.pressures_pa[i] / 1e3,
                    1e-9,
                    "rounded p",
                );
            }
            for i in 0..3 {
                dx_max = dx_max
                    .max((got.position_world_m[i] - expected.position_world_m[i]).abs() * 1e3);
                dp_max = dp_max.max((got.pressures_pa[i] - expected.pressures_pa[i]).abs() / 1e3);
            }
            assert!(got.load.is_none(), "no force/torque columns, no load");
        }
        eprintln!("running-sum clock vs published equilibria ({conversion:?}): max |Δx| = {dx_max:.3e} mm, max |Δp| = {dp_max:.3e} kPa");
    }
}

/// The logged clock puts both ends of every window exactly ±0.25 s from the instant: 11 samples,
/// a mean within the noise of the published one (0.1 mm, 0.5 kPa).
#[test]
fn logged_clock_takes_the_closed_window_of_eleven_samples() {
    let log = TrackerLog::load(LOG).unwrap();
    let eq = TrackerLog::load(EQUILIBRIA).unwrap();
    let conversion = Conversion::default();
    let imported = log
        .import(
            &INSTANTS,
            &ImportOptions {
                conversion,
                ..ImportOptions::default()
            },
        )
        .unwrap();
    let (mut dx_max, mut dp_max) = (0.0f64, 0.0f64);
    for (k, w) in imported.windows.iter().enumerate() {
        assert_eq!(w.samples, 11);
        assert_close(w.mean.time_s, INSTANTS[k], 1e-9, "mean time");
        let expected = convert(log.reference(), &eq.samples[k], &conversion);
        let got = &imported.dataset.rows[k].modules[0];
        for i in 0..3 {
            assert_close(
                got.position_world_m[i] * 1e3,
                expected.position_world_m[i] * 1e3,
                0.1,
                "position",
            );
            assert_close(
                got.pressures_pa[i] / 1e3,
                expected.pressures_pa[i] / 1e3,
                0.5,
                "p",
            );
            dx_max =
                dx_max.max((got.position_world_m[i] - expected.position_world_m[i]).abs() * 1e3);
            dp_max = dp_max.max((got.pressures_pa[i] - expected.pressures_pa[i]).abs() / 1e3);
        }
    }
    eprintln!("logged clock vs published equilibria: max |Δx| = {dx_max:.4} mm, max |Δp| = {dp_max:.4} kPa");
}

/// The conversion of the first published equilibrium by hand: channel p0 actuated by ~35.9 kPa,
/// its pair at ψ = 90° (model −z) lengthens and bends the module towards +z.
#[test]
fn conversion_of_the_first_equilibrium_by_hand() {
    let log = TrackerLog::load(LOG).unwrap();
    let eq = TrackerLog::load(EQUILIBRIA).unwrap();
    let r = convert(log.reference(), &eq.samples[0], &Conversion::default());
    assert_close(r.pressures_pa[0], (1.3869 - 1.02791) * 1e5, 1e-6, "p1 [Pa]");
    assert_close(
        r.pressures_pa[1],
        (1.02038 - 1.02396) * 1e5,
        1e-6,
        "p2 [Pa]",
    );
    assert_close(
        r.pressures_pa[2],
        (1.03949 - 1.03679) * 1e5,
        1e-6,
        "p3 [Pa]",
    );
    // Zero coil offset: the tip − base vector in model axes (x, z, −y).
    let raw = convert(
        log.reference(),
        &eq.samples[0],
        &Conversion {
            coil_offset_tip_m: [0.0; 3],
            rest_point_m: None,
            ..Conversion::default()
        },
    );
    let d = [1.424 - 0.494, -7.568 - 0.654, -90.272 + 157.204];
    assert_close(raw.position_world_m[0] * 1e3, d[0], 1e-9, "x");
    assert_close(raw.position_world_m[1] * 1e3, d[2], 1e-9, "y");
    assert_close(raw.position_world_m[2] * 1e3, -d[1], 1e-9, "z");
    assert!(raw.position_world_m[2] > 0.008, "bends towards +z");
    // Sample 0 itself sits at the rest point.
    let rest = [0.0, 0.0585, 0.0];
    let r0 = convert(
        log.reference(),
        log.reference(),
        &Conversion {
            coil_offset_tip_m: REPOSITORY_COIL_OFFSET_M,
            rest_point_m: Some(rest),
            ..Conversion::default()
        },
    );
    for i in 0..3 {
        assert_close(r0.position_world_m[i], rest[i], 1e-15, "rest point");
        assert_eq!(r0.pressures_pa[i], 0.0);
    }
}

// ------------------------------------------------------------------------- steady states

/// Detection with the default tolerances finds 19 disjoint plateaus (9 actuated, 10 at zero
/// pressure between them), each published instant inside exactly one of them.
#[test]
fn steady_state_detection_finds_the_nine_published_instants() {
    let log = TrackerLog::load(LOG).unwrap();
    let plateaus = log.detect_steady_states(&SteadyOptions::default()).unwrap();
    for w in plateaus.windows(2) {
        assert!(w[0].end_s < w[1].start_s, "disjoint, in time order: {w:?}");
    }
    for p in &plateaus {
        assert!(p.end_s - p.start_s >= 0.5 - 1e-9, "{p:?}");
        assert_close(p.instant_s, 0.5 * (p.start_s + p.end_s), 1e-12, "middle");
    }
    for t in INSTANTS {
        let n = plateaus
            .iter()
            .filter(|p| p.start_s <= t && t <= p.end_s)
            .count();
        assert_eq!(n, 1, "instant {t} s in {n} plateaus: {plateaus:?}");
    }
    assert_eq!(plateaus.len(), 19, "{plateaus:?}");
    // The plateaus that hold a published instant are the actuated ones (> 20 kPa on a channel).
    let imported = log
        .import(
            &plateaus.iter().map(|p| p.instant_s).collect::<Vec<_>>(),
            &ImportOptions::default(),
        )
        .unwrap();
    for (p, t) in plateaus.iter().zip(&imported.dataset.rows) {
        let actuated = t.modules[0].pressures_pa.iter().any(|v| *v > 20e3);
        let published = INSTANTS.iter().any(|i| p.start_s <= *i && *i <= p.end_s);
        assert_eq!(actuated, published, "{p:?}");
    }
}

// ------------------------------------------------------------------------- synthetic logs

const HEADER: &str = "time_s,p0_bar,p1_bar,p2_bar,base_x_mm,base_y_mm,base_z_mm,base_q0,base_qx,base_qy,base_qz,tip_x_mm,tip_y_mm,tip_z_mm,tip_q0,tip_qx,tip_qy,tip_qz";

/// Hamilton product `a ⊗ b` (scalar first).
fn qmul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// Sample 0 with an arbitrary tip orientation q0 and sensor tare; from t = 0.05 s the tip is
/// turned by 90° about tracker z (= model y) relative to q0 and the sensor reads tare + (1, 0, 0)
/// N and tare + (0, 0, 100) N·mm. Columns shuffled, an unknown column added.
fn synthetic_ft_log() -> String {
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let q0 = {
        // 180° about an oblique axis, like the real coil (q0 ≈ 0).
        let a: [f64; 3] = [0.1, -0.3, -0.95];
        let n = a.iter().map(|v| v * v).sum::<f64>().sqrt();
        [0.0, a[0] / n, a[1] / n, a[2] / n]
    };
    let q_rel = [h, 0.0, 0.0, h];
    let q1 = qmul(q_rel, q0);
    let tare = [0.3, -0.2, 0.1, 5.0, -4.0, 3.0];
    let mut s = String::from("note,mz_nmm,my_nmm,mx_nmm,fz_n,fy_n,fx_n,");
    s.push_str(HEADER);
    s.push('\n');
    for k in 0..=20 {
        let t = k as f64 * 0.05;
        let (q, ft, p, tip) = if k == 0 {
            (q0, tare, [1.02, 1.03, 1.04], [1.0, 2.0, -90.0])
        } else {
            let mut ft = tare;
            ft[0] += 1.0;
            ft[5] += 100.0;
            (q1, ft, [1.52, 1.03, 1.04], [5.0, 2.0, -92.0])
        };
        s.push_str(&format!(
            "x,{},{},{},{},{},{},{t},{},{},{},0.5,0.7,-157.2,0.01,-0.14,-0.99,-0.99,{},{},{},{},{},{},{}\n",
            ft[5], ft[4], ft[3], ft[2], ft[1], ft[0], p[0], p[1], p[2], tip[0], tip[1], tip[2], q[0],
            q[1], q[2], q[3]
        ));
    }
    s
}

/// A known sensor reading and tip rotation give the expected world-frame load, and the coil
/// offset turns with the tip.
#[test]
fn force_torque_is_rotated_into_the_world_frame() {
    let log = TrackerLog::from_csv_str(&synthetic_ft_log(), "synthetic.csv").unwrap();
    assert!(log.has_force_torque());
    let imported = log.import(&[0.5], &ImportOptions::default()).unwrap();
    assert_eq!(imported.windows[0].samples, 11);
    let r = imported.dataset.rows[0].modules[0];
    // R_rel = 90° about tracker z: tracker x → tracker y → model −z; tracker z = model y.
    let load = r.load.expect("a load");
    let expect_f = [0.0, 0.0, -1.0];
    let expect_m = [0.0, 0.1, 0.0];
    for i in 0..3 {
        assert_close(load.force_world_n[i], expect_f[i], 1e-12, "force [N]");
        assert_close(load.moment_world_nm[i], expect_m[i], 1e-12, "moment [N·m]");
    }
    // The force acts at the sensor's far end, 14.5 mm along the module axis beyond the tip.
    assert_eq!(load.point_tip_m, Some([0.0, 0.0145, 0.0]));
    let at_tip = ImportOptions {
        conversion: Conversion {
            load_point_tip_m: None,
            ..Conversion::default()
        },
        ..ImportOptions::default()
    };
    let bare = log.import(&[0.5], &at_tip).unwrap();
    assert_eq!(
        bare.dataset.rows[0].modules[0].load.unwrap().point_tip_m,
        None
    );
    assert_close(r.pressures_pa[0], 0.5e5, 1e-6, "gauge p1");
    // Coil (5 − 0.5, 2 − 0.7, −92 + 157.2) mm → model (4.5, 65.2, −1.3) mm; the offset
    // (14.514, 0, 0) mm turned by R_rel is (0, 0, −14.514) mm in model axes.
    let expect_x = [4.5, 65.2, -1.3 + 14.514];
    for i in 0..3 {
        assert_close(
            r.position_world_m[i] * 1e3,
            expect_x[i],
            1e-9,
            "position [mm]",
        );
    }
}

/// `text` with the cell of column `column` on file line `line` (from 1) replaced.
fn set_cell(text: &str, line: usize, column: &str, value: &str) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let col = lines[0].split(',').position(|h| h == column).unwrap();
    let mut cells: Vec<String> = lines[line - 1].split(',').map(String::from).collect();
    cells[col] = value.to_string();
    lines[line - 1] = cells.join(",");
    lines.join("\n") + "\n"
}

fn log_error(text: &str) -> TrackerError {
    TrackerLog::from_csv_str(text, "bad.csv").unwrap_err()
}

#[test]
fn malformed_logs_give_clear_errors() {
    let good = synthetic_ft_log();
    // A missing column.
    let e = log_error(&good.replace(",tip_qz", ",something_else"));
    assert!(
        matches!(
            e,
            TrackerError::MissingColumn {
                column: "tip_qz",
                ..
            }
        ),
        "{e}"
    );
    assert!(
        e.to_string().contains("bad.csv") && e.to_string().contains("tip_qz"),
        "{e}"
    );
    // Incomplete force/torque columns.
    let e = log_error(&good.replacen("fy_n", "fy", 1));
    assert!(
        matches!(
            e,
            TrackerError::IncompleteForceTorque { column: "fy_n", .. }
        ),
        "{e}"
    );
    // A non-numeric cell on line 4 (the third sample), column tip_y_mm.
    let e = log_error(&set_cell(&good, 4, "tip_y_mm", "n/a"));
    let msg = e.to_string();
    assert!(
        matches!(e, TrackerError::BadCell { line: 4, .. })
            && msg.contains("line 4")
            && msg.contains("tip_y_mm")
            && msg.contains("n/a"),
        "{msg}"
    );
    // NaN is not a number the importer accepts.
    let e = log_error(&set_cell(&good, 2, "base_x_mm", "NaN"));
    assert!(matches!(e, TrackerError::BadCell { line: 2, .. }), "{e}");
    assert!(e.to_string().contains("not a finite number"), "{e}");
    // Empty: header only, and nothing at all.
    let header_only = good.lines().next().unwrap().to_string() + "\n";
    assert!(matches!(
        log_error(&header_only),
        TrackerError::Empty { .. }
    ));
    assert!(matches!(log_error(""), TrackerError::MissingColumn { .. }));
    // Times going backwards.
    let e = log_error(&set_cell(&good, 4, "time_s", "0.01"));
    assert!(
        matches!(e, TrackerError::TimeNotIncreasing { line: 4, .. }),
        "{e}"
    );
    // A ragged row.
    let e = log_error(&(good.clone() + "1,2,3\n"));
    assert!(matches!(e, TrackerError::Csv { .. }), "{e}");
    // An instant outside the log.
    let log = TrackerLog::from_csv_str(&good, "good.csv").unwrap();
    let e = log
        .import(&[0.5, 7.0], &ImportOptions::default())
        .unwrap_err();
    assert!(
        matches!(e, TrackerError::InstantOutsideLog { .. })
            && e.to_string().contains("7 s is outside the log (0..1 s)"),
        "{e}"
    );
    // No instant; a bad window.
    assert!(log.import(&[], &ImportOptions::default()).is_err());
    let bad_window = ImportOptions {
        window_s: 0.0,
        ..ImportOptions::default()
    };
    assert!(matches!(
        log.import(&[0.5], &bad_window),
        Err(TrackerError::Option(_))
    ));
    // A file that does not exist.
    assert!(matches!(
        TrackerLog::load("/nonexistent/log.csv"),
        Err(TrackerError::Io { .. })
    ));
}

/// The running-sum clock refuses a non-uniform log instead of inventing times.
#[test]
fn running_sum_clock_needs_a_uniform_log() {
    let text = set_cell(&synthetic_ft_log(), 6, "time_s", "0.23");
    let log = TrackerLog::from_csv_str(&text, "jitter.csv").unwrap();
    let e = log.average(0.5, 0.5, Clock::RunningSum).unwrap_err();
    assert!(
        matches!(e, TrackerError::IrregularClock { line: 6, .. }),
        "{e}"
    );
    assert!(log.average(0.5, 0.5, Clock::Logged).is_ok());
}

// ------------------------------------------------------------------------- data-set files

fn record(x_mm: [f64; 3], p_kpa: [f64; 3], load: Option<TipLoad>) -> ModuleRecord {
    ModuleRecord {
        position_world_m: x_mm.map(|v| v / 1e3),
        pressures_pa: p_kpa.map(|v| v * 1e3),
        load,
    }
}

#[test]
fn data_set_round_trips_through_csv() {
    let load = TipLoad {
        force_world_n: [0.1, -0.2, 0.3],
        moment_world_nm: [1e-3, 0.0, -2.5e-3],
        point_tip_m: None,
    };
    let d = DataSet {
        rows: vec![
            Trial {
                id: "a".into(),
                split: Split::Train,
                modules: vec![
                    record([1.0, 2.0, 3.0], [10.0, 0.1 + 0.2, 30.0], Some(load)),
                    record([4.0, 5.0, 6.0], [1e-9, 0.0, 3.0], None),
                ],
            },
            Trial {
                id: "b, with a comma".into(),
                split: Split::Unspecified,
                modules: vec![
                    record([7.0, 8.0, 9.0], [1.0, 2.0, 3.0], None),
                    record(
                        [-1.0, -2.0, -3.0],
                        [4.0, 5.0, 6.0],
                        Some(TipLoad::default()),
                    ),
                ],
            },
        ],
    };
    let text = d.to_csv_string();
    assert!(text.starts_with(
        "trial,module,x_mm,y_mm,z_mm,p1_kpa,p2_kpa,p3_kpa,fx_n,fy_n,fz_n,mx_nmm,my_nmm,mz_nmm,split\n"
    ));
    let back = DataSet::from_csv_str(&text, "rt.csv").unwrap();
    assert_eq!(back.len(), 2);
    for (t, u) in d.rows.iter().zip(&back.rows) {
        assert_eq!(t.id, u.id);
        assert_eq!(t.split, u.split);
        for (a, b) in t.modules.iter().zip(&u.modules) {
            for i in 0..3 {
                // mm ↔ m and kPa ↔ Pa are not exact inverses in binary: a few ulp.
                assert_close(a.position_world_m[i], b.position_world_m[i], 1e-15, "x");
                assert_close(a.pressures_pa[i], b.pressures_pa[i], 1e-10, "p");
            }
            assert_eq!(a.load.is_some(), b.load.is_some());
            if let (Some(la), Some(lb)) = (a.load, b.load) {
                for i in 0..3 {
                    assert_eq!(la.force_world_n[i], lb.force_world_n[i]);
                    assert_close(la.moment_world_nm[i], lb.moment_world_nm[i], 1e-18, "m");
                }
            }
        }
    }
    // The loads of a trial as statics input.
    let robot = Robot::load("stiff-flop-2016").unwrap();
    let loads = back.rows[0].loads(&robot);
    assert_eq!(loads.forces.len(), 1);
    assert_eq!(loads.moments.len(), 1);
    assert_eq!(loads.forces[0].point_tip_m, [0.0; 3]);
}

/// Load points: written in mm in the module's tip frame, read back to a few ulp, given per row
/// or taken from the robot's default (`load_point_mm`, here the sensor's far end); a partial point or a
/// point without a load is refused naming the line and column.
#[test]
fn load_points_round_trip_and_default_to_the_robot_load_point() {
    let at = |p: Option<[f64; 3]>| TipLoad {
        force_world_n: [0.1, 0.0, -0.2],
        moment_world_nm: [0.0; 3],
        point_tip_m: p,
    };
    let d = DataSet {
        rows: vec![
            Trial {
                id: "a".into(),
                split: Split::Unspecified,
                modules: vec![record(
                    [1.0, 2.0, 3.0],
                    [10.0, 0.0, 0.0],
                    Some(at(Some([0.001, 0.0145, -0.002]))),
                )],
            },
            Trial {
                id: "b".into(),
                split: Split::Unspecified,
                modules: vec![record([1.0, 2.0, 3.0], [0.0; 3], Some(at(None)))],
            },
        ],
    };
    let text = d.to_csv_string();
    assert!(
        text.starts_with("trial,module,x_mm,y_mm,z_mm,p1_kpa,p2_kpa,p3_kpa,fx_n,fy_n,fz_n,mx_nmm,my_nmm,mz_nmm,load_point_x_mm,load_point_y_mm,load_point_z_mm\n"),
        "{text}"
    );
    assert!(text.contains(",1,14.5,-2\n"), "{text}");
    assert!(text.ends_with(",,,\n"), "{text}");
    let back = DataSet::from_csv_str(&text, "points.csv").unwrap();
    let p = back.rows[0].modules[0].load.unwrap().point_tip_m.unwrap();
    for (a, b) in p.iter().zip([0.001, 0.0145, -0.002]) {
        assert_close(*a, b, 1e-17, "load point");
    }
    assert_eq!(back.rows[1].modules[0].load.unwrap().point_tip_m, None);

    let robot = Robot::load("stiff-flop-module").unwrap();
    assert_eq!(
        robot.modules()[0].load_point_m(),
        robot.modules()[0].tracked_point_m()
    );
    let own = back.rows[0].loads(&robot);
    assert_eq!(own.forces[0].point_tip_m, p);
    let default = back.rows[1].loads(&robot);
    assert_eq!(
        default.forces[0].point_tip_m,
        robot.modules()[0].tracked_point_m()
    );
    let text_tip = softarm::description::builtin_toml("stiff-flop-module")
        .unwrap()
        .replace(
            "load_point_mm = [0.0, 14.5, 0.0]",
            "load_point_mm = \"tip\"",
        );
    let tip = back.rows[1].loads(&Robot::from_toml_str(&text_tip, "tip").unwrap());
    assert_eq!(tip.forces[0].point_tip_m, [0.0; 3]);

    let partial = "trial,module,x_mm,y_mm,z_mm,p1_kpa,p2_kpa,p3_kpa,fx_n,load_point_x_mm,load_point_y_mm,load_point_z_mm\na,1,0,0,0,0,0,0,1,0,,0\n";
    let e = DataSet::from_csv_str(partial, "partial.csv")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("partial.csv: line 2, column 11 (load_point_y_mm)"),
        "{e}"
    );
    assert!(e.contains("needs all three"), "{e}");
    let bare = "trial,module,x_mm,y_mm,z_mm,p1_kpa,p2_kpa,p3_kpa,fx_n,load_point_x_mm,load_point_y_mm,load_point_z_mm\na,1,0,0,0,0,0,0,,0,1,0\n";
    let e = DataSet::from_csv_str(bare, "bare.csv")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("line 2, column 10 (load_point_x_mm)") && e.contains("without a load"),
        "{e}"
    );
    let nan = "trial,module,x_mm,y_mm,z_mm,p1_kpa,p2_kpa,p3_kpa,fx_n,load_point_x_mm,load_point_y_mm,load_point_z_mm\na,1,0,0,0,0,0,0,1,0,NaN,0\n";
    let e = DataSet::from_csv_str(nan, "nan.csv")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("column 11 (load_point_y_mm)") && e.contains("not a finite number"),
        "{e}"
    );
}

#[test]
fn data_set_columns_in_any_order_unknown_ignored_case_insensitive_split() {
    let text = "\
split,p3_kpa,comment,module,trial,z_mm,y_mm,x_mm,p2_kpa,p1_kpa,fz_n
TRAIN,3,hello,2,t1,0.3,0.2,0.1,2,1,
 train ,3,,1,t1,0.3,0.2,0.1,2,1,0.5
test,6,,1,t2,0.6,0.5,0.4,5,4,
test,6,,2,t2,0.6,0.5,0.4,5,4,
";
    let d = DataSet::from_csv_str(text, "any.csv").unwrap();
    assert_eq!(d.len(), 2);
    assert_eq!(d.module_count(), 2);
    assert_eq!(d.rows[0].split, Split::Train);
    assert_eq!(d.rows[1].split, Split::Test);
    // Module 1 of t1 was given second: records are ordered by module number.
    let m1 = d.rows[0].modules[0];
    assert_eq!(m1.load.unwrap().force_world_n, [0.0, 0.0, 0.5]);
    assert!(d.rows[0].modules[1].load.is_none());
    assert_eq!(m1.pressures_pa, [1e3, 2e3, 3e3]);
    assert_close(m1.position_world_m[0], 1e-4, 1e-18, "x");
}

fn data_error(text: &str) -> String {
    let e: DataSetError = DataSet::from_csv_str(text, "bad.csv").unwrap_err();
    e.to_string()
}

#[test]
fn bad_data_sets_give_clear_errors() {
    let h = "trial,module,x_mm,y_mm,z_mm,p1_kpa,p2_kpa,p3_kpa";
    let row = "1,1,0,58,0,1,2,3";
    let cases: &[(String, &[&str])] = &[
        (format!("{h}\n"), &["bad.csv", "empty data set"]),
        (String::new(), &["missing column \"trial\""]),
        (
            "trial,module,x_mm,y_mm,z_mm,p1_kpa,p2_kpa\n1,1,0,0,0,1,2\n".to_string(),
            &["line 1", "missing column \"p3_kpa\""],
        ),
        (
            format!("{h}\n{row}\n2,1,0,58,zero,1,2,3\n"),
            &["line 3", "column 5 (z_mm)", "not a number", "zero"],
        ),
        (
            format!("{h}\n{row}\n2,1,0,58,0,NaN,2,3\n"),
            &["line 3", "p1_kpa", "not a finite number"],
        ),
        (
            format!("{h}\n{row}\n2,1,0,58,0,1,inf,3\n"),
            &["line 3", "p2_kpa", "not a finite number"],
        ),
        (
            format!("{h}\n{row}\n2,1,0,58,0,1,2,\n"),
            &["line 3", "p3_kpa", "empty cell"],
        ),
        (
            format!("{h}\n{row}\n2,0,0,58,0,1,2,3\n"),
            &["line 3", "module", "not a module number"],
        ),
        (
            format!("{h}\n{row}\n2,x,0,58,0,1,2,3\n"),
            &["line 3", "not a module number"],
        ),
        (
            format!("{h}\n{row}\n,1,0,58,0,1,2,3\n"),
            &["line 3", "empty trial id"],
        ),
        (
            format!("{h}\n{row}\n{row}\n"),
            &[
                "line 3",
                "trial \"1\" gives module 1 twice (first on line 2)",
            ],
        ),
        (
            format!("{h}\n{row}\n1,2,0,58,0,1,2,3\n2,2,0,58,0,1,2,3\n"),
            &["line 4", "trial \"2\" has no row for module 1"],
        ),
        (
            format!("{h},split\n{row},validation\n"),
            &["line 2", "column 9 (split)", "unknown split", "validation"],
        ),
        (
            format!("{h},split\n{row},train\n1,2,0,58,0,1,2,3,test\n"),
            &[
                "line 3",
                "trial \"1\" is \"train\" on line 2 but \"test\" here",
            ],
        ),
        (format!("{h}\n{row}\n1,2,3\n"), &["line 3", "malformed CSV"]),
        (
            format!("{h},fx_n\n{row},strong\n"),
            &["line 2", "fx_n", "not a number"],
        ),
    ];
    for (text, needles) in cases {
        let msg = data_error(text);
        for n in *needles {
            assert!(
                msg.contains(n),
                "{msg:?} should contain {n:?} (input {text:?})"
            );
        }
    }
    assert!(DataSet::load("/nonexistent/data.csv")
        .unwrap_err()
        .to_string()
        .contains("cannot read data set /nonexistent/data.csv"));
}

#[test]
fn data_set_is_checked_against_the_robot() {
    let robot = Robot::load("stiff-flop-module").unwrap();
    let two =
        "trial,module,x_mm,y_mm,z_mm,p1_kpa,p2_kpa,p3_kpa\n1,1,0,58,0,1,2,3\n1,2,0,58,0,1,2,3\n";
    let d = DataSet::from_csv_str(two, "two.csv").unwrap();
    let e = d.check_against(&robot, "two.csv").unwrap_err().to_string();
    assert!(
        e.contains("gives module 2, but robot \"stiff-flop-module\" has 1 module"),
        "{e}"
    );
    let robot2 = Robot::load("stiff-flop-2016").unwrap();
    let one = DataSet::from_csv_str(
        "trial,module,x_mm,y_mm,z_mm,p1_kpa,p2_kpa,p3_kpa\n1,1,0,58,0,1,2,3\n",
        "one.csv",
    )
    .unwrap();
    let e = one
        .check_against(&robot2, "one.csv")
        .unwrap_err()
        .to_string();
    assert!(e.contains("has no row for module 2"), "{e}");
    assert!(one.check_against(&robot, "one.csv").is_ok());
    assert!(DataSet::default().check_against(&robot, "x").is_err());
}

/// The module named by each data-set error is the module of the file (numbered from 1 there).
#[test]
fn data_set_errors_name_the_module_of_the_file() {
    let h = "trial,module,x_mm,y_mm,z_mm,p1_kpa,p2_kpa,p3_kpa";
    let second = ModuleIndex::from_number(2).unwrap();
    let twice = format!("{h}\n1,1,0,58,0,1,2,3\n1,2,0,58,0,1,2,3\n1,2,0,58,0,1,2,3\n");
    match DataSet::from_csv_str(&twice, "bad.csv").unwrap_err() {
        DataSetError::DuplicateModule { module, line, .. } => {
            assert_eq!((module, line), (second, 4))
        }
        other => panic!("expected DuplicateModule, got {other}"),
    }
    let gap = format!("{h}\n1,1,0,58,0,1,2,3\n1,3,0,58,0,1,2,3\n");
    let e = DataSet::from_csv_str(&gap, "bad.csv").unwrap_err();
    assert!(
        matches!(e, DataSetError::MissingModule { module, modules: 3, .. } if module == second),
        "{e}"
    );
    assert!(
        e.to_string()
            .contains("has no row for module 2 (every trial must give modules 1..=3)"),
        "{e}"
    );
    let one_module = Robot::load("stiff-flop-module").unwrap();
    let two_modules = Robot::load("stiff-flop-2016").unwrap();
    let two = DataSet::from_csv_str(
        &format!("{h}\n1,1,0,58,0,1,2,3\n1,2,0,58,0,1,2,3\n"),
        "two.csv",
    )
    .unwrap();
    let one = DataSet::from_csv_str(&format!("{h}\n1,1,0,58,0,1,2,3\n"), "one.csv").unwrap();
    for (data, robot) in [(&two, &one_module), (&one, &two_modules)] {
        match data.check_against(robot, "x.csv").unwrap_err() {
            DataSetError::ModuleBeyondRobot { module, .. }
            | DataSetError::ModuleMissingForRobot { module, .. } => assert_eq!(module, second),
            other => panic!("expected a module error, got {other}"),
        }
    }
}

// ------------------------------------------------------------------------- validation

/// Trials generated by forward statics from the built-in module, pressures 0–80 kPa.
fn synthetic_trials(arm: &Arm) -> DataSet {
    let pressures_kpa = [
        [0.0, 0.0, 0.0],
        [80.0, 0.0, 0.0],
        [0.0, 60.0, 10.0],
        [20.0, 20.0, 20.0],
        [5.0, 40.0, 80.0],
        [70.0, 0.0, 35.0],
    ];
    let rows = pressures_kpa
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let p_pa = p.map(|v| v * 1e3);
            let sol = arm
                .forward_statics(&[p_pa], &Loads::none(), &ForwardOptions::default())
                .unwrap();
            assert!(sol.converged, "{p:?}");
            Trial {
                id: format!("s{k}"),
                split: if k % 2 == 0 {
                    Split::Train
                } else {
                    Split::Test
                },
                modules: vec![ModuleRecord {
                    position_world_m: sol.tracked_world_m[0],
                    pressures_pa: p_pa,
                    load: None,
                }],
            }
        })
        .collect();
    DataSet { rows }
}

#[test]
fn validation_of_exact_synthetic_data_is_exact_and_one_kpa_off_is_one_kpa() {
    let arm = Arm::from_description(Robot::load("stiff-flop-module").unwrap()).unwrap();
    let data = synthetic_trials(&arm);
    let report = validate(&arm, &data).unwrap();
    assert!(report.failures.is_empty(), "{:?}", report.failures);
    for (group, trials) in [(&report.train, 3), (&report.test, 3), (&report.all, 6)] {
        assert_eq!(group.len(), 1);
        let m = &group[0];
        assert_eq!(
            (
                m.module.number(),
                m.trials,
                m.inverse_failed,
                m.forward_failed
            ),
            (1, trials, 0, 0)
        );
        assert!(
            m.pressure_max_kpa <= 1e-6 && m.pressure_mae_kpa <= m.pressure_max_kpa,
            "{m:?}"
        );
        assert!(
            m.tip_max_mm <= 1e-6 && m.tip_mae_mm <= m.tip_max_mm,
            "{m:?}"
        );
    }
    // Every measured pressure +1 kPa: inverse statics still gives the generating pressures.
    let mut shifted = data.clone();
    for t in &mut shifted.rows {
        for p in &mut t.modules[0].pressures_pa {
            *p += 1e3;
        }
    }
    let report = validate(&arm, &shifted).unwrap();
    for group in [&report.train, &report.test, &report.all] {
        assert_close(group[0].pressure_mae_kpa, 1.0, 1e-9, "MAE");
        assert_close(group[0].pressure_max_kpa, 1.0, 1e-9, "max");
        assert!(group[0].tip_mae_mm > 0.01, "the poses move: {:?}", group[0]);
    }
}

/// A trial outside the model's domain is counted and listed, not dropped; the other trials'
/// figures are unaffected.
#[test]
fn failed_trials_are_counted_not_dropped() {
    let arm = Arm::from_description(Robot::load("stiff-flop-module").unwrap()).unwrap();
    let mut data = synthetic_trials(&arm);
    // A point below the base: no constant-curvature pose of positive length reaches it... and a
    // pressure far beyond the braid's extension.
    data.rows.push(Trial {
        id: "impossible".into(),
        split: Split::Test,
        modules: vec![record([0.0, -500.0, 0.0], [5e4, 0.0, 0.0], None)],
    });
    let report = validate(&arm, &data).unwrap();
    let test = &report.test[0];
    assert_eq!(test.trials, 4);
    assert_eq!(test.inverse_failed, 1, "{report:?}");
    assert_eq!(test.forward_failed, 1, "{report:?}");
    assert!(
        test.pressure_max_kpa <= 1e-6 && test.tip_max_mm <= 1e-6,
        "{test:?}"
    );
    let kinds: Vec<FailedStatics> = report.failures.iter().map(|f| f.statics).collect();
    assert_eq!(kinds, [FailedStatics::Inverse, FailedStatics::Forward]);
    assert!(report
        .failures
        .iter()
        .all(|f| f.trial == "impossible" && !f.reason.is_empty()));
    assert_eq!(
        report.train[0].inverse_failed + report.train[0].forward_failed,
        0
    );
}

#[test]
fn validation_refuses_mismatched_data() {
    let arm = Arm::from_description(Robot::load("stiff-flop-2016").unwrap()).unwrap();
    let one = DataSet::from_csv_str(
        "trial,module,x_mm,y_mm,z_mm,p1_kpa,p2_kpa,p3_kpa\n1,1,0,58,0,1,2,3\n",
        "one.csv",
    )
    .unwrap();
    let e = validate(&arm, &one).unwrap_err().to_string();
    assert!(
        e.contains("trial \"1\" gives 1 modules, the robot has 2"),
        "{e}"
    );
    assert!(validate(&arm, &DataSet::default()).is_err());
}
