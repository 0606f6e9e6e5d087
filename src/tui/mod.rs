//! The terminal app (ratatui + crossterm): app state ([`app`]), the update from events to
//! state ([`update`]), view functions that only draw ([`view`]), terminal handling
//! ([`terminal`]) and the event loop ([`run`]).

pub mod geometry;
pub mod terminal;
pub mod theme;
pub mod view;
