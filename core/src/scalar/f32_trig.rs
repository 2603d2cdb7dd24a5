//! `sin`/`cos` for `f32` computed in `f32` only.
//!
//! `libm::sinf`/`cosf` reduce and evaluate in `f64`, which on a single-precision FPU
//! (Cortex-M4F) runs in software: several hundred instructions per call. Here the argument is
//! reduced by `π/2` with a three-part Cody–Waite split in `f32` and the quadrant's sine and
//! cosine come from Taylor polynomials on `|r| ≤ π/4` (truncation error below `2e-9`, far under
//! an `f32` ulp). Accuracy against `f64` `sin`/`cos` of the same `f32` argument (tested):
//! absolute error ≤ `1e-7` (measured 9.2e-8, about one `f32` ulp at 1) for `|x| ≤ 4e8`.
//! From `REDUCE_LIMIT` on the reduction runs in `f64` (rare; software on the M4F); beyond
//! `4e8` it loses accuracy (result still in `[-1, 1]`). NaN and infinities give NaN.

use core::f32::consts::FRAC_2_PI;

/// `|x|` below which the `f32` reduction is used: the quadrant `k ≤ 5216 < 2^13`, so `k·PIO2_HI`
/// and `k·PIO2_MID` (11 significant bits each) are exact in `f32`.
const REDUCE_LIMIT: f32 = 8192.0;
/// `π/2 = PIO2_HI + PIO2_MID + PIO2_LO` to about 46 bits (`PIO2_LO` rounded to `f32`).
const PIO2_HI: f32 = 1.570_312_5;
const PIO2_MID: f32 = 4.837_513e-4; // exactly 0x1.fb4p-12
const PIO2_LO: f32 = 7.549_79e-8;

/// `sin r` for `|r| ≤ π/4`: Taylor series to `r⁹`.
#[inline(always)]
fn sin_kernel(r: f32) -> f32 {
    let r2 = r * r;
    let p = -1.0 / 6.0 + r2 * (1.0 / 120.0 + r2 * (-1.0 / 5040.0 + r2 * (1.0 / 362_880.0)));
    r + r * r2 * p
}

/// `cos r` for `|r| ≤ π/4`: Taylor series to `r¹⁰`.
#[inline(always)]
fn cos_kernel(r: f32) -> f32 {
    let r2 = r * r;
    let p = 1.0 / 24.0 + r2 * (-1.0 / 720.0 + r2 * (1.0 / 40_320.0 + r2 * (-1.0 / 3_628_800.0)));
    1.0 - 0.5 * r2 + r2 * r2 * p
}

/// Quadrant `k` (nearest integer to `2x/π`) and `r = x − k·π/2`, for `|x| < REDUCE_LIMIT`.
#[inline(always)]
fn reduce_small(x: f32) -> (f32, i32) {
    let half = if x < 0.0 { -0.5 } else { 0.5 };
    // In range, so the truncating conversion cannot saturate.
    let k = (x * FRAC_2_PI + half) as i32;
    let kf = k as f32;
    (((x - kf * PIO2_HI) - kf * PIO2_MID) - kf * PIO2_LO, k)
}

/// The same for larger `|x|`, in `f64` (software on a single-precision FPU, but rare): exact
/// enough for `f32` results up to `|x| ≈ 4e8`; beyond that the rounding of `k·π/2` grows with
/// `|x|` and the result, still in `[-1, 1]`, loses accuracy.
#[inline(never)]
fn reduce_large(x: f32) -> (f32, i32) {
    // π/2 split as musl's `rem_pio2f` does: 33 leading bits, and the rest.
    const PIO2_HI_F64: f64 = 1.570_796_310_901_641_8;
    const PIO2_LO_F64: f64 = 1.589_325_477_352_819_6e-8;
    // Adding and subtracting 1.5·2^52 rounds to the nearest integer.
    const ROUND: f64 = 6_755_399_441_055_744.0;
    let xd = x as f64;
    let kf = (xd * core::f64::consts::FRAC_2_PI + ROUND) - ROUND;
    let r = (xd - kf * PIO2_HI_F64) - kf * PIO2_LO_F64;
    // Past 4e8 the rounding of `k·π/2` can leave `r` far outside `[-π/4, π/4]`: clamp it so the
    // result stays bounded (f32 arguments there are 32 rad or more apart, so their sine carries
    // no information anyway). Only `k mod 4` matters; past `i64` the conversion saturates.
    let r = r.clamp(-core::f64::consts::FRAC_PI_4, core::f64::consts::FRAC_PI_4);
    (r as f32, (kf as i64 & 3) as i32)
}

