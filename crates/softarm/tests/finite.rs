//! Finite in, finite out: every description value is checked in SI against the limits where the
//! model stays finite (`softarm::limits`), every input of a computation is finite and of
//! plausible magnitude, and every result is checked before it is returned — a number that is not
//! finite is an error naming the quantity, never a value and never `feasible`.
//!
//! Each test below is a regression test of a defect found by hostile input (the description and
//! the input are named in the test), or a sweep over descriptions at the limits asserting that
//! every returned number is finite.

use softarm::chamber::ChamberGeometry;
use softarm::identification::{
    identify, IdentifyOptions, LmTermination, ParameterRequest, TrainSelection,
};
use softarm::limits;
use softarm::loads::Loads;
use softarm::math::Vec3;
use softarm::statics::{Arm, ForwardOptions, StaticsError};
use softarm::tracker::TrackerError;
use softarm::{
    builtin_toml, ChamberModel, DataSet, DescriptionError, Robot, RobotSpec, TrackerLog,
};

fn spec(name: &str) -> RobotSpec {
    RobotSpec::from_toml_str(builtin_toml(name).unwrap(), name).unwrap()
}

/// The problems of an invalid description (panics when it is accepted).
fn problems(spec: &RobotSpec) -> Vec<String> {
    match Robot::from_spec(spec, "test") {
        Err(DescriptionError::Invalid { problems, .. }) => problems,
        Err(e) => panic!("expected Invalid, got {e}"),
        Ok(_) => panic!("the description was accepted"),
    }
}

fn assert_problem(problems: &[String], needles: &[&str]) {
    assert!(
        problems
            .iter()
            .any(|p| needles.iter().all(|n| p.contains(n))),
        "no problem contains all of {needles:?}: {problems:#?}"
    );
}

fn arm(spec: &RobotSpec) -> Arm {
    Arm::from_description(Robot::from_spec(spec, "test").unwrap()).unwrap()
}

// ------------------------------------------------------------------------- descriptions

/// `youngs_modulus_kpa = 1e306` passed validation and overflowed in SI (1e309 Pa = inf): inverse
/// statics then printed NaN pressures with `feasible = true`.
#[test]
fn a_modulus_that_overflows_in_si_is_refused() {
    for e_kpa in [1e306, 1e10, 1e-4, 5e-324] {
        let mut s = spec("stiff-flop-module");
        s.modules[0].youngs_modulus_kpa = e_kpa;
        let p = problems(&s);
        assert_problem(
            &p,
            &[
                "module 1",
                "youngs_modulus_kpa",
                "outside the accepted range",
                "kPa",
            ],
        );
    }
    // The limits themselves are accepted: 1e-3 kPa = 1 Pa and 1e9 kPa = 1 TPa.
    for e_kpa in [1e-3, 1e9] {
        let mut s = spec("stiff-flop-module");
        s.modules[0].youngs_modulus_kpa = e_kpa;
        Robot::from_spec(&s, "test").unwrap();
    }
}

/// `outer_radius_mm = 1e308`, `length_mm = 5e-324`, `braid_angle_deg = 1e-300` passed `robot
/// check` though every computation failed on them.
#[test]
fn lengths_radii_and_braid_angles_outside_the_model_are_refused() {
    let mut s = spec("stiff-flop-module");
    s.modules[0].outer_radius_mm = 1e308;
    assert_problem(
        &problems(&s),
        &["module 1", "outer_radius_mm = 1e308", "0.001 to 10000 mm"],
    );

    let mut s = spec("stiff-flop-module");
    s.modules[0].length_mm = 5e-324;
    assert_problem(
        &problems(&s),
        &["module 1", "length_mm = 5e-324", "outside"],
    );

    let mut s = spec("stiff-flop-module");
    s.modules[0].passage_radius_mm = 1e-9;
    assert_problem(&problems(&s), &["module 1", "passage_radius_mm = 1e-9"]);

    let mut s = spec("stiff-flop-module");
    s.modules[0].chambers[1].braid_angle_deg = 1e-300;
    assert_problem(
        &problems(&s),
        &[
            "module 1, chamber 2",
            "braid_angle_deg = 1e-300",
            "at least 1°",
        ],
    );

    let mut s = spec("stiff-flop-module");
    s.modules[0].chambers[2].inner_radius_mm = 1e-7;
    assert_problem(
        &problems(&s),
        &["module 1, chamber 3", "inner_radius_mm = 1e-7"],
    );

    let mut s = spec("stiff-flop-module");
    s.modules[0].chambers[0].angle_deg = 1e20;
    assert_problem(
        &problems(&s),
        &["module 1, chamber 1", "angle_deg = 1e20", "deg"],
    );
}

