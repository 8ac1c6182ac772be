//! The model client against a local OpenAI-compatible test server.
