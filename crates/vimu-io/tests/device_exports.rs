//! The read-only device exports (Movella DOT, WID MRU-P) on small synthetic files: layout
//! variants, the 32-bit clock wrap, and errors that name file, line and problem.

mod common;

use common::TempDir;
use vimu_core::{ImuSeries, RateSample};
use vimu_io::FindingKind::{self, *};
use vimu_io::convert::{ImuFormat, read_any, write_any};
use vimu_io::formats::{read_wid_mru, read_wid_mru_gnss, read_xsens_dot};
use vimu_io::validate::{Action, G0};
use vimu_io::{Error, ValidationConfig};

const DOT_HEADER: &str =
    "PacketCounter,SampleTimeFine,Euler_X,Euler_Y,Euler_Z,Acc_X,Acc_Y,Acc_Z,Gyr_X,Gyr_Y,Gyr_Z,";

/// A DOT data row as the export writes it: `, ` between values and a trailing `, `.
fn dot_row(packet: usize, time_us: u64, acc: [f64; 3], gyr: [f64; 3]) -> String {
    format!(
        "{packet}, {time_us}, -5.2, -0.54, 72.85, {}, {}, {}, {}, {}, {}, ",
        acc[0], acc[1], acc[2], gyr[0], gyr[1], gyr[2]
    )
}

/// `sep=,`, the header, the all-zero packet 0, then `n` samples every 8333 µs from `t0_us`
/// (wrapping at 2^32 as the DOT's counter does).
fn dot_file(t0_us: u64, n: usize) -> String {
    let mut s = format!("sep=,\n{DOT_HEADER}\n{}\n", dot_row(0, t0_us, [0.0; 3], [0.0; 3]));
    for k in 1..=n {
        let t = (t0_us + 8333 * k as u64) % (1 << 32);
        let acc = [0.1 * k as f64, -0.25, 9.75];
        let gyr = [-0.8, 0.5 * k as f64, 0.125];
        s.push_str(&dot_row(k, t, acc, gyr));
        s.push('\n');
    }
    s
}

fn rates(s: ImuSeries) -> Vec<RateSample> {
    match s {
        ImuSeries::Rates(r) => r,
        ImuSeries::Increments(_) => panic!("rates expected"),
    }
}

fn strict() -> ValidationConfig {
    ValidationConfig::strict()
}

#[test]
fn dot_rows_with_spaces_and_a_trailing_comma_read_in_si_units() {
    let d = TempDir::new("dot");
    let p = d.write("t_dot.csv", &dot_file(848_104_568, 5));
    let (s, rep) = read_xsens_dot(&p, &strict()).unwrap();
    let r = rates(s);
    assert_eq!((rep.rows_read, rep.samples_kept), (6, 5));
    assert_eq!(r[0].t, 848_112_901.0 / 1e6);
    assert_eq!([r[0].accel.x, r[0].accel.y, r[0].accel.z], [0.1, -0.25, 9.75]);
    assert_eq!(
        [r[1].gyro.x, r[1].gyro.y, r[1].gyro.z],
        [(-0.8f64).to_radians(), 1.0f64.to_radians(), 0.125f64.to_radians()]
    );
    // Packet 0 is the format's placeholder: dropped and reported, not an error in Strict.
    let f = &rep.findings[0];
    assert_eq!(
        (f.kind, f.line, f.action),
        (PlaceholderRow, Some(3), Action::Dropped)
    );
}

#[test]
fn dot_sample_time_fine_is_unwrapped_across_2_to_the_32() {
    let d = TempDir::new("dot");
    let wrap = 1u64 << 32;
    // Packets 1..=6: the counter passes 2^32 between packets 3 and 4.
    let p = d.write("wrap.csv", &dot_file(wrap - 3 * 8333 - 100, 6));
    let (s, rep) = read_xsens_dot(&p, &strict()).unwrap();
    let us: Vec<u64> = rates(s).iter().map(|x| (x.t * 1e6).round() as u64).collect();
    let want: Vec<u64> = (1..=6).map(|k| wrap - 3 * 8333 - 100 + 8333 * k).collect();
    assert_eq!(us, want);
    assert!(us[2] < wrap && us[3] > wrap);
    assert_eq!(rep.counts.keys().copied().collect::<Vec<_>>(), [PlaceholderRow]);
}