/// A braided chamber with γ0 below acos(1/√3) = 54.7356° shortens under pressure at rest
/// (dv_C/dl < 0): forward statics, which starts at rest, fails on every input. Refused, with
/// the chamber named; the simplified model (λ2 = 1) does not depend on γ0 and keeps it.
#[test]
fn a_braid_that_shortens_under_pressure_at_rest_is_refused() {
    let mut s = spec("stiff-flop-module");
    s.modules[0].chambers[3].braid_angle_deg = 50.0;
    assert_problem(
        &problems(&s),
        &["module 1, chamber 4", "at rest", "dv_C/dl", "54.7356"],
    );
    s.chamber_model = ChamberModel::Simplified;
    Robot::from_spec(&s, "test").unwrap();
    let mut s = spec("stiff-flop-module");
    s.modules[0].chambers[3].braid_angle_deg = 55.0;
    Robot::from_spec(&s, "test").unwrap();
}

#[test]
fn masses_gravity_and_offsets_beyond_the_limits_are_refused() {
    let mut s = spec("stiff-flop-module");
    s.gravity_m_s2 = [0.0, 1e300, 0.0];
    assert_problem(&problems(&s), &["gravity_m_s2", "magnitude", "1000 m/s²"]);

    // A weight at a tiny gravity is a huge mass.
    let mut s = spec("stiff-flop-2016");
    s.gravity_m_s2 = [0.0, -1e-300, 0.0];
    s.modules[0].mass_g = None;
    s.modules[0].weight_n = Some(0.38);
    assert_problem(&problems(&s), &["module 1", "weight_n = 0.38", "kg"]);

    let mut s = spec("stiff-flop-module");
    s.modules[0].density_kg_m3 = Some(1e300);
    assert_problem(&problems(&s), &["module 1", "density_kg_m3 = 1e300"]);

    let mut s = spec("stiff-flop-module");
    s.modules[0].tip_bodies[0].mass_g = Some(1e300);
    assert_problem(
        &problems(&s),
        &["module 1, tip_body 1", "mass_g = 1e300", "kg"],
    );

    let mut s = spec("stiff-flop-module");
    s.modules[0].tip_bodies[0].offset_mm = [0.0, 1e300, 0.0];
    assert_problem(
        &problems(&s),
        &["module 1, tip_body 1", "offset_mm", "±10000 mm"],
    );

    let mut s = spec("stiff-flop-module");
    s.modules[0].tracked_point_mm = Some([1e12, 0.0, 0.0]);
    assert_problem(&problems(&s), &["module 1", "tracked_point_mm"]);

    let mut s = spec("stiff-flop-module");
    s.modules[0].max_pressure_kpa = 1e300;
    assert_problem(&problems(&s), &["module 1", "max_pressure_kpa = 1e300"]);
}

