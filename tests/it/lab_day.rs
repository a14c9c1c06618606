//! A lab's first day, the README's eight steps on a folder laid out as a
//! lab would: videos named `trial*.mp4` (two trials of one design, one
//! video of a design nobody wrote down), stills in `stills/`, a voltage
//! log by the video's stem, metadata per trial; from `tracker init` to the
//! report, every number checked against the synthetic truth.

use crate::support::{self, tracker_joined};
use std::path::Path;

fn run(args: &[&str]) -> (Option<i32>, String) {
    tracker_joined(args, 600)
}

/// Synthesises `designs` (15 frames/s, two periods, default noise, blur
/// and H.264) with `seed` into `dir`.
fn synth(dir: &Path, designs: &str, seed: &str, stills: &str) {
    let (code, out) = run(&[
        "synth",
        dir.to_str().unwrap(),
        "--runs",
        designs,
        "--fps",
        "15",
        "--periods",
        "2",
        "--seed",
        seed,
        "--stills",
        stills,
        "--handheld",
        "0",
        "-q",
    ]);
    assert_eq!(code, Some(0), "{out}");
}

/// A campaign table's text column and number column by name.
fn column(df: &polars::prelude::DataFrame, name: &str, p: &Path) -> Vec<String> {
    tracker::io::str_column(df, name, p).unwrap()
}

