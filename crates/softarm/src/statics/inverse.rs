//! Inverse statics (poses → pressures): per module `A p_n = b_n` (MODEL.md §6).

use super::{Arm, StaticsError, FEASIBILITY_SLACK};
use crate::error::DomainError;
use crate::kinematics::{chain_from_world_points, chain_links, Arc, ChainLink};
use crate::limits;
use crate::loads::{generalized_forces_on_chain, Loads};
use crate::math::Vec3;
use crate::module_index::ModuleIndex;
use crate::robot::CHANNELS;
use std::fmt;

/// Which admissible bound a channel pressure is beyond (MODEL.md §7: gauge pressures in
/// `[0, max_pressure]`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PressureBound {
    /// Below 0: a chamber cannot pull.
    Zero,
    /// Above the module's `max_pressure` \[Pa\].
    Max {
        /// The module's largest admissible pressure \[Pa\].
        max_pressure_pa: f64,
    },
}

/// A channel pressure outside `[0, max_pressure]` (beyond [`FEASIBILITY_SLACK`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PressureViolation {
    /// The module.
    pub module: ModuleIndex,
    /// Pressure channel, 0-based (printed from 1).
    pub channel: usize,
    /// The pressure the pose needs \[Pa\] (gauge).
    pub pressure_pa: f64,
    /// The bound it is beyond.
    pub bound: PressureBound,
}

/// `channel 1 needs -3.1000 kPa < 0`, `channel 2 needs 120.0000 kPa > max 100.0000 kPa`.
impl fmt::Display for PressureViolation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let kpa = self.pressure_pa / 1e3;
        write!(f, "channel {} needs {kpa:.4} kPa", self.channel + 1)?;
        match self.bound {
            PressureBound::Zero => write!(f, " < 0"),
            PressureBound::Max { max_pressure_pa } => {
                write!(f, " > max {:.4} kPa", max_pressure_pa / 1e3)
            }
        }
    }
}

/// The channels of one module whose pressure is outside `[0, max_pressure]`, by channel (held
/// inline: a pose costs no allocation, feasible or not).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Infeasibility {
    by_channel: [Option<PressureViolation>; CHANNELS],
}

impl Infeasibility {
    /// No channel outside its bounds.
    pub fn is_empty(&self) -> bool {
        self.by_channel.iter().all(Option::is_none)
    }

    /// The violations, by channel.
    pub fn iter(&self) -> impl Iterator<Item = &PressureViolation> {
        self.by_channel.iter().flatten()
    }

    /// The violation of channel `channel` (0-based), if any.
    pub fn channel(&self, channel: usize) -> Option<&PressureViolation> {
        self.by_channel.get(channel).and_then(Option::as_ref)
    }
}

/// The violations joined by `; ` (empty when feasible): the `status` of the CLI and the API.
impl fmt::Display for Infeasibility {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, v) in self.iter().enumerate() {
            if i > 0 {
                f.write_str("; ")?;
            }
            write!(f, "{v}")?;
        }
        Ok(())
    }
}

/// Written as the list of violations.
impl serde::Serialize for Infeasibility {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_seq(self.iter())
    }
}

/// Result of inverse statics for one module.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ModuleInverse {
    /// Channel pressures \[Pa\] (gauge), channel 1..3.
    pub pressures_pa: [f64; CHANNELS],
    /// q = (Θx \[rad\], Θz \[rad\], l \[m\]).
    pub q: [f64; 3],
    /// (κ, φ, l) view.
    pub arc: Arc,
    /// Tip frame in the world: rotation (row-major) and origin \[m\].
    pub tip_rotation: [[f64; 3]; 3],
    /// Tip origin in the world \[m\].
    pub tip_world_m: [f64; 3],
    /// The channels outside `0 ≤ p ≤ max_pressure` (up to [`FEASIBILITY_SLACK`]); empty when
    /// feasible.
    pub infeasibility: Infeasibility,
}

impl ModuleInverse {
    /// All pressures within `0 ≤ p ≤ max_pressure` (up to [`FEASIBILITY_SLACK`]).
    pub fn feasible(&self) -> bool {
        self.infeasibility.is_empty()
    }
}

