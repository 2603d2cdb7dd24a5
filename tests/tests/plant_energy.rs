//! The unforced closed-chain plant (RK4, 1 ms, Baumgarte) conserves energy
//! `½ q̇ᵀ M q̇ + V(q)` and keeps the loop closed. Bounds were measured and asserted with margin.

use hmpc::plant::{Plant, PlantSettings};
use hmpc_core::model::RobotModel;
use hmpc_tests::planar::{four_bar, four_bar_closed, six_bar, six_bar_closed, Planar};
use nalgebra::{SMatrix, SVector};

fn energy<const NQ: usize, const NA: usize, const NC: usize>(
    model: &Planar<NQ, NA, NC>,
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
) -> f64 {
    let mut m = SMatrix::<f64, NQ, NQ>::zeros();
    model.mass_matrix(q, &mut m);
    0.5 * qd.dot(&(m * qd)) + model.potential(q)
}

/// Runs 2 s unforced; returns (max |E − E0|, E0 scale, max loop residual).
fn run<const NQ: usize, const NA: usize, const NC: usize>(
    model: Planar<NQ, NA, NC>,
    q0: SVector<f64, NQ>,
    qd0: SVector<f64, NQ>,
) -> (f64, f64, f64) {
    let e0 = energy(&model, &q0, &qd0);
    let mut plant = Plant::new(model.clone(), q0, qd0, PlantSettings::default()).unwrap();
    let mut drift: f64 = 0.0;
    let zero = SVector::<f64, NA>::zeros();
    for _ in 0..200 {
        plant.advance(&zero, 0.01).unwrap();
        drift = drift.max((energy(&model, plant.q(), plant.qd()) - e0).abs());
    }
    assert!((plant.time() - 2.0).abs() < 1e-9);
    // Scale: the energy that gravity can exchange over the motion (potential range proxy).
    let scale = model.masses.iter().sum::<f64>() * 9.81 * model.lengths.iter().sum::<f64>();
    (drift, scale, plant.max_loop_residual())
}

#[test]
fn unforced_four_bar_conserves_energy() {
    let (drift, scale, residual) = run(four_bar(), four_bar_closed(0.4), SVector::zeros());
    println!("four-bar: max |ΔE| = {drift:.3e} J (scale {scale:.1} J), max loop residual = {residual:.3e} m");
    // Measured: 2.9e-8 J and 1.4e-9 m.
    assert!(drift < 3e-7, "energy drift {drift}");
    assert!(residual < 1e-8, "loop residual {residual}");
}

#[test]
fn unforced_six_bar_conserves_energy() {
    let q0 = six_bar_closed([0.9, -0.6, -0.8, -0.9, -1.0]);
    let (drift, scale, residual) = run(six_bar(), q0, SVector::zeros());
    println!("six-bar: max |ΔE| = {drift:.3e} J (scale {scale:.1} J), max loop residual = {residual:.3e} m");
    // Measured: 2.0e-5 J (fast, chaotic motion) and 8.6e-8 m.
    assert!(drift < 2e-4, "energy drift {drift}");
    assert!(residual < 1e-6, "loop residual {residual}");
}

#[test]
fn projection_holds_the_loop_and_bad_settings_are_errors() {
    // Six-bar (its loop is not a linear subspace, so drift is real): with projection after every
    // step the residual stays at round-off, and the M-weighted velocity projection keeps the
    // energy within the same bound as Baumgarte alone.
    let model = six_bar();
    let q0 = six_bar_closed([0.9, -0.6, -0.8, -0.9, -1.0]);
    let settings = PlantSettings {
        projection: true,
        ..PlantSettings::default()
    };
    let e0 = energy(&model, &q0, &SVector::zeros());
    let mut plant = Plant::new(model.clone(), q0, SVector::zeros(), settings).unwrap();
    let mut drift: f64 = 0.0;
    for _ in 0..200 {
        plant.advance(&SVector::<f64, 3>::zeros(), 0.01).unwrap();
        drift = drift.max((energy(&model, plant.q(), plant.qd()) - e0).abs());
    }
    println!(
        "six-bar with projection: max |ΔE| = {drift:.3e} J, max loop residual = {:.3e} m",
        plant.max_loop_residual()
    );
    assert!(plant.max_loop_residual() < 1e-12);
    assert!(drift < 2e-4, "{drift}");
    let bad = PlantSettings {
        step: 0.0,
        ..PlantSettings::default()
    };
    assert!(Plant::new(model.clone(), q0, SVector::zeros(), bad).is_err());
    let mut plant = Plant::new(model, q0, SVector::zeros(), PlantSettings::default()).unwrap();
    assert!(plant
        .advance(&SVector::from([f64::NAN, 0.0, 0.0]), 0.01)
        .is_err());
    assert!(plant.advance(&SVector::zeros(), -1.0).is_err());
}
