//! Deterministic data parallelism over fixed-size chunks of rows.
//!
//! Chunk boundaries never depend on the number of threads and partial results are combined in
//! chunk order, so a fit gives the same bits on a 2-core laptop and a 64-core server.

use std::ops::Range;

/// Rows per chunk: large enough to amortise a thread hand-off, small enough to balance 2 cores
/// (measured: 2048 beats 8192 by 30% on 100 demos).
pub const CHUNK_ROWS: usize = 2048;

/// Calls `f` on each chunk of `0..n` (in parallel) and returns the results in chunk order.
pub fn map_chunks<T: Send>(n: usize, f: impl Fn(Range<usize>) -> T + Sync) -> Vec<T> {
    let jobs: Vec<(usize, ())> = (0..n.div_ceil(CHUNK_ROWS)).map(|c| (c, ())).collect();
    run(n, jobs, |rows, ()| f(rows))
}

/// Like [`map_chunks`], also handing each chunk its rows of `buf` (`width` values per row) to fill.
pub fn map_chunks_mut<T: Send>(
    n: usize,
    width: usize,
    buf: &mut [f64],
    f: impl Fn(Range<usize>, &mut [f64]) -> T + Sync,
) -> Vec<T> {
    assert!(width > 0 && buf.len() == n * width, "buffer holds n rows of width values");
    let jobs: Vec<(usize, &mut [f64])> = buf.chunks_mut(CHUNK_ROWS * width).enumerate().collect();
    run(n, jobs, f)
}

/// Runs `f` on every (chunk index, payload) job, spread round-robin over the available cores,
/// and returns the results in chunk order.
fn run<J: Send, T: Send>(n: usize, jobs: Vec<(usize, J)>, f: impl Fn(Range<usize>, J) -> T + Sync) -> Vec<T> {
    let range = |c: usize| c * CHUNK_ROWS..((c + 1) * CHUNK_ROWS).min(n);
    let available = std::thread::available_parallelism().map_or(1, |n| n.get());
    let workers = available.min(jobs.len()).max(1);
    if workers == 1 {
        return jobs.into_iter().map(|(c, j)| f(range(c), j)).collect();
    }
    let mut per_worker: Vec<Vec<(usize, J)>> = (0..workers).map(|_| Vec::new()).collect();
    for (i, job) in jobs.into_iter().enumerate() {
        per_worker[i % workers].push(job);
    }
    let mut out: Vec<(usize, T)> = std::thread::scope(|s| {
        let handles: Vec<_> = per_worker
            .into_iter()
            .map(|jobs| {
                let (f, range) = (&f, &range);
                s.spawn(move || jobs.into_iter().map(|(c, j)| (c, f(range(c), j))).collect::<Vec<_>>())
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().expect("worker thread panicked")).collect()
    });
    out.sort_by_key(|(c, _)| *c);
    out.into_iter().map(|(_, t)| t).collect()
}
