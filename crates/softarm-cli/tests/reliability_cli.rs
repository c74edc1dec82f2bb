//! The CLI cannot lose data, does not panic on I/O and reads bounded input, tried through the
//! binary: an `--out` naming an input is refused (exit 2) with both files byte-identical; a
//! failed run leaves the previous output untouched and no temporary file; a closed pipe exits
//! quietly and a full device (`/dev/full`, a file-size limit) exits 1 with a message, for every
//! command; input without line breaks (`/dev/zero`) fails at once, and messages quote at most a
//! short excerpt of a bad value.

mod common;

use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{
    actuator_args, assert_fails, assert_no_panic, examples, path_str, softarm, softarm_to, stderr,
    stdout, temp_dir, AT, DATASET, LOG,
};

/// Every file of a directory with its bytes, or a link with its target (names sorted): what
/// must not change.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            // Symbolic links by their target (one may point at /dev/full, which never ends).
            let bytes = match std::fs::read_link(e.path()) {
                Ok(target) => target.to_string_lossy().into_owned().into_bytes(),
                Err(_) => std::fs::read(e.path()).unwrap(),
            };
            (e.file_name().to_string_lossy().into_owned(), bytes)
        })
        .collect();
    v.sort();
    v
}

/// A copy of the example files in `dir`: robot.toml, pressures.csv, poses.csv, data.csv, log.csv.
fn inputs(dir: &Path) {
    std::fs::copy(
        examples("stiff-flop-module-fitted.toml"),
        dir.join("robot.toml"),
    )
    .unwrap();
    std::fs::copy(
        examples("stiff-flop-2016-pressures.csv"),
        dir.join("pressures.csv"),
    )
    .unwrap();
    std::fs::copy(examples("stiff-flop-2016-poses.csv"), dir.join("poses.csv")).unwrap();
    std::fs::copy(DATASET, dir.join("data.csv")).unwrap();
    std::fs::copy(LOG, dir.join("log.csv")).unwrap();
}

#[test]
fn an_out_naming_an_input_is_refused_and_every_file_stays_byte_identical() {
    let dir = temp_dir("same");
    inputs(&dir);
    let d = |name: &str| dir.join(name).to_str().unwrap().to_string();
    std::fs::hard_link(dir.join("pressures.csv"), dir.join("hard-link.csv")).unwrap();
    std::os::unix::fs::symlink(dir.join("pressures.csv"), dir.join("fig.svg")).unwrap();
    std::os::unix::fs::symlink(dir.join("data.csv"), dir.join("chart.png")).unwrap();
    let dotted = format!("{}/./pressures.csv", path_str(&dir));
    let (hard_link, fig, chart) = (d("hard-link.csv"), d("fig.svg"), d("chart.png"));
    let (robot, pressures, poses, data, log) = (
        d("robot.toml"),
        d("pressures.csv"),
        d("poses.csv"),
        d("data.csv"),
        d("log.csv"),
    );
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![
                "forward",
                "--robot",
                "stiff-flop-2016",
                "--pressures",
                &pressures,
                "--out",
                &pressures,
            ],
            "pressures.csv",
        ),
        (
            vec![
                "forward",
                "--robot",
                "stiff-flop-2016",
                "--pressures",
                &pressures,
                "--out",
                &dotted,
            ],
            "pressures.csv",
        ),
        (
            vec![
                "forward",
                "--robot",
                "stiff-flop-2016",
                "--pressures",
                &pressures,
                "--json",
                "--out",
                &hard_link,
            ],
            "pressures.csv",
        ),
        (
            vec![
                "inverse", "--robot", &robot, "--poses", &poses, "--out", &robot,
            ],
            "robot.toml",
        ),
        (
            vec![
                "inverse",
                "--robot",
                "stiff-flop-2016",
                "--poses",
                &poses,
                "--out",
                &poses,
            ],
            "poses.csv",
        ),
        (
            vec![
                "identify",
                "--robot",
                &robot,
                "--data",
                &data,
                "--fit",
                "youngs_modulus_kpa",
                "--out",
                &data,
            ],
            "data.csv",
        ),
        (
            vec![
                "identify",
                "--robot",
                &robot,
                "--data",
                &data,
                "--fit",
                "youngs_modulus_kpa",
                "--out",
                &robot,
            ],
            "robot.toml",
        ),
        (
            vec!["import", "stiff-flop-log", &log, "--at", AT, "--out", &log],
            "log.csv",
        ),
        (
            vec![
                "plot",
                "shape",
                "--robot",
                "stiff-flop-2016",
                "--pressures",
                &pressures,
                "--out",
                &fig,
            ],
            "pressures.csv",
        ),
        (
            vec![
                "plot",
                "validation",
                "--robot",
                &robot,
                "--data",
                &data,
                "--out",
                &chart,
            ],
            "data.csv",
        ),
    ];
    let before = snapshot(&dir);
    assert_eq!(
        before
            .iter()
            .find(|(n, _)| n == "log.csv")
            .unwrap()
            .1
            .iter()
            .filter(|&&b| b == b'\n')
            .count(),
        1095,
        "the full log"
    );
    for (args, input) in &cases {
        let o = softarm(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let err = stderr(&o);
        assert!(
            err.contains("is the input") && err.contains("refusing to overwrite an input"),
            "{args:?}: {err}"
        );
        assert!(err.contains(input), "{args:?} names {input}: {err}");
        assert_no_panic(&o, &format!("{args:?}"));
        assert_eq!(snapshot(&dir), before, "{args:?} changed a file");
    }
}

