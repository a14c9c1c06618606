//! The lab-folder fuzz harness: campaign folders as labs leave them, taken
//! through `tracker batch FOLDER`. Each layout is the tiny campaign (one
//! mono-stable run, its voltage log, rig and camera file) with two to four
//! odd things drawn at random (seeded): macOS `._` twins and dot-files, links
//! to nothing and to `/dev/zero`, FIFOs, a second take under a name with a
//! space, quotes and accents, and the voltage log with its columns swapped,
//! in kV under its V header, started late or ended early, with blank lines at its end, saved by
//! a spreadsheet, a link to nothing or a FIFO; the camera file a link to nothing.
//!
//! Every layout must end with exit code 0, 2 or 3 within its time and
//! without a panic; every odd entry among the runs is named in the output
//! (skipped or not usable, with why); the run's result, where there is one,
//! is the truth's (class, first side, plateaus within 0.1 degrees) or
//! `unclear`, and `unclear` whenever its log's columns are swapped; nothing
//! half-written is left and nothing written outside the folder's `results`.

use crate::support::{self, leftovers, Camp};
use std::path::Path;
use tracker::synth::SplitMix;

/// One odd thing a lab folder can hold.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Odd {
    AppleTwin,
    DotFile,
    Dangling,
    Fifo,
    DevZero,
    SecondTake,
    SwappedLog,
    KiloVolts,
    LateLog,
    ShortLog,
    BlankTail,
    SpreadsheetLog,
    DanglingLog,
    FifoLog,
    DanglingCamera,
}

const ALL: [Odd; 15] = [
    Odd::AppleTwin,
    Odd::DotFile,
    Odd::Dangling,
    Odd::Fifo,
    Odd::DevZero,
    Odd::SecondTake,
    Odd::SwappedLog,
    Odd::KiloVolts,
    Odd::LateLog,
    Odd::ShortLog,
    Odd::BlankTail,
    Odd::SpreadsheetLog,
    Odd::DanglingLog,
    Odd::FifoLog,
    Odd::DanglingCamera,
];

/// Whether `odd` changes the run's voltage log.
fn rewrites_log(odd: Odd) -> bool {
    matches!(
        odd,
        Odd::SwappedLog
            | Odd::KiloVolts
            | Odd::LateLog
            | Odd::ShortLog
            | Odd::BlankTail
            | Odd::SpreadsheetLog
            | Odd::DanglingLog
            | Odd::FifoLog
    )
}

/// The run's own voltage log rewritten row by row (`t, left, right` in,
/// a line out; None drops the row), under its header.
fn rewrite_log(lab: &Path, header: &str, row: impl Fn(f64, &str, &str) -> Option<String>) {
    let own = support::rows(&Camp::get().dir.join("voltage/a18c30t150.csv"));
    let body: String = own[1..]
        .iter()
        .filter_map(|r| row(r[0].parse().unwrap(), &r[1], &r[2]))
        .collect();
    std::fs::write(
        lab.join("voltage/a18c30t150.csv"),
        format!("{header}\n{body}"),
    )
    .unwrap();
}

fn mkfifo(p: &Path) {
    let ok = std::process::Command::new("mkfifo")
        .arg(p)
        .status()
        .unwrap()
        .success();
    assert!(ok, "mkfifo {}", p.display());
}

/// Puts `odd` into the lab folder; returns the file name the output must
/// name, if any.
fn apply(odd: Odd, lab: &Path) -> Option<&'static str> {
    let runs = lab.join("runs");
    let link = std::os::unix::fs::symlink::<&Path, std::path::PathBuf>;
    let header = "t_s,v_left_V,v_right_V";
    match odd {
        Odd::AppleTwin => {
            let twin = [0x00, 0x05, 0x16, 0x07, 0x00, 0x02, 0x00, 0x00];
            std::fs::write(runs.join("._a18c30t150.mp4"), twin).unwrap();
            return Some("._a18c30t150.mp4");
        }
        Odd::DotFile => std::fs::write(runs.join(".DS_Store"), [0u8; 16]).unwrap(),
        Odd::Dangling => {
            link(Path::new("gone.mp4"), runs.join("a15c18t135.mp4")).unwrap();
            return Some("a15c18t135.mp4");
        }
        Odd::Fifo => {
            mkfifo(&runs.join("pipe.mp4"));
            return Some("pipe.mp4");
        }
        Odd::DevZero => {
            link(Path::new("/dev/zero"), runs.join("zero.mp4")).unwrap();
            return Some("zero.mp4");
        }
        Odd::SecondTake => {
            let name = "a18c30t150 take 2 'ü\".mp4";
            std::fs::copy(runs.join("a18c30t150.mp4"), runs.join(name)).unwrap();
            return Some("take 2");
        }
        Odd::SwappedLog => rewrite_log(lab, header, |t, l, r| Some(format!("{t},{r},{l}\n"))),
        Odd::KiloVolts => rewrite_log(lab, header, |t, l, r| {
            let kv = |v: &str| v.parse::<f64>().unwrap() / 1000.0;
            Some(format!("{t},{},{}\n", kv(l), kv(r)))
        }),
        Odd::LateLog => rewrite_log(lab, header, |t, l, r| {
            (t >= 0.6).then(|| format!("{t},{l},{r}\n"))
        }),
        Odd::ShortLog => rewrite_log(lab, header, |t, l, r| {
            (t <= 12.5).then(|| format!("{t},{l},{r}\n"))
        }),
        Odd::BlankTail => {
            rewrite_log(lab, header, |t, l, r| Some(format!("{t},{l},{r}\n")));
            let p = lab.join("voltage/a18c30t150.csv");
            let text = std::fs::read_to_string(&p).unwrap();
            std::fs::write(&p, text + "\n\n  \n").unwrap();
        }
        Odd::SpreadsheetLog => rewrite_log(lab, "t_s;v_left_V;v_right_V", |t, l, r| {
            Some(format!("{};{};{}\n", t, l, r).replace('.', ","))
        }),
        Odd::DanglingLog => {
            let p = lab.join("voltage/a18c30t150.csv");
            std::fs::remove_file(&p).unwrap();
            link(Path::new("gone.csv"), p).unwrap();
            return Some("a18c30t150.csv");
        }
        Odd::FifoLog => {
            let p = lab.join("voltage/a18c30t150.csv");
            std::fs::remove_file(&p).unwrap();
            mkfifo(&p);
            return Some("a18c30t150.csv");
        }
        Odd::DanglingCamera => {
            let p = lab.join("calibration/camera.yml");
            std::fs::remove_file(&p).unwrap();
            link(Path::new("gone.yml"), p).unwrap();
            return Some("camera.yml");
        }
    }
    None
}

