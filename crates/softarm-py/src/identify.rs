//! `Arm.identify`: the library's identification ([`softarm::identification`]) from Python.

use pyo3::prelude::*;
use softarm::dataset::{DataSet, ModuleRecord, Split, Trial};
use softarm::identification::{
    identify, train_indices, Identification, IdentifyOptions, Objective, ParameterRequest,
    TrainSelection,
};
use softarm::RobotSpec;

use crate::arrays::{array, triples};
use crate::errors;
use crate::pickle::result_class;
use crate::threads;

result_class! {
    /// Result of `Arm.identify`.
    IdentifyResult {
        /// The fitted robot (an `Arm`).
        arm,
        /// One dict per fitted parameter: name, start, value, std_error, lower, upper, at_bound
        /// (values in the description's units: kPa, deg, mm, g).
        parameters,
        /// Correlation matrix of the estimates, float64 (n_parameters, n_parameters).
        correlation,
        /// Residuals at the solution (model − measured), float64 (n_train, n_modules, 3), in
        /// kPa (pressure objective) or mm (position objective).
        residuals,
        /// Train trial ids, in order (a list of str).
        train_trials,
        /// "pressure" or "position".
        objective,
        /// Root-mean-square residual at the start (objective unit).
        start_rms,
        /// Root-mean-square residual at the solution (objective unit).
        rms,
        /// The solver met a convergence criterion (a bool).
        converged,
        /// Why the solver stopped (a str).
        termination,
        /// Solver steps (an int).
        iterations,
    }
    repr(me, py) {
        Ok(format!(
            "IdentifyResult(objective={}, converged={}, rms {:.6} -> {:.6}, {} trials)",
            me.objective.bind(py).repr()?,
            me.converged.bind(py).repr()?,
            me.start_rms.bind(py).extract::<f64>()?,
            me.rms.bind(py).extract::<f64>()?,
            me.train_trials.bind(py).len()?
        ))
    }
}

/// A data set from a path (tidy CSV) or a dict of arrays.
fn read_data(data: &Bound<'_, PyAny>, n_modules: usize) -> PyResult<DataSet> {
    if let Ok(path) = data.extract::<std::path::PathBuf>() {
        return DataSet::load(&path).map_err(|e| errors::value(e.to_string()));
    }
    let get = |key: &str| -> PyResult<Option<Bound<'_, PyAny>>> {
        match data.get_item(key) {
            Ok(v) if !v.is_none() => Ok(Some(v)),
            Ok(_) => Ok(None),
            Err(e) if e.is_instance_of::<pyo3::exceptions::PyKeyError>(data.py()) => Ok(None),
            Err(_) => Err(errors::value(
                "data: a path to a tidy CSV file or a dict with \"positions\" and \"pressures\"",
            )),
        }
    };
    let units: String = match get("units")? {
        Some(u) => u.extract()?,
        None => "m".into(),
    };
    let scale = match units.as_str() {
        "m" => 1.0,
        "mm" => 1e-3,
        other => {
            return Err(errors::value(format!(
                "data[\"units\"] = {other:?}: expected \"m\" or \"mm\""
            )))
        }
    };
    let positions = get("positions")?
        .ok_or_else(|| errors::value("data: missing \"positions\" (n_trials, n_modules, 3)"))?;
    let pressures = get("pressures")?
        .ok_or_else(|| errors::value("data: missing \"pressures\" (n_trials, n_modules, 3), Pa"))?;
    let x = triples(&positions, "data[\"positions\"]", n_modules, scale)?;
    let p = triples(&pressures, "data[\"pressures\"]", n_modules, 1.0)?;
    if x.poses != p.poses {
        return Err(errors::value(format!(
            "data: {} trials of positions but {} of pressures",
            x.poses, p.poses
        )));
    }
    let ids: Vec<String> = match get("trial")? {
        Some(v) => v.extract::<Vec<String>>().or_else(|_| {
            v.extract::<Vec<i64>>()
                .map(|v| v.iter().map(|i| i.to_string()).collect())
        })?,
        None => (1..=x.poses).map(|i| i.to_string()).collect(),
    };
    let splits: Vec<Split> = match get("split")? {
        Some(v) => v
            .extract::<Vec<String>>()?
            .iter()
            .map(|s| {
                Split::parse(s).ok_or_else(|| {
                    errors::value(format!(
                        "data[\"split\"]: {s:?} is not train, test or empty"
                    ))
                })
            })
            .collect::<PyResult<_>>()?,
        None => vec![Split::Unspecified; x.poses],
    };
    if ids.len() != x.poses || splits.len() != x.poses {
        return Err(errors::value(format!(
            "data: \"trial\" and \"split\" need one entry per trial ({})",
            x.poses
        )));
    }
    let rows = (0..x.poses)
        .map(|t| Trial {
            id: ids[t].clone(),
            split: splits[t],
            modules: (0..n_modules)
                .map(|m| ModuleRecord {
                    position_world_m: x.pose(t)[m],
                    pressures_pa: p.pose(t)[m],
                    load: None,
                })
                .collect(),
        })
        .collect();
    Ok(DataSet { rows })
}

