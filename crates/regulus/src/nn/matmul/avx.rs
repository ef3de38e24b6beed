//! The same loops with explicit 256-bit vectors. Without a `target-cpu` flag the compiler
//! vectorizes the portable loops to 128 bits only, even inside `#[target_feature]`
//! functions; writing the vectors out doubles the width. No fused multiply-add, so every
//! result is bit-identical to the portable loop's.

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
        hi = _mm256_add_ps(hi, _mm256_mul_ps(_mm256_loadu_ps(pa.add(i + 8)), _mm256_loadu_ps(pb.add(i + 8))));
        i += LANES;
    }
    finish(lo, hi, &a[full..], &b[full..])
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

/// `y = W x + bias`, four rows at a time: each row is [`dot`]'s operations in its order, but
/// the four rows' additions do not wait on each other (one row alone waits on its own
/// partial sums, 3–4 cycles per 16 columns), and each 16 columns of x are loaded once.
#[target_feature(enable = "avx")]
pub(super) unsafe fn matvec(w: &[f32], x: &[f32], bias: &[f32], y: &mut [f32]) {
    const ROWS: usize = 4;
    let n = x.len();
    let rows = y.len().min(bias.len()).min(w.len().checked_div(n).unwrap_or(usize::MAX));
    let full = n / LANES * LANES;
    let (pw, px) = (w.as_ptr(), x.as_ptr());
    let mut r0 = 0;
    while r0 + ROWS <= rows {
        let mut lo = [_mm256_setzero_ps(); ROWS];
        let mut hi = [_mm256_setzero_ps(); ROWS];
        let mut i = 0;
        while i < full {
            // SAFETY (all loads): i + 16 <= full <= n, and row r0 + r < rows is inside w.
            let (xl, xh) = (_mm256_loadu_ps(px.add(i)), _mm256_loadu_ps(px.add(i + 8)));
            for r in 0..ROWS {
                let row = pw.add((r0 + r) * n + i);
                lo[r] = _mm256_add_ps(lo[r], _mm256_mul_ps(_mm256_loadu_ps(row), xl));
                hi[r] = _mm256_add_ps(hi[r], _mm256_mul_ps(_mm256_loadu_ps(row.add(8)), xh));
            }
            i += LANES;
        }
        for r in 0..ROWS {
            let row = &w[(r0 + r) * n..(r0 + r + 1) * n];
            y[r0 + r] = bias[r0 + r] + finish(lo[r], hi[r], &row[full..], &x[full..]);
        }
        r0 += ROWS;
    }
    for r in r0..rows {
        y[r] = bias[r] + dot(&w[r * n..(r + 1) * n], x);
    }
}

/// The end of [`dot`]: its two vectors of partial sums reduced in the portable order, then
/// the tail added in order.
#[target_feature(enable = "avx")]
#[inline]
unsafe fn finish(lo: __m256, hi: __m256, a_tail: &[f32], b_tail: &[f32]) -> f32 {
    // Lanes l and l + 8, then (in `finish8`) l + 4, l + 2, l + 1: the portable reduction's order.
    finish8(_mm256_add_ps(lo, hi), a_tail, b_tail)
}

