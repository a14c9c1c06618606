//! What the detector looks for and what it finds: the kinds of marker,
//! their expected sizes in the image, and a measured blob.

/// What kind of marker.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Dot,
    Line,
}

/// Expected marker sizes in the image (pixels).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Expected {
    pub dot_radius: f64,
    pub line_length: f64,
    pub line_width: f64,
}

impl Expected {
    pub(super) fn area(&self, kind: Kind) -> f64 {
        match kind {
            Kind::Dot => std::f64::consts::PI * self.dot_radius * self.dot_radius,
            Kind::Line => self.line_length * self.line_width,
        }
    }
}

/// A measured blob.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blob {
    pub kind: Kind,
    /// Intensity-weighted centroid (pixels, OpenCV convention).
    pub x: f64,
    pub y: f64,
    /// Orientation of the major axis (radians, image coordinates).
    pub angle: f64,
    /// Area below the mid threshold (pixels).
    pub area: f64,
    /// Major and minor axis lengths from the second moments (pixels).
    pub major: f64,
    pub minor: f64,
    /// Local white minus the blob's darkest level.
    pub contrast: f64,
    /// The centroid's covariance from the frame's own pixel noise
    /// (`cov_xx`, `cov_xy`, `cov_yy`, px^2): each pixel whose weight is not
    /// clamped moves the centroid by its offset over the total weight.
    pub cov: [f64; 3],
    /// The variance of `angle` from the same noise (rad^2).
    pub angle_var: f64,
}
