//! Forward statics from the straight pose over the whole pressure box `[0, max_pressure_kpa]³` per
//! module, on both built-in robots and on a closed-section two-module arm (with and without
//! gravity): every solve converges, with a round trip `inverse(forward(p)) = p` to 1e-9 of the
//! largest pressure, or stops at the boundary of the model's domain naming the condition — and
//! then continuation along the ray `t·p` from the straight pose stops before `t = 1` too, so the
//! cold start missed no equilibrium that the branch from the straight pose reaches.
//!
//! The iteration histogram over a deterministic grid of the box is the example
//! `forward_convergence` (README, "Forward statics over the pressure box").

use std::cell::RefCell;
use std::collections::BTreeMap;

use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};
use softarm::loads::Loads;
use softarm::math::Vec3;
use softarm::statics::{Arm, ForwardOptions, ForwardSolution, Termination};
use softarm::Robot;

#[path = "../examples/common/closed_chain.rs"]
mod closed_chain;

/// The robots of the property: name and description text.
fn robots() -> Vec<(&'static str, String)> {
    let closed = closed_chain::closed_chain_toml(2);
    let weightless = closed.replace(
        "gravity_m_s2 = [0.0, -9.81, 0.0]",
        "gravity_m_s2 = [0.0, 0.0, 0.0]",
    );
    assert_ne!(closed, weightless);
    vec![
        (
            "stiff-flop-2016",
            softarm::builtin_toml("stiff-flop-2016")
                .unwrap()
                .to_string(),
        ),
        (
            "stiff-flop-module",
            softarm::builtin_toml("stiff-flop-module")
                .unwrap()
                .to_string(),
        ),
        ("closed-chain-2 (gravity)", closed),
        ("closed-chain-2 (no gravity)", weightless),
    ]
}

fn q_vecs(sol: &ForwardSolution) -> Vec<Vec3<f64>> {
    sol.q.iter().map(|q| Vec3::from(*q)).collect()
}

/// Continuation along `t·p` from the straight pose in `steps` equal steps, each warm-started at
/// the last: the largest `t` reached.
fn continuation(arm: &Arm, p: &[[f64; 3]], steps: usize) -> f64 {
    let mut start = None;
    let mut reached = 0.0;
    for s in 1..=steps {
        let t = s as f64 / steps as f64;
        let pt: Vec<[f64; 3]> = p.iter().map(|c| c.map(|x| x * t)).collect();
        let options = ForwardOptions {
            start: start.take(),
            ..ForwardOptions::default()
        };
        match arm.forward_statics(&pt, &Loads::none(), &options) {
            Ok(sol) if sol.converged => {
                reached = t;
                start = Some(sol.q);
            }
            _ => break,
        }
    }
    reached
}

/// One pressure set: converged with the round trip, or an honest stop at the domain's boundary.
fn check_one(
    arm: &Arm,
    p: &[[f64; 3]],
    max_pa: f64,
    tally: &RefCell<BTreeMap<String, usize>>,
) -> Result<(), TestCaseError> {
    let none = Loads::none();
    let options = ForwardOptions::default();
    let sol = arm
        .forward_statics(p, &none, &options)
        .map_err(|e| TestCaseError::fail(format!("p = {p:?}: unexpected error {e}")))?;
    let qs = q_vecs(&sol);
    for (n, q) in qs.iter().enumerate() {
        prop_assert!(arm.check_module(n, q).is_ok(), "iterate left the domain");
    }
    if sol.converged {
        prop_assert!(sol.domain_limit.is_none());
        let tol = options.tolerance
            * arm
                .robot()
                .modules()
                .iter()
                .map(|m| m.youngs_modulus_pa() * m.section().area_m2())
                .fold(0.0, f64::max);
        let r = arm.residual(&qs, p, &none).amax();
        prop_assert!(r <= tol, "converged with residual {r:e} > {tol:e}");
        // The pressures back from the converged configuration: 1e-9 of the box (0.1 mPa at
        // 100 kPa).
        let inv = arm
            .inverse_statics_q(&qs, &none)
            .map_err(|e| TestCaseError::fail(format!("inverse at the solution: {e}")))?;
        for (n, (m, pn)) in inv.modules.iter().zip(p).enumerate() {
            for k in 0..3 {
                let d = (m.pressures_pa[k] - pn[k]).abs();
                prop_assert!(
                    d <= 1e-9 * max_pa,
                    "module {} channel {}: {} Pa back for {} Pa (|Δ| = {d:e} Pa)",
                    n + 1,
                    k + 1,
                    m.pressures_pa[k],
                    pn[k]
                );
            }
        }
        *tally
            .borrow_mut()
            .entry(format!("converged in {:2} iterations", sol.iterations))
            .or_default() += 1;
        return Ok(());
    }
    // Not converged: the only admissible reason is the domain, named with its module.
    prop_assert_eq!(sol.termination, Termination::DomainBoundary, "p = {:?}", p);
    let Some(limit) = &sol.domain_limit else {
        return Err(TestCaseError::fail(format!(
            "p = {p:?}: stopped at the domain boundary without naming the condition"
        )));
    };
    let module = limit
        .module
        .ok_or_else(|| TestCaseError::fail("domain limit without a module"))?;
    prop_assert!(sol.stop_reason().contains(&limit.to_string()));
    // The branch of equilibria from the straight pose leaves the domain before t = 1: the cold
    // start missed nothing continuation would find.
    let reached = continuation(arm, p, 8);
    prop_assert!(
        reached < 1.0,
        "p = {:?}: the cold start stopped ({}), but continuation reaches it",
        p,
        sol.stop_reason()
    );
    *tally
        .borrow_mut()
        .entry(format!(
            "{}: {} of {module}",
            sol.termination, limit.quantity
        ))
        .or_default() += 1;
    Ok(())
}

