//! End-to-end tests of `softarm inverse --bounded`, `softarm track` and `softarm jacobian`: the
//! outputs against the library (bit for bit: numbers are printed shortest round-trip), the path's
//! step limit, and bad input.

mod common;

use std::path::Path;

use common::{arm, csv_table, softarm, softarm_to, stderr, stdout, temp_dir, write};
use softarm::loads::Loads;
use softarm::statics::{Arm, BoundedOptions, BoundedTarget, ForwardOptions};

const CLOSED_2: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../softarm/tests/robots/closed-triad-2.toml"
);

const COLUMNS: &[&str] = &[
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
];

/// Targets (mm) of the equilibria under pressures (kPa), as a poses CSV.
fn poses_csv(arm: &Arm, pressures_kpa: &[[[f64; 3]; 2]]) -> (String, Vec<Vec<[f64; 3]>>) {
    let mut text = String::from("pose,module,x_mm,y_mm,z_mm\n");
    let mut points = Vec::new();
    for (i, p) in pressures_kpa.iter().enumerate() {
        let pa: Vec<[f64; 3]> = p.iter().map(|m| m.map(|v| v * 1e3)).collect();
        let sol = arm
            .forward_statics(&pa, &Loads::none(), &ForwardOptions::default())
            .unwrap();
        let mm: Vec<[f64; 3]> = sol
            .tracked_world_m
            .iter()
            .map(|x| x.map(|v| v * 1e3))
            .collect();
        for (n, x) in mm.iter().enumerate() {
            text += &format!("{},{},{:?},{:?},{:?}\n", i + 1, n + 1, x[0], x[1], x[2]);
        }
        points.push(mm);
    }
    (text, points)
}

#[test]
fn inverse_bounded_equals_the_library() {
    let arm = arm(CLOSED_2);
    let dir = temp_dir("bounded");
    // A feasible pose and one that needs −6 kPa on two channels.
    let (text, points) = poses_csv(
        &arm,
        &[
            [[5.0, 12.0, 2.0], [9.0, 1.0, 14.0]],
            [[-6.0, 12.0, 6.0], [9.0, -6.0, 14.0]],
        ],
    );
    let poses = write(&dir, "poses.csv", &text);
    let out = softarm(&[
        "inverse",
        "--bounded",
        "--robot",
        CLOSED_2,
        "--poses",
        &poses,
    ]);
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("1 of 2 poses held at a pressure bound"),
        "{err}"
    );
    let (headers, rows) = csv_table(&stdout(&out));
    assert_eq!(headers, COLUMNS);
    assert_eq!(rows.len(), 4);
    for (i, pose) in points.iter().enumerate() {
        let targets: Vec<BoundedTarget> = pose
            .iter()
            .enumerate()
            .map(|(n, x)| BoundedTarget::new(n, x.map(|v| v / 1e3)))
            .collect();
        let sol = arm
            .bounded_inverse_statics(&targets, &Loads::none(), &BoundedOptions::default())
            .unwrap();
        for n in 0..2 {
            let row = &rows[2 * i + n];
            let num = |c: usize| -> f64 { row[c].parse().unwrap() };
            for k in 0..3 {
                assert_eq!(num(2 + k), sol.pressures_pa[n][k] / 1e3);
                assert_eq!(num(5 + k), sol.tracked_world_m[n][k] * 1e3);
            }
            assert_eq!(num(8), sol.residual_m[n].unwrap() * 1e3);
            assert_eq!(row[10], "true");
        }
    }
    assert_eq!(rows[0][11], "exact");
    assert_eq!(rows[0][9], "");
    assert_eq!(rows[2][11], "nearest");
    assert!(rows[2][9].contains("=min"), "{:?}", rows[2]);
    // JSON rows carry the same keys.
    let out = softarm(&[
        "inverse",
        "--bounded",
        "--robot",
        CLOSED_2,
        "--poses",
        &poses,
        "--json",
    ]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v.as_array().unwrap().len(), 4);
    assert_eq!(v[2]["status"], "nearest");
}

