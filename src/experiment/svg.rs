//! Learning curves as SVG figures: per agent a translucent 95% band and its mean line, the
//! optimum dashed, vertical marks at the colour changes. Drawn with plotters' SVG backend,
//! which writes integer pixel coordinates, so the same chart gives the same bytes.

use crate::escape::escape_controls;
use plotters::coord::Shift;
use plotters::coord::types::{RangedCoordf64, RangedCoordi64};
use plotters::prelude::*;
use std::ops::Range;

/// One agent's curve: per-episode mean and the 95% interval's bounds.
#[derive(Clone, Debug, PartialEq)]
pub struct Band {
    pub name: String,
    pub mean: Vec<f64>,
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Chart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    /// Episode number of the first point (points are consecutive episodes).
    pub first_episode: u32,
    pub bands: Vec<Band>,
    /// A reference curve (the optimum per episode), drawn dashed, with its legend name.
    pub optimum: Option<(String, Vec<f64>)>,
    /// Episodes at which to draw a vertical marker (colour changes), labelled.
    pub marks: Vec<(u32, String)>,
}

/// Why a chart cannot be drawn; each renders as one line.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SvgError {
    #[error("cannot draw a chart without bands")]
    NoBands,
    #[error("cannot draw {found} bands: the palette has {max} colours")]
    TooManyBands { found: usize, max: usize },
    #[error("band `{0}` has no points")]
    EmptyBand(String),
    #[error("band `{name}` has {mean} means but {lo} lower and {hi} upper bounds")]
    Lengths {
        name: String,
        mean: usize,
        lo: usize,
        hi: usize,
    },
    #[error("cannot draw the chart: no value is a finite number")]
    NothingFinite,
    #[error("cannot draw the chart: {0}")]
    Draw(String),
}

/// The figure's size in pixels.
pub const SIZE: (u32, u32) = (800, 450);

/// The bands' colours, in order (Tableau 10 without its grey, which the marks would
/// resemble). No black: plotters draws the axes and the grid in black.
pub const PALETTE: [RGBColor; 9] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x8c, 0x56, 0x4b),
    RGBColor(0xe3, 0x77, 0xc2),
    RGBColor(0xbc, 0xbd, 0x22),
    RGBColor(0x17, 0xbe, 0xcf),
];

/// The optimum's dashes: near black, yet told apart from the axes in the document.
pub const OPTIMUM_COLOUR: RGBColor = RGBColor(0x22, 0x22, 0x22);

/// The marks' thin vertical lines.
pub const MARK_COLOUR: RGBColor = RGBColor(0x66, 0x66, 0x66);

/// How opaque an interval band is: light enough that overlapping bands stay readable.
const BAND_OPACITY: f64 = 0.2;

/// The font, by family name only: the SVG viewer picks it, nothing is read or fetched.
const FONT: &str = "sans-serif";

pub(super) type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
type Plot<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordi64, RangedCoordf64>>;
pub(super) type Drawn = Result<(), DrawingAreaErrorKind<std::io::Error>>;
type Framed<'a, 'b, X, Y> = Result<
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<X, Y>>,
    DrawingAreaErrorKind<std::io::Error>,
>;

/// The chart as an SVG document (a String), deterministic: same input, same bytes.
/// NaN and infinite values are skipped; a chart with nothing to draw is an error.
pub fn svg(chart: &Chart) -> Result<String, SvgError> {
    check(chart)?;
    let ys = y_range(chart)?;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, SIZE).into_drawing_area();
        render(chart, &root, ys).map_err(|e| SvgError::Draw(e.to_string()))?;
        root.present().map_err(|e| SvgError::Draw(e.to_string()))?;
    }
    Ok(out)
}

/// Refuses what has no picture: no bands, more bands than colours, a band without points
/// or whose three series differ in length (its points would not line up).
fn check(chart: &Chart) -> Result<(), SvgError> {
    check_series(chart.bands.iter().map(|b| (b.name.as_str(), b.mean.len())))?;
    for b in &chart.bands {
        if b.lo.len() != b.mean.len() || b.hi.len() != b.mean.len() {
            return Err(SvgError::Lengths {
                name: escape_controls(&b.name).into_owned(),
                mean: b.mean.len(),
                lo: b.lo.len(),
                hi: b.hi.len(),
            });
        }
    }
    Ok(())
}

