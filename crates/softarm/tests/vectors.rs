//! Conformance with the reference cases of `../shared/vectors/public.json` (MODEL.md §9), computed
//! by an independent implementation of MODEL.md. Compared at 1e-9 relative (absolute 1e-12 of the
//! quantity's natural scale for values that are zero), as the file prescribes.

use nalgebra::DMatrix;
use serde_json::Value;
use softarm::kinematics::chamber_length;
use softarm::loads::Loads;
use softarm::math::Vec3;
use softarm::statics::{Arm, ForwardOptions};
use softarm::Robot;

const REL: f64 = 1e-9;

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

fn arr(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(f).collect()
}

/// The robot description of a reference arm, with the given section mode.
fn arm(vec: &Value, name: &str, section: &str) -> Arm {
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
    let robot = Robot::from_toml_str(&toml, name).unwrap();
    Arm::from_description(robot).unwrap()
}

fn close(got: f64, want: f64, scale: f64, what: &str) {
    let tol = REL * want.abs().max(1e-3 * scale);
    assert!(
        (got - want).abs() <= tol,
        "{what}: got {got:e}, want {want:e} (|Δ| = {:e} > {tol:e})",
        (got - want).abs()
    );
}

fn case_q(m: &Value) -> Vec3<f64> {
    let th = arr(&m["Theta"]);
    Vec3::new(th[0], th[1], f(&m["l"]))
}

fn modes(case: &Value) -> Vec<(&'static str, &'static str)> {
    // (section mode, key of W_S): the chord section always; the closed section where the case has it.
    let mut v = vec![("chord", "W_S_exact")];
    if case["modules"][0].get("W_S_closed").is_some() {
        v.push(("closed", "W_S_closed"));
    }
    v
}

#[test]
fn module_energies_volumes_and_chamber_lengths() {
    let vec = vectors();
    let mut checked = 0;
    for case in vec["cases"].as_array().unwrap() {
        let name = case["arm"].as_str().unwrap();
        for (mode, key) in modes(case) {
            let arm = arm(&vec, name, mode);
            for (n, m) in case["modules"].as_array().unwrap().iter().enumerate() {
                let q = case_q(m);
                let e = arm.module_energies(n, &q).unwrap();
                let tag = format!("{} {} module {} ({mode})", name, case["name"], n + 1);
                let lengths = arr(&m["q"]);
                let module = &arm.robot().modules()[n];
                for j in 0..3 {
                    close(
                        chamber_length(&q, &module.chambers()[j]),
                        lengths[j],
                        module.length_m(),
                        &format!("{tag} l_{j}"),
                    );
                    close(
                        e.stretches[j],
                        arr(&m["lambda_chamber"])[j],
                        1.0,
                        &format!("{tag} λ_{j}"),
                    );
                    let wscale = module.youngs_modulus_pa()
                        * module.length_m()
                        * module.chambers()[j].outer_radius_m().powi(2);
                    close(
                        e.w_c_j[j],
                        arr(&m["W_C"])[j],
                        wscale,
                        &format!("{tag} W_C{j}"),
                    );
                    close(
                        e.v_c_m3[j],
                        arr(&m["v_C"])[j],
                        0.0,
                        &format!("{tag} v_C{j}"),
                    );
                    close(
                        e.dvc_dl_m2[j],
                        arr(&m["dvC_dl"])[j],
                        0.0,
                        &format!("{tag} dv_C/dl{j}"),
                    );
                }
                let wscale =
                    module.youngs_modulus_pa() * module.length_m() * module.section().area_m2();
                close(e.w_s_j, f(&m[key]), wscale, &format!("{tag} {key}"));
                checked += 1;
            }
        }
    }
    assert!(checked >= 20, "only {checked} module cases");
}

fn case_qs(case: &Value) -> Vec<Vec3<f64>> {
    case["modules"]
        .as_array()
        .unwrap()
        .iter()
        .map(case_q)
        .collect()
}

fn triples(v: &Value) -> Vec<[f64; 3]> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|t| {
            let a = arr(t);
            [a[0], a[1], a[2]]
        })
        .collect()
}

#[test]
fn loads_potential_and_inverse_statics() {
    let vec = vectors();
    let mut checked = 0;
    for case in vec["cases"].as_array().unwrap() {
        let Some(tips) = case["input"].get("world_tip_positions") else {
            continue;
        };
        let name = case["arm"].as_str().unwrap();
        let mode = if case["mode"] == "exact" {
            "chord"
        } else {
            "closed"
        };
        let mut runs = vec![(mode, &case["pressures"])];
        if let Some(p) = case.get("pressures_exact_section") {
            runs.push(("chord", p));
        }
        for (mode, want) in runs {
            let arm = arm(&vec, name, mode);
            let qs = case_qs(case);
            close(
                arm.loads_potential(&qs, &Loads::none()),
                f(&case["potential_loads"]),
                0.0,
                "V",
            );
            let sol = arm.inverse_statics(&triples(tips), &Loads::none()).unwrap();
            for (n, (m, w)) in sol.modules.iter().zip(triples(want)).enumerate() {
                let q = Vec3::from(m.q);
                assert!(
                    (q - qs[n]).norm() <= 1e-12,
                    "{} q of module {}: {q} vs {}",
                    case["name"],
                    n + 1,
                    qs[n]
                );
                for k in 0..3 {
                    let scale = w.iter().fold(0.0f64, |a, b| a.max(b.abs()));
                    close(
                        m.pressures_pa[k],
                        w[k],
                        scale,
                        &format!("{name} {} ({mode}) p{}{}", case["name"], n + 1, k + 1),
                    );
                }
            }
            checked += 1;
        }
    }
    assert!(checked >= 9, "only {checked} inverse cases");
}

