//! Fit parameters: numeric fields of a robot description addressed by name.
//!
//! A parameter is written `FIELD[@SCOPE][=LOW:HIGH]`:
//! * `FIELD` is a key of a `[[module]]` table (`youngs_modulus_kpa`, `twist_deg`, `length_mm`,
//!   `density_kg_m3`, …), a dotted path into its sub-tables (`chamber.braid_angle_deg` — every
//!   chamber; `chamber.2.inner_radius_mm` — chamber 2; `chamber_triad.axis_radius_mm`;
//!   `tip_body.1.mass_g`; a vector component `tracked_point_mm.x`, `tip_body.1.offset_mm.y`), or a
//!   top-level key (`gravity_m_s2.y`). Numbers count from 1, components are `x`, `y`, `z`.
//! * `SCOPE`: none = one value shared by every module (the start values must agree); `N` = module
//!   N only; `each` = one parameter per module.
//! * `LOW:HIGH`: bounds in the field's unit, either side may be empty (unbounded).
//!
//! Values live in the description's own units (kPa, deg, mm, g): the fit is reported and written
//! back in the units the user reads. Values are read from and written to the description through
//! its serde form ([`toml::Value`]), so every numeric field is reachable without a hand-kept list.

use super::IdentificationError;
use crate::description::RobotSpec;

/// One fitted quantity, resolved against a description.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Name as reported: the field path plus `@N` for one module (`youngs_modulus_kpa@2`).
    pub name: String,
    /// The field path as written (without scope and bounds).
    pub field: String,
    /// Modules it applies to (0-based); empty for a top-level field.
    pub modules: Vec<usize>,
    /// Lower bound (file unit), `-∞` when none.
    pub lower: f64,
    /// Upper bound (file unit), `+∞` when none.
    pub upper: f64,
    /// Start value (file unit): the description's value.
    pub start: f64,
    /// The parameter enters the equilibrium equations and the tracked points affinely at a fixed
    /// configuration (E, masses, weights, density, tip-body offsets, tracked points): a one-sided
    /// difference of any step is its exact derivative.
    pub affine: bool,
    /// Every location of the field in the description's table form.
    locations: Vec<Vec<Step>>,
}

/// A step into the table form of a description.
#[derive(Debug, Clone, PartialEq)]
enum Step {
    Key(String),
    Index(usize),
}

/// A parameter as requested, before it is resolved against a description.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterRequest {
    /// Field path.
    pub field: String,
    /// `None` = shared; `Some(Scope)` otherwise.
    pub scope: Scope,
    /// Bounds (file unit).
    pub lower: f64,
    /// Upper bound (file unit).
    pub upper: f64,
}

/// Which modules a requested parameter covers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scope {
    /// One value for every module.
    Shared,
    /// Module N (from 1).
    Module(usize),
    /// One parameter per module.
    Each,
}

/// Fields that enter affinely (see [`Parameter::affine`]): the elastic energies are ∝ E, the
/// gravity potential ∝ mass (weight, density) and affine in the centre-of-mass offset, and the
/// tracked point moves with its tip-frame coordinates.
const AFFINE_FIELDS: [&str; 6] = [
    "youngs_modulus_kpa",
    "weight_n",
    "mass_g",
    "density_kg_m3",
    "offset_mm",
    "tracked_point_mm",
];

/// Keys a module may give instead of one another (exactly one is present).
const MASS_KEYS: [&str; 3] = ["weight_n", "mass_g", "density_kg_m3"];

