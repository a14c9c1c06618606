//! `tracker selfsense` against the truth: a synthetic campaign of eight
//! designs (four bi-stable, four mono-stable) with capacitance logs (each
//! roll's own gain and parasitic offset, the meter's noise, rate, clock
//! and a gain drift drawn), batched, then fitted: the map's parameters
//! within two standard errors of the truth, each log's clock within
//! 3 ms, every run held out within 0.1 deg RMS of what the noise allows,
//! per class; a map fitted without a run predicts it within its stated
//! uncertainty on 95 % of frames; a design outside the map's range is
//! warned about; bad logs are named with their column and write nothing.

use crate::support;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use support::{json, rows, tracker_joined};

/// Bi-stable under `MODEL` (rest states at ±31 to ±14 deg), then mono-stable.
const DESIGNS: &str =
    "a15c18t135,a15c18t140,a18c18t135,a18c21t135,a18c21t140,a15c24t145,a15c30t150,a18c30t145";

/// The responses' model: stronger rolls and a softer beam than the
/// calibrated preset's, so that half the designs are bi-stable.
const MODEL: [&str; 4] = ["--set", "kappa=1.25", "--set", "E_B=1.7e9"];

/// The campaign (rendered and batched once): its folder and results.
fn campaign() -> &'static (PathBuf, PathBuf) {
    static C: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    C.get_or_init(|| {
        let dir = support::scratch("selfsense");
        let (camp, out) = (dir.join("campaign"), dir.join("results"));
        let (c, o) = (camp.to_str().unwrap(), out.to_str().unwrap());
        let args = [
            "synth",
            c,
            "--runs",
            DESIGNS,
            "--preset",
            "540p",
            "--periods",
            "1",
            "--fps",
            "25",
            "--capacitance",
            "--stills",
            "4",
            "--seed",
            "11",
            "-q",
        ];
        let (code, text) = tracker_joined(&[&args[..], &MODEL].concat(), 600);
        assert_eq!(code, Some(0), "{text}");
        let (code, text) = tracker_joined(&["batch", c, "--out", o, "-q"], 900);
        assert_eq!(code, Some(0), "{text}");
        (camp, out)
    })
}

/// A CSV table's column by name, as numbers.
fn column(table: &[Vec<String>], name: &str) -> Vec<f64> {
    let i = table[0]
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no {name}"));
    table[1..]
        .iter()
        .map(|r| r[i].parse().unwrap_or(f64::NAN))
        .collect()
}

/// A CSV table's text column by name.
fn names(table: &[Vec<String>], name: &str) -> Vec<String> {
    let i = table[0].iter().position(|h| h == name).unwrap();
    table[1..].iter().map(|r| r[i].clone()).collect()
}

/// A copy of the results folder with only these runs (and no earlier fit).
fn results_of(out: &Path, runs: &[&str], to: &Path) {
    let _ = std::fs::remove_dir_all(to);
    std::fs::create_dir_all(to).unwrap();
    for r in runs {
        let (from, dest) = (out.join(r), to.join(r));
        std::fs::create_dir_all(&dest).unwrap();
        for f in std::fs::read_dir(&from).unwrap() {
            let f = f.unwrap().path();
            std::fs::copy(&f, dest.join(f.file_name().unwrap())).unwrap();
        }
    }
}

