//! Widgets that only draw.

pub mod room;
