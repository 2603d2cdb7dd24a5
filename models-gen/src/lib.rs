//! hmpc-models-gen: reads a URDF and its loop-closure side file, writes no_std Rust dynamics.
//!
//! The pipeline: [`tree::parse`] validates the URDF and merges fixed joints into their parent
//! bodies; [`side::resolve`] checks the side file (loops, actuation, task frames, named
//! configurations) against it; [`emit::module`] runs the rigid-body algorithms of [`algo`]
//! on partially evaluated [`sym::Sym`] values, which prints them as straight-line Rust with the
//! geometry folded in and the known zeros skipped.
#![deny(missing_docs)]

pub mod algo;
pub mod emit;
pub mod error;
pub mod geom;
pub mod side;
pub mod sym;
pub mod tree;

pub use error::GenError;

use std::path::Path;

/// Reads a side file and the URDF it names, and returns the generated module's text.
///
/// `display_source` is how the side file is named in the generated header (keep it relative
/// so the output does not depend on where the repository lives).
pub fn generate_file(
    side_path: &Path,
    display_source: &str,
    core_path: &str,
) -> Result<String, GenError> {
    let side_text = std::fs::read_to_string(side_path)
        .map_err(|e| GenError::new(format!("{}: cannot read: {e}", side_path.display())))?;
    let side = side::parse(&side_text, display_source)?;
    let urdf_path = side_path
        .parent()
        .unwrap_or(Path::new("."))
        .join(&side.urdf);
    let urdf_text = std::fs::read_to_string(&urdf_path)
        .map_err(|e| GenError::new(format!("{}: cannot read: {e}", urdf_path.display())))?;
    generate(
        &side_text,
        display_source,
        &urdf_text,
        &side.urdf,
        core_path,
    )
}

/// Generates a module from the side-file text and the URDF text.
pub fn generate(
    side_text: &str,
    side_source: &str,
    urdf_text: &str,
    urdf_source: &str,
    core_path: &str,
) -> Result<String, GenError> {
    let side = side::parse(side_text, side_source)?;
    let tree = tree::parse(urdf_text, urdf_source)?;
    let model = side::resolve(side, tree, side_text, side_source)?;
    Ok(emit::module(
        &model,
        &emit::Options {
            core_path: core_path.to_string(),
            source: side_source.to_string(),
        },
    ))
}
