//! Reclaiming vanished clients: the sessions of client ports that are gone are closed and
//! their env slots freed.

use super::{Host, ServerService};
use crate::ipc;
use iceoryx2::prelude::*;
use std::time::Instant;

impl Host {
    /// Closes sessions of client ports that are gone, after iceoryx2's dead-node cleanup;
    /// returns the number of clients still connected.
    pub(super) fn reclaim(&mut self, node: &Node<ServerService>) -> usize {
        let _ = node.try_cleanup_dead_nodes();
        if self.last_sweep.elapsed() >= ipc::janitor::MIN_AGE / 2 {
            ipc::janitor::sweep::<ServerService>(node.config());
            self.last_sweep = Instant::now();
        }
        let mut alive: Vec<u128> = Vec::new();
        self.rpc.dynamic_config().list_clients(|c| {
            alive.push(c.client_id.value());
            CallbackProgression::Continue
        });
        let n = self.sessions.reclaim(|owner| alive.contains(&owner));
        let sessions = &self.sessions;
        self.step_cost.retain(|id, _| sessions.is_open(*id));
        self.listeners.retain(|id, _| alive.contains(id));
        if n > 0 {
            crate::log_line!(
                "wmr-server: reclaimed {n} session(s) of vanished clients; {} of {} env slots free",
                self.sessions.free_envs(),
                self.sessions.max_envs()
            );
        }
        alive.len()
    }
}