/// Refuses no series, more series than colours, or a series without points, given each
/// series' name and number of points.
pub(super) fn check_series<'a>(
    series: impl ExactSizeIterator<Item = (&'a str, usize)>,
) -> Result<(), SvgError> {
    if series.len() == 0 {
        return Err(SvgError::NoBands);
    }
    if series.len() > PALETTE.len() {
        return Err(SvgError::TooManyBands {
            found: series.len(),
            max: PALETTE.len(),
        });
    }
    for (name, points) in series {
        if points == 0 {
            return Err(SvgError::EmptyBand(escape_controls(name).into_owned()));
        }
    }
    Ok(())
}

/// Every value drawn: the bands' means and bounds and the optimum.
fn shown(chart: &Chart) -> impl Iterator<Item = f64> + '_ {
    let bands = chart
        .bands
        .iter()
        .flat_map(|b| b.mean.iter().chain(&b.lo).chain(&b.hi));
    let optimum = chart.optimum.iter().flat_map(|(_, v)| v);
    bands.chain(optimum).copied().filter(|v| v.is_finite())
}

/// From just below the smallest finite value shown to just above the largest (5% of the
/// span each side, or 1 when the span is 0), not from 0: the curves' differences are the
/// point of the figure.
fn y_range(chart: &Chart) -> Result<Range<f64>, SvgError> {
    padded(shown(chart))
}

/// From just below the smallest of `values` to just above the largest (5% of the span
/// each side, or 1 when the span is 0); an error when there is none.
pub(super) fn padded(values: impl Iterator<Item = f64>) -> Result<Range<f64>, SvgError> {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if lo > hi {
        return Err(SvgError::NothingFinite);
    }
    let pad = if hi > lo { (hi - lo) * 0.05 } else { 1.0 };
    Ok(lo - pad..hi + pad)
}

/// The episodes shown: from the first to the last point of the longest series (at least
/// two, so that a one-point chart still has an axis).
fn x_range(chart: &Chart) -> Range<i64> {
    let longest = chart
        .bands
        .iter()
        .map(|b| b.mean.len())
        .chain(chart.optimum.iter().map(|(_, v)| v.len()))
        .max()
        .unwrap_or(1);
    let first = i64::from(chart.first_episode);
    first..first + (longest as i64 - 1).max(1)
}

/// The points of `values` as (episode, value), the non-finite ones left out.
fn points(first: u32, values: &[f64]) -> Vec<(i64, f64)> {
    (i64::from(first)..)
        .zip(values.iter().copied())
        .filter(|(_, v)| v.is_finite())
        .collect()
}

/// Title, axes, bands, optimum, marks and the legend, onto `root`. The grid is faint and
/// has no fine lines, so that the marks stand out from it.
fn render(chart: &Chart, root: &Area<'_>, ys: Range<f64>) -> Drawn {
    let labels = [&chart.title, &chart.x_label, &chart.y_label];
    let mut plot = frame(root, labels, x_range(chart), ys)?;
    for (band, colour) in chart.bands.iter().zip(PALETTE) {
        draw_band(&mut plot, chart.first_episode, band, colour)?;
    }
    if let Some((name, values)) = &chart.optimum {
        draw_optimum(&mut plot, chart.first_episode, name, values)?;
    }
    draw_marks(&mut plot, &chart.marks)?;
    legend(&mut plot)
}

