//! Action definitions: the robot's vocabulary of actions and conditions, read from the paper's JSON5 files.
//!
//! [`definitions`] reads the files (see there for the format and this project's structured fields),
//! [`formula`] is the precondition/effect vocabulary, and [`json5`] the comment-keeping JSON5 reader they
//! need (the paper's descriptions live in comments). Everything parses from `&str`.

pub mod definitions;
pub mod formula;
pub mod json5;

pub use definitions::{ActionSet, ArgDef, ArgRole, DefKind, Definition};
pub use formula::{Atom, Formula, Literal, Predicate, Term};
