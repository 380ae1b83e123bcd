//! One module per command: its arguments and the call into the library.

pub(crate) mod characterise;
pub(crate) mod correct;
pub(crate) mod design_rig;
pub(crate) mod identifiability;
pub(crate) mod import;
pub(crate) mod iso9283;
pub(crate) mod merge;
pub(crate) mod plan_poses;
pub(crate) mod predict;
pub(crate) mod replay;
pub(crate) mod run;
