//! The actuation protocol of docs/rig.md and the words both sides of the pipeline
//! share about it: which roll is on when (`Side`, `Protocol`, `Schedule`,
//! `Phase`), how a design behaves (`Stability`), and the protocol file a
//! campaign keeps (`protocol.toml`). The synthetic rig drives its robot
//! with a `Schedule`; the cycles stage recovers one from a video.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Which roll (RDEA) is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    Left,
    Right,
}

impl Side {
    /// The sign of the angle this side pushes towards (docs/rig.md: the left roll
    /// bends to negative alpha).
    pub fn sign(&self) -> f64 {
        match self {
            Side::Left => -1.0,
            Side::Right => 1.0,
        }
    }

    pub fn as_str(&self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }

    pub fn other(&self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }

    pub fn parse(s: &str) -> Option<Side> {
        match s {
            "left" => Some(Side::Left),
            "right" => Some(Side::Right),
            _ => None,
        }
    }
}

/// How a design behaves (docs/rig.md), or, for a measured run, `Unclear` when
/// the data cannot support a class (the model never predicts it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Stability {
    Monostable,
    Bistable,
    Latched,
    Unclear,
}

impl Stability {
    /// Every class, in the order the figures' legends list them.
    pub const ALL: [Stability; 4] = [
        Stability::Monostable,
        Stability::Bistable,
        Stability::Latched,
        Stability::Unclear,
    ];

    pub fn as_str(&self) -> &'static str {
        match self {
            Stability::Monostable => "monostable",
            Stability::Bistable => "bistable",
            Stability::Latched => "latched",
            Stability::Unclear => "unclear",
        }
    }
}

impl std::str::FromStr for Stability {
    type Err = Error;

    /// A class by its name, `unclear` included.
    fn from_str(s: &str) -> Result<Stability> {
        match s {
            "monostable" => Ok(Stability::Monostable),
            "bistable" => Ok(Stability::Bistable),
            "latched" => Ok(Stability::Latched),
            "unclear" => Ok(Stability::Unclear),
            _ => Err(Error::invalid(
                format!("class '{s}'"),
                "expected monostable, bistable, latched or unclear",
            )),
        }
    }
}

/// The protocol's timing: each activation `on_s` long, both rolls off for
/// `off_s` between activations, the sides alternating. `first` is the side
/// of the first activation that starts inside the video, when known.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Protocol {
    pub on_s: f64,
    pub off_s: f64,
    pub first: Option<Side>,
    /// The amplifier's voltage (V), for the record.
    pub volts: f64,
}

impl Default for Protocol {
    /// the default protocol: 3000 V, 2 s on, 4 s off, first side unknown.
    fn default() -> Self {
        Protocol {
            on_s: 2.0,
            off_s: 4.0,
            first: None,
            volts: 3000.0,
        }
    }
}

/// The protocol file a campaign keeps (`calibration/protocol.toml`, or
/// `protocol.toml` beside the runs).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ProtocolFile {
    on_s: f64,
    off_s: f64,
    first: Option<String>,
    #[serde(alias = "voltage")]
    voltage_v: Option<f64>,
}

/// The range of an on- or off-phase (seconds): from a few frames to an
/// hour.
pub const PHASE_S: (f64, f64) = (0.05, 3600.0);

impl Protocol {
    /// Time from one activation's start to the next one's (either side).
    pub fn half_period(&self) -> f64 {
        self.on_s + self.off_s
    }

    /// Checks that the durations are finite and positive.
    pub fn validate(&self, what: &str) -> Result<()> {
        let (lo, hi) = PHASE_S;
        for (name, v) in [("on_s", self.on_s), ("off_s", self.off_s)] {
            if !(v.is_finite() && (lo..=hi).contains(&v)) {
                return Err(Error::invalid(
                    what,
                    format!("{name} must be {lo} to {hi} seconds, not {v}"),
                ));
            }
        }
        if !(self.volts.is_finite() && self.volts > 0.0 && self.volts <= 100_000.0) {
            return Err(Error::invalid(
                what,
                format!(
                    "the voltage must be above 0 and at most 100000 V, not {}",
                    self.volts
                ),
            ));
        }
        Ok(())
    }

    /// Reads a protocol file: `on_s`, `off_s`, optional `first` ("left" or
    /// "right") and `voltage_v`.
    pub fn load(path: &Path) -> Result<Protocol> {
        let text = crate::io::read_input_text(path).map_err(|e| e.into_kind(Error::campaign))?;
        let f: ProtocolFile = toml::from_str(&text)
            .map_err(|e| Error::campaign(path, format!("not a protocol file: {e}")))?;
        let first = match f.first.as_deref() {
            None => None,
            Some(s) => Some(Side::parse(s).ok_or_else(|| {
                Error::campaign(
                    path,
                    format!("first must be \"left\" or \"right\", not {s:?}"),
                )
            })?),
        };
        let p = Protocol {
            on_s: f.on_s,
            off_s: f.off_s,
            first,
            volts: f.voltage_v.unwrap_or(3000.0),
        };
        p.validate(&path.display().to_string())
            .map_err(|e| match e {
                Error::Invalid { why, .. } => Error::campaign(path, why),
                other => other,
            })?;
        Ok(p)
    }
}

