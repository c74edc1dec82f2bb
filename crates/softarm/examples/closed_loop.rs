//! Closed-loop control of a simulated STIFF-FLOP arm with the bounded inverse and the exact
//! Jacobian.
//!
//! * **Plant**: `stiff-flop-2016` with parameters the controller does not know (Young's modulus
//!   +15 % on module 1 and −10 % on module 2, module 2's twist +4°), and a position sensor with
//!   0.05 mm Gaussian noise per coordinate.
//! * **Controller**: feed-forward = the bounded inverse of the nominal model (pressures within
//!   0..max_pressure_kpa), then a few damped-least-squares corrections per path step on the measured
//!   error: `Δp = Jᵀ (J Jᵀ + μ² I)⁻¹ (T − X_measured)`, J = `dX/dp` of the nominal model at the
//!   feed-forward equilibrium, each step at most 5 kPa per channel, clamped into the bounds.
//! * **Path**: a loop of tip targets (both modules' tips, 24 steps) from the nominal model.
//!
//! Prints the open-loop and closed-loop errors (true plant positions against the targets) and
//! asserts that closed loop stays below 0.5 mm where open loop misses by millimetres.
//! `cargo run --release -p softarm --example closed_loop -- --svg docs/closed-loop.svg` also
//! draws the paths (front view, x–y).

use softarm::loads::Loads;
use softarm::statics::{Arm, BoundedOptions, BoundedTarget, ForwardOptions};
use softarm::{Robot, RobotSpec};

/// Deterministic standard normal numbers (Box–Muller on an LCG).
struct Noise(u64);
impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (a, b) = (self.uniform(), self.uniform());
        (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
    }
}

/// One drawn step: target, open-loop and closed-loop tip \[m\].
type Drawn = ([f64; 3], [f64; 3], [f64; 3]);

/// Pressures \[Pa\] and equilibrium q of the previous step (the warm start).
type WarmStart = (Vec<[f64; 3]>, Vec<[f64; 3]>);

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let svg = std::env::args().skip_while(|a| a != "--svg").nth(1);
    let spec = RobotSpec::load("stiff-flop-2016")?;
    let model = Arm::from_description(Robot::from_spec(&spec, "model")?)?;
    let mut plant_spec = spec.clone();
    plant_spec.modules[0].youngs_modulus_kpa *= 1.15;
    plant_spec.modules[1].youngs_modulus_kpa *= 0.90;
    plant_spec.modules[1].twist_deg += 4.0;
    let plant = Arm::from_description(Robot::from_spec(&plant_spec, "plant")?)?;
    let n = model.module_count();
    let loads = Loads::none();
    let fwd = ForwardOptions::default();
    let mut noise = Noise(2026);
    let sigma_m = 0.05e-3;

    // The path: the nominal model's tips under a loop of pressures.
    let steps = 24;
    let path: Vec<Vec<[f64; 3]>> = (0..steps)
        .map(|s| {
            let t = 2.0 * std::f64::consts::PI * s as f64 / steps as f64;
            let p: Vec<[f64; 3]> = (0..n)
                .map(|m| {
                    [0, 1, 2].map(|k| {
                        25e3 + 18e3
                            * (t + 2.0 * std::f64::consts::PI * k as f64 / 3.0 + m as f64).cos()
                    })
                })
                .collect();
            Ok(model.forward_statics(&p, &loads, &fwd)?.tracked_world_m)
        })
        .collect::<Result<_, softarm::statics::StaticsError>>()?;

    let bounds: Vec<(f64, f64)> = model
        .robot()
        .modules()
        .iter()
        .map(|m| (m.min_pressure_pa(), m.max_pressure_pa()))
        .collect();
    let mu = 2e-7; // damping [m/Pa]: steps of ~1 mm cost like ~5 kPa
    let corrections = 6;
    let (mut open_worst, mut closed_worst) = (0.0f64, 0.0f64);
    let mut drawn: Vec<Drawn> = Vec::new();
    let mut previous: Option<WarmStart> = None;
    println!("step  open-loop error [mm]  closed-loop error [mm]");
    for (s, targets) in path.iter().enumerate() {
        let t: Vec<BoundedTarget> = targets
            .iter()
            .enumerate()
            .map(|(m, x)| BoundedTarget::new(m, *x))
            .collect();
        let options = BoundedOptions {
            start_pa: previous.as_ref().map(|p| p.0.clone()),
            start_q: previous.as_ref().map(|p| p.1.clone()),
            ..BoundedOptions::default()
        };
        let ff = model.bounded_inverse_statics(&t, &loads, &options)?;
        previous = Some((ff.pressures_pa.clone(), ff.q.clone()));
        let open = plant.forward_statics(&ff.pressures_pa, &loads, &fwd)?;
        let open_err = (0..n)
            .map(|m| dist(open.tracked_world_m[m], targets[m]))
            .fold(0.0, f64::max);

        // Feedback on the measured positions.
        let mut p = ff.pressures_pa.clone();
        let mut x_true = open.tracked_world_m.clone();
        // J of the nominal model at the feed-forward equilibrium (the operating point).
        let jac = model.equilibrium_jacobians(&ff.q, &ff.pressures_pa, &loads, n - 1)?;
        let j = &jac.dx_dp;
        for _ in 0..corrections {
            let measured: Vec<[f64; 3]> = x_true
                .iter()
                .map(|x| x.map(|v| v + sigma_m * noise.normal()))
                .collect();
            let e = nalgebra::DVector::from_iterator(
                3 * n,
                (0..n)
                    .flat_map(|m| (0..3).map(move |i| (m, i)))
                    .map(|(m, i)| targets[m][i] - measured[m][i]),
            );
            let jjt = j * j.transpose() + nalgebra::DMatrix::identity(3 * n, 3 * n) * (mu * mu);
            let y = jjt.lu().solve(&e).ok_or("singular damped system")?;
            let dp = j.transpose() * y;
            for m in 0..n {
                for k in 0..3 {
                    // At most 5 kPa per correction: the model is linearised at the operating point.
                    let step = dp[3 * m + k].clamp(-5e3, 5e3);
                    p[m][k] = (p[m][k] + step).clamp(bounds[m].0, bounds[m].1);
                }
            }
            x_true = plant.forward_statics(&p, &loads, &fwd)?.tracked_world_m;
        }
        let closed_err = (0..n)
            .map(|m| dist(x_true[m], targets[m]))
            .fold(0.0, f64::max);
        println!(
            "{s:>4}  {:>20.3}  {:>22.3}",
            open_err * 1e3,
            closed_err * 1e3
        );
        open_worst = open_worst.max(open_err);
        closed_worst = closed_worst.max(closed_err);
        drawn.push((targets[n - 1], open.tracked_world_m[n - 1], x_true[n - 1]));
    }
    println!(
        "worst: open loop {:.3} mm, closed loop {:.3} mm ({corrections} corrections per step, sensor noise {} mm)",
        open_worst * 1e3,
        closed_worst * 1e3,
        sigma_m * 1e3
    );
    assert!(
        open_worst > 1e-3,
        "the perturbation should make open loop miss by millimetres"
    );
    assert!(
        closed_worst < 0.5e-3,
        "closed loop {:.3} mm",
        closed_worst * 1e3
    );
    if let Some(path) = svg {
        std::fs::write(&path, figure(&drawn))?;
        println!("wrote {path}");
    }
    Ok(())
}

