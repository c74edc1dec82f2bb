//! The measured effect of each correction of the printed paper (MODEL.md §10) that softarm
//! embodies, on the built-in `stiff-flop-2016` robot, printed as Markdown tables.
//!
//! Run: `cargo run --release -p softarm --example paper_differences` (pasted into
//! `docs/paper-differences.md`). Every number is computed here or by the library. The printed
//! formulas that the library deliberately does not implement (Eq. 26 literally, Eq. 30,
//! Eqs. 33–34, the printed kinematics) are written out below, each labelled "as printed".

use nalgebra::{Matrix3, SVector, Vector3};
use num_dual::{first_derivative, gradient, hessian, Dual2SVec64, DualSVec64};
use softarm::body::{paper_printed_w, Body};
use softarm::chamber::ChamberGeometry;
use softarm::kinematics::ArmFrames;
use softarm::kinematics::{chain, q_from_local_tip, tip_transform, Arc, Transform};
use softarm::loads::Loads;
use softarm::math::{c, rot_y, Scalar, Vec3};
use softarm::section::Section;
use softarm::statics::Arm;
use softarm::{BodyEnergyForm, ChamberModel, Module, Robot, SectionKind};
use std::f64::consts::PI;

/// A number with five significant digits; NaN and ∞ spelled out.
fn s(x: f64) -> String {
    let mag = x.abs().log10().floor() as i32;
    match x {
        _ if x.is_nan() => "NaN".into(),
        _ if x.is_infinite() => "∞".into(),
        _ if x == 0.0 => "0".into(),
        _ if (-3..5).contains(&mag) => format!("{:.*}", (4 - mag) as usize, x),
        _ => format!("{x:.4e}"),
    }
}

/// A table row: a label, then numbers.
fn row(label: impl ToString, nums: &[f64]) -> Vec<String> {
    std::iter::once(label.to_string())
        .chain(nums.iter().map(|v| s(*v)))
        .collect()
}

fn table(head: &str, rows: &[Vec<String>]) {
    let n = head.split('|').count();
    println!("| {head} |\n|{}", "---|".repeat(n));
    for r in rows {
        println!("| {} |", r.join(" | "));
    }
    println!();
}

/// q = (Θx, Θz, l) from θ [rad], φ [deg], l [m].
fn q_of(theta: f64, phi_deg: f64, l: f64) -> Vec3<f64> {
    let phi_rad = phi_deg.to_radians();
    Arc {
        kappa_per_m: theta / l,
        phi_rad,
        length_m: l,
    }
    .to_q()
}

/// The body energy of module `m` over `section`, in the given form.
fn body_of<'a>(m: &Module, section: &'a Section, form: BodyEnergyForm) -> Body<'a> {
    let (initial_length_m, youngs_modulus_pa) = (m.length_m(), m.youngs_modulus_pa());
    Body {
        section,
        initial_length_m,
        youngs_modulus_pa,
        form,
    }
}

fn grad(b: &Body, q: &Vec3<f64>) -> Vec3<f64> {
    gradient(|q: SVector<DualSVec64<3>, 3>| b.energy(&q), q).1
}

fn hess(b: &Body, q: &Vec3<f64>) -> Matrix3<f64> {
    hessian(|q: SVector<Dual2SVec64<3>, 3>| b.energy(&q), q).2
}

/// Eq. 26 as printed: `80(1+λ1)`, `r³(… − 3λ1A2)`, no factor l_i (so J/m, read as J).
fn eq26_as_printed(e: f64, lambda1: f64, kappa: f64, r: f64) -> f64 {
    let rb = 1.0 / kappa;
    let (a1, a2) = ((rb * lambda1 / 2.0 - r).ln(), (rb * lambda1 / 2.0 + r).ln());
    let t = 12.0 * rb * rb * r + r.powi(3) * (80.0 * (1.0 + lambda1) - 3.0 * lambda1 * a2);
    e / 6.0 * ((t + 3.0 * rb.powi(3) * lambda1 * a1) / (24.0 * r) + rb * r * (a2 - a1) / lambda1)
}

