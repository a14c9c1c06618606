//! Sampled signals from a lab's loggers (a load cell, a capacitance
//! meter): read back at any time as the linear interpolant or as its exact
//! mean over a span (`Signal`), the offset between a logger's clock and
//! the video's found from the whole record (`offset`), and a logger's file
//! read and checked (`log`).

mod log;
mod offset;

pub use log::{Columns, LogFile};
pub use offset::{correlation_factor, least, Least};

/// One channel sampled at increasing times (s, the logger's clock).
#[derive(Debug, Clone)]
pub struct Signal {
    t: Vec<f64>,
    v: Vec<f64>,
    /// The running integral of the linear interpolant from the first
    /// sample.
    area: Vec<f64>,
}

impl Signal {
    /// A signal of these samples; the times must increase (the loggers'
    /// readers check it and name the file).
    pub fn new(t: Vec<f64>, v: Vec<f64>) -> Signal {
        let mut area = Vec::with_capacity(t.len());
        let mut sum = 0.0;
        for i in 0..t.len() {
            if i > 0 {
                sum += 0.5 * (v[i] + v[i - 1]) * (t[i] - t[i - 1]);
            }
            area.push(sum);
        }
        Signal { t, v, area }
    }

    pub fn times(&self) -> &[f64] {
        &self.t
    }

    pub fn values(&self) -> &[f64] {
        &self.v
    }

    /// The first and last sample's times.
    pub fn span(&self) -> (f64, f64) {
        (self.t[0], self.t[self.t.len() - 1])
    }

    /// The value at time `t`, linearly interpolated; None outside the
    /// samples.
    pub fn at(&self, t: f64) -> Option<f64> {
        let i = self.t.partition_point(|&x| x <= t);
        if i == 0 || i >= self.t.len() {
            return None;
        }
        let (t0, t1) = (self.t[i - 1], self.t[i]);
        let w = (t - t0) / (t1 - t0);
        Some(self.v[i - 1] * (1.0 - w) + self.v[i] * w)
    }

    /// The integral of the interpolant from the first sample to `t`
    /// (inside the samples).
    fn integral(&self, t: f64) -> f64 {
        let i = self
            .t
            .partition_point(|&x| x <= t)
            .clamp(1, self.t.len() - 1);
        let (t0, v0) = (self.t[i - 1], self.v[i - 1]);
        let v = self.at(t).unwrap_or(self.v[i]);
        self.area[i - 1] + 0.5 * (v0 + v) * (t - t0)
    }

    /// The mean of the interpolant over `t - half` to `t + half`: every
    /// sample in a frame's time counts once, and the mean moves smoothly
    /// with `t`. The value at `t` when `half` is 0. None unless the
    /// samples cover the span.
    pub fn mean(&self, t: f64, half: f64) -> Option<f64> {
        let (a, b) = (t - half, t + half);
        if half <= 0.0 {
            return self.at(t);
        }
        if a < self.t[0] || b >= self.t[self.t.len() - 1] {
            return None;
        }
        Some((self.integral(b) - self.integral(a)) / (b - a))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mean_over_a_span_integrates_the_interpolant() {
        // v = 2 t + 1 sampled every 0.01 s: its mean over any span is its
        // value at the middle.
        let t: Vec<f64> = (0..200).map(|k| k as f64 * 0.01).collect();
        let v: Vec<f64> = t.iter().map(|t| 2.0 * t + 1.0).collect();
        let s = Signal::new(t, v);
        for (c, h) in [(0.5, 0.016), (1.2345, 0.004), (0.333, 0.1)] {
            let m = s.mean(c, h).unwrap();
            assert!((m - (2.0 * c + 1.0)).abs() < 1e-9, "{c} {h}: {m}");
        }
        assert!(s.mean(0.005, 0.01).is_none() && s.mean(1.985, 0.01).is_none());
    }
}
