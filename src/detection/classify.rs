//! Shapes told apart: a blob classified as a dot or a line of the expected
//! size (or why neither), and whether a tracked blob can be its marker.

use super::blob::{Blob, Expected, Kind};

/// Classifies a blob's shape as a dot or a line of the expected size, or
/// says why it is neither (with its measures against the expected ones).
pub(super) fn classify(b: &Blob, e: &Expected) -> std::result::Result<Kind, String> {
    let ratio = b.major / b.minor.max(1e-6);
    let dot_area = b.area / e.area(Kind::Dot);
    let dot_size = b.major / (2.0 * e.dot_radius);
    let line_area = b.area / e.area(Kind::Line);
    let line_length = b.major / e.line_length;
    if ratio < 1.5 && (dot_area - 1.0).abs() < 0.45 && (dot_size - 1.0).abs() < 0.4 {
        return Ok(Kind::Dot);
    }
    if ratio > 3.0 && (line_area - 1.0).abs() < 0.5 && (line_length - 1.0).abs() < 0.3 {
        return Ok(Kind::Line);
    }
    let pct = |x: f64| format!("{:.0} %", 100.0 * x);
    Err(if ratio < 1.5 {
        if dot_area < 1.0 {
            format!("round but too small: {} of a dot's area", pct(dot_area))
        } else {
            format!("round but too large: {} of a dot's area", pct(dot_area))
        }
    } else if ratio > 3.0 {
        if (line_length - 1.0).abs() >= 0.3 {
            format!(
                "thin but of the wrong length: {} of a line's",
                pct(line_length)
            )
        } else {
            format!(
                "thin but of the wrong width: {} of a line's area",
                pct(line_area)
            )
        }
    } else {
        format!("not round (length / width {ratio:.1}) and not thin")
    })
}

/// Whether a blob found while tracking can be the marker of `kind`:
/// motion blur of up to `blur` pixels may lengthen it (its integrated
/// darkness, measured against the marker's sharp contrast, is kept).
pub(super) fn accepts(b: &Blob, e: &Expected, kind: Kind, blur: f64) -> bool {
    let area_ok = (b.area / e.area(kind) - 1.0).abs() < 0.45;
    match kind {
        Kind::Dot => {
            let d = 2.0 * e.dot_radius;
            area_ok && (b.minor / d - 1.0).abs() < 0.4 && b.major < 1.4 * d + blur
        }
        Kind::Line => {
            area_ok
                && b.major > 0.7 * e.line_length
                && b.major < 1.3 * e.line_length + blur
                && b.minor < 1.8 * e.line_width + blur
                && b.minor < 0.6 * e.dot_radius * 2.0 + blur
        }
    }
}
