//! Videos written by piping raw frames into the `ffmpeg` command
//! (`scripts/setup.sh` installs it): the synthetic runs, and the overlay.

use crate::error::{Error, Result};
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

/// Container and codec of the run videos.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum VideoFormat {
    /// H.264 in MP4, as a lab camera records.
    Mp4,
    /// Motion JPEG in AVI.
    Avi,
}

impl VideoFormat {
    pub fn extension(&self) -> &'static str {
        match self {
            VideoFormat::Mp4 => "mp4",
            VideoFormat::Avi => "avi",
        }
    }
}

/// The layout of the raw frames given to a `VideoSink`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pixels {
    /// One byte per pixel.
    Gray,
    /// Three bytes per pixel, blue first (OpenCV's order).
    Bgr,
}

/// An ffmpeg process encoding raw frames into a video file, written to a
/// temporary name and renamed when complete.
pub struct VideoSink {
    child: Child,
    tmp: PathBuf,
    path: PathBuf,
    finished: bool,
}

impl Drop for VideoSink {
    /// A sink dropped before `finish` (an error on the way) stops ffmpeg
    /// and leaves no partial file behind.
    fn drop(&mut self) {
        if !self.finished {
            let _ = self.child.kill();
            let _ = self.child.wait();
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

impl VideoSink {
    /// Starts ffmpeg for `w` x `h` frames of `pixels` at `fps`: H.264 at
    /// constant rate factor `crf`, or MJPEG at quality `crf / 8`.
    pub fn open(
        path: &Path,
        w: usize,
        h: usize,
        fps: f64,
        format: VideoFormat,
        crf: u32,
        pixels: Pixels,
    ) -> Result<VideoSink> {
        let dir = path.parent().unwrap_or(Path::new("."));
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let tmp = path.with_extension(format!("{}.tmp", format.extension()));
        let mut cmd = Command::new("ffmpeg");
        cmd.args([
            "-hide_banner",
            "-loglevel",
            "error",
            "-y",
            "-f",
            "rawvideo",
            "-pix_fmt",
            match pixels {
                Pixels::Gray => "gray",
                Pixels::Bgr => "bgr24",
            },
        ])
        .args([
            "-s",
            &format!("{w}x{h}"),
            "-r",
            &format!("{fps}"),
            "-i",
            "-",
        ]);
        match format {
            VideoFormat::Mp4 => cmd
                .args([
                    "-c:v",
                    "libx264",
                    "-preset",
                    "veryfast",
                    "-crf",
                    &crf.to_string(),
                ])
                .args(["-pix_fmt", "yuv420p", "-f", "mp4"]),
            VideoFormat::Avi => cmd
                .args(["-c:v", "mjpeg", "-q:v", &(crf / 8).max(1).to_string()])
                .args(["-pix_fmt", "yuvj420p", "-f", "avi"]),
        };
        // Absolute, so that a path starting with '-' is never read as an
        // option.
        cmd.arg(std::path::absolute(&tmp).unwrap_or_else(|_| tmp.clone()))
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        let child = cmd.spawn().map_err(|e| {
            Error::bad_file(
                path,
                format!("cannot start ffmpeg to encode this video ({e}); run scripts/setup.sh"),
            )
        })?;
        Ok(VideoSink {
            child,
            tmp,
            path: path.to_path_buf(),
            finished: false,
        })
    }

    /// One frame's bytes, row by row. When ffmpeg stops taking them (it
    /// failed: a full disk, say), its own reason is the error.
    pub fn write(&mut self, frame: &[u8]) -> Result<()> {
        let stdin = self.child.stdin.as_mut().expect("stdin is piped");
        match stdin.write_all(frame) {
            Ok(()) => Ok(()),
            Err(e) => {
                let (_, why) = self.ended()?;
                let why = if why.is_empty() { e.to_string() } else { why };
                Err(Error::bad_file(
                    &self.path,
                    format!("ffmpeg stopped taking frames: {why}"),
                ))
            }
        }
    }

    /// Waits for ffmpeg and renames the file into place.
    pub fn finish(mut self) -> Result<()> {
        let (ok, why) = self.ended()?;
        if !ok {
            // Drop removes the partial file.
            return Err(Error::bad_file(&self.path, format!("ffmpeg failed: {why}")));
        }
        self.finished = true;
        std::fs::rename(&self.tmp, &self.path).map_err(|e| Error::io(&self.path, e))
    }

    /// Closes ffmpeg's input and waits for it: whether it succeeded, and
    /// what it said on stderr (each line once, in order).
    fn ended(&mut self) -> Result<(bool, String)> {
        use std::io::Read;
        drop(self.child.stdin.take());
        let mut err = String::new();
        if let Some(mut e) = self.child.stderr.take() {
            let _ = e.read_to_string(&mut err);
        }
        let status = self.child.wait().map_err(|e| Error::io(&self.path, e))?;
        let mut lines: Vec<&str> = Vec::new();
        for l in err.lines().map(str::trim).filter(|l| !l.is_empty()) {
            if !lines.contains(&l) {
                lines.push(l);
            }
        }
        Ok((status.success(), lines.join("; ")))
    }
}
