//! Reading speed: one hour of 200 Hz IMU (720,000 rows) in the sequence CSV format, and the
//! same through the generic text reader.

use criterion::{Criterion, criterion_group, criterion_main};
use vimu_core::ImuSeries;

#[path = "../tests/common/mod.rs"]
mod common;

fn hour_of_200hz() -> ImuSeries {
    ImuSeries::Rates(common::rates(720_000))
}

/// CPU time of this process, every thread counted (the reader parses on all cores), ns:
/// user plus system time from Linux `/proc/self/stat`, in clock ticks of 10 ms. The
/// benchmark VM's two cores are shared, so wall time also counts other processes' work.
fn process_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name (which is in parentheses and may hold spaces).
    let rest = &s[s.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = f.get(11)?.parse::<u64>().ok()? + f.get(12)?.parse::<u64>().ok()?;
    Some(ticks * 10_000_000)
}

fn bench(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("vimu-io-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("imu_lowcost.csv");
    let series = hour_of_200hz();
    vimu_io::write_imu(&path, &series).unwrap();
    let mut g = c.benchmark_group("read_imu");
    g.sample_size(10);
    g.bench_function("sequence_csv_720k_rows", |b| {
        b.iter(|| {
            let s = vimu_io::read_imu(&path).unwrap();
            assert_eq!(s.len(), 720_000);
        })
    });
    if process_cpu_ns().is_some() {
        g.bench_function("sequence_csv_720k_rows_process_cpu_time", |b| {
            b.iter_custom(|iters| {
                let start = process_cpu_ns().unwrap_or(0);
                for _ in 0..iters {
                    assert_eq!(vimu_io::read_imu(&path).unwrap().len(), 720_000);
                }
                std::time::Duration::from_nanos(process_cpu_ns().unwrap_or(0).saturating_sub(start))
            })
        });
    }
    g.bench_function("generic_text_720k_rows", |b| {
        let spec = vimu_io::formats::TextImuSpec::adis_csv();
        let cfg = vimu_io::ValidationConfig::strict();
        b.iter(|| {
            let (s, _) = vimu_io::formats::read_text_imu(&path, &spec, &cfg).unwrap();
            assert_eq!(s.len(), 720_000);
        })
    });
    g.bench_function("write_sequence_csv_720k_rows", |b| {
        b.iter(|| vimu_io::write_imu(dir.join("w.csv"), &series).unwrap())
    });
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench);
criterion_main!(benches);
