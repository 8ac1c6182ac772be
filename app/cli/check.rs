//! `bt-builder check`: parse, validate the scene, verify the tree.

use super::{load, EXIT_UNREADABLE};
use std::path::Path;

/// Checks `tree` against the scene in `scene_dir`; see [`super::Command::Check`] for exit codes.
pub fn run(tree: &Path, scene_dir: &Path, _json: bool) -> i32 {
    let _loaded = match load::tree_file(tree) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("{e}");
            return EXIT_UNREADABLE;
        }
    };
    let _ = scene_dir;
    eprintln!("check: the verifier is not wired in yet");
    EXIT_UNREADABLE
}
