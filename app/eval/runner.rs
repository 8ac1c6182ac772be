//! Running a suite: the trials of every case (or of one shard), each planned afresh with the model (or a
//! fixed tree), run on the simulated robot with the chosen perception, judged on the criteria, and stored
//! as it finishes. Trials already stored under the same key are skipped, so a killed run resumes.

use super::record::{trial_key, Answer, CaseInfo, CheckRecord, FailureClass, RunInfo, TrialRecord};
use super::store;
use super::suite::{Case, Suite};
use super::variation::{draw, RenderVariation};
use crate::actions::ActionSet;
use crate::exec::text_hash;
use crate::format::mdsl;
use crate::model::{spawn, ChatReply, ChatRequest, Provider, Recording};
use crate::planner::{
    load_prompts, node_definitions_file, plan_turn, Conversation, PlanResult, PlanStop, PromptPart,
    PromptSet, Settings, DEFAULT_RETRIES, DEFAULT_TEMPERATURE, DEFAULT_TOP_P,
};
use crate::render::OffscreenRenderer;
use crate::scene::{Scene, Severity};
use crate::sim::claims::{understand, Claim, Place, Pred};
use crate::sim::{
    places_of, run_trial_with, Experiment, GroundTruth, Judgement, Limits, PendingQuestion,
    Perception, PerceptionSpec, Question, Setup, SimRun, World,
};
use crate::tree::Tree;
use crate::verify::verify;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};

/// Who plans and answers visual checks.
#[derive(Clone)]
pub enum ModelSource {
    /// No model: every case needs a fixed tree and a perception other than `vlm`.
    None,
    /// A provider (an OpenAI-compatible server, a recording, ...).
    Provider {
        /// What answers.
        provider: Arc<Provider>,
        /// Its model name for the records.
        model: String,
    },
    /// Each trial replays its own exchanges stored in an earlier run folder (exact, in parallel).
    ReplayRun {
        /// The earlier run's folder.
        dir: PathBuf,
    },
}

/// Options of a run; the `Option`s override the suite.
#[derive(Debug, Clone)]
pub struct EvalOptions {
    /// The output folder.
    pub out: PathBuf,
    /// Trials per case.
    pub trials: Option<usize>,
    /// Perception of every case.
    pub perception: Option<String>,
    /// Seed of each case's first trial.
    pub seed: Option<u64>,
    /// A fixed tree for every case (a baseline without planning).
    pub tree: Option<PathBuf>,
    /// Run only shard `i` of `n` (0-based): the trials whose index in the suite's order is `i` mod `n`.
    pub shard: Option<(usize, usize)>,
    /// Worker threads (0: every core).
    pub jobs: usize,
    /// Model calls in flight at once.
    pub concurrency: usize,
    /// Model calls of the whole run (trials past it are left for a later run).
    pub max_model_calls: Option<u64>,
    /// Tokens of the whole run, as the server reports them: once the run's calls have used this many, no
    /// new model call starts (trials past it are left for a later run, like `max_model_calls`).
    pub max_total_tokens: Option<u64>,
    /// Sampling temperature of the plan requests.
    pub temperature: f32,
    /// Nucleus sampling (`top_p`) of the plan requests.
    pub top_p: f32,
    /// Tick limit per trial.
    pub max_ticks: u64,
    /// Simulated-time limit per trial, seconds.
    pub max_sim_time: f64,
    /// Visual checks per trial.
    pub max_checks: u64,
    /// The prompts folder.
    pub prompts: Option<PathBuf>,
    /// A robot folder instead of the built-in cafe_bot.
    pub robot: Option<PathBuf>,
    /// Set to stop the run: no new trial starts (those running finish and are stored; the rest are left
    /// for a later run, which resumes from the stored ones). The app's Cancel sets it.
    pub stop: Option<std::sync::Arc<AtomicBool>>,
}

