//! The workspace: tracked-point positions reachable with pressures within the bounds.

use super::{Arm, ForwardOptions, StaticsError};
use crate::loads::Loads;
use crate::robot::CHANNELS;
use rayon::prelude::*;

/// One sample of the workspace: the pressures and the equilibrium's tracked points.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct WorkspaceSample {
    /// Channel pressures \[Pa\] per module, within `[min_pressure, max_pressure]`.
    pub pressures_pa: Vec<[f64; CHANNELS]>,
    /// Tracked point of each module in the world \[m\].
    pub tracked_world_m: Vec<[f64; 3]>,
}

/// The radical inverse of `i` in base `b` (a Halton coordinate in [0, 1)).
fn radical_inverse(mut i: u64, b: u64) -> f64 {
    let (mut x, mut f) = (0.0, 1.0 / b as f64);
    while i > 0 {
        x += (i % b) as f64 * f;
        i /= b;
        f /= b as f64;
    }
    x
}

const PRIMES: [u64; 24] = [
    2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53, 59, 61, 67, 71, 73, 79, 83, 89,
];

impl Arm {
    /// `samples` points of the workspace under gravity, tip bodies and `loads`: the pressures are
    /// a Halton sequence over the box of every channel's `[min_pressure, max_pressure]` (the
    /// corners of the box first: `2^(3N)` of them when `samples` allows, so the extremes of the
    /// workspace are in it), each solved by forward statics from the straight pose, in parallel.
    /// Pressures whose forward statics does not converge, or converges to an unstable equilibrium
    /// (one an arm cannot be held in: it would settle elsewhere), are left out.
    ///
    /// # Errors
    /// Invalid loads, or an arm of more than 8 modules (the Halton bases run out).
    pub fn workspace(
        &self,
        samples: usize,
        loads: &Loads,
    ) -> Result<Vec<WorkspaceSample>, StaticsError> {
        let nmod = self.module_count();
        self.validate_inputs(nmod, loads)?;
        let dim = CHANNELS * nmod;
        if dim > PRIMES.len() {
            return Err(StaticsError::Loads(format!(
                "workspace sampling supports up to {} modules",
                PRIMES.len() / CHANNELS
            )));
        }
        let corners = if dim < 20 && samples >= 1 << dim {
            1usize << dim
        } else {
            0
        };
        let options = ForwardOptions::default();
        let sample = |i: usize| -> Option<WorkspaceSample> {
            let unit: Vec<f64> = if i < corners {
                (0..dim).map(|d| ((i >> d) & 1) as f64).collect()
            } else {
                let k = (i - corners + 1) as u64;
                (0..dim).map(|d| radical_inverse(k, PRIMES[d])).collect()
            };
            let pressures: Vec<[f64; CHANNELS]> = self
                .robot
                .modules
                .iter()
                .enumerate()
                .map(|(n, m)| {
                    std::array::from_fn(|k| {
                        m.min_pressure_pa
                            + (m.max_pressure_pa - m.min_pressure_pa) * unit[CHANNELS * n + k]
                    })
                })
                .collect();
            let sol = self.forward_statics(&pressures, loads, &options).ok()?;
            sol.stable().then_some(WorkspaceSample {
                pressures_pa: pressures,
                tracked_world_m: sol.tracked_world_m,
            })
        };
        Ok((0..samples).into_par_iter().filter_map(sample).collect())
    }
}
