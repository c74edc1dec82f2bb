//! Tests of `softarm serve` over HTTP: each test starts the binary on an ephemeral port and talks
//! to it with a minimal HTTP/1.1 client over `TcpStream`. Numbers must equal the library's bit for
//! bit (same code, same conversions; serde_json round-trips f64 exactly); bad requests get 400 with
//! `{"error": …}`, oversized bodies 413, and the server keeps answering afterwards.

mod common;

use common::{arm, floats, post, post_from_threads, request, softarm, temp_dir, write, Server};
use serde_json::{json, Value};
use softarm::loads::Loads;
use softarm::statics::{Arm, ForwardOptions};
use softarm::Robot;

/// `/api/forward` against `Arm::forward_statics` with the same inputs (gravity on and off, a tip
/// load): tips, (κ, φ, l), flags and eigenvalue equal bit for bit.
#[test]
fn forward_equals_the_library() {
    let server = Server::start(&[]);
    let pressures_kpa = [[12.0, 3.5, 0.0], [0.0, 40.0, 17.25]];
    let pressures_pa: Vec<[f64; 3]> = pressures_kpa.iter().map(|p| p.map(|v| v * 1e3)).collect();
    for (gravity, force, point_mm) in [
        (true, [0.0; 3], None),
        (false, [0.0; 3], None),
        (true, [0.05, -0.1, 0.02], None),
        // A force at an offset point of the tip frame (the optional load_points_mm).
        (true, [0.05, -0.1, 0.02], Some([1.0, 5.0, -2.0])),
    ] {
        let mut robot = Robot::load("stiff-flop-2016").unwrap();
        if !gravity {
            robot = robot.with_gravity_m_s2([0.0; 3]).unwrap();
        }
        let lib = Arm::from_description(robot).unwrap();
        let loads = match point_mm {
            None => Loads::at_tips(&[([0.0; 3], [0.0; 3]), (force, [0.0; 3])]),
            Some(p) => {
                let mut l = Loads::at_tips(&[([0.0; 3], [0.0; 3]), (force, [0.0; 3])]);
                l.forces[0].point_tip_m = p.map(|v: f64| v / 1e3);
                l
            }
        };
        let mut request = json!({"robot": "stiff-flop-2016", "pressures_kpa": pressures_kpa,
                                 "gravity": gravity, "tip_forces_n": [[0.0, 0.0, 0.0], force]});
        if let Some(p) = point_mm {
            request["load_points_mm"] = json!([[0.0, 0.0, 0.0], p]);
        }
        let want = lib
            .forward_statics(&pressures_pa, &loads, &ForwardOptions::default())
            .unwrap();
        assert!(want.converged);
        let (status, got) = post(&server.addr, "/api/forward", &request);
        assert_eq!(status, 200, "{got}");
        let tips: Vec<f64> = want
            .tracked_world_m
            .iter()
            .flatten()
            .map(|v| v * 1e3)
            .collect();
        assert_eq!(floats(&got["tips_mm"]), tips);
        let ends: Vec<f64> = want
            .tips_world_m
            .iter()
            .flatten()
            .map(|v| v * 1e3)
            .collect();
        assert_eq!(floats(&got["ends_mm"]), ends);
        for (n, a) in want.arcs.iter().enumerate() {
            let m = &got["modules"][n];
            assert_eq!(m["kappa_per_m"].as_f64().unwrap(), a.kappa_per_m);
            assert_eq!(m["phi_deg"].as_f64().unwrap(), a.phi_rad.to_degrees());
            assert_eq!(m["length_mm"].as_f64().unwrap(), a.length_m * 1e3);
            assert_eq!(floats(&m["q"]), want.q[n].to_vec());
        }
        assert_eq!(got["converged"], json!(true));
        assert_eq!(got["iterations"], json!(want.iterations));
        assert_eq!(got["min_eigenvalue"].as_f64().unwrap(), want.min_eigenvalue);
        assert_eq!(got["stable"], json!(want.stable()));
        // Gravity and the load change the answer (the flags are not ignored).
        if !gravity || force[0] != 0.0 {
            let (_, plain) = post(
                &server.addr,
                "/api/forward",
                &json!({"pressures_kpa": pressures_kpa}),
            );
            let d = floats(&plain["tips_mm"])[4] - floats(&got["tips_mm"])[4];
            assert!(d.abs() > 0.01, "tip y moved by {d} mm only");
        }
    }
}

