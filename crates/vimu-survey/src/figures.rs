//! Survey figures: a cross-section through a building and the clouds coloured by thickness.

use std::path::Path;

use nalgebra::Vector3;
use vimu_io::lidar::Plane;
use vimu_report::{Figure, Panel, Series};

use crate::{StreamResult, SurveyError, enu};

/// Most points drawn per panel (every k-th point beyond that).
const MAX_DRAWN: usize = 10_000;

fn thin<T: Copy>(v: &[T]) -> Vec<T> {
    let k = v.len().div_ceil(MAX_DRAWN).max(1);
    v.iter().step_by(k).copied().collect()
}

/// Axis along a structure's ridge (two roof planes) or its length (its end faces), horizontal.
fn structure_axis(planes: &[Plane], structure: &str) -> Option<Vector3<f64>> {
    let own: Vec<&Plane> = planes
        .iter()
        .filter(|p| p.name.strip_prefix(structure).is_some_and(|r| r.starts_with('/')))
        .collect();
    let roofs: Vec<&&Plane> = own.iter().filter(|p| p.name.contains("roof")).collect();
    if roofs.len() >= 2 {
        let a = roofs[0].normal.cross(&roofs[1].normal);
        if a.norm() > 1e-3 {
            return Some(Vector3::new(a.x, a.y, 0.0).normalize());
        }
    }
    own.iter()
        .find(|p| p.name.ends_with("/end_front"))
        .map(|p| Vector3::new(p.normal.x, p.normal.y, 0.0).normalize())
}

/// A slice `half_width` m either side of the structure's centre across its ridge: the
/// points of every stream in (across, up), one panel per stream; and, below, the distance of
/// the slice's roof points to their fitted roof plane, where a few centimetres of thickness
/// show.
pub fn cross_section(
    results: &[&StreamResult],
    planes: &[Plane],
    structure: &str,
    half_width: f64,
    stem: &Path,
) -> Result<(), SurveyError> {
    let axis = structure_axis(planes, structure)
        .ok_or_else(|| SurveyError::Input(format!("no roof or end planes of a structure {structure:?}")))?;
    let ids: Vec<i32> = planes
        .iter()
        .filter(|p| p.name.strip_prefix(structure).is_some_and(|r| r.starts_with('/')))
        .map(|p| p.id)
        .collect();
    let roof_ids: Vec<i32> = planes
        .iter()
        .filter(|p| ids.contains(&p.id) && p.name.contains("roof"))
        .map(|p| p.id)
        .collect();
    let first = results
        .first()
        .ok_or_else(|| SurveyError::Input("no clouds to draw".into()))?;
    let own: Vec<Vector3<f64>> = first
        .cloud
        .iter()
        .filter(|p| ids.contains(&p.target))
        .map(|p| p.ned)
        .collect();
    if own.is_empty() {
        return Err(SurveyError::Input(format!("no returns on {structure:?}")));
    }
    let c = own.iter().sum::<Vector3<f64>>() / own.len() as f64;
    let across = Vector3::new(-axis.y, axis.x, 0.0);
    let reach = own.iter().map(|p| (p - c).dot(&across).abs()).fold(0.0, f64::max) + 4.0;
    let mut section = Vec::new();
    let mut profile = Vec::new();
    for r in results {
        let mut pts = Vec::new();
        let mut res = Vec::new();
        for p in &r.cloud {
            let d = p.ned - c;
            let x = d.dot(&across);
            if d.dot(&axis).abs() > half_width || x.abs() > reach {
                continue;
            }
            pts.push((x, -p.ned.z));
            if roof_ids.contains(&p.target) {
                res.push((x, 100.0 * r.residual(p)));
            }
        }
        let roofs = r
            .planes
            .iter()
            .filter(|s| roof_ids.contains(&s.id))
            .map(|s| format!("{:.1}", 100.0 * s.rms_m))
            .collect::<Vec<_>>()
            .join(" / ");
        section.push(
            Panel::new(
                format!("{}: {structure}", r.name),
                "across the ridge (m)",
                "height (m)",
            )
            .with(Series::scatter("", pts)),
        );
        profile.push(
            Panel::new(
                format!("{}: roof RMS {roofs} cm", r.name),
                "across the ridge (m)",
                "distance to the roof fit (cm)",
            )
            .with(Series::scatter("", res)),
        );
    }
    let cols = results.len().max(1);
    let mut panels = section;
    panels.extend(profile);
    Figure::grid(panels, cols).save(stem)?;
    Ok(())
}

/// Top views of the points on known planes, one panel per stream, coloured by their distance
/// to their plane's fit.
pub fn clouds(results: &[&StreamResult], stem: &Path) -> Result<(), SurveyError> {
    // Drawn in this order, the worst on top so that a few bad points still show; palette
    // slots green, blue, amber, red.
    let classes: [(&str, f64, f64, usize); 4] = [
        ("< 2 cm", 0.0, 0.02, 1),
        ("2-5 cm", 0.02, 0.05, 3),
        ("5-10 cm", 0.05, 0.10, 2),
        (">= 10 cm", 0.10, f64::INFINITY, 0),
    ];
    let mut panels = Vec::new();
    for r in results {
        let on: Vec<(f64, f64, f64)> = thin(
            &r.cloud
                .iter()
                .filter(|p| p.target > 0)
                .map(|p| {
                    let e = enu(&p.ned);
                    (e[0], e[1], r.residual(p).abs())
                })
                .collect::<Vec<_>>(),
        );
        let all = r.group("buildings").map_or(f64::NAN, |g| 100.0 * g.rms_m);
        let mut panel = Panel::new(
            format!("{}: buildings, RMS {all:.1} cm", r.name),
            "east (m)",
            "north (m)",
        );
        for (label, lo, hi, colour) in classes {
            let pts: Vec<(f64, f64)> = on
                .iter()
                .filter(|(_, _, d)| *d >= lo && *d < hi)
                .map(|&(x, y, _)| (x, y))
                .collect();
            panel = panel.with(Series::scatter(label, pts).with_colour(colour));
        }
        panels.push(panel);
    }
    let cols = results.len().clamp(1, 2);
    Figure::grid(panels, cols).save(stem)?;
    Ok(())
}
