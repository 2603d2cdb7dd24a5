//! The model issue's energy test: the unforced closed-chain Scorpio plant (RK4, 1 ms,
//! Baumgarte ω = 50 rad/s) conserves `½ q̇ᵀ M q̇ + V(q)` over 2 s and keeps the loops closed.

use hmpc::plant::{Plant, PlantSettings};
use hmpc_core::model::RobotModel;
use hmpc_core::models::{Scorpio, ScorpioReduced};
use nalgebra::{SMatrix, SVector};

fn energy<R: RobotModel<NQ, NA, NC>, const NQ: usize, const NA: usize, const NC: usize>(
    model: &R,
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
) -> f64 {
    let mut m = SMatrix::<f64, NQ, NQ>::zeros();
    model.mass_matrix(q, &mut m);
    0.5 * qd.dot(&(m * qd)) + model.potential_energy(q)
}

/// 2 s unforced from `q0` at rest; returns (max |E − E0|, max potential swing, max loop residual).
fn unforced<R, const NQ: usize, const NA: usize, const NC: usize>(
    model: R,
    q0: SVector<f64, NQ>,
) -> (f64, f64, f64)
where
    R: RobotModel<NQ, NA, NC> + Clone,
{
    let e0 = energy(&model, &q0, &SVector::zeros());
    let v0 = model.potential_energy(&q0);
    let mut plant = Plant::new(
        model.clone(),
        q0,
        SVector::zeros(),
        PlantSettings::default(),
    )
    .unwrap();
    let (mut drift, mut swing): (f64, f64) = (0.0, 0.0);
    for _ in 0..200 {
        plant.advance(&SVector::<f64, NA>::zeros(), 0.01).unwrap();
        drift = drift.max((energy(&model, plant.q(), plant.qd()) - e0).abs());
        swing = swing.max((model.potential_energy(plant.q()) - v0).abs());
    }
    (drift, swing, plant.max_loop_residual())
}

#[test]
fn unforced_scorpio_reduced_conserves_energy() {
    let (drift, swing, residual) =
        unforced(ScorpioReduced, SVector::from(ScorpioReduced::PAPER_INITIAL));
    println!("scorpio-reduced: max |ΔE| = {drift:.3e} J while gravity exchanged up to {swing:.3} J; max loop residual {residual:.3e} m");
    // Measured: 4.6e-7 J of 11.7 J exchanged, residual 1.8e-11 m.
    assert!(drift < 5e-6, "energy drift {drift}");
    assert!(residual < 1e-9, "loop residual {residual}");
}

#[test]
fn unforced_scorpio_conserves_energy() {
    let (drift, swing, residual) = unforced(Scorpio, SVector::from(Scorpio::PAPER_INITIAL));
    println!("scorpio: max |ΔE| = {drift:.3e} J while gravity exchanged up to {swing:.3} J; max loop residual {residual:.3e} m");
    // Measured: 1.2e-6 J of 13.8 J exchanged, residual 7.4e-11 m.
    assert!(drift < 1e-5, "energy drift {drift}");
    assert!(residual < 1e-9, "loop residual {residual}");
}
