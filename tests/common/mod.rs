//! Helpers shared by the integration tests.
#![allow(dead_code)]

use opencv::prelude::MatTraitConst;
use std::path::PathBuf;

/// A fresh, empty folder for one test.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tracker-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Wraps an 8-bit grey frame in an OpenCV matrix.
pub fn mat(img: &[u8], w: usize, h: usize) -> opencv::core::Mat {
    opencv::core::Mat::new_rows_cols_with_data(h as i32, w as i32, img)
        .unwrap()
        .try_clone()
        .unwrap()
}
