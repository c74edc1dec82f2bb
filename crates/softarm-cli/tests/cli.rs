//! End-to-end tests of the `softarm` binary: outputs against the library (bit for bit) and against
//! the reference vectors of `../shared/vectors/public.json` (≤ 1e-9 relative, as the file
//! prescribes), and every kind of bad input.

mod common;

use std::path::Path;
use std::process::Output;

use common::{
    actuator_args, arm, assert_fails, csv_records, examples, softarm, stderr, stdout, temp_dir,
    write,
};
use serde_json::Value;
use softarm::kinematics::Arc;
use softarm::Robot;

const REL: f64 = 1e-9;

fn num(row: &std::collections::HashMap<String, String>, col: &str) -> f64 {
    row[col]
        .parse()
        .unwrap_or_else(|_| panic!("{col} = {:?}", row[col]))
}

/// `softarm forward --robot <robot> --pressures <file>`, with `csv` written to `dir/name`.
fn forward_csv(dir: &Path, robot: &str, name: &str, csv: &str) -> Output {
    softarm(&[
        "forward",
        "--robot",
        robot,
        "--pressures",
        &write(dir, name, csv),
    ])
}

/// `softarm inverse --robot <robot> --poses <file>`, with `csv` written to `dir/name`.
fn inverse_csv(dir: &Path, robot: &str, name: &str, csv: &str) -> Output {
    softarm(&[
        "inverse",
        "--robot",
        robot,
        "--poses",
        &write(dir, name, csv),
    ])
}

// ------------------------------------------------------------------------------------ energy

