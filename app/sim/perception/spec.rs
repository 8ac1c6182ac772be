//! The one place where a perception named by the user becomes an evaluator: the CLI's `--perception`,
//! the app's menu and the browser handle all go through [`PerceptionSpec`].

use super::{Deferred, GroundTruth, Misjudging, Perception, Scripted};
use crate::scene::Environment;
use std::fmt;

/// Mixed into a trial's seed for perception's random draws, so they differ from the executor's.
pub const PERCEPTION_SEED: u64 = 0x5eed_cafe;

/// Who answers visual checks.
#[derive(Debug, Clone, PartialEq)]
pub enum PerceptionSpec {
    /// `truth`: the simulator's ground truth.
    Truth,
    /// `misjudge:P`: ground truth that takes the stain of an empty cup for liquid with probability P.
    Misjudge(f64),
    /// `scripted:FILE`: answers from a JSON file (see [`Scripted`]).
    Scripted {
        /// The file named.
        file: String,
        /// Its answers.
        script: Scripted,
    },
    /// `vlm`: a vision-language model answers from the head-camera image; the model's name, when known,
    /// labels the evaluator (`vlm:gpt-4o`).
    Vlm(Option<String>),
    /// `ask`: a person answers each visual check (Yes / No in the app, y/n in the terminal).
    Ask,
}

impl PerceptionSpec {
    /// Reads `truth`, `misjudge:P` (0 <= P <= 1), `scripted:FILE` (the file is read here), `vlm` or `ask`.
    pub fn parse(spec: &str) -> Result<PerceptionSpec, String> {
        let s = spec.trim();
        match s {
            "truth" | "ground-truth" => return Ok(PerceptionSpec::Truth),
            "vlm" => return Ok(PerceptionSpec::Vlm(None)),
            "ask" | "person" => return Ok(PerceptionSpec::Ask),
            _ => {}
        }
        if let Some(rate) = s.strip_prefix("misjudge:") {
            return match rate.trim().parse::<f64>() {
                Ok(r) if (0.0..=1.0).contains(&r) => Ok(PerceptionSpec::Misjudge(r)),
                _ => Err(format!(
                    "perception \"{s}\": misjudge:<rate> needs a probability between 0 and 1"
                )),
            };
        }
        if let Some(file) = s.strip_prefix("scripted:") {
            let text =
                std::fs::read_to_string(file).map_err(|e| format!("{file}: cannot read: {e}"))?;
            let script = Scripted::from_json_str(&text).map_err(|e| format!("{file}: {e}"))?;
            return Ok(PerceptionSpec::Scripted {
                file: file.to_string(),
                script,
            });
        }
        Err(format!(
            "unknown perception \"{s}\": use truth, misjudge:<0..1>, scripted:FILE, vlm or ask"
        ))
    }

    /// Applies the CLI's separate `--misjudge` rate: ground truth with a rate above 0 misjudges; any other
    /// perception with a rate is an error.
    pub fn with_misjudge(self, rate: f64) -> Result<PerceptionSpec, String> {
        if !(0.0..=1.0).contains(&rate) {
            return Err("--misjudge must be a probability between 0 and 1".into());
        }
        match self {
            _ if rate == 0.0 => Ok(self),
            PerceptionSpec::Truth => Ok(PerceptionSpec::Misjudge(rate)),
            _ => Err("--misjudge applies to the ground-truth perception only".into()),
        }
    }

    /// Whether the answers come from outside the run (a model or a person): the caller answers the
    /// waiting question ([`super::Perception::pending`]).
    pub fn is_outside(&self) -> bool {
        matches!(self, PerceptionSpec::Vlm(_) | PerceptionSpec::Ask)
    }

    /// The evaluator for one run in the scene `env`; `seed` is the run's seed.
    pub fn build(&self, env: &Environment, seed: u64) -> Box<dyn Perception> {
        match self {
            PerceptionSpec::Truth => Box::new(GroundTruth::for_scene(env)),
            PerceptionSpec::Misjudge(rate) => {
                Box::new(Misjudging::for_scene(*rate, seed ^ PERCEPTION_SEED, env))
            }
            PerceptionSpec::Scripted { script, .. } => Box::new(script.clone()),
            PerceptionSpec::Vlm(None) => Box::new(Deferred::new("vlm")),
            PerceptionSpec::Vlm(Some(model)) => Box::new(Deferred::new(format!("vlm:{model}"))),
            PerceptionSpec::Ask => Box::new(Deferred::new(PERSON)),
        }
    }
}

/// Who answered, in traces, when a person did.
pub const PERSON: &str = "person";

impl fmt::Display for PerceptionSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PerceptionSpec::Truth => f.write_str("truth"),
            PerceptionSpec::Misjudge(r) => write!(f, "misjudge:{r}"),
            PerceptionSpec::Scripted { file, .. } => write!(f, "scripted:{file}"),
            PerceptionSpec::Vlm(_) => f.write_str("vlm"),
            PerceptionSpec::Ask => f.write_str("ask"),
        }
    }
}
