//! How a failed command's error reaches the user under MPI: once, not once per rank. The
//! ranks that fail meet on a communicator of their own (a non-blocking barrier, so that a rank
//! whose peers are still busy elsewhere does not wait for ever); when all of them failed, rank
//! 0 prints every distinct message once, naming the ranks of messages that are not rank 0's;
//! when some rank did not arrive within [`MEET_TIMEOUT`], each failing rank prints its own
//! message with its number.

use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use std::time::{Duration, Instant};

/// How long a failing rank waits for the others to fail too.
pub const MEET_TIMEOUT: Duration = Duration::from_secs(3);

/// Messages that only echo rank 0's failure (printed by rank 0 in its own words).
fn echoes_rank0(msg: &str) -> bool {
    msg.starts_with("rank 0 failed") || msg.starts_with("stopped at t = ")
}

/// The lines rank 0 prints for the messages of all ranks (index = rank), every distinct
/// message once: rank 0's as `error: ...`, others as `error (rank 2): ...` or
/// `error (ranks 1, 3): ...`.
pub fn lines_for(msgs: &[String]) -> Vec<String> {
    let mut distinct: Vec<(&str, Vec<usize>)> = Vec::new();
    for (r, m) in msgs.iter().enumerate() {
        if r > 0 && echoes_rank0(m) {
            continue;
        }
        match distinct.iter_mut().find(|(d, _)| *d == m.as_str()) {
            Some((_, ranks)) => ranks.push(r),
            None => distinct.push((m.as_str(), vec![r])),
        }
    }
    distinct
        .into_iter()
        .map(|(m, ranks)| match ranks.as_slice() {
            [0, ..] => format!("error: {m}"),
            [r] => format!("error (rank {r}): {m}"),
            rs => {
                let list: Vec<String> = rs.iter().map(|r| r.to_string()).collect();
                format!("error (ranks {}): {m}", list.join(", "))
            }
        })
        .collect()
}

/// What [`report`] did.
pub enum Reported {
    /// Printed (by rank 0 or by this rank); MPI may finalise.
    Done,
    /// Some rank never arrived: this rank printed its own message and must exit without
    /// finalising MPI (a pending collective is left behind).
    Alone,
}

/// Prints the error `msg` of this rank (see the module documentation). `errors` is a
/// duplicate of the world communicator used for nothing else; every rank that fails calls
/// this once.
pub fn report(errors: &SimpleCommunicator, msg: &str) -> Reported {
    let (rank, size) = (errors.rank(), errors.size());
    if size == 1 {
        eprintln!("error: {msg}");
        return Reported::Done;
    }
    let start = Instant::now();
    let mut req = errors.immediate_barrier();
    loop {
        match req.test() {
            Ok(_) => break,
            Err(r) if start.elapsed() < MEET_TIMEOUT => {
                req = r;
                std::thread::sleep(Duration::from_millis(5));
            }
            Err(r) => {
                // the others are busy elsewhere: a completion would never come
                std::mem::forget(r);
                match rank {
                    0 => eprintln!("error: {msg}"),
                    _ => eprintln!("error (rank {rank}): {msg}"),
                }
                return Reported::Alone;
            }
        }
    }
    let root = errors.process_at_rank(0);
    if rank == 0 {
        let mut msgs = vec![msg.to_string()];
        for r in 1..size {
            let (bytes, _) = errors.process_at_rank(r).receive_vec::<u8>();
            msgs.push(String::from_utf8_lossy(&bytes).into_owned());
        }
        for l in lines_for(&msgs) {
            eprintln!("{l}");
        }
    } else {
        root.send(msg.as_bytes());
    }
    Reported::Done
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distinct_messages_once() {
        let s = |v: &[&str]| v.iter().map(|m| m.to_string()).collect::<Vec<_>>();
        assert_eq!(lines_for(&s(&["bad", "bad", "bad"])), ["error: bad"]);
        assert_eq!(
            lines_for(&s(&["rotate: disk full", "rank 0 failed to rotate", "bad"])),
            ["error: rotate: disk full", "error (rank 2): bad"]
        );
        assert_eq!(
            lines_for(&s(&["a", "b", "a", "b"])),
            ["error: a", "error (ranks 1, 3): b"]
        );
    }
}
