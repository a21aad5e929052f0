//! Opening the default browser: `xdg-open` on Linux and the BSDs, `open`
//! on macOS, `cmd /c start` on Windows. A failure is reported, not fatal:
//! the URL is printed anyway. The opener runs in a process group of its
//! own, so that Ctrl-C in the terminal stops the server, not the browser.

use std::process::{Command, Stdio};

/// Asks the platform to open `url` in the default browser. Returns the
/// reason when no opener could be started; the opener runs detached and
/// its output is discarded.
pub fn open_browser(url: &str) -> Result<(), String> {
    let mut command = opener(url);
    command
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null());
    // its own process group: a browser that the opener starts must not get
    // the terminal's Ctrl-C meant for `skylit view`
    #[cfg(unix)]
    std::os::unix::process::CommandExt::process_group(&mut command, 0);
    let program = format!("{:?}", command.get_program());
    let mut child = command
        .spawn()
        .map_err(|e| format!("could not start {program}: {e}"))?;
    // reap the opener when it exits (xdg-open returns at once)
    std::thread::spawn(move || child.wait());
    Ok(())
}

#[cfg(target_os = "macos")]
fn opener(url: &str) -> Command {
    let mut c = Command::new("open");
    c.arg(url);
    c
}

#[cfg(target_os = "windows")]
fn opener(url: &str) -> Command {
    // the empty title keeps `start` from taking the URL as the window title
    let mut c = Command::new("cmd");
    c.args(["/C", "start", "", url]);
    c
}

#[cfg(not(any(target_os = "macos", target_os = "windows")))]
fn opener(url: &str) -> Command {
    let mut c = Command::new("xdg-open");
    c.arg(url);
    c
}
