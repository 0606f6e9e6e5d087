//! The audience of `sorter serve --present`: one visitor presents (their own session, as
//! any visitor's) and watchers see the presenter's robot live, read-only, each at the size
//! of their own window.
//!
//! What is shared is a picture per window size: the presenter's thread, when it draws its
//! own frame, also draws the app at every size a watcher asked for (one render per size,
//! however many watch at it, at most every [`RENDER_INTERVAL`]) into a buffer the watchers
//! copy. Each watcher's thread converts the copy to its own terminal (colour depth, ASCII
//! glyphs: [`fit`]) and sends only what changed since its last frame. So the presenter
//! pays one view per size ten times a second at most, and a watcher's window change costs
//! a render at the new size only if no one watches at it yet.

use crate::serve::session::ToSession;
use crate::tui::theme::{Depth, Theme};
use crate::tui::{App, view};
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::buffer::{Buffer, Cell};
use ratatui::style::Color;
use std::collections::HashMap;
use std::sync::mpsc::Sender;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// The most often the presenter draws the watchers' pictures of one size.
pub const RENDER_INTERVAL: Duration = Duration::from_millis(100);

/// The presenter (when one is on) and the pictures the watchers asked for.
#[derive(Default)]
pub struct Stage {
    inner: Mutex<Inner>,
}

#[derive(Default)]
struct Inner {
    presenter: Option<Presenter>,
    renders: HashMap<(u16, u16), Render>,
    watchers: usize,
    /// Counts every change a watcher must see: a new picture, the presenter come or gone.
    version: u64,
    /// When every size was last drawn (one clock for all, so that the sizes are drawn
    /// together and a presenter at rest stops drawing).
    drawn_at: Option<Instant>,
}

struct Presenter {
    id: u64,
    name: String,
    /// The presenter's session, woken to draw when a watcher needs a picture now.
    wake: Sender<ToSession>,
}

/// The pictures of one size, and who wants them.
struct Render {
    terminal: Option<Terminal<TestBackend>>,
    picture: Option<Arc<Buffer>>,
    watchers: usize,
}

impl Stage {
    pub fn new() -> Arc<Stage> {
        Arc::new(Stage::default())
    }

    fn lock(&self) -> MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Session `id` of `name` presents, unless someone else does.
    pub fn present(
        self: &Arc<Self>,
        id: u64,
        name: &str,
        wake: Sender<ToSession>,
    ) -> Option<OnStage> {
        let mut inner = self.lock();
        if inner.presenter.is_some() {
            return None;
        }
        inner.presenter = Some(Presenter {
            id,
            name: name.to_string(),
            wake,
        });
        inner.version += 1;
        Some(OnStage {
            stage: self.clone(),
            id,
        })
    }

    /// A watcher joins, watching at `size` (columns, rows), unless `most` watch already.
    pub fn watch(self: &Arc<Self>, size: (u16, u16), most: usize) -> Option<Seat> {
        let mut inner = self.lock();
        if inner.watchers >= most {
            return None;
        }
        inner.watchers += 1;
        inner.want(size);
        Some(Seat {
            stage: self.clone(),
            size,
            seen: 0,
        })
    }

    /// Watchers now.
    pub fn watchers(&self) -> usize {
        self.lock().watchers
    }
}

impl Inner {
    fn want(&mut self, size: (u16, u16)) {
        let render = self.renders.entry(size).or_insert(Render {
            terminal: None,
            picture: None,
            watchers: 0,
        });
        render.watchers += 1;
        if render.picture.is_none()
            && let Some(p) = &self.presenter
        {
            let _ = p.wake.send(ToSession::Redraw);
        }
    }

    fn unwant(&mut self, size: (u16, u16)) {
        if let Some(render) = self.renders.get_mut(&size) {
            render.watchers -= 1;
            if render.watchers == 0 {
                self.renders.remove(&size);
            }
        }
    }
}

/// The presenter's place; the stage is free again when it is dropped.
pub struct OnStage {
    stage: Arc<Stage>,
    id: u64,
}