/// The tiny campaign as a lab folder: runs/, voltage/, calibration/.
fn lab_folder(k: usize) -> std::path::PathBuf {
    let c = Camp::get();
    let lab = c.copied_as(&format!("fuzz-lab-{k}"), &["a18c30t150"]);
    std::fs::create_dir_all(lab.join("voltage")).unwrap();
    std::fs::copy(
        c.dir.join("voltage/a18c30t150.csv"),
        lab.join("voltage/a18c30t150.csv"),
    )
    .unwrap();
    lab
}

/// The run's result against the clean run's: the same class, first side
/// and plateaus (within 0.1 deg), or `unclear`: always when its log's
/// columns are swapped, never when every odd thing leaves the run readable
/// (a log in kV, started late, ended early or with blank lines is read).
fn check_run(case: &str, got: &serde_json::Value, clean: &serde_json::Value, odds: &[Odd]) {
    let swapped = odds.contains(&Odd::SwappedLog);
    if got["class"] == "unclear" {
        assert!(swapped, "{case}: unclear: {}", got["reason"]);
        return;
    }
    assert!(!swapped, "{case}: a swapped log read as {}", got["class"]);
    assert_eq!(got["class"], clean["class"], "{case}");
    assert_eq!(
        got["segmentation"]["first"], clean["segmentation"]["first"],
        "{case}"
    );
    for key in ["plateau_left_deg", "plateau_right_deg"] {
        let (a, b) = (got[key].as_f64().unwrap(), clean[key].as_f64().unwrap());
        assert!((a - b).abs() < 0.1, "{case}: {key} {a} vs {b}");
    }
}

#[test]
fn lab_folders_with_odd_contents() {
    let clean_lab = lab_folder(99);
    let (code, text) = support::batch_quietly(&clean_lab, &clean_lab.join("results"));
    assert_eq!(code, Some(0), "{text}");
    let clean = support::json(&clean_lab.join("results/a18c30t150/summary.json"));
    assert_eq!(clean["class"], "monostable", "{clean}");
    let mut rng = SplitMix::new(37);
    let mut seen = std::collections::BTreeSet::new();
    for (k, &first) in ALL.iter().enumerate() {
        let lab = lab_folder(k);
        // Each odd thing once as the layout's first, then two or three more.
        let mut odds = vec![first];
        for _ in 0..1 + (rng.uniform() * 3.0) as usize {
            let o = ALL[(rng.uniform() * ALL.len() as f64) as usize % ALL.len()];
            // One change to the log per layout.
            let clash = rewrites_log(o) && odds.iter().any(|&p| rewrites_log(p));
            if !odds.contains(&o) && !clash {
                odds.push(o);
            }
        }
        let names: Vec<&str> = odds.iter().filter_map(|&o| apply(o, &lab)).collect();
        seen.extend(odds.iter().map(|o| format!("{o:?}")));
        let case = format!("layout {k} {odds:?}");
        let l = lab.to_string_lossy();
        let (code, text) = support::tracker_joined(&["batch", &l, "--quiet"], 120);
        assert!(
            matches!(code, Some(0) | Some(2) | Some(3)) && !text.contains("panicked"),
            "{case}: exit {code:?}: {text}"
        );
        for n in &names {
            assert!(text.contains(n), "{case}: {n} not named: {text}");
        }
        let results = lab.join("results");
        assert!(
            leftovers(&results).is_empty(),
            "{case}: left {:?}",
            leftovers(&results)
        );
        let written: Vec<String> = std::fs::read_dir(&lab)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| !["runs", "voltage", "calibration", "results"].contains(&n.as_str()))
            .collect();
        assert!(
            written.is_empty(),
            "{case}: wrote {written:?} outside results"
        );
        let summary = results.join("a18c30t150/summary.json");
        let said = match summary.exists() {
            true => {
                let s = support::json(&summary);
                format!("{} {}", s["class"], s["reason"])
            }
            false => text
                .lines()
                .find(|l| l.contains("run a18c30t150 failed"))
                .unwrap_or("failed")
                .to_string(),
        };
        eprintln!("{case}: exit {code:?}, the run: {said}");
        if summary.exists() {
            check_run(&case, &support::json(&summary), &clean, &odds);
        } else {
            // No result only where an input it needs is unusable, named.
            assert!(
                code == Some(2),
                "{case}: no result and exit {code:?}: {text}"
            );
        }
        let _ = std::fs::remove_dir_all(&lab);
    }
    assert_eq!(seen.len(), ALL.len());
}
