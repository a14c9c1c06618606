//! Intra-only video decoded on several cores: FFmpeg decodes MJPEG (and the
//! raw and lossless formats high-speed cameras write) on one thread, yet
//! each of their frames stands alone. So the packets are dealt in turn to
//! one decoder per core, each on its own thread, and the pictures are taken
//! back in the same turn: they come out in the file's order.

use ffmpeg_next as ff;
use std::collections::VecDeque;
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::thread::JoinHandle;

/// What a decoder gives back for one packet: its pictures (one for an
/// intra-only codec; none for a packet it could not use), or why decoding
/// failed.
type Answer = std::result::Result<Vec<ff::frame::Video>, String>;

/// One decoder on its own thread.
struct Worker {
    packets: Option<SyncSender<ff::Packet>>,
    answers: Receiver<Answer>,
    thread: Option<JoinHandle<()>>,
}

/// Packets dealt to `workers` in turn; pictures taken back in that turn.
pub(super) struct Dealt {
    workers: Vec<Worker>,
    /// Packets dealt and answers taken so far.
    sent: usize,
    taken: usize,
    /// Pictures taken back and not yet handed out.
    ready: VecDeque<ff::frame::Video>,
    ended: bool,
}

/// Packets dealt ahead to each decoder, so that none waits for the next.
const AHEAD: usize = 2;

/// Whether a stream of `codec` is worth dealing out: its frames stand
/// alone (FFmpeg's intra-only property) and its decoder has no frame
/// threads of its own.
pub(super) fn worth_dealing(codec: ff::codec::Id, decoder: &ff::decoder::Video) -> bool {
    // SAFETY: avcodec_descriptor_get returns null or a pointer to a static
    // table entry.
    let intra = unsafe {
        let d = ff::ffi::avcodec_descriptor_get(codec.into());
        !d.is_null() && ((*d).props & ff::ffi::AV_CODEC_PROP_INTRA_ONLY) != 0
    };
    let threaded = decoder.codec().is_some_and(|c| {
        c.capabilities()
            .contains(ff::codec::Capabilities::FRAME_THREADS)
    });
    intra && !threaded
}

impl Dealt {
    /// `decoders` decoders, each its own thread.
    pub(super) fn new(decoders: Vec<ff::decoder::Video>) -> Dealt {
        let workers = decoders
            .into_iter()
            .map(|mut decoder| {
                let (ptx, prx) = sync_channel::<ff::Packet>(AHEAD);
                let (atx, arx) = sync_channel::<Answer>(AHEAD + 1);
                let thread = std::thread::spawn(move || {
                    for packet in prx {
                        let answer = decode(&mut decoder, &packet);
                        let failed = answer.is_err();
                        if atx.send(answer).is_err() || failed {
                            return;
                        }
                    }
                });
                Worker {
                    packets: Some(ptx),
                    answers: arx,
                    thread: Some(thread),
                }
            })
            .collect();
        Dealt {
            workers,
            sent: 0,
            taken: 0,
            ready: VecDeque::new(),
            ended: false,
        }
    }

    /// Whether another packet may be dealt now.
    pub(super) fn wants_packet(&self) -> bool {
        !self.ended && self.sent - self.taken < AHEAD * self.workers.len()
    }

    /// Deals `packet` to the decoder whose turn it is.
    pub(super) fn deal(&mut self, packet: ff::Packet) -> std::result::Result<(), String> {
        let n = self.workers.len();
        let w = &self.workers[self.sent % n];
        w.packets
            .as_ref()
            .and_then(|tx| tx.send(packet).ok())
            .ok_or("decoding: a decoding thread stopped")?;
        self.sent += 1;
        Ok(())
    }

    /// No more packets: each decoder ends when it has answered its last.
    pub(super) fn end(&mut self) {
        self.ended = true;
        for w in &mut self.workers {
            w.packets = None;
        }
    }

    /// The next picture in the file's order, if one is taken back or
    /// dealt: `Ok(None)` when every packet dealt has been answered.
    pub(super) fn take(&mut self) -> std::result::Result<Option<ff::frame::Video>, String> {
        loop {
            if let Some(f) = self.ready.pop_front() {
                return Ok(Some(f));
            }
            if self.taken == self.sent {
                return Ok(None);
            }
            let n = self.workers.len();
            let answer = self.workers[self.taken % n]
                .answers
                .recv()
                .map_err(|_| "decoding: a decoding thread stopped".to_string())?;
            self.taken += 1;
            self.ready.extend(answer?);
        }
    }
}

/// One packet through one decoder: every picture it gives back.
fn decode(decoder: &mut ff::decoder::Video, packet: &ff::Packet) -> Answer {
    decoder
        .send_packet(packet)
        .map_err(|e| format!("decoding: {e}"))?;
    let mut out = Vec::new();
    loop {
        let mut frame = ff::frame::Video::empty();
        match decoder.receive_frame(&mut frame) {
            Ok(()) => out.push(frame),
            Err(ff::Error::Other { errno }) if errno == ff::util::error::EAGAIN => return Ok(out),
            Err(ff::Error::Eof) => return Ok(out),
            Err(e) => return Err(format!("decoding: {e}")),
        }
    }
}

impl Drop for Dealt {
    /// Stops every decoder (its packets closed, its answers no longer
    /// taken) and waits for its thread.
    fn drop(&mut self) {
        self.end();
        for w in &mut self.workers {
            drop(std::mem::replace(&mut w.answers, sync_channel(0).1));
            if let Some(t) = w.thread.take() {
                let _ = t.join();
            }
        }
    }
}
