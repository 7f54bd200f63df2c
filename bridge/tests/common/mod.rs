//! Shared by the interop tests: a Python child process that speaks line by line.

#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::ffi::OsStr;
use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// `SEMGEONAV_PYTHON`, else the set-up's venv.
pub fn python_interpreter() -> PathBuf {
    if let Some(p) = std::env::var_os("SEMGEONAV_PYTHON") {
        return PathBuf::from(p);
    }
    let home = std::env::var_os("HOME").expect("HOME or SEMGEONAV_PYTHON must be set");
    PathBuf::from(home).join(".cache/semgeonav/venv/bin/python")
}

/// Runs `python -c script` to its end; its stdout. Fails the test, with both outputs, when
/// the script does not succeed.
pub fn run_script(script: &str) -> String {
    let out = Command::new(python_interpreter())
        .arg("-c")
        .arg(script)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// The Python child: killed on drop (so a failing test never leaves it behind).
pub struct Python {
    child: Child,
    stdin: Option<ChildStdin>,
    lines: Receiver<String>,
    /// Every stdout line read so far.
    pub stdout: Vec<String>,
    stderr: Option<JoinHandle<String>>,
}

impl Python {
    /// Starts `bridge/tests/python/<script>` with `args`.
    pub fn spawn(script: &str, args: &[&OsStr]) -> Self {
        let python = python_interpreter();
        let mut child = Command::new(&python)
            .arg(
                Path::new(env!("CARGO_MANIFEST_DIR"))
                    .join("tests/python")
                    .join(script),
            )
            .args(args)
            .env("PYTHONUNBUFFERED", "1")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {}: {e}", python.display()));
        let stdout = child.stdout.take().unwrap();
        let mut stderr = child.stderr.take().unwrap();
        let (tx, lines) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let stderr = std::thread::spawn(move || {
            let mut s = String::new();
            let _ = stderr.read_to_string(&mut s);
            s
        });
        Self {
            stdin: child.stdin.take(),
            child,
            lines,
            stdout: Vec::new(),
            stderr: Some(stderr),
        }
    }

    /// Kills the child and panics with its output.
    pub fn fail(&mut self, why: &str) -> ! {
        let _ = self.child.kill();
        let status = self.child.wait();
        let stderr = self
            .stderr
            .take()
            .and_then(|h| h.join().ok())
            .unwrap_or_default();
        while let Ok(line) = self.lines.try_recv() {
            self.stdout.push(line);
        }
        panic!(
            "{why}\npython exit: {status:?}\n--- python stdout ---\n{}\n--- python stderr ---\n{stderr}",
            self.stdout.join("\n")
        );
    }

    /// Fails if the child has exited.
    pub fn check_alive(&mut self) {
        if let Ok(Some(status)) = self.child.try_wait() {
            self.fail(&format!("the Python side exited early ({status})"));
        }
    }

    /// The next stdout line starting with `prefix` (earlier lines are kept for the report).
    pub fn line_starting(&mut self, prefix: &str, until: Instant) -> String {
        loop {
            match self.lines.recv_timeout(Duration::from_millis(50)) {
                Ok(line) => {
                    self.stdout.push(line.clone());
                    if line.starts_with(prefix) {
                        return line;
                    }
                }
                Err(RecvTimeoutError::Timeout) => self.check_alive(),
                Err(RecvTimeoutError::Disconnected) => {
                    self.fail(&format!("Python closed stdout before {prefix:?}"))
                }
            }
            if Instant::now() > until {
                self.fail(&format!("no {prefix:?} line from Python in time"));
            }
        }
    }

    /// Waits for the stdout line `want` exactly.
    pub fn wait_for_line(&mut self, want: &str, until: Instant) {
        while self.line_starting(want, until) != want {}
    }

    /// Writes one line to the child's stdin.
    pub fn send_line(&mut self, line: &str) {
        let stdin = self.stdin.as_mut().unwrap();
        if let Err(e) = writeln!(stdin, "{line}").and_then(|()| stdin.flush()) {
            self.fail(&format!("cannot write to Python: {e}"));
        }
    }

    /// Closes stdin (the child's signal to stop), waits, bounded, for a clean exit, and
    /// collects the rest of its stdout.
    pub fn finish(&mut self, until: Instant) {
        drop(self.stdin.take());
        loop {
            match self.child.try_wait() {
                Ok(Some(status)) if status.success() => break,
                Ok(Some(status)) => self.fail(&format!("the Python side failed ({status})")),
                Ok(None) if Instant::now() > until => self.fail("the Python side did not exit"),
                Ok(None) => std::thread::sleep(Duration::from_millis(20)),
                Err(e) => self.fail(&format!("waiting for Python: {e}")),
            }
        }
        if let Some(h) = self.stderr.take() {
            let stderr = h.join().unwrap_or_default();
            if !stderr.trim().is_empty() {
                eprintln!("python stderr:\n{stderr}");
            }
        }
        // The stdout thread ends with the child: collect every line.
        while let Ok(line) = self.lines.recv_timeout(Duration::from_millis(500)) {
            self.stdout.push(line);
        }
    }
}

impl Drop for Python {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