/// The drawn shape follows the chain: each backbone starts at the previous module's end and ends
/// at its own (`ends_mm`), one axis per chamber, the requested number of rings, and a chamber axis
/// as long as the deformed chamber's fibre (the polyline of 200 chords: ≤ 1e-4 relative).
#[test]
fn shape_follows_the_chain() {
    let server = Server::start(&[]);
    let (status, got) = post(
        &server.addr,
        "/api/forward",
        &json!({"pressures_kpa": [[20.0, 0.0, 5.0], [0.0, 60.0, 0.0]], "samples": 200, "rings": 4}),
    );
    assert_eq!(status, 200, "{got}");
    let ends = floats(&got["ends_mm"]);
    let robot = Robot::load("stiff-flop-2016").unwrap();
    let mut base = [0.0; 3];
    for n in 0..2 {
        let s = &got["shape"][n];
        let pts = floats(&s["backbone_mm"]);
        assert_eq!(pts.len(), 3 * 201);
        for i in 0..3 {
            assert!((pts[i] - base[i]).abs() < 1e-9, "module {n} base");
            assert!(
                (pts[600 + i] - ends[3 * n + i]).abs() < 1e-9,
                "module {n} tip"
            );
        }
        assert_eq!(s["rings_mm"].as_array().unwrap().len(), 4);
        let axes = s["chamber_axes_mm"].as_array().unwrap();
        assert_eq!(axes.len(), robot.modules()[n].chambers().len());
        let q: Vec<f64> = floats(&got["modules"][n]["q"]);
        let c = robot.modules()[n].chambers()[0].centre_m();
        // The axis runs through the deformed chamber: Rivlin's fibre through the chamber centre,
        // of stretch λ_a = √(λ1² + 2λ1η), η = −(Θx X − Θz Z)/l (MODEL.md §3).
        let lambda1 = q[2] / robot.modules()[n].length_m();
        let eta = -(c[0] * q[0] - c[2] * q[1]) / q[2];
        let l_model =
            robot.modules()[n].length_m() * (lambda1 * lambda1 + 2.0 * lambda1 * eta).sqrt();
        let a = floats(&axes[0]);
        let l_drawn: f64 = a
            .chunks(3)
            .collect::<Vec<_>>()
            .windows(2)
            .map(|w| {
                ((w[1][0] - w[0][0]).powi(2)
                    + (w[1][1] - w[0][1]).powi(2)
                    + (w[1][2] - w[0][2]).powi(2))
                .sqrt()
            })
            .sum::<f64>()
            / 1e3;
        assert!(
            (l_drawn / l_model - 1.0).abs() < 1e-4,
            "chamber length {l_drawn} vs {l_model} m"
        );
        base = [ends[3 * n], ends[3 * n + 1], ends[3 * n + 2]];
    }
}

/// The section view's energy density integrates to the library's body energy W_S (midpoint rule
/// on a 300² grid over the section's bounding square: the cut boundary cells give ~1/300 relative
/// error, so ≤ 1%); the density is 0 at rest and the map is the identity there.
#[test]
fn section_energy_integrates_to_the_body_energy() {
    let server = Server::start(&[]);
    let lib = arm("stiff-flop-2016");
    let (_, fwd) = post(
        &server.addr,
        "/api/forward",
        &json!({"pressures_kpa": [[10.0, 0.0, 0.0], [0.0, 50.0, 20.0]]}),
    );
    for n in 0..2 {
        let m = &fwd["modules"][n];
        let (status, sec) = post(
            &server.addr,
            "/api/section",
            &json!({"module": n + 1, "kappa_per_m": m["kappa_per_m"], "phi_deg": m["phi_deg"],
                    "length_mm": m["length_mm"], "grid": 300}),
        );
        assert_eq!(status, 200, "{sec}");
        let q = floats(&m["q"]);
        let w_s = lib
            .module_energies(n, &softarm::math::Vec3::new(q[0], q[1], q[2]))
            .unwrap()
            .w_s_j;
        let integral = sec["body_energy_j"].as_f64().unwrap();
        assert!(
            w_s > 0.0 && (integral / w_s - 1.0).abs() < 0.01,
            "module {n}: {integral} vs {w_s} J"
        );
        assert_eq!(
            sec["grid"]["density_kpa"].as_array().unwrap().len(),
            300 * 300
        );
    }
    let (status, rest) = post(
        &server.addr,
        "/api/section",
        &json!({"module": 2, "kappa_per_m": 0.0, "phi_deg": 0.0, "length_mm": 28.2, "grid": 8}),
    );
    assert_eq!(status, 200, "{rest}");
    let range = floats(&rest["density_range_kpa"]);
    assert!(range.iter().all(|w| w.abs() < 1e-12), "{range:?}");
    let (a, b) = (
        floats(&rest["initial"]["outer"]),
        floats(&rest["deformed"]["outer"]),
    );
    assert!(a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-12));
    for (body, needle) in [
        (
            json!({"module": 3, "kappa_per_m": 0.0, "phi_deg": 0.0, "length_mm": 20.0}),
            "module must be",
        ),
        (
            json!({"module": 1, "kappa_per_m": 60.0, "phi_deg": 0.0, "length_mm": 20.0}),
            "folds",
        ),
        (
            json!({"module": 1, "kappa_per_m": -1.0, "phi_deg": 0.0, "length_mm": 20.0}),
            "kappa_per_m",
        ),
        (
            json!({"module": 1, "kappa_per_m": 1.0, "phi_deg": 0.0, "length_mm": 20.0, "grid": 0}),
            "grid",
        ),
    ] {
        let (status, err) = post(&server.addr, "/api/section", &body);
        assert_eq!(status, 400, "{body}: {err}");
        assert!(err["error"].as_str().unwrap().contains(needle), "{err}");
    }
}

