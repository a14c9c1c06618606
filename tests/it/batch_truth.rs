//! `tracker batch` and `tracker merge` end to end on a synthetic campaign:
//! classes and peaks against the truth, an interrupted batch resumed, two
//! shards merged into the same tables as one batch, and bad campaigns.
//! The 32-run campaign's responses come from the model with kappa = 1.25
//! and E_B = 1.7 GPa, and `tracker model fit` on its table recovers both
//! from the calibrated preset (within 2 %, the standard errors covering
//! the truth, every class right afterwards).

use crate::support;

use std::path::{Path, PathBuf};

const RUNS: &str = "a15c18t135,a18c30t150,a15c24t140,a18c18t145,a15c30t150,a18c21t135";

/// The tracker binary: exit code and everything it printed.
fn tracker(args: &[&str]) -> (Option<i32>, String) {
    support::tracker_joined(args, 600)
}

/// Synthesises a campaign (short runs at 15 fps, default effects) into a
/// fresh folder; `runs` are the synth arguments choosing the runs.
fn campaign(name: &str, runs: &[&str]) -> PathBuf {
    let dir = support::scratch(name);
    let d = dir.to_str().unwrap();
    let mut args = vec!["synth", d];
    args.extend_from_slice(runs);
    args.extend_from_slice(&[
        "--duration",
        "10.5",
        "--leadin",
        "1",
        "--fps",
        "15",
        "--stills",
        "3",
        "--handheld",
        "0",
        "--quiet",
    ]);
    let (code, out) = tracker(&args);
    assert_eq!(code, Some(0), "{out}");
    dir
}

/// Every run's class in `res/campaign.csv` against the truth of `camp`;
/// returns the worst plateau error against the response's target (degrees).
fn check_against_truth(camp: &Path, res: &Path) -> f64 {
    let truth = rows(&camp.join("truth/runs.csv"));
    let got = rows(&res.join("campaign.csv"));
    assert_eq!(got.len(), truth.len());
    let col = |t: &[Vec<String>], name: &str| t[0].iter().position(|h| h == name).unwrap();
    let mut worst: f64 = 0.0;
    for g in &got[1..] {
        let t = truth.iter().find(|t| t[0] == g[0]).unwrap();
        assert_eq!(g[col(&got, "class")], t[col(&truth, "class")], "{}", g[0]);
        let side = |name: &str| g[col(&got, name)].parse::<f64>().unwrap().abs();
        let plateau = 0.5 * (side("plateau_left_deg") + side("plateau_right_deg"));
        let want: f64 = t[col(&truth, "peak_deg")].parse().unwrap();
        worst = worst.max((plateau - want).abs());
    }
    worst
}

use support::{json, rows};

