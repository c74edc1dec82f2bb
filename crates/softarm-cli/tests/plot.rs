//! End-to-end tests of `softarm plot`: the SVG output parsed as XML (element counts, axis labels
//! with units, legend entries, finite coordinates), the PNG output decoded (size, not blank), the
//! drawn geometry against the library (the tip of the drawn arc at the forward-statics tip within
//! a pixel; the actuator curve at the library's pressure), and bad input.

mod common;

use std::process::Output;

use common::{actuator_args, arm, repo, softarm_in, stderr, temp_dir};
use softarm::chamber::ChamberGeometry;
use softarm::loads::Loads;
use softarm::statics::ForwardOptions;
use softarm::validation::validate;
use softarm::{ChamberModel, DataSet, Robot};

/// Runs `softarm args` in the repository's root (the arguments name example files relative to it).
fn softarm(args: &[&str]) -> Output {
    softarm_in(&repo(), args)
}

/// Runs `softarm plot …` writing `name` in a temp dir; asserts success; returns the file bytes.
fn plot(args: &[&str], name: &str) -> Vec<u8> {
    let dir = temp_dir("out");
    let out = dir.join(name);
    let mut all: Vec<&str> = vec!["plot"];
    all.extend(args);
    let out_s = out.to_str().unwrap().to_string();
    all.extend(["--out", &out_s]);
    let o = softarm(&all);
    assert!(o.status.success(), "{all:?}: {}", stderr(&o));
    std::fs::read(&out).unwrap()
}

/// An SVG element reduced to what the tests need.
#[derive(Debug, Clone)]
struct El {
    tag: String,
    attrs: Vec<(String, String)>,
    text: String,
}

impl El {
    fn attr(&self, name: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }
    fn num(&self, name: &str) -> f64 {
        self.attr(name).unwrap().parse().unwrap()
    }
    fn points(&self) -> Vec<(f64, f64)> {
        self.attr("points")
            .unwrap_or("")
            .split_whitespace()
            .map(|p| {
                let (x, y) = p.split_once(',').unwrap();
                (x.parse().unwrap(), y.parse().unwrap())
            })
            .collect()
    }
    fn width(&self) -> Option<&str> {
        self.attr("stroke-width")
    }
}

/// Parses an SVG (XML) into its elements in document order; checks the root size and that every
/// coordinate attribute is a finite number.
fn parse_svg(bytes: &[u8], width: u32) -> Vec<El> {
    let text = std::str::from_utf8(bytes).unwrap();
    let doc = roxmltree::Document::parse(text).expect("the SVG is well-formed XML");
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "svg");
    assert_eq!(root.attribute("width"), Some(width.to_string().as_str()));
    let mut out = Vec::new();
    for n in root.descendants().filter(|n| n.is_element()) {
        let el = El {
            tag: n.tag_name().name().to_string(),
            attrs: n
                .attributes()
                .map(|a| (a.name().to_string(), a.value().to_string()))
                .collect(),
            text: n.text().unwrap_or("").trim().to_string(),
        };
        for key in [
            "x", "y", "x1", "y1", "x2", "y2", "cx", "cy", "r", "width", "height",
        ] {
            if let Some(v) = el.attr(key) {
                let v: f64 = v
                    .parse()
                    .unwrap_or_else(|_| panic!("{key}={v:?} is not a number"));
                assert!(v.is_finite(), "{key}={v}");
            }
        }
        for (x, y) in el.points() {
            assert!(x.is_finite() && y.is_finite(), "{el:?}");
        }
        out.push(el);
    }
    out
}

fn texts(els: &[El]) -> Vec<&str> {
    els.iter()
        .filter(|e| e.tag == "text")
        .map(|e| e.text.as_str())
        .collect()
}

fn has_text(els: &[El], want: &str) {
    assert!(
        texts(els).contains(&want),
        "no text {want:?} in {:?}",
        texts(els)
    );
}

