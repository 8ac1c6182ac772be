//! Action definitions (being written).
