//! The shape of `src/` holds by construction: every module uses only
//! modules of lower layers (docs/development.md), the production modules
//! never use the synthetic rig (`synth`) or the bench, no two files of one
//! module use each other, the CLI only parses and prints (no tables, no
//! OpenCV, no threads), and no function is longer than 80 lines.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The layers, lowest first; a module may use only lower layers.
const LAYERS: &[&[&str]] = &[
    &["error"],
    &["io"],
    &["params", "places", "protocol", "rig", "camera", "signal"],
    &["source", "model"],
    &["calibration", "detection", "kinematics"],
    &["tracking", "cycles"],
    &["summary", "compliance", "selfsense"],
    &["report"],
    &["pipeline", "live"],
    &["batch"],
    // Tooling: the synthetic rig and the bench, above everything they test.
    &["synth"],
    &["bench"],
];

fn layer(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().map(|x| x == "rs").unwrap_or(false) {
            out.push(p);
        }
    }
}

/// The names a file reaches through `prefix` (`crate::` or `super::`):
/// the first path segment of each, braces expanded.
fn reached(text: &str, prefix: &str) -> BTreeSet<String> {
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect()
    };
    let mut out = BTreeSet::new();
    for (i, _) in text.match_indices(prefix) {
        let before = text[..i].chars().last();
        if before
            .map(|c| c.is_alphanumeric() || c == '_')
            .unwrap_or(false)
        {
            continue;
        }
        let rest = &text[i + prefix.len()..];
        if let Some(inner) = rest.strip_prefix('{') {
            let mut depth = 1;
            let mut item = String::new();
            for c in inner.chars() {
                match c {
                    '{' => depth += 1,
                    '}' => depth -= 1,
                    _ => {}
                }
                if depth == 0 || (c == ',' && depth == 1) {
                    let name = ident(item.trim());
                    if !name.is_empty() {
                        out.insert(name);
                    }
                    item.clear();
                    if depth == 0 {
                        break;
                    }
                } else {
                    item.push(c);
                }
            }
        } else {
            let name = ident(rest);
            if !name.is_empty() {
                out.insert(name);
            }
        }
    }
    out
}

