//! `tracker compliance` against the truth: the synthetic compliance runs
//! of a mono-stable and a bi-stable design (rope drawn, load-cell log with
//! noise and a clock offset), processed by `batch` from the campaign's
//! compliance/ folder: the stiffness per region within 3 % of the model's
//! and the region boundaries within 0.5 degrees, on both branches; the
//! clock offset found; the report has the section; bad logs (a missing
//! column, no overlap in time) are clear errors that write nothing.

use crate::support;

use support::{json, tracker};

/// The model of the fit test's campaign: a15c18t135 is clearly bi-stable
/// there (rest states at ±31 degrees), a15c21t140 only just (±7.5), and
/// a18c24t140 mono-stable.
const MODEL: [&str; 4] = ["--set", "kappa=1.25", "--set", "E_B=1.7e9"];

/// The matrix: four campaigns of four compliance runs, each campaign its
/// own rope (side, tie point, pulley), frame rate and codec, each run its
/// own drive (1 to 6 deg/s, a constant angle rate, a constant rope speed
/// or smooth, a mid-way hold or none, 1
/// to 5 pulls), load cell (100 to 1000 Hz, 0.1 to 1 mN, or a bi-stable
/// design's peak at 10 to 20 noises; a trigger column or none) and clock.
const MATRIX: [(&str, &str, &str, &str); 4] = [
    (
        "a18c24t140,a15c18t135,a18c21t145,a15c21t135",
        "20",
        "mp4",
        "5",
    ),
    (
        "a15c27t140,a15c21t140,a18c30t145,a18c18t140",
        "15",
        "mp4",
        "6",
    ),
    (
        "a18c21t140,a15c24t135,a15c30t150,a18c18t135",
        "25",
        "avi",
        "7",
    ),
    (
        "a18c24t140,a15c21t140,a15c21t145,a15c24t135",
        "30",
        "mp4",
        "9",
    ),
];

/// What one run's check found, for the summary.
#[derive(Default)]
struct Tally {
    runs: usize,
    regions: usize,
    by_se: usize,
    edges: usize,
    edges_by_se: usize,
    worst_offset_ms: f64,
    worst_stiffness: f64,
    worst_edge_deg: f64,
    worst_loop_se: f64,
    worst_clock_se: f64,
    clocks_by_se: usize,
    refused: usize,
}

/// `tracker compliance` on a matrix run with its true clock offset given.
fn given_offset(camp: &std::path::Path, out: &std::path::Path, run: &str) {
    let truth = json(&camp.join(format!("truth/compliance_{run}.json")));
    assert!(
        truth["trigger"] == false && truth["signal_to_noise"].as_f64().unwrap() <= 25.0,
        "{run}: refused though its log has a trigger or a strong pull"
    );
    let video = ["mp4", "avi"]
        .iter()
        .map(|e| camp.join(format!("compliance/{run}.{e}")))
        .find(|p| p.is_file())
        .unwrap();
    let log = camp.join(format!("compliance/{run}_force.csv"));
    let offset = format!("{}", truth["log_offset_s"].as_f64().unwrap());
    let (rig, cam) = (
        camp.join("calibration/rig.toml"),
        out.join("calibration/camera.yml"),
    );
    let to = out.join("compliance");
    let mut extra = vec!["--offset", &offset, "-q"];
    extra.extend(MODEL);
    let (code, _, err) = compliance(&video, &log, [&rig, &cam, &to], &extra);
    assert_eq!(code, Some(0), "{run} with --offset: {err}");
}

