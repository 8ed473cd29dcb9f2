//! The app on top of the controller: the paper's reaching experiment as a
//! scenario, its CSV log, plots, video and printed summary. Behind the
//! `app` cargo feature.

pub mod batch;
pub mod cli;
pub mod experiment;
pub mod log;
pub mod plot;
pub mod push;
pub mod push_map;
pub mod push_outputs;
pub mod scenario;
pub mod soak;
pub mod summary;
pub mod video;
