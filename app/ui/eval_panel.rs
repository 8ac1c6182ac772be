//! The "Evaluate" window (native only): runs a suite file in the background, the way `bt-builder eval`
//! does, with a progress bar fed from a channel, then shows k/N per criterion and opens the HTML report
//! with the system's opener.
//!
//! The run is [`crate::eval::run_suite`] on a worker thread; the UI never blocks. Cancel sets the run's
//! stop flag ([`EvalOptions::stop`]): no new trial starts, the trials in flight finish and are stored, and
//! `results.json` and the report are not written; a later run resumes from the stored trials.

use crate::eval::{run_suite, stats, store, EvalOptions, ModelSource, Suite};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Receiver, TryRecvError};
use std::sync::{Arc, Mutex};

/// What the worker thread reports.
enum Msg {
    /// `done` of `total` trials finished.
    Progress(usize, usize),
    /// The run ended: the summary lines, or why it failed.
    Finished(Result<Finished, String>),
}

/// A finished run as the window shows it.
#[derive(Debug, Clone)]
pub struct Finished {
    /// The run folder.
    pub out: PathBuf,
    /// One line per criterion (and "All criteria") of every case and the overall summary.
    pub lines: Vec<(String, Vec<(String, String)>)>,
    /// Trials that could not be run, with why.
    pub errors: Vec<String>,
    /// Trials left by the run's budget.
    pub left: usize,
}

/// The state of the "Evaluate" window.
pub struct EvalPanel {
    /// Whether the window is shown.
    pub open: bool,
    /// The suite file's path.
    pub suite: String,
    /// The run folder.
    pub out: String,
    /// Trials per case ("" keeps the suite's).
    pub trials: String,
    /// Perception of every case ("" keeps the suite's); `truth` by default so no model is needed.
    pub perception: String,
    /// Seed of each case's first trial ("" keeps the suite's).
    pub seed: String,
    /// A fixed tree for every case when no model plans ("" keeps the cases' own).
    pub tree: String,
    /// Plan each trial with the chat's model (its settings and key) instead of the cases' fixed trees.
    pub use_model: bool,
    /// The chat's provider as the window last saw it, with the key typed in the settings (memory only).
    model: Option<(crate::model::ProviderSpec, String, String)>,
    /// The latest progress: trials done and the total.
    pub progress: Option<(usize, usize)>,
    /// The finished run.
    pub finished: Option<Finished>,
    /// The last error (bad input, a failed run, the opener).
    pub error: Option<String>,
    /// A note after Cancel or Open report.
    pub note: Option<String>,
    job: Option<Receiver<Msg>>,
    cancelled: Option<Arc<AtomicBool>>,
    dialog: Option<(bool, Receiver<Option<PathBuf>>)>,
}

impl Default for EvalPanel {
    fn default() -> Self {
        EvalPanel {
            open: false,
            suite: "suites/paper.toml".into(),
            out: "target/eval/paper".into(),
            trials: String::new(),
            perception: "truth".into(),
            seed: String::new(),
            tree: String::new(),
            use_model: false,
            model: None,
            progress: None,
            finished: None,
            error: None,
            note: None,
            job: None,
            cancelled: None,
            dialog: None,
        }
    }
}

fn parse_opt<T: std::str::FromStr>(what: &str, s: &str) -> Result<Option<T>, String> {
    let s = s.trim();
    if s.is_empty() {
        return Ok(None);
    }
    s.parse()
        .map(Some)
        .map_err(|_| format!("{what} '{s}' is not a whole number"))
}

impl EvalPanel {
    /// Whether a run is going on.
    pub fn running(&self) -> bool {
        self.job.is_some()
    }

