use softarm::loads::{Loads, TipMoment};
use softarm::statics::{Arm, ForwardOptions};
use softarm::Robot;
use std::time::Instant;

fn closed(n: usize) -> String {
    let mut s = String::from("name = \"closed-chain\"\ngravity_m_s2 = [0.0, -9.81, 0.0]\nsection = \"closed\"\n");
    for k in 0..n {
        s += &format!("\n[[module]]\nlength_mm = 20.0\nouter_radius_mm = 14.1\npassage_radius_mm = 2.5\nyoungs_modulus_kpa = 17.324\nmass_g = 1.0\ntwist_deg = {}\n[module.chamber_triad]\naxis_radius_mm = 8.0\ninner_radius_mm = 2.0\nouter_radius_mm = 3.0\nbraid_angle_deg = 89.9\n", 7.0 * k as f64);
    }
    s
}

fn time<F: FnMut() -> usize>(mut f: F) -> (f64, usize) {
    let it = f();
    let t = Instant::now();
    let mut reps = 0;
    while t.elapsed().as_secs_f64() < 0.5 { f(); reps += 1; }
    (t.elapsed().as_secs_f64() / reps as f64 * 1e6, it)
}

fn main() {
    if let Ok(n) = std::env::var("ONE") {
        let n: usize = n.parse().unwrap();
        let arm = Arm::from_description(Robot::from_toml_str(&closed(n), "b").unwrap()).unwrap();
        let p: Vec<[f64; 3]> = (0..n).map(|k| [6e3 - 50.0 * k as f64, 2e3, 4e3]).collect();
        let sol = arm.forward_statics(&p, &Loads::none(), &ForwardOptions::default()).unwrap();
        println!("{} {:?} {}", sol.iterations, sol.termination, sol.residual);
        return;
    }
    let opts = ForwardOptions::default();
    for n in [2usize, 8, 32, 64] {
        let arm = Arm::from_description(Robot::from_toml_str(&closed(n), "b").unwrap()).unwrap();
        let p: Vec<[f64; 3]> = (0..n).map(|k| [6e3 - 50.0 * k as f64, 2e3, 4e3]).collect();
        let (us, it) = time(|| arm.forward_statics(&p, &Loads::none(), &opts).unwrap().iterations);
        let sol = arm.forward_statics(&p, &Loads::none(), &opts).unwrap();
        println!("closed {n}: {us:.1} us, {it} iterations, conv {}", sol.converged);
    }
    let peer = std::fs::read_to_string("benches/peer/module.toml").unwrap();
    let arm = Arm::from_description(Robot::from_toml_str(&peer, "p").unwrap()).unwrap();
    for (deg, mz) in [(10, 4.68e-3), (45, 21.07e-3)] {
        let loads = Loads { forces: vec![], moments: vec![TipMoment { module: 0, moment_world_nm: [0.0, 0.0, mz] }] };
        let (us, it) = time(|| arm.forward_statics(&[[0.0; 3]], &loads, &opts).unwrap().iterations);
        let sol = arm.forward_statics(&[[0.0; 3]], &loads, &opts).unwrap();
        println!("peer {deg}: {us:.1} us, {it} iterations, conv {} q {:?}", sol.converged, sol.q);
    }
}
