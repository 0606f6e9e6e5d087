//! The running episode plot (`g` switches between the episode length and the return,
//! each as the distance from the optimum from the episode's own start: the values, a
//! moving average, the optimum as one straight line, and the episodes truncated or with a
//! wrong drop marked) and the share of decisions each model took per episode (the paper's Fig 4),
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

/// The episodes each of `width` columns shows, so that `n` episodes span the whole width:
/// a run of episodes per column when there are more episodes than columns (their mean is
/// drawn), else each episode over a run of columns. The first column starts at the first
/// episode and the last ends at the last, so that the x-axis' labels at the plot's two
/// ends are the episodes drawn there.
pub fn spans(n: usize, width: usize) -> Vec<std::ops::Range<usize>> {
    if n == 0 || width == 0 {
        return Vec::new();
    }
    (0..width)
        .map(|x| {
            let lo = x * n / width;
            let hi = ((x + 1) * n / width).max(lo + 1);
            lo..hi
        })
        .collect()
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

/// Whole values per row of the y-axis, smallest first: 1 to 9, then 10, 15, 20, 25, 30,
/// 40, 50, 60, 80, 100, 150, ...
fn steps_per_row() -> impl Iterator<Item = f64> {
    let units = (1..10).map(f64::from);
    let tens = (0..).flat_map(|e| {
        [10.0, 15.0, 20.0, 25.0, 30.0, 40.0, 50.0, 60.0, 80.0].map(|m| m * 10f64.powi(e))
    });
    units.chain(tens)
}

/// The y-axis of a plot of `rows` rows: each row stands for one whole value, `step` apart
/// (1, 2, 5, 10, ...: the smallest at which the data and the optimum's 0 fit), so that a
/// row's label is the value drawn on it and a value drawn there is within half a step of
/// it. The optimum's 0 is on the bottom row when no value is below it and the optimum is a
/// least (steps), on the top row when none is above it and the optimum is a most (return).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Axis {
    /// The value of the bottom row.
    pub lo: f64,
    /// The values between two rows.
    pub step: f64,
    pub rows: u16,
}