#[test]
fn forward_from_the_straight_pose_converges_over_the_pressure_box_or_names_the_domain_limit() {
    for (name, text) in robots() {
        let arm = Arm::from_description(Robot::from_toml_str(&text, name).unwrap()).unwrap();
        let maxima: Vec<f64> = arm
            .robot()
            .modules()
            .iter()
            .map(|m| m.max_pressure_pa())
            .collect();
        let max_pa = maxima.iter().copied().fold(0.0, f64::max);
        let tally = RefCell::new(BTreeMap::new());
        // The corners of the box (every channel at 0 or its maximum) and random interior sets.
        let corners: Vec<Vec<[f64; 3]>> = (0..1usize << (3 * maxima.len()))
            .map(|bits| {
                maxima
                    .iter()
                    .enumerate()
                    .map(|(n, max)| {
                        [0, 1, 2].map(|k| {
                            if bits >> (3 * n + k) & 1 == 1 {
                                *max
                            } else {
                                0.0
                            }
                        })
                    })
                    .collect()
            })
            .collect();
        for p in &corners {
            if let Err(e) = check_one(&arm, p, max_pa, &tally) {
                panic!("{name}, corner {p:?}: {e}");
            }
        }
        let strategy = maxima
            .iter()
            .map(|max| prop::array::uniform3(0.0..=*max))
            .collect::<Vec<_>>();
        let mut runner = TestRunner::new(Config {
            cases: 24,
            failure_persistence: None,
            max_shrink_iters: 32,
            ..Config::default()
        });
        if let Err(e) = runner.run(&strategy, |p| check_one(&arm, &p, max_pa, &tally)) {
            panic!("{name}: {e}");
        }
        println!("{name}: corners and 24 random pressure sets");
        for (outcome, count) in tally.borrow().iter() {
            println!("  {count:3} × {outcome}");
        }
    }
}

/// The caller's iteration limit bounds the solve: a cold start stopped by it is reported as such,
/// without a continuation run beyond it; with the default limit the same large bend
/// (`stiff-flop-2016`, module 1 bent through θ ≈ 4 rad) converges and round-trips.
#[test]
fn the_iteration_limit_is_kept_at_a_large_bend() {
    let text = softarm::builtin_toml("stiff-flop-2016").unwrap();
    let arm = Arm::from_description(Robot::from_toml_str(text, "t").unwrap()).unwrap();
    let p = [[39e3, 48e3, 46e3], [74e3, 92e3, 0.0]];
    for max_iterations in [1, 2, 3] {
        let options = ForwardOptions {
            max_iterations,
            ..ForwardOptions::default()
        };
        let sol = arm
            .forward_statics(&p, &Loads::default(), &options)
            .unwrap();
        assert!(!sol.converged);
        assert_eq!(sol.termination, Termination::MaxIterations);
        assert!(sol.iterations <= max_iterations, "{}", sol.iterations);
    }
    let sol = arm
        .forward_statics(&p, &Loads::default(), &ForwardOptions::default())
        .unwrap();
    assert!(sol.converged, "{}", sol.stop_reason());
    let theta = sol.arcs[0].kappa_per_m * sol.arcs[0].length_m;
    assert!(
        (3.5..2.0 * std::f64::consts::PI).contains(&theta),
        "θ = {theta}"
    );
    let back = arm
        .inverse_statics_q(&q_vecs(&sol), &Loads::default())
        .unwrap();
    for (m, pf) in back.modules.iter().zip(&p) {
        for c in 0..3 {
            let pb = m.pressures_pa[c];
            assert!((pb - pf[c]).abs() <= 1e-9 * 92e3, "{pb} vs {pf:?}");
        }
    }
}
