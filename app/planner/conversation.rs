//! The planning conversation as a state machine: it builds each request and judges each reply, while the
//! caller (the CLI or the app) makes the model call in between.
//!
//! ```text
//! ask(text, current tree) -> ChatRequest  --caller sends it-->  receive(reply) -> Accepted | Rejected
//!                                                                Rejected { feedback: Some(request) }
//!                                                                  --caller sends it--> receive(...)
//! ```
//!
//! The first `ask` sends the pre-prompt and the query; later ones send the user's text as it is, or, when
//! the user changed the tree since the model's last version, `edited_tree.txt` with the current tree so the
//! model edits that. A reply is parsed, compiled and verified; errors reject it (warnings do not), and a
//! rejected reply never changes the versions by itself. A reply that compiled but has verifier errors is
//! not thrown away: the rejection carries its tree ([`Unverified`]), and [`Conversation::keep_unverified`]
//! makes it a version marked unverified, for the person to fix by hand (the paper keeps a human in the
//! loop). With the user's consent (`auto_feedback`) a rejection comes with a feedback request quoting the
//! problems, at most `feedback_rounds` times per user turn.
//! [`Conversation::cancel`] takes back an unanswered turn (the model call failed or was cancelled).

use super::prompts::{
    build_plan_messages_with, PromptError, PromptPart, PromptSet, DEFAULT_TEMPERATURE,
    DEFAULT_TOP_P,
};
use super::{compile, parse_reply, DEFAULT_RETRIES};
use crate::actions::ActionSet;
use crate::format::mdsl;
use crate::model::{ChatRequest, Message, Role};
use crate::scene::{Environment, Severity};
use crate::tree::Tree;
use crate::verify::{verify, Finding};
use serde::{Deserialize, Serialize};

/// How the conversation behaves; kept with it in the session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    /// The retry count of the compiled template (`retry [N]`).
    pub retries: u32,
    /// At most this many automatic feedback requests follow one user turn.
    pub feedback_rounds: u32,
    /// Whether the user agreed that unusable replies are sent back to the model automatically.
    pub auto_feedback: bool,
    /// The sampling temperature of plan requests (the paper's 0.2 by default).
    pub temperature: f32,
    /// The nucleus-sampling `top_p` of plan requests (the paper's 0.5 by default).
    pub top_p: f32,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            retries: DEFAULT_RETRIES,
            feedback_rounds: 2,
            auto_feedback: false,
            temperature: DEFAULT_TEMPERATURE,
            top_p: DEFAULT_TOP_P,
        }
    }
}

/// One tree the model produced: accepted by the planner, or loaded anyway by the user although the
/// verifier found errors (`unverified`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Version {
    /// The user's text of the turn that led to it (the instruction or the feedback).
    pub instruction: String,
    /// The compiled tree, canonical MDSL.
    pub mdsl: String,
    /// The model's reply it was compiled from.
    pub reply: String,
    /// The verifier found errors in it and the user loaded it anyway, to fix it by hand.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub unverified: bool,
}

/// A reply that compiled into a tree the verifier found errors in: kept so the user can load it anyway
/// ([`Conversation::keep_unverified`]) instead of losing it.
#[derive(Debug, Clone, PartialEq)]
pub struct Unverified {
    /// The user's text of the turn that led to it.
    pub instruction: String,
    /// The model's reply.
    pub reply: String,
    /// The compiled tree, with positions in `mdsl`.
    pub tree: Tree,
    /// The tree as canonical MDSL.
    pub mdsl: String,
    /// Every finding of the verifier (errors and warnings; positions in `mdsl`).
    pub findings: Vec<Finding>,
}

/// A turn asked but not yet answered.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Pending {
    /// The user's text.
    pub instruction: String,
    /// The history length before this turn's messages (or before the last feedback request).
    pub history_before: usize,
    /// How many automatic feedback requests were made for this turn.
    pub feedback_used: u32,
}

