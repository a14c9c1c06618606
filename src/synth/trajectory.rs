//! Angle trajectories of the synthetic rig: the actuation protocol of RIG.md
//! and a second-order response of the top plate towards its targets.

use serde::{Deserialize, Serialize};

/// How a design behaves (RIG.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Stability {
    Monostable,
    Bistable,
    Latched,
}

impl Stability {
    pub fn as_str(&self) -> &'static str {
        match self {
            Stability::Monostable => "monostable",
            Stability::Bistable => "bistable",
            Stability::Latched => "latched",
        }
    }

    pub fn parse(s: &str) -> Option<Stability> {
        match s {
            "monostable" => Some(Stability::Monostable),
            "bistable" => Some(Stability::Bistable),
            "latched" => Some(Stability::Latched),
            _ => None,
        }
    }
}

/// The actuation protocol: alternating square waves (RIG.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Protocol {
    pub on_s: f64,
    pub off_s: f64,
    pub volts: f64,
    /// Idle time before the first activation.
    pub leadin_s: f64,
}

impl Default for Protocol {
    fn default() -> Self {
        Protocol {
            on_s: 2.0,
            off_s: 4.0,
            volts: 3000.0,
            leadin_s: 2.0,
        }
    }
}

impl Protocol {
    /// Voltages (left, right) at time `t`. The left RDEA goes first.
    pub fn voltage(&self, t: f64) -> (f64, f64) {
        let tau = t - self.leadin_s;
        if tau < 0.0 {
            return (0.0, 0.0);
        }
        let half = self.on_s + self.off_s;
        let k = (tau / half).floor() as i64;
        let within = tau - k as f64 * half;
        if within >= self.on_s {
            return (0.0, 0.0);
        }
        if k % 2 == 0 {
            (self.volts, 0.0)
        } else {
            (0.0, self.volts)
        }
    }
}

/// What one run does: its class and angles (degrees, RIG.md's sign).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Response {
    pub class: Stability,
    /// Peak angle magnitude while an RDEA is on.
    pub peak_deg: f64,
    /// Angle magnitude held after the voltage goes off (0 for mono-stable).
    pub held_deg: f64,
    /// Natural frequency of the plate's response.
    pub natural_hz: f64,
    /// Damping ratio of the plate's response.
    pub damping: f64,
}

/// One sample of the true motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub t: f64,
    pub alpha_deg: f64,
    pub v_left: f64,
    pub v_right: f64,
}

/// The target angle of the response given which RDEA is on and the state
/// reached so far (`side`: -1 after a left activation, +1 after a right one,
/// 0 never actuated; `latched_side` once a latched design has snapped).
fn target(r: &Response, v: (f64, f64), side: i8, latched_side: i8) -> f64 {
    // Left RDEA on bends to negative alpha, right to positive (RIG.md).
    let on = if v.0 > 0.0 {
        -1
    } else if v.1 > 0.0 {
        1
    } else {
        0
    };
    match r.class {
        Stability::Monostable => on as f64 * r.peak_deg,
        Stability::Bistable => {
            if on != 0 {
                on as f64 * r.peak_deg
            } else {
                side as f64 * r.held_deg
            }
        }
        Stability::Latched => {
            if latched_side != 0 {
                let held = latched_side as f64 * r.held_deg;
                if on == latched_side {
                    on as f64 * r.peak_deg
                } else if on != 0 {
                    // The other RDEA pulls it partway back but cannot snap it.
                    0.6 * held
                } else {
                    held
                }
            } else {
                on as f64 * r.peak_deg
            }
        }
    }
}

