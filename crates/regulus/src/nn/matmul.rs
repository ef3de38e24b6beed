//! The matrix products of the engine, all row-major f32.
//!
//! Batches go to `matrixmultiply`'s sgemm, which picks its AVX / FMA / AVX-512 kernel at run
//! time. A single row (acting, batch 1) goes to plain loops instead, because sgemm packs both
//! operands on every call and that copy costs more than the product itself at that size. The
//! loops exist portably and with explicit AVX vectors, chosen at run time; both do the same
//! operations in the same order (no fused multiply-add), so a result does not depend on
//! which one ran.

/// `C (m×n) = A (m×k) · Bᵀ + beta·C`, where `B` is stored `n×k` row-major.
///
/// This is a layer's forward pass `Y = X Wᵀ (+ bias already in Y)` with `W` stored `out×in`.
pub(crate) fn gemm_a_bt(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], beta: f32, c: &mut [f32]) {
    assert!(a.len() >= m * k && b.len() >= n * k && c.len() >= m * n, "gemm_a_bt: operand too short");
    if m == 0 || n == 0 {
        return;
    }
    // SAFETY: the assert above keeps every index sgemm touches inside the three slices:
    // A is read at i*k + p, B at j*k + p, C written at i*n + j for i<m, p<k, j<n.
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            n,
            1.0,
            a.as_ptr(),
            k as isize,
            1,
            b.as_ptr(),
            1,
            k as isize,
            beta,
            c.as_mut_ptr(),
            n as isize,
            1,
        );
    }
}

/// `C (m×n) += Aᵀ · B`, where `A` is stored `k×m` and `B` is `k×n`, both row-major.
///
/// This is a layer's weight gradient `dW += δᵀ X`, summed over the `k` rows of a batch.
pub(crate) fn gemm_at_b_acc(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    assert!(a.len() >= m * k && b.len() >= k * n && c.len() >= m * n, "gemm_at_b_acc: operand too short");
    if m == 0 || n == 0 {
        return;
    }
    // SAFETY: A is read at p*m + i, B at p*n + j, C at i*n + j for i<m, p<k, j<n, all inside
    // the slices by the assert above.
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            n,
            1.0,
            a.as_ptr(),
            1,
            m as isize,
            b.as_ptr(),
            n as isize,
            1,
            1.0,
            c.as_mut_ptr(),
            n as isize,
            1,
        );
    }
}

/// `C (m×n) = A (m×k) · B (k×n)`, all row-major; `C` need not be initialized.
///
/// This is a layer's input gradient `dX = δ W`.
pub(crate) fn gemm_a_b(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    assert!(a.len() >= m * k && b.len() >= k * n && c.len() >= m * n, "gemm_a_b: operand too short");
    if m == 0 || n == 0 {
        return;
    }
    // SAFETY: A is read at i*k + p, B at p*n + j, C written at i*n + j, all inside the slices
    // by the assert above; beta = 0 means C is only written.
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            n,
            1.0,
            a.as_ptr(),
            k as isize,
            1,
            b.as_ptr(),
            n as isize,
            1,
            0.0,
            c.as_mut_ptr(),
            n as isize,
            1,
        );
    }
}

/// Whether the AVX kernels below may run (the check is a cached atomic load).
#[cfg(target_arch = "x86_64")]
#[inline]
fn has_avx() -> bool {
    std::arch::is_x86_feature_detected!("avx")
}

/// Partial sums of [`dot`]: two AVX registers' worth, so consecutive additions do not wait on
/// each other.
const LANES: usize = 16;

/// `Σ a_i b_i` over `LANES` independent partial sums, reduced pairwise, then the tail added
/// in order. [`avx::dot`] does exactly these operations in this order.
#[inline(always)]
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let b = &b[..a.len()];
    let mut acc = [0.0f32; LANES];
    let mut ac = a.chunks_exact(LANES);
    let mut bc = b.chunks_exact(LANES);
    for (x, y) in (&mut ac).zip(&mut bc) {
        for l in 0..LANES {
            acc[l] += x[l] * y[l];
        }
    }
    let mut width = LANES / 2;
    while width > 0 {
        for l in 0..width {
            acc[l] += acc[l + width];
        }
        width /= 2;
    }
    let mut sum = acc[0];
    for (x, y) in ac.remainder().iter().zip(bc.remainder()) {
        sum += x * y;
    }
    sum
}

/// `y += g x`.
#[inline(always)]
fn axpy(g: f32, x: &[f32], y: &mut [f32]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += g * xi;
    }
}

/// `y = W x + bias` for one row: `W` is `y.len() × x.len()` row-major.
pub(crate) fn matvec(w: &[f32], x: &[f32], bias: &[f32], y: &mut [f32]) {
    let n = x.len();
    assert!(w.len() >= n * y.len() && bias.len() >= y.len(), "matvec: operand too short");
    #[cfg(target_arch = "x86_64")]
    if has_avx() {
        // SAFETY: the processor has AVX, checked just above.
        return unsafe { avx::matvec(w, x, bias, y) };
    }
    for ((yo, row), bo) in y.iter_mut().zip(w.chunks_exact(n)).zip(bias) {
        *yo = bo + dot(row, x);
    }
}

