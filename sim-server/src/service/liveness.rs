//! Is the client that started this server still there?
//!
//! A killed client leaves a zombie until its parent reaps it, and a zombie still answers
//! `kill(pid, 0)`: so read the process state from `/proc`, and when the client is our parent
//! also watch for being re-parented.

use std::time::{Duration, Instant};

pub struct Watch {
    pid: Option<u32>,
    parent_at_start: u32,
    last: Instant,
}

impl Watch {
    pub fn new(pid: Option<u32>) -> Self {
        Self {
            pid,
            parent_at_start: std::os::unix::process::parent_id(),
            last: Instant::now(),
        }
    }

    /// `Some(reason)` once the watched process is gone (checked at most every 20 ms).
    pub fn client_gone(&mut self) -> Option<String> {
        let pid = self.pid?;
        if self.last.elapsed() < Duration::from_millis(20) {
            return None;
        }
        self.last = Instant::now();
        if pid == self.parent_at_start && std::os::unix::process::parent_id() != pid {
            return Some(format!("client process {pid} (the parent) exited"));
        }
        if !process_alive(pid) {
            return Some(format!("client process {pid} exited"));
        }
        None
    }
}

/// False when `pid` does not exist or is a zombie.
pub fn process_alive(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(stat) => {
            // `pid (comm) S ...`: the state follows the last `)` (comm may contain `)`).
            let state = stat
                .rsplit_once(')')
                .and_then(|(_, rest)| rest.trim_start().chars().next());
            !matches!(state, Some('Z') | Some('X') | Some('x'))
        }
        Err(_) => {
            if std::path::Path::new("/proc/self/stat").exists() {
                false
            } else {
                // No procfs (not Linux): fall back to the `kill -0` semantics of the shell.
                std::process::Command::new("kill")
                    .args(["-0", &pid.to_string()])
                    .stderr(std::process::Stdio::null())
                    .status()
                    .map(|s| s.success())
                    .unwrap_or(true)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn this_process_is_alive_and_a_reaped_child_is_not() {
        assert!(process_alive(std::process::id()));
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let pid = child.id();
        child.wait().unwrap();
        assert!(!process_alive(pid));
    }

    #[test]
    fn a_zombie_counts_as_dead() {
        let child = std::process::Command::new("true").spawn().unwrap();
        let pid = child.id();
        std::thread::sleep(Duration::from_millis(200)); // exited, not reaped: a zombie
        assert!(!process_alive(pid));
        drop(child);
    }
}