/// A gravity vector with four components was accepted and its fourth dropped; every vector of a
/// description must have exactly three.
#[test]
fn vectors_with_the_wrong_number_of_components_are_parse_errors() {
    let text = builtin_toml("stiff-flop-module").unwrap();
    for (from, to, field) in [
        (
            "gravity_m_s2 = [0.0, 9.81, 0.0]",
            "gravity_m_s2 = [0.0, 9.81, 0.0, 5.0]",
            "gravity_m_s2",
        ),
        (
            "tracked_point_mm = [0.0, 14.5, 0.0]",
            "tracked_point_mm = [0.0, 14.5]",
            "tracked_point_mm",
        ),
        (
            "offset_mm = [0.0, 7.25, 0.0]",
            "offset_mm = [0.0, 7.25, 0.0, 1.0]",
            "offset_mm",
        ),
    ] {
        assert!(text.contains(from), "{from}");
        let bad = text.replace(from, to);
        let err = Robot::from_toml_str(&bad, "r.toml").unwrap_err();
        let msg = err.to_string();
        assert!(
            matches!(err, DescriptionError::Parse { .. })
                && msg.contains(field)
                && msg.contains("3 components"),
            "{msg}"
        );
    }
}

#[test]
fn module_chamber_and_tip_body_counts_are_bounded() {
    let base = spec("stiff-flop-2016");
    let mut s = base.clone();
    s.modules = vec![base.modules[0].clone(); limits::MAX_MODULES + 1];
    assert_problem(&problems(&s), &["257 modules", "at most 256"]);
    let mut s = base.clone();
    s.modules = vec![base.modules[0].clone(); limits::MAX_MODULES];
    assert_eq!(Robot::from_spec(&s, "t").unwrap().modules().len(), 256);

    let mut s = base.clone();
    let c = spec("stiff-flop-module").modules[0].chambers[0].clone();
    s.modules[1].chambers = vec![c; limits::MAX_CHAMBERS + 1 - 3];
    assert_problem(&problems(&s), &["module 2", "33 chambers", "at most 32"]);

    let mut s = base.clone();
    let b = softarm::description::TipBodySpec {
        weight_n: None,
        mass_g: Some(1.0),
        offset_mm: [0.0; 3],
    };
    s.modules[0].tip_bodies = vec![b; limits::MAX_TIP_BODIES + 1];
    assert_problem(&problems(&s), &["module 1", "33 tip bodies", "at most 32"]);
}

/// `robot show` printed `inf` for a description that `robot check` then rejected: what the
/// library writes back (`to_spec`) of an accepted description is accepted again, also at the
/// limits (unit conversions round by a few ulp).
#[test]
fn a_description_at_the_limits_survives_its_round_trip() {
    let mut s = spec("stiff-flop-2016");
    s.modules[0].youngs_modulus_kpa = 1e-3;
    s.modules[1].youngs_modulus_kpa = 1e9;
    s.modules[0].max_pressure_kpa = 1e6;
    s.modules[0].twist_deg = -3600.0;
    s.modules[1].tracked_point_mm = Some([1e4, -1e4, 1e4]);
    s.gravity_m_s2 = [0.0, -1e3, 0.0];
    let robot = Robot::from_spec(&s, "t").unwrap();
    let again = Robot::from_spec(&robot.to_spec(), "t").unwrap();
    let text = robot.to_spec().to_toml_string();
    assert!(!text.contains("inf") && !text.contains("NaN"), "{text}");
    assert_eq!(again.modules().len(), 2);
}

// ------------------------------------------------------------------------- computations

/// Every number of a result is finite; inverse pressures are feasible only when finite.
fn assert_inverse_finite(sol: &softarm::statics::InverseSolution) {
    for m in &sol.modules {
        let all: Vec<f64> = m
            .pressures_pa
            .iter()
            .chain(&m.q)
            .chain(&m.tip_world_m)
            .chain(m.tip_rotation.iter().flatten())
            .copied()
            .collect();
        assert!(all.iter().all(|v| v.is_finite()), "{m:?}");
    }
}

fn assert_forward_finite(sol: &softarm::statics::ForwardSolution) {
    let all: Vec<f64> = sol
        .q
        .iter()
        .chain(&sol.tips_world_m)
        .chain(&sol.tracked_world_m)
        .flatten()
        .copied()
        .chain([sol.residual, sol.min_eigenvalue])
        .collect();
    assert!(all.iter().all(|v| v.is_finite()), "{sol:?}");
}

