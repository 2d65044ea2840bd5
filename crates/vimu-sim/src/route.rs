//! The route as a path in the local horizontal plane (north, east metres from the origin)
//! parameterized by arc length, with its elevation, speed plan, stops and scenes.
//!
//! Straights and circular arcs join with continuous heading. Grades change over a 30 m
//! vertical curve (the grade ramps linearly across each segment boundary), so the road has
//! continuous slope. The speed plan is the segment speed, capped in turns by a lateral
//! acceleration of 2.5 m/s², and by the braking curve `sqrt(v_j² + 2 a (s_j - s))` toward
//! every slower segment and every stop ahead.

use crate::scenario::{Scene, Segment};

/// Lateral acceleration the speed plan allows in turns, m/s².
const A_LAT: f64 = 2.5;
/// Planned deceleration toward slower segments and stops, m/s².
pub const A_DEC: f64 = 1.2;
/// Length of the vertical curve at grade changes, m.
const VERTICAL_CURVE_M: f64 = 30.0;

#[derive(Clone, Copy, Debug, PartialEq)]
struct Piece {
    s0: f64,
    len: f64,
    /// Start point (north, east), m.
    p0: [f64; 2],
    /// Start heading, rad from north toward east.
    psi0: f64,
    /// Curvature, 1/m; positive turns right.
    kappa: f64,
    /// Planned speed, m/s.
    speed: f64,
    scene: Scene,
}

impl Piece {
    fn at(&self, ds: f64) -> ([f64; 2], f64) {
        let psi = self.psi0 + self.kappa * ds;
        if self.kappa.abs() < 1e-12 {
            let (s, c) = self.psi0.sin_cos();
            ([self.p0[0] + c * ds, self.p0[1] + s * ds], psi)
        } else {
            let k = self.kappa;
            (
                [
                    self.p0[0] + (psi.sin() - self.psi0.sin()) / k,
                    self.p0[1] + (self.psi0.cos() - psi.cos()) / k,
                ],
                psi,
            )
        }
    }
}

/// A stop on the route: the vehicle halts at `s` and waits `duration` seconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StopPoint {
    pub s: f64,
    pub duration: f64,
    /// Engine off while waiting (a static segment).
    pub engine_off: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Route {
    pieces: Vec<Piece>,
    stops: Vec<StopPoint>,
    /// Grade changes: (centre s, grade step) and the grade at s = 0.
    grade_steps: Vec<(f64, f64)>,
    /// Prefix sums over grade_steps of dg and dg * s_i for the elevation integral.
    prefix_dg: Vec<f64>,
    prefix_dgs: Vec<f64>,
    length: f64,
    nominal_time: f64,
}

impl Route {
    pub fn new(segments: &[Segment], heading0: f64) -> Route {
        let mut pieces: Vec<Piece> = Vec::new();
        let mut stops = Vec::new();
        let mut grades: Vec<(f64, f64)> = Vec::new(); // (segment start s, grade)
        let (mut s, mut p, mut psi) = (0.0, [0.0, 0.0], heading0);
        let mut nominal = 0.0;
        for seg in segments {
            match *seg {
                Segment::Static { duration_s } | Segment::Stop { duration_s } => {
                    stops.push(StopPoint {
                        s,
                        duration: duration_s,
                        engine_off: matches!(seg, Segment::Static { .. }),
                    });
                    nominal += duration_s;
                }
                Segment::Straight {
                    length_m,
                    speed_kmh,
                    grade_pct,
                    scene,
                } => {
                    let piece = Piece {
                        s0: s,
                        len: length_m,
                        p0: p,
                        psi0: psi,
                        kappa: 0.0,
                        speed: speed_kmh / 3.6,
                        scene,
                    };
                    grades.push((s, grade_pct / 100.0));
                    (p, psi) = piece.at(length_m);
                    s += length_m;
                    nominal += length_m / piece.speed;
                    pieces.push(piece);
                }
                Segment::Turn {
                    angle_deg,
                    radius_m,
                    speed_kmh,
                    grade_pct,
                    scene,
                } => {
                    let len = angle_deg.to_radians().abs() * radius_m;
                    let speed = (speed_kmh / 3.6).min((A_LAT * radius_m).sqrt());
                    let piece = Piece {
                        s0: s,
                        len,
                        p0: p,
                        psi0: psi,
                        kappa: angle_deg.signum() / radius_m,
                        speed,
                        scene,
                    };
                    grades.push((s, grade_pct / 100.0));
                    (p, psi) = piece.at(len);
                    s += len;
                    nominal += len / speed;
                    pieces.push(piece);
                }
            }
        }
        if pieces.is_empty() {
            // A route of stops only: a zero-length straight keeps every query defined.
            pieces.push(Piece {
                s0: 0.0,
                len: 0.0,
                p0: [0.0, 0.0],
                psi0: heading0,
                kappa: 0.0,
                speed: 0.0,
                scene: Scene::OpenSky,
            });
        }
        let mut grade_steps = Vec::new();
        let mut prev = 0.0;
        for &(s0, g) in &grades {
            if g != prev {
                grade_steps.push((s0, g - prev));
                prev = g;
            }
        }
        let mut prefix_dg = vec![0.0];
        let mut prefix_dgs = vec![0.0];
        for &(si, dg) in &grade_steps {
            prefix_dg.push(prefix_dg.last().unwrap() + dg);
            prefix_dgs.push(prefix_dgs.last().unwrap() + dg * si);
        }
        Route {
            pieces,
            stops,
            grade_steps,
            prefix_dg,
            prefix_dgs,
            length: s,
            nominal_time: nominal,
        }
    }

