//! Running the built `bt-builder` binary from the repository root, with the environment variables that
//! would change what it reads (a prompt folder, a model server, a key) removed.

use std::process::{Command, Output};

/// Runs `bt-builder ARGS` in the repository root and waits for it.
pub fn bt(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bt-builder"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env_remove("BT_BUILDER_PROMPTS")
        .env_remove("OPENAI_API_KEY")
        .env_remove("OPENAI_BASE_URL")
        .args(args)
        .output()
        .expect("runs")
}

/// What a run printed: standard output, then standard error.
pub fn out(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}
