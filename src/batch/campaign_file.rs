//! The campaign file (`campaign.toml`): a campaign in any layout, one
//! `[[run]]` table per video with its design, trial and any free metadata
//! (date, operator, prototype, ...), which every table of the campaign
//! carries. Paths are relative to the file (docs/guide/batch.md).

use super::campaign::{drop_duplicates, Layout};
use crate::error::{Error, Result};
use crate::params::{RunId, RunParams};
use crate::pipeline::RunSpec;
use crate::places::{CampaignDir, LogKind, SetupFile};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The keys of the file's top level.
const TOP: [&str; 6] = ["rig", "calibration", "frames", "stills", "handheld", "run"];
/// The keys a `[[run]]` table gives meaning to; any other is metadata.
const RUN: [&str; 5] = ["video", "params", "voltage", "trial", "name"];

/// Reads a campaign file into its layout.
pub(super) fn read(path: &Path) -> Result<Layout> {
    let text = crate::io::read_input_text(path).map_err(|e| e.into_kind(Error::campaign))?;
    let bad = |what: String| Error::campaign(path, what);
    let table: toml::Table =
        toml::from_str(&text).map_err(|e| bad(format!("not a campaign file (TOML): {e}")))?;
    if let Some(k) = table.keys().find(|k| !TOP.contains(&k.as_str())) {
        return Err(bad(format!(
            "unknown key '{k}' at the top (the keys are {}; per-run metadata goes in a [[run]] table)",
            TOP.join(", ")
        )));
    }
    let base = path.parent().unwrap_or(Path::new("."));
    let file_key = |key: &str| -> Result<Option<PathBuf>> {
        match table.get(key) {
            None => Ok(None),
            Some(toml::Value::String(s)) => Ok(Some(base.join(s))),
            Some(_) => Err(bad(format!("{key}: expected a path (a string)"))),
        }
    };
    let runs = match table.get("run") {
        Some(toml::Value::Array(a)) => a.as_slice(),
        None => &[],
        Some(_) => return Err(bad("run: expected [[run]] tables".into())),
    };
    let mut jobs: Vec<RunSpec> = Vec::new();
    let mut problems = Vec::new();
    for (i, r) in runs.iter().enumerate() {
        let toml::Value::Table(r) = r else {
            return Err(bad(format!("run[{i}]: expected a [[run]] table")));
        };
        jobs.push(run_entry(r, base, &jobs).map_err(|e| bad(format!("run[{i}]: {e}")))?);
    }
    let place = format!("{} (give each run a name = \"...\")", path.display());
    drop_duplicates(&mut jobs, &mut problems, &place);
    if runs.is_empty() {
        return Err(bad(
            "no [[run]] tables: nothing to process (each needs video = \"...\", and params = \"a15c18t135\" unless the video's name says it)".into(),
        ));
    }
    let or =
        |key: &str, default: PathBuf| -> Result<PathBuf> { Ok(file_key(key)?.unwrap_or(default)) };
    let folder = CampaignDir::new(base);
    Ok(Layout {
        jobs,
        problems,
        notes: Vec::new(),
        rig: or("rig", folder.plain_setup_file(SetupFile::Rig))?,
        // The folder's own camera file (README's step 5) when the file
        // names none.
        calibration: match file_key("calibration")? {
            Some(c) => Some(c),
            None => {
                Some(folder.plain_setup_file(SetupFile::Camera)).filter(|c| crate::io::present(c))
            }
        },
        frames: match file_key("stills")? {
            Some(s) => s,
            None => or("frames", folder.plain_frames())?,
        },
        handheld: or("handheld", folder.plain_handheld())?,
        compliance: Vec::new(),
    })
}

/// One `[[run]]` table: its video, design, trial, name and metadata. A
/// trial not given is counted per design in the order listed (or read
/// from a video name such as `a15c18t135_2.mp4`).
fn run_entry(r: &toml::Table, base: &Path, earlier: &[RunSpec]) -> Result<RunSpec> {
    let text = |key: &str| -> Result<Option<String>> {
        match r.get(key) {
            None => Ok(None),
            Some(toml::Value::String(s)) => Ok(Some(s.clone())),
            Some(_) => Err(Error::invalid(key, "expected a string")),
        }
    };
    let video = base.join(
        text("video")?.ok_or_else(|| Error::invalid("video", "missing: the run's video file"))?,
    );
    let from_name = RunId::from_file_name(&video);
    let design: Option<RunParams> = match text("params")? {
        Some(p) if !p.is_empty() => Some(RunParams::parse(&p)?),
        _ => from_name.map(|id| id.params),
    };
    let trial = match r.get("trial") {
        None => match (from_name, design) {
            (Some(id), Some(d)) if id.params == d => id.trial,
            _ => {
                1 + earlier
                    .iter()
                    .filter(|j| j.design.is_some() && j.design == design)
                    .count() as u32
            }
        },
        Some(toml::Value::Integer(k)) if (1..=100_000).contains(k) => *k as u32,
        Some(_) => return Err(Error::invalid("trial", "expected a whole number from 1")),
    };
    let name = match text("name")? {
        Some(n) => n,
        None => match from_name {
            Some(id) if Some(id.params) == design => RunId { trial, ..id }.name(),
            _ => crate::params::run_name(&video)?,
        },
    };
    if !crate::params::names_a_folder(&name) {
        return Err(Error::invalid(
            "name",
            format!("'{name}' cannot name a results folder"),
        ));
    }
    Ok(RunSpec {
        name,
        design,
        trial,
        meta: metadata(r)?,
        // Where the file says, else in the campaign's own voltage/.
        voltage: match text("voltage")? {
            Some(v) => Some(base.join(v)),
            None => CampaignDir::new(base).log_of(
                LogKind::Voltage,
                &video,
                from_name.map(|id| id.name()).as_deref(),
            ),
        },
        video: crate::io::Opened::file(&video),
    })
}

