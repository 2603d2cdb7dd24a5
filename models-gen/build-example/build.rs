//! Generates this crate's two robots into `OUT_DIR` (see `src/lib.rs` for the `include!`).
//! Cargo reruns this when a side file or a URDF changes (the builder prints the lines).

fn main() {
    for side in ["robot/cart-pole.toml", "robot/gripper.toml"] {
        if let Err(e) = hmpc_models_gen::Builder::new(side).generate() {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
