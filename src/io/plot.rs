//! PNG profile plots (computed markers against analytic lines) with the plotters bitmap
//! backend, written atomically. Text is rendered with plotters' `ttf` feature, which finds a
//! sans-serif TrueType font through fontconfig; without any installed font the plot fails with
//! an error naming the Debian package to install (`fonts-dejavu-core`).

use std::path::Path;

use plotters::prelude::*;

use super::atomic::{temp_path_keep_extension, TempFileGuard};
use super::OutputError;

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeriesStyle {
    /// A polyline through the points in order (e.g. an analytic solution).
    Line,
    /// One filled circle per point (e.g. computed values).
    Markers,
}

/// One curve of a plot. Colours cycle separately for lines and for markers, so the `i`-th
/// marker series and the `i`-th line series share a colour (computed vs analytic pairs).
/// Lines are drawn (and listed in the legend) before markers.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub style: SeriesStyle,
}

impl Series {
    /// A line series.
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: SeriesStyle::Line,
        }
    }

    /// A marker series.
    pub fn markers(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: SeriesStyle::Markers,
        }
    }
}

/// Plot size in pixels.
const SIZE: (u32, u32) = (1024, 720);

/// Tableau-10 colours (readable on white, distinguishable).
pub(super) const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// The padded axis range of some values (finite ones only).
fn axis_range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if lo > hi {
        return None;
    }
    let span = hi - lo;
    let pad = if span > 0.0 {
        0.05 * span
    } else if lo != 0.0 {
        0.05 * lo.abs()
    } else {
        1.0
    };
    Some((lo - pad, hi + pad))
}

/// The plot corner (a third of each axis) holding the fewest points, for the legend. Lines
/// are sampled at their points and segment midpoints.
fn emptiest_corner(
    series: &[Series],
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> SeriesLabelPosition {
    // [upper left, upper right, lower left, lower right]
    let mut count = [0usize; 4];
    let mut add = |x: f64, y: f64| {
        let fx = (x - x0) / (x1 - x0);
        let fy = (y - y0) / (y1 - y0);
        let left = fx < 0.4;
        let right = fx > 0.6;
        let upper = fy > 0.6;
        let lower = fy < 0.4;
        for (i, hit) in [upper && left, upper && right, lower && left, lower && right]
            .into_iter()
            .enumerate()
        {
            if hit {
                count[i] += 1;
            }
        }
    };
    for s in series {
        for (i, &(x, y)) in s.points.iter().enumerate() {
            add(x, y);
            if s.style == SeriesStyle::Line {
                if let Some(&(xn, yn)) = s.points.get(i + 1) {
                    for j in 1..8 {
                        let f = j as f64 / 8.0;
                        add(x + f * (xn - x), y + f * (yn - y));
                    }
                }
            }
        }
    }
    let order = [
        SeriesLabelPosition::UpperRight,
        SeriesLabelPosition::UpperLeft,
        SeriesLabelPosition::LowerRight,
        SeriesLabelPosition::LowerLeft,
    ];
    let index = |p: &SeriesLabelPosition| match p {
        SeriesLabelPosition::UpperLeft => 0,
        SeriesLabelPosition::UpperRight => 1,
        SeriesLabelPosition::LowerLeft => 2,
        _ => 3,
    };
    order
        .into_iter()
        .min_by_key(|p| count[index(p)])
        .unwrap_or(SeriesLabelPosition::UpperRight)
}

/// Writes a PNG line/marker plot of `series` to `path` (extension `.png`), atomically
/// (through `<stem>.tmp.png`, since the encoder picks the format from the extension).
/// Non-finite points are skipped.
pub fn plot_profiles(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), OutputError> {
    let invalid = |what: String| OutputError::Invalid {
        path: path.to_path_buf(),
        what,
    };
    if path.extension().and_then(|e| e.to_str()) != Some("png") {
        return Err(invalid("a plot file must have the extension .png".into()));
    }
    let all = || {
        series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|(x, y)| x.is_finite() && y.is_finite())
    };
    let (Some(xr), Some(yr)) = (
        axis_range(all().map(|p| p.0)),
        axis_range(all().map(|p| p.1)),
    ) else {
        return Err(invalid("no finite points to plot".into()));
    };

    write_png(path, |tmp| {
        draw(tmp, title, x_label, y_label, series, xr, yr)
    })
}

