//! PNG figures drawn with `plotters` (no Python): line and point charts of the
//! studies' series, a colour map of a field sampled on a window with velocity
//! arrows, and paths on the ternary composition triangle. Text uses the DejaVu Sans
//! font shipped in `assets/fonts/` (its licence beside it), so a figure looks the
//! same on every machine; a figure is written to a temporary file and renamed, so
//! an interrupted study never leaves a half-written PNG.

use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Register the shipped font as `sans-serif` once.
fn font() -> Result<(), String> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
                .map_err(|_| "the shipped DejaVu Sans font does not load".to_string())
        })
        .clone()
}

/// How a curve is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mark {
    /// A polyline through the points in order.
    Line,
    /// A dot per point.
    Points,
    /// A dashed polyline (theory).
    Dashed,
}

/// One curve of a chart.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    /// Legend entry.
    pub label: String,
    /// The points.
    pub points: Vec<(f64, f64)>,
    /// How it is drawn.
    pub mark: Mark,
}

/// A chart of curves, with horizontal reference lines (equilibrium angles).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Chart {
    /// Title.
    pub title: String,
    /// Horizontal axis label.
    pub x_label: String,
    /// Vertical axis label.
    pub y_label: String,
    /// The curves.
    pub curves: Vec<Curve>,
    /// `(label, y)` of horizontal reference lines.
    pub reference_lines: Vec<(String, f64)>,
    /// A note under the title (the shortened end time, the resolution).
    pub note: Option<String>,
}

/// The ith colour of a figure's palette (Okabe–Ito, distinguishable in colour
/// blindness).
pub fn palette(i: usize) -> RGBColor {
    const C: [RGBColor; 8] = [
        RGBColor(0, 114, 178),
        RGBColor(213, 94, 0),
        RGBColor(0, 158, 115),
        RGBColor(204, 121, 167),
        RGBColor(230, 159, 0),
        RGBColor(86, 180, 233),
        RGBColor(0, 0, 0),
        RGBColor(240, 228, 66),
    ];
    C[i % C.len()]
}

fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// The range of `values` widened by 5 % (a unit range around a constant).
fn padded(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if lo > hi {
        return None;
    }
    let pad = if hi > lo {
        0.05 * (hi - lo)
    } else {
        0.5 * lo.abs().max(1e-300)
    };
    Some((lo - pad, hi + pad))
}

/// `note` broken at `; ` into lines of at most `width` characters.
fn note_lines(note: &str, width: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for part in note.split("; ") {
        match lines.last_mut() {
            Some(l) if l.chars().count() + part.chars().count() + 2 <= width => {
                l.push_str("; ");
                l.push_str(part);
            }
            _ => lines.push(part.to_string()),
        }
    }
    lines
}

/// Draw `note` in the strip `area`, one line under the other.
fn draw_note(
    area: &DrawingArea<BitMapBackend, Shift>,
    note: &str,
    width: usize,
) -> Result<(), String> {
    for (i, line) in note_lines(note, width).into_iter().enumerate() {
        area.draw(&Text::new(
            line,
            (24, 6 + 18 * i as i32),
            ("sans-serif", 14).into_font().color(&RGBColor(70, 70, 70)),
        ))
        .map_err(err)?;
    }
    Ok(())
}

/// Draw into a temporary PNG beside `path` and rename it over `path`.
fn atomic_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend, Shift>) -> Result<(), String>,
) -> Result<(), String> {
    font()?;
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .ok_or_else(|| format!("{}: not a file name", path.display()))?;
    let tmp = path.with_file_name(format!(".{stem}.tmp.png"));
    {
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        draw(&root)?;
        root.present()
            .map_err(|e| format!("{}: {e}", tmp.display()))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display()))
}

/// The legend of a chart's labelled series, in the corner `position`.
fn draw_legend<'a, CT: plotters::coord::CoordTranslate>(
    ctx: &mut ChartContext<'a, BitMapBackend<'a>, CT>,
    position: SeriesLabelPosition,
) -> Result<(), String> {
    ctx.configure_series_labels()
        .label_font(("sans-serif", 15))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(position)
        .draw()
        .map_err(err)
}

/// The corners a legend may take, in the order preferred on a tie, each with
/// whether it is on the right and whether on the top.
fn legend_corners() -> [(SeriesLabelPosition, bool, bool); 4] {
    [
        (SeriesLabelPosition::UpperRight, true, true),
        (SeriesLabelPosition::UpperLeft, false, true),
        (SeriesLabelPosition::LowerRight, true, false),
        (SeriesLabelPosition::LowerLeft, false, false),
    ]
}

