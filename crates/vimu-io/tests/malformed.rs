//! The malformed-input table of docs/formats.md: each row a test, each giving the documented
//! error (Strict) and the documented repair or error (Repair), never a panic.

mod common;

use common::TempDir;
use vimu_io::FindingKind::{self, *};
use vimu_io::formats::{
    ColumnMap, TextImuSpec, read_imr, read_kfgins_gnss, read_npy, read_rtklib_pos, read_text_imu,
};
use vimu_io::sequence::{RATE_HEADER, read_gnss_with, read_imu_with, read_truth_with};
use vimu_io::{Error, ValidationConfig, ValidationReport};

#[derive(Clone)]
enum Reader {
    Imu,
    Text(TextImuSpec),
    Gnss,
    Truth,
    Rtklib,
    KfGinsGnss,
    Npy,
    Imr,
}

/// What a case must give.
#[derive(Debug)]
enum Want {
    /// Read; the report counts these findings (notes or repairs); `kept` samples.
    Ok(&'static [(FindingKind, usize)], usize),
    /// `Error::Invalid` of this kind at this line.
    Invalid(FindingKind, Option<usize>),
    /// `Error::Parse` at this line.
    Parse(usize),
    /// `Error::Format` whose message contains this.
    Format(&'static str),
    /// `Error::Io`.
    Io,
    /// `Error::Options`.
    Options,
}

fn read(r: &Reader, p: &std::path::Path, cfg: &ValidationConfig) -> Result<(usize, ValidationReport), Error> {
    Ok(match r {
        Reader::Imu => read_imu_with(p, cfg).map(|(s, r)| (s.len(), r))?,
        Reader::Text(spec) => read_text_imu(p, spec, cfg).map(|(s, r)| (s.len(), r))?,
        Reader::Gnss => read_gnss_with(p, cfg).map(|(s, r)| (s.len(), r))?,
        Reader::Truth => read_truth_with(p, cfg).map(|(s, r)| (s.len(), r))?,
        Reader::Rtklib => read_rtklib_pos(p, cfg).map(|(s, r)| (s.len(), r))?,
        Reader::KfGinsGnss => read_kfgins_gnss(p, cfg).map(|(s, r)| (s.len(), r))?,
        Reader::Npy => read_npy(p, cfg).map(|(s, r)| (s.len(), r))?,
        Reader::Imr => read_imr(p, cfg).map(|(_, s, r)| (s.len(), r))?,
    })
}

fn check(got: Result<(usize, ValidationReport), Error>, want: &Want, mode: &str) {
    match (got, want) {
        (Ok((n, rep)), Want::Ok(findings, kept)) => {
            assert_eq!(n, *kept, "{mode}: samples kept; report {:?}", rep.findings);
            assert_eq!(rep.samples_kept, n);
            let total: usize = rep.counts.values().sum();
            let want_total: usize = findings.iter().map(|f| f.1).sum();
            for (k, c) in findings.iter() {
                assert_eq!(
                    rep.count(*k),
                    *c,
                    "{mode}: count of {k}; report {:?}",
                    rep.findings
                );
            }
            assert_eq!(total, want_total, "{mode}: other findings {:?}", rep.counts);
            for f in &rep.findings {
                assert!(!f.what.is_empty());
            }
        }
        (Err(Error::Invalid { kind, line, what, .. }), Want::Invalid(k, l)) => {
            assert_eq!((kind, line), (*k, *l), "{mode}: {what}");
            assert!(!what.is_empty());
        }
        (Err(Error::Parse { line, .. }), Want::Parse(l)) => assert_eq!(line, *l, "{mode}"),
        (Err(Error::Format { what, .. }), Want::Format(s)) => assert!(what.contains(s), "{mode}: {what}"),
        (Err(Error::Io { .. }), Want::Io) | (Err(Error::Options(_)), Want::Options) => {}
        (got, want) => panic!("{mode}: got {:?}, want {want:?}", got.map(|(n, r)| (n, r.counts))),
    }
}

fn run_case(name: &str, reader: Reader, content: &[u8], strict: Want, repair: Want) {
    let d = TempDir::new("bad");
    let p = d.join(name);
    if name != "missing.csv" {
        std::fs::write(&p, content).unwrap();
    }
    check(read(&reader, &p, &ValidationConfig::strict()), &strict, "strict");
    check(read(&reader, &p, &ValidationConfig::repair()), &repair, "repair");
    // The error message names the file.
    if let Err(e) = read(&reader, &p, &ValidationConfig::strict()) {
        assert!(
            e.to_string().contains(name) || matches!(e, Error::Options(_)),
            "{e}"
        );
    }
}

const N: usize = 300;

/// A clean 100 Hz rate file of N rows (line k + 2 holds sample k).
fn imu_rows() -> Vec<String> {
    (0..N)
        .map(|k| {
            let x = k as f64;
            format!(
                "{},{},{},{},{},{},{}",
                x * 0.01,
                1e-3 * (x * 0.3).sin(),
                -2e-3 * (x * 0.2).cos(),
                5e-4 * (x * 0.7).sin(),
                0.1 * (x * 0.1).sin(),
                0.1 * (x * 0.13).cos(),
                -9.8 + 0.01 * (x * 3.0).sin()
            )
        })
        .collect()
}

fn imu_with(edit: impl FnOnce(&mut Vec<String>)) -> Vec<u8> {
    let mut rows = imu_rows();
    edit(&mut rows);
    format!("{RATE_HEADER}\n{}\n", rows.join("\n")).into_bytes()
}

fn map_row(rows: &mut [String], k: usize, f: impl Fn(usize, &str) -> String) {
    let fields: Vec<String> = rows[k].split(',').enumerate().map(|(i, s)| f(i, s)).collect();
    rows[k] = fields.join(",");
}

fn scale_cols(rows: &mut [String], cols: std::ops::Range<usize>, s: f64) {
    for k in 0..rows.len() {
        map_row(rows, k, |i, v| {
            if cols.contains(&i) {
                format!("{}", v.parse::<f64>().unwrap() * s)
            } else {
                v.to_string()
            }
        });
    }
}

const GNSS_H: &str = "t_s,lat_deg,lon_deg,h_m,std_n_m,std_e_m,std_u_m,status,num_sats";

fn gnss_with(bad_row: &str) -> Vec<u8> {
    format!("{GNSS_H}\n0,30.5,114.3,20,0.02,0.02,0.05,fixed,20\n{bad_row}\n2,30.5,114.3,20,0.02,0.02,0.05,fixed,20\n").into_bytes()
}

macro_rules! cases {
    ($($name:ident: $file:expr, $reader:expr, $content:expr => $strict:expr, $repair:expr;)*) => {
        $(#[test] #[allow(clippy::unnecessary_to_owned)] fn $name() { run_case($file, $reader, &$content, $strict, $repair); })*
        /// The names of the cases (docs/formats.md lists them).
        const NAMES: &[&str] = &[$(stringify!($name)),*];
    };
}

cases! {
    m01_empty_file: "a.csv", Reader::Imu, b"".to_vec() => Want::Invalid(EmptyFile, None), Want::Invalid(EmptyFile, None);
    m02_blank_lines_only: "a.csv", Reader::Imu, b"\n  \n\t\n".to_vec() => Want::Invalid(EmptyFile, None), Want::Invalid(EmptyFile, None);
    m03_header_only: "a.csv", Reader::Imu, format!("{RATE_HEADER}\n").into_bytes() => Want::Invalid(EmptyFile, None), Want::Invalid(EmptyFile, None);
    m04_unknown_header: "a.csv", Reader::Imu, b"time,gx,gy,gz,ax,ay,az\n0,0,0,0,0,0,9.8\n".to_vec() => Want::Parse(1), Want::Parse(1);
    m05_short_row: "a.csv", Reader::Imu, imu_with(|r| r[3] = "0.03,0,0,0,0,0".into()) => Want::Invalid(ShortRow, Some(5)), Want::Ok(&[(ShortRow, 1)], N - 1);
    m06_long_row: "a.csv", Reader::Imu, imu_with(|r| r[3].push_str(",7")) => Want::Invalid(LongRow, Some(5)), Want::Ok(&[(LongRow, 1)], N - 1);
    m07_non_numeric_field: "a.csv", Reader::Imu, imu_with(|r| map_row(r, 10, |i, v| if i == 4 { "abc".into() } else { v.into() })) => Want::Invalid(NonNumeric, Some(12)), Want::Ok(&[(NonNumeric, 1)], N - 1);
    m08_empty_field: "a.csv", Reader::Imu, imu_with(|r| map_row(r, 10, |i, v| if i == 2 { String::new() } else { v.into() })) => Want::Invalid(NonNumeric, Some(12)), Want::Ok(&[(NonNumeric, 1)], N - 1);
    m09_nan_value: "a.csv", Reader::Imu, imu_with(|r| map_row(r, 20, |i, v| if i == 6 { "NaN".into() } else { v.into() })) => Want::Invalid(NonFinite, Some(22)), Want::Ok(&[(NonFinite, 1)], N - 1);
    m10_infinite_value: "a.csv", Reader::Imu, imu_with(|r| map_row(r, 20, |i, v| if i == 1 { "-inf".into() } else { v.into() })) => Want::Invalid(NonFinite, Some(22)), Want::Ok(&[(NonFinite, 1)], N - 1);
    m11_time_backwards: "a.csv", Reader::Imu, imu_with(|r| map_row(r, 50, |i, v| if i == 0 { "0.2".into() } else { v.into() })) => Want::Invalid(TimeBackwards, Some(52)), Want::Ok(&[(TimeBackwards, 1)], N - 1);
    m12_duplicated_stamp: "a.csv", Reader::Imu, imu_with(|r| map_row(r, 50, |i, v| if i == 0 { "0.49".into() } else { v.into() })) => Want::Invalid(DuplicateStamp, Some(52)), Want::Ok(&[(DuplicateStamp, 1)], N - 1);
    m13_gap: "a.csv", Reader::Imu, imu_with(|r| { r.drain(100..150); }) => Want::Ok(&[(Gap, 1)], N - 50), Want::Ok(&[(Gap, 1)], N - 50);
    m14_rate_jitter: "a.csv", Reader::Imu, imu_with(|r| for k in 0..r.len() { let t = k as f64 * 0.01 + 0.003 * (k as f64 * 1.7).sin(); map_row(r, k, |i, v| if i == 0 { format!("{t}") } else { v.into() }) }) => Want::Ok(&[(RateJitter, 1)], N), Want::Ok(&[(RateJitter, 1)], N);
    m15_accel_in_g: "a.csv", Reader::Imu, imu_with(|r| scale_cols(r, 4..7, 1.0 / 9.80665)) => Want::Invalid(AccelInG, None), Want::Ok(&[(AccelInG, 1)], N);
    m16_gyro_in_degrees: "a.csv", Reader::Imu, imu_with(|r| { for k in 0..r.len() { map_row(r, k, |i, v| if i == 3 { format!("{}", 60.0 + (k as f64).sin()) } else { v.into() }) } }) => Want::Invalid(GyroInDeg, None), Want::Ok(&[(GyroInDeg, 1)], N);
    m17_saturation: "a.csv", Reader::Imu, imu_with(|r| for k in 100..250 { map_row(r, k, |i, v| if i == 4 { "19.6".into() } else { v.into() }) }) => Want::Invalid(Saturation, Some(102)), Want::Ok(&[(Saturation, 1)], N);
    m18_constant_channel: "a.csv", Reader::Imu, imu_with(|r| for k in 0..r.len() { map_row(r, k, |i, v| if i == 2 { "0".into() } else { v.into() }) }) => Want::Ok(&[(ConstantChannel, 1)], N), Want::Ok(&[(ConstantChannel, 1)], N);
    m19_zero_interval: "a.csv", Reader::Imu, format!("{}\n0.01,0.01,0,0,0,0,0,-0.098\n0.02,0,0,0,0,0,0,-0.098\n0.03,0.01,0,0,0,0,0,-0.098\n", vimu_io::sequence::INCREMENT_HEADER).into_bytes() => Want::Invalid(BadInterval, Some(3)), Want::Ok(&[(BadInterval, 1)], 2);
    m20_negative_interval: "a.csv", Reader::Imu, format!("{}\n0.01,0.01,0,0,0,0,0,-0.098\n0.02,-0.01,0,0,0,0,0,-0.098\n", vimu_io::sequence::INCREMENT_HEADER).into_bytes() => Want::Invalid(BadInterval, Some(3)), Want::Ok(&[(BadInterval, 1)], 1);
    m21_binary_garbage: "a.csv", Reader::Imu, { let mut b = imu_with(|_| ()); b[200] = 0xff; b[201] = 0xfe; b } => Want::Parse(3), Want::Parse(3);
    m22_truncated_gzip: "a.csv.gz", Reader::Imu, { use std::io::Write; let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default()); e.write_all(&imu_with(|_| ())).unwrap(); let mut b = e.finish().unwrap(); b.truncate(b.len() / 2); b } => Want::Format("gzip"), Want::Format("gzip");
    m23_crlf_line_ends: "a.csv", Reader::Imu, String::from_utf8(imu_with(|_| ())).unwrap().replace('\n', "\r\n").into_bytes() => Want::Ok(&[], N), Want::Ok(&[], N);
    m24_byte_order_mark: "a.csv", Reader::Imu, [b"\xef\xbb\xbf".to_vec(), imu_with(|_| ())].concat() => Want::Ok(&[], N), Want::Ok(&[], N);
    m25_every_row_bad: "a.csv", Reader::Imu, format!("{RATE_HEADER}\n1,2,3\nx,1,1,1,1,1,1\n").into_bytes() => Want::Invalid(ShortRow, Some(2)), Want::Invalid(EmptyFile, None);
    m26_missing_file: "missing.csv", Reader::Imu, Vec::new() => Want::Io, Want::Io;
    m27_week_sow_without_week_column: "a.txt", Reader::Text({ let mut s = TextImuSpec::adis_csv(); s.time = vimu_io::formats::TimeInput::WeekSow; s }), imu_with(|_| ()) => Want::Options, Want::Options;
    m28_text_short_row_whitespace: "a.txt", Reader::Text(TextImuSpec::kf_gins()), b"0.01 0 0 0 0 0 -0.098\n0.02 0 0 0 0 -0.098\n0.03 0 0 0 0.001 0 -0.098\n".to_vec() => Want::Invalid(ShortRow, Some(2)), Want::Ok(&[(ShortRow, 1)], 2);
    m29_gnss_latitude_beyond_90: "g.csv", Reader::Gnss, gnss_with("1,95,114.3,20,0.02,0.02,0.05,fixed,20") => Want::Invalid(OutOfRange, Some(3)), Want::Ok(&[(OutOfRange, 1)], 2);
    m30_gnss_unknown_status: "g.csv", Reader::Gnss, gnss_with("1,30.5,114.3,20,0.02,0.02,0.05,great,20") => Want::Invalid(NonNumeric, Some(3)), Want::Ok(&[(NonNumeric, 1)], 2);
    m31_gnss_negative_std: "g.csv", Reader::Gnss, gnss_with("1,30.5,114.3,20,-0.02,0.02,0.05,float,20") => Want::Invalid(OutOfRange, Some(3)), Want::Ok(&[(OutOfRange, 1)], 2);
    m32_gnss_bad_satellite_count: "g.csv", Reader::Gnss, gnss_with("1,30.5,114.3,20,0.02,0.02,0.05,single,-3") => Want::Invalid(NonNumeric, Some(3)), Want::Ok(&[(NonNumeric, 1)], 2);
    m33_gnss_time_backwards: "g.csv", Reader::Gnss, gnss_with("-1,30.5,114.3,20,0.02,0.02,0.05,none,0") => Want::Invalid(TimeBackwards, Some(3)), Want::Ok(&[(TimeBackwards, 1)], 2);
    m34_gnss_short_row: "g.csv", Reader::Gnss, gnss_with("1,30.5,114.3") => Want::Invalid(ShortRow, Some(3)), Want::Ok(&[(ShortRow, 1)], 2);
    m35_truth_nan_yaw: "t.csv", Reader::Truth, format!("{}\n0,30,114,20,1,0,0,0,0,10\n1,30,114,20,1,0,0,0,0,nan\n", vimu_io::sequence::TRUTH_HEADER).into_bytes() => Want::Invalid(NonFinite, Some(3)), Want::Ok(&[(NonFinite, 1)], 1);
    m36_rtklib_bad_quality_flag: "s.pos", Reader::Rtklib, b"%  GPST latitude(deg) longitude(deg) height(m) Q ns sdn(m) sde(m) sdu(m)\n2025/07/08 19:34:18.499 40.1 -105.1 1601.4 1 21 0.01 0.01 0.01\n2025/07/08 19:34:18.749 40.1 -105.1 1601.4 9 21 0.01 0.01 0.01\n".to_vec() => Want::Invalid(NonNumeric, Some(3)), Want::Ok(&[(NonNumeric, 1)], 1);
    m37_rtklib_bad_date: "s.pos", Reader::Rtklib, b"2025/13/08 19:34:18.499 40.1 -105.1 1601.4 1 21 0.01 0.01 0.01\n2025/07/08 19:34:18.749 40.1 -105.1 1601.4 1 21 0.01 0.01 0.01\n".to_vec() => Want::Invalid(NonNumeric, Some(1)), Want::Ok(&[(NonNumeric, 1)], 1);
    m38_rtklib_utc_time: "s.pos", Reader::Rtklib, b"%  UTC latitude(deg) longitude(deg) height(m) Q ns sdn(m) sde(m) sdu(m)\n".to_vec() => Want::Parse(1), Want::Parse(1);
    m39_kfgins_gnss_extra_field: "g.txt", Reader::KfGinsGnss, b"1 30 114 20 0.1 0.1 0.2\n2 30 114 20 0.1 0.1 0.2 9\n".to_vec() => Want::Invalid(LongRow, Some(2)), Want::Ok(&[(LongRow, 1)], 1);
    m40_npy_wrong_magic: "a.npy", Reader::Npy, b"PK\x03\x04 not numpy".to_vec() => Want::Format("magic"), Want::Format("magic");
    m41_npy_float32: "a.npy", Reader::Npy, { let mut b = vimu_io::formats::npy_bytes(&vimu_core::ImuSeries::Rates(common::rates(4))); let i = b.windows(3).position(|w| w == b"<f8").unwrap(); b[i + 2] = b'4'; b } => Want::Format("'<f4'"), Want::Format("'<f4'");
    m42_npy_truncated_data: "a.npy", Reader::Npy, { let mut b = vimu_io::formats::npy_bytes(&vimu_core::ImuSeries::Rates(common::rates(4))); b.truncate(b.len() - 8); b } => Want::Format("data bytes"), Want::Format("data bytes");
    m43_imr_wrong_magic: "a.imr", Reader::Imr, vec![0u8; 600] => Want::Format("$IMURAW"), Want::Format("$IMURAW");
    m44_imr_zero_rate: "a.imr", Reader::Imr, vimu_io::formats::ImrHeader::new("x", 0.0, true, 1e-8, 1e-8).to_bytes().to_vec() => Want::Format("data rate"), Want::Format("data rate");
    m45_imr_cut_record: "a.imr", Reader::Imr, { let h = vimu_io::formats::ImrHeader::new("x", 100.0, false, 1e-6, 1e-6); let mut b = h.to_bytes().to_vec(); for k in 0..3i32 { b.extend_from_slice(&(k as f64 * 0.01).to_le_bytes()); for c in [k, 2, 3, 4, 5, -9_806_650] { b.extend_from_slice(&c.to_le_bytes()); } } b.truncate(b.len() - 10); b } => Want::Invalid(ShortRow, Some(3)), Want::Ok(&[(ShortRow, 1)], 2);
    m46_increments_need_two_stamps: "a.txt", Reader::Text(TextImuSpec::kf_gins()), b"0.01 0 0 0 0 0 -0.098\n".to_vec() => Want::Invalid(EmptyFile, None), Want::Invalid(EmptyFile, None);
    m47_static_start_is_not_saturation: "a.csv", Reader::Imu, imu_with(|r| for k in 0..r.len() { let w = if k < 150 { 7.29e-5 } else { 0.2 + 0.1 * (k as f64 * 0.1).sin() }; map_row(r, k, |i, v| if i == 3 { format!("{w}") } else { v.into() }) }) => Want::Ok(&[], N), Want::Ok(&[], N);
}

const _: () = assert!(NAMES.len() >= 30);

#[test]
fn docs_list_every_case() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/formats.md")).unwrap();
    for n in NAMES {
        assert!(
            doc.contains(&format!("`{n}`")),
            "docs/formats.md does not list {n}"
        );
    }
}

#[test]
fn column_map_errors_are_clear() {
    for (spec, msg) in [
        ("t,gyro_x,gyro_y,acc_x,acc_y,acc_z", "six IMU channels"),
        ("gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z", "time column"),
        ("t,gyro_x,gyro_y,gyro_z,dvel_x,dvel_y,dvel_z", "mix rates"),
        ("t,gyro_w,gyro_y,gyro_z,acc_x,acc_y,acc_z", "axis"),
        ("t,-t,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z", "negated"),
        ("t,dt,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z", "`dt` goes with"),
        ("t,foo,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z", "unknown column"),
    ] {
        let e = ColumnMap::parse(spec).unwrap_err();
        assert!(e.contains(msg), "{spec}: {e}");
    }
}
