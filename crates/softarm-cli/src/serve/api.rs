//! The JSON API of `softarm serve` (documented in `docs/api.md`): request and response types and
//! the calls into the library's statics. Every handler takes the request body and returns the
//! response JSON or a message for a 400; robots are resolved once and their [`Arm`]s cached.

use std::collections::HashMap;
use std::sync::{Arc as Shared, Mutex};

use serde::Deserialize;
use serde_json::{json, Value};
use softarm::kinematics::{arc_transform, chain, Arc, Transform};
use softarm::loads::Loads;
use softarm::math::Vec3;
use softarm::statics::{Arm, ForwardOptions};
use softarm::Robot;

use crate::robot_cmd;

/// Backbone samples per module when the request does not say (`samples`).
const DEFAULT_SAMPLES: usize = 24;
/// Most backbone samples per module a request may ask for.
const MAX_SAMPLES: usize = 500;
/// TOML robots kept ready (pasted descriptions are re-sent with every slider move).
const MAX_CACHED_TEXTS: usize = 16;

/// `{"error": message}`.
pub fn error_json(message: &str) -> String {
    json!({ "error": message }).to_string()
}

/// The robots a server knows by name (the built-ins and the `--robot` file) and the [`Arm`]s
/// prepared so far, keyed by (name or TOML text, gravity on).
pub struct Robots {
    default: String,
    named: Vec<(String, Robot)>,
    arms: Mutex<HashMap<(String, bool), Shared<Arm>>>,
}

/// Fields shared by the three robot requests.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotRequest {
    robot: Option<String>,
}

/// `POST /api/forward`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ForwardRequest {
    robot: Option<String>,
    pressures_kpa: Vec<Vec<f64>>,
    #[serde(default = "yes")]
    gravity: bool,
    #[serde(default)]
    tip_forces_n: Option<Vec<Vec<f64>>>,
    #[serde(default)]
    tip_moments_nmm: Option<Vec<Vec<f64>>>,
    #[serde(default)]
    samples: Option<usize>,
}

/// `POST /api/inverse`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct InverseRequest {
    robot: Option<String>,
    tips_mm: Vec<Vec<f64>>,
    #[serde(default = "yes")]
    gravity: bool,
    #[serde(default)]
    tip_forces_n: Option<Vec<Vec<f64>>>,
    #[serde(default)]
    tip_moments_nmm: Option<Vec<Vec<f64>>>,
    #[serde(default)]
    samples: Option<usize>,
}

fn yes() -> bool {
    true
}

fn parse<'a, T: Deserialize<'a>>(body: &'a str) -> Result<T, String> {
    serde_json::from_str(body).map_err(|e| format!("bad request JSON: {e}"))
}

fn mm(p: &[f64; 3]) -> [f64; 3] {
    p.map(|v| v * 1e3)
}

/// Rows of three finite numbers, one per module (JSON has no NaN; the check is for safety).
fn triples(what: &str, rows: &[Vec<f64>]) -> Result<Vec<[f64; 3]>, String> {
    rows.iter()
        .enumerate()
        .map(|(n, row)| {
            let t: [f64; 3] = row.as_slice().try_into().map_err(|_| {
                format!(
                    "{what}: module {} has {} numbers, expected 3",
                    n + 1,
                    row.len()
                )
            })?;
            if !t.iter().all(|v| v.is_finite()) {
                return Err(format!("{what}: module {} has a non-finite number", n + 1));
            }
            Ok(t)
        })
        .collect()
}

/// Tip forces \[N\] and moments \[N·mm\] per module (world frame) → [`Loads`].
fn tip_loads(
    modules: usize,
    forces_n: &Option<Vec<Vec<f64>>>,
    moments_nmm: &Option<Vec<Vec<f64>>>,
) -> Result<Loads, String> {
    let mut per_module = vec![([0.0; 3], [0.0; 3]); modules];
    for (what, rows, scale, slot) in [
        ("tip_forces_n", forces_n, 1.0, 0),
        ("tip_moments_nmm", moments_nmm, 1e-3, 1),
    ] {
        let Some(rows) = rows else { continue };
        if rows.len() != modules {
            return Err(format!(
                "{what}: the robot has {modules} modules, the request gives {} rows",
                rows.len()
            ));
        }
        for (n, row) in triples(what, rows)?.iter().enumerate() {
            let v = row.map(|x| x * scale);
            if slot == 0 {
                per_module[n].0 = v;
            } else {
                per_module[n].1 = v;
            }
        }
    }
    Ok(Loads::at_tips(&per_module))
}

