//! Removes what dead processes leave in the namespace (node folders, port files) that
//! iceoryx2's dead-node cleanup never sees or cannot finish.
//!
//! iceoryx2 0.10 creates a node's folder (`<root>/nodes/<id>/`, with its details file) before
//! the node's monitor token (`<root>/nodes/<prefix><id>.node_monitor`), and finds nodes, alive
//! or dead, by their tokens alone. A process killed between the two leaves a folder that no
//! cleanup ever looks at: a kill storm of 3,000 clients left ~2,800 of them. Without a token no
//! node can be alive.
//!
//! A process killed while it created a service or port tag, or while it cleaned up another
//! dead node, leaves files iceoryx2's cleanup of that node then fails on at every try ("the
//! node itself could not be removed"; ~140 of 1,500 nodes in a storm), and one killed while it
//! made its monitor leaves a monitor iceoryx2 calls corrupted or still starting, for ever.
//!
//! So every node that iceoryx2 does not list as alive (or as another user's), whose process is
//! gone (the pid in its id, [`super::node_process_alive`]) and whose folder and monitor files
//! have not changed for [`MIN_AGE`], is removed: folder and monitor files. By then iceoryx2's
//! own cleanup, retried every liveness tick, has had some 40 tries. A node whose process runs
//! is never touched, however old its files: it may be in creation still, in a process that was
//! stopped (SIGSTOP, a debugger) between its folder and its monitor.
//!
//! A kill storm also leaves, now and then, shared-memory files of a dead client's ports that
//! no cleanup removes: its listener's event file (`<prefix><service>_<listener id>.event_mgmt`,
//! about once per hundred kills), and a connection to it
//! (`<prefix><service>_<sender port>_<receiver port>.connection`, about once per thousand)
//! that the server's port made just after iceoryx2's cleanup of the client had removed the
//! client's connections. Port and listener ids, like node ids, hold their process's pid and
//! creation time, so the same rule removes them: a process of the file's ids is gone, the file
//! is unchanged for [`MIN_AGE`], and it is this user's. A live port that still maps a removed
//! file keeps its mapping.

use iceoryx2::prelude::*;
use std::path::Path;
use std::time::{Duration, SystemTime};

/// A dead node's file younger than this may be in iceoryx2's own cleanup right now, which it
/// retries every liveness tick (250 ms) meanwhile.
pub const MIN_AGE: Duration = Duration::from_secs(10);

const MONITOR_SUFFIXES: [&str; 3] = ["node_monitor", "node_monitor_context", "node_monitor_owner_lock"];

/// Removes the leftovers of dead nodes in this process's namespace, after iceoryx2's own
/// cleanup had its tries; returns how many nodes' leftovers went.
pub fn sweep<S: Service>(config: &Config) -> usize {
    let (root, prefix) = super::namespace();
    let mut keep = std::collections::HashSet::new();
    let listed = Node::<S>::list(config, |state| {
        match state {
            // iceoryx2 cleans these itself, or they are somebody else's: never touched
            NodeState::Alive(_) | NodeState::Inaccessible(_) => {
                keep.insert(state.node_id().value());
            }
            // dead (iceoryx2 could not finish) or undefined (a corrupted monitor): leftovers
            NodeState::Dead(_) | NodeState::Undefined(_) => {}
        }
        CallbackProgression::Continue
    });
    if listed.is_err() {
        return 0; // without the list nothing is known to be dead
    }
    let alive = super::node_process_alive;
    let uid = super::diagnose::effective_uid();
    sweep_in(&Path::new(&root).join("nodes"), &prefix, MIN_AGE, &keep, &alive)
        + sweep_port_files_in(Path::new(super::diagnose::SHM_DIR), &prefix, MIN_AGE, uid, &alive)
}

