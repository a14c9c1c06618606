//! Frames in, for calibration and tracking alike: a video decoded
//! sequentially to its luma plane by FFmpeg's libraries (`luma`, never
//! seeking), or a folder of still frames read as grey (`stills`), delivered in order
//! on a decoding thread so that decoding and the work on the frames
//! overlap. Frame buffers go back to the decoder when a frame is dropped,
//! so a run allocates a handful of them, not one per frame. With the
//! cargo feature `v4l`, `Camera` gives frames straight from a V4L2 camera.
//! An intra-only video (MJPEG) is decoded on every core (`dealt`).

#[cfg(feature = "v4l")]
mod camera;
mod dealt;
mod luma;
mod stills;

#[cfg(feature = "v4l")]
pub use camera::Camera;
pub use stills::{hidden_images, image_files, read_gray};

use crate::error::{Error, Result};
use opencv::core::{Mat, CV_8UC1};
use opencv::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, Receiver};
use std::thread::JoinHandle;

/// Frames in flight between the decoder and its consumer.
const IN_FLIGHT: usize = 8;

/// One decoded frame: grey, one byte per pixel.
pub struct Frame {
    pub index: usize,
    /// The file it came from, for a folder of frames.
    pub file: Option<PathBuf>,
    /// Timestamp from the container (s), or index / fps.
    pub t_s: f64,
    /// The pixels, or a view of `picture`'s luma plane (declared first, so
    /// dropped first).
    image: Mat,
    /// The decoded picture whose plane `image` views, if it does.
    picture: Option<luma::Picture>,
}

impl Frame {
    /// A frame from elsewhere (a pipe, a camera): its buffer is its own.
    pub fn new(index: usize, t_s: f64, image: Mat) -> Frame {
        Frame {
            index,
            file: None,
            t_s,
            image,
            picture: None,
        }
    }

    /// The decoded picture as a frame: a view of its luma plane when the
    /// plane's rows are contiguous (widths the decoder does not pad), else
    /// a copy.
    fn decoded(
        index: usize,
        t_s: f64,
        picture: luma::Picture,
        (w, h): (i32, i32),
    ) -> Result<Frame> {
        let (plane, stride) = picture.luma();
        let (wu, hu) = (w as usize, h as usize);
        let bits = picture.deep_bits();
        let row_bytes = if bits.is_some() { 2 * wu } else { wu };
        if plane.len() < (hu - 1) * stride + row_bytes {
            return Err(Error::Internal(format!(
                "a decoded {w}x{h} picture whose luma plane holds only {} bytes",
                plane.len()
            )));
        }
        if stride == wu && bits.is_none() {
            // SAFETY: the Mat views `w * h` bytes of the picture's plane
            // (checked above), which `picture` keeps alive and which
            // nothing writes once decoded; the frame drops the Mat first,
            // and no one moves it out (the field is private; `into_image`
            // copies).
            let image = unsafe {
                Mat::new_rows_cols_with_data_unsafe(
                    h,
                    w,
                    CV_8UC1,
                    plane.as_ptr() as *mut std::ffi::c_void,
                    stride,
                )
            }
            .map_err(Error::cv("a frame's view"))?;
            return Ok(Frame {
                index,
                file: None,
                t_s,
                image,
                picture: Some(picture),
            });
        }
        let mut image = Mat::new_rows_cols_with_default(h, w, CV_8UC1, 0.into())
            .map_err(Error::cv("a frame buffer"))?;
        let out = image
            .data_bytes_mut()
            .map_err(Error::cv("a frame buffer"))?;
        for (y, row) in out.chunks_exact_mut(wu).enumerate() {
            let from = &plane[y * stride..y * stride + row_bytes];
            match bits {
                None => row.copy_from_slice(from),
                // Deep samples to 8 bits, scaled once by the format's bits.
                Some(b) => {
                    let table = eight_bits(b);
                    for (o, s) in row.iter_mut().zip(from.chunks_exact(2)) {
                        *o = table[usize::from(u16::from_le_bytes([s[0], s[1]]))];
                    }
                }
            }
        }
        Ok(Frame::new(index, t_s, image))
    }

