//! Validation of a robot against measured data: how well the model reproduces each
//! trial of a [`DataSet`].
//!
//! Per trial, two independent error measures:
//! * **pressure error** (the paper's measure) — inverse statics at the measured tracked-point
//!   positions (`Arm::inverse_statics`, which places each module's
//!   `Module::tracked_point_m` at them) under the trial's loads gives model pressures; the error
//!   is `|p_model − p_measured|` per channel \[kPa\].
//! * **tip error** — forward statics from the measured pressures (straight-pose start) gives the
//!   tracked points `ForwardSolution::tracked_world_m`; the error is the distance to the measured
//!   position \[mm\], per module.
//!
//! Per module and per split (train, test, all trials — `all` includes trials without a split),
//! the report gives the mean and the maximum: the pressure figures over every (trial, channel)
//! pair, the tip figures over trials. A trial whose inverse statics fails (a pose outside the
//! model's domain) or whose forward statics fails or does not converge is **counted and listed**
//! ([`ValidationReport::failures`]) and left out of that measure only; when no trial of a group
//! could be computed the figures are NaN. Trials are computed in parallel (rayon).

use crate::module_index::ModuleIndex;
use rayon::prelude::*;

use crate::dataset::{DataSet, Split, Trial};
use crate::statics::{Arm, ForwardOptions};

/// Which statics failed for a trial.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FailedStatics {
    /// Inverse statics (positions → pressures).
    Inverse,
    /// Forward statics (pressures → positions).
    Forward,
}

/// A trial that could not be computed.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TrialFailure {
    /// Trial id.
    pub trial: String,
    /// Which computation.
    pub statics: FailedStatics,
    /// Why (the error, or the forward solver's termination reason).
    pub reason: String,
}

/// Errors of one module over a group of trials.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ModuleErrors {
    /// The module (serialised as its number, from 1).
    pub module: ModuleIndex,
    /// Mean absolute pressure error over (trial, channel) \[kPa\].
    pub pressure_mae_kpa: f64,
    /// Largest absolute pressure error \[kPa\].
    pub pressure_max_kpa: f64,
    /// Mean absolute pressure error of the bounded inverse over (trial, channel) \[kPa\].
    pub bounded_pressure_mae_kpa: f64,
    /// Largest absolute pressure error of the bounded inverse \[kPa\].
    pub bounded_pressure_max_kpa: f64,
    /// Mean tracked-point distance \[mm\].
    pub tip_mae_mm: f64,
    /// Largest tracked-point distance \[mm\].
    pub tip_max_mm: f64,
    /// Trials in the group.
    pub trials: usize,
    /// Trials of the group whose inverse statics failed (no pressure error).
    pub inverse_failed: usize,
    /// Trials of the group whose forward statics failed or did not converge (no tip error).
    pub forward_failed: usize,
}

/// The validation report.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ValidationReport {
    /// Trials with `split = train`, per module.
    pub train: Vec<ModuleErrors>,
    /// Trials with `split = test`, per module.
    pub test: Vec<ModuleErrors>,
    /// Every trial, per module.
    pub all: Vec<ModuleErrors>,
    /// Trials that could not be computed, in data-set order.
    pub failures: Vec<TrialFailure>,
}

/// Per-trial results: per module, the channel pressure errors \[kPa\] and the tip error \[mm\].
#[derive(Debug, Clone, PartialEq)]
pub struct TrialErrors {
    /// Trial id.
    pub trial: String,
    /// The trial's split.
    pub split: Split,
    /// Per module, `|p_model − p_measured|` per channel \[kPa\]; `None` if inverse statics failed.
    pub pressure_kpa: Option<Vec<[f64; 3]>>,
    /// Per module, `|p_bounded − p_measured|` per channel \[kPa\]; `None` if the bounded inverse
    /// failed or did not converge.
    pub bounded_pressure_kpa: Option<Vec<[f64; 3]>>,
    /// Per module, distance of the model's tracked point to the measured one \[mm\]; `None` if
    /// forward statics failed or did not converge.
    pub tip_mm: Option<Vec<f64>>,
    /// Failures of this trial.
    pub failures: Vec<TrialFailure>,
}

/// The data set does not fit the arm.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ValidationError {
    /// No trial.
    #[error("empty data set")]
    Empty,
    /// A trial with a number of modules other than the robot's.
    #[error("trial {trial:?} gives {got} modules, the robot has {expected}")]
    ModuleCount {
        /// Trial id.
        trial: String,
        /// The robot's modules.
        expected: usize,
        /// The trial's.
        got: usize,
    },
}

