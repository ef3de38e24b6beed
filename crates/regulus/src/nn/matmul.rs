//! The matrix products of the engine, all row-major f32.
//!
//! Batches go to [`gemm`], a register-blocked kernel with 256-bit FMA chosen at run time
//! (plain loops on processors without AVX2 + FMA). A single row (acting, batch 1) goes to
//! the row loops further down instead, which need no transposed weight matrix; they exist
//! portably and with explicit AVX vectors, chosen at run time, and both do the same
//! operations in the same order (no fused multiply-add), so a result does not depend on
//! which one ran.

use super::Activation;

/// What a product's result starts from.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Init<'a> {
    /// `C = A·B`: C is only written.
    Zero,
    /// `C += A·B`.
    Acc,
    /// `C = A·B + 1·biasᵀ`: `bias` (length n) added to every row (a layer's forward).
    Bias(&'a [f32]),
}

/// What happens to each result as it is stored, so that no second pass over C is needed.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Epilogue<'a> {
    /// Stored as computed.
    None,
    /// `max(v, 0)`: a ReLU layer's forward.
    Relu,
    /// `v ⊙ f'(z)`, with `f'` written in terms of the activation's output `a` (laid out like
    /// C, row stride ldc): backpropagation through the activation of the layer below.
    Grad(Activation, &'a [f32]),
}

/// `C (m×n) = init + A (m×k) · B (k×n)`, then the epilogue; element (i, j) of C lives at
/// `c[i*ldc + j]`, A's element (i, p) at `a[i*rsa + p*csa]` (any layout: A is only read one
/// element at a time and broadcast), and B's element (p, j) at `b[p*ldb + j]` (rows
/// contiguous: B gives the vector lanes).
///
/// Every element of C is one chain of multiply-adds over p = 0, 1, …, k − 1 in order (for
/// n = 1, one fixed dot-product order), so its value depends neither on m nor on where the
/// element falls in the blocking: a row gets the same bits in a batch of 8 as of 100.
///
/// Unlike a general sgemm there is no packing and no buffer: the layers of RL for control are
/// small enough (a 64×64 weight matrix is 16 KiB) that both operands stay in L1/L2, and
/// `matrixmultiply`'s per-call packing and edge kernels were 29 % of a TD3 update's
/// instructions at 2×64 (see BENCHMARKS.md, "TD3 against the RLtools bar").
#[allow(clippy::too_many_arguments)]
pub(crate) fn gemm(
    m: usize,
    n: usize,
    k: usize,
    a: &[f32],
    rsa: usize,
    csa: usize,
    b: &[f32],
    ldb: usize,
    c: &mut [f32],
    ldc: usize,
    init: Init<'_>,
    epilogue: Epilogue<'_>,
) {
    super::flops::add(m * n * k);
    let threads = super::parallel::threads();
    #[cfg(target_arch = "x86_64")]
    let packs = has_fma() && n > 1 && fma::will_pack(m, k, ldb);
    #[cfg(not(target_arch = "x86_64"))]
    let packs = false;
    // A packed product shares out its panels (each thread copying only its own); any other
    // is cut into bands of rows.
    if threads > 1 && !packs && m * n * k >= super::parallel::MIN_WORK && m >= 2 * ROW_BLOCK {
        let split = super::parallel::split_rows(threads, m, ROW_BLOCK, ldc, c, |r0, r1, c| {
            let epilogue = match epilogue {
                Epilogue::Grad(f, act) => Epilogue::Grad(f, &act[r0 * ldc..]),
                other => other,
            };
            gemm_on(1, r1 - r0, n, k, &a[r0 * rsa..], rsa, csa, b, ldb, c, ldc, init, epilogue)
        });
        if split {
            return;
        }
    }
    gemm_on(if packs { threads } else { 1 }, m, n, k, a, rsa, csa, b, ldb, c, ldc, init, epilogue)
}

/// Rows of the FMA kernel's register blocks: a product split over threads is cut at
/// multiples of this.
const ROW_BLOCK: usize = 6;

/// `Y (m × n) = init + X (m × k, rows contiguous) · Wᵀ`, then the epilogue, for a layer's
/// weights `w` (n × k, row-major): a forward pass. The kernel's vector lanes run along B's
/// rows, so it needs Wᵀ: when it packs (the FMA kernel, from [`fma::PACK_MIN_ROWS`] rows) it
/// copies Wᵀ's panels straight out of W; otherwise W is first transposed into `wt` (at least
/// k × n). Either way C gets the bits of `transpose` then [`gemm`].
#[allow(clippy::too_many_arguments)]
pub(crate) fn gemm_weights(
    m: usize,
    n: usize,
    k: usize,
    x: &[f32],
    w: &[f32],
    wt: &mut [f32],
    y: &mut [f32],
    init: Init<'_>,
    epilogue: Epilogue<'_>,
) {
    if n == 1 {
        // One output: W's single row is already B's single column.
        return gemm(m, 1, k, x, k, 1, w, 1, y, 1, init, epilogue);
    }
    #[cfg(target_arch = "x86_64")]
    if has_fma() && m >= fma::PACK_MIN_ROWS && k > 0 {
        assert!(x.len() >= m * k && w.len() >= n * k && y.len() >= m * n, "gemm_weights: operand too short");
        if let Init::Bias(bias) = init {
            assert!(bias.len() >= n, "gemm_weights: bias too short");
        }
        if let Epilogue::Grad(_, act) = epilogue {
            assert!(act.len() >= m * n, "gemm_weights: activations too short");
        }
        super::flops::add(m * n * k);
        let threads = super::parallel::threads();
        // SAFETY: AVX2 and FMA are present (checked just above); the asserts keep every index
        // inside the slices: X at i·k + p, W at j·k + p, Y and the activations at i·n + j.
        return unsafe { fma::gemm_weights(threads, m, n, k, x, w, y, init, epilogue) };
    }
    transpose(w, n, k, wt);
    gemm(m, n, k, x, k, 1, &wt[..k * n], n, y, n, init, epilogue)
}