impl OnStage {
    /// Draws `app` at every size a watcher wants, at most once per [`RENDER_INTERVAL`]
    /// (a size no one has a picture of yet at once). When the pictures had to wait, the
    /// time they are due: the presenter draws again then, so that its last state reaches
    /// the watchers; a presenter at rest draws nothing more.
    pub fn publish(&self, app: &App, now: Instant) -> Option<Instant> {
        let mut inner = self.stage.lock();
        let due = inner
            .drawn_at
            .map(|at| at + RENDER_INTERVAL)
            .filter(|&due| now < due);
        let mut drew = false;
        for (&(columns, rows), render) in inner.renders.iter_mut() {
            if due.is_some() && render.picture.is_some() {
                continue;
            }
            let terminal = match &mut render.terminal {
                Some(t) => t,
                None => match Terminal::new(TestBackend::new(columns, rows)) {
                    Ok(t) => render.terminal.insert(t),
                    Err(_) => continue,
                },
            };
            if terminal.draw(|f| view::draw(f, app)).is_ok() {
                render.picture = Some(Arc::new(terminal.backend().buffer().clone()));
                drew = true;
            }
        }
        if drew {
            inner.version += 1;
        }
        if due.is_none() {
            inner.drawn_at = Some(now);
        }
        due
    }

    /// Watchers now.
    pub fn watchers(&self) -> usize {
        self.stage.watchers()
    }
}

/// The local app's place on the stage (`sorter tui --share`): the app's frames are the
/// presenter's, and a watcher who comes wakes the app through `wake` to draw a picture.
pub struct LocalStage {
    pub on: OnStage,
    pub wake: std::sync::mpsc::Receiver<ToSession>,
    /// Where watchers connect from, said in the app's first message.
    pub address: std::net::SocketAddr,
}

impl crate::tui::Audience for LocalStage {
    fn publish(&mut self, app: &App, now: Instant) -> Option<Instant> {
        self.on.publish(app, now)
    }

    fn watchers(&self) -> usize {
        self.on.watchers()
    }

    fn wants_picture(&mut self) -> bool {
        self.wake.try_iter().count() > 0
    }

    fn describe(&self) -> String {
        format!(
            "sharing this screen on {}: ssh -t -p {} watch@HOST",
            self.address,
            self.address.port()
        )
    }
}

impl Drop for OnStage {
    fn drop(&mut self) {
        let mut inner = self.stage.lock();
        if inner.presenter.as_ref().is_some_and(|p| p.id == self.id) {
            inner.presenter = None;
            for render in inner.renders.values_mut() {
                render.picture = None;
            }
            inner.drawn_at = None;
            inner.version += 1;
        }
    }
}

/// What a watcher sees: who presents, and the picture at the watcher's size (none yet
/// while the presenter has not drawn it).
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    pub presenter: Option<String>,
    pub picture: Option<Arc<Buffer>>,
}

/// A watcher's place; leaving on drop.
pub struct Seat {
    stage: Arc<Stage>,
    size: (u16, u16),
    seen: u64,
}

impl Seat {
    /// The watcher's window is now `size`.
    pub fn resize(&mut self, size: (u16, u16)) {
        if size == self.size {
            return;
        }
        let mut inner = self.stage.lock();
        inner.unwant(self.size);
        inner.want(size);
        self.size = size;
        self.seen = 0;
    }

    /// The scene, when it changed since the last look.
    pub fn look(&mut self) -> Option<Scene> {
        let inner = self.stage.lock();
        if inner.version == self.seen {
            return None;
        }
        self.seen = inner.version;
        Some(Scene {
            presenter: inner.presenter.as_ref().map(|p| p.name.clone()),
            picture: inner
                .renders
                .get(&self.size)
                .and_then(|r| r.picture.clone()),
        })
    }
}

impl Drop for Seat {
    fn drop(&mut self) {
        let mut inner = self.stage.lock();
        inner.watchers -= 1;
        inner.unwant(self.size);
    }
}

/// The presenter's picture `from` fitted to a watcher's terminal, cell by cell into `to`:
/// colours brought down to the watcher's depth, glyphs to ASCII when it shows only ASCII.
pub fn fit(from: &Buffer, to: &mut Buffer, theme: Theme) {
    for (cell, into) in from.content.iter().zip(to.content.iter_mut()) {
        *into = cell.clone();
        into.fg = fit_colour(cell.fg, theme.depth);
        into.bg = fit_colour(cell.bg, theme.depth);
        into.underline_color = fit_colour(cell.underline_color, theme.depth);
        if theme.ascii && !cell.symbol().is_ascii() {
            set_ascii(into, cell);
        }
    }
}

fn set_ascii(into: &mut Cell, cell: &Cell) {
    let c = cell.symbol().chars().next().unwrap_or(' ');
    into.set_char(ascii_of(c));
}

