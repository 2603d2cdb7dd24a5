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