    /// The frame's grey image.
    pub fn image(&self) -> &Mat {
        &self.image
    }

    /// The image, owned: a copy when it views a decoded picture.
    pub fn into_image(mut self) -> Result<Mat> {
        match self.picture {
            Some(_) => self.image.try_clone().map_err(Error::cv("copying a frame")),
            None => Ok(std::mem::take(&mut self.image)),
        }
    }
}

/// The 8-bit value of every sample of `bits` bits (10 to 16), rounded (a
/// sample above the top is the top): the one scale of deep video and deep
/// image sequences, made once per depth and looked up per pixel.
fn eight_bits(bits: u32) -> &'static [u8] {
    static TABLES: [std::sync::OnceLock<Vec<u8>>; 17] = [const { std::sync::OnceLock::new() }; 17];
    let bits = bits.clamp(8, 16);
    TABLES[bits as usize].get_or_init(|| {
        let top = (1u32 << bits) - 1;
        (0..=u16::MAX as u32)
            .map(|v| ((v.min(top) * 255 + top / 2) / top) as u8)
            .collect()
    })
}

/// What is known of a source before decoding.
#[derive(Debug, Clone)]
pub struct SourceInfo {
    pub fps: f64,
    /// Frame count the container claims (0 when unknown).
    pub frames: usize,
    pub width: u32,
    pub height: u32,
    /// Decoders working on it: one per core for an intra-only video
    /// (MJPEG), else 1 (FFmpeg's decoder with its own frame threads, or
    /// stills, which are decoded a few a core at once on their own pool).
    pub decoders: usize,
}

/// How decoding ended.
pub enum End {
    /// All frames decoded.
    Complete,
    /// Decoding stopped early: the reason, after the frames delivered.
    Truncated(String),
}

enum Kind {
    Video(Box<luma::Luma>),
    /// The frames, their depth, and their times when the folder gives them.
    Stills(Vec<PathBuf>, stills::Depth, Option<Vec<f64>>),
}

/// An opened source.
pub struct Source {
    kind: Kind,
    pub info: SourceInfo,
}

impl Source {
    /// Opens a video file or a folder of PNG/JPEG frames (at `fps`).
    pub fn open(path: &Path, stills_fps: f64) -> Result<Source> {
        if path.is_dir() {
            let files = image_files(path)?;
            let (depth, (width, height)) = stills::probe(&files[0])?;
            let times = stills::timestamps(path, files.len())?;
            // With the camera's times, the frame rate is theirs.
            let fps = match &times {
                Some(t) if t.len() > 1 => (t.len() - 1) as f64 / (t[t.len() - 1] - t[0]),
                _ => stills_fps,
            };
            return Ok(Source {
                info: SourceInfo {
                    fps,
                    frames: files.len(),
                    width,
                    height,
                    decoders: 1,
                },
                kind: Kind::Stills(files, depth, times),
            });
        }
        match crate::io::not_a_file(path) {
            None => {}
            Some(crate::io::NotAFile::Missing) => {
                return Err(Error::video(path, "no such video file or folder of frames"))
            }
            Some(why) => return Err(Error::video(path, why.why())),
        }
        let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
        if meta.len() == 0 {
            return Err(Error::video(path, "the video file is empty"));
        }
        let video = luma::Luma::open(path)?;
        let info = SourceInfo {
            fps: video.fps,
            frames: video.claimed,
            width: video.width,
            height: video.height,
            decoders: video.decoders,
        };
        Ok(Source {
            kind: Kind::Video(Box::new(video)),
            info,
        })
    }

