//! Simulates the SmartPNT-like test sequence (Data09) and reports the simulator's speed and
//! the RMS difference per axis between the low-cost and the reference IMU, beside the
//! paper's Table III raw column, split into the low-cost sensor's own errors (low-cost minus
//! its ideal IMU) and the geometry (its ideal minus the reference's ideal IMU).
//!
//! `cargo run --release -p vimu-sim --example pair_diff -- [SCALE] [OUT]`
//! (SCALE 1.0 = the full 1783 s; OUT default: a temporary folder, removed afterwards);
//! `... -- SCALE physics [rigid] [nocontact] [noconstraint]` times MuJoCo and control alone.
//! `mujoco-mounts` anywhere after SCALE integrates the brackets inside MuJoCo (`model =
//! "mujoco"`) instead of beside it and steps the car at 1 kHz (`physics_hz = 1000`): the
//! simulator as it was before the linear mounts. `hz=N` steps the car at N Hz instead of the
//! model's rate, `integrator=NAME` (euler, euler-explicit, implicitfast, rk4) steps it with
//! that MuJoCo integrator, `noengine` takes the engine's shaking force and roll torque away
//! (the rate study of docs/simulator.md, "Physics rate").

use std::path::{Path, PathBuf};
use std::time::Instant;
use vimu_core::RateSample;
use vimu_io::{ImuRole, Sequence};
use vimu_sim::{SimContext, SuiteSpec};

fn rms(a: &[RateSample], b: &[RateSample], keep: &dyn Fn(usize) -> bool) -> ([f64; 3], [f64; 3]) {
    let (mut g, mut f, mut n) = ([0.0; 3], [0.0; 3], 0.0);
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        if !keep(k) {
            continue;
        }
        for i in 0..3 {
            g[i] += (x.gyro[i] - y.gyro[i]).powi(2);
            f[i] += (x.accel[i] - y.accel[i]).powi(2);
        }
        n += 1.0;
    }
    (g.map(|v| (v / n).sqrt()), f.map(|v| (v / n).sqrt()))
}

/// CPU time of this thread, s (`/proc/thread-self/schedstat`, first field in ns): on a
/// shared machine wall time counts other processes' work too.
fn thread_cpu_s() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|x| x.parse::<f64>().ok()))
        .map(|ns| ns * 1e-9)
        .unwrap_or(f64::NAN)
}

