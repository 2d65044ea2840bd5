//! The simulator: MuJoCo vehicle dynamics, mapped onto the rotating WGS84 Earth, give ideal
//! IMU data; sensor models turn them into low-cost and high-grade IMU pairs, with GNSS and
//! truth, written as vimu sequence folders.
//!
//! Pipeline of one sequence ([`simulate_sequence`]):
//!
//! 1. [`scenario`]: the TOML scenario (route, scenes, origin, sensors, GNSS, seed).
//! 2. [`mjcf`] completes the vehicle model with one mount and site per IMU (lever arm,
//!    mounting rotation, rigid or compliant bracket) and the antenna site.
//! 3. [`car`] / [`multirotor`] step MuJoCo (car 600 Hz, multirotor 1 kHz) along the [`route`] (pure pursuit + PI
//!    speed; rough road after ISO 8608 in [`road`]; engine or rotor vibration).
//! 4. [`sequence`] streams the motion in chunks: each IMU site's poses at every physics step
//!    (a compliant bracket's solved beside MuJoCo by [`mount`]), mapped onto
//!    WGS84 with vimu-core's [`vimu_core::Curvilinear`] frame at the scenario origin, become a
//!    [`vimu_core::SplineTrajectory`] (with overlap between chunks); vimu-core's exact
//!    [`vimu_core::ideal_increments`] (Earth rate, transport rate, normal gravity) gives the
//!    ideal IMU at each site; each sensor's vimu-allan [`vimu_allan::ErrorModel`] (its own
//!    profile, bandwidth and seed) gives the measured IMU; [`gnss`] gives fixes whose quality
//!    follows the scene; truth is the reference IMU's trajectory. Everything goes through
//!    vimu-io's streaming writers, so memory stays constant for any duration.
//!    With a `[lidar]` table, [`lidar`] casts a VLP-16's beams with MuJoCo's ray intersection
//!    at every firing time against the ground and the scene's [`scene`] structures.
//! 5. [`suite`]: the SmartPNT-like suite (Table II durations and scenes), sharding and seeds.
//!
//! Frames: MuJoCo world x north, y west, z up; vimu NED = diag(1, -1, -1) × world, and the
//! same flip turns MuJoCo's forward-left-up body axes into forward-right-down.
//!
//! [`mujoco_run`] is the older fixed-command runner behind `vimu demo`.

pub mod car;
pub mod error;
pub mod gnss;
pub mod lidar;
pub mod mjcf;
pub mod mount;
pub mod mujoco_run;
pub mod multirotor;
mod odometer;
pub mod rig;
pub mod road;
pub mod route;
pub mod scenario;
pub mod scene;
pub mod sequence;
pub mod suite;

pub use error::SimError;
pub use mujoco_run::{MujocoError, SiteImu, SiteImuSample};
pub use scenario::{Scenario, Scene};
pub use sequence::{SequenceSummary, SimContext, simulate_sequence};
pub use suite::{Shard, SuiteEntry, SuitePlan, SuiteRequest, SuiteSpec};

/// A seed for stream `stream` of a run seeded `seed` (SplitMix64 of their combination):
/// every random process (each wheel track, the engine, each sensor, the receiver) draws from
/// its own stream, so adding one never shifts another.
pub fn derive_seed(seed: u64, stream: u64) -> u64 {
    let mut z = seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15).rotate_left(17);
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
