//! The calibration's tables (runs, classes, frames) and its text for the
//! terminal.

use super::{Calibration, Errors};
use polars::prelude::*;

impl Calibration {
    /// One row a run: its design and class, clock, drift and held-out errors.
    pub fn runs_table(&self) -> DataFrame {
        let r = &self.runs;
        let col = |f: &dyn Fn(&super::RunResult) -> f64| r.iter().map(f).collect::<Vec<f64>>();
        df!(
            "run" => r.iter().map(|r| r.name.as_str()).collect::<Vec<_>>(),
            "a_mm" => col(&|r| r.design.a_mm),
            "c_mm" => col(&|r| r.design.c_mm),
            "t_mm" => col(&|r| r.design.t_mm),
            "class" => r.iter().map(|r| r.class.as_str()).collect::<Vec<_>>(),
            "frames" => r.iter().map(|r| r.check.frames.len() as u32).collect::<Vec<_>>(),
            "offset_s" => col(&|r| r.clock.offset_s),
            "offset_se_s" => col(&|r| r.clock.se_s),
            "log_uncovered_s" => col(&|r| r.clock.uncovered_s),
            "drift_per_min" => col(&|r| r.drift.per_min),
            "drift_se_per_min" => col(&|r| r.drift.se_per_min),
            "physical_rms_deg" => col(&|r| r.check.physical.rms_deg),
            "physical_worst_deg" => col(&|r| r.check.physical.worst_deg),
            "polynomial_rms_deg" => col(&|r| r.check.polynomial.rms_deg),
            "polynomial_worst_deg" => col(&|r| r.check.polynomial.worst_deg),
            "noise_rms_deg" => col(&|r| r.check.noise_rms_deg),
        )
        .expect("columns of equal length")
    }

    /// One row a class: its runs held out, pooled.
    pub fn classes_table(&self) -> DataFrame {
        let c = &self.classes;
        let col = |f: &dyn Fn(&super::ClassResult) -> f64| c.iter().map(f).collect::<Vec<f64>>();
        df!(
            "class" => c.iter().map(|c| c.class.as_str()).collect::<Vec<_>>(),
            "runs" => c.iter().map(|c| c.runs as u32).collect::<Vec<_>>(),
            "frames" => c.iter().map(|c| c.frames as u32).collect::<Vec<_>>(),
            "physical_rms_deg" => col(&|c| c.physical.rms_deg),
            "physical_worst_deg" => col(&|c| c.physical.worst_deg),
            "polynomial_rms_deg" => col(&|c| c.polynomial.rms_deg),
            "polynomial_worst_deg" => col(&|c| c.polynomial.worst_deg),
            "noise_rms_deg" => col(&|c| c.noise_rms_deg),
        )
        .expect("columns of equal length")
    }

    /// Every tracked frame of every run beside its held-out predictions.
    pub fn frames_table(&self) -> DataFrame {
        let rows: Vec<(&str, &super::FrameCheck)> = self
            .runs
            .iter()
            .flat_map(|r| r.check.frames.iter().map(move |f| (r.name.as_str(), f)))
            .collect();
        let col = |f: &dyn Fn(&super::FrameCheck) -> f64| {
            rows.iter().map(|(_, r)| f(r)).collect::<Vec<f64>>()
        };
        df!(
            "run" => rows.iter().map(|r| r.0).collect::<Vec<_>>(),
            "t_s" => col(&|f| f.t_s),
            "alpha_deg" => col(&|f| f.alpha_deg),
            "alpha_sd_deg" => col(&|f| f.alpha_sd_deg),
            "physical_deg" => col(&|f| f.physical_deg),
            "physical_se_deg" => col(&|f| f.physical_se_deg),
            "polynomial_deg" => col(&|f| f.polynomial_deg),
        )
        .expect("columns of equal length")
    }

    /// The map's parameters and the held-out errors by class, for the
    /// terminal.
    pub fn text(&self) -> String {
        let mut s = String::new();
        for (name, ch) in [("left", &self.map.left), ("right", &self.map.right)] {
            s += &format!(
                "{name} roll: C = {:.2} ± {:.2} pF + {:.2} ± {:.2} pF x stretch; noise {:.2} pF\n",
                ch.offset_pf, ch.offset_se_pf, ch.gain_pf, ch.gain_se_pf, ch.noise_pf
            );
        }
        let e = |e: &Errors| format!("{:.3} deg RMS, worst {:.3}", e.rms_deg, e.worst_deg);
        for c in &self.classes {
            s += &format!(
                "{} ({} runs, {} frames) held out: physical {}; polynomial {}; the noise allows {:.3} deg RMS\n",
                c.class.as_str(),
                c.runs,
                c.frames,
                e(&c.physical),
                e(&c.polynomial),
                c.noise_rms_deg
            );
        }
        let holds = |e: &dyn Fn(&super::ClassResult) -> &Errors| {
            self.classes
                .iter()
                .all(|c| e(c).rms_deg - c.noise_rms_deg <= super::HOLDS_WITHIN_DEG)
        };
        let designs = self.map.fitted.runs;
        s += &if holds(&|c| &c.physical) {
            format!("the physical map holds across these {designs} runs' designs: every class held out within {} deg RMS of what the noise allows\n", super::HOLDS_WITHIN_DEG)
        } else {
            format!("the physical map does not hold across these {designs} runs' designs (a class held out over {} deg RMS beyond what the noise allows): fit one map per design\n", super::HOLDS_WITHIN_DEG)
        };
        if !holds(&|c| &c.polynomial) {
            s += "the design-blind polynomial does not: it needs one per design\n";
        }
        for r in self.runs.iter().filter(|r| r.clock.uncovered_s > 0.0) {
            s += &format!(
                "{}: its capacitance log leaves {:.2} s of the video uncovered (a meter started late or stopped early); those frames are left out\n",
                r.name, r.clock.uncovered_s
            );
        }
        s
    }
}
