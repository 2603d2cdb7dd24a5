//! Integration tests for hmpc live in `tests/tests/`; this library only holds shared test helpers.

pub mod planar;
pub mod planar_arm;
