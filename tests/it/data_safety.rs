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
    assert!(text.contains("another command"), "{text}");
    let (code, text) = run(&["merge", r], 60);
    assert_eq!(code, Some(2), "{text}");
    drop(held);
    // A live process id in the file (this test's), but no lock held.
    std::fs::write(&lock, std::process::id().to_string()).unwrap();
    let (code, text) = run(&["batch", c, "--out", r, "--quiet"], 120);
    assert!(ok(code), "{text}");
    assert_eq!(support::rows(&res.join("campaign.csv")).len(), 2);
}

/// OpenCV's sample photos (one 9 x 6 board, no reference board) in
/// `dir/stills` with their rig file: a lens-only calibration.
fn lens_only(dir: &Path) -> (std::path::PathBuf, std::path::PathBuf) {
    let stills = dir.join("stills");
    std::fs::create_dir_all(&stills).unwrap();
    let src = support::opencv_samples();
    for k in (1..=14).filter(|&k| k != 10) {
        let name = format!("left{k:02}.jpg");
        std::fs::copy(src.join(&name), stills.join(&name)).unwrap();
    }
    let rig = dir.join("rig.toml");
    std::fs::write(
        &rig,
        "[[board]]\nname = \"sample\"\ninner_corners = [9, 6]\nsquare_mm = 30.0\nrole = \"calibration\"\n",
    )
    .unwrap();
    (stills, rig)
}

/// Data-loss case 8: a camera file with the motion plane is never replaced
/// by a lens-only one without a word: refused, naming the file, unless
/// `--force`; written elsewhere (lens.yml) it is fine.
#[test]
fn a_lens_only_calibration_never_replaces_the_plane_silently() {
    let c = Camp::get();
    let dir = support::scratch("keep-plane");
    let (stills, rig) = lens_only(&dir);
    let cam = dir.join("camera.yml");
    for f in ["camera.yml", "camera.json"] {
        std::fs::copy(c.dir.join("calibration").join(f), dir.join(f)).unwrap();
    }
    let before = support::snapshot(&dir);
    let (s, r, o) = (
        stills.to_str().unwrap(),
        rig.to_str().unwrap(),
        cam.to_str().unwrap(),
    );
    let (code, text) = run(&["calibrate", s, "--rig", r, "--out", o], 120);
    assert_eq!(code, Some(2), "{text}");
    assert!(
        text.contains(o) && text.contains("has the motion plane"),
        "{text}"
    );
    assert!(text.contains("--force"), "{text}");
    assert!(
        support::snapshot(&dir) == before,
        "a refused calibration wrote"
    );
    let lens = dir.join("lens.yml");
    let (code, text) = run(
        &["calibrate", s, "--rig", r, "--out", lens.to_str().unwrap()],
        120,
    );
    assert_eq!(code, Some(0), "{text}");
    let (code, text) = run(&["calibrate", s, "--rig", r, "--out", o, "--force"], 120);
    assert_eq!(code, Some(0), "{text}");
    let j = support::json(&dir.join("camera.json"));
    assert!(j["plane"].is_null(), "{j}");
    assert!(leftovers(&dir).is_empty(), "{:?}", leftovers(&dir));
}

/// Data-loss case 9: a run folder a user made read-only is kept (the run
/// fails naming it, the batch exits 2) and nothing hidden is left.
#[test]
fn a_read_only_run_folder_is_kept_and_nothing_is_left_behind() {
    use std::os::unix::fs::PermissionsExt;
    let camp = Camp::get().copied_as("read-only", &["a18c30t150"]);
    let res = camp.join("results");
    let (code, text) = support::batch_quietly(&camp, &res);
    assert!(ok(code), "{text}");
    let run_dir = res.join("a18c30t150");
    let mode = |m| std::fs::set_permissions(&run_dir, std::fs::Permissions::from_mode(m)).unwrap();
    mode(0o555);
    let before = support::snapshot(&res);
    let (c, r) = (camp.to_str().unwrap(), res.to_str().unwrap());
    let (code, text) = run(&["batch", c, "--out", r, "--force", "--quiet"], 120);
    mode(0o755);
    assert_eq!(code, Some(2), "{text}");
    assert!(text.contains("is read-only, so it is kept"), "{text}");
    assert!(
        support::snapshot(&res) == before,
        "the read-only run changed"
    );
    assert!(leftovers(&res).is_empty(), "{:?}", leftovers(&res));
}

