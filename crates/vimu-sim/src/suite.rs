//! Suites: many sequences from one file, with generated routes, seeds and shards.
//!
//! A suite file (`scenarios/suites/<name>.toml`) has a `[base]` table (a scenario without
//! name and route: origin, sensors, GNSS, road class...) and `[[sequence]]` entries with a
//! name, split (train/test), duration and the scenes the route must pass. Each entry's route
//! is generated from its seed ([`generate_route`]): a static start (engine off), then blocks
//! of road, one per scene, every asked scene once in a shuffled order before any repeats,
//! until the planned time is filled; so a shortened run (`scale`) still passes every scene.
//!
//! Jobs are the entries times `variants` (variant 0 keeps the entry's name, variant v is
//! `<name>-v0001`...), each with its own seed from the suite seed; shard K/N takes jobs
//! j with j mod N = K - 1, so N independent processes together write every sequence once.

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use crate::scenario::{Scenario, Scene, Segment};
use crate::sequence::SimContext;
use crate::{SimError, derive_seed};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuiteEntry {
    pub name: String,
    /// Sub-folder: "train" or "test".
    pub split: String,
    pub duration_s: f64,
    pub scenes: Vec<Scene>,
    /// Static (engine off) time at the start, s.
    #[serde(default = "default_static")]
    pub static_s: f64,
}

fn default_static() -> f64 {
    120.0
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuiteSpec {
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub seed: u64,
    /// A scenario without `name` and `route` (they come from each entry).
    pub base: toml::Table,
    pub sequence: Vec<SuiteEntry>,
}

/// Shard K of N (1-based K).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("shard {s:?}: write K/N with 1 <= K <= N, e.g. 3/8");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n): (usize, usize) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if k == 0 || n == 0 || k > n {
            return Err(bad());
        }
        Ok(Shard { index: k, count: n })
    }
}

impl Shard {
    pub fn all() -> Shard {
        Shard { index: 1, count: 1 }
    }
    pub fn takes(&self, job: usize) -> bool {
        job % self.count == self.index - 1
    }
}

/// One sequence to simulate.
#[derive(Clone, Debug, PartialEq)]
pub struct Job {
    pub index: usize,
    /// `split/name` below the output folder.
    pub rel_dir: String,
    pub scenario: Scenario,
    pub duration_s: f64,
}

/// What `vimu simulate --suite` asks for: a suite by name (a file `suites/<name>.toml` of the
/// scenarios folder) or path, its scales and variants, the seed, and the sensor overrides.
#[derive(Clone, Debug, PartialEq)]
pub struct SuiteRequest {
    /// A suite name, or a path ending in `.toml`.
    pub suite: String,
    /// The scenarios folder (holds `suites/`, `profiles/` and `vehicles/`).
    pub scenarios_root: PathBuf,
    pub scale: f64,
    /// The test split's scale (default `scale`).
    pub test_scale: Option<f64>,
    pub variants: usize,
    /// Replaces the suite's seed.
    pub seed: Option<u64>,
    /// Replaces every IMU's `thermal_scale`.
    pub thermal_scale: Option<f64>,
    /// Also write the low-cost IMU once per error source removed.
    pub oracle: bool,
    pub shard: Shard,
}

/// The jobs of a request, with where their relative paths point.
pub struct SuitePlan {
    pub suite: SuiteSpec,
    pub context: SimContext,
    /// This shard's jobs, the overrides applied.
    pub jobs: Vec<Job>,
}

impl SuiteRequest {
    /// A suite with every default: full length, one variant, its own seed, all shards.
    pub fn new(suite: &str, scenarios_root: &Path) -> Self {
        SuiteRequest {
            suite: suite.into(),
            scenarios_root: scenarios_root.to_path_buf(),
            scale: 1.0,
            test_scale: None,
            variants: 1,
            seed: None,
            thermal_scale: None,
            oracle: false,
            shard: Shard::all(),
        }
    }

    /// The suite file this request names.
    pub fn path(&self) -> PathBuf {
        if self.suite.ends_with(".toml") {
            PathBuf::from(&self.suite)
        } else {
            self.scenarios_root
                .join("suites")
                .join(format!("{}.toml", self.suite))
        }
    }

