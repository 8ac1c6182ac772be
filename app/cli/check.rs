//! `bt-builder check`: parse the tree, validate the scene (its file, its layout and the arm's reach),
//! verify the tree against the scene.
//!
//! Exit status: 0 when there is no error (warnings only, or nothing), 1 with at least one error in the scene
//! or the tree, 2 when an input cannot be read.

use super::{load, EXIT_FINDINGS, EXIT_OK, EXIT_UNREADABLE};
use crate::scene::{validate, Scene, Severity};
use crate::verify::verify;
use serde_json::json;
use std::path::Path;

/// Checks `tree` against the scene in `scene_dir`: 0 without errors (warnings only are fine), 1 with
/// errors, 2 when an input cannot be read (see [`super::Command::Check`]).
pub fn run(tree: &Path, scene_dir: &Path, as_json: bool) -> i32 {
    let scene = match Scene::load_dir(scene_dir) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return EXIT_UNREADABLE;
        }
    };
    let loaded = match load::tree_file(tree) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("{e}");
            return EXIT_UNREADABLE;
        }
    };
    let env_file = crate::scene::find_scene_files(scene_dir)
        .map(|f| f.environment)
        .unwrap_or_else(|_| scene_dir.join(crate::scene::ENVIRONMENT_FILE));
    let mut scene_findings = validate(&scene.environment);
    // What a run would hit: overlapping or floating bodies, and objects the arm cannot reach from the
    // location of their asset (warnings: the scene is valid, a PickUp there fails).
    scene_findings.extend(crate::scene::layout_findings(&scene.environment));
    match crate::sim::Setup::with_cafe_bot(scene.environment.clone(), scene.actions.clone()) {
        Ok(setup) => scene_findings.extend(crate::sim::reach_findings(&setup)),
        Err(e) => scene_findings.push(crate::scene::SceneFinding {
            severity: Severity::Warning,
            path: "$".into(),
            message: format!(
                "the arm's reach was not checked: the simulator cannot set up the scene: {e}"
            ),
        }),
    }
    let tree_findings = verify(&loaded.tree, &scene.actions, &scene.environment);
    let mut errors = 0;
    let mut warnings = 0;
    for f in &scene_findings {
        match f.severity {
            Severity::Error => errors += 1,
            Severity::Warning => warnings += 1,
        }
        if as_json {
            println!(
                "{}",
                json!({"file": env_file.display().to_string(), "severity": f.severity.to_string(),
                       "path": f.path, "message": f.message})
            );
        } else {
            println!("{}: {f}", env_file.display());
        }
    }
    for f in &tree_findings {
        match f.severity {
            Severity::Error => errors += 1,
            Severity::Warning => warnings += 1,
        }
        if as_json {
            println!(
                "{}",
                json!({"file": tree.display().to_string(), "severity": f.severity.to_string(),
                       "line": f.line, "col": f.col, "message": f.message, "path": f.path})
            );
        } else {
            println!("{}:{f}", tree.display());
        }
    }
    if !as_json {
        let nodes = loaded.tree.len();
        if errors + warnings == 0 {
            println!(
                "{}: ok ({nodes} nodes, {} format), verified against scene '{}'",
                tree.display(),
                loaded.format.extension(),
                scene.name
            );
        } else {
            println!("{errors} error(s), {warnings} warning(s)");
        }
    }
    // Warnings (for example a precondition that holds unless an earlier action failed part-way) are
    // shown but do not fail the check; errors do.
    if errors == 0 {
        EXIT_OK
    } else {
        EXIT_FINDINGS
    }
}