#[test]
fn the_map_and_its_held_out_angles_match_the_truth() {
    let (camp, out) = campaign();
    let o = out.to_str().unwrap();
    let (code, text) = tracker_joined(&["selfsense", "fit", o, "-q"], 600);
    assert_eq!(code, Some(0), "{text}");
    println!("{text}");
    let truth = json(&camp.join("truth/selfsense.json"));
    let map = json(&out.join("selfsense/map.json"));
    for side in ["left", "right"] {
        for (p, se) in [("offset_pf", "offset_se_pf"), ("gain_pf", "gain_se_pf")] {
            let (fit, se, true_) = (
                map[side][p].as_f64().unwrap(),
                map[side][se].as_f64().unwrap(),
                truth[side][p].as_f64().unwrap(),
            );
            println!(
                "{side} {p}: {fit:.2} ± {se:.2}, truth {true_:.2} ({:+.2} SE)",
                (fit - true_) / se
            );
            assert!(
                (fit - true_).abs() <= 2.0 * se,
                "{side} {p}: {fit} ± {se}, truth {true_}"
            );
            let gain = truth[side]["gain_pf"].as_f64().unwrap();
            assert!(
                se < 0.002 * gain,
                "{side} {p}: SE {se} pF is no measurement"
            );
        }
    }
    let runs = rows(&out.join("selfsense/runs.csv"));
    let run_names = names(&runs, "run");
    assert_eq!(run_names.len(), 8, "{run_names:?}");
    let logs = truth["logs"].as_array().unwrap();
    let drifts = column(&runs, "drift_per_min")
        .into_iter()
        .zip(column(&runs, "drift_se_per_min"));
    for ((name, off), (drift, se)) in run_names.iter().zip(column(&runs, "offset_s")).zip(drifts) {
        let t = logs.iter().find(|l| l["run"] == name.as_str()).unwrap();
        let err = off - t["offset_s"].as_f64().unwrap();
        assert!(
            err.abs() < 0.003,
            "{name}: clock {off} s, {:.1} ms off",
            1e3 * err
        );
        // Each run's drift within 3 stated SE of the truth.
        let true_drift = t["drift_per_min"].as_f64().unwrap();
        println!(
            "{name}: drift {:+.4} ± {:.4} %/min, truth {:+.4} ({:+.1} SE)",
            100.0 * drift,
            100.0 * se,
            100.0 * true_drift,
            (drift - true_drift) / se
        );
        assert!(
            (drift - true_drift).abs() <= 3.0 * se,
            "{name}: drift {drift} ± {se}, truth {true_drift}"
        );
    }
    let classes = rows(&out.join("selfsense/classes.csv"));
    let class_names = names(&classes, "class");
    let count = column(&classes, "runs");
    assert_eq!(class_names, ["bistable", "monostable"], "{class_names:?}");
    assert!(count.iter().all(|n| *n >= 3.0), "{count:?}");
    let (rms, noise) = (
        column(&classes, "physical_rms_deg"),
        column(&classes, "noise_rms_deg"),
    );
    for ((c, r), n) in class_names.iter().zip(&rms).zip(&noise) {
        assert!(
            r - n <= 0.1,
            "{c}: held out {r} deg RMS, the noise allows {n}"
        );
    }
    assert!(
        text.contains("the physical map holds across these 8 runs' designs"),
        "{text}"
    );
    assert!(
        text.contains("the design-blind polynomial does not"),
        "{text}"
    );
    crate::print::assert_print_ready(&out.join("selfsense/selfsense.pdf"), &["bistable"]);
    // The polynomial knows no design: pooled over these, it is worse.
    let poly = column(&classes, "polynomial_rms_deg");
    assert!(
        poly.iter().zip(&rms).all(|(p, r)| p > r),
        "{poly:?} {rms:?}"
    );
    // Every column and every field of the map is in docs/outputs.md.
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/outputs.md"));
    let doc = doc.unwrap();
    for t in ["runs", "classes", "frames"] {
        for h in &rows(&out.join(format!("selfsense/{t}.csv")))[0] {
            assert!(
                doc.contains(&format!("`{h}`")),
                "{t} column {h} not in docs/outputs.md"
            );
        }
    }
    let named = |key: &str| {
        let leaf = key.rsplit('.').next().unwrap_or(key);
        let as_left = key.replacen("right.", "left.", 1);
        doc.contains(&format!("`{key}`"))
            || doc.contains(&format!("`{as_left}`"))
            || (key.starts_with("polynomial.") && doc.contains(&format!("`{leaf}`")))
    };
    for (k, v) in map.as_object().unwrap() {
        let inner: Vec<String> = v
            .as_object()
            .map_or(vec![], |o| o.keys().cloned().collect());
        assert!(named(k), "map field {k} not in docs/outputs.md");
        for i in inner {
            let key = format!("{k}.{i}");
            assert!(named(&key), "map field {key} not in docs/outputs.md");
        }
    }
    for f in [
        "map.json",
        "frames.parquet",
        "selfsense.png",
        "selfsense.svg",
        "selfsense.pdf",
    ] {
        assert!(out.join("selfsense").join(f).is_file(), "no {f}");
    }
}

