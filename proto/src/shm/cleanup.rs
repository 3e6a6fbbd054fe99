//! Resource hygiene for one iceoryx2 prefix: remove what dead processes left
//! ([`cleanup_stale`]), list what is still there ([`leftover_files`]), and remove everything
//! once no process of the prefix runs any more ([`remove_prefix`]).
//!
//! iceoryx2 0.10 on Linux keeps shared-memory segments in `/dev/shm` and its node, service and
//! socket files under `/tmp/iceoryx2/` (`nodes/`, `services/` and the root); every one of
//! their file names starts with the configured prefix, which is what makes prefix-scoped
//! listing and removal possible.

use super::{ShmConfig, ShmError};
use iceoryx2::node::{Node, NodeState};
use iceoryx2::prelude::*;
use std::path::{Path, PathBuf};

/// Where iceoryx2 0.10 puts its files on Linux.
const SHM_DIR: &str = "/dev/shm";
const ROOT_DIR: &str = "/tmp/iceoryx2";

/// What [`cleanup_stale`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CleanupReport {
    /// Nodes whose process is gone and whose resources were removed.
    pub removed_dead_nodes: usize,
    /// Dead nodes whose resources could not be removed (permissions, or another process is
    /// removing them).
    pub failed_dead_nodes: usize,
    /// Nodes still alive under the prefix.
    pub alive_nodes: usize,
}

/// Lists the nodes under the prefix (`Node::list`) and removes the stale resources of the
/// dead ones. Run it at start: a process killed with SIGKILL leaves its segments behind.
pub fn cleanup_stale(config: &ShmConfig) -> Result<CleanupReport, ShmError> {
    let iceoryx_config = config.iceoryx_config()?;
    let mut report = CleanupReport::default();
    Node::<ipc_threadsafe::Service>::list(&iceoryx_config, |state| {
        match state {
            NodeState::Alive(_) => report.alive_nodes += 1,
            NodeState::Dead(view) => match view.try_remove_stale_resources() {
                Ok(()) => report.removed_dead_nodes += 1,
                Err(e) => {
                    tracing::warn!("iceoryx2: could not remove a dead node's resources: {e:?}");
                    report.failed_dead_nodes += 1;
                }
            },
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => {}
        }
        CallbackProgression::Continue
    })
    .map_err(|e| ShmError::iceoryx("list nodes", e))?;
    Ok(report)
}

/// Every file or directory iceoryx2 may have created for `prefix` (in `/dev/shm` and under
/// `/tmp/iceoryx2`), sorted. Empty after a clean shutdown of every process of the prefix.
///
/// ```
/// let files = plahx_proto::shm::leftover_files("plahx_never_used_").unwrap();
/// assert!(files.is_empty());
/// ```
pub fn leftover_files(prefix: &str) -> Result<Vec<PathBuf>, ShmError> {
    let mut found = Vec::new();
    for dir in [Path::new(SHM_DIR), Path::new(ROOT_DIR)] {
        collect_prefixed(dir, prefix, &mut found)?;
    }
    found.sort();
    Ok(found)
}

/// Removes everything under the prefix at a clean shutdown: first the stale resources of
/// dead nodes, then every file [`leftover_files`] lists (what remains once all links are
/// closed is iceoryx2's global management segment, which outlives its nodes by design).
/// Refuses with [`ShmError::StillInUse`] while a live process has a node under the prefix,
/// since removing its files would pull memory from under it. Returns what was removed.
pub fn remove_prefix(config: &ShmConfig) -> Result<Vec<PathBuf>, ShmError> {
    let report = cleanup_stale(config)?;
    if report.alive_nodes > 0 {
        return Err(ShmError::StillInUse {
            prefix: config.prefix().to_string(),
            alive_nodes: report.alive_nodes,
        });
    }
    let files = leftover_files(config.prefix())?;
    for path in &files {
        let result = if path.is_dir() {
            std::fs::remove_dir_all(path)
        } else {
            std::fs::remove_file(path)
        };
        match result {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(source) => {
                return Err(ShmError::Io {
                    path: path.clone(),
                    source,
                })
            }
        }
    }
    Ok(files)
}

fn collect_prefixed(dir: &Path, prefix: &str, found: &mut Vec<PathBuf>) -> Result<(), ShmError> {
    let entries = match std::fs::read_dir(dir) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(source) => {
            return Err(ShmError::Io {
                path: dir.to_path_buf(),
                source,
            })
        }
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let name = entry.file_name();
        if name.to_string_lossy().starts_with(prefix) {
            found.push(path);
        } else if entry.file_type().is_ok_and(|t| t.is_dir()) {
            collect_prefixed(&path, prefix, found)?;
        }
    }
    Ok(())
}
