//! External loads from Python: `{"forces": F, "moments": M, "points": P}` with F \[N\] and M
//! \[N·m\] in the world frame and P \[m\] in each module's tip frame (where its force acts;
//! without `"points"`, the robot's default load point, `load_point_mm` of its description, the
//! tip by default), each of shape `(n_modules, 3)` (the same for every pose) or
//! `(n_poses, n_modules, 3)`.

use pyo3::prelude::*;
use pyo3::types::PyDict;
use softarm::loads::{Loads, ModuleWrench};
use softarm::Robot;

use crate::arrays::{triples, Triples};
use crate::errors;

/// Per-pose tip loads of a batch.
pub enum BatchLoads {
    /// The same loads for every pose.
    Shared(Loads),
    /// One `Loads` per pose.
    PerPose(Vec<Loads>),
}

impl BatchLoads {
    /// The loads of pose i.
    pub fn pose(&self, i: usize) -> &Loads {
        match self {
            BatchLoads::Shared(l) => l,
            BatchLoads::PerPose(v) => &v[i],
        }
    }
}

/// Reads the `loads` argument for a batch of `poses` poses (`single`: the batch had no pose
/// axis, so per-pose loads must not have one either).
pub fn batch_loads(
    loads: Option<&Bound<'_, PyAny>>,
    robot: &Robot,
    poses: usize,
    single: bool,
) -> PyResult<BatchLoads> {
    let modules = robot.modules().len();
    let Some(loads) = loads.filter(|l| !l.is_none()) else {
        return Ok(BatchLoads::Shared(Loads::none()));
    };
    let dict = loads.cast::<PyDict>().map_err(|_| {
        errors::value(
            "loads must be None or a dict {\"forces\": N, \"moments\": N·m, \"points\": m}",
        )
    })?;
    let mut forces: Option<Triples> = None;
    let mut moments: Option<Triples> = None;
    let mut points: Option<Triples> = None;
    for (key, value) in dict.iter() {
        let key: String = key
            .extract()
            .map_err(|_| errors::value("loads: keys must be strings"))?;
        let parsed = triples(&value, &format!("loads[{key:?}]"), modules, 1.0)?;
        if !parsed.single && (single || parsed.poses != poses) {
            return Err(errors::value(format!(
                "loads[{key:?}] has {} poses, the batch has {}",
                parsed.poses,
                if single {
                    "no pose axis".to_string()
                } else {
                    poses.to_string()
                }
            )));
        }
        match key.as_str() {
            "forces" => forces = Some(parsed),
            "moments" => moments = Some(parsed),
            "points" => points = Some(parsed),
            _ => {
                return Err(errors::value(format!(
                    "loads: unknown key {key:?} (expected \"forces\" [N], \"moments\" [N·m], \"points\" [m, tip frame])"
                )))
            }
        }
    }
    let zero = [[0.0; 3]];
    let at = |t: &Option<Triples>, i: usize, n: usize| match t {
        None => zero[0],
        Some(t) if t.single => t.data[n],
        Some(t) => t.pose(i)[n],
    };
    let of_pose = |i: usize| {
        let per_module: Vec<ModuleWrench> = (0..modules)
            .map(|n| ModuleWrench {
                force_world_n: at(&forces, i, n),
                moment_world_nm: at(&moments, i, n),
                point_tip_m: points.as_ref().map(|_| at(&points, i, n)),
            })
            .collect();
        Loads::at_points(robot, &per_module)
    };
    let shared = [&forces, &moments, &points]
        .iter()
        .all(|t| t.as_ref().is_none_or(|t| t.single));
    Ok(if shared {
        BatchLoads::Shared(of_pose(0))
    } else {
        BatchLoads::PerPose((0..poses).map(of_pose).collect())
    })
}