/// The white page, its title, and the axes with their labels (title, x and y) over `xs`
/// and `ys`, under a faint grid with no fine lines.
pub(super) fn frame<'a, 'b, X, Y>(
    root: &'a Area<'b>,
    [title, x_label, y_label]: [&String; 3],
    xs: X,
    ys: Y,
) -> Framed<'a, 'b, X::CoordDescType, Y::CoordDescType>
where
    X: plotters::coord::ranged1d::AsRangedCoord,
    Y: plotters::coord::ranged1d::AsRangedCoord,
    X::CoordDescType: plotters::coord::ranged1d::ValueFormatter<X::Value>,
    Y::CoordDescType: plotters::coord::ranged1d::ValueFormatter<Y::Value>,
{
    root.fill(&WHITE)?;
    let mut plot = ChartBuilder::on(root)
        .caption(escape_controls(title), (FONT, 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(xs, ys)?;
    plot.configure_mesh()
        .x_desc(escape_controls(x_label))
        .y_desc(escape_controls(y_label))
        .label_style((FONT, 13))
        .light_line_style(TRANSPARENT)
        .bold_line_style(BLACK.mix(0.08))
        .draw()?;
    Ok(plot)
}

/// The legend of every named series, at the lower right.
pub(super) fn legend<'a, 'b: 'a, X: Ranged, Y: Ranged>(
    plot: &mut ChartContext<'a, SVGBackend<'b>, Cartesian2d<X, Y>>,
) -> Drawn {
    plot.configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .label_font((FONT, 13))
        .draw()
}

/// The interval as translucent polygons, one per run of episodes whose bounds are both
/// finite (an undefined interval leaves a gap rather than a misleading fill), then the
/// mean as one line through its finite points, named in the legend by a colour swatch
/// (a rectangle, so the document holds exactly one line of the band's colour).
fn draw_band(plot: &mut Plot<'_, '_>, first: u32, band: &Band, colour: RGBColor) -> Drawn {
    let fill = colour.mix(BAND_OPACITY).filled();
    plot.draw_series(
        interval_runs(first, &band.lo, &band.hi)
            .into_iter()
            .map(|run| Polygon::new(run, fill)),
    )?;
    plot.draw_series(LineSeries::new(
        points(first, &band.mean),
        colour.stroke_width(2),
    ))?
    .label(escape_controls(&band.name))
    .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 16, y + 5)], colour.filled()));
    Ok(())
}

/// The outlines of the band's finite stretches: along `lo` forward, back along `hi`.
fn interval_runs(first: u32, lo: &[f64], hi: &[f64]) -> Vec<Vec<(i64, f64)>> {
    let mut runs: Vec<Vec<(i64, f64, f64)>> = vec![Vec::new()];
    for (x, (l, h)) in (i64::from(first)..).zip(lo.iter().zip(hi)) {
        if l.is_finite() && h.is_finite() {
            runs.last_mut().expect("never empty").push((x, *l, *h));
        } else if runs.last().is_some_and(|r| !r.is_empty()) {
            runs.push(Vec::new());
        }
    }
    runs.into_iter()
        .filter(|r| !r.is_empty())
        .map(|r| {
            let forward = r.iter().map(|&(x, l, _)| (x, l));
            forward
                .chain(r.iter().rev().map(|&(x, _, h)| (x, h)))
                .collect()
        })
        .collect()
}

/// The optimum, dashed (plotters writes each dash as its own line), with a short dash
/// in the legend.
fn draw_optimum(plot: &mut Plot<'_, '_>, first: u32, name: &str, values: &[f64]) -> Drawn {
    let style = OPTIMUM_COLOUR.stroke_width(2);
    plot.draw_series(DashedLineSeries::new(points(first, values), 8, 5, style))?
        .label(escape_controls(name))
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], style));
    Ok(())
}

