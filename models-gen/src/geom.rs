//! Small `f64` 3-vector and 3×3 helpers for the generation-time geometry.

/// A 3-vector.
pub type Vec3 = [f64; 3];
/// A 3×3 matrix, row-major.
pub type Mat3 = [[f64; 3]; 3];

/// The identity.
pub fn identity() -> Mat3 {
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
}

/// Rotation entries this close to 0 or ±1 are set to it: they come from `cos(π/2)` and the
/// like, and an exact zero lets the generator skip a term. Rotation entries have unit scale,
/// so this absolute threshold is relative to the matrix (a physical constant such as a mass or
/// an inertia is never snapped).
const ROTATION_SNAP: f64 = 1e-14;

fn snap_unit(x: f64) -> f64 {
    if x.abs() < ROTATION_SNAP {
        0.0
    } else if (x - 1.0).abs() < ROTATION_SNAP {
        1.0
    } else if (x + 1.0).abs() < ROTATION_SNAP {
        -1.0
    } else {
        x
    }
}

/// `m` with its near-0 and near-±1 entries made exact (within 1e-14).
pub fn snap_rotation(m: Mat3) -> Mat3 {
    m.map(|row| row.map(snap_unit))
}

/// The rotation by `angle` about the unit vector `axis` (Rodrigues), snapped.
pub fn axis_rotation(axis: &Vec3, angle: f64) -> Mat3 {
    let (s, c) = angle.sin_cos();
    let [x, y, z] = *axis;
    let t = 1.0 - c;
    snap_rotation([
        [c + x * x * t, x * y * t - z * s, x * z * t + y * s],
        [y * x * t + z * s, c + y * y * t, y * z * t - x * s],
        [z * x * t - y * s, z * y * t + x * s, c + z * z * t],
    ])
}

/// URDF roll-pitch-yaw: `Rz(yaw) Ry(pitch) Rx(roll)`, snapped.
pub fn rpy(angles: [f64; 3]) -> Mat3 {
    let [r, p, y] = angles;
    let (sr, cr) = r.sin_cos();
    let (sp, cp) = p.sin_cos();
    let (sy, cy) = y.sin_cos();
    let rx = [[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]];
    let ry = [[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]];
    let rz = [[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]];
    snap_rotation(mul(&rz, &mul(&ry, &rx)))
}

/// `a b`.
pub fn mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut out = [[0.0; 3]; 3];
    for r in 0..3 {
        for c in 0..3 {
            out[r][c] = (0..3).map(|k| a[r][k] * b[k][c]).sum();
        }
    }
    out
}

/// `aᵀ`.
pub fn transpose(a: &Mat3) -> Mat3 {
    let mut out = [[0.0; 3]; 3];
    for r in 0..3 {
        for c in 0..3 {
            out[r][c] = a[c][r];
        }
    }
    out
}

/// `a v`.
pub fn mat_vec(a: &Mat3, v: &Vec3) -> Vec3 {
    [
        a[0][0] * v[0] + a[0][1] * v[1] + a[0][2] * v[2],
        a[1][0] * v[0] + a[1][1] * v[1] + a[1][2] * v[2],
        a[2][0] * v[0] + a[2][1] * v[1] + a[2][2] * v[2],
    ]
}

/// `a + b`.
pub fn add(a: &Vec3, b: &Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// `a - b`.
pub fn sub(a: &Vec3, b: &Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `s a`.
pub fn scale(a: &Vec3, s: f64) -> Vec3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// `a · b`.
pub fn dot(a: &Vec3, b: &Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `|a|`.
pub fn norm(a: &Vec3) -> f64 {
    dot(a, a).sqrt()
}

/// Eigenvalues of a symmetric 3×3 matrix, ascending (closed form, Smith 1961).
pub fn symmetric_eigenvalues(a: &Mat3) -> [f64; 3] {
    let off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
    let mut out = if off == 0.0 {
        [a[0][0], a[1][1], a[2][2]]
    } else {
        let mean = (a[0][0] + a[1][1] + a[2][2]) / 3.0;
        let d = [a[0][0] - mean, a[1][1] - mean, a[2][2] - mean];
        let p = ((d[0] * d[0] + d[1] * d[1] + d[2] * d[2] + 2.0 * off) / 6.0).sqrt();
        // B = (A − mean I) / p has eigenvalues 2 cos(φ + 2πk/3), with det B = 2 cos 3φ.
        let b = |r: usize, c: usize| (a[r][c] - if r == c { mean } else { 0.0 }) / p;
        let det = b(0, 0) * (b(1, 1) * b(2, 2) - b(1, 2) * b(2, 1))
            - b(0, 1) * (b(1, 0) * b(2, 2) - b(1, 2) * b(2, 0))
            + b(0, 2) * (b(1, 0) * b(2, 1) - b(1, 1) * b(2, 0));
        let phi = (det / 2.0).clamp(-1.0, 1.0).acos() / 3.0;
        let third = 2.0 * std::f64::consts::PI / 3.0;
        let largest = mean + 2.0 * p * phi.cos();
        let smallest = mean + 2.0 * p * (phi + third).cos();
        [smallest, 3.0 * mean - largest - smallest, largest]
    };
    out.sort_by(f64::total_cmp);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigenvalues_of_a_rotated_diagonal_matrix() {
        let r = rpy([0.3, -0.7, 1.1]);
        let d = [[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 5.0]];
        let a = mul(&mul(&r, &d), &transpose(&r));
        let e = symmetric_eigenvalues(&a);
        for (got, want) in e.iter().zip([1.0, 2.0, 5.0]) {
            assert!((got - want).abs() < 1e-12, "{e:?}");
        }
    }

    #[test]
    fn axis_rotation_matches_rpy_about_principal_axes() {
        let z = axis_rotation(&[0.0, 0.0, 1.0], 0.4);
        assert_eq!(z, rpy([0.0, 0.0, 0.4]));
        let quarter = axis_rotation(&[1.0, 0.0, 0.0], std::f64::consts::FRAC_PI_2);
        assert_eq!(
            quarter,
            [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]
        );
    }
}