/// Backbone samples per module: origin \[mm\] and section axes (the frame's x and z columns) at
/// `samples + 1` evenly spaced arc fractions, for the page to draw arcs, chamber lines and rings.
fn shape(arm: &Arm, qs: &[Vec3<f64>], samples: Option<usize>) -> Result<Value, String> {
    let samples = samples.unwrap_or(DEFAULT_SAMPLES);
    if samples == 0 || samples > MAX_SAMPLES {
        return Err(format!("samples must be 1..={MAX_SAMPLES}, got {samples}"));
    }
    let twists: Vec<f64> = arm.robot().modules.iter().map(|m| m.twist_rad).collect();
    let bases = chain(&twists, qs);
    let modules: Vec<Value> = qs
        .iter()
        .zip(&bases)
        .map(|(q, base)| {
            let frames: Vec<Transform<f64>> = (0..=samples)
                .map(|i| base.compose(&arc_transform(q, i as f64 / samples as f64)))
                .collect();
            let col = |f: &Transform<f64>, c: usize| {
                [f.rotation[(0, c)], f.rotation[(1, c)], f.rotation[(2, c)]]
            };
            json!({
                "points_mm": frames.iter().map(|f| mm(&f.translation.into())).collect::<Vec<_>>(),
                "x_axes": frames.iter().map(|f| col(f, 0)).collect::<Vec<_>>(),
                "z_axes": frames.iter().map(|f| col(f, 2)).collect::<Vec<_>>(),
            })
        })
        .collect();
    Ok(Value::Array(modules))
}

fn arc_json(a: &Arc, q: &[f64; 3]) -> Value {
    json!({
        "kappa_per_m": a.kappa_per_m,
        "phi_deg": a.phi_rad.to_degrees(),
        "length_mm": a.length_m * 1e3,
        "q": q,
    })
}

impl Robots {
    /// The built-in robots plus `default` (a built-in name or a TOML file, loaded now so a bad
    /// file fails at start-up).
    pub fn new(default: &str) -> anyhow::Result<Robots> {
        let mut named = Vec::new();
        for name in softarm::builtin_names() {
            named.push((name.to_string(), robot_cmd::load(name)?));
        }
        if !named.iter().any(|(n, _)| n == default) {
            named.push((default.to_string(), robot_cmd::load(default)?));
        }
        // Fail now rather than at the first request when the robot cannot do statics.
        robot_cmd::load_arm(default)?;
        Ok(Robots {
            default: default.to_string(),
            named,
            arms: Mutex::new(HashMap::new()),
        })
    }

    /// The description of a request's `robot`: a known name, else TOML text.
    fn robot(&self, robot: &Option<String>) -> Result<(String, Robot), String> {
        let key = robot.as_deref().unwrap_or(&self.default);
        if let Some((name, r)) = self.named.iter().find(|(n, _)| n == key) {
            return Ok((name.clone(), r.clone()));
        }
        // A name has no line breaks and no `=`; anything else is read as a description.
        if !key.contains('\n') && !key.contains('=') {
            let names: Vec<&str> = self.named.iter().map(|(n, _)| n.as_str()).collect();
            return Err(format!(
                "unknown robot {key:?}: give one of {} or a robot description (TOML text)",
                names.join(", ")
            ));
        }
        let r = Robot::from_toml_str(key, "the request's robot").map_err(|e| e.to_string())?;
        Ok((r.name.clone(), r))
    }

