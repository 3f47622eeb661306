//! Candidates farmed over the ranks of an MPI job (the `mpi` feature, rsmpi on OpenMPI).
//!
//! Rank 0 runs the optimiser and owns every file; ranks 1..n are workers. A batch (a swarm
//! generation, the references, the verification set) is dealt out one task per free worker:
//! rank 0 sends a task, the worker runs it with its own rayon pool (`--threads` per rank) and
//! sends the result back, and the first worker to answer gets the next task. The evaluator
//! stores the results in the batch's order, so the rows do not depend on the number of ranks.
//!
//! Messages (bytes, tags below): a task is the JSON of `(position, Task)`; a result is the
//! JSON of `(position, Result<Measured, String>, has_snapshot)`, followed by the snapshot's
//! legacy VTK bytes when it has one. A rank that dies ends the job (MPI's default error
//! handler); every finished run is on rank 0's disk by then.

use super::runner::{run_task, Done, Measured, Runner, Task};
use mpi::point_to_point::{Destination, MatchedReceiveVec, Source};
use mpi::topology::{Communicator, SimpleCommunicator};
use mpi::Rank;

const TAG_TASK: i32 = 1;
const TAG_STOP: i32 = 2;
const TAG_RESULT: i32 = 3;
const TAG_SNAPSHOT: i32 = 4;

/// Any tag (MPI_ANY_TAG).
const ANY_TAG: i32 = -1;

/// The next message from `source` with `tag` (`ANY_TAG`: any), polling every 5 ms: a
/// blocking receive of OpenMPI busy-waits and would take a core from the ranks that compute
/// (rank 0 waits for results, idle workers for tasks, both for seconds).
fn wait<S: Source>(source: &S, tag: i32) -> (Vec<u8>, mpi::point_to_point::Status) {
    loop {
        let probe = if tag == ANY_TAG {
            source.immediate_matched_probe()
        } else {
            source.immediate_matched_probe_with_tag(tag)
        };
        if let Some(matched) = probe {
            return matched.matched_receive_vec::<u8>();
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

/// Rank 0's runner: deals the tasks of a batch out to the worker ranks.
pub struct Farm<'w> {
    world: &'w SimpleCommunicator,
}

impl<'w> Farm<'w> {
    /// The farm of `world` (rank 0 of at least two ranks).
    pub fn new(world: &'w SimpleCommunicator) -> Farm<'w> {
        Farm { world }
    }

    fn send(&self, rank: Rank, k: usize, task: &Task) -> Result<(), String> {
        let msg = serde_json::to_vec(&(k, task)).map_err(|e| e.to_string())?;
        self.world
            .process_at_rank(rank)
            .send_with_tag(&msg[..], TAG_TASK);
        Ok(())
    }
}

impl Runner for Farm<'_> {
    fn run(&mut self, tasks: &[Task], done: &mut Done) -> Result<(), String> {
        let workers = self.world.size() - 1;
        let mut next = 0;
        let mut busy = 0;
        for rank in 1..=workers {
            if next < tasks.len() {
                self.send(rank, next, &tasks[next])?;
                next += 1;
                busy += 1;
            }
        }
        while busy > 0 {
            let (msg, status) = wait(&self.world.any_process(), TAG_RESULT);
            let rank = status.source_rank();
            busy -= 1;
            let (k, result, has_snapshot): (usize, Result<Measured, String>, bool) =
                serde_json::from_slice(&msg)
                    .map_err(|e| format!("a result from rank {rank} does not read: {e}"))?;
            let result = result.map(|mut m| {
                if has_snapshot {
                    let (bytes, _) = self
                        .world
                        .process_at_rank(rank)
                        .receive_vec_with_tag::<u8>(TAG_SNAPSHOT);
                    m.snapshot = Some(bytes);
                }
                m
            });
            // the freed rank takes the next task before the result is stored (writing rows
            // and time series overlaps the runs)
            if next < tasks.len() {
                self.send(rank, next, &tasks[next])?;
                next += 1;
                busy += 1;
            }
            if k >= tasks.len() {
                return Err(format!(
                    "rank {rank} answered task {k} of a batch of {}",
                    tasks.len()
                ));
            }
            done(k, result)?;
        }
        Ok(())
    }
}

/// A worker rank: runs the tasks rank 0 sends until it is told to stop.
pub fn worker(world: &SimpleCommunicator) {
    let root = world.process_at_rank(0);
    loop {
        let (msg, status) = wait(&root, ANY_TAG);
        if status.tag() == TAG_STOP {
            return;
        }
        let (k, result) = match serde_json::from_slice::<(usize, Task)>(&msg) {
            Ok((k, task)) => (k, run_task(&task)),
            Err(e) => (usize::MAX, Err(format!("a task does not read: {e}"))),
        };
        let snapshot = result.as_ref().ok().and_then(|m| m.snapshot.clone());
        let reply = serde_json::to_vec(&(k, &result, snapshot.is_some())).unwrap_or_else(|e| {
            serde_json::to_vec(&(k, Err::<Measured, String>(e.to_string()), false))
                .unwrap_or_default()
        });
        root.send_with_tag(&reply[..], TAG_RESULT);
        if let Some(bytes) = snapshot {
            root.send_with_tag(&bytes[..], TAG_SNAPSHOT);
        }
    }
}

/// Tell every worker rank to stop (rank 0, once the search is over).
pub fn stop_workers(world: &SimpleCommunicator) {
    for rank in 1..world.size() {
        world
            .process_at_rank(rank)
            .send_with_tag(&[0u8][..], TAG_STOP);
    }
}