/// What a conversation keeps between sessions: the history, the versions, the settings. It holds no
/// API key (there is none to hold); the prompts, environment and actions come from the scene on resume.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct ConversationData {
    /// Every message sent and received, in order.
    pub history: Vec<Message>,
    /// The accepted trees, oldest first.
    pub versions: Vec<Version>,
    /// The settings.
    pub settings: Settings,
    /// The version last restored or accepted, if any.
    pub current: Option<usize>,
    /// The turn waiting for a reply, if any.
    pub pending: Option<Pending>,
}

/// What became of a reply.
#[derive(Debug, Clone, PartialEq)]
pub enum TurnOutcome {
    /// The reply compiled into a tree without verifier errors; it is now the newest version.
    Accepted {
        /// Its index in [`Conversation::versions`].
        version_index: usize,
        /// The tree, with positions in `mdsl`.
        tree: Tree,
        /// The tree as canonical MDSL.
        mdsl: String,
        /// The verifier's warnings (positions in `mdsl`).
        warnings: Vec<Finding>,
    },
    /// The reply could not be used as it is; the versions are unchanged.
    Rejected {
        /// Why: the parse, compile or verify messages.
        reason: String,
        /// The automatic feedback request to send, when the user agreed to it and rounds remain.
        feedback: Option<ChatRequest>,
        /// The tree, when the reply compiled and only the verifier objected (load it with
        /// [`Conversation::keep_unverified`]).
        unverified: Option<Box<Unverified>>,
    },
}

/// A planning conversation about one scene; see the module docs.
#[derive(Debug, Clone)]
pub struct Conversation {
    prompts: PromptSet,
    environment: Environment,
    actions: ActionSet,
    /// The raw text of the scene's node-definition file, for the paper's `NODE_DEFINITION_PLACEHOLDER`.
    actions_file: Option<String>,
    data: ConversationData,
}

impl Conversation {
    /// A new, empty conversation.
    pub fn new(
        prompts: PromptSet,
        environment: Environment,
        actions: ActionSet,
        settings: Settings,
    ) -> Conversation {
        Conversation::resume(
            prompts,
            environment,
            actions,
            ConversationData {
                settings,
                ..ConversationData::default()
            },
        )
    }

    /// A conversation continued from saved data (e.g. the app's session file).
    pub fn resume(
        prompts: PromptSet,
        environment: Environment,
        actions: ActionSet,
        data: ConversationData,
    ) -> Conversation {
        let mut data = data;
        if data.current.is_some_and(|i| i >= data.versions.len()) {
            data.current = data.versions.len().checked_sub(1);
        }
        if data
            .pending
            .as_ref()
            .is_some_and(|p| p.history_before > data.history.len())
        {
            data.pending = None;
        }
        Conversation {
            prompts,
            environment,
            actions,
            actions_file: None,
            data,
        }
    }

    /// This conversation with the raw text of the scene's node-definition file (`actions.json5`), which
    /// the paper's `NODE_DEFINITION_PLACEHOLDER` stands for; without it that text is rendered from the
    /// definitions.
    pub fn with_actions_file(mut self, text: Option<String>) -> Conversation {
        self.actions_file = text;
        self
    }

    /// The persistent data, for saving.
    pub fn data(&self) -> &ConversationData {
        &self.data
    }

    /// The settings.
    pub fn settings(&self) -> &Settings {
        &self.data.settings
    }

    /// Changes the settings (they apply from the next turn).
    pub fn set_settings(&mut self, settings: Settings) {
        self.data.settings = settings;
    }

    /// Every message so far, for display.
    pub fn messages(&self) -> &[Message] {
        &self.data.history
    }

    /// The accepted trees, oldest first.
    pub fn versions(&self) -> &[Version] {
        &self.data.versions
    }

    /// The version last accepted or restored.
    pub fn current(&self) -> Option<usize> {
        self.data.current
    }

    /// Makes version `i` the current one and returns it (the app loads its tree). The model's next turn
    /// then sees it as the user's tree, since it differs from the model's last version.
    pub fn restore(&mut self, i: usize) -> Option<&Version> {
        if i < self.data.versions.len() {
            self.data.current = Some(i);
        }
        self.data.versions.get(i)
    }