impl EvalOptions {
    /// Defaults: every core, 4 model calls at once, no run budget, the simulator's trial limits.
    pub fn new(out: impl Into<PathBuf>) -> EvalOptions {
        let l = Limits::default();
        EvalOptions {
            out: out.into(),
            trials: None,
            perception: None,
            seed: None,
            tree: None,
            shard: None,
            jobs: 0,
            concurrency: 4,
            max_model_calls: None,
            max_total_tokens: None,
            temperature: DEFAULT_TEMPERATURE,
            top_p: DEFAULT_TOP_P,
            max_ticks: l.max_ticks,
            max_sim_time: l.max_sim_time,
            max_checks: l.max_model_calls,
            prompts: None,
            robot: None,
            stop: None,
        }
    }
}

/// What a run did.
#[derive(Debug, Clone)]
pub struct EvalOutcome {
    /// Every stored trial of this run's selection (earlier ones included), in suite order.
    pub records: Vec<TrialRecord>,
    /// Trials run now.
    pub ran: usize,
    /// Trials found finished and skipped.
    pub skipped: usize,
    /// Trials left undone by the run's budget (model calls or tokens) or by its stop flag.
    pub left: usize,
    /// Trials that could not be run (the model unreachable, a scene that cannot be built), with why.
    pub errors: Vec<String>,
    /// The run's description (written to `run.json`).
    pub info: RunInfo,
}

/// A case made ready: files read, hashes taken.
struct Prepared {
    case: Case,
    perception: String,
    trials: usize,
    scene: Scene,
    actions: ActionSet,
    experiment: Experiment,
    prompts: PromptSet,
    /// The raw node-definition file (the case's `actions` or the scene's), for the prompt.
    actions_file: Option<String>,
    prompts_hash: String,
    config_hash: String,
    setup: Setup,
    fixed: Option<(Tree, String, String)>,
    spec: PerceptionSpec,
}

/// Reads a tree file in any of the formats (told apart by extension or content).
fn load_tree(path: &Path) -> Result<Tree, String> {
    use crate::format::{btcpp, json, Format};
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("{}: cannot read: {e}", path.display()))?
        .replace("\r\n", "\n");
    let name = path.file_name().and_then(|n| n.to_str());
    match Format::detect(name, &text) {
        Format::Mdsl => mdsl::parse(&text),
        Format::Json => json::import(&text),
        Format::BtCpp => btcpp::import(&text),
    }
    .map_err(|e| format!("{}:{e}", path.display()))
}

/// Hash of every prompt file's text, in part order.
pub fn prompts_hash(p: &PromptSet) -> String {
    let mut all = String::new();
    for part in PromptPart::ALL {
        all.push_str(part.file_name());
        all.push('\0');
        all.push_str(&p.file(part).text);
        all.push('\0');
    }
    text_hash(&all)
}

fn prepare(case: &Case, opts: &EvalOptions) -> Result<Prepared, String> {
    let at = |e: String| format!("case '{}': {e}", case.name);
    let mut scene = Scene::load_dir(&case.scene).map_err(|e| at(e.to_string()))?;
    let actions_text = match &case.actions {
        Some(p) => {
            Some(std::fs::read_to_string(p).map_err(|e| at(format!("{}: {e}", p.display())))?)
        }
        None => None,
    };
    if let Some(t) = &actions_text {
        scene.actions = ActionSet::from_json5(t).map_err(|e| at(format!("actions: {e}")))?;
    }
    let crit_path = case
        .criteria
        .clone()
        .unwrap_or_else(|| case.scene.join("experiment.json"));
    let crit_text = std::fs::read_to_string(&crit_path).ok();
    let experiment = match (&crit_text, &case.criteria) {
        (Some(t), _) => {
            Experiment::from_json_str(t).map_err(|e| at(format!("{}: {e}", crit_path.display())))?
        }
        (None, Some(p)) => return Err(at(format!("{}: cannot read", p.display()))),
        (None, None) => Experiment::default_criteria(),
    };
    let prompts =
        load_prompts(opts.prompts.as_deref(), Some(&case.scene)).map_err(|e| at(e.to_string()))?;
    let perception = opts
        .perception
        .clone()
        .unwrap_or_else(|| case.perception.clone());
    super::suite::check_perception(&perception).map_err(at)?;
    let spec = PerceptionSpec::parse(&perception).map_err(at)?;
    let scripted = perception
        .strip_prefix("scripted:")
        .and_then(|f| std::fs::read_to_string(f).ok());
    let tree_path = opts.tree.clone().or_else(|| case.tree.clone());
    let fixed = match &tree_path {
        Some(p) => {
            let loaded = load_tree(p).map_err(at)?;
            let text = mdsl::print(&loaded);
            let name = p
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            Some((loaded, text, format!("tree:{name}")))
        }
        None => None,
    };
    let base = match &opts.robot {
        Some(dir) => Setup::with_robot_dir(scene.environment.clone(), scene.actions.clone(), dir),
        None => Setup::with_cafe_bot(scene.environment.clone(), scene.actions.clone()),
    }
    .map_err(at)?;
    let trials = opts.trials.unwrap_or(case.trials).max(1);
    let actions_file = node_definitions_file(&case.scene, case.actions.as_deref());
    let config = serde_json::json!({
        "scene": case.scene.display().to_string(),
        "environment": scene.environment.to_json_string(),
        "instruction": case.instruction,
        "criteria": crit_text,
        "actions": actions_text,
        "perception": perception,
        "scripted": scripted,
        "variations": case.variations,
        "tree": fixed.as_ref().map(|f| f.1.clone()),
        "feedback": case.feedback,
        "node_definitions": actions_file,
        "sampling": [f64::from(opts.temperature), f64::from(opts.top_p)],
        "limits": [opts.max_ticks as f64, opts.max_sim_time, opts.max_checks as f64],
    });
    Ok(Prepared {
        prompts_hash: prompts_hash(&prompts),
        config_hash: text_hash(&config.to_string()),
        case: case.clone(),
        perception,
        trials,
        scene,
        actions: base.actions.as_ref().clone(),
        experiment,
        prompts,
        actions_file,
        setup: base,
        fixed,
        spec,
    })
}

