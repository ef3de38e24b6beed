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

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// The instruction sets this processor can run, narrowest (portable) first.
fn available() -> Vec<Isa> {
    Isa::ALL.into_iter().filter(|isa| isa.available()).collect()
}

/// Every path of every kernel: register blocks of 1–8 rows; 32, 16, 8 and 1–31 columns;
/// one column (the dot-product path); k = 0; strided A; B read in place and packed (k
/// past the L1 model's rows); every init and epilogue — close to naive loops, and on every
/// instruction set this processor has the portable loops' bits.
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
        (9, 32, 5),
        (17, 47, 11),
        (15, 63, 2),
        (30, 50, 130),
        (26, 17, 140),
        (40, 1, 20),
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
            let row_bias: Vec<f32> = (0..m).map(|i| 0.2 - i as f32 * 0.05).collect();
            let act: Vec<f32> = (0..m * ldc).map(|i| (i as f32 * 0.71).sin()).collect();
            let prod = naive(m, k, n, |i, p| a[i * rsa + p * csa], |p, j| b[p * ldb + j]);
            let inits = [Init::Zero, Init::Acc, Init::Bias(&bias), Init::RowBias(&row_bias)];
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
                                Init::RowBias(bias) => bias[i],
                            };
                            want[i * ldc + j] =
                                apply_epilogue(epilogue, start + prod[i * n + j], i * ldc + j);
                        }
                    }
                    let mut slow = c0.clone();
                    gemm_portable(m, n, k, &a, rsa, csa, &b, ldb, &mut slow, ldc, init, epilogue);
                    let what = format!("m {m} n {n} k {k} strided {strided} {init:?} {epilogue:?}");
                    close(&slow, &want, &what);
                    for isa in available() {
                        let mut fast = c0.clone();
                        gemm_with(isa, m, n, k, &a, rsa, csa, &b, ldb, &mut fast, ldc, init, epilogue);
                        assert_eq!(bits(&fast), bits(&slow), "{isa}: {what}");
                    }
                }
            }
        }
    }
}

