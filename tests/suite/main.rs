//! The integration tests, in one binary: one link instead of one per file. The
//! fault-injection tests that kill and hold real processes (`durable`, `isolation`) are
//! binaries of their own, so that their processes never compete with these for the
//! machine's cores in one test harness.

mod common;

mod accuracy;
mod bending;
mod charts;
mod cli_reach;
mod cli_solve;
mod docs;
mod extreme;
mod gallery;
mod hostile;
mod maps;
mod output_dir;
mod problems;
mod reach_property;
mod sensitivity;
mod si;
mod solver;
mod stopping;
mod sweep;
mod textbook;
mod tracking;
mod validity;