    /// The frame at index `frame`, or the first at or after `t_s` seconds,
    /// decoded in order from the start (never seeking, so the index is
    /// the one analyse gives it). An error names the file and how many
    /// frames it has when there is no such frame.
    pub fn frame_at(self, path: &Path, frame: Option<usize>, t_s: Option<f64>) -> Result<Frame> {
        let (rx, handle) = self.start();
        let mut seen = 0;
        let mut last_t = f64::NAN;
        for f in rx.iter() {
            seen = f.index + 1;
            last_t = f.t_s;
            let hit = match (frame, t_s) {
                (Some(n), _) => f.index == n,
                (None, Some(t)) => f.t_s >= t - 1e-9,
                (None, None) => true,
            };
            if hit {
                return Ok(f);
            }
        }
        drop(rx);
        handle
            .join()
            .map_err(|_| Error::video(path, "the decoding thread failed"))??;
        Err(Error::video(
            path,
            format!(
                "no such frame: it has {seen} frames (0 to {}), the last at {last_t:.3} s",
                seen.saturating_sub(1)
            ),
        ))
    }

    /// Whether this is a video (else a folder of frames).
    pub fn is_video(&self) -> bool {
        matches!(self.kind, Kind::Video(_))
    }

    /// Starts decoding on its own thread; frames arrive in order on the
    /// receiver, and the thread's result says how decoding ended.
    pub fn start(self) -> (Receiver<Frame>, JoinHandle<Result<End>>) {
        let (tx, rx) = sync_channel::<Frame>(IN_FLIGHT);
        let handle = std::thread::spawn(move || -> Result<End> {
            let fps = self.info.fps;
            match self.kind {
                Kind::Stills(files, depth, times) => {
                    // A few frames a core decoded at once, sent in order:
                    // a sequence is read on every core, in bounded memory.
                    use rayon::prelude::*;
                    let batch = 2 * rayon::current_num_threads().max(1);
                    for (k, chunk) in files.chunks(batch).enumerate() {
                        let images: Vec<Result<Mat>> = chunk
                            .par_iter()
                            .map(|f| stills::read_gray_at(f, depth))
                            .collect();
                        for (j, (f, image)) in chunk.iter().zip(images).enumerate() {
                            let index = k * batch + j;
                            let t_s = times.as_ref().map_or(index as f64 / fps, |t| t[index]);
                            let frame = Frame {
                                file: Some(f.clone()),
                                ..Frame::new(index, t_s, image?)
                            };
                            if tx.send(frame).is_err() {
                                return Ok(End::Complete);
                            }
                        }
                    }
                    Ok(End::Complete)
                }
                Kind::Video(mut video) => {
                    let size = (video.width as i32, video.height as i32);
                    let mut index = 0;
                    let mut last_t = f64::NEG_INFINITY;
                    loop {
                        let picture = match video.next() {
                            Ok(Some(p)) => p,
                            Ok(None) => break,
                            Err(e) => {
                                return Ok(End::Truncated(format!(
                                    "decoding stopped after frame {index}: {e}"
                                )))
                            }
                        };
                        let t_s = match picture.t_s {
                            Some(t) if t.is_finite() && t >= 0.0 && t > last_t => t,
                            _ => index as f64 / fps,
                        };
                        last_t = t_s;
                        let frame = Frame::decoded(index, t_s, picture, size)?;
                        if tx.send(frame).is_err() {
                            break;
                        }
                        index += 1;
                    }
                    if video.claimed > index + 1 && index > 0 {
                        return Ok(End::Truncated(format!(
                            "the video ends after {index} of the {} frames its header claims",
                            video.claimed
                        )));
                    }
                    Ok(End::Complete)
                }
            }
        });
        (rx, handle)
    }
}

/// Decode-only throughput: the project's own decoding loop (each
/// picture decoded and let go) doing nothing else. Returns (frames,
/// seconds).
pub fn decode_only(path: &Path) -> Result<(usize, f64)> {
    let start = std::time::Instant::now();
    let mut video = luma::Luma::open(path)?;
    let mut n = 0;
    while let Ok(Some(_)) = video.next() {
        n += 1;
    }
    Ok((n, start.elapsed().as_secs_f64()))
}
