//! External tip loads from Python: `{"forces": F, "moments": M}` with F \[N\] and M \[N·m\] in
//! the world frame, each of shape `(n_modules, 3)` (the same for every pose) or
//! `(n_poses, n_modules, 3)`, applied at each module's tip.

use pyo3::prelude::*;
use pyo3::types::PyDict;
use softarm::loads::Loads;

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
    modules: usize,
    poses: usize,
    single: bool,
) -> PyResult<BatchLoads> {
    let Some(loads) = loads.filter(|l| !l.is_none()) else {
        return Ok(BatchLoads::Shared(Loads::none()));
    };
    let dict = loads.cast::<PyDict>().map_err(|_| {
        errors::value("loads must be None or a dict {\"forces\": N, \"moments\": N·m}")
    })?;
    let mut forces: Option<Triples> = None;
    let mut moments: Option<Triples> = None;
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
            _ => {
                return Err(errors::value(format!(
                    "loads: unknown key {key:?} (expected \"forces\" [N] and/or \"moments\" [N·m])"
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
        let per_module: Vec<([f64; 3], [f64; 3])> = (0..modules)
            .map(|n| (at(&forces, i, n), at(&moments, i, n)))
            .collect();
        Loads::at_tips(&per_module)
    };
    let shared =
        forces.as_ref().is_none_or(|t| t.single) && moments.as_ref().is_none_or(|t| t.single);
    Ok(if shared {
        BatchLoads::Shared(of_pose(0))
    } else {
        BatchLoads::PerPose((0..poses).map(of_pose).collect())
    })
}