#[test]
fn track_keeps_the_step_limit_and_reaches_what_is_reachable() {
    let dir = temp_dir("track");
    // The arm with a 40 kPa limit, and a line in pressure space from 10 to 70 kPa on channel 1.
    let text = std::fs::read_to_string(CLOSED_2).unwrap().replace(
        "youngs_modulus_kpa = 40.0",
        "youngs_modulus_kpa = 40.0\nmax_pressure_kpa = 40.0",
    );
    let robot = write(&dir, "robot.toml", &text);
    let arm = arm(&robot);
    let p: Vec<[[f64; 3]; 2]> = (0..7)
        .map(|s| {
            let a = 10.0 + 10.0 * s as f64;
            [[a, 5.0, 5.0], [5.0, 0.3 * a, 5.0]]
        })
        .collect();
    let (text, _) = poses_csv(&arm, &p);
    let path = write(&dir, "path.csv", &text);
    let out_file = dir.join("track.csv");
    let out = softarm(&[
        "track",
        "--robot",
        &robot,
        "--path",
        &path,
        "--max-step-kpa",
        "15",
        "--out",
        out_file.to_str().unwrap(),
    ]);
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("7 steps"), "{err}");
    let (headers, rows) = csv_table(&std::fs::read_to_string(&out_file).unwrap());
    assert_eq!(headers, COLUMNS);
    assert_eq!(rows.len(), 14);
    for s in 0..7 {
        for n in 0..2 {
            let row = &rows[2 * s + n];
            let num = |c: usize| -> f64 { row[c].parse().unwrap() };
            for k in 0..3 {
                let pk = num(2 + k);
                assert!((0.0..=40.0).contains(&pk), "{row:?}");
                if s > 0 {
                    let prev: f64 = rows[2 * (s - 1) + n][2 + k].parse().unwrap();
                    assert!((pk - prev).abs() <= 15.0 * (1.0 + 1e-12), "{row:?}");
                }
            }
            // 10..40 kPa reachable: zero error (1e-6 mm); 50..70 kPa: not.
            if s <= 3 {
                assert!(num(8) <= 1e-6, "{row:?}");
            }
        }
        if s >= 4 {
            assert!(rows[2 * s][8].parse::<f64>().unwrap() > 1e-3);
        }
    }
}