/// MuJoCo stepping and control alone (no splines, sensors or files), for the speed split.
/// `variants` take parts of the physics away to find what each costs (timing only: the car
/// does not drive as it should without them): `rigid` bolts both IMUs to the chassis (12
/// fewer DOF), `nocontact` disables contacts and gravity, `noconstraint` disables every
/// constraint (contacts, joint limits), leaving MuJoCo's unconstrained forward dynamics.
fn physics_only(sc: &vimu_sim::Scenario, root: &Path, seconds: f64, variants: &[String]) {
    use vimu_sim::rig::Platform;
    use vimu_sim::scenario::SensorRole;
    let file = root.join("vehicles/car.xml");
    let (mut lowcost, mut reference) = (
        sc.sensor(SensorRole::Lowcost).clone(),
        sc.sensor(SensorRole::Reference).clone(),
    );
    let mut flags = String::new();
    for v in variants {
        match v.as_str() {
            "rigid" => (lowcost.mount, reference.mount) = (None, None),
            "nocontact" => flags.push_str(r#"<flag contact="disable" gravity="disable"/>"#),
            "noconstraint" => flags.push_str(r#"<flag constraint="disable"/>"#),
            other => panic!("unknown physics variant {other:?} (rigid, nocontact, noconstraint)"),
        }
    }
    let mut template = std::fs::read_to_string(&file).unwrap();
    if !flags.is_empty() {
        let start = template
            .find("<option ")
            .expect("car.xml has an <option> element");
        let end = start + template[start..].find("/>").expect("<option .../> is empty");
        template.replace_range(end..end + 2, &format!(">{flags}</option>"));
    }
    let xml = vimu_sim::mjcf::complete(
        &template,
        &[("lowcost", &lowcost), ("reference", &reference)],
        sc.gnss.antenna_lever_arm_m,
        None,
    )
    .unwrap();
    let h = sc.origin.heading_deg.to_radians();
    let route = vimu_sim::route::Route::new(&sc.route, h);
    let model = vimu_sim::rig::RigModel {
        physics_hz: sc.physics_hz,
        integrator: sc.integrator,
        ..vimu_sim::rig::RigModel::new(&xml, &file, [&lowcost, &reference])
    };
    let mut car = vimu_sim::car::Car::new(&model, route, sc.road_class, sc.engine, h, [1, 2, 3, 4]).unwrap();
    let steps = (seconds * car.physics_hz() as f64) as usize;
    let (start, cpu0) = (Instant::now(), thread_cpu_s());
    for _ in 0..steps {
        car.step().unwrap();
    }
    let (wall, cpu) = (start.elapsed().as_secs_f64(), thread_cpu_s() - cpu0);
    println!(
        "physics only: {steps} steps in {wall:.2} s wall, {cpu:.2} s CPU = {:.0} steps per CPU s = {:.1} simulated s per CPU s ({:.1} per wall s)",
        steps as f64 / cpu,
        seconds / cpu,
        seconds / wall
    );
}

fn main() {
    let mut args: Vec<String> = std::env::args().collect();
    let mujoco_mounts = args.iter().any(|a| a == "mujoco-mounts");
    args.retain(|a| a != "mujoco-mounts");
    let hz: Option<u32> = args
        .iter()
        .find_map(|a| a.strip_prefix("hz=").map(|v| v.parse().expect("hz=N")));
    let integrator: Option<vimu_sim::scenario::Integrator> = args
        .iter()
        .find_map(|a| a.strip_prefix("integrator="))
        .map(|v| v.parse().unwrap_or_else(|e| panic!("integrator={e}")));
    let no_engine = args.iter().any(|a| a == "noengine");
    args.retain(|a| !a.starts_with("hz=") && !a.starts_with("integrator=") && a != "noengine");
    let scale: f64 = args
        .get(1)
        .map(|s| s.parse().expect("SCALE is a number"))
        .unwrap_or(1.0);
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
    let suite = SuiteSpec::load(&root.join("suites/smartpnt-like.toml")).expect("suite");
    let mut jobs = suite.jobs(1, scale, None).expect("jobs");
    let job = jobs
        .iter_mut()
        .find(|j| j.rel_dir == "test/Data09")
        .expect("Data09");
    if mujoco_mounts {
        job.scenario.physics_hz = Some(1000);
        for s in &mut job.scenario.sensor {
            if let Some(m) = &mut s.mount {
                m.model = vimu_sim::scenario::MountModel::Mujoco;
            }
        }
    }
    if let Some(hz) = hz {
        job.scenario.physics_hz = Some(hz);
    }
    if let Some(i) = integrator {
        job.scenario.integrator = Some(i);
    }
    if no_engine {
        job.scenario.engine.force_n = 0.0;
        job.scenario.engine.torque_nm = 0.0;
    }
    let job = &*job;
    let (out, temp) = match args.get(2) {
        Some(d) => (PathBuf::from(d), false),
        None => (
            std::env::temp_dir().join(format!("vimu-pair-diff-{}", std::process::id())),
            true,
        ),
    };
    let ctx = SimContext {
        base: root.join("suites"),
        scenarios_root: root.clone(),
    };
    if args.get(2).map(String::as_str) == Some("physics") {
        physics_only(&job.scenario, &root, job.duration_s, &args[3..]);
        return;
    }
    let (start, cpu0) = (Instant::now(), thread_cpu_s());
    vimu_sim::simulate_sequence(&job.scenario, &ctx, &out, job.duration_s, &mut |_| {}).expect("simulate");
    let (wall, cpu) = (start.elapsed().as_secs_f64(), thread_cpu_s() - cpu0);
    println!(
        "Data09 x {scale}: {:.0} s simulated in {wall:.1} s wall, {cpu:.1} s CPU = {:.1} simulated s per CPU s ({:.1} per wall s; MuJoCo car, 2 IMUs + ideal, GNSS, truth, CSV)",
        job.duration_s,
        job.duration_s / cpu,
        job.duration_s / wall
    );
    let seq = Sequence::open(&out).expect("open");
    let lo = seq.read_imu(ImuRole::Lowcost).unwrap().unwrap().to_rates();
    let re = seq.read_imu(ImuRole::Reference).unwrap().unwrap().to_rates();
    let id = seq.read_imu(ImuRole::Ideal).unwrap().unwrap().to_rates();
    let il = seq.read_imu(ImuRole::IdealLowcost).unwrap().unwrap().to_rates();
    let truth = seq.read_truth().unwrap().unwrap();
    let moving = |k: usize| truth[k + 1].vel_ned.norm() > 0.5;
    let all = |_: usize| true;
    let paper = ([0.1367, 0.2375, 0.2354], [0.2827, 1.1918, 1.2723]);
    for (label, keep) in [
        ("whole sequence", &all as &dyn Fn(usize) -> bool),
        ("moving only", &moving),
    ] {
        let (g, f) = rms(&lo, &re, keep);
        let (gi, fi) = rms(&re, &id, keep);
        println!("{label}:");
        for i in 0..3 {
            println!(
                "  accel {}: lowcost-reference {:.4} m/s^2 (paper I300 {:.4}); reference-ideal {:.4}",
                ["x", "y", "z"][i],
                f[i],
                paper.1[i],
                fi[i]
            );
        }
        for i in 0..3 {
            println!(
                "  gyro {}: lowcost-reference {:.4} deg/s = {:.5} rad/s (paper I300 {:.4}, read as deg/s); reference-ideal {:.5} deg/s",
                ["x", "y", "z"][i],
                g[i].to_degrees(),
                g[i],
                paper.0[i],
                gi[i].to_degrees()
            );
        }
        // lowcost − reference = (lowcost − its ideal) + (its ideal − the reference's ideal) +
        // (ideal − reference): the sensor's own errors, the geometry (site, axes, bracket).
        let (gs, fs) = rms(&lo, &il, keep);
        let (gg, fg) = rms(&il, &id, keep);
        for i in 0..3 {
            println!(
                "  split {}: accel sensor {:.4} / geometry {:.4} m/s^2; gyro sensor {:.4} / geometry {:.4} deg/s",
                ["x", "y", "z"][i],
                fs[i],
                fg[i],
                gs[i].to_degrees(),
                gg[i].to_degrees()
            );
        }
    }
    if temp {
        std::fs::remove_dir_all(&out).ok();
    }
}
