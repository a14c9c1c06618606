//! The base plate's pose: the median of its per-frame fits (angle and
//! origin), as analyse and live take it, and how much a plate turns.

use super::plates::PlateFit;
use crate::kinematics::{self, Rigid};
use nalgebra::Vector2;

/// A robust mean of angles (radians): the median of their differences from
/// the first, so that angles near +-180 degrees do not split.
pub(super) fn median_angle(v: &[f64]) -> f64 {
    let Some(&first) = v.first() else {
        return f64::NAN;
    };
    let wrap = |a: f64| {
        (a + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI
    };
    let mut d: Vec<f64> = v.iter().map(|a| wrap(a - first)).collect();
    first + kinematics::median(&mut d)
}

/// Spread (degrees) of a plate's rotation over the frames.
pub(super) fn spread_deg(fits: &[Option<PlateFit>]) -> f64 {
    let a: Vec<f64> = fits.iter().flatten().map(|f| f.pose.angle()).collect();
    let m = median_angle(&a);
    a.iter()
        .map(|x| (x - m).sin().abs().asin().to_degrees())
        .fold(0.0, f64::max)
}

/// The median pose of fits of the base plate: the median angle (robust
/// across +-180 degrees) and the median origin.
pub(super) fn median_pose(poses: &[Rigid], mirror: bool) -> Rigid {
    let angles: Vec<f64> = poses.iter().map(|p| p.angle()).collect();
    let mut x: Vec<f64> = poses.iter().map(|p| p.t.x).collect();
    let mut y: Vec<f64> = poses.iter().map(|p| p.t.y).collect();
    Rigid::from_parts(
        median_angle(&angles),
        mirror,
        Vector2::new(kinematics::median(&mut x), kinematics::median(&mut y)),
    )
}
