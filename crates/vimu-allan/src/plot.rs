//! The log-log plot of an [`Analysis`] as a vimu-report figure: per triad, each channel's
//! measured points with their confidence bars, its fitted curve, and each fitted term dashed;
//! the legend gives the fitted N, B and K in people's units.

use vimu_report::{Figure, Panel, Series};

use crate::analysis::{Analysis, ChannelResult};
use crate::fit::basis;
use crate::units::{
    acc_rrw_to_m_s_h_sqrt_h, acc_to_ug, arw_to_deg_sqrt_h, rate_to_deg_h, rrw_to_deg_h_sqrt_h,
    vrw_to_m_s_sqrt_h,
};

/// Palette slots of the x, y and z channels (red, green, blue).
const COLOURS: [usize; 3] = [0, 1, 3];

/// The legend line of a channel: its fitted N, B and K.
fn legend(c: &ChannelResult, gyro: bool) -> String {
    let v = c.fit.values();
    if gyro {
        format!(
            "{}: N {:.3} deg/√h, B {:.3} deg/h, K {:.3} deg/h/√h",
            c.name,
            arw_to_deg_sqrt_h(v[1]),
            rate_to_deg_h(v[2]),
            rrw_to_deg_h_sqrt_h(v[3])
        )
    } else {
        format!(
            "{}: N {:.4} m/s/√h, B {:.1} µg, K {:.3} m/s/h/√h",
            c.name,
            vrw_to_m_s_sqrt_h(v[1]),
            acc_to_ug(v[2]),
            acc_rrw_to_m_s_h_sqrt_h(v[3])
        )
    }
}

/// One triad's panel (`gyro`: the first three channels, else the last three).
fn panel(a: &Analysis, gyro: bool) -> Panel {
    let chans = if gyro { &a.channels[..3] } else { &a.channels[3..6] };
    let (title, unit) = if gyro {
        ("Gyroscope: overlapping Allan deviation", "rad/s")
    } else {
        ("Accelerometer: overlapping Allan deviation", "m/s²")
    };
    let mut p = Panel::new(title, "τ (s)", unit).log_log();
    for (c, &colour) in chans.iter().zip(&COLOURS) {
        let pts = &c.curve.points;
        let measured = pts.iter().map(|q| (q.tau, q.adev)).collect();
        let bars = pts.iter().map(|q| (q.adev_lo, q.adev_hi)).collect();
        p = p.with(
            Series::scatter(legend(c, gyro), measured)
                .with_bars(bars)
                .with_colour(colour),
        );
        let (Some(first), Some(last)) = (pts.first(), pts.last()) else {
            continue;
        };
        // The model on 200 log-spaced τ over the measured span.
        let (l0, l1) = (first.tau.log10(), last.tau.log10());
        let taus: Vec<f64> = (0..=200)
            .map(|k| 10f64.powf(l0 + (l1 - l0) * k as f64 / 200.0))
            .collect();
        let curve = |f: &dyn Fn(f64) -> f64| taus.iter().map(|&t| (t, f(t))).collect();
        p = p.with(Series::line("", curve(&|t| c.fit.adev(t))).with_colour(colour));
        for (j, &cj) in c.fit.coeffs.iter().enumerate() {
            if cj > 0.0 {
                let term = curve(&|t| (basis(t)[j] * cj).sqrt());
                p = p.with(Series::line("", term).dashed().with_colour(colour));
            }
        }
    }
    p
}

/// Both triads side by side.
pub fn figure(a: &Analysis) -> Figure {
    let mut f = Figure::grid(vec![panel(a, true), panel(a, false)], 2);
    f.panel_size = (720, 560);
    f
}