/// The errors of one trial.
pub fn trial_errors(arm: &Arm, trial: &Trial, options: &ForwardOptions) -> TrialErrors {
    let loads = trial.loads(arm.robot());
    let mut failures = Vec::new();
    let pressure_kpa = match arm.inverse_statics(&trial.positions_world_m(), &loads) {
        Ok(sol) => Some(
            sol.modules
                .iter()
                .zip(&trial.modules)
                .map(|(m, r)| {
                    std::array::from_fn(|k| (m.pressures_pa[k] - r.pressures_pa[k]).abs() / 1e3)
                })
                .collect(),
        ),
        Err(e) => {
            failures.push(TrialFailure {
                trial: trial.id.clone(),
                statics: FailedStatics::Inverse,
                reason: e.to_string(),
            });
            None
        }
    };
    let tip_mm = match arm.forward_statics(&trial.pressures_pa(), &loads, options) {
        Ok(sol) if sol.converged => Some(
            sol.tracked_world_m
                .iter()
                .zip(&trial.modules)
                .map(|(p, r)| {
                    let d: f64 = (0..3).map(|i| (p[i] - r.position_world_m[i]).powi(2)).sum();
                    d.sqrt() * 1e3
                })
                .collect(),
        ),
        Ok(sol) => {
            failures.push(TrialFailure {
                trial: trial.id.clone(),
                statics: FailedStatics::Forward,
                reason: format!("not converged: {}", sol.termination),
            });
            None
        }
        Err(e) => {
            failures.push(TrialFailure {
                trial: trial.id.clone(),
                statics: FailedStatics::Forward,
                reason: e.to_string(),
            });
            None
        }
    };
    TrialErrors {
        trial: trial.id.clone(),
        split: trial.split,
        pressure_kpa,
        bounded_pressure_kpa: crate::statics::bounded::pressure_errors_kpa(
            arm,
            &trial.positions_world_m(),
            &trial.pressures_pa(),
            &loads,
        ),
        tip_mm,
        failures,
    }
}

/// Mean and maximum of a list (NaN for an empty one).
fn mean_max(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (mean, max)
}

/// Aggregates per-trial errors of one group (trials for which `keep` holds), per module.
pub fn aggregate(
    errors: &[TrialErrors],
    modules: usize,
    keep: impl Fn(Split) -> bool,
) -> Vec<ModuleErrors> {
    let group: Vec<&TrialErrors> = errors.iter().filter(|e| keep(e.split)).collect();
    (0..modules)
        .map(|n| {
            let p: Vec<f64> = group
                .iter()
                .filter_map(|e| e.pressure_kpa.as_ref())
                .flat_map(|p| p[n])
                .collect();
            let t: Vec<f64> = group
                .iter()
                .filter_map(|e| e.tip_mm.as_ref())
                .map(|t| t[n])
                .collect();
            let (pressure_mae_kpa, pressure_max_kpa) = mean_max(&p);
            let b: Vec<f64> = group
                .iter()
                .filter_map(|e| e.bounded_pressure_kpa.as_ref())
                .flat_map(|p| p[n])
                .collect();
            let (bounded_pressure_mae_kpa, bounded_pressure_max_kpa) = mean_max(&b);
            let (tip_mae_mm, tip_max_mm) = mean_max(&t);
            ModuleErrors {
                module: ModuleIndex::new(n),
                pressure_mae_kpa,
                pressure_max_kpa,
                bounded_pressure_mae_kpa,
                bounded_pressure_max_kpa,
                tip_mae_mm,
                tip_max_mm,
                trials: group.len(),
                inverse_failed: group.iter().filter(|e| e.pressure_kpa.is_none()).count(),
                forward_failed: group.iter().filter(|e| e.tip_mm.is_none()).count(),
            }
        })
        .collect()
}

/// Validates `arm` on `data` with default forward-statics options.
///
/// # Errors
/// [`ValidationError`] when the data set is empty or does not have the robot's modules.
pub fn validate(arm: &Arm, data: &DataSet) -> Result<ValidationReport, ValidationError> {
    validate_with(arm, data, &ForwardOptions::default())
}

/// Validates `arm` on `data`, forward statics with `options`.
///
/// # Errors
/// As [`validate`].
pub fn validate_with(
    arm: &Arm,
    data: &DataSet,
    options: &ForwardOptions,
) -> Result<ValidationReport, ValidationError> {
    let errors = trial_errors_all(arm, data, options)?;
    Ok(ValidationReport::from_trial_errors(
        &errors,
        arm.module_count(),
    ))
}