    /// Whether a turn is waiting for a reply.
    pub fn is_pending(&self) -> bool {
        self.data.pending.is_some()
    }

    /// Takes back the unanswered turn (its messages leave the history); false when none was waiting.
    pub fn cancel(&mut self) -> bool {
        match self.data.pending.take() {
            Some(p) => {
                self.data.history.truncate(p.history_before);
                true
            }
            None => false,
        }
    }

    /// Forgets the conversation (history, versions, pending turn) and keeps the settings: the next `ask`
    /// starts a new task with the pre-prompt.
    pub fn clear(&mut self) {
        let settings = self.data.settings.clone();
        self.data = ConversationData {
            settings,
            ..ConversationData::default()
        };
    }

    fn request(&self) -> ChatRequest {
        let s = &self.data.settings;
        ChatRequest {
            messages: self.data.history.clone(),
            temperature: Some(s.temperature).filter(|t| t.is_finite() && *t >= 0.0),
            top_p: Some(s.top_p).filter(|p| p.is_finite() && *p > 0.0 && *p <= 1.0),
            max_tokens: None,
        }
    }

    /// Whether `current` (MDSL) is a different tree from the model's last version: compared as trees when
    /// both parse, else as text.
    fn edited(&self, current: &str) -> bool {
        let Some(last) = self.data.versions.last() else {
            return false;
        };
        match (mdsl::parse(current), mdsl::parse(&last.mdsl)) {
            (Ok(a), Ok(b)) => !a.same_structure(&b),
            _ => current.trim() != last.mdsl.trim(),
        }
    }

    /// Starts a user turn and returns the request to send. The first turn (empty history) is the
    /// pre-prompt with the query for `user_text`; `current_tree` is ignored then. Later turns append the
    /// user's text to the history, wrapped in `edited_tree.txt` with `current_tree` when that differs from
    /// the model's last version. A turn still waiting for its reply is taken back first.
    pub fn ask(
        &mut self,
        user_text: &str,
        current_tree: Option<&str>,
    ) -> Result<ChatRequest, PromptError> {
        let text = user_text.trim();
        if text.is_empty() {
            return Err(PromptError {
                file: String::new(),
                line: 0,
                message: "the message is empty".into(),
            });
        }
        self.cancel();
        let before = self.data.history.len();
        if self.data.history.is_empty() {
            let messages = build_plan_messages_with(
                &self.prompts,
                &self.environment,
                &self.actions,
                self.actions_file.as_deref(),
                text,
                self.data.settings.retries,
            )?;
            self.data.history = messages;
        } else {
            match current_tree.filter(|t| self.edited(t)) {
                Some(tree) => {
                    let turns = self.prompts.fill(
                        PromptPart::EditedTree,
                        &[("tree", tree.trim_end()), ("feedback", text)],
                    );
                    self.data.history.extend(turns);
                }
                None => self.data.history.push(Message::text(Role::User, text)),
            }
        }
        self.data.pending = Some(Pending {
            instruction: text.to_string(),
            history_before: before,
            feedback_used: 0,
        });
        Ok(self.request())
    }

    /// Takes the model's reply to the waiting turn: appends it, then parses, compiles and verifies it.
    pub fn receive(&mut self, reply_text: &str) -> TurnOutcome {
        self.data
            .history
            .push(Message::text(Role::Assistant, reply_text));
        let pending = self.data.pending.take();
        match self.judge(reply_text) {
            Ok((tree, mdsl, warnings)) => {
                let instruction = pending.map(|p| p.instruction).unwrap_or_default();
                self.data.versions.push(Version {
                    instruction,
                    mdsl: mdsl.clone(),
                    reply: reply_text.to_string(),
                    unverified: false,
                });
                let version_index = self.data.versions.len() - 1;
                self.data.current = Some(version_index);
                TurnOutcome::Accepted {
                    version_index,
                    tree,
                    mdsl,
                    warnings,
                }
            }
            Err((reason, compiled)) => {
                let unverified = compiled.map(|(tree, mdsl, findings)| {
                    Box::new(Unverified {
                        instruction: pending
                            .as_ref()
                            .map(|p| p.instruction.clone())
                            .unwrap_or_default(),
                        reply: reply_text.to_string(),
                        tree,
                        mdsl,
                        findings,
                    })
                });
                let settings = &self.data.settings;
                let feedback = match pending {
                    Some(p)
                        if settings.auto_feedback && p.feedback_used < settings.feedback_rounds =>
                    {
                        let retries = settings.retries.to_string();
                        let before = self.data.history.len();
                        let turns = self.prompts.fill(
                            PromptPart::Feedback,
                            &[("reason", reason.as_str()), ("retries", retries.as_str())],
                        );
                        self.data.history.extend(turns);
                        self.data.pending = Some(Pending {
                            instruction: p.instruction,
                            history_before: before,
                            feedback_used: p.feedback_used + 1,
                        });
                        Some(self.request())
                    }
                    _ => None,
                };
                TurnOutcome::Rejected {
                    reason,
                    feedback,
                    unverified,
                }
            }
        }
    }