/// Hessian of Π at the case's pose and pressures, in chamber-length coordinates (the file's q).
#[test]
fn hessian_eigenvalues_in_chamber_length_coordinates() {
    let vec = vectors();
    let mut checked = 0;
    for case in vec["cases"].as_array().unwrap() {
        let name = case["arm"].as_str().unwrap();
        let mode = if case["mode"] == "exact" {
            "chord"
        } else {
            "closed"
        };
        let arm = arm(&vec, name, mode);
        let (qs, p) = match case["input"].get("pressures") {
            Some(p) => {
                let qs = case["forward"]["q"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .enumerate()
                    .map(|(n, l)| arm.channel_map(n).1 * Vec3::from_vec(arr(l)))
                    .collect::<Vec<_>>();
                (qs, triples(p))
            }
            None => (case_qs(case), triples(&case["pressures"])),
        };
        let k = arm.residual_jacobian(&qs, &p, &Loads::none());
        let n = qs.len();
        let mut ginv = DMatrix::zeros(3 * n, 3 * n);
        for m in 0..n {
            ginv.fixed_view_mut::<3, 3>(3 * m, 3 * m)
                .copy_from(&arm.channel_map(m).1);
        }
        let kl = ginv.transpose() * k * &ginv;
        assert!(
            (&kl - kl.transpose()).amax() <= 1e-12 * kl.amax(),
            "Hessian not symmetric"
        );
        let mut eig: Vec<f64> = kl.symmetric_eigenvalues().iter().copied().collect();
        eig.sort_by(f64::total_cmp);
        let want = arr(&case["hessian_eigs"]);
        for (g, w) in eig.iter().zip(&want) {
            // The reference Hessian is a finite-difference one (its asymmetry is ~1e-11 relative).
            assert!(
                (g - w).abs() <= 1e-8 * want[want.len() - 1],
                "{name} {}: eig {g} vs {w}",
                case["name"]
            );
        }
        assert!(
            (arm.min_stiffness_eigenvalue(&arm.residual_jacobian(&qs, &p, &Loads::none()))
                - want[0])
                .abs()
                <= 1e-8 * want[5]
        );
        checked += 1;
    }
    assert_eq!(checked, 10);
}

#[test]
fn forward_statics_reproduces_the_reference_poses() {
    let vec = vectors();
    let mut checked = 0;
    for case in vec["cases"].as_array().unwrap() {
        let fwd = &case["forward"];
        let Some(qw) = fwd.get("q") else { continue };
        let name = case["arm"].as_str().unwrap();
        let mode = if case["mode"] == "exact" {
            "chord"
        } else {
            "closed"
        };
        let arm = arm(&vec, name, mode);
        let p = triples(
            fwd.get("input_pressures")
                .unwrap_or(&case["input"]["pressures"]),
        );
        let sol = arm
            .forward_statics(&p, &Loads::none(), &ForwardOptions::default())
            .unwrap();
        assert!(
            sol.converged,
            "{name} {}: {:?}",
            case["name"], sol.termination
        );
        for (n, (tip, want)) in sol
            .tips_world_m
            .iter()
            .zip(triples(&fwd["world_tip_positions"]))
            .enumerate()
        {
            for k in 0..3 {
                close(
                    tip[k],
                    want[k],
                    0.05,
                    &format!("{name} {} tip {} [{k}]", case["name"], n + 1),
                );
            }
            let lengths = arm.channel_map(n).0 * Vec3::from(sol.q[n]);
            let wl = arr(&qw[n]);
            for j in 0..3 {
                close(
                    lengths[j],
                    wl[j],
                    0.02,
                    &format!("{name} {} l{}{}", case["name"], n + 1, j + 1),
                );
            }
        }
        if let Some(rt) = case.get("roundtrip_pressures") {
            let qs: Vec<Vec3<f64>> = sol.q.iter().map(|q| Vec3::from(*q)).collect();
            let inv = arm.inverse_statics_q(&qs, &Loads::none()).unwrap();
            for (m, w) in inv.modules.iter().zip(triples(rt)) {
                for k in 0..3 {
                    assert!(
                        (m.pressures_pa[k] - w[k]).abs() <= 1e-6,
                        "round trip p = {} vs {}",
                        m.pressures_pa[k],
                        w[k]
                    );
                }
            }
        }
        checked += 1;
    }
    assert!(checked >= 7, "only {checked} forward cases");
}