/// Removes, in the nodes folder `nodes`, the folder `<id>/` and the monitor files
/// `<prefix><id>.node_monitor*` of every node id not in `keep` whose process is not `alive`,
/// when none of them changed for `min_age` and the folder holds only files of `prefix`.
/// Anything else is left alone.
pub fn sweep_in(
    nodes: &Path,
    prefix: &str,
    min_age: Duration,
    keep: &std::collections::HashSet<u128>,
    alive: &dyn Fn(u128) -> bool,
) -> usize {
    let Ok(entries) = std::fs::read_dir(nodes) else { return 0 };
    let mut ids = std::collections::BTreeSet::new();
    for e in entries.filter_map(Result::ok) {
        let name = e.file_name().to_string_lossy().into_owned();
        let id = match name.strip_prefix(prefix) {
            Some(rest) => rest.split('.').next().unwrap_or_default().to_owned(),
            None => name,
        };
        if let Ok(id) = id.parse::<u128>() {
            ids.insert(id);
        }
    }
    let now = SystemTime::now();
    let old = |p: &Path| match std::fs::symlink_metadata(p) {
        Ok(m) => m.modified().ok().and_then(|m| now.duration_since(m).ok()).is_some_and(|a| a >= min_age),
        Err(_) => true, // absent: nothing young there
    };
    let mut removed = 0;
    for id in ids.into_iter().filter(|id| !keep.contains(id) && !alive(*id)) {
        let dir = nodes.join(id.to_string());
        let monitors: Vec<_> = MONITOR_SUFFIXES.iter().map(|s| nodes.join(format!("{prefix}{id}.{s}"))).collect();
        if !old(&dir) || !monitors.iter().all(|m| old(m)) {
            continue;
        }
        if dir.exists() && !only_prefixed_files(&dir, prefix) {
            continue;
        }
        let _ = std::fs::remove_dir_all(&dir);
        for m in &monitors {
            let _ = std::fs::remove_file(m);
        }
        removed += 1;
    }
    removed
}

/// The shared-memory files of ports that [`sweep_port_files_in`] looks at, by suffix, with the
/// number of port ids in their names.
const PORT_FILES: [(&str, usize); 2] = [(".event_mgmt", 1), (".connection", 2)];

/// Removes, in the shared-memory folder `shm`, every file `<prefix><service>_<ids>` of
/// [`PORT_FILES`] owned by `uid` of which a port's process is not `alive` and which did not
/// change for `min_age`; returns how many went.
pub fn sweep_port_files_in(
    shm: &Path,
    prefix: &str,
    min_age: Duration,
    uid: Option<u32>,
    alive: &dyn Fn(u128) -> bool,
) -> usize {
    use std::os::unix::fs::MetadataExt;
    let Ok(entries) = std::fs::read_dir(shm) else { return 0 };
    let now = SystemTime::now();
    let mut removed = 0;
    for e in entries.filter_map(Result::ok) {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(ids) = name.strip_prefix(prefix).and_then(port_ids) else { continue };
        let Ok(meta) = std::fs::symlink_metadata(e.path()) else { continue };
        let age = meta.modified().ok().and_then(|m| now.duration_since(m).ok());
        let mine = uid.is_some_and(|u| u == meta.uid());
        if mine && meta.is_file() && age.is_some_and(|a| a >= min_age) && !ids.iter().all(|id| alive(*id)) {
            removed += usize::from(std::fs::remove_file(e.path()).is_ok());
        }
    }
    removed
}

/// The port ids in the name `<service>_<id>[_<id>]<suffix>` of a file of [`PORT_FILES`].
fn port_ids(name: &str) -> Option<Vec<u128>> {
    let (stem, n) = PORT_FILES.iter().find_map(|(suffix, n)| Some((name.strip_suffix(suffix)?, *n)))?;
    let parts: Vec<&str> = stem.split('_').collect();
    let ids = parts.get(1..).filter(|ids| ids.len() == n)?;
    ids.iter().map(|id| id.parse::<u128>().ok()).collect()
}

