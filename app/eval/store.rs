//! The run folder: `run.json`, one file per finished trial under `trials/<case>/` (written atomically as
//! each trial ends), check images under `images/`, and the outputs made from them: `results.json`,
//! `results.csv`, `report.html`. `merge` combines the folders of several shards.

use super::record::{RunInfo, TrialRecord};
use crate::exec::text_hash;
use crate::scene::write_atomic;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The file stem a trial is stored under: trial number and the hash of its key.
pub fn trial_stem(r: &TrialRecord) -> String {
    format!("{:06}-{}", r.trial, &text_hash(&r.key())[..12])
}

fn trial_path(dir: &Path, r: &TrialRecord) -> PathBuf {
    dir.join("trials")
        .join(&r.case)
        .join(format!("{}.json", trial_stem(r)))
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), String> {
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent)
            .map_err(|e| format!("{}: cannot create: {e}", parent.display()))?;
    }
    write_atomic(path, bytes).map_err(|e| format!("{}: cannot write: {e}", path.display()))
}

/// Stores a finished trial (atomically: a killed run never leaves half a record).
pub fn save_trial(dir: &Path, r: &TrialRecord) -> Result<(), String> {
    let text = serde_json::to_string(r).map_err(|e| e.to_string())?;
    write(&trial_path(dir, r), text.as_bytes())
}

/// Every stored trial of a run folder (unreadable files are reported, not skipped silently).
pub fn load_trials(dir: &Path) -> Result<Vec<TrialRecord>, String> {
    let root = dir.join("trials");
    let mut out = Vec::new();
    let Ok(cases) = std::fs::read_dir(&root) else {
        return Ok(out);
    };
    let mut files = Vec::new();
    for c in cases.flatten() {
        if let Ok(entries) = std::fs::read_dir(c.path()) {
            for e in entries.flatten() {
                let p = e.path();
                if p.extension().is_some_and(|x| x == "json") {
                    files.push(p);
                }
            }
        }
    }
    files.sort();
    for p in files {
        let text = std::fs::read_to_string(&p)
            .map_err(|e| format!("{}: cannot read: {e}", p.display()))?;
        let r: TrialRecord = serde_json::from_str(&text)
            .map_err(|e| format!("{}: not a trial record: {e}", p.display()))?;
        out.push(r);
    }
    Ok(out)
}

/// Writes `run.json`.
pub fn save_info(dir: &Path, info: &RunInfo) -> Result<(), String> {
    let text = serde_json::to_string_pretty(info).map_err(|e| e.to_string())? + "\n";
    write(&dir.join("run.json"), text.as_bytes())
}

/// Reads `run.json`.
pub fn load_info(dir: &Path) -> Result<RunInfo, String> {
    let p = dir.join("run.json");
    let text = std::fs::read_to_string(&p).map_err(|e| {
        format!(
            "{}: cannot read: {e} (is {} a bt-builder eval folder?)",
            p.display(),
            dir.display()
        )
    })?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))
}

/// Stores a check's image and a quarter-size thumbnail; returns their paths relative to `dir`.
pub fn save_check_image(
    dir: &Path,
    stem: &str,
    n: usize,
    png: &[u8],
) -> Result<(String, Option<String>), String> {
    let rel = format!("images/{stem}-{n}.png");
    write(&dir.join(&rel), png)?;
    let thumb = thumbnail(png, 4).map(|t| {
        let rel = format!("images/{stem}-{n}.thumb.png");
        write(&dir.join(&rel), &t).map(|_| rel)
    });
    let thumb = match thumb {
        Some(Ok(r)) => Some(r),
        Some(Err(e)) => return Err(e),
        None => None,
    };
    Ok((rel, thumb))
}

/// A PNG scaled down by `factor` (box filter), or `None` when it cannot be decoded.
pub fn thumbnail(png_bytes: &[u8], factor: usize) -> Option<Vec<u8>> {
    let mut decoder = png::Decoder::new(std::io::Cursor::new(png_bytes));
    decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = decoder.read_info().ok()?;
    let mut buf = vec![0; reader.output_buffer_size()?];
    let info = reader.next_frame(&mut buf).ok()?;
    let ch = match info.color_type {
        png::ColorType::Rgba => 4,
        png::ColorType::Rgb => 3,
        _ => return None,
    };
    let (w, h) = (info.width as usize, info.height as usize);
    let (tw, th) = ((w / factor).max(1), (h / factor).max(1));
    let mut out = vec![0u8; tw * th * 4];
    for y in 0..th {
        for x in 0..tw {
            let mut acc = [0u32; 4];
            let mut n = 0;
            for dy in 0..factor {
                for dx in 0..factor {
                    let (sx, sy) = (x * factor + dx, y * factor + dy);
                    if sx < w && sy < h {
                        let i = (sy * w + sx) * ch;
                        for c in 0..ch {
                            acc[c] += buf[i + c] as u32;
                        }
                        if ch == 3 {
                            acc[3] += 255;
                        }
                        n += 1;
                    }
                }
            }
            let o = (y * tw + x) * 4;
            for c in 0..4 {
                out[o + c] = (acc[c] / n.max(1)) as u8;
            }
        }
    }
    crate::render::encode_png(tw as u32, th as u32, &out).ok()
}

