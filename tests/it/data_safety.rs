//! Never lose, overwrite or mix up a result: a run's folder is named by
//! its video; a folder made from another video is replaced only with
//! `--force`, and one that holds no run never; a failed command touches
//! nothing and a run with no complete activation is a result; every
//! stored path reads back the same from any working folder; the batch
//! lock is the system's. (The kill and full-disk faults: `faults`.)

use crate::support::{self, leftovers, snapshot, tracker_in, Camp};
use std::path::Path;

use support::tracker_joined as run;

fn analyse(c: &Camp, video: &Path, out: &Path, extra: &[&str]) -> (Option<i32>, String) {
    let mut a = c.analyse_args(video, None, out);
    a.extend(["--no-voltage"].iter().chain(extra).map(|s| s.to_string()));
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    run(&a, 60)
}

fn ok(code: Option<i32>) -> bool {
    matches!(code, Some(0) | Some(3))
}

/// Data-loss case 1: results are named by the video, not by `--params`.
#[test]
fn results_are_named_by_the_video_and_another_videos_are_never_replaced() {
    let c = Camp::get();
    let dir = support::scratch("by-video");
    let (t3, t4) = (dir.join("trial3.mp4"), dir.join("trial4.mp4"));
    std::fs::copy(c.dir.join("runs/a18c30t150.mp4"), &t3).unwrap();
    support::cut_video(&t3, 13.0, &t4);
    let out = dir.join("results");
    for v in [&t3, &t4] {
        let (code, text) = analyse(c, v, &out, &["--params", "a18c30t150"]);
        assert!(ok(code), "{text}");
    }
    for (name, v) in [("trial3", &t3), ("trial4", &t4)] {
        let s = support::json(&out.join(name).join("summary.json"));
        assert_eq!(s["run"], name);
        assert_eq!(s["a_mm"], 18.0);
        let t = support::json(&out.join(name).join("track.json"));
        let stored = t["video"].as_str().unwrap();
        assert!(Path::new(stored).is_absolute(), "{stored}");
        assert_eq!(Path::new(stored), v.as_path());
    }
    // Another video under trial3's name: refused, naming both, untouched.
    let other = dir.join("other/trial3.mp4");
    std::fs::create_dir_all(other.parent().unwrap()).unwrap();
    std::fs::copy(&t4, &other).unwrap();
    let before = snapshot(&out);
    let (code, text) = analyse(c, &other, &out, &["--params", "a18c30t150"]);
    assert_eq!(code, Some(2), "{text}");
    assert!(
        text.contains("another video") && text.contains(t3.to_str().unwrap()),
        "{text}"
    );
    assert!(text.contains(other.to_str().unwrap()), "{text}");
    assert!(text.contains("--force"), "{text}");
    assert!(
        snapshot(&out) == before,
        "a refused run changed the results"
    );
    // The same video again replaces its own results; --force another's.
    let (code, text) = analyse(c, &t3, &out, &["--params", "a18c30t150"]);
    assert!(ok(code), "{text}");
    let (code, text) = analyse(c, &other, &out, &["--params", "a18c30t150", "--force"]);
    assert!(ok(code), "{text}");
    let t = support::json(&out.join("trial3/track.json"));
    assert_eq!(Path::new(t["video"].as_str().unwrap()), other.as_path());
    // A folder that holds no run's results is never replaced.
    let x = dir.join("src.mp4");
    std::fs::copy(&t3, &x).unwrap();
    std::fs::create_dir_all(out.join("src")).unwrap();
    std::fs::write(out.join("src/main.rs"), "fn main() {}").unwrap();
    for force in [&[][..], &["--force"][..]] {
        let extra = [&["--params", "a18c30t150"][..], force].concat();
        let (code, text) = analyse(c, &x, &out, &extra);
        assert_eq!(code, Some(2), "{text}");
        assert!(text.contains("holds no run's results"), "{text}");
        assert_eq!(
            std::fs::read_to_string(out.join("src/main.rs")).unwrap(),
            "fn main() {}"
        );
    }
    assert!(leftovers(&out).is_empty(), "{:?}", leftovers(&out));
}

