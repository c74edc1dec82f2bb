//! `softarm.Arm`: a validated robot ready for statics, with NumPy batch calls.

use std::path::PathBuf;

use pyo3::prelude::*;
use rayon::prelude::*;
use softarm::math::Vec3;
use softarm::statics::{
    ActiveBound, Arm, BoundedOptions, BoundedSolution, BoundedTarget, ForwardOptions,
};
use softarm::{DescriptionError, Robot, RobotSpec};

use crate::arrays::{array, flatten, triples, Triples};
use crate::errors;
use crate::loads::batch_loads;
use crate::outcomes::{OnError, Outcomes};
use crate::results::{
    BoundedResult, EnergyResult, ForwardResult, InverseResult, JacobianResult, WorkspaceResult,
};
use crate::threads;

/// Batches smaller than this run on the calling thread: handing a few poses to the thread pool
/// costs more than computing them.
const PARALLEL_MIN_POSES: usize = 32;

/// `f(i)` for every pose i, with the GIL released, in parallel for large batches.
fn map_poses<T: Send>(py: Python<'_>, poses: usize, f: impl Fn(usize) -> T + Sync) -> Vec<T> {
    threads::detached(py, || {
        if poses < PARALLEL_MIN_POSES {
            (0..poses).map(&f).collect()
        } else {
            (0..poses).into_par_iter().map(&f).collect()
        }
    })
}

/// Metres per unit of `units` ("m" or "mm"), for positions.
fn metres_per(units: &str) -> PyResult<f64> {
    match units {
        "m" => Ok(1.0),
        "mm" => Ok(1e-3),
        _ => Err(errors::value(format!(
            "units must be \"m\" or \"mm\", got {units:?}"
        ))),
    }
}

/// A soft continuum arm (a validated robot description) ready for statics.
///
/// Build it with Arm.builtin(name), Arm.from_file(path), Arm.from_toml(text) or
/// Arm.from_dict(d). Units are SI (m, Pa, N, N·m, J, rad); description files and dicts use
/// unit-suffixed keys (length_mm, youngs_modulus_kpa, twist_deg, ...). Batch inputs have shape
/// (n_poses, n_modules, 3), or (n_modules, 3) for a single pose (the outputs then drop the pose
/// axis). Batches run in parallel with the GIL released. Bad input raises ValueError with the
/// library's message; a failing pose of a batch is named by its index ("pose 17: ...").
#[pyclass(name = "Arm", frozen, module = "softarm")]
pub struct PyArm {
    arm: Arm,
    /// The description as given (round-trips through to_dict/to_toml unchanged);
    /// `Arm.identify` fits it and returns the fitted one as a new `Arm`.
    spec: RobotSpec,
}

impl PyArm {
    fn from_spec(spec: RobotSpec, origin: &str) -> PyResult<PyArm> {
        let robot = Robot::from_spec(&spec, origin).map_err(errors::description)?;
        let arm =
            Arm::from_description(robot).map_err(|e| errors::value(format!("{origin}: {e}")))?;
        Ok(PyArm { arm, spec })
    }

    fn from_toml_text(text: &str, origin: &str) -> PyResult<PyArm> {
        let spec: RobotSpec = toml::from_str(text).map_err(|e| {
            errors::description(DescriptionError::Parse {
                origin: origin.to_string(),
                message: e.to_string(),
            })
        })?;
        PyArm::from_spec(spec, origin)
    }

    fn modules(&self) -> usize {
        self.arm.module_count()
    }

    /// The first error of a batch (lowest pose index), or the values.
    fn first_error<T, E: std::fmt::Display>(
        results: Vec<Result<T, E>>,
        single: bool,
    ) -> PyResult<Vec<T>> {
        results
            .into_iter()
            .enumerate()
            .map(|(i, r)| r.map_err(|e| errors::pose(i, single, e)))
            .collect()
    }

    /// The description as TOML text (what pickling carries).
    fn toml_text(&self) -> String {
        self.spec.to_toml_string()
    }
}

#[pymethods]
impl PyArm {
    /// A built-in robot by name (see softarm.builtin_names()): "stiff-flop-2016" (the paper's
    /// two-module arm) or "stiff-flop-module" (the real single module of the measured data).
    ///
    /// Raises ValueError for an unknown name.
    #[staticmethod]
    fn builtin(name: &str) -> PyResult<PyArm> {
        let text = softarm::builtin_toml(name).ok_or_else(|| {
            errors::value(format!(
                "unknown robot {name:?}: not a built-in robot ({})",
                softarm::builtin_names().join(", ")
            ))
        })?;
        PyArm::from_toml_text(text, name)
    }

