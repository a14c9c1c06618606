//! `tracker batch` and `tracker merge`: the per-run pipeline run over a
//! whole campaign in parallel, resumably (a manifest of content hashes per
//! run, written last), shardable over machines, and merged into the
//! campaign's table, figures and report. Batch only schedules, resumes and
//! merges; the work of a run is `pipeline::process_run`.

mod campaign;

pub use campaign::{
    campaign_calibration, compliance_jobs, discover, layout, merge, run_campaign, run_compliance,
    shard_jobs, table_lists, voltage_log_beside, CampaignOptions, CampaignOutcome, ComplianceSetup,
    Job, Layout, Merged, OutLock, Shard,
};