/// Data-loss case 10: a stem as long as a file name can be (up to 250
/// bytes, and a name of many-byte characters) has a staging folder, a lock
/// and temporary files that fit.
#[test]
fn a_long_stem_is_analysed_into_its_own_folder() {
    let c = Camp::get();
    let dir = support::scratch("long-stem");
    let out = dir.join("results");
    for stem in ["a".repeat(250), "é".repeat(125)] {
        let video = dir.join(format!("{stem}.mp4"));
        std::fs::copy(c.dir.join("runs/a18c30t150.mp4"), &video).unwrap();
        let (code, text) = analyse(c, &video, &out, &["--params", "a18c30t150", "--quiet"]);
        assert!(ok(code), "{text}");
        let s = support::json(&out.join(&stem).join("summary.json"));
        assert_eq!(s["run"], stem.as_str());
    }
    assert!(leftovers(&out).is_empty(), "{:?}", leftovers(&out));
}

/// Data-loss case 11: a copy of a run folder is not a second run: the
/// merge counts the video once and names the copy.
#[test]
fn a_copied_run_folder_is_counted_once() {
    let camp = Camp::get().copied_as("copied-run", &["a18c30t150", "a15c30t150"]);
    let res = camp.join("results");
    let (code, text) = support::batch_quietly(&camp, &res);
    assert!(ok(code), "{text}");
    let copy = res.join("a18c30t150 (copy)");
    let status = std::process::Command::new("cp")
        .arg("-a")
        .arg(res.join("a18c30t150"))
        .arg(&copy)
        .status()
        .unwrap();
    assert!(status.success());
    let (code, text) = run(&["merge", res.to_str().unwrap()], 60);
    assert!(ok(code), "{text}");
    assert!(
        text.contains("a18c30t150 (copy) left out") && text.contains("same video as a18c30t150"),
        "{text}"
    );
    // The same file under another design's name (a15c30t150) is another
    // run: both counted; the copy not.
    let rows = support::rows(&res.join("campaign.csv"));
    let runs: Vec<&str> = rows[1..].iter().map(|r| r[0].as_str()).collect();
    assert!(!runs.contains(&"a18c30t150 (copy)"), "{runs:?}");
    let report = std::fs::read_to_string(res.join("report.html")).unwrap();
    assert!(
        report.contains("<h2>Duplicates</h2>"),
        "duplicates not in the report"
    );
}

/// Data-loss case 12: `overlay` draws only on the run's own video: another
/// video (or the run's path after another take replaced it) is refused,
/// and a moved video is pointed to with --video.
#[test]
fn overlay_refuses_another_video() {
    let c = Camp::get();
    let dir = support::scratch("overlay-other");
    let video = dir.join("trial.mp4");
    std::fs::copy(c.dir.join("runs/a18c30t150.mp4"), &video).unwrap();
    let out = dir.join("results");
    let (code, text) = analyse(c, &video, &out, &["--params", "a18c30t150", "--quiet"]);
    assert!(ok(code), "{text}");
    let run_dir = out.join("trial");
    let other = dir.join("other.mp4");
    support::cut_video(&video, 6.0, &other);
    let r = run_dir.to_str().unwrap();
    let (code, text) = run(&["overlay", r, "--video", other.to_str().unwrap()], 60);
    assert_eq!(code, Some(2), "{text}");
    assert!(
        text.contains("is not the video this run was measured from"),
        "{text}"
    );
    std::fs::copy(&other, &video).unwrap();
    let (code, text) = run(&["overlay", r], 60);
    assert_eq!(code, Some(2), "{text}");
    assert!(text.contains("the file was replaced since"), "{text}");
    std::fs::remove_file(&video).unwrap();
    let (code, text) = run(&["overlay", r], 60);
    assert_eq!(code, Some(2), "{text}");
    assert!(text.contains("give --video"), "{text}");
    assert!(!run_dir.join("overlay.mp4").exists());
}