/// `dW += dz xᵀ` and `db += dz` for one row: `dW` is `dz.len() × x.len()` row-major.
pub(crate) fn outer_acc(dz: &[f32], x: &[f32], dw: &mut [f32], db: &mut [f32]) {
    let n = x.len();
    #[cfg(target_arch = "x86_64")]
    if has_avx() {
        // SAFETY: the processor has AVX, checked just above.
        return unsafe { avx::outer_acc(dz, x, dw, db) };
    }
    for ((row, &g), b) in dw.chunks_exact_mut(n).zip(dz).zip(db.iter_mut()) {
        *b += g;
        axpy(g, x, row);
    }
}

/// `dx = Wᵀ dz` for one row: `W` is `dz.len() × dx.len()` row-major.
pub(crate) fn vecmat(dz: &[f32], w: &[f32], dx: &mut [f32]) {
    let n = dx.len();
    #[cfg(target_arch = "x86_64")]
    if has_avx() {
        // SAFETY: the processor has AVX, checked just above.
        return unsafe { avx::vecmat(dz, w, dx) };
    }
    dx.fill(0.0);
    for (row, &g) in w.chunks_exact(n).zip(dz) {
        axpy(g, row, dx);
    }
}

/// `db += Σ_rows dz`, where `dz` is `rows × db.len()` row-major.
pub(crate) fn col_sum_acc(dz: &[f32], db: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if has_avx() {
        // SAFETY: the processor has AVX, checked just above.
        return unsafe { avx::col_sum_acc(dz, db) };
    }
    for row in dz.chunks_exact(db.len()) {
        axpy(1.0, row, db);
    }
}

/// The same loops with explicit 256-bit vectors. Without a `target-cpu` flag the compiler
/// vectorizes the portable loops to 128 bits only, even inside `#[target_feature]`
/// functions; writing the vectors out doubles the width. No fused multiply-add, so every
/// result is bit-identical to the portable loop's.
#[cfg(target_arch = "x86_64")]
mod avx {
    use std::arch::x86_64::*;

    use super::LANES;

    #[target_feature(enable = "avx")]
    #[inline]
    pub(super) unsafe fn dot(a: &[f32], b: &[f32]) -> f32 {
        let n = a.len();
        let b = &b[..n];
        let (pa, pb) = (a.as_ptr(), b.as_ptr());
        let mut lo = _mm256_setzero_ps();
        let mut hi = _mm256_setzero_ps();
        let full = n / LANES * LANES;
        let mut i = 0;
        while i < full {
            // SAFETY (all loads): i + 16 <= full <= n = a.len() = b.len().
            lo = _mm256_add_ps(lo, _mm256_mul_ps(_mm256_loadu_ps(pa.add(i)), _mm256_loadu_ps(pb.add(i))));
            hi = _mm256_add_ps(
                hi,
                _mm256_mul_ps(_mm256_loadu_ps(pa.add(i + 8)), _mm256_loadu_ps(pb.add(i + 8))),
            );
            i += LANES;
        }
        // Lanes l and l + 8, then l + 4, l + 2, l + 1: the portable reduction's order.
        let s8 = _mm256_add_ps(lo, hi);
        let s4 = _mm_add_ps(_mm256_castps256_ps128(s8), _mm256_extractf128_ps::<1>(s8));
        let s2 = _mm_add_ps(s4, _mm_movehl_ps(s4, s4));
        let s1 = _mm_add_ss(s2, _mm_shuffle_ps::<0b01>(s2, s2));
        let mut sum = _mm_cvtss_f32(s1);
        for (x, y) in a[full..].iter().zip(&b[full..]) {
            sum += x * y;
        }
        sum
    }

    #[target_feature(enable = "avx")]
    #[inline]
    unsafe fn axpy(g: f32, x: &[f32], y: &mut [f32]) {
        let n = x.len().min(y.len());
        let (px, py) = (x.as_ptr(), y.as_mut_ptr());
        let gv = _mm256_set1_ps(g);
        let full = n / 8 * 8;
        let mut i = 0;
        while i < full {
            // SAFETY: i + 8 <= full <= n, inside both slices.
            let v = _mm256_add_ps(_mm256_loadu_ps(py.add(i)), _mm256_mul_ps(gv, _mm256_loadu_ps(px.add(i))));
            _mm256_storeu_ps(py.add(i), v);
            i += 8;
        }
        for (yi, xi) in y[full..n].iter_mut().zip(&x[full..n]) {
            *yi += g * xi;
        }
    }

    #[target_feature(enable = "avx")]
    pub(super) unsafe fn matvec(w: &[f32], x: &[f32], bias: &[f32], y: &mut [f32]) {
        let n = x.len();
        for ((yo, row), bo) in y.iter_mut().zip(w.chunks_exact(n)).zip(bias) {
            *yo = bo + dot(row, x);
        }
    }

