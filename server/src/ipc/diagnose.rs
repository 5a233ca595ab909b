//! Causes of iceoryx2 failures, in words a user can act on, and the one permission fix the
//! namespace needs.
//!
//! iceoryx2 reports a failed node creation as `InternalError` whatever the cause. The causes
//! seen here are all in the namespace ([`super::namespace`]): a root folder this user may not
//! write (another user made it), a file of the prefix that another user owns, or a stale
//! zero-byte file that a process killed while creating it left behind. [`namespace_problem`]
//! looks for each and says which file and what to do.

use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

/// Where iceoryx2's POSIX shared memory lives on Linux.
pub const SHM_DIR: &str = "/dev/shm";

/// A zero-byte file younger than this may still be in creation by a live process.
const STALE_AGE: Duration = Duration::from_secs(1);

/// The effective uid of this process (from `/proc/self/status`).
pub fn effective_uid() -> Option<u32> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    status.lines().find_map(|l| l.strip_prefix("Uid:")).and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
}

/// The real uid of a process, from `/proc/<pid>/status` (None where it cannot be read).
pub fn process_uid(pid: u32) -> Option<u32> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status.lines().find_map(|l| l.strip_prefix("Uid:")).and_then(|l| l.split_whitespace().next()?.parse().ok())
}

/// Files of this namespace's prefix in [`SHM_DIR`].
fn shm_files(prefix: &str) -> Vec<PathBuf> {
    let Ok(dir) = std::fs::read_dir(SHM_DIR) else { return Vec::new() };
    dir.filter_map(Result::ok)
        .filter(|e| e.file_name().to_string_lossy().starts_with(prefix))
        .map(|e| e.path())
        .collect()
}

fn is_stale_empty(meta: &std::fs::Metadata) -> bool {
    meta.len() == 0
        && meta.modified().ok().and_then(|m| SystemTime::now().duration_since(m).ok()).is_some_and(|a| a >= STALE_AGE)
}

/// One sentence naming what is wrong with this process's iceoryx2 namespace and the fix, or
/// saying that nothing was found.
pub fn namespace_problem() -> String {
    let (root, prefix) = super::namespace();
    problem_in(&root, &prefix)
}

/// [`namespace_problem`] for the namespace `root`, `prefix`.
fn problem_in(root: &str, prefix: &str) -> String {
    let uid = effective_uid();
    let root_path = Path::new(root.trim_end_matches('/'));
    // the first existing folder from the root up: the one whose permissions decide
    let mut probe = root_path;
    while !probe.exists() {
        match probe.parent() {
            Some(p) => probe = p,
            None => break,
        }
    }
    if let Ok(meta) = std::fs::metadata(probe) {
        let mode = meta.permissions().mode() & 0o7777;
        let writable = match uid {
            Some(0) => true,
            Some(u) if meta.uid() == u => mode & 0o200 != 0,
            _ => mode & 0o002 != 0,
        };
        if !writable {
            return format!(
                "the iceoryx2 folder {} belongs to uid {} (mode {mode:o}) and this user (uid {}) may not write it: \
                 set ${} to a folder of your own, or ask its owner to remove it",
                probe.display(),
                meta.uid(),
                uid.map_or_else(|| "?".into(), |u| u.to_string()),
                super::ROOT_ENV,
            );
        }
    }
    let files = shm_files(prefix);
    // root too: a file another user planted under root's prefix fails root's nodes the same way
    if let Some(u) = uid {
        if let Some((f, owner)) =
            files.iter().find_map(|f| std::fs::symlink_metadata(f).ok().filter(|m| m.uid() != u).map(|m| (f, m.uid())))
        {
            return format!(
                "{} belongs to uid {owner}, not to this user (uid {u}): another user made a file of the prefix \
                 '{prefix}' (to share it, or to block it); remove it (rm {0}) when no process of uid {owner} \
                 uses it, or set ${} to a prefix of your own",
                f.display(),
                super::PREFIX_ENV,
            );
        }
    }
    let stale: Vec<&PathBuf> =
        files.iter().filter(|f| std::fs::metadata(f).is_ok_and(|m| is_stale_empty(&m))).collect();
    if let Some(first) = stale.first() {
        return format!(
            "{} stale zero-byte file(s) of the prefix '{prefix}' in {SHM_DIR}, e.g. {}: left by a process killed \
             while creating it, or truncated; when no wmr-gym process of yours runs, remove them \
             (rm {SHM_DIR}/{prefix}*) and the folder {root}",
            stale.len(),
            first.display(),
        );
    }
    format!(
        "no cause found in the namespace (root {root}, prefix '{prefix}'); set IOX2_LOG_LEVEL=Debug to see iceoryx2's log"
    )
}

/// Makes this user's `.global_mgmt` files of the prefix readable and writable by this user only.
///
/// Why: iceoryx2 creates them with mode 0666, meant for one namespace shared by all users;
/// anyone who truncated one to zero bytes hung every node of the namespace.
/// The namespace is per user ([`super::namespace`]), so nobody else needs them.
pub fn restrict_global_files() {
    let (_, prefix) = super::namespace();
    let Some(uid) = effective_uid() else { return };
    for f in shm_files(&prefix) {
        if !f.to_string_lossy().ends_with(".global_mgmt") {
            continue;
        }
        if let Ok(meta) = std::fs::metadata(&f) {
            if meta.uid() == uid && meta.permissions().mode() & 0o077 != 0 {
                let _ = std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o600));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn own_process_uid_is_the_real_uid() {
        let me = process_uid(std::process::id()).expect("/proc/self/status");
        assert_eq!(Some(me), effective_uid());
        assert_eq!(process_uid(u32::MAX - 1), None);
    }

    #[test]
    fn a_stale_empty_file_is_named_with_the_fix() {
        // a private namespace: this test's own prefix, no node ever uses it
        let prefix = format!("wmrdiag{}_", std::process::id());
        let root = std::env::temp_dir().join(format!("{prefix}root")).display().to_string();
        let f = PathBuf::from(SHM_DIR).join(format!("{prefix}x.connection"));
        std::fs::write(&f, b"").unwrap();
        let old = SystemTime::now() - Duration::from_secs(5);
        std::fs::File::options().write(true).open(&f).unwrap().set_modified(old).unwrap();
        let msg = problem_in(&root, &prefix);
        std::fs::remove_file(&f).unwrap();
        assert!(msg.contains("stale zero-byte") && msg.contains(&f.display().to_string()), "{msg}");
        assert!(msg.contains("rm /dev/shm/"), "{msg}");
        let msg = problem_in(&root, &prefix);
        assert!(msg.starts_with("no cause found"), "{msg}");
    }
}
