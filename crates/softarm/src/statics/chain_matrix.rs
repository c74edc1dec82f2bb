//! The stiffness of a serial chain as a block semiseparable matrix, factored and solved in O(N).
//!
//! Each module's elastic and gas energy is local (a 3×3 block on the diagonal); loads couple
//! modules only through the kinematic chain, and there every off-diagonal block is a product of
//! two 3×3 factors, one of each module: below the diagonal `K[b,a] = P_bᵀ Q_a` (b > a), above it
//! `K[b,a] = S_bᵀ T_a` (b < a) ([`crate::loads::LoadStiffnessBlocks`] gives the factors). Block
//! Gaussian elimination keeps that form: after eliminating modules `0..b` the remaining
//! off-diagonal blocks are `P_cᵀ (Q_a − Φ_b T_a)` and `(S_c − Φ_bᵀ P_c)ᵀ T_a` with one R×R matrix
//! `Φ_b`, so the factorisation, the solve and the inertia count cost O(N R³), not O(N³).

use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, SVector, Vector3};

type M3 = Matrix3<f64>;

/// A 3N × 3N matrix of 3×3 blocks: `D_b` on the diagonal, `P_bᵀ Q_a` below (b > a) and `S_bᵀ T_a`
/// above (b < a), the factors R×3.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ChainMatrix<const R: usize> {
    pub(crate) diagonal: Vec<M3>,
    pub(crate) p: Vec<SMatrix<f64, R, 3>>,
    pub(crate) q: Vec<SMatrix<f64, R, 3>>,
    pub(crate) s: Vec<SMatrix<f64, R, 3>>,
    pub(crate) t: Vec<SMatrix<f64, R, 3>>,
}

/// Block LU factors of a [`ChainMatrix`] (no pivoting across blocks; the 3×3 pivot blocks held
/// as their inverses, which the elimination forms anyway).
#[derive(Debug, Clone)]
pub(crate) struct ChainLu<'a, const R: usize> {
    matrix: &'a ChainMatrix<R>,
    /// Inverses of the pivot blocks.
    pivots: Vec<M3>,
    /// `Q_b − Φ_b T_b`: the lower factors after the elimination of modules `0..b`.
    q_reduced: Vec<SMatrix<f64, R, 3>>,
    /// `S_b − Φ_bᵀ P_b`: the upper factors after it.
    s_reduced: Vec<SMatrix<f64, R, 3>>,
}

impl<const R: usize> ChainMatrix<R> {
    /// Number of 3×3 block rows (modules).
    pub(crate) fn blocks(&self) -> usize {
        self.diagonal.len()
    }

    /// The dense matrix.
    pub(crate) fn dense(&self) -> DMatrix<f64> {
        let n = self.blocks();
        let mut k = DMatrix::zeros(3 * n, 3 * n);
        for b in 0..n {
            for a in 0..n {
                let block = match a.cmp(&b) {
                    std::cmp::Ordering::Less => self.p[b].transpose() * self.q[a],
                    std::cmp::Ordering::Equal => self.diagonal[b],
                    std::cmp::Ordering::Greater => self.s[b].transpose() * self.t[a],
                };
                k.fixed_view_mut::<3, 3>(3 * b, 3 * a).copy_from(&block);
            }
        }
        k
    }

    /// `K x` in O(N).
    pub(crate) fn mul_vec(&self, x: &DVector<f64>) -> DVector<f64> {
        let n = self.blocks();
        let xb = |b: usize| -> Vector3<f64> { x.fixed_rows::<3>(3 * b).into_owned() };
        let mut y = DVector::zeros(3 * n);
        // Σ_{a<b} Q_a x_a, forwards; Σ_{a>b} T_a x_a, backwards.
        let mut below = SVector::<f64, R>::zeros();
        for b in 0..n {
            let yb = self.diagonal[b] * xb(b) + self.p[b].transpose() * below;
            y.fixed_rows_mut::<3>(3 * b).copy_from(&yb);
            below += self.q[b] * xb(b);
        }
        let mut above = SVector::<f64, R>::zeros();
        for b in (0..n).rev() {
            let mut yb = y.fixed_rows_mut::<3>(3 * b);
            yb += self.s[b].transpose() * above;
            above += self.t[b] * xb(b);
        }
        y
    }

