//! The running episode plot (`g` switches between the episode length and the return: the
//! values, a moving average, the optimum, and the episodes truncated or with a wrong drop
//! marked) and the share of decisions each model took per episode (the paper's Fig 4),
//! drawn cell by cell with the theme's glyphs so that they read in ASCII and without
//! colour.

use crate::agent::{Controller, EpisodeRow, Phase};
use crate::tui::app::PlotKind;
use crate::tui::theme::Theme;
use crate::tui::view::put;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Widget};

/// Window of the moving average, in episodes.
pub const AVERAGE_WINDOW: usize = 10;
const GUTTER: u16 = 5;

pub struct EpisodePlot<'a> {
    pub history: &'a [EpisodeRow],
    pub kind: PlotKind,
    pub theme: &'a Theme,
}

pub struct SharePlot<'a> {
    pub history: &'a [EpisodeRow],
    pub theme: &'a Theme,
}

/// Episodes per column so that `n` episodes fit in `width` columns.
pub fn bucket_size(n: usize, width: usize) -> usize {
    n.div_ceil(width.max(1)).max(1)
}

/// Moving average of the last `window` values at each index.
pub fn moving_average(values: &[f64], window: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(values.len());
    let mut sum = 0.0;
    for (i, v) in values.iter().enumerate() {
        sum += v;
        if i >= window {
            sum -= values[i - window];
        }
        out.push(sum / (i + 1).min(window) as f64);
    }
    out
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// The y-axis of a plot: from just below the smallest value shown to just above the
/// largest (a margin of 5% of the range, at least 1), on whole numbers. It depends on the
/// data only, so that the same data gets the same axis at any size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Axis {
    pub lo: f64,
    pub hi: f64,
}

impl Axis {
    pub fn around(values: impl Iterator<Item = f64>) -> Axis {
        let (min, max) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
        let (min, max) = if min.is_finite() {
            (min, max)
        } else {
            (0.0, 0.0)
        };
        let margin = (0.05 * (max - min)).max(1.0);
        Axis {
            lo: (min - margin).floor(),
            hi: (max + margin).ceil(),
        }
    }

    /// The row (from the top, of `height`) where `v` is drawn: `hi` on the first, `lo` on
    /// the last.
    pub fn row(&self, v: f64, height: u16) -> u16 {
        let h = f64::from(height.saturating_sub(1));
        let up = ((v - self.lo) / (self.hi - self.lo)).clamp(0.0, 1.0);
        (h - (up * h).round()) as u16
    }

    /// The screen row of `v` in `plot`: where its label and its points both go.
    fn screen_row(&self, v: f64, plot: Rect) -> u16 {
        plot.y + self.row(v, plot.height)
    }
}

/// What the episode plot shows of each episode.
struct Series {
    title: &'static str,
    value: &'static str,
    flag: &'static str,
    short_flag: &'static str,
    of: fn(&EpisodeRow) -> (f64, f64, bool),
}

impl PlotKind {
    fn series(self) -> Series {
        match self {
            PlotKind::Length => Series {
                title: "Episode length",
                value: "steps",
                flag: "truncated",
                short_flag: "cut",
                of: |r| (f64::from(r.steps), f64::from(r.optimal_steps), r.truncated),
            },
            PlotKind::Return => Series {
                title: "Return",
                value: "return",
                flag: "wrong drop",
                short_flag: "wrong",
                of: |r| (r.ret, r.optimal_return, r.wrong_drops > 0),
            },
        }
    }

    /// The other plot (`g`).
    pub fn other(self) -> PlotKind {
        match self {
            PlotKind::Length => PlotKind::Return,
            PlotKind::Return => PlotKind::Length,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            PlotKind::Length => "length",
            PlotKind::Return => "return",
        }
    }
}

fn plot_area(inner: Rect, gutter: u16) -> Rect {
    Rect {
        x: inner.x + gutter,
        y: inner.y,
        width: inner.width.saturating_sub(gutter),
        height: inner.height.saturating_sub(1),
    }
}

fn framed<'a>(
    area: Rect,
    buf: &mut Buffer,
    title: Vec<Span<'a>>,
    legend: Vec<Span<'a>>,
    t: &Theme,
) -> Rect {
    let block = Block::bordered()
        .border_set(t.border())
        .border_style(t.dim())
        .title(Line::from(title))
        .title_bottom(Line::from(legend));
    let inner = block.inner(area);
    block.render(area, buf);
    inner
}

