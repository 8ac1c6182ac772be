//! The `bt-builder` command: the app, and headless subcommands.

fn main() {
    quiet_mesa_runtime_dir();
    std::process::exit(bt_builder::cli::main());
}

/// Mesa prints "XDG_RUNTIME_DIR is invalid or not set" on every device it opens when the variable is
/// missing (as under CI or ssh); give it a private directory so the renderer's output stays readable.
fn quiet_mesa_runtime_dir() {
    #[cfg(unix)]
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        use std::os::unix::fs::PermissionsExt;
        let user = std::env::var("USER").unwrap_or_else(|_| "user".into());
        let dir = std::env::temp_dir().join(format!("bt-builder-runtime-{user}"));
        if std::fs::create_dir_all(&dir).is_ok()
            && std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700)).is_ok()
        {
            std::env::set_var("XDG_RUNTIME_DIR", &dir);
        }
    }
}
