//! `tracker model`: the T-platform's quasi-static physics model (MODEL.md):
//! an elastica beam, the top plate's weight and two rolled DEAs, whose
//! energy minima give the bending angle and stability of any design.
//!
//! Inside, SI units and the model's angle theta (positive leaning to +X);
//! at the interface millimetres, volts and RIG.md's bending angle
//! alpha = -theta in degrees.

mod params;
mod solver;

pub use params::{ModelParams, Preset};
pub use solver::{Roll, System};

use crate::params::RunParams;
use crate::synth::Stability;
use nalgebra::DVector;
use rayon::prelude::*;
use serde::Serialize;

/// One step of the quasi-static sweep.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PathPoint {
    /// Voltage on the left roll (V).
    pub v: f64,
    /// Bending angle alpha (degrees, RIG.md's sign), actuating the left roll.
    pub alpha_deg: f64,
    /// Largest roll stretch minus one.
    pub strain: f64,
    /// Largest field (V/um).
    pub field_v_per_um: f64,
}

/// What the model predicts for one design. Angles are for actuating the
/// left roll (RIG.md's sign: negative); the right roll mirrors them.
#[derive(Debug, Clone, Serialize)]
pub struct Prediction {
    pub params: RunParams,
    /// Stable angles without voltage (degrees).
    pub stable_unactuated_deg: Vec<f64>,
    /// Stable angles with the left roll at full voltage.
    pub stable_actuated_deg: Vec<f64>,
    /// Angle at full voltage, starting from the left-most rest state.
    pub peak_deg: f64,
    /// Angle once the voltage is back to zero.
    pub held_deg: f64,
    /// First voltage step where the angle jumps by more than 2 degrees.
    pub snap_v: Option<f64>,
    pub bistable_unactuated: bool,
    pub bistable_actuated: bool,
    pub class: Stability,
    /// Largest roll strain over the cycle.
    pub strain_max: f64,
    /// Largest electric field over the cycle (V/um).
    pub field_max_v_per_um: f64,
    /// Roll strain and tension as assembled (upright, no voltage).
    pub strain_initial: f64,
    pub tension_initial_n: f64,
    pub up: Vec<PathPoint>,
    pub down: Vec<PathPoint>,
}

/// Why a design has no prediction.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    #[error("{0}: non-physical design: {1}")]
    NonPhysical(String, String),
    #[error("{0}: the solver did not converge at {1} V")]
    NoConvergence(String, f64),
}

const STARTS_DEG: [f64; 9] = [0.0, 4.0, -4.0, 12.0, -12.0, 25.0, -25.0, 40.0, -40.0];

/// The distinct stable states at voltages `v`, as shapes sorted by theta.
fn stable_states(sys: &System) -> Vec<DVector<f64>> {
    let mut found: Vec<DVector<f64>> = Vec::new();
    for d in STARTS_DEG {
        if let Some(phi) = sys.minimise(sys.start_shape(d.to_radians())) {
            let th = phi[phi.len() - 1];
            if found
                .iter()
                .all(|f| (f[f.len() - 1] - th).abs().to_degrees() > 0.05)
            {
                found.push(phi);
            }
        }
    }
    found.sort_by(|a, b| a[a.len() - 1].total_cmp(&b[b.len() - 1]));
    found
}

fn alpha_deg(phi: &DVector<f64>) -> f64 {
    -phi[phi.len() - 1].to_degrees()
}

