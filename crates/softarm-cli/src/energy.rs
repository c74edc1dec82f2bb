//! `softarm energy`: energies, volumes and elastic forces of one module at a (κ, φ, l) pose
//! (MODEL.md §2–4), from `Arm::module_energies`.

use std::io::Write;
use std::process::ExitCode;

use anyhow::Context;
use softarm::kinematics::Arc;

use crate::fmt::f64_str;
use crate::input::malformed;
use crate::output::Output;
use crate::robot_cmd::load_arm;

/// The arguments of one `softarm energy` call.
pub struct Request<'a> {
    /// Robot name or file.
    pub robot: &'a str,
    /// Module, from 1.
    pub module: usize,
    /// κ \[1/m\].
    pub kappa_per_m: f64,
    /// φ \[deg\].
    pub phi_deg: f64,
    /// l \[mm\].
    pub length_mm: f64,
    /// One JSON object instead of a table.
    pub json: bool,
}

/// Checks a module number (from 1) against the robot; returns the 0-based index.
pub fn module_index(robot: &str, module: usize, count: usize) -> anyhow::Result<usize> {
    if module == 0 || module > count {
        return Err(malformed!(
            "--module {module}: robot {robot} has {count} module(s), numbered 1 to {count} from the base"
        )
        .into());
    }
    Ok(module - 1)
}

/// The configuration of the request: `Arc{κ, φ, l}.to_q()`.
pub fn pose_arc(kappa_per_m: f64, phi_deg: f64, length_mm: f64) -> anyhow::Result<Arc> {
    if !kappa_per_m.is_finite() || kappa_per_m < 0.0 {
        return Err(malformed!(
            "--kappa-per-m {kappa_per_m}: must be a finite number ≥ 0 (φ gives the bending direction)"
        )
        .into());
    }
    if !phi_deg.is_finite() {
        return Err(malformed!("--phi-deg {phi_deg}: must be a finite number").into());
    }
    if !(length_mm > 0.0) || !length_mm.is_finite() {
        return Err(malformed!("--length-mm {length_mm}: must be a positive finite number").into());
    }
    Ok(Arc {
        kappa_per_m,
        phi_rad: phi_deg.to_radians(),
        length_m: length_mm / 1e3,
    })
}

fn cell(x: f64) -> String {
    format!("{:<25}", f64_str(x))
}

/// `softarm energy`.
pub fn run(r: &Request) -> anyhow::Result<ExitCode> {
    let arm = load_arm(r.robot)?;
    let n = module_index(r.robot, r.module, arm.module_count())?;
    let arc = pose_arc(r.kappa_per_m, r.phi_deg, r.length_mm)?;
    let q = arc.to_q();
    let e = arm.module_energies(n, &q).with_context(|| {
        format!(
            "module {} at κ = {} 1/m, φ = {}°, l = {} mm is outside the model's domain",
            r.module, r.kappa_per_m, r.phi_deg, r.length_mm
        )
    })?;
    let mut out = Output::stdout();
    if r.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&e)?)?;
        out.commit()?;
        return Ok(ExitCode::SUCCESS);
    }
    let robot = arm.robot();
    let module = &robot.modules()[n];
    writeln!(
        out,
        "robot {}, module {} of {}: κ = {} 1/m, φ = {}°, l = {} mm",
        robot.name(),
        r.module,
        robot.modules().len(),
        f64_str(r.kappa_per_m),
        f64_str(r.phi_deg),
        f64_str(r.length_mm)
    )?;
    writeln!(
        out,
        "q = (Θx, Θz, l) = ({} rad, {} rad, {} m); l_i = {} m",
        f64_str(q[0]),
        f64_str(q[1]),
        f64_str(q[2]),
        f64_str(module.length_m())
    )?;
    writeln!(out)?;
    writeln!(out, "W_S [J] (body)            {}", f64_str(e.w_s_j))?;
    writeln!(
        out,
        "W_S + ΣW_C [J] (elastic)  {}",
        f64_str(e.w_s_j + e.w_c_j.iter().sum::<f64>())
    )?;
    writeln!(out)?;
    writeln!(
        out,
        "chamber  channel  {}{}{}{}dv_C/dl [m²]",
        cell_h("l_j [m]"),
        cell_h("λ_j"),
        cell_h("W_C [J]"),
        cell_h("v_C [m³]"),
    )?;
    for (j, ch) in module.chambers().iter().enumerate() {
        writeln!(
            out,
            "{:<9}{:<9}{}{}{}{}{}",
            j + 1,
            ch.channel() + 1,
            cell(e.chamber_lengths_m[j]),
            cell(e.stretches[j]),
            cell(e.w_c_j[j]),
            cell(e.v_c_m3[j]),
            f64_str(e.dvc_dl_m2[j]),
        )?;
    }
    writeln!(out)?;
    writeln!(
        out,
        "channel  ∂(W_S + ΣW_C)/∂L_k [N]  (L_k = mean length of channel k's chambers)"
    )?;
    for (k, g) in e.grad_elastic_j_per_m.iter().enumerate() {
        writeln!(out, "{:<9}{}", k + 1, f64_str(*g))?;
    }
    writeln!(out)?;
    writeln!(
        out,
        "∂(W_S + ΣW_C)/∂q = ({} J/rad, {} J/rad, {} N)",
        f64_str(e.grad_elastic_q[0]),
        f64_str(e.grad_elastic_q[1]),
        f64_str(e.grad_elastic_q[2])
    )?;
    out.commit()?;
    Ok(ExitCode::SUCCESS)
}

fn cell_h(s: &str) -> String {
    let pad = 25usize.saturating_sub(s.chars().count());
    format!("{s}{}", " ".repeat(pad))
}
