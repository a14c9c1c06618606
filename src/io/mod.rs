//! Files in and out: output files written atomically (`files`), sets of
//! them staged and put in place whole (`staged`), who writes into a
//! results folder at once (`lock`), tables as
//! Parquet and CSV twins (`table`), input files read once with their content hashes (`hash`), each
//! input with where it came from (`loaded`), provenance (`provenance`), video output (`video`), small
//! numeric helpers (`numbers`).

mod files;
mod hash;
mod loaded;
mod lock;
mod numbers;
mod provenance;
mod staged;
mod table;
mod video;

pub use files::{
    check_output_folder, is_hidden, not_a_file, present, remove_orphans, stored_path, write_atomic,
    write_bytes, write_json, write_png, NotAFile,
};
pub use hash::{hash_of, hash_reads, INPUT_MAX};
pub use loaded::{read_input, read_input_text, Loaded, Opened, Origin};
pub use lock::{hold_run_folder, FolderLock, RunLock, Turn};
pub use numbers::{distinct, fnv1a, nan, nan_if_null};
pub use provenance::{utc_now, CalibrationRef, Input, Provenance, VERSION};
pub use staged::{StagedDir, StagedFiles};
pub use table::{
    column_doc, f64_column, f64_column_or_nan, read_csv, read_table, str_column, write_csv,
    write_table, write_table_as, ColumnDoc,
};
pub use video::{Pixels, VideoFormat, VideoSink};
