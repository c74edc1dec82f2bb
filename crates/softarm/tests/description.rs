//! The robot description layer: built-in robots, SI conversion, round trips and validation errors.

use std::f64::consts::PI;

use softarm::description::{builtin_names, builtin_toml, RobotSpec};
use softarm::{DescriptionError, Robot, SectionKind, SectionMode};

/// Relative comparison with an absolute floor (for values that are zero).
fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(1e-300) || (a - b).abs() <= 1e-300
}

#[track_caller]
fn assert_close(a: f64, b: f64, rel: f64) {
    assert!(close(a, b, rel), "{a} vs {b} (rel {rel})");
}

/// The problems of an `Invalid` error; panics (test failure) on anything else.
#[track_caller]
fn problems(text: &str) -> Vec<String> {
    match Robot::from_toml_str(text, "test.toml") {
        Err(DescriptionError::Invalid { origin, problems }) => {
            assert_eq!(origin, "test.toml");
            assert!(!problems.is_empty());
            problems
        }
        Err(e) => panic!("expected Invalid, got {e}"),
        Ok(r) => panic!("expected Invalid, got a robot {:?}", r.name()),
    }
}

#[track_caller]
fn parse_error(text: &str) -> String {
    match Robot::from_toml_str(text, "test.toml") {
        Err(e @ DescriptionError::Parse { .. }) => e.to_string(),
        Err(e) => panic!("expected Parse, got {e}"),
        Ok(r) => panic!("expected Parse, got a robot {:?}", r.name()),
    }
}

#[track_caller]
fn assert_any(problems: &[String], needles: &[&str]) {
    assert!(
        problems
            .iter()
            .any(|p| needles.iter().all(|n| p.contains(n))),
        "no problem contains all of {needles:?}: {problems:#?}"
    );
}

/// A valid one-module description with a chamber triad that fits in the body (closed section).
const GOOD: &str = r#"
name = "good"

[[module]]
length_mm = 30.0
outer_radius_mm = 14.0
passage_radius_mm = 2.0
youngs_modulus_kpa = 150.0
mass_g = 25.0

[module.chamber_triad]
axis_radius_mm = 8.0
inner_radius_mm = 2.0
outer_radius_mm = 3.0
braid_angle_deg = 85.0
"#;

