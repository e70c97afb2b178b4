//! `tansig`, the hidden-layer activation of the engine network, without libm.
//!
//! The bus plant evaluates its 35-neuron network several times per internal step, and libm's
//! `tanh` (a branchy `expm1` behind a call) was about 30 % of the plant's instructions. Here
//! `tanh |x| = 1 - 2 / (e^{2|x|} + 1)` with a straight-line `exp`: Cody-Waite reduction by
//! ln 2, a degree-13 Taylor polynomial on |r| <= ln 2 / 2 (truncation below 1e-17 relative) and
//! the power of two built in the exponent bits. No branches and no calls, so the network's loop
//! is a sequence of arithmetic that the compiler can schedule and pack.
//!
//! Accuracy (measured against libm over [-25, 25]): absolute error at most one unit in the last
//! place of 1 (2.2e-16) over the whole line, relative error 4.4e-16 beyond |x| = 0.5,
//! which is what a weighted sum of activations needs; the relative error is large only for
//! |x| < 1e-3, where the absolute error is still ~1e-16. `NaN` gives `NaN`, `+-inf` gives `+-1`.

/// Beyond this |x| tanh is 1 to double precision (1 - tanh 20 = 8.5e-18).
const SATURATION: f64 = 20.0;
/// 1.5 * 2^52: adding it rounds to an integer held in the low mantissa bits.
const ROUNDING_MAGIC: f64 = 6_755_399_441_055_744.0;
const LOG2_E: f64 = std::f64::consts::LOG2_E;
/// ln 2 split so that `k * LN2_HI` is exact for the k used here (fdlibm's constants, by bits:
/// the high part has 21 trailing zero bits).
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);

/// Taylor coefficients 1/n!, n = 13 down to 2, for Horner.
const EXP_TAYLOR: [f64; 12] = [
    1.0 / 6_227_020_800.0,
    1.0 / 479_001_600.0,
    1.0 / 39_916_800.0,
    1.0 / 3_628_800.0,
    1.0 / 362_880.0,
    1.0 / 40_320.0,
    1.0 / 5_040.0,
    1.0 / 720.0,
    1.0 / 120.0,
    1.0 / 24.0,
    1.0 / 6.0,
    0.5,
];

/// e^y for 0 <= y <= 2 SATURATION (and NaN for NaN); not a general exp.
#[cfg(test)]
fn exp_small_range(y: f64) -> f64 {
    exp_small_range_lanes([y])[0]
}

/// [`exp_small_range`] lane by lane: each stage is one loop over the lanes, the shape the
/// compiler packs into vector instructions. Every lane computes exactly the scalar's operations.
#[inline(always)]
fn exp_small_range_lanes<const N: usize>(y: [f64; N]) -> [f64; N] {
    let mut z = [0.0; N];
    let mut r = [0.0; N];
    for i in 0..N {
        z[i] = y[i] * LOG2_E + ROUNDING_MAGIC;
        let k = z[i] - ROUNDING_MAGIC;
        r[i] = (y[i] - k * LN2_HI) - k * LN2_LO;
    }
    let mut p = [EXP_TAYLOR[0]; N];
    for c in &EXP_TAYLOR[1..] {
        for i in 0..N {
            p[i] = p[i] * r[i] + c;
        }
    }
    let mut out = [0.0; N];
    for i in 0..N {
        let e_r = 1.0 + r[i] + r[i] * r[i] * p[i];
        // The low mantissa bits of z hold k (0..=58 here); k + 1023 shifted into the exponent
        // field is 2^k (the high bits of z shift out).
        let two_k = f64::from_bits(z[i].to_bits().wrapping_add(1023) << 52);
        out[i] = e_r * two_k;
    }
    out
}

/// tanh(x) to a few 1e-16 absolute; see the module documentation.
#[inline(always)]
pub fn tansig(x: f64) -> f64 {
    tansig_lanes([x])[0]
}

/// [`tansig`] of N arguments at once, bit for bit the same values.
#[inline(always)]
pub fn tansig_lanes<const N: usize>(x: [f64; N]) -> [f64; N] {
    let mut y = [0.0; N];
    for i in 0..N {
        let a = x[i].abs();
        // A comparison that is false for NaN, so NaN reaches the arithmetic and comes out.
        y[i] = 2.0 * if a > SATURATION { SATURATION } else { a };
    }
    let e = exp_small_range_lanes(y);
    let mut t = [0.0; N];
    for i in 0..N {
        t[i] = (1.0 - 2.0 / (e[i] + 1.0)).copysign(x[i]);
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_libm_tanh_to_a_few_ulp_of_one_over_the_whole_line() {
        let mut worst_abs = 0.0_f64;
        let mut worst_rel_above_half = 0.0_f64;
        let n = 400_000;
        for i in 0..=n {
            let x = -25.0 + 50.0 * i as f64 / n as f64;
            let (got, want) = (tansig(x), x.tanh());
            worst_abs = worst_abs.max((got - want).abs());
            if x.abs() > 0.5 {
                worst_rel_above_half = worst_rel_above_half.max(((got - want) / want).abs());
            }
        }
        assert!(worst_abs < 3e-16, "{worst_abs:e}");
        assert!(worst_rel_above_half < 5e-16, "{worst_rel_above_half:e}");
    }

    #[test]
    fn the_exponential_is_exact_to_rounding_at_the_reduction_edges() {
        // Around every multiple of ln 2 / 2 (where k changes) and at the ends of the range.
        for k in 0..=116 {
            for d in [-1e-12, 0.0, 1e-12] {
                let y = (k as f64 * std::f64::consts::LN_2 / 2.0 + d).clamp(0.0, 40.0);
                let (got, want) = (exp_small_range(y), y.exp());
                assert!(((got - want) / want).abs() < 3e-16, "{y}: {got} vs {want}");
            }
        }
    }

    #[test]
    fn odd_signed_saturating_and_nan_propagating() {
        assert_eq!(tansig(0.0), 0.0);
        assert!(tansig(-0.0).is_sign_negative());
        for x in [1e-300, 1e-8, 0.3, 1.7, 9.0, 19.9] {
            assert_eq!(tansig(-x), -tansig(x));
        }
        assert_eq!(tansig(40.0), 1.0);
        assert_eq!(tansig(f64::INFINITY), 1.0);
        assert_eq!(tansig(f64::NEG_INFINITY), -1.0);
        assert!(tansig(f64::NAN).is_nan());
        // Tiny arguments: small absolute error where the relative one is poor.
        assert!((tansig(1e-10) - 1e-10).abs() < 2e-16);
    }

    #[test]
    fn lanes_give_the_scalar_bits() {
        let xs = [-30.0, -3.3, -0.7, -1e-9, 0.0, 0.25, 1.9, 7.5, f64::NAN];
        for w in xs.windows(4) {
            let lanes = tansig_lanes([w[0], w[1], w[2], w[3]]);
            for (l, x) in lanes.iter().zip(w) {
                assert_eq!(l.to_bits(), tansig(*x).to_bits(), "{x}");
            }
        }
    }
}