#[test]
fn dot_header_without_sep_line_and_another_column_selection() {
    let d = TempDir::new("dot");
    // Quaternions instead of Euler angles, the gyro before the accelerometer, no `sep=,` and
    // no trailing commas: the columns are found by name.
    let text = "SampleTimeFine,Quat_W,Quat_X,Quat_Y,Quat_Z,Gyr_X,Gyr_Y,Gyr_Z,Acc_X,Acc_Y,Acc_Z\n\
                1000,1,0,0,0,0,0,0,0,0,0\n\
                9333,1,0,0,0,1.5,0,0,0.5,0,9.5\n\
                17666,1,0,0,0,3,0,0,1,0,9.75\n";
    let p = d.write("q.csv", text);
    let (s, rep) = read_xsens_dot(&p, &strict()).unwrap();
    let r = rates(s);
    assert_eq!(r.len(), 2);
    assert_eq!(
        (r[0].t, r[0].gyro.x, r[0].accel.x),
        (9333e-6, 1.5f64.to_radians(), 0.5)
    );
    assert_eq!(rep.findings[0].line, Some(2));
}

#[test]
fn dot_missing_columns_are_named_with_the_header_line() {
    let d = TempDir::new("dot");
    let text = dot_file(1000, 3)
        .replace("Gyr_Y,", "Gyr_Q,")
        .replace(",SampleTimeFine", ",Time");
    let p = d.write("miss_dot.csv", &text);
    let e = read_xsens_dot(&p, &strict()).unwrap_err();
    assert!(matches!(e, Error::Parse { line: 2, .. }), "{e:?}");
    let msg = e.to_string();
    assert!(msg.contains("miss_dot.csv:2:"), "{msg}");
    assert!(msg.contains("columns SampleTimeFine, Gyr_Y"), "{msg}");
    // The MRU's header is line 1.
    let p = d.write(
        "miss_mru.csv",
        "Timestamp,Acc_X,Acc_Y,Acc_Z,Gyro_X,Gyro_Y\n0,0,0,1,0,0\n",
    );
    let e = read_wid_mru(&p, 100.0, &strict()).unwrap_err().to_string();
    assert!(
        e.contains("miss_mru.csv:1:") && e.contains("column Gyro_Z"),
        "{e}"
    );
    let e = read_wid_mru_gnss(&p, 100.0, 3.0, &strict())
        .unwrap_err()
        .to_string();
    assert!(e.contains("Lat_GNSS, Long_GNSS, Height_GNSS"), "{e}");
}

#[test]
fn a_column_named_twice_is_refused() {
    let d = TempDir::new("dot");
    let p = d.write(
        "twice.csv",
        "SampleTimeFine,Acc_X,Acc_Y,Acc_Z,Gyr_X,Gyr_Y,Gyr_Z,acc_x\n",
    );
    let e = read_xsens_dot(&p, &strict()).unwrap_err().to_string();
    assert!(
        e.contains("twice.csv:1:") && e.contains("Acc_X more than once"),
        "{e}"
    );
}

