//! Studies: scenario files, the pipeline that runs them, the folders a run
//! writes, sweeps, expectations, replays, and the bench trials of the design
//! tools.

pub(crate) mod compare;
pub mod expect;
pub mod grid_trials;
pub mod layout_comparison;
pub mod pipeline;
pub mod prediction;
pub(crate) mod recording;
pub mod replay;
pub mod run_folder;
pub mod scenario;
pub mod shards;
pub(crate) mod show;
pub mod staging;
pub mod sweep;

pub use show::{Progress, Show, Silent, warn_all};
