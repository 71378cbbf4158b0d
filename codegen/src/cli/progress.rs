//! Progress of long derivations on a terminal (indicatif), silent otherwise:
//! when standard error is not a terminal (CI logs, pipes, tests) nothing is
//! drawn, so the output of scripted runs is unchanged.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::time::Duration;

/// A bar over the derivations of one command.
pub struct Progress {
    bar: Option<ProgressBar>,
}

impl Progress {
    /// A bar for `total` derivations, shown only on a terminal.
    pub fn new(total: usize) -> Progress {
        if !std::io::stderr().is_terminal() {
            return Progress { bar: None };
        }
        let bar = ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::stderr());
        if let Ok(style) =
            ProgressStyle::with_template("{spinner} [{elapsed_precise}] {pos}/{len} {msg}")
        {
            bar.set_style(style);
        }
        // The derivation runs on this thread; indicatif's ticker thread
        // keeps the spinner and the clock moving meanwhile.
        bar.enable_steady_tick(Duration::from_millis(120));
        Progress { bar: Some(bar) }
    }

    /// Starting the derivation described by `what`.
    pub fn start(&self, what: &str) {
        if let Some(b) = &self.bar {
            b.set_message(format!("deriving {what}"));
        }
    }

    /// One derivation done.
    pub fn advance(&self) {
        if let Some(b) = &self.bar {
            b.inc(1);
        }
    }

    /// The next phase (e.g. "writing files").
    pub fn phase(&self, what: &str) {
        if let Some(b) = &self.bar {
            b.set_message(what.to_string());
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

impl crate::pipeline::Progress for Progress {
    fn start(&self, what: &str) {
        Progress::start(self, what);
    }

    fn advance(&self) {
        Progress::advance(self);
    }
}
