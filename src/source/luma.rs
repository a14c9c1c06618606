//! A video decoded by FFmpeg's own libraries (Debian's libavcodec and
//! libavformat, through `ffmpeg-next`) straight to its luma plane: no
//! colour conversion, the decoder's frame threads on, and each decoded
//! picture handed out as it is (its buffer goes back to the decoder's pool
//! when it is dropped), so nothing is copied. The tracker needs only the
//! brightness of black markers on white plates, which the luma plane is.
//! An intra-only codec without frame threads (MJPEG) is decoded by one
//! decoder per core instead (`dealt`).

use crate::error::{Error, Result};
use ffmpeg_next as ff;
use std::path::Path;

/// An open video and its decoder.
pub(super) struct Luma {
    input: ff::format::context::Input,
    decoder: ff::decoder::Video,
    stream: usize,
    time_base: f64,
    first_pts: Option<i64>,
    frame: ff::frame::Video,
    packet: ff::Packet,
    flushed: bool,
    /// The decoders an intra-only stream is dealt to, when it is.
    dealt: Option<super::dealt::Dealt>,
    /// How many decoders work on the stream (1: FFmpeg's own, with its
    /// frame threads).
    pub(super) decoders: usize,
    pub(super) width: u32,
    pub(super) height: u32,
    pub(super) fps: f64,
    /// The frame count the container claims (0 when unknown).
    pub(super) claimed: usize,
}

// SAFETY: the input and decoder are used by one thread at a time (the
// decoding thread owns the `Luma`); FFmpeg's contexts may move between
// threads.
unsafe impl Send for Luma {}

/// A decoded picture: its luma plane, `stride` bytes a row, and its time
/// from the first frame (s) when the container gives one.
pub(super) struct Picture {
    frame: ff::frame::Video,
    pub(super) t_s: Option<f64>,
}

// SAFETY: a decoded picture is a reference-counted buffer that the decoder
// no longer writes; it may be read and freed from any thread.
unsafe impl Send for Picture {}

impl Picture {
    /// The luma plane (rows `stride` bytes apart, the last one `width`
    /// samples long) and the stride.
    pub(super) fn luma(&self) -> (&[u8], usize) {
        (self.frame.data(0), self.frame.stride(0))
    }

    /// The bits of a sample when the luma is deeper than 8 (two bytes a
    /// sample, little-endian); None for one byte a sample.
    pub(super) fn deep_bits(&self) -> Option<u32> {
        deep_luma(self.frame.format())
    }
}

/// Pixel formats whose first plane is the luma at two bytes a sample,
/// little-endian, and the bits its values span: 10 or 12 in the low bits,
/// 16 for a full 16-bit sample (P010 and P016 keep their bits high).
fn deep_luma(f: ff::format::Pixel) -> Option<u32> {
    use ff::format::Pixel::*;
    match f {
        YUV420P10LE | YUV422P10LE | YUV444P10LE | GRAY10LE => Some(10),
        YUV420P12LE | YUV422P12LE | YUV444P12LE | GRAY12LE => Some(12),
        YUV420P16LE | YUV422P16LE | YUV444P16LE | GRAY16LE | P010LE | P016LE => Some(16),
        // (`None` alone would be the pixel format of that name.)
        _ => Option::None,
    }
}

/// Pixel formats whose first plane is the luma, at one byte a sample or
/// (`deep_luma`) two.
fn luma_first(f: ff::format::Pixel) -> bool {
    use ff::format::Pixel::*;
    deep_luma(f).is_some()
        || matches!(
            f,
            YUV420P
                | YUVJ420P
                | YUV422P
                | YUVJ422P
                | YUV444P
                | YUVJ444P
                | YUV440P
                | YUVJ440P
                | YUV411P
                | GRAY8
                | NV12
                | NV21
                | NV16
        )
}

/// Why a video of `codec` in pixel `format` cannot be read, and how to
/// make one that can.
fn unreadable(codec: &str, format: ff::format::Pixel) -> String {
    // FFmpeg's own name for it (`bgr0`, `yuv420p10le`).
    let name = format
        .descriptor()
        .map(|d| d.name().to_string())
        .unwrap_or_else(|| format!("{format:?}").to_lowercase());
    format!(
        "its video is {codec} in pixel format {name}, which has no luma plane tracker reads (RGB, big-endian or \
         packed samples): tracker reads YUV or grey video of 8, 10, 12 or 16 bits (yuv420p, yuv422p, yuv444p, nv12, \
         gray, their 10-, 12- and 16-bit little-endian forms, p010); convert it, \
         e.g. `ffmpeg -i IN -pix_fmt yuv420p10le -c:v libx265 -crf 12 OUT.mp4`"
    )
}

