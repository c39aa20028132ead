//! Halo exchange lists and the forward/reverse phases. Buffers are allocated once when the
//! halo is built and reused every step; sends and receives are non-blocking.
//!
//! Values are stored `width` per entity (1 for temperature, 2 for positions or forces).

use super::Comm;
use mpi::ffi;
use mpi::raw::AsRaw;
use std::os::raw::{c_int, c_void};
use std::time::Instant;

const TAG_FORWARD: i32 = 11;
const TAG_REVERSE: i32 = 12;

/// What this rank exchanges with one neighbour rank.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Neighbour {
    pub rank: u32,
    /// Forward: local indices of owned entities whose values this neighbour holds as ghosts,
    /// in the order the neighbour expects them (ascending global id).
    pub forward_send: Vec<u32>,
    /// Forward: local indices of the ghosts owned by this neighbour, same order as its
    /// `forward_send`.
    pub forward_recv: Vec<u32>,
    /// Reverse: local indices of contributions sent to this neighbour (its owned entities),
    /// in ascending global id of the contribution.
    pub reverse_send: Vec<u32>,
    /// Reverse: where this neighbour's contributions land in the reverse receive buffer.
    pub reverse_recv_offset: u32,
    pub reverse_recv_len: u32,
}

/// Communication counters, for benchmarks.
#[derive(Clone, Copy, Debug, Default)]
pub struct HaloStats {
    pub forward_calls: u64,
    pub reverse_calls: u64,
    pub bytes_sent: u64,
    pub seconds: f64,
}

/// The halo of a subdomain: neighbour lists plus reusable buffers.
#[derive(Debug, Default)]
pub struct Halo {
    pub neighbours: Vec<Neighbour>,
    send: Vec<Vec<f64>>,
    recv: Vec<Vec<f64>>,
    requests: Vec<ffi::MPI_Request>,
    pub stats: HaloStats,
}

impl Halo {
    pub fn new(neighbours: Vec<Neighbour>) -> Halo {
        let n = neighbours.len();
        Halo {
            neighbours,
            send: vec![Vec::new(); n],
            recv: vec![Vec::new(); n],
            requests: Vec::with_capacity(2 * n),
            stats: HaloStats::default(),
        }
    }

    /// Total length of the reverse receive buffer.
    pub fn reverse_recv_total(&self) -> usize {
        self.neighbours
            .iter()
            .map(|n| (n.reverse_recv_offset + n.reverse_recv_len) as usize)
            .max()
            .unwrap_or(0)
    }

    /// Forward phase: copy owner values onto this rank's ghosts (`values` holds owned then
    /// ghost entities, `width` values each).
    pub fn forward(&mut self, comm: &Comm, values: &mut [f64], width: usize) {
        if self.neighbours.is_empty() {
            return;
        }
        let t0 = Instant::now();
        for (k, nb) in self.neighbours.iter().enumerate() {
            let buf = &mut self.send[k];
            buf.clear();
            for &i in &nb.forward_send {
                let i = i as usize * width;
                buf.extend_from_slice(&values[i..i + width]);
            }
            let r = &mut self.recv[k];
            r.resize(nb.forward_recv.len() * width, 0.0);
        }
        self.exchange(comm, TAG_FORWARD);
        for (k, nb) in self.neighbours.iter().enumerate() {
            let buf = &self.recv[k];
            for (j, &i) in nb.forward_recv.iter().enumerate() {
                let i = i as usize * width;
                values[i..i + width].copy_from_slice(&buf[j * width..(j + 1) * width]);
            }
        }
        self.stats.forward_calls += 1;
        self.stats.seconds += t0.elapsed().as_secs_f64();
    }

    /// Forward phase for several arrays of one value per entity (node x and y, say), in one
    /// message per neighbour.
    pub fn forward_fields(&mut self, comm: &Comm, fields: &mut [&mut [f64]]) {
        if self.neighbours.is_empty() {
            return;
        }
        let t0 = Instant::now();
        let nf = fields.len();
        for (k, nb) in self.neighbours.iter().enumerate() {
            let buf = &mut self.send[k];
            buf.clear();
            for f in fields.iter() {
                buf.extend(nb.forward_send.iter().map(|&i| f[i as usize]));
            }
            self.recv[k].resize(nb.forward_recv.len() * nf, 0.0);
        }
        self.exchange(comm, TAG_FORWARD);
        for (k, nb) in self.neighbours.iter().enumerate() {
            let m = nb.forward_recv.len();
            for (fi, f) in fields.iter_mut().enumerate() {
                let buf = &self.recv[k][fi * m..(fi + 1) * m];
                for (j, &i) in nb.forward_recv.iter().enumerate() {
                    f[i as usize] = buf[j];
                }
            }
        }
        self.stats.forward_calls += 1;
        self.stats.seconds += t0.elapsed().as_secs_f64();
    }

