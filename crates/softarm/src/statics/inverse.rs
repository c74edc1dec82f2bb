//! Inverse statics (poses → pressures): per module `A p_n = b_n` (MODEL.md §6).

use super::{Arm, StaticsError, FEASIBILITY_SLACK};
use crate::error::DomainError;
use crate::kinematics::{chain_from_world_points, chain_links, Arc, ChainLink};
use crate::limits;
use crate::loads::{generalized_forces_on_chain, Loads};
use crate::math::Vec3;
use crate::module_index::ModuleIndex;
use crate::robot::CHANNELS;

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
    /// All pressures within `0 ≤ p ≤ max_pressure` (up to [`FEASIBILITY_SLACK`]).
    pub feasible: bool,
    /// Why not feasible (empty when feasible).
    pub status: String,
}

/// Result of inverse statics for a pose of the arm.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct InverseSolution {
    /// Per module, from the base.
    pub modules: Vec<ModuleInverse>,
}

impl InverseSolution {
    /// Every module feasible.
    pub fn feasible(&self) -> bool {
        self.modules.iter().all(|m| m.feasible)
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
        let mut links = Vec::with_capacity(points_world_m.len());
        // The kinematic inverse walks the chain once; its frames and Jacobians serve the loads.
        chain_from_world_points(
            &self.twist_frames,
            &self.markers,
            points_world_m,
            &mut links,
        )?;
        self.inverse_statics_on_chain(links, loads)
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
        self.inverse_statics_on_chain(links, loads)
    }

    /// `A p_n = b_n` per module on a walked chain: domain checks, the generalised forces of the
    /// loads by one sweep from the tip, `b = ∇U − Q`, and the pressures.
    fn inverse_statics_on_chain(
        &self,
        links: Vec<ChainLink>,
        loads: &Loads,
    ) -> Result<InverseSolution, StaticsError> {
        for (n, link) in links.iter().enumerate() {
            self.check_module_fast(n, &link.q)?;
        }
        // b_n = ∇U_n − Q_n, the elastic part first; the sweep subtracts the loads' part.
        let mut modules: Vec<ModuleInverse> = links
            .iter()
            .enumerate()
            .map(|(n, link)| {
                let r = link.tip.rotation;
                let t = link.tip.translation;
                ModuleInverse {
                    // Holds b until the solve below.
                    pressures_pa: self.elastic_energy_gradient(n, &link.q).1.into(),
                    q: link.q.into(),
                    arc: Arc::from_q(&link.q),
                    tip_rotation: [
                        [r[(0, 0)], r[(0, 1)], r[(0, 2)]],
                        [r[(1, 0)], r[(1, 1)], r[(1, 2)]],
                        [r[(2, 0)], r[(2, 1)], r[(2, 2)]],
                    ],
                    tip_world_m: t.into(),
                    feasible: true,
                    status: String::new(),
                }
            })
            .collect();
        generalized_forces_on_chain(&self.robot, &links, loads, |n, force| {
            let b = &mut modules[n].pressures_pa;
            for i in 0..3 {
                b[i] -= force[i];
            }
        });
        for (n, (m, link)) in modules.iter_mut().zip(&links).enumerate() {
            let b = Vec3::from(m.pressures_pa);
            let p = self.solve_pressures(n, &link.q, &b)?;
            // One pass over the result: an overflow inside the model is an error, never a
            // number (a NaN compares false against both feasibility bounds below).
            if let Some(k) = (0..CHANNELS).find(|&k| !p[k].is_finite()) {
                return Err(StaticsError::NotFiniteResult {
                    module: ModuleIndex::new(n),
                    quantity: format!("p{}", k + 1),
                    value: p[k],
                });
            }
            if let Some(v) = m.tip_world_m.iter().find(|v| !v.is_finite()) {
                return Err(StaticsError::NotFiniteResult {
                    module: ModuleIndex::new(n),
                    quantity: "tip position".into(),
                    value: *v,
                });
            }
            m.pressures_pa = p.into();
            let pmax = self.robot.modules[n].max_pressure_pa;
            // Rounding allowance: a pose computed from 0 kPa comes back as −1e-15 kPa.
            let slack = FEASIBILITY_SLACK * pmax;
            for (k, pk) in p.iter().enumerate() {
                if *pk < -slack || *pk > pmax + slack {
                    let s = &mut m.status;
                    if s.is_empty() {
                        s.reserve(120);
                    } else {
                        s.push_str("; ");
                    }
                    s.push_str("channel ");
                    s.push(char::from(b'1' + k as u8));
                    s.push_str(" needs ");
                    push_fixed4(s, pk / 1e3);
                    if *pk < -slack {
                        s.push_str(" kPa < 0");
                    } else {
                        s.push_str(" kPa > max ");
                        push_fixed4(s, pmax / 1e3);
                        s.push_str(" kPa");
                    }
                }
            }
            m.feasible = m.status.is_empty();
        }
        Ok(InverseSolution { modules })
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
            let il = 1.0 / self.robot.modules[n].length_m;
            let x = g_inv_t * b;
            let mut p = Vec3::zeros();
            for k in 0..CHANNELS {
                let j = chamber_of[k];
                let g = &self.length_gradients[n][j];
                let lambda = (q[0] * g[0] + q[1] * g[1] + q[2]) * il;
                p[k] = x[k] / self.chambers[n][j].dvolume_dlength(lambda);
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

/// Appends `format!("{x:.4}")` to `s`: by integer digits when `x·1e4` is far from a rounding tie
/// and small enough to be exact to 1e-6 (then the digits are those of the exact decimal
/// rounding), else by the formatter — the same text, without its slow exact-mode path.
fn push_fixed4(s: &mut String, x: f64) {
    let v = x.abs() * 1e4;
    let frac = v - v.floor();
    if v < 1e10 && (frac - 0.5).abs() > 1e-3 {
        let mut n = v.round() as u64;
        // Digits from the last: 4 decimals, the point, then at least one integer digit.
        let mut digits = [0u8; 24];
        let mut i = digits.len();
        let mut k = 0;
        while k < 5 || n > 0 {
            if k == 4 {
                i -= 1;
                digits[i] = b'.';
            }
            i -= 1;
            digits[i] = b'0' + (n % 10) as u8;
            n /= 10;
            k += 1;
        }
        if x.is_sign_negative() {
            s.push('-');
        }
        for &d in &digits[i..] {
            s.push(char::from(d));
        }
    } else {
        use std::fmt::Write;
        let _ = write!(s, "{x:.4}");
    }
}

#[cfg(test)]
mod tests {
    use super::push_fixed4;

    #[test]
    fn fixed4_text_equals_the_formatter() {
        let mut values = vec![
            0.0,
            -0.0,
            1e-9,
            -1e-9,
            0.00005,
            -0.00005,
            1.03125,
            -2.50005,
            99.99995,
            100.0,
            -15.453066617033915,
            1e7,
            -3.3e12,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        values.extend((0..20000).map(|i| (i as f64 * 0.7311 - 7000.0) * 1.0001f64.powi(i % 97)));
        for x in values {
            let mut s = String::new();
            push_fixed4(&mut s, x);
            assert_eq!(s, format!("{x:.4}"), "x = {x:e}");
        }
    }
}