/// How many of the tracked run's good frames the angles from capacitance
/// (`t_s`, `alpha_deg`, `alpha_se_deg` on the meter's clock, `offset` s
/// ahead) meet within two sd (theirs and the tracking's), of how many.
fn agreement(angles: &[Vec<String>], tracked: &[Vec<String>], offset: f64) -> (usize, usize) {
    let (t, a, se) = (
        column(angles, "t_s"),
        column(angles, "alpha_deg"),
        column(angles, "alpha_se_deg"),
    );
    let ok = names(tracked, "ok");
    let (tt, ta, tsd) = (
        column(tracked, "t_s"),
        column(tracked, "alpha_deg"),
        column(tracked, "alpha_sd_deg"),
    );
    let (mut n, mut within) = (0, 0);
    for i in (0..tt.len()).filter(|&i| ok[i] == "true") {
        let tl = tt[i] + offset;
        let j = t.partition_point(|x| *x <= tl);
        if j == 0 || j >= t.len() {
            continue;
        }
        let w = (tl - t[j - 1]) / (t[j] - t[j - 1]);
        let alpha = a[j - 1] * (1.0 - w) + a[j] * w;
        let sigma = (se[j - 1].max(se[j]).powi(2) + tsd[i].powi(2)).sqrt();
        n += 1;
        within += usize::from((alpha - ta[i]).abs() <= 2.0 * sigma);
    }
    (within, n)
}