/// The claim kind of a visual check, for the confusion matrices: liquid, emptiness, on/in, clean, open
/// (or `other`), read with the simulator's claim grammar ([`crate::sim::claims`]).
pub fn claim_kind(claim: &Claim) -> &'static str {
    match claim {
        Claim::Atom(a) => pred_kind(&a.pred),
        Claim::Not(c) => claim_kind(c),
        Claim::And(v) | Claim::Or(v) => v.first().map(claim_kind).unwrap_or("other"),
    }
}

fn pred_kind(p: &Pred) -> &'static str {
    match p {
        Pred::Liquid(_) => "liquid",
        Pred::Empty => "emptiness",
        Pred::Rel(..) => "on/in",
        Pred::Clean => "clean",
        Pred::Open => "open",
        Pred::Not(inner) => pred_kind(inner),
        _ => "other",
    }
}

fn answer_of(j: &Judgement) -> (Answer, String) {
    match j {
        Judgement::Yes(r) => (Answer::Yes, r.clone()),
        Judgement::No(r) => (Answer::No, r.clone()),
        Judgement::CannotJudge(r) => (Answer::CannotJudge, r.clone()),
        Judgement::Pending => (Answer::CannotJudge, "pending".into()),
    }
}

/// Wraps a perception and records, for every answer, the ground truth of the same question in the same
/// world state.
struct Measured {
    inner: Box<dyn Perception>,
    truth: GroundTruth,
    places: Vec<Place>,
    log: Arc<Mutex<Vec<CheckRecord>>>,
}

impl Perception for Measured {
    fn name(&self) -> String {
        self.inner.name()
    }

    fn judge(&mut self, q: &Question, world: &World) -> Judgement {
        let j = self.inner.judge(q, world);
        if j != Judgement::Pending {
            let (answer, reason) = answer_of(&j);
            let (truth, truth_reason) = answer_of(&self.truth.judge_world(q, world));
            lock(&self.log).push(CheckRecord {
                question: q.text.clone(),
                kind: understand(&q.text, world, &self.places)
                    .map(|c| claim_kind(&c))
                    .unwrap_or("other")
                    .to_string(),
                answer,
                reason,
                truth,
                truth_reason,
                time: world.time,
                image: None,
                thumbnail: None,
            });
        }
        j
    }

    fn pending(&self) -> Option<&PendingQuestion> {
        self.inner.pending()
    }

