//! Finding the plate markers in a grey frame: dark blobs on the plates'
//! white faces, measured to sub-pixel precision. Dots are round blobs of the
//! expected size, lines thin elongated blobs of the expected length;
//! everything else dark (rolls, beam, cables, plate edges, chessboard
//! squares) is rejected by shape. Per frame only small windows around the
//! predicted positions are examined; the whole frame is searched only to
//! acquire or re-acquire markers.

mod blob;
mod classify;
mod components;
mod frame;
mod levels;
mod measure;
mod search;

pub use blob::{Blob, Expected, Kind};
pub use frame::Gray;
pub use search::{candidates, find_all, find_near, Candidate, Scratch};