    /// Starts the run on a worker thread (`wake` repaints the UI); bad input sets [`Self::error`].
    pub fn start(&mut self, wake: impl Fn() + Send + Sync + 'static) {
        self.error = None;
        self.note = None;
        self.finished = None;
        self.progress = None;
        match self.options() {
            Ok((suite, mut opts)) => {
                let source = match self.source() {
                    Ok(s) => s,
                    Err(e) => {
                        self.error = Some(e);
                        return;
                    }
                };
                let (tx, rx) = channel();
                let cancelled = Arc::new(AtomicBool::new(false));
                let flag = cancelled.clone();
                opts.stop = Some(cancelled.clone());
                let wake = Arc::new(wake);
                std::thread::spawn(move || {
                    let ptx = Mutex::new(tx.clone());
                    let pwake = wake.clone();
                    let progress = move |d: usize, n: usize| {
                        if let Ok(t) = ptx.lock() {
                            let _ = t.send(Msg::Progress(d, n));
                        }
                        pwake();
                    };
                    let result = run_suite(&suite, &opts, &source, &progress).and_then(|o| {
                        if flag.load(Ordering::SeqCst) {
                            return Err("cancelled".into());
                        }
                        store::write_outputs(&opts.out, &o.info, &o.records)?;
                        let lines = stats::summaries(&o.info, &o.records)
                            .into_iter()
                            .map(|s| {
                                let mut rows: Vec<(String, String)> = s
                                    .criteria
                                    .iter()
                                    .map(|(n, r)| (n.clone(), r.text()))
                                    .collect();
                                rows.push(("All criteria".into(), s.success.text()));
                                (s.name, rows)
                            })
                            .collect();
                        Ok(Finished {
                            out: opts.out.clone(),
                            lines,
                            errors: o.errors,
                            left: o.left,
                        })
                    });
                    let _ = tx.send(Msg::Finished(result));
                    wake();
                });
                self.job = Some(rx);
                self.cancelled = Some(cancelled);
            }
            Err(e) => self.error = Some(e),
        }
    }

    /// Sets the model the window plans with when "plan with the chat's model" is on: the chat's provider
    /// (built by the one factory, [`crate::model::ProviderSpec::build`]), its key and a description.
    pub fn set_model(&mut self, spec: crate::model::ProviderSpec, key: String, describe: String) {
        self.model = Some((spec, key, describe));
    }

    /// Where plans come from: the chat's model when asked for, else the cases' fixed trees.
    fn source(&self) -> Result<ModelSource, String> {
        if !self.use_model {
            return Ok(ModelSource::None);
        }
        let (spec, key, _) = self
            .model
            .as_ref()
            .ok_or("no model is set: choose one in the chat's ⚙ Settings")?;
        let provider = spec.build(key)?;
        Ok(ModelSource::Provider {
            provider: Arc::new(provider),
            model: spec.model_name(),
        })
    }

    fn options(&self) -> Result<(Suite, EvalOptions), String> {
        let suite_path = PathBuf::from(self.suite.trim());
        if self.suite.trim().is_empty() {
            return Err("choose a suite file".into());
        }
        let suite = Suite::load(&suite_path)?;
        let out = if self.out.trim().is_empty() {
            Path::new("target/eval").join(&suite.name)
        } else {
            PathBuf::from(self.out.trim())
        };
        let perception = Some(self.perception.trim().to_string()).filter(|p| !p.is_empty());
        if let Some(p) = &perception {
            crate::eval::suite::check_perception(p)?;
        }
        let mut opts = EvalOptions::new(out);
        opts.trials = parse_opt("trials", &self.trials)?;
        if opts.trials == Some(0) {
            return Err("trials must be at least 1".into());
        }
        opts.seed = parse_opt("seed", &self.seed)?;
        opts.perception = perception;
        if !self.use_model && !self.tree.trim().is_empty() {
            opts.tree = Some(PathBuf::from(self.tree.trim()));
        }
        // Leave a core to the UI.
        opts.jobs = std::thread::available_parallelism()
            .map(|n| n.get().saturating_sub(1).max(1))
            .unwrap_or(1);
        Ok((suite, opts))
    }

    /// Stops following the run (see the module's note: trials in flight finish in the background).
    pub fn cancel(&mut self) {
        if let Some(c) = self.cancelled.take() {
            c.store(true, Ordering::SeqCst);
        }
        if self.job.take().is_some() {
            self.note = Some(
                "Cancelled: finished trials stay stored in the folder; a new run resumes from them."
                    .into(),
            );
        }
    }

