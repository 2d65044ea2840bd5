//! The paper's own numbers (Lv, Zhu and Zhang, Tables III and IV), printed beside ours.

/// Table III: RMSE of the I300 measurements and of the paper's virtual data against the
/// ISA-100C, per axis in the order accel x, y, z, gyro x, y, z. The paper gives no units;
/// m/s² and deg/s are the likely ones.
pub const TABLE3_AXES: [&str; 6] = ["acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z"];
pub const TABLE3_I300: [f64; 6] = [0.2827, 1.1918, 1.2723, 0.1367, 0.2375, 0.2354];
pub const TABLE3_OURS: [f64; 6] = [0.0426, 0.1056, 0.1098, 0.0202, 0.0343, 0.0333];
/// Table III's improvement column as printed, %.
pub const TABLE3_IMPROVEMENT: [f64; 6] = [84.9, 91.1, 91.3, 85.2, 85.5, 85.8];

/// Table IV: E, N, U (m) and yaw, pitch, roll (deg) per statistic, I300 then the paper's.
pub const TABLE4: [(&str, [f64; 6], [f64; 6]); 3] = [
    (
        "RMS",
        [0.791, 1.072, 2.162, 0.393, 0.014, 0.017],
        [0.412, 0.443, 0.761, 0.070, 0.007, 0.008],
    ),
    (
        "MAX",
        [2.900, 2.010, 9.200, 0.801, 0.078, 0.069],
        [1.858, 1.118, 1.549, 0.143, 0.023, 0.024],
    ),
    (
        "CEP95",
        [0.963, 0.677, 6.157, 0.575, 0.025, 0.024],
        [0.880, 0.719, 1.007, 0.120, 0.012, 0.013],
    ),
];

/// Table IV's improvement column as printed (position %, attitude %).
pub const TABLE4_IMPROVEMENT: [(f64, f64); 3] = [(61.7, 82.0), (72.9, 81.8), (75.7, 78.9)];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn printed_improvements_follow_from_the_norm_rule() {
        // The architecture note's reading of Table IV: 1 - |ours| / |I300| over three axes;
        // the paper prints the percentage cut (not rounded) to one decimal.
        let cut = |x: f64| (10.0 * x).floor() / 10.0;
        for ((_, raw, ours), (pos, att)) in TABLE4.iter().zip(TABLE4_IMPROVEMENT) {
            let p = 100.0 * vimu_nav::improvement(&raw[..3], &ours[..3]);
            let a = 100.0 * vimu_nav::improvement(&raw[3..], &ours[3..]);
            assert!((cut(p) - pos).abs() < 1e-9, "position {p} vs printed {pos}");
            assert!((cut(a) - att).abs() < 1e-9, "attitude {a} vs printed {att}");
        }
    }

    #[test]
    fn printed_table3_improvements() {
        // Cut to one decimal, as in Table IV.
        let printed = TABLE3_IMPROVEMENT;
        for i in 0..6 {
            let p = 100.0 * (1.0 - TABLE3_OURS[i] / TABLE3_I300[i]);
            assert!(
                ((10.0 * p).floor() / 10.0 - printed[i]).abs() < 1e-9,
                "{} {p}",
                TABLE3_AXES[i]
            );
        }
    }
}
