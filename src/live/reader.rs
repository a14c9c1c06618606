//! The reader thread: frames from the source handed to the tracker over one
//! slot. From a paced source (stdin, a camera, a file in real time) a frame
//! that finds the slot full is dropped and counted; a file read as fast as
//! it decodes waits for the tracker instead.

use super::{FrameSize, FrameSource, PixelFormat};
use crate::error::Result;
use crate::source::{Frame, Source};
use opencv::core::{Mat, CV_8UC1};
use opencv::prelude::*;
use std::io::Read;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// A frame handed from the reader to the tracker (a decoded frame's
/// buffer goes back to the decoder when it is dropped).
pub(super) struct Arrival {
    pub(super) at: Instant,
    pub(super) frame: Frame,
}

/// A running reader: the frames' size, the slot, the drop count, and why
/// the source ended wrongly (stdin cut inside a frame), once it has.
pub(super) struct Started {
    pub(super) size: (u32, u32),
    pub(super) frames: Receiver<Arrival>,
    dropped: Arc<AtomicUsize>,
    broken: Arc<Mutex<Option<String>>>,
}

impl Started {
    /// Frames dropped so far.
    pub(super) fn dropped(&self) -> usize {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Why the source ended inside a frame, if it did.
    pub(super) fn broken(&self) -> Option<String> {
        self.broken.lock().ok().and_then(|b| b.clone())
    }
}

/// The sending side of the slot.
struct Hand {
    tx: SyncSender<Arrival>,
    dropped: Arc<AtomicUsize>,
}

impl Hand {
    /// Hands a frame over, or drops it when the tracker is busy (`wait`
    /// false); false once the tracker has gone.
    fn give(&self, f: Arrival, wait: bool) -> bool {
        if wait {
            return self.tx.send(f).is_ok();
        }
        match self.tx.try_send(f) {
            Ok(()) => true,
            Err(TrySendError::Full(_)) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
                true
            }
            Err(TrySendError::Disconnected(_)) => false,
        }
    }
}

/// Starts the reader thread on `source`. `idle` says when the tracker is
/// done with a frame (a file in real time is decoded in that idle time).
pub(super) fn start(source: &FrameSource, idle: Receiver<()>) -> Result<Started> {
    let (tx, frames) = sync_channel::<Arrival>(1);
    let dropped = Arc::new(AtomicUsize::new(0));
    let hand = Hand {
        tx,
        dropped: dropped.clone(),
    };
    let broken = Arc::new(Mutex::new(None));
    let size = match source {
        FrameSource::Stdin { size, fps, pix } => stdin(*size, *fps, *pix, hand, broken.clone()),
        FrameSource::File {
            path,
            fps,
            realtime,
        } => file(path, *fps, *realtime, idle, hand)?,
        FrameSource::Camera {
            device,
            size,
            fps,
            exposure_us,
            gain,
        } => camera(device, *size, *fps, (*exposure_us, *gain), hand)?,
    };
    Ok(Started {
        size,
        frames,
        dropped,
        broken,
    })
}

/// Reads into `buf` until it is full or the input ends: the bytes read.
fn fill(r: &mut impl Read, buf: &mut [u8]) -> usize {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(_) => break,
        }
    }
    n
}

/// Raw frames on stdin: the luma read straight into the frame's buffer,
/// made before the frame arrives; the chroma planes read past. Input that
/// ends inside a frame is not a frame: `broken` says so (a `--size` or
/// `--pix` that is not the frames').
fn stdin(
    size: FrameSize,
    fps: f64,
    pix: PixelFormat,
    hand: Hand,
    broken: Arc<Mutex<Option<String>>>,
) -> (u32, u32) {
    let (w, h) = (size.width, size.height);
    let chroma = match pix {
        PixelFormat::Gray => 0,
        PixelFormat::Yuv420p => 2 * ((w as usize).div_ceil(2) * (h as usize).div_ceil(2)),
    };
    std::thread::spawn(move || {
        let mut stdin = std::io::stdin().lock();
        let mut chroma = vec![0u8; chroma];
        let mut index = 0;
        loop {
            let Ok(mut m) = Mat::new_rows_cols_with_default(h as i32, w as i32, CV_8UC1, 0.into())
            else {
                break;
            };
            let Ok(d) = m.data_bytes_mut() else { break };
            let luma = d.len();
            let got = fill(&mut stdin, d) + fill(&mut stdin, &mut chroma);
            if got < luma + chroma.len() {
                if got > 0 {
                    let why = format!(
                        "stdin ended {got} bytes into frame {index}, whose {w}x{h} {} frames are {} bytes each: --size or --pix is not the frames'",
                        pix.as_str(),
                        luma + chroma.len()
                    );
                    if let Ok(mut b) = broken.lock() {
                        *b = Some(why);
                    }
                }
                break;
            }
            let f = Arrival {
                at: Instant::now(),
                frame: Frame::new(index, index as f64 / fps, m),
            };
            if !hand.give(f, false) {
                break;
            }
            index += 1;
        }
    });
    (w, h)
}

