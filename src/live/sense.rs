//! `tracker live --capacitance`: the angle from the rolls' capacitances
//! alone, sample by sample, so that a controller can run without the
//! camera. Samples (`t_s,c_left_pF,c_right_pF` lines) come on stdin or as
//! UDP datagrams; each gives one line (CSV or JSON) on the caller's writer
//! and to a UDP peer.

use super::LineFormat;
use crate::error::{Error, Result};
use crate::selfsense::{Drift, Estimate, Map, Stream};
use serde::Serialize;
use std::io::{BufRead, Write};
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Where the capacitance samples come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleSource {
    /// Lines on stdin.
    Stdin,
    /// Datagrams received on this address, each one or more lines.
    Udp(SocketAddr),
}

impl std::str::FromStr for SampleSource {
    type Err = Error;

    /// `-` for stdin, `udp:HOST:PORT` to listen on.
    fn from_str(s: &str) -> Result<SampleSource> {
        if s == "-" {
            return Ok(SampleSource::Stdin);
        }
        let bad = || Error::invalid(format!("'{s}'"), "expected - (stdin) or udp:HOST:PORT");
        let addr = s.strip_prefix("udp:").ok_or_else(bad)?;
        use std::net::ToSocketAddrs;
        addr.to_socket_addrs()
            .ok()
            .and_then(|mut a| a.next())
            .map(SampleSource::Udp)
            .ok_or_else(bad)
    }
}

/// One sample's line, rounded as printed.
#[derive(Debug, Clone, Serialize)]
struct SenseLine {
    t_s: f64,
    alpha_deg: f64,
    alpha_se_deg: f64,
    latency_ms: f64,
}

impl SenseLine {
    fn format(&self, format: LineFormat) -> String {
        match format {
            LineFormat::Json => serde_json::to_string(self).unwrap_or_default(),
            LineFormat::Csv => format!(
                "{:.4},{:.4},{:.4},{:.3}",
                self.t_s, self.alpha_deg, self.alpha_se_deg, self.latency_ms
            ),
        }
    }
}

/// How a capacitance stream went.
#[derive(Debug, Clone, PartialEq)]
pub struct SenseEnd {
    pub samples: usize,
    pub drift: Drift,
    /// The largest time from a sample's arrival to its line (ms).
    pub max_latency_ms: f64,
}

/// The sample a line holds; None for a blank line or a header.
fn sample(line: &str, n: usize, from: &str) -> Result<Option<(f64, [f64; 2])>> {
    let line = line.trim();
    if line.is_empty() {
        return Ok(None);
    }
    let v: Vec<std::result::Result<f64, _>> = line.split(',').map(|x| x.trim().parse()).collect();
    match v[..] {
        [Ok(t), Ok(l), Ok(r)] if t.is_finite() && l.is_finite() && r.is_finite() => {
            Ok(Some((t, [l, r])))
        }
        _ if n == 1 && line.chars().any(|c| c.is_ascii_alphabetic()) => Ok(None),
        _ => Err(Error::invalid(
            format!("{from}, line {n}"),
            format!("'{line}': expected t_s,c_left_pF,c_right_pF (three numbers)"),
        )),
    }
}

/// Turns samples into lines until the source ends or `stop` is set.
struct Sensor<'a> {
    stream: Stream<'a>,
    format: LineFormat,
    peer: Option<UdpSocket>,
    last_t: f64,
    end: SenseEnd,
}

impl Sensor<'_> {
    fn take(
        &mut self,
        line: &str,
        n: usize,
        from: &str,
        arrived: Instant,
        out: &mut dyn Write,
    ) -> Result<()> {
        let Some((t, c)) = sample(line, n, from)? else {
            return Ok(());
        };
        if t <= self.last_t {
            return Err(Error::invalid(
                format!("{from}, line {n}"),
                format!(
                    "time {t} s after {} s: the times must increase",
                    self.last_t
                ),
            ));
        }
        self.last_t = t;
        let e: Estimate = self.stream.push(t, c);
        let latency_ms = arrived.elapsed().as_secs_f64() * 1e3;
        let text = SenseLine {
            t_s: t,
            alpha_deg: e.alpha_deg,
            alpha_se_deg: e.se_deg,
            latency_ms,
        }
        .format(self.format);
        let io = |e| Error::io("the output", e);
        writeln!(out, "{text}").map_err(io)?;
        out.flush().map_err(io)?;
        if let Some(s) = &self.peer {
            let _ = s.send(text.as_bytes());
        }
        self.end.samples += 1;
        self.end.max_latency_ms = self.end.max_latency_ms.max(latency_ms);
        Ok(())
    }
}

/// Runs the capacitance sensor: `map` for the design's `rolls`, samples
/// from `source` (`input` is stdin's reader), a line each to `out` (and
/// `peer`).
pub fn sense(
    source: SampleSource,
    map: &Map,
    design: &crate::params::RunParams,
    (format, peer): (LineFormat, Option<SocketAddr>),
    input: &mut dyn BufRead,
    out: &mut dyn Write,
    stop: &AtomicBool,
) -> Result<SenseEnd> {
    let peer = super::line::udp_peer(peer)?;
    let mut sensor = Sensor {
        stream: Stream::new(map, map.rolls(design)),
        format,
        peer,
        last_t: f64::NEG_INFINITY,
        end: SenseEnd {
            samples: 0,
            drift: Drift {
                per_min: 0.0,
                se_per_min: f64::NAN,
            },
            max_latency_ms: 0.0,
        },
    };
    if format == LineFormat::Csv {
        writeln!(out, "t_s,alpha_deg,alpha_se_deg,latency_ms")
            .map_err(|e| Error::io("the output", e))?;
    }
    match source {
        SampleSource::Stdin => {
            let mut n = 0;
            let mut line = String::new();
            while !stop.load(Ordering::SeqCst) {
                line.clear();
                if !super::line::read_bounded_line(input, &mut line, n + 1, "stdin")? {
                    break;
                }
                n += 1;
                sensor.take(&line, n, "stdin", Instant::now(), out)?;
            }
        }
        SampleSource::Udp(addr) => {
            let socket = UdpSocket::bind(addr).map_err(|e| Error::io(format!("UDP {addr}"), e))?;
            let _ = socket.set_read_timeout(Some(Duration::from_millis(100)));
            let (mut buf, mut n) = (vec![0u8; 65536], 0);
            while !stop.load(Ordering::SeqCst) {
                let Ok(len) = socket.recv(&mut buf) else {
                    continue;
                };
                let arrived = Instant::now();
                let from = format!("UDP {addr}");
                for line in String::from_utf8_lossy(&buf[..len]).lines() {
                    n += 1;
                    sensor.take(line, n, &from, arrived, out)?;
                }
            }
        }
    }
    sensor.end.drift = sensor.stream.drift();
    Ok(sensor.end)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sample_line_is_three_numbers_a_first_line_of_names_is_skipped() {
        assert_eq!(
            sample(" 0.5, 5000.25 ,6001\n", 3, "stdin").unwrap(),
            Some((0.5, [5000.25, 6001.0]))
        );
        assert_eq!(
            sample("t_s,c_left_pF,c_right_pF", 1, "stdin").unwrap(),
            None
        );
        assert_eq!(sample("  \n", 4, "stdin").unwrap(), None);
        for bad in ["1,2", "1,2,x", "1,nan,3", "t_s,c_left_pF,c_right_pF"] {
            let e = sample(bad, 2, "stdin").unwrap_err().to_string();
            assert!(e.contains("stdin, line 2") && e.contains(bad), "{bad}: {e}");
        }
    }
}
