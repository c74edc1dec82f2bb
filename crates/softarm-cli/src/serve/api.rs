//! The JSON API of `softarm serve` (documented in `docs/api.md`): request and response types and
//! the calls into the library's statics. Every handler takes the request body and returns the
//! response JSON or a message for a 400; robots are resolved once and their [`Arm`]s cached.
//!
//! A request's CPU time is bounded by size limits checked before any solve: robot descriptions
//! sent as TOML text have at most [`MAX_MODULES`] modules, [`MAX_CHAMBERS_PER_MODULE`] chambers
//! and [`MAX_TIP_BODIES_PER_MODULE`] tip bodies per module, and a drawn shape at most
//! [`MAX_DRAWN_POINTS`] points (`docs/api.md`, "Limits").

use std::collections::HashMap;
use std::sync::{Arc as Shared, Mutex};

use serde::Deserialize;
use serde_json::{json, Value};
use softarm::kinematics::Arc;
use softarm::loads::{Loads, ModuleWrench};
use softarm::shape::{arm_shape, in_section, SectionMap, SectionOutlines, ShapeOptions};
use softarm::statics::{Arm, BoundedOptions, BoundedTarget, ForwardOptions};
use softarm::{Robot, RobotSpec};

use crate::robot_cmd;

/// Backbone segments per module when the request does not say (`samples`).
const DEFAULT_SAMPLES: usize = 24;
/// Most backbone segments per module a request may ask for.
const MAX_SAMPLES: usize = 500;
/// Section rings per module when the request does not say (`rings`), and at most.
const DEFAULT_RINGS: usize = 5;
const MAX_RINGS: usize = 50;
/// Points per drawn section ring.
const RING_POINTS: usize = 40;
/// Most modules of a robot description sent as TOML text in a request.
pub const MAX_MODULES: usize = 64;
/// Most chambers per module (explicit ones plus a triad) of a description sent in a request.
pub const MAX_CHAMBERS_PER_MODULE: usize = 12;
/// Most tip bodies per module of a description sent in a request.
pub const MAX_TIP_BODIES_PER_MODULE: usize = 16;
/// Most points of a drawn shape: per module `(1 + chambers) × (samples + 1)` on the backbone and
/// chamber axes plus `rings × 40` on the section rings.
pub const MAX_DRAWN_POINTS: usize = 100_000;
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
    load_points_mm: Option<Vec<Vec<f64>>>,
    #[serde(default)]
    samples: Option<usize>,
    #[serde(default)]
    rings: Option<usize>,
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
    load_points_mm: Option<Vec<Vec<f64>>>,
    #[serde(default)]
    samples: Option<usize>,
    #[serde(default)]
    rings: Option<usize>,
}

/// `POST /api/workspace`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct WorkspaceRequest {
    robot: Option<String>,
    #[serde(default = "yes")]
    gravity: bool,
    #[serde(default)]
    tip_forces_n: Option<Vec<Vec<f64>>>,
    #[serde(default)]
    tip_moments_nmm: Option<Vec<Vec<f64>>>,
    #[serde(default)]
    load_points_mm: Option<Vec<Vec<f64>>>,
    /// Pressure samples (each gives one point per module).
    #[serde(default)]
    points: Option<usize>,
}

/// Workspace samples when the request does not say.
const DEFAULT_WORKSPACE_SAMPLES: usize = 2000;
/// Most workspace points (samples × modules) in one answer: each is a forward solve.
pub const MAX_WORKSPACE_POINTS: usize = 20_000;

/// `POST /api/section`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SectionRequest {
    robot: Option<String>,
    /// From 1 at the base.
    module: usize,
    kappa_per_m: f64,
    phi_deg: f64,
    length_mm: f64,
    #[serde(default)]
    grid: Option<usize>,
}

/// Cells per side of the energy-density grid when the request does not say, and at most.
const DEFAULT_GRID: usize = 48;
const MAX_GRID: usize = 400;
/// Points per drawn section outline.
const OUTLINE_POINTS: usize = 96;