/// `tracker compliance VIDEO --load-cell LOG` with a rig, a camera file,
/// a results folder and more flags.
fn compliance(
    video: &std::path::Path,
    log: &std::path::Path,
    [rig, cam, out]: [&std::path::Path; 3],
    extra: &[&str],
) -> (Option<i32>, String, String) {
    let mut args = vec![
        "compliance",
        video.to_str().unwrap(),
        "--load-cell",
        log.to_str().unwrap(),
        "--rig",
        rig.to_str().unwrap(),
        "--calib",
        cam.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(extra);
    tracker(&args)
}

#[test]
fn compliance_matrix_matches_the_truth() {
    let dir = support::scratch("compliance");
    let mut tally = Tally::default();
    for (i, (designs, fps, format, seed)) in MATRIX.iter().enumerate() {
        let camp = dir.join(format!("c{i}"));
        let c = camp.to_str().unwrap();
        let mut args = vec![
            "synth",
            c,
            "--runs",
            "a18c30t150",
            "--periods",
            "1",
            "--preset",
            "540p",
            "--fps",
            fps,
            "--format",
            format,
            "--compliance",
            designs,
            "--handheld",
            "8",
            "--seed",
            seed,
            "-q",
        ];
        args.extend(MODEL);
        let (code, _, err) = tracker(&args);
        assert_eq!(code, Some(0), "{err}");
        let out = camp.join("results");
        let mut args = vec!["batch", c, "--out", out.to_str().unwrap(), "-q"];
        args.extend(MODEL);
        let (code, _, err) = tracker(&args);
        assert!(!err.contains("warning: "), "{err}");
        // A record too weak to fix the clock (a slow pull near ten
        // noises, no trigger) is refused, and the run goes again with
        // the offset given, as a lab that measured it would.
        let refused: Vec<&str> = designs
            .split(',')
            .filter(|run| err.contains(&format!("run {run} failed: ")))
            .collect();
        assert!(
            code == Some(0) || code == Some(3) || !refused.is_empty(),
            "batch: {err}"
        );
        for run in &refused {
            assert!(
                err.contains("the record does not fix the log's clock"),
                "{err}"
            );
            given_offset(&camp, &out, run);
            tally.refused += 1;
        }
        for run in designs.split(',') {
            check_run(&camp, &out, run, &mut tally);
        }
    }
    println!(
        "{} runs ({} records too weak for the clock, given it; {} clocks stated over 3.3 ms): {} regions of 2 degrees or more, {} with a stated error over 1 % (held to 3 of it); {} inner edges, {} beyond 0.5 deg (within 3 stated errors); worst clock {:.1} ms ({:.1} of its stated errors), stiffness {:.2} %, edge {:.2} deg; largest loop {:.1} of its stated errors",
        tally.runs, tally.refused, tally.clocks_by_se, tally.regions, tally.by_se, tally.edges, tally.edges_by_se,
        tally.worst_offset_ms, tally.worst_clock_se, 100.0 * tally.worst_stiffness,
        tally.worst_edge_deg, tally.worst_loop_se
    );
    assert_eq!(tally.runs, 16);
    assert!(
        tally.refused * 12 <= tally.runs,
        "{} records refused",
        tally.refused
    );
    assert!(
        tally.clocks_by_se * 6 <= tally.runs,
        "{} clocks stated over 3.3 ms",
        tally.clocks_by_se
    );
    // Stated errors over 1 % or edges beyond 0.5 degrees only where the
    // data cannot do better (the weakest pulls).
    assert!(tally.by_se * 5 <= tally.regions && tally.edges_by_se * 10 <= tally.edges.max(1));
    let out = dir.join("c0/results");
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        html.contains("<h2>Compliance</h2>") && html.contains("a15c18t135: moment against angle")
    );
    let table = support::rows(&out.join("compliance/a18c24t140/compliance.csv"));
    assert_eq!(
        table[0],
        ["t_s", "alpha_deg", "force_N", "moment_Nm", "branch", "ok"]
    );
    for run in ["a18c24t140", "a15c18t135"] {
        crate::print::assert_print_ready(
            &out.join(format!("compliance/{run}/compliance.pdf")),
            &["loading", "unloading"],
        );
    }
    bad_logs(&dir.join("c0"));
}

