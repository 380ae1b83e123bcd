//! Studies: scenario files, the pipeline that runs them, sweeps, expectations,
//! replays, and the bench trials of the design tools.

pub mod compare;
pub mod expect;
pub mod grid_trials;
pub mod pipeline;
pub mod prediction;
pub mod replay;
pub mod rig_comparison;
pub mod scenario;
pub mod shards;
pub mod sweep;