/// `(sin x, cos x)`; NaN for NaN and infinities.
#[inline(never)]
pub(crate) fn sin_cos(x: f32) -> (f32, f32) {
    if !x.is_finite() {
        return (f32::NAN, f32::NAN);
    }
    let (r, k) = if libm::fabsf(x) < REDUCE_LIMIT {
        reduce_small(x)
    } else {
        reduce_large(x)
    };
    let (s, c) = (sin_kernel(r), cos_kernel(r));
    match k & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn max_errors(xs: impl Iterator<Item = f32>) -> (f64, f64) {
        let (mut es, mut ec) = (0.0f64, 0.0f64);
        for x in xs {
            let (s, c) = sin_cos(x);
            let xd = x as f64;
            es = es.max((s as f64 - libm::sin(xd)).abs());
            ec = ec.max((c as f64 - libm::cos(xd)).abs());
        }
        (es, ec)
    }

    #[test]
    fn agrees_with_f64_within_100_rad() {
        // 2,000,001 points on [-100, 100] (step 1e-4), plus points next to multiples of π/2,
        // where the reduction cancels most.
        let grid = (-1_000_000..=1_000_000).map(|i| i as f32 * 1e-4);
        let near = (-64..=64).flat_map(|k| {
            let m = k as f32 * core::f32::consts::FRAC_PI_2;
            [
                m,
                f32::from_bits(m.to_bits() + 1),
                f32::from_bits(m.to_bits().wrapping_sub(1)),
            ]
        });
        let (es, ec) = max_errors(grid.chain(near));
        assert!(
            es <= 1e-7 && ec <= 1e-7,
            "sin error {es:e}, cos error {ec:e}"
        );
    }

    #[test]
    fn agrees_with_f64_up_to_the_reduction_limit() {
        let xs = (0..200_000).map(|i| -8191.9 + i as f32 * (2.0 * 8191.9 / 200_000.0));
        let (es, ec) = max_errors(xs);
        assert!(
            es <= 1e-7 && ec <= 1e-7,
            "sin error {es:e}, cos error {ec:e}"
        );
    }

    #[test]
    fn agrees_with_f64_for_large_arguments() {
        // Geometric sweep of 8192 ≤ |x| ≤ 4e8, both signs, and the limit's neighbours.
        let sweep = (0..100_000).flat_map(|i| {
            let x = 8192.0f64 * (4.0e8f64 / 8192.0).powf(i as f64 / 99_999.0);
            [x as f32, -(x as f32)]
        });
        let edge = [8192.0f32, f32::from_bits(8192.0f32.to_bits() - 1), -8192.0];
        let (es, ec) = max_errors(sweep.chain(edge));
        assert!(
            es <= 1e-7 && ec <= 1e-7,
            "sin error {es:e}, cos error {ec:e}"
        );
    }

    #[test]
    fn special_values() {
        for x in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let (s, c) = sin_cos(x);
            assert!(s.is_nan() && c.is_nan(), "sin_cos({x}) = ({s}, {c})");
        }
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        // Huge arguments: inaccurate but bounded, never NaN.
        for x in [3.0e38f32, -1.0e20, f32::MAX] {
            let (s, c) = sin_cos(x);
            assert!(
                s.abs() <= 1.0 && c.abs() <= 1.0,
                "sin_cos({x}) = ({s}, {c})"
            );
        }
        // Tiny arguments: sin x = x.
        assert_eq!(sin_cos(1.0e-30).0, 1.0e-30);
    }
}