impl Luma {
    /// Opens `path`, or says why it is not a video FFmpeg can decode.
    pub(super) fn open(path: &Path) -> Result<Luma> {
        ff::init().map_err(|e| Error::video(path, format!("FFmpeg does not start: {e}")))?;
        let not_video = |e: ff::Error| {
            Error::video(
                path,
                format!("not a video that FFmpeg can decode (MP4/H.264, AVI/MJPEG): {e}"),
            )
        };
        let input = ff::format::input(&path).map_err(not_video)?;
        let stream = input
            .streams()
            .best(ff::media::Type::Video)
            .ok_or_else(|| Error::video(path, "the file has no video stream"))?;
        let index = stream.index();
        let tb = stream.time_base();
        let rate = stream.avg_frame_rate();
        let fps = if rate.denominator() != 0 && rate.numerator() > 0 {
            rate.numerator() as f64 / rate.denominator() as f64
        } else {
            30.0
        };
        let claimed = stream.frames().max(0) as usize;
        let threads = std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(2);
        let open = |kind: ff::threading::Type| {
            let mut ctx = ff::codec::context::Context::from_parameters(stream.parameters())
                .map_err(not_video)?;
            ctx.set_threading(ff::threading::Config {
                kind,
                count: threads,
                safe: false,
            });
            ctx.decoder().video().map_err(not_video)
        };
        let decoder = open(ff::threading::Type::Frame)?;
        // A format known before the first frame (most containers state it)
        // that has no 8-bit luma plane is refused now, named.
        let format = decoder.format();
        if format != ff::format::Pixel::None && !luma_first(format) {
            let codec = decoder.codec().map_or_else(
                || format!("{:?}", stream.parameters().id()),
                |c| c.name().to_string(),
            );
            return Err(Error::video(path, unreadable(&codec, format)));
        }
        let (width, height) = (decoder.width(), decoder.height());
        if width == 0 || height == 0 {
            return Err(Error::video(path, "the video has no frame size"));
        }
        let dealt =
            if threads > 1 && super::dealt::worth_dealing(stream.parameters().id(), &decoder) {
                let each = (0..threads)
                    .map(|_| open(ff::threading::Type::None))
                    .collect::<Result<Vec<_>>>()?;
                Some(super::dealt::Dealt::new(each))
            } else {
                None
            };
        let decoders = dealt.as_ref().map_or(1, |_| threads);
        Ok(Luma {
            input,
            decoder,
            stream: index,
            time_base: tb.numerator() as f64 / tb.denominator().max(1) as f64,
            first_pts: None,
            frame: ff::frame::Video::empty(),
            packet: ff::Packet::empty(),
            flushed: false,
            dealt,
            decoders,
            width,
            height,
            fps,
            claimed,
        })
    }

    /// Decodes the next picture. `Ok(None)` at the end; `Err` with what
    /// went wrong when the stream cannot be decoded further.
    pub(super) fn next(&mut self) -> std::result::Result<Option<Picture>, String> {
        if self.dealt.is_some() {
            return self.next_dealt();
        }
        loop {
            match self.decoder.receive_frame(&mut self.frame) {
                Ok(()) => return self.take().map(Some),
                Err(ff::Error::Eof) => return Ok(None),
                Err(ff::Error::Other { errno }) if errno == ff::util::error::EAGAIN => {}
                Err(e) => return Err(format!("decoding: {e}")),
            }
            if self.flushed {
                return Ok(None);
            }
            match self.packet.read(&mut self.input) {
                Ok(()) => {
                    if self.packet.stream() == self.stream {
                        self.decoder
                            .send_packet(&self.packet)
                            .map_err(|e| format!("decoding: {e}"))?;
                    }
                }
                Err(ff::Error::Eof) => {
                    self.flushed = true;
                    let _ = self.decoder.send_eof();
                }
                Err(e) => return Err(format!("reading the file: {e}")),
            }
        }
    }

    /// The next picture of a stream dealt to several decoders.
    fn next_dealt(&mut self) -> std::result::Result<Option<Picture>, String> {
        let Some(d) = self.dealt.as_mut() else {
            return Ok(None);
        };
        loop {
            while d.wants_packet() {
                let mut packet = ff::Packet::empty();
                match packet.read(&mut self.input) {
                    Ok(()) if packet.stream() == self.stream => d.deal(packet)?,
                    Ok(()) => {}
                    Err(ff::Error::Eof) => d.end(),
                    Err(e) => return Err(format!("reading the file: {e}")),
                }
            }
            match d.take()? {
                Some(f) => {
                    self.frame = f;
                    return self.take().map(Some);
                }
                None if !d.wants_packet() => return Ok(None),
                None => {}
            }
        }
    }

    /// The decoded frame, checked, with its time; the next is decoded into
    /// a new one.
    fn take(&mut self) -> std::result::Result<Picture, String> {
        let f = &self.frame;
        if !luma_first(f.format()) {
            let codec = self
                .decoder
                .codec()
                .map(|c| c.name().to_string())
                .unwrap_or_default();
            return Err(unreadable(&codec, f.format()));
        }
        let (w, h) = (self.width as usize, self.height as usize);
        if (f.width() as usize, f.height() as usize) != (w, h) {
            return Err(format!(
                "the frame size changed to {}x{} from {w}x{h}",
                f.width(),
                f.height()
            ));
        }
        let t_s = f.timestamp().map(|pts| {
            let first = *self.first_pts.get_or_insert(pts);
            (pts - first) as f64 * self.time_base
        });
        Ok(Picture {
            frame: std::mem::replace(&mut self.frame, ff::frame::Video::empty()),
            t_s,
        })
    }
}
