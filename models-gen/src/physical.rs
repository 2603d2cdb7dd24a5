//! Physical plausibility of the numbers a URDF gives: a body that cannot exist, or a number so
//! large that the generated constants would overflow, is refused before any code is written.

use crate::error::GenError;
use crate::geom::{self, Mat3};

/// Largest accepted offset (m): beyond it a number is a unit mistake, and products of such
/// numbers overflow `f64` in the folded constants.
pub const MAX_LENGTH: f64 = 1e4;
/// Largest accepted link mass (kg).
pub const MAX_MASS: f64 = 1e7;
/// Largest accepted inertia entry (kg m²).
pub const MAX_INERTIA: f64 = 1e9;
/// Tolerance on the principal moments, relative to their sum: URDF files round their
/// numbers (a thin rod's `I₁ + I₂ = I₃` holds only to the printed digits).
pub const INERTIA_TOLERANCE: f64 = 1e-6;

/// Refuses non-finite values, and offsets past [`MAX_LENGTH`]; `at` names the element.
pub fn check_offset(values: &[f64; 3], what: &str, at: &str) -> Result<(), GenError> {
    check_finite(values, what, at)?;
    if let Some(v) = values.iter().find(|v| v.abs() > MAX_LENGTH) {
        return Err(GenError::new(format!(
            "{at}: {what} {v:e} m is implausible (more than {MAX_LENGTH:e} m)"
        )));
    }
    Ok(())
}

/// Refuses non-finite numbers; `at` names the element.
pub fn check_finite(values: &[f64], what: &str, at: &str) -> Result<(), GenError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(GenError::new(format!(
            "{at}: {what} has a non-finite number {values:?}"
        )))
    }
}

/// Refuses a mass or a rotational inertia (about the centre of mass) no rigid body has: a
/// negative or implausibly large mass, an inertia that is not positive semi-definite, or
/// principal moments that break the triangle inequality `I₁ + I₂ ≥ I₃`.
pub fn check_inertial(mass: f64, inertia: &Mat3, at: &str) -> Result<(), GenError> {
    check_finite(&[mass], "inertial mass", at)?;
    check_finite(inertia.as_flattened(), "inertia", at)?;
    if mass < 0.0 {
        return Err(GenError::new(format!("{at}: negative mass {mass}")));
    }
    if mass > MAX_MASS {
        return Err(GenError::new(format!(
            "{at}: mass {mass:e} kg is implausible (more than {MAX_MASS:e} kg)"
        )));
    }
    if let Some(v) = inertia
        .as_flattened()
        .iter()
        .find(|v| v.abs() > MAX_INERTIA)
    {
        return Err(GenError::new(format!(
            "{at}: inertia entry {v:e} kg m² is implausible (more than {MAX_INERTIA:e})"
        )));
    }
    let moments = geom::symmetric_eigenvalues(inertia);
    let tolerance = INERTIA_TOLERANCE * moments.iter().map(|m| m.abs()).sum::<f64>();
    if moments[0] < -tolerance {
        return Err(GenError::new(format!(
            "{at}: inertia is not positive semi-definite (principal moments {moments:?})"
        )));
    }
    if moments[0] + moments[1] < moments[2] - tolerance {
        return Err(GenError::new(format!(
            "{at}: inertia breaks the triangle inequality I1 + I2 >= I3 (principal moments {moments:?})"
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn diag(a: f64, b: f64, c: f64) -> Mat3 {
        [[a, 0.0, 0.0], [0.0, b, 0.0], [0.0, 0.0, c]]
    }

    #[test]
    fn plausible_bodies_pass() {
        assert!(check_inertial(1.0, &diag(0.1, 0.1, 0.1), "x").is_ok());
        // A point mass, a thin rod, and a massless rotor.
        assert!(check_inertial(1.0, &diag(0.0, 0.0, 0.0), "x").is_ok());
        assert!(check_inertial(1.0, &diag(0.0, 0.5, 0.5), "x").is_ok());
        assert!(check_inertial(0.0, &diag(0.05, 0.05, 0.1), "x").is_ok());
    }

    #[test]
    fn impossible_bodies_are_refused() {
        let e = check_inertial(1.0, &diag(0.1, 0.1, -0.1), "link 'l'").unwrap_err();
        assert!(e.message.contains("positive semi-definite"), "{e}");
        let e = check_inertial(1.0, &diag(0.1, 0.1, 0.3), "link 'l'").unwrap_err();
        assert!(e.message.contains("triangle"), "{e}");
        let e = check_inertial(-1.0, &diag(0.1, 0.1, 0.1), "link 'l'").unwrap_err();
        assert!(e.message.contains("negative mass"), "{e}");
        let e = check_inertial(1e200, &diag(0.1, 0.1, 0.1), "link 'l'").unwrap_err();
        assert!(e.message.contains("implausible"), "{e}");
        let e = check_offset(&[0.0, 1e200, 0.0], "origin xyz", "joint 'j'").unwrap_err();
        assert!(e.message.contains("implausible"), "{e}");
    }
}
