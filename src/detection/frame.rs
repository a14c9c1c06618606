//! A grey frame borrowed in place, and windows of it.

/// A borrowed 8-bit grey frame, row-major, one byte per pixel.
#[derive(Clone, Copy)]
pub struct Gray<'a> {
    pub w: usize,
    pub h: usize,
    pub px: &'a [u8],
}

impl Gray<'_> {
    #[inline]
    pub fn at(&self, x: usize, y: usize) -> u8 {
        self.px[y * self.w + x]
    }

    /// Row `y`'s pixels from column `x0` to `x1` (exclusive).
    #[inline]
    pub(super) fn row(&self, y: usize, x0: usize, x1: usize) -> &[u8] {
        &self.px[y * self.w + x0..y * self.w + x1]
    }
}

/// A window of a frame: columns `x0..x1`, rows `y0..y1`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Window {
    pub(super) x0: usize,
    pub(super) y0: usize,
    pub(super) x1: usize,
    pub(super) y1: usize,
}