/// [`gemm`] without adding to the count of multiply-adds: for sums done as products by 1.
#[allow(clippy::too_many_arguments)]
fn gemm_uncounted(
    m: usize,
    n: usize,
    k: usize,
    a: &[f32],
    rsa: usize,
    csa: usize,
    b: &[f32],
    ldb: usize,
    c: &mut [f32],
    ldc: usize,
    init: Init<'_>,
    epilogue: Epilogue<'_>,
) {
    gemm_on(1, m, n, k, a, rsa, csa, b, ldb, c, ldc, init, epilogue)
}

/// [`gemm`] uncounted, a packed product's panels shared out over `threads`.
#[allow(clippy::too_many_arguments)]
fn gemm_on(
    threads: usize,
    m: usize,
    n: usize,
    k: usize,
    a: &[f32],
    rsa: usize,
    csa: usize,
    b: &[f32],
    ldb: usize,
    c: &mut [f32],
    ldc: usize,
    init: Init<'_>,
    epilogue: Epilogue<'_>,
) {
    if m == 0 || n == 0 {
        return;
    }
    let c_end = (m - 1) * ldc + n;
    assert!(c.len() >= c_end && ldc >= n, "gemm: C too short");
    if k > 0 {
        assert!(a.len() > (m - 1) * rsa + (k - 1) * csa, "gemm: A too short");
        assert!(b.len() >= (k - 1) * ldb + n, "gemm: B too short");
    }
    if let Init::Bias(bias) = init {
        assert!(bias.len() >= n, "gemm: bias too short");
    }
    if let Epilogue::Grad(_, act) = epilogue {
        assert!(act.len() >= c_end, "gemm: activations too short");
    }
    #[cfg(target_arch = "x86_64")]
    if has_fma() {
        // SAFETY: the processor has AVX2 and FMA (checked just above); the asserts keep every
        // index the kernel touches inside the slices: A at i*rsa + p*csa, B at p*ldb + j,
        // C and the activations at i*ldc + j, the bias at j, for i<m, p<k, j<n (masked loads
        // do not touch lanes ≥ n).
        return unsafe { fma::gemm(threads, m, n, k, a, rsa, csa, b, ldb, c, ldc, init, epilogue) };
    }
    gemm_portable(m, n, k, a, rsa, csa, b, ldb, c, ldc, init, epilogue)
}

/// [`gemm`] in plain loops, for processors without AVX2 and FMA (separate multiply and add,
/// so its last bits differ from the FMA kernel's).
#[allow(clippy::too_many_arguments)]
fn gemm_portable(
    m: usize,
    n: usize,
    k: usize,
    a: &[f32],
    rsa: usize,
    csa: usize,
    b: &[f32],
    ldb: usize,
    c: &mut [f32],
    ldc: usize,
    init: Init<'_>,
    epilogue: Epilogue<'_>,
) {
    const W: usize = 16;
    for i in 0..m {
        for j0 in (0..n).step_by(W) {
            let w = (n - j0).min(W);
            let row = &mut c[i * ldc + j0..i * ldc + j0 + w];
            let mut acc = [0.0f32; W];
            match init {
                Init::Zero => {}
                Init::Acc => acc[..w].copy_from_slice(row),
                Init::Bias(bias) => acc[..w].copy_from_slice(&bias[j0..j0 + w]),
            }
            for p in 0..k {
                let av = a[i * rsa + p * csa];
                for (s, &bv) in acc[..w].iter_mut().zip(&b[p * ldb + j0..p * ldb + j0 + w]) {
                    *s += av * bv;
                }
            }
            for (jj, (dst, &v)) in row.iter_mut().zip(&acc[..w]).enumerate() {
                *dst = apply_epilogue(epilogue, v, i * ldc + j0 + jj);
            }
        }
    }
}

/// The epilogue of one element at index `idx` of C.
#[inline(always)]
fn apply_epilogue(epilogue: Epilogue<'_>, v: f32, idx: usize) -> f32 {
    match epilogue {
        Epilogue::None => v,
        Epilogue::Relu => v.max(0.0),
        Epilogue::Grad(act, a) => act.grad_one(a[idx], v),
    }
}

