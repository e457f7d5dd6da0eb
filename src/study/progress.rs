//! What a run reports while it goes. The library prints nothing: notes (a
//! decision, a notice, the estimate) and lane counts go to a [`Progress`],
//! which the CLI turns into stderr lines and a progress bar.

use std::sync::Mutex;

/// Receives a run's notes and lane counts; `advance` is called from the
/// worker threads.
pub trait Progress: Sync {
    /// A line for the person running it (the CLI prints it to stderr).
    fn note(&self, line: &str);
    /// The simulation starts: `lanes` in all, `resumed` of them taken from a
    /// checkpoint, about `steps_per_lane` steps each.
    fn start(&self, _lanes: usize, _resumed: usize, _steps_per_lane: f64) {}
    /// `lanes` more lanes finished.
    fn advance(&self, _lanes: usize) {}
    /// The simulation ended (the outputs follow).
    fn finish(&self) {}
}

/// Reports nothing.
pub struct Quiet;

impl Progress for Quiet {
    fn note(&self, _: &str) {}
}

/// Keeps the notes and counts the lanes (for tests and callers that show
/// them later).
#[derive(Default)]
pub struct Collect {
    pub notes: Mutex<Vec<String>>,
    pub lanes: Mutex<usize>,
}

impl Collect {
    pub fn notes(&self) -> Vec<String> {
        self.notes.lock().unwrap_or_else(|p| p.into_inner()).clone()
    }
    pub fn lanes(&self) -> usize {
        *self.lanes.lock().unwrap_or_else(|p| p.into_inner())
    }
}

impl Progress for Collect {
    fn note(&self, line: &str) {
        let mut n = self.notes.lock().unwrap_or_else(|p| p.into_inner());
        n.push(line.to_string());
    }
    fn advance(&self, lanes: usize) {
        *self.lanes.lock().unwrap_or_else(|p| p.into_inner()) += lanes;
    }
}
