//! tanh of a slice of f32, branch-free so that the compiler vectorizes it: the C library's
//! `tanhf`, called once per element, took 70 % of an A2C run on CartPole-v1 (tanh networks
//! are SB3's default for on-policy agents). Cephes' single-precision tanhf and expf
//! (S. L. Moshier), written as selects instead of branches: within 2 ulp of the exact value
//! over all of f32 (a test sweeps it against f64's tanh), odd, ±0 and NaN kept, ±1 beyond
//! |x| = 10.
//!
//! The same operations run on every processor (no fused multiply-add is introduced: the
//! AVX2 entry point only widens the vectors), so results do not depend on the machine.

/// `|x|` above which tanh(x) rounds to ±1 in f32.
const SATURATION: f32 = 10.0;
/// Below this |x|, the odd polynomial (no cancellation in 1 − 2/(e^{2x} + 1)).
const SMALL: f32 = 0.625;

/// e^x for x in [0, 2·SATURATION], Cephes' expf: x = n ln 2 + r, a degree-6 polynomial in r,
/// times 2ⁿ built from its exponent bits.
#[inline(always)]
#[allow(clippy::excessive_precision)] // Cephes' coefficients as published; f32 rounds them.
fn exp_positive(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const C1: f32 = 0.693_359_4;
    const C2: f32 = -2.121_944_4e-4;
    let n = (x * LOG2E + 0.5).floor();
    let r = x - n * C1 - n * C2;
    let z = r * r;
    let p = (((((1.987_569_1e-4 * r + 1.398_199_9e-3) * r + 8.333_452e-3) * r + 4.166_579_6e-2) * r
        + 1.666_666_5e-1)
        * r
        + 5.000_000_1e-1)
        * z
        + r
        + 1.0;
    p * f32::from_bits(((n as i32 + 127) as u32) << 23)
}

/// tanh of one value, by selects.
#[inline(always)]
#[allow(clippy::excessive_precision)] // Cephes' coefficients as published.
fn tanh_one(x: f32) -> f32 {
    let a = x.abs().min(SATURATION);
    // |x| ≥ SMALL: 1 − 2/(e^{2|x|} + 1), with the sign of x.
    let large = (1.0 - 2.0 / (exp_positive(a + a) + 1.0)).copysign(x);
    // |x| < SMALL: x + x³ P(x²).
    let s = x * x;
    let small = ((((-5.704_988_7e-3 * s + 2.063_908_9e-2) * s - 5.373_971_6e-2) * s + 1.333_144_2e-1) * s
        - 3.333_328_2e-1)
        * s
        * x
        + x;
    let r = if a < SMALL { small } else { large };
    // NaN stays NaN, and −0 stays −0 (the polynomial's sum would make it +0).
    if x.is_nan() || x == 0.0 {
        x
    } else {
        r
    }
}

fn apply_generic(y: &mut [f32]) {
    for v in y.iter_mut() {
        *v = tanh_one(*v);
    }
}

/// [`apply_generic`] compiled for AVX2: the same operations (none fused), on 8 lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn apply_avx2(y: &mut [f32]) {
    apply_generic(y)
}

/// [`apply_generic`] compiled for AVX-512F, on 16 lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn apply_avx512(y: &mut [f32]) {
    apply_generic(y)
}

/// `y ← tanh(y)` element by element, on the widest vectors [`super::isa`] allows.
pub(crate) fn tanh_in_place(y: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    match super::isa() {
        // SAFETY: the processor has the instruction set, the only one the function is
        // compiled for (`isa` checked).
        super::Isa::Avx512 => return unsafe { apply_avx512(y) },
        super::Isa::Avx2 => return unsafe { apply_avx2(y) },
        super::Isa::Portable => {}
    }
    apply_generic(y)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place between two finite f32 of the same sign region.
    fn ulps(a: f32, b: f32) -> u32 {
        let key = |v: f32| {
            let bits = v.to_bits() as i32;
            if bits < 0 {
                i32::MIN - bits
            } else {
                bits
            }
        };
        (key(a) as i64 - key(b) as i64).unsigned_abs() as u32
    }

    #[test]
    fn within_two_ulp_of_the_exact_tanh_over_all_of_f32() {
        // Every 97th bit pattern of the positive floats (≈ 11 million values from the
        // subnormals to f32::MAX), and their negatives.
        let mut worst = (0u32, 0.0f32);
        let mut bits = 0u32;
        let mut batch = Vec::with_capacity(4096);
        while bits < 0x7f80_0000 {
            batch.clear();
            for _ in 0..4096 {
                if bits >= 0x7f80_0000 {
                    break;
                }
                let x = f32::from_bits(bits);
                batch.push(x);
                batch.push(-x);
                bits += 97;
            }
            let mut y = batch.clone();
            tanh_in_place(&mut y);
            for (&x, &t) in batch.iter().zip(&y) {
                let exact = (x as f64).tanh() as f32;
                let e = ulps(t, exact);
                if e > worst.0 {
                    worst = (e, x);
                }
            }
        }
        assert!(worst.0 <= 2, "{} ulp at x = {:e}", worst.0, worst.1);
    }

    #[test]
    fn keeps_signed_zeros_nan_and_the_limits() {
        let mut y = [0.0, -0.0, f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 10.5, -30.0, 1e-40];
        tanh_in_place(&mut y);
        assert!(y[0] == 0.0 && y[0].is_sign_positive());
        assert!(y[1] == 0.0 && y[1].is_sign_negative());
        assert!(y[2].is_nan());
        assert_eq!(&y[3..7], &[1.0, -1.0, 1.0, -1.0]);
        assert_eq!(y[7], 1e-40);
    }

    #[test]
    fn every_processor_path_gives_the_same_bits() {
        let x: Vec<f32> = (0..10_000).map(|i| (i as f32 - 5000.0) * 2.3e-3).collect();
        let mut want = x.clone();
        apply_generic(&mut want);
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let mut got = x.clone();
        tanh_in_place(&mut got);
        assert_eq!(bits(&got), bits(&want));
        #[cfg(target_arch = "x86_64")]
        for isa in [super::super::Isa::Avx2, super::super::Isa::Avx512] {
            if isa.available() {
                let mut got = x.clone();
                // SAFETY: the processor has the instruction set, checked just above.
                unsafe {
                    match isa {
                        super::super::Isa::Avx2 => apply_avx2(&mut got),
                        _ => apply_avx512(&mut got),
                    }
                }
                assert_eq!(bits(&got), bits(&want), "{isa}");
            }
        }
    }
}