/// Descriptions at the edges of the accepted ranges (softest and stiffest E, heaviest masses,
/// strongest gravity, the largest pressures) give finite results or an error — never a NaN.
/// Forward statics at pressures up to the accepted maximum, then inverse statics at the
/// computed tips and at far targets.
#[test]
fn descriptions_at_the_limits_give_finite_results_or_errors() {
    let mut cases = Vec::new();
    for e_kpa in [1e-3, 1e9] {
        for g in [[0.0, 1e3, 0.0], [0.0, -1e3, 0.0], [0.0; 3]] {
            let mut s = spec("stiff-flop-module");
            s.modules[0].youngs_modulus_kpa = e_kpa;
            s.modules[0].max_pressure_kpa = 1e6;
            s.gravity_m_s2 = g;
            s.modules[0].tip_bodies[0].mass_g = Some(1e9);
            cases.push(s);
        }
    }
    let (mut computed, mut refused) = (0, 0);
    for s in &cases {
        let arm = arm(s);
        for p in [0.0, 1e3, 1e6, 1e9, -1e9] {
            let options = ForwardOptions {
                max_iterations: 30,
                ..ForwardOptions::default()
            };
            match arm.forward_statics(&[[p, 0.5 * p, 0.0]], &Loads::none(), &options) {
                Ok(sol) => {
                    assert_forward_finite(&sol);
                    computed += 1;
                    if let Ok(inv) = arm.inverse_statics(&sol.tracked_world_m, &Loads::none()) {
                        assert_inverse_finite(&inv);
                    }
                }
                Err(e) => {
                    assert!(!e.to_string().contains("NaN is"), "{e}");
                    refused += 1;
                }
            }
        }
        for target in [
            [0.0, 0.05, 0.0],
            [0.01, 0.06, 0.0],
            [1e3, 1e3, 1e3],
            [0.0, -0.058, 0.0],
        ] {
            if let Ok(inv) = arm.inverse_statics(&[target], &Loads::none()) {
                assert_inverse_finite(&inv);
                computed += 1;
            }
        }
    }
    eprintln!("{computed} results computed (all finite), {refused} forward solves refused");
    assert!(computed > 20, "{computed}");
}

/// Load cells of 1e308 gave NaN/±inf pressures with exit 0: loads beyond the accepted magnitude
/// are an error naming the module and the quantity.
#[test]
fn loads_and_targets_beyond_the_accepted_magnitude_are_errors() {
    let arm = arm(&spec("stiff-flop-module"));
    let target = [[0.001, 0.058, 0.0]];
    for (force, moment, needle) in [
        ([1e308, 0.0, 0.0], [0.0; 3], "force component 1e308 N"),
        ([0.0, -2e9, 0.0], [0.0; 3], "force component -2e9 N"),
        ([0.0; 3], [0.0, 0.0, 1e300], "moment component 1e300 N·m"),
    ] {
        let loads = Loads::at_tips(&[(force, moment)]);
        let e = arm.inverse_statics(&target, &loads).unwrap_err();
        assert!(
            matches!(e, StaticsError::Loads(_)) && e.to_string().contains(needle),
            "{e}"
        );
        let e = arm
            .forward_statics(&[[0.0; 3]], &loads, &ForwardOptions::default())
            .unwrap_err();
        assert!(e.to_string().contains(needle), "{e}");
    }
    let e = arm
        .inverse_statics(&[[0.0, 1e300, 0.0]], &Loads::none())
        .unwrap_err();
    assert!(
        matches!(e, StaticsError::Domain(_))
            && e.to_string()
                .contains("module 1: tip position [m] = 1.000000e300")
            && e.to_string().contains("accepted magnitude 1e4 m"),
        "{e}"
    );
    let e = arm
        .forward_statics(
            &[[0.0, 1e300, 0.0]],
            &Loads::none(),
            &ForwardOptions::default(),
        )
        .unwrap_err();
    assert!(
        matches!(e, StaticsError::Domain(_))
            && e.to_string()
                .contains("module 1: pressure [Pa] = 1.000000e300"),
        "{e}"
    );
    let e = arm
        .forward_statics(
            &[[0.0; 3]],
            &Loads::none(),
            &ForwardOptions {
                start: Some(vec![[f64::NAN, 0.0, 0.044]]),
                ..ForwardOptions::default()
            },
        )
        .unwrap_err();
    assert!(e.to_string().contains("start configuration q"), "{e}");
}