#[test]
fn campaign_end_to_end() {
    let camp = campaign("batch-campaign", &["--runs", RUNS]);
    let c = camp.to_str().unwrap();
    let res = support::scratch("batch-out");
    let r = res.to_str().unwrap();
    let (code, out) = tracker(&["batch", c, "--out", r, "--quiet"]);
    assert_eq!(code, Some(0), "{out}");
    // Classes and peaks against the truth.
    assert!(check_against_truth(&camp, &res) < 0.2);
    for f in [
        "campaign.parquet",
        "report.html",
        "plateau_vs_c.png",
        "plateau_vs_t.pdf",
        "measured_vs_predicted.png",
    ] {
        assert!(res.join(f).is_file(), "{f}");
    }
    let html = std::fs::read_to_string(res.join("report.html")).unwrap();
    assert!(html.contains("data:image/png;base64,") && html.contains("a15c18t135"));
    let reference = std::fs::read_to_string(res.join("campaign.csv")).unwrap();

    // Interrupted: one run lost its manifest mid-way (killed), another's
    // outputs are gone. The rerun redoes exactly those two.
    std::fs::remove_file(res.join("a18c30t150/manifest.json")).unwrap();
    std::fs::write(res.join("a18c30t150/summary.json"), b"{ half-writ").unwrap();
    std::fs::remove_dir_all(res.join("a15c24t140")).unwrap();
    let (code, out) = tracker(&["batch", c, "--out", r]);
    assert_eq!(code, Some(0), "{out}");
    assert!(out.contains("2 analysed, 4 up to date"), "{out}");
    assert_eq!(
        std::fs::read_to_string(res.join("campaign.csv")).unwrap(),
        reference
    );
    // Nothing to do.
    let (code, out) = tracker(&["batch", c, "--out", r]);
    assert!(
        code == Some(0) && out.contains("0 analysed, 6 up to date"),
        "{out}"
    );

    // Two shards, merged, give the same table.
    let sh = support::scratch("batch-shards");
    let s = sh.to_str().unwrap();
    for k in ["0/2", "1/2"] {
        let (code, out) = tracker(&["batch", c, "--out", s, "--shard", k, "--quiet"]);
        assert_eq!(code, Some(0), "{out}");
    }
    assert!(!sh.join("campaign.csv").exists(), "shards do not merge");
    let (code, out) = tracker(&["merge", s, "--quiet"]);
    assert_eq!(code, Some(0), "{out}");
    assert_eq!(
        std::fs::read_to_string(sh.join("campaign.csv")).unwrap(),
        reference
    );

    // Another layout, described by a campaign file (paths relative to it).
    std::fs::write(
        camp.join("other.toml"),
        "rig = \"calibration/rig.toml\"\nframes = \"calibration/frames\"\n\
         [[run]]\nparams = \"a15c18t135\"\nvideo = \"runs/a15c18t135.mp4\"\nvoltage = \"voltage/a15c18t135.csv\"\n\
         [[run]]\nvideo = \"runs/a18c30t150.mp4\"\nvoltage = \"voltage/a18c30t150.csv\"\n",
    )
    .unwrap();
    let other = support::scratch("batch-file");
    let (code, out) = tracker(&[
        "batch",
        camp.join("other.toml").to_str().unwrap(),
        "--out",
        other.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{out}");
    assert!(out.contains("2 analysed"), "{out}");
    let merged = rows(&other.join("campaign.csv"));
    let full = rows(&res.join("campaign.csv"));
    for m in &merged[1..] {
        assert_eq!(Some(m), full.iter().find(|f| f[0] == m[0]), "{}", m[0]);
    }

    // A run that cannot be processed is reported with its cause; the others
    // go on; the exit code says so.
    std::fs::write(camp.join("runs/a15c21t150.mp4"), b"not a video").unwrap();
    let (code, out) = tracker(&["batch", c, "--out", r]);
    assert_eq!(code, Some(2), "{out}");
    assert!(
        out.contains("a15c21t150 failed") && out.contains("0 analysed, 6 up to date, 1 failed"),
        "{out}"
    );
}

#[test]
fn bad_campaigns_are_named() {
    let empty = support::scratch("batch-empty");
    std::fs::create_dir_all(empty.join("runs")).unwrap();
    let (code, out) = tracker(&[
        "batch",
        empty.to_str().unwrap(),
        "--out",
        empty.join("r").to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2));
    assert!(
        out.contains("rig.toml") || out.contains("no run videos"),
        "{out}"
    );
    // A name that names no design is a run of unknown design; two files
    // of one run are reported; a missing calibration stops the batch with
    // a message.
    let d = support::scratch("batch-names");
    std::fs::create_dir_all(d.join("runs")).unwrap();
    std::fs::create_dir_all(d.join("calibration")).unwrap();
    std::fs::write(
        d.join("calibration/rig.toml"),
        tracker::rig::Rig::default().to_toml(),
    )
    .unwrap();
    for f in [
        "a15c18t135.mp4",
        "a15c18t135.avi",
        "test_run.mp4",
        "a18c30t150.mp4",
    ] {
        std::fs::write(d.join("runs").join(f), b"x").unwrap();
    }
    // A macOS twin (skipped with a note), a link to nothing, a FIFO and a
    // link to /dev/zero (each a problem with why, never silently dropped).
    std::fs::write(d.join("runs/._a18c30t150.mp4"), b"x").unwrap();
    std::os::unix::fs::symlink(d.join("nowhere.mp4"), d.join("runs/gone.mp4")).unwrap();
    std::os::unix::fs::symlink("/dev/zero", d.join("runs/zero.mp4")).unwrap();
    let fifo = d.join("runs/pipe.mp4");
    let ok = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(ok.success());
    let found = tracker::batch::discover(&d).unwrap();
    let (jobs, problems) = (&found.jobs, &found.problems);
    let names: Vec<&str> = jobs.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["a18c30t150", "test_run"]);
    assert!(jobs[1].design.is_none());
    assert!(problems
        .iter()
        .any(|p| p.contains("a15c18t135") && p.contains("more than once")));
    for (file, says) in [
        ("gone.mp4", "symbolic link to nothing"),
        ("zero.mp4", "a device, a pipe or a socket"),
        ("pipe.mp4", "a device, a pipe or a socket"),
    ] {
        assert!(
            problems
                .iter()
                .any(|p| p.contains(file) && p.contains(says)),
            "{file}: {problems:?}"
        );
    }
    assert!(
        found
            .notes
            .iter()
            .any(|n| n.contains("._a18c30t150.mp4") && n.contains("hidden")),
        "{:?}",
        found.notes
    );
    let (code, out) = tracker(&[
        "batch",
        d.to_str().unwrap(),
        "--out",
        d.join("r").to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2));
    assert!(out.contains("no calibration"), "{out}");
}

/// All 32 runs of the default campaign (short runs at 960 x 540 and 15 fps,
/// default noise and H.264), their class and angles from the model: every
/// class right, every peak within 0.2 degrees of the truth.
#[test]
fn all_32_runs_of_a_campaign_and_the_model_fitted_to_them() {
    let camp = campaign(
        "batch-32",
        &[
            "--campaign",
            "--preset",
            "540p",
            "--set",
            "kappa=1.25",
            "--set",
            "E_B=1.7e9",
        ],
    );
    let res = support::scratch("batch-32-out");
    let (code, out) = tracker(&[
        "batch",
        camp.to_str().unwrap(),
        "--out",
        res.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, Some(0), "{out}");
    assert_eq!(rows(&res.join("campaign.csv")).len(), 33);
    let worst = check_against_truth(&camp, &res);
    eprintln!("32 runs: worst peak error {worst:.4} deg");
    assert!(worst < 0.2);
    fit_recovers_the_model(&res);
}

/// `tracker model fit` on the campaign table `res/campaign.parquet`:
/// kappa and E_B against the truth, `fitted.toml` read back, bad input.
fn fit_recovers_the_model(res: &Path) {
    let table = res.join("campaign.parquet");
    let t = table.to_str().unwrap();
    let (code, out) = tracker(&["model", "fit", t, "--free", "kappa,E_B", "-q"]);
    assert_eq!(code, Some(0), "fit: {out}");
    println!("{out}");
    let fit = json(&res.join("fit/fit.json"));
    for (k, (name, truth)) in [("kappa", 1.25), ("E_B", 1.7e9)].iter().enumerate() {
        let f = &fit["free"][k];
        assert_eq!(f["name"], *name);
        let (v, se) = (
            f["fitted"].as_f64().unwrap(),
            f["std_error"].as_f64().unwrap(),
        );
        let rel = (v - truth) / truth;
        println!(
            "{name}: fitted {v:e} (truth {truth:e}, {:+.3} %), se {se:e}, error {:.2} se",
            100.0 * rel,
            (v - truth) / se
        );
        assert!(rel.abs() < 0.02, "{name} {v} not within 2 % of {truth}");
        assert!(
            (v - truth).abs() < 2.0 * se,
            "{name}: the standard error {se} does not cover the truth {truth} (fitted {v})"
        );
    }
    let runs = fit["runs"].as_u64().unwrap();
    assert_eq!(runs, 32, "every run classified and used");
    assert_eq!(fit["classes_right_after"].as_u64().unwrap(), runs);
    assert!(fit["classes_right_before"].as_u64().unwrap() < runs);
    assert!(fit["rms_plateau_after_deg"].as_f64().unwrap() < 0.1);
    assert!(fit["rms_plateau_before_deg"].as_f64().unwrap() > 1.0);
    // The rolls' force and the beam's stiffness trade against each other;
    // only the plate's weight tells them apart: the fit says so.
    let warnings = fit["warnings"].to_string();
    assert!(warnings.contains("correlated"), "{warnings}");
    for f in [
        "fit_plateau_vs_c.png",
        "fit_plateau_vs_c.pdf",
        "fit_runs.parquet",
    ] {
        assert!(res.join("fit").join(f).is_file(), "{f}");
    }
    crate::print::assert_print_ready(&res.join("fit/fit_plateau_vs_c.pdf"), &["model fitted"]);
    // fitted.toml is the fitted model: the one-design command reproduces
    // the fit's own prediction for a run.
    let rows = rows(&res.join("fit/fit_runs.csv"));
    let col = |n: &str| rows[0].iter().position(|c| c == n).unwrap();
    let row = rows.iter().find(|r| r[0] == "a15c21t140").unwrap();
    let after: f64 = row[col("after_plateau_deg")].parse().unwrap();
    let toml = res.join("fit/fitted.toml");
    let one = res.join("one");
    let (code, out) = tracker(&[
        "model",
        "--params",
        "a15c21t140",
        "--model-file",
        toml.to_str().unwrap(),
        "--out",
        one.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(code, Some(0), "{out}");
    let peak = -json(&one.join("a15c21t140.json"))["peak_deg"]
        .as_f64()
        .unwrap();
    assert!(
        (peak - after).abs() < 1e-6,
        "fitted.toml gives {peak}, the fit {after}"
    );

    // Bad input: named, exit 2, nothing written.
    let bad = res.join("bad_fit");
    let b = bad.to_str().unwrap();
    for (free, says) in [
        ("kapa", "no such model parameter"),
        ("kappa=2:1", "LO < HI"),
        ("segments", "whole number"),
        ("l_cr=0.02:0.03", "outside its bounds"),
    ] {
        let (code, out) = tracker(&["model", "fit", t, "--free", free, "--out", b]);
        assert_eq!(code, Some(2), "--free {free}: {out}");
        assert!(out.contains(says), "--free {free}: {out}");
    }
    let missing = res.join("nope.parquet");
    let (code, out) = tracker(&[
        "model",
        "fit",
        missing.to_str().unwrap(),
        "--free",
        "kappa",
        "--out",
        b,
    ]);
    assert_eq!(code, Some(2));
    assert!(out.contains("nope.parquet"), "{out}");
    let truncated = res.join("truncated.csv");
    std::fs::write(&truncated, "run,a_mm,c_mm\na15c18t135,15,18\n").unwrap();
    let (code, out) = tracker(&[
        "model",
        "fit",
        truncated.to_str().unwrap(),
        "--free",
        "kappa",
        "--out",
        b,
    ]);
    assert_eq!(code, Some(2));
    assert!(
        out.contains("truncated.csv") && out.contains("t_mm"),
        "{out}"
    );
    assert!(!bad.exists(), "a failed fit wrote {}", bad.display());
}

/// A batch reads each input once and hashes it once, however many
/// manifests and provenance records name it: the rig, the camera file, each
/// voltage log from the bytes parsed; each video once besides the decoder's
/// own reading. Run in this process, where the library counts its reads.
#[test]
fn every_input_is_read_and_hashed_once() {
    let dir = support::scratch("read-once");
    let runs = ["a15c18t135", "a18c30t150"];
    support::synth_runs(
        &dir,
        &runs,
        5.0,
        tracker::synth::Effects::default(),
        false,
        None,
    );
    let cam = dir.join("calibration/camera.yml");
    support::truth_camera(false).write(&cam).unwrap();
    let options = tracker::batch::CampaignOptions {
        out: dir.join("results"),
        jobs: Some(2),
        force: false,
        shard: None,
        run: tracker::pipeline::RunOptions::default(),
    };
    let model = tracker::model::ModelParams::preset(tracker::model::Preset::Calibrated);
    let req = tracker::batch::BatchRequest {
        campaign: dir.clone(),
        rig: None,
        calib: Some(cam.clone()),
        options,
        model,
    };
    let report = tracker::batch::run(&req, &|_| {}).unwrap();
    assert_eq!(report.outcome.done.len(), 2, "{:?}", report.outcome.failed);
    let mut inputs = vec![cam, dir.join("calibration/rig.toml")];
    for r in runs {
        inputs.push(dir.join(format!("runs/{r}.mp4")));
        inputs.push(dir.join(format!("voltage/{r}.csv")));
    }
    for f in &inputs {
        assert_eq!(tracker::io::hash_reads(f), 1, "{}", f.display());
    }
    // Each run's manifest and provenance carry the same hashes.
    for r in runs {
        let m = support::json(&dir.join(format!("results/{r}/manifest.json")));
        let s = support::json(&dir.join(format!("results/{r}/summary.json")));
        let hashes: Vec<&str> = s["provenance"]["inputs"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|i| i["hash"].as_str())
            .collect();
        for k in ["video", "rig", "voltage"] {
            let h = m[k].as_str().unwrap();
            assert!(
                hashes.contains(&h),
                "{r}: manifest {k} {h} not in {hashes:?}"
            );
        }
    }
}