#[test]
fn jacobian_json_equals_the_library() {
    let arm = arm(CLOSED_2);
    let dir = temp_dir("jacobian");
    let csv = write(
        &dir,
        "p.csv",
        "pose,module,p1_kpa,p2_kpa,p3_kpa\n1,1,5,12,2\n1,2,9,1,14\n",
    );
    let out = softarm(&["jacobian", "--robot", CLOSED_2, "--pressures", &csv]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let j = arm
        .jacobians_at_pressures(
            &[[5e3, 12e3, 2e3], [9e3, 1e3, 14e3]],
            &Loads::none(),
            &ForwardOptions::default(),
            1,
        )
        .unwrap();
    let dxdp = &v[0]["dx_dp_mm_per_kpa"];
    let dxdf = &v[0]["dx_df_mm_per_n"];
    for r in 0..6 {
        for c in 0..6 {
            assert_eq!(dxdp[r][c].as_f64().unwrap(), j.dx_dp[(r, c)] * 1e6);
        }
        for c in 0..3 {
            assert_eq!(dxdf[r][c].as_f64().unwrap(), j.dx_df[(r, c)] * 1e3);
        }
    }
    assert_eq!(v[0]["converged"], true);
}

#[test]
fn bad_input_exits_2() {
    let dir = temp_dir("bad");
    let path = write(
        &dir,
        "p.csv",
        "pose,module,x_mm,y_mm,z_mm\n1,1,0,30,0\n1,2,0,60,0\n",
    );
    for s in ["0", "-1", "nan", "inf"] {
        let out = softarm(&[
            "track",
            "--robot",
            CLOSED_2,
            "--path",
            &path,
            "--max-step-kpa",
            s,
        ]);
        assert_eq!(out.status.code(), Some(2), "{s}");
        assert!(stderr(&out).contains("max-step-kpa"));
    }
    let empty = write(&dir, "e.csv", "pose,module,x_mm,y_mm,z_mm\n");
    let out = softarm(&["track", "--robot", CLOSED_2, "--path", &empty]);
    assert_eq!(out.status.code(), Some(2));
    let out = softarm(&[
        "jacobian",
        "--robot",
        CLOSED_2,
        "--pressures",
        "/no/such.csv",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let out = softarm(&[
        "inverse",
        "--bounded",
        "--robot",
        CLOSED_2,
        "--poses",
        "/no/such.csv",
    ]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn workspace_samples_are_equilibria_within_the_bounds() {
    let arm = arm(CLOSED_2);
    let dir = temp_dir("workspace");
    let out_file = dir.join("ws.csv");
    let out = softarm(&[
        "workspace",
        "--robot",
        CLOSED_2,
        "--samples",
        "70",
        "--out",
        out_file.to_str().unwrap(),
    ]);
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("70 of 70 samples converged"), "{err}");
    let (headers, rows) = csv_table(&std::fs::read_to_string(&out_file).unwrap());
    assert_eq!(
        headers,
        ["sample", "module", "p1_kpa", "p2_kpa", "p3_kpa", "x_mm", "y_mm", "z_mm"]
    );
    assert_eq!(rows.len(), 140);
    // The 64 corners of the pressure box come first.
    let corners: std::collections::HashSet<Vec<String>> = (0..64)
        .map(|s| {
            (0..2)
                .flat_map(|n| rows[2 * s + n][2..5].to_vec())
                .collect()
        })
        .collect();
    assert_eq!(corners.len(), 64);
    for s in [0, 63, 64, 69] {
        let p: Vec<[f64; 3]> = (0..2)
            .map(|n| [2, 3, 4].map(|c| rows[2 * s + n][c].parse::<f64>().unwrap() * 1e3))
            .collect();
        for v in p.iter().flatten() {
            assert!((0.0..=100e3).contains(v));
        }
        let sol = arm
            .forward_statics(&p, &Loads::none(), &ForwardOptions::default())
            .unwrap();
        for n in 0..2 {
            for k in 0..3 {
                let x: f64 = rows[2 * s + n][5 + k].parse().unwrap();
                assert_eq!(x, sol.tracked_world_m[n][k] * 1e3);
            }
        }
    }
    // The figure: three views and a legend, one dot per (sample, module) and view.
    let svg = dir.join("ws.svg");
    let out = softarm(&[
        "plot",
        "workspace",
        "--robot",
        CLOSED_2,
        "--workspace",
        out_file.to_str().unwrap(),
        "--out",
        svg.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = std::fs::read_to_string(&svg).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    let circles = doc
        .descendants()
        .filter(|n| n.tag_name().name() == "circle")
        .count();
    assert!(circles >= 3 * 140 + 2, "{circles} circles");
    for caption in [
        "front view",
        "side view",
        "top view",
        "module 2 tracked point (70 samples)",
    ] {
        assert!(text.contains(caption), "{caption}");
    }
    let bad = write(&dir, "bad.csv", "sample,module,x_mm\n1,1,0\n");
    let out = softarm(&[
        "plot",
        "workspace",
        "--robot",
        CLOSED_2,
        "--workspace",
        &bad,
        "--out",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let out = softarm(&["workspace", "--robot", CLOSED_2, "--samples", "0"]);
    assert_eq!(out.status.code(), Some(2));
    let out = softarm(&["workspace", "--robot", CLOSED_2, "--force-n", "1,2"]);
    assert_eq!(out.status.code(), Some(2));
}

/// The inputs of every new command in `dir`: a path of targets, pressures, a robot file and a
/// workspace CSV.
fn control_inputs(dir: &Path) -> [String; 4] {
    let path = write(
        dir,
        "path.csv",
        "pose,module,x_mm,y_mm,z_mm\n1,1,0,0,30\n1,2,0,0,60\n2,1,1,0,30\n2,2,2,0,60\n",
    );
    let pressures = write(
        dir,
        "pressures.csv",
        "pose,module,p1_kpa,p2_kpa,p3_kpa\n1,1,10,0,0\n1,2,0,10,0\n",
    );
    let robot = write(
        dir,
        "robot.toml",
        &std::fs::read_to_string(CLOSED_2).unwrap(),
    );
    let workspace = write(
        dir,
        "ws.csv",
        "sample,module,p1_kpa,p2_kpa,p3_kpa,x_mm,y_mm,z_mm\n1,1,0,0,0,0,0,30\n1,2,0,0,0,0,0,60\n",
    );
    [path, pressures, robot, workspace]
}

#[test]
fn an_output_naming_an_input_is_refused_and_the_input_left_byte_identical() {
    let dir = temp_dir("same");
    let [path, pressures, robot, workspace] = control_inputs(&dir);
    // The figure's extension chooses its format: a workspace CSV named like a figure.
    let workspace_svg = write(
        &dir,
        "ws.svg",
        &std::fs::read_to_string(&workspace).unwrap(),
    );
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![
                "track", "--robot", CLOSED_2, "--path", &path, "--out", &path,
            ],
            &path,
        ),
        (
            vec!["track", "--robot", &robot, "--path", &path, "--out", &robot],
            &robot,
        ),
        (
            vec![
                "jacobian",
                "--robot",
                CLOSED_2,
                "--pressures",
                &pressures,
                "--out",
                &pressures,
            ],
            &pressures,
        ),
        (
            vec![
                "inverse",
                "--bounded",
                "--robot",
                CLOSED_2,
                "--poses",
                &path,
                "--out",
                &path,
            ],
            &path,
        ),
        (
            vec![
                "workspace",
                "--robot",
                &robot,
                "--samples",
                "4",
                "--out",
                &robot,
            ],
            &robot,
        ),
        (
            vec![
                "plot",
                "workspace",
                "--robot",
                CLOSED_2,
                "--workspace",
                &workspace_svg,
                "--out",
                &workspace_svg,
            ],
            &workspace_svg,
        ),
    ];
    for (args, input) in cases {
        let before = std::fs::read(input).unwrap();
        let o = softarm(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("refusing to overwrite an input"),
            "{args:?}: {}",
            stderr(&o)
        );
        assert_eq!(std::fs::read(input).unwrap(), before, "{args:?}");
    }
    // Nothing but the inputs in the directory: no temporary file left behind.
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "path.csv",
            "pressures.csv",
            "robot.toml",
            "ws.csv",
            "ws.svg"
        ]
    );
}

#[test]
fn input_without_line_breaks_fails_at_once_in_the_new_commands() {
    let dir = temp_dir("zero");
    let [path, _, _, _] = control_inputs(&dir);
    let figure = dir.join("f.svg");
    let figure = figure.to_str().unwrap();
    let row = "/dev/zero: line 1: a row longer than 65536 bytes (64 KiB)";
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["track", "--robot", CLOSED_2, "--path", "/dev/zero"],
            row,
        ),
        (
            vec!["jacobian", "--robot", CLOSED_2, "--pressures", "/dev/zero"],
            row,
        ),
        (
            vec![
                "inverse",
                "--bounded",
                "--robot",
                CLOSED_2,
                "--poses",
                "/dev/zero",
            ],
            row,
        ),
        (
            vec!["track", "--robot", "/dev/zero", "--path", &path],
            "/dev/zero: line 1: a line longer than 65536 bytes (64 KiB)",
        ),
        (
            vec!["workspace", "--robot", "/dev/zero"],
            "/dev/zero: line 1: a line longer than 65536 bytes (64 KiB)",
        ),
        (
            vec![
                "plot",
                "workspace",
                "--robot",
                CLOSED_2,
                "--workspace",
                "/dev/zero",
                "--out",
                figure,
            ],
            "/dev/zero: line 1, column 1: a cell longer than 1024 bytes (1 KiB)",
        ),
    ];
    for (args, message) in cases {
        let start = std::time::Instant::now();
        let o = softarm_to(
            &args,
            std::process::Stdio::null(),
            std::time::Duration::from_secs(20),
        );
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(message), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).len() < 400, "{}", stderr(&o));
        // At most one line's worth of reading (generous for a loaded machine).
        assert!(
            start.elapsed() < std::time::Duration::from_secs(10),
            "{args:?}: {:?}",
            start.elapsed()
        );
    }
    assert!(!Path::new(figure).exists());
}