/// The ASCII glyph the app's ASCII theme draws where the Unicode theme draws `c`.
fn ascii_of(c: char) -> char {
    match c {
        '─' | '━' | '┄' | '┈' => '-',
        '│' | '┃' | '┆' | '┊' => '|',
        '┌' | '┐' | '└' | '┘' | '├' | '┤' | '┬' | '┴' | '┼' | '╭' | '╮' | '╰' | '╯' => {
            '+'
        }
        '═' => '=',
        '║' | '╔' | '╗' | '╚' | '╝' | '╠' | '╣' | '╦' | '╩' | '╬' => '#',
        '█' | '▇' | '▆' | '▅' | '▓' => '#',
        '▄' | '▃' | '▂' | '▁' => '_',
        '▀' | '▔' => '\'',
        '▒' => '+',
        '░' | '·' | '…' => '.',
        '•' | '●' | '○' => 'o',
        '→' | '▶' | '›' => '>',
        '←' | '◀' | '‹' => '<',
        '↑' | '▲' => '^',
        '↓' | '▼' => 'v',
        '×' => 'x',
        '⠀'..='⣿' => '|',
        _ => '?',
    }
}

/// The xterm colours of the 16 named ones, in the palette's order.
const ANSI_RGB: [(u8, u8, u8); 16] = [
    (0, 0, 0),
    (205, 0, 0),
    (0, 205, 0),
    (205, 205, 0),
    (0, 0, 238),
    (205, 0, 205),
    (0, 205, 205),
    (229, 229, 229),
    (127, 127, 127),
    (255, 0, 0),
    (0, 255, 0),
    (255, 255, 0),
    (92, 92, 255),
    (255, 0, 255),
    (0, 255, 255),
    (255, 255, 255),
];

const NAMED: [Color; 16] = [
    Color::Black,
    Color::Red,
    Color::Green,
    Color::Yellow,
    Color::Blue,
    Color::Magenta,
    Color::Cyan,
    Color::Gray,
    Color::DarkGray,
    Color::LightRed,
    Color::LightGreen,
    Color::LightYellow,
    Color::LightBlue,
    Color::LightMagenta,
    Color::LightCyan,
    Color::White,
];

/// The RGB of a 256-palette entry (the 6x6x6 cube from 16, the greys from 232).
fn palette_rgb(n: u8) -> (u8, u8, u8) {
    match n {
        0..=15 => ANSI_RGB[n as usize],
        16..=231 => {
            let i = n - 16;
            let level = |v: u8| if v == 0 { 0 } else { 55 + 40 * v };
            (level(i / 36), level(i / 6 % 6), level(i % 6))
        }
        _ => {
            let g = 8 + 10 * (n - 232);
            (g, g, g)
        }
    }
}

fn distance(a: (u8, u8, u8), b: (u8, u8, u8)) -> u32 {
    let d = |x: u8, y: u8| (i32::from(x) - i32::from(y)).unsigned_abs();
    d(a.0, b.0).pow(2) + d(a.1, b.1).pow(2) + d(a.2, b.2).pow(2)
}

fn nearest(rgb: (u8, u8, u8), among: impl Iterator<Item = (u8, (u8, u8, u8))>) -> u8 {
    among
        .min_by_key(|(_, c)| distance(rgb, *c))
        .map_or(0, |(n, _)| n)
}