/// `GOOD` with one line replaced (the first line that starts with `key =` inside the text).
fn good_with(key: &str, line: &str) -> String {
    let mut done = false;
    GOOD.lines()
        .map(|l| {
            if !done && l.starts_with(&format!("{key} =")) {
                done = true;
                line.to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

// ------------------------------------------------------------------------------------ built-ins

#[test]
fn every_builtin_loads_and_has_its_toml() {
    assert_eq!(builtin_names(), ["stiff-flop-2016", "stiff-flop-module"]);
    for name in builtin_names() {
        let robot = Robot::load(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(robot.name(), *name);
        assert!(builtin_toml(name).is_some());
    }
    assert!(builtin_toml("no-such-robot").is_none());
}

#[test]
fn good_description_is_valid_and_closed() {
    let r = Robot::from_toml_str(GOOD, "good").unwrap();
    assert!(r.warnings().is_empty(), "{:?}", r.warnings());
    assert_eq!(r.modules()[0].section().kind(), SectionKind::Closed);
    // Defaults.
    assert_eq!(r.gravity_m_s2(), [0.0, -9.81, 0.0]);
    assert_eq!(r.options().section, SectionMode::Auto);
    assert_eq!(r.modules()[0].max_pressure_pa(), 100e3);
    assert_eq!(r.modules()[0].twist_rad(), 0.0);
    assert_eq!(r.modules()[0].tracked_point_m(), [0.0; 3]);
    assert!(r.modules()[0].tip_bodies().is_empty());
    assert_close(r.modules()[0].mass_kg(), 0.025, 1e-15);
}

#[test]
fn stiff_flop_2016_is_table_1_in_si() {
    let r = Robot::load("stiff-flop-2016").unwrap();
    assert_eq!(r.gravity_m_s2(), [0.0, -9.81, 0.0]);
    assert_eq!(r.options().section, SectionMode::Auto);
    assert_eq!(r.modules().len(), 2);

    let m1 = &r.modules()[0];
    assert_close(m1.length_m(), 0.020, 1e-15);
    assert_close(m1.outer_radius_m(), 0.0141, 1e-15);
    assert_close(m1.passage_radius_m(), 0.0025, 1e-15);
    assert_close(m1.youngs_modulus_pa(), 17_324.0, 1e-15);
    assert!((m1.mass_kg() - 0.039).abs() < 1e-12, "{}", m1.mass_kg());
    assert_close(m1.twist_rad(), -31.2 * PI / 180.0, 1e-15);
    assert_close(m1.max_pressure_pa(), 100e3, 1e-15);
    assert_eq!(m1.chambers().len(), 3);
    let angles_deg = [0.0, 120.0, -120.0];
    for (j, c) in m1.chambers().iter().enumerate() {
        assert_eq!(c.channel(), j);
        assert_close(c.angle_rad(), angles_deg[j] * PI / 180.0, 1e-15);
        assert_close(c.axis_radius_m(), 0.0122, 1e-15);
        assert_close(c.inner_radius_m(), 0.006, 1e-15);
        assert_close(c.outer_radius_m(), 0.0092, 1e-15);
        assert_close(c.braid_angle_rad(), 89.9 * PI / 180.0, 1e-15);
    }
    assert_close(m1.chambers()[1].angle_rad(), 2.0 * PI / 3.0, 1e-15);
    assert_eq!(m1.tip_bodies().len(), 1);
    assert!((m1.tip_bodies()[0].mass_kg() - 0.014).abs() < 1e-12);
    assert_eq!(m1.tip_bodies()[0].offset_m(), [0.0; 3]);

    let m2 = &r.modules()[1];
    assert_close(m2.length_m(), 0.0282, 1e-15);
    assert_close(m2.outer_radius_m(), 0.0148, 1e-15);
    assert_close(m2.passage_radius_m(), 0.0073, 1e-15);
    assert_close(m2.youngs_modulus_pa(), 17_317.0, 1e-15);
    assert!((m2.mass_kg() - 0.020).abs() < 1e-12);
    assert_close(m2.twist_rad(), 2.4 * PI / 180.0, 1e-15);
    assert!(m2.tip_bodies().is_empty());
    for c in m2.chambers() {
        // Erratum E11: inner 3.1 < outer 3.5 mm.
        assert_close(c.inner_radius_m(), 0.0031, 1e-15);
        assert_close(c.outer_radius_m(), 0.0035, 1e-15);
        assert_close(c.axis_radius_m(), 0.0131, 1e-15);
        assert_close(c.braid_angle_rad(), 80.7 * PI / 180.0, 1e-15);
    }

    // E13: the holes protrude on both modules, auto resolves to the chord section.
    for m in r.modules() {
        assert_eq!(m.section().kind(), SectionKind::Chord);
    }
    assert_eq!(r.warnings().len(), 6, "{:#?}", r.warnings());
    assert_eq!(
        r.warnings()
            .iter()
            .filter(|w| w.starts_with("module 1: "))
            .count(),
        3
    );
    assert_eq!(
        r.warnings()
            .iter()
            .filter(|w| w.starts_with("module 2: "))
            .count(),
        3
    );
    assert!(r.warnings().iter().all(|w| w.contains("protrudes")));
}

#[test]
fn stiff_flop_module_is_the_measured_module() {
    let r = Robot::load("stiff-flop-module").unwrap();
    assert_eq!(r.gravity_m_s2(), [0.0, 9.81, 0.0]);
    assert_eq!(r.modules().len(), 1);
    let m = &r.modules()[0];
    assert_close(m.length_m(), 0.044, 1e-15);
    assert_close(m.outer_radius_m(), 0.0125, 1e-15);
    assert_close(m.passage_radius_m(), 0.0045, 1e-15);
    assert_close(m.youngs_modulus_pa(), 120e3, 1e-15);
    assert_eq!(m.twist_rad(), 0.0);

    // Six chambers, two per channel.
    assert_eq!(m.chambers().len(), 6);
    for k in 0..3 {
        assert_eq!(m.chambers().iter().filter(|c| c.channel() == k).count(), 2);
    }
    let gamma_deg = 90.0
        - (1.0 - 0.2f64.powi(2) / (2.0 * 3.0f64.powi(2)))
            .acos()
            .to_degrees();
    assert!((gamma_deg - 86.18).abs() < 0.005, "{gamma_deg}");
    let phi_o = (1.0 - 3.0f64.powi(2) / (2.0 * 8.5f64.powi(2))).acos();
    let directions_deg = [90.0, -30.0, 210.0];
    for c in m.chambers() {
        assert_close(c.braid_angle_rad(), gamma_deg.to_radians(), 1e-14);
        assert_close(c.inner_radius_m(), 0.0025, 1e-15);
        assert_close(c.outer_radius_m(), 0.0030, 1e-15);
        assert_close(c.axis_radius_m(), 0.0085, 1e-15);
    }
    for k in 0..3 {
        let pair: Vec<f64> = m
            .chambers()
            .iter()
            .filter(|c| c.channel() == k)
            .map(|c| c.angle_rad())
            .collect();
        assert_close(
            0.5 * (pair[0] + pair[1]),
            directions_deg[k] * PI / 180.0,
            1e-14,
        );
        assert_close(pair[1] - pair[0], 2.0 * phi_o, 1e-13);
    }
    // Channel 1 (p0): pair at polar angle 90° in the tracker x–y plane, i.e. model (x, z) = (0, −r_C cos φo).
    let c = m
        .chambers()
        .iter()
        .filter(|c| c.channel() == 0)
        .map(|c| c.centre_m())
        .fold([0.0; 3], |a, b| {
            [a[0] + 0.5 * b[0], a[1] + 0.5 * b[1], a[2] + 0.5 * b[2]]
        });
    assert!(c[0].abs() < 1e-15 && c[2] < -0.0079, "{c:?}");

    // Mass from density: ρ l_i A_solid, A_solid = π(r_So² − r_Si²) − 6 π r_ii².
    let a_solid = PI * (0.0125f64.powi(2) - 0.0045f64.powi(2)) - 6.0 * PI * 0.0025f64.powi(2);
    assert_close(m.mass_kg(), 1820.0 * 0.044 * a_solid, 1e-14);
    assert!(
        (m.mass_kg() - 0.024_780_505_860).abs() < 1e-12,
        "{}",
        m.mass_kg()
    );

    // Force sensor and mount; tracked point at the far end of the sensor.
    assert_eq!(m.tip_bodies().len(), 1);
    assert_close(m.tip_bodies()[0].mass_kg(), 0.01347, 1e-15);
    assert_eq!(m.tip_bodies()[0].offset_m()[0], 0.0);
    assert_close(m.tip_bodies()[0].offset_m()[1], 0.00725, 1e-15);
    assert_eq!(m.tracked_point_m()[0], 0.0);
    assert_close(m.tracked_point_m()[1], 0.0145, 1e-15);
    assert_eq!(m.tracked_point_m()[2], 0.0);

    // The two discs of a pair sit 2 r_C sin φo = 5.906 mm apart < 2 r_oi = 6 mm: they overlap, so
    // auto resolves to the chord section, with one warning per pair.
    let d = 2.0 * 0.0085 * phi_o.sin();
    assert!(d < 0.006 && (d - 0.005_905_835).abs() < 1e-9, "{d}");
    assert_eq!(m.section().kind(), SectionKind::Chord);
    assert_eq!(r.warnings().len(), 3, "{:#?}", r.warnings());
    assert!(r
        .warnings()
        .iter()
        .all(|w| w.starts_with("module 1: ") && w.contains("overlap")));

    // The data's licence acknowledgement travels with the description.
    let text = builtin_toml("stiff-flop-module").unwrap();
    assert!(text.contains("This product includes software developed by the S.M.Hadi Sadati."));
}

// ----------------------------------------------------------------------------------- round trips

fn assert_same_robot(a: &Robot, b: &Robot, rel: f64) {
    assert_eq!(a.name(), b.name());
    assert_eq!(a.gravity_m_s2(), b.gravity_m_s2());
    assert_eq!(a.options(), b.options());
    assert_eq!(a.warnings(), b.warnings());
    assert_eq!(a.modules().len(), b.modules().len());
    for (m, n) in a.modules().iter().zip(b.modules()) {
        assert_close(m.length_m(), n.length_m(), rel);
        assert_close(m.outer_radius_m(), n.outer_radius_m(), rel);
        assert_close(m.passage_radius_m(), n.passage_radius_m(), rel);
        assert_close(m.youngs_modulus_pa(), n.youngs_modulus_pa(), rel);
        assert_close(m.mass_kg(), n.mass_kg(), rel);
        assert_close(m.twist_rad(), n.twist_rad(), rel);
        assert_close(m.max_pressure_pa(), n.max_pressure_pa(), rel);
        for i in 0..3 {
            assert_close(m.tracked_point_m()[i], n.tracked_point_m()[i], rel);
            assert_close(m.load_point_m()[i], n.load_point_m()[i], rel);
        }
        assert_eq!(m.chambers().len(), n.chambers().len());
        for (c, d) in m.chambers().iter().zip(n.chambers()) {
            assert_eq!(c.channel(), d.channel());
            assert_close(c.angle_rad(), d.angle_rad(), rel);
            assert_close(c.axis_radius_m(), d.axis_radius_m(), rel);
            assert_close(c.inner_radius_m(), d.inner_radius_m(), rel);
            assert_close(c.outer_radius_m(), d.outer_radius_m(), rel);
            assert_close(c.braid_angle_rad(), d.braid_angle_rad(), rel);
        }
        assert_eq!(m.tip_bodies().len(), n.tip_bodies().len());
        for (t, u) in m.tip_bodies().iter().zip(n.tip_bodies()) {
            assert_close(t.mass_kg(), u.mass_kg(), rel);
            for i in 0..3 {
                assert_close(t.offset_m()[i], u.offset_m()[i], rel);
            }
        }
        assert_eq!(m.section().kind(), n.section().kind());
        assert_close(m.section().area_m2(), n.section().area_m2(), 1e3 * rel);
    }
}

/// `load_point_mm`: a point (mm, tip frame), "tip" or absent (the tip); anything else
/// is refused naming the module and the field.
#[test]
fn load_point_is_a_point_or_the_tip() {
    let with = |extra: &str| {
        GOOD.replace(
            "mass_g = 25.0",
            &format!("mass_g = 25.0\ntracked_point_mm = [0.0, 14.5, 1.0]\n{extra}"),
        )
    };
    let lp = |extra: &str| {
        Robot::from_toml_str(&with(extra), "test.toml")
            .unwrap()
            .modules()[0]
            .load_point_m()
    };
    assert_eq!(lp(""), [0.0; 3]);
    assert_eq!(lp("load_point_mm = \"tip\""), [0.0; 3]);
    // Not tied to the tracked point: a load point is where the force acts.
    let bad = problems(&with("load_point_mm = \"tracked\""));
    assert_any(
        &bad,
        &["module 1", "load_point_mm = \"tracked\"", "\"tip\""],
    );
    let p = lp("load_point_mm = [1.0, 2.0, -3.0]");
    for (a, b) in p.iter().zip([0.001, 0.002, -0.003]) {
        assert_close(*a, b, 1e-15);
    }
    assert_eq!(
        Robot::load("stiff-flop-module").unwrap().modules()[0].load_point_m(),
        [0.0, 0.0145, 0.0]
    );
    let bad = problems(&with("load_point_mm = \"sensor\""));
    assert_any(
        &bad,
        &["module 1", "load_point_mm = \"sensor\"", "[x, y, z]"],
    );
    let nan = problems(&with("load_point_mm = [0.0, nan, 0.0]"));
    assert_any(&nan, &["module 1", "load_point_mm", "finite"]);
}

#[test]
fn to_spec_round_trips_through_from_spec_and_toml_text() {
    for name in builtin_names() {
        let r = Robot::load(name).unwrap();
        let spec = r.to_spec();
        assert!(spec
            .modules
            .iter()
            .all(|m| m.chamber_triad.is_none() && m.mass_g.is_some()));
        let back = Robot::from_spec(&spec, name).unwrap();
        assert_same_robot(&r, &back, 1e-15);

        let text = toml::to_string(&spec).unwrap();
        let again = Robot::from_toml_str(&text, name).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_same_robot(&r, &again, 1e-15);
        let spec_again: RobotSpec = toml::from_str(&text).unwrap();
        assert_eq!(spec, spec_again, "TOML serialisation of a spec is exact");
    }
}

#[test]
fn try_from_spec_equals_from_spec() {
    let spec: RobotSpec = toml::from_str(GOOD).unwrap();
    let a = Robot::try_from(&spec).unwrap();
    let b = Robot::from_spec(&spec, "x").unwrap();
    assert_same_robot(&a, &b, 0.0);
}

#[test]
fn chamber_triad_and_explicit_chambers_give_identical_robots() {
    let explicit = r#"
name = "good"

[[module]]
length_mm = 30.0
outer_radius_mm = 14.0
passage_radius_mm = 2.0
youngs_modulus_kpa = 150.0
mass_g = 25.0

[[module.chamber]]
angle_deg = 0.0
axis_radius_mm = 8.0
inner_radius_mm = 2.0
outer_radius_mm = 3.0
braid_angle_deg = 85.0
channel = 1

[[module.chamber]]
angle_deg = 120.0
axis_radius_mm = 8.0
inner_radius_mm = 2.0
outer_radius_mm = 3.0
braid_angle_deg = 85.0
channel = 2

[[module.chamber]]
angle_deg = -120.0
axis_radius_mm = 8.0
inner_radius_mm = 2.0
outer_radius_mm = 3.0
braid_angle_deg = 85.0
channel = 3
"#;
    let a = Robot::from_toml_str(GOOD, "triad").unwrap();
    let b = Robot::from_toml_str(explicit, "explicit").unwrap();
    assert_eq!(a.modules()[0].chambers(), b.modules()[0].chambers());
    assert_eq!(a.modules()[0].section(), b.modules()[0].section());
    assert_same_robot(&a, &b, 0.0);

    // The triad is added after explicit chambers, and a non-zero first angle rotates it.
    let both = GOOD.replace(
        "[module.chamber_triad]",
        "[[module.chamber]]\nangle_deg = 60.0\naxis_radius_mm = 8.0\ninner_radius_mm = 1.0\nouter_radius_mm = 1.5\nbraid_angle_deg = 90.0\nchannel = 2\n\n[module.chamber_triad]\nfirst_angle_deg = 10.0",
    );
    let r = Robot::from_toml_str(&both, "both").unwrap();
    let ch = &r.modules()[0].chambers();
    assert_eq!(ch.len(), 4);
    assert_eq!(ch[0].channel(), 1);
    assert_close(ch[0].angle_rad(), PI / 3.0, 1e-15);
    assert_eq!(ch[0].braid_angle_rad(), PI / 2.0);
    assert_close(ch[1].angle_rad(), 10f64.to_radians(), 1e-15);
    assert_close(ch[2].angle_rad(), 130f64.to_radians(), 1e-15);
    assert_close(ch[3].angle_rad(), (-110f64).to_radians(), 1e-15);
    assert_eq!(
        [ch[1].channel(), ch[2].channel(), ch[3].channel()],
        [0, 1, 2]
    );
}

#[test]
fn weight_uses_the_gravity_norm_and_falls_back_to_9_81_without_gravity() {
    let text = good_with("mass_g", "weight_n = 0.49").replace(
        "name = \"good\"",
        "name = \"good\"\ngravity_m_s2 = [0.0, 0.0, 4.9]",
    );
    let r = Robot::from_toml_str(&text, "t").unwrap();
    assert_close(r.modules()[0].mass_kg(), 0.1, 1e-15);
    let text = good_with("mass_g", "weight_n = 0.981").replace(
        "name = \"good\"",
        "name = \"good\"\ngravity_m_s2 = [0.0, 0.0, 0.0]",
    );
    let r = Robot::from_toml_str(&text, "t").unwrap();
    assert_close(r.modules()[0].mass_kg(), 0.1, 1e-15);
}

// ------------------------------------------------------------------------------------ bad input

#[test]
fn malformed_toml_is_a_parse_error_with_the_line() {
    let msg = parse_error(&good_with("length_mm", "length_mm = = 30"));
    assert!(msg.starts_with("test.toml: "), "{msg}");
    assert!(msg.contains("line 5"), "{msg}");
}

#[test]
fn a_missing_key_is_a_parse_error_naming_it() {
    let text: String = GOOD
        .lines()
        .filter(|l| !l.starts_with("length_mm"))
        .collect::<Vec<_>>()
        .join("\n");
    let msg = parse_error(&text);
    assert!(msg.contains("length_mm"), "{msg}");
    assert!(msg.contains("line"), "{msg}");
}

#[test]
fn an_unknown_key_is_a_parse_error_naming_it() {
    let msg = parse_error(&good_with(
        "length_mm",
        "lenght_mm = 30.0\nlength_mm = 30.0",
    ));
    assert!(msg.contains("lenght_mm"), "{msg}");
    assert!(msg.contains("line 5"), "{msg}");
    // Also in nested tables.
    let msg = parse_error(&good_with(
        "braid_angle_deg",
        "braid_angle_deg = 85.0\nchannel = 1",
    ));
    assert!(msg.contains("channel"), "{msg}");
    // A wrong type or an unknown enum value.
    let msg = parse_error(&good_with("name", "name = \"x\"\nsection = \"exact\""));
    assert!(msg.contains("exact") && msg.contains("closed"), "{msg}");
}

#[test]
fn a_negative_radius_is_refused_naming_module_field_and_value() {
    let p = problems(&good_with("outer_radius_mm", "outer_radius_mm = -14.0"));
    assert_any(&p, &["module 1", "outer_radius_mm = -14", "positive"]);
    let p = problems(&good_with("passage_radius_mm", "passage_radius_mm = -2.0"));
    assert_any(&p, &["module 1", "passage_radius_mm = -2", "negative"]);
}

#[test]
fn chamber_inner_radius_must_be_below_outer() {
    let p = problems(&good_with("inner_radius_mm", "inner_radius_mm = 3.0"));
    assert_eq!(p.len(), 1, "{p:#?}");
    assert_any(
        &p,
        &[
            "module 1, chamber_triad",
            "inner_radius_mm = 3",
            "outer_radius_mm = 3",
        ],
    );
    let p = problems(&good_with("passage_radius_mm", "passage_radius_mm = 14.0"));
    assert_any(&p, &["passage_radius_mm = 14", "outer_radius_mm = 14"]);
}

#[test]
fn a_hole_outside_the_body_is_refused() {
    let text = good_with("axis_radius_mm", "axis_radius_mm = 30.0")
        .replace("name = \"good\"", "name = \"good\"\nsection = \"closed\"");
    let p = problems(&text);
    assert_eq!(p.len(), 3, "{p:#?}");
    assert_any(
        &p,
        &[
            "module 1",
            "chamber 1",
            "outside the body",
            "axis_radius_mm",
        ],
    );
    // Also with auto: a disc outside the body is not a section at all.
    let p = problems(&good_with("axis_radius_mm", "axis_radius_mm = 30.0"));
    assert_any(&p, &["module 1", "chamber 3", "outside the body"]);
}

#[test]
fn protruding_holes_are_refused_as_closed_and_resolved_to_chord_by_auto() {
    let protruding = good_with("axis_radius_mm", "axis_radius_mm = 12.0");
    let closed = protruding.replace("name = \"good\"", "name = \"good\"\nsection = \"closed\"");
    let p = problems(&closed);
    assert_any(&p, &["module 1", "section = \"closed\""]);

    let r = Robot::from_toml_str(&protruding, "auto").unwrap();
    assert_eq!(r.modules()[0].section().kind(), SectionKind::Chord);
    assert_eq!(r.warnings().len(), 3, "{:#?}", r.warnings());
    assert!(r
        .warnings()
        .iter()
        .all(|w| w.starts_with("module 1: chamber ") && w.contains("protrudes")));
}

#[test]
fn braid_angle_must_be_in_0_90() {
    let p = problems(&good_with("braid_angle_deg", "braid_angle_deg = 95.0"));
    assert_eq!(p.len(), 1, "{p:#?}");
    assert_any(
        &p,
        &["module 1, chamber_triad", "braid_angle_deg = 95", "(0, 90]"],
    );
    let p = problems(&good_with("braid_angle_deg", "braid_angle_deg = 0.0"));
    assert_any(&p, &["braid_angle_deg = 0"]);
    // 90° itself is allowed (thread purely circumferential).
    let r =
        Robot::from_toml_str(&good_with("braid_angle_deg", "braid_angle_deg = 90.0"), "t").unwrap();
    assert_eq!(r.modules()[0].chambers()[0].braid_angle_rad(), PI / 2.0);
}

#[test]
fn channel_must_be_1_to_3_and_every_channel_needs_a_chamber() {
    let text = r#"
name = "bad-channel"
[[module]]
length_mm = 30.0
outer_radius_mm = 14.0
youngs_modulus_kpa = 150.0
mass_g = 25.0
[[module.chamber]]
angle_deg = 0.0
axis_radius_mm = 8.0
inner_radius_mm = 2.0
outer_radius_mm = 3.0
braid_angle_deg = 85.0
channel = 1
[[module.chamber]]
angle_deg = 120.0
axis_radius_mm = 8.0
inner_radius_mm = 2.0
outer_radius_mm = 3.0
braid_angle_deg = 85.0
channel = 2
[[module.chamber]]
angle_deg = -120.0
axis_radius_mm = 8.0
inner_radius_mm = 2.0
outer_radius_mm = 3.0
braid_angle_deg = 85.0
channel = 4
"#;
    let p = problems(text);
    assert_eq!(p.len(), 2, "{p:#?}");
    assert_any(&p, &["module 1, chamber 3", "channel = 4"]);
    assert_any(&p, &["module 1", "channel 3 has no chamber"]);
    let p = problems(&text.replace("channel = 4", "channel = 0"));
    assert_any(&p, &["chamber 3", "channel = 0"]);
    let p = problems(&text.replace("channel = 4", "channel = -1"));
    assert_any(&p, &["chamber 3", "channel = -1"]);
}

#[test]
fn exactly_one_mass_field_is_required() {
    let p = problems(&good_with("mass_g", "mass_g = 25.0\nweight_n = 0.2"));
    assert_eq!(p.len(), 1, "{p:#?}");
    assert_any(
        &p,
        &["module 1", "weight_n = 0.2", "mass_g = 25", "exactly one"],
    );
    let p = problems(&good_with("mass_g", ""));
    assert_any(&p, &["module 1", "weight_n, mass_g, density_kg_m3"]);
    let p = problems(&good_with("mass_g", "mass_g = -1.0"));
    assert_any(&p, &["module 1", "mass_g = -1", "negative"]);
    let p = problems(&good_with("mass_g", "density_kg_m3 = -1820.0"));
    assert_any(&p, &["density_kg_m3 = -1820", "negative"]);
    // Tip bodies too.
    let text = format!("{GOOD}\n[[module.tip_body]]\nweight_n = 0.1\nmass_g = 10.0\n\n[[module.tip_body]]\noffset_mm = [0.0, 1.0, 0.0]\n");
    let p = problems(&text);
    assert_eq!(p.len(), 2, "{p:#?}");
    assert_any(
        &p,
        &["module 1, tip_body 1", "weight_n = 0.1", "mass_g = 10"],
    );
    assert_any(&p, &["module 1, tip_body 2", "no mass"]);
}

#[test]
fn density_gives_the_solid_area_mass() {
    let r = Robot::from_toml_str(&good_with("mass_g", "density_kg_m3 = 1000.0"), "t").unwrap();
    let a_solid = PI * (0.014f64.powi(2) - 0.002f64.powi(2)) - 3.0 * PI * 0.002f64.powi(2);
    assert_close(r.modules()[0].mass_kg(), 1000.0 * 0.030 * a_solid, 1e-14);
}

#[test]
fn non_finite_numbers_are_refused() {
    let p = problems(&good_with("youngs_modulus_kpa", "youngs_modulus_kpa = nan"));
    assert_any(&p, &["module 1", "youngs_modulus_kpa = NaN", "finite"]);
    let p = problems(&good_with(
        "name",
        "name = \"x\"\ngravity_m_s2 = [0.0, -inf, 0.0]",
    ));
    assert_any(&p, &["gravity_m_s2 = [0, -inf, 0]", "finite"]);
    let p = problems(&good_with("axis_radius_mm", "axis_radius_mm = inf"));
    assert_any(&p, &["chamber_triad", "axis_radius_mm = inf", "finite"]);
}

#[test]
fn no_module_and_no_chamber_are_refused() {
    let p = problems("name = \"empty\"\n");
    assert_eq!(p.len(), 1);
    assert_any(&p, &["no module"]);
    let text: String = GOOD
        .split("[module.chamber_triad]")
        .next()
        .unwrap()
        .to_string();
    let p = problems(&text);
    assert_eq!(p.len(), 1, "{p:#?}");
    assert_any(&p, &["module 1", "no chamber"]);
}

#[test]
fn every_problem_of_a_description_is_listed() {
    let text = r#"
name = "many-problems"
section = "closed"

[[module]]
length_mm = 0.0
outer_radius_mm = 14.0
passage_radius_mm = 2.0
youngs_modulus_kpa = -5.0
weight_n = 0.3
mass_g = 30.0
max_pressure_kpa = 0.0

[module.chamber_triad]
axis_radius_mm = 8.0
inner_radius_mm = 4.0
outer_radius_mm = 3.0
braid_angle_deg = 95.0

[[module]]
length_mm = 20.0
outer_radius_mm = 10.0
passage_radius_mm = 2.0
youngs_modulus_kpa = 100.0
density_kg_m3 = 1000.0

[[module.chamber]]
angle_deg = 0.0
axis_radius_mm = 9.0
inner_radius_mm = 1.0
outer_radius_mm = 2.0
braid_angle_deg = 85.0
channel = 5
"#;
    let err = Robot::from_toml_str(text, "many.toml").unwrap_err();
    let DescriptionError::Invalid { problems: p, .. } = &err else {
        panic!("{err}")
    };
    let expected: &[&[&str]] = &[
        &["module 1", "length_mm = 0"],
        &["module 1", "youngs_modulus_kpa = -5"],
        &["module 1", "max_pressure_kpa = 0"],
        &["module 1, chamber_triad", "inner_radius_mm = 4"],
        &["module 1, chamber_triad", "braid_angle_deg = 95"],
        &["module 1", "weight_n = 0.3", "mass_g = 30"],
        &["module 2, chamber 1", "channel = 5"],
        &["module 2", "channel 1 has no chamber"],
        &["module 2", "channel 2 has no chamber"],
        &["module 2", "channel 3 has no chamber"],
        &["module 2", "section = \"closed\""],
    ];
    for e in expected {
        assert_any(p, e);
    }
    assert_eq!(p.len(), expected.len(), "{p:#?}");
    let msg = err.to_string();
    assert!(
        msg.starts_with(&format!(
            "many.toml: invalid robot description ({} problems)",
            expected.len()
        )),
        "{msg}"
    );
}

#[test]
fn load_reads_files_and_reports_unknown_names() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"));
    let path = dir.join("softarm-description-test.toml");
    std::fs::write(&path, GOOD).unwrap();
    let r = Robot::load(path.to_str().unwrap()).unwrap();
    assert_eq!(r.name(), "good");

    let bad = dir.join("softarm-description-test-bad.toml");
    std::fs::write(&bad, good_with("braid_angle_deg", "braid_angle_deg = 95.0")).unwrap();
    let msg = Robot::load(bad.to_str().unwrap()).unwrap_err().to_string();
    assert!(
        msg.contains("softarm-description-test-bad.toml") && msg.contains("braid_angle_deg = 95"),
        "{msg}"
    );

    match Robot::load("no-such-robot") {
        Err(e @ DescriptionError::UnknownRobot { .. }) => {
            let msg = e.to_string();
            assert!(
                msg.contains("no-such-robot") && msg.contains("stiff-flop-2016"),
                "{msg}"
            );
        }
        other => panic!("expected UnknownRobot, got {other:?}"),
    }
    match Robot::load(dir.to_str().unwrap()) {
        Err(DescriptionError::Io { .. }) => {}
        other => panic!("a directory is not a description: {other:?}"),
    }
}

/// The `material` switch: default neo-Hookean, Yeoh and Mooney–Rivlin parsed to SI and written
/// back, invalid parameters (and keys of another model) refused with the field named.
#[test]
fn material_switch_parses_round_trips_and_refuses_bad_parameters() {
    let base = builtin_toml("stiff-flop-module").unwrap();
    let with = |line: &str| base.replacen("[[module]]", &format!("[[module]]\n{line}"), 1);
    let robot = Robot::from_toml_str(base, "t").unwrap();
    assert_eq!(
        robot.modules()[0].material(),
        softarm::material::Material::NeoHookean
    );
    let yeoh = Robot::from_toml_str(
        &with(r#"material = { model = "yeoh", c2_kpa = 1.5, c3_kpa = 0.25 }"#),
        "t",
    )
    .unwrap();
    assert_eq!(
        yeoh.modules()[0].material(),
        softarm::material::Material::Yeoh {
            c2_pa: 1500.0,
            c3_pa: 250.0
        }
    );
    let back = Robot::from_spec(&yeoh.to_spec(), "back").unwrap();
    assert_eq!(back.modules()[0].material(), yeoh.modules()[0].material());
    let mooney = Robot::from_toml_str(
        &with(r#"material = { model = "mooney-rivlin", c01_kpa = 2.5 }"#),
        "t",
    )
    .unwrap();
    assert_eq!(
        mooney.modules()[0].material(),
        softarm::material::Material::MooneyRivlin { c01_pa: 2500.0 }
    );
    let back = Robot::from_spec(&mooney.to_spec(), "back").unwrap();
    assert_eq!(back.modules()[0].material(), mooney.modules()[0].material());
    // C01 ≤ E/6 of the module's own modulus (C10 = E/6 − C01 ≥ 0).
    let e_kpa = robot.modules()[0].youngs_modulus_pa() / 1e3;
    let above = format!(
        r#"material = {{ model = "mooney-rivlin", c01_kpa = {} }}"#,
        e_kpa / 6.0 * 1.001
    );
    let at_bound = format!(
        r#"material = {{ model = "mooney-rivlin", c01_kpa = {} }}"#,
        e_kpa / 6.0
    );
    assert!(Robot::from_toml_str(&with(&at_bound), "t").is_ok());
    assert_any(
        &problems(&with(&above)),
        &["module 1", "material.c01_kpa", "E/6"][..],
    );
    for (line, needles) in [
        (
            r#"material = { model = "mooney-rivlin", c01_kpa = -0.1 }"#,
            &["module 1", "material.c01_kpa", "≥ 0"][..],
        ),
        (
            r#"material = { model = "mooney-rivlin", c01_kpa = nan }"#,
            &["material.c01_kpa", "finite"][..],
        ),
        (
            r#"material = { model = "mooney-rivlin", c2_kpa = 1.0 }"#,
            &["material.c2_kpa", "yeoh"][..],
        ),
        (
            r#"material = { model = "yeoh", c01_kpa = 1.0 }"#,
            &["material.c01_kpa", "mooney-rivlin"][..],
        ),
        (
            r#"material = { model = "neo-hookean", c01_kpa = 1.0 }"#,
            &["material.c01_kpa", "mooney-rivlin"][..],
        ),
        (
            r#"material = { model = "yeoh", c2_kpa = -1.0 }"#,
            &["module 1", "material.c2_kpa", "C2²"][..],
        ),
        (
            r#"material = { model = "yeoh", c3_kpa = -0.5 }"#,
            &["material.c3_kpa", "≥ 0"][..],
        ),
        (
            r#"material = { model = "neo-hookean", c2_kpa = 1.0 }"#,
            &["material.c2_kpa", "yeoh"][..],
        ),
        (
            r#"material = { model = "yeoh", c2_kpa = inf }"#,
            &["material.c2_kpa", "finite"][..],
        ),
    ] {
        assert_any(&problems(&with(line)), needles);
    }
    // An unknown model or key is a parse error naming it.
    let e = parse_error(&with(r#"material = { model = "ogden" }"#));
    assert!(e.contains("ogden") || e.contains("model"), "{e}");
}

/// A validated robot is changed only through validating copies: `with_material` checks the
/// material against the module's Young's modulus and names the module, `with_gravity_m_s2`
/// checks the vector; the original is untouched.
#[test]
fn validated_robots_change_only_through_checked_copies() {
    use softarm::material::Material;
    use softarm::ModuleIndex;
    let robot = Robot::load("stiff-flop-2016").unwrap();
    let second = ModuleIndex::new(1);
    let e = robot.modules()[1].youngs_modulus_pa();
    let yeoh = Material::Yeoh {
        c2_pa: 0.3 * e,
        c3_pa: 0.05 * e,
    };
    let changed = robot.with_material(second, yeoh).unwrap();
    assert_eq!(changed.modules()[1].material(), yeoh);
    assert_eq!(changed.modules()[0].material(), Material::NeoHookean);
    assert_eq!(robot.modules()[1].material(), Material::NeoHookean);
    let bad = Material::Yeoh {
        c2_pa: 0.0,
        c3_pa: -1e3,
    };
    let msg = robot.with_material(second, bad).unwrap_err().to_string();
    assert!(msg.contains("\n  module 2: material.c3_kpa = -1"), "{msg}");
    let msg = robot
        .with_material(ModuleIndex::new(2), yeoh)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("\n  module 3: no such module (the robot has 2)"),
        "{msg}"
    );

    let level = robot.with_gravity_m_s2([0.0; 3]).unwrap();
    assert_eq!(level.gravity_m_s2(), [0.0; 3]);
    assert_eq!(robot.gravity_m_s2(), [0.0, -9.81, 0.0]);
    assert_eq!(level.modules()[0].mass_kg(), robot.modules()[0].mass_kg());
    for g in [
        [f64::NAN, 0.0, 0.0],
        [0.0, 1e4, 0.0],
        [f64::INFINITY, 0.0, 0.0],
    ] {
        let msg = robot.with_gravity_m_s2(g).unwrap_err().to_string();
        assert!(msg.contains("gravity_m_s2 = ["), "{msg}");
    }
}
