//! The self-contained HTML report (the paper's Table III per case and overall, 95% Wilson intervals,
//! failure classes, a bar chart in inline SVG, confusion matrices of visual checks, every misjudged check
//! with its image, per-trial thumbnails as data URLs), and the side-by-side text of `eval compare`.

use super::record::{FailureClass, RunInfo, TrialRecord};
use super::stats::{confusion, summaries, Rate, Summary};
use crate::model::base64_encode;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn pct(x: f64) -> String {
    format!("{:.0}%", x * 100.0)
}

fn data_url(bytes: &[u8]) -> String {
    format!("data:image/png;base64,{}", base64_encode(bytes))
}

fn table_iii(s: &Summary) -> String {
    let mut h = String::from(
        "<table><tr><th>Criterion</th><th>Success</th><th>Rate</th><th>95% CI (Wilson)</th></tr>",
    );
    let row = |name: &str, r: &Rate| {
        format!(
            "<tr><td>{}</td><td>{}/{}</td><td>{}</td><td>{}&ndash;{}</td></tr>",
            esc(name),
            r.k,
            r.n,
            pct(r.p()),
            pct(r.lo),
            pct(r.hi)
        )
    };
    for (name, r) in &s.criteria {
        h += &row(name, r);
    }
    h += &row("<b>All criteria</b>", &s.success)
        .replace("&lt;b&gt;", "<b>")
        .replace("&lt;/b&gt;", "</b>");
    h += "</table>";
    h
}

fn failures(s: &Summary) -> String {
    let mut h = String::from("<table><tr><th>Failure class</th><th>Trials</th></tr>");
    for f in FailureClass::ALL {
        let n = s.failures.get(&f).copied().unwrap_or(0);
        h += &format!("<tr><td>{}</td><td>{n}</td></tr>", f.label());
    }
    h += "</table>";
    h
}

/// A bar chart of the rates with their intervals, inline SVG.
fn chart(s: &Summary) -> String {
    let bars: Vec<(&str, &Rate)> = s
        .criteria
        .iter()
        .map(|(n, r)| (n.as_str(), r))
        .chain(std::iter::once(("All criteria", &s.success)))
        .collect();
    let (bw, gap, h, top, left) = (60.0, 44.0, 160.0, 10.0, 40.0);
    let width = left + bars.len() as f64 * (bw + gap) + gap;
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width:.0}\" height=\"{:.0}\" role=\"img\">",
        h + top + 60.0
    );
    for t in [0.0, 0.5, 1.0] {
        let y = top + h * (1.0 - t);
        svg += &format!(
            "<line x1=\"{left}\" x2=\"{width:.0}\" y1=\"{y:.1}\" y2=\"{y:.1}\" stroke=\"#ddd\"/><text x=\"{:.0}\" y=\"{:.1}\" font-size=\"10\" text-anchor=\"end\">{}</text>",
            left - 4.0,
            y + 3.0,
            pct(t)
        );
    }
    for (i, (name, r)) in bars.iter().enumerate() {
        let x = left + gap + i as f64 * (bw + gap);
        let y = top + h * (1.0 - r.p());
        svg += &format!(
            "<rect x=\"{x:.1}\" y=\"{y:.1}\" width=\"{bw}\" height=\"{:.1}\" fill=\"#4a7fb5\"><title>{}: {}</title></rect>",
            h * r.p(),
            esc(name),
            esc(&r.text())
        );
        let cx = x + bw / 2.0;
        let (ylo, yhi) = (top + h * (1.0 - r.lo), top + h * (1.0 - r.hi));
        svg += &format!(
            "<line x1=\"{cx:.1}\" x2=\"{cx:.1}\" y1=\"{ylo:.1}\" y2=\"{yhi:.1}\" stroke=\"#222\" stroke-width=\"1.5\"/>\
             <line x1=\"{:.1}\" x2=\"{:.1}\" y1=\"{ylo:.1}\" y2=\"{ylo:.1}\" stroke=\"#222\"/>\
             <line x1=\"{:.1}\" x2=\"{:.1}\" y1=\"{yhi:.1}\" y2=\"{yhi:.1}\" stroke=\"#222\"/>",
            cx - 8.0,
            cx + 8.0,
            cx - 8.0,
            cx + 8.0
        );
        let label: String = if name.chars().count() > 16 {
            name.chars().take(15).chain(std::iter::once('…')).collect()
        } else {
            name.to_string()
        };
        svg += &format!(
            "<text x=\"{cx:.1}\" y=\"{:.1}\" font-size=\"10\" text-anchor=\"middle\">{}</text><text x=\"{cx:.1}\" y=\"{:.1}\" font-size=\"10\" text-anchor=\"middle\">{}/{}</text>",
            top + h + 14.0,
            esc(&label),
            top + h + 28.0,
            r.k,
            r.n
        );
    }
    svg += "</svg>";
    svg
}