/// The x-axis labels: first and last episode numbers.
fn x_labels(buf: &mut Buffer, inner: Rect, plot: Rect, first: u32, last: u32, t: &Theme) {
    let y = inner.bottom().saturating_sub(1);
    put(buf, inner, plot.x, y, &format!("{first}"), t.dim());
    let l = format!("episode {last}");
    let x = plot.right().saturating_sub(l.len() as u16).max(plot.x + 4);
    put(buf, inner, x, y, &l, t.dim());
}

/// One column of the episode plot: the mean value and optimum of its episodes, the moving
/// average at its last episode, and whether one of them is flagged.
struct Column {
    value: f64,
    average: f64,
    optimum: f64,
    flagged: bool,
}

impl Widget for EpisodePlot<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let t = self.theme;
        let series = self.kind.series();
        let title = vec![
            Span::styled(format!(" {} ", series.title), t.title()),
            Span::styled(format!("g: {} ", self.kind.other().name()), t.dim()),
        ];
        let inner = framed(area, buf, title, legend(&series, area.width, t), t);
        let rows: Vec<(f64, f64, bool)> = self.history.iter().map(series.of).collect();
        let axis = Axis::around(rows.iter().flat_map(|r| [r.0, r.1]));
        let label = |v: f64| format!("{v:.0}");
        let gutter = [axis.lo, axis.hi]
            .iter()
            .map(|&v| label(v).len() as u16 + 1)
            .max()
            .unwrap_or(GUTTER);
        let plot = plot_area(inner, gutter);
        if rows.is_empty() || plot.width < 2 || plot.height < 2 {
            Paragraph::new("no finished episode yet").render(inner, buf);
            return;
        }
        let cols = columns(&rows, bucket_size(rows.len(), plot.width as usize));
        draw_columns(buf, plot, &axis, &cols, t);
        // y labels: the axis' ends, and the last optimum on its line
        let y_label = |buf: &mut Buffer, v: f64, style| {
            let s = format!("{:>w$}", label(v), w = usize::from(gutter - 1));
            put(buf, inner, inner.x, axis.screen_row(v, plot), &s, style);
        };
        y_label(buf, axis.hi, t.dim());
        y_label(buf, axis.lo, t.dim());
        y_label(buf, last_optimum(&cols), t.optimal());
        let last = self.history.last().map_or(0, |r| r.episode + 1);
        let first = self.history.first().map_or(0, |r| r.episode + 1);
        x_labels(buf, inner, plot, first, last, t);
    }
}

/// The episode plot's legend for the bottom border, in short words where the long ones do
/// not fit in `width`.
fn legend(series: &Series, width: u16, t: &Theme) -> Vec<Span<'static>> {
    let g = t.glyphs();
    let mean_of = format!("mean of {AVERAGE_WINDOW}");
    let entries = [
        (g.steps, series.value, series.value, t.steps()),
        (g.average, mean_of.as_str(), "mean", t.average()),
        (g.optimal, "optimal", "opt", t.optimal()),
        (g.flagged, series.flag, series.short_flag, t.bad()),
    ];
    let long: usize = entries.iter().map(|e| e.1.len() + 3).sum();
    let short = long + 1 > usize::from(width.saturating_sub(2));
    let mut legend = vec![Span::raw(" ")];
    legend.extend(entries.iter().map(|&(glyph, long, brief, style)| {
        Span::styled(
            format!("{glyph} {} ", if short { brief } else { long }),
            style,
        )
    }));
    legend
}

/// The episodes `rows` (value, optimum, flagged) in columns of `b` episodes each.
fn columns(rows: &[(f64, f64, bool)], b: usize) -> Vec<Column> {
    let values: Vec<f64> = rows.iter().map(|r| r.0).collect();
    let avg = moving_average(&values, AVERAGE_WINDOW);
    (0..rows.len().div_ceil(b))
        .map(|c| {
            let r = c * b..((c + 1) * b).min(rows.len());
            let chunk = &rows[r.clone()];
            Column {
                value: mean(&values[r.clone()]),
                average: avg[r.end - 1],
                optimum: chunk.iter().map(|x| x.1).sum::<f64>() / chunk.len() as f64,
                flagged: chunk.iter().any(|x| x.2),
            }
        })
        .collect()
}

/// The optimum of the last column, where the optimum's line runs on to the right edge.
fn last_optimum(cols: &[Column]) -> f64 {
    cols.last().map_or(0.0, |c| c.optimum)
}