    /// Checks the scales, loads the suite and plans this shard's jobs.
    pub fn plan(&self) -> Result<SuitePlan, SimError> {
        let test_scale = self.test_scale.unwrap_or(self.scale);
        for (name, v) in [("scale", self.scale), ("test scale", test_scale)] {
            if !(v.is_finite() && v > 0.0 && v <= 1.0) {
                return Err(SimError::Invalid(format!("{name} {v} must be within (0, 1]")));
            }
        }
        let path = self.path();
        let suite = SuiteSpec::load(&path)?;
        let context = SimContext {
            base: path.parent().unwrap_or(Path::new(".")).to_path_buf(),
            scenarios_root: self.scenarios_root.clone(),
        };
        let mut jobs = suite.jobs_scaled(self.variants, self.scale, test_scale, self.seed)?;
        jobs.retain(|j| self.shard.takes(j.index));
        for job in &mut jobs {
            job.scenario.override_sensors(self.thermal_scale, self.oracle);
        }
        Ok(SuitePlan { suite, context, jobs })
    }
}

impl SuiteSpec {
    pub fn load(path: &Path) -> Result<SuiteSpec, SimError> {
        let err = |what: String| SimError::Scenario {
            file: path.to_path_buf(),
            what,
        };
        let text = std::fs::read_to_string(path).map_err(|e| err(format!("cannot read: {e}")))?;
        let s: SuiteSpec = toml::from_str(&text).map_err(|e| err(e.to_string()))?;
        if s.sequence.is_empty() {
            return Err(err("no [[sequence]] entries".into()));
        }
        for (i, e) in s.sequence.iter().enumerate() {
            let ok = e.duration_s.is_finite() && e.duration_s > 0.0 && e.static_s.is_finite();
            if !(ok && e.static_s >= 0.0 && e.static_s < e.duration_s) {
                return Err(err(format!(
                    "sequence {} ({}): need duration_s > 0 and 0 <= static_s < duration_s",
                    i + 1,
                    e.name
                )));
            }
            if e.scenes.is_empty() || e.name.trim().is_empty() || e.name.contains(['/', '\\']) {
                return Err(err(format!(
                    "sequence {}: needs a plain name and at least one scene",
                    i + 1
                )));
            }
            if !["train", "test", "val"].contains(&e.split.as_str()) {
                return Err(err(format!(
                    "sequence {} ({}): split {:?} must be train, test or val",
                    i + 1,
                    e.name,
                    e.split
                )));
            }
        }
        // The base must make a valid scenario once a name and a route are added.
        s.scenario_for(&s.sequence[0], 0, 1.0, s.seed)
            .map_err(|e| match e {
                SimError::Scenario { what, .. } => err(format!("[base]: {what}")),
                other => other,
            })?;
        Ok(s)
    }

    /// All jobs of the suite (entries × variants), before sharding.
    pub fn jobs(&self, variants: usize, scale: f64, seed: Option<u64>) -> Result<Vec<Job>, SimError> {
        self.jobs_scaled(variants, scale, scale, seed)
    }

    /// The same, the `test` split shortened by `test_scale` and the others by `scale`: a quick
    /// training set with a full-length test sequence. A sequence made at a scale is the same
    /// whichever function made it.
    pub fn jobs_scaled(
        &self,
        variants: usize,
        scale: f64,
        test_scale: f64,
        seed: Option<u64>,
    ) -> Result<Vec<Job>, SimError> {
        let seed = seed.unwrap_or(self.seed);
        let mut out = Vec::new();
        for v in 0..variants.max(1) {
            for e in &self.sequence {
                let index = out.len();
                let scale = if e.split == "test" { test_scale } else { scale };
                let name = if v == 0 {
                    e.name.clone()
                } else {
                    format!("{}-v{v:04}", e.name)
                };
                let sc = self.scenario_for(e, v, scale, seed)?;
                let sc = Scenario {
                    name: name.clone(),
                    ..sc
                };
                out.push(Job {
                    index,
                    rel_dir: format!("{}/{}", e.split, name),
                    duration_s: e.duration_s * scale,
                    scenario: sc,
                });
            }
        }
        Ok(out)
    }

