//! `bt-builder render`: a PNG of the simulated scene, optionally after running a tree for some ticks.

use super::{load, run::load_setup, EXIT_OK, EXIT_UNREADABLE};
use crate::render::{write_png, OffscreenRenderer};
use crate::scene::Scene;
use crate::sim::{head_camera, overview_camera, scene_of, SimRun};
use crate::tree::Tree;
use std::path::{Path, PathBuf};

/// The options of `bt-builder render`.
pub struct RenderArgs {
    /// The scene folder.
    pub scene: PathBuf,
    /// A tree to run first.
    pub tree: Option<PathBuf>,
    /// Ticks to run the tree before rendering.
    pub ticks: u64,
    /// `head` or `overview`.
    pub camera: String,
    /// `WxH`.
    pub size: String,
    /// The PNG to write.
    pub out: PathBuf,
    /// A robot folder instead of the built-in cafe_bot.
    pub robot: Option<PathBuf>,
}

fn parse_size(s: &str) -> Option<(u32, u32)> {
    let (w, h) = s.split_once(['x', 'X'])?;
    let (w, h) = (w.trim().parse().ok()?, h.trim().parse().ok()?);
    (w > 0 && h > 0 && w <= 8192 && h <= 8192).then_some((w, h))
}

/// Renders the scene; see [`super::Command::Render`].
pub fn run(a: &RenderArgs) -> i32 {
    let Some((w, h)) = parse_size(&a.size) else {
        eprintln!(
            "--size must be WIDTHxHEIGHT, each 1..8192 (e.g. 640x480), not '{}'",
            a.size
        );
        return EXIT_UNREADABLE;
    };
    if a.camera != "head" && a.camera != "overview" {
        eprintln!("--camera must be head or overview, not '{}'", a.camera);
        return EXIT_UNREADABLE;
    }
    let scene = match Scene::load_dir(&a.scene) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return EXIT_UNREADABLE;
        }
    };
    let tree = match &a.tree {
        Some(p) => match load::tree_file(p) {
            Ok(l) => l.tree,
            Err(e) => {
                eprintln!("{e}");
                return EXIT_UNREADABLE;
            }
        },
        None => idle_tree(),
    };
    let setup = match load_setup(&scene, a.robot.as_deref()) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return EXIT_UNREADABLE;
        }
    };
    let mut run = match SimRun::with_truth(&setup, &tree, 1) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("cannot build the scene: {e}");
            return EXIT_UNREADABLE;
        }
    };
    if a.tree.is_some() {
        for _ in 0..a.ticks {
            if run.tick().is_resolved() {
                break;
            }
        }
    }
    let focus = run.focus();
    let world_scene = scene_of(run.world(), focus.as_deref());
    let camera = if a.camera == "head" {
        head_camera(run.world())
    } else {
        overview_camera(run.world())
    };
    match render_png(&world_scene, &camera, w, h, &a.out) {
        Ok(info) => {
            println!(
                "wrote {} ({w}x{h}, {} camera, tick {}, {info})",
                a.out.display(),
                a.camera,
                run.executor().tick()
            );
            EXIT_OK
        }
        Err(e) => {
            eprintln!("{e}");
            EXIT_UNREADABLE
        }
    }
}

fn render_png(
    scene: &crate::render::RenderScene,
    camera: &crate::render::Camera,
    w: u32,
    h: u32,
    out: &Path,
) -> Result<String, String> {
    let mut r = OffscreenRenderer::new().map_err(|e| e.to_string())?;
    let info = format!(
        "{} via {:?}",
        r.adapter_info().name,
        r.adapter_info().backend
    );
    let rgba = r.render(scene, camera, w, h).map_err(|e| e.to_string())?;
    write_png(out, w, h, &rgba).map_err(|e| format!("{}: {e}", out.display()))?;
    Ok(info)
}

/// A tree that does nothing, for rendering a scene as it starts.
fn idle_tree() -> Tree {
    crate::format::mdsl::parse("root { wait }").expect("a valid tree")
}
