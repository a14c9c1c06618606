//! Answers the data cannot support are refused or `unclear`, never given
//! with confidence: another run's voltage log, a log in milliseconds, a
//! force log of another clock, an actuation video taken for a compliance
//! run, a calibration too uncertain to measure with; and names from files
//! never become live HTML or spreadsheet formulas.

use crate::support::{self, Camp};
use std::path::Path;

use support::tracker_joined as run;

/// The tiny run's voltage log with its times changed by `f`.
fn log_with_times(c: &Camp, to: &Path, f: impl Fn(f64) -> f64) {
    let text = std::fs::read_to_string(c.dir.join("voltage/a18c30t150.csv")).unwrap();
    let mut lines = text.lines();
    let mut out = format!("{}\n", lines.next().unwrap());
    for l in lines {
        let (t, rest) = l.split_once(',').unwrap();
        out += &format!("{},{rest}\n", f(t.parse().unwrap()));
    }
    std::fs::write(to, out).unwrap();
}

#[test]
fn another_runs_voltage_log_is_unclear_and_one_in_milliseconds_is_refused() {
    let c = Camp::get();
    let dir = support::scratch("other-log");
    // Another run's log: the same protocol, its edges 0.9 s later.
    let other = dir.join("other.csv");
    log_with_times(c, &other, |t| t + 0.9);
    let out = dir.join("r");
    let (code, text) = c.analyse(&out, &["--voltage", other.to_str().unwrap()]);
    assert_eq!(code, Some(3), "{text}");
    let s = support::json(&out.join("a18c30t150/summary.json"));
    assert_eq!(s["class"], "unclear", "{text}");
    assert!(
        s["reason"].as_str().unwrap().contains("another run's log"),
        "{s}"
    );
    // The run's own log is taken (its class is the truth's).
    let (code, text) = c.analyse(&dir.join("own"), &[]);
    assert_eq!(code, Some(0), "{text}");
    // Times in milliseconds: refused, naming the log.
    let ms = dir.join("ms.csv");
    log_with_times(c, &ms, |t| t * 1000.0);
    let (code, text) = c.analyse(&dir.join("ms"), &["--voltage", ms.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{text}");
    assert!(
        text.contains("ms.csv") && text.contains("milliseconds"),
        "{text}"
    );
    assert!(!dir.join("ms/a18c30t150").exists());
}

#[test]
fn a_force_log_of_another_clock_or_an_actuation_video_is_no_compliance_run() {
    let c = Camp::get();
    let dir = support::scratch("not-compliance");
    let d = dir.to_str().unwrap();
    let args = [
        "synth",
        d,
        "--runs",
        "a18c30t150",
        "--duration",
        "0.3",
        "--stills",
        "0",
        "--handheld",
        "0",
        "--compliance",
        "a18c24t140",
        "--quiet",
    ];
    let (code, text) = run(&args, 120);
    assert_eq!(code, Some(0), "{text}");
    let cam = c.p("calibration/camera.yml");
    let rig = dir.join("calibration/rig.toml");
    let video = dir.join("compliance/a18c24t140.mp4");
    let log = dir.join("compliance/a18c24t140_force.csv");
    let comp = |video: &Path, log: &Path, out: &str| {
        run(
            &[
                "compliance",
                video.to_str().unwrap(),
                "--force",
                log.to_str().unwrap(),
                "--calib",
                &cam,
                "--rig",
                rig.to_str().unwrap(),
                "--out",
                dir.join(out).to_str().unwrap(),
            ],
            120,
        )
    };
    let (code, text) = comp(&video, &log, "good");
    assert_eq!(code, Some(0), "{text}");
    // A folder of the run's name that holds no compliance result is never
    // replaced.
    let notes = dir.join("keep/a18c24t140/notes.txt");
    std::fs::create_dir_all(notes.parent().unwrap()).unwrap();
    std::fs::write(&notes, "mine").unwrap();
    let (code, text) = comp(&video, &log, "keep");
    assert_eq!(code, Some(2), "{text}");
    assert!(text.contains("holds no run's results"), "{text}");
    assert_eq!(std::fs::read_to_string(&notes).unwrap(), "mine");
    // The log's clock an hour off.
    let text = std::fs::read_to_string(&log).unwrap();
    let mut lines = text.lines();
    let mut hour = format!("{}\n", lines.next().unwrap());
    for l in lines {
        let (t, rest) = l.split_once(',').unwrap();
        hour += &format!("{},{rest}\n", t.parse::<f64>().unwrap() + 3600.0);
    }
    let shifted = dir.join("hour.csv");
    std::fs::write(&shifted, hour).unwrap();
    let (code, text) = comp(&video, &shifted, "hour");
    assert_eq!(code, Some(2), "{text}");
    assert!(text.contains("hour.csv") && text.contains("10 s"), "{text}");
    // An actuation video with the compliance log.
    let actuation = c.dir.join("runs/a18c30t150.mp4");
    let (code, text) = comp(&actuation, &log, "actuation");
    assert_eq!(code, Some(2), "{text}");
    assert!(text.contains("a18c24t140_force.csv"), "{text}");
    for out in ["hour", "actuation"] {
        assert!(!dir.join(out).join("a18c24t140").exists());
        assert!(!dir.join(out).join("a18c30t150").exists());
    }
}

#[test]
fn a_calibration_too_uncertain_to_measure_with_is_refused() {
    // Three stills of the fixed rig: the reduced lens model (auto) is
    // measured with; the rational one (eight distortion terms from three
    // poses) is refused, and nothing is written.
    let dir = support::scratch("few-poses");
    let d = dir.to_str().unwrap();
    let args = [
        "synth",
        d,
        "--runs",
        "a18c30t150",
        "--duration",
        "0.3",
        "--stills",
        "3",
        "--handheld",
        "0",
        "--quiet",
    ];
    let (code, text) = run(&args, 120);
    assert_eq!(code, Some(0), "{text}");
    let frames = dir.join("calibration/frames");
    let rig = dir.join("calibration/rig.toml");
    let calibrate = |model: &str, out: &Path| {
        run(
            &[
                "calibrate",
                frames.to_str().unwrap(),
                "--rig",
                rig.to_str().unwrap(),
                "--model",
                model,
                "--out",
                out.to_str().unwrap(),
            ],
            120,
        )
    };
    let (code, text) = calibrate("auto", &dir.join("auto.yml"));
    assert_eq!(code, Some(0), "{text}");
    let out = dir.join("rational.yml");
    let (code, text) = calibrate("rational", &out);
    assert_eq!(code, Some(2), "{text}");
    assert!(
        text.contains("past what can be measured") && text.contains("rational"),
        "{text}"
    );
    assert!(!out.exists() && !dir.join("rational.json").exists());
}

#[test]
fn names_from_files_are_escaped_in_html_and_guarded_in_csv() {
    // A results folder whose name is markup.
    let camp = Camp::get().copied_as("markup", &["a18c30t150"]);
    let res = camp.join("res<script>x</script>");
    let (code, text) = support::batch_quietly(&camp, &res);
    assert!(matches!(code, Some(0) | Some(3)), "{text}");
    let html = std::fs::read_to_string(res.join("report.html")).unwrap();
    assert!(!html.contains("<script>"), "live markup in report.html");
    assert!(html.contains("&lt;script&gt;"));
    // A text cell a spreadsheet would run.
    let dir = support::scratch("formula");
    let mut df = polars::prelude::df!(
        "run" => ["=cmd|' /C calc'!A0", "a18c30t150", "+1", "@x", "-2"],
        "v" => [1.0, 2.0, 3.0, 4.0, 5.0],
    )
    .unwrap();
    tracker::io::write_table(&mut df, &dir, "t").unwrap();
    let rows = support::rows(&dir.join("t.csv"));
    let cells: Vec<&str> = rows[1..].iter().map(|r| r[0].as_str()).collect();
    assert_eq!(
        cells,
        ["'=cmd|' /C calc'!A0", "a18c30t150", "'+1", "'@x", "'-2"]
    );
    let back = tracker::io::read_table(&dir.join("t.parquet")).unwrap();
    let names = tracker::io::str_column(&back, "run", &dir.join("t.parquet")).unwrap();
    assert_eq!(names[0], "=cmd|' /C calc'!A0", "Parquet keeps the name");
}

/// A mono-stable run played backwards looks like a run (rest, swing,
/// hold, swing back): only its motion settling before each swing, not
/// after, tells it. Read without a log it is `unclear` (exit 3) for that
/// reason; forwards it is mono-stable (`a_camera_that_held_still_passes`).
#[test]
fn a_mono_stable_run_played_backwards_is_unclear() {
    let (code, text, summary, _) = crate::camera_check::analysed("reverse", "reverse", 18);
    assert_eq!(code, Some(3), "{text}");
    assert_eq!(summary["class"], "unclear", "{text}");
    let reason = summary["reason"].as_str().unwrap();
    assert!(
        reason.contains("the video plays backwards in time"),
        "{reason}"
    );
}

/// A bi-stable run played backwards, from its motion alone: `unclear`,
/// because its motion settles before its swings (it was `latched` with a
/// margin of 0.21 before any check of time's arrow); played forwards it is
/// bi-stable.
#[test]
fn a_run_played_backwards_is_unclear() {
    let dir = support::scratch("backwards");
    let d = dir.to_str().unwrap();
    let args = [
        "synth",
        d,
        "--runs",
        "a15c18t135",
        "--duration",
        "14",
        "--fps",
        "30",
        "--leadin",
        "1",
        "--stills",
        "0",
        "--handheld",
        "0",
        "--quiet",
    ];
    let (code, text) = run(&args, 120);
    assert_eq!(code, Some(0), "{text}");
    let cam = dir.join("camera.yml");
    support::truth_camera(false).write(&cam).unwrap();
    let video = dir.join("runs/a15c18t135.mp4");
    let reversed = dir.join("reversed/a15c18t135.mp4");
    std::fs::create_dir_all(reversed.parent().unwrap()).unwrap();
    let ok = std::process::Command::new("ffmpeg")
        .args(["-v", "error", "-y", "-i"])
        .arg(&video)
        .args(["-vf", "reverse", "-c:v", "libx264", "-crf", "18"])
        .arg(&reversed)
        .status()
        .unwrap()
        .success();
    assert!(ok);
    for (v, class) in [(&video, "bistable"), (&reversed, "unclear")] {
        let out = dir.join(format!("out-{class}"));
        let (_, text) = run(
            &[
                "analyse",
                v.to_str().unwrap(),
                "--calib",
                cam.to_str().unwrap(),
                "--rig",
                dir.join("calibration/rig.toml").to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--no-voltage",
            ],
            120,
        );
        let s = support::json(&out.join("a15c18t135/summary.json"));
        assert_eq!(s["class"], class, "{text}");
        if class == "unclear" {
            assert!(s["reason"].as_str().unwrap().contains("backwards"), "{s}");
        }
    }
}
