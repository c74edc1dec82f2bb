//! Identification: Jacobians against finite differences through the solvers, recovery
//! of known parameters from synthetic noisy data (both objectives, one and two modules), and the
//! errors for bad input.

use softarm::dataset::{DataSet, ModuleRecord, Split, TipLoad, Trial};
use softarm::identification::{
    identify, train_indices, EvaluationError, IdentificationError, IdentificationProblem,
    IdentifyOptions, LmTermination, Objective, ParameterRequest, TrainSelection,
};
use softarm::statics::{Arm, ForwardOptions};
use softarm::{Robot, RobotSpec};

/// Two closed-section triad modules with tip bodies and a tracked point (E = 40 kPa).
const CLOSED_2: &str = include_str!("robots/closed-triad-2.toml");

fn spec_of(text: &str) -> RobotSpec {
    RobotSpec::from_toml_str(text, "test").unwrap()
}

fn builtin_spec(name: &str) -> RobotSpec {
    RobotSpec::load(name).unwrap()
}

/// Deterministic standard normal numbers (xorshift64* and Box–Muller): reproducible noise.
struct Noise(u64);
impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let v = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        ((v >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

/// Channel pressures [Pa] of synthetic trial k of an arm with `modules` modules: one or two
/// channels per module, 0.2–0.8 of `p_max`.
fn pressures(k: usize, modules: usize, p_max: f64) -> Vec<[f64; 3]> {
    (0..modules)
        .map(|n| {
            let mut p = [0.0; 3];
            let c = (k + n) % 3;
            p[c] = p_max * (0.2 + 0.6 * ((k * 7 + n * 3) % 10) as f64 / 9.0);
            if k % 2 == 1 {
                p[(c + 1) % 3] = 0.3 * p_max;
            }
            p
        })
        .collect()
}

/// Synthetic data from forward statics of `truth`: `trials` trials, a tip force on module 1 in
/// every third trial; Gaussian noise σ_p [Pa] on the pressures and σ_x [m] on the positions.
fn synthetic(
    truth: &RobotSpec,
    trials: usize,
    p_max: f64,
    sigma_p: f64,
    sigma_x: f64,
    seed: u64,
) -> DataSet {
    let arm = Arm::from_description(Robot::from_spec(truth, "truth").unwrap()).unwrap();
    let n = arm.module_count();
    let mut noise = Noise(seed);
    let rows = (0..trials)
        .map(|k| {
            let p = pressures(k, n, p_max);
            let load = |m: usize| {
                (k % 3 == 2 && m == 0).then_some(TipLoad {
                    force_world_n: [0.02, 0.0, -0.01],
                    moment_world_nm: [0.0; 3],
                    point_tip_m: None,
                })
            };
            let loads = Trial {
                id: String::new(),
                split: Split::Unspecified,
                modules: (0..n)
                    .map(|m| ModuleRecord {
                        position_world_m: [0.0; 3],
                        pressures_pa: [0.0; 3],
                        load: load(m),
                    })
                    .collect(),
            }
            .loads(arm.robot());
            let sol = arm
                .forward_statics(&p, &loads, &ForwardOptions::default())
                .unwrap();
            assert!(sol.converged, "synthetic trial {k}: {}", sol.termination);
            Trial {
                id: format!("t{k}"),
                split: if k % 2 == 0 {
                    Split::Train
                } else {
                    Split::Test
                },
                modules: (0..n)
                    .map(|m| ModuleRecord {
                        position_world_m: std::array::from_fn(|i| {
                            sol.tracked_world_m[m][i] + sigma_x * noise.normal()
                        }),
                        pressures_pa: std::array::from_fn(|c| p[m][c] + sigma_p * noise.normal()),
                        load: load(m),
                    })
                    .collect(),
            }
        })
        .collect();
    DataSet { rows }
}

/// Sets `key = value` in module `module` (0-based) of a spec.
fn with_module(
    spec: &RobotSpec,
    f: impl Fn(&mut softarm::description::ModuleSpec, usize),
) -> RobotSpec {
    let mut s = spec.clone();
    for (i, m) in s.modules.iter_mut().enumerate() {
        f(m, i);
    }
    s
}

/// The Jacobian of the identification residuals against central differences of the residuals
/// (each evaluation runs the solvers: inverse statics with the kinematic inverse, or forward
/// statics to 1e-13 of the force scale).
fn check_jacobian(spec: &RobotSpec, data: &DataSet, fit: &str, objective: Objective, tol: f64) {
    let train: Vec<usize> = (0..data.rows.len()).collect();
    let requests = ParameterRequest::parse_list(fit).unwrap();
    let options = IdentifyOptions {
        objective,
        ..IdentifyOptions::default()
    };
    let mut problem = IdentificationProblem::new(spec, data, &train, &requests, &options).unwrap();
    let x0: Vec<f64> = problem.parameters().iter().map(|p| p.start).collect();
    let names: Vec<String> = problem
        .parameters()
        .iter()
        .map(|p| p.name.clone())
        .collect();
    let (_, jac) = problem.residuals_and_jacobian(&x0).unwrap();
    for i in 0..x0.len() {
        let h = 1e-4 * x0[i].abs().max(1.0);
        let mut at = |d: f64| {
            let mut x = x0.clone();
            x[i] += d;
            problem.residuals(&x).unwrap()
        };
        // Fourth-order central difference.
        let fd = (at(-2.0 * h) - at(2.0 * h) + (at(h) - at(-h)) * 8.0) / (12.0 * h);
        let col = jac.column(i);
        let scale = col.amax();
        assert!(scale > 0.0, "{}: zero column", names[i]);
        let err = (col - &fd).amax();
        assert!(
            err <= tol * scale,
            "{objective:?} {}: |J − FD| = {err:e}, column scale {scale:e}\nJ  = {}\nFD = {}",
            names[i],
            col.transpose(),
            fd.transpose()
        );
    }
}

#[test]
fn jacobians_agree_with_finite_differences_two_modules() {
    let spec = spec_of(CLOSED_2);
    let data = synthetic(&spec, 6, 12e3, 0.0, 0.0, 1);
    // Perturb the start so that residuals are not zero.
    let start = with_module(&spec, |m, i| {
        m.youngs_modulus_kpa *= 1.1 + 0.05 * i as f64;
        m.twist_deg += 3.0;
    });
    let fit = "youngs_modulus_kpa@1,youngs_modulus_kpa@2,twist_deg@1,twist_deg@2,\
               tracked_point_mm.x@2,tip_body.1.mass_g@1,tip_body.1.offset_mm.y@1,mass_g@2,\
               length_mm@2,chamber_triad.braid_angle_deg@1,chamber_triad.axis_radius_mm@2";
    check_jacobian(&start, &data, fit, Objective::Pressure, 1e-6);
    check_jacobian(&start, &data, fit, Objective::Position, 1e-6);
}

#[test]
fn jacobians_agree_with_finite_differences_chord_module() {
    let spec = builtin_spec("stiff-flop-module");
    let data = synthetic(&spec, 4, 60e3, 0.0, 0.0, 2);
    let start = with_module(&spec, |m, _| m.youngs_modulus_kpa = 150.0);
    let fit = "youngs_modulus_kpa,twist_deg,tracked_point_mm.x,tracked_point_mm.y,density_kg_m3,\
               chamber.inner_radius_mm";
    check_jacobian(&start, &data, fit, Objective::Pressure, 1e-6);
    check_jacobian(&start, &data, fit, Objective::Position, 1e-6);
}

/// Fits `fit` from `start` to data made with `truth`; every parameter must come back within
/// 3 standard errors (and the standard errors must be small enough to mean something).
fn recovers(
    start: &RobotSpec,
    data: &DataSet,
    fit: &str,
    objective: Objective,
    truth_values: &[f64],
    max_rel_std: f64,
) {
    let train = train_indices(data, &TrainSelection::All).unwrap();
    let requests = ParameterRequest::parse_list(fit).unwrap();
    let result = identify(
        start,
        data,
        &train,
        &requests,
        &IdentifyOptions {
            objective,
            ..IdentifyOptions::default()
        },
    )
    .unwrap();
    assert!(result.converged(), "{objective:?}: {}", result.termination);
    assert!(
        result.rms < result.start_rms,
        "{objective:?}: no improvement"
    );
    // One forward solve per train trial at the start and at each point the solver tries (at most
    // one per step); an accepted point gets its Jacobian from that solve. Solving it again for
    // the Jacobian would add one solve per trial and accepted step (jacobian_evaluations − 1),
    // more than this bound allows once two steps are accepted.
    let (n, steps) = (train.len(), result.iterations);
    match objective {
        Objective::Position => {
            assert!(
                result.jacobian_evaluations >= 3,
                "fewer than two accepted steps: {result:?}"
            );
            assert!(
                result.forward_solves <= n * (1 + steps),
                "{} forward solves for {n} trials and {steps} steps ({} accepted)",
                result.forward_solves,
                result.jacobian_evaluations - 1
            );
        }
        Objective::Pressure => assert_eq!(result.forward_solves, 0),
    }
    for (p, &t) in result.parameters.iter().zip(truth_values) {
        assert!(
            p.std_error.is_finite() && p.std_error > 0.0,
            "{}: σ {}",
            p.name,
            p.std_error
        );
        assert!(
            p.std_error <= max_rel_std * t.abs().max(1.0),
            "{objective:?} {}: σ = {} too large to test anything",
            p.name,
            p.std_error
        );
        assert!(
            (p.value - t).abs() <= 3.0 * p.std_error,
            "{objective:?} {}: fitted {} ± {}, true {t} (start {})",
            p.name,
            p.value,
            p.std_error,
            p.start
        );
        assert!(
            (p.start - t).abs() > 5.0 * p.std_error,
            "{objective:?} {}: the start {} is already within 5σ (σ = {}) of the truth {t}",
            p.name,
            p.start,
            p.std_error
        );
    }
}

#[test]
fn recovers_known_parameters_one_module_both_objectives() {
    let truth = with_module(&builtin_spec("stiff-flop-module"), |m, _| {
        m.youngs_modulus_kpa = 165.0;
        m.twist_deg = -4.0;
        m.tracked_point_mm = Some([0.8, 14.5, 0.0]);
    });
    let start = with_module(&truth, |m, _| {
        m.youngs_modulus_kpa = 120.0;
        m.twist_deg = 0.0;
        m.tracked_point_mm = Some([0.0, 14.5, 0.0]);
    });
    let fit = "youngs_modulus_kpa,twist_deg,tracked_point_mm.x";
    let values = [165.0, -4.0, 0.8];
    // Pressure objective: noise on the measured pressures (0.5 kPa).
    let data = synthetic(&truth, 12, 80e3, 500.0, 0.0, 11);
    recovers(&start, &data, fit, Objective::Pressure, &values, 0.2);
    // Position objective: noise on the measured positions (0.1 mm).
    let data = synthetic(&truth, 12, 80e3, 0.0, 1e-4, 12);
    recovers(&start, &data, fit, Objective::Position, &values, 0.2);
}

#[test]
fn recovers_known_parameters_two_modules_both_objectives() {
    let truth = with_module(&spec_of(CLOSED_2), |m, i| {
        m.youngs_modulus_kpa = [48.0, 36.0][i];
    });
    let start = with_module(&truth, |m, _| m.youngs_modulus_kpa = 28.0);
    let truth_twist = -31.2 + 12.0;
    let truth = {
        let mut t = truth;
        t.modules[0].twist_deg = truth_twist;
        t
    };
    let fit = "youngs_modulus_kpa@each,twist_deg@1";
    let values = [48.0, 36.0, truth_twist];
    // 15 trials: the identification size of the speed target (README, Speed).
    let data = synthetic(&truth, 15, 12e3, 100.0, 0.0, 21);
    recovers(&start, &data, fit, Objective::Pressure, &values, 0.2);
    let data = synthetic(&truth, 15, 12e3, 0.0, 5e-5, 22);
    recovers(&start, &data, fit, Objective::Position, &values, 0.2);
}

/// A parameter point where the model cannot be evaluated is a typed error: an invalid
/// description names the field, a trial the solver could not solve names the trial.
#[test]
fn evaluation_errors_are_typed() {
    let spec = builtin_spec("stiff-flop-module");
    let data = small_data();
    let train: Vec<usize> = (0..data.rows.len()).collect();
    for objective in [Objective::Pressure, Objective::Position] {
        let options = IdentifyOptions {
            objective,
            ..IdentifyOptions::default()
        };
        let requests = ParameterRequest::parse_list("youngs_modulus_kpa").unwrap();
        let mut problem =
            IdentificationProblem::new(&spec, &data, &train, &requests, &options).unwrap();
        let e = problem.residuals(&[-5.0]).unwrap_err();
        assert!(
            matches!(e, EvaluationError::Description(_)),
            "{objective:?}: {e:?}"
        );
        assert!(e.to_string().contains("youngs_modulus_kpa"), "{e}");
        // A module 1e-3 as long cannot reach the measured tracked points (pressure objective);
        // forward statics with one Newton iteration does not converge (position objective).
        let options = IdentifyOptions {
            forward: ForwardOptions {
                max_iterations: 1,
                ..ForwardOptions::default()
            },
            ..options
        };
        let requests = ParameterRequest::parse_list("length_mm").unwrap();
        let mut problem =
            IdentificationProblem::new(&spec, &data, &train, &requests, &options).unwrap();
        let length = match objective {
            Objective::Pressure => 0.044,
            Objective::Position => 44.0,
        };
        match problem.residuals(&[length]) {
            Err(EvaluationError::Trial { trial, solver, .. }) => {
                assert_eq!(trial, data.rows[0].id);
                let want = match objective {
                    Objective::Pressure => "inverse statics",
                    Objective::Position => "forward statics",
                };
                assert_eq!(solver, want);
            }
            other => panic!("{objective:?}: {other:?}"),
        }
    }
}

fn small_data() -> DataSet {
    synthetic(&builtin_spec("stiff-flop-module"), 3, 40e3, 0.0, 0.0, 5)
}

fn identify_err(spec: &RobotSpec, data: &DataSet, fit: &str) -> IdentificationError {
    let train: Vec<usize> = (0..data.rows.len()).collect();
    let requests = match ParameterRequest::parse_list(fit) {
        Ok(r) => r,
        Err(e) => return e,
    };
    match identify(spec, data, &train, &requests, &IdentifyOptions::default()) {
        Ok(r) => panic!("expected an error for {fit:?}, got {:?}", r.termination),
        Err(e) => e,
    }
}

#[test]
fn bad_input_gives_clear_errors() {
    let spec = builtin_spec("stiff-flop-module");
    let data = small_data();
    let msg = |e: IdentificationError| e.to_string();

    // Empty data set.
    let empty = DataSet::default();
    let e = identify(
        &spec,
        &empty,
        &[],
        &ParameterRequest::parse_list("youngs_modulus_kpa").unwrap(),
        &IdentifyOptions::default(),
    )
    .unwrap_err();
    assert!(matches!(e, IdentificationError::EmptyData), "{e}");
    assert!(matches!(
        train_indices(&empty, &TrainSelection::All),
        Err(IdentificationError::EmptyData)
    ));

    // A trial with a missing module (a one-module trial for a two-module robot).
    let two = spec_of(CLOSED_2);
    let e = identify_err(&two, &data, "youngs_modulus_kpa");
    assert!(matches!(e, IdentificationError::ModuleCount { .. }), "{e}");
    assert!(msg(e).contains("trial \"t0\" gives 1 module(s), the robot has 2"));

    // Unknown field: the message lists the numeric fields.
    let m = msg(identify_err(&spec, &data, "youngs_modulus"));
    assert!(
        m.contains("no field `youngs_modulus`") && m.contains("youngs_modulus_kpa"),
        "{m}"
    );
    // Not numeric.
    let m = msg(identify_err(&spec, &data, "chamber.1.channel"));
    assert!(m.contains("integer setting"), "{m}");
    let m = msg(identify_err(&spec, &data, "notes"));
    assert!(m.contains("not numeric"), "{m}");
    let m = msg(identify_err(&spec, &data, "tracked_point_mm"));
    assert!(m.contains("is a vector"), "{m}");
    // A mass key the description does not use.
    let m = msg(identify_err(&spec, &data, "mass_g"));
    assert!(m.contains("gives the mass as `density_kg_m3`"), "{m}");
    // A module that does not exist; a bad scope.
    let m = msg(identify_err(&spec, &data, "twist_deg@2"));
    assert!(m.contains("the robot has 1 module(s)"), "{m}");
    let m = msg(identify_err(&spec, &data, "twist_deg@zero"));
    assert!(m.contains("neither a module number"), "{m}");
    // Shared value over chambers that differ.
    let m = msg(identify_err(&spec, &data, "chamber.angle_deg"));
    assert!(m.contains("different values"), "{m}");
    // Bounds that exclude the start value; malformed bounds.
    let e = identify_err(&spec, &data, "youngs_modulus_kpa=150:200");
    assert!(
        matches!(e, IdentificationError::BoundsExcludeStart { start, .. } if start == 120.0),
        "{e}"
    );
    let m = msg(identify_err(&spec, &data, "youngs_modulus_kpa=200:150"));
    assert!(m.contains("not below the upper bound"), "{m}");
    let m = msg(identify_err(&spec, &data, "youngs_modulus_kpa=a:b"));
    assert!(m.contains("is not a number"), "{m}");
    // The same field twice; no field at all.
    let m = msg(identify_err(&spec, &data, "twist_deg,twist_deg@1"));
    assert!(m.contains("already covers"), "{m}");
    assert!(matches!(
        identify_err(&spec, &data, " , "),
        IdentificationError::NoParameters
    ));
    // A field without influence on the residuals.
    let m = msg(identify_err(&spec, &data, "max_pressure_kpa"));
    assert!(m.contains("does not change the residuals"), "{m}");
    // Unknown train trial.
    assert!(matches!(
        train_indices(&data, &TrainSelection::Trials(vec!["nope".into()])),
        Err(IdentificationError::UnknownTrial(_))
    ));
}

#[test]
fn a_fit_that_cannot_converge_says_so() {
    let truth = with_module(&builtin_spec("stiff-flop-module"), |m, _| {
        m.youngs_modulus_kpa = 165.0
    });
    let data = synthetic(&truth, 4, 60e3, 300.0, 0.0, 9);
    let start = builtin_spec("stiff-flop-module");
    let train: Vec<usize> = (0..data.rows.len()).collect();
    let mut options = IdentifyOptions::default();
    options.lm.max_iterations = 1;
    let r = identify(
        &start,
        &data,
        &train,
        &ParameterRequest::parse_list("youngs_modulus_kpa,twist_deg").unwrap(),
        &options,
    )
    .unwrap();
    assert_eq!(r.termination, LmTermination::MaxIterations);
    assert!(!r.converged());
}

#[test]
fn the_fitted_description_holds_the_fitted_values_and_bounds_hold() {
    let truth = with_module(&builtin_spec("stiff-flop-module"), |m, _| {
        m.youngs_modulus_kpa = 165.0
    });
    let data = synthetic(&truth, 6, 60e3, 0.0, 0.0, 3);
    let start = builtin_spec("stiff-flop-module");
    let train: Vec<usize> = (0..data.rows.len()).collect();
    // The truth (165) lies above the upper bound: the fit stops on the bound.
    let r = identify(
        &start,
        &data,
        &train,
        &ParameterRequest::parse_list("youngs_modulus_kpa=100:150").unwrap(),
        &IdentifyOptions::default(),
    )
    .unwrap();
    assert!(r.converged(), "{}", r.termination);
    assert_eq!(r.parameters[0].value, 150.0);
    assert!(r.parameters[0].at_bound);
    assert_eq!(r.spec.modules[0].youngs_modulus_kpa, 150.0);
    // Noise-free data, unbounded: the fit is exact.
    let r = identify(
        &start,
        &data,
        &train,
        &ParameterRequest::parse_list("youngs_modulus_kpa").unwrap(),
        &IdentifyOptions::default(),
    )
    .unwrap();
    assert!(
        (r.parameters[0].value - 165.0).abs() < 1e-6,
        "{}",
        r.parameters[0].value
    );
    assert!(r.rms < 1e-6, "{}", r.rms);
}

/// A Mooney–Rivlin material (`material = { model = "mooney-rivlin", … }`): its C01 (acting in
/// the chamber walls) is identifiable through the field path `material.c01_kpa`, with the
/// Jacobian checked against finite differences for both objectives.
#[test]
fn jacobians_agree_with_finite_differences_mooney_rivlin_material() {
    let mooney = |c01_kpa: f64| {
        with_module(&spec_of(CLOSED_2), |m, _| {
            m.material = Some(softarm::description::MaterialSpec {
                model: softarm::description::MaterialModel::MooneyRivlin,
                c2_kpa: 0.0,
                c3_kpa: 0.0,
                c01_kpa,
            })
        })
    };
    let data = synthetic(&mooney(1.5), 6, 20e3, 0.0, 0.0, 3);
    let start = with_module(&mooney(1.0), |m, _| m.youngs_modulus_kpa *= 1.05);
    for objective in [Objective::Pressure, Objective::Position] {
        check_jacobian(
            &start,
            &data,
            "material.c01_kpa,youngs_modulus_kpa",
            objective,
            1e-6,
        );
    }
}

/// A Yeoh body (`material = { model = "yeoh", … }`): its C2 is identifiable through the generic
/// field path `material.c2_kpa`, with the Jacobian checked against finite differences.
#[test]
fn jacobians_agree_with_finite_differences_yeoh_material() {
    let yeoh = |c2_kpa: f64| {
        with_module(&spec_of(CLOSED_2), |m, _| {
            m.material = Some(softarm::description::MaterialSpec {
                model: softarm::description::MaterialModel::Yeoh,
                c2_kpa,
                c3_kpa: 0.5,
                c01_kpa: 0.0,
            })
        })
    };
    let data = synthetic(&yeoh(6.0), 6, 20e3, 0.0, 0.0, 3);
    let start = with_module(&yeoh(9.0), |m, _| m.youngs_modulus_kpa *= 1.05);
    let fit = "material.c2_kpa,material.c3_kpa@1,youngs_modulus_kpa";
    check_jacobian(&start, &data, fit, Objective::Pressure, 1e-6);
    // C3 moves the tracked points by ∼1e-6 m/kPa at these strains: its position column is at the
    // finite differences' noise floor through forward statics (2e-5 of the column), so the
    // position objective is checked on C2 and E.
    check_jacobian(
        &start,
        &data,
        "material.c2_kpa,youngs_modulus_kpa",
        Objective::Position,
        1e-6,
    );
}
