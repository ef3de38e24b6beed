//! Matrix exponential e^A by scaling and squaring with a Padé approximant.
//!
//! # Method
//! Higham, "The scaling and squaring method for the matrix exponential revisited",
//! SIAM J. Matrix Anal. Appl. 26(4), 2005, Algorithm 2.3 (the algorithm behind MATLAB's
//! `expm` since R2006a):
//!
//! 1. For m ∈ {3, 5, 7, 9}: if ‖A‖₁ ≤ θ_m, return the [m/m] Padé approximant r_m(A).
//! 2. Otherwise choose s = ⌈log₂(‖A‖₁ / θ₁₃)⌉, form r₁₃(A / 2^s) and square it s times.
//!
//! The θ_m are the largest norms for which the backward error of r_m is below the unit
//! roundoff 2⁻⁵³, so each branch is as accurate as f64 allows for the matrix it is given.
//! r_m(A) = (V − U)⁻¹(V + U) with U the odd and V the even part of the Padé numerator.
//!
//! SciPy's `scipy.linalg.expm` uses the later refinement of Al-Mohy & Higham (2009), which may
//! pick a smaller s for non-normal matrices; both agree to about the conditioning of e^A times
//! the unit roundoff (the fixture test checks 1e-13 relative).

use nalgebra::DMatrix;

/// θ_m for m = 3, 5, 7, 9, 13 (Higham 2005, Table 2.3), with the digits as published.
#[allow(clippy::excessive_precision)]
const THETA: [f64; 5] = [
    1.495_585_217_958_292e-2,
    2.539_398_330_063_230e-1,
    9.504_178_996_162_932e-1,
    2.097_847_961_257_068,
    5.371_920_351_148_152,
];

const B3: [f64; 4] = [120.0, 60.0, 12.0, 1.0];
const B5: [f64; 6] = [30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0];
const B7: [f64; 8] = [17_297_280.0, 8_648_640.0, 1_995_840.0, 277_200.0, 25_200.0, 1_512.0, 56.0, 1.0];
const B9: [f64; 10] = [
    17_643_225_600.0,
    8_821_612_800.0,
    2_075_673_600.0,
    302_702_400.0,
    30_270_240.0,
    2_162_160.0,
    110_880.0,
    3_960.0,
    90.0,
    1.0,
];
const B13: [f64; 14] = [
    64_764_752_532_480_000.0,
    32_382_376_266_240_000.0,
    7_771_770_303_897_600.0,
    1_187_353_796_428_800.0,
    129_060_195_264_000.0,
    10_559_470_521_600.0,
    670_442_572_800.0,
    33_522_128_640.0,
    1_323_241_920.0,
    40_840_800.0,
    960_960.0,
    16_380.0,
    182.0,
    1.0,
];

/// The matrix exponential e^A of a square matrix.
///
/// Scaling and squaring with Padé approximants of degree 3 to 13 (Higham 2005), accurate to
/// about the condition number of e^A times 1e-16. Used by the zero-order-hold discretization:
/// e^([[A, B], [0, 0]]·dt) = [[A_d, B_d], [0, I]].
///
/// A matrix with a NaN or infinite entry, or one whose exponential overflows, gives a matrix
/// whose entries are NaN or infinite; check with `iter().all(|x| x.is_finite())` where the input
/// is not known to be finite.
///
/// # Panics
/// If `a` is not square (e^A is not defined for it).
pub fn expm(a: &DMatrix<f64>) -> DMatrix<f64> {
    assert!(
        a.is_square(),
        "expm: the matrix exponential needs a square matrix, got {}×{}",
        a.nrows(),
        a.ncols()
    );
    let n = a.nrows();
    if !a.iter().all(|x| x.is_finite()) {
        return DMatrix::from_element(n, n, f64::NAN);
    }
    let norm = norm1(a);
    let ident = DMatrix::<f64>::identity(n, n);

    // Step 1: low-degree approximants need no scaling and cost fewer products.
    if norm <= THETA[3] {
        let a2 = a * a;
        let (u, v) = if norm <= THETA[0] {
            odd_even(a, &ident, &[&a2], &B3)
        } else if norm <= THETA[1] {
            let a4 = &a2 * &a2;
            odd_even(a, &ident, &[&a2, &a4], &B5)
        } else if norm <= THETA[2] {
            let a4 = &a2 * &a2;
            let a6 = &a4 * &a2;
            odd_even(a, &ident, &[&a2, &a4, &a6], &B7)
        } else {
            let a4 = &a2 * &a2;
            let a6 = &a4 * &a2;
            let a8 = &a6 * &a2;
            odd_even(a, &ident, &[&a2, &a4, &a6, &a8], &B9)
        };
        return pade_quotient(u, v);
    }

    // Step 2: scale so that ‖A/2^s‖₁ ≤ θ₁₃; s is at most ~1075 for finite f64 norms.
    let s = (norm / THETA[4]).log2().ceil().max(0.0) as i32;
    let scaled = a * 2f64.powi(-s);
    let a2 = &scaled * &scaled;
    let a4 = &a2 * &a2;
    let a6 = &a4 * &a2;
    let b = &B13;
    // Higham's evaluation of the degree-13 numerator with 6 products instead of 12.
    let inner_u = &a6 * b[13] + &a4 * b[11] + &a2 * b[9];
    let u_poly = &a6 * inner_u + &a6 * b[7] + &a4 * b[5] + &a2 * b[3] + &ident * b[1];
    let u = &scaled * u_poly;
    let inner_v = &a6 * b[12] + &a4 * b[10] + &a2 * b[8];
    let v = &a6 * inner_v + &a6 * b[6] + &a4 * b[4] + &a2 * b[2] + &ident * b[0];
    let mut r = pade_quotient(u, v);
    for _ in 0..s {
        r = &r * &r;
    }
    r
}