/// `t (cols × rows) = sᵀ` for `s` (rows × cols), both row-major: a weight matrix `out × in`
/// into the `in × out` layout whose rows give [`gemm`]'s vector lanes in a forward pass.
pub(crate) fn transpose(s: &[f32], rows: usize, cols: usize, t: &mut [f32]) {
    assert!(s.len() >= rows * cols && t.len() >= rows * cols, "transpose: operand too short");
    #[cfg(target_arch = "x86_64")]
    if has_avx() {
        // SAFETY: AVX is present (checked just above); the assert keeps every index inside.
        return unsafe { avx::transpose(s, rows, cols, t) };
    }
    for (r, row) in s[..rows * cols].chunks_exact(cols).enumerate() {
        for (c, &v) in row.iter().enumerate() {
            t[c * rows + r] = v;
        }
    }
}

/// Whether the FMA kernel may run (two cached atomic loads).
#[cfg(target_arch = "x86_64")]
#[inline]
fn has_fma() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

/// [`gemm`] with 256-bit FMA: register blocks of 6 rows × 16 columns (12 accumulators, two
/// B vectors and a broadcast: 15 of the 16 registers), then 8 columns, then the last
/// 1–7 columns through masked loads. B's rows are loaded once per p for all 6 rows, A's
/// elements are broadcast once for both vectors.
#[cfg(target_arch = "x86_64")]
mod fma {
    use std::arch::x86_64::*;

    use super::{Activation, Epilogue, Init};

    /// Rows of a register block.
    const MR: usize = super::ROW_BLOCK;

    #[target_feature(enable = "avx2,fma")]
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn gemm(
        threads: usize,
        m: usize,
        n: usize,
        k: usize,
        a: &[f32],
        rsa: usize,
        csa: usize,
        b: &[f32],
        ldb: usize,
        c: &mut [f32],
        ldc: usize,
        init: Init<'_>,
        epilogue: Epilogue<'_>,
    ) {
        let s = Shape {
            k,
            a: a.as_ptr(),
            rsa,
            csa,
            b: b.as_ptr(),
            ldb,
            b_transposed: false,
            c: c.as_mut_ptr(),
            ldc,
            init,
            epilogue,
        };
        if n == 1 && csa == 1 && (ldb == 1 || k <= 1) {
            // One output column (a critic's or an actor's last layer): dot products along
            // contiguous rows of A, where the broadcast kernel would use 1 lane in 8.
            for i in 0..m {
                s.dot_row(i);
            }
            return;
        }
        if will_pack(m, k, ldb) {
            return s.packed_over_threads(m, n, threads);
        }
        let mut j0 = 0;
        while j0 + 16 <= n {
            s.panel::<2, false>(m, j0, 8);
            j0 += 16;
        }
        if j0 + 8 <= n {
            s.panel::<1, false>(m, j0, 8);
            j0 += 8;
        }
        if j0 < n {
            s.panel::<1, true>(m, j0, n - j0);
        }
    }

    /// From this many rows of C, a panel of B that would not stay in L1 ([`panel_spills`]) is
    /// copied into contiguous memory before its row blocks run, each of which then reads it
    /// from L1. Read in place, rows `ldb` floats apart fall into few L1 sets when `ldb · 4` is
    /// a multiple of 1 KiB (a 256-wide layer: 4 of 64 sets, 32 lines for a 64-row panel), and
    /// every block refetches the panel from L2. With fewer blocks the copy costs more than
    /// it saves.
    pub(super) const PACK_MIN_ROWS: usize = 4 * MR;

    std::thread_local! {
        /// The packed panel, grown to the largest `k × 16` seen and then reused.
        static PACKED: std::cell::RefCell<Vec<f32>> = const { std::cell::RefCell::new(Vec::new()) };
    }

    /// Whether a panel of B read in place (`k` rows `ldb` floats apart, 16 floats each) would
    /// be evicted from L1 between its row blocks, by a model of a 64-set, 64-byte-line,
    /// 8-way L1 (32 KiB; Zen 1 to 4, and Intel's cores, whose 48 KiB have more ways) of
    /// which the panel may fill half. Rows a multiple of 64 bytes apart fall into
    /// `64 / gcd(64, ldb / 16)` sets, one line each; other strides spread over every set
    /// but straddle two lines.
    fn panel_spills(k: usize, ldb: usize) -> bool {
        const SETS: usize = 64;
        const WAYS: usize = 8;
        let rows_that_fit = if ldb.is_multiple_of(16) {
            let (mut a, mut b) = (SETS, (ldb / 16) % SETS);
            while b != 0 {
                (a, b) = (b, a % b);
            }
            SETS / a * WAYS / 2
        } else {
            SETS * WAYS / 2 / 2
        };
        k > rows_that_fit
    }

    /// [`super::gemm_weights`] with the panels of Wᵀ gathered from W.
    ///
    /// # Safety
    /// AVX2 and FMA must be present, and the slices long enough for the indices of
    /// [`super::gemm_weights`].
    #[target_feature(enable = "avx2,fma")]
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn gemm_weights(
        threads: usize,
        m: usize,
        n: usize,
        k: usize,
        x: &[f32],
        w: &[f32],
        y: &mut [f32],
        init: Init<'_>,
        epilogue: Epilogue<'_>,
    ) {
        let s = Shape {
            k,
            a: x.as_ptr(),
            rsa: k,
            csa: 1,
            b: w.as_ptr(),
            ldb: k,
            b_transposed: true,
            c: y.as_mut_ptr(),
            ldc: n,
            init,
            epilogue,
        };
        s.packed_over_threads(m, n, threads);
    }