/// One run of the matrix against its truth: the clock within 10 ms (and
/// its stated error); every region's stiffness within 3 % of the model's
/// over the same range where its stated error is 1 % or less, and within
/// 3 stated errors (or 3 %) always (stated errors over 1 %: at most one
/// in five); the edges within 0.5 degrees, or else within 3 stated
/// errors (at most one in ten); the pulls counted and agreeing within
/// their spread; no loop beyond 4 of its stated errors (the tracking's
/// direction-dependent error is in them at its measured size, which
/// leaves them about a third too small on the slowest drives).
fn check_run(camp: &std::path::Path, out: &std::path::Path, run: &str, tally: &mut Tally) {
    let truth = json(&camp.join(format!("truth/compliance_{run}.json")));
    let got = json(&out.join(format!("compliance/{run}/compliance.json")));
    let f = |v: &serde_json::Value, key: &str| v[key].as_f64().unwrap_or(f64::NAN);
    let r = &truth["ramp"];
    let (offset, se, true_offset) = (
        f(&got, "log_offset_s"),
        f(&got, "log_offset_se_s"),
        f(&truth, "log_offset_s"),
    );
    println!(
        "{run}: rope {:+}, {} pull(s) {:.1} deg/s {}{}, cell {:.0} Hz {:.2} mN ({:.0} noises{}); clock {:+.1} ± {:.1} ms off ({})",
        truth["direction"], r["pulls"], f(r, "speed_deg_per_s"),
        r["profile"].as_str().unwrap(),
        if f(r, "mid_hold_s") > 0.0 { " with a hold" } else { "" },
        f(&truth, "log_rate_hz"), 1e3 * f(&truth, "force_noise_n"), f(&truth, "signal_to_noise"),
        if truth["trigger"] == true { ", trigger" } else { "" },
        1e3 * (offset - true_offset), 1e3 * se, got["log_offset_from"]
    );
    let err = (offset - true_offset).abs();
    let from = if got["log_offset_from"] == "given" {
        "given"
    } else if truth["trigger"] == true {
        "trigger"
    } else {
        "record"
    };
    assert_eq!(got["log_offset_from"], from, "{run}");
    // Within 10 ms where the record states 3.3 ms or better; a slow pull
    // at ten noises states more, and is held to its statement.
    let se = if from == "given" { 0.0 } else { se };
    assert!(
        err < 4.0 * se + 1e-3,
        "{run}: offset {offset} ± {se} vs {true_offset}"
    );
    if se < 0.0033 {
        assert!(err < 0.01, "{run}: offset {offset} ± {se} vs {true_offset}");
    } else {
        tally.clocks_by_se += 1;
    }
    assert!(
        got["warnings"].as_array().unwrap().is_empty(),
        "{run}: {}",
        got["warnings"]
    );
    tally.worst_offset_ms = tally.worst_offset_ms.max(1e3 * err);
    tally.runs += 1;
    // The synthetic rig is elastic: no loop beyond its stated error.
    let h = &got["hysteresis"];
    let (area, area_se) = (f(h, "loop_area_mJ"), f(h, "loop_area_se_mJ"));
    let (gap, gap_se) = (f(h, "largest_gap_Nm"), f(h, "largest_gap_se_Nm"));
    assert!(
        area.abs() < 4.0 * area_se,
        "{run}: loop {area} ± {area_se} mJ"
    );
    tally.worst_loop_se = tally.worst_loop_se.max(area.abs() / area_se);
    tally.worst_clock_se = tally.worst_clock_se.max(err / se);
    // The largest gap is the largest of many bins' and holds the
    // tracking's own direction-dependent error (a few hundredths of a
    // degree on a steep flank): within its error, or under 1 % of the
    // moment's range.
    let table = support::rows(&out.join(format!("compliance/{run}/compliance.csv")));
    let peak = table[1..]
        .iter()
        .filter_map(|r| r[3].parse::<f64>().ok())
        .fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(
        gap < (4.5 * gap_se).max(0.01 * peak),
        "{run}: gap {gap} ± {gap_se}, peak {peak}"
    );
    let t = truth["regions"].as_array().unwrap();
    let g = got["regions"].as_array().unwrap();
    for branch in ["loading", "unloading"] {
        let mine: Vec<&serde_json::Value> = g.iter().filter(|r| r["branch"] == branch).collect();
        assert_eq!(mine.len(), t.len(), "{run} {branch}: {g:?}");
        for (m, t) in mine.iter().zip(t) {
            let (k, k_se, model) = (
                f(m, "stiffness_Nm_per_deg"),
                f(m, "stiffness_se_Nm_per_deg"),
                f(m, "predicted_Nm_per_deg"),
            );
            let rel = (k - model) / model;
            println!(
                "  {branch}: {:.2}..{:.2} deg (truth {:.2}..{:.2}), {k:.4e} ± {k_se:.1e} N m/deg (model {:+.2} %)",
                f(m, "from_deg"), f(m, "to_deg"), f(t, "from_deg"), f(t, "to_deg"), 100.0 * rel
            );
            if f(m, "to_deg") - f(m, "from_deg") >= 2.0 {
                tally.regions += 1;
                if k_se > 0.01 * model.abs() {
                    tally.by_se += 1;
                } else {
                    assert!(rel.abs() < 0.03, "{run} {branch}: {k} vs {model}");
                    tally.worst_stiffness = tally.worst_stiffness.max(rel.abs());
                }
                assert!(
                    (k - model).abs() < 3.0 * k_se.max(0.01 * model.abs()),
                    "{run} {branch}: {k} ± {k_se} vs {model}"
                );
            }
            for key in ["from", "to"] {
                let d = (f(m, &format!("{key}_deg")) - f(t, &format!("{key}_deg"))).abs();
                let se = f(m, &format!("{key}_se_deg"));
                if se.is_finite() {
                    tally.edges += 1;
                }
                tally.worst_edge_deg = tally.worst_edge_deg.max(d);
                if d >= 0.5 {
                    tally.edges_by_se += 1;
                    assert!(
                        d < 3.0 * se,
                        "{run} {branch}: {key} edge {d} deg off, ± {se}"
                    );
                }
            }
            // Repeated pulls agree with the pooled fit within their spread.
            let pulls = m["pulls"].as_u64().unwrap();
            assert_eq!(pulls, r["pulls"].as_u64().unwrap(), "{run} {branch}: pulls");
            if pulls >= 2 {
                let (mean, sd) = (f(m, "pull_mean_Nm_per_deg"), f(m, "pull_sd_Nm_per_deg"));
                assert!(
                    (mean - k).abs() < 3.0 * sd.max(1e-3 * k.abs()),
                    "{run} {branch}: pulls {mean} ± {sd} vs {k}"
                );
            }
        }
    }
}