/// `/api/inverse` against `Arm::inverse_statics`, and a round trip: the pressures of the forward
/// answer's tips are the pressures that were put in (≤ 1e-6 kPa).
#[test]
fn inverse_equals_the_library_and_inverts_forward() {
    let server = Server::start(&["--robot", "stiff-flop-module"]);
    let lib = arm("stiff-flop-module");
    let p_in = [[30.0, 10.0, 0.0]];
    let (_, fwd) = post(
        &server.addr,
        "/api/forward",
        &json!({"pressures_kpa": p_in}),
    );
    let tips = fwd["tips_mm"].clone();
    let (status, got) = post(&server.addr, "/api/inverse", &json!({"tips_mm": tips}));
    assert_eq!(status, 200, "{got}");
    let pts: Vec<[f64; 3]> = vec![{
        let t = floats(&tips);
        [t[0] / 1e3, t[1] / 1e3, t[2] / 1e3]
    }];
    let want = lib.inverse_statics(&pts, &Loads::none()).unwrap();
    let p: Vec<f64> = want.modules[0]
        .pressures_pa
        .iter()
        .map(|v| v / 1e3)
        .collect();
    assert_eq!(floats(&got["pressures_kpa"]), p);
    assert_eq!(got["feasible"], json!([want.modules[0].feasible()]));
    assert_eq!(floats(&got["modules"][0]["q"]), want.modules[0].q.to_vec());
    for (a, b) in p.iter().zip(p_in[0]) {
        assert!((a - b).abs() < 1e-6, "round trip {a} vs {b} kPa");
    }
    // An infeasible target: negative pressures are returned and flagged.
    let t = floats(&tips);
    let (status, far) = post(
        &server.addr,
        "/api/inverse",
        &json!({"tips_mm": [[t[0], t[1] - 3.0, t[2]]]}),
    );
    assert_eq!(status, 200, "{far}");
    assert_eq!(far["feasible"], json!([false]));
    assert!(floats(&far["pressures_kpa"]).iter().any(|p| *p < 0.0));
    // The status names each channel below 0 with its pressure in kPa to four decimals.
    let want: Vec<String> = floats(&far["pressures_kpa"])
        .iter()
        .enumerate()
        .filter(|(_, p)| **p < 0.0)
        .map(|(k, p)| format!("channel {} needs {p:.4} kPa < 0", k + 1))
        .collect();
    assert_eq!(far["modules"][0]["status"], json!(want.join("; ")));
}