/// Runs the identification (GIL released) and wraps the result.
#[allow(clippy::too_many_arguments)]
pub fn run(
    py: Python<'_>,
    spec: &RobotSpec,
    n_modules: usize,
    data: &Bound<'_, PyAny>,
    fit: Vec<String>,
    objective: &str,
    train: Option<&Bound<'_, PyAny>>,
    max_iterations: usize,
    make_arm: impl FnOnce(RobotSpec) -> PyResult<Py<PyAny>>,
) -> PyResult<IdentifyResult> {
    let objective = match objective {
        "pressure" => Objective::Pressure,
        "position" => Objective::Position,
        other => {
            return Err(errors::value(format!(
                "objective {other:?}: expected \"pressure\" or \"position\""
            )))
        }
    };
    let data = read_data(data, n_modules)?;
    let selection = match train {
        None => TrainSelection::All,
        Some(t) => match t.extract::<String>() {
            Ok(s) if s == "split" => TrainSelection::SplitColumn,
            Ok(s) => {
                return Err(errors::value(format!(
                    "train = {s:?}: give \"split\" (the data's split column) or a list of trial ids"
                )))
            }
            Err(_) => TrainSelection::Trials(t.extract::<Vec<String>>().or_else(|_| {
                t.extract::<Vec<i64>>()
                    .map(|v| v.iter().map(|i| i.to_string()).collect())
            })?),
        },
    };
    let requests: Vec<ParameterRequest> = fit
        .iter()
        .map(|f| ParameterRequest::parse(f))
        .collect::<Result<_, _>>()
        .map_err(|e| errors::value(e.to_string()))?;
    let mut options = IdentifyOptions {
        objective,
        ..IdentifyOptions::default()
    };
    options.lm.max_iterations = max_iterations;
    let result: Result<Identification, String> = threads::detached(py, || {
        let train = train_indices(&data, &selection).map_err(|e| e.to_string())?;
        identify(spec, &data, &train, &requests, &options).map_err(|e| e.to_string())
    });
    let fit = result.map_err(errors::value)?;
    let n = fit.parameters.len();
    let params = pyo3::types::PyList::empty(py);
    for p in &fit.parameters {
        let d = pyo3::types::PyDict::new(py);
        d.set_item("name", &p.name)?;
        d.set_item("start", p.start)?;
        d.set_item("value", p.value)?;
        d.set_item("std_error", p.std_error)?;
        d.set_item("lower", p.lower)?;
        d.set_item("upper", p.upper)?;
        d.set_item("at_bound", p.at_bound)?;
        params.append(d)?;
    }
    let residuals: Vec<f64> = fit
        .residuals
        .iter()
        .flat_map(|t| t.residuals.iter().flat_map(|r| r.iter().copied()))
        .collect();
    Ok(IdentifyResult {
        arm: make_arm(fit.spec.clone())?,
        parameters: params.into_any().unbind(),
        correlation: array(
            py,
            fit.correlation.iter().flatten().copied().collect(),
            vec![n, n],
        )?,
        residuals: array(py, residuals, vec![fit.residuals.len(), n_modules, 3])?,
        train_trials: object(py, fit.train_trials.clone())?,
        objective: object(
            py,
            match fit.objective {
                Objective::Pressure => "pressure",
                Objective::Position => "position",
            },
        )?,
        start_rms: object(py, fit.start_rms)?,
        rms: object(py, fit.rms)?,
        converged: object(py, fit.converged())?,
        termination: object(py, fit.termination.to_string())?,
        iterations: object(py, fit.iterations)?,
    })
}

/// A Rust value as a Python object.
fn object<'py, T: IntoPyObject<'py>>(py: Python<'py>, value: T) -> PyResult<Py<PyAny>> {
    pyo3::IntoPyObjectExt::into_py_any(value, py)
}
