//! Road roughness after ISO 8608, generated lazily along a wheel track in constant memory.
//!
//! ISO 8608 gives the one-sided displacement PSD `G_d(n) = G_d(n0) (n / n0)^-2` with
//! n0 = 0.1 cycle/m and `G_d(n0)` = 16, 64, 256, 1024, 4096 × 10⁻⁶ m³ for classes A to E
//! (geometric class means). An `n^-2` spectrum is a random walk in distance: `dz/ds = w(s)`
//! with white `w` of two-sided density `S_w = 2π² G_d(n0) n0²`. It is generated on a 5 cm grid
//! as `z_{k+1} = φ z_k + sqrt(S_w Δs) ε_k` with φ = exp(-Δs / L), which flattens the
//! spectrum below 1/(2π L). The car composes each wheel track from a common profile
//! (L = 200 m, below which the route's own elevation takes over) and a track-own one
//! (L = 3 m), each at half the density, so left and right are coherent at long wavelengths
//! (a road does not roll the car by degrees) and independent at short ones. The grid is
//! then smoothed by two cascaded first-order low-passes in distance (length constant
//! 0.12 m each, −3 dB near 0.9 m wavelength together): a tire's contact patch envelopes the
//! short waves, and a point contact on the raw profile would hammer the wheel with slope
//! jumps no real tire feels. Between grid points the profile is a Catmull-Rom cubic, so its
//! slope is continuous.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::collections::VecDeque;

const DS: f64 = 0.05;
/// Tire envelope: length constant of each of the two smoothing stages, m.
const ENVELOPE: f64 = 0.12;
/// How far behind the newest query the profile is kept (rear wheels look back a wheelbase).
const KEEP_BEHIND: f64 = 20.0;

/// ISO 8608 `G_d(n0)` of a road class, m³.
pub fn iso8608_gd0(class: char) -> f64 {
    let k = (class.to_ascii_uppercase() as u8).saturating_sub(b'A').min(4) as i32;
    16e-6 * 4f64.powi(k)
}

/// One wheel track's height profile, a function of distance along the track.
#[derive(Clone, Debug)]
pub struct RoadProfile {
    rng: ChaCha8Rng,
    phi: f64,
    step_sd: f64,
    /// Raw AR state and the two smoothing stages.
    raw: f64,
    y1: f64,
    /// Heights at s = first_s + i DS.
    buf: VecDeque<f64>,
    first_s: f64,
}

impl RoadProfile {
    /// A profile of ISO 8608 class `class` whose heights decorrelate over `corr_len` m.
    pub fn new(class: char, corr_len: f64, seed: u64) -> Self {
        let n0 = 0.1;
        let sw = 2.0 * std::f64::consts::PI.powi(2) * iso8608_gd0(class) * n0 * n0;
        let phi = (-DS / corr_len).exp();
        // Start from the stationary distribution; the extra factor keeps the increment
        // density at S_w while the AR(1) leak holds the variance finite.
        let step_sd = (sw * DS).sqrt();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let sd0 = step_sd / (1.0 - phi * phi).sqrt();
        let z0: f64 = StandardNormal.sample(&mut rng);
        let mut buf = VecDeque::new();
        // The first stretch is ramped in from zero over 10 m so that the car starts level.
        buf.push_back(z0 * sd0);
        RoadProfile {
            rng,
            phi,
            step_sd,
            raw: z0 * sd0,
            y1: z0 * sd0,
            buf,
            first_s: -KEEP_BEHIND,
        }
    }

    /// Height (m) and slope (dz/ds) at distance s. Queries may go back at most 20 m behind
    /// the largest distance asked so far; older parts are forgotten.
    pub fn at(&mut self, s: f64) -> (f64, f64) {
        let s = s.max(self.first_s);
        let idx = ((s - self.first_s) / DS).floor() as usize;
        let a = DS / ENVELOPE;
        while self.buf.len() < idx + 3 {
            let e: f64 = StandardNormal.sample(&mut self.rng);
            self.raw = self.phi * self.raw + self.step_sd * e;
            self.y1 += a * (self.raw - self.y1);
            let last = *self.buf.back().expect("never empty");
            self.buf.push_back(last + a * (self.y1 - last));
        }
        // Forget what lies more than KEEP_BEHIND before this query.
        let drop = (idx as f64 - KEEP_BEHIND / DS).floor();
        if drop > 0.0 {
            for _ in 0..drop as usize {
                self.buf.pop_front();
            }
            self.first_s += drop * DS;
        }
        let idx = ((s - self.first_s) / DS).floor().max(1.0) as usize;
        let u = ((s - self.first_s) / DS - idx as f64).clamp(0.0, 1.0);
        let (p0, p1, p2, p3) = (
            self.buf[idx - 1],
            self.buf[idx],
            self.buf[idx + 1],
            self.buf[idx + 2],
        );
        // Catmull-Rom: value and derivative in u.
        let c1 = 0.5 * (p2 - p0);
        let c2 = p0 - 2.5 * p1 + 2.0 * p2 - 0.5 * p3;
        let c3 = 0.5 * (p3 - p0) + 1.5 * (p1 - p2);
        let z = p1 + u * (c1 + u * (c2 + u * c3));
        let dz = (c1 + u * (2.0 * c2 + 3.0 * u * c3)) / DS;
        // Ramp the roughness in over the first 10 m of travel.
        let w = ((s + 0.0) / 10.0).clamp(0.0, 1.0);
        let dw = if (0.0..10.0).contains(&s) { 0.1 } else { 0.0 };
        (w * z, w * dz + dw * z)
    }

    /// Elements held (for the constant-memory test).
    pub fn held(&self) -> usize {
        self.buf.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn increments_follow_the_iso_class_density_and_memory_stays_bounded() {
        // For an n^-2 spectrum the height difference over a lag L has variance S_w L with
        // S_w = 2π² G_d(n0) n0². The envelope filter (kernel Gamma(2, ℓ)) shortens the lag by
        // E|X - Y| = 1.5 ℓ, the AR leak scales it by about 1 - L / (2 L_c).
        let mut r = RoadProfile::new('C', 200.0, 9);
        let lag = 10.0;
        let mut acc = 0.0;
        let n = 20_000;
        for k in 0..n {
            let s = 20.0 + k as f64 * 2.0;
            let d = r.at(s + lag).0 - r.at(s).0;
            acc += d * d;
        }
        let var = acc / n as f64;
        let expect = 2.0
            * std::f64::consts::PI.powi(2)
            * iso8608_gd0('C')
            * 0.01
            * (lag - 1.5 * ENVELOPE)
            * (1.0 - lag / 400.0);
        assert!(
            (var / expect - 1.0).abs() < 0.07,
            "var {var:e}, expect {expect:e}"
        );
        assert!(r.held() < (2.0 * KEEP_BEHIND / DS) as usize + 10, "{}", r.held());
        // Same seed, same road.
        let mut a = RoadProfile::new('B', 200.0, 3);
        let mut b = RoadProfile::new('B', 200.0, 3);
        assert_eq!(a.at(123.4), b.at(123.4));
        assert_ne!(RoadProfile::new('B', 200.0, 4).at(123.4), b.at(123.4));
    }
}