    /// A product's operands shared with the threads that compute groups of its columns.
    struct Shared<'e>(Shape<'e>);

    // SAFETY: the pointers are only read, except C's, of which each thread writes its own
    // columns; the caller waits for every thread before C is touched again.
    unsafe impl Send for Shared<'_> {}
    unsafe impl Sync for Shared<'_> {}

    impl Shared<'_> {
        /// [`Shape::packed_columns`] on this thread's copy buffer.
        ///
        /// # Safety
        /// As for the product's [`Shape`].
        #[target_feature(enable = "avx2,fma")]
        unsafe fn columns(&self, m: usize, start: usize, end: usize) {
            PACKED.with_borrow_mut(|buf| self.0.packed_columns(m, start, end, buf))
        }
    }

    /// Whether [`gemm`] copies B's panels ([`PACK_MIN_ROWS`], [`panel_spills`]).
    pub(super) fn will_pack(m: usize, k: usize, ldb: usize) -> bool {
        m >= PACK_MIN_ROWS && panel_spills(k, ldb)
    }

    /// The operands of one product, as raw pointers (bounds were checked by the caller).
    #[derive(Clone, Copy)]
    struct Shape<'e> {
        k: usize,
        a: *const f32,
        rsa: usize,
        csa: usize,
        b: *const f32,
        ldb: usize,
        /// B given as its transpose: element (p, j) at `b[j·ldb + p]`. Only packing reads it.
        b_transposed: bool,
        c: *mut f32,
        ldc: usize,
        init: Init<'e>,
        epilogue: Epilogue<'e>,
    }

    /// Lanes `0..valid` set, as a mask for `maskload`.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn lane_mask(valid: usize) -> __m256i {
        let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        _mm256_cmpgt_epi32(_mm256_set1_epi32(valid as i32), lanes)
    }

    impl Shape<'_> {
        /// [`Self::packed`], its 16-column panels shared out over the calling thread and the
        /// team of `threads`, each with its own copy buffer, writing its panels' columns of C.
        #[target_feature(enable = "avx2,fma")]
        unsafe fn packed_over_threads(&self, m: usize, n: usize, threads: usize) {
            let panels = n.div_ceil(16);
            let team = if threads > 1 && panels > 1 && m * n * self.k >= crate::nn::parallel::MIN_WORK {
                crate::nn::parallel::team(threads)
            } else {
                None
            };
            // Each thread takes the next panel as it finishes one, so a thread whose core is
            // slower (another tenant, or colder caches for operands the caller just wrote)
            // takes fewer. Which thread computes a panel does not change its bits.
            let next = std::sync::atomic::AtomicUsize::new(0);
            let shared = Shared(*self);
            let split = team.is_some_and(|team| {
                team.run(&|_| loop {
                    let panel = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    if panel >= panels {
                        break;
                    }
                    let start = panel * 16;
                    // SAFETY: as for the caller's product; each panel's columns are one thread's.
                    unsafe { shared.columns(m, start, (start + 16).min(n)) };
                })
            });
            if !split {
                PACKED.with_borrow_mut(|buf| self.packed(m, n, buf));
            }
        }

        /// Every panel of B copied, one at a time, into `buf` (`k` rows of 16, or of 8 for the
        /// last 1–15 columns, zero-filled past the valid ones), then its row blocks run on
        /// the copy. The products are the same multiply-adds in the same order, so C gets the
        /// same bits as from B in place.
        #[target_feature(enable = "avx2,fma")]
        unsafe fn packed(&self, m: usize, n: usize, buf: &mut Vec<f32>) {
            self.packed_columns(m, 0, n, buf)
        }

        /// [`Self::packed`] for columns `start..n` of C only (`start` a multiple of 16, so
        /// the panels are those of the whole product).
        #[target_feature(enable = "avx2,fma")]
        unsafe fn packed_columns(&self, m: usize, start: usize, n: usize, buf: &mut Vec<f32>) {
            let k = self.k;
            if buf.len() < 16 * k {
                buf.resize(16 * k, 0.0);
            }
            let pb = buf.as_mut_ptr();
            let mut j0 = start;
            while j0 < n {
                let width = if n - j0 >= 16 {
                    16
                } else if n - j0 >= 8 {
                    8
                } else {
                    n - j0
                };
                let lanes = if width == 16 { 16 } else { 8 };
                if self.b_transposed {
                    self.gather_transposed(j0, width, lanes, pb);
                } else {
                    let mask = lane_mask(width.min(8));
                    for p in 0..k {
                        let (src, dst) = (self.b.add(p * self.ldb + j0), pb.add(p * lanes));
                        if width >= 8 {
                            _mm256_storeu_ps(dst, _mm256_loadu_ps(src));
                            if width == 16 {
                                _mm256_storeu_ps(dst.add(8), _mm256_loadu_ps(src.add(8)));
                            }
                        } else {
                            // Lanes past `width` load as 0 and are not read from memory.
                            _mm256_storeu_ps(dst, _mm256_maskload_ps(src, mask));
                        }
                    }
                }
                let on_copy = Shape { b: pb, ldb: lanes, b_transposed: false, ..*self };
                match (lanes, width) {
                    (16, _) => on_copy.panel_at::<2, false>(m, 0, j0, 8),
                    (_, 8) => on_copy.panel_at::<1, false>(m, 0, j0, 8),
                    (_, valid) => on_copy.panel_at::<1, true>(m, 0, j0, valid),
                }
                j0 += width;
            }
        }

        /// Columns `j0..j0 + width` of B, stored transposed (rows of `b` are B's columns),
        /// into `k` rows of `lanes` at `dst`: 8×8 tiles where whole, element by element at the
        /// edges, zeros past `width`.
        #[target_feature(enable = "avx2,fma")]
        unsafe fn gather_transposed(&self, j0: usize, width: usize, lanes: usize, dst: *mut f32) {
            let (k, ldb) = (self.k, self.ldb);
            let (k8, w8) = (k / 8 * 8, width / 8 * 8);
            for p0 in (0..k8).step_by(8) {
                for jb in (0..w8).step_by(8) {
                    super::avx::tile8(self.b.add((j0 + jb) * ldb + p0), ldb, dst.add(p0 * lanes + jb), lanes);
                }
            }
            for p in 0..k {
                let from = if p < k8 { w8 } else { 0 };
                for jj in from..lanes {
                    *dst.add(p * lanes + jj) =
                        if jj < width { *self.b.add((j0 + jj) * ldb + p) } else { 0.0 };
                }
            }
        }

        /// Columns `j0..j0 + 8·(NV − 1) + valid` for every row, in blocks of [`MR`] rows.
        #[target_feature(enable = "avx2,fma")]
        #[inline]
        unsafe fn panel<const NV: usize, const MASKED: bool>(&self, m: usize, j0: usize, valid: usize) {
            self.panel_at::<NV, MASKED>(m, j0, j0, valid)
        }

        /// [`Self::panel`] with B's columns starting at `bj0` (0 in a packed copy) and C's at `j0`.
        #[target_feature(enable = "avx2,fma")]
        #[inline]
        unsafe fn panel_at<const NV: usize, const MASKED: bool>(
            &self,
            m: usize,
            bj0: usize,
            j0: usize,
            valid: usize,
        ) {
            let mask = lane_mask(valid);
            let mut i0 = 0;
            while i0 + MR <= m {
                self.block::<MR, NV, MASKED>(i0, bj0, j0, mask, valid);
                i0 += MR;
            }
            match m - i0 {
                1 => self.block::<1, NV, MASKED>(i0, bj0, j0, mask, valid),
                2 => self.block::<2, NV, MASKED>(i0, bj0, j0, mask, valid),
                3 => self.block::<3, NV, MASKED>(i0, bj0, j0, mask, valid),
                4 => self.block::<4, NV, MASKED>(i0, bj0, j0, mask, valid),
                5 => self.block::<5, NV, MASKED>(i0, bj0, j0, mask, valid),
                _ => {}
            }
        }

        /// Loads 8 floats at `p`, only the lanes in `mask` when `MASKED`.
        #[target_feature(enable = "avx2,fma")]
        #[inline]
        unsafe fn load<const MASKED: bool>(p: *const f32, mask: __m256i) -> __m256 {
            if MASKED {
                _mm256_maskload_ps(p, mask)
            } else {
                _mm256_loadu_ps(p)
            }
        }

        /// One register block: rows `i0..i0 + R`, `NV` vectors of columns from `j0` of C
        /// (from `bj0` of B).
        #[target_feature(enable = "avx2,fma")]
        #[inline]
        unsafe fn block<const R: usize, const NV: usize, const MASKED: bool>(
            &self,
            i0: usize,
            bj0: usize,
            j0: usize,
            mask: __m256i,
            valid: usize,
        ) {
            let mut acc = [[_mm256_setzero_ps(); NV]; R];
            match self.init {
                Init::Zero => {}
                Init::Acc => {
                    for (r, row) in acc.iter_mut().enumerate() {
                        for (v, x) in row.iter_mut().enumerate() {
                            *x = Self::load::<MASKED>(self.c.add((i0 + r) * self.ldc + j0 + 8 * v), mask);
                        }
                    }
                }
                Init::Bias(bias) => {
                    for v in 0..NV {
                        let bv = Self::load::<MASKED>(bias.as_ptr().add(j0 + 8 * v), mask);
                        for row in acc.iter_mut() {
                            row[v] = bv;
                        }
                    }
                }
            }
            // Advanced with wrapping_add: after the last p they point past the operands.
            let mut ap = self.a.add(i0 * self.rsa);
            let mut bp = self.b.add(bj0);
            for _ in 0..self.k {
                let mut bv = [_mm256_setzero_ps(); NV];
                for (v, x) in bv.iter_mut().enumerate() {
                    *x = Self::load::<MASKED>(bp.add(8 * v), mask);
                }
                for (r, row) in acc.iter_mut().enumerate() {
                    let av = _mm256_broadcast_ss(&*ap.add(r * self.rsa));
                    for (x, &bvv) in row.iter_mut().zip(&bv) {
                        *x = _mm256_fmadd_ps(av, bvv, *x);
                    }
                }
                ap = ap.wrapping_add(self.csa);
                bp = bp.wrapping_add(self.ldb);
            }
            for (r, row) in acc.iter().enumerate() {
                for (v, &x) in row.iter().enumerate() {
                    let at = (i0 + r) * self.ldc + j0 + 8 * v;
                    let y = match self.epilogue {
                        Epilogue::None => x,
                        Epilogue::Relu => _mm256_max_ps(x, _mm256_setzero_ps()),
                        Epilogue::Grad(act, a) => {
                            let av = Self::load::<MASKED>(a.as_ptr().add(at), mask);
                            grad(act, av, x)
                        }
                    };
                    if MASKED {
                        let mut tmp = [0.0f32; 8];
                        _mm256_storeu_ps(tmp.as_mut_ptr(), y);
                        // A masked store is microcoded on some processors; valid ≤ 7 copies.
                        std::ptr::copy_nonoverlapping(tmp.as_ptr(), self.c.add(at), valid);
                    } else {
                        _mm256_storeu_ps(self.c.add(at), y);
                    }
                }
            }
        }

        /// `C[i, 0] = init + Σ_p A[i, p] B[p, 0]` for one column, A's row and B's column
        /// contiguous: two vectors of partial sums, reduced, then the tail in order.
        #[target_feature(enable = "avx2,fma")]
        #[inline]
        unsafe fn dot_row(&self, i: usize) {
            let (a, b, k) = (self.a.add(i * self.rsa), self.b, self.k);
            let mut lo = _mm256_setzero_ps();
            let mut hi = _mm256_setzero_ps();
            let full = k / 16 * 16;
            let mut p = 0;
            while p < full {
                lo = _mm256_fmadd_ps(_mm256_loadu_ps(a.add(p)), _mm256_loadu_ps(b.add(p)), lo);
                hi = _mm256_fmadd_ps(_mm256_loadu_ps(a.add(p + 8)), _mm256_loadu_ps(b.add(p + 8)), hi);
                p += 16;
            }
            let s8 = _mm256_add_ps(lo, hi);
            let s4 = _mm_add_ps(_mm256_castps256_ps128(s8), _mm256_extractf128_ps::<1>(s8));
            let s2 = _mm_add_ps(s4, _mm_movehl_ps(s4, s4));
            let s1 = _mm_add_ss(s2, _mm_shuffle_ps::<0b01>(s2, s2));
            let mut sum = _mm_cvtss_f32(s1);
            while p < k {
                sum = (*a.add(p)).mul_add(*b.add(p), sum);
                p += 1;
            }
            let at = i * self.ldc;
            let v = match self.init {
                Init::Zero => sum,
                Init::Acc => *self.c.add(at) + sum,
                Init::Bias(bias) => bias[0] + sum,
            };
            *self.c.add(at) = super::apply_epilogue(self.epilogue, v, at);
        }
    }

    /// `d ⊙ f'(z)` from the activation's output `a`, in the scalar code's operations.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn grad(act: Activation, a: __m256, d: __m256) -> __m256 {
        match act {
            Activation::Relu => _mm256_and_ps(d, _mm256_cmp_ps::<_CMP_GT_OQ>(a, _mm256_setzero_ps())),
            Activation::Tanh => _mm256_mul_ps(d, _mm256_sub_ps(_mm256_set1_ps(1.0), _mm256_mul_ps(a, a))),
            Activation::Identity => d,
        }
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
    super::flops::add(n * y.len());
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
    super::flops::add(n * dz.len());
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
    super::flops::add(n * dz.len());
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