#[test]
fn standard_input_named_again_as_out_is_refused() {
    let dir = temp_dir("stdin");
    inputs(&dir);
    let before = snapshot(&dir);
    let poses = dir.join("poses.csv");
    let o = Command::new(env!("CARGO_BIN_EXE_softarm"))
        .args([
            "inverse",
            "--robot",
            "stiff-flop-2016",
            "--poses",
            "-",
            "--out",
            path_str(&poses),
        ])
        .stdin(std::fs::File::open(&poses).unwrap())
        .output()
        .unwrap();
    assert_fails(&o, 2, "is the input on standard input");
    assert_eq!(snapshot(&dir), before);
}

/// `n` two-module `stiff-flop-2016` poses (the example poses over and over, ids 0 … n − 1),
/// then a malformed row when `bad`: line 2n + 2, column y_mm.
fn pose_file(n: usize, bad: bool) -> String {
    let example = std::fs::read_to_string(examples("stiff-flop-2016-poses.csv")).unwrap();
    let rows: Vec<Vec<&str>> = example
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let mut text = String::from("pose,module,x_mm,y_mm,z_mm\n");
    for i in 0..n {
        for r in &rows[(2 * i) % rows.len()..][..2] {
            text.push_str(&format!("{i},{},{},{},{}\n", r[1], r[2], r[3], r[4]));
        }
    }
    if bad {
        text.push_str(&format!("{n},1,0,two,0\n"));
    }
    text
}

#[test]
fn a_late_malformed_row_leaves_the_previous_output_untouched_and_no_temporary_file() {
    let dir = temp_dir("late");
    let input = dir.join("in.csv");
    std::fs::write(&input, pose_file(10_000, true)).unwrap();
    let out = dir.join("out.csv");
    let previous = b"the previous results\n";
    for json in [false, true] {
        std::fs::write(&out, previous).unwrap();
        let before = snapshot(&dir);
        let mut args = vec![
            "inverse",
            "--robot",
            "stiff-flop-2016",
            "--poses",
            path_str(&input),
            "--out",
            path_str(&out),
        ];
        if json {
            args.push("--json");
        }
        let o = softarm(&args);
        assert_fails(&o, 2, "line 20002, column y_mm: \"two\" is not a number");
        assert_eq!(snapshot(&dir), before, "json = {json}");
        // Without a previous file, none appears.
        std::fs::remove_file(&out).unwrap();
        let o = softarm(&args);
        assert_eq!(o.status.code(), Some(2));
        assert!(!out.exists(), "json = {json}");
        assert_eq!(
            snapshot(&dir).len(),
            1,
            "only the input: {:?}",
            snapshot(&dir).iter().map(|e| &e.0).collect::<Vec<_>>()
        );
    }
}

