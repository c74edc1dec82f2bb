//! The stiffness of forward statics formed blockwise along the chain (module Hessians on the
//! diagonal, the load stiffness as products of per-module factors) against the Hessian of the total
//! potential Π by second-order dual numbers through the whole chain; and the smallest eigenvalue
//! of long arms (inertia bisection) against the dense eigen-solver.

use nalgebra::{DMatrix, SVector};
use num_dual::Dual2SVec64;
use softarm::loads::{Loads, PointForce, TipMoment};
use softarm::math::Vec3;
use softarm::statics::{Arm, ForwardOptions};
use softarm::Robot;

/// A fixed pseudo-random sequence in [0, 1) (linear congruential), so the cases are reproducible.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// A closed-section arm of `n` modules with random lengths, masses, twists and tip bodies, gravity
/// in a random direction.
fn random_arm(n: usize, rng: &mut Lcg) -> Arm {
    let g = [rng.range(-5.0, 5.0), -9.81, rng.range(-5.0, 5.0)];
    let mut text = format!("name = \"chain-{n}\"\ngravity_m_s2 = {g:?}\nsection = \"closed\"\n");
    for _ in 0..n {
        text += &format!(
            "\n[[module]]\nlength_mm = {:?}\nouter_radius_mm = 14.1\npassage_radius_mm = 2.5\n\
             youngs_modulus_kpa = 17.324\nmass_g = {:?}\ntwist_deg = {:?}\n\
             [module.chamber_triad]\naxis_radius_mm = 8.0\ninner_radius_mm = 2.0\n\
             outer_radius_mm = 3.0\nbraid_angle_deg = 89.9\n\
             [[module.tip_body]]\nmass_g = {:?}\noffset_mm = {:?}\n",
            rng.range(18.0, 26.0),
            rng.range(2.0, 8.0),
            rng.range(-60.0, 60.0),
            rng.range(0.5, 4.0),
            [
                rng.range(-3.0, 3.0),
                rng.range(0.0, 5.0),
                rng.range(-3.0, 3.0)
            ],
        );
    }
    Arm::from_description(Robot::from_toml_str(&text, "chain test").unwrap()).unwrap()
}

/// A random pose: θ ∈ [0, 0.5] rad, φ ∈ [−π, π), λ ∈ [0.95, 1.2] per module.
fn random_pose(arm: &Arm, rng: &mut Lcg) -> Vec<Vec3<f64>> {
    arm.robot()
        .modules()
        .iter()
        .map(|m| {
            let (theta, phi) = (
                rng.range(0.0, 0.5),
                rng.range(-std::f64::consts::PI, std::f64::consts::PI),
            );
            let l = rng.range(0.95, 1.2) * m.length_m();
            Vec3::new(theta * phi.cos(), theta * phi.sin(), l)
        })
        .collect()
}

/// Point forces at random points of random modules' tip frames (a potential load, so the residual
/// Jacobian is the Hessian of Π).
fn random_forces(n: usize, rng: &mut Lcg) -> Loads {
    let forces = (0..n.min(3))
        .map(|_| PointForce {
            module: ((rng.next() * n as f64) as usize).min(n - 1),
            point_tip_m: [
                rng.range(-0.01, 0.01),
                rng.range(-0.01, 0.01),
                rng.range(-0.005, 0.005),
            ],
            force_world_n: [
                rng.range(-0.05, 0.05),
                rng.range(-0.05, 0.05),
                rng.range(-0.05, 0.05),
            ],
        })
        .collect();
    Loads {
        forces,
        moments: vec![],
    }
}

/// The Hessian of Π through the whole chain: for each pair of modules (a, b) their six
/// coordinates as one second-order dual vector, every other module's held fixed.
fn ad_hessian(arm: &Arm, qs: &[Vec3<f64>], p: &[[f64; 3]], loads: &Loads) -> DMatrix<f64> {
    let n = qs.len();
    let mut h = DMatrix::zeros(3 * n, 3 * n);
    for a in 0..n {
        for b in a..n {
            let x = SVector::<f64, 6>::from_fn(|i, _| if i < 3 { qs[a][i] } else { qs[b][i - 3] });
            let (_, _, hab) = num_dual::hessian(
                |x: SVector<Dual2SVec64<6>, 6>| {
                    let lifted: Vec<Vec3<Dual2SVec64<6>>> = qs
                        .iter()
                        .enumerate()
                        .map(|(k, q)| {
                            if k == a {
                                Vec3::new(x[0], x[1], x[2])
                            } else if k == b {
                                Vec3::new(x[3], x[4], x[5])
                            } else {
                                q.map(Dual2SVec64::from)
                            }
                        })
                        .collect();
                    arm.potential(&lifted, p, loads)
                },
                &x,
            );
            let (ia, ib) = if a == b { (0, 0) } else { (0, 3) };
            for i in 0..3 {
                for j in 0..3 {
                    h[(3 * a + i, 3 * b + j)] = hab[(ia + i, ib + j)];
                    h[(3 * b + j, 3 * a + i)] = hab[(ib + j, ia + i)];
                }
            }
        }
    }
    h
}

#[test]
fn the_blockwise_stiffness_equals_the_ad_hessian_of_the_potential() {
    let mut rng = Lcg(20261215);
    for n in 1..=8 {
        let arm = random_arm(n, &mut rng);
        for _ in 0..3 {
            let qs = random_pose(&arm, &mut rng);
            let p: Vec<[f64; 3]> = (0..n)
                .map(|_| std::array::from_fn(|_| rng.range(0.0, 20e3)))
                .collect();
            let loads = random_forces(n, &mut rng);
            let blockwise = arm.residual_jacobian(&qs, &p, &loads);
            let reference = ad_hessian(&arm, &qs, &p, &loads);
            let scale = reference.amax();
            let error = (&blockwise - &reference).amax();
            assert!(
                error <= 1e-10 * scale,
                "{n} modules: max |K − H| = {error:e}, relative {:e}",
                error / scale
            );
        }
    }
}

/// Both forms of the symmetric part: point forces only (the stiffness is then symmetric) and with
/// a tip moment (not a potential load: the stiffness is not symmetric).
#[test]
fn the_smallest_eigenvalue_of_long_arms_equals_the_dense_one() {
    let mut rng = Lcg(7);
    for (n, with_moment) in [
        (4, false),
        (4, true),
        (6, false),
        (8, true),
        (12, false),
        (12, true),
    ] {
        let arm = random_arm(n, &mut rng);
        let p: Vec<[f64; 3]> = (0..n)
            .map(|_| std::array::from_fn(|_| rng.range(0.0, 8e3)))
            .collect();
        let mut loads = random_forces(n, &mut rng);
        if with_moment {
            loads.moments.push(TipMoment {
                module: n / 2,
                moment_world_nm: [1e-3, 2e-4, -5e-4],
            });
        }
        let sol = arm
            .forward_statics(&p, &loads, &ForwardOptions::default())
            .unwrap();
        assert!(sol.converged, "{n} modules: {}", sol.termination);
        let qs: Vec<Vec3<f64>> = sol.q.iter().map(|q| Vec3::from(*q)).collect();
        let dense = arm.min_stiffness_eigenvalue(&arm.residual_jacobian(&qs, &p, &loads));
        // The bisection resolves the eigenvalue to a few ulps of the matrix norm, as the dense
        // solver does; the stiffness scale of these arms is ~1e2 N/m.
        assert!(
            (sol.min_eigenvalue - dense).abs() <= 1e-12 * dense.abs().max(1.0),
            "{n} modules: {} vs dense {dense}",
            sol.min_eigenvalue
        );
    }
}