/// `db += Σ_rows dz`, where `dz` is `rows × db.len()` row-major (rows ≥ 1).
///
/// A product with a one-element A of stride 0 (a row of ones): the sums stay in registers
/// across the rows, where a loop of vector additions into `db` waited on its own stores.
/// Multiplying by 1 is exact, so each sum is the plain sum in row order.
pub(crate) fn col_sum_acc(dz: &[f32], db: &mut [f32]) {
    let n = db.len();
    let rows = dz.len() / n;
    gemm_uncounted(1, n, rows, &[1.0], 0, 0, dz, n, db, n, Init::Acc, Epilogue::None);
}

/// Lanes of one 256-bit vector of f32: products with fewer output columns than this fill a
/// vector only partly.
pub(crate) const VECTOR: usize = 8;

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
}

#[cfg(test)]
mod tests {
    use super::*;

    fn w_t(w: &[f32], rows: usize, cols: usize) -> Vec<f32> {
        let mut t = vec![0.0; rows * cols];
        transpose(w, rows, cols, &mut t);
        t
    }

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

    fn close(x: &[f32], y: &[f32], what: &str) {
        assert_eq!(x.len(), y.len(), "{what}");
        for (a, b) in x.iter().zip(y) {
            assert!((a - b).abs() < 1e-4 * (1.0 + b.abs()), "{what}: {a} vs {b}");
        }
    }

