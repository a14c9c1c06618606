//! `tracker model` on bad input: clear messages and exit code 2.

use crate::support;

use support::tracker as run;

#[test]
fn bad_input_exits_2_with_a_message() {
    let dir = support::scratch("model-cli");
    let o = dir.to_str().unwrap();
    for (args, needle) in [
        (
            vec!["model", "--params", "a15c18", "--out", o],
            "a15c18t135",
        ),
        (
            vec![
                "model",
                "--params",
                "a15c18t135",
                "--set",
                "E_X=1",
                "--out",
                o,
            ],
            "E_X",
        ),
        (
            vec![
                "model",
                "--params",
                "a15c18t135",
                "--set",
                "E_B=-1",
                "--out",
                o,
            ],
            "E_B",
        ),
        (
            vec![
                "model",
                "--params",
                "a15c18t135",
                "--set",
                "E_B=abc",
                "--out",
                o,
            ],
            "not a number",
        ),
        (
            vec!["model", "--params", "a400c18t135", "--out", o],
            "cannot reach",
        ),
        (
            vec![
                "model",
                "--params",
                "a15c18t135",
                "--set",
                "v_max=20000",
                "--out",
                o,
            ],
            "slack",
        ),
        (
            vec![
                "model",
                "--params",
                "a15c18t135",
                "--preset",
                "other",
                "--out",
                o,
            ],
            "preset",
        ),
    ] {
        let (code, _, err) = run(&args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

#[test]
fn one_design_and_grid_write_their_outputs() {
    let dir = support::scratch("model-out");
    let o = dir.to_str().unwrap();
    let (code, out, err) = run(&["model", "--params", "a15c18t135", "--out", o]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        out.contains("peak -24.00") && out.contains("snaps at 400 V"),
        "{out}"
    );
    for f in [
        "a15c18t135_sweep.png",
        "a15c18t135_sweep.svg",
        "a15c18t135_sweep.pdf",
        "a15c18t135.json",
    ] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    crate::print::assert_print_ready(&dir.join("a15c18t135_sweep.pdf"), &["voltage up"]);
    let (code, _, err) = run(&[
        "model", "grid", "--c", "18,30", "--a", "15", "--t", "1.35", "--out", o,
    ]);
    assert_eq!(code, Some(0), "{err}");
    let path = dir.join("predictions.csv");
    let df = tracker::io::read_csv(&path).unwrap();
    let peaks = tracker::io::f64_column(&df, "peak_deg", &path).unwrap();
    assert_eq!(peaks.len(), 2);
    assert!((peaks[0] - 24.0).abs() < 0.1 && peaks[1] < peaks[0]);
    assert!(dir.join("predictions.parquet").is_file() && dir.join("predictions.png").is_file());
    crate::print::assert_print_ready(&dir.join("predictions.pdf"), &["a = 15 mm"]);
}

/// `tracker model moment` in its documented form (a negative FROM in
/// `--range FROM,TO`): the table holds the library's moment curve at
/// every angle asked for, and the printed regions change sign where the
/// model's stable states are (a bi-stable design: stiff, soft, stiff).
#[test]
fn moment_writes_the_models_curve_and_its_regions() {
    let dir = support::scratch("model-moment");
    let o = dir.to_str().unwrap();
    let (code, out, err) = run(&[
        "model",
        "moment",
        "--params",
        "a15c18t135",
        "--range",
        "-20,20",
        "--step",
        "0.5",
        "--out",
        o,
    ]);
    assert_eq!(code, Some(0), "{err}");
    let path = dir.join("a15c18t135_moment.csv");
    let df = tracker::io::read_csv(&path).unwrap();
    let alpha = tracker::io::f64_column(&df, "alpha_deg", &path).unwrap();
    let m = tracker::io::f64_column(&df, "moment_Nm", &path).unwrap();
    assert_eq!(alpha.len(), 81);
    assert_eq!((alpha[0], alpha[80]), (-20.0, 20.0));
    let p = tracker::model::ModelParams::preset(tracker::model::Preset::Calibrated);
    let d: tracker::params::RunParams = "a15c18t135".parse().unwrap();
    let truth = tracker::model::moment_curve(&p, &d, &alpha).unwrap();
    for (k, t) in truth.iter().enumerate() {
        assert!((m[k] - t.moment_nm).abs() <= 1e-12 * t.moment_nm.abs().max(1e-6));
    }
    let regions: Vec<&str> = out.lines().filter(|l| l.starts_with("loading")).collect();
    assert_eq!(regions.len(), 3, "{out}");
    assert!(regions[1].contains("stiffness -"), "{out}");
    assert!(dir.join("a15c18t135_moment.parquet").is_file());
    // And its figure: the model's curve with its regions' lines.
    for ext in ["png", "svg", "pdf"] {
        assert!(
            dir.join(format!("a15c18t135_moment.{ext}")).is_file(),
            "{ext}"
        );
    }
    crate::print::assert_print_ready(
        &dir.join("a15c18t135_moment.pdf"),
        &["model, 0 V (quasi-static)"],
    );
    // A range the wrong way round, or one value, is refused naming it.
    for bad in ["20,-20", "5"] {
        let (code, _, err) = run(&[
            "model",
            "moment",
            "--params",
            "a15c18t135",
            "--range",
            bad,
            "--out",
            o,
        ]);
        assert_eq!(code, Some(2), "{bad}: {err}");
        assert!(
            err.contains("FROM < TO") || err.contains("--range"),
            "{bad}: {err}"
        );
    }
}

/// `model fit` on a table of the model's own angles finds the model's own
/// kappa; a table with a measured angle that is no number, text, 1e300, or
/// a run twice is refused, naming the file and the row.
#[test]
fn fit_recovers_its_own_model_and_refuses_a_bad_table() {
    let dir = support::scratch("fit-table");
    let table = support::model_campaign_table(&dir);
    let t = table.to_str().unwrap();
    let out = dir.join("fit");
    let (code, _, err) = support::tracker(&[
        "model",
        "fit",
        t,
        "--free",
        "kappa",
        "--set",
        "kappa=1.4",
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(code, Some(0), "{err}");
    let fit = support::json(&out.join("fit.json"));
    let kappa = fit["free"][0]["fitted"].as_f64().unwrap_or(f64::NAN);
    assert!((kappa - 1.1615).abs() < 2e-3, "kappa {kappa}: {fit}");
    let text = std::fs::read_to_string(&table).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    // Row 2's plateau columns (the 6th and 7th) replaced.
    let with_plateau = |v: &str| {
        let mut cells: Vec<String> = lines[2].split(',').map(String::from).collect();
        cells[5] = v.to_string();
        cells[6] = v.to_string();
        let mut l: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
        l[2] = cells.join(",");
        l.join("\n") + "\n"
    };
    // Row 2's left plateau alone replaced.
    let with_left = |v: &str| {
        let mut cells: Vec<String> = lines[2].split(',').map(String::from).collect();
        cells[5] = v.to_string();
        let mut l: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
        l[2] = cells.join(",");
        l.join("\n") + "\n"
    };
    // A right-side sd column, 0.1 deg but `v` in row 2.
    let with_sd = |v: &str| {
        let l: Vec<String> = lines
            .iter()
            .enumerate()
            .map(|(i, s)| match i {
                0 => format!("{s},plateau_right_sd_deg"),
                2 => format!("{s},{v}"),
                _ => format!("{s},0.1"),
            })
            .collect();
        l.join("\n") + "\n"
    };
    let twice = format!("{text}{}\n", lines[1]);
    for (name, body, says) in [
        ("inf.csv", with_left("inf"), "expected a finite angle"),
        ("negsd.csv", with_sd("-1"), "at least 0"),
        ("nan.csv", with_plateau(""), "no plateau angle"),
        ("text.csv", with_plateau("abc"), "not numeric"),
        ("huge.csv", with_plateau("1e300"), "at most 180"),
        ("twice.csv", twice, "again"),
    ] {
        let p = dir.join(name);
        std::fs::write(&p, body).unwrap();
        let o = dir.join(format!("out-{name}"));
        let (code, _, err) = support::tracker(&[
            "model",
            "fit",
            p.to_str().unwrap(),
            "--free",
            "kappa",
            "--out",
            o.to_str().unwrap(),
        ]);
        assert_eq!(code, Some(2), "{name}: {err}");
        assert!(err.contains(name) && err.contains(says), "{name}: {err}");
        assert!(!o.exists(), "{name}: an output was written");
    }
    // Free parameters a fit cannot search: bounds that are no model, and
    // the sweep's own settings.
    for (free, says) in [
        ("kappa=-1:2", "kappa"),
        ("v_step", "not a physical parameter"),
        ("n", "not fitted"),
    ] {
        let o = dir.join("out-free");
        let (code, _, err) = support::tracker(&[
            "model",
            "fit",
            t,
            "--free",
            free,
            "--out",
            o.to_str().unwrap(),
        ]);
        assert_eq!(code, Some(2), "{free}: {err}");
        assert!(
            err.contains(says) && err.contains("--free"),
            "{free}: {err}"
        );
        assert!(!o.exists(), "{free}: an output was written");
    }
}