/// The results as CSV: one row per trial, criteria as 0/1 columns in the run's order.
pub fn results_csv(info: &RunInfo, records: &[TrialRecord]) -> String {
    let mut names: Vec<String> = Vec::new();
    for c in &info.cases {
        for n in &c.criteria {
            if !names.contains(n) {
                names.push(n.clone());
            }
        }
    }
    let q = |s: &str| {
        if s.contains([',', '"', '\n']) {
            format!("\"{}\"", s.replace('"', "\"\""))
        } else {
            s.to_string()
        }
    };
    let mut head = vec![
        "case",
        "trial",
        "seed",
        "model",
        "perception",
        "valid_tree",
        "success",
        "failure",
        "ticks",
        "sim_time",
        "model_calls",
        "tokens",
    ]
    .into_iter()
    .map(String::from)
    .collect::<Vec<_>>();
    head.extend(names.iter().map(|n| q(n)));
    let mut out = head.join(",") + "\n";
    for r in records {
        let mut row = vec![
            q(&r.case),
            r.trial.to_string(),
            r.seed.to_string(),
            q(&r.model),
            q(&r.perception),
            (r.valid_tree as u8).to_string(),
            (r.success as u8).to_string(),
            r.failure.map(|f| f.key()).unwrap_or("").to_string(),
            r.ticks.to_string(),
            format!("{:.1}", r.sim_time),
            r.model_calls.to_string(),
            r.tokens.map(|t| t.to_string()).unwrap_or_default(),
        ];
        row.extend(names.iter().map(|n| match r.criteria.get(n) {
            Some(true) => "1".to_string(),
            Some(false) => "0".to_string(),
            None => String::new(),
        }));
        out += &row.join(",");
        out.push('\n');
    }
    out
}

/// `results.json`: the run's description and one row per trial.
pub fn results_json(info: &RunInfo, records: &[TrialRecord]) -> String {
    let v = serde_json::json!({
        "suite": info.suite,
        "model": info.model,
        "suite_hash": info.suite_hash,
        "cases": info.cases,
        "trials": records.iter().map(TrialRecord::to_result_json).collect::<Vec<_>>(),
    });
    serde_json::to_string_pretty(&v).unwrap_or_default() + "\n"
}

/// Writes `results.json`, `results.csv` and `report.html` into `dir`.
pub fn write_outputs(dir: &Path, info: &RunInfo, records: &[TrialRecord]) -> Result<(), String> {
    write(
        &dir.join("results.json"),
        results_json(info, records).as_bytes(),
    )?;
    write(
        &dir.join("results.csv"),
        results_csv(info, records).as_bytes(),
    )?;
    let html = super::report::html(info, records, &|rel: &str| {
        std::fs::read(dir.join(rel)).ok()
    });
    write(&dir.join("report.html"), html.as_bytes())
}

/// Reads `results.json` of a finished run: its description and rows, for `compare`.
pub fn load_results(dir: &Path) -> Result<(RunInfo, Vec<TrialRecord>), String> {
    let info = load_info(dir)?;
    let mut recs = load_trials(dir)?;
    let wanted: std::collections::HashSet<&str> =
        info.cases.iter().map(|c| c.name.as_str()).collect();
    recs.retain(|r| wanted.contains(r.case.as_str()));
    sort_records(&info, &mut recs);
    Ok((info, recs))
}

/// Sorts records in the run's case order, then by trial.
pub fn sort_records(info: &RunInfo, recs: &mut [TrialRecord]) {
    let pos: BTreeMap<&str, usize> = info
        .cases
        .iter()
        .enumerate()
        .map(|(i, c)| (c.name.as_str(), i))
        .collect();
    recs.sort_by(|a, b| {
        (pos.get(a.case.as_str()), a.trial, a.seed).cmp(&(
            pos.get(b.case.as_str()),
            b.trial,
            b.seed,
        ))
    });
}

/// Combines shard folders into `out`: the same trials, images, results and report as one run.
/// Refuses folders of different suites or models (their `suite_hash` differs).
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<(RunInfo, Vec<TrialRecord>), String> {
    let first = dirs.first().ok_or("merge needs at least one run folder")?;
    let info = load_info(first)?;
    let mut by_key: BTreeMap<String, TrialRecord> = BTreeMap::new();
    for d in dirs {
        let i = load_info(d)?;
        if i.suite_hash != info.suite_hash {
            return Err(format!(
                "{} is a run of another suite or model than {} (suite hash {} vs {}): not merged",
                d.display(),
                first.display(),
                i.suite_hash,
                info.suite_hash
            ));
        }
        for r in load_trials(d)? {
            for c in &r.checks {
                for rel in c.image.iter().chain(c.thumbnail.iter()) {
                    let src = d.join(rel);
                    let dst = out.join(rel);
                    if src != dst {
                        let bytes = std::fs::read(&src)
                            .map_err(|e| format!("{}: cannot read: {e}", src.display()))?;
                        write(&dst, &bytes)?;
                    }
                }
            }
            by_key.insert(r.key(), r);
        }
    }
    std::fs::create_dir_all(out).map_err(|e| format!("{}: cannot create: {e}", out.display()))?;
    save_info(out, &info)?;
    let mut recs: Vec<TrialRecord> = by_key.into_values().collect();
    for r in &recs {
        save_trial(out, r)?;
    }
    sort_records(&info, &mut recs);
    write_outputs(out, &info, &recs)?;
    Ok((info, recs))
}