    /// A robot description file (TOML, keys with units: length_mm, youngs_modulus_kpa, ...).
    ///
    /// Raises FileNotFoundError/OSError if it cannot be read, ValueError if it is malformed or
    /// not physical (every problem listed, naming module, chamber, field and value).
    #[staticmethod]
    fn from_file(path: PathBuf) -> PyResult<PyArm> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(&path).map_err(|source| {
            errors::description(DescriptionError::Io {
                path: origin.clone(),
                source,
            })
        })?;
        PyArm::from_toml_text(&text, &origin)
    }

    /// A robot description given as TOML text.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<PyArm> {
        PyArm::from_toml_text(text, "robot description")
    }

    /// A robot description given as a dict with the keys of the TOML file (modules under
    /// "module", a list of dicts). Arm.from_dict(arm.to_dict()) is the same robot.
    #[staticmethod]
    fn from_dict(py: Python<'_>, description: &Bound<'_, PyAny>) -> PyResult<PyArm> {
        let json: String = py
            .import("json")?
            .call_method1("dumps", (description,))
            .map_err(|e| errors::value(format!("robot description dict: {e}")))?
            .extract()?;
        let spec: RobotSpec = serde_json::from_str(&json).map_err(|e| {
            errors::description(DescriptionError::Parse {
                origin: "robot description dict".into(),
                message: e.to_string(),
            })
        })?;
        PyArm::from_spec(spec, "robot description dict")
    }

    /// The robot description as a dict (the keys of the TOML file; absent optional keys are
    /// left out).
    fn to_dict(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let value = toml::Value::try_from(&self.spec)
            .map_err(|e| errors::value(format!("cannot serialise the description: {e}")))?;
        let json = serde_json::to_string(&value)
            .map_err(|e| errors::value(format!("cannot serialise the description: {e}")))?;
        Ok(py.import("json")?.call_method1("loads", (json,))?.unbind())
    }

    /// The robot description as TOML text (Arm.from_toml(arm.to_toml()) is the same robot).
    fn to_toml(&self) -> PyResult<String> {
        toml::to_string(&self.spec)
            .map_err(|e| errors::value(format!("cannot serialise the description: {e}")))
    }

    /// Name of the robot.
    #[getter]
    fn name(&self) -> String {
        self.arm.robot().name().to_string()
    }

    /// Number of modules.
    #[getter]
    fn n_modules(&self) -> usize {
        self.modules()
    }

    /// Largest admissible pressure of each module (Pa): float64 (n_modules,).
    #[getter]
    fn max_pressures<'py>(&self, py: Python<'py>) -> PyResult<Py<PyAny>> {
        let v = self
            .arm
            .robot()
            .modules()
            .iter()
            .map(|m| m.max_pressure_pa())
            .collect();
        array(py, v, vec![self.modules()])
    }

    /// Initial (unpressurised) length of each module (m): float64 (n_modules,).
    #[getter]
    fn lengths<'py>(&self, py: Python<'py>) -> PyResult<Py<PyAny>> {
        let v = self
            .arm
            .robot()
            .modules()
            .iter()
            .map(|m| m.length_m())
            .collect();
        array(py, v, vec![self.modules()])
    }

    /// Non-fatal findings of validation (holes protruding from the body, ...).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.arm.robot().warnings().to_vec()
    }

    fn __repr__(&self) -> String {
        format!(
            "Arm(name={:?}, n_modules={})",
            self.arm.robot().name(),
            self.modules()
        )
    }

    /// Pickling (also `copy.deepcopy`, multiprocessing, Dask): an `Arm` travels as its
    /// description's TOML text and is rebuilt from it (validated again, as `Arm.from_toml`
    /// does) by `softarm._softarm._arm_from_toml`.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let rebuild = py.import("softarm._softarm")?.getattr("_arm_from_toml")?;
        Ok((rebuild, (self.toml_text(),)))
    }

    /// Two arms are equal when their descriptions are (the same robot, whatever it was built
    /// from).
    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyArm>()
            .is_ok_and(|other| other.get().spec == self.spec)
    }

    /// A hash consistent with `==` (an `Arm` is immutable): that of its description's TOML
    /// text.
    fn __hash__(&self) -> u64 {
        use std::hash::{Hash, Hasher};
        let mut hasher = std::collections::hash_map::DefaultHasher::new();
        self.toml_text().hash(&mut hasher);
        hasher.finish()
    }

    /// Inverse statics: the channel pressures that hold each module's tracked point (its tip
    /// unless the description sets tracked_point_mm) at the given world positions, under
    /// gravity, tip bodies and the optional tip loads.
    ///
    /// tips: world positions, (n_poses, n_modules, 3) or (n_modules, 3), in `units`
    ///     ("m", the default, or "mm").
    /// loads: None or {"forces": N, "moments": N·m}, world frame, on each module's tip, each
    ///     (n_modules, 3) for every pose or (n_poses, n_modules, 3).
    ///
    /// on_error: "raise" (default): a pose the arm cannot reach or the model does not cover
    ///     raises ValueError (the first such pose, by index); "nan": such poses get NaN rows
    ///     (feasible False) and the result's `ok` (bool per pose) and `errors` (the message
    ///     per pose, None where it succeeded) say which and why.
    ///
    /// Returns an InverseResult: pressures (Pa), feasible (bool per module), q, ok, errors.
    /// Raises ValueError for a bad shape, a non-finite number, a bad `on_error`, or (with
    /// on_error="raise") a failing pose.
    #[pyo3(signature = (tips, units = "m", loads = None, on_error = "raise"))]
    fn inverse_statics(
        &self,
        py: Python<'_>,
        tips: &Bound<'_, PyAny>,
        units: &str,
        loads: Option<&Bound<'_, PyAny>>,
        on_error: &str,
    ) -> PyResult<InverseResult> {
        let on_error = OnError::parse(on_error)?;
        let scale = metres_per(units)?;
        let n = self.modules();
        let tips = triples(tips, "tips", n, scale)?;
        let loads = batch_loads(loads, self.arm.robot(), tips.poses, tips.single)?;
        let arm = &self.arm;
        let results = map_poses(py, tips.poses, |i| {
            arm.inverse_statics(tips.pose(i), loads.pose(i))
        });
        let sols = Outcomes::collect(results, tips.single, on_error)?;
        let triples_of = |f: fn(&softarm::statics::ModuleInverse) -> [f64; 3]| {
            sols.gather(3 * n, f64::NAN, |s| flatten(s.modules.iter().map(f), 1.0))
        };
        Ok(InverseResult {
            pressures: array(py, triples_of(|m| m.pressures_pa), tips.shape(&[n, 3]))?,
            feasible: array(
                py,
                sols.gather(n, false, |s| {
                    s.modules.iter().map(|m| m.feasible()).collect::<Vec<_>>()
                }),
                tips.shape(&[n]),
            )?,
            q: array(py, triples_of(|m| m.q), tips.shape(&[n, 3]))?,
            ok: sols.ok(py)?,
            errors: sols.errors(py)?,
        })
    }

    /// Forward statics: the equilibrium pose under channel pressures, gravity, tip bodies and
    /// the optional tip loads (Newton with exact Jacobians, from the straight pose or `start`).
    ///
    /// pressures: gauge channel pressures (Pa), (n_poses, n_modules, 3) or (n_modules, 3).
    /// loads: None or {"forces": N, "moments": N·m} as for inverse_statics.
    /// units: length unit of the returned positions ("m" or "mm"); q is always (rad, rad, m).
    /// max_iterations, tolerance: Newton limits (residual below tolerance times the arm's
    ///     force scale E·A).
    /// start: optional start configuration q, (n_modules, 3) or (n_poses, n_modules, 3).
    ///
    /// on_error: "raise" (default): a pose whose input the library rejects (a pressure beyond
    ///     the accepted magnitude, a non-finite number, ...) raises ValueError, by index;
    ///     "nan": such poses get NaN rows, converged False, iterations -1, termination
    ///     "failed", and the result's `ok`/`errors` say which and why.
    ///
    /// Returns a ForwardResult (tips, tracked, q, converged, iterations, residual,
    /// min_eigenvalue, termination, ok, errors). A solve that does not converge is reported
    /// in `converged`/`termination`, not raised; bad input raises ValueError.
    #[pyo3(signature = (pressures, loads = None, units = "m", max_iterations = 100, tolerance = 1e-13, start = None, on_error = "raise"))]
    #[allow(clippy::too_many_arguments)]
    fn forward_statics(
        &self,
        py: Python<'_>,
        pressures: &Bound<'_, PyAny>,
        loads: Option<&Bound<'_, PyAny>>,
        units: &str,
        max_iterations: usize,
        tolerance: f64,
        start: Option<&Bound<'_, PyAny>>,
        on_error: &str,
    ) -> PyResult<ForwardResult> {
        let on_error = OnError::parse(on_error)?;
        let out_scale = 1.0 / metres_per(units)?;
        if !(tolerance > 0.0) || !tolerance.is_finite() {
            return Err(errors::value(format!(
                "tolerance must be a positive number, got {tolerance}"
            )));
        }
        let n = self.modules();
        let p = triples(pressures, "pressures", n, 1.0)?;
        let loads = batch_loads(loads, self.arm.robot(), p.poses, p.single)?;
        let start = match start.filter(|s| !s.is_none()) {
            None => None,
            Some(s) => {
                let t = triples(s, "start", n, 1.0)?;
                if !t.single && (p.single || t.poses != p.poses) {
                    return Err(errors::value(format!(
                        "start has {} poses, pressures have {}",
                        t.poses,
                        if p.single {
                            "no pose axis".to_string()
                        } else {
                            p.poses.to_string()
                        }
                    )));
                }
                Some(t)
            }
        };
        let arm = &self.arm;
        let results = map_poses(py, p.poses, |i| {
            let options = ForwardOptions {
                max_iterations,
                tolerance,
                start: start.as_ref().map(|t| {
                    if t.single {
                        t.data.clone()
                    } else {
                        t.pose(i).to_vec()
                    }
                }),
            };
            arm.forward_statics(p.pose(i), loads.pose(i), &options)
        });
        let sols = Outcomes::collect(results, p.single, on_error)?;
        let per_pose = p.shape(&[]);
        let nan = f64::NAN;
        Ok(ForwardResult {
            tips: array(
                py,
                sols.gather(3 * n, nan, |s| {
                    flatten(s.tips_world_m.iter().copied(), out_scale)
                }),
                p.shape(&[n, 3]),
            )?,
            tracked: array(
                py,
                sols.gather(3 * n, nan, |s| {
                    flatten(s.tracked_world_m.iter().copied(), out_scale)
                }),
                p.shape(&[n, 3]),
            )?,
            q: array(
                py,
                sols.gather(3 * n, nan, |s| flatten(s.q.iter().copied(), 1.0)),
                p.shape(&[n, 3]),
            )?,
            converged: array(
                py,
                sols.gather(1, false, |s| [s.converged]),
                per_pose.clone(),
            )?,
            iterations: array(
                py,
                sols.gather(1, -1, |s| [s.iterations as i64]),
                per_pose.clone(),
            )?,
            residual: array(py, sols.gather(1, nan, |s| [s.residual]), per_pose.clone())?,
            min_eigenvalue: array(py, sols.gather(1, nan, |s| [s.min_eigenvalue]), per_pose)?,
            termination: sols.strings(py, "failed", |s| s.termination.to_string())?,
            ok: sols.ok(py)?,
            errors: sols.errors(py)?,
        })
    }

    /// Energies at given configurations: body and chamber strain energies, chamber volumes,
    /// the loads' potential and the total potential Π (with the gas work of `pressures`).
    ///
    /// q: configurations (Θx rad, Θz rad, l m), (n_poses, n_modules, 3) or (n_modules, 3).
    /// pressures: optional gauge channel pressures (Pa) of the same shape (default 0).
    /// loads: None or {"forces": N, "moments": N·m} as for inverse_statics (moments do no
    ///     potential work and are left out of Π).
    ///
    /// on_error: "raise" (default): a configuration outside the model's domain (or a bad
    ///     pressure) raises ValueError, by index; "nan": such poses get NaN rows and the
    ///     result's `ok`/`errors` say which and why.
    ///
    /// Returns an EnergyResult (body, chambers, volumes, loads, potential; J and m³; ok,
    /// errors). Raises ValueError for a bad shape, a bad `on_error` or (with
    /// on_error="raise") a failing pose.
    #[pyo3(signature = (q, pressures = None, loads = None, on_error = "raise"))]
    fn energy(
        &self,
        py: Python<'_>,
        q: &Bound<'_, PyAny>,
        pressures: Option<&Bound<'_, PyAny>>,
        loads: Option<&Bound<'_, PyAny>>,
        on_error: &str,
    ) -> PyResult<EnergyResult> {
        let on_error = OnError::parse(on_error)?;
        let n = self.modules();
        let q = triples(q, "q", n, 1.0)?;
        let p: Option<Triples> = match pressures.filter(|p| !p.is_none()) {
            None => None,
            Some(p) => {
                let t = triples(p, "pressures", n, 1.0)?;
                if !t.single && (q.single || t.poses != q.poses) {
                    return Err(errors::value(format!(
                        "pressures have {} poses, q has {}",
                        t.poses,
                        if q.single {
                            "no pose axis".to_string()
                        } else {
                            q.poses.to_string()
                        }
                    )));
                }
                Some(t)
            }
        };
        let loads = batch_loads(loads, self.arm.robot(), q.poses, q.single)?;
        let chambers = self
            .arm
            .robot()
            .modules()
            .iter()
            .map(|m| m.chambers().len())
            .max()
            .unwrap_or(0);
        let arm = &self.arm;
        let zero = vec![[0.0; 3]; n];
        let results = map_poses(py, q.poses, |i| -> Result<_, String> {
            let qs: Vec<Vec3<f64>> = q.pose(i).iter().map(|v| Vec3::from(*v)).collect();
            let pressures = match &p {
                None => &zero[..],
                Some(t) if t.single => &t.data[..],
                Some(t) => t.pose(i),
            };
            if let Some(m) = pressures
                .iter()
                .position(|v| !v.iter().all(|x| x.is_finite()))
            {
                return Err(format!("module {}: pressure is not a finite number", m + 1));
            }
            if let Some((m, v)) = pressures.iter().enumerate().find_map(|(m, v)| {
                v.iter()
                    .find(|x| !softarm::limits::within(**x, softarm::limits::MAX_PRESSURE_PA))
                    .map(|x| (m, *x))
            }) {
                return Err(format!(
                    "module {}: pressure = {v:e} Pa: beyond the accepted magnitude {:e} Pa",
                    m + 1,
                    softarm::limits::MAX_PRESSURE_PA
                ));
            }
            let loads = loads.pose(i);
            loads.check(n).map_err(|e| format!("loads: {e}"))?;
            let mut body = Vec::with_capacity(n);
            let mut walls = vec![f64::NAN; n * chambers];
            let mut volumes = vec![f64::NAN; n * chambers];
            for (m, qm) in qs.iter().enumerate() {
                let e = arm.module_energies(m, qm).map_err(|e| e.to_string())?;
                body.push(e.w_s_j);
                walls[m * chambers..m * chambers + e.w_c_j.len()].copy_from_slice(&e.w_c_j);
                volumes[m * chambers..m * chambers + e.v_c_m3.len()].copy_from_slice(&e.v_c_m3);
            }
            let v: f64 = arm.loads_potential(&qs, loads);
            let pi: f64 = arm.potential(&qs, pressures, loads);
            // The module energies are checked by the library; the sums here as well.
            for (what, x) in [("loads potential V", v), ("total potential Π", pi)] {
                if !x.is_finite() {
                    return Err(format!(
                        "{what} = {x} is not finite (the model overflowed at this configuration)"
                    ));
                }
            }
            Ok((body, walls, volumes, v, pi))
        });
        let rows = Outcomes::collect(results, q.single, on_error)?;
        let per_pose = q.shape(&[]);
        let nan = f64::NAN;
        Ok(EnergyResult {
            body: array(py, rows.gather(n, nan, |r| r.0.clone()), q.shape(&[n]))?,
            chambers: array(
                py,
                rows.gather(n * chambers, nan, |r| r.1.clone()),
                q.shape(&[n, chambers]),
            )?,
            volumes: array(
                py,
                rows.gather(n * chambers, nan, |r| r.2.clone()),
                q.shape(&[n, chambers]),
            )?,
            loads: array(py, rows.gather(1, nan, |r| [r.3]), per_pose.clone())?,
            potential: array(py, rows.gather(1, nan, |r| [r.4]), per_pose)?,
            ok: rows.ok(py)?,
            errors: rows.errors(py)?,
        })
    }

    /// Identification: fit fields of this arm's description to measured trials (bounded
    /// Levenberg–Marquardt with implicit-differentiation Jacobians, as `softarm identify`).
    ///
    /// data: a path to a tidy CSV data set (trial,module,x_mm,…,p1_kpa,…[,split]) or a dict
    ///     {"positions": (n_trials, n_modules, 3), "pressures": (n_trials, n_modules, 3) Pa,
    ///     optional "units": "m" | "mm" (positions), "trial": ids, "split": ["train"|"test"|""]}.
    /// fit: field names FIELD[@N|@each][=LOW:HIGH] in the description's units, e.g.
    ///     ["youngs_modulus_kpa", "twist_deg@1", "tracked_point_mm.x=-5:5"].
    /// objective: "pressure" (inverse statics vs measured pressures, kPa) or "position"
    ///     (forward statics vs measured positions, mm).
    /// train: None (every trial), "split" (the data's split = train) or a list of trial ids.
    ///
    /// Returns an IdentifyResult (arm: the fitted Arm, parameters with standard errors,
    /// correlation, residuals, converged, termination). A fit that stops without converging is
    /// returned with converged = False; bad input raises ValueError.
    #[pyo3(signature = (data, fit, objective = "pressure", train = None, max_iterations = 100))]
    fn identify(
        &self,
        py: Python<'_>,
        data: &Bound<'_, PyAny>,
        fit: Vec<String>,
        objective: &str,
        train: Option<&Bound<'_, PyAny>>,
        max_iterations: usize,
    ) -> PyResult<crate::identify::IdentifyResult> {
        crate::identify::run(
            py,
            &self.spec,
            self.modules(),
            data,
            fit,
            objective,
            train,
            max_iterations,
            |spec| Ok(Py::new(py, PyArm::from_spec(spec, "fitted description")?)?.into_any()),
        )
    }

    /// Forward kinematics: world positions of each module's tip and tracked point for
    /// configurations q (Θx rad, Θz rad, l m), (n_poses, n_modules, 3) or (n_modules, 3).
    ///
    /// Returns (tips, tracked), each (n_poses, n_modules, 3) in `units` ("m" or "mm"). Their
    /// `tracked` is what inverse_statics takes. Raises ValueError for a non-finite q.
    #[pyo3(signature = (q, units = "m"))]
    fn forward_kinematics(
        &self,
        py: Python<'_>,
        q: &Bound<'_, PyAny>,
        units: &str,
    ) -> PyResult<(Py<PyAny>, Py<PyAny>)> {
        let out_scale = 1.0 / metres_per(units)?;
        let n = self.modules();
        let q = triples(q, "q", n, 1.0)?;
        let robot = self.arm.robot();
        let results = map_poses(py, q.poses, |i| -> Result<_, String> {
            let qs: Vec<Vec3<f64>> = q.pose(i).iter().map(|v| Vec3::from(*v)).collect();
            if let Some(m) = qs.iter().position(|v| !v.iter().all(|x| x.is_finite())) {
                return Err(format!("module {}: q is not a finite number", m + 1));
            }
            let frames = softarm::loads::ArmFrames::new(robot, &qs);
            let tips: Vec<[f64; 3]> = frames
                .tips
                .iter()
                .map(|t| [t.translation[0], t.translation[1], t.translation[2]])
                .collect();
            let tracked: Vec<[f64; 3]> = frames
                .tips
                .iter()
                .zip(robot.modules())
                .map(|(t, m)| {
                    let p = t.apply(&Vec3::from(m.tracked_point_m()));
                    [p[0], p[1], p[2]]
                })
                .collect();
            if let Some(m) = tips
                .iter()
                .zip(&tracked)
                .position(|(t, p)| !t.iter().chain(p).all(|x| x.is_finite()))
            {
                return Err(format!(
                    "module {}: tip position is not finite (q too large)",
                    m + 1
                ));
            }
            Ok((tips, tracked))
        });
        let rows = PyArm::first_error(results, q.single)?;
        let tips = array(
            py,
            flatten(rows.iter().flat_map(|r| r.0.iter().copied()), out_scale),
            q.shape(&[n, 3]),
        )?;
        let tracked = array(
            py,
            flatten(rows.iter().flat_map(|r| r.1.iter().copied()), out_scale),
            q.shape(&[n, 3]),
        )?;
        Ok((tips, tracked))
    }

    /// Bounded inverse statics: the channel pressures within each module's
    /// `[min_pressure, max_pressure]` whose equilibrium brings the tracked points of `modules`
    /// closest to their targets (weighted least squares; the exact inverse whenever that is
    /// within the bounds; otherwise the nearest reachable point, not an error).
    ///
    /// targets: world positions of the targeted modules' tracked points, (n_poses, k, 3) or
    ///     (k, 3), in `units` ("m" or "mm"); k = len(modules).
    /// loads: None or {"forces": N, "moments": N·m} as for inverse_statics.
    /// modules: the targeted modules (from 0), default all, in the order of `targets`.
    /// weights: weight (> 0) of each targeted module's squared error, default 1.
    /// reference: pressures p_ref (Pa), (n_modules, 3), of the regularisation
    ///     ½ ρ² ‖p − p_ref‖² (default the lower bounds).
    /// regularization: ρ (m/Pa), 0 (default) = none.
    /// start: warm-start pressures (Pa), (n_modules, 3), e.g. the previous step's.
    /// max_step: largest change of any channel pressure from `start` (Pa); needs `start`.
    /// max_iterations, tolerance: limits of the solver (tolerance: its stationarity test).
    ///
    /// on_error: "raise" (default): a pose the library rejects raises ValueError, by index;
    ///     "nan": such poses get NaN rows (active 0, converged False, termination "failed")
    ///     and the result's `ok`/`errors` say which and why.
    ///
    /// Returns a BoundedResult (pressures Pa, achieved and residual in `units`, active bounds,
    /// q, converged, termination, ok, errors). Raises ValueError with the library's message
    /// for bad input (a bad shape, a non-finite number, weights ≤ 0, a module out of range,
    /// ...).
    #[pyo3(signature = (targets, units = "m", loads = None, modules = None, weights = None, reference = None, regularization = 0.0, start = None, max_step = None, max_iterations = 200, tolerance = 1e-8, on_error = "raise"))]
    #[allow(clippy::too_many_arguments)]
    fn inverse_statics_bounded(
        &self,
        py: Python<'_>,
        targets: &Bound<'_, PyAny>,
        units: &str,
        loads: Option<&Bound<'_, PyAny>>,
        modules: Option<Vec<usize>>,
        weights: Option<Vec<f64>>,
        reference: Option<&Bound<'_, PyAny>>,
        regularization: f64,
        start: Option<&Bound<'_, PyAny>>,
        max_step: Option<f64>,
        max_iterations: usize,
        tolerance: f64,
        on_error: &str,
    ) -> PyResult<BoundedResult> {
        let on_error = OnError::parse(on_error)?;
        let scale = metres_per(units)?;
        let n = self.modules();
        let modules = modules.unwrap_or_else(|| (0..n).collect());
        let k = modules.len();
        if k == 0 {
            return Err(errors::value("modules: give at least one targeted module"));
        }
        let weights = match weights {
            None => vec![1.0; k],
            Some(w) if w.len() == k => w,
            Some(w) => {
                return Err(errors::value(format!(
                    "weights has {} entries, modules has {k}",
                    w.len()
                )))
            }
        };
        let targets = triples(targets, "targets", k, scale)?;
        let loads = batch_loads(loads, self.arm.robot(), targets.poses, targets.single)?;
        let options = BoundedOptions {
            regularization_m_per_pa: regularization,
            reference_pa: module_pressures(reference, "reference", n)?,
            start_pa: module_pressures(start, "start", n)?,
            start_q: None,
            max_step_pa: max_step,
            max_iterations,
            tolerance,
            ..BoundedOptions::default()
        };
        let arm = &self.arm;
        let results = map_poses(py, targets.poses, |i| {
            let pose: Vec<BoundedTarget> = targets
                .pose(i)
                .iter()
                .zip(&modules)
                .zip(&weights)
                .map(|((x, &module), &weight)| BoundedTarget {
                    module,
                    point_world_m: *x,
                    weight,
                })
                .collect();
            arm.bounded_inverse_statics(&pose, loads.pose(i), &options)
        });
        let sols = Outcomes::collect(results, targets.single, on_error)?;
        bounded_result(py, &sols, &modules, n, 1.0 / scale)
    }

    /// A path of targets tracked by bounded inverse statics: each step starts from the previous
    /// step's pressures and equilibrium (one continuous solution branch) and, with `max_step`,
    /// no channel pressure changes by more than that between steps.
    ///
    /// path: targets of every module's tracked point at successive steps, (n_steps, n_modules,
    ///     3), in `units` ("m" or "mm").
    /// loads: None or {"forces": N, "moments": N·m}, each (n_modules, 3), for every step.
    /// max_step: largest pressure change per step (Pa), default none.
    ///
    /// Returns a BoundedResult with the steps as its pose axis. Raises ValueError for bad input.
    #[pyo3(signature = (path, units = "m", loads = None, max_step = None, max_iterations = 200, tolerance = 1e-8))]
    #[allow(clippy::too_many_arguments)]
    fn track(
        &self,
        py: Python<'_>,
        path: &Bound<'_, PyAny>,
        units: &str,
        loads: Option<&Bound<'_, PyAny>>,
        max_step: Option<f64>,
        max_iterations: usize,
        tolerance: f64,
    ) -> PyResult<BoundedResult> {
        let scale = metres_per(units)?;
        let n = self.modules();
        let path = triples(path, "path", n, scale)?;
        if path.single {
            return Err(errors::value(format!(
                "path must have shape (n_steps, {n}, 3)"
            )));
        }
        let loads = batch_loads(loads, self.arm.robot(), 1, true)?;
        let options = BoundedOptions {
            max_step_pa: max_step,
            max_iterations,
            tolerance,
            ..BoundedOptions::default()
        };
        let steps: Vec<Vec<BoundedTarget>> = (0..path.poses)
            .map(|i| {
                path.pose(i)
                    .iter()
                    .enumerate()
                    .map(|(m, x)| BoundedTarget::new(m, *x))
                    .collect()
            })
            .collect();
        let arm = &self.arm;
        let sols = threads::detached(py, || arm.track_path(&steps, loads.pose(0), &options))
            .map_err(|e| errors::value(e.to_string()))?;
        let modules: Vec<usize> = (0..n).collect();
        let sols = Outcomes::collect(
            sols.into_iter().map(Ok::<_, String>).collect(),
            false,
            OnError::Raise,
        )?;
        bounded_result(py, &sols, &modules, n, 1.0 / scale)
    }

    /// Jacobians of the equilibrium under given pressures, exact by implicit differentiation:
    /// the tracked points against the channel pressures (dX/dp, m/Pa) and against a world-frame
    /// force at one module's tip (the compliance dX/dF, m/N).
    ///
    /// pressures: gauge channel pressures (Pa), (n_poses, n_modules, 3) or (n_modules, 3).
    /// loads: None or {"forces": N, "moments": N·m} as for inverse_statics.
    /// force_module: the module (from 0) whose tip the force acts on, default the last.
    ///
    /// max_iterations, tolerance: limits of the forward statics solve.
    /// on_error: "raise" (default): a pose whose forward statics does not converge (or whose
    ///     input the library rejects) raises ValueError, by index; "nan": such poses get NaN
    ///     rows and the result's `ok`/`errors` say which and why.
    ///
    /// Returns a JacobianResult (dx_dp, dx_df, tracked, q, force_module, ok, errors). Raises
    /// ValueError for bad input or (with on_error="raise") a failing pose.
    #[pyo3(signature = (pressures, loads = None, force_module = None, max_iterations = 100, tolerance = 1e-13, on_error = "raise"))]
    #[allow(clippy::too_many_arguments)]
    fn jacobian(
        &self,
        py: Python<'_>,
        pressures: &Bound<'_, PyAny>,
        loads: Option<&Bound<'_, PyAny>>,
        force_module: Option<usize>,
        max_iterations: usize,
        tolerance: f64,
        on_error: &str,
    ) -> PyResult<JacobianResult> {
        let on_error = OnError::parse(on_error)?;
        let n = self.modules();
        let force_module = force_module.unwrap_or(n - 1);
        if force_module >= n {
            return Err(errors::value(format!(
                "force_module {force_module} does not exist (modules count from 0; the robot has {n})"
            )));
        }
        let p = triples(pressures, "pressures", n, 1.0)?;
        let loads = batch_loads(loads, self.arm.robot(), p.poses, p.single)?;
        let options = ForwardOptions {
            max_iterations,
            tolerance,
            start: None,
        };
        let arm = &self.arm;
        let results = map_poses(py, p.poses, |i| {
            arm.jacobians_at_pressures(p.pose(i), loads.pose(i), &options, force_module)
        });
        let sols = Outcomes::collect(results, p.single, on_error)?;
        let nan = f64::NAN;
        Ok(JacobianResult {
            dx_dp: array(
                py,
                sols.gather(9 * n * n, nan, |s| row_major(&s.dx_dp, 3 * n, 3 * n)),
                p.shape(&[3 * n, 3 * n]),
            )?,
            dx_df: array(
                py,
                sols.gather(9 * n, nan, |s| row_major(&s.dx_df, 3 * n, 3)),
                p.shape(&[3 * n, 3]),
            )?,
            tracked: array(
                py,
                sols.gather(3 * n, nan, |s| {
                    flatten(s.tracked_world_m.iter().copied(), 1.0)
                }),
                p.shape(&[n, 3]),
            )?,
            q: array(
                py,
                sols.gather(3 * n, nan, |s| flatten(s.q.iter().copied(), 1.0)),
                p.shape(&[n, 3]),
            )?,
            force_module: force_module.into_pyobject(py)?.into_any().unbind(),
            ok: sols.ok(py)?,
            errors: sols.errors(py)?,
        })
    }

    /// The workspace: `samples` pressure vectors over the box of each module's bounds (its
    /// corners first, then a Halton sequence) and the tracked points of the equilibria they
    /// produce, under gravity and the optional loads (each (n_modules, 3)).
    ///
    /// Returns a WorkspaceResult (pressures Pa, tracked m); samples whose forward statics does
    /// not converge are left out. Raises ValueError for bad input.
    #[pyo3(signature = (samples, loads = None))]
    fn workspace(
        &self,
        py: Python<'_>,
        samples: usize,
        loads: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<WorkspaceResult> {
        let n = self.modules();
        if samples == 0 {
            return Err(errors::value("samples must be at least 1"));
        }
        let loads = batch_loads(loads, self.arm.robot(), 1, true)?;
        let arm = &self.arm;
        let points = threads::detached(py, || arm.workspace(samples, loads.pose(0)))
            .map_err(|e| errors::value(e.to_string()))?;
        let shape = vec![points.len(), n, 3];
        Ok(WorkspaceResult {
            pressures: array(
                py,
                flatten(
                    points.iter().flat_map(|s| s.pressures_pa.iter().copied()),
                    1.0,
                ),
                shape.clone(),
            )?,
            tracked: array(
                py,
                flatten(
                    points
                        .iter()
                        .flat_map(|s| s.tracked_world_m.iter().copied()),
                    1.0,
                ),
                shape,
            )?,
        })
    }
}