/// The corner of the plot area `[x0, x1] × [y0, y1]` whose legend box (`width` and
/// `height` as fractions of the area) covers the fewest of the chart's drawn points:
/// every curve's points, for lines also the midpoints of their segments, and the
/// reference lines sampled across the width.
fn legend_corner(
    chart: &Chart,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    (width, height): (f64, f64),
) -> SeriesLabelPosition {
    let mut points: Vec<(f64, f64)> = Vec::new();
    for c in &chart.curves {
        points.extend(c.points.iter().copied());
        if c.mark != Mark::Points {
            points.extend(
                c.points
                    .windows(2)
                    .map(|w| (0.5 * (w[0].0 + w[1].0), 0.5 * (w[0].1 + w[1].1))),
            );
        }
    }
    for &(_, y) in &chart.reference_lines {
        points.extend((0..=40).map(|k| (x0 + (x1 - x0) * k as f64 / 40.0, y)));
    }
    let covered = |right: bool, upper: bool| {
        points
            .iter()
            .filter(|&&(x, y)| {
                let u = (x - x0) / (x1 - x0);
                let v = (y - y0) / (y1 - y0);
                let in_x = if right { u >= 1.0 - width } else { u <= width };
                let in_y = if upper {
                    v >= 1.0 - height
                } else {
                    v <= height
                };
                in_x && in_y
            })
            .count()
    };
    // `min_by_key` keeps the first of equal counts: the preferred corner.
    legend_corners()
        .into_iter()
        .min_by_key(|&(_, right, upper)| covered(right, upper))
        .map_or(SeriesLabelPosition::UpperRight, |(corner, _, _)| corner)
}