    /// Every path of the kernel: register blocks of 1–6 rows, 16, 8 and 1–7 columns, one
    /// column (the dot-product path), k = 0, strided A, every init and epilogue — against
    /// naive loops, on the FMA kernel and the portable one.
    #[test]
    fn gemm_matches_naive_loops_on_every_shape() {
        let shapes = [
            (1, 1, 1),
            (5, 7, 3),
            (6, 16, 4),
            (13, 40, 9),
            (100, 64, 64),
            (7, 1, 33),
            (3, 5, 0),
            (64, 4, 100),
        ];
        for &(m, n, k) in &shapes {
            // A stored transposed (rsa = 1, csa = m + 1) half the time: the weight gradient.
            for strided in [false, true] {
                let (rsa, csa) = if strided { (1, m + 1) } else { (k + 2, 1) };
                let a_len = (m.max(1) - 1) * rsa + k.max(1) * csa + 1;
                let a: Vec<f32> = (0..a_len).map(|i| (i as f32 * 0.37).sin()).collect();
                // One column with contiguous B takes the dot-product path.
                let ldb = if n == 1 { 1 } else { n + 3 };
                let b: Vec<f32> = (0..k.max(1) * ldb).map(|i| (i as f32 * 0.11).cos()).collect();
                let ldc = n + 1;
                let c0: Vec<f32> = (0..m * ldc).map(|i| (i as f32 * 0.05).sin()).collect();
                let bias: Vec<f32> = (0..n).map(|j| j as f32 * 0.1 - 0.3).collect();
                let act: Vec<f32> = (0..m * ldc).map(|i| (i as f32 * 0.71).sin()).collect();
                let prod = naive(m, k, n, |i, p| a[i * rsa + p * csa], |p, j| b[p * ldb + j]);
                let inits = [Init::Zero, Init::Acc, Init::Bias(&bias)];
                let epilogues = [
                    Epilogue::None,
                    Epilogue::Relu,
                    Epilogue::Grad(Activation::Relu, &act),
                    Epilogue::Grad(Activation::Tanh, &act),
                ];
                for init in inits {
                    for epilogue in epilogues {
                        let mut want = c0.clone();
                        for i in 0..m {
                            for j in 0..n {
                                let start = match init {
                                    Init::Zero => 0.0,
                                    Init::Acc => c0[i * ldc + j],
                                    Init::Bias(bias) => bias[j],
                                };
                                want[i * ldc + j] =
                                    apply_epilogue(epilogue, start + prod[i * n + j], i * ldc + j);
                            }
                        }
                        let mut fast = c0.clone();
                        gemm(m, n, k, &a, rsa, csa, &b, ldb, &mut fast, ldc, init, epilogue);
                        let mut slow = c0.clone();
                        gemm_portable(m, n, k, &a, rsa, csa, &b, ldb, &mut slow, ldc, init, epilogue);
                        let what = format!("m {m} n {n} k {k} strided {strided} {init:?} {epilogue:?}");
                        close(&fast, &want, &what);
                        close(&slow, &want, &what);
                        // Padding columns between rows are never written.
                        for i in 0..m {
                            assert_eq!(fast[i * ldc + n].to_bits(), c0[i * ldc + n].to_bits(), "{what}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn a_row_gets_the_same_bits_in_any_batch() {
        let (k, n) = (64, 37);
        let x: Vec<f32> = (0..100 * k).map(|i| (i as f32 * 0.37).sin()).collect();
        let w: Vec<f32> = (0..k * n).map(|i| (i as f32 * 0.13).cos()).collect();
        let mut big = vec![0.0; 100 * n];
        gemm(100, n, k, &x, k, 1, &w, n, &mut big, n, Init::Zero, Epilogue::None);
        for m in [1, 8, 13] {
            let mut small = vec![0.0; m * n];
            gemm(m, n, k, &x[(100 - m) * k..], k, 1, &w, n, &mut small, n, Init::Zero, Epilogue::None);
            let tail: Vec<u32> = big[(100 - m) * n..].iter().map(|v| v.to_bits()).collect();
            assert_eq!(small.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), tail, "m = {m}");
        }
    }

    /// A row's bits do not depend on whether its product packed B (a batch of 100 and a
    /// 256-wide B, whose rows fall into few L1 sets) or read it in place (fewer rows).
    #[test]
    fn packing_b_changes_no_bits() {
        for (k, n) in [(64, 256), (256, 64), (300, 40)] {
            let x: Vec<f32> = (0..100 * k).map(|i| (i as f32 * 0.37).sin()).collect();
            let b: Vec<f32> = (0..k * n).map(|i| (i as f32 * 0.13).cos()).collect();
            let bias: Vec<f32> = (0..n).map(|j| j as f32 * 0.01).collect();
            let mut big = vec![0.0; 100 * n];
            gemm(100, n, k, &x, k, 1, &b, n, &mut big, n, Init::Bias(&bias), Epilogue::Relu);
            for m in [1, 8, 13] {
                let mut small = vec![0.0; m * n];
                let rows = &x[(100 - m) * k..];
                gemm(m, n, k, rows, k, 1, &b, n, &mut small, n, Init::Bias(&bias), Epilogue::Relu);
                let tail: Vec<u32> = big[(100 - m) * n..].iter().map(|v| v.to_bits()).collect();
                assert_eq!(small.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), tail, "k {k} n {n} m {m}");
            }
        }
    }

    /// The forward product from W itself (Wᵀ's panels gathered during packing, or W
    /// transposed first) gives the bits of transposing W and multiplying, on every shape of
    /// the gather: whole 8×8 tiles, edges in k and in n, one column, and batches on both
    /// sides of the packing threshold.
    #[test]
    fn products_with_weights_match_the_transposed_product_bit_for_bit() {
        for &(m, n, k) in &[
            (1, 5, 3),
            (23, 16, 8),
            (24, 16, 8),
            (30, 37, 67),
            (100, 64, 64),
            (64, 256, 4),
            (50, 1, 9),
            (40, 3, 20),
            (25, 24, 1),
        ] {
            let x: Vec<f32> = (0..m * k).map(|i| (i as f32 * 0.37).sin()).collect();
            let w: Vec<f32> = (0..n * k).map(|i| (i as f32 * 0.29).cos()).collect();
            let bias: Vec<f32> = (0..n).map(|j| j as f32 * 0.1 - 0.2).collect();
            let act: Vec<f32> = (0..m * n).map(|i| (i as f32 * 0.71).sin()).collect();
            let wt_ref = w_t(&w, n, k);
            for init in [Init::Zero, Init::Bias(&bias)] {
                for epilogue in [Epilogue::None, Epilogue::Relu, Epilogue::Grad(Activation::Tanh, &act)] {
                    let mut want = vec![0.5; m * n];
                    gemm(m, n, k, &x, k, 1, &wt_ref, n, &mut want, n, init, epilogue);
                    let mut got = vec![0.5; m * n];
                    let mut scratch = vec![f32::NAN; k * n];
                    gemm_weights(m, n, k, &x, &w, &mut scratch, &mut got, init, epilogue);
                    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&got), bits(&want), "m {m} n {n} k {k} {init:?} {epilogue:?}");
                }
            }
        }
    }

    /// A product split over threads by rows gives the unsplit product's bits, for every
    /// layout the engine uses (rows of A, A read transposed, an activation derivative in the
    /// store, the forward from W), with pieces that end inside a register block.
    #[test]
    fn products_split_over_threads_give_the_same_bits() {
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let (m, n, k) = (101, 130, 96);
        assert!(m * n * k >= crate::nn::parallel::MIN_WORK);
        let a: Vec<f32> = (0..(m + 1) * (k + 1)).map(|i| (i as f32 * 0.37).sin()).collect();
        let b: Vec<f32> = (0..k * n).map(|i| (i as f32 * 0.11).cos()).collect();
        let act: Vec<f32> = (0..m * n).map(|i| (i as f32 * 0.71).sin()).collect();
        let bias: Vec<f32> = (0..n).map(|j| j as f32 * 0.1).collect();
        let run = |threads: usize, strided: bool, grad: bool| {
            let (rsa, csa) = if strided { (1, m + 1) } else { (k + 1, 1) };
            let epilogue = if grad { Epilogue::Grad(Activation::Relu, &act) } else { Epilogue::Relu };
            let mut c = vec![0.25; m * n];
            crate::nn::parallel::with_threads(threads, || {
                gemm(m, n, k, &a, rsa, csa, &b, n, &mut c, n, Init::Acc, epilogue)
            });
            c
        };
        for strided in [false, true] {
            for grad in [false, true] {
                let one = run(1, strided, grad);
                for threads in [2, 3] {
                    assert_eq!(
                        bits(&run(threads, strided, grad)),
                        bits(&one),
                        "{threads} threads, strided {strided}"
                    );
                }
            }
        }
        let w: Vec<f32> = (0..n * k).map(|i| (i as f32 * 0.29).cos()).collect();
        let forward = |threads: usize| {
            let (mut y, mut wt) = (vec![0.0; m * n], vec![0.0; n * k]);
            crate::nn::parallel::with_threads(threads, || {
                gemm_weights(m, n, k, &a[..m * k], &w, &mut wt, &mut y, Init::Bias(&bias), Epilogue::Relu)
            });
            y
        };
        assert_eq!(bits(&forward(2)), bits(&forward(1)), "forward from W");
    }

    #[test]
    fn transpose_swaps_rows_and_columns() {
        for (rows, cols) in [(1, 1), (3, 64), (64, 64), (9, 17), (64, 4), (16, 24), (300, 400)] {
            let s: Vec<f32> = (0..rows * cols).map(|i| i as f32).collect();
            let mut t = vec![0.0; rows * cols];
            transpose(&s, rows, cols, &mut t);
            for r in 0..rows {
                for c in 0..cols {
                    assert_eq!(t[c * rows + r], s[r * cols + c]);
                }
            }
        }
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
        let mut want = vec![0.0; n];
        gemm(1, n, k, &x, k, 1, &w_t(&w, n, k), n, &mut want, n, Init::Bias(&bias), Epilogue::None);
        close(&y, &want, "matvec");

        let dz: Vec<f32> = (0..n).map(|i| i as f32 - 2.0).collect();
        let mut dx = vec![f32::NAN; k];
        vecmat(&dz, &w, &mut dx);
        let mut want = vec![0.0; k];
        gemm(1, k, n, &dz, n, 1, &w, k, &mut want, k, Init::Zero, Epilogue::None);
        close(&dx, &want, "vecmat");

        let mut dw = vec![0.0; n * k];
        let mut db = vec![0.0; n];
        outer_acc(&dz, &x, &mut dw, &mut db);
        let mut want = vec![0.0; n * k];
        gemm(n, k, 1, &dz, 1, n, &x, k, &mut want, k, Init::Acc, Epilogue::None);
        close(&dw, &want, "outer_acc");
        close(&db, &dz, "outer_acc bias");
    }
}