/// Predicts one design.
pub fn predict(p: &ModelParams, d: &RunParams) -> Result<Prediction, ModelError> {
    let name = d.name();
    let bad = |m: String| ModelError::NonPhysical(name.clone(), m);
    if let Err(m) = p.validate() {
        return Err(bad(m));
    }
    if !(d.a_mm > 0.0 && d.c_mm > 0.0 && d.t_mm > 0.0) {
        return Err(bad("a, c and t_B must be positive".into()));
    }
    let sys0 = System::new(p, d.a_mm, d.c_mm, d.t_mm, [0.0, 0.0]);
    let upright = sys0.rolls(&DVector::zeros(p.segments));
    if upright.iter().any(|r| r.stretch <= 1.0) {
        return Err(bad(format!(
            "the rolls are slack at rest (stretch {:.3}): the pivots are too close for l_cr and L1",
            upright[0].stretch
        )));
    }
    let rest = stable_states(&sys0);
    if rest.is_empty() {
        return Err(ModelError::NoConvergence(name, 0.0));
    }
    let sys_on = System::new(p, d.a_mm, d.c_mm, d.t_mm, [p.v_max, 0.0]);
    let actuated = stable_states(&sys_on);
    // Start from the left-most rest state with theta <= 0 (alpha >= 0).
    let start = rest
        .iter()
        .filter(|s| s[s.len() - 1] <= 1e-9)
        .next()
        .cloned()
        .unwrap_or_else(|| rest[0].clone());
    let steps = (p.v_max / p.v_step).round() as usize;
    let volts: Vec<f64> = (0..=steps)
        .map(|k| (k as f64 * p.v_step).min(p.v_max))
        .collect();
    let mut phi = start.clone();
    let mut up = Vec::new();
    let mut down = Vec::new();
    let mut snap_v = None;
    for (k, dir) in [
        (0, &volts),
        (1, &volts.iter().rev().cloned().collect::<Vec<_>>()),
    ] {
        for &v in dir.iter() {
            let sys = System::new(p, d.a_mm, d.c_mm, d.t_mm, [v, 0.0]);
            phi = sys
                .minimise(phi.clone())
                .ok_or_else(|| ModelError::NoConvergence(name.clone(), v))?;
            let rolls = sys.rolls(&phi);
            if let Some(r) = rolls.iter().find(|r| r.tension <= 0.0) {
                return Err(bad(format!(
                    "a roll goes slack at {v} V (stretch {:.3})",
                    r.stretch
                )));
            }
            let pt = PathPoint {
                v,
                alpha_deg: alpha_deg(&phi),
                strain: rolls
                    .iter()
                    .map(|r| r.stretch - 1.0)
                    .fold(f64::MIN, f64::max),
                field_v_per_um: rolls.iter().map(|r| r.field * 1e-6).fold(0.0, f64::max),
            };
            let path = if k == 0 { &mut up } else { &mut down };
            if k == 0 && snap_v.is_none() {
                if let Some(prev) = path.last() {
                    let prev: &PathPoint = prev;
                    if (pt.alpha_deg - prev.alpha_deg).abs() > 2.0 {
                        snap_v = Some(v);
                    }
                }
            }
            path.push(pt);
        }
    }
    let peak = up.last().map(|p| p.alpha_deg).unwrap_or(0.0);
    let held = down.last().map(|p| p.alpha_deg).unwrap_or(0.0);
    let all = up.iter().chain(&down);
    let strain_max = all.clone().map(|p| p.strain).fold(f64::MIN, f64::max);
    let field_max = all.map(|p| p.field_v_per_um).fold(0.0, f64::max);
    let bistable_unactuated = rest.len() >= 2;
    let bistable_actuated = actuated.len() >= 2;
    let class = if bistable_actuated {
        Stability::Latched
    } else if bistable_unactuated {
        Stability::Bistable
    } else {
        Stability::Monostable
    };
    Ok(Prediction {
        params: *d,
        stable_unactuated_deg: rest.iter().map(alpha_deg).collect(),
        stable_actuated_deg: actuated.iter().map(alpha_deg).collect(),
        peak_deg: peak,
        held_deg: held,
        snap_v,
        bistable_unactuated,
        bistable_actuated,
        class,
        strain_max,
        field_max_v_per_um: field_max,
        strain_initial: upright[0].stretch - 1.0,
        tension_initial_n: upright[0].tension,
        up,
        down,
    })
}

/// Predicts many designs in parallel, in the order given.
pub fn predict_all(p: &ModelParams, designs: &[RunParams]) -> Vec<Result<Prediction, ModelError>> {
    designs.par_iter().map(|d| predict(p, d)).collect()
}
