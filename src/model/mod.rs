//! `tracker model`: the T-platform's quasi-static physics model (docs/model.md):
//! an elastica beam, the top plate's weight and two rolled DEAs, whose
//! energy minima give the bending angle and stability of any design.
//!
//! Inside, SI units and the model's angle theta (positive leaning to +X);
//! at the interface millimetres, volts and docs/rig.md's bending angle
//! alpha = -theta in degrees.

pub mod fit;
mod params;
mod solver;
mod text;

pub use crate::error::ModelError;
pub use params::{Assignment, ModelParams, Param, Preset};
pub use solver::{Roll, System};
pub use text::{grid_designs, grid_text};

use crate::params::RunParams;
use crate::protocol::Stability;
use nalgebra::DVector;
use rayon::prelude::*;
use serde::Serialize;

/// One step of the quasi-static sweep.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PathPoint {
    /// Voltage on the left roll (V).
    pub v: f64,
    /// Bending angle alpha (degrees, the rig's sign), actuating the left roll.
    pub alpha_deg: f64,
    /// Largest roll stretch minus one.
    pub strain: f64,
    /// Largest field (V/um).
    pub field_v_per_um: f64,
}

/// What the model predicts for one design. Angles are for actuating the
/// left roll (the rig's sign: negative); the right roll mirrors them.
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
    let upright = check_design(p, d)?;
    let sys0 = System::new(p, d.a_mm, d.c_mm, d.t_mm, [0.0, 0.0]);
    let rest = stable_states(&sys0);
    if rest.is_empty() {
        return Err(ModelError::NoConvergence(name, 0.0));
    }
    let sys_on = System::new(p, d.a_mm, d.c_mm, d.t_mm, [p.v_max, 0.0]);
    let actuated = stable_states(&sys_on);
    // Start from the left-most rest state with theta <= 0 (alpha >= 0).
    let start = rest
        .iter()
        .find(|s| s[s.len() - 1] <= 1e-9)
        .cloned()
        .unwrap_or_else(|| rest[0].clone());
    let (up, down, snap_v) = sweep(p, d, start)?;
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

/// Checks that the parameters and the design are physical and that the
/// rolls are taut but within reach upright; returns the upright rolls.
fn check_design(p: &ModelParams, d: &RunParams) -> Result<[Roll; 2], ModelError> {
    let bad = |m: String| ModelError::NonPhysical(d.name(), m);
    p.validate().map_err(bad)?;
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
    if upright.iter().any(|r| r.stretch > 2.5) {
        return Err(bad(format!(
            "the rolls cannot reach: they would be stretched {:.2} times at rest (a = {} mm, c = {} mm)",
            upright[0].stretch, d.a_mm, d.c_mm
        )));
    }
    Ok(upright)
}

/// A sweep's up and down paths, and the voltage of its first snap.
type Sweep = (Vec<PathPoint>, Vec<PathPoint>, Option<f64>);

