//! Robot descriptions: TOML text → `RobotSpec` → `Robot` (validation, SI) → `Arm` → the elastic
//! energy, its gradient and the pressure matrix at the rest pose.
//!
//! Properties: parsing and validation never panic; an error message is bounded; an accepted
//! robot has finite SI numbers, round-trips through its TOML form (`to_spec`) to the same
//! numbers within a few ulp, and every quantity computed at its rest pose is finite.
#![no_main]

use libfuzzer_sys::{fuzz_target, Corpus};
use softarm::statics::Arm;
use softarm::{Robot, RobotSpec};
use softarm_fuzz::{assert_bounded_error, assert_finite};

const ORIGIN: &str = "fuzz.toml";

fuzz_target!(|data: &[u8]| -> Corpus {
    let Ok(text) = std::str::from_utf8(data) else {
        return Corpus::Reject;
    };
    let spec = match RobotSpec::from_toml_str(text, ORIGIN) {
        Ok(spec) => spec,
        Err(e) => {
            assert_bounded_error("RobotSpec::from_toml_str", ORIGIN, &e.to_string());
            assert!(Robot::from_toml_str(text, ORIGIN).is_err());
            return Corpus::Keep;
        }
    };
    let robot = match Robot::try_from(&spec) {
        Ok(robot) => robot,
        Err(e) => {
            assert_bounded_error("Robot::try_from", "robot description", &e.to_string());
            return Corpus::Keep;
        }
    };
    check_robot(&robot);

    // The file form of an accepted robot is accepted again, with the same numbers.
    let again = robot.to_spec().to_toml_string();
    let back = Robot::from_toml_str(&again, "round trip")
        .unwrap_or_else(|e| panic!("the TOML form of an accepted robot is refused: {e}\n{again}"));
    assert_same_robot(&robot, &back);

    match Arm::from_description(robot) {
        Ok(arm) => check_rest(&arm),
        Err(e) => assert_bounded_error("Arm::from_description", "", &e.to_string()),
    }
    Corpus::Keep
});

/// Every SI number of an accepted robot is finite, and the sizes that divide are positive.
fn check_robot(r: &Robot) {
    assert_finite("gravity_m_s2", &r.gravity_m_s2());
    assert!(
        !r.modules().is_empty(),
        "a robot without modules was accepted"
    );
    for (n, m) in r.modules().iter().enumerate() {
        let what = |q: &str| format!("module {}: {q}", n + 1);
        assert_finite(
            &what("scalars"),
            &[
                m.length_m(),
                m.outer_radius_m(),
                m.passage_radius_m(),
                m.youngs_modulus_pa(),
                m.mass_kg(),
                m.twist_rad(),
                m.max_pressure_pa(),
            ],
        );
        assert_finite(&what("tracked_point_m"), &m.tracked_point_m());
        for (name, v) in [
            ("length_m", m.length_m()),
            ("outer_radius_m", m.outer_radius_m()),
            ("youngs_modulus_pa", m.youngs_modulus_pa()),
        ] {
            assert!(v > 0.0, "{} = {v} accepted", what(name));
        }
        assert!(!m.chambers().is_empty(), "{}", what("no chamber accepted"));
        for (j, c) in m.chambers().iter().enumerate() {
            assert_finite(
                &what(&format!("chamber {}", j + 1)),
                &[
                    c.angle_rad(),
                    c.axis_radius_m(),
                    c.inner_radius_m(),
                    c.outer_radius_m(),
                    c.braid_angle_rad(),
                ],
            );
            assert!(c.channel() < softarm::robot::CHANNELS);
        }
        for (b, body) in m.tip_bodies().iter().enumerate() {
            let w = what(&format!("tip body {}", b + 1));
            assert_finite(&w, &[body.mass_kg()]);
            assert_finite(&w, &body.offset_m());
        }
    }
}

/// Equal within a few ulp (the unit conversions of the round trip are not exact inverses).
fn close(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 1e-14 * a.abs().max(b.abs())
}

fn assert_same_robot(a: &Robot, b: &Robot) {
    assert_eq!(a.modules().len(), b.modules().len());
    assert_eq!(a.gravity_m_s2(), b.gravity_m_s2());
    for (n, (ma, mb)) in a.modules().iter().zip(b.modules()).enumerate() {
        let pairs = [
            ("length_m", ma.length_m(), mb.length_m()),
            ("outer_radius_m", ma.outer_radius_m(), mb.outer_radius_m()),
            (
                "passage_radius_m",
                ma.passage_radius_m(),
                mb.passage_radius_m(),
            ),
            (
                "youngs_modulus_pa",
                ma.youngs_modulus_pa(),
                mb.youngs_modulus_pa(),
            ),
            ("mass_kg", ma.mass_kg(), mb.mass_kg()),
            ("twist_rad", ma.twist_rad(), mb.twist_rad()),
            (
                "max_pressure_pa",
                ma.max_pressure_pa(),
                mb.max_pressure_pa(),
            ),
        ];
        for (name, x, y) in pairs {
            assert!(close(x, y), "module {}: {name} {x} became {y}", n + 1);
        }
        assert_eq!(ma.chambers().len(), mb.chambers().len());
        for (ca, cb) in ma.chambers().iter().zip(mb.chambers()) {
            assert_eq!(ca.channel(), cb.channel());
            for (x, y) in [
                (ca.axis_radius_m(), cb.axis_radius_m()),
                (ca.inner_radius_m(), cb.inner_radius_m()),
                (ca.outer_radius_m(), cb.outer_radius_m()),
                (ca.braid_angle_rad(), cb.braid_angle_rad()),
            ] {
                assert!(
                    close(x, y),
                    "module {}: chamber value {x} became {y}",
                    n + 1
                );
            }
        }
        assert_eq!(ma.tip_bodies().len(), mb.tip_bodies().len());
    }
}

/// The elastic energy, its gradient and the pressure matrix of every module at rest.
fn check_rest(arm: &Arm) {
    for (n, m) in arm.robot().modules().iter().enumerate() {
        let q = nalgebra::Vector3::new(0.0, 0.0, m.length_m());
        let (energy, grad) = arm.elastic_energy_gradient(n, &q);
        assert_finite(&format!("module {}: rest elastic energy", n + 1), &[energy]);
        assert_finite(
            &format!("module {}: rest energy gradient", n + 1),
            grad.as_slice(),
        );
        let a = arm.pressure_matrix(n, &q);
        assert_finite(
            &format!("module {}: rest pressure matrix", n + 1),
            a.as_slice(),
        );
    }
}