    /// The prepared arm of a request's `robot`, gravity on or off (cached).
    fn arm(&self, robot: &Option<String>, gravity: bool) -> Result<Shared<Arm>, String> {
        let key = (
            robot.clone().unwrap_or_else(|| self.default.clone()),
            gravity,
        );
        if let Some(arm) = self.lock().get(&key) {
            return Ok(Shared::clone(arm));
        }
        let (name, mut r) = self.robot(robot)?;
        if !gravity {
            r.gravity_m_s2 = [0.0; 3];
        }
        let arm = Shared::new(Arm::from_description(r).map_err(|e| format!("robot {name}: {e}"))?);
        let mut arms = self.lock();
        if arms.len() >= MAX_CACHED_TEXTS + 2 * self.named.len() {
            let named = &self.named;
            arms.retain(|(k, _), _| named.iter().any(|(n, _)| n == k));
        }
        arms.insert(key, Shared::clone(&arm));
        Ok(arm)
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<(String, bool), Shared<Arm>>> {
        // A poisoned cache only means another request panicked mid-insert: the map is still valid.
        self.arms.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// `GET /api/robots`: `{"default": name, "robots": [names]}`.
    pub fn list_json(&self) -> String {
        json!({
            "default": self.default,
            "robots": self.named.iter().map(|(n, _)| n).collect::<Vec<_>>(),
        })
        .to_string()
    }

    /// `POST /api/robot`: the resolved description in file units, for the page's controls.
    pub fn describe(&self, body: &str) -> Result<String, String> {
        let req: RobotRequest = parse(body)?;
        let (_, r) = self.robot(&req.robot)?;
        // Statics must work too (a description can validate yet give a singular layout).
        self.arm(&req.robot, true)?;
        let modules: Vec<Value> = r
            .modules
            .iter()
            .map(|m| {
                json!({
                    "length_mm": m.length_m * 1e3,
                    "outer_radius_mm": m.outer_radius_m * 1e3,
                    "passage_radius_mm": m.passage_radius_m * 1e3,
                    "max_pressure_kpa": m.max_pressure_pa / 1e3,
                    "twist_deg": m.twist_rad.to_degrees(),
                    "tracked_point_mm": mm(&m.tracked_point_m),
                    "chambers": m.chambers.iter().map(|c| json!({
                        "channel": c.channel + 1,
                        "centre_mm": mm(&c.centre_m()),
                        "inner_radius_mm": c.inner_radius_m * 1e3,
                        "outer_radius_mm": c.outer_radius_m * 1e3,
                    })).collect::<Vec<_>>(),
                    "tip_bodies": m.tip_bodies.iter().map(|b| json!({
                        "mass_g": b.mass_kg * 1e3,
                        "offset_mm": mm(&b.offset_m),
                    })).collect::<Vec<_>>(),
                })
            })
            .collect();
        Ok(json!({
            "name": r.name,
            "gravity_m_s2": r.gravity_m_s2,
            "channels": softarm::robot::CHANNELS,
            "modules": modules,
            "warnings": r.warnings,
        })
        .to_string())
    }

    /// `POST /api/forward`: equilibrium under channel pressures \[kPa\] (MODEL.md §6).
    pub fn forward(&self, body: &str) -> Result<String, String> {
        let req: ForwardRequest = parse(body)?;
        let pressures_kpa = triples("pressures_kpa", &req.pressures_kpa)?;
        let arm = self.arm(&req.robot, req.gravity)?;
        let loads = tip_loads(arm.module_count(), &req.tip_forces_n, &req.tip_moments_nmm)?;
        let pressures_pa: Vec<[f64; 3]> =
            pressures_kpa.iter().map(|p| p.map(|v| v * 1e3)).collect();
        let sol = arm
            .forward_statics(&pressures_pa, &loads, &ForwardOptions::default())
            .map_err(|e| e.to_string())?;
        let qs: Vec<Vec3<f64>> = sol.q.iter().map(|q| Vec3::from(*q)).collect();
        Ok(json!({
            "tips_mm": sol.tracked_world_m.iter().map(mm).collect::<Vec<_>>(),
            "ends_mm": sol.tips_world_m.iter().map(mm).collect::<Vec<_>>(),
            "modules": sol.arcs.iter().zip(&sol.q).map(|(a, q)| arc_json(a, q)).collect::<Vec<_>>(),
            "converged": sol.converged,
            "termination": sol.termination.to_string(),
            "iterations": sol.iterations,
            "residual": sol.residual,
            "min_eigenvalue": sol.min_eigenvalue,
            "stable": sol.stable(),
            "shape": shape(&arm, &qs, req.samples)?,
        })
        .to_string())
    }

    /// `POST /api/inverse`: channel pressures \[kPa\] that hold each module's tracked point at
    /// `tips_mm` (MODEL.md §6).
    pub fn inverse(&self, body: &str) -> Result<String, String> {
        let req: InverseRequest = parse(body)?;
        let tips_mm = triples("tips_mm", &req.tips_mm)?;
        let arm = self.arm(&req.robot, req.gravity)?;
        let loads = tip_loads(arm.module_count(), &req.tip_forces_n, &req.tip_moments_nmm)?;
        let points_m: Vec<[f64; 3]> = tips_mm.iter().map(|p| p.map(|v| v / 1e3)).collect();
        let sol = arm
            .inverse_statics(&points_m, &loads)
            .map_err(|e| e.to_string())?;
        let qs: Vec<Vec3<f64>> = sol.modules.iter().map(|m| Vec3::from(m.q)).collect();
        let modules: Vec<Value> = sol
            .modules
            .iter()
            .map(|m| {
                let mut v = arc_json(&m.arc, &m.q);
                v["status"] = json!(m.status);
                v
            })
            .collect();
        Ok(json!({
            "pressures_kpa": sol.modules.iter().map(|m| m.pressures_pa.map(|p| p / 1e3)).collect::<Vec<_>>(),
            "feasible": sol.modules.iter().map(|m| m.feasible).collect::<Vec<_>>(),
            "all_feasible": sol.feasible(),
            "modules": modules,
            "ends_mm": sol.modules.iter().map(|m| mm(&m.tip_world_m)).collect::<Vec<_>>(),
            "shape": shape(&arm, &qs, req.samples)?,
        })
        .to_string())
    }
}
