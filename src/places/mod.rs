//! The folders this tool reads and writes, and the names of the files in
//! them: the one module that knows them. A campaign folder
//! (`CampaignDir`: the default layout `tracker synth` writes, or a lab's
//! plain folder of videos), a results folder (`ResultsDir`: what
//! `analyse` and `batch` write into), and one run's results (`RunDir`).
//! Every other module asks these types for a path; none spells a file
//! name of the layout.

mod campaign;
mod results;

pub use campaign::{CampaignDir, LogKind, SetupFile};
pub use results::{ResultsDir, RunDir};
