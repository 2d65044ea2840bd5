//! Print one channel's Allan curve next to its fitted model (development aid).
//! `cargo run -p vimu-allan --example allan_peek -- FILE CHANNEL_INDEX`
use vimu_allan::{AllanOptions, CsvLayout, FitOptions, analyze, read_imu_csv};
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).ok_or("usage: allan_peek FILE CHANNEL_INDEX")?;
    let ch: usize = args.get(2).map_or(Ok(0), |s| s.parse())?;
    let t = read_imu_csv(path, &CsvLayout::default())?;
    let a = analyze(&t, &AllanOptions::default(), &FitOptions::default())?;
    let c = a.channels.get(ch).ok_or("channel index 0..6")?;
    println!("tau_s adev model ratio edf alpha slope");
    for p in &c.curve.points {
        let m = c.fit.adev(p.tau);
        println!(
            "{:10.3} {:.4e} {:.4e} {:.3} {:9.1} {:2}",
            p.tau,
            p.adev,
            m,
            p.adev / m,
            p.edf,
            p.alpha
        );
    }
    Ok(())
}