    /// Takes what the worker and the file dialog reported; call every frame.
    pub fn poll(&mut self) {
        if let Some(rx) = &self.job {
            loop {
                match rx.try_recv() {
                    Ok(Msg::Progress(d, n)) => self.progress = Some((d, n)),
                    Ok(Msg::Finished(r)) => {
                        self.job = None;
                        self.cancelled = None;
                        match r {
                            Ok(f) => self.finished = Some(f),
                            Err(e) => self.error = Some(e),
                        }
                        break;
                    }
                    Err(TryRecvError::Empty) => break,
                    Err(TryRecvError::Disconnected) => {
                        self.job = None;
                        self.cancelled = None;
                        self.error = Some("the evaluation stopped without a result".into());
                        break;
                    }
                }
            }
        }
        if let Some((is_suite, rx)) = &self.dialog {
            let is_suite = *is_suite;
            match rx.try_recv() {
                Ok(picked) => {
                    self.dialog = None;
                    if let Some(p) = picked {
                        if is_suite {
                            if let Some(stem) = p.file_stem() {
                                self.out =
                                    Path::new("target/eval").join(stem).display().to_string();
                            }
                            self.suite = p.display().to_string();
                        } else {
                            self.out = p.display().to_string();
                        }
                    }
                }
                Err(TryRecvError::Empty) => {}
                Err(TryRecvError::Disconnected) => {
                    self.dialog = None;
                    self.error = Some("The file dialog could not be shown on this system.".into());
                }
            }
        }
    }

    fn choose(&mut self, suite: bool, wake: impl Fn() + Send + 'static) {
        if self.dialog.is_some() {
            return;
        }
        let (tx, rx) = channel();
        std::thread::spawn(move || {
            let d = rfd::FileDialog::new();
            let picked = if suite {
                d.set_title("Choose a suite file")
                    .add_filter("suites", &["toml"])
                    .pick_file()
            } else {
                d.set_title("Choose the output folder").pick_folder()
            };
            let _ = tx.send(picked);
            wake();
        });
        self.dialog = Some((suite, rx));
    }

    /// Draws the window (when open) and follows the run.
    pub fn window(&mut self, ctx: &egui::Context) {
        self.poll();
        if self.running() {
            ctx.request_repaint_after(std::time::Duration::from_millis(100));
        }
        if !self.open {
            return;
        }
        let mut open = self.open;
        egui::Window::new("Evaluate")
            .open(&mut open)
            .default_width(460.0)
            .show(ctx, |ui| self.contents(ui));
        self.open = open;
    }

