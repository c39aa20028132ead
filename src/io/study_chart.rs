//! The chart of a study (`fdemtm study`): error against wall time on log axes, one colour per
//! series (filled: every check passed; hollow: some missed its tolerance), the Pareto front of
//! the passing points as a black line, the default setting ringed, the checks' tolerance as a grey line. Drawn from
//! the study's table alone, so `fdemtm study --replot TABLE.json` redraws it.

use std::path::Path;

use plotters::prelude::*;

use super::plot::{write_png, PALETTE};
use super::OutputError;
use crate::study::{StudyPoint, StudyTable};

const SIZE: (u32, u32) = (1100, 760);

/// Errors below this are drawn on it (a log axis has no zero; a maximum principle that holds
/// gives exact zeros).
const FLOOR: f64 = 1e-16;

/// Where point `p` goes: x its knob (a stability map) or its wall time; y its error, held at
/// [`FLOOR`] from below; None where it has no error or no x. The bool: the error is infinite
/// (diverged: drawn as a cross on the top edge).
fn place(table: &StudyTable, p: &StudyPoint) -> Option<(f64, f64, bool)> {
    let x = match &table.x {
        Some(k) => p.knobs.get(k)?.as_f64()?,
        None => p.wall_s,
    };
    let e = match table.y.as_deref() {
        Some("explicit_steps") if p.failure.is_none() => p.explicit_steps as f64,
        Some("heat_steps") if p.failure.is_none() => p.heat_steps as f64,
        Some("explicit_steps" | "heat_steps") => return None,
        _ => p.error?,
    };
    if !(x > 0.0 && x.is_finite()) || e.is_nan() {
        return None;
    }
    Some((x, e.max(FLOOR), e.is_infinite()))
}

/// Writes the chart of `table` to `path` (`.png`), atomically.
pub fn plot_study(path: &Path, table: &StudyTable) -> Result<(), OutputError> {
    let invalid = |what: String| OutputError::Invalid {
        path: path.to_path_buf(),
        what,
    };
    if path.extension().and_then(|e| e.to_str()) != Some("png") {
        return Err(invalid("a chart file must have the extension .png".into()));
    }
    let pts: Vec<(f64, f64, bool)> = table
        .points
        .iter()
        .filter_map(|p| place(table, p))
        .collect();
    if pts.is_empty() {
        return Err(invalid(
            "no point has an error and a positive x to chart".into(),
        ));
    }
    let range = |v: &mut dyn Iterator<Item = f64>| {
        let (lo, hi) = v.fold((f64::INFINITY, 0.0f64), |(l, h), x| (l.min(x), h.max(x)));
        (lo / 1.6, hi * 1.6)
    };
    let xr = range(&mut pts.iter().map(|p| p.0));
    let mut ys: Vec<f64> = pts.iter().filter(|p| !p.2).map(|p| p.1).collect();
    ys.extend(
        table
            .tolerance
            .filter(|t| *t > 0.0 && t.is_finite() && table.x.is_none()),
    );
    if ys.is_empty() {
        ys.push(1.0);
    }
    let (y0, mut y1) = range(&mut ys.into_iter());
    if pts.iter().any(|p| p.2) {
        // room on top for the diverged points' row
        y1 *= 30.0;
    }
    if table.x.is_none() {
        // room on top for the legend (the slow and wrong corner is rarely empty)
        y1 *= 10.0;
    }
    write_png(path, |tmp| draw(tmp, table, xr, (y0, y1)))
}

