//! Scenes: the environment JSON and its simulation extension (being written).