/// The elements of the panel whose caption is `caption` (up to the next element that is one of
/// `next`).
fn panel<'a>(els: &'a [El], caption: &str, next: &[&str]) -> &'a [El] {
    let start = els
        .iter()
        .position(|e| e.tag == "text" && e.text == caption)
        .unwrap_or_else(|| panic!("no panel {caption:?}"));
    let end = els[start + 1..]
        .iter()
        .position(|e| e.tag == "text" && next.contains(&e.text.as_str()))
        .map_or(els.len(), |k| start + 1 + k);
    &els[start..end]
}

/// Least-squares line `pixel = a + b·value` through the numeric tick labels of one axis
/// (x labels: anchor middle, at the tick's x; y labels: anchor end, at the tick's y).
fn axis_fit(els: &[El], horizontal: bool) -> (f64, f64) {
    let pts: Vec<(f64, f64)> = els
        .iter()
        .filter(|e| e.tag == "text" && e.attr("transform").is_none())
        .filter(|e| e.attr("text-anchor") == Some(if horizontal { "middle" } else { "end" }))
        .filter_map(|e| {
            let v: f64 = e.text.parse().ok()?;
            Some((v, e.num(if horizontal { "x" } else { "y" })))
        })
        .collect();
    assert!(pts.len() >= 3, "too few tick labels: {pts:?}");
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let b = sxy / sxx;
    // Labels sit on integer pixels: the residuals are rounding (≤ 0.5 px).
    for p in &pts {
        assert!((my + b * (p.0 - mx) - p.1).abs() <= 0.6, "{pts:?}");
    }
    (my - b * mx, b)
}

fn closed(e: &El) -> bool {
    let p = e.points();
    p.len() > 3 && p.first() == p.last()
}

const PRESSURES_2016: &str = "examples/stiff-flop-2016-pressures.csv";

/// The shape figure of two poses of the two-module arm: one backbone path per module, pose and
/// view (plus one legend sample per pose), three closed rings per module, pose and view, the axis
/// labels with units and the legend entries.
#[test]
fn shape_svg_has_the_expected_elements() {
    let svg = plot(
        &[
            "shape",
            "--robot",
            "stiff-flop-2016",
            "--pressures",
            PRESSURES_2016,
            "--pose",
            "3",
            "--pose",
            "5",
        ],
        "arm.svg",
    );
    let els = parse_svg(&svg, 1000);
    let poly: Vec<&El> = els.iter().filter(|e| e.tag == "polyline").collect();
    let (views, modules, poses, rings) = (4, 2, 2, 3);
    let backbones = poly.iter().filter(|e| e.width() == Some("3")).count();
    assert_eq!(backbones, views * modules * poses + poses);
    let ring_count = poly
        .iter()
        .filter(|e| e.width() == Some("1") && closed(e))
        .count();
    assert_eq!(ring_count, views * modules * poses * rings);
    // Chamber axes (3 per module, 2 px) in every view, plus the legend sample; then gravity
    // arrows (3 strokes in 3 views) and the isometric triad (3).
    let two = poly.iter().filter(|e| e.width() == Some("2")).count();
    assert_eq!(two, views * modules * poses * 3 + 1 + 9 + 3);
    for t in [
        "Equilibrium shape: robot stiff-flop-2016, 2 poses",
        "front view (from +z)",
        "side view (from −x)",
        "top view (from +y)",
        "isometric view",
        "x [mm]",
        "y [mm]",
        "z [mm]",
        "z [mm] (down the page)",
        "pose 3: backbone",
        "pose 5: backbone",
        "chamber axes",
        "cross-sections (deformed)",
        "tip bodies (centre of mass)",
        "g ⊗",
    ] {
        has_text(&els, t);
    }
    assert!(
        texts(&els)
            .iter()
            .any(|t| t.ends_with(" mm") && t.len() < 8),
        "scale bar"
    );
}