    fn answer(&mut self, judgement: Judgement) -> bool {
        self.inner.answer(judgement)
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// A counting semaphore bounding the model calls in flight.
struct Gate {
    free: Mutex<usize>,
    cv: Condvar,
}

impl Gate {
    fn new(n: usize) -> Gate {
        Gate {
            free: Mutex::new(n.max(1)),
            cv: Condvar::new(),
        }
    }
    fn with<T>(&self, f: impl FnOnce() -> T) -> T {
        let mut g = lock(&self.free);
        while *g == 0 {
            g = self.cv.wait(g).unwrap_or_else(|p| p.into_inner());
        }
        *g -= 1;
        drop(g);
        let out = f();
        *lock(&self.free) += 1;
        self.cv.notify_one();
        out
    }
}

/// Why a trial was not finished.
enum Stop {
    /// The run's budget (model calls or tokens) is used up: left for a later run.
    Budget,
    /// It cannot be run: not stored, reported.
    Error(String),
}

/// Shared by the workers.
struct Shared<'a> {
    opts: &'a EvalOptions,
    gate: Gate,
    calls: AtomicU64,
    /// Tokens the run's calls used so far (as reported).
    tokens: AtomicU64,
    budget_hit: AtomicBool,
}

impl Shared<'_> {
    /// Lets one more model call start, or says why not: the run's model-call budget is used up, or its
    /// calls have used the token budget.
    fn admit(&self) -> Result<(), String> {
        if let Some(max) = self.opts.max_total_tokens {
            if self.tokens.load(Ordering::SeqCst) >= max {
                self.budget_hit.store(true, Ordering::SeqCst);
                return Err("the run's token budget is used up".into());
            }
        }
        if let Some(max) = self.opts.max_model_calls {
            if self.calls.fetch_add(1, Ordering::SeqCst) >= max {
                self.budget_hit.store(true, Ordering::SeqCst);
                return Err("the run's model-call budget is used up".into());
            }
        }
        Ok(())
    }

    /// Adds the tokens of the exchanges `log` gained since `seen` to the run's total.
    fn account(&self, log: &Option<Arc<Mutex<Recording>>>, seen: &mut usize) {
        if let Some(l) = log {
            let l = lock(l);
            let new = l.exchanges.get(*seen..).unwrap_or_default();
            let n: u64 = new
                .iter()
                .filter_map(|e| e.reply.usage.and_then(|u| u.total()))
                .sum();
            *seen = l.exchanges.len();
            self.tokens.fetch_add(n, Ordering::SeqCst);
        }
    }

    fn call(&self, provider: &Arc<Provider>, req: ChatRequest) -> Result<ChatReply, Stop> {
        self.admit().map_err(|_| Stop::Budget)?;
        self.gate
            .with(|| spawn(provider.clone(), req, false).wait())
            .map_err(|e| Stop::Error(format!("the model could not be asked: {e}")))
    }
}

/// One trial to run.
struct Job {
    case: usize,
    trial: usize,
    seed: u64,
}

/// The model name a case's records carry.
fn model_name(p: &Prepared, source: &ModelSource, replay_model: &str) -> String {
    let planner = match (&p.fixed, source) {
        (Some((_, _, name)), _) => name.clone(),
        (None, ModelSource::Provider { model, .. }) => model.clone(),
        (None, ModelSource::ReplayRun { .. }) => replay_model.to_string(),
        (None, ModelSource::None) => String::new(),
    };
    if p.fixed.is_some() && p.perception == "vlm" {
        let m = match source {
            ModelSource::Provider { model, .. } => model.clone(),
            ModelSource::ReplayRun { .. } => replay_model.to_string(),
            ModelSource::None => String::new(),
        };
        format!("{planner}+{m}")
    } else {
        planner
    }
}

