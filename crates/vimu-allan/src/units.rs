//! Conversions between SI and the units people quote for inertial sensors.
//!
//! SI forms of the Allan noise terms (IEEE Std 952 / 1293 notation):
//!
//! | term | symbol | gyro SI | accel SI |
//! |---|---|---|---|
//! | quantization | Q | rad | m/s |
//! | angle / velocity random walk | N | rad/s/√Hz = rad/√s | m/s/√s |
//! | bias instability | B | rad/s | m/s² |
//! | rate random walk | K | rad/s/√s | m/s²/√s |
//! | rate ramp | R | rad/s² | m/s³ |

use std::f64::consts::PI;

/// Standard gravity (m/s²), used for every g-based unit.
pub use vimu_core::G0;
/// Seconds per hour.
pub const HOUR: f64 = 3600.0;
/// Degrees per radian.
pub const DEG_PER_RAD: f64 = 180.0 / PI;

/// rad/√s → deg/√h.
pub fn arw_to_deg_sqrt_h(n: f64) -> f64 {
    n * DEG_PER_RAD * HOUR.sqrt()
}
/// deg/√h → rad/√s.
pub fn arw_from_deg_sqrt_h(v: f64) -> f64 {
    v / (DEG_PER_RAD * HOUR.sqrt())
}
/// rad/s → deg/h.
pub fn rate_to_deg_h(b: f64) -> f64 {
    b * DEG_PER_RAD * HOUR
}
/// deg/h → rad/s.
pub fn rate_from_deg_h(v: f64) -> f64 {
    v / (DEG_PER_RAD * HOUR)
}
/// rad/s → deg/s.
pub fn rate_to_deg_s(b: f64) -> f64 {
    b * DEG_PER_RAD
}
/// deg/s → rad/s.
pub fn rate_from_deg_s(v: f64) -> f64 {
    v / DEG_PER_RAD
}
/// rad/s/√s → deg/h/√h.
pub fn rrw_to_deg_h_sqrt_h(k: f64) -> f64 {
    k * DEG_PER_RAD * HOUR.powf(1.5)
}
/// deg/h/√h → rad/s/√s.
pub fn rrw_from_deg_h_sqrt_h(v: f64) -> f64 {
    v / (DEG_PER_RAD * HOUR.powf(1.5))
}
/// rad/s² → deg/h².
pub fn ramp_to_deg_h2(r: f64) -> f64 {
    r * DEG_PER_RAD * HOUR * HOUR
}
/// deg/h² → rad/s².
pub fn ramp_from_deg_h2(v: f64) -> f64 {
    v / (DEG_PER_RAD * HOUR * HOUR)
}
/// m/s/√s → m/s/√h.
pub fn vrw_to_m_s_sqrt_h(n: f64) -> f64 {
    n * HOUR.sqrt()
}
/// m/s/√h → m/s/√s.
pub fn vrw_from_m_s_sqrt_h(v: f64) -> f64 {
    v / HOUR.sqrt()
}
/// m/s² → mg.
pub fn acc_to_mg(a: f64) -> f64 {
    a / G0 * 1e3
}
/// mg → m/s².
pub fn acc_from_mg(v: f64) -> f64 {
    v * G0 * 1e-3
}
/// m/s² → µg.
pub fn acc_to_ug(a: f64) -> f64 {
    a / G0 * 1e6
}
/// µg → m/s².
pub fn acc_from_ug(v: f64) -> f64 {
    v * G0 * 1e-6
}
/// m/s²/√s → m/s/h/√h.
pub fn acc_rrw_to_m_s_h_sqrt_h(k: f64) -> f64 {
    k * HOUR.powf(1.5)
}
/// m/s/h/√h → m/s²/√s.
pub fn acc_rrw_from_m_s_h_sqrt_h(v: f64) -> f64 {
    v / HOUR.powf(1.5)
}
/// m/s³ → m/s/h².
pub fn acc_ramp_to_m_s_h2(r: f64) -> f64 {
    r * HOUR * HOUR
}
/// m/s/h² → m/s³.
pub fn acc_ramp_from_m_s_h2(v: f64) -> f64 {
    v / (HOUR * HOUR)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values() {
        // 1 deg/√h = (π/180)/60 rad/√s.
        assert!((arw_from_deg_sqrt_h(1.0) - PI / 180.0 / 60.0).abs() < 1e-18);
        // 1 deg/h = π/180/3600 rad/s = 4.8481e-6 rad/s.
        assert!((rate_from_deg_h(1.0) - 4.848_136_811_095_36e-6).abs() < 1e-17);
        // 1 mg = 9.80665e-3 m/s².
        assert!((acc_from_mg(1.0) - 9.80665e-3).abs() < 1e-18);
        // Round trips.
        for v in [1e-3, 0.15, 42.0] {
            assert!((rrw_to_deg_h_sqrt_h(rrw_from_deg_h_sqrt_h(v)) - v).abs() < 1e-12 * v);
            assert!((ramp_to_deg_h2(ramp_from_deg_h2(v)) - v).abs() < 1e-12 * v);
            assert!((acc_to_ug(acc_from_ug(v)) - v).abs() < 1e-12 * v);
            assert!((vrw_to_m_s_sqrt_h(vrw_from_m_s_sqrt_h(v)) - v).abs() < 1e-12 * v);
            assert!((acc_rrw_to_m_s_h_sqrt_h(acc_rrw_from_m_s_h_sqrt_h(v)) - v).abs() < 1e-12 * v);
            assert!((acc_ramp_to_m_s_h2(acc_ramp_from_m_s_h2(v)) - v).abs() < 1e-12 * v);
        }
    }
}
