//! Progress: a bar with rate and ETA on a terminal; where stderr is not a
//! terminal (a pipeline, a CI log) plain lines instead, one when a stage
//! starts and one every few seconds; nothing with `--quiet`.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// A [`skylit::progress::Progress`] drawn with indicatif, or as lines.
pub struct Bar {
    visible: bool,
    /// Plain lines (stderr is no terminal, or CI), unless quiet.
    lines: bool,
    bar: Mutex<Option<ProgressBar>>,
    stage: Mutex<Option<Stage>>,
}

/// The stage being reported as lines.
struct Stage {
    name: String,
    total: u64,
    started: Instant,
    last_line: Instant,
}

/// Time between two progress lines.
const LINE_EVERY: Duration = Duration::from_secs(5);

impl Bar {
    /// A bar on an interactive terminal, lines elsewhere, nothing when quiet.
    pub fn new(quiet: bool) -> Bar {
        let ci = std::env::var_os("CI").is_some();
        let visible = !quiet && !ci && std::io::stderr().is_terminal();
        Bar {
            visible,
            lines: !quiet && !visible,
            bar: Mutex::new(None),
            stage: Mutex::new(None),
        }
    }

    fn line_stage(&self, name: &str, total: u64) {
        if let Ok(mut slot) = self.stage.lock() {
            if let Some(old) = slot.take() {
                finished(&old);
            }
            crate::say(&format!("skylit: {name}\n"));
            let now = Instant::now();
            *slot = Some(Stage {
                name: name.to_string(),
                total,
                started: now,
                last_line: now,
            });
        }
    }

    fn line_set(&self, done: u64) {
        let Ok(mut slot) = self.stage.try_lock() else {
            return; // another thread is reporting
        };
        if let Some(stage) = slot.as_mut() {
            if stage.last_line.elapsed() >= LINE_EVERY {
                stage.last_line = Instant::now();
                let s = stage.started.elapsed().as_secs();
                let text = if stage.total > 0 {
                    let pct = 100.0 * done as f64 / stage.total as f64;
                    format!(
                        "skylit: {} {done}/{} ({pct:.0} %), {s} s\n",
                        stage.name, stage.total
                    )
                } else {
                    format!("skylit: {}, {s} s\n", stage.name)
                };
                crate::say(&text);
            }
        }
    }

    fn line_done(&self) {
        if let Ok(mut slot) = self.stage.lock() {
            if let Some(old) = slot.take() {
                finished(&old);
            }
        }
    }
}

fn finished(stage: &Stage) {
    let s = stage.started.elapsed().as_secs_f64();
    if s >= 1.0 {
        crate::say(&format!("skylit: {} done in {s:.0} s\n", stage.name));
    }
}

/// Set by Ctrl-C (SIGINT, SIGTERM) during bake, probe, render and tiles:
/// the library stops at its next stage and writes nothing.
pub static CANCELLED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

impl skylit::progress::Progress for Bar {
    fn cancelled(&self) -> bool {
        CANCELLED.load(std::sync::atomic::Ordering::Relaxed)
    }
    fn stage(&self, name: &str, total: u64) {
        if self.lines {
            return self.line_stage(name, total);
        }
        if !self.visible {
            return;
        }
        let bar = if total > 0 {
            let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
            bar.set_style(
                ProgressStyle::with_template(
                    "{msg:>14} [{bar:40}] {percent:>3}% {human_pos}/{human_len} {per_sec} ETA {eta}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
            );
            bar
        } else {
            let bar = ProgressBar::new_spinner();
            bar.set_draw_target(ProgressDrawTarget::stderr());
            bar
        };
        bar.set_message(name.to_string());
        if let Ok(mut slot) = self.bar.lock() {
            if let Some(old) = slot.replace(bar) {
                old.finish_and_clear();
            }
        }
    }

    fn set(&self, done: u64) {
        if self.lines {
            return self.line_set(done);
        }
        if let Ok(slot) = self.bar.lock() {
            if let Some(bar) = slot.as_ref() {
                bar.set_position(done.max(bar.position()));
            }
        }
    }

    fn done(&self) {
        if self.lines {
            return self.line_done();
        }
        if let Ok(mut slot) = self.bar.lock() {
            if let Some(bar) = slot.take() {
                bar.finish_and_clear();
            }
        }
    }
}