    #[target_feature(enable = "avx")]
    pub(super) unsafe fn outer_acc(dz: &[f32], x: &[f32], dw: &mut [f32], db: &mut [f32]) {
        for ((row, &g), b) in dw.chunks_exact_mut(x.len()).zip(dz).zip(db.iter_mut()) {
            *b += g;
            axpy(g, x, row);
        }
    }

    #[target_feature(enable = "avx")]
    pub(super) unsafe fn vecmat(dz: &[f32], w: &[f32], dx: &mut [f32]) {
        dx.fill(0.0);
        for (row, &g) in w.chunks_exact(dx.len()).zip(dz) {
            axpy(g, row, dx);
        }
    }

    #[target_feature(enable = "avx")]
    pub(super) unsafe fn col_sum_acc(dz: &[f32], db: &mut [f32]) {
        for row in dz.chunks_exact(db.len()) {
            axpy(1.0, row, db);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(
        m: usize,
        k: usize,
        n: usize,
        a: impl Fn(usize, usize) -> f32,
        b: impl Fn(usize, usize) -> f32,
    ) -> Vec<f32> {
        let mut c = vec![0.0; m * n];
        for i in 0..m {
            for j in 0..n {
                c[i * n + j] = (0..k).map(|p| a(i, p) * b(p, j)).sum();
            }
        }
        c
    }

    fn close(x: &[f32], y: &[f32]) {
        for (a, b) in x.iter().zip(y) {
            assert!((a - b).abs() < 1e-4, "{a} vs {b}");
        }
    }

    #[test]
    fn products_match_naive_loops() {
        let (m, k, n) = (5, 7, 3);
        let a: Vec<f32> = (0..m * k).map(|i| (i as f32 * 0.37).sin()).collect();
        let bt: Vec<f32> = (0..n * k).map(|i| (i as f32 * 0.11).cos()).collect();
        let mut c = vec![0.0; m * n];
        gemm_a_bt(m, k, n, &a, &bt, 0.0, &mut c);
        close(&c, &naive(m, k, n, |i, p| a[i * k + p], |p, j| bt[j * k + p]));

        // Aᵀ B with A stored k×m.
        let at: Vec<f32> = (0..k * m).map(|i| (i as f32 * 0.23).sin()).collect();
        let b: Vec<f32> = (0..k * n).map(|i| (i as f32 * 0.53).cos()).collect();
        let mut c = vec![1.0; m * n];
        gemm_at_b_acc(m, k, n, &at, &b, &mut c);
        let want: Vec<f32> =
            naive(m, k, n, |i, p| at[p * m + i], |p, j| b[p * n + j]).iter().map(|v| v + 1.0).collect();
        close(&c, &want);

        let mut c = vec![f32::NAN; m * n];
        gemm_a_b(m, k, n, &a, &b, &mut c);
        close(&c, &naive(m, k, n, |i, p| a[i * k + p], |p, j| b[p * n + j]));
    }

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn avx_and_portable_dot_agree_bit_for_bit() {
        if !has_avx() {
            return;
        }
        for n in [0, 1, 7, 16, 37, 64, 300] {
            let a: Vec<f32> = (0..n).map(|i| (i as f32 * 0.37).sin()).collect();
            let b: Vec<f32> = (0..n).map(|i| (i as f32 * 0.91).cos()).collect();
            // SAFETY: AVX is present, checked above.
            let wide = unsafe { avx::dot(&a, &b) };
            assert_eq!(wide.to_bits(), dot(&a, &b).to_bits(), "n = {n}");
        }
    }

    #[test]
    fn row_kernels_match_products() {
        let (k, n) = (37, 5);
        let w: Vec<f32> = (0..n * k).map(|i| (i as f32 * 0.13).sin()).collect();
        let x: Vec<f32> = (0..k).map(|i| (i as f32 * 0.7).cos()).collect();
        let bias = vec![0.5; n];
        let mut y = vec![0.0; n];
        matvec(&w, &x, &bias, &mut y);
        let mut want = bias.clone();
        gemm_a_bt(1, k, n, &x, &w, 1.0, &mut want);
        close(&y, &want);

        let dz: Vec<f32> = (0..n).map(|i| i as f32 - 2.0).collect();
        let mut dx = vec![f32::NAN; k];
        vecmat(&dz, &w, &mut dx);
        let mut want = vec![0.0; k];
        gemm_a_b(1, n, k, &dz, &w, &mut want);
        close(&dx, &want);

        let mut dw = vec![0.0; n * k];
        let mut db = vec![0.0; n];
        outer_acc(&dz, &x, &mut dw, &mut db);
        let mut want = vec![0.0; n * k];
        gemm_at_b_acc(n, 1, k, &dz, &x, &mut want);
        close(&dw, &want);
        close(&db, &dz);
    }
}