/// A robot given as TOML text answers like the built-in it copies; a bad description is a 400
/// naming the problem.
#[test]
fn robot_as_toml_text() {
    let server = Server::start(&[]);
    let text = softarm::builtin_toml("stiff-flop-2016").unwrap();
    let body =
        |robot: &str| json!({"robot": robot, "pressures_kpa": [[5.0, 0.0, 0.0], [0.0, 9.0, 0.0]]});
    let (s1, by_name) = post(&server.addr, "/api/forward", &body("stiff-flop-2016"));
    let (s2, by_text) = post(&server.addr, "/api/forward", &body(text));
    assert_eq!((s1, s2), (200, 200));
    assert_eq!(by_name["tips_mm"], by_text["tips_mm"]);
    let (status, desc) = post(&server.addr, "/api/robot", &json!({"robot": text}));
    assert_eq!(status, 200, "{desc}");
    assert_eq!(desc["modules"][1]["length_mm"].as_f64().unwrap(), 28.2);
    assert_eq!(
        desc["modules"][0]["max_pressure_kpa"].as_f64().unwrap(),
        100.0
    );
    let bad = text.replacen("length_mm = 20.0", "length_mm = -20.0", 1);
    let (status, err) = post(&server.addr, "/api/forward", &body(&bad));
    assert_eq!(status, 400);
    assert!(
        err["error"].as_str().unwrap().contains("length_mm"),
        "{err}"
    );
}

/// Every kind of bad request: 400 with a JSON error message, and the server still answers.
#[test]
fn bad_requests_get_400_with_a_message() {
    let server = Server::start(&[]);
    let two = json!([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]);
    let cases: Vec<(&str, String, &str)> = vec![
        (
            "/api/forward",
            "{\"pressures_kpa\": [[1, 2, 3]".into(),
            "JSON",
        ),
        ("/api/forward", "not json".into(), "JSON"),
        ("/api/forward", "".into(), "JSON"),
        (
            "/api/forward",
            json!({"robot": "no-such-robot", "pressures_kpa": two}).to_string(),
            "unknown robot",
        ),
        (
            "/api/forward",
            json!({"pressures_kpa": [[1.0, 2.0], [0.0, 0.0, 0.0]]}).to_string(),
            "module 1 has 2 numbers, expected 3",
        ),
        (
            "/api/forward",
            json!({"pressures_kpa": [[1.0, 2.0, 3.0, 4.0], [0.0, 0.0, 0.0]]}).to_string(),
            "module 1 has 4 numbers",
        ),
        (
            "/api/forward",
            json!({"pressures_kpa": [[0.0, 0.0, 0.0]]}).to_string(),
            "2 modules",
        ),
        (
            "/api/forward",
            json!({"pressures_kpa": "high"}).to_string(),
            "JSON",
        ),
        (
            "/api/forward",
            "{\"pressures_kpa\": [[NaN, 0, 0], [0, 0, 0]]}".into(),
            "JSON",
        ),
        (
            "/api/forward",
            "{\"pressures_kpa\": [[1e999, 0, 0], [0, 0, 0]]}".into(),
            "JSON",
        ),
        (
            "/api/forward",
            json!({"pressures_kpa": two, "colour": "red"}).to_string(),
            "unknown field",
        ),
        (
            "/api/forward",
            json!({"pressures_kpa": two, "tip_forces_n": [[1.0, 0.0, 0.0]]}).to_string(),
            "tip_forces_n",
        ),
        (
            "/api/forward",
            json!({"pressures_kpa": two, "samples": 0}).to_string(),
            "samples",
        ),
        (
            "/api/forward",
            json!({"robot": "[[module]]\nlength_mm = 1", "pressures_kpa": two}).to_string(),
            "robot",
        ),
        (
            "/api/inverse",
            json!({"tips_mm": [[0.0, 20.0]]}).to_string(),
            "tips_mm: module 1 has 2 numbers",
        ),
        (
            "/api/inverse",
            json!({"tips_mm": [[0.0, 20.0, 0.0]]}).to_string(),
            "2 modules",
        ),
        (
            "/api/inverse",
            json!({"tips_mm": [[0.0, -20.0, 0.0], [0.0, 40.0, 0.0]]}).to_string(),
            "module 1",
        ),
        (
            "/api/inverse",
            // Module 2's tip on module 1's axis below module 1's tip: module 2 is named.
            json!({"tips_mm": [[0.0, 20.0, 0.0], [0.0, 10.0, 0.0]]}).to_string(),
            "module 2: θ = ",
        ),
        ("/api/robot", json!({"robot": 3}).to_string(), "JSON"),
        (
            "/api/robot",
            json!({"robot": "no-such-robot"}).to_string(),
            "unknown robot",
        ),
    ];
    for (path, body, needle) in &cases {
        let (status, text) = request(&server.addr, "POST", path, body.as_bytes());
        assert_eq!(status, 400, "{path} {body}: {text}");
        let v: Value = serde_json::from_str(&text).unwrap();
        let msg = v["error"]
            .as_str()
            .unwrap_or_else(|| panic!("no error in {text}"));
        assert!(
            msg.contains(needle),
            "{path} {body}: {msg:?} lacks {needle:?}"
        );
    }
    assert_eq!(request(&server.addr, "GET", "/api/forward", b"").0, 405);
    assert_eq!(request(&server.addr, "POST", "/api/nothing", b"{}").0, 404);
    assert_eq!(request(&server.addr, "GET", "/secret.txt", b"").0, 404);
    let (status, _) = post(&server.addr, "/api/forward", &json!({"pressures_kpa": two}));
    assert_eq!(status, 200, "still answering after the bad requests");
}