/// [`finish`] from the sums of lanes l and l + 8.
#[target_feature(enable = "avx")]
#[inline]
pub(super) unsafe fn finish8(s8: __m256, a_tail: &[f32], b_tail: &[f32]) -> f32 {
    let s4 = _mm_add_ps(_mm256_castps256_ps128(s8), _mm256_extractf128_ps::<1>(s8));
    let s2 = _mm_add_ps(s4, _mm_movehl_ps(s4, s4));
    let s1 = _mm_add_ss(s2, _mm_shuffle_ps::<0b01>(s2, s2));
    let mut sum = _mm_cvtss_f32(s1);
    for (x, y) in a_tail.iter().zip(b_tail) {
        sum += x * y;
    }
    sum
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

/// The 8×8 tile at `s` (rows `ss` floats apart) transposed into `t` (rows `ts` apart),
/// in register shuffles (unpack, shuffle, lane permute).
///
/// # Safety
/// The processor must have AVX; rows 0..8 of both tiles, 8 floats each, must be valid.
#[target_feature(enable = "avx")]
#[inline]
pub(super) unsafe fn tile8(sp: *const f32, ss: usize, tp: *mut f32, ts: usize) {
    macro_rules! ld {
        ($i:expr) => {
            _mm256_loadu_ps(sp.add($i * ss))
        };
    }
    let (a0, a1, a2, a3) = (ld!(0), ld!(1), ld!(2), ld!(3));
    let (a4, a5, a6, a7) = (ld!(4), ld!(5), ld!(6), ld!(7));
    let (u0, u1) = (_mm256_unpacklo_ps(a0, a1), _mm256_unpackhi_ps(a0, a1));
    let (u2, u3) = (_mm256_unpacklo_ps(a2, a3), _mm256_unpackhi_ps(a2, a3));
    let (u4, u5) = (_mm256_unpacklo_ps(a4, a5), _mm256_unpackhi_ps(a4, a5));
    let (u6, u7) = (_mm256_unpacklo_ps(a6, a7), _mm256_unpackhi_ps(a6, a7));
    let v0 = _mm256_shuffle_ps::<0x44>(u0, u2);
    let v1 = _mm256_shuffle_ps::<0xEE>(u0, u2);
    let v2 = _mm256_shuffle_ps::<0x44>(u1, u3);
    let v3 = _mm256_shuffle_ps::<0xEE>(u1, u3);
    let v4 = _mm256_shuffle_ps::<0x44>(u4, u6);
    let v5 = _mm256_shuffle_ps::<0xEE>(u4, u6);
    let v6 = _mm256_shuffle_ps::<0x44>(u5, u7);
    let v7 = _mm256_shuffle_ps::<0xEE>(u5, u7);
    macro_rules! st {
        ($i:expr, $v:expr) => {
            _mm256_storeu_ps(tp.add($i * ts), $v)
        };
    }
    st!(0, _mm256_permute2f128_ps::<0x20>(v0, v4));
    st!(1, _mm256_permute2f128_ps::<0x20>(v1, v5));
    st!(2, _mm256_permute2f128_ps::<0x20>(v2, v6));
    st!(3, _mm256_permute2f128_ps::<0x20>(v3, v7));
    st!(4, _mm256_permute2f128_ps::<0x31>(v0, v4));
    st!(5, _mm256_permute2f128_ps::<0x31>(v1, v5));
    st!(6, _mm256_permute2f128_ps::<0x31>(v2, v6));
    st!(7, _mm256_permute2f128_ps::<0x31>(v3, v7));
}

/// [`super::transpose`] in 8×8 tiles ([`tile8`]), the edges element by element. A scalar loop spent 15 % of a TD3 update's
/// instructions here at 2×64.
#[target_feature(enable = "avx")]
pub(super) unsafe fn transpose(s: &[f32], rows: usize, cols: usize, t: &mut [f32]) {
    let (sp, tp) = (s.as_ptr(), t.as_mut_ptr());
    let (r8, c8) = (rows / 8 * 8, cols / 8 * 8);
    for r0 in (0..r8).step_by(8) {
        for c0 in (0..c8).step_by(8) {
            // SAFETY: r0 + 7 < rows and c0 + 7 < cols.
            tile8(sp.add(r0 * cols + c0), cols, tp.add(c0 * rows + r0), rows);
        }
    }
    // The right edge (columns c8..) of the tiled rows, then the bottom rows.
    for r in 0..r8 {
        for c in c8..cols {
            *tp.add(c * rows + r) = *sp.add(r * cols + c);
        }
    }
    for r in r8..rows {
        for c in 0..cols {
            *tp.add(c * rows + r) = *sp.add(r * cols + c);
        }
    }
}
