//! One frame's line: CSV (its header once) or JSON, the same fields; and
//! the UDP socket lines also go to.

use crate::error::{Error, Result};
use crate::tracking::LivePose;
use serde::Serialize;
use std::net::{SocketAddr, UdpSocket};
use std::time::Duration;

/// A socket the lines also go to as datagrams, connected to `peer`; None
/// without one.
pub(super) fn udp_peer(peer: Option<SocketAddr>) -> Result<Option<UdpSocket>> {
    let Some(addr) = peer else {
        return Ok(None);
    };
    let s = UdpSocket::bind("0.0.0.0:0").map_err(|e| Error::io("a UDP socket", e))?;
    s.connect(addr)
        .map_err(|e| Error::io(format!("UDP peer {addr}"), e))?;
    Ok(Some(s))
}

/// The longest line a reader of samples takes, in bytes (a sample is a
/// few numbers; a line past this is no sample, such as a stream without
/// line ends).
pub const LINE_MAX: usize = 4096;

/// Reads one line of `from` into `line` (its end kept), taking at most
/// `LINE_MAX` bytes: false at the end of the input; a longer line, or one
/// that is not UTF-8, is refused naming its number `n`.
pub(super) fn read_bounded_line(
    input: &mut dyn std::io::BufRead,
    line: &mut String,
    n: usize,
    from: &str,
) -> Result<bool> {
    let mut bytes = Vec::new();
    loop {
        let buf = input.fill_buf().map_err(|e| Error::io(from, e))?;
        if buf.is_empty() {
            break;
        }
        let (take, end) = match buf.iter().position(|&b| b == b'\n') {
            Some(i) => (i + 1, true),
            None => (buf.len(), false),
        };
        let room = LINE_MAX + 1 - bytes.len();
        bytes.extend_from_slice(&buf[..take.min(room)]);
        input.consume(take);
        if bytes.len() > LINE_MAX {
            return Err(Error::invalid(
                format!("{from}, line {n}"),
                format!(
                    "longer than {LINE_MAX} bytes: not a sample line (a stream without line ends?)"
                ),
            ));
        }
        if end {
            break;
        }
    }
    if bytes.is_empty() {
        return Ok(false);
    }
    *line = String::from_utf8(bytes).map_err(|_| {
        Error::invalid(
            format!("{from}, line {n}"),
            "not UTF-8 text: not a sample line",
        )
    })?;
    Ok(true)
}

/// How the lines are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineFormat {
    Csv,
    /// JSON lines, a missing number as `null`.
    Json,
}

impl LineFormat {
    /// The header line, for CSV.
    pub fn header(self) -> Option<&'static str> {
        match self {
            LineFormat::Csv => Some("frame,t_s,alpha_deg,x_mm,y_mm,ok,latency_ms"),
            LineFormat::Json => None,
        }
    }
}

/// A frame's time, pose and latency, rounded as printed (0.1 µm, 0.1
/// millidegree, a microsecond); a pose not measured is `None`.
#[derive(Debug, Clone, Serialize)]
pub struct LiveLine {
    pub frame: usize,
    pub t_s: f64,
    pub alpha_deg: Option<f64>,
    pub x_mm: Option<f64>,
    pub y_mm: Option<f64>,
    pub ok: bool,
    pub latency_ms: f64,
}

fn round(x: f64, places: i32) -> f64 {
    let k = 10f64.powi(places);
    (x * k).round() / k
}

impl LiveLine {
    pub fn new(frame: usize, t_s: f64, pose: &LivePose, latency: Duration) -> LiveLine {
        let num = |x: f64| x.is_finite().then(|| round(x, 4));
        LiveLine {
            frame,
            t_s: round(t_s, 4),
            alpha_deg: num(pose.alpha_deg),
            x_mm: num(pose.x_mm),
            y_mm: num(pose.y_mm),
            ok: pose.ok,
            latency_ms: round(latency.as_secs_f64() * 1e3, 3),
        }
    }

    /// The line as text, without its newline.
    pub fn format(&self, format: LineFormat) -> String {
        match format {
            LineFormat::Json => serde_json::to_string(self).unwrap_or_default(),
            LineFormat::Csv => {
                let num = |x: Option<f64>| x.map(|v| format!("{v:.4}")).unwrap_or_default();
                format!(
                    "{},{:.4},{},{},{},{},{:.3}",
                    self.frame,
                    self.t_s,
                    num(self.alpha_deg),
                    num(self.x_mm),
                    num(self.y_mm),
                    self.ok,
                    self.latency_ms
                )
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_without_end_is_refused_and_ordinary_lines_read() {
        use std::io::Read;
        let mut zeros = std::io::BufReader::new(std::io::repeat(0).take(1 << 20));
        let mut line = String::new();
        let e = read_bounded_line(&mut zeros, &mut line, 1, "stdin").unwrap_err();
        assert!(e.to_string().contains("stdin, line 1"), "{e}");
        assert!(e.to_string().contains("longer than 4096 bytes"), "{e}");
        let mut text = std::io::BufReader::with_capacity(3, "1,2,3\n4,5,6".as_bytes());
        assert!(read_bounded_line(&mut text, &mut line, 1, "stdin").unwrap());
        assert_eq!(line, "1,2,3\n");
        assert!(read_bounded_line(&mut text, &mut line, 2, "stdin").unwrap());
        assert_eq!(line, "4,5,6");
        assert!(!read_bounded_line(&mut text, &mut line, 3, "stdin").unwrap());
        let mut bad = std::io::BufReader::new(&b"1,2,\xff\n"[..]);
        let e = read_bounded_line(&mut bad, &mut line, 7, "stdin").unwrap_err();
        assert!(e.to_string().contains("line 7: not UTF-8"), "{e}");
    }

    #[test]
    fn csv_and_json_carry_the_same_fields() {
        let pose = LivePose {
            alpha_deg: 12.345_67,
            x_mm: f64::NAN,
            y_mm: -0.5,
            ok: false,
        };
        let l = LiveLine::new(7, 0.233_333, &pose, Duration::from_micros(1500));
        assert_eq!(
            l.format(LineFormat::Csv),
            "7,0.2333,12.3457,,-0.5000,false,1.500"
        );
        let j: serde_json::Value = serde_json::from_str(&l.format(LineFormat::Json)).unwrap();
        assert_eq!(j["alpha_deg"], 12.3457);
        assert!(j["x_mm"].is_null());
        assert_eq!(j["frame"], 7);
        assert_eq!(j["latency_ms"], 1.5);
    }
}