impl ValidationReport {
    /// The report of per-trial errors ([`trial_errors_all`]) of an arm of `modules` modules.
    pub fn from_trial_errors(errors: &[TrialErrors], modules: usize) -> ValidationReport {
        ValidationReport {
            train: aggregate(errors, modules, |s| s == Split::Train),
            test: aggregate(errors, modules, |s| s == Split::Test),
            all: aggregate(errors, modules, |_| true),
            failures: errors.iter().flat_map(|e| e.failures.clone()).collect(),
        }
    }
}

/// The per-trial errors of every trial (in parallel), data-set order.
///
/// # Errors
/// As [`validate`].
pub fn trial_errors_all(
    arm: &Arm,
    data: &DataSet,
    options: &ForwardOptions,
) -> Result<Vec<TrialErrors>, ValidationError> {
    if data.rows.is_empty() {
        return Err(ValidationError::Empty);
    }
    let n = arm.module_count();
    if let Some(t) = data.rows.iter().find(|t| t.modules.len() != n) {
        return Err(ValidationError::ModuleCount {
            trial: t.id.clone(),
            expected: n,
            got: t.modules.len(),
        });
    }
    Ok(data
        .rows
        .par_iter()
        .map(|t| trial_errors(arm, t, options))
        .collect())
}

/// A channel counts as pressurised above this gauge pressure \[kPa\]: well above the drift of
/// a zero reading (a few tenths of a kPa in the STIFF-FLOP logs), well below any commanded step.
pub const PRESSURISED_ABOVE_KPA: f64 = 5.0;

/// One module of one trial: the conditions (how many channels are pressurised, how large the
/// measured force is) next to the errors, so that one sees where a model fails.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TrialRow {
    /// Trial id.
    pub trial: String,
    /// The trial's split.
    pub split: Split,
    /// The module (serialised as its number, from 1).
    pub module: ModuleIndex,
    /// Channels with a measured pressure above [`PRESSURISED_ABOVE_KPA`].
    pub pressurised_channels: usize,
    /// Magnitude of the measured force on the module \[N\] (0 without a load).
    pub force_n: f64,
    /// Mean `|p_model − p_measured|` over the channels \[kPa\]; `None` if inverse statics failed.
    pub pressure_mae_kpa: Option<f64>,
    /// Largest `|p_model − p_measured|` over the channels \[kPa\]; `None` likewise.
    pub pressure_max_kpa: Option<f64>,
    /// Distance of the model's tracked point to the measured one \[mm\]; `None` if forward
    /// statics failed or did not converge.
    pub tip_mm: Option<f64>,
}

/// The per-trial rows of [`trial_errors_all`]'s result on `data` (same order), one per (trial,
/// module).
pub fn trial_rows(data: &DataSet, errors: &[TrialErrors]) -> Vec<TrialRow> {
    data.rows
        .iter()
        .zip(errors)
        .flat_map(|(t, e)| {
            (0..t.modules.len()).map(move |n| {
                let p = e.pressure_kpa.as_ref().map(|p| p[n]);
                TrialRow {
                    trial: t.id.clone(),
                    split: t.split,
                    module: ModuleIndex::new(n),
                    pressurised_channels: t.pressurised_channels(n, PRESSURISED_ABOVE_KPA * 1e3),
                    force_n: t.force_magnitude_n(n),
                    pressure_mae_kpa: p.map(|p| p.iter().sum::<f64>() / p.len() as f64),
                    pressure_max_kpa: p.map(|p| p.iter().copied().fold(0.0, f64::max)),
                    tip_mm: e.tip_mm.as_ref().map(|t| t[n]),
                }
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::{ModuleRecord, TipLoad};

    #[test]
    fn trial_rows_count_channels_and_measure_the_force() {
        let trial = Trial {
            id: "a".into(),
            split: Split::Test,
            modules: vec![ModuleRecord {
                position_world_m: [0.0; 3],
                pressures_pa: [40e3, 4.9e3, 5.1e3],
                load: Some(TipLoad {
                    force_world_n: [0.3, 0.0, -0.4],
                    moment_world_nm: [0.0; 3],
                    point_tip_m: None,
                }),
            }],
        };
        let errors = TrialErrors {
            trial: "a".into(),
            split: Split::Test,
            pressure_kpa: Some(vec![[1.0, 2.0, 6.0]]),
            bounded_pressure_kpa: None,
            tip_mm: None,
            failures: vec![],
        };
        let rows = trial_rows(&DataSet { rows: vec![trial] }, &[errors]);
        assert_eq!(rows.len(), 1);
        let r = &rows[0];
        assert_eq!((r.module.number(), r.pressurised_channels), (1, 2));
        assert!((r.force_n - 0.5).abs() < 1e-15);
        assert_eq!(r.pressure_mae_kpa, Some(3.0));
        assert_eq!(r.pressure_max_kpa, Some(6.0));
        assert_eq!(r.tip_mm, None);
    }
}
