//! GNSS receiver model: fixes whose solution status and errors follow the scene.
//!
//! Per scene ([`SceneQuality`]) the receiver occupies the solution states fixed / float /
//! single with given shares; it keeps a state for an exponentially distributed dwell (mean
//! `dwell_s`) before drawing a new one, as real receivers hold a fix or a float solution for
//! a while rather than flipping each epoch. Each state's position error is its own
//! first-order Gauss-Markov process per axis (σ and correlation time of the state, scaled by
//! the scene's multipath factor): time-correlated errors, as multipath gives. All processes
//! run all the time, so switching state switches error level without a jump in the
//! underlying noise. Each epoch may be lost with `dropout_prob` (urban, trees, under decks);
//! in a tunnel there is no fix at all. After an outage longer than 5 s the receiver cannot
//! report fixed for `reconverge_s` (ambiguities re-converge). The reported standard
//! deviations are the state's σ times a log-normal factor (σ_ln 0.25), i.e. honest on average
//! but not epoch by epoch, as receivers report.

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use vimu_io::GnssStatus;

/// What the antenna sees along a stretch of route; decides GNSS quality there.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Scene {
    /// Open sky: RTK fixed, centimetre errors.
    OpenSky,
    /// Urban canyon: float/single solutions, multipath, dropouts.
    Urban,
    /// Street trees: float with decimetre errors, frequent fix loss.
    Trees,
    /// Under and on elevated roads: float, multipath and short outages under the decks.
    Elevated,
    /// Tunnel: no GNSS at all.
    Tunnel,
}

vimu_core::choices!(Scene {
    OpenSky => "open_sky",
    Urban => "urban",
    Trees => "trees",
    Elevated => "elevated",
    Tunnel => "tunnel",
});

/// GNSS quality in one scene. σ are 1σ per horizontal axis and vertical, m.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneQuality {
    /// Shares of fixed, float and single solutions (normalized).
    pub share_fixed_float_single: [f64; 3],
    /// Mean time the receiver keeps a solution state, s.
    pub dwell_s: f64,
    /// Probability that an epoch has no solution.
    pub dropout_prob: f64,
    /// Multiplies every state's σ (multipath severity).
    pub error_scale: f64,
    /// Time a fixed solution needs after an outage, s.
    pub reconverge_s: f64,
}

impl SceneQuality {
    pub fn check(&self) -> Result<(), String> {
        let s = self.share_fixed_float_single;
        if s.iter().any(|x| !x.is_finite() || *x < 0.0) || s.iter().sum::<f64>() <= 0.0 {
            return Err("share_fixed_float_single must be >= 0 with a positive sum".into());
        }
        if !(self.dwell_s.is_finite() && self.dwell_s > 0.0) {
            return Err("dwell_s must be > 0".into());
        }
        if !(0.0..=1.0).contains(&self.dropout_prob) {
            return Err("dropout_prob must be within 0..1".into());
        }
        if !(self.error_scale.is_finite() && self.error_scale > 0.0) {
            return Err("error_scale must be > 0".into());
        }
        if !(self.reconverge_s.is_finite() && self.reconverge_s >= 0.0) {
            return Err("reconverge_s must be >= 0".into());
        }
        Ok(())
    }

    /// Built-in figures, from typical automotive RTK receivers in these environments.
    pub fn builtin(scene: Scene) -> Option<SceneQuality> {
        let q = |share, dwell_s, dropout_prob, error_scale, reconverge_s| SceneQuality {
            share_fixed_float_single: share,
            dwell_s,
            dropout_prob,
            error_scale,
            reconverge_s,
        };
        Some(match scene {
            Scene::OpenSky => q([1.0, 0.0, 0.0], 60.0, 0.0, 1.0, 20.0),
            Scene::Trees => q([0.35, 0.6, 0.05], 15.0, 0.03, 1.0, 30.0),
            Scene::Urban => q([0.15, 0.5, 0.35], 20.0, 0.06, 1.5, 40.0),
            Scene::Elevated => q([0.2, 0.6, 0.2], 10.0, 0.12, 1.3, 40.0),
            Scene::Tunnel => return None,
        })
    }
}

