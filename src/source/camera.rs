//! Frames straight from a V4L2 camera (cargo feature `v4l`, through
//! kornia-io): the luma of YUYV, UYVY or GREY frames, with exposure and
//! gain locked when asked, since automatic exposure moves the markers'
//! contrast and with it the threshold.

use crate::error::{Error, Result};
use kornia_io::v4l::camera_control::{CameraControlTrait, ControlType};
use kornia_io::v4l::{PixelFormat, V4LCameraConfig, V4lVideoCapture};
use opencv::core::{Mat, CV_8UC1};
use opencv::prelude::*;
use std::path::{Path, PathBuf};

/// A V4L2 control by its id (linux/v4l2-controls.h).
#[derive(Debug)]
struct Control {
    name: &'static str,
    id: u32,
    value: ControlType,
}

impl CameraControlTrait for Control {
    fn name(&self) -> &str {
        self.name
    }
    fn control_id(&self) -> u32 {
        self.id
    }
    fn value(&self) -> ControlType {
        match self.value {
            ControlType::Integer(v) => ControlType::Integer(v),
            ControlType::Boolean(b) => ControlType::Boolean(b),
        }
    }
    fn description(&self) -> String {
        self.name.to_string()
    }
}

const EXPOSURE_AUTO: u32 = 0x009a_0901;
const EXPOSURE_MANUAL: i64 = 1;
const EXPOSURE_ABSOLUTE: u32 = 0x009a_0902;
const AUTOGAIN: u32 = 0x0098_0912;
const GAIN: u32 = 0x0098_0913;

/// Where the luma bytes of a frame are.
#[derive(Debug, Clone, Copy)]
enum Luma {
    /// Every byte (GREY).
    All,
    /// Every other byte from this offset (YUYV: 0, UYVY: 1).
    Every2(usize),
}

/// An open camera.
pub struct Camera {
    capture: V4lVideoCapture,
    device: PathBuf,
    width: usize,
    height: usize,
    luma: Luma,
}

impl Camera {
    /// Opens `device` at `size` and `fps` (YUYV asked for; GREY and UYVY
    /// taken if the camera insists), and locks the exposure (in
    /// microseconds) and the gain when given.
    pub fn open(
        device: &Path,
        size: (u32, u32),
        fps: f64,
        exposure_us: Option<u32>,
        gain: Option<i32>,
    ) -> Result<Camera> {
        let bad = |what: String| Error::video(device, what);
        let config = V4LCameraConfig {
            device_path: device.to_string_lossy().into_owned(),
            size: kornia_image::ImageSize {
                width: size.0 as usize,
                height: size.1 as usize,
            },
            fps: fps.round().max(1.0) as u32,
            format: PixelFormat::YUYV,
            buffer_size: 4,
        };
        let mut capture = V4lVideoCapture::new(config)
            .map_err(|e| bad(format!("cannot open the camera: {e}")))?;
        let luma = match capture.pixel_format() {
            PixelFormat::YUYV => Luma::Every2(0),
            PixelFormat::UYVY => Luma::Every2(1),
            PixelFormat::Custom(c) if &c == b"GREY" => Luma::All,
            other => {
                return Err(bad(format!(
                    "the camera gives {other} frames; tracker live reads YUYV, UYVY or GREY (MJPEG cameras: pipe through ffmpeg)"
                )))
            }
        };
        let mut set = |name: &'static str, id: u32, value: ControlType| {
            capture
                .set_control(Control { name, id, value })
                .map_err(|e| bad(format!("cannot set {name}: {e}")))
        };
        if let Some(us) = exposure_us {
            set(
                "manual exposure",
                EXPOSURE_AUTO,
                ControlType::Integer(EXPOSURE_MANUAL),
            )?;
            // V4L2's absolute exposure counts 100 microsecond units.
            set(
                "exposure",
                EXPOSURE_ABSOLUTE,
                ControlType::Integer(i64::from(us.div_ceil(100).max(1))),
            )?;
        }
        if let Some(g) = gain {
            set("automatic gain off", AUTOGAIN, ControlType::Boolean(false))?;
            set("gain", GAIN, ControlType::Integer(i64::from(g)))?;
        }
        let s = capture.size();
        Ok(Camera {
            capture,
            device: device.to_path_buf(),
            width: s.width,
            height: s.height,
            luma,
        })
    }

    /// The frame size the camera settled on.
    pub fn size(&self) -> (u32, u32) {
        (self.width as u32, self.height as u32)
    }

    /// The next frame's luma as a grey Mat; None when the camera stops.
    pub fn grab(&mut self) -> Result<Option<Mat>> {
        let frame = self
            .capture
            .grab_frame()
            .map_err(|e| Error::video(&self.device, format!("capture failed: {e}")))?;
        let Some(frame) = frame else {
            return Ok(None);
        };
        let (w, h) = (self.width, self.height);
        let bytes = frame.buffer.as_slice();
        let mut m = Mat::new_rows_cols_with_default(h as i32, w as i32, CV_8UC1, 0.into())
            .map_err(Error::cv("allocating a camera frame"))?;
        let out = m
            .data_bytes_mut()
            .map_err(Error::cv("allocating a camera frame"))?;
        match self.luma {
            Luma::All if bytes.len() >= w * h => out.copy_from_slice(&bytes[..w * h]),
            Luma::Every2(off) if bytes.len() >= 2 * w * h => {
                for (o, i) in out.iter_mut().zip((off..2 * w * h).step_by(2)) {
                    *o = bytes[i];
                }
            }
            _ => {
                return Err(Error::video(
                    &self.device,
                    format!("a frame of {} bytes is short for {w}x{h}", bytes.len()),
                ))
            }
        }
        Ok(Some(m))
    }
}
