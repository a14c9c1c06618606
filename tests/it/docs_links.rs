//! The manual holds together: every relative link in README.md and docs/
//! names a file that exists (and a heading in it, for `#anchor` links), the
//! README stays a five-minute read, and no text points outside the
//! repository or speaks of how it was made.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The manual's pages: README.md, calibration/README.md and docs/**/*.md.
fn pages() -> Vec<PathBuf> {
    let mut out = vec![
        root().join("README.md"),
        root().join("calibration/README.md"),
    ];
    let mut stack = vec![root().join("docs")];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "md") {
                out.push(p);
            }
        }
    }
    out
}

/// GitHub's anchor of a heading: lower case, spaces to '-', punctuation
/// other than '-' and '_' dropped.
fn anchor(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
            _ => None,
        })
        .collect()
}

/// The links `[text](target)` of a page outside code blocks.
fn links(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut fenced = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
        }
        if fenced {
            continue;
        }
        let mut rest = line;
        while let Some(i) = rest.find("](") {
            let after = &rest[i + 2..];
            let Some(j) = after.find(')') else { break };
            out.push(after[..j].to_string());
            rest = &after[j..];
        }
    }
    out
}

#[test]
fn every_link_of_the_manual_leads_somewhere() {
    let mut broken = Vec::new();
    for page in pages() {
        let text = std::fs::read_to_string(&page).unwrap();
        for link in links(&text) {
            if link.starts_with("http") || link.starts_with("mailto:") {
                continue;
            }
            let (file, hash) = link.split_once('#').unwrap_or((&link, ""));
            let target = if file.is_empty() {
                page.clone()
            } else {
                page.parent().unwrap().join(file)
            };
            if !target.exists() {
                broken.push(format!("{}: {link}", page.display()));
                continue;
            }
            if !hash.is_empty() && target.is_file() {
                let t = std::fs::read_to_string(&target).unwrap_or_default();
                let found = t
                    .lines()
                    .filter_map(|l| l.strip_prefix('#'))
                    .any(|h| anchor(h.trim_start_matches('#')) == hash);
                if !found {
                    broken.push(format!("{}: {link} (no such heading)", page.display()));
                }
            }
        }
    }
    assert!(broken.is_empty(), "broken links: {broken:#?}");
}

#[test]
fn the_readme_is_short_and_the_tree_stands_alone() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let lines = readme.lines().count();
    assert!(lines <= 250, "README.md has {lines} lines");
    assert!(readme.contains("eight steps"));
    // The tracked text: docs, code, scripts, data descriptions.
    let out = std::process::Command::new("git")
        .args(["ls-files"])
        .current_dir(root())
        .output()
        .unwrap();
    let files = String::from_utf8(out.stdout).unwrap();
    let mut bad = Vec::new();
    for f in files.lines() {
        let p = Path::new(f);
        let text_like = ["md", "rs", "sh", "toml", "cff", "csv", "yml", "txt"];
        if !p
            .extension()
            .is_some_and(|e| text_like.contains(&e.to_str().unwrap_or("")))
        {
            continue;
        }
        let Ok(t) = std::fs::read_to_string(root().join(p)) else {
            continue;
        };
        // This file names what it looks for.
        if f.ends_with("docs_links.rs") {
            continue;
        }
        for word in ["../shared", "RIG.md", "MODEL.md", "NOTES.md"] {
            if t.contains(word) {
                bad.push(format!("{f}: {word}"));
            }
        }
        if t.to_lowercase()
            .split(|c: char| !c.is_alphanumeric())
            .any(|w| w == "session" || w == "sessions")
        {
            bad.push(format!("{f}: the word 'session'"));
        }
    }
    assert!(bad.is_empty(), "{bad:#?}");
}
