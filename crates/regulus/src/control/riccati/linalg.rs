//! Small dense linear-algebra helpers of the solvers.

use super::*;

pub(super) fn symmetrize(m: &mut DMatrix<f64>) {
    let t = m.transpose();
    *m += t;
    *m *= 0.5;
}

pub(super) fn norm1(a: &DMatrix<f64>) -> f64 {
    a.column_iter().map(|c| c.iter().map(|x| x.abs()).sum::<f64>()).fold(0.0, f64::max)
}

/// Z ← the nearest Hamiltonian matrix: Z₁₂ and Z₂₁ symmetric, Z₂₂ = −Z₁₁ᵀ.
pub(super) fn project_hamiltonian(z: &mut DMatrix<f64>, n: usize) {
    let z11 = z.view((0, 0), (n, n)).clone_owned();
    let z22 = z.view((n, n), (n, n)).clone_owned();
    let e = (z11 - z22.transpose()) * 0.5;
    z.view_mut((n, n), (n, n)).copy_from(&(-e.transpose()));
    z.view_mut((0, 0), (n, n)).copy_from(&e);
    for (r0, c0) in [(0, n), (n, 0)] {
        let mut blk = z.view((r0, c0), (n, n)).clone_owned();
        symmetrize(&mut blk);
        z.view_mut((r0, c0), (n, n)).copy_from(&blk);
    }
}

/// The least-squares solution of the full-column-rank system M X = R (M tall), by Householder
/// QR; None when M is numerically rank-deficient.
pub(super) fn least_squares(m: DMatrix<f64>, rhs: DMatrix<f64>) -> Option<DMatrix<f64>> {
    let scale = m.norm();
    let qr = m.qr();
    let r = qr.r();
    let min_diag = r.diagonal().iter().fold(f64::INFINITY, |a, x| a.min(x.abs()));
    if min_diag.is_nan() || min_diag <= f64::EPSILON * scale {
        return None;
    }
    let qtb = qr.q().transpose() * rhs;
    let x = r.solve_upper_triangular(&qtb)?;
    x.iter().all(|v| v.is_finite()).then_some(x)
}