/// The quasi-static sweep from `start`: the left roll's voltage up to
/// `v_max` in `v_step`s and back to 0, each step's equilibrium from the
/// last; the voltage of the first snap (a jump of over 2 degrees in one
/// step) on the way up.
fn sweep(p: &ModelParams, d: &RunParams, start: DVector<f64>) -> Result<Sweep, ModelError> {
    let steps = (p.v_max / p.v_step).round() as usize;
    let volts: Vec<f64> = (0..=steps)
        .map(|k| (k as f64 * p.v_step).min(p.v_max))
        .collect();
    let mut phi = start;
    let (mut up, mut down): (Vec<PathPoint>, Vec<PathPoint>) = (Vec::new(), Vec::new());
    let mut snap_v = None;
    let down_volts: Vec<f64> = volts.iter().rev().cloned().collect();
    for (k, dir) in [(0, &volts), (1, &down_volts)] {
        for &v in dir.iter() {
            let sys = System::new(p, d.a_mm, d.c_mm, d.t_mm, [v, 0.0]);
            phi = sys
                .minimise(phi.clone())
                .ok_or_else(|| ModelError::NoConvergence(d.name(), v))?;
            let rolls = sys.rolls(&phi);
            if let Some(r) = rolls.iter().find(|r| r.tension <= 0.0) {
                return Err(ModelError::NonPhysical(
                    d.name(),
                    format!("a roll goes slack at {v} V (stretch {:.3})", r.stretch),
                ));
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
            if k == 0 && snap_v.is_none() {
                if let Some(prev) = up.last() {
                    if (pt.alpha_deg - prev.alpha_deg).abs() > 2.0 {
                        snap_v = Some(v);
                    }
                }
            }
            if k == 0 {
                up.push(pt)
            } else {
                down.push(pt)
            }
        }
    }
    Ok((up, down, snap_v))
}

/// Predicts many designs in parallel, in the order given.
pub fn predict_all(p: &ModelParams, designs: &[RunParams]) -> Vec<Result<Prediction, ModelError>> {
    designs.par_iter().map(|d| predict(p, d)).collect()
}

/// The model's quasi-static angle at full voltage against c for one
/// (a, t_B): what a campaign's measured plateaus are drawn against.
#[derive(Debug, Clone)]
pub struct ModelCurve {
    pub a_mm: f64,
    pub t_mm: f64,
    /// (c in mm, angle in degrees), where the solver follows the design.
    pub points: Vec<(f64, f64)>,
}

/// One curve per (a, t_B) of `a` x `t`, `n` + 1 points over c in
/// [c0, c1], the designs solved in parallel.
pub fn plateau_curves(
    p: &ModelParams,
    a: &[f64],
    t: &[f64],
    c: (f64, f64),
    n: usize,
) -> Vec<ModelCurve> {
    let cs: Vec<f64> = (0..=n)
        .map(|i| c.0 + (c.1 - c.0) * i as f64 / n.max(1) as f64)
        .collect();
    let mut curves = Vec::new();
    for &a_mm in a {
        for &t_mm in t {
            let designs: Vec<RunParams> = cs
                .iter()
                .map(|&c_mm| RunParams { a_mm, c_mm, t_mm })
                .collect();
            let points = predict_all(p, &designs)
                .into_iter()
                .zip(&cs)
                .filter_map(|(r, &c)| r.ok().map(|pr| (c, pr.peak_magnitude())))
                .collect();
            curves.push(ModelCurve { a_mm, t_mm, points });
        }
    }
    curves
}

/// The curves drawn beside a campaign's plateaus: one per (a, t_B) of its
/// designs, over the c they span (24 steps).
pub fn campaign_curves(p: &ModelParams, designs: &[RunParams]) -> Vec<ModelCurve> {
    let axis = |f: fn(&RunParams) -> f64| crate::io::distinct(designs.iter().map(f));
    let cs = axis(|d| d.c_mm);
    match (cs.first(), cs.last()) {
        (Some(&c0), Some(&c1)) => {
            plateau_curves(p, &axis(|d| d.a_mm), &axis(|d| d.t_mm), (c0, c1), 24)
        }
        _ => Vec::new(),
    }
}

impl Prediction {
    /// Peak angle magnitude on the pushed side (degrees).
    pub fn peak_magnitude(&self) -> f64 {
        -self.peak_deg
    }

    /// Held angle on the pushed side (degrees; positive when it stayed
    /// there, as a bi-stable design does).
    pub fn held_magnitude(&self) -> f64 {
        -self.held_deg
    }
}

/// One row per design: the prediction, or why there is none, and every
/// parameter used.
pub fn predictions_table(
    p: &ModelParams,
    preset: Preset,
    designs: &[RunParams],
    preds: &[Result<Prediction, ModelError>],
) -> polars::prelude::DataFrame {
    use polars::prelude::*;
    let get = |f: &dyn Fn(&Prediction) -> f64| -> Vec<Option<f64>> {
        preds.iter().map(|r| r.as_ref().ok().map(f)).collect()
    };
    let mut cols: Vec<Column> = vec![
        Column::new(
            "run".into(),
            designs.iter().map(|d| d.name()).collect::<Vec<_>>(),
        ),
        Column::new(
            "a_mm".into(),
            designs.iter().map(|d| d.a_mm).collect::<Vec<_>>(),
        ),
        Column::new(
            "c_mm".into(),
            designs.iter().map(|d| d.c_mm).collect::<Vec<_>>(),
        ),
        Column::new(
            "t_mm".into(),
            designs.iter().map(|d| d.t_mm).collect::<Vec<_>>(),
        ),
        Column::new("peak_deg".into(), get(&|q| q.peak_magnitude())),
        Column::new("held_deg".into(), get(&|q| q.held_magnitude())),
        Column::new(
            "class".into(),
            preds
                .iter()
                .map(|r| {
                    r.as_ref()
                        .map(|q| q.class.as_str().to_string())
                        .unwrap_or_else(|_| "none".into())
                })
                .collect::<Vec<_>>(),
        ),
        Column::new(
            "snap_V".into(),
            preds
                .iter()
                .map(|r| r.as_ref().ok().and_then(|q| q.snap_v))
                .collect::<Vec<_>>(),
        ),
        Column::new("strain_max".into(), get(&|q| q.strain_max)),
        Column::new("field_max_V_per_um".into(), get(&|q| q.field_max_v_per_um)),
        Column::new(
            "error".into(),
            preds
                .iter()
                .map(|r| r.as_ref().err().map(|e| e.to_string()))
                .collect::<Vec<Option<String>>>(),
        ),
        Column::new("preset".into(), vec![preset.as_str(); designs.len()]),
    ];
    let values = serde_json::to_value(p).expect("serialises");
    for (k, v) in values.as_object().expect("a struct") {
        // The whole-number parameters as integers.
        cols.push(match k.as_str() {
            "segments" | "n" => Column::new(
                k.as_str().into(),
                vec![v.as_f64().map(|x| x.round() as i64); designs.len()],
            ),
            _ => Column::new(
                k.as_str().into(),
                vec![v.as_f64().unwrap_or(f64::NAN); designs.len()],
            ),
        });
    }
    DataFrame::new(designs.len(), cols).expect("columns of equal length")
}

/// Ranges and limits of `tracker model optimise`.
#[derive(Debug, Clone)]
pub struct Search {
    pub a_mm: (f64, f64),
    pub c_mm: (f64, f64),
    pub t_mm: (f64, f64),
    pub step_mm: f64,
    pub t_step_mm: f64,
    pub max_strain: f64,
    pub max_field_v_per_um: f64,
    pub require_bistable: bool,
}

/// The most designs a search solves: each is a full up/down sweep (a few
/// ms), so a million would take hours.
pub const SEARCH_DESIGNS_MAX: f64 = 100_000.0;

impl Search {
    /// Checks that each range is MIN <= MAX and that the search solves at
    /// most `SEARCH_DESIGNS_MAX` designs.
    pub fn validate(&self) -> crate::Result<()> {
        use crate::error::Error;
        for (name, (lo, hi)) in [("a", self.a_mm), ("c", self.c_mm), ("t_B", self.t_mm)] {
            if !(lo > 0.0 && lo <= hi && hi.is_finite()) {
                return Err(Error::invalid(
                    format!("the range of {name}, {lo} to {hi}"),
                    "expected 0 < MIN <= MAX",
                ));
            }
        }
        let count = |(lo, hi): (f64, f64), st: f64| ((hi - lo) / st).round() + 1.0;
        let designs = count(self.a_mm, self.step_mm)
            * count(self.c_mm, self.step_mm)
            * count(self.t_mm, self.t_step_mm);
        if designs > SEARCH_DESIGNS_MAX {
            return Err(Error::invalid(
                "the search",
                format!("it would solve {designs:.0} designs; at most {SEARCH_DESIGNS_MAX} (larger steps or narrower ranges)"),
            ));
        }
        Ok(())
    }
}

/// The best design found and the constraint that binds.
#[derive(Debug, Clone)]
pub struct Optimum {
    pub best: Option<Prediction>,
    /// What stops the designs with larger peaks than the best.
    pub binding: String,
    pub designs: usize,
}

/// Why a prediction fails the search's constraints, if it does.
fn violation(p: &Prediction, s: &Search) -> Option<&'static str> {
    if p.bistable_actuated {
        Some("reversibility (the actuated state is bi-stable: latched)")
    } else if p.strain_max > s.max_strain {
        Some("the roll strain limit")
    } else if p.field_max_v_per_um > s.max_field_v_per_um {
        Some("the electric field limit")
    } else if s.require_bistable && !p.bistable_unactuated {
        Some("holding without power (the design is mono-stable)")
    } else {
        None
    }
}

