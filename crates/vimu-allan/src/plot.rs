//! A dependency-free SVG log-log plot of an [`Analysis`].

use std::fmt::Write as _;

use crate::analysis::{Analysis, ChannelResult};
use crate::fit::basis;
use crate::units::{
    acc_rrw_to_m_s_h_sqrt_h, acc_to_ug, arw_to_deg_sqrt_h, rate_to_deg_h, rrw_to_deg_h_sqrt_h,
    vrw_to_m_s_sqrt_h,
};

const COLORS: [&str; 3] = ["#d62728", "#2ca02c", "#1f77b4"];
const W: f64 = 560.0;
const H: f64 = 460.0;
const ML: f64 = 70.0;
const MR: f64 = 15.0;
const MT: f64 = 35.0;
const MB: f64 = 120.0;

struct Axes {
    x0: f64,
    lx: (f64, f64),
    ly: (f64, f64),
}

impl Axes {
    fn px(&self, tau: f64) -> f64 {
        self.x0 + ML + (tau.log10() - self.lx.0) / (self.lx.1 - self.lx.0) * (W - ML - MR)
    }
    fn py(&self, v: f64) -> f64 {
        MT + (self.ly.1 - v.max(1e-300).log10()) / (self.ly.1 - self.ly.0) * (H - MT - MB)
    }
}

fn decade_range(lo: f64, hi: f64) -> (f64, f64) {
    let (a, b) = (lo.log10().floor(), hi.log10().ceil());
    if b > a { (a, b) } else { (a, a + 1.0) }
}

fn panel(s: &mut String, a: &Analysis, which: usize, x0: f64) {
    let chans = &a.channels[which * 3..which * 3 + 3];
    let (mut tmin, mut tmax, mut vmin, mut vmax) = (f64::INFINITY, 0.0f64, f64::INFINITY, 0.0f64);
    for c in chans {
        for p in &c.curve.points {
            tmin = tmin.min(p.tau);
            tmax = tmax.max(p.tau);
            if p.adev > 0.0 {
                vmin = vmin.min(p.adev_lo.max(p.adev * 0.2));
                vmax = vmax.max(p.adev_hi.min(p.adev * 5.0));
            }
        }
    }
    if !(tmin.is_finite() && vmin.is_finite() && vmax > 0.0) {
        return;
    }
    let ax = Axes {
        x0,
        lx: decade_range(tmin, tmax),
        ly: decade_range(vmin, vmax),
    };
    let clip = format!("clip{which}");
    frame(s, &ax, which, &clip);
    let _ = writeln!(s, r#"<g clip-path="url(#{clip})">"#);
    curves(s, &ax, chans);
    let _ = writeln!(s, "</g>");
    legend(s, chans, which, x0 + ML, H - MB);
}

/// The panel's box, clip path, decade grid with labels, title and axis label.
fn frame(s: &mut String, ax: &Axes, which: usize, clip: &str) {
    let (left, right, top, bottom) = (ax.x0 + ML, ax.x0 + W - MR, MT, H - MB);
    let _ = writeln!(
        s,
        r#"<clipPath id="{clip}"><rect x="{left}" y="{top}" width="{}" height="{}"/></clipPath>"#,
        right - left,
        bottom - top
    );
    let _ = writeln!(
        s,
        r##"<rect x="{left}" y="{top}" width="{}" height="{}" fill="none" stroke="#444"/>"##,
        right - left,
        bottom - top
    );
    for k in ax.lx.0 as i32..=ax.lx.1 as i32 {
        let x = ax.px(10f64.powi(k));
        let _ = writeln!(
            s,
            r##"<line x1="{x:.1}" y1="{top}" x2="{x:.1}" y2="{bottom}" stroke="#ddd"/><text x="{x:.1}" y="{}" text-anchor="middle">1e{k}</text>"##,
            bottom + 16.0
        );
    }
    for k in ax.ly.0 as i32..=ax.ly.1 as i32 {
        let y = ax.py(10f64.powi(k));
        let _ = writeln!(
            s,
            r##"<line x1="{left}" y1="{y:.1}" x2="{right}" y2="{y:.1}" stroke="#ddd"/><text x="{}" y="{:.1}" text-anchor="end">1e{k}</text>"##,
            left - 5.0,
            y + 4.0
        );
    }
    let (title, unit) = if which == 0 {
        ("Gyroscope", "rad/s")
    } else {
        ("Accelerometer", "m/s²")
    };
    let _ = writeln!(
        s,
        r#"<text x="{}" y="22" text-anchor="middle" font-weight="bold">{title}: overlapping Allan deviation ({unit})</text>"#,
        (left + right) / 2.0
    );
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">τ (s)</text>"#,
        (left + right) / 2.0,
        bottom + 34.0
    );
}

