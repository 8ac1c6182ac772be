//! The one integration-test binary: every test module links once.

mod actions;
mod btcpp;
mod cli;
mod conformance;
mod crash;
mod edit;
mod exec;
mod json_format;
mod mdsl;
mod model;
mod model_faults;
mod planner;
mod render;
mod robot;
mod scenarios;
mod scene;
mod scene_edit;
mod secrets;
mod sim;
mod support;
mod ui_app;
mod ui_chat;
mod ui_graph;
mod verify;
mod voice;
mod vlm_loop;