/// Searches the ranges for the largest reversible peak within the limits.
pub fn optimise(p: &ModelParams, s: &Search) -> crate::Result<Optimum> {
    s.validate()?;
    let steps = |(lo, hi): (f64, f64), st: f64| -> Vec<f64> {
        let n = ((hi - lo) / st).round().max(0.0) as usize;
        (0..=n).map(|k| lo + k as f64 * st).collect()
    };
    let mut designs = Vec::new();
    for a in steps(s.a_mm, s.step_mm) {
        for c in steps(s.c_mm, s.step_mm) {
            for t in steps(s.t_mm, s.t_step_mm) {
                designs.push(RunParams {
                    a_mm: a,
                    c_mm: c,
                    t_mm: t,
                });
            }
        }
    }
    let preds: Vec<Prediction> = predict_all(p, &designs).into_iter().flatten().collect();
    let best = preds
        .iter()
        .filter(|q| violation(q, s).is_none())
        .max_by(|x, y| x.peak_magnitude().total_cmp(&y.peak_magnitude()))
        .cloned();
    let floor = best
        .as_ref()
        .map(|b| b.peak_magnitude())
        .unwrap_or(f64::MIN);
    let mut counts: Vec<(&str, usize)> = Vec::new();
    for q in preds.iter().filter(|q| q.peak_magnitude() > floor) {
        if let Some(v) = violation(q, s) {
            match counts.iter_mut().find(|c| c.0 == v) {
                Some(c) => c.1 += 1,
                None => counts.push((v, 1)),
            }
        }
    }
    counts.sort_by_key(|c| std::cmp::Reverse(c.1));
    let binding = match counts.first() {
        Some((v, n)) => format!("{v} ({n} larger-peak designs excluded by it)"),
        None => "the search ranges (no larger peak was excluded by a constraint)".into(),
    };
    Ok(Optimum {
        best,
        binding,
        designs: designs.len(),
    })
}

