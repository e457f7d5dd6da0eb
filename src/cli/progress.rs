//! The library's `study::Progress` on a terminal: notes on stderr, lanes on
//! an indicatif bar with the lane-steps per second so far (hidden when
//! stderr is not a terminal).

use indicatif::{ProgressBar, ProgressStyle};
use std::sync::OnceLock;
use std::time::Instant;
use tractor_sweep::study::Progress;

/// Notes to stderr; a bar from `start` to `finish`.
#[derive(Default)]
pub struct Bar {
    bar: OnceLock<ProgressBar>,
    /// (start, lanes resumed, estimated steps per lane).
    run: OnceLock<(Instant, usize, f64)>,
}

impl Progress for Bar {
    fn note(&self, line: &str) {
        match self.bar.get() {
            Some(b) if !b.is_finished() => b.suspend(|| eprintln!("{line}")),
            _ => eprintln!("{line}"),
        }
    }

    fn start(&self, lanes: usize, resumed: usize, steps_per_lane: f64) {
        let pb = ProgressBar::new(lanes as u64);
        pb.set_style(
            ProgressStyle::with_template(
                "{bar:40} {pos}/{len} lanes  {msg}  elapsed {elapsed_precise}  ETA {eta_precise}",
            )
            .expect("progress template"),
        );
        pb.set_message(format!("~{steps_per_lane:.0} steps/lane"));
        pb.inc(resumed as u64);
        let _ = self.run.set((Instant::now(), resumed, steps_per_lane));
        let _ = self.bar.set(pb);
    }

    fn advance(&self, n: usize) {
        let (Some(pb), Some(&(t0, resumed, per_lane))) = (self.bar.get(), self.run.get()) else {
            return;
        };
        pb.inc(n as u64);
        let pos = pb.position();
        if pos.is_multiple_of(64) || n > 1 {
            let rate = (pos as usize).saturating_sub(resumed) as f64 * per_lane
                / t0.elapsed().as_secs_f64().max(1e-9);
            pb.set_message(format!("~{rate:.2e} lane-steps/s"));
        }
    }

    fn finish(&self) {
        if let Some(pb) = self.bar.get() {
            pb.finish_and_clear();
        }
    }
}
