//! Progress of a long analysis on stderr. A diagnosis runs for minutes to an hour (hundreds of
//! simulations per candidate), so its user needs to see that it moves and how far it has got:
//! on a terminal a bar per stage (its candidates fitted, the one that finished last, elapsed
//! time and an estimate of what is left), in a log (stderr not a terminal) one line as each
//! stage starts, so that a CI log shows where a slow run spends its time.

use std::io::IsTerminal;
use std::time::{Duration, Instant};

pub struct Progress {
    /// The bar, on a terminal.
    bar: Option<indicatif::ProgressBar>,
    /// Lines per stage, when stderr is not a terminal.
    log: bool,
    /// The command's name in the lines ("diagnose").
    command: &'static str,
    t0: Instant,
}

impl Progress {
    /// Reports for `command` when `on`: a bar when stderr is a terminal, lines otherwise.
    pub fn new(on: bool, command: &'static str) -> Progress {
        let terminal = std::io::stderr().is_terminal();
        let bar = (on && terminal).then(|| {
            let b = indicatif::ProgressBar::new(0);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{spinner} {prefix} [{bar:30}] {pos}/{len} {msg} ({elapsed}, eta {eta})",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
                .progress_chars("=> "),
            );
            // A single fit can run for minutes: the spinner and the clock show it is alive.
            b.enable_steady_tick(Duration::from_millis(250));
            b
        });
        Progress {
            bar,
            log: on && !terminal,
            command,
            t0: Instant::now(),
        }
    }

    /// A new stage of `steps` items (0: one item of unknown length).
    pub fn stage(&self, what: &str, steps: usize) {
        if let Some(b) = &self.bar {
            // Emptied before the new length, so no frame shows the old count against it.
            b.set_message("");
            b.set_position(0);
            b.set_length(steps.max(1) as u64);
            b.reset_eta();
            b.set_prefix(what.to_string());
        }
        if self.log {
            let count = if steps > 1 {
                format!(" ({steps})")
            } else {
                String::new()
            };
            eprintln!(
                "hevfmu: {}: {what}{count}, at {}",
                self.command,
                elapsed(self.t0.elapsed())
            );
        }
    }

    /// One item of the stage done; `name` says which (the bar shows the latest).
    pub fn done(&self, name: &str) {
        if let Some(b) = &self.bar {
            b.set_message(name.to_string());
            b.inc(1);
        }
    }

    /// Clears the bar; in a log, the total time.
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
        if self.log {
            eprintln!(
                "hevfmu: {}: done in {}",
                self.command,
                elapsed(self.t0.elapsed())
            );
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        // An error half-way must not leave a bar drawn over the message that follows.
        if let Some(b) = &self.bar {
            if !b.is_finished() {
                b.finish_and_clear();
            }
        }
    }
}

/// "42 s", "3 min 05 s", "1 h 02 min".
pub fn elapsed(d: Duration) -> String {
    let s = d.as_secs();
    if s < 60 {
        format!("{s} s")
    } else if s < 3600 {
        format!("{} min {:02} s", s / 60, s % 60)
    } else {
        format!("{} h {:02} min", s / 3600, (s % 3600) / 60)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn elapsed_reads_in_the_largest_sensible_units() {
        assert_eq!(elapsed(Duration::from_secs(42)), "42 s");
        assert_eq!(elapsed(Duration::from_secs(185)), "3 min 05 s");
        assert_eq!(elapsed(Duration::from_secs(3725)), "1 h 02 min");
    }

    #[test]
    fn an_off_progress_reports_nothing_and_takes_every_call() {
        let p = Progress::new(false, "diagnose");
        assert!(p.bar.is_none() && !p.log);
        p.stage("fits", 3);
        p.done("a");
        p.finish();
    }
}