#[test]
fn a_closed_pipe_on_stdout_exits_quietly_in_the_new_commands() {
    let dir = temp_dir("pipe");
    let [path, pressures, _, _] = control_inputs(&dir);
    let commands: Vec<Vec<&str>> = vec![
        vec!["track", "--robot", CLOSED_2, "--path", &path],
        vec!["jacobian", "--robot", CLOSED_2, "--pressures", &pressures],
        vec![
            "inverse",
            "--bounded",
            "--robot",
            CLOSED_2,
            "--poses",
            &path,
        ],
        vec!["workspace", "--robot", CLOSED_2, "--samples", "20"],
    ];
    for args in commands {
        let (reader, writer) = std::io::pipe().unwrap();
        // The reader is gone before the first byte is written: every write fails with EPIPE.
        drop(reader);
        let o = softarm_to(
            &args,
            std::process::Stdio::from(writer),
            std::time::Duration::from_secs(60),
        );
        let err = stderr(&o);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(o.status.code(), Some(0), "{args:?}: {err}");
        assert!(!err.contains("error"), "{args:?}: {err}");
    }
}

#[test]
fn non_finite_numbers_in_the_inputs_are_refused_naming_the_field() {
    let dir = temp_dir("finite");
    let nan_path = write(
        &dir,
        "nan.csv",
        "pose,module,x_mm,y_mm,z_mm\n1,1,0,0,30\n1,2,0,0,NaN\n",
    );
    let inf_pressures = write(
        &dir,
        "inf.csv",
        "pose,module,p1_kpa,p2_kpa,p3_kpa\n1,1,10,inf,0\n1,2,0,10,0\n",
    );
    let long = "9".repeat(500);
    let bad_workspace = write(
        &dir,
        "ws.csv",
        &format!(
            "sample,module,p1_kpa,p2_kpa,p3_kpa,x_mm,y_mm,z_mm\n1,1,0,0,0,0,0,30\n1,2,0,0,0,0,1e{long},60\n"
        ),
    );
    let bad_module = write(
        &dir,
        "wm.csv",
        "sample,module,p1_kpa,p2_kpa,p3_kpa,x_mm,y_mm,z_mm\n1,1.5,0,0,0,0,0,30\n",
    );
    let figure = dir.join("f.svg");
    let figure = figure.to_str().unwrap();
    let cases: Vec<(Vec<&str>, String)> = vec![
        (
            vec!["track", "--robot", CLOSED_2, "--path", &nan_path],
            format!("{nan_path}: line 3, column z_mm: \"NaN\" is not a finite number"),
        ),
        (
            vec!["inverse", "--bounded", "--robot", CLOSED_2, "--poses", &nan_path],
            format!("{nan_path}: line 3, column z_mm: \"NaN\" is not a finite number"),
        ),
        (
            vec!["jacobian", "--robot", CLOSED_2, "--pressures", &inf_pressures],
            format!("{inf_pressures}: line 2, column p2_kpa: \"inf\" is not a finite number"),
        ),
        (
            vec!["workspace", "--robot", CLOSED_2, "--force-n", "0,nan,0"],
            "--force-n \"0,nan,0\": give three finite numbers FX,FY,FZ [N]".to_string(),
        ),
        (
            vec![
                "plot",
                "workspace",
                "--robot",
                CLOSED_2,
                "--workspace",
                &bad_workspace,
                "--out",
                figure,
            ],
            format!(
                "{bad_workspace}: line 3, column y_mm: \"1e{}\"… (502 bytes) is not a finite number",
                &long[..38]
            ),
        ),
        (
            vec![
                "plot",
                "workspace",
                "--robot",
                CLOSED_2,
                "--workspace",
                &bad_module,
                "--out",
                figure,
            ],
            format!(
                "{bad_module}: line 2, column module: \"1.5\" is not a module number 1..=64"
            ),
        ),
    ];
    for (args, message) in cases {
        let o = softarm(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(&message), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).len() < 400, "{}", stderr(&o));
    }
    assert!(!Path::new(figure).exists());
}
