//! Writers of one results folder at once: two analyses of one run name,
//! an analysis beside a batch, a merge or a fit on what is no results
//! folder. Each takes the folder's lock (shared between runs, exclusive
//! per run and for a batch, a merge or a fit) and checks the replace rule
//! under it, so no result is lost and every refusal says who holds it.

use crate::support::{self, leftovers, Camp};
use std::fs::File;
use std::path::Path;

use support::tracker_joined as run;

fn lock_file(path: &Path) -> File {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(path)
        .unwrap()
}

fn analyse_args(c: &Camp, video: &Path, out: &Path) -> Vec<String> {
    let mut a = c.analyse_args(video, None, out);
    a.extend(["--no-voltage", "--params", "a18c30t150", "--quiet"].map(String::from));
    a
}

/// Two analyses of different videos named alike, into one folder at the
/// same time: never both "done"; the folder holds the one that said so.
#[test]
fn two_analyses_of_one_name_never_both_succeed() {
    let c = Camp::get();
    let dir = support::scratch("lock-two-analyses");
    let (a, b) = (dir.join("a/trial.mp4"), dir.join("b/trial.mp4"));
    std::fs::create_dir_all(a.parent().unwrap()).unwrap();
    std::fs::copy(c.dir.join("runs/a18c30t150.mp4"), &a).unwrap();
    support::cut_video(&a, 12.0, &b);
    let out = dir.join("results");
    for round in 0..3 {
        let _ = std::fs::remove_dir_all(&out);
        let args: Vec<Vec<String>> = [&a, &b].iter().map(|v| analyse_args(c, v, &out)).collect();
        let handles: Vec<_> = args
            .into_iter()
            .map(|a| {
                std::thread::spawn(move || {
                    let a: Vec<&str> = a.iter().map(String::as_str).collect();
                    run(&a, 120)
                })
            })
            .collect();
        let done: Vec<(Option<i32>, String)> =
            handles.into_iter().map(|h| h.join().unwrap()).collect();
        let ok: Vec<bool> = done
            .iter()
            .map(|d| matches!(d.0, Some(0) | Some(3)))
            .collect();
        assert!(!(ok[0] && ok[1]), "round {round}: both succeeded: {done:?}");
        let winner = ok.iter().position(|&o| o).expect("one analysis succeeds");
        let loser = &done[1 - winner];
        assert_eq!(loser.0, Some(2), "{}", loser.1);
        assert!(
            loser
                .1
                .contains("another command is writing these results now")
                || loser.1.contains("holds the results of another video"),
            "{}",
            loser.1
        );
        let t = support::json(&out.join("trial/track.json"));
        let want = [&a, &b][winner];
        assert_eq!(Path::new(t["video"].as_str().unwrap()), want.as_path());
        assert!(leftovers(&out).is_empty(), "{:?}", leftovers(&out));
    }
}

/// A folder a batch (or a merge, or a fit) holds refuses a run's writer,
/// and a folder a run's writer holds refuses a batch and a merge; each
/// says who holds it, and writes nothing.
#[test]
fn a_run_and_a_batch_refuse_each_other_and_say_why() {
    let c = Camp::get();
    let camp = c.copied_as("lock-batch", &["a18c30t150"]);
    let out = camp.join("results");
    std::fs::create_dir_all(&out).unwrap();
    let video = c.dir.join("runs/a18c30t150.mp4");
    let a = analyse_args(c, &video, &out);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    // As a batch holds it.
    let whole = lock_file(&out.join(".tracker.lock"));
    whole.lock().unwrap();
    let (code, text) = run(&a, 60);
    assert_eq!(code, Some(2), "{text}");
    assert!(
        text.contains("a batch, a merge or a self-sensing fit is writing"),
        "{text}"
    );
    assert!(!out.join("a18c30t150").exists());
    drop(whole);
    // As an analysis of the same run holds it: the run is refused, and a
    // whole batch too.
    let shared = lock_file(&out.join(".tracker.lock"));
    shared.lock_shared().unwrap();
    let mine = lock_file(&out.join(".a18c30t150.run-lock"));
    mine.lock().unwrap();
    let (code, text) = run(&a, 60);
    assert_eq!(code, Some(2), "{text}");
    assert!(
        text.contains("another command is writing these results now"),
        "{text}"
    );
    let (cs, os) = (camp.to_str().unwrap(), out.to_str().unwrap());
    let (code, text) = run(&["batch", cs, "--out", os, "--quiet"], 60);
    assert_eq!(code, Some(2), "{text}");
    assert!(text.contains("another command"), "{text}");
    drop((shared, mine));
    let (code, text) = run(&a, 60);
    assert!(matches!(code, Some(0) | Some(3)), "{text}");
}

/// A refused merge or self-sensing fit makes no lock file in the folder it
/// refused (a campaign folder is no results folder).
#[test]
fn a_refused_merge_or_fit_leaves_no_lock_behind() {
    let camp = Camp::get().copied_as("lock-refused", &["a18c30t150"]);
    let c = camp.to_str().unwrap();
    let (code, text) = run(&["merge", c], 60);
    assert_eq!(code, Some(2), "{text}");
    assert!(text.contains("no finished runs"), "{text}");
    let (code, text) = run(&["selfsense", "fit", c], 60);
    assert_eq!(code, Some(2), "{text}");
    assert!(text.contains("no finished runs"), "{text}");
    assert!(!camp.join(".tracker.lock").exists(), "a lock file was made");
}