impl Axis {
    pub fn fit(values: impl Iterator<Item = f64>, rows: u16, optimum_on_top: bool) -> Axis {
        let (min, max) = values.fold((0.0f64, 0.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
        let spare_rows = f64::from(rows.max(1) - 1);
        let step = steps_per_row()
            .find(|k| (max / k).ceil() - (min / k).floor() <= spare_rows)
            .unwrap_or(1.0);
        let bottom = (min / step).floor();
        let lo = if optimum_on_top && max <= 0.0 {
            // the optimum on the top row
            -spare_rows
        } else {
            bottom
        };
        Axis {
            lo: lo * step,
            step,
            rows,
        }
    }

    /// The value of the top row.
    pub fn hi(&self) -> f64 {
        self.lo + self.step * f64::from(self.rows.saturating_sub(1))
    }

    /// The row (from the top) on which `v` is drawn: the one whose value is nearest.
    pub fn row(&self, v: f64) -> u16 {
        let from_top = ((self.hi() - v) / self.step).round();
        from_top.clamp(0.0, f64::from(self.rows.saturating_sub(1))) as u16
    }

    /// The value a row stands for, and its label.
    pub fn value(&self, row: u16) -> f64 {
        self.hi() - self.step * f64::from(row)
    }

    /// The screen row of `v` in `plot`: where its label and its points both go.
    fn screen_row(&self, v: f64, plot: Rect) -> u16 {
        plot.y + self.row(v)
    }
}

/// What the episode plot shows of each episode: how far it is from the optimum from its
/// own start, so that the optimum is one straight line whatever the start.
struct Series {
    title: &'static str,
    value: &'static str,
    short_value: &'static str,
    flag: &'static str,
    short_flag: &'static str,
    of: fn(&EpisodeRow) -> (f64, bool),
    /// The optimum is the most a value can be (a return), not the least (steps).
    optimum_is_most: bool,
}

impl PlotKind {
    fn series(self) -> Series {
        match self {
            PlotKind::Length => Series {
                title: "Steps over the optimum",
                value: "episode",
                short_value: "ep",
                flag: "truncated",
                short_flag: "cut",
                of: |r| {
                    let extra = f64::from(r.steps) - f64::from(r.optimal_steps);
                    (extra, r.truncated)
                },
                optimum_is_most: false,
            },
            PlotKind::Return => Series {
                title: "Return minus the optimum",
                value: "episode",
                short_value: "ep",
                flag: "wrong drop",
                short_flag: "wrong",
                of: |r| (r.ret - r.optimal_return, r.wrong_drops > 0),
                optimum_is_most: true,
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

/// The x-axis labels: the episodes drawn in the plot's first and last columns, under them.
fn x_labels(buf: &mut Buffer, inner: Rect, plot: Rect, first: u32, last: u32, t: &Theme) {
    let y = inner.bottom().saturating_sub(1);
    put(buf, inner, plot.x, y, &format!("{first}"), t.dim());
    let l = format!("episode {last}");
    let x = plot.right().saturating_sub(l.len() as u16).max(plot.x + 4);
    put(buf, inner, x, y, &l, t.dim());
}

/// One column of the episode plot: the mean value of its episodes, the moving average at
/// its last episode, and whether one of them is flagged.
struct Column {
    value: f64,
    average: f64,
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
        let rows: Vec<(f64, bool)> = self.history.iter().map(series.of).collect();
        // one axis from the episodes themselves: a column's mean and the moving average
        // lie between their smallest and largest
        let height = inner.height.saturating_sub(1);
        let axis = Axis::fit(rows.iter().map(|r| r.0), height, series.optimum_is_most);
        let label = |v: f64| format!("{v:.0}");
        let gutter = [axis.lo, axis.hi()]
            .iter()
            .map(|&v| label(v).len() as u16 + 1)
            .max()
            .unwrap_or(GUTTER);
        let plot = plot_area(inner, gutter);
        if rows.is_empty() || plot.width < 2 || plot.height < 2 {
            Paragraph::new("no finished episode yet").render(inner, buf);
            return;
        }
        let cols = columns(&rows, plot.width as usize);
        draw_columns(buf, plot, &axis, &cols, t);
        // y labels: the axis' ends, the optimum's row, and the rows of the highest and
        // lowest values drawn, each the value of its row
        let (lowest, highest) = cols.iter().fold((0.0f64, 0.0f64), |(lo, hi), c| {
            (lo.min(c.value), hi.max(c.value))
        });
        let mut labelled = vec![axis.row(axis.hi()), axis.row(axis.lo)];
        labelled.extend([axis.row(highest), axis.row(lowest)]);
        for row in labelled {
            let s = format!(
                "{:>w$}",
                label(axis.value(row)),
                w = usize::from(gutter - 1)
            );
            put(buf, inner, inner.x, plot.y + row, &s, t.dim());
        }
        let zero = format!("{:>w$}", label(0.0), w = usize::from(gutter - 1));
        put(
            buf,
            inner,
            inner.x,
            axis.screen_row(0.0, plot),
            &zero,
            t.optimal(),
        );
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
        (g.steps, series.value, series.short_value, t.steps()),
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

/// The episodes `rows` (value, flagged) over `width` columns (see [`spans`]).
fn columns(rows: &[(f64, bool)], width: usize) -> Vec<Column> {
    let values: Vec<f64> = rows.iter().map(|r| r.0).collect();
    let avg = moving_average(&values, AVERAGE_WINDOW);
    spans(rows.len(), width)
        .into_iter()
        .map(|r| Column {
            value: mean(&values[r.clone()]),
            average: avg[r.end - 1],
            flagged: rows[r].iter().any(|x| x.1),
        })
        .collect()
}

/// The optimum first, as one straight line at 0 across the plot; the average over it; on
/// top every episode (an optimal one on the optimum's line: the robot's points are never
/// hidden by it), a flagged one in red.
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
    for x in plot.x..plot.right() {
        cell(buf, x, 0.0, g.optimal, t.optimal());
    }
    for (x, c) in (plot.x..).zip(cols) {
        cell(buf, x, c.average, g.average, t.average());
    }
    for (x, c) in (plot.x..).zip(cols) {
        if c.flagged {
            cell(buf, x, c.value, g.flagged, t.bad());
        } else {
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
        let h = plot.height;
        for (x, span) in (plot.x..).zip(spans(rows.len(), plot.width as usize)) {
            let chunk = &rows[span];
            let m = |f: fn(&EpisodeRow) -> f64| {
                chunk.iter().map(|r| f(r)).sum::<f64>() / chunk.len() as f64
            };
            let (pi, phi, q) = (m(|r| r.frac_pi), m(|r| r.frac_phi), m(|r| r.frac_q));
            let cells = |v: f64| (v.clamp(0.0, 1.0) * f64::from(h)).round() as u16;
            let a = cells(pi);
            let b2 = cells(pi + phi).max(a);
            let c2 = cells(pi + phi + q).max(b2);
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
    fn tui_moving_average_and_spans() {
        assert_eq!(
            moving_average(&[2.0, 4.0, 6.0, 8.0], 2),
            vec![2.0, 3.0, 5.0, 7.0]
        );
        // more episodes than columns: runs of 1 or 2, from the first to the last
        let s = spans(109, 74);
        assert_eq!((s.len(), s[0].start, s[73].end), (74, 0, 109));
        assert!(s.windows(2).all(|w| w[0].end == w[1].start), "{s:?}");
        // fewer: each episode over a run of columns
        assert_eq!(spans(3, 6), [0..1, 0..1, 1..2, 1..2, 2..3, 2..3]);
        assert!(spans(0, 10).is_empty());
    }

    fn row(i: u32, steps: u32, optimal_steps: u32, ret: f64, optimal_return: f64) -> EpisodeRow {
        EpisodeRow {
            seed: 1,
            episode: i,
            phase: Phase::Test,
            steps,
            optimal_steps,
            ret,
            optimal_return,
            wrong_drops: 0,
            duration: 10.0,
            truncated: false,
            frac_pi: 1.0,
            frac_phi: 0.0,
            frac_q: 0.0,
        }
    }

    /// Episodes of 12 to 18 steps (optimal 12), the fourth truncated, the sixth with a
    /// wrong drop.
    fn history() -> Vec<EpisodeRow> {
        (0..20u32)
            .map(|i| {
                let extra = (i * 5) % 7;
                let wrong = if i == 5 { 100.0 } else { 0.0 };
                EpisodeRow {
                    wrong_drops: u32::from(i == 5),
                    truncated: i == 3,
                    ..row(i, 12 + extra, 12, 141.0 - f64::from(extra) - wrong, 141.0)
                }
            })
            .collect()
    }

    fn theme(ascii: bool) -> Theme {
        Theme {
            depth: Depth::Mono,
            ascii,
        }
    }

    fn draw(widget: impl Widget, w: u16, h: u16) -> Vec<String> {
        let area = Rect::new(0, 0, w, h);
        let mut buf = Buffer::empty(area);
        widget.render(area, &mut buf);
        buffer_text(&buf).lines().map(str::to_string).collect()
    }

    fn plot_of(history: &[EpisodeRow], kind: PlotKind, ascii: bool, w: u16, h: u16) -> Vec<String> {
        let theme = theme(ascii);
        draw(
            EpisodePlot {
                history,
                kind,
                theme: &theme,
            },
            w,
            h,
        )
    }

    fn plot(kind: PlotKind, w: u16, h: u16) -> Vec<String> {
        plot_of(&history(), kind, true, w, h)
    }

    /// The plot's rows (inside the border, above the x labels) as characters.
    fn plot_rows(lines: &[String]) -> Vec<Vec<char>> {
        lines[1..lines.len() - 2]
            .iter()
            .map(|l| l.chars().collect())
            .collect()
    }

    /// The y label of each plot row that has one (its index in `plot_rows`), with the
    /// plot's first column.
    fn y_labels(lines: &[String]) -> (Vec<(usize, String)>, usize) {
        let rows = plot_rows(lines);
        // the gutter: up to the first column that is blank on every row
        let x = (1..).find(|&x| rows.iter().all(|l| l[x] == ' ')).unwrap();
        let labels = rows
            .iter()
            .enumerate()
            .filter_map(|(i, l)| {
                let label: String = l[1..x].iter().collect();
                let label = label.trim();
                (!label.is_empty()).then(|| (i, label.to_string()))
            })
            .collect();
        (labels, x + 1)
    }

    /// The label of the plot row where `glyph` is drawn in plot column `col`.
    fn label_at(lines: &[String], col: usize, glyph: char) -> Option<String> {
        let (labels, x0) = y_labels(lines);
        let rows = plot_rows(lines);
        let r = rows.iter().position(|l| l[x0 + col] == glyph)?;
        labels.into_iter().find(|l| l.0 == r).map(|l| l.1)
    }

    #[test]
    fn tui_each_row_stands_for_one_value_with_the_optimum_at_an_end() {
        let a = Axis::fit([0.0, 6.0].into_iter(), 9, false);
        assert_eq!((a.lo, a.step, a.hi()), (0.0, 1.0, 8.0));
        assert_eq!((a.row(8.0), a.row(0.0), a.row(1.0)), (0, 8, 7));
        assert_eq!(a.value(7), 1.0);
        // a truncation's 188 extra steps on 8 rows: 30 a row, the 188 on the row of 180
        let a = Axis::fit([0.0, 1.0, 188.0].into_iter(), 8, false);
        assert_eq!((a.lo, a.step), (0.0, 30.0));
        assert_eq!(a.value(a.row(188.0)), 180.0);
        // returns short of the optimum: 0 on the top row
        let a = Axis::fit([-310.0, -1.0].into_iter(), 10, true);
        assert_eq!((a.hi(), a.step, a.row(0.0)), (0.0, 40.0, 0));
        assert_eq!(a.value(a.row(-310.0)), -320.0);
    }

    #[test]
    fn tui_a_row_is_labelled_with_the_value_drawn_on_it_in_unicode_and_ascii() {
        // ten optimal episodes of 10 steps and one of 11: the 11 is one step over the
        // optimum, drawn on the row labelled 1, never on the optimum's
        let mut h: Vec<EpisodeRow> = (0..10).map(|i| row(i, 10, 10, 142.0, 142.0)).collect();
        h.push(row(10, 11, 10, 141.0, 142.0));
        for (ascii, point) in [(true, 'o'), (false, '•')] {
            for (w, hgt) in [(40, 8), (60, 12), (90, 20)] {
                for (kind, over) in [(PlotKind::Length, "1"), (PlotKind::Return, "-1")] {
                    let lines = plot_of(&h, kind, ascii, w, hgt);
                    let text = lines.join("\n");
                    let (_, x0) = y_labels(&lines);
                    let last = usize::from(w) - 2 - x0;
                    assert_eq!(
                        label_at(&lines, last, point).as_deref(),
                        Some(over),
                        "{text}"
                    );
                    assert_eq!(label_at(&lines, 0, point).as_deref(), Some("0"), "{text}");
                }
            }
        }
    }

    #[test]
    fn tui_a_perfect_robot_is_one_flat_line_whatever_the_optimum_of_each_start() {
        // optimal every time, from starts whose optimum is 11 or 12 steps
        let h: Vec<EpisodeRow> = (0..30)
            .map(|i| {
                let opt = 11 + i % 2;
                row(i, opt, opt, 153.0 - f64::from(opt), 153.0 - f64::from(opt))
            })
            .collect();
        for kind in [PlotKind::Length, PlotKind::Return] {
            for (ascii, point) in [(true, 'o'), (false, '•')] {
                let lines = plot_of(&h, kind, ascii, 60, 12);
                let text = lines.join("\n");
                let (labels, x0) = y_labels(&lines);
                let rows = plot_rows(&lines);
                let drawn: Vec<usize> = (0..rows.len())
                    .filter(|&r| rows[r][x0..rows[r].len() - 1].iter().any(|&c| c != ' '))
                    .collect();
                assert_eq!(drawn.len(), 1, "{text}");
                let line = &rows[drawn[0]][x0..rows[drawn[0]].len() - 1];
                assert!(line.iter().all(|&c| c == point), "{text}");
                assert!(labels.contains(&(drawn[0], "0".to_string())), "{text}");
            }
        }
    }

    #[test]
    fn tui_the_x_labels_are_the_episodes_drawn_at_the_plots_two_ends() {
        // 109 episodes in 74 columns: the shares fill the plot to its right edge
        let h: Vec<EpisodeRow> = (0..109).map(|i| row(i, 12, 12, 141.0, 141.0)).collect();
        let theme = theme(true);
        let lines = draw(
            SharePlot {
                history: &h,
                theme: &theme,
            },
            80,
            12,
        );
        let text = lines.join("\n");
        let bottom: Vec<char> = lines[lines.len() - 3].chars().collect();
        // `|  0% ####...#|`: the plot from column 6 to 78, the last column drawn
        assert_eq!(bottom[78], '#', "{text}");
        assert!(bottom[6..79].iter().all(|&c| c == '#'), "{text}");
        let ticks = &lines[lines.len() - 2];
        assert!(ticks.starts_with("|     1 "), "{text}");
        assert!(ticks.ends_with(" episode 109|"), "{text}");
        // and the episode plot: its last column holds the last episode, under its label
        for (w, hgt) in [(40, 8), (60, 12), (90, 20)] {
            let lines = plot(PlotKind::Length, w, hgt);
            let text = lines.join("\n");
            let rows = plot_rows(&lines);
            let right = usize::from(w) - 2;
            assert!(rows.iter().any(|l| l[right] == 'o'), "{text}");
            assert!(lines[lines.len() - 2].ends_with(" episode 20|"), "{text}");
        }
    }

    #[test]
    fn tui_the_length_plot_flags_truncations_and_draws_the_mean() {
        for (w, h) in [(40, 8), (60, 12), (90, 20)] {
            let lines = plot(PlotKind::Length, w, h);
            let text = lines.join("\n");
            let (labels, x0) = y_labels(&lines);
            assert!(labels.iter().any(|l| l.1 == "0"), "{text}");
            // the highest, 6 steps over, labelled with its row's value
            let highest = labels.iter().map(|l| l.1.parse::<i32>().unwrap());
            assert!(highest.clone().any(|v| (v - 6).abs() <= 1), "{text}");
            let rows = plot_rows(&lines);
            assert_eq!(rows.iter().filter(|l| l[x0..].contains(&'x')).count(), 1);
            let legend = if w < 50 { "x cut" } else { "x truncated" };
            assert!(text.contains(legend), "{text}");
            let inside = |l: &Vec<char>| l[x0..l.len() - 1].contains(&'-');
            assert!(rows.iter().any(inside), "{text}");
        }
    }

    #[test]
    fn tui_the_return_plot_flags_wrong_drops() {
        let lines = plot(PlotKind::Return, 60, 14);
        let text = lines.join("\n");
        assert!(
            text.contains(" Return minus the optimum g: length "),
            "{text}"
        );
        assert!(text.contains("x wrong drop"), "{text}");
        let (labels, x0) = y_labels(&lines);
        // the optimum on the top row, the wrong drop's -104 on the row of -105 (15 a row)
        assert_eq!(labels.first(), Some(&(0, "0".to_string())), "{text}");
        let rows = plot_rows(&lines);
        let flagged: Vec<usize> = (0..rows.len())
            .filter(|&r| rows[r][x0..].contains(&'x'))
            .collect();
        assert_eq!(flagged.len(), 1, "{text}");
        let label = labels
            .iter()
            .find(|l| l.0 == flagged[0])
            .map(|l| l.1.clone());
        assert_eq!(label.as_deref(), Some("-105"), "{text}");
    }
}
