//! No crash, no hang, no silent acceptance, nothing half-written: each
//! case of the bad-input probe (numbered as in the issue) reproduced, and a
//! seeded fuzz harness over the rig, camera, voltage, protocol and model
//! files, through the library's parsers and the CLI.

use crate::support;

use std::path::Path;
use support::Camp;
use tracker::synth::SplitMix;

use support::tracker_joined as run;

/// Exit 2 with a message containing every one of `needles`.
fn refused(args: &[&str], needles: &[&str]) {
    let (code, out) = run(args, 60);
    assert_eq!(code, Some(2), "{args:?}: {out}");
    for n in needles {
        assert!(out.contains(n), "{args:?}: '{n}' not in: {out}");
    }
    assert!(!out.contains("panicked"), "{args:?}: {out}");
}

#[test]
fn case_1_2_3_the_model_is_bounded() {
    let o = support::scratch("bad-model");
    let out = o.to_str().unwrap();
    let one = ["model", "--params", "a15c18t135", "--out", out];
    refused(
        &[&one[..], &["--set", "v_max=1e12"]].concat(),
        &["steps", "at most 10000"],
    );
    refused(&[&one[..], &["--set", "v_step=1e-6"]].concat(), &["v_step"]);
    refused(
        &["model", "optimise", "--step", "0", "--out", out],
        &["--step"],
    );
    refused(
        &["model", "optimise", "--t-step", "0", "--out", out],
        &["--t-step"],
    );
    refused(
        &["model", "optimise", "--step", "0.01", "--out", out],
        &["at most 100000"],
    );
    for (flag, v) in [("--c", "0"), ("--c", "inf"), ("--c", "NaN"), ("--t", "0")] {
        refused(&["model", "grid", flag, v, "--out", out], &[flag]);
    }
    // A grid of which no design is solved still draws (an empty chart).
    let fig = o.join("empty");
    tracker::report::write_figure(&fig, &tracker::report::GridFigure(&[])).unwrap();
    assert!(fig.with_extension("png").is_file());
}

#[test]
fn case_4_5_9_every_number_is_checked() {
    let c = Camp::get();
    let video = c.p("runs/a18c30t150.mp4");
    let rig = c.p("calibration/rig.toml");
    let cam = c.p("calibration/camera.yml");
    let o = support::scratch("bad-numbers");
    let out = o.to_str().unwrap();
    refused(
        &[
            "calibrate",
            &video,
            "--rig",
            &rig,
            "--every",
            "0",
            "--out",
            &format!("{out}/c.yml"),
        ],
        &["--every"],
    );
    refused(
        &[
            "calibrate",
            &c.p("calibration/frames"),
            "--rig",
            &rig,
            "--drop-ratio",
            "nan",
            "--out",
            &format!("{out}/c.yml"),
        ],
        &["--drop-ratio"],
    );
    let base = [
        "analyse", &video, "--calib", &cam, "--rig", &rig, "--out", out,
    ];
    for (flag, bad) in [
        ("--fps", "0"),
        ("--fps", "nan"),
        ("--max-residual", "inf"),
        ("--max-residual", "0"),
        ("--returns-below", "nan"),
        ("--returns-below", "0"),
        ("--stays-above", "inf"),
        ("--on", "0"),
        ("--off", "0"),
        ("--off", "nan"),
        ("--on", "-1"),
    ] {
        refused(
            &[&base[..], &[flag, bad]].concat(),
            &[flag.trim_start_matches('-')],
        );
    }
    refused(
        &[
            &base[..],
            &["--returns-below", "0.9", "--stays-above", "0.1"],
        ]
        .concat(),
        &["--returns-below", "--stays-above"],
    );
    refused(
        &[&base[..], &["--set", "segments=40.5"]].concat(),
        &["segments", "40.5"],
    );
    refused(&[&base[..], &["--set", "n=2.5"]].concat(), &["n", "2.5"]);
    refused(
        &["model", "optimise", "--max-field", "nan", "--out", out],
        &["--max-field"],
    );
    refused(
        &[
            "batch",
            c.dir.to_str().unwrap(),
            "--out",
            out,
            "--jobs",
            "0",
        ],
        &["--jobs"],
    );
    // A folder of frames at 0 fps: refused before any work.
    refused(
        &[
            "analyse",
            &c.p("calibration/frames"),
            "--params",
            "a15c18t135",
            "--calib",
            &cam,
            "--rig",
            &rig,
            "--out",
            out,
            "--fps",
            "0",
        ],
        &["--fps"],
    );
    assert!(!o.join("a18c30t150").exists() && !o.join("a15c18t135").exists());
}