#[test]
fn from_init_to_the_report_on_a_lab_folder() {
    let work = support::scratch("lab-day");
    let (src, src2, lab) = (work.join("src"), work.join("src2"), work.join("mylab"));
    synth(&src, "a15c18t135,a18c30t150,a15c24t145", "11", "4");
    synth(&src2, "a15c18t135", "12", "0");
    // The lab's own names: two trials of a15c18t135, one of a18c30t150,
    // and one whose design nobody wrote down (a15c24t145).
    std::fs::create_dir_all(&lab).unwrap();
    let videos = [
        ("trial1", &src, "a15c18t135"),
        ("trial2", &src2, "a15c18t135"),
        ("trial3", &src, "a18c30t150"),
        ("trial4", &src, "a15c24t145"),
    ];
    for (name, from, design) in videos {
        std::fs::copy(
            from.join(format!("runs/{design}.mp4")),
            lab.join(format!("{name}.mp4")),
        )
        .unwrap();
    }
    // 1. tracker init: the folder made ready, the videos listed.
    let l = lab.to_str().unwrap();
    let (code, out) = run(&["init", l]);
    assert_eq!(code, Some(0), "{out}");
    assert!(
        out.contains("lists 4 video(s), 0 with their design"),
        "{out}"
    );
    for f in [
        "rig.toml",
        "protocol.toml",
        "campaign.toml",
        "stills",
        "boards/plate-markers.pdf",
    ] {
        assert!(lab.join(f).exists(), "init wrote no {f}");
    }
    // 2, 3. The rig as the lab measured it, and its own pages.
    std::fs::copy(src.join("calibration/rig.toml"), lab.join("rig.toml")).unwrap();
    let rig = lab.join("rig.toml");
    let (code, out) = run(&[
        "boards",
        "--rig",
        rig.to_str().unwrap(),
        "--out",
        lab.join("boards").to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{out}");
    // 4. The stills.
    for e in std::fs::read_dir(src.join("calibration/frames")).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, lab.join("stills").join(p.file_name().unwrap())).unwrap();
    }
    // 5. Calibrate: the focal length within 0.5 % of the truth.
    let cam = lab.join("camera.yml");
    let (code, out) = run(&[
        "calibrate",
        lab.join("stills").to_str().unwrap(),
        "--rig",
        rig.to_str().unwrap(),
        "--out",
        cam.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{out}");
    let truth_cam = support::json(&src.join("truth/camera.json"));
    let cal = support::json(&lab.join("camera.json"));
    let fx = |v: &serde_json::Value| v["intrinsics"]["fx"].as_f64().unwrap();
    let (a, b) = (fx(&cal), fx(&truth_cam));
    assert!((a / b - 1.0).abs() < 0.005, "fx {a} against {b}");
    // 6. A voltage log by the video's stem.
    std::fs::create_dir_all(lab.join("voltage")).unwrap();
    std::fs::copy(
        src.join("voltage/a15c18t135.csv"),
        lab.join("voltage/trial1.csv"),
    )
    .unwrap();
    // 7. Each run's design and metadata, as a user fills in campaign.toml.
    let mut c = std::fs::read_to_string(lab.join("campaign.toml")).unwrap();
    for (name, design, operator) in [
        ("trial1", "a15c18t135", "jk"),
        ("trial2", "a15c18t135", "am"),
        ("trial3", "a18c30t150", "jk"),
    ] {
        let blank = format!("video = \"{name}.mp4\"\nparams = \"\"\n");
        assert!(c.contains(&blank), "{c}");
        // The log is found where step 6 puts it: no voltage key.
        c = c.replace(
            &blank,
            &format!(
                "video = \"{name}.mp4\"\nparams = \"{design}\"\noperator = \"{operator}\"\n\
                 temperature_C = 22.5\ntake = 3\ndry = true\n"
            ),
        );
    }
    std::fs::write(lab.join("campaign.toml"), c).unwrap();
    // init again says what is still missing.
    let (code, out) = run(&["init", l]);
    assert_eq!(code, Some(0), "{out}");
    assert!(
        out.contains("no design yet") && out.contains("trial4.mp4"),
        "{out}"
    );
    assert!(!out.contains("trial1.mp4"), "{out}");
    // inspect inside the folder takes its camera and rig files.
    let snap = work.join("inspect.png");
    let (code, out) = run(&[
        "inspect",
        lab.join("trial3.mp4").to_str().unwrap(),
        "--frame",
        "5",
        "--out",
        snap.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{out}");
    assert!(snap.is_file());
    // One video alone, without its design: measured, classified, no model.
    let single = work.join("single");
    let (code, out) = run(&[
        "analyse",
        lab.join("trial4.mp4").to_str().unwrap(),
        "--calib",
        cam.to_str().unwrap(),
        "--rig",
        rig.to_str().unwrap(),
        "--out",
        single.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{out}");
    assert!(out.contains("design (a, c, t_B) is not known"), "{out}");
    // 8. The campaign, into the folder's own results/, measured with the
    // folder's camera file (said, not recalibrated).
    let res = lab.join("results");
    let (code, out) = tracker_joined(&["batch", l], 600);
    assert_eq!(code, Some(0), "{out}");
    assert!(
        out.contains(&format!("measuring with the camera file {}", cam.display())),
        "{out}"
    );
    assert!(!out.contains("calibrated from"), "{out}");
    assert!(
        out.contains("trial4: the design (a, c, t_B) is not known"),
        "{out}"
    );
    let table = res.join("campaign.csv");
    let df = tracker::io::read_csv(&table).unwrap();
    let runs = column(&df, "run", &table);
    assert_eq!(runs, ["trial1", "trial2", "trial3", "trial4"]);
    let trials = tracker::io::f64_column(&df, "trial", &table).unwrap();
    assert_eq!(trials, [1.0, 2.0, 1.0, 1.0]);
    let a = tracker::io::f64_column_or_nan(&df, "a_mm", &table).unwrap();
    assert!(
        a[..3].iter().all(|v| v.is_finite()) && a[3].is_nan(),
        "{a:?}"
    );
    let model = tracker::io::f64_column_or_nan(&df, "model_plateau_deg", &table).unwrap();
    assert!(
        model[..3].iter().all(|v| v.is_finite()) && model[3].is_nan(),
        "{model:?}"
    );
    assert_eq!(column(&df, "operator", &table)[..3], ["jk", "am", "jk"]);
    // Every class and plateau against the truth.
    let classes = column(&df, "class", &table);
    let (pl, pr) = (
        tracker::io::f64_column_or_nan(&df, "plateau_left_deg", &table).unwrap(),
        tracker::io::f64_column_or_nan(&df, "plateau_right_deg", &table).unwrap(),
    );
    for (i, (name, from, design)) in videos.iter().enumerate() {
        let truth_runs = tracker::io::read_csv(&from.join("truth/runs.csv")).unwrap();
        let p = from.join("truth/runs.csv");
        let k = column(&truth_runs, "run", &p)
            .iter()
            .position(|r| r == design)
            .unwrap();
        assert_eq!(classes[i], column(&truth_runs, "class", &p)[k], "{name}");
        let cyc_path = from.join(format!("truth/{design}_cycles.csv"));
        let cyc = tracker::io::read_csv(&cyc_path).unwrap();
        let sides = column(&cyc, "side", &cyc_path);
        let plateaus = tracker::io::f64_column_or_nan(&cyc, "plateau_deg", &cyc_path).unwrap();
        let mean = |side: &str| {
            let v: Vec<f64> = sides
                .iter()
                .zip(&plateaus)
                .filter(|(s, _)| *s == side)
                .map(|x| *x.1)
                .collect();
            v.iter().sum::<f64>() / v.len() as f64
        };
        let err = (pl[i] - mean("left"))
            .abs()
            .max((pr[i] - mean("right")).abs());
        eprintln!(
            "{name} ({design}): {} right, plateaus within {err:.4} deg",
            classes[i]
        );
        assert!(err < 0.1, "{name}: plateau {err:.3} deg off the truth");
        // The angle of every frame against the truth.
        let angles = res.join(format!("{name}/angles.csv"));
        let got = tracker::io::f64_column_or_nan(
            &tracker::io::read_csv(&angles).unwrap(),
            "alpha_deg",
            &angles,
        )
        .unwrap();
        let want = support::truth(from, design);
        let sq: Vec<f64> = got
            .iter()
            .zip(&want)
            .filter(|(g, _)| g.is_finite())
            .map(|(g, w)| (g - w.0).powi(2))
            .collect();
        let rms = (sq.iter().sum::<f64>() / sq.len() as f64).sqrt();
        eprintln!("{name}: angle RMS {rms:.4} deg over {} frames", sq.len());
        assert!(
            sq.len() + 3 >= want.len() && rms < 0.1,
            "{name}: RMS {rms:.3} deg"
        );
    }
    // The log named by the video's stem was used.
    let s = support::json(&res.join("trial1/summary.json"));
    assert_eq!(s["segmentation"]["source"], "voltage log", "{s}");
    assert_eq!(s["meta"]["operator"], "jk");
    // Per design: two trials of a15c18t135; the unknown design in no row.
    let designs = res.join("campaign_designs.csv");
    let dd = tracker::io::read_csv(&designs).unwrap();
    assert_eq!(
        column(&dd, "design", &designs),
        ["a15c18t135", "a18c30t150"]
    );
    assert_eq!(
        tracker::io::f64_column(&dd, "trials", &designs).unwrap(),
        [2.0, 1.0]
    );
    let report = std::fs::read_to_string(res.join("report.html")).unwrap();
    assert!(report.contains("operator") && report.contains("trial4"));
    // The report's sections a reader looks for; each run's heading says
    // its design, and what set its phases.
    for part in [
        "<h2>Designs</h2>",
        "<h2>Calibration</h2>",
        "trial1: design a15c18t135 (a = 15 mm, c = 18 mm, t_B = 1.35 mm)",
        "Phases from voltage log",
    ] {
        assert!(report.contains(part), "report.html lacks {part}");
    }
    // The metadata keep their TOML types in Parquet and CSV alike; the
    // table says each run's design and what set its phases.
    let table = res.join("campaign.parquet");
    let df = tracker::io::read_table(&table).unwrap();
    use polars::prelude::DataType;
    for (key, want) in [
        ("temperature_C", DataType::Float64),
        ("take", DataType::Int64),
        ("dry", DataType::Boolean),
        ("operator", DataType::String),
    ] {
        assert_eq!(df.column(key).unwrap().dtype(), &want, "{key}");
    }
    let csv = support::rows(&res.join("campaign.csv"));
    let at = |name: &str| csv[0].iter().position(|h| h == name).unwrap();
    let trial1 = csv.iter().find(|r| r[0] == "trial1").unwrap();
    assert_eq!(
        [
            &trial1[at("temperature_C")],
            &trial1[at("take")],
            &trial1[at("dry")],
            &trial1[at("design")]
        ],
        ["22.5", "3", "true", "a15c18t135"]
    );
    assert!(
        trial1[at("phases_from")].starts_with("voltage log"),
        "{trial1:?}"
    );
    // The figures, as a journal would print them.
    for (pdf, legend) in [
        // Bars this small said so.
        ("results/plateau_vs_c.pdf", "inside the dot)"),
        ("results/plateau_vs_t.pdf", "bistable"),
        ("results/measured_vs_predicted.pdf", "measured = predicted"),
        ("results/trial1/angle.pdf", "held (last 1 s off)"),
        ("camera_residuals.pdf", "cell holding a corner"),
    ] {
        crate::print::assert_print_ready(&lab.join(pdf), &[legend]);
    }
    // Two trials of one design marked n = 2 beside their dots.
    let text = std::process::Command::new("pdftotext")
        .arg(lab.join("results/plateau_vs_c.pdf"))
        .arg("-")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&text.stdout).replace(' ', "");
    assert!(text.contains("n=2"), "{text}");
}