/// Runs `suite` into `opts.out`; `progress(done, total)` is called after every trial of the selection.
pub fn run_suite(
    suite: &Suite,
    opts: &EvalOptions,
    source: &ModelSource,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<EvalOutcome, String> {
    if let Some((i, n)) = opts.shard {
        if n == 0 || i >= n {
            return Err(format!("shard {i}/{n}: use I/N with 0 <= I < N"));
        }
    }
    let prepared: Vec<Prepared> = suite
        .cases
        .iter()
        .map(|c| prepare(c, opts))
        .collect::<Result<_, _>>()?;
    let replay: HashMap<String, Vec<crate::model::Exchange>>;
    let mut replay_model = String::new();
    if let ModelSource::ReplayRun { dir } = source {
        let recs = store::load_trials(dir)?;
        replay_model = store::load_info(dir)
            .map(|i| i.model)
            .unwrap_or_else(|_| "replay".into());
        replay = recs
            .into_iter()
            .map(|r| {
                (
                    format!("{}\u{1f}{}\u{1f}{}", r.case, r.trial, r.seed),
                    r.exchanges,
                )
            })
            .collect();
    } else {
        replay = HashMap::new();
    }
    for p in &prepared {
        let needs_model = p.fixed.is_none() || p.perception == "vlm";
        if needs_model && matches!(source, ModelSource::None) {
            return Err(format!(
                "case '{}': {} needs a model: pass --provider (or --tree FILE with a perception other than vlm)",
                p.case.name,
                if p.fixed.is_none() { "planning" } else { "vlm perception" }
            ));
        }
    }
    let base_seed = opts.seed.unwrap_or(suite.seed);
    let mut jobs = Vec::new();
    let mut index = 0usize;
    for (ci, p) in prepared.iter().enumerate() {
        for k in 1..=p.trials {
            let take = opts.shard.is_none_or(|(i, n)| index % n == i);
            index += 1;
            if take {
                jobs.push(Job {
                    case: ci,
                    trial: k,
                    seed: base_seed.wrapping_add(k as u64 - 1),
                });
            }
        }
    }
    let models: Vec<String> = prepared
        .iter()
        .map(|p| model_name(p, source, &replay_model))
        .collect();
    let info = RunInfo {
        suite: suite.name.clone(),
        description: suite.description.clone(),
        model: models.first().cloned().unwrap_or_default(),
        suite_hash: text_hash(
            &prepared
                .iter()
                .zip(&models)
                .map(|(p, m)| {
                    format!(
                        "{}:{}:{}:{}:{}:{}",
                        p.case.name, p.trials, base_seed, m, p.prompts_hash, p.config_hash
                    )
                })
                .collect::<Vec<_>>()
                .join("\n"),
        ),
        cases: prepared
            .iter()
            .map(|p| CaseInfo {
                name: p.case.name.clone(),
                scene: p.case.scene.display().to_string(),
                instruction: p.case.instruction.clone(),
                criteria: p
                    .experiment
                    .criteria
                    .iter()
                    .map(|c| c.name.clone())
                    .collect(),
                trials: p.trials,
                perception: p.perception.clone(),
            })
            .collect(),
    };
    std::fs::create_dir_all(&opts.out)
        .map_err(|e| format!("{}: cannot create: {e}", opts.out.display()))?;
    store::save_info(&opts.out, &info)?;
    let existing: HashMap<String, TrialRecord> = store::load_trials(&opts.out)?
        .into_iter()
        .map(|r| (r.key(), r))
        .collect();
    let key_of = |j: &Job| {
        let p = &prepared[j.case];
        trial_key(
            &p.case.name,
            j.trial,
            j.seed,
            &models[j.case],
            &p.prompts_hash,
            &p.config_hash,
        )
    };
    let todo: Vec<&Job> = jobs
        .iter()
        .filter(|j| !existing.contains_key(&key_of(j)))
        .collect();
    let skipped = jobs.len() - todo.len();
    let total = jobs.len();
    let done = AtomicUsize::new(skipped);
    progress(skipped, total);
    let shared = Shared {
        opts,
        gate: Gate::new(opts.concurrency),
        calls: AtomicU64::new(0),
        tokens: AtomicU64::new(0),
        budget_hit: AtomicBool::new(false),
    };
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let mut workers = if opts.jobs == 0 { cores } else { opts.jobs };
    if opts.jobs == 0 && !matches!(source, ModelSource::None) {
        // Model calls wait on the network: more workers than cores keep the calls in flight.
        workers = workers.max(opts.concurrency);
    }
    let workers = workers.clamp(1, todo.len().max(1));
    let next = AtomicUsize::new(0);
    let new_records: Mutex<Vec<TrialRecord>> = Mutex::new(Vec::new());
    let errors: Mutex<Vec<String>> = Mutex::new(Vec::new());
    let left = AtomicUsize::new(0);
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| {
                let mut renderer: Option<OffscreenRenderer> = None;
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(job) = todo.get(i) else { break };
                    let stopped = opts.stop.as_ref().is_some_and(|f| f.load(Ordering::SeqCst));
                    if stopped || shared.budget_hit.load(Ordering::SeqCst) {
                        left.fetch_add(1, Ordering::SeqCst);
                        continue;
                    }
                    let p = &prepared[job.case];
                    let provider = match source {
                        ModelSource::None => None,
                        ModelSource::Provider { provider, .. } => Some(provider.clone()),
                        ModelSource::ReplayRun { .. } => {
                            let k = format!("{}\u{1f}{}\u{1f}{}", p.case.name, job.trial, job.seed);
                            let ex = replay.get(&k).cloned().unwrap_or_default();
                            Some(Arc::new(Provider::replay(Recording {
                                note: "replayed from an earlier evaluation".into(),
                                exchanges: ex,
                            })))
                        }
                    };
                    let r = run_trial(p, job, &models[job.case], provider, &shared, &mut renderer);
                    match r {
                        Ok(rec) => {
                            if let Err(e) = store::save_trial(&opts.out, &rec) {
                                lock(&errors).push(e);
                            } else {
                                lock(&new_records).push(rec);
                            }
                        }
                        Err(Stop::Budget) => {
                            left.fetch_add(1, Ordering::SeqCst);
                        }
                        Err(Stop::Error(e)) => lock(&errors)
                            .push(format!("case '{}' trial {}: {e}", p.case.name, job.trial)),
                    }
                    let d = done.fetch_add(1, Ordering::SeqCst) + 1;
                    progress(d, total);
                }
            });
        }
    });
    let new_records = new_records.into_inner().unwrap_or_else(|p| p.into_inner());
    let ran = new_records.len();
    let mut by_key: BTreeMap<String, TrialRecord> = BTreeMap::new();
    for r in existing.into_values().chain(new_records) {
        by_key.insert(r.key(), r);
    }
    let order: HashMap<String, usize> = jobs
        .iter()
        .enumerate()
        .map(|(i, j)| (key_of(j), i))
        .collect();
    let mut records: Vec<(usize, TrialRecord)> = by_key
        .into_iter()
        .filter_map(|(k, r)| order.get(&k).map(|&i| (i, r)))
        .collect();
    records.sort_by_key(|(i, _)| *i);
    let records: Vec<TrialRecord> = records.into_iter().map(|(_, r)| r).collect();
    let mut errors = errors.into_inner().unwrap_or_else(|p| p.into_inner());
    errors.sort();
    Ok(EvalOutcome {
        records,
        ran,
        skipped,
        left: left.into_inner(),
        errors,
        info,
    })
}