    /// Makes a tree the verifier objected to (see [`Unverified`]) the newest version, marked unverified,
    /// and the current one: the app loads it into the editor and the person fixes it by hand. Returns its
    /// index; loading the same reply twice adds it once.
    pub fn keep_unverified(&mut self, u: &Unverified) -> usize {
        self.keep_unverified_text(&u.instruction, &u.mdsl, &u.reply)
    }

    /// [`Conversation::keep_unverified`] from the texts alone (the app keeps them in its chat lines):
    /// the user's text of the turn, the compiled tree's MDSL and the model's reply.
    pub fn keep_unverified_text(&mut self, instruction: &str, mdsl: &str, reply: &str) -> usize {
        if let Some(i) = self
            .data
            .versions
            .iter()
            .position(|v| v.unverified && v.mdsl == mdsl && v.reply == reply)
        {
            self.data.current = Some(i);
            return i;
        }
        self.data.versions.push(Version {
            instruction: instruction.to_string(),
            mdsl: mdsl.to_string(),
            reply: reply.to_string(),
            unverified: true,
        });
        let i = self.data.versions.len() - 1;
        self.data.current = Some(i);
        i
    }

    /// Parses, compiles and verifies a reply: the tree, its MDSL and the warnings, or why it is unusable
    /// (with the tree, its MDSL and every finding when only the verifier objected).
    #[allow(clippy::type_complexity)]
    fn judge(
        &self,
        reply_text: &str,
    ) -> Result<(Tree, String, Vec<Finding>), (String, Option<(Tree, String, Vec<Finding>)>)> {
        let reply = parse_reply(reply_text)
            .map_err(|e| {
                if e.line > 0 {
                    format!(
                        "the reply could not be read (line {}, column {} of the reply): {e}",
                        e.line, e.col
                    )
                } else {
                    format!("the reply could not be read: {e}")
                }
            })
            .map_err(|r| (r, None))?;
        let tree = compile(&reply, self.data.settings.retries)
            .map_err(|e| (format!("the reply does not compile: {e}"), None))?;
        let text = mdsl::print(&tree);
        let findings = verify(&tree, &self.actions, &self.environment);
        let errors: Vec<&Finding> = findings
            .iter()
            .filter(|f| f.severity == Severity::Error)
            .collect();
        if !errors.is_empty() {
            let lines: Vec<String> = errors.iter().map(|f| finding_line(f)).collect();
            let reason = format!(
                "the tree has {} error{}:\n{}",
                errors.len(),
                if errors.len() == 1 { "" } else { "s" },
                lines.join("\n")
            );
            return Err((reason, Some((tree, text, findings))));
        }
        let warnings = findings
            .into_iter()
            .filter(|f| f.severity != Severity::Error)
            .collect();
        Ok((tree, text, warnings))
    }
}

/// A finding as the model is told it: the message and path, without positions in a text it never saw.
fn finding_line(f: &Finding) -> String {
    let mut s = format!("- {}: {}", f.severity, f.message);
    if !f.path.is_empty() {
        s.push_str(&format!(" (path: {})", f.path.join(" -> ")));
    }
    s
}
