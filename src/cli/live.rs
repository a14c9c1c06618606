//! `tracker live`: its arguments made into a frame source, the capture run
//! by the library (`tracker::live`) with its lines on stdout, and its end
//! printed.

use super::args::LiveArgs;
use super::{load_camera, log, Exit};
use anyhow::{bail, Result};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use tracker::live::{FrameSource, LineFormat, LiveOptions};

impl LiveArgs {
    /// Where the frames come from: `-`, a camera under /dev, else a file.
    fn frame_source(&self) -> Result<FrameSource> {
        let on_file = self.exposure_us.is_some() || self.gain.is_some();
        if self.source.as_os_str() == "-" {
            let Some(size) = self.size else {
                bail!("frames from stdin need --size WIDTHxHEIGHT (and --fps)");
            };
            if on_file {
                bail!("--exposure-us and --gain set a V4L2 camera's controls, not stdin's");
            }
            return Ok(FrameSource::Stdin {
                size,
                fps: self.fps,
                pix: self.pix.into(),
            });
        }
        if self.source.starts_with("/dev") {
            let Some(size) = self.size else {
                bail!(
                    "{}: a camera needs --size WIDTHxHEIGHT (and --fps)",
                    self.source.display()
                );
            };
            return Ok(FrameSource::Camera {
                device: self.source.clone(),
                size,
                fps: self.fps,
                exposure_us: self.exposure_us,
                gain: self.gain,
            });
        }
        if on_file {
            bail!(
                "{}: --exposure-us and --gain set a V4L2 camera's controls, not a file's",
                self.source.display()
            );
        }
        Ok(FrameSource::File {
            path: self.source.clone(),
            fps: self.fps,
            realtime: self.realtime.then_some(self.speed),
        })
    }
}

pub(super) fn live_cmd(a: &LiveArgs, quiet: bool) -> Result<Exit> {
    let source = a.frame_source()?;
    if let Some(out) = &a.out {
        tracker::io::check_output_folder(out)?;
    }
    let cam = load_camera(&a.setup.calib)?;
    let rig = tracker::rig::Rig::load(&a.setup.rig)?;
    let opts = LiveOptions {
        format: if a.json {
            LineFormat::Json
        } else {
            LineFormat::Csv
        },
        udp: a.udp,
        max_residual_mm: a.flagging.max_residual,
    };
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        // A second handler (a second live in one process) is not needed.
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
    }
    let setup = a.setup.of(&cam, &rig);
    let s = tracker::live::run(&source, &setup, &opts, &mut std::io::stdout().lock(), &stop)?;
    eprintln!("live: {}", s.line());
    let end = s.end(a.out.as_deref())?;
    let c = &end.cycles;
    eprintln!(
        "live: {} cycles, {} ({})",
        c.activations.len(),
        c.class.as_str(),
        c.reason
    );
    if let Some(w) = &end.written {
        log(
            quiet,
            &format!("live: wrote {}.{{parquet,csv}}", w.display()),
        );
    }
    // As analyse: a series whose class is unclear exits 3 (frames of
    // another layout than --pix say so here: most of them flagged).
    if c.class == tracker::protocol::Stability::Unclear {
        return Ok(Exit::Unclear);
    }
    Ok(Exit::Done)
}