/// One point of the moment-angle curve at 0 V.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct MomentPoint {
    /// Bending angle held (degrees, the rig's sign).
    pub alpha_deg: f64,
    /// Moment on the top plate that holds it there (N m, counter-clockwise
    /// positive like alpha): the energy's slope in the angle, with the
    /// beam's shape free.
    pub moment_nm: f64,
}

/// The moment needed to hold each angle of `alphas` (degrees, in order)
/// at 0 V: the energy minimised over the beam's shape with the tip angle
/// held, followed from one angle to the next. This is the curve a
/// displacement-controlled rope traces, negative stiffness included.
pub fn moment_curve(
    p: &ModelParams,
    d: &RunParams,
    alphas: &[f64],
) -> Result<Vec<MomentPoint>, ModelError> {
    let name = d.name();
    if let Err(m) = p.validate() {
        return Err(ModelError::NonPhysical(name, m));
    }
    let sys = System::new(p, d.a_mm, d.c_mm, d.t_mm, [0.0, 0.0]);
    let n = p.segments;
    let mut phi: Option<DVector<f64>> = None;
    let mut out = Vec::with_capacity(alphas.len());
    for &alpha in alphas {
        let theta = -alpha.to_radians();
        // From the previous shape, the tip turned to the new angle with the
        // rest of the shape shifted in proportion; the first from docs/model.md's
        // starting shape.
        let start = match &phi {
            Some(prev) => {
                let dt = theta - prev[n - 1];
                DVector::from_fn(n, |k, _| prev[k] + dt * (k + 1) as f64 / n as f64)
            }
            None => sys.start_shape(theta),
        };
        let held = sys
            .minimise_held(start)
            .ok_or_else(|| ModelError::NoConvergence(name.clone(), 0.0))?;
        out.push(MomentPoint {
            alpha_deg: alpha,
            moment_nm: -sys.eval(&held).grad[n - 1],
        });
        phi = Some(held);
    }
    Ok(out)
}
