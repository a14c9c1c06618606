//! The folders this tool reads and writes, and the names of the files in
//! them: the one module that knows them. A campaign folder
//! (`CampaignDir`: the default layout `tracker synth` writes, or a lab's
//! plain folder of videos), a results folder (`ResultsDir`: what
//! `analyse` and `batch` write into), one run's results (`RunDir`), and a
//! folder of frames (`FrameFolder`).
//! Every other module asks these types for a path; none spells a file
//! name of the layout.

mod campaign;
mod results;
mod sequence;

pub use campaign::{CampaignDir, LogKind, SetupFile};
pub use results::{ResultsDir, RunDir};
pub use sequence::FrameFolder;