    fn contents(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        let running = self.running();
        egui::Grid::new("eval_fields")
            .num_columns(3)
            .show(ui, |ui| {
                ui.label("Suite file");
                ui.add_enabled(
                    !running,
                    egui::TextEdit::singleline(&mut self.suite).desired_width(260.0),
                );
                if ui
                    .add_enabled(!running, egui::Button::new("Choose…"))
                    .on_hover_text("Pick the suite file (TOML)")
                    .clicked()
                {
                    let c = ctx.clone();
                    self.choose(true, move || c.request_repaint());
                }
                ui.end_row();
                ui.label("Output folder");
                ui.add_enabled(
                    !running,
                    egui::TextEdit::singleline(&mut self.out).desired_width(260.0),
                );
                if ui
                    .add_enabled(!running, egui::Button::new("Choose folder…"))
                    .clicked()
                {
                    let c = ctx.clone();
                    self.choose(false, move || c.request_repaint());
                }
                ui.end_row();
                ui.label("Trials per case");
                ui.add_enabled(
                    !running,
                    egui::TextEdit::singleline(&mut self.trials)
                        .hint_text("the suite's")
                        .desired_width(80.0),
                );
                ui.end_row();
                ui.label("Perception");
                ui.add_enabled(
                    !running,
                    egui::TextEdit::singleline(&mut self.perception)
                        .hint_text("the suite's")
                        .desired_width(160.0),
                )
                .on_hover_text("truth, misjudge:P, scripted:FILE, or vlm (needs a model)");
                ui.end_row();
                ui.label("Seed");
                ui.add_enabled(
                    !running,
                    egui::TextEdit::singleline(&mut self.seed)
                        .hint_text("the suite's")
                        .desired_width(80.0),
                );
                ui.end_row();
                ui.label("Fixed tree");
                ui.add_enabled(
                    !running && !self.use_model,
                    egui::TextEdit::singleline(&mut self.tree)
                        .hint_text("the cases' own")
                        .desired_width(260.0),
                )
                .on_hover_text("The tree every trial runs when no model plans (a baseline without model calls)");
                ui.end_row();
                ui.label("Plans");
                let desc = self
                    .model
                    .as_ref()
                    .map(|m| m.2.clone())
                    .unwrap_or_else(|| "no model set".into());
                ui.add_enabled(
                    !running,
                    egui::Checkbox::new(&mut self.use_model, format!("plan each trial with the chat's model ({desc})")),
                )
                .on_hover_text(
                    "Off: the cases' fixed trees (no model calls). On: every trial asks the model for a tree from \
                     its instruction, as `bt-builder eval --provider` does; perception `vlm` also uses it.",
                );
                ui.end_row();
            });
        ui.horizontal(|ui| {
            if ui.add_enabled(!running, egui::Button::new("Run")).clicked() {
                let c = ctx.clone();
                self.start(move || c.request_repaint());
            }
            if ui
                .add_enabled(running, egui::Button::new("Cancel"))
                .clicked()
            {
                self.cancel();
            }
        });
        if let Some((d, n)) = self.progress {
            let frac = if n == 0 { 1.0 } else { d as f32 / n as f32 };
            ui.add(egui::ProgressBar::new(frac).text(format!("{d}/{n} trials")));
        } else if running {
            ui.add(egui::ProgressBar::new(0.0).text("preparing…"));
        }
        if let Some(e) = &self.error {
            ui.colored_label(ui.visuals().error_fg_color, e);
        }
        if let Some(n) = &self.note {
            ui.label(n);
        }
        let mut open_report = None;
        if let Some(f) = &self.finished {
            ui.separator();
            for (case, rows) in &f.lines {
                ui.strong(case);
                egui::Grid::new(("eval_summary", case)).show(ui, |ui| {
                    for (name, rate) in rows {
                        ui.label(name);
                        ui.label(rate);
                        ui.end_row();
                    }
                });
            }
            for e in &f.errors {
                ui.colored_label(ui.visuals().error_fg_color, e);
            }
            if f.left > 0 {
                ui.label(format!("{} trial(s) left by the run's budget", f.left));
            }
            let report = f.out.join("report.html");
            ui.horizontal(|ui| {
                if ui.button("Open report").clicked() {
                    open_report = Some(report.clone());
                }
                ui.monospace(report.display().to_string());
            });
        }
        if let Some(p) = open_report {
            match open_with_system(&p) {
                Ok(()) => self.note = Some(format!("Opening {}", p.display())),
                Err(e) => self.error = Some(e),
            }
        }
    }
}

/// Opens `path` with the system's opener without waiting for it (the child is reaped on a thread).
fn open_with_system(path: &Path) -> Result<(), String> {
    if !path.exists() {
        return Err(format!("{} does not exist", path.display()));
    }
    #[cfg(target_os = "macos")]
    let mut cmd = std::process::Command::new("open");
    #[cfg(target_os = "windows")]
    let mut cmd = {
        let mut c = std::process::Command::new("cmd");
        c.args(["/C", "start", ""]);
        c
    };
    #[cfg(not(any(target_os = "macos", target_os = "windows")))]
    let mut cmd = std::process::Command::new("xdg-open");
    cmd.arg(path);
    let mut child = cmd.spawn().map_err(|e| {
        format!(
            "could not start the system's opener for {}: {e}",
            path.display()
        )
    })?;
    std::thread::spawn(move || {
        let _ = child.wait();
    });
    Ok(())
}