/// Code only: the file without its `#[cfg(test)]` tail and line comments.
fn code(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let text = text.split("#[cfg(test)]").next().unwrap_or_default();
    text.lines()
        .map(|l| l.split("//").next().unwrap_or_default())
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn modules_use_only_lower_layers() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut wrong = Vec::new();
    for f in &files {
        let rel = f.strip_prefix(&src).unwrap();
        let first = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy();
        let module = first.trim_end_matches(".rs").to_string();
        if matches!(module.as_str(), "main" | "lib" | "cli" | "flags") {
            continue;
        }
        let Some(mine) = layer(&module) else {
            wrong.push(format!(
                "{}: module '{module}' is in no layer",
                rel.display()
            ));
            continue;
        };
        for used in reached(&code(f), "crate::") {
            if used == module || matches!(used.as_str(), "Result" | "Error") {
                continue;
            }
            match layer(&used) {
                Some(l) if l < mine => {}
                _ => wrong.push(format!(
                    "{}: '{module}' (layer {mine}) uses '{used}'",
                    rel.display()
                )),
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn production_never_uses_the_synthetic_rig() {
    // The layer table puts synth and bench on top; this says it in words,
    // so that moving them down fails here too.
    let top = LAYERS.len() - 2;
    assert_eq!(layer("synth"), Some(top));
    assert_eq!(layer("bench"), Some(top + 1));
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    for f in &files {
        let rel = f.strip_prefix(&src).unwrap().to_string_lossy().into_owned();
        if ["synth", "bench", "cli", "flags"]
            .iter()
            .any(|m| rel.starts_with(m))
        {
            continue;
        }
        if rel == "main.rs" || rel == "lib.rs" {
            continue;
        }
        let used = reached(&code(f), "crate::");
        assert!(
            !used.contains("synth") && !used.contains("bench"),
            "{rel} uses the synthetic rig or the bench"
        );
    }
}

#[test]
fn no_two_files_of_a_module_use_each_other() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    for e in std::fs::read_dir(&src).unwrap() {
        let dir = e.unwrap().path();
        if !dir.is_dir() {
            continue;
        }
        let mut files = Vec::new();
        rust_files(&dir, &mut files);
        let names: BTreeSet<String> = files
            .iter()
            .map(|f| f.file_stem().unwrap().to_string_lossy().into_owned())
            .filter(|n| n != "mod")
            .collect();
        let mut uses: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        for f in &files {
            let me = f.file_stem().unwrap().to_string_lossy().into_owned();
            if me == "mod" {
                continue;
            }
            let text = code(f);
            let mut used = reached(&text, "super::");
            used.retain(|u| names.contains(u) && *u != me);
            uses.insert(me, used);
        }
        // Depth-first search for a cycle.
        fn visit(
            n: &str,
            uses: &BTreeMap<String, BTreeSet<String>>,
            path: &mut Vec<String>,
            done: &mut BTreeSet<String>,
        ) -> Option<Vec<String>> {
            if let Some(i) = path.iter().position(|p| p == n) {
                return Some(path[i..].to_vec());
            }
            if done.contains(n) {
                return None;
            }
            path.push(n.to_string());
            for m in uses.get(n).into_iter().flatten() {
                if let Some(c) = visit(m, uses, path, done) {
                    return Some(c);
                }
            }
            path.pop();
            done.insert(n.to_string());
            None
        }
        let mut done = BTreeSet::new();
        for n in uses.keys() {
            let cycle = visit(n, &uses, &mut Vec::new(), &mut done);
            assert!(
                cycle.is_none(),
                "{}: files use each other: {:?}",
                dir.display(),
                cycle
            );
        }
    }
}

#[test]
fn the_scanner_sees_every_form_of_use() {
    let used = reached(
        "use crate::{a::b, c, d::{e, f}};\nlet x = crate::g::h(); let y = notcrate::z;",
        "crate::",
    );
    let want: BTreeSet<String> = ["a", "c", "d", "g"].iter().map(|s| s.to_string()).collect();
    assert_eq!(used, want);
}

/// Every `.rs` file under `src/`, with its path relative to `src/`.
fn sources() -> Vec<(String, PathBuf)> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    files
        .into_iter()
        .map(|f| (f.strip_prefix(&src).unwrap().display().to_string(), f))
        .collect()
}

#[test]
fn the_cli_only_parses_and_prints() {
    // Pipeline work in the CLI shows as these: tables, images, threads.
    let banned = ["polars", "opencv", "std::thread", "rayon", "spawn("];
    let mut wrong = Vec::new();
    for (rel, f) in sources() {
        if !rel.starts_with("cli") && !rel.starts_with("flags") {
            continue;
        }
        for b in banned {
            if code(&f).contains(b) {
                wrong.push(format!("src/{rel} uses {b}"));
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn flags_parse_and_cli_prints() {
    // ripgrep's split: flags/ declares and validates the arguments and
    // prints nothing; cli/ runs the job and prints, and declares no
    // argument; cli/ stays small (it grew back to 2,178 lines once).
    let printing = [
        "println!", "print!", "out!", "outln!", "stdout()", "stderr()",
    ];
    let mut wrong = Vec::new();
    let mut cli_lines = 0;
    for (rel, f) in sources() {
        let text = code(&f);
        if rel.starts_with("flags") {
            for b in printing {
                if text.contains(b) {
                    wrong.push(format!("src/{rel} prints ({b})"));
                }
            }
        }
        if rel.starts_with("cli") {
            cli_lines += std::fs::read_to_string(&f).unwrap().lines().count();
            for b in ["#[arg(", "#[derive(Parser", "#[derive(Args"] {
                if text.contains(b) {
                    wrong.push(format!("src/{rel} declares arguments ({b})"));
                }
            }
        }
    }
    assert!(cli_lines > 200, "src/cli/ not found ({cli_lines} lines)");
    if cli_lines > 1000 {
        wrong.push(format!("src/cli/ is {cli_lines} lines, over 1,000"));
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

/// Each function's name and length in lines, of rustfmt-formatted code: a
/// function runs from its `fn` line to the first line that closes it at
/// the same indentation.
fn function_lengths(text: &str) -> Vec<(String, usize, usize)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    for (i, l) in lines.iter().enumerate() {
        let t = l.trim_start();
        let indent = l.len() - t.len();
        let after = [
            "pub(crate) ",
            "pub(super) ",
            "pub ",
            "const ",
            "async ",
            "unsafe ",
        ]
        .iter()
        .fold(t, |t, p| t.strip_prefix(p).unwrap_or(t));
        let Some(rest) = after.strip_prefix("fn ") else {
            continue;
        };
        let name: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        // A one-line function, or a declaration without a body.
        if t.ends_with(';') || t.ends_with('}') {
            continue;
        }
        let close = format!("{}}}", " ".repeat(indent));
        if let Some(end) = lines[i + 1..].iter().position(|m| *m == close) {
            out.push((name, i + 1, end + 2));
        }
    }
    out
}

#[test]
fn no_function_is_longer_than_80_lines() {
    let mut long = Vec::new();
    for (rel, f) in sources() {
        let text = std::fs::read_to_string(&f).unwrap();
        let text = text.split("#[cfg(test)]").next().unwrap_or_default();
        for (name, line, n) in function_lengths(text) {
            if n > 80 {
                long.push(format!("src/{rel}:{line}: {name} has {n} lines"));
            }
        }
    }
    assert!(long.is_empty(), "over 80 lines:\n{}", long.join("\n"));
}

#[test]
fn function_lengths_are_measured_to_the_closing_brace() {
    let text = "fn a() {\n    x();\n}\n\n    pub(super) fn b(\n        y: u8,\n    ) -> u8 {\n        y\n    }\nfn c();\nfn d() { 1 }\n";
    let got = function_lengths(text);
    assert_eq!(got, vec![("a".to_string(), 1, 3), ("b".to_string(), 5, 5)]);
}
