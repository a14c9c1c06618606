//! `tracker compliance` against the truth: the synthetic compliance runs
//! of a mono-stable and a bi-stable design (rope drawn, load-cell log with
//! noise and a clock offset), processed by `batch` from the campaign's
//! compliance/ folder: the stiffness per region within 3 % of the model's
//! and the region boundaries within 0.5 degrees, on both branches; the
//! clock offset found; the report has the section; bad logs (a missing
//! column, no overlap in time) are clear errors that write nothing.

use crate::support;

use support::{json, tracker};

#[test]
fn compliance_stiffness_per_region_matches_the_truth() {
    let dir = support::scratch("compliance");
    let d = dir.to_str().unwrap();
    // The model of the fit test's campaign: a15c18t135 is clearly
    // bi-stable there (rest states at ±31 degrees), a18c24t140 mono-stable.
    let model = ["--set", "kappa=1.25", "--set", "E_B=1.7e9"];
    let mut args = vec![
        "synth",
        d,
        "--runs",
        "a18c30t150",
        "--periods",
        "1",
        "--compliance",
        "a18c24t140,a15c18t135",
        "--seed",
        "5",
        "-q",
    ];
    args.extend(model);
    let (code, _, err) = tracker(&args);
    assert_eq!(code, Some(0), "{err}");
    let out = dir.join("results");
    let mut args = vec!["batch", d, "--out", out.to_str().unwrap(), "-q"];
    args.extend(model);
    let (code, _, err) = tracker(&args);
    assert!(code == Some(0) || code == Some(3), "batch: {err}");
    for (run, regions) in [("a18c24t140", 1), ("a15c18t135", 2)] {
        let truth = json(&dir.join(format!("truth/compliance_{run}.json")));
        let got = json(&out.join(format!("compliance/{run}/compliance.json")));
        let offset = got["log_offset_s"].as_f64().unwrap();
        let true_offset = truth["log_offset_s"].as_f64().unwrap();
        println!("{run}: offset {offset:+.4} s (truth {true_offset:+.4})");
        assert!(
            (offset - true_offset).abs() < 0.02,
            "{run}: offset {offset} vs {true_offset}"
        );
        let t = truth["regions"].as_array().unwrap();
        assert_eq!(t.len(), regions, "{run}: the truth's regions");
        let g = got["regions"].as_array().unwrap();
        for branch in ["loading", "unloading"] {
            let mine: Vec<&serde_json::Value> =
                g.iter().filter(|r| r["branch"] == branch).collect();
            assert_eq!(mine.len(), regions, "{run} {branch}: {g:?}");
            for (m, t) in mine.iter().zip(t) {
                let k = m["stiffness_Nm_per_deg"].as_f64().unwrap();
                let kt = t["stiffness_Nm_per_deg"].as_f64().unwrap();
                let rel = (k - kt) / kt;
                let f = |v: &serde_json::Value, key: &str| v[key].as_f64().unwrap();
                println!(
                    "{run} {branch}: {:.2}..{:.2} deg (truth {:.2}..{:.2}), stiffness {k:.4e} N m/deg (truth {kt:.4e}, {:+.2} %)",
                    f(m, "from_deg"), f(m, "to_deg"), f(t, "from_deg"), f(t, "to_deg"), 100.0 * rel
                );
                assert!(rel.abs() < 0.03, "{run} {branch}: stiffness {k} vs {kt}");
                for key in ["from_deg", "to_deg"] {
                    assert!((f(m, key) - f(t, key)).abs() < 0.5, "{run} {branch}: {key}");
                }
                assert!(
                    m["predicted_Nm_per_deg"].as_f64().is_some(),
                    "the model joined"
                );
            }
        }
        let table = support::rows(&out.join(format!("compliance/{run}/compliance.csv")));
        assert_eq!(
            table[0],
            ["t_s", "alpha_deg", "force_N", "moment_Nm", "branch", "ok"]
        );
        crate::print::assert_print_ready(
            &out.join(format!("compliance/{run}/compliance.pdf")),
            &["loading", "unloading"],
        );
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        html.contains("<h2>Compliance</h2>") && html.contains("a15c18t135: moment against angle")
    );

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
    for (log, says) in [
        (&no_force, "missing column 'force_N'"),
        (&late, "more than the 10 s"),
    ] {
        let (code, _, err) = tracker(&[
            "compliance",
            video.to_str().unwrap(),
            "--force",
            log.to_str().unwrap(),
            "--rig",
            rig.to_str().unwrap(),
            "--calib",
            cam.to_str().unwrap(),
            "--out",
            bad_out.to_str().unwrap(),
        ]);
        assert_eq!(code, Some(2), "{err}");
        assert!(
            err.contains(says) && err.contains(log.file_name().unwrap().to_str().unwrap()),
            "{err}"
        );
        assert!(!bad_out.join("a18c24t140").exists());
    }
    // A rig without the rope is refused by name.
    let plain = dir.join("plain_rig.toml");
    std::fs::write(&plain, tracker::rig::Rig::default().to_toml()).unwrap();
    let (code, _, err) = tracker(&[
        "compliance",
        video.to_str().unwrap(),
        "--force",
        dir.join("compliance/a18c24t140_force.csv")
            .to_str()
            .unwrap(),
        "--rig",
        plain.to_str().unwrap(),
        "--calib",
        cam.to_str().unwrap(),
        "--out",
        bad_out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2));
    assert!(
        err.contains("plain_rig.toml") && err.contains("[rope]"),
        "{err}"
    );
}
