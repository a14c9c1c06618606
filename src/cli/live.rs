//! `tracker live`: the tracker as a real-time angle sensor. Frames come
//! from stdin (raw grey or YUV 4:2:0 at `--size` and `--fps`, so any camera
//! works through ffmpeg) or a video file (as fast as it decodes, or at its
//! own frame rate with `--realtime`). A reader thread hands frames over one
//! slot: a frame that arrives while the previous one is still being
//! processed replaces nothing and is dropped and counted, so nothing queues.
//! One line per frame goes to stdout (and to `--udp`), and the end (EOF or
//! Ctrl-C) prints the latency, drops, cycles and class of what was seen.

use super::args::LiveArgs;
use super::{load_camera, log, Exit};
use anyhow::{bail, Context, Result};
use opencv::core::{Mat, CV_8UC1};
use opencv::prelude::*;
use std::io::{Read, Write};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, RecvTimeoutError, TrySendError};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tracker::source::Frame;

/// A frame handed from the reader to the tracker (a decoded frame's
/// buffer goes back to the decoder when it is dropped).
struct Arrival {
    at: Instant,
    frame: Frame,
}

/// Parses `WxH`.
fn size(s: &str) -> Result<(u32, u32)> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .with_context(|| format!("--size '{s}': expected WIDTHxHEIGHT, e.g. 1280x720"))?;
    let w: u32 = w
        .trim()
        .parse()
        .with_context(|| format!("--size '{s}': width"))?;
    let h: u32 = h
        .trim()
        .parse()
        .with_context(|| format!("--size '{s}': height"))?;
    if w < 16 || h < 16 {
        bail!("--size '{s}': at least 16x16");
    }
    Ok((w, h))
}

/// Starts the reader thread; returns the frame size and the receiver.
/// `idle` says when the tracker is done with a frame.
fn reader(
    a: &LiveArgs,
    dropped: Arc<AtomicUsize>,
    idle: Receiver<()>,
) -> Result<((u32, u32), Receiver<Arrival>)> {
    let (tx, rx) = sync_channel::<Arrival>(1);
    // Hands a frame over, or drops it when the tracker is busy (live
    // sources); a file read as fast as it decodes waits instead.
    let hand = move |f: Arrival, wait: bool| -> bool {
        if wait {
            return tx.send(f).is_ok();
        }
        match tx.try_send(f) {
            Ok(()) => true,
            Err(TrySendError::Full(_)) => {
                dropped.fetch_add(1, Ordering::Relaxed);
                true
            }
            Err(TrySendError::Disconnected(_)) => false,
        }
    };
    if a.source.as_os_str() == "-" {
        let Some(sz) = &a.size else {
            bail!("frames from stdin need --size WIDTHxHEIGHT (and --fps)");
        };
        let (w, h) = size(sz)?;
        let fps = a.fps;
        let luma = (w * h) as usize;
        let frame_bytes = match a.pix.as_str() {
            "gray" => luma,
            "yuv420p" => luma + 2 * ((w as usize).div_ceil(2) * (h as usize).div_ceil(2)),
            other => bail!("--pix '{other}': expected gray or yuv420p"),
        };
        std::thread::spawn(move || {
            let mut stdin = std::io::stdin().lock();
            // The chroma planes, read past.
            let mut chroma = vec![0u8; frame_bytes - luma];
            let mut index = 0;
            loop {
                // The luma is read straight into the frame's buffer, made
                // before the frame arrives.
                let Ok(mut m) =
                    Mat::new_rows_cols_with_default(h as i32, w as i32, CV_8UC1, 0.into())
                else {
                    break;
                };
                let Ok(d) = m.data_bytes_mut() else { break };
                if stdin.read_exact(d).is_err() || stdin.read_exact(&mut chroma).is_err() {
                    break;
                }
                let at = Instant::now();
                let f = Arrival {
                    at,
                    frame: Frame::new(index, index as f64 / fps, m),
                };
                if !hand(f, false) {
                    break;
                }
                index += 1;
            }
        });
        return Ok(((w, h), rx));
    }
    if a.source.starts_with("/dev") {
        return camera(a, hand, rx);
    }
    let src = tracker::source::Source::open(&a.source, a.fps)?;
    let dims = (src.info.width, src.info.height);
    let realtime = a.realtime;
    let speed = a.speed;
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
            if let (true, Some(d)) = (realtime, last_due) {
                let _ = idle.recv_timeout((d + period).saturating_duration_since(Instant::now()));
            }
            let Ok(f) = frames.recv() else { break };
            if realtime {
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
            if !hand(a, !realtime) {
                break;
            }
        }
    });
    Ok((dims, rx))
}

