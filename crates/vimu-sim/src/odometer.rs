//! The wheel-speed sensor of the car: samples of the rear axle's speed from its wheels' spin,
//! with the unit's scale factor, white noise and resolution, written to `odometer.csv`.

use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use vimu_io::{OdometerSample, sequence::OdometerWriter};

use crate::SimError;
use crate::scenario::OdometerSpec;

pub(crate) struct OdometerSim {
    spec: OdometerSpec,
    /// The unit's scale factor, drawn once.
    pub scale: f64,
    rng: ChaCha8Rng,
    writer: OdometerWriter,
}

impl OdometerSim {
    pub fn new(spec: OdometerSpec, seed: u64, path: &Path) -> Result<Self, SimError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let z: f64 = StandardNormal.sample(&mut rng);
        Ok(OdometerSim {
            spec,
            scale: spec.scale_factor_sd * z,
            rng,
            writer: OdometerWriter::create(path)?,
        })
    }

    /// One sample at `t` of a true axle speed `v` (m/s).
    pub fn sample(&mut self, t: f64, v: f64) -> Result<(), SimError> {
        let z: f64 = StandardNormal.sample(&mut self.rng);
        let mut u = (1.0 + self.scale) * v + self.spec.noise_m_s * z;
        if self.spec.resolution_m_s > 0.0 {
            u = (u / self.spec.resolution_m_s).round() * self.spec.resolution_m_s;
        }
        self.writer.push(&OdometerSample { t, speed: u })?;
        Ok(())
    }

    pub fn finish(self) -> Result<(), SimError> {
        self.writer.finish()?;
        Ok(())
    }
}