/// `c` as a terminal of `depth` shows it: named colours stay (every colour terminal has
/// them), finer ones go to the nearest the depth has, and a terminal without colour gets
/// none.
pub fn fit_colour(c: Color, depth: Depth) -> Color {
    let rgb = match c {
        Color::Reset => return c,
        _ if depth == Depth::Mono => return Color::Reset,
        Color::Rgb(r, g, b) => (r, g, b),
        Color::Indexed(n) => palette_rgb(n),
        named => return named,
    };
    match (depth, c) {
        (Depth::TrueColour, _) | (Depth::Indexed256, Color::Indexed(_)) => c,
        (Depth::Indexed256, _) => {
            Color::Indexed(nearest(rgb, (16..=255).map(|n| (n, palette_rgb(n)))))
        }
        _ => NAMED[nearest(rgb, (0..16).map(|n| (n, ANSI_RGB[n as usize]))) as usize],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ratatui::layout::Rect;

    #[test]
    fn colours_come_down_to_the_watchers_depth() {
        let orange = Color::Rgb(255, 135, 0);
        assert_eq!(fit_colour(orange, Depth::TrueColour), orange);
        // 255,135,0 is the cube's 5,2,0: 16 + 5*36 + 2*6 = 208
        assert_eq!(fit_colour(orange, Depth::Indexed256), Color::Indexed(208));
        // nearest by RGB distance: xterm's yellow (205,205,0) is 7400 away, its red 20725
        assert_eq!(
            fit_colour(Color::Indexed(208), Depth::Ansi16),
            Color::Yellow
        );
        assert_eq!(
            fit_colour(Color::Indexed(9), Depth::Ansi16),
            Color::LightRed
        );
        assert_eq!(fit_colour(Color::Blue, Depth::Ansi16), Color::Blue);
        assert_eq!(fit_colour(Color::Blue, Depth::Mono), Color::Reset);
        assert_eq!(fit_colour(orange, Depth::Mono), Color::Reset);
    }

    #[test]
    fn glyphs_come_down_to_ascii() {
        let mut from = Buffer::empty(Rect::new(0, 0, 6, 1));
        from.set_string(0, 0, "┌─•█a═", ratatui::style::Style::default());
        let mut to = Buffer::empty(from.area);
        fit(
            &from,
            &mut to,
            Theme {
                depth: Depth::Mono,
                ascii: true,
            },
        );
        let text: String = to.content.iter().map(|c| c.symbol()).collect();
        assert_eq!(text, "+-o#a=");
    }

    #[test]
    fn a_watcher_at_a_new_size_wakes_the_presenter() {
        let stage = Stage::new();
        let (tx, rx) = std::sync::mpsc::channel();
        let _on = stage.present(1, "ada", tx).unwrap();
        let _seat = stage.watch((80, 24), 9).unwrap();
        assert!(matches!(rx.try_recv(), Ok(ToSession::Redraw)));
    }

    #[test]
    fn one_presenter_at_a_time_and_the_stage_frees_when_they_go() {
        let stage = Stage::new();
        let (tx, _rx) = std::sync::mpsc::channel();
        let first = stage.present(1, "ada", tx.clone()).unwrap();
        assert!(stage.present(2, "bob", tx.clone()).is_none());
        let mut seat = stage.watch((80, 24), 9).unwrap();
        assert_eq!(seat.look().unwrap().presenter.as_deref(), Some("ada"));
        assert_eq!(seat.look(), None, "nothing changed");
        drop(first);
        assert_eq!(seat.look().unwrap().presenter, None);
        assert!(stage.present(2, "bob", tx).is_some());
    }

    #[test]
    fn the_presenter_draws_each_wanted_size_once_per_interval() {
        let stage = Stage::new();
        let (tx, _rx) = std::sync::mpsc::channel();
        let on = stage.present(1, "ada", tx).unwrap();
        let mut small = stage.watch((60, 18), 9).unwrap();
        let mut wide = stage.watch((120, 40), 9).unwrap();
        let mut twin = stage.watch((120, 40), 9).unwrap();
        let app = App::new(crate::tui::Options::defaults());
        let t0 = Instant::now();
        assert_eq!(on.publish(&app, t0), None);
        let picture = |s: &mut Seat| s.look().unwrap().picture.unwrap();
        assert_eq!(picture(&mut small).area, Rect::new(0, 0, 60, 18));
        let (a, b) = (picture(&mut wide), picture(&mut twin));
        assert!(Arc::ptr_eq(&a, &b), "one render for one size");
        // too soon for another: it is due at the interval's end
        let soon = t0 + Duration::from_millis(10);
        assert_eq!(on.publish(&app, soon), Some(t0 + RENDER_INTERVAL));
        assert_eq!(wide.look(), None);
        assert!(on.publish(&app, t0 + RENDER_INTERVAL).is_none());
        assert!(wide.look().is_some());
        assert_eq!(stage.watchers(), 3);
        drop(twin);
        drop(small);
        assert_eq!(on.watchers(), 1);
    }

    #[test]
    fn watchers_are_capped_and_leave_their_place() {
        let stage = Stage::new();
        let first = stage.watch((80, 24), 2).unwrap();
        let _second = stage.watch((80, 24), 2).unwrap();
        assert!(stage.watch((80, 24), 2).is_none());
        drop(first);
        assert!(stage.watch((80, 24), 2).is_some());
    }

    #[test]
    fn a_size_added_late_keeps_the_sizes_on_one_clock() {
        let stage = Stage::new();
        let (tx, _rx) = std::sync::mpsc::channel();
        let on = stage.present(1, "ada", tx).unwrap();
        let _first = stage.watch((80, 24), 9).unwrap();
        let app = App::new(crate::tui::Options::defaults());
        let t0 = Instant::now();
        assert_eq!(on.publish(&app, t0), None);
        // a size joins halfway: drawn at once, the others wait for the common clock
        let mut late = stage.watch((100, 30), 9).unwrap();
        let half = t0 + RENDER_INTERVAL / 2;
        assert_eq!(on.publish(&app, half), Some(t0 + RENDER_INTERVAL));
        assert!(late.look().unwrap().picture.is_some());
        // at the clock every size is drawn and nothing more is due: the presenter rests
        assert_eq!(on.publish(&app, t0 + RENDER_INTERVAL), None);
    }
}