fn yes() -> bool {
    true
}

/// Longest parser message an answer quotes \[characters\]: serde quotes an unknown key whole,
/// and a request may carry one of any length.
const MAX_PARSE_MESSAGE_CHARS: usize = 300;

fn parse<'a, T: Deserialize<'a>>(body: &'a str) -> Result<T, String> {
    serde_json::from_str(body).map_err(|e| {
        let message = e.to_string();
        match message.char_indices().nth(MAX_PARSE_MESSAGE_CHARS) {
            None => format!("bad request JSON: {message}"),
            Some((cut, _)) => format!(
                "bad request JSON: {}… (message cut) at line {} column {}",
                &message[..cut],
                e.line(),
                e.column()
            ),
        }
    })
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

/// Forces \[N\] and tip moments \[N·mm\] per module (world frame), each force at its load point
/// (module tip frame \[mm\]; without `load_points_mm` the robot's default load point) →
/// [`Loads`].
fn tip_loads(
    robot: &softarm::Robot,
    forces_n: &Option<Vec<Vec<f64>>>,
    moments_nmm: &Option<Vec<Vec<f64>>>,
    points_mm: &Option<Vec<Vec<f64>>>,
) -> Result<Loads, String> {
    let modules = robot.modules().len();
    let mut per_module = vec![ModuleWrench::default(); modules];
    for (what, rows, scale, slot) in [
        ("tip_forces_n", forces_n, 1.0, 0),
        ("tip_moments_nmm", moments_nmm, 1e-3, 1),
        ("load_points_mm", points_mm, 1e-3, 2),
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
            match slot {
                0 => per_module[n].force_world_n = v,
                1 => per_module[n].moment_world_nm = v,
                _ => per_module[n].point_tip_m = Some(v),
            }
        }
    }
    Ok(Loads::at_points(robot, &per_module))
}

/// The drawing options of a request's `samples` and `rings`, checked against the limits before
/// any solve (the drawing of a long arm at fine sampling is the largest part of an answer).
fn drawing(
    robot: &Robot,
    samples: Option<usize>,
    rings: Option<usize>,
) -> Result<ShapeOptions, String> {
    let samples = samples.unwrap_or(DEFAULT_SAMPLES);
    if samples == 0 || samples > MAX_SAMPLES {
        return Err(format!("samples must be 1..={MAX_SAMPLES}, got {samples}"));
    }
    let rings = rings.unwrap_or(DEFAULT_RINGS);
    if rings > MAX_RINGS {
        return Err(format!("rings must be 0..={MAX_RINGS}, got {rings}"));
    }
    let points: usize = robot
        .modules()
        .iter()
        .map(|m| (1 + m.chambers().len()) * (samples + 1) + rings * RING_POINTS)
        .sum();
    if points > MAX_DRAWN_POINTS {
        return Err(format!(
            "the drawing would have {points} points, at most {MAX_DRAWN_POINTS}: \
             ask for fewer samples ({samples}) or rings ({rings})"
        ));
    }
    Ok(ShapeOptions {
        arc_points: samples + 1,
        rings,
        ring_points: RING_POINTS,
    })
}

/// The drawn shape at configurations `qs` ([`arm_shape`]): per module the backbone, chamber axes,
/// deformed section rings, tip bodies and tracked point \[mm\]. `Err(msg)` when the pose cannot
/// be drawn (a section folded by the flexure map: a non-converged iterate at the domain boundary),
/// which does not make the statics answer wrong.
fn shape(robot: &Robot, qs: &[[f64; 3]], options: &ShapeOptions) -> Result<Value, String> {
    let shape = arm_shape(robot, qs, options).map_err(|e| e.to_string())?;
    let polyline = |p: &[[f64; 3]]| p.iter().map(mm).collect::<Vec<_>>();
    let modules = shape
        .modules
        .iter()
        .zip(robot.modules())
        .map(|(s, m)| {
            json!({
                "backbone_mm": polyline(&s.backbone_m),
                "chamber_axes_mm": s.chamber_axes_m.iter().map(|a| polyline(a)).collect::<Vec<_>>(),
                "chamber_channels": m.chambers().iter().map(|c| c.channel() + 1).collect::<Vec<_>>(),
                "rings_mm": s.rings_m.iter().map(|r| polyline(r)).collect::<Vec<_>>(),
                "ring_fractions": s.ring_fractions,
                "tip_bodies_mm": polyline(&s.tip_bodies_m),
                "tracked_point_mm": mm(&s.tracked_point_m),
            })
        })
        .collect();
    Ok(Value::Array(modules))
}

