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