/// Eq. 30 as printed (chamber wall, λ2 ≈ 1), `w_C(r)` [J], in real arithmetic.
fn eq30_as_printed(g: &ChamberGeometry, lambda1: f64, r: f64) -> f64 {
    let (ri2, root) = (g.outer_radius_m(), (1.0 - lambda1).sqrt());
    let bracket = r * (2.0 + lambda1.powi(3))
        - ri2 * root * (r / (ri2 * root)).atanh()
        - ri2 * ri2 * (lambda1 - 1.0) / r;
    2.0 * PI * g.initial_length_m() * g.youngs_modulus_pa() / (6.0 * lambda1) * bracket
}

/// Eqs. 33–34 as printed: `π l0 λ1 √((r_ii² − r_oi²)/λ1 + r_oi² (λ1² cos²γ0 − 1)²/sin⁴γ0)`
/// (braided; simplified: `… + r_oi²`). Its units are m², not m³.
fn volume_as_printed<S: Scalar>(g: &ChamberGeometry, lambda1: S) -> S {
    let (ri2, ro2) = (g.inner_radius_m().powi(2), g.outer_radius_m().powi(2));
    let (sn, cs) = g.braid_angle_rad().sin_cos();
    let t = lambda1 * lambda1 * c::<S>(cs * cs) - S::one();
    let braid = match g.model() {
        ChamberModel::Braided => t * t / c::<S>(sn.powi(4)),
        ChamberModel::Simplified => S::one(),
    };
    let inside = c::<S>(ri2 - ro2) / lambda1 + braid * c::<S>(ro2);
    lambda1 * inside.sqrt() * c::<S>(PI * g.initial_length_m())
}

/// The printed tip transform `Ry(φ) Rz(θ) Ry(−φ)`, `Rz(θ) = [[cθ, −sθ, 0], [sθ, cθ, 0], [0, 0, 1]]`.
fn tip_as_printed(q: &Vec3<f64>) -> Transform<f64> {
    let a = Arc::from_q(q);
    let (t, k, ry) = (a.kappa_per_m * a.length_m, a.kappa_per_m, rot_y(a.phi_rad));
    let rz = Matrix3::new(t.cos(), -t.sin(), 0.0, t.sin(), t.cos(), 0.0, 0.0, 0.0, 1.0);
    let translation = ry * Vector3::new((1.0 - t.cos()) / k, t.sin() / k, 0.0);
    Transform {
        rotation: ry * rz * rot_y(-a.phi_rad),
        translation,
    }
}