    /// Block Gaussian elimination of `K − shift·I`: each pivot block (the Schur complement of the
    /// leading principal submatrix) and the reduced factors go in order to `pivot`, which returns
    /// the pivot's inverse; `None` when `pivot` refuses one.
    fn eliminate(
        &self,
        shift: f64,
        mut pivot: impl FnMut(M3, SMatrix<f64, R, 3>, SMatrix<f64, R, 3>) -> Option<M3>,
    ) -> Option<()> {
        let mut phi = SMatrix::<f64, R, R>::zeros();
        for b in 0..self.blocks() {
            let phi_t = phi * self.t[b];
            let pivot_block =
                self.diagonal[b] - self.p[b].transpose() * phi_t - M3::identity() * shift;
            let q_reduced = self.q[b] - phi_t;
            let s_reduced = self.s[b] - phi.transpose() * self.p[b];
            // Φ_{b+1} = Φ_b + Q̃_b S_b⁻¹ S̃_bᵀ.
            let inverse = pivot(pivot_block, q_reduced, s_reduced)?;
            phi += q_reduced * inverse * s_reduced.transpose();
        }
        Some(())
    }

    /// Block LU factorisation; `None` when a pivot block is singular or not finite (then a dense
    /// factorisation with pivoting is the way).
    pub(crate) fn lu(&self) -> Option<ChainLu<'_, R>> {
        self.lu_shifted(0.0)
    }

    /// Block LU factorisation of `K − shift·I` (as [`lu`](Self::lu)).
    fn lu_shifted(&self, shift: f64) -> Option<ChainLu<'_, R>> {
        let n = self.blocks();
        let mut pivots = Vec::with_capacity(n);
        let mut q_reduced = Vec::with_capacity(n);
        let mut s_reduced = Vec::with_capacity(n);
        self.eliminate(shift, |block, qr, sr| {
            let inverse = block.try_inverse()?;
            if !inverse.iter().all(|v| v.is_finite()) {
                return None;
            }
            pivots.push(inverse);
            q_reduced.push(qr);
            s_reduced.push(sr);
            Some(inverse)
        })?;
        Some(ChainLu {
            matrix: self,
            pivots,
            q_reduced,
            s_reduced,
        })
    }

    /// Number of eigenvalues below `shift` of a symmetric chain matrix (lower factors the
    /// transposes of the upper ones), by Sylvester's law of inertia over the pivot blocks; `None`
    /// when a pivot is singular at this shift.
    pub(crate) fn count_below(&self, shift: f64) -> Option<usize> {
        let mut count = 0;
        self.eliminate(shift, |block, _, _| {
            count += negative_pivots(&block)?;
            let inverse = block.try_inverse()?;
            inverse.iter().all(|v| v.is_finite()).then_some(inverse)
        })?;
        Some(count)
    }

    /// Smallest eigenvalue of a symmetric chain matrix, by bisection on the inertia count to the
    /// resolution of f64 (the bracket: Cauchy's interlacing above, a norm bound below); `None`
    /// when a count fails (a pivot exactly singular), for the caller's dense fallback.
    pub(crate) fn min_symmetric_eigenvalue(&self) -> Option<f64> {
        // Interlacing: λ_min ≤ λ_min of every diagonal block.
        let mut hi = f64::INFINITY;
        let mut norm_sq = 0.0;
        let n = self.blocks();
        // The off-diagonal blocks' share in O(N R³): Σ_{a<b} ‖P_bᵀ Q_a‖² = Σ_b tr(P_bᵀ W_b P_b)
        // with W_b = Σ_{a<b} Q_a Q_aᵀ.
        let mut gram = SMatrix::<f64, R, R>::zeros();
        for b in 0..n {
            hi = hi.min(self.diagonal[b].symmetric_eigenvalues().min());
            norm_sq += self.diagonal[b].norm_squared();
            norm_sq += 2.0 * (self.p[b].transpose() * gram * self.p[b]).trace();
            gram += self.q[b] * self.q[b].transpose();
        }
        let norm = norm_sq.sqrt();
        let mut lo = -norm;
        if !(hi.is_finite() && norm.is_finite()) {
            return None;
        }
        if hi <= lo {
            return Some(hi);
        }
        // The upper end of the bracket has at least one eigenvalue at or below it; keep it so.
        let resolution = 4.0 * f64::EPSILON * norm.max(f64::MIN_POSITIVE);
        // Once the bracket holds the smallest eigenvalue alone, a few steps of inverse iteration
        // from its lower end (drawn to that eigenvalue, as the next lies above the bracket),
        // turning into Rayleigh quotient iteration, usually end the search; tried again after
        // further halvings when the next eigenvalue is close (clustered eigenvalues of long arms).
        let (mut hi_count, mut steps, mut next_try, mut tries) = (usize::MAX, 0, 0, 0);
        while hi - lo > resolution {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            steps += 1;
            let below = self.count_below(mid)?;
            if below == 0 {
                lo = mid;
            } else {
                hi = mid;
                hi_count = below;
            }
            if hi_count == 1 && steps >= next_try && tries < 3 {
                tries += 1;
                next_try = steps + 8;
                if let Some(lambda) = self.rayleigh_in_bracket(lo, hi, norm) {
                    return Some(lambda);
                }
            }
        }
        Some(0.5 * (lo + hi))
    }
}