/// Draw `chart` as a PNG at `path`; an error if no curve has a finite point.
pub fn line_chart(chart: &Chart, path: &Path) -> Result<(), String> {
    let xs = chart
        .curves
        .iter()
        .flat_map(|c| c.points.iter().map(|p| p.0));
    let ys = chart
        .curves
        .iter()
        .flat_map(|c| c.points.iter().map(|p| p.1))
        .chain(chart.reference_lines.iter().map(|r| r.1));
    let (Some((x0, x1)), Some((y0, y1))) = (padded(xs), padded(ys)) else {
        return Err(format!(
            "{}: no finite point to draw ({})",
            path.display(),
            chart.title
        ));
    };
    atomic_png(path, (960, 700), |whole| {
        let (top, strip) = whole.split_vertically(640);
        let root = &top;
        let mut builder = ChartBuilder::on(root);
        builder
            .caption(&chart.title, ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(72);
        let mut ctx = builder.build_cartesian_2d(x0..x1, y0..y1).map_err(err)?;
        ctx.configure_mesh()
            .x_desc(&chart.x_label)
            .y_desc(&chart.y_label)
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .draw()
            .map_err(err)?;
        for (label, y) in &chart.reference_lines {
            let colour = RGBColor(110, 110, 110);
            let style = ShapeStyle {
                color: colour.to_rgba(),
                filled: false,
                stroke_width: 1,
            };
            let n = 60;
            let dash = (x1 - x0) / n as f64;
            ctx.draw_series((0..n).step_by(2).map(|k| {
                let a = x0 + k as f64 * dash;
                PathElement::new(vec![(a, *y), (a + dash, *y)], style)
            }))
            .map_err(err)?
            .label(label.clone())
            .legend(move |(x, yy)| PathElement::new(vec![(x, yy), (x + 8, yy)], style));
        }
        for (i, c) in chart.curves.iter().enumerate() {
            let colour = palette(i);
            let style = ShapeStyle {
                color: colour.to_rgba(),
                filled: true,
                stroke_width: 2,
            };
            let drawn = match c.mark {
                Mark::Line => ctx
                    .draw_series(LineSeries::new(c.points.iter().copied(), style))
                    .map_err(err)?,
                Mark::Points => ctx
                    .draw_series(c.points.iter().map(|&p| Circle::new(p, 3, colour.filled())))
                    .map_err(err)?,
                Mark::Dashed => ctx
                    .draw_series(
                        c.points
                            .windows(2)
                            .step_by(2)
                            .map(|w| PathElement::new(vec![w[0], w[1]], style)),
                    )
                    .map_err(err)?,
            };
            let mark = c.mark;
            drawn
                .label(c.label.clone())
                .legend(move |(x, y)| match mark {
                    Mark::Points => Circle::new((x + 10, y), 3, style).into_dyn(),
                    Mark::Line | Mark::Dashed => {
                        PathElement::new(vec![(x, y), (x + 20, y)], style).into_dyn()
                    }
                });
        }
        // The legend box in fractions of the plot area (about 870 × 520 pixels):
        // 8 px per label character plus the mark, 20 px per entry.
        let entries = chart.curves.len() + chart.reference_lines.len();
        let longest = chart
            .curves
            .iter()
            .map(|c| c.label.chars().count())
            .chain(chart.reference_lines.iter().map(|r| r.0.chars().count()))
            .max()
            .unwrap_or(0);
        let corner = legend_corner(
            chart,
            (x0, x1),
            (y0, y1),
            (
                ((8 * longest + 50) as f64 / 870.0).min(1.0),
                ((20 * entries + 20) as f64 / 520.0).min(1.0),
            ),
        );
        draw_legend(&mut ctx, corner)?;
        if let Some(note) = &chart.note {
            draw_note(&strip, note, 120)?;
        }
        Ok(())
    })
}

/// The colour of `v ∈ [0, 1]` on a perceptually ordered dark-blue → yellow map
/// (five stops of viridis, linear between them).
pub fn colour_map(v: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let v = if v.is_finite() {
        v.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let s = v * (STOPS.len() - 1) as f64;
    let k = (s.floor() as usize).min(STOPS.len() - 2);
    let t = s - k as f64;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    let mix = |p: f64, q: f64| (p + t * (q - p)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// A scalar field sampled on a window, with arrows and marked points.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldMap {
    /// Title.
    pub title: String,
    /// Axis labels.
    pub x_label: String,
    /// Axis labels.
    pub y_label: String,
    /// `[x0, x1]`, `[y0, y1]` of the window (plot units).
    pub window: [[f64; 2]; 2],
    /// Samples, row-major from `y0` up, `nx` per row.
    pub values: Vec<f64>,
    /// Samples per row.
    pub nx: usize,
    /// The colour bar's label.
    pub value_label: String,
    /// Arrows `(foot, vector)` in plot units (already scaled).
    pub arrows: Vec<((f64, f64), (f64, f64))>,
    /// A second arrow set drawn in another colour (theory), same scaling.
    pub reference_arrows: Vec<((f64, f64), (f64, f64))>,
    /// Polylines drawn over the map (the φ = ½ contours).
    pub lines: Vec<Vec<(f64, f64)>>,
    /// A note under the map (the arrow scale).
    pub note: Option<String>,
}

/// Draw a [`FieldMap`] with a colour bar.
pub fn field_map(map: &FieldMap, path: &Path) -> Result<(), String> {
    let ny = map.values.len().checked_div(map.nx).unwrap_or(0);
    if map.nx < 2 || ny < 2 || map.values.len() != map.nx * ny {
        return Err(format!("{}: no samples to draw", path.display()));
    }
    let Some((v0, v1)) = padded(map.values.iter().copied()) else {
        return Err(format!("{}: no finite sample", path.display()));
    };
    let [[x0, x1], [y0, y1]] = map.window;
    let (dx, dy) = ((x1 - x0) / map.nx as f64, (y1 - y0) / ny as f64);
    let scale = |v: f64| (v - v0) / (v1 - v0);
    atomic_png(path, (920, 800), |whole| {
        let (top, strip) = whole.split_vertically(740);
        let (left, right) = top.split_horizontally(760);
        let mut ctx = ChartBuilder::on(&left)
            .caption(&map.title, ("sans-serif", 20))
            .margin(14)
            .x_label_area_size(46)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        ctx.configure_mesh()
            .disable_mesh()
            .x_desc(&map.x_label)
            .y_desc(&map.y_label)
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 16))
            .draw()
            .map_err(err)?;
        ctx.draw_series(map.values.iter().enumerate().map(|(k, &v)| {
            let (i, j) = (k % map.nx, k / map.nx);
            let a = (x0 + i as f64 * dx, y0 + j as f64 * dy);
            let b = (a.0 + dx, a.1 + dy);
            Rectangle::new([a, b], colour_map(scale(v)).filled())
        }))
        .map_err(err)?;
        for line in &map.lines {
            ctx.draw_series(std::iter::once(PathElement::new(
                line.clone(),
                WHITE.stroke_width(2),
            )))
            .map_err(err)?;
        }
        let arrow = |(p, v): ((f64, f64), (f64, f64)), colour: RGBColor| {
            let tip = (p.0 + v.0, p.1 + v.1);
            let (len, ang) = ((v.0 * v.0 + v.1 * v.1).sqrt(), v.1.atan2(v.0));
            let head = 0.3 * len;
            let side = |s: f64| {
                (
                    tip.0 - head * (ang + s).cos(),
                    tip.1 - head * (ang + s).sin(),
                )
            };
            vec![
                PathElement::new(vec![p, tip], colour.stroke_width(2)),
                PathElement::new(vec![side(0.4), tip, side(-0.4)], colour.stroke_width(2)),
            ]
        };
        for &a in &map.arrows {
            ctx.draw_series(arrow(a, WHITE)).map_err(err)?;
        }
        for &a in &map.reference_arrows {
            ctx.draw_series(arrow(a, RGBColor(230, 60, 30)))
                .map_err(err)?;
        }
        if let Some(note) = &map.note {
            draw_note(&strip, note, 115)?;
        }
        let mut bar = ChartBuilder::on(&right)
            .margin_top(50)
            .margin_bottom(60)
            .margin_right(70)
            .y_label_area_size(60)
            .caption(&map.value_label, ("sans-serif", 14))
            .build_cartesian_2d(0.0..1.0, v0..v1)
            .map_err(err)?;
        bar.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_label_formatter(&|v| format!("{v:.3}"))
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(err)?;
        let n = 100;
        bar.draw_series((0..n).map(|k| {
            let a = v0 + (v1 - v0) * k as f64 / n as f64;
            let b = v0 + (v1 - v0) * (k + 1) as f64 / n as f64;
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                colour_map((k as f64 + 0.5) / n as f64).filled(),
            )
        }))
        .map_err(err)?;
        Ok(())
    })
}

