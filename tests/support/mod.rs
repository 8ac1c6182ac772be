//! Test helpers shared by the integration-test modules.
//!
//! - [`cli`]: the built binary run from the repository root, and what it printed.
//! - [`openai_server`]: a local OpenAI-compatible HTTP server with scripted replies, for the model client,
//!   the planner and (through its CORS headers) browser tests.
//! - [`net`]: free loopback ports for tests that start servers.

// Each test module uses only part of the helpers.
#![allow(dead_code)]

pub mod app;
pub mod big_inputs;
pub mod cli;
pub mod images;
pub mod net;
pub mod openai_server;
