//! `Mpc::init_in` (in-place construction, for firmware statics) builds the same controller as
//! `Mpc::new`: the same plans and torques over several steps of the paper scenario, also when
//! the slot held garbage before.

use hmpc::mpc_run::nominal_stages;
use hmpc::scenario::Scenario;
use hmpc_core::mpc::scorpio::{self, ScorpioMpc10, ScorpioSolver10};
use hmpc_core::qcqp::Settings;
use nalgebra::SVector;
use std::mem::MaybeUninit;

#[test]
fn init_in_gives_the_same_controller_as_new() {
    let scenario = Scenario::paper();
    let stages = nominal_stages(&scenario, scenario.horizon).unwrap();
    let table = scenario.nominal_table(&stages);
    let tasks = scorpio::paper_tasks().unwrap();
    let mut by_value = Box::new(ScorpioMpc10::<f64>::new(
        scorpio::paper_settings(),
        tasks.clone(),
    ));
    // A slot full of non-zero bytes: `init_in` must not rely on zeroed memory.
    let mut slot: Box<MaybeUninit<ScorpioMpc10<f64>>> = Box::new(MaybeUninit::uninit());
    // SAFETY: writing bytes into the slot's own storage.
    unsafe { std::ptr::write_bytes(slot.as_mut_ptr().cast::<u8>(), 0xA5, size_of_val(&*slot)) };
    let in_place = ScorpioMpc10::<f64>::init_in(&mut slot, scorpio::paper_settings(), tasks);

    let mut solver_a = Box::new(ScorpioSolver10::<f64>::new(Settings::default()));
    let mut solver_b = Box::new(ScorpioSolver10::<f64>::new(Settings::default()));
    let mut planned = 0;
    for (k, stage) in stages.iter().enumerate().take(7) {
        let mut x = SVector::<f64, 16>::zeros();
        x.fixed_rows_mut::<8>(0).copy_from(&stage.q);
        x.fixed_rows_mut::<8>(8).copy_from(&stage.qd);
        let a = by_value
            .step(&scenario.model, &table, solver_a.as_mut(), k, &x)
            .unwrap();
        let b = in_place
            .step(&scenario.model, &table, solver_b.as_mut(), k, &x)
            .unwrap();
        assert_eq!(a, b, "step {k}");
        planned += usize::from(a.solve.is_some());
    }
    assert_eq!(planned, 3, "steps 0, 3 and 6 re-plan");
    assert_eq!(by_value.solution.as_slice(), in_place.solution.as_slice());
    assert_eq!(by_value.qcqp.p.as_slice(), in_place.qcqp.p.as_slice());
}