/// Bodies over 1 MiB get 413 (declared length and actual bytes); exactly 1 MiB is read.
#[test]
fn oversized_bodies_get_413() {
    let server = Server::start(&[]);
    let mut big = b"{\"pressures_kpa\": [[0,0,0],[0,0,0]], \"robot\": \"".to_vec();
    big.resize((1 << 20) + 1, b'x');
    let (status, text) = request(&server.addr, "POST", "/api/forward", &big);
    assert_eq!(status, 413, "{text}");
    assert!(text.contains("error"));
    // 1 MiB exactly (whitespace padding after valid JSON) is accepted.
    let mut ok = json!({"pressures_kpa": [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]})
        .to_string()
        .into_bytes();
    ok.resize(1 << 20, b' ');
    assert_eq!(request(&server.addr, "POST", "/api/forward", &ok).0, 200);
}

/// 200 forward requests from 8 threads at once, each with its own pressures: all answered, each
/// with the library's tip.
#[test]
fn concurrent_requests_are_all_answered() {
    let server = Server::start(&[]);
    let lib = arm("stiff-flop-2016");
    let results = post_from_threads(&server.addr, "/api/forward", 8, 200, |k| {
        let p = [
            [(k % 10) as f64, 0.0, 0.0],
            [0.0, (k / 10) as f64 * 3.0, 0.0],
        ];
        json!({"pressures_kpa": p, "samples": 2})
    });
    assert_eq!(results.len(), 200);
    for (k, status, v) in results {
        assert_eq!(status, 200, "request {k}: {v}");
        let p = [
            [(k % 10) as f64 * 1e3, 0.0, 0.0],
            [0.0, (k / 10) as f64 * 3e3, 0.0],
        ];
        let want = lib
            .forward_statics(&p, &Loads::none(), &ForwardOptions::default())
            .unwrap();
        let tip: Vec<f64> = want.tracked_world_m[1].iter().map(|v| v * 1e3).collect();
        assert_eq!(floats(&v["tips_mm"][1]), tip, "request {k}");
    }
}

/// The page and its assets are served from the binary; the robot list names the built-ins.
#[test]
fn page_and_robot_list() {
    let server = Server::start(&[]);
    let (status, html) = request(&server.addr, "GET", "/", b"");
    assert_eq!(status, 200);
    assert!(html.contains("<script src=\"/viewer.js\">"));
    let (status, js) = request(&server.addr, "GET", "/viewer.js", b"");
    assert_eq!(status, 200);
    assert!(js.contains("/api/forward"));
    // No script or stylesheet from anywhere but the server itself.
    for text in [&html, &js] {
        assert!(
            !text.contains("src=\"http")
                && !text.contains("href=\"http")
                && !text.contains("https://")
        );
    }
    let (status, text) = request(&server.addr, "GET", "/api/robots", b"");
    assert_eq!(status, 200);
    let v: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["default"], json!("stiff-flop-2016"));
    assert_eq!(v["robots"], json!(softarm::builtin_names()));
}

/// A robot file given with --robot is served under its path; a bad one stops start-up.
#[test]
fn robot_file_at_start_up() {
    let dir = temp_dir("robot");
    let file = write(
        &dir,
        "arm.toml",
        softarm::builtin_toml("stiff-flop-module").unwrap(),
    );
    let path = file.as_str();
    let server = Server::start(&["--robot", path]);
    let (status, text) = request(&server.addr, "GET", "/api/robots", b"");
    assert_eq!(status, 200);
    let v: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["default"], json!(path));
    let (status, fwd) = post(
        &server.addr,
        "/api/forward",
        &json!({"pressures_kpa": [[10.0, 0.0, 0.0]]}),
    );
    assert_eq!(status, 200, "{fwd}");
    std::fs::write(path, "not = [valid").unwrap();
    let out = softarm(&["serve", "--port", "0", "--robot", path]);
    assert_eq!(out.status.code(), Some(2), "{out:?}");
}

