//! Finding the rig's chessboards in a frame: several boards per image, each
//! told apart by its grid. Boards are searched largest grid first, and each
//! one found is painted out before the next is searched, so a smaller grid
//! is never found inside a larger board.

use super::corner::{fit_corner, GrayView};
use crate::error::{Error, Result};
use crate::rig::Rig;
use nalgebra::Vector2;
use opencv::core::{Mat, Point, Point2f, Scalar, Size, TermCriteria, Vector};
use opencv::prelude::*;
use opencv::{calib3d, imgproc};

/// One board found in one frame.
#[derive(Debug, Clone)]
pub struct BoardView {
    /// Index of the board in the rig file.
    pub board: usize,
    /// Inner corners in image pixels, row by row, in a consistent order:
    /// the board's x axis (along a row) and y axis (down the columns) as
    /// OpenCV's object points, seen from the front, first corner on the left.
    pub corners: Vec<Vector2<f64>>,
    /// Corners where the X-junction fit failed and cornerSubPix's estimate
    /// was kept (zero when the fit is off).
    pub unfitted: usize,
}

/// Sub-pixel corner refinement (OpenCV's cornerSubPix).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Refine {
    /// Half the search window (pixels); `None`: a third of the board's
    /// smallest corner spacing in the image, which measures best on the
    /// synthetic truth.
    pub half_window: Option<i32>,
    pub iterations: i32,
    pub eps: f64,
    /// Refine cornerSubPix's corners further by fitting a model of the
    /// blurred X-junction (see `corner`); measured better on the truth.
    pub model_fit: bool,
}

impl Default for Refine {
    fn default() -> Self {
        Refine {
            half_window: None,
            iterations: 100,
            eps: 1e-4,
            model_fit: true,
        }
    }
}

/// Finds every board of `rig` in a grey frame.
pub fn find_boards(gray: &Mat, rig: &Rig, refine: &Refine) -> Result<Vec<BoardView>> {
    search(gray, rig, refine, None)
}

/// Finds board `board` of `rig` alone: the boards larger than it are
/// searched first and painted out, as `find_boards` does (a larger grid
/// holds a smaller one), the smaller ones not at all.
pub fn find_board_of(
    gray: &Mat,
    rig: &Rig,
    refine: &Refine,
    board: usize,
) -> Result<Option<BoardView>> {
    let views = search(gray, rig, refine, Some(board))?;
    Ok(views.into_iter().find(|v| v.board == board))
}

/// The boards found, largest grid first, each painted out once found;
/// the search ends after board `until` when one is given.
fn search(gray: &Mat, rig: &Rig, refine: &Refine, until: Option<usize>) -> Result<Vec<BoardView>> {
    let mut work = gray.try_clone().map_err(Error::cv("copying a frame"))?;
    let mut order: Vec<usize> = (0..rig.boards.len()).collect();
    order.sort_by_key(|&i| {
        std::cmp::Reverse(rig.boards[i].inner_corners[0] * rig.boards[i].inner_corners[1])
    });
    let mut found = Vec::new();
    for i in order {
        let grid = rig.boards[i].inner_corners;
        if let Some((corners, unfitted)) = find_board(&work, grid, refine)? {
            paint_out(&mut work, &corners, grid)?;
            found.push(BoardView {
                board: i,
                corners,
                unfitted,
            });
        }
        if until == Some(i) {
            break;
        }
    }
    found.sort_by_key(|v| v.board);
    Ok(found)
}

/// Finds one board of `grid` inner corners (columns, rows) and refines its
/// corners to sub-pixel precision; with them, how many corners the
/// X-junction fit could not refine.
fn find_board(
    gray: &Mat,
    grid: [u32; 2],
    refine: &Refine,
) -> Result<Option<(Vec<Vector2<f64>>, usize)>> {
    let size = Size::new(grid[0] as i32, grid[1] as i32);
    let mut pts = Vector::<Point2f>::new();
    let flags = calib3d::CALIB_CB_ADAPTIVE_THRESH
        | calib3d::CALIB_CB_NORMALIZE_IMAGE
        | calib3d::CALIB_CB_FAST_CHECK;
    let ok = calib3d::find_chessboard_corners(gray, size, &mut pts, flags)
        .map_err(Error::cv("searching a chessboard"))?;
    if !ok || pts.len() != (grid[0] * grid[1]) as usize {
        return Ok(None);
    }
    // A refinement window of about a third of the smallest corner spacing.
    let v: Vec<Point2f> = pts.to_vec();
    let spacing = min_spacing(&v, grid);
    let half = refine
        .half_window
        .unwrap_or(((spacing / 3.0).round() as i32).clamp(2, 11));
    imgproc::corner_sub_pix(
        gray,
        &mut pts,
        Size::new(half, half),
        Size::new(-1, -1),
        TermCriteria::new(
            opencv::core::TermCriteria_COUNT + opencv::core::TermCriteria_EPS,
            refine.iterations,
            refine.eps,
        )
        .map_err(Error::cv("corner refinement"))?,
    )
    .map_err(Error::cv("refining chessboard corners"))?;
    let mut corners: Vec<Vector2<f64>> = pts
        .iter()
        .map(|p| Vector2::new(p.x as f64, p.y as f64))
        .collect();
    let mut unfitted = 0;
    if refine.model_fit {
        let view = GrayView {
            data: gray.data_bytes().map_err(Error::cv("reading a frame"))?,
            width: gray.cols() as usize,
            height: gray.rows() as usize,
            stride: gray.step1_def().map_err(Error::cv("reading a frame"))?,
        };
        let fitted = fit_corners(&view, &corners, grid);
        for (c, f) in corners.iter_mut().zip(fitted) {
            match f {
                Some(f) => *c = f,
                None => unfitted += 1,
            }
        }
    }
    Ok(Some((canonical_order(corners, grid), unfitted)))
}

