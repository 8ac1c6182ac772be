//! The `bt-builder` command: the app, and headless subcommands.

fn main() {
    std::process::exit(bt_builder::cli::main());
}