impl ParameterRequest {
    /// Parses `FIELD[@SCOPE][=LOW:HIGH]`.
    ///
    /// # Errors
    /// [`IdentificationError::BadParameter`] naming the text and what is wrong.
    pub fn parse(text: &str) -> Result<ParameterRequest, IdentificationError> {
        let bad = |why: String| IdentificationError::BadParameter {
            parameter: text.to_string(),
            problem: why,
        };
        let text_t = text.trim();
        let (head, bounds) = match text_t.split_once('=') {
            Some((h, b)) => (h.trim(), Some(b.trim())),
            None => (text_t, None),
        };
        let (field, scope) = match head.split_once('@') {
            Some((f, s)) => {
                let scope = match s.trim() {
                    "each" => Scope::Each,
                    n => match n.parse::<usize>() {
                        Ok(n) if n >= 1 => Scope::Module(n),
                        _ => {
                            return Err(bad(format!(
                                "scope {n:?} is neither a module number (1, 2, …) nor `each`"
                            )))
                        }
                    },
                };
                (f.trim(), scope)
            }
            None => (head, Scope::Shared),
        };
        if field.is_empty() {
            return Err(bad("no field name".into()));
        }
        let (mut lower, mut upper) = (f64::NEG_INFINITY, f64::INFINITY);
        if let Some(b) = bounds {
            let Some((lo, hi)) = b.split_once(':') else {
                return Err(bad(format!(
                    "bounds {b:?} are not LOW:HIGH (either side may be empty)"
                )));
            };
            let num = |s: &str, default: f64| -> Result<f64, IdentificationError> {
                let s = s.trim();
                if s.is_empty() {
                    return Ok(default);
                }
                match s.parse::<f64>() {
                    Ok(v) if !v.is_nan() => Ok(v),
                    _ => Err(bad(format!("bound {s:?} is not a number"))),
                }
            };
            lower = num(lo, f64::NEG_INFINITY)?;
            upper = num(hi, f64::INFINITY)?;
            if !(lower < upper) {
                return Err(bad(format!(
                    "the lower bound {lower} is not below the upper bound {upper}"
                )));
            }
        }
        Ok(ParameterRequest {
            field: field.to_string(),
            scope,
            lower,
            upper,
        })
    }

    /// Parses a comma-separated list (the CLI's `--fit`).
    ///
    /// # Errors
    /// As [`parse`](Self::parse); an empty list is an error too.
    pub fn parse_list(text: &str) -> Result<Vec<ParameterRequest>, IdentificationError> {
        let items: Vec<&str> = text.split(',').filter(|s| !s.trim().is_empty()).collect();
        if items.is_empty() {
            return Err(IdentificationError::NoParameters);
        }
        items.into_iter().map(ParameterRequest::parse).collect()
    }
}

/// The table form of a description.
pub(crate) fn spec_table(spec: &RobotSpec) -> toml::Value {
    toml::Value::try_from(spec).expect("a RobotSpec always serializes to a TOML table")
}

/// Resolves requests against a description: expands `each`, finds every location, reads and checks
/// the start values and the bounds.
///
/// # Errors
/// [`IdentificationError`] for a field that does not exist or is not numeric, a module that does
/// not exist, shared start values that differ, bounds that exclude the start value, a parameter
/// given twice.
pub fn resolve(
    requests: &[ParameterRequest],
    spec: &RobotSpec,
) -> Result<Vec<Parameter>, IdentificationError> {
    if requests.is_empty() {
        return Err(IdentificationError::NoParameters);
    }
    let table = spec_table(spec);
    let n_modules = spec.modules.len();
    let mut out: Vec<Parameter> = Vec::new();
    for req in requests {
        let segments: Vec<&str> = req.field.split('.').map(str::trim).collect();
        let top_level = table.get(segments[0]).is_some() && segments[0] != "module";
        /// What one resolved parameter covers.
        enum Target {
            TopLevel,
            AllModules,
            Module(usize),
        }
        let targets: Vec<Target> = if top_level {
            if req.scope != Scope::Shared {
                return Err(IdentificationError::BadParameter {
                    parameter: req.field.clone(),
                    problem: "a top-level field of the description takes no module scope".into(),
                });
            }
            vec![Target::TopLevel]
        } else {
            match req.scope {
                Scope::Shared => vec![Target::AllModules],
                Scope::Module(n) if n <= n_modules => vec![Target::Module(n - 1)],
                Scope::Module(n) => {
                    return Err(IdentificationError::BadParameter {
                        parameter: format!("{}@{n}", req.field),
                        problem: format!("the robot has {n_modules} module(s)"),
                    })
                }
                Scope::Each => (0..n_modules).map(Target::Module).collect(),
            }
        };
        for target in targets {
            let (name, modules): (String, Vec<usize>) = match target {
                Target::TopLevel => (req.field.clone(), vec![]),
                Target::AllModules => (req.field.clone(), (0..n_modules).collect()),
                Target::Module(m) => (format!("{}@{}", req.field, m + 1), vec![m]),
            };
            let mut locations = Vec::new();
            if modules.is_empty() {
                locate(&table, &[], &segments, &name, &mut locations)?;
            } else {
                for &m in &modules {
                    let prefix = vec![Step::Key("module".into()), Step::Index(m)];
                    let module_table = get(&table, &prefix).expect("module exists");
                    locate(module_table, &prefix, &segments, &name, &mut locations)?;
                }
            }
            let values: Vec<f64> = locations
                .iter()
                .map(|loc| read(&table, loc).unwrap_or(0.0))
                .collect();
            let start = values[0];
            if let Some(v) = values
                .iter()
                .find(|v| (**v - start).abs() > 1e-12 * start.abs().max(1e-300))
            {
                return Err(IdentificationError::BadParameter {
                    parameter: name,
                    problem: format!(
                        "one shared value is asked for but the description holds different values ({start} and {v}); \
                         fit them separately (`{}@each`, or `@N` per module, or an index such as `chamber.2.…`)",
                        req.field
                    ),
                });
            }
            if !(req.lower <= start && start <= req.upper) {
                return Err(IdentificationError::BoundsExcludeStart {
                    parameter: name,
                    start,
                    lower: req.lower,
                    upper: req.upper,
                });
            }
            if out.iter().any(|p| overlaps(&p.locations, &locations)) {
                return Err(IdentificationError::BadParameter {
                    parameter: name,
                    problem: "covers a field that another fit parameter already covers".into(),
                });
            }
            let leaf = segments
                .iter()
                .rev()
                .find(|s| !matches!(**s, "x" | "y" | "z") && s.parse::<usize>().is_err())
                .copied()
                .unwrap_or("");
            out.push(Parameter {
                name,
                field: req.field.clone(),
                modules,
                lower: req.lower,
                upper: req.upper,
                start,
                affine: AFFINE_FIELDS.contains(&leaf),
                locations,
            });
        }
    }
    Ok(out)
}