fn only_prefixed_files(dir: &Path, prefix: &str) -> bool {
    let Ok(entries) = std::fs::read_dir(dir) else { return false };
    entries
        .filter_map(Result::ok)
        .all(|f| f.file_name().to_string_lossy().starts_with(prefix) && f.file_type().is_ok_and(|t| t.is_file()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn only_old_leftovers_of_nodes_not_kept_and_of_the_prefix_go() {
        let nodes = std::env::temp_dir().join(format!("wmr-janitor-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&nodes);
        let mk = |id: &str, files: &[&str]| {
            let d = nodes.join(id);
            std::fs::create_dir_all(&d).unwrap();
            for f in files {
                std::fs::write(d.join(f), b"").unwrap();
            }
        };
        let touch = |f: &str| std::fs::write(nodes.join(f), b"").unwrap();
        mk("111", &["p_node.details"]); // a folder, no monitor
        mk("222", &["p_node.details"]); // kept (alive)
        touch("p_222.node_monitor");
        mk("333", &["p_node.details", "other.txt"]); // a file not of the prefix
        mk("444", &[]); // an empty folder
        touch("p_555.node_monitor_context"); // monitor files, no folder
        touch("p_555.node_monitor");
        mk("not-an-id", &[]);
        touch("q_666.node_monitor"); // another prefix
                                     // a node of a live process with a folder and no monitor yet: in creation, or stopped
        let live = node_id(std::process::id());
        mk(&live.to_string(), &["p_node.details"]);
        let keep: HashSet<u128> = [222].into();
        let dead = |_: u128| false;
        assert_eq!(sweep_in(&nodes, "p_", Duration::from_secs(3600), &keep, &dead), 0, "young leftovers stay");
        let by_pid = crate::ipc::node_process_alive;
        assert_eq!(sweep_in(&nodes, "p_", Duration::ZERO, &keep, &by_pid), 3);
        assert!(!nodes.join("111").exists() && !nodes.join("444").exists());
        assert!(!nodes.join("p_555.node_monitor").exists() && !nodes.join("p_555.node_monitor_context").exists());
        assert!(nodes.join("222").exists() && nodes.join("p_222.node_monitor").exists());
        assert!(nodes.join(live.to_string()).exists(), "a live process's node stays");
        assert!(
            nodes.join("333").exists() && nodes.join("not-an-id").exists() && nodes.join("q_666.node_monitor").exists()
        );
        std::fs::remove_dir_all(&nodes).unwrap();
    }

    #[test]
    fn only_old_port_files_of_this_user_with_a_gone_process_go() {
        let shm = std::env::temp_dir().join(format!("wmr-janitor-shm-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&shm);
        std::fs::create_dir_all(&shm).unwrap();
        let live = node_id(std::process::id());
        let dead = node_id(u32::MAX - 1);
        let gone = [
            format!("p_abc_{dead}.event_mgmt"),
            format!("p_abc_{live}_{dead}.connection"), // from a live server to a dead client
            format!("p_abc_{dead}_{live}.connection"),
        ];
        let stay = [
            format!("p_abc_{live}.event_mgmt"), // a live process's listener
            format!("p_abc_{live}_{live}.connection"),
            format!("p_abc_{dead}__0.data"),       // not a kind swept
            format!("p_abc_{dead}.connection"),    // not a connection's name
            format!("q_abc_{dead}.event_mgmt"),    // another prefix
            "p_abc_notanid.event_mgmt".to_owned(), // no id
        ];
        for f in gone.iter().chain(&stay) {
            std::fs::write(shm.join(f), b"").unwrap();
        }
        let by_pid = crate::ipc::node_process_alive;
        let me = crate::ipc::diagnose::effective_uid();
        assert_eq!(sweep_port_files_in(&shm, "p_", Duration::from_secs(3600), me, &by_pid), 0, "young files stay");
        assert_eq!(sweep_port_files_in(&shm, "p_", Duration::ZERO, me.map(|u| u + 1), &by_pid), 0, "others' stay");
        assert_eq!(sweep_port_files_in(&shm, "p_", Duration::ZERO, me, &by_pid), gone.len());
        assert!(gone.iter().all(|f| !shm.join(f).exists()));
        assert!(stay.iter().all(|f| shm.join(f).exists()));
        std::fs::remove_dir_all(&shm).unwrap();
    }

    /// A node id as iceoryx2 lays it out: creation seconds and nanoseconds (monotonic), pid,
    /// counter, in 32 bits each from the low end.
    fn node_id(pid: u32) -> u128 {
        let now = iceoryx2_bb_posix::clock::Time::now_with_clock(iceoryx2_bb_posix::clock::ClockType::default())
            .unwrap()
            .as_duration();
        now.as_secs() as u32 as u128 | (now.subsec_nanos() as u128) << 32 | (pid as u128) << 64
    }

    #[test]
    fn a_node_is_alive_while_its_process_runs_and_no_later_process_took_its_pid() {
        let me = node_id(std::process::id());
        assert_eq!(crate::ipc::node_pid(me), std::process::id());
        assert!(crate::ipc::node_process_alive(me));
        assert!(!crate::ipc::node_process_alive(node_id(u32::MAX - 1)), "no such process");
        // a process started after a node was made holds a reused pid: that node is dead
        let mut child = std::process::Command::new("sleep").arg("30").spawn().unwrap();
        let reused = (child.id() as u128) << 64; // made 0 s after boot
        let started = crate::ipc::process_start_s(child.id()).unwrap();
        let alive = crate::ipc::node_process_alive(reused);
        let _ = child.kill();
        let _ = child.wait();
        assert!(started > 1.0, "this machine booted {started} s before the child started");
        assert!(!alive, "a node made before its pid's process started");
    }
}