/// Plans with the model: the tree, or why none came (and the failure class).
fn plan(
    p: &Prepared,
    env: &crate::scene::Environment,
    provider: &Arc<Provider>,
    shared: &Shared,
    calls: &mut u64,
    meter: &mut dyn FnMut(),
) -> Result<Result<Tree, (FailureClass, String)>, Stop> {
    let settings = Settings {
        retries: DEFAULT_RETRIES,
        feedback_rounds: p.case.feedback,
        auto_feedback: p.case.feedback > 0,
        temperature: shared.opts.temperature,
        top_p: shared.opts.top_p,
    };
    let mut conv = Conversation::new(p.prompts.clone(), env.clone(), p.actions.clone(), settings)
        .with_actions_file(p.actions_file.clone());
    let call = |req| {
        *calls += 1;
        let reply = shared.call(provider, req);
        meter();
        reply
    };
    match plan_turn(&mut conv, &p.case.instruction, call, |_, _| {}) {
        Ok(PlanResult::Accepted { tree, .. }) => Ok(Ok(tree)),
        Ok(PlanResult::Failed {
            reason, unverified, ..
        }) => {
            // A reply that compiled and that only the verifier refused carries its tree.
            let class = if unverified.is_some() {
                FailureClass::VerifierErrors
            } else {
                FailureClass::NoTree
            };
            Ok(Err((class, reason)))
        }
        Err(PlanStop::Ask(e)) => Err(Stop::Error(e.to_string())),
        Err(PlanStop::Call(stop)) => Err(stop),
    }
}