/// Each mark inside the episodes shown as a thin vertical line across the plot, its
/// label at the top beside it; marks outside the episodes are left out.
fn draw_marks(plot: &mut Plot<'_, '_>, marks: &[(u32, String)]) -> Drawn {
    let xs = plot.x_range();
    let ys = plot.y_range();
    let inside = marks
        .iter()
        .filter(|(e, _)| xs.contains(&i64::from(*e)) || i64::from(*e) == xs.end);
    for (episode, label) in inside {
        let x = i64::from(*episode);
        let line = PathElement::new(
            vec![(x, ys.start), (x, ys.end)],
            MARK_COLOUR.stroke_width(1),
        );
        plot.draw_series(std::iter::once(line))?;
        let text = Text::new(escape_controls(label).into_owned(), (4, 4), (FONT, 12));
        plot.draw_series(std::iter::once(EmptyElement::at((x, ys.end)) + text))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` points of a rising curve, its interval 2 wide, offset by `shift`.
    fn band(name: &str, n: usize, shift: f64) -> Band {
        let mean: Vec<f64> = (0..n).map(|i| shift + i as f64).collect();
        Band {
            name: name.into(),
            lo: mean.iter().map(|m| m - 1.0).collect(),
            hi: mean.iter().map(|m| m + 1.0).collect(),
            mean,
        }
    }

    fn chart(bands: Vec<Band>) -> Chart {
        Chart {
            title: "Return per episode".into(),
            x_label: "episode".into(),
            y_label: "return".into(),
            first_episode: 1,
            bands,
            optimum: None,
            marks: Vec::new(),
        }
    }

    fn hex(c: RGBColor) -> String {
        format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
    }

    /// The point counts of the document's polylines stroked in `colour`.
    fn polylines(doc: &str, colour: RGBColor) -> Vec<usize> {
        let doc = roxmltree::Document::parse(doc).expect("the SVG parses as XML");
        doc.descendants()
            .filter(|n| n.has_tag_name("polyline") && n.attribute("stroke") == Some(&hex(colour)))
            .map(|n| {
                n.attribute("points")
                    .unwrap_or("")
                    .split_whitespace()
                    .count()
            })
            .collect()
    }

    fn texts(doc: &str) -> Vec<String> {
        let doc = roxmltree::Document::parse(doc).unwrap();
        doc.descendants()
            .filter(|n| n.has_tag_name("text"))
            .filter_map(|n| n.text().map(|t| t.trim().to_string()))
            .collect()
    }

    #[test]
    fn one_mean_line_per_band_in_its_colour_with_every_point() {
        let c = chart(vec![
            band("q", 30, 0.0),
            band("if", 30, 5.0),
            band("pi", 30, 9.0),
        ]);
        let out = svg(&c).unwrap();
        for colour in &PALETTE[..3] {
            assert_eq!(polylines(&out, *colour), vec![30], "{}", hex(*colour));
        }
        assert!(polylines(&out, PALETTE[3]).is_empty());
        let doc = roxmltree::Document::parse(&out).unwrap();
        let svg = doc.root_element();
        assert_eq!(svg.attribute("width"), Some("800"));
        assert_eq!(svg.attribute("height"), Some("450"));
        let fills = doc
            .descendants()
            .filter(|n| n.has_tag_name("polygon") && n.attribute("fill") == Some(&hex(PALETTE[1])))
            .count();
        assert_eq!(fills, 1, "one translucent interval per band");
        let names = texts(&out);
        for s in ["q", "if", "pi", "Return per episode", "episode", "return"] {
            assert!(names.iter().any(|t| t == s), "{s} in {names:?}");
        }
    }

    #[test]
    fn optimum_is_drawn_when_given_and_only_then() {
        let mut c = chart(vec![band("q", 50, 0.0)]);
        assert!(polylines(&svg(&c).unwrap(), OPTIMUM_COLOUR).is_empty());
        c.optimum = Some(("optimum".into(), vec![60.0; 50]));
        let out = svg(&c).unwrap();
        assert!(polylines(&out, OPTIMUM_COLOUR).len() > 1, "dashed");
        assert!(texts(&out).iter().any(|t| t == "optimum"));
        assert_eq!(polylines(&out, PALETTE[0]), vec![50]);
    }

    #[test]
    fn marks_are_thin_vertical_lines_with_their_labels() {
        let mut c = chart(vec![band("q", 100, 0.0)]);
        c.marks = vec![
            (20, "new colour".into()),
            (60, "again".into()),
            (500, "outside".into()),
        ];
        let out = svg(&c).unwrap();
        let doc = roxmltree::Document::parse(&out).unwrap();
        let marks: Vec<_> = doc
            .descendants()
            .filter(|n| {
                n.has_tag_name("polyline") && n.attribute("stroke") == Some(&hex(MARK_COLOUR))
            })
            .collect();
        assert_eq!(marks.len(), 2);
        for m in marks {
            assert_eq!(m.attribute("stroke-width"), Some("1"));
            let xs: Vec<&str> = m
                .attribute("points")
                .unwrap()
                .split_whitespace()
                .map(|p| p.split(',').next().unwrap())
                .collect();
            assert_eq!(xs.len(), 2);
            assert_eq!(xs[0], xs[1], "vertical");
        }
        let t = texts(&out);
        assert!(t.iter().any(|s| s == "new colour") && t.iter().any(|s| s == "again"));
        assert!(!t.iter().any(|s| s == "outside"));
    }

    #[test]
    fn same_chart_same_bytes() {
        let mut c = chart(vec![band("q", 200, 0.0), band("if", 200, 3.5)]);
        c.optimum = Some(("optimum".into(), vec![210.0; 200]));
        c.marks = vec![(100, "change".into())];
        assert_eq!(svg(&c).unwrap(), svg(&c.clone()).unwrap());
    }

    #[test]
    fn nan_values_are_skipped_and_the_document_still_parses() {
        let mut b = band("q", 20, 0.0);
        b.mean[3] = f64::NAN;
        b.lo[0] = f64::NAN;
        b.hi[10] = f64::INFINITY;
        b.lo[11] = f64::NAN;
        let mut c = chart(vec![b]);
        c.optimum = Some(("optimum".into(), vec![f64::NAN, 30.0, 30.0]));
        let out = svg(&c).unwrap();
        assert_eq!(polylines(&out, PALETTE[0]), vec![19]);
        let doc = roxmltree::Document::parse(&out).unwrap();
        let runs = doc
            .descendants()
            .filter(|n| n.has_tag_name("polygon") && n.attribute("fill") == Some(&hex(PALETTE[0])))
            .count();
        assert_eq!(runs, 2, "episodes 2-10 and 13-20");
        assert!(!out.contains("NaN") && !out.contains("inf"));
    }

    #[test]
    fn y_axis_spans_what_is_shown_not_from_zero() {
        let mut c = chart(vec![band("q", 10, 100.0)]);
        c.bands[0].lo[4] = f64::NAN;
        let ys = y_range(&c).unwrap();
        // lo from 99 to 108, hi from 101 to 110: padded by 5% of 11
        assert!((ys.start - (99.0 - 0.55)).abs() < 1e-9, "{ys:?}");
        assert!((ys.end - (110.0 + 0.55)).abs() < 1e-9, "{ys:?}");
        c.optimum = Some(("optimum".into(), vec![120.0]));
        assert!((y_range(&c).unwrap().end - 121.05).abs() < 1e-9);
        let flat = chart(vec![Band {
            name: "flat".into(),
            mean: vec![5.0],
            lo: vec![5.0],
            hi: vec![5.0],
        }]);
        assert_eq!(y_range(&flat).unwrap(), 4.0..6.0);
        assert!(svg(&flat).is_ok(), "one point still draws");
    }

    #[test]
    fn bad_charts_are_one_line_errors() {
        let nan = Band {
            name: "n".into(),
            mean: vec![f64::NAN],
            lo: vec![f64::NAN],
            hi: vec![f64::NAN],
        };
        let mut short = band("short\u{1b}", 5, 0.0);
        short.hi.pop();
        let cases = [
            (chart(vec![]), SvgError::NoBands),
            (
                chart(vec![band("e", 0, 0.0)]),
                SvgError::EmptyBand("e".into()),
            ),
            (chart(vec![nan]), SvgError::NothingFinite),
            (
                chart(vec![short]),
                SvgError::Lengths {
                    name: "short\\u{1b}".into(),
                    mean: 5,
                    lo: 5,
                    hi: 4,
                },
            ),
            (
                chart(vec![band("b", 3, 0.0); 10]),
                SvgError::TooManyBands { found: 10, max: 9 },
            ),
        ];
        for (c, want) in cases {
            let got = svg(&c).unwrap_err();
            assert_eq!(got, want);
            assert!(!got.to_string().contains('\n'), "{got}");
        }
    }

    #[test]
    fn control_characters_and_markup_in_names_stay_valid_xml() {
        let mut c = chart(vec![band("<q> & \"if\"\u{1b}[2J", 5, 0.0)]);
        c.title = "a\0b".into();
        let out = svg(&c).unwrap();
        let t = texts(&out);
        assert!(t.iter().any(|s| s == "<q> & \"if\"\\u{1b}[2J"), "{t:?}");
        assert!(t.iter().any(|s| s == "a\\0b"));
    }

    #[test]
    fn a_thousand_points_by_four_bands_draw_every_point() {
        let bands = (0..4).map(|i| band("b", 1000, i as f64)).collect();
        let mut c = chart(bands);
        c.optimum = Some(("optimum".into(), vec![1010.0; 1000]));
        let out = svg(&c).unwrap();
        for colour in &PALETTE[..4] {
            assert_eq!(polylines(&out, *colour), vec![1000]);
        }
    }
}
