//! The running episode-length plot (steps, a moving average, the optimal line) and the
//! share of decisions each model took per episode (the paper's Fig 4), drawn cell by cell
//! with the theme's glyphs so that they read in ASCII and without colour.

use crate::agent::{Controller, EpisodeRow, Phase};
use crate::tui::theme::Theme;
use crate::tui::view::put;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Widget};

/// Window of the moving average, in episodes.
pub const AVERAGE_WINDOW: usize = 10;
const GUTTER: u16 = 5;

pub struct LengthPlot<'a> {
    pub history: &'a [EpisodeRow],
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

fn plot_area(inner: Rect) -> Rect {
    Rect {
        x: inner.x + GUTTER,
        y: inner.y,
        width: inner.width.saturating_sub(GUTTER),
        height: inner.height.saturating_sub(1),
    }
}

fn framed<'a>(area: Rect, buf: &mut Buffer, title: Vec<Span<'a>>, t: &Theme) -> Rect {
    let block = Block::bordered()
        .border_set(t.border())
        .border_style(t.dim())
        .title(Line::from(title));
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

impl Widget for LengthPlot<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let t = self.theme;
        let g = t.glyphs();
        let title = vec![
            Span::styled(" Episode length ", t.title()),
            Span::styled(format!("{} steps ", g.steps), t.steps()),
            Span::styled(
                format!("{} mean of {AVERAGE_WINDOW} ", g.average),
                t.average(),
            ),
            Span::styled(format!("{} optimal ", g.optimal), t.optimal()),
        ];
        let inner = framed(area, buf, title, t);
        let plot = plot_area(inner);
        if self.history.is_empty() || plot.width < 2 || plot.height < 2 {
            Paragraph::new("no finished episode yet").render(inner, buf);
            return;
        }
        let steps: Vec<f64> = self.history.iter().map(|r| f64::from(r.steps)).collect();
        let optimal: Vec<f64> = self
            .history
            .iter()
            .map(|r| f64::from(r.optimal_steps))
            .collect();
        let avg = moving_average(&steps, AVERAGE_WINDOW);
        let b = bucket_size(steps.len(), plot.width as usize);
        let cols: Vec<(f64, f64, f64)> = (0..steps.len().div_ceil(b))
            .map(|c| {
                let r = c * b..((c + 1) * b).min(steps.len());
                (mean(&steps[r.clone()]), avg[r.end - 1], mean(&optimal[r]))
            })
            .collect();
        let top = cols
            .iter()
            .map(|c| c.0.max(c.1).max(c.2))
            .fold(1.0f64, f64::max)
            * 1.1;
        let h = f64::from(plot.height - 1);
        let row = |v: f64| plot.bottom() - 1 - ((v / top).clamp(0.0, 1.0) * h).round() as u16;
        for (i, &(s, a, o)) in cols.iter().enumerate() {
            let x = plot.x + i as u16;
            put(buf, plot, x, row(o), &g.optimal.to_string(), t.optimal());
            put(buf, plot, x, row(s), &g.steps.to_string(), t.steps());
            put(buf, plot, x, row(a), &g.average.to_string(), t.average());
        }
        // y labels: the top, the optimal of the last episode, zero
        let label = |buf: &mut Buffer, v: f64| {
            put(buf, inner, inner.x, row(v), &format!("{:>4.0}", v), t.dim());
        };
        label(buf, top);
        label(buf, 0.0);
        label(buf, *optimal.last().unwrap_or(&0.0));
        let last = self.history.last().map_or(0, |r| r.episode + 1);
        let first = self.history.first().map_or(0, |r| r.episode + 1);
        x_labels(buf, inner, plot, first, last, t);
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
        let inner = framed(area, buf, title, t);
        let plot = plot_area(inner);
        let rows: Vec<&EpisodeRow> = self
            .history
            .iter()
            .filter(|r| r.phase == Phase::Test)
            .collect();
        if rows.is_empty() || plot.width < 2 || plot.height < 2 {
            Paragraph::new("the shares appear after training").render(inner, buf);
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
}
