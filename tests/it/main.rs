//! The integration tests, one module per subject, in one binary: Rapier (and,
//! with the default features, the Rerun SDK) are linked once, not per file.
//! Shared fixtures live in `fixtures`.

mod fixtures;

mod alignment;
mod approach;
mod assets;
mod attachments;
mod bench_closed_loop;
mod bench_compliance;
mod bench_ideal;
mod bench_moves;
mod bench_sensors;
mod bench_seven;
mod calibrated_rig;
mod characterise;
mod cli;
mod cluster;
mod correct;
mod documented;
mod ekf;
mod elastic;
mod export;
mod gauge;
mod hostile;
mod hostile_logs;
mod hostile_signals;
mod hostile_urdf;
mod identifiability;
mod identify;
mod ik;
mod import_seven;
mod iso9283;
mod kinematics;
mod layers;
mod layout;
mod mcap;
mod mcap_bench;
mod n_joints;
mod on_the_way;
mod picture;
mod plan;
mod predict;
mod predict_bench;
mod properties;
mod reach;
mod realdata;
mod realism;
mod register;
mod registered_urdf;
mod report;
mod ros2;
mod run;
mod scenario;
mod selection;
mod serial;
mod staging;
mod tracker;
mod urdf;
mod urdf_options;
#[cfg(feature = "viz")]
mod viz;
