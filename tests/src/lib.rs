//! Helpers of the end-to-end tests: find (or build) the real `wmr-server` binary, start it on a
//! test-private name, wait for its `ready` line, and stop or kill it.
//!
//! The binary is looked up next to the test executable (`target/<profile>/wmr-server`, the test
//! itself being in `target/<profile>/deps/`). `cargo test` at the workspace root builds it, as
//! the `wmr-server` package is a workspace member with a bin target; if it is missing (e.g.
//! `cargo test -p wmr-e2e` on a clean tree) the helper runs `cargo build -p wmr-server --bin
//! wmr-server` once, with the same profile.

use std::io::{BufRead, BufReader};
use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::OnceLock;
use std::time::Duration;

/// Path of the `wmr-server` binary, built on first use when missing.
pub fn server_binary() -> PathBuf {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        let exe = std::env::current_exe().expect("test executable path");
        let profile_dir = exe
            .parent()
            .and_then(|d| d.parent())
            .expect("test executable lives in target/<profile>/deps")
            .to_path_buf();
        let bin = profile_dir.join("wmr-server");
        if !bin.exists() {
            let release = profile_dir.file_name().is_some_and(|n| n == "release");
            let mut cmd = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
            cmd.args(["build", "-p", "wmr-server", "--bin", "wmr-server"]);
            if release {
                cmd.arg("--release");
            }
            let ok = cmd.status().expect("run cargo build").success();
            assert!(ok && bin.exists(), "cannot build {}", bin.display());
        }
        bin
    })
    .clone()
}

/// A unique server name for one test: `e2e-<test>-<pid>`, so tests run in parallel and test
/// runs never meet.
pub fn test_name(test: &str) -> String {
    format!("e2e-{test}-{}", std::process::id())
}

/// A running `wmr-server serve` child; killed (SIGKILL) on drop if still running.
pub struct ServerProcess {
    /// The server name.
    pub name: String,
    /// The child process.
    pub child: Child,
    /// Lines of stdout after `ready` (none expected).
    pub ready_line: String,
}

impl ServerProcess {
    /// Starts `wmr-server serve --name NAME EXTRA...` and waits for its `ready` line; any other
    /// first line (`taken ...`) or none is an error with the exit status and stderr.
    pub fn start(name: &str, extra: &[&str]) -> anyhow::Result<Self> {
        // Its own process group: the kernel sends SIGHUP (then SIGCONT) to every member of a
        // process group that becomes orphaned while one of them is stopped (POSIX job
        // control), and the tests stop servers; sharing the test harness's group, a stopped
        // server once exited on that SIGHUP when some other process of the run exited. A group
        // whose one member's parent (this test) is in another group of the same session is
        // not orphaned while the test runs.
        let mut child = Command::new(server_binary())
            .args(["serve", "--name", name])
            .args(extra)
            .process_group(0)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()?;
        let stdout = child.stdout.take().expect("piped stdout");
        let mut line = String::new();
        BufReader::new(stdout).read_line(&mut line)?;
        if !line.starts_with("ready ") {
            let out = child.wait_with_output()?;
            anyhow::bail!(
                "server exited before ready ({}), saying '{}': {}",
                out.status,
                line.trim_end(),
                String::from_utf8_lossy(&out.stderr)
            );
        }
        Ok(Self { name: name.to_string(), child, ready_line: line.trim_end().to_string() })
    }

    /// Sends a signal with `kill -SIG pid`.
    pub fn signal(&self, sig: &str) {
        let _ = Command::new("kill").args([format!("-{sig}"), self.child.id().to_string()]).status();
    }

    /// SIGKILLs the server and reaps it.
    pub fn kill9(mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// Sends SIGTERM and waits for the exit (at most `timeout`); returns the exit status and
    /// stderr.
    pub fn terminate(self, timeout: Duration) -> anyhow::Result<(std::process::ExitStatus, String)> {
        self.signal("TERM");
        self.wait_exit(timeout)
    }

    /// Waits for the exit (at most `timeout`) without signalling; returns the exit status and
    /// stderr.
    pub fn wait_exit(mut self, timeout: Duration) -> anyhow::Result<(std::process::ExitStatus, String)> {
        let start = std::time::Instant::now();
        loop {
            if let Some(st) = self.child.try_wait()? {
                let mut err = String::new();
                if let Some(mut e) = self.child.stderr.take() {
                    use std::io::Read;
                    let _ = e.read_to_string(&mut err);
                }
                return Ok((st, err));
            }
            if start.elapsed() > timeout {
                anyhow::bail!("server did not exit within {timeout:?}");
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

impl Drop for ServerProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