/// The drawn tip of the arc (the last point of module 2's backbone in the front and side views)
/// lies at the tip that forward statics returns, within a pixel of the axes' scale; the two axes
/// of a view have one scale.
#[test]
fn drawn_tip_is_the_forward_statics_tip() {
    let svg = plot(
        &[
            "shape",
            "--robot",
            "stiff-flop-2016",
            "--pressures",
            PRESSURES_2016,
            "--pose",
            "6",
        ],
        "arm.svg",
    );
    let els = parse_svg(&svg, 1000);
    // Pose 6 of the sample file: module 1 at (8, 0.5, 0.5) kPa, module 2 at (0.5, 8, 0.5) kPa.
    let text = std::fs::read_to_string(repo().join(PRESSURES_2016)).unwrap();
    let p: Vec<[f64; 3]> = text
        .lines()
        .filter(|l| l.starts_with("6,"))
        .map(|l| {
            let c: Vec<f64> = l.split(',').skip(2).map(|v| v.parse().unwrap()).collect();
            [c[0] * 1e3, c[1] * 1e3, c[2] * 1e3]
        })
        .collect();
    assert_eq!(p.len(), 2);
    let arm = arm("stiff-flop-2016");
    let sol = arm
        .forward_statics(&p, &Loads::none(), &ForwardOptions::default())
        .unwrap();
    assert!(sol.converged);
    let tip_mm = sol.tips_world_m[1].map(|v| v * 1e3);
    // The pose bends the arm visibly in both views.
    assert!(tip_mm[0].abs() > 5.0 || tip_mm[2].abs() > 5.0, "{tip_mm:?}");
    let captions = [
        "front view (from +z)",
        "side view (from −x)",
        "top view (from +y)",
        "isometric view",
    ];
    for (caption, (ui, vi)) in [(captions[0], (0, 1)), (captions[1], (2, 1))] {
        let els = panel(&els, caption, &captions);
        let (ax, bx) = axis_fit(els, true);
        let (ay, by) = axis_fit(els, false);
        assert!(
            (bx + by).abs() < 0.01 * bx.abs(),
            "{caption}: scales {bx} vs {by}"
        );
        let backbones: Vec<&El> = els
            .iter()
            .filter(|e| e.tag == "polyline" && e.width() == Some("3"))
            .collect();
        assert_eq!(backbones.len(), 2, "{caption}");
        let (px, py) = *backbones[1].points().last().unwrap();
        let (wx, wy) = (ax + bx * tip_mm[ui], ay + by * tip_mm[vi]);
        let err = (px - wx).hypot(py - wy);
        assert!(
            err <= 1.0,
            "{caption}: drawn tip ({px}, {py}) vs ({wx}, {wy}): {err} px"
        );
        // And module 2 starts where module 1 ends.
        assert_eq!(
            backbones[1].points()[0],
            *backbones[0].points().last().unwrap()
        );
    }
}

/// Poses from a `--poses` file (inverse statics) draw the given tracked points as crosses.
#[test]
fn shape_from_poses_marks_the_tracked_points() {
    let svg = plot(
        &[
            "shape",
            "--robot",
            "stiff-flop-module",
            "--poses",
            "examples/stiff-flop-module-poses.csv",
        ],
        "arm.svg",
    );
    let els = parse_svg(&svg, 1000);
    has_text(&els, "tracked points (given)");
    has_text(&els, "Equilibrium shape: robot stiff-flop-module, 10 poses");
    let backbones = els
        .iter()
        .filter(|e| e.tag == "polyline" && e.width() == Some("3"))
        .count();
    assert_eq!(backbones, 4 * 10 + 10);
}

/// The section figure: the polar colour-map cells, the colour bar, the outlines (initial and
/// deformed: 1 body + 1 passage + 6 × 2 chamber circles each), labels and legend.
#[test]
fn section_svg_has_the_expected_elements() {
    let svg = plot(
        &[
            "section",
            "--robot",
            "stiff-flop-module",
            "--module",
            "1",
            "--pressures",
            "examples/stiff-flop-module-pressures.csv",
            "--pose",
            "3",
        ],
        "section.svg",
    );
    let els = parse_svg(&svg, 1000);
    for t in [
        "Cross-section of module 1 (Rivlin's flexure map): robot stiff-flop-module, pose 3",
        "initial section",
        "deformed section, colour: (E/6)(I1 − 3)",
        "X [mm]",
        "Z [mm]",
        "(E/6)(I1 − 3) [kJ/m³]",
        "body and passage outlines",
        "initial outline (dashed)",
        "to the centre of curvature",
    ] {
        has_text(&els, t);
    }
    let polygons = els.iter().filter(|e| e.tag == "polygon").count();
    // 20 × 96 polar cells of which those touching Ω are drawn (most: the holes take ~1/3), plus
    // the filled discs.
    assert!((900..=1920 + 40).contains(&polygons), "{polygons}");
    let outlines = els
        .iter()
        .filter(|e| e.tag == "polyline" && closed(e) && e.width() == Some("1"))
        .count();
    assert_eq!(outlines, 2 * 12, "chamber circles, both panels");
    let bar = els.iter().filter(|e| e.tag == "rect").count();
    assert!(bar >= 64, "colour bar steps: {bar}");
}