/// `/api/inverse_bounded` against `Arm::bounded_inverse_statics` (bit for bit: JSON numbers are
/// shortest round-trip): a reachable target gives the exact inverse, one outside the workspace
/// the nearest reachable point with pressures within the bounds and a non-zero residual.
#[test]
fn inverse_bounded_equals_the_library() {
    use softarm::statics::{BoundedOptions, BoundedTarget};
    let server = Server::start(&["--robot", "stiff-flop-2016"]);
    let lib = arm("stiff-flop-2016");
    for tips_mm in [
        [[2.0, 20.5, 1.0], [6.0, 47.0, 2.0]],
        [[0.0, 21.0, 0.0], [150.0, 10.0, 0.0]],
    ] {
        let (status, got) = post(
            &server.addr,
            "/api/inverse_bounded",
            &json!({ "tips_mm": tips_mm }),
        );
        assert_eq!(status, 200, "{got}");
        let targets: Vec<BoundedTarget> = tips_mm
            .iter()
            .enumerate()
            .map(|(n, p)| BoundedTarget::new(n, p.map(|v| v / 1e3)))
            .collect();
        let want = lib
            .bounded_inverse_statics(&targets, &Loads::none(), &BoundedOptions::default())
            .unwrap();
        for n in 0..2 {
            let p: Vec<f64> = want.pressures_pa[n].iter().map(|v| v / 1e3).collect();
            assert_eq!(floats(&got["pressures_kpa"][n]), p);
            let x: Vec<f64> = want.tracked_world_m[n].iter().map(|v| v * 1e3).collect();
            assert_eq!(floats(&got["achieved_mm"][n]), x);
            assert_eq!(
                got["residual_mm"][n].as_f64().unwrap(),
                want.residual_m[n].unwrap() * 1e3
            );
            assert_eq!(floats(&got["targets_mm"][n]), tips_mm[n].to_vec());
            assert!(p
                .iter()
                .all(|&v| (0.0..=lib.robot().modules()[n].max_pressure_pa() / 1e3).contains(&v)));
        }
        assert_eq!(got["converged"], json!(want.converged));
        assert_eq!(got["status"], json!(want.termination.to_string()));
        assert!(got["shape"].is_array(), "{got}");
    }
    let (_, far) = post(
        &server.addr,
        "/api/inverse_bounded",
        &json!({"tips_mm": [[0.0, 21.0, 0.0], [150.0, 10.0, 0.0]]}),
    );
    assert!(far["residual_mm"][1].as_f64().unwrap() > 10.0, "{far}");
    // Bad input is a 400 naming the problem.
    let (status, err) = post(
        &server.addr,
        "/api/inverse_bounded",
        &json!({"tips_mm": [[0.0, 21.0]]}),
    );
    assert_eq!(status, 400);
    assert!(err["error"].as_str().unwrap().contains("tips_mm"), "{err}");
}

/// `/api/workspace` against `Arm::workspace`, and its size limit.
#[test]
fn workspace_equals_the_library_and_is_bounded() {
    let server = Server::start(&["--robot", "stiff-flop-2016"]);
    let lib = arm("stiff-flop-2016");
    let (status, got) = post(&server.addr, "/api/workspace", &json!({"points": 50}));
    assert_eq!(status, 200, "{got}");
    let want = lib.workspace(50, &Loads::none()).unwrap();
    assert_eq!(got["samples"], json!(50));
    assert_eq!(got["converged"], json!(want.len()));
    for n in 0..2 {
        let pts = got["points_mm"][n].as_array().unwrap();
        assert_eq!(pts.len(), want.len());
        for (p, s) in pts.iter().zip(&want) {
            let x: Vec<f64> = s.tracked_world_m[n].iter().map(|v| v * 1e3).collect();
            assert_eq!(floats(p), x);
        }
    }
    for points in [0, 10_001, usize::MAX] {
        let (status, err) = post(&server.addr, "/api/workspace", &json!({ "points": points }));
        assert_eq!(status, 400, "{points}: {err}");
        assert!(
            err["error"]
                .as_str()
                .unwrap()
                .contains("points must be 1..=10000"),
            "{err}"
        );
    }
}
