//! A visitor's frames on their way to the SSH channel: the backend with the client's size,
//! and the sink that hands each whole frame to a bounded queue or drops it when the queue
//! is full (the next frame that fits is drawn in full), so that a slow client never holds
//! up the server or another visitor.

use crate::tui::sgr::Ansi16Writer;
use ratatui::backend::{Backend, ClearType, CrosstermBackend, WindowSize};
use ratatui::buffer::Cell;
use ratatui::layout::{Position, Size};
use std::io::{self, Write};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// What the sink and the front end share about the frames.
#[derive(Default)]
pub(super) struct SinkState {
    /// A frame was dropped since the last full redraw.
    pub dropped: AtomicBool,
    /// Flushes are held (the clear before a full redraw goes out with the frame).
    pub hold: AtomicBool,
    /// The client is gone (the frames' channel closed): the session hangs up, its frames
    /// go nowhere.
    pub gone: AtomicBool,
    /// Frames queued for the client, and frames dropped.
    pub sent: AtomicU64,
    pub dropped_count: AtomicU64,
    /// Keys dropped past [`super::session::KEY_RATE`].
    pub keys_dropped: AtomicU64,
    /// Microseconds the session was held back for its address's CPU share.
    pub held_us: AtomicU64,
}

/// Collects a frame's bytes and hands the whole frame to the queue on flush, or drops it
/// when the queue is full. A client gone is no error here: the frame is let go and the
/// front end hangs up at its next look, so that the loop ends through its hang-up (and
/// autosaves) rather than through an error drawing.
pub(super) struct FrameSink {
    buf: Vec<u8>,
    frames: tokio::sync::mpsc::Sender<Vec<u8>>,
    state: Arc<SinkState>,
}

impl Write for FrameSink {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.buf.extend_from_slice(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        if self.buf.is_empty() || self.state.hold.load(Ordering::SeqCst) {
            return Ok(());
        }
        let room = self.buf.len();
        let frame = std::mem::replace(&mut self.buf, Vec::with_capacity(room));
        match self.frames.try_send(frame) {
            Ok(()) => {
                self.state.sent.fetch_add(1, Ordering::SeqCst);
                Ok(())
            }
            Err(tokio::sync::mpsc::error::TrySendError::Full(mut frame)) => {
                // the dropped frame's room holds the next one
                frame.clear();
                self.buf = frame;
                self.state.dropped.store(true, Ordering::SeqCst);
                self.state.dropped_count.fetch_add(1, Ordering::SeqCst);
                Ok(())
            }
            Err(tokio::sync::mpsc::error::TrySendError::Closed(mut frame)) => {
                frame.clear();
                self.buf = frame;
                self.state.gone.store(true, Ordering::SeqCst);
                Ok(())
            }
        }
    }
}

/// crossterm's backend with the client's size: the server's own terminal (if it has one)
/// is never asked.
pub(super) struct SshBackend {
    inner: CrosstermBackend<Ansi16Writer<FrameSink>>,
    pub size: Size,
}

impl SshBackend {
    /// The backend of a client `columns` x `rows`, its frames going to `frames`; the first
    /// frame enters the alternate screen and hides the cursor.
    pub fn new(
        frames: tokio::sync::mpsc::Sender<Vec<u8>>,
        state: Arc<SinkState>,
        columns: u16,
        rows: u16,
    ) -> SshBackend {
        let mut sink = FrameSink {
            buf: Vec::with_capacity(1 << 16),
            frames,
            state,
        };
        sink.buf.extend_from_slice(b"\x1b[?1049h\x1b[?25l\x1b[2J");
        SshBackend {
            inner: CrosstermBackend::new(Ansi16Writer::new(sink)),
            size: Size::new(columns.max(1), rows.max(1)),
        }
    }
}

impl SshBackend {
    /// Adds `sequence` to what the first frame sends before it draws (the mouse reports
    /// the app asks for).
    pub fn greet(&mut self, sequence: &str) -> io::Result<()> {
        io::Write::write_all(&mut self.inner, sequence.as_bytes())
    }
}

impl Backend for SshBackend {
    type Error = io::Error;

    fn draw<'a, I>(&mut self, content: I) -> io::Result<()>
    where
        I: Iterator<Item = (u16, u16, &'a Cell)>,
    {
        self.inner.draw(content)
    }

    fn hide_cursor(&mut self) -> io::Result<()> {
        self.inner.hide_cursor()
    }

    fn show_cursor(&mut self) -> io::Result<()> {
        self.inner.show_cursor()
    }

    fn get_cursor_position(&mut self) -> io::Result<Position> {
        Ok(Position::ORIGIN)
    }

    fn set_cursor_position<P: Into<Position>>(&mut self, position: P) -> io::Result<()> {
        self.inner.set_cursor_position(position)
    }

    fn clear(&mut self) -> io::Result<()> {
        self.inner.clear()
    }

    fn clear_region(&mut self, clear_type: ClearType) -> io::Result<()> {
        self.inner.clear_region(clear_type)
    }

    fn size(&self) -> io::Result<Size> {
        Ok(self.size)
    }

    fn window_size(&mut self) -> io::Result<WindowSize> {
        Ok(WindowSize {
            columns_rows: self.size,
            pixels: Size::default(),
        })
    }

    fn flush(&mut self) -> io::Result<()> {
        Backend::flush(&mut self.inner)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::serve::session::FRAME_QUEUE;

    #[test]
    fn serve_frames_are_dropped_when_the_queue_is_full() {
        let (tx, mut rx) = tokio::sync::mpsc::channel(FRAME_QUEUE);
        let state = Arc::new(SinkState::default());
        let mut sink = FrameSink {
            buf: Vec::new(),
            frames: tx,
            state: state.clone(),
        };
        for i in 0..5 {
            write!(sink, "frame {i}").unwrap();
            sink.flush().unwrap();
        }
        assert!(state.dropped.load(Ordering::SeqCst));
        assert_eq!(rx.try_recv().unwrap(), b"frame 0");
        assert_eq!(rx.try_recv().unwrap(), b"frame 1");
        assert!(rx.try_recv().is_err(), "only {FRAME_QUEUE} frames are held");
        drop(rx);
        write!(sink, "late").unwrap();
        sink.flush().unwrap();
        assert!(
            state.gone.load(Ordering::SeqCst),
            "a closed channel is a client gone"
        );
        assert!(sink.buf.is_empty());
    }
}
