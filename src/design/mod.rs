//! Design tools: rig layouts and pose grids, chosen from the model alone.

pub mod layout;
pub mod plan;
