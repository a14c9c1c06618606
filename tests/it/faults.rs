//! Faults, each followed by a rerun: kill -9 at several moments of
//! `analyse`, `batch` and `merge`, and a full disk (a small tmpfs, in a
//! mount namespace of its own). After each, nothing earlier is lost or
//! half-written, and the rerun's outputs are those of an undisturbed run,
//! byte for byte (every table; the JSON files hold the time they were made).

use crate::support::{self, files_ending, leftovers, Camp};
use std::path::Path;
use std::time::{Duration, Instant};

use support::tracker_joined as run;

/// Every table under `dir`: what a rerun must reproduce exactly.
/// The tables in their places under `dir`: a staged folder a killed
/// process left (`.partial-`) is no result, and the next run removes it
/// (each test checks `leftovers` after its rerun).
fn tables(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v = files_ending(dir, &[".csv", ".parquet"]);
    v.retain(|(name, _)| !name.contains(".partial-"));
    v
}

fn names(v: &[(String, Vec<u8>)]) -> Vec<&str> {
    v.iter().map(|x| x.0.as_str()).collect()
}

/// Runs the tracker with `args` and kills it (SIGKILL) after `after`,
/// unless it ended before; returns whether it was killed.
fn kill_after(args: &[&str], after: Duration) -> bool {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_tracker"))
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while start.elapsed() < after {
        if child.try_wait().unwrap().is_some() {
            return false;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let _ = child.kill();
    let _ = child.wait();
    true
}

/// How long a command takes undisturbed (it must succeed).
fn timed(args: &[&str]) -> Duration {
    let start = Instant::now();
    let (code, text) = run(args, 120);
    assert!(matches!(code, Some(0) | Some(3)), "{args:?}: {text}");
    start.elapsed()
}

const FRACTIONS: [f64; 6] = [0.05, 0.2, 0.4, 0.6, 0.8, 0.95];

#[test]
fn kill_9_during_analyse_leaves_the_old_run_or_the_new_one() {
    let c = Camp::get();
    let dir = support::scratch("kill-analyse");
    let video = c.dir.join("runs/a18c30t150.mp4");
    let args = |out: &Path| -> Vec<String> {
        let mut a = c.analyse_args(&video, None, out);
        a.extend(["--no-voltage", "--quiet"].map(String::from));
        a
    };
    let refd = dir.join("ref");
    let a: Vec<String> = args(&refd);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    let took = timed(&a);
    let want = tables(&refd);
    assert!(names(&want).contains(&"a18c30t150/angles.csv"));
    let out = dir.join("out");
    let a: Vec<String> = args(&out);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    let mut killed = 0;
    for f in FRACTIONS {
        // The first kill finds no results; later ones the good run.
        killed += kill_after(&a, took.mul_f64(f)) as usize;
        let got = tables(&out);
        assert!(
            got.is_empty() || got == want,
            "after a kill at {f} of the run: {:?}",
            names(&got)
        );
        timed(&a);
        assert_eq!(tables(&out), want, "the rerun after a kill at {f}");
        assert!(leftovers(&dir).is_empty(), "{:?}", leftovers(&dir));
    }
    assert!(killed >= 4, "only {killed} of the runs were killed");
}

#[test]
fn kill_9_during_batch_and_merge_heals_on_the_next_batch() {
    let camp = Camp::get().copied_as("kill-batch", &["a18c30t150", "a15c30t150"]);
    let c = camp.to_str().unwrap();
    let refd = camp.join("ref");
    let took = timed(&["batch", c, "--out", refd.to_str().unwrap(), "--quiet"]);
    let want = tables(&refd);
    assert!(names(&want).contains(&"campaign.csv"), "{:?}", names(&want));
    let out = camp.join("out");
    let o = out.to_str().unwrap();
    let batch = ["batch", c, "--out", o, "--quiet"];
    timed(&batch);
    assert_eq!(tables(&out), want);
    let merge_took = timed(&["merge", o, "--preset", "literal"]);
    timed(&batch);
    assert_eq!(tables(&out), want, "a changed merge is redone by batch");
    let mut killed = 0;
    for f in FRACTIONS {
        // A forced batch killed: every run folder left is whole.
        killed += kill_after(&["batch", c, "--out", o, "--force"], took.mul_f64(f)) as usize;
        for run in ["a18c30t150", "a15c30t150"] {
            let d = out.join(run);
            assert!(
                d.join("manifest.json").is_file() && d.join("summary.json").is_file(),
                "after a kill at {f}: {run} is not whole"
            );
        }
        timed(&batch);
        assert_eq!(tables(&out), want, "the batch after a kill at {f}");
        // A merge with another model killed: the next batch merges again.
        let m = ["merge", o, "--preset", "literal"];
        killed += kill_after(&m, merge_took.mul_f64(f)) as usize;
        timed(&batch);
        assert_eq!(tables(&out), want, "the batch after a merge killed at {f}");
        let report = std::fs::read_to_string(out.join("report.html")).unwrap();
        let csv = std::fs::read_to_string(out.join("campaign.csv")).unwrap();
        assert_eq!(
            report.contains("literal"),
            csv.contains("literal"),
            "report and table from different merges"
        );
        assert!(out.join("manifest.json").is_file());
        assert!(leftovers(&out).is_empty(), "{:?}", leftovers(&out));
    }
    assert!(killed >= 6, "only {killed} of the commands were killed");
}

/// The full-disk scenario, run as root in a mount namespace of its own:
/// the results folder copied onto a tmpfs barely larger than it, a forced
/// batch (no room for a new run beside the old), a model grid on a disk
/// filled to the last block, then the disk freed (and grown) and the batch
/// rerun.
/// What each left is copied out for the test to read.
const FULL_DISK: &str = r#"
set -u
bin=$1 camp=$2 res=$3 work=$4 size_kb=$5
mnt=$work/mnt
mkdir -p "$mnt"
mount -t tmpfs -o size=${size_kb}k tmpfs "$mnt" || exit 90
cp -a "$res" "$mnt/res" || exit 91
"$bin" batch "$camp" --out "$mnt/res" --force > "$work/batch.txt" 2>&1
echo $? > "$work/batch.rc"
cp -a "$mnt/res" "$work/after-batch"
mkdir -p "$mnt/grid"
echo earlier > "$mnt/grid/keep.txt"
dd if=/dev/zero of="$mnt/fill" bs=4k 2>/dev/null
"$bin" model grid --out "$mnt/grid" > "$work/grid.txt" 2>&1
echo $? > "$work/grid.rc"
ls -A "$mnt/grid" > "$work/grid.ls"
rm -f "$mnt/fill"
mount -o remount,size=$((size_kb * 4))k "$mnt" || exit 92
"$bin" batch "$camp" --out "$mnt/res" --force --quiet > "$work/rerun.txt" 2>&1
echo $? > "$work/rerun.rc"
cp -a "$mnt/res" "$work/after-rerun"
"#;

#[test]
fn a_full_disk_keeps_what_was_there_and_says_so() {
    let camp = Camp::get().copied_as("full-disk", &["a18c30t150", "a15c30t150"]);
    let c = camp.to_str().unwrap();
    let res = camp.join("res");
    timed(&["batch", c, "--out", res.to_str().unwrap(), "--quiet"]);
    let want = tables(&res);
    let before = support::snapshot(&res);
    let used: usize = before.iter().map(|f| f.1.len().div_ceil(4096) * 4096).sum();
    let work = support::scratch("full-disk-work");
    let script = work.join("full-disk.sh");
    std::fs::write(&script, FULL_DISK).unwrap();
    let size_kb = (used / 1024 + 96).to_string();
    let status = std::process::Command::new("unshare")
        .args(["--map-root-user", "--mount", "bash"])
        .arg(&script)
        .args([env!("CARGO_BIN_EXE_tracker"), c, res.to_str().unwrap()])
        .arg(&work)
        .arg(&size_kb)
        .status()
        .expect("unshare (util-linux) runs the full-disk scenario");
    assert!(
        status.success(),
        "the scenario could not mount its tmpfs: {status}"
    );
    let read = |f: &str| std::fs::read_to_string(work.join(f)).unwrap();
    // The forced batch: refused for want of space, the message says so
    // and names the path; every earlier file as it was.
    let text = read("batch.txt");
    assert_eq!(read("batch.rc").trim(), "2", "{text}");
    assert!(text.contains("No space left on device"), "{text}");
    let after = support::snapshot(&work.join("after-batch"));
    let lock = |v: Vec<(String, Vec<u8>)>| -> Vec<(String, Vec<u8>)> {
        v.into_iter().filter(|f| f.0 != ".tracker.lock").collect()
    };
    assert!(
        lock(after) == lock(before),
        "the full disk changed the results: {text}"
    );
    // The grid: exit 2, the reason, nothing of its own left.
    let text = read("grid.txt");
    assert_eq!(read("grid.rc").trim(), "2", "{text}");
    assert!(text.contains("No space left on device"), "{text}");
    // (The folder's locks' empty files stay: they are no output.)
    let listed: Vec<String> = read("grid.ls")
        .lines()
        .filter(|n| !n.ends_with(".lock") && !n.ends_with(".run-lock"))
        .map(String::from)
        .collect();
    assert_eq!(listed, ["keep.txt"], "{text}");
    // Freed, the batch reruns to the undisturbed outputs.
    assert!(
        matches!(read("rerun.rc").trim(), "0" | "3"),
        "{}",
        read("rerun.txt")
    );
    assert_eq!(tables(&work.join("after-rerun")), want);
    assert!(leftovers(&work.join("after-rerun")).is_empty());
}

/// A calibration on a full disk (a tmpfs filled to its last block, in a
/// mount namespace of its own): the camera file and its JSON twin are
/// staged together, so the old pair stays whole.
const CALIBRATE_FULL: &str = r#"
set -u
bin=$1 stills=$2 rig=$3 old=$4 work=$5
mnt=$work/mnt
mkdir -p "$mnt"
mount -t tmpfs -o size=2048k tmpfs "$mnt" || exit 90
cp "$old/camera.yml" "$old/camera.json" "$mnt/" || exit 91
dd if=/dev/zero of="$mnt/fill" bs=4k 2>/dev/null
"$bin" calibrate "$stills" --rig "$rig" --out "$mnt/camera.yml" --force > "$work/cal.txt" 2>&1
echo $? > "$work/cal.rc"
rm -f "$mnt/fill"
mkdir -p "$work/after"
cp -a "$mnt/." "$work/after/"
"#;

#[test]
fn a_full_disk_keeps_the_camera_file_and_its_twin_together() {
    let c = Camp::get();
    let work = support::scratch("calibrate-full");
    let stills = work.join("stills");
    std::fs::create_dir_all(&stills).unwrap();
    let src = support::opencv_samples();
    for k in (1..=14).filter(|&k| k != 10) {
        let name = format!("left{k:02}.jpg");
        std::fs::copy(src.join(&name), stills.join(&name)).unwrap();
    }
    let rig = work.join("rig.toml");
    std::fs::write(
        &rig,
        "[[board]]\nname = \"sample\"\ninner_corners = [9, 6]\nsquare_mm = 30.0\nrole = \"calibration\"\n",
    )
    .unwrap();
    let old = c.dir.join("calibration");
    let script = work.join("calibrate-full.sh");
    std::fs::write(&script, CALIBRATE_FULL).unwrap();
    let status = std::process::Command::new("unshare")
        .args(["--map-root-user", "--mount", "bash"])
        .arg(&script)
        .arg(env!("CARGO_BIN_EXE_tracker"))
        .args([&stills, &rig, &old, &work])
        .status()
        .expect("unshare (util-linux) runs the full-disk scenario");
    assert!(
        status.success(),
        "the scenario could not mount its tmpfs: {status}"
    );
    let read = |f: &str| std::fs::read_to_string(work.join(f)).unwrap();
    let text = read("cal.txt");
    assert_eq!(read("cal.rc").trim(), "2", "{text}");
    assert!(text.contains("No space left on device"), "{text}");
    for f in ["camera.yml", "camera.json"] {
        assert_eq!(
            std::fs::read(work.join("after").join(f)).unwrap(),
            std::fs::read(old.join(f)).unwrap(),
            "{f} changed on a full disk"
        );
    }
    assert!(
        leftovers(&work.join("after")).is_empty(),
        "{:?}",
        leftovers(&work.join("after"))
    );
}

/// `live --out` on a read-only disk and on a full one (tmpfs mounts in a
/// mount namespace of their own).
const LIVE_FULL: &str = r#"
set -u
bin=$1 video=$2 cam=$3 rig=$4 work=$5
mnt=$work/mnt
mkdir -p "$mnt"
mount -t tmpfs -o size=1024k tmpfs "$mnt" || exit 90
mount -o remount,ro "$mnt" || exit 91
start=$(date +%s%N)
"$bin" live "$video" --calib "$cam" --rig "$rig" --out "$mnt/live" -q > /dev/null 2> "$work/ro.txt"
echo $? > "$work/ro.rc"
echo $(( ($(date +%s%N) - start) / 1000000 )) > "$work/ro.ms"
mount -o remount,rw "$mnt" || exit 92
dd if=/dev/zero of="$mnt/fill" bs=4k 2>/dev/null
"$bin" live "$video" --calib "$cam" --rig "$rig" --out "$mnt/live" -q > /dev/null 2> "$work/full.txt"
echo $? > "$work/full.rc"
ls -A "$mnt" > "$work/full.ls"
"#;

#[test]
fn live_out_fails_at_once_on_a_read_only_disk_and_whole_on_a_full_one() {
    let c = Camp::get();
    let work = support::scratch("live-full");
    let script = work.join("live-full.sh");
    std::fs::write(&script, LIVE_FULL).unwrap();
    let status = std::process::Command::new("unshare")
        .args(["--map-root-user", "--mount", "bash"])
        .arg(&script)
        .arg(env!("CARGO_BIN_EXE_tracker"))
        .arg(c.dir.join("runs/a18c30t150.mp4"))
        .arg(c.dir.join("calibration/camera.yml"))
        .arg(c.dir.join("calibration/rig.toml"))
        .arg(&work)
        .status()
        .expect("unshare (util-linux) runs the scenario");
    assert!(
        status.success(),
        "the scenario could not mount its tmpfs: {status}"
    );
    let read = |f: &str| std::fs::read_to_string(work.join(f)).unwrap();
    // Read-only: refused before the stream, naming the folder.
    assert_eq!(read("ro.rc").trim(), "2", "{}", read("ro.txt"));
    assert!(
        read("ro.txt").contains("Read-only file system"),
        "{}",
        read("ro.txt")
    );
    let ms: u64 = read("ro.ms").trim().parse().unwrap();
    assert!(ms < 2000, "refused after {ms} ms: after the stream?");
    // Full: the OS's reason, once, and no half-written folder.
    let text = read("full.txt");
    assert_eq!(read("full.rc").trim(), "2", "{text}");
    assert_eq!(text.matches("No space left on device").count(), 1, "{text}");
    assert!(!text.contains("out of specification"), "{text}");
    let listed: Vec<String> = read("full.ls")
        .lines()
        .filter(|n| !n.ends_with(".lock") && !n.ends_with(".run-lock"))
        .map(String::from)
        .collect();
    assert_eq!(listed, ["fill"], "{text}");
}
