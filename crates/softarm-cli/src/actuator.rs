//! `softarm actuator`: the free-chamber actuator law `p(λ1) = (dW_C/dλ1)/(dv_C/dλ1)` of one chamber
//! (MODEL.md §4), braided and simplified (λ2 = 1) side by side.

use std::io::Write;
use std::process::ExitCode;

use softarm::chamber::ChamberGeometry;
use softarm::ChamberModel;

use crate::energy::module_index;
use crate::fmt::{f64_str, push_json_f64, push_json_text};
use crate::input::{malformed, Malformed};
use crate::output::Output;
use crate::robot_cmd::load;

/// Most points a stretch range may have.
pub const MAX_POINTS: usize = 100_000;

/// Digits after the decimal point of a plain decimal number (`None` with an exponent).
fn decimals(s: &str) -> Option<usize> {
    if s.contains(['e', 'E']) {
        return None;
    }
    Some(s.split_once('.').map_or(0, |(_, f)| f.len()))
}

/// Parses `FIRST:LAST:STEP` into the stretches FIRST, FIRST + STEP, … ≤ LAST. Each point is
/// rounded to the decimals written in FIRST and STEP, so `1.0:1.5:0.05` gives exactly the f64
/// nearest to 1.15 (not 1.0 + 3 × 0.05 = 1.1500000000000001).
pub fn parse_range(text: &str) -> Result<Vec<f64>, Malformed> {
    let parts: Vec<&str> = text.split(':').map(str::trim).collect();
    let [a, b, step] = parts[..] else {
        return Err(malformed!(
            "--stretch {text:?}: expected FIRST:LAST:STEP, e.g. 1.0:1.5:0.05"
        ));
    };
    let num = |s: &str, what: &str| -> Result<f64, Malformed> {
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(malformed!(
                "--stretch {text:?}: {what} {s:?} is not a finite number"
            )),
        }
    };
    let (first, last, h) = (num(a, "FIRST")?, num(b, "LAST")?, num(step, "STEP")?);
    if !(h > 0.0) {
        return Err(malformed!("--stretch {text:?}: STEP must be positive"));
    }
    if last < first {
        return Err(malformed!(
            "--stretch {text:?}: LAST must not be less than FIRST"
        ));
    }
    let intervals = ((last - first) / h * (1.0 + 1e-12) + 1e-9).floor();
    if !(intervals < MAX_POINTS as f64) {
        return Err(malformed!(
            "--stretch {text:?}: more than {MAX_POINTS} points"
        ));
    }
    let digits = decimals(a).zip(decimals(step)).map(|(x, y)| x.max(y));
    Ok((0..=intervals as usize)
        .map(|i| {
            let v = first + i as f64 * h;
            match digits {
                Some(d) if d <= 17 => format!("{v:.d$}").parse().unwrap_or(v),
                _ => v,
            }
        })
        .collect())
}

/// `softarm actuator`.
pub fn run(
    robot_name: &str,
    module: usize,
    chamber: usize,
    stretch: &str,
    json: bool,
) -> anyhow::Result<ExitCode> {
    let robot = load(robot_name)?;
    let n = module_index(robot_name, module, robot.modules().len())?;
    let m = &robot.modules()[n];
    if chamber == 0 || chamber > m.chambers().len() {
        return Err(malformed!(
            "--chamber {chamber}: module {module} of robot {robot_name} has {} chamber(s), numbered from 1",
            m.chambers().len()
        )
        .into());
    }
    let stretches = parse_range(stretch)?;
    let ch = &m.chambers()[chamber - 1];
    let geo = |model| {
        ChamberGeometry::new(ch, m.length_m(), m.youngs_modulus_pa(), model)
            .with_material(m.material())
    };
    let (braided, simplified) = (geo(ChamberModel::Braided), geo(ChamberModel::Simplified));
    let rows = stretches.iter().map(|&l| {
        let p = |g: &ChamberGeometry| g.free_pressure(l).map(|p| p / 1e3);
        (l, p(&braided), p(&simplified))
    });
    if json {
        let mut out = b"[\n".to_vec();
        for (i, (l, pb, ps)) in rows.enumerate() {
            if i > 0 {
                out.extend_from_slice(b",\n");
            }
            out.extend_from_slice(b"  {\"stretch\": ");
            push_json_f64(&mut out, l);
            for (key, p) in [("braided", pb), ("simplified", ps)] {
                out.extend_from_slice(format!(", \"p_{key}_kpa\": ").as_bytes());
                match p {
                    Ok(v) => push_json_f64(&mut out, v),
                    Err(e) => {
                        out.extend_from_slice(format!("null, \"{key}_error\": ").as_bytes());
                        push_json_text(&mut out, &format!("out of domain: {e}"));
                    }
                }
            }
            out.push(b'}');
        }
        out.extend_from_slice(b"\n]\n");
        let mut stdout = Output::stdout();
        stdout.write_all(&out)?;
        stdout.commit()?;
        return Ok(ExitCode::SUCCESS);
    }
    let mut out = Output::stdout();
    writeln!(
        out,
        "robot {}, module {module}, chamber {chamber} (channel {}): r_ii = {} mm, r_oi = {} mm, γ0 = {}°, l_i = {} mm, E = {} kPa",
        robot.name(),
        ch.channel() + 1,
        f64_str(ch.inner_radius_m() * 1e3),
        f64_str(ch.outer_radius_m() * 1e3),
        f64_str(ch.braid_angle_rad().to_degrees()),
        f64_str(m.length_m() * 1e3),
        f64_str(m.youngs_modulus_pa() / 1e3),
    )?;
    writeln!(
        out,
        "{:<24}  {:<26}  p_simplified_kpa",
        "stretch", "p_braided_kpa"
    )?;
    let show = |p: Result<f64, softarm::DomainError>| match p {
        Ok(v) => f64_str(v),
        Err(e) => format!("out of domain: {e}"),
    };
    for (l, pb, ps) in rows {
        writeln!(out, "{:<24}  {:<26}  {}", f64_str(l), show(pb), show(ps))?;
    }
    out.commit()?;
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges() {
        let r = parse_range("1.0:1.5:0.05").unwrap();
        assert_eq!(r.len(), 11);
        assert_eq!(r[3], 1.15);
        assert_eq!(r[10], 1.5);
        assert_eq!(parse_range("1:1:0.1").unwrap(), vec![1.0]);
        assert_eq!(parse_range("1e0:2e0:5e-1").unwrap(), vec![1.0, 1.5, 2.0]);
        for bad in [
            "1:2", "1:2:0", "1:2:-1", "2:1:0.1", "a:2:0.1", "1:2:nan", "0:1:1e-5", "1:inf:1",
        ] {
            assert!(parse_range(bad).is_err(), "{bad}");
        }
        assert_eq!(parse_range("0:1:2e-5").unwrap().len(), 50_001);
    }
}
