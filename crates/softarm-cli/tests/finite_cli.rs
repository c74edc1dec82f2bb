//! Finite in, finite out through the binary and the API: each silently wrong result found by
//! hostile input (exit 0 with NaN, inf, `null` or `feasible = true`) is now a named error with a
//! non-zero exit status, and no output holds a number that is not finite.
//!
//! Exit status: 1 a computation failed (including `robot check` finding problems), 2 malformed
//! input.

mod common;

use common::{actuator_args, assert_fails, softarm, stderr, stdout, temp_dir, write};
use serde_json::Value;
use softarm::{builtin_toml, RobotSpec};
use softarm_cli::serve::api::Robots;

/// The module robot's TOML with one `key = …` line (its first occurrence) replaced.
fn module_with(key: &str, line: &str) -> String {
    let text = builtin_toml("stiff-flop-module").unwrap();
    let start = text
        .find(&format!("\n{key} = "))
        .unwrap_or_else(|| panic!("{key}"))
        + 1;
    let end = start + text[start..].find('\n').unwrap();
    format!("{}{line}{}", &text[..start], &text[end..])
}

/// No number of the output is NaN or infinite (CSV cells, JSON values and table words).
fn assert_no_non_finite(out: &str) {
    for word in out.split([',', ' ', ':', '\n', '[']) {
        let w = word
            .trim()
            .trim_matches(|c| c == '"' || c == ']' || c == '}');
        assert!(
            !matches!(
                w,
                "NaN" | "nan" | "inf" | "-inf" | "+inf" | "Infinity" | "-Infinity"
            ),
            "non-finite number {w:?} in output:\n{out}"
        );
    }
}

const POSE: &str = "pose,module,x_mm,y_mm,z_mm\n1,1,1,44,0\n";

/// `youngs_modulus_kpa = 1e306` passed `robot check` and `inverse` printed `NaN,NaN,NaN` with
/// `feasible = true` (and `null` pressures with `--json`).
#[test]
fn an_overflowing_modulus_is_refused_by_check_and_every_command() {
    let dir = temp_dir("modulus");
    for (name, line, field) in [
        (
            "e306.toml",
            "youngs_modulus_kpa = 1e306",
            "youngs_modulus_kpa = 1e306",
        ),
        (
            "ro308.toml",
            "outer_radius_mm = 1e308",
            "outer_radius_mm = 1e308",
        ),
        ("l324.toml", "length_mm = 5e-324", "length_mm = 5e-324"),
    ] {
        let key = line.split(' ').next().unwrap();
        let robot = write(&dir, name, &module_with(key, line));
        let out = softarm(&["robot", "check", &robot]);
        assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
        let err = stderr(&out);
        assert!(err.contains("module 1") && err.contains(field), "{err}");

        let poses = write(&dir, "pose.csv", POSE);
        for json in [false, true] {
            let mut args = vec!["inverse", "--robot", &robot, "--poses", &poses];
            if json {
                args.push("--json");
            }
            let out = softarm(&args);
            assert_fails(&out, 2, field);
            assert!(!stdout(&out).contains("true"), "{}", stdout(&out));
            assert_no_non_finite(&stdout(&out));
        }
    }
}

#[test]
fn robot_check_fails_on_descriptions_the_computations_fail_on() {
    let dir = temp_dir("check");
    for (line, needle) in [
        ("braid_angle_deg = 1e-300", "braid_angle_deg = 1e-300"),
        ("braid_angle_deg = 40.0", "54.7356"),
        ("density_kg_m3 = 1e300", "density_kg_m3 = 1e300"),
    ] {
        let key = line.split(' ').next().unwrap();
        let robot = write(&dir, "check.toml", &module_with(key, line));
        let out = softarm(&["robot", "check", &robot]);
        assert_eq!(out.status.code(), Some(1), "{line}: {}", stdout(&out));
        assert!(stderr(&out).contains(needle), "{}", stderr(&out));
    }
    // Four gravity components: a problem for `robot check` (exit 1), a malformed description
    // for the computations (exit 2), naming the field.
    let robot = write(
        &dir,
        "g4.toml",
        &module_with("gravity_m_s2", "gravity_m_s2 = [0.0, 9.81, 0.0, 5.0]"),
    );
    let out = softarm(&["robot", "check", &robot]);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert!(
        err.contains("gravity_m_s2") && err.contains("3 components"),
        "{err}"
    );
    let poses = write(&dir, "pose-g4.csv", POSE);
    let out = softarm(&["inverse", "--robot", &robot, "--poses", &poses]);
    assert_fails(&out, 2, "3 components");
}