/// One output per column of B in the dot-product order: close to naive loops, the bits of
/// the one-column product of each column laid out as a row (the same sums), and the same
/// bits on every instruction set, for every init and epilogue, with k below, at and past
/// the 16 partial sums and n past a vector.
#[test]
fn dot_columns_give_the_bits_of_one_column_products() {
    for &(n, k) in &[(1, 1), (5, 0), (16, 16), (17, 37), (40, 300), (64, 15), (33, 64)] {
        let ldb = n + 3;
        let w: Vec<f32> = (0..k.max(1)).map(|p| (p as f32 * 0.29).cos()).collect();
        let b: Vec<f32> = (0..k.max(1) * ldb).map(|i| (i as f32 * 0.37).sin()).collect();
        let c0: Vec<f32> = (0..n).map(|i| (i as f32 * 0.05).sin()).collect();
        let bias: Vec<f32> = (0..n).map(|i| i as f32 * 0.1 - 0.3).collect();
        let act: Vec<f32> = (0..n).map(|i| (i as f32 * 0.71).sin()).collect();
        let inits = [Init::Zero, Init::Acc, Init::Bias(&bias), Init::RowBias(&bias[..1])];
        let epilogues = [Epilogue::None, Epilogue::Relu, Epilogue::Grad(Activation::Tanh, &act)];
        for init in inits {
            for epilogue in epilogues {
                let what = format!("n {n} k {k} {init:?} {epilogue:?}");
                let mut want = c0.clone();
                for i in 0..n {
                    let column: Vec<f32> = (0..k).map(|p| b[p * ldb + i]).collect();
                    let (mut one, at) = ([c0[i]], i);
                    // Column i as the one row of a one-column product (the dot-product path).
                    let init_i = match init {
                        Init::Bias(bias) => Init::Bias(&bias[i..]),
                        Init::RowBias(bias) => Init::Bias(bias),
                        other => other,
                    };
                    let epilogue_i = match epilogue {
                        Epilogue::Grad(f, a) => Epilogue::Grad(f, &a[at..]),
                        other => other,
                    };
                    gemm_portable(1, 1, k, &column, k, 1, &w, 1, &mut one, 1, init_i, epilogue_i);
                    want[i] = one[0];
                }
                let naive_sum: Vec<f32> = (0..n)
                    .map(|i| {
                        let start = match init {
                            Init::Zero => 0.0,
                            Init::Acc => c0[i],
                            Init::Bias(bias) => bias[i],
                            Init::RowBias(bias) => bias[0],
                        };
                        apply_epilogue(
                            epilogue,
                            start + (0..k).map(|p| w[p] * b[p * ldb + i]).sum::<f32>(),
                            i,
                        )
                    })
                    .collect();
                close(&want, &naive_sum, &what);
                for isa in available() {
                    let mut got = c0.clone();
                    dot_columns_with(isa, n, k, &w, &b, ldb, &mut got, init, epilogue);
                    assert_eq!(bits(&got), bits(&want), "{isa}: {what}");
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
        (24, 70, 33),
        (64, 300, 17),
    ] {
        let x: Vec<f32> = (0..m * k).map(|i| (i as f32 * 0.37).sin()).collect();
        let w: Vec<f32> = (0..n * k).map(|i| (i as f32 * 0.29).cos()).collect();
        let bias: Vec<f32> = (0..n).map(|j| j as f32 * 0.1 - 0.2).collect();
        let act: Vec<f32> = (0..m * n).map(|i| (i as f32 * 0.71).sin()).collect();
        let wt_ref = w_t(&w, n, k);
        for init in [Init::Zero, Init::Bias(&bias)] {
            for epilogue in [Epilogue::None, Epilogue::Relu, Epilogue::Grad(Activation::Tanh, &act)] {
                let mut want = vec![0.5; m * n];
                gemm_portable(m, n, k, &x, k, 1, &wt_ref, n, &mut want, n, init, epilogue);
                for isa in available() {
                    let mut got = vec![0.5; m * n];
                    let mut scratch = vec![f32::NAN; k * n];
                    gemm_weights_with(isa, m, n, k, &x, &w, &mut scratch, &mut got, init, epilogue);
                    assert_eq!(bits(&got), bits(&want), "{isa}: m {m} n {n} k {k} {init:?} {epilogue:?}");
                }
            }
        }
    }
}

/// A product split over threads by rows gives the unsplit product's bits, for every
/// layout the engine uses (rows of A, A read transposed, an activation derivative in the
/// store, the forward from W), with pieces that end inside a register block.
#[test]
fn products_split_over_threads_give_the_same_bits() {
    // k = 150 rows of B 130 floats apart spill the L1 model: the product packs.
    let (m, n, k) = (101, 130, 150);
    assert!(fma_packs(m, k, n));
    assert!(m * n * k >= crate::nn::parallel::MIN_WORK);
    let a: Vec<f32> = (0..(m + 1) * (k + 1)).map(|i| (i as f32 * 0.37).sin()).collect();
    let b: Vec<f32> = (0..k * n).map(|i| (i as f32 * 0.11).cos()).collect();
    let act: Vec<f32> = (0..m * n).map(|i| (i as f32 * 0.71).sin()).collect();
    let bias: Vec<f32> = (0..n).map(|j| j as f32 * 0.1).collect();
    let run = |isa: Isa, threads: usize, strided: bool, grad: bool| {
        let (rsa, csa) = if strided { (1, m + 1) } else { (k + 1, 1) };
        let epilogue = if grad { Epilogue::Grad(Activation::Relu, &act) } else { Epilogue::Relu };
        let mut c = vec![0.25; m * n];
        crate::nn::parallel::with_threads(threads, || {
            gemm_with(isa, m, n, k, &a, rsa, csa, &b, n, &mut c, n, Init::Acc, epilogue)
        });
        c
    };
    for strided in [false, true] {
        for grad in [false, true] {
            let one = run(Isa::Portable, 1, strided, grad);
            for isa in available() {
                for threads in [1, 2, 3] {
                    assert_eq!(
                        bits(&run(isa, threads, strided, grad)),
                        bits(&one),
                        "{isa} on {threads} threads, strided {strided}"
                    );
                }
            }
        }
    }
    let w: Vec<f32> = (0..n * k).map(|i| (i as f32 * 0.29).cos()).collect();
    let forward = |isa: Isa, threads: usize| {
        let (mut y, mut wt) = (vec![0.0; m * n], vec![0.0; n * k]);
        crate::nn::parallel::with_threads(threads, || {
            gemm_weights_with(
                isa,
                m,
                n,
                k,
                &a[..m * k],
                &w,
                &mut wt,
                &mut y,
                Init::Bias(&bias),
                Epilogue::Relu,
            )
        });
        y
    };
    let one = forward(Isa::Portable, 1);
    for isa in available() {
        assert_eq!(bits(&forward(isa, 2)), bits(&one), "{isa}: forward from W");
    }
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

/// Whether the 256-bit kernel packs B for this product.
fn fma_packs(m: usize, k: usize, ldb: usize) -> bool {
    #[cfg(target_arch = "x86_64")]
    return fma::will_pack(false, m, k, ldb);
    #[cfg(not(target_arch = "x86_64"))]
    return false;
}

/// The row loops' AVX versions (dot, matvec, vecmat, outer_acc, transpose) give the
/// portable loops' bits, on lengths with and without a tail past the vectors.
#[test]
#[cfg(target_arch = "x86_64")]
fn avx_and_portable_row_kernels_agree_bit_for_bit() {
    if !has_avx() {
        return;
    }
    for n in [0, 1, 7, 16, 37, 64, 300] {
        let a: Vec<f32> = (0..n).map(|i| (i as f32 * 0.37).sin()).collect();
        let b: Vec<f32> = (0..n).map(|i| (i as f32 * 0.91).cos()).collect();
        // SAFETY (every call below): AVX is present, checked above; the slices have the
        // kernels' lengths.
        let wide = unsafe { avx::dot(&a, &b) };
        assert_eq!(wide.to_bits(), dot(&a, &b).to_bits(), "n = {n}");
    }
    for (rows, cols) in [(1, 1), (5, 37), (8, 8), (13, 64), (64, 9), (3, 300), (17, 256), (25, 48)] {
        let w: Vec<f32> = (0..rows * cols).map(|i| (i as f32 * 0.13).sin()).collect();
        let x: Vec<f32> = (0..cols).map(|i| (i as f32 * 0.7).cos()).collect();
        let dz: Vec<f32> = (0..rows).map(|i| (i as f32 * 0.3).sin()).collect();
        let bias: Vec<f32> = (0..rows).map(|i| i as f32 * 0.01).collect();
        let what = format!("{rows} × {cols}");
        let (mut y1, mut y2) = (vec![0.0; rows], vec![0.0; rows]);
        unsafe { avx::matvec(&w, &x, &bias, &mut y1) };
        matvec_portable(&w, &x, &bias, &mut y2);
        assert_eq!(bits(&y1), bits(&y2), "matvec {what}");
        if Isa::Avx512.available() {
            let mut y3 = vec![0.0; rows];
            unsafe { avx512::matvec(&w, &x, &bias, &mut y3) };
            assert_eq!(bits(&y3), bits(&y2), "512-bit matvec {what}");
        }
        let (mut d1, mut d2) = (vec![f32::NAN; cols], vec![f32::NAN; cols]);
        unsafe { avx::vecmat(&dz, &w, &mut d1) };
        vecmat_portable(&dz, &w, &mut d2);
        assert_eq!(bits(&d1), bits(&d2), "vecmat {what}");
        let (mut g1, mut b1) = (w.clone(), bias.clone());
        let (mut g2, mut b2) = (w.clone(), bias.clone());
        unsafe { avx::outer_acc(&dz, &x, &mut g1, &mut b1) };
        outer_acc_portable(&dz, &x, &mut g2, &mut b2);
        assert_eq!((bits(&g1), bits(&b1)), (bits(&g2), bits(&b2)), "outer_acc {what}");
        let (mut t1, mut t2) = (vec![0.0; rows * cols], vec![0.0; rows * cols]);
        unsafe { avx::transpose(&w, rows, cols, &mut t1) };
        transpose_portable(&w, rows, cols, &mut t2);
        assert_eq!(bits(&t1), bits(&t2), "transpose {what}");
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
