//! Dark connected components of a window: runs of pixels below a
//! threshold, joined by union-find over runs, with their bounding boxes.

use super::frame::{Gray, Window};

/// A dark connected component in a window: its runs of pixels (row,
/// first column, one past the last; frame coordinates), its bounding box
/// and pixel count.
pub(super) struct Component {
    pub(super) runs: Vec<(usize, usize, usize)>,
    pub(super) pixels: usize,
    /// Bounding box, inclusive (frame coordinates).
    pub(super) x_min: usize,
    pub(super) x_max: usize,
    pub(super) y_min: usize,
    pub(super) y_max: usize,
    pub(super) touches_border: bool,
}

/// Dark components (below `thr`) in a window, 8-connected: each row's
/// runs of dark pixels, joined to the runs they touch in the row above
/// (union-find over runs). In the order of their first pixel, row-major.
pub(super) fn components(
    img: &Gray,
    win: Window,
    thr: u8,
    (runs, parent): (&mut Vec<(usize, usize, usize)>, &mut Vec<usize>),
) -> Vec<Component> {
    let Window { x0, y0, x1, y1 } = win;
    runs.clear();
    parent.clear();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    // Runs of the row above: indices into `runs`.
    let mut above = 0..0;
    for y in y0..y1 {
        let first = runs.len();
        let line = img.row(y, x0, x1);
        let mut i = 0;
        while let Some(p) = line[i..].iter().position(|&v| v < thr) {
            let start = i + p;
            i = line[start..]
                .iter()
                .position(|&v| v >= thr)
                .map_or(line.len(), |q| start + q);
            let (s, x) = (x0 + start, x0 + i);
            let me = runs.len();
            runs.push((y, s, x));
            parent.push(me);
            // Runs above within one column of this one (8-connected);
            // those ending left of it cannot touch later runs either.
            while above.start < above.end && runs[above.start].2 < s {
                above.start += 1;
            }
            for k in above.clone() {
                if runs[k].1 > x {
                    break;
                }
                let (a, b) = (root(parent, k), root(parent, me));
                // The older run stays the root: the component's first.
                parent[a.max(b)] = a.min(b);
            }
        }
        above = first..runs.len();
    }
    // Roots are each component's first run, so the components come out
    // in the order of their first pixel.
    let mut index = vec![usize::MAX; runs.len()];
    let mut out: Vec<Component> = Vec::new();
    for (k, &(y, s, e)) in runs.iter().enumerate() {
        let r = root(parent, k);
        if index[r] == usize::MAX {
            index[r] = out.len();
            out.push(Component {
                runs: Vec::new(),
                pixels: 0,
                x_min: s,
                x_max: e - 1,
                y_min: y,
                y_max: y,
                touches_border: false,
            });
        }
        let c = &mut out[index[r]];
        c.runs.push((y, s, e));
        c.pixels += e - s;
        c.x_min = c.x_min.min(s);
        c.x_max = c.x_max.max(e - 1);
        c.y_max = y;
        c.touches_border |= y == y0 || y + 1 == y1 || s == x0 || e == x1;
    }
    out
}