/// Data-loss case 2: a failure leaves the results it found; a run with no
/// complete activation is a result (`unclear`, exit 3), not a failure.
#[test]
fn a_failed_run_touches_nothing_and_an_incomplete_one_is_a_result() {
    let c = Camp::get();
    let dir = support::scratch("fail-untouched");
    let video = c.dir.join("runs/a18c30t150.mp4");
    let out = dir.join("results");
    let (code, text) = analyse(c, &video, &out, &[]);
    assert!(ok(code), "{text}");
    let before = snapshot(&out);
    // A bad voltage log, a 1.5 s cut and a folder of stills under the run's
    // name: each exits 2 and the good run is as it was.
    let log = dir.join("log.csv");
    std::fs::write(&log, "t_s,v_left_V\n0,0\n").unwrap();
    let cam = c.p("calibration/camera.yml");
    let rig = c.p("calibration/rig.toml");
    let o = out.to_str().unwrap();
    let v = video.to_str().unwrap();
    let bad_log = [
        "analyse",
        v,
        "--calib",
        &cam,
        "--rig",
        &rig,
        "--out",
        o,
        "--voltage",
    ];
    let (code, text) = run(&[&bad_log[..], &[log.to_str().unwrap()]].concat(), 60);
    assert_eq!(code, Some(2), "{text}");
    let cut = dir.join("cut/a18c30t150.mp4");
    support::cut_video(&video, 1.5, &cut);
    let (code, text) = analyse(c, &cut, &out, &[]);
    assert_eq!(code, Some(2), "{text}");
    let stills = dir.join("stills/a18c30t150");
    std::fs::create_dir_all(&stills).unwrap();
    for e in std::fs::read_dir(c.dir.join("calibration/frames")).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, stills.join(p.file_name().unwrap())).unwrap();
    }
    let (code, text) = analyse(c, &stills, &out, &["--params", "a18c30t150"]);
    assert_eq!(code, Some(2), "{text}");
    assert!(snapshot(&out) == before, "a failed run changed the results");
    assert!(leftovers(&dir).is_empty(), "{:?}", leftovers(&dir));
    // The 1.5 s cut on its own: no complete activation, a result.
    let fresh = dir.join("fresh");
    let (code, text) = analyse(c, &cut, &fresh, &[]);
    assert_eq!(code, Some(3), "{text}");
    assert!(text.contains("unclear"), "{text}");
    let s = support::json(&fresh.join("a18c30t150/summary.json"));
    assert_eq!(s["class"], "unclear");
    assert_eq!(s["cycles"], 0);
    assert!(fresh.join("a18c30t150/angles.csv").is_file());
}

/// Data-loss case 4: merge, overlay and the shards' merge give the same
/// answer from any working folder (every stored path is absolute).
#[test]
fn every_command_answers_the_same_from_any_working_folder() {
    let c = Camp::get();
    let camp = c.copied_as("any-folder", &["a18c30t150", "a15c30t150"]);
    let elsewhere = support::scratch("any-folder-elsewhere");
    // A batch run in the campaign with a relative --out; merged by its
    // absolute path from another folder.
    let (code, text) = tracker_in(&camp, &["batch", ".", "--out", "relres", "--quiet"], 120);
    assert!(ok(code), "{text}");
    let res = camp.join("relres");
    let table = std::fs::read(res.join("campaign.csv")).unwrap();
    let (code, text) = tracker_in(&elsewhere, &["merge", res.to_str().unwrap()], 60);
    assert_eq!(code, Some(0), "{text}");
    assert_eq!(std::fs::read(res.join("campaign.csv")).unwrap(), table);
    // Two shards, one given the campaign by a relative path, the other by
    // its absolute one; merged from the root folder: both runs, none stale.
    let sharded = camp.join("sharded");
    let parent = camp.parent().unwrap();
    let rel = camp.file_name().unwrap().to_str().unwrap();
    let s = sharded.to_str().unwrap();
    let (code, text) = tracker_in(parent, &["batch", rel, "--out", s, "--shard", "0/2"], 120);
    assert!(ok(code), "{text}");
    let (code, text) = run(
        &[
            "batch",
            camp.to_str().unwrap(),
            "--out",
            s,
            "--shard",
            "1/2",
        ],
        120,
    );
    assert!(ok(code), "{text}");
    let (code, text) = tracker_in(Path::new("/"), &["merge", s], 60);
    assert_eq!(code, Some(0), "{text}");
    assert!(!text.contains("no longer in the campaign"), "{text}");
    assert_eq!(support::rows(&sharded.join("campaign.csv")).len(), 3);
    // A run analysed with relative paths, overlaid from another folder.
    let (code, text) = tracker_in(
        &camp,
        &[
            "analyse",
            "runs/a18c30t150.mp4",
            "--calib",
            "calibration/camera.yml",
            "--rig",
            "calibration/rig.toml",
            "--out",
            "one",
        ],
        60,
    );
    assert!(ok(code), "{text}");
    let run_dir = camp.join("one/a18c30t150");
    let (code, text) = tracker_in(&elsewhere, &["overlay", run_dir.to_str().unwrap()], 120);
    assert_eq!(code, Some(0), "{text}");
    assert!(run_dir.join("overlay.mp4").is_file());
}

/// Data-loss case 7: the lock is the operating system's, so a lock file
/// whose process id now belongs to a live process blocks nothing, and a
/// held lock refuses.
#[test]
fn the_batch_lock_is_held_by_the_system_not_by_a_process_id() {
    let camp = Camp::get().copied_as("os-lock", &["a18c30t150"]);
    let res = camp.join("results");
    std::fs::create_dir_all(&res).unwrap();
    let (c, r) = (camp.to_str().unwrap(), res.to_str().unwrap());
    let lock = res.join(".tracker.lock");
    let held = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&lock)
        .unwrap();
    held.lock().unwrap();
    let (code, text) = run(&["batch", c, "--out", r], 60);
    assert_eq!(code, Some(2), "{text}");
    assert!(text.contains("another batch, shard or merge"), "{text}");
    let (code, text) = run(&["merge", r], 60);
    assert_eq!(code, Some(2), "{text}");
    drop(held);
    // A live process id in the file (this test's), but no lock held.
    std::fs::write(&lock, std::process::id().to_string()).unwrap();
    let (code, text) = run(&["batch", c, "--out", r, "--quiet"], 120);
    assert!(ok(code), "{text}");
    assert_eq!(support::rows(&res.join("campaign.csv")).len(), 2);
}