/// Starts the reader on a V4L2 camera: its frames' luma, timed by their
/// arrival from the first.
#[cfg(feature = "v4l")]
fn camera(
    a: &LiveArgs,
    hand: impl Fn(Arrival, bool) -> bool + Send + 'static,
    rx: Receiver<Arrival>,
) -> Result<((u32, u32), Receiver<Arrival>)> {
    let Some(sz) = &a.size else {
        bail!("a camera needs --size WIDTHxHEIGHT (and --fps)");
    };
    let mut cam =
        tracker::source::Camera::open(&a.source, size(sz)?, a.fps, a.exposure_us, a.gain)?;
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
            if !hand(f, false) {
                break;
            }
            index += 1;
        }
    });
    Ok((dims, rx))
}

/// Without the `v4l` feature a camera is refused, with the two ways to
/// get its frames.
#[cfg(not(feature = "v4l"))]
fn camera(
    a: &LiveArgs,
    _hand: impl Fn(Arrival, bool) -> bool,
    _rx: Receiver<Arrival>,
) -> Result<((u32, u32), Receiver<Arrival>)> {
    bail!(
        "{}: this tracker was built without V4L2 capture; build it with `cargo build --release --features v4l`, or pipe the camera in: ffmpeg -f v4l2 -i {} -f rawvideo -pix_fmt gray - | tracker live - --size WxH --fps F",
        a.source.display(),
        a.source.display()
    )
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((p * (sorted.len() - 1) as f64).round() as usize).min(sorted.len() - 1)]
}

/// What one live session saw.
pub(super) struct Session {
    t: Vec<f64>,
    alpha: Vec<f64>,
    /// Milliseconds from each frame's arrival to its line written, sorted.
    latency: Vec<f64>,
    dropped: usize,
    rows: Vec<(usize, f64, tracker::tracking::LivePose)>,
}

impl Session {
    /// Frames tracked, dropped, and the latency's p50, p99 and max.
    pub(super) fn line(&self) -> String {
        format!(
            "{} frames tracked, {} dropped; latency p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms",
            self.rows.len(),
            self.dropped,
            percentile(&self.latency, 0.5),
            percentile(&self.latency, 0.99),
            self.latency.last().copied().unwrap_or(f64::NAN)
        )
    }
}

pub(super) fn live_cmd(a: &LiveArgs, quiet: bool) -> Result<Exit> {
    let s = run(a, &mut std::io::stdout().lock())?;
    summary(a, &s, quiet)
}

