//! Progress of a long analysis on stderr. A diagnosis runs for minutes to an hour (hundreds of
//! simulations per candidate), so its user needs to see that it moves and how far it has got:
//! on a terminal a bar per stage (its candidates fitted, the one that finished last, elapsed
//! time and an estimate of what is left), in a log (stderr not a terminal) one line as each
//! stage starts, so that a CI log shows where a slow run spends its time, and within a long
//! stage a line on the items done at most every [`LOG_INTERVAL`] (a closed loop's candidates
//! take half an hour to fit, and a log silent that long looks hung).

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The shortest time between two lines of items done in a log.
pub const LOG_INTERVAL: Duration = Duration::from_secs(30);

/// What a log's lines need to know of the current stage.
#[derive(Debug, Default)]
struct LogStage {
    what: String,
    steps: usize,
    done: usize,
    /// When the last line was written (from the start).
    last_line: Duration,
}

impl LogStage {
    fn start(&mut self, what: &str, steps: usize, now: Duration) {
        *self = LogStage {
            what: what.to_string(),
            steps,
            done: 0,
            last_line: now,
        };
    }

    /// One item done at `now`: the line to write, if [`LOG_INTERVAL`] has passed since the
    /// last one and items are left (the stage's next line or the end says the rest).
    fn done(&mut self, name: &str, now: Duration) -> Option<String> {
        self.done += 1;
        if self.done >= self.steps || now < self.last_line + LOG_INTERVAL {
            return None;
        }
        self.last_line = now;
        Some(format!(
            "{}: {}/{} done (last {name}), at {}",
            self.what,
            self.done,
            self.steps,
            elapsed(now)
        ))
    }
}

pub struct Progress {
    /// The bar, on a terminal.
    bar: Option<indicatif::ProgressBar>,
    /// Lines per stage, when stderr is not a terminal.
    log: bool,
    /// The stage the log's lines are about (the fits report from worker threads).
    log_stage: Mutex<LogStage>,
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
            log_stage: Mutex::new(LogStage::default()),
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
            if let Ok(mut l) = self.log_stage.lock() {
                l.start(what, steps, self.t0.elapsed());
            }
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
        if self.log {
            let line = match self.log_stage.lock() {
                Ok(mut l) => l.done(name, self.t0.elapsed()),
                Err(_) => None,
            };
            if let Some(line) = line {
                eprintln!("hevfmu: {}: {line}", self.command);
            }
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
    fn a_log_reports_items_done_at_most_every_interval_and_never_the_last() {
        let mut l = LogStage::default();
        let at = Duration::from_secs;
        l.start("fitting the candidates", 4, at(10));
        // Ten seconds in: too soon after the stage's own line.
        assert_eq!(l.done("a", at(20)), None);
        assert_eq!(
            l.done("b", at(41)).as_deref(),
            Some("fitting the candidates: 2/4 done (last b), at 41 s")
        );
        assert_eq!(l.done("c", at(60)), None, "20 s after the last line");
        // The last item: the next stage's line (or the end) follows at once.
        assert_eq!(l.done("d", at(200)), None);
        l.start("pairs", 3, at(200));
        assert_eq!(l.done("x", at(229)), None);
        assert!(l.done("y", at(231)).unwrap().starts_with("pairs: 2/3"));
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