#[test]
fn case_6_a_cut_image_is_named() {
    let dir = support::scratch("bad-jpeg");
    let data = support::opencv_samples();
    let rig = dir.join("rig.toml");
    std::fs::write(
        &rig,
        "[[board]]\nname = \"sample\"\ninner_corners = [9, 6]\nsquare_mm = 25.0\nrole = \"calibration\"\n",
    )
    .unwrap();
    for (k, name) in ["left01.jpg", "left02.jpg", "left03.jpg", "left04.jpg"]
        .iter()
        .enumerate()
    {
        std::fs::copy(data.join(name), dir.join(name)).unwrap();
        let _ = k;
    }
    for fraction in [0.1, 0.5] {
        let full = std::fs::read(data.join("left03.jpg")).unwrap();
        let cut = &full[..(full.len() as f64 * fraction) as usize];
        std::fs::write(dir.join("left03.jpg"), cut).unwrap();
        let out = dir.join("cam.yml");
        refused(
            &[
                "calibrate",
                dir.to_str().unwrap(),
                "--rig",
                rig.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
            &["left03.jpg", "truncated"],
        );
        assert!(!out.exists());
    }
    // A cut PNG too.
    let png = dir.join("frame.png");
    let bytes = std::fs::read(Camp::get().dir.join("calibration/frames/still_00.png")).unwrap();
    std::fs::write(&png, &bytes[..bytes.len() / 2]).unwrap();
    let e = tracker::source::read_gray(&png).unwrap_err();
    assert!(matches!(e, tracker::Error::Video { .. }), "{e:?}");
    let e = e.to_string();
    assert!(e.contains("frame.png") && e.contains("truncated"), "{e}");
}

#[test]
fn case_7_rig_files() {
    let p = Path::new("rig.toml");
    let board = |name: &str, grid: &str| {
        format!("[[board]]\nname = \"{name}\"\ninner_corners = {grid}\nsquare_mm = 10.0\nrole = \"calibration\"\n")
    };
    let e = tracker::rig::Rig::parse(&board("a", "[8, 5, 3]"), p).unwrap_err();
    assert!(matches!(e, tracker::Error::Rig { .. }), "{e:?}");
    let e = e.to_string();
    assert!(e.contains("inner_corners") && e.contains("two"), "{e}");
    let e = tracker::rig::Rig::parse(&(board("a", "[8, 5]") + &board("a", "[9, 6]")), p)
        .unwrap_err()
        .to_string();
    assert!(e.contains("same name"), "{e}");
    let rig = tracker::rig::Rig::default().to_toml();
    let three = rig.replacen(
        "dots = [[-15.0, -8.0], [15.0, -8.0]]",
        "dots = [[-15.0, -8.0], [15.0, -8.0], [0.0, 0.0]]",
        1,
    );
    assert_ne!(three, rig, "the default rig file has the base dots line");
    let e = tracker::rig::Rig::parse(&three, p).unwrap_err().to_string();
    assert!(e.contains("markers.base.dots"), "{e}");
}

#[test]
fn case_8_10_11_13_camera_files() {
    use tracker::calibration::CameraFile;
    let c = Camp::get();
    let dir = support::scratch("bad-camera");
    let good = CameraFile::load(&c.dir.join("calibration/camera.yml"))
        .unwrap()
        .into_inner();
    let yml = dir.join("camera.yml");
    // 8: a negative focal length (YAML and JSON), a height that disagrees,
    // a repeated YAML key.
    let mut neg = good.clone();
    neg.intrinsics.fx = -1100.0;
    neg.write(&yml).unwrap();
    for f in [&yml, &yml.with_extension("json")] {
        let e = CameraFile::load(f).unwrap_err();
        assert!(matches!(e, tracker::Error::Camera { .. }), "{e:?}");
        let e = e.to_string();
        assert!(
            e.contains("fx") && e.contains(f.file_name().unwrap().to_str().unwrap()),
            "{e}"
        );
    }
    let mut tall = good.clone();
    tall.image_height = 721;
    let j = dir.join("tall.json");
    tracker::io::write_json(&j, &tall).unwrap();
    assert!(CameraFile::load(&j)
        .unwrap_err()
        .to_string()
        .contains("721"));
    good.write(&yml).unwrap();
    let text = std::fs::read_to_string(&yml).unwrap();
    std::fs::write(&yml, format!("{text}image_width: 640\n")).unwrap();
    let e = CameraFile::load(&yml).unwrap_err().to_string();
    assert!(e.contains("image_width") && e.contains("twice"), "{e}");
    // 10: the file named is used: a corrupt YAML with a valid twin is an
    // error; a broken twin beside a valid YAML is left out, with a warning.
    std::fs::write(&yml, "%YAML:1.0\ncamera_matrix: [oops\n").unwrap();
    assert!(CameraFile::load(&yml)
        .unwrap_err()
        .to_string()
        .contains("camera.yml"));
    good.write(&yml).unwrap();
    std::fs::write(yml.with_extension("json"), "{\"image_width\": 12").unwrap();
    let (cam, notes) = CameraFile::load_with_notes(&yml).unwrap();
    assert_eq!(cam.intrinsics.fx, good.intrinsics.fx);
    assert!(
        notes
            .iter()
            .any(|n| n.contains("camera.json") && n.contains("unreadable")),
        "{notes:?}"
    );
    let out = dir.join("r");
    let (code, text) = c.analyse_with(Some(&yml), &out, &[]);
    assert_eq!(code, Some(0), "{text}");
    assert!(
        text.contains("warning") && text.contains("camera.json"),
        "{text}"
    );
    // 11: fx 0 or NaN, or a plane moved: the calibration file is named.
    for (what, f) in [
        (
            "fx",
            Box::new(|c: &mut CameraFile| c.intrinsics.fx = 0.0) as Box<dyn Fn(&mut CameraFile)>,
        ),
        (
            "fx",
            Box::new(|c: &mut CameraFile| c.intrinsics.fx = f64::NAN),
        ),
        (
            "motion plane",
            Box::new(|c: &mut CameraFile| {
                if let Some(p) = c.plane.as_mut() {
                    p.tvec[2] *= 40.0;
                }
            }),
        ),
    ] {
        let mut bad = good.clone();
        f(&mut bad);
        let j = dir.join("bad.json");
        tracker::io::write_json(&j, &bad).unwrap();
        let (code, text) = c.analyse_with(Some(&j), &dir.join("r11"), &[]);
        assert_eq!(code, Some(2), "{text}");
        assert!(text.contains("bad.json") && text.contains(what), "{text}");
        assert!(!text.contains("markers were not found"), "{text}");
    }
    // 13: --out cam.json is refused (its twin would overwrite it).
    let cj = dir.join("cam.json");
    refused(
        &[
            "calibrate",
            &c.p("calibration/frames"),
            "--rig",
            &c.p("calibration/rig.toml"),
            "--out",
            cj.to_str().unwrap(),
        ],
        &["cam.json", "YAML"],
    );
    assert!(!cj.exists());
}

#[test]
fn case_12_messages_name_the_value() {
    let o = support::scratch("bad-set");
    let out = o.to_str().unwrap();
    let one = ["model", "--params", "a15c18t135", "--out", out];
    refused(
        &[&one[..], &["--set", "segments=-5"]].concat(),
        &["segments", "-5"],
    );
    refused(
        &[&one[..], &["--set", "E_B=nan"]].concat(),
        &["E_B", "not a finite number"],
    );
    refused(&[&one[..], &["--set", "v_max=0"]].concat(), &["v_max"]);
    refused(
        &[&one[..], &["--set", "n=1e9"]].concat(),
        &["n = 1000000000", "1 to 1000"],
    );
    refused(
        &["synth", out, "--runs", "a15c18t135,a18c30t150,a15c18t135"],
        &["--runs", "a15c18t135 is given twice"],
    );
    let c = Camp::get();
    let mut a = c.analyse_args(&c.dir.join("runs/a18c30t150.mp4"), None, &o);
    a.extend(["--voltage-columns".into(), "t_s,v_left_V,v_left_V".into()]);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    refused(&a, &["t_s,v_left_V,v_left_V", "named twice"]);
}

#[test]
fn case_14_nothing_half_written() {
    let c = Camp::get();
    let dir = support::scratch("bad-log");
    let log = dir.join("log.csv");
    std::fs::write(&log, "t_s,v_left_V\n0,0\n").unwrap();
    let out = dir.join("r");
    let (code, text) = c.analyse(&out, &["--voltage", log.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{text}");
    assert!(text.contains("log.csv"), "{text}");
    assert!(!out.join("a18c30t150").exists(), "a run folder was left");
    // A folder of that name that holds no run is never replaced.
    std::fs::create_dir_all(out.join("a18c30t150/summary.json")).unwrap();
    let (code, text) = c.analyse(&out, &["--no-voltage"]);
    assert_eq!(code, Some(2), "{text}");
    assert!(text.contains("holds no run's results"), "{text}");
    assert!(out.join("a18c30t150/summary.json").is_dir());
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains("partial"))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn case_15_stale_runs_leave_the_table() {
    // A campaign of two runs: the tiny run twice under two names.
    let camp = Camp::get().copied_as("bad-batch", &["a18c30t150", "a15c30t150"]);
    let c = camp.to_str().unwrap();
    let res = camp.join("results");
    let r = res.to_str().unwrap();
    // 16 (one batch at a time): data_safety's lock test.
    let (code, out) = support::batch_quietly(&camp, &res);
    assert!(code == Some(0) || code == Some(3), "{out}");
    assert_eq!(support::rows(&res.join("campaign.csv")).len(), 3);
    // 15: a run removed from the campaign leaves the table, by batch and
    // by merge, and is named.
    std::fs::remove_file(camp.join("runs/a15c30t150.mp4")).unwrap();
    let (code, out) = run(&["batch", c, "--out", r], 120);
    assert!(code == Some(0) || code == Some(3), "{out}");
    assert!(
        out.contains("a15c30t150") && out.contains("no longer in the campaign"),
        "{out}"
    );
    let rows = support::rows(&res.join("campaign.csv"));
    assert_eq!(rows.len(), 2, "{rows:?}");
    let (code, out) = run(&["merge", r], 60);
    assert_eq!(code, Some(0), "{out}");
    assert_eq!(support::rows(&res.join("campaign.csv")).len(), 2);
}

/// A mutation of a text file: flipped bytes, cut, lines dropped or
/// repeated, numbers replaced by odd ones, garbage inserted.
fn mutate(text: &str, rng: &mut SplitMix) -> Vec<u8> {
    let mut b = text.as_bytes().to_vec();
    let pick = |rng: &mut SplitMix, n: usize| {
        ((rng.uniform() * n as f64) as usize).min(n.saturating_sub(1))
    };
    match pick(rng, 6) {
        0 => {
            for _ in 0..1 + pick(rng, 4) {
                let i = pick(rng, b.len());
                if !b.is_empty() {
                    b[i] ^= 1 << pick(rng, 8);
                }
            }
        }
        1 => b.truncate(pick(rng, b.len() + 1)),
        2 | 3 => {
            let mut lines: Vec<&str> = text.lines().collect();
            let i = pick(rng, lines.len());
            if pick(rng, 2) == 0 {
                lines.remove(i.min(lines.len().saturating_sub(1)));
            } else {
                let l = lines[i];
                lines.insert(i, l);
            }
            b = lines.join("\n").into_bytes();
        }
        4 => {
            let odd = [
                "nan", "inf", "-1", "0", "1e308", "abc", "-0", "1e-300", "\"x\"", "",
            ];
            let s = String::from_utf8_lossy(&b).into_owned();
            let nums: Vec<(usize, usize)> = s
                .match_indices(|c: char| c.is_ascii_digit())
                .map(|(i, _)| {
                    let end = s[i..]
                        .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-'))
                        .map(|e| i + e)
                        .unwrap_or(s.len());
                    (i, end)
                })
                .collect();
            if let Some(&(i, e)) = nums.get(pick(rng, nums.len().max(1))) {
                let mut t = s.clone();
                t.replace_range(i..e, odd[pick(rng, odd.len())]);
                b = t.into_bytes();
            }
        }
        _ => {
            let i = pick(rng, b.len() + 1);
            let junk: Vec<u8> = (0..1 + pick(rng, 12))
                .map(|_| pick(rng, 256) as u8)
                .collect();
            b.splice(i..i, junk);
        }
    }
    b
}

#[test]
fn fuzz_files_never_panic_hang_or_leave_output() {
    use tracker::calibration::CameraFile;
    let c = Camp::get();
    let dir = support::scratch("fuzz");
    let rig = std::fs::read_to_string(c.dir.join("calibration/rig.toml")).unwrap();
    let yml = std::fs::read_to_string(c.dir.join("calibration/camera.yml")).unwrap();
    let json = std::fs::read_to_string(c.dir.join("calibration/camera.json")).unwrap();
    let volt = std::fs::read_to_string(c.dir.join("voltage/a18c30t150.csv")).unwrap();
    let volt: String = volt.lines().take(400).collect::<Vec<_>>().join("\n");
    let model = "E_B = 1.7e9\nkappa = 1.25\nsegments = 40\n";
    let protocol = "on_s = 2.0\noff_s = 4.0\nfirst = \"left\"\nvoltage_v = 3000\n";
    let mut rng = SplitMix::new(2026);
    let mut cases = 0;
    // The library's parsers: 360 mutated files.
    for k in 0..360 {
        let f = dir.join(format!("case{k}"));
        let (kind, text) = match k % 6 {
            0 => ("rig.toml", rig.as_str()),
            1 => ("camera.yml", yml.as_str()),
            2 => ("camera.json", json.as_str()),
            3 => ("voltage.csv", volt.as_str()),
            4 => ("model.toml", model),
            _ => ("protocol.toml", protocol),
        };
        std::fs::create_dir_all(&f).unwrap();
        let path = f.join(kind);
        std::fs::write(&path, mutate(text, &mut rng)).unwrap();
        let result = std::panic::catch_unwind(|| match kind {
            "rig.toml" => tracker::rig::Rig::load(&path).map(|_| ()),
            "camera.yml" | "camera.json" => CameraFile::load_with_notes(&path).map(|_| ()),
            "voltage.csv" => tracker::cycles::VoltageLog::load(
                &path,
                &tracker::signal::Columns::new("t_s", "v_left_V", "v_right_V"),
            )
            .map(|_| ()),
            "model.toml" => tracker::model::ModelParams::preset(tracker::model::Preset::Calibrated)
                .apply_file(&path)
                .map(|_| ()),
            _ => tracker::protocol::Protocol::load(&path).map(|_| ()),
        });
        let r = result.unwrap_or_else(|_| panic!("{kind} case {k} panicked: {}", path.display()));
        if let Err(e) = r {
            // The fault is of the kind of file read (a file no parser
            // reads, a table polars refuses, is the file's own).
            use tracker::Error as E;
            let of_its_kind = match kind {
                "rig.toml" => matches!(e, E::Rig { .. }),
                "camera.yml" | "camera.json" => matches!(e, E::Camera { .. }),
                "voltage.csv" => matches!(e, E::Log { .. } | E::Table { .. }),
                "model.toml" => matches!(e, E::ModelFile { .. }),
                _ => matches!(e, E::Campaign { .. }),
            };
            assert!(
                of_its_kind,
                "{kind} case {k}: not a fault of its kind: {e:?}"
            );
            assert!(
                e.to_string().contains(kind),
                "{kind} case {k}: the file is not named: {e}"
            );
        }
        cases += 1;
    }
    // The CLI: mutated voltage logs and camera files into analyse, model
    // files into model; bounded in time, exit 0, 2 or 3, and a failed run
    // leaves no run folder.
    for k in 0..30 {
        let f = dir.join(format!("cli{k}"));
        std::fs::create_dir_all(&f).unwrap();
        let out = f.join("r");
        let (code, text) = match k % 3 {
            0 => {
                let p = f.join("voltage.csv");
                std::fs::write(&p, mutate(&volt, &mut rng)).unwrap();
                c.analyse(&out, &["--voltage", p.to_str().unwrap()])
            }
            1 => {
                let p = f.join("camera.json");
                std::fs::write(&p, mutate(&json, &mut rng)).unwrap();
                c.analyse_with(Some(&p), &out, &["--no-voltage"])
            }
            _ => {
                let p = f.join("model.toml");
                std::fs::write(&p, mutate(model, &mut rng)).unwrap();
                run(
                    &[
                        "model",
                        "--params",
                        "a15c18t135",
                        "--model-file",
                        p.to_str().unwrap(),
                        "--out",
                        out.to_str().unwrap(),
                    ],
                    60,
                )
            }
        };
        assert!(
            matches!(code, Some(0) | Some(2) | Some(3)),
            "cli case {k}: {code:?} {text}"
        );
        assert!(!text.contains("panicked"), "cli case {k}: {text}");
        if code == Some(2) && k % 3 != 2 {
            assert!(
                !out.join("a18c30t150").exists(),
                "cli case {k} left a run folder: {text}"
            );
        }
        cases += 1;
    }
    eprintln!("{cases} fuzz cases");
    assert!(cases >= 300);
}

#[test]
fn paired_flags_take_the_comma_form_and_refuse_one_value() {
    let o = support::scratch("pairs");
    let out = o.to_str().unwrap();
    let (code, text) = run(
        &[
            "model",
            "optimise",
            "--a-range",
            "12,14",
            "--c-range",
            "18,20",
            "--t-range",
            "1.35,1.40",
            "--out",
            out,
        ],
        60,
    );
    assert_eq!(code, Some(0), "{text}");
    refused(
        &["model", "optimise", "--a-range", "12", "--out", out],
        &["--a-range"],
    );
    let s = o.join("s");
    let base = [
        "synth",
        s.to_str().unwrap(),
        "--runs",
        "a15c18t135",
        "--duration",
        "0.3",
        "--stills",
        "0",
        "--handheld",
        "0",
        "--quiet",
    ];
    let (code, text) = run(&[&base[..], &["--occlude", "2,3"]].concat(), 60);
    assert_eq!(code, Some(0), "{text}");
    refused(&[&base[..], &["--occlude", "2"]].concat(), &["--occlude"]);
    let c = Camp::get();
    let (code, text) = c.analyse(&o.join("r"), &["--voltage-columns", "t_s,v_left_V"]);
    assert_eq!(code, Some(2), "{text}");
    assert!(text.contains("--voltage-columns"), "{text}");
}

#[test]
fn repeated_trials_are_all_kept() {
    let src = Camp::get();
    let camp = src.copied_as("trials", &["a18c30t150", "a18c30t150_2", "a18c30t150-r3"]);
    let res = camp.join("results");
    let (code, out) = support::batch_quietly(&camp, &res);
    assert!(code == Some(0) || code == Some(3), "{out}");
    let rows = support::rows(&res.join("campaign.csv"));
    let runs: Vec<&str> = rows[1..].iter().map(|r| r[0].as_str()).collect();
    assert_eq!(runs, ["a18c30t150", "a18c30t150-r2", "a18c30t150-r3"]);
    let trial = rows[0].iter().position(|h| h == "trial").unwrap();
    assert_eq!(rows[2][trial], "2");
    let designs = support::rows(&res.join("campaign_designs.csv"));
    assert_eq!(designs.len(), 2, "{designs:?}");
    let trials = designs[0].iter().position(|h| h == "trials").unwrap();
    assert_eq!(designs[1][trials], "3");
    // Two names of one trial are one run twice: reported, neither used.
    std::fs::copy(
        src.dir.join("runs/a18c30t150.mp4"),
        camp.join("runs/a18c30t150-r2.mp4"),
    )
    .unwrap();
    let (code, out) = run(
        &[
            "batch",
            camp.to_str().unwrap(),
            "--out",
            res.to_str().unwrap(),
        ],
        120,
    );
    assert_eq!(code, Some(2), "{out}");
    assert!(
        out.contains("a18c30t150-r2 appears more than once"),
        "{out}"
    );
}

#[test]
fn completions_and_missing_files_say_what_to_do() {
    for shell in ["bash", "zsh", "fish"] {
        let (code, out) = run(&["completions", shell], 30);
        assert_eq!(code, Some(0), "{out}");
        assert!(
            out.contains("tracker") && out.contains("analyse"),
            "{shell}"
        );
    }
    let c = Camp::get();
    let o = support::scratch("missing");
    let nope = o.join("nope.yml");
    let (code, out) = c.analyse_with(Some(&nope), &o, &[]);
    assert_eq!(code, Some(2), "{out}");
    assert!(out.contains("tracker calibrate"), "{out}");
    assert_eq!(
        out.matches("nope.yml").count(),
        1,
        "the file is named once: {out}"
    );
    let video = c.p("runs/a18c30t150.mp4");
    let cam = c.p("calibration/camera.yml");
    refused(
        &[
            "analyse",
            &video,
            "--calib",
            &cam,
            "--rig",
            o.join("no.toml").to_str().unwrap(),
            "--out",
            o.to_str().unwrap(),
        ],
        &["no.toml", "no such rig file"],
    );
}

/// A compliance video whose name cannot name a results folder of its own
/// (`..mp4`, `...mp4`, a hidden name) is refused, naming the file, before
/// anything is written: the results folder and what lies beside it are
/// untouched.
#[test]
fn a_compliance_video_named_with_dots_is_refused_and_touches_nothing() {
    let c = Camp::get();
    let dir = support::scratch("dot-names");
    let keep = dir.join("R/keep.txt");
    std::fs::create_dir_all(keep.parent().unwrap()).unwrap();
    std::fs::write(&keep, "an earlier result").unwrap();
    let log = dir.join("force.csv");
    std::fs::write(&log, "t_s,force_N\n0,0\n1,0\n").unwrap();
    let (cam, rig) = (
        c.dir.join("calibration/camera.yml"),
        c.dir.join("calibration/rig.toml"),
    );
    for name in ["..mp4", "...mp4", ".hidden.mp4"] {
        let video = dir.join(name);
        std::fs::copy(c.dir.join("runs/a18c30t150.mp4"), &video).unwrap();
        refused(
            &[
                "compliance",
                video.to_str().unwrap(),
                "--force",
                log.to_str().unwrap(),
                "--calib",
                cam.to_str().unwrap(),
                "--rig",
                rig.to_str().unwrap(),
                "--out",
                dir.join("R/sub").to_str().unwrap(),
            ],
            &[name, "cannot name"],
        );
        assert_eq!(std::fs::read_to_string(&keep).unwrap(), "an earlier result");
        assert!(!dir.join("R/sub").exists(), "{name}");
    }
}

/// A logger's CSV as labs' tools write it: trailing blank lines are no
/// rows (accepted); decimal commas, a spreadsheet's semicolons and bytes
/// that are not UTF-8 are refused with what to do, naming the line.
#[test]
fn a_logs_blank_lines_are_accepted_and_its_odd_forms_named() {
    let c = Camp::get();
    let dir = support::scratch("log-forms");
    let own = std::fs::read_to_string(c.dir.join("voltage/a18c30t150.csv")).unwrap();
    let out = dir.join("results");
    let analyse = |log: &Path| {
        let mut a = c.analyse_args(&c.dir.join("runs/a18c30t150.mp4"), None, &out);
        a.extend([
            "--voltage".into(),
            log.to_string_lossy().into_owned(),
            "-q".into(),
        ]);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        run(&a, 60)
    };
    let blank = dir.join("blank.csv");
    std::fs::write(&blank, format!("{own}\n\n  \n\r\n")).unwrap();
    let (code, text) = analyse(&blank);
    assert!(matches!(code, Some(0) | Some(3)), "{text}");
    let s = support::json(&out.join("a18c30t150/summary.json"));
    assert_eq!(s["segmentation"]["source"], "voltage log", "{s}");
    let comma = dir.join("comma.csv");
    std::fs::write(&comma, own.replace('.', ",")).unwrap();
    let (code, text) = analyse(&comma);
    assert_eq!(code, Some(2), "{text}");
    assert!(
        text.contains("comma.csv") && text.contains("decimal commas"),
        "{text}"
    );
    assert!(!text.contains("truncate_ragged_lines"), "{text}");
    let semi = dir.join("semicolon.csv");
    std::fs::write(&semi, own.replace(',', ";").replace('.', ",")).unwrap();
    let (code, text) = analyse(&semi);
    assert_eq!(code, Some(2), "{text}");
    assert!(text.contains("separated by ';'"), "{text}");
    let mut bytes = own.clone().into_bytes();
    let fifth = bytes
        .iter()
        .enumerate()
        .filter(|(_, &b)| b == b'\n')
        .nth(3)
        .unwrap()
        .0;
    bytes.insert(fifth + 1, 0xff);
    let latin = dir.join("latin.csv");
    std::fs::write(&latin, bytes).unwrap();
    let (code, text) = analyse(&latin);
    assert_eq!(code, Some(2), "{text}");
    assert!(text.contains("latin.csv: line 5: not UTF-8"), "{text}");
}

#[test]
fn a_cut_angles_table_is_named_not_the_markers_table() {
    let c = Camp::get();
    let out = support::scratch("cut-angles");
    let (code, text) = c.analyse(&out, &["--quiet"]);
    assert!(matches!(code, Some(0) | Some(3)), "{text}");
    let angles = out.join("a18c30t150/angles.csv");
    let full = std::fs::read(&angles).unwrap();
    std::fs::write(&angles, &full[..full.len() / 3]).unwrap();
    let run = out.join("a18c30t150");
    let (code, _, err) = support::tracker(&["overlay", run.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("angles.csv: ") && err.contains("cut short") && !err.contains("markers.csv"),
        "{err}"
    );
}

#[test]
fn a_campaign_camera_file_that_is_no_file_is_an_error_not_a_recalibration() {
    let camp = Camp::get().copied_as("camera-dev-zero", &["a18c30t150"]);
    let cam = camp.join("calibration/camera.yml");
    std::fs::remove_file(&cam).unwrap();
    std::fs::remove_file(camp.join("calibration/camera.json")).unwrap();
    std::os::unix::fs::symlink("/dev/zero", &cam).unwrap();
    let out = camp.join("results");
    let (code, text) = support::batch_quietly(&camp, &out);
    assert_eq!(code, Some(2), "{text}");
    assert!(
        text.contains("camera.yml") && text.contains("not a regular file"),
        "{text}"
    );
    assert!(
        !out.join("calibration/camera.yml").exists(),
        "recalibrated: {text}"
    );
}

#[test]
fn an_empty_moment_range_names_the_flag() {
    let (code, _, err) = support::tracker(&[
        "model",
        "moment",
        "--params",
        "a18c24t140",
        "--range",
        "0,0",
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("--range") && err.contains("FROM < TO"),
        "{err}"
    );
}