/// The actuator figure: two curves with their legend, labelled axes, and the braided curve ends
/// at the library's free-chamber pressure at λ1 = 1.6 (within a pixel).
#[test]
fn actuator_svg_curves_match_the_library() {
    let svg = plot(
        &actuator_args("stiff-flop-module", "1.0:1.6:0.01"),
        "act.svg",
    );
    let els = parse_svg(&svg, 1000);
    for t in [
        "braided chamber",
        "simplified chamber (λ2 = 1)",
        "axial stretch λ1 [–]",
        "pressure p [kPa]",
    ] {
        has_text(&els, t);
    }
    let curves: Vec<&El> = els
        .iter()
        .filter(|e| e.tag == "polyline" && e.points().len() == 61)
        .collect();
    assert_eq!(curves.len(), 2);
    let (ax, bx) = axis_fit(&els, true);
    let (ay, by) = axis_fit(&els, false);
    let robot = Robot::load("stiff-flop-module").unwrap();
    let m = &robot.modules()[0];
    let g = ChamberGeometry::new(
        &m.chambers()[0],
        m.length_m(),
        m.youngs_modulus_pa(),
        ChamberModel::Braided,
    );
    let p = g.free_pressure(1.6).unwrap() / 1e3;
    let (px, py) = *curves[0].points().last().unwrap();
    let err = (px - (ax + bx * 1.6)).hypot(py - (ay + by * p));
    assert!(err <= 1.0, "{err} px");
}

/// The validation figure on the real data: 9 trials × 3 channels of measured bars, the mean
/// errors of `softarm validate` in the legend, and the data's acknowledgement.
#[test]
fn validation_svg_shows_bars_means_and_acknowledgement() {
    let data = "examples/stiff-flop-noload-dataset.csv";
    let svg = plot(
        &["validation", "--robot", "stiff-flop-module", "--data", data],
        "val.svg",
    );
    let els = parse_svg(&svg, 1000);
    let arm = arm("stiff-flop-module");
    let report = validate(&arm, &DataSet::load(repo().join(data)).unwrap()).unwrap();
    for t in [
        "p1 measured",
        "p1 model",
        "p3 model",
        "test trials (shaded)",
        "gauge pressure [kPa]",
        "tip error [mm]",
        "trial (split)",
        "1 train",
        "2 test",
        "This product includes software developed by the S.M.Hadi Sadati.",
    ] {
        has_text(&els, t);
    }
    has_text(
        &els,
        &format!(
            "mean |Δp| [kPa]: train {:.2}",
            report.train[0].pressure_mae_kpa
        ),
    );
    has_text(
        &els,
        &format!(
            "test {:.2}, all {:.2}",
            report.test[0].tip_mae_mm, report.all[0].tip_mae_mm
        ),
    );
    // Measured bars: filled rects in the three channel colours, 9 trials each (+1 legend).
    for fill in ["#0072B2", "#D55E00", "#009E73"] {
        let n = els
            .iter()
            .filter(|e| e.tag == "rect" && e.attr("fill") == Some(fill))
            .count();
        assert_eq!(n, 9 + 1, "{fill}");
    }
}

/// The loaded log: each trial's conditions (pressurised channels, force magnitude) over its tip
/// bars, from the data set, and the acknowledgement.
#[test]
fn validation_svg_names_each_trials_channels_and_load() {
    let data = "examples/stiff-flop-load1-dataset.csv";
    let svg = plot(
        &[
            "validation",
            "--robot",
            "examples/stiff-flop-module-fitted.toml",
            "--data",
            data,
        ],
        "load1.svg",
    );
    let els = parse_svg(&svg, 1000);
    let d = DataSet::load(repo().join(data)).unwrap();
    for t in &d.rows {
        let ch = t.pressurised_channels(0, 5e3);
        has_text(&els, &format!("{ch}ch {:.2} N", t.force_magnitude_n(0)));
    }
    // Trial 4: two channels, 0.80 N; trial 11: none.
    has_text(&els, "2ch 0.80 N");
    has_text(&els, "0ch 0.01 N");
    has_text(
        &els,
        "This product includes software developed by the S.M.Hadi Sadati.",
    );
}