/// One on-phase: a roll on from `t_on` to `t_off` (s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Phase {
    pub t_on: f64,
    pub t_off: f64,
    pub side: Side,
}

/// A protocol placed in time: the first activation starts at `leadin_s`
/// (negative when the protocol began before the video) on side `first`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Schedule {
    pub on_s: f64,
    pub off_s: f64,
    pub leadin_s: f64,
    pub first: Side,
    pub volts: f64,
}

impl Schedule {
    pub fn new(p: &Protocol, leadin_s: f64, first: Side) -> Schedule {
        Schedule {
            on_s: p.on_s,
            off_s: p.off_s,
            leadin_s,
            first,
            volts: p.volts,
        }
    }

    /// The side of activation `k` (0 is the first).
    fn side(&self, k: i64) -> Side {
        if k.rem_euclid(2) == 0 {
            self.first
        } else {
            self.first.other()
        }
    }

    /// Voltages (left, right) at time `t`; nothing before the first
    /// activation.
    pub fn voltage(&self, t: f64) -> (f64, f64) {
        let tau = t - self.leadin_s;
        if tau < 0.0 {
            return (0.0, 0.0);
        }
        let half = self.on_s + self.off_s;
        let k = (tau / half).floor() as i64;
        if tau - k as f64 * half >= self.on_s {
            return (0.0, 0.0);
        }
        match self.side(k) {
            Side::Left => (self.volts, 0.0),
            Side::Right => (0.0, self.volts),
        }
    }

    /// Every on-phase that overlaps [t0, t1], from the first activation on.
    pub fn phases(&self, t0: f64, t1: f64) -> Vec<Phase> {
        let half = self.on_s + self.off_s;
        let k0 = ((t0 - self.on_s - self.leadin_s) / half).floor().max(0.0) as i64;
        (k0..)
            .map(|k| {
                let t_on = self.leadin_s + k as f64 * half;
                Phase {
                    t_on,
                    t_off: t_on + self.on_s,
                    side: self.side(k),
                }
            })
            .skip_while(|p| p.t_off <= t0)
            .take_while(|p| p.t_on < t1)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedule_alternates_from_either_side() {
        let p = Protocol::default();
        let s = Schedule::new(&p, 2.0, Side::Left);
        assert_eq!(s.voltage(1.0), (0.0, 0.0));
        assert_eq!(s.voltage(2.5), (3000.0, 0.0));
        assert_eq!(s.voltage(5.0), (0.0, 0.0));
        assert_eq!(s.voltage(8.5), (0.0, 3000.0));
        assert_eq!(s.voltage(14.5), (3000.0, 0.0));
        let r = Schedule::new(&p, 0.3, Side::Right);
        assert_eq!(r.voltage(0.5), (0.0, 3000.0));
        assert_eq!(r.voltage(6.5), (3000.0, 0.0));
        let ph = r.phases(0.0, 13.0);
        assert_eq!(ph.len(), 3);
        assert_eq!(ph[0].side, Side::Right);
        assert!((ph[2].t_on - 12.3).abs() < 1e-12);
    }

    #[test]
    fn a_protocol_begun_before_the_video() {
        // Lead-in -1 s: the first activation is in progress at t = 0.
        let s = Schedule::new(&Protocol::default(), -1.0, Side::Left);
        let ph = s.phases(0.0, 12.0);
        assert_eq!(ph[0].side, Side::Left);
        assert!((ph[0].t_on + 1.0).abs() < 1e-12);
        assert_eq!(s.voltage(0.5), (3000.0, 0.0));
        assert_eq!(ph[1].side, Side::Right);
    }

    #[test]
    fn protocol_files_are_checked() {
        let dir = std::env::temp_dir().join(format!("tracker-proto-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("protocol.toml");
        std::fs::write(
            &f,
            "on_s = 3\noff_s = 5\nfirst = \"right\"\nvoltage_v = 2500\n",
        )
        .unwrap();
        let p = Protocol::load(&f).unwrap();
        assert_eq!(
            (p.on_s, p.off_s, p.first, p.volts),
            (3.0, 5.0, Some(Side::Right), 2500.0)
        );
        for bad in [
            "on_s = 0\noff_s = 5\n",
            "on_s = 2\noff_s = nan\n",
            "on_s = 2\noff_s = 4\nfirst = \"up\"\n",
            "on_s = 2\n",
            "on_s = 2\noff_s = 4\nperiod = 3\n",
        ] {
            std::fs::write(&f, bad).unwrap();
            let e = Protocol::load(&f).unwrap_err().to_string();
            assert!(e.contains("protocol.toml"), "{bad}: {e}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
