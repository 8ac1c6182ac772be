//! The names and tests export and import share, so both directions agree on what BT.CPP and MDSL call things.

/// The ID the main (unnamed) root gets in the exported XML, unless a named root already uses it.
pub const MAIN_TREE_ID: &str = "Main";

/// BT.CPP's test for a port value that names a blackboard entry.
pub(super) fn is_blackboard_pointer(s: &str) -> bool {
    s.len() >= 3 && s.starts_with('{') && s.ends_with('}')
}

/// Whether `s` is a word MDSL reads as an identifier (a call or root name): no white space or punctuation
/// MDSL splits on, not a number, `null`, `true`, `false`, a string or a `$` reference.
pub(super) fn is_mdsl_identifier(s: &str) -> bool {
    let mut cs = s.chars();
    matches!(cs.next(), Some(c) if c.is_alphabetic() || c == '_')
        && s.chars()
            .all(|c| !c.is_whitespace() && !"[](){},\"$/*".contains(c))
        && !matches!(s, "null" | "true" | "false" | "Infinity")
}