    fn scenario_for(
        &self,
        e: &SuiteEntry,
        variant: usize,
        scale: f64,
        seed: u64,
    ) -> Result<Scenario, SimError> {
        let name_hash = e.name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
            (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
        });
        let seq_seed = derive_seed(derive_seed(seed, name_hash), variant as u64);
        let route = generate_route(e, scale, seq_seed);
        let mut t = self.base.clone();
        // One physical unit per sensor role across the whole suite (and its variants), as in a
        // real data set: same calibration residuals, new turn-on biases every sequence.
        if let Some(toml::Value::Array(sensors)) = t.get_mut("sensor") {
            for (k, s) in sensors.iter_mut().enumerate() {
                if let toml::Value::Table(s) = s {
                    let unit = derive_seed(derive_seed(seed, 0x756e_6974), k as u64) >> 1;
                    s.entry("unit_seed").or_insert(toml::Value::Integer(unit as i64));
                }
            }
        }
        t.insert("name".into(), e.name.clone().into());
        t.insert("seed".into(), toml::Value::Integer((seq_seed >> 1) as i64));
        t.insert("duration_s".into(), (e.duration_s * scale).into());
        t.insert(
            "route".into(),
            toml::Value::try_from(&route).map_err(|e| SimError::Invalid(e.to_string()))?,
        );
        let text = toml::to_string(&t).map_err(|e| SimError::Invalid(e.to_string()))?;
        Scenario::from_toml_str(&text, Path::new(&format!("{}:{}", self.name, e.name)))
    }
}

fn straight(len: f64, kmh: f64, grade: f64, scene: Scene) -> Segment {
    Segment::Straight {
        length_m: len,
        speed_kmh: kmh,
        grade_pct: grade,
        scene,
    }
}

fn turn(angle: f64, radius: f64, kmh: f64, scene: Scene) -> Segment {
    Segment::Turn {
        angle_deg: angle,
        radius_m: radius,
        speed_kmh: kmh,
        grade_pct: 0.0,
        scene,
    }
}

fn seg_time(s: &Segment) -> f64 {
    match *s {
        Segment::Static { duration_s } | Segment::Stop { duration_s } => duration_s,
        Segment::Straight {
            length_m, speed_kmh, ..
        } => length_m / (speed_kmh / 3.6),
        Segment::Turn {
            angle_deg,
            radius_m,
            speed_kmh,
            ..
        } => {
            let v = (speed_kmh / 3.6).min((2.5 * radius_m).sqrt());
            angle_deg.to_radians().abs() * radius_m / v
        }
    }
}

/// One block of road in a scene, roughly `target` seconds long at plan speed.
fn block(scene: Scene, target: f64, scale: f64, rng: &mut ChaCha8Rng, out: &mut Vec<Segment>) {
    let start = out.len();
    let time = |out: &[Segment]| out[start..].iter().map(seg_time).sum::<f64>();
    let side = |rng: &mut ChaCha8Rng| if rng.random::<bool>() { 1.0 } else { -1.0 };
    let sl = |a: f64, b: f64, rng: &mut ChaCha8Rng| (rng.random_range(a..b) * scale).max(8.0);
    match scene {
        Scene::Tunnel => {
            // Open approach, the tunnel, open exit.
            let v = rng.random_range(50.0..70.0);
            out.push(straight(sl(80.0, 150.0, rng), v, 0.0, Scene::OpenSky));
            let tl = (v / 3.6 * target * 0.7).max(40.0);
            out.push(straight(tl, v, rng.random_range(-2.0..2.0), Scene::Tunnel));
            out.push(straight(sl(80.0, 150.0, rng), v, 0.0, Scene::OpenSky));
        }
        Scene::Elevated => {
            let v = rng.random_range(55.0..75.0);
            let ramp = sl(120.0, 200.0, rng);
            let g = rng.random_range(3.5..6.0);
            out.push(straight(ramp, v * 0.8, g, Scene::Elevated));
            while time(out) < target * 0.8 {
                out.push(straight(sl(300.0, 900.0, rng), v, 0.0, Scene::Elevated));
                let r = rng.random_range(200.0..500.0);
                out.push(turn(
                    side(rng) * rng.random_range(10.0..35.0),
                    r,
                    v,
                    Scene::Elevated,
                ));
            }
            out.push(straight(ramp, v * 0.8, -g, Scene::Elevated));
        }
        Scene::Urban => {
            while time(out) < target {
                out.push(straight(
                    sl(120.0, 400.0, rng),
                    rng.random_range(30.0..50.0),
                    0.0,
                    scene,
                ));
                if rng.random::<f64>() < 0.4 {
                    out.push(Segment::Stop {
                        duration_s: (rng.random_range(8.0..45.0) * scale).max(2.0),
                    });
                }
                let r = rng.random_range(10.0..20.0);
                out.push(turn(side(rng) * 90.0, r, 20.0, scene));
            }
        }
        Scene::Trees => {
            while time(out) < target {
                out.push(straight(
                    sl(200.0, 600.0, rng),
                    rng.random_range(35.0..55.0),
                    0.0,
                    scene,
                ));
                let r = rng.random_range(60.0..200.0);
                out.push(turn(side(rng) * rng.random_range(20.0..70.0), r, 45.0, scene));
                if rng.random::<f64>() < 0.15 {
                    out.push(Segment::Stop {
                        duration_s: (rng.random_range(5.0..30.0) * scale).max(2.0),
                    });
                }
            }
        }
        Scene::OpenSky => {
            while time(out) < target {
                let g = if rng.random::<f64>() < 0.4 {
                    rng.random_range(-4.0..4.0)
                } else {
                    0.0
                };
                out.push(straight(
                    sl(300.0, 1500.0, rng),
                    rng.random_range(50.0..80.0),
                    g,
                    scene,
                ));
                let r = rng.random_range(120.0..400.0);
                out.push(turn(side(rng) * rng.random_range(15.0..90.0), r, 70.0, scene));
            }
        }
    }
}

