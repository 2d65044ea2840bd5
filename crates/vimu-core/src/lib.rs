//! The inertial core of vimu: SI units throughout (rad, rad/s, m/s², m, s).
//!
//! Frames: navigation frame NED, body frame forward-right-down, Earth frame ECEF, geodetic
//! coordinates on WGS84. Attitude is body-to-navigation (see [`attitude`] for the exact
//! quaternion and Euler conventions).
//!
//! * [`earth`]: WGS84 constants, normal gravity, radii, Earth and transport rate,
//!   geodetic/ECEF/NED/ENU conversions and local tangent-plane offsets.
//! * [`curvilinear`]: the curvilinear frame around an origin in which the trajectories (and
//!   the simulator's local metres) are exact geodetic paths.
//! * [`attitude`]: quaternion, DCM, yaw-pitch-roll, rotation vector, SO(3) right Jacobian,
//!   angle wrapping.
//! * [`imu`]: rate and increment samples and series.
//! * [`mech`]: the two-sample strapdown mechanization (KF-GINS class) and [`NavState`].
//! * [`align`]: static coarse alignment (levelling + gyrocompassing, TRIAD) and heading from
//!   GNSS velocity.
//! * [`traj`]: the [`Trajectory`] trait and exact ideal IMU increments from it (quadrature);
//!   analytic and spline (dense-sample) trajectories in its submodules, re-exported there.
//!
//! ## Typical use: truth trajectory → ideal IMU → mechanization
//!
//! ```
//! use vimu_core::{AnalyticTrajectory, Mechanizer, Quadrature, Trajectory, ideal_increments, uniform_times};
//! use vimu_core::earth::geodetic_to_ecef;
//!
//! let truth = AnalyticTrajectory { start: -1.0, ..AnalyticTrajectory::test_drive() };
//! let dt = 0.005; // 200 Hz
//! // One interval before t = 0 primes the coning/sculling memory of the first step.
//! let times = uniform_times(-dt, dt, 2001).unwrap();
//! let incs = ideal_increments(&truth, &times, Quadrature::default()).unwrap();
//! let mut ins = Mechanizer::with_previous_increment(truth.state(0.0).unwrap().nav_state(), incs[0]);
//! for inc in &incs[1..] {
//!     ins.update(inc).unwrap();
//! }
//! let end = truth.state(10.0).unwrap();
//! let err = (geodetic_to_ecef(&ins.state().pos) - geodetic_to_ecef(&end.pos)).norm();
//! assert!(err < 1e-6, "{err} m after 10 s");
//! ```
//!
//! ## Measured accuracy (ideal IMU → mechanization, no aiding)
//!
//! From `cargo test -p vimu-core --lib -- --nocapture` (numbers printed by the tests, which
//! assert bounds around them); also in `docs/benchmarks.md`:
//!
//! | case | max position | max velocity | max attitude |
//! |---|---|---|---|
//! | 600 s test drive (turns, ±20 m hills, roll/pitch oscillation), 200 Hz | 3.5e-6 m | 1.7e-8 m/s | 2.4e-9 deg |
//! | same with KF-GINS's first-order velocity rotation term only | 8.3e-3 m | 3.0e-5 m/s | 6.8e-9 deg |
//! | 60 s through a 1 kHz spline of the same drive, 200 Hz | 1.7e-6 m | 1.5e-8 m/s | 3.0e-9 deg |
//! | 300 s meridian cruise at 30 m/s, 100 Hz | 3.4e-9 m | 5.7e-12 m/s | 1.1e-14 deg |
//! | 1 h stationary at 30° latitude, 200 Hz (vertical channel grows rounding) | 2.1e-5 m | 3.9e-8 m/s | — |
//!
//! For scale: a 0.01 deg/h gyro bias tilts 4.8e-8 rad and a 25 µg accelerometer bias gives
//! 2.5e-4 m/s²; the algorithmic errors above sit orders of magnitude below both.

/// Standard gravity, m/s²: the "g" of accelerometer units (mg, µg, g-sensitivity), not the
/// local gravity of the navigation equations ([`earth`]).
pub const G0: f64 = 9.80665;

pub mod align;
pub mod attitude;
pub mod choices;
pub mod curvilinear;
pub mod earth;
pub mod imu;
pub mod mech;
pub mod stats;
pub mod traj;

pub use align::{AlignError, attitude_from_velocity, coarse_align_increments, coarse_align_static};
pub use attitude::{Euler, Mounting};
pub use curvilinear::Curvilinear;
pub use earth::{EarthError, Geodetic};
pub use imu::{ImuError, ImuSeries, IncrementSample, RateSample};
pub use mech::{MechConfig, MechError, Mechanizer, NavState, mechanize_step, mechanize_step_with};
pub use traj::{
    AnalyticTrajectory, LocalPoseSample, MeridianCruise, PoseSample, Quadrature, Signal, SplineTrajectory,
    Trajectory, TrajectoryError, TrajectoryPoint, Turntable, ideal_increments, integrate_rates,
    uniform_times,
};

/// Lets a closed standard output (`vimu ... | head`) end the program quietly, as it ends C
/// tools, instead of Rust's default of ignoring SIGPIPE and panicking in the next `println!`.
/// Call first thing in `main`.
pub fn exit_quietly_on_closed_pipe() {
    unsafe extern "C" {
        fn signal(signum: i32, handler: usize) -> usize;
    }
    const SIGPIPE: i32 = 13;
    const SIG_DFL: usize = 0;
    // SAFETY: restoring the default disposition of one signal before any thread starts.
    unsafe {
        signal(SIGPIPE, SIG_DFL);
    }
}

/// Tells glibc's malloc to keep freed memory for reuse: a trim threshold of 1 GiB and a fixed
/// mmap threshold at its largest (32 MiB on 64-bit). libtorch frees and reallocates the same
/// tensor sizes every training and sampling step; with glibc's defaults each large one goes
/// back to the kernel and comes back as fresh zeroed pages (about a million minor page faults
/// in `vimu-ml bench`, docs/benchmarks.md). Call first thing in `main`; returns whether glibc
/// took both settings.
pub fn keep_freed_memory() -> bool {
    unsafe extern "C" {
        fn mallopt(param: i32, value: i32) -> i32;
    }
    const M_TRIM_THRESHOLD: i32 = -1;
    const M_MMAP_THRESHOLD: i32 = -3;
    // SAFETY: mallopt only changes allocator parameters; called before other threads start.
    unsafe { mallopt(M_TRIM_THRESHOLD, 1 << 30) == 1 && mallopt(M_MMAP_THRESHOLD, 32 << 20) == 1 }
}