impl<const R: usize> ChainMatrix<R> {
    /// The eigenvalue of a symmetric chain matrix in `[lo, hi]`, when that bracket holds exactly
    /// one and none lies below it, by inverse iteration shifted to `lo` (the eigenvalue nearest
    /// to it is the bracket's) turning into Rayleigh quotient iteration once the quotient falls
    /// inside the bracket (O(N) per step through the shifted block LU). Accepted
    /// only when proved: the residual `‖K x − ρ x‖` bounds the distance from `ρ` to some
    /// eigenvalue, and `[ρ − ‖K x − ρ x‖, ρ + ‖K x − ρ x‖]` (with rounding room) lies inside the
    /// bracket, so that eigenvalue is the bracket's one. `None` otherwise (the caller bisects on).
    fn rayleigh_in_bracket(&self, lo: f64, hi: f64, norm: f64) -> Option<f64> {
        let n = 3 * self.blocks();
        // A fixed start vector with a component along every eigenvector in practice.
        let mut x = DVector::from_fn(n, |i, _| 1.0 + 0.5 * (0.7 * i as f64).sin());
        x /= x.norm();
        let mut shift = lo;
        // Rounding of K x at the scale of the matrix.
        let rounding = 64.0 * f64::EPSILON * norm;
        for _ in 0..5 {
            let y = self.lu_shifted(shift)?.solve(&x)?;
            let y_norm = y.norm();
            if !(y_norm.is_finite() && y_norm > 0.0) {
                return None;
            }
            x = y / y_norm;
            let kx = self.mul_vec(&x);
            let rho = x.dot(&kx);
            let residual = (kx - &x * rho).norm();
            if residual <= rounding {
                let room = residual + rounding;
                return (rho - room >= lo && rho + room <= hi).then_some(rho);
            }
            // The quotient becomes the shift once inside the bracket; until then the lower end.
            if rho > lo && rho < hi {
                shift = rho;
            }
        }
        None
    }
}

/// Negative eigenvalues of a symmetric 3×3 block (its symmetric part), by the signs of its
/// LDLᵀ pivots; `None` at a zero pivot.
fn negative_pivots(block: &M3) -> Option<usize> {
    let a = (block + block.transpose()) * 0.5;
    let d1 = a[(0, 0)];
    if d1 == 0.0 {
        return None;
    }
    let minor2 = a[(0, 0)] * a[(1, 1)] - a[(0, 1)] * a[(1, 0)];
    if minor2 == 0.0 {
        return None;
    }
    let d2 = minor2 / d1;
    let d3 = a.determinant() / minor2;
    if !(d1.is_finite() && d2.is_finite() && d3.is_finite()) || d3 == 0.0 {
        return None;
    }
    Some([d1, d2, d3].iter().filter(|d| **d < 0.0).count())
}

