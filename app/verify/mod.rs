//! The static verifier (being written).