fn overlaps(a: &[Vec<Step>], b: &[Vec<Step>]) -> bool {
    a.iter().any(|x| b.contains(x))
}

fn get<'v>(v: &'v toml::Value, path: &[Step]) -> Option<&'v toml::Value> {
    path.iter().try_fold(v, |v, s| match s {
        Step::Key(k) => v.get(k.as_str()),
        Step::Index(i) => v.get(*i),
    })
}

fn read(v: &toml::Value, path: &[Step]) -> Option<f64> {
    match get(v, path)? {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// Numeric keys of a table, for messages.
fn numeric_keys(v: &toml::Value) -> String {
    let Some(t) = v.as_table() else {
        return String::new();
    };
    let mut keys: Vec<String> = t
        .iter()
        .filter_map(|(k, v)| match v {
            toml::Value::Float(_) => Some(k.clone()),
            toml::Value::Array(a) if a.iter().all(|x| x.is_float() || x.is_integer()) => {
                Some(format!("{k}.x|y|z"))
            }
            toml::Value::Array(a) if a.iter().all(|x| x.is_table()) && !a.is_empty() => {
                Some(format!("{k}[.N].…"))
            }
            toml::Value::Table(_) => Some(format!("{k}.…")),
            _ => None,
        })
        .collect();
    keys.sort();
    keys.join(", ")
}

/// Finds every numeric location of `segments` under `v` (at `prefix`).
fn locate(
    v: &toml::Value,
    prefix: &[Step],
    segments: &[&str],
    name: &str,
    out: &mut Vec<Vec<Step>>,
) -> Result<(), IdentificationError> {
    let bad = |problem: String| IdentificationError::BadParameter {
        parameter: name.to_string(),
        problem,
    };
    let Some((&seg, rest)) = segments.split_first() else {
        return match v {
            toml::Value::Float(_) => {
                out.push(prefix.to_vec());
                Ok(())
            }
            toml::Value::Integer(_) => Err(bad(
                "is an integer setting (a chamber's channel), not a continuous parameter".into(),
            )),
            toml::Value::Array(a) if a.iter().all(|x| x.is_float() || x.is_integer()) => Err(bad(
                "is a vector: name a component, e.g. `….x`, `….y` or `….z`".into(),
            )),
            toml::Value::Array(_) => Err(bad(
                "is a list of tables: name a numeric field inside it".into(),
            )),
            toml::Value::Table(_) => Err(bad(format!(
                "is a table: name one of its numeric fields ({})",
                numeric_keys(v)
            ))),
            _ => Err(bad("is not numeric".into())),
        };
    };
    match v {
        toml::Value::Table(t) => {
            let Some(child) = t.get(seg) else {
                // Optional keys that the description may omit.
                if seg == "tracked_point_mm" && t.contains_key("length_mm") {
                    // Absent = the tip itself: [0, 0, 0]; `apply` creates it.
                    let comp = rest.first().and_then(|c| component(c)).ok_or_else(|| {
                        bad("is a vector: name a component, e.g. `tracked_point_mm.y`".into())
                    })?;
                    let mut p = prefix.to_vec();
                    p.push(Step::Key(seg.into()));
                    p.push(Step::Index(comp));
                    out.push(p);
                    return Ok(());
                }
                if MASS_KEYS.contains(&seg) {
                    if let Some(given) = MASS_KEYS.iter().find(|k| t.contains_key(**k)) {
                        return Err(bad(format!(
                            "this description gives the mass as `{given}`, not `{seg}`: fit `{given}`"
                        )));
                    }
                }
                return Err(bad(format!(
                    "no field `{seg}` here; numeric fields: {}",
                    numeric_keys(v)
                )));
            };
            let mut p = prefix.to_vec();
            p.push(Step::Key(seg.into()));
            locate(child, &p, rest, name, out)
        }
        toml::Value::Array(a) => {
            let numeric = a.iter().all(|x| x.is_float() || x.is_integer());
            if numeric {
                let i = component(seg)
                    .filter(|i| *i < a.len())
                    .ok_or_else(|| bad(format!("`{seg}` is not a component (x, y or z)")))?;
                let mut p = prefix.to_vec();
                p.push(Step::Index(i));
                return locate(&a[i], &p, rest, name, out);
            }
            // A list of tables: an index, or every element.
            match seg.parse::<usize>() {
                Ok(i) if i >= 1 && i <= a.len() => {
                    let mut p = prefix.to_vec();
                    p.push(Step::Index(i - 1));
                    locate(&a[i - 1], &p, rest, name, out)
                }
                Ok(i) => Err(bad(format!(
                    "there is no element {i} (the list has {})",
                    a.len()
                ))),
                Err(_) => {
                    if a.is_empty() {
                        return Err(bad("the list is empty".into()));
                    }
                    for (i, item) in a.iter().enumerate() {
                        let mut p = prefix.to_vec();
                        p.push(Step::Index(i));
                        locate(item, &p, segments, name, out)?;
                    }
                    Ok(())
                }
            }
        }
        _ => Err(bad(format!(
            "`{seg}` goes inside a value that is not a table"
        ))),
    }
}

fn component(s: &str) -> Option<usize> {
    match s {
        "x" | "1" => Some(0),
        "y" | "2" => Some(1),
        "z" | "3" => Some(2),
        _ => None,
    }
}

/// Writes parameter values into the table form (creating an absent `tracked_point_mm`).
pub(crate) fn apply(table: &mut toml::Value, params: &[Parameter], values: &[f64]) {
    for (p, &x) in params.iter().zip(values) {
        for loc in &p.locations {
            set(table, loc, x);
        }
    }
}

fn set(v: &mut toml::Value, path: &[Step], x: f64) {
    let Some((step, rest)) = path.split_first() else {
        *v = toml::Value::Float(x);
        return;
    };
    match step {
        Step::Key(k) => {
            let t = v.as_table_mut().expect("located in a table");
            let child = t
                .entry(k.clone())
                .or_insert_with(|| toml::Value::Array(vec![toml::Value::Float(0.0); 3]));
            set(child, rest, x);
        }
        Step::Index(i) => {
            let a = v.as_array_mut().expect("located in a list");
            set(&mut a[*i], rest, x);
        }
    }
}

/// The description with parameter values applied.
pub(crate) fn spec_with(
    table: &toml::Value,
    params: &[Parameter],
    values: &[f64],
) -> Result<RobotSpec, toml::de::Error> {
    let mut t = table.clone();
    apply(&mut t, params, values);
    t.try_into::<RobotSpec>()
}
