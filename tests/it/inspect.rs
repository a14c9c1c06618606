//! `tracker inspect`: on a frame with one top dot covered, the dot is
//! reported missing where the truth has it, with the nearest rejected
//! blob's reason; on a clear frame every marker is found where analyse
//! finds it; a frame past the end is named.

use crate::support;

#[test]
fn a_covered_dot_is_reported_missing_with_the_nearest_rejection() {
    let out = support::scratch("inspect");
    // The top plate's left dot covered for frames 60 to 64.
    let run = support::shared_run("a15c18t135", 8.0, Some((60, 5)));
    let cam = run.join("camera.yml");
    let video = run.join("runs/a15c18t135.mp4");
    let rig = run.join("calibration/rig.toml");
    let truth = support::true_points(&run, "a15c18t135");
    let inspect = |frame: &str, png: &str| {
        support::tracker(&[
            "inspect",
            video.to_str().unwrap(),
            "--frame",
            frame,
            "--calib",
            cam.to_str().unwrap(),
            "--rig",
            rig.to_str().unwrap(),
            "--out",
            out.join(png).to_str().unwrap(),
        ])
    };
    let (code, stdout, err) = inspect("62", "covered.png");
    assert_eq!(code, Some(0), "{err}");
    assert!(out.join("covered.png").is_file());
    let line = stdout
        .lines()
        .find(|l| l.starts_with("top_dot_left"))
        .unwrap_or_else(|| panic!("{stdout}"));
    assert!(line.contains("missing (expected"), "{line}");
    assert!(
        line.contains("the nearest") && line.contains("rejected: "),
        "{line}"
    );
    // Where the plate's other markers put it: on the truth, within 2 px.
    let nums: Vec<f64> = line
        .split("expected ")
        .nth(1)
        .unwrap()
        .split(')')
        .next()
        .unwrap()
        .split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect();
    let t = truth[62][4];
    let off = (nums[0] - t.0).hypot(nums[1] - t.1);
    assert!(off < 2.0, "expected {off:.1} px from the truth: {line}");
    for m in [
        "base_dot_left",
        "base_dot_right",
        "base_line",
        "top_dot_right",
        "top_line",
    ] {
        let l = stdout.lines().find(|l| l.starts_with(m)).unwrap();
        assert!(!l.contains("missing"), "{l}");
    }
    // A clear frame: all six found, each dot on the truth.
    let (code, stdout, err) = inspect("20", "clear.png");
    assert_eq!(code, Some(0), "{err}");
    for (name, k) in [
        ("base_dot_left", 0),
        ("base_dot_right", 1),
        ("top_dot_left", 4),
        ("top_dot_right", 5),
    ] {
        let l = stdout.lines().find(|l| l.starts_with(name)).unwrap();
        let v: Vec<f64> = l
            .split_whitespace()
            .skip(1)
            .take(2)
            .map(|v| v.parse().unwrap())
            .collect();
        let off = (v[0] - truth[20][k].0).hypot(v[1] - truth[20][k].1);
        assert!(off < 0.1, "{name} {off:.3} px from the truth");
    }
    // Past the end: named, exit 2, no PNG.
    let (code, _, err) = inspect("100000", "none.png");
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("no such frame") && err.contains("a15c18t135.mp4"),
        "{err}"
    );
    assert!(!out.join("none.png").exists());
}