fn draw(
    file: &Path,
    table: &StudyTable,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> Result<(), Box<dyn std::error::Error>> {
    let root = BitMapBackend::new(file, SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(&table.title, ("sans-serif", 24))
        .margin(20)
        .x_label_area_size(60)
        .y_label_area_size(100)
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?;
    let x_desc = match (&table.x, &table.x_label) {
        (_, Some(l)) => l.clone(),
        (Some(k), None) => k.clone(),
        (None, None) => format!("wall time per point (s, {} rank(s))", table.ranks),
    };
    let y = table
        .y_label
        .clone()
        .or_else(|| table.y.clone())
        .unwrap_or_else(|| table.error.clone());
    let y_desc = match (&table.x, table.y.as_deref()) {
        (Some(_), None | Some("error")) => {
            format!("{y} (0 drawn at {FLOOR:.0e}; crosses on top: diverged)")
        }
        (Some(_), _) => y,
        (None, _) => format!("error: {y}"),
    };
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_label_formatter(&|v| format!("{v:.1e}"))
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    // (a stability map's checks have a tolerance per verdict: no one line)
    if let Some(t) = table
        .tolerance
        .filter(|t| *t > 0.0 && t.is_finite() && table.x.is_none())
    {
        let grey = RGBColor(150, 150, 150);
        chart
            .draw_series(LineSeries::new([(x0, t), (x1, t)], grey.stroke_width(2)))?
            .label(format!("tolerance {t:.0e}"))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], grey.stroke_width(2))
            });
    }
    if table.x.is_none() {
        let mut front: Vec<(f64, f64)> = table
            .points
            .iter()
            .filter(|p| p.pareto)
            .filter_map(|p| place(table, p).map(|(x, y, _)| (x, y)))
            .collect();
        front.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart
            .draw_series(LineSeries::new(front, BLACK.stroke_width(1)))?
            .label("Pareto front")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], BLACK.stroke_width(1)));
    }
    let mut labels: Vec<&str> = Vec::new();
    for p in &table.points {
        if !labels.contains(&p.series.as_str()) {
            labels.push(&p.series);
        }
    }
    let top = y1 / 3.0;
    for (i, label) in labels.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let of = || table.points.iter().filter(move |p| p.series == *label);
        if table.x.is_some() {
            // a stability map: the series' points joined in knob order
            let mut line: Vec<(f64, f64)> = of()
                .filter_map(|p| place(table, p))
                .map(|(x, y, inf)| (x, if inf { top } else { y }))
                .collect();
            line.sort_by(|a, b| a.0.total_cmp(&b.0));
            chart.draw_series(LineSeries::new(line, color.stroke_width(1)))?;
        }
        chart
            .draw_series(of().filter_map(|p| {
                let (x, y, inf) = place(table, p)?;
                let style = if p.pass {
                    color.filled()
                } else {
                    color.stroke_width(2)
                };
                Some(match inf {
                    true => Cross::new((x, top), 7, color.stroke_width(3)).into_dyn(),
                    false => Circle::new((x, y), 5, style).into_dyn(),
                })
            }))?
            .label(*label)
            .legend(move |(x, y)| Circle::new((x + 12, y), 5, color.filled()));
    }
    let defaults: Vec<(f64, f64)> = table
        .points
        .iter()
        .filter(|p| p.default)
        .filter_map(|p| place(table, p).map(|(x, y, inf)| (x, if inf { top } else { y })))
        .collect();
    if !defaults.is_empty() {
        chart
            .draw_series(
                defaults
                    .into_iter()
                    .map(|p| Circle::new(p, 10, BLACK.stroke_width(2))),
            )?
            .label("default (the case as written)")
            .legend(|(x, y)| Circle::new((x + 12, y), 8, BLACK.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .position(match table.x {
            Some(_) => SeriesLabelPosition::UpperLeft,
            None => SeriesLabelPosition::UpperRight,
        })
        .label_font(("sans-serif", 16))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::mark_pareto;

    fn point(series: &str, wall: f64, error: Option<f64>) -> StudyPoint {
        StudyPoint {
            series: series.into(),
            knobs: Default::default(),
            error,
            checks: Vec::new(),
            pass: error.is_some_and(|e| e < 1e-2),
            failure: None,
            wall_s: wall,
            triangles: 10,
            heat_steps: 1,
            explicit_steps: 0,
            default: wall == 0.2,
            pareto: false,
        }
    }

    #[test]
    fn chart_is_written_and_refused_without_points() {
        let dir = tempfile::tempdir().unwrap();
        let mut t = StudyTable {
            case: "c".into(),
            title: "t".into(),
            error: "L2".into(),
            tolerance: Some(1e-2),
            x: None,
            x_label: None,
            y: None,
            y_label: None,
            ranks: 1,
            points: vec![
                point("a", 0.1, Some(1e-1)),
                point("a", 0.2, Some(1e-3)),
                point("b", 0.3, Some(1e-4)),
                point("b", 0.05, None),
            ],
        };
        mark_pareto(&mut t.points);
        let path = dir.path().join("s.png");
        plot_study(&path, &t).unwrap();
        assert_eq!(&std::fs::read(&path).unwrap()[1..4], b"PNG");
        t.points.retain(|p| p.error.is_none());
        let e = plot_study(&dir.path().join("none.png"), &t).unwrap_err();
        assert!(e.to_string().contains("no point"), "{e}");
        assert!(!dir.path().join("none.png").exists());
    }
}
