//! How much of the image the calibration's corners cover: a lens fitted
//! from corners in the middle of the image only extrapolates its
//! distortion towards the edges, where the markers may well move (what
//! MATLAB's Camera Calibrator shows as coverage).

use super::views::View;

/// The grid the image is cut into: a cell is covered when a corner of a
/// used view lies in it.
pub const COVERAGE_GRID: usize = 8;

/// Below this share of covered cells a fitted lens is warned about.
pub const COVERAGE_WARNING: f64 = 0.5;

/// The share (0 to 1) of the image's `COVERAGE_GRID` x `COVERAGE_GRID`
/// cells that hold a corner of a used view.
pub(super) fn coverage(views: &[View], used: &[bool], width: u32, height: u32) -> f64 {
    let corners = views
        .iter()
        .zip(used)
        .filter(|(_, u)| **u)
        .flat_map(|(v, _)| v.image.iter().map(|p| (p.x as f64, p.y as f64)));
    let cell = covered_cells(corners, width, height);
    cell.iter().filter(|c| **c).count() as f64 / cell.len() as f64
}

/// Which of the image's cells (row by row from the top left) hold one of
/// `corners` (image pixels).
pub fn covered_cells(
    corners: impl Iterator<Item = (f64, f64)>,
    width: u32,
    height: u32,
) -> Vec<bool> {
    let n = COVERAGE_GRID;
    let mut cell = vec![false; n * n];
    for (x, y) in corners {
        let i = (x / width as f64 * n as f64).floor();
        let j = (y / height as f64 * n as f64).floor();
        if (0.0..n as f64).contains(&i) && (0.0..n as f64).contains(&j) {
            cell[j as usize * n + i as usize] = true;
        }
    }
    cell
}

/// The warning for a lens fitted from corners that cover too little of
/// the image, if so.
pub(super) fn coverage_warning(share: f64) -> Option<String> {
    (share < COVERAGE_WARNING).then(|| {
        format!(
            "the corners cover {:.0} % of the image ({} of {} cells of a {}x{} grid): the lens's distortion is extrapolated towards the edges; add frames with the board near the image's corners and edges",
            100.0 * share,
            (share * (COVERAGE_GRID * COVERAGE_GRID) as f64).round(),
            COVERAGE_GRID * COVERAGE_GRID,
            COVERAGE_GRID,
            COVERAGE_GRID
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::{Point2f, Vector};

    fn view(points: &[(f32, f32)]) -> View {
        View {
            frame: 0,
            board: 0,
            object: Vector::new(),
            image: points.iter().map(|&(x, y)| Point2f::new(x, y)).collect(),
        }
    }

    #[test]
    fn cells_with_a_corner_of_a_used_view_count() {
        // 800 x 800 px: cells of 100 px. Two cells by the used view, one
        // more by the dropped view (not counted), one point off the image.
        let views = [
            view(&[(50.0, 50.0), (60.0, 40.0), (750.0, 750.0), (900.0, 10.0)]),
            view(&[(450.0, 450.0)]),
        ];
        let share = coverage(&views, &[true, false], 800, 800);
        assert_eq!(share, 2.0 / 64.0);
        assert!(coverage_warning(share)
            .unwrap()
            .contains("3 % of the image (2 of 64 cells"));
        assert!(coverage_warning(0.5).is_none());
    }
}