/// Result of inverse statics for a pose of the arm.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize)]
pub struct InverseSolution {
    /// Per module, from the base.
    pub modules: Vec<ModuleInverse>,
}

impl InverseSolution {
    /// Every module feasible.
    pub fn feasible(&self) -> bool {
        self.modules.iter().all(ModuleInverse::feasible)
    }
}

/// What [`Arm::inverse_statics_in`] keeps between calls: the solution and the walked chain.
#[derive(Debug, Clone, Default)]
pub struct InverseWorkspace {
    links: Vec<ChainLink>,
    solution: InverseSolution,
}

impl InverseWorkspace {
    /// The solution of the last successful call.
    pub fn solution(&self) -> &InverseSolution {
        &self.solution
    }
}

impl Arm {
    /// Inverse statics: the channel pressures that hold each module's tracked point at the given
    /// world position \[m\] (module tips when no marker is set), under gravity, tip bodies and `loads`.
    pub fn inverse_statics(
        &self,
        points_world_m: &[[f64; 3]],
        loads: &Loads,
    ) -> Result<InverseSolution, StaticsError> {
        let mut workspace = InverseWorkspace::default();
        self.inverse_statics_in(points_world_m, loads, &mut workspace)?;
        Ok(workspace.solution)
    }

    /// [`inverse_statics`](Self::inverse_statics) into a workspace kept between calls: the same
    /// solution, bit for bit, without allocating once the workspace has held a pose of this arm
    /// (for batches of many poses).
    ///
    /// # Errors
    /// As [`inverse_statics`](Self::inverse_statics); the workspace's solution is then
    /// unspecified.
    pub fn inverse_statics_in<'w>(
        &self,
        points_world_m: &[[f64; 3]],
        loads: &Loads,
        workspace: &'w mut InverseWorkspace,
    ) -> Result<&'w InverseSolution, StaticsError> {
        self.validate_inputs(points_world_m.len(), loads)?;
        for (n, p) in points_world_m.iter().enumerate() {
            if !p.iter().all(|v| v.is_finite()) {
                return Err(StaticsError::NotFinite {
                    module: ModuleIndex::new(n),
                    what: "tip position",
                });
            }
            if let Some(v) = p
                .iter()
                .find(|v| !limits::within(**v, limits::MAX_POSITION_M))
            {
                // Beyond the accepted magnitude the model's numbers may overflow: outside its domain.
                return Err(StaticsError::Domain(
                    DomainError::new(
                        "tip position [m]",
                        *v,
                        format!(
                            "beyond the accepted magnitude {:e} m",
                            limits::MAX_POSITION_M
                        ),
                    )
                    .in_module(ModuleIndex::new(n)),
                ));
            }
        }
        let links = &mut workspace.links;
        links.clear();
        // The kinematic inverse walks the chain once; its frames and Jacobians serve the loads.
        chain_from_world_points(&self.twist_frames, &self.markers, points_world_m, links)?;
        self.inverse_statics_on_chain(links, loads, &mut workspace.solution.modules)?;
        Ok(&workspace.solution)
    }

    /// Inverse statics at a given configuration Q (one q per module).
    pub fn inverse_statics_q(
        &self,
        qs: &[Vec3<f64>],
        loads: &Loads,
    ) -> Result<InverseSolution, StaticsError> {
        self.validate_inputs(qs.len(), loads)?;
        let mut links = Vec::with_capacity(qs.len());
        chain_links(&self.twist_frames, qs, &mut links);
        let mut modules = Vec::with_capacity(qs.len());
        self.inverse_statics_on_chain(&links, loads, &mut modules)?;
        Ok(InverseSolution { modules })
    }

    /// `A p_n = b_n` per module on a walked chain: domain checks, the generalised forces of the
    /// loads by one sweep from the tip, `b = ∇U − Q`, and the pressures, into `modules` (its
    /// previous content replaced).
    fn inverse_statics_on_chain(
        &self,
        links: &[ChainLink],
        loads: &Loads,
        modules: &mut Vec<ModuleInverse>,
    ) -> Result<(), StaticsError> {
        for (n, link) in links.iter().enumerate() {
            self.check_module_fast(n, &link.q)?;
        }
        modules.clear();
        modules.extend(links.iter().map(|link| {
            let r = link.tip.rotation;
            let t = link.tip.translation;
            ModuleInverse {
                // Set by the sweep below, which reaches every module once.
                pressures_pa: [0.0; CHANNELS],
                q: link.q.into(),
                arc: Arc::from_q(&link.q),
                tip_rotation: [
                    [r[(0, 0)], r[(0, 1)], r[(0, 2)]],
                    [r[(1, 0)], r[(1, 1)], r[(1, 2)]],
                    [r[(2, 0)], r[(2, 1)], r[(2, 2)]],
                ],
                tip_world_m: t.into(),
                infeasibility: Infeasibility::default(),
            }
        }));
        // The sweep from the tip gives each module's generalised load force Q_n once, final:
        // b_n = ∇U_n − Q_n and the pressures are solved as it goes. It runs tip to base, so the
        // error kept is the last one met: that of the module nearest the base.
        let mut failure = None;
        generalized_forces_on_chain(&self.robot, links, loads, |n, force| {
            let b = self.elastic_energy_gradient(n, &links[n].q).1 - force;
            if let Err(e) = self.module_pressures(n, &links[n].q, &b, &mut modules[n]) {
                failure = Some(e);
            }
        });
        match failure {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// Module n's pressures from `A p = b` into `m`, with the channels outside `[0, max_pressure]`.
    fn module_pressures(
        &self,
        n: usize,
        q: &Vec3<f64>,
        b: &Vec3<f64>,
        m: &mut ModuleInverse,
    ) -> Result<(), StaticsError> {
        let module = ModuleIndex::new(n);
        let p = self.solve_pressures(n, q, b)?;
        // One pass over the result: an overflow inside the model is an error, never a
        // number (a NaN compares false against both feasibility bounds below).
        if let Some(k) = (0..CHANNELS).find(|&k| !p[k].is_finite()) {
            return Err(StaticsError::NotFiniteResult {
                module,
                quantity: format!("p{}", k + 1),
                value: p[k],
            });
        }
        if let Some(v) = m.tip_world_m.iter().find(|v| !v.is_finite()) {
            return Err(StaticsError::NotFiniteResult {
                module,
                quantity: "tip position".into(),
                value: *v,
            });
        }
        m.pressures_pa = p.into();
        let max_pressure_pa = self.robot.modules[n].max_pressure_pa;
        // Rounding allowance: a pose computed from 0 kPa comes back as −1e-15 kPa.
        let slack = FEASIBILITY_SLACK * max_pressure_pa;
        for (k, &pressure_pa) in p.iter().enumerate() {
            let bound = if pressure_pa < -slack {
                PressureBound::Zero
            } else if pressure_pa > max_pressure_pa + slack {
                PressureBound::Max { max_pressure_pa }
            } else {
                continue;
            };
            m.infeasibility.by_channel[k] = Some(PressureViolation {
                module,
                channel: k,
                pressure_pa,
                bound,
            });
        }
        Ok(())
    }

    /// `A p = b` of module n at q: with one chamber per channel `p_k = (G⁻ᵀ b)_k / (dv_C/dl)_k`
    /// (`A = Gᵀ diag(dv_C/dl)`), else by LU of [`pressure_matrix`](Self::pressure_matrix).
    fn solve_pressures(
        &self,
        n: usize,
        q: &Vec3<f64>,
        b: &Vec3<f64>,
    ) -> Result<Vec3<f64>, StaticsError> {
        if let Some((g_inv_t, chamber_of)) = &self.direct_solve[n] {
            let x = g_inv_t * b;
            let mut p = Vec3::zeros();
            for k in 0..CHANNELS {
                let j = chamber_of[k];
                p[k] = x[k] / self.chambers[n][j].dvolume_dlength(self.stretch(n, j, q));
            }
            return Ok(p);
        }
        self.pressure_matrix(n, q)
            .lu()
            .solve(b)
            .ok_or(StaticsError::SingularLayout {
                module: ModuleIndex::new(n),
            })
    }
}
