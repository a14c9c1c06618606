//! Text in figures: its sizes in points at the printed size, labels with
//! subscripts (`t_{B}` is a t with a subscript B), and tick labels with the
//! decimals their step needs and no more.

use super::print::{drawn, font_size, px};
use crate::error::Result;
use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Tick labels.
pub const TICK_PT: f64 = 7.5;
/// Axis labels and panel captions.
pub const LABEL_PT: f64 = 8.5;
/// Legend entries and notes inside a chart.
pub const LEGEND_PT: f64 = 8.0;
/// A figure's title.
pub const TITLE_PT: f64 = 9.0;
/// The smallest text anywhere in a figure, subscripts included: the
/// journals' 7 pt at the printed size.
pub const MIN_PT: f64 = 7.0;

/// A text style of `pt` points.
pub fn style(pt: f64) -> FontDesc<'static> {
    ("sans-serif", font_size(pt)).into_font()
}

/// A label's runs: (text, is a subscript). `_{…}` marks a subscript.
fn runs(label: &str) -> Vec<(&str, bool)> {
    let mut out = Vec::new();
    let mut rest = label;
    while let Some(i) = rest.find("_{") {
        let Some(j) = rest[i..].find('}') else { break };
        out.push((&rest[..i], false));
        out.push((&rest[i + 2..i + j], true));
        rest = &rest[i + j + 1..];
    }
    out.push((rest, false));
    out.retain(|r| !r.0.is_empty());
    out
}

/// A run's size: a subscript at three quarters, never under [`MIN_PT`].
fn run_pt(pt: f64, sub: bool) -> f64 {
    if sub {
        (0.75 * pt).max(MIN_PT)
    } else {
        pt
    }
}

/// A label's width in pixels at `pt`.
pub fn width<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    label: &str,
    pt: f64,
) -> i32 {
    runs(label)
        .iter()
        .map(|&(t, sub)| {
            area.estimate_text_size(t, &style(run_pt(pt, sub)).into())
                .map_or(0, |s| s.0 as i32)
        })
        .sum()
}

/// Draws `label` at `pt`, vertically centred on `y`; `h` says whether `x`
/// is its left end, middle or right end.
pub fn draw<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    label: &str,
    pt: f64,
    (x, y): (i32, i32),
    h: HPos,
) -> Result<()> {
    let total = width(area, label, pt);
    let mut x = match h {
        HPos::Left => x,
        HPos::Center => x - total / 2,
        HPos::Right => x - total,
    };
    for (t, sub) in runs(label) {
        let size = run_pt(pt, sub);
        let font = style(size)
            .into_text_style(area)
            .pos(Pos::new(HPos::Left, VPos::Center));
        let dy = if sub { (0.3 * px(pt)) as i32 } else { 0 };
        area.draw(&Text::new(t.to_string(), (x, y + dy), font))
            .map_err(drawn)?;
        x += area
            .estimate_text_size(t, &style(size).into())
            .map_or(0, |s| s.0 as i32);
    }
    Ok(())
}

/// How many decimals the ticks plotters puts on `range` (about `n` of
/// them) need: 0 for 18, 21, 24; 2 for 1.35, 1.40.
pub fn decimals(range: std::ops::Range<f64>, n: usize) -> usize {
    let keys = RangedCoordf64::from(range).key_points(n);
    (0..6)
        .find(|&d| {
            let k = 10f64.powi(d as i32);
            keys.iter()
                .all(|v| ((v * k).round() - v * k).abs() < 1e-6 * k.max(1.0))
        })
        .unwrap_or(6)
}

/// A tick's label with `decimals` decimals and a true minus sign.
pub fn tick(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().any(|c| c.is_ascii_digit() && c != '0') => {
            format!("\u{2212}{rest}")
        }
        Some(rest) => rest.to_string(),
        None => s,
    }
}

/// A value as a label gives it: its shortest form to three decimals
/// (15, 15.5, 1.375).
pub fn number(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    tick(
        s.parse().unwrap_or(v),
        s.split('.').nth(1).map_or(0, str::len),
    )
}

/// A value in scientific notation as a paper writes it, three
/// significant digits: 1.52×10⁻⁴, −3.10×10⁻³, 0.
pub fn scientific(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return tick(v, 0);
    }
    let e = v.abs().log10().floor() as i32;
    let m = v / 10f64.powi(e);
    let sup: String = e
        .to_string()
        .chars()
        .map(|c| match c {
            '-' => '\u{207B}',
            '1' => '\u{B9}',
            '2' => '\u{B2}',
            '3' => '\u{B3}',
            d => char::from_u32(0x2070 + d.to_digit(10).unwrap_or(0)).unwrap_or(d),
        })
        .collect();
    format!("{}\u{D7}10{sup}", tick(m, 2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subscripts_are_runs_of_their_own() {
        assert_eq!(
            runs("t_{B} = 1.35 mm"),
            vec![("t", false), ("B", true), (" = 1.35 mm", false)]
        );
        assert_eq!(runs("α (°)"), vec![("α (°)", false)]);
        assert_eq!(runs("x_{"), vec![("x_{", false)]);
    }

    #[test]
    fn ticks_have_the_decimals_their_step_needs() {
        assert_eq!(decimals(17.0..31.0, 8), 0);
        assert_eq!(decimals(1.32..1.53, 8), 2);
        assert_eq!(tick(18.0, 0), "18");
        assert_eq!(tick(-2.5, 1), "\u{2212}2.5");
        assert_eq!(tick(-0.0001, 1), "0.0");
        assert_eq!(number(15.0), "15");
        assert_eq!(number(1.375), "1.375");
        assert_eq!(scientific(1.523e-4), "1.52\u{D7}10\u{207B}\u{2074}");
        assert_eq!(scientific(-0.0031), "\u{2212}3.10\u{D7}10\u{207B}\u{B3}");
    }
}