/// Error σ (horizontal, vertical, m), correlation time (s) and velocity σ (m/s) of a state.
fn state_errors(st: usize) -> (f64, f64, f64, f64) {
    match st {
        0 => (0.008, 0.015, 30.0, 0.01),
        1 => (0.25, 0.45, 15.0, 0.04),
        _ => (1.2, 2.5, 25.0, 0.12),
    }
}

const STATUS: [GnssStatus; 3] = [GnssStatus::Fixed, GnssStatus::Float, GnssStatus::Single];
const SATS: [(u32, u32); 3] = [(24, 32), (14, 24), (6, 14)];

/// A simulated receiver; call [`Receiver::epoch`] at each fix time in order.
pub struct Receiver {
    rng: ChaCha8Rng,
    dt: f64,
    /// Gauss-Markov states per solution state, NED, m.
    err: [Vector3<f64>; 3],
    state: usize,
    dwell_left: f64,
    last_fix_t: Option<f64>,
    no_fixed_until: f64,
    last_scene: Option<Scene>,
    overrides: std::collections::BTreeMap<Scene, SceneQuality>,
}

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

impl Receiver {
    pub fn new(rate_hz: f64, seed: u64, overrides: std::collections::BTreeMap<Scene, SceneQuality>) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let err = std::array::from_fn(|st| {
            let (h, v, _, _) = state_errors(st);
            Vector3::new(h * normal(&mut rng), h * normal(&mut rng), v * normal(&mut rng))
        });
        Receiver {
            rng,
            dt: 1.0 / rate_hz,
            err,
            state: 0,
            dwell_left: 0.0,
            last_fix_t: None,
            no_fixed_until: f64::NEG_INFINITY,
            last_scene: None,
            overrides,
        }
    }

    fn quality(&self, scene: Scene) -> Option<SceneQuality> {
        match scene {
            Scene::Tunnel => None,
            s => self
                .overrides
                .get(&s)
                .copied()
                .or_else(|| SceneQuality::builtin(s)),
        }
    }

    /// One epoch at time t with the antenna's true position (geodetic, via `to_geodetic` of
    /// NED offsets) and velocity; `None` when the receiver has no solution.
    pub fn epoch(
        &mut self,
        t: f64,
        scene: Scene,
        antenna_ned: Vector3<f64>,
        antenna_vel_ned: Vector3<f64>,
        frame: &vimu_core::Curvilinear,
        with_velocity: bool,
    ) -> Option<vimu_io::GnssFix> {
        // Advance every error process by one epoch (they run through outages as well).
        for st in 0..3 {
            let (h, v, tau, _) = state_errors(st);
            let phi = (-self.dt / tau).exp();
            let q = (1.0 - phi * phi).sqrt();
            for (i, sd) in [h, h, v].into_iter().enumerate() {
                self.err[st][i] = phi * self.err[st][i] + sd * q * normal(&mut self.rng);
            }
        }
        let q = self.quality(scene)?;
        // A new scene redraws the solution state at once (a canyon does not wait for the
        // open-sky dwell to end).
        if self.last_scene != Some(scene) {
            self.last_scene = Some(scene);
            self.dwell_left = 0.0;
        }
        if self.rng.random::<f64>() < q.dropout_prob {
            return None;
        }
        if let Some(last) = self.last_fix_t
            && t - last > 5.0
        {
            self.no_fixed_until = t + q.reconverge_s;
            self.dwell_left = 0.0;
        }
        self.last_fix_t = Some(t);
        self.dwell_left -= self.dt;
        if self.dwell_left <= 0.0 {
            let sh = q.share_fixed_float_single;
            let total: f64 = sh.iter().sum();
            let u = self.rng.random::<f64>() * total;
            self.state = if u < sh[0] {
                0
            } else if u < sh[0] + sh[1] {
                1
            } else {
                2
            };
            let e: f64 = self.rng.random::<f64>();
            self.dwell_left = -q.dwell_s * (1.0 - e).ln();
        }
        let state = if self.state == 0 && t < self.no_fixed_until {
            1
        } else {
            self.state
        };
        let (h, v, _, vsd) = state_errors(state);
        let k = q.error_scale;
        let pos = frame.to_geodetic(&(antenna_ned + self.err[state] * k));
        let f = (0.25 * normal(&mut self.rng)).exp();
        let (lo, hi) = SATS[state];
        let num_sats = self.rng.random_range(lo..=hi);
        let vel = antenna_vel_ned
            + Vector3::new(
                normal(&mut self.rng),
                normal(&mut self.rng),
                1.5 * normal(&mut self.rng),
            ) * (vsd * k);
        Some(vimu_io::GnssFix {
            t,
            lat: pos.lat,
            lon: pos.lon,
            h: pos.h,
            std_ned: Vector3::new(h, h, v) * (k * f),
            status: STATUS[state],
            num_sats,
            vel_ned: with_velocity.then_some(vel),
            std_vel: with_velocity.then_some(Vector3::new(vsd, vsd, 1.5 * vsd) * (k * f)),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vimu_core::{Curvilinear, Geodetic};

    #[test]
    fn long_run_shares_dwell_and_error_levels_follow_the_scene() {
        let q = SceneQuality {
            share_fixed_float_single: [0.1, 0.6, 0.3],
            dwell_s: 4.0,
            dropout_prob: 0.05,
            error_scale: 1.0,
            reconverge_s: 0.0,
        };
        let mut rx = Receiver::new(1.0, 3, [(Scene::Urban, q)].into_iter().collect());
        let frame = Curvilinear::new(Geodetic::from_degrees(30.0, 114.0, 10.0));
        let n = 40_000;
        let mut count = [0usize; 3];
        let mut lost = 0;
        let mut switches = 0;
        let mut last = None;
        let mut err2 = [0.0; 3];
        for k in 0..n {
            match rx.epoch(
                k as f64,
                Scene::Urban,
                Vector3::zeros(),
                Vector3::zeros(),
                &frame,
                false,
            ) {
                None => lost += 1,
                Some(f) => {
                    let i = STATUS.iter().position(|s| *s == f.status).unwrap();
                    count[i] += 1;
                    if last.is_some_and(|l| l != i) {
                        switches += 1;
                    }
                    last = Some(i);
                    let e = frame.from_geodetic(&Geodetic::new(f.lat, f.lon, f.h));
                    err2[i] += e.x * e.x;
                }
            }
        }
        let got = n - lost;
        eprintln!("{count:?} lost {lost} switches {switches}");
        for i in 0..3 {
            let share = count[i] as f64 / got as f64;
            assert!(
                (share - q.share_fixed_float_single[i]).abs() < 0.03,
                "state {i}: {share}"
            );
            let rms = (err2[i] / count[i] as f64).sqrt();
            let want = state_errors(i).0;
            assert!((rms / want - 1.0).abs() < 0.15, "state {i}: rms {rms} vs {want}");
        }
        assert!((lost as f64 / n as f64 - 0.05).abs() < 0.01);
        // A redraw at the first epoch past an exponential dwell of mean 4 s: every
        // 1 / (1 - e^{-1/4}) = 4.52 epochs; 1 - Σ share² of redraws change the state.
        let expect = got as f64 * (1.0 - (-0.25f64).exp()) * (1.0 - 0.01 - 0.36 - 0.09);
        assert!(
            (switches as f64 / expect - 1.0).abs() < 0.1,
            "{switches} vs {expect}"
        );
        assert!(
            rx.epoch(
                0.0,
                Scene::Tunnel,
                Vector3::zeros(),
                Vector3::zeros(),
                &frame,
                false
            )
            .is_none()
        );
    }
}
