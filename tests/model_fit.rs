//! `tracker model fit` against the truth: a synthetic 32-run campaign whose
//! responses come from the model with kappa = 1.25 and E_B = 1.7 GPa,
//! rendered (noise, blur, H.264), batch-processed and fitted from the
//! calibrated preset, recovers both within 2 %, its standard errors cover
//! the truth, and every class is right afterwards; fitted.toml reads back
//! as the fitted model; bad `--free` lists and tables are clear errors.

mod common;

use common::tracker;

fn json(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn fit_recovers_the_model_a_campaign_came_from() {
    let dir = common::scratch("model_fit");
    let d = dir.to_str().unwrap();
    // One period per run at 12 frames/s keeps the 32 runs to a few
    // minutes; the fast snaps of the bi-stable designs at this frame rate
    // are a hard case of their own.
    let (code, _, err) = tracker(&[
        "synth",
        d,
        "--campaign",
        "--periods",
        "1",
        "--fps",
        "12",
        "--seed",
        "17",
        "--set",
        "kappa=1.25",
        "--set",
        "E_B=1.7e9",
        "-q",
    ]);
    assert_eq!(code, Some(0), "{err}");
    let results = dir.join("results");
    let (code, _, err) = tracker(&["batch", d, "--out", results.to_str().unwrap(), "-q"]);
    assert_eq!(code, Some(0), "batch: {err}");
    let table = results.join("campaign.parquet");
    let (code, out, err) = tracker(&[
        "model",
        "fit",
        table.to_str().unwrap(),
        "--free",
        "kappa,E_B",
        "-q",
    ]);
    assert_eq!(code, Some(0), "fit: {err}");
    println!("{out}");
    let fit = json(&results.join("fit/fit.json"));
    let truth = [("kappa", 1.25), ("E_B", 1.7e9)];
    for (k, (name, t)) in truth.iter().enumerate() {
        let f = &fit["free"][k];
        assert_eq!(f["name"], *name);
        let (v, se) = (
            f["fitted"].as_f64().unwrap(),
            f["std_error"].as_f64().unwrap(),
        );
        let rel = (v - t) / t;
        println!(
            "{name}: fitted {v:e} (truth {t:e}, {:+.3} %), se {se:e}, error {:.2} se",
            100.0 * rel,
            (v - t) / se
        );
        assert!(rel.abs() < 0.02, "{name} {v} not within 2 % of {t}");
        assert!(
            (v - t).abs() < 2.0 * se,
            "{name}: the standard error {se} does not cover the truth {t} (fitted {v})"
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
    assert!(results.join("fit/fit_peak_vs_c.png").is_file());
    assert!(results.join("fit/fit_peak_vs_c.svg").is_file());

    // fitted.toml is the fitted model: the one-design command reproduces
    // the fit's own prediction for a run.
    let rows = common::rows(&results.join("fit/fit_runs.csv"));
    let col = |n: &str| rows[0].iter().position(|c| c == n).unwrap();
    let row = rows.iter().find(|r| r[0] == "a15c21t140").unwrap();
    let after: f64 = row[col("after_plateau_deg")].parse().unwrap();
    let toml = results.join("fit/fitted.toml");
    let scratch = dir.join("one");
    let (code, out, err) = tracker(&[
        "model",
        "--params",
        "a15c21t140",
        "--model-file",
        toml.to_str().unwrap(),
        "--out",
        scratch.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(code, Some(0), "{err}");
    let one = json(&scratch.join("a15c21t140.json"));
    let peak = -one["peak_deg"].as_f64().unwrap();
    assert!(
        (peak - after).abs() < 1e-6,
        "fitted.toml gives {peak}, the fit {after}"
    );
    assert!(out.contains("peak"), "{out}");

    // Bad input: named, non-zero, nothing written.
    let bad = dir.join("bad_out");
    for (free, says) in [
        ("kapa", "no such model parameter"),
        ("kappa=2:1", "LO < HI"),
        ("segments", "whole number"),
        ("l_cr=0.02:0.03", "outside its bounds"),
    ] {
        let (code, _, err) = tracker(&[
            "model",
            "fit",
            table.to_str().unwrap(),
            "--free",
            free,
            "--out",
            bad.to_str().unwrap(),
        ]);
        assert_eq!(code, Some(2), "--free {free}: {err}");
        assert!(err.contains(says), "--free {free}: {err}");
    }
    let missing = dir.join("nope.parquet");
    let (code, _, err) = tracker(&[
        "model",
        "fit",
        missing.to_str().unwrap(),
        "--free",
        "kappa",
        "--out",
        bad.to_str().unwrap(),
    ]);
    assert_ne!(code, Some(0));
    assert!(err.contains("nope.parquet"), "{err}");
    let truncated = dir.join("truncated.csv");
    std::fs::write(&truncated, "run,a_mm,c_mm\na15c18t135,15,18\n").unwrap();
    let (code, _, err) = tracker(&[
        "model",
        "fit",
        truncated.to_str().unwrap(),
        "--free",
        "kappa",
        "--out",
        bad.to_str().unwrap(),
    ]);
    assert_ne!(code, Some(0));
    assert!(
        err.contains("truncated.csv") && err.contains("t_mm"),
        "{err}"
    );
    assert!(!bad.exists(), "a failed fit wrote {}", bad.display());
}
