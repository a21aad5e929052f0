//! The progress bar: rate and ETA on a terminal, nothing when stderr is not
//! a terminal, in CI, or with `--quiet`.

use std::io::IsTerminal;
use std::sync::Mutex;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// A [`skylit::progress::Progress`] drawn with indicatif.
pub struct Bar {
    visible: bool,
    bar: Mutex<Option<ProgressBar>>,
}

impl Bar {
    /// A bar that draws only on an interactive terminal and not when quiet.
    pub fn new(quiet: bool) -> Bar {
        let ci = std::env::var_os("CI").is_some();
        Bar {
            visible: !quiet && !ci && std::io::stderr().is_terminal(),
            bar: Mutex::new(None),
        }
    }
}

impl skylit::progress::Progress for Bar {
    fn stage(&self, name: &str, total: u64) {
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
        if let Ok(slot) = self.bar.lock() {
            if let Some(bar) = slot.as_ref() {
                bar.set_position(done.max(bar.position()));
            }
        }
    }

    fn done(&self) {
        if let Ok(mut slot) = self.bar.lock() {
            if let Some(bar) = slot.take() {
                bar.finish_and_clear();
            }
        }
    }
}
