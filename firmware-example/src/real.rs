//! The scalar every workload runs in: `f32` (Cortex-M4F single-precision FPU) unless the `f64`
//! feature picks double precision for Cortex-M7 parts with a double-precision FPU.

/// The workloads' floating-point type.
#[cfg(not(feature = "f64"))]
pub type Real = f32;

/// The workloads' floating-point type.
#[cfg(feature = "f64")]
pub type Real = f64;

/// Name of [`Real`], for the report.
#[cfg(not(feature = "f64"))]
pub const REAL_NAME: &str = "f32";

/// Name of [`Real`], for the report.
#[cfg(feature = "f64")]
pub const REAL_NAME: &str = "f64";

/// Rounds every entry of a table of `f64` to [`Real`] (as `Real::from_f64` does), at compile
/// time: tables shipped as data keep only the precision the firmware computes in.
pub const fn to_real<const W: usize, const S: usize>(rows: &[[f64; W]; S]) -> [[Real; W]; S] {
    let mut out = [[0.0; W]; S];
    let mut i = 0;
    while i < S {
        let mut j = 0;
        while j < W {
            out[i][j] = rows[i][j] as Real;
            j += 1;
        }
        i += 1;
    }
    out
}