/// Puts the corners in the board's one consistent order: right-handed as
/// seen from the front (a row's direction turned clockwise gives the column
/// direction, image y being down), and the first corner left of the last.
fn canonical_order(mut c: Vec<Vector2<f64>>, grid: [u32; 2]) -> Vec<Vector2<f64>> {
    let (nc, nr) = (grid[0] as usize, grid[1] as usize);
    let x = c[nc - 1] - c[0];
    let y = c[(nr - 1) * nc] - c[0];
    if x.x * y.y - x.y * y.x < 0.0 {
        // Mirrored: reverse the order of the rows.
        let rows: Vec<Vec<_>> = c.chunks(nc).map(|r| r.to_vec()).collect();
        c = rows.into_iter().rev().flatten().collect();
    }
    if c[nc * nr - 1].x < c[0].x {
        c.reverse();
    }
    c
}

/// Each corner refined by the X-junction fit, its grid lines taken from its
/// neighbours and its disc a little under half the distance to them.
/// `None` where the fit failed.
fn fit_corners(img: &GrayView, c: &[Vector2<f64>], grid: [u32; 2]) -> Vec<Option<Vector2<f64>>> {
    let (nc, nr) = (grid[0] as usize, grid[1] as usize);
    // The grid line through corner k, from its neighbours `step` apart in
    // the corner list (one side only at the board's edge), and the mean
    // corner spacing along it.
    let line = |k: usize, step: usize, at_start: bool, at_end: bool| {
        let (a, b) = (
            if at_start { k } else { k - step },
            if at_end { k } else { k + step },
        );
        let d = c[b] - c[a];
        let n = (b - a) / step;
        (d, d.norm() / n as f64)
    };
    (0..c.len())
        .map(|k| {
            let (col, row) = (k % nc, k / nc);
            let (u, su) = line(k, 1, col == 0, col + 1 == nc);
            let (v, sv) = line(k, nc, row == 0, row + 1 == nr);
            let spacing = su.min(sv);
            let radius = (0.45 * spacing).clamp(3.0, 10.0);
            fit_corner(img, c[k], u, v, radius).ok()
        })
        .collect()
}

fn min_spacing(v: &[Point2f], grid: [u32; 2]) -> f64 {
    let nc = grid[0] as usize;
    let mut best = f64::MAX;
    for (i, p) in v.iter().enumerate() {
        for j in [i + 1, i + nc] {
            if (j == i + 1 && (i + 1) % nc == 0) || j >= v.len() {
                continue;
            }
            let d = ((p.x - v[j].x).powi(2) + (p.y - v[j].y).powi(2)).sqrt() as f64;
            best = best.min(d);
        }
    }
    best
}

/// Paints a found board (its grid grown by one and a half squares) white.
fn paint_out(img: &mut Mat, c: &[Vector2<f64>], grid: [u32; 2]) -> Result<()> {
    let (nc, nr) = (grid[0] as usize, grid[1] as usize);
    let corners = [c[0], c[nc - 1], c[nc * nr - 1], c[(nr - 1) * nc]];
    let centre = corners.iter().sum::<Vector2<f64>>() / 4.0;
    let grow = 1.0 + 3.0 / (nc.min(nr) as f64 - 1.0);
    let poly: Vector<Point> = corners
        .iter()
        .map(|p| {
            let q = centre + (p - centre) * grow;
            Point::new(q.x.round() as i32, q.y.round() as i32)
        })
        .collect();
    imgproc::fill_convex_poly(img, &poly, Scalar::all(255.0), imgproc::LINE_8, 0)
        .map_err(Error::cv("masking a found board"))
}