/// The point of the composition `(x_A, x_B, x_C)` in the equilateral triangle with
/// A at `(0, 0)`, B at `(1, 0)` and C at `(½, √3/2)`.
pub fn ternary_point(x_b: f64, x_c: f64) -> (f64, f64) {
    (x_b + 0.5 * x_c, 0.5 * 3f64.sqrt() * x_c)
}

/// Composition paths on the ternary triangle, each `(label, [(x_A, x_B)])`.
pub fn ternary_chart(
    title: &str,
    paths: &[(String, Vec<(f64, f64)>)],
    note: Option<&str>,
    path: &Path,
) -> Result<(), String> {
    if paths.iter().all(|p| p.1.is_empty()) {
        return Err(format!("{}: no composition to draw", path.display()));
    }
    let h = 0.5 * 3f64.sqrt();
    atomic_png(path, (860, 840), |whole| {
        let (top, strip) = whole.split_vertically(790);
        let root = &top;
        let mut ctx = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 20))
            .margin(30)
            .build_cartesian_2d(-0.08..1.08, -0.08..h + 0.06)
            .map_err(err)?;
        let corners = [(0.0, 0.0), (1.0, 0.0), (0.5, h), (0.0, 0.0)];
        ctx.draw_series(std::iter::once(PathElement::new(
            corners.to_vec(),
            BLACK.stroke_width(2),
        )))
        .map_err(err)?;
        for k in 1..10 {
            let f = k as f64 / 10.0;
            let grey = RGBColor(215, 215, 215).stroke_width(1);
            // Lines of constant x_C, x_B and x_A.
            let lines = [
                [ternary_point(0.0, f), ternary_point(1.0 - f, f)],
                [ternary_point(f, 0.0), ternary_point(f, 1.0 - f)],
                [ternary_point(1.0 - f, 0.0), ternary_point(0.0, 1.0 - f)],
            ];
            ctx.draw_series(lines.iter().map(|l| PathElement::new(l.to_vec(), grey)))
                .map_err(err)?;
        }
        for (name, at) in [
            ("A", (-0.05, -0.04)),
            ("B", (1.02, -0.04)),
            ("C", (0.49, h + 0.04)),
        ] {
            ctx.draw_series(std::iter::once(Text::new(
                name,
                at,
                ("sans-serif", 20).into_font(),
            )))
            .map_err(err)?;
        }
        for (i, (label, points)) in paths.iter().enumerate() {
            let colour = palette(i);
            let xy: Vec<(f64, f64)> = points
                .iter()
                .map(|&(a, b)| ternary_point(b, 1.0 - a - b))
                .collect();
            ctx.draw_series(LineSeries::new(xy, colour.stroke_width(2)))
                .map_err(err)?
                .label(label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
        }
        draw_legend(&mut ctx, SeriesLabelPosition::UpperRight)?;
        if let Some(note) = note {
            draw_note(&strip, note, 105)?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_colour_map_runs_from_its_first_to_its_last_stop() {
        assert_eq!(colour_map(0.0), RGBColor(68, 1, 84));
        assert_eq!(colour_map(1.0), RGBColor(253, 231, 37));
        assert_eq!(colour_map(f64::NAN), colour_map(0.0));
        assert_eq!(colour_map(0.5), RGBColor(33, 145, 140));
    }

    #[test]
    fn notes_break_at_semicolons_within_the_width() {
        assert_eq!(note_lines("ab; cd; ef", 6), vec!["ab; cd", "ef"]);
        assert_eq!(note_lines("abcdefgh; x", 4), vec!["abcdefgh", "x"]);
    }

    #[test]
    fn ternary_corners() {
        assert_eq!(ternary_point(0.0, 0.0), (0.0, 0.0));
        assert_eq!(ternary_point(1.0, 0.0), (1.0, 0.0));
        let (x, y) = ternary_point(0.0, 1.0);
        assert!((x - 0.5).abs() < 1e-15 && (y - 0.75f64.sqrt()).abs() < 1e-15);
    }

    fn rising(label: &str, from: f64) -> Curve {
        Curve {
            label: label.into(),
            points: (0..=20).map(|i| (i as f64, from + i as f64)).collect(),
            mark: Mark::Line,
        }
    }

    #[test]
    fn the_legend_takes_the_corner_that_hides_the_fewest_points() {
        let chart = |curves: Vec<Curve>, reference_lines: Vec<(String, f64)>| Chart {
            curves,
            reference_lines,
            ..Chart::default()
        };
        let box_ = (0.3, 0.3);
        // A rising line fills the lower left and upper right corners.
        let up = chart(vec![rising("a", 0.0)], vec![]);
        assert_eq!(
            legend_corner(&up, (0.0, 20.0), (0.0, 20.0), box_),
            SeriesLabelPosition::UpperLeft
        );
        // A falling one the upper left and lower right: the preferred upper right.
        let down = Chart {
            curves: vec![Curve {
                points: (0..=20).map(|i| (i as f64, 20.0 - i as f64)).collect(),
                ..rising("b", 0.0)
            }],
            ..Chart::default()
        };
        assert_eq!(
            legend_corner(&down, (0.0, 20.0), (0.0, 20.0), box_),
            SeriesLabelPosition::UpperRight
        );
        // A reference line near the top pushes a rising line's legend down.
        let capped = chart(vec![rising("a", 0.0)], vec![("θ".into(), 19.0)]);
        assert_eq!(
            legend_corner(&capped, (0.0, 20.0), (0.0, 20.0), box_),
            SeriesLabelPosition::LowerRight
        );
        // Isolated points count as they are, without midpoints.
        let dots = Chart {
            curves: vec![Curve {
                points: vec![(19.0, 19.0), (1.0, 19.0), (19.0, 1.0)],
                mark: Mark::Points,
                label: "c".into(),
            }],
            ..Chart::default()
        };
        assert_eq!(
            legend_corner(&dots, (0.0, 20.0), (0.0, 20.0), box_),
            SeriesLabelPosition::LowerLeft
        );
    }

    #[test]
    fn a_chart_is_a_png_and_no_temporary_file_is_left() {
        let dir = std::env::temp_dir().join(format!("onsager-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("angles.png");
        let chart = Chart {
            title: "θ against t/t_c".into(),
            x_label: "t/t_c".into(),
            y_label: "θ (°)".into(),
            curves: vec![Curve {
                label: "θ_L".into(),
                points: (0..20).map(|i| (i as f64, 180.0 - i as f64)).collect(),
                mark: Mark::Line,
            }],
            reference_lines: vec![("θ_YE".into(), 47.0)],
            note: Some("test".into()),
        };
        line_chart(&chart, &path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().contains("tmp"))
            .collect();
        assert!(left.is_empty());
        let empty = Chart {
            curves: vec![Curve {
                label: "none".into(),
                points: vec![],
                mark: Mark::Points,
            }],
            ..chart
        };
        assert!(line_chart(&empty, &dir.join("empty.png")).is_err());
        assert!(!dir.join("empty.png").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