/// Runs a live session, writing its lines to `out`.
pub(super) fn run(a: &LiveArgs, out: &mut dyn Write) -> Result<Session> {
    if !(a.speed.is_finite() && a.speed > 0.0) {
        bail!("--speed must be a positive factor, not {}", a.speed);
    }
    if !(a.fps.is_finite() && a.fps > 0.0) {
        bail!(
            "--fps must be a positive number of frames per second, not {}",
            a.fps
        );
    }
    let cam = load_camera(&a.calib)?;
    let rig = tracker::rig::Rig::load(&a.rig)?;
    let udp = match &a.udp {
        Some(addr) => {
            let s = std::net::UdpSocket::bind("0.0.0.0:0").context("opening a UDP socket")?;
            s.connect(addr)
                .with_context(|| format!("--udp {addr}: not a reachable host:port"))?;
            Some(s)
        }
        None => None,
    };
    let dropped = Arc::new(AtomicUsize::new(0));
    let (idle_tx, idle_rx) = sync_channel::<()>(1);
    let (dims, rx) = reader(a, dropped.clone(), idle_rx)?;
    let geo =
        tracker::tracking::LiveGeometry::new(&cam, &a.calib, &rig, &a.rig, dims, a.max_residual)?;
    let mut live = tracker::tracking::Live::new(&geo);
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        // A second handler (a second live in one process) is not needed.
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
    }
    let paced = a.realtime || a.source.as_os_str() == "-";
    if !a.json {
        writeln!(out, "t_s,frame,alpha_deg,x_mm,y_mm,ok,latency_ms")?;
    }
    let (mut t, mut alpha, mut latency) = (Vec::new(), Vec::new(), Vec::new());
    let mut rows: Vec<(usize, f64, tracker::tracking::LivePose)> = Vec::new();
    while !stop.load(Ordering::SeqCst) {
        let Arrival { at, frame: f } = match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(a) => a,
            Err(RecvTimeoutError::Timeout) => continue,
            Err(RecvTimeoutError::Disconnected) => break,
        };
        // A file read as fast as it decodes waits for the tracker: its
        // frames "arrive" when taken.
        let arrived = if paced { at } else { Instant::now() };
        let p = live.frame(f.image(), f.index)?;
        let num = |x: f64| {
            if x.is_finite() {
                format!("{x:.4}")
            } else {
                String::new()
            }
        };
        let json_num = |x: f64| {
            if x.is_finite() {
                format!("{x:.4}")
            } else {
                "null".into()
            }
        };
        let lat = arrived.elapsed().as_secs_f64() * 1e3;
        let line = if a.json {
            format!(
                "{{\"t_s\":{:.4},\"frame\":{},\"alpha_deg\":{},\"x_mm\":{},\"y_mm\":{},\"ok\":{},\"latency_ms\":{lat:.3}}}",
                f.t_s,
                f.index,
                json_num(p.alpha_deg),
                json_num(p.x_mm),
                json_num(p.y_mm),
                p.ok
            )
        } else {
            format!(
                "{:.4},{},{},{},{},{},{lat:.3}",
                f.t_s,
                f.index,
                num(p.alpha_deg),
                num(p.x_mm),
                num(p.y_mm),
                p.ok
            )
        };
        writeln!(out, "{line}")?;
        out.flush()?;
        if let Some(s) = &udp {
            let _ = s.send(line.as_bytes());
        }
        latency.push(arrived.elapsed().as_secs_f64() * 1e3);
        let _ = idle_tx.try_send(());
        t.push(f.t_s);
        alpha.push(p.alpha_deg);
        rows.push((f.index, f.t_s, p));
    }
    latency.sort_by(f64::total_cmp);
    Ok(Session {
        t,
        alpha,
        latency,
        dropped: dropped.load(Ordering::Relaxed),
        rows,
    })
}

/// The end: latency and drops, the cycles and class of what was seen, and
/// the angle series saved.
fn summary(a: &LiveArgs, s: &Session, quiet: bool) -> Result<Exit> {
    let (t, alpha, rows) = (&s.t, &s.alpha, &s.rows);
    eprintln!("live: {}", s.line());
    let c = tracker::cycles::analyse(
        &tracker::cycles::Series { t, alpha },
        &tracker::protocol::Protocol::default(),
        None,
        &tracker::cycles::Thresholds::default(),
        rows.iter().filter(|r| !r.2.ok).count() as f64 / rows.len().max(1) as f64,
    );
    eprintln!(
        "live: {} cycles, {} ({})",
        c.activations.len(),
        c.class.as_str(),
        c.reason
    );
    if let Some(dir) = &a.out {
        use polars::prelude::*;
        let mut df = df!(
            "frame" => rows.iter().map(|r| r.0 as u32).collect::<Vec<_>>(),
            "t_s" => rows.iter().map(|r| r.1).collect::<Vec<_>>(),
            "alpha_deg" => rows.iter().map(|r| r.2.alpha_deg).collect::<Vec<_>>(),
            "x_mm" => rows.iter().map(|r| r.2.x_mm).collect::<Vec<_>>(),
            "y_mm" => rows.iter().map(|r| r.2.y_mm).collect::<Vec<_>>(),
            "ok" => rows.iter().map(|r| r.2.ok).collect::<Vec<_>>(),
        )?;
        tracker::io::write_table(&mut df, dir, "angles")?;
        log(
            quiet,
            &format!("live: wrote {}/angles.{{parquet,csv}}", dir.display()),
        );
    }
    Ok(Exit::Done)
}