/// Runs `draw` on a temporary PNG beside `path` (`<stem>.tmp.png`: the encoder picks the
/// format from the extension) and renames it to `path` when it succeeded; a failure leaves no
/// file and names a missing font's Debian package.
pub(super) fn write_png(
    path: &Path,
    draw: impl FnOnce(&Path) -> Result<(), Box<dyn std::error::Error>>,
) -> Result<(), OutputError> {
    let guard = TempFileGuard::with_temp_path(path, temp_path_keep_extension(path));
    // a stale file or a planted link at the temporary name goes first (never followed)
    super::atomic::remove_if_present(guard.temp_path()).map_err(|source| OutputError::Io {
        path: guard.temp_path().to_path_buf(),
        what: "removing a stale file at the temporary name".into(),
        source,
    })?;
    draw(guard.temp_path()).map_err(|e| {
        let msg = e.to_string();
        let what = if msg.contains("Font loading error") {
            format!(
                "{msg} (no usable TrueType font through fontconfig: install the Debian \
                 package fonts-dejavu-core)"
            )
        } else {
            msg
        };
        OutputError::Plot {
            path: path.to_path_buf(),
            what,
        }
    })?;
    guard.commit().map(|_| ())
}

fn draw(
    file: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> Result<(), Box<dyn std::error::Error>> {
    let root = BitMapBackend::new(file, SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 30))
        .margin(20)
        .x_label_area_size(60)
        .y_label_area_size(90)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 18))
        .axis_desc_style(("sans-serif", 22))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;

    // Lines first, so markers (computed values) stay visible on top of them; colours still
    // count per style in the caller's order.
    let (mut n_lines, mut n_markers) = (0usize, 0usize);
    let lines = series.iter().filter(|s| s.style == SeriesStyle::Line);
    let markers = series.iter().filter(|s| s.style == SeriesStyle::Markers);
    for s in lines.chain(markers) {
        let pts = s
            .points
            .iter()
            .copied()
            .filter(|(x, y)| x.is_finite() && y.is_finite());
        match s.style {
            SeriesStyle::Line => {
                let color = PALETTE[n_lines % PALETTE.len()];
                n_lines += 1;
                chart
                    .draw_series(LineSeries::new(pts, color.stroke_width(2)))?
                    .label(s.label.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(2))
                    });
            }
            SeriesStyle::Markers => {
                let color = PALETTE[n_markers % PALETTE.len()];
                n_markers += 1;
                chart
                    .draw_series(pts.map(|p| Circle::new(p, 4, color.filled())))?
                    .label(s.label.as_str())
                    .legend(move |(x, y)| Circle::new((x + 12, y), 4, color.filled()));
            }
        }
    }
    if series.iter().any(|s| !s.label.is_empty()) {
        let corner = emptiest_corner(series, (x0, x1), (y0, y1));
        chart
            .configure_series_labels()
            .position(corner)
            .label_font(("sans-serif", 18))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
    }
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges() {
        assert_eq!(axis_range([1.0, 3.0].into_iter()), Some((0.9, 3.1)));
        assert_eq!(axis_range([0.0, 0.0].into_iter()), Some((-1.0, 1.0)));
        assert_eq!(axis_range([f64::NAN].into_iter()), None);
        let (lo, hi) = axis_range([2.0].into_iter()).unwrap();
        assert!(lo < 2.0 && hi > 2.0);
    }

    #[test]
    fn plot_is_written_atomically() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("profile.png");
        let xs: Vec<f64> = (0..=50).map(|i| i as f64 / 50.0).collect();
        let series = vec![
            Series::markers("computed", xs.iter().map(|&x| (x, x * x + 0.01)).collect()),
            Series::line("analytic", xs.iter().map(|&x| (x, x * x)).collect()),
        ];
        plot_profiles(&path, "test", "x [m]", "T [K]", &series).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        assert!(!temp_path_keep_extension(&path).exists());
    }

    #[test]
    fn bad_requests_are_errors_without_files() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.png");
        let err = plot_profiles(&path, "t", "x", "y", &[]).unwrap_err();
        assert!(matches!(err, OutputError::Invalid { .. }));
        let err = plot_profiles(
            &dir.path().join("p.jpg"),
            "t",
            "x",
            "y",
            &[Series::line("a", vec![(0.0, 1.0)])],
        )
        .unwrap_err();
        assert!(err.to_string().contains(".png"));
        assert!(std::fs::read_dir(dir.path()).unwrap().next().is_none());
    }
}