/// The numbers after `"key":` in a JSON text, parsed with Rust's exact float parser (serde_json's
/// default float parsing is best-effort, not guaranteed to the last bit).
fn json_numbers(text: &str, key: &str) -> Vec<f64> {
    let pat = format!("\"{key}\"");
    let start = text.find(&pat).unwrap_or_else(|| panic!("no {key}")) + pat.len();
    let rest = text[start..]
        .trim_start()
        .strip_prefix(':')
        .unwrap()
        .trim_start();
    let body = match rest.strip_prefix('[') {
        Some(r) => &r[..r.find(']').unwrap()],
        None => &rest[..rest.find([',', '}', '\n']).unwrap()],
    };
    body.split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse().unwrap_or_else(|_| panic!("{key}: {s:?}")))
        .collect()
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn energy_json_equals_the_library_to_the_last_bit() {
    for (robot, module, kappa, phi, len) in [
        ("stiff-flop-2016", 1, 10.0, -30.0, 21.0),
        ("stiff-flop-2016", 1, 0.0, 0.0, 20.0),
        ("stiff-flop-2016", 2, 12.5, 140.0, 30.25),
        ("stiff-flop-2016", 2, 1e-9, 5.0, 28.2),
        ("stiff-flop-module", 1, 15.0, 77.0, 50.0),
    ] {
        let args: Vec<String> = [
            "energy",
            "--robot",
            robot,
            "--module",
            &module.to_string(),
            "--kappa-per-m",
            &kappa.to_string(),
            "--phi-deg",
            &phi.to_string(),
            "--length-mm",
            &len.to_string(),
            "--json",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        let o = softarm(&args.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(o.status.success(), "{}", stderr(&o));
        let text = stdout(&o);
        let v: Value = serde_json::from_str(&text).unwrap();
        for key in [
            "chamber_lengths_m",
            "stretches",
            "w_s_j",
            "w_c_j",
            "v_c_m3",
            "dvc_dl_m2",
            "grad_elastic_j_per_m",
        ] {
            assert!(v.get(key).is_some(), "{key} missing in {text}");
        }
        let arm = arm(robot);
        let q = Arc {
            kappa_per_m: kappa,
            phi_rad: f64::to_radians(phi),
            length_m: len / 1e3,
        }
        .to_q();
        let e = arm.module_energies(module - 1, &q).unwrap();
        let tag = format!("{robot} module {module} κ {kappa} φ {phi} l {len}");
        for (key, want) in [
            ("chamber_lengths_m", e.chamber_lengths_m.to_vec()),
            ("stretches", e.stretches.to_vec()),
            ("w_s_j", vec![e.w_s_j]),
            ("w_c_j", e.w_c_j.to_vec()),
            ("v_c_m3", e.v_c_m3.to_vec()),
            ("dvc_dl_m2", e.dvc_dl_m2.to_vec()),
            ("grad_elastic_j_per_m", e.grad_elastic_j_per_m.to_vec()),
        ] {
            assert_eq!(bits(&json_numbers(&text, key)), bits(&want), "{tag}: {key}");
        }
    }
}

#[test]
fn energy_table_prints_every_quantity() {
    let o = softarm(&[
        "energy",
        "--robot",
        "stiff-flop-2016",
        "--module",
        "1",
        "--kappa-per-m",
        "10",
        "--phi-deg",
        "-30",
        "--length-mm",
        "21",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    for what in [
        "W_S [J]",
        "W_C [J]",
        "v_C [m³]",
        "dv_C/dl [m²]",
        "l_j [m]",
        "λ_j",
        "[N]",
    ] {
        assert!(text.contains(what), "{what} missing:\n{text}");
    }
    let arm = arm("stiff-flop-2016");
    let q = Arc {
        kappa_per_m: 10.0,
        phi_rad: f64::to_radians(-30.0),
        length_m: 0.021,
    }
    .to_q();
    let e = arm.module_energies(0, &q).unwrap();
    // Full precision: every number of the library appears, bit for bit, among the table's tokens.
    let tokens: Vec<u64> = text
        .split(|c: char| c.is_whitespace() || c == '(' || c == ')' || c == ',')
        .filter_map(|t| t.parse::<f64>().ok())
        .map(f64::to_bits)
        .collect();
    let mut all = vec![e.w_s_j];
    for v in [
        &e.chamber_lengths_m,
        &e.stretches,
        &e.w_c_j,
        &e.v_c_m3,
        &e.dvc_dl_m2,
        &e.grad_elastic_j_per_m,
    ] {
        all.extend(v);
    }
    for x in all {
        assert!(tokens.contains(&x.to_bits()), "{x:e} missing:\n{text}");
    }
}

#[test]
fn energy_errors_are_plain_messages() {
    let base = ["energy", "--robot", "stiff-flop-2016", "--phi-deg", "0"];
    for (extra, want) in [
        (
            ["--module", "1", "--kappa-per-m", "40", "--length-mm", "20"],
            "κ·r_So",
        ),
        (
            ["--module", "3", "--kappa-per-m", "1", "--length-mm", "20"],
            "has 2 module(s)",
        ),
        (
            ["--module", "1", "--kappa-per-m", "1", "--length-mm", "-20"],
            "--length-mm -20",
        ),
        (
            ["--module", "0", "--kappa-per-m", "1", "--length-mm", "20"],
            "--module 0",
        ),
    ] {
        let args: Vec<&str> = base.iter().chain(extra.iter()).copied().collect();
        let o = softarm(&args);
        assert!(!o.status.success(), "{args:?}");
        let err = stderr(&o);
        assert!(err.starts_with("error: "), "{err}");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

// ---------------------------------------------------------------------------------- actuator

/// `softarm actuator --robot <robot> --module 1 --chamber 1 --stretch <stretch>` and `extra`.
fn actuator_chamber_1(robot: &str, stretch: &str, extra: &[&str]) -> Output {
    let mut args = actuator_args(robot, stretch);
    args.extend(extra);
    softarm(&args)
}

#[test]
fn actuator_curve_of_stiff_flop_2016_module_1() {
    let o = actuator_chamber_1("stiff-flop-2016", "1.0:1.5:0.05", &["--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 11);
    for (l, want) in [(1.05, 0.7961), (1.1, 1.4453), (1.2, 2.4535), (1.5, 4.3786)] {
        let row = rows
            .iter()
            .find(|r| r["stretch"].as_f64() == Some(l))
            .unwrap_or_else(|| panic!("no row at λ = {l}"));
        let p = row["p_braided_kpa"].as_f64().unwrap();
        assert!((p - want).abs() <= 5e-5, "λ = {l}: {p} kPa vs {want}");
        assert!(row["p_simplified_kpa"].as_f64().is_some());
    }
    // The table form shows the same numbers.
    let o = actuator_chamber_1("stiff-flop-2016", "1.5:1.5:0.1", &[]);
    assert!(o.status.success());
    assert!(stdout(&o).contains("4.3785"), "{}", stdout(&o));
}

/// `p_braided_kpa` of `softarm actuator` on chamber 1 of module 1 at stretches 1, 1.25, 1.5.
fn braided_pressure_curve(robot: &str) -> Vec<f64> {
    let o = softarm(&[
        "actuator",
        "--robot",
        robot,
        "--module",
        "1",
        "--chamber",
        "1",
        "--stretch",
        "1.0:1.5:0.25",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows: Value = serde_json::from_str(&stdout(&o)).unwrap();
    rows.as_array()
        .unwrap()
        .iter()
        .map(|r| r["p_braided_kpa"].as_f64().unwrap())
        .collect()
}

/// The curve of [`braided_pressure_curve`] equals the library's free-chamber law of the wall of
/// the description `toml` (its module 1, chamber 1) to 1e-9.
fn assert_curve_is_the_library_wall(toml: &str, curve: &[f64]) {
    let robot = softarm::Robot::from_toml_str(toml, "wall").unwrap();
    let m = &robot.modules()[0];
    let geo = softarm::chamber::ChamberGeometry::new(
        &m.chambers()[0],
        m.length_m(),
        m.youngs_modulus_pa(),
        softarm::robot::ChamberModel::Braided,
    )
    .with_material(m.material());
    for (i, l) in [1.0, 1.25, 1.5].into_iter().enumerate() {
        let want = geo.free_pressure(l).unwrap() / 1e3;
        assert!(
            (curve[i] - want).abs() <= 1e-9 * want.abs().max(1.0),
            "λ = {l}: {} vs {want}",
            curve[i]
        );
    }
}

/// A Yeoh module's chamber walls are Yeoh too: the actuator curve is the library's free-chamber
/// law of the Yeoh wall, equal to the neo-Hookean one at rest and above it at large stretch.
#[test]
fn actuator_curve_of_a_yeoh_module_uses_the_yeoh_wall() {
    let dir = temp_dir("actuator-yeoh");
    let toml = softarm::builtin_toml("stiff-flop-2016").unwrap().replace(
        "[[module]]\n",
        "[[module]]\nmaterial = { model = \"yeoh\", c2_kpa = 20.0, c3_kpa = 5.0 }\n",
    );
    let path = dir.join("yeoh.toml");
    std::fs::write(&path, &toml).unwrap();
    let (yeoh, neo) = (
        braided_pressure_curve(path.to_str().unwrap()),
        braided_pressure_curve("stiff-flop-2016"),
    );
    assert_curve_is_the_library_wall(&toml, &yeoh);
    assert!(yeoh[0].abs() < 1e-9 && neo[0].abs() < 1e-9);
    assert!(
        yeoh[1] > neo[1] * 1.01 && yeoh[2] > neo[2] * 1.05,
        "{yeoh:?} vs {neo:?}"
    );
}

/// A Mooney–Rivlin module's chamber walls carry its C01: the actuator curve is the library's
/// free-chamber law of that wall, equal to the neo-Hookean one at rest and above it under
/// extension; a C01 above E/6 is malformed input (exit 2) naming the field.
#[test]
fn actuator_curve_of_a_mooney_rivlin_module_uses_its_wall() {
    let dir = temp_dir("actuator-mooney");
    let with = |c01_kpa: f64| {
        softarm::builtin_toml("stiff-flop-2016").unwrap().replace(
            "[[module]]\n",
            &format!(
                "[[module]]\nmaterial = {{ model = \"mooney-rivlin\", c01_kpa = {c01_kpa} }}\n"
            ),
        )
    };
    let toml = with(2.0);
    let path = dir.join("mooney.toml");
    std::fs::write(&path, &toml).unwrap();
    let (mooney, neo) = (
        braided_pressure_curve(path.to_str().unwrap()),
        braided_pressure_curve("stiff-flop-2016"),
    );
    assert_curve_is_the_library_wall(&toml, &mooney);
    assert!(mooney[0].abs() < 1e-9 && neo[0].abs() < 1e-9);
    assert!(mooney[2] > neo[2] * 1.01, "{mooney:?} vs {neo:?}");
    // E = 17.324 kPa: C01 ≤ E/6 = 2.887 kPa.
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, with(3.0)).unwrap();
    let o = softarm(&[
        "actuator",
        "--robot",
        bad.to_str().unwrap(),
        "--module",
        "1",
        "--chamber",
        "1",
        "--stretch",
        "1.0:1.5:0.25",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("material.c01_kpa"), "{}", stderr(&o));
}

/// A Yeoh material whose `dW/dI1 = C1 + 2C2 u + 3C3 u²` would vanish at a reachable strain is
/// malformed input (exit 2) naming the module and the field: a negative C2 passes only with
/// `C2² < 3 C1 C3` (C1 = E/6 of the module), a negative C3 never; the accepted one computes.
#[test]
fn a_yeoh_material_not_positive_over_every_strain_is_refused_with_the_field_named() {
    let dir = temp_dir("yeoh-range");
    let base = softarm::builtin_toml("stiff-flop-2016").unwrap();
    let c1_kpa =
        softarm::Robot::load("stiff-flop-2016").unwrap().modules()[0].youngs_modulus_pa() / 6e3;
    let run = |name: &str, c2_kpa: f64, c3_kpa: f64| {
        let toml = base.replacen(
            "[[module]]\n",
            &format!(
                "[[module]]\nmaterial = {{ model = \"yeoh\", c2_kpa = {c2_kpa}, c3_kpa = {c3_kpa} }}\n"
            ),
            1,
        );
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, toml).unwrap();
        softarm(&[
            "actuator",
            "--robot",
            path.to_str().unwrap(),
            "--module",
            "1",
            "--chamber",
            "1",
            "--stretch",
            "1.0:1.5:0.25",
        ])
    };
    // C3 = C1: the bound is C2 > −√3 C1.
    let o = run("ok", -1.5 * c1_kpa, c1_kpa);
    assert!(o.status.success(), "{}", stderr(&o));
    for (name, c2, c3, field, needle) in [
        ("c2", -1.8 * c1_kpa, c1_kpa, "material.c2_kpa", "C2²"),
        ("c2-alone", -0.1, 0.0, "material.c2_kpa", "C2²"),
        ("c3", 1.0, -0.1, "material.c3_kpa", "≥ 0"),
    ] {
        let o = run(name, c2, c3);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        let err = stderr(&o);
        assert!(
            err.contains("module 1") && err.contains(field) && err.contains(needle),
            "{name}: {err}"
        );
    }
}

#[test]
fn actuator_marks_rows_out_of_domain_and_rejects_bad_ranges() {
    // The module's braid (γ0 ≈ 86.18°) allows dv_C/dl > 0 only up to λ ≈ 8.7.
    let o = actuator_chamber_1("stiff-flop-module", "8:10:1", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert_eq!(text.matches("out of domain: ").count(), 2, "{text}");
    for bad in [
        "1:2:0",
        "1:2:-0.1",
        "2:1:0.1",
        "a:2:0.1",
        "1:2",
        "0:10:1e-5",
    ] {
        let o = actuator_chamber_1("stiff-flop-2016", bad, &[]);
        assert_eq!(o.status.code(), Some(2), "{bad}");
        assert!(stderr(&o).contains("--stretch"), "{bad}: {}", stderr(&o));
    }
    let o = softarm(&[
        "actuator",
        "--robot",
        "stiff-flop-2016",
        "--module",
        "1",
        "--chamber",
        "4",
    ]);
    assert_fails(&o, 2, "3 chamber(s)");
}

// ------------------------------------------------------------------------- reference vectors

fn vectors() -> Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/vectors/public.json"
    );
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

fn triples(v: &Value) -> Vec<[f64; 3]> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|t| [f(&t[0]), f(&t[1]), f(&t[2])])
        .collect()
}

/// Robot TOML of a reference arm (as in crates/softarm/tests/vectors.rs): tip body `fL` at
/// `(0, lfs, 0)`.
fn vector_robot_toml(vec: &Value, name: &str, section: &str) -> String {
    let a = &vec["arms"][name];
    let mut toml =
        format!("name = \"{name}\"\ngravity_m_s2 = [0.0, -9.81, 0.0]\nsection = \"{section}\"\n");
    for m in a["modules"].as_array().unwrap() {
        assert!(m["braid"].as_bool().unwrap());
        toml += &format!(
            "[[module]]\nlength_mm = {}\nouter_radius_mm = {}\npassage_radius_mm = {}\nyoungs_modulus_kpa = {}\nweight_n = {}\ntwist_deg = {}\n\
             [module.chamber_triad]\naxis_radius_mm = {}\ninner_radius_mm = {}\nouter_radius_mm = {}\nbraid_angle_deg = {}\n\
             [[module.tip_body]]\nweight_n = {}\noffset_mm = [0.0, {}, 0.0]\n",
            f(&m["li"]) * 1e3,
            f(&m["rSo"]) * 1e3,
            f(&m["rSi"]) * 1e3,
            f(&m["E"]) / 1e3,
            f(&m["w"]),
            f(&m["phi_b"]).to_degrees(),
            f(&m["rC"]) * 1e3,
            f(&m["rii"]) * 1e3,
            f(&m["roi"]) * 1e3,
            f(&m["gamma0_deg"]),
            f(&m["fL"]),
            f(&m["lfs"]) * 1e3,
        );
    }
    toml
}

fn close(got: f64, want: f64, scale: f64, what: &str) {
    let tol = REL * want.abs().max(1e-3 * scale);
    assert!(
        (got - want).abs() <= tol,
        "{what}: got {got:e}, want {want:e} (|Δ| = {:e} > {tol:e})",
        (got - want).abs()
    );
}

fn section_of(case: &Value) -> &'static str {
    if case["mode"] == "exact" {
        "chord"
    } else {
        "closed"
    }
}

/// (case name, world tip positions [m], expected pressures [Pa]).
type InverseCase = (String, Value, Value);

#[test]
fn inverse_through_the_cli_reproduces_the_reference_vectors() {
    let vec = vectors();
    let dir = temp_dir("inverse-vectors");
    // (arm, section) → [(case name, tips, expected pressures)]
    let mut runs: std::collections::BTreeMap<(String, &str), Vec<InverseCase>> = Default::default();
    for case in vec["cases"].as_array().unwrap() {
        let Some(tips) = case["input"].get("world_tip_positions") else {
            continue;
        };
        let arm = case["arm"].as_str().unwrap().to_string();
        let name = case["name"].as_str().unwrap().to_string();
        runs.entry((arm.clone(), section_of(case)))
            .or_default()
            .push((name.clone(), tips.clone(), case["pressures"].clone()));
        if let Some(p) = case.get("pressures_exact_section") {
            runs.entry((arm, "chord"))
                .or_default()
                .push((name, tips.clone(), p.clone()));
        }
    }
    let mut checked = 0;
    for ((arm, section), cases) in &runs {
        let robot = write(
            &dir,
            &format!("{arm}-{section}.toml"),
            &vector_robot_toml(&vec, arm, section),
        );
        // Columns in a different order, plus an unknown one: found by name.
        let mut csv = String::from("z_mm,comment,module,pose,x_mm,y_mm\n");
        for (i, (_, tips, _)) in cases.iter().enumerate() {
            for (n, t) in triples(tips).iter().enumerate() {
                csv += &format!(
                    "{:e},ignored,{},{i},{:e},{:e}\n",
                    t[2] * 1e3,
                    n + 1,
                    t[0] * 1e3,
                    t[1] * 1e3
                );
            }
        }
        let poses = write(&dir, &format!("{arm}-{section}-poses.csv"), &csv);
        let o = softarm(&["inverse", "--robot", &robot, "--poses", &poses]);
        assert!(o.status.success(), "{arm} {section}: {}", stderr(&o));
        let rows = csv_records(&stdout(&o));
        for (i, (name, _, want)) in cases.iter().enumerate() {
            for (n, w) in triples(want).iter().enumerate() {
                let row = rows
                    .iter()
                    .find(|r| r["pose"] == i.to_string() && r["module"] == (n + 1).to_string())
                    .unwrap();
                let scale = w.iter().fold(0.0f64, |a, b| a.max(b.abs()));
                for k in 0..3 {
                    close(
                        num(row, &format!("p{}_kpa", k + 1)) * 1e3,
                        w[k],
                        scale,
                        &format!("{arm} {name} ({section}) p{}{}", n + 1, k + 1),
                    );
                }
            }
            checked += 1;
        }
    }
    assert!(checked >= 9, "only {checked} inverse cases");
}

#[test]
fn forward_through_the_cli_reproduces_the_reference_vectors() {
    let vec = vectors();
    let dir = temp_dir("forward-vectors");
    let mut checked = 0;
    for (c, case) in vec["cases"].as_array().unwrap().iter().enumerate() {
        let fwd = &case["forward"];
        if fwd.get("q").is_none() {
            continue;
        }
        let arm = case["arm"].as_str().unwrap();
        let section = section_of(case);
        let robot = write(
            &dir,
            &format!("{arm}-{section}.toml"),
            &vector_robot_toml(&vec, arm, section),
        );
        let p = triples(
            fwd.get("input_pressures")
                .unwrap_or(&case["input"]["pressures"]),
        );
        let mut csv = String::from("pose,module,p1_kpa,p2_kpa,p3_kpa\n");
        for (n, p) in p.iter().enumerate() {
            csv += &format!(
                "case-{c},{},{:e},{:e},{:e}\n",
                n + 1,
                p[0] / 1e3,
                p[1] / 1e3,
                p[2] / 1e3
            );
        }
        let file = write(&dir, &format!("case-{c}.csv"), &csv);
        let o = softarm(&["forward", "--robot", &robot, "--pressures", &file]);
        assert!(o.status.success(), "{}: {}", case["name"], stderr(&o));
        let rows = csv_records(&stdout(&o));
        for (n, want) in triples(&fwd["world_tip_positions"]).iter().enumerate() {
            let row = &rows[n];
            assert_eq!(row["module"], (n + 1).to_string());
            assert_eq!(row["converged"], "true", "{}", case["name"]);
            for (k, col) in ["x_mm", "y_mm", "z_mm"].iter().enumerate() {
                close(
                    num(row, col) / 1e3,
                    want[k],
                    0.05,
                    &format!("{arm} {} tip {} {col}", case["name"], n + 1),
                );
            }
        }
        checked += 1;
    }
    assert!(checked >= 7, "only {checked} forward cases");
}

// --------------------------------------------------------------------- batch: the good path

/// Equal up to serde_json's float parsing, which is best-effort (it can be 1 ulp off without its
/// `float_roundtrip` feature); the CLI's text itself is exact (see the energy test).
fn same_number(json: f64, csv: f64) {
    assert!(
        (json - csv).abs() <= 2.0 * f64::EPSILON * csv.abs(),
        "{json} vs {csv}"
    );
}

#[test]
fn sample_files_round_trip_and_json_matches_csv() {
    let dir = temp_dir("samples");
    for robot in ["stiff-flop-2016", "stiff-flop-module"] {
        let pressures = examples(&format!("{robot}-pressures.csv"));
        let poses = examples(&format!("{robot}-poses.csv"));
        let out = dir.join(format!("{robot}-inverse.csv"));
        let o = softarm(&[
            "inverse",
            "--robot",
            robot,
            "--poses",
            &poses,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(o.stdout.is_empty());
        assert!(
            stderr(&o).trim_end().ends_with("0 of 8 poses failed")
                || stderr(&o).trim_end().ends_with("0 of 10 poses failed"),
            "{}",
            stderr(&o)
        );
        let inv = csv_records(&std::fs::read_to_string(&out).unwrap());
        let given = csv_records(&std::fs::read_to_string(&pressures).unwrap());
        assert_eq!(inv.len(), given.len());
        for (got, want) in inv.iter().zip(&given) {
            assert_eq!(got["pose"], want["pose"]);
            assert_eq!(got["feasible"], "true");
            assert_eq!(got["status"], "");
            for col in ["p1_kpa", "p2_kpa", "p3_kpa"] {
                // The sample poses come from forward statics of the sample pressures.
                assert!(
                    (num(got, col) - num(want, col)).abs() < 1e-6,
                    "{robot} {col}: {} vs {}",
                    got[col],
                    want[col]
                );
            }
        }
        // JSON: the same rows, as objects.
        let o = softarm(&["inverse", "--robot", robot, "--poses", &poses, "--json"]);
        assert!(o.status.success());
        let json: Value = serde_json::from_str(&stdout(&o)).unwrap();
        let json = json.as_array().unwrap();
        assert_eq!(json.len(), inv.len());
        for (j, c) in json.iter().zip(&inv) {
            assert_eq!(j["pose"].as_str().unwrap(), c["pose"]);
            assert_eq!(j["module"].as_u64().unwrap().to_string(), c["module"]);
            assert_eq!(j["feasible"], Value::Bool(true));
            same_number(j["p2_kpa"].as_f64().unwrap(), num(c, "p2_kpa"));
        }
        let o = softarm(&[
            "forward",
            "--robot",
            robot,
            "--pressures",
            &pressures,
            "--json",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let json: Value = serde_json::from_str(&stdout(&o)).unwrap();
        let poses_rows = csv_records(&std::fs::read_to_string(&poses).unwrap());
        for (j, p) in json.as_array().unwrap().iter().zip(&poses_rows) {
            assert_eq!(j["converged"], Value::Bool(true));
            assert!(j["iterations"].as_u64().unwrap() > 0);
            assert!(j["min_eigenvalue"].as_f64().unwrap() > 0.0);
            // The sample poses are this forward output (examples/README.md), to rounding.
            for col in ["x_mm", "y_mm", "z_mm"] {
                let (got, want) = (j[col].as_f64().unwrap(), num(p, col));
                assert!((got - want).abs() <= 1e-9, "{robot} {col}: {got} vs {want}");
            }
        }
    }
}

#[test]
fn tip_loads_reach_the_library() {
    let dir = temp_dir("loads");
    // One module, a 0.05 N sideways force and a 2 N·mm moment on its tip.
    let csv = "pose,module,p1_kpa,p2_kpa,p3_kpa,fx_n,mz_nmm\n1,1,10,20,30,0.05,2\n";
    let o = forward_csv(&dir, "stiff-flop-module", "p.csv", csv);
    assert!(o.status.success(), "{}", stderr(&o));
    let row = &csv_records(&stdout(&o))[0];
    let arm = arm("stiff-flop-module");
    // No load-point columns: the force acts at the robot's default load point (this robot:
    // [0, 14.5, 0] mm, the force sensor's far end).
    let wrench = |point: Option<[f64; 3]>| softarm::loads::ModuleWrench {
        force_world_n: [0.05, 0.0, 0.0],
        moment_world_nm: [0.0, 0.0, 0.002],
        point_tip_m: point,
    };
    let loads = softarm::loads::Loads::at_points(arm.robot(), &[wrench(None)]);
    assert_eq!(loads.forces[0].point_tip_m, [0.0, 0.0145, 0.0]);
    let sol = arm
        .forward_statics(
            &[[10e3, 20e3, 30e3]],
            &loads,
            &softarm::statics::ForwardOptions::default(),
        )
        .unwrap();
    assert_eq!(num(row, "x_mm"), sol.tracked_world_m[0][0] * 1e3);
    assert_eq!(num(row, "z_mm"), sol.tracked_world_m[0][2] * 1e3);
    // Without the loads the pose differs.
    let o = forward_csv(
        &dir,
        "stiff-flop-module",
        "q.csv",
        "pose,module,p1_kpa,p2_kpa,p3_kpa\n1,1,10,20,30\n",
    );
    let free = &csv_records(&stdout(&o))[0];
    assert!((num(free, "x_mm") - num(row, "x_mm")).abs() > 1e-3);
    // Inverse of the loaded pose with the same loads gives the pressures back.
    let csv = format!(
        "pose,module,x_mm,y_mm,z_mm,fx_n,mz_nmm\n1,1,{},{},{},0.05,2\n",
        row["x_mm"], row["y_mm"], row["z_mm"]
    );
    let o = inverse_csv(&dir, "stiff-flop-module", "x.csv", &csv);
    assert!(o.status.success(), "{}", stderr(&o));
    let inv = &csv_records(&stdout(&o))[0];
    for (col, want) in [("p1_kpa", 10.0), ("p2_kpa", 20.0), ("p3_kpa", 30.0)] {
        assert!((num(inv, col) - want).abs() < 1e-7, "{col} {}", inv[col]);
    }
    // A load point given per row (tip frame, mm) overrides the default: at the tip itself the
    // pose is the library's with the force at the tip, and differs from the default's.
    let o = forward_csv(
        &dir,
        "stiff-flop-module",
        "tip.csv",
        "pose,module,p1_kpa,p2_kpa,p3_kpa,fx_n,mz_nmm,load_point_x_mm,load_point_y_mm,load_point_z_mm\n1,1,10,20,30,0.05,2,0,0,0\n",
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let at_tip = &csv_records(&stdout(&o))[0];
    let sol = arm
        .forward_statics(
            &[[10e3, 20e3, 30e3]],
            &softarm::loads::Loads::at_points(arm.robot(), &[wrench(Some([0.0; 3]))]),
            &softarm::statics::ForwardOptions::default(),
        )
        .unwrap();
    assert_eq!(num(at_tip, "x_mm"), sol.tracked_world_m[0][0] * 1e3);
    assert!((num(at_tip, "x_mm") - num(row, "x_mm")).abs() > 1e-2);
    // A partial load point is malformed input (exit 2) naming line and column.
    let o = forward_csv(
        &dir,
        "stiff-flop-module",
        "partial.csv",
        "pose,module,p1_kpa,p2_kpa,p3_kpa,fx_n,load_point_x_mm,load_point_z_mm\n1,1,10,20,30,0.05,0,1\n",
    );
    assert_fails(&o, 2, "line 2, column load_point_y_mm");
}

#[test]
fn files_larger_than_a_chunk_keep_their_order() {
    let dir = temp_dir("chunks");
    let sample = std::fs::read_to_string(examples("stiff-flop-module-poses.csv")).unwrap();
    let rows: Vec<&str> = sample.lines().skip(1).collect();
    let mut csv = String::from("pose,module,x_mm,y_mm,z_mm\n");
    let n = 4096 * 2 + 17;
    for i in 0..n {
        let r = rows[i % rows.len()];
        let (_, rest) = r.split_once(',').unwrap();
        csv += &format!("{i},{rest}\n");
    }
    let file = write(&dir, "big.csv", &csv);
    let o = softarm(&["inverse", "--robot", "stiff-flop-module", "--poses", &file]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = csv_records(&stdout(&o));
    assert_eq!(out.len(), n);
    for (i, r) in out.iter().enumerate() {
        assert_eq!(r["pose"], i.to_string());
    }
    assert!(stderr(&o)
        .trim_end()
        .ends_with(&format!("0 of {n} poses failed")));
}

/// A pose id that comes back after other poses is refused wherever it comes back: numbered poses
/// in increasing order (kept as runs), numbers out of order, numbers written differently (`07`
/// is another id than `7`) and other text, over more than one chunk.
#[test]
fn a_reappearing_pose_id_is_found_among_numbered_and_other_ids() {
    let dir = temp_dir("reappearing");
    let row = |id: &str| format!("{id},1,0,58.7,0\n");
    let numbered: String = (1..=5000).map(|i| row(&i.to_string())).collect();
    let head = "pose,module,x_mm,y_mm,z_mm\n";
    for (tail, line, id) in [
        (row("2500"), 5002, "2500"),
        (
            [9000, 7000, 8000, 7000]
                .map(|i| row(&i.to_string()))
                .concat(),
            5005,
            "7000",
        ),
        (["07", "7a", "08", "7a"].map(row).concat(), 5005, "7a"),
        (format!("{}{}", row("5001"), row("1")), 5003, "1"),
    ] {
        let file = write(&dir, "poses.csv", &format!("{head}{numbered}{tail}"));
        let o = softarm(&["inverse", "--robot", "stiff-flop-module", "--poses", &file]);
        assert_fails(
            &o,
            2,
            &format!("line {line}, column pose: pose \"{id}\" appears again after other poses"),
        );
    }
    // Written differently, a number is another id: accepted.
    let file = write(
        &dir,
        "poses.csv",
        &format!("{head}{numbered}{}{}{}", row("07"), row("007"), row("+7")),
    );
    let o = softarm(&["inverse", "--robot", "stiff-flop-module", "--poses", &file]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(csv_records(&stdout(&o)).len(), 5003);
}

// ---------------------------------------------------------------------- batch: bad input

fn inverse_2016(dir: &Path, csv: &str) -> (Output, String) {
    let file = write(dir, "poses.csv", csv);
    (
        softarm(&["inverse", "--robot", "stiff-flop-2016", "--poses", &file]),
        file,
    )
}

#[test]
fn malformed_pose_files_stop_with_file_line_and_column() {
    let dir = temp_dir("malformed");
    let h = "pose,module,x_mm,y_mm,z_mm\n";
    let ok = "1,1,0,20,0\n1,2,0,48,0\n";
    for (body, want) in [
        (
            "pose,module,x,y,z\n1,1,0,20,0\n".to_string(),
            vec!["line 1", "missing columns x_mm, y_mm, z_mm"],
        ),
        (
            format!("{h}{ok}2,1,0,abc,0\n2,2,0,48,0\n"),
            vec!["line 4, column y_mm", "\"abc\" is not a number"],
        ),
        (
            format!("{h}{ok}2,1,0,20,0\n2,1,0,20,0\n"),
            vec![
                "line 5, column module",
                "duplicate row for pose \"2\", module 1",
            ],
        ),
        (
            format!("{h}{ok}2,3,0,20,0\n"),
            vec!["line 4, column module", "module 3", "2 module(s)"],
        ),
        (
            format!("{h}1,1,NaN,20,0\n1,2,0,48,0\n"),
            vec!["line 2, column x_mm", "not a finite number"],
        ),
        (
            format!("{h}1,1,0,20,inf\n1,2,0,48,0\n"),
            vec!["line 2, column z_mm", "not a finite number"],
        ),
        (
            format!("{h}1,1,0,20,0\n2,1,0,20,0\n2,2,0,48,0\n"),
            vec!["line 2, column module", "gives module(s) 1 but not 2"],
        ),
        (
            format!("{h}{ok}2,1,0,20,0\n2,2,0,48,0\n1,1,0,20,0\n1,2,0,48,0\n"),
            vec!["line 6, column pose", "appears again"],
        ),
        (
            format!("{h}{ok}2,1,0,20\n"),
            vec!["line 4", "4 field(s), but the header has 5"],
        ),
    ] {
        let (o, file) = inverse_2016(&dir, &body);
        assert_eq!(o.status.code(), Some(2), "{body}: {}", stderr(&o));
        let err = stderr(&o);
        assert!(err.starts_with("error: "), "{err}");
        assert!(err.contains(&file), "{err}");
        for w in want {
            assert!(err.contains(w), "{body:?}: {w:?} not in {err}");
        }
        assert!(!err.contains("panicked"), "{err}");
    }
    // The same rules hold for forward statics.
    let file = write(
        &dir,
        "p.csv",
        "pose,module,p1_kpa,p2_kpa,p3_kpa\n1,1,1,1,x\n1,2,1,1,1\n",
    );
    let o = softarm(&[
        "forward",
        "--robot",
        "stiff-flop-2016",
        "--pressures",
        &file,
    ]);
    assert_fails(&o, 2, "line 2, column p3_kpa");
    // A missing input file.
    let o = softarm(&[
        "inverse",
        "--robot",
        "stiff-flop-2016",
        "--poses",
        "/nonexistent.csv",
    ]);
    assert_fails(&o, 2, "/nonexistent.csv");
}

#[test]
fn an_unreachable_pose_is_a_status_row_and_the_run_goes_on() {
    let dir = temp_dir("unreachable");
    // Pose 1: module 1's tip on the axis below its base (θ = 2π needed). Pose 2: a valid pose.
    let csv = "pose,module,x_mm,y_mm,z_mm\n1,1,0,-10,0\n1,2,0,10,0\n2,1,0,20,0\n2,2,0,48.2,0\n";
    let (o, _) = inverse_2016(&dir, csv);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let rows = csv_records(&stdout(&o));
    assert_eq!(rows.len(), 4);
    for r in &rows[..2] {
        assert_eq!(r["feasible"], "false");
        assert_eq!(r["p1_kpa"], "");
        assert!(r["status"].contains("θ"), "{}", r["status"]);
    }
    for r in &rows[2..] {
        assert!(num(r, "p1_kpa").is_finite());
    }
    let err = stderr(&o);
    let last = err.trim_end().lines().last().unwrap();
    assert_eq!(last, "1 of 2 poses failed: 1 outside the model's domain");
}

/// The status of a pose outside the domain names the module at fault: here the second, whose
/// tip is on module 1's axis below module 1's tip.
#[test]
fn an_unreachable_second_module_is_named_module_2() {
    let dir = temp_dir("unreachable-2");
    let csv = "pose,module,x_mm,y_mm,z_mm\n1,1,0,20,0\n1,2,0,10,0\n";
    let (o, _) = inverse_2016(&dir, csv);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let rows = csv_records(&stdout(&o));
    assert_eq!(rows.len(), 2);
    for r in &rows {
        assert!(r["status"].starts_with("module 2: θ = "), "{}", r["status"]);
    }
}

#[test]
fn a_forward_solve_that_does_not_converge_is_a_status_row_with_exit_1() {
    let dir = temp_dir("not-converged");
    // 30 kPa on one channel of the soft stiff-flop-2016 module 1 (E ≈ 17 kPa): Newton runs into
    // the domain guard. Pose 2 is an ordinary equilibrium.
    let csv = "pose,module,p1_kpa,p2_kpa,p3_kpa\n1,1,30,0,0\n1,2,0,0,0\n2,1,1,0,0\n2,2,0,0,0\n";
    let file = write(&dir, "p.csv", csv);
    let out = dir.join("out.csv");
    let o = softarm(&[
        "forward",
        "--robot",
        "stiff-flop-2016",
        "--pressures",
        &file,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    // The run is complete: the output is written, every pose has its rows.
    let rows = csv_records(&std::fs::read_to_string(&out).unwrap());
    assert_eq!(rows.len(), 4);
    for r in &rows[..2] {
        assert_eq!(r["converged"], "false");
        assert!(r["status"].contains("domain"), "{}", r["status"]);
        // The row names the condition that stopped the solve: module 1 bent through a full turn.
        assert!(
            r["status"].contains("module 1: θ = ") && r["status"].contains("θ < 2π"),
            "{}",
            r["status"]
        );
        for key in ["x_mm", "y_mm", "z_mm", "min_eigenvalue"] {
            assert!(num(r, key).is_finite(), "{key} = {}", r[key]);
        }
    }
    for r in &rows[2..] {
        assert_eq!(r["converged"], "true");
        assert_eq!(r["status"], "");
    }
    let err = stderr(&o);
    let last = err.trim_end().lines().last().unwrap();
    assert!(
        last.starts_with("1 of 2 poses failed: 1 not converged"),
        "{last}"
    );
}

#[test]
fn unstable_equilibria_are_flagged_but_converged() {
    let dir = temp_dir("unstable");
    // The upright arm under 15 kPa in every channel: an equilibrium, but a buckling one.
    let csv =
        "pose,module,p1_kpa,p2_kpa,p3_kpa\n1,1,15,15,15\n1,2,15,15,15\n2,1,2,2,2\n2,2,2,2,2\n";
    let o = forward_csv(&dir, "stiff-flop-2016", "p.csv", csv);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let rows = csv_records(&stdout(&o));
    for r in &rows[..2] {
        assert_eq!(r["converged"], "true");
        assert!(num(r, "min_eigenvalue") < 0.0);
        assert_eq!(r["status"], "unstable equilibrium (min eigenvalue < 0)");
    }
    for r in &rows[2..] {
        assert!(num(r, "min_eigenvalue") > 0.0);
        assert_eq!(r["status"], "");
    }
    let err = stderr(&o);
    assert!(
        err.contains("1 of 2 poses converged to an unstable equilibrium"),
        "{err}"
    );
    assert!(err.trim_end().ends_with("0 of 2 poses failed"), "{err}");
}

#[test]
fn infeasible_poses_are_not_failures() {
    let dir = temp_dir("infeasible");
    // Strongly compressed: needs negative pressures, but is computed.
    let csv = "pose,module,x_mm,y_mm,z_mm\n1,1,0,15,0\n1,2,0,35,0\n";
    let (o, _) = inverse_2016(&dir, csv);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let rows = csv_records(&stdout(&o));
    assert_eq!(rows[0]["feasible"], "false");
    assert!(rows[0]["status"].contains("< 0"), "{}", rows[0]["status"]);
    // The status names each channel below 0 with its pressure in kPa to four decimals.
    for row in &rows {
        let want: Vec<String> = (1..=3)
            .map(|k| (k, num(row, &format!("p{k}_kpa"))))
            .filter(|(_, p)| *p < 0.0)
            .map(|(k, p)| format!("channel {k} needs {p:.4} kPa < 0"))
            .collect();
        assert_eq!(row["status"], want.join("; "), "{row:?}");
    }
    assert!(num(&rows[0], "p1_kpa") < 0.0);
    assert!(stderr(&o).trim_end().ends_with("0 of 1 poses failed"));
}

// --------------------------------------------------------------------------------- robots

#[test]
fn robot_list_show_and_round_trip() {
    let o = softarm(&["robot", "list"]);
    assert!(o.status.success());
    let names: Vec<String> = stdout(&o)
        .lines()
        .map(|l| l.split('\t').next().unwrap().to_string())
        .collect();
    assert_eq!(names, ["stiff-flop-2016", "stiff-flop-module"]);
    for name in names {
        let o = softarm(&["robot", "show", &name]);
        assert!(o.status.success(), "{}", stderr(&o));
        let text = stdout(&o);
        assert!(text.contains("section = chord"), "{text}");
        assert!(text.contains("mm²") && text.contains(" g"), "{text}");
        assert!(text.contains("# warning: module 1"), "{text}");
        let original = Robot::load(&name).unwrap();
        let back = Robot::from_toml_str(&text, "show output").unwrap();
        same_robot(&original, &back);
    }
}

/// Two descriptions equal up to the rounding of unit conversions (a few ulp).
fn same_robot(a: &Robot, b: &Robot) {
    let ta = toml::Value::try_from(a.to_spec()).unwrap();
    let tb = toml::Value::try_from(b.to_spec()).unwrap();
    same_value(&ta, &tb, "");
    assert_eq!(a.warnings(), b.warnings());
    for (ma, mb) in a.modules().iter().zip(b.modules()) {
        assert_eq!(ma.section().kind(), mb.section().kind());
        assert!(
            (ma.section().area_m2() - mb.section().area_m2()).abs()
                <= 1e-12 * ma.section().area_m2()
        );
    }
}

fn same_value(a: &toml::Value, b: &toml::Value, path: &str) {
    use toml::Value as V;
    match (a, b) {
        (V::Float(x), V::Float(y)) => assert!(
            (x - y).abs() <= 1e-12 * x.abs().max(1e-300),
            "{path}: {x} vs {y}"
        ),
        (V::Table(x), V::Table(y)) => {
            assert_eq!(
                x.keys().collect::<Vec<_>>(),
                y.keys().collect::<Vec<_>>(),
                "{path}"
            );
            for (k, v) in x {
                same_value(v, &y[k], &format!("{path}.{k}"));
            }
        }
        (V::Array(x), V::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{path}");
            for (i, (u, v)) in x.iter().zip(y).enumerate() {
                same_value(u, v, &format!("{path}[{i}]"));
            }
        }
        _ => assert_eq!(a, b, "{path}"),
    }
}

#[test]
fn robot_check_lists_every_problem() {
    let dir = temp_dir("check");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../robots/stiff-flop-2016.toml"
    ))
    .unwrap();
    let good = write(&dir, "good.toml", &text);
    let o = softarm(&["robot", "check", &good]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.starts_with("ok\n"), "{out}");
    assert!(out.contains("warning: module 1: chamber 1"), "{out}");

    let bad = text
        .replacen("length_mm = 20.0", "length_mm = -20.0", 1)
        .replacen("inner_radius_mm = 3.1", "inner_radius_mm = 3.9", 1)
        .replacen("youngs_modulus_kpa = 17.317", "youngs_modulus_kpa = 0.0", 1);
    let bad = write(&dir, "bad.toml", &bad);
    let o = softarm(&["robot", "check", &bad]);
    assert!(!o.status.success());
    let err = stderr(&o);
    for want in [
        "3 problems",
        "module 1: length_mm = -20",
        "module 2: youngs_modulus_kpa = 0",
        "module 2, chamber_triad: inner_radius_mm = 3.9 must be less than outer_radius_mm = 3.5",
    ] {
        assert!(err.contains(want), "{want:?} not in {err}");
    }
    // The same file given to a computing command: malformed input, exit 2.
    let o = softarm(&[
        "actuator",
        "--robot",
        &bad,
        "--module",
        "1",
        "--chamber",
        "1",
    ]);
    assert_fails(&o, 2, "3 problems");
}

#[test]
fn malformed_robot_toml_and_unknown_names() {
    let dir = temp_dir("toml");
    let file = write(
        &dir,
        "broken.toml",
        "name = \"x\"\n[[module]]\nlength_mm = = 3\n",
    );
    for args in [
        vec!["robot", "check", file.as_str()],
        vec!["robot", "show", file.as_str()],
        vec!["inverse", "--robot", file.as_str(), "--poses", "unused.csv"],
    ] {
        let o = softarm(&args);
        assert!(!o.status.success(), "{args:?}");
        let err = stderr(&o);
        assert!(err.contains("line 3"), "{args:?}: {err}");
        assert!(err.contains(&file), "{err}");
    }
    let o = softarm(&["robot", "show", "no-such-robot"]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(err.contains("unknown robot \"no-such-robot\""), "{err}");
    assert!(err.contains("stiff-flop-2016"), "{err}");
}
