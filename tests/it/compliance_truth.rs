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
        "a18c24t140,a15c18t135,a18c21t145,a15c21t135",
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
    // Each run's drive drawn as labs vary it (its rate, a constant or a
    // smooth profile, a hold mid-way, 1 to 3 pulls; the load cell's rate
    // and noise; the clock's offset either way).
    for run in ["a18c24t140", "a15c18t135", "a18c21t145", "a15c21t135"] {
        let truth = json(&dir.join(format!("truth/compliance_{run}.json")));
        let got = json(&out.join(format!("compliance/{run}/compliance.json")));
        let offset = got["log_offset_s"].as_f64().unwrap();
        let se = got["log_offset_se_s"].as_f64().unwrap();
        let true_offset = truth["log_offset_s"].as_f64().unwrap();
        let r = &truth["ramp"];
        println!(
            "{run}: {} pull(s), {:.1} deg/s, {}, mid-way hold {} s; load cell {:.0} Hz, noise {:.2} mN; offset {offset:+.4} ± {:.4} s (truth {true_offset:+.4})",
            r["pulls"], r["speed_deg_per_s"].as_f64().unwrap(),
            if r["smooth"] == true { "smooth" } else { "constant rate" }, r["mid_hold_s"],
            truth["log_rate_hz"].as_f64().unwrap(), 1e3 * truth["force_noise_n"].as_f64().unwrap(), se
        );
        assert!(
            (offset - true_offset).abs() < 0.01 && (offset - true_offset).abs() < 4.0 * se + 1e-3,
            "{run}: offset {offset} ± {se} vs {true_offset}"
        );
        // The synthetic rig is elastic: no loop within its stated error.
        let h = &got["hysteresis"];
        let (area, area_se) = (
            h["loop_area_mJ"].as_f64().unwrap(),
            h["loop_area_se_mJ"].as_f64().unwrap(),
        );
        let (gap, gap_se) = (
            h["largest_gap_Nm"].as_f64().unwrap(),
            h["largest_gap_se_Nm"].as_f64().unwrap(),
        );
        println!("{run}: hysteresis loop {area:+.5} ± {area_se:.5} mJ, largest gap {gap:.2e} ± {gap_se:.1e} N m");
        assert!(
            area.abs() < 3.0 * area_se,
            "{run}: loop {area} ± {area_se} mJ"
        );
        // The largest gap is the largest of many bins' and holds the
        // tracking's own direction-dependent error (a few hundredths of a
        // degree on a steep flank): within its error, or under 1 % of
        // the moment's range.
        let table = support::rows(&out.join(format!("compliance/{run}/compliance.csv")));
        let peak = table[1..]
            .iter()
            .filter_map(|r| r[3].parse::<f64>().ok())
            .fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(
            gap < (4.5 * gap_se).max(0.01 * peak),
            "{run}: gap {gap} ± {gap_se} N m, peak {peak}"
        );
        let t = truth["regions"].as_array().unwrap();
        let regions = t.len();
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
                // Repeated pulls agree with the pooled fit within their
                // spread.
                let pulls = m["pulls"].as_u64().unwrap();
                assert_eq!(pulls, r["pulls"].as_u64().unwrap(), "{run} {branch}: pulls");
                if pulls >= 2 {
                    let (mean, sd) = (f(m, "pull_mean_Nm_per_deg"), f(m, "pull_sd_Nm_per_deg"));
                    println!("  {pulls} pulls: mean {mean:.4e}, spread {sd:.1e} N m/deg");
                    assert!(
                        (mean - k).abs() < 3.0 * sd.max(1e-3 * k.abs()),
                        "{run} {branch}: pulls {mean} ± {sd} vs {k}"
                    );
                }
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
    // `tracker compliance` on the video with a log, a rig and more flags.
    let compliance = |log: &std::path::Path, rig: &std::path::Path, extra: &[&str]| {
        let mut args = vec![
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
        ];
        args.extend(extra);
        tracker(&args)
    };
    let own_log = dir.join("compliance/a18c24t140_force.csv");
    for (log, says) in [
        (&no_force, "missing column 'force_N'"),
        (&late, "more than the 10 s"),
        (&weak, "times its noise"),
    ] {
        let (code, _, err) = compliance(log, &rig, &[]);
        assert_eq!(code, Some(2), "{err}");
        assert!(
            err.contains(says) && err.contains(log.file_name().unwrap().to_str().unwrap()),
            "{err}"
        );
        assert!(!bad_out.join("a18c24t140").exists());
    }
    // A known offset given: used as it is, said so, no standard error.
    let truth = json(&dir.join("truth/compliance_a18c24t140.json"));
    let given = format!("{}", truth["log_offset_s"].as_f64().unwrap());
    let (code, out_text, err) = compliance(&own_log, &rig, &["--offset", &given, "-q"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(out_text.contains("(given)"), "{out_text}");
    let g = json(&bad_out.join("a18c24t140/compliance.json"));
    assert_eq!(g["log_offset_from"], "given");
    assert!(g["log_offset_se_s"].is_null() && g["regions"].as_array().unwrap().len() == 2);
    std::fs::remove_dir_all(bad_out.join("a18c24t140")).unwrap();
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