/// Bad logs, a given offset and a rig without a rope, on the first
/// campaign's a18c24t140.
fn bad_logs(dir: &std::path::Path) {
    let out = dir.join("results");
    // Bad logs: named, exit 2, nothing written.
    let video = dir.join("compliance/a18c24t140.mp4");
    let rig = dir.join("calibration/rig.toml");
    let cam = out.join("calibration/camera.yml");
    let bad_out = dir.join("bad");
    let no_force = dir.join("no_force.csv");
    std::fs::write(&no_force, "t_s,load\n0,0\n").unwrap();
    let late = dir.join("late.csv");
    let rows: String = (0..150)
        .map(|k| {
            format!(
                "{},{}\n",
                1000.0 + k as f64 * 0.01,
                0.001 * (k as f64 - 50.0).max(0.0)
            )
        })
        .collect();
    std::fs::write(&late, format!("t_s,force_N\n{rows}")).unwrap();
    // The run's own log drowned in noise: its pull 5 times the noise.
    let weak = dir.join("weak.csv");
    let own = support::rows(&dir.join("compliance/a18c24t140_force.csv"));
    let force: Vec<f64> = own[1..].iter().map(|r| r[1].parse().unwrap()).collect();
    let swing = force.iter().fold(0.0f64, |m, f| m.max(*f)) - force[0];
    let mut seed = 3u64;
    let noisy: String = own[1..]
        .iter()
        .zip(&force)
        .map(|(r, f)| {
            // Uniform noise of standard deviation swing / 5.
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            format!("{},{}\n", r[0], f + 3.4641 * swing / 5.0 * u)
        })
        .collect();
    std::fs::write(&weak, format!("t_s,force_N\n{noisy}")).unwrap();
    let compliance_of = |video: &std::path::Path, log: &std::path::Path, extra: &[&str]| {
        compliance(video, log, [&rig, &cam, &bad_out], extra)
    };
    // `tracker compliance` on the video with a log, a rig and more flags.
    let compliance = |log: &std::path::Path, rig: &std::path::Path, extra: &[&str]| {
        compliance(&video, log, [rig, &cam, &bad_out], extra)
    };
    // The run's own log in other units: grams-force and millinewtons are
    // refused naming the unit that explains the stiffness; a NaN force is
    // refused naming its row (below); given the unit, the stiffness is the
    // newton log's.
    let scaled = |name: &str, per_newton: f64, nan_row: Option<usize>| {
        let path = dir.join(name);
        let body: String = own[1..]
            .iter()
            .zip(&force)
            .enumerate()
            .map(|(i, (r, f))| match nan_row {
                Some(k) if k == i => format!("{},NaN\n", r[0]),
                _ => format!("{},{}\n", r[0], f * per_newton),
            })
            .collect();
        std::fs::write(&path, format!("t_s,force_N\n{body}")).unwrap();
        path
    };
    let grams = scaled("grams.csv", 1.0 / 9.80665e-3, None);
    let milli = scaled("milli.csv", 1e3, None);
    let nan = scaled("nan.csv", 1.0, Some(41));
    let own_log = dir.join("compliance/a18c24t140_force.csv");
    for (log, says) in [
        (&no_force, "missing column 'force_N'"),
        (&late, "more than the 10 s"),
        (&weak, "times its noise"),
        (&grams, "reads as gf, not N (give --force-unit gf)"),
        (&milli, "reads as mN, not N (give --force-unit mN)"),
        (&nan, "column 'force_N', row 42: NaN is not a finite number"),
    ] {
        let (code, _, err) = compliance(log, &rig, &[]);
        assert_eq!(code, Some(2), "{err}");
        assert!(
            err.contains(says) && err.contains(log.file_name().unwrap().to_str().unwrap()),
            "{err}"
        );
        assert!(!bad_out.join("a18c24t140").exists());
    }
    let stiffness = |log: &std::path::Path, extra: &[&str], out: &str| {
        let out = dir.join(out);
        let (code, _, err) =
            crate::compliance_truth::compliance(&video, log, [&rig, &cam, &out], extra);
        assert_eq!(code, Some(0), "{err}");
        let j = json(&out.join("a18c24t140/compliance.json"));
        (
            j["regions"][0]["stiffness_Nm_per_deg"].as_f64().unwrap(),
            err,
        )
    };
    let (in_newtons, _) = stiffness(&own_log, &["-q"], "unit-n");
    let (in_grams, _) = stiffness(&grams, &["-q", "--force-unit", "gf"], "unit-gf");
    // The same log in other numbers: the same stiffness, within its
    // rounding in the CSV (the clock and regions refitted).
    assert!(
        (in_grams / in_newtons - 1.0).abs() < 1e-3,
        "{in_grams} vs {in_newtons}"
    );
    // The unit stated, the stiffness kept with a warning.
    let (kept, warned) = stiffness(&grams, &["-q", "--force-unit", "N"], "unit-kept");
    assert!(
        (kept / in_newtons - 1.0 / 9.80665e-3).abs() < 1e-3 * kept / in_newtons,
        "{kept}"
    );
    assert!(
        warned.contains("times the model's, with the force in N as --force-unit says"),
        "{warned}"
    );
    // A known offset given: used as it is, said so, no standard error.
    let truth = json(&dir.join("truth/compliance_a18c24t140.json"));
    let given = format!("{}", truth["log_offset_s"].as_f64().unwrap());
    let (code, out_text, err) = compliance(&own_log, &rig, &["--offset", &given, "-q"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(out_text.contains("(given)"), "{out_text}");
    let g = json(&bad_out.join("a18c24t140/compliance.json"));
    assert_eq!(g["log_offset_from"], "given");
    assert!(g["log_offset_se_s"].is_null() && g["regions"].as_array().unwrap().len() == 2);
    // The log's old spelling, --force LOG: still taken, with a warning.
    let old_spelling = [
        "compliance",
        video.to_str().unwrap(),
        "--force",
        own_log.to_str().unwrap(),
        "--rig",
        rig.to_str().unwrap(),
        "--calib",
        cam.to_str().unwrap(),
        "--out",
        bad_out.to_str().unwrap(),
        "--offset",
        &given,
        "-q",
    ];
    let (code, _, err) = tracker(&[&old_spelling[..], &MODEL[..]].concat());
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("old spelling of --load-cell"), "{err}");
    // Another video of the same name: refused, naming both, untouched;
    // --force gets past the rule.
    let other = dir.join("other/a18c24t140.mp4");
    support::cut_video(&video, 6.0, &other);
    let before_other = support::snapshot(&bad_out);
    let (code, _, err) = compliance_of(&other, &own_log, &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("holds the results of another video") && err.contains("--force"),
        "{err}"
    );
    assert!(support::snapshot(&bad_out) == before_other);
    let (_, _, err) = compliance_of(&other, &own_log, &["--force"]);
    assert!(!err.contains("holds the results of another video"), "{err}");
    std::fs::remove_dir_all(bad_out.join("a18c24t140")).unwrap();
    // A trigger 60 ms late: used (the clock is the lab's), and the record's
    // disagreement warned of; a named trigger column that never rises
    // is refused.
    let true_offset = truth["log_offset_s"].as_f64().unwrap();
    let with_trigger = |name: &str, at: f64| {
        let path = dir.join(name);
        let text: String = own[1..]
            .iter()
            .map(|r| {
                let t: f64 = r[0].parse().unwrap();
                format!("{},{},{}\n", r[0], r[1], if t >= at { 5 } else { 0 })
            })
            .collect();
        std::fs::write(&path, format!("t_s,force_N,camera\n{text}")).unwrap();
        path
    };
    let late_trigger = with_trigger("late_trigger.csv", true_offset + 0.06);
    let (code, _, err) = compliance(&late_trigger, &rig, &["--trigger-column", "camera", "-q"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("warning: ") && err.contains("the trigger puts"),
        "{err}"
    );
    let g = json(&bad_out.join("a18c24t140/compliance.json"));
    assert_eq!(g["log_offset_from"], "trigger");
    assert!((g["log_offset_s"].as_f64().unwrap() - true_offset - 0.06).abs() < 0.01);
    assert_eq!(g["warnings"].as_array().unwrap().len(), 1);
    std::fs::remove_dir_all(bad_out.join("a18c24t140")).unwrap();
    let flat = with_trigger("flat_trigger.csv", f64::INFINITY);
    let (code, _, err) = compliance(&flat, &rig, &["--trigger-column", "camera"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("flat_trigger.csv") && err.contains("'camera' never rises"),
        "{err}"
    );
    assert!(!bad_out.join("a18c24t140").exists());
    // A rig without the rope is refused by name.
    let plain = dir.join("plain_rig.toml");
    std::fs::write(&plain, tracker::rig::Rig::default().to_toml()).unwrap();
    let (code, _, err) = compliance(&own_log, &plain, &[]);
    assert_eq!(code, Some(2));
    assert!(
        err.contains("plain_rig.toml") && err.contains("[rope]"),
        "{err}"
    );
}