/// The route of a suite entry: static start, then scene blocks until the planned time (92 %
/// of the duration, as acceleration phases and stops add time) is filled; a final stop.
pub fn generate_route(e: &SuiteEntry, scale: f64, seed: u64) -> Vec<Segment> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let duration = e.duration_s * scale;
    let mut out = vec![Segment::Static {
        duration_s: e.static_s * scale,
    }];
    let drive = 0.92 * duration - e.static_s * scale;
    // Block length: the driving time shared by the asked scenes, two or three rounds.
    let rounds = if drive > 900.0 { 3.0 } else { 1.0 };
    let share = |s: Scene| match s {
        Scene::Tunnel => 0.4,
        Scene::OpenSky => 1.3,
        _ => 1.0,
    };
    let total: f64 = e.scenes.iter().map(|&s| share(s)).sum();
    let mut first = e.scenes.clone();
    first.shuffle(&mut rng);
    let mut order: Vec<Scene> = first;
    let mut planned = 0.0;
    let mut i = 0;
    // Every asked scene once before the time may run out.
    while planned < drive || i < e.scenes.len() {
        if i >= order.len() {
            let mut more = e.scenes.clone();
            more.shuffle(&mut rng);
            if more.first() == order.last() && more.len() > 1 {
                more.swap(0, 1);
            }
            order.extend(more);
        }
        let scene = order[i];
        let target = (drive / rounds * share(scene) / total * rng.random_range(0.8..1.2)).max(4.0);
        let start = out.len();
        block(scene, target, scale.max(0.02), &mut rng, &mut out);
        planned += out[start..].iter().map(seg_time).sum::<f64>();
        i += 1;
    }
    out.push(Segment::Stop { duration_s: 1.0 });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_jobs() {
        let shards: Vec<Shard> = (1..=3).map(|k| format!("{k}/3").parse().unwrap()).collect();
        for j in 0..20 {
            assert_eq!(shards.iter().filter(|s| s.takes(j)).count(), 1);
        }
        assert!("0/3".parse::<Shard>().is_err());
        assert!("4/3".parse::<Shard>().is_err());
        assert!("x".parse::<Shard>().is_err());
    }

    #[test]
    fn generated_routes_pass_every_scene_even_when_scaled() {
        let e = SuiteEntry {
            name: "Data08".into(),
            split: "train".into(),
            duration_s: 912.0,
            scenes: vec![
                Scene::OpenSky,
                Scene::Urban,
                Scene::Trees,
                Scene::Elevated,
                Scene::Tunnel,
            ],
            static_s: 60.0,
        };
        for scale in [1.0, 0.1] {
            let r = generate_route(&e, scale, 5);
            let route = crate::route::Route::new(&r, 0.0);
            let spans = route.scene_spans();
            for s in &e.scenes {
                assert!(spans.iter().any(|x| x.2 == *s), "scale {scale}: no {s:?}");
            }
            // The planned time covers most of the duration but not much more.
            let t = route.nominal_time();
            assert!(
                t > 0.85 * e.duration_s * scale && t < 1.6 * e.duration_s * scale,
                "{t}"
            );
            assert_eq!(r, generate_route(&e, scale, 5));
            assert_ne!(r, generate_route(&e, scale, 6));
        }
    }
}