#[test]
fn a_run_held_out_is_predicted_within_its_uncertainty() {
    let (camp, out) = campaign();
    let held = "a18c18t135";
    let others: Vec<&str> = DESIGNS.split(',').filter(|d| *d != held).collect();
    let dir = out.parent().unwrap().join("held-out");
    let seven = dir.join("results");
    results_of(out, &others, &seven);
    let s = seven.to_str().unwrap();
    let caps = camp.join("capacitance");
    let args = [
        "selfsense",
        "fit",
        s,
        "--capacitance",
        caps.to_str().unwrap(),
        "-q",
    ];
    let (code, text) = tracker_joined(&args, 600);
    assert_eq!(code, Some(0), "{text}");
    let log = caps.join(format!("{held}.csv"));
    let map = seven.join("selfsense/map.json");
    let pred = dir.join("predicted");
    let (l, m, p) = (
        log.to_str().unwrap(),
        map.to_str().unwrap(),
        pred.to_str().unwrap(),
    );
    let (code, text) = tracker_joined(&["selfsense", "predict", l, "--map", m, "--out", p], 120);
    assert_eq!(code, Some(0), "{text}");
    assert!(!text.contains("warning"), "{text}");
    let truth = json(&camp.join("truth/selfsense.json"));
    let true_log = truth["logs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|l| l["run"] == held)
        .unwrap()
        .clone();
    let offset = true_log["offset_s"].as_f64().unwrap();
    // The drift, within 3 stated SE (the noise's and the map's together).
    let record = json(&pred.join(format!("{held}/prediction.json")));
    let (drift, se) = (
        record["drift_per_min"].as_f64().unwrap(),
        record["drift_se_per_min"].as_f64().unwrap(),
    );
    let true_drift = true_log["drift_per_min"].as_f64().unwrap();
    println!(
        "{held} drift {:+.4} ± {:.4} %/min (noise {:.4}, map {:.4}), truth {:+.4}",
        100.0 * drift,
        100.0 * se,
        100.0 * record["drift_noise_se_per_min"].as_f64().unwrap(),
        100.0 * record["drift_map_se_per_min"].as_f64().unwrap(),
        100.0 * true_drift
    );
    assert!(
        (drift - true_drift).abs() <= 3.0 * se,
        "drift off by more than 3 SE"
    );
    let tracked = rows(&out.join(format!("{held}/angles.csv")));
    let angles = rows(&pred.join(format!("{held}/angles.csv")));
    let (within, n) = agreement(&angles, &tracked, offset);
    println!("{held} held out: {within} of {n} frames within 2 stated sd");
    let mut map_se = column(&angles, "alpha_map_se_deg");
    assert!(map_se.iter().all(|x| x.is_finite() && *x >= 0.0));
    map_se.sort_by(f64::total_cmp);
    println!(
        "{held}: the map's own errors move the angle by {:.3} deg (median), {:.3} at most",
        map_se[map_se.len() / 2],
        map_se[map_se.len() - 1]
    );
    assert!(
        n > 300 && within as f64 >= 0.95 * n as f64,
        "{within} of {n}"
    );
    // The same from `tracker live`, the log's lines on stdin as they come.
    let lines = dir.join("live.csv");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_tracker"))
        .args(["live", "--capacitance", "-", "--map", m, "--params", held])
        .stdin(std::fs::File::open(&log).unwrap())
        .stdout(std::fs::File::create(&lines).unwrap())
        .status()
        .unwrap();
    assert!(status.success());
    let (within, n) = agreement(&rows(&lines), &tracked, offset);
    println!("{held} live: {within} of {n} frames within 2 stated sd");
    assert!(
        n > 300 && within as f64 >= 0.95 * n as f64,
        "{within} of {n}"
    );
    // A sample whose time goes back ends the stream: exit 2, its line named.
    let log_text = std::fs::read_to_string(&log).unwrap();
    let mut back: Vec<&str> = log_text.lines().take(60).collect();
    back.swap(40, 41);
    let back_log = dir.join("back.csv");
    std::fs::write(&back_log, back.join("\n")).unwrap();
    let got = std::process::Command::new(env!("CARGO_BIN_EXE_tracker"))
        .args(["live", "--capacitance", "-", "--map", m, "--params", held])
        .stdin(std::fs::File::open(&back_log).unwrap())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&got.stderr);
    assert_eq!(got.status.code(), Some(2), "{err}");
    assert!(
        err.contains("stdin, line 42") && err.contains("the times must increase"),
        "{err}"
    );
    let printed = String::from_utf8_lossy(&got.stdout);
    assert_eq!(
        printed.lines().count(),
        41,
        "the lines before it: {printed}"
    );
    // A stream without line ends (/dev/zero): refused at the bound, no
    // abort; a UDP peer on port 0 refused, naming the flag.
    let got = std::process::Command::new(env!("CARGO_BIN_EXE_tracker"))
        .args(["live", "--capacitance", "-", "--map", m, "--params", held])
        .stdin(std::fs::File::open("/dev/zero").unwrap())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&got.stderr);
    assert_eq!(got.status.code(), Some(2), "{err}");
    assert!(
        err.contains("stdin, line 1") && err.contains("longer than 4096 bytes"),
        "{err}"
    );
    let got = std::process::Command::new(env!("CARGO_BIN_EXE_tracker"))
        .args(["live", "--capacitance", "-", "--map", m, "--params", held])
        .args(["--udp", "127.0.0.1:0"])
        .stdin(std::fs::File::open(&log).unwrap())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&got.stderr);
    assert_eq!(got.status.code(), Some(2), "{err}");
    assert!(err.contains("--udp") && err.contains("port 0"), "{err}");
    // Over UDP, in datagrams of 40 lines, ended by Ctrl-C: the same lines.
    let port = 20_000 + (std::process::id() % 20_000) as u16;
    let listen = format!("udp:127.0.0.1:{port}");
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_tracker"))
        .args([
            "live",
            "--capacitance",
            &listen,
            "--map",
            m,
            "--params",
            held,
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(500));
    let socket = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let log_text = std::fs::read_to_string(&log).unwrap();
    let samples: Vec<&str> = log_text.lines().skip(1).take(2000).collect();
    for chunk in samples.chunks(40) {
        socket
            .send_to(chunk.join("\n").as_bytes(), ("127.0.0.1", port))
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    std::thread::sleep(std::time::Duration::from_millis(500));
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let got = child.wait_with_output().unwrap();
    assert!(
        got.status.success(),
        "{}",
        String::from_utf8_lossy(&got.stderr)
    );
    let udp_lines = String::from_utf8(got.stdout).unwrap();
    let stdin_lines = std::fs::read_to_string(&lines).unwrap();
    let angle = |l: &str| l.split(',').take(3).collect::<Vec<_>>().join(",");
    let (u, i): (Vec<String>, Vec<String>) = (
        udp_lines.lines().map(angle).collect(),
        stdin_lines.lines().take(2001).map(angle).collect(),
    );
    assert_eq!(u, i, "UDP and stdin differ");
    // A map whose noise is 0 is no map to weigh the channels by.
    let text = std::fs::read_to_string(&map).unwrap();
    let mut bad: serde_json::Value = serde_json::from_str(&text).unwrap();
    bad["right"]["noise_pf"] = 0.0.into();
    let bad_map = dir.join("bad-map.json");
    std::fs::write(&bad_map, bad.to_string()).unwrap();
    let b = bad_map.to_str().unwrap();
    let (code, text) = tracker_joined(&["selfsense", "predict", l, "--map", b, "--out", p], 60);
    assert_eq!(code, Some(2), "{text}");
    assert!(
        text.contains("bad-map.json") && text.contains("'right'"),
        "{text}"
    );
    // A design the map never saw: a warning with the range.
    let (code, text) = tracker_joined(
        &[
            "selfsense",
            "predict",
            l,
            "--map",
            m,
            "--out",
            p,
            "--params",
            "a21c18t140",
        ],
        120,
    );
    assert_eq!(code, Some(0), "{text}");
    assert!(
        text.contains("warning") && text.contains("a = 21 mm is outside 15 to 18 mm"),
        "{text}"
    );
}

#[test]
fn bad_capacitance_logs_are_named() {
    let (camp, out) = campaign();
    let dir = out.parent().unwrap().join("bad-logs");
    let results = dir.join("results");
    let runs: Vec<&str> = DESIGNS.split(',').collect();
    results_of(out, &runs, &results);
    let good = std::fs::read_to_string(camp.join("capacitance/a15c18t135.csv")).unwrap();
    let lines: Vec<&str> = good.lines().collect();
    let mut swapped = lines.clone();
    swapped.swap(20, 21);
    let constant: Vec<String> = lines
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let c: Vec<&str> = l.split(',').collect();
            if i == 0 {
                l.to_string()
            } else {
                format!("{},5000,{}", c[0], c[2])
            }
        })
        .collect();
    let mut infinite = lines.clone();
    let row30 = format!("{},inf", lines[30].rsplit_once(',').unwrap().0);
    infinite[30] = &row30;
    let cases: [(&str, String, &[&str], &str); 5] = [
        (
            "infinite",
            infinite.join("\n"),
            &[],
            "column 'c_right_pF', row 30: inf is not a finite number",
        ),
        (
            "short",
            lines[..200].join("\n"),
            &[],
            "shorter than its run",
        ),
        (
            "backwards",
            swapped.join("\n"),
            &[],
            "column 't_s' does not increase at row 21",
        ),
        (
            "constant",
            constant.join("\n"),
            &[],
            "column 'c_left_pF' is constant",
        ),
        (
            "renamed",
            good.clone(),
            &["--capacitance-columns", "t_s,c_L,c_right_pF"],
            "c_L",
        ),
    ];
    for (name, text, extra, expect) in cases {
        let logs = dir.join(name);
        std::fs::create_dir_all(&logs).unwrap();
        for r in &runs {
            let body = if *r == "a15c18t135" {
                text.clone()
            } else {
                std::fs::read_to_string(camp.join(format!("capacitance/{r}.csv"))).unwrap()
            };
            std::fs::write(logs.join(format!("{r}.csv")), body).unwrap();
        }
        let (r, l) = (results.to_str().unwrap(), logs.to_str().unwrap());
        let args = [
            &["selfsense", "fit", r, "--capacitance", l, "-q"][..],
            extra,
        ]
        .concat();
        let (code, msg) = tracker_joined(&args, 300);
        assert_eq!(code, Some(2), "{name}: {msg}");
        assert!(
            msg.contains(expect) && msg.contains("a15c18t135.csv"),
            "{name}: {msg}"
        );
        assert!(!results.join("selfsense").exists(), "{name}: wrote a fit");
    }
}