/// The printed inverse (Eq. 4): φ = atan(z/x), θ = 2 atan(ρ/y), κ = sin θ / y; returns (φ, l = θ/κ).
fn inverse_as_printed<S: Scalar>(p: &Vec3<S>) -> (S, S) {
    let theta = ((p[0] * p[0] + p[2] * p[2]).sqrt() / p[1]).atan() * c::<S>(2.0);
    ((p[2] / p[0]).atan(), theta / (theta.sin() / p[1]))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let robot = Robot::load("stiff-flop-2016")?;
    let arm = Arm::from_description(robot.clone())?;
    let (m1, e1) = (&robot.modules()[0], robot.modules()[0].youngs_modulus_pa());
    let (li, ro, ri) = (m1.length_m(), m1.outer_radius_m(), m1.passage_radius_m());
    println!("# softarm vs the printed paper: `{}`\n", robot.name());
    println!("Validation warnings of the built-in description (E13):\n");
    robot.warnings().iter().for_each(|w| println!("- {w}"));

    // ------------------------------------------------------------ body energy (E4–E8)
    let cyl = Section::new(ro, ri, vec![], SectionKind::Closed)?;
    let body = |section, form| body_of(m1, section, form);
    let code = body(m1.section(), BodyEnergyForm::Exact);
    let (exact, paper) = (
        body(&cyl, BodyEnergyForm::Exact),
        body(&cyl, BodyEnergyForm::Paper),
    );
    let poses = [
        ("rest", 0.0, 1.0),
        ("straight, λ1 = 1.1", 0.0, 1.1),
        ("θ = 0.1 rad, λ1 = 1.05", 0.1, 1.05),
        ("θ = 0.3 rad, λ1 = 1.1", 0.3, 1.1),
        ("θ = 0.6 rad, λ1 = 1.1", 0.6, 1.1),
    ];
    let qs: Vec<Vec3<f64>> = poses.iter().map(|p| q_of(p.1, 0.0, p.2 * li)).collect();
    let named = || poses.iter().map(|p| p.0).zip(&qs);
    let rest = qs[0];
    let paper_rest = paper.energy(&rest);
    println!("\n## Body energy of module 1: binomial form vs exact Rivlin integral (E4–E8)\n");
    println!("Hollow cylinder r_Si..r_So (the paper's domain, no holes) unless marked \"code\"; φ = 0; µJ.\n");
    let mut rows = Vec::new();
    for (name, q) in named().skip(1) {
        let (we, wp) = (exact.energy(q), paper.energy(q));
        let w = [code.energy(q), we, wp, wp - paper_rest].map(|w| w * 1e6);
        rows.push(row(name, &[w[0], w[1], w[2], w[3], (wp - paper_rest) / we]));
    }
    table("pose | W_S code (chord section, holes) | W_S exact | W_S paper form | paper − paper(rest) | ratio (paper − rest)/exact", &rows);
    println!("Gradients (AD): ∂W/∂Θx [µJ/rad], ∂W/∂l [mN].\n");
    let mut rows = Vec::new();
    for (name, q) in named().skip(1) {
        let (ge, gp) = (grad(&exact, q) * 1e3, grad(&paper, q) * 1e3);
        let nums = [
            ge[0] * 1e3,
            gp[0] * 1e3,
            gp[0] / ge[0],
            ge[2],
            gp[2],
            gp[2] / ge[2],
        ];
        let mut r = row(name, &nums);
        if ge[0] == 0.0 {
            r[3] = "—".into(); // 0/0: no bending
        }
        rows.push(r);
    }
    let head = "pose | ∂W/∂Θx exact | ∂W/∂Θx paper | ratio | ∂W/∂l exact | ∂W/∂l paper | ratio";
    table(head, &rows);

    println!("### Stiffness at rest (AD Hessian at the straight unstretched pose)\n");
    let (he, hp, hc) = (hess(&exact, &rest), hess(&paper, &rest), hess(&code, &rest));
    let stiff = |name, i: usize, f: f64| {
        let u = if i == 0 { 1e6 } else { 1.0 };
        let ratio = hp[(i, i)] / he[(i, i)];
        row(
            name,
            &[he[(i, i)] * u, hp[(i, i)] * u, ratio, f, hc[(i, i)] * u],
        )
    };
    let bending = stiff(
        "bending ∂²W/∂Θx² [µJ/rad²]; 56/(15π)",
        0,
        56.0 / (15.0 * PI),
    );
    let axial = stiff("axial ∂²W/∂l² [N/m]; 10/(3π)", 2, 10.0 / (3.0 * PI));
    let head =
        "stiffness; binomial factor | exact | paper form | ratio | factor | code (with holes)";
    table(head, &[bending, axial]);

    println!("### E4: I1 instead of I1 − 3\n");
    let offset = c::<DualSVec64<3>>(e1 / 6.0 * li * 3.0 * m1.section().area_m2());
    let (mut dw, mut dg) = (Vec::new(), 0.0f64);
    for q in &qs {
        let (w1, g1) = gradient(|q: SVector<DualSVec64<3>, 3>| code.energy(&q) + offset, q);
        dw.push(s((w1 - code.energy(q)) * 1e6));
        dg = dg.max((g1 - grad(&code, q)).amax());
    }
    println!(
        "- Code: W(I1) − W(I1 − 3) at the {} poses = {dw:?} µJ; largest gradient difference {}.",
        qs.len(),
        s(dg)
    );
    let binomial = e1 / 6.0 * li * 3.0 * 10.0 / 3.0 * (ro * ro - ri * ri);
    let g_rest = grad(&paper, &rest).map(s);
    println!("- Paper form at rest: W = {} µJ = (E/6)·l_i·3·A_binomial = {} µJ, A_binomial = (10/3)(r_So² − r_Si²); gradient there {:?}.\n",
        s(paper_rest * 1e6), s(binomial * 1e6), g_rest.as_slice());

    println!("### E7/E8: Eq. 26 as printed vs corrected (µJ; the \"no l_i\" columns are J/m read as J)\n");
    let mut rows = Vec::new();
    for (name, q) in named() {
        let (l1, kappa) = (q[2] / li, Arc::from_q(q).kappa_per_m);
        let w = |f: &dyn Fn(f64) -> f64| (f(ro) - f(ri)) * 1e6;
        let printed = w(&|r| eq26_as_printed(e1, l1, kappa, r));
        let e7 = w(&|r| paper_printed_w(e1, l1, kappa, r));
        let (wp, we) = (paper.energy(q) * 1e6, exact.energy(q) * 1e6);
        rows.push(row(name, &[printed, e7, e7 * li, wp, we]));
    }
    let head = "pose | as printed | E7 fixed, no l_i | E7 + E8 fixed | code's paper form | exact";
    table(head, &rows);

    // ------------------------------------------------------------ chamber (E9, E10, §4)
    let geo = |n: usize, model| {
        let m = &robot.modules()[n];
        ChamberGeometry::new(&m.chambers()[0], m.length_m(), m.youngs_modulus_pa(), model)
    };
    let (braided, simple) = (
        geo(0, ChamberModel::Braided),
        geo(0, ChamberModel::Simplified),
    );
    println!("## E9: chamber wall energy (module 1 chamber 1), Eq. 30 as printed vs MODEL.md §4\n");
    let mut rows = Vec::new();
    for l1 in [0.9, 1.1, 1.3] {
        let printed = |r| eq30_as_printed(&simple, l1, r);
        let wp = printed(simple.outer_radius_m()) - printed(simple.inner_radius_m());
        rows.push(row(
            s(l1),
            &[wp, simple.energy(l1), braided.energy(l1)].map(|w| w * 1e6),
        ));
    }
    let head =
        "λ1 | W_C Eq. 30 as printed [µJ] | W_C code, simplified [µJ] | W_C code, braided [µJ]";
    table(head, &rows);

    println!(
        "## E10: chamber volume (chamber 1 of each module), Eqs. 33–34 as printed vs corrected\n"
    );
    println!("The printed expression has units m² (the square root of an area, times a length). p_free = (dW_C/dλ1)/(dv_C/dλ1), W_C of the code.\n");
    let mut rows = Vec::new();
    for n in 0..2 {
        for model in [ChamberModel::Braided, ChamberModel::Simplified] {
            let g = geo(n, model);
            for l1 in [1.0, 1.1, 1.3] {
                let (vp, dvp) = first_derivative(|x| volume_as_printed(&g, x), l1);
                let (vc, dvc) = first_derivative(|x| g.volume(x), l1);
                let dw = first_derivative(|x| g.energy(x), l1).1;
                let v = [vp, vc, dvp, dvc].map(|v| v * 1e6);
                let nums = [l1, v[0], v[1], v[2], v[3], dw / dvp / 1e3, dw / dvc / 1e3];
                rows.push(row(format!("module {}, {model:?}", n + 1), &nums));
            }
        }
    }
    table("chamber | λ1 | v printed [10⁻⁶ m²] | v corrected [cm³] | dv/dλ1 printed [10⁻⁶ m²] | dv/dλ1 corrected [cm³] | p_free printed [kN/m] | p_free corrected [kPa]", &rows);

    println!("## Free-chamber actuator curve, module 1 chamber 1 (MODEL.md §4)\n");
    let mut rows = Vec::new();
    for l1 in [1.0, 1.05, 1.1, 1.2, 1.3, 1.4, 1.5] {
        let p = [braided.free_pressure(l1)?, simple.free_pressure(l1)?];
        rows.push(row(s(l1), &p.map(|p| p / 1e3)));
    }
    let head = "λ1 | p braided (γ0 = 89.9°) [kPa] | p simplified (λ2 = 1) [kPa]";
    table(head, &rows);

    // ------------------------------------------------------------ kinematics (E1–E3, E14)
    println!("## E1: tip rotation Rz(θ) as printed vs Rz(−θ)\n");
    println!("Module 1 bent by θ1 at φ = 0, l = 22 mm; module 2 bent by 0.3 rad at φ = 0, l = 30 mm; twists of Table 1.\n");
    let tw: Vec<f64> = robot.modules().iter().map(|m| m.twist_rad()).collect();
    let mut rows = Vec::new();
    for th in [0.1, 0.3, 0.6] {
        let qs = [q_of(th, 0.0, 0.022), q_of(0.3, 0.0, 0.030)];
        let right = chain(&tw, &qs);
        let m1_printed = Transform::rot_y(tw[0]).compose(&tip_as_printed(&qs[0]));
        let m2_base = m1_printed.compose(&Transform::rot_y(tw[1]));
        let (p, r) = (
            m2_base.apply(&tip_as_printed(&qs[1]).translation),
            right[2].translation,
        );
        let axis = |t: &Transform<f64>| t.rotation.column(1).into_owned();
        let axis_err = axis(&m1_printed).angle(&axis(&right[1])).to_degrees();
        let (p, r) = (p * 1e3, r * 1e3);
        rows.push(row(
            s(th),
            &[r[0], r[1], r[2], p[0], p[1], p[2], (p - r).norm(), axis_err],
        ));
    }
    table("θ1 [rad] | module 2 tip x, corrected [mm] | y | z | module 2 tip x, as printed [mm] | y | z | distance [mm] | module 1 tip axis error [deg]", &rows);

    println!(
        "## E2/E3: inverse kinematics as printed vs the code (module 1 base frame, l = 22 mm)\n"
    );
    let mut rows = Vec::new();
    let cases = [
        (0.0, 0.0),
        (1e-9, 30.0),
        (0.5, 30.0),
        (0.5, 150.0),
        (0.5, -120.0),
        (4.0, 30.0),
    ];
    for (th, ph) in cases {
        let p = tip_transform(&q_of(th, ph, 0.022)).translation;
        let (phi_p, l_p) = inverse_as_printed(&p);
        let a = Arc::from_q(&q_from_local_tip(&p)?);
        let phis = [ph, phi_p.to_degrees(), a.phi_rad.to_degrees()];
        rows.push(row(
            s(th),
            &[phis[0], phis[1], phis[2], l_p * 1e3, a.length_m * 1e3],
        ));
    }
    table("θ [rad] | φ [deg] | φ printed, atan(z/x) | φ code | l printed, θ/κ with κ = sin θ/y [mm] | l code [mm]", &rows);
    let straight = Vec3::new(0.0, 0.022, 0.0);
    let printed_l = |p: SVector<DualSVec64<3>, 3>| inverse_as_printed(&p).1;
    let code_l = |p: SVector<DualSVec64<3>, 3>| q_from_local_tip(&p).map_or(c(f64::NAN), |q| q[2]);
    let gp = gradient(printed_l, &straight).1.map(s);
    let gc = gradient(code_l, &straight).1.map(s);
    println!(
        "∂l/∂(x, y, z) at the straight pose (AD): printed {:?}, code {:?}.\n",
        gp.as_slice(),
        gc.as_slice()
    );

    println!("## E14: conditioning of module 1's pressure matrix A (λ1 = 1.1, φ = 0)\n");
    let cond = |m: &Matrix3<f64>| {
        let sv = m.svd(false, false).singular_values;
        sv.max() / sv.min()
    };
    let mut rows = Vec::new();
    for th in [0.3, 1e-2, 1e-4, 1e-8, 0.0] {
        let q = q_of(th, 0.0, 1.1 * li);
        let (a, k, l) = (arm.pressure_matrix(0, &q), th / q[2], q[2]);
        // ∂q/∂(κ, φ, l) at φ = 0 (columns κ, φ, l); A in (κ, φ, l) is its transpose times A.
        let a_arc = Matrix3::new(l, 0.0, k, 0.0, k * l, 0.0, 0.0, 0.0, 1.0).transpose() * a;
        let singular = a_arc.row(1).amax() == 0.0;
        let c_arc = if singular {
            f64::INFINITY
        } else {
            cond(&a_arc)
        };
        let a_lengths = arm.channel_map(0).1.transpose() * a;
        rows.push(row(s(th), &[c_arc, cond(&a), cond(&a_lengths)]));
    }
    let head =
        "θ [rad] | cond A in (κ, φ, l) | cond A in q = (Θx, Θz, l) | cond A in chamber lengths";
    table(head, &rows);

    // ------------------------------------------------------------ Table 1 (E11–E14)
    println!("## E11–E13: Table 1 geometry\n");
    let mut rows = Vec::new();
    for (n, m) in robot.modules().iter().enumerate() {
        let (ch, e) = (&m.chambers()[0], m.youngs_modulus_pa());
        let sq = |r: f64| r * r;
        let full = PI
            * (sq(m.outer_radius_m()) - sq(m.passage_radius_m()) - 3.0 * sq(ch.outer_radius_m()));
        let b = body_of(m, m.section(), BodyEnergyForm::Exact);
        let k_axial = hess(&b, &Vec3::new(0.0, 0.0, m.length_m()))[(2, 2)];
        let protrusion = (ch.axis_radius_m() + ch.outer_radius_m() - m.outer_radius_m()) * 1e3;
        let k_full = 4.0 / 3.0 * e * full / m.length_m();
        let nums = [
            protrusion,
            full * 1e6,
            m.section().area_m2() * 1e6,
            k_full,
            k_axial,
        ];
        rows.push(row(
            format!("module {} ({:?})", n + 1, m.section().kind()),
            &nums,
        ));
    }
    table("module (section) | r_C + r_oi − r_So [mm] | π(r_So² − r_Si² − 3 r_oi²) [mm²] | true area, code [mm²] | (4/3)E·A_full/l_i [N/m] | axial stiffness, code [N/m]", &rows);
    let text = softarm::builtin_toml("stiff-flop-2016").ok_or("builtin")?;
    // Swap the values of two keys (each `key = value` occurs once in the file).
    let swap = |(ka, va): (&str, &str), (kb, vb): (&str, &str)| {
        let t = text.replace(&format!("{ka} = {va}"), &format!("{ka} = \u{1}"));
        t.replace(&format!("{kb} = {vb}"), &format!("{kb} = {va}"))
            .replace('\u{1}', vb)
    };
    let e11 = swap(("inner_radius_mm", "3.1"), ("outer_radius_mm", "3.5"));
    let e12 = swap(("outer_radius_mm", "14.1"), ("passage_radius_mm", "2.5"));
    for (name, t) in [
        ("E11, module 2: r_ii = 3.5, r_oi = 3.1 mm", e11),
        ("E12, module 1: r_So = 2.5, r_Si = 14.1 mm", e12),
    ] {
        let msg = Robot::from_toml_str(&t, "as printed")
            .err()
            .map_or("accepted".into(), |e| e.to_string());
        let problems: Vec<&str> = msg.lines().skip(1).map(str::trim).collect();
        println!("- Table 1 as printed ({name}): `{}`", problems.join("; "));
    }

    println!("\n## E14: inverse statics with Table 1's E (gravity and tip body of the robot, no external load)\n");
    let cases = [
        ("rest", [(0.0, 0.0, 1.0), (0.0, 0.0, 1.0)]),
        ("straight, λ = 1.1", [(0.0, 0.0, 1.1), (0.0, 0.0, 1.1)]),
        (
            "module 1 bent 0.3 rad, λ = 1.25",
            [(0.3, 0.0, 1.25), (0.0, 0.0, 1.25)],
        ),
        ("both bent, λ = 1.3", [(0.4, 120.0, 1.3), (0.5, -60.0, 1.3)]),
        ("large bends, λ = 1.4", [(0.6, 0.0, 1.4), (0.8, 90.0, 1.4)]),
    ];
    let (mut rows, mut p_max) = (Vec::new(), 0.0f64);
    for (name, mods) in cases {
        let modules = mods.iter().zip(robot.modules());
        let qs: Vec<Vec3<f64>> = modules
            .map(|(&(t, p, l), m)| q_of(t, p, l * m.length_m()))
            .collect();
        let tips: Vec<[f64; 3]> = ArmFrames::new(&robot, &qs)
            .tips
            .iter()
            .map(|t| t.translation.into())
            .collect();
        let sol = arm.inverse_statics(&tips, &Loads::none())?;
        for (n, m) in sol.modules.iter().enumerate() {
            let (x, p) = (tips[n].map(|v| v * 1e3), m.pressures_pa.map(|v| v / 1e3));
            p_max = p.iter().fold(p_max, |a, b| a.max(b.abs()));
            let mut r = row(
                format!("{name}, module {}", n + 1),
                &[x[0], x[1], x[2], p[0], p[1], p[2]],
            );
            r.push(m.feasible().to_string());
            rows.push(r);
        }
    }
    let head = "pose | tip x [mm] | y | z | p1 [kPa] | p2 [kPa] | p3 [kPa] | feasible";
    table(head, &rows);
    println!(
        "Largest |p| over these poses: {} kPa, against the experiment's 0–100 kPa.",
        s(p_max)
    );
    Ok(())
}
