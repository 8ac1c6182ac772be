//! BT Builder: robot behavior trees planned by a vision-language model, edited as a graph or as text,
//! verified against a scene, and executed step by step.
//!
//! The core modules here know nothing of any UI: [`tree`] is the model, [`format`] reads and writes it,
//! [`exec`] ticks it, [`scene`] and [`actions`] describe the world and the robot's vocabulary, and
//! [`verify`] checks a tree against both before anything runs.

pub mod actions;
pub mod appcore;
pub mod btlog;
pub mod eval;
pub mod exec;
pub mod format;
#[doc(hidden)]
pub mod fuzzing;
pub mod model;
pub mod planner;
pub mod render;
pub mod robot;
pub mod scene;
pub mod sim;
pub mod tree;
pub mod ui;
pub mod verify;
pub mod vision;
pub mod voice;

#[cfg(not(target_arch = "wasm32"))]
pub mod cli;
#[cfg(not(target_arch = "wasm32"))]
pub mod groot2;