#[test]
fn a_json_array_on_stdout_is_left_unclosed_after_a_malformed_row() {
    let dir = temp_dir("json");
    let input = dir.join("in.csv");
    std::fs::write(&input, pose_file(10_000, true)).unwrap();
    let o = softarm(&[
        "inverse",
        "--robot",
        "stiff-flop-2016",
        "--poses",
        path_str(&input),
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let text = stdout(&o);
    assert!(
        text.starts_with("[\n"),
        "rows before the error are streamed"
    );
    assert!(
        serde_json::from_str::<serde_json::Value>(&text).is_err(),
        "a partial result must not parse as a complete JSON array"
    );
    // The complete file gives a complete array.
    std::fs::write(&input, pose_file(10_000, false)).unwrap();
    let o = softarm(&[
        "inverse",
        "--robot",
        "stiff-flop-2016",
        "--poses",
        path_str(&input),
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let rows: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(rows.as_array().unwrap().len(), 20_000);
}

#[test]
fn failed_poses_complete_the_run_and_the_output_is_kept_with_exit_1() {
    let dir = temp_dir("failed");
    let input = dir.join("poses.csv");
    // Pose 1: module 1's tip below its base (outside the model's domain); pose 2 valid.
    std::fs::write(
        &input,
        "pose,module,x_mm,y_mm,z_mm\n1,1,0,-10,0\n1,2,0,10,0\n2,1,0,20,0\n2,2,0,48.2,0\n",
    )
    .unwrap();
    let out = dir.join("out.csv");
    std::fs::write(&out, "previous\n").unwrap();
    let o = softarm(&[
        "inverse",
        "--robot",
        "stiff-flop-2016",
        "--poses",
        path_str(&input),
        "--out",
        path_str(&out),
    ]);
    assert_fails(&o, 1, "1 of 2 poses failed");
    let text = std::fs::read_to_string(&out).unwrap();
    assert_eq!(text.lines().count(), 5, "header and four rows: {text}");
    assert_eq!(snapshot(&dir).len(), 2, "no temporary file left");
}

/// Every command that writes to standard output, with arguments that succeed.
fn stdout_commands(dir: &Path) -> Vec<Vec<String>> {
    let d = |n: &str| dir.join(n).to_str().unwrap().to_string();
    let v = |a: &[&str]| a.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let with_json = |mut a: Vec<String>| {
        a.push("--json".to_string());
        a
    };
    let energy = v(&[
        "energy",
        "--robot",
        "stiff-flop-2016",
        "--module",
        "1",
        "--kappa-per-m",
        "5",
        "--phi-deg",
        "30",
        "--length-mm",
        "20",
    ]);
    let actuator = v(&actuator_args("stiff-flop-2016", "1:1.5:0.0001"));
    vec![
        v(&["robot", "list"]),
        v(&["robot", "show", "stiff-flop-2016"]),
        v(&["robot", "check", &d("robot.toml")]),
        energy.clone(),
        with_json(energy),
        actuator.clone(),
        with_json(actuator),
        v(&[
            "validate",
            "--robot",
            &d("robot.toml"),
            "--data",
            &d("data.csv"),
        ]),
        v(&[
            "identify",
            "--robot",
            "stiff-flop-module",
            "--data",
            &d("data.csv"),
            "--fit",
            "youngs_modulus_kpa",
        ]),
        v(&[
            "inverse",
            "--robot",
            "stiff-flop-2016",
            "--poses",
            &d("poses.csv"),
        ]),
        v(&[
            "forward",
            "--robot",
            "stiff-flop-2016",
            "--pressures",
            &d("pressures.csv"),
            "--json",
        ]),
        v(&["import", "stiff-flop-log", &d("log.csv"), "--at", AT]),
    ]
}

#[test]
fn a_closed_pipe_on_stdout_exits_quietly_in_every_command() {
    let dir = temp_dir("pipe");
    inputs(&dir);
    for args in stdout_commands(&dir) {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let (reader, writer) = std::io::pipe().unwrap();
        // The reader is gone before the first byte is written: every write fails with EPIPE.
        drop(reader);
        let o = softarm_to(&args, Stdio::from(writer), Duration::from_secs(60));
        assert_no_panic(&o, &format!("{args:?}"));
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("error"), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn a_pipe_closed_after_the_first_line_exits_quietly() {
    let dir = temp_dir("head");
    let input = dir.join("in.csv");
    std::fs::write(&input, pose_file(20_000, false)).unwrap();
    for args in [
        vec![
            "inverse",
            "--robot",
            "stiff-flop-2016",
            "--poses",
            path_str(&input),
        ],
        actuator_args("stiff-flop-2016", "1:1.5:0.00001"),
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_softarm"))
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut out = child.stdout.take().unwrap();
        let mut first = [0u8; 64];
        std::io::Read::read_exact(&mut out, &mut first).unwrap();
        drop(out);
        let o = child.wait_with_output().unwrap();
        assert_no_panic(&o, &format!("{args:?}"));
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn a_full_device_as_stdout_exits_1_with_a_message_in_every_command() {
    let dir = temp_dir("full");
    inputs(&dir);
    for args in stdout_commands(&dir) {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let o = softarm_to(&args, Stdio::from(full), Duration::from_secs(60));
        assert_no_panic(&o, &format!("{args:?}"));
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        let err = stderr(&o);
        assert!(
            err.contains("error: writing standard output: No space left on device"),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn a_full_device_as_out_exits_1_with_a_message() {
    let dir = temp_dir("fullout");
    inputs(&dir);
    std::os::unix::fs::symlink("/dev/full", dir.join("full.svg")).unwrap();
    let d = |n: &str| dir.join(n).to_str().unwrap().to_string();
    let before = snapshot_names(&dir);
    for args in [
        vec![
            "forward".to_string(),
            "--robot".into(),
            "stiff-flop-2016".into(),
            "--pressures".into(),
            d("pressures.csv"),
            "--out".into(),
            "/dev/full".into(),
        ],
        vec![
            "inverse".to_string(),
            "--robot".into(),
            "stiff-flop-2016".into(),
            "--poses".into(),
            d("poses.csv"),
            "--json".into(),
            "--out".into(),
            "/dev/full".into(),
        ],
        vec![
            "import".to_string(),
            "stiff-flop-log".into(),
            d("log.csv"),
            "--at".into(),
            AT.into(),
            "--out".into(),
            "/dev/full".into(),
        ],
        vec![
            "identify".to_string(),
            "--robot".into(),
            "stiff-flop-module".into(),
            "--data".into(),
            d("data.csv"),
            "--fit".into(),
            "youngs_modulus_kpa".into(),
            "--out".into(),
            "/dev/full".into(),
        ],
        vec![
            "plot".to_string(),
            "shape".into(),
            "--robot".into(),
            "stiff-flop-2016".into(),
            "--pressures".into(),
            d("pressures.csv"),
            "--out".into(),
            d("full.svg"),
        ],
    ] {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = softarm_to(&args, Stdio::null(), Duration::from_secs(60));
        assert_no_panic(&o, &format!("{args:?}"));
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("No space left on device"),
            "{args:?}: {}",
            stderr(&o)
        );
        assert!(
            stderr(&o).contains("full"),
            "names the target: {}",
            stderr(&o)
        );
        assert_eq!(snapshot_names(&dir), before, "{args:?}: no temporary file");
    }
}

fn snapshot_names(dir: &Path) -> Vec<String> {
    snapshot(dir).into_iter().map(|(n, _)| n).collect()
}

/// A file-size limit (`ulimit -f`, with SIGXFSZ ignored) makes a write fail midway, as a full
/// disk does: exit 1, the previous file untouched, no temporary file.
#[test]
fn a_write_error_midway_keeps_the_previous_file_and_leaves_no_temporary() {
    let dir = temp_dir("efbig");
    let input = dir.join("in.csv");
    std::fs::write(&input, pose_file(5_000, false)).unwrap();
    let out = dir.join("out.csv");
    std::fs::write(&out, "previous\n").unwrap();
    let before = snapshot(&dir);
    let script = format!(
        "trap '' XFSZ; ulimit -f 64; exec '{}' inverse --robot stiff-flop-2016 --poses '{}' --out '{}'",
        env!("CARGO_BIN_EXE_softarm"),
        path_str(&input),
        path_str(&out)
    );
    let o = Command::new("sh").args(["-c", &script]).output().unwrap();
    assert_no_panic(&o, "ulimit -f");
    assert_fails(&o, 1, "File too large");
    assert!(
        stderr(&o).contains(&format!("writing {}", path_str(&out))),
        "{}",
        stderr(&o)
    );
    assert_eq!(snapshot(&dir), before);
}

#[test]
fn input_without_line_breaks_fails_at_once_naming_the_limit() {
    let dir = temp_dir("zero");
    inputs(&dir);
    let d = |n: &str| dir.join(n).to_str().unwrap().to_string();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec![
                "inverse".into(),
                "--robot".into(),
                "stiff-flop-2016".into(),
                "--poses".into(),
                "/dev/zero".into(),
            ],
            "/dev/zero: line 1: a row longer than 65536 bytes (64 KiB)",
        ),
        (
            vec![
                "forward".into(),
                "--robot".into(),
                "/dev/zero".into(),
                "--pressures".into(),
                d("pressures.csv"),
            ],
            "/dev/zero: line 1: a line longer than 65536 bytes (64 KiB)",
        ),
        (
            vec!["robot".into(), "show".into(), "/dev/zero".into()],
            "/dev/zero: line 1: a line longer than 65536 bytes",
        ),
        (
            vec![
                "validate".into(),
                "--robot".into(),
                "stiff-flop-module".into(),
                "--data".into(),
                "/dev/zero".into(),
            ],
            "/dev/zero: line 1, column 1: a cell longer than 1024 bytes (1 KiB)",
        ),
        (
            vec![
                "identify".into(),
                "--robot".into(),
                "stiff-flop-module".into(),
                "--data".into(),
                "/dev/zero".into(),
                "--fit".into(),
                "youngs_modulus_kpa".into(),
            ],
            "/dev/zero: line 1, column 1: a cell longer than 1024 bytes (1 KiB)",
        ),
        (
            vec![
                "import".into(),
                "stiff-flop-log".into(),
                "/dev/zero".into(),
                "--at".into(),
                "1".into(),
            ],
            "/dev/zero: line 1, column 1: a cell longer than 1024 bytes (1 KiB)",
        ),
        (
            vec![
                "plot".into(),
                "shape".into(),
                "--robot".into(),
                "stiff-flop-2016".into(),
                "--poses".into(),
                "/dev/zero".into(),
                "--out".into(),
                d("f.svg"),
            ],
            "/dev/zero: line 1: a row longer than 65536 bytes (64 KiB)",
        ),
    ];
    for (args, message) in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let start = Instant::now();
        let o = softarm_to(&args, Stdio::null(), Duration::from_secs(20));
        assert_no_panic(&o, &format!("{args:?}"));
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(message), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).len() < 400, "{}", stderr(&o));
        // At most one line's worth of reading, not gigabytes (generous for a loaded machine).
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "{args:?}: {:?}",
            start.elapsed()
        );
    }
    // `robot check` reports the same problem with its own status 1.
    let o = softarm(&["robot", "check", "/dev/zero"]);
    assert_fails(&o, 1, "a line longer than 65536 bytes");
}

#[test]
fn long_cells_rows_and_files_are_refused_with_short_messages() {
    let dir = temp_dir("long");
    // A 100 MB cell in a pose file: refused when its first 1 KiB has been read.
    let poses = dir.join("poses.csv");
    let mut f = std::fs::File::create(&poses).unwrap();
    f.write_all(b"pose,module,x_mm,y_mm,z_mm\n1,1,0,").unwrap();
    let mib = vec![b'1'; 1 << 20];
    for _ in 0..100 {
        f.write_all(&mib).unwrap();
    }
    f.write_all(b",0\n").unwrap();
    drop(f);
    let o = softarm(&[
        "inverse",
        "--robot",
        "stiff-flop-module",
        "--poses",
        path_str(&poses),
    ]);
    assert_fails(
        &o,
        2,
        "poses.csv: line 2: a row longer than 65536 bytes (64 KiB)",
    );
    assert!(stderr(&o).len() < 400, "{}", stderr(&o));
    // A cell over 1 KiB in a row under 64 KiB: named by its column.
    std::fs::write(
        &poses,
        format!("pose,module,x_mm,y_mm,z_mm\n1,1,0,{},0\n", "1".repeat(2000)),
    )
    .unwrap();
    let o = softarm(&[
        "inverse",
        "--robot",
        "stiff-flop-module",
        "--poses",
        path_str(&poses),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o)
            .contains("poses.csv: line 2, column y_mm: a cell longer than 1024 bytes (1 KiB)"),
        "{}",
        stderr(&o)
    );
    // A bad value under the cell limit is quoted as an excerpt: 40 characters, `…`, its length.
    let bad = format!("{}x", "9".repeat(999));
    let excerpt = format!("\"{}\"… (", "9".repeat(40));
    std::fs::write(
        &poses,
        format!("pose,module,x_mm,y_mm,z_mm\n1,1,0,{bad},0\n"),
    )
    .unwrap();
    let data = dir.join("data.csv");
    std::fs::write(
        &data,
        format!("trial,module,x_mm,y_mm,z_mm,p1_kpa,p2_kpa,p3_kpa\n1,1,0,58,0,{bad},0,0\n"),
    )
    .unwrap();
    let log = dir.join("log.csv");
    let text = std::fs::read_to_string(LOG).unwrap();
    let mut lines: Vec<String> = text.lines().take(30).map(String::from).collect();
    lines[4] = lines[4].replacen(",1.", &format!(",{bad}1."), 1);
    std::fs::write(&log, lines.join("\n") + "\n").unwrap();
    for (args, place) in [
        (
            vec![
                "inverse",
                "--robot",
                "stiff-flop-module",
                "--poses",
                path_str(&poses),
            ],
            "line 2, column y_mm",
        ),
        (
            vec![
                "validate",
                "--robot",
                "stiff-flop-module",
                "--data",
                path_str(&data),
            ],
            "line 2, column 6 (p1_kpa)",
        ),
        (
            vec!["import", "stiff-flop-log", path_str(&log), "--at", "0.5"],
            "line 5, column",
        ),
    ] {
        let o = softarm(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(place), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(&excerpt), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).len() < 400, "{args:?}: {}", stderr(&o));
    }
    // A robot description over 4 MiB (short lines: only the size is wrong).
    let robot = dir.join("big.toml");
    let mut f = std::fs::File::create(&robot).unwrap();
    for _ in 0..(5 << 20) / 32 {
        f.write_all(b"# a comment line of 32 bytes....\n").unwrap();
    }
    drop(f);
    let o = softarm(&["robot", "show", path_str(&robot)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains(
            "big.toml: larger than 4194304 bytes (4 MiB), the limit for this kind of file"
        ),
        "{}",
        stderr(&o)
    );
    // A TOML parser message quotes the offending line: cut to 160 characters.
    std::fs::write(&robot, format!("name = {}\n", "x".repeat(60_000))).unwrap();
    let o = softarm(&["robot", "show", path_str(&robot)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("TOML") || stderr(&o).contains("line 1"),
        "{}",
        stderr(&o)
    );
    assert!(stderr(&o).len() < 1000, "{}", stderr(&o));
}

#[test]
fn an_out_that_is_a_directory_is_refused_before_any_work() {
    let dir = temp_dir("dir");
    inputs(&dir);
    let o = softarm(&[
        "forward",
        "--robot",
        "stiff-flop-2016",
        "--pressures",
        path_str(&dir.join("pressures.csv")),
        "--out",
        path_str(&dir),
    ]);
    assert_fails(&o, 2, "is a directory");
}

#[test]
fn a_replaced_output_keeps_its_permissions_and_a_symlink_keeps_pointing_at_it() {
    use std::os::unix::fs::PermissionsExt;
    let dir = temp_dir("perm");
    inputs(&dir);
    let out = dir.join("results.csv");
    std::fs::write(&out, "previous\n").unwrap();
    std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o640)).unwrap();
    let link = dir.join("link.csv");
    std::os::unix::fs::symlink(&out, &link).unwrap();
    let o = softarm(&[
        "forward",
        "--robot",
        "stiff-flop-2016",
        "--pressures",
        path_str(&dir.join("pressures.csv")),
        "--out",
        path_str(&link),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.starts_with("pose,module,x_mm"), "{text}");
    let mode = std::fs::metadata(&out).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o640);
}