/// Simulates the run at `fps` for `frames` frames; each sample is taken at
/// the middle of the frame's exposure, `t = i / fps`. Also returns a
/// function-like table of angles at sub-frame times for motion blur.
pub fn simulate(r: &Response, p: &Protocol, fps: f64, frames: usize) -> Trajectory {
    let dt = 1e-4;
    let end = frames as f64 / fps + 0.1;
    let steps = (end / dt).ceil() as usize + 1;
    let w = 2.0 * std::f64::consts::PI * r.natural_hz;
    // A bi-stable run starts at rest on the held state where the previous
    // (right) activation left it; the others start upright.
    let (mut side, mut alpha) = match r.class {
        Stability::Bistable => (1i8, r.held_deg),
        _ => (0i8, 0.0),
    };
    let mut latched_side = 0i8;
    let mut vel = 0.0;
    let mut alphas = Vec::with_capacity(steps);
    for k in 0..steps {
        let t = k as f64 * dt;
        alphas.push(alpha);
        let v = p.voltage(t);
        if v.0 > 0.0 {
            side = -1;
        } else if v.1 > 0.0 {
            side = 1;
        }
        if r.class == Stability::Latched
            && latched_side == 0
            && side != 0
            && alpha.abs() > 0.9 * r.peak_deg
        {
            latched_side = side;
        }
        let goal = target(r, v, side, latched_side);
        // Semi-implicit Euler on alpha'' = w^2 (goal - alpha) - 2 zeta w alpha'.
        vel += dt * (w * w * (goal - alpha) - 2.0 * r.damping * w * vel);
        alpha += dt * vel;
    }
    Trajectory {
        dt,
        alphas,
        protocol: *p,
    }
}

/// A finely sampled true trajectory.
pub struct Trajectory {
    dt: f64,
    alphas: Vec<f64>,
    protocol: Protocol,
}

impl Trajectory {
    /// The angle at time `t` (linear interpolation of the fine samples).
    pub fn alpha_at(&self, t: f64) -> f64 {
        let x = (t / self.dt).max(0.0);
        let i = (x as usize).min(self.alphas.len() - 2);
        let f = x - i as f64;
        self.alphas[i] * (1.0 - f) + self.alphas[i + 1] * f
    }

    /// The sample at time `t`.
    pub fn sample(&self, t: f64) -> Sample {
        let (v_left, v_right) = self.protocol.voltage(t);
        Sample {
            t,
            alpha_deg: self.alpha_at(t),
            v_left,
            v_right,
        }
    }
}

/// The top plate's pose for bending angle `alpha_deg` by a constant-curvature
/// beam of length `l_mm`: (x, y) in P (mm) and the rotation (degrees).
pub fn tip_pose(alpha_deg: f64, l_mm: f64) -> (f64, f64) {
    let a = alpha_deg.to_radians();
    if a.abs() < 1e-9 {
        return (-l_mm * a / 2.0, l_mm);
    }
    (-l_mm * (1.0 - a.cos()) / a, l_mm * a.sin() / a)
}

/// A point along the constant-curvature beam at arc length `s`.
pub fn beam_point(alpha_deg: f64, l_mm: f64, s: f64) -> (f64, f64) {
    let a = alpha_deg.to_radians() * s / l_mm;
    if a.abs() < 1e-9 {
        return (0.0, s);
    }
    let r = s / a;
    (-r * (1.0 - a.cos()), r * a.sin())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn protocol_alternates() {
        let p = Protocol::default();
        assert_eq!(p.voltage(1.0), (0.0, 0.0));
        assert_eq!(p.voltage(2.5), (3000.0, 0.0));
        assert_eq!(p.voltage(5.0), (0.0, 0.0));
        assert_eq!(p.voltage(8.5), (0.0, 3000.0));
        assert_eq!(p.voltage(14.5), (3000.0, 0.0));
    }

    #[test]
    fn tip_pose_small_angle_limit() {
        let (x, y) = tip_pose(0.0, 110.0);
        assert!(x.abs() < 1e-9 && (y - 110.0).abs() < 1e-12);
        let (x, y) = tip_pose(30.0, 110.0);
        assert!(x < -20.0 && y < 110.0);
        let (bx, by) = beam_point(30.0, 110.0, 110.0);
        assert!((bx - x).abs() < 1e-12 && (by - y).abs() < 1e-12);
    }

    #[test]
    fn bistable_run_holds_and_snaps_back() {
        let r = Response {
            class: Stability::Bistable,
            peak_deg: 25.0,
            held_deg: 22.0,
            natural_hz: 1.5,
            damping: 0.6,
        };
        let tr = simulate(&r, &Protocol::default(), 30.0, 30 * 26);
        assert!((tr.alpha_at(1.0) - 22.0).abs() < 1e-6);
        assert!((tr.alpha_at(3.9) + 25.0).abs() < 0.2);
        assert!((tr.alpha_at(7.9) + 22.0).abs() < 0.2);
        assert!((tr.alpha_at(9.9) - 25.0).abs() < 0.2);
        assert!((tr.alpha_at(13.9) - 22.0).abs() < 0.2);
    }
}