/// Inverse statics at a configuration the model's formulas overflow at (a stretch of 1e150 of the
/// simplified chamber, inside its domain): an error naming the module and the pressure, not NaN.
#[test]
fn an_overflowing_inverse_result_is_an_error_naming_the_pressure() {
    let mut s = spec("stiff-flop-module");
    s.chamber_model = ChamberModel::Simplified;
    let arm = arm(&s);
    let l = 0.044 * 1e306;
    match arm.inverse_statics_q(&[Vec3::new(0.0, 0.0, l)], &Loads::none()) {
        Ok(sol) => panic!("returned {sol:?}"),
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.starts_with("module 1: "), "{msg}");
            assert!(!msg.contains("feasible"), "{msg}");
        }
    }
    // Energies at the same configuration: an error naming the quantity.
    let e = arm.module_energies(0, &Vec3::new(0.0, 0.0, l)).unwrap_err();
    assert!(e.to_string().contains("module 1: "), "{e}");
}

/// `softarm energy` printed inf: the energies of a configuration where a formula overflows are an
/// error naming the quantity.
#[test]
fn non_finite_energies_are_errors_naming_the_quantity() {
    let mut s = spec("stiff-flop-module");
    s.chamber_model = ChamberModel::Simplified;
    let arm = arm(&s);
    for l in [1e160, 1e200] {
        let e = arm.module_energies(0, &Vec3::new(0.0, 0.0, l)).unwrap_err();
        let msg = e.to_string();
        assert!(msg.starts_with("module 1: "), "{msg}");
        assert!(msg.contains("must be"), "{msg}");
    }
}

/// `softarm actuator` printed inf/NaN for extreme stretches: the free-chamber pressure is checked.
#[test]
fn free_chamber_pressures_are_finite_or_errors() {
    let robot = Robot::from_spec(&spec("stiff-flop-module"), "t").unwrap();
    let m = &robot.modules()[0];
    for model in [ChamberModel::Braided, ChamberModel::Simplified] {
        let g = ChamberGeometry::new(&m.chambers()[0], m.length_m(), m.youngs_modulus_pa(), model);
        for l in [1e-300, 1e-150, 1e-5, 0.5, 1.0, 1.2, 1e150, 1e300] {
            match g.free_pressure(l) {
                Ok(p) => assert!(p.is_finite(), "{model:?} λ = {l}: {p}"),
                Err(e) => assert!(!e.quantity.is_empty(), "{e}"),
            }
        }
    }
    let g = ChamberGeometry::new(
        &m.chambers()[0],
        m.length_m(),
        m.youngs_modulus_pa(),
        ChamberModel::Simplified,
    );
    let e = g.free_pressure(1e300).unwrap_err();
    assert!(e.to_string().contains("free-chamber pressure"), "{e}");
}

// ------------------------------------------------------------------------- tracker and data

fn log_with(line: &str, ft: bool) -> String {
    let mut head = "time_s,p0_bar,p1_bar,p2_bar,base_x_mm,base_y_mm,base_z_mm,tip_x_mm,tip_y_mm,tip_z_mm,tip_q0,tip_qx,tip_qy,tip_qz".to_string();
    let mut first = "0,1,1,1,0,0,0,0,0,-90,1,0,0,0".to_string();
    if ft {
        head.push_str(",fx_n,fy_n,fz_n,mx_nmm,my_nmm,mz_nmm");
        first.push_str(",0,0,0,0,0,0");
    }
    format!("{head}\n{first}\n{line}\n")
}

