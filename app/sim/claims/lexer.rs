//! Words of a claim: lower case, contractions spelled out (`isn't` -> `is not`, `robot's` -> `robot 's`),
//! underscores and hyphens as spaces, punctuation dropped, so `The cup isn't empty.` and
//! `the cup is not empty` read the same.

/// The possessive marker a word like `robot's` leaves behind, kept so `the robot's hand` stays one phrase.
pub const POSSESSIVE: &str = "'s";

/// Splits `text` into words (see the module comment).
pub fn words(text: &str) -> Vec<String> {
    let lower = text
        .to_lowercase()
        .replace(['\u{2019}', '\u{2018}', '`', '\u{b4}'], "'");
    let mut out = Vec::new();
    for raw in lower.split(|c: char| !(c.is_alphanumeric() || c == '\'')) {
        let w = raw.trim_matches('\'');
        if w.is_empty() {
            continue;
        }
        push_word(w, &mut out);
    }
    out
}

fn push_word(w: &str, out: &mut Vec<String>) {
    let whole = |out: &mut Vec<String>, s: &[&str]| out.extend(s.iter().map(|x| x.to_string()));
    match w {
        "can't" | "cannot" => return whole(out, &["can", "not"]),
        "won't" => return whole(out, &["will", "not"]),
        "ain't" => return whole(out, &["is", "not"]),
        "shan't" => return whole(out, &["shall", "not"]),
        _ => {}
    }
    if let Some(stem) = w.strip_suffix("n't") {
        if !stem.is_empty() {
            out.push(stem.to_string());
            out.push("not".into());
            return;
        }
    }
    if let Some(stem) = w.strip_suffix("'s") {
        if !stem.is_empty() {
            out.push(stem.to_string());
            // `there's`, `it's`, `that's`: the verb; otherwise a possessive.
            if matches!(stem, "there" | "it" | "that" | "here" | "what" | "who") {
                out.push("is".into());
            } else {
                out.push(POSSESSIVE.into());
            }
            return;
        }
    }
    for (suffix, full) in [
        ("'re", "are"),
        ("'ve", "have"),
        ("'ll", "will"),
        ("'d", "would"),
    ] {
        if let Some(stem) = w.strip_suffix(suffix) {
            if !stem.is_empty() {
                out.push(stem.to_string());
                out.push(full.into());
                return;
            }
        }
    }
    // A plural possessive (`cups'`) or a stray apostrophe inside a word.
    let cleaned: String = w.chars().filter(|c| *c != '\'').collect();
    if !cleaned.is_empty() {
        out.push(cleaned);
    }
}

#[cfg(test)]
mod tests {
    use super::words;

    #[test]
    fn contractions_punctuation_and_case() {
        assert_eq!(
            words("The cup isn't empty."),
            ["the", "cup", "is", "not", "empty"]
        );
        assert_eq!(
            words("The robot's gripper holds cup_1!"),
            ["the", "robot", "'s", "gripper", "holds", "cup", "1"]
        );
        assert_eq!(
            words("There's no coffee-stained cup"),
            ["there", "is", "no", "coffee", "stained", "cup"]
        );
        assert_eq!(
            words("  \u{201c}Cups\u{2019} handles\u{201d} "),
            ["cups", "handles"]
        );
        assert_eq!(words("It can't be"), ["it", "can", "not", "be"]);
    }
}
