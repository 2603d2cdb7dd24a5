//! hmpc-models-gen: reads a URDF and its loop-closure side file, writes no_std Rust dynamics.
//!
//! The pipeline: [`tree::parse`] validates the URDF and merges fixed joints into their parent
//! bodies; [`side::resolve`] checks the side file (loops, actuation, task frames, named
//! configurations) against it; [`emit::module`] runs the rigid-body algorithms of [`algo`]
//! on partially evaluated [`sym::Sym`] values, which prints them as straight-line Rust with the
//! geometry folded in and the known zeros skipped.
//!
//! Two ways in: the `hmpc-models-gen SIDE.toml OUT.rs` command (how hmpc-core's own models are
//! made, by `scripts/regen-models.sh`), and [`Builder`], for a crate's `build.rs`.
#![deny(missing_docs)]

pub mod algo;
pub mod emit;
pub mod error;
pub mod geom;
pub mod numeric;
pub mod physical;
pub mod side;
pub mod sym;
pub mod tree;
pub mod xml;

pub use error::GenError;

use std::path::{Path, PathBuf};

/// Reads a side file and the URDF it names, and returns the generated module's text.
///
/// `display_source` is how the side file is named in the generated header (keep it relative
/// so the output does not depend on where the repository lives).
pub fn generate_file(
    side_path: &Path,
    display_source: &str,
    core_path: &str,
) -> Result<String, GenError> {
    let inputs = Inputs::read(side_path, display_source)?;
    inputs.generate(core_path, false)
}

/// A side file (parsed once) and the URDF it names, read from disk.
struct Inputs {
    side: side::SideFile,
    side_text: String,
    side_source: String,
    urdf_text: String,
    urdf_path: PathBuf,
}

impl Inputs {
    /// Reads `side_path` (named `side_source` in messages and the header) and its URDF.
    fn read(side_path: &Path, side_source: &str) -> Result<Self, GenError> {
        let side_text = std::fs::read_to_string(side_path)
            .map_err(|e| GenError::new(format!("{}: cannot read: {e}", side_path.display())))?;
        let side = side::parse(&side_text, side_source)?;
        let urdf_path = side_path
            .parent()
            .unwrap_or(Path::new("."))
            .join(&side.urdf);
        let urdf_text = std::fs::read_to_string(&urdf_path)
            .map_err(|e| GenError::new(format!("{}: cannot read: {e}", urdf_path.display())))?;
        Ok(Self {
            side,
            side_text,
            side_source: side_source.to_string(),
            urdf_text,
            urdf_path,
        })
    }

    fn generate(&self, core_path: &str, for_include: bool) -> Result<String, GenError> {
        module_text(
            self.side.clone(),
            &self.side_text,
            &self.side_source,
            &self.urdf_text,
            &self.side.urdf,
            core_path,
            for_include,
        )
    }
}

/// The one pipeline behind every entry point: URDF tree, side file resolved against it, module.
fn module_text(
    side: side::SideFile,
    side_text: &str,
    side_source: &str,
    urdf_text: &str,
    urdf_source: &str,
    core_path: &str,
    for_include: bool,
) -> Result<String, GenError> {
    let tree = tree::parse(urdf_text, urdf_source, &side.locked)?;
    let model = side::resolve(side, tree, side_text, side_source)?;
    Ok(emit::module(
        &model,
        &emit::Options {
            core_path: core_path.to_string(),
            source: side_source.to_string(),
            for_include,
        },
    ))
}

/// Generates a robot model from a crate's build script, the way `prost-build` and `bindgen`
/// do: the module goes to `OUT_DIR`, and cargo is told to rerun when the side file or the URDF
/// changes.
///
/// In `build.rs` of a firmware crate that depends on hmpc-core (with hmpc-models-gen as a
/// build dependency), in its `fn main`:
///
/// ```no_run
/// if let Err(e) = hmpc_models_gen::Builder::new("robot/arm.toml").generate() {
///     eprintln!("error: {e}");
///     std::process::exit(1);
/// }
/// ```
///
/// and in the crate (the file is named after the side file's `name`, `-` read as `_`):
///
/// ```ignore
/// mod arm {
///     include!(concat!(env!("OUT_DIR"), "/arm.rs"));
/// }
/// ```
#[derive(Clone, Debug)]
pub struct Builder {
    side: PathBuf,
    core_path: String,
    out_dir: Option<PathBuf>,
}

impl Builder {
    /// A build of the side file at `side` (relative to the crate's root, where build scripts
    /// run).
    pub fn new(side: impl Into<PathBuf>) -> Self {
        Self {
            side: side.into(),
            core_path: "hmpc_core".to_string(),
            out_dir: None,
        }
    }

    /// How the generated code names `hmpc-core` (default `hmpc_core`; a crate that renames
    /// the dependency gives its name here).
    pub fn core_path(mut self, path: impl Into<String>) -> Self {
        self.core_path = path.into();
        self
    }

    /// Where to write (default: cargo's `OUT_DIR`).
    pub fn out_dir(mut self, dir: impl Into<PathBuf>) -> Self {
        self.out_dir = Some(dir.into());
        self
    }

    /// Writes `<out_dir>/<name>.rs`, prints the `cargo:rerun-if-changed` lines for the side
    /// file and its URDF, and returns the path written.
    pub fn generate(self) -> Result<PathBuf, GenError> {
        let out_dir = match self.out_dir {
            Some(dir) => dir,
            None => std::env::var_os("OUT_DIR").map(PathBuf::from).ok_or_else(|| {
                GenError::new("OUT_DIR is not set: call Builder::generate from a build script, or give Builder::out_dir")
            })?,
        };
        let inputs = Inputs::read(&self.side, &self.side.display().to_string())?;
        println!("cargo:rerun-if-changed={}", self.side.display());
        println!("cargo:rerun-if-changed={}", inputs.urdf_path.display());
        let text = inputs.generate(&self.core_path, true)?;
        let path = out_dir.join(format!("{}.rs", inputs.side.name.replace('-', "_")));
        std::fs::write(&path, text)
            .map_err(|e| GenError::new(format!("{}: cannot write: {e}", path.display())))?;
        Ok(path)
    }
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
    module_text(
        side,
        side_text,
        side_source,
        urdf_text,
        urdf_source,
        core_path,
        false,
    )
}