/// The report as one HTML file; `read(rel)` gives the bytes of a stored image (relative to the run folder).
pub fn html(
    info: &RunInfo,
    records: &[TrialRecord],
    read: &dyn Fn(&str) -> Option<Vec<u8>>,
) -> String {
    let sums = summaries(info, records);
    let mut h = String::new();
    h += "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>";
    h += &esc(&format!("bt-builder eval: {}", info.suite));
    h += "</title><style>body{font-family:sans-serif;margin:2em;max-width:75em}table{border-collapse:collapse;margin:0.5em 0 1em}td,th{border:1px solid #bbb;padding:3px 8px;text-align:left}th{background:#eee}.ok{color:#1a7f37}.bad{color:#b3261e}img{image-rendering:auto;border:1px solid #ccc}.case{margin-top:2em}</style></head><body>";
    h += &format!(
        "<h1>Evaluation: {}</h1><p>{}</p><p>Model: <code>{}</code> &middot; {} trial(s) &middot; {} model call(s) &middot; suite hash <code>{}</code></p>",
        esc(&info.suite),
        esc(&info.description),
        esc(&info.model),
        records.len(),
        records.iter().map(|r| r.model_calls).sum::<u64>(),
        esc(&info.suite_hash)
    );
    h += "<p>Rates are k/N with 95% Wilson score intervals. A failed trial is classed by the first that applies: no tree, verifier errors, perception misjudged, limit reached, physics failed.</p>";
    if let Some(all) = sums.last() {
        h += "<h2>Overall</h2>";
        h += &table_iii(all);
        h += &chart(all);
        h += &failures(all);
    }
    // Perception measured.
    let conf = confusion(records);
    h += "<h2>Perception: answers against ground truth</h2>";
    if conf.is_empty() {
        h += "<p>No visual checks were answered.</p>";
    } else {
        h += "<table><tr><th>Claim kind</th><th>said yes, true</th><th>said yes, false</th><th>said no, true</th><th>said no, false</th><th>accuracy</th><th>perception could not judge</th><th>truth could not judge</th></tr>";
        for (k, m) in &conf {
            let acc = Rate::new(m.correct(), m.scored());
            h += &format!(
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                esc(k),
                m.yes_yes,
                m.yes_no,
                m.no_yes,
                m.no_no,
                if m.scored() > 0 { acc.text() } else { "-".into() },
                m.answer_unknown,
                m.truth_unknown
            );
        }
        h += "</table>";
    }
    let misjudged: Vec<(&TrialRecord, &super::record::CheckRecord)> = records
        .iter()
        .flat_map(|r| {
            r.checks
                .iter()
                .filter(|c| c.misjudged())
                .map(move |c| (r, c))
        })
        .collect();
    h += &format!("<h3>Misjudged checks ({})</h3>", misjudged.len());
    if !misjudged.is_empty() {
        h += "<table><tr><th>Case</th><th>Trial</th><th>Question</th><th>Answer</th><th>Truth</th><th>Image</th></tr>";
        for (r, c) in &misjudged {
            let img = c
                .image
                .as_deref()
                .and_then(read)
                .map(|b| format!("<img width=\"256\" src=\"{}\">", data_url(&b)))
                .unwrap_or_else(|| "(no image: not a VLM answer)".into());
            h += &format!(
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:?}: {}</td><td>{:?}: {}</td><td>{img}</td></tr>",
                esc(&r.case),
                r.trial,
                esc(&c.question),
                c.answer,
                esc(&c.reason),
                c.truth,
                esc(&c.truth_reason)
            );
        }
        h += "</table>";
    }
    // Per case.
    for (c, s) in info.cases.iter().zip(&sums) {
        h += &format!(
            "<div class=\"case\"><h2>Case {}</h2><p>Scene <code>{}</code> &middot; perception <code>{}</code><br>Instruction: &ldquo;{}&rdquo;</p>",
            esc(&c.name),
            esc(&c.scene),
            esc(&c.perception),
            esc(&c.instruction)
        );
        h += &table_iii(s);
        h += &chart(s);
        h += &failures(s);
        h += "<details><summary>Trials</summary><table><tr><th>Trial</th><th>Seed</th><th>Valid BT</th>";
        for n in &c.criteria {
            h += &format!("<th>{}</th>", esc(n));
        }
        h += "<th>Failure</th><th>Ticks</th><th>Calls</th><th>Note</th><th>Visual checks</th></tr>";
        for r in records.iter().filter(|r| r.case == c.name) {
            h += &format!(
                "<tr><td>{}</td><td>{}</td><td>{}</td>",
                r.trial,
                r.seed,
                if r.valid_tree {
                    "<span class=ok>yes</span>"
                } else {
                    "<span class=bad>no</span>"
                }
            );
            for n in &c.criteria {
                h += match r.criteria.get(n) {
                    Some(true) => "<td class=ok>yes</td>",
                    Some(false) => "<td class=bad>no</td>",
                    None => "<td></td>",
                };
            }
            let mut thumbs = String::new();
            for ch in &r.checks {
                let title = format!(
                    "{}: said {:?}, truth {:?}",
                    ch.question, ch.answer, ch.truth
                );
                match ch.thumbnail.as_deref().and_then(read) {
                    Some(b) => {
                        thumbs += &format!(
                            "<img title=\"{}\" src=\"{}\"{}> ",
                            esc(&title),
                            data_url(&b),
                            if ch.misjudged() {
                                " style=\"border:2px solid #b3261e\""
                            } else {
                                ""
                            }
                        )
                    }
                    None => {
                        thumbs += &format!(
                            "<span title=\"{}\" class=\"{}\">&#9679;</span>",
                            esc(&title),
                            if ch.misjudged() { "bad" } else { "ok" }
                        )
                    }
                }
            }
            h += &format!(
                "<td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{thumbs}</td></tr>",
                r.failure.map(|f| f.label()).unwrap_or(""),
                r.ticks,
                r.model_calls,
                esc(r.note.as_deref().unwrap_or(""))
            );
        }
        h += "</table></details></div>";
    }
    h += "</body></html>\n";
    h
}

