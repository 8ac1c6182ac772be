//! The `bt-builder` command line: subcommands for checking, converting and (later) running trees.
//!
//! Exit codes are part of the interface: 0 success, 1 the input was read but has findings or cannot be
//! converted, 2 the input could not be read at all.

mod check;
mod convert;
mod eval;
mod load;
mod log;
mod monitor;
mod plan;
mod prompt;
mod provider;
mod render;
mod run;

use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// Exit code for success.
pub const EXIT_OK: i32 = 0;
/// Exit code when the input was read but has findings (or cannot be expressed in the target format).
pub const EXIT_FINDINGS: i32 = 1;
/// Exit code when an input could not be read or parsed.
pub const EXIT_UNREADABLE: i32 = 2;

/// Build robot behavior trees with a VLM, check them against a scene, and run them on a simulated robot.
#[derive(Debug, Parser)]
#[command(name = "bt-builder", version, about, long_about = None)]
pub struct Cli {
    /// What to do; without a subcommand the desktop app opens on the cafe demo.
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Open the app, render a few frames of the demo, save a screenshot of the whole window here, exit.
    #[arg(long, value_name = "FILE.png")]
    pub screenshot: Option<PathBuf>,
    /// With --screenshot: also write the screen rectangles of each panel and graph node (JSON, pixels).
    #[arg(long, value_name = "FILE.json", requires = "screenshot")]
    pub layout: Option<PathBuf>,
    /// Open this scene folder in the app instead of the built-in cafe demo.
    #[arg(long, value_name = "DIR")]
    pub scene: Option<PathBuf>,
    /// Open this tree in the app.
    #[arg(long, value_name = "FILE")]
    pub tree: Option<PathBuf>,
    /// Neither restore nor write the autosaved session.
    #[arg(long)]
    pub no_session: bool,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Parse a tree, validate the scene, and verify the tree against the scene's actions and objects.
    ///
    /// Exit status: 0 without errors (warnings only are fine), 1 with errors, 2 when an input cannot be read.
    Check {
        /// The tree file (MDSL, Mistreevous JSON or BehaviorTree.CPP XML; told apart by extension or content).
        tree: PathBuf,
        /// The scene folder holding environment.json and actions.json5.
        #[arg(long)]
        scene: PathBuf,
        /// Print findings as JSON lines instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Convert a tree between MDSL, Mistreevous JSON and BehaviorTree.CPP v4 XML.
    ///
    /// Exit status: 0 when written, 1 when the tree has no equivalent in the target format, 2 when the
    /// input cannot be read.
    Convert {
        /// The input tree; its format comes from the extension, else from the content.
        input: PathBuf,
        /// The output format.
        #[arg(long, value_parser = ["mdsl", "json", "btcpp"])]
        to: String,
        /// Where to write; standard output when absent. Written atomically.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Action definitions (JSON5) that name BT.CPP ports; otherwise ports are arg0, arg1, ...
        #[arg(long)]
        actions: Option<PathBuf>,
    },
    /// Run a tree on the simulated robot: trials judged on the scene's criteria (the paper's experiment).
    ///
    /// Prints a table per trial with totals k/N. Exit status: 0 when every trial met every criterion, 1
    /// otherwise, 2 when an input cannot be read.
    Run {
        /// The scene folder (environment.json, actions.json5, optional experiment.json).
        #[arg(long)]
        scene: PathBuf,
        /// The tree file.
        #[arg(long)]
        tree: PathBuf,
        /// Number of trials (run in parallel on all cores).
        #[arg(long, default_value_t = 1)]
        trials: usize,
        /// Seed of the first trial; trial k uses seed + k - 1.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Visual checks: `truth` (simulator ground truth: the text is read as a claim about the world),
        /// `misjudge:P` (truth that takes a stained empty cup for full with probability P),
        /// `scripted:FILE` (answers from a JSON file), `vlm` (the head-camera image and the node's text go
        /// to the model; see --provider) or `ask` (you answer each check with y/n on the terminal; the
        /// head camera's view is saved as a PNG beside the question).
        #[arg(long, default_value = "truth")]
        perception: String,
        /// With `--perception vlm`: `openai` (OPENAI_BASE_URL, OPENAI_API_KEY, BT_BUILDER_MODEL) or
        /// `replay:FILE` (a recording); the default is openai when the environment names a server.
        #[arg(long)]
        provider: Option<String>,
        /// With `--perception vlm`: the prompts folder (else BT_BUILDER_PROMPTS, ./prompts, built-in).
        #[arg(long)]
        prompts: Option<PathBuf>,
        /// With `--perception vlm`: save every model request and reply to this file (no credentials).
        #[arg(long)]
        record: Option<PathBuf>,
        /// Probability that an empty but stained cup is judged to contain liquid (the paper's failure).
        #[arg(long, default_value_t = 0.0)]
        misjudge: f64,
        /// Write every trial's trace (JSON lines) to this file.
        #[arg(long)]
        trace: Option<PathBuf>,
        /// Print the results as JSON.
        #[arg(long)]
        json: bool,
        /// Tick limit per trial (a tick is 0.1 s of simulated time).
        #[arg(long, default_value_t = 20_000)]
        max_ticks: u64,
        /// Simulated-time limit per trial, seconds.
        #[arg(long, default_value_t = 3_600.0)]
        max_sim_time: f64,
        /// Limit on model calls per trial (visual checks answered with --perception vlm).
        #[arg(long, default_value_t = 200)]
        max_model_calls: u64,
        /// A robot folder (skills.json + URDF) instead of the built-in cafe_bot.
        #[arg(long)]
        robot: Option<PathBuf>,
        /// Worker threads; 0 uses every core.
        #[arg(long, default_value_t = 0)]
        jobs: usize,
        /// Write the run as a BehaviorTree.CPP FileLogger2 log (`.btlog`, opens in Groot2); with several
        /// trials, trial k goes to NAME-k.btlog.
        #[arg(long, value_name = "FILE")]
        btlog: Option<PathBuf>,
        /// Serve the run over the Groot2 protocol (BehaviorTree.CPP's Groot2Publisher) at PORT (on
        /// 127.0.0.1) or HOST:PORT, and PORT + 1 for the PUB socket, so Groot2 or `bt-builder monitor` can
        /// watch it. One trial only; see also --realtime and --serve-linger.
        #[arg(long, value_name = "PORT")]
        serve_groot2: Option<String>,
        /// Pace the run so that simulated time passes as fast as wall-clock time (a tick is 0.1 s).
        #[arg(long)]
        realtime: bool,
        /// With --serve-groot2: seconds to go on serving after the run ends.
        #[arg(long, default_value_t = 10.0)]
        serve_linger: f64,
        /// With --serve-groot2: before the run starts, wait at most this many seconds for a client to
        /// turn recording on (so it sees every transition from the first tick).
        #[arg(long, default_value_t = 0.0)]
        serve_wait: f64,
    },
    /// Print a BehaviorTree.CPP log: a FileLogger2 `.btlog` (BT.CPP 4.2 and later) or a SqliteLogger
    /// `.db3` (every session), as a table, as JSON lines, or per-node statistics.
    ///
    /// Exit status: 0 when printed (a cut last record is a warning), 2 when the file cannot be read or is
    /// malformed.
    Log {
        /// The log file.
        file: PathBuf,
        /// One JSON object per line: {"t": seconds, "uid": n, "path": "...", "from": "IDLE", "to": "RUNNING"}
        /// (with --stats, one per node).
        #[arg(long)]
        json: bool,
        /// Only nodes whose BT.CPP path contains NAME.
        #[arg(long, value_name = "NAME")]
        node: Option<String>,
        /// Only transitions at or after S seconds from the start.
        #[arg(long, value_name = "S")]
        from: Option<f64>,
        /// Only transitions at or before S seconds from the start.
        #[arg(long, value_name = "S")]
        to: Option<f64>,
        /// Per node: seconds spent RUNNING and the number of transitions into each status.
        #[arg(long)]
        stats: bool,
        /// With a SQLite log: only this session.
        #[arg(long, value_name = "ID")]
        session: Option<i64>,
    },
    /// Print exactly the messages the planner would send to the model for an instruction in a scene.
    ///
    /// Prompts come from --prompts, else $BT_BUILDER_PROMPTS, else ./prompts when it exists, else the
    /// built-in set; files in the scene's prompts/ folder replace single parts. The folder may be in this
    /// project's layout or the paper's published one (role_prompt.txt, ...). Standard error says which
    /// file each part came from. Exit status: 0 when printed, 2 when the scene or a prompt file cannot
    /// be read.
    Prompt {
        /// The scene folder (environment.json, actions.json5, optional prompts/ overrides).
        #[arg(long)]
        scene: PathBuf,
        /// The user's instruction, e.g. "throw away all cups on the table".
        #[arg(long)]
        instruction: String,
        /// A prompt folder: this project's (system.txt, role.txt, ...) or the paper's (system.txt,
        /// role_prompt.txt, ..., query.txt).
        #[arg(long)]
        prompts: Option<PathBuf>,
        /// The retry count of the compiled template shown in the output prompt.
        #[arg(long, default_value_t = crate::planner::DEFAULT_RETRIES)]
        retries: u32,
        /// Print the OpenAI `messages` array as JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Ask the model for a tree: the instruction with the scene's pre-prompt, the reply compiled into the
    /// goal-check template and verified.
    ///
    /// With OPENAI_API_KEY (or OPENAI_BASE_URL) set the OpenAI-compatible provider is the default.
    /// Exit status: 0 with a verified tree written, 1 when no usable tree came out (the reasons are
    /// printed; with --keep-unverified a tree the verifier objected to is written all the same), 2 when
    /// an input cannot be read or the model cannot be reached.
    Plan {
        /// The scene folder.
        #[arg(long)]
        scene: PathBuf,
        /// The instruction, e.g. "throw away all cups on the table".
        #[arg(long)]
        instruction: String,
        /// `openai` or `replay:FILE` (a recording of earlier exchanges).
        #[arg(long)]
        provider: Option<String>,
        /// Write the tree (MDSL) here, atomically; standard output when absent.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// The prompts folder, this project's layout or the paper's (else BT_BUILDER_PROMPTS, ./prompts,
        /// built-in).
        #[arg(long)]
        prompts: Option<PathBuf>,
        /// The retry count of the compiled template.
        #[arg(long, default_value_t = crate::planner::DEFAULT_RETRIES)]
        retries: u32,
        /// Send an unusable reply's reasons back to the model, at most this many times.
        #[arg(long, default_value_t = 0)]
        feedback: u32,
        /// Sampling temperature of the plan requests (the paper's code uses 0.2).
        #[arg(long, default_value_t = crate::planner::DEFAULT_TEMPERATURE)]
        temperature: f32,
        /// Nucleus sampling of the plan requests, in (0, 1] (the paper's code uses 0.5).
        #[arg(long, default_value_t = crate::planner::DEFAULT_TOP_P)]
        top_p: f32,
        /// When the reply compiles but the verifier finds errors, write that tree all the same, marked
        /// unverified in a comment (exit status 1, the findings on standard error), to fix by hand.
        #[arg(long)]
        keep_unverified: bool,
        /// Save every request and reply to this file (no credentials), for replay.
        #[arg(long)]
        record: Option<PathBuf>,
        /// Do not stream the reply (one response instead of server-sent events).
        #[arg(long)]
        no_stream: bool,
    },
    /// Evaluate a model on an instruction suite in the simulator (the paper's Table III at scale): plan
    /// afresh per trial, run, judge, store each trial as it finishes (a rerun resumes), report.
    ///
    /// Also `eval compare DIR_A DIR_B` and `eval merge DIR... --out DIR`. Exit status: 0 when every trial
    /// met every criterion, 1 otherwise, 2 when an input cannot be read or trials were left undone.
    Eval(eval::EvalCommand),
    /// Watch a BehaviorTree.CPP tree through its Groot2 publisher (a ROS 2 robot, any program with a
    /// `Groot2Publisher`) and print every transition.
    ///
    /// Reads the tree, turns on the publisher's recording and prints each status change as it is polled
    /// (falls back to polling statuses when recording is refused); reconnects by itself when the process
    /// restarts. Exit status: 0 when it was connected, 2 when the address is not HOST:PORT or no connection
    /// was made before --duration ran out.
    Monitor {
        /// The publisher's request port, HOST:PORT (Groot2's default is 127.0.0.1:1667).
        #[arg(default_value = crate::groot2::DEFAULT_ADDRESS)]
        address: String,
        /// Stop after this many seconds (default: run until interrupted).
        #[arg(long)]
        duration: Option<f64>,
        /// One JSON object per line: {"t": seconds, "uid", "path", "from", "to"}.
        #[arg(long)]
        json: bool,
        /// Poll the statuses instead of recording transitions (short changes are then missed).
        #[arg(long)]
        no_recording: bool,
        /// Milliseconds between two polls.
        #[arg(long, default_value_t = 20)]
        poll_ms: u64,
    },
    /// Render the simulated scene to a PNG, from the robot's head camera or an overview, optionally after
    /// running a tree for some ticks. Works without a GPU (Mesa's lavapipe).
    Render {
        /// The scene folder.
        #[arg(long)]
        scene: PathBuf,
        /// A tree to run before rendering.
        #[arg(long)]
        tree: Option<PathBuf>,
        /// How many ticks (0.1 s each) to run the tree first.
        #[arg(long, default_value_t = 0)]
        ticks: u64,
        /// Which camera: head (the robot's egocentric view) or overview.
        #[arg(long, default_value = "overview")]
        camera: String,
        /// Image size, WIDTHxHEIGHT.
        #[arg(long, default_value = "640x480")]
        size: String,
        /// The PNG file to write (atomically).
        #[arg(long)]
        out: PathBuf,
        /// A robot folder (skills.json + URDF) instead of the built-in cafe_bot.
        #[arg(long)]
        robot: Option<PathBuf>,
    },
}

/// Runs the command line and returns the process exit code.
pub fn main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() {
                EXIT_UNREADABLE
            } else {
                EXIT_OK
            };
            let _ = e.print();
            return code;
        }
    };
    match cli.command {
        None => {
            let start = crate::ui::StartOptions {
                no_session: cli.no_session || cli.screenshot.is_some(),
                scene: cli.scene,
                tree: cli.tree,
                screenshot: cli.screenshot,
                layout: cli.layout,
                first_launch_demo: true,
            };
            match crate::ui::run_native(start) {
                Ok(()) => EXIT_OK,
                Err(e) => {
                    eprintln!(
                        "bt-builder: cannot open a window: {e}\n\
                         The headless commands work without a display: `bt-builder run --scene scenes/cafe \
                         --tree scenes/cafe/trees/clear_cups.mdsl`, `bt-builder render ...`; see --help."
                    );
                    EXIT_UNREADABLE
                }
            }
        }
        Some(Command::Check { tree, scene, json }) => check::run(&tree, &scene, json),
        Some(Command::Convert {
            input,
            to,
            output,
            actions,
        }) => convert::run(&input, &to, output.as_deref(), actions.as_deref()),
        Some(Command::Run {
            scene,
            tree,
            trials,
            seed,
            perception,
            provider,
            prompts,
            record,
            misjudge,
            trace,
            json,
            max_ticks,
            max_sim_time,
            max_model_calls,
            robot,
            jobs,
            btlog,
            serve_groot2,
            realtime,
            serve_linger,
            serve_wait,
        }) => run::run(&run::RunArgs {
            scene,
            tree,
            trials,
            seed,
            perception,
            provider,
            prompts,
            record,
            misjudge,
            trace,
            json,
            max_ticks,
            max_sim_time,
            max_model_calls,
            robot,
            jobs,
            btlog,
            serve_groot2,
            realtime,
            serve_linger,
            serve_wait,
        }),
        Some(Command::Log {
            file,
            json,
            node,
            from,
            to,
            stats,
            session,
        }) => log::run(&log::LogArgs {
            file,
            json,
            node,
            from,
            to,
            stats,
            session,
        }),
        Some(Command::Prompt {
            scene,
            instruction,
            prompts,
            retries,
            json,
        }) => prompt::run(&scene, &instruction, prompts.as_deref(), retries, json),
        Some(Command::Plan {
            scene,
            instruction,
            provider,
            output,
            prompts,
            retries,
            feedback,
            temperature,
            top_p,
            keep_unverified,
            record,
            no_stream,
        }) => plan::run(&plan::PlanArgs {
            scene,
            instruction,
            provider,
            output,
            prompts,
            retries,
            feedback,
            temperature,
            top_p,
            keep_unverified,
            record,
            stream: !no_stream,
        }),
        Some(Command::Eval(e)) => eval::run(e),
        Some(Command::Monitor {
            address,
            duration,
            json,
            no_recording,
            poll_ms,
        }) => monitor::run(&monitor::MonitorArgs {
            address,
            duration,
            json,
            no_recording,
            poll_ms,
        }),
        Some(Command::Render {
            scene,
            tree,
            ticks,
            camera,
            size,
            out,
            robot,
        }) => render::run(&render::RenderArgs {
            scene,
            tree,
            ticks,
            camera,
            size,
            out,
            robot,
        }),
    }
}