/// Each channel's points with confidence bars, its fitted curve and each fitted term.
fn curves(s: &mut String, ax: &Axes, chans: &[ChannelResult]) {
    for (i, c) in chans.iter().enumerate() {
        let col = COLORS[i];
        for p in &c.curve.points {
            let x = ax.px(p.tau);
            let hi = if p.adev_hi.is_finite() {
                p.adev_hi
            } else {
                p.adev * 1e3
            };
            let _ = writeln!(
                s,
                r#"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}" stroke="{col}" stroke-width="1"/><circle cx="{x:.1}" cy="{:.1}" r="2.5" fill="{col}"/>"#,
                ax.py(p.adev_lo.max(1e-300)),
                ax.py(hi),
                ax.py(p.adev)
            );
        }
        let n = 200;
        let taus: Vec<f64> = (0..=n)
            .map(|k| 10f64.powf(ax.lx.0 + (ax.lx.1 - ax.lx.0) * k as f64 / n as f64))
            .collect();
        let line = |f: &dyn Fn(f64) -> f64| {
            taus.iter()
                .map(|&t| format!("{:.1},{:.1}", ax.px(t), ax.py(f(t))))
                .collect::<Vec<_>>()
                .join(" ")
        };
        let _ = writeln!(
            s,
            r#"<polyline points="{}" fill="none" stroke="{col}" stroke-width="1.5"/>"#,
            line(&|t| c.fit.adev(t))
        );
        for j in 0..5 {
            let cj = c.fit.coeffs[j];
            if cj > 0.0 {
                let _ = writeln!(
                    s,
                    r#"<polyline points="{}" fill="none" stroke="{col}" stroke-width="0.8" stroke-dasharray="4,3" opacity="0.7"/>"#,
                    line(&|t| (basis(t)[j] * cj).sqrt())
                );
            }
        }
    }
}

/// One legend line per channel with its fitted N, B and K in people's units.
fn legend(s: &mut String, chans: &[ChannelResult], which: usize, left: f64, bottom: f64) {
    for (i, c) in chans.iter().enumerate() {
        let v = c.fit.values();
        let text = if which == 0 {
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
        };
        let y = bottom + 54.0 + 18.0 * i as f64;
        let _ = writeln!(
            s,
            r#"<rect x="{left}" y="{}" width="12" height="4" fill="{}"/><text x="{}" y="{y}">{text}</text>"#,
            y - 6.0,
            COLORS[i],
            left + 18.0
        );
    }
}

/// The SVG document.
pub fn svg(a: &Analysis) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{}" height="{H}" font-family="DejaVu Sans, sans-serif" font-size="12">"#,
        2.0 * W
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    panel(&mut s, a, 0, 0.0);
    panel(&mut s, a, 1, W);
    let _ = writeln!(
        s,
        r##"<text x="10" y="{}" fill="#555">dots: measured, bars: confidence interval; solid: fitted model; dashed: fitted terms (Q, N, B, K, R)</text>"##,
        H - 6.0
    );
    s.push_str("</svg>\n");
    s
}