/// A capacitance log `from` rewritten row by row into `to`: `keep(t)`
/// says whether a sample stays, `row` writes its three fields.
fn rewritten(
    from: &Path,
    to: &Path,
    keep: &dyn Fn(f64, f64, f64) -> bool,
    row: &dyn Fn(&[String]) -> String,
) {
    let table = rows(from);
    let t: Vec<f64> = column(&table, "t_s");
    let (t0, t1) = (t[0], t[t.len() - 1]);
    let body: String = table[1..]
        .iter()
        .zip(&t)
        .filter(|(_, t)| keep(**t, t0, t1))
        .map(|(r, _)| row(r) + "\n")
        .collect();
    std::fs::write(to, format!("{}\n{body}", table[0].join(","))).unwrap();
}

#[test]
fn logs_started_late_are_used_and_logs_read_wrong_are_refused() {
    let (camp, out) = campaign();
    let dir = out.parent().unwrap().join("partial");
    let results = dir.join("results");
    let designs: Vec<&str> = DESIGNS.split(',').collect();
    results_of(out, &designs, &results);
    // Every log cut: half of them start 0.3 to 1 s after the video (the
    // meter started late), the others stop 0.3 to 1 s early (past the
    // video's end or not), each by its own amount.
    let truth = json(&camp.join("truth/selfsense.json"));
    let true_offset = |run: &str| {
        truth["logs"]
            .as_array()
            .unwrap()
            .iter()
            .find(|l| l["run"] == run)
            .unwrap()["offset_s"]
            .as_f64()
            .unwrap()
    };
    let caps = dir.join("capacitance");
    std::fs::create_dir_all(&caps).unwrap();
    let as_is = |r: &[String]| r.join(",");
    let mut late_by = std::collections::BTreeMap::new();
    for (i, d) in designs.iter().enumerate() {
        let cut = 0.3 + 0.1 * i as f64;
        // The video's first frame is at the meter's time `offset`.
        let offset = true_offset(d);
        if i % 2 == 0 {
            late_by.insert(d.to_string(), cut);
        }
        let keep = move |t: f64, _: f64, t1: f64| {
            if i % 2 == 0 {
                t >= offset + cut
            } else {
                t <= t1 - cut
            }
        };
        let from = camp.join(format!("capacitance/{d}.csv"));
        rewritten(&from, &caps.join(format!("{d}.csv")), &keep, &as_is);
    }
    let r = results.to_str().unwrap();
    let l = caps.to_str().unwrap();
    let (code, text) = tracker_joined(&["selfsense", "fit", r, "--capacitance", l, "-q"], 600);
    assert_eq!(code, Some(0), "{text}");
    let runs = rows(&results.join("selfsense/runs.csv"));
    let uncovered = column(&runs, "log_uncovered_s");
    for ((name, off), gap) in names(&runs, "run")
        .iter()
        .zip(column(&runs, "offset_s"))
        .zip(&uncovered)
    {
        let err = off - true_offset(name);
        assert!(err.abs() < 0.003, "{name}: clock {:.1} ms off", 1e3 * err);
        // A late start's uncovered span is how late it started, to a
        // sample or two of the log.
        if let Some(late) = late_by.get(name) {
            assert!(
                (gap - late).abs() < 0.02,
                "{name}: {gap} s uncovered, started {late} s late"
            );
        }
        assert!(gap.is_finite() && *gap >= 0.0, "{name}: {gap}");
    }
    assert!(
        text.contains("uncovered (a meter started late or stopped early)"),
        "{text}"
    );
    // A log that stopped halfway misses activations: refused, saying so.
    let half = dir.join("half");
    std::fs::create_dir_all(&half).unwrap();
    for d in &designs {
        let from = caps.join(format!("{d}.csv"));
        let to = half.join(format!("{d}.csv"));
        let cut = |t: f64, t0: f64, t1: f64| t <= t0 + 0.5 * (t1 - t0);
        match *d {
            "a18c21t140" => rewritten(&from, &to, &cut, &as_is),
            _ => std::fs::copy(&from, &to).map(|_| ()).unwrap(),
        }
    }
    let again = dir.join("again");
    results_of(out, &designs, &again);
    let (h, a) = (half.to_str().unwrap(), again.to_str().unwrap());
    let (code, text) = tracker_joined(&["selfsense", "fit", a, "--capacitance", h, "-q"], 600);
    assert_eq!(code, Some(2), "{text}");
    assert!(
        text.contains("a18c21t140.csv") && text.contains("it must cover every activation"),
        "{text}"
    );
    // Read wrong through that map: swapped columns, nF for pF.
    let map = results.join("selfsense/map.json");
    let m = map.to_str().unwrap();
    let held = "a18c21t140";
    let own = camp.join(format!("capacitance/{held}.csv"));
    let swapped = dir.join(format!("swapped/{held}.csv"));
    let nano = dir.join(format!("nano/{held}.csv"));
    for f in [&swapped, &nano] {
        std::fs::create_dir_all(f.parent().unwrap()).unwrap();
    }
    let all = |_: f64, _: f64, _: f64| true;
    rewritten(&own, &swapped, &all, &|r| {
        format!("{},{},{}", r[0], r[2], r[1])
    });
    let nf = |v: &String| v.parse::<f64>().unwrap() / 1000.0;
    rewritten(&own, &nano, &all, &|r| {
        format!("{},{},{}", r[0], nf(&r[1]), nf(&r[2]))
    });
    let pred = dir.join("predicted");
    let p = pred.to_str().unwrap();
    for (log, says) in [
        (&swapped, "its left and right columns are swapped"),
        (
            &nano,
            "the log is in nF, not pF (give --capacitance-unit nF)",
        ),
    ] {
        let (code, text) = tracker_joined(
            &[
                "selfsense",
                "predict",
                log.to_str().unwrap(),
                "--map",
                m,
                "--out",
                p,
            ],
            120,
        );
        assert_eq!(code, Some(2), "{text}");
        assert!(
            text.contains(says) && text.contains(&log.display().to_string()),
            "{text}"
        );
        assert!(!pred.join(held).exists());
    }
    // In its own unit, the nF log reads as the pF one.
    let angles = |log: &Path, extra: &[&str], to: &str| {
        let o = dir.join(to);
        let mut a = vec![
            "selfsense",
            "predict",
            log.to_str().unwrap(),
            "--map",
            m,
            "--out",
            o.to_str().unwrap(),
            "-q",
        ];
        a.extend(extra);
        let (code, text) = tracker_joined(&a, 120);
        assert_eq!(code, Some(0), "{text}");
        column(&rows(&o.join(format!("{held}/angles.csv"))), "alpha_deg")
    };
    let pf = angles(&own, &[], "in-pf");
    let nfa = angles(&nano, &["--capacitance-unit", "nF"], "in-nf");
    let worst = pf
        .iter()
        .zip(&nfa)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        pf.len() == nfa.len() && worst < 1e-3,
        "nF log off by {worst} deg"
    );
}
