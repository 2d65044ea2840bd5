//! `vimu-ml info`: which libtorch the process loaded and whether it sees a CUDA device. The GPU
//! script runs it first, so that a node without a usable GPU stops before any work.

use anyhow::Result;
use vimu_model::config::parse_device;

#[derive(clap::Args)]
pub struct Args {
    /// cpu, cuda or auto: the device the next commands will ask for (`cuda` fails here when
    /// none is usable, naming why).
    #[arg(long, default_value = "auto")]
    device: String,
}

pub fn run(a: Args) -> Result<()> {
    let dir = vimu_model::cuda::libtorch_dir();
    println!(
        "libtorch: {} ({})",
        vimu_model::cuda::libtorch_version().unwrap_or_else(|| "version unknown".into()),
        dir.map_or("folder unknown".into(), |d| d.display().to_string())
    );
    match vimu_model::cuda::load() {
        Ok(()) => println!("CUDA backend: loaded"),
        Err(why) => println!("CUDA backend: not loaded: {why}"),
    }
    println!(
        "CUDA devices: {}, cuDNN: {}",
        tch::Cuda::device_count(),
        if tch::Cuda::cudnn_is_available() {
            "yes"
        } else {
            "no"
        }
    );
    let device = parse_device(&a.device)?;
    println!("device: {device:?}");
    Ok(())
}
