//! Suite files (TOML): the cases of an evaluation, each a scene, an instruction, a number of trials,
//! the criteria, the variations to draw and the perception to use.
//!
//! ```toml
//! name = "paper"
//! seed = 1            # trial k of a case uses seed + k - 1
//! trials = 10         # default for every case
//! perception = "vlm"  # vlm, truth, misjudge:P, scripted:FILE
//!
//! [variations]        # suite-wide; a case's [case.variations] replaces single fields
//! object = "cup"
//! positions = 0.04
//!
//! [[case]]
//! name = "cafe"
//! scene = "../scenes/cafe"                 # paths are relative to the suite file
//! instruction = "Throw away all cups on the table."
//! criteria = "../scenes/cafe/experiment.json" # default: the scene's experiment.json
//! actions = "../assets/actions/cafe_general.json5" # default: the scene's actions.json5
//! ```

use super::variation::Variations;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// A suite as written in its file (paths not yet resolved).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct SuiteFile {
    name: Option<String>,
    description: Option<String>,
    seed: Option<u64>,
    trials: Option<usize>,
    perception: Option<String>,
    feedback: Option<u32>,
    #[serde(default)]
    variations: Variations,
    #[serde(default, rename = "case")]
    cases: Vec<CaseFile>,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct CaseFile {
    name: String,
    scene: String,
    instruction: String,
    trials: Option<usize>,
    criteria: Option<String>,
    actions: Option<String>,
    perception: Option<String>,
    tree: Option<String>,
    feedback: Option<u32>,
    #[serde(default)]
    variations: Variations,
}

/// One case of a suite, paths resolved against the suite file's folder.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// Unique name within the suite (a file-name-safe identifier).
    pub name: String,
    /// The scene folder.
    pub scene: PathBuf,
    /// The instruction the model plans from.
    pub instruction: String,
    /// Trials of this case.
    pub trials: usize,
    /// The criteria file; `None`: the scene's `experiment.json` (or the default criteria).
    pub criteria: Option<PathBuf>,
    /// An action set replacing the scene's `actions.json5` (e.g. the general node set of Table IV).
    pub actions: Option<PathBuf>,
    /// `vlm`, `truth`, `misjudge:P` or `scripted:FILE`.
    pub perception: String,
    /// A fixed tree instead of planning (a baseline).
    pub tree: Option<PathBuf>,
    /// Automatic feedback rounds after an unusable plan (0: the reply stands as it is).
    pub feedback: u32,
    /// The variations drawn per trial (suite-wide fields with this case's on top).
    pub variations: Variations,
}

/// A parsed suite.
#[derive(Debug, Clone, PartialEq)]
pub struct Suite {
    /// The suite's name (its file stem when the file names none).
    pub name: String,
    /// Free text shown in the report.
    pub description: String,
    /// Seed of each case's first trial.
    pub seed: u64,
    /// The cases in file order.
    pub cases: Vec<Case>,
}

/// Whether `name` can name a case (it becomes a folder name): letters, digits, `_`, `-`.
fn valid_case_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 64
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// Checks a perception spec: `vlm`, `truth`, `misjudge:P` (0 <= P <= 1) or `scripted:FILE`.
pub fn check_perception(spec: &str) -> Result<(), String> {
    if spec == "vlm" || spec == "truth" || spec.starts_with("scripted:") {
        return Ok(());
    }
    if let Some(p) = spec.strip_prefix("misjudge:") {
        return match p.parse::<f64>() {
            Ok(x) if (0.0..=1.0).contains(&x) => Ok(()),
            _ => Err(format!(
                "perception '{spec}': the misjudgement rate must be a number from 0 to 1"
            )),
        };
    }
    Err(format!(
        "unknown perception '{spec}': use vlm, truth, misjudge:P or scripted:FILE"
    ))
}

impl Suite {
    /// Parses a suite's text; relative paths are resolved against `base` (the suite file's folder).
    /// `stem` names the suite when the file does not.
    pub fn from_toml_str(text: &str, base: &Path, stem: &str) -> Result<Suite, String> {
        let f: SuiteFile = toml::from_str(text).map_err(|e| e.to_string().trim().to_string())?;
        if f.cases.is_empty() {
            return Err("the suite has no [[case]]".into());
        }
        let resolve = |p: &str| -> PathBuf {
            let p = Path::new(p);
            if p.is_absolute() {
                p.to_path_buf()
            } else {
                base.join(p)
            }
        };
        let default_perception = f.perception.clone().unwrap_or_else(|| "vlm".into());
        let mut cases = Vec::new();
        for (i, c) in f.cases.iter().enumerate() {
            let at = format!("case {} ('{}')", i + 1, c.name);
            if !valid_case_name(&c.name) {
                return Err(format!(
                    "{at}: a case name is 1 to 64 letters, digits, '_' or '-'"
                ));
            }
            if cases.iter().any(|k: &Case| k.name == c.name) {
                return Err(format!("{at}: the name is used by an earlier case"));
            }
            if c.instruction.trim().is_empty() {
                return Err(format!("{at}: the instruction is empty"));
            }
            let trials = c.trials.or(f.trials).unwrap_or(10);
            if trials == 0 || trials > 1_000_000 {
                return Err(format!("{at}: trials must be 1 to 1,000,000"));
            }
            let perception = c
                .perception
                .clone()
                .unwrap_or_else(|| default_perception.clone());
            check_perception(&perception).map_err(|e| format!("{at}: {e}"))?;
            let variations = f.variations.overlaid(&c.variations);
            variations
                .check()
                .map_err(|e| format!("{at}: variations: {e}"))?;
            let perception = match perception.strip_prefix("scripted:") {
                Some(file) => format!("scripted:{}", resolve(file).display()),
                None => perception,
            };
            cases.push(Case {
                name: c.name.clone(),
                scene: resolve(&c.scene),
                instruction: c.instruction.trim().to_string(),
                trials,
                criteria: c.criteria.as_deref().map(resolve),
                actions: c.actions.as_deref().map(resolve),
                perception,
                tree: c.tree.as_deref().map(resolve),
                feedback: c.feedback.or(f.feedback).unwrap_or(0),
                variations,
            });
        }
        Ok(Suite {
            name: f.name.unwrap_or_else(|| stem.to_string()),
            description: f.description.unwrap_or_default(),
            seed: f.seed.unwrap_or(1),
            cases,
        })
    }

    /// Reads a suite file.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn load(path: &Path) -> Result<Suite, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        let base = path.parent().unwrap_or(Path::new("."));
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "suite".into());
        Suite::from_toml_str(&text, base, &stem).map_err(|e| format!("{}: {e}", path.display()))
    }
}
