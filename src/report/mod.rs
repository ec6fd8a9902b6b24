//! Everything users read: solution tables and JSON, data files, charts.

pub mod charts;
pub mod solution;