/// A zero or tiny quaternion gave NaN positions in the imported data set: it is an error naming
/// the line and the columns.
#[test]
fn a_quaternion_far_from_unit_norm_is_an_error_naming_line_and_columns() {
    for q in ["0,0,0,0", "1e-300,0,0,0", "0.5,0,0,0", "2,0,0,0"] {
        let text = log_with(&format!("0.05,1,1,1,0,0,0,0,0,-90,{q}"), false);
        let e = TrackerLog::from_csv_str(&text, "log.csv").unwrap_err();
        let msg = e.to_string();
        assert!(
            matches!(
                e,
                TrackerError::BadQuaternion {
                    line: 3,
                    column_index: 11,
                    ..
                }
            ) && msg.contains("log.csv: line 3, columns 11..14")
                && msg.contains("unit quaternion"),
            "{msg}"
        );
    }
    // Within the tolerance (the logger's rounding) it is read.
    let text = log_with("0.05,1,1,1,0,0,0,0,0,-90,0.99,0.01,0,0", false);
    TrackerLog::from_csv_str(&text, "log.csv").unwrap();
}

/// Forces of 1e308 gave NaN loads: absurd forces, torques, pressures and positions are errors
/// naming the line and the column.
#[test]
fn absurd_tracker_cells_are_errors_naming_line_and_column() {
    for (line, needle) in [
        (
            "0.05,1,1,1,0,0,0,0,0,-90,1,0,0,0,1e308,0,0,0,0,0",
            "column 15 (fx_n)",
        ),
        (
            "0.05,1,1,1,0,0,0,0,0,-90,1,0,0,0,0,0,0,0,0,-1e300",
            "column 20 (mz_nmm)",
        ),
        (
            "0.05,1e300,1,1,0,0,0,0,0,-90,1,0,0,0,0,0,0,0,0,0",
            "column 2 (p0_bar)",
        ),
        (
            "0.05,1,1,1,0,0,0,0,1e300,-90,1,0,0,0,0,0,0,0,0,0",
            "column 9 (tip_y_mm)",
        ),
    ] {
        let e = TrackerLog::from_csv_str(&log_with(line, true), "log.csv").unwrap_err();
        let msg = e.to_string();
        assert!(
            matches!(e, TrackerError::Implausible { line: 3, .. })
                && msg.contains(needle)
                && msg.contains("accepted magnitude"),
            "{msg}"
        );
    }
}

#[test]
fn absurd_data_set_cells_are_errors_naming_the_column() {
    let head =
        "trial,module,x_mm,y_mm,z_mm,p1_kpa,p2_kpa,p3_kpa,fx_n,fy_n,fz_n,mx_nmm,my_nmm,mz_nmm";
    for (row, needle) in [
        ("1,1,0,50,0,0,0,0,1e308,0,0,0,0,0", "fx_n"),
        ("1,1,0,50,0,0,0,0,0,0,0,0,0,1e300", "mz_nmm"),
        ("1,1,0,1e300,0,0,0,0,0,0,0,0,0,0", "y_mm"),
        ("1,1,0,50,0,0,1e300,0,0,0,0,0,0,0", "p2_kpa"),
    ] {
        let e = DataSet::from_csv_str(&format!("{head}\n{row}\n"), "d.csv").unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("d.csv") && msg.contains(needle) && msg.contains("accepted magnitude"),
            "{msg}"
        );
    }
}

// ------------------------------------------------------------------------- identification