/// A video file, as fast as it decodes or paced from its first frame at
/// `realtime` times its own rate.
fn file(
    path: &std::path::Path,
    fps: f64,
    realtime: Option<f64>,
    idle: Receiver<()>,
    hand: Hand,
) -> Result<(u32, u32)> {
    let src = Source::open(path, fps)?;
    let dims = (src.info.width, src.info.height);
    let speed = realtime.unwrap_or(1.0);
    let period = Duration::from_secs_f64(1.0 / (src.info.fps * speed));
    let (frames, _decoder) = src.start();
    std::thread::spawn(move || {
        // Paced from the first frame's arrival: the decoder's start-up is
        // not a camera's.
        let (mut start, mut last_due): (Option<Instant>, Option<Instant>) = (None, None);
        loop {
            // In real time the next frame is taken from the decoder (which
            // then decodes another) once the tracker is done with the last
            // one, or when the next is due: the file's decoding stays out
            // of the tracker's time, as a camera's capture does.
            if let (Some(_), Some(d)) = (realtime, last_due) {
                let _ = idle.recv_timeout((d + period).saturating_duration_since(Instant::now()));
            }
            let Ok(f) = frames.recv() else { break };
            if realtime.is_some() {
                let t = Duration::from_secs_f64(f.t_s.max(0.0) / speed);
                let due = *start.get_or_insert_with(|| Instant::now() - t) + t;
                if let Some(wait) = due.checked_duration_since(Instant::now()) {
                    std::thread::sleep(wait);
                }
                last_due = Some(due);
                while idle.try_recv().is_ok() {}
            }
            let a = Arrival {
                at: Instant::now(),
                frame: f,
            };
            if !hand.give(a, realtime.is_none()) {
                break;
            }
        }
    });
    Ok(dims)
}

/// A V4L2 camera: its frames' luma, timed by their arrival from the first.
#[cfg(feature = "v4l")]
fn camera(
    device: &std::path::Path,
    size: FrameSize,
    fps: f64,
    (exposure_us, gain): (Option<u32>, Option<i32>),
    hand: Hand,
) -> Result<(u32, u32)> {
    let mut cam =
        crate::source::Camera::open(device, (size.width, size.height), fps, exposure_us, gain)?;
    let dims = cam.size();
    std::thread::spawn(move || {
        let start = Instant::now();
        let mut index = 0;
        while let Ok(Some(image)) = cam.grab() {
            let at = Instant::now();
            let f = Arrival {
                at,
                frame: Frame::new(index, at.duration_since(start).as_secs_f64(), image),
            };
            if !hand.give(f, false) {
                break;
            }
            index += 1;
        }
    });
    Ok(dims)
}

/// Without the `v4l` feature a camera is refused, with the two ways to
/// get its frames.
#[cfg(not(feature = "v4l"))]
fn camera(
    device: &std::path::Path,
    _size: FrameSize,
    _fps: f64,
    _controls: (Option<u32>, Option<i32>),
    _hand: Hand,
) -> Result<(u32, u32)> {
    Err(crate::error::Error::bad_file(
        device,
        format!(
            "this tracker was built without V4L2 capture; build it with `cargo build --release --features v4l`, or pipe the camera in: ffmpeg -f v4l2 -i {} -f rawvideo -pix_fmt gray - | tracker live - --size WxH --fps F",
            device.display()
        ),
    ))
}
