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
        "a15c18t135.json",
    ] {
        assert!(dir.join(f).is_file(), "{f}");
    }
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
}
