//! The Panda's acceleration derivatives (what its MPC linearises) against central finite
//! differences of `q̈ = M⁻¹(τ − b)` evaluated with plain f64 model calls: a robot without loop
//! closures (`NC = 0`) and with a joint of small inertia (the seventh, about the tool axis).

use crate::common::fd;
use hmpc_core::linearise::{acceleration_derivatives, AccelerationDerivatives};
use hmpc_core::model::RobotModel;
use hmpc_core::models::Panda;
use nalgebra::{SMatrix, SVector};

const NQ: usize = 7;
const NX: usize = 14;
const NU: usize = 7;

fn qdd(x: &SVector<f64, NX>, u: &SVector<f64, NU>) -> SVector<f64, NQ> {
    let q = x.fixed_rows::<NQ>(0).into_owned();
    let qd = x.fixed_rows::<NQ>(NQ).into_owned();
    let mut mass = SMatrix::<f64, NQ, NQ>::zeros();
    Panda.mass_matrix(&q, &mut mass);
    let mut b = SVector::<f64, NQ>::zeros();
    Panda.bias(&q, &qd, &mut b);
    mass.try_inverse().unwrap() * (u - b)
}

#[test]
fn panda_acceleration_derivatives_match_finite_differences() {
    let mut x = SVector::<f64, NX>::zeros();
    for j in 0..NQ {
        x[j] = Panda::READY[j] + 0.1 * (j as f64 - 3.0);
        x[NQ + j] = 0.4 * (j as f64) - 1.0;
    }
    let u = SVector::<f64, NU>::from([3.0, -20.0, 2.0, 15.0, 0.5, 1.5, -0.2]);
    let mut d = AccelerationDerivatives::<f64, NQ, NX, NU>::zeros();
    acceleration_derivatives::<_, f64, NQ, 7, 0, NX, NU>(&Panda, &x, &u, &mut d).unwrap();
    let check = |a: &dyn Fn() -> f64, what: &str| {
        let e = a();
        assert!(e <= 1e-5, "{what}: {e}");
    };
    let reference = qdd(&x, &u);
    check(
        &|| (d.qdd - reference).abs().max() / (1.0 + reference.abs().max()),
        "q̈",
    );
    let dx = fd(|x| qdd(x, &u), &x);
    check(
        &|| (d.dqdd_dx - dx).abs().max() / (1.0 + dx.abs().max()),
        "∂q̈/∂x",
    );
    let du = fd(|u| qdd(&x, u), &u);
    check(
        &|| (d.dqdd_du - du).abs().max() / (1.0 + du.abs().max()),
        "∂q̈/∂u",
    );
}