/// Rebuilds a pickled `Arm` from its description's TOML text (what `Arm.__reduce__` names).
#[pyfunction]
pub fn _arm_from_toml(text: &str) -> PyResult<PyArm> {
    PyArm::from_toml_text(text, "pickled robot description")
}

/// The entries of a `rows × cols` matrix in row-major order (NumPy's; the library's matrices
/// are column-major).
fn row_major<M: std::ops::Index<(usize, usize), Output = f64>>(
    m: &M,
    rows: usize,
    cols: usize,
) -> Vec<f64> {
    (0..rows)
        .flat_map(|r| (0..cols).map(move |c| m[(r, c)]))
        .collect()
}

/// Optional per-module pressures (Pa) `(n_modules, 3)` of one argument.
fn module_pressures(
    value: Option<&Bound<'_, PyAny>>,
    what: &str,
    n: usize,
) -> PyResult<Option<Vec<[f64; 3]>>> {
    match value.filter(|v| !v.is_none()) {
        None => Ok(None),
        Some(v) => {
            let t = triples(v, what, n, 1.0)?;
            if !t.single {
                return Err(errors::value(format!("{what} must have shape ({n}, 3)")));
            }
            Ok(Some(t.data))
        }
    }
}

/// The arrays of a [`BoundedResult`]; positions times `out_scale` (m → the call's units).
fn bounded_result(
    py: Python<'_>,
    sols: &Outcomes<BoundedSolution>,
    modules: &[usize],
    n: usize,
    out_scale: f64,
) -> PyResult<BoundedResult> {
    let shape = |trailing: &[usize]| sols.shape(trailing);
    let nan = f64::NAN;
    let residual = sols.gather(modules.len(), nan, |s| {
        modules
            .iter()
            .map(|&m| s.residual_m[m].unwrap_or(0.0) * out_scale)
            .collect::<Vec<_>>()
    });
    let active: Vec<i8> = sols.gather(3 * n, 0, |s| {
        s.active
            .iter()
            .flatten()
            .map(|a| match a {
                ActiveBound::Lower => -1,
                ActiveBound::Free => 0,
                ActiveBound::Upper => 1,
            })
            .collect::<Vec<_>>()
    });
    Ok(BoundedResult {
        pressures: array(
            py,
            sols.gather(3 * n, nan, |s| flatten(s.pressures_pa.iter().copied(), 1.0)),
            shape(&[n, 3]),
        )?,
        achieved: array(
            py,
            sols.gather(3 * n, nan, |s| {
                flatten(s.tracked_world_m.iter().copied(), out_scale)
            }),
            shape(&[n, 3]),
        )?,
        residual: array(py, residual, shape(&[modules.len()]))?,
        active: array(py, active, shape(&[n, 3]))?,
        q: array(
            py,
            sols.gather(3 * n, nan, |s| flatten(s.q.iter().copied(), 1.0)),
            shape(&[n, 3]),
        )?,
        converged: array(py, sols.gather(1, false, |s| [s.converged]), shape(&[]))?,
        termination: sols.strings(py, "failed", |s| s.termination.to_string())?,
        ok: sols.ok(py)?,
        errors: sols.errors(py)?,
    })
}
