//! The poses a figure draws: read with the CSV rules of `softarm forward` / `softarm inverse`
//! ([`crate::batch::read_poses`]) and solved by the library's statics.

use anyhow::{anyhow, Context};
use softarm::statics::{Arm, ForwardOptions};

use crate::batch::{read_poses, PoseIn};
use crate::input::malformed;

/// Where the poses come from.
#[derive(Debug, Clone, Copy)]
pub enum Source<'a> {
    /// A CSV of channel pressures \[kPa\]: forward statics.
    Pressures(&'a str),
    /// A CSV of tracked-point positions \[mm\]: inverse statics.
    Poses(&'a str),
}

impl<'a> Source<'a> {
    /// The file the poses are read from.
    pub fn file(&self) -> &'a str {
        match self {
            Source::Pressures(f) | Source::Poses(f) => f,
        }
    }
}

/// One solved pose.
#[derive(Debug, Clone, PartialEq)]
pub struct Solved {
    /// The pose id as written.
    pub id: String,
    /// q = (Θx \[rad\], Θz \[rad\], l \[m\]) per module.
    pub qs: Vec<[f64; 3]>,
    /// The given tracked points (world \[m\]) of a `--poses` file; empty for `--pressures`.
    pub given_points_m: Vec<[f64; 3]>,
    /// Channel pressures \[Pa\] per module (given or computed).
    pub pressures_pa: Vec<[f64; 3]>,
}

/// Keeps the poses named in `select` (in the order given; all when empty).
///
/// # Errors
/// A malformed-input error naming a pose id that is not in the file.
pub fn select(poses: Vec<PoseIn>, select: &[String], file: &str) -> anyhow::Result<Vec<PoseIn>> {
    if poses.is_empty() {
        return Err(malformed!("{file}: no pose").into());
    }
    if select.is_empty() {
        return Ok(poses);
    }
    select
        .iter()
        .map(|id| {
            poses.iter().find(|p| &p.id == id).cloned().ok_or_else(|| {
                let ids: Vec<&str> = poses.iter().take(20).map(|p| p.id.as_str()).collect();
                malformed!(
                    "--pose {id}: no pose {id:?} in {file} (poses: {}{})",
                    ids.join(", "),
                    if poses.len() > 20 { ", …" } else { "" }
                )
                .into()
            })
        })
        .collect()
}

/// Reads, selects and solves the poses of `source`: those named in `ids`, else every pose, or
/// only the first with `first_only`.
///
/// # Errors
/// Malformed input (exit 2); a pose whose statics fails or does not converge (exit 1).
pub fn solve(
    arm: &Arm,
    source: Source,
    ids: &[String],
    first_only: bool,
) -> anyhow::Result<Vec<Solved>> {
    let file = source.file();
    let n = arm.module_count();
    let cols = match source {
        Source::Pressures(_) => ["p1_kpa", "p2_kpa", "p3_kpa"],
        Source::Poses(_) => ["x_mm", "y_mm", "z_mm"],
    };
    let mut poses = select(read_poses(file, cols, n)?, ids, file)?;
    if first_only {
        poses.truncate(1);
    }
    poses
        .iter()
        .map(|pose| {
            let values: Vec<[f64; 3]> = pose.modules.iter().map(|m| m.values).collect();
            let what = || format!("{file}: pose {:?}", pose.id);
            match source {
                Source::Pressures(_) => {
                    let p: Vec<[f64; 3]> = values.iter().map(|v| v.map(|x| x * 1e3)).collect();
                    let sol = arm
                        .forward_statics(&p, &pose.loads(arm.robot()), &ForwardOptions::default())
                        .with_context(what)?;
                    if !sol.converged {
                        return Err(anyhow!(
                            "{}: forward statics did not converge ({})",
                            what(),
                            sol.termination
                        ));
                    }
                    Ok(Solved {
                        id: pose.id.clone(),
                        qs: sol.q,
                        given_points_m: vec![],
                        pressures_pa: p,
                    })
                }
                Source::Poses(_) => {
                    let x: Vec<[f64; 3]> = values.iter().map(|v| v.map(|x| x / 1e3)).collect();
                    let sol = arm
                        .inverse_statics(&x, &pose.loads(arm.robot()))
                        .with_context(what)?;
                    Ok(Solved {
                        id: pose.id.clone(),
                        qs: sol.modules.iter().map(|m| m.q).collect(),
                        given_points_m: x,
                        pressures_pa: sol.modules.iter().map(|m| m.pressures_pa).collect(),
                    })
                }
            }
        })
        .collect()
}
