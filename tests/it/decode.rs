//! The frame source against FFmpeg's own command: every decoded frame's
//! grey image is the video's luma plane byte for byte, for H.264 and MJPEG,
//! at a width the decoder does not pad (the frame views the decoder's
//! plane) and at one it does (the plane is copied row by row). MJPEG is
//! dealt to one decoder per core: its frames too come out identical and
//! in order.

use crate::support;

use opencv::prelude::*;
use std::path::Path;
use std::process::Command;

/// The luma planes of `video` as FFmpeg's command decodes them (the Y
/// plane of its raw output in the decoder's own 4:2:0 format: no range
/// conversion), frame by frame.
fn ffmpeg_luma(video: &Path, (w, h): (usize, usize)) -> Vec<Vec<u8>> {
    let out = Command::new("ffmpeg")
        .args(["-v", "error", "-i"])
        .arg(video)
        .args(["-f", "rawvideo", "-"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let frame = w * h + 2 * (w.div_ceil(2) * h.div_ceil(2));
    out.stdout
        .chunks_exact(frame)
        .map(|f| f[..w * h].to_vec())
        .collect()
}

#[test]
fn decoded_frames_are_the_luma_plane_at_padded_and_unpadded_widths() {
    let dir = support::scratch("decode");
    for (w, h) in [(128, 72), (100, 60)] {
        for (ext, codec) in [("mp4", "libx264"), ("avi", "mjpeg")] {
            let video = dir.join(format!("test_{w}x{h}.{ext}"));
            let status = Command::new("ffmpeg")
                .args(["-v", "error", "-y", "-f", "lavfi", "-i"])
                .arg(format!("testsrc2=size={w}x{h}:rate=10:duration=2"))
                .args(["-c:v", codec, "-pix_fmt"])
                .arg(if codec == "mjpeg" {
                    "yuvj420p"
                } else {
                    "yuv420p"
                })
                .arg(&video)
                .status()
                .unwrap();
            assert!(status.success());
            let want = ffmpeg_luma(&video, (w, h));
            // Every frame unlike the one before: a swap would show.
            assert!(want.windows(2).all(|p| p[0] != p[1]));
            let src = tracker::source::Source::open(&video, 30.0).unwrap();
            let cores = std::thread::available_parallelism().unwrap().get();
            let decoders = if codec == "mjpeg" { cores } else { 1 };
            assert_eq!(src.info.decoders, decoders, "{}", video.display());
            let (frames, decoder) = src.start();
            let mut times = Vec::new();
            let got: Vec<Vec<u8>> = frames
                .iter()
                .map(|f| {
                    times.push(f.t_s);
                    let m = f.image();
                    assert_eq!((m.cols() as usize, m.rows() as usize), (w, h));
                    m.data_bytes().unwrap().to_vec()
                })
                .collect();
            assert!(times.windows(2).all(|t| t[1] > t[0]), "{times:?}");
            decoder.join().unwrap().unwrap();
            assert_eq!(got.len(), want.len(), "{}", video.display());
            assert!(got.len() >= 20, "{}: {} frames", video.display(), got.len());
            for (k, (g, e)) in got.iter().zip(&want).enumerate() {
                assert!(g == e, "{}: frame {k} differs", video.display());
            }
        }
    }
}

/// The angles of an analysis against the run's truth: RMS and worst
/// error over the measured frames, and how many were flagged.
fn angle_errors(dir: &Path, run: &str, track: &tracker::tracking::Track) -> (f64, f64, usize) {
    let err = support::angle_errors(dir, run, track);
    assert_eq!(
        support::truth(dir, run).len(),
        track.rows.len(),
        "one row per frame"
    );
    let rms = (err.iter().map(|e| e * e).sum::<f64>() / err.len() as f64).sqrt();
    let worst = err.iter().fold(0.0f64, |m, e| m.max(e.abs()));
    (rms, worst, track.rows.len() - err.len())
}

/// A run as high-speed cameras write it, an image sequence: 16-bit grey
/// TIFF named `frame_1.tif`, `frame_2.tif`, ... (no zero padding: read in
/// the order of the numbers), 12 bits stored in 16-bit TIFF, 16-bit PNG,
/// and colour BMP. Every frame is read, in order, at its depth, and the
/// angles are the truth's as the run's video gives them.
#[test]
fn image_sequences_are_read_in_order_at_their_depth() {
    let dir = support::scratch("stills-deep");
    let run = "a15c18t135";
    support::synth_runs(
        &dir,
        &[run],
        3.0,
        tracker::synth::Effects::default(),
        false,
        None,
    );
    let video = dir.join(format!("runs/{run}.mp4"));
    let t = {
        let path = dir.join(format!("truth/{run}.csv"));
        let df = tracker::io::read_csv(&path).unwrap();
        tracker::io::f64_column(&df, "t_s", &path).unwrap()
    };
    let fps = 1.0 / (t[1] - t[0]);
    let opts = tracker::tracking::Options {
        stills_fps: fps,
        ..Default::default()
    };
    let analyse = |input: &Path| support::analyse_with_truth(input, false, &opts).unwrap();
    let sequence = |name: &str, pattern: &str, pix_fmt: &str| {
        let out = dir.join(name);
        std::fs::create_dir_all(&out).unwrap();
        let status = Command::new("ffmpeg")
            .args(["-v", "error", "-i"])
            .arg(&video)
            .args(["-pix_fmt", pix_fmt])
            .arg(out.join(pattern))
            .status()
            .unwrap();
        assert!(status.success(), "{name}");
        out
    };
    let tiff16 = sequence("tiff16", "frame_%d.tif", "gray16le");
    // 12 bits in 16: the camera's samples 0 to 4095.
    let tiff12 = dir.join("tiff12");
    std::fs::create_dir_all(&tiff12).unwrap();
    for f in std::fs::read_dir(&tiff16).unwrap() {
        let f = f.unwrap().path();
        let img = image::open(&f).unwrap().into_luma16();
        let twelve = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(
            img.width(),
            img.height(),
            |x, y| image::Luma([img.get_pixel(x, y).0[0] >> 4]),
        );
        twelve.save(tiff12.join(f.file_name().unwrap())).unwrap();
    }
    let png16 = sequence("png16", "f%d.png", "gray16be");
    let bmp = sequence("bmp", "img_%04d.bmp", "bgr24");
    // The camera's own times: 500 frames/s on its clock, read from
    // `timestamps.csv` in the folder, from the first frame's.
    let timed = dir.join("timed");
    std::fs::create_dir_all(&timed).unwrap();
    for f in std::fs::read_dir(&tiff16).unwrap() {
        let f = f.unwrap().path();
        std::fs::copy(&f, timed.join(f.file_name().unwrap())).unwrap();
    }
    let rows: String = (0..t.len())
        .map(|i| format!("{i},{}\n", 7.0 + i as f64 / 500.0))
        .collect();
    std::fs::write(timed.join("timestamps.csv"), format!("frame,t_s\n{rows}")).unwrap();
    let track = analyse(&timed);
    assert!((track.fps - 500.0).abs() < 1e-6, "{}", track.fps);
    for (i, r) in track.rows.iter().enumerate() {
        assert!(
            (r.t_s - i as f64 / 500.0).abs() < 1e-9,
            "frame {i}: {}",
            r.t_s
        );
    }
    let (rms, _, flagged) = angle_errors(&dir, run, &track);
    assert!(rms < 0.05 && flagged == 0, "{rms} {flagged}");
    // A time that goes back is refused, naming the file and the row.
    let back = format!(
        "frame,t_s\n0,0\n1,0.002\n2,0.001\n{}",
        (3..t.len())
            .map(|i| format!("{i},{i}\n"))
            .collect::<String>()
    );
    std::fs::write(timed.join("timestamps.csv"), back).unwrap();
    let e = tracker::source::Source::open(&timed, 30.0)
        .map(|_| ())
        .unwrap_err();
    assert!(matches!(e, tracker::Error::Video { .. }), "{e:?}");
    let e = e.to_string();
    assert!(e.contains("timestamps.csv") && e.contains("row 3"), "{e}");
    let from_video = analyse(&video);
    let (rms, worst, flagged) = angle_errors(&dir, run, &from_video);
    eprintln!("video: rms {rms:.4} deg, worst {worst:.3} deg, {flagged} flagged");
    for seq in [&tiff16, &tiff12, &png16, &bmp] {
        let files = tracker::source::image_files(seq).unwrap();
        assert_eq!(files.len(), t.len(), "{}", seq.display());
        let track = analyse(seq);
        let (rms, worst, flagged) = angle_errors(&dir, run, &track);
        eprintln!(
            "{}: rms {rms:.4} deg, worst {worst:.3} deg, {flagged} flagged",
            seq.display()
        );
        assert!(
            rms < 0.05 && worst < 0.2 && flagged == 0,
            "{}",
            seq.display()
        );
        // The frames' times are the truth's.
        let last = track.rows.last().unwrap().t_s;
        assert!((last - t[t.len() - 1]).abs() < 1e-9, "{last}");
    }
}

/// A run in the deep formats phones and cameras record: 10-bit HEVC,
/// ProRes 422 10-bit, 16- and 12-bit grey FFV1. Each is read at its depth
/// (the luma plane scaled once to 8 bits, never through RGB), and the
/// angles are the truth's; an RGB video is refused naming its codec and
/// pixel format.
#[test]
fn deep_videos_are_read_and_rgb_is_refused_by_name() {
    let dir = support::scratch("deep-video");
    let run = "a18c30t150";
    support::synth_runs(
        &dir,
        &[run],
        3.0,
        tracker::synth::Effects::default(),
        false,
        None,
    );
    let video = dir.join(format!("runs/{run}.mp4"));
    let analyse = |input: &Path| {
        support::analyse_with_truth(input, false, &tracker::tracking::Options::default())
    };
    let convert = |name: &str, args: &[&str]| {
        let out = dir.join(name);
        let status = Command::new("ffmpeg")
            .args(["-v", "error", "-i"])
            .arg(&video)
            .args(args)
            .arg(&out)
            .status()
            .unwrap();
        assert!(status.success(), "{name}");
        out
    };
    let deep = [
        convert(
            "hevc10.mp4",
            &[
                "-c:v",
                "libx265",
                "-pix_fmt",
                "yuv420p10le",
                "-crf",
                "12",
                "-x265-params",
                "log-level=error",
            ],
        ),
        convert(
            "prores10.mov",
            &[
                "-c:v",
                "prores_ks",
                "-profile:v",
                "2",
                "-pix_fmt",
                "yuv422p10le",
            ],
        ),
        convert("ffv1_16.mkv", &["-c:v", "ffv1", "-pix_fmt", "gray16le"]),
        convert("ffv1_12.mkv", &["-c:v", "ffv1", "-pix_fmt", "gray12le"]),
    ];
    for v in &deep {
        let track = analyse(v).unwrap_or_else(|e| panic!("{}: {e}", v.display()));
        let (rms, worst, flagged) = angle_errors(&dir, run, &track);
        eprintln!(
            "{}: rms {rms:.4} deg, worst {worst:.3} deg, {flagged} flagged",
            v.display()
        );
        assert!(rms < 0.05 && worst < 0.2 && flagged == 0, "{}", v.display());
    }
    let rgb = convert("rgb.mkv", &["-c:v", "ffv1", "-pix_fmt", "bgr0"]);
    let e = analyse(&rgb).map(|_| ()).unwrap_err();
    assert!(matches!(e, tracker::Error::Video { .. }), "{e:?}");
    let e = e.to_string();
    assert!(e.contains("ffv1") && e.contains("bgr0"), "{e}");
}