/// Adds `shape` (or `shape: null` and `shape_error`) to an answer.
fn with_shape(mut answer: Value, shape: Result<Value, String>) -> Value {
    match shape {
        Ok(s) => answer["shape"] = s,
        Err(e) => {
            answer["shape"] = Value::Null;
            answer["shape_error"] = json!(e);
        }
    }
    answer
}

fn arc_json(a: &Arc, q: &[f64; 3]) -> Value {
    json!({
        "kappa_per_m": a.kappa_per_m,
        "phi_deg": a.phi_rad.to_degrees(),
        "length_mm": a.length_m * 1e3,
        "q": q,
    })
}

/// A description sent in a request against the size limits ([`MAX_MODULES`],
/// [`MAX_CHAMBERS_PER_MODULE`], [`MAX_TIP_BODIES_PER_MODULE`]), before it is validated or solved.
fn within_limits(spec: &RobotSpec) -> Result<(), String> {
    let n = spec.modules.len();
    if n > MAX_MODULES {
        return Err(format!(
            "the request's robot has {n} modules; the server accepts at most {MAX_MODULES}"
        ));
    }
    for (i, m) in spec.modules.iter().enumerate() {
        let chambers = m.chambers.len() + if m.chamber_triad.is_some() { 3 } else { 0 };
        if chambers > MAX_CHAMBERS_PER_MODULE {
            return Err(format!(
                "the request's robot: module {} has {chambers} chambers; the server accepts at most {MAX_CHAMBERS_PER_MODULE}",
                i + 1
            ));
        }
        if m.tip_bodies.len() > MAX_TIP_BODIES_PER_MODULE {
            return Err(format!(
                "the request's robot: module {} has {} tip bodies; the server accepts at most {MAX_TIP_BODIES_PER_MODULE}",
                i + 1,
                m.tip_bodies.len()
            ));
        }
    }
    Ok(())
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
        const ORIGIN: &str = "the request's robot";
        let spec = RobotSpec::from_toml_str(key, ORIGIN).map_err(|e| e.to_string())?;
        within_limits(&spec)?;
        let r = Robot::from_spec(&spec, ORIGIN).map_err(|e| e.to_string())?;
        Ok((r.name().to_string(), r))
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
            r = r.with_gravity_m_s2([0.0; 3]).map_err(|e| e.to_string())?;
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
            .modules()
            .iter()
            .map(|m| {
                json!({
                    "length_mm": m.length_m() * 1e3,
                    "outer_radius_mm": m.outer_radius_m() * 1e3,
                    "passage_radius_mm": m.passage_radius_m() * 1e3,
                    "max_pressure_kpa": m.max_pressure_pa() / 1e3,
                    "twist_deg": m.twist_rad().to_degrees(),
                    "tracked_point_mm": mm(&m.tracked_point_m()),
                    "chambers": m.chambers().iter().map(|c| json!({
                        "channel": c.channel() + 1,
                        "centre_mm": mm(&c.centre_m()),
                        "inner_radius_mm": c.inner_radius_m() * 1e3,
                        "outer_radius_mm": c.outer_radius_m() * 1e3,
                    })).collect::<Vec<_>>(),
                    "tip_bodies": m.tip_bodies().iter().map(|b| json!({
                        "mass_g": b.mass_kg() * 1e3,
                        "offset_mm": mm(&b.offset_m()),
                    })).collect::<Vec<_>>(),
                })
            })
            .collect();
        Ok(json!({
            "name": r.name(),
            "gravity_m_s2": r.gravity_m_s2(),
            "channels": softarm::robot::CHANNELS,
            "modules": modules,
            "warnings": r.warnings(),
        })
        .to_string())
    }

    /// `POST /api/forward`: equilibrium under channel pressures \[kPa\] (MODEL.md §6).
    pub fn forward(&self, body: &str) -> Result<String, String> {
        let req: ForwardRequest = parse(body)?;
        let pressures_kpa = triples("pressures_kpa", &req.pressures_kpa)?;
        let arm = self.arm(&req.robot, req.gravity)?;
        let loads = tip_loads(
            arm.robot(),
            &req.tip_forces_n,
            &req.tip_moments_nmm,
            &req.load_points_mm,
        )?;
        let drawing = drawing(arm.robot(), req.samples, req.rings)?;
        let pressures_pa: Vec<[f64; 3]> =
            pressures_kpa.iter().map(|p| p.map(|v| v * 1e3)).collect();
        let sol = arm
            .forward_statics(&pressures_pa, &loads, &ForwardOptions::default())
            .map_err(|e| e.to_string())?;
        let drawn = shape(arm.robot(), &sol.q, &drawing);
        let answer = json!({
            "tips_mm": sol.tracked_world_m.iter().map(mm).collect::<Vec<_>>(),
            "ends_mm": sol.tips_world_m.iter().map(mm).collect::<Vec<_>>(),
            "modules": sol.arcs.iter().zip(&sol.q).map(|(a, q)| arc_json(a, q)).collect::<Vec<_>>(),
            "converged": sol.converged,
            "termination": sol.stop_reason(),
            "iterations": sol.iterations,
            "residual": sol.residual,
            "min_eigenvalue": sol.min_eigenvalue,
            "stable": sol.stable(),
        });
        Ok(with_shape(answer, drawn).to_string())
    }

    /// `POST /api/inverse`: channel pressures \[kPa\] that hold each module's tracked point at
    /// `tips_mm` (MODEL.md §6).
    pub fn inverse(&self, body: &str) -> Result<String, String> {
        let req: InverseRequest = parse(body)?;
        let tips_mm = triples("tips_mm", &req.tips_mm)?;
        let arm = self.arm(&req.robot, req.gravity)?;
        let loads = tip_loads(
            arm.robot(),
            &req.tip_forces_n,
            &req.tip_moments_nmm,
            &req.load_points_mm,
        )?;
        let drawing = drawing(arm.robot(), req.samples, req.rings)?;
        let points_m: Vec<[f64; 3]> = tips_mm.iter().map(|p| p.map(|v| v / 1e3)).collect();
        let sol = arm
            .inverse_statics(&points_m, &loads)
            .map_err(|e| e.to_string())?;
        let qs: Vec<[f64; 3]> = sol.modules.iter().map(|m| m.q).collect();
        let drawn = shape(arm.robot(), &qs, &drawing);
        let modules: Vec<Value> = sol
            .modules
            .iter()
            .map(|m| {
                let mut v = arc_json(&m.arc, &m.q);
                v["status"] = json!(m.infeasibility.to_string());
                v
            })
            .collect();
        let answer = json!({
            "pressures_kpa": sol.modules.iter().map(|m| m.pressures_pa.map(|p| p / 1e3)).collect::<Vec<_>>(),
            "feasible": sol.modules.iter().map(|m| m.feasible()).collect::<Vec<_>>(),
            "all_feasible": sol.feasible(),
            "modules": modules,
            "ends_mm": sol.modules.iter().map(|m| mm(&m.tip_world_m)).collect::<Vec<_>>(),
        });
        Ok(with_shape(answer, drawn).to_string())
    }

    /// `POST /api/inverse_bounded`: channel pressures \[kPa\] within each module's
    /// `[min_pressure_kpa, max_pressure_kpa]` whose equilibrium brings the tracked points closest
    /// to `tips_mm` (the exact inverse when that is within the bounds, else the nearest reachable
    /// point), with the achieved points and their distance from the targets.
    pub fn inverse_bounded(&self, body: &str) -> Result<String, String> {
        let req: InverseRequest = parse(body)?;
        let tips_mm = triples("tips_mm", &req.tips_mm)?;
        let arm = self.arm(&req.robot, req.gravity)?;
        let loads = tip_loads(
            arm.robot(),
            &req.tip_forces_n,
            &req.tip_moments_nmm,
            &req.load_points_mm,
        )?;
        let drawing = drawing(arm.robot(), req.samples, req.rings)?;
        let targets: Vec<BoundedTarget> = tips_mm
            .iter()
            .enumerate()
            .map(|(n, p)| BoundedTarget::new(n, p.map(|v| v / 1e3)))
            .collect();
        let sol = arm
            .bounded_inverse_statics(&targets, &loads, &BoundedOptions::default())
            .map_err(|e| e.to_string())?;
        let drawn = shape(arm.robot(), &sol.q, &drawing);
        let answer = json!({
            "pressures_kpa": sol.pressures_pa.iter().map(|p| p.map(|v| v / 1e3)).collect::<Vec<_>>(),
            "targets_mm": tips_mm,
            "achieved_mm": sol.tracked_world_m.iter().map(mm).collect::<Vec<_>>(),
            "residual_mm": sol.residual_m.iter().map(|r| r.map(|v| v * 1e3)).collect::<Vec<_>>(),
            "active_bounds": sol.active.iter().map(crate::bounded_cmd::active_text).collect::<Vec<_>>(),
            "modules": sol.q.iter().map(|q| arc_json(&Arc::from_q(&(*q).into()), q)).collect::<Vec<_>>(),
            "converged": sol.converged,
            "status": sol.termination.to_string(),
        });
        Ok(with_shape(answer, drawn).to_string())
    }

    /// `POST /api/workspace`: tracked points \[mm\] of `points` pressure samples within the
    /// bounds (the corners of the pressure box, then a Halton sequence), per module, for the
    /// 3-D view's overlay.
    pub fn workspace(&self, body: &str) -> Result<String, String> {
        let req: WorkspaceRequest = parse(body)?;
        let arm = self.arm(&req.robot, req.gravity)?;
        let loads = tip_loads(
            arm.robot(),
            &req.tip_forces_n,
            &req.tip_moments_nmm,
            &req.load_points_mm,
        )?;
        let samples = req.points.unwrap_or(DEFAULT_WORKSPACE_SAMPLES);
        let n = arm.module_count();
        if samples == 0 || samples.saturating_mul(n) > MAX_WORKSPACE_POINTS {
            return Err(format!(
                "points must be 1..={} for this {n}-module robot (at most {MAX_WORKSPACE_POINTS} \
                 points per answer), got {samples}",
                MAX_WORKSPACE_POINTS / n
            ));
        }
        let points = arm.workspace(samples, &loads).map_err(|e| e.to_string())?;
        let per_module: Vec<Vec<[f64; 3]>> = (0..n)
            .map(|m| points.iter().map(|s| mm(&s.tracked_world_m[m])).collect())
            .collect();
        Ok(json!({
            "samples": samples,
            "converged": points.len(),
            "points_mm": per_module,
        })
        .to_string())
    }

    /// `POST /api/section`: Rivlin's flexure map of one module's cross-section at (κ, φ, l) and
    /// the strain-energy density `(E/6)(I1 − 3)` on a grid over the initial section (MODEL.md §3).
    pub fn section(&self, body: &str) -> Result<String, String> {
        let req: SectionRequest = parse(body)?;
        let (_, robot) = self.robot(&req.robot)?;
        let n = robot.modules().len();
        if req.module == 0 || req.module > n {
            return Err(format!("module must be 1..={n}, got {}", req.module));
        }
        for (what, v) in [
            ("kappa_per_m", req.kappa_per_m),
            ("phi_deg", req.phi_deg),
            ("length_mm", req.length_mm),
        ] {
            if !v.is_finite() {
                return Err(format!("{what} is not a finite number"));
            }
        }
        if req.kappa_per_m < 0.0 {
            return Err("kappa_per_m must be ≥ 0 (phi_deg gives the direction)".into());
        }
        let cells = req.grid.unwrap_or(DEFAULT_GRID);
        if cells == 0 || cells > MAX_GRID {
            return Err(format!("grid must be 1..={MAX_GRID}, got {cells}"));
        }
        let m = &robot.modules()[req.module - 1];
        let q = Arc {
            kappa_per_m: req.kappa_per_m,
            phi_rad: req.phi_deg.to_radians(),
            length_m: req.length_mm / 1e3,
        }
        .to_q();
        let map = SectionMap::new(m, &q).map_err(|e| format!("module {}: {e}", req.module))?;
        let initial = SectionOutlines::new(m, OUTLINE_POINTS);
        let deformed = initial.deformed(&map);
        let mm2 = |p: &[f64; 2]| [p[0] * 1e3, p[1] * 1e3];
        let outlines = |o: &SectionOutlines| {
            let ring = |r: &Vec<[f64; 2]>| r.iter().map(mm2).collect::<Vec<_>>();
            json!({
                "outer": ring(&o.outer),
                "passage": o.passage.as_ref().map(ring),
                "chamber_outer": o.chamber_outer.iter().map(ring).collect::<Vec<_>>(),
                "chamber_inner": o.chamber_inner.iter().map(ring).collect::<Vec<_>>(),
            })
        };
        // Grid over the initial square [−r_So, r_So]²: node positions after the map, density at
        // cell centres inside Ω (null outside).
        let r = m.outer_radius_m();
        let h = 2.0 * r / cells as f64;
        let at = |i: usize, j: usize| [-r + i as f64 * h, -r + j as f64 * h];
        let mut nodes = Vec::with_capacity((cells + 1) * (cells + 1));
        for j in 0..=cells {
            for i in 0..=cells {
                nodes.push(map.map(at(i, j)).map(|p| mm2(&p)));
            }
        }
        let mut density = Vec::with_capacity(cells * cells);
        let (mut lo, mut hi, mut integral) = (f64::INFINITY, f64::NEG_INFINITY, 0.0);
        for j in 0..cells {
            for i in 0..cells {
                let c = [-r + (i as f64 + 0.5) * h, -r + (j as f64 + 0.5) * h];
                let w = in_section(m, c)
                    .then(|| map.energy_density_pa(m.youngs_modulus_pa(), c))
                    .flatten();
                if let Some(w) = w {
                    lo = lo.min(w);
                    hi = hi.max(w);
                    integral += w * h * h;
                }
                density.push(w.map(|w| w / 1e3));
            }
        }
        Ok(json!({
            "module": req.module,
            "lambda1": map.lambda1,
            "kappa_per_m": map.kappa_per_m,
            "direction": map.direction,
            "youngs_modulus_kpa": m.youngs_modulus_pa() / 1e3,
            "initial": outlines(&initial),
            "deformed": outlines(&deformed),
            "grid": {
                "cells": cells,
                "cell_mm": h * 1e3,
                "nodes_mm": nodes,
                "density_kpa": density,
            },
            "density_range_kpa": if lo <= hi { json!([lo / 1e3, hi / 1e3]) } else { Value::Null },
            // Midpoint rule of the density over the initial section times l_i: the body energy.
            "body_energy_j": integral * m.length_m(),
        })
        .to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pose that cannot be drawn names the module at fault in `shape_error`: the second here
    /// (the section of module 2 folded by the flexure map).
    #[test]
    fn shape_error_names_the_module_at_fault() {
        let robot = Robot::load("stiff-flop-2016").unwrap();
        let l = robot.modules()[0].length_m();
        let e = shape(
            &robot,
            &[[0.0, 0.0, l], [3.0, 0.0, 0.044]],
            &ShapeOptions::default(),
        )
        .unwrap_err();
        assert!(e.starts_with("module 2: κ·r_So = "), "{e}");
    }
}