#[test]
fn a_non_number_names_file_and_line_and_repair_drops_the_row() {
    let d = TempDir::new("dot");
    // Line 5 is packet 2.
    let text = dot_file(1000, 4).replace(", 0.2, -0.25,", ", 0.2x, -0.25,");
    let p = d.write("nn_dot.csv", &text);
    match read_xsens_dot(&p, &strict()) {
        Err(e @ Error::Invalid { .. }) => {
            let msg = e.to_string();
            assert!(msg.contains("nn_dot.csv:5:") && msg.contains("\"0.2x\""), "{msg}");
        }
        other => panic!("{other:?}"),
    }
    let (s, rep) = read_xsens_dot(&p, &ValidationConfig::repair()).unwrap();
    assert_eq!(
        (s.len(), rep.count(NonNumeric), rep.findings[0].line),
        (3, 1, Some(5))
    );
    let mut mru =
        String::from("Timestamp,Lat_GNSS,Long_GNSS,Height_GNSS,Acc_X,Acc_Y,Acc_Z,Gyro_X,Gyro_Y,Gyro_Z\n");
    for k in 0..5 {
        mru.push_str(&format!(
            "{k}.0,30.5,114.25,20.0,0.0,0.0,{},0.5,0.0,0.0\n",
            if k == 3 { "?" } else { "1.0" }
        ));
    }
    let p = d.write("nn_mru.csv", &mru);
    let e = read_wid_mru(&p, 100.0, &strict()).unwrap_err();
    assert!(
        matches!(
            e,
            Error::Invalid {
                kind: NonNumeric,
                line: Some(5),
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("nn_mru.csv:5:"), "{e}");
    let (s, _) = read_wid_mru(&p, 100.0, &ValidationConfig::repair()).unwrap();
    // The row that failed keeps its place: the next row is still at 4 / 100 s.
    assert_eq!(s.times(), [0.0, 0.01, 0.02, 0.04]);
    assert_eq!(rates(s)[0].accel.z, G0);
}

#[test]
fn dot_defects_and_empty_files() {
    let d = TempDir::new("dot");
    let case = |name: &str, text: &str| read_xsens_dot(d.write(name, text), &strict());
    let kind = |r: vimu_io::Result<(ImuSeries, vimu_io::ValidationReport)>| match r {
        Err(Error::Invalid { kind, line, .. }) => (kind, line),
        other => panic!("{:?}", other.map(|(_, rep)| rep.counts)),
    };
    assert_eq!(kind(case("e.csv", "")), (EmptyFile, None));
    assert_eq!(kind(case("s.csv", "sep=,\n")), (EmptyFile, None));
    assert_eq!(
        kind(case("h.csv", &format!("sep=,\n{DOT_HEADER}\n"))),
        (EmptyFile, None)
    );
    // Only the placeholder: nothing left.
    let only = format!("sep=,\n{DOT_HEADER}\n{}\n", dot_row(0, 5, [0.0; 3], [0.0; 3]));
    assert_eq!(kind(case("p.csv", &only)), (EmptyFile, None));
    // A count that is not 32-bit, and a step back (not a wrap: less than half the range).
    let bad = dot_file(1000, 4).replace(", 17666,", ", 17666.5,");
    assert_eq!(kind(case("frac.csv", &bad)), (OutOfRange, Some(5)));
    let back = dot_file(2_000_000_000, 4).replace(", 2000016666,", ", 1000,");
    assert_eq!(kind(case("back.csv", &back)), (TimeBackwards, Some(5)));
    let e = case("semi.csv", "sep=;\nSampleTimeFine;Acc_X\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("semi.csv:1:") && e.contains("comma"), "{e}");
}

#[test]
fn the_device_exports_are_read_only_by_name_and_listed() {
    let d = TempDir::new("dot");
    let p = d.write("w_dot.csv", &dot_file(1000, 4));
    for name in ["xsens_dot", "wid_mru"] {
        let f = ImuFormat::by_name(name, None).unwrap();
        let (s, _) = read_any(&p, &ImuFormat::XsensDot, &strict()).unwrap();
        let out = d.join(&format!("out.{name}"));
        let e = write_any(&out, &s, &f, None).unwrap_err();
        assert!(matches!(e, Error::Options(_)), "{e:?}");
        let msg = e.to_string();
        assert!(msg.contains(name) && msg.contains("read-only"), "{msg}");
        assert!(!out.exists());
        assert!(ImuFormat::NAMES.contains(&name));
    }
    assert_eq!(
        ImuFormat::by_name("wid_mru", None).unwrap(),
        ImuFormat::WidMru { rate_hz: 100.0 }
    );
    let e = ImuFormat::by_name("dot", None).unwrap_err().to_string();
    assert!(e.contains("xsens_dot") && e.contains("wid_mru"), "{e}");
}

#[test]
fn mru_gnss_without_any_fix_is_empty() {
    let d = TempDir::new("mru");
    let p = d.write(
        "nofix.csv",
        "Timestamp,Lat_GNSS,Long_GNSS,Height_GNSS\n0,0,0,0\n0.1,0.0,0.0,12.5\n",
    );
    let e = read_wid_mru_gnss(&p, 100.0, 3.0, &strict()).unwrap_err();
    assert!(
        matches!(
            e,
            Error::Invalid {
                kind: FindingKind::EmptyFile,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("nofix.csv"), "{e}");
    // A latitude beyond 90° is out of range at its line.
    let p = d.write(
        "lat.csv",
        "Timestamp,Lat_GNSS,Long_GNSS,Height_GNSS\n0,30,114,0\n0,95,114,0\n",
    );
    let e = read_wid_mru_gnss(&p, 100.0, 3.0, &strict()).unwrap_err();
    assert!(
        matches!(
            e,
            Error::Invalid {
                kind: OutOfRange,
                line: Some(3),
                ..
            }
        ),
        "{e:?}"
    );
}
