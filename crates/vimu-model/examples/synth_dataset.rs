//! Writes a synthetic paired data set (see `vimu_model::synthetic`) for experiments until the
//! MuJoCo simulator's `vimu simulate` is available:
//!
//! `cargo run --release -p vimu-model --example synth_dataset -- OUT SECONDS TRAIN VAL TEST SEED`

use std::path::PathBuf;

use vimu_model::synthetic::{SynthSpec, write_dataset};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    if a.len() != 6 {
        return Err("usage: synth_dataset OUT SECONDS TRAIN VAL TEST SEED".into());
    }
    let out = PathBuf::from(&a[0]);
    let seconds: f64 = a[1].parse()?;
    let (train, val, test): (usize, usize, usize) = (a[2].parse()?, a[3].parse()?, a[4].parse()?);
    let seed: u64 = a[5].parse()?;
    let profiles = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/profiles");
    let spec = SynthSpec::paper_pair(&profiles, seconds)?;
    write_dataset(&out, &spec, train, val, test, seed)?;
    println!(
        "wrote {train} train, {val} val, {test} test sequences of {seconds} s to {}",
        out.display()
    );
    Ok(())
}
