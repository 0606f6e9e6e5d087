//! A chart of points against a measured x (not episodes): per series its points joined by
//! a line, each with its 95% interval as a vertical whisker. The ask experiment draws the
//! return of the first episodes alone against the teacher's inputs with it, one series per
//! question budget. Same palette, font and size as the learning curves (`svg`), and the
//! same determinism: plotters' SVG backend writes integer pixel coordinates.

use super::svg::{
    Area, Drawn, OPTIMUM_COLOUR, PALETTE, SIZE, SvgError, check_series, frame, legend, padded,
};
use crate::escape::escape_controls;
use plotters::prelude::*;
use std::ops::Range;

/// One point: its x, its mean y and the bounds of y's 95% interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub lo: f64,
    pub hi: f64,
}

/// One series' points, in the order its line joins them, and its legend name.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub name: String,
    pub points: Vec<Point>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct PointsChart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// A horizontal reference line (the optimum), drawn dashed, with its legend name.
    pub reference: Option<(String, f64)>,
}

/// The whiskers' caps: half as wide as this share of the x axis.
const CAP: f64 = 0.008;

/// The chart as an SVG document, deterministic. Points with a non-finite coordinate are
/// left out; a chart with no finite point is an error.
pub fn points_svg(chart: &PointsChart) -> Result<String, SvgError> {
    check_series(
        chart
            .series
            .iter()
            .map(|s| (s.name.as_str(), s.points.len())),
    )?;
    let xs = padded(finite(chart).map(|p| p.x))?;
    let reference = chart
        .reference
        .iter()
        .map(|r| r.1)
        .filter(|v| v.is_finite());
    let ys = padded(
        finite(chart)
            .flat_map(|p| [p.lo, p.hi, p.y])
            .chain(reference),
    )?;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, SIZE).into_drawing_area();
        render(chart, &root, xs, ys).map_err(|e| SvgError::Draw(e.to_string()))?;
        root.present().map_err(|e| SvgError::Draw(e.to_string()))?;
    }
    Ok(out)
}

/// Every point whose four values are finite numbers.
fn finite(chart: &PointsChart) -> impl Iterator<Item = &Point> {
    (chart.series.iter())
        .flat_map(|s| &s.points)
        .filter(|p| [p.x, p.y, p.lo, p.hi].iter().all(|v| v.is_finite()))
}

fn render(chart: &PointsChart, root: &Area<'_>, xs: Range<f64>, ys: Range<f64>) -> Drawn {
    let labels = [&chart.title, &chart.x_label, &chart.y_label];
    let mut plot = frame(root, labels, xs.clone(), ys)?;
    let cap = (xs.end - xs.start) * CAP;
    for (series, colour) in chart.series.iter().zip(PALETTE) {
        let points: Vec<Point> = (series.points.iter())
            .filter(|p| [p.x, p.y, p.lo, p.hi].iter().all(|v| v.is_finite()))
            .copied()
            .collect();
        let whiskers = points.iter().flat_map(|p| {
            let (top, bottom) = ((p.x, p.hi), (p.x, p.lo));
            let cap = |(x, y): (f64, f64)| vec![(x - cap, y), (x + cap, y)];
            [vec![top, bottom], cap(top), cap(bottom)]
                .map(|line| PathElement::new(line, colour.stroke_width(1)))
        });
        plot.draw_series(whiskers)?;
        let marks = points
            .iter()
            .map(|p| Circle::new((p.x, p.y), 4, colour.filled()));
        plot.draw_series(marks)?;
        let line = points.iter().map(|p| (p.x, p.y));
        plot.draw_series(LineSeries::new(line, colour.stroke_width(2)))?
            .label(escape_controls(&series.name))
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 16, y + 5)], colour.filled()));
    }
    if let Some((name, y)) = chart.reference.as_ref().filter(|r| r.1.is_finite()) {
        let style = OPTIMUM_COLOUR.stroke_width(2);
        let line = vec![(xs.start, *y), (xs.end, *y)];
        plot.draw_series(DashedLineSeries::new(line, 8, 5, style))?
            .label(escape_controls(name))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], style));
    }
    legend(&mut plot)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(x: f64, y: f64) -> Point {
        Point {
            x,
            y,
            lo: y - 1.0,
            hi: y + 1.0,
        }
    }

    fn chart(series: Vec<Series>) -> PointsChart {
        PointsChart {
            title: "Return against effort".into(),
            x_label: "teacher's inputs".into(),
            y_label: "return".into(),
            series,
            reference: Some(("optimal".into(), 141.5)),
        }
    }

    fn hex(c: RGBColor) -> String {
        format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
    }

    #[test]
    fn each_series_is_a_line_through_its_points_with_a_whisker_each() {
        let series = |name: &str, shift: f64| Series {
            name: name.into(),
            points: vec![
                point(50.0 + shift, 135.0),
                point(100.0 + shift, 139.0),
                point(200.0 + shift, 141.0),
            ],
        };
        let out = points_svg(&chart(vec![series("0 questions", 0.0), series("20", 20.0)])).unwrap();
        let doc = roxmltree::Document::parse(&out).expect("the SVG parses as XML");
        for colour in &PALETTE[..2] {
            let stroked = |tag: &str| {
                (doc.descendants())
                    .filter(|n| n.has_tag_name(tag) && n.attribute("stroke") == Some(&hex(*colour)))
                    .map(|n| {
                        n.attribute("points")
                            .unwrap_or("")
                            .split_whitespace()
                            .count()
                    })
                    .collect::<Vec<_>>()
            };
            let lines = stroked("polyline");
            // the line through 3 points, and 3 whiskers with 2 caps each, of 2 points
            assert_eq!(lines.iter().filter(|&&n| n == 3).count(), 1, "{lines:?}");
            assert_eq!(lines.iter().filter(|&&n| n == 2).count(), 9, "{lines:?}");
            let dots = (doc.descendants())
                .filter(|n| n.has_tag_name("circle") && n.attribute("fill") == Some(&hex(*colour)))
                .count();
            assert_eq!(dots, 3);
        }
        let texts: Vec<&str> = (doc.descendants())
            .filter(|n| n.has_tag_name("text"))
            .filter_map(|n| n.text())
            .map(str::trim)
            .collect();
        for t in [
            "0 questions",
            "20",
            "optimal",
            "teacher's inputs",
            "Return against effort",
        ] {
            assert!(texts.contains(&t), "{t} in {texts:?}");
        }
        assert_eq!(
            out,
            points_svg(&chart(vec![series("0 questions", 0.0), series("20", 20.0)])).unwrap()
        );
    }

    #[test]
    fn bad_charts_are_one_line_errors_and_nan_points_are_left_out() {
        assert_eq!(points_svg(&chart(vec![])), Err(SvgError::NoBands));
        let empty = Series {
            name: "e".into(),
            points: vec![],
        };
        assert_eq!(
            points_svg(&chart(vec![empty])),
            Err(SvgError::EmptyBand("e".into()))
        );
        let nan = Series {
            name: "n".into(),
            points: vec![point(f64::NAN, 1.0)],
        };
        let mut c = chart(vec![nan.clone()]);
        c.reference = None;
        assert_eq!(points_svg(&c), Err(SvgError::NothingFinite));
        let mut some = nan;
        some.points.push(point(3.0, 4.0));
        let out = points_svg(&chart(vec![some])).unwrap();
        assert!(!out.contains("NaN"));
    }
}