/// Front view (x right, y up) of the tip paths: target, open loop, closed loop.
fn figure(points: &[Drawn]) -> String {
    let all: Vec<[f64; 3]> = points.iter().flat_map(|(a, b, c)| [*a, *b, *c]).collect();
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in &all {
        x0 = x0.min(p[0]);
        x1 = x1.max(p[0]);
        y0 = y0.min(p[1]);
        y1 = y1.max(p[1]);
    }
    let (w, h, pad) = (640.0, 480.0, 50.0);
    let scale = ((w - 2.0 * pad) / (x1 - x0)).min((h - 2.0 * pad) / (y1 - y0));
    let map = |p: &[f64; 3]| (pad + (p[0] - x0) * scale, h - pad - (p[1] - y0) * scale);
    let line = |sel: &dyn Fn(&Drawn) -> [f64; 3], colour: &str, dash: &str| {
        let mut pts: Vec<String> = points
            .iter()
            .map(|q| {
                let (x, y) = map(&sel(q));
                format!("{x:.1},{y:.1}")
            })
            .collect();
        pts.push(pts[0].clone());
        format!(
            "<polyline points=\"{}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"2\" stroke-dasharray=\"{dash}\"/>\n",
            pts.join(" ")
        )
    };
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"sans-serif\" font-size=\"14\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    );
    s += &line(&|q| q.0, "#222222", "6 4");
    s += &line(&|q| q.1, "#d62728", "");
    s += &line(&|q| q.2, "#1f77b4", "");
    s += &format!(
        "<text x=\"{pad}\" y=\"24\">Tip of stiff-flop-2016, front view (x–y), {:.0} mm wide</text>\n",
        (x1 - x0) * 1e3
    );
    for (i, (label, colour)) in [
        ("target", "#222222"),
        (
            "open loop (bounded inverse of the nominal model)",
            "#d62728",
        ),
        (
            "closed loop (+ damped least squares on the measured tip)",
            "#1f77b4",
        ),
    ]
    .iter()
    .enumerate()
    {
        let y = h - 40.0 + 14.0 * i as f64 - 14.0;
        s += &format!(
            "<line x1=\"{pad}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\" stroke=\"{colour}\" stroke-width=\"2\"/><text x=\"{}\" y=\"{}\" font-size=\"12\">{label}</text>\n",
            pad + 24.0,
            pad + 30.0,
            y + 4.0
        );
    }
    s + "</svg>\n"
}