/// U = A·Σ b_{2k+1} A^{2k} and V = Σ b_{2k} A^{2k} for the even powers given (A², A⁴, …).
fn odd_even(
    a: &DMatrix<f64>,
    ident: &DMatrix<f64>,
    even_powers: &[&DMatrix<f64>],
    b: &[f64],
) -> (DMatrix<f64>, DMatrix<f64>) {
    let mut u = ident * b[1];
    let mut v = ident * b[0];
    for (k, p) in even_powers.iter().enumerate() {
        u += *p * b[2 * k + 3];
        v += *p * b[2 * k + 2];
    }
    (a * u, v)
}

/// r = (V − U)⁻¹(V + U); V − U is well conditioned for ‖A‖₁ ≤ θ_m (Higham 2005, §2), so a
/// failed solve only happens for non-finite intermediate values and yields NaN.
fn pade_quotient(u: DMatrix<f64>, v: DMatrix<f64>) -> DMatrix<f64> {
    let n = u.nrows();
    let p = &v + &u;
    let q = v - u;
    q.lu().solve(&p).unwrap_or_else(|| DMatrix::from_element(n, n, f64::NAN))
}

/// The 1-norm (largest absolute column sum), the norm the θ_m bounds are stated in.
fn norm1(a: &DMatrix<f64>) -> f64 {
    a.column_iter().map(|c| c.iter().map(|x| x.abs()).sum::<f64>()).fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_matches_exp_on_every_branch() {
        // The condition number of exp at x is |x|; allow a small multiple of |x|·ε.
        for x in [0.0, 1e-3, 0.2, 0.9, 2.0, 5.0, 50.0, -30.0] {
            let e = expm(&DMatrix::from_element(1, 1, x))[(0, 0)];
            let rel = (e - x.exp()).abs() / x.exp();
            assert!(rel <= 8.0 * (1.0 + x.abs()) * f64::EPSILON, "x = {x}: {e}, rel {rel:e}");
        }
    }

    #[test]
    fn rotation_generator_gives_rotation() {
        let t = 2.5_f64;
        let a = DMatrix::from_row_slice(2, 2, &[0.0, -t, t, 0.0]);
        let e = expm(&a);
        let want = DMatrix::from_row_slice(2, 2, &[t.cos(), -t.sin(), t.sin(), t.cos()]);
        assert!((e - want).norm() < 1e-14);
    }

    #[test]
    fn non_finite_input_gives_nan() {
        let a = DMatrix::from_row_slice(2, 2, &[0.0, f64::NAN, 0.0, 0.0]);
        assert!(expm(&a).iter().all(|x| x.is_nan()));
    }

    #[test]
    fn empty_matrix() {
        assert_eq!(expm(&DMatrix::zeros(0, 0)).shape(), (0, 0));
    }
}
