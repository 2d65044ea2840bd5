//! The report page: tables and figures together, beside the paper's numbers.

use std::path::Path;

use crate::{PaperError, write_atomic};

pub struct ReportInput<'a> {
    pub title: &'a str,
    /// What ran: scale, sizes, seeds, in a few lines of Markdown.
    pub summary: &'a str,
    pub table3_md: &'a str,
    pub table4_md: &'a str,
    /// Figure PNG paths relative to the report, with captions.
    pub figures: &'a [(String, String)],
    /// Verdicts, caveats and what is expected to differ on another machine.
    pub notes: &'a [String],
}

pub fn render(r: &ReportInput) -> String {
    let mut s = format!("# {}\n\n{}\n\n", r.title, r.summary);
    s += "## Table III: RMSE of the IMU data against the reference\n\n";
    s += "Ours are computed on the simulated test sequence; the paper's on SmartPNT-MSF Data09 \
          (HGuide i300 against NovAtel ISA-100C). The paper gives no units; m/s² and deg/s are \
          assumed.\n\n";
    s += r.table3_md;
    s += "\n## Table IV: navigation errors against truth\n\n";
    s += "Keys are `<imu>/<solver>/<error model>`: the IMU stream fed to the solver (raw low-cost, \
          virtual, reference), the solver (EKF, GTSAM smoother) and the stochastic model it \
          assumes (low-cost or high-grade profile). Improvements are 1 - |new| / |baseline| on the \
          three per-axis values, as the paper computes them.\n";
    s += r.table4_md;
    s += "\n## Figures\n\n";
    for (path, caption) in r.figures {
        s += &format!("**{caption}**\n\n![{caption}]({path})\n\n");
    }
    if !r.notes.is_empty() {
        s += "## Notes\n\n";
        for n in r.notes {
            s += &format!("- {n}\n");
        }
    }
    s
}

pub fn write(run: &Path, r: &ReportInput) -> Result<(), PaperError> {
    write_atomic(&run.join("report.md"), render(r).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sections_appear_in_order_with_their_content() {
        let figs = vec![("figures/fig3_imu_traces.png".to_string(), "Fig. 3".to_string())];
        let notes = vec!["virtual beats raw".to_string()];
        let md = render(&ReportInput {
            title: "t",
            summary: "s",
            table3_md: "T3\n",
            table4_md: "T4\n",
            figures: &figs,
            notes: &notes,
        });
        let pos = |x: &str| md.find(x).unwrap_or_else(|| panic!("{x} missing from {md}"));
        assert!(pos("Table III") < pos("T3") && pos("T3") < pos("Table IV") && pos("T4") < pos("## Figures"));
        assert!(md.contains("![Fig. 3](figures/fig3_imu_traces.png)"));
        assert!(md.ends_with("- virtual beats raw\n"));
    }
}