fn make_perception(
    p: &Prepared,
    env: &crate::scene::Environment,
    seed: u64,
    model: &str,
) -> Box<dyn Perception> {
    match &p.spec {
        PerceptionSpec::Vlm(_) => PerceptionSpec::Vlm(Some(model.to_string())).build(env, seed),
        spec => spec.build(env, seed),
    }
}

fn run_trial(
    p: &Prepared,
    job: &Job,
    model: &str,
    provider: Option<Arc<Provider>>,
    shared: &Shared,
    renderer: &mut Option<OffscreenRenderer>,
) -> Result<TrialRecord, Stop> {
    let drawn = draw(&p.scene.environment, &p.case.variations, job.seed)
        .map_err(|e| Stop::Error(format!("variations: {e}")))?;
    let (recorded, log) = match &provider {
        Some(inner) => {
            let (rp, log) = Provider::recording(
                inner.clone(),
                "recorded by bt-builder eval; requests without credentials",
            );
            (Some(Arc::new(rp)), Some(log))
        }
        None => (None, None),
    };
    let mut calls = 0u64;
    let criteria_order: Vec<String> = p
        .experiment
        .criteria
        .iter()
        .map(|c| c.name.clone())
        .collect();
    let mut record = TrialRecord {
        case: p.case.name.clone(),
        trial: job.trial,
        seed: job.seed,
        model: model.to_string(),
        prompts_hash: p.prompts_hash.clone(),
        config_hash: p.config_hash.clone(),
        perception: p.perception.clone(),
        valid_tree: false,
        criteria: criteria_order.iter().map(|n| (n.clone(), false)).collect(),
        criteria_order,
        success: false,
        failure: None,
        ticks: 0,
        sim_time: 0.0,
        model_calls: 0,
        tokens: None,
        note: None,
        variation: drawn.summary.clone(),
        checks: Vec::new(),
        tree: None,
        exchanges: Vec::new(),
    };
    let take_exchanges = |log: &Option<Arc<Mutex<Recording>>>| {
        log.as_ref()
            .map(|l| {
                let mut r = lock(l).clone();
                r.shorten_images();
                r.exchanges
            })
            .unwrap_or_default()
    };
    // How many of the log's exchanges have been added to the run's token total.
    let mut seen = 0usize;
    // The tree: fixed, or planned afresh.
    let (tree, valid) = match &p.fixed {
        Some((tree, _, _)) => {
            let findings = verify(tree, &p.actions, &drawn.environment);
            let errors: Vec<String> = findings
                .iter()
                .filter(|f| f.severity == Severity::Error)
                .map(|f| f.message.clone())
                .collect();
            if !errors.is_empty() {
                record.note = Some(format!("verifier errors: {}", errors.join("; ")));
            }
            (tree.clone(), errors.is_empty())
        }
        None => {
            let prov = recorded.as_ref().expect("checked: planning has a provider");
            let mut meter = || shared.account(&log, &mut seen);
            match plan(p, &drawn.environment, prov, shared, &mut calls, &mut meter)? {
                Ok(tree) => (tree, true),
                Err((class, reason)) => {
                    record.failure = Some(class);
                    record.note = Some(reason);
                    record.model_calls = calls;
                    record.exchanges = take_exchanges(&log);
                    record.tokens = trial_tokens(&record.exchanges);
                    return Ok(record);
                }
            }
        }
    };
    record.valid_tree = valid;
    record.tree = Some(mdsl::print(&tree));
    let setup = Setup {
        env: Arc::new(drawn.environment.clone()),
        ..p.setup.clone()
    };
    let checks = Arc::new(Mutex::new(Vec::new()));
    let perception = Box::new(Measured {
        inner: make_perception(p, &drawn.environment, job.seed, model),
        truth: GroundTruth::for_scene(&drawn.environment),
        places: places_of(&drawn.environment),
        log: checks.clone(),
    });
    let mut images: Vec<Vec<u8>> = Vec::new();
    let mut stop: Option<Stop> = None;
    let render: RenderVariation = drawn.render;
    let mut answer = |run: &mut SimRun| -> Result<bool, String> {
        let Some(pending) = run.waiting().cloned() else {
            return Ok(false);
        };
        let Some(prov) = recorded.as_ref() else {
            return Ok(false);
        };
        if let Err(why) = shared.admit() {
            stop = Some(Stop::Budget);
            return Err(why);
        }
        if renderer.is_none() {
            *renderer =
                Some(OffscreenRenderer::new().map_err(|e| {
                    format!("visual checks need a renderer for the camera image: {e}")
                })?);
        }
        let r = renderer.as_mut().expect("just opened");
        let mut shown = pending.clone();
        render.apply(&mut shown.scene.lighting, &mut shown.camera);
        calls += 1;
        let out = shared
            .gate
            .with(|| crate::vision::ask_blocking(r, prov, &p.prompts, &shown));
        shared.account(&log, &mut seen);
        match out {
            Ok((judgement, evidence)) => {
                images.push(evidence.image_png.clone());
                Ok(run.answer(judgement, Some(evidence)))
            }
            Err(e) => {
                stop = Some(Stop::Error(e.clone()));
                Err(e)
            }
        }
    };
    let result = run_trial_with(
        &setup,
        &tree,
        valid,
        &p.experiment,
        perception,
        (job.trial, job.seed),
        &Limits {
            max_ticks: shared.opts.max_ticks,
            max_sim_time: shared.opts.max_sim_time,
            max_model_calls: shared.opts.max_checks,
        },
        false,
        &mut answer,
    )
    .map_err(|e| Stop::Error(format!("cannot run the tree in this scene: {e}")))?;
    if let Some(s) = stop {
        return Err(s);
    }
    for (c, m) in p.experiment.criteria.iter().zip(&result.met) {
        record.criteria.insert(c.name.clone(), *m);
    }
    record.success = result.all_met();
    record.ticks = result.ticks;
    record.sim_time = result.sim_time;
    if result.note.is_some() || record.note.is_none() {
        record.note = result.note.clone();
    }
    let mut checks = lock(&checks).clone();
    if p.perception == "vlm" {
        let stem = store::trial_stem(&record);
        for (n, (c, png)) in checks.iter_mut().zip(&images).enumerate() {
            let (full, thumb) = store::save_check_image(&shared.opts.out, &stem, n + 1, png)
                .map_err(Stop::Error)?;
            c.image = Some(full);
            c.thumbnail = thumb;
        }
    }
    let misjudged = checks.iter().any(CheckRecord::misjudged);
    record.checks = checks;
    record.failure = if record.success {
        None
    } else if !valid {
        Some(FailureClass::VerifierErrors)
    } else if misjudged {
        Some(FailureClass::PerceptionMisjudged)
    } else if result.ticks >= shared.opts.max_ticks
        || result.sim_time >= shared.opts.max_sim_time
        || record.checks.len() as u64 >= shared.opts.max_checks
    {
        Some(FailureClass::LimitReached)
    } else {
        Some(FailureClass::PhysicsFailed)
    };
    record.model_calls = calls;
    record.exchanges = take_exchanges(&log);
    record.tokens = trial_tokens(&record.exchanges);
    Ok(record)
}

/// The tokens of a trial's exchanges as the server reported them; `None` when no reply carried a count.
fn trial_tokens(exchanges: &[crate::model::Exchange]) -> Option<u64> {
    exchanges
        .iter()
        .filter_map(|e| e.reply.usage.and_then(|u| u.total()))
        .fold(None, |sum, n| Some(sum.unwrap_or(0) + n))
}

/// The trial's seed for `suite` and the options (seed of the first trial + k - 1), for tests and docs.
pub fn trial_seed(suite: &Suite, opts: &EvalOptions, trial: usize) -> u64 {
    opts.seed
        .unwrap_or(suite.seed)
        .wrapping_add(trial as u64 - 1)
}

/// Reads the run folder's stored trials and description.
pub fn load_run(dir: &Path) -> Result<(RunInfo, Vec<TrialRecord>), String> {
    Ok((store::load_info(dir)?, store::load_trials(dir)?))
}