    pub fn length(&self) -> f64 {
        self.length
    }

    /// Time to drive the route at the planned speeds plus all stops (no acceleration phases).
    pub fn nominal_time(&self) -> f64 {
        self.nominal_time
    }

    pub fn stops(&self) -> &[StopPoint] {
        &self.stops
    }

    fn piece(&self, s: f64) -> &Piece {
        let i = self.pieces.partition_point(|p| p.s0 <= s);
        &self.pieces[i.saturating_sub(1)]
    }

    /// Point (north, east) and heading at arc length s; beyond the ends the path continues
    /// straight along the end headings.
    pub fn point(&self, s: f64) -> ([f64; 2], f64) {
        let first = &self.pieces[0];
        if s < 0.0 {
            let (sn, cs) = first.psi0.sin_cos();
            return ([first.p0[0] + cs * s, first.p0[1] + sn * s], first.psi0);
        }
        let pc = self.piece(s);
        if s > pc.s0 + pc.len {
            let (p, psi) = pc.at(pc.len);
            let d = s - pc.s0 - pc.len;
            let (sn, cs) = psi.sin_cos();
            return ([p[0] + cs * d, p[1] + sn * d], psi);
        }
        pc.at(s - pc.s0)
    }

    /// Curvature at s, 1/m.
    pub fn curvature(&self, s: f64) -> f64 {
        if s < 0.0 || s > self.length {
            0.0
        } else {
            self.piece(s).kappa
        }
    }

    /// Arc length of the path point nearest to `p`, found by Newton steps from `guess`.
    pub fn project(&self, p: [f64; 2], guess: f64) -> f64 {
        let mut s = guess;
        for _ in 0..4 {
            let (q, psi) = self.point(s);
            let (sn, cs) = psi.sin_cos();
            let (dn, de) = (p[0] - q[0], p[1] - q[1]);
            let along = dn * cs + de * sn;
            let across = -dn * sn + de * cs;
            let k = self.curvature(s);
            // d/ds of (p - r(s))·t(s) = -1 + κ (p - r)·n with n the right normal.
            let denom = (1.0 - k * across).max(0.2);
            s += along / denom;
            if along.abs() < 1e-6 {
                break;
            }
        }
        s
    }

    /// Road elevation above the start (up, m) and grade (dz/ds) at s.
    pub fn elevation(&self, s: f64) -> (f64, f64) {
        let l = VERTICAL_CURVE_M;
        // Steps whose ramp has ended (s_i + L/2 <= s) contribute dg (s - s_i) exactly; at
        // most a few are still ramping and are summed directly.
        let done = self.grade_steps.partition_point(|&(si, _)| si + 0.5 * l <= s);
        let mut z = s * self.prefix_dg[done] - self.prefix_dgs[done];
        let mut g = self.prefix_dg[done];
        for &(si, dg) in &self.grade_steps[done..] {
            let u = (s - si) / l + 0.5;
            if u <= 0.0 {
                break;
            }
            z += dg * l * 0.5 * u * u;
            g += dg * u;
        }
        (z, g)
    }

    /// Planned speed of the stretch at s (no look-ahead), m/s.
    pub fn segment_speed(&self, s: f64) -> f64 {
        if s >= self.length {
            0.0
        } else {
            self.piece(s.max(0.0)).speed
        }
    }

    /// Speed plan at s: the stretch's speed capped by braking curves toward slower stretches
    /// ahead, the end of the route and, if given, the next stop.
    pub fn planned_speed(&self, s: f64, next_stop: Option<f64>) -> f64 {
        let brake = |sj: f64, vj: f64| (vj * vj + 2.0 * A_DEC * (sj - s).max(0.0)).sqrt();
        let mut v = self.segment_speed(s).min(brake(self.length, 0.0));
        if let Some(st) = next_stop {
            v = v.min(brake(st, 0.0));
        }
        let i = self.pieces.partition_point(|p| p.s0 <= s.max(0.0));
        // A piece farther than v²/(2a) cannot lower the plan (its braking curve is above v
        // there), and v only falls along the scan.
        for pc in &self.pieces[i..] {
            if pc.s0 - s > v * v / (2.0 * A_DEC) {
                break;
            }
            v = v.min(brake(pc.s0, pc.speed));
        }
        v
    }

