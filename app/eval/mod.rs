//! `bt-builder eval`: a model evaluated on instruction suites in the simulator (the paper's Table III,
//! repeatable at scale).
//!
//! - [`suite`]: suite files (TOML): cases of scene, instruction, trials, criteria, variations, perception.
//! - [`variation`]: per-trial draws from the seed, applied as edits of the scene's `simulation` block
//!   (positions, liquid, instance count, stains) and as render parameters of the VLM's image (light,
//!   camera jitter).
//! - [`record`], [`stats`], [`report`]: trial records, k/N with Wilson intervals, confusion matrices of
//!   visual checks, the HTML report and `compare`.
//! - `runner`, `store` (native): planning and running the trials in parallel, stored as they finish
//!   (resumable), sharded, merged.

pub mod record;
pub mod report;
pub mod stats;
pub mod suite;
pub mod variation;

#[cfg(not(target_arch = "wasm32"))]
pub mod runner;
#[cfg(not(target_arch = "wasm32"))]
pub mod store;

pub use record::{Answer, CheckRecord, FailureClass, RunInfo, TrialRecord};
pub use stats::{wilson, Rate};
pub use suite::{Case, Suite};
pub use variation::{draw, Variations, MIN_GAP};

#[cfg(not(target_arch = "wasm32"))]
pub use runner::{run_suite, EvalOptions, EvalOutcome, ModelSource};