/// `robot show` printed `inf`, which `robot check` then rejected: what `show` prints of an
/// accepted description at the limits is finite and accepted again.
#[test]
fn robot_show_of_a_description_at_the_limits_is_accepted_by_check() {
    let dir = temp_dir("limits");
    let robot = module_with("youngs_modulus_kpa", "youngs_modulus_kpa = 0.001")
        .replace("mass_g = 13.47", "mass_g = 1e9");
    let path = write(&dir, "limits.toml", &robot);
    let out = softarm(&["robot", "show", &path]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let shown = stdout(&out);
    assert_no_non_finite(&shown);
    let again = write(&dir, "limits-shown.toml", &shown);
    let out = softarm(&["robot", "check", &again]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
}

/// Load cells of 1e308 gave NaN/±inf pressures with exit 0.
#[test]
fn absurd_loads_are_per_pose_failures_naming_the_force() {
    let dir = temp_dir("loads");
    let poses = write(
        &dir,
        "loads.csv",
        "pose,module,x_mm,y_mm,z_mm,fx_n\n1,1,1,58,0,1e308\n2,1,1,58,0,0\n",
    );
    for json in [false, true] {
        let mut args = vec!["inverse", "--robot", "stiff-flop-module", "--poses", &poses];
        if json {
            args.push("--json");
        }
        let out = softarm(&args);
        assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
        let stdout = stdout(&out);
        assert_no_non_finite(&stdout);
        if json {
            let rows: Value = serde_json::from_str(&stdout).unwrap();
            let first = &rows[0];
            assert_eq!(first["feasible"], Value::Bool(false), "{first}");
            assert!(
                first["status"]
                    .as_str()
                    .unwrap()
                    .contains("force component 1e308 N"),
                "{first}"
            );
            // The second pose is computed: finite pressures.
            assert!(
                rows[1]["p1_kpa"].as_f64().unwrap().is_finite(),
                "{}",
                rows[1]
            );
        } else {
            let first = stdout.lines().nth(1).unwrap();
            assert!(
                first.contains(",false,") && first.contains("force component 1e308 N"),
                "{first}"
            );
        }
    }
    let pressures = write(
        &dir,
        "pressures.csv",
        "pose,module,p1_kpa,p2_kpa,p3_kpa,fx_n\n1,1,0,0,0,1e308\n",
    );
    for json in [false, true] {
        let mut args = vec![
            "forward",
            "--robot",
            "stiff-flop-module",
            "--pressures",
            &pressures,
        ];
        if json {
            args.push("--json");
        }
        let out = softarm(&args);
        assert_ne!(out.status.code(), Some(0), "{}", stdout(&out));
        assert_no_non_finite(&stdout(&out));
        let all = format!("{}{}", stdout(&out), stderr(&out));
        assert!(all.contains("1e308"), "{all}");
    }
}

/// `energy` printed inf with exit 0 at a configuration where the formulas overflow.
#[test]
fn energy_at_an_overflowing_configuration_is_an_error() {
    let dir = temp_dir("energy");
    let robot = write(
        &dir,
        "simplified.toml",
        &module_with("chamber_model", "chamber_model = \"simplified\""),
    );
    let out = softarm(&[
        "energy",
        "--robot",
        &robot,
        "--module",
        "1",
        "--kappa-per-m",
        "0",
        "--phi-deg",
        "0",
        "--length-mm",
        "1e200",
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", stdout(&out));
    assert_no_non_finite(&stdout(&out));
    assert!(stderr(&out).contains("module 1: "), "{}", stderr(&out));
}

/// `actuator` printed inf/NaN: an overflowing stretch is an out-of-domain row naming the
/// quantity, never a number.
#[test]
fn actuator_rows_are_finite_or_name_the_problem() {
    for json in [false, true] {
        let mut args = actuator_args("stiff-flop-module", "1e300:1e300:1");
        if json {
            args.push("--json");
        }
        let out = softarm(&args);
        let stdout = stdout(&out);
        if json {
            let rows: Value = serde_json::from_str(&stdout).unwrap();
            for key in ["braided", "simplified"] {
                // Either a finite pressure or null with the reason.
                let p = &rows[0][format!("p_{key}_kpa")];
                assert!(
                    p.as_f64().is_some_and(f64::is_finite)
                        || (p.is_null() && rows[0][format!("{key}_error")].is_string()),
                    "{stdout}"
                );
            }
            assert!(stdout.contains("free-chamber pressure"), "{stdout}");
        } else {
            // The two pressure cells of the row: each a finite number or "out of domain: …".
            let row = stdout.lines().nth(2).unwrap();
            let cells: Vec<&str> = row
                .split("  ")
                .map(str::trim)
                .filter(|c| !c.is_empty())
                .collect();
            assert_eq!(cells[0], "1e+300", "{row}");
            for cell in &cells[1..] {
                assert!(
                    cell.starts_with("out of domain: ")
                        || cell.parse::<f64>().is_ok_and(f64::is_finite),
                    "{row}"
                );
            }
            assert!(row.contains("free-chamber pressure p [Pa]"), "{row}");
        }
    }
}

fn log_line(q: &str, ft: &str) -> String {
    format!(
        "time_s,p0_bar,p1_bar,p2_bar,base_x_mm,base_y_mm,base_z_mm,tip_x_mm,tip_y_mm,tip_z_mm,tip_q0,tip_qx,tip_qy,tip_qz,fx_n,fy_n,fz_n,mx_nmm,my_nmm,mz_nmm\n\
         0,1,1,1,0,0,0,0,0,-90,1,0,0,0,0,0,0,0,0,0\n\
         0.05,1,1,1,0,0,0,0,0,-90,{q},{ft}\n"
    )
}

/// `import stiff-flop-log` wrote NaN positions from a zero or tiny quaternion and NaN loads
/// from 1e308 forces.
#[test]
fn import_refuses_bad_quaternions_and_absurd_forces_and_writes_nothing() {
    let dir = temp_dir("import");
    for (q, ft, needle) in [
        ("0,0,0,0", "0,0,0,0,0,0", "columns 11..14"),
        ("1e-300,0,0,0", "0,0,0,0,0,0", "unit quaternion"),
        ("1,0,0,0", "1e308,0,0,0,0,0", "column 15 (fx_n)"),
    ] {
        let log = write(&dir, "log.csv", &log_line(q, ft));
        let out_path = dir.join("imported.csv");
        let _ = std::fs::remove_file(&out_path);
        let out = softarm(&[
            "import",
            "stiff-flop-log",
            &log,
            "--at",
            "0.05",
            "--out",
            out_path.to_str().unwrap(),
        ]);
        assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
        let err = stderr(&out);
        assert!(err.contains("line 3") && err.contains(needle), "{err}");
        assert!(!out_path.exists(), "an output was written");
        assert_no_non_finite(&stdout(&out));
    }
}

/// `identify` on a data set of zero pressures "converged" to E = 4.8e-14 kPa, wrote `--out` and
/// exited 0 although forward statics failed on every trial: now a degenerate fit, exit 1,
/// nothing written.
#[test]
fn identify_reports_a_degenerate_fit_and_writes_nothing() {
    let dir = temp_dir("identify");
    let data = write(
        &dir,
        "zero-pressures.csv",
        "trial,module,x_mm,y_mm,z_mm,p1_kpa,p2_kpa,p3_kpa\n\
         1,1,0,54.5,0,0,0,0\n2,1,0.5,55,0,0,0,0\n3,1,0,56,0.5,0,0,0\n4,1,-0.5,57,0,0,0,0\n",
    );
    let out_path = dir.join("fitted.toml");
    let _ = std::fs::remove_file(&out_path);
    let out = softarm(&[
        "identify",
        "--robot",
        "stiff-flop-module",
        "--data",
        &data,
        "--fit",
        "youngs_modulus_kpa",
        "--out",
        out_path.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(
        err.contains("degenerate") && err.contains("youngs_modulus_kpa"),
        "{err}"
    );
    assert!(!out_path.exists(), "the fitted description was written");
}

/// `/api/inverse` answered `null` pressures with `feasible: true` for a robot with E = 1e306 and
/// for 1e308 N tip forces: both are errors (a 400 with the message) naming the quantity.
#[test]
fn the_api_refuses_overflowing_robots_and_loads() {
    let robots = Robots::new("stiff-flop-module").unwrap();
    let robot = module_with("youngs_modulus_kpa", "youngs_modulus_kpa = 1e306");
    let body = serde_json::json!({ "robot": robot, "tips_mm": [[1.0, 58.0, 0.0]] }).to_string();
    let e = robots.inverse(&body).unwrap_err();
    assert!(e.contains("youngs_modulus_kpa = 1e306"), "{e}");
    let e = robots.forward(
        &serde_json::json!({ "robot": robot, "pressures_kpa": [[0.0, 0.0, 0.0]] }).to_string(),
    );
    assert!(e.unwrap_err().contains("youngs_modulus_kpa = 1e306"));

    let body = serde_json::json!({
        "tips_mm": [[1.0, 58.0, 0.0]],
        "tip_forces_n": [[1e308, 0.0, 0.0]],
    })
    .to_string();
    let e = robots.inverse(&body).unwrap_err();
    assert!(e.contains("1e308"), "{e}");
    let body = serde_json::json!({
        "pressures_kpa": [[0.0, 0.0, 0.0]],
        "tip_forces_n": [[1e308, 0.0, 0.0]],
    })
    .to_string();
    assert!(robots.forward(&body).unwrap_err().contains("1e308"));

    // A sound request: every number of the answer finite, pressures present.
    let body = serde_json::json!({ "tips_mm": [[1.0, 58.0, 0.0]] }).to_string();
    let answer: Value = serde_json::from_str(&robots.inverse(&body).unwrap()).unwrap();
    for p in answer["pressures_kpa"][0].as_array().unwrap() {
        assert!(p.as_f64().unwrap().is_finite(), "{answer}");
    }
    let _ = RobotSpec::from_toml_str(&robot, "r").unwrap();
}

/// The API quotes the JSON parser's message cut short: serde names an unknown key whole, and a
/// request may carry a key of any length (a fuzz finding).
#[test]
fn the_api_cuts_long_parser_messages() {
    let robots = Robots::new("stiff-flop-module").unwrap();
    let key = "k".repeat(5000);
    let body = format!("{{\"{key}\": 1, \"pressures_kpa\": [[0, 0, 0]]}}");
    let e = robots.forward(&body).unwrap_err();
    assert!(e.starts_with("bad request JSON: unknown field"), "{e}");
    assert!(e.chars().count() < 400, "{} characters", e.chars().count());
    assert!(e.ends_with("(message cut) at line 1 column 5003"), "{e}");
    // A short message is passed on whole.
    let e = robots.forward("{\"x\": 1}").unwrap_err();
    assert!(e.starts_with("bad request JSON: unknown field `x`"), "{e}");
    assert!(!e.contains("cut"), "{e}");
}