    /// Reverse phase: send the contributions this rank computed for entities owned elsewhere
    /// (`contributions`, `width` per local contribution slot) and receive the neighbours'
    /// contributions for owned entities into `received` (laid out by `reverse_recv_offset`).
    pub fn reverse(
        &mut self,
        comm: &Comm,
        contributions: &[f64],
        received: &mut [f64],
        width: usize,
    ) {
        if self.neighbours.is_empty() {
            return;
        }
        let t0 = Instant::now();
        for (k, nb) in self.neighbours.iter().enumerate() {
            let buf = &mut self.send[k];
            buf.clear();
            for &i in &nb.reverse_send {
                let i = i as usize * width;
                buf.extend_from_slice(&contributions[i..i + width]);
            }
            self.recv[k].resize(nb.reverse_recv_len as usize * width, 0.0);
        }
        self.finish_reverse(comm, received, width, t0);
    }

    /// Reverse phase for several arrays of one value per local contribution (node fx and
    /// fy, say), in one message per neighbour: `received` gets `fields.len()` values per
    /// received contribution, interleaved (entry `k` at `k * fields.len()`).
    pub fn reverse_fields(&mut self, comm: &Comm, fields: &[&[f64]], received: &mut [f64]) {
        if self.neighbours.is_empty() {
            return;
        }
        let t0 = Instant::now();
        let nf = fields.len();
        for (k, nb) in self.neighbours.iter().enumerate() {
            let buf = &mut self.send[k];
            buf.clear();
            for &i in &nb.reverse_send {
                buf.extend(fields.iter().map(|f| f[i as usize]));
            }
            self.recv[k].resize(nb.reverse_recv_len as usize * nf, 0.0);
        }
        self.finish_reverse(comm, received, nf, t0);
    }

    /// The reverse phase's exchange of the prepared buffers and their copy into `received`
    /// (`width` values per contribution, laid out by `reverse_recv_offset`).
    fn finish_reverse(&mut self, comm: &Comm, received: &mut [f64], width: usize, t0: Instant) {
        self.exchange(comm, TAG_REVERSE);
        for (k, nb) in self.neighbours.iter().enumerate() {
            let o = nb.reverse_recv_offset as usize * width;
            let buf = &self.recv[k];
            received[o..o + buf.len()].copy_from_slice(buf);
        }
        self.stats.reverse_calls += 1;
        self.stats.seconds += t0.elapsed().as_secs_f64();
    }

    /// Non-blocking exchange of the prepared send buffers with every neighbour: all receives
    /// posted, then all sends, then one wait for all. The request array is kept between calls,
    /// so the exchange allocates nothing.
    fn exchange(&mut self, comm: &Comm, tag: i32) {
        let world = comm
            .mpi()
            .expect("a halo with neighbours needs an MPI communicator");
        let sent: usize = self.send.iter().map(|b| b.len()).sum();
        self.stats.bytes_sent += (sent * std::mem::size_of::<f64>()) as u64;
        let n = self.neighbours.len();
        // SAFETY: MPI_REQUEST_NULL is a plain handle value.
        let null = unsafe { ffi::RSMPI_REQUEST_NULL };
        self.requests.clear();
        self.requests.resize(2 * n, null);
        // SAFETY: every buffer outlives the MPI_Waitall below and is not touched until it
        // returns; counts and types match the buffers (f64 as MPI_DOUBLE).
        unsafe {
            for (k, nb) in self.neighbours.iter().enumerate() {
                let buf = &mut self.recv[k];
                ffi::MPI_Irecv(
                    buf.as_mut_ptr() as *mut c_void,
                    buf.len() as c_int,
                    ffi::RSMPI_DOUBLE,
                    nb.rank as c_int,
                    tag,
                    world.as_raw(),
                    &mut self.requests[k],
                );
            }
            for (k, nb) in self.neighbours.iter().enumerate() {
                let buf = &self.send[k];
                ffi::MPI_Isend(
                    buf.as_ptr() as *const c_void,
                    buf.len() as c_int,
                    ffi::RSMPI_DOUBLE,
                    nb.rank as c_int,
                    tag,
                    world.as_raw(),
                    &mut self.requests[n + k],
                );
            }
            ffi::MPI_Waitall(
                (2 * n) as c_int,
                self.requests.as_mut_ptr(),
                ffi::RSMPI_STATUSES_IGNORE,
            );
        }
    }
}