    /// Scene at arc length s (before the route: its first scene; after: its last).
    pub fn scene(&self, s: f64) -> Scene {
        if s > self.length {
            self.pieces.last().map(|p| p.scene).unwrap_or(Scene::OpenSky)
        } else {
            self.piece(s.max(0.0)).scene
        }
    }

    /// Arc-length intervals of each scene, merged where consecutive pieces share one.
    pub fn scene_spans(&self) -> Vec<(f64, f64, Scene)> {
        let mut out: Vec<(f64, f64, Scene)> = Vec::new();
        for p in &self.pieces {
            match out.last_mut() {
                Some(last) if last.2 == p.scene => last.1 = p.s0 + p.len,
                _ => out.push((p.s0, p.s0 + p.len, p.scene)),
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn straight(len: f64, kmh: f64, grade: f64, scene: Scene) -> Segment {
        Segment::Straight {
            length_m: len,
            speed_kmh: kmh,
            grade_pct: grade,
            scene,
        }
    }

    #[test]
    fn square_loop_closes() {
        // Four straights and four right turns of 90° make a closed loop back at the start.
        let mut segs = Vec::new();
        for _ in 0..4 {
            segs.push(straight(100.0, 36.0, 0.0, Scene::OpenSky));
            segs.push(Segment::Turn {
                angle_deg: 90.0,
                radius_m: 20.0,
                speed_kmh: 20.0,
                grade_pct: 0.0,
                scene: Scene::Urban,
            });
        }
        let r = Route::new(&segs, 0.3);
        let (p, psi) = r.point(r.length());
        assert!(p[0].abs() < 1e-9 && p[1].abs() < 1e-9, "{p:?}");
        assert!((psi - 0.3 - 2.0 * std::f64::consts::PI).abs() < 1e-12);
        let expect = 400.0 + 4.0 * std::f64::consts::FRAC_PI_2 * 20.0;
        assert!((r.length() - expect).abs() < 1e-9);
        // Projection recovers the arc length of points on and beside the path.
        for s in [5.0, 110.0, 131.4, 300.0] {
            let (q, psi) = r.point(s);
            let off = [q[0] - 1.5 * psi.sin(), q[1] + 1.5 * psi.cos()];
            assert!((r.project(off, s - 2.0) - s).abs() < 1e-6, "s {s}");
        }
    }

    #[test]
    fn elevation_integrates_the_smoothed_grade() {
        let segs = [
            straight(200.0, 36.0, 0.0, Scene::OpenSky),
            straight(300.0, 36.0, 5.0, Scene::Elevated),
            straight(200.0, 36.0, 0.0, Scene::Elevated),
            straight(300.0, 36.0, -5.0, Scene::OpenSky),
            straight(100.0, 36.0, 0.0, Scene::OpenSky),
        ];
        let r = Route::new(&segs, 0.0);
        // Net climb 300 m at 5 % = 15 m, back down to 0.
        assert!((r.elevation(600.0).0 - 15.0).abs() < 1e-9);
        assert!(r.elevation(1090.0).0.abs() < 1e-9);
        // Grade is the derivative of elevation (central difference) everywhere.
        for k in 0..220 {
            let s = k as f64 * 5.0 + 0.3;
            let d = 1e-3;
            let fd = (r.elevation(s + d).0 - r.elevation(s - d).0) / (2.0 * d);
            assert!((fd - r.elevation(s).1).abs() < 1e-6, "s {s}");
        }
        assert_eq!(r.scene(250.0), Scene::Elevated);
        assert_eq!(r.scene_spans().len(), 3);
    }

    #[test]
    fn speed_plan_brakes_for_stops_and_turns() {
        let segs = [
            straight(500.0, 54.0, 0.0, Scene::OpenSky),
            Segment::Stop { duration_s: 10.0 },
            straight(100.0, 54.0, 0.0, Scene::OpenSky),
            Segment::Turn {
                angle_deg: -90.0,
                radius_m: 10.0,
                speed_kmh: 50.0,
                grade_pct: 0.0,
                scene: Scene::Urban,
            },
        ];
        let r = Route::new(&segs, 0.0);
        assert!((r.planned_speed(100.0, Some(500.0)) - 15.0).abs() < 1e-12);
        // 20 m before the stop: sqrt(2 a 20).
        let v = r.planned_speed(480.0, Some(500.0));
        assert!((v - (2.0 * A_DEC * 20.0f64).sqrt()).abs() < 1e-9, "{v}");
        // Turn speed capped by lateral acceleration: sqrt(2.5 * 10) = 5 m/s.
        assert!((r.planned_speed(601.0, None) - 5.0).abs() < 1e-9);
        let v = r.planned_speed(560.0, None);
        assert!((v - (25.0 + 2.0 * A_DEC * 40.0f64).sqrt()).abs() < 1e-9, "{v}");
    }
}