/// The average first; the optimum over it, as a line running on past the data to the
/// right edge at `last_optimum`; on top the episodes off the optimum's row (an episode on
/// it reads as the line: optimal) and every flagged one.
fn draw_columns(buf: &mut Buffer, plot: Rect, axis: &Axis, cols: &[Column], t: &Theme) {
    let g = t.glyphs();
    let cell = |buf: &mut Buffer, x: u16, v: f64, glyph: char, style| {
        put(
            buf,
            plot,
            x,
            axis.screen_row(v, plot),
            &glyph.to_string(),
            style,
        );
    };
    for (x, c) in (plot.x..).zip(cols) {
        cell(buf, x, c.average, g.average, t.average());
    }
    for x in plot.x..plot.right() {
        let optimum = cols
            .get(usize::from(x - plot.x))
            .map_or(last_optimum(cols), |c| c.optimum);
        cell(buf, x, optimum, g.optimal, t.optimal());
    }
    for (x, c) in (plot.x..).zip(cols) {
        if c.flagged {
            cell(buf, x, c.value, g.flagged, t.bad());
        } else if axis.screen_row(c.value, plot) != axis.screen_row(c.optimum, plot) {
            cell(buf, x, c.value, g.steps, t.steps());
        }
    }
}

impl Widget for SharePlot<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let t = self.theme;
        let g = t.glyphs();
        let title = vec![
            Span::styled(" Decisions per model ", t.title()),
            Span::styled(format!("{} pi ", g.share_pi), t.model(Controller::Pi)),
            Span::styled(format!("{} Phi ", g.share_phi), t.model(Controller::Phi)),
            Span::styled(format!("{} Q ", g.share_q), t.model(Controller::Q)),
        ];
        let inner = framed(area, buf, title, Vec::new(), t);
        let plot = plot_area(inner, GUTTER);
        let rows: Vec<&EpisodeRow> = self
            .history
            .iter()
            .filter(|r| r.phase == Phase::Test)
            .collect();
        if rows.is_empty() || plot.width < 2 || plot.height < 2 {
            Paragraph::new("the shares appear when an episode after training ends")
                .render(inner, buf);
            return;
        }
        let b = bucket_size(rows.len(), plot.width as usize);
        let h = plot.height;
        for c in 0..rows.len().div_ceil(b) {
            let chunk = &rows[c * b..((c + 1) * b).min(rows.len())];
            let m = |f: fn(&EpisodeRow) -> f64| {
                chunk.iter().map(|r| f(r)).sum::<f64>() / chunk.len() as f64
            };
            let (pi, phi, q) = (m(|r| r.frac_pi), m(|r| r.frac_phi), m(|r| r.frac_q));
            let cells = |v: f64| (v.clamp(0.0, 1.0) * f64::from(h)).round() as u16;
            let a = cells(pi);
            let b2 = cells(pi + phi).max(a);
            let c2 = cells(pi + phi + q).max(b2);
            let x = plot.x + c as u16;
            for r in 0..c2.min(h) {
                let (glyph, style) = if r < a {
                    (g.share_pi, t.model(Controller::Pi))
                } else if r < b2 {
                    (g.share_phi, t.model(Controller::Phi))
                } else {
                    (g.share_q, t.model(Controller::Q))
                };
                put(
                    buf,
                    plot,
                    x,
                    plot.bottom() - 1 - r,
                    &glyph.to_string(),
                    style,
                );
            }
        }
        put(buf, inner, inner.x, plot.y, "100%", t.dim());
        put(buf, inner, inner.x, plot.bottom() - 1, "  0%", t.dim());
        let first = rows.first().map_or(0, |r| r.episode + 1);
        let last = rows.last().map_or(0, |r| r.episode + 1);
        x_labels(buf, inner, plot, first, last, t);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tui::theme::Depth;
    use crate::tui::view::buffer_text;

    #[test]
    fn tui_moving_average_and_buckets() {
        assert_eq!(
            moving_average(&[2.0, 4.0, 6.0, 8.0], 2),
            vec![2.0, 3.0, 5.0, 7.0]
        );
        assert_eq!(bucket_size(10, 20), 1);
        assert_eq!(bucket_size(100, 30), 4);
        assert_eq!(bucket_size(0, 0), 1);
    }

    /// Episodes of 12 to 18 steps (optimal 12), the fourth truncated, the sixth with a
    /// wrong drop.
    fn history() -> Vec<EpisodeRow> {
        (0..20u32)
            .map(|i| EpisodeRow {
                seed: 1,
                episode: i,
                phase: Phase::Test,
                steps: 12 + (i * 5) % 7,
                optimal_steps: 12,
                ret: 141.0 - f64::from((i * 5) % 7) - if i == 5 { 100.0 } else { 0.0 },
                optimal_return: 141.0,
                wrong_drops: u32::from(i == 5),
                duration: 10.0,
                truncated: i == 3,
                frac_pi: 1.0,
                frac_phi: 0.0,
                frac_q: 0.0,
            })
            .collect()
    }

    fn plot(kind: PlotKind, w: u16, h: u16) -> Vec<String> {
        let theme = Theme {
            depth: Depth::Mono,
            ascii: true,
        };
        let area = Rect::new(0, 0, w, h);
        let mut buf = Buffer::empty(area);
        EpisodePlot {
            history: &history(),
            kind,
            theme: &theme,
        }
        .render(area, &mut buf);
        buffer_text(&buf).lines().map(str::to_string).collect()
    }

    /// The y label of each plot row that has one, with the plot's first column.
    fn y_labels(lines: &[String]) -> (Vec<(usize, String)>, usize) {
        let rows = &lines[1..lines.len() - 2];
        // the gutter: up to the first column that is blank on every row
        let x = (1..)
            .find(|&x| rows.iter().all(|l| &l[x..=x] == " "))
            .unwrap();
        let labels = rows
            .iter()
            .enumerate()
            .filter_map(|(i, l)| {
                let label = l[1..x].trim();
                (!label.is_empty()).then(|| (i + 1, label.to_string()))
            })
            .collect();
        (labels, x + 1)
    }

    /// The plot column (from 0) of the highest value drawn.
    fn highest(lines: &[String], x0: usize) -> Option<usize> {
        lines[1..lines.len() - 2]
            .iter()
            .find_map(|l| l[x0..].find(['o', 'x']))
    }

    #[test]
    fn tui_the_axis_runs_from_just_below_the_minimum_to_just_above_the_maximum() {
        assert_eq!(
            Axis::around([12.0, 18.0].into_iter()),
            Axis { lo: 11.0, hi: 19.0 }
        );
        assert_eq!(
            Axis::around([-300.0, 141.0].into_iter()),
            Axis {
                lo: -323.0,
                hi: 164.0
            }
        );
        let a = Axis { lo: 11.0, hi: 19.0 };
        assert_eq!((a.row(19.0, 9), a.row(11.0, 9), a.row(12.0, 9)), (0, 8, 7));
    }

    #[test]
    fn tui_the_same_data_is_drawn_the_same_at_any_size() {
        for (w, h) in [(40, 8), (60, 12), (90, 20)] {
            let lines = plot(PlotKind::Length, w, h);
            let (labels, x0) = y_labels(&lines);
            let text = lines.join("\n");
            // the axis' ends and the optimum, whatever the size
            assert_eq!(labels.first().map(|l| l.1.as_str()), Some("19"), "{text}");
            assert_eq!(labels.last().map(|l| l.1.as_str()), Some("11"), "{text}");
            let optimum = labels.iter().find(|l| l.1 == "12").expect("optimum label");
            // the optimum is a line on its row, running on to the right edge
            let row = &lines[optimum.0];
            assert!(row.trim_end_matches('|').ends_with("=="), "{text}");
            assert!(row.matches('=').count() > usize::from(w) / 4, "{text}");
            // one column per episode: the 18-step episode highest, the truncated one
            // flagged, the mean drawn as a line of its own
            assert_eq!(highest(&lines, x0), Some(4), "{text}");
            let plot_rows = &lines[1..lines.len() - 2];
            assert_eq!(
                plot_rows.iter().filter(|l| l[x0..].contains('x')).count(),
                1
            );
            let legend = if w < 50 { "x cut" } else { "x truncated" };
            assert!(text.contains(legend), "{text}");
            let inside = |l: &String| l[x0..l.len() - 1].contains('-');
            assert!(plot_rows.iter().any(inside), "{text}");
        }
    }

    #[test]
    fn tui_the_return_plot_flags_wrong_drops() {
        let lines = plot(PlotKind::Return, 60, 14);
        let text = lines.join("\n");
        assert!(text.contains(" Return g: length "), "{text}");
        assert!(text.contains("x wrong drop"), "{text}");
        let (labels, x0) = y_labels(&lines);
        // returns from 37 (the wrong drop) to 141: 5% of the range beyond each
        assert_eq!(labels.first().map(|l| l.1.as_str()), Some("147"), "{text}");
        assert_eq!(labels.last().map(|l| l.1.as_str()), Some("31"), "{text}");
        let flagged: Vec<usize> = lines[1..lines.len() - 2]
            .iter()
            .filter_map(|l| l[x0..].find('x'))
            .collect();
        assert_eq!(flagged, [5], "{text}");
    }
}
