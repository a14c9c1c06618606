//! What `tracker model` prints: one design, a grid, an optimum.

use super::{ModelError, ModelParams, Optimum, Prediction, Preset};
use crate::params::RunParams;

/// The designs of a grid, t_B outermost, then a, then c.
pub fn grid_designs(a: &[f64], c: &[f64], t: &[f64]) -> Vec<RunParams> {
    t.iter()
        .flat_map(|&t_mm| {
            a.iter()
                .flat_map(move |&a_mm| c.iter().map(move |&c_mm| RunParams { a_mm, c_mm, t_mm }))
        })
        .collect()
}

impl Prediction {
    /// One design's stable states, angles, snap, class, strain and field.
    pub fn describe(&self, p: &ModelParams, preset: Preset) -> String {
        let list = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x:+.2}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let mut s = format!(
            "{} ({} preset), angles in the rig's sign (docs/rig.md; alpha = -theta):\n",
            self.params.name(),
            preset.as_str()
        );
        s += &format!(
            "  stable at 0 V:           {} deg\n",
            list(&self.stable_unactuated_deg)
        );
        s += &format!(
            "  stable at {:.0} V (left): {} deg\n",
            p.v_max,
            list(&self.stable_actuated_deg)
        );
        s += &format!(
            "  left roll:  peak {:+.2} deg, held {:+.2} deg\n",
            self.peak_deg, self.held_deg
        );
        s += &format!(
            "  right roll: peak {:+.2} deg, held {:+.2} deg (mirrored)\n",
            -self.peak_deg, -self.held_deg
        );
        s += &match self.snap_v {
            Some(v) => format!("  snaps at {v:.0} V\n"),
            None => "  no snap (no jump over 2 degrees)\n".to_string(),
        };
        s += &format!(
            "  class {}: bistable unactuated {}, bistable actuated (latched) {}\n",
            self.class.as_str(),
            self.bistable_unactuated,
            self.bistable_actuated
        );
        s += &format!(
            "  largest strain {:.1} %, peak field {:.1} V/um, initial strain {:.1} %, initial tension {:.2} N\n",
            100.0 * self.strain_max,
            self.field_max_v_per_um,
            100.0 * self.strain_initial,
            self.tension_initial_n
        );
        s
    }
}

/// A grid's predictions, one line per design.
pub fn grid_text(designs: &[RunParams], preds: &[Result<Prediction, ModelError>]) -> String {
    let mut s = format!(
        "{:<12} {:>9} {:>9} {:>11} {:>7}\n",
        "run", "peak_deg", "held_deg", "class", "snap_V"
    );
    for (d, r) in designs.iter().zip(preds) {
        s += &match r {
            Ok(q) => format!(
                "{:<12} {:>9.2} {:>9.2} {:>11} {:>7}\n",
                d.name(),
                q.peak_magnitude(),
                q.held_magnitude(),
                q.class.as_str(),
                q.snap_v
                    .map(|v| format!("{v:.0}"))
                    .unwrap_or_else(|| "-".into())
            ),
            Err(e) => format!("{:<12} {e}\n", d.name()),
        };
    }
    s
}

impl Optimum {
    /// The best design and the binding constraint.
    pub fn describe(&self) -> String {
        let best = match &self.best {
            Some(b) => format!(
                "best of {} designs: {} (a {} mm, c {} mm, t_B {:.2} mm): peak {:.2} deg, held {:.2} deg, {}, strain {:.1} %, field {:.1} V/um",
                self.designs,
                b.params.name(),
                b.params.a_mm,
                b.params.c_mm,
                b.params.t_mm,
                b.peak_magnitude(),
                b.held_magnitude(),
                b.class.as_str(),
                100.0 * b.strain_max,
                b.field_max_v_per_um
            ),
            None => format!(
                "no design of the {} searched meets the constraints",
                self.designs
            ),
        };
        format!("{best}\nbinding constraint: {}\n", self.binding)
    }
}