impl<const R: usize> ChainLu<'_, R> {
    /// Solves `K x = y` in O(N): forward substitution through `L`, backward through `U`.
    pub(crate) fn solve(&self, y: &DVector<f64>) -> Option<DVector<f64>> {
        let m = self.matrix;
        let n = m.blocks();
        let mut z = DVector::zeros(3 * n);
        let mut below = SVector::<f64, R>::zeros();
        for b in 0..n {
            let zb: Vector3<f64> =
                y.fixed_rows::<3>(3 * b).into_owned() - m.p[b].transpose() * below;
            z.fixed_rows_mut::<3>(3 * b).copy_from(&zb);
            below += self.q_reduced[b] * (self.pivots[b] * zb);
        }
        let mut above = SVector::<f64, R>::zeros();
        for b in (0..n).rev() {
            let rhs: Vector3<f64> =
                z.fixed_rows::<3>(3 * b).into_owned() - self.s_reduced[b].transpose() * above;
            let xb = self.pivots[b] * rhs;
            z.fixed_rows_mut::<3>(3 * b).copy_from(&xb);
            above += m.t[b] * xb;
        }
        z.iter().all(|v| v.is_finite()).then_some(z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic pseudo-random chain matrix (a fixed linear congruential sequence).
    fn random_chain<const R: usize>(n: usize, seed: u64, symmetric: bool) -> ChainMatrix<R> {
        let mut state = seed;
        let mut next = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let mut gen = || SMatrix::<f64, R, 3>::from_fn(|_, _| next());
        let p: Vec<_> = (0..n).map(|_| gen()).collect();
        let q: Vec<_> = (0..n).map(|_| gen()).collect();
        let (s, t) = if symmetric {
            (q.clone(), p.clone())
        } else {
            (
                (0..n).map(|_| gen()).collect(),
                (0..n).map(|_| gen()).collect(),
            )
        };
        let diagonal = (0..n)
            .map(|_| {
                let d = M3::from_fn(|_, _| next()) + M3::identity() * 3.0;
                if symmetric {
                    (d + d.transpose()) * 0.5
                } else {
                    d
                }
            })
            .collect();
        ChainMatrix {
            diagonal,
            p,
            q,
            s,
            t,
        }
    }

    #[test]
    fn the_chain_product_and_solve_equal_the_dense_ones() {
        for n in 1..=12 {
            let k = random_chain::<3>(n, 17 + n as u64, false);
            let dense = k.dense();
            let x = DVector::from_fn(3 * n, |i, _| (0.37 * i as f64).sin());
            let y = &dense * &x;
            let product = k.mul_vec(&x);
            assert!((&product - &y).amax() <= 1e-14 * y.amax(), "n = {n}");
            let solved = k.lu().unwrap().solve(&y).unwrap();
            let reference = dense.clone().lu().solve(&y).unwrap();
            let scale = reference.amax();
            assert!(
                (&solved - &reference).amax() <= 1e-11 * scale,
                "n = {n}: {}",
                (&solved - &reference).amax() / scale
            );
        }
    }

    #[test]
    fn the_inertia_bisection_gives_the_dense_smallest_eigenvalue() {
        let mut proved = 0;
        for n in 1..=12 {
            let k = random_chain::<6>(n, 101 + n as u64, true);
            let dense = k.dense();
            assert!((&dense - dense.transpose()).amax() == 0.0);
            let eig = dense.symmetric_eigenvalues();
            let reference = eig.min();
            let got = k.min_symmetric_eigenvalue().unwrap();
            let scale = eig.amax();
            // Inverse and Rayleigh quotient iteration in a bracket holding the smallest eigenvalue
            // alone (up to half-way to the next), where it proves its answer, gives the same.
            let next = eig
                .iter()
                .copied()
                .filter(|e| *e > reference)
                .fold(f64::INFINITY, f64::min);
            let upper = if next.is_finite() {
                0.5 * (reference + next)
            } else {
                reference + 1.0
            };
            if let Some(rayleigh) = k.rayleigh_in_bracket(reference - 0.1, upper, dense.norm()) {
                proved += 1;
                assert!(
                    (rayleigh - reference).abs() <= 1e-13 * scale,
                    "n = {n}: {rayleigh} vs {reference}"
                );
            }
            assert!(
                (got - reference).abs() <= 1e-13 * scale,
                "n = {n}: {got} vs {reference}"
            );
            for shift in [reference - 1e-6, reference + 1e-6, 0.0] {
                let below = eig.iter().filter(|e| **e < shift).count();
                assert_eq!(k.count_below(shift), Some(below), "n = {n}, shift {shift}");
            }
        }
        // The iteration reaches and proves the smallest eigenvalue on most of these matrices
        // (where it does not, the bisection goes on).
        assert!(proved >= 9, "proved {proved} of 12");
    }
}