/// All measured pressures zero at poses shorter than the hanging module's rest length: the model
/// would need E < 0 (gravity and elasticity both ask for a negative pressure), so the fit ran E
/// into the ground (E = 4.8e-14 kPa), "converged", and forward statics failed on every trial. Now
/// the fit is reported as degenerate: not converged, with the parameter named.
#[test]
fn a_fit_that_collapses_a_parameter_is_reported_degenerate() {
    let data = DataSet::from_csv_str(
        "trial,module,x_mm,y_mm,z_mm,p1_kpa,p2_kpa,p3_kpa\n\
         1,1,0,54.5,0,0,0,0\n2,1,0.5,55,0,0,0,0\n3,1,0,56,0.5,0,0,0\n4,1,-0.5,57,0,0,0,0\n",
        "zero-pressures.csv",
    )
    .unwrap();
    let s = spec("stiff-flop-module");
    let train = softarm::identification::train_indices(&data, &TrainSelection::All).unwrap();
    let requests = ParameterRequest::parse_list("youngs_modulus_kpa").unwrap();
    let fit = identify(&s, &data, &train, &requests, &IdentifyOptions::default()).unwrap();
    assert!(!fit.converged(), "{:?}: {}", fit.termination, fit.diagnosis);
    assert!(
        matches!(
            fit.termination,
            LmTermination::Degenerate | LmTermination::ModelFailsAtSolution
        ),
        "{:?}",
        fit.termination
    );
    assert!(
        fit.diagnosis.contains("youngs_modulus_kpa"),
        "{}",
        fit.diagnosis
    );
}

/// A TOML error quotes the offending line cut to 160 characters, not the whole of a long line
/// (the API passes description errors of request bodies on as they are).
#[test]
fn toml_errors_quote_long_lines_cut_short() {
    let text = format!("name = \"x\"\nlength_mm = 20.0 {}\n", "A".repeat(3000));
    for message in [
        softarm::RobotSpec::from_toml_str(&text, "t.toml")
            .unwrap_err()
            .to_string(),
        softarm::Robot::from_toml_str(&text, "t.toml")
            .unwrap_err()
            .to_string(),
    ] {
        assert!(message.starts_with("t.toml: "), "{message}");
        assert!(message.contains("line 2"), "{message}");
        assert!(
            message.chars().count() < 600,
            "{} characters: {message}",
            message.chars().count()
        );
        for line in message.lines() {
            assert!(line.chars().count() <= 161 + "t.toml: ".len(), "{line}");
        }
        assert!(message.contains('…'), "{message}");
    }
}

/// A huge module number in a data set is a missing-module error, found at once, not a
/// preallocation of that many records (64,252,494 records would take 6.7 GB).
#[test]
fn a_huge_module_number_in_a_data_set_is_an_error_without_a_huge_allocation() {
    let text = "trial,module,x_mm,y_mm,z_mm,p1_kpa,p2_kpa,p3_kpa\n\
                1,1,0,58,0,1,2,3\n\
                2,64252494,0,58,0,1,2,3\n";
    let start = std::time::Instant::now();
    let e = softarm::DataSet::from_csv_str(text, "d.csv").unwrap_err();
    assert!(
        matches!(e, softarm::DataSetError::MissingModule { .. }),
        "{e}"
    );
    assert!(e.to_string().starts_with("d.csv: "), "{e}");
    assert!(start.elapsed() < std::time::Duration::from_secs(1));
}

/// A data set's messages quote trial ids as short excerpts, also when checked against a robot
/// (which names the robot, not a line).
#[test]
fn long_trial_ids_are_quoted_as_excerpts() {
    let id = "t".repeat(3000);
    let text = format!("trial,module,x_mm,y_mm,z_mm,p1_kpa,p2_kpa,p3_kpa\n{id},1,0,58,0,1,2,3\n");
    let one = softarm::DataSet::from_csv_str(&text, "d.csv").unwrap();
    let robot = softarm::Robot::load("stiff-flop-2016").unwrap();
    let e = one.check_against(&robot, "d.csv").unwrap_err().to_string();
    assert!(e.len() < 200, "{} characters: {e}", e.len());
    assert!(e.contains("has no row for module 2"), "{e}");
    assert!(
        e.contains("stiff-flop-2016") && !e.contains("line 0"),
        "{e}"
    );
    let dup = format!("{text}{id},1,0,58,0,1,2,3\n");
    let e = softarm::DataSet::from_csv_str(&dup, "d.csv")
        .unwrap_err()
        .to_string();
    assert!(e.len() < 200 && e.contains("twice"), "{e}");
}