/// PNG output decodes at the requested width, with the figure's height, and is not blank.
#[test]
fn png_outputs_decode_and_are_not_blank() {
    for (args, width, height) in [
        (
            vec![
                "shape",
                "--robot",
                "stiff-flop-module",
                "--pressures",
                "examples/stiff-flop-module-pressures.csv",
            ],
            640u32,
            499u32,
        ),
        (
            vec![
                "section",
                "--robot",
                "stiff-flop-2016",
                "--module",
                "2",
                "--pressures",
                PRESSURES_2016,
            ],
            800,
            448,
        ),
        (
            vec![
                "actuator",
                "--robot",
                "stiff-flop-2016",
                "--module",
                "1",
                "--chamber",
                "2",
            ],
            500,
            310,
        ),
    ] {
        let mut a = args.clone();
        let w = width.to_string();
        a.extend(["--width-px", &w]);
        let bytes = plot(&a, "fig.png");
        let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (width, height), "{args:?}");
        let px = &buf[..info.buffer_size()];
        let n = px.len() as f64;
        let mean = px.iter().map(|&v| v as f64).sum::<f64>() / n;
        let var = px.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n;
        // A white page has variance 0; a drawn figure's pixels spread widely (measured ≳ 1500).
        assert!(var > 300.0, "{args:?}: pixel variance {var}");
        assert!(mean < 254.0, "{args:?}: mean {mean}");
    }
}

/// Bad input: a pose id that does not exist, an unwritable path, an unknown extension, a bad
/// width, a module that does not exist, both pose files — a clear message and a non-zero exit;
/// no file is left behind.
#[test]
fn bad_input_is_a_clear_error() {
    let dir = temp_dir("bad");
    let svg = dir.join("a.svg");
    let svg = svg.to_str().unwrap();
    let jpg = dir.join("a.jpg");
    let jpg_s = jpg.to_str().unwrap();
    let shape = |extra: &[&str]| {
        let mut a = vec![
            "plot",
            "shape",
            "--robot",
            "stiff-flop-2016",
            "--pressures",
            PRESSURES_2016,
        ];
        a.extend(extra);
        softarm(&a)
    };
    for (o, code, want) in [
        (
            shape(&["--pose", "99", "--out", svg]),
            2,
            "--pose 99: no pose \"99\"",
        ),
        (
            shape(&["--out", jpg_s]),
            2,
            "unknown extension .jpg (use .svg or .png)",
        ),
        (
            shape(&["--out", "/nonexistent-softarm-dir/a.svg"]),
            1,
            "cannot write /nonexistent-softarm-dir/a.svg",
        ),
        (
            shape(&["--out", svg, "--width-px", "10"]),
            2,
            "--width-px 10: must be between",
        ),
        (
            softarm(&[
                "plot",
                "section",
                "--robot",
                "stiff-flop-2016",
                "--module",
                "3",
                "--pressures",
                PRESSURES_2016,
                "--out",
                svg,
            ]),
            2,
            "--module 3: robot stiff-flop-2016 has 2 module(s)",
        ),
        (
            shape(&[
                "--poses",
                "examples/stiff-flop-2016-poses.csv",
                "--out",
                svg,
            ]),
            2,
            "cannot be used with",
        ),
        (
            softarm(&[
                "plot",
                "validation",
                "--robot",
                "stiff-flop-2016",
                "--data",
                "examples/stiff-flop-noload-dataset.csv",
                "--out",
                svg,
            ]),
            2,
            "module",
        ),
    ] {
        assert_eq!(o.status.code(), Some(code), "{want}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{want:?} not in {}", stderr(&o));
    }
    assert!(!dir.join("a.svg").exists() && !jpg.exists());
}