/// The run's metadata: every key the run table gives no meaning to, of
/// its TOML type (a date as text). A key a letter or two from a known key is taken for a typing
/// error; a key that is a column of the campaign table is refused.
fn metadata(r: &toml::Table) -> Result<crate::summary::Metadata> {
    let mut meta = BTreeMap::new();
    for (k, v) in r.iter().filter(|(k, _)| !RUN.contains(&k.as_str())) {
        // One letter off a short key, two off a long one (`voltag`).
        let near = |known: &&&str| edits(k, known) <= if known.len() > 5 { 2 } else { 1 };
        if let Some(known) = RUN.iter().find(near) {
            return Err(Error::invalid(
                k.as_str(),
                format!("unknown key: did you mean '{known}'? (other keys are metadata)"),
            ));
        }
        if crate::summary::columns().iter().any(|c| c.name == k) {
            return Err(Error::invalid(
                k.as_str(),
                "is a column of the campaign table; name the metadata otherwise",
            ));
        }
        use serde_json::Value;
        let value = match v {
            toml::Value::String(s) => Value::String(s.clone()),
            toml::Value::Datetime(d) => Value::String(d.to_string()),
            toml::Value::Integer(n) => Value::from(*n),
            // inf and nan have no JSON number: kept as their TOML text.
            toml::Value::Float(x) => serde_json::Number::from_f64(*x)
                .map_or_else(|| Value::String(v.to_string()), Value::Number),
            toml::Value::Boolean(b) => Value::Bool(*b),
            _ => {
                return Err(Error::invalid(
                    k.as_str(),
                    "metadata is a string, number, boolean or date, not a list or table",
                ))
            }
        };
        meta.insert(k.clone(), value);
    }
    Ok(meta)
}

/// The edit distance between two short names (Levenshtein).
fn edits(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != *cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layout_of(text: &str) -> Result<Layout> {
        let dir = std::env::temp_dir().join(format!("campaign-file-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join(format!("c{}.toml", text.len()));
        std::fs::write(&f, text).unwrap();
        read(&f)
    }

    #[test]
    fn trials_designs_names_and_metadata() {
        let l = layout_of(
            r#"
            [[run]]
            video = "trial3.mp4"
            params = "a15c18t135"
            date = 2026-12-01
            operator = "jk"
            [[run]]
            video = "trial4.mp4"
            params = "a15c18t135"
            temperature_C = 22.5
            [[run]]
            video = "mystery.mp4"
            [[run]]
            video = "a18c30t150_2.mp4"
            "#,
        )
        .unwrap();
        let j = &l.jobs;
        assert_eq!(j.len(), 4, "{:?}", l.problems);
        assert_eq!((j[0].name.as_str(), j[0].trial), ("trial3", 1));
        assert_eq!((j[1].name.as_str(), j[1].trial), ("trial4", 2));
        assert_eq!(j[0].meta["date"], "2026-12-01");
        assert_eq!(j[1].meta["temperature_C"], 22.5);
        assert!(j[2].design.is_none() && j[2].name == "mystery");
        assert_eq!((j[3].name.as_str(), j[3].trial), ("a18c30t150-r2", 2));
    }

    #[test]
    fn typing_errors_and_clashes_are_named() {
        let e = layout_of("[[run]]\nvideo = \"a.mp4\"\nvoltag = \"v.csv\"\n").unwrap_err();
        assert!(e.to_string().contains("did you mean 'voltage'"), "{e}");
        let e = layout_of("[[run]]\nvideo = \"a.mp4\"\nclass = \"x\"\n").unwrap_err();
        assert!(e.to_string().contains("column"), "{e}");
        let e = layout_of("[[run]]\nvideo = \"a.mp4\"\n[[run]]\nvideo = \"b/a.mp4\"\n").unwrap();
        assert!(e.jobs.is_empty() && e.problems[0].contains("run a appears more than once"));
        assert_eq!(edits("voltag", "voltage"), 1);
    }
}
