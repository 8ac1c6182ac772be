//! Execution of trees with Mistreevous semantics (being written).
