//! `bt-builder convert`: between MDSL, Mistreevous JSON and BehaviorTree.CPP XML.

use super::{load, EXIT_FINDINGS, EXIT_OK, EXIT_UNREADABLE};
use crate::actions::ActionSet;
use crate::format::{btcpp, json, mdsl, Format};
use crate::scene::write_atomic;
use std::path::Path;

/// Converts `input` to the format named `to`, writing to `output` or standard output.
pub fn run(input: &Path, to: &str, output: Option<&Path>, actions: Option<&Path>) -> i32 {
    let loaded = match load::tree_file(input) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("{e}");
            return EXIT_UNREADABLE;
        }
    };
    let Some(target) = Format::from_name(to) else {
        eprintln!("unknown format '{to}': expected mdsl, json or btcpp");
        return EXIT_UNREADABLE;
    };
    let defs = match actions {
        Some(p) => match std::fs::read_to_string(p) {
            Ok(t) => match ActionSet::from_json5(&t) {
                Ok(a) => Some(a),
                Err(e) => {
                    eprintln!("{}:{e}", p.display());
                    return EXIT_UNREADABLE;
                }
            },
            Err(e) => {
                eprintln!("{}: cannot read: {e}", p.display());
                return EXIT_UNREADABLE;
            }
        },
        None => None,
    };
    let text = match target {
        Format::Mdsl => {
            if let Some((_, why)) = mdsl::unprintable(&loaded.tree) {
                eprintln!("{}: cannot convert to MDSL: {why}", input.display());
                return EXIT_FINDINGS;
            }
            mdsl::print(&loaded.tree)
        }
        Format::Json => json::export_string(&loaded.tree),
        Format::BtCpp => {
            let ports = |leaf: &str| -> Option<Vec<String>> {
                let d = defs.as_ref()?.get(leaf)?;
                Some(d.args.iter().map(|a| a.name.clone()).collect())
            };
            let opts = btcpp::ExportOptions {
                port_names: defs.as_ref().map(|_| &ports as &dyn btcpp::PortNames),
                ..Default::default()
            };
            match btcpp::export_with(&loaded.tree, &opts) {
                Ok(x) => x,
                Err(e) => {
                    eprintln!("{}: {e}", input.display());
                    return EXIT_FINDINGS;
                }
            }
        }
    };
    match output {
        Some(out) => {
            if let Err(e) = write_atomic(out, text.as_bytes()) {
                eprintln!("{}: cannot write: {e}", out.display());
                return EXIT_UNREADABLE;
            }
        }
        None => print!("{text}"),
    }
    EXIT_OK
}