/// Two runs side by side per case and criterion; `*` marks rates whose 95% intervals do not overlap.
/// Returns the text and how many such differences there are.
pub fn compare(
    a: (&RunInfo, &[TrialRecord]),
    b: (&RunInfo, &[TrialRecord]),
    names: (&str, &str),
) -> (String, usize) {
    let sa = summaries(a.0, a.1);
    let sb = summaries(b.0, b.1);
    let mut rows: Vec<[String; 4]> = vec![[
        "case / criterion".into(),
        names.0.into(),
        names.1.into(),
        String::new(),
    ]];
    let mut differ = 0;
    let mut cases: Vec<&str> = sa.iter().map(|s| s.name.as_str()).collect();
    for s in &sb {
        if !cases.contains(&s.name.as_str()) {
            cases.insert(cases.len().saturating_sub(1), s.name.as_str());
        }
    }
    for case in cases {
        let x = sa.iter().find(|s| s.name == case);
        let y = sb.iter().find(|s| s.name == case);
        let mut crit: Vec<String> = Vec::new();
        for s in [x, y].into_iter().flatten() {
            for (n, _) in &s.criteria {
                if !crit.contains(n) {
                    crit.push(n.clone());
                }
            }
        }
        crit.push("All criteria".into());
        let get = |s: Option<&Summary>, n: &str| -> Option<Rate> {
            let s = s?;
            if n == "All criteria" {
                return Some(s.success);
            }
            s.criteria.iter().find(|(m, _)| m == n).map(|(_, r)| *r)
        };
        for n in crit {
            let (ra, rb) = (get(x, &n), get(y, &n));
            let mark = match (ra, rb) {
                (Some(p), Some(q)) if p.differs(&q) => {
                    differ += 1;
                    "*"
                }
                _ => "",
            };
            let t = |r: Option<Rate>| r.map(|r| r.text()).unwrap_or_else(|| "-".into());
            rows.push([format!("{case} / {n}"), t(ra), t(rb), mark.into()]);
        }
    }
    let w: Vec<usize> = (0..4)
        .map(|c| rows.iter().map(|r| r[c].chars().count()).max().unwrap_or(0))
        .collect();
    let mut out = String::new();
    for r in &rows {
        let line = format!(
            "{:<a$}  {:<b$}  {:<c$}  {}",
            r[0],
            r[1],
            r[2],
            r[3],
            a = w[0],
            b = w[1],
            c = w[2]
        );
        out += line.trim_end();
        out.push('\n');
    }
    out += &format!("\n{differ} difference(s) whose 95% intervals do not overlap (marked *)\n");
    (out, differ)
}
