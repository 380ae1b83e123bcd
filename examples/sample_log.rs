//! Writes a sample log for independent readers (`tools/check_mcap.py`):
//! a model-generated 12-pose run of the isotropic rig with truth channels.
//!
//! `cargo run --no-default-features --example sample_log -- OUT.mcap`

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use wirecal::log::{Origin, Recorder, RunMetadata, asset_sources, record_model_run};
use wirecal::model::poses;
use wirecal::truth::{self, Perturbation};

fn write(out: &Path) -> wirecal::Result<()> {
    let (robot, rig) = asset_sources("doghi", "isotropic")?;
    let meta = RunMetadata::new(Origin::Bench, &robot, &rig, 6, 100.0);
    let mut rec = Recorder::create(out, &meta, true)?;
    let model = rec.model().clone();
    let x = truth::draw(&model, &Perturbation::DEFAULT, 1);
    rec.truth_params(&x)?;
    let set = poses::uniform(&model.rig().workspace, 12, 1);
    record_model_run(&mut rec, &x, &model.rig().home, &set, (0.5, 0.5, 100.0))?;
    rec.finish()?;
    Ok(())
}

fn main() -> ExitCode {
    let Some(out) = std::env::args_os().nth(1).map(PathBuf::from) else {
        eprintln!("usage: sample_log OUT.mcap");
        return ExitCode::FAILURE;
    };
    match write(&out) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("sample_log: {e}");
            ExitCode::FAILURE
        }
    }
}
